//! Ground-truth recording: `truth.csv` and `truth.mcap` (one record per period, fields in
//! [`rmc_recording::truth`]) and `theta.json`, written by a writer thread fed through a bounded
//! channel. The MCAP chunk is finished and written through every second, so a killed plant
//! leaves a file readable up to its last second.
use anyhow::{Context, Result};
use rmc_recording::truth::{CSV_FILE, MCAP_FILE, SPEC};
use rmc_recording::{McapWriter, Value};
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;
use std::time::Duration;

/// One period of ground truth.
#[derive(Debug, Clone, Copy)]
pub struct Row {
    /// Plant time at the start of the period (s).
    pub t: f64,
    /// The seq of the state published at its start.
    pub seq: u64,
    /// True q, q̇ at its start.
    pub q: [f64; 16],
    /// True q̇.
    pub qd: [f64; 16],
    /// Torque sent in the period, after the limits and the miss policy (N·m); with an actuation
    /// delay or `--torque-at-arrival` it acts from its time on, not over the whole period.
    pub tau: [f64; 16],
    /// Whether a valid answer arrived in time.
    pub answered: bool,
}

impl Row {
    /// The row's values for `n` joints, in the order of [`rmc_recording::truth::FIELDS`].
    fn values(&self, n: usize) -> [Value<'_>; 6] {
        [
            Value::F64(self.t),
            Value::U64(self.seq),
            Value::Bool(self.answered),
            Value::Joints(&self.q[..n]),
            Value::Joints(&self.qd[..n]),
            Value::Joints(&self.tau[..n]),
        ]
    }
}

/// The recorder.
#[derive(Debug)]
pub struct Recorder {
    tx: Option<SyncSender<Row>>,
    handle: Option<JoinHandle<Result<u64>>>,
    path: PathBuf,
}

/// Writes each row to both files: the MCAP log time is the writer's creation (Unix time) plus
/// the plant time `t_s`, so simulated time maps onto the wall clock at the start.
fn writer(
    mut csv: std::io::BufWriter<std::fs::File>,
    mut mcap: McapWriter,
    n: usize,
    rx: Receiver<Row>,
) -> Result<u64> {
    let t0 = mcap.created_unix_ns();
    let mut rows = 0;
    let mut line = String::with_capacity(32 * (3 * n + 3));
    loop {
        match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(r) => {
                line.clear();
                let v = r.values(n);
                rmc_recording::csv::write_values(&v, &mut line);
                line.push('\n');
                csv.write_all(line.as_bytes())?;
                mcap.write(&v, t0.saturating_add((r.t.max(0.0) * 1e9) as u64))?;
                rows += 1;
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        mcap.flush_if_due(Duration::from_secs(1))?;
    }
    csv.flush()?;
    mcap.finish()?;
    Ok(rows)
}

impl Recorder {
    /// Starts recording `n` joints of `robot` into `dir/truth.csv` and `dir/truth.mcap`
    /// (`joint_names` go into the MCAP metadata); both files exist when this returns.
    pub fn start(dir: &Path, n: usize, robot: &str, joint_names: &[&str]) -> Result<Recorder> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--record {}: cannot create the folder", dir.display()))?;
        let path = dir.join(CSV_FILE);
        let mut csv = std::io::BufWriter::with_capacity(
            1 << 16,
            std::fs::File::create(&path).with_context(|| format!("{}: cannot create the file", path.display()))?,
        );
        writeln!(csv, "{}", rmc_recording::csv::header(&SPEC, n))?;
        let extra = BTreeMap::from([
            ("joints".to_string(), n.to_string()),
            ("joint_names".to_string(), joint_names.join(",")),
            ("log_time_of_truth".to_string(), "Unix time of the writer's start + t_s".to_string()),
            ("writer".to_string(), concat!("rmc-sim ", env!("CARGO_PKG_VERSION")).to_string()),
        ]);
        let mcap = McapWriter::create(&dir.join(MCAP_FILE), &SPEC, robot, &extra)?;
        let (tx, rx) = sync_channel(8192);
        let handle =
            std::thread::Builder::new().name("rmc-sim-record".into()).spawn(move || writer(csv, mcap, n, rx))?;
        Ok(Recorder { tx: Some(tx), handle: Some(handle), path })
    }

    /// Queues a row: `blocking` waits for room (lockstep), else a full queue drops the row and
    /// returns false so that the caller counts it.
    pub fn push(&self, row: Row, blocking: bool) -> bool {
        let Some(tx) = &self.tx else { return false };
        if blocking {
            tx.send(row).is_ok()
        } else {
            match tx.try_send(row) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => false,
            }
        }
    }

    /// Flushes and closes both files; returns the number of rows written.
    pub fn finish(mut self) -> Result<u64> {
        self.tx.take();
        let rows = self
            .handle
            .take()
            .map(|h| h.join().map_err(|_| anyhow::anyhow!("the record writer panicked")))
            .transpose()?
            .transpose()
            .with_context(|| format!("writing {}", self.path.display()))?
            .unwrap_or(0);
        Ok(rows)
    }
}
