//! The control laws, all behind [`Controller`]: the paper's and the baselines a user would
//! otherwise pick. Gains with the same name mean the same thing in every law, per joint
//! ([`Gains`]): `e = q − q_d`, `Λ = diag(μ_i)`, `e_s = ė + Λe` (the sliding vector), `K_a`
//! the gain on `e_s`. Scalar gains (every entry equal) are the paper's `Λ = μ I`, `k_a`.
use crate::feedforward::{FeedforwardTable, online};
use crate::gains::Gains;
use crate::trajectory::{Desired, Trajectory};
use nalgebra::DMatrix;
use rmc_dynamics::{Gravity, JointVector, Model, Workspace, gravity, modified_rnea, regressor};

/// State in, torque out, at control sample `k` (time `k·P`). No allocation, no panic.
pub trait Controller: Send {
    /// A short name (`paper`, `pd-gravity`, …).
    fn name(&self) -> &'static str;
    /// The torque for the measured `(q, q̇)` at sample `k`.
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector;
    /// The desired state at sample `k`.
    fn desired(&mut self, k: u64) -> Desired;
    /// Forgets any internal state (adaptive estimates).
    fn reset(&mut self) {}
    /// Runs the answer's path for sample `k` at `(q, q̇)` and keeps nothing, so that its code
    /// and data are in the caches when the state arrives (rmcd calls it while it waits for an
    /// expected state). A law with internal state overrides it to leave that state alone.
    fn warm(&mut self, k: u64, q: &JointVector, qd: &JointVector) {
        std::hint::black_box(self.desired(k));
        std::hint::black_box(self.torque(k, q, qd));
    }
}

/// Where the reference comes from.
#[derive(Debug)]
pub enum Reference {
    /// Tabulated with the feedforward (precomputed mode).
    Table(FeedforwardTable),
    /// Sampled from the trajectory each cycle (online mode).
    Online(Trajectory),
}

/// The desired trajectory at the control samples, as every law evaluates it: sample `k` is
/// `(q_d, q̇_d, q̈_d)(k·P)` for the control period `P`. No allocation.
#[derive(Debug)]
pub struct Sampled {
    /// The trajectory.
    pub traj: Trajectory,
    /// The control period `P` (s).
    pub dt: f64,
}

impl Sampled {
    /// `traj` sampled every `dt` seconds.
    pub fn new(traj: Trajectory, dt: f64) -> Sampled {
        Sampled { traj, dt }
    }
    /// `(q_d, q̇_d, q̈_d)(k·dt)` of `traj`: the one definition of a law's desired state.
    #[inline]
    pub fn sample(traj: &Trajectory, dt: f64, k: u64) -> Desired {
        traj.sample(k as f64 * dt)
    }
    /// The desired state at sample `k`.
    #[inline]
    pub fn at(&self, k: u64) -> Desired {
        Sampled::sample(&self.traj, self.dt, k)
    }
}

/// The error signals of the paper (eq. 2, 5), with `Λ = diag(μ_i)`: `e = q − q_d`,
/// `ė = q̇ − q̇_d`, `ė_r = q̇_d − Λe`, `ë_r = q̈_d − Λė`, `e_s = ė + Λe`.
#[derive(Clone, Copy, Debug)]
pub struct Errors {
    /// e.
    pub e: JointVector,
    /// ė.
    pub ed: JointVector,
    /// ė_r (reference velocity).
    pub er_d: JointVector,
    /// ë_r (reference acceleration).
    pub er_dd: JointVector,
    /// e_s (sliding vector).
    pub es: JointVector,
}

impl Errors {
    /// From the desired state, the measurement and the diagonal of Λ.
    #[inline]
    pub fn new(d: &Desired, q: &JointVector, qd: &JointVector, mu: &JointVector) -> Errors {
        let e = q - d.q;
        let ed = qd - d.qd;
        let le = e.component_mul(mu);
        Errors { e, ed, er_d: d.qd - le, er_dd: d.qdd - ed.component_mul(mu), es: ed + le }
    }
}

/// The tracking error's norm `‖e‖ = ‖q − q_d‖ = √Σ_i (q_i − q_d,i)²` over the joints given
/// (the slices' common length).
#[inline]
pub fn error_norm(q: &[f64], q_d: &[f64]) -> f64 {
    let mut e2 = 0.0;
    for (a, b) in q.iter().zip(q_d) {
        let e = a - b;
        e2 += e * e;
    }
    e2.sqrt()
}

