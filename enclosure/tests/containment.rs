//! Every value `dynamics` computes at a state inside a box, for a plant whose parameters lie in
//! the Θ box, lies inside the enclosure: M, every C_k, G, the inverse dynamics, the mismatch
//! `M(q;Θ) − M(q;Θ0)`, and the q-Jacobians. Built-in models and random chains of 1–8
//! revolute/prismatic joints; several thousand states.
//!
//! The f64 reference carries its own rounding error, so a value counts as inside when its
//! distance to the interval is at most `1e-12 × scale` (scale: the largest entry): an enclosure
//! wrong by more than that fails.
mod common;
use common::*;
use rmc_dynamics::{Gravity, Model, ParameterBox};
use rmc_enclosure::chain::{self, Chain, Params};
use rmc_enclosure::*;

fn dist(iv: Interval, v: f64) -> f64 {
    if iv.contains(v) { 0.0 } else { (iv.lo() - v).max(v - iv.hi()) }
}

fn theta_of(model: &Model) -> (ParameterBox, ThetaBox) {
    let psi = ParameterBox::around(model, 0.1, 0.01, 0.1).unwrap();
    let (lo, hi) = psi.theta_interval(model);
    (psi.clone(), ThetaBox::from_bounds(model, &lo, &hi).unwrap())
}

#[test]
fn sampled_states_and_plants_lie_inside_the_enclosures() {
    let mut rng = Rng(31);
    let mut states = 0usize;
    for model in models(&mut rng, 24) {
        let n = model.dof();
        let (psi, theta) = theta_of(&model);
        let nominal = psi.midpoint(&model).unwrap();
        let mismatch = theta.minus(&ThetaBox::of_model(&nominal));
        for b in 0..6 {
            let half = [0.02, 0.1, 0.3, 1.0, 3.2, 0.0][b];
            let qb = random_box(&mut rng, n, 3.0, half);
            let qdb = random_box(&mut rng, n, 2.0, half.min(0.5));
            let qddb = random_box(&mut rng, n, 2.0, half.min(0.5));
            let m = mass_matrix(&model, &qb, &theta).unwrap();
            let mc = mass_matrix_centered(&model, &qb, &theta).unwrap();
            let dmm = mass_matrix(&model, &qb, &mismatch).unwrap();
            let c = christoffel(&model, &qb, &theta).unwrap();
            let cc = christoffel_centered(&model, &qb, &theta).unwrap();
            let g = gravity(&model, &qb, &theta).unwrap();
            let gc = gravity_centered(&model, &qb, &theta).unwrap();
            let tau = inverse_dynamics(&model, &qb, &qdb, &qddb, &theta, Gravity::On).unwrap();
            let cor = coriolis(&model, &qb, &qdb, &theta).unwrap();
            // The affine forms (each intersected with the natural one, so the raw affine
            // enclosure is checked through `ma` etc. only where it is the tighter: that is where
            // an error would show).
            let ma = mass_matrix_affine(&model, &qb, &theta).unwrap();
            let dma = mass_matrix_affine(&model, &qb, &mismatch).unwrap();
            let ca = christoffel_affine(&model, &qb, &theta).unwrap();
            // The pair evaluated at once is the two evaluated apart, bit for bit, and C(q, q̇)
            // formed from the natural C_k is `coriolis`'s enclosure.
            let (ca2, cn) = christoffel_affine_and_natural(&model, &qb, &theta).unwrap();
            assert_eq!((&ca2, &cn), (&ca, &c), "{}", model.name());
            assert_eq!(coriolis_of(&cn, &qdb), coriolis(&model, &qb, &qdb, &theta).unwrap(), "{}", model.name());
            let ga = gravity_affine(&model, &qb, &theta).unwrap();
            let taua = inverse_dynamics_affine(&model, &qb, &qdb, &qddb, &theta, Gravity::On).unwrap();
            for _ in 0..30 {
                let u: Vec<f64> = (0..psi.dimension()).map(|_| rng.unit()).collect();
                let plant = psi.at(&model, &u).unwrap();
                let q = rng.in_box(&qb);
                let (qd, qdd) = (rng.in_box(&qdb), rng.in_box(&qddb));
                let (m_ref, c_ref, g_ref) = reference(&plant, &q);
                let (m_nom, _, _) = reference(&nominal, &q);
                let tau_ref = reference_rnea(&plant, &q, &qd, &qdd);
                let s = 1.0 + m_ref.abs().max();
                let tol = 1e-12 * s;
                for i in 0..n {
                    for j in 0..n {
                        assert!(dist(m[(i, j)], m_ref[(i, j)]) <= tol, "{} M{i}{j}", model.name());
                        assert!(dist(mc[(i, j)], m_ref[(i, j)]) <= tol, "{} Mc{i}{j}", model.name());
                        assert!(dist(ma[(i, j)], m_ref[(i, j)]) <= tol, "{} Ma{i}{j}", model.name());
                        let dm = m_ref[(i, j)] - m_nom[(i, j)];
                        assert!(dist(dmm[(i, j)], dm) <= tol, "{} ΔM{i}{j} {:?} {dm}", model.name(), dmm[(i, j)]);
                        assert!(dist(dma[(i, j)], dm) <= tol, "{} ΔMa{i}{j} {:?} {dm}", model.name(), dma[(i, j)]);
                        let mut cq = 0.0;
                        for k in 0..n {
                            assert!(dist(c[k][(i, j)], c_ref[k][(i, j)]) <= tol, "{} C{k}", model.name());
                            assert!(dist(cc[k][(i, j)], c_ref[k][(i, j)]) <= tol, "{} Cc{k}", model.name());
                            assert!(dist(ca[k][(i, j)], c_ref[k][(i, j)]) <= tol, "{} Ca{k}", model.name());
                            cq += c_ref[k][(i, j)] * qd[k];
                        }
                        assert!(dist(cor[(i, j)], cq) <= tol * (1.0 + half), "{} C(q,q̇)", model.name());
                    }
                    let gs = 1e-12 * (1.0 + g_ref.iter().fold(0.0f64, |a, b| a.max(b.abs())));
                    assert!(dist(g[i], g_ref[i]) <= gs && dist(gc[i], g_ref[i]) <= gs, "{} G{i}", model.name());
                    assert!(dist(ga[i], g_ref[i]) <= gs, "{} Ga{i}", model.name());
                    let ts = 1e-12 * (1.0 + tau_ref.iter().fold(0.0f64, |a, b| a.max(b.abs())));
                    assert!(dist(tau[i], tau_ref[i]) <= ts, "{} τ{i} {:?} {}", model.name(), tau[i], tau_ref[i]);
                    assert!(dist(taua[i], tau_ref[i]) <= ts, "{} τa{i} {:?} {}", model.name(), taua[i], tau_ref[i]);
                }
                states += 1;
            }
        }
    }
    eprintln!("{states} states checked");
    assert!(states >= 5000);
}

