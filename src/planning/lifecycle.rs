//! A plan's life: create (A21–A24, written as one new graph), read back,
//! validate (A25 collision checks against the workpiece mesh) and approve.
//! Status changes rewrite the plan graph whole in one load transaction,
//! keeping every earlier triple and adding the PROV activity; only a
//! validated plan can be approved and only an approved one exported.

use std::collections::{BTreeMap, HashMap, HashSet};

use oxigraph::model::{NamedNode, Term, Triple};

use super::collision::{check_touch, route, safe_height, setup_up};
use super::inputs::{self, local, num as f, select as rows, text as s, FeatureGeom, Requirement, SensorInfo};
use super::selection::{self, Assignment, Selection};
use super::sequence::{build_steps, stylus_of, total_duration};
use super::workpiece_mesh::WorkpieceMesh;
use super::{plan_graph, Gap, PlanError, ProbePoint, SensorKind, Step};
use crate::store::{self, LoadOptions, QueryOutcome, Store};
use crate::vocab;

#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Status {
    Draft,
    Validated,
    Approved,
}

impl Status {
    pub fn local_name(self) -> &'static str {
        match self {
            Status::Draft => "Draft",
            Status::Validated => "Validated",
            Status::Approved => "Approved",
        }
    }
    fn parse(s: &str) -> Option<Status> {
        match s {
            "Draft" => Some(Status::Draft),
            "Validated" => Some(Status::Validated),
            "Approved" => Some(Status::Approved),
            _ => None,
        }
    }
}

/// A PROV activity on the plan (validation, approval), added by a status change.
#[derive(Debug, Clone)]
struct Activity {
    pub class: &'static str,
    pub label: String,
    pub agent: String,
    pub time: String,
    pub result: String,
}

/// A plan as made by [`create`].
#[derive(Debug, Clone, serde::Serialize)]
pub struct Plan {
    pub iri: String,
    pub label: String,
    pub workpiece: String,
    pub rule_set: String,
    pub status: Status,
    pub created: String,
    /// The source revision of the software that made the plan (the git
    /// commit `build.rs` recorded), None when it is not known.
    pub software_build: Option<String>,
    pub duration_s: f64,
    pub sensor_changes: usize,
    pub setup_changes: usize,
    pub steps: Vec<Step>,
    pub gaps: Vec<Gap>,
    #[serde(skip)]
    pub selection: Selection,
    #[serde(skip)]
    pub requirements: Vec<Requirement>,
    #[serde(skip)]
    pub pattern_assignments: Vec<Assignment>,
    #[serde(skip)]
    pub features: BTreeMap<String, FeatureGeom>,
    pub mesh: Option<(String, String)>,
    /// What the plan was made from, each pinned by its content hash.
    pub inputs: Vec<PlanInput>,
}

/// One input of a plan: a model graph as the registry hashed it when the
/// plan was made, or the workpiece mesh file.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct PlanInput {
    /// Last segment of the input entity's IRI, `<plan>/input/{key}`.
    pub key: String,
    pub label: String,
    pub graph: Option<String>,
    pub file: Option<String>,
    pub sha256: String,
}

/// The graphs a plan of `workpiece` reads (the ontology, the catalogue, the
/// workpiece's product model and any other knowledge graph a user loaded,
/// e.g. rule overrides), with their registry hashes, plus the mesh.
pub fn plan_inputs(store: &Store, workpiece: &str, mesh: Option<&WorkpieceMesh>) -> Result<Vec<PlanInput>, PlanError> {
    let mut out = Vec::new();
    let mut others = 0;
    for g in store.graphs()? {
        let (key, label) = match g.kind.as_deref() {
            Some("OntologyGraph") => ("ontology".to_owned(), "ontology and shapes".to_owned()),
            Some("CatalogueGraph") => ("catalogue".to_owned(), "equipment catalogue and selection knowledge".to_owned()),
            Some("ProductGraph") if g.describes.as_deref() == Some(workpiece) => ("product".to_owned(), "product model".to_owned()),
            Some("OtherGraph") | None => {
                others += 1;
                (format!("graph-{others}"), format!("knowledge graph {}", g.source.clone().unwrap_or_default()))
            }
            _ => continue,
        };
        let Some(sha256) = g.sha256 else { continue };
        out.push(PlanInput { key, label, graph: Some(g.graph), file: None, sha256 });
    }
    if let Some(m) = mesh {
        out.push(PlanInput { key: "mesh".into(), label: "workpiece mesh".into(), graph: None, file: Some(m.source.clone()), sha256: m.sha256.clone() });
    }
    Ok(out)
}

