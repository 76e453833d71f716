//! The per-cycle record: one fixed-size [`CycleRecord`] per cycle, copied by the control thread
//! into a preallocated ring and written by a non-real-time thread as `cycles.csv`. This module
//! is the one definition both ends use: the writer (`rmcd serve`) and every reader (the demo's
//! analysis, the tests).
//!
//! `cycles.csv`: a header line, then one line per cycle:
//! `seq,stamp_ns,state,q1..qn,qd1..qdn,q_des1..q_desn,tau1..taun,state_age_ns,compute_ns,publish_ns,response_ns,crc32`.
//! Units: rad (or m), rad/s (or m/s), N·m (or N), ns. `state` is the lifecycle (0 inactive,
//! 1 active, 2 fault); `q_des` is `NaN` (CSV: the text `NaN`) in every cycle whose lifecycle was
//! not active, inactive or fault: the control loop fills it from the law only while active.
//! `crc32` is the CRC-32 (IEEE) of the line's bytes before its last comma, in 8 hex digits. A
//! writer killed mid-record leaves a last line without its newline; a cut inside a number could
//! still parse as a shorter number, so a line counts only with its newline **and** its CRC: a
//! torn last line is detected and counted, a corrupt line elsewhere is an error naming it.
use anyhow::{Context, Result, anyhow, bail};
use rmc_ipc_types::MAX_JOINTS;
use rmc_recording::{Field, Kind, Owned, Spec, Value};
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
    /// Desired q_d (rad or m); NaN in a cycle that was not active (inactive or fault).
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
/// The file name of the MCAP record in a `--out` folder.
pub const MCAP_FILE: &str = "cycles.mcap";

/// The fields of [`CycleRecord`], in file order, with their units: the one definition of the
/// CSV columns, the MCAP schema (`rmc_msgs/msg/Cycle`, ROS 2 `.msg` syntax, CDR encoding) and
/// both readers.
pub const FIELDS: [Field; 11] = [
    Field {
        name: "seq",
        kind: Kind::U64,
        unit: "1",
        doc: "sample number k of the state answered (the plant's count, from 0 per run)",
    },
    Field { name: "stamp_ns", kind: Kind::U64, unit: "ns", doc: "CLOCK_MONOTONIC when the plant published the state" },
    Field {
        name: "state",
        kind: Kind::U32,
        unit: "1",
        doc: "the daemon's lifecycle in this cycle: 0 inactive, 1 active, 2 fault",
    },
    Field { name: "q", kind: Kind::Joints, unit: "rad|m", doc: "measured joint positions" },
    Field { name: "qd", kind: Kind::Joints, unit: "rad/s|m/s", doc: "measured joint velocities" },
    Field {
        name: "q_des",
        kind: Kind::Joints,
        unit: "rad|m",
        doc: "desired joint positions; NaN where the law was not active",
    },
    Field { name: "tau", kind: Kind::Joints, unit: "N*m|N", doc: "torque (force) sent" },
    Field { name: "state_age_ns", kind: Kind::U64, unit: "ns", doc: "state publish to the control thread's wake-up" },
    Field {
        name: "compute_ns",
        kind: Kind::U64,
        unit: "ns",
        doc: "wake-up to the torque stamped (the law, safety, shaping)",
    },
    Field { name: "publish_ns", kind: Kind::U64, unit: "ns", doc: "torque stamped to sent and notified" },
    Field {
        name: "response_ns",
        kind: Kind::U64,
        unit: "ns",
        doc: "state publish to torque sent, the deadline's measure",
    },
];

/// The record kind of `cycles.mcap`: one message per cycle on `/rmc/<robot>/cycles`.
pub const SPEC: Spec = Spec {
    schema: "rmc_msgs/msg/Cycle",
    title: "One control cycle of rmcd serve: the state answered, the torque sent, the cycle's timing.",
    topic: "cycles",
    fields: &FIELDS,
};

impl CycleRecord {
    /// The record's values for `n` joints, in the order of [`FIELDS`].
    pub fn values(&self, n: usize) -> [Value<'_>; 11] {
        let t = self.timing_ns;
        [
            Value::U64(self.seq),
            Value::U64(self.stamp_ns),
            Value::U32(self.state),
            Value::Joints(&self.q[..n]),
            Value::Joints(&self.qd[..n]),
            Value::Joints(&self.q_des[..n]),
            Value::Joints(&self.tau[..n]),
            Value::U64(t[0]),
            Value::U64(t[1]),
            Value::U64(t[2]),
            Value::U64(t[3]),
        ]
    }

