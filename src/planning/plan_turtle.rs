//! A plan as Turtle for its own named graph (`<plan>/graph`): the plan with
//! its status and provenance (validation and approval are added later by
//! `lifecycle`), requirements, every sensor decision with its
//! checks and fired rules, gaps, and the steps with their points or passes.

use std::fmt::Write;

use super::lifecycle::Plan;
use crate::product::turtle::{esc, num};

fn point(p: [f64; 3], class: &str) -> String {
    format!("[ a mg:{class} ; mg:x {} ; mg:y {} ; mg:z {} ]", num(p[0]), num(p[1]), num(p[2]))
}
fn qv(v: f64, unit: &str) -> String {
    format!("[ a qudt:QuantityValue ; qudt:numericValue {} ; qudt:unit unit:{unit} ]", num(v))
}

pub fn plan_turtle(p: &Plan) -> String {
    let mut t = String::new();
    t.push_str("@prefix mg: <https://w3id.org/metrograph#> .\n@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .\n@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .\n@prefix dcterms: <http://purl.org/dc/terms/> .\n@prefix prov: <http://www.w3.org/ns/prov#> .\n@prefix qudt: <http://qudt.org/schema/qudt/> .\n@prefix unit: <http://qudt.org/vocab/unit/> .\n\n");
    let iri = &p.iri;
    let _ = writeln!(t, "# Measurement plan made by `metrograph plan create`. Regenerate rather than edit.\n");
    let _ = writeln!(t, "<{iri}> a mg:MeasurementPlan ;\n    rdfs:label \"{}\" ;\n    mg:planFor <{}> ;\n    mg:usesRuleSet <{}> ;\n    mg:planStatus mg:{} ;\n    dcterms:created \"{}\"^^xsd:dateTime ;\n    mg:estimatedDuration {} ;\n    prov:wasGeneratedBy <{iri}/planning> .",
        esc(&p.label), p.workpiece, p.rule_set, p.status.local_name(), p.created, qv(p.duration_s, "SEC"));
    let sw = format!("https://w3id.org/metrograph/software/metrograph-{}", env!("CARGO_PKG_VERSION"));
    let _ = writeln!(t, "<{sw}> a mg:Software ; rdfs:label \"metrograph\" ; mg:softwareVersion \"{}\" ; mg:implements mg:algorithm-measurement-planning .", env!("CARGO_PKG_VERSION"));
    let mut used = vec![format!("<{}>", p.workpiece), format!("<{}>", p.rule_set)];
    if let Some((src, sha)) = &p.mesh {
        let _ = writeln!(t, "<{iri}/input/mesh> a prov:Entity ; rdfs:label \"workpiece mesh\" ; mg:filePath \"{}\" ; mg:sha256 \"{sha}\" .", esc(src));
        used.push(format!("<{iri}/input/mesh>"));
    }
    let _ = writeln!(t, "<{iri}/planning> a prov:Activity ; rdfs:label \"measurement planning\" ; prov:used {} ;\n    prov:wasAssociatedWith <{sw}> ; mg:usedAlgorithm mg:algorithm-measurement-planning ;\n    prov:endedAtTime \"{}\"^^xsd:dateTime .", used.join(" , "), p.created);
    for (k, r) in p.requirements.iter().enumerate() {
        let (Some(target), Some(rule)) = (r.target_mm, &r.decision_rule) else { continue };
        let _ = writeln!(t, "<{iri}> mg:hasRequirement <{iri}/requirement/{}> .\n<{iri}/requirement/{}> a mg:MeasurementRequirement ; mg:forCharacteristic <{}> ; mg:derivedByRule <{rule}> ;\n    mg:targetUncertainty {} .", k + 1, k + 1, r.characteristic, qv(target, "MilliM"));
    }
    for (k, d) in p.selection.decisions.iter().enumerate() {
        let id = format!("{iri}/decision/{}", k + 1);
        let _ = write!(t, "<{iri}> mg:hasDecision <{id}> .\n<{id}> a mg:SensorDecision ; mg:forCharacteristic <{}> ; mg:aboutFeature <{}> ; mg:aboutSensor <{}> ;\n    mg:verdict mg:{} ; mg:scoreValue {} ; mg:reason \"{}\"",
            d.characteristic, d.feature, d.sensor, d.verdict.local_name(), num(d.score), esc(&d.reason));
        for r in &d.fired {
            let _ = write!(t, " ;\n    mg:firedRule <{r}>");
        }
        for c in &d.checks {
            let _ = write!(t, " ;\n    mg:hasCheck [ a mg:ConstraintCheck ; mg:checkKind \"{}\" ; mg:passes {} ; mg:reason \"{}\" ]", c.kind, c.passes, esc(&c.reason));
        }
        t.push_str(" .\n");
    }
    for (k, g) in p.gaps.iter().enumerate() {
        let _ = writeln!(t, "<{iri}> mg:hasGap <{iri}/gap/{}> .\n<{iri}/gap/{}> a mg:PlanningGap ; mg:forCharacteristic <{}> ; mg:aboutFeature <{}> ; mg:reason \"{}\" .", k + 1, k + 1, g.characteristic, g.feature, esc(&g.reason));
    }
    for s in &p.steps {
        let id = format!("{iri}/step/{}", s.index);
        let _ = write!(t, "<{iri}> mg:hasStep <{id}> .\n<{id}> a mg:PlanStep ; mg:stepIndex {} ; mg:measuresFeature <{}> ; mg:usesSensor <{}> ;\n    mg:sensorConfiguration mg:{} ; mg:setupIndex {} ; mg:reason \"{}\" ;\n    mg:estimatedDuration {}",
            s.index, s.feature, s.sensor, s.configuration.local_name(), s.setup, esc(&s.reason), qv(s.duration_s, "SEC"));
        for c in &s.characteristics {
            let _ = write!(t, " ;\n    mg:measuresCharacteristic <{c}>");
        }
        if let (Some(a), Some(b)) = (s.head_a, s.head_b) {
            let _ = write!(t, " ;\n    mg:headA {} ; mg:headB {}", dec(a), dec(b));
        }
        if let Some(sd) = s.stylus {
            let _ = write!(t, " ;\n    mg:viewDirection {}", point(sd, "Direction"));
        }
        if let Some(c) = s.coverage {
            let _ = write!(t, " ;\n    mg:estimatedCoverage {}", dec(c));
        }
        if !s.points.is_empty() {
            let _ = write!(t, " ;\n    mg:pointCount {}", s.points.len());
        }
        if !s.passes.is_empty() {
            let _ = write!(t, " ;\n    mg:passCount {}", s.passes.len());
        }
        t.push_str(" .\n");
        for (k, q) in s.points.iter().enumerate() {
            let _ = writeln!(t, "<{id}> mg:hasProbePoint <{id}/point/{}> .\n<{id}/point/{}> a mg:ProbePoint ; mg:pointIndex {} ; mg:position {} ;\n    mg:approachDirection {} ; mg:approachDistance {} ; mg:retractDistance {} .",
                k + 1, k + 1, k + 1, point(q.position, "CartesianPoint"), point([-q.normal[0], -q.normal[1], -q.normal[2]], "Direction"), qv(q.approach_mm, "MilliM"), qv(q.approach_mm, "MilliM"));
        }
        for (k, q) in s.passes.iter().enumerate() {
            let _ = writeln!(t, "<{id}> mg:hasPass <{id}/pass/{}> .\n<{id}/pass/{}> a mg:ScanPass ; mg:passIndex {} ; mg:passStart {} ; mg:passEnd {} ;\n    mg:viewDirection {} ; mg:headA {} ; mg:headB {} .",
                k + 1, k + 1, k + 1, point(q.start, "CartesianPoint"), point(q.end, "CartesianPoint"), point(q.view, "Direction"), dec(q.head_a), dec(q.head_b));
        }
    }
    // Pattern characteristics: measured through their members' steps.
    for a in &p.pattern_assignments {
        for s in p.steps.iter().filter(|s| p.members_of(&a.feature).contains(&s.feature) && s.sensor == a.sensor) {
            let _ = writeln!(t, "<{iri}/step/{}> mg:measuresCharacteristic <{}> .", s.index, a.characteristic);
        }
    }
    t
}

fn dec(v: f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    let s = format!("{r}");
    if s.contains('.') { s } else { format!("{s}.0") }
}
