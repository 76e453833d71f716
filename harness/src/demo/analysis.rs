//! What a demo run achieved, computed from the daemon's per-cycle record (`cycles.mcap`, or
//! `cycles.csv`):
//! tracking error against the certified envelope, torques. Pure: text in, figures out.
use anyhow::Result;

/// The per-cycle record of `rmcd serve` (`cycles.mcap` or `cycles.csv`), as columns.
#[derive(Debug, Clone, Default)]
pub struct Cycles {
    /// Joints.
    pub n: usize,
    /// State seq.
    pub seq: Vec<u64>,
    /// Lifecycle: 0 inactive, 1 active, 2 fault.
    pub state: Vec<u8>,
    /// Measured positions, per cycle (rad or m).
    pub q: Vec<Vec<f64>>,
    /// Desired positions, per cycle (NaN where the law was not active).
    pub q_des: Vec<Vec<f64>>,
    /// Torques sent, per cycle (N·m or N).
    pub tau: Vec<Vec<f64>>,
    /// Response time (state publish → torque publish), ns.
    pub response_ns: Vec<u64>,
}

impl Cycles {
    /// Parses `cycles.csv` ([`rmcd::record::parse_csv`]); `origin` names the file in errors. A
    /// torn last line (the writer was killed mid-record: no newline, or a CRC that does not
    /// match) is dropped and counted in the second value.
    pub fn parse(text: &str, origin: &str) -> Result<(Cycles, usize)> {
        let rec = rmcd::record::parse_csv(text, origin)?;
        Ok((Cycles::from_record(&rec), rec.torn))
    }

    /// Parses `cycles.mcap` ([`rmcd::record::parse_mcap`]); a file cut short (its writer was
    /// killed) counts 1 in the second value, its unfinished last chunk lost.
    pub fn parse_mcap(bytes: &[u8], origin: &str) -> Result<(Cycles, usize)> {
        let rec = rmcd::record::parse_mcap(bytes, origin)?;
        Ok((Cycles::from_record(&rec), rec.torn))
    }

    /// The columns of a parsed record.
    pub fn from_record(rec: &rmcd::record::CsvRecord) -> Cycles {
        let n = rec.n;
        let mut c = Cycles { n, ..Default::default() };
        for r in &rec.rows {
            c.seq.push(r.seq);
            c.state.push(r.state.min(u8::MAX as u32) as u8);
            c.response_ns.push(r.timing_ns[3]);
            c.q.push(r.q[..n].to_vec());
            c.q_des.push(r.q_des[..n].to_vec());
            c.tau.push(r.tau[..n].to_vec());
        }
        c
    }

    /// Cycles recorded.
    pub fn len(&self) -> usize {
        self.seq.len()
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.seq.is_empty()
    }
}

/// Tracking and effort figures of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct Tracking {
    /// Active cycles analysed.
    pub active_cycles: usize,
    /// Time of each active cycle since activation (s).
    pub t: Vec<f64>,
    /// ‖e(t)‖ (rad) at each active cycle.
    pub e_norm: Vec<f64>,
    /// The certified envelope at each active cycle (rad); empty when not certified.
    pub envelope: Vec<f64>,
    /// Settling time used for the "after settling" figures (s).
    pub settle_s: f64,
    /// RMS of e_i over the active cycles, per joint (rad).
    pub rms_per_joint: Vec<f64>,
    /// RMS of ‖e‖ over the active cycles (rad).
    pub rms: f64,
    /// max |e_i| after settling, per joint (rad).
    pub max_settled_per_joint: Vec<f64>,
    /// max ‖e‖ after settling (rad); NaN when no active cycle came after settling.
    pub max_settled: f64,
    /// max ‖e‖ over the whole run (rad).
    pub max: f64,
    /// Active cycles where ‖e‖ exceeded the certified envelope.
    pub envelope_violations: u64,
    /// Largest ‖e‖ / envelope over the run.
    pub worst_envelope_ratio: f64,
    /// Peak |τ_i| per joint over every cycle (N·m).
    pub torque_peak: Vec<f64>,
    /// RMS τ_i per joint over every cycle (N·m).
    pub torque_rms: Vec<f64>,
}

/// Chatter and saturation of the torques sent (rmc_control::effort) over the active cycles after
/// settling (`settle_s` since the first active cycle), with the limits per joint.
pub fn effort(c: &Cycles, tau_max: &[f64], period_s: f64, settle_s: f64) -> rmc_control::effort::Effort {
    let mut m = rmc_control::effort::EffortMeter::new(tau_max, c.n);
    let first = c.state.iter().position(|&s| s == 1).map(|i| c.seq[i]);
    let mut prev: Option<u64> = None;
    for k in 0..c.len() {
        let Some(s0) = first else { break };
        if c.state[k] != 1 || ((c.seq[k] - s0) as f64 * period_s) < settle_s {
            continue;
        }
        if prev.is_some_and(|p| c.seq[k] != p + 1) {
            m.break_sequence();
        }
        prev = Some(c.seq[k]);
        m.push(&rmc_dynamics::joint_vector(&c.tau[k]));
    }
    m.effort()
}

