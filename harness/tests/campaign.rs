//! The Monte Carlo campaign (`rmc campaign`): the certified example stays in its envelope, an
//! envelope far too tight is violated, and equal-torque scaling matches the paper law's peak.
use rmc_config::{LawName, Scenario};
use std::path::Path;
use std::process::Command;

fn example(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(name)
}

#[test]
fn monte_carlo_campaign_never_leaves_the_certified_envelope() {
    let s = Scenario::load(&example("slotine-li.toml")).unwrap();
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default()).unwrap();
    let (name, env) = match rmc_harness::campaign::envelope(&s, &certs, false) {
        rmc_harness::campaign::CertifiedEnvelope::Check(n, e) => (n, e),
        other => panic!("the example is certified: {other:?}"),
    };
    assert_eq!(name, "paper");
    // Small N in the test; `rmc campaign --plants 200` for the full campaign.
    let o = rmc_harness::campaign::CampaignOptions {
        plants: 4,
        duration_s: 1.0,
        settle_s: 0.5,
        envelope: Some(&env),
        equal_torque: false,
        progress: false,
    };
    let res = rmc_harness::campaign::run(&s, &[LawName::Paper, LawName::PdGravity], &o).unwrap();
    let r = &res[0];
    assert_eq!(r.runs.len(), 4 + 2 + 2 * 3, "4 draws + lower, upper + each of 2 bodies and the payload high/low");
    assert!(r.checked && !res[1].checked, "only the certified law is held to the envelope");
    assert_eq!(r.violations(), 0, "worst ratio {}", r.worst_ratio());
    assert!(r.worst_ratio() > 0.0 && r.worst_ratio() < 1.0);
    assert!(r.worst_settled() < env.ultimate());
    assert!(r.mean_rms_error() > 0.0 && r.peak_torque() > 0.0);
    // Chatter and saturation are measured for every run (slotine-li's k_a = 300 amplifies the
    // sensor noise into a jittery torque at 10 kHz: counted, whatever it is).
    assert_eq!(r.runs.iter().filter(|x| x.effort.cycles > 0).count(), r.runs.len());
    assert_eq!((res[1].violations(), res[1].worst_ratio()), (0, 0.0), "a baseline is not checked");
    // An envelope far too tight is violated: the check can fail.
    let mut tight = env;
    if let rmc_control::certificate::Envelope::Paper { v_f, v0, .. } = &mut tight.envelope {
        *v_f *= 1e-8;
        *v0 *= 1e-8;
    }
    let o = rmc_harness::campaign::CampaignOptions { plants: 1, envelope: Some(&tight), ..o };
    assert!(rmc_harness::campaign::run(&s, &[LawName::Paper], &o).unwrap()[0].violations() > 0);
}

#[test]
fn the_default_scenario_runs_smooth_and_inside_its_envelope() {
    let s = Scenario::default_scenario();
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default()).unwrap();
    let env =
        *rmc_harness::campaign::envelope(&s, &certs, false).run_envelope().expect("the default scenario is certified");
    assert_eq!(env.lead_s, 0.0, "no delay: the torque acts from the first state");
    let o = rmc_harness::campaign::CampaignOptions {
        plants: 1,
        duration_s: 3.0,
        settle_s: 1.0,
        envelope: Some(&env),
        equal_torque: false,
        progress: false,
    };
    let r = &rmc_harness::campaign::run(&s, &[LawName::Paper], &o).unwrap()[0];
    assert_eq!(r.violations(), 0);
    assert_eq!((r.chattering_runs(), r.saturating_runs()), (0, 0), "worst flip rate {}", r.worst_flip_rate());
    // The envelope's limit is the certificate's ultimate bound (it was ∞: e^(−α·∞) came out NaN,
    // and the campaign's JSON had no `e_bound_rad`).
    let best = certs.best().expect("certified");
    assert_eq!(best.name, "sampled-tube");
    let u = env.ultimate();
    assert!(u.is_finite() && u >= best.e_bound && u <= best.e_bound * (1.0 + 1e-12), "{u} vs {}", best.e_bound);
    assert!(r.worst_settled() < u);
    // Every torque 800 µs late (the deadline): the start is the certificate's delayed case
    // (DERIVATION.md §6, case 3). This scenario's level set is its start's (it starts at rest,
    // off the trajectory's velocity), so any widening of the start leaves it: not covered, and
    // the campaign then checks no envelope rather than a wrong one.
    let late = rmc_harness::campaign::with_response(&s, 800.0).unwrap();
    assert!(rmc_harness::campaign::delayed(&late) && !rmc_harness::campaign::delayed(&s));
    assert!(
        matches!(
            rmc_harness::campaign::envelope(&late, &certs, true),
            rmc_harness::campaign::CertifiedEnvelope::Uncovered(_)
        ),
        "the default start is the level set's own"
    );
}

