//! `rmcd bound`: the certificate of Theorem 1 for a scenario, with units, the verdict and a
//! gain suggestion.
use anyhow::Result;
use clap::Args;
use config::Scenario;
use control::certificate::{self, Certificate, Gains};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `rmcd bound`.
#[derive(Debug, Args)]
pub struct BoundArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Print one JSON object (keys rho, c, d, gamma, epsilon, feasible, guaranteed, e_bound,
    /// es_bound, warnings, …).
    #[arg(long)]
    pub json: bool,
}

/// The certificate as JSON.
pub fn to_json(c: &Certificate, method: &str, suggestion: Option<&Certificate>) -> serde_json::Value {
    let mut v = json!({
        "rho": c.rho, "c": c.c, "d": c.d, "a": c.a, "gamma": c.gamma,
        "epsilon": c.epsilon, "epsilon_range": [c.epsilon_range.0, c.epsilon_range.1],
        "v_f": c.v_f, "v0": c.v0,
        "feasible": c.feasible, "guaranteed": c.guaranteed,
        "e_bound": c.e_bound, "es_bound": c.es_bound,
        "sigma_min": c.sigma.0, "sigma_max": c.sigma.1,
        "b": c.b,
        "gains": {"k_a": c.gains.k_a, "k_c": c.gains.k_c, "mu": c.gains.mu},
        "method": method,
        "warnings": c.warnings,
    });
    if let Some(s) = suggestion {
        v["suggestion"] = json!({"k_a": s.gains.k_a, "k_c": s.gains.k_c, "mu": s.gains.mu, "e_bound": s.e_bound, "es_bound": s.es_bound});
    }
    v
}

fn f(v: f64) -> String {
    if v.is_finite() { format!("{v:.6}") } else { "∞".into() }
}

/// Runs `rmcd bound`.
pub fn run(args: &BoundArgs) -> Result<()> {
    let s = match &args.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    let (mb, cert, traj) = rmcd::setup::certificate(&s)?;
    let c = s.controller();
    let target = c.design.e_bound.or(if cert.feasible { None } else { Some(f64::INFINITY) });
    let suggestion = target.and_then(|t| {
        let tb = traj.bounds();
        let (e0, es0) = rmcd::setup::initial_errors(&s, &traj);
        let lim = Gains { k_a: c.design.k_a_max, k_c: c.design.k_c_max, mu: c.design.mu_max };
        certificate::design(&mb, &tb, cert.d, if t.is_finite() { t } else { 1e9 }, lim, e0, es0, s.plant().period_s)
    });
    if args.json {
        println!("{}", to_json(&cert, &mb.method, suggestion.as_ref()));
        return Ok(());
    }
    println!("certificate of Theorem 1 for {} ({}, {} joints)", s.origin, s.model.name(), s.model.dof());
    println!("  gains            k_a = {} N·m·s/rad, k_c = {} N·m·s/rad³, μ = {} 1/s", c.k_a, c.k_c, c.mu);
    println!("  trajectory       b0 = {} rad, b1 = {} rad/s, b2 = {} rad/s²", f(cert.b[0]), f(cert.b[1]), f(cert.b[2]));
    println!("  model bounds     ({})", mb.method);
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
    println!("  ε = {} N·m (admissible ({}, {}))", f(cert.epsilon), f(cert.epsilon_range.0), f(cert.epsilon_range.1));
    println!(
        "  γ0 = {} 1/s, γ1 = {} N·m·s, γ2 = {} N·m/s, γ3 = {} W",
        f(cert.gamma[0]),
        f(cert.gamma[1]),
        f(cert.gamma[2]),
        f(cert.gamma[3])
    );
    println!("  V_f = {} J, V(0) ≤ {} J", f(cert.v_f), f(cert.v0));
    let verdict = match (cert.feasible, cert.guaranteed) {
        (true, true) => "FEASIBLE, GUARANTEED",
        (true, false) => "FEASIBLE (estimated model bounds)",
        _ => "INFEASIBLE",
    };
    println!("verdict: {verdict}");
    if cert.feasible {
        println!("  ultimate bounds  ‖e‖ ≤ {} rad, ‖e_s‖ ≤ {} rad/s", f(cert.e_bound), f(cert.es_bound));
        println!(
            "  envelope         ‖e(t)‖ ≤ √(2V(t)/ε), V(t) ≤ e^(−γ0 t)(V(0) − V_f) + V_f; ‖e(0)‖ ≤ {} rad",
            f(cert.envelope(0.0))
        );
    }
    for w in &cert.warnings {
        println!("warning: {w}");
    }
    match (&suggestion, target) {
        (Some(g), _) => println!(
            "suggested gains: k_a = {:.2}, k_c = {:.2}, μ = {:.3} give ‖e‖ ≤ {} rad, ‖e_s‖ ≤ {} rad/s",
            g.gains.k_a,
            g.gains.k_c,
            g.gains.mu,
            f(g.e_bound),
            f(g.es_bound)
        ),
        (None, Some(t)) if t.is_finite() => println!("no gains within the design limits reach ‖e‖ ≤ {t} rad"),
        (None, Some(_)) => println!(
            "no feasible gains within the design limits (k_a ≤ {}, k_c ≤ {}, μ ≤ {})",
            c.design.k_a_max, c.design.k_c_max, c.design.mu_max
        ),
        _ => {}
    }
    Ok(())
}