impl Plan {
    pub fn members_of(&self, feature: &str) -> Vec<String> {
        self.features.get(feature).map(|f| f.members.clone()).unwrap_or_default()
    }
}

/// The single workpiece of the store, or an error naming how many there are.
pub fn only_workpiece(store: &Store) -> Result<String, PlanError> {
    let r = rows(store, &format!("SELECT DISTINCT ?w WHERE {{ ?w a <{}> }} ORDER BY ?w", vocab::mg("Workpiece")))?;
    match r.as_slice() {
        [one] => Ok(s(one, "w").unwrap_or_default()),
        [] => Err(PlanError::Input("the store holds no mg:Workpiece; load a product model first".into())),
        many => Err(PlanError::Input(format!("the store holds {} workpieces ({}); name one", many.len(), many.iter().filter_map(|r| s(r, "w")).collect::<Vec<_>>().join(", ")))),
    }
}

/// Plans a workpiece: A21 selection from the store's knowledge, A22–A24 per
/// sensor, sequencing; the plan is returned, not yet written.
pub fn create(store: &Store, workpiece: &str, ruleset: Option<&str>, mesh: Option<&WorkpieceMesh>) -> Result<Plan, PlanError> {
    if let QueryOutcome::Boolean(false) = store.query(&format!("ASK {{ <{workpiece}> a <{}> }}", vocab::mg("Workpiece")))? {
        return Err(PlanError::Input(format!("<{workpiece}> is not an mg:Workpiece in the store")));
    }
    if let Some(r) = ruleset {
        if let QueryOutcome::Boolean(false) = store.query(&format!("ASK {{ <{r}> a <{}> }}", vocab::mg("RuleSet")))? {
            return Err(PlanError::Input(format!("<{r}> is not an mg:RuleSet in the store")));
        }
    } else {
        let defaults = rows(store, &format!("SELECT ?r WHERE {{ ?r <{}> true }}", vocab::mg("isDefaultRuleSet")))?;
        if defaults.len() != 1 {
            return Err(PlanError::Input(format!("the store has {} default rule sets (mg:isDefaultRuleSet true); name one with --rules", defaults.len())));
        }
    }
    let timing = crate::util::Timing::new("plan");
    // Planning reads only knowledge (ontology, catalogue, product models and
    // whatever overrides a user loaded), never earlier plans, executions or
    // analyses: a snapshot of those graphs keeps the queries independent of
    // how many plans the store already holds.
    let snapshot = store.snapshot_of(|kind| !matches!(kind, Some("PlanGraph" | "ExecutionGraph" | "AnalysisGraph")))?;
    let full = store;
    let store = snapshot.as_ref().unwrap_or(store);
    timing.mark("snapshot");
    let p = inputs::params(workpiece, ruleset);
    // The six input queries are independent reads of one snapshot: two at a time.
    let ((features, reqs), ((sensors, checks), (fired, counts))) = rayon::join(
        || rayon::join(|| inputs::features(store, workpiece), || inputs::requirements(store, &p)),
        || rayon::join(|| rayon::join(|| inputs::sensors(store), || inputs::sensor_checks(store, &p)), || rayon::join(|| inputs::fired_rules(store, &p), || inputs::point_counts(store, &p))),
    );
    timing.mark("input queries");
    let features = features?;
    if features.is_empty() {
        return Err(PlanError::Input(format!("<{workpiece}> has no features (mg:hasFeature): nothing to plan")));
    }
    let reqs = reqs?;
    if reqs.is_empty() {
        return Err(PlanError::Input(format!("no feature of <{workpiece}> carries a toleranced characteristic, or the rule set is unknown: nothing to plan")));
    }
    let sensors: BTreeMap<String, SensorInfo> = sensors?;
    let (checks, fired, counts) = (checks?, fired?, counts?);
    let sel = selection::select(&reqs, &checks, &fired, &sensors, &features);
    let labels: HashMap<String, String> = reqs.iter().map(|r| (r.characteristic.clone(), r.label.clone())).collect();
    let (steps, step_gaps) = build_steps(&sel.assignments, &features, &sensors, &counts, mesh, &labels);
    timing.mark("selection and steps");
    let mut gaps = sel.gaps.clone();
    gaps.extend(step_gaps);
    // A pattern's characteristic is measured through its members' steps:
    // kept when every member got a step, a gap otherwise.
    let planned_features: HashSet<&str> = steps.iter().map(|s| s.feature.as_str()).collect();
    let mut pattern_assignments: Vec<Assignment> = Vec::new();
    for a in sel.assignments.iter().filter(|a| features.get(&a.feature).is_some_and(|f| f.is("FeaturePattern"))) {
        if features[&a.feature].members.iter().all(|m| planned_features.contains(m.as_str())) {
            pattern_assignments.push(a.clone());
        } else {
            gaps.push(Gap { characteristic: a.characteristic.clone(), characteristic_label: labels.get(&a.characteristic).cloned().unwrap_or_default(), feature: a.feature.clone(), reason: "a member's step could not be planned".into() });
        }
    }
    if steps.is_empty() {
        let why: Vec<String> = gaps.iter().map(|g| format!("{}: {}", g.characteristic_label, g.reason)).collect();
        return Err(PlanError::Input(format!("no characteristic of <{workpiece}> can be planned: {}", why.join("; "))));
    }
    let (duration_s, sensor_changes, setup_changes) = total_duration(&steps, &sensors);
    let rule_set = reqs[0].rule_set.clone();
    let iri = next_plan_iri(full, workpiece)?;
    let inputs = plan_inputs(full, workpiece, mesh)?;
    let created = crate::util::now_rfc3339();
    Ok(Plan {
        label: format!("measurement plan {} for {}", local(&iri), local(workpiece)),
        iri,
        workpiece: workpiece.to_owned(),
        rule_set,
        status: Status::Draft,
        created,
        software_build: crate::graph_emitter::software_build(),
        duration_s,
        sensor_changes,
        setup_changes,
        steps,
        gaps,
        selection: sel,
        requirements: reqs,
        pattern_assignments,
        features,
        mesh: mesh.map(|m| (m.source.clone(), m.sha256.clone())),
        inputs,
    })
}

