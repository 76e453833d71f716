//! Thousands of mutated scenario files and TOML models: never a panic, never a hang; either a
//! clear error naming the file (and, where there is one, the key), or a scenario that the daemon
//! and the plant can be built from.
use rmc_config::{LawName, Scenario};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

/// xorshift64*: deterministic, so that a failing case replays from its index.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
}

const VALUES: &[&str] = &[
    "\"text\"",
    "-1",
    "0",
    "-0.0",
    "1e308",
    "1e-320",
    "nan",
    "inf",
    "-inf",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0]",
    "[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17]",
    "{ a = 1 }",
    "true",
    "99999999999999999999",
    "[[1.0]]",
    "\"",
    "[\"a\", 1]",
    "1979-05-27T07:32:00Z",
    "-1e308",
    "0.0000001",
    "[nan, nan]",
    "[-1.0, -1.0]",
];

/// One mutation of `text`.
fn mutate(text: &str, rng: &mut Rng) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let i = rng.below(lines.len().max(1));
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    match rng.below(9) {
        // A value replaced by something of the wrong type, size or range.
        0..=2 => {
            let candidates: Vec<usize> =
                (0..out.len()).filter(|&k| out[k].contains('=') && !out[k].trim_start().starts_with('#')).collect();
            if let Some(&k) = candidates.get(rng.below(candidates.len().max(1))) {
                let key = out[k].split('=').next().unwrap_or("").to_string();
                out[k] = format!("{key}= {}", VALUES[rng.below(VALUES.len())]);
            }
        }
        3 => {
            out.remove(i.min(out.len().saturating_sub(1)));
        }
        4 => {
            let l = out[i].clone();
            out.insert(i, l);
        }
        5 => out.insert(i, "bogus_key = 1".into()),
        6 => out.insert(i, format!("deep = {}{}", "[".repeat(200), "]".repeat(200))),
        7 => {
            let joined = out.join("\n");
            let mut cut = rng.below(joined.len().max(1));
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
        _ => {
            let junk = ["[", "]", "=", "\"", "{", "}", "\n[plant]\n", "ä", "\u{0}", "#"];
            let joined = out.join("\n");
            let mut at = rng.below(joined.len().max(1));
            while !joined.is_char_boundary(at) {
                at -= 1;
            }
            return format!("{}{}{}", &joined[..at], junk[rng.below(junk.len())], &joined[at..]);
        }
    }
    out.join("\n")
}

fn scenario_texts() -> Vec<(String, String)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut v = vec![("default".to_string(), rmc_config::DEFAULT_SCENARIO.to_string())];
    for e in ["slotine-li", "kelly", "panda", "ur5"] {
        v.push((e.into(), std::fs::read_to_string(root.join(format!("examples/{e}.toml"))).unwrap()));
    }
    v
}

