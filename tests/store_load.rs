//! Loading is all-or-nothing: malformed files, shape violations, graph
//! conflicts and reserved graphs are refused with a clear message, and the
//! store is left exactly as it was.

mod common;

use metrograph::store::{parse_bytes, parse_file, LoadOptions, Store, StoreError};
use oxigraph::io::RdfFormat;

const PREFIXES: &str = "@prefix mg: <https://w3id.org/metrograph#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n@prefix dcterms: <http://purl.org/dc/terms/> .\n@prefix unit: <http://qudt.org/vocab/unit/> .\n@prefix qudt: <http://qudt.org/schema/qudt/> .\n";

/// Loads `ttl` into a fresh example store; expects refusal; checks that the
/// error message contains every `expected` fragment and the store is unchanged.
fn check_refused(ttl: &str, expected: &[&str]) {
    let store = common::example_store();
    let before = common::dump(&store);
    let result = parse_bytes("input.ttl", ttl.as_bytes(), RdfFormat::Turtle).and_then(|doc| store.load(&[doc], &LoadOptions::default()));
    let err = match result {
        Ok(r) => panic!("load succeeded: {r:?}"),
        Err(e) => e.to_string(),
    };
    for e in expected {
        assert!(err.contains(e), "error does not mention `{e}`:\n{err}");
    }
    assert_eq!(before, common::dump(&store), "the store changed after a refused load");
}

#[test]
fn malformed_turtle_is_refused_with_its_position() {
    check_refused(&format!("{PREFIXES}<https://ex.org/w> a mg:Workpiece ;\n  dcterms:identifier \"x\" \n  mg:version \"1\" ."), &["input.ttl", "line 8"]);
}

#[test]
fn a_workpiece_without_features_or_version_violates_the_shapes() {
    check_refused(
        &format!("{PREFIXES}<https://ex.org/w> a mg:Workpiece ; dcterms:identifier \"W-1\" ; mg:unitOfLength unit:MilliM ."),
        &["input.ttl", "focus node <https://ex.org/w>", "mg:version", "mg:hasFeature", "<https://w3id.org/metrograph#version>"],
    );
}

#[test]
fn a_tolerance_without_a_value_or_unit_violates_the_shapes() {
    let ttl = format!(
        "{PREFIXES}<https://ex.org/w> a mg:Workpiece ; dcterms:identifier \"W-1\" ; mg:version \"1\" ; mg:unitOfLength unit:MilliM ; mg:hasFeature <https://ex.org/w/f> .
<https://ex.org/w/f> a mg:PlaneFeature ; rdfs:label \"f\" ;
   mg:nominalPoint [ a mg:CartesianPoint ; mg:x 0E0 ; mg:y 0E0 ; mg:z 0E0 ; qudt:unit unit:MilliM ] ;
   mg:nominalNormal [ a mg:Direction ; mg:x 0E0 ; mg:y 0E0 ; mg:z 1E0 ] .
<https://ex.org/w/c1> a mg:Flatness ; rdfs:label \"no value\" ; mg:appliesTo <https://ex.org/w/f> .
<https://ex.org/w/c2> a mg:Flatness ; rdfs:label \"no unit\" ; mg:appliesTo <https://ex.org/w/f> ; mg:toleranceValue [ a qudt:QuantityValue ; qudt:numericValue 0.05 ] .
<https://ex.org/w/c3> a mg:Flatness ; rdfs:label \"negative\" ; mg:appliesTo <https://ex.org/w/f> ; mg:toleranceValue [ a qudt:QuantityValue ; qudt:numericValue -0.05 ; qudt:unit unit:MilliM ] ."
    );
    check_refused(&ttl, &["<https://ex.org/w/c1>", "zone width", "qudt:unit", "<https://ex.org/w/c3>", "tolerance zone is empty"]);
}

