//! The certificate: the constants against a hand derivation, and the model bounds against
//! random plants of the box.
use rmc_control::certificate::*;
use rmc_control::*;
use rmc_dynamics::*;

fn spectral(m: &nalgebra::DMatrix<f64>) -> f64 {
    (m.transpose() * m).symmetric_eigenvalues().max().sqrt()
}

/// The model bounds, trajectory bounds and `d`s of a 2-link arm, for hand derivations.
fn hand_example() -> (ModelBounds, TrajectoryBounds, [f64; 4]) {
    let mb = ModelBounds {
        rho11: 2.0,
        rho12: 0.5,
        rho13: 0.3,
        rho14: 10.0,
        sigma_max: 3.0,
        sigma_min: 0.2,
        guaranteed: true,
        method: "test".into(),
    };
    let tb = TrajectoryBounds { b0: 1.0, b1: 0.8, b2: 1.5 };
    let d = disturbance_constants(1.0, 0.5, 0.25, tb.b1);
    (mb, tb, d)
}

#[test]
fn constants_match_a_hand_derivation() {
    // Numbers for a 2-link arm, then DESIGN.md's formulas written out by hand.
    let (mb, tb, d) = hand_example();
    // d0 rounded up: at least the float sum, within an ulp or two.
    let d0 = 1.0 + 0.5 * 0.8 + 0.25;
    assert!(d[0] >= d0 && d[0] <= d0 * (1.0 + 1e-15) && d[1..] == [0.0, 0.5, 0.0], "{d:?}");
    let g = Gains::scalar(800.0, 400.0, 1.5, 2);
    let c = certify(&mb, &tb, d, g, 0.1, 0.2, 1e-4);
    let (r11, r12, r13, r14) = (2.0, 0.5, 0.3, 10.0);
    let c0 = r11 * 1.5 + (r12 + r13) * 0.64 + r14;
    let c1 = (r12 + r13) * 1.5 * 0.8;
    let c2 = r11 * 1.5 + r12 * 0.8;
    let c3 = 1.5 * r12;
    assert!(
        (c.c[0] - c0).abs() < 1e-12
            && (c.c[1] - c1).abs() < 1e-12
            && (c.c[2] - c2).abs() < 1e-12
            && (c.c[3] - c3).abs() < 1e-12
    );
    let a = [c0 + d[0], c1, c2 + d[2], c3];
    let e = c.epsilon;
    let g1 = 800.0 / 2.0 - a[2] - a[3] * a[3] / 800.0 - (a[1] + a[2] * 1.5 + e).powi(2);
    let g2 = e * 1.5 - a[3] * a[3] * 2.25 / 800.0 - 0.25;
    let g3 = a[0] * a[0] / 1600.0;
    let g0 = (2.0 * g1 / 3.0).min(2.0 * g2 / e);
    for (x, y) in c.gamma.iter().zip([g0, g1, g2, g3]) {
        assert!((x - y).abs() < 1e-9 * (1.0 + y.abs()), "{:?} vs {:?}", c.gamma, [g0, g1, g2, g3]);
    }
    assert!(c.feasible && c.guaranteed);
    let vf = g3 / g0;
    assert!((c.v_f - vf).abs() < 1e-12 * vf);
    assert!((c.e_bound - (2.0 * vf / e).sqrt()).abs() < 1e-12);
    assert!((c.es_bound - (2.0 * vf / 0.2).sqrt()).abs() < 1e-12);
    // ε minimises the bound: nudging it either way does not help.
    for de in [-0.01, 0.01] {
        let ee = e * (1.0 + de);
        let g1 = 400.0 - a[2] - a[3] * a[3] / 800.0 - (a[1] + a[2] * 1.5 + ee).powi(2);
        let g2 = ee * 1.5 - a[3] * a[3] * 2.25 / 800.0 - 0.25;
        let g0 = (2.0 * g1 / 3.0).min(2.0 * g2 / ee);
        if g1 > 0.0 && g2 > 0.0 {
            assert!((2.0 * g3 / g0 / ee).sqrt() >= c.e_bound * (1.0 - 1e-3));
        }
    }
    // The envelope starts at V(0) and tends to the ultimate bound.
    assert!((c.envelope(0.0) - (2.0 * c.v0 / e).sqrt()).abs() < 1e-12);
    assert!((c.envelope(1e6) - c.e_bound).abs() < 1e-9);
    // Too small a k_a: infeasible, and the message says what k_a would do.
    let bad = certify(&mb, &tb, d, Gains::scalar(20.0, 400.0, 1.5, 2), 0.1, 0.2, 1e-4);
    assert!(!bad.feasible && !bad.guaranteed);
    assert!(bad.warnings.iter().any(|w| w.contains("raise k_a")), "{:?}", bad.warnings);
}

