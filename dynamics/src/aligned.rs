//! Joint frames aligned with the coordinate axes: the structure of almost every real arm's
//! description, used by ABA to change frames with a plane rotation and a signed permutation
//! instead of a dense 3×3 rotation.
//!
//! A revolute joint's transform is `ⁱX_λ(q) = X_J(q) X_T` with rotation `E = R_J(q) E_T`
//! ([`crate::Joint::transform`]). When the joint axis is a coordinate axis, `R_J(q) = Rot(a, q)ᵀ`
//! mixes only the two coordinates of its plane `(a, b)`:
//! `R_J[a][a] = R_J[b][b] = cos q`, `R_J[a][b] = sin q`, `R_J[b][a] = −sin q`. When the tree
//! rotation `E_T` is a signed permutation — each row `k` holds a single `±1`, `σ_k` at column
//! `π(k)`, as for the right-angle frames of the Panda, the UR5e and every planar arm — then
//! `(E_T y)_k = σ_k y_π(k)`, `(E_Tᵀ y)_π(k) = σ_k y_k` and `(E_Tᵀ Z E_T)[π(k)][π(l)] = σ_k σ_l Z[k][l]`:
//! changing a vector's frame costs 4 products instead of 9, and a 3×3 congruence 24 instead of 54.

use crate::model::coordinate_plane;
use crate::spatial::{Force, Mat3, Motion, Vec3, cross};

/// How far (absolute) an entry of a tree rotation may lie from 0 or ±1 to be taken as exactly
/// that: the rounding of a right-angle rotation given by a quaternion or by roll–pitch–yaw is a
/// few units of 10⁻¹⁶.
pub const SNAP_TOLERANCE: f64 = 1e-14;

/// `E` rounded to the signed permutation it lies within [`SNAP_TOLERANCE`] of, if it does.
pub fn snap_signed_permutation(e: &Mat3) -> Option<Mat3> {
    let mut out = Mat3::zeros();
    let (mut rows, mut cols) = ([0u8; 3], [0u8; 3]);
    for i in 0..3 {
        for j in 0..3 {
            let v = e[(i, j)];
            if v.abs() <= SNAP_TOLERANCE {
                continue;
            }
            if (v.abs() - 1.0).abs() > SNAP_TOLERANCE {
                return None;
            }
            out[(i, j)] = v.signum();
            rows[i] += 1;
            cols[j] += 1;
        }
    }
    (rows == [1; 3] && cols == [1; 3]).then_some(out)
}

/// `aligned_dispatch!(joint, Shape::f(args…))` calls `Shape::<A, B, K>::f(args…)` for the
/// joint's plane (an expression of type [`AlignedJoint`]); `aligned_dispatch!(joint, f(args…))`
/// calls the free function `f::<A, B, K>(args…)`.
macro_rules! aligned_dispatch {
    ($j:expr, Shape::$f:ident($($arg:expr),* $(,)?)) => {
        aligned_dispatch!(@match $j, |A, B, K| $crate::aligned::Shape::<A, B, K>::$f($($arg),*))
    };
    ($j:expr, $f:ident($($arg:expr),* $(,)?)) => {
        aligned_dispatch!(@match $j, |A, B, K| $f::<A, B, K>($($arg),*))
    };
    (@match $j:expr, |$a:ident, $b:ident, $k:ident| $call:expr) => {{
        let j: &$crate::aligned::AlignedJoint = &$j;
        match j.plane.0 {
            0 => { const $a: usize = 0; const $b: usize = 1; const $k: usize = 2; $call }
            1 => { const $a: usize = 1; const $b: usize = 2; const $k: usize = 0; $call }
            _ => { const $a: usize = 2; const $b: usize = 0; const $k: usize = 1; $call }
        }
    }};
}
pub(crate) use aligned_dispatch;

