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
