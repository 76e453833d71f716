//! The generic algorithms in f64 and on degenerate boxes reproduce `dynamics`.
mod common;
use common::*;
use rmc_dynamics::Gravity;
use rmc_enclosure::chain::{self, Chain, Params};
use rmc_enclosure::*;

fn rel(a: f64, b: f64, scale: f64) -> f64 {
    (a - b).abs() / (1.0 + scale)
}

#[test]
fn f64_instances_match_dynamics() {
    let mut rng = Rng(21);
    for model in models(&mut rng, 40) {
        let n = model.dof();
        let chain = Chain::new(&model);
        let theta = Params::<f64>::of_model(&model);
        for _ in 0..20 {
            let q = rng.vec(n, -3.0, 3.0);
            let (qd, qdd) = (rng.vec(n, -2.0, 2.0), rng.vec(n, -2.0, 2.0));
            let (m_ref, c_ref, g_ref) = reference(&model, &q);
            let scale = m_ref.abs().max();
            let m = chain::mass_matrix(&chain, &q, &theta).unwrap();
            let c = chain::christoffel(&chain, &q, &theta).unwrap();
            let g = chain::gravity(&chain, &q, &theta).unwrap();
            let tau = chain::inverse_dynamics(&chain, &q, &qd, &qdd, &theta, true).unwrap();
            let tau_ref = reference_rnea(&model, &q, &qd, &qdd);
            for i in 0..n {
                for j in 0..n {
                    assert!(rel(m[i * n + j], m_ref[(i, j)], scale) < 1e-12, "{} M {i}{j}", model.name());
                    for k in 0..n {
                        assert!(
                            rel(c[k][i * n + j], c_ref[k][(i, j)], scale) < 1e-12,
                            "{} C_{k}[{i}][{j}]: {} vs {}",
                            model.name(),
                            c[k][i * n + j],
                            c_ref[k][(i, j)]
                        );
                    }
                }
                let gs = g_ref.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                assert!(rel(g[i], g_ref[i], gs) < 1e-12, "{} G", model.name());
                let ts = tau_ref.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                assert!(rel(tau[i], tau_ref[i], ts) < 1e-12, "{} τ {} vs {}", model.name(), tau[i], tau_ref[i]);
            }
        }
    }
}

#[test]
fn degenerate_boxes_reproduce_dynamics() {
    let mut rng = Rng(22);
    for model in models(&mut rng, 24) {
        let n = model.dof();
        let theta = ThetaBox::of_model(&model);
        let mut worst = 0.0f64;
        for _ in 0..5 {
            let q = rng.vec(n, -3.0, 3.0);
            let (qd, qdd) = (rng.vec(n, -2.0, 2.0), rng.vec(n, -2.0, 2.0));
            let (m_ref, c_ref, g_ref) = reference(&model, &q);
            let qb = point_box(&q);
            let m = mass_matrix(&model, &qb, &theta).unwrap();
            let c = christoffel(&model, &qb, &theta).unwrap();
            let g = gravity(&model, &qb, &theta).unwrap();
            let tau = inverse_dynamics(&model, &qb, &point_box(&qd), &point_box(&qdd), &theta, Gravity::On).unwrap();
            let tau_ref = reference_rnea(&model, &q, &qd, &qdd);
            let scale = 1.0 + m_ref.abs().max();
            // Plain interval arithmetic wraps: a rounding-sized radius grows by up to √3 per
            // rotation by a general (non-axis-aligned) matrix, so deep random chains reach a few
            // 1e-12 relative; the built-in models (axis-aligned joint frames) stay at 1e-13.
            let tol = if model.name() == "random" { 1e-10 } else { 1e-12 };
            let mut close = |iv: Interval, v: f64, s: f64| {
                let r = iv.width().max((iv.mid() - v).abs()) / s;
                worst = worst.max(r);
                r <= tol
            };
            for i in 0..n {
                for j in 0..n {
                    assert!(close(m[(i, j)], m_ref[(i, j)], scale), "{:?} vs {}", m[(i, j)], m_ref[(i, j)]);
                    for k in 0..n {
                        assert!(close(c[k][(i, j)], c_ref[k][(i, j)], scale));
                    }
                }
                let gs = 1.0 + g_ref.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                assert!(
                    close(g[i], g_ref[i], gs),
                    "{} G{i} {:?} vs {} ({})",
                    model.name(),
                    g[i],
                    g_ref[i],
                    g[i].width()
                );
                let ts = 1.0 + tau_ref.iter().fold(0.0f64, |a, b| a.max(b.abs()));
                assert!(close(tau[i], tau_ref[i], ts), "{:?} vs {}", tau[i], tau_ref[i]);
            }
        }
        eprintln!("{} ({n} joints): worst relative width {worst:.1e}", model.name());
    }
}
