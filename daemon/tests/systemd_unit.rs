//! The unit file passes `systemd-analyze verify` (with ExecStart pointed at the built binary).
//!
//! A custom harness (`harness = false`): where `systemd-analyze` is not installed the check
//! cannot run, and this says so on its own line in the test output — `SKIPPED`, with the
//! package to install — instead of passing silently. (The keys of the unit are checked anyway.)
use std::path::PathBuf;
use std::process::{Command, ExitCode};

const NAME: &str = "the_unit_file_verifies";

fn systemd_analyze() -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/bin".into(), "/bin".into()])
        .map(|d| d.join("systemd-analyze"))
        .find(|p| p.is_file())
}

/// Ok(None): verified; Ok(Some(why)): could not run; Err: a failure.
fn check() -> Result<Option<String>, String> {
    let unit = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/systemd/rmcd@.service"))
        .map_err(|e| format!("systemd/rmcd@.service: {e}"))?;
    for key in ["Type=notify", "WatchdogSec=", "LimitMEMLOCK=", "LimitRTPRIO=", "RemoveIPC=no", "Restart=on-failure"] {
        if !unit.contains(key) {
            return Err(format!("the unit lacks {key}"));
        }
    }
    let Some(tool) = systemd_analyze() else {
        return Ok(Some("systemd-analyze not found (Debian package systemd: apt-get install systemd)".into()));
    };
    let dir = std::env::temp_dir().join(format!("rmc-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let path = dir.join("rmcd@arm0.service");
    std::fs::write(&path, unit.replace("/usr/local/bin/rmcd", env!("CARGO_BIN_EXE_rmcd")))
        .map_err(|e| e.to_string())?;
    let out = Command::new(tool).args(["verify", "--man=no"]).arg(&path).output().map_err(|e| e.to_string())?;
    let _ = std::fs::remove_dir_all(dir);
    let err = String::from_utf8_lossy(&out.stderr);
    // Only complaints about this unit count (the host's own units may be imperfect).
    let ours: Vec<&str> = err.lines().filter(|l| l.contains("rmcd@")).collect();
    if out.status.success() && ours.is_empty() { Ok(None) } else { Err(format!("systemd-analyze verify: {err}")) }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.iter().any(|a| a == "--list") {
        println!("{NAME}: test");
        return ExitCode::SUCCESS;
    }
    // A name filter (cargo test NAME) that does not match: nothing to run.
    if let Some(filter) = args.iter().find(|a| !a.starts_with('-'))
        && !NAME.contains(filter.as_str())
    {
        println!("\nrunning 0 tests\n\ntest result: ok. 0 passed; 0 failed; 0 ignored; 0 measured; 1 filtered out\n");
        return ExitCode::SUCCESS;
    }
    println!("\nrunning 1 test");
    match check() {
        Ok(None) => {
            println!("test {NAME} ... ok\n\ntest result: ok. 1 passed; 0 failed; 0 ignored; 0 measured\n");
            ExitCode::SUCCESS
        }
        Ok(Some(why)) => {
            println!("test {NAME} ... SKIPPED: {why}");
            println!("\ntest result: ok. 0 passed; 0 failed; 1 ignored (SKIPPED: {why}); 0 measured\n");
            eprintln!("warning: {NAME} could not run: {why}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            println!("test {NAME} ... FAILED\n\n{e}\n\ntest result: FAILED. 0 passed; 1 failed\n");
            ExitCode::FAILURE
        }
    }
}