/// A revolute joint whose axis is a positive coordinate axis and whose tree rotation is a
/// signed permutation: `E = R_J(q) E_T` as in the module's doc.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AlignedJoint {
    /// The plane `(a, b)` that the joint's rotation turns (`e_a` towards `e_b`).
    pub plane: (usize, usize),
    /// The joint axis, the coordinate left out of the plane.
    pub axis: usize,
    /// `π`: row `k` of `E_T` has its `±1` at column `perm[k]`.
    pub perm: [usize; 3],
    /// `σ_k`, the sign of that entry.
    pub sign: [f64; 3],
    /// `π⁻¹`: column `j` of `E_T` has its `±1` at row `inv[j]`.
    pub inv: [usize; 3],
    /// `σ_π⁻¹(j)`, that entry's sign.
    pub inv_sign: [f64; 3],
}

impl AlignedJoint {
    /// The structure of a revolute joint with unit `axis` and tree rotation `e_t`, if it has it
    /// (`e_t` must be an exact signed permutation: see [`snap_signed_permutation`]).
    pub fn detect(axis: &Vec3, e_t: &Mat3) -> Option<AlignedJoint> {
        let plane = coordinate_plane(axis)?;
        let (mut perm, mut sign) = ([0usize; 3], [0.0; 3]);
        for k in 0..3 {
            let j = (0..3).find(|&j| e_t[(k, j)] != 0.0)?;
            if e_t[(k, j)].abs() != 1.0 || (0..3).any(|l| l != j && e_t[(k, l)] != 0.0) {
                return None;
            }
            perm[k] = j;
            sign[k] = e_t[(k, j)];
        }
        let (mut inv, mut inv_sign) = ([0usize; 3], [0.0; 3]);
        for k in 0..3 {
            inv[perm[k]] = k;
            inv_sign[perm[k]] = sign[k];
        }
        if inv_sign.contains(&0.0) {
            return None;
        }
        Some(AlignedJoint { plane, axis: 3 - plane.0 - plane.1, perm, sign, inv, inv_sign })
    }

    /// `E y = R_J (E_T y)` for `(sin q, cos q) = (s, c)`.
    #[inline]
    pub fn rotate(&self, s: f64, c: f64, y: &Vec3) -> Vec3 {
        aligned_dispatch!(self, Shape::rotate(self, s, c, y))
    }

    /// `Eᵀ y = E_Tᵀ (R_Jᵀ y)`.
    #[inline]
    pub fn rotate_back(&self, s: f64, c: f64, y: &Vec3) -> Vec3 {
        aligned_dispatch!(self, Shape::rotate_back(self, s, c, y))
    }

    /// `Eᵀ Y E = E_Tᵀ (R_Jᵀ Y R_J) E_T`.
    #[inline]
    pub fn congruence(&self, s: f64, c: f64, y: &Mat3) -> Mat3 {
        aligned_dispatch!(self, Shape::congruence(self, s, c, y))
    }

    /// `ⁱX_λ m`: `ω' = E ω`, `v' = E (v − r × ω)` ([`crate::Transform::apply_motion`]).
    #[inline]
    pub fn apply_motion(&self, s: f64, c: f64, r: &Vec3, m: &Motion) -> Motion {
        aligned_dispatch!(self, Shape::apply_motion(self, s, c, r, m))
    }

    /// `ⁱX_λᵀ f` (a force back to the parent): `f' = Eᵀ f`, `n' = Eᵀ n + r × f'`
    /// ([`crate::Transform::inverse_apply_force`]).
    #[inline]
    pub fn inverse_apply_force(&self, s: f64, c: f64, r: &Vec3, f: &Force) -> Force {
        aligned_dispatch!(self, Shape::inverse_apply_force(self, s, c, r, f))
    }
}

/// An [`AlignedJoint`]'s plane `(A, B)` and axis `K` at compile time, so that the plane
/// rotation's indices are constants; the permutation is read as gathers (loads at run-time
/// indices, stores at constant ones). With every index at run time the structured products
/// measured slower than the dense ones (Panda ABA 1.45–1.75 µs against 1.0 µs); with the
/// permutation at compile time too (18 shapes) as fast as this on the Panda but 5 % slower than
/// the dense ABA on the UR5e, whose joints use more shapes (more code).
#[derive(Debug)]
pub struct Shape<const A: usize, const B: usize, const K: usize>;

