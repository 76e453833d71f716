//! Spatial (6-D) vector algebra in Plücker coordinates, after Featherstone,
//! *Rigid Body Dynamics Algorithms* (2008), ch. 2.
//!
//! Motion vectors are `(ω, v)` (angular first, linear velocity of the point at the frame
//! origin); force vectors are `(n, f)` (moment about the frame origin first). Everything is
//! fixed-size and `Copy`: nothing here allocates.

use core::ops::{Add, AddAssign, Mul, Neg, Sub};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// 3-vector of `f64`.
pub type Vec3 = Vector3<f64>;
/// 3×3 matrix of `f64`.
pub type Mat3 = Matrix3<f64>;

/// The skew matrix `[a]×` with `[a]× b = a × b`.
#[inline]
pub fn skew(a: &Vec3) -> Mat3 {
    Mat3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// Rotation about the unit axis `a` by `θ` (Rodrigues): `R = I cosθ + sinθ [a]× + (1−cosθ) a aᵀ`.
#[inline]
pub fn axis_angle(a: &Vec3, theta: f64) -> Mat3 {
    let (s, c) = crate::trig::sin_cos(theta);
    let t = 1.0 - c;
    let (x, y, z) = (a.x, a.y, a.z);
    Mat3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// URDF roll-pitch-yaw: `R = Rz(yaw) Ry(pitch) Rx(roll)` (fixed-axis x, y, z).
pub fn rpy(roll: f64, pitch: f64, yaw: f64) -> Mat3 {
    axis_angle(&Vec3::z(), yaw) * axis_angle(&Vec3::y(), pitch) * axis_angle(&Vec3::x(), roll)
}

/// `E v`, written out (nalgebra's generic 3×3 products do not unroll as well).
#[inline(always)]
pub fn mul_mv(e: &Mat3, v: &Vec3) -> Vec3 {
    Vec3::new(
        e[(0, 0)] * v.x + e[(0, 1)] * v.y + e[(0, 2)] * v.z,
        e[(1, 0)] * v.x + e[(1, 1)] * v.y + e[(1, 2)] * v.z,
        e[(2, 0)] * v.x + e[(2, 1)] * v.y + e[(2, 2)] * v.z,
    )
}

/// `Eᵀ v`, written out.
#[inline(always)]
pub fn mul_mtv(e: &Mat3, v: &Vec3) -> Vec3 {
    Vec3::new(
        e[(0, 0)] * v.x + e[(1, 0)] * v.y + e[(2, 0)] * v.z,
        e[(0, 1)] * v.x + e[(1, 1)] * v.y + e[(2, 1)] * v.z,
        e[(0, 2)] * v.x + e[(1, 2)] * v.y + e[(2, 2)] * v.z,
    )
}

/// `A B`, written out.
#[inline(always)]
pub fn mul_mm(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut m = Mat3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            m[(i, j)] = a[(i, 0)] * b[(0, j)] + a[(i, 1)] * b[(1, j)] + a[(i, 2)] * b[(2, j)];
        }
    }
    m
}

/// `a × b`, written out.
#[inline(always)]
pub fn cross(a: &Vec3, b: &Vec3) -> Vec3 {
    Vec3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// A spatial motion vector `(ω, v)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    /// Angular part ω.
    pub ang: Vec3,
    /// Linear part v (velocity of the body point at the frame origin).
    pub lin: Vec3,
}

/// A spatial force vector `(n, f)`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    /// Moment about the frame origin.
    pub ang: Vec3,
    /// Linear force.
    pub lin: Vec3,
}

