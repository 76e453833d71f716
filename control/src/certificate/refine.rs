//! Adaptive subdivision of the tube (DERIVATION.md §8, "Refinement"): a branch and bound for
//! an entrywise supremum `sup_{t, q ∈ q_d(t) + T_r, Θ} |F(q, q̇_d(t), q̈_d(t); Θ)|` of a model
//! quantity `F` (a matrix or vector, flattened column-major).
//!
//! The domain is covered by *cells* `[a, b] × O` (a time span and a box `O ⊆ [−r, r]` of offsets
//! from `q_d`); a cell's configurations are `q_d([a, b]) + O`. Per cell, `upper` is an interval
//! enclosure of `|F|` over the cell (valid for every state in it) and `lower` is `|F|` at the
//! cell's centre (a value the supremum attains or exceeds). The entrywise maximum of `upper`
//! over any set of cells that covers the domain is a valid bound; the maximum of `lower` over
//! all cells evaluated is a lower estimate `LB`. A cell is *settled* when every entry of its
//! `upper` is within `tol` of `LB` (relative to the entry, or to `tol ×` the largest `LB` of its
//! row, for entries near zero); the others are bisected along their widest dimension (time,
//! measured by the width of `q_d([a, b])`, or an offset coordinate) and evaluated again, until
//! every cell is settled or the cell or time budget ends — then the bound is still valid, only looser,
//! and [`Refinement::converged`] is false.
//!
//! Bisection shares floating-point end points (`[lo, m]`, `[m, hi]`), so the children cover
//! the parent exactly; the time boxes come from `Trajectory::enclose`, outward rounded.
use crate::trajectory::Trajectory;
use rayon::prelude::*;
use rmc_enclosure::Interval;
use std::time::{Duration, Instant};

/// One cell: configurations `q_d([a, b]) + off`.
#[derive(Clone, Debug)]
pub struct Cell {
    /// Time span start (s).
    pub a: f64,
    /// Time span end (s).
    pub b: f64,
    /// Offsets from `q_d` (rad or m), a sub-box of `[−r, r]`.
    pub off: Vec<Interval>,
}

/// The boxes a cell stands for: `[q, q̇_d, q̈_d]`, `q = q_d([a, b]) + off`.
pub type CellBoxes = [Vec<Interval>; 3];

impl Cell {
    /// The cell's boxes (outward rounded).
    pub fn boxes(&self, traj: &Trajectory) -> CellBoxes {
        let [qd, v, a] = traj.enclose(self.a, self.b);
        let q = qd.iter().zip(&self.off).map(|(x, o)| *x + *o).collect();
        [q, v, a]
    }

    /// The cell's centre as point boxes: `q_d(t_m) + mid(off)`, `q̇_d(t_m)`, `q̈_d(t_m)`.
    pub fn centre(&self, traj: &Trajectory) -> CellBoxes {
        let t = 0.5 * (self.a + self.b);
        let d = traj.sample(t);
        let n = self.off.len();
        let q = (0..n).map(|i| Interval::point(d.q[i] + self.off[i].mid())).collect();
        let v = (0..n).map(|i| Interval::point(d.qd[i])).collect();
        let a = (0..n).map(|i| Interval::point(d.qdd[i])).collect();
        [q, v, a]
    }

    /// The two halves along the widest dimension: time (its width measured by the width of
    /// `q_d([a, b])`, `qd_width`) or an offset coordinate.
    fn bisect(&self, qd_width: f64) -> [Cell; 2] {
        let (k, w) = self
            .off
            .iter()
            .enumerate()
            .map(|(k, o)| (k, o.hi() - o.lo()))
            .fold((usize::MAX, qd_width), |best, c| if c.1 > best.1 { c } else { best });
        let (mut l, mut r) = (self.clone(), self.clone());
        if k == usize::MAX || w <= 0.0 {
            let m = 0.5 * (self.a + self.b);
            l.b = m;
            r.a = m;
        } else {
            let (lo, hi) = (self.off[k].lo(), self.off[k].hi());
            let m = lo + 0.5 * (hi - lo);
            l.off[k] = Interval::hull_of(lo, m);
            r.off[k] = Interval::hull_of(m, hi);
        }
        [l, r]
    }
}

/// How a refinement ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Refinement {
    /// Every cell settled: the bound is within the tolerance of the sampled value.
    pub converged: bool,
    /// `max_e upper_e / LB_e` over the entries whose `LB` is above the row's floor (1 = exact).
    pub ratio: f64,
    /// Cells evaluated.
    pub cells: usize,
    /// Wall time (s).
    pub elapsed_s: f64,
    /// Not converged: the cell budget ended the search (`true`: reproducible, the same on every
    /// machine) or the wall-time budget did (`false`: a faster machine gets further).
    pub by_cells: bool,
}

