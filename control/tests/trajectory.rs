//! Trajectories: C² continuity, exact bounds, limits, CSV.
use rmc_control::trajectory::from_csv;
use rmc_control::*;
use rmc_dynamics::builtin;

fn sup_by_sampling(t: &Trajectory, horizon: f64) -> [f64; 3] {
    let mut s = [0.0f64; 3];
    let n = t.dof();
    for k in 0..=20000 {
        let d = t.sample(horizon * k as f64 / 20000.0);
        let norm = |v: &rmc_dynamics::JointVector| (0..n).map(|i| v[i] * v[i]).sum::<f64>().sqrt();
        s[0] = s[0].max(norm(&d.q));
        s[1] = s[1].max(norm(&d.qd));
        s[2] = s[2].max(norm(&d.qdd));
    }
    s
}

#[test]
fn bounds_cover_the_trajectory_and_are_tight_for_one_joint() {
    let q = Trajectory::quintic(vec![vec![0.0, 0.5], vec![1.0, -0.5], vec![0.2, 0.0]], vec![2.0, 1.5]).unwrap();
    let s = Trajectory::slotine_li();
    let sp =
        Trajectory::spline(vec![0.0, 0.5, 1.0, 2.0, 3.0], vec![vec![0.0], vec![0.4], vec![0.1], vec![-0.3], vec![0.0]])
            .unwrap();
    for (t, h) in [(&q, 3.5), (&s, 1.0), (&sp, 3.0)] {
        let b = t.bounds();
        let m = sup_by_sampling(t, h);
        assert!(m[0] <= b.b0 + 1e-12 && m[1] <= b.b1 + 1e-12 && m[2] <= b.b2 + 1e-12, "{m:?} vs {b:?}");
    }
    // One joint: the per-joint extrema are the sups themselves.
    let b = sp.bounds();
    let m = sup_by_sampling(&sp, 3.0);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-3 * (1.0 + y.abs());
    assert!(close(b.b0, m[0]) && close(b.b1, m[1]) && close(b.b2, m[2]), "{b:?} vs {m:?}");
    // Slotine-Li's benchmark: q_d = A(1 − cos 2πt).
    let d = s.sample(0.5);
    assert!((d.q[0] - 60f64.to_radians()).abs() < 1e-12 && (d.q[1] - 90f64.to_radians()).abs() < 1e-12);
}

#[test]
fn splines_and_quintics_are_c2() {
    let sp = Trajectory::spline(
        vec![0.0, 0.3, 1.0, 1.2],
        vec![vec![0.0, 1.0], vec![0.5, 0.0], vec![-0.2, 0.3], vec![0.1, 0.1]],
    )
    .unwrap();
    let q = Trajectory::quintic(vec![vec![0.0], vec![1.0], vec![-1.0]], vec![1.0, 2.0]).unwrap();
    for (t, knots) in [(&sp, vec![0.3, 1.0]), (&q, vec![1.0])] {
        for tk in knots {
            let (a, b) = (t.sample(tk - 1e-9), t.sample(tk + 1e-9));
            for i in 0..t.dof() {
                assert!((a.q[i] - b.q[i]).abs() < 1e-7);
                assert!((a.qd[i] - b.qd[i]).abs() < 1e-6);
                assert!((a.qdd[i] - b.qdd[i]).abs() < 1e-5, "q̈ jumps at {tk}");
            }
        }
    }
}

