//! The summaries that cross process and file boundaries, one serde struct each, shared by the
//! writer and every reader so that a key cannot be misspelt on one side only:
//! - [`ServeSummary`]: `rmcd serve --out DIR` → `DIR/serve-summary.json`;
//! - [`SimSummary`]: `rmc-sim --summary FILE`;
//! - [`SoakSummary`]: `rmc soak` → `soak-summary.json` (and `--json`);
//! - [`CampaignSummary`]: `rmc campaign --json`;
//! - [`DemoSummary`], [`DemoComparison`] ([`DemoFile`], either): `rmc demo` → `summary.json`.
//!
//! The JSON keys are the documented ones (README); a value that is not finite is written as
//! `null` (serde_json's rule for `f64`), hence the `Option<f64>` where a reader must expect it.
//! Depends on serde only, so that every end (daemon, plant, harness, tests) can use it.
use serde::{Deserialize, Serialize};

mod demo;
mod serve;
mod sim;
mod soak;

pub use demo::{
    CertificateSummary, DemoCertificate, DemoComparison, DemoEffort, DemoFile, DemoLatency, DemoRealtime, DemoSummary,
    Gains, Units,
};
pub use serve::{
    Allocations, CertificateRef, ControlRequests, DedicatedCore, FaultState, PageFaults, RtBudgetSummary, ServeMetrics,
    ServeSummary, Stalls, WaitOutcomes,
};
pub use sim::{SimRealtime, SimSummary};
pub use soak::{Rss, RssKb, SoakSummary};

/// Latency percentiles in µs of one histogram (`rmc_latency::percentiles_us`); an empty
/// histogram has its `count` (0) only.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Percentiles {
    /// Samples.
    pub count: u64,
    /// Smallest (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Median (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p50: Option<f64>,
    /// 90th percentile (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p90: Option<f64>,
    /// 99th percentile (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p99: Option<f64>,
    /// 99.9th percentile (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
    /// 99.99th percentile (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p9999: Option<f64>,
    /// Largest (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Mean (µs).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
}

/// What the OS granted a process (`rmc_rt::Grant`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Realtime {
    /// SCHED_FIFO priority granted, if any.
    pub fifo_priority: Option<u8>,
    /// CPU pinned to, if any.
    pub cpu: Option<usize>,
    /// `mlockall` granted.
    pub memory_locked: bool,
    /// `/dev/cpu_dma_latency` held at 0.
    pub cpu_dma_latency_zero: bool,
    /// What was refused, one sentence each.
    pub refusals: Vec<String>,
}

/// One law's row of [`CampaignSummary`] (errors in rad, torques in N·m; a value that is not
/// finite reads as `None`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CampaignLaw {
    /// Law name (`paper`, `pd-gravity`, …).
    pub law: String,
    /// Runs (plants drawn, corners included).
    pub plants: usize,
    /// The feedback-gain scale of `--equal-torque` (1 otherwise).
    pub gain_scale: f64,
    /// Whether the law is held to the certified envelope.
    pub envelope_checked: bool,
    /// Mean over the runs of the RMS ‖e‖ after settling (rad).
    pub rms_error_rad: Option<f64>,
    /// Largest ‖e‖ after settling (rad).
    pub max_error_settled_rad: Option<f64>,
    /// Largest |τ_i| (N·m).
    pub peak_torque_nm: Option<f64>,
    /// Mean of the runs' RMS torque (N·m).
    pub rms_torque_nm: Option<f64>,
    /// Runs that left the envelope (checked laws only).
    pub envelope_violations: Option<u64>,
    /// Largest ‖e(t)‖ / envelope(t) (checked laws only).
    pub worst_ratio_to_envelope: Option<f64>,
    /// Runs whose torque chatters.
    pub chattering_runs: usize,
    /// Runs that saturate.
    pub saturating_runs: usize,
    /// Largest sign-flip rate of the torque.
    pub worst_flip_rate: Option<f64>,
    /// Largest fraction of cycles at the torque limit.
    pub worst_saturated_fraction: Option<f64>,
    /// `--delay-margin`: the extra actuation delay (ms) the law's gains took on these plants
    /// before a run chattered or saturated or the worst settled ‖e‖ doubled (none: not measured).
    pub delay_margin_ms: Option<f64>,
}

/// `rmc campaign --json`: the certificate checked, and one row per law.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CampaignSummary {
    /// The certificate whose envelope is checked (none: not certified).
    pub certificate: Option<String>,
    /// Its ultimate bound on ‖e‖ (rad).
    pub e_bound_rad: Option<f64>,
    /// Why no envelope is checked although a certificate holds (its start is not covered with
    /// the torque delayed); none otherwise.
    #[serde(default)]
    pub certificate_note: Option<String>,
    /// `--equal-torque`.
    pub equal_torque: bool,
    /// How long after its state each torque acts in the runs (µs): the arm's actuation delay
    /// plus `--response-us` (absent from older files: 0).
    #[serde(default)]
    pub torque_delay_us: f64,
    /// One row per law.
    pub laws: Vec<CampaignLaw>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_histogram_has_its_count_only_and_a_full_one_reads_back() {
        assert_eq!(serde_json::to_string(&Percentiles::default()).unwrap(), r#"{"count":0}"#);
        let p = Percentiles { count: 3, p50: Some(1.5), max: Some(4.0), ..Default::default() };
        let back: Percentiles = serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }

    #[test]
    fn the_serve_summary_keeps_its_keys_and_omits_what_it_lacks() {
        let s = ServeSummary { cycles: 7, certificate: CertificateRef::none("no envelope"), ..Default::default() };
        let v: serde_json::Value = serde_json::to_value(&s).unwrap();
        assert_eq!(v["cycles"], 7);
        assert_eq!(v["metrics"]["response_us"]["count"], 0);
        assert!(v["certificate"]["name"].is_null() && v["certificate"]["note"] == "no envelope");
        assert!(v.get("recorded_cycles").is_none() && v.get("fault_last_states").is_none());
        assert!(v["allocations"]["steady_state_per_cycle"].is_null());
        let back: ServeSummary = serde_json::from_value(v).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn the_plant_summary_flattens_its_grant() {
        let s = SimSummary {
            realtime: SimRealtime { granted: true, grant: Realtime { fifo_priority: Some(70), ..Default::default() } },
            ..Default::default()
        };
        let v = serde_json::to_value(&s).unwrap();
        assert_eq!(
            (v["realtime"]["granted"].clone(), v["realtime"]["fifo_priority"].clone()),
            (true.into(), 70.into())
        );
        assert_eq!(serde_json::from_value::<SimSummary>(v).unwrap(), s);
    }
}
