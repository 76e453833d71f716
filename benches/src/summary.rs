//! `bench-summary.json`, the summary `rmc-bench` writes: one serde type for the writer
//! (`rmc-bench`) and every reader (benches/tests), with the file's keys.
//!
//! Latencies are in µs, as [`rmc_latency::percentiles_us`] writes them; ratios are rmc's figure
//! over a floor's of the same run, percentile by percentile.
use serde::{Deserialize, Serialize};
use serde_json::Value;
use std::collections::BTreeMap;

/// The name of the summary file in the output folder.
pub const FILE: &str = "bench-summary.json";

/// Percentiles in µs of a histogram of ns (only `count` when it is empty).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Percentiles {
    /// Samples.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub count: Option<u64>,
    /// Smallest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min: Option<f64>,
    /// Median.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p50: Option<f64>,
    /// 90th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p90: Option<f64>,
    /// 99th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99: Option<f64>,
    /// 99.9th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
    /// 99.99th percentile.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p9999: Option<f64>,
    /// Largest.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
    /// Mean.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean: Option<f64>,
}

/// The percentiles the tables show and the ratios compare, in order.
pub const KEYS: [&str; 5] = ["p50", "p99", "p999", "p9999", "max"];

impl Percentiles {
    /// The percentiles of a histogram of ns.
    pub fn of(h: &hdrhistogram::Histogram<u64>) -> Percentiles {
        Self::from_value(&rmc_latency::percentiles_us(h))
    }

    /// Reads percentiles written as JSON (by rmcd's or rmc-sim's summary); a missing or
    /// malformed object reads as empty.
    pub fn from_value(v: &Value) -> Percentiles {
        serde_json::from_value(v.clone()).unwrap_or_default()
    }

    /// The percentile named `key` (one of [`KEYS`]).
    pub fn get(&self, key: &str) -> Option<f64> {
        match key {
            "p50" => self.p50,
            "p99" => self.p99,
            "p999" => self.p999,
            "p9999" => self.p9999,
            "max" => self.max,
            _ => None,
        }
    }

    /// `self / floor` for each of [`KEYS`] both have, with a floor `> 0`.
    pub fn ratio(&self, floor: &Percentiles) -> Ratios {
        let q = |k: &str| match (self.get(k), floor.get(k)) {
            (Some(x), Some(y)) if y > 0.0 => Some(x / y),
            _ => None,
        };
        Ratios { p50: q("p50"), p99: q("p99"), p999: q("p999"), p9999: q("p9999"), max: q("max") }
    }
}

/// rmc's percentiles over a floor's, for each of [`KEYS`] (absent where either is).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Ratios {
    /// Median ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p50: Option<f64>,
    /// 99th percentile ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p99: Option<f64>,
    /// 99.9th percentile ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
    /// 99.99th percentile ratio.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub p9999: Option<f64>,
    /// Ratio of the maxima.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max: Option<f64>,
}

impl Ratios {
    /// The ratio named `key` (one of [`KEYS`]).
    pub fn get(&self, key: &str) -> Option<f64> {
        match key {
            "p50" => self.p50,
            "p99" => self.p99,
            "p999" => self.p999,
            "p9999" => self.p9999,
            "max" => self.max,
            _ => None,
        }
    }
}

/// The whole summary.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct BenchSummary {
    /// The machine measured.
    pub machine: Machine,
    /// Seconds per real-time measurement.
    pub duration_s: f64,
    /// Whether `--quick`.
    pub quick: bool,
    /// CPU of the daemon side.
    pub cpu: usize,
    /// CPU of the plant side.
    pub plant_cpu: usize,
    /// SCHED_FIFO priority of the daemon side.
    pub priority: u8,
    /// The kernel's real-time budget.
    pub rt_budget: RtBudget,
    /// The physical floor at 1 kHz (both sides spin).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub physical_floor: Option<PhysicalFloor>,
    /// Everything measured at 1 kHz.
    #[serde(rename = "1000hz", default, skip_serializing_if = "Option::is_none")]
    pub at_1khz: Option<RateSummary>,
    /// Everything measured at 10 kHz (not with `--quick`).
    #[serde(rename = "10000hz", default, skip_serializing_if = "Option::is_none")]
    pub at_10khz: Option<RateSummary>,
    /// Lockstep throughput.
    pub lockstep: Lockstep,
    /// Round trip against joint count (not with `--quick`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_joints: Option<Vec<JointsRun>>,
    /// Round trip against sim/daemon pairs on one host (not with `--quick`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub by_pairs: Option<Vec<PairsRun>>,
    /// The daemon's stalls per run, by the run's row name.
    pub stalls: BTreeMap<String, Stalls>,
    /// The in-process cost against joint count (not with `--no-scaling`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scaling_ns: Option<Vec<crate::scaling::Row>>,
    /// The pair and cyclictest side by side (with `--window`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub window: Option<Window>,
    /// Every target with whether it was met.
    pub targets: Vec<Target>,
    /// Wall time of the bench (s).
    pub wall_s: f64,
}

