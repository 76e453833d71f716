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
        assert!(err.contains("belongs to user root (uid 0)") && err.contains("sudo -u root"), "told whose: {err}");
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
        assert!(err.contains("rmcd: warning: (--allow-insecure-config)"), "{err}");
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

/// `rmcd serve --config FILE` for half a second; its output.
fn serve_briefly(config: &std::path::Path, extra: &[&str]) -> std::process::Output {
    let robot = unique_robot("owner");
    Guard::spawn(
        Command::new(bin("rmcd"))
            .args(["serve", "--robot", &robot, "--duration", "0.5", "--quiet", "--priority", "0"])
            .args(extra)
            .arg("--config")
            .arg(config),
    )
    .wait(Duration::from_secs(60))
}

#[test]
fn rmcd_refuses_as_root_a_scenario_owned_by_another_user_or_in_an_open_folder() {
    use std::os::unix::fs::PermissionsExt;
    let base = std::env::temp_dir().join(format!("rmc-owner-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    // Owned by nobody (uid 65534), mode 0644: another user could rewrite it.
    let owned = base.join("owned");
    std::fs::create_dir_all(&owned).unwrap();
    let f = owned.join("scenario.toml");
    std::fs::write(&f, config_text()).unwrap();
    // A folder that everyone can write, without the sticky bit: anyone could replace the file.
    let open = base.join("open");
    std::fs::create_dir_all(&open).unwrap();
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o777)).unwrap();
    let g = open.join("scenario.toml");
    std::fs::write(&g, config_text()).unwrap();
    if !is_root() {
        // Not root: nobody's files are a risk to the robot beyond the user's own; the check does
        // not apply, and both run.
        assert!(serve_briefly(&g, &[]).status.success());
        return;
    }
    std::os::unix::fs::chown(&f, Some(65534), Some(65534)).unwrap();
    let out = serve_briefly(&f, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("scenario.toml: owned by another user (uid 65534)"), "{err}");
    let out = serve_briefly(&g, &[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("which everyone can write") && err.contains("no sticky bit"), "{err}");
    // With the sticky bit (as /tmp has), only the owner may replace the file: accepted.
    std::fs::set_permissions(&open, std::fs::Permissions::from_mode(0o1777)).unwrap();
    let out = serve_briefly(&g, &[]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // And --allow-insecure-config runs the owned one with a warning.
    let out = serve_briefly(&f, &["--allow-insecure-config"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && err.contains("rmcd: warning: (--allow-insecure-config)"), "{err}");
    let _ = std::fs::remove_dir_all(&base);
}
