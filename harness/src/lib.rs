//! The harness around `rmcd` and `rmc-sim`: the two-process demo with its report, the in-process
//! Monte Carlo campaign and the soak. It links the simulator and the plots so that the daemon
//! (`rmcd`, the service) does not; the `rmc` binary offers them as `rmc demo|campaign|soak`.
// `json!` of the demo summary nests deeper than the default limit.
#![recursion_limit = "256"]

pub mod campaign;
pub mod demo;
pub mod integrator;
pub mod soak;
pub mod tune;
