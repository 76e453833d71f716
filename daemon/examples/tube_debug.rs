//! Debugging aid: the sampled-data tube certificate's pieces for a scenario at chosen gains.
//! `cargo run --release -p rmcd --example tube_debug -- [scenario.toml] [kappa] [mu]`
use rmc_control::certificate::design::{self, Limits};
use rmc_control::certificate::tube::DiagGains;
fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let s = match args.get(1).filter(|a| a.ends_with(".toml")) {
        Some(p) => rmc_config::Scenario::load(std::path::Path::new(p))?,
        None => rmc_config::Scenario::default_scenario(),
    };
    let kappa: f64 = args.get(2).and_then(|x| x.parse().ok()).unwrap_or(0.2);
    let mu: f64 = args.get(3).and_then(|x| x.parse().ok()).unwrap_or(5.0);
    // RMC_KC: override k_c (one value for every joint); RMC_START0: a start on the trajectory.
    let k_c: Vec<f64> = match std::env::var("RMC_KC").ok().and_then(|x| x.parse::<f64>().ok()) {
        Some(k) => vec![k; s.model.dof()],
        None => s.k_c.clone(),
    };
    let traj = rmcd::setup::trajectory(&s)?;
    let nominal = rmcd::setup::nominal_model(&s)?;
    let pb = rmcd::setup::plant_bounds(&s)?;
    let hold = rmcd::setup::hold_s(&s)?;
    let mut st = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    // RMC_ESTIMATE=k: sampled quantities (k states per segment); RMC_R: the tube radius.
    st.estimate = std::env::var("RMC_ESTIMATE").ok().and_then(|x| x.parse().ok());
    if let Some(r) = std::env::var("RMC_R").ok().and_then(|x| x.parse::<f64>().ok()) {
        st.r = vec![r; s.model.dof()];
    }
    let (span, _, _) = rmcd::setup::certified_span(&traj);
    let q = rmc_control::certificate::quantities::compute(&st, rmcd::setup::tube_segment(&s, span))?;
    let n = q.n;
    println!("m_inv diag {:?}", (0..n).map(|i| q.m_inv[(i, i)]).collect::<Vec<_>>());
    println!(
        "m_bar {:?}\np_id {:?} phi_bar {:?}\nomega_phi {:?}\nL_ID {:?}\nd_m {:?}\nb_c {:?}",
        q.m_bar.as_slice(),
        q.p_id,
        q.phi_bar,
        q.omega_phi,
        q.l_id.as_slice(),
        q.d_m.as_slice(),
        q.b_c.as_slice()
    );
    let rows = |name: &str, m: &nalgebra::DMatrix<f64>| {
        println!("{name} row sums {:?}", m.row_iter().map(|r| (r.sum() * 100.0).round() / 100.0).collect::<Vec<_>>())
    };
    rows("L_ID", &q.l_id);
    rows("D_M", &q.d_m);
    rows("D_C", &q.d_c);
    rows("B_C", &q.b_c);
    rows("M_bar", &q.m_bar);
    println!("f0 {:?} f1 {:?} delta {:?}", pb.f0, pb.f1, pb.delta);
    let g = DiagGains {
        k_a: (0..n).map(|i| kappa / (q.m_inv[(i, i)] * hold)).collect(),
        k_c: k_c.clone(),
        mu: vec![mu; n],
    };
    let mut se = rmcd::setup::start_errors(&s, &traj);
    if std::env::var("RMC_START0").is_ok() {
        se.e.iter_mut().for_each(|x| *x = 0.0);
        se.ed.iter_mut().for_each(|x| *x = 0.0);
    }
    println!("start e {:?} ed {:?}", se.e, se.ed);
    let c = design::best_weights(&q, &pb, hold, &g, &se);
    println!("gains {:?}\nweights {:?}", c.gains, c.weights);
    println!("a0 {:?}\nl0 {:?}\na_bar {:?} kappa {}", c.a0, c.l0, c.a_bar, c.kappa);
    println!("A1 {:?}\nA2 {:?}\nL {:?}", c.a1.as_slice(), c.a2.as_slice(), c.l_mat.as_slice());
    println!(
        "gamma {} eta {} beta {} lambda {} c {} e_bound {} feasible {}",
        c.gamma, c.eta, c.beta, c.lambda, c.c_level, c.e_bound, c.feasible
    );
    println!("torque_peak {:?} tau_max {:?} a_lim {:?}", c.torque_peak, pb.tau_max, c.a_lim);
    println!("v_f {} v0 {} q_margin {}", c.envelope.v_f, c.envelope.v0, c.q_margin);
    println!("reasons {:#?}", c.reasons);
    // The same weights with the other treatment of the held feedforward's window (4.8).
    let w2 = rmc_control::certificate::tube::Weights { ff_current: !c.weights.ff_current, ..c.weights.clone() };
    let c2 = rmc_control::certificate::tube::assemble(&q, &pb, hold, &g, &w2, &se.start(&g.mu));
    println!(
        "ff_current = {}: gamma {} eta {} lambda {} q_margin {} e_bound {} feasible {} reasons {:?}",
        w2.ff_current, c2.gamma, c2.eta, c2.lambda, c2.q_margin, c2.e_bound, c2.feasible, c2.reasons
    );
    let lim =
        Limits { k_a_max: s.design_max[0].clone(), mu_max: s.design_max[2].clone(), k_c: k_c.clone(), scalar: false };
    let d = design::design_gains(&q, &pb, hold, &se, &lim, true);
    println!(
        "design: gains {:?} e_bound {} feasible {} gamma {} eta {} kappa {} c {} v_f {}\ntorque_peak {:?}\na_bar {:?}\nl0 {:?}\n{:#?}",
        d.gains,
        d.e_bound,
        d.feasible,
        d.gamma,
        d.eta,
        d.kappa,
        d.c_level,
        d.envelope.v_f,
        d.torque_peak,
        d.a_bar,
        d.l0,
        d.reasons
    );
    Ok(())
}