impl<const A: usize, const B: usize, const K: usize> Shape<A, B, K> {
    /// `E y = R_J (E_T y)`.
    #[inline(always)]
    pub fn rotate(j: &AlignedJoint, s: f64, c: f64, y: &Vec3) -> Vec3 {
        let mut t = Vec3::new(j.sign[0] * y[j.perm[0]], j.sign[1] * y[j.perm[1]], j.sign[2] * y[j.perm[2]]);
        let (ta, tb) = (t[A], t[B]);
        t[A] = c * ta + s * tb;
        t[B] = c * tb - s * ta;
        t
    }

    /// `Eᵀ y = E_Tᵀ (R_Jᵀ y)`.
    #[inline(always)]
    pub fn rotate_back(j: &AlignedJoint, s: f64, c: f64, y: &Vec3) -> Vec3 {
        let mut u = *y;
        u[A] = c * y[A] - s * y[B];
        u[B] = s * y[A] + c * y[B];
        Vec3::new(j.inv_sign[0] * u[j.inv[0]], j.inv_sign[1] * u[j.inv[1]], j.inv_sign[2] * u[j.inv[2]])
    }

    /// `Eᵀ Y E = E_Tᵀ (R_Jᵀ Y R_J) E_T`: `(E_Tᵀ Z E_T)[i][l] = σ_π⁻¹(i) σ_π⁻¹(l) Z[π⁻¹(i)][π⁻¹(l)]`.
    #[inline(always)]
    pub fn congruence(j: &AlignedJoint, s: f64, c: f64, y: &Mat3) -> Mat3 {
        // W = Y R_J: columns A, B mixed.
        let mut w = *y;
        for i in 0..3 {
            let (ya, yb) = (y[(i, A)], y[(i, B)]);
            w[(i, A)] = c * ya - s * yb;
            w[(i, B)] = s * ya + c * yb;
        }
        // Z = R_Jᵀ W: rows A, B mixed.
        let mut z = w;
        for l in 0..3 {
            let (wa, wb) = (w[(A, l)], w[(B, l)]);
            z[(A, l)] = c * wa - s * wb;
            z[(B, l)] = s * wa + c * wb;
        }
        let mut out = Mat3::zeros();
        for i in 0..3 {
            for l in 0..3 {
                out[(i, l)] = j.inv_sign[i] * j.inv_sign[l] * z[(j.inv[i], j.inv[l])];
            }
        }
        out
    }

    /// `m × (e_K x)`: a motion crossed with the joint's own motion `S x` (`S = e_K`, angular).
    #[inline(always)]
    pub fn cross_joint(m: &Motion, x: f64) -> Motion {
        let mut sx = Motion::zero();
        sx.ang[K] = x;
        m.cross_motion(&sx)
    }

    /// `ⁱX_λ m`.
    #[inline(always)]
    pub fn apply_motion(j: &AlignedJoint, s: f64, c: f64, r: &Vec3, m: &Motion) -> Motion {
        Motion { ang: Self::rotate(j, s, c, &m.ang), lin: Self::rotate(j, s, c, &(m.lin - cross(r, &m.ang))) }
    }

    /// `ⁱX_λᵀ f`.
    #[inline(always)]
    pub fn inverse_apply_force(j: &AlignedJoint, s: f64, c: f64, r: &Vec3, f: &Force) -> Force {
        let lin = Self::rotate_back(j, s, c, &f.lin);
        Force { ang: Self::rotate_back(j, s, c, &f.ang) + cross(r, &lin), lin }
    }
}

