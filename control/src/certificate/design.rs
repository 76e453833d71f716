//! Choosing what the sampled-data tube certificate leaves free (DERIVATION.md §9): the proof's
//! weights (`B`, `D_a`, `D_g`) for given gains, the gains themselves, and the tube radius.
//!
//! Everything here calls [`tube::assemble`], which is cheap; the model quantities are computed
//! once per tube radius ([`quantities::compute`]), and the radius is then shrunk to the
//! certified set and the quantities recomputed while that lowers the bound.
use super::quantities::{self, QuantityError, TubeSetup};
use super::tube::{self, DiagGains, PlantBounds, Start, TubeCertificate, TubeQuantities, Weights};
use crate::gains::Gains;
use rayon::prelude::*;

/// The errors at the start, per joint: `e(0)` and `ė(0)` (signed; `e_s(0) = ė(0) + Λe(0)`
/// depends on the gains).
#[derive(Clone, Debug, PartialEq)]
pub struct StartErrors {
    /// `q(0) − q_d(0)` (rad).
    pub e: Vec<f64>,
    /// `q̇(0) − q̇_d(0)` (rad/s).
    pub ed: Vec<f64>,
}

impl StartErrors {
    /// `|e(0)|`, `|e_s(0)|` for the diagonal `Λ`: `|ė(0) + Λe(0)|` in outward-rounded interval
    /// arithmetic (its magnitude, an upper bound: `assemble` takes the `Start` as exact).
    pub fn start(&self, mu: &[f64]) -> Start {
        use rmc_enclosure::Interval;
        Start {
            e: self.e.iter().map(|x| x.abs()).collect(),
            es: self
                .ed
                .iter()
                .zip(&self.e)
                .zip(mu)
                .map(|((d, e), m)| (Interval::point(*d) + Interval::point(*m) * Interval::point(*e)).mag())
                .collect(),
        }
    }
}

/// The design's search limits per joint (from `[controller.design]`).
#[derive(Clone, Debug, PartialEq)]
pub struct Limits {
    /// Largest k_a,i.
    pub k_a_max: Vec<f64>,
    /// Largest μ_i.
    pub mu_max: Vec<f64>,
    /// The robust term's gains, kept as given: the law stays the paper's (`k_c > 0`), though
    /// the tube certificate gives `k_c` no credit while it enlarges `K̄`, hence `κ`, the hold's
    /// share `damp·K̄`, `ℓ0` (through `K_c n_s`) and the torque on the certified set — a
    /// smaller `k_c` in the scenario certifies better.
    pub k_c: Vec<f64>,
    /// One gain for every joint (the paper's scalar law) instead of one per joint.
    pub scalar: bool,
}

/// Score of a certificate for the search: the ultimate bound when feasible, else a penalty
/// that still orders infeasible candidates by how far they are (so the search can climb).
fn score(c: &TubeCertificate) -> f64 {
    if c.feasible {
        c.e_bound
    } else if c.decreasing {
        1e6 + c.e_bound.min(1e6) + 1e3 * c.reasons.len() as f64
    } else if c.q_margin > 0.0 {
        // Q̃ ≻ 0 but the window terms win: climb the rate, relative to the form's.
        1e8 - 1e6 * relative_rate(c)
    } else {
        1e9 - 1e6 * c.q_margin.max(-1e3)
    }
}

/// `(γ − η)/|γ|`, at least −1: the rate relative to the form's, what [`score`] climbs while `Q̃ ≻ 0`
/// but the window terms win.
fn relative_rate(c: &TubeCertificate) -> f64 {
    (c.lambda / c.gamma.abs().max(1e-300)).max(-1.0)
}

