//! `metrograph inspect DIR`: the main job on the embedded store. For now:
//! build the store from the ontology and the directory's models, validate
//! it, and answer every library query about the part. Later issues add
//! planning, execution, processing and the report to the same command.

use std::path::Path;

use crate::error::{exit, Error};
use crate::query::{self, OutputFormat};
use crate::store::{self, LoadOptions, Store};

pub fn inspect(store: &Store, dir: &Path, json: bool) -> Result<u8, Error> {
    eprintln!("metrograph: store {}", store.location());
    let init = store.init()?;
    let files = super::model_files(dir)?;
    eprintln!("metrograph: loading {} model file(s) from {}", files.len(), dir.display());
    let docs = files.iter().map(|f| store::parse_file(f)).collect::<Result<Vec<_>, _>>()?;
    // Product models and plans are replaced when their file changed;
    // execution graphs never are (the store refuses).
    let loaded = store.load(&docs, &LoadOptions { graph: None, replace: true, skip_unchanged: true })?;
    eprintln!("metrograph: validating");
    let validation = store.validate()?;
    let workpieces: Vec<String> =
        loaded.graphs.iter().filter(|g| g.kind == "ProductGraph").filter_map(|g| g.root.clone()).collect();

    let mut answers = Vec::new();
    let mut text = String::new();
    text.push_str(&format!("metrograph inspect {}\n\nstore: {}\n", dir.display(), store.location()));
    for g in init.iter().chain(loaded.graphs.iter()) {
        let state = if g.unchanged { "unchanged" } else if g.replaced { "replaced" } else { "loaded" };
        text.push_str(&format!("  {state:9} {:15} <{}> {} triples\n", g.kind, g.graph, g.triples));
    }
    if validation.conforms() {
        text.push_str(&format!("validation: conforms ({} checks)\n", validation.checks));
    } else {
        text.push_str(&format!("validation: {}\n", validation.describe()));
    }
    for q in query::library() {
        let doc = q.doc()?;
        let mut params = doc.example.clone();
        if let [wp] = workpieces.as_slice() {
            if doc.params.iter().any(|p| p.name == "workpiece") {
                params.retain(|(k, _)| k != "workpiece");
                params.push(("workpiece".into(), wp.clone()));
            }
        }
        let bound = query::bind(&q.path(), q.text, &doc, &params)?;
        let outcome = store.query_bound(bound)?;
        let table = query::format_outcome(&outcome, OutputFormat::Table).map_err(Error::Output)?;
        let call: Vec<String> = params.iter().map(|(k, v)| format!("--param {k}={v}")).collect();
        text.push_str(&format!("\n== {} ({})\n   metrograph query {} {}\n", doc.title, q.path(), q.name, call.join(" ")));
        text.push_str(&String::from_utf8_lossy(&table));
        if json {
            let results = query::format_outcome(&outcome, OutputFormat::Json).map_err(Error::Output)?;
            let results: serde_json::Value = serde_json::from_slice(&results).map_err(|e| Error::Output(e.to_string()))?;
            answers.push(serde_json::json!({
                "query": q.name, "file": q.path(), "title": doc.title,
                "params": params.iter().map(|(k, v)| (k.clone(), serde_json::Value::String(v.clone()))).collect::<serde_json::Map<_, _>>(),
                "results": results,
            }));
        }
    }
    if json {
        let v = serde_json::json!({
            "store": store.location(),
            "graphs": init.iter().chain(loaded.graphs.iter()).collect::<Vec<_>>(),
            "validation": { "conforms": validation.conforms(), "checks": validation.checks, "results": validation.results },
            "workpieces": workpieces,
            "queries": answers,
        });
        super::print_json(&v)?;
    } else {
        super::write_stdout(text.as_bytes())?;
    }
    Ok(if validation.conforms() { exit::OK } else { exit::NONCONFORMING })
}
