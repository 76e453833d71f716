//! The checks of reference/dynamics.md as property tests over random states, for every built-in
//! model and for random synthetic chains (revolute and prismatic joints about arbitrary axes).
mod common;
use common::*;
use nalgebra::DMatrix;
use proptest::prelude::*;
use rmc_dynamics::spatial::rpy;
use rmc_dynamics::*;

/// Random chains of 1 to `max_joints` joints; each axis is a coordinate axis or arbitrary (the
/// algorithms have shortcuts for the coordinate axes); half the joints carry a random armature
/// (reflected rotor inertia) of up to 0.5 kg·m².
fn random_chain(max_joints: usize) -> impl Strategy<Value = Model> {
    let segment = (
        any::<bool>(),
        0..5usize,
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(-0.5f64..0.5),
        prop::array::uniform3(-3.2f64..3.2),
        0.1f64..5.0,
        prop::array::uniform3(-0.3f64..0.3),
        prop::array::uniform3(0.01f64..0.5),
        prop::array::uniform3(-1.0f64..1.0),
        prop_oneof![Just(0.0), 0.0f64..0.5],
    );
    prop::collection::vec(segment, 1..=max_joints).prop_map(|segs| {
        let segments: Vec<Segment> = segs
            .iter()
            .enumerate()
            .map(|(i, (prismatic, axis_kind, axis, xyz, ang, mass, com, moments, rot, armature))| {
                let mut a = match axis_kind {
                    0 => Vec3::x(),
                    1 => Vec3::y(),
                    2 => Vec3::z(),
                    _ => Vec3::new(axis[0], axis[1], axis[2]),
                };
                if a.norm() < 0.1 {
                    a = Vec3::z();
                }
                // A physically consistent inertia: principal moments from a box, rotated.
                let (x, y, z) = (moments[0], moments[1], moments[2]);
                let d = Mat3::from_diagonal(&Vec3::new(y * y + z * z, x * x + z * z, x * x + y * y)) * (*mass / 12.0);
                let r = rpy(rot[0], rot[1], rot[2]);
                Segment {
                    joint: format!("j{i}"),
                    kind: if *prismatic { SegmentJoint::Prismatic(a) } else { SegmentJoint::Revolute(a) },
                    origin: Transform::from_pose(&rpy(ang[0], ang[1], ang[2]), &Vec3::new(xyz[0], xyz[1], xyz[2])),
                    link: format!("l{i}"),
                    inertia: Inertia::from_com(*mass, &Vec3::new(com[0], com[1], com[2]), &(r * d * r.transpose())),
                    limits: JointLimits::default(),
                    dynamics: JointDynamics { armature: *armature, ..Default::default() },
                }
            })
            .collect();
        Model::from_segments("random", "base", &segments, Vec3::new(0.3, -1.0, -9.81)).unwrap()
    })
}

fn any_model() -> impl Strategy<Value = Model> {
    prop_oneof![
        2 => prop::sample::select(BUILTIN_NAMES).prop_map(|n| builtin(n).unwrap()),
        1 => random_chain(7),
    ]
}

fn vecs(model: &Model, k: usize, range: f64) -> impl Strategy<Value = Vec<JointVector>> + use<> {
    let n = model.dof();
    prop::collection::vec(prop::collection::vec(-range..range, n).prop_map(|v| joint_vector(&v)), k)
}

fn model_and_state() -> impl Strategy<Value = (Model, Vec<JointVector>)> {
    any_model().prop_flat_map(|m| {
        let s = vecs(&m, 4, 2.0);
        (Just(m), s)
    })
}

fn coriolis(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector) -> JointMatrix {
    let mut c = JointMatrix::zeros();
    coriolis_matrix(model, ws, q, qd, &mut c);
    c
}

