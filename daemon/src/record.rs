//! The per-cycle record: one fixed-size [`CycleRecord`] per cycle, copied by the control thread
//! into a preallocated ring and written by a non-real-time thread as `cycles.csv`. This module
//! is the one definition both ends use: the writer (`rmcd serve`) and every reader (the demo's
//! analysis, the tests).
//!
//! `cycles.csv`: a header line, then one line per cycle:
//! `seq,stamp_ns,state,q1..qn,qd1..qdn,q_des1..q_desn,tau1..taun,state_age_ns,compute_ns,publish_ns,response_ns,crc32`.
//! Units: rad (or m), rad/s (or m/s), N·m (or N), ns. `state` is the lifecycle (0 inactive,
//! 1 active, 2 fault); `q_des` is `NaN` where the law was not active (no desired state then).
//! `crc32` is the CRC-32 (IEEE) of the line's bytes before its last comma, in 8 hex digits. A
//! writer killed mid-record leaves a last line without its newline; a cut inside a number could
//! still parse as a shorter number, so a line counts only with its newline **and** its CRC: a
//! torn last line is detected and counted, a corrupt line elsewhere is an error naming it.
use anyhow::{Result, anyhow, bail};
use ipc_types::MAX_JOINTS;
use std::fmt::Write as _;

/// One cycle, for the per-cycle recording (fixed size, copied into a preallocated ring).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleRecord {
    /// State seq.
    pub seq: u64,
    /// State publish stamp (ns, `CLOCK_MONOTONIC`).
    pub stamp_ns: u64,
    /// Lifecycle (0 inactive, 1 active, 2 fault).
    pub state: u32,
    /// Measured q (rad or m).
    pub q: [f64; MAX_JOINTS],
    /// Measured q̇ (rad/s or m/s).
    pub qd: [f64; MAX_JOINTS],
    /// Desired q_d (rad or m); NaN when the law was not active.
    pub q_des: [f64; MAX_JOINTS],
    /// τ sent (N·m or N).
    pub tau: [f64; MAX_JOINTS],
    /// State age, compute, publish, response (ns).
    pub timing_ns: [u64; 4],
}

impl Default for CycleRecord {
    fn default() -> Self {
        Self {
            seq: 0,
            stamp_ns: 0,
            state: 0,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
            q_des: [f64::NAN; MAX_JOINTS],
            tau: [0.0; MAX_JOINTS],
            timing_ns: [0; 4],
        }
    }
}

/// The file name of the CSV record in a `--out` folder.
pub const CSV_FILE: &str = "cycles.csv";

const VECTORS: [&str; 4] = ["q", "qd", "q_des", "tau"];
const TIMINGS: [&str; 4] = ["state_age_ns", "compute_ns", "publish_ns", "response_ns"];

/// The header line (without newline) for `n` joints.
pub fn csv_header(n: usize) -> String {
    let mut h = String::from("seq,stamp_ns,state");
    for name in VECTORS {
        for i in 1..=n {
            let _ = write!(h, ",{name}{i}");
        }
    }
    for t in TIMINGS {
        let _ = write!(h, ",{t}");
    }
    h + ",crc32"
}

