//! Whose shared memory is it: telling "another user owns this robot's iceoryx2 files" from
//! other failures to open a port.
//!
//! iceoryx2 (built without its `dev_permissions` feature, as rmc is) creates its directories
//! (`/tmp/iceoryx2/`, `nodes/`, `services/`) as `rwxr-x---` and its files and shared-memory
//! segments (`/dev/shm/iox2_*`) as `rw-------`, for their owner. A process of another user
//! then fails with a bare `InternalError` (it cannot enter the directories) or
//! `InsufficientPermissions` (it cannot open a service's files); root can open everything but
//! creates files the owner's processes cannot open, so its ports never connect. This module
//! finds the files behind such a failure and names their owner.
use std::fmt;
use std::os::unix::fs::MetadataExt;
use std::path::{Path, PathBuf};

/// Who this process is, for file access: effective uid and all its groups.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Identity {
    /// Effective user id.
    pub uid: u32,
    /// Effective group id and the supplementary groups.
    pub gids: Vec<u32>,
}

impl Identity {
    /// The calling process (`geteuid`, `getegid`, `getgroups`).
    pub fn current() -> Identity {
        // SAFETY: plain queries; getgroups writes at most `buf.len()` ids into `buf`.
        unsafe {
            let mut gids = vec![libc::getegid()];
            let mut buf = [0 as libc::gid_t; 256];
            let n = libc::getgroups(buf.len() as libc::c_int, buf.as_mut_ptr());
            if n > 0 {
                gids.extend_from_slice(&buf[..n as usize]);
            }
            Identity { uid: libc::geteuid(), gids }
        }
    }
}

/// One file-system entry of iceoryx2: where, whose, which mode.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Entry {
    /// The path.
    pub path: PathBuf,
    /// Owner uid.
    pub uid: u32,
    /// Owner gid.
    pub gid: u32,
    /// Permission bits (`st_mode & 0o7777`).
    pub mode: u32,
    /// A directory (needs `rwx` to be used) rather than a file (needs `rw`).
    pub dir: bool,
}

impl Entry {
    /// The entry at `path` (`lstat`), if it exists and can be inspected.
    pub fn of(path: &Path) -> Option<Entry> {
        let m = std::fs::symlink_metadata(path).ok()?;
        Some(Entry { path: path.to_path_buf(), uid: m.uid(), gid: m.gid(), mode: m.mode() & 0o7777, dir: m.is_dir() })
    }

    /// `ls -l`-style mode, e.g. `drwxr-x---`.
    pub fn mode_text(&self) -> String {
        let mut s = String::with_capacity(10);
        s.push(if self.dir { 'd' } else { '-' });
        for shift in [6, 3, 0] {
            let bits = (self.mode >> shift) & 7;
            s.push(if bits & 4 != 0 { 'r' } else { '-' });
            s.push(if bits & 2 != 0 { 'w' } else { '-' });
            s.push(if bits & 1 != 0 { 'x' } else { '-' });
        }
        s
    }
}

/// Whether `who` may use `e` as iceoryx2 does: read and write a file; list, enter and create in
/// a directory (`rwx`). The owner class applies to the owner, the group class to members of
/// the group, the others class to everyone else (POSIX: the first class that matches decides);
/// root (uid 0) may use everything.
pub fn may_use(e: &Entry, who: &Identity) -> bool {
    if who.uid == 0 {
        return true;
    }
    let need = if e.dir { 0o7 } else { 0o6 };
    let class = if e.uid == who.uid {
        (e.mode >> 6) & 7
    } else if who.gids.contains(&e.gid) {
        (e.mode >> 3) & 7
    } else {
        e.mode & 7
    };
    class & need == need
}

/// Another user's iceoryx2 files that keep this process out (or, for root, that root's own
/// files would keep their owner out of).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ForeignOwner {
    /// The owner.
    pub uid: u32,
    /// The owner's name, when the user database knows it.
    pub user: Option<String>,
    /// This process's effective uid.
    pub me: u32,
    /// This process's user name, when known.
    pub me_user: Option<String>,
    /// Up to four of the files, with their mode (`/tmp/iceoryx2/ (drwxr-x---)`).
    pub files: Vec<String>,
    /// How many more there are.
    pub more: usize,
}

/// `name (uid N)` or `uid N`.
fn who_text(uid: u32, user: &Option<String>) -> String {
    match user {
        Some(u) => format!("user {u} (uid {uid})"),
        None => format!("uid {uid}"),
    }
}

