//! The gains of the laws, per joint: the diagonal `K_a`, `K_c` and `Λ`. The paper's law has
//! `Λ = μ I` and scalar `k_a`, `k_c`: the same law with every joint's entry equal. Fixed-size
//! (no allocation), so the control thread copies them freely.
use rmc_dynamics::{JointVector, joint_vector};

/// `K_a = diag(k_a,i)` (N·m·s/rad), `K_c = diag(k_c,i)` (N·m·s/rad³), `Λ = diag(μ_i)` (1/s),
/// for `n` joints (entries past `n` are zero).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains {
    /// k_a,i.
    pub k_a: JointVector,
    /// k_c,i.
    pub k_c: JointVector,
    /// μ_i.
    pub mu: JointVector,
    /// Joints.
    pub n: usize,
}

impl Gains {
    /// The paper's scalar gains for `n` joints.
    pub fn scalar(k_a: f64, k_c: f64, mu: f64, n: usize) -> Gains {
        let v = |x: f64| joint_vector(&vec![x; n]);
        Gains { k_a: v(k_a), k_c: v(k_c), mu: v(mu), n }
    }
    /// Per-joint gains (the three slices have the model's joint count).
    pub fn per_joint(k_a: &[f64], k_c: &[f64], mu: &[f64]) -> Gains {
        Gains { k_a: joint_vector(k_a), k_c: joint_vector(k_c), mu: joint_vector(mu), n: k_a.len() }
    }
    /// Whether every joint has the same gains (the paper's law exactly).
    pub fn is_scalar(&self) -> bool {
        let same = |v: &JointVector| v.as_slice()[..self.n].windows(2).all(|w| w[0] == w[1]);
        same(&self.k_a) && same(&self.k_c) && same(&self.mu)
    }
    fn fold(v: &JointVector, n: usize, init: f64, f: fn(f64, f64) -> f64) -> f64 {
        v.as_slice()[..n].iter().fold(init, |a, b| f(a, *b))
    }
    /// Smallest k_a,i.
    pub fn k_a_min(&self) -> f64 {
        Self::fold(&self.k_a, self.n, f64::INFINITY, f64::min)
    }
    /// Smallest k_c,i.
    pub fn k_c_min(&self) -> f64 {
        Self::fold(&self.k_c, self.n, f64::INFINITY, f64::min)
    }
    /// Smallest μ_i.
    pub fn mu_min(&self) -> f64 {
        Self::fold(&self.mu, self.n, f64::INFINITY, f64::min)
    }
    /// Largest μ_i.
    pub fn mu_max(&self) -> f64 {
        Self::fold(&self.mu, self.n, 0.0, f64::max)
    }
    /// The first `n` entries of a gain vector, for reports.
    pub fn list(&self, v: &JointVector) -> Vec<f64> {
        v.as_slice()[..self.n].to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::Gains;

    #[test]
    fn scalar_and_per_joint_gains() {
        let s = Gains::scalar(60.0, 15.0, 0.75, 2);
        assert!(s.is_scalar());
        assert_eq!((s.k_a_min(), s.mu_min(), s.mu_max(), s.k_a[2]), (60.0, 0.75, 0.75, 0.0));
        let p = Gains::per_joint(&[300.0, 20.0, 5.0], &[1.0, 2.0, 3.0], &[10.0, 15.0, 20.0]);
        assert!(!p.is_scalar());
        assert_eq!((p.k_a_min(), p.k_c_min(), p.mu_min(), p.mu_max(), p.n), (5.0, 1.0, 10.0, 20.0, 3));
        assert_eq!(p.list(&p.mu), vec![10.0, 15.0, 20.0]);
    }
}
