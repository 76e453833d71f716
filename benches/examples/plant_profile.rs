//! The plant's share of a lockstep cycle, in process: `Plant::step` + `measure` as one call,
//! and split the way rmc-sim runs it — `prepare` (while the controller computes) and the
//! rest of `step` + `measure` (after the torque arrives, on the cycle's critical path) —
//! interleaved in batches so that the host's noise hits both alike. Median ns per cycle.
//! `cargo run --release -p rmc-benches --example plant_profile -- [scenario.toml] [batches]`
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let s = match args.get(1).filter(|a| a.ends_with(".toml")) {
        Some(p) => rmc_config::Scenario::load(std::path::Path::new(p)).expect("scenario"),
        None => rmc_config::Scenario::default_scenario(),
    };
    let batches: usize = args.get(2).and_then(|x| x.parse().ok()).unwrap_or(40);
    let per = 2000;
    let mut plant = rmc_plant_sim::Plant::from_scenario(&s, 1).expect("plant");
    let tau = rmc_dynamics::JointVector::zeros();
    let (mut whole, mut prep, mut rest) = (Vec::new(), Vec::new(), Vec::new());
    let mut sink = 0.0;
    for _ in 0..batches {
        let t = Instant::now();
        for _ in 0..per {
            plant.step(std::hint::black_box(&tau));
            sink += plant.measure().0[0];
        }
        whole.push(t.elapsed().as_nanos() as f64 / per as f64);
        let (mut p, mut r) = (0u128, 0u128);
        for _ in 0..per {
            let t0 = Instant::now();
            plant.prepare();
            let t1 = Instant::now();
            plant.step(std::hint::black_box(&tau));
            sink += plant.measure().0[0];
            r += t1.elapsed().as_nanos();
            p += (t1 - t0).as_nanos();
        }
        prep.push(p as f64 / per as f64);
        rest.push(r as f64 / per as f64);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{}: {} substeps; step + measure {:.0} ns; prepared: prepare {:.0} ns (overlapped) + step + measure {:.0} ns (critical path)  [{sink:.1}]",
        s.model.name(),
        s.plant().substeps,
        med(&mut whole),
        med(&mut prep),
        med(&mut rest)
    );
}
