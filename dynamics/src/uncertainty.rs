//! The uncertainty box Ψ of the model parameters: for every body an interval of mass, a box
//! of centre-of-mass positions and an interval of scale of its inertia about the centre of
//! mass; optionally a tip payload (solid sphere) with its own mass interval and centre box; for
//! every joint an interval of armature, of viscous damping and of dry friction (frictionloss).
//!
//! A point of Ψ is addressed by unit coordinates `u ∈ [0, 1]^k`, so that callers bring their
//! own random numbers and corners are `u ∈ {0, 1}^k`. The layout of `u`:
//!
//! | block | coordinates | present |
//! |---|---|---|
//! | body i (chain order) | `5i..5i+5`: mass, com x, y, z, inertia scale | always |
//! | payload | 4: mass, com x, y, z | when Ψ has a payload |
//! | joint i (chain order) | 3: armature, damping, frictionloss | when any joint interval has a width ([`ParameterBox::has_joint_coordinates`]) |
//!
//! so a box without joint uncertainty keeps the dimension it had before joints had any
//! (`5 n + 4`), and its explicit draws and corner strings stay valid. Where the joint block is
//! absent, the joints take the midpoints of their (then degenerate) intervals.
//! Every point of Ψ is physically consistent by construction (masses and scales positive,
//! armature, damping and frictionloss ≥ 0).

use crate::error::ModelError;
use crate::model::Model;
use crate::spatial::{Inertia, Mat3, Vec3};

/// The range of one body's parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyBox {
    /// Mass interval (kg).
    pub mass: (f64, f64),
    /// Centre of the centre-of-mass box, body frame (m).
    pub com_center: Vec3,
    /// Half-width of the centre-of-mass box along each axis (m).
    pub com_half: f64,
    /// Nominal inertia about the centre of mass (kg·m²).
    pub inertia_com: Mat3,
    /// Interval of the factor applied to `inertia_com`.
    pub inertia_scale: (f64, f64),
}

/// An unknown payload at the tip: a solid sphere of radius `radius` (0: a point mass).
#[derive(Clone, Debug, PartialEq)]
pub struct PayloadBox {
    /// Mass interval (kg).
    pub mass: (f64, f64),
    /// Centre of the centre-of-mass box, tip-link frame (m).
    pub com_center: Vec3,
    /// Half-width of the centre-of-mass box (m).
    pub com_half: f64,
    /// Radius of the sphere (m); inertia about the centre `2/5 m r²`.
    pub radius: f64,
}

/// The ranges of one joint's drive and friction parameters ([`crate::JointDynamics`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointBox {
    /// Armature interval (kg·m² or kg), `0 ≤ lo ≤ hi`.
    pub armature: (f64, f64),
    /// Viscous damping interval (N·m·s/rad or N·s/m), `0 ≤ lo ≤ hi`.
    pub damping: (f64, f64),
    /// Dry-friction interval (N·m or N), `0 ≤ lo ≤ hi`.
    pub frictionloss: (f64, f64),
}

impl JointBox {
    /// The degenerate box at a joint's own values.
    pub fn exact(d: &crate::JointDynamics) -> JointBox {
        JointBox {
            armature: (d.armature, d.armature),
            damping: (d.damping, d.damping),
            frictionloss: (d.frictionloss, d.frictionloss),
        }
    }
    /// The box `x (1 ± r)` around a joint's values, one relative half-width per parameter.
    pub fn around(d: &crate::JointDynamics, armature_rel: f64, damping_rel: f64, frictionloss_rel: f64) -> JointBox {
        let iv = |x: f64, r: f64| (x * (1.0 - r), x * (1.0 + r));
        JointBox {
            armature: iv(d.armature, armature_rel),
            damping: iv(d.damping, damping_rel),
            frictionloss: iv(d.frictionloss, frictionloss_rel),
        }
    }
    fn has_width(&self) -> bool {
        self.armature.1 > self.armature.0
            || self.damping.1 > self.damping.0
            || self.frictionloss.1 > self.frictionloss.0
    }
}

/// The box Ψ.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterBox {
    /// One entry per moving body, in chain order.
    pub bodies: Vec<BodyBox>,
    /// The payload, if any.
    pub payload: Option<PayloadBox>,
    /// One entry per joint, in chain order.
    pub joints: Vec<JointBox>,
}

