//! The binary as a user meets it: commands, output, diagnostics on stderr
//! and the documented exit codes.

mod common;

use std::path::Path;
use std::process::{Command, Output};

fn run(store: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_metrograph")).current_dir(common::repo()).arg("--store").arg(store).args(args).env_remove("METROGRAPH_STORE").env_remove("METROGRAPH_ENDPOINT").output().expect("run metrograph")
}

/// Runs and checks the exit code and that stdout/stderr contain the fragments.
fn check(store: &Path, args: &[&str], code: i32, stdout_has: &[&str], stderr_has: &[&str]) -> String {
    let out = run(store, args);
    let (so, se) = (String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned());
    assert_eq!(out.status.code(), Some(code), "{args:?}\nstdout:\n{so}\nstderr:\n{se}");
    for s in stdout_has {
        assert!(so.contains(s), "{args:?}: stdout lacks `{s}`:\n{so}");
    }
    for s in stderr_has {
        assert!(se.contains(s), "{args:?}: stderr lacks `{s}`:\n{se}");
    }
    so
}

#[test]
fn readme_main_job_inspect_builds_validates_and_answers_the_library() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let out = check(&store, &["inspect", "examples/pump-cover"], 0, &["validation: conforms", "pin hole", "Renishaw TP2"], &["loading 1 model file"]);
    for q in metrograph::query::library() {
        assert!(out.contains(&q.path()), "inspect did not answer {}", q.name);
    }
    // Running it again changes nothing and still succeeds.
    check(&store, &["inspect", "examples/pump-cover"], 0, &["unchanged"], &[]);
    let json = check(&store, &["--json", "inspect", "examples/pump-cover"], 0, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["validation"]["conforms"], true);
    assert_eq!(v["queries"].as_array().unwrap().len(), metrograph::query::library().len());
}

#[test]
fn issue_6_inspect_plans_validates_approves_and_writes_dmis_beside_the_store() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let dmi = dir.path().join("pump-cover.dmi");
    let json = check(&store, &["--json", "inspect", "examples/pump-cover"], 0, &[], &["planning <https://w3id.org/metrograph/example/pump-cover>"]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let plan = &v["plans"][0];
    assert_eq!(plan["plan"], "https://w3id.org/metrograph/example/pump-cover/plan/1");
    assert_eq!((plan["reused"].as_bool(), plan["validated"].as_bool(), plan["approved"].as_bool()), (Some(false), Some(true), Some(true)), "{plan}");
    assert_eq!(plan["unplanned"].as_array().map(Vec::len), Some(0), "{plan}");
    assert_eq!(plan["dmis"]["file"].as_str().map(std::path::PathBuf::from), Some(dmi.clone()));
    // The program on disk is the one reported, and it passes our DMIS grammar
    // with every toleranced characteristic reported once.
    let text = std::fs::read_to_string(&dmi).unwrap();
    assert_eq!(plan["dmis"]["sha256"].as_str(), Some(metrograph::store::sha256_hex(text.as_bytes()).as_str()));
    let summary = metrograph::planning::dmis_grammar::check(&text).unwrap_or_else(|e| panic!("{e:?}"));
    assert_eq!(Some(summary.tolerances as u64), plan["dmis"]["characteristics"].as_u64());
    // The explanation query was asked about this plan.
    let explained = v["queries"].as_array().unwrap().iter().find(|q| q["query"] == "select_sensor_choice_explanation").unwrap();
    assert_eq!(explained["params"]["plan"], plan["plan"]);
    assert!(!explained["results"]["results"]["bindings"].as_array().unwrap().is_empty());
    // Again: nothing it reads changed, so the approved plan is kept and the
    // program left alone.
    let out = check(&store, &["inspect", "examples/pump-cover"], 0, &["same content hashes): kept", "unchanged"], &[]);
    assert!(out.contains("pump-cover/plan/1>"), "{out}");
    assert!(!out.contains("pump-cover/plan/2"), "{out}");
    // The store records who approved it and what it was made from.
    let q = "PREFIX prov: <http://www.w3.org/ns/prov#> PREFIX mg: <https://w3id.org/metrograph#> \
             SELECT ?graph WHERE { <https://w3id.org/metrograph/example/pump-cover/plan/1/planning> prov:used ?e . ?e prov:specializationOf ?graph ; mg:sha256 ?h } ORDER BY ?graph";
    check(&store, &["query", "--sparql", q, "--format", "tsv"], 0, &["<https://w3id.org/metrograph/example/pump-cover/graph>", "<https://w3id.org/metrograph/graph/catalogue>"], &[]);
    // A person can approve instead: the PROV agent is then that name.
    let other = dir.path().join("other").join("store");
    let out = check(&other, &["inspect", "examples/pump-cover", "--approved-by", "A. Metrologist"], 0, &["approved by A. Metrologist"], &[]);
    assert!(dir.path().join("other").join("pump-cover.dmi").is_file(), "{out}");
    let q = "PREFIX prov: <http://www.w3.org/ns/prov#> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> PREFIX mg: <https://w3id.org/metrograph#> \
             SELECT ?name WHERE { ?a a mg:PlanApproval ; prov:wasAssociatedWith/rdfs:label ?name }";
    check(&other, &["query", "--sparql", q, "--format", "tsv"], 0, &["\"A. Metrologist\""], &[]);
    check(&other, &["inspect", "examples/pump-cover", "--approved-by", " "], 2, &[], &["--approved-by needs a name"]);
}