/// The machine the bench ran on.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Machine {
    /// `/proc/cpuinfo`'s model name.
    pub cpu_model: String,
    /// Kernel release.
    pub kernel: String,
    /// CPUs available.
    pub cores: usize,
    /// Whether SCHED_FIFO, the CPU and the memory lock were all granted.
    pub sched_fifo_granted: bool,
    /// The grant, as text.
    pub grant: String,
    /// `/proc/sys/kernel/sched_rt_runtime_us`, as text.
    pub sched_rt_runtime_us: String,
}

/// The kernel's real-time budget, or why it is unknown.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RtBudget {
    /// Read from /proc.
    Known {
        /// `sched_rt_runtime_us`.
        sched_rt_runtime_us: i64,
        /// `sched_rt_period_us`.
        sched_rt_period_us: i64,
        /// The share the kernel keeps for other classes.
        kernel_share: f64,
        /// The share a spinning real-time thread may use.
        busy_fraction: f64,
        /// No throttling.
        unlimited: bool,
        /// As text.
        text: String,
    },
    /// Not readable.
    Unknown(String),
}

/// The physical floor of the summary's top level.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PhysicalFloor {
    /// Rate (Hz).
    pub rate_hz: f64,
    /// Round trips.
    pub rtt_us: Percentiles,
    /// Pings sent.
    pub sent: u64,
    /// Pings without an answer by the deadline.
    pub misses: u64,
}

/// Everything measured at one rate.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RateSummary {
    /// The floors.
    pub floor: Floors,
    /// rmc, event trigger, blocking plant, by the daemon's wait.
    pub rmc_event: BTreeMap<String, RunFigures>,
    /// rmc, event trigger, spinning plant, by the daemon's wait.
    pub rmc_spinning_plant: BTreeMap<String, RunFigures>,
    /// rmc, periodic trigger, blocking plant, by the daemon's wait.
    pub rmc_periodic: BTreeMap<String, RunFigures>,
    /// Misses per run (by row name), and the host's.
    pub misses: Misses,
}

/// The floors at one rate.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Floors {
    /// Both sides spin.
    pub physical: FloorFigures,
    /// Blocking plant, pong spinning.
    pub blocking_plant_spin: FloorFigures,
    /// Blocking plant, pong blocking.
    pub blocking_plant_block: FloorFigures,
    /// Blocking plant, pong hybrid.
    pub blocking_plant_hybrid: FloorFigures,
    /// Unix-socket ping-pong.
    pub unix_socket: FloorFigures,
    /// cyclictest's wake-up latency.
    pub cyclictest: Cyclictest,
}

impl Floors {
    /// The blocking-plant floor with the pong waiting by `wait` (`spin`, `block`, `hybrid`).
    pub fn blocking_plant(&self, wait: &str) -> &FloorFigures {
        match wait {
            "spin" => &self.blocking_plant_spin,
            "block" => &self.blocking_plant_block,
            _ => &self.blocking_plant_hybrid,
        }
    }

    /// The same, to fill in.
    pub fn blocking_plant_mut(&mut self, wait: &str) -> &mut FloorFigures {
        match wait {
            "spin" => &mut self.blocking_plant_spin,
            "block" => &mut self.blocking_plant_block,
            _ => &mut self.blocking_plant_hybrid,
        }
    }
}