/// Central difference of `f` along `e_k`.
fn fd(f: &dyn Fn(&[f64]) -> Vec<f64>, x: &[f64], k: usize, h: f64) -> Vec<f64> {
    let (mut a, mut b) = (x.to_vec(), x.to_vec());
    a[k] += h;
    b[k] -= h;
    f(&a).iter().zip(f(&b)).map(|(p, m)| (p - m) / (2.0 * h)).collect()
}

#[test]
fn jacobian_enclosures_contain_the_derivatives() {
    // Two stages: the point derivative of the generic code (Dual<f64>) agrees with a central
    // difference of `dynamics` (h = 1e-6, tolerance 1e-6 relative: the truncation and rounding
    // errors are ~1e-10), and the interval Jacobian over the box contains that derivative at
    // every sampled point (tolerance 1e-12 relative: rounding only).
    let mut rng = Rng(32);
    let mut states = 0;
    for model in models(&mut rng, 16) {
        let n = model.dof();
        let chain = Chain::new(&model);
        let (psi, theta) = theta_of(&model);
        for _ in 0..4 {
            let qb = random_box(&mut rng, n, 3.0, 0.2);
            let qdb = random_box(&mut rng, n, 2.0, 0.2);
            let qddb = random_box(&mut rng, n, 2.0, 0.2);
            let jq = inverse_dynamics_jacobian_q(&model, &qb, &qdb, &qddb, &theta, Gravity::On).unwrap();
            let jqd = inverse_dynamics_jacobian_qd(&model, &qb, &qdb, &qddb, &theta, Gravity::On).unwrap();
            let jg = gravity_jacobian_q(&model, &qb, &theta).unwrap();
            let jm = mass_matrix_jacobian_q(&model, &qb, &theta).unwrap();
            for _ in 0..10 {
                let u: Vec<f64> = (0..psi.dimension()).map(|_| rng.unit()).collect();
                let plant = psi.at(&model, &u).unwrap();
                let th = Params::<f64>::of_model(&plant);
                let q = rng.in_box(&qb);
                let (qd, qdd) = (rng.in_box(&qdb), rng.in_box(&qddb));
                let scale = 1.0 + reference_rnea(&plant, &q, &qd, &qdd).iter().fold(0.0f64, |a, b| a.max(b.abs()));
                for k in 0..n {
                    let fq = |x: &[f64]| reference_rnea(&plant, x, &qd, &qdd);
                    let fqd = |x: &[f64]| reference_rnea(&plant, &q, x, &qdd);
                    let fdq = fd(&fq, &q, k, 1e-6);
                    let fdqd = fd(&fqd, &qd, k, 1e-6);
                    let seeded = |x: &[f64], at: usize| -> Vec<Dual<f64, 16>> {
                        x.iter()
                            .enumerate()
                            .map(|(i, &v)| if i == at { Dual::variable(v, 0) } else { Dual::constant(v) })
                            .collect()
                    };
                    let cst = |x: &[f64]| -> Vec<Dual<f64, 16>> { x.iter().map(|&v| Dual::constant(v)).collect() };
                    let dq = chain::inverse_dynamics(&chain, &seeded(&q, k), &cst(&qd), &cst(&qdd), &th, true).unwrap();
                    let dqd =
                        chain::inverse_dynamics(&chain, &cst(&q), &seeded(&qd, k), &cst(&qdd), &th, true).unwrap();
                    let dg = chain::gravity(&chain, &seeded(&q, k), &th).unwrap();
                    let dm = chain::mass_matrix(&chain, &seeded(&q, k), &th).unwrap();
                    for i in 0..n {
                        assert!((dq[i].d[0] - fdq[i]).abs() <= 1e-6 * scale, "{} ∂τ{i}/∂q{k}", model.name());
                        assert!((dqd[i].d[0] - fdqd[i]).abs() <= 1e-6 * scale, "{} ∂τ{i}/∂q̇{k}", model.name());
                        assert!(dist(jq[(i, k)], dq[i].d[0]) <= 1e-12 * scale, "{} Jq {i}{k}", model.name());
                        assert!(dist(jqd[(i, k)], dqd[i].d[0]) <= 1e-12 * scale, "{} Jqd {i}{k}", model.name());
                        assert!(dist(jg[(i, k)], dg[i].d[0]) <= 1e-12 * scale, "{} JG {i}{k}", model.name());
                        for j in 0..n {
                            assert!(dist(jm[k][(i, j)], dm[i * n + j].d[0]) <= 1e-12 * scale, "{} ∂M", model.name());
                        }
                    }
                }
                states += 1;
            }
        }
    }
    assert!(states >= 500);
}

