//! Branch and bound for a rigorous upper bound of `sup_{x ∈ X} f(x)` over a union of boxes.
//!
//! The caller supplies `enclose(B) ≥ sup_{x ∈ B} f(x)` (from an interval enclosure) and
//! `sample(x) = f(x)` (a value f attains, so every sample is a lower bound of the supremum).
//! The search keeps the boxes in a max-heap by their upper bound; it repeatedly takes the box
//! with the largest bound, bisects it along one coordinate and evaluates both halves
//! (enclosure, and a sample at each half's midpoint). At every moment
//! `upper = max(best_sampled, max over live boxes of their bound)` is a valid upper bound,
//! because the live boxes cover `X` except for boxes discarded with `bound ≤ best_sampled`.
//! It stops when `upper − best_sampled ≤ tol·|best_sampled|` (converged), or when the time
//! or box budget ends — then `upper` is still valid, only looser than asked, and
//! `converged = false` says so.
//!
//! Batches of boxes are split and evaluated in parallel with rayon when `parallel` is set.

use crate::interval::Interval;
use rayon::prelude::*;
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::time::{Duration, Instant};

/// How a box is bisected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Split {
    /// Along its widest coordinate.
    Widest,
    /// Along the coordinate along which the sampled function changes most between the box
    /// midpoint and the midpoints of its would-be halves (widest when nothing changes), so
    /// that coordinates the function does not depend on are never split.
    Sensitive,
}

/// What a search may spend and when it may stop.
#[derive(Clone, Debug)]
pub struct SearchOptions {
    /// Relative tolerance: converged when `upper − best ≤ tol·|best|` (or `≤ abs_tol`).
    pub tol: f64,
    /// Absolute tolerance, for suprema near zero.
    pub abs_tol: f64,
    /// Wall-clock budget.
    pub time_budget: Duration,
    /// Most boxes evaluated.
    pub max_boxes: usize,
    /// Bisection rule.
    pub split: Split,
    /// Evaluate batches of boxes on rayon's thread pool.
    pub parallel: bool,
    /// Print a progress line (stderr, carriage return) with this label, about twice a second.
    pub progress: Option<String>,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            tol: 0.02,
            abs_tol: 1e-12,
            time_budget: Duration::from_secs(2),
            max_boxes: 1_000_000,
            split: Split::Sensitive,
            parallel: true,
            progress: None,
        }
    }
}

/// The outcome of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct BoundResult {
    /// A rigorous upper bound of the supremum (`+∞` if an enclosure was unbounded).
    pub upper: f64,
    /// The largest sampled value (a value attained: a lower bound of the supremum).
    pub best_sampled: f64,
    /// Where it was attained.
    pub best_point: Vec<f64>,
    /// `upper − best_sampled ≤ tol·|best_sampled|` (or `≤ abs_tol`) was reached.
    pub converged: bool,
    /// Boxes evaluated.
    pub boxes: usize,
    /// Wall-clock time.
    pub elapsed: Duration,
}

struct Node {
    upper: f64,
    b: Vec<Interval>,
}

