//! The SHACL engine on small shapes graphs: each component it implements
//! catches what it should, and a component it does not implement is refused.

use metrograph::store::{parse_bytes, LoadOptions, Store};

use oxigraph::io::RdfFormat;

const P: &str = "@prefix sh: <http://www.w3.org/ns/shacl#> .\n@prefix ex: <https://ex.org/> .\n@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n";

/// Validates `data` (shapes included) with the engine directly and compares
/// the sorted (focus, component) pairs with `expected`.
fn check(data: &str, expected: &[(&str, &str)]) {
    let store = oxigraph::store::Store::new().unwrap();
    store.load_from_slice(RdfFormat::Turtle, format!("{P}{data}").as_bytes()).unwrap();
    let report = metrograph::shacl::validate_store(&store, None).unwrap();
    let mut got: Vec<(String, String)> = report.results.iter().map(|r| (r.focus.clone(), r.component.clone())).collect();
    got.sort();
    got.dedup();
    let mut want: Vec<(String, String)> = expected.iter().map(|(f, c)| (format!("<https://ex.org/{f}>"), format!("sh:{c}ConstraintComponent"))).collect();
    want.sort();
    assert_eq!(got, want, "{}", report.describe());
}

#[test]
fn min_max_count_datatype_and_range() {
    check(
        "ex:S a sh:NodeShape ; sh:targetClass ex:T ; sh:property [ sh:path ex:v ; sh:minCount 1 ; sh:maxCount 1 ; sh:datatype xsd:integer ; sh:minInclusive 0 ] .
         ex:ok a ex:T ; ex:v 3 .  ex:none a ex:T .  ex:two a ex:T ; ex:v 1 , 2 .  ex:neg a ex:T ; ex:v -1 .  ex:str a ex:T ; ex:v \"3\" .",
        &[("none", "MinCount"), ("two", "MaxCount"), ("neg", "MinInclusive"), ("str", "Datatype"), ("str", "MinInclusive")],
    );
}

#[test]
fn class_with_subclasses_in_pattern_and_inverse_paths() {
    check(
        "ex:Sub rdfs:subClassOf ex:Super .
         ex:S a sh:NodeShape ; sh:targetClass ex:T ;
            sh:property [ sh:path ex:link ; sh:class ex:Super ] ,
                        [ sh:path ex:colour ; sh:in ( ex:red ex:green ) ] ,
                        [ sh:path ex:code ; sh:pattern \"^[A-Z]+$\" ] ,
                        [ sh:path [ sh:inversePath ex:owns ] ; sh:minCount 1 ] .
         ex:owner ex:owns ex:ok , ex:bad .
         ex:target a ex:Sub .
         ex:ok a ex:T ; ex:link ex:target ; ex:colour ex:red ; ex:code \"AB\" .
         ex:bad a ex:T ; ex:link ex:owner ; ex:colour ex:blue ; ex:code \"ab\" .
         ex:orphan a ex:T .",
        &[("bad", "Class"), ("bad", "In"), ("bad", "Pattern"), ("orphan", "MinCount")],
    );
}

#[test]
fn or_and_not_node_and_sparql() {
    check(
        "ex:S a sh:NodeShape ; sh:targetClass ex:T ;
            sh:or ( [ sh:path ex:a ; sh:minCount 1 ] [ sh:and ( [ sh:path ex:b ; sh:minCount 1 ] [ sh:path ex:c ; sh:minCount 1 ] ) ] ) ;
            sh:not [ sh:path ex:forbidden ; sh:minCount 1 ] ;
            sh:property [ sh:path ex:p ; sh:node ex:PointShape ] ;
            sh:sparql [ sh:select \"SELECT $this WHERE { $this <https://ex.org/a> ?x . FILTER(?x > 10) }\" ] .
         ex:PointShape sh:property [ sh:path ex:x ; sh:minCount 1 ] .
         ex:viaA a ex:T ; ex:a 1 .  ex:viaBC a ex:T ; ex:b 1 ; ex:c 1 .  ex:onlyB a ex:T ; ex:b 1 .
         ex:forbid a ex:T ; ex:a 1 ; ex:forbidden 1 .  ex:badPoint a ex:T ; ex:a 1 ; ex:p [ ex:y 1 ] .  ex:big a ex:T ; ex:a 11 .",
        &[("onlyB", "Or"), ("forbid", "Not"), ("badPoint", "Node"), ("big", "Sparql")],
    );
}

#[test]
fn an_unimplemented_component_is_refused_not_skipped() {
    let store = Store::memory().unwrap();
    let doc = parse_bytes("t.ttl", format!("{P}ex:S a sh:NodeShape ; sh:targetClass ex:T ; sh:closed true .").as_bytes(), RdfFormat::Turtle).unwrap();
    let opts = LoadOptions { graph: Some(oxigraph::model::NamedNode::new_unchecked("https://ex.org/g")), ..Default::default() };
    let err = store.load(&[doc], &opts).unwrap_err().to_string();
    assert!(err.contains("sh:closed") && err.contains("does not implement"), "{err}");
}
