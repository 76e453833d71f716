//! Ground-truth recording: `truth.csv` (one row per period) and `theta.json`, written by a
//! writer thread fed through a bounded channel.
use anyhow::{Context, Result};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::thread::JoinHandle;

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
    /// Torque applied over the period (N·m).
    pub tau: [f64; 16],
    /// Whether a valid answer arrived in time.
    pub answered: bool,
}

/// The recorder.
#[derive(Debug)]
pub struct Recorder {
    tx: Option<SyncSender<Row>>,
    handle: Option<JoinHandle<std::io::Result<u64>>>,
    path: PathBuf,
}

fn writer(path: PathBuf, n: usize, rx: Receiver<Row>) -> std::io::Result<u64> {
    let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&path)?);
    let mut header = String::from("t_s,seq,answered");
    for (name, _) in [("q", 0), ("qd", 0), ("tau", 0)] {
        for i in 1..=n {
            header += &format!(",{name}{i}");
        }
    }
    writeln!(w, "{header}")?;
    let mut rows = 0;
    for r in rx {
        write!(w, "{:?},{},{}", r.t, r.seq, r.answered as u8)?;
        for v in [&r.q, &r.qd, &r.tau] {
            for x in &v[..n] {
                write!(w, ",{x:?}")?;
            }
        }
        writeln!(w)?;
        rows += 1;
    }
    w.flush()?;
    Ok(rows)
}

impl Recorder {
    /// Starts recording `n` joints into `dir/truth.csv`.
    pub fn start(dir: &Path, n: usize) -> Result<Recorder> {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--record {}: cannot create the folder", dir.display()))?;
        let path = dir.join("truth.csv");
        let (tx, rx) = sync_channel(8192);
        let p = path.clone();
        let handle = std::thread::Builder::new().name("rmc-sim-record".into()).spawn(move || writer(p, n, rx))?;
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

    /// Flushes and closes the file; returns the number of rows written.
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
