//! Gains by measurement, where no certificate holds (`rmc tune`): a coordinate search over the
//! law's per-joint `k_a,i` and `μ_i` (`k_c` stays as configured) that minimises the worst
//! settled `‖e‖` over a set of plants from Ψ — its corners and a few uniform draws, run in
//! process as the campaign runs them ([`campaign::run_plants`]) — among the gains whose torque is
//! smooth on every one of those plants with a margin below the campaign's flags: no joint's
//! torque-increment flip rate above [`TuneOptions::max_flip_rate`] (the chatter flag is
//! [`CHATTER_RATE`]), and the torque below 99.5 % of every joint's limit throughout, the start's
//! transient included ([`PEAK_TO_LIMIT`]). Each `k_a,i` is capped where the held torque would
//! make the joint's own loop fragile, `k_a,i h n_i ≤` [`KAPPA_MAX`], with `h = (m + 1)P + D + δ_a`
//! the torque's worst age (`rmcd::setup::hold_s`, `m` the covered misses in a row, `δ_a` the
//! arm's actuation delay) and `n_i`
//! the largest `(M0(q_d)⁻¹)_ii` of the nominal model along the trajectory (the runs apply each
//! torque at the sample plus the arm's actuation delay, and `response_us` later when given:
//! a fixed response, not the daemon's worst case in every cycle). **Not a
//! proof**: the result is what those plants did, each torque held until the next acts, and is to be checked on more plants (`rmc tune` runs the tuned gains on
//! Ψ's corners again and on draws the search did not see, [`check_labels`]) and in the real loop
//! (`rmc demo`).
//!
//! The search: every parameter on a log scale, starting from the scenario's gains; a sweep tries
//! each parameter up and down by the current factor (`k_a,1 … k_a,n`, then `μ_1 … μ_n`) and keeps
//! a move that lowers the score; a sweep without a move takes the square root of the factor
//! (2 → 1.41 → 1.19 → 1.09 → 1.04), and the search ends after `sweeps` sweeps (default 4) or
//! once the factor falls below 1.05 (four sweeps without a move). The
//! score of a candidate is its worst settled `‖e‖` (rad) when it is smooth with the margin, and
//! `10⁶ ×` (1 + its excess flip rate + its excess peak over [`PEAK_TO_LIMIT`]) otherwise, so
//! that a start that chatters climbs towards smooth gains first.
use crate::campaign::{self, LawSummary};
use anyhow::{Result, anyhow};
use rmc_config::{LawName, Scenario};
use rmc_control::Gains;
use rmc_control::effort::CHATTER_RATE;
use std::io::Write;

/// The largest `|τ_i| / τ_max,i` a tuned gain set may reach on any plant at any time (the
/// effort meter's "at the limit" is 99.5 %).
pub const PEAK_TO_LIMIT: f64 = 0.995;

/// The cap on a joint's `k_a,i h n_i` (a scalar loop `ẋ = −a x(t − h)` is stable for `a h <
/// π/2`; a third of that leaves room for the couplings and the uncertain inertia).
pub const KAPPA_MAX: f64 = 0.5;

/// `KAPPA_MAX / (h n_i)` per joint: the cap on `k_a,i` (see the module).
pub fn k_a_caps(s: &Scenario) -> Result<Vec<f64>> {
    let traj = rmcd::setup::trajectory(s)?;
    let nominal = rmcd::setup::nominal_model(s)?;
    let h = rmcd::setup::hold_s(s)?;
    let (span, _, _) = rmcd::setup::certified_span(&traj);
    let n = nominal.dof();
    let (mut ws, mut m) = (rmc_dynamics::Workspace::new(), rmc_dynamics::JointMatrix::zeros());
    let mut inv_diag = vec![0.0f64; n];
    let samples = 400;
    for k in 0..=samples {
        let d = traj.sample(span * k as f64 / samples as f64);
        rmc_dynamics::crba(&nominal, &mut ws, &d.q, &mut m);
        let mi = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)])
            .try_inverse()
            .ok_or_else(|| anyhow!("tune: the nominal mass matrix is singular on the trajectory"))?;
        for (i, x) in inv_diag.iter_mut().enumerate() {
            *x = x.max(mi[(i, i)]);
        }
    }
    Ok(inv_diag.iter().map(|ni| KAPPA_MAX / (h * ni)).collect())
}