#[test]
fn christoffel_jacobian_contains_the_second_derivative() {
    // ∂C_m/∂q_k against a central difference of the C_k of `dynamics` (truncation ~h²).
    let mut rng = Rng(33);
    for model in models(&mut rng, 6) {
        let n = model.dof();
        let theta = ThetaBox::of_model(&model);
        let qb = random_box(&mut rng, n, 3.0, 0.1);
        let jc = christoffel_jacobian_q(&model, &qb, &theta).unwrap();
        for _ in 0..5 {
            let q = rng.in_box(&qb);
            for k in 0..n {
                let (mut a, mut b) = (q.clone(), q.clone());
                a[k] += 1e-6;
                b[k] -= 1e-6;
                let (_, ca, _) = reference(&model, &a);
                let (_, cb, _) = reference(&model, &b);
                let s = 1.0 + ca.iter().fold(0.0f64, |x, c| x.max(c.abs().max()));
                for m in 0..n {
                    for i in 0..n {
                        for j in 0..n {
                            let d = (ca[m][(i, j)] - cb[m][(i, j)]) / 2e-6;
                            assert!(dist(jc[m][k][(i, j)], d) <= 1e-6 * s, "{} ∂C{m}/∂q{k}", model.name());
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn invalid_inputs_are_errors_not_panics() {
    let model = rmc_dynamics::builtin("panda").unwrap();
    let theta = ThetaBox::of_model(&model);
    let short = point_box(&[0.0; 3]);
    assert!(matches!(mass_matrix(&model, &short, &theta), Err(EnclosureError::Length { .. })));
    let mut q = point_box(&[0.0; 7]);
    q[2] = Interval::ENTIRE;
    assert!(matches!(christoffel(&model, &q, &theta), Err(EnclosureError::NotFinite { what: "q", index: 2 })));
    assert!(ThetaBox::from_bounds(&model, &[0.0; 5], &[0.0; 5]).is_err());
    assert!(ThetaBox::from_bounds(&model, &[1.0; 70], &[0.0; 70]).is_err());
    assert!(ThetaBox::of_model(&model).with_armature(vec![Interval::ZERO; 2]).is_err());
}

#[test]
fn the_generic_algorithms_refuse_wrong_lengths() {
    let model = rmc_dynamics::builtin("ur5").unwrap();
    let chain = Chain::new(&model);
    let th = Params::<f64>::of_model(&model);
    let q = vec![0.1; 6];
    assert!(chain::mass_matrix(&chain, &q[..4], &th).is_err());
    assert!(chain::inverse_dynamics(&chain, &q, &q[..5], &q, &th, true).is_err());
    let short = Params { bodies: th.bodies[..3].to_vec(), armature: th.armature.clone() };
    assert!(chain::christoffel(&chain, &q, &short).is_err());
    assert!(chain::gravity_form_gradient(&chain, &q, &q[..2]).is_err());
    assert!(chain::mass_matrix(&chain, &q, &th).is_ok());
}

#[test]
fn armature_adds_to_the_diagonal_and_to_the_torque() {
    // M_ii += a_i, τ_i += a_i q̈_i, with an interval armature.
    let mut rng = Rng(34);
    for model in models(&mut rng, 4) {
        let n = model.dof();
        // The reference without any armature of its own (the built-in Panda has 0.1 per joint).
        let model = model.with_armature(&vec![0.0; n]).unwrap();
        let arm: Vec<Interval> =
            (0..n).map(|i| Interval::new(0.1 + 0.01 * i as f64, 0.2 + 0.01 * i as f64).unwrap()).collect();
        let theta = ThetaBox::of_model(&model).with_armature(arm.clone()).unwrap();
        let qb = random_box(&mut rng, n, 2.0, 0.1);
        let qdb = random_box(&mut rng, n, 1.0, 0.1);
        let qddb = random_box(&mut rng, n, 1.0, 0.1);
        let m = mass_matrix(&model, &qb, &theta).unwrap();
        let tau = inverse_dynamics(&model, &qb, &qdb, &qddb, &theta, Gravity::On).unwrap();
        for _ in 0..50 {
            let q = rng.in_box(&qb);
            let (qd, qdd) = (rng.in_box(&qdb), rng.in_box(&qddb));
            let a: Vec<f64> = rng.in_box(&arm);
            let (m_ref, _, _) = reference(&model, &q);
            let t_ref = reference_rnea(&model, &q, &qd, &qdd);
            let tol = 1e-12 * (1.0 + m_ref.abs().max() + t_ref.iter().fold(0.0f64, |x, y| x.max(y.abs())));
            for i in 0..n {
                assert!(dist(m[(i, i)], m_ref[(i, i)] + a[i]) <= tol, "{} M{i}{i}", model.name());
                assert!(dist(tau[i], t_ref[i] + a[i] * qdd[i]) <= tol, "{} τ{i}", model.name());
            }
        }
    }
}

/// The chain algorithms in affine arithmetic, without the intersection with the natural form
/// that the `*_affine` functions apply: M, every `C_k` and G contain the values at sampled
/// states and plants, on boxes from 0.01 to 1 rad.
#[test]
fn raw_affine_chain_enclosures_contain_the_values() {
    let mut rng = Rng(33);
    let mut states = 0usize;
    for model in models(&mut rng, 16) {
        let n = model.dof();
        let chain = Chain::new(&model);
        let (psi, theta) = theta_of(&model);
        for half in [0.01, 0.1, 0.3, 1.0] {
            let qb = random_box(&mut rng, n, 3.0, half);
            let qa: Vec<Affine<{ rmc_dynamics::MAX_JOINTS }>> =
                qb.iter().enumerate().map(|(i, &x)| Affine::variable(x, i)).collect();
            let m = chain::mass_matrix(&chain, &qa, &theta).unwrap();
            let c = chain::christoffel(&chain, &qa, &theta).unwrap();
            let g = chain::gravity(&chain, &qa, &theta).unwrap();
            for _ in 0..20 {
                let u: Vec<f64> = (0..psi.dimension()).map(|_| rng.unit()).collect();
                let plant = psi.at(&model, &u).unwrap();
                let q = rng.in_box(&qb);
                let (m_ref, c_ref, g_ref) = reference(&plant, &q);
                let tol = 1e-12 * (1.0 + m_ref.abs().max());
                let gs = 1e-12 * (1.0 + g_ref.iter().fold(0.0f64, |a, b| a.max(b.abs())));
                for i in 0..n {
                    assert!(dist(g[i].to_interval(), g_ref[i]) <= gs, "{} G{i}", model.name());
                    for j in 0..n {
                        assert!(dist(m[i * n + j].to_interval(), m_ref[(i, j)]) <= tol, "{} M{i}{j}", model.name());
                        for k in 0..n {
                            assert!(
                                dist(c[k][i * n + j].to_interval(), c_ref[k][(i, j)]) <= tol,
                                "{} C{k}",
                                model.name()
                            );
                        }
                    }
                }
                states += 1;
            }
        }
    }
    assert!(states >= 1000, "{states}");
}