#[test]
fn mutated_scenarios_never_panic_and_errors_name_the_file() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples");
    let mut rng = Rng(0x5eed_1234_abcd_ef01);
    let (mut ok, mut rejected) = (0, 0);
    let mut built_ok = [0usize; 2];
    let mut cert_errors = 0usize;
    let start = Instant::now();
    for case in 0..3000 {
        let bases = scenario_texts();
        let (name, base) = &bases[case % bases.len()];
        let mut text = mutate(base, &mut rng);
        if rng.below(3) == 0 {
            text = mutate(&text, &mut rng);
        }
        let t0 = Instant::now();
        let r = catch_unwind(AssertUnwindSafe(|| Scenario::from_str(&text, "fuzz.toml", &dir)));
        let parsed = r.unwrap_or_else(|_| panic!("case {case} ({name}) panicked on:\n{text}"));
        match parsed {
            Err(e) => {
                rejected += 1;
                let m = e.to_string();
                assert!(m.starts_with("fuzz.toml"), "case {case}: the error names the file: {m}");
                assert!(
                    m.len() > "fuzz.toml: ".len() + 5 && !m.trim_end().ends_with(':'),
                    "case {case}: says what was expected: {m}\n{text}"
                );
            }
            Ok(s) => {
                ok += 1;
                // What passes validation builds — the plant, the law (short horizon), the
                // nominal model, the certificate — or says why, naming the file; never a panic.
                let built = catch_unwind(AssertUnwindSafe(|| {
                    [
                        rmc_plant_sim::Plant::from_scenario(&s, 1).map(|_| ()).map_err(|e| e.to_string()),
                        rmcd::setup::controller(&s, LawName::Paper, 2.0).map(|_| ()).map_err(|e| format!("{e:#}")),
                        rmcd::setup::nominal_model(&s).map(|_| ()).map_err(|e| format!("{e:#}")),
                        // A certificate (both of them) takes about 2 s in a debug build: every
                        // 20th accepted case of at most 2 joints gets one.
                        if ok % 20 == 1 && s.model.dof() <= 2 {
                            rmcd::setup::certificate(&s).map(|_| ()).map_err(|e| format!("{e:#}"))
                        } else {
                            Err(String::new())
                        },
                    ]
                }));
                let results =
                    built.unwrap_or_else(|_| panic!("case {case} ({name}) validated but panicked when built:\n{text}"));
                for (what, r) in ["plant", "law", "nominal model", "certificate"].iter().zip(results) {
                    match r {
                        Ok(()) => built_ok[usize::from(*what == "certificate")] += 1,
                        // Not attempted (the empty message stands for a skipped certificate).
                        Err(m) if m.is_empty() && *what == "certificate" => {}
                        Err(m) => {
                            if *what == "certificate" {
                                cert_errors += 1;
                            }
                            assert!(
                                m.starts_with("fuzz.toml"),
                                "case {case} ({name}): the {what} failed without naming the file: {m}\n{text}"
                            )
                        }
                    }
                }
            }
        }
        // A hang detector, not a speed figure: a case (its certificate included) takes well
        // under a second idle, but a debug build on a loaded 2-vCPU guest once took 10.4 s.
        assert!(t0.elapsed() < Duration::from_secs(60), "case {case} took {:?} (a hang?)", t0.elapsed());
    }
    assert!(ok > 100 && rejected > 1000, "both outcomes exercised: {ok} accepted, {rejected} rejected");
    // Only certificates actually computed count (before, a skipped one counted as built).
    assert!(built_ok[1] >= 10, "certificates were computed: {built_ok:?}, {cert_errors} refused");
    eprintln!(
        "3000 mutated scenarios: {ok} accepted and built ({} parts built, {} certificates computed, {cert_errors} refused with a message), {rejected} rejected with a message, {:?}",
        built_ok[0],
        built_ok[1],
        start.elapsed()
    );
}

#[test]
fn mutated_toml_models_never_panic() {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("../dynamics/models");
    let texts: Vec<String> = std::fs::read_dir(&models)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.path().extension().is_some_and(|x| x == "toml"))
        .map(|e| std::fs::read_to_string(e.path()).unwrap())
        .collect();
    assert!(texts.len() >= 4);
    let mut rng = Rng(0x0bad_cafe_f00d_0001);
    let mut rejected = 0;
    for case in 0..2000 {
        let text = mutate(&texts[case % texts.len()], &mut rng);
        let r = catch_unwind(AssertUnwindSafe(|| rmc_dynamics::toml_model::from_str(&text, "model.toml")));
        match r.unwrap_or_else(|_| panic!("case {case} panicked on:\n{text}")) {
            Err(e) => {
                rejected += 1;
                assert!(e.to_string().contains("model.toml"), "case {case}: {e}");
            }
            Ok(m) => assert!(m.dof() >= 1),
        }
    }
    assert!(rejected > 500, "{rejected}");
}

