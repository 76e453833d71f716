//! `rmcd export`: a recording (`cycles.mcap` of `rmcd serve --out`, `truth.mcap` of
//! `rmc-sim --record`) as CSV for spreadsheets — the same columns, the same numbers (shortest
//! round-trip form) as the `cycles.csv` / `truth.csv` written beside it, so the export of a
//! complete recording is that file byte for byte.
use anyhow::{Context, Result, anyhow, bail};
use clap::Args;
use std::io::Write;
use std::path::PathBuf;

/// Arguments of `rmcd export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The MCAP recording (cycles.mcap or truth.mcap).
    #[arg(value_name = "FILE.mcap")]
    pub input: PathBuf,
    /// Write the CSV here (default: standard output).
    #[arg(long, short, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// The CSV text of an MCAP recording (`origin` names it in errors) and, when the file was cut
/// short by a killed writer, why.
pub fn to_csv(bytes: &[u8], origin: &str) -> Result<(String, Option<String>)> {
    let schema = rmc_recording::schema_of(bytes)
        .ok_or_else(|| anyhow!("{origin}: expected an MCAP recording of rmcd or rmc-sim (no schema found)"))?;
    let mut out = String::new();
    if schema == rmcd::record::SPEC.schema {
        let rec = rmcd::record::parse_mcap(bytes, origin)?;
        out += &rmcd::record::csv_header(rec.n);
        out.push('\n');
        for r in &rec.rows {
            rmcd::record::format_csv_line(r, rec.n, &mut out);
        }
        let cut =
            (rec.torn > 0).then(|| format!("cut short after {} messages (its writer was killed)", rec.rows.len()));
        Ok((out, cut))
    } else if schema == rmc_recording::truth::SPEC.schema {
        let spec = &rmc_recording::truth::SPEC;
        let m = rmc_recording::read_mcap(bytes, spec, origin)?;
        let n = m.rows.first().map_or(0, |(_, v)| v[3].joints().len());
        out += &rmc_recording::csv::header(spec, n);
        out.push('\n');
        let mut refs = Vec::new();
        for (i, (_, v)) in m.rows.iter().enumerate() {
            refs.clear();
            for (f, x) in spec.fields.iter().zip(v) {
                refs.push(match x {
                    rmc_recording::Owned::U64(u) => rmc_recording::Value::U64(*u),
                    rmc_recording::Owned::U32(u) => rmc_recording::Value::U32(*u),
                    rmc_recording::Owned::Bool(b) => rmc_recording::Value::Bool(*b),
                    rmc_recording::Owned::F64(x) => rmc_recording::Value::F64(*x),
                    rmc_recording::Owned::Joints(j) => {
                        if j.len() != n {
                            bail!("{origin}: message {i}: {}: expected {n} joints, got {}", f.name, j.len());
                        }
                        rmc_recording::Value::Joints(j)
                    }
                });
            }
            rmc_recording::csv::write_values(&refs, &mut out);
            out.push('\n');
        }
        Ok((out, m.cut))
    } else {
        bail!(
            "{origin}: schema {schema}: expected {} (rmcd serve's cycles.mcap) or {} (rmc-sim's truth.mcap)",
            rmcd::record::SPEC.schema,
            rmc_recording::truth::SPEC.schema
        )
    }
}

/// Runs `rmcd export`.
pub fn run(a: &ExportArgs) -> Result<()> {
    let origin = a.input.display().to_string();
    let bytes = std::fs::read(&a.input).with_context(|| format!("{origin}: cannot read the file"))?;
    let (csv, cut) = to_csv(&bytes, &origin)?;
    match &a.out {
        Some(p) => std::fs::write(p, &csv).with_context(|| format!("--out {}: cannot write the file", p.display()))?,
        None => {
            let mut o = std::io::stdout().lock();
            o.write_all(csv.as_bytes()).context("writing the CSV to standard output")?;
            o.flush()?;
        }
    }
    if let Some(why) = cut {
        rmcd::log_warn!("{origin}: {why}; exported what it holds");
    }
    Ok(())
}