#[test]
fn init_load_query_export_graphs_drop() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    check(&store, &["init"], 0, &["store ready"], &[]);
    check(&store, &["load", "examples/pump-cover/product.ttl"], 0, &["ProductGraph"], &[]);
    let wp = "https://w3id.org/metrograph/example/pump-cover";
    let csv = check(&store, &["query", "select_tightest_tolerance_per_feature", "--param", &format!("workpiece={wp}"), "--format", "csv"], 0, &["pin hole,0.012,3"], &[]);
    assert!(csv.starts_with("feature,featureLabel,tightestToleranceMm,characteristics"), "{csv}");
    let json = check(&store, &["query", "queries/select_datums_of_workpiece.rq", "--param", &format!("workpiece={wp}"), "--format", "json"], 0, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["results"]["bindings"].as_array().unwrap().len(), 4, "W3C SPARQL JSON with four datums");
    check(&store, &["query", "--sparql", "ASK { ?s a <https://w3id.org/metrograph#Workpiece> }"], 0, &["true"], &[]);
    check(&store, &["graphs"], 0, &["ProductGraph", "examples/pump-cover/product.ttl"], &[]);
    check(&store, &["export", &format!("{wp}/graph"), "--format", "nquads"], 0, &[&format!("<{wp}/graph> .")], &[]);
    check(&store, &["validate"], 0, &["conforms"], &[]);
    check(&store, &["drop", &format!("{wp}/graph")], 0, &["dropped"], &[]);
    check(&store, &["export", &format!("{wp}/graph")], 3, &[], &["no graph"]);
}