impl fmt::Display for ForeignOwner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let owner = who_text(self.uid, &self.user);
        let me = who_text(self.me, &self.me_user);
        write!(f, "the robot's iceoryx2 shared memory belongs to {owner}, and this process runs as {me}: ")?;
        write!(f, "{}", self.files.join(", "))?;
        if self.more > 0 {
            write!(f, " and {} more", self.more)?;
        }
        if self.me == 0 {
            write!(
                f,
                ". Root may open them, but the owner's processes could not open the files root would create next to them, so the two sides would never connect"
            )?;
        }
        let name = self.user.clone().unwrap_or_else(|| format!("#{}", self.uid));
        let exe = std::env::args().next().map(PathBuf::from);
        let exe = exe.as_deref().and_then(Path::file_name).map_or("…".into(), |n| n.to_string_lossy().into_owned());
        write!(
            f,
            ". iceoryx2 creates its files for their owner only (a shared group does not help), so rmcd, rmc-sim \
             and every other process of a robot must run as one user: run this one as {name} \
             (`sudo -u {name} {exe} …`), or stop that user's rmc processes and start them all as the same user \
             (a service account such as `rmc`; under systemd, User= in rmcd's unit and in the plant's)"
        )
    }
}

/// The user name of `uid` (`getpwuid_r`), if the user database knows it.
pub fn user_name(uid: u32) -> Option<String> {
    let mut buf = vec![0 as libc::c_char; 4096];
    // SAFETY: all-zero bytes are a valid `passwd` (null pointers, zero ids).
    let mut pw: libc::passwd = unsafe { std::mem::zeroed() };
    let mut out: *mut libc::passwd = std::ptr::null_mut();
    // SAFETY: valid out-parameters; `buf` outlives the strings `pw` points into, read below.
    let rc = unsafe { libc::getpwuid_r(uid, &mut pw, buf.as_mut_ptr(), buf.len(), &mut out) };
    if rc != 0 || out.is_null() || pw.pw_name.is_null() {
        return None;
    }
    // SAFETY: getpwuid_r succeeded, so pw_name is a NUL-terminated string inside `buf`.
    let name = unsafe { std::ffi::CStr::from_ptr(pw.pw_name) };
    Some(name.to_string_lossy().into_owned())
}

/// Among `entries`, those that belong to another user than `who` and stand in the way: for an
/// ordinary user the ones it may not use ([`may_use`]); for root every file of another user
/// (root's own files next to them would be `rw-------` root's, out of that user's reach).
/// Grouped by owner, the owner with the most entries wins (the owner of the first entry on a
/// tie, the iceoryx2 root directory when it is listed first). `None`: nothing foreign.
pub fn foreign_owner(entries: &[Entry], who: &Identity) -> Option<ForeignOwner> {
    let blocking: Vec<&Entry> =
        entries.iter().filter(|e| e.uid != who.uid && (who.uid == 0 || !may_use(e, who))).collect();
    let first = blocking.first()?;
    let count = |uid: u32| blocking.iter().filter(|e| e.uid == uid).count();
    let uid = blocking.iter().map(|e| e.uid).fold(first.uid, |best, u| if count(u) > count(best) { u } else { best });
    let theirs: Vec<&&Entry> = blocking.iter().filter(|e| e.uid == uid).collect();
    let files = theirs.iter().take(4).map(|e| format!("{} ({})", e.path.display(), e.mode_text())).collect::<Vec<_>>();
    Some(ForeignOwner {
        uid,
        user: user_name(uid),
        me: who.uid,
        me_user: user_name(who.uid),
        more: theirs.len() - files.len(),
        files,
    })
}

/// The entries iceoryx2 keeps for this host under `root` (the root directory, its `nodes/` and
/// `services/` directories and what they hold, as far as they can be listed) and in `shm_dir`
/// (the shared-memory segments whose name starts with `prefix`), root directory first.
pub fn iceoryx_entries(root: &Path, shm_dir: &Path, prefix: &str) -> Vec<Entry> {
    let mut out: Vec<Entry> = Entry::of(root).into_iter().collect();
    for sub in ["services", "nodes"] {
        let dir = root.join(sub);
        out.extend(Entry::of(&dir));
        if let Ok(rd) = std::fs::read_dir(&dir) {
            out.extend(rd.flatten().filter_map(|d| Entry::of(&d.path())));
        }
    }
    if let Ok(rd) = std::fs::read_dir(shm_dir) {
        let mut shm: Vec<Entry> = rd
            .flatten()
            .filter(|d| d.file_name().to_string_lossy().starts_with(prefix))
            .filter_map(|d| Entry::of(&d.path()))
            .collect();
        shm.sort_by(|a, b| a.path.cmp(&b.path));
        out.extend(shm);
    }
    out
}

/// The iceoryx2 root directory and file prefix of this process's configuration.
pub fn iceoryx_root_and_prefix() -> (PathBuf, String) {
    let g = &iceoryx2::config::Config::global_config().global;
    (PathBuf::from(g.root_path().as_str()), g.prefix.as_str().to_string())
}

