//! Finding the workspace's other programs: next to the running executable (the same target or
//! install folder), else on `PATH`.
use std::path::PathBuf;

/// The program `name` in the running executable's folder, else the first on `PATH`; `None`
/// when neither has it.
pub fn find_binary(name: &str) -> Option<PathBuf> {
    if let Ok(me) = std::env::current_exe()
        && let Some(dir) = me.parent()
    {
        let p = dir.join(name);
        if p.is_file() {
            return Some(p);
        }
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).map(|d| d.join(name)).find(|p| p.is_file())
}
