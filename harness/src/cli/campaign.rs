//! `rmc campaign`: the Monte Carlo check of the certificate, in-process, with a table per law.
use anyhow::{Result, anyhow};
use clap::Args;
use rmc_config::{LawName, Scenario};
use std::path::PathBuf;

/// Arguments of `rmc campaign`.
#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Plants drawn uniformly from Ψ (the corners that matter are added: all low, all high, and
    /// each body and the payload high against the rest low, and the reverse).
    #[arg(long, default_value_t = 200)]
    pub plants: usize,
    /// Simulated time per run (s).
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// "After settling" starts here (s); default: 1 s, or half the duration when shorter.
    #[arg(long)]
    pub settle: Option<f64>,
    /// Laws to run, comma-separated (paper, pd-gravity, pd-feedforward, computed-torque,
    /// slotine-li, sliding-mode, adaptive); default: the scenario's.
    #[arg(long, value_delimiter = ',')]
    pub laws: Vec<String>,
    /// Scale each baseline's feedback gains so that its peak torque on the nominal plant matches
    /// the paper law's, then compare (a fair comparison: the same torque for every law).
    #[arg(long)]
    pub equal_torque: bool,
    /// The controller's response after each state (µs, 0 to the deadline D): every torque acts
    /// this much later (on top of `plant.actuation_delay_s`); the envelope stays the
    /// certificate's, whose hold covers any response up to D.
    #[arg(long, default_value_t = 0.0)]
    pub response_us: f64,
    /// Also measure each law's delay margin on the same plants: the extra actuation delay its
    /// gains take before a run chatters or saturates or its worst settled ‖e‖ doubles (about 8
    /// more campaigns per law).
    #[arg(long)]
    pub delay_margin: bool,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Parses a law name (the daemon's parser, so that `rmcd serve --law` and `rmc` agree).
pub use rmcd::setup::law;

/// `x` where it is finite (JSON writes the others as `null`).
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// The campaign's results as [`rmc_summary::CampaignSummary`] (`--json`).
fn campaign_summary(
    res: &[rmc_harness::campaign::LawSummary],
    env: Option<(&'static str, &rmc_harness::campaign::RunEnvelope)>,
    equal_torque: bool,
    torque_delay_us: f64,
) -> rmc_summary::CampaignSummary {
    let law = |r: &rmc_harness::campaign::LawSummary| rmc_summary::CampaignLaw {
        law: r.law.clone(),
        plants: r.runs.len(),
        gain_scale: r.gain_scale,
        envelope_checked: r.checked,
        rms_error_rad: finite(r.mean_rms_error()),
        max_error_settled_rad: finite(r.worst_settled()),
        peak_torque_nm: finite(r.peak_torque()),
        rms_torque_nm: finite(r.mean_rms_torque()),
        envelope_violations: r.checked.then(|| r.violations()),
        worst_ratio_to_envelope: if r.checked { finite(r.worst_ratio()) } else { None },
        chattering_runs: r.chattering_runs(),
        saturating_runs: r.saturating_runs(),
        worst_flip_rate: finite(r.worst_flip_rate()),
        worst_saturated_fraction: finite(r.worst_saturated()),
        delay_margin_ms: None,
    };
    rmc_summary::CampaignSummary {
        certificate: env.map(|(n, _)| n.to_string()),
        e_bound_rad: env.and_then(|(_, e)| finite(e.ultimate())),
        certificate_note: None,
        equal_torque,
        torque_delay_us,
        laws: res.iter().map(law).collect(),
    }
}

/// Runs `rmc campaign`.
pub fn run(a: &CampaignArgs) -> Result<bool> {
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", a.duration));
    }
    let s = match &a.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    let laws: Vec<LawName> = if a.laws.is_empty() {
        vec![s.controller().law]
    } else {
        a.laws.iter().map(|l| law(l)).collect::<Result<_>>()?
    };
    let settle = a.settle.unwrap_or(1.0f64.min(0.5 * a.duration));
    if !(settle >= 0.0 && settle < a.duration) {
        return Err(anyhow!("--settle: expected seconds in [0, --duration = {}), got {settle}", a.duration));
    }
    let sim = rmc_harness::campaign::with_response(&s, a.response_us)?;
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default())?;
    use rmc_harness::campaign::CertifiedEnvelope;
    let cert_env = rmc_harness::campaign::envelope(&sim, &certs, rmc_harness::campaign::delayed(&sim));
    let env = match &cert_env {
        CertifiedEnvelope::Check(name, e) => Some((*name, e)),
        _ => None,
    };
    let checked_law = laws.iter().any(|l| rmc_harness::campaign::certified(*l));
    eprintln!(
        "campaign: {} plants ({} uniform draws + corners of Ψ) × {} laws, {} s each at {} Hz, each torque acting {:.0} µs after its state{}; {}",
        rmc_harness::campaign::plant_labels(&s, a.plants).len(),
        a.plants,
        laws.len(),
        a.duration,
        1.0 / s.plant().period_s,
        sim.plant().actuation_delay_s * 1e6,
        if a.equal_torque { ", baselines at the paper law's peak torque" } else { "" },
        match (&cert_env, checked_law) {
            (CertifiedEnvelope::Check(name, e), true) => format!(
                "the paper law is checked against the {name} certificate's envelope (‖e‖ ≤ {:.4} rad ultimately{})",
                e.ultimate(),
                if e.lead_s > 0.0 {
                    format!("; the torque delayed, its clock starts {:.2} ms after the first state", e.lead_s * 1e3)
                } else {
                    String::new()
                }
            ),
            (CertifiedEnvelope::Uncovered(name), true) => format!(
                "the {name} certificate does not cover this start with the torque delayed (the start's errors widened over the hold exceed its level set): no envelope check"
            ),
            (CertifiedEnvelope::None, _) =>
                "no certificate holds for the scenario's gains: no envelope check (`rmcd bound` says why)".to_string(),
            (_, false) => "no certified law among these: no envelope check".to_string(),
        }
    );
    let opts = rmc_harness::campaign::CampaignOptions {
        plants: a.plants,
        duration_s: a.duration,
        settle_s: settle,
        envelope: env.map(|(_, e)| e),
        equal_torque: a.equal_torque,
        progress: true,
    };
    let res = rmc_harness::campaign::run(&sim, &laws, &opts)?;
    let margins = if a.delay_margin { Some(delay_margins(&s, a, &laws, &res, settle)?) } else { None };
    if a.json {
        let mut v = campaign_summary(&res, env, a.equal_torque, s.plant().actuation_delay_s * 1e6 + a.response_us);
        if let CertifiedEnvelope::Uncovered(name) = &cert_env {
            v.certificate_note = Some(format!(
                "{name} holds for these gains but does not cover this start with the torque delayed: no envelope check"
            ));
        }
        if let Some(m) = &margins {
            for (row, m) in v.laws.iter_mut().zip(m) {
                row.delay_margin_ms = Some(m.passed_s * 1e3);
            }
        }
        println!("{}", serde_json::to_string(&v)?);
    } else {
        print_table(&res, settle);
        if let Some(m) = &margins {
            print_margins(&res, m, s.plant().period_s);
        }
    }
    // The exit code judges the certified law against its envelope only.
    Ok(res.iter().filter(|r| r.checked).all(|r| r.violations() == 0))
}