/// Whether another user's iceoryx2 files on this host explain a failure to open a port (see
/// [`foreign_owner`]), looking at the configured root directory and `/dev/shm`.
pub fn diagnose() -> Option<ForeignOwner> {
    let (root, prefix) = iceoryx_root_and_prefix();
    foreign_owner(&iceoryx_entries(&root, Path::new("/dev/shm"), &prefix), &Identity::current())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(path: &str, uid: u32, gid: u32, mode: u32, dir: bool) -> Entry {
        Entry { path: path.into(), uid, gid, mode, dir }
    }

    #[test]
    fn access_follows_the_first_matching_class() {
        let me = Identity { uid: 1001, gids: vec![1001, 50] };
        let root_dir = entry("/tmp/iceoryx2", 0, 0, 0o750, true);
        assert!(!may_use(&root_dir, &me), "others have no x");
        assert!(may_use(&root_dir, &Identity { uid: 0, gids: vec![0] }));
        assert!(!may_use(&entry("/tmp/iceoryx2", 0, 50, 0o750, true), &me), "group r-x lacks w");
        assert!(may_use(&entry("/tmp/iceoryx2", 0, 50, 0o770, true), &me));
        assert!(may_use(&entry("/dev/shm/iox2_x.global_mgmt", 0, 0, 0o666, false), &me));
        assert!(!may_use(&entry("/dev/shm/iox2_x.data", 0, 0, 0o600, false), &me));
        // The owner class decides for the owner, even if others have more.
        assert!(!may_use(&entry("/x", 1001, 1001, 0o066, false), &me));
        assert_eq!(root_dir.mode_text(), "drwxr-x---");
        assert_eq!(entry("/f", 0, 0, 0o600, false).mode_text(), "-rw-------");
    }

    #[test]
    fn the_owner_who_locks_this_user_out_is_named() {
        let me = Identity { uid: 1001, gids: vec![1001] };
        let entries = vec![
            entry("/tmp/iceoryx2/", 0, 0, 0o750, true),
            entry("/dev/shm/iox2_a.global_mgmt", 0, 0, 0o666, false),
            entry("/dev/shm/iox2_b.data", 0, 0, 0o600, false),
            entry("/dev/shm/iox2_c.data", 1001, 1001, 0o600, false),
        ];
        let f = foreign_owner(&entries, &me).expect("root's files lock uid 1001 out");
        assert_eq!(f.uid, 0);
        assert_eq!(f.files, ["/tmp/iceoryx2/ (drwxr-x---)", "/dev/shm/iox2_b.data (-rw-------)"]);
        assert_eq!(f.more, 0);
        let text = f.to_string();
        assert!(text.contains("belongs to user root (uid 0)") || text.contains("belongs to uid 0"), "{text}");
        assert!(text.contains("this process runs as") && text.contains("uid 1001"), "{text}");
        assert!(text.contains("sudo -u"), "{text}");
        // Only files this user may use, or its own: nothing to say.
        assert_eq!(foreign_owner(&entries[1..2], &me), None);
        assert_eq!(foreign_owner(&entries[3..], &me), None);
    }

    #[test]
    fn root_is_warned_about_another_users_domain() {
        let root = Identity { uid: 0, gids: vec![0] };
        let theirs = vec![
            entry("/tmp/iceoryx2/", 1001, 1001, 0o750, true),
            entry("/tmp/iceoryx2/services/iox2_s.service", 1001, 1001, 0o400, false),
            entry("/tmp/iceoryx2/services/iox2_t.service", 1001, 1001, 0o400, false),
            entry("/tmp/iceoryx2/services/iox2_u.service", 1001, 1001, 0o400, false),
            entry("/tmp/iceoryx2/services/iox2_v.service", 1001, 1001, 0o400, false),
            entry("/dev/shm/iox2_w.data", 0, 0, 0o600, false),
        ];
        let f = foreign_owner(&theirs, &root).unwrap();
        assert_eq!((f.uid, f.files.len(), f.more), (1001, 4, 1));
        assert!(f.to_string().contains("and 1 more"), "{f}");
        assert_eq!(foreign_owner(&theirs[5..], &root), None, "root's own files");
    }

    #[test]
    fn a_real_directory_is_inspected() {
        let dir = std::env::temp_dir().join(format!("rmc-access-{}", std::process::id()));
        let shm = dir.join("shm");
        std::fs::create_dir_all(dir.join("root/services")).unwrap();
        std::fs::create_dir_all(&shm).unwrap();
        std::fs::write(dir.join("root/services/iox2_s.service"), b"x").unwrap();
        std::fs::write(shm.join("iox2_a.data"), b"x").unwrap();
        std::fs::write(shm.join("other"), b"x").unwrap();
        let e = iceoryx_entries(&dir.join("root"), &shm, "iox2_");
        let names: Vec<String> = e.iter().map(|e| e.path.display().to_string()).collect();
        assert_eq!(names.len(), 4, "{names:?}");
        assert!(names[0].ends_with("/root") && names[3].ends_with("shm/iox2_a.data"), "{names:?}");
        let me = Identity::current();
        assert_eq!(foreign_owner(&e, &me), None, "all mine");
        let stranger = Identity { uid: me.uid.wrapping_add(4242), gids: vec![4242] };
        if me.uid != 0 || stranger.uid != 0 {
            let f = foreign_owner(&e, &stranger);
            // Files of mode 0644 and directories of 0755 lock a stranger out of writing.
            assert_eq!(f.map(|f| f.uid), Some(me.uid));
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