    /// The record of values read back (in the order of [`FIELDS`]); `Err` when a joint vector
    /// is longer than [`MAX_JOINTS`] or the vectors disagree on the joint count.
    pub fn from_values(v: &[Owned]) -> Result<(CycleRecord, usize)> {
        if v.len() != FIELDS.len() {
            bail!("expected {} fields, got {}", FIELDS.len(), v.len());
        }
        let n = v[3].joints().len();
        if n > MAX_JOINTS {
            bail!("q: expected at most {MAX_JOINTS} joints, got {n}");
        }
        let mut r = CycleRecord {
            seq: v[0].as_u64(),
            stamp_ns: v[1].as_u64(),
            state: v[2].as_u64() as u32,
            ..Default::default()
        };
        for (i, dst) in [&mut r.q, &mut r.qd, &mut r.q_des, &mut r.tau].into_iter().enumerate() {
            let src = v[3 + i].joints();
            if src.len() != n {
                bail!("{}: expected {n} joints (as q), got {}", FIELDS[3 + i].name, src.len());
            }
            dst[..n].copy_from_slice(src);
        }
        for (k, t) in r.timing_ns.iter_mut().enumerate() {
            *t = v[7 + k].as_u64();
        }
        Ok((r, n))
    }
}

/// The header line (without newline) for `n` joints.
pub fn csv_header(n: usize) -> String {
    rmc_recording::csv::header(&SPEC, n) + ",crc32"
}

/// CRC-32 (IEEE) of a line's content.
fn crc(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Appends the line of `r` (its CRC and newline included) for `n` joints to `out`.
pub fn format_csv_line(r: &CycleRecord, n: usize, out: &mut String) {
    let start = out.len();
    rmc_recording::csv::write_values(&r.values(n), out);
    let c = crc(&out.as_bytes()[start..]);
    let _ = writeln!(out, ",{c:08x}");
}

/// A parsed record (`cycles.csv` or `cycles.mcap`).
#[derive(Debug, Clone, Default)]
pub struct CsvRecord {
    /// Joints.
    pub n: usize,
    /// Every complete, checked record, in file order.
    pub rows: Vec<CycleRecord>,
    /// A torn last line (the writer was killed mid-record): 0 or 1. For MCAP: 1 when the file
    /// ends before its footer (its writer was killed), the messages of its last, unfinished
    /// chunk lost.
    pub torn: usize,
}

/// Parses `cycles.mcap` (`origin` names it in errors) with [`rmc_recording::read_mcap`]: every
/// message of every complete chunk; a file cut short by a killed writer counts as torn.
pub fn parse_mcap(bytes: &[u8], origin: &str) -> Result<CsvRecord> {
    let m = rmc_recording::read_mcap(bytes, &SPEC, origin)?;
    let mut out = CsvRecord { torn: m.cut.is_some() as usize, ..Default::default() };
    out.n = m.metadata.get("joints").and_then(|j| j.parse().ok()).unwrap_or(0);
    for (i, (_, v)) in m.rows.iter().enumerate() {
        let (r, n) = CycleRecord::from_values(v).map_err(|e| anyhow!("{origin}: message {i}: {e}"))?;
        if i == 0 && out.n == 0 {
            out.n = n;
        }
        if n != out.n {
            bail!("{origin}: message {i}: expected {} joints, got {n}", out.n);
        }
        out.rows.push(r);
    }
    Ok(out)
}

/// Reads a record file, `cycles.mcap` or `cycles.csv` by its content (MCAP's magic bytes).
pub fn read_file(path: &std::path::Path) -> Result<CsvRecord> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let origin = path.display().to_string();
    if bytes.starts_with(b"\x89MCAP") {
        parse_mcap(&bytes, &origin)
    } else {
        let text = String::from_utf8(bytes).map_err(|e| anyhow!("{origin}: expected UTF-8 text (CSV) or MCAP: {e}"))?;
        parse_csv(&text, &origin)
    }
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
        let values = rmc_recording::csv::parse_values(&SPEC, &fields, &cols, n)
            .and_then(|v| CycleRecord::from_values(&v).map(|(r, _)| r).map_err(|e| e.to_string()))
            .map_err(|e| anyhow!("{origin}:{line_no}: {e}"))?;
        out.rows.push(values);
    }
    Ok(out)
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