#[test]
fn invalid_utf8_and_missing_files_are_clear_errors() {
    let dir = std::env::temp_dir().join(format!("rmc-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("bad.toml");
    let mut bytes = rmc_config::DEFAULT_SCENARIO.as_bytes().to_vec();
    bytes.insert(200, 0xff);
    std::fs::write(&p, &bytes).unwrap();
    let e = Scenario::load(&p).unwrap_err().to_string();
    assert!(e.contains("bad.toml") && e.contains("UTF-8"), "{e}");
    let m = dir.join("model.toml");
    std::fs::write(&m, [0x6e, 0x61, 0xc3, 0x28]).unwrap();
    let e = rmc_dynamics::toml_model::load_file(&m).unwrap_err().to_string();
    assert!(e.contains("model.toml"), "{e}");
    let e = Scenario::load(&dir.join("nope.toml")).unwrap_err().to_string();
    assert!(e.contains("nope.toml"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Attribute values an MJCF file may be given by mistake: wrong arity, not numbers, not finite,
/// out of range, the wrong kind.
const XML_VALUES: &[&str] = &[
    "",
    "x",
    "1",
    "1 2",
    "1 2 3 4 5 6 7",
    "nan",
    "inf",
    "-1",
    "-1e308 1e308",
    "0 0 0 0",
    "1e-320",
    "ball",
    "free",
    "slide",
    "hinge",
    "true",
    "auto",
    "degree",
    "radian",
    "zyX",
    "nope",
    "0 0 0",
    "&amp;",
    "1,2,3",
];

/// One mutation of an MJCF text: an attribute value replaced, a line dropped or doubled, a tag
/// renamed, junk inserted, or the text cut short.
fn mutate_xml(text: &str, rng: &mut Rng) -> String {
    let mut out: Vec<String> = text.lines().map(str::to_string).collect();
    let i = rng.below(out.len().max(1));
    match rng.below(8) {
        0..=2 => {
            // An attribute value: the k-th `="…"` of a random line that has one.
            let lines: Vec<usize> = (0..out.len()).filter(|&k| out[k].contains("=\"")).collect();
            if let Some(&k) = lines.get(rng.below(lines.len().max(1))) {
                let starts: Vec<usize> = out[k].match_indices("=\"").map(|(p, _)| p + 2).collect();
                let s = starts[rng.below(starts.len())];
                if let Some(len) = out[k][s..].find('"') {
                    out[k].replace_range(s..s + len, XML_VALUES[rng.below(XML_VALUES.len())]);
                }
            }
        }
        3 => {
            out.remove(i.min(out.len().saturating_sub(1)));
        }
        4 => {
            let l = out[i].clone();
            out.insert(i, l);
        }
        5 => {
            let tags = ["<body", "<joint", "<inertial", "<worldbody", "<default", "<geom", "<key", "<general"];
            let repl = ["<bod", "<freejoint", "<tendon", "<frame", "<include", "<equality", "<site", "<replicate"];
            let (a, b) = (tags[rng.below(tags.len())], repl[rng.below(repl.len())]);
            if let Some(p) = out[i].find(a) {
                out[i].replace_range(p..p + a.len(), b);
            }
        }
        6 => {
            let joined = out.join("\n");
            let mut cut = rng.below(joined.len().max(1));
            while !joined.is_char_boundary(cut) {
                cut -= 1;
            }
            return joined[..cut].to_string();
        }
        _ => {
            let junk = ["<", ">", "\"", "&", "</body>", "<body>", "<!DOCTYPE x>", "ä", "\u{0}", "<![CDATA[", "/>"];
            let joined = out.join("\n");
            let mut at = rng.below(joined.len().max(1));
            while !joined.is_char_boundary(at) {
                at -= 1;
            }
            return format!("{}{}{}", &joined[..at], junk[rng.below(junk.len())], &joined[at..]);
        }
    }
    out.join("\n")
}

#[test]
fn mutated_mjcf_files_never_panic_and_errors_name_the_file() {
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("../dynamics/tests/fixtures");
    let texts: Vec<String> = [
        "menagerie/franka_emika_panda/panda_nohand.xml",
        "menagerie/universal_robots_ur5e/ur5e.xml",
        "mjcf_conventions.xml",
    ]
    .iter()
    .map(|f| std::fs::read_to_string(fixtures.join(f)).unwrap())
    .collect();
    let mut rng = Rng(0x3c3c_f00d_1234_5678);
    let (mut ok, mut rejected) = (0, 0);
    let start = Instant::now();
    for case in 0..3000 {
        let mut text = mutate_xml(&texts[case % texts.len()], &mut rng);
        if rng.below(3) == 0 {
            text = mutate_xml(&text, &mut rng);
        }
        let r = catch_unwind(AssertUnwindSafe(|| rmc_dynamics::mjcf::from_str(&text, "fuzz.xml", &Default::default())));
        match r.unwrap_or_else(|_| panic!("case {case} panicked on:\n{text}")) {
            Err(e) => {
                rejected += 1;
                let m = e.to_string();
                assert!(m.starts_with("fuzz.xml"), "case {case}: the error names the file: {m}");
                assert!(!m.trim_end().ends_with(':') && m.len() > 20, "case {case}: says what was expected: {m}");
            }
            Ok(model) => {
                ok += 1;
                assert!(model.dof() >= 1);
                // What loads computes: M, the bias, forward dynamics, without a panic.
                let built = catch_unwind(AssertUnwindSafe(|| {
                    let mut ws = rmc_dynamics::Workspace::new();
                    let q = rmc_dynamics::JointVector::repeat(0.1);
                    let mut m = rmc_dynamics::JointMatrix::zeros();
                    rmc_dynamics::crba(&model, &mut ws, &q, &mut m);
                    let _ = rmc_dynamics::forward_dynamics(&model, &mut ws, &q, &q, &q);
                    let _ = rmc_dynamics::toml_model::to_toml(&model);
                }));
                assert!(built.is_ok(), "case {case}: loaded but panicked when used:\n{text}");
            }
        }
    }
    assert!(ok > 300 && rejected > 1000, "both outcomes exercised: {ok} accepted, {rejected} rejected");
    eprintln!("3000 mutated MJCF files: {ok} loaded, {rejected} rejected with a message, {:?}", start.elapsed());
}
