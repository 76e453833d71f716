//! `rmc-sim`'s command line: complete help, a default config that is itself valid, clear
//! errors. (Also makes `cargo test --workspace` build the `rmc-sim` binary that the
//! two-process tests in `tests/` drive.)
use std::process::Command;

fn sim(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_rmc-sim")).args(args).output().unwrap()
}

#[test]
fn help_lists_every_option() {
    let out = sim(&["--help"]);
    assert!(out.status.success());
    let h = String::from_utf8_lossy(&out.stdout);
    for opt in [
        "--config",
        "--mode",
        "--seed",
        "--duration",
        "--record",
        "--json",
        "--robot",
        "--drop-state",
        "--nan-state",
        "--delay-torque",
        "--freeze",
        "--print-default-config",
        "--wait",
        "--spin-us",
        "--wake-early-us",
        "--torque-at-arrival",
    ] {
        assert!(h.contains(opt), "--help lacks {opt}");
    }
}

#[test]
fn the_printed_default_config_is_a_valid_scenario() {
    let out = sim(&["--print-default-config"]);
    let text = String::from_utf8(out.stdout).unwrap();
    let s = rmc_config::Scenario::from_str(&text, "printed", std::path::Path::new(".")).unwrap();
    assert_eq!(s.robot(), "arm0");
}

#[test]
fn bad_arguments_are_clear_errors() {
    let out = sim(&["--mode", "warp"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("warp"));
    let out = sim(&["--delay-torque", "12"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("SEQ:VALUE"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = sim(&["--robot", "a/b"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--robot a/b"));
    let out = sim(&["--mode", "lockstep", "--torque-at-arrival"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--torque-at-arrival: real time only"));
}