/// How the search runs.
#[derive(Clone, Copy, Debug)]
pub struct TuneOptions {
    /// Uniform draws beside Ψ's corners ([`campaign::plant_labels`]).
    pub plants: usize,
    /// Simulated time per run (s).
    pub duration_s: f64,
    /// "Settled" from here (s).
    pub settle_s: f64,
    /// Sweeps at most.
    pub sweeps: usize,
    /// The largest torque-increment flip rate a tuned gain set may show on any joint and plant
    /// (a fraction of cycles; default a quarter of [`CHATTER_RATE`]).
    pub max_flip_rate: f64,
    /// The controller's response after each state (µs): every torque acts that much later in
    /// the runs ([`campaign::with_response`]); 0 applies it at the sample (plus the arm's
    /// actuation delay).
    pub response_us: f64,
    /// A progress line on stderr.
    pub progress: bool,
}

impl Default for TuneOptions {
    fn default() -> Self {
        TuneOptions {
            plants: 4,
            duration_s: 5.0,
            settle_s: 1.0,
            sweeps: 4,
            max_flip_rate: 0.25 * CHATTER_RATE,
            response_us: 0.0,
            progress: false,
        }
    }
}

/// One evaluated gain set.
#[derive(Clone, Debug)]
pub struct Candidate {
    /// The gains.
    pub gains: Gains,
    /// Worst settled `‖e‖` over the plants (rad).
    pub worst_settled: f64,
    /// Largest flip rate of any joint on any plant.
    pub worst_flip_rate: f64,
    /// Largest `|τ_i| / τ_max,i` on any plant at any time.
    pub worst_peak_to_limit: f64,
    /// Smooth with the margin on every plant, and finite.
    pub smooth: bool,
    /// The search's score (lower is better; see the module).
    pub score: f64,
}

/// The search's result.
#[derive(Clone, Debug)]
pub struct Tuned {
    /// The scenario's gains, evaluated.
    pub start: Candidate,
    /// The best gains found.
    pub best: Candidate,
    /// Gain sets evaluated.
    pub evaluations: usize,
    /// The cap on each `k_a,i` ([`k_a_caps`]), N·m·s/rad.
    pub k_a_caps: Vec<f64>,
    /// Plants each was run on.
    pub plants: usize,
}

/// Evaluates `gains` on the plants of `labels`.
pub fn evaluate(s: &Scenario, labels: &[String], law: LawName, gains: Gains, o: &TuneOptions) -> Result<Candidate> {
    let runs = campaign::run_plants(s, labels, law, gains, None, (o.duration_s, o.settle_s), &|| {})?;
    let r = LawSummary { law: String::new(), checked: false, gain_scale: 1.0, runs };
    let (worst_settled, worst_flip_rate, worst_peak_to_limit) =
        (r.worst_settled(), r.worst_flip_rate(), r.worst_peak_to_limit());
    // A run that blew up reports an infinite settled error (`campaign::run_one`).
    let finite = worst_settled.is_finite();
    let smooth = finite && worst_flip_rate <= o.max_flip_rate && worst_peak_to_limit < PEAK_TO_LIMIT;
    let score = if smooth {
        worst_settled
    } else if !finite {
        f64::INFINITY
    } else {
        1e6 * (1.0 + (worst_flip_rate - o.max_flip_rate).max(0.0) + (worst_peak_to_limit - PEAK_TO_LIMIT).max(0.0))
    };
    Ok(Candidate { gains, worst_settled, worst_flip_rate, worst_peak_to_limit, smooth, score })
}

/// `g` with parameter `p` multiplied by `f`: `p < n` is `k_a,p`, `n ≤ p < 2n` is `μ_{p−n}`;
/// capped by the scenario's `[controller.design]` limits (`k_a_max`, `mu_max`) and `k_a` by
/// `caps` ([`k_a_caps`]).
fn moved(s: &Scenario, caps: &[f64], g: Gains, p: usize, f: f64) -> Gains {
    let mut g = g;
    let n = g.n;
    if p < n {
        g.k_a[p] = (g.k_a[p] * f).min(s.design_max[0][p]).min(caps[p].max(g.k_a[p]));
    } else {
        g.mu[p - n] = (g.mu[p - n] * f).min(s.design_max[2][p - n]);
    }
    g
}

