//! What `GET /metrics` shows: the daemon's counters, gauges and latency histograms in the
//! Prometheus text exposition format (0.0.4, or OpenMetrics 1.0 when the scraper asks for it),
//! encoded by `prometheus-client`, every metric labelled with the robot.
//!
//! Sources, all read on the HTTP thread at the scrape, never on the control thread: the
//! [`Shared`] atomics and [`super::metrics::Tallies`] (counters and gauges, relaxed loads), and
//! [`Histograms`], the cumulative Prometheus histograms that the supervisor thread adds each
//! second's double-buffered hdrhistograms to ([`Histograms::add`]) under a mutex that only the
//! supervisor and the HTTP thread take. Histograms therefore lag the counters by up to a second.
use super::metrics::Metrics;
use super::rt_loop::Shared;
use super::safety::FaultCause;
use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, EncodeMetric, NoLabelSet};
use prometheus_client::metrics::MetricType;
use prometheus_client::metrics::counter::ConstCounter;
use prometheus_client::metrics::gauge::ConstGauge;
use prometheus_client::registry::{Registry, Unit};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// Upper bounds of the histogram buckets (ns), fit for µs-scale latencies at 1–10 kHz: 1 µs
/// to 1 s, 1–2.5–5 per decade (`le` in seconds: 1e-06 … 1); `+Inf` comes last.
pub const BUCKETS_NS: [u64; 17] = [
    1_000,
    2_500,
    5_000,
    10_000,
    25_000,
    50_000,
    100_000,
    250_000,
    500_000,
    1_000_000,
    2_500_000,
    5_000_000,
    10_000_000,
    25_000_000,
    50_000_000,
    100_000_000,
    1_000_000_000,
];

/// The Prometheus names (before `_seconds`) of the first six [`super::metrics::Metric`]s (state
/// age to period jitter, in index order), and their help.
pub const HISTOGRAMS: [(&str, &str); 6] = [
    ("rmc_state_age", "State publish (the plant's CLOCK_MONOTONIC stamp) to the control thread's wake-up."),
    ("rmc_compute_time", "Wake-up to the torque stamped: the law, the safety checks and the output shaping."),
    ("rmc_publish_time", "Torque stamped to sent and notified over iceoryx2."),
    ("rmc_response_time", "State publish to torque sent, end to end: the measure the deadline is checked against."),
    (
        "rmc_wake_lateness",
        "Periodic trigger: how late the control thread woke after its absolute-time deadline (as cyclictest measures).",
    ),
    ("rmc_period_jitter", "Periodic trigger: |actual period − nominal period| between consecutive wake-ups."),
];

/// Cumulative Prometheus histograms of the six metrics: counts per bucket of [`BUCKETS_NS`]
/// (not cumulative; the last entry is `+Inf`), the exact sum (ns) and the count.
#[derive(Debug, Clone, Default)]
pub struct Histograms {
    /// Per metric, per bucket (the last one above the last bound).
    pub buckets: [[u64; BUCKETS_NS.len() + 1]; HISTOGRAMS.len()],
    /// Exact sums (ns).
    pub sum_ns: [u64; HISTOGRAMS.len()],
    /// Counts.
    pub count: [u64; HISTOGRAMS.len()],
}

impl Histograms {
    /// Adds one hand-over of the control thread: every value goes to the first bucket whose
    /// bound is at least the value's highest equivalent in the hdrhistogram (3 significant
    /// digits, so a value within 0.1 % below a bound can land in the next bucket, never one
    /// above a bound in a lower one).
    pub fn add(&mut self, m: &Metrics) {
        for i in 0..HISTOGRAMS.len() {
            for v in m.h[i].iter_recorded() {
                let x = v.value_iterated_to();
                let b = BUCKETS_NS.iter().position(|&le| x <= le).unwrap_or(BUCKETS_NS.len());
                self.buckets[i][b] += v.count_at_value();
            }
            self.count[i] += m.h[i].len();
            self.sum_ns[i] = self.sum_ns[i].saturating_add(m.sum_ns[i]);
        }
    }
}

