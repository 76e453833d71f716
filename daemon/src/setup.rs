//! From a validated scenario to the objects of `control/`: trajectory, nominal model Θ0,
//! controller, certificate.
use anyhow::{Context, Result, anyhow};
use rmc_config::{FeedforwardMode, LawName, MissPolicy, Scenario, TrajectoryKind};
use rmc_control::certificate::design::{self, StartErrors, TubeRun};
use rmc_control::certificate::quantities::TubeSetup;
use rmc_control::certificate::tube::PlantBounds;
use rmc_control::certificate::{self, Certificate, ModelBounds, Summary};
use rmc_control::friction::FrictionBox;
use rmc_control::{
    Adaptive, ComputedTorque, Controller, FeedforwardTable, Gains, PaperLaw, PdGravity, Reference, SlotineLi,
    Trajectory,
};
use rmc_dynamics::Model;
use rmc_enclosure::round::{add_up, half_up, norm_up, sum_up};

/// The desired trajectory of the scenario, checked against the model (C², limits).
pub fn trajectory(s: &Scenario) -> Result<Trajectory> {
    let t = s.trajectory();
    let n = s.model.dof();
    let err = |e: rmc_control::TrajectoryError| anyhow!("{}: {e}", s.origin);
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
            rmc_control::trajectory::from_csv(&text, n).map_err(|e| anyhow!("{}: {e}", path.display()))?
        }
    };
    tr.check_against(&s.model).map_err(err)?;
    Ok(tr)
}

/// The scenario's declared friction (its terms and the joints' boxes in Ψ), whose bounds the
/// certificates take.
pub fn friction_box(s: &Scenario) -> FrictionBox<'_> {
    let n = s.model.dof().min(s.psi.joints.len());
    FrictionBox {
        joints: &s.psi.joints[..n],
        viscous: s.viscous.as_ref().map(|(b, r)| (b.as_slice(), *r)),
        coulomb: s.coulomb.as_ref().map(|(c, r, _)| (c.as_slice(), *r)),
        gaz_phi1: s.gaz.as_ref().map(|([p1, _, _], r)| (p1.as_slice(), *r)),
    }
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

/// The law's gains of the scenario (per joint; a scalar in the file is the paper's gain).
pub fn gains(s: &Scenario) -> Gains {
    Gains::per_joint(&s.k_a, &s.k_c, &s.mu)
}

/// The controller of `law` for the scenario, tabulated for `duration_s` when precomputed. A
/// periodic trajectory is tabulated over one period only when the period is a whole number of
/// control periods (so that the table wraps without a jump); otherwise the table covers the run.
pub fn controller(s: &Scenario, law: LawName, duration_s: f64) -> Result<Box<dyn Controller>> {
    controller_with(s, law, duration_s, gains(s))
}

/// [`controller`] with other gains than the scenario's (the campaign's equal-torque scaling).
pub fn controller_with(s: &Scenario, law: LawName, duration_s: f64, g: Gains) -> Result<Box<dyn Controller>> {
    let c = s.controller();
    let dt = s.plant().period_s;
    let traj = trajectory(s)?;
    let model = nominal_model(s)?;
    let reference = || -> Reference {
        match c.feedforward {
            FeedforwardMode::Precomputed => {
                let (h, periodic) = horizon(&traj, duration_s);
                let whole = periodic && ((h / dt) - (h / dt).round()).abs() < 1e-6;
                let samples = if whole {
                    (h / dt).round() as usize
                } else {
                    (duration_s.max(traj.duration().unwrap_or(0.0)) / dt).ceil() as usize + 1
                };
                Reference::Table(FeedforwardTable::build(&model, &traj, dt, samples, whole))
            }
            FeedforwardMode::Online => Reference::Online(traj.clone()),
        }
    };
    let zero_kc = Gains { k_c: rmc_dynamics::JointVector::zeros(), ..g };
    Ok(match law {
        LawName::Paper => Box::new(PaperLaw::new(model.clone(), reference(), dt, g)),
        LawName::PdFeedforward => Box::new(PaperLaw::new(model.clone(), reference(), dt, zero_kc)),
        LawName::PdGravity => Box::new(PdGravity::new(model, traj, dt, g)),
        LawName::ComputedTorque => Box::new(ComputedTorque::new(model, traj, dt, g)),
        LawName::SlotineLi => Box::new(SlotineLi::new(model, traj, dt, g, 0.0, c.boundary_layer)),
        LawName::SlidingMode => Box::new(SlotineLi::new(model, traj, dt, g, c.k_s, c.boundary_layer)),
        LawName::Adaptive => {
            let (lo, hi) = s.psi.theta_interval(&s.model);
            Box::new(Adaptive::new(model, traj, dt, g, c.adaptation_gain, lo, hi))
        }
    })
}

