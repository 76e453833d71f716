//! Bounds of the plant's friction torque over the declared box, for the certificate: the
//! control side's view of the friction that the plant (`rmc-sim`) applies.
use rmc_dynamics::JointBox;

/// The declared friction of a plant: each term's nominal per-joint coefficients with its
/// relative range, and the joints' damping and frictionloss intervals in Ψ.
#[derive(Clone, Copy, Debug)]
pub struct FrictionBox<'a> {
    /// The joints' boxes (damping, frictionloss), one per joint.
    pub joints: &'a [JointBox],
    /// Viscous `(b_i N·m·s/rad, r_b)`, if declared.
    pub viscous: Option<(&'a [f64], f64)>,
    /// Coulomb `(f_c,i N·m, r_c)`, if declared.
    pub coulomb: Option<(&'a [f64], f64)>,
    /// Gaz's sigmoid amplitude `(φ1_i N·m, r_φ)`, if declared.
    pub gaz_phi1: Option<(&'a [f64], f64)>,
}

impl FrictionBox<'_> {
    /// Per joint, the top of the viscous slope `b_i (1 + r_b) + d_i^hi` and of the dry level
    /// `f_c,i (1 + r_c) + f_l,i^hi` (`d_i^hi`, `f_l,i^hi` the tops of the joint's damping and
    /// frictionloss intervals).
    fn tops(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut viscous, mut dry) = (vec![0.0; self.joints.len()], vec![0.0; self.joints.len()]);
        for (i, j) in self.joints.iter().enumerate() {
            viscous[i] = self.viscous.map_or(0.0, |(b, r)| b[i] * (1.0 + r)) + j.damping.1;
            dry[i] = self.coulomb.map_or(0.0, |(c, r)| c[i] * (1.0 + r)) + j.frictionloss.1;
        }
        (viscous, dry)
    }

    /// Per-joint bounds of the friction torque: `|τ_f,i(q̇)| ≤ f0_i + f1_i |q̇_i|` with
    /// `f1_i = b_i (1 + r_b) + d_i^hi` and `f0_i = f_c,i (1 + r_c) + f_l,i^hi + φ1_i (1 + r_φ)`
    /// (each sigmoid term lies within ±φ1). Returns `(f0 N·m, f1 N·m·s/rad)`, one entry per joint.
    pub fn bound_per_joint(&self) -> (Vec<f64>, Vec<f64>) {
        let (f1, mut f0) = self.tops();
        if let Some((p1, r)) = self.gaz_phi1 {
            for (f, p) in f0.iter_mut().zip(p1) {
                *f += p * (1.0 + r);
            }
        }
        (f0, f1)
    }

    /// Bounds of the friction torque: `‖τ_f(q̇)‖ ≤ f0 + f1 ‖q̇‖` with
    /// `f1 = max_i (b_i (1 + r_b) + d_i^hi)` and
    /// `f0 = ‖(f_c,i (1 + r_c) + f_l,i^hi)_i‖ + ‖φ1 (1 + r_φ)‖` (each sigmoid term lies within
    /// ±φ1; zero damping and frictionloss for a model without them). Returns `(f0 N·m, f1 N·m·s/rad)`.
    pub fn bound(&self) -> (f64, f64) {
        let norm = |v: &mut dyn Iterator<Item = f64>| v.map(|x| x * x).sum::<f64>().sqrt();
        let (viscous, dry) = self.tops();
        let f1 = viscous.iter().fold(0.0f64, |m, x| m.max(*x));
        let mut f0 = norm(&mut dry.iter().copied());
        if let Some((p1, r)) = self.gaz_phi1 {
            f0 += norm(&mut p1.iter().map(|x| x * (1.0 + r)));
        }
        (f0, f1)
    }
}