/// One floor measurement.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct FloorFigures {
    /// Round trips.
    pub rtt_us: Percentiles,
    /// Pings without an answer by the deadline.
    pub misses: u64,
    /// Pings sent.
    pub sent: u64,
    /// Pings per second of wall time.
    pub rate_per_s: f64,
}

/// cyclictest's figures, or why it was skipped.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Cyclictest {
    /// Measured.
    Measured {
        /// Wake-up latency.
        latency_us: Percentiles,
        /// Samples past the histogram.
        overflows: u64,
        /// Largest latency (µs).
        max_us: u64,
        /// Samples.
        samples: u64,
    },
    /// Not installed.
    Skipped(String),
}

impl Default for Cyclictest {
    fn default() -> Self {
        Cyclictest::Skipped(String::new())
    }
}

/// The figures of one rmc run (rmc-sim + rmcd serve) that the tables use.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct RunFigures {
    /// The plant's round trips.
    pub rtt_us: Percentiles,
    /// rmcd's response (state published → torque published).
    pub response_us: Percentiles,
    /// The response per phase.
    pub phases_us: Phases,
    /// Command events left out (a polling plant).
    pub notifies_skipped: u64,
    /// How rmcd's waits ended.
    pub wait_outcomes: WaitOutcomes,
    /// rmcd's stalls.
    pub stalls: Stalls,
    /// rmcd's real-time budget (as its summary has it).
    pub rt_budget: Value,
    /// The plant's wait.
    pub plant_wait: String,
    /// The plant's wall time (s).
    pub plant_wall_s: f64,
    /// The plant's rests for the budget.
    pub plant_budget_rests: u64,
    /// rmcd's compute phase.
    pub compute_us: Percentiles,
    /// rmcd's wake-up lateness (periodic trigger).
    pub wake_lateness_us: Percentiles,
    /// The plant's wake-up lateness.
    pub plant_wake_lateness_us: Percentiles,
    /// States without a torque by the deadline.
    pub misses: u64,
    /// Of those, states the plant itself sent late (less than 10 µs before the deadline).
    pub misses_late_state: u64,
    /// Torques after the deadline.
    pub late: u64,
    /// States the plant sent.
    pub plant_cycles: u64,
    /// Plant periods overrun.
    pub plant_overruns: u64,
    /// Plant cycles per second.
    pub cycles_per_s: f64,
    /// rmcd's cycles.
    pub daemon_cycles: u64,
    /// rmcd's deadline misses.
    pub daemon_misses: u64,
    /// rmcd's faults.
    pub faults: u64,
    /// Both sides got their real-time request.
    pub realtime_granted: bool,
    /// rmcd's page faults per cycle.
    pub page_faults_per_cycle: f64,
    /// rmcd's allocations per steady-state cycle (none before the steady state).
    pub allocations_per_cycle: Option<f64>,
    /// rmc-sim's allocations per cycle.
    pub sim_allocations_per_cycle: f64,
    /// Resident memory (kB): first sample, last, peak.
    pub rss_kb: Rss,
    /// Round trip over the blocking-plant floor of the same wait.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_to_floor: Option<Ratios>,
    /// Round trip over the physical floor.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_to_physical_floor: Option<Ratios>,
    /// Response over the physical floor's round trip.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub response_ratio_to_physical_floor: Option<Ratios>,
    /// Wake-up lateness over cyclictest's.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ratio_to_cyclictest: Option<Ratios>,
}

/// rmcd's response per phase.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Phases {
    /// The plant's send and the wait's detection.
    pub state_age: Percentiles,
    /// Screening, law, shaping.
    pub compute: Percentiles,
    /// iceoryx2 loan + copy + delivery.
    pub send: Percentiles,
    /// The command event.
    pub notify: Percentiles,
    /// After the torque is out.
    pub bookkeeping: Percentiles,
    /// The whole response.
    pub response: Percentiles,
}

impl Phases {
    /// The phases in table order, with their names.
    pub fn named(&self) -> [(&'static str, &Percentiles); 6] {
        [
            ("state_age", &self.state_age),
            ("compute", &self.compute),
            ("send", &self.send),
            ("notify", &self.notify),
            ("bookkeeping", &self.bookkeeping),
            ("response", &self.response),
        ]
    }
}

/// How rmcd's waits ended (its summary's `wait_outcomes`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct WaitOutcomes {
    /// The state was there at once.
    pub found_at_once: u64,
    /// Found while spinning.
    pub found_spinning: u64,
    /// Found after blocking.
    pub found_blocked: u64,
    /// Rests for the real-time budget.
    pub budget_rests: u64,
    /// Time rested (ms).
    pub budget_rest_ms: f64,
}

