//! Faults injected on purpose, for tests: a dropped state, a delayed torque path, a freeze,
//! a NaN in a state.
use anyhow::{Result, anyhow};
use std::collections::BTreeMap;

/// The faults of a run, keyed by the seq at which each strikes.
#[derive(Debug, Default, Clone)]
pub struct Faults {
    /// States not published.
    pub drop: Vec<u64>,
    /// States published with q[0] = NaN (flag FAULT_INJECTED).
    pub nan: Vec<u64>,
    /// The torque path of a state delayed by this many µs (answers seen only after).
    pub delay_us: BTreeMap<u64, u64>,
    /// The plant frozen for this many ms from this seq (no state published).
    pub freeze_ms: BTreeMap<u64, u64>,
}

/// Parses `SEQ:VALUE`.
pub fn seq_value(option: &str, text: &str) -> Result<(u64, u64)> {
    let (s, v) = text.split_once(':').ok_or_else(|| anyhow!("{option} {text}: expected SEQ:VALUE, e.g. 100:2000"))?;
    let s = s.trim().parse().map_err(|_| anyhow!("{option} {text}: '{s}' is not a sequence number"))?;
    let v = v.trim().parse().map_err(|_| anyhow!("{option} {text}: '{v}' is not a whole number"))?;
    Ok((s, v))
}
