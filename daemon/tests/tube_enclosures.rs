//! The sampled-data certificate's model quantities (rmc_control::certificate::quantities) enclose
//! what random plants of the box do at random points of the tube: every sampled value lies
//! inside its guaranteed bound. A quantity computed too small (a dropped term, a wrong sign, a
//! rounding in the wrong direction) shows up here as a sample outside it.
use rmc_control::certificate::quantities;
use rmc_dynamics::*;

/// A deterministic uniform generator on [0, 1).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A scenario of the repository (path from its root) with its trajectory, nominal model and hold.
fn scenario(path: &str) -> (rmc_config::Scenario, rmc_control::trajectory::Trajectory, Model, f64) {
    let file = format!("{}/../{path}", env!("CARGO_MANIFEST_DIR"));
    let s = rmc_config::Scenario::load(std::path::Path::new(&file)).unwrap();
    let traj = rmcd::setup::trajectory(&s).unwrap();
    let nominal = rmcd::setup::nominal_model(&s).unwrap();
    let hold = rmcd::setup::hold_s(&s).unwrap();
    (s, traj, nominal, hold)
}

/// `r`: the tube's half-width on every joint, when not the setup's own.
fn check_scenario(path: &str, samples: usize, r: Option<f64>) -> rmc_control::certificate::tube::TubeQuantities {
    let (s, traj, nominal, hold) = scenario(path);
    let mut setup = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    if let Some(r) = r {
        setup.r = vec![r; s.model.dof()];
    }
    let q = quantities::guaranteed(&setup, rmcd::setup::tube_segment(&s, setup.span)).unwrap();
    assert!(q.guaranteed, "{path}: {}", q.method);
    assert!(q.h >= hold, "{path}: oscillations over {} s, the hold is {hold} s", q.h);
    let n = s.model.dof();
    let psi = &s.psi;
    let mut rnd = Lcg(0x7E57_0001);
    let mut ws = Workspace::new();
    let (mut m, mut m0, mut c) = (JointMatrix::zeros(), JointMatrix::zeros(), JointMatrix::zeros());
    // How close the samples come to each bound (the largest sample / bound ratio), so that a
    // bound that is never approached is visible in the output.
    let mut worst = [0.0f64; 6];
    for k in 0..samples {
        // Corners of the box and of the tube as often as interiors: the extremes live there.
        let mut u = || {
            let x = rnd.next();
            if x < 0.3 { f64::from(u8::from(x < 0.15)) } else { rnd.next() }
        };
        let theta_u: Vec<f64> = (0..psi.dimension()).map(|_| u()).collect();
        let plant = psi.at(&s.model, &theta_u).unwrap();
        let t = setup.span * (k as f64 + 0.5) / samples as f64;
        let d = traj.sample(t);
        let dq: Vec<f64> = (0..n).map(|i| setup.r[i] * (2.0 * u() - 1.0)).collect();
        let qv = d.q + joint_vector(&dq);
        crba(&plant, &mut ws, &qv, &mut m);
        crba(&nominal, &mut ws, &d.q, &mut m0);
        let md = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)]);
        let minv = md.clone().try_inverse().unwrap();
        let lmin = md.symmetric_eigenvalues().min();
        assert!(lmin >= q.sigma_min, "{path} t={t:.3}: λmin(M) = {lmin} < σmin = {}", q.sigma_min);
        worst[0] = worst[0].max(q.sigma_min / lmin);
        let g = gravity(&plant, &mut ws, &qv);
        coriolis_matrix(&plant, &mut ws, &qv, &d.qd, &mut c);
        let id0 = rnea(&nominal, &mut ws, &d.q, &d.qd, &d.qdd);
        for i in 0..n {
            let ctx = format!("{path} t={t:.3} q={qv:?} i={i}");
            // The f64 reference carries its own rounding (a joint whose axis is parallel to
            // gravity has G = 0 exactly, enclosed as such, and ~1e-17 in f64).
            let g_tol = 1e-12 * (1.0 + g.amax());
            assert!(g[i].abs() <= q.g_bar[i] + g_tol, "{ctx}: |G| = {} > Ḡ = {}", g[i].abs(), q.g_bar[i]);
            assert!(id0[i].abs() <= q.phi_bar[i] * (1.0 + 1e-12), "{ctx}: |ID0| > φ̄");
            assert!(d.qd[i].abs() <= q.qd_bar[i] * (1.0 + 1e-12) && d.qdd[i].abs() <= q.qdd_bar[i] * (1.0 + 1e-12));
            assert!(
                q.q_range[i].0 <= d.q[i] + 1e-12 && d.q[i] <= q.q_range[i].1 + 1e-12,
                "{ctx}: q_d outside its range"
            );
            worst[1] = worst[1].max(g[i].abs() / q.g_bar[i].max(1e-300));
            for j in 0..n {
                let ctx = format!("{ctx} j={j}");
                assert!(m[(i, j)].abs() <= q.m_bar[(i, j)], "{ctx}: |M| > M̄");
                let dm = (m[(i, j)] - m0[(i, j)]).abs();
                assert!(dm <= q.d_m[(i, j)], "{ctx}: |M − M0| = {dm} > D_M = {}", q.d_m[(i, j)]);
                assert!(
                    minv[(i, j)].abs() <= q.m_inv[(i, j)],
                    "{ctx}: |M⁻¹| = {} > N̄ = {}",
                    minv[(i, j)].abs(),
                    q.m_inv[(i, j)]
                );
                assert!(
                    c[(i, j)].abs() <= q.b_c[(i, j)],
                    "{ctx}: |C(q, q̇_d)| = {} > B_C = {}",
                    c[(i, j)].abs(),
                    q.b_c[(i, j)]
                );
                worst[2] = worst[2].max(dm / q.d_m[(i, j)].max(1e-300));
                worst[3] = worst[3].max(minv[(i, j)].abs() / q.m_inv[(i, j)].max(1e-300));
                worst[4] = worst[4].max(c[(i, j)].abs() / q.b_c[(i, j)].max(1e-300));
                worst[5] = worst[5].max(m[(i, j)].abs() / q.m_bar[(i, j)].max(1e-300));
            }
        }
    }
    eprintln!(
        "{path}: {samples} samples; largest sample / bound: σmin/λmin {:.3}, |G| {:.3}, |M−M0| {:.3}, |M⁻¹| {:.3}, |C| {:.3}, |M| {:.3}",
        worst[0], worst[1], worst[2], worst[3], worst[4], worst[5]
    );
    // Not vacuous: the samples reach a fair share of the bounds (an enclosure a thousand times
    // too wide would certify nothing useful).
    assert!(worst[2] > 0.05 && worst[5] > 0.05, "{path}: {worst:?}");
    q
}

