//! `metrograph plan …`: arguments validated, the planning library called,
//! tables or JSON out. Progress goes to stderr.

use std::path::Path;

use crate::error::{exit, Error};
use crate::planning::lifecycle::{self, Plan};
use crate::planning::workpiece_mesh::WorkpieceMesh;
use crate::planning::{dmis_program, inputs::local};
use crate::query::{self, OutputFormat};
use crate::store::Store;

/// Reads and validates a workpiece mesh.
pub fn read_mesh(path: &Path) -> Result<WorkpieceMesh, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::Input(format!("{}: {e}", path.display())))?;
    Ok(WorkpieceMesh::from_ply(&path.display().to_string(), &bytes)?)
}

fn check_iri(what: &str, v: &str) -> Result<String, Error> {
    query::parse_iri(v).map(|n| n.as_str().to_owned()).map_err(|m| Error::Input(format!("{what}: {m}")))
}

fn plan_json(p: &Plan) -> serde_json::Value {
    let steps: Vec<serde_json::Value> = p
        .steps
        .iter()
        .flat_map(|s| {
            s.characteristics.iter().map(move |c| {
                let mut o = serde_json::json!({
                    "step": s.index, "feature": s.feature, "characteristic": c, "sensor": s.sensor,
                    "configuration": s.configuration, "setup": s.setup, "reason": s.reason,
                    "estimated_seconds": (s.duration_s * 10.0).round() / 10.0,
                });
                if s.points.is_empty() {
                    o["passes"] = s.passes.len().into();
                    if let Some(c) = s.coverage {
                        o["coverage"] = ((c * 1000.0).round() / 1000.0).into();
                    }
                } else {
                    o["points"] = s.points.len().into();
                }
                o
            })
        })
        .collect();
    let unplanned: Vec<serde_json::Value> = p.gaps.iter().map(|g| serde_json::json!({ "characteristic": g.characteristic, "reason": g.reason })).collect();
    let patterns: Vec<serde_json::Value> = p.pattern_assignments.iter().map(|a| serde_json::json!({ "feature": a.feature, "characteristic": a.characteristic, "sensor": a.sensor, "reason": a.reason })).collect();
    serde_json::json!({
        "plan": p.iri, "workpiece": p.workpiece, "rule_set": p.rule_set, "status": p.status,
        "estimated_seconds": p.duration_s.round(), "sensor_changes": p.sensor_changes, "setup_changes": p.setup_changes,
        "mesh": p.mesh.as_ref().map(|(s, h)| serde_json::json!({"file": s, "sha256": h})),
        "steps": steps, "patterns": patterns, "unplanned": unplanned,
    })
}

pub fn plan_table(p: &Plan) -> String {
    let label = |iri: &str| -> String { p.requirements.iter().find(|r| r.characteristic == iri).map_or(local(iri).to_owned(), |r| r.label.clone()) };
    let mut t = format!("plan <{}>\n  for <{}>, rule set <{}>, status {}\n", p.iri, p.workpiece, p.rule_set, p.status.local_name());
    t.push_str(&format!("  {} steps, {} sensor changes, {} setup changes, estimated {:.0} s\n\n", p.steps.len(), p.sensor_changes, p.setup_changes, p.duration_s));
    t.push_str("step  feature                 characteristic                            sensor              configuration  points/passes  reason\n");
    for s in &p.steps {
        for c in &s.characteristics {
            let n = if s.points.is_empty() { format!("{} passes", s.passes.len()) } else { format!("{} points", s.points.len()) };
            t.push_str(&format!("{:<5} {:<23} {:<41} {:<19} {:<14} {:<14} {}\n", s.index, s.feature_label, label(c), s.sensor_label, s.configuration.local_name().to_lowercase(), n, s.reason));
        }
    }
    for a in &p.pattern_assignments {
        t.push_str(&format!("{:<5} {:<23} {:<41} {:<19} {:<14} {:<14} {}\n", "-", local(&a.feature), label(&a.characteristic), "(members' steps)", "complementary", "", a.reason));
    }
    if !p.gaps.is_empty() {
        t.push_str("\nunplanned\n");
        for g in &p.gaps {
            t.push_str(&format!("  {}: {}\n", if g.characteristic_label.is_empty() { local(&g.characteristic) } else { &g.characteristic_label }, g.reason));
        }
    }
    t
}

