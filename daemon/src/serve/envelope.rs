//! The certified envelope as the control thread checks it: `‖e(t)‖` against the best
//! certificate's bound (rmc_control::certificate::Envelope), from the moment the law takes over.
//!
//! Three things separate the daemon's check from the certificate's formula (DERIVATION.md §6
//! "The start", §7):
//! - **The start.** The law may take over a plant in motion, whose state is only measured: the
//!   errors at activation are widened by the sensor noise, and — for the sampled-data
//!   certificate — by what the plant can do before the law's own torques act everywhere in the
//!   proof's window (`L = max(D + 2h, h + j*h)` at an acceleration error of at most `ā_start`, the
//!   bound that holds whatever torque the plant's own limits allow; `j*` the holds the
//!   acceleration takes to settle within the certificate's `ā`); the envelope's clock starts `L` later, and
//!   `V̄0` bounds `V + W` there (`W`, the functional of the hold, from `|ė_s|` over the window).
//!   A start whose `V̄0` exceeds the certificate's level `c` is not covered: the envelope says
//!   nothing about that activation and the check does not fault on it (the loop counts it).
//! - **The noise.** The check compares the *measured* error, so it adds `‖n_q‖`.
//! - **The margin.** `(1 + margin)` times the bound: the fault says "the plant left the
//!   certified box", not "the proof is tight".
//!
//! Allocation-free: the control thread calls it every cycle.
use rmc_control::certificate::Envelope;
use rmc_dynamics::{JointVector, MAX_JOINTS};

/// The envelope and what the daemon adds to it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvelopeCheck {
    /// The certificate's envelope.
    pub envelope: Envelope,
    /// Fault when `‖ẽ‖ > (1 + margin) bound + ‖n_q‖`.
    pub margin: f64,
    /// Sensor noise bounds per joint: position (rad, quantization included), velocity (rad/s).
    pub noise_q: JointVector,
    /// See `noise_q`.
    pub noise_v: JointVector,
    /// `μ_i` of the law (for `e_s = ė + Λe`).
    pub mu: JointVector,
    /// `ā_i`: an a-priori bound of the acceleration error over the lead, before `t0` (rad/s²;
    /// [`start_accel`]: the certificate's torque-limit bound `a_lim` at the plant's own torque
    /// limit (case 2); for case 3 the bound at zero torque, or `a_lim` where the lead runs `j*`
    /// holds past the first law torque; zero for Theorem 1's continuous-time envelope).
    pub accel: JointVector,
    /// The lead `L` (s): `max(D + 2h, h + j*h)` for a plant in motion (case 2), `h − P + j*h`
    /// for a first torque that acts late on a plant at zero torque (case 3,
    /// [`super::envelope_check_delayed_start`]), with `j*` the holds the acceleration error takes
    /// to settle within the certificate's `ā` (DERIVATION.md §6 "The settling of `ā`"); zero for
    /// Theorem 1's.
    pub lead_s: f64,
    /// Joints.
    pub n: usize,
}

/// `ā_start`: the acceleration-error bound before the law's torques act (DERIVATION.md §6 "The
/// start", case 2). The certificate's `ā_lim = N̄(τ_max + …) + b̄2` is formed with `τ_max`, the
/// smaller of the daemon's and the plant's limits; before the law acts only the plant's own
/// limit `τ_plant ≥ τ_max` bounds the torque in force, and `ā_lim` is affine in `τ_max` with the
/// non-negative `N̄ ≥ |M⁻¹|`, so
///
/// ```text
/// ā_start = ā_lim + N̄ (τ_plant − τ_max),
/// ```
///
/// evaluated in outward-rounded interval arithmetic (the upper end). `n_bar` is `N̄` row-major
/// (`n × n`). Infinite where a limit is not finite.
pub fn start_accel(a_lim: &[f64], n_bar: &nalgebra::DMatrix<f64>, tau_plant: &[f64], tau_max: &[f64]) -> Vec<f64> {
    use rmc_enclosure::Interval;
    let n = a_lim.len();
    (0..n)
        .map(|i| {
            let mut acc = Interval::point(a_lim[i]);
            for j in 0..n {
                let gap = Interval::point(tau_plant[j]) - Interval::point(tau_max[j]);
                if !gap.is_finite() {
                    return f64::INFINITY;
                }
                acc += Interval::point(n_bar[(i, j)]) * Interval::hull_of(0.0, gap.hi().max(0.0));
            }
            acc.hi()
        })
        .collect()
}

