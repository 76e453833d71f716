//! The plant: true dynamics stepped by RK4 over one period with the torque held.
use crate::disturbance::Disturbance;
use crate::draw::{TrueParameters, draw_true_parameters};
use crate::friction::Friction;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rmc_config::{MissPolicy, Scenario};
use rmc_dynamics::forward::{cholesky_factor_in_place, cholesky_solve_factored};
use rmc_dynamics::{
    JointMatrix, JointVector, Model, ModelError, Workspace, bias, crba, forward_dynamics, forward_dynamics_cholesky,
    joint_vector,
};

/// Why a plant could not be made from a scenario.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// `[plant.draw] corner` names no corner of Ψ (`lower`, `upper`, or one 0/1 digit per unit
    /// coordinate).
    #[error("plant.draw.corner: expected lower, upper or one 0/1 digit per unit coordinate, got {corner:?}")]
    BadCorner {
        /// The name given.
        corner: String,
    },
    /// The true parameters Θ = Ψ(u) at the drawn unit coordinates `u` are not a valid model
    /// (wrong number of coordinates for an explicit draw, a parameter outside its range, …).
    #[error(transparent)]
    Model(#[from] ModelError),
}

/// The torque-independent part of the first RK4 stage of a period, `q̈ = M(q)⁻¹((τ − T_u) − b)`
/// at the period's start: `L` (`M = L Lᵀ`), `b = C q̇ + G` and `T_u` ([`Plant::prepare`]); and
/// of the second, whose configuration `q₂ = q + q̇ h/2` does not depend on the torque (its
/// velocity does): `L₂` with `M(q₂) = L₂ L₂ᵀ`.
#[derive(Debug, Clone)]
struct PreparedStages {
    /// `L` (lower triangle of the top-left block).
    l: JointMatrix,
    /// `M` is positive definite and `l` holds its factor (else the stage runs as unprepared).
    l_ok: bool,
    b: JointVector,
    tu: JointVector,
    /// `L₂`, the factor of `M(q₂)` for the second stage.
    l2: JointMatrix,
    /// `M(q₂)` is positive definite and `l2` holds its factor.
    l2_ok: bool,
}

/// The most torques in flight at once: a delay of up to 39 periods. The validated
/// `plant.actuation_delay_s` (≤ 16 P), a response (clamped to ≤ P) and the delay margin's extra
/// delay (≤ 16 P, `rmc_harness::tune::delay_margin`) stay within 33 P.
const IN_FLIGHT: usize = 40;

/// Torques sent but not yet acting ([`Plant::step_after`]): `(t_on, τ)` in the order they take
/// effect, a fixed ring (no allocation per period).
#[derive(Debug, Clone)]
struct InFlight {
    buf: [(f64, JointVector); IN_FLIGHT],
    head: usize,
    len: usize,
}

impl InFlight {
    fn new() -> Self {
        Self { buf: [(0.0, JointVector::zeros()); IN_FLIGHT], head: 0, len: 0 }
    }
    fn front(&self) -> Option<&(f64, JointVector)> {
        (self.len > 0).then(|| &self.buf[self.head])
    }
    fn pop(&mut self) -> Option<(f64, JointVector)> {
        let x = self.front().copied()?;
        self.head = (self.head + 1) % IN_FLIGHT;
        self.len -= 1;
        Some(x)
    }
    /// Queues `tau` to act from `t_on`. A torque sent later that takes effect no later than
    /// one still in flight supersedes it (the drive applies the newest command); when the ring is
    /// full the oldest is returned to be applied early (cannot happen within the delays of
    /// [`IN_FLIGHT`]; a debug build asserts it).
    fn push(&mut self, t_on: f64, tau: JointVector) -> Option<(f64, JointVector)> {
        while self.len > 0 && self.buf[(self.head + self.len - 1) % IN_FLIGHT].0 >= t_on {
            self.len -= 1;
        }
        debug_assert!(self.len < IN_FLIGHT, "more than {IN_FLIGHT} torques in flight");
        let early = if self.len == IN_FLIGHT { self.pop() } else { None };
        self.buf[(self.head + self.len) % IN_FLIGHT] = (t_on, tau);
        self.len += 1;
        early
    }
}