pub fn create(store: &Store, workpiece: Option<&str>, rules: Option<&str>, mesh: Option<&Path>, json: bool) -> Result<u8, Error> {
    super::require_initialised(store)?;
    let wp = match workpiece {
        Some(w) => check_iri("WORKPIECE", w)?,
        None => lifecycle::only_workpiece(store)?,
    };
    let rules = rules.map(|r| check_iri("--rules", r)).transpose()?;
    let mesh = mesh.map(read_mesh).transpose()?;
    eprintln!("metrograph: planning <{wp}>");
    let timing = crate::util::Timing::new("plan create");
    let plan = lifecycle::create(store, &wp, rules.as_deref(), mesh.as_ref())?;
    timing.mark("create");
    lifecycle::write(store, &plan)?;
    timing.mark("write");
    if json {
        super::print_json(&plan_json(&plan))?;
    } else {
        super::write_stdout(plan_table(&plan).as_bytes())?;
    }
    timing.mark("output");
    Ok(exit::OK)
}

pub fn show(store: &Store, plan: &str, json: bool) -> Result<u8, Error> {
    let plan = check_iri("PLAN", plan)?;
    let (status, workpiece) = lifecycle::status(store, &plan)?;
    let mut out = Vec::new();
    let mut text = format!("plan <{plan}> for <{workpiece}>: {}\n", status.local_name());
    for (name, param) in [("select_plan_steps_in_order", "plan"), ("select_sensor_choice_explanation", "plan")] {
        let q = query::library().iter().find(|q| q.name == name).expect("library query");
        let doc = q.doc()?;
        let bound = query::bind(&q.path(), q.text, &doc, &[(param.to_owned(), plan.clone())])?;
        let outcome = store.query_bound(bound)?;
        if json {
            let r = query::format_outcome(&outcome, OutputFormat::Json).map_err(Error::Output)?;
            out.push((name, serde_json::from_slice::<serde_json::Value>(&r).map_err(|e| Error::Output(e.to_string()))?));
        } else {
            text.push_str(&format!("\n== {} ({})\n", doc.title, q.path()));
            text.push_str(&String::from_utf8_lossy(&query::format_outcome(&outcome, OutputFormat::Table).map_err(Error::Output)?));
        }
    }
    if json {
        super::print_json(&serde_json::json!({ "plan": plan, "workpiece": workpiece, "status": status, "steps": out[0].1, "explanation": out[1].1 }))?;
    } else {
        super::write_stdout(text.as_bytes())?;
    }
    Ok(exit::OK)
}

pub fn validate(store: &Store, plan: &str, mesh: &Path, clearance: Option<f64>, json: bool) -> Result<u8, Error> {
    let plan = check_iri("PLAN", plan)?;
    if let Some(c) = clearance {
        if !(c.is_finite() && c >= 0.0) {
            return Err(Error::Usage(format!("--clearance {c}: give a non-negative number of millimetres")));
        }
    }
    let mesh = read_mesh(mesh)?;
    let v = lifecycle::validate(store, &plan, &mesh, clearance, "metrograph plan validate")?;
    if json {
        super::print_json(&serde_json::to_value(&v).map_err(|e| Error::Output(e.to_string()))?)?;
    } else {
        let mut t = format!("plan <{plan}>: {} touches, {} moves and {} scanner poses checked with {} mm clearance\n", v.touches_checked, v.moves_checked, v.sensor_poses_checked, v.clearance_mm);
        if v.validated {
            t.push_str("validated: no collision\n");
        } else {
            t.push_str(&format!("refused: {} collisions\n", v.collisions.len()));
            for c in &v.collisions {
                t.push_str(&format!("  {c}\n"));
            }
        }
        super::write_stdout(t.as_bytes())?;
    }
    Ok(if v.validated { exit::OK } else { exit::REFUSED })
}

pub fn approve(store: &Store, plan: &str, by: &str, json: bool) -> Result<u8, Error> {
    let plan = check_iri("PLAN", plan)?;
    let time = lifecycle::approve(store, &plan, by)?;
    if json {
        super::print_json(&serde_json::json!({ "plan": plan, "status": "approved", "by": by, "time": time }))?;
    } else {
        println!("plan <{plan}> approved by {by} at {time}");
    }
    Ok(exit::OK)
}

pub fn export_dmis(store: &Store, plan: &str, out: &Path, json: bool) -> Result<u8, Error> {
    let plan = check_iri("PLAN", plan)?;
    let program = dmis_program::export(store, &plan)?;
    std::fs::write(out, program.text.as_bytes()).map_err(|e| Error::Output(format!("{}: {e}", out.display())))?;
    if json {
        super::print_json(&serde_json::json!({ "plan": plan, "file": out.display().to_string(), "sha256": program.sha256, "statements": program.statements, "characteristics": program.characteristics }))?;
    } else {
        println!("wrote {} ({} statements, {} characteristics, sha256 {})", out.display(), program.statements, program.characteristics, program.sha256);
    }
    Ok(exit::OK)
}