impl EnvelopeCheck {
    /// Re-bases the envelope on the measured errors when the law takes over: `e = |q − q_d|`,
    /// `ė = |q̇ − q̇_d|`, each widened by the noise, then by the plant's possible motion over
    /// `L`: `ė' = ė + āL`, `e' = e + ėL + ½āL²`, `e_s' = ė' + Λe'`; and, for `W(t0)`, the rate
    /// `|ė_s| = |ë + Λė| ≤ ā + Λė'` over `[t_a, t0]` (case 2: `⊇ [t0 − h, t0]`; case 3: the
    /// part of `W`'s window after `t_a`) (DERIVATION.md §6 "The start"). Then [`EnvelopeCheck::covered`] says whether the certificate covers this start.
    /// Allocation-free.
    pub fn start(&mut self, e: &JointVector, ed: &JointVector) {
        use rmc_enclosure::Interval;
        let n = self.n.min(MAX_JOINTS);
        let (mut ev, mut esv, mut rate) = ([0.0; MAX_JOINTS], [0.0; MAX_JOINTS], [0.0; MAX_JOINTS]);
        // Outward-rounded (every quantity is non-negative: the upper ends bound the exact values).
        let p = Interval::point;
        let l = p(self.lead_s);
        for i in 0..n {
            let (a, mu) = (p(self.accel[i]), p(self.mu[i]));
            let e0 = p(e[i].abs()) + p(self.noise_q[i]);
            let ed0 = p(ed[i].abs()) + p(self.noise_v[i]);
            let ed1 = ed0 + a * l;
            let e1 = e0 + ed0 * l + p(0.5) * a * l * l;
            ev[i] = e1.hi();
            esv[i] = (ed1 + mu * e1).hi();
            rate[i] = (a + mu * ed1).hi();
        }
        self.envelope.set_start(&ev[..n], &esv[..n], &rate[..n]);
    }

    /// The envelope covers the last start (its `V̄0` lies within the certificate's level).
    pub fn covered(&self) -> bool {
        self.envelope.covered()
    }

    /// The measured `‖ẽ‖` at `t` (s) after activation leaves the envelope: a fault. Never for a
    /// start the envelope does not cover (it claims nothing there). A measured error that is not
    /// a number is outside.
    pub fn exceeded(&self, e: f64, t: f64) -> bool {
        self.exceeded_with(e, self.bound(t))
    }

    /// The bound the measured `‖ẽ‖` is held to at `t` (s) after activation.
    pub fn limit(&self, t: f64) -> f64 {
        self.limit_of(self.bound(t))
    }

    /// [`Self::limit`] from the certified bound at that time ([`Self::bound`]): the control
    /// thread evaluates the bound (an enclosed exponential) once per cycle.
    pub fn limit_of(&self, bound: f64) -> f64 {
        let nq = (0..self.n.min(MAX_JOINTS)).map(|i| self.noise_q[i] * self.noise_q[i]).sum::<f64>().sqrt();
        (1.0 + self.margin) * bound + nq
    }

    /// [`Self::exceeded`] from the certified bound at that time.
    pub fn exceeded_with(&self, e: f64, bound: f64) -> bool {
        self.covered() && !(e <= self.limit_of(bound))
    }

