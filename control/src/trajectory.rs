//! Desired trajectories (C², assumption A5) and their bounds `b0, b1, b2 = sup ‖q_d‖, ‖q̇_d‖, ‖q̈_d‖`.
use rmc_dynamics::{JointVector, Model, joint_vector};
use rmc_enclosure::Interval;

/// `(q_d, q̇_d, q̈_d)` at one instant.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Desired {
    /// Position (rad).
    pub q: JointVector,
    /// Velocity (rad/s).
    pub qd: JointVector,
    /// Acceleration (rad/s²).
    pub qdd: JointVector,
}

/// The suprema of the trajectory's norms, and whether they are guaranteed (closed form or exact
/// per-segment extrema) rather than sampled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectoryBounds {
    /// sup ‖q_d‖ (rad).
    pub b0: f64,
    /// sup ‖q̇_d‖ (rad/s).
    pub b1: f64,
    /// sup ‖q̈_d‖ (rad/s²).
    pub b2: f64,
}

/// A trajectory error, naming the `trajectory.*` key.
#[derive(Debug, Clone, PartialEq)]
pub struct TrajectoryError {
    /// Key, e.g. `trajectory.waypoints`.
    pub key: String,
    /// What was expected.
    pub message: String,
}

impl std::fmt::Display for TrajectoryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.key, self.message)
    }
}
impl std::error::Error for TrajectoryError {}

fn terr(key: &str, message: impl Into<String>) -> TrajectoryError {
    TrajectoryError { key: key.into(), message: message.into() }
}

/// A C² desired trajectory.
#[derive(Clone, Debug, PartialEq)]
pub enum Trajectory {
    /// `q_d,i = o_i + a_i sin(ω_i t + φ_i)`.
    Sinusoid {
        /// Offsets.
        offset: Vec<f64>,
        /// Amplitudes.
        amplitude: Vec<f64>,
        /// ω = 2π f.
        omega: Vec<f64>,
        /// Phases.
        phase: Vec<f64>,
    },
    /// Rest-to-rest quintic (minimum-jerk) segments `p_k + (p_{k+1} − p_k) s(τ/T_k)`,
    /// `s(x) = 10x³ − 15x⁴ + 6x⁵`; holds the last waypoint afterwards.
    Quintic {
        /// Waypoints.
        waypoints: Vec<Vec<f64>>,
        /// Segment durations (s).
        durations: Vec<f64>,
    },
    /// Natural cubic spline through samples (C²); holds the last sample afterwards.
    Spline {
        /// Knot times.
        times: Vec<f64>,
        /// Segments.
        segments: Vec<CubicSegment>,
    },
}

/// One cubic per joint on `[t_i, t_{i+1}]`: `q = a + b τ + c τ² + d τ³`, `τ = t − t_i`.
#[derive(Clone, Debug, PartialEq)]
pub struct CubicSegment {
    /// Start time.
    pub t0: f64,
    /// Per joint `[a, b, c, d]` of `a + bτ + cτ² + dτ³`.
    pub coef: Vec<[f64; 4]>,
}

impl Trajectory {
    /// Slotine–Li's benchmark: `q_d1 = 30°(1 − cos 2πt)`, `q_d2 = 45°(1 − cos 2πt)`, i.e. a
    /// sinusoid of offset = amplitude and phase −π/2.
    pub fn slotine_li() -> Trajectory {
        let a = [30f64.to_radians(), 45f64.to_radians()];
        Trajectory::Sinusoid {
            offset: a.to_vec(),
            amplitude: a.to_vec(),
            omega: vec![2.0 * std::f64::consts::PI; 2],
            phase: vec![-std::f64::consts::FRAC_PI_2; 2],
        }
    }

