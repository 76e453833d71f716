//! What the control thread measures, in fixed-bound hdrhistograms (recording never
//! allocates), double-buffered through a pair of bounded channels: the control thread swaps
//! its full set for an empty one, never waiting, and a normal thread accumulates and writes.
//!
//! The response of a cycle (state published → torque published) is cut into phases, so that
//! a slow answer says where its time went: `state_age` (the plant's publication until the
//! control thread has the state: the plant's own send, the wait's detection), `compute` (the
//! screening, the law, the shaping), `send` (iceoryx2's loan, copy and delivery) and `notify`
//! (the command event's notification: a syscall, and on a virtual machine the interrupt that
//! wakes a blocked plant; none when the plant polls). `bookkeeping` is what the cycle does
//! after its torque is out (these histograms, the fault history, the record ring).
use hdrhistogram::Histogram;

/// The metrics of the control loop, all in ns.
pub const NAMES: [&str; 9] =
    ["state_age", "compute", "publish", "response", "wake_lateness", "period_jitter", "send", "notify", "bookkeeping"];

/// Indexes into [`NAMES`] and [`Metrics::h`].
pub mod id {
    /// State publication → the control thread has it.
    pub const STATE_AGE: usize = 0;
    /// Has the state → the command is stamped.
    pub const COMPUTE: usize = 1;
    /// Stamped → sent and notified (`send + notify`).
    pub const PUBLISH: usize = 2;
    /// State publication → command sent and notified.
    pub const RESPONSE: usize = 3;
    /// Periodic trigger: wake-up lateness against the clock.
    pub const WAKE_LATENESS: usize = 4;
    /// Periodic trigger: period jitter between wake-ups.
    pub const PERIOD_JITTER: usize = 5;
    /// iceoryx2's loan + copy + delivery of the command.
    pub const SEND: usize = 6;
    /// The command event's notification (when the plant does not poll).
    pub const NOTIFY: usize = 7;
    /// After the command is out: metrics, history, record ring.
    pub const BOOKKEEPING: usize = 8;
}

/// One set of histograms.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Indexed like [`NAMES`].
    pub h: [Histogram<u64>; 9],
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics { h: std::array::from_fn(|_| latency::histogram()) }
    }
}

impl Metrics {
    /// Records `v` ns into metric `i` (saturating at the bounds, no allocation).
    #[inline]
    pub fn record(&mut self, i: usize, v: u64) {
        self.h[i].saturating_record(v.max(1));
    }
    /// Adds another set.
    pub fn add(&mut self, o: &Metrics) {
        for (a, b) in self.h.iter_mut().zip(&o.h) {
            let _ = a.add(b);
        }
    }
    /// Empties every histogram.
    pub fn reset(&mut self) {
        for h in &mut self.h {
            h.reset();
        }
    }
}

pub use latency::{hgrm, percentiles_us};
