//! `rmcd bound`: both certificates of a scenario's gains side by side — Theorem 1 (`paper`)
//! and the sampled-data tube certificate (`sampled-tube`, control/src/certificate/DERIVATION.md)
//! — with their constants and units, the verdicts, which one the daemon checks against, and
//! per-joint gains designed for the sampled loop.
use anyhow::Result;
use clap::Args;
use rmc_config::Scenario;
use rmc_control::certificate::design::{self, Goal, Limits, TubeRun};
use rmc_control::certificate::tube::TubeCertificate;
use rmc_control::certificate::{Certificate, Summary};
use rmcd::setup::{self, CertOptions, Certificates};
use serde_json::{Value, json};
use std::path::PathBuf;
use std::time::Instant;

/// Arguments of `rmcd bound`.
#[derive(Debug, Args)]
pub struct BoundArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print one JSON object: Theorem 1's keys (rho, c, d, gamma, epsilon, …), the best
    /// certificate's (feasible, guaranteed, e_bound, es_bound, gains, warnings), `certificates`
    /// (one object per certificate) and `suggestion` (designed gains).
    #[arg(long)]
    pub json: bool,
    /// Design per-joint gains for the sampled loop even when the scenario's are certified and
    /// no `[controller.design] e_bound` is asked for.
    #[arg(long)]
    pub design: bool,
    /// Also compute the sampled-data certificate (and the design, when one is made) on model
    /// quantities sampled along the tube instead of enclosed: an estimate, not a proof — what
    /// tight enclosures could give at best. Printed beside the others, key `estimate` in the
    /// JSON; the daemon never checks against it.
    #[arg(long)]
    pub estimate: bool,
    /// Compute every model quantity afresh: neither read nor write the cache (`rmcd::cache`;
    /// `RMC_CACHE=off` does the same for every command).
    #[arg(long)]
    pub no_cache: bool,
}

fn f(v: f64) -> String {
    rmc_control::certificate::figure(v, 6)
}
fn g3(v: f64) -> String {
    if v.is_finite() { format!("{v:.3e}") } else { "∞".into() }
}
fn list(v: &[f64], fmt: fn(f64) -> String) -> String {
    format!("[{}]", v.iter().map(|x| fmt(*x)).collect::<Vec<_>>().join(", "))
}
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// Theorem 1's certificate as JSON (today's keys).
pub fn paper_json(c: &Certificate, method: &str) -> Value {
    json!({
        "rho": c.rho, "c": c.c, "d": c.d, "a": c.a, "gamma": c.gamma,
        "epsilon": num(c.epsilon), "epsilon_range": [num(c.epsilon_range.0), num(c.epsilon_range.1)],
        "v_f": num(c.v_f), "v0": num(c.v0),
        "feasible": c.feasible, "guaranteed": c.guaranteed,
        "e_bound": num(c.e_bound), "es_bound": num(c.es_bound),
        "sigma_min": c.sigma.0, "sigma_max": c.sigma.1,
        "b": c.b,
        "method": method,
        "warnings": c.warnings,
    })
}

/// The tube certificate's constants as JSON.
pub fn tube_json(t: &TubeRun, hold_s: f64) -> Value {
    let c = &t.certificate;
    let q = &t.quantities;
    let m = |a: &nalgebra::DMatrix<f64>| {
        (0..a.nrows()).map(|i| a.row(i).iter().cloned().collect::<Vec<_>>()).collect::<Vec<_>>()
    };
    json!({
        "decreasing": c.decreasing, "tube_ok": c.tube_ok, "limits_ok": c.limits_ok,
        "e_bound_per_joint": c.e_bound_per_joint, "v_f": num(c.envelope.v_f), "v0": c.envelope.v0,
        "alpha": c.envelope.alpha, "gamma": c.gamma, "eta": c.eta, "beta": c.beta, "lambda": c.lambda,
        "level_c": c.c_level, "hold_s": hold_s, "torque_peak": c.torque_peak,
        "a0": c.a0, "l0": c.l0, "A1": m(&c.a1), "X": m(&c.cross), "A2": m(&c.a2), "L": m(&c.l_mat), "kappa": c.kappa,
        "a_bar": c.a_bar,
        "weights": {"b": c.weights.b, "d_a": c.weights.d_a, "d_g": c.weights.d_g, "z0": c.weights.z0, "zeta": c.weights.zeta, "xi": c.weights.xi, "ell_split": c.weights.ell_split, "ff_absorb": c.weights.ff_absorb, "ff_current": c.weights.ff_current},
        "gains": {"k_a": c.gains.k_a, "k_c": c.gains.k_c, "mu": c.gains.mu},
        "quantities": {"method": q.method, "guaranteed": q.guaranteed, "sigma_min": q.sigma_min, "p_id": q.p_id, "l_id_diag": q.l_id_diag, "phi_bar": q.phi_bar, "omega_phi": q.omega_phi,
            "refined": q.refined.iter().map(|(name, r)| serde_json::json!({"quantity": name, "converged": r.converged, "ratio_to_sampled": r.ratio, "cells": r.cells, "elapsed_s": r.elapsed_s, "ended_by": if r.converged { "tolerance" } else if r.by_cells { "cell budget" } else { "time budget" }})).collect::<Vec<_>>()},
        "radii_tried": t.radii_tried,
        "reasons": c.reasons,
    })
}