fn scale(m: &JointMatrix) -> f64 {
    1.0 + m.abs().max()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn armature_adds_diag_a_to_m_and_nothing_to_c_or_g((model, s) in model_and_state(), seed in any::<u64>()) {
        // The same chain with fresh random armatures against none at all: M gains diag(a), the
        // inverse dynamics a∘q̈, the kinetic energy ½ Σ a q̇²; C and G do not change.
        let n = model.dof();
        let a: Vec<f64> = (0..n).map(|i| ((seed >> (4 * (i % 16))) & 0xF) as f64 * 0.05).collect();
        let with = model.with_armature(&a).unwrap();
        let without = model.with_armature(&vec![0.0; n]).unwrap();
        prop_assert_eq!(&with.armature().as_slice()[..n], &a[..]);
        let mut ws = Workspace::new();
        let (q, qd, qdd) = (s[0], s[1], s[2]);
        let diag = JointMatrix::from_diagonal(&joint_vector(&a));
        let (m1, m0) = (mass_matrix(&with, &mut ws, &q), mass_matrix(&without, &mut ws, &q));
        prop_assert!(mat_diff(&(m1 - m0), &diag, n) < 1e-12 * scale(&m1));
        let (mut p1, mut p0) = (JointMatrix::zeros(), JointMatrix::zeros());
        crba_portable(&with, &mut ws, &q, &mut p1);
        crba_portable(&without, &mut ws, &q, &mut p0);
        prop_assert!(mat_diff(&(p1 - p0), &diag, n) < 1e-12 * scale(&p1));
        prop_assert!(mat_diff(&coriolis(&with, &mut ws, &q, &qd), &coriolis(&without, &mut ws, &q, &qd), n) == 0.0);
        prop_assert!(vec_diff(&gravity(&with, &mut ws, &q), &gravity(&without, &mut ws, &q), n) == 0.0);
        let dtau = rnea(&with, &mut ws, &q, &qd, &qdd) - rnea(&without, &mut ws, &q, &qd, &qdd);
        prop_assert!(vec_diff(&dtau, &joint_vector(&a).component_mul(&qdd), n) < 1e-10 * (1.0 + dtau.abs().max()));
        let dt = kinetic_energy(&with, &mut ws, &q, &qd) - kinetic_energy(&without, &mut ws, &q, &qd);
        let expect: f64 = (0..n).map(|i| 0.5 * a[i] * qd[i] * qd[i]).sum();
        prop_assert!((dt - expect).abs() < 1e-10 * (1.0 + expect));
        // Θ carries the armature last, and with_parameters puts it back.
        let theta = with.parameters();
        prop_assert_eq!(theta.len(), 10 * (n + 1) + n);
        prop_assert_eq!(&theta[10 * (n + 1)..], &a[..]);
        let back = without.with_parameters(&theta).unwrap();
        prop_assert_eq!(back.armature(), with.armature());
    }

    #[test]
    fn crba_kernels_agree(model in prop_oneof![any_model(), random_chain(MAX_JOINTS)], seed in any::<u64>()) {
        // The AVX2 kernel and the portable one, each called explicitly (not whatever `crba`
        // picks): the same algorithm, rounded differently by the fused multiply-adds. A CPU
        // without AVX2 and FMA cannot run this comparison: it fails, it does not pass silently.
        let mut ws = Workspace::new();
        let n = model.dof();
        let q = joint_vector(&(0..n).map(|i| ((seed >> (i % 48)) % 6283) as f64 * 1e-3 - 3.1).collect::<Vec<_>>());
        let (mut fast, mut portable, mut picked) = (JointMatrix::zeros(), JointMatrix::zeros(), JointMatrix::zeros());
        prop_assert!(crba_avx2(&model, &mut ws, &q, &mut fast), "this CPU has no AVX2+FMA: the vector kernel cannot be compared");
        crba_portable(&model, &mut ws, &q, &mut portable);
        crba(&model, &mut ws, &q, &mut picked);
        prop_assert!(mat_diff(&picked, &fast, n) == 0.0, "crba picks the vector kernel on this CPU");
        prop_assert!(mat_diff(&fast, &portable, n) <= 1e-13 * scale(&portable), "{fast} vs {portable}");
        prop_assert!(mat_diff(&fast, &fast.transpose(), MAX_JOINTS) == 0.0);
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let m = mass_matrix(&model, &mut ws, &s[0]);
        prop_assert!(mat_diff(&m, &m.transpose(), n) == 0.0);
        let mut l = m;
        let mut b = s[1];
        prop_assert!(forward::cholesky_solve_in_place(&mut l, n, &mut b), "M not positive definite");
    }

    #[test]
    fn equation_of_motion_matches_rnea((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd, qdd) = (s[0], s[1], s[2]);
        let m = mass_matrix(&model, &mut ws, &q);
        let c = coriolis(&model, &mut ws, &q, &qd);
        let g = gravity(&model, &mut ws, &q);
        let tau = rnea(&model, &mut ws, &q, &qd, &qdd);
        let lhs = m * qdd + c * qd + g;
        prop_assert!(vec_diff(&lhs, &tau, n) < 1e-10 * (1.0 + tau.abs().max()));
        // C q̇ = RNEA(q, q̇, 0) − G
        let cq = bias(&model, &mut ws, &q, &qd) - g;
        prop_assert!(vec_diff(&(c * qd), &cq, n) < 1e-10 * (1.0 + cq.abs().max()));
    }

    #[test]
    fn mdot_equals_c_plus_ct((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd) = (s[0], s[1]);
        let mdot = mass_matrix_derivative(&model, &mut ws, &q, &qd);
        let c = coriolis(&model, &mut ws, &q, &qd);
        prop_assert!(mat_diff(&mdot, &(c + c.transpose()), n) < 1e-6 * scale(&mdot));
    }

    #[test]
    fn coriolis_is_symmetric_in_its_arguments((model, s) in model_and_state()) {
        // C(q, u) w = C(q, w) u
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, u, w) = (s[0], s[1], s[2]);
        let a = coriolis(&model, &mut ws, &q, &u) * w;
        let b = coriolis(&model, &mut ws, &q, &w) * u;
        prop_assert!(vec_diff(&a, &b, n) < 1e-10 * (1.0 + a.abs().max()));
    }

    #[test]
    fn coriolis_equals_christoffel_symbols_of_m((model, s) in model_and_state()) {
        // C_ij = Σ_k ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i) q̇_k, from finite differences of M.
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd) = (s[0], s[1]);
        let dm: Vec<JointMatrix> = (0..n).map(|k| mass_matrix_derivative(&model, &mut ws, &q, &unit(n, k))).collect();
        let mut c_ref = JointMatrix::zeros();
        for i in 0..n {
            for j in 0..n {
                c_ref[(i, j)] = (0..n).map(|k| 0.5 * (dm[k][(i, j)] + dm[j][(i, k)] - dm[i][(j, k)]) * qd[k]).sum();
            }
        }
        let c = coriolis(&model, &mut ws, &q, &qd);
        prop_assert!(mat_diff(&c, &c_ref, n) < 1e-6 * scale(&c_ref), "{c:?} vs {c_ref:?}");
    }

    #[test]
    fn modified_rnea_is_m_y_plus_c_x_plus_g((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd, x, y) = (s[0], s[1], s[2], s[3]);
        let m = mass_matrix(&model, &mut ws, &q);
        let c = coriolis(&model, &mut ws, &q, &qd);
        let g = gravity(&model, &mut ws, &q);
        let expect = m * y + c * x + g;
        let got = modified_rnea(&model, &mut ws, &q, &qd, &x, &y, Gravity::On);
        prop_assert!(vec_diff(&got, &expect, n) < 1e-10 * (1.0 + expect.abs().max()));
        let got = modified_rnea(&model, &mut ws, &q, &qd, &x, &y, Gravity::Off);
        prop_assert!(vec_diff(&got, &(expect - g), n) < 1e-10 * (1.0 + expect.abs().max()));
    }

    #[test]
    fn regressor_times_parameters_matches_the_algorithms((model, s) in model_and_state(), payload in 0.0f64..3.0) {
        let model = model.with_payload(payload, &Vec3::new(0.01, -0.02, 0.05), &(Mat3::identity() * 1e-3 * payload)).unwrap();
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd, x, y) = (s[0], s[1], s[2], s[3]);
        let mut yreg = DMatrix::zeros(n, model.parameter_count());
        regressor(&model, &mut ws, &q, &qd, &x, &y, &mut yreg).unwrap();
        let theta = nalgebra::DVector::from_vec(model.parameters());
        let lhs = &yreg * theta;
        let expect = modified_rnea(&model, &mut ws, &q, &qd, &x, &y, Gravity::On);
        for i in 0..n {
            prop_assert!((lhs[i] - expect[i]).abs() < 1e-10 * (1.0 + expect.abs().max()));
        }
    }

    #[test]
    fn forward_dynamics_inverts_inverse_dynamics((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd, qdd) = (s[0], s[1], s[2]);
        let tau = rnea(&model, &mut ws, &q, &qd, &qdd);
        let m = mass_matrix(&model, &mut ws, &q);
        let cond = {
            let e = m.fixed_view::<16, 16>(0, 0).clone_owned();
            let sub = e.view((0, 0), (n, n)).clone_owned().symmetric_eigenvalues();
            sub.max() / sub.min()
        };
        let tol = 1e-12 * cond * (1.0 + qdd.abs().max());
        prop_assert!(vec_diff(&forward_dynamics_aba(&model, &mut ws, &q, &qd, &tau), &qdd, n) < tol);
        prop_assert!(vec_diff(&forward_dynamics_cholesky(&model, &mut ws, &q, &qd, &tau), &qdd, n) < tol);
        prop_assert!(vec_diff(&forward_dynamics(&model, &mut ws, &q, &qd, &tau), &qdd, n) < tol);
    }

    #[test]
    fn energies_agree_with_m_and_g((model, s) in model_and_state()) {
        let mut ws = Workspace::new();
        let n = model.dof();
        let (q, qd) = (s[0], s[1]);
        let m = mass_matrix(&model, &mut ws, &q);
        let t = kinetic_energy(&model, &mut ws, &q, &qd);
        prop_assert!((t - 0.5 * qd.dot(&(m * qd))).abs() < 1e-10 * (1.0 + t));
        // ∂U/∂q = G
        let g = gravity(&model, &mut ws, &q);
        for k in 0..n {
            let h = 1e-6;
            let e = unit(n, k);
            let du = (potential_energy(&model, &mut ws, &(q + e * h)) - potential_energy(&model, &mut ws, &(q - e * h))) / (2.0 * h);
            prop_assert!((du - g[k]).abs() < 1e-6 * (1.0 + g.abs().max()));
        }
    }
}

