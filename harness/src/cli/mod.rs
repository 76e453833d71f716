//! Subcommands of `rmc`, one module each.
pub mod campaign;
pub mod demo;
pub mod soak;
pub mod tune;