/// Double-double arithmetic (`(hi, lo)` pairs, ~10⁻³² relative), the reference for the
/// outward-rounded chain.
mod dd {
    pub type D = (f64, f64);
    fn two_sum(a: f64, b: f64) -> D {
        let s = a + b;
        let bb = s - a;
        (s, (a - (s - bb)) + (b - bb))
    }
    pub fn add(a: D, b: D) -> D {
        let (s, e) = two_sum(a.0, b.0);
        two_sum(s, e + a.1 + b.1)
    }
    pub fn neg(a: D) -> D {
        (-a.0, -a.1)
    }
    pub fn mul(a: D, b: D) -> D {
        let p = a.0 * b.0;
        two_sum(p, a.0.mul_add(b.0, -p) + a.0 * b.1 + a.1 * b.0)
    }
    pub fn div(a: D, b: D) -> D {
        let q = a.0 / b.0;
        let r = add(a, neg(mul((q, 0.0), b)));
        two_sum(q, r.0 / b.0)
    }
    pub fn p(x: f64) -> D {
        (x, 0.0)
    }
    /// `a ≤ b` decided on the double-double values.
    pub fn le(a: D, b: D) -> bool {
        let d = add(b, neg(a));
        d.0 > 0.0 || (d.0 == 0.0 && d.1 >= 0.0)
    }
}

