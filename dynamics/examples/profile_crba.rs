//! CRBA in a tight loop, for profilers (`valgrind --tool=callgrind`, `perf`) and quick timing:
//! prints the best of 15 batches in ns per call for each named built-in.
//!
//! `cargo run --release -p rmc-dynamics --example profile_crba -- [CALLS] [MODEL...]`
use rmc_dynamics::*;
use std::hint::black_box;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let iters: usize = args.get(1).map(|s| s.parse().unwrap()).unwrap_or(2_000_000);
    let names: Vec<String> = if args.len() > 2 {
        args[2..].to_vec()
    } else {
        ["slotine-li-2link", "ur5", "panda"].map(String::from).to_vec()
    };
    for name in &names {
        let model = builtin(name).unwrap();
        let n = model.dof();
        let q = joint_vector(&(0..n).map(|i| 0.3 + 0.17 * i as f64).collect::<Vec<_>>());
        let mut ws = Workspace::new();
        let mut m = JointMatrix::zeros();
        let mut best = f64::MAX;
        for _ in 0..15 {
            let t = Instant::now();
            for _ in 0..iters / 15 {
                crba(&model, &mut ws, black_box(&q), &mut m);
                black_box(&m);
            }
            best = best.min(t.elapsed().as_nanos() as f64 / (iters / 15) as f64);
        }
        println!("{name}: {best:.1} ns");
    }
}