fn next_plan_iri(store: &Store, workpiece: &str) -> Result<String, PlanError> {
    let base = format!("{}/plan/", workpiece.trim_end_matches('/'));
    let existing = rows(store, &format!("SELECT ?p WHERE {{ ?p a <{}> FILTER(STRSTARTS(STR(?p), \"{base}\")) }}", vocab::mg("MeasurementPlan")))?;
    let n = existing.iter().filter_map(|r| s(r, "p")?.strip_prefix(&base)?.parse::<u64>().ok()).max().unwrap_or(0);
    Ok(format!("{base}{}", n + 1))
}

/// Writes a new plan as its own graph (one transaction; shapes checked).
pub fn write(store: &Store, plan: &Plan) -> Result<(), PlanError> {
    let timing = crate::util::Timing::new("plan write");
    let doc = plan_graph::plan_document(plan);
    timing.mark("triples");
    store.load_owned(vec![doc], &LoadOptions { graph: None, replace: false, skip_unchanged: false })?;
    Ok(())
}

fn graph_of(plan: &str) -> NamedNode {
    NamedNode::new_unchecked(format!("{plan}/graph"))
}

/// The plan's status, workpiece and whether it exists.
pub fn status(store: &Store, plan: &str) -> Result<(Status, String), PlanError> {
    let r = rows(store, &format!("SELECT ?s ?w WHERE {{ <{plan}> a <{mp}> ; <{st}> ?s ; <{pf}> ?w }}", mp = vocab::mg("MeasurementPlan"), st = vocab::mg("planStatus"), pf = vocab::mg("planFor")))?;
    let row = r.first().ok_or_else(|| PlanError::Input(format!("<{plan}> is not a measurement plan in the store")))?;
    let st = s(row, "s").as_deref().map(local).and_then(Status::parse).ok_or_else(|| PlanError::Input(format!("<{plan}> has no valid mg:planStatus")))?;
    Ok((st, s(row, "w").unwrap_or_default()))
}