#[test]
fn kelly_quantities_enclose_random_plants_of_the_box_in_the_tube() {
    check_scenario("config/default-scenario.toml", 400, None);
}

/// On the setup's own tube, and on a 0.02 rad one where the Loewner sandwich of `M⁻¹` between
/// the ceiling's and the floor's inverses forms (DERIVATION.md §8; that it lowers the bound there
/// is `the_ceiling_tightens_the_inverse_inertia_bound`), so that the samples also check the
/// `|M⁻¹|` it gives.
#[test]
fn panda_quantities_enclose_random_plants_of_the_box_in_the_tube() {
    check_scenario("examples/panda.toml", 120, None);
    check_scenario("examples/panda.toml", 60, Some(0.02));
}

/// The sandwich of `M⁻¹` (DERIVATION.md §8) lowers the floor's `|M⁻¹|` where it forms: on the
/// built-in scenario's own tube and on the Panda's 0.02 rad one, the same quantities without a
/// ceiling have a larger bound on joint 2 (and none smaller anywhere).
#[test]
fn the_ceiling_tightens_the_inverse_inertia_bound() {
    for (path, r) in [("config/default-scenario.toml", None), ("examples/panda.toml", Some(0.02))] {
        let (s, traj, nominal, hold) = scenario(path);
        let mut setup = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
        if let Some(r) = r {
            setup.r = vec![r; s.model.dof()];
        }
        assert!(setup.ceiling.is_some(), "{path}");
        let seg = rmcd::setup::tube_segment(&s, setup.span);
        let with = quantities::guaranteed(&setup, seg).unwrap();
        let without = quantities::guaranteed(&quantities::TubeSetup { ceiling: None, ..setup.clone() }, seg).unwrap();
        let n = with.n;
        for i in 0..n {
            for j in 0..n {
                assert!(
                    with.m_inv[(i, j)] <= without.m_inv[(i, j)],
                    "{path} {i},{j}: {} > {}",
                    with.m_inv,
                    without.m_inv
                );
            }
        }
        assert!(with.m_inv[(1, 1)] < 0.995 * without.m_inv[(1, 1)], "{path}: {} / {}", with.m_inv, without.m_inv);
    }
}

