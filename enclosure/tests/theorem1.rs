//! Theorem 1's bounds against today's guaranteed path (`rmc_control::certificate::model_bounds`,
//! grid + Bernstein on ≤ 2 revolute joints) for the two 2-link built-ins, and validity against
//! random plants of Ψ for the 2-link arms and the UR5 (short budget, not converged: still valid).
mod common;
use common::*;
use rmc_control::Trajectory;
use rmc_control::certificate::model_bounds;
use rmc_dynamics::*;
use rmc_enclosure::theorem1::*;
use rmc_enclosure::{Interval, ThetaBox};
use std::time::Duration;

/// Boxes of q_d, q̇_d, q̈_d over `[jδ, (j+1)δ]`: the sample at `jδ` widened by the per-joint
/// suprema of the next derivative times δ (exact suprema from `joint_extrema`).
pub fn trajectory_boxes(traj: &Trajectory, horizon: f64, delta: f64) -> Vec<TrajectoryBox> {
    let e = traj.joint_extrema();
    let n = traj.dof();
    let steps = (horizon / delta).ceil() as usize;
    (0..steps)
        .map(|j| {
            let d = traj.sample(j as f64 * delta);
            TrajectoryBox {
                q: (0..n).map(|i| Interval::centered(d.q[i], e[i][1] * delta)).collect(),
                qd: (0..n).map(|i| Interval::centered(d.qd[i], e[i][2] * delta)).collect(),
                qdd: (0..n).map(|i| Interval::symmetric(e[i][2])).collect(),
            }
        })
        .collect()
}

fn setup(name: &str) -> (Model, ParameterBox, Model, Trajectory) {
    let base = builtin(name).unwrap();
    let mut psi = ParameterBox::around(&base, 0.1, 0.005, 0.1).unwrap();
    let traj = if name == "slotine-li-2link" {
        Trajectory::slotine_li()
    } else if name == "kelly-2link" {
        psi.payload =
            Some(PayloadBox { mass: (0.0, 1.0), com_center: Vec3::new(0.0, 0.0, -0.45), com_half: 0.01, radius: 0.03 });
        Trajectory::Sinusoid {
            offset: vec![0.0; 2],
            amplitude: vec![0.8, 1.0],
            omega: vec![1.5, 3.1],
            phase: vec![0.0; 2],
        }
    } else {
        let n = base.dof();
        Trajectory::Sinusoid {
            offset: vec![0.2; n],
            amplitude: vec![0.3; n],
            omega: (0..n).map(|i| 1.0 + 0.3 * i as f64).collect(),
            phase: vec![0.0; n],
        }
    };
    let nominal = psi.midpoint(&base).unwrap();
    (base, psi, nominal, traj)
}

fn ours(base: &Model, psi: &ParameterBox, nominal: &Model, traj: &Trajectory, budget: f64) -> Theorem1Bounds {
    let (lo, hi) = psi.theta_interval(base);
    let theta = ThetaBox::from_bounds(base, &lo, &hi).unwrap();
    let theta0 = ThetaBox::of_model(nominal);
    let floor = theta_floor(base, psi, None);
    let config = configuration_box(base).unwrap();
    let boxes = trajectory_boxes(traj, 4.0, 0.01);
    let opts = Theorem1Options { tol: 0.01, time_budget: Duration::from_secs_f64(budget), ..Default::default() };
    theorem1_bounds(base, &theta, &theta0, Some(&floor), &config, &boxes, &opts).unwrap()
}

/// The worst ρ's reached by 3000 random plants of Ψ at random configurations and trajectory
/// times (as control/tests/certificate.rs samples them).
fn sampled_worst(base: &Model, psi: &ParameterBox, nominal: &Model, traj: &Trajectory) -> [f64; 6] {
    let n = base.dof();
    let mut rng = Rng(77);
    let config = configuration_box(base).unwrap();
    let mut worst = [0.0f64, 0.0, 0.0, 0.0, 0.0, f64::INFINITY];
    for _ in 0..3000 {
        let u: Vec<f64> = (0..psi.dimension())
            .map(|_| if rng.unit() < 0.3 { (rng.unit() > 0.5) as u8 as f64 } else { rng.unit() })
            .collect();
        let plant = psi.at(base, &u).unwrap();
        let q = rng.in_box(&config);
        let d = traj.sample(4.0 * rng.unit());
        let qd: Vec<f64> = (0..n).map(|i| d.q[i]).collect();
        let (m, c, g) = reference(&plant, &q);
        let (m0, c0, g0) = reference(nominal, &qd);
        let spec = |a: &nalgebra::DMatrix<f64>| a.clone().svd(false, false).singular_values.max();
        worst[0] = worst[0].max(spec(&(&m - &m0)));
        worst[1] = worst[1].max(c.iter().map(spec).sum());
        worst[2] = worst[2].max(c0.iter().map(spec).sum());
        let dg: f64 = g.iter().zip(&g0).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
        worst[3] = worst[3].max(dg);
        let ev = m.clone().symmetric_eigenvalues();
        worst[4] = worst[4].max(ev.max());
        worst[5] = worst[5].min(ev.min());
    }
    worst
}

