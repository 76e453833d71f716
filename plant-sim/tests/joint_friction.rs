//! The plant applies the model's joint damping and frictionloss (and the armature through M):
//! an unforced damped joint loses its speed and energy at the rate `−d q̇²`, a joint with dry
//! friction decelerates at `f / (I + a)` and stops; uncertain coefficients are drawn from Ψ and
//! bounded by `rmc_control::friction::FrictionBox`.
use rmc_config::Scenario;
use rmc_control::friction::FrictionBox;
use rmc_plant_sim::Plant;
use std::path::PathBuf;

/// The scenario's declared friction, as the daemon's certificate takes it.
fn friction_box(s: &Scenario) -> FrictionBox<'_> {
    FrictionBox {
        joints: &s.psi.joints,
        viscous: s.viscous.as_ref().map(|(b, r)| (b.as_slice(), *r)),
        coulomb: s.coulomb.as_ref().map(|(c, r, _)| (c.as_slice(), *r)),
        gaz_phi1: s.gaz.as_ref().map(|([p1, _, _], r)| (p1.as_slice(), *r)),
    }
}

/// A one-joint arm turning about the vertical (no gravity torque): a point-like rod of inertia
/// `I = 0.2` kg·m² about the axis, with the given joint dynamics.
fn model_file(dynamics: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rmc-joint-friction-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path =
        dir.join(format!("arm-{:x}.toml", dynamics.len() * 31 + dynamics.bytes().map(|b| b as usize).sum::<usize>()));
    std::fs::write(
        &path,
        format!(
            "name = \"rod\"\n[[joint]]\nname = \"j\"\ntype = \"revolute\"\nlink = \"rod\"\naxis = [0, 0, 1]\n\
             inertial = {{ mass = 2.0, com = [0.3, 0, 0], inertia = {{ ixx = 0.01, iyy = 0.01, izz = 0.02 }} }}\n{dynamics}\n"
        ),
    )
    .unwrap();
    path
}

fn scenario(dynamics: &str, extra: &str) -> Scenario {
    let text = format!(
        "[robot]\nmodel = \"{}\"\n[plant]\nperiod_s = 0.001\nsubsteps = 4\ninitial_qd = [2.0]\n[plant.draw]\nmode = \"nominal\"\n{extra}",
        model_file(dynamics).display()
    );
    Scenario::from_str(&text, "test.toml", std::path::Path::new(".")).unwrap()
}

/// Inertia about the axis: I_zz + m r² = 0.02 + 2 · 0.09.
const I: f64 = 0.2;

#[test]
fn damping_decays_speed_exponentially_and_energy_at_d_qdot_squared() {
    let (d, a) = (0.4, 0.05);
    let s = scenario(&format!("damping = {d}\narmature = {a}"), "");
    let mut plant = Plant::from_scenario(&s, 1).unwrap();
    assert_eq!(plant.friction().damping, [d]);
    let zero = rmc_dynamics::JointVector::zeros();
    let m = I + a;
    let energy = |p: &Plant| 0.5 * m * p.state().1[0].powi(2);
    let (e0, v0) = (energy(&plant), plant.state().1[0]);
    let steps = 500;
    for _ in 0..steps {
        plant.step(&zero);
    }
    let t = steps as f64 * 0.001;
    let v = plant.state().1[0];
    // M q̈ = −d q̇  ⇒  q̇ = q̇0 e^(−d t / M) (the armature slows the decay), E = E0 e^(−2 d t / M).
    let expect = v0 * (-d * t / m).exp();
    assert!((v - expect).abs() < 1e-9 * v0, "q̇ = {v}, expected {expect}");
    let e = energy(&plant);
    assert!((e - e0 * (-2.0 * d * t / m).exp()).abs() < 1e-9 * e0, "energy {e} J from {e0} J");
    // Without the armature the decay is faster: the armature is in M.
    let s = scenario(&format!("damping = {d}"), "");
    let mut light = Plant::from_scenario(&s, 1).unwrap();
    for _ in 0..steps {
        light.step(&zero);
    }
    assert!((light.state().1[0] - v0 * (-d * t / I).exp()).abs() < 1e-9 * v0);
}

#[test]
fn frictionloss_decelerates_at_f_over_m_and_stops() {
    let f = 0.3;
    let s = scenario(&format!("frictionloss = {f}"), "[plant.friction.coulomb]\nvalue = [0.0]\nsmoothing = 0.01\n");
    let mut plant = Plant::from_scenario(&s, 1).unwrap();
    assert_eq!(plant.friction().frictionloss, [f]);
    assert_eq!(plant.friction().smoothing, 0.01);
    let zero = rmc_dynamics::JointVector::zeros();
    // While q̇ ≫ ε, tanh(q̇/ε) = 1: q̇ = q̇0 − f t / I.
    for _ in 0..500 {
        plant.step(&zero);
    }
    let v = plant.state().1[0];
    assert!((v - (2.0 - f * 0.5 / I)).abs() < 1e-9, "q̇ = {v}");
    // It stops after q̇0 I / f ≈ 1.33 s and stays (near) at rest.
    for _ in 0..2000 {
        plant.step(&zero);
    }
    assert!(plant.state().1[0].abs() < 1e-3, "q̇ = {}", plant.state().1[0]);
}

#[test]
fn uncertain_joint_dynamics_are_drawn_and_bounded() {
    let s = scenario(
        "damping = 0.4\nfrictionloss = 0.2\narmature = 0.1",
        "[plant.uncertainty]\ndamping = 0.5\nfrictionloss = 0.25\narmature = 0.2\n[plant.friction.viscous]\nvalue = [1.0]\nrange = 0.1\n",
    );
    // Ψ carries a joint block: 5 body coordinates + 3 joint coordinates.
    assert_eq!(s.psi.dimension(), 8);
    let mut upper = s.clone();
    upper.file.plant.draw.mode = rmc_config::DrawMode::Corner;
    upper.file.plant.draw.corner = Some("upper".into());
    let plant = Plant::from_scenario(&upper, 1).unwrap();
    assert!((plant.friction().damping[0] - 0.6).abs() < 1e-12);
    assert!((plant.friction().frictionloss[0] - 0.25).abs() < 1e-12);
    assert!((plant.true_model().armature()[0] - 0.12).abs() < 1e-12);
    // The bounds cover the box's top: f1 = 1.0·1.1 + 0.6, f0 = 0.25.
    let (f0, f1) = friction_box(&s).bound();
    assert!((f1 - 1.7).abs() < 1e-12 && (f0 - 0.25).abs() < 1e-12, "({f0}, {f1})");
    let (f0s, f1s) = friction_box(&s).bound_per_joint();
    assert_eq!((f0s.len(), f1s.len()), (1, 1));
    assert!((f1s[0] - 1.7).abs() < 1e-12 && (f0s[0] - 0.25).abs() < 1e-12);
    // And the plant's friction torque stays inside them at the top corner.
    for v in [-3.0, -0.5, 0.0, 0.005, 1.0, 4.0] {
        let t = plant.friction().torque(&rmc_dynamics::joint_vector(&[v]))[0];
        assert!(t.abs() <= f0s[0] + f1s[0] * v.abs() + 1e-12, "τ_f({v}) = {t}");
    }
    // Explicit draws must carry the joint block.
    let mut explicit = s.clone();
    explicit.file.plant.draw.mode = rmc_config::DrawMode::Explicit;
    explicit.file.plant.draw.u = Some(vec![0.5; 5]);
    let e = Plant::from_scenario(&explicit, 1).unwrap_err().to_string();
    assert!(e.contains("8 unit coordinates") && e.contains("3 per joint"), "{e}");
}