/// `rmcd bound --estimate`'s quantities (sampled along the tube, exact over the hull of Ψ at
/// each state) lie inside the guaranteed ones entry by entry — they are values the enclosures
/// must contain — and say that they are an estimate.
#[test]
fn the_estimate_lies_inside_the_guaranteed_quantities() {
    let (s, traj, nominal, hold) = scenario("examples/kelly.toml");
    let mut setup = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    // One second of the trajectory, in 40 segments: enough to compare, cheap in a debug build.
    setup.span = 1.0;
    setup.periodic = false;
    setup.refine_budget = std::time::Duration::from_millis(100);
    let g = quantities::compute(&setup, 0.025).unwrap();
    setup.estimate = Some(4);
    let e = quantities::compute(&setup, 0.025).unwrap();
    assert!(g.guaranteed && !e.guaranteed, "{} / {}", g.method, e.method);
    assert!(e.method.starts_with("ESTIMATE, not a proof"), "{}", e.method);
    let n = g.n;
    let le = |what: &str, a: f64, b: f64| assert!(a <= b, "{what}: estimate {a} > guaranteed {b}");
    assert!(e.sigma_min >= g.sigma_min, "σmin: estimate {} < guaranteed {}", e.sigma_min, g.sigma_min);
    for i in 0..n {
        le("p_id", e.p_id[i], g.p_id[i]);
        le("g_bar", e.g_bar[i], g.g_bar[i]);
        le("phi_bar", e.phi_bar[i], g.phi_bar[i]);
        // The own stiffness's signed range: the sampled one inside the guaranteed one.
        let ((elo, ehi), (glo, ghi)) = (e.l_id_diag[i], g.l_id_diag[i]);
        le("l_id_diag lo", glo, elo);
        le("l_id_diag hi", ehi, ghi);
        le("l_id_diag hi ≤ L_ii", ghi, g.l_id[(i, i)]);
        le("−L_ii ≤ l_id_diag lo", -g.l_id[(i, i)], glo);
        for j in 0..n {
            for (what, a, b) in [
                ("L_ID", &e.l_id, &g.l_id),
                ("D_M", &e.d_m, &g.d_m),
                ("D_C", &e.d_c, &g.d_c),
                ("B_C", &e.b_c, &g.b_c),
                ("M̄", &e.m_bar, &g.m_bar),
                ("M⁻¹", &e.m_inv, &g.m_inv),
            ] {
                le(&format!("{what}[{i},{j}]"), a[(i, j)], b[(i, j)]);
            }
            for k in 0..n {
                le(&format!("C_{k}[{i},{j}]"), e.c_k[k][(i, j)], g.c_k[k][(i, j)]);
            }
        }
    }
    // Not vacuous: the samples see the gravity stiffness and the mismatch.
    assert!(e.l_id.max() > 0.3 * g.l_id.max() && e.d_m.max() > 0.3 * g.d_m.max(), "{:?} / {:?}", e.l_id, g.l_id);
    // The shoulder hangs under gravity along this trajectory: its own stiffness is positive on
    // the whole tube, and the enclosure keeps that sign (what (3.1s) credits).
    assert!(g.l_id_diag[0].0 > 0.0, "{:?}", g.l_id_diag);
}

