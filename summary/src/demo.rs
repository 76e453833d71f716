//! `summary.json` of `rmc demo`: one run ([`DemoSummary`]), or with `--compare` the
//! comparison ([`DemoComparison`]) in the top folder and one [`DemoSummary`] per law's folder.
//!
//! Errors are in rad (m for prismatic joints), torques in N·m (N), latencies in µs, times in s.
//! A value that is not finite is written as `null`; a plain `f64` reads such a `null` back as NaN.
use crate::{Realtime, SimRealtime};
use serde::{Deserialize, Deserializer, Serialize};
use std::collections::BTreeMap;

/// Reads a number, or `null` (what serde_json writes for a value that is not finite) as NaN.
fn nan<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// Reads a list of numbers, each `null` as NaN.
fn nans<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<f64>, D::Error> {
    Ok(Vec::<Option<f64>>::deserialize(d)?.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// One run of the demo: the scenario, its certificate, tracking, effort and timing.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoSummary {
    /// Law name as given to `rmcd serve` (`paper`, `pd-gravity`, …).
    pub law: String,
    /// Where the scenario came from (its file, or the built-in default).
    pub scenario: String,
    /// Robot model name.
    pub robot_model: String,
    /// Joint names.
    pub joints: Vec<String>,
    /// Plant time asked for (s).
    #[serde(deserialize_with = "nan")]
    pub duration_s: f64,
    /// Wall time of the run (s).
    #[serde(deserialize_with = "nan")]
    pub wall_s: f64,
    /// Ended early by SIGINT/SIGTERM.
    pub interrupted: bool,
    /// Control period (µs).
    #[serde(deserialize_with = "nan")]
    pub period_us: f64,
    /// Deadline (µs).
    #[serde(deserialize_with = "nan")]
    pub deadline_us: f64,
    /// The best feasible certificate of the paper's law with the scenario's gains.
    pub certificate: DemoCertificate,
    /// Every certificate tried.
    pub certificates: Vec<CertificateSummary>,
    /// The ultimate bound on ‖e‖ this run is held to (rad; none when not certified).
    pub e_bound: Option<f64>,
    /// Chatter and saturation after settling.
    pub effort: DemoEffort,
    /// RMS of ‖e‖ over the active cycles (rad).
    #[serde(deserialize_with = "nan")]
    pub rms_error: f64,
    /// RMS of |e_i| per joint (rad, m).
    #[serde(deserialize_with = "nans")]
    pub rms_error_per_joint: Vec<f64>,
    /// Largest ‖e‖ after settling (rad).
    #[serde(deserialize_with = "nan")]
    pub max_error_settled: f64,
    /// Largest |e_i| after settling per joint (rad, m).
    #[serde(deserialize_with = "nans")]
    pub max_error_settled_per_joint: Vec<f64>,
    /// Largest ‖e‖ (rad).
    #[serde(deserialize_with = "nan")]
    pub max_error: f64,
    /// Time after activation from which the run counts as settled (s).
    #[serde(deserialize_with = "nan")]
    pub settle_s: f64,
    /// Cycles with ‖e‖ above the envelope.
    pub envelope_violations: u64,
    /// Cycles checked against the envelope (0: not certified).
    pub envelope_checks: usize,
    /// Largest ‖e(t)‖ / envelope(t) (none without envelope checks).
    pub worst_envelope_ratio: Option<f64>,
    /// Largest |τ_i| per joint (N·m, N).
    #[serde(deserialize_with = "nans")]
    pub torque_peak: Vec<f64>,
    /// RMS of τ_i per joint (N·m, N).
    #[serde(deserialize_with = "nans")]
    pub torque_rms: Vec<f64>,
    /// States answered by rmcd.
    pub cycles: u64,
    /// Cycles with the law active.
    pub active_cycles: usize,
    /// Cycles in the daemon's per-cycle record.
    pub recorded_cycles: usize,
    /// Torn records dropped while reading it.
    pub torn_records: usize,
    /// States published by the plant.
    pub plant_cycles: u64,
    /// Plant-side deadline misses (no valid torque within the deadline).
    pub deadline_misses: u64,
    /// Answers after the deadline.
    pub late_answers: u64,
    /// Responses later than the deadline by the daemon's clock.
    pub daemon_deadline_misses: u64,
    /// Periods the plant itself overran (host stalls).
    pub plant_overruns: u64,
    /// Faults the daemon entered.
    pub faults: u64,
    /// The daemon's fault cause at the end, in words (`none` without one).
    pub fault_cause: String,
    /// Round trip, state publish → torque receipt, by the plant's clock (µs).
    pub rtt_us: DemoLatency,
    /// Response, state publish → torque publish, by the daemon's clock (µs).
    pub response_us: DemoLatency,
    /// Every real-time request of both processes granted.
    pub realtime_granted: bool,
    /// What the OS granted each process.
    pub realtime: DemoRealtime,
    /// Minor + major page faults of the control thread per cycle.
    #[serde(deserialize_with = "nan")]
    pub page_faults_per_cycle: f64,
    /// The units of the figures above, in words.
    pub units: Units,
    /// The run's folder.
    pub out: String,
}

/// The certificate a demo run is judged by (the best feasible one; its fields are none or
/// false when none is feasible).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoCertificate {
    /// `paper` (Theorem 1) or `sampled-tube`; none when no certificate is feasible.
    pub name: Option<String>,
    /// Some certificate is feasible.
    pub feasible: bool,
    /// Its model bounds are guaranteed (enclosures), not estimated.
    pub guaranteed: bool,
    /// The period and the latency are inside its bound.
    pub sampled_data: bool,
    /// This run's law is the one it covers (the paper's law).
    pub applies_to_this_law: bool,
    /// Ultimate bound on ‖e‖ (rad).
    pub e_bound_rad: Option<f64>,
    /// Ultimate bound on ‖e_s‖ (rad/s).
    pub es_bound_rad_per_s: Option<f64>,
    /// The scenario's gains, per joint.
    pub gains: Gains,
    /// Its notes (empty when none is feasible).
    pub notes: Vec<String>,
}

