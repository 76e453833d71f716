//! Bounds of the plant's friction torque over the declared box, for the certificate: the
//! control side's view of the friction that the plant (`rmc-sim`) applies.
use rmc_dynamics::JointBox;
use rmc_enclosure::round::{add_down, add_up, mul_down, mul_up, norm_up, sub_down};

/// `|x| (1 + |r|)`, rounded up: the largest magnitude of a coefficient `x f`, `f ∈ [1 − r, 1 + r]`.
fn top(x: f64, r: f64) -> f64 {
    mul_up(x.abs(), add_up(1.0, r.abs()))
}

/// `min(x (1 − r), x (1 + r))`, rounded down: the smallest value of `x f`, `f ∈ [1 − r, 1 + r]`.
fn least(x: f64, r: f64) -> f64 {
    mul_down(x, sub_down(1.0, r)).min(mul_down(x, add_down(1.0, r)))
}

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
    /// frictionloss intervals), rounded up.
    fn tops(&self) -> (Vec<f64>, Vec<f64>) {
        let (mut viscous, mut dry) = (vec![0.0; self.joints.len()], vec![0.0; self.joints.len()]);
        for (i, j) in self.joints.iter().enumerate() {
            viscous[i] = add_up(self.viscous.map_or(0.0, |(b, r)| top(b[i], r)), j.damping.1.abs());
            dry[i] = add_up(self.coulomb.map_or(0.0, |(c, r)| top(c[i], r)), j.frictionloss.1.abs());
        }
        (viscous, dry)
    }

    /// Per-joint bounds of the friction torque: `|τ_f,i(q̇)| ≤ f0_i + f1_i |q̇_i|` with
    /// `f1_i = b_i (1 + r_b) + d_i^hi` and `f0_i = f_c,i (1 + r_c) + f_l,i^hi + φ1_i (1 + r_φ)`
    /// (each sigmoid term lies within ±φ1), rounded up. Returns `(f0 N·m, f1 N·m·s/rad)`, one
    /// entry per joint.
    pub fn bound_per_joint(&self) -> (Vec<f64>, Vec<f64>) {
        let (f1, mut f0) = self.tops();
        if let Some((p1, r)) = self.gaz_phi1 {
            for (f, p) in f0.iter_mut().zip(p1) {
                *f = add_up(*f, top(*p, r));
            }
        }
        (f0, f1)
    }

    /// The smallest viscous slope per joint, `s_i := b_i (1 − r_b) + d_i^lo` (DERIVATION.md
    /// (3.8)): every plant of the box has the friction `τ_f,i = c_i q̇_i + τ_dry,i(q̇)` with the
    /// viscous coefficient `c_i = b_i f + d_i ∈ [s_i, f1_i]` (`f ∈ [1 − r_b, 1 + r_b]`,
    /// `d_i ∈ [d_i^lo, d_i^hi]`) and a dry part (Coulomb, frictionloss, Gaz's sigmoid) bounded by
    /// `f0_i` of [`Self::bound_per_joint`]; only this lower bound of `c_i` is credited as
    /// dissipation. Rounded down.
    pub fn viscous_slope_lower(&self) -> Vec<f64> {
        self.joints
            .iter()
            .enumerate()
            .map(|(i, j)| add_down(self.viscous.map_or(0.0, |(b, r)| least(b[i], r)), j.damping.0))
            .collect()
    }

    /// Bounds of the friction torque: `‖τ_f(q̇)‖ ≤ f0 + f1 ‖q̇‖` with
    /// `f1 = max_i (b_i (1 + r_b) + d_i^hi)` and
    /// `f0 = ‖(f_c,i (1 + r_c) + f_l,i^hi)_i‖ + ‖φ1 (1 + r_φ)‖` (each sigmoid term lies within
    /// ±φ1; zero damping and frictionloss for a model without them), rounded up. Returns
    /// `(f0 N·m, f1 N·m·s/rad)`.
    pub fn bound(&self) -> (f64, f64) {
        let (viscous, dry) = self.tops();
        let f1 = viscous.iter().fold(0.0f64, |m, x| m.max(*x));
        let mut f0 = norm_up(dry.iter().copied());
        if let Some((p1, r)) = self.gaz_phi1 {
            f0 = add_up(f0, norm_up(p1.iter().map(|x| top(*x, r))));
        }
        (f0, f1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A plant's friction torque on one joint as `rmc-sim` applies it: viscous + damping, smooth
    /// Coulomb + frictionloss, Gaz's sigmoid (zero at rest).
    fn torque(b: f64, fc: f64, (p1, p2, p3): (f64, f64, f64), v: f64) -> f64 {
        b * v + fc * (v / 0.01).tanh() + p1 / (1.0 + (-p2 * (v + p3)).exp()) - p1 / (1.0 + (-p2 * p3).exp())
    }

    /// DERIVATION.md (3.8): `e_s·(−τ_f(ė_r + e_s)) ≤ |e_s|(f0 + f1|ė_r|) − s e_s²`, checked on a
    /// grid for the corners of the box, and shown to fail when the credited slope exceeds the
    /// smallest viscous coefficient.
    #[test]
    fn the_viscous_friction_dissipates_at_its_smallest_slope() {
        let joints = [JointBox { armature: (0.0, 0.0), damping: (0.5, 1.0), frictionloss: (0.0, 0.1) }];
        let (visc, coul, p1) = ([2.0], [0.3], [0.6]);
        let fb = FrictionBox {
            joints: &joints,
            viscous: Some((&visc, 0.2)),
            coulomb: Some((&coul, 0.2)),
            gaz_phi1: Some((&p1, 0.2)),
        };
        let s = fb.viscous_slope_lower()[0];
        assert!((s - (2.0 * 0.8 + 0.5)).abs() < 1e-12, "{s}");
        let (f0, f1) = fb.bound_per_joint();
        let grid: Vec<f64> = (-40..=40).map(|k| k as f64 * 0.05).collect();
        // The corners of the box; a decreasing (Stribeck-like) sigmoid is covered as well: the
        // dry part only needs its bound f0.
        let corners = [(0.8, 0.5, 0.0, 8.0), (1.2, 1.0, 0.1, 8.0), (0.8, 1.0, 0.0, -8.0), (1.2, 0.5, 0.1, -8.0)];
        let holds = |s: f64, f: f64, d: f64, fl: f64, p2: f64| {
            let tf = |v: f64| torque(2.0 * f + d, 0.3 * f + fl, (0.6 * f, p2, 0.03), v);
            grid.iter().all(|&er| {
                grid.iter().all(|&es| -es * tf(er + es) <= es.abs() * (f0[0] + f1[0] * er.abs()) - s * es * es + 1e-12)
            })
        };
        for &(f, d, fl, p2) in &corners {
            assert!(holds(s, f, d, fl, p2), "corner {f} {d} {fl} {p2}");
        }
        // Crediting more than the smallest coefficient (the top, f1) fails at the bottom corner.
        assert!(!holds(f1[0], 0.8, 0.5, 0.0, 8.0));
        // A viscous range past 100 %: the coefficient may be negative, and so is the credit.
        assert!(FrictionBox { viscous: Some((&visc, 1.5)), ..fb }.viscous_slope_lower()[0] < 0.0);
    }
}