    /// Quintic segments, checked.
    pub fn quintic(waypoints: Vec<Vec<f64>>, durations: Vec<f64>) -> Result<Trajectory, TrajectoryError> {
        if waypoints.len() < 2 {
            return Err(terr("trajectory.waypoints", "at least two waypoints"));
        }
        if durations.len() != waypoints.len() - 1 {
            return Err(terr(
                "trajectory.durations_s",
                format!("{} durations (one per segment), got {}", waypoints.len() - 1, durations.len()),
            ));
        }
        if let Some(d) = durations.iter().find(|d| !(**d > 0.0 && d.is_finite())) {
            return Err(terr("trajectory.durations_s", format!("durations > 0 s, got {d}")));
        }
        Ok(Trajectory::Quintic { waypoints, durations })
    }

    /// A natural cubic spline through `(t_k, q_k)` (times strictly increasing).
    pub fn spline(times: Vec<f64>, q: Vec<Vec<f64>>) -> Result<Trajectory, TrajectoryError> {
        let m = times.len();
        if m < 2 || q.len() != m {
            return Err(terr("trajectory.file", "at least two samples, one position row per time"));
        }
        if let Some(k) = (1..m).find(|&k| !(times[k] > times[k - 1])) {
            return Err(terr("trajectory.file", format!("strictly increasing times, row {} is not", k + 1)));
        }
        let n = q[0].len();
        let mut segs: Vec<CubicSegment> =
            (0..m - 1).map(|k| CubicSegment { t0: times[k], coef: vec![[0.0; 4]; n] }).collect();
        for j in 0..n {
            // Natural spline: second derivatives M_k from a tridiagonal system (Thomas algorithm).
            let h: Vec<f64> = (0..m - 1).map(|k| times[k + 1] - times[k]).collect();
            let y: Vec<f64> = q.iter().map(|r| r[j]).collect();
            let mut mm = vec![0.0; m];
            if m > 2 {
                let k = m - 2;
                let mut a = vec![0.0; k];
                let mut b = vec![0.0; k];
                let mut c = vec![0.0; k];
                let mut d = vec![0.0; k];
                for i in 0..k {
                    a[i] = h[i];
                    b[i] = 2.0 * (h[i] + h[i + 1]);
                    c[i] = h[i + 1];
                    d[i] = 6.0 * ((y[i + 2] - y[i + 1]) / h[i + 1] - (y[i + 1] - y[i]) / h[i]);
                }
                for i in 1..k {
                    let w = a[i] / b[i - 1];
                    b[i] -= w * c[i - 1];
                    d[i] -= w * d[i - 1];
                }
                let mut x = vec![0.0; k];
                x[k - 1] = d[k - 1] / b[k - 1];
                for i in (0..k - 1).rev() {
                    x[i] = (d[i] - c[i] * x[i + 1]) / b[i];
                }
                mm[1..m - 1].copy_from_slice(&x);
            }
            for s in 0..m - 1 {
                let hs = h[s];
                segs[s].coef[j] = [
                    y[s],
                    (y[s + 1] - y[s]) / hs - hs * (2.0 * mm[s] + mm[s + 1]) / 6.0,
                    mm[s] / 2.0,
                    (mm[s + 1] - mm[s]) / (6.0 * hs),
                ];
            }
        }
        Ok(Trajectory::Spline { times, segments: segs })
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        match self {
            Trajectory::Sinusoid { offset, .. } => offset.len(),
            Trajectory::Quintic { waypoints, .. } => waypoints[0].len(),
            Trajectory::Spline { segments, .. } => segments[0].coef.len(),
        }
    }

    /// The time after which the trajectory is at rest (None: it never ends).
    pub fn duration(&self) -> Option<f64> {
        match self {
            Trajectory::Sinusoid { .. } => None,
            Trajectory::Quintic { durations, .. } => Some(durations.iter().sum()),
            Trajectory::Spline { times, .. } => times.last().copied(),
        }
    }

