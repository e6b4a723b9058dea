//! The ontology: parses identically under two independent parsers, every
//! term of ours is declared, labelled and defined, and the catalogue holds
//! the thesis' data-sheet values.

mod common;

use metrograph::crosscheck_sophia::crosscheck_turtle;
use metrograph::ontology_files::{CATALOGUE, ONTOLOGY};
use metrograph::store::QueryOutcome;

#[test]
fn every_bundled_file_parses_the_same_under_sophia_and_oxigraph() {
    for f in ONTOLOGY.iter().chain(CATALOGUE) {
        let c = crosscheck_turtle(f.text).unwrap_or_else(|e| panic!("{}: {e}", f.path));
        assert!(c.isomorphic, "{}: {c:?}", f.path);
        assert!(c.oxigraph_triples >= 5, "{}: {c:?}", f.path);
    }
}

#[test]
fn bundled_files_are_the_files_in_ontology_dir() {
    let mut on_disk = Vec::new();
    for dir in ["ontology", "ontology/catalogue"] {
        for e in std::fs::read_dir(common::repo().join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ttl") {
                on_disk.push(p.strip_prefix(common::repo()).unwrap().display().to_string());
            }
        }
    }
    on_disk.sort();
    let mut bundled: Vec<String> = ONTOLOGY.iter().chain(CATALOGUE).map(|f| f.path.to_owned()).collect();
    bundled.sort();
    assert_eq!(on_disk, bundled);
}

fn rows(store: &metrograph::store::Store, q: &str) -> Vec<String> {
    let QueryOutcome::Solutions { rows, .. } = store.query(q).unwrap() else { panic!() };
    rows.into_iter().map(|r| r.into_iter().map(|t| t.map(|t| t.to_string()).unwrap_or_default()).collect::<Vec<_>>().join(" ")).collect()
}

