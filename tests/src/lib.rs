//! Helpers of the integration tests: find the workspace's binaries, run them with a time
//! limit, and give each test its own robot name so that tests can run in parallel.
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// The path of a workspace binary in the same target folder as the running test. The test
/// command (`cargo test --workspace`) builds every package's binaries before running tests.
pub fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().expect("current exe");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target/<profile>");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is missing: build the workspace binaries first (cargo build --workspace)",
        path.display()
    );
    let built = std::fs::metadata(&path).and_then(|m| m.modified()).expect("binary mtime");
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    if let Some(newer) = newest_source(&root).filter(|(t, _)| *t > built) {
        panic!(
            "{} is older than {}: run the tests with `cargo test --workspace` (which builds every binary) or `cargo build --workspace` first",
            path.display(),
            newer.1.display()
        );
    }
    path
}

/// The newest `.rs` or `Cargo.toml` of the workspace's crates (outside `target/` and `tests/`).
fn newest_source(root: &std::path::Path) -> Option<(std::time::SystemTime, PathBuf)> {
    let mut best: Option<(std::time::SystemTime, PathBuf)> = None;
    let mut stack = vec![root.to_path_buf()];
    while let Some(dir) = stack.pop() {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for e in entries.flatten() {
            let p = e.path();
            let name = e.file_name();
            let name = name.to_string_lossy();
            if p.is_dir() {
                if !matches!(name.as_ref(), "target" | "tests" | ".git" | "benches" | "out") && !name.starts_with('.') {
                    stack.push(p);
                }
            } else if (name.ends_with(".rs") || name == "Cargo.toml")
                && let Ok(t) = e.metadata().and_then(|m| m.modified())
                && best.as_ref().is_none_or(|(b, _)| t > *b)
            {
                best = Some((t, p));
            }
        }
    }
    best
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
