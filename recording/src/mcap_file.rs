//! MCAP files of one [`Spec`]: one schema (`ros2msg`), one channel `/rmc/<robot>/<topic>`
//! (`cdr`), one message per record, zstd-compressed chunks.
//!
//! Crash safety: a chunk is finished and written through to the kernel at least once a second
//! ([`McapWriter::flush_if_due`]) and whenever it reaches 1 MiB, so a writer killed with
//! `kill -9` leaves every finished chunk on disk, and the reader ([`read_mcap`], or any MCAP
//! reader that streams the file: `mcap cat`, Foxglove, the Python `mcap` package) reads the
//! messages up to the last of them. The summary and footer are written only by a clean
//! [`McapWriter::finish`].
use crate::{Owned, Spec, Value};
use anyhow::{Context, Result, anyhow, bail};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The name of the metadata record that every rmc MCAP file carries.
pub const METADATA: &str = "rmc";

fn clock_ns(id: libc::clockid_t) -> i128 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes one timespec we own.
    unsafe { libc::clock_gettime(id, &mut ts) };
    ts.tv_sec as i128 * 1_000_000_000 + ts.tv_nsec as i128
}

/// `CLOCK_REALTIME − CLOCK_MONOTONIC` now (ns): added to a monotonic stamp it gives Unix time,
/// which is what MCAP log times are by convention (Foxglove shows them as dates).
pub fn monotonic_to_unix_offset_ns() -> i128 {
    let (m0, r, m1) =
        (clock_ns(libc::CLOCK_MONOTONIC), clock_ns(libc::CLOCK_REALTIME), clock_ns(libc::CLOCK_MONOTONIC));
    r - (m0 + m1) / 2
}

/// A crash-safe MCAP writer for one record kind and one robot.
pub struct McapWriter {
    w: mcap::Writer<BufWriter<File>>,
    spec: Spec,
    channel: u16,
    sequence: u32,
    buf: Vec<u8>,
    offset_ns: i128,
    last_flush: Instant,
    unflushed: u64,
    path: PathBuf,
    written: u64,
}

impl std::fmt::Debug for McapWriter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapWriter").field("path", &self.path).field("written", &self.written).finish()
    }
}

impl McapWriter {
    /// Creates `path` for records of `spec` from `robot`: the header, the schema, the channel
    /// and the `rmc` metadata record (`robot`, `schema`, `units` as JSON, the clock offset used
    /// for log times, and `extra`), written through at once.
    pub fn create(path: &Path, spec: &Spec, robot: &str, extra: &BTreeMap<String, String>) -> Result<McapWriter> {
        let file = File::create(path).with_context(|| format!("{}: cannot create the file", path.display()))?;
        let mut w = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .compression_threads(0)
            .chunk_size(Some(1 << 20))
            .library(concat!("rmc ", env!("CARGO_PKG_VERSION"), " (mcap crate)"))
            .create(BufWriter::with_capacity(1 << 16, file))
            .with_context(|| format!("{}: writing the MCAP header", path.display()))?;
        let schema = w.add_schema(spec.schema, "ros2msg", spec.ros2msg().as_bytes())?;
        let meta = BTreeMap::from([("robot".to_string(), robot.to_string())]);
        let channel = w.add_channel(schema, &spec.topic_of(robot), "cdr", &meta)?;
        let offset_ns = monotonic_to_unix_offset_ns();
        let mut md = extra.clone();
        md.insert("robot".into(), robot.into());
        md.insert("schema".into(), spec.schema.into());
        md.insert("units".into(), spec.units_json());
        md.insert("log_time".into(), "Unix time (ns); CLOCK_MONOTONIC stamps + monotonic_to_unix_offset_ns".into());
        md.insert("monotonic_to_unix_offset_ns".into(), offset_ns.to_string());
        w.write_metadata(&mcap::records::Metadata { name: METADATA.into(), metadata: md })?;
        w.flush().with_context(|| format!("{}: writing", path.display()))?;
        Ok(McapWriter {
            w,
            spec: *spec,
            channel,
            sequence: 0,
            buf: Vec::with_capacity(512),
            offset_ns,
            last_flush: Instant::now(),
            unflushed: 0,
            path: path.to_path_buf(),
            written: 0,
        })
    }

    /// The Unix time (ns) of a `CLOCK_MONOTONIC` stamp, by the offset measured at creation.
    pub fn unix_ns(&self, monotonic_ns: u64) -> u64 {
        (monotonic_ns as i128 + self.offset_ns).max(0) as u64
    }

    /// The Unix time (ns) at which this writer was created.
    pub fn created_unix_ns(&self) -> u64 {
        self.unix_ns(clock_ns(libc::CLOCK_MONOTONIC) as u64)
    }