/// CRC-32 (IEEE) of a line's content.
fn crc(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Appends the line of `r` (its CRC and newline included) for `n` joints to `out`.
pub fn format_csv_line(r: &CycleRecord, n: usize, out: &mut String) {
    let start = out.len();
    let _ = write!(out, "{},{},{}", r.seq, r.stamp_ns, r.state);
    for v in [&r.q, &r.qd, &r.q_des, &r.tau] {
        for x in &v[..n] {
            let _ = write!(out, ",{x:?}");
        }
    }
    for t in r.timing_ns {
        let _ = write!(out, ",{t}");
    }
    let c = crc(&out.as_bytes()[start..]);
    let _ = writeln!(out, ",{c:08x}");
}

/// A parsed `cycles.csv`.
#[derive(Debug, Clone, Default)]
pub struct CsvRecord {
    /// Joints.
    pub n: usize,
    /// Every complete, checked record, in file order.
    pub rows: Vec<CycleRecord>,
    /// A torn last line (the writer was killed mid-record): 0 or 1.
    pub torn: usize,
}

/// Parses `cycles.csv` (`origin` names it in errors): every line must have its newline, the
/// header's field count and a matching CRC; a last line that has not is torn (counted); any
/// other bad line is an error naming `origin:line`. Files written before the CRC column read
/// without the check.
pub fn parse_csv(text: &str, origin: &str) -> Result<CsvRecord> {
    let mut lines = text.split_inclusive('\n').peekable();
    let header = lines.next().ok_or_else(|| anyhow!("{origin}: empty, expected a header line"))?;
    let cols: Vec<&str> = header.trim_end().split(',').collect();
    let n = (1..).take_while(|i| cols.contains(&format!("q{i}").as_str())).count();
    if n == 0 || n > MAX_JOINTS {
        bail!("{origin}:1: expected a header with columns q1..qn (n ≤ {MAX_JOINTS}), got {}", header.trim_end());
    }
    let with_crc = cols.last() == Some(&"crc32");
    let expected = csv_header(n);
    let want: Vec<&str> = expected.split(',').collect();
    let body = if with_crc { &want[..] } else { &want[..want.len() - 1] };
    if cols != body {
        bail!("{origin}:1: expected the header {}, got {}", body.join(","), header.trim_end());
    }
    let mut out = CsvRecord { n, ..Default::default() };
    let mut line_no = 1;
    while let Some(line) = lines.next() {
        line_no += 1;
        let last = lines.peek().is_none();
        let fail =
            |what: String| -> Result<()> { if last { Ok(()) } else { Err(anyhow!("{origin}:{line_no}: {what}")) } };
        let Some(content) = line.strip_suffix('\n') else {
            out.torn += 1; // only the last line can lack its newline
            continue;
        };
        let content = content.strip_suffix('\r').unwrap_or(content);
        let fields: Vec<&str> = content.split(',').collect();
        if fields.len() != cols.len() {
            fail(format!("expected {} fields, got {}", cols.len(), fields.len()))?;
            out.torn += 1;
            continue;
        }
        if with_crc {
            let body_len = content.rfind(',').unwrap_or(0);
            let ok = u32::from_str_radix(fields[fields.len() - 1], 16)
                .is_ok_and(|c| c == crc(&content.as_bytes()[..body_len]));
            if !ok {
                fail("CRC mismatch: a corrupt record".into())?;
                out.torn += 1;
                continue;
            }
        }
        out.rows.push(parse_line(&fields, &cols, n).map_err(|e| anyhow!("{origin}:{line_no}: {e}"))?);
    }
    Ok(out)
}

fn parse_line(f: &[&str], cols: &[&str], n: usize) -> Result<CycleRecord> {
    let int =
        |i: usize| f[i].parse::<u64>().map_err(|_| anyhow!("column {}: expected an integer, got {:?}", cols[i], f[i]));
    let num =
        |i: usize| f[i].parse::<f64>().map_err(|_| anyhow!("column {}: expected a number, got {:?}", cols[i], f[i]));
    let mut r = CycleRecord { seq: int(0)?, stamp_ns: int(1)?, ..CycleRecord::default() };
    r.state = u32::try_from(int(2)?).map_err(|_| anyhow!("column state: expected 0, 1 or 2"))?;
    let mut i = 3;
    for v in [&mut r.q, &mut r.qd, &mut r.q_des, &mut r.tau] {
        for x in v.iter_mut().take(n) {
            *x = num(i)?;
            i += 1;
        }
    }
    for t in r.timing_ns.iter_mut() {
        *t = int(i)?;
        i += 1;
    }
    Ok(r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rec(seq: u64, active: bool) -> CycleRecord {
        let mut r = CycleRecord { seq, stamp_ns: 1_000 + seq, state: active as u32, ..CycleRecord::default() };
        for i in 0..2 {
            r.q[i] = 0.1 * seq as f64 + i as f64;
            r.qd[i] = -0.25;
            r.tau[i] = 12.5 * i as f64;
            if active {
                r.q_des[i] = r.q[i] - 1e-3;
            }
        }
        r.timing_ns = [1, 2, 3, 6];
        r
    }

    fn file(rows: &[CycleRecord]) -> String {
        let mut s = csv_header(2) + "\n";
        for r in rows {
            format_csv_line(r, 2, &mut s);
        }
        s
    }

    #[test]
    fn records_read_back_exactly() {
        let rows: Vec<_> = (0..50).map(|k| rec(k, k % 3 != 0)).collect();
        let p = parse_csv(&file(&rows), "x.csv").unwrap();
        assert_eq!((p.n, p.torn, p.rows.len()), (2, 0, 50));
        for (a, b) in p.rows.iter().zip(&rows) {
            assert_eq!(
                (a.seq, a.state, a.timing_ns, a.q[..2].to_vec()),
                (b.seq, b.state, b.timing_ns, b.q[..2].to_vec())
            );
            assert_eq!(a.q_des[0].is_nan(), b.state == 0, "q_des is NaN exactly where inactive");
        }
    }

    #[test]
    fn a_cut_anywhere_in_the_last_record_is_torn_never_misread() {
        let rows: Vec<_> = (0..20).map(|k| rec(k, true)).collect();
        let text = file(&rows);
        let last_start = text[..text.len() - 1].rfind('\n').unwrap() + 1;
        // Every cut strictly inside the last line (and just before its newline).
        for cut in last_start + 1..text.len() {
            let p = parse_csv(&text[..cut], "cut.csv").unwrap_or_else(|e| panic!("cut {cut}: {e}"));
            assert_eq!((p.torn, p.rows.len()), (1, 19), "cut at {cut}");
        }
        // A cut at a line boundary leaves whole records only.
        let p = parse_csv(&text[..last_start], "cut.csv").unwrap();
        assert_eq!((p.torn, p.rows.len()), (0, 19));
    }

    #[test]
    fn corruption_is_caught_by_the_crc() {
        let rows: Vec<_> = (0..5).map(|k| rec(k, true)).collect();
        let text = file(&rows);
        // A changed digit in the middle of the file: an error naming the line.
        let bad = text.replacen("0.2,", "0.3,", 1);
        assert_ne!(bad, text);
        let e = parse_csv(&bad, "bad.csv").unwrap_err().to_string();
        assert!(e.starts_with("bad.csv:4: CRC mismatch"), "{e}");
        // The same in the last line, with its newline: counted as torn (a crash mid-flush).
        let i = text[..text.len() - 1].rfind('\n').unwrap() + 1;
        let mut last = text.clone();
        last.replace_range(i..i + 1, "9");
        let p = parse_csv(&last, "x.csv").unwrap();
        assert_eq!((p.torn, p.rows.len()), (1, 4));
    }

    #[test]
    fn bad_files_are_errors_that_name_them() {
        assert!(parse_csv("", "e.csv").unwrap_err().to_string().starts_with("e.csv:"));
        assert!(parse_csv("seq,state\n", "h.csv").unwrap_err().to_string().starts_with("h.csv:1:"));
        let mut t = file(&[rec(0, true)]);
        t.push_str("1,2,x\n");
        t.push_str(&file(&[rec(2, true)])[csv_header(2).len() + 1..]);
        assert!(parse_csv(&t, "f.csv").unwrap_err().to_string().starts_with("f.csv:3: expected"));
    }

    #[test]
    fn files_without_the_crc_column_still_read() {
        let mut s = csv_header(2).trim_end_matches(",crc32").to_string() + "\n";
        let mut line = String::new();
        format_csv_line(&rec(3, true), 2, &mut line);
        s += &line[..line.rfind(',').unwrap()];
        s += "\n";
        let p = parse_csv(&s, "old.csv").unwrap();
        assert_eq!((p.rows.len(), p.rows[0].seq), (1, 3));
    }
}
