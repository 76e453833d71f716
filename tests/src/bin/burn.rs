//! `rmc-burn`: loads one CPU for a given time, for the load tests (in place of stress-ng, which a
//! fresh machine lacks). Pins itself to `--cpu`, spins (at SCHED_OTHER, as `stress-ng --cpu`
//! does, or at SCHED_FIFO with `--fifo PRIO`), prints `{"cpu":…,"seconds":…,"iterations":…}`
//! and exits 0; exit 2 with a message when it cannot pin itself or the arguments are wrong.
use clap::Parser;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(name = "rmc-burn", about = "Burn one pinned CPU for a while (load tests)")]
struct Args {
    /// The CPU to load.
    #[arg(long)]
    cpu: usize,
    /// How long (s).
    #[arg(long)]
    seconds: f64,
    /// Spin at SCHED_FIFO at this priority instead of SCHED_OTHER.
    #[arg(long)]
    fifo: Option<u8>,
}

fn main() -> ExitCode {
    let a = Args::parse();
    if !(a.seconds > 0.0 && a.seconds.is_finite()) {
        eprintln!("rmc-burn: --seconds: expected a positive number, got {}", a.seconds);
        return ExitCode::from(2);
    }
    let g = rmc_rt::request_realtime(&rmc_rt::RealtimeRequest {
        fifo_priority: a.fifo,
        cpu: Some(a.cpu),
        lock_memory: false,
    });
    if g.cpu != Some(a.cpu) || (a.fifo.is_some() && g.fifo_priority != a.fifo) {
        eprintln!("rmc-burn: not granted: {}", g.refusals.join("; "));
        return ExitCode::from(2);
    }
    let end = Instant::now() + Duration::from_secs_f64(a.seconds);
    let mut iterations: u64 = 0;
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    while Instant::now() < end {
        for _ in 0..10_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
        }
        iterations += 1;
        std::hint::black_box(x);
    }
    println!("{{\"cpu\":{},\"seconds\":{},\"iterations\":{iterations}}}", a.cpu, a.seconds);
    ExitCode::SUCCESS
}