/// Started on the trajectory (the level set is the ultimate one's), the certificate covers a
/// start whose torque acts late: its clock starts `L = h − P` after the first state, its start
/// value widened; the runs with every torque at the deadline stay inside it.
#[test]
fn a_start_on_the_trajectory_is_covered_with_the_torque_delayed() {
    let mut s = Scenario::default_scenario();
    let traj = rmcd::setup::trajectory(&s).unwrap();
    let d = traj.sample(0.0);
    s.initial_q = (0..2).map(|i| d.q[i]).collect();
    s.initial_qd = (0..2).map(|i| d.qd[i]).collect();
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default()).unwrap();
    let now = *rmc_harness::campaign::envelope(&s, &certs, false).run_envelope().expect("certified");
    let late = rmc_harness::campaign::with_response(&s, 800.0).unwrap();
    let delayed = rmc_harness::campaign::envelope(&late, &certs, true);
    let env = *delayed.run_envelope().unwrap_or_else(|| panic!("covered: {delayed:?}"));
    assert!((env.lead_s - (certs.hold_s - s.plant().period_s)).abs() < 1e-15, "{}", env.lead_s);
    // The start is re-based: widened over the lead (and the noise), strictly above case 1's.
    use rmc_control::certificate::Envelope;
    match (env.envelope, now.envelope) {
        (Envelope::Tube(d), Envelope::Tube(c)) => assert!(d.v0 > c.v0 && d.covered, "{} vs {}", d.v0, c.v0),
        other => panic!("the sampled-data certificate: {other:?}"),
    }
    // The zero-torque bound is ā_lim − N̄ τ_max (rounded up), within the certificate's ā.
    let check = rmcd::serve::envelope_check_delayed_start(&late, &certs).unwrap();
    let t = certs.tube.as_ref().unwrap();
    for i in 0..2 {
        let exact = t.certificate.a_lim[i]
            - (0..2).map(|j| t.quantities.m_inv[(i, j)] * certs.plant_bounds.tau_max[j]).sum::<f64>();
        let a0 = check.accel[i];
        assert!(a0 >= exact && a0 <= exact + 1e-9 * t.certificate.a_lim[i], "joint {i}: {a0} vs {exact}");
        assert!(a0 <= t.certificate.a_bar[i]);
    }
    // Case 2 (the daemon taking over a plant in motion): before the law acts only ā_start
    // (here ā_lim: the plant's limit is the daemon's) bounds |ë|, above the certificate's ā, so
    // t0 moves by the holds it takes to settle within ā (DERIVATION.md §6), and the lead with it.
    let moving = rmcd::serve::envelope_check(&s, &certs, 0.0).unwrap();
    let holds = t.certificate.accel_settling_holds(&t.certificate.a_lim).expect("settles");
    assert!(holds >= 1 && t.certificate.accel_in_l0, "{holds}");
    let base = s.deadline_s + 2.0 * certs.hold_s;
    let settled = base.max((1 + holds) as f64 * certs.hold_s);
    assert!((moving.lead_s - settled).abs() < 1e-12 && moving.lead_s >= settled, "{} vs {settled}", moving.lead_s);
    assert!((0..2).all(|i| moving.accel[i] >= t.certificate.a_lim[i]));
    // Where the certificate's ā is below that bound, the windows after the first torque are not
    // covered by it: the start is not covered.
    let mut small = certs.clone();
    if let Ok(t) = &mut small.tube {
        t.certificate.a_bar = vec![1e-3; 2];
    }
    assert!(matches!(
        rmc_harness::campaign::envelope(&late, &small, true),
        rmc_harness::campaign::CertifiedEnvelope::Uncovered(_)
    ));
    assert!(
        env.bound(0.0) >= now.bound(0.0) && env.ultimate() == now.ultimate(),
        "{} {}",
        env.bound(0.0),
        now.bound(0.0)
    );
    let o = rmc_harness::campaign::CampaignOptions {
        plants: 1,
        duration_s: 2.0,
        settle_s: 1.0,
        envelope: Some(&env),
        equal_torque: false,
        progress: false,
    };
    let r = &rmc_harness::campaign::run(&late, &[LawName::Paper], &o).unwrap()[0];
    assert_eq!(r.violations(), 0, "worst ratio {}", r.worst_ratio());
    assert!(r.worst_ratio() > 0.0 && r.worst_ratio() < 1.0);
}

