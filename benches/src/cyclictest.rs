//! The wake-up floor: cyclictest (Debian's `rt-tests`) on the daemon's CPU and priority, for
//! the same period and duration, read back from its histogram file into an hdrhistogram.
use anyhow::{Context, Result, anyhow};
use hdrhistogram::Histogram;
use std::path::Path;
use std::process::Command;

/// The largest latency cyclictest's histogram holds (µs); beyond it, overflows.
pub const HIST_MAX_US: u64 = 20_000;

/// Where cyclictest is, if installed.
pub fn find() -> Option<std::path::PathBuf> {
    std::env::var_os("PATH")?.to_str()?.split(':').map(|d| Path::new(d).join("cyclictest")).find(|p| p.is_file())
}

/// One cyclictest run.
#[derive(Debug)]
pub struct Cyclictest {
    /// Wake-up latencies (ns, 1 µs resolution); overflows recorded at their reported max.
    pub latency: Histogram<u64>,
    /// Samples beyond [`HIST_MAX_US`].
    pub overflows: u64,
    /// Largest latency (µs) cyclictest reported.
    pub max_us: u64,
}

/// Parses cyclictest's `--histfile` output (one thread): `bucket_us count` lines and the
/// `# Max Latencies:` / `# Histogram Overflows:` trailer.
pub fn parse_histfile(text: &str) -> Result<Cyclictest, String> {
    let mut h = rmc_latency::histogram();
    let (mut overflows, mut max_us) = (0u64, 0u64);
    for (i, line) in text.lines().enumerate() {
        let t = line.trim();
        if let Some(rest) = t.strip_prefix("# Max Latencies:") {
            max_us = rest.split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or(0);
        } else if let Some(rest) = t.strip_prefix("# Histogram Overflows:") {
            overflows = rest.split_whitespace().next().and_then(|v| v.parse().ok()).unwrap_or(0);
        } else if t.is_empty() || t.starts_with('#') {
            continue;
        } else {
            let mut f = t.split_whitespace();
            match (f.next().and_then(|v| v.parse::<u64>().ok()), f.next().and_then(|v| v.parse::<u64>().ok())) {
                (Some(us), Some(n)) => {
                    if n > 0 {
                        // A sample in bucket `us` lies in [us, us + 1) µs: record the middle.
                        h.saturating_record_n(us * 1000 + 500, n);
                    }
                }
                _ => return Err(format!("line {}: expected `latency_us count`, got {t:?}", i + 1)),
            }
        }
    }
    if overflows > 0 {
        h.saturating_record_n(max_us.max(HIST_MAX_US) * 1000, overflows);
    }
    Ok(Cyclictest { latency: h, overflows, max_us })
}

/// Runs cyclictest pinned to `cpu` at SCHED_FIFO `priority` with period `interval_us` for
/// `duration_s` (memory locked, one thread).
pub fn run(
    bin: &Path,
    cpu: usize,
    priority: u8,
    interval_us: u64,
    duration_s: f64,
    histfile: &Path,
) -> Result<Cyclictest> {
    let out = Command::new(bin)
        .args(["-m", "-q", "-t", "1"])
        .args(["-a", &cpu.to_string(), "-p", &priority.to_string(), "-i", &interval_us.to_string()])
        .args(["-D", &format!("{}", duration_s.ceil() as u64), "-h", &HIST_MAX_US.to_string()])
        .arg(format!("--histfile={}", histfile.display()))
        .output()
        .with_context(|| format!("running {}", bin.display()))?;
    if !out.status.success() {
        return Err(anyhow!(
            "cyclictest failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr).lines().last().unwrap_or("")
        ));
    }
    let text = std::fs::read_to_string(histfile).with_context(|| format!("reading {}", histfile.display()))?;
    parse_histfile(&text).map_err(|e| anyhow!("{}: {e}", histfile.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_histfile_reads_back() {
        let text = "# Histogram\n000010 000002\n000011 000000\n000020 000008\n# Total: 000000010\n# Min Latencies: 00010\n# Max Latencies: 25000\n# Histogram Overflows: 00001\n";
        let c = parse_histfile(text).unwrap();
        assert_eq!(c.latency.len(), 11);
        assert_eq!((c.overflows, c.max_us), (1, 25000));
        assert!((c.latency.value_at_quantile(0.5) as f64 - 20_500.0).abs() < 50.0);
        assert!(c.latency.max() >= 24_900_000);
        assert!(parse_histfile("12 x\n").unwrap_err().contains("line 1"));
    }
}
