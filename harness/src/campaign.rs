//! The Monte Carlo campaign: many plants drawn from Ψ (plus its corners), each run in-process
//! under each law (RK4 plant library, no IPC). The certified law's ‖e(t)‖ is checked against
//! the best certificate's envelope at every sample (no certificate: no check, said so); every
//! law's torque is measured for chatter and saturation after settling (rmc_control::effort).
//! With equal torque, each baseline's feedback gains are scaled until its peak torque on the
//! nominal plant matches the certified law's, so that the error comparison is fair.
use anyhow::Result;
use rmc_config::{DrawMode, LawName, Scenario};
use rmc_control::Gains;
use rmc_control::certificate::Envelope;
use rmc_control::effort::{Effort, EffortMeter};
use rmc_plant_sim::Plant;
use rmcd::setup;
use std::io::Write;
use std::sync::atomic::{AtomicUsize, Ordering};

/// One plant under one law.
#[derive(Clone, Debug, PartialEq)]
pub struct RunResult {
    /// RMS of ‖e‖ over the run (rad).
    pub rms_error: f64,
    /// max ‖e‖ after the settling time (rad).
    pub max_error_settled: f64,
    /// Peak |τ_i| (N·m).
    pub peak_torque: f64,
    /// The largest `|τ_i| / τ_max,i` over the run and the joints (the start's transient included).
    pub peak_to_limit: f64,
    /// RMS of ‖τ‖ (N·m).
    pub rms_torque: f64,
    /// Samples where ‖e(t)‖ exceeded the envelope.
    pub violations: u64,
    /// The largest ratio ‖e(t)‖ / envelope(t) (0 without an envelope check).
    pub worst_ratio: f64,
    /// Chatter and saturation of the torque after settling.
    pub effort: Effort,
}

/// The results of one law over every plant.
#[derive(Clone, Debug)]
pub struct LawSummary {
    /// Law name.
    pub law: String,
    /// Whether the envelope was checked for this law (the certified law, a certificate holds).
    pub checked: bool,
    /// The factor its feedback gains were scaled by (1: the scenario's; see [`equal_torque_scale`]).
    pub gain_scale: f64,
    /// One result per plant.
    pub runs: Vec<RunResult>,
}

impl LawSummary {
    /// Mean RMS ‖e‖ (rad).
    pub fn mean_rms_error(&self) -> f64 {
        self.runs.iter().map(|r| r.rms_error).sum::<f64>() / self.runs.len().max(1) as f64
    }
    /// Worst max ‖e‖ after settling (rad).
    pub fn worst_settled(&self) -> f64 {
        self.runs.iter().map(|r| r.max_error_settled).fold(0.0, f64::max)
    }
    /// Worst peak torque (N·m).
    pub fn peak_torque(&self) -> f64 {
        self.runs.iter().map(|r| r.peak_torque).fold(0.0, f64::max)
    }
    /// Mean RMS torque (N·m).
    pub fn mean_rms_torque(&self) -> f64 {
        self.runs.iter().map(|r| r.rms_torque).sum::<f64>() / self.runs.len().max(1) as f64
    }
    /// Total envelope violations.
    pub fn violations(&self) -> u64 {
        self.runs.iter().map(|r| r.violations).sum()
    }
    /// Worst ‖e‖/envelope.
    pub fn worst_ratio(&self) -> f64 {
        self.runs.iter().map(|r| r.worst_ratio).fold(0.0, f64::max)
    }
    /// Runs whose torque chattered on some joint after settling.
    pub fn chattering_runs(&self) -> usize {
        self.runs.iter().filter(|r| !r.effort.chattering().is_empty()).count()
    }
    /// Runs whose torque sat at a limit on more than 1 % of the cycles after settling.
    pub fn saturating_runs(&self) -> usize {
        self.runs.iter().filter(|r| !r.effort.saturating().is_empty()).count()
    }
    /// The largest increment flip rate of any joint in any run.
    pub fn worst_flip_rate(&self) -> f64 {
        self.runs.iter().flat_map(|r| r.effort.flip_rate.iter().copied()).fold(0.0, f64::max)
    }
    /// The largest `|τ_i| / τ_max,i` of any joint in any run, at any time.
    pub fn worst_peak_to_limit(&self) -> f64 {
        self.runs.iter().map(|r| r.peak_to_limit).fold(0.0, f64::max)
    }
    /// The largest fraction of cycles at a limit of any joint in any run.
    pub fn worst_saturated(&self) -> f64 {
        self.runs.iter().flat_map(|r| r.effort.saturated.iter().copied()).fold(0.0, f64::max)
    }
}

