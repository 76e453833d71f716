//! Criterion benchmarks of every dynamics algorithm on the 2-link, UR5 and Panda models (the
//! built-in Panda carries its drives' armature), and of the MJCF import of the Menagerie arms.
//! Reference (Pinocchio 4.1 C++ on a 2-vCPU guest, reference/dynamics.md), µs:
//! Panda RNEA 0.79, CRBA 0.37, Coriolis 1.82, ABA 1.67, gravity 0.50.
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rmc_benches::{BENCH_MODELS, bench_state};
use rmc_dynamics::*;
use std::hint::black_box;

fn algorithms(c: &mut Criterion) {
    for name in BENCH_MODELS {
        let model = builtin(name).unwrap();
        let (q, qd, qdd) = bench_state(&model);
        let mut ws = Workspace::new();
        let mut out = JointMatrix::zeros();
        let mut g = c.benchmark_group(*name);
        g.bench_function(BenchmarkId::new("rnea", name), |b| {
            b.iter(|| rnea(&model, &mut ws, black_box(&q), black_box(&qd), black_box(&qdd)))
        });
        g.bench_function(BenchmarkId::new("modified_rnea", name), |b| {
            b.iter(|| modified_rnea(&model, &mut ws, black_box(&q), black_box(&qd), &qd, &qdd, Gravity::On))
        });
        g.bench_function(BenchmarkId::new("crba", name), |b| b.iter(|| crba(&model, &mut ws, black_box(&q), &mut out)));
        g.bench_function(BenchmarkId::new("crba_portable", name), |b| {
            b.iter(|| crba_portable(&model, &mut ws, black_box(&q), &mut out))
        });
        g.bench_function(BenchmarkId::new("coriolis_matrix", name), |b| {
            b.iter(|| coriolis_matrix(&model, &mut ws, black_box(&q), black_box(&qd), &mut out))
        });
        g.bench_function(BenchmarkId::new("gravity", name), |b| b.iter(|| gravity(&model, &mut ws, black_box(&q))));
        g.bench_function(BenchmarkId::new("forward_aba", name), |b| {
            b.iter(|| forward_dynamics_aba(&model, &mut ws, black_box(&q), black_box(&qd), black_box(&qdd)))
        });
        g.bench_function(BenchmarkId::new("forward_cholesky", name), |b| {
            b.iter(|| forward_dynamics_cholesky(&model, &mut ws, black_box(&q), black_box(&qd), black_box(&qdd)))
        });
        g.finish();
    }
}

/// MJCF import of the Menagerie arms (text already in memory: XML parse, defaults, chain
/// extraction, model build). The budget is 5 ms for a Menagerie arm.
fn mjcf_parse(c: &mut Criterion) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../dynamics/tests/fixtures/menagerie");
    let mut g = c.benchmark_group("mjcf");
    for (name, file) in [("panda", "franka_emika_panda/panda_nohand.xml"), ("ur5e", "universal_robots_ur5e/ur5e.xml")] {
        let text = std::fs::read_to_string(dir.join(file)).unwrap();
        g.bench_function(BenchmarkId::new("parse", name), |b| {
            b.iter(|| mjcf::from_str(black_box(&text), "bench.xml", &MjcfOptions::default()).unwrap())
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = algorithms, mjcf_parse
}
criterion_main!(benches);
