//! The two published 2-link arms against their closed forms (reference/dynamics.md), to 1e-12.
mod common;
use common::*;
use proptest::prelude::*;
use rmc_dynamics::*;

fn slotine_li(q: &JointVector, qd: &JointVector) -> (JointMatrix, JointMatrix) {
    let (a1, a2) = (3.34, 0.97);
    let a3 = 2.0 * 1.0 * 0.6 * (30f64.to_radians()).cos();
    let a4 = 2.0 * 1.0 * 0.6 * (30f64.to_radians()).sin();
    let (s2, c2) = q[1].sin_cos();
    let mut m = JointMatrix::zeros();
    m[(0, 0)] = a1 + 2.0 * a3 * c2 + 2.0 * a4 * s2;
    m[(0, 1)] = a2 + a3 * c2 + a4 * s2;
    m[(1, 0)] = m[(0, 1)];
    m[(1, 1)] = a2;
    let h = a3 * s2 - a4 * c2;
    let mut c = JointMatrix::zeros();
    c[(0, 0)] = -h * qd[1];
    c[(0, 1)] = -h * (qd[0] + qd[1]);
    c[(1, 0)] = h * qd[0];
    (m, c)
}

fn kelly(q: &JointVector, qd: &JointVector) -> (JointMatrix, JointMatrix, JointVector) {
    let (l1, lc1, lc2, m1, m2, i1, i2, g) = (0.45, 0.091, 0.048, 23.902, 3.880, 1.266, 0.093, 9.81);
    let (s2, c2) = q[1].sin_cos();
    let mut m = JointMatrix::zeros();
    m[(0, 0)] = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
    m[(0, 1)] = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
    m[(1, 0)] = m[(0, 1)];
    m[(1, 1)] = m2 * lc2 * lc2 + i2;
    let k = -m2 * l1 * lc2 * s2;
    let mut c = JointMatrix::zeros();
    c[(0, 0)] = k * qd[1];
    c[(0, 1)] = k * (qd[0] + qd[1]);
    c[(1, 0)] = -k * qd[0];
    let mut gv = JointVector::zeros();
    gv[0] = (m1 * lc1 + m2 * l1) * g * q[0].sin() + m2 * lc2 * g * (q[0] + q[1]).sin();
    gv[1] = m2 * lc2 * g * (q[0] + q[1]).sin();
    (m, c, gv)
}

fn state() -> impl Strategy<Value = (JointVector, JointVector)> {
    (prop::array::uniform2(-3.2f64..3.2), prop::array::uniform2(-4.0f64..4.0))
        .prop_map(|(q, v)| (joint_vector(&q), joint_vector(&v)))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn slotine_li_matches_closed_form((q, qd) in state()) {
        let model = builtin("slotine-li-2link").unwrap();
        let mut ws = Workspace::new();
        let (m_ref, c_ref) = slotine_li(&q, &qd);
        let mut c = JointMatrix::zeros();
        coriolis_matrix(&model, &mut ws, &q, &qd, &mut c);
        prop_assert!(mat_diff(&mass_matrix(&model, &mut ws, &q), &m_ref, 2) < 1e-12);
        prop_assert!(mat_diff(&c, &c_ref, 2) < 1e-12, "C = {c:?} vs {c_ref:?}");
        prop_assert!(vec_diff(&gravity(&model, &mut ws, &q), &JointVector::zeros(), 2) < 1e-12);
    }

    #[test]
    fn kelly_matches_closed_form((q, qd) in state()) {
        let model = builtin("kelly-2link").unwrap();
        let mut ws = Workspace::new();
        let (m_ref, c_ref, g_ref) = kelly(&q, &qd);
        let mut c = JointMatrix::zeros();
        coriolis_matrix(&model, &mut ws, &q, &qd, &mut c);
        prop_assert!(mat_diff(&mass_matrix(&model, &mut ws, &q), &m_ref, 2) < 1e-12);
        prop_assert!(mat_diff(&c, &c_ref, 2) < 1e-12);
        prop_assert!(vec_diff(&gravity(&model, &mut ws, &q), &g_ref, 2) < 1e-12);
        // And the whole inverse dynamics.
        let qdd = joint_vector(&[0.7, -1.3]);
        let tau_ref = m_ref * qdd + c_ref * qd + g_ref;
        prop_assert!(vec_diff(&rnea(&model, &mut ws, &q, &qd, &qdd), &tau_ref, 2) < 1e-12);
    }

    #[test]
    fn kelly_with_armature_is_the_closed_form_plus_diag_a((q, qd) in state(), a in prop::array::uniform2(0.0f64..2.0)) {
        // A geared version of the arm: rotor inertias a_i on the diagonal of M, nothing in C or G.
        let model = builtin("kelly-2link").unwrap().with_armature(&a).unwrap();
        let mut ws = Workspace::new();
        let (mut m_ref, c_ref, g_ref) = kelly(&q, &qd);
        m_ref[(0, 0)] += a[0];
        m_ref[(1, 1)] += a[1];
        let mut c = JointMatrix::zeros();
        coriolis_matrix(&model, &mut ws, &q, &qd, &mut c);
        prop_assert!(mat_diff(&mass_matrix(&model, &mut ws, &q), &m_ref, 2) < 1e-12);
        prop_assert!(mat_diff(&c, &c_ref, 2) < 1e-12);
        let qdd = joint_vector(&[0.7, -1.3]);
        let tau_ref = m_ref * qdd + c_ref * qd + g_ref;
        prop_assert!(vec_diff(&rnea(&model, &mut ws, &q, &qd, &qdd), &tau_ref, 2) < 1e-12);
        prop_assert!(vec_diff(&forward_dynamics_aba(&model, &mut ws, &q, &qd, &tau_ref), &qdd, 2) < 1e-10);
    }
}