/// The plants of the check after a search on `searched` uniform draws: Ψ's corners (the cases
/// that matter, again) and `draws` uniform draws with seeds the search did not use
/// (`searched + 1 ..= searched + draws`).
pub fn check_labels(s: &Scenario, searched: usize, draws: usize) -> Vec<String> {
    let mut v = campaign::plant_labels(s, 0);
    v.extend((searched + 1..=searched + draws).map(|i| format!("seed {i}")));
    v
}

/// Runs the search (see the module) for the scenario's law, from its gains.
pub fn tune(s: &Scenario, o: &TuneOptions) -> Result<Tuned> {
    if !(o.duration_s > 0.0 && o.duration_s.is_finite() && o.settle_s >= 0.0 && o.settle_s < o.duration_s) {
        return Err(anyhow!(
            "tune: expected a positive duration and a settling time in [0, duration), got {} s and {} s",
            o.duration_s,
            o.settle_s
        ));
    }
    let law = s.controller().law;
    let labels = campaign::plant_labels(s, o.plants);
    let caps = k_a_caps(s)?;
    // The runs' plants apply each torque `response_us` late; the caps and limits are the
    // scenario's.
    let sim = campaign::with_response(s, o.response_us)?;
    let start = evaluate(&sim, &labels, law, rmcd::setup::gains(s), o)?;
    let n = start.gains.n;
    let mut best = start.clone();
    let (mut evaluations, mut factor) = (1usize, 2.0f64);
    for sweep in 1..=o.sweeps {
        let mut moved_any = false;
        for p in 0..2 * n {
            for f in [factor, 1.0 / factor] {
                let g = moved(s, &caps, best.gains, p, f);
                if g == best.gains {
                    continue;
                }
                let c = evaluate(&sim, &labels, law, g, o)?;
                evaluations += 1;
                if c.score < best.score {
                    best = c;
                    moved_any = true;
                    break;
                }
            }
            if o.progress {
                eprint!(
                    "\rtune: sweep {sweep} of at most {}, parameter {}/{}, factor {factor:.3}, {evaluations} gain sets on {} plants; best: {}   ",
                    o.sweeps,
                    p + 1,
                    2 * n,
                    labels.len(),
                    describe(&best)
                );
                let _ = std::io::stderr().flush();
            }
        }
        if !moved_any {
            factor = factor.sqrt();
            if factor < 1.05 {
                break;
            }
        }
    }
    if o.progress {
        eprintln!();
    }
    Ok(Tuned { start, best, evaluations, k_a_caps: caps, plants: labels.len() })
}

/// How much extra delay a gain set takes ([`delay_margin`]).
#[derive(Clone, Debug)]
pub struct DelayMargin {
    /// The largest extra actuation delay tried at which the gains still passed (s): no run
    /// flagged by the campaign (chatter, saturation) and the worst settled `‖e‖` within
    /// [`MARGIN_ERROR_GROWTH`]× its value without it. When the first step `P/4` fails the
    /// bisections try `P/8 … P/32`; 0 when those fail too.
    pub passed_s: f64,
    /// The smallest extra delay that failed, with what the plants did there (none: every delay
    /// up to [`MARGIN_MAX_PERIODS`] periods passed).
    pub failed: Option<(f64, MarginRun)>,
    /// Gain sets run.
    pub evaluations: usize,
}

impl DelayMargin {
    /// What the bracket ended on, in words with units (`period_s`: the scenario's period).
    pub fn outcome(&self, period_s: f64) -> String {
        match &self.failed {
            None => format!("every extra delay up to {:.2} ms passed", MARGIN_MAX_PERIODS * period_s * 1e3),
            Some((d, c)) => format!("fails at {:.3} ms: {}", d * 1e3, c.describe()),
        }
    }
}