macro_rules! vector_ops {
    ($t:ident) => {
        impl $t {
            /// The zero vector.
            #[inline]
            pub fn zero() -> Self {
                Self { ang: Vec3::zeros(), lin: Vec3::zeros() }
            }
            /// From angular and linear parts.
            #[inline]
            pub fn new(ang: Vec3, lin: Vec3) -> Self {
                Self { ang, lin }
            }
            /// As a 6-vector `[ang; lin]`.
            #[inline]
            pub fn to_vector6(&self) -> Vector6<f64> {
                Vector6::new(self.ang.x, self.ang.y, self.ang.z, self.lin.x, self.lin.y, self.lin.z)
            }
            /// From a 6-vector `[ang; lin]`.
            #[inline]
            pub fn from_vector6(v: &Vector6<f64>) -> Self {
                Self { ang: Vec3::new(v[0], v[1], v[2]), lin: Vec3::new(v[3], v[4], v[5]) }
            }
        }
        impl Add for $t {
            type Output = $t;
            #[inline]
            fn add(self, o: $t) -> $t {
                $t { ang: self.ang + o.ang, lin: self.lin + o.lin }
            }
        }
        impl Sub for $t {
            type Output = $t;
            #[inline]
            fn sub(self, o: $t) -> $t {
                $t { ang: self.ang - o.ang, lin: self.lin - o.lin }
            }
        }
        impl Neg for $t {
            type Output = $t;
            #[inline]
            fn neg(self) -> $t {
                $t { ang: -self.ang, lin: -self.lin }
            }
        }
        impl AddAssign for $t {
            #[inline]
            fn add_assign(&mut self, o: $t) {
                self.ang += o.ang;
                self.lin += o.lin;
            }
        }
        impl Mul<f64> for $t {
            type Output = $t;
            #[inline]
            fn mul(self, s: f64) -> $t {
                $t { ang: self.ang * s, lin: self.lin * s }
            }
        }
    };
}
vector_ops!(Motion);
vector_ops!(Force);

impl Motion {
    /// Motion cross product `self × m = (ω×ω', ω×v' + v×ω')`.
    #[inline]
    pub fn cross_motion(&self, m: &Motion) -> Motion {
        Motion { ang: cross(&self.ang, &m.ang), lin: cross(&self.ang, &m.lin) + cross(&self.lin, &m.ang) }
    }
    /// Force cross product `self ×* f = (ω×n + v×f, ω×f)`.
    #[inline]
    pub fn cross_force(&self, f: &Force) -> Force {
        Force { ang: cross(&self.ang, &f.ang) + cross(&self.lin, &f.lin), lin: cross(&self.ang, &f.lin) }
    }
    /// The power pairing `mᵀ f`.
    #[inline]
    pub fn dot(&self, f: &Force) -> f64 {
        self.ang.dot(&f.ang) + self.lin.dot(&f.lin)
    }
    /// The 6×6 matrix of `self ×*` acting on force vectors.
    pub fn cross_force_matrix(&self) -> Matrix6<f64> {
        let w = skew(&self.ang);
        let v = skew(&self.lin);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&w);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&v);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&w);
        m
    }
}

impl Force {
    /// The 6×6 matrix of `f ×̄*`, defined by `(f ×̄*) u = u ×* f` for motion vectors `u`.
    pub fn cross_bar_matrix(&self) -> Matrix6<f64> {
        let n = -skew(&self.ang);
        let f = -skew(&self.lin);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&n);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&f);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&f);
        m
    }
}

/// A Plücker coordinate transform `ᴮX_A` from frame A to frame B: `rot = E` turns A coordinates
/// into B coordinates and `trans = r` is B's origin expressed in A.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    /// `E`, the rotation taking A coordinates to B coordinates (`Rᵀ` of B's pose in A).
    pub rot: Mat3,
    /// `r`, the origin of B in A coordinates.
    pub trans: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::identity()
    }
}

