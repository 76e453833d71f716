//! The demo's report: `summary.json`, `report.md` (also printed) and the pictures.
use super::analysis::{Cycles, Tracking};
use super::pair::PairOutcome;
use anyhow::{Context, Result};
use rmc_config::Scenario;
use rmc_control::effort::Effort;
use rmc_dynamics::JointKind;
use rmc_plots::{Bin, Chart, Distribution, Scale, Series};
use rmc_summary::{
    CertificateSummary, DemoCertificate, DemoEffort, DemoLatency, DemoRealtime, DemoSummary, Gains, Realtime, Units,
};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::Path;

/// Everything known about one run.
#[derive(Debug)]
pub struct Run<'a> {
    /// Law name as given to `rmcd serve`.
    pub law: &'a str,
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The certificates of the scenario's paper-law gains.
    pub certs: &'a rmcd::setup::Certificates,
    /// Whether this run is checked against a certificate's envelope (the paper's law, and a
    /// feasible certificate).
    pub certified: bool,
    /// Chatter and saturation after settling.
    pub effort: &'a Effort,
    /// The per-cycle record.
    pub cycles: &'a Cycles,
    /// Torn records dropped while reading it.
    pub torn: usize,
    /// Tracking figures.
    pub tracking: &'a Tracking,
    /// The two processes' summaries.
    pub pair: &'a PairOutcome,
    /// Plant time asked for (s).
    pub duration_s: f64,
    /// rmc-sim applied each torque when it arrived.
    pub torque_at_arrival: bool,
}

fn units(s: &Scenario) -> Vec<(&'static str, &'static str)> {
    s.model
        .joints()
        .iter()
        .map(|j| match j.kind {
            JointKind::Revolute => ("rad", "N·m"),
            JointKind::Prismatic => ("m", "N"),
        })
        .collect()
}

/// The certificate a run is judged by: the best feasible one, with the scenario's gains.
fn certificate(r: &Run) -> DemoCertificate {
    let best = r.certs.best();
    let g = rmcd::setup::gains(r.scenario);
    DemoCertificate {
        name: best.map(|b| b.name.to_string()),
        feasible: best.is_some(),
        guaranteed: best.is_some_and(|b| b.guaranteed),
        sampled_data: best.is_some_and(|b| b.sampled_data),
        applies_to_this_law: r.certified,
        e_bound_rad: best.map(|b| b.e_bound),
        es_bound_rad_per_s: best.map(|b| b.es_bound),
        gains: Gains { k_a: g.list(&g.k_a), k_c: g.list(&g.k_c), mu: g.list(&g.mu) },
        notes: best.map(|b| b.notes.clone()).unwrap_or_default(),
    }
}

/// One certificate tried, its bounds `None` where not finite.
fn certificate_summary(c: &rmc_control::certificate::Summary) -> CertificateSummary {
    let num = |x: f64| x.is_finite().then_some(x);
    CertificateSummary {
        name: c.name.to_string(),
        feasible: c.feasible,
        guaranteed: c.guaranteed,
        e_bound: num(c.e_bound),
        es_bound: num(c.es_bound),
        sampled_data: c.sampled_data,
        torque_limits_ok: c.torque_limits_ok,
        tube_radius: c.tube_radius.clone(),
        notes: c.notes.clone(),
    }
}

/// Chatter and saturation after settling, joints 1-based.
fn effort(e: &Effort) -> DemoEffort {
    DemoEffort {
        saturated_fraction: e.saturated.clone(),
        increment_flip_rate: e.flip_rate.clone(),
        chattering_joints: e.chattering().iter().map(|i| i + 1).collect(),
        saturating_joints: e.saturating().iter().map(|i| i + 1).collect(),
        smooth: e.smooth(),
        verdict: e.verdict(),
        cycles: e.cycles,
    }
}