/// Rewrites the plan graph with a new status and one more activity.
fn change_status(store: &Store, plan: &str, to: Status, activity: &Activity) -> Result<(), PlanError> {
    let graph = graph_of(plan);
    let old: Vec<Triple> = store.graph_triples(graph.as_ref())?;
    let status_p = vocab::mg("planStatus");
    let n_act = old.iter().filter(|t| t.predicate.as_str() == vocab::RDF_TYPE && matches!(&t.object, Term::NamedNode(c) if c.as_str() == vocab::mg("PlanValidation") || c.as_str() == vocab::mg("PlanApproval"))).count();
    let mut text = String::new();
    for t in &old {
        if t.subject.to_string() == format!("<{plan}>") && t.predicate.as_str() == status_p {
            continue;
        }
        text.push_str(&format!("{t} .\n"));
    }
    text.push_str(&format!("<{plan}> <{status_p}> <{}> .\n", vocab::mg(to.local_name())));
    let a = format!("{plan}/activity/{}", n_act + 1);
    let esc = crate::turtle_text::esc;
    text.push_str(&format!(
        "<{a}> <{rdf}> <{cls}> .\n<{a}> <{label}> \"{}\" .\n<{a}> <{prov}used> <{plan}> .\n<{a}> <{prov}wasAssociatedWith> _:agent{k} .\n_:agent{k} <{rdf}> <{prov}Agent> .\n_:agent{k} <{label}> \"{}\" .\n<{a}> <{prov}endedAtTime> \"{}\"^^<{xsd}dateTime> .\n<{a}> <{vr}> \"{}\" .\n",
        esc(&activity.label), esc(&activity.agent), activity.time, esc(&activity.result),
        k = n_act + 1, rdf = vocab::RDF_TYPE, cls = vocab::mg(activity.class), label = vocab::RDFS_LABEL, prov = vocab::PROV, xsd = vocab::XSD, vr = vocab::mg("validationResult")
    ));
    let doc = store::parse_bytes(&format!("plan {plan} ({})", to.local_name()), text.as_bytes(), oxigraph::io::RdfFormat::NTriples)?;
    store.load_owned(vec![doc], &LoadOptions { graph: Some(graph), replace: true, skip_unchanged: false })?;
    Ok(())
}

/// One stored probe step, as validation and the DMIS export read it back.
#[derive(Debug, Clone)]
pub(super) struct StoredProbeStep {
    pub index: usize,
    pub feature: String,
    pub sensor: String,
    pub setup: u8,
    pub stylus: [f64; 3],
    /// The step's approach and retract distance (mm), DMIS SNSET/APPRCH.
    pub approach_mm: f64,
    /// (point index, point), in point order.
    pub points: Vec<(usize, ProbePoint)>,
}