    /// Appends one record (`values` in the order of the spec's fields) with log and publish
    /// time `log_time_unix_ns`.
    pub fn write(&mut self, values: &[Value], log_time_unix_ns: u64) -> Result<()> {
        debug_assert!(self.spec.check(values).is_ok(), "{:?}", self.spec.check(values));
        crate::cdr::encode(values, &mut self.buf);
        let header = mcap::records::MessageHeader {
            channel_id: self.channel,
            sequence: self.sequence,
            log_time: log_time_unix_ns,
            publish_time: log_time_unix_ns,
        };
        self.w
            .write_to_known_channel(&header, &self.buf)
            .with_context(|| format!("{}: writing", self.path.display()))?;
        self.sequence = self.sequence.wrapping_add(1);
        self.written += 1;
        self.unflushed += 1;
        Ok(())
    }

    /// Finishes the current chunk and writes it through when `every` has passed since the
    /// last time and something was written since; returns whether it did.
    pub fn flush_if_due(&mut self, every: Duration) -> Result<bool> {
        if self.unflushed == 0 || self.last_flush.elapsed() < every {
            return Ok(false);
        }
        self.flush()?;
        Ok(true)
    }

    /// Finishes the current chunk and writes it through to the kernel.
    pub fn flush(&mut self) -> Result<()> {
        self.w.flush().with_context(|| format!("{}: writing", self.path.display()))?;
        self.unflushed = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Writes the summary and the footer; returns the messages written.
    pub fn finish(mut self) -> Result<u64> {
        self.w.finish().with_context(|| format!("{}: finishing", self.path.display()))?;
        Ok(self.written)
    }

    /// Messages written so far.
    pub fn written(&self) -> u64 {
        self.written
    }
}

/// What [`read_mcap`] found.
#[derive(Debug, Clone, Default)]
pub struct McapRead {
    /// The `rmc` metadata record (empty if the file has none).
    pub metadata: BTreeMap<String, String>,
    /// The channel's topic.
    pub topic: String,
    /// Every message, in file order: its log time (Unix ns) and its values.
    pub rows: Vec<(u64, Vec<Owned>)>,
    /// Why the file ends before its footer (its writer was killed: the last chunk is torn or
    /// missing); `None` for a complete file.
    pub cut: Option<String>,
}

/// Reads an MCAP file of `spec` (`origin` names it in errors) by streaming its records, so that
/// a file whose writer was killed reads up to its last complete chunk (then [`McapRead::cut`]
/// says why it ends). Errors: not an MCAP file, a schema or encoding other than `spec`'s, a
/// message that does not decode (naming its index and field).
pub fn read_mcap(bytes: &[u8], spec: &Spec, origin: &str) -> Result<McapRead> {
    if bytes.len() < mcap::MAGIC.len() || &bytes[..mcap::MAGIC.len()] != mcap::MAGIC {
        bail!("{origin}: not an MCAP file (expected the magic bytes \\x89MCAP0\\r\\n at its start)");
    }
    let options = enumset::EnumSet::only(mcap::read::Options::ValidateChunkCrcs);
    let reader = mcap::read::ChunkFlattener::new_with_options(bytes, options)
        .map_err(|e| anyhow!("{origin}: not a readable MCAP file: {e}"))?;
    let mut out = McapRead::default();
    let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
    let mut channels: BTreeMap<u16, (u16, String)> = BTreeMap::new();
    let mut complete = false;
    for rec in reader {
        let rec = match rec {
            Ok(r) => r,
            Err(e) => {
                out.cut = Some(format!("cut short after {} messages: {e}", out.rows.len()));
                break;
            }
        };
        match rec {
            mcap::records::Record::Schema { header, .. } => {
                schemas.insert(header.id, (header.name, header.encoding));
            }
            mcap::records::Record::Channel(c) => {
                let Some((name, enc)) = schemas.get(&c.schema_id) else {
                    bail!("{origin}: channel {} names schema {} that the file does not define", c.topic, c.schema_id);
                };
                if name != spec.schema || enc != "ros2msg" || c.message_encoding != "cdr" {
                    bail!(
                        "{origin}: channel {}: expected schema {} (ros2msg, cdr), got {name} ({enc}, {})",
                        c.topic,
                        spec.schema,
                        c.message_encoding
                    );
                }
                out.topic = c.topic.clone();
                channels.insert(c.id, (c.schema_id, c.topic));
            }
            mcap::records::Record::Metadata(m) if m.name == METADATA => out.metadata = m.metadata,
            mcap::records::Record::Message { header, data } => {
                if !channels.contains_key(&header.channel_id) {
                    bail!(
                        "{origin}: message {} on channel {}, which the file does not define",
                        out.rows.len(),
                        header.channel_id
                    );
                }
                let values = crate::cdr::decode(&data, spec)
                    .map_err(|e| anyhow!("{origin}: message {} (log time {}): {e}", out.rows.len(), header.log_time))?;
                out.rows.push((header.log_time, values));
            }
            mcap::records::Record::Footer(_) => complete = true,
            _ => {}
        }
    }
    if !complete && out.cut.is_none() {
        out.cut = Some(format!("cut short after {} messages: no footer", out.rows.len()));
    }
    if out.topic.is_empty() && out.rows.is_empty() && out.cut.is_some() {
        bail!("{origin}: {} (not even its channel was written)", out.cut.unwrap_or_default());
    }
    Ok(out)
}

/// The name of the first schema in an MCAP file (e.g. `rmc_msgs/msg/Cycle`), to pick the
/// [`Spec`] that reads it; `None` when the file is not MCAP or defines no schema.
pub fn schema_of(bytes: &[u8]) -> Option<String> {
    if !bytes.starts_with(mcap::MAGIC) {
        return None;
    }
    for rec in mcap::read::ChunkFlattener::new(bytes).ok()? {
        match rec {
            Ok(mcap::records::Record::Schema { header, .. }) => return Some(header.name),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tests::SPEC;

    fn write_file(path: &Path, n: u64, finish: bool) -> Vec<u8> {
        let mut w = McapWriter::create(path, &SPEC, "arm0", &BTreeMap::from([("joints".into(), "2".into())])).unwrap();
        for k in 0..n {
            let q = [k as f64, -(k as f64)];
            w.write(
                &[Value::U64(k), Value::Bool(k % 2 == 0), Value::F64(k as f64 * 1e-3), Value::Joints(&q)],
                1_000 + k,
            )
            .unwrap();
            if k % 100 == 99 {
                w.flush().unwrap();
            }
        }
        if finish {
            w.finish().unwrap();
        } else {
            w.flush().unwrap();
            std::mem::forget(w); // as a kill -9: no summary, no footer
        }
        std::fs::read(path).unwrap()
    }

    #[test]
    fn a_finished_file_reads_back_with_its_metadata() {
        let dir = std::env::temp_dir().join(format!("rmc-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bytes = write_file(&dir.join("a.mcap"), 250, true);
        let r = read_mcap(&bytes, &SPEC, "a.mcap").unwrap();
        assert_eq!((r.rows.len(), r.cut.clone(), r.topic.as_str()), (250, None, "/rmc/arm0/test"));
        assert_eq!(r.rows[7].0, 1_007);
        assert_eq!(r.rows[7].1[3], Owned::Joints(vec![7.0, -7.0]));
        assert_eq!(r.metadata["joints"], "2");
        assert_eq!(r.metadata["units"], SPEC.units_json());
        assert_eq!(schema_of(&bytes).as_deref(), Some("rmc_msgs/msg/Test"));
        assert_eq!(schema_of(b"t_s,seq\n"), None);
        // The mcap crate's own reader agrees.
        assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 250);
        let wrong = crate::Spec { schema: "rmc_msgs/msg/Other", ..SPEC };
        assert!(
            read_mcap(&bytes, &wrong, "a.mcap").unwrap_err().to_string().contains("expected schema rmc_msgs/msg/Other")
        );
        assert!(read_mcap(b"seq,q1\n", &SPEC, "x.csv").unwrap_err().to_string().starts_with("x.csv: not an MCAP file"));
    }

    #[test]
    fn a_file_cut_anywhere_reads_up_to_its_last_whole_chunk() {
        let dir = std::env::temp_dir().join(format!("rmc-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bytes = write_file(&dir.join("b.mcap"), 300, false);
        let whole = read_mcap(&bytes, &SPEC, "b.mcap").unwrap();
        assert_eq!(whole.rows.len(), 300);
        assert!(whole.cut.as_deref().unwrap().starts_with("cut short after 300 messages"), "{:?}", whole.cut);
        // Cut at every 7th byte past the header: always a prefix of whole chunks (100 each), never
        // a misread message.
        let start = 200;
        for cut in (start..bytes.len()).step_by(7) {
            let r = match read_mcap(&bytes[..cut], &SPEC, "cut.mcap") {
                Ok(r) => r,
                Err(e) => {
                    assert!(e.to_string().contains("not even its channel"), "cut {cut}: {e}");
                    continue;
                }
            };
            assert!(r.cut.is_some(), "cut {cut}");
            assert_eq!(r.rows.len() % 100, 0, "cut {cut}: whole chunks only, got {}", r.rows.len());
            for (k, (t, v)) in r.rows.iter().enumerate() {
                assert_eq!((*t, v[0].as_u64()), (1_000 + k as u64, k as u64), "cut {cut}");
            }
        }
    }
}