/// `summary.json` of one run.
pub fn summary(r: &Run, dir: &Path) -> DemoSummary {
    let t = r.tracking;
    let (serve, sim) = (&r.pair.serve, &r.pair.sim);
    DemoSummary {
        law: r.law.to_string(),
        scenario: r.scenario.origin.clone(),
        robot_model: r.scenario.model.name().to_string(),
        joints: r.scenario.model.joint_names().iter().map(|n| n.to_string()).collect(),
        duration_s: r.duration_s,
        wall_s: r.pair.wall_s,
        interrupted: r.pair.interrupted,
        period_us: r.scenario.plant().period_s * 1e6,
        deadline_us: r.scenario.deadline_s * 1e6,
        certificate: certificate(r),
        certificates: r.certs.summaries.iter().map(certificate_summary).collect(),
        e_bound: if r.certified { r.certs.best().map(|b| b.e_bound) } else { None },
        effort: effort(r.effort),
        rms_error: t.rms,
        rms_error_per_joint: t.rms_per_joint.clone(),
        max_error_settled: t.max_settled,
        max_error_settled_per_joint: t.max_settled_per_joint.clone(),
        max_error: t.max,
        settle_s: t.settle_s,
        envelope_violations: t.envelope_violations,
        envelope_checks: t.envelope.len(),
        worst_envelope_ratio: if t.envelope.is_empty() { None } else { Some(t.worst_envelope_ratio) },
        torque_peak: t.torque_peak.clone(),
        torque_rms: t.torque_rms.clone(),
        cycles: serve.cycles,
        active_cycles: t.active_cycles,
        recorded_cycles: r.cycles.len(),
        torn_records: r.torn,
        plant_cycles: sim.cycles,
        deadline_misses: sim.misses,
        late_answers: sim.late,
        daemon_deadline_misses: serve.deadline_misses,
        plant_overruns: sim.plant_overruns,
        faults: serve.faults,
        fault_cause: serve.fault_cause.clone(),
        rtt_us: DemoLatency::from(&sim.rtt_us),
        response_us: DemoLatency::from(&serve.metrics.response_us),
        realtime_granted: serve.realtime_granted && sim.realtime.granted,
        realtime: DemoRealtime { rmcd: serve.realtime.clone(), rmc_sim: sim.realtime.clone() },
        page_faults_per_cycle: serve.page_faults_per_cycle,
        units: Units::default(),
        out: dir.display().to_string(),
    }
}

fn list(v: &[f64], digits: usize) -> String {
    let parts: Vec<String> = v.iter().map(|x| format!("{x:.digits$}")).collect();
    format!("[{}]", parts.join(", "))
}