fn summary_json(s: &Summary) -> Value {
    rmcd::setup::summary_json(s)
}

/// The design for the sampled loop, within `[controller.design]`'s limits (`design`), or the
/// sampled-data certificate of the scenario's gains; on sampled model quantities (an estimate)
/// when `estimate` is set ([`setup::ESTIMATE_SAMPLES`] per tube segment).
fn tube_run(s: &Scenario, certs: &Certificates, design: bool, estimate: bool, progress: bool) -> Result<TubeRun> {
    let traj = &certs.traj;
    let nominal = setup::nominal_model(s)?;
    let c = s.controller();
    let lim = Limits {
        k_a_max: s.design_max[0].clone(),
        mu_max: s.design_max[2].clone(),
        k_c: s.k_c.clone(),
        scalar: !c.design.per_joint,
    };
    let g = setup::gains(s);
    let mut st = setup::tube_setup(s, &nominal, traj, certs.hold_s, progress);
    if estimate {
        st.estimate = Some(setup::ESTIMATE_SAMPLES);
    }
    let se = setup::start_errors(s, traj);
    let (span, _, _) = setup::certified_span(traj);
    let goal = if design { Goal::Design(&lim) } else { Goal::Certify(&g) };
    // The certificate's first tube is this one (same setup and segment): its quantities are
    // reused, not recomputed.
    let known = certs.tube.as_ref().ok().map(|t| &t.quantities);
    let r0 = st.r.clone();
    design::run(&st, &certs.plant_bounds, certs.hold_s, &se, goal, r0, 3, setup::tube_segment(s, span), known)
        .map_err(|e| anyhow::anyhow!("{}: {e}", s.origin))
}

/// The suggestion's JSON object.
fn suggestion_json(d: &Result<TubeRun>, target: Option<f64>, certs: &Certificates) -> Value {
    match d {
        Ok(d) => {
            let dc = &d.certificate;
            json!({
                "certificate": "sampled-tube", "feasible": dc.feasible, "guaranteed": d.quantities.guaranteed && dc.feasible,
                "k_a": dc.gains.k_a, "k_c": dc.gains.k_c, "mu": dc.gains.mu,
                "e_bound": num(dc.e_bound), "es_bound": num(dc.es_bound), "e_bound_per_joint": dc.e_bound_per_joint,
                "meets_target": target.map(|t| dc.feasible && dc.e_bound <= t),
                "limited_by": design::limiting(dc, &certs.plant_bounds),
            })
        }
        Err(e) => json!({"error": e.to_string()}),
    }
}

/// The certificate of the scenario's gains and the design (when made) on sampled model
/// quantities: `(certificate, design)`.
type Estimate = (Result<TubeRun>, Option<Result<TubeRun>>);