pub(super) fn stored_probe_steps(store: &Store, plan: &str) -> Result<Vec<StoredProbeStep>, PlanError> {
    let q = format!(
        "PREFIX mg: <{mg}> PREFIX qudt: <{qudt}>
         SELECT ?i ?feature ?sensor ?setup ?sx ?sy ?sz ?sad ?k ?px ?py ?pz ?ax ?ay ?az ?ad WHERE {{
           <{plan}> mg:hasStep ?step . ?step mg:stepIndex ?i ; mg:measuresFeature ?feature ; mg:usesSensor ?sensor ; mg:setupIndex ?setup ;
             mg:viewDirection [ mg:x ?sx ; mg:y ?sy ; mg:z ?sz ] ; mg:approachDistance/qudt:numericValue ?sad ; mg:hasProbePoint ?pt .
           ?pt mg:pointIndex ?k ; mg:position [ mg:x ?px ; mg:y ?py ; mg:z ?pz ] ;
             mg:approachDirection [ mg:x ?ax ; mg:y ?ay ; mg:z ?az ] .
           OPTIONAL {{ ?pt mg:approachDistance/qudt:numericValue ?ad }}
         }} ORDER BY ?i ?k",
        mg = vocab::MG,
        qudt = vocab::QUDT
    );
    let mut out: Vec<StoredProbeStep> = Vec::new();
    for r in rows(store, &q)? {
        let (Some(i), Some(k)) = (f(&r, "i"), f(&r, "k")) else { continue };
        let v = |a: &str, b: &str, c: &str| -> Option<[f64; 3]> { Some([f(&r, a)?, f(&r, b)?, f(&r, c)?]) };
        let (Some(p), Some(a), Some(sd)) = (v("px", "py", "pz"), v("ax", "ay", "az"), v("sx", "sy", "sz")) else { continue };
        let Some(step_approach) = f(&r, "sad") else { continue };
        let i = i as usize;
        if out.last().is_none_or(|s| s.index != i) {
            out.push(StoredProbeStep { index: i, feature: s(&r, "feature").unwrap_or_default(), sensor: s(&r, "sensor").unwrap_or_default(), setup: f(&r, "setup").unwrap_or(1.0) as u8, stylus: sd, approach_mm: step_approach, points: Vec::new() });
        }
        let pt = ProbePoint { position: p, normal: [-a[0], -a[1], -a[2]], approach_mm: f(&r, "ad").unwrap_or(step_approach), triangle: None };
        out.last_mut().unwrap().points.push((k as usize, pt));
    }
    Ok(out)
}

/// One stored pass: its index in the step, the pass, and its head angles
/// when the plan states them (the DMIS export writes only passes that do).
#[derive(Debug, Clone)]
pub(super) struct StoredPass {
    pub index: usize,
    pub pass: super::ScanPass,
    pub heads: Option<(f64, f64)>,
}

/// One stored laser or confocal step, as validation and the DMIS export read it back.
#[derive(Debug, Clone)]
pub(super) struct StoredScanStep {
    pub index: usize,
    pub feature: String,
    pub sensor: String,
    pub setup: u8,
    /// In pass order.
    pub passes: Vec<StoredPass>,
}

pub(super) fn stored_scan_steps(store: &Store, plan: &str) -> Result<Vec<StoredScanStep>, PlanError> {
    let q = format!(
        "PREFIX mg: <{mg}>
         SELECT ?i ?feature ?sensor ?setup ?k ?x0 ?y0 ?z0 ?x1 ?y1 ?z1 ?vx ?vy ?vz ?a ?b WHERE {{
           <{plan}> mg:hasStep ?step . ?step mg:stepIndex ?i ; mg:measuresFeature ?feature ; mg:usesSensor ?sensor ;
             mg:setupIndex ?setup ; mg:hasPass ?pass .
           ?pass mg:passIndex ?k ; mg:passStart [ mg:x ?x0 ; mg:y ?y0 ; mg:z ?z0 ] ; mg:passEnd [ mg:x ?x1 ; mg:y ?y1 ; mg:z ?z1 ] ;
             mg:viewDirection [ mg:x ?vx ; mg:y ?vy ; mg:z ?vz ] .
           OPTIONAL {{ ?pass mg:headA ?a ; mg:headB ?b }}
         }} ORDER BY ?i ?k",
        mg = vocab::MG
    );
    let mut out: Vec<StoredScanStep> = Vec::new();
    for r in rows(store, &q)? {
        let v = |a: &str, b: &str, c: &str| -> Option<[f64; 3]> { Some([f(&r, a)?, f(&r, b)?, f(&r, c)?]) };
        let (Some(i), Some(k), Some(start), Some(end), Some(view)) = (f(&r, "i"), f(&r, "k"), v("x0", "y0", "z0"), v("x1", "y1", "z1"), v("vx", "vy", "vz")) else { continue };
        let heads = f(&r, "a").zip(f(&r, "b"));
        let i = i as usize;
        if out.last().is_none_or(|s| s.index != i) {
            out.push(StoredScanStep { index: i, feature: s(&r, "feature").unwrap_or_default(), sensor: s(&r, "sensor").unwrap_or_default(), setup: f(&r, "setup").unwrap_or(1.0) as u8, passes: Vec::new() });
        }
        let (head_a, head_b) = heads.unwrap_or((0.0, 0.0));
        out.last_mut().unwrap().passes.push(StoredPass { index: k as usize, pass: super::ScanPass { start, end, view, head_a, head_b }, heads });
    }
    Ok(out)
}