/// The scenario in one paragraph; `torque_at_arrival`: rmc-sim applied each torque when it
/// arrived.
pub fn scenario_paragraph(
    s: &Scenario,
    law: &str,
    (duration_s, torque_at_arrival): (f64, bool),
    theta: Option<&Value>,
) -> String {
    let f = &s.file;
    let p = s.plant();
    let names = s.model.joint_names().join(", ");
    let g = s.model.gravity();
    let mut out = format!(
        "**{}** ({} joints: {names}; gravity [{:.2}, {:.2}, {:.2}] m/s²), {duration_s} s of plant time at {:.0} Hz \
         (deadline {:.0} µs; {}{}). ",
        s.model.name(),
        s.model.dof(),
        g[0],
        g[1],
        g[2],
        1.0 / p.period_s,
        s.deadline_s * 1e6,
        if torque_at_arrival {
            "each torque acts when it arrived"
        } else {
            "each torque acts from its state's period start"
        },
        if p.actuation_delay_s > 0.0 {
            format!(" plus the arm's actuation delay of {:.0} µs", p.actuation_delay_s * 1e6)
        } else {
            String::new()
        }
    );
    let u = &p.uncertainty;
    out += &format!(
        "Unknown to the controller, within the box Ψ: link masses ±{:.0} %, centres of mass ±{:.1} mm, inertias ±{:.0} %",
        u.mass * 100.0,
        u.com * 1000.0,
        u.inertia * 100.0
    );
    if let Some(pl) = &p.payload {
        out += &format!("; a payload of {}–{} kg", pl.mass[0], pl.mass[1]);
    }
    if let Some((v, r)) = &s.viscous {
        out += &format!("; viscous friction {} N·m·s/rad ±{:.0} %", list(v, 3), r * 100.0);
    }
    if let Some((c, r, _)) = &s.coulomb {
        out += &format!("; Coulomb friction {} N·m ±{:.0} %", list(c, 3), r * 100.0);
    }
    if s.gaz.is_some() {
        out += "; Gaz friction";
    }
    out += &format!("; a disturbance with ‖T_d‖ ≤ {} N·m. ", s.disturbance_bound);
    if let Some(th) = theta {
        let masses: Vec<f64> =
            th["link_masses_kg"].as_array().map(|a| a.iter().filter_map(Value::as_f64).collect()).unwrap_or_default();
        out += &format!(
            "The true plant was drawn from Ψ (seed {}): link masses {} kg, payload {:.3} kg. ",
            th["seed"],
            list(&masses, 3),
            th["payload_mass_kg"].as_f64().unwrap_or(0.0)
        );
    }
    let tr = &f.trajectory;
    let lower = |d: String| d.to_lowercase();
    out += &format!("Trajectory: {}", lower(format!("{:?}", tr.kind)));
    if let (Some(a), Some(fr)) = (&tr.amplitude, &tr.frequency_hz) {
        out += &format!(", amplitude {} rad at {} Hz", list(a, 2), list(fr, 2));
    }
    let c = s.controller();
    let gain = |v: &[f64]| if v.windows(2).all(|w| w[0] == w[1]) { format!("{}", v[0]) } else { list(v, 1) };
    out += &format!(
        ". Law: **{law}** (k_a = {} N·m·s/rad, k_c = {} N·m·s/rad³, μ = {} 1/s; feedforward {}), trigger {}, wait {}.",
        gain(&s.k_a),
        gain(&s.k_c),
        gain(&s.mu),
        lower(format!("{:?}", c.feedforward)),
        lower(format!("{:?}", f.timing.trigger)),
        lower(format!("{:?}", f.timing.wait))
    );
    out
}

fn fmt_us(v: Option<f64>) -> String {
    v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "–".into())
}

/// `report.md` of one run.
pub fn markdown(r: &Run, sum: &DemoSummary, theta: Option<&Value>) -> String {
    let s = r.scenario;
    let mut m = format!("# rmc demo — law `{}` on {}\n\n", r.law, s.model.name());
    m += &scenario_paragraph(s, r.law, (r.duration_s, r.torque_at_arrival), theta);
    m += &certificates_section(r);
    m += &tracking_section(r);
    m += &timing_section(r, sum);
    m += "\n## Files\n\n";
    for (f, what) in [
        ("error.png", "‖e(t)‖ against the certified envelope (log scale)"),
        ("joints.png", "q and q_d per joint"),
        ("torques.png", "τ per joint"),
        ("latency.png", "response-time and round-trip percentile distributions"),
        ("response_histogram.png", "histogram of response times"),
        ("summary.json", "every figure above"),
        ("serve/cycles.csv", "every cycle as the daemon saw it"),
        ("serve/*.hgrm, serve/intervals.hlog", "the daemon's HdrHistogram distributions and interval log"),
        ("serve/serve-summary.json, serve/rmcd.log", "the daemon's summary and log"),
        ("plant/truth.csv, plant/theta.json", "ground truth: the true state and the true Θ"),
        ("plant/rtt.hgrm, plant/sim-summary.json, plant/rmc-sim.log", "the plant's round trips, summary and log"),
    ] {
        let _ = writeln!(m, "- `{}/{f}` — {what}", sum.out);
    }
    m
}