#[test]
fn a_sensor_without_repeatability_violates_the_shapes() {
    check_refused(
        &format!(
            "{PREFIXES}<https://ex.org/plan> a mg:MeasurementPlan ; mg:planStatus mg:Draft ; mg:planFor <https://w3id.org/metrograph/example/pump-cover> ; mg:hasStep <https://ex.org/plan/s1> .
<https://ex.org/plan/s1> a mg:PlanStep ; mg:stepIndex 1 ; mg:reason \"r\" ; mg:usesSensor <https://ex.org/s> ; mg:measuresFeature <https://w3id.org/metrograph/example/pump-cover/feature/bore> .
<https://ex.org/s> a mg:TouchTriggerProbe ; rdfs:label \"probe without data sheet\" ; mg:scale mg:MacroScale ; mg:isContact true ."
        ),
        &["<https://ex.org/s>", "mg:repeatability"],
    );
}

#[test]
fn a_plan_step_naming_an_unknown_feature_is_refused() {
    check_refused(
        &format!(
            "{PREFIXES}<https://ex.org/plan> a mg:MeasurementPlan ; mg:planStatus mg:Draft ; mg:planFor <https://w3id.org/metrograph/example/pump-cover> ; mg:hasStep <https://ex.org/plan/s1> .
<https://ex.org/plan/s1> a mg:PlanStep ; mg:stepIndex 1 ; mg:reason \"r\" ; mg:usesSensor <https://w3id.org/metrograph/catalogue/lurpa#tp2> ; mg:measuresFeature <https://ex.org/no-such-feature> ."
        ),
        &["<https://ex.org/plan/s1>", "<https://ex.org/no-such-feature>", "mg:Feature"],
    );
}

#[test]
fn software_with_two_builds_is_refused() {
    check_refused(
        &format!(
            "{PREFIXES}<https://ex.org/plan> a mg:MeasurementPlan ; mg:planStatus mg:Draft ; mg:planFor <https://w3id.org/metrograph/example/pump-cover> .
<https://ex.org/sw> a mg:Software ; rdfs:label \"metrograph\" ; mg:softwareVersion \"0.1.0\" ; mg:softwareBuild \"1111111111111111111111111111111111111111\", \"2222222222222222222222222222222222222222\" ."
        ),
        &["<https://ex.org/sw>", "at most one mg:softwareBuild"],
    );
}

#[test]
fn a_file_without_a_model_root_needs_an_explicit_graph() {
    check_refused(&format!("{PREFIXES}<https://ex.org/x> rdfs:label \"x\" ."), &["input.ttl", "--graph"]);
}

#[test]
fn reserved_graphs_cannot_be_loaded_into() {
    let store = common::example_store();
    let doc = parse_bytes("x.ttl", format!("{PREFIXES}<https://ex.org/x> rdfs:label \"x\" .").as_bytes(), RdfFormat::Turtle).unwrap();
    let opts = LoadOptions { graph: Some(oxigraph::model::NamedNode::new_unchecked(metrograph::vocab::GRAPH_ONTOLOGY)), ..Default::default() };
    let before = common::dump(&store);
    let err = store.load(&[doc], &opts).unwrap_err().to_string();
    assert!(err.contains("reserved"), "{err}");
    assert_eq!(before, common::dump(&store));
}

#[test]
fn an_existing_product_graph_is_replaced_only_on_request() {
    let store = common::example_store();
    let doc = parse_file(&common::repo().join("examples/pump-cover/product.ttl")).unwrap();
    let err = store.load(std::slice::from_ref(&doc), &LoadOptions::default()).unwrap_err();
    assert!(matches!(err, StoreError::GraphExists { .. }), "{err}");
    assert!(err.to_string().contains("--replace"), "{err}");
    let report = store.load(&[doc], &LoadOptions { replace: true, ..Default::default() }).unwrap();
    assert!(report.graphs[0].replaced);
    assert!(store.validate().unwrap().conforms());
}

