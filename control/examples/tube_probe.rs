//! Probe: the physical floor's lower bound of M over a tube box around a scenario's initial
//! pose (debugging aid): `cargo run --release -p rmc-control --example tube_probe -- scenario.toml`
use control::certificate::quantities::{floor_hessian, floor_lower, floor_second_order, physical_floor};
use enclosure::Interval;

fn main() {
    let p = std::env::args().nth(1).unwrap_or_else(|| "examples/panda.toml".into());
    let s = config::Scenario::load(std::path::Path::new(&p)).unwrap();
    let floor = physical_floor(&s.model, &s.psi).unwrap();
    let fm =
        enclosure::mass_matrix(&s.model, &s.initial_q.iter().map(|x| Interval::point(*x)).collect::<Vec<_>>(), &floor)
            .unwrap();
    let fm = enclosure::midpoint(&fm);
    println!(
        "floor M at q0: eig min {:.4}, diag {:?}",
        fm.clone().symmetric_eigenvalues().min(),
        fm.diagonal().as_slice()
    );
    let n = s.model.dof();
    let pt: Vec<Interval> = s.initial_q.iter().map(|x| Interval::point(*x)).collect();
    let s2p = floor_second_order(&floor_hessian(&s.model, &floor, &pt).unwrap(), &vec![1.0; n]);
    let qb: Vec<Interval> = s.initial_q.iter().map(|x| Interval::centered(*x, 0.05)).collect();
    let s2b = floor_second_order(&floor_hessian(&s.model, &floor, &qb).unwrap(), &vec![1.0; n]);
    let d = fm.diagonal();
    println!(
        "Σ|∂²M| (scaled by D^-1/2) at the point:\n{:.2}",
        nalgebra::DMatrix::from_fn(n, n, |i, j| s2p[(i, j)] * 2.0 / (d[i] * d[j]).sqrt())
    );
    println!(
        "over the 0.05 box:\n{:.2}",
        nalgebra::DMatrix::from_fn(n, n, |i, j| s2b[(i, j)] * 2.0 / (d[i] * d[j]).sqrt())
    );
    for r in [0.005, 0.01, 0.02, 0.03, 0.05, 0.1] {
        let q: Vec<Interval> = s.initial_q.iter().map(|x| Interval::centered(*x, r)).collect();
        let h = floor_hessian(&s.model, &floor, &q).unwrap();
        let s2 = floor_second_order(&h, &vec![r; n]);
        let lo = floor_lower(&s.model, &floor, &q, &h, &[0.0; 7][..n]).unwrap();
        let m = enclosure::mass_matrix_centered(&s.model, &q, &floor).unwrap();
        let e = enclosure::symmetric_eigen_bounds(&m);
        println!(
            "r={r}: taylor λmin {}, centred form λmin {:.4}, ‖S2‖max {:.4}",
            lo.map(|b| format!("{:.4}", b.sigma_min)).unwrap_or("not PD".into()),
            e.min_lower,
            s2.iter().fold(0.0f64, |a, b| a.max(*b))
        );
    }
}