impl Transform {
    /// The identity transform.
    #[inline]
    pub fn identity() -> Self {
        Self { rot: Mat3::identity(), trans: Vec3::zeros() }
    }
    /// The transform into a child frame whose pose in the parent is (`rotation`, `position`):
    /// `E = Rᵀ`, `r = p`.
    #[inline]
    pub fn from_pose(rotation: &Mat3, position: &Vec3) -> Self {
        Self { rot: rotation.transpose(), trans: *position }
    }
    /// The pose (rotation, position) of B in A.
    #[inline]
    pub fn pose(&self) -> (Mat3, Vec3) {
        (self.rot.transpose(), self.trans)
    }
    /// `ᴮX_A m`: `ω_B = E ω`, `v_B = E (v − r × ω)`.
    #[inline]
    pub fn apply_motion(&self, m: &Motion) -> Motion {
        Motion { ang: mul_mv(&self.rot, &m.ang), lin: mul_mv(&self.rot, &(m.lin - cross(&self.trans, &m.ang))) }
    }
    /// `ᴬX_B m` (the inverse): `ω_A = Eᵀ ω`, `v_A = Eᵀ v + r × ω_A`.
    #[inline]
    pub fn inverse_apply_motion(&self, m: &Motion) -> Motion {
        let ang = mul_mtv(&self.rot, &m.ang);
        Motion { ang, lin: mul_mtv(&self.rot, &m.lin) + cross(&self.trans, &ang) }
    }
    /// `ᴮX*_A f`: `n_B = E (n − r × f)`, `f_B = E f`.
    #[inline]
    pub fn apply_force(&self, f: &Force) -> Force {
        Force { ang: mul_mv(&self.rot, &(f.ang - cross(&self.trans, &f.lin))), lin: mul_mv(&self.rot, &f.lin) }
    }
    /// `ᴬX*_B f = (ᴮX_A)ᵀ f` (forces back to the parent): `f_A = Eᵀ f`, `n_A = Eᵀ n + r × f_A`.
    #[inline]
    pub fn inverse_apply_force(&self, f: &Force) -> Force {
        let lin = mul_mtv(&self.rot, &f.lin);
        Force { ang: mul_mtv(&self.rot, &f.ang) + cross(&self.trans, &lin), lin }
    }
    /// Composition `ᶜX_A = ᶜX_B ᴮX_A` (`self` is `ᶜX_B`, `a_to_b` is `ᴮX_A`).
    #[inline]
    pub fn compose(&self, a_to_b: &Transform) -> Transform {
        Transform { rot: mul_mm(&self.rot, &a_to_b.rot), trans: a_to_b.trans + mul_mtv(&a_to_b.rot, &self.trans) }
    }
    /// The inverse transform `ᴬX_B`.
    #[inline]
    pub fn inverse(&self) -> Transform {
        Transform { rot: self.rot.transpose(), trans: -(self.rot * self.trans) }
    }
    /// The 6×6 motion-transform matrix `[[E, 0], [−E[r]×, E]]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.rot);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.rot);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-(self.rot * skew(&self.trans))));
        m
    }
}

/// A rigid-body spatial inertia in a frame, by its 10 standard parameters: mass `m`, first
/// moment `h = m c` and rotational inertia `Ī` about the frame origin.
/// `I (ω, v) = (Ī ω + h × v, m v − h × ω)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    /// Mass (kg).
    pub mass: f64,
    /// First moment of mass `h = m c` (kg·m).
    pub h: Vec3,
    /// Rotational inertia about the frame origin (kg·m²), symmetric.
    pub ibar: Mat3,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::zero()
    }
}

