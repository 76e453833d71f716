//! Enclosures shrink to the point value as the box shrinks: the natural form's width is
//! proportional to the box width (order 1, with a constant above the true range), the centred
//! form's width tends to the true range (its excess is of order 2). The true range of an entry
//! over a small box is `Σ_k |∂M_ij/∂q_k| · 2r` to first order (∂M from the f64 dual at the centre).
mod common;
use common::*;
use rmc_enclosure::chain::{self, Chain, Params};
use rmc_enclosure::*;

#[test]
fn widths_shrink_linearly_and_the_centred_form_tends_to_the_true_range() {
    let mut rng = Rng(41);
    let mut list = models(&mut rng, 6);
    list.truncate(10);
    for model in list {
        let n = model.dof();
        let chain = Chain::new(&model);
        let theta = ThetaBox::of_model(&model);
        let th = Params::<f64>::of_model(&model);
        let qc = rng.vec(n, -2.0, 2.0);
        // First-order true range per entry.
        let dq: Vec<Dual<f64, 16>> = qc.iter().enumerate().map(|(i, &v)| Dual::variable(v, i)).collect();
        let md = chain::mass_matrix(&chain, &dq, &th).unwrap();
        let slope: Vec<f64> = md.iter().map(|e| (0..n).map(|k| e.d[k].abs()).sum::<f64>() * 2.0).collect();
        if slope.iter().fold(0.0f64, |a, b| a.max(*b)) < 1e-6 {
            continue; // M does not depend on q (one joint: M is independent of q_0)
        }
        let (mut prev_n, mut ratio_n, mut ratio_c) = (f64::NAN, Vec::new(), Vec::new());
        for r in [1e-2, 1e-3, 1e-4] {
            let qb = box_around(&qc, &vec![r; n]);
            let m = mass_matrix(&model, &qb, &theta).unwrap();
            let mc = mass_matrix_centered(&model, &qb, &theta).unwrap();
            let (mut wn, mut rn, mut rc) = (0.0f64, 0.0f64, 0.0f64);
            for (i, s) in slope.iter().enumerate() {
                wn = wn.max(m[i].width());
                if *s > 1e-3 * slope.iter().fold(0.0f64, |a, b| a.max(*b)) {
                    rn = rn.max(m[i].width() / (s * r));
                    rc = rc.max(mc[i].width() / (s * r));
                }
            }
            if prev_n.is_finite() {
                let order = (prev_n / wn).log10();
                assert!((0.8..1.3).contains(&order), "{}: natural width order {order}", model.name());
            }
            prev_n = wn;
            ratio_n.push(rn);
            ratio_c.push(rc);
        }
        eprintln!("{} ({n}): width/true range, natural {ratio_n:.3?}, centred {ratio_c:.3?}", model.name());
        // Natural: a constant ≥ 1; centred: → 1 (excess shrinks ~10× per decade).
        // The centred excess over the true range falls ≥ 5× per decade of box width (it is of
        // second order in the width; measured: 10× per decade).
        for k in 1..3 {
            assert!(ratio_c[k] - 1.0 <= 0.2 * (ratio_c[k - 1] - 1.0) + 2e-3, "{}: {ratio_c:?}", model.name());
        }
        assert!(
            ratio_c[2] <= ratio_n[2] + 1e-9 && (ratio_n[0] - ratio_n[2]).abs() < 0.05 * ratio_n[0],
            "{}",
            model.name()
        );
    }
}