/// Each law's delay margin ([`rmc_harness::tune::delay_margin`]) on the campaign's plants, with
/// the gains it ran (scaled under `--equal-torque`) and its worst settled ‖e‖ as the base.
fn delay_margins(
    s: &Scenario,
    a: &CampaignArgs,
    laws: &[LawName],
    res: &[rmc_harness::campaign::LawSummary],
    settle: f64,
) -> Result<Vec<rmc_harness::tune::DelayMargin>> {
    let labels = rmc_harness::campaign::plant_labels(s, a.plants);
    let o = rmc_harness::tune::TuneOptions {
        duration_s: a.duration,
        settle_s: settle,
        response_us: a.response_us,
        ..Default::default()
    };
    laws.iter()
        .zip(res)
        .map(|(&law, r)| {
            eprintln!("campaign: {}: delay margin, {}", r.law, rmc_harness::tune::margin_plan(s, labels.len()));
            let g = rmc_harness::campaign::scaled(law, rmcd::setup::gains(s), r.gain_scale);
            rmc_harness::tune::delay_margin(s, &labels, (law, g), r.worst_settled(), &o)
        })
        .collect()
}

/// The delay margins under the table, one line per law.
fn print_margins(res: &[rmc_harness::campaign::LawSummary], m: &[rmc_harness::tune::DelayMargin], period_s: f64) {
    for (r, m) in res.iter().zip(m) {
        let why = m.outcome(period_s);
        println!(
            "delay margin {:<16} {:.3} ms of extra actuation delay: no chatter, no saturation, settled ‖e‖ within {}× ({why}; {} campaigns, measured, not a bound)",
            r.law,
            m.passed_s * 1e3,
            rmc_harness::tune::MARGIN_ERROR_GROWTH,
            m.evaluations
        );
    }
}

/// The campaign as a table for a person: one row per law, and what the columns mean.
fn print_table(res: &[rmc_harness::campaign::LawSummary], settle: f64) {
    println!(
        "{:<16} {:>7} {:>8} {:>14} {:>18} {:>14} {:>14} {:>11} {:>10} {:>9} {:>9}",
        "law",
        "plants",
        "gain ×",
        "RMS ‖e‖ (rad)",
        "max ‖e‖ settled",
        "peak τ (N·m)",
        "RMS τ (N·m)",
        "violations",
        "max e/env",
        "chatter",
        "saturate"
    );
    for r in res {
        let (v, w) = if r.checked {
            (r.violations().to_string(), format!("{:.2e}", r.worst_ratio()))
        } else {
            ("—".to_string(), "—".to_string())
        };
        println!(
            "{:<16} {:>7} {:>8.3} {:>14.6} {:>18.6} {:>14.3} {:>14.3} {:>11} {:>10} {:>9} {:>9}",
            r.law,
            r.runs.len(),
            r.gain_scale,
            r.mean_rms_error(),
            r.worst_settled(),
            r.peak_torque(),
            r.mean_rms_torque(),
            v,
            w,
            format!("{}/{}", r.chattering_runs(), r.runs.len()),
            format!("{}/{}", r.saturating_runs(), r.runs.len())
        );
    }
    println!(
        "violations: samples of the certified law outside its envelope (— : not checked: a baseline, or no certificate); chatter/saturate: runs whose torque after {} s flips its increment on > 20 % of cycles / sits at a limit on > 1 % (joint by joint); gain ×: the factor on the feedback gains (--equal-torque)",
        settle
    );
}
