//! From a validated scenario to the objects of `control/`: trajectory, nominal model Θ0,
//! controller, certificate.
use anyhow::{Context, Result, anyhow};
use config::{FeedforwardMode, LawName, Scenario, TrajectoryKind};
use control::certificate::{self, Certificate, Gains, ModelBounds};
use control::{
    Adaptive, ComputedTorque, Controller, FeedforwardTable, PaperLaw, PdGravity, Reference, SlotineLi, Trajectory,
};
use dynamics::Model;

/// The desired trajectory of the scenario, checked against the model (C², limits).
pub fn trajectory(s: &Scenario) -> Result<Trajectory> {
    let t = s.trajectory();
    let n = s.model.dof();
    let err = |e: control::TrajectoryError| anyhow!("{}: {e}", s.origin);
    let tr = match t.kind {
        TrajectoryKind::Sinusoid => {
            let pj = |key: &str, v: &Option<Vec<f64>>, default: f64| -> Result<Vec<f64>> {
                Ok(match v {
                    Some(v) => s.per_joint(key, v)?,
                    None => vec![default; n],
                })
            };
            let offset = match &t.offset {
                Some(v) => s.per_joint("trajectory.offset", v)?,
                None => s.initial_q.clone(),
            };
            let amplitude = pj("trajectory.amplitude", &t.amplitude, 0.2)?;
            let freq = pj("trajectory.frequency_hz", &t.frequency_hz, 0.5)?;
            let phase = pj("trajectory.phase_rad", &t.phase_rad, 0.0)?;
            Trajectory::Sinusoid {
                offset,
                amplitude,
                omega: freq.iter().map(|f| 2.0 * std::f64::consts::PI * f).collect(),
                phase,
            }
        }
        TrajectoryKind::SlotineLi => {
            if n != 2 {
                return Err(anyhow!(
                    "{}: trajectory.kind: slotine-li is for 2-joint arms, the model has {n}",
                    s.origin
                ));
            }
            Trajectory::slotine_li()
        }
        TrajectoryKind::Quintic => {
            let w = t
                .waypoints
                .clone()
                .ok_or_else(|| anyhow!("{}: trajectory.waypoints: required for kind = \"quintic\"", s.origin))?;
            let d = t
                .durations_s
                .clone()
                .ok_or_else(|| anyhow!("{}: trajectory.durations_s: required for kind = \"quintic\"", s.origin))?;
            Trajectory::quintic(w, d).map_err(err)?
        }
        TrajectoryKind::Csv => {
            let path = s
                .trajectory_file
                .as_ref()
                .ok_or_else(|| anyhow!("{}: trajectory.file: required for kind = \"csv\"", s.origin))?;
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("{}: trajectory.file {}", s.origin, path.display()))?;
            control::trajectory::from_csv(&text, n).map_err(|e| anyhow!("{}: {e}", path.display()))?
        }
    };
    tr.check_against(&s.model).map_err(err)?;
    Ok(tr)
}

/// The controller's nominal model Θ0: the midpoint of Ψ.
pub fn nominal_model(s: &Scenario) -> Result<Model> {
    Ok(s.psi.midpoint(&s.model)?)
}

/// How long the trajectory must be sampled: one period, its duration, or `duration_s`.
pub fn horizon(traj: &Trajectory, duration_s: f64) -> (f64, bool) {
    if let Some(p) = traj.period(600.0).filter(|p| *p > 0.0) {
        return (p, true);
    }
    (traj.duration().map_or(duration_s, |d| d.max(1e-3)).min(duration_s.max(1e-3)), false)
}

/// The controller of `law` for the scenario, tabulated for `duration_s` when precomputed.
pub fn controller(s: &Scenario, law: LawName, duration_s: f64) -> Result<Box<dyn Controller>> {
    let c = s.controller();
    let dt = s.plant().period_s;
    let traj = trajectory(s)?;
    let model = nominal_model(s)?;
    let reference = || -> Reference {
        match c.feedforward {
            FeedforwardMode::Precomputed => {
                let (h, periodic) = horizon(&traj, duration_s);
                let samples = if periodic { (h / dt).round() as usize } else { (h / dt).ceil() as usize + 1 };
                Reference::Table(FeedforwardTable::build(&model, &traj, dt, samples, periodic))
            }
            FeedforwardMode::Online => Reference::Online(traj.clone()),
        }
    };
    Ok(match law {
        LawName::Paper => Box::new(PaperLaw::new(model.clone(), reference(), dt, c.k_a, c.k_c, c.mu)),
        LawName::PdFeedforward => Box::new(PaperLaw::new(model.clone(), reference(), dt, c.k_a, 0.0, c.mu)),
        LawName::PdGravity => Box::new(PdGravity::new(model, traj, dt, c.k_a, c.mu)),
        LawName::ComputedTorque => Box::new(ComputedTorque::new(model, traj, dt, c.mu)),
        LawName::SlotineLi => Box::new(SlotineLi::new(model, traj, dt, c.k_a, c.mu, 0.0, c.boundary_layer)),
        LawName::SlidingMode => Box::new(SlotineLi::new(model, traj, dt, c.k_a, c.mu, c.k_s, c.boundary_layer)),
        LawName::Adaptive => {
            let (lo, hi) = s.psi.theta_interval(&s.model);
            Box::new(Adaptive::new(model, traj, dt, c.k_a, c.mu, c.adaptation_gain, lo, hi))
        }
    })
}

/// The model bounds, the d's and the certificate of the scenario's gains.
pub fn certificate(s: &Scenario) -> Result<(ModelBounds, Certificate, Trajectory)> {
    let traj = trajectory(s)?;
    let nominal = nominal_model(s)?;
    let dt = s.plant().period_s;
    let (h, _) = horizon(&traj, 20.0);
    let mb = certificate::model_bounds(&s.model, &nominal, &s.psi, &traj, dt, h);
    let tb = traj.bounds();
    let (f0, f1) = plant_sim::friction_bound(s);
    let d = certificate::disturbance_constants(f0, f1, s.disturbance_bound, tb.b1);
    let c = s.controller();
    let (e0, es0) = initial_errors(s, &traj);
    let cert = certificate::certify(&mb, &tb, d, Gains { k_a: c.k_a, k_c: c.k_c, mu: c.mu }, e0, es0, dt);
    Ok((mb, cert, traj))
}

/// ‖e(0)‖ and ‖e_s(0)‖ from the plant's initial state and the trajectory at t = 0.
pub fn initial_errors(s: &Scenario, traj: &Trajectory) -> (f64, f64) {
    let d = traj.sample(0.0);
    let n = s.model.dof();
    let mu = s.controller().mu;
    let mut e2 = 0.0;
    let mut es2 = 0.0;
    for i in 0..n {
        let e = s.initial_q[i] - d.q[i];
        let ed = s.initial_qd[i] - d.qd[i];
        e2 += e * e;
        es2 += (ed + mu * e).powi(2);
    }
    (e2.sqrt(), es2.sqrt())
}