/// Runs `rmcd bound`.
pub fn run(args: &BoundArgs) -> Result<()> {
    let s = match &args.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    if args.no_cache {
        rmcd::cache::disable();
    }
    let t0 = Instant::now();
    let certs = setup::certificates(&s, CertOptions { progress: !args.json, ..CertOptions::default() })?;
    let c = s.controller();
    let best = certs.best().cloned();
    let target = c.design.e_bound;
    let want_design = args.design || target.is_some() || best.is_none();
    let progress = !args.json;
    let suggestion = if want_design { Some(tube_run(&s, &certs, true, false, progress)) } else { None };
    let estimate: Option<Estimate> = args.estimate.then(|| {
        (tube_run(&s, &certs, false, true, progress), want_design.then(|| tube_run(&s, &certs, true, true, progress)))
    });
    let elapsed = t0.elapsed().as_secs_f64();
    let cert = &certs.paper;
    let g = setup::gains(&s);
    if args.json {
        let mut v = paper_json(cert, &certs.paper_bounds.method);
        if let Some(b) = &best {
            v["feasible"] = json!(b.feasible);
            v["guaranteed"] = json!(b.guaranteed);
            v["e_bound"] = num(b.e_bound);
            v["es_bound"] = num(b.es_bound);
            v["warnings"] = json!(b.notes);
        } else {
            v["feasible"] = json!(false);
            v["guaranteed"] = json!(false);
        }
        v["best"] = json!(best.as_ref().map(|b| b.name));
        v["gains"] =
            json!({"k_a": g.list(&g.k_a), "k_c": g.list(&g.k_c), "mu": g.list(&g.mu), "scalar": g.is_scalar()});
        let mut list_v: Vec<Value> = certs.summaries.iter().map(summary_json).collect();
        list_v[0]["constants"] = paper_json(cert, &certs.paper_bounds.method);
        match &certs.tube {
            Ok(t) => {
                if let Some(x) = list_v.get_mut(1) {
                    x["constants"] = tube_json(t, certs.hold_s);
                }
            }
            Err(e) => list_v.push(json!({"name": "sampled-tube", "feasible": false, "guaranteed": false, "error": e})),
        }
        v["certificates"] = json!(list_v);
        v["span"] = json!(certs.span);
        v["elapsed_s"] = json!(elapsed);
        if let Some(d) = &suggestion {
            v["suggestion"] = suggestion_json(d, target, &certs);
        }
        if let Some((c, d)) = &estimate {
            let cert = match c {
                Ok(t) => {
                    let mut x = summary_json(&Summary::of_tube(
                        &t.certificate,
                        &t.quantities,
                        design::limiting(&t.certificate, &certs.plant_bounds),
                    ));
                    x["constants"] = tube_json(t, certs.hold_s);
                    x
                }
                Err(e) => json!({"feasible": false, "guaranteed": false, "error": e.to_string()}),
            };
            v["estimate"] =
                json!({"certificate": cert, "suggestion": d.as_ref().map(|d| suggestion_json(d, target, &certs))});
        }
        println!("{v}");
        return Ok(());
    }
    print_text(&s, &certs, best.as_ref(), suggestion.as_ref(), target, elapsed);
    if let Some((c, d)) = &estimate {
        println!(
            "\n[sampled-tube, ESTIMATE] the same certificate on model quantities sampled along the tube — not a proof: what enclosures without overestimation could give at best"
        );
        match c {
            Err(e) => println!("  could not be computed: {e}"),
            Ok(t) => print_tube(t, &certs, &s),
        }
        if d.is_some() {
            print!("\n(on sampled model quantities, an estimate)");
        }
        print_suggestion(d.as_ref(), target, &certs);
    }
    Ok(())
}

/// The text report: the header ([`print_header`]), Theorem 1 ([`print_paper`]), the
/// sampled-data tube ([`print_tube`]), the verdict and the suggested gains
/// ([`print_suggestion`]), and the time taken.
fn print_text(
    s: &Scenario,
    certs: &Certificates,
    best: Option<&Summary>,
    suggestion: Option<&Result<TubeRun>>,
    target: Option<f64>,
    elapsed: f64,
) {
    print_header(s, certs);
    print_paper(certs);
    println!(
        "\n[sampled-tube] the sampled-data tube certificate (DERIVATION.md: tube around q_d, hold h inside, torque limits and noise inside)"
    );
    match &certs.tube {
        Err(e) => println!("  could not be computed: {e}"),
        Ok(t) => print_tube(t, certs, s),
    }
    match best {
        Some(b) => println!(
            "\nverdict: {} — the daemon, the campaign and the demo check against `{}`: ‖e‖ ≤ {} rad ultimately",
            if b.guaranteed { "CERTIFIED, GUARANTEED" } else { "CERTIFIED (estimated model bounds)" },
            b.name,
            f(b.e_bound)
        ),
        None => {
            println!("\nverdict: INFEASIBLE — no certificate holds for these gains: no envelope check in the daemon")
        }
    }
    print_suggestion(suggestion, target, certs);
    println!("\n({elapsed:.2} s)");
}