#[test]
fn bad_input_exit_codes_and_messages() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    // A missing store: exit 4, and nothing is created.
    check(&store, &["graphs"], 4, &[], &["no store at", "metrograph init"]);
    assert!(!store.exists());
    check(&store, &["init"], 0, &[], &[]);
    // A store whose parents are missing is made with them; one under a
    // regular file cannot be: exit 4, saying why.
    check(&dir.path().join("a").join("b").join("store"), &["init"], 0, &[], &[]);
    std::fs::write(dir.path().join("plain-file"), b"x").unwrap();
    check(&dir.path().join("plain-file").join("store"), &["init"], 4, &[], &["cannot create the directory"]);
    // Regression (session 6): a corrupt store is an error, exit 4, not a
    // crash. RocksDB's error string is freed by Rust's allocator inside
    // Oxigraph; with mimalloc as the allocator of Rust alone that was a
    // segmentation fault, so mimalloc now replaces malloc for C++ too.
    let corrupt = dir.path().join("corrupt");
    std::fs::create_dir(&corrupt).unwrap();
    std::fs::write(corrupt.join("CURRENT"), b"garbage\n").unwrap();
    check(&corrupt, &["graphs"], 4, &[], &["Corruption"]);
    // Usage error: exit 2.
    check(&store, &["query"], 2, &[], &["Usage"]);
    // Unknown parameter: exit 3, names the declared ones.
    check(&store, &["query", "select_datums_of_workpiece", "--param", "part=x"], 3, &[], &["unknown parameter `part`", "`workpiece`"]);
    check(&store, &["query", "select_datums_of_workpiece"], 3, &[], &["parameter `workpiece` is required"]);
    check(&store, &["query", "select_datums_of_workpiece", "--param", "workpiece=not an iri"], 3, &[], &["not an absolute IRI"]);
    check(&store, &["query", "no_such_query"], 3, &[], &["neither a .rq file nor a library query"]);
    // A malformed file: exit 3, the file and position named, nothing written.
    let bad = dir.path().join("bad.ttl");
    std::fs::write(&bad, "@prefix mg: <https://w3id.org/metrograph#> .\n<https://ex.org/w> a mg:Workpiece ;;; \"oops\n").unwrap();
    let before = check(&store, &["graphs"], 0, &[], &[]);
    check(&store, &["load", bad.to_str().unwrap()], 3, &[], &["bad.ttl", "line"]);
    assert_eq!(before, check(&store, &["graphs"], 0, &[], &[]));
    // A file violating the shapes: exit 3 with focus node and message.
    let thin = dir.path().join("thin.ttl");
    std::fs::write(&thin, "@prefix mg: <https://w3id.org/metrograph#> .\n<https://ex.org/w> a mg:Workpiece .\n").unwrap();
    check(&store, &["load", thin.to_str().unwrap()], 3, &[], &["thin.ttl", "focus node <https://ex.org/w>", "dcterms:identifier"]);
    assert_eq!(before, check(&store, &["graphs"], 0, &[], &[]));
}

#[test]
fn help_lists_commands_and_exit_codes() {
    let dir = tempfile::tempdir().unwrap();
    let out = check(&dir.path().join("s"), &["--help"], 0, &["inspect", "query", "validate", "export", "Exit codes"], &[]);
    assert!(out.contains("--json"));
}

#[test]
fn geom_segment_matches_the_block_to_its_nominal_faces() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let out = dir.path().join("seg.ply");
    let json = check(&store, &["--json", "geom", "segment", "tests/data/cad/block_20k.ply", "--nominal", "tests/data/cad/block.faces.json", "--out", out.to_str().unwrap()], 0, &["\"regions\""], &[]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let regions = v["regions"].as_array().unwrap();
    assert_eq!(v["vertices"], 20379);
    // The run's provenance: software, version, inputs and output by content hash.
    assert_eq!(v["run"]["command"], "geom segment");
    assert_eq!(v["run"]["inputs"].as_array().unwrap().len(), 2, "mesh and nominal features");
    let hash = |p: &std::path::Path| metrograph::store::sha256_hex(&std::fs::read(p).unwrap());
    assert_eq!(v["run"]["inputs"][0]["sha256"], hash(&common::repo().join("tests/data/cad/block_20k.ply")));
    assert_eq!(v["run"]["outputs"][0]["sha256"], hash(&out));
    // ... and the build: the checkout's commit (the binary was built from
    // this checkout), or "unknown" where git cannot say.
    let head = std::process::Command::new("git").args(["rev-parse", "HEAD"]).current_dir(common::repo()).output().ok().filter(|o| o.status.success());
    let expected = head.map_or("unknown".to_string(), |o| String::from_utf8_lossy(&o.stdout).trim().to_string());
    assert_eq!(v["run"]["build"], expected.as_str());
    assert!(v["seconds"].as_f64().unwrap() > 0.0);
    // Every B-rep face of the block is realised by a region, and every region realises one.
    assert_eq!(v["unmatched_nominals"], serde_json::json!([]), "{json}");
    assert!(regions.iter().all(|r| !r["matches"].is_null()), "{json}");
    let bore = regions.iter().find(|r| r["primitive"] == "cylinder" && (r["parameters"]["radius"].as_f64().unwrap() - 4.0).abs() < 4e-3);
    assert!(bore.is_some(), "the Ø8 countersunk hole is a cylinder of radius 4 within 0.1 %: {json}");
    let header = std::fs::read(&out).unwrap();
    let header = String::from_utf8_lossy(&header[..400]);
    assert!(header.contains("property int region") && header.contains("property int surface_type"), "{header}");
    // A nominal list with an unknown type is refused before any work.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, r#"[{"id": "x", "type": "nurbs"}]"#).unwrap();
    check(&store, &["geom", "segment", "tests/data/cad/block_20k.ply", "--nominal", bad.to_str().unwrap()], 3, &[], &["unknown type `nurbs`"]);
}

