//! Issue 6: measurement-strategy planning on the example pump cover — sensor
//! selection from the store's rules, plans with touch points and laser
//! passes from the workpiece mesh, validation, approval and DMIS export.

mod common;

use metrograph::planning::dmis_grammar;
use metrograph::planning::dmis_program;
use metrograph::planning::lifecycle::{self, Plan};
use metrograph::planning::workpiece_mesh::WorkpieceMesh;
use metrograph::planning::{PlanError, SensorKind};
use metrograph::query;
use metrograph::store::{parse_bytes, LoadOptions, QueryOutcome, Store};
use oxigraph::io::RdfFormat;
use oxigraph::model::NamedNode;

const WP: &str = "https://w3id.org/metrograph/example/pump-cover";
const PC: &str = "https://w3id.org/metrograph/example/pump-cover/";

fn mesh() -> WorkpieceMesh {
    let p = common::repo().join("examples/pump-cover/cad/pump_cover_20k.ply");
    WorkpieceMesh::from_ply("examples/pump-cover/cad/pump_cover_20k.ply", &std::fs::read(p).unwrap()).unwrap()
}

fn plan(store: &Store, rules: Option<&str>, mesh: Option<&WorkpieceMesh>) -> Plan {
    let p = lifecycle::create(store, WP, rules, mesh).unwrap_or_else(|e| panic!("{e}"));
    lifecycle::write(store, &p).unwrap();
    p
}

/// The sensor kind that measures `characteristic` (local name) in a plan.
fn sensor_of(p: &Plan, characteristic: &str) -> Vec<SensorKind> {
    let c = format!("{PC}characteristic/{characteristic}");
    let mut k: Vec<SensorKind> = p.steps.iter().filter(|s| s.characteristics.contains(&c)).map(|s| s.kind).collect();
    k.sort();
    k
}

fn load_ttl(store: &Store, name: &str, ttl: &str, graph: &str) -> Result<(), metrograph::store::StoreError> {
    let doc = parse_bytes(name, ttl.as_bytes(), RdfFormat::Turtle)?;
    store.load(&[doc], &LoadOptions { graph: Some(NamedNode::new(graph).unwrap()), replace: false, skip_unchanged: false }).map(|_| ())
}

#[test]
fn issue_6_pump_cover_plan_follows_the_rules() {
    let store = common::example_store();
    let m = mesh();
    let p = plan(&store, None, Some(&m));
    // (characteristic, sensors expected)
    let cases: &[(&str, &[SensorKind])] = &[
        ("bore-diameter", &[SensorKind::Probe]), // 0.04 mm / 4 = 10 um: only the probe (laser MPE 15 um)
        ("bore-cylindricity", &[SensorKind::Probe]),
        ("hole-1-diameter", &[SensorKind::Probe]), // laser passes accuracy, but the deep-hole MustNot fires
        ("flange-bottom-plane-flatness", &[SensorKind::Probe]),
        ("boss-top-plane-parallelism", &[SensorKind::Probe]),     // reflective: the laser is poor on it
        ("boss-fillet-profile-of-surface", &[SensorKind::Laser]), // free-form profile, rough
        ("outlet-fillet-profile-of-surface", &[SensorKind::Laser]),
        ("top-edge-chamfer-size", &[SensorKind::Laser]),
        ("corner-round-radius", &[SensorKind::Laser]),
        ("outlet-boss-cylinder-diameter", &[SensorKind::Laser]), // rough, 0.2 mm: laser preferred 0.9 > 0.3
    ];
    for (c, want) in cases {
        assert_eq!(sensor_of(&p, c), want.to_vec(), "{c}");
    }
    // Every toleranced characteristic is planned or explained.
    let n_chars = p.requirements.len();
    let planned: std::collections::HashSet<&String> = p.steps.iter().flat_map(|s| &s.characteristics).chain(p.pattern_assignments.iter().map(|a| &a.characteristic)).collect();
    assert_eq!(planned.len() + p.gaps.len(), n_chars, "gaps: {:?}", p.gaps);
    assert!(p.gaps.is_empty(), "{:?}", p.gaps);
    // Touch counts after GPG 41, the bottom plane in the turned-over setup, sequence laser → probe.
    let bore = p.steps.iter().find(|s| s.feature.ends_with("/bore")).unwrap();
    assert_eq!(bore.points.len(), 12);
    let bottom = p.steps.iter().find(|s| s.feature.ends_with("/flange-bottom-plane")).unwrap();
    assert_eq!((bottom.points.len(), bottom.setup), (9, 2));
    let kinds: Vec<u8> = p.steps.iter().map(|s| s.kind.sequence_rank()).collect();
    assert!(kinds.windows(2).all(|w| w[0] <= w[1]), "{kinds:?}");
    // Points lie on their feature, away from its edges, approached against the normal.
    for q in &bore.points {
        let r = (q.position[0].powi(2) + q.position[1].powi(2)).sqrt();
        assert!((r - 10.0).abs() < 0.05 && q.position[2] > 1.4 && q.position[2] < 33.6, "{q:?}");
        assert!(q.normal[0] * q.position[0] + q.normal[1] * q.position[1] < 0.0, "normal points to the axis: {q:?}");
    }
    // Laser coverage is estimated from the mesh.
    for s in p.steps.iter().filter(|s| s.kind == SensorKind::Laser) {
        let c = s.coverage.unwrap();
        assert!(c > 0.5 && !s.passes.is_empty(), "{}: coverage {c}", s.feature_label);
    }
}