/// What validation found.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Validation {
    pub plan: String,
    pub validated: bool,
    pub touches_checked: usize,
    pub moves_checked: usize,
    /// Poses of laser and confocal sensor bodies checked along their passes.
    pub sensor_poses_checked: usize,
    pub collisions: Vec<String>,
    pub clearance_mm: f64,
}

/// A25: checks every touch and every move of every probe step against the
/// mesh; marks the plan validated when nothing collides, else refuses.
pub fn validate(store: &Store, plan: &str, mesh: &WorkpieceMesh, clearance: Option<f64>, agent: &str) -> Result<Validation, PlanError> {
    let (st, workpiece) = status(store, plan)?;
    if st == Status::Approved {
        return Err(PlanError::Input(format!("<{plan}> is approved already; make a new plan to change it")));
    }
    let features = inputs::features(store, &workpiece)?;
    let sensors = inputs::sensors(store)?;
    let steps = stored_probe_steps(store, plan)?;
    let mut collisions = Vec::new();
    let (mut touches, mut moves) = (0, 0);
    let mut clearance_used = clearance;
    for step in &steps {
        // Each step is checked with its own probe's stylus, as the catalogue describes it.
        let probe =
            sensors.get(&step.sensor).filter(|s| s.kind == Some(SensorKind::Probe)).ok_or_else(|| PlanError::Input(format!("step {} of <{plan}> touches with <{}>, which the catalogue does not describe as a touch probe", step.index, step.sensor)))?;
        let stylus = stylus_of(probe, clearance);
        clearance_used = Some(stylus.clearance);
        let own: HashSet<u32> = features.get(&step.feature).map(|f| mesh.triangles_of(&f.faces).into_iter().collect()).unwrap_or_default();
        let (up, _) = setup_up(mesh.lo, mesh.hi, step.setup);
        let safe = safe_height(mesh.lo, mesh.hi, step.setup);
        let label = features.get(&step.feature).map_or(local(&step.feature).to_owned(), |f| f.label.clone());
        for (k, pt) in &step.points {
            touches += 1;
            if let Err(e) = check_touch(mesh, pt, step.stylus, step.setup, &stylus, &own) {
                collisions.push(format!("step {} ({label}), point {k} at ({:.3}, {:.3}, {:.3}): {e}", step.index, pt.position[0], pt.position[1], pt.position[2]));
            }
        }
        for w in step.points.windows(2) {
            moves += 1;
            let pre = |p: &ProbePoint| crate::geom::vec3::add(p.position, crate::geom::vec3::scale(p.normal, stylus.tip_radius + p.approach_mm));
            if let Err(e) = route(mesh, pre(&w[0].1), pre(&w[1].1), step.stylus, up, safe, &stylus) {
                collisions.push(format!("step {} ({label}), move from point {} to point {}: {e}", step.index, w[0].0, w[1].0));
            }
        }
    }
    // Laser and confocal steps: the sensor body along every pass.
    let mut poses = 0;
    let body_clearance = clearance.unwrap_or(super::sequence::BODY_CLEARANCE_MM);
    for step in stored_scan_steps(store, plan)? {
        let label = features.get(&step.feature).map_or(local(&step.feature).to_owned(), |f| f.label.clone());
        let Some(sensor) = sensors.get(&step.sensor) else {
            return Err(PlanError::Input(format!("step {} of <{plan}> scans with <{}>, which the catalogue does not describe", step.index, step.sensor)));
        };
        let Some(body) = super::sequence::body_of(sensor) else {
            collisions.push(format!("step {} ({label}): cannot check the poses of {}: the catalogue gives no mg:standoffDistance, mg:mechanicalDiameter and mg:mechanicalLength for it", step.index, sensor.label));
            continue;
        };
        let passes: Vec<super::ScanPass> = step.passes.iter().map(|p| p.pass.clone()).collect();
        match super::collision::check_scan_passes(mesh, &passes, &body, step.setup, body_clearance) {
            Ok(n) => poses += n,
            Err(e) => collisions.push(format!("step {} ({label}), {} {e}", step.index, sensor.label)),
        }
    }
    let validated = collisions.is_empty();
    let clearance_mm = clearance_used.unwrap_or(body_clearance);
    let result = if validated {
        format!("no collision: {touches} touches, {moves} moves and {poses} scanner poses checked against {} (sha256 {}) with {clearance_mm} mm clearance", mesh.source, mesh.sha256)
    } else {
        format!("{} collisions: {}", collisions.len(), collisions.join("; "))
    };
    if validated {
        change_status(store, plan, Status::Validated, &Activity { class: "PlanValidation", label: "collision check".into(), agent: agent.to_owned(), time: crate::util::now_rfc3339(), result })?;
    }
    Ok(Validation { plan: plan.to_owned(), validated, touches_checked: touches, moves_checked: moves, sensor_poses_checked: poses, collisions, clearance_mm })
}

