#![allow(dead_code)]
use rmc_dynamics::{JointMatrix, JointVector, Model, Workspace, crba};

/// Max-abs difference over the n×n block.
pub fn mat_diff(a: &JointMatrix, b: &JointMatrix, n: usize) -> f64 {
    let mut d: f64 = 0.0;
    for i in 0..n {
        for j in 0..n {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
        }
    }
    d
}

pub fn vec_diff(a: &JointVector, b: &JointVector, n: usize) -> f64 {
    (0..n).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

pub fn mass_matrix(model: &Model, ws: &mut Workspace, q: &JointVector) -> JointMatrix {
    let mut m = JointMatrix::zeros();
    crba(model, ws, q, &mut m);
    m
}

/// Central difference of M along direction `dq`: (M(q + h dq) − M(q − h dq)) / 2h.
pub fn mass_matrix_derivative(model: &Model, ws: &mut Workspace, q: &JointVector, dq: &JointVector) -> JointMatrix {
    let h = 1e-6;
    let mp = mass_matrix(model, ws, &(q + dq * h));
    let mm = mass_matrix(model, ws, &(q - dq * h));
    (mp - mm) / (2.0 * h)
}

pub fn unit(n: usize, k: usize) -> JointVector {
    let mut e = JointVector::zeros();
    if k < n {
        e[k] = 1.0;
    }
    e
}
