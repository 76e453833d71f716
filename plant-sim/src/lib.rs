//! The uncertain plant that `rmc-sim` plays: the true rigid-body dynamics
//! `M(q) q̈ + C(q, q̇) q̇ + G(q) + T_u = T`, with `T_u` = friction + a bounded disturbance, true
//! parameters Θ drawn from the declared box Ψ, actuator limits and a sensor model.
//!
//! [`Plant`] is usable in-process (the Monte Carlo campaign and the tests step it directly);
//! the `rmc-sim` binary wraps it with iceoryx2 ports and a clock.

pub mod disturbance;
pub mod draw;
pub mod friction;
pub mod plant;

pub use disturbance::Disturbance;
pub use draw::{TrueParameters, draw_true_parameters, plant_friction};
pub use friction::Friction;
pub use plant::{Plant, PlantError};
