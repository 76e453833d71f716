//! Joint friction: the model's joint damping and frictionloss (MuJoCo's passive damping and
//! dry friction), and the scenario's viscous, smooth Coulomb and Gaz's sigmoid model. Its bounds
//! over the declared box, for the certificate, are the control side's
//! (`rmc_control::friction::FrictionBox`).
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
    /// Gaz's (φ1, φ2, φ3) per joint, if modelled ([`Friction::set_gaz`]).
    gaz: Option<[Vec<f64>; 3]>,
    /// Gaz's torque at rest per joint, `φ1/(1+e^(−φ2 φ3))`, computed once.
    gaz_at_rest: Vec<f64>,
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
            gaz_at_rest: vec![0.0; n],
        }
    }

    /// Gaz's sigmoid model with `(φ1, φ2, φ3)` per joint.
    pub fn set_gaz(&mut self, phi: [Vec<f64>; 3]) {
        let [p1, p2, p3] = &phi;
        self.gaz_at_rest = (0..p1.len()).map(|i| p1[i] / (1.0 + (-p2[i] * p3[i]).exp())).collect();
        self.gaz = Some(phi);
    }

    /// Gaz's (φ1, φ2, φ3) per joint, if modelled.
    pub fn gaz(&self) -> Option<&[Vec<f64>; 3]> {
        self.gaz.as_ref()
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
            let dry = self.coulomb[i] + self.frictionloss[i];
            // (A joint without dry friction skips its tanh: the same torque, exactly.)
            t[i] = (self.viscous[i] + self.damping[i]) * v
                + if dry != 0.0 { dry * (v / self.smoothing).tanh() } else { 0.0 };
            if let Some([p1, p2, p3]) = &self.gaz {
                t[i] += p1[i] / (1.0 + (-p2[i] * (v + p3[i])).exp()) - self.gaz_at_rest[i];
            }
        }
        t
    }

    /// The largest slope `∂τ_f,i/∂q̇_i` over all velocities, per joint (N·m·s/rad):
    /// `b_i + d_i + (f_c,i + f_l,i)/ε + φ1 φ2/4` (`tanh` is steepest at 0, with slope 1; the
    /// sigmoid `1/(1+e^(−x))` at 0, with slope ¼). It is what makes the joint's equation stiff.
    pub fn max_slope(&self) -> Vec<f64> {
        (0..self.viscous.len())
            .map(|i| {
                let dry = self.coulomb[i] + self.frictionloss[i];
                let gaz = self.gaz.as_ref().map_or(0.0, |[p1, p2, _]| (p1[i] * p2[i]).abs() / 4.0);
                self.viscous[i] + self.damping[i] + if dry != 0.0 { dry / self.smoothing } else { 0.0 } + gaz
            })
            .collect()
    }
}