/// The weights `b_i = β k_a,i μ_i`, `d_a = θ_a K_a`, `d_g = θ_g K_a` and the hold's split
/// parameters `z0, ζ, ξ` that give these gains the best certificate (a grid, then a local
/// refinement on the log scale).
pub fn best_weights(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold: f64,
    g: &DiagGains,
    se: &StartErrors,
) -> TubeCertificate {
    let n = q.n;
    let start = se.start(&g.mu);
    // p[6]: the split (w_0, w_x, w_g) ∝ (1, p[6], 2) of (5.5); p[6] = 1 is (¼, ¼, ½).
    // p[7]: the share of a joint's stabilizing own stiffness (lo_i > 0 of `l_id_diag`) added to
    // b_i, where the cross term (3.1s) takes it with its sign.
    // p[8], p[9]: z2, ζ' of the absorbed feedforward (4.7)–(5.8), when `absorb`.
    let make = |p: [f64; 10], (absorb, current): (bool, bool)| Weights {
        b: (0..n).map(|i| (p[0] * g.k_a[i] * g.mu[i] + p[7] * q.l_id_diag[i].0.max(0.0)).max(1e-9)).collect(),
        d_a: (0..n).map(|i| (p[1] * g.k_a[i]).max(1e-12)).collect(),
        d_g: (0..n).map(|i| (p[2] * g.k_a[i]).max(1e-12)).collect(),
        z0: p[3],
        zeta: p[4],
        xi: p[5],
        // At the current state (4.8) there is no window term for `w_g` to weigh: (5.5)'s budget
        // goes to `w_0, w_x` (∝ 1, p[6]).
        ell_split: if current {
            [1.0 / (1.0 + p[6]), p[6] / (1.0 + p[6]), 1e-9]
        } else {
            [1.0 / (3.0 + p[6]), p[6] / (3.0 + p[6]), 2.0 / (3.0 + p[6])]
        },
        ff_absorb: absorb.then_some((p[8], p[9])),
        ff_current: current,
    };
    // Each treatment of the held feedforward (ā in ℓ0, or absorbed; over the window, or at the
    // current state): a grid, then coordinate refinement on the log scale; the best certificate
    // of the three below. At the current state `D_g` (p[2]) is unused: not searched. The search
    // only counts the reasons (the kept certificate is explained at the end), and forms what
    // the certificate takes from the gains alone once ([`tube::GainParts`]).
    let search = |t: (bool, bool)| {
        let (absorb, current) = t;
        let parts = tube::GainParts::new(q, pb, hold, g, absorb, current);
        let eval =
            |p: [f64; 10], t: (bool, bool)| tube::assemble_quiet(q, pb, hold, g, &make(p, t), &start, Some(&parts));
        let mut best_p = [1.0, 0.4, 0.2, 3.0, 1.0, 1.0, 1.0, 1.0, 3.0, 4.0];
        let mut best = eval(best_p, t);
        let tgs: &[f64] = if current { &[0.2] } else { &[0.05, 0.2] };
        for beta in [0.5, 1.0, 1.8] {
            for ta in [0.15, 0.4] {
                for &tg in tgs {
                    for z0 in [1.5, 3.0, 6.0] {
                        let p = [beta, ta, tg, z0, 1.0, 1.0, 1.0, 1.0, 3.0, 4.0];
                        let c = eval(p, t);
                        if score(&c) < score(&best) {
                            best = c;
                            best_p = p;
                        }
                    }
                }
            }
        }
        // The current-state form only pays where the window terms are what limits: where the
        // grid leaves `Q̃` with a non-positive diagonal entry (`q_margin < −1`, a gain far below
        // its couplings) it is not refined — the window searches are, and win.
        if current && best.q_margin < -1.0 {
            return (best, best_p, t);
        }
        let dims = if absorb { 10 } else { 8 };
        let mut step = 1.5f64;
        for _ in 0..6 {
            let mut improved = false;
            for k in (0..dims).filter(|k| !(current && *k == 2)) {
                for f in [step, 1.0 / step] {
                    let mut p = best_p;
                    p[k] *= f;
                    if (k == 1 || k == 2) && p[k] >= 1.9 {
                        continue; // D_a + D_g must leave room in K_a − ½(D_a + D_g)
                    }
                    let c = eval(p, t);
                    if score(&c) < score(&best) {
                        best = c;
                        best_p = p;
                        improved = true;
                    }
                }
            }
            if !improved {
                step = step.sqrt();
            }
        }
        (best, best_p, t)
    };
    // The treatments are independent searches, in parallel; ties go to the earlier one. The
    // current-state form (4.8) is searched absorbed only: not absorbed it was the best of four in
    // 168 of the 697 weight searches of the built-in, Kelly and Slotine–Li designs, never with a
    // feasible certificate, and a fourth search adds a third to the wall time on two cores.
    let ((a, b), c) =
        rayon::join(|| rayon::join(|| search((false, false)), || search((true, false))), || search((true, true)));
    let best = [a, b, c].into_iter().reduce(|x, y| if score(&y.0) < score(&x.0) { y } else { x }).expect("three");
    tube::assemble(q, pb, hold, g, &make(best.1, best.2), &start)
}

