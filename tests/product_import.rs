//! `metrograph product import`: the example's product model is what the
//! importer makes of its CAD files, and bad input is refused by name.

mod common;

use std::path::PathBuf;

fn cad(f: &str) -> PathBuf {
    common::repo().join("examples/pump-cover/cad").join(f)
}

#[test]
fn example_product_model_is_up_to_date_with_its_cad_files() {
    let made = metrograph::cli::import_product(&cad("pump_cover.features.json"), &cad("pump_cover.faces.json"), &cad("part.json"), Some(&cad("pump_cover.step"))).unwrap();
    common::check_file(&common::repo().join("examples/pump-cover/product.ttl"), &made);
}

#[test]
fn every_toleranced_characteristic_and_face_of_the_cad_lists_is_in_the_model() {
    let store = common::example_store();
    let features: serde_json::Value = serde_json::from_slice(&std::fs::read(cad("pump_cover.features.json")).unwrap()).unwrap();
    let n_tol: usize = features["features"].as_array().unwrap().iter().map(|f| f["tolerances"].as_array().unwrap().len()).sum();
    let q = "SELECT (COUNT(?c) AS ?n) WHERE { ?c <https://w3id.org/metrograph#appliesTo> ?f }";
    let metrograph::store::QueryOutcome::Solutions { rows, .. } = store.query(q).unwrap() else { panic!() };
    let got = match &rows[0][0] {
        Some(oxigraph::model::Term::Literal(l)) => l.value().parse::<usize>().unwrap(),
        _ => panic!(),
    };
    assert_eq!(got, n_tol);
    let q = "SELECT (COUNT(?f) AS ?n) WHERE { ?f a <https://w3id.org/metrograph#Face> }";
    let metrograph::store::QueryOutcome::Solutions { rows, .. } = store.query(q).unwrap() else { panic!() };
    assert_eq!(rows[0][0].as_ref().unwrap().to_string(), "\"25\"^^<http://www.w3.org/2001/XMLSchema#integer>");
}

fn import_with(features_json: &str) -> String {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("f.json");
    std::fs::write(&f, features_json).unwrap();
    let overlay = dir.path().join("part.json");
    std::fs::write(&overlay, r#"{"iri":"https://ex.org/p","identifier":"P","title":"p","version":"1"}"#).unwrap();
    match metrograph::cli::import_product(&f, &cad("pump_cover.faces.json"), &overlay, None) {
        Ok(_) => panic!("import accepted bad input"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_feature_lists_are_refused_with_the_reason() {
    let base = |features: &str| format!("{{\"part\":\"p\",\"units\":\"mm\",\"features\":[{features}]}}");
    let plane = "\"name\":\"flange_bottom_plane\",\"kind\":\"plane\",\"face_ids\":[18],\"nominal\":{\"point\":[0,0,0],\"normal\":[0,0,-1]}";
    for (json, expect) in [
        (base(&format!("{{{plane},\"tolerances\":[{{\"type\":\"wobbliness\",\"value\":0.1}}]}}")), "tolerance type `wobbliness`"),
        (base(&format!("{{{plane},\"kind\":\"blob\"}}")), "duplicate field"),
        (base(&format!("{{{plane},\"tolerances\":[{{\"type\":\"flatness\"}}]}}")), "needs a value"),
        (base(&format!("{{{plane},\"tolerances\":[{{\"type\":\"diameter\",\"upper\":0.1}}]}}")), "both upper and lower"),
        (base(&format!("{{{plane},\"tolerances\":[{{\"type\":\"position\",\"value\":0.1,\"datums\":[\"Z\"]}}]}}")), "datum Z"),
        (base("{\"name\":\"x\",\"kind\":\"plane\",\"face_ids\":[999],\"nominal\":{\"point\":[0,0,0],\"normal\":[0,0,1]}}"), "face id 999"),
        (base("{\"name\":\"x\",\"kind\":\"plane\",\"nominal\":{\"point\":[0,0],\"normal\":[0,0,1]}}"), "not a 3-vector"),
        ("{\"part\":\"p\",\"units\":\"furlong\",\"features\":[]}".to_owned(), "units `furlong`"),
        ("{\"part\":\"p\",\"units\":\"mm\",\"features\":[".to_owned(), "EOF"),
    ] {
        let err = import_with(&json);
        assert!(err.contains(expect), "expected `{expect}` in: {err}");
        assert!(err.contains("f.json"), "the file is named: {err}");
    }
}