/// The report's certificates: one row per certificate, which envelope this run is checked
/// against, and their notes.
fn certificates_section(r: &Run) -> String {
    let mut m = String::new();
    m += "\n\n## Certificates of the paper's law with these gains\n\n";
    m += "| certificate | verdict | ultimate ‖e‖ (rad) | ultimate ‖e_s‖ (rad/s) | sampled loop inside | torque limits inside |\n|---|---|---|---|---|---|\n";
    for c in &r.certs.summaries {
        let verdict = match (c.feasible, c.guaranteed) {
            (true, true) => "FEASIBLE, GUARANTEED",
            (true, false) => "FEASIBLE (estimated model bounds)",
            _ => "INFEASIBLE",
        };
        let num = |x: f64| if c.feasible && x.is_finite() { format!("{x:.4}") } else { "–".into() };
        let _ = writeln!(
            m,
            "| {} | {verdict} | {} | {} | {} | {} |",
            c.name,
            num(c.e_bound),
            num(c.es_bound),
            if c.sampled_data { "yes" } else { "no (continuous time)" },
            if c.torque_limits_ok { "yes" } else { "no" }
        );
    }
    let paper_law = r.law == "paper";
    match r.certs.best() {
        Some(b) if r.certified => {
            let _ = writeln!(
                m,
                "\nThis run is checked against the envelope of `{}` (`error.png`): for every plant in Ψ, ‖e(t)‖ stays \
                 below it at every instant and ultimately below {:.4} rad.",
                b.name, b.e_bound
            );
        }
        Some(b) if paper_law => {
            let _ = writeln!(
                m,
                "\nThe `{}` certificate holds for these gains but does not cover this start: the first torque acts after \
                 the first state (the arm's actuation delay, or rmc-sim applying each torque when it arrived), and the \
                 start's errors widened over that delay leave its level set (DERIVATION.md §6 \"The start\"). This run \
                 is not checked against an envelope.",
                b.name
            );
        }
        Some(_) => {
            m +=
                "\nThis run's law is a baseline the certificates do not cover: it is not checked against an envelope.\n"
        }
        None if paper_law => {
            m += "\nNo certificate is feasible for these gains: this run is not checked against an envelope (`rmcd bound` \
                  says what limits it and designs gains that are).\n"
        }
        None => m += "\nNo certificate is feasible, and this run's law is a baseline they would not cover.\n",
    }
    for c in &r.certs.summaries {
        for w in c.notes.iter().take(4) {
            let _ = writeln!(m, "\nNote ({}): {w}.", c.name);
        }
    }
    m
}

/// The report's tracking: RMS and settled max |e| per joint, peak and RMS τ, the effort
/// verdict and the envelope checks.
fn tracking_section(r: &Run) -> String {
    let (t, s) = (r.tracking, r.scenario);
    let u = units(s);
    let mut m = String::new();
    let _ = writeln!(m, "\n## Tracking ({} active cycles; \"settled\" = t ≥ {:.2} s)\n", t.active_cycles, t.settle_s);
    m += "| joint | RMS e | max \\|e\\| settled | peak τ | RMS τ |\n|---|---|---|---|---|\n";
    for (i, name) in s.model.joint_names().iter().enumerate() {
        let (eu, tu) = u[i];
        let _ = writeln!(
            m,
            "| {name} | {:.3e} {eu} | {:.3e} {eu} | {:.2} {tu} | {:.2} {tu} |",
            t.rms_per_joint[i], t.max_settled_per_joint[i], t.torque_peak[i], t.torque_rms[i]
        );
    }
    let _ = writeln!(m, "| ‖e‖ | {:.3e} rad | {:.3e} rad | | |", t.rms, t.max_settled);
    let e = r.effort;
    let _ = writeln!(
        m,
        "\nTorques after settling ({} cycles): **{}**. Per joint, cycles at the limit {} %, torque-increment sign flips {} %.",
        e.cycles,
        e.verdict(),
        list(&e.saturated.iter().map(|x| x * 100.0).collect::<Vec<_>>(), 1),
        list(&e.flip_rate.iter().map(|x| x * 100.0).collect::<Vec<_>>(), 1)
    );
    if t.envelope.is_empty() {
        m += if r.law == "paper" && r.certs.best().is_some() {
            "\nEnvelope: not checked (the certificate does not cover this start, above).\n"
        } else {
            "\nEnvelope: not checked (no certificate for this law).\n"
        };
    } else {
        let _ = writeln!(
            m,
            "\nEnvelope: **{} violations** in {} checks; the largest ‖e‖ / envelope was {:.4}.",
            t.envelope_violations,
            t.envelope.len(),
            t.worst_envelope_ratio
        );
    }
    m
}