/// The progress line's account of what [`delay_margin`] tries on `plants` plants of `s`.
pub fn margin_plan(s: &Scenario, plants: usize) -> String {
    format!(
        "extra actuation delays from {:.0} µs (down to an eighth of it if that fails) up to {} periods on {plants} plants",
        250.0 * s.plant().period_s * 1e3,
        MARGIN_MAX_PERIODS
    )
}

/// What the plants did at one delay of [`delay_margin`].
#[derive(Clone, Debug)]
pub struct MarginRun {
    /// Worst settled `‖e‖` (rad).
    pub worst_settled: f64,
    /// Runs flagged as chattering / saturating, of `runs`.
    pub chattering: usize,
    /// See `chattering`.
    pub saturating: usize,
    /// Plants run.
    pub runs: usize,
}

impl MarginRun {
    /// In words, with units.
    pub fn describe(&self) -> String {
        format!(
            "worst settled ‖e‖ {:.3e} rad, chatter {}/{}, saturate {}/{}",
            self.worst_settled, self.chattering, self.runs, self.saturating, self.runs
        )
    }
}

/// The growth of the worst settled `‖e‖` that [`delay_margin`] still calls passing.
pub const MARGIN_ERROR_GROWTH: f64 = 2.0;

/// The longest extra delay [`delay_margin`] tries, in periods (`plant.actuation_delay_s`'s
/// own limit).
pub const MARGIN_MAX_PERIODS: f64 = 16.0;

/// The delay margin of `law` with `gains` on the plants of `labels`: the extra actuation delay, on top of
/// the scenario's (and `o.response_us`), that the loop takes before a run is flagged by the
/// campaign's own criteria (chatter, saturation: [`LawSummary::chattering_runs`],
/// [`LawSummary::saturating_runs`]) or its worst settled `‖e‖` grows past
/// [`MARGIN_ERROR_GROWTH`]× `base_settled` (rad, its value without the extra delay). Delays
/// `P/4 · 2^j` up to [`MARGIN_MAX_PERIODS`]` P` until one fails, then three bisections between
/// the last pass and the first failure: the loop on these plants passed at `passed_s` and
/// failed at `failed` (a measurement on them, not a bound).
pub fn delay_margin(
    s: &Scenario,
    labels: &[String],
    (law, gains): (LawName, Gains),
    base_settled: f64,
    o: &TuneOptions,
) -> Result<DelayMargin> {
    let sim = campaign::with_response(s, o.response_us)?;
    let p = s.plant().period_s;
    let mut evaluations = 0usize;
    let mut at = |d: f64| -> Result<(bool, MarginRun)> {
        let mut c = sim.clone();
        c.file.plant.actuation_delay_s += d;
        let runs = campaign::run_plants(&c, labels, law, gains, None, (o.duration_s, o.settle_s), &|| {})?;
        let r = LawSummary { law: String::new(), checked: false, gain_scale: 1.0, runs };
        evaluations += 1;
        let m = MarginRun {
            worst_settled: r.worst_settled(),
            chattering: r.chattering_runs(),
            saturating: r.saturating_runs(),
            runs: r.runs.len(),
        };
        let pass = m.worst_settled.is_finite()
            && m.chattering == 0
            && m.saturating == 0
            && m.worst_settled <= MARGIN_ERROR_GROWTH * base_settled;
        Ok((pass, m))
    };
    let (lo, hi) = bracket(0.25 * p, MARGIN_MAX_PERIODS * p, &mut at)?;
    Ok(DelayMargin { passed_s: lo, failed: hi, evaluations })
}

