//! `rmc demo`: the plant (`rmc-sim`) and the daemon (`rmcd serve`) as two processes over
//! iceoryx2, run in real time on a scenario, then a report with pictures.
//!
//! `pair` runs the two processes; `analysis` turns the daemon's per-cycle record into
//! tracking figures; `report` writes `summary.json`, `report.md` and the PNGs.
pub mod analysis;
pub mod pair;
pub mod report;

use anyhow::{Context, Result, anyhow};
use rmc_config::{LawName, Scenario};
use rmc_summary::{DemoComparison, DemoFile, DemoSummary};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Options of `rmc demo`.
#[derive(Debug, Clone)]
pub struct DemoOptions {
    /// Scenario file (none: the built-in default).
    pub config: Option<PathBuf>,
    /// Plant time per run (s).
    pub duration_s: f64,
    /// Output folder.
    pub out: PathBuf,
    /// Laws to run one after the other (empty: the scenario's law only).
    pub compare: Vec<LawName>,
    /// Seed of the plant (none: the scenario's).
    pub seed: Option<u64>,
    /// Extra arguments for `rmcd serve` (`--wait`, `--trigger`).
    pub serve_args: Vec<String>,
    /// No progress line, no report on the terminal.
    pub quiet: bool,
    /// Skip the pictures.
    pub no_plots: bool,
    /// rmc-sim applies each torque when it arrived (`rmc-sim --torque-at-arrival`), not from
    /// the period's start.
    pub torque_at_arrival: bool,
}

/// What `rmc demo` produced.
#[derive(Debug)]
pub struct DemoOutcome {
    /// `summary.json` of the top folder.
    pub summary: DemoFile,
    /// The report, as printed.
    pub report: String,
    /// No run left the certified envelope, and none failed to keep up (faults).
    pub ok: bool,
}

/// The name `rmcd serve --law` takes.
pub fn law_arg(l: LawName) -> String {
    serde_json::to_value(l).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_else(|| "paper".into())
}

fn one_run(
    o: &DemoOptions,
    s: &Scenario,
    certs: &rmcd::setup::Certificates,
    law: LawName,
    dir: &Path,
    label: &str,
    stop: &Arc<AtomicBool>,
) -> Result<(DemoSummary, String, analysis::Tracking)> {
    let period = s.plant().period_s;
    let pair_opts = pair::PairOptions {
        config: o.config.clone(),
        serve_args: o.serve_args.clone(),
        seed: o.seed,
        quiet: o.quiet,
        sim_args: if o.torque_at_arrival { vec!["--torque-at-arrival".into()] } else { Vec::new() },
        ..pair::PairOptions::new(&format!("demo-{}", std::process::id()), &law_arg(law), o.duration_s, dir, period)
    };
    let outcome = pair::run_pair(&pair_opts, label, stop)?;
    let mcap_path = dir.join("serve").join(rmcd::record::MCAP_FILE);
    let bytes = std::fs::read(&mcap_path).with_context(|| format!("reading {}", mcap_path.display()))?;
    let (cycles, torn) = analysis::Cycles::parse_mcap(&bytes, &mcap_path.display().to_string())?;
    // The envelope of the best feasible certificate, for the paper's law only (the baselines
    // are not covered); none when no certificate is feasible. Where the first torque acts after
    // the first state (an actuation delay; rmc-sim applying each torque at its arrival) the
    // sampled-data certificate's start is its delayed case (DERIVATION.md §6), maybe uncovered.
    let best = certs.best();
    let run_env = crate::campaign::envelope(s, certs, torque_late(o, s));
    let checkable = run_env.run_envelope().copied();
    let certified = law == LawName::Paper && checkable.is_some();
    let env_fn = |t: f64| checkable.map_or(f64::NAN, |e| e.bound(t));
    let envelope: Option<&dyn Fn(f64) -> f64> = if certified { Some(&env_fn) } else { None };
    let ultimate = best.map_or(f64::NAN, |b| b.e_bound);
    let settle = analysis::settling_time(checkable.map(|_| &env_fn as &dyn Fn(f64) -> f64), ultimate, o.duration_s);
    let tracking = analysis::track(&cycles, period, envelope, settle);
    let effort = analysis::effort(&cycles, &certs.plant_bounds.tau_max, period, settle);
    let run = report::Run {
        law: &pair_opts.law,
        scenario: s,
        certs,
        certified,
        effort: &effort,
        cycles: &cycles,
        torn,
        tracking: &tracking,
        pair: &outcome,
        duration_s: o.duration_s,
        torque_at_arrival: o.torque_at_arrival,
    };
    let (sum, md) = report::write_run(&run, dir, !o.no_plots)?;
    Ok((sum, md, tracking))
}