/// The span the certificates' suprema cover: one period of a periodic trajectory, the whole
/// of a finite one (with its rest after the end), else the first 600 s; and whether periodic.
pub fn certified_span(traj: &Trajectory) -> (f64, bool, &'static str) {
    if let Some(p) = traj.period(600.0).filter(|p| *p > 0.0) {
        return (p, true, "one period of the trajectory (it repeats)");
    }
    match traj.duration() {
        Some(d) => (d.max(1e-3), false, "the whole trajectory and its rest after the end"),
        None => (600.0, false, "the first 600 s of the trajectory (its joints' periods are not commensurate)"),
    }
}

/// `‖T_d‖ ≤ bound` for the certificates: the declared `plant.disturbance.bound`, at least the
/// worst case of its terms `‖c‖ + Σ_k ‖a_k‖ + ‖noise‖` rounded up (the configuration forms that
/// sum in round-to-nearest, as the default bound and to check a declared one within 10⁻¹²).
pub fn disturbance_bound_up(s: &Scenario) -> f64 {
    let worst = sum_up(
        [norm_up(s.disturbance_constant.iter().copied())]
            .into_iter()
            .chain(s.disturbance_sinusoids.iter().map(|(a, _, _)| norm_up(a.iter().copied())))
            .chain([norm_up(s.disturbance_noise.iter().copied())]),
    );
    s.disturbance_bound.max(worst)
}

/// The plant's declared bounds per joint, as the sampled-data certificate uses them
/// (DERIVATION.md §0, §4, §7): friction (scenario friction and the model's damping and
/// frictionloss at the top of their boxes), disturbance (the smaller of the declared bound and
/// the per-joint sum of its terms), sensor noise (quantization's half step included), the
/// torque limits (the smaller of the daemon's and the plant's), the joints' position limits and
/// the daemon's velocity fault thresholds. Sums are rounded up.
pub fn plant_bounds(s: &Scenario) -> Result<PlantBounds> {
    let n = s.model.dof();
    let (f0, f1) = friction_box(s).bound_per_joint();
    let bound = disturbance_bound_up(s);
    let delta = (0..n)
        .map(|i| {
            let a = sum_up(s.disturbance_sinusoids.iter().map(|(a, _, _)| a[i].abs()));
            let terms = add_up(add_up(s.disturbance_constant[i].abs(), a), s.disturbance_noise[i]);
            terms.min(bound)
        })
        .collect();
    let sensor = &s.plant().sensor;
    let safety = &s.file.safety;
    let daemon_limit = match &safety.torque_limit {
        Some(v) => s.per_joint("safety.torque_limit", v)?,
        None => s.torque_limit.clone(),
    };
    let nominal = nominal_model(s)?;
    let friction_slope = friction_box(s).viscous_slope_lower();
    Ok(PlantBounds {
        f0,
        f1,
        friction_slope,
        delta,
        n_q: vec![add_up(sensor.position_noise, half_up(sensor.encoder_step)); n],
        n_v: vec![sensor.velocity_noise; n],
        tau_max: daemon_limit.iter().zip(&s.torque_limit).map(|(a, b)| a.min(*b)).collect(),
        rate_limited: safety.torque_rate_limit.is_some(),
        position_limits: nominal.joints().iter().map(|j| j.limits.position).collect(),
        velocity_fault: nominal
            .joints()
            .iter()
            .map(|j| j.limits.velocity.map_or(f64::INFINITY, |v| 1.5 * v + 0.05))
            .collect(),
    })
}