#[test]
fn geom_segment_meshes_a_point_cloud_as_one_scanner_view() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    // A 40 × 20 mm height field at 0.5 mm, tilted, as XYZ text: a plane
    // with a cylindrical groove of radius 5 mm along y.
    let mut text = String::new();
    for j in 0..=40 {
        for i in 0..=80 {
            let (x, y) = (-20.0 + 0.5 * i as f64, 0.5 * j as f64);
            let z = if x.abs() < 4.0 { 3.0 - (25.0 - x * x).sqrt() } else { 0.0 };
            // Turned by atan(0.3) about y (and scaled by √1.09): the view is not z.
            text.push_str(&format!("{} {} {}\n", x + 0.3 * z, y, z - 0.3 * x));
        }
    }
    let xyz = dir.path().join("scan.xyz");
    std::fs::write(&xyz, text).unwrap();
    let json = check(&store, &["--json", "geom", "segment", xyz.to_str().unwrap()], 0, &["\"triangulated_scan\""], &[]);
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["vertices"], 81 * 41);
    assert_eq!(v["scan"]["triangulated_scan"]["overlaps"], 0, "{json}");
    assert!(v["faces"].as_u64().unwrap() > 2 * 70 * 35, "most of the grid is meshed: {json}");
    assert!(!v["regions"].as_array().unwrap().is_empty());
    // Two points are no scan.
    std::fs::write(&xyz, "0 0 0\n1 0 0\n").unwrap();
    check(&store, &["geom", "segment", xyz.to_str().unwrap()], 3, &[], &["cannot triangulate the scan: 2 points"]);
}

