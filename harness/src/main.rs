//! `rmc`: the harness around rmcd and rmc-sim (demo, campaign, soak, tune).
use clap::{Parser, Subcommand};
use std::process::ExitCode;

mod cli;

/// rmc — the demo, the Monte Carlo campaign and the soak of the robust motion-control daemon.
#[derive(Debug, Parser)]
#[command(name = "rmc", version, about, long_about = None, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plant and daemon as two processes over shared memory, in real time; a report with pictures.
    Demo(cli::demo::DemoArgs),
    /// The pair for a long time at the scenario's rate: every cycle accounted, memory at start and end.
    Soak(cli::soak::SoakArgs),
    /// Monte Carlo check of the certificate: many plants from Ψ, in-process, a table per law.
    Campaign(cli::campaign::CampaignArgs),
    /// Per-joint gains by measurement where no certificate holds: a search on plants from Ψ, not a proof.
    Tune(cli::tune::TuneArgs),
}

/// A check that ran and failed exits 1 with `why`; an error exits 2.
fn verdict(r: anyhow::Result<bool>, why: &str) -> ExitCode {
    match r {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => {
            eprintln!("rmc: {why}");
            ExitCode::from(1)
        }
        Err(e) => {
            eprintln!("rmc: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn main() -> ExitCode {
    match Cli::parse().command {
        Command::Soak(args) => {
            verdict(cli::soak::run(&args), "the soak lost cycles, faulted or grew in memory (see its account)")
        }
        Command::Demo(args) => {
            verdict(cli::demo::run(&args), "a run left the certified envelope or faulted (see the report)")
        }
        Command::Campaign(args) => verdict(cli::campaign::run(&args), "the tracking error left the certified envelope"),
        Command::Tune(args) => verdict(
            cli::tune::run(&args),
            "the tuned gains were not smooth with the margin on the search's plants, or chattered or saturated in the check",
        ),
    }
}