impl PartialEq for Node {
    fn eq(&self, o: &Self) -> bool {
        self.upper.total_cmp(&o.upper) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    fn cmp(&self, o: &Self) -> Ordering {
        self.upper.total_cmp(&o.upper)
    }
}

fn midpoint(b: &[Interval]) -> Vec<f64> {
    b.iter().map(|x| x.mid()).collect()
}

/// A NaN bound means "no bound".
fn sanitize(u: f64) -> f64 {
    if u.is_nan() { f64::INFINITY } else { u }
}

fn split_coordinate<F: Fn(&[f64]) -> f64>(b: &[Interval], rule: Split, sample: &F) -> usize {
    let widest = (0..b.len()).max_by(|&i, &j| b[i].width().total_cmp(&b[j].width())).unwrap_or(0);
    if rule == Split::Widest {
        return widest;
    }
    let m = midpoint(b);
    let f0 = sample(&m);
    let mut best = (0.0f64, widest);
    for i in 0..b.len() {
        let w = b[i].width();
        if w == 0.0 {
            continue;
        }
        let mut p = m.clone();
        p[i] = (m[i] + 0.25 * w).min(b[i].hi());
        let a = sample(&p);
        p[i] = (m[i] - 0.25 * w).max(b[i].lo());
        let c = sample(&p);
        let s = (a - f0).abs() + (c - f0).abs();
        if s.is_finite() && s > best.0 {
            best = (s, i);
        }
    }
    best.1
}

/// `sup f` over the union of `initial` boxes (see the module doc). `enclose` must return an
/// upper bound of f over the box it is given; `sample` the value of f at a point (it is only
/// ever called at points of the boxes).
pub fn maximize<E, F>(initial: Vec<Vec<Interval>>, enclose: E, sample: F, opts: &SearchOptions) -> BoundResult
where
    E: Fn(&[Interval]) -> f64 + Sync,
    F: Fn(&[f64]) -> f64 + Sync,
{
    search(initial, enclose, sample, opts, 1.0)
}

/// A box evaluated: its node (the box and its bound), the sample at its midpoint, the midpoint.
type Evaluated = (Node, f64, Vec<f64>);

/// The state of a search: the live boxes in a max-heap by bound, the best sample and where it
/// was taken, the boxes evaluated so far.
struct Frontier {
    heap: BinaryHeap<Node>,
    best: f64,
    best_point: Vec<f64>,
    boxes: usize,
}

impl Frontier {
    /// `upper = max(best_sampled, max over live boxes of their bound)`: a valid upper bound.
    fn upper(&self) -> f64 {
        self.heap.peek().map_or(self.best, |n| n.upper.max(self.best))
    }
    /// Counts the boxes, keeps the best sample, and keeps each box live — all of them
    /// (`prune = false`), or only those whose bound exceeds the best sample so far.
    fn absorb(&mut self, evaluated: Vec<Evaluated>, prune: bool) {
        for (node, s, m) in evaluated {
            self.boxes += 1;
            if s > self.best {
                self.best = s;
                self.best_point = m;
            }
            if !prune || node.upper > self.best {
                self.heap.push(node);
            }
        }
    }
    /// Up to `batch` of the boxes with the largest bounds, dropping those whose bound does not
    /// exceed the best sample (they cannot raise the bound above what was sampled).
    fn pop_batch(&mut self, batch: usize) -> Vec<Vec<Interval>> {
        let mut work = Vec::with_capacity(batch);
        for _ in 0..batch {
            match self.heap.pop() {
                Some(node) if node.upper > self.best => work.push(node.b),
                Some(_) => {}
                None => break,
            }
        }
        work
    }
}

/// Converged: `upper − best ≤ max(tol·|best|, abs_tol)`, both finite.
fn converged_at(opts: &SearchOptions, upper: f64, best: f64) -> bool {
    upper.is_finite() && best.is_finite() && upper - best <= (opts.tol * best.abs()).max(opts.abs_tol)
}

/// [`maximize`], with the progress line showing `display_sign ×` the values (−1 for a
/// minimisation run as the maximisation of −f). Evaluates the initial boxes, then takes
/// batches of the boxes with the largest bounds (2 per rayon thread when parallel), bisects
/// each and evaluates the halves, until converged, out of boxes, or out of budget.
fn search<E, F>(
    initial: Vec<Vec<Interval>>,
    enclose: E,
    sample: F,
    opts: &SearchOptions,
    display_sign: f64,
) -> BoundResult
where
    E: Fn(&[Interval]) -> f64 + Sync,
    F: Fn(&[f64]) -> f64 + Sync,
{
    let start = Instant::now();
    let mut fr = Frontier { heap: BinaryHeap::new(), best: f64::NEG_INFINITY, best_point: Vec::new(), boxes: 0 };
    let eval = |b: Vec<Interval>| -> Evaluated {
        let u = sanitize(enclose(&b));
        let m = midpoint(&b);
        let s = sample(&m);
        (Node { upper: u, b }, s, m)
    };
    let evaluated: Vec<Evaluated> = if opts.parallel {
        initial.into_par_iter().map(eval).collect()
    } else {
        initial.into_iter().map(eval).collect()
    };
    fr.absorb(evaluated, false);
    let batch = if opts.parallel { 2 * rayon::current_num_threads().max(1) } else { 1 };
    let mut last_print = Instant::now();
    let converged = loop {
        let upper = fr.upper();
        if fr.heap.is_empty() || converged_at(opts, upper, fr.best) {
            break converged_at(opts, upper, fr.best) || (fr.heap.is_empty() && fr.best.is_finite());
        }
        if start.elapsed() >= opts.time_budget || fr.boxes >= opts.max_boxes {
            break false;
        }
        if let Some(label) = &opts.progress
            && last_print.elapsed() >= Duration::from_millis(500)
        {
            eprint!(
                "\r{label}: {} boxes, bound {:.6e}, best sampled {:.6e}, {:.1} s   ",
                fr.boxes,
                display_sign * upper,
                display_sign * fr.best,
                start.elapsed().as_secs_f64()
            );
            last_print = Instant::now();
        }
        let work = fr.pop_batch(batch);
        // Choosing the coordinate samples f, so it runs in the parallel part too.
        let split_eval = |b: Vec<Interval>| -> [Evaluated; 2] {
            let i = split_coordinate(&b, opts.split, &sample);
            let (l, r) = b[i].bisect();
            let (mut a, mut c) = (b.clone(), b);
            a[i] = l;
            c[i] = r;
            [eval(a), eval(c)]
        };
        let evaluated: Vec<Evaluated> = if opts.parallel {
            work.into_par_iter().flat_map_iter(split_eval).collect()
        } else {
            work.into_iter().flat_map(split_eval).collect()
        };
        fr.absorb(evaluated, true);
    };
    if opts.progress.is_some() {
        eprintln!();
    }
    let upper = fr.upper();
    let Frontier { best, best_point, boxes, .. } = fr;
    BoundResult { upper, best_sampled: best, best_point, converged, boxes, elapsed: start.elapsed() }
}

/// `inf f` as `−sup(−f)`: returns `(lower, best_sampled_minimum, converged, boxes, elapsed)`
/// in a [`BoundResult`] whose `upper` is the rigorous **lower** bound and `best_sampled` the
/// smallest sampled value. `enclose_lower(B) ≤ inf_{x∈B} f(x)`.
pub fn minimize<E, F>(initial: Vec<Vec<Interval>>, enclose_lower: E, sample: F, opts: &SearchOptions) -> BoundResult
where
    E: Fn(&[Interval]) -> f64 + Sync,
    F: Fn(&[f64]) -> f64 + Sync,
{
    let r = search(initial, |b| -enclose_lower(b), |x| -sample(x), opts, -1.0);
    BoundResult { upper: -r.upper, best_sampled: -r.best_sampled, ..r }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// f(x, y) = sin(3x) cos(2y) + 0.1 x over [−2, 2]², in interval arithmetic.
    fn f_iv(b: &[Interval]) -> f64 {
        let (s, _) = (b[0].mul_f(3.0)).sin_cos();
        let (_, c) = (b[1].mul_f(2.0)).sin_cos();
        (s * c + b[0].mul_f(0.1)).hi()
    }
    fn f(x: &[f64]) -> f64 {
        (3.0 * x[0]).sin() * (2.0 * x[1]).cos() + 0.1 * x[0]
    }

    #[test]
    fn converges_to_the_supremum_and_stays_above_it() {
        let init = vec![vec![Interval::new(-2.0, 2.0).unwrap(); 2]];
        // True sup ≈ max over x of |sin 3x| + 0.1x near x = 1.57·… found by dense sampling.
        let mut dense = f64::NEG_INFINITY;
        for i in 0..=2000 {
            for j in 0..=200 {
                let x = [-2.0 + 4.0 * i as f64 / 2000.0, -2.0 + 4.0 * j as f64 / 200.0];
                dense = dense.max(f(&x));
            }
        }
        for split in [Split::Widest, Split::Sensitive] {
            for parallel in [false, true] {
                let opts = SearchOptions { tol: 1e-4, split, parallel, ..Default::default() };
                let r = maximize(init.clone(), f_iv, f, &opts);
                assert!(r.converged, "{r:?}");
                assert!(r.upper >= dense && r.best_sampled <= r.upper);
                assert!(r.upper - r.best_sampled <= 1e-4 * r.best_sampled.abs() + 1e-12);
                assert!((r.best_sampled - dense).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn a_budget_stop_is_still_an_upper_bound() {
        let init = vec![vec![Interval::new(-2.0, 2.0).unwrap(); 2]];
        let opts = SearchOptions { tol: 0.0, abs_tol: 0.0, max_boxes: 20, parallel: false, ..Default::default() };
        let r = maximize(init, f_iv, f, &opts);
        assert!(!r.converged && r.boxes >= 20 && r.boxes < 40);
        // sup ≥ f(π/2, π/2) = 1 + 0.1·π/2.
        let h = std::f64::consts::FRAC_PI_2;
        assert!(r.upper >= f(&[h, h]), "{r:?}");
        let m = minimize(
            vec![vec![Interval::new(-2.0, 2.0).unwrap(); 2]],
            |b| -f_iv(b),
            |x| -f(x),
            &SearchOptions::default(),
        );
        assert!(m.upper <= -f(&[h, h]) && m.converged, "{m:?}");
    }

    #[test]
    fn the_sensitive_rule_does_not_split_a_dead_coordinate() {
        // f depends on x only; y's box is huge.
        let init = vec![vec![Interval::new(-1.0, 1.0).unwrap(), Interval::new(-100.0, 100.0).unwrap()]];
        let enc = |b: &[Interval]| (b[0].sqr().mul_f(-1.0) + b[0]).hi();
        let fx = |x: &[f64]| -x[0] * x[0] + x[0];
        let run = |split| {
            let opts = SearchOptions { tol: 1e-3, parallel: false, split, max_boxes: 50_000, ..Default::default() };
            maximize(init.clone(), enc, fx, &opts)
        };
        let (s, w) = (run(Split::Sensitive), run(Split::Widest));
        assert!(s.converged && s.boxes < 2000 && s.upper >= 0.25 && w.upper >= 0.25, "{s:?} {w:?}");
        // Widest keeps splitting y (every x box is copied 2⁷ times first); Sensitive never does.
        assert!(!w.converged && w.boxes >= 50_000, "{w:?}");
        assert_eq!(s.best_point[1], 0.0);
    }
}