/// Requests on `rmc/<robot>/control` (this host) and `rmc/<robot>/remote-control` (another host,
/// through the tunnel): forwarded to the control thread, or refused (remote, without opt-in).
#[derive(Debug, Default)]
pub struct ControlTally {
    /// Local requests forwarded.
    pub local: AtomicU64,
    /// Remote requests forwarded (`[service] remote_control = true`).
    pub remote_forwarded: AtomicU64,
    /// Remote requests refused.
    pub remote_refused: AtomicU64,
}

/// What does not change while the daemon runs.
#[derive(Debug, Clone)]
pub struct Static {
    /// Control law.
    pub law: String,
    /// Trigger and wait strategy.
    pub trigger: String,
    /// Wait strategy.
    pub wait: String,
    /// Control period (s).
    pub period_s: f64,
    /// Deadline (s).
    pub deadline_s: f64,
    /// SCHED_FIFO priority granted (0: none).
    pub fifo_priority: u32,
    /// CPU of the control thread (−1: not pinned).
    pub cpu: i64,
    /// mlockall granted.
    pub memory_locked: bool,
    /// Everything asked for was granted.
    pub realtime_granted: bool,
    /// Unix time the daemon started serving (s).
    pub start_time_s: f64,
    /// Remote lifecycle requests accepted.
    pub remote_control: bool,
}

/// The collector of one daemon, encoded afresh at every scrape.
#[derive(Debug)]
pub struct Exporter {
    /// The control thread's atomics.
    pub shared: Arc<Shared>,
    /// The cumulative histograms.
    pub histograms: Arc<Mutex<Histograms>>,
    /// Lifecycle requests.
    pub control: Arc<ControlTally>,
    /// Constants.
    pub fixed: Static,
}

fn counter(enc: &mut DescriptorEncoder, name: &str, help: &str, v: u64) -> std::fmt::Result {
    let c = ConstCounter::new(v);
    c.encode(enc.encode_descriptor(name, help, None, c.metric_type())?)
}

fn gauge<N: prometheus_client::encoding::EncodeGaugeValue>(
    enc: &mut DescriptorEncoder,
    name: &str,
    help: &str,
    unit: Option<&Unit>,
    v: N,
) -> std::fmt::Result {
    let g = ConstGauge::new(v);
    g.encode(enc.encode_descriptor(name, help, unit, g.metric_type())?)
}

impl Exporter {
    /// The control thread's counters: cycles, misses, faults, screened states, shaping, records, plant runs.
    fn encode_counters(&self, e: &mut DescriptorEncoder) -> std::fmt::Result {
        let r = Ordering::Relaxed;
        let sh = &self.shared;
        let t = &self.shared.tallies;
        counter(e, "rmc_cycles", "State samples answered, one control cycle each.", sh.cycles.load(r))?;
        counter(e, "rmc_active_cycles", "Cycles answered with the control law active.", t.active_cycles.load(r))?;
        counter(
            e,
            "rmc_deadline_misses",
            "Cycles whose response (state publish to torque sent, by the daemon's own clock) exceeded the deadline. This is the daemon's side of what the plant counts as late answers: late answers are counted by the plant (rmc-sim's `late`), not here.",
            sh.misses.load(r),
        )?;
        counter(
            e,
            "rmc_faults",
            "Faults entered (lifecycle → fault); the cause of the current one in rmc_fault_cause.",
            sh.faults.load(r),
        )?;
        {
            let c = ConstCounter::new(0u64);
            let mut m = e.encode_descriptor(
                "rmc_screened_states",
                "States the intake screened, by kind: duplicate (the seq just answered, not a resend; ignored), replay (an older seq of the same run; ignored), gap (seqs the plant skipped: a jump of d counts d-1; the state is answered), invalid (NaN/Inf or a wrong joint count; safe torque and fault), unknown_flags and future_stamp (ignored), overtaken (overwritten by a newer state before it was read).",
                None,
                c.metric_type(),
            )?;
            for (kind, v) in [
                ("duplicate", &t.duplicates),
                ("replay", &t.replays),
                ("gap", &t.seq_gaps),
                ("invalid", &t.invalid),
                ("unknown_flags", &t.unknown_flags),
                ("future_stamp", &t.future_stamps),
                ("overtaken", &t.overtaken),
            ] {
                ConstCounter::new(v.load(r)).encode(m.encode_family(&[("kind", kind)])?)?;
            }
        }
        counter(e, "rmc_shaped_cycles", "Cycles whose torque was saturated or rate-limited.", t.shaped.load(r))?;
        counter(
            e,
            "rmc_records_dropped",
            "Per-cycle records the recording ring could not take (the writer fell behind).",
            t.records_dropped.load(r),
        )?;
        counter(e, "rmc_plant_runs_started", "New plant runs seen (seq back to 0).", t.new_runs.load(r))?;
        counter(
            e,
            "rmc_plant_runs_ended",
            "Plant runs that ended on purpose (a state flagged END_OF_RUN).",
            t.plant_runs_ended.load(r),
        )?;
        counter(e, "rmc_stale_recoveries", "Stale-state faults cleared by a new plant run.", t.recoveries.load(r))?;
        Ok(())
    }