/// The scenario, its gains (`k_a`, `k_c`, `μ`), the loop's timing and the trajectory bounds.
fn print_header(s: &Scenario, certs: &Certificates) {
    let cert = &certs.paper;
    let g = setup::gains(s);
    let p = s.plant();
    println!("certificates of the paper's law for {} ({}, {} joints)", s.origin, s.model.name(), s.model.dof());
    println!(
        "  gains            k_a = {} N·m·s/rad, k_c = {} N·m·s/rad³, μ = {} 1/s{}",
        list(&g.list(&g.k_a), |x| format!("{x:.4}")),
        list(&g.list(&g.k_c), |x| format!("{x:.4}")),
        list(&g.list(&g.mu), |x| format!("{x:.4}")),
        if g.is_scalar() { " (scalar: the paper's law)" } else { " (per joint)" }
    );
    println!(
        "  loop             period P = {:.0} µs, deadline D = {:.0} µs, actuation delay δ_a = {:.0} µs, the torque's worst age h = {:.0} µs ({} missed deadlines in a row covered)",
        p.period_s * 1e6,
        s.deadline_s * 1e6,
        p.actuation_delay_s * 1e6,
        certs.hold_s * 1e6,
        s.controller().design.misses
    );
    println!(
        "  trajectory       b0 = {} rad, b1 = {} rad/s, b2 = {} rad/s²; suprema over {}",
        f(cert.b[0]),
        f(cert.b[1]),
        f(cert.b[2]),
        certs.span
    );
}

/// Theorem 1: the model bounds ρ, the coefficients c, d, ε, γ, `V_f`, the verdict and the ultimate bounds.
fn print_paper(certs: &Certificates) {
    let cert = &certs.paper;
    println!("\n[paper] Theorem 1 (continuous time, global model bounds)");
    println!("  model bounds     ({})", certs.paper_bounds.method);
    println!("    ρ11 = {} kg·m²   sup‖M(q;Θ) − M0(q_d;Θ0)‖", f(cert.rho[0]));
    println!("    ρ12 = {} kg·m²   sup Σ‖C_k(q;Θ)‖", f(cert.rho[1]));
    println!("    ρ13 = {} kg·m²   sup Σ‖C0_k(q_d;Θ0)‖", f(cert.rho[2]));
    println!("    ρ14 = {} N·m     sup‖G(q;Θ) − G0(q_d;Θ0)‖", f(cert.rho[3]));
    println!("    σ(M) ∈ [{}, {}] kg·m²", f(cert.sigma.0), f(cert.sigma.1));
    println!(
        "  c0 = {} N·m, c1 = {} N·m/rad, c2 = {} N·m·s/rad, c3 = {} N·m·s/rad²",
        f(cert.c[0]),
        f(cert.c[1]),
        f(cert.c[2]),
        f(cert.c[3])
    );
    println!(
        "  d0 = {} N·m, d1 = {} N·m/rad, d2 = {} N·m·s/rad, d3 = {} N·m·s/rad²  (friction + disturbance)",
        f(cert.d[0]),
        f(cert.d[1]),
        f(cert.d[2]),
        f(cert.d[3])
    );
    let (lo, hi) = cert.epsilon_range;
    let admissible = if lo.is_nan() || hi.is_nan() { "none".to_string() } else { format!("({}, {})", f(lo), f(hi)) };
    println!("  ε = {} N·m (admissible: {admissible})", f(cert.epsilon));
    println!(
        "  γ0 = {} 1/s, γ1 = {} N·m·s, γ2 = {} N·m/s, γ3 = {} W",
        f(cert.gamma[0]),
        f(cert.gamma[1]),
        f(cert.gamma[2]),
        f(cert.gamma[3])
    );
    println!("  V_f = {} J, V(0) ≤ {} J", f(cert.v_f), f(cert.v0));
    let verdict = match (cert.feasible, cert.guaranteed) {
        (true, true) => "FEASIBLE, GUARANTEED (continuous time: the sampled loop is outside this proof)",
        (true, false) => "FEASIBLE (estimated model bounds)",
        _ => "INFEASIBLE",
    };
    println!("  verdict: {verdict}");
    if cert.feasible {
        println!("  ultimate bounds  ‖e‖ ≤ {} rad, ‖e_s‖ ≤ {} rad/s", f(cert.e_bound), f(cert.es_bound));
    }
    for w in &cert.warnings {
        println!("  warning: {w}");
    }
}

