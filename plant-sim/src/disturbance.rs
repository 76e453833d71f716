//! The bounded external disturbance `T_d(t) = c + Σ a sin(2πft + φ) + w_k`, with `w_k` uniform
//! noise drawn once per period from a seeded generator.
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rmc_config::Scenario;
use rmc_dynamics::JointVector;

/// The disturbance generator of one plant.
#[derive(Clone, Debug)]
pub struct Disturbance {
    constant: JointVector,
    sinusoids: Vec<(JointVector, f64, f64)>,
    noise: JointVector,
    current_noise: JointVector,
    rng: ChaCha8Rng,
    n: usize,
}

impl Disturbance {
    /// From the scenario, noise seeded by `seed`.
    pub fn from_scenario(s: &Scenario, seed: u64) -> Self {
        let v = |x: &[f64]| rmc_dynamics::joint_vector(x);
        Self {
            constant: v(&s.disturbance_constant),
            sinusoids: s.disturbance_sinusoids.iter().map(|(a, f, p)| (v(a), *f, *p)).collect(),
            noise: v(&s.disturbance_noise),
            current_noise: JointVector::zeros(),
            rng: ChaCha8Rng::seed_from_u64(seed ^ 0xD157_0000_0000_0001),
            n: s.model.dof(),
        }
    }

    /// Draws the noise sample for the next period.
    pub fn next_period(&mut self) {
        for i in 0..self.n {
            let a = self.noise[i];
            self.current_noise[i] = if a > 0.0 { self.rng.random_range(-a..=a) } else { 0.0 };
        }
    }

    /// `T_d(t)` (N·m) at plant time `t` (s).
    #[inline]
    pub fn at(&self, t: f64) -> JointVector {
        let mut d = self.constant + self.current_noise;
        for (a, f, p) in &self.sinusoids {
            d += a * (2.0 * std::f64::consts::PI * f * t + p).sin();
        }
        d
    }
}