/// `geom register --nominal` refuses what cannot name the surfaces: a model
/// that is not a PLY, a PLY without `face_id`, surface ids that are not
/// face ids, and surfaces no triangle carries. Nothing runs.
#[test]
fn geom_register_nominal_refuses_what_cannot_name_the_surfaces() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let scan = "tests/data/multisensor/pump_cover/probe.ply";
    let faces = "tests/data/cad/pump_cover.faces.json";
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_owned()
    };
    let stl = write("part.stl", "solid x\nendsolid x\n");
    let no_label = write("plain.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
    let named = write("named.json", r#"[{"id": "top", "type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}]"#);
    let elsewhere = write("elsewhere.json", r#"[{"id": 999, "type": "plane", "point": [0, 0, 0], "normal": [0, 0, 1]}]"#);
    let flat = write("flat.json", r#"[{"id": 1, "type": "plane", "point": [0, 0, 0], "normal": [0, 0, 0]}]"#);
    let open_cone = write("cone.json", r#"[{"id": 1, "type": "cone", "apex": [0, 0, 0], "axis_direction": [0, 0, 1], "half_angle_deg": 95}]"#);
    let cad = "tests/data/cad/pump_cover_20k.ply";
    let cases: &[(&str, &str, i32, &str)] = &[
        (cad, &flat, 3, "feature `1` (plane): `normal` has zero length"),
        (cad, &open_cone, 3, "`half_angle_deg` is 95; a cone's is below 90"),
        (&stl, faces, 2, "is not a PLY file"),
        (&no_label, faces, 3, "no `face_id`"),
        (cad, &named, 3, "surface `top`: its id must be an integer"),
        (cad, &elsewhere, 3, "no triangle of the mesh carries the label of a nominal surface"),
        (cad, "tests/data/cad/no-such.json", 3, "no-such.json"),
    ];
    for (model, nominal, code, message) in cases {
        check(&store, &["geom", "register", "--scene", scan, "--model", model, "--nominal", nominal], *code, &[], &[message]);
        check(&store, &["geom", "register-views", scan, scan, "--model", model, "--nominal", nominal], *code, &[], &[message]);
    }
    // register-views' model options without a model say so.
    for option in [&["--nominal", faces][..], &["--model-samples", "5"], &["--toward-sensor", "none"]] {
        let mut args = vec!["geom", "register-views", scan, scan];
        args.extend(option);
        check(&store, &args, 2, &[], &["they need --model"]);
    }
}

/// An output file that is one of the inputs is refused before any work
/// (exit 2), the input left as it was: `geom register --scene S --out S`
/// replaced the raw scan with the moved one and exited 0, and its run
/// record then hashed the output as the input. A hard link counts as the
/// same file.
#[test]
fn an_output_over_an_input_is_refused_and_the_input_kept() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    let scan = dir.path().join("scan.ply");
    std::fs::copy("tests/data/multisensor/pump_cover/scan_view1.ply", &scan).unwrap();
    let mesh = dir.path().join("block.ply");
    std::fs::copy("tests/data/cad/block_20k.ply", &mesh).unwrap();
    let link = dir.path().join("link.ply");
    std::fs::hard_link(&scan, &link).unwrap();
    let before = (std::fs::read(&scan).unwrap(), std::fs::read(&mesh).unwrap());
    let (s, m, l) = (scan.to_str().unwrap(), mesh.to_str().unwrap(), link.to_str().unwrap());
    let view2 = "tests/data/multisensor/pump_cover/scan_view2.ply";
    for args in [
        vec!["geom", "register", "--scene", s, "--model", view2, "--out", s],
        vec!["geom", "register", "--scene", view2, "--model", s, "--out", s],
        vec!["geom", "register", "--scene", s, "--model", view2, "--out", l],
        vec!["geom", "register-views", s, view2, "--out", s],
        vec!["geom", "curvature", m, "--out", m],
        vec!["geom", "segment", m, "--out", m],
    ] {
        check(&store, &args, 2, &[], &["would overwrite the data read"]);
    }
    assert!(before == (std::fs::read(&scan).unwrap(), std::fs::read(&mesh).unwrap()), "an input changed");
}

const PC: &str = "https://w3id.org/metrograph/example/pump-cover/";
const PROBE: &str = "tests/data/multisensor/pump_cover/probe.ply";
const CAD_MESH: &str = "tests/data/cad/pump_cover_20k.ply";

fn graph_count(store: &Path) -> usize {
    let out = check(store, &["--json", "graphs"], 0, &[], &[]);
    serde_json::from_str::<serde_json::Value>(&out).unwrap().as_array().unwrap().len()
}

/// The rows of a library query's SPARQL JSON results, each as variable → value.
fn query_rows(store: &Path, name: &str, param: &str) -> Vec<std::collections::BTreeMap<String, String>> {
    let out = check(store, &["query", name, "--param", param, "--format", "json"], 0, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    v["results"]["bindings"].as_array().unwrap().iter().map(|b| b.as_object().unwrap().iter().map(|(k, x)| (k.clone(), x["value"].as_str().unwrap().to_owned())).collect()).collect()
}

/// `geom register --record` writes the run into the store: the fixture's
/// raw probe points are found by their hash, so the lineage query walks from
/// the registered shape to the touch probe and its calibration; the
/// recorded matrix is the printed one; and a second run on the moved file
/// names the first run's shape as its input, so its lineage goes through
/// both runs to the same acquisition.
#[test]
fn issue_4_a_recorded_registration_traces_back_to_its_acquisition() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    check(&store, &["init"], 0, &[], &[]);
    check(&store, &["load", "examples/pump-cover/product.ttl", "tests/data/kb/pump-cover-inspection.trig"], 0, &[], &[]);
    let graphs = graph_count(&store);
    let moved = dir.path().join("moved.ply");
    let moved_s = moved.to_str().unwrap();
    let out = check(&store, &["--json", "geom", "register", "--scene", PROBE, "--model", CAD_MESH, "--record", "--out", moved_s], 0, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rec = &v["recorded"];
    assert_eq!(rec["inputs"][0]["entity"], format!("{PC}raw/probe"));
    assert_eq!(rec["inputs"][0]["class"], "RawDataSet");
    assert_eq!(rec["inputs"][0]["execution"], format!("{PC}execution/fixture-1"));
    assert_eq!(rec["inputs"][0]["known"], true);
    assert_eq!(rec["inputs"][1]["known"], false, "the CAD mesh is not in the fixture: {rec}");
    assert!(rec["inputs"][1]["entity"].as_str().unwrap().starts_with("https://w3id.org/metrograph/file/sha256-"), "{rec}");
    let registered = rec["result"].as_str().unwrap().to_owned();
    assert_eq!(graph_count(&store), graphs + 1);

    let lineage = query_rows(&store, "select_lineage_of_result", &format!("result={registered}"));
    let probe_row = lineage.iter().find(|r| r["input"] == format!("{PC}raw/probe")).unwrap_or_else(|| panic!("no raw probe in the lineage: {lineage:?}"));
    assert_eq!(probe_row["sensorLabel"], "Renishaw TP2");
    assert_eq!(probe_row["calibration"], format!("{PC}calibration/tp2-2026-12-01"));
    assert_eq!(probe_row["algorithm"], "point-to-plane registration: a coarse step, then trimmed point-to-plane ICP");
    assert!(probe_row["parameters"].contains("coarse=overlap"), "{probe_row:?}");

    // The stored transform is the printed one, number for number.
    let sparql = format!("PREFIX mg: <https://w3id.org/metrograph#> SELECT ?m ?pairs WHERE {{ <{registered}> mg:registrationTransform ?t . ?t mg:matrix4x4 ?m ; mg:pairCount ?pairs }}");
    let out = check(&store, &["query", "--sparql", &sparql, "--format", "json"], 0, &[], &[]);
    let q: serde_json::Value = serde_json::from_str(&out).unwrap();
    let stored: Vec<f64> = q["results"]["bindings"][0]["m"]["value"].as_str().unwrap().split(' ').map(|x| x.parse().unwrap()).collect();
    let printed: Vec<f64> = v["matrix"].as_array().unwrap().iter().flat_map(|row| row.as_array().unwrap().iter().map(|x| x.as_f64().unwrap())).collect();
    // Bit for bit: the store's literals are Rust's shortest round-trip form
    // and the JSON is parsed correctly rounded (serde_json's `float_roundtrip`).
    assert_eq!(stored.len(), 16);
    assert_eq!(stored, printed);
    assert_eq!(q["results"]["bindings"][0]["pairs"]["value"], v["pairs"].to_string());

    // The execution's registrations list it beside the fixture's two.
    let registrations = query_rows(&store, "select_registrations_of_execution", &format!("execution={PC}execution/fixture-1"));
    assert_eq!(registrations.len(), 3, "{registrations:?}");
    let ours = registrations.iter().find(|r| r["run"] == rec["run"].as_str().unwrap()).unwrap_or_else(|| panic!("{registrations:?}"));
    assert_eq!(ours["data"], format!("{PC}raw/probe"));
    assert_eq!(ours["pairs"], v["pairs"].to_string());
    assert_eq!(ours["unit"], "http://qudt.org/vocab/unit/MilliM");
    assert_eq!(ours["translationStd"].parse::<f64>().unwrap(), v["uncertainty"]["translation_std"].as_f64().unwrap(), "{ours:?}");
    assert_eq!(ours["rotationStdDeg"].parse::<f64>().unwrap(), v["uncertainty"]["rotation_std_deg"].as_f64().unwrap(), "{ours:?}");
    assert_eq!(ours["residualSigma"].parse::<f64>().unwrap(), v["uncertainty"]["residual_sigma"].as_f64().unwrap(), "{ours:?}");

    // The moved file is the registered shape, by its hash.
    let sha = metrograph::store::sha256_hex(&std::fs::read(&moved).unwrap());
    let found = query_rows(&store, "select_entities_with_sha256", &format!("sha256={sha}"));
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(found[0]["entity"], registered);
    assert_eq!(found[0]["class"], "https://w3id.org/metrograph#RegisteredShape");
    assert_eq!(found[0]["execution"], format!("{PC}execution/fixture-1"));

    let out = check(&store, &["--json", "geom", "register", "--scene", moved_s, "--model", CAD_MESH, "--coarse", "none", "--record"], 0, &[], &[]);
    let v2: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v2["recorded"]["inputs"][0]["entity"], registered);
    let second = v2["recorded"]["result"].as_str().unwrap();
    let lineage = query_rows(&store, "select_lineage_of_result", &format!("result={second}"));
    let runs: std::collections::BTreeSet<&str> = lineage.iter().map(|r| r["run"].as_str()).collect();
    assert_eq!(runs.len(), 2, "{lineage:?}");
    assert!(lineage.iter().any(|r| r["input"] == format!("{PC}raw/probe") && r["sensorLabel"] == "Renishaw TP2"), "{lineage:?}");
    assert_eq!(graph_count(&store), graphs + 2);
    // The inspection's algorithm summary counts the two new runs.
    let algorithms = query_rows(&store, "select_algorithm_versions_of_inspection", &format!("execution={PC}execution/fixture-1"));
    let ours = algorithms.iter().find(|r| r["algorithm"].starts_with("point-to-plane registration")).unwrap_or_else(|| panic!("{algorithms:?}"));
    assert_eq!(ours["runs"], "2");

    // Several views: one registered shape, one transform per view, each
    // applied to its own input.
    let out = check(&store, &["--json", "geom", "register-views", PROBE, moved_s, "--record"], 0, &[], &[]);
    let v3: serde_json::Value = serde_json::from_str(&out).unwrap();
    let shape = v3["recorded"]["result"].as_str().unwrap();
    let sparql = format!("PREFIX mg: <https://w3id.org/metrograph#> SELECT ?t ?data ?source WHERE {{ <{shape}> mg:registrationTransform ?t . ?t mg:appliesTo ?data ; mg:sourceFrame ?source }} ORDER BY ?t");
    let out = check(&store, &["query", "--sparql", &sparql, "--format", "json"], 0, &[], &[]);
    let q: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = q["results"]["bindings"].as_array().unwrap();
    assert_eq!(rows.len(), 2, "{q}");
    assert_eq!(rows[0]["data"]["value"], format!("{PC}raw/probe"));
    assert_eq!(rows[1]["data"]["value"], registered);
    assert_eq!(rows[1]["source"]["value"], moved_s);
    let lineage = query_rows(&store, "select_lineage_of_result", &format!("result={shape}"));
    assert!(lineage.iter().any(|r| r["algorithm"].starts_with("several views into one frame")), "{lineage:?}");
}

/// `--record` opens the store before the run: without one nothing runs and
/// nothing is written; `--unit` needs `--record`; a run that fails records
/// nothing.
#[test]
fn issue_4_record_refuses_before_running_and_a_failed_run_leaves_the_store_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no-store");
    let moved = dir.path().join("moved.ply");
    let args = ["geom", "register", "--scene", PROBE, "--model", CAD_MESH, "--record", "--out", moved.to_str().unwrap()];
    check(&missing, &args, 4, &[], &["no store at"]);
    assert!(!moved.exists(), "the run went ahead without its store");
    check(&missing, &["geom", "register", "--scene", PROBE, "--model", CAD_MESH, "--unit", "m"], 2, &[], &["--record"]);

    let store = dir.path().join("store");
    check(&store, &["init"], 0, &[], &[]);
    let graphs = graph_count(&store);
    let line = dir.path().join("line.xyz");
    std::fs::write(&line, (0..20).map(|k| format!("{k} 0 0\n")).collect::<String>()).unwrap();
    check(&store, &["geom", "register", "--scene", line.to_str().unwrap(), "--model", CAD_MESH, "--record"], 3, &[], &["collinear"]);
    assert_eq!(graph_count(&store), graphs);
}

/// `geom segment --record` and `geom curvature --record`: the segmentation
/// with one recognised region per region (primitive, surface type, fit,
/// the nominal face it matched), and the differential properties, each
/// pinned by the hash of the file written; a curvature run on the segmented
/// mesh file names the segmentation as its input.
#[test]
fn geom_segment_and_curvature_record_their_results() {
    let dir = tempfile::tempdir().unwrap();
    let store = dir.path().join("store");
    check(&store, &["init"], 0, &[], &[]);
    let seg = dir.path().join("seg.ply");
    let out = check(&store, &["--json", "geom", "segment", "tests/data/cad/block_20k.ply", "--nominal", "tests/data/cad/block.faces.json", "--out", seg.to_str().unwrap(), "--record"], 0, &[], &[]);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let result = v["recorded"]["result"].as_str().unwrap().to_owned();
    assert!(result.ends_with("/segmentation"), "{result}");
    let sparql = format!(
        "PREFIX mg: <https://w3id.org/metrograph#> PREFIX qudt: <http://qudt.org/schema/qudt/> SELECT ?index ?kind ?nominal ?rms WHERE {{ <{result}> a mg:Segmentation ; mg:hasRegion ?r . ?r mg:regionIndex ?index ; mg:primitiveKind ?kind . OPTIONAL {{ ?r mg:matchesNominal ?nominal }} OPTIONAL {{ ?r mg:rmsResidual/qudt:numericValue ?rms }} }} ORDER BY ?index"
    );
    let out = check(&store, &["query", "--sparql", &sparql, "--format", "json"], 0, &[], &[]);
    let q: serde_json::Value = serde_json::from_str(&out).unwrap();
    let rows = q["results"]["bindings"].as_array().unwrap();
    let regions = v["regions"].as_array().unwrap();
    assert_eq!(rows.len(), regions.len());
    for (row, r) in rows.iter().zip(regions) {
        assert_eq!(row["index"]["value"], r["id"].to_string());
        assert_eq!(row["kind"]["value"], r["primitive"]);
        assert_eq!(row["nominal"]["value"], r["matches"], "every region of the block matches a face");
        assert_eq!(row["rms"]["value"].as_str().unwrap().parse::<f64>().unwrap(), r["rms"].as_f64().unwrap(), "{row} against {r}");
    }

    let out = check(&store, &["--json", "geom", "curvature", seg.to_str().unwrap(), "--method", "zhao", "--record"], 0, &[], &[]);
    let c: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(c["recorded"]["inputs"][0]["entity"], result.as_str(), "the curvature run reads the segmented mesh the first run wrote");
    let lineage = query_rows(&store, "select_lineage_of_result", &format!("result={}", c["recorded"]["result"].as_str().unwrap()));
    let algorithms: std::collections::BTreeSet<&str> = lineage.iter().map(|r| r["algorithm"].as_str()).collect();
    assert_eq!(algorithms, ["curvature tensor over the Voronoi region (Zhao)", "shape-index segmentation"].into_iter().collect(), "{lineage:?}");
}