/// The report's timing: cycles, misses and faults, the latency percentiles and the real-time
/// grants of both processes.
fn timing_section(r: &Run, sum: &DemoSummary) -> String {
    let s = r.scenario;
    let mut m = String::new();
    m += "\n## Timing\n\n";
    let _ = writeln!(
        m,
        "Cycles: {} answered by rmcd of {} states published by the plant; deadline misses {} (plant side: no valid torque \
         within {:.0} µs), late answers {}, daemon-side misses {}, plant overruns (host stalls) {}; faults {} ({}).\n",
        sum.cycles,
        sum.plant_cycles,
        sum.deadline_misses,
        s.deadline_s * 1e6,
        sum.late_answers,
        sum.daemon_deadline_misses,
        sum.plant_overruns,
        sum.faults,
        sum.fault_cause
    );
    m += "| µs | p50 | p99 | p99.9 | p99.99 | max |\n|---|---|---|---|---|---|\n";
    for (name, v) in [
        ("response (rmcd: state publish → torque publish)", &sum.response_us),
        ("round trip (rmc-sim: state publish → torque receipt)", &sum.rtt_us),
    ] {
        let _ = writeln!(
            m,
            "| {name} | {} | {} | {} | {} | {} |",
            fmt_us(v.p50),
            fmt_us(v.p99),
            fmt_us(v.p999),
            fmt_us(v.p9999),
            fmt_us(v.max)
        );
    }
    let rt = |v: &Realtime, granted: bool| {
        let g = if granted { "granted" } else { "NOT fully granted" };
        let or_null = |x: Option<String>| x.unwrap_or_else(|| "null".into());
        format!(
            "SCHED_FIFO {}, CPU {}, memory locked {} — {g}{}",
            or_null(v.fifo_priority.map(|p| p.to_string())),
            or_null(v.cpu.map(|c| c.to_string())),
            v.memory_locked,
            if v.refusals.is_empty() { String::new() } else { format!(" ({})", v.refusals.join("; ")) }
        )
    };
    let (serve, sim) = (&r.pair.serve, &r.pair.sim);
    let _ = writeln!(
        m,
        "\nReal-time scheduling: rmcd {}; rmc-sim {}.",
        rt(&serve.realtime, serve.realtime_granted),
        rt(&sim.realtime.grant, sim.realtime.granted)
    );
    m
}

fn read_dist(path: &Path, label: &str) -> Option<Distribution> {
    let text = std::fs::read_to_string(path).ok()?;
    let rows = rmc_latency::parse_hgrm(&text).ok()?;
    Some(Distribution { label: label.into(), points: rows.iter().map(|r| (r.quantile, r.value)).collect() })
}