/// The paper law's gains, per joint.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Linear damping k_a (N·m·s/rad).
    #[serde(deserialize_with = "nans")]
    pub k_a: Vec<f64>,
    /// Cubic damping k_c (N·m·s/rad³).
    #[serde(deserialize_with = "nans")]
    pub k_c: Vec<f64>,
    /// Sliding-variable slope μ (1/s).
    #[serde(deserialize_with = "nans")]
    pub mu: Vec<f64>,
}

/// One certificate of the paper's law (`rmcd::setup::summary_json`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CertificateSummary {
    /// `paper` (Theorem 1) or `sampled-tube`.
    pub name: String,
    /// The certificate holds (every condition and check).
    pub feasible: bool,
    /// Its model bounds are guaranteed (enclosures), not estimated.
    pub guaranteed: bool,
    /// Ultimate bound on ‖e‖ (rad; none when not finite).
    pub e_bound: Option<f64>,
    /// Ultimate bound on ‖e_s‖ (rad/s; none when not finite).
    pub es_bound: Option<f64>,
    /// The period and the latency are inside the bound.
    pub sampled_data: bool,
    /// The law's torque provably stays within the limits.
    pub torque_limits_ok: bool,
    /// The tube's half-widths (rad), where the certificate has one.
    pub tube_radius: Option<Vec<f64>>,
    /// What limits it, what failed, what the user should know.
    pub notes: Vec<String>,
}

/// Chatter and saturation of the torque after settling (`rmc_control::effort::Effort`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoEffort {
    /// Fraction of cycles with |τ_i| at its limit, per joint (0–1).
    #[serde(deserialize_with = "nans")]
    pub saturated_fraction: Vec<f64>,
    /// Fraction of cycles whose torque increment changed sign, per joint (0–1).
    #[serde(deserialize_with = "nans")]
    pub increment_flip_rate: Vec<f64>,
    /// Joints that chatter, 1-based.
    pub chattering_joints: Vec<usize>,
    /// Joints that saturate, 1-based.
    pub saturating_joints: Vec<usize>,
    /// Neither chatter nor saturation.
    pub smooth: bool,
    /// The verdict in words.
    pub verdict: String,
    /// Cycles counted.
    pub cycles: u64,
}

