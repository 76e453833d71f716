#![allow(dead_code)]
//! Shared helpers: random chains (as `dynamics/tests/properties.rs` builds them), the f64
//! reference values from `dynamics`, a small deterministic generator.
use nalgebra::DMatrix;
use rmc_dynamics::spatial::rpy;
use rmc_dynamics::*;
use rmc_enclosure::Interval;

/// A deterministic generator.
pub struct Rng(pub u64);
impl Rng {
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }
    pub fn vec(&mut self, n: usize, a: f64, b: f64) -> Vec<f64> {
        (0..n).map(|_| self.range(a, b)).collect()
    }
    /// A point of the box: a corner coordinate with probability 0.3, else uniform.
    pub fn in_box(&mut self, b: &[Interval]) -> Vec<f64> {
        b.iter()
            .map(|x| {
                let u = self.unit();
                if u < 0.15 {
                    x.lo()
                } else if u < 0.3 {
                    x.hi()
                } else {
                    self.range(x.lo(), x.hi())
                }
            })
            .collect()
    }
}

/// A random chain of `n` joints: revolute or prismatic, coordinate or arbitrary axes.
pub fn random_chain(rng: &mut Rng, n: usize) -> Model {
    let segments: Vec<Segment> = (0..n)
        .map(|i| {
            let axis_kind = (rng.unit() * 5.0) as usize;
            let mut a = match axis_kind {
                0 => Vec3::x(),
                1 => Vec3::y(),
                2 => Vec3::z(),
                _ => Vec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0)),
            };
            if a.norm() < 0.1 {
                a = Vec3::z();
            }
            let mass = rng.range(0.1, 5.0);
            let (x, y, z) = (rng.range(0.01, 0.5), rng.range(0.01, 0.5), rng.range(0.01, 0.5));
            let d = Mat3::from_diagonal(&Vec3::new(y * y + z * z, x * x + z * z, x * x + y * y)) * (mass / 12.0);
            let r = rpy(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let com = Vec3::new(rng.range(-0.3, 0.3), rng.range(-0.3, 0.3), rng.range(-0.3, 0.3));
            let origin = Transform::from_pose(
                &rpy(rng.range(-3.2, 3.2), rng.range(-3.2, 3.2), rng.range(-3.2, 3.2)),
                &Vec3::new(rng.range(-0.5, 0.5), rng.range(-0.5, 0.5), rng.range(-0.5, 0.5)),
            );
            let prismatic = rng.unit() < 0.3;
            Segment {
                joint: format!("j{i}"),
                kind: if prismatic { SegmentJoint::Prismatic(a) } else { SegmentJoint::Revolute(a) },
                origin,
                link: format!("l{i}"),
                inertia: Inertia::from_com(mass, &com, &(r * d * r.transpose())),
                limits: JointLimits::default(),
                // Half the chains carry rotor inertia: M gains diag(a), the enclosures must too.
                dynamics: rmc_dynamics::JointDynamics {
                    armature: if rng.unit() < 0.5 { rng.range(0.0, 0.3) } else { 0.0 },
                    ..Default::default()
                },
            }
        })
        .collect();
    Model::from_segments("random", "base", &segments, Vec3::new(0.3, -1.0, -9.81)).unwrap()
}

/// The built-in models and `count` random chains of 1..=8 joints.
pub fn models(rng: &mut Rng, count: usize) -> Vec<Model> {
    let mut v: Vec<Model> = BUILTIN_NAMES.iter().map(|n| builtin(n).unwrap()).collect();
    for i in 0..count {
        let n = 1 + i % 8;
        v.push(random_chain(rng, n));
    }
    v
}

pub fn dm(n: usize, m: &JointMatrix) -> DMatrix<f64> {
    DMatrix::from_fn(n, n, |i, j| m[(i, j)])
}

pub fn unit(n: usize, k: usize) -> JointVector {
    let mut e = JointVector::zeros();
    if k < n {
        e[k] = 1.0;
    }
    e
}

/// `M`, `C_k` (k = 0..n), `G` from `dynamics` at a point.
pub fn reference(model: &Model, q: &[f64]) -> (DMatrix<f64>, Vec<DMatrix<f64>>, Vec<f64>) {
    let n = model.dof();
    let mut ws = Workspace::new();
    let qv = joint_vector(q);
    let mut m = JointMatrix::zeros();
    crba(model, &mut ws, &qv, &mut m);
    let ck = (0..n)
        .map(|k| {
            let mut c = JointMatrix::zeros();
            coriolis_matrix(model, &mut ws, &qv, &unit(n, k), &mut c);
            dm(n, &c)
        })
        .collect();
    let g = gravity(model, &mut ws, &qv);
    (dm(n, &m), ck, (0..n).map(|i| g[i]).collect())
}

/// `rnea(q, q̇, q̈)` from `dynamics`.
pub fn reference_rnea(model: &Model, q: &[f64], qd: &[f64], qdd: &[f64]) -> Vec<f64> {
    let mut ws = Workspace::new();
    let t = rnea(model, &mut ws, &joint_vector(q), &joint_vector(qd), &joint_vector(qdd));
    (0..model.dof()).map(|i| t[i]).collect()
}

/// A random box: centre uniform in ±range, half-widths uniform in [0, half].
pub fn random_box(rng: &mut Rng, n: usize, range: f64, half: f64) -> Vec<Interval> {
    (0..n)
        .map(|_| {
            let c = rng.range(-range, range);
            let r = if rng.unit() < 0.1 { 0.0 } else { rng.range(0.0, half) };
            Interval::centered(c, r)
        })
        .collect()
}
