//! Joint friction: the model's joint damping and frictionloss (MuJoCo's passive damping and
//! dry friction), and the scenario's viscous, smooth Coulomb and Gaz's sigmoid model.
use rmc_config::Scenario;
use rmc_dynamics::JointVector;

/// The true friction coefficients of a plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Friction {
    /// Viscous coefficients `b_i` (N·m·s/rad), `[plant.friction.viscous]`.
    pub viscous: Vec<f64>,
    /// Coulomb levels `f_c,i` (N·m), `[plant.friction.coulomb]`.
    pub coulomb: Vec<f64>,
    /// The model's joint damping `d_i` (N·m·s/rad), drawn from Ψ.
    pub damping: Vec<f64>,
    /// The model's joint dry friction `f_l,i` (N·m), drawn from Ψ.
    pub frictionloss: Vec<f64>,
    /// Velocity scale ε of the smooth sign (rad/s), for the Coulomb and frictionloss terms.
    pub smoothing: f64,
    /// Gaz's (φ1, φ2, φ3) per joint, if modelled.
    pub gaz: Option<[Vec<f64>; 3]>,
}

impl Friction {
    /// No friction for `n` joints.
    pub fn none(n: usize) -> Self {
        Self {
            viscous: vec![0.0; n],
            coulomb: vec![0.0; n],
            damping: vec![0.0; n],
            frictionloss: vec![0.0; n],
            smoothing: 0.01,
            gaz: None,
        }
    }

    /// The friction torque (opposing the motion: the plant applies `−τ_f`)
    /// `τ_f,i = (b_i + d_i) q̇_i + (f_c,i + f_l,i) tanh(q̇_i/ε) + φ1/(1+e^(−φ2(q̇+φ3))) − φ1/(1+e^(−φ2 φ3))`,
    /// with `d_i`, `f_l,i` the joint's damping and frictionloss. MuJoCo applies damping as
    /// `qfrc_passive = −d q̇`, the same; it solves frictionloss as a constraint (exact dry
    /// friction, sticking included), which the smooth `tanh` approaches for `|q̇| ≫ ε`.
    #[inline]
    pub fn torque(&self, qd: &JointVector) -> JointVector {
        let mut t = JointVector::zeros();
        for i in 0..self.viscous.len() {
            let v = qd[i];
            t[i] = (self.viscous[i] + self.damping[i]) * v
                + (self.coulomb[i] + self.frictionloss[i]) * (v / self.smoothing).tanh();
            if let Some([p1, p2, p3]) = &self.gaz {
                t[i] += p1[i] / (1.0 + (-p2[i] * (v + p3[i])).exp()) - p1[i] / (1.0 + (-p2[i] * p3[i]).exp());
            }
        }
        t
    }
}

/// Per-joint bounds of the friction torque over the declared box:
/// `|τ_f,i(q̇)| ≤ f0_i + f1_i |q̇_i|` with `f1_i = b_i (1 + r_b) + d_i^hi` and
/// `f0_i = f_c,i (1 + r_c) + f_l,i^hi + φ1_i (1 + r_φ)` (each sigmoid term lies within ±φ1;
/// `d_i^hi`, `f_l,i^hi` the tops of the joint's damping and frictionloss intervals in Ψ).
/// Returns `(f0 N·m, f1 N·m·s/rad)`, one entry per joint.
pub fn friction_bound_per_joint(s: &Scenario) -> (Vec<f64>, Vec<f64>) {
    let n = s.model.dof();
    let mut f0 = vec![0.0; n];
    let mut f1 = vec![0.0; n];
    for (i, j) in s.psi.joints.iter().enumerate().take(n) {
        f1[i] = s.viscous.as_ref().map_or(0.0, |(b, r)| b[i] * (1.0 + r)) + j.damping.1;
        f0[i] = s.coulomb.as_ref().map_or(0.0, |(c, r, _)| c[i] * (1.0 + r)) + j.frictionloss.1;
        if let Some(([p1, _, _], r)) = &s.gaz {
            f0[i] += p1[i] * (1.0 + r);
        }
    }
    (f0, f1)
}

/// Bounds of the friction torque over the declared box: `‖τ_f(q̇)‖ ≤ f0 + f1 ‖q̇‖` with
/// `f1 = max_i (b_i (1 + r_b) + d_i^hi)` and
/// `f0 = ‖(f_c,i (1 + r_c) + f_l,i^hi)_i‖ + ‖φ1 (1 + r_φ)‖` (each sigmoid term lies within ±φ1;
/// `d_i^hi`, `f_l,i^hi` the tops of the joints' damping and frictionloss intervals in Ψ, zero
/// for a model without them). Returns `(f0 N·m, f1 N·m·s/rad)`.
pub fn friction_bound(s: &Scenario) -> (f64, f64) {
    let n = s.model.dof();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut viscous = vec![0.0; n];
    let mut dry = vec![0.0; n];
    for (i, j) in s.psi.joints.iter().enumerate().take(n) {
        viscous[i] = s.viscous.as_ref().map_or(0.0, |(b, r)| b[i] * (1.0 + r)) + j.damping.1;
        dry[i] = s.coulomb.as_ref().map_or(0.0, |(c, r, _)| c[i] * (1.0 + r)) + j.frictionloss.1;
    }
    let f1 = viscous.iter().fold(0.0f64, |m, x| m.max(*x));
    let mut f0 = norm(&dry);
    if let Some(([p1, _, _], r)) = &s.gaz {
        f0 += norm(&p1.iter().map(|x| x * (1.0 + r)).collect::<Vec<_>>());
    }
    (f0, f1)
}
