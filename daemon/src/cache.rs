//! The on-disk cache of model quantities: the sampled-data certificate's tube quantities
//! ([`TubeQuantities`], one entry per tube radius, hold and segment) and Theorem 1's model
//! bounds ([`ModelBounds`]). They take seconds on a 7-joint arm and depend only on the model,
//! Ψ, the trajectory and the loop's timing — not on the gains — so `rmcd bound` after an edit
//! of the gains, and `rmcd serve` after a restart, read them instead of computing them again.
//!
//! - **Where**: `$RMC_CACHE_DIR`, else systemd's `$CACHE_DIRECTORY` (`CacheDirectory=rmc`),
//!   else `$XDG_CACHE_HOME/rmc`, else `$HOME/.cache/rmc`. `RMC_CACHE=off` (or `rmcd bound
//!   --no-cache`) turns it off.
//! - **Keys** digest every input, the version of the formulas and the sources that compute them
//!   ([`quantities::store_key`], [`paper_key`]): an entry is exactly what the computation
//!   returned for those inputs.
//! - **Entries** are text with every float as its 64 bits in hex, so a read returns the same
//!   bits (infinities included), and end with a digest of what precedes it. A damaged,
//!   truncated or foreign entry is a miss (and is recomputed and rewritten), never an error; an
//!   entry is written to a temporary file of its own (exclusive, synced) and renamed, so a
//!   reader never sees half of one.
//! - **Trust**: the directory is created `0700`; a directory or entry owned by another user, or
//!   writable by the group or others, is neither read nor written (a planted entry would make a
//!   certificate unsound).
//! - **Not kept**: tube quantities whose refinement a wall-time budget ended (they depend on the
//!   machine's load; the cell budget is reproducible). Theorem 1's search always stops at its
//!   wall-time budget on a 7-joint arm: its bounds are kept, and the report says they were read.
use nalgebra::DMatrix;
use rmc_control::certificate::ModelBounds;
use rmc_control::certificate::quantities::{self, QuantityStore};
use rmc_control::certificate::refine::Refinement;
use rmc_control::certificate::tube::TubeQuantities;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

static DISABLED: AtomicBool = AtomicBool::new(false);

/// Turns the cache off for this process (`--no-cache`).
pub fn disable() {
    DISABLED.store(true, Ordering::Relaxed);
}

/// The cache directory the environment names, or `None` when the cache is off or no directory
/// is named.
pub fn dir() -> Option<PathBuf> {
    if DISABLED.load(Ordering::Relaxed) {
        return None;
    }
    let var = |k: &str| std::env::var_os(k).filter(|v| !v.is_empty()).map(PathBuf::from);
    if std::env::var("RMC_CACHE").is_ok_and(|v| matches!(v.to_ascii_lowercase().as_str(), "off" | "0" | "no" | "false"))
    {
        return None;
    }
    var("RMC_CACHE_DIR")
        .or_else(|| var("CACHE_DIRECTORY").map(|d| d.join("quantities")))
        .or_else(|| var("XDG_CACHE_HOME").map(|d| d.join("rmc")))
        .or_else(|| var("HOME").map(|d| d.join(".cache").join("rmc")))
}

/// The store for [`quantities::TubeSetup::store`]: on disk when [`dir`] names a directory.
pub fn store() -> Option<Arc<dyn QuantityStore>> {
    dir().map(|d| Arc::new(DiskCache { dir: d }) as Arc<dyn QuantityStore>)
}

/// The cache in a directory.
#[derive(Debug, Clone)]
pub struct DiskCache {
    /// The directory (created on the first write).
    pub dir: PathBuf,
}

/// The most entries the cache keeps ([`DiskCache::prune`]).
pub const MAX_ENTRIES: usize = 512;

const TUBE_HEADER: &str = "rmc tube quantities";
const PAPER_HEADER: &str = "rmc theorem-1 model bounds";

impl DiskCache {
    fn path(&self, kind: &str, key: &str) -> PathBuf {
        self.dir.join(format!("{kind}-{key}.txt"))
    }