#[test]
fn limits_lengths_and_files_are_checked() {
    let panda = builtin("panda").unwrap();
    let far = Trajectory::Sinusoid {
        offset: vec![0.0; 7],
        amplitude: vec![3.5; 7],
        omega: vec![1.0; 7],
        phase: vec![0.0; 7],
    };
    let e = far.check_against(&panda).unwrap_err().to_string();
    assert!(e.contains("panda_joint1") && e.contains("limits"), "{e}");
    let e = Trajectory::Sinusoid {
        offset: vec![0.0; 2],
        amplitude: vec![0.1; 2],
        omega: vec![1.0; 2],
        phase: vec![0.0; 2],
    }
    .check_against(&panda)
    .unwrap_err()
    .to_string();
    assert!(e.contains("7 joints"), "{e}");
    assert!(Trajectory::quintic(vec![vec![0.0]], vec![]).is_err());
    assert!(Trajectory::quintic(vec![vec![0.0], vec![1.0]], vec![0.0]).unwrap_err().to_string().contains("durations"));
    let csv = "t,q1,q2\n0,0,0\n0.5,0.1,0.2\n1.0,0.0,0.1\n";
    assert_eq!(from_csv(csv, 2).unwrap().dof(), 2);
    assert!(from_csv("t,q1\n0,0\n0,1\n", 1).unwrap_err().to_string().contains("increasing"));
    assert!(from_csv("t,q1\n0,0\n1,x\n", 1).unwrap_err().to_string().contains("line 3"));
    // Derivative columns that do not belong to the positions: not C², rejected.
    let bad = "t,q1,qd1,qdd1\n0,0,0,0\n1,1,50,0\n2,0,0,0\n";
    assert!(from_csv(bad, 1).unwrap_err().to_string().contains("not C²"));
    // A periodic sinusoid knows its period.
    assert_eq!(Trajectory::slotine_li().period(10.0), Some(1.0));
}

/// `cubic_extrema` bounds every value of a cubic over its segment (dense samples, exact
/// arithmetic being out of reach: the samples must not exceed the bounds) and is tight (within
/// 10⁻⁶ of the sampled extremes, which lie within ~h²/N² of the true ones).
#[test]
fn cubic_extrema_bound_the_segment_and_are_tight() {
    let mut x = 0xC0B1_C000_0000_0001u64;
    let mut u = || {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (x >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..200 {
        let coef = [u(), 3.0 * u(), 5.0 * u(), 4.0 * u()];
        let h = 0.2 + u().abs() * 1.5;
        let e = rmc_control::trajectory::cubic_extrema(&coef, rmc_enclosure::Interval::point(h));
        let [a, b, c, d] = coef;
        let mut m = [0.0f64, 0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY];
        for k in 0..=100_000 {
            let t = h * k as f64 / 100_000.0;
            let q = a + t * (b + t * (c + t * d));
            let v = b + t * (2.0 * c + 3.0 * d * t);
            let w = 2.0 * c + 6.0 * d * t;
            m = [m[0].max(q.abs()), m[1].max(v.abs()), m[2].max(w.abs()), m[3].min(q), m[4].max(q)];
        }
        for (k, (bound, sampled)) in e.iter().zip(&m).enumerate() {
            let ok = if k == 3 { bound <= sampled } else { bound >= sampled };
            assert!(ok, "entry {k}: bound {bound} vs sampled {sampled} ({coef:?}, h = {h})");
            assert!((bound - sampled).abs() <= 1e-6 * (1.0 + sampled.abs()), "entry {k}: {bound} vs {sampled}");
        }
    }
}

/// The closed forms of sinusoids, outward-rounded: never below the f64 closed forms, and
/// within a few ulps of them.
#[test]
fn sinusoid_extrema_are_the_closed_forms_rounded_outward() {
    let t = Trajectory::slotine_li();
    let Trajectory::Sinusoid { offset, amplitude, omega, .. } = &t else { panic!("a sinusoid") };
    for (i, e) in t.joint_extrema().iter().enumerate() {
        let a = amplitude[i].abs();
        let f64_forms = [offset[i].abs() + a, a * omega[i], a * omega[i] * omega[i]];
        for k in 0..3 {
            assert!(e[k] >= f64_forms[k] && e[k] <= f64_forms[k] * (1.0 + 1e-14), "{k}: {} vs {}", e[k], f64_forms[k]);
        }
        assert!(e[3] <= offset[i] - a && e[4] >= offset[i] + a);
    }
}