/// `f(q, M(q;Θ), the bound's M at q)` for 300 random plants of the scenario's box (corners as
/// often as interiors) at random configurations, with `bound` the Θ box of a floor or a ceiling
/// (checked narrow: a few ulps).
fn for_random_plants(
    (path, s): (&str, &rmc_config::Scenario),
    seed: u64,
    bound: &rmc_enclosure::ThetaBox,
    mut f: impl FnMut(&[f64], &JointMatrix, &nalgebra::DMatrix<f64>),
) {
    let n = s.model.dof();
    let mut rnd = Lcg(seed);
    let mut ws = Workspace::new();
    let mut m = JointMatrix::zeros();
    for _ in 0..300 {
        let mut u = || {
            let x = rnd.next();
            if x < 0.4 { f64::from(u8::from(x < 0.2)) } else { rnd.next() }
        };
        let theta_u: Vec<f64> = (0..s.psi.dimension()).map(|_| u()).collect();
        let plant = s.psi.at(&s.model, &theta_u).unwrap();
        let q: Vec<f64> = (0..n).map(|_| (rnd.next() * 2.0 - 1.0) * 3.0).collect();
        crba(&plant, &mut ws, &joint_vector(&q), &mut m);
        let qi: Vec<rmc_enclosure::Interval> = q.iter().map(|x| rmc_enclosure::Interval::point(*x)).collect();
        let mb = rmc_enclosure::mass_matrix(&s.model, &qi, bound).unwrap();
        for x in mb.iter() {
            assert!(x.width() <= 1e-9 * (1.0 + x.mag()), "{path}: the bound's M is not narrow: {x:?}");
        }
        f(&q, &m, &mb.map(|x| x.mid()));
    }
}

/// The physical floor of Ψ (an interval Θ box around the exact floor, `physical_floor`) is
/// narrow, and its mass matrix lies below every plant's: `M(q;Θ) − M(q;Θ_floor) ⪰ 0` for random
/// plants of the box (corners as often as interiors) at random configurations.
#[test]
fn the_physical_floor_is_below_every_plant_of_the_box() {
    for path in ["examples/kelly.toml", "examples/panda.toml"] {
        let s = scenario(path).0;
        let floor = quantities::physical_floor(&s.model, &s.psi).unwrap();
        let n = s.model.dof();
        let mut worst = f64::INFINITY;
        for_random_plants((path, &s), 0xF100_0001, &floor, |q, m, mf| {
            let d = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)] - mf[(i, j)]);
            let scale = (0..n).map(|i| m[(i, i)]).fold(0.0, f64::max);
            let lmin = d.symmetric_eigenvalues().min();
            worst = worst.min(lmin / scale);
            assert!(lmin >= -1e-9 * scale, "{path}: λmin(M − M_floor) = {lmin} at q = {q:?}");
        });
        eprintln!("{path}: smallest λmin(M − M_floor)/max M_ii over the samples {worst:.3e}");
        // The fallback floor (the armature alone) is below every plant too.
        let arm = quantities::armature_floor(&s.model, &s.psi).unwrap();
        for_random_plants((path, &s), 0xA4A0_0001, &arm, |q, m, ma| {
            let d = nalgebra::DMatrix::from_fn(n, n, |i, j| m[(i, j)] - ma[(i, j)]);
            let lmin = d.symmetric_eigenvalues().min();
            assert!(lmin >= -1e-9 * m.amax(), "{path}: λmin(M − M_armature) = {lmin} at q = {q:?}");
        });
    }
}

/// The physical ceiling of Ψ (`physical_ceiling`, DERIVATION.md §8) is narrow, and its mass
/// matrix lies above every plant's: `M(q;Θ_ceil) − M(q;Θ) ⪰ 0` for random plants of the box
/// (corners as often as interiors, the payload's included) at random configurations; and it is
/// not vacuous: within a few tens of percent of the heaviest plant on the diagonal.
#[test]
fn the_physical_ceiling_is_above_every_plant_of_the_box() {
    for path in ["examples/kelly.toml", "examples/panda.toml", "examples/ur5.toml"] {
        let s = scenario(path).0;
        let ceil = quantities::physical_ceiling(&s.model, &s.psi).unwrap();
        let n = s.model.dof();
        let (mut worst, mut reach) = (f64::INFINITY, 0.0f64);
        for_random_plants((path, &s), 0xCE11_0001, &ceil, |q, m, mc| {
            let d = nalgebra::DMatrix::from_fn(n, n, |i, j| mc[(i, j)] - m[(i, j)]);
            let scale = (0..n).map(|i| m[(i, i)]).fold(0.0, f64::max);
            let lmin = d.symmetric_eigenvalues().min();
            worst = worst.min(lmin / scale);
            assert!(lmin >= -1e-9 * scale, "{path}: λmin(M_ceil − M) = {lmin} at q = {q:?}");
            reach = reach.max((0..n).map(|i| m[(i, i)] / mc[(i, i)]).fold(0.0, f64::max));
        });
        eprintln!("{path}: smallest λmin(M_ceil − M)/max M_ii {worst:.3e}; largest M_ii/M_ceil,ii {reach:.3}");
        assert!(reach > 0.7, "{path}: the ceiling is far above every plant: {reach}");
    }
}