    /// Writes `text` under `path` through a temporary file and a rename (best effort), then
    /// [`DiskCache::prune`]s.
    fn write(&self, path: &Path, text: &str) {
        use std::io::Write;
        use std::os::unix::fs::DirBuilderExt;
        if !self.dir.is_dir() && std::fs::DirBuilder::new().recursive(true).mode(0o700).create(&self.dir).is_err() {
            return;
        }
        if !trusted(&self.dir, true) {
            return;
        }
        // A name no other writer uses (process, thread, time), created exclusively.
        static SEQ: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos());
        let tmp =
            path.with_extension(format!("tmp.{}.{}.{nanos}", std::process::id(), SEQ.fetch_add(1, Ordering::Relaxed)));
        let body = format!("{text}digest {}\n", quantities::fnv128(text.as_bytes()));
        let written = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .and_then(|mut f| f.write_all(body.as_bytes()).and_then(|_| f.sync_all()));
        if written.is_err() || std::fs::rename(&tmp, path).is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        self.prune(MAX_ENTRIES);
    }

    /// The entry at `path`, when it is whole (its digest line matches what precedes it) and
    /// [`trusted`].
    fn read(&self, path: &Path) -> Option<String> {
        if !trusted(&self.dir, true) || !trusted(path, false) {
            return None;
        }
        let text = std::fs::read_to_string(path).ok()?;
        let body_end = text.strip_suffix('\n')?.rfind('\n')? + 1;
        let (body, last) = text.split_at(body_end);
        (last == format!("digest {}\n", quantities::fnv128(body.as_bytes()))).then(|| body.to_string())
    }

    /// Keeps the `max` most recently written entries (`tube-*`, `theorem1-*`) and removes the
    /// rest, oldest first: the cache never grows past `max` entries (about 17 KB each for 7
    /// joints). Other files in the directory are left alone.
    pub fn prune(&self, max: usize) {
        let Ok(rd) = std::fs::read_dir(&self.dir) else { return };
        let rd: Vec<std::fs::DirEntry> = rd.flatten().collect();
        // Temporaries a writer that died left behind, an hour on.
        for e in &rd {
            let name = e.file_name().to_string_lossy().into_owned();
            let old = e.metadata().ok().and_then(|m| m.modified().ok()).and_then(|t| t.elapsed().ok());
            if name.contains(".tmp.") && old.is_some_and(|d| d.as_secs() > 3600) {
                let _ = std::fs::remove_file(e.path());
            }
        }
        let mut entries: Vec<(std::time::SystemTime, PathBuf)> = rd
            .iter()
            .filter(|e| {
                let name = e.file_name().to_string_lossy().into_owned();
                (name.starts_with("tube-") || name.starts_with("theorem1-")) && name.ends_with(".txt")
            })
            .filter_map(|e| Some((e.metadata().ok()?.modified().ok()?, e.path())))
            .collect();
        if entries.len() <= max {
            return;
        }
        entries.sort();
        for (_, p) in &entries[..entries.len() - max] {
            let _ = std::fs::remove_file(p);
        }
    }

    /// Theorem 1's model bounds kept under `key`.
    pub fn load_paper(&self, key: &str) -> Option<ModelBounds> {
        let path = self.path("theorem1", key);
        let text = self.read(&path)?;
        let mut r = Reader::new(&text, PAPER_HEADER, key)?;
        let b = ModelBounds {
            rho11: r.f("rho11")?,
            rho12: r.f("rho12")?,
            rho13: r.f("rho13")?,
            rho14: r.f("rho14")?,
            sigma_max: r.f("sigma_max")?,
            sigma_min: r.f("sigma_min")?,
            guaranteed: r.b("guaranteed")?,
            method: format!(
                "{}; read from the cache {} (computed by an earlier run: its times are that run's)",
                r.s("method")?,
                path.display()
            ),
        };
        r.end()?;
        Some(b)
    }

    /// Keeps Theorem 1's model bounds under `key`.
    pub fn save_paper(&self, key: &str, b: &ModelBounds) {
        let mut w = Writer::new(PAPER_HEADER, key);
        w.f("rho11", b.rho11);
        w.f("rho12", b.rho12);
        w.f("rho13", b.rho13);
        w.f("rho14", b.rho14);
        w.f("sigma_max", b.sigma_max);
        w.f("sigma_min", b.sigma_min);
        w.b("guaranteed", b.guaranteed);
        w.s("method", &b.method);
        self.write(&self.path("theorem1", key), &w.finish());
    }
}

