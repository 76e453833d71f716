//! The library side of `rmcd`: turning a scenario into a controller and a certificate, and the
//! in-process Monte Carlo campaign, the real-time loop of `serve`, and the two-process `demo`. The
//! binary's subcommands sit on top of it.
// `json!` of the demo summary nests deeper than the default limit.
#![recursion_limit = "256"]

pub mod campaign;
pub mod demo;
pub mod log;
pub mod record;
pub mod serve;
pub mod setup;
pub mod soak;
