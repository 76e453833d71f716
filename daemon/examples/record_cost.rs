//! What the per-cycle record costs its (non-real-time) writer: N cycles of `n` joints written
//! as `cycles.csv` and as `cycles.mcap` (zstd chunks, finished every 1000 messages as the
//! writer does every second at 1 kHz), each timed on its own, and the file sizes.
//!
//! `cargo run --release -p rmcd --example record_cost -- [CYCLES] [JOINTS]`
use rmcd::record::{CycleRecord, SPEC, csv_header, format_csv_line};
use std::io::Write;
use std::time::Instant;

fn main() -> anyhow::Result<()> {
    let mut args = std::env::args().skip(1);
    let cycles: u64 = args.next().map(|a| a.parse()).transpose()?.unwrap_or(100_000);
    let n: usize = args.next().map(|a| a.parse()).transpose()?.unwrap_or(7);
    let dir = std::env::temp_dir().join(format!("rmc-record-cost-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let rec = |k: u64| {
        let mut r = CycleRecord { seq: k, stamp_ns: 1_000_000 * k, state: 1, ..CycleRecord::default() };
        for i in 0..n {
            let t = k as f64 * 1e-3 + i as f64;
            r.q[i] = t.sin();
            r.qd[i] = t.cos();
            r.q_des[i] = t.sin() + 1e-4 * (3.0 * t).cos();
            r.tau[i] = 10.0 * (2.0 * t).sin();
        }
        r.timing_ns = [20_000 + k % 997, 3_000 + k % 13, 900 + k % 7, 24_000 + k % 1009];
        r
    };
    let csv_path = dir.join("cycles.csv");
    let t = Instant::now();
    let mut w = std::io::BufWriter::with_capacity(1 << 16, std::fs::File::create(&csv_path)?);
    writeln!(w, "{}", csv_header(n))?;
    let mut line = String::new();
    for k in 0..cycles {
        line.clear();
        format_csv_line(&rec(k), n, &mut line);
        w.write_all(line.as_bytes())?;
    }
    w.flush()?;
    let csv_s = t.elapsed().as_secs_f64();
    let mcap_path = dir.join("cycles.mcap");
    let t = Instant::now();
    let mut m = rmc_recording::McapWriter::create(&mcap_path, &SPEC, "arm0", &Default::default())?;
    for k in 0..cycles {
        let r = rec(k);
        m.write(&r.values(n), m.unix_ns(r.stamp_ns))?;
        if k % 1000 == 999 {
            m.flush()?;
        }
    }
    m.finish()?;
    let mcap_s = t.elapsed().as_secs_f64();
    let size = |p: &std::path::Path| std::fs::metadata(p).map(|m| m.len()).unwrap_or(0);
    let t = Instant::now();
    let back = rmcd::record::read_file(&mcap_path)?;
    let read_s = t.elapsed().as_secs_f64();
    assert_eq!(back.rows.len() as u64, cycles);
    println!("{cycles} cycles of {n} joints:");
    println!(
        "  cycles.csv : {:.2} µs per cycle, {} bytes ({:.0} B per cycle)",
        csv_s * 1e6 / cycles as f64,
        size(&csv_path),
        size(&csv_path) as f64 / cycles as f64
    );
    println!(
        "  cycles.mcap: {:.2} µs per cycle, {} bytes ({:.0} B per cycle), read back at {:.2} µs per cycle",
        mcap_s * 1e6 / cycles as f64,
        size(&mcap_path),
        size(&mcap_path) as f64 / cycles as f64,
        read_s * 1e6 / cycles as f64
    );
    std::fs::remove_dir_all(&dir)?;
    Ok(())
}
