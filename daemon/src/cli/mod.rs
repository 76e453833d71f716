//! Subcommands of `rmcd`, one module each.
pub mod bound;
pub mod export;
pub mod model;
pub mod moved;
pub mod parse;
pub mod serve;
pub mod status;
pub mod tunnel;
