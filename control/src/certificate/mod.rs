//! The certificates of the paper's law: an ultimate bound on the tracking error, and an
//! envelope at every instant, valid for every plant of the declared box.
//!
//! * [`paper`]: Theorem 1 of the paper, as repaired in DESIGN.md — global suprema of the model
//!   mismatch, continuous time.
//! * [`tube`]: the sampled-data tube certificate (`sampled-tube`): the mismatch bounded in a tube
//!   around the desired trajectory, the hold of each torque over the period plus the latency
//!   inside the proof, torque limits and sensor noise inside the claim. Its derivation, every
//!   inequality, is `DERIVATION.md` in this folder.
//!
//! Both are always computed and reported side by side; [`best`] picks the one the daemon, the
//! campaign and the demo check against.
pub mod paper;
pub mod quantities;
pub mod refine;
pub mod tube;

pub use paper::*;
pub mod design;

/// `x` for a person to read: fixed-point with `prec` decimals, or in scientific notation with four
/// when it is huge (≥ 10⁷) or tiny (below 10⁻⁴, not 0), where fixed point prints twenty digits
/// or only zeros. `∞` for infinities.
pub fn figure(x: f64, prec: usize) -> String {
    if x.is_infinite() {
        (if x > 0.0 { "∞" } else { "−∞" }).into()
    } else if x.abs() >= 1e7 || (x != 0.0 && x.abs() < 1e-4) {
        format!("{x:.4e}")
    } else {
        format!("{x:.prec$}")
    }
}

/// `e^(−rate·t)` enclosed ([`rmc_enclosure::Interval::exp`]) for `t ≥ 0`. Once `rate·t ≥ 56`
/// (its lower end) it is `[0, 4.79·10⁻²⁵]` (`e^(−56) = 4.7809·10⁻²⁵`) without evaluating the
/// exponential: an envelope past its transient costs the daemon's control thread nothing (an
/// enclosed `exp` is ~0.4 µs). At `t = ∞` it is 0 for a positive rate, and `None` otherwise (no
/// decay rate, no limit claimed: for a zero rate the limit is 1, but no envelope claims one).
/// `None` only at `t = ∞`; a NaN rate gives an enclosure with an infinite end (a bound of ∞).
/// Allocates nothing.
pub fn decay_factor(rate: f64, t: f64) -> Option<rmc_enclosure::Interval> {
    use rmc_enclosure::Interval;
    if t == f64::INFINITY {
        return (rate > 0.0).then_some(Interval::ZERO);
    }
    let a = Interval::point(rate).mul_f(t.max(0.0));
    if a.lo() >= 56.0 {
        return Some(Interval::new(0.0, 4.79e-25).unwrap_or(Interval::ZERO));
    }
    Some((-a).exp())
}

/// The envelope `‖e(t)‖ ≤ bound(t)` of a certificate, evaluated by the daemon every cycle (no
/// allocation, `Copy`).
// The tube variant carries per-joint arrays: boxing it would make the envelope allocate and
// stop being `Copy`, and the control thread copies it without allocating.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Envelope {
    /// Theorem 1's: `√(2V(t)/ε)`, `V(t) ≤ e^(−γ0 t)(V(0) − V_f) + V_f`.
    Paper {
        /// γ0 (1/s).
        gamma0: f64,
        /// V_f (J).
        v_f: f64,
        /// V(0) (J).
        v0: f64,
        /// ε.
        eps: f64,
        /// σmax(M), for V(0) from the errors at activation.
        sigma_max: f64,
    },
    /// The sampled-data tube certificate's (DERIVATION.md §6).
    Tube(tube::TubeEnvelope),
}

