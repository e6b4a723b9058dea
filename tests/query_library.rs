//! Every library query, run with its documented example parameters against
//! the example pump cover plus the inspection fixture, gives the result
//! checked in as `tests/data/queries/<name>.tsv` (SPARQL 1.1 TSV).

mod common;

use std::collections::BTreeSet;

use metrograph::query::{self, format_outcome, OutputFormat};
use metrograph::store::sparql_text;

fn check(store: &metrograph::store::Store, q: &query::LibraryQuery) {
    let doc = q.doc().unwrap();
    let bound = query::bind(q.name, q.text, &doc, &doc.example).unwrap();
    let outcome = store.query_bound(bound).unwrap_or_else(|e| panic!("{}: {e}", q.name));
    let tsv = String::from_utf8(format_outcome(&outcome, OutputFormat::Tsv).unwrap()).unwrap();
    common::check_file(&common::data(&format!("queries/{}.tsv", q.name)), &tsv);
}

#[test]
fn every_library_query_answers_as_expected_on_the_example_part() {
    let store = common::example_store_with_fixture();
    common::add_example_plan(&store);
    for q in query::library() {
        check(&store, q);
    }
}

#[test]
fn library_lists_exactly_the_files_in_queries_dir() {
    let on_disk: BTreeSet<String> = std::fs::read_dir(common::repo().join("queries"))
        .unwrap()
        .filter_map(|e| {
            let p = e.unwrap().path();
            (p.extension()? == "rq").then(|| p.file_stem().unwrap().to_string_lossy().into_owned())
        })
        .collect();
    let listed: BTreeSet<String> = query::library().iter().map(|q| q.name.to_owned()).collect();
    assert_eq!(on_disk, listed);
    assert!(listed.len() >= 12, "the library must hold at least 12 queries");
}

#[test]
fn every_query_documents_itself_and_uses_its_parameters() {
    for q in query::library() {
        let doc = q.doc().unwrap();
        assert!(doc.title.ends_with('.'), "{}: the title is a sentence", q.name);
        assert!(!doc.description.is_empty() || doc.params.len() <= 1, "{}: say what it answers", q.name);
        for p in &doc.params {
            assert!(q.text.contains(&format!("?{}", p.name)), "{}: parameter {} is not a variable of the query", q.name, p.name);
            assert!(!p.description.is_empty(), "{}: parameter {} needs a description", q.name, p.name);
        }
        for (k, _) in &doc.example {
            assert!(doc.params.iter().any(|p| &p.name == k), "{}: example uses undeclared {k}", q.name);
        }
        assert!(q.text.contains("# example:"), "{}: needs an example line", q.name);
    }
}

/// The remote backend sends the bound algebra as text: for every library
/// query the text gives the same answers as the algebra.
#[test]
fn bound_library_queries_survive_the_trip_through_text() {
    let store = common::example_store_with_fixture();
    for q in query::library() {
        let doc = q.doc().unwrap();
        let bound = query::bind(q.name, q.text, &doc, &doc.example).unwrap();
        let text = sparql_text::to_sparql_text(&bound.algebra);
        let via_text = store.query(&text).unwrap_or_else(|e| panic!("{}: {e}\n{text}", q.name));
        let direct = store.query_bound(bound).unwrap();
        assert_eq!(via_text, direct, "{}: text changes the answers:\n{text}", q.name);
    }
}

/// Regression for the parenthesis loss found while building issue 2:
/// `(?u - ?l) * 1000` must not become `?u - ?l * 1000`.
#[test]
fn issue_2_arithmetic_keeps_its_grouping_through_text() {
    let q = spargebra::SparqlParser::new().parse_query("SELECT ?x WHERE { BIND((5 - 3) * 1000 AS ?x) }").unwrap();
    let store = metrograph::store::Store::memory().unwrap();
    let text = sparql_text::to_sparql_text(&q);
    let out = store.query(&text).unwrap();
    let metrograph::store::QueryOutcome::Solutions { rows, .. } = out else { panic!() };
    assert_eq!(rows[0][0].as_ref().unwrap().to_string(), "\"2000\"^^<http://www.w3.org/2001/XMLSchema#integer>");
}

#[test]
fn decision_rule_is_data_changing_it_changes_the_candidates() {
    let store = common::example_store();
    let q = query::library().iter().find(|q| q.name == "select_candidate_sensors_for_feature").unwrap();
    let doc = q.doc().unwrap();
    let verdicts = |params: &[(String, String)]| {
        let out = store.query_bound(query::bind(q.name, q.text, &doc, params).unwrap()).unwrap();
        let metrograph::store::QueryOutcome::Solutions { variables, rows } = out else { panic!() };
        let (l, v) = (variables.iter().position(|x| x.as_str() == "label").unwrap(), variables.iter().position(|x| x.as_str() == "verdict").unwrap());
        rows.iter().map(|r| format!("{}={}", lit(&r[l]), lit(&r[v]))).collect::<Vec<_>>()
    };
    // Outlet bore, tightest tolerance 0.05 mm: 4:1 asks for 12.5 um, so the
    // laser (MPE 15 um) is rejected and the probe (0.35 um) is a candidate.
    let bore = verdicts(&[("feature".into(), "https://w3id.org/metrograph/example/pump-cover/feature/outlet-bore".into())]);
    assert!(bore.contains(&"Renishaw TP2=candidate".to_owned()), "{bore:?}");
    assert!(bore.contains(&"Kreon Zephyr KZ25=rejected".to_owned()), "{bore:?}");
    // Outlet boss cylinder, tightest 0.1 mm: 4:1 asks for 25 um (laser passes),
    // 10:1 for 10 um (laser fails).
    let cyl = "https://w3id.org/metrograph/example/pump-cover/feature/outlet-boss-cylinder".to_owned();
    let before = verdicts(&[("feature".into(), cyl.clone())]);
    assert!(before.contains(&"Kreon Zephyr KZ25=candidate".to_owned()), "{before:?}");
    // Make 10:1 the store's default rule: data, no recompilation.
    store
        .update(
            "PREFIX mg: <https://w3id.org/metrograph#>
                 DELETE { GRAPH ?g { ?r mg:isDefaultRule ?v } } INSERT { GRAPH ?g { ?r mg:isDefaultRule ?nv } }
                 WHERE { GRAPH ?g { ?r a mg:DecisionRule ; mg:isDefaultRule ?v } BIND(?r = mg:tur-10-1 AS ?nv) }",
        )
        .unwrap();
    let after = verdicts(&[("feature".into(), cyl.clone())]);
    assert!(after.contains(&"Kreon Zephyr KZ25=rejected".to_owned()), "{after:?}"); // 0.1/10 = 10 um < 15 um
                                                                                    // Naming a rule explicitly wins over the default.
    let explicit = verdicts(&[("feature".into(), cyl), ("rule".into(), "mg:tur-4-1".into())]);
    assert!(explicit.contains(&"Kreon Zephyr KZ25=candidate".to_owned()), "{explicit:?}");
}

fn lit(t: &Option<oxigraph::model::Term>) -> String {
    match t {
        Some(oxigraph::model::Term::Literal(l)) => l.value().to_owned(),
        Some(other) => other.to_string(),
        None => String::new(),
    }
}