impl Inertia {
    /// No mass.
    pub fn zero() -> Self {
        Self { mass: 0.0, h: Vec3::zeros(), ibar: Mat3::zeros() }
    }
    /// From mass, centre of mass `c` and inertia `I_c` about the centre of mass (parallel axis):
    /// `Ī = I_c + m ([c]×)([c]×)ᵀ`.
    pub fn from_com(mass: f64, com: &Vec3, i_com: &Mat3) -> Self {
        let cx = skew(com);
        Self { mass, h: com * mass, ibar: i_com + (cx * cx.transpose()) * mass }
    }
    /// The centre of mass `c = h / m` (zero for a massless body).
    pub fn com(&self) -> Vec3 {
        if self.mass > 0.0 { self.h / self.mass } else { Vec3::zeros() }
    }
    /// The rotational inertia about the centre of mass, `I_c = Ī − m [c]× [c]×ᵀ`.
    pub fn inertia_about_com(&self) -> Mat3 {
        let cx = skew(&self.com());
        self.ibar - (cx * cx.transpose()) * self.mass
    }
    /// `I m`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            ang: mul_mv(&self.ibar, &m.ang) + cross(&self.h, &m.lin),
            lin: m.lin * self.mass - cross(&self.h, &m.ang),
        }
    }
    /// The inertia of a body given in frame B, expressed in frame A, where `x = ᴮX_A`:
    /// `h_A = Eᵀh + m r`, `Ī_A = EᵀĪE − [r]×[Eᵀh]× − [h_A]×[r]×`.
    #[inline]
    pub fn expressed_in_parent(&self, x: &Transform) -> Inertia {
        // With [a]×[b]× = b aᵀ − (a·b) 1:  −[r]×[y]× − [h_A]×[r]× = (r·y + h_A·r) 1 − y rᵀ − r h_Aᵀ.
        let e = &x.rot;
        let r = &x.trans;
        let y = mul_mtv(e, &self.h);
        let h_a = y + r * self.mass;
        let t = mul_mm(&self.ibar, e);
        let d = r.dot(&y) + h_a.dot(r);
        let mut ibar = Mat3::zeros();
        for i in 0..3 {
            for j in i..3 {
                let v =
                    e[(0, i)] * t[(0, j)] + e[(1, i)] * t[(1, j)] + e[(2, i)] * t[(2, j)] - y[i] * r[j] - r[i] * h_a[j];
                ibar[(i, j)] = v;
                ibar[(j, i)] = v;
            }
        }
        ibar[(0, 0)] += d;
        ibar[(1, 1)] += d;
        ibar[(2, 2)] += d;
        Inertia { mass: self.mass, h: h_a, ibar }
    }
    /// The 6×6 matrix `[[Ī, [h]×], [[h]×ᵀ, m 1]]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let hx = skew(&self.h);
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.ibar);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&hx);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&hx.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Mat3::identity() * self.mass));
        m
    }
    /// The standard parameter vector `[m, hx, hy, hz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]` (Ī about
    /// the frame origin).
    pub fn to_parameters(&self) -> [f64; 10] {
        let i = &self.ibar;
        [self.mass, self.h.x, self.h.y, self.h.z, i[(0, 0)], i[(0, 1)], i[(0, 2)], i[(1, 1)], i[(1, 2)], i[(2, 2)]]
    }
    /// Inverse of [`Inertia::to_parameters`].
    pub fn from_parameters(p: &[f64; 10]) -> Inertia {
        Inertia {
            mass: p[0],
            h: Vec3::new(p[1], p[2], p[3]),
            ibar: Mat3::new(p[4], p[5], p[6], p[5], p[7], p[8], p[6], p[8], p[9]),
        }
    }
    /// Physical consistency: `m > 0` (or a massless body when `allow_massless`), finite, and the
    /// principal moments of `I_c` non-negative and obeying the triangle inequality
    /// (`I1 + I2 ≥ I3` for every ordering). Returns a description of the violation.
    pub fn check_physical(&self, allow_massless: bool) -> Result<(), String> {
        let p = self.to_parameters();
        if p.iter().any(|v| !v.is_finite()) {
            return Err("inertial parameters must be finite numbers".into());
        }
        if self.mass < 0.0 || (self.mass == 0.0 && !allow_massless) {
            return Err(format!("mass must be > 0 kg, got {}", self.mass));
        }
        if self.mass == 0.0 {
            if self.h.norm() > 0.0 || self.ibar.norm() > 0.0 {
                return Err("a massless body must have zero first moment and zero inertia".into());
            }
            return Ok(());
        }
        let ic = self.inertia_about_com();
        if (ic - ic.transpose()).norm() > 1e-9 * (1.0 + ic.norm()) {
            return Err("inertia tensor must be symmetric".into());
        }
        let ev = ic.symmetric_eigenvalues();
        let tol = 1e-12 * (1.0 + ic.norm());
        let (a, b, c) = (ev[0], ev[1], ev[2]);
        if a < -tol || b < -tol || c < -tol {
            return Err(format!(
                "inertia about the centre of mass must be positive semi-definite, principal moments are {a:.6e}, {b:.6e}, {c:.6e} kg·m²"
            ));
        }
        if a + b < c - tol || a + c < b - tol || b + c < a - tol {
            return Err(format!(
                "principal moments {a:.6e}, {b:.6e}, {c:.6e} kg·m² violate the triangle inequality (each must be ≤ the sum of the other two)"
            ));
        }
        Ok(())
    }
}