/// Unit coordinates per body: mass, com x, y, z, inertia scale.
pub const COORDS_PER_BODY: usize = 5;
/// Unit coordinates of the payload: mass, com x, y, z.
pub const COORDS_PAYLOAD: usize = 4;
/// Unit coordinates per joint, when present: armature, damping, frictionloss.
pub const COORDS_PER_JOINT: usize = 3;

fn lerp((lo, hi): (f64, f64), u: f64) -> f64 {
    lo + (hi - lo) * u.clamp(0.0, 1.0)
}

impl ParameterBox {
    /// The box around a model's own parameters: relative mass half-width `mass_rel`, absolute
    /// centre-of-mass half-width `com_abs` (m) and relative inertia half-width `inertia_rel`;
    /// the joints' armature, damping and frictionloss exactly known (degenerate intervals,
    /// widen them with [`JointBox::around`]).
    pub fn around(model: &Model, mass_rel: f64, com_abs: f64, inertia_rel: f64) -> Result<ParameterBox, ModelError> {
        for (what, v) in [("mass", mass_rel), ("inertia", inertia_rel)] {
            if !(0.0..1.0).contains(&v) {
                return Err(ModelError::new(
                    format!("uncertainty.{what}"),
                    format!("a relative half-width in [0, 1), got {v}"),
                ));
            }
        }
        if !(com_abs >= 0.0 && com_abs.is_finite()) {
            return Err(ModelError::new("uncertainty.com", format!("a half-width ≥ 0 m, got {com_abs}")));
        }
        let bodies = model
            .links()
            .iter()
            .map(|l| BodyBox {
                mass: (l.mass * (1.0 - mass_rel), l.mass * (1.0 + mass_rel)),
                com_center: l.com(),
                com_half: com_abs,
                inertia_com: l.inertia_about_com(),
                inertia_scale: (1.0 - inertia_rel, 1.0 + inertia_rel),
            })
            .collect();
        let joints = model.joints().iter().map(|j| JointBox::exact(&j.dynamics)).collect();
        Ok(ParameterBox { bodies, payload: None, joints })
    }

    /// Whether `u` carries the joint block (3 per joint): some joint interval has a width.
    pub fn has_joint_coordinates(&self) -> bool {
        self.joints.iter().any(JointBox::has_width)
    }

    /// Offset of the joint block in `u` (when present): after the bodies and the payload.
    pub fn joint_coordinates_offset(&self) -> usize {
        COORDS_PER_BODY * self.bodies.len() + if self.payload.is_some() { COORDS_PAYLOAD } else { 0 }
    }

    /// Number of unit coordinates `k` (see the module doc for the layout).
    pub fn dimension(&self) -> usize {
        self.joint_coordinates_offset()
            + if self.has_joint_coordinates() { COORDS_PER_JOINT * self.joints.len() } else { 0 }
    }

    /// What each unit coordinate is, in one phrase (for error messages).
    pub fn layout(&self) -> String {
        let mut s = format!("{COORDS_PER_BODY} per body (mass, com x, y, z, inertia scale)");
        if self.payload.is_some() {
            s.push_str(&format!(", {COORDS_PAYLOAD} for the payload (mass, com x, y, z)"));
        }
        if self.has_joint_coordinates() {
            s.push_str(&format!(", {COORDS_PER_JOINT} per joint (armature, damping, frictionloss)"));
        }
        s
    }

