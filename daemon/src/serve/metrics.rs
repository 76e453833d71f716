//! What the control thread measures, in fixed-bound hdrhistograms (recording never
//! allocates), double-buffered through a pair of bounded channels: the control thread swaps
//! its full set for an empty one, never waiting, and a normal thread accumulates and writes.
use hdrhistogram::Histogram;
use serde_json::{Value, json};
use std::fmt::Write as _;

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
        let mk = || Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("histogram bounds");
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

/// Percentiles in µs of one histogram.
pub fn percentiles_us(h: &Histogram<u64>) -> Value {
    if h.is_empty() {
        return json!({"count": 0});
    }
    let us = |v: u64| v as f64 / 1000.0;
    json!({
        "count": h.len(),
        "p50": us(h.value_at_quantile(0.5)),
        "p99": us(h.value_at_quantile(0.99)),
        "p999": us(h.value_at_quantile(0.999)),
        "p9999": us(h.value_at_quantile(0.9999)),
        "max": us(h.max()),
        "mean": h.mean() / 1000.0,
    })
}

/// The percentile distribution in HdrHistogram's `.hgrm` text format (values in µs), which
/// HdrHistogram's plotters read.
pub fn hgrm(h: &Histogram<u64>) -> String {
    let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
    if h.is_empty() {
        return s;
    }
    for v in h.iter_quantiles(1) {
        let q = v.quantile_iterated_to();
        let inv = if q < 1.0 { format!("{:.2}", 1.0 / (1.0 - q)) } else { String::new() };
        let _ = writeln!(
            s,
            "{:12.3} {:2.12} {:10} {:14}",
            v.value_iterated_to() as f64 / 1000.0,
            q,
            v.count_since_last_iteration(),
            inv
        );
    }
    let _ = writeln!(
        s,
        "#[Mean    = {:12.3}, StdDeviation   = {:12.3}]\n#[Max     = {:12.3}, Total count    = {:12}]\n#[Buckets = {:12}, SubBuckets     = {:12}]",
        h.mean() / 1000.0,
        h.stdev() / 1000.0,
        h.max() as f64 / 1000.0,
        h.len(),
        h.buckets(),
        h.distinct_values()
    );
    s
}