impl QuantityStore for DiskCache {
    fn load(&self, key: &str) -> Option<TubeQuantities> {
        let path = self.path("tube", key);
        let text = self.read(&path)?;
        let mut r = Reader::new(&text, TUBE_HEADER, key)?;
        let n = r.u("n")?;
        let q = TubeQuantities {
            n,
            r: r.v("r", n)?,
            p_id: r.v("p_id", n)?,
            l_id: r.m("l_id", n, n)?,
            l_id_diag: r.pairs("l_id_diag", n)?,
            d_m: r.m("d_m", n, n)?,
            d_c: r.m("d_c", n, n)?,
            b_c: r.m("b_c", n, n)?,
            c_k: (0..n).map(|_| r.m("c_k", n, n)).collect::<Option<_>>()?,
            m_bar: r.m("m_bar", n, n)?,
            m_inv: r.m("m_inv", n, n)?,
            m_inv_psd: r.m("m_inv_psd", n, n)?,
            sigma_min: r.f("sigma_min")?,
            g_bar: r.v("g_bar", n)?,
            phi_bar: r.v("phi_bar", n)?,
            m0_bar: r.m("m0_bar", n, n)?,
            c0_bar: r.m("c0_bar", n, n)?,
            omega_phi: r.v("omega_phi", n)?,
            omega_m: r.m("omega_m", n, n)?,
            omega_c: r.m("omega_c", n, n)?,
            qd_bar: r.v("qd_bar", n)?,
            qdd_bar: r.v("qdd_bar", n)?,
            q_range: r.pairs("q_range", n)?,
            h: r.f("h")?,
            guaranteed: r.b("guaranteed")?,
            method: format!(
                "{}; read from the cache {} (computed by an earlier run: its times are that run's)",
                r.s("method")?,
                path.display()
            ),
            refined: {
                let k = r.u("refined")?;
                (0..k)
                    .map(|_| {
                        let name = refinement_name(&r.s("name")?)?;
                        let x = Refinement {
                            converged: r.b("converged")?,
                            ratio: r.f("ratio")?,
                            cells: r.u("cells")?,
                            elapsed_s: r.f("elapsed_s")?,
                            by_cells: r.b("by_cells")?,
                        };
                        Some((name, x))
                    })
                    .collect::<Option<_>>()?
            },
        };
        r.end()?;
        Some(q)
    }

    fn save(&self, key: &str, q: &TubeQuantities) {
        // A refinement a wall-time budget ended depends on the machine's load: not kept.
        if q.refined.iter().any(|(_, x)| !x.converged && !x.by_cells) {
            return;
        }
        let mut w = Writer::new(TUBE_HEADER, key);
        Self::save_into(&mut w, q);
        self.write(&self.path("tube", key), &w.finish());
    }
}

impl DiskCache {
    /// The fields of `q`, in the order [`QuantityStore::load`] reads them.
    fn save_into(w: &mut Writer, q: &TubeQuantities) {
        w.u("n", q.n);
        w.v("r", &q.r);
        w.v("p_id", &q.p_id);
        w.m("l_id", &q.l_id);
        w.pairs("l_id_diag", &q.l_id_diag);
        w.m("d_m", &q.d_m);
        w.m("d_c", &q.d_c);
        w.m("b_c", &q.b_c);
        for c in &q.c_k {
            w.m("c_k", c);
        }
        w.m("m_bar", &q.m_bar);
        w.m("m_inv", &q.m_inv);
        w.m("m_inv_psd", &q.m_inv_psd);
        w.f("sigma_min", q.sigma_min);
        w.v("g_bar", &q.g_bar);
        w.v("phi_bar", &q.phi_bar);
        w.m("m0_bar", &q.m0_bar);
        w.m("c0_bar", &q.c0_bar);
        w.v("omega_phi", &q.omega_phi);
        w.m("omega_m", &q.omega_m);
        w.m("omega_c", &q.omega_c);
        w.v("qd_bar", &q.qd_bar);
        w.v("qdd_bar", &q.qdd_bar);
        w.pairs("q_range", &q.q_range);
        w.f("h", q.h);
        w.b("guaranteed", q.guaranteed);
        w.s("method", &q.method);
        w.u("refined", q.refined.len());
        for (name, x) in &q.refined {
            w.s("name", name);
            w.b("converged", x.converged);
            w.f("ratio", x.ratio);
            w.u("cells", x.cells);
            w.f("elapsed_s", x.elapsed_s);
            w.b("by_cells", x.by_cells);
        }
    }
}

