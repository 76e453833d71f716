//! The unit file passes `systemd-analyze verify` (with ExecStart pointed at the built binary).
use std::process::Command;

#[test]
fn the_unit_file_verifies() {
    let unit = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/systemd/rmcd@.service")).unwrap();
    for key in ["Type=notify", "WatchdogSec=", "LimitMEMLOCK=", "LimitRTPRIO=", "RemoveIPC=no", "Restart=on-failure"] {
        assert!(unit.contains(key), "the unit lacks {key}");
    }
    let dir = std::env::temp_dir().join(format!("rmc-unit-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rmcd@arm0.service");
    std::fs::write(&path, unit.replace("/usr/local/bin/rmcd", env!("CARGO_BIN_EXE_rmcd"))).unwrap();
    let out = Command::new("systemd-analyze")
        .args(["verify", "--man=no"])
        .arg(&path)
        .output()
        .expect("systemd-analyze (Debian package systemd; .ci/run installs it) must be installed");
    let err = String::from_utf8_lossy(&out.stderr);
    // Only complaints about this unit count (the host's own units may be imperfect).
    let ours: Vec<&str> = err.lines().filter(|l| l.contains("rmcd@")).collect();
    assert!(out.status.success() && ours.is_empty(), "systemd-analyze verify: {err}");
    let _ = std::fs::remove_dir_all(dir);
}