/// The norms `(‖e‖, ‖e_s‖)` of the tracking error `e = q − q_d` and of the sliding vector
/// `e_s = ė + Λe` (`Λ = diag(μ_i)`, `ė = q̇ − q̇_d`): `‖e‖ = √Σ e_i²`,
/// `‖e_s‖ = √Σ (ė_i + μ_i e_i)²`, over the joints given (the slices' common length).
pub fn error_norms(q: &[f64], qd: &[f64], q_d: &[f64], qd_d: &[f64], mu: &[f64]) -> (f64, f64) {
    let mut es2 = 0.0;
    for i in 0..q.len().min(qd.len()).min(q_d.len()).min(qd_d.len()).min(mu.len()) {
        let e = q[i] - q_d[i];
        es2 += (qd[i] - qd_d[i] + mu[i] * e).powi(2);
    }
    (error_norm(q, q_d), es2.sqrt())
}

fn zero_tail(mut v: JointVector, n: usize) -> JointVector {
    for x in v.iter_mut().skip(n) {
        *x = 0.0;
    }
    v
}

/// The paper's law (eq. 6), with diagonal gains:
/// `T = M0(q_d) ë_r + C0(q_d, q̇_d) ė_r + G0(q_d) − K_a e_s − ‖e‖² K_c e_s`.
#[derive(Debug)]
pub struct PaperLaw {
    model: Model,
    ws: Workspace,
    reference: Reference,
    dt: f64,
    /// K_a, K_c, Λ.
    pub gains: Gains,
}

impl PaperLaw {
    /// With a precomputed table or an online trajectory; `model` carries Θ0.
    pub fn new(model: Model, reference: Reference, dt: f64, gains: Gains) -> PaperLaw {
        PaperLaw { model, ws: Workspace::new(), reference, dt, gains }
    }
}

impl Controller for PaperLaw {
    fn name(&self) -> &'static str {
        if self.gains.k_c.iter().all(|k| *k == 0.0) { "pd-feedforward" } else { "paper" }
    }
    fn desired(&mut self, k: u64) -> Desired {
        match &self.reference {
            Reference::Table(t) => t.desired(k),
            Reference::Online(t) => Sampled::sample(t, self.dt, k),
        }
    }
    #[inline]
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector {
        if let Reference::Table(t) = &self.reference {
            return t.paper_torque(k, q, qd, &self.gains);
        }
        let d = self.desired(k);
        let g = &self.gains;
        let er = Errors::new(&d, q, qd, &g.mu);
        let ff = online(&self.model, &mut self.ws, &d, &er.er_d, &er.er_dd);
        let n = self.model.dof();
        let e2 = zero_tail(er.e, n).norm_squared();
        zero_tail(ff - er.es.component_mul(&(g.k_a + g.k_c * e2)), n)
    }
}

/// PD on the sliding vector plus nominal gravity at the measured position:
/// `T = G0(q) − K_a e_s`.
#[derive(Debug)]
pub struct PdGravity {
    model: Model,
    ws: Workspace,
    reference: Sampled,
    /// K_a and Λ (K_c unused).
    pub gains: Gains,
}

impl PdGravity {
    /// The law.
    pub fn new(model: Model, traj: Trajectory, dt: f64, gains: Gains) -> Self {
        Self { model, ws: Workspace::new(), reference: Sampled::new(traj, dt), gains }
    }
}

impl Controller for PdGravity {
    fn name(&self) -> &'static str {
        "pd-gravity"
    }
    fn desired(&mut self, k: u64) -> Desired {
        self.reference.at(k)
    }
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector {
        let d = self.desired(k);
        let er = Errors::new(&d, q, qd, &self.gains.mu);
        let n = self.model.dof();
        zero_tail(gravity(&self.model, &mut self.ws, q) - er.es.component_mul(&self.gains.k_a), n)
    }
}

/// Computed torque with the nominal model, each joint critically damped at its μ_i:
/// `T = M0(q)(q̈_d − 2Λė − Λ²e) + C0(q, q̇) q̇ + G0(q)` (one modified-RNEA pass).
#[derive(Debug)]
pub struct ComputedTorque {
    model: Model,
    ws: Workspace,
    reference: Sampled,
    /// Λ (K_a, K_c unused).
    pub gains: Gains,
}

impl ComputedTorque {
    /// The law.
    pub fn new(model: Model, traj: Trajectory, dt: f64, gains: Gains) -> Self {
        Self { model, ws: Workspace::new(), reference: Sampled::new(traj, dt), gains }
    }
}

impl Controller for ComputedTorque {
    fn name(&self) -> &'static str {
        "computed-torque"
    }
    fn desired(&mut self, k: u64) -> Desired {
        self.reference.at(k)
    }
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector {
        let d = self.desired(k);
        let e = q - d.q;
        let ed = qd - d.qd;
        let mu = &self.gains.mu;
        let v = d.qdd - ed.component_mul(mu) * 2.0 - e.component_mul(&mu.component_mul(mu));
        let n = self.model.dof();
        zero_tail(modified_rnea(&self.model, &mut self.ws, q, qd, qd, &v, Gravity::On), n)
    }
}

