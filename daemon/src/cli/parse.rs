//! Parsing helpers for command-line values, with errors that name the option.
use anyhow::{Context, Result, anyhow};

/// Parses `a,b,c` into numbers; `option` names the flag in errors.
pub fn numbers(option: &str, text: &str) -> Result<Vec<f64>> {
    if text.trim().is_empty() {
        return Ok(Vec::new());
    }
    text.split(',')
        .map(|s| {
            let s = s.trim();
            let v: f64 =
                s.parse().map_err(|_| anyhow!("{option}: expected comma-separated numbers, '{s}' is not a number"))?;
            if !v.is_finite() {
                return Err(anyhow!("{option}: expected finite numbers, got '{s}'"));
            }
            Ok(v)
        })
        .collect()
}

/// Parses `JOINT=VALUE`.
pub fn lock(text: &str) -> Result<(String, f64)> {
    let (j, v) = text.split_once('=').ok_or_else(|| anyhow!("--lock {text}: expected JOINT=VALUE"))?;
    let v: f64 = v.trim().parse().with_context(|| format!("--lock {text}: '{v}' is not a number"))?;
    Ok((j.trim().to_string(), v))
}