/// The true, uncertain manipulator.
#[derive(Debug)]
pub struct Plant {
    truth: TrueParameters,
    ws: Workspace,
    n: usize,
    q: JointVector,
    qd: JointVector,
    t: f64,
    steps: u64,
    period: f64,
    substeps: u32,
    disturbance: Disturbance,
    torque_limit: JointVector,
    miss_damping: JointVector,
    miss_policy: MissPolicy,
    position_noise: f64,
    velocity_noise: f64,
    encoder_step: f64,
    sensor_rng: ChaCha8Rng,
    last_applied: JointVector,
    /// The torque acting at the joints now (with a delay, an earlier period's).
    in_force: JointVector,
    /// Torques sent and not yet acting.
    in_flight: InFlight,
    /// `plant.actuation_delay_s` (s).
    actuation_delay: f64,
    saturations: u64,
    /// The next period's first two RK4 stages, their torque-independent part ([`Plant::prepare`]).
    stages: PreparedStages,
    /// The next period's disturbance sample is drawn and `stages` prepared.
    prepared: bool,
    /// Tests: the prepared stages computed from scratch (`accel`), to compare against.
    #[cfg(test)]
    reference_stages: bool,
}

impl Plant {
    /// The plant of a scenario, every random draw seeded by `seed`.
    pub fn from_scenario(s: &Scenario, seed: u64) -> Result<Plant, PlantError> {
        let truth = draw_true_parameters(s, seed)?;
        let n = truth.model.dof();
        let p = s.plant();
        Ok(Plant {
            n,
            q: joint_vector(&s.initial_q),
            qd: joint_vector(&s.initial_qd),
            t: 0.0,
            steps: 0,
            period: p.period_s,
            substeps: p.substeps,
            disturbance: Disturbance::from_scenario(s, seed),
            torque_limit: joint_vector(&s.torque_limit),
            miss_damping: joint_vector(&s.miss_damping),
            miss_policy: p.miss_policy,
            position_noise: p.sensor.position_noise,
            velocity_noise: p.sensor.velocity_noise,
            encoder_step: p.sensor.encoder_step,
            sensor_rng: ChaCha8Rng::seed_from_u64(seed ^ 0x5E75_0000_0000_0002),
            last_applied: JointVector::zeros(),
            in_force: JointVector::zeros(),
            in_flight: InFlight::new(),
            actuation_delay: p.actuation_delay_s,
            saturations: 0,
            stages: PreparedStages {
                l: JointMatrix::zeros(),
                l_ok: false,
                b: JointVector::zeros(),
                tu: JointVector::zeros(),
                l2: JointMatrix::zeros(),
                l2_ok: false,
            },
            prepared: false,
            #[cfg(test)]
            reference_stages: false,
            truth,
            ws: Workspace::new(),
        })
    }