fn explanation(store: &Store, plan: &str, feature: &str) -> Vec<Vec<String>> {
    let q = query::library().iter().find(|q| q.name == "select_sensor_choice_explanation").unwrap();
    let doc = q.doc().unwrap();
    let b = query::bind(q.name, q.text, &doc, &[("plan".into(), plan.into()), ("feature".into(), feature.into())]).unwrap();
    let QueryOutcome::Solutions { rows, .. } = store.query_bound(b).unwrap() else { panic!() };
    rows.into_iter().map(|r| r.into_iter().map(|t| t.map(|t| t.to_string()).unwrap_or_default()).collect()).collect()
}

#[test]
fn issue_6_explanation_query_says_why_and_why_not() {
    let store = common::example_store();
    let p = plan(&store, None, None);
    let rows = explanation(&store, &p.iri, &format!("{PC}feature/bore"));
    let diam: Vec<&Vec<String>> = rows.iter().filter(|r| r[1].contains("bore diameter")).collect();
    assert_eq!(diam.len(), 3, "one row per sensor: {rows:?}");
    let find = |s: &str| diam.iter().find(|r| r[2].contains(s)).unwrap();
    assert_eq!(find("TP2")[3], "\"chosen\"");
    assert!(find("TP2")[5].contains("0.00035 mm <= target uncertainty 0.01 mm"), "{:?}", find("TP2"));
    let laser = find("KZ25");
    assert_eq!(laser[3], "\"rejected\"");
    assert!(laser[6].contains("MPE 0.015 mm > target uncertainty 0.01 mm"), "{laser:?}");
    assert!(laser[6].contains("nominal length 35 millimetre > 0.5 x nominal diameter 20 millimetre"), "{laser:?}");
    assert!(find("STIL")[6].contains("measuring range of 0.4 mm for a feature of size 20 mm"), "{:?}", find("STIL"));
}

#[test]
fn issue_6_switching_the_decision_rule_to_10_1_changes_the_selection() {
    let store = common::example_store();
    let default = plan(&store, None, None);
    let strict = plan(&store, Some("https://w3id.org/metrograph/catalogue/rules#lurpa-10-1"), None);
    // 0.2 mm / 4 = 50 um passes the laser's 15 um; / 10 = 20 um still does; the outlet boss
    // diameter (0.2 mm) stays; its coaxiality (0.1 mm: 25 um vs 10 um) moves to the probe.
    assert_eq!(sensor_of(&default, "outlet-boss-cylinder-coaxiality"), vec![SensorKind::Laser]);
    assert_eq!(sensor_of(&strict, "outlet-boss-cylinder-coaxiality"), vec![SensorKind::Probe]);
    // A rule set of the user's own, loaded into the store, with no recompiling:
    // the same rules, but without the deep-hole rule: the laser takes the holes.
    let mine = r#"@prefix mg: <https://w3id.org/metrograph#> . @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
        <https://example.org/rules/no-deep-hole> a mg:RuleSet ; rdfs:label "lab rules" ;
          mg:extends <https://w3id.org/metrograph/catalogue/rules#lurpa> ;
          mg:withoutRule <https://w3id.org/metrograph/catalogue/rules#laser-deep-internal-cylinder> ;
          mg:hasRule <https://example.org/rules/laser-holes> .
        <https://example.org/rules/laser-holes> a mg:SelectionRule ; rdfs:label "laser for holes" ;
          mg:ruleSensorClass mg:LaserLineScanner ; mg:ruleFeatureClass mg:Hole ; mg:ruleEffect mg:May ; mg:desirability 0.99 ."#;
    load_ttl(&store, "mine.ttl", mine, "https://example.org/rules/graph").unwrap();
    let lab = plan(&store, Some("https://example.org/rules/no-deep-hole"), None);
    assert_eq!(sensor_of(&default, "hole-1-position"), vec![SensorKind::Probe]);
    assert_eq!(sensor_of(&lab, "hole-1-position"), vec![SensorKind::Laser]);
    assert_eq!(sensor_of(&lab, "bore-diameter"), vec![SensorKind::Probe]);
}