/// A certificate's envelope as a run is checked against it: `‖e(t)‖ ≤ envelope.bound(t − lead_s)`
/// (the envelope's clock starts `lead_s` after the law's first state; before, its start value).
#[derive(Clone, Copy, Debug)]
pub struct RunEnvelope {
    /// The envelope, re-based on the start where `lead_s > 0`.
    pub envelope: Envelope,
    /// The lead `L` (s).
    pub lead_s: f64,
}

impl RunEnvelope {
    /// The bound on `‖e(t)‖` (rad) at `t` (s) after the first state.
    pub fn bound(&self, t: f64) -> f64 {
        self.envelope.bound((t - self.lead_s).max(0.0))
    }
    /// The ultimate bound (rad).
    pub fn ultimate(&self) -> f64 {
        self.envelope.ultimate()
    }
}

/// What the certified law's runs are checked against ([`envelope`]).
// Made once per campaign and copied into the runs by reference: its size does not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum CertifiedEnvelope {
    /// No certificate holds for the scenario's gains.
    None,
    /// The best certificate (named) does not cover the start with the torque delayed.
    Uncovered(&'static str),
    /// The best certificate's envelope (named).
    Check(&'static str, RunEnvelope),
}

impl CertifiedEnvelope {
    /// The envelope to check, if any.
    pub fn run_envelope(&self) -> Option<&RunEnvelope> {
        match self {
            CertifiedEnvelope::Check(_, e) => Some(e),
            _ => None,
        }
    }
}

/// The envelope the certified law's runs are checked against: the best feasible certificate's.
/// Its start is the scenario's, which every plant of the campaign shares. `delayed`: the first
/// torque acts after the first state (an actuation delay, a response, rmc-sim with
/// `--torque-at-arrival`). Then the sampled-data certificate's start is its case 3
/// (DERIVATION.md §6 "The start"; [`rmcd::serve::envelope_check_delayed_start`]): the
/// scenario's start errors widened over the lead `L = h − P` at the zero-torque bound `ā_0`,
/// the clock started at `L`, which may leave the start uncovered. Without a delay the torque
/// acts from the first state (case 1) and the envelope is the certificate's as computed.
pub fn envelope(s: &Scenario, certs: &setup::Certificates, delayed: bool) -> CertifiedEnvelope {
    let Some(b) = certs.best() else { return CertifiedEnvelope::None };
    if !delayed || !matches!(b.envelope, Envelope::Tube(_)) {
        return CertifiedEnvelope::Check(b.name, RunEnvelope { envelope: b.envelope, lead_s: 0.0 });
    }
    let Some(mut c) = rmcd::serve::envelope_check_delayed_start(s, certs) else { return CertifiedEnvelope::None };
    let se = setup::start_errors(s, &certs.traj);
    c.start(&rmc_dynamics::joint_vector(&se.e), &rmc_dynamics::joint_vector(&se.ed));
    if c.covered() {
        CertifiedEnvelope::Check(b.name, RunEnvelope { envelope: c.envelope, lead_s: c.lead_s })
    } else {
        CertifiedEnvelope::Uncovered(b.name)
    }
}

/// Whether the runs of `s` apply a torque later than the state it answers (an actuation delay,
/// or a response added by [`with_response`]).
pub fn delayed(s: &Scenario) -> bool {
    s.plant().actuation_delay_s > 0.0
}

/// The law a certificate covers: the paper's law with the scenario's gains.
pub fn certified(law: LawName) -> bool {
    law == LawName::Paper
}

/// `gains` with the feedback scaled by `f`: `K_a`, `K_c` (and `Λ` for computed torque, whose
/// only feedback gain it is).
pub fn scaled(law: LawName, gains: Gains, f: f64) -> Gains {
    let mut g = gains;
    if law == LawName::ComputedTorque {
        g.mu *= f;
    } else {
        g.k_a *= f;
        g.k_c *= f;
    }
    g
}

/// Whether ‖e‖ = `e` leaves the envelope `env` (with a rounding margin of 1e-9 relative):
/// a tracking error that is not a number (the plant blew up) is a violation too, never a pass.
pub fn violates(e: f64, env: f64) -> bool {
    !e.is_finite() || e > env * (1.0 + 1e-9) + 1e-12
}

/// Runs one plant under one law (with these gains) for `duration_s`; `envelope`: check ‖e(t)‖
/// against it.
pub fn run_one(
    s: &Scenario,
    plant: &mut Plant,
    law: LawName,
    gains: Gains,
    envelope: Option<&RunEnvelope>,
    duration_s: f64,
    settle_s: f64,
) -> Result<RunResult> {
    let mut ctl = setup::controller_with(s, law, duration_s, gains)?;
    let dt = s.plant().period_s;
    let n = plant.dof();
    let limits = setup::plant_bounds(s)?.tau_max;
    let mut meter = EffortMeter::new(&limits, n);
    let steps = (duration_s / dt).round() as u64;
    let (mut se, mut st, mut peak, mut maxs, mut viol, mut worst) = (0.0, 0.0, 0.0f64, 0.0f64, 0u64, 0.0f64);
    let mut peak_to_limit = 0.0f64;
    for k in 0..steps {
        let t = k as f64 * dt;
        let (q, qd) = plant.measure();
        let (qt, _) = plant.state();
        let d = ctl.desired(k);
        let e = (0..n).map(|i| (qt[i] - d.q[i]).powi(2)).sum::<f64>().sqrt();
        let tau = ctl.torque(k, &q, &qd);
        let applied = plant.step(&tau);
        if let Some(env) = envelope {
            let b = env.bound(t);
            if violates(e, b) {
                viol += 1;
            }
            worst = worst.max(if e.is_finite() { e / b.max(1e-300) } else { f64::INFINITY });
        }
        se += e * e;
        st += (0..n).map(|i| applied[i] * applied[i]).sum::<f64>();
        peak = (0..n).fold(peak, |m, i| m.max(applied[i].abs()));
        peak_to_limit = (0..n).fold(peak_to_limit, |m, i| m.max(applied[i].abs() / limits[i]));
        if t >= settle_s {
            maxs = maxs.max(if e.is_finite() { e } else { f64::INFINITY });
            meter.push(&tau);
        }
    }
    let m = steps.max(1) as f64;
    Ok(RunResult {
        rms_error: (se / m).sqrt(),
        max_error_settled: maxs,
        peak_torque: peak,
        peak_to_limit,
        rms_torque: (st / m).sqrt(),
        violations: viol,
        worst_ratio: worst,
        effort: meter.effort(),
    })
}

/// The peak torque (N·m) of `law` with `gains` on the nominal plant (Ψ's midpoint).
fn nominal_peak(s: &Scenario, law: LawName, gains: Gains, duration_s: f64, settle_s: f64) -> Result<f64> {
    let mut c = s.clone();
    c.file.plant.draw.mode = DrawMode::Nominal;
    let mut p = Plant::from_scenario(&c, s.plant().seed)?;
    Ok(run_one(s, &mut p, law, gains, None, duration_s, settle_s)?.peak_torque)
}

/// The factor [`scaled`] needs for `law`'s peak torque on the nominal plant to match the
/// certified (paper) law's there: bisection on a log scale over [10⁻³, 10³], 14 steps (a
/// factor within 1 % of the match, where the peak grows with the gains). The torque limits cap
/// both peaks: a law that saturates at every scale gets the scale whose peak is nearest.
pub fn equal_torque_scale(s: &Scenario, law: LawName, duration_s: f64, settle_s: f64) -> Result<f64> {
    let g = setup::gains(s);
    let target = nominal_peak(s, LawName::Paper, g, duration_s, settle_s)?;
    if law == LawName::Paper {
        return Ok(1.0);
    }
    let (mut lo, mut hi) = (-3.0f64, 3.0f64);
    for _ in 0..14 {
        let mid = 0.5 * (lo + hi);
        let peak = nominal_peak(s, law, scaled(law, g, 10f64.powf(mid)), duration_s, settle_s)?;
        if peak > target || !peak.is_finite() {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(10f64.powf(0.5 * (lo + hi)))
}

/// The plants of a campaign: the corners of Ψ that matter — every coordinate at its low end,
/// every one at its high end, and for each body (and the payload, and the joints' block of
/// armature, damping and frictionloss when Ψ has one) that block high with the rest low and the
/// reverse — then `n` uniform draws (seeds 1..=n), by label.
pub fn plant_labels(s: &Scenario, n: usize) -> Vec<String> {
    let k = s.psi.dimension();
    let mut v = vec!["corner lower".to_string(), "corner upper".to_string()];
    let mut groups: Vec<(usize, usize)> = (0..s.psi.bodies.len()).map(|b| (5 * b, 5 * b + 5)).collect();
    if s.psi.payload.is_some() {
        groups.push((5 * s.psi.bodies.len(), s.psi.joint_coordinates_offset()));
    }
    if s.psi.has_joint_coordinates() {
        groups.push((s.psi.joint_coordinates_offset(), k));
    }
    for (lo, hi) in groups {
        let bits = |inside: char, outside: char| -> String {
            (0..k).map(|i| if (lo..hi).contains(&i) { inside } else { outside }).collect()
        };
        v.push(format!("corner {}", bits('1', '0')));
        v.push(format!("corner {}", bits('0', '1')));
    }
    v.extend((1..=n).map(|i| format!("seed {i}")));
    v
}

/// The scenario the in-process runs step when the controller's answer takes `response_us` (µs)
/// after each state: `s` with it added to the arm's actuation delay (`plant.actuation_delay_s`),
/// so that every torque acts that much later ([`Plant::step_after`]). Only the plants and laws
/// of the runs use it; the certificate stays the scenario's (its hold covers responses up to
/// the deadline `D`). `response_us` must lie in `[0, D]`: a later answer is a miss.
pub fn with_response(s: &Scenario, response_us: f64) -> Result<Scenario> {
    let d_us = s.deadline_s * 1e6;
    // In µs as the user writes them: 800 is within D = 0.0008 s (800 · 1e-6 is not exactly it).
    if !(response_us >= 0.0 && response_us <= d_us * (1.0 + 1e-12)) {
        return Err(anyhow::anyhow!(
            "--response-us: expected the controller's response in [0, D = {d_us:.0}] µs (an answer after the deadline is a miss), got {response_us}"
        ));
    }
    let mut c = s.clone();
    // At most D exactly (the tolerance above is for the µs the user writes, not for the model).
    c.file.plant.actuation_delay_s += (response_us * 1e-6).min(s.deadline_s);
    Ok(c)
}

/// The plant of a label of [`plant_labels`].
pub fn make_plant(s: &Scenario, label: &str) -> Result<Plant> {
    let mut c = s.clone();
    if let Some(corner) = label.strip_prefix("corner ") {
        c.file.plant.draw.mode = DrawMode::Corner;
        c.file.plant.draw.corner = Some(corner.into());
        Ok(Plant::from_scenario(&c, s.plant().seed)?)
    } else {
        c.file.plant.draw.mode = DrawMode::Uniform;
        let seed = label.trim_start_matches("seed ").parse().unwrap_or(1);
        Ok(Plant::from_scenario(&c, seed)?)
    }
}

/// Runs `law` with `gains` on the plants of `labels` ([`make_plant`]) for `(duration_s,
/// settle_s)`, on two worker threads, calling `done` after each run; the results in the order
/// of the labels' two interleaved halves (every even label, then every odd one).
pub fn run_plants(
    s: &Scenario,
    labels: &[String],
    law: LawName,
    gains: Gains,
    envelope: Option<&RunEnvelope>,
    (duration_s, settle_s): (f64, f64),
    done: &(dyn Fn() + Sync),
) -> Result<Vec<RunResult>> {
    let chunks: [Vec<&String>; 2] = [labels.iter().step_by(2).collect(), labels.iter().skip(1).step_by(2).collect()];
    let results: Vec<Result<Vec<RunResult>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = chunks
            .into_iter()
            .map(|chunk| {
                scope.spawn(move || {
                    let mut out = Vec::new();
                    for label in chunk {
                        let mut p = make_plant(s, label)?;
                        out.push(run_one(s, &mut p, law, gains, envelope, duration_s, settle_s)?);
                        done();
                    }
                    Ok(out)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a campaign worker panicked"))))
            .collect()
    });
    let mut runs = Vec::new();
    for r in results {
        runs.extend(r?);
    }
    Ok(runs)
}

/// How the campaign runs.
#[derive(Clone, Copy, Debug)]
pub struct CampaignOptions<'a> {
    /// Uniform draws (the corners are added).
    pub plants: usize,
    /// Simulated time per run (s).
    pub duration_s: f64,
    /// "After settling" from here (s).
    pub settle_s: f64,
    /// The certified law's envelope (none: no check).
    pub envelope: Option<&'a RunEnvelope>,
    /// Scale each baseline's feedback to the certified law's peak torque ([`equal_torque_scale`]).
    pub equal_torque: bool,
    /// A progress line on stderr.
    pub progress: bool,
}

/// Runs every law on every plant (two worker threads), with a progress line on stderr when
/// `progress`. The envelope is checked for the certified law only.
pub fn run(s: &Scenario, laws: &[LawName], o: &CampaignOptions) -> Result<Vec<LawSummary>> {
    let labels = plant_labels(s, o.plants);
    let count = labels.len();
    let total = count * laws.len();
    // A substep too coarse for a plant's friction (RK4 near its stability limit): said once.
    let mut coarse = Vec::new();
    for label in &labels {
        if let Some(w) = make_plant(s, label)?.substep_warning() {
            coarse.push((label, w));
        }
    }
    if let Some((label, w)) = coarse.first() {
        eprintln!("campaign: warning: {} of {count} plants (first: {label}): {w}", coarse.len());
    }
    let done = AtomicUsize::new(0);
    let mut summaries = Vec::new();
    for &law in laws {
        let scale = if o.equal_torque && !certified(law) {
            if o.progress {
                eprintln!("campaign: {law:?}: scaling its gains to the paper law's peak torque on the nominal plant");
            }
            equal_torque_scale(s, law, o.duration_s, o.settle_s)?
        } else {
            1.0
        };
        let gains = scaled(law, setup::gains(s), scale);
        let envelope = if certified(law) { o.envelope } else { None };
        let runs = run_plants(s, &labels, law, gains, envelope, (o.duration_s, o.settle_s), &|| {
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            if o.progress && (k * 50 / total != (k - 1) * 50 / total || k == total) {
                eprint!("\rcampaign: {k}/{total} runs ({count} plants × {} laws)   ", laws.len());
                let _ = std::io::stderr().flush();
            }
        })?;
        let name = serde_json::to_value(law).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        summaries.push(LawSummary { law: name, checked: envelope.is_some(), gain_scale: scale, runs });
    }
    if o.progress {
        eprintln!();
    }
    Ok(summaries)
}

#[cfg(test)]
mod tests {
    #[test]
    fn nan_errors_violate_the_envelope() {
        assert!(super::violates(f64::NAN, 1.0));
        assert!(super::violates(f64::INFINITY, 1.0));
        assert!(super::violates(1.1, 1.0));
        assert!(!super::violates(1.0, 1.0));
    }
}