#[test]
fn every_term_of_ours_is_declared_labelled_and_defined() {
    let store = metrograph::store::Store::memory().unwrap();
    store.init().unwrap();
    let undocumented = rows(
        &store,
        "PREFIX owl: <http://www.w3.org/2002/07/owl#> PREFIX skos: <http://www.w3.org/2004/02/skos/core#>
        PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
        SELECT ?t WHERE { GRAPH <https://w3id.org/metrograph/graph/ontology> {
          ?t a ?k . VALUES ?k { owl:Class owl:ObjectProperty owl:DatatypeProperty }
          FILTER(STRSTARTS(STR(?t), \"https://w3id.org/metrograph#\"))
          FILTER(NOT EXISTS { ?t rdfs:label ?l } || NOT EXISTS { ?t skos:definition ?d }) } } ORDER BY ?t",
    );
    assert!(undocumented.is_empty(), "terms without label or definition: {undocumented:?}");
    // Every mg: term used anywhere (ontology, catalogue, example, fixture) is declared.
    let store = common::example_store_with_fixture();
    let undeclared = rows(
        &store,
        "SELECT DISTINCT ?t WHERE {
          { ?s ?t ?o } UNION { ?s a ?t }
          FILTER(STRSTARTS(STR(?t), \"https://w3id.org/metrograph#\"))
          FILTER NOT EXISTS { GRAPH <https://w3id.org/metrograph/graph/ontology> { ?t a ?kind } } } ORDER BY ?t",
    );
    assert!(undeclared.is_empty(), "used but not declared: {undeclared:?}");
    let counts =
        rows(&store, "PREFIX owl: <http://www.w3.org/2002/07/owl#> SELECT (COUNT(DISTINCT ?c) AS ?n) WHERE { GRAPH <https://w3id.org/metrograph/graph/ontology> { ?c a owl:Class FILTER(STRSTARTS(STR(?c), \"https://w3id.org/metrograph#\")) } }");
    let n: usize = counts[0].split('"').nth(1).unwrap().parse().unwrap();
    assert!(n >= 90, "only {n} classes");
}

#[test]
fn iso_1101_kinds_and_the_standard_alignments_are_present() {
    let store = metrograph::store::Store::memory().unwrap();
    store.init().unwrap();
    for (sub, sup) in [
        ("Flatness", "GeometricTolerance"),
        ("Straightness", "GeometricTolerance"),
        ("Roundness", "GeometricTolerance"),
        ("Cylindricity", "GeometricTolerance"),
        ("ProfileOfSurface", "GeometricTolerance"),
        ("Parallelism", "GeometricTolerance"),
        ("Perpendicularity", "GeometricTolerance"),
        ("Angularity", "GeometricTolerance"),
        ("Position", "GeometricTolerance"),
        ("Concentricity", "GeometricTolerance"),
        ("CircularRunout", "GeometricTolerance"),
        ("TotalRunout", "GeometricTolerance"),
        ("Hole", "Feature"),
        ("Boss", "Feature"),
        ("TorusFeature", "Feature"),
        ("FreeFormSurface", "Feature"),
        ("LaserLineScanner", "Sensor"),
        ("TouchTriggerProbe", "Sensor"),
        ("ChromaticConfocalSensor", "Sensor"),
    ] {
        let q = format!("ASK {{ <https://w3id.org/metrograph#{sub}> <http://www.w3.org/2000/01/rdf-schema#subClassOf>+ <https://w3id.org/metrograph#{sup}> }}");
        assert_eq!(store.query(&q).unwrap(), QueryOutcome::Boolean(true), "{sub} ⊑ {sup}");
    }
    for (ours, theirs) in [
        ("Sensor", "http://www.w3.org/ns/sosa/Sensor"),
        ("CoordinateMeasuringMachine", "http://www.w3.org/ns/sosa/Platform"),
        ("Acquisition", "http://www.w3.org/ns/sosa/Observation"),
        ("AnalysisRun", "http://www.w3.org/ns/prov#Activity"),
        ("RawDataSet", "http://www.w3.org/ns/prov#Entity"),
        ("Algorithm", "http://www.w3.org/ns/prov#Plan"),
        ("Workpiece", "http://www.w3.org/ns/sosa/FeatureOfInterest"),
        ("Software", "http://www.w3.org/ns/prov#SoftwareAgent"),
    ] {
        let q = format!("ASK {{ <https://w3id.org/metrograph#{ours}> <http://www.w3.org/2000/01/rdf-schema#subClassOf>+ <{theirs}> }}");
        assert_eq!(store.query(&q).unwrap(), QueryOutcome::Boolean(true), "{ours} ⊑ {theirs}");
    }
}

#[test]
fn catalogue_holds_the_thesis_data_sheets() {
    let store = metrograph::store::Store::memory().unwrap();
    store.init().unwrap();
    // Thesis tables 6-1 to 6-4: value, unit.
    for (sensor, prop, value, unit) in [
        ("kz25", "standoffDistance", "9E1", "MilliM"),
        ("kz25", "depthOfField", "5E1", "MilliM"),
        ("kz25", "stripeLength", "2.5E1", "MilliM"),
        ("kz25", "repeatability", "3E0", "MicroM"),
        ("kz25", "acquisitionRate", "3E4", "HZ"),
        ("tp2", "repeatability", "3.5E-1", "MicroM"),
        ("tp2", "pretravelVariation", "8E-1", "MicroM"),
        ("chr150-cl2", "measuringRange", "4E2", "MicroM"),
        ("chr150-cl2", "standoffDistance", "1.1E1", "MilliM"),
        ("chr150-cl2", "maxSurfaceSlope", "2.8E1", "DEG"),
    ] {
        let q = format!(
            "ASK {{ <https://w3id.org/metrograph/catalogue/lurpa#{sensor}> <https://w3id.org/metrograph#{prop}> [
            <http://qudt.org/schema/qudt/numericValue> ?v ; <http://qudt.org/schema/qudt/unit> <http://qudt.org/vocab/unit/{unit}> ] FILTER(?v = {value}) }}"
        );
        assert_eq!(store.query(&q).unwrap(), QueryOutcome::Boolean(true), "{sensor} {prop}");
    }
    assert!(store.validate().unwrap().conforms(), "the bundled catalogue conforms to the shapes");
}