/// The percentiles the demo carries of one latency (µs); `null` where the histogram is empty.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoLatency {
    /// Median (µs).
    pub p50: Option<f64>,
    /// 99th percentile (µs).
    pub p99: Option<f64>,
    /// 99.9th percentile (µs).
    pub p999: Option<f64>,
    /// 99.99th percentile (µs).
    pub p9999: Option<f64>,
    /// Largest (µs).
    pub max: Option<f64>,
    /// Samples.
    pub count: u64,
}

impl From<&crate::Percentiles> for DemoLatency {
    fn from(v: &crate::Percentiles) -> DemoLatency {
        DemoLatency { p50: v.p50, p99: v.p99, p999: v.p999, p9999: v.p9999, max: v.max, count: v.count }
    }
}

/// What the OS granted each of the two processes.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoRealtime {
    /// The daemon's grant.
    pub rmcd: Realtime,
    /// The plant's grant.
    pub rmc_sim: SimRealtime,
}

/// The units of a demo summary's figures, in words.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Units {
    /// `rad (m for prismatic joints)`.
    pub error: String,
    /// `N·m (N)`.
    pub torque: String,
    /// `µs`.
    pub latency: String,
    /// `s`.
    pub time: String,
}

impl Default for Units {
    fn default() -> Units {
        Units {
            error: "rad (m for prismatic joints)".into(),
            torque: "N·m (N)".into(),
            latency: "µs".into(),
            time: "s".into(),
        }
    }
}

/// `rmc demo --compare`: the laws in the order run, and each law's [`DemoSummary`] by name.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DemoComparison {
    /// Law names, in the order run.
    pub laws: Vec<String>,
    /// Each law's summary (keys sorted by name, as serde_json always wrote them).
    pub runs: BTreeMap<String, DemoSummary>,
}

/// The top folder's `summary.json`: one run, or a comparison.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum DemoFile {
    /// `--compare`: several laws.
    Compare(DemoComparison),
    /// The scenario's law only.
    One(Box<DemoSummary>),
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Parses `text` as a [`DemoFile`] and checks that writing it back gives the same JSON.
    fn round_trip(text: &str) -> DemoFile {
        let raw: serde_json::Value = serde_json::from_str(text).unwrap();
        let typed: DemoFile = serde_json::from_str(text).unwrap();
        assert_eq!(serde_json::to_value(&typed).unwrap(), raw);
        typed
    }

    #[test]
    fn a_demo_summary_written_by_rmc_demo_reads_back_unchanged() {
        // `rmc demo --duration 2` before the summary was typed (written with `json!`).
        let DemoFile::One(s) = round_trip(include_str!("../fixtures/demo-summary.json")) else {
            panic!("one run read as a comparison")
        };
        assert_eq!((s.law.as_str(), s.certificate.applies_to_this_law), ("paper", true));
        assert!(s.e_bound.is_some() && s.rtt_us.p99.is_some() && s.units == Units::default());
    }

    #[test]
    fn a_demo_comparison_written_by_rmc_demo_reads_back_unchanged() {
        // `rmc demo --duration 2 --compare paper,pd-gravity`, before the summary was typed.
        let DemoFile::Compare(c) = round_trip(include_str!("../fixtures/demo-compare-summary.json")) else {
            panic!("a comparison read as one run")
        };
        assert_eq!(c.laws, ["paper", "pd-gravity"]);
        let baseline = &c.runs["pd-gravity"];
        assert!(baseline.e_bound.is_none() && baseline.worst_envelope_ratio.is_none() && baseline.envelope_checks == 0);
    }
}
