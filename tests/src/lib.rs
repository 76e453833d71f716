//! Helpers of the integration tests: find the workspace's binaries, run them with a time
//! limit, and give each test its own robot name so that tests can run in parallel.
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The path of a workspace binary in the same target folder as the running test. The test
/// command (`cargo test --workspace`) builds every package's binaries before running tests
/// (`rmc-sim` and `rmcd` have integration tests of their own, which makes cargo build them).
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: build the workspace binaries first (cargo build --workspace)",
        path.display()
    );
    path
}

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