/// The torque's worst age in the loop, `h = (m + 1) P + D + δ_a`, with `m` the deadline misses
/// in a row the certificate covers (`[controller.design] misses`; only with the plant's `hold`
/// miss policy, under which a missed period keeps the previous torque) and `δ_a` the arm's
/// actuation delay (`plant.actuation_delay_s`: the torque answering the state of `t_k` acts
/// from at most `t_k + D + δ_a` until the next one does).
pub fn hold_s(s: &Scenario) -> Result<f64> {
    let p = s.plant();
    let m = s.controller().design.misses;
    if m > 0 && p.miss_policy != MissPolicy::Hold {
        return Err(anyhow!(
            "{}: controller.design.misses = {m}: the certificate covers missed deadlines only with plant.miss_policy = \"hold\"",
            s.origin
        ));
    }
    Ok((m as f64 + 1.0) * p.period_s + s.deadline_s + p.actuation_delay_s)
}

/// `q(0) − q_d(0)` and `q̇(0) − q̇_d(0)` per joint.
pub fn start_errors(s: &Scenario, traj: &Trajectory) -> StartErrors {
    let d = traj.sample(0.0);
    let n = s.model.dof();
    StartErrors {
        e: (0..n).map(|i| s.initial_q[i] - d.q[i]).collect(),
        ed: (0..n).map(|i| s.initial_qd[i] - d.qd[i]).collect(),
    }
}

/// The model bounds of Theorem 1 from interval enclosures (guaranteed for any serial chain;
/// within `budget` a search that did not converge gives looser, still valid bounds).
pub fn paper_model_bounds(
    s: &Scenario,
    nominal: &Model,
    traj: &Trajectory,
    budget: std::time::Duration,
    progress: bool,
) -> Result<ModelBounds> {
    use rmc_enclosure::theorem1::{Theorem1Options, TrajectoryBox, configuration_box, theorem1_bounds, theta_floor};
    let model = &s.model;
    let (lo, hi) = s.psi.theta_interval(model);
    let hull = rmc_enclosure::ThetaBox::from_bounds(model, &lo, &hi).map_err(|e| anyhow!("{}: Ψ: {e}", s.origin))?;
    let theta0 = rmc_enclosure::ThetaBox::of_model(nominal);
    let arm_lo: Vec<f64> = s.psi.joints.iter().map(|j| j.armature.0).collect();
    let floor = theta_floor(model, &s.psi, Some(&arm_lo));
    let config = configuration_box(model).map_err(|e| anyhow!("{}: the configuration box: {e}", s.origin))?;
    let (span, _, _) = certified_span(traj);
    let boxes = (span / 0.01).ceil().clamp(1.0, 2000.0) as usize;
    let dt = span / boxes as f64;
    let tboxes: Vec<TrajectoryBox> = (0..=boxes)
        .map(|k| {
            let [q, qd, qdd] = traj.enclose(k as f64 * dt, (k as f64 + 1.0) * dt);
            TrajectoryBox { q, qd, qdd }
        })
        .collect();
    let opts = Theorem1Options { tol: 0.01, time_budget: budget, parallel: true, progress };
    // The cache (crate::cache): keyed by every input of the search, its budget included.
    // (The key's text — every trajectory box — is formed only when there is a cache.)
    let cached = crate::cache::dir().map(|dir| {
        let key = crate::cache::paper_key(&format!(
            "{model:?} | {hull:?} | {theta0:?} | {floor:?} | {config:?} | {tboxes:?} | {} {:?}",
            opts.tol, opts.time_budget
        ));
        (crate::cache::DiskCache { dir }, key)
    });
    if let Some(b) = cached.as_ref().and_then(|(c, key)| c.load_paper(key)) {
        if progress {
            eprint!("\rcertificate: Theorem 1's model bounds from the cache, not recomputed   ");
        }
        return Ok(b);
    }
    let b = theorem1_bounds(model, &hull, &theta0, Some(&floor), &config, &tboxes, &opts)
        .map_err(|e| anyhow!("{}: Theorem 1's model bounds: {e}", s.origin))?;
    let b = ModelBounds {
        rho11: b.rho11,
        rho12: b.rho12,
        rho13: b.rho13,
        rho14: b.rho14,
        sigma_max: b.sigma_max,
        sigma_min: b.sigma_min,
        guaranteed: b.guaranteed,
        method: b.method,
    };
    if let Some((c, key)) = &cached {
        c.save_paper(key, &b);
    }
    Ok(b)
}