/// The gain design's outcome: the suggested `[controller]` gains and their bound against the
/// target, or why none hold, and what limits the certificate.
fn print_suggestion(suggestion: Option<&Result<TubeRun>>, target: Option<f64>, certs: &Certificates) {
    match suggestion {
        Some(Ok(d)) => {
            let c = &d.certificate;
            if c.feasible {
                let meets = target.map(|t| if c.e_bound <= t { " — meets" } else { " — short of" }).unwrap_or("");
                println!(
                    "\nsuggested gains for the sampled loop (sampled-tube{}): ‖e‖ ≤ {} rad{meets}{}",
                    if d.quantities.guaranteed { ", guaranteed" } else { ", estimated" },
                    f(c.e_bound),
                    target.map(|t| format!(" the target ‖e‖ ≤ {t} rad")).unwrap_or_default()
                );
                println!("  [controller]");
                println!("  k_a = {}", list(&c.gains.k_a, |x| format!("{x:.2}")));
                println!("  k_c = {}", list(&c.gains.k_c, |x| format!("{x:.2}")));
                println!("  mu = {}", list(&c.gains.mu, |x| format!("{x:.3}")));
                println!("  per joint ultimate |e_i| ≤ {} rad", list(&c.e_bound_per_joint, g3));
            } else {
                println!("\nno gains within [controller.design]'s limits make the sampled-data certificate hold:");
            }
            for w in design::limiting(c, &certs.plant_bounds) {
                println!("  what limits it: {w}");
            }
            if !c.feasible {
                println!(
                    "  gains by measurement instead (plants from Ψ, smooth torque; not a proof): `rmc tune --config FILE`"
                );
            }
        }
        Some(Err(e)) => println!("\nthe gain design failed: {e}"),
        None => {}
    }
}

fn print_tube(t: &TubeRun, certs: &Certificates, s: &Scenario) {
    let c: &TubeCertificate = &t.certificate;
    let q = &t.quantities;
    println!("  model quantities ({})", q.method);
    println!("  tube             |e_i| ≤ {} rad", list(&c.tube_radius, g3));
    println!("  a0 = {} N·m      model mismatch at q_d, friction, disturbance (3.7)", list(&c.a0, g3));
    println!("  ℓ0 = {} N·m      a0 with the held feedforward, noise and robust term (5.3)", list(&c.l0, g3));
    println!(
        "  κ = {} (the hold h against the gains and inertias), γ = {} 1/s, η = {} 1/s, λ = γ − η = {} 1/s, α = {} 1/s, β = {} W",
        f(c.kappa),
        f(c.gamma),
        f(c.eta),
        f(c.lambda),
        f(c.envelope.alpha),
        f(c.beta)
    );
    println!("  V_f = {} J, V̄0 = {} J, level c = {} J", f(c.envelope.v_f), f(c.envelope.v0), f(c.c_level));
    println!(
        "  torque on the certified set ≤ {} N·m (limits {} N·m)",
        list(&c.torque_peak, |x| format!("{x:.2}")),
        list(&certs.plant_bounds.tau_max, |x| format!("{x:.2}"))
    );
    println!(
        "  checks           Lyapunov decrease {}, tube {}, torque limits {}, joint and velocity limits {}",
        c.decreasing, c.tube_ok, c.torque_limits_ok, c.limits_ok
    );
    let verdict = match (c.feasible, q.guaranteed) {
        (true, true) => "FEASIBLE, GUARANTEED (sampled loop and torque limits inside)",
        (true, false) => "FEASIBLE (estimated model quantities)",
        _ => "INFEASIBLE",
    };
    println!("  verdict: {verdict}");
    if c.feasible {
        println!(
            "  ultimate bounds  ‖e‖ ≤ {} rad (per joint {}), ‖e_s‖ ≤ {} rad/s",
            f(c.e_bound),
            list(&c.e_bound_per_joint, g3),
            f(c.es_bound)
        );
        println!("  envelope         ‖e(t)‖ ≤ √(2E(t)/b_min), E(t) = V_f + (V̄0 − V_f) e^(−α t)");
    }
    for r in design::limiting(c, &certs.plant_bounds) {
        println!("  note: {r}");
    }
    let _ = s;
}