    /// The certified bound itself at `t` (for the status and the record).
    pub fn bound(&self, t: f64) -> f64 {
        self.envelope.bound((t - self.lead_s).max(0.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmc_control::certificate::tube::TubeEnvelope;
    use rmc_dynamics::joint_vector;

    fn tube(v_f: f64, alpha: f64) -> Envelope {
        let mut b = [0.0; MAX_JOINTS];
        let mut m = [0.0; MAX_JOINTS];
        b[..2].copy_from_slice(&[100.0, 50.0]);
        m[..2].copy_from_slice(&[2.0, 0.5]);
        Envelope::Tube(TubeEnvelope {
            v_f,
            v0: v_f,
            alpha,
            b_min: 50.0,
            n: 2,
            b,
            m_hat_diag: m,
            w_coef: 0.0,
            k_bar: [0.0; MAX_JOINTS],
            c_level: f64::INFINITY,
            covered: true,
        })
    }

    fn check(env: Envelope, accel: f64, lead: f64, nq: f64) -> EnvelopeCheck {
        EnvelopeCheck {
            envelope: env,
            margin: 0.5,
            noise_q: joint_vector(&[nq, nq]),
            noise_v: joint_vector(&[0.0, 0.0]),
            mu: joint_vector(&[10.0, 10.0]),
            accel: joint_vector(&[accel, accel]),
            lead_s: lead,
            n: 2,
        }
    }

    /// The start's acceleration bound is `ā_lim` at the plant's limit: equal where the daemon's
    /// limit is the plant's, larger by `N̄ (τ_plant − τ_max)` where the daemon clamps below it,
    /// infinite where the plant has no finite limit.
    #[test]
    fn the_start_acceleration_takes_the_plants_own_torque_limit() {
        let n_bar = nalgebra::DMatrix::from_row_slice(2, 2, &[2.0, 0.5, 0.5, 4.0]);
        let a_lim = [30.0, 40.0];
        let same = start_accel(&a_lim, &n_bar, &[10.0, 5.0], &[10.0, 5.0]);
        assert!(
            same[0] >= 30.0 && same[0] <= 30.0 * (1.0 + 1e-14) && same[1] >= 40.0 && same[1] <= 40.0 * (1.0 + 1e-14),
            "{same:?}"
        );
        let a = start_accel(&a_lim, &n_bar, &[20.0, 5.0], &[10.0, 5.0]);
        // Row 0: 30 + 2·10; row 1: 40 + 0.5·10; rounded up, never below.
        assert!(a[0] >= 50.0 && a[0] <= 50.0 * (1.0 + 1e-14), "{a:?}");
        assert!(a[1] >= 45.0 && a[1] <= 45.0 * (1.0 + 1e-14), "{a:?}");
        let inf = start_accel(&a_lim, &n_bar, &[f64::INFINITY, 5.0], &[10.0, 5.0]);
        assert!(inf.iter().all(|x| x.is_infinite()), "{inf:?}");
    }

    #[test]
    fn the_start_widens_the_errors_by_noise_and_the_plants_motion() {
        let e = joint_vector(&[0.01, 0.0]);
        let ed = joint_vector(&[0.1, 0.0]);
        let mut plain = check(tube(1e-4, 2.0), 0.0, 0.0, 0.0);
        plain.start(&e, &ed);
        let mut wide = check(tube(1e-4, 2.0), 50.0, 0.004, 1e-3);
        wide.start(&e, &ed);
        assert!(wide.bound(0.004) > plain.bound(0.0), "{} vs {}", wide.bound(0.004), plain.bound(0.0));
        // V̄0 = ½ m̂ e_s² + ½ b e² with e = 0.01, e_s = 0.1 + 10·0.01 = 0.2: ½·2·0.04 + ½·100·1e-4 = 0.045.
        let Envelope::Tube(t) = plain.envelope else { unreachable!() };
        assert!((t.v0 - 0.045).abs() < 1e-12, "{}", t.v0);
        // The envelope decays towards √(2V_f/b_min) and the clock starts L late.
        assert!(wide.bound(0.0) == wide.bound(0.004));
        assert!(plain.bound(10.0) < plain.bound(0.0));
        assert!((plain.bound(1e6) - (2.0 * 1e-4 / 50.0f64).sqrt()).abs() < 1e-12);
    }

    /// A tube envelope with the functional's weight and a level.
    fn tube_w(w_coef: f64, c_level: f64) -> Envelope {
        let Envelope::Tube(mut t) = tube(1e-4, 2.0) else { unreachable!() };
        t.w_coef = w_coef;
        t.k_bar[..2].copy_from_slice(&[30.0, 20.0]);
        t.c_level = c_level;
        Envelope::Tube(t)
    }

    #[test]
    fn the_start_adds_the_functional_of_the_window_before_it() {
        let (e, ed) = (joint_vector(&[0.01, 0.0]), joint_vector(&[0.1, 0.2]));
        let (accel, lead) = (50.0, 0.004);
        let mut c = check(tube_w(2e-3, 1e3), accel, lead, 0.0);
        c.start(&e, &ed);
        // V̄0 = ½Σ m̂ e_s² + ½Σ b e² at the widened errors, plus W̄0 = w_coef Σ K̄ (ā + μ ė')²,
        // ė' = |ė| + āL (DERIVATION.md §6 "The start").
        let Envelope::Tube(t) = c.envelope else { unreachable!() };
        let (mut v, mut w) = (0.0, 0.0);
        for i in 0..2 {
            let ed1 = ed[i] + accel * lead;
            let e1 = e[i] + ed[i] * lead + 0.5 * accel * lead * lead;
            let es = ed1 + 10.0 * e1;
            v += 0.5 * [2.0, 0.5][i] * es * es + 0.5 * [100.0, 50.0][i] * e1 * e1;
            w += [30.0, 20.0][i] * (accel + 10.0 * ed1).powi(2);
        }
        assert!((t.v0 - (v + 2e-3 * w)).abs() < 1e-12 * t.v0, "{} vs {} + {}", t.v0, v, 2e-3 * w);
        assert!(c.covered() && t.v0 <= 1e3);
    }

    #[test]
    fn a_start_beyond_the_level_is_not_covered_and_never_faults() {
        let (e, ed) = (joint_vector(&[0.05, 0.05]), joint_vector(&[0.5, 0.5]));
        let mut c = check(tube_w(1e-3, 0.01), 0.0, 0.0, 0.0);
        c.start(&e, &ed);
        assert!(!c.covered());
        assert!(!c.exceeded(1e3, 0.0) && !c.exceeded(f64::NAN, 1.0));
        // Re-based again on a start within the level: covered, and the check faults again.
        c.start(&joint_vector(&[0.0, 0.0]), &joint_vector(&[0.0, 0.0]));
        assert!(c.covered());
        assert!(c.exceeded(1e3, 0.0) && c.exceeded(f64::NAN, 1.0) && !c.exceeded(0.0, 0.0));
        // Theorem 1's envelope covers every start.
        let mut p = check(Envelope::Paper { gamma0: 1.0, v_f: 0.01, v0: 0.0, eps: 2.0, sigma_max: 4.0 }, 0.0, 0.0, 0.0);
        p.start(&e, &ed);
        assert!(p.covered());
    }

    #[test]
    fn the_limit_adds_the_margin_and_the_noise() {
        let c = check(tube(1e-4, 2.0), 0.0, 0.0, 3e-3);
        let nq = (2.0 * 9e-6f64).sqrt();
        // (1 + margin) √(2V_f/b_min) + ‖n_q‖.
        assert!((c.limit(1e6) - (1.5 * (2.0 * 1e-4 / 50.0f64).sqrt() + nq)).abs() < 1e-12);
    }

    #[test]
    fn the_paper_envelope_rebases_on_the_norms() {
        let env = Envelope::Paper { gamma0: 1.0, v_f: 0.01, v0: 0.0, eps: 2.0, sigma_max: 4.0 };
        let mut c = check(env, 0.0, 0.0, 0.0);
        c.start(&joint_vector(&[0.3, 0.4]), &joint_vector(&[0.0, 0.0]));
        // ‖e‖ = 0.5, e_s = Λe = (3, 4), ‖e_s‖ = 5: V(0) = ½·4·25 + ½·2·0.25 = 50.25.
        let Envelope::Paper { v0, .. } = c.envelope else { unreachable!() };
        assert!((v0 - 50.25).abs() < 1e-12);
        assert!((c.bound(0.0) - (2.0 * 50.25 / 2.0f64).sqrt()).abs() < 1e-12);
    }
}
