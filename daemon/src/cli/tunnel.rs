//! `rmcd tunnel`: the site's fleet view over iceoryx2's own Zenoh tunnel (`iox2 link tunnel
//! zenoh`, the `iox2-link-tunnel-zenoh` binary of the crate
//! `iceoryx2-integrations-zenoh-link-tunnel-cli` 0.10.0), started with rmc's allow list so that
//! only the status services (read-only) — and, with `--control`, the remote-control services —
//! cross hosts; state, command and the local control services never do.
//!
//! The tunnel is a process of its own (it runs Zenoh, and Zenoh an async runtime: never in
//! rmcd); this command replaces itself with it (exec), so that systemd supervises the tunnel
//! directly (`daemon/systemd/rmcd-tunnel.service`).
use anyhow::{Result, anyhow, bail};
use clap::Args;
use std::path::PathBuf;

/// The tunnel binary's name.
pub const TUNNEL_BIN: &str = "iox2-link-tunnel-zenoh";
/// How to install it.
pub const INSTALL: &str = "cargo install --locked iceoryx2-integrations-zenoh-link-tunnel-cli@0.10.0";

/// Arguments of `rmcd tunnel`.
#[derive(Debug, Args)]
pub struct TunnelArgs {
    /// Zenoh configuration (JSON5): mode, listen and connect endpoints, scouting; default:
    /// Zenoh's own (peer mode, multicast scouting on every interface).
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Also bridge rmc/*/remote-control, so that hosts may send lifecycle requests; each daemon
    /// still refuses them unless started with [service] remote_control = true.
    #[arg(long)]
    pub control: bool,
    /// Discovery and propagation period of the tunnel (ms).
    #[arg(long, default_value_t = 100, value_name = "MS")]
    pub poll: u64,
    /// The tunnel binary (default: iox2-link-tunnel-zenoh next to rmcd or on PATH).
    #[arg(long, value_name = "FILE")]
    pub bin: Option<PathBuf>,
    /// Print the command instead of running it.
    #[arg(long)]
    pub dry_run: bool,
}

/// The tunnel's arguments: rmc's allow list, the poll period, the Zenoh configuration.
pub fn tunnel_args(a: &TunnelArgs) -> Vec<String> {
    let mut v = vec!["--allow".to_string(), "rmc/*/status".to_string()];
    if a.control {
        v.extend(["--allow".to_string(), "rmc/*/remote-control".to_string()]);
    }
    v.extend(["--poll".to_string(), a.poll.to_string()]);
    if let Some(z) = &a.zenoh_config {
        v.extend(["--zenoh-config".to_string(), z.display().to_string()]);
    }
    v
}

/// Runs `rmcd tunnel`: execs the tunnel (returns only on an error).
pub fn run(a: &TunnelArgs) -> Result<()> {
    if a.poll == 0 {
        bail!("--poll: expected a period ≥ 1 ms, got 0");
    }
    if let Some(z) = &a.zenoh_config
        && !z.is_file()
    {
        bail!("--zenoh-config {}: no such file", z.display());
    }
    let bin = match &a.bin {
        Some(b) if b.is_file() => b.clone(),
        Some(b) => bail!("--bin {}: no such file", b.display()),
        None => rmcd::sibling::find_binary(TUNNEL_BIN)
            .ok_or_else(|| anyhow!("{TUNNEL_BIN} not found next to rmcd nor on PATH; install it: {INSTALL}"))?,
    };
    let args = tunnel_args(a);
    if a.dry_run {
        let quoted: Vec<String> =
            args.iter().map(|s| if s.contains('*') { format!("'{s}'") } else { s.clone() }).collect();
        println!("{} {}", bin.display(), quoted.join(" "));
        return Ok(());
    }
    rmcd::log_info!(
        "starting the tunnel: {} {} (status{} only)",
        bin.display(),
        args.join(" "),
        if a.control { " and remote-control" } else { "" }
    );
    use std::os::unix::process::CommandExt;
    let e = std::process::Command::new(&bin).args(&args).exec();
    Err(anyhow!("{}: cannot start it: {e}", bin.display()))
}