/// Both certificates of a scenario's gains, side by side, and what they rest on.
#[derive(Debug, Clone)]
pub struct Certificates {
    /// Theorem 1's model bounds.
    pub paper_bounds: ModelBounds,
    /// Theorem 1's certificate.
    pub paper: Certificate,
    /// The sampled-data tube certificate, or why it could not be computed.
    pub tube: std::result::Result<TubeRun, String>,
    /// Summaries: `[paper, sampled-tube]`.
    pub summaries: Vec<Summary>,
    /// The trajectory.
    pub traj: Trajectory,
    /// The plant's declared bounds.
    pub plant_bounds: PlantBounds,
    /// The torque's worst age (s).
    pub hold_s: f64,
    /// The span the suprema cover, in words.
    pub span: &'static str,
}

impl Certificates {
    /// The certificate to check against (see [`rmc_control::certificate::best`]).
    pub fn best(&self) -> Option<&Summary> {
        certificate::best(&self.summaries)
    }
}

/// Options of [`certificates`].
#[derive(Debug, Clone, Copy)]
pub struct CertOptions {
    /// Print progress lines.
    pub progress: bool,
    /// Time budget of Theorem 1's global bounds.
    pub paper_budget: std::time::Duration,
}

impl Default for CertOptions {
    fn default() -> Self {
        CertOptions { progress: false, paper_budget: std::time::Duration::from_millis(800) }
    }
}

/// The inputs of the tube certificate's quantities for a scenario.
pub fn tube_setup<'a>(
    s: &'a Scenario,
    nominal: &'a Model,
    traj: &'a Trajectory,
    hold: f64,
    progress: bool,
) -> TubeSetup<'a> {
    // The floor of Ψ forms for every validated scenario; should it not, the armature alone is a
    // floor too (weaker: `M ⪰ diag(armature)`), and only a model the validation rejects could
    // fail both (then Θ0 stands in, and no ceiling is formed, so the sandwich of M⁻¹ is not).
    use rmc_control::certificate::quantities::{armature_floor, physical_ceiling, physical_floor};
    let (span, periodic, _) = certified_span(traj);
    let floor = physical_floor(&s.model, &s.psi).or_else(|_| armature_floor(&s.model, &s.psi)).ok();
    TubeSetup {
        model: &s.model,
        theta_hull: s.psi.theta_interval(&s.model),
        nominal,
        ceiling: floor.as_ref().and_then(|_| physical_ceiling(&s.model, &s.psi).ok()),
        floor: floor.unwrap_or_else(|| rmc_enclosure::ThetaBox::of_model(nominal)),
        traj,
        span,
        periodic,
        hold,
        // The first tube: twice the error the design aims at (the gain design then halves
        // it while quantities fail, and re-sizes it to what the certificate reaches).
        r: vec![s.controller().design.e_bound.unwrap_or(0.05).clamp(1e-3, 0.5) * 2.0; s.model.dof()],
        progress,
        refine_tol: REFINE_TOL,
        refine_budget: REFINE_BUDGET,
        refine_cells: refine_cells(s.model.dof()),
        estimate: None,
        oscillations: Default::default(),
        store: crate::cache::store(),
    }
}

/// The tube refinement's tolerance against the sampled supremum (DERIVATION.md §8).
pub const REFINE_TOL: f64 = 0.05;
/// The tube refinement's wall-time budget per quantity and tube radius: a failsafe for a
/// machine several times slower or busier than this guest; [`refine_cells`] ends the search
/// long before it, so that the certificate does not depend on the machine or its load.
pub const REFINE_BUDGET: std::time::Duration = std::time::Duration::from_millis(2000);
/// The tube refinement's cell budget for 2 joints, per quantity and tube radius (~0.3 s on
/// this 2-vCPU guest).
pub const REFINE_CELLS: usize = 3000;

