//! Embeds `RMC_QUANTITIES_SOURCE`: a digest of the sources the model quantities are computed by
//! (this crate's, `rmc-enclosure`'s and `rmc-dynamics`'s), the workspace's `Cargo.lock` (the
//! dependencies' versions) and the compiler's version — part of the key under which a
//! `QuantityStore` keeps them, so that a cache never returns what other code computed. A source
//! directory that is missing fails the build rather than shrink the digest.
use std::path::{Path, PathBuf};

fn files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.flatten() {
        let p = e.path();
        if p.is_dir() {
            files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

fn main() {
    let root = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").unwrap());
    let mut all = Vec::new();
    for d in ["src", "../enclosure/src", "../dynamics/src"] {
        let dir = root.join(d);
        assert!(dir.is_dir(), "{}: the sources the quantities' digest covers are missing", dir.display());
        println!("cargo:rerun-if-changed={}", dir.display());
        files(&dir, &mut all);
    }
    all.sort();
    let lock = root.join("../Cargo.lock");
    println!("cargo:rerun-if-changed={}", lock.display());
    all.push(lock);
    // FNV-1a, 64 bits, over each file's path (relative) and contents.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    let mut eat = |b: &[u8]| {
        for x in b {
            h ^= *x as u64;
            h = h.wrapping_mul(0x0000_0100_0000_01B3);
        }
    };
    for p in &all {
        eat(p.strip_prefix(&root).unwrap_or(p).to_string_lossy().as_bytes());
        eat(&std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())));
    }
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let version = std::process::Command::new(rustc).arg("-V").output().map(|o| o.stdout).unwrap_or_default();
    eat(&version);
    println!("cargo:rustc-env=RMC_QUANTITIES_SOURCE={h:016x}");
}