impl Refinement {
    /// One line: `within 5 % of the sampled supremum` or `budget ended 1.8× the sampled value`.
    pub fn describe(&self, tol: f64) -> String {
        if self.converged {
            format!("within {:.0} % of the sampled supremum, {:.2} s", tol * 100.0, self.elapsed_s)
        } else {
            format!(
                "the refinement's {} ended at {} cells, {:.2} s: up to {:.2}× the sampled supremum, a valid but looser bound",
                if self.by_cells { "cell budget" } else { "time budget" },
                self.cells,
                self.elapsed_s,
                self.ratio
            )
        }
    }
}

/// Options of [`sup`].
#[derive(Clone, Copy, Debug)]
pub struct RefineOptions {
    /// Relative tolerance against the sampled value.
    pub tol: f64,
    /// Wall-time budget.
    pub budget: Duration,
    /// Cell budget: at most this many cells are evaluated (the search is then deterministic
    /// where it ends before the wall-time budget).
    pub max_cells: usize,
    /// Rows of the flattened matrix (column-major): the near-zero floor of an entry is
    /// `tol ×` the largest `LB` of its row.
    pub rows: usize,
    /// The first `tracked` entries drive the search (`usize::MAX`: all). Entries past them are
    /// carried along, signed, and folded by their maximum over the same covering cells: upper
    /// bounds of further quantities over the cells the search ends with (e.g. `sup F_ii` and
    /// `sup(−F_ii)`, a signed range), not refined for themselves.
    pub tracked: usize,
}

struct Evaluated {
    cell: Cell,
    upper: Vec<f64>,
    qd_width: f64,
}

/// The entrywise supremum of `|F|` over the cells `start` (which must cover the domain), by
/// adaptive bisection (module doc). `upper(boxes)` returns an enclosure of `|F|` over a cell's
/// boxes, flattened; `lower(point)` returns `|F|` at a cell's centre (point boxes: the sampled
/// value, which may use a cheaper evaluation); both must return the same length every time.
/// Entries past [`RefineOptions::tracked`] are any upper bounds (signed) over the cell, folded
/// by their maximum over the final cover without steering the search. Returns the bound and how
/// the search ended.
pub fn sup<F, G, E>(
    traj: &Trajectory,
    start: Vec<Cell>,
    upper: F,
    lower: G,
    o: RefineOptions,
) -> Result<(Vec<f64>, Refinement), E>
where
    F: Fn(&CellBoxes) -> Result<Vec<f64>, E> + Sync,
    G: Fn(&CellBoxes) -> Result<Vec<f64>, E> + Sync,
    E: Send,
{
    let t0 = Instant::now();
    let eval = |c: Cell| -> Result<(Evaluated, Vec<f64>), E> {
        let b = c.boxes(traj);
        let qd_width = b[0].iter().zip(&c.off).map(|(q, o)| (q.hi() - q.lo()) - (o.hi() - o.lo())).fold(0.0, f64::max);
        let up = upper(&b)?;
        let lo = lower(&c.centre(traj))?;
        Ok((Evaluated { cell: c, upper: up, qd_width }, lo))
    };
    let mut cells = 0usize;
    let mut lb: Vec<f64> = Vec::new();
    let mut ub: Vec<f64> = Vec::new();
    let mut open: Vec<Evaluated> = Vec::new();
    let mut batch = start;
    let mut per_cell = 0.0f64;
    loop {
        let tb = Instant::now();
        let n_batch = batch.len();
        let done: Vec<(Evaluated, Vec<f64>)> = batch.into_par_iter().map(eval).collect::<Result<_, E>>()?;
        cells += n_batch;
        if n_batch > 0 {
            per_cell = tb.elapsed().as_secs_f64() / n_batch as f64;
        }
        for (ev, lo) in done {
            if lb.is_empty() {
                lb = vec![f64::NEG_INFINITY; lo.len()];
                ub = vec![f64::NEG_INFINITY; lo.len()];
            }
            for (l, x) in lb.iter_mut().zip(&lo) {
                *l = l.max(*x);
            }
            open.push(ev);
        }
        // Settle what is within the tolerance of the sampled value; fold it into the bound.
        let tracked = o.tracked.min(lb.len());
        let floor = row_floors(&lb[..tracked], o.rows, o.tol);
        let excess = |u: &[f64]| -> f64 {
            u[..tracked]
                .iter()
                .zip(&lb)
                .zip(&floor)
                .map(|((u, l), fl)| (u - l) / (o.tol * l.max(*fl)).max(f64::MIN_POSITIVE))
                .fold(0.0, f64::max)
        };
        let mut unsettled: Vec<(f64, Evaluated)> = Vec::new();
        for ev in open.drain(..) {
            let x = excess(&ev.upper);
            if x <= 1.0 {
                fold(&mut ub, &ev.upper);
            } else {
                unsettled.push((x, ev));
            }
        }
        if unsettled.is_empty() {
            return Ok((ub.clone(), finish(&ub[..tracked], &lb, &floor, true, cells, t0)));
        }
        // Split the worst first, as many as the budget allows (two evaluations per child).
        let left = o.budget.as_secs_f64() - t0.elapsed().as_secs_f64();
        let by_time = if per_cell > 0.0 { (left / (4.0 * per_cell)).floor() as usize } else { unsettled.len() };
        let by_cells = o.max_cells.saturating_sub(cells) / 2;
        let affordable = by_time.min(by_cells);
        if affordable == 0 {
            for (_, ev) in &unsettled {
                fold(&mut ub, &ev.upper);
            }
            let mut r = finish(&ub[..tracked], &lb, &floor, false, cells, t0);
            r.by_cells = by_cells <= by_time;
            return Ok((ub.clone(), r));
        }
        unsettled.sort_by(|a, b| b.0.total_cmp(&a.0));
        batch = Vec::new();
        for (i, (_, ev)) in unsettled.into_iter().enumerate() {
            if i < affordable {
                batch.extend(ev.cell.bisect(ev.qd_width));
            } else {
                open.push(ev);
            }
        }
    }
}