/// The oscillations over windows of `h` are computed once per trajectory, span and `h` and
/// shared by the setups of the process (the certificate's, the design's and their tube rounds):
/// a clone with another tube gets the same ones, a clone with another `h` its own.
#[test]
fn the_oscillations_are_shared_by_tube_rounds_and_recomputed_for_another_hold() {
    let (s, traj, nominal, hold) = scenario("examples/kelly.toml");
    let setup = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    let seg = rmcd::setup::tube_segment(&s, setup.span);
    let first = quantities::guaranteed(&setup, seg).unwrap();
    let narrow = quantities::TubeSetup { r: setup.r.iter().map(|r| r / 2.0).collect(), ..setup.clone() };
    let second = quantities::guaranteed(&narrow, seg).unwrap();
    assert_eq!(
        (&first.omega_phi, &first.omega_m, &first.omega_c),
        (&second.omega_phi, &second.omega_m, &second.omega_c)
    );
    // A fresh setup (as the design builds beside the certificate) gets the same values.
    let fresh = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    let fresh = quantities::TubeSetup { r: narrow.r.clone(), ..fresh };
    assert_eq!(second.omega_m, quantities::guaranteed(&fresh, seg).unwrap().omega_m);
    // Twice the hold: windows twice as long, so larger oscillations, not the cached ones.
    let longer = quantities::TubeSetup { hold: 2.0 * hold, ..setup.clone() };
    let third = quantities::guaranteed(&longer, seg).unwrap();
    assert_eq!(third.h, 2.0 * hold);
    assert!(third.omega_m.iter().zip(first.omega_m.iter()).all(|(a, b)| a >= b));
    assert!(
        third.omega_phi.iter().zip(&first.omega_phi).any(|(a, b)| a > b),
        "{:?} {:?}",
        third.omega_phi,
        first.omega_phi
    );
}

/// `rmcd bound`'s design reuses the certificate's quantities for its first tube
/// (`design::run`'s `known`): with them it gives exactly the certificate computed anew; doctored
/// quantities of the same radius are taken (so reuse happens), those of another radius are not.
#[test]
fn reused_quantities_are_taken_only_for_their_own_tube() {
    use rmc_control::certificate::design;
    let (s, traj, nominal, hold) = scenario("examples/kelly.toml");
    let mut setup = rmcd::setup::tube_setup(&s, &nominal, &traj, hold, false);
    // The refinement's cell budget, not its wall-time failsafe, ends every search (as on an idle
    // machine): a loaded test host must not make two computations of the same tube differ.
    setup.refine_budget = std::time::Duration::from_secs(600);
    let seg = rmcd::setup::tube_segment(&s, setup.span);
    let (pb, se, g) =
        (rmcd::setup::plant_bounds(&s).unwrap(), rmcd::setup::start_errors(&s, &traj), rmcd::setup::gains(&s));
    let run = |known: Option<&rmc_control::certificate::tube::TubeQuantities>| {
        let r0 = setup.r.clone();
        let t = design::run(&setup, &pb, hold, &se, design::Goal::Certify(&g), r0, 1, seg, known).unwrap();
        format!("{:?}", t.certificate)
    };
    let fresh = run(None);
    let known = quantities::guaranteed(&setup, seg).unwrap();
    assert_eq!(run(Some(&known)), fresh);
    let mut doctored = known.clone();
    doctored.p_id.iter_mut().for_each(|p| *p *= 3.0);
    assert_ne!(run(Some(&doctored)), fresh, "quantities of the same tube are reused");
    doctored.r.iter_mut().for_each(|r| *r *= 0.5);
    assert_eq!(run(Some(&doctored)), fresh, "quantities of another tube are not");
}
