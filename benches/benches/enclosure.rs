//! Criterion benchmarks of the interval enclosures (rmc-enclosure) per box, Panda and UR5: a
//! configuration box of width 0.1 rad (the sampled-data certificate's tube boxes
//! `q_d([t_j, t_j + δ]) ± r`, r ≈ 0.05), velocity/acceleration boxes of width 0.1/0.2, and the
//! Θ box of ±10 % mass and inertia, ±1 cm centre of mass.
use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rmc_dynamics::{Gravity, ParameterBox, builtin};
use rmc_enclosure::*;
use std::hint::black_box;

fn primitives(c: &mut Criterion) {
    for name in ["panda", "ur5"] {
        let model = builtin(name).unwrap();
        let n = model.dof();
        let psi = ParameterBox::around(&model, 0.1, 0.01, 0.1).unwrap();
        let (lo, hi) = psi.theta_interval(&model);
        let theta = ThetaBox::from_bounds(&model, &lo, &hi).unwrap();
        let qc: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64 * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
        let q = box_around(&qc, &vec![0.05; n]);
        let qd = box_around(&vec![0.5; n], &vec![0.05; n]);
        let qdd = box_around(&vec![1.0; n], &vec![0.1; n]);
        let m = mass_matrix(&model, &q, &theta).unwrap();
        let ck = christoffel(&model, &q, &theta).unwrap();
        let mut g = c.benchmark_group(format!("enclosure_{name}"));
        g.bench_function(BenchmarkId::new("mass_matrix", name), |b| {
            b.iter(|| mass_matrix(&model, black_box(&q), &theta))
        });
        g.bench_function(BenchmarkId::new("mass_matrix_centered", name), |b| {
            b.iter(|| mass_matrix_centered(&model, black_box(&q), &theta))
        });
        g.bench_function(BenchmarkId::new("christoffel", name), |b| {
            b.iter(|| christoffel(&model, black_box(&q), &theta))
        });
        g.bench_function(BenchmarkId::new("gravity", name), |b| b.iter(|| gravity(&model, black_box(&q), &theta)));
        g.bench_function(BenchmarkId::new("inverse_dynamics", name), |b| {
            b.iter(|| inverse_dynamics(&model, black_box(&q), &qd, &qdd, &theta, Gravity::On))
        });
        g.bench_function(BenchmarkId::new("inverse_dynamics_jacobian_q", name), |b| {
            b.iter(|| inverse_dynamics_jacobian_q(&model, black_box(&q), &qd, &qdd, &theta, Gravity::On))
        });
        g.bench_function(BenchmarkId::new("gravity_jacobian_q", name), |b| {
            b.iter(|| gravity_jacobian_q(&model, black_box(&q), &theta))
        });
        g.bench_function(BenchmarkId::new("symmetric_eigen_bounds", name), |b| {
            b.iter(|| symmetric_eigen_bounds(black_box(&m)))
        });
        g.bench_function(BenchmarkId::new("inverse_magnitude_upper", name), |b| {
            b.iter(|| inverse_magnitude_upper(black_box(&m)))
        });
        g.bench_function(BenchmarkId::new("spectral_norm_upper_all_ck", name), |b| {
            b.iter(|| ck.iter().map(spectral_norm_upper).sum::<f64>())
        });
        g.finish();
    }
}

/// The elementary functions of [`Interval`] (exact reduction, interval Taylor with remainder)
/// against the C library's floats, their floor.
fn elementary(c: &mut Criterion) {
    let xs: Vec<f64> = (0..64).map(|i| -3.0 + 0.1 * i as f64).collect();
    let mut g = c.benchmark_group("enclosure_elementary");
    g.bench_function("interval_sin_cos_point_x64", |b| {
        b.iter(|| xs.iter().map(|x| Interval::point(black_box(*x)).sin_cos().0.hi()).sum::<f64>())
    });
    g.bench_function("libm_sin_cos_x64", |b| b.iter(|| xs.iter().map(|x| black_box(*x).sin_cos().0).sum::<f64>()));
    g.bench_function("interval_sin_cos_width_0.1_x64", |b| {
        b.iter(|| xs.iter().map(|x| Interval::centered(black_box(*x), 0.05).sin_cos().0.hi()).sum::<f64>())
    });
    g.bench_function("interval_exp_point_x64", |b| {
        b.iter(|| xs.iter().map(|x| Interval::point(black_box(*x)).exp().hi()).sum::<f64>())
    });
    g.bench_function("libm_exp_x64", |b| b.iter(|| xs.iter().map(|x| black_box(*x).exp()).sum::<f64>()));
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = primitives, elementary
}
criterion_main!(benches);
