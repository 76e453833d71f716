//! Per-box cost of each primitive and enclosure widths against the sampled range, for the
//! Panda and the UR5: `cargo run --release -p rmc-enclosure --example widths`.
use rmc_dynamics::{Gravity, ParameterBox, builtin};
use rmc_enclosure::*;
use std::time::Instant;

fn time<T>(label: &str, reps: usize, mut f: impl FnMut() -> T) {
    let t = Instant::now();
    for _ in 0..reps {
        std::hint::black_box(f());
    }
    println!("  {label:<34} {:>9.1} µs", t.elapsed().as_secs_f64() * 1e6 / reps as f64);
}

struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// The boxes and Θ boxes of one robot's report.
struct Setup {
    model: rmc_dynamics::Model,
    n: usize,
    theta: ThetaBox,
    theta0: ThetaBox,
    /// The box centre `q_c`.
    qc: Vec<f64>,
    /// `q_c ± 0.05`, `0.5 ± 0.05`, `1 ± 0.1` per joint.
    qb: Vec<Interval>,
    qdb: Vec<Interval>,
    qddb: Vec<Interval>,
}

/// The robot, Ψ of ±10 % mass/inertia, ±1 cm com (and its hull Θ), and the boxes.
fn setup(name: &str) -> Setup {
    let model = builtin(name).unwrap();
    let n = model.dof();
    let psi = ParameterBox::around(&model, 0.1, 0.01, 0.1).unwrap();
    let (lo, hi) = psi.theta_interval(&model);
    let theta = ThetaBox::from_bounds(&model, &lo, &hi).unwrap();
    let theta0 = ThetaBox::of_model(&model);
    let qc: Vec<f64> = (0..n).map(|i| 0.3 + 0.2 * i as f64 * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let qb = box_around(&qc, &vec![0.05; n]);
    let qdb = box_around(&vec![0.5; n], &vec![0.05; n]);
    let qddb = box_around(&vec![1.0; n], &vec![0.1; n]);
    Setup { model, n, theta, theta0, qc, qb, qdb, qddb }
}

/// The per-box cost of each primitive (µs).
fn time_primitives(s: &Setup) {
    let (model, theta, qb, qdb, qddb) = (&s.model, &s.theta, &s.qb, &s.qdb, &s.qddb);
    time("mass_matrix", 2000, || mass_matrix(model, qb, theta).unwrap());
    time("mass_matrix_centered", 300, || mass_matrix_centered(model, qb, theta).unwrap());
    time("christoffel (all C_k)", 300, || christoffel(model, qb, theta).unwrap());
    time("christoffel_centered", 30, || christoffel_centered(model, qb, theta).unwrap());
    time("gravity", 2000, || gravity(model, qb, theta).unwrap());
    time("gravity_centered", 300, || gravity_centered(model, qb, theta).unwrap());
    time("inverse_dynamics", 2000, || inverse_dynamics(model, qb, qdb, qddb, theta, Gravity::On).unwrap());
    time("inverse_dynamics_jacobian_q", 300, || {
        inverse_dynamics_jacobian_q(model, qb, qdb, qddb, theta, Gravity::On).unwrap()
    });
    time("mass_matrix_jacobian_q", 300, || mass_matrix_jacobian_q(model, qb, theta).unwrap());
    time("symmetric_eigen_bounds (M)", 2000, || symmetric_eigen_bounds(&mass_matrix(model, qb, theta).unwrap()));
}

/// Lipschitz matrices over the tube box: `sup |∂τ/∂q|` (inverse dynamics at the velocity and
/// acceleration boxes) from the enclosure against the largest sampled `|∂τ/∂q|` (`Dual<f64>` at
/// 2000 points of the boxes and random vertices of the Θ box).
fn lipschitz_against_samples(s: &Setup) {
    let (model, n, theta) = (&s.model, s.n, &s.theta);
    let chain = Chain::new(model);
    let j = inverse_dynamics_jacobian_q(model, &s.qb, &s.qdb, &s.qddb, theta, Gravity::On).unwrap();
    let jmag = mag(&j);
    let mut smax = nalgebra::DMatrix::<f64>::zeros(n, n);
    let mut rng = Lcg(9);
    for _ in 0..2000 {
        let pick = |b: &[Interval], rng: &mut Lcg| -> Vec<f64> {
            b.iter().map(|x| x.lo() + (x.hi() - x.lo()) * rng.unit()).collect()
        };
        let (q, qd, qdd) = (pick(&s.qb, &mut rng), pick(&s.qdb, &mut rng), pick(&s.qddb, &mut rng));
        let th = Params {
            bodies: theta.bodies.iter().map(|b| b.map(|x| if rng.unit() < 0.5 { x.lo() } else { x.hi() })).collect(),
            armature: vec![0.0; n],
        };
        let dq: Vec<Dual<f64, 8>> = q.iter().enumerate().map(|(i, &v)| Dual::variable(v, i)).collect();
        let c = |x: &[f64]| -> Vec<Dual<f64, 8>> { x.iter().map(|&v| Dual::constant(v)).collect() };
        let tau = rmc_enclosure::chain::inverse_dynamics(&chain, &dq, &c(&qd), &c(&qdd), &th, true).unwrap();
        for i in 0..n {
            for k in 0..n {
                smax[(i, k)] = smax[(i, k)].max(tau[i].d[k].abs());
            }
        }
    }
    let ln = nonneg_spectral_upper(&jmag);
    let ls = smax.clone().svd(false, false).singular_values.max();
    let worst = jmag.iter().zip(smax.iter()).filter(|(_, s)| **s > 1e-3).map(|(a, s)| a / s).fold(0.0f64, f64::max);
    println!(
        "  ID q-Jacobian over the tube box: ‖|J|‖₂ bound {ln:.3} vs ‖sampled max|J|‖₂ {ls:.3} (ratio {:.2}); worst entry ratio {worst:.2}",
        ln / ls
    );
}

/// The entrywise range of `M(q;Θ)` over 4000 random points of `qb` and random vertices of `th`
/// (as point boxes): `(lo, hi)`.
fn sampled_mass_range(
    s: &Setup,
    qb: &[Interval],
    th: &ThetaBox,
    rng: &mut Lcg,
) -> (nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>) {
    let n = s.n;
    let mut lo_s = nalgebra::DMatrix::from_element(n, n, f64::INFINITY);
    let mut hi_s = nalgebra::DMatrix::from_element(n, n, f64::NEG_INFINITY);
    for _ in 0..4000 {
        let q: Vec<f64> = qb.iter().map(|x| x.lo() + (x.hi() - x.lo()) * rng.unit()).collect();
        let tp: Vec<f64> = th
            .bodies
            .iter()
            .flat_map(|b| b.iter().map(|x| if rng.unit() < 0.5 { x.lo() } else { x.hi() }).collect::<Vec<_>>())
            .collect();
        let pt = ThetaBox::from_point(&s.model, &tp).unwrap();
        let v = mass_matrix(&s.model, &point_box(&q), &pt).unwrap();
        for i in 0..n * n {
            lo_s[i] = lo_s[i].min(v[i].mid());
            hi_s[i] = hi_s[i].max(v[i].mid());
        }
    }
    (lo_s, hi_s)
}

/// Widths of M's natural and centred enclosures against the sampled range, Θ = Θ0 (q only)
/// and the Θ box, at half-widths 0.05 and 0.005: the largest entry widths and the worst ratio
/// to the sampled range (entries ranging over more than 10⁻⁶).
fn mass_widths(s: &Setup) {
    let n = s.n;
    let mut rng = Lcg(5);
    for (label, th) in [("Θ0", &s.theta0), ("Θ box", &s.theta)] {
        for half in [0.05, 0.005] {
            let qb = box_around(&s.qc, &vec![half; n]);
            let m = mass_matrix(&s.model, &qb, th).unwrap();
            let mc = mass_matrix_centered(&s.model, &qb, th).unwrap();
            let (lo_s, hi_s) = sampled_mass_range(s, &qb, th, &mut rng);
            let (mut wn, mut wc, mut ws) = (0.0f64, 0.0f64, 0.0f64);
            let (mut rn, mut rc) = (0.0f64, 0.0f64);
            for i in 0..n * n {
                let s = hi_s[i] - lo_s[i];
                wn = wn.max(m[i].width());
                wc = wc.max(mc[i].width());
                ws = ws.max(s);
                if s > 1e-6 {
                    rn = rn.max(m[i].width() / s);
                    rc = rc.max(mc[i].width() / s);
                }
            }
            println!(
                "  M widths, {label}, half-width {half}: max entry width natural {wn:.3e}, centred {wc:.3e}, sampled range {ws:.3e}; worst ratio to sampled natural {rn:.2}, centred {rc:.2}"
            );
        }
    }
}

fn main() {
    for name in ["panda", "ur5"] {
        let s = setup(name);
        println!(
            "{name} ({} joints), box half-width 0.05 rad (width 0.1), Θ box of ±10 % mass/inertia, ±1 cm com:",
            s.n
        );
        time_primitives(&s);
        lipschitz_against_samples(&s);
        mass_widths(&s);
    }
}