fn check_valid(b: &Theorem1Bounds, w: &[f64; 6], name: &str) {
    let v = [b.rho11, b.rho12, b.rho13, b.rho14, b.sigma_max];
    for k in 0..5 {
        assert!(v[k] >= w[k], "{name}: bound {k} = {} below the sampled {}", v[k], w[k]);
    }
    assert!(b.sigma_min <= w[5], "{name}: σmin bound {} above the sampled {}", b.sigma_min, w[5]);
    assert!(b.guaranteed);
}

#[test]
fn two_link_bounds_agree_with_todays_guaranteed_path() {
    for name in ["kelly-2link", "slotine-li-2link"] {
        let (base, psi, nominal, traj) = setup(name);
        let today = model_bounds(&base, &nominal, &psi, &traj, 0.001, 4.0);
        assert!(today.guaranteed);
        let b = ours(&base, &psi, &nominal, &traj, 5.0);
        let w = sampled_worst(&base, &psi, &nominal, &traj);
        eprintln!(
            "{name}: ours ρ11 {:.5} ρ12 {:.5} ρ13 {:.5} ρ14 {:.5} σmax {:.5} σmin {:.5} ({:.2} s, converged {:?})",
            b.rho11,
            b.rho12,
            b.rho13,
            b.rho14,
            b.sigma_max,
            b.sigma_min,
            b.elapsed.as_secs_f64(),
            b.converged
        );
        eprintln!(
            "{name}: today ρ11 {:.5} ρ12 {:.5} ρ13 {:.5} ρ14 {:.5} σmax {:.5} σmin {:.5}",
            today.rho11, today.rho12, today.rho13, today.rho14, today.sigma_max, today.sigma_min
        );
        eprintln!(
            "{name}: sampled worst ρ11 {:.5} ρ12 {:.5} ρ13 {:.5} ρ14 {:.5} σmax {:.5} σmin {:.5}",
            w[0], w[1], w[2], w[3], w[4], w[5]
        );
        check_valid(&b, &w, name);
        // ρ12, ρ13, ρ14, σmax reach 1 %; σmin (and with it ρ11) rests on the rotational floor
        // of Ψ, which no plant attains, so its gap to the sampled σmin at Θ0 stays ~2 %.
        assert!(b.converged[1] && b.converged[2] && b.converged[3] && b.converged[4], "{name}: {:?}", b.converged);
        // Same definitions: within 10 % of today's values, or tighter.
        let pairs = [
            (b.rho11, today.rho11),
            (b.rho12, today.rho12),
            (b.rho13, today.rho13),
            (b.rho14, today.rho14),
            (b.sigma_max, today.sigma_max),
        ];
        for (k, (a, t)) in pairs.iter().enumerate() {
            assert!(*a <= 1.1 * t + 1e-9, "{name} #{k}: {a} vs today {t}");
            assert!(*a >= 0.5 * t, "{name} #{k}: {a} much below today {t}: a definition differs");
        }
        assert!(b.sigma_min >= 0.9 * today.sigma_min - 1e-9, "{name}: σmin {} vs {}", b.sigma_min, today.sigma_min);
    }
}

#[test]
fn six_joint_bounds_within_a_short_budget_are_valid() {
    let (base, psi, nominal, traj) = setup("ur5");
    let b = ours(&base, &psi, &nominal, &traj, 1.5);
    let w = sampled_worst(&base, &psi, &nominal, &traj);
    eprintln!("ur5 (1.5 s): {:?}", [b.rho11, b.rho12, b.rho13, b.rho14, b.sigma_max, b.sigma_min]);
    eprintln!("ur5 sampled worst: {w:?}");
    check_valid(&b, &w, "ur5");
    assert!(b.parts.m_max.bound >= b.parts.m_max.best_sampled && b.parts.m_min.bound <= b.parts.m_min.best_sampled);
}

#[test]
fn unbounded_prismatic_joints_are_refused() {
    let mut rng = Rng(5);
    loop {
        let m = random_chain(&mut rng, 3);
        if m.joints().iter().any(|j| j.kind == JointKind::Prismatic) {
            assert!(matches!(configuration_box(&m), Err(rmc_enclosure::EnclosureError::Unbounded { .. })));
            break;
        }
    }
}
