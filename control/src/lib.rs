//! Control laws for robot manipulators as pure functions of state → torque, the desired
//! trajectories they track, the paper's feedforward tables, and the certificate of
//! Theorem 1: an ultimate bound on the tracking error valid for every plant in the box Ψ.
//!
//! Nothing here knows of processes, clocks or shared memory.

pub mod certificate;
pub mod effort;
pub mod feedforward;
pub mod friction;
pub mod gains;
pub mod laws;
pub mod trajectory;

pub use feedforward::FeedforwardTable;
pub use gains::Gains;
pub use laws::{Adaptive, ComputedTorque, Controller, Errors, PaperLaw, PdGravity, Reference, SlotineLi};
pub use trajectory::{Desired, Trajectory, TrajectoryBounds, TrajectoryError};