/// The gains `k_a,i = κ_i m_i / h` (`m_i = 1/N̄_ii`), `μ_i`, with the limits.
fn gains_of(q: &TubeQuantities, hold: f64, kappa: &[f64], mu: &[f64], lim: &Limits) -> DiagGains {
    let n = q.n;
    DiagGains {
        k_a: (0..n).map(|i| (kappa[i] / (q.m_inv[(i, i)] * hold)).min(lim.k_a_max[i])).collect(),
        k_c: lim.k_c.clone(),
        mu: (0..n).map(|i| mu[i].min(lim.mu_max[i])).collect(),
    }
}

/// What limits a certificate (for the report).
pub fn limiting(c: &TubeCertificate, pb: &PlantBounds) -> Vec<String> {
    let mut out = Vec::new();
    if c.gamma > 0.0 && c.eta > 0.3 * c.gamma {
        out.push(format!(
            "the hold over h = {:.2} ms takes η/γ = {:.0} % of the decay (k_a,i h / M_ii: the gains are bounded by the inertias)",
            c.hold_s * 1e3,
            100.0 * c.eta / c.gamma
        ));
    }
    for (i, (t, m)) in c.torque_peak.iter().zip(&pb.tau_max).enumerate() {
        if t.is_finite() && *t > 0.8 * m {
            out.push(format!(
                "joint {}: the law's torque reaches {:.0} % of its {:.1} N·m limit",
                i + 1,
                100.0 * t / m,
                m
            ));
        }
    }
    let worst =
        c.e_bound_per_joint.iter().cloned().enumerate().fold((0, 0.0), |a, (i, x)| if x > a.1 { (i, x) } else { a });
    if c.feasible {
        out.push(format!(
            "joint {} carries the largest ultimate error ({:.2e} rad): its ℓ0 = {:.3} N·m against k_a = {:.1}",
            worst.0 + 1,
            worst.1,
            c.l0[worst.0],
            c.gains.k_a[worst.0]
        ));
    }
    out.extend(c.reasons.iter().cloned());
    out
}

/// Sweeps of [`design_gains`]' coordinate refinement at most.
const SWEEPS: usize = 5;

/// How far a design has come, for its progress line: the best certificate so far in words.
fn standing(c: &TubeCertificate) -> String {
    if c.feasible {
        format!("best ‖e‖ ≤ {:.4} rad", c.e_bound)
    } else if c.decreasing {
        format!("best decreasing, ‖e‖ ≤ {:.4} rad, a check fails", c.e_bound)
    } else if c.q_margin > 0.0 {
        // The search orders these by the rate relative to the form's ([`score`]).
        format!("best: no decrease (γ − η = {:.3} 1/s, {:.3} of |γ|)", c.lambda, relative_rate(c))
    } else {
        format!("best: Q̃ not positive definite (λ_min of unit-diagonal Q̃ {:.3})", c.q_margin)
    }
}

