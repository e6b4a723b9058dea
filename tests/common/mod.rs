//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use metrograph::store::{parse_file, LoadOptions, Store};

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn data(rel: &str) -> PathBuf {
    repo().join("tests/data").join(rel)
}

/// An in-memory store with the ontology, the catalogue and the example part.
pub fn example_store() -> Store {
    let store = Store::memory().expect("memory store");
    store.init().expect("init");
    load(&store, &repo().join("examples/pump-cover/product.ttl"));
    store
}

/// The example store plus the plan/execution/analysis fixture.
pub fn example_store_with_fixture() -> Store {
    let store = example_store();
    load(&store, &data("kb/pump-cover-inspection.trig"));
    store
}

/// Adds the plan the library queries' examples name (plan/1 of the pump
/// cover), made by the planner without a mesh at a fixed time, so that its
/// graph and hash are the same on every backend and every run.
pub fn add_example_plan(store: &Store) {
    let mut plan = metrograph::planning::lifecycle::create(store, "https://w3id.org/metrograph/example/pump-cover", None, None).expect("plan");
    plan.created = "2026-12-01T00:00:00Z".into();
    // The checked-in query answers must not change with every commit.
    plan.software_build = None;
    metrograph::planning::lifecycle::write(store, &plan).expect("write plan");
}

pub fn load(store: &Store, path: &Path) {
    // Relative to the package root (the tests' working directory), so the
    // registry records the same path on every machine.
    let path = path.strip_prefix(repo()).unwrap_or(path);
    let doc = parse_file(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    store.load(&[doc], &LoadOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
}

/// Every quad of the store as sorted N-Quads lines, with blank-node labels
/// and registry timestamps masked: "the store is exactly as before".
pub fn dump(store: &Store) -> Vec<String> {
    let mut out = Vec::new();
    for g in store.graph_names().expect("graphs") {
        for t in store.graph_triples(g.as_ref()).expect("triples") {
            let line = format!("{} {} {} {} .", t.subject, t.predicate, t.object, g);
            out.push(line);
        }
    }
    out.sort();
    out
}

/// Compares `actual` with the file `expected`, or rewrites the file when
/// METROGRAPH_BLESS=1 (then review the diff before committing).
pub fn check_file(expected: &Path, actual: &str) {
    if std::env::var("METROGRAPH_BLESS").as_deref() == Ok("1") {
        std::fs::write(expected, actual).expect("bless");
        return;
    }
    let want = std::fs::read_to_string(expected).unwrap_or_else(|e| panic!("{}: {e} (run with METROGRAPH_BLESS=1 to create it)", expected.display()));
    if want != actual {
        panic!("{} differs from the actual output:\n--- expected\n{want}\n--- actual\n{actual}", expected.display());
    }
}