    /// The common period if every joint's motion repeats with it (sinusoids with
    /// commensurate frequencies, checked against `max_period`).
    pub fn period(&self, max_period: f64) -> Option<f64> {
        let Trajectory::Sinusoid { omega, amplitude, .. } = self else { return None };
        let periods: Vec<f64> = omega
            .iter()
            .zip(amplitude)
            .filter(|(w, a)| **w > 0.0 && **a != 0.0)
            .map(|(w, _)| 2.0 * std::f64::consts::PI / w)
            .collect();
        if periods.is_empty() {
            return Some(0.0);
        }
        let base = periods.iter().copied().fold(0.0, f64::max);
        (1..=64).map(|k| base * k as f64).take_while(|t| *t <= max_period).find(|t| {
            periods.iter().all(|p| {
                let r = t / p;
                (r - r.round()).abs() < 1e-9 * r.max(1.0)
            })
        })
    }

    /// `(q_d, q̇_d, q̈_d)` at time `t` (s). No allocation.
    pub fn sample(&self, t: f64) -> Desired {
        let mut d = Desired::default();
        match self {
            Trajectory::Sinusoid { offset, amplitude, omega, phase } => {
                for i in 0..offset.len() {
                    let (s, c) = (omega[i] * t + phase[i]).sin_cos();
                    d.q[i] = offset[i] + amplitude[i] * s;
                    d.qd[i] = amplitude[i] * omega[i] * c;
                    d.qdd[i] = -amplitude[i] * omega[i] * omega[i] * s;
                }
            }
            Trajectory::Quintic { waypoints, durations } => {
                let mut t0 = 0.0;
                let last = waypoints.len() - 1;
                let mut seg = last;
                for (k, dur) in durations.iter().enumerate() {
                    if t < t0 + dur {
                        seg = k;
                        break;
                    }
                    t0 += dur;
                }
                if seg == last {
                    d.q = joint_vector(&waypoints[last]);
                } else {
                    let tt = durations[seg];
                    let x = ((t - t0) / tt).clamp(0.0, 1.0);
                    let s = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x);
                    let sd = 30.0 * x * x * (1.0 - x) * (1.0 - x) / tt;
                    let sdd = 60.0 * x * (1.0 - 3.0 * x + 2.0 * x * x) / (tt * tt);
                    for i in 0..waypoints[0].len() {
                        let (a, b) = (waypoints[seg][i], waypoints[seg + 1][i]);
                        d.q[i] = a + (b - a) * s;
                        d.qd[i] = (b - a) * sd;
                        d.qdd[i] = (b - a) * sdd;
                    }
                }
            }
            Trajectory::Spline { times, segments } => {
                let tl = *times.last().unwrap_or(&0.0);
                let (s, tau, hold) = if t >= tl {
                    let s = segments.len() - 1;
                    (s, times[s + 1] - times[s], true)
                } else {
                    let s = match times.binary_search_by(|x| x.partial_cmp(&t).unwrap_or(std::cmp::Ordering::Less)) {
                        Ok(i) => i.min(segments.len() - 1),
                        Err(i) => i.saturating_sub(1).min(segments.len() - 1),
                    };
                    (s, (t - segments[s].t0).max(0.0), false)
                };
                for (i, [a, b, c, dd]) in segments[s].coef.iter().enumerate() {
                    d.q[i] = a + tau * (b + tau * (c + tau * dd));
                    if !hold {
                        d.qd[i] = b + tau * (2.0 * c + 3.0 * dd * tau);
                        d.qdd[i] = 2.0 * c + 6.0 * dd * tau;
                    }
                }
            }
        }
        d
    }

    /// Per-joint suprema of |q_d,i|, |q̇_d,i|, |q̈_d,i| and the extremes (min, max) of q_d,i,
    /// guaranteed (outward-rounded upper bounds of the suprema, lower and upper bounds of the
    /// extremes): the closed forms of sinusoids (`|o| + A`, `Aω`, `Aω²`, `o ± A`) and quintics
    /// (`15/8 |Δ|/T`, `10/√3 |Δ|/T²`, the end points) evaluated in interval arithmetic; per spline
    /// segment, [`cubic_extrema`] (bisection with interval Horner to a relative `10⁻⁹`).
    pub fn joint_extrema(&self) -> Vec<[f64; 5]> {
        let n = self.dof();
        let c = Interval::point;
        let mut out = vec![[0.0, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY]; n];
        match self {
            Trajectory::Sinusoid { offset, amplitude, omega, .. } => {
                for i in 0..n {
                    let (o, a, w) = (c(offset[i]), c(amplitude[i]).abs(), c(omega[i]));
                    out[i] = [(o.abs() + a).hi(), (a * w).hi(), (a * w * w).hi(), (o - a).lo(), (o + a).hi()];
                }
            }
            Trajectory::Quintic { waypoints, durations } => {
                for (k, tt) in durations.iter().enumerate() {
                    let t = c(*tt);
                    for i in 0..n {
                        let (a, b) = (waypoints[k][i], waypoints[k + 1][i]);
                        let d = (c(b) - c(a)).abs();
                        let o = &mut out[i];
                        o[0] = o[0].max(a.abs()).max(b.abs());
                        o[1] = o[1].max((d * c(15.0) / c(8.0) / t).hi());
                        o[2] = o[2].max((d * c(10.0) / c(3.0).sqrt() / (t * t)).hi());
                        o[3] = o[3].min(a).min(b);
                        o[4] = o[4].max(a).max(b);
                    }
                }
            }
            Trajectory::Spline { times, segments } => {
                for (s, seg) in segments.iter().enumerate() {
                    let h = c(times[s + 1]) - c(times[s]);
                    for (i, coef) in seg.coef.iter().enumerate() {
                        let e = cubic_extrema(coef, h);
                        let o = &mut out[i];
                        o[0] = o[0].max(e[0]);
                        o[1] = o[1].max(e[1]);
                        o[2] = o[2].max(e[2]);
                        o[3] = o[3].min(e[3]);
                        o[4] = o[4].max(e[4]);
                    }
                }
            }
        }
        out
    }

    /// Interval enclosures of `(q_d, q̇_d, q̈_d)` over every `t ∈ [t0, t1]`, per joint, with
    /// outward rounding: interval sine and cosine of the phase for sinusoids, interval Horner
    /// evaluation of the polynomials of the quintic and spline segments the interval touches
    /// (their hull), the held rest point after the end. Valid for every t in the interval.
    pub fn enclose(&self, t0: f64, t1: f64) -> [Vec<Interval>; 3] {
        match self {
            Trajectory::Sinusoid { offset, amplitude, omega, phase } => {
                enclose_sinusoid([offset, amplitude, omega, phase], t0, t1)
            }
            Trajectory::Quintic { waypoints, durations } => enclose_quintic(waypoints, durations, t0, t1),
            Trajectory::Spline { times, segments } => {
                let n = self.dof();
                let mut hull = Hull::new(n);
                let last = times.len().saturating_sub(1);
                for (s, seg) in segments.iter().enumerate() {
                    let (a, b) = (times[s], times[s + 1]);
                    if !(t1 < a || t0 > b) {
                        hull.add(enclose_cubic(seg, n, (a, b), t0, t1));
                    }
                }
                if t1 >= times[last] {
                    // Held at the last sample (at rest) afterwards.
                    let d = self.sample(times[last] + 1.0);
                    hull.add([(0..n).map(|i| Interval::point(d.q[i])).collect(), hull.zero(), hull.zero()]);
                }
                hull.finish()
            }
        }
    }

    /// `b0, b1, b2`, each `sqrt(Σ_i sup|·_i|²)` ≥ the sup of the norm, rounded up: guaranteed
    /// upper bounds (the per-joint suprema of [`Self::joint_extrema`] are upper bounds too).
    pub fn bounds(&self) -> TrajectoryBounds {
        let e = self.joint_extrema();
        let norm = |k: usize| rmc_enclosure::round::norm_up(e.iter().map(|x| x[k]));
        TrajectoryBounds { b0: norm(0), b1: norm(1), b2: norm(2) }
    }

    /// Checks the joint count and the model's position and velocity limits.
    pub fn check_against(&self, model: &Model) -> Result<(), TrajectoryError> {
        if self.dof() != model.dof() {
            return Err(terr("trajectory", format!("{} joints (the model's), got {}", model.dof(), self.dof())));
        }
        for (i, (x, j)) in self.joint_extrema().iter().zip(model.joints()).enumerate() {
            if let Some((lo, hi)) = j.limits.position
                && (x[3] < lo - 1e-12 || x[4] > hi + 1e-12)
            {
                return Err(terr(
                    "trajectory",
                    format!(
                        "joint {} ('{}') within its limits [{lo}, {hi}] rad, but q_d spans [{:.4}, {:.4}] rad",
                        i + 1,
                        j.name,
                        x[3],
                        x[4]
                    ),
                ));
            }
            if let Some(v) = j.limits.velocity
                && x[1] > v
            {
                return Err(terr(
                    "trajectory",
                    format!(
                        "joint {} ('{}') within its velocity limit {v} rad/s, but |q̇_d| reaches {:.4}",
                        i + 1,
                        j.name,
                        x[1]
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// The running interval hull of enclosures `(q, q̇, q̈)` of `n` joints.
struct Hull {
    n: usize,
    acc: Option<[Vec<Interval>; 3]>,
}

impl Hull {
    /// Empty.
    fn new(n: usize) -> Hull {
        Hull { n, acc: None }
    }
    /// `n` zeros.
    fn zero(&self) -> Vec<Interval> {
        vec![Interval::ZERO; self.n]
    }
    /// The hull with `v`, componentwise.
    fn add(&mut self, v: [Vec<Interval>; 3]) {
        self.acc = Some(match self.acc.take() {
            None => v,
            Some(a) => core::array::from_fn(|k| a[k].iter().zip(&v[k]).map(|(x, y)| x.hull(*y)).collect()),
        })
    }
    /// The hull, zeros when nothing was added.
    fn finish(self) -> [Vec<Interval>; 3] {
        let zero = self.zero();
        self.acc.unwrap_or_else(|| [zero.clone(), zero.clone(), zero])
    }
}

/// `q_d,i = o_i + a_i sin θ_i`, `q̇_d,i = a_i ω_i cos θ_i`, `q̈_d,i = −a_i ω_i² sin θ_i` with the
/// interval phase `θ_i = ω_i [t0, t1] + φ_i`. `[offset, amplitude, omega, phase]`.
fn enclose_sinusoid([offset, amplitude, omega, phase]: [&Vec<f64>; 4], t0: f64, t1: f64) -> [Vec<Interval>; 3] {
    let n = offset.len();
    let t = Interval::hull_of(t0, t1);
    let (mut q, mut qd, mut qdd) = (vec![Interval::ZERO; n], vec![Interval::ZERO; n], vec![Interval::ZERO; n]);
    for i in 0..n {
        let th = t.mul_f(omega[i]) + Interval::point(phase[i]);
        let (s, c) = th.sin_cos();
        let a = Interval::point(amplitude[i]);
        let w = Interval::point(omega[i]);
        q[i] = Interval::point(offset[i]) + a * s;
        qd[i] = a * w * c;
        qdd[i] = -(a * w * w * s);
    }
    [q, qd, qdd]
}

/// The hull over the quintic segments `[a, b]` that `[t0, t1]` touches of
/// `p_k + (p_{k+1} − p_k) s(x)`, `x = (t − a)/T_k ∈ [0, 1]`, `s(x) = 10x³ − 15x⁴ + 6x⁵`,
/// `ṡ = 30x²(1 − x)²/T_k`, `s̈ = 60x(1 − 3x + 2x²)/T_k²`; and the last waypoint at rest after
/// the end.
fn enclose_quintic(waypoints: &[Vec<f64>], durations: &[f64], t0: f64, t1: f64) -> [Vec<Interval>; 3] {
    let n = waypoints.first().map_or(0, |w| w.len());
    let mut hull = Hull::new(n);
    let mut start = 0.0;
    let c = |v: f64| Interval::point(v);
    for (k, tt) in durations.iter().enumerate() {
        let (a, b) = (start, start + tt);
        start = b;
        if t1 < a || t0 > b {
            continue;
        }
        let x =
            ((Interval::hull_of(t0.max(a), t1.min(b)) - c(a)) / c(*tt)).intersect_or_self(Interval::hull_of(0.0, 1.0));
        let x2 = x * x;
        let s = x2 * x * (c(10.0) - c(15.0) * x + c(6.0) * x2);
        let one = c(1.0) - x;
        let sd = (c(30.0) * x2 * one * one) / c(*tt);
        let sdd = (c(60.0) * x * (c(1.0) - c(3.0) * x + c(2.0) * x2)) / c(tt * tt);
        let (mut q, mut qd, mut qdd) = (hull.zero(), hull.zero(), hull.zero());
        for i in 0..n {
            let (p0, p1) = (waypoints[k][i], waypoints[k + 1][i]);
            let d = c(p1 - p0);
            q[i] = c(p0) + d * s;
            qd[i] = d * sd;
            qdd[i] = d * sdd;
        }
        hull.add([q, qd, qdd]);
    }
    if t1 >= start {
        let last =
            waypoints.last().map(|w| w.iter().map(|x| Interval::point(*x)).collect()).unwrap_or_else(|| hull.zero());
        hull.add([last, hull.zero(), hull.zero()]);
    }
    hull.finish()
}

/// One spline segment on `[a, b]` over the part of `[t0, t1]` it covers, by interval Horner:
/// `q = a + τ(b + τ(c + τd))`, `q̇ = b + τ(2c + 3dτ)`, `q̈ = 2c + 6dτ`, `τ = t − a ∈ [0, b − a]`.
fn enclose_cubic(seg: &CubicSegment, n: usize, (a, b): (f64, f64), t0: f64, t1: f64) -> [Vec<Interval>; 3] {
    let c = |v: f64| Interval::point(v);
    let tau =
        (Interval::hull_of(t0.max(a), t1.min(b)) - c(a)).intersect_or_self(Interval::hull_of(0.0, (b - a).next_up()));
    let (mut q, mut qd, mut qdd) = (vec![Interval::ZERO; n], vec![Interval::ZERO; n], vec![Interval::ZERO; n]);
    for (i, [ca, cb, cc, cd]) in seg.coef.iter().enumerate() {
        q[i] = c(*ca) + tau * (c(*cb) + tau * (c(*cc) + tau * c(*cd)));
        qd[i] = c(*cb) + tau * (c(2.0 * cc) + c(3.0) * c(*cd) * tau);
        qdd[i] = c(2.0 * cc) + c(6.0) * c(*cd) * tau;
    }
    [q, qd, qdd]
}

/// Guaranteed extrema of one cubic `q(x) = a + bx + cx² + dx³` over `x ∈ [0, h]` (`h` an
/// enclosure of the segment's length): `[sup|q|, sup|q'|, sup|q''|, min q, max q]` (the first
/// three and the last rounded up, the fourth down). `q''` is affine: its ends. `q` and `q'`: a
/// branch and bound over sub-intervals of `[0, h]` — the interval Horner enclosure of each
/// (valid for every `x` in it), the value at its midpoint (a point, reached), and a sub-interval
/// whose enclosure exceeds the best point value by more than `10⁻⁹` of it (or `10⁻¹⁵` of the
/// function's scale) is bisected; the bound is the largest enclosure over the final cover, so it
/// is an upper bound whenever the search stops (at most 4096 sub-intervals per function).
pub fn cubic_extrema(&[a, b, cc, d]: &[f64; 4], h: Interval) -> [f64; 5] {
    let c = Interval::point;
    let x0 = Interval::hull_of(0.0, h.hi());
    let q = |x: Interval| c(a) + x * (c(b) + x * (c(cc) + x * c(d)));
    let v = |x: Interval| c(b) + x * (c(2.0) * c(cc) + c(3.0) * c(d) * x);
    let acc = |x: Interval| c(2.0) * c(cc) + c(6.0) * c(d) * x;
    // sup over x ∈ [0, h] of f(x), rounded up: `f` an interval extension, `df` one of f'; each
    // piece `X` encloses f by the natural form ∩ the mean-value form `f(m) + f'(X)(X − m)`
    // (second order near a maximum, where f' ≈ 0).
    let sup = |f: &dyn Fn(Interval) -> Interval, df: &dyn Fn(Interval) -> Interval| -> f64 {
        let enclose = |x: Interval| {
            let m = c(x.mid());
            let mv = f(m) + df(x) * (x - m);
            f(x).intersect_or_self(mv)
        };
        let scale = f(x0).mag();
        let mut best = f(c(0.0)).lo().max(f(c(h.lo())).lo());
        let mut work = vec![x0];
        let mut bound = f64::NEG_INFINITY;
        let mut pieces = 0;
        while let Some(x) = work.pop() {
            let y = enclose(x);
            best = best.max(f(c(x.mid())).lo());
            let tol = 1e-9 * best.abs().max(1e-6 * scale).max(1e-300);
            if y.hi() <= best + tol || pieces >= 4096 || x.width() <= 1e-12 * h.hi().max(1e-300) {
                bound = bound.max(y.hi());
            } else {
                let (l, r) = x.bisect();
                work.push(l);
                work.push(r);
                pieces += 1;
            }
        }
        bound.max(best)
    };
    let qmax = sup(&q, &v);
    let qmin = -sup(&|x| -q(x), &|x| -v(x));
    let vmax = sup(&v, &acc).max(sup(&|x| -v(x), &|x| -acc(x)));
    let amax = acc(x0).mag();
    [qmax.max(-qmin), vmax, amax, qmin, qmax]
}

/// Parses a trajectory CSV: a header, then `t, q_1..q_n` (a natural cubic spline is fitted) or
/// `t, q_1..q_n, qd_1..qd_n, qdd_1..qdd_n` (checked for consistency, then splined on q).
pub fn from_csv(text: &str, n: usize) -> Result<Trajectory, TrajectoryError> {
    let key = "trajectory.file";
    let mut times = Vec::new();
    let mut rows = Vec::new();
    let mut derivs = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') || (ln == 0 && line.chars().any(|c| c.is_alphabetic())) {
            continue;
        }
        let vals: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
        let vals = vals.map_err(|_| terr(key, format!("line {}: comma-separated numbers", ln + 1)))?;
        if vals.len() != 1 + n && vals.len() != 1 + 3 * n {
            return Err(terr(
                key,
                format!("line {}: {} or {} columns (t, q[, q̇, q̈]), got {}", ln + 1, 1 + n, 1 + 3 * n, vals.len()),
            ));
        }
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(terr(key, format!("line {}: finite numbers", ln + 1)));
        }
        times.push(vals[0]);
        rows.push(vals[1..1 + n].to_vec());
        if vals.len() == 1 + 3 * n {
            derivs.push(vals[1 + n..].to_vec());
        }
    }
    let traj = Trajectory::spline(times.clone(), rows)?;
    if !derivs.is_empty() {
        // The given derivatives must be those of a C² motion through the positions.
        for (k, d) in derivs.iter().enumerate() {
            let s = traj.sample(times[k]);
            for i in 0..n {
                let tol = 1e-2 * (1.0 + d[i].abs());
                if (s.qd[i] - d[i]).abs() > tol * 10.0 {
                    return Err(terr(
                        key,
                        format!(
                            "row {}: q̇_{} = {} disagrees with the positions (their spline gives {:.4}); not C²",
                            k + 1,
                            i + 1,
                            d[i],
                            s.qd[i]
                        ),
                    ));
                }
            }
        }
    }
    Ok(traj)
}
