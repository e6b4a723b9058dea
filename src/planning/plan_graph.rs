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

use oxigraph::model::{BlankNode, Literal, NamedNode, NamedOrBlankNode, Term, Triple};
use std::io::Write;

use sha2::{Digest, Sha256};

use super::lifecycle::Plan;
use super::selection::Verdict;
use crate::store::RdfDocument;
use crate::vocab;

const XSD_DOUBLE: &str = "http://www.w3.org/2001/XMLSchema#double";
const XSD_DECIMAL: &str = "http://www.w3.org/2001/XMLSchema#decimal";
const XSD_INTEGER: &str = "http://www.w3.org/2001/XMLSchema#integer";
const XSD_BOOLEAN: &str = "http://www.w3.org/2001/XMLSchema#boolean";
const XSD_DATETIME: &str = "http://www.w3.org/2001/XMLSchema#dateTime";
const DCTERMS_CREATED: &str = "http://purl.org/dc/terms/created";
const QUDT: &str = "http://qudt.org/schema/qudt/";
const UNIT: &str = "http://qudt.org/vocab/unit/";

fn nn(iri: impl Into<String>) -> NamedNode {
    NamedNode::new_unchecked(iri)
}
fn mg(local: &str) -> NamedNode {
    nn(vocab::mg(local))
}
fn typed(lexical: impl Into<String>, datatype: &str) -> Term {
    Literal::new_typed_literal(lexical, nn(datatype)).into()
}
fn double(v: f64) -> Term {
    typed(crate::product::turtle::num(v), XSD_DOUBLE)
}
fn decimal(v: f64) -> Term {
    let r = (v * 1e6).round() / 1e6;
    let s = format!("{r}");
    typed(if s.contains('.') { s } else { format!("{s}.0") }, XSD_DECIMAL)
}
fn integer(v: usize) -> Term {
    typed(v.to_string(), XSD_INTEGER)
}
fn boolean(v: bool) -> Term {
    typed(if v { "true" } else { "false" }, XSD_BOOLEAN)
}
fn string(v: &str) -> Term {
    Literal::new_simple_literal(v).into()
}

/// Collects triples and the hash of their N-Triples lines.
struct Emitter {
    triples: Vec<Triple>,
    hash: Sha256,
    bnode_prefix: String,
    bnodes: usize,
    rdf_type: NamedNode,
}

impl Emitter {
    fn t(&mut self, s: impl Into<NamedOrBlankNode>, p: NamedNode, o: impl Into<Term>) {
        let t = Triple::new(s, p, o);
        // Hashing writes straight into the digest (no line is allocated);
        // a digest cannot fail to take bytes.
        let _ = writeln!(self.hash, "{t} .");
        self.triples.push(t);
    }
    fn a(&mut self, s: impl Into<NamedOrBlankNode>, class: NamedNode) {
        let p = self.rdf_type.clone();
        self.t(s, p, class);
    }
    fn bnode(&mut self) -> BlankNode {
        self.bnodes += 1;
        BlankNode::new_unchecked(format!("{}n{}", self.bnode_prefix, self.bnodes))
    }
    /// A typed x/y/z node (`mg:CartesianPoint`, `mg:Direction`).
    fn xyz(&mut self, p: [f64; 3], class: &str) -> BlankNode {
        let b = self.bnode();
        self.a(b.clone(), mg(class));
        for (k, v) in ["x", "y", "z"].iter().zip(p) {
            self.t(b.clone(), mg(k), double(v));
        }
        b
    }
    /// A QUDT quantity value.
    fn qv(&mut self, v: f64, unit: &str) -> BlankNode {
        let b = self.bnode();
        self.a(b.clone(), nn(format!("{QUDT}QuantityValue")));
        self.t(b.clone(), nn(format!("{QUDT}numericValue")), double(v));
        self.t(b.clone(), nn(format!("{QUDT}unit")), nn(format!("{UNIT}{unit}")));
        b
    }
}

/// The plan graph as a document ready for `Store::load` (its triples in the
/// default graph; the load puts them in `<plan>/graph`).
pub fn plan_document(p: &Plan) -> RdfDocument {
    let iri = p.iri.as_str();
    let prefix: String = crate::store::sha256_hex(iri.as_bytes()).chars().take(16).collect();
    let mut e = Emitter { triples: Vec::new(), hash: Sha256::new(), bnode_prefix: format!("plan{prefix}"), bnodes: 0, rdf_type: nn(vocab::RDF_TYPE) };
    let label = nn(vocab::RDFS_LABEL);
    let prov = |l: &str| nn(format!("{}{l}", vocab::PROV));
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

    let version = env!("CARGO_PKG_VERSION");
    // The crate version alone stayed 0.1.0 while the algorithms changed, so
    // the software node names the build too (`Plan::software_build`). One
    // node per build: two builds' plans in one store never give one node two
    // builds.
    let build = p.software_build.as_deref();
    let sw = match build {
        Some(b) => nn(format!("https://w3id.org/metrograph/software/metrograph-{version}+{b}")),
        None => nn(format!("https://w3id.org/metrograph/software/metrograph-{version}")),
    };
    e.a(sw.clone(), mg("Software"));
    e.t(sw.clone(), label.clone(), string("metrograph"));
    e.t(sw.clone(), mg("softwareVersion"), string(version));
    if let Some(b) = build {
        e.t(sw.clone(), mg("softwareBuild"), string(b));
    }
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
    let sha256 = e.hash.finalize().iter().map(|b| format!("{b:02x}")).collect();
    let quads = e.triples.into_iter().map(|t| t.in_graph(oxigraph::model::GraphName::DefaultGraph)).collect();
    RdfDocument { source: format!("plan {iri}"), format: oxigraph::io::RdfFormat::NTriples, quads, sha256 }
}