/// The cell budget for `n` joints: [`REFINE_CELLS`] `· min(1, (2/n)²)` (a cell's Jacobian
/// enclosure costs ~n² to n³ more with the joints: 333 cells for 6, 244 for 7, ~0.6–0.9 s). The
/// search ends on it (before [`REFINE_BUDGET`]) on this guest even under a few times its load:
/// the same certificate on every machine (`ended_by: "cell budget"` in the JSON).
pub fn refine_cells(n: usize) -> usize {
    let scale = (2.0 / n.max(1) as f64).powi(2).min(1.0);
    ((REFINE_CELLS as f64) * scale).round() as usize
}

/// Sampled states per tube segment of an estimate (`rmcd bound --estimate`).
pub const ESTIMATE_SAMPLES: usize = 4;

/// The tube's time segment for a span: at most ~800 segments, at least one control period.
pub fn tube_segment(s: &Scenario, span: f64) -> f64 {
    (span / 800.0).max(s.plant().period_s)
}

/// Both certificates of the scenario's gains.
pub fn certificates(s: &Scenario, o: CertOptions) -> Result<Certificates> {
    let traj = trajectory(s)?;
    let nominal = nominal_model(s)?;
    let dt = s.plant().period_s;
    let mb = paper_model_bounds(s, &nominal, &traj, o.paper_budget, o.progress)?;
    let tb = traj.bounds();
    let (f0, f1) = friction_box(s).bound();
    let d = certificate::disturbance_constants(f0, f1, disturbance_bound_up(s), tb.b1);
    let g = gains(s);
    let (e0, es0) = initial_errors(s, &traj);
    let paper = certificate::certify(&mb, &tb, d, g, e0, es0, dt);
    let pb = plant_bounds(s)?;
    let hold = hold_s(s)?;
    let (span, _, span_words) = certified_span(&traj);
    let setup = tube_setup(s, &nominal, &traj, hold, o.progress);
    let se = start_errors(s, &traj);
    let tube =
        design::run(&setup, &pb, hold, &se, design::Goal::Certify(&g), setup.r.clone(), 3, tube_segment(s, span), None)
            .map_err(|e| format!("{}: {e}", s.origin));
    let mut summaries = vec![Summary::of_paper(&paper)];
    if let Ok(t) = &tube {
        summaries.push(Summary::of_tube(&t.certificate, &t.quantities, design::limiting(&t.certificate, &pb)));
    }
    Ok(Certificates {
        paper_bounds: mb,
        paper,
        tube,
        summaries,
        traj,
        plant_bounds: pb,
        hold_s: hold,
        span: span_words,
    })
}

/// The model bounds, the d's and Theorem 1's certificate of the scenario's gains (and the
/// trajectory).
pub fn certificate(s: &Scenario) -> Result<(ModelBounds, Certificate, Trajectory)> {
    let c = certificates(s, CertOptions::default())?;
    Ok((c.paper_bounds, c.paper, c.traj))
}

/// ‖e(0)‖ and ‖e_s(0)‖ from the plant's initial state and the trajectory at t = 0
/// ([`rmc_control::laws::error_norms`]).
pub fn initial_errors(s: &Scenario, traj: &Trajectory) -> (f64, f64) {
    let d = traj.sample(0.0);
    let n = s.model.dof();
    rmc_control::laws::error_norms(
        &s.initial_q[..n],
        &s.initial_qd[..n],
        &d.q.as_slice()[..n],
        &d.qd.as_slice()[..n],
        &s.mu[..n],
    )
}

/// One certificate's summary as JSON (the shape of `rmcd bound --json`'s `certificates`).
pub fn summary_json(c: &Summary) -> serde_json::Value {
    let num = |x: f64| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null };
    serde_json::json!({
        "name": c.name,
        "feasible": c.feasible,
        "guaranteed": c.guaranteed,
        "e_bound": num(c.e_bound),
        "es_bound": num(c.es_bound),
        "sampled_data": c.sampled_data,
        "torque_limits_ok": c.torque_limits_ok,
        "tube_radius": c.tube_radius,
        "notes": c.notes,
    })
}

/// Parses a law name (`paper`, `pd-gravity`, …), with an error that lists the laws.
pub fn law(name: &str) -> Result<LawName> {
    let v = serde_json::Value::String(name.trim().to_string());
    serde_json::from_value(v).map_err(|_| {
        anyhow!("unknown law '{name}': expected paper, pd-gravity, pd-feedforward, computed-torque, slotine-li, sliding-mode or adaptive")
    })
}
