//! Subcommands of `rmcd`, one module each.
pub mod model;
pub mod parse;