fn fold(ub: &mut [f64], u: &[f64]) {
    for (a, b) in ub.iter_mut().zip(u) {
        *a = a.max(*b);
    }
}

/// Per entry, `tol ×` the largest `LB` of its row (column-major, `rows` rows).
fn row_floors(lb: &[f64], rows: usize, tol: f64) -> Vec<f64> {
    let rows = rows.max(1);
    let mut rmax = vec![0.0f64; rows];
    for (k, l) in lb.iter().enumerate() {
        rmax[k % rows] = rmax[k % rows].max(*l);
    }
    (0..lb.len()).map(|k| tol * rmax[k % rows]).collect()
}

fn finish(ub: &[f64], lb: &[f64], floor: &[f64], converged: bool, cells: usize, t0: Instant) -> Refinement {
    let ratio = ub
        .iter()
        .zip(lb)
        .zip(floor)
        .filter(|((_, l), fl)| **l > **fl && **l > 0.0)
        .map(|((u, l), _)| u / l)
        .fold(1.0, f64::max);
    Refinement { converged, ratio, cells, elapsed_s: t0.elapsed().as_secs_f64(), by_cells: false }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Uniform samples in `[0, 1)` (xorshift64).
    fn xorshift(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn sinusoid() -> Trajectory {
        Trajectory::Sinusoid {
            offset: vec![0.0, 0.0],
            amplitude: vec![0.8, 1.0],
            omega: vec![1.5, 3.0],
            phase: vec![0.0, 0.0],
        }
    }

    /// `|cos(q_0) q_1|`-like function: the interval enclosure over a box overestimates, the
    /// bisection must converge to the sampled supremum, and the bound must stay above every
    /// sampled value.
    #[test]
    fn bisection_converges_to_the_sampled_supremum_and_stays_above_it() {
        let traj = sinusoid();
        let r = 0.3;
        let f = |b: &CellBoxes| -> Result<Vec<f64>, ()> {
            let (q0, q1) = (b[0][0], b[0][1]);
            let x = q0.cos() * q1 - q1.sqr() * Interval::point(0.5);
            Ok(vec![x.mag(), (q0 - q0 * q1).mag()])
        };
        let start: Vec<Cell> =
            (0..4).map(|j| Cell { a: j as f64, b: j as f64 + 1.0, off: vec![Interval::symmetric(r); 2] }).collect();
        let coarse = sup(
            &traj,
            start.clone(),
            f,
            f,
            RefineOptions {
                tol: 10.0,
                budget: Duration::from_secs(5),
                max_cells: usize::MAX,
                rows: 2,
                tracked: usize::MAX,
            },
        )
        .unwrap();
        let (ub, info) = sup(
            &traj,
            start,
            f,
            f,
            RefineOptions {
                tol: 0.01,
                budget: Duration::from_secs(20),
                max_cells: usize::MAX,
                rows: 2,
                tracked: usize::MAX,
            },
        )
        .unwrap();
        assert!(info.converged, "{info:?}");
        assert!(info.ratio <= 1.0 + 0.011, "{info:?}");
        assert!(ub[0] < coarse.0[0] && ub[1] < coarse.0[1], "refined {ub:?} vs coarse {:?}", coarse.0);
        // Every sampled state lies inside the bound.
        let mut rnd = xorshift(7);
        for _ in 0..5000 {
            let t = 4.0 * rnd();
            let d = traj.sample(t);
            let (q0, q1) = (d.q[0] + r * (2.0 * rnd() - 1.0), d.q[1] + r * (2.0 * rnd() - 1.0));
            let v0 = (q0.cos() * q1 - 0.5 * q1 * q1).abs();
            let v1 = (q0 - q0 * q1).abs();
            assert!(v0 <= ub[0] && v1 <= ub[1], "sample ({v0}, {v1}) above the bound {ub:?}");
        }
    }

    /// A budget that ends the search leaves a valid bound that says it did not converge.
    #[test]
    fn an_exhausted_budget_still_gives_a_bound_and_says_so() {
        let traj = sinusoid();
        let f = |b: &CellBoxes| -> Result<Vec<f64>, ()> { Ok(vec![(b[0][0].sin() * b[0][1].cos()).mag()]) };
        let start = vec![Cell { a: 0.0, b: 4.0, off: vec![Interval::symmetric(0.5); 2] }];
        let (ub, info) = sup(
            &traj,
            start,
            f,
            f,
            RefineOptions {
                tol: 1e-9,
                budget: Duration::from_millis(30),
                max_cells: usize::MAX,
                rows: 1,
                tracked: usize::MAX,
            },
        )
        .unwrap();
        assert!(!info.converged);
        assert!(info.ratio > 1.0);
        // sup |sin(q0) cos(q1)| over the reachable set is below 1: the bound is at least the
        // largest sampled value and finite.
        let mut best = 0.0f64;
        for k in 0..4000 {
            let t = 4.0 * k as f64 / 4000.0;
            let d = traj.sample(t);
            best = best.max((d.q[0].sin() * d.q[1].cos()).abs());
        }
        assert!(ub[0] >= best && ub[0].is_finite(), "{} vs {best}", ub[0]);
    }

    /// Entries past `tracked` ride along signed: `sup F` and `sup(−F)` over the cells the search
    /// ends with bound every sampled `F` from both sides, lie within the unrefined enclosure
    /// (the refined end strictly), and a positive `F` keeps a positive lower end.
    #[test]
    fn carried_entries_bound_a_signed_range_over_the_final_cells() {
        let traj = sinusoid();
        let r = 0.2;
        // F = 2 + cos(q0) q1 − 0.3 q1²: positive on the tube (|q1| ≤ 1.2).
        let signed =
            |b: &CellBoxes| b[0][1] * b[0][0].cos() - b[0][1].sqr() * Interval::point(0.3) + Interval::point(2.0);
        let f = |b: &CellBoxes| -> Result<Vec<f64>, ()> {
            let x = signed(b);
            Ok(vec![x.mag(), x.hi(), -x.lo()])
        };
        let start: Vec<Cell> =
            (0..4).map(|j| Cell { a: j as f64, b: j as f64 + 1.0, off: vec![Interval::symmetric(r); 2] }).collect();
        let o =
            RefineOptions { tol: 0.01, budget: Duration::from_secs(20), max_cells: usize::MAX, rows: 1, tracked: 1 };
        let (ub, info) = sup(&traj, start.clone(), f, f, o).unwrap();
        let coarse = start.iter().map(|c| signed(&c.boxes(&traj))).fold(None, |acc: Option<(f64, f64)>, x| {
            Some(acc.map_or((x.lo(), x.hi()), |(l, h)| (l.min(x.lo()), h.max(x.hi()))))
        });
        let (lo, hi) = (-ub[2], ub[1]);
        let (clo, chi) = coarse.unwrap();
        assert!(info.converged, "{info:?}");
        // The search refines |F|, i.e. the upper end here: it tightens; the lower end is as the
        // final cover gives it, never looser than the coarse one, and keeps its sign.
        assert!(
            lo > 0.0 && lo >= clo && hi < chi && hi <= ub[0],
            "refined [{lo}, {hi}] vs coarse [{clo}, {chi}], |F| ≤ {}",
            ub[0]
        );
        let mut rnd = xorshift(11);
        for _ in 0..5000 {
            let t = 4.0 * rnd();
            let d = traj.sample(t);
            let (q0, q1) = (d.q[0] + r * (2.0 * rnd() - 1.0), d.q[1] + r * (2.0 * rnd() - 1.0));
            let v = 2.0 + q0.cos() * q1 - 0.3 * q1 * q1;
            assert!(lo <= v && v <= hi, "sample {v} outside [{lo}, {hi}]");
        }
    }
}