#[test]
fn execution_graphs_are_never_replaced_or_dropped() {
    let store = common::example_store_with_fixture();
    let before = common::dump(&store);
    let doc = parse_file(&common::data("kb/pump-cover-inspection.trig")).unwrap();
    let err = store.load(&[doc], &LoadOptions { replace: true, ..Default::default() }).unwrap_err().to_string();
    assert!(err.contains("acquired data are never overwritten"), "{err}");
    let g = oxigraph::model::NamedNode::new_unchecked("https://w3id.org/metrograph/example/pump-cover/execution/fixture-1/graph");
    let err = store.drop_graph(g.as_ref()).unwrap_err().to_string();
    assert!(err.contains("never deleted"), "{err}");
    assert_eq!(before, common::dump(&store));
}

#[test]
fn several_files_load_together_or_not_at_all() {
    let store = common::example_store();
    let before = common::dump(&store);
    let good = parse_file(&common::data("kb/pump-cover-inspection.trig")).unwrap();
    let bad = parse_bytes("bad.ttl", format!("{PREFIXES}<https://ex.org/w> a mg:Workpiece ; dcterms:identifier \"W\" ; mg:version \"1\" ; mg:unitOfLength unit:MilliM .").as_bytes(), RdfFormat::Turtle).unwrap();
    let err = store.load(&[good, bad], &LoadOptions::default()).unwrap_err().to_string();
    assert!(err.contains("bad.ttl"), "the message names the offending file: {err}");
    assert_eq!(before, common::dump(&store));
}

#[test]
fn the_example_and_fixture_conform_and_are_registered() {
    let store = common::example_store_with_fixture();
    let report = store.validate().unwrap();
    assert!(report.conforms() && report.results.is_empty(), "{}", report.describe());
    assert!(report.checks > 300, "validation checked only {} nodes", report.checks);
    let graphs = store.graphs().unwrap();
    let kinds: Vec<_> = graphs.iter().map(|g| g.kind.clone().unwrap_or_default()).collect();
    for k in ["OntologyGraph", "CatalogueGraph", "ProductGraph", "PlanGraph", "ExecutionGraph", "AnalysisGraph"] {
        assert!(kinds.iter().any(|x| x == k), "no {k} among {kinds:?}");
    }
    for g in graphs.iter().filter(|g| g.kind.as_deref() != Some("OntologyGraph")) {
        assert_eq!(g.sha256.as_ref().map(String::len), Some(64), "{g:?}");
        assert!(g.triples > 0, "{g:?}");
    }
}

#[test]
fn a_missing_store_directory_is_an_error_and_is_not_created() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("nope");
    let err = Store::open(&missing, false).err().expect("must fail");
    assert!(matches!(err, StoreError::MissingStore(_)), "{err}");
    assert!(err.to_string().contains("metrograph init"), "{err}");
    assert!(!missing.exists());
}

#[test]
fn the_embedded_store_persists_and_export_round_trips() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("store");
    {
        let store = Store::open(&path, true).unwrap();
        store.init().unwrap();
        common::load(&store, &common::repo().join("examples/pump-cover/product.ttl"));
    }
    let store = Store::open(&path, false).unwrap();
    let g = oxigraph::model::NamedNode::new_unchecked("https://w3id.org/metrograph/example/pump-cover/graph");
    let n = store.graph_triples(g.as_ref()).unwrap().len();
    assert!(n > 1000, "{n}");
    for format in [metrograph::store::ExportFormat::Turtle, metrograph::store::ExportFormat::TriG, metrograph::store::ExportFormat::NQuads, metrograph::store::ExportFormat::JsonLd] {
        let bytes = store.export_graph(g.as_ref(), format).unwrap();
        let rdf = match format {
            metrograph::store::ExportFormat::Turtle => RdfFormat::Turtle,
            metrograph::store::ExportFormat::TriG => RdfFormat::TriG,
            metrograph::store::ExportFormat::NQuads => RdfFormat::NQuads,
            metrograph::store::ExportFormat::JsonLd => RdfFormat::JsonLd { profile: oxigraph::io::JsonLdProfileSet::empty() },
        };
        let back = parse_bytes("export", &bytes, rdf).unwrap();
        assert_eq!(back.quads.len(), n, "{format:?}");
    }
}

