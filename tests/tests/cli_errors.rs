//! Every subcommand's wrong or missing values: exit code 2, a message naming the argument, no
//! panic, within a few seconds.
use rmc_tests::{Guard, bin};
use std::process::Command;
use std::time::Duration;

fn check(binary: &str, args: &[&str], want: &str) {
    let out = Guard::spawn(Command::new(bin(binary)).args(args)).wait(Duration::from_secs(30));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{binary} {args:?}: exit {:?}\n{err}", out.status);
    assert!(err.contains(want), "{binary} {args:?}: stderr lacks {want:?}:\n{err}");
    assert!(!err.contains("panicked"), "{binary} {args:?} panicked:\n{err}");
}

#[test]
fn wrong_or_missing_values_are_named() {
    let cases: &[(&str, &[&str], &str)] = &[
        ("rmcd", &[], "Usage"),
        ("rmcd", &["warp"], "unrecognized subcommand"),
        ("rmcd", &["model"], "--builtin"),
        ("rmcd", &["model", "--builtin", "r2d2", "--q", "0"], "r2d2"),
        ("rmcd", &["model", "--builtin", "kelly-2link", "--q", "0"], "2"),
        ("rmcd", &["model", "--builtin", "kelly-2link", "--q", "0,zz"], "zz"),
        ("rmcd", &["model", "--builtin", "kelly-2link", "--q", "0,nan"], "--q"),
        ("rmcd", &["model", "--urdf", "/no/such.urdf", "--q", "0"], "/no/such.urdf"),
        ("rmcd", &["model", "--builtin", "kelly-2link", "--q", "0,0", "--gravity", "1,2"], "--gravity"),
        ("rmcd", &["bound", "--config", "/no/such.toml"], "/no/such.toml"),
        ("rmc", &["campaign", "--plants", "-3"], "-3"),
        ("rmc", &["campaign", "--laws", "paper,nope"], "nope"),
        ("rmc", &["campaign", "--duration", "0"], "--duration"),
        ("rmcd", &["serve", "--wait", "sometimes"], "sometimes"),
        ("rmcd", &["serve", "--trigger", "never"], "never"),
        ("rmcd", &["serve", "--law", "magic"], "magic"),
        ("rmcd", &["serve", "--duration", "abc"], "abc"),
        ("rmcd", &["serve", "--robot", "bad name!"], "--robot"),
        ("rmcd", &["serve", "--priority", "300"], "300"),
        ("rmcd", &["status", "--timeout", "x"], "x"),
        ("rmcd", &["ctl", "explode"], "explode"),
        ("rmc", &["demo", "--compare", "paper,,"], "--compare"),
        ("rmc", &["demo", "--duration", "nan"], "--duration"),
        ("rmc", &["soak"], "--duration"),
        ("rmc", &["soak", "--duration", "-5"], "--duration"),
        ("rmc", &[], "Usage"),
        ("rmcd", &["demo", "--duration", "4"], "rmc demo"),
        ("rmcd", &["campaign"], "rmc campaign"),
        ("rmcd", &["soak", "--duration", "5"], "rmc soak"),
        ("rmc-sim", &["--mode", "warp"], "warp"),
        ("rmc-sim", &["--duration", "-1"], "--duration"),
        ("rmc-sim", &["--config", "/no/such.toml"], "/no/such.toml"),
        ("rmc-sim", &["--robot", "a/b"], "--robot"),
        ("rmc-sim", &["--delay-torque", "12"], "--delay-torque"),
        ("rmc-sim", &["--freeze", "x:y"], "--freeze"),
        ("rmc-sim", &["--seed", "-1"], "-1"),
    ];
    for (b, args, want) in cases {
        check(b, args, want);
    }
}