/// Analyses the active cycles: `period_s` is the control period, `envelope(t)` the certified
/// bound on ‖e(t)‖ (none when not certified), `settle_s` the time after which "settled"
/// figures are taken. Time counts from the first active cycle, as in the daemon.
pub fn track(c: &Cycles, period_s: f64, envelope: Option<&dyn Fn(f64) -> f64>, settle_s: f64) -> Tracking {
    let n = c.n;
    let first = c.state.iter().position(|&s| s == 1).map(|i| c.seq[i]);
    let mut t = Vec::new();
    let mut e_norm = Vec::new();
    let mut env = Vec::new();
    let mut sum2 = vec![0.0; n];
    let mut sum_norm2 = 0.0;
    let mut max_settled_j = vec![0.0f64; n];
    let (mut max_settled, mut max, mut worst) = (0.0f64, 0.0f64, 0.0f64);
    let mut violations = 0;
    let mut settled = 0usize;
    for k in 0..c.len() {
        if c.state[k] != 1 {
            continue;
        }
        let Some(s0) = first else { break };
        let tk = (c.seq[k] - s0) as f64 * period_s;
        let mut e2 = 0.0;
        for i in 0..n {
            let e = c.q[k][i] - c.q_des[k][i];
            sum2[i] += e * e;
            e2 += e * e;
            if tk >= settle_s {
                max_settled_j[i] = max_settled_j[i].max(e.abs());
            }
        }
        let en = e2.sqrt();
        sum_norm2 += e2;
        max = max.max(en);
        if tk >= settle_s {
            max_settled = max_settled.max(en);
            settled += 1;
        }
        if let Some(f) = envelope {
            let b = f(tk);
            env.push(b);
            // ‖e‖ that is not a number is a violation, never a pass.
            if !en.is_finite() || en > b {
                violations += 1;
            }
            worst = worst.max(en / b);
        }
        t.push(tk);
        e_norm.push(en);
    }
    if settled == 0 {
        // Nothing after settling (a short or faulted run): no figure rather than a false zero.
        max_settled = f64::NAN;
        max_settled_j.iter_mut().for_each(|x| *x = f64::NAN);
    }
    let m = t.len().max(1) as f64;
    let all = c.len().max(1) as f64;
    let mut peak = vec![0.0f64; n];
    let mut tsum = vec![0.0; n];
    for row in &c.tau {
        for i in 0..n {
            peak[i] = peak[i].max(row[i].abs());
            tsum[i] += row[i] * row[i];
        }
    }
    Tracking {
        active_cycles: t.len(),
        t,
        e_norm,
        envelope: env,
        settle_s,
        rms_per_joint: sum2.iter().map(|s| (s / m).sqrt()).collect(),
        rms: (sum_norm2 / m).sqrt(),
        max_settled_per_joint: max_settled_j,
        max_settled,
        max,
        envelope_violations: violations,
        worst_envelope_ratio: worst,
        torque_peak: peak,
        torque_rms: tsum.iter().map(|s| (s / all).sqrt()).collect(),
    }
}