impl Add for Inertia {
    type Output = Inertia;
    fn add(self, o: Inertia) -> Inertia {
        Inertia { mass: self.mass + o.mass, h: self.h + o.h, ibar: self.ibar + o.ibar }
    }
}

impl AddAssign for Inertia {
    #[inline]
    fn add_assign(&mut self, o: Inertia) {
        self.mass += o.mass;
        self.h += o.h;
        self.ibar += o.ibar;
    }
}

/// `[a]× M`, written out: column `j` is `a × M_·j`.
#[inline(always)]
pub fn skew_mul(a: &Vec3, m: &Mat3) -> Mat3 {
    let mut out = Mat3::zeros();
    for j in 0..3 {
        let (x, y, z) = (m[(0, j)], m[(1, j)], m[(2, j)]);
        out[(0, j)] = a.y * z - a.z * y;
        out[(1, j)] = a.z * x - a.x * z;
        out[(2, j)] = a.x * y - a.y * x;
    }
    out
}

/// `M [a]×`, written out: row `i` is `M_i· × a`.
#[inline(always)]
fn mul_skew(m: &Mat3, a: &Vec3) -> Mat3 {
    let mut out = Mat3::zeros();
    for i in 0..3 {
        let (x, y, z) = (m[(i, 0)], m[(i, 1)], m[(i, 2)]);
        out[(i, 0)] = y * a.z - z * a.y;
        out[(i, 1)] = z * a.x - x * a.z;
        out[(i, 2)] = x * a.y - y * a.x;
    }
    out
}

/// `Eᵀ A E`, written out.
#[inline(always)]
fn congruence(e: &Mat3, a: &Mat3) -> Mat3 {
    let t = mul_mm(a, e);
    let mut out = Mat3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            out[(i, j)] = e[(0, i)] * t[(0, j)] + e[(1, i)] * t[(1, j)] + e[(2, i)] * t[(2, j)];
        }
    }
    out
}

/// A symmetric spatial inertia in block form, `Iᴬ = [[A, B], [Bᵀ, C]]` (`A`, `C` symmetric),
/// acting on motion vectors: `Iᴬ (ω, v) = (A ω + B v, Bᵀ ω + C v)`. The articulated-body
/// inertias of ABA are of this form; a rigid body's is `A = Ī`, `B = [h]×`, `C = m 1`.
/// Kept in 3×3 blocks so that the change of frame costs three congruences and three skew
/// products instead of two dense 6×6 products.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpatialInertia {
    /// The angular–angular block `A`.
    pub a: Mat3,
    /// The angular–linear block `B`.
    pub b: Mat3,
    /// The linear–linear block `C`.
    pub c: Mat3,
}