/// Whether `path` may be trusted with proof ingredients: owned by this user (or root) and not
/// writable by the group or others — so that nobody else can plant an entry (a forged bound
/// would make a certificate unsound). A directory must be one; a file must be a regular file.
fn trusted(path: &Path, dir: bool) -> bool {
    use std::os::unix::fs::MetadataExt;
    let Ok(m) = std::fs::symlink_metadata(path) else { return false };
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    let kind = if dir { m.is_dir() } else { m.is_file() };
    kind && (m.uid() == me || m.uid() == 0) && m.mode() & 0o022 == 0
}

/// The names the quantities give their refinements (`TubeQuantities::refined`), as the static
/// strings the type holds; another name is a foreign entry.
fn refinement_name(s: &str) -> Option<&'static str> {
    ["l_id"].into_iter().find(|n| *n == s)
}

/// The key of Theorem 1's model bounds: a digest of their inputs, as [`quantities::store_key`]
/// for the tube's.
pub fn paper_key(inputs: &str) -> String {
    quantities::fnv128(
        format!(
            "theorem1-bounds v{} {} {} | {inputs}",
            quantities::QUANTITIES_VERSION,
            env!("CARGO_PKG_VERSION"),
            quantities::SOURCE_DIGEST
        )
        .as_bytes(),
    )
}

/// One `name value…` line per field; floats as the hex of their bits.
struct Writer(String);

impl Writer {
    fn new(header: &str, key: &str) -> Writer {
        Writer(format!("{header}\nkey {key}\n"))
    }
    fn line(&mut self, name: &str, vals: impl Iterator<Item = String>) {
        self.0.push_str(name);
        for v in vals {
            self.0.push(' ');
            self.0.push_str(&v);
        }
        self.0.push('\n');
    }
    fn f(&mut self, name: &str, x: f64) {
        self.line(name, std::iter::once(hex(x)));
    }
    fn u(&mut self, name: &str, x: usize) {
        self.line(name, std::iter::once(x.to_string()));
    }
    fn b(&mut self, name: &str, x: bool) {
        self.line(name, std::iter::once(x.to_string()));
    }
    fn s(&mut self, name: &str, x: &str) {
        self.line(name, std::iter::once(x.escape_default().to_string()));
    }
    fn v(&mut self, name: &str, x: &[f64]) {
        self.line(name, x.iter().map(|v| hex(*v)));
    }
    fn pairs(&mut self, name: &str, x: &[(f64, f64)]) {
        self.line(name, x.iter().flat_map(|(a, b)| [hex(*a), hex(*b)]));
    }
    fn m(&mut self, name: &str, x: &DMatrix<f64>) {
        self.line(name, [x.nrows().to_string(), x.ncols().to_string()].into_iter().chain(x.iter().map(|v| hex(*v))));
    }
    fn finish(mut self) -> String {
        self.0.push_str("end\n");
        self.0
    }
}

fn hex(x: f64) -> String {
    format!("{:016x}", x.to_bits())
}

fn unhex(s: &str) -> Option<f64> {
    (s.len() == 16 && s.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))).then_some(())?;
    u64::from_str_radix(s, 16).ok().map(f64::from_bits)
}

/// Reads what [`Writer`] wrote, field by field, in order; `None` at the first mismatch.
struct Reader<'a> {
    lines: std::str::Lines<'a>,
}

