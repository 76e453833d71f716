//! The service does not link the harness's crates: `rmcd`'s normal dependency graph (not its
//! dev-dependencies, not build-dependencies) reaches neither the plant simulator nor the plots.
use serde_json::Value;
use std::collections::{BTreeSet, HashMap};
use std::process::Command;

/// The names of the packages reachable from `root` through normal dependencies, from
/// `cargo metadata`'s resolve graph.
fn normal_closure(meta: &Value, root: &str) -> BTreeSet<String> {
    let packages = meta["packages"].as_array().expect("packages");
    let name_of: HashMap<&str, &str> =
        packages.iter().map(|p| (p["id"].as_str().unwrap(), p["name"].as_str().unwrap())).collect();
    let nodes = meta["resolve"]["nodes"].as_array().expect("resolve.nodes");
    let deps_of: HashMap<&str, Vec<&str>> = nodes
        .iter()
        .map(|n| {
            let normal = n["deps"]
                .as_array()
                .unwrap()
                .iter()
                .filter(|d| d["dep_kinds"].as_array().unwrap().iter().any(|k| k["kind"].is_null()));
            (n["id"].as_str().unwrap(), normal.map(|d| d["pkg"].as_str().unwrap()).collect())
        })
        .collect();
    let start = packages.iter().find(|p| p["name"] == root).and_then(|p| p["id"].as_str()).expect("root package");
    let (mut seen, mut todo) = (BTreeSet::new(), vec![start]);
    while let Some(id) = todo.pop() {
        if seen.insert(name_of[id].to_string()) {
            todo.extend(deps_of.get(id).into_iter().flatten().copied());
        }
    }
    seen
}

#[test]
fn rmcd_links_neither_the_simulator_nor_the_plots() {
    let manifest = concat!(env!("CARGO_MANIFEST_DIR"), "/../Cargo.toml");
    // What rmcd links on this machine's platform: the graph filtered to the host, which also
    // needs only the packages a build here has downloaded (offline, the whole graph would need
    // every platform's, e.g. Android's, which a fresh machine does not have).
    let rustc = std::env::var("RUSTC").unwrap_or_else(|_| "rustc".into());
    let vv = Command::new(&rustc).arg("-vV").output().expect("run rustc -vV");
    let vv = String::from_utf8_lossy(&vv.stdout);
    let host = vv.lines().find_map(|l| l.strip_prefix("host: ")).expect("rustc -vV names the host").trim().to_string();
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--offline",
            "--filter-platform",
            &host,
            "--manifest-path",
            manifest,
        ])
        .output()
        .expect("run cargo metadata");
    assert!(out.status.success(), "cargo metadata: {}", String::from_utf8_lossy(&out.stderr));
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON");
    let reach = normal_closure(&meta, "rmcd");
    assert!(reach.contains("rmc-control") && reach.contains("iceoryx2"), "the walk follows dependencies: {reach:?}");
    for banned in ["rmc-plant-sim", "rmc-plots", "rmc-harness"] {
        assert!(!reach.contains(banned), "rmcd links {banned} (through its normal dependencies)");
    }
    // The harness does link both: the test is not vacuous.
    let harness = normal_closure(&meta, "rmc-harness");
    assert!(harness.contains("rmc-plant-sim") && harness.contains("rmc-plots"));
}