/// `k`-th state of a deterministic spread for `n` joints, `(q, q̇, third)` (the third a torque
/// or an acceleration): the states the aligned paths are checked on against the dense ones.
#[cfg(test)]
pub(crate) fn spread_state(n: usize, k: usize) -> (crate::JointVector, crate::JointVector, crate::JointVector) {
    let (mut q, mut qd, mut third) =
        (crate::JointVector::zeros(), crate::JointVector::zeros(), crate::JointVector::zeros());
    for i in 0..n {
        let x = (k * 7 + i * 3) as f64;
        q[i] = 3.0 * (0.37 * x).sin();
        qd[i] = 2.0 * (0.91 * x + 1.0).cos();
        third[i] = 5.0 * (1.3 * x + 2.0).sin();
    }
    (q, qd, third)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Joint, JointDynamics, JointKind, JointLimits};
    use crate::spatial::{SpatialInertia, Transform, rpy, tests::body};
    use std::f64::consts::FRAC_PI_2;

    fn joint(axis: Vec3, rot: Mat3) -> Joint {
        Joint {
            name: "j".into(),
            link: "l".into(),
            kind: JointKind::Revolute,
            axis,
            origin: Transform { rot, trans: Vec3::new(0.1, -0.2, 0.3) },
            limits: JointLimits::default(),
            dynamics: JointDynamics::default(),
        }
    }

    #[test]
    fn right_angle_rotations_snap_and_others_do_not() {
        let e = rpy(FRAC_PI_2, 0.0, -FRAC_PI_2);
        assert!(e.iter().any(|v| v.abs() > 0.0 && v.abs() < 1e-15), "the rounding is there to snap");
        let p = snap_signed_permutation(&e).expect("a right-angle rotation snaps");
        assert!((p - e).abs().max() < 1e-15);
        assert!(p.iter().all(|v| *v == 0.0 || v.abs() == 1.0));
        assert_eq!(snap_signed_permutation(&rpy(0.3, 0.0, 0.0)), None);
        assert_eq!(snap_signed_permutation(&rpy(FRAC_PI_2 + 1e-9, 0.0, 0.0)), None);
        // Two ±1 in a row is no permutation.
        assert_eq!(snap_signed_permutation(&Mat3::new(1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)), None);
    }

    /// Every structured operation equals the dense one of the joint's own transform, for every
    /// coordinate axis and a handful of signed permutations.
    #[test]
    fn the_structured_transform_equals_the_dense_one() {
        let rots = [
            Mat3::identity(),
            snap_signed_permutation(&rpy(FRAC_PI_2, 0.0, 0.0)).unwrap(),
            snap_signed_permutation(&rpy(-FRAC_PI_2, 0.0, FRAC_PI_2)).unwrap(),
            snap_signed_permutation(&rpy(0.0, FRAC_PI_2, std::f64::consts::PI)).unwrap(),
        ];
        let m = Motion::new(Vec3::new(1.0, 2.0, -0.5), Vec3::new(-0.3, 0.7, 0.2));
        let f = Force::new(Vec3::new(0.4, -1.0, 2.0), Vec3::new(3.0, 0.5, -0.1));
        let ia = SpatialInertia::from_rigid(&body())
            .downdate(&Force::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(-0.2, 0.1, 0.05)), 3.0);
        let mut seen = 0;
        for axis in [Vec3::x(), Vec3::y(), Vec3::z()] {
            for rot in rots {
                let j = joint(axis, rot);
                let aj = AlignedJoint::detect(&j.axis, &j.origin.rot).expect("aligned");
                for q in [0.0, 0.7, -2.4] {
                    let x = j.transform(q);
                    let (s, c) = crate::trig::sin_cos(q);
                    let r = &j.origin.trans;
                    let tol = 1e-14;
                    assert!((aj.apply_motion(s, c, r, &m) - x.apply_motion(&m)).to_vector6().norm() < tol);
                    assert!(
                        (aj.inverse_apply_force(s, c, r, &f) - x.inverse_apply_force(&f)).to_vector6().norm() < tol
                    );
                    for y in [ia.a, ia.b, ia.c] {
                        assert!((aj.congruence(s, c, &y) - x.rot.transpose() * y * x.rot).norm() < tol);
                    }
                    seen += 1;
                }
            }
        }
        assert_eq!(seen, 36);
        // A joint about a skew axis, or with a general tree rotation, has no such structure.
        assert_eq!(AlignedJoint::detect(&Vec3::new(0.6, 0.8, 0.0), &Mat3::identity()), None);
        assert_eq!(AlignedJoint::detect(&Vec3::z(), &rpy(0.3, 0.0, 0.0)), None);
        assert_eq!(AlignedJoint::detect(&-Vec3::z(), &Mat3::identity()), None);
    }
}
