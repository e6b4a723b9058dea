//! The remote backend against a real SPARQL 1.1 server (`oxigraph serve
//! --union-default-graph`, started by `.ci/run`; set METROGRAPH_TEST_ENDPOINT
//! to its URL). Outside CI without a server the test says it was skipped.

mod common;

use metrograph::query::{self, format_outcome, OutputFormat};
use metrograph::store::{parse_bytes, parse_file, LoadOptions, RemoteEndpoint, Store, StoreError};
use oxigraph::io::RdfFormat;

fn endpoint() -> Option<String> {
    match std::env::var("METROGRAPH_TEST_ENDPOINT") {
        Ok(url) if !url.is_empty() => Some(url),
        _ => {
            assert!(std::env::var("CI").is_err(), "CI must set METROGRAPH_TEST_ENDPOINT (see .ci/run)");
            eprintln!("skipped: METROGRAPH_TEST_ENDPOINT is not set");
            None
        }
    }
}

#[test]
fn remote_store_loads_refuses_and_answers_like_the_embedded_one() {
    let Some(url) = endpoint() else { return };
    let store = Store::remote(RemoteEndpoint::new(&url, None));
    store.update("CLEAR ALL").unwrap();
    store.init().unwrap();
    let product = parse_file(std::path::Path::new("examples/pump-cover/product.ttl")).unwrap();
    store.load(&[product], &LoadOptions::default()).unwrap();
    let fixture = parse_file(std::path::Path::new("tests/data/kb/pump-cover-inspection.trig")).unwrap();
    store.load(&[fixture], &LoadOptions::default()).unwrap();
    common::add_example_plan(&store);
    let report = store.validate().unwrap();
    assert!(report.conforms(), "{}", report.describe());
    assert!(report.checks > 300, "remote validation checked only {} nodes", report.checks);

    // Every library query gives exactly the embedded store's expected answer.
    for q in query::library() {
        let doc = q.doc().unwrap();
        let bound = query::bind(q.name, q.text, &doc, &doc.example).unwrap();
        let outcome = store.query_bound(bound).unwrap_or_else(|e| panic!("{}: {e}", q.name));
        let tsv = String::from_utf8(format_outcome(&outcome, OutputFormat::Tsv).unwrap()).unwrap();
        let want = std::fs::read_to_string(common::data(&format!("queries/{}.tsv", q.name))).unwrap();
        assert_eq!(tsv, want, "{} differs on the remote store", q.name);
    }

    // A refused load leaves the remote store as it was.
    let before = common::dump(&store);
    let bad = parse_bytes("bad.ttl", b"<https://ex.org/w> a <https://w3id.org/metrograph#Workpiece> .", RdfFormat::Turtle).unwrap();
    let err = store.load(&[bad], &LoadOptions::default()).unwrap_err();
    assert!(matches!(err, StoreError::ShapesViolated(_)), "{err}");
    assert_eq!(before, common::dump(&store));

    // The endpoint's own refusal is reported with its status and message.
    let err = store.update("THIS IS NOT SPARQL").unwrap_err();
    assert!(matches!(err, StoreError::Refused { status: 400, .. }), "{err}");

    // A geometry run is recorded remotely as locally: its raw input found
    // by hash, its graph written whole, and a run that violates the shapes
    // refused with the store as it was.
    let probe = metrograph::analysis::resolve_file(&store, "probe.ply", "bdbeea2914c237535d37977ca112d5c543283e28f66f91f9d6486127d5a0b21b").unwrap();
    assert_eq!(probe.entity.as_deref(), Some("https://w3id.org/metrograph/example/pump-cover/raw/probe"));
    let identity = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    let mut run = metrograph::analysis::GeometryRun {
        iri: metrograph::analysis::GeometryRun::new_iri("test", "2026-12-25T01:00:00Z", std::slice::from_ref(&probe)),
        label: "probe onto itself".into(),
        algorithm: "algorithm-point-to-plane-registration",
        started: "2026-12-25T01:00:00Z".into(),
        ended: "2026-12-25T01:00:01Z".into(),
        parameters: Vec::new(),
        inputs: vec![probe],
        unit: "MilliM",
        result: metrograph::analysis::RunResult::Registered(vec![metrograph::analysis::RegisteredTransform {
            input: 0,
            source_frame: "cmm".into(),
            target_frame: "cmm".into(),
            matrix: identity,
            rmse: 0.0,
            overlap: 1.0,
            pairs: 208,
            ambiguity: None,
            uncertainty: None,
        }]),
        output: None,
        software_build: None,
    };
    let before = common::dump(&store);
    run.algorithm = "algorithm-nobody-wrote";
    let err = metrograph::analysis::record(&store, &run).unwrap_err();
    assert!(matches!(err, StoreError::ShapesViolated(_)), "{err}");
    assert_eq!(before, common::dump(&store));
    run.algorithm = "algorithm-point-to-plane-registration";
    let recorded = metrograph::analysis::record(&store, &run).unwrap();
    let graph = oxigraph::model::NamedNode::new_unchecked(recorded.graph.as_str());
    assert!(store.contains_graph(graph.as_ref()).unwrap());

    // Drop works remotely, and execution graphs stay protected.
    let plan = oxigraph::model::NamedNode::new_unchecked("https://w3id.org/metrograph/example/pump-cover/plan/fixture-1/graph");
    store.drop_graph(plan.as_ref()).unwrap();
    assert!(!store.contains_graph(plan.as_ref()).unwrap());
    let exec = oxigraph::model::NamedNode::new_unchecked("https://w3id.org/metrograph/example/pump-cover/execution/fixture-1/graph");
    assert!(store.drop_graph(exec.as_ref()).is_err());
}

#[test]
fn a_dropped_connection_is_a_wire_error_not_a_refusal() {
    // Port 9 (discard) on loopback: nothing listens there in CI.
    let store = Store::remote(RemoteEndpoint::new("http://127.0.0.1:9", None));
    let err = store.query("ASK {}").unwrap_err();
    assert!(matches!(err, StoreError::Wire { .. }), "{err}");
    let e = metrograph::Error::from(err);
    assert_eq!(e.exit_code(), metrograph::error::exit::STORE);
}
