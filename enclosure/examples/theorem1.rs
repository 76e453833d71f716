//! Theorem 1's rigorous model bounds for the four built-ins, beside today's values where
//! today's path is guaranteed (2-link arms) and the sampled estimate otherwise:
//! `cargo run --release -p rmc-enclosure --example theorem1 [budget_s] [sequential]`.
use rmc_control::Trajectory;
use rmc_control::certificate::model_bounds;
use rmc_dynamics::*;
use rmc_enclosure::theorem1::*;
use rmc_enclosure::{Interval, ThetaBox};
use std::time::Duration;

fn trajectory_boxes(traj: &Trajectory, horizon: f64, delta: f64) -> Vec<TrajectoryBox> {
    let e = traj.joint_extrema();
    let n = traj.dof();
    (0..(horizon / delta).ceil() as usize)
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

/// The built-in robot `name`, its Ψ (±10 % mass/inertia, ±5 mm com; Kelly's arm with a payload
/// of up to 1 kg) and the trajectory of its run.
fn scenario(name: &str) -> (Model, ParameterBox, Trajectory) {
    let base = builtin(name).unwrap();
    let n = base.dof();
    let mut psi = ParameterBox::around(&base, 0.1, 0.005, 0.1).unwrap();
    let traj = match name {
        "slotine-li-2link" => Trajectory::slotine_li(),
        "kelly-2link" => {
            psi.payload = Some(PayloadBox {
                mass: (0.0, 1.0),
                com_center: Vec3::new(0.0, 0.0, -0.45),
                com_half: 0.01,
                radius: 0.03,
            });
            Trajectory::Sinusoid {
                offset: vec![0.0; 2],
                amplitude: vec![0.8, 1.0],
                omega: vec![1.5, 3.1],
                phase: vec![0.0; 2],
            }
        }
        _ => Trajectory::Sinusoid {
            offset: base.joints().iter().map(|j| j.limits.position.map_or(0.0, |(a, b)| 0.5 * (a + b))).collect(),
            amplitude: vec![0.3; n],
            omega: (0..n).map(|i| 1.0 + 0.3 * i as f64).collect(),
            phase: vec![0.0; n],
        },
    };
    (base, psi, traj)
}

/// Prints our bounds beside today's (`today_s`: its time, s) and each search's details.
fn print_report(b: &Theorem1Bounds, today: &rmc_control::certificate::ModelBounds, today_s: f64) {
    println!(
        "  ours  ρ11 {:.4} ρ12 {:.4} ρ13 {:.4} ρ14 {:.4} σmax {:.4} σmin {:.4}  [{:.2} s] converged {:?}",
        b.rho11,
        b.rho12,
        b.rho13,
        b.rho14,
        b.sigma_max,
        b.sigma_min,
        b.elapsed.as_secs_f64(),
        b.converged
    );
    println!(
        "  today ρ11 {:.4} ρ12 {:.4} ρ13 {:.4} ρ14 {:.4} σmax {:.4} σmin {:.4}  [{today_s:.2} s] {}",
        today.rho11,
        today.rho12,
        today.rho13,
        today.rho14,
        today.sigma_max,
        today.sigma_min,
        if today.guaranteed { "guaranteed" } else { "estimate" }
    );
    let p = &b.parts;
    for (label, q) in [
        ("sup λmax M", &p.m_max),
        ("inf λmin M", &p.m_min),
        ("sup Σ‖C_k‖", &p.c_sum),
        ("sup ‖G‖", &p.g_sup),
        ("sup λmax M0", &p.m0_max),
        ("inf λmin M0", &p.m0_min),
        ("sup Σ‖C0_k‖", &p.c0_sum),
        ("sup ‖G0‖", &p.g0_sup),
    ] {
        println!(
            "    {label:<13} bound {:>12.5} best sampled {:>12.5} ratio {:>7.3}  {:>7} boxes {:>6.2} s {}",
            q.bound,
            q.best_sampled,
            q.bound / q.best_sampled,
            q.boxes,
            q.elapsed.as_secs_f64(),
            if q.converged { "converged" } else { "budget" }
        );
    }
}

fn main() {
    let budget: f64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(5.0);
    let parallel = std::env::args().nth(2).is_none_or(|s| s != "sequential");
    for name in BUILTIN_NAMES {
        let (base, psi, traj) = scenario(name);
        let n = base.dof();
        let nominal = psi.midpoint(&base).unwrap();
        let t0 = std::time::Instant::now();
        let today = model_bounds(&base, &nominal, &psi, &traj, 0.001, 4.0);
        let today_s = t0.elapsed().as_secs_f64();
        let (lo, hi) = psi.theta_interval(&base);
        let theta = ThetaBox::from_bounds(&base, &lo, &hi).unwrap();
        let floor = theta_floor(&base, &psi, None);
        let config = configuration_box(&base).unwrap();
        let boxes = trajectory_boxes(&traj, 4.0, 0.01);
        let opts = Theorem1Options {
            tol: 0.01,
            time_budget: Duration::from_secs_f64(budget),
            parallel,
            progress: std::env::var_os("PROGRESS").is_some(),
        };
        let b = theorem1_bounds(&base, &theta, &ThetaBox::of_model(&nominal), Some(&floor), &config, &boxes, &opts)
            .unwrap();
        println!("{name} ({n} joints), {} trajectory boxes, budget {budget} s, parallel {parallel}:", boxes.len());
        print_report(&b, &today, today_s);
    }
}