#[test]
fn theorem_1_is_assembled_in_outward_rounding() {
    use dd::{D, add, div, le, mul, neg, p};
    let mut seed = 7u64;
    let mut unit = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let tb = TrajectoryBounds { b0: 1.0, b1: 0.8, b2: 1.5 };
    let mut checked = 0;
    for _ in 0..500 {
        let mb = ModelBounds {
            rho11: 0.5 + 3.0 * unit(),
            rho12: 0.1 + unit(),
            rho13: 0.1 + unit(),
            rho14: 20.0 * unit(),
            sigma_max: 3.0 + unit(),
            sigma_min: 0.1 + 0.1 * unit(),
            guaranteed: true,
            method: "test".into(),
        };
        let d = disturbance_constants(unit(), 0.5 * unit(), unit(), tb.b1);
        let (k_a, k_c, mu) = (200.0 + 2000.0 * unit(), 50.0 + 500.0 * unit(), 0.5 + 2.0 * unit());
        let (e0, es0) = (0.1 * unit(), 0.2 * unit());
        let c = certify(&mb, &tb, d, Gains::scalar(k_a, k_c, mu, 2), e0, es0, 1e-4);
        if !c.feasible {
            continue;
        }
        checked += 1;
        // The chain in double-double from the same inputs, at the certificate's ε.
        let (b1, b2) = (p(tb.b1), p(tb.b2));
        let r1213 = add(p(mb.rho12), p(mb.rho13));
        let cx = [
            add(add(mul(p(mb.rho11), b2), mul(r1213, mul(b1, b1))), p(mb.rho14)),
            mul(mul(r1213, p(mu)), b1),
            add(mul(p(mb.rho11), p(mu)), mul(p(mb.rho12), b1)),
            mul(p(mu), p(mb.rho12)),
        ];
        let ax: Vec<D> = (0..4).map(|i| add(cx[i], p(d[i]))).collect();
        for i in 0..4 {
            assert!(le(ax[i], p(c.a[i])) && c.a[i] <= ax[i].0 * (1.0 + 1e-14) + 1e-300, "A{i}");
        }
        let e = p(c.epsilon);
        let lin = add(add(ax[1], mul(ax[2], p(mu))), e);
        let g1 = add(add(add(p(0.5 * k_a), neg(ax[2])), neg(div(mul(ax[3], ax[3]), p(2.0 * k_c)))), neg(mul(lin, lin)));
        let g2 = add(add(mul(e, p(mu)), neg(div(mul(mul(ax[3], ax[3]), mul(p(mu), p(mu))), p(2.0 * k_c)))), p(-0.25));
        let g3 = div(mul(ax[0], ax[0]), p(2.0 * k_a));
        let g0a = div(mul(p(2.0), g1), p(mb.sigma_max));
        let g0b = div(mul(p(2.0), g2), e);
        let g0 = if le(g0a, g0b) { g0a } else { g0b };
        // Each on its safe side of the exact value, and within a few ulp of it.
        let close = |x: f64, y: D| (x - y.0).abs() <= 1e-12 * y.0.abs();
        assert!(le(p(c.gamma[1]), g1) && le(p(c.gamma[2]), g2) && le(p(c.gamma[0]), g0) && le(g3, p(c.gamma[3])));
        assert!(close(c.gamma[0], g0) && close(c.gamma[1], g1) && close(c.gamma[2], g2) && close(c.gamma[3], g3));
        let vf = div(g3, g0);
        assert!(le(vf, p(c.v_f)) && close(c.v_f, vf));
        // e_bound² ≥ 2 V_f / ε and e_s bound² ≥ 2 V_f / σmin.
        assert!(le(div(mul(p(2.0), vf), e), mul(p(c.e_bound), p(c.e_bound))));
        assert!(le(div(mul(p(2.0), vf), p(mb.sigma_min)), mul(p(c.es_bound), p(c.es_bound))));
        // V(0) = ½σmax e_s0² + ½ε e0² at least its exact value.
        let v0 = mul(p(0.5), add(mul(p(mb.sigma_max), mul(p(es0), p(es0))), mul(e, mul(p(e0), p(e0)))));
        assert!(le(v0, p(c.v0)) && close(c.v0, v0), "V0 {} vs {v0:?}", c.v0);
        // The envelope: at least V(t) of the same formula, its limit the ultimate bound.
        for t in [0.0, 0.01, 0.3, 5.0] {
            let rn = (-c.gamma[0] * t).exp() * (c.v0 - c.v_f) + c.v_f;
            let v = c.v_bound(t);
            // (Within a few ulp of V0 + V_f: the decay's enclosure is a few ulp wide.)
            assert!(v >= rn && v <= rn + 1e-14 * (c.v0 + c.v_f), "V({t}) = {v} vs {rn}");
            assert!(c.envelope(t) >= (2.0 * v / c.epsilon).sqrt());
        }
        // Past the transient (γ0 t ≥ 56) the decay is not evaluated: still at least V_f + the
        // exact remainder, and the same as the limit to within its 4.79e-25 factor.
        let late = 60.0 / c.gamma[0];
        let exact_rest = (c.v0 - c.v_f).max(0.0) * (-c.gamma[0] * late).exp();
        assert!(
            c.v_bound(late) >= c.v_f + exact_rest
                && c.v_bound(late) <= c.v_bound(f64::INFINITY) * (1.0 + 1e-15) + 1e-24 * c.v0
        );
        let u = c.envelope(f64::INFINITY);
        assert!(u >= c.e_bound && u <= c.e_bound * (1.0 + 1e-14), "{u} vs {}", c.e_bound);
    }
    assert!(checked > 100, "{checked} feasible draws");
}