#[test]
fn issue_6_bad_input_is_refused_and_leaves_the_store_as_it_was() {
    let store = common::example_store();
    let before = common::dump(&store);
    // A rule that compares an unknown property: refused by the shapes at load.
    let bad_rule = r#"@prefix mg: <https://w3id.org/metrograph#> . @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
        <https://example.org/r> a mg:SelectionRule ; rdfs:label "x" ; mg:ruleSensorClass mg:Sensor ; mg:ruleEffect mg:MustNot ;
          mg:ruleCondition [ mg:comparator ">" ; mg:leftOperand [ mg:operandOf mg:TheSensor ; mg:operandProperty mg:noSuchThing ] ;
                             mg:rightOperand [ mg:operandOf mg:TheFeature ; mg:operandProperty mg:nominalDiameter ] ] ."#;
    let e = load_ttl(&store, "bad-rule.ttl", bad_rule, "https://example.org/g1").unwrap_err().to_string();
    // The innermost reason reaches the user: the operand shape's own message and the property.
    assert!(e.contains("bad-rule.ttl") && e.contains("QuantityOperand") && e.contains("cannot compare an unknown property") && e.contains("noSuchThing"), "{e}");
    // A sensor without a repeatability: refused.
    let bad_sensor = r#"@prefix mg: <https://w3id.org/metrograph#> . @prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .
        <https://example.org/s> a mg:TouchTriggerProbe ; rdfs:label "probe without data" ; mg:isContact true ; mg:scale mg:MacroScale ."#;
    let e = load_ttl(&store, "bad-sensor.ttl", bad_sensor, "https://example.org/g2").unwrap_err().to_string();
    assert!(e.contains("repeatability"), "{e}");
    assert_eq!(common::dump(&store), before);
    // A workpiece without features: a clear error, nothing written.
    let empty = r#"@prefix mg: <https://w3id.org/metrograph#> . @prefix dcterms: <http://purl.org/dc/terms/> . @prefix unit: <http://qudt.org/vocab/unit/> .
        <https://example.org/empty> a mg:Workpiece ; dcterms:identifier "E" ; dcterms:title "empty" ; mg:unitOfLength unit:MilliM ."#;
    let doc = parse_bytes("empty.ttl", empty.as_bytes(), RdfFormat::Turtle).unwrap();
    let e = store.load(&[doc], &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("a workpiece needs at least one mg:hasFeature"), "{e}");
    let e = lifecycle::create(&store, "https://example.org/none", None, None).unwrap_err().to_string();
    assert!(e.contains("is not an mg:Workpiece"), "{e}");
    let e = lifecycle::create(&store, WP, Some("https://example.org/no-such-rules"), None).unwrap_err().to_string();
    assert!(e.contains("is not an mg:RuleSet"), "{e}");
    assert_eq!(common::dump(&store), before);
    // A tolerance without a value: that characteristic is a reported gap, the rest is planned.
    let store = Store::memory().unwrap();
    store.init().unwrap();
    let text = std::fs::read_to_string(common::repo().join("examples/pump-cover/product.ttl")).unwrap();
    let cut = text.replacen("mg:toleranceValue [ a qudt:QuantityValue ; qudt:numericValue 1E-2 ; qudt:unit unit:MilliM ] .", "mg:toleranceValue [ a qudt:QuantityValue ; qudt:unit unit:MilliM ] .", 1);
    assert_ne!(cut, text);
    let doc = parse_bytes("product-no-value.ttl", cut.as_bytes(), RdfFormat::Turtle).unwrap();
    if store.load(&[doc], &LoadOptions::default()).is_ok() {
        let p = lifecycle::create(&store, WP, None, None).unwrap();
        let g = p.gaps.iter().find(|g| g.characteristic.ends_with("bore-cylindricity")).expect("a gap for the cylindricity");
        assert!(g.reason.contains("no value"), "{}", g.reason);
        assert!(!p.steps.is_empty());
    }
    // A mesh without face labels.
    let e = WorkpieceMesh::from_ply("plain.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
        .unwrap_err();
    assert!(matches!(e, PlanError::Mesh(ref m) if m.contains("face_id")), "{e}");
}

#[test]
fn issue_6_validate_refuses_collisions_then_approve_and_export_dmis() {
    let store = common::example_store();
    let m = mesh();
    let p = plan(&store, None, Some(&m));
    assert!(matches!(lifecycle::approve(&store, &p.iri, "A. Metrologist"), Err(PlanError::Refused(_))), "a draft cannot be approved");
    assert!(matches!(dmis_program::export(&store, &p.iri), Err(PlanError::Refused(_))), "a draft cannot be exported");
    // 3 mm clearance: the stylus cannot get into the 6 mm pin hole; refused, step and point named.
    let v = lifecycle::validate(&store, &p.iri, &m, Some(3.0), "test").unwrap();
    assert!(!v.validated);
    assert!(v.collisions.iter().any(|c| c.contains("(pin hole), point")), "{:?}", v.collisions);
    // The scanner's body is checked along its passes too: with 3 mm it dips under the table.
    assert!(v.collisions.iter().any(|c| c.contains("Kreon Zephyr KZ25 pass") && c.contains("sensor body")), "{:?}", v.collisions);
    assert_eq!(lifecycle::status(&store, &p.iri).unwrap().0, lifecycle::Status::Draft);
    let v = lifecycle::validate(&store, &p.iri, &m, None, "test").unwrap();
    assert!(v.validated, "{:?}", v.collisions);
    assert!(v.touches_checked >= 100);
    assert!(v.sensor_poses_checked >= 20, "{}", v.sensor_poses_checked);
    lifecycle::approve(&store, &p.iri, "A. Metrologist").unwrap();
    assert_eq!(lifecycle::status(&store, &p.iri).unwrap().0, lifecycle::Status::Approved);
    let prog = dmis_program::export(&store, &p.iri).unwrap();
    let s = dmis_grammar::check(&prog.text).unwrap_or_else(|e| panic!("{e:?}\n{}", prog.text));
    // Each toleranced characteristic exactly once (the grammar checks definitions and reports).
    assert_eq!(s.tolerances, p.requirements.len());
    assert_eq!(s.points, p.steps.iter().map(|s| s.points.len()).sum::<usize>());
    for r in &p.requirements {
        let l = dmis_program::label(&r.characteristic);
        assert_eq!(prog.text.matches(&format!("T({l})=")).count(), 1, "{l}");
    }
    assert!(prog.text.contains("$$ MG-SCAN S(KZ25) F(BOSS_FILLET) PASS 1"));
    assert!(prog.text.contains("$$ approved by A. Metrologist"));
}

/// Traceability: the plan graph's software node names the build it came
/// from (`mg:softwareBuild`, the checkout's git commit), beside the crate
/// version, and the store still conforms to its shapes.
#[test]
fn plan_graph_software_names_its_build() {
    let store = common::example_store();
    let p = plan(&store, None, None);
    let q = format!(
        "SELECT ?sw ?version ?build WHERE {{ GRAPH <{}/graph> {{ ?a <http://www.w3.org/ns/prov#wasAssociatedWith> ?sw . ?sw a <https://w3id.org/metrograph#Software> ; <https://w3id.org/metrograph#softwareVersion> ?version . OPTIONAL {{ ?sw <https://w3id.org/metrograph#softwareBuild> ?build }} }} }}",
        p.iri
    );
    let QueryOutcome::Solutions { rows, .. } = store.query(&q).unwrap() else { panic!() };
    assert_eq!(rows.len(), 1, "one software node: {rows:?}");
    let text = |k: usize| match &rows[0][k] {
        Some(oxigraph::model::Term::Literal(l)) => Some(l.value().to_string()),
        Some(oxigraph::model::Term::NamedNode(n)) => Some(n.as_str().to_string()),
        _ => None,
    };
    assert_eq!(text(1).as_deref(), Some(env!("CARGO_PKG_VERSION")));
    // The test binary and the library were built from this checkout.
    let head = std::process::Command::new("git").args(["rev-parse", "HEAD"]).current_dir(common::repo()).output().ok().filter(|o| o.status.success());
    match head.map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string()) {
        Some(commit) => {
            assert_eq!(text(2), Some(commit.clone()));
            assert!(text(0).unwrap().ends_with(&format!("metrograph-{}+{commit}", env!("CARGO_PKG_VERSION"))), "{:?}", text(0));
        }
        None => assert_eq!(text(2), None, "no build recorded outside a checkout"),
    }
    let report = store.validate().unwrap();
    assert!(report.conforms(), "{report:?}");
}
