//! The library side of `rmcd`: turning a scenario into a controller and a certificate, and the
//! in-process Monte Carlo campaign. The binary's subcommands sit on top of it.
pub mod campaign;
pub mod serve;
pub mod setup;
