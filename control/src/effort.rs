//! Chatter and saturation of a torque sequence, per joint: the fraction of cycles at the
//! torque limit, and the rate of sign flips of the torque increment `Δτ_k = τ_k − τ_{k−1}`
//! (beyond a deadband: 0.1 % of the limit, and at least 1 % of the joint's peak `|τ_i|` so far,
//! so that sensor noise rippling a smooth torque by a hair is not called chatter). A smooth tracking torque flips its increment
//! twice per period of the motion (a rate near 0); a bang-bang limit cycle flips nearly every
//! cycle (a rate near 1). A run is flagged when a joint flips on more than 20 % of its cycles
//! (chatter) or sits at its limit on more than 1 % (saturation): never "good tracking".
//! Allocation-free: the control thread runs it every cycle.
use rmc_dynamics::{JointVector, MAX_JOINTS};

/// Chatter above this flip rate.
pub const CHATTER_RATE: f64 = 0.2;
/// Saturation above this fraction of cycles at the limit.
pub const SATURATION_FRACTION: f64 = 0.01;

/// Counts saturation and increment sign flips.
#[derive(Clone, Copy, Debug)]
pub struct EffortMeter {
    n: usize,
    limit: [f64; MAX_JOINTS],
    last: [f64; MAX_JOINTS],
    sign: [i8; MAX_JOINTS],
    at_limit: [u64; MAX_JOINTS],
    flips: [u64; MAX_JOINTS],
    peak: [f64; MAX_JOINTS],
    cycles: u64,
}

/// The deadband as a fraction of the torque limit.
pub const BAND_OF_LIMIT: f64 = 1e-3;
/// The deadband as a fraction of the peak torque so far.
pub const BAND_OF_PEAK: f64 = 1e-2;

/// What an [`EffortMeter`] saw, per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Effort {
    /// Cycles counted.
    pub cycles: u64,
    /// Fraction of cycles with `|τ_i| ≥ 99.5 %` of the limit.
    pub saturated: Vec<f64>,
    /// Fraction of cycles where `Δτ_i` changed sign (each side beyond the deadband).
    pub flip_rate: Vec<f64>,
}

impl Effort {
    /// The joints that chatter (flip rate over [`CHATTER_RATE`]), 0-based.
    pub fn chattering(&self) -> Vec<usize> {
        (0..self.flip_rate.len()).filter(|&i| self.flip_rate[i] > CHATTER_RATE).collect()
    }
    /// The joints that saturate (over [`SATURATION_FRACTION`] of cycles at the limit), 0-based.
    pub fn saturating(&self) -> Vec<usize> {
        (0..self.saturated.len()).filter(|&i| self.saturated[i] > SATURATION_FRACTION).collect()
    }
    /// Neither chatter nor saturation.
    pub fn smooth(&self) -> bool {
        self.chattering().is_empty() && self.saturating().is_empty()
    }
    /// A one-line verdict for reports.
    pub fn verdict(&self) -> String {
        let list = |v: Vec<usize>| v.iter().map(|i| (i + 1).to_string()).collect::<Vec<_>>().join(", ");
        match (self.chattering(), self.saturating()) {
            (c, s) if c.is_empty() && s.is_empty() => "smooth: no chatter, nothing pinned at a limit".into(),
            (c, s) => {
                let mut parts = Vec::new();
                if !c.is_empty() {
                    parts.push(format!(
                        "CHATTER on joint(s) {} (the torque increment flips sign on > 20 % of cycles)",
                        list(c)
                    ));
                }
                if !s.is_empty() {
                    parts.push(format!("SATURATION on joint(s) {} (at the torque limit on > 1 % of cycles)", list(s)));
                }
                parts.join("; ")
            }
        }
    }
}

impl EffortMeter {
    /// For `n` joints with these torque limits (N·m; infinite: no limit, the deadband then
    /// follows the peak torque alone).
    pub fn new(limits: &[f64], n: usize) -> EffortMeter {
        let mut limit = [f64::INFINITY; MAX_JOINTS];
        for (l, x) in limit.iter_mut().zip(limits.iter().take(n)) {
            *l = *x;
        }
        EffortMeter {
            n: n.min(MAX_JOINTS),
            limit,
            last: [f64::NAN; MAX_JOINTS],
            sign: [0; MAX_JOINTS],
            at_limit: [0; MAX_JOINTS],
            flips: [0; MAX_JOINTS],
            peak: [0.0; MAX_JOINTS],
            cycles: 0,
        }
    }

