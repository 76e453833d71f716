//! `rmcd`: the robust motion-control daemon and its tools.
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// Counts allocations per thread (one add each), so that `serve` can report the control
/// thread's allocations per cycle.
#[global_allocator]
static ALLOC: rmc_rt::alloc::CountingAlloc = rmc_rt::alloc::CountingAlloc;

/// rmc — robust motion control of manipulators with nonadaptive model-based compensation.
#[derive(Debug, Parser)]
#[command(name = "rmcd", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Inspect a robot model: joints, M(q), C(q, q̇), G(q), inverse and forward dynamics.
    Model(cli::model::ModelArgs),
    /// The certificate of Theorem 1: ρ, c, d, γ, ε, the ultimate bounds, verdict, gain suggestion.
    Bound(cli::bound::BoundArgs),
    /// Run the real-time control daemon for one robot.
    Serve(cli::serve::ServeArgs),
    /// Print the status of a running daemon, or of every daemon this host can see (--all).
    Status(cli::status::StatusArgs),
    /// Change a running daemon's state: activate, deactivate, reset.
    Ctl(cli::status::CtlArgs),
    /// A recording (cycles.mcap, truth.mcap) as CSV for spreadsheets.
    Export(cli::export::ExportArgs),
    /// The fleet view across hosts: iceoryx2's Zenoh tunnel, bridging the robots' status (read-only).
    Tunnel(cli::tunnel::TunnelArgs),
    /// Moved to `rmc demo` (package rmc-harness).
    #[command(hide = true)]
    Demo(cli::moved::MovedArgs),
    /// Moved to `rmc soak` (package rmc-harness).
    #[command(hide = true)]
    Soak(cli::moved::MovedArgs),
    /// Moved to `rmc campaign` (package rmc-harness).
    #[command(hide = true)]
    Campaign(cli::moved::MovedArgs),
}

/// A check that ran and failed exits 1 with `why`; an error goes on to the usual exit 2.
fn verdict(r: anyhow::Result<bool>, why: &str) -> Option<ExitCode> {
    match r {
        Ok(true) => None,
        Ok(false) => {
            rmcd::log_error!("{why}");
            Some(ExitCode::from(1))
        }
        Err(e) => {
            rmcd::log_error!("{e:#}");
            Some(ExitCode::from(2))
        }
    }
}

/// An old subcommand of the harness: the new command, exit 2.
fn moved(sub: &str) -> ExitCode {
    rmcd::log_error!("{}", cli::moved::message(sub));
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Model(args) => cli::model::run(&args),
        Command::Bound(args) => cli::bound::run(&args),
        Command::Status(args) => {
            match verdict(cli::status::run_status(&args), "a robot's daemon is gone or in fault, or there is none") {
                Some(code) => return code,
                None => Ok(()),
            }
        }
        Command::Export(args) => cli::export::run(&args),
        Command::Tunnel(args) => cli::tunnel::run(&args),
        Command::Ctl(args) => match verdict(cli::status::run_ctl(&args), "the request does not apply") {
            Some(code) => return code,
            None => Ok(()),
        },
        Command::Serve(args) => match cli::serve::run(&args) {
            Ok(0) => Ok(()),
            Ok(code) => return ExitCode::from(code),
            Err(e) => Err(e),
        },
        Command::Demo(_) => return moved("demo"),
        Command::Soak(_) => return moved("soak"),
        Command::Campaign(_) => return moved("campaign"),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            rmcd::log_error!("{e:#}");
            ExitCode::from(2)
        }
    }
}
