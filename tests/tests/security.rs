//! Nobody gets in where they do not belong: a robot's shared memory belongs to the user who
//! runs it; the plant enforces its own torque limits; rmcd refuses, as root, configuration that
//! other users can change.
use rmc_tests::{Guard, bin, json_of, unique_robot};
use std::os::unix::fs::PermissionsExt;
use std::process::Command;
use std::time::{Duration, SystemTime};

unsafe extern "C" {
    fn geteuid() -> u32;
}

fn is_root() -> bool {
    // SAFETY: geteuid has no preconditions.
    unsafe { geteuid() == 0 }
}

/// iceoryx2's shared-memory segments created since `since`.
fn fresh_segments(since: SystemTime) -> Vec<(std::path::PathBuf, u32)> {
    std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.filter_map(|e| e.ok())
                .filter(|e| e.file_name().to_string_lossy().starts_with("iox2_"))
                .filter_map(|e| {
                    let m = e.metadata().ok()?;
                    (m.modified().ok()? >= since).then(|| (e.path(), m.permissions().mode() & 0o777))
                })
                .collect()
        })
        .unwrap_or_default()
}

#[test]
fn another_user_can_neither_read_states_nor_publish_torques() {
    let since = SystemTime::now() - Duration::from_secs(1);
    let robot = unique_robot("perm");
    let plant = Guard::spawn(Command::new(bin("rmc-sim")).args([
        "--robot",
        &robot,
        "--json",
        "--quiet",
        "--connect-timeout",
        "4",
        "--duration",
        "1",
    ]));
    std::thread::sleep(Duration::from_millis(500));
    // Every segment of this robot's services is readable and writable by its owner only.
    let segs = fresh_segments(since);
    assert!(!segs.is_empty(), "the plant created shared memory");
    for (p, mode) in &segs {
        assert_eq!(mode & 0o077, 0, "{} is mode {mode:03o}: others could map it", p.display());
    }
    if is_root() {
        // A controller started as `nobody` (a copy of the binary it may execute) must fail to
        // open the robot's services: no state read, no torque published.
        let dir = std::env::temp_dir().join(format!("rmc-perm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        std::fs::set_permissions(&dir, std::fs::Permissions::from_mode(0o755)).unwrap();
        let ctl = dir.join("rmc-test-controller");
        std::fs::copy(bin("rmc-test-controller"), &ctl).unwrap();
        std::fs::set_permissions(&ctl, std::fs::Permissions::from_mode(0o755)).unwrap();
        let intruder = Guard::spawn(
            Command::new("setpriv")
                .args(["--reuid=65534", "--regid=65534", "--clear-groups", "--"])
                .arg(&ctl)
                .args(["--robot", &robot, "--idle-exit", "1", "--claim-timeout", "2"])
                .env("HOME", "/tmp"),
        )
        .wait(Duration::from_secs(30));
        let err = String::from_utf8_lossy(&intruder.stderr);
        assert!(!intruder.status.success(), "the intruder ran: {err}");
        let out = plant.wait(Duration::from_secs(30));
        assert_eq!(
            out.status.code(),
            Some(4),
            "no controller ever connected: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        eprintln!("nobody's controller: exit {:?}: {}", intruder.status.code(), err.lines().last().unwrap_or(""));
        let _ = std::fs::remove_dir_all(&dir);
    } else {
        let _ = plant.wait(Duration::from_secs(30));
        eprintln!("not root: checked the segment modes only; the other-user check needs root (CI runs as root)");
    }
}

#[test]
fn the_plant_enforces_its_torque_limits_whatever_it_receives() {
    let robot = unique_robot("limits");
    // A controller with an absurd gain: torques of 10⁶ N·m.
    let _c =
        Guard::spawn(Command::new(bin("rmc-test-controller")).args(["--robot", &robot, "--kp", "1e8", "--kd", "1e7"]));
    let s = json_of(
        &Guard::spawn(Command::new(bin("rmc-sim")).args([
            "--robot",
            &robot,
            "--json",
            "--quiet",
            "--mode",
            "lockstep",
            "--duration",
            "1",
            "--connect-timeout",
            "20",
        ]))
        .wait(Duration::from_secs(60)),
    );
    assert!(s["saturated_periods"].as_u64().unwrap() > 500, "the plant clipped the torques: {s}");
    assert_eq!(s["answered"], s["cycles"], "{s}");
}

#[test]
fn rmcd_refuses_as_root_a_scenario_others_can_write() {
    let dir = std::env::temp_dir().join(format!("rmc-insecure-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("scenario.toml");
    std::fs::write(&f, config_text()).unwrap();
    std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o666)).unwrap();
    let robot = unique_robot("insecure");
    let out = Guard::spawn(
        Command::new(bin("rmcd"))
            .args(["serve", "--robot", &robot, "--duration", "0.5", "--quiet", "--config"])
            .arg(&f),
    )
    .wait(Duration::from_secs(60));
    let err = String::from_utf8_lossy(&out.stderr);
    if is_root() {
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(
            err.contains("scenario.toml")
                && err.contains("writable by everyone")
                && err.contains("--allow-insecure-config"),
            "{err}"
        );
        let ok = Guard::spawn(
            Command::new(bin("rmcd"))
                .args([
                    "serve",
                    "--robot",
                    &robot,
                    "--duration",
                    "0.5",
                    "--quiet",
                    "--allow-insecure-config",
                    "--config",
                ])
                .arg(&f),
        )
        .wait(Duration::from_secs(60));
        let err = String::from_utf8_lossy(&ok.stderr);
        assert!(ok.status.success(), "{err}");
        assert!(err.contains("warning (--allow-insecure-config)"), "{err}");
        // Fixed permissions: accepted without the flag.
        std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o644)).unwrap();
        let ok = Guard::spawn(
            Command::new(bin("rmcd"))
                .args(["serve", "--robot", &robot, "--duration", "0.5", "--quiet", "--config"])
                .arg(&f),
        )
        .wait(Duration::from_secs(60));
        assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    } else {
        assert!(out.status.success(), "not root: the check does not apply: {err}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn config_text() -> String {
    std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/default-scenario.toml"))
        .unwrap()
}
