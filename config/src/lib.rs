//! The scenario file: one TOML document describing a robot, the true (uncertain) plant and —
//! in later sections — the controller, trajectory, timing and safety.
//!
//! [`Scenario::load`] parses with `deny_unknown_fields`, then validates against the robot
//! model; every error is one line naming the file, the line and column where toml knows them,
//! the key path and what was expected. Relative paths are relative to the scenario file.
//! `rmc-sim --print-default-config` prints [`DEFAULT_SCENARIO`], every key with a comment.

mod schema;
mod validate;

pub use schema::*;
pub use validate::{ConfigError, Scenario, corner_coordinates};

/// The default scenario, commented: what `rmc-sim --print-default-config` writes.
pub const DEFAULT_SCENARIO: &str = include_str!("../default-scenario.toml");