impl SpatialInertia {
    /// The zero matrix.
    pub const ZERO: SpatialInertia = SpatialInertia {
        a: Mat3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        b: Mat3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        c: Mat3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// A rigid body's: `A = Ī`, `B = [h]×`, `C = m 1`.
    #[inline]
    pub fn from_rigid(i: &Inertia) -> SpatialInertia {
        SpatialInertia { a: i.ibar, b: skew(&i.h), c: Mat3::from_diagonal_element(i.mass) }
    }

    /// `Iᴬ m = (A ω + B v, Bᵀ ω + C v)`.
    #[inline]
    pub fn apply(&self, m: &Motion) -> Force {
        Force {
            ang: mul_mv(&self.a, &m.ang) + mul_mv(&self.b, &m.lin),
            lin: mul_mtv(&self.b, &m.ang) + mul_mv(&self.c, &m.lin),
        }
    }

    /// The rank-one downdate `Iᴬ − U Uᵀ / d` (ABA's `Iᵃ = Iᴬ − U D⁻¹ Uᵀ`), `U = (n, f)`:
    /// `A − n nᵀ/d`, `B − n fᵀ/d`, `C − f fᵀ/d`.
    #[inline]
    pub fn downdate(&self, u: &Force, d: f64) -> SpatialInertia {
        self.downdate_by_reciprocal(u, 1.0 / d)
    }

    /// [`Self::downdate`] given `1/d`: `A − n nᵀ/d`, `B − n fᵀ/d`, `C − f fᵀ/d` with one
    /// division for all (ABA's aligned path forms `1/D_i` once for its three uses).
    #[inline]
    pub fn downdate_by_reciprocal(&self, u: &Force, d_inv: f64) -> SpatialInertia {
        let (n, f) = (&u.ang, &u.lin);
        let (ns, fs) = (n * d_inv, f * d_inv);
        let mut out = *self;
        for j in 0..3 {
            for i in 0..3 {
                out.a[(i, j)] -= n[i] * ns[j];
                out.b[(i, j)] -= n[i] * fs[j];
                out.c[(i, j)] -= f[i] * fs[j];
            }
        }
        out
    }

    /// The inertia expressed in the parent frame, `Xᵀ Iᴬ X` with `X = ᴮX_A = [[E, 0], [−E[r]×, E]]`:
    /// with `A' = EᵀAE`, `B' = EᵀBE`, `C' = EᵀCE`,
    /// `B'' = B' + [r]× C'`, `A'' = A' + [r]× B'ᵀ − B'' [r]×`, `C'' = C'`
    /// (`X = diag(E, E) [[1, 0], [−[r]×, 1]]`, and `[r]×ᵀ = −[r]×`).
    #[inline]
    pub fn expressed_in_parent(&self, x: &Transform) -> SpatialInertia {
        let e = &x.rot;
        self.expressed_in_parent_with(&x.trans, |y| congruence(e, y))
    }

    /// [`Self::expressed_in_parent`] with the rotation's congruence `Y ↦ EᵀYE` given as a
    /// function (a structured rotation, [`crate::aligned::AlignedJoint::congruence`]).
    #[inline(always)]
    pub fn expressed_in_parent_with(&self, r: &Vec3, congruence: impl Fn(&Mat3) -> Mat3) -> SpatialInertia {
        let a1 = congruence(&self.a);
        let b1 = congruence(&self.b);
        let c1 = congruence(&self.c);
        let b2 = b1 + skew_mul(r, &c1);
        let a2 = a1 + skew_mul(r, &b1.transpose()) - mul_skew(&b2, r);
        SpatialInertia { a: a2, b: b2, c: c1 }
    }

    /// The 6×6 matrix `[[A, B], [Bᵀ, C]]`.
    pub fn to_matrix(&self) -> Matrix6<f64> {
        let mut m = Matrix6::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.a);
        m.fixed_view_mut::<3, 3>(0, 3).copy_from(&self.b);
        m.fixed_view_mut::<3, 3>(3, 0).copy_from(&self.b.transpose());
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.c);
        m
    }
}

