//! The laws: no allocation, the paper's law's structure, precomputed = online feedforward.
use rmc_control::*;
use rmc_dynamics::*;

/// Allocations of the current thread only (tests run in parallel threads).
#[global_allocator]
static A: rmc_rt::alloc::CountingAlloc = rmc_rt::alloc::CountingAlloc;
fn allocs() -> usize {
    rmc_rt::alloc::thread_allocations() as usize
}

fn sinusoid(n: usize) -> Trajectory {
    Trajectory::Sinusoid {
        offset: vec![0.1; n],
        amplitude: (0..n).map(|i| 0.2 + 0.05 * i as f64).collect(),
        omega: (0..n).map(|i| 1.0 + 0.3 * i as f64).collect(),
        phase: vec![0.3; n],
    }
}

fn all_laws(model: &Model, dt: f64) -> Vec<Box<dyn Controller>> {
    let n = model.dof();
    let t = sinusoid(n);
    let table = FeedforwardTable::build(model, &t, dt, 500, false);
    let theta = model.parameters();
    let lo: Vec<f64> = theta.iter().map(|x| x - 0.1 * x.abs()).collect();
    let hi: Vec<f64> = theta.iter().map(|x| x + 0.1 * x.abs()).collect();
    vec![
        Box::new(PaperLaw::new(model.clone(), Reference::Table(table.clone()), dt, Gains::scalar(50.0, 100.0, 5.0, n))),
        Box::new(PaperLaw::new(model.clone(), Reference::Online(t.clone()), dt, Gains::scalar(50.0, 100.0, 5.0, n))),
        Box::new(PaperLaw::new(model.clone(), Reference::Table(table), dt, Gains::scalar(50.0, 0.0, 5.0, n))),
        Box::new(PdGravity::new(model.clone(), t.clone(), dt, Gains::scalar(50.0, 0.0, 5.0, n))),
        Box::new(ComputedTorque::new(model.clone(), t.clone(), dt, Gains::scalar(0.0, 0.0, 5.0, n))),
        Box::new(SlotineLi::new(model.clone(), t.clone(), dt, Gains::scalar(50.0, 0.0, 5.0, n), 0.0, 0.05)),
        Box::new(SlotineLi::new(model.clone(), t.clone(), dt, Gains::scalar(50.0, 0.0, 5.0, n), 3.0, 0.05)),
        Box::new(Adaptive::new(model.clone(), t, dt, Gains::scalar(50.0, 0.0, 5.0, n), 0.01, lo, hi)),
    ]
}

#[test]
fn no_law_allocates_in_torque() {
    for name in BUILTIN_NAMES {
        let model = builtin(name).unwrap();
        let n = model.dof();
        for mut law in all_laws(&model, 0.001) {
            let q = joint_vector(&vec![0.2; n]);
            let qd = joint_vector(&vec![-0.1; n]);
            let _ = law.torque(0, &q, &qd); // warm
            let before = allocs();
            let mut sink = 0.0;
            for k in 0..200 {
                sink += law.torque(k, &q, &qd)[0];
            }
            let count = allocs() - before;
            assert!(sink.is_finite());
            assert_eq!(count, 0, "{} on {name}: {count} allocations", law.name());
        }
    }
}

#[test]
fn precomputed_and_online_feedforward_agree_at_the_samples() {
    for name in BUILTIN_NAMES {
        let model = builtin(name).unwrap();
        let n = model.dof();
        let t = sinusoid(n);
        let dt = 0.001;
        let table = FeedforwardTable::build(&model, &t, dt, 300, false);
        let mut pre = PaperLaw::new(model.clone(), Reference::Table(table), dt, Gains::scalar(40.0, 80.0, 3.0, n));
        let mut onl = PaperLaw::new(model.clone(), Reference::Online(t), dt, Gains::scalar(40.0, 80.0, 3.0, n));
        for k in [0u64, 1, 17, 150, 299] {
            let q = joint_vector(&(0..n).map(|i| 0.1 * i as f64 - 0.2).collect::<Vec<_>>());
            let qd = joint_vector(&(0..n).map(|i| 0.3 - 0.05 * i as f64).collect::<Vec<_>>());
            let a = pre.torque(k, &q, &qd);
            let b = onl.torque(k, &q, &qd);
            let scale = 1.0 + b.abs().max();
            assert!((a - b).abs().max() < 1e-12 * scale, "{name} k={k}: {a:?} vs {b:?}");
        }
    }
}