impl<'a> Reader<'a> {
    fn new(text: &'a str, header: &str, key: &str) -> Option<Reader<'a>> {
        let mut lines = text.lines();
        (lines.next()? == header).then_some(())?;
        (lines.next()? == format!("key {key}")).then_some(())?;
        Some(Reader { lines })
    }
    /// The values of the next line, which must be `name`'s.
    fn fields(&mut self, name: &str) -> Option<Vec<&'a str>> {
        let line = self.lines.next()?;
        let mut it = line.split(' ');
        (it.next()? == name).then_some(())?;
        Some(it.collect())
    }
    fn one(&mut self, name: &str) -> Option<&'a str> {
        let v = self.fields(name)?;
        (v.len() == 1).then(|| v[0])
    }
    fn f(&mut self, name: &str) -> Option<f64> {
        unhex(self.one(name)?)
    }
    fn u(&mut self, name: &str) -> Option<usize> {
        let v = self.one(name)?;
        v.bytes().all(|b| b.is_ascii_digit()).then_some(())?;
        v.parse().ok()
    }
    fn b(&mut self, name: &str) -> Option<bool> {
        self.one(name)?.parse().ok()
    }
    fn s(&mut self, name: &str) -> Option<String> {
        let line = self.lines.next()?;
        let rest = line.strip_prefix(name)?.strip_prefix(' ')?;
        unescape(rest)
    }
    fn v(&mut self, name: &str, n: usize) -> Option<Vec<f64>> {
        let v = self.fields(name)?;
        (v.len() == n).then_some(())?;
        v.iter().map(|s| unhex(s)).collect()
    }
    fn pairs(&mut self, name: &str, n: usize) -> Option<Vec<(f64, f64)>> {
        let v = self.fields(name)?;
        (v.len() == 2 * n).then_some(())?;
        v.chunks(2).map(|c| Some((unhex(c[0])?, unhex(c[1])?))).collect()
    }
    fn m(&mut self, name: &str, rows: usize, cols: usize) -> Option<DMatrix<f64>> {
        let v = self.fields(name)?;
        (v.len() == 2 + rows * cols && v[0].parse::<usize>().ok()? == rows && v[1].parse::<usize>().ok()? == cols)
            .then_some(())?;
        let vals: Vec<f64> = v[2..].iter().map(|s| unhex(s)).collect::<Option<_>>()?;
        Some(DMatrix::from_column_slice(rows, cols, &vals))
    }
    fn end(&mut self) -> Option<()> {
        (self.lines.next()? == "end" && self.lines.next().is_none()).then_some(())
    }
}