impl AddAssign for SpatialInertia {
    #[inline]
    fn add_assign(&mut self, o: SpatialInertia) {
        self.a += o.a;
        self.b += o.b;
        self.c += o.c;
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    fn x() -> Transform {
        Transform::from_pose(&rpy(0.3, -0.2, 1.1), &Vec3::new(0.1, -0.4, 0.25))
    }

    /// A body with an off-origin centre of mass and a full inertia tensor.
    pub(crate) fn body() -> Inertia {
        Inertia::from_com(
            2.5,
            &Vec3::new(0.1, 0.05, -0.2),
            &Mat3::new(0.3, 0.01, 0.0, 0.01, 0.2, 0.02, 0.0, 0.02, 0.25),
        )
    }

    #[test]
    fn transforms_match_their_matrices() {
        let x = x();
        let m = Motion::new(Vec3::new(1.0, 2.0, -0.5), Vec3::new(-0.3, 0.7, 0.2));
        let xm = x.to_matrix() * m.to_vector6();
        assert!((x.apply_motion(&m).to_vector6() - xm).norm() < 1e-12);
        let back = x.inverse_apply_motion(&x.apply_motion(&m));
        assert!((back - m).to_vector6().norm() < 1e-12);
        // Force transform is X^{-T}; the pairing is invariant.
        let f = Force::new(Vec3::new(0.4, -1.0, 2.0), Vec3::new(3.0, 0.5, -0.1));
        let fb = x.apply_force(&f);
        assert!((x.apply_motion(&m).dot(&fb) - m.dot(&f)).abs() < 1e-12);
        assert!((x.inverse_apply_force(&fb) - f).to_vector6().norm() < 1e-12);
        let y = Transform::from_pose(&rpy(-1.0, 0.5, 0.2), &Vec3::new(-0.2, 0.3, 0.9));
        let c = y.compose(&x);
        assert!((c.to_matrix() - y.to_matrix() * x.to_matrix()).norm() < 1e-12);
        assert!((x.inverse().to_matrix() * x.to_matrix() - Matrix6::identity()).norm() < 1e-12);
    }

    #[test]
    fn inertia_change_of_frame_is_a_congruence() {
        let x = x();
        let i = body();
        let ia = i.expressed_in_parent(&x);
        let xm = x.to_matrix();
        let expect = xm.transpose() * i.to_matrix() * xm;
        assert!((ia.to_matrix() - expect).norm() < 1e-12);
        let m = Motion::new(Vec3::new(1.0, 2.0, -0.5), Vec3::new(-0.3, 0.7, 0.2));
        assert!((i.apply(&m).to_vector6() - i.to_matrix() * m.to_vector6()).norm() < 1e-12);
        assert!((Inertia::from_parameters(&i.to_parameters()).to_matrix() - i.to_matrix()).norm() < 1e-15);
    }

    #[test]
    fn the_block_spatial_inertia_matches_its_6x6_matrix() {
        let x = x();
        let i = body();
        let si = SpatialInertia::from_rigid(&i);
        assert!((si.to_matrix() - i.to_matrix()).norm() < 1e-15);
        let u = Force::new(Vec3::new(0.4, -1.0, 2.0), Vec3::new(3.0, 0.5, -0.1));
        let ia = si.downdate(&u, 7.0);
        let dense = i.to_matrix() - u.to_vector6() * u.to_vector6().transpose() / 7.0;
        assert!((ia.to_matrix() - dense).norm() < 1e-14);
        let m = Motion::new(Vec3::new(1.0, 2.0, -0.5), Vec3::new(-0.3, 0.7, 0.2));
        assert!((ia.apply(&m).to_vector6() - dense * m.to_vector6()).norm() < 1e-13);
        let xm = x.to_matrix();
        let expect = xm.transpose() * dense * xm;
        assert!((ia.expressed_in_parent(&x).to_matrix() - expect).norm() < 1e-12 * expect.norm());
        // A rigid body's agrees with the rigid change of frame.
        assert!((si.expressed_in_parent(&x).to_matrix() - i.expressed_in_parent(&x).to_matrix()).norm() < 1e-12);
    }

    #[test]
    fn cross_operator_matrices() {
        let v = Motion::new(Vec3::new(0.2, -1.0, 0.4), Vec3::new(1.5, 0.1, -0.7));
        let f = Force::new(Vec3::new(0.4, -1.0, 2.0), Vec3::new(3.0, 0.5, -0.1));
        let u = Motion::new(Vec3::new(-0.6, 0.3, 0.9), Vec3::new(0.2, 0.8, -0.4));
        assert!((v.cross_force_matrix() * f.to_vector6() - v.cross_force(&f).to_vector6()).norm() < 1e-12);
        assert!((f.cross_bar_matrix() * u.to_vector6() - u.cross_force(&f).to_vector6()).norm() < 1e-12);
    }

    #[test]
    fn physical_consistency() {
        let good = Inertia::from_com(1.0, &Vec3::zeros(), &Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 1.5)));
        assert!(good.check_physical(false).is_ok());
        let bad = Inertia::from_com(1.0, &Vec3::zeros(), &Mat3::from_diagonal(&Vec3::new(1.0, 1.0, 2.5)));
        assert!(bad.check_physical(false).unwrap_err().contains("triangle"));
        let neg = Inertia::from_com(-1.0, &Vec3::zeros(), &Mat3::identity());
        assert!(neg.check_physical(false).unwrap_err().contains("mass"));
    }
}