    /// The lifecycle requests, by origin and outcome.
    fn encode_requests(&self, e: &mut DescriptorEncoder) -> std::fmt::Result {
        let r = Ordering::Relaxed;
        {
            let c = ConstCounter::new(0u64);
            let mut m = e.encode_descriptor(
                "rmc_control_requests",
                "Lifecycle requests (activate, deactivate, reset) received: origin local (rmc/<robot>/control, this host) or remote (rmc/<robot>/remote-control, another host through the tunnel); outcome forwarded to the control thread (which applies it if it fits the state) or refused (remote requests without [service] remote_control = true).",
                None,
                c.metric_type(),
            )?;
            let ctl = &self.control;
            for (origin, outcome, v) in [
                ("local", "forwarded", &ctl.local),
                ("remote", "forwarded", &ctl.remote_forwarded),
                ("remote", "refused", &ctl.remote_refused),
            ] {
                ConstCounter::new(v.load(r)).encode(m.encode_family(&[("origin", origin), ("outcome", outcome)])?)?;
            }
        }
        Ok(())
    }

    /// The lifecycle, the fault cause, the tracking error and its envelope, the last seq.
    fn encode_state(&self, e: &mut DescriptorEncoder) -> std::fmt::Result {
        let r = Ordering::Relaxed;
        let sh = &self.shared;
        gauge(
            e,
            "rmc_lifecycle_state",
            "Lifecycle: 0 inactive (safe torque), 1 active (the law), 2 fault (safe torque).",
            None,
            sh.lifecycle.load(r) as i64,
        )?;
        gauge(
            e,
            "rmc_fault_cause",
            "Cause of the current fault: 0 none, 1 invalid state, 2 joint position limit, 3 joint velocity limit, 4 stale state (plant gone), 5 consecutive deadline misses, 6 tracking error left the certified envelope, 7 non-finite torque.",
            None,
            FaultCause::from_u32(sh.cause.load(r)) as i64,
        )?;
        let f = |a: &AtomicU64| f64::from_bits(a.load(r));
        gauge(
            e,
            "rmc_tracking_error_norm",
            "‖e‖ = ‖q − q_d‖ at the last active cycle with a certified envelope (rad; m for prismatic joints); NaN when not tracked.",
            Some(&Unit::Other("radians".into())),
            f(&sh.e_norm),
        )?;
        gauge(
            e,
            "rmc_tracking_error_envelope",
            "The certified envelope on ‖e‖ at that cycle (rad); NaN when the law is not certified.",
            Some(&Unit::Other("radians".into())),
            f(&sh.envelope),
        )?;
        gauge(e, "rmc_last_seq", "Seq of the last state answered.", None, sh.last_seq.load(r) as i64)?;
        Ok(())
    }