/// Approves a validated plan in the name of `by`.
pub fn approve(store: &Store, plan: &str, by: &str) -> Result<String, PlanError> {
    if by.trim().is_empty() {
        return Err(PlanError::Input("an approval needs the approver's name (--by NAME)".into()));
    }
    let (st, _) = status(store, plan)?;
    match st {
        Status::Draft => Err(PlanError::Refused(format!("<{plan}> is a draft: validate it first (`metrograph plan validate`)"))),
        Status::Approved => Err(PlanError::Refused(format!("<{plan}> is approved already"))),
        Status::Validated => {
            let time = crate::util::now_rfc3339();
            change_status(store, plan, Status::Approved, &Activity { class: "PlanApproval", label: "approval".into(), agent: by.to_owned(), time: time.clone(), result: format!("approved by {by}") })?;
            Ok(time)
        }
    }
}

/// An approved plan of `workpiece` made from exactly `inputs` (same keys,
/// same content hashes), if the store holds one: what `inspect` reuses
/// instead of planning again when nothing it reads has changed. The newest
/// such plan by creation time (then IRI) wins.
pub fn approved_plan_with_inputs(store: &Store, workpiece: &str, inputs: &[PlanInput]) -> Result<Option<String>, PlanError> {
    let q = format!(
        "PREFIX mg: <{mg}> PREFIX prov: <{prov}> PREFIX dcterms: <http://purl.org/dc/terms/>
         SELECT ?plan ?created ?entity ?sha WHERE {{
           ?plan a mg:MeasurementPlan ; mg:planFor <{workpiece}> ; mg:planStatus mg:Approved ;
                 dcterms:created ?created ; prov:wasGeneratedBy ?act .
           ?act prov:used ?entity . ?entity mg:sha256 ?sha .
         }} ORDER BY DESC(?created) DESC(?plan)",
        mg = vocab::MG,
        prov = vocab::PROV
    );
    let mut seen: Vec<(String, Vec<(String, String)>)> = Vec::new();
    for r in rows(store, &q)? {
        let (Some(plan), Some(entity), Some(sha)) = (s(&r, "plan"), s(&r, "entity"), s(&r, "sha")) else { continue };
        let key = entity.strip_prefix(&format!("{plan}/input/")).unwrap_or(&entity).to_owned();
        match seen.iter_mut().find(|(p, _)| *p == plan) {
            Some((_, v)) => v.push((key, sha)),
            None => seen.push((plan, vec![(key, sha)])),
        }
    }
    let mut want: Vec<(String, String)> = inputs.iter().map(|i| (i.key.clone(), i.sha256.clone())).collect();
    want.sort();
    for (plan, mut have) in seen {
        have.sort();
        if have == want {
            return Ok(Some(plan));
        }
    }
    Ok(None)
}