#[test]
fn equal_torque_scales_a_baseline_to_the_paper_laws_peak() {
    let s = Scenario::load(&example("slotine-li.toml")).unwrap();
    let (d, settle) = (0.5, 0.25);
    let f = rmc_harness::campaign::equal_torque_scale(&s, LawName::PdGravity, d, settle).unwrap();
    assert!(f > 1e-3 && f < 1e3, "{f}");
    let g = rmcd::setup::gains(&s);
    let peak = |law, g| {
        let mut c = s.clone();
        c.file.plant.draw.mode = rmc_config::DrawMode::Nominal;
        let mut p = rmc_plant_sim::Plant::from_scenario(&c, s.plant().seed).unwrap();
        rmc_harness::campaign::run_one(&s, &mut p, law, g, None, d, settle).unwrap().peak_torque
    };
    let want = peak(LawName::Paper, g);
    let got = peak(LawName::PdGravity, rmc_harness::campaign::scaled(LawName::PdGravity, g, f));
    assert!((got - want).abs() <= 0.05 * want, "pd-gravity ×{f}: peak {got} N·m vs the paper law's {want} N·m");
}

#[test]
fn campaign_cli_prints_a_table_per_law() {
    let out = Command::new(env!("CARGO_BIN_EXE_rmc"))
        .args(["campaign", "--plants", "1", "--duration", "0.3", "--laws", "paper,pd-gravity,adaptive", "--config"])
        .arg(example("slotine-li.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8_lossy(&out.stdout);
    for l in ["paper", "pd-gravity", "adaptive", "RMS ‖e‖ (rad)", "violations", "chatter", "saturate"] {
        assert!(s.contains(l), "{s}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_rmc")).args(["campaign", "--laws", "magic"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown law 'magic'"));
    // A response past the deadline (800 µs here) is a miss, not a response.
    for bad in ["900", "-1", "nan"] {
        let out = Command::new(env!("CARGO_BIN_EXE_rmc"))
            .args(["campaign", &format!("--response-us={bad}")])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}");
        let e = String::from_utf8_lossy(&out.stderr);
        assert!(e.contains("--response-us: expected the controller's response in [0, D = 800] µs"), "{bad}: {e}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_rmc"))
        .args(["campaign", "--plants", "0", "--duration", "0.3", "--response-us", "500", "--json"])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["torque_delay_us"].as_f64(), Some(500.0), "{v}");
    // The built-in start is its certificate's level set's own: delayed, it is not covered.
    assert!(
        v["certificate"].is_null() && v["certificate_note"].as_str().unwrap().contains("does not cover this start"),
        "{v}"
    );
    assert!(v["laws"][0]["delay_margin_ms"].is_null(), "not measured unless asked: {v}");
    let out = Command::new(env!("CARGO_BIN_EXE_rmc"))
        .args(["campaign", "--plants", "0", "--duration", "0.6", "--delay-margin", "--json"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let m = v["laws"][0]["delay_margin_ms"].as_f64().expect("a delay margin");
    // The built-in loop takes at least the first step (P/4) and at most the 16 periods tried.
    assert!((0.25..=16.0).contains(&m), "{m} ms");
}

/// The controller's response in the in-process runs delays every torque: the same plant and
/// gains track differently with the deadline's response than with none, and a response that
/// the scenario's actuation delay already holds gives the same runs.
#[test]
fn a_response_delays_the_campaigns_torques() {
    let s = Scenario::default_scenario();
    let run = |sc: &Scenario| {
        let mut p = rmc_harness::campaign::make_plant(sc, "corner lower").unwrap();
        let g = rmcd::setup::gains(sc);
        rmc_harness::campaign::run_one(sc, &mut p, sc.controller().law, g, None, 1.0, 0.5).unwrap()
    };
    let none = run(&rmc_harness::campaign::with_response(&s, 0.0).unwrap());
    let late = run(&rmc_harness::campaign::with_response(&s, 800.0).unwrap());
    assert!(
        (none.rms_error - late.rms_error).abs() > 1e-9 * none.rms_error,
        "{} vs {} rad",
        none.rms_error,
        late.rms_error
    );
    let mut delayed = s.clone();
    delayed.file.plant.actuation_delay_s = 800e-6;
    assert_eq!(run(&delayed).rms_error, late.rms_error);
    assert!(rmc_harness::campaign::with_response(&s, 801.0).is_err());
}

/// `rmc tune` prints both gain sets with units, the check on other plants and `[controller]`
/// lines that load as a scenario's gains; bad arguments are named.
#[test]
fn tune_cli_prints_gains_that_load_and_names_bad_arguments() {
    let out = Command::new(env!("CARGO_BIN_EXE_rmc"))
        .args(["tune", "--plants", "0", "--duration", "1.5", "--settle", "0.5", "--sweeps", "1", "--validate", "1"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8_lossy(&out.stdout);
    for l in ["scenario's gains", "tuned gains", "N·m·s/rad", " rad,", "check: ", "capped at"] {
        assert!(s.contains(l), "{l}: {s}");
    }
    assert!(String::from_utf8_lossy(&out.stderr).contains("NOT a proof"));
    // The printed lines replace the built-in scenario's gains and load.
    let tail = &s[s.find("[controller]").expect("[controller] lines")..];
    let k_a = tail.lines().find(|l| l.starts_with("k_a = ")).unwrap().to_string();
    let mu = tail.lines().find(|l| l.starts_with("mu = ")).unwrap().to_string();
    let dir = std::env::temp_dir().join(format!("rmc-tune-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // The built-in scenario is config/default-scenario.toml.
    let base =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default-scenario.toml")).unwrap();
    let edited: String = base
        .lines()
        .map(|l| {
            if l.starts_with("k_a = ") {
                k_a.clone()
            } else if l.starts_with("mu = ") {
                mu.clone()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let f = dir.join("tuned.toml");
    std::fs::write(&f, edited).unwrap();
    let s2 = Scenario::load(&f).unwrap();
    let parse = |line: &str, key: &str| -> Vec<f64> {
        line[key.len()..].trim_matches(|c| c == '[' || c == ']').split(',').map(|x| x.trim().parse().unwrap()).collect()
    };
    for (got, line, key) in [(&s2.k_a, &k_a, "k_a = "), (&s2.mu, &mu, "mu = ")] {
        let want = parse(line, key);
        assert_eq!(got.len(), want.len(), "{key}");
        for (a, b) in got.iter().zip(&want) {
            assert!((a - b).abs() <= 1e-4 * b.abs().max(1.0), "{key}{a} vs {b}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    for (args, what) in [
        (vec!["tune", "--max-flip", "0"], "--max-flip: expected a percentage in (0, 100]"),
        (vec!["tune", "--sweeps", "0"], "--sweeps: expected at least 1"),
        (vec!["tune", "--duration", "1", "--settle", "2"], "--settle: expected seconds in [0, --duration = 1)"),
        (vec!["tune", "--duration", "0"], "--duration: expected a positive number of seconds"),
        (vec!["tune", "--response-us", "801"], "--response-us: expected the controller's response in [0, D = 800] µs"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_rmc")).args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(what),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