/// Designs gains for the quantities: per joint (or one scalar each when `lim.scalar`), the
/// smallest ultimate bound among feasible certificates. A grid over `κ` (the joints' common
/// `k_a h / M`) and `μ`, then per-joint coordinate refinement. With `progress`, a line on
/// stderr after the grid and after each refinement sweep.
pub fn design_gains(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold: f64,
    se: &StartErrors,
    lim: &Limits,
    progress: bool,
) -> TubeCertificate {
    let n = q.n;
    let start = std::time::Instant::now();
    let r = q.r.iter().cloned().fold(0.0, f64::max);
    let say = |what: &str, best: &TubeCertificate| {
        if progress {
            eprint!(
                "\rcertificate: designing gains on the {r:.4} rad tube: {what}, {}, {:.1} s   ",
                standing(best),
                start.elapsed().as_secs_f64()
            );
        }
    };
    let eval = |kappa: &[f64], mu: &[f64]| best_weights(q, pb, hold, &gains_of(q, hold, kappa, mu, lim), se);
    let (mut bk, mut bm) = (vec![0.1; n], vec![5.0; n]);
    let mut best = eval(&bk, &bm);
    // The grid's points are independent: evaluated in parallel, then taken in order (the same
    // choice as one after the other).
    let grid: Vec<(f64, f64)> = [0.02, 0.05, 0.1, 0.18, 0.3, 0.45]
        .into_iter()
        .flat_map(|k| [1.0, 2.5, 5.0, 10.0, 20.0, 40.0].map(|m| (k, m)))
        .collect();
    let evaluated: Vec<TubeCertificate> =
        grid.par_iter().map(|&(kappa, mu)| eval(&vec![kappa; n], &vec![mu; n])).collect();
    for (&(kappa, mu), c) in grid.iter().zip(evaluated) {
        if score(&c) < score(&best) {
            best = c;
            bk = vec![kappa; n];
            bm = vec![mu; n];
        }
    }
    say(&format!("grid of {} done", grid.len()), &best);
    let joints: Vec<Vec<usize>> = if lim.scalar { vec![(0..n).collect()] } else { (0..n).map(|i| vec![i]).collect() };
    let mut step = 1.6f64;
    for sweep in 1..=SWEEPS {
        let mut improved = false;
        for group in &joints {
            for which in 0..2 {
                let moved = |f: f64| {
                    let (mut k, mut m) = (bk.clone(), bm.clone());
                    for &i in group {
                        if which == 0 {
                            k[i] = (k[i] * f).min(0.9);
                        } else {
                            m[i] *= f;
                        }
                    }
                    (k, m)
                };
                // Up, then down, from the same point; both evaluated at once. When up is taken,
                // down from there is the point before, which is worse: only one is ever taken, as
                // one after the other would.
                let (up, down) = (moved(step), moved(1.0 / step));
                let (cu, cd) = rayon::join(|| eval(&up.0, &up.1), || eval(&down.0, &down.1));
                for (c, (k, m)) in [(cu, up), (cd, down)] {
                    if score(&c) < score(&best) {
                        best = c;
                        bk = k;
                        bm = m;
                        improved = true;
                        break;
                    }
                }
            }
        }
        say(&format!("refinement sweep {sweep} of at most {SWEEPS}"), &best);
        if !improved {
            step = step.sqrt();
            if step < 1.05 {
                break;
            }
        }
    }
    if progress {
        eprintln!();
    }
    best
}

/// How often [`run`] halves a tube whose quantities cannot be formed.
pub const MAX_HALVINGS: usize = 4;

