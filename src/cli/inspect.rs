//! `metrograph inspect DIR`: the main job. Build the store from the
//! ontology and the directory's models and validate it; plan each loaded
//! workpiece (A2), validate the plan against the workpiece mesh in
//! `DIR/cad/`, approve it and write its DMIS program beside the store;
//! then answer every library query about the part and its plan. A plan is
//! made again only when something it reads changed (an approved plan with
//! the same input hashes is reused), so a second run changes nothing.
//! Later issues add execution, processing and the report.

use std::path::{Path, PathBuf};

use crate::error::{exit, Error};
use crate::planning::lifecycle::{self, Plan};
use crate::planning::{dmis_program, inputs::local};
use crate::query::{self, OutputFormat};
use crate::store::{self, LoadOptions, Store};

/// The agent an approval by `inspect` is recorded under, unless
/// `--approved-by` names one.
const INSPECT_AGENT: &str = "metrograph inspect (automatic approval of a collision-free plan)";

/// What planning one workpiece did.
#[derive(Debug, serde::Serialize)]
struct PlanOutcome {
    workpiece: String,
    plan: String,
    /// An approved plan with the same inputs was found and kept.
    reused: bool,
    steps: Option<usize>,
    unplanned: Vec<serde_json::Value>,
    mesh: Option<String>,
    validated: bool,
    collisions: Vec<String>,
    approved: bool,
    /// Who approved it (this run), when it did.
    approved_by: Option<String>,
    dmis: Option<serde_json::Value>,
    note: Option<String>,
}

