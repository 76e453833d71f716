//! Drawing the true plant from the declared box: Θ ∈ Ψ (inertial parameters, payload and the
//! joints' armature, damping and frictionloss, by the unit coordinates of
//! [`rmc_dynamics::uncertainty`]) and the scenario's friction coefficients.
use crate::friction::Friction;
use crate::plant::PlantError;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rmc_config::{DrawMode, Scenario, corner_coordinates};
use rmc_dynamics::Model;

/// The true parameters of one plant.
#[derive(Clone, Debug)]
pub struct TrueParameters {
    /// The model with the true Θ (payload included).
    pub model: Model,
    /// The unit coordinates of Θ in Ψ.
    pub u: Vec<f64>,
    /// The true friction.
    pub friction: Friction,
}

/// Draws Θ and the friction per `[plant.draw]`, seeded by `seed` (uniform mode).
pub fn draw_true_parameters(s: &Scenario, seed: u64) -> Result<TrueParameters, PlantError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let k = s.psi.dimension();
    let d = &s.plant().draw;
    // `f` ∈ [−1, 1]: where each friction coefficient sits in its relative range.
    let (u, f): (Vec<f64>, Option<f64>) = match d.mode {
        DrawMode::Uniform => ((0..k).map(|_| rng.random::<f64>()).collect(), None),
        DrawMode::Nominal => (vec![0.5; k], Some(0.0)),
        DrawMode::Corner => {
            let c = d.corner.as_deref().unwrap_or("upper");
            let u = corner_coordinates(c, k).ok_or_else(|| PlantError::BadCorner { corner: c.to_string() })?;
            (
                u,
                Some(if c == "lower" {
                    -1.0
                } else if c == "upper" {
                    1.0
                } else {
                    0.0
                }),
            )
        }
        DrawMode::Explicit => (d.u.clone().unwrap_or_default(), Some(0.0)),
    };
    let model = s.psi.at(&s.model, &u)?;
    let mut factor = |range: f64| -> f64 {
        let x = match f {
            Some(x) => x,
            None => rng.random_range(-1.0..=1.0),
        };
        1.0 + range * x
    };
    let friction = plant_friction(s, &model, &mut factor);
    Ok(TrueParameters { model, u, friction })
}

/// The friction of a plant with the true `model`: the model's joint damping and frictionloss
/// (drawn with the rest of Ψ, its joint block of u) and the scenario's viscous, Coulomb and Gaz
/// levels, each coefficient scaled by `factor(range)` (called once per coefficient, in that
/// order: independent draws per joint where `factor` draws).
pub fn plant_friction(s: &Scenario, model: &Model, factor: &mut impl FnMut(f64) -> f64) -> Friction {
    let mut friction = Friction::none(model.dof());
    friction.damping = model.damping();
    friction.frictionloss = model.frictionloss();
    friction.smoothing = s.friction_smoothing;
    if let Some((b, r)) = &s.viscous {
        friction.viscous = b.iter().map(|x| x * factor(*r)).collect();
    }
    if let Some((c, r, _)) = &s.coulomb {
        friction.coulomb = c.iter().map(|x| x * factor(*r)).collect();
    }
    if let Some(([p1, p2, p3], r)) = &s.gaz {
        friction.set_gaz([p1.iter().map(|x| x * factor(*r)).collect(), p2.clone(), p3.clone()]);
    }
    friction
}