    /// What does not change while the daemon runs: the real-time grant, the timing, the build.
    fn encode_fixed(&self, e: &mut DescriptorEncoder) -> std::fmt::Result {
        let fx = &self.fixed;
        gauge(
            e,
            "rmc_realtime_granted",
            "1 when everything asked for (SCHED_FIFO, CPU affinity, mlockall) was granted.",
            None,
            fx.realtime_granted as i64,
        )?;
        gauge(
            e,
            "rmc_fifo_priority",
            "SCHED_FIFO priority granted to the control thread (0: none).",
            None,
            fx.fifo_priority as i64,
        )?;
        gauge(e, "rmc_control_cpu", "CPU the control thread is pinned to (-1: not pinned).", None, fx.cpu)?;
        gauge(
            e,
            "rmc_memory_locked",
            "1 when mlockall(MCL_CURRENT|MCL_FUTURE) was granted.",
            None,
            fx.memory_locked as i64,
        )?;
        gauge(
            e,
            "rmc_remote_control_enabled",
            "1 when lifecycle requests from other hosts are accepted ([service] remote_control = true).",
            None,
            fx.remote_control as i64,
        )?;
        gauge(e, "rmc_period", "Control period.", Some(&Unit::Seconds), fx.period_s)?;
        gauge(e, "rmc_deadline", "Response deadline.", Some(&Unit::Seconds), fx.deadline_s)?;
        gauge(e, "rmc_start_time", "Unix time the daemon started serving.", Some(&Unit::Seconds), fx.start_time_s)?;
        {
            let g = ConstGauge::new(1i64);
            let mut m = e.encode_descriptor(
                "rmc_build_info",
                "Version and configuration of the daemon (value 1).",
                None,
                g.metric_type(),
            )?;
            g.encode(m.encode_family(&[
                ("version", env!("CARGO_PKG_VERSION")),
                ("law", fx.law.as_str()),
                ("trigger", fx.trigger.as_str()),
                ("wait", fx.wait.as_str()),
            ])?)?;
        }
        Ok(())
    }

    /// The cumulative histograms of [`HISTOGRAMS`] (seconds).
    fn encode_histograms(&self, e: &mut DescriptorEncoder) -> std::fmt::Result {
        let h = self.histograms.lock().map(|g| g.clone()).unwrap_or_default();
        for (i, (name, help)) in HISTOGRAMS.iter().enumerate() {
            let mut m = e.encode_descriptor(name, help, Some(&Unit::Seconds), MetricType::Histogram)?;
            let buckets: Vec<(f64, u64)> = BUCKETS_NS
                .iter()
                .map(|&le| le as f64 / 1e9)
                .chain(std::iter::once(f64::INFINITY))
                .zip(h.buckets[i])
                .collect();
            m.encode_histogram::<NoLabelSet>(h.sum_ns[i] as f64 / 1e9, h.count[i], &buckets, None)?;
        }
        Ok(())
    }
}

impl Collector for Exporter {
    fn encode(&self, mut enc: DescriptorEncoder) -> std::fmt::Result {
        let e = &mut enc;
        self.encode_counters(e)?;
        self.encode_requests(e)?;
        self.encode_state(e)?;
        self.encode_fixed(e)?;
        self.encode_histograms(e)
    }
}

/// The registry of one robot: the [`Exporter`] with the label `robot="<robot>"` on every metric.
pub fn registry(robot: &str, exporter: Exporter) -> Registry {
    let mut reg = Registry::with_labels(std::iter::once(("robot".into(), robot.to_string().into())));
    reg.register_collector(Box::new(exporter));
    reg
}