    /// The true model (Θ drawn from Ψ).
    pub fn true_model(&self) -> &Model {
        &self.truth.model
    }
    /// The true parameters, with their unit coordinates in Ψ and the friction.
    pub fn truth(&self) -> &TrueParameters {
        &self.truth
    }
    /// True friction.
    pub fn friction(&self) -> &Friction {
        &self.truth.friction
    }
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.n
    }
    /// Plant time (s).
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Periods stepped so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }
    /// Control period (s).
    pub fn period(&self) -> f64 {
        self.period
    }
    /// True joint positions and velocities.
    pub fn state(&self) -> (JointVector, JointVector) {
        (self.q, self.qd)
    }
    /// The torque sent in the last period (after the actuator limits); with a delay it acts
    /// from its time on ([`Plant::torque_in_force`]).
    pub fn last_applied(&self) -> &JointVector {
        &self.last_applied
    }
    /// Periods in which at least one joint hit its actuator limit.
    pub fn saturations(&self) -> u64 {
        self.saturations
    }
    /// `T_u(t, q̇)` = friction + disturbance (N·m), what the control laws do not compensate:
    /// the friction includes the model's joint damping and frictionloss (the armature is in `M`).
    pub fn unmodelled_torque(&self, t: f64, qd: &JointVector) -> JointVector {
        self.truth.friction.torque(qd) + self.disturbance.at(t)
    }

    /// The stiffest rate of the joints' friction at the current configuration (1/s): the largest
    /// `λ` of `D x = λ M(q) x` with `D = diag(∂τ_f,i/∂q̇_i)` at its steepest
    /// ([`Friction::max_slope`]) — the fastest decay `q̈ = −M⁻¹D q̇` the plant's equation can have
    /// near rest. RK4 with a step `h` is stable on it for `hλ < 2.78`.
    /// Infinite where `M(q)` is not positive definite.
    pub fn friction_stiffness(&mut self) -> f64 {
        let n = self.n;
        let mut m = JointMatrix::zeros();
        crba(&self.truth.model, &mut self.ws, &self.q, &mut m);
        let d = self.truth.friction.max_slope();
        let m = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)]);
        let Some(chol) = m.cholesky() else { return f64::INFINITY };
        // λ(M⁻¹D) = λ(B Bᵀ) with B = L⁻¹ D^½ (M = L Lᵀ).
        let d_half = nalgebra::DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(n, d.iter().map(|x| x.sqrt())));
        let Some(b) = chol.l().solve_lower_triangular(&d_half) else { return f64::INFINITY };
        let lambda = (&b * b.transpose()).symmetric_eigenvalues().max();
        if lambda.is_finite() { lambda.max(0.0) } else { f64::INFINITY }
    }

    /// A warning when the RK4 substep `h = period/substeps` comes near RK4's stability limit on
    /// [`Plant::friction_stiffness`] (`hλ > 2`; unstable above 2.78), with the substeps that
    /// would give `hλ ≤ 1`. (Below it the error is what `rmc_harness::integrator` measures:
    /// `kelly.toml`'s `hλ = 1.26` at one substep costs 9·10⁻⁷ rad against 64 substeps, with the
    /// feedback's own stiffness at its gains included.)
    pub fn substep_warning(&mut self) -> Option<String> {
        let lambda = self.friction_stiffness();
        let h = self.period / self.substeps as f64;
        (h * lambda > 2.0).then(|| {
            let need = (self.period * lambda).ceil().min(1000.0);
            format!(
                "plant.substeps = {}: the RK4 step h = {:.3e} s against the friction's stiffest rate λ = {lambda:.4e} 1/s at q(0) gives hλ = {:.2} (RK4 is unstable above 2.78): use substeps ≥ {need} (hλ ≤ 1) or a wider Coulomb smoothing",
                self.substeps,
                h,
                h * lambda
            )
        })
    }

    /// What the sensors report: positions quantized by the encoder step, then uniform noise on
    /// both (seeded).
    pub fn measure(&mut self) -> (JointVector, JointVector) {
        let (mut q, mut qd) = (self.q, self.qd);
        for i in 0..self.n {
            if self.encoder_step > 0.0 {
                q[i] = (q[i] / self.encoder_step).round() * self.encoder_step;
            }
            if self.position_noise > 0.0 {
                q[i] += self.sensor_rng.random_range(-self.position_noise..=self.position_noise);
            }
            if self.velocity_noise > 0.0 {
                qd[i] += self.sensor_rng.random_range(-self.velocity_noise..=self.velocity_noise);
            }
        }
        (q, qd)
    }

    /// The torque of the miss policy (hold the last, zero, or damping `−K_d q̇`).
    pub fn miss_torque(&self) -> JointVector {
        match self.miss_policy {
            MissPolicy::Hold => self.last_applied,
            MissPolicy::Zero => JointVector::zeros(),
            MissPolicy::Damp => -self.miss_damping.component_mul(&self.qd),
        }
    }

    /// Steps `M q̈ + C q̇ + G + T_u = T` over one period with `T` held (RK4, `substeps`
    /// substeps), `T` acting from the period's start plus the plant's actuation delay
    /// ([`Plant::step_after`] with no response time). `T` is clipped to the actuator limits
    /// whatever it is (NaN becomes 0), like robot firmware. Returns the clipped torque, which
    /// acts from its time on ([`Plant::torque_in_force`]: with no delay, over this period).
    pub fn step(&mut self, tau: &JointVector) -> JointVector {
        self.step_after(tau, 0.0)
    }

    /// Steps one period `[t, t + P)`, the torque `T` (clipped, as [`Plant::step`]) taking effect
    /// at `t + response_s + δ_a` (`δ_a` = `plant.actuation_delay_s`): until then the torque in
    /// force is the previous one (or whichever earlier torque's time has come). With no delay
    /// at all this is the period's torque held over the whole period, as it always was (bit for
    /// bit). An RK4 substep that a switch falls inside is split at the switch; a switch within
    /// `10⁻⁹ h` of a substep's ends is taken at that end (so that a delay of whole periods or
    /// substeps steps exactly as the undelayed plant fed the earlier torques). `response_s`:
    /// the controller's answer time after the state (rmc-sim `--torque-at-arrival` passes the
    /// measured one); negative or NaN counts as 0, and more than a period as a period.
    pub fn step_after(&mut self, tau: &JointVector, response_s: f64) -> JointVector {
        let mut applied = JointVector::zeros();
        let mut saturated = false;
        for i in 0..self.n {
            let lim = self.torque_limit[i];
            let t = if tau[i].is_finite() { tau[i] } else { 0.0 };
            applied[i] = t.clamp(-lim, lim);
            saturated |= applied[i] != tau[i];
        }
        if saturated {
            self.saturations += 1;
        }
        self.prepare();
        self.prepared = false;
        let h = self.period / self.substeps as f64;
        let delay = self.actuation_delay + if response_s > 0.0 { response_s.min(self.period) } else { 0.0 };
        let eps = 1e-9 * h;
        if delay <= 0.0 && self.in_flight.len == 0 {
            self.in_force = applied;
            for i in 0..self.substeps {
                self.rk4(&applied, h, i == 0, i == 0);
            }
        } else {
            let t0 = self.t;
            if let Some((_, early)) = self.in_flight.push(t0 + delay, applied) {
                self.in_force = early;
            }
            for i in 0..self.substeps {
                // The substep [a, b), split at every switch inside it.
                let (mut a, b) = (t0 + i as f64 * h, t0 + (i + 1) as f64 * h);
                let (mut first, mut split) = (i == 0, false);
                loop {
                    while let Some(&(t_on, x)) = self.in_flight.front() {
                        if t_on > a + eps {
                            break;
                        }
                        self.in_force = x;
                        self.in_flight.pop();
                    }
                    let end = match self.in_flight.front() {
                        Some(&(t_on, _)) if t_on < b - eps => t_on,
                        _ => b,
                    };
                    let tau_now = self.in_force;
                    // A whole substep is a step of exactly `h` (as without a delay), for which
                    // the second stage is prepared; a split one, its two pieces.
                    let whole = !split && end >= b;
                    self.rk4(&tau_now, if whole { h } else { end - a }, first, first && whole);
                    first = false;
                    split = true;
                    if end >= b {
                        break;
                    }
                    a = end;
                }
            }
        }
        self.steps += 1;
        // Re-derive t from the step count so that long runs do not accumulate rounding.
        self.t = self.steps as f64 * self.period;
        self.last_applied = applied;
        applied
    }

    /// The torque acting at the joints now (N·m): the last one sent unless the plant has an
    /// actuation delay or the controller's response was passed ([`Plant::step_after`]).
    pub fn torque_in_force(&self) -> &JointVector {
        &self.in_force
    }

    /// Does the work of the next [`Plant::step`] that does not need its torque — the period's
    /// disturbance sample, `M`'s factorisation, `b` and `T_u` at the current state for the
    /// first RK4 stage, and `M`'s factorisation at the second stage's configuration — so that a
    /// caller waiting for the torque can do it meanwhile (rmc-sim calls it right after
    /// publishing a state). `step` then gives exactly (bit for bit) what it
    /// gives without it; it prepares itself when not prepared. Idempotent until the next step.
    pub fn prepare(&mut self) {
        if self.prepared {
            return;
        }
        self.disturbance.next_period();
        let (q, qd) = (self.q, self.qd);
        let st = &mut self.stages;
        st.tu = self.truth.friction.torque(&qd) + self.disturbance.at(self.t);
        let model = &self.truth.model;
        crba(model, &mut self.ws, &q, &mut st.l);
        st.b = bias(model, &mut self.ws, &q, &qd);
        st.l_ok = cholesky_factor_in_place(&mut st.l, model.dof());
        // The second stage's configuration, as `rk4` forms it (the same floats).
        let h = self.period / self.substeps as f64;
        let q2 = q + qd * (h / 2.0);
        crba(model, &mut self.ws, &q2, &mut st.l2);
        st.l2_ok = cholesky_factor_in_place(&mut st.l2, model.dof());
        self.prepared = true;
    }

    /// `q̈ = M⁻¹ (τ − T_u − b)`: by ABA ([`forward_dynamics`], the faster), or for the
    /// period's first two stages by CRBA + Cholesky, the method of [`Plant::prepare`] (so that a
    /// prepared stage and an unprepared one agree bit for bit; ABA where `M` is not positive
    /// definite).
    fn accel(&mut self, t: f64, q: &JointVector, qd: &JointVector, tau: &JointVector, first: bool) -> JointVector {
        let tu = self.truth.friction.torque(qd) + self.disturbance.at(t);
        let rhs = tau - tu;
        if first {
            let a = forward_dynamics_cholesky(&self.truth.model, &mut self.ws, q, qd, &rhs);
            if a.iter().all(|x| x.is_finite()) {
                return a;
            }
        }
        forward_dynamics(&self.truth.model, &mut self.ws, q, qd, &rhs)
    }

    /// One RK4 step of `h`; `first`: the period's first, whose first stage is prepared;
    /// `second`: its second stage is prepared too (a step of the period's substep length).
    fn rk4(&mut self, tau: &JointVector, h: f64, first: bool, second: bool) {
        let (q0, v0, t0) = (self.q, self.qd, self.t);
        let period_start = first;
        #[cfg(test)]
        let (first, second) = (first && !self.reference_stages, second && !self.reference_stages);
        let a1 = if first && self.stages.l_ok {
            // The same operations as `accel`, in the same order: `(τ − T_u) − b`, then solve.
            let st = &self.stages;
            let mut rhs = (tau - st.tu) - st.b;
            cholesky_solve_factored(&st.l, self.truth.model.dof(), &mut rhs);
            rhs
        } else {
            self.accel(t0, &q0, &v0, tau, period_start)
        };
        let (q2, v2) = (q0 + v0 * (h / 2.0), v0 + a1 * (h / 2.0));
        let a2 = if second && self.stages.l2_ok {
            // `accel`'s CRBA + Cholesky operations, in its order, with `M(q₂)` factored ahead.
            let tu = self.truth.friction.torque(&v2) + self.disturbance.at(t0 + h / 2.0);
            let rhs = tau - tu;
            let mut rhs = rhs - bias(&self.truth.model, &mut self.ws, &q2, &v2);
            cholesky_solve_factored(&self.stages.l2, self.truth.model.dof(), &mut rhs);
            rhs
        } else {
            self.accel(t0 + h / 2.0, &q2, &v2, tau, period_start)
        };
        let (q3, v3) = (q0 + v2 * (h / 2.0), v0 + a2 * (h / 2.0));
        let a3 = self.accel(t0 + h / 2.0, &q3, &v3, tau, false);
        let (q4, v4) = (q0 + v3 * h, v0 + a3 * h);
        let a4 = self.accel(t0 + h, &q4, &v4, tau, false);
        self.q = q0 + (v0 + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
        self.qd = v0 + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        self.t = t0 + h;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps two plants of one scenario with the same torques: one prepared before each step
    /// (as rmc-sim does while it waits), one whose prepared stages run from scratch (`accel`:
    /// CRBA + Cholesky at the stage's own state): the states are equal bit for bit.
    fn prepared_steps_are_exact(s: &Scenario) {
        let (mut a, mut b) = (Plant::from_scenario(s, 7).unwrap(), Plant::from_scenario(s, 7).unwrap());
        b.reference_stages = true;
        let mut x = 0x1234_5678_9ABC_DEF0u64;
        for k in 0..300 {
            let mut tau = JointVector::zeros();
            for i in 0..a.dof() {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                tau[i] = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 20.0;
            }
            a.prepare();
            a.prepare(); // idempotent
            assert_eq!(a.step(&tau), b.step(&tau), "applied torque at step {k}");
            assert_eq!(a.state(), b.state(), "state at step {k}");
            assert_eq!(a.measure(), b.measure(), "measurement at step {k}");
        }
        assert!(a.state().1.norm() > 0.0, "the plant moved");
    }

    /// The friction's stiffest rate lies between `max_i D_i/M_ii` (the Rayleigh quotient at a
    /// joint's own direction) and `max D/λ_min(M)`; the shipped scenarios' RK4 steps are well
    /// inside it (no warning); a Coulomb smoothing of 10⁻⁵ rad/s at one substep is warned of, and
    /// the substeps the warning names silence it.
    #[test]
    fn a_substep_too_coarse_for_the_friction_is_warned_of() {
        let root = format!("{}/..", env!("CARGO_MANIFEST_DIR"));
        for f in ["config/default-scenario.toml", "examples/kelly.toml", "examples/panda.toml", "examples/ur5.toml"] {
            let s = Scenario::load(std::path::Path::new(&format!("{root}/{f}"))).unwrap();
            let mut p = Plant::from_scenario(&s, 1).unwrap();
            let lambda = p.friction_stiffness();
            let (n, d) = (p.dof(), p.friction().max_slope());
            let mut m = JointMatrix::zeros();
            crba(&p.truth.model, &mut p.ws, &p.q, &mut m);
            let own = (0..n).map(|i| d[i] / m[(i, i)]).fold(0.0, f64::max);
            let mm = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)]);
            let upper = d.iter().cloned().fold(0.0, f64::max) / mm.symmetric_eigenvalues().min();
            assert!(own * (1.0 - 1e-9) <= lambda && lambda <= upper * (1.0 + 1e-9), "{f}: {own} ≤ {lambda} ≤ {upper}");
            assert!(lambda > 0.0, "{f}: the scenario has friction");
            assert_eq!(p.substep_warning(), None, "{f}: λ = {lambda} 1/s");
        }
        let mut s = Scenario::default_scenario();
        s.friction_smoothing = 1e-5;
        let w = Plant::from_scenario(&s, 1).unwrap().substep_warning().expect("a warning");
        assert!(w.starts_with("plant.substeps = 1: ") && w.contains("use substeps ≥ "), "{w}");
        let need: u32 = w.split("use substeps ≥ ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
        s.file.plant.substeps = need;
        assert_eq!(Plant::from_scenario(&s, 1).unwrap().substep_warning(), None, "{need} substeps");
    }

    #[test]
    fn a_prepared_step_equals_an_unprepared_one_bit_for_bit() {
        prepared_steps_are_exact(&Scenario::default_scenario());
        let panda = format!("{}/../examples/panda.toml", env!("CARGO_MANIFEST_DIR"));
        prepared_steps_are_exact(&Scenario::load(std::path::Path::new(&panda)).unwrap());
    }

    /// A pseudo-random torque sequence (N·m), the same for every plant of a test.
    fn torques(n: usize, count: usize) -> Vec<JointVector> {
        let mut x = 0x0DDB_A11C_0FFE_E123u64;
        (0..count)
            .map(|_| {
                let mut tau = JointVector::zeros();
                for i in 0..n {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    tau[i] = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 10.0;
                }
                tau
            })
            .collect()
    }

    fn max_state_gap(a: &Plant, b: &Plant) -> f64 {
        let ((qa, va), (qb, vb)) = (a.state(), b.state());
        (qa - qb).amax().max((va - vb).amax())
    }

    /// An actuation delay of one period is the previous period's torque: the delayed plant fed
    /// `τ_k` moves as an undelayed one fed `τ_{k−1}` (zero first), bit for bit (the switch at
    /// the period's start is taken there, not an ulp later); and the torque in force is the one
    /// sent a period before.
    #[test]
    fn a_delay_of_one_period_applies_the_previous_torque() {
        let mut s = Scenario::default_scenario();
        let p = s.plant().period_s;
        let taus = torques(2, 400);
        let plain = Plant::from_scenario(&s, 3).unwrap();
        s.file.plant.actuation_delay_s = p;
        let (mut a, mut b) = (Plant::from_scenario(&s, 3).unwrap(), plain);
        let mut prev = JointVector::zeros();
        for (k, tau) in taus.iter().enumerate() {
            a.step(tau);
            b.step(&prev);
            assert_eq!(a.state(), b.state(), "step {k}");
            assert_eq!(a.torque_in_force(), &prev, "step {k}");
            prev = *tau;
        }
        assert!(a.state().1.norm() > 1e-2, "the arm moved: {}", a.state().1.norm());
    }

    /// A switch inside an RK4 substep (one substep, the torque acting half a period late) is
    /// integrated as a switch at a substep's boundary (two substeps): the same steps of `P/2`,
    /// so the same states to rounding; and the delay is not nothing (it differs from no delay).
    #[test]
    fn a_switch_inside_a_substep_is_split_there() {
        let mut s = Scenario::default_scenario();
        s.file.plant.substeps = 1;
        s.file.plant.actuation_delay_s = 0.5 * s.plant().period_s;
        let mut split = Plant::from_scenario(&s, 5).unwrap();
        s.file.plant.substeps = 2;
        let mut aligned = Plant::from_scenario(&s, 5).unwrap();
        s.file.plant.actuation_delay_s = 0.0;
        let mut undelayed = Plant::from_scenario(&s, 5).unwrap();
        for (k, tau) in torques(2, 400).iter().enumerate() {
            split.step(tau);
            aligned.step(tau);
            undelayed.step(tau);
            assert!(max_state_gap(&split, &aligned) < 1e-12, "step {k}: {}", max_state_gap(&split, &aligned));
        }
        assert!(max_state_gap(&aligned, &undelayed) > 1e-6, "half a period of delay changes the motion");
    }

    /// The controller's response passed to `step_after` and the arm's actuation delay are the
    /// same delay (bit for bit), they add up, and with neither the step is `step`'s.
    #[test]
    fn a_response_and_an_actuation_delay_add_up() {
        let mut s = Scenario::default_scenario();
        let p = s.plant().period_s;
        let mut by_response = Plant::from_scenario(&s, 2).unwrap();
        let mut plain = Plant::from_scenario(&s, 2).unwrap();
        let mut plain_after = Plant::from_scenario(&s, 2).unwrap();
        s.file.plant.actuation_delay_s = 0.3 * p;
        let mut both = Plant::from_scenario(&s, 2).unwrap();
        s.file.plant.actuation_delay_s = 0.7 * p;
        let mut by_delay = Plant::from_scenario(&s, 2).unwrap();
        for tau in &torques(2, 300) {
            by_response.step_after(tau, 0.7 * p);
            both.step_after(tau, 0.7 * p - 0.3 * p);
            by_delay.step(tau);
            plain.step(tau);
            plain_after.step_after(tau, -1.0);
        }
        assert_eq!(by_response.state(), by_delay.state());
        assert!(max_state_gap(&both, &by_delay) < 1e-12, "{}", max_state_gap(&both, &by_delay));
        assert_eq!(plain.state(), plain_after.state(), "a negative response counts as none");
        assert!(max_state_gap(&plain, &by_delay) > 1e-6);
    }

    /// A torque sent later that acts no later supersedes those still in flight; the rest keep
    /// their order.
    #[test]
    fn a_later_torque_that_acts_sooner_supersedes() {
        let v = |x: f64| JointVector::from_element(x);
        let mut f = InFlight::new();
        assert!(f.push(1.0, v(1.0)).is_none() && f.push(2.0, v(2.0)).is_none() && f.push(3.0, v(3.0)).is_none());
        assert!(f.push(1.5, v(4.0)).is_none());
        assert_eq!(f.len, 2);
        assert_eq!(f.pop(), Some((1.0, v(1.0))));
        assert_eq!(f.pop(), Some((1.5, v(4.0))));
        assert_eq!(f.pop(), None);
    }

    /// Three periods of actuation delay keep three torques in flight: the plant moves as one
    /// fed `τ_{k−3}`, bit for bit, on the 7-joint Panda with its own substeps.
    #[test]
    fn several_torques_in_flight_keep_their_order() {
        let panda = format!("{}/../examples/panda.toml", env!("CARGO_MANIFEST_DIR"));
        let mut s = Scenario::load(std::path::Path::new(&panda)).unwrap();
        let p = s.plant().period_s;
        let mut b = Plant::from_scenario(&s, 4).unwrap();
        s.file.plant.actuation_delay_s = 3.0 * p;
        let mut a = Plant::from_scenario(&s, 4).unwrap();
        let taus = torques(7, 200);
        for k in 0..taus.len() {
            a.step(&taus[k]);
            b.step(&if k >= 3 { taus[k - 3] } else { JointVector::zeros() });
            assert_eq!(a.state(), b.state(), "step {k}");
            assert_eq!(a.in_flight.len, (k + 1).min(3), "step {k}");
        }
    }
}