/// The pictures of one run, in `dir`.
pub fn pictures(r: &Run, dir: &Path) -> Result<()> {
    let t = r.tracking;
    let s = r.scenario;
    let period = s.plant().period_s;
    let mut err =
        vec![Series::new("‖e(t)‖ (measured q − q_d)", t.t.iter().copied().zip(t.e_norm.iter().copied()).collect(), 0)];
    if let (false, Some(best)) = (t.envelope.is_empty(), r.certs.best()) {
        err.push(
            Series::new(
                format!("certified envelope ({})", best.name),
                t.t.iter().copied().zip(t.envelope.iter().copied()).collect(),
                1,
            )
            .bold(),
        );
        if let (Some(&a), Some(&b)) = (t.t.first(), t.t.last()) {
            err.push(Series::new("ultimate bound", vec![(a, best.e_bound), (b, best.e_bound)], 3));
        }
    }
    rmc_plots::chart(
        &dir.join("error.png"),
        &Chart {
            title: format!("tracking error, law {} — {}", r.law, s.model.name()),
            x_label: "t since activation (s)".into(),
            y_label: "‖e‖ (rad)".into(),
            y_scale: Scale::Log,
            series: err,
        },
    )?;
    let u = units(s);
    let c = r.cycles;
    let s0 = c.seq.first().copied().unwrap_or(0);
    let time: Vec<f64> = c.seq.iter().map(|&k| (k - s0) as f64 * period).collect();
    let names = s.model.joint_names();
    let joint_chart = |i: usize| Chart {
        title: format!("joint {} ({})", i + 1, names[i]),
        x_label: "t (s)".into(),
        y_label: format!("q ({})", u[i].0),
        y_scale: Scale::Linear,
        series: vec![
            Series::new("q_d (desired)", time.iter().zip(&c.q_des).map(|(&t, d)| (t, d[i])).collect(), 1).bold(),
            Series::new("q (measured)", time.iter().zip(&c.q).map(|(&t, q)| (t, q[i])).collect(), 0),
        ],
    };
    rmc_plots::panels(&dir.join("joints.png"), &(0..c.n).map(joint_chart).collect::<Vec<_>>())?;
    let torque_chart = |i: usize| Chart {
        title: format!("torque, joint {} ({})", i + 1, names[i]),
        x_label: "t (s)".into(),
        y_label: format!("τ ({})", u[i].1),
        y_scale: Scale::Linear,
        series: vec![Series::new("τ sent", time.iter().zip(&c.tau).map(|(&t, x)| (t, x[i])).collect(), 2)],
    };
    rmc_plots::panels(&dir.join("torques.png"), &(0..c.n).map(torque_chart).collect::<Vec<_>>())?;
    let mut dists = Vec::new();
    dists.extend(read_dist(&dir.join("serve/response.hgrm"), "rmcd response (state publish → torque publish)"));
    dists.extend(read_dist(&dir.join("plant/rtt.hgrm"), "rmc-sim round trip (state publish → torque receipt)"));
    rmc_plots::percentiles(&dir.join("latency.png"), "latency percentile distribution", "µs", &dists)?;
    let mut h = rmc_latency::histogram();
    for &v in &c.response_ns {
        h.saturating_record(v.max(1));
    }
    let lo = (h.min().max(1) as f64 / 1000.0).max(0.1);
    let hi = (h.max() as f64 / 1000.0).max(lo * 10.0);
    let edges = rmc_plots::log_edges(lo, hi * 1.01, 20);
    let counts = rmc_latency::bin_counts_us(&h, &edges);
    let bins: Vec<Bin> = edges.windows(2).zip(counts).map(|(w, count)| Bin { lo: w[0], hi: w[1], count }).collect();
    rmc_plots::histogram(
        &dir.join("response_histogram.png"),
        &format!("rmcd response time, {} cycles", h.len()),
        "state publish → torque publish (µs)",
        &bins,
    )?;
    Ok(())
}

/// Writes `summary.json`, `report.md` and the pictures of one run; returns (summary, markdown).
pub fn write_run(r: &Run, dir: &Path, plots_too: bool) -> Result<(DemoSummary, String)> {
    let theta: Option<Value> =
        std::fs::read_to_string(dir.join("plant/theta.json")).ok().and_then(|t| serde_json::from_str(&t).ok());
    let sum = summary(r, dir);
    let md = markdown(r, &sum, theta.as_ref());
    std::fs::write(dir.join("summary.json"), serde_json::to_string_pretty(&sum)?)
        .with_context(|| format!("writing {}", dir.join("summary.json").display()))?;
    std::fs::write(dir.join("report.md"), &md)
        .with_context(|| format!("writing {}", dir.join("report.md").display()))?;
    if plots_too {
        pictures(r, dir)?;
    }
    Ok((sum, md))
}
