//! The Monte Carlo campaign: many plants drawn from Ψ (plus its corners), each run in-process
//! under each law (RK4 plant library, no IPC), with ‖e(t)‖ checked against the certified
//! envelope at every sample.
use crate::setup;
use anyhow::Result;
use config::{DrawMode, LawName, Scenario};
use control::certificate::Certificate;
use plant_sim::Plant;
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
    /// RMS of ‖τ‖ (N·m).
    pub rms_torque: f64,
    /// Samples where ‖e(t)‖ exceeded the envelope.
    pub violations: u64,
    /// The largest ratio ‖e(t)‖ / envelope(t).
    pub worst_ratio: f64,
}

/// The results of one law over every plant.
#[derive(Clone, Debug)]
pub struct LawSummary {
    /// Law name.
    pub law: String,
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
}

/// Whether ‖e‖ = `e` leaves the envelope `env` (with a rounding margin of 1e-9 relative):
/// a tracking error that is not a number (the plant blew up) is a violation too, never a pass.
pub fn violates(e: f64, env: f64) -> bool {
    !e.is_finite() || e > env * (1.0 + 1e-9) + 1e-12
}

/// Runs one plant under one law for `duration_s`.
pub fn run_one(
    s: &Scenario,
    plant: &mut Plant,
    law: LawName,
    cert: &Certificate,
    duration_s: f64,
    settle_s: f64,
) -> Result<RunResult> {
    let mut ctl = setup::controller(s, law, duration_s)?;
    let dt = s.plant().period_s;
    let n = plant.dof();
    let steps = (duration_s / dt).round() as u64;
    let (mut se, mut st, mut peak, mut maxs, mut viol, mut worst) = (0.0, 0.0, 0.0f64, 0.0f64, 0u64, 0.0f64);
    for k in 0..steps {
        let t = k as f64 * dt;
        let (q, qd) = plant.measure();
        let (qt, _) = plant.state();
        let d = ctl.desired(k);
        let e = (0..n).map(|i| (qt[i] - d.q[i]).powi(2)).sum::<f64>().sqrt();
        let tau = ctl.torque(k, &q, &qd);
        let applied = plant.step(&tau);
        let env = cert.envelope(t);
        if violates(e, env) {
            viol += 1;
        }
        worst = worst.max(e / env.max(1e-300));
        se += e * e;
        st += (0..n).map(|i| applied[i] * applied[i]).sum::<f64>();
        peak = (0..n).fold(peak, |m, i| m.max(applied[i].abs()));
        if t >= settle_s {
            maxs = maxs.max(e);
        }
    }
    let m = steps.max(1) as f64;
    Ok(RunResult {
        rms_error: (se / m).sqrt(),
        max_error_settled: maxs,
        peak_torque: peak,
        rms_torque: (st / m).sqrt(),
        violations: viol,
        worst_ratio: worst,
    })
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

/// Runs every law on every plant (two worker threads), with a progress line on stderr when
/// `progress`.
pub fn run(
    s: &Scenario,
    laws: &[LawName],
    n: usize,
    duration_s: f64,
    settle_s: f64,
    cert: &Certificate,
    progress: bool,
) -> Result<Vec<LawSummary>> {
    let labels = plant_labels(s, n);
    let count = labels.len();
    let total = count * laws.len();
    let done = AtomicUsize::new(0);
    let mut summaries = Vec::new();
    for &law in laws {
        let chunks: [Vec<&String>; 2] =
            [labels.iter().step_by(2).collect(), labels.iter().skip(1).step_by(2).collect()];
        let results: Vec<Result<Vec<RunResult>>> = std::thread::scope(|scope| {
            let handles: Vec<_> = chunks
                .into_iter()
                .map(|chunk| {
                    let done = &done;
                    scope.spawn(move || {
                        let mut out = Vec::new();
                        for label in chunk {
                            let mut p = make_plant(s, label)?;
                            out.push(run_one(s, &mut p, law, cert, duration_s, settle_s)?);
                            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                            if progress && (k * 50 / total != (k - 1) * 50 / total || k == total) {
                                eprint!("\rcampaign: {k}/{total} runs ({count} plants × {} laws)   ", laws.len());
                                let _ = std::io::stderr().flush();
                            }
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
        let name = serde_json::to_value(law).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default();
        summaries.push(LawSummary { law: name, runs });
    }
    if progress {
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