/// The workpiece mesh in `DIR/cad/`: the one `.ply` there, if exactly one.
fn find_mesh(dir: &Path) -> Result<Option<PathBuf>, Error> {
    let cad = dir.join("cad");
    let Ok(entries) = std::fs::read_dir(&cad) else { return Ok(None) };
    let mut plys: Vec<PathBuf> = Vec::new();
    for e in entries {
        let p = e.map_err(|e| Error::Input(format!("{}: {e}", cad.display())))?.path();
        if p.extension().and_then(|x| x.to_str()).is_some_and(|x| x.eq_ignore_ascii_case("ply")) {
            plys.push(p);
        }
    }
    plys.sort();
    match plys.len() {
        0 => Ok(None),
        1 => Ok(plys.pop()),
        _ => Err(Error::Input(format!("{}: {} PLY meshes ({}); inspect plans against one workpiece mesh, leave one", cad.display(), plys.len(), plys.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")))),
    }
}

/// Where the DMIS program of `workpiece` goes: beside the store directory
/// (its parent), named after the workpiece IRI's last segment. A remote
/// store has no directory: the current one is used.
fn dmis_path(store: &Store, workpiece: &str) -> PathBuf {
    let name: String = local(workpiece).chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' || c == '_' { c } else { '_' }).collect();
    let file = format!("{}.dmi", if name.is_empty() { "workpiece".into() } else { name });
    if store.is_local() {
        let loc = PathBuf::from(store.location());
        match loc.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.join(file),
            _ => PathBuf::from(file),
        }
    } else {
        PathBuf::from(file)
    }
}

/// Writes `text` to `path` through a temporary file and a rename, so a
/// reader never sees half a program.
fn write_atomically(path: &Path, text: &str) -> Result<(), Error> {
    let tmp = path.with_extension("dmi.partial");
    std::fs::write(&tmp, text.as_bytes()).map_err(|e| Error::Output(format!("{}: {e}", tmp.display())))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::Output(format!("{}: {e}", path.display())))
}

/// A2 for one workpiece: plan (or reuse), validate, approve, export.
fn plan_workpiece(store: &Store, dir: &Path, workpiece: &str, approver: &str) -> Result<PlanOutcome, Error> {
    let mesh_path = find_mesh(dir)?;
    let mesh = mesh_path.as_deref().map(super::plan::read_mesh).transpose()?;
    let inputs = lifecycle::plan_inputs(store, workpiece, mesh.as_ref())?;
    let mut out = PlanOutcome {
        workpiece: workpiece.to_owned(),
        plan: String::new(),
        reused: false,
        steps: None,
        unplanned: Vec::new(),
        mesh: mesh.as_ref().map(|m| m.source.clone()),
        validated: false,
        collisions: Vec::new(),
        approved: false,
        approved_by: None,
        dmis: None,
        note: None,
    };
    if let Some(plan) = lifecycle::approved_plan_with_inputs(store, workpiece, &inputs)? {
        eprintln!("metrograph: <{plan}> is approved and its inputs are unchanged: kept");
        out.plan = plan;
        out.reused = true;
        out.validated = true;
        out.approved = true;
    } else {
        eprintln!("metrograph: planning <{workpiece}>");
        let plan: Plan = lifecycle::create(store, workpiece, None, mesh.as_ref())?;
        lifecycle::write(store, &plan)?;
        out.plan = plan.iri.clone();
        out.steps = Some(plan.steps.len());
        out.unplanned = plan.gaps.iter().map(|g| serde_json::json!({ "characteristic": g.characteristic, "reason": g.reason })).collect();
        let Some(mesh) = &mesh else {
            out.note = Some(format!("no workpiece mesh in {}: the plan stays a draft (validation checks touches against the mesh)", dir.join("cad").display()));
            return Ok(out);
        };
        eprintln!("metrograph: validating <{}> against {}", plan.iri, mesh.source);
        let v = lifecycle::validate(store, &plan.iri, mesh, None, "metrograph inspect")?;
        out.validated = v.validated;
        out.collisions = v.collisions;
        if !v.validated {
            out.note = Some("the plan collides: it stays a draft and no DMIS program is written".into());
            return Ok(out);
        }
        lifecycle::approve(store, &plan.iri, approver)?;
        out.approved = true;
        out.approved_by = Some(approver.to_owned());
    }
    let program = dmis_program::export(store, &out.plan)?;
    let path = dmis_path(store, workpiece);
    let unchanged = std::fs::read(&path).ok().is_some_and(|b| store::sha256_hex(&b) == program.sha256);
    if !unchanged {
        write_atomically(&path, &program.text)?;
    }
    out.dmis = Some(serde_json::json!({
        "file": path.display().to_string(), "sha256": program.sha256, "statements": program.statements,
        "characteristics": program.characteristics, "unchanged": unchanged,
    }));
    Ok(out)
}

fn describe(o: &PlanOutcome) -> String {
    let mut t = format!("\nplan for <{}>: <{}>\n", o.workpiece, o.plan);
    if o.reused {
        t.push_str("  approved earlier from the same inputs (same content hashes): kept\n");
    } else {
        if let Some(n) = o.steps {
            t.push_str(&format!("  {n} steps, {} characteristics unplanned\n", o.unplanned.len()));
        }
        for g in &o.unplanned {
            t.push_str(&format!("    unplanned {}: {}\n", g["characteristic"].as_str().unwrap_or_default(), g["reason"].as_str().unwrap_or_default()));
        }
        match (&o.mesh, o.validated) {
            (Some(m), true) => t.push_str(&format!("  validated against {m}: no collision\n")),
            (Some(m), false) => {
                t.push_str(&format!("  refused against {m}: {} collisions\n", o.collisions.len()));
                for c in &o.collisions {
                    t.push_str(&format!("    {c}\n"));
                }
            }
            (None, _) => {}
        }
        if let Some(by) = &o.approved_by {
            t.push_str(&format!("  approved by {by}\n"));
        }
    }
    if let Some(d) = &o.dmis {
        t.push_str(&format!(
            "  DMIS program {} ({} statements, {} characteristics, sha256 {}){}\n",
            d["file"].as_str().unwrap_or_default(),
            d["statements"],
            d["characteristics"],
            d["sha256"].as_str().unwrap_or_default(),
            if d["unchanged"] == true { ", unchanged" } else { "" }
        ));
    }
    if let Some(n) = &o.note {
        t.push_str(&format!("  {n}\n"));
    }
    t
}

pub fn inspect(store: &Store, dir: &Path, approved_by: Option<&str>, json: bool) -> Result<u8, Error> {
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
    let workpieces: Vec<String> = loaded.graphs.iter().filter(|g| g.kind == "ProductGraph").filter_map(|g| g.root.clone()).collect();
    // Planning needs a conforming store: a model that breaks the shapes is
    // reported, not planned.
    let mut plans: Vec<PlanOutcome> = Vec::new();
    if validation.conforms() {
        for wp in &workpieces {
            plans.push(plan_workpiece(store, dir, wp, approved_by.unwrap_or(INSPECT_AGENT))?);
        }
    }

    let mut answers = Vec::new();
    let mut text = String::new();
    text.push_str(&format!("metrograph inspect {}\n\nstore: {}\n", dir.display(), store.location()));
    for g in init.iter().chain(loaded.graphs.iter()) {
        let state = if g.unchanged {
            "unchanged"
        } else if g.replaced {
            "replaced"
        } else {
            "loaded"
        };
        text.push_str(&format!("  {state:9} {:15} <{}> {} triples\n", g.kind, g.graph, g.triples));
    }
    if validation.conforms() {
        text.push_str(&format!("validation: conforms ({} checks)\n", validation.checks));
    } else {
        text.push_str(&format!("validation: {}\n", validation.describe()));
    }
    for p in &plans {
        text.push_str(&describe(p));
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
        // Queries about a plan are asked about the plan just made (or kept).
        if let [p] = plans.as_slice() {
            if doc.params.iter().any(|d| d.name == "plan") {
                params.retain(|(k, _)| k != "plan");
                params.push(("plan".into(), p.plan.clone()));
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
            "plans": plans,
            "queries": answers,
        });
        super::print_json(&v)?;
    } else {
        super::write_stdout(text.as_bytes())?;
    }
    Ok(if !validation.conforms() {
        exit::NONCONFORMING
    } else if plans.iter().any(|p| p.mesh.is_some() && !p.validated) {
        exit::REFUSED
    } else {
        exit::OK
    })
}
