//! What the control thread measures, in fixed-bound hdrhistograms (recording never
//! allocates), double-buffered through a pair of bounded channels: the control thread swaps
//! its full set for an empty one, never waiting, and a normal thread accumulates and writes.
use hdrhistogram::Histogram;

/// The metrics of the control loop, all in ns.
pub const NAMES: [&str; 6] = ["state_age", "compute", "publish", "response", "wake_lateness", "period_jitter"];

/// One set of histograms.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Indexed like [`NAMES`].
    pub h: [Histogram<u64>; 6],
}

impl Default for Metrics {
    fn default() -> Self {
        let mk = latency::histogram;
        Metrics { h: [mk(), mk(), mk(), mk(), mk(), mk()] }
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
