//! Joint friction: viscous, smooth Coulomb and Gaz's sigmoid model.
use config::Scenario;
use dynamics::JointVector;

/// The true friction coefficients of a plant.
#[derive(Clone, Debug, PartialEq)]
pub struct Friction {
    /// Viscous coefficients `b_i` (N·m·s/rad).
    pub viscous: Vec<f64>,
    /// Coulomb levels `f_c,i` (N·m).
    pub coulomb: Vec<f64>,
    /// Velocity scale ε of the smooth sign (rad/s).
    pub smoothing: f64,
    /// Gaz's (φ1, φ2, φ3) per joint, if modelled.
    pub gaz: Option<[Vec<f64>; 3]>,
}

impl Friction {
    /// No friction for `n` joints.
    pub fn none(n: usize) -> Self {
        Self { viscous: vec![0.0; n], coulomb: vec![0.0; n], smoothing: 0.01, gaz: None }
    }

    /// The friction torque `τ_f,i = b_i q̇_i + f_c,i tanh(q̇_i/ε) + φ1/(1+e^(−φ2(q̇+φ3))) − φ1/(1+e^(−φ2 φ3))`.
    #[inline]
    pub fn torque(&self, qd: &JointVector) -> JointVector {
        let mut t = JointVector::zeros();
        for i in 0..self.viscous.len() {
            let v = qd[i];
            t[i] = self.viscous[i] * v + self.coulomb[i] * (v / self.smoothing).tanh();
            if let Some([p1, p2, p3]) = &self.gaz {
                t[i] += p1[i] / (1.0 + (-p2[i] * (v + p3[i])).exp()) - p1[i] / (1.0 + (-p2[i] * p3[i]).exp());
            }
        }
        t
    }
}

/// Bounds of the friction torque over the declared box: `‖τ_f(q̇)‖ ≤ f0 + f1 ‖q̇‖` with
/// `f1 = max_i b_i (1 + r_b)` and `f0 = ‖f_c (1 + r_c)‖ + ‖φ1 (1 + r_φ)‖` (each sigmoid term lies
/// within ±φ1). Returns `(f0 N·m, f1 N·m·s/rad)`.
pub fn friction_bound(s: &Scenario) -> (f64, f64) {
    let norm = |v: &[f64], scale: f64| v.iter().map(|x| (x * scale).powi(2)).sum::<f64>().sqrt();
    let f1 = s.viscous.as_ref().map_or(0.0, |(b, r)| b.iter().fold(0.0f64, |m, x| m.max(x * (1.0 + r))));
    let mut f0 = s.coulomb.as_ref().map_or(0.0, |(c, r, _)| norm(c, 1.0 + r));
    if let Some(([p1, _, _], r)) = &s.gaz {
        f0 += norm(p1, 1.0 + r);
    }
    (f0, f1)
}
