//! Subcommands of `rmcd`, one module each.
pub mod bound;
pub mod campaign;
pub mod demo;
pub mod export;
pub mod model;
pub mod parse;
pub mod serve;
pub mod soak;
pub mod status;
pub mod tunnel;