/// Which gains a tube run is for.
#[derive(Clone, Debug)]
pub enum Goal<'a> {
    /// Certify these gains (the weights and the tube are chosen for them).
    Certify(&'a Gains),
    /// Design gains within these limits.
    Design(&'a Limits),
}

/// A tube certificate with the quantities it rests on.
#[derive(Clone, Debug)]
pub struct TubeRun {
    /// The certificate.
    pub certificate: TubeCertificate,
    /// The quantities of its tube.
    pub quantities: TubeQuantities,
    /// Tube radii tried (rad), in order.
    pub radii_tried: Vec<Vec<f64>>,
}

/// The tube certificate of `goal`: quantities for a tube of radius `r0`, the weights (and, to
/// design, the gains), then the tube shrunk (or widened) to the certified set's reach and
/// everything recomputed, up to `rounds` times, keeping the best certificate. `known`: the
/// quantities of a tube already computed for the same setup and segment (e.g. the certificate's,
/// before the design), taken instead of recomputing them for a round of the radius they were
/// computed for.
#[allow(clippy::too_many_arguments)]
pub fn run(
    setup: &TubeSetup,
    pb: &PlantBounds,
    hold: f64,
    se: &StartErrors,
    goal: Goal,
    r0: Vec<f64>,
    rounds: usize,
    segment_s: f64,
    known: Option<&TubeQuantities>,
) -> Result<TubeRun, QuantityError> {
    let mut r = r0;
    let mut best: Option<TubeRun> = None;
    let mut tried = Vec::new();
    let mut halvings = 0;
    let mut round = 0;
    while round < rounds.max(1) {
        let s = TubeSetup { r: r.clone(), ..setup.clone() };
        tried.push(r.clone());
        // (The caller vouches for the setup and the segment; the radius, the hold and the kind
        // of quantities are checked.)
        let reuse =
            known.filter(|k| k.r == r && k.h == setup.hold && k.guaranteed == setup.estimate.is_none()).cloned();
        let q = match reuse.map_or_else(|| quantities::compute(&s, segment_s), Ok) {
            Ok(q) => q,
            // A tube too wide for the enclosures (the mass matrix's floor not bounded away from
            // singular): halve it, a few times, before giving up.
            Err(e) if best.is_none() && halvings < MAX_HALVINGS => {
                if setup.progress {
                    eprintln!("certificate: tube of {:.4} rad: {e}; halving it", r.iter().cloned().fold(0.0, f64::max));
                }
                halvings += 1;
                r.iter_mut().for_each(|x| *x *= 0.5);
                continue;
            }
            Err(_) if best.is_some() => break,
            Err(e) => return Err(e),
        };
        round += 1;
        let c = match &goal {
            Goal::Certify(g) => {
                let dg = DiagGains { k_a: g.list(&g.k_a), k_c: g.list(&g.k_c), mu: g.list(&g.mu) };
                best_weights(&q, pb, hold, &dg, se)
            }
            Goal::Design(lim) => design_gains(&q, pb, hold, se, lim, setup.progress),
        };
        // The reach of the certified set: what the next tube must contain.
        let reach: Vec<f64> = (0..q.n).map(|i| (2.0 * c.c_level * (1.0 + 1e-6) / c.weights.b[i]).sqrt()).collect();
        let better = best.as_ref().is_none_or(|b| score(&c) < score(&b.certificate));
        let c_decreasing = c.decreasing;
        let next: Vec<f64> = reach.iter().map(|x| (x * 1.15).clamp(1e-4, 1.0)).collect();
        if better {
            best = Some(TubeRun { certificate: c, quantities: q, radii_tried: Vec::new() });
        }
        let same = next.iter().zip(&r).all(|(a, b)| (a / b - 1.0).abs() < 0.05);
        let reach_known = c_decreasing && reach.iter().all(|x| x.is_finite());
        if reach_known {
            if same {
                break;
            }
            r = next;
        } else if matches!(goal, Goal::Design(_)) && r.iter().all(|x| *x * 0.5 >= 1e-4) {
            // Without a decrease the certified set says nothing about the tube it needs; a
            // design then tries a smaller tube (its couplings, `A1`, `A2`, `L`, shrink with it).
            r.iter_mut().for_each(|x| *x *= 0.5);
        } else {
            break;
        }
    }
    let mut b = best.expect("one round");
    b.radii_tried = tried;
    Ok(b)
}
