//! One control step of the paper's law, precomputed (table) and online (modified RNEA)
//! feedforward, on the 2-link arm, the UR5 and the Panda. Targets: precomputed ≤ 100 ns for the
//! Panda, online ≤ 1.5 µs.
use criterion::{Criterion, criterion_group, criterion_main};
use rmc_benches::{BENCH_MODELS, bench_state, paper_laws};
use rmc_control::Controller;
use rmc_dynamics::builtin;
use std::hint::black_box;

fn steps(c: &mut Criterion) {
    for name in BENCH_MODELS {
        let model = builtin(name).unwrap();
        let (q, qd, _) = bench_state(&model);
        let (mut pre, mut onl) = paper_laws(&model, &q);
        let mut g = c.benchmark_group(format!("control-{name}"));
        let mut k = 0u64;
        g.bench_function("precomputed", |b| {
            b.iter(|| {
                k = (k + 1) % 2000;
                pre.torque(black_box(k), black_box(&q), black_box(&qd))
            })
        });
        g.bench_function("online", |b| {
            b.iter(|| {
                k = (k + 1) % 2000;
                onl.torque(black_box(k), black_box(&q), black_box(&qd))
            })
        });
        g.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = steps
}
criterion_main!(benches);
