use dynamics::{ParameterBox, builtin};
use enclosure::*;
fn main() {
    let model = builtin("panda").unwrap();
    let n = model.dof();
    let psi = ParameterBox::around(&model, 0.1, 0.01, 0.1).unwrap();
    let (lo, hi) = psi.theta_interval(&model);
    let theta = ThetaBox::from_bounds(&model, &lo, &hi).unwrap();
    let qb = box_around(&vec![0.3; n], &vec![0.05; n]);
    let which = std::env::args().nth(1).unwrap_or_default();
    let chain = Chain::new(&model);
    let t = std::time::Instant::now();
    for _ in 0..2000 {
        if which == "c" {
            std::hint::black_box(enclosure::chain::christoffel(&chain, &qb, &theta));
        } else {
            std::hint::black_box(enclosure::chain::mass_matrix(&chain, &qb, &theta));
        }
    }
    println!("{:.1} µs", t.elapsed().as_secs_f64() * 1e6 / 2000.0);
}
