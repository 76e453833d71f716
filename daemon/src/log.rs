//! rmcd's log lines on stderr, journald-friendly: when stderr is the journal, every line
//! starts with its syslog priority, `<3>` error, `<4>` warning, `<5>` notice, `<6>` info
//! (sd-daemon(3)), so that `journalctl -p warning -u rmcd@arm0` shows the warnings and errors
//! only; on a terminal or in a file the lines stay plain (`rmcd: warning: …`).
//!
//! systemd tells a unit's process that its stderr is the journal by `JOURNAL_STREAM=<dev>:<inode>`
//! (systemd.exec(5)); a child that inherited the variable but writes elsewhere must not prefix,
//! so the variable counts only when it names the device and inode that fstat(2) of fd 2 finds.
//! Never on the control thread (it logs nothing).
use std::fmt;
use std::io::Write;
use std::sync::OnceLock;

/// A syslog priority (RFC 5424 severity).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Priority {
    /// `<3>`: the command failed.
    Err = 3,
    /// `<4>`: something was refused or degraded, the daemon goes on.
    Warning = 4,
    /// `<5>`: a normal but significant condition (a setting cut, a default taken).
    Notice = 5,
    /// `<6>`: progress and what the daemon is doing.
    Info = 6,
}

impl Priority {
    /// The word after `rmcd: ` on a terminal (empty for errors and info).
    fn word(self) -> &'static str {
        match self {
            Priority::Warning => "warning: ",
            Priority::Notice => "note: ",
            Priority::Err | Priority::Info => "",
        }
    }
}

/// Whether `journal_stream` (the value of `$JOURNAL_STREAM`, `<dev>:<inode>` in decimal) names
/// the file that descriptor `fd` is open on.
pub fn names_fd(journal_stream: &str, fd: i32) -> bool {
    let Some((dev, ino)) = journal_stream.trim().split_once(':') else { return false };
    let (Ok(dev), Ok(ino)) = (dev.parse::<u64>(), ino.parse::<u64>()) else { return false };
    // SAFETY: fstat fills the stat buffer we own; an invalid fd only makes it fail.
    let mut st: libc::stat = unsafe { std::mem::zeroed() };
    if unsafe { libc::fstat(fd, &mut st) } != 0 {
        return false;
    }
    st.st_dev as u64 == dev && st.st_ino as u64 == ino
}

/// Whether stderr is the journal (decided once per process).
pub fn stderr_is_journal() -> bool {
    static JOURNAL: OnceLock<bool> = OnceLock::new();
    *JOURNAL.get_or_init(|| std::env::var("JOURNAL_STREAM").is_ok_and(|v| names_fd(&v, 2)))
}

/// The text of one message: each line `rmcd: <word><line>`, prefixed with `<N>` when `journal`
/// (journald takes each line as an entry of its own, so each carries the priority).
pub fn format(p: Priority, msg: &str, journal: bool) -> String {
    let mut out = String::with_capacity(msg.len() + 24);
    for (i, line) in msg.split('\n').enumerate() {
        if journal {
            out += &format!("<{}>", p as u8);
        }
        // Continuation lines keep their own indentation.
        if i == 0 {
            out += "rmcd: ";
            out += p.word();
        }
        out += line;
        out.push('\n');
    }
    out
}

/// Writes one message to stderr in a single write (lines of concurrent threads do not mix).
pub fn emit(p: Priority, args: fmt::Arguments) {
    let text = format(p, &args.to_string(), stderr_is_journal());
    let _ = std::io::stderr().lock().write_all(text.as_bytes());
}

/// An error (`<3>`): what failed, and why.
#[macro_export]
macro_rules! log_error {
    ($($a:tt)*) => { $crate::log::emit($crate::log::Priority::Err, format_args!($($a)*)) };
}

/// A warning (`<4>`).
#[macro_export]
macro_rules! log_warn {
    ($($a:tt)*) => { $crate::log::emit($crate::log::Priority::Warning, format_args!($($a)*)) };
}

/// A notice (`<5>`).
#[macro_export]
macro_rules! log_notice {
    ($($a:tt)*) => { $crate::log::emit($crate::log::Priority::Notice, format_args!($($a)*)) };
}

/// Information (`<6>`).
#[macro_export]
macro_rules! log_info {
    ($($a:tt)*) => { $crate::log::emit($crate::log::Priority::Info, format_args!($($a)*)) };
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::os::unix::fs::MetadataExt;

    #[test]
    fn lines_carry_their_priority_only_in_the_journal() {
        assert_eq!(format(Priority::Err, "no scenario", false), "rmcd: no scenario\n");
        assert_eq!(format(Priority::Warning, "SCHED_FIFO refused", true), "<4>rmcd: warning: SCHED_FIFO refused\n");
        assert_eq!(format(Priority::Notice, "cut", true), "<5>rmcd: note: cut\n");
        assert_eq!(format(Priority::Info, "a\n  b", true), "<6>rmcd: a\n<6>  b\n");
        assert_eq!(format(Priority::Err, "a\n  b", false), "rmcd: a\n  b\n");
    }

    #[test]
    fn journal_stream_must_name_the_descriptor() {
        let path = std::env::temp_dir().join(format!("rmcd-log-{}", std::process::id()));
        let f = std::fs::File::create(&path).unwrap();
        let m = f.metadata().unwrap();
        use std::os::fd::AsRawFd;
        let fd = f.as_raw_fd();
        assert!(names_fd(&format!("{}:{}", m.dev(), m.ino()), fd));
        assert!(names_fd(&format!("{}:{}\n", m.dev(), m.ino()), fd));
        assert!(!names_fd(&format!("{}:{}", m.dev(), m.ino() + 1), fd), "another inode");
        assert!(!names_fd(&format!("{}:{}", m.dev() + 1, m.ino()), fd), "another device");
        assert!(!names_fd("", fd) && !names_fd("8:x", fd) && !names_fd("12345", fd));
        assert!(!names_fd(&format!("{}:{}", m.dev(), m.ino()), -1), "a closed descriptor");
        let _ = std::fs::remove_file(&path);
    }
}