/// RK4 step of the unforced, frictionless arm.
fn rk4(model: &Model, ws: &mut Workspace, q: &mut JointVector, qd: &mut JointVector, dt: f64) {
    let zero = JointVector::zeros();
    let f = |ws: &mut Workspace, q: &JointVector, v: &JointVector| forward_dynamics(model, ws, q, v, &zero);
    let (q0, v0) = (*q, *qd);
    let a1 = f(ws, &q0, &v0);
    let (q2, v2) = (q0 + v0 * (dt / 2.0), v0 + a1 * (dt / 2.0));
    let a2 = f(ws, &q2, &v2);
    let (q3, v3) = (q0 + v2 * (dt / 2.0), v0 + a2 * (dt / 2.0));
    let a3 = f(ws, &q3, &v3);
    let (q4, v4) = (q0 + v3 * dt, v0 + a3 * dt);
    let a4 = f(ws, &q4, &v4);
    *q = q0 + (v0 + v2 * 2.0 + v3 * 2.0 + v4) * (dt / 6.0);
    *qd = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (dt / 6.0);
}

fn energy_drift(model: &Model, dt: f64, t_end: f64) -> f64 {
    let mut ws = Workspace::new();
    let n = model.dof();
    let mut q = joint_vector(&[0.4, -0.7, 0.3, -1.2, 0.5, 1.0, -0.3][..n]);
    let mut qd = joint_vector(&[0.5, -0.3, 0.8, 0.2, -0.6, 0.4, 0.1][..n]);
    let e0 = kinetic_energy(model, &mut ws, &q, &qd) + potential_energy(model, &mut ws, &q);
    let steps = (t_end / dt).round() as usize;
    let mut worst: f64 = 0.0;
    for _ in 0..steps {
        rk4(model, &mut ws, &mut q, &mut qd, dt);
        let e = kinetic_energy(model, &mut ws, &q, &qd) + potential_energy(model, &mut ws, &q);
        worst = worst.max((e - e0).abs());
    }
    worst
}