    /// Checks the box: positive masses and scales, finite numbers, one entry per body.
    pub fn validate(&self, model: &Model) -> Result<(), ModelError> {
        if self.bodies.len() != model.dof() {
            return Err(ModelError::new("uncertainty", format!("{} bodies, got {}", model.dof(), self.bodies.len())));
        }
        if self.joints.len() != model.dof() {
            return Err(ModelError::new("uncertainty", format!("{} joints, got {}", model.dof(), self.joints.len())));
        }
        for (b, j) in self.joints.iter().zip(model.joints()) {
            for (what, (lo, hi)) in [("armature", b.armature), ("damping", b.damping), ("frictionloss", b.frictionloss)]
            {
                if !(lo >= 0.0 && hi >= lo && hi.is_finite()) {
                    return Err(ModelError::new(
                        format!("uncertainty of joint '{}'", j.name),
                        format!("a {what} range 0 ≤ lo ≤ hi, got [{lo}, {hi}]"),
                    ));
                }
            }
        }
        for ((b, j), l) in self.bodies.iter().zip(model.joints()).zip(model.links()) {
            let e = || format!("uncertainty of link '{}'", j.link);
            if l.mass == 0.0 && b.mass == (0.0, 0.0) {
                // The massless frame between two joints of one link (an MJCF body with several
                // joints) stays massless.
                continue;
            }
            if !(b.mass.0 > 0.0 && b.mass.1 >= b.mass.0 && b.mass.1.is_finite()) {
                return Err(ModelError::new(
                    e(),
                    format!("a mass range 0 < lo ≤ hi, got [{}, {}] kg", b.mass.0, b.mass.1),
                ));
            }
            if !(b.inertia_scale.0 > 0.0 && b.inertia_scale.1 >= b.inertia_scale.0 && b.inertia_scale.1.is_finite()) {
                return Err(ModelError::new(e(), "an inertia scale range 0 < lo ≤ hi"));
            }
            if !(b.com_half >= 0.0 && b.com_half.is_finite()) {
                return Err(ModelError::new(e(), "a centre-of-mass half-width ≥ 0 m"));
            }
        }
        if let Some(p) = &self.payload
            && !(p.mass.0 >= 0.0
                && p.mass.1 >= p.mass.0
                && p.mass.1.is_finite()
                && p.radius >= 0.0
                && p.com_half >= 0.0)
        {
            return Err(ModelError::new("payload", "a mass range 0 ≤ lo ≤ hi (kg), radius ≥ 0 m and com_range ≥ 0 m"));
        }
        Ok(())
    }

    /// The model at unit coordinates `u` (entries clamped to [0, 1]).
    pub fn at(&self, model: &Model, u: &[f64]) -> Result<Model, ModelError> {
        if u.len() != self.dimension() {
            return Err(ModelError::new(
                "uncertainty",
                format!("{} unit coordinates ({}), got {}", self.dimension(), self.layout(), u.len()),
            ));
        }
        let mut theta = model.parameters();
        for (i, b) in self.bodies.iter().enumerate() {
            let c = &u[COORDS_PER_BODY * i..COORDS_PER_BODY * (i + 1)];
            let m = lerp(b.mass, c[0]);
            let d = |k: usize| b.com_half * (2.0 * c[k].clamp(0.0, 1.0) - 1.0);
            let com = b.com_center + Vec3::new(d(1), d(2), d(3));
            let inertia = Inertia::from_com(m, &com, &(b.inertia_com * lerp(b.inertia_scale, c[4])));
            theta[10 * i..10 * (i + 1)].copy_from_slice(&inertia.to_parameters());
        }
        // Joints: their block of u, or the midpoints where it is absent.
        let joint_u = |i: usize, k: usize| {
            if self.has_joint_coordinates() {
                u[self.joint_coordinates_offset() + COORDS_PER_JOINT * i + k]
            } else {
                0.5
            }
        };
        let dynamics: Vec<crate::JointDynamics> = self
            .joints
            .iter()
            .enumerate()
            .map(|(i, b)| crate::JointDynamics {
                armature: lerp(b.armature, joint_u(i, 0)),
                damping: lerp(b.damping, joint_u(i, 1)),
                frictionloss: lerp(b.frictionloss, joint_u(i, 2)),
            })
            .collect();
        let off = model.armature_offset();
        for (i, d) in dynamics.iter().enumerate() {
            theta[off + i] = d.armature;
        }
        let mut out = model.with_parameters(&theta)?.with_joint_dynamics(&dynamics)?;
        if let Some(p) = &self.payload {
            let c = &u[COORDS_PER_BODY * self.bodies.len()..];
            let m = lerp(p.mass, c[0]);
            let d = |k: usize| p.com_half * (2.0 * c[k].clamp(0.0, 1.0) - 1.0);
            let com = p.com_center + Vec3::new(d(1), d(2), d(3));
            out = out.with_payload(m, &com, &(Mat3::identity() * (0.4 * m * p.radius * p.radius)))?;
        }
        Ok(out)
    }

    /// The midpoint of Ψ (the default nominal Θ0).
    pub fn midpoint(&self, model: &Model) -> Result<Model, ModelError> {
        self.at(model, &vec![0.5; self.dimension()])
    }
}

/// A closed interval `[lo, hi]` with the arithmetic interval bounds need.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Iv(f64, f64);