/// Runs the demo: one run of the scenario's law, or one per law of `compare` (each in its own
/// sub-folder, plus a comparison). `stop` ends it early (SIGINT/SIGTERM), still with a report.
pub fn run_demo(o: &DemoOptions, stop: Arc<AtomicBool>) -> Result<DemoOutcome> {
    if !(o.duration_s > 0.0 && o.duration_s.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", o.duration_s));
    }
    let s = match &o.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    pair::find_binary("rmc-sim")?;
    rmcd::serve::check_config_ownership(&s, o.serve_args.iter().any(|a| a == "--allow-insecure-config"))?;
    std::fs::create_dir_all(&o.out).with_context(|| format!("--out {}", o.out.display()))?;
    if !o.quiet {
        eprintln!(
            "rmc demo: {} on {} — {} s of plant time at {:.0} Hz per run; output in {}",
            s.origin,
            s.model.name(),
            o.duration_s,
            1.0 / s.plant().period_s,
            o.out.display()
        );
    }
    if !o.quiet {
        eprintln!("rmc demo: certifying the gains (Theorem 1 and the sampled-data tube certificate) …");
    }
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default())?;
    let laws: Vec<LawName> = if o.compare.is_empty() { vec![s.controller().law] } else { o.compare.clone() };
    let mut runs = Vec::new();
    for (i, &law) in laws.iter().enumerate() {
        let name = law_arg(law);
        let dir = if o.compare.is_empty() { o.out.clone() } else { o.out.join(&name) };
        std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
        let label = if laws.len() > 1 { format!("[{}/{} {name}]", i + 1, laws.len()) } else { format!("[{name}]") };
        let (sum, md, tracking) = one_run(o, &s, &certs, law, &dir, &label, &stop)?;
        runs.push((name, sum, md, tracking));
        if stop.load(std::sync::atomic::Ordering::Relaxed) {
            break;
        }
    }
    // A run is fine without envelope violations and faults; the certified law's run also
    // without chatter or saturation (a limit cycle is never good tracking).
    let ok = runs.iter().all(|(_, sum, _, _)| {
        sum.envelope_violations == 0 && sum.faults == 0 && (!sum.certificate.applies_to_this_law || sum.effort.smooth)
    });
    if runs.len() == 1 && o.compare.is_empty() {
        let (_, sum, md, _) = runs.pop().expect("one run");
        return Ok(DemoOutcome { summary: DemoFile::One(Box::new(sum)), report: md, ok });
    }
    // The comparison: a table, an overlaid error plot, and every run's summary.
    let md = comparison_table(o, &s, &certs, &runs);
    if !o.no_plots {
        compare_plot(o, &s, &certs, &runs)?;
    }
    let summary = DemoFile::Compare(DemoComparison {
        laws: runs.iter().map(|r| r.0.clone()).collect(),
        runs: runs.iter().map(|r| (r.0.clone(), r.1.clone())).collect(),
    });
    std::fs::write(o.out.join("summary.json"), serde_json::to_string_pretty(&summary)?)?;
    std::fs::write(o.out.join("report.md"), &md)?;
    Ok(DemoOutcome { summary, report: md, ok })
}

/// The first torque of a run acts after its state: rmc-sim applies torques at their arrival,
/// or the arm has an actuation delay ([`crate::campaign::envelope`]'s `delayed`).
fn torque_late(o: &DemoOptions, s: &Scenario) -> bool {
    o.torque_at_arrival || crate::campaign::delayed(s)
}

/// One run of the demo: its law's name, its `summary.json`, its report and its tracking.
type RunOutcome = (String, DemoSummary, String, analysis::Tracking);