#[test]
fn gains_feasible_only_in_round_to_nearest_are_refused() {
    // k_a at the edge of the admissible ε range: ε_hi − ε_lo within a few ulp.
    let (mb, tb, d) = hand_example();
    let (k_c, mu) = (400.0, 1.5);
    let feasible = |k_a: f64| certify(&mb, &tb, d, Gains::scalar(k_a, k_c, mu, 2), 0.1, 0.2, 1e-4);
    let (mut lo, mut hi) = (1.0, 800.0);
    assert!(!feasible(lo).feasible && feasible(hi).feasible);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid == lo || mid == hi {
            break;
        }
        // Admissible in round-to-nearest: the range of ε is not empty.
        let c = feasible(mid);
        if c.feasible || c.warnings.iter().any(|w| w.contains("only in round-to-nearest")) {
            hi = mid
        } else {
            lo = mid
        }
    }
    // Just above the edge the verified γ's are not both positive: refused, and said so.
    let edge = feasible(hi);
    assert!(!edge.feasible && !edge.guaranteed && edge.v_f == f64::INFINITY, "{:?}", edge.gamma);
    assert!(edge.warnings.iter().any(|w| w.contains("only in round-to-nearest")), "{:?}", edge.warnings);
    // Well inside, feasible as before.
    assert!(feasible(hi * 1.01).feasible);
}

#[test]
fn guaranteed_model_bounds_hold_for_random_plants_of_the_box() {
    let base = builtin("kelly-2link").unwrap();
    let mut psi = ParameterBox::around(&base, 0.1, 0.005, 0.1).unwrap();
    psi.payload =
        Some(PayloadBox { mass: (0.0, 1.0), com_center: Vec3::new(0.0, 0.0, -0.45), com_half: 0.01, radius: 0.03 });
    let nominal = psi.midpoint(&base).unwrap();
    let traj = Trajectory::Sinusoid {
        offset: vec![0.0; 2],
        amplitude: vec![0.8, 1.0],
        omega: vec![1.5, 3.1],
        phase: vec![0.0; 2],
    };
    let mb = model_bounds(&base, &nominal, &psi, &traj, 0.001, 4.0);
    assert!(mb.guaranteed && mb.sigma_min > 0.0);
    let mut ws = Workspace::new();
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    let (mut worst11, mut worst14, mut worst12) = (0.0f64, 0.0f64, 0.0f64);
    for _ in 0..3000 {
        let u: Vec<f64> =
            (0..psi.dimension()).map(|_| if rnd() < 0.3 { (rnd() > 0.5) as u8 as f64 } else { rnd() }).collect();
        let plant = psi.at(&base, &u).unwrap();
        let q = joint_vector(&[std::f64::consts::PI * (2.0 * rnd() - 1.0), std::f64::consts::PI * (2.0 * rnd() - 1.0)]);
        let d = traj.sample(4.0 * rnd());
        let (mut m, mut m0, mut c) = (JointMatrix::zeros(), JointMatrix::zeros(), JointMatrix::zeros());
        crba(&plant, &mut ws, &q, &mut m);
        crba(&nominal, &mut ws, &d.q, &mut m0);
        let dm = nalgebra::DMatrix::from_fn(2, 2, |i, j| m[(i, j)] - m0[(i, j)]);
        worst11 = worst11.max(spectral(&dm));
        let ev = nalgebra::DMatrix::from_fn(2, 2, |i, j| m[(i, j)]).symmetric_eigenvalues();
        assert!(ev.min() >= mb.sigma_min - 1e-12 && ev.max() <= mb.sigma_max + 1e-12);
        let g = gravity(&plant, &mut ws, &q) - gravity(&nominal, &mut ws, &d.q);
        worst14 = worst14.max((g[0] * g[0] + g[1] * g[1]).sqrt());
        let mut s = 0.0;
        for k in 0..2 {
            coriolis_matrix(
                &plant,
                &mut ws,
                &q,
                &joint_vector(&[(k == 0) as u8 as f64, (k == 1) as u8 as f64]),
                &mut c,
            );
            s += spectral(&nalgebra::DMatrix::from_fn(2, 2, |i, j| c[(i, j)]));
        }
        worst12 = worst12.max(s);
    }
    assert!(
        worst11 <= mb.rho11 && worst12 <= mb.rho12 && worst14 <= mb.rho14,
        "{worst11} {worst12} {worst14} vs {mb:?}"
    );
    // And not absurdly loose. ρ14 is within 2× of what random plants reach; ρ11, bounded through
    // the eigenvalue ranges of M and M0 separately, is within 4× (known looseness).
    assert!(mb.rho14 < 2.0 * worst14 && mb.rho11 < 4.0 * worst11, "{worst11} {worst14} vs {mb:?}");
}