impl Iv {
    fn point(x: f64) -> Iv {
        Iv(x, x)
    }
    fn add(self, o: Iv) -> Iv {
        Iv(self.0 + o.0, self.1 + o.1)
    }
    fn mul(self, o: Iv) -> Iv {
        let p = [self.0 * o.0, self.0 * o.1, self.1 * o.0, self.1 * o.1];
        Iv(p.iter().copied().fold(f64::INFINITY, f64::min), p.iter().copied().fold(f64::NEG_INFINITY, f64::max))
    }
    fn neg(self) -> Iv {
        Iv(-self.1, -self.0)
    }
}

/// Interval hull of one body's standard parameters `[m, h, Ī]` over its box (frame of `c`).
fn body_interval(mass: (f64, f64), c0: &Vec3, half: f64, ic: &Mat3, scale: (f64, f64)) -> [Iv; 10] {
    let m = Iv(mass.0, mass.1);
    let c = [Iv(c0.x - half, c0.x + half), Iv(c0.y - half, c0.y + half), Iv(c0.z - half, c0.z + half)];
    let s = Iv(scale.0, scale.1);
    let h = [m.mul(c[0]), m.mul(c[1]), m.mul(c[2])];
    // Ī = s I_c + m (|c|² 1 − c cᵀ); entries (0,0) (0,1) (0,2) (1,1) (1,2) (2,2)
    let sq = |v: Iv| {
        let lo = if v.0 <= 0.0 && v.1 >= 0.0 { 0.0 } else { v.0.abs().min(v.1.abs()).powi(2) };
        Iv(lo, v.0.abs().max(v.1.abs()).powi(2))
    };
    let diag = |a: usize, b: usize, d: usize| s.mul(Iv::point(ic[(d, d)])).add(m.mul(sq(c[a]).add(sq(c[b]))));
    let off = |a: usize, b: usize| s.mul(Iv::point(ic[(a, b)])).add(m.mul(c[a].mul(c[b])).neg());
    [m, h[0], h[1], h[2], diag(1, 2, 0), off(0, 1), off(0, 2), diag(0, 2, 1), off(1, 2), diag(0, 1, 2)]
}

impl ParameterBox {
    /// An interval box `[lo, hi]` in the parameters Θ (layout of [`Model::parameters`],
    /// `10 (n + 1) + n` entries) that contains every point of Ψ (interval arithmetic on
    /// `h = m c`, `Ī = s I_c + m(|c|² 1 − c cᵀ)`; the payload carried into the last body's frame
    /// by the linear map of [`Inertia::expressed_in_parent`]; the armatures' own intervals last).
    pub fn theta_interval(&self, model: &Model) -> (Vec<f64>, Vec<f64>) {
        let n = self.bodies.len();
        let mut lo = vec![0.0; 10 * (n + 1) + n];
        let mut hi = vec![0.0; 10 * (n + 1) + n];
        for (i, j) in self.joints.iter().enumerate().take(n) {
            lo[10 * (n + 1) + i] = j.armature.0;
            hi[10 * (n + 1) + i] = j.armature.1;
        }
        for (i, b) in self.bodies.iter().enumerate() {
            for (p, iv) in
                body_interval(b.mass, &b.com_center, b.com_half, &b.inertia_com, b.inertia_scale).iter().enumerate()
            {
                lo[10 * i + p] = iv.0;
                hi[10 * i + p] = iv.1;
            }
        }
        if let Some(p) = &self.payload {
            let r2 = 0.4 * p.radius * p.radius;
            // Sphere: I_c = 2/5 m r² 1, so s·I_c with s = m: use scale = mass range, I = 2/5 r² 1.
            let ic = Mat3::identity() * r2;
            let tip = body_interval(p.mass, &p.com_center, p.com_half, &ic, p.mass);
            // Linear map tip frame → last body frame: columns from unit parameter vectors.
            let x = model.tip_transform();
            for out in 0..10 {
                let (mut l, mut h) = (0.0, 0.0);
                for (k, iv) in tip.iter().enumerate() {
                    let mut e = [0.0; 10];
                    e[k] = 1.0;
                    let a = Inertia::from_parameters(&e).expressed_in_parent(x).to_parameters()[out];
                    let (u, v) = (a * iv.0, a * iv.1);
                    l += u.min(v);
                    h += u.max(v);
                }
                lo[10 * n + out] = l;
                hi[10 * n + out] = h;
            }
        }
        (lo, hi)
    }
}