/// The OpenMetrics content type.
pub const OPENMETRICS: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Encodes `reg` for a scraper whose `Accept` header is `accept`: OpenMetrics 1.0 text when it
/// names `application/openmetrics-text` (as Prometheus does), else the Prometheus text format
/// 0.0.4. Returns the content type and the body.
pub fn render(reg: &Registry, accept: Option<&str>) -> (&'static str, String) {
    let mut body = String::with_capacity(16 << 10);
    if accept.is_some_and(|a| a.contains("application/openmetrics-text")) {
        let _ = prometheus_client::encoding::text::encode(&mut body, reg);
        (OPENMETRICS, body)
    } else {
        let _ = prometheus_client::encoding::prometheus_text::encode(&mut body, reg);
        (prometheus_client::encoding::prometheus_text::CONTENT_TYPE, body)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::serve::metrics::Metric;

    fn exporter() -> Exporter {
        let shared = Arc::new(Shared::default());
        shared.cycles.store(1234, Ordering::Relaxed);
        shared.misses.store(3, Ordering::Relaxed);
        shared.e_norm.store(0.5f64.to_bits(), Ordering::Relaxed);
        shared.envelope.store(f64::NAN.to_bits(), Ordering::Relaxed);
        shared.tallies.duplicates.store(7, Ordering::Relaxed);
        let mut m = Metrics::default();
        for v in [500, 1_000, 1_001, 30_000, 2_000_000_000] {
            m.record(Metric::Response, v);
        }
        let mut h = Histograms::default();
        h.add(&m);
        h.add(&m);
        Exporter {
            shared,
            histograms: Arc::new(Mutex::new(h)),
            control: Arc::default(),
            fixed: Static {
                law: "paper".into(),
                trigger: "event".into(),
                wait: "hybrid".into(),
                period_s: 1e-3,
                deadline_s: 8e-4,
                fifo_priority: 80,
                cpu: 1,
                memory_locked: true,
                realtime_granted: true,
                start_time_s: 1.7e9,
                remote_control: false,
            },
        }
    }

    #[test]
    fn buckets_take_each_value_at_its_bound() {
        let mut m = Metrics::default();
        for v in [1_000, 2_400, 2_600, 999_999_999_999] {
            m.record(Metric::StateAge, v);
        }
        let mut h = Histograms::default();
        h.add(&m);
        assert_eq!(h.buckets[0][0], 1, "1 µs is ≤ 1e-06");
        assert_eq!(h.buckets[0][1], 1, "2.4 µs ≤ 2.5e-06");
        assert_eq!(h.buckets[0][2], 1, "2.6 µs is above 2.5e-06");
        assert_eq!(h.buckets[0][BUCKETS_NS.len()], 1, "1000 s: +Inf");
        assert_eq!(h.count[0], 4);
        assert_eq!(h.sum_ns[0], 1_000 + 2_400 + 2_600 + 999_999_999_999);
    }

    #[test]
    fn text_format_carries_the_robot_and_consistent_histograms() {
        let reg = registry("arm0", exporter());
        let (ct, body) = render(&reg, None);
        assert_eq!(ct, "text/plain; version=0.0.4; charset=utf-8");
        for want in [
            "# TYPE rmc_cycles_total counter\n",
            "rmc_cycles_total{robot=\"arm0\"} 1234\n",
            "rmc_deadline_misses_total{robot=\"arm0\"} 3\n",
            "rmc_screened_states_total{robot=\"arm0\",kind=\"duplicate\"} 7\n",
            "rmc_tracking_error_norm_radians{robot=\"arm0\"} 0.5\n",
            "rmc_tracking_error_envelope_radians{robot=\"arm0\"} NaN\n",
            "# TYPE rmc_response_time_seconds histogram\n",
            "rmc_response_time_seconds_bucket{robot=\"arm0\",le=\"1e-06\"} 4\n",
            "rmc_response_time_seconds_bucket{robot=\"arm0\",le=\"+Inf\"} 10\n",
            "rmc_response_time_seconds_count{robot=\"arm0\"} 10\n",
            "rmc_response_time_seconds_bucket{robot=\"arm0\",le=\"0.001\"} 8\n",
            "rmc_build_info{robot=\"arm0\",version=",
            "late answers are counted by the plant",
        ] {
            assert!(body.contains(want), "{want:?} in\n{body}");
        }
        assert!(!body.contains("# EOF"));
        // Every sample line carries the robot label.
        for l in body.lines().filter(|l| !l.starts_with('#')) {
            assert!(l.contains("robot=\"arm0\""), "{l}");
        }
        let (ct, om) = render(&reg, Some("application/openmetrics-text;version=1.0.0,text/plain;q=0.5"));
        assert_eq!(ct, OPENMETRICS);
        assert!(om.ends_with("# EOF\n") && om.contains("# TYPE rmc_cycles counter\n"), "{om}");
    }
}