    /// One cycle's torque.
    #[inline]
    pub fn push(&mut self, tau: &JointVector) {
        self.cycles += 1;
        for i in 0..self.n {
            let t = tau[i];
            let lim = self.limit[i];
            if lim.is_finite() && t.abs() >= 0.995 * lim {
                self.at_limit[i] += 1;
            }
            if t.is_finite() {
                self.peak[i] = self.peak[i].max(t.abs());
            }
            let of_limit = if lim.is_finite() { BAND_OF_LIMIT * lim } else { 0.0 };
            let band = of_limit.max(BAND_OF_PEAK * self.peak[i]).max(1e-6);
            if self.last[i].is_finite() {
                let d = t - self.last[i];
                let s: i8 = if d > band {
                    1
                } else if d < -band {
                    -1
                } else {
                    0
                };
                if s != 0 {
                    if self.sign[i] != 0 && s != self.sign[i] {
                        self.flips[i] += 1;
                    }
                    self.sign[i] = s;
                }
            }
            self.last[i] = t;
        }
    }

    /// Forgets the previous torque (a gap in the sequence: the next increment is not one).
    pub fn break_sequence(&mut self) {
        self.last = [f64::NAN; MAX_JOINTS];
        self.sign = [0; MAX_JOINTS];
    }

    /// What it saw.
    pub fn effort(&self) -> Effort {
        let c = self.cycles.max(1) as f64;
        Effort {
            cycles: self.cycles,
            saturated: (0..self.n).map(|i| self.at_limit[i] as f64 / c).collect(),
            flip_rate: (0..self.n).map(|i| self.flips[i] as f64 / c).collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rmc_dynamics::joint_vector;

    #[test]
    fn a_smooth_torque_is_smooth_and_a_bang_bang_one_is_not() {
        let mut smooth = EffortMeter::new(&[12.0, 12.0], 2);
        let mut bang = EffortMeter::new(&[12.0, 12.0], 2);
        for k in 0..10_000 {
            let t = k as f64 * 1e-3;
            smooth.push(&joint_vector(&[3.0 * (2.0 * std::f64::consts::PI * 0.4 * t).sin(), 1.0]));
            let b = if k % 2 == 0 { 12.0 } else { -12.0 };
            bang.push(&joint_vector(&[1.0, b]));
        }
        let s = smooth.effort();
        assert!(s.smooth(), "{s:?}");
        assert!(s.flip_rate[0] < 0.002, "two flips per period of 2.5 s: {}", s.flip_rate[0]);
        let b = bang.effort();
        assert_eq!((b.chattering(), b.saturating()), (vec![1], vec![1]));
        assert!(b.flip_rate[1] > 0.99 && b.saturated[1] == 1.0);
        assert!(b.verdict().contains("CHATTER on joint(s) 2") && b.verdict().contains("SATURATION on joint(s) 2"));
    }

    #[test]
    fn increments_inside_the_deadband_are_not_flips() {
        let mut m = EffortMeter::new(&[100.0], 1);
        for k in 0..1000 {
            m.push(&joint_vector(&[5.0 + if k % 2 == 0 { 0.05 } else { -0.05 }]));
        }
        assert_eq!(m.effort().flip_rate[0], 0.0, "±0.05 N·m is inside 0.1 % of 100 N·m");
    }

    #[test]
    fn without_a_limit_the_band_follows_the_peak_torque() {
        // No limit: a ripple of 0.2 % of a 5 N·m torque is noise, one of 10 % is chatter.
        let mut hair = EffortMeter::new(&[f64::INFINITY], 1);
        let mut wide = EffortMeter::new(&[f64::INFINITY], 1);
        for k in 0..1000 {
            let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
            hair.push(&joint_vector(&[5.0 + 0.01 * sign]));
            wide.push(&joint_vector(&[5.0 + 0.5 * sign]));
        }
        assert_eq!(hair.effort().flip_rate[0], 0.0);
        assert!(wide.effort().flip_rate[0] > 0.99 && !wide.effort().smooth());
    }
}
