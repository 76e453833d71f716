//! A robot's shared memory held by one user, opened by another: the error names the owner and
//! says what to do (instead of iceoryx2's bare `InternalError`), both ways round (a user meets
//! root's services; root meets a user's).
//!
//! Needs root and `setpriv` (the other user is `nobody`, uid 65534, as in tests/tests/security.rs);
//! prints a SKIPPED line otherwise. Each side runs as a copy of this test binary in its own iceoryx2
//! domain (own root directory and prefix, from `config/iceoryx2.toml` in its working folder),
//! so that the host's `/tmp/iceoryx2` is never touched.
use std::io::{BufRead, BufReader, Write};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

/// The other user: `nobody`.
const OTHER_UID: u32 = 65534;
const ROLE: &str = "RMC_FOREIGN_ROLE";
const ROBOT: &str = "RMC_FOREIGN_ROBOT";

fn skipped(why: &str) {
    let _ = writeln!(std::io::stderr(), "test another_users_shared_memory_is_named ... SKIPPED: {why}");
}

/// The child's part: `hold` opens the robot's services and its state publisher, says `ready`
/// and keeps them until stdin closes; `open` opens them and prints the outcome.
fn child(role: &str) {
    let robot = std::env::var(ROBOT).unwrap();
    let r = rmc_ipc_types::ports::RobotServices::open(&format!("foreign-{role}-{}", std::process::id()), &robot);
    match role {
        "hold" => {
            let s = r.expect("the holder opens its own domain");
            let _p = s.state_publisher(Duration::from_secs(2)).expect("state publisher");
            println!("ready");
            let _ = std::io::stdin().lines().count();
        }
        _ => match r {
            Ok(_) => println!("\nOPENED"),
            Err(e @ rmc_ipc_types::ports::PortError::PermissionDenied { .. }) => println!("\nDENIED {e}"),
            Err(e) => println!("\nOTHER {e:?}"),
        },
    }
}

fn sh(cmd: &str) -> bool {
    Command::new("sh").args(["-c", cmd]).stdout(Stdio::null()).stderr(Stdio::null()).status().is_ok_and(|s| s.success())
}

/// A folder with this test binary and an iceoryx2 config of its own domain, open to all users.
fn domain(base: &Path, name: &str) -> PathBuf {
    let dir = base.join(name);
    std::fs::create_dir_all(dir.join("config")).unwrap();
    let cfg =
        format!("[global]\nroot-path = \"{}/iox/\"\nprefix = \"rmcf{}{name}_\"\n", dir.display(), std::process::id());
    std::fs::write(dir.join("config/iceoryx2.toml"), cfg).unwrap();
    std::fs::copy(std::env::current_exe().unwrap(), dir.join("t")).unwrap();
    assert!(sh(&format!("chmod -R a+rwX {} && chmod 755 {}/t", base.display(), dir.display())));
    dir
}

/// The command running this binary's test as `user` (None: this user) in `dir` with `role`.
fn as_user(user: Option<u32>, dir: &Path, role: &str, robot: &str) -> Command {
    let inner = format!(
        "cd {} && {ROLE}={role} {ROBOT}={robot} ./t --exact another_users_shared_memory_is_named --nocapture --test-threads 1",
        dir.display()
    );
    let mut c = match user {
        Some(uid) => {
            let mut c = Command::new("setpriv");
            c.args([&format!("--reuid={uid}"), &format!("--regid={uid}"), "--clear-groups", "--", "sh", "-c", &inner]);
            c
        }
        None => {
            let mut c = Command::new("sh");
            c.args(["-c", &inner]);
            c
        }
    };
    c.env("HOME", "/tmp");
    c.stdin(Stdio::piped()).stdout(Stdio::piped()).stderr(Stdio::null());
    c
}

/// Runs a holder as `holder` and an opener as `opener` in `dir`; the opener's outcome line.
fn meet(dir: &Path, holder: Option<u32>, opener: Option<u32>, robot: &str) -> String {
    let mut h = as_user(holder, dir, "hold", robot).spawn().unwrap();
    let mut out = BufReader::new(h.stdout.take().unwrap());
    let mut line = String::new();
    while out.read_line(&mut line).unwrap() > 0 && !line.contains("ready") {
        line.clear();
    }
    assert!(line.contains("ready"), "the holder did not start");
    let o = as_user(opener, dir, "open", robot).stdin(Stdio::null()).output().unwrap();
    drop(h.stdin.take());
    let _ = h.wait();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    text.lines()
        .find(|l| l.starts_with("DENIED") || l.starts_with("OPENED") || l.starts_with("OTHER"))
        .unwrap_or(&text)
        .to_string()
}

#[test]
fn another_users_shared_memory_is_named() {
    if let Ok(role) = std::env::var(ROLE) {
        return child(&role);
    }
    // SAFETY: plain query.
    if unsafe { libc::geteuid() } != 0 {
        return skipped("needs root (to run a second user)");
    }
    if !sh("command -v setpriv") {
        return skipped("setpriv is missing (util-linux)");
    }
    let other = rmc_ipc_types::access::user_name(OTHER_UID).unwrap_or_else(|| format!("#{OTHER_UID}"));
    let base = std::env::temp_dir().join(format!("rmc-foreign-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let _cleanup = Cleanup(base.clone());
    let robot = format!("foreign{}", std::process::id());

    // Root holds the robot: the other user is told whose memory it is.
    let d = domain(&base, "r");
    let line = meet(&d, None, Some(OTHER_UID), &robot);
    assert!(line.starts_with("DENIED"), "{line}");
    assert!(line.contains("belongs to user root (uid 0)") && line.contains("uid 65534"), "{line}");
    assert!(line.contains("iox/") && line.contains("sudo -u root"), "{line}");

    // The other user holds it: root could open it, but the user could not open what root
    // would create, so root is told too.
    let d = domain(&base, "u");
    let line = meet(&d, Some(OTHER_UID), None, &robot);
    assert!(line.starts_with("DENIED"), "{line}");
    assert!(line.contains("(uid 65534)") && line.contains(".service"), "{line}");
    assert!(line.contains(&format!("sudo -u {other}")) && line.contains("could not open"), "{line}");

    // One user on both sides: no complaint.
    let d = domain(&base, "s");
    assert_eq!(meet(&d, None, None, &robot), "OPENED");
}

/// Removes the test's folder and what its three domains leave in `/dev/shm` (iceoryx2 keeps a
/// 16-byte `global_mgmt` segment per prefix), also when an assertion failed. No process of
/// those domains is left by then.
struct Cleanup(PathBuf);

impl Drop for Cleanup {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
        let prefix = format!("rmcf{}", std::process::id());
        if let Ok(rd) = std::fs::read_dir("/dev/shm") {
            for e in rd.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.strip_prefix(&prefix).is_some_and(|r| r.starts_with(['r', 'u', 's'])) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
    }
}