/// rmcd's stalls (its summary's `stalls`).
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct Stalls {
    /// What counts as a stall (ms).
    pub threshold_ms: f64,
    /// Gaps over the threshold in the spin loops.
    pub spin_gaps: u64,
    /// The longest gap (ms).
    pub longest_spin_gap_ms: f64,
    /// Responses over the threshold.
    pub responses_over: u64,
}

/// Resident memory (kB) at the first sample after READY, at the end, and the peak.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Rss {
    /// rmcd's.
    pub rmcd: [u64; 3],
    /// rmc-sim's.
    pub rmc_sim: [u64; 3],
}

/// Misses per run at one rate, and the host's.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Misses {
    /// By the run's row name.
    #[serde(flatten)]
    pub runs: BTreeMap<String, MissShare>,
    /// cyclictest's wake-ups later than the deadline (when installed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub host_cyclictest_over_deadline: Option<HostShare>,
}

/// One run's misses.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct MissShare {
    /// States without a torque by the deadline.
    pub misses: u64,
    /// States sent.
    pub states: u64,
    /// `100 misses / states` (NaN, written null, without states).
    pub percent: Option<f64>,
    /// Of the misses, states the plant sent less than 10 µs before their deadline (its own
    /// wake-up late: the host's stall of the plant's CPU).
    pub plant_late_states: u64,
    /// `100 (misses − plant_late_states) / states`: the controller's share.
    pub controller_percent: Option<f64>,
}

/// The host's wake-ups later than the deadline.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct HostShare {
    /// Samples over the deadline.
    pub samples: u64,
    /// Samples.
    pub of: u64,
    /// `100 samples / of`.
    pub percent: Option<f64>,
}

/// Lockstep throughput.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
pub struct Lockstep {
    /// The physical floor's round trips per second.
    pub floor_round_trips_per_s: f64,
    /// The physical floor's round trips.
    pub floor_rtt_us: Percentiles,
    /// rmc per model.
    pub rmc: BTreeMap<String, LockstepRun>,
}

/// One lockstep run of rmc.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LockstepRun {
    /// Plant cycles per second.
    pub cycles_per_s: f64,
    /// The target (cycles/s).
    pub target: f64,
    /// Over the floor's round trips per second.
    pub ratio_to_floor: f64,
    /// One cycle (µs).
    pub cycle_us: f64,
    /// The plant's physics per cycle on the critical path (µs): `step` + `measure` less what
    /// `prepare` does while the controller computes.
    pub physics_us: f64,
    /// The plant's `prepare` per cycle (µs), overlapped with the controller.
    #[serde(default)]
    pub prepare_us: f64,
    /// Plant substeps per period.
    pub substeps: u32,
    /// `1 / (physics + floor round trip)`.
    pub ceiling_with_physics_cycles_per_s: f64,
    /// The plant's share of the time resting for the budget.
    pub plant_rest_share: f64,
    /// The daemon's.
    pub daemon_rest_share: f64,
    /// The run's figures.
    pub run: RunFigures,
}

/// One run of the joint-count table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct JointsRun {
    /// Joints.
    pub joints: usize,
    /// The run's figures.
    pub run: RunFigures,
}

/// One row of the pairs table.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PairsRun {
    /// Pairs at once.
    pub pairs: usize,
    /// All their round trips.
    pub rtt_us: Percentiles,
    /// All their misses.
    pub misses: u64,
}

/// The pair and cyclictest in the same window.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Window {
    /// Length (s).
    pub seconds: f64,
    /// The pair's figures.
    pub rmc: RunFigures,
    /// cyclictest's wake-up latency.
    pub cyclictest_latency_us: Percentiles,
    /// cyclictest's wake-ups later than 800 µs.
    pub cyclictest_over_deadline: u64,
}

/// One target.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Target {
    /// What it asks.
    pub target: String,
    /// Whether it was met.
    pub met: bool,
    /// The figures.
    pub figure: String,
}