/// The comparison's report: the scenario, one row per law (errors, torques, effort, envelope,
/// misses, latency), the certificate and where the pictures are.
fn comparison_table(o: &DemoOptions, s: &Scenario, certs: &rmcd::setup::Certificates, runs: &[RunOutcome]) -> String {
    let mut md = format!("# rmc demo — {} laws compared on {}\n\n", runs.len(), s.model.name());
    md += &report::scenario_paragraph(s, "each of the laws below", (o.duration_s, o.torque_at_arrival), None);
    md += "\n\n| law | RMS ‖e‖ (rad) | max ‖e‖ settled (rad) | peak τ (N·m) | RMS τ (N·m) | chatter / saturation | envelope violations | misses | response p99 (µs) | RTT p99 (µs) |\n|---|---|---|---|---|---|---|---|---|---|\n";
    let max_of = |v: &[f64]| v.iter().copied().filter(|x| x.is_finite()).fold(0.0, f64::max);
    let uncovered = matches!(
        crate::campaign::envelope(s, certs, torque_late(o, s)),
        crate::campaign::CertifiedEnvelope::Uncovered(_)
    );
    for (name, sum, _, _) in runs {
        let _ = writeln!(
            md,
            "| {name} | {:.3e} | {:.3e} | {:.2} | {:.2} | {} | {} | {} | {:.1} | {:.1} |",
            sum.rms_error,
            sum.max_error_settled,
            max_of(&sum.torque_peak),
            max_of(&sum.torque_rms),
            if sum.effort.smooth { "smooth" } else { &sum.effort.verdict },
            if sum.envelope_checks > 0 {
                sum.envelope_violations.to_string()
            } else if name == "paper" && uncovered {
                "start not covered".into()
            } else {
                "not certified".into()
            },
            sum.deadline_misses,
            sum.response_us.p99.unwrap_or(f64::NAN),
            sum.rtt_us.p99.unwrap_or(f64::NAN),
        );
    }
    match certs.best() {
        Some(b) => {
            let _ = writeln!(
                md,
                "\nCertified for the paper's law ({}): ‖e‖ ≤ {:.4} rad ultimately ({}){}.",
                b.name,
                b.e_bound,
                if b.guaranteed { "guaranteed" } else { "estimated" },
                if uncovered {
                    "; but not from this start, whose first torque acts after the first state (DERIVATION.md §6, case 3): no run is checked against it"
                } else {
                    ""
                }
            );
        }
        None => md += "\nNo certificate is feasible for the scenario's gains: no run is checked against an envelope.\n",
    }
    let _ = writeln!(
        md,
        "\nOverlaid errors: `{}/compare_error.png`; each law's full report: `{}/<law>/report.md`.",
        o.out.display(),
        o.out.display()
    );
    md
}

/// `compare_error.png`: every law's ‖e(t)‖ overlaid, with the certified envelope.
fn compare_plot(o: &DemoOptions, s: &Scenario, certs: &rmcd::setup::Certificates, runs: &[RunOutcome]) -> Result<()> {
    let mut series: Vec<rmc_plots::Series> = runs
        .iter()
        .enumerate()
        .map(|(i, (name, _, _, t))| {
            rmc_plots::Series::new(name.clone(), t.t.iter().copied().zip(t.e_norm.iter().copied()).collect(), i)
        })
        .collect();
    if let Some((_, _, _, t)) = runs.iter().find(|r| !r.3.envelope.is_empty()) {
        series.push(
            rmc_plots::Series::new(
                format!("certified envelope ({})", certs.best().map_or("none", |b| b.name)),
                t.t.iter().copied().zip(t.envelope.iter().copied()).collect(),
                runs.len(),
            )
            .bold(),
        );
    }
    rmc_plots::chart(
        &o.out.join("compare_error.png"),
        &rmc_plots::Chart {
            title: format!("tracking error by law — {}", s.model.name()),
            x_label: "t since activation (s)".into(),
            y_label: "‖e‖ (rad)".into(),
            y_scale: rmc_plots::Scale::Log,
            series,
        },
    )
}