/// The settling time of a certified run: when the envelope has come within 10 % of its
/// ultimate value, at least 1 s and at most half the run. Uncertified: 1 s (or half the run).
pub fn settling_time(envelope: Option<&dyn Fn(f64) -> f64>, ultimate: f64, duration_s: f64) -> f64 {
    let cap = (0.5 * duration_s).max(0.0);
    let mut ts = 1.0;
    if let Some(f) = envelope
        && ultimate.is_finite()
        && ultimate > 0.0
    {
        let mut t = 0.0;
        while t < duration_s && f(t) > 1.1 * ultimate {
            t += 0.01;
        }
        ts = f64::max(ts, t);
    }
    ts.min(cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// (seq, lifecycle, q, q_d, τ) of a 2-joint record.
    type Row = (u64, u8, [f64; 2], [f64; 2], [f64; 2]);

    fn csv(rows: &[Row]) -> String {
        let mut s = String::from(
            "seq,stamp_ns,state,q1,q2,qd1,qd2,q_des1,q_des2,tau1,tau2,state_age_ns,compute_ns,publish_ns,response_ns\n",
        );
        for (seq, st, q, d, t) in rows {
            s += &format!("{seq},0,{st},{},{},0,0,{},{},{},{},1,2,3,4000\n", q[0], q[1], d[0], d[1], t[0], t[1]);
        }
        s
    }

    #[test]
    fn figures_of_a_known_record() {
        let rows = [
            (0, 0, [0.0, 0.0], [f64::NAN, f64::NAN], [0.0, 0.0]),
            (1, 1, [0.3, 0.4], [0.0, 0.0], [1.0, -2.0]),
            (2, 1, [0.0, 0.1], [0.0, 0.0], [-3.0, 0.0]),
            (3, 1, [0.0, 0.0], [0.0, 0.2], [0.0, 0.0]),
        ];
        let (c, torn) = Cycles::parse(&csv(&rows), "x.csv").unwrap();
        assert_eq!((c.len(), torn, c.n), (4, 0, 2));
        let env = |t: f64| 0.45 - t * 100.0; // 0.45 at the first active cycle, then 0.35, 0.25
        let r = track(&c, 0.001, Some(&env), 0.0015);
        assert_eq!(r.active_cycles, 3);
        assert_eq!(r.t, vec![0.0, 0.001, 0.002]);
        assert!((r.e_norm[0] - 0.5).abs() < 1e-12);
        assert_eq!(r.envelope_violations, 1, "0.5 > 0.45 only at the first");
        assert!((r.rms - ((0.25 + 0.01 + 0.04) / 3.0f64).sqrt()).abs() < 1e-12);
        assert!((r.rms_per_joint[0] - (0.09f64 / 3.0).sqrt()).abs() < 1e-12);
        assert!((r.max_settled - 0.2).abs() < 1e-12, "only t = 2 ms is settled");
        assert_eq!(r.max_settled_per_joint, vec![0.0, 0.2]);
        assert_eq!(r.torque_peak, vec![3.0, 2.0]);
        assert!((r.torque_rms[0] - (10.0f64 / 4.0).sqrt()).abs() < 1e-12);
        assert!((r.max - 0.5).abs() < 1e-12);
    }

    #[test]
    fn the_mcap_record_gives_the_same_figures_as_the_csv() {
        let rows = [
            (0, 0, [0.0, 0.0], [f64::NAN, f64::NAN], [0.0, 0.0]),
            (1, 1, [0.3, 0.4], [0.0, 0.0], [1.0, -2.0]),
            (2, 1, [0.0, 0.1], [0.0, 0.0], [-3.0, 0.0]),
        ];
        let (c, _) = Cycles::parse(&csv(&rows), "x.csv").unwrap();
        let path = std::env::temp_dir().join(format!("rmc-analysis-{}.mcap", std::process::id()));
        let meta = std::collections::BTreeMap::from([("joints".to_string(), "2".to_string())]);
        let mut w = rmc_recording::McapWriter::create(&path, &rmcd::record::SPEC, "arm0", &meta).unwrap();
        let rec = rmcd::record::parse_csv(&csv(&rows), "x.csv").unwrap();
        for r in &rec.rows {
            w.write(&r.values(2), w.unix_ns(r.stamp_ns)).unwrap();
        }
        w.finish().unwrap();
        let (m, torn) = Cycles::parse_mcap(&std::fs::read(&path).unwrap(), "x.mcap").unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!((torn, m.n, m.seq.clone(), m.state.clone()), (0, 2, c.seq.clone(), c.state.clone()));
        assert_eq!(track(&m, 0.001, None, 0.0), track(&c, 0.001, None, 0.0));
    }

    #[test]
    fn a_torn_last_line_is_dropped_and_counted_and_garbage_is_an_error() {
        let mut s = csv(&[(0, 1, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), (1, 1, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0])]);
        s.truncate(s.len() - 7);
        let (c, torn) = Cycles::parse(&s, "x.csv").unwrap();
        assert_eq!((c.len(), torn), (1, 1));
        let bad = s.replace("0,0,1,0,0", "0,0,1,zz,0");
        let e = Cycles::parse(&bad, "x.csv").unwrap_err().to_string();
        assert!(e.contains("x.csv:2") && e.contains("q1"), "{e}");
        assert!(Cycles::parse("", "y.csv").unwrap_err().to_string().contains("y.csv"));
    }

    #[test]
    fn a_tracking_error_that_is_not_a_number_violates_the_envelope() {
        let rows = [(0, 1, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), (1, 1, [f64::NAN, 0.0], [0.0, 0.0], [0.0, 0.0])];
        let (c, _) = Cycles::parse(&csv(&rows), "x.csv").unwrap();
        let env = |_: f64| 1.0;
        assert_eq!(track(&c, 0.001, Some(&env), 0.0).envelope_violations, 1);
    }

    #[test]
    fn settling_follows_the_envelope() {
        let env = |t: f64| 0.1 + (-t).exp();
        let ts = settling_time(Some(&env), 0.1, 100.0);
        assert!((ts - (100f64).ln()).abs() < 0.02, "0.1 + e^-t ≤ 0.11 from t = ln 100: {ts}");
        assert_eq!(settling_time(None, f64::NAN, 100.0), 1.0);
        assert_eq!(settling_time(Some(&env), 0.1, 3.0), 1.5);
    }
}
