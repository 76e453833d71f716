//! Helpers of the integration tests: find the workspace's binaries, run them with a time
//! limit, and give each test its own robot name so that tests can run in parallel.
pub use rmc_summary::{ServeSummary, SimSummary, SoakSummary};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The path of a workspace binary in the same target folder as the running test, built first.
///
/// `cargo test --workspace` builds every binary before running tests, but a run of a single test
/// binary (`cargo test -p rmc-tests --test reliability`) builds only what that binary needs, so the
/// `rmcd`, `rmc-sim`, `rmc` and helpers it starts could be stale. The first call in a test process
/// therefore runs `cargo test --workspace --no-run` (the same profile), once, so a stale binary is
/// never tested.
///
/// Why that command and not `cargo build --bins -p …`: `cargo test --workspace` resolves features
/// across the whole workspace with its dev-dependencies (`rand/os_rng`, `bitflags/std`, …), a
/// `cargo build` of a few packages without them, so the latter rebuilt iceoryx2 and everything
/// above it a second time (minutes in CI) after every `cargo test --workspace`. The same command
/// as the suite's own is a no-op (under a second) when it already ran; after a single-binary run
/// it builds the workspace's tests once.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>").to_path_buf();
    build_binaries_once(&dir);
    let path = dir.join(name);
    assert!(path.exists(), "{} is missing after building the workspace binaries", path.display());
    path
}

