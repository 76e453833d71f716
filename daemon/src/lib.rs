//! The library side of `rmcd`: turning a scenario into a controller and a certificate, the
//! real-time loop of `serve` and its recording. The binary's subcommands sit on top of it; the
//! demo, the campaign and the soak live in the harness (`rmc-harness`, binary `rmc`).
// `json!` of the serve summary nests deeper than the default limit.
#![recursion_limit = "256"]

pub mod cache;
pub mod log;
pub mod record;
pub mod serve;
pub mod setup;
pub mod sibling;
