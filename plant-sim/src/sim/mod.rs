//! The rmc-sim process: ports, clock, deadline policy, fault injection, reporting.
pub mod faults;
pub mod record;
pub mod runner;
pub mod stats;