#[test]
fn with_a_vanishing_model_the_law_is_the_robust_feedback_alone() {
    // Scale every inertial parameter by 1e-300: M0 = C0 = G0 = 0 to double precision.
    let base = builtin("kelly-2link").unwrap();
    let theta: Vec<f64> = base.parameters().iter().map(|x| x * 1e-300).collect();
    let model = base.with_parameters(&theta).unwrap();
    let t = sinusoid(2);
    let (k_a, k_c, mu) = (30.0, 500.0, 4.0);
    let mut law = PaperLaw::new(
        model.clone(),
        Reference::Table(FeedforwardTable::build(&model, &t, 0.001, 100, false)),
        0.001,
        Gains::scalar(k_a, k_c, mu, 2),
    );
    for k in [0u64, 10, 99] {
        let q = joint_vector(&[0.4, -0.3]);
        let qd = joint_vector(&[0.2, 0.5]);
        let d = t.sample(k as f64 * 0.001);
        let e = q - d.q;
        let es = (qd - d.qd) + e * mu;
        let expect = -(es * k_a) - es * (k_c * e.norm_squared());
        let got = law.torque(k, &q, &qd);
        assert!((got - expect).abs().max() < 1e-12, "{got:?} vs {expect:?}");
    }
}

#[test]
fn the_paper_law_is_feedforward_minus_robust_feedback() {
    let model = builtin("panda").unwrap();
    let t = sinusoid(7);
    let mut law = PaperLaw::new(model.clone(), Reference::Online(t.clone()), 0.001, Gains::scalar(25.0, 300.0, 2.0, 7));
    let q = joint_vector(&[0.1, -0.7, 0.2, -2.0, 0.1, 1.4, 0.6]);
    let qd = joint_vector(&[0.1; 7]);
    let d = t.sample(0.042);
    let er = Errors::new(&d, &q, &qd, &joint_vector(&[2.0; 7]));
    let mut ws = Workspace::new();
    let ff = modified_rnea(&model, &mut ws, &d.q, &d.qd, &er.er_d, &er.er_dd, Gravity::On);
    let expect = ff - er.es * (25.0 + 300.0 * er.e.norm_squared());
    assert!((law.torque(42, &q, &qd) - expect).abs().max() < 1e-12);
}

/// `warm` leaves every law as it was (the adaptive law's estimate included) and allocates
/// nothing: the torques with a warm between each pair equal those without, bit for bit.
#[test]
fn warming_a_law_changes_nothing_it_answers_and_allocates_nothing() {
    for name in ["kelly-2link", "panda"] {
        let model = builtin(name).unwrap();
        let n = model.dof();
        let plain = all_laws(&model, 0.001);
        let warmed = all_laws(&model, 0.001);
        for (mut a, mut b) in plain.into_iter().zip(warmed) {
            for k in 0..100u64 {
                let q = joint_vector(&(0..n).map(|i| 0.2 + 0.01 * (k as f64 + i as f64).sin()).collect::<Vec<_>>());
                let qd =
                    joint_vector(&(0..n).map(|i| -0.1 + 0.02 * (0.7 * k as f64 + i as f64).cos()).collect::<Vec<_>>());
                let before = allocs();
                b.warm(k + 1, &(q * 1.5), &(qd * -2.0));
                assert_eq!(allocs() - before, 0, "{} on {name}: warm allocates", a.name());
                let (ta, tb) = (a.torque(k, &q, &qd), b.torque(k, &q, &qd));
                assert_eq!(ta, tb, "{} on {name}, sample {k}", a.name());
            }
        }
    }
}