fn build_binaries_once(profile_dir: &std::path::Path) {
    static BUILT: std::sync::Once = std::sync::Once::new();
    BUILT.call_once(|| {
        let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
        let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml");
        let mut c = Command::new(cargo);
        c.args(["test", "--workspace", "--no-run", "--quiet"]).args(["--manifest-path", manifest]);
        if profile_dir.file_name().is_some_and(|p| p == "release") {
            c.arg("--release");
        }
        if let Some(target) = profile_dir.parent() {
            c.env("CARGO_TARGET_DIR", target);
        }
        let out = c.output().expect("run cargo build for the binaries under test");
        assert!(
            out.status.success(),
            "building the binaries under test failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
    });
}

/// The built-in default scenario (`config/default-scenario.toml`) with each `(from, to)` edit
/// applied, written to a file of its own for this test: tests on a loaded two-vCPU VM use it to
/// relax limits that are not what they test (e.g. the consecutive-miss fault). Panics when an
/// edit does not apply, so that a changed default cannot silently disable it.
pub fn scenario_with(tag: &str, edits: &[(&str, &str)]) -> PathBuf {
    let base = include_str!("../../config/default-scenario.toml");
    scenario_text_with(tag, base, edits)
}

/// Like [`scenario_with`] on any scenario text.
pub fn scenario_text_with(tag: &str, base: &str, edits: &[(&str, &str)]) -> PathBuf {
    let mut text = base.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "scenario edit for {tag}: {from:?} not found");
        text = text.replacen(from, to, 1);
    }
    let dir = std::env::temp_dir().join(format!("rmc-scenarios-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("scenario folder");
    let path = dir.join(format!("{tag}-{}.toml", COUNTER.fetch_add(1, Ordering::Relaxed)));
    std::fs::write(&path, text).expect("write scenario");
    path
}

/// The scenario edit that keeps a test about something else from tripping the
/// consecutive-deadline-miss fault when a loaded VM stalls the pair for tens of ms.
pub const NO_MISS_FAULT: (&str, &str) = ("max_consecutive_misses = 20", "max_consecutive_misses = 1000000");

static COUNTER: AtomicUsize = AtomicUsize::new(0);

/// A robot name unique to this test process and call.
pub fn unique_robot(tag: &str) -> String {
    format!("t{}-{}-{}", std::process::id(), tag, COUNTER.fetch_add(1, Ordering::Relaxed))
}

/// A child that is killed when dropped (so a failing test leaves no process behind).
#[derive(Debug)]
pub struct Guard(pub Option<Child>);

impl Guard {
    /// Spawns `cmd` with piped stdout and stderr.
    pub fn spawn(cmd: &mut Command) -> Guard {
        Guard(Some(cmd.stdout(Stdio::piped()).stderr(Stdio::piped()).spawn().expect("spawn")))
    }
    /// Waits up to `limit` for the child to exit and returns its output; kills it past the limit.
    pub fn wait(mut self, limit: Duration) -> Output {
        let mut child = self.0.take().expect("child");
        let start = Instant::now();
        while start.elapsed() < limit {
            if let Ok(Some(_)) = child.try_wait() {
                return child.wait_with_output().expect("output");
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        let _ = child.kill();
        let out = child.wait_with_output().expect("output");
        panic!(
            "process did not exit within {limit:?}\nstdout: {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    /// The process id.
    pub fn id(&self) -> u32 {
        self.0.as_ref().map(|c| c.id()).unwrap_or(0)
    }
    /// Sends a signal.
    pub fn signal(&self, sig: i32) {
        let pid = self.id() as i32;
        // SAFETY: plain kill(2) on our own child.
        unsafe { libc_kill(pid, sig) };
    }
}

unsafe extern "C" {
    #[link_name = "kill"]
    fn libc_kill(pid: i32, sig: i32) -> i32;
}

impl Drop for Guard {
    fn drop(&mut self) {
        if let Some(c) = &mut self.0 {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Parses the last line of stdout as JSON.
pub fn json_of(out: &Output) -> serde_json::Value {
    let text = String::from_utf8_lossy(&out.stdout);
    let line =
        text.lines().last().unwrap_or_else(|| panic!("no stdout; stderr: {}", String::from_utf8_lossy(&out.stderr)));
    serde_json::from_str(line)
        .unwrap_or_else(|e| panic!("{e}: {line}\nstderr: {}", String::from_utf8_lossy(&out.stderr)))
}

/// Plays systemd's side of `sd_notify`: a datagram socket whose path goes into `NOTIFY_SOCKET`.
#[derive(Debug)]
pub struct NotifySocket {
    sock: std::os::unix::net::UnixDatagram,
    /// The socket path.
    pub path: PathBuf,
}

impl NotifySocket {
    /// A fresh socket under the temp folder.
    pub fn new(tag: &str) -> NotifySocket {
        let path = std::env::temp_dir().join(format!(
            "rmc-notify-{}-{tag}-{}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_file(&path);
        let sock = std::os::unix::net::UnixDatagram::bind(&path).expect("bind notify socket");
        sock.set_read_timeout(Some(Duration::from_millis(100))).expect("timeout");
        NotifySocket { sock, path }
    }
    /// Every message that arrives within `limit`, with its arrival time since the call.
    pub fn collect(&self, limit: Duration) -> Vec<(Duration, String)> {
        let start = Instant::now();
        let mut out = Vec::new();
        let mut buf = [0u8; 4096];
        while start.elapsed() < limit {
            if let Ok(n) = self.sock.recv(&mut buf) {
                out.push((start.elapsed(), String::from_utf8_lossy(&buf[..n]).to_string()));
            }
        }
        out
    }
    /// Waits until a message contains `needle`; false after `limit`.
    pub fn wait_for(&self, needle: &str, limit: Duration) -> bool {
        let start = Instant::now();
        let mut buf = [0u8; 4096];
        while start.elapsed() < limit {
            if let Ok(n) = self.sock.recv(&mut buf)
                && String::from_utf8_lossy(&buf[..n]).contains(needle)
            {
                return true;
            }
        }
        false
    }
}

impl Drop for NotifySocket {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// `v` read as the summary type `T` (the one the writer fills), or a panic naming `what`.
pub fn typed<T: serde::de::DeserializeOwned>(v: &serde_json::Value, what: &str) -> T {
    serde_json::from_value(v.clone()).unwrap_or_else(|e| panic!("{what} does not read as its summary type: {e}\n{v}"))
}

/// Checks the daemon's answers against what the plant received, each counted on its own side:
/// every state `rmcd` answered (its `cycles`) reached `rmc-sim` in time (`answered`), late
/// (`late`, discarded) or as a second answer to a resent state (`out_of_order`), except at most
/// the answer to the last state, which may come after the plant has stopped listening. Both
/// summaries must read as their types ([`SimSummary`], [`ServeSummary`]). Returns the plant's
/// `(answered, late, misses, cycles)` for the caller's report.
pub fn assert_answers_agree(plant: &serde_json::Value, daemon: &serde_json::Value) -> (u64, u64, u64, u64) {
    let p: SimSummary = typed(plant, "the plant's summary");
    let d: ServeSummary = typed(daemon, "the daemon's summary");
    let (answered, late, ooo) = (p.answered, p.late, p.out_of_order);
    let served = d.cycles;
    let received = answered + late + ooo;
    assert!(
        received <= served && served <= received + 1,
        "the daemon answered {served} states; the plant received {answered} in time + {late} late + {ooo} repeated = {received}\nplant: {plant}\ndaemon: {daemon}"
    );
    assert!(answered <= p.cycles, "{plant}");
    assert_eq!(p.invalid, 0, "the plant never received a malformed command: {plant}");
    (answered, late, p.misses, p.cycles)
}

/// The status of `robot` from `rmcd status --json`, if a fresh one comes within 1 s.
pub fn status(robot: &str) -> Option<serde_json::Value> {
    let o = Command::new(bin("rmcd")).args(["status", "--robot", robot, "--json", "--timeout", "1"]).output().ok()?;
    serde_json::from_slice(&o.stdout).ok()
}

/// Polls the status of `robot` until the daemon with process id `pid` reports `state`
/// (`inactive`, `active`, `fault`); the time it took, or None after `limit`. Naming the daemon
/// matters: a daemon that was just killed leaves its last status readable for a while.
pub fn until_state(robot: &str, pid: u32, state: &str, limit: Duration) -> Option<Duration> {
    let t = Instant::now();
    while t.elapsed() < limit {
        if status(robot).is_some_and(|s| s["state"] == state && s["pid"] == pid) {
            return Some(t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}