#[test]
fn unforced_arm_conserves_energy_to_fourth_order() {
    for name in BUILTIN_NAMES {
        let model = builtin(name).unwrap();
        let coarse = energy_drift(&model, 2e-3, 0.5);
        let fine = energy_drift(&model, 1e-3, 0.5);
        assert!(fine < 1e-5, "{name}: energy drift {fine} J");
        // Halving the step divides the error by ~2⁴ for RK4 (allow for round-off floor).
        assert!(fine < coarse / 8.0 || fine < 1e-11, "{name}: drift {coarse} J → {fine} J is not 4th order");
    }
}

#[test]
fn an_arm_with_armature_conserves_energy() {
    // The rotors' kinetic energy ½ Σ a q̇² is part of the conserved total.
    let kelly = builtin("kelly-2link").unwrap().with_armature(&[0.8, 0.3]).unwrap();
    let slotine = builtin("slotine-li-2link").unwrap().with_armature(&[2.0, 0.01]).unwrap();
    for model in [kelly, slotine] {
        let coarse = energy_drift(&model, 2e-3, 0.5);
        let fine = energy_drift(&model, 1e-3, 0.5);
        assert!(fine < 1e-6, "{}: energy drift {fine} J", model.name());
        assert!(fine < coarse / 8.0 || fine < 1e-11, "{}: drift {coarse} J → {fine} J is not 4th order", model.name());
    }
}

