//! Latency figures shared by `rmc-sim`, `rmcd` and the benchmarks: histograms with fixed
//! bounds (recording never allocates), percentile summaries in µs, and HdrHistogram's `.hgrm`
//! percentile-distribution text format, written and read back.
use hdrhistogram::Histogram;
pub use rmc_summary::Percentiles;
use serde_json::Value;
use std::fmt::Write as _;

/// Largest value a histogram holds (ns): 60 s. Larger values saturate.
pub const MAX_NS: u64 = 60_000_000_000;

/// A histogram of ns from 1 ns to [`MAX_NS`] at 3 significant digits.
pub fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, MAX_NS, 3).expect("constant, valid histogram bounds")
}

/// Percentiles in µs of a histogram of ns: `count`, `min`, `p50`, `p90`, `p99`, `p999`,
/// `p9999`, `max`, `mean` (only `count` when empty), as the summaries carry them.
pub fn percentiles(h: &Histogram<u64>) -> Percentiles {
    if h.is_empty() {
        return Percentiles::default();
    }
    let us = |v: u64| Some(v as f64 / 1000.0);
    Percentiles {
        count: h.len(),
        min: us(h.min()),
        p50: us(h.value_at_quantile(0.5)),
        p90: us(h.value_at_quantile(0.9)),
        p99: us(h.value_at_quantile(0.99)),
        p999: us(h.value_at_quantile(0.999)),
        p9999: us(h.value_at_quantile(0.9999)),
        max: us(h.max()),
        mean: Some(h.mean() / 1000.0),
    }
}

/// [`percentiles`] as JSON.
pub fn percentiles_us(h: &Histogram<u64>) -> Value {
    serde_json::to_value(percentiles(h)).unwrap_or(Value::Null)
}

/// The percentile distribution in HdrHistogram's `.hgrm` text format (values in µs), which
/// HdrHistogram's plotters read.
pub fn hgrm(h: &Histogram<u64>) -> String {
    let mut s = String::from("       Value     Percentile TotalCount 1/(1-Percentile)\n\n");
    if h.is_empty() {
        return s;
    }
    for v in h.iter_quantiles(5) {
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

/// One row of a `.hgrm` file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HgrmRow {
    /// Value (the file's unit, µs for rmc's files).
    pub value: f64,
    /// Quantile in [0, 1].
    pub quantile: f64,
    /// Samples since the previous row.
    pub count: u64,
}

/// Reads the rows of a `.hgrm` percentile distribution; `Err` names the line that is not one.
pub fn parse_hgrm(text: &str) -> Result<Vec<HgrmRow>, String> {
    let mut rows = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') || t.starts_with("Value") {
            continue;
        }
        let mut f = t.split_whitespace();
        let parse = |s: Option<&str>| s.and_then(|s| s.parse::<f64>().ok());
        match (parse(f.next()), parse(f.next()), f.next().and_then(|s| s.parse::<u64>().ok())) {
            (Some(value), Some(quantile), Some(count)) if (0.0..=1.0).contains(&quantile) => {
                rows.push(HgrmRow { value, quantile, count })
            }
            _ => return Err(format!("line {}: expected `value percentile count [1/(1-p)]`, got {t:?}", i + 1)),
        }
    }
    Ok(rows)
}

/// Bins a histogram of ns into the given edges (µs): counts of values in `[edges[i], edges[i+1])`;
/// values below the first edge land in the first bin, above the last in the last.
pub fn bin_counts_us(h: &Histogram<u64>, edges_us: &[f64]) -> Vec<u64> {
    let n = edges_us.len().saturating_sub(1);
    let mut out = vec![0u64; n];
    if n == 0 {
        return out;
    }
    for v in h.iter_recorded() {
        let us = h.median_equivalent(v.value_iterated_to()) as f64 / 1000.0;
        let i = edges_us.partition_point(|&e| e <= us).saturating_sub(1).min(n - 1);
        out[i] += v.count_at_value();
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hgrm_round_trips_through_the_parser() {
        let mut h = histogram();
        for i in 1..=10_000u64 {
            h.record(i * 1000).unwrap();
        }
        let rows = parse_hgrm(&hgrm(&h)).unwrap();
        assert!(rows.len() > 40, "{}", rows.len());
        let total: u64 = rows.iter().map(|r| r.count).sum();
        assert_eq!(total, 10_000);
        let p50 = rows.iter().find(|r| r.quantile >= 0.5).unwrap().value;
        assert!((p50 - 5000.0).abs() < 10.0, "{p50}");
        assert!(rows.windows(2).all(|w| w[1].quantile >= w[0].quantile));
        assert!(parse_hgrm("  12.0 x 3\n").unwrap_err().contains("line 1"));
    }

    #[test]
    fn percentiles_and_bins() {
        let mut h = histogram();
        for v in [1_000u64, 2_000, 3_000, 100_000] {
            h.record(v).unwrap();
        }
        let p = percentiles_us(&h);
        assert_eq!(p["count"], 4);
        assert!((p["max"].as_f64().unwrap() - 100.0).abs() < 0.1);
        let c = bin_counts_us(&h, &[0.5, 2.5, 50.0, 200.0]);
        assert_eq!(c, vec![2, 1, 1]);
        assert_eq!(percentiles_us(&histogram())["count"], 0);
    }
}
