//! A plan as the triples of its own named graph (`<plan>/graph`): the plan
//! with its status and provenance (validation and approval are added later
//! by `lifecycle`), requirements, every sensor decision with its checks and
//! fired rules, gaps, and the steps with their points or passes.
//!
//! The triples are built directly rather than written as Turtle and parsed
//! back (at 1,000 features the parse alone took 0.3 s). The document's
//! content hash is the SHA-256 of their N-Triples lines in emission order,
//! with blank nodes labelled from the plan IRI and a counter, so the same
//! plan gives the same hash and its blank nodes cannot meet another plan's.

use super::lifecycle::Plan;
use super::selection::Verdict;
use crate::graph_emitter::{boolean, decimal, double, integer, mg, nn, prov, string, typed, Emitter, XSD_DATETIME};
use crate::store::RdfDocument;
use crate::vocab;

const DCTERMS_CREATED: &str = "http://purl.org/dc/terms/created";

/// The plan graph as a document ready for `Store::load` (its triples in the
/// default graph; the load puts them in `<plan>/graph`).
pub fn plan_document(p: &Plan) -> RdfDocument {
    let iri = p.iri.as_str();
    let mut e = Emitter::new("plan", iri);
    let label = nn(vocab::RDFS_LABEL);
    let plan = nn(iri);
    let sub = |path: &str| nn(format!("{iri}/{path}"));

    e.a(plan.clone(), mg("MeasurementPlan"));
    e.t(plan.clone(), label.clone(), string(&p.label));
    e.t(plan.clone(), mg("planFor"), nn(&p.workpiece));
    e.t(plan.clone(), mg("usesRuleSet"), nn(&p.rule_set));
    e.t(plan.clone(), mg("planStatus"), mg(p.status.local_name()));
    e.t(plan.clone(), nn(DCTERMS_CREATED), typed(&p.created, XSD_DATETIME));
    let d = e.qv(p.duration_s, "SEC");
    e.t(plan.clone(), mg("estimatedDuration"), d);
    e.t(plan.clone(), prov("wasGeneratedBy"), sub("planning"));

    let sw = e.software(p.software_build.as_deref());
    e.t(sw.clone(), mg("implements"), mg("algorithm-measurement-planning"));

    let activity = sub("planning");
    let mut used = vec![nn(&p.workpiece), nn(&p.rule_set)];
    for input in &p.inputs {
        let ent = sub(&format!("input/{}", input.key));
        e.a(ent.clone(), prov("Entity"));
        e.t(ent.clone(), label.clone(), string(&input.label));
        if let Some(g) = &input.graph {
            // This version of the model graph, as the registry hashed it.
            e.t(ent.clone(), prov("specializationOf"), nn(g));
        }
        if let Some(f) = &input.file {
            e.t(ent.clone(), mg("filePath"), string(f));
        }
        e.t(ent.clone(), mg("sha256"), string(&input.sha256));
        used.push(ent);
    }
    e.a(activity.clone(), prov("Activity"));
    e.t(activity.clone(), label.clone(), string("measurement planning"));
    for u in used {
        e.t(activity.clone(), prov("used"), u);
    }
    e.t(activity.clone(), prov("wasAssociatedWith"), sw);
    e.t(activity.clone(), mg("usedAlgorithm"), mg("algorithm-measurement-planning"));
    e.t(activity.clone(), prov("endedAtTime"), typed(&p.created, XSD_DATETIME));

    for (k, r) in p.requirements.iter().enumerate() {
        let (Some(target), Some(rule)) = (r.target_mm, &r.decision_rule) else { continue };
        let id = sub(&format!("requirement/{}", k + 1));
        e.t(plan.clone(), mg("hasRequirement"), id.clone());
        e.a(id.clone(), mg("MeasurementRequirement"));
        e.t(id.clone(), mg("forCharacteristic"), nn(&r.characteristic));
        e.t(id.clone(), mg("derivedByRule"), nn(rule));
        let q = e.qv(target, "MilliM");
        e.t(id, mg("targetUncertainty"), q);
    }
    for (k, d) in p.selection.decisions.iter().enumerate() {
        let id = sub(&format!("decision/{}", k + 1));
        e.t(plan.clone(), mg("hasDecision"), id.clone());
        e.a(id.clone(), mg("SensorDecision"));
        e.t(id.clone(), mg("forCharacteristic"), nn(&d.characteristic));
        e.t(id.clone(), mg("aboutFeature"), nn(&d.feature));
        e.t(id.clone(), mg("aboutSensor"), nn(&d.sensor));
        e.t(id.clone(), mg("verdict"), mg(d.verdict.local_name()));
        e.t(id.clone(), mg("scoreValue"), double(d.score));
        e.t(id.clone(), mg("reason"), string(&d.reason));
        for r in &d.fired {
            e.t(id.clone(), mg("firedRule"), nn(r));
        }
        // Every failed check is kept (why a sensor was rejected, with the
        // numbers); passed checks only for the chosen sensor (why it was
        // chosen). A candidate passed every check by definition, and its
        // reason says why it ranked lower: at 1,000 features its passed
        // checks would be a third of the plan graph.
        for c in d.checks.iter().filter(|c| !c.passes || d.verdict == Verdict::Chosen) {
            let b = e.bnode();
            e.t(id.clone(), mg("hasCheck"), b.clone());
            e.a(b.clone(), mg("ConstraintCheck"));
            e.t(b.clone(), mg("checkKind"), string(c.kind));
            e.t(b.clone(), mg("passes"), boolean(c.passes));
            e.t(b, mg("reason"), string(&c.reason));
        }
    }
    for (k, g) in p.gaps.iter().enumerate() {
        let id = sub(&format!("gap/{}", k + 1));
        e.t(plan.clone(), mg("hasGap"), id.clone());
        e.a(id.clone(), mg("PlanningGap"));
        e.t(id.clone(), mg("forCharacteristic"), nn(&g.characteristic));
        e.t(id.clone(), mg("aboutFeature"), nn(&g.feature));
        e.t(id, mg("reason"), string(&g.reason));
    }
    for s in &p.steps {
        let id = sub(&format!("step/{}", s.index));
        e.t(plan.clone(), mg("hasStep"), id.clone());
        e.a(id.clone(), mg("PlanStep"));
        e.t(id.clone(), mg("stepIndex"), integer(s.index));
        e.t(id.clone(), mg("measuresFeature"), nn(&s.feature));
        e.t(id.clone(), mg("usesSensor"), nn(&s.sensor));
        e.t(id.clone(), mg("sensorConfiguration"), mg(s.configuration.local_name()));
        e.t(id.clone(), mg("setupIndex"), integer(s.setup as usize));
        e.t(id.clone(), mg("reason"), string(&s.reason));
        let d = e.qv(s.duration_s, "SEC");
        e.t(id.clone(), mg("estimatedDuration"), d);
        for c in &s.characteristics {
            e.t(id.clone(), mg("measuresCharacteristic"), nn(c));
        }
        if let (Some(a), Some(b)) = (s.head_a, s.head_b) {
            e.t(id.clone(), mg("headA"), decimal(a));
            e.t(id.clone(), mg("headB"), decimal(b));
        }
        if let Some(sd) = s.stylus {
            let v = e.xyz(sd, "Direction");
            e.t(id.clone(), mg("viewDirection"), v);
        }
        if let Some(c) = s.coverage {
            e.t(id.clone(), mg("estimatedCoverage"), decimal(c));
        }
        // A probe step states the approach (= retract) distance once, the
        // least of its points' (what DMIS SNSET/APPRCH gets, so the
        // controller never starts a touch further out than was checked);
        // a point states its own only where it is longer.
        let step_approach = s.points.iter().map(|q| q.approach_mm).fold(f64::INFINITY, f64::min);
        if !s.points.is_empty() {
            e.t(id.clone(), mg("pointCount"), integer(s.points.len()));
            let a = e.qv(step_approach, "MilliM");
            e.t(id.clone(), mg("approachDistance"), a);
            let r = e.qv(step_approach, "MilliM");
            e.t(id.clone(), mg("retractDistance"), r);
        }
        if !s.passes.is_empty() {
            e.t(id.clone(), mg("passCount"), integer(s.passes.len()));
        }
        for (k, q) in s.points.iter().enumerate() {
            let pt = sub(&format!("step/{}/point/{}", s.index, k + 1));
            e.t(id.clone(), mg("hasProbePoint"), pt.clone());
            e.a(pt.clone(), mg("ProbePoint"));
            e.t(pt.clone(), mg("pointIndex"), integer(k + 1));
            let pos = e.xyz(q.position, "CartesianPoint");
            e.t(pt.clone(), mg("position"), pos);
            let dir = e.xyz([-q.normal[0], -q.normal[1], -q.normal[2]], "Direction");
            e.t(pt.clone(), mg("approachDirection"), dir);
            if q.approach_mm > step_approach + 1e-9 {
                let a = e.qv(q.approach_mm, "MilliM");
                e.t(pt, mg("approachDistance"), a);
            }
        }
        for (k, q) in s.passes.iter().enumerate() {
            let ps = sub(&format!("step/{}/pass/{}", s.index, k + 1));
            e.t(id.clone(), mg("hasPass"), ps.clone());
            e.a(ps.clone(), mg("ScanPass"));
            e.t(ps.clone(), mg("passIndex"), integer(k + 1));
            let a = e.xyz(q.start, "CartesianPoint");
            e.t(ps.clone(), mg("passStart"), a);
            let b = e.xyz(q.end, "CartesianPoint");
            e.t(ps.clone(), mg("passEnd"), b);
            let v = e.xyz(q.view, "Direction");
            e.t(ps.clone(), mg("viewDirection"), v);
            e.t(ps.clone(), mg("headA"), decimal(q.head_a));
            e.t(ps, mg("headB"), decimal(q.head_b));
        }
    }
    // Pattern characteristics: measured through their members' steps.
    for a in &p.pattern_assignments {
        let members = p.members_of(&a.feature);
        for s in p.steps.iter().filter(|s| members.contains(&s.feature) && s.sensor == a.sensor) {
            e.t(sub(&format!("step/{}", s.index)), mg("measuresCharacteristic"), nn(&a.characteristic));
        }
    }
    e.into_document(format!("plan {iri}"))
}