impl Envelope {
    /// The bound on `‖e(t)‖` (rad) at `t` (s) after activation.
    pub fn bound(&self, t: f64) -> f64 {
        match self {
            Envelope::Paper { gamma0, v_f, v0, eps, .. } => paper::envelope_at(*gamma0, *v_f, *v0, *eps, t),
            Envelope::Tube(t_env) => t_env.envelope(t),
        }
    }
    /// The ultimate bound (rad).
    pub fn ultimate(&self) -> f64 {
        self.bound(f64::INFINITY)
    }
    /// Re-bases the envelope on the errors when the law takes over a plant in motion: per joint
    /// bounds of `|e_i|`, `|e_s,i|` at the start, and — for the tube certificate, whose start
    /// `t0` comes after a window in which the plant moves under another torque — of `|ė_s,i|`
    /// over the window `[t0 − h, t0]`, for the functional `W(t0)` (DERIVATION.md §6 "The start";
    /// the daemon's `EnvelopeCheck::start` inflates the measured errors). Theorem 1's envelope
    /// ignores `es_rate`. No allocation.
    pub fn set_start(&mut self, e: &[f64], es: &[f64], es_rate: &[f64]) {
        match self {
            Envelope::Paper { v0, eps, sigma_max, .. } => {
                // Rounded up (interval sums of squares).
                let p = rmc_enclosure::Interval::point;
                let e2 = e.iter().fold(rmc_enclosure::Interval::ZERO, |s, x| s + p(*x).sqr());
                let es2 = es.iter().fold(rmc_enclosure::Interval::ZERO, |s, x| s + p(*x).sqr());
                *v0 = (p(*sigma_max) * es2 + p(*eps) * e2).mul_f(0.5).hi();
            }
            Envelope::Tube(t_env) => t_env.rebase(e, es, es_rate),
        }
    }
    /// The envelope covers its start: Theorem 1's always (global bounds); the tube
    /// certificate's when `V̄0 ≤ c_level` (its constants hold only on `{V ≤ c_level}`).
    pub fn covered(&self) -> bool {
        match self {
            Envelope::Paper { .. } => true,
            Envelope::Tube(t_env) => t_env.covered,
        }
    }
}

/// One certificate as reported (`rmcd bound`, the JSON's `certificates`).
#[derive(Clone, Debug, PartialEq)]
pub struct Summary {
    /// `paper` (Theorem 1) or `sampled-tube`.
    pub name: &'static str,
    /// The certificate holds (every condition and check).
    pub feasible: bool,
    /// Its model bounds are guaranteed (enclosures), not estimated.
    pub guaranteed: bool,
    /// Ultimate bound on ‖e‖ (rad).
    pub e_bound: f64,
    /// Ultimate bound on ‖e_s‖ (rad/s).
    pub es_bound: f64,
    /// The period and the latency are inside the bound.
    pub sampled_data: bool,
    /// The law's torque provably stays within the limits.
    pub torque_limits_ok: bool,
    /// The tube's half-widths (rad), where the certificate has one.
    pub tube_radius: Option<Vec<f64>>,
    /// Its envelope.
    pub envelope: Envelope,
    /// What limits it, what failed, what the user should know.
    pub notes: Vec<String>,
}

impl Summary {
    /// The summary of Theorem 1's certificate.
    pub fn of_paper(c: &Certificate) -> Summary {
        Summary {
            name: "paper",
            feasible: c.feasible,
            guaranteed: c.guaranteed,
            e_bound: c.e_bound,
            es_bound: c.es_bound,
            sampled_data: false,
            torque_limits_ok: false,
            tube_radius: None,
            envelope: Envelope::Paper {
                gamma0: c.gamma[0],
                v_f: c.v_f,
                v0: c.v0,
                eps: c.epsilon,
                sigma_max: c.sigma.1,
            },
            notes: c.warnings.clone(),
        }
    }
    /// The summary of the sampled-data tube certificate.
    pub fn of_tube(c: &tube::TubeCertificate, q: &tube::TubeQuantities, notes: Vec<String>) -> Summary {
        Summary {
            name: "sampled-tube",
            feasible: c.feasible,
            guaranteed: q.guaranteed && c.feasible,
            e_bound: c.e_bound,
            es_bound: c.es_bound,
            sampled_data: true,
            torque_limits_ok: c.torque_limits_ok,
            tube_radius: Some(c.tube_radius.clone()),
            envelope: Envelope::Tube(c.envelope),
            notes,
        }
    }
}

/// The certificate the daemon, the campaign and the demo check against: among the feasible
/// ones, guaranteed before estimated, then the sampled-data one (it covers the loop as run),
/// then the smallest bound. None when none is feasible.
pub fn best(all: &[Summary]) -> Option<&Summary> {
    all.iter().filter(|s| s.feasible).min_by(|a, b| {
        (!a.guaranteed, !a.sampled_data)
            .cmp(&(!b.guaranteed, !b.sampled_data))
            .then(a.e_bound.partial_cmp(&b.e_bound).unwrap_or(std::cmp::Ordering::Equal))
    })
}