/// The inverse of `str::escape_default` for what it produces (`\t \r \n \' \" \\ \u{…}`).
fn unescape(s: &str) -> Option<String> {
    let mut out = String::with_capacity(s.len());
    let mut it = s.chars();
    while let Some(c) = it.next() {
        if c != '\\' {
            out.push(c);
            continue;
        }
        match it.next()? {
            't' => out.push('\t'),
            'r' => out.push('\r'),
            'n' => out.push('\n'),
            '\'' => out.push('\''),
            '"' => out.push('"'),
            '\\' => out.push('\\'),
            'u' => {
                (it.next()? == '{').then_some(())?;
                let hex: String = it.by_ref().take_while(|c| *c != '}').collect();
                out.push(char::from_u32(u32::from_str_radix(&hex, 16).ok()?)?);
            }
            _ => return None,
        }
    }
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Quantities with awkward floats in every field: infinities, a NaN, −0, subnormals.
    fn awkward(n: usize) -> TubeQuantities {
        let odd = [f64::INFINITY, -0.0, 5e-324, f64::NAN, 1.0 / 3.0, -7.25e300, f64::NEG_INFINITY];
        let mut k = 0;
        let mut next = || {
            k += 1;
            odd[k % odd.len()] * if k % 2 == 0 { 1.0 } else { 1.0 + k as f64 }
        };
        let mut v = |m: usize| (0..m).map(|_| next()).collect::<Vec<f64>>();
        let mat = |r: usize, c: usize| DMatrix::from_vec(r, c, (0..r * c).map(|i| i as f64 * 0.1 - 2.0).collect());
        TubeQuantities {
            n,
            r: v(n),
            p_id: v(n),
            l_id: mat(n, n),
            l_id_diag: (0..n).map(|i| (i as f64, f64::INFINITY)).collect(),
            d_m: mat(n, n),
            d_c: mat(n, n),
            b_c: mat(n, n),
            c_k: (0..n).map(|_| mat(n, n)).collect(),
            m_bar: mat(n, n),
            m_inv: DMatrix::from_element(n, n, f64::INFINITY),
            m_inv_psd: mat(n, n),
            sigma_min: -0.0,
            g_bar: v(n),
            phi_bar: v(n),
            m0_bar: mat(n, n),
            c0_bar: mat(n, n),
            omega_phi: v(n),
            omega_m: mat(n, n),
            omega_c: mat(n, n),
            qd_bar: v(n),
            qdd_bar: v(n),
            q_range: (0..n).map(|i| (-(i as f64), f64::NAN)).collect(),
            h: 1.8e-3,
            guaranteed: true,
            method: "guaranteed: 800 boxes\nwith a \"quote\", a back\\slash and ∞ — 1.9 s".into(),
            refined: vec![(
                "l_id",
                Refinement { converged: false, ratio: 55.48, cells: 244, elapsed_s: 0.09, by_cells: true },
            )],
        }
    }

    fn bits(q: &TubeQuantities) -> String {
        // Every float as its bits (NaN ≠ NaN otherwise), the method without the cache's note.
        let mut w = Writer::new(TUBE_HEADER, "k");
        let mut q = q.clone();
        q.method = q.method.split("; read from the cache").next().unwrap().to_string();
        DiskCache::save_into(&mut w, &q);
        w.finish()
    }

    fn temp(name: &str) -> DiskCache {
        let dir = std::env::temp_dir().join(format!("rmc-cache-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        DiskCache { dir }
    }

    #[test]
    fn an_entry_reads_back_bit_for_bit() {
        let c = temp("roundtrip");
        for n in [1, 2, 7] {
            let q = awkward(n);
            let key = format!("key{n}");
            assert!(c.load(&key).is_none(), "nothing before it is written");
            c.save(&key, &q);
            let back = c.load(&key).expect("written, then read");
            assert_eq!(bits(&back), bits(&q), "n = {n}");
            assert!(back.method.contains(&format!(
                "; read from the cache {} (computed by an earlier run",
                c.path("tube", &key).display()
            )));
            assert!(back.m_inv[(0, 0)].is_infinite() && back.sigma_min.to_bits() == (-0.0f64).to_bits());
            assert!(back.q_range[0].1.is_nan());
            // Another key is a miss.
            assert!(c.load("other").is_none());
        }
        let b = ModelBounds {
            rho11: 280.6,
            rho12: f64::INFINITY,
            rho13: 6.7,
            rho14: 145.6,
            sigma_max: 280.7,
            sigma_min: -3.03,
            guaranteed: true,
            method: "branch and bound, 0.8 s".into(),
        };
        c.save_paper("p", &b);
        let back = c.load_paper("p").unwrap();
        assert_eq!(ModelBounds { method: b.method.clone(), ..back.clone() }, b);
        assert!(back.method.starts_with("branch and bound, 0.8 s; read from the cache"));
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn a_damaged_entry_is_a_miss_and_is_rewritten() {
        let c = temp("damaged");
        let q = awkward(2);
        c.save("k", &q);
        let path = c.path("tube", "k");
        let whole = std::fs::read_to_string(&path).unwrap();
        let good = whole[..whole.strip_suffix('\n').unwrap().rfind('\n').unwrap() + 1].to_string();
        assert!(whole[good.len()..].starts_with("digest "), "{whole}");
        let digest = |b: &str| format!("{b}digest {}\n", quantities::fnv128(b.as_bytes()));
        assert_eq!(digest(&good), whole);
        let damaged = [
            good[..good.len() / 2].to_string(),                            // truncated
            good.replace("key k\n", "key j\n"),                            // another key's
            good.replacen("rmc tube quantities", "rmc tube quantitie", 1), // another format
            good.replacen(" 3ff", " 3fz", 1),                              // a float that is not hex
            good.replacen(" 3ff", " 3FF", 1),                              // not the canonical hex
            good.replace("\nend\n", "\n"),                                 // no end
            good.replace("\nend\n", "\nend\nmore\n"),                      // something after the end
            good.replacen("\nn 2\n", "\nn 3\n", 1),                        // sizes that do not match
            good.replacen("\nn 2\n", "\nn +2\n", 1),                       // not a plain count
            good.replacen("name l_id", "name other", 1),                   // a refinement it does not know
        ];
        for (i, d) in damaged.iter().enumerate() {
            assert_ne!(d, &good, "case {i} changed nothing");
            // With the old digest (damage on disk) and with a digest of its own (a writer that
            // wrote nonsense): a miss either way.
            for text in [format!("{d}digest {}\n", quantities::fnv128(good.as_bytes())), digest(d)] {
                std::fs::write(&path, &text).unwrap();
                assert!(c.load("k").is_none(), "case {i} read as an entry");
            }
        }
        // A change that keeps the syntax — one hex digit of a float — is caught by the digest.
        let flipped = good.replacen(" 3ff", " 3fe", 1);
        assert_ne!(flipped, good);
        std::fs::write(&path, format!("{flipped}digest {}\n", quantities::fnv128(good.as_bytes()))).unwrap();
        assert!(c.load("k").is_none(), "a flipped digit read as an entry");
        // Computed again, it is written again, whole.
        c.save("k", &q);
        assert_eq!(bits(&c.load("k").unwrap()), bits(&q));
        assert!(std::fs::read_dir(&c.dir).unwrap().all(|e| !e.unwrap().path().to_string_lossy().contains(".tmp")));
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn entries_others_could_write_are_not_trusted() {
        use std::os::unix::fs::PermissionsExt;
        let c = temp("trust");
        let q = awkward(1);
        c.save("k", &q);
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode(&c.dir), 0o700, "the directory is private");
        let path = c.path("tube", "k");
        assert!(c.load("k").is_some());
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o666)).unwrap();
        assert!(c.load("k").is_none(), "a world-writable entry");
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o644)).unwrap();
        assert!(c.load("k").is_some());
        std::fs::set_permissions(&c.dir, std::fs::Permissions::from_mode(0o775)).unwrap();
        assert!(c.load("k").is_none(), "a group-writable directory");
        c.save("k2", &q);
        assert!(!c.path("tube", "k2").exists(), "nor written there");
        std::fs::set_permissions(&c.dir, std::fs::Permissions::from_mode(0o700)).unwrap();
        // A symbolic link in place of an entry is not followed.
        let elsewhere = c.dir.join("elsewhere.txt");
        std::fs::rename(&path, &elsewhere).unwrap();
        std::os::unix::fs::symlink(&elsewhere, &path).unwrap();
        assert!(c.load("k").is_none(), "a link");
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn a_refinement_a_wall_time_budget_ended_is_not_kept() {
        let c = temp("budget");
        let mut q = awkward(1);
        q.refined[0].1.by_cells = false;
        q.refined[0].1.converged = false;
        c.save("k", &q);
        assert!(c.load("k").is_none());
        q.refined[0].1.converged = true;
        c.save("k", &q);
        assert!(c.load("k").is_some());
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn the_cache_keeps_the_newest_entries_only() {
        let c = temp("prune");
        std::fs::create_dir_all(&c.dir).unwrap();
        std::fs::write(c.dir.join("notes.md"), "mine").unwrap();
        let q = awkward(1);
        for k in 0..6 {
            c.save(&format!("k{k}"), &q);
            // Distinct modification times, oldest first.
            let t = std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000 + k);
            std::fs::File::options()
                .write(true)
                .open(c.path("tube", &format!("k{k}")))
                .unwrap()
                .set_modified(t)
                .unwrap();
        }
        c.prune(4);
        let kept: Vec<bool> = (0..6).map(|k| c.load(&format!("k{k}")).is_some()).collect();
        assert_eq!(kept, [false, false, true, true, true, true]);
        assert!(c.dir.join("notes.md").exists(), "not ours: left alone");
        let _ = std::fs::remove_dir_all(&c.dir);
    }

    #[test]
    fn a_cache_that_cannot_write_keeps_nothing_and_says_nothing() {
        let c = DiskCache { dir: PathBuf::from("/proc/no-such-dir/rmc") };
        c.save("k", &awkward(1));
        assert!(c.load("k").is_none());
    }

    #[test]
    fn strings_survive_escaping() {
        for s in ["", "plain", "tab\tnew\nline\r", "quote\" ' back\\slash", "∞ — ü 𝜃", "\u{7}\u{1b}"] {
            assert_eq!(unescape(&s.escape_default().to_string()).as_deref(), Some(s));
        }
        assert_eq!(unescape("bad\\q"), None);
        assert_eq!(unescape("cut\\"), None);
    }
}