#[test]
fn armature_must_be_finite_and_non_negative() {
    let model = builtin("kelly-2link").unwrap();
    let e = model.with_armature(&[0.1, -0.2]).unwrap_err().to_string();
    assert!(e.contains("joint 'elbow'"), "{e}");
    assert!(e.contains("armature") && e.contains("≥ 0"), "{e}");
    let e = model.with_armature(&[0.1]).unwrap_err().to_string();
    assert!(e.contains("armature") && e.contains("2 values"), "{e}");
    let mut theta = model.parameters();
    let last = theta.len() - 1;
    theta[last] = f64::NAN;
    let e = model.with_parameters(&theta).unwrap_err().to_string();
    assert!(e.contains("armature of joint") && e.contains("finite"), "{e}");
    let e = model.with_parameters(&theta[..last]).unwrap_err().to_string();
    assert!(e.contains("one armature per joint"), "{e}");
}

#[test]
fn cholesky_forward_dynamics_is_nan_where_m_is_singular() {
    // A point mass on the first joint's axis: M₁₁ = 0, so M is singular.
    let segment = Segment {
        joint: "j".into(),
        kind: SegmentJoint::Revolute(Vec3::z()),
        origin: Transform::identity(),
        link: "l".into(),
        inertia: Inertia::from_com(1.0, &Vec3::zeros(), &Mat3::zeros()),
        limits: JointLimits::default(),
        dynamics: JointDynamics::default(),
    };
    let model = Model::from_segments("point", "base", &[segment], Vec3::new(0.0, 0.0, -9.81)).unwrap();
    let mut ws = Workspace::new();
    let zero = joint_vector(&[0.0]);
    let tau = joint_vector(&[1.0]);
    assert!(forward_dynamics_cholesky(&model, &mut ws, &zero, &zero, &tau)[0].is_nan());
    // The fallback (ABA) divides by the same zero: no finite answer exists.
    assert!(!forward_dynamics(&model, &mut ws, &zero, &zero, &tau)[0].is_finite());
}