/// A geometry run recorded by `metrograph::analysis::record`, onto the
/// fixture's raw probe points (resolved by their hash) and one file the
/// store does not know.
fn probe_run(store: &Store, algorithm: &'static str, overlap: f64) -> metrograph::analysis::GeometryRun {
    use metrograph::analysis::{resolve_file, GeometryRun, ParamValue, RegisteredTransform, RunResult};
    let probe = resolve_file(store, "raw/probe.ply", "bdbeea2914c237535d37977ca112d5c543283e28f66f91f9d6486127d5a0b21b").unwrap();
    let model = resolve_file(store, "model.ply", &"0".repeat(64)).unwrap();
    let inputs = vec![probe, model];
    let identity = [[1.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]];
    GeometryRun {
        iri: GeometryRun::new_iri("test", "2026-12-25T01:00:00Z", &inputs),
        label: "probe onto model".into(),
        algorithm,
        started: "2026-12-25T01:00:00Z".into(),
        ended: "2026-12-25T01:00:01Z".into(),
        parameters: vec![("coarse".into(), ParamValue::Text("overlap".into()))],
        inputs,
        unit: "MilliM",
        result: RunResult::Registered(vec![RegisteredTransform { input: 0, source_frame: "cmm".into(), target_frame: "part".into(), matrix: identity, rmse: 0.002, overlap, pairs: 208, ambiguity: None, uncertainty: None }]),
        output: None,
        software_build: None,
    }
}

#[test]
fn issue_4_a_recorded_run_resolves_raw_data_by_hash_and_conforms() {
    let store = common::example_store_with_fixture();
    let run = probe_run(&store, "algorithm-point-to-plane-registration", 0.97);
    assert_eq!(run.inputs[0].entity.as_deref(), Some("https://w3id.org/metrograph/example/pump-cover/raw/probe"));
    assert_eq!(run.inputs[0].class.as_deref(), Some("RawDataSet"));
    assert_eq!(run.inputs[0].execution.as_deref(), Some("https://w3id.org/metrograph/example/pump-cover/execution/fixture-1"));
    assert_eq!(run.inputs[1].entity, None, "an all-zero hash names no file of the fixture");
    let recorded = metrograph::analysis::record(&store, &run).unwrap();
    assert_eq!(recorded.graph, format!("{}/graph", run.iri));
    assert!(store.validate().unwrap().conforms());
    // The same run again is refused: a run's graph is never replaced.
    let before = common::dump(&store);
    let err = metrograph::analysis::record(&store, &run).unwrap_err().to_string();
    assert!(err.contains("already exists"), "{err}");
    assert_eq!(before, common::dump(&store));
}

/// A run that names an algorithm the catalogue lacks, or whose matrix is
/// not sixteen numbers (a NaN), violates the shapes: refused, and the store
/// as it was.
#[test]
fn issue_4_a_run_that_violates_the_shapes_is_not_recorded() {
    let store = common::example_store_with_fixture();
    for (algorithm, entry, expected) in [("algorithm-nobody-wrote", 1.0, "mg:Algorithm"), ("algorithm-point-to-plane-registration", f64::NAN, "sixteen numbers")] {
        let before = common::dump(&store);
        let mut run = probe_run(&store, algorithm, 0.5);
        let metrograph::analysis::RunResult::Registered(t) = &mut run.result else { unreachable!() };
        t[0].matrix[0][0] = entry;
        let err = metrograph::analysis::record(&store, &run).unwrap_err().to_string();
        assert!(err.contains(expected), "{algorithm}, entry {entry}: {err}");
        assert_eq!(before, common::dump(&store), "the store changed after a refused run");
    }
}