/// Slotine–Li with fixed nominal parameters, optionally with a boundary-layer switching term
/// (sliding mode): `T = M0(q) q̈_r + C0(q, q̇) q̇_r + G0(q) − k_a e_s − k_s sat(e_s/φ)`,
/// `q̇_r = q̇_d − μ e`, `q̈_r = q̈_d − μ ė`.
#[derive(Debug)]
pub struct SlotineLi {
    model: Model,
    ws: Workspace,
    reference: Sampled,
    /// K_a and Λ.
    pub gains: Gains,
    /// Switching gain k_s (0: plain Slotine–Li).
    pub k_s: f64,
    /// Boundary layer φ (rad/s).
    pub phi: f64,
}

impl SlotineLi {
    /// Plain Slotine–Li (`k_s = 0`) or sliding mode.
    pub fn new(model: Model, traj: Trajectory, dt: f64, gains: Gains, k_s: f64, phi: f64) -> Self {
        Self { model, ws: Workspace::new(), reference: Sampled::new(traj, dt), gains, k_s, phi }
    }
}

impl Controller for SlotineLi {
    fn name(&self) -> &'static str {
        if self.k_s > 0.0 { "sliding-mode" } else { "slotine-li" }
    }
    fn desired(&mut self, k: u64) -> Desired {
        self.reference.at(k)
    }
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector {
        let d = self.desired(k);
        let er = Errors::new(&d, q, qd, &self.gains.mu);
        let mut t = modified_rnea(&self.model, &mut self.ws, q, qd, &er.er_d, &er.er_dd, Gravity::On)
            - er.es.component_mul(&self.gains.k_a);
        if self.k_s > 0.0 {
            for i in 0..self.model.dof() {
                t[i] -= self.k_s * (er.es[i] / self.phi).clamp(-1.0, 1.0);
            }
        }
        zero_tail(t, self.model.dof())
    }
}

/// Adaptive Slotine–Li: `T = Y(q, q̇, q̇_r, q̈_r) Θ̂ − k_a e_s`, `Θ̂̇ = −Γ Yᵀ e_s` (explicit
/// Euler at the control period), Θ̂ projected onto the interval hull of Ψ.
#[derive(Debug)]
pub struct Adaptive {
    model: Model,
    ws: Workspace,
    reference: Sampled,
    y: DMatrix<f64>,
    theta: Vec<f64>,
    theta0: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    /// K_a and Λ.
    pub gains: Gains,
    /// Γ = γ I.
    pub gamma: f64,
}

impl Adaptive {
    /// Starting from Θ0 = the model's parameters, projected onto `[lo, hi]`.
    pub fn new(model: Model, traj: Trajectory, dt: f64, gains: Gains, gamma: f64, lo: Vec<f64>, hi: Vec<f64>) -> Self {
        let theta = model.parameters();
        let y = DMatrix::zeros(model.dof(), model.parameter_count());
        let reference = Sampled::new(traj, dt);
        Self { theta0: theta.clone(), model, ws: Workspace::new(), reference, y, theta, lo, hi, gains, gamma }
    }
    /// The current estimate Θ̂.
    pub fn estimate(&self) -> &[f64] {
        &self.theta
    }
}

impl Controller for Adaptive {
    fn name(&self) -> &'static str {
        "adaptive"
    }
    fn desired(&mut self, k: u64) -> Desired {
        self.reference.at(k)
    }
    fn reset(&mut self) {
        self.theta.copy_from_slice(&self.theta0);
    }
    /// Only the reference: the torque would move the estimate `Θ̂`.
    fn warm(&mut self, k: u64, _q: &JointVector, _qd: &JointVector) {
        std::hint::black_box(self.reference.at(k));
    }
    fn torque(&mut self, k: u64, q: &JointVector, qd: &JointVector) -> JointVector {
        let d = self.desired(k);
        let er = Errors::new(&d, q, qd, &self.gains.mu);
        let n = self.model.dof();
        if regressor(&self.model, &mut self.ws, q, qd, &er.er_d, &er.er_dd, &mut self.y).is_err() {
            return JointVector::zeros();
        }
        let mut t = JointVector::zeros();
        for i in 0..n {
            let mut acc = 0.0;
            for (p, th) in self.theta.iter().enumerate() {
                acc += self.y[(i, p)] * th;
            }
            t[i] = acc - self.gains.k_a[i] * er.es[i];
        }
        for p in 0..self.theta.len() {
            let mut g = 0.0;
            for i in 0..n {
                g += self.y[(i, p)] * er.es[i];
            }
            self.theta[p] = (self.theta[p] - self.gamma * g * self.reference.dt).clamp(self.lo[p], self.hi[p]);
        }
        t
    }
}
