//! metrograph's SHACL engine and Turtle parsing agree with independent
//! implementations: pySHACL on the same data and shapes, rdflib on the same
//! files. Needs python3 with rdflib and pyshacl (`.ci/run` installs them and
//! sets METROGRAPH_INTEROP=1); elsewhere the test says it was skipped.

mod common;

use std::collections::BTreeSet;
use std::process::Command;

use metrograph::store::Store;

fn enabled() -> bool {
    if std::env::var("METROGRAPH_INTEROP").as_deref() == Ok("1") {
        return true;
    }
    assert!(std::env::var("CI").is_err(), "CI must set METROGRAPH_INTEROP=1 (see .ci/run)");
    eprintln!("skipped: METROGRAPH_INTEROP is not 1");
    false
}

/// Dumps `store` as N-Quads, runs pySHACL on it and returns its verdict.
fn pyshacl(store: &Store, files: &[&str]) -> serde_json::Value {
    let dir = tempfile::tempdir().unwrap();
    let nq = dir.path().join("data.nq");
    let mut text = String::new();
    for line in common::dump(store) {
        text.push_str(&line);
        text.push('\n');
    }
    std::fs::write(&nq, text).unwrap();
    let out = Command::new("python3").arg(common::repo().join("tests/interop/pyshacl_summary.py")).arg(&nq).arg(common::repo().join("ontology/shapes.ttl")).args(files).current_dir(common::repo()).output().expect("python3");
    assert!(out.status.success(), "pyshacl_summary.py failed:\n{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn our_focus(store: &Store) -> (bool, BTreeSet<String>) {
    let report = store.validate().unwrap();
    let focus = report.results.iter().map(|r| r.focus.trim_start_matches('<').trim_end_matches('>').to_owned()).collect();
    (report.conforms(), focus)
}

#[test]
fn pyshacl_and_rdflib_agree_with_us_on_the_example_and_the_ontology() {
    if !enabled() {
        return;
    }
    let store = common::example_store_with_fixture();
    let files: Vec<&str> = metrograph::ontology_files::ONTOLOGY.iter().chain(metrograph::ontology_files::CATALOGUE).map(|f| f.path).chain(["examples/pump-cover/product.ttl"]).collect();
    let theirs = pyshacl(&store, &files);
    assert_eq!(theirs["conforms"], true, "pySHACL finds violations: {theirs}");
    assert_eq!(our_focus(&store), (true, BTreeSet::new()));
    for f in &files {
        let ours = metrograph::store::parse_file(&common::repo().join(f)).unwrap().quads.len();
        assert_eq!(theirs["triples"][*f].as_u64(), Some(ours as u64), "{f}: rdflib and Oxigraph count different triples");
    }
}

#[test]
fn pyshacl_finds_the_same_violating_nodes_as_we_do() {
    if !enabled() {
        return;
    }
    // Bad data written straight into the store (bypassing the load check),
    // so that both engines see the same invalid graph.
    let store = common::example_store();
    store
        .update(
            "PREFIX mg: <https://w3id.org/metrograph#> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
             PREFIX qudt: <http://qudt.org/schema/qudt/> PREFIX unit: <http://qudt.org/vocab/unit/>
             PREFIX dcterms: <http://purl.org/dc/terms/>
             INSERT DATA { GRAPH <https://ex.org/bad/graph> {
               <https://ex.org/bad> a mg:Workpiece ; dcterms:identifier \"B\" ; mg:unitOfLength unit:MilliM ; mg:hasFeature <https://ex.org/bad/f> .
               <https://ex.org/bad/f> a mg:Hole ; rdfs:label \"hole\" ; mg:isInternal \"yes\" .
               <https://ex.org/bad/c> a mg:Position ; rdfs:label \"pos\" ; mg:appliesTo <https://ex.org/bad/f> ;
                   mg:toleranceValue [ a qudt:QuantityValue ; qudt:numericValue -1 ; qudt:unit unit:MilliM ] .
               <https://ex.org/bad/d> a mg:Datum ; mg:datumLabel \"a\" ; mg:datumFeature <https://ex.org/bad/f> .
               <https://ex.org/bad/s> a mg:LaserLineScanner ; rdfs:label \"s\" ; mg:scale mg:MacroScale ; mg:isContact false .
             } }",
        )
        .unwrap();
    let (conforms, ours) = our_focus(&store);
    assert!(!conforms);
    let theirs = pyshacl(&store, &[]);
    assert_eq!(theirs["conforms"], false);
    let theirs: BTreeSet<String> = theirs["focus"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_owned()).collect();
    assert_eq!(ours, theirs, "the engines disagree on which nodes violate the shapes");
    for n in ["https://ex.org/bad", "https://ex.org/bad/f", "https://ex.org/bad/c", "https://ex.org/bad/d", "https://ex.org/bad/s"] {
        assert!(ours.contains(n), "{n} should violate: {ours:?}");
    }
}