/// The bracket of [`delay_margin`] for a predicate `at(d) → (pass, what)`: `d = first · 2^j`
/// up to `max` until one fails, then three bisections between the last pass (0 before any) and
/// the first failure. Returns the largest delay that passed (0: none) and the smallest that
/// failed (none: every delay tried passed).
pub fn bracket<T>(
    first: f64,
    max: f64,
    at: &mut dyn FnMut(f64) -> Result<(bool, T)>,
) -> Result<(f64, Option<(f64, T)>)> {
    let (mut lo, mut hi) = (0.0f64, None::<(f64, T)>);
    let mut d = first;
    while d <= max * (1.0 + 1e-12) {
        let (pass, r) = at(d)?;
        if !pass {
            hi = Some((d, r));
            break;
        }
        lo = d;
        d *= 2.0;
    }
    if let Some((mut h, mut hr)) = hi {
        for _ in 0..3 {
            let mid = 0.5 * (lo + h);
            let (pass, r) = at(mid)?;
            if pass {
                lo = mid;
            } else {
                (h, hr) = (mid, r);
            }
        }
        hi = Some((h, hr));
    }
    Ok((lo, hi))
}

/// A candidate in words, with units.
pub fn describe(c: &Candidate) -> String {
    format!(
        "worst settled ‖e‖ {:.3e} rad, worst flip rate {:.1} %, peak torque {:.0} % of a limit{}",
        c.worst_settled,
        100.0 * c.worst_flip_rate,
        100.0 * c.worst_peak_to_limit,
        if c.smooth { "" } else { " (not smooth with the margin)" }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On the built-in scenario the search never ends worse than it started, ends smooth, and
    /// moves the gains: its own gains (certified, soft) are far from the best the plants allow
    /// (4.9·10⁻³ rad against 1.2·10⁻⁴ after a full search in release), so two short sweeps
    /// improve on them strictly — a measured claim about this scenario.
    #[test]
    fn the_search_improves_on_the_scenarios_gains_and_stays_smooth() {
        let s = Scenario::default_scenario();
        let o = TuneOptions { plants: 1, duration_s: 1.5, settle_s: 0.5, sweeps: 2, ..TuneOptions::default() };
        let t = tune(&s, &o).unwrap();
        assert!(t.start.smooth, "{}", describe(&t.start));
        assert!(t.best.smooth && t.best.score <= t.start.score, "{} / {}", describe(&t.best), describe(&t.start));
        assert!(t.best.worst_settled < t.start.worst_settled, "{} / {}", describe(&t.best), describe(&t.start));
        assert_ne!(t.best.gains, t.start.gains);
        assert!(t.evaluations > 1 && t.plants > 1);
        // Every gain stays within [controller.design]'s limits and the hold's cap.
        for i in 0..t.best.gains.n {
            let k = t.best.gains.k_a[i];
            assert!(k <= s.design_max[0][i] && t.best.gains.mu[i] <= s.design_max[2][i]);
            assert!(k <= t.k_a_caps[i].max(t.start.gains.k_a[i]), "{k} > {}", t.k_a_caps[i]);
        }
    }

    /// A gain set whose torque reaches a limit is not smooth and scores above every smooth one;
    /// so is one over the flip-rate margin; and the check's plants are the corners and new draws.
    #[test]
    fn gains_at_a_limit_or_over_the_margin_are_not_smooth() {
        let s = Scenario::default_scenario();
        let labels = campaign::plant_labels(&s, 0);
        let o = TuneOptions { duration_s: 1.5, settle_s: 0.5, ..TuneOptions::default() };
        let law = s.controller().law;
        let g = rmcd::setup::gains(&s);
        let ok = evaluate(&s, &labels[..2], law, g, &o).unwrap();
        assert!(ok.smooth && ok.score < 1.0, "{}", describe(&ok));
        // Thirty times the feedback: the start's transient drives the torque to the limits.
        let mut hard = g;
        for i in 0..g.n {
            hard.k_a[i] *= 30.0;
        }
        let c = evaluate(&s, &labels[..2], law, hard, &o).unwrap();
        assert!(!c.smooth && c.worst_peak_to_limit >= PEAK_TO_LIMIT && c.score > 1e6, "{}", describe(&c));
        // A margin no torque meets.
        let strict = TuneOptions { max_flip_rate: -1.0, ..o };
        let c = evaluate(&s, &labels[..2], law, g, &strict).unwrap();
        assert!(!c.smooth && c.score > 1e6, "{}", describe(&c));
        // The check runs the corners again and draws the search did not see.
        let check = check_labels(&s, 4, 3);
        let corners = labels.iter().filter(|l| l.starts_with("corner ")).count();
        assert_eq!(check.len(), corners + 3);
        assert_eq!(&check[corners..], ["seed 5", "seed 6", "seed 7"]);
    }

    /// The delay margin brackets what the plants do: the delay it passed passes when run again,
    /// the one it failed fails, and a stiffer loop (the tuned gains of the built-in scenario,
    /// k_a = [400, 34] N·m·s/rad, μ = 50 1/s) takes less delay than the scenario's soft one.
    #[test]
    fn the_delay_margin_brackets_the_first_failure_and_shrinks_with_stiffness() {
        let s = Scenario::default_scenario();
        let labels = campaign::plant_labels(&s, 0)[..2].to_vec();
        let o = TuneOptions { duration_s: 1.5, settle_s: 0.5, ..TuneOptions::default() };
        let law = s.controller().law;
        let soft = rmcd::setup::gains(&s);
        let mut stiff = soft;
        stiff.k_a[0] = 400.0;
        stiff.k_a[1] = 34.0;
        stiff.mu[0] = 50.0;
        stiff.mu[1] = 50.0;
        let mut margins = Vec::new();
        for g in [soft, stiff] {
            let base = evaluate(&s, &labels, law, g, &o).unwrap();
            assert!(base.smooth, "{}", describe(&base));
            let m = delay_margin(&s, &labels, (law, g), base.worst_settled, &o).unwrap();
            let again = |d: f64| {
                let mut c = s.clone();
                c.file.plant.actuation_delay_s = d;
                let runs = campaign::run_plants(&c, &labels, law, g, None, (o.duration_s, o.settle_s), &|| {}).unwrap();
                let r = LawSummary { law: String::new(), checked: false, gain_scale: 1.0, runs };
                r.chattering_runs() == 0
                    && r.saturating_runs() == 0
                    && r.worst_settled() <= MARGIN_ERROR_GROWTH * base.worst_settled
            };
            // The margin is what the plants do: a run at it passes, one at the failure fails
            // (the same runs, from a scenario that carries the delay itself).
            assert!(m.passed_s >= 0.25 * s.plant().period_s && again(m.passed_s), "{m:?}");
            if let Some((d, c)) = &m.failed {
                assert!(*d > m.passed_s && *d <= MARGIN_MAX_PERIODS * s.plant().period_s, "{m:?}");
                assert!(*d - m.passed_s <= 0.125 * *d, "the bracket is an eighth of a step: {m:?}");
                assert!(
                    c.chattering + c.saturating > 0 || c.worst_settled > MARGIN_ERROR_GROWTH * base.worst_settled,
                    "{}",
                    c.describe()
                );
                assert!(!again(*d));
            }
            margins.push(m.passed_s);
        }
        assert!(margins[1] < margins[0], "stiff {} s against soft {} s", margins[1], margins[0]);
    }

    /// The bracket on a known threshold: it passes below 1.3 and fails at and above it, so the
    /// doublings from 0.25 pass 0.25, 0.5, 1.0 and fail 2.0, and three bisections leave
    /// `[1.25, 1.375]` (1/8 of the failing step) after 7 evaluations; every delay passing gives
    /// the last grid point and no failure; the first step failing leaves `[0, first/8]`.
    #[test]
    fn the_bracket_narrows_to_an_eighth_of_the_failing_step() {
        let mut calls = Vec::new();
        let mut at = |d: f64| -> Result<(bool, f64)> {
            calls.push(d);
            Ok((d < 1.3, d))
        };
        let (lo, hi) = bracket(0.25, 16.0, &mut at).unwrap();
        assert_eq!((lo, hi), (1.25, Some((1.375, 1.375))));
        assert_eq!(calls, [0.25, 0.5, 1.0, 2.0, 1.5, 1.25, 1.375]);
        let (lo, hi) = bracket(0.25, 16.0, &mut |_| Ok((true, ()))).unwrap();
        assert_eq!((lo, hi.is_none()), (16.0, true));
        let (lo, hi) = bracket(0.25, 16.0, &mut |_| Ok((false, ()))).unwrap();
        assert_eq!((lo, hi.map(|x| x.0)), (0.0, Some(0.03125)));
    }
}
