//! `rmcd demo|campaign|soak`, now `rmc demo|campaign|soak` (package rmc-harness): hidden
//! subcommands that tell old scripts the new command and exit 2.
use clap::Args;

/// Whatever the old subcommand was given; it is not parsed.
#[derive(Debug, Args)]
pub struct MovedArgs {
    #[arg(trailing_var_arg = true, allow_hyphen_values = true, hide = true)]
    pub rest: Vec<String>,
}

/// The one-line message naming the new command: `rmc <sub> …`, of package rmc-harness.
pub fn message(sub: &str) -> String {
    format!(
        "`rmcd {sub}` moved to `rmc {sub} …` (package rmc-harness: cargo build --release -p rmcd -p rmc-plant-sim -p rmc-harness, then ./target/release/rmc {sub} …)"
    )
}
