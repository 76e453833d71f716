//! Probe: the physical floor's enclosure of M over a tube box of a scenario (debugging aid).
//! `cargo run --release -p rmc-control --example tube_probe -- scenario.toml`
fn main() {
    let p = std::env::args().nth(1).unwrap_or_else(|| "examples/panda.toml".into());
    let s = config::Scenario::load(std::path::Path::new(&p)).unwrap();
    let floor = control::certificate::quantities::physical_floor(&s.model, &s.psi).unwrap();
    let n = s.model.dof();
    for r in [0.0, 0.01, 0.03, 0.05, 0.1] {
        let q: Vec<enclosure::Interval> = s.initial_q.iter().map(|x| enclosure::Interval::centered(*x, r)).collect();
        let m = enclosure::mass_matrix_centered(&s.model, &q, &floor).unwrap();
        let e = enclosure::symmetric_eigen_bounds(&m);
        let rad = enclosure::radius(&m);
        let mid = enclosure::midpoint(&m);
        let diag: Vec<String> = (0..n).map(|i| format!("{:.3}±{:.3}", mid[(i, i)], rad[(i, i)])).collect();
        println!("r={r}: eig [{:.4}, {:.4}], inverse {}, diag {diag:?}", e.min_lower, e.max_upper, enclosure::inverse_magnitude_upper(&m).is_some());
    }
}
