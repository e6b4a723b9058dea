//! One geometry run as the triples of its analysis graph:
//!
//! - the run: an `mg:AnalysisRun` (a `prov:Activity`) with its algorithm,
//!   the software build, every parameter, its start and end, what it used,
//!   and the executions its inputs come from (`mg:inspectionOf`);
//! - each input the store did not know: a `prov:Entity` named by its hash,
//!   with `mg:sha256` and `mg:filePath`;
//! - what it generated, derived from the inputs and pinned by the hash of
//!   the file written, if any: an `mg:RegisteredShape` (`<run>/registered`)
//!   with one `mg:RigidTransform` per data set it moved
//!   (`<run>/transform/K`: the matrix, the length unit, the RMS residual,
//!   the overlap ξ0, the pair count and any ambiguity the run reported);
//!   `mg:DifferentialProperties` (`<run>/differential-properties`); or an
//!   `mg:Segmentation` (`<run>/segmentation`) with one
//!   `mg:RecognisedRegion` per region (`<run>/region/ID`: surface type,
//!   primitive, faces, area, fit residual and form deviation, the nominal
//!   feature it matched).

use oxigraph::model::NamedNode;

use super::RunFile;
use crate::graph_emitter::{boolean, double, integer, mg, nn, prov, string, typed, Emitter, XSD_DATETIME};
use crate::store::RdfDocument;
use crate::vocab;

/// Where runs are named: `<ANALYSIS_BASE><stamp>-<hash>`.
pub const ANALYSIS_BASE: &str = "https://w3id.org/metrograph/analysis/";
/// Where inputs the store does not know are named: `<FILE_BASE><sha256>`.
pub const FILE_BASE: &str = "https://w3id.org/metrograph/file/sha256-";

/// A parameter's value, typed as its literal will be.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamValue {
    Number(f64),
    Integer(i64),
    Bool(bool),
    Text(String),
}

/// One data set's transform into the target frame.
#[derive(Debug, Clone)]
pub struct RegisteredTransform {
    /// Index into the run's inputs of the data set the transform moves.
    pub input: usize,
    pub source_frame: String,
    pub target_frame: String,
    /// 4 × 4, row-major; maps source coordinates into the target frame.
    pub matrix: [[f64; 4]; 4],
    /// In the run's length unit.
    pub rmse: f64,
    pub overlap: f64,
    pub pairs: usize,
    pub ambiguity: Option<String>,
    /// The pose's least-squares standard uncertainty from the fit's
    /// residuals, where the run estimated one.
    pub uncertainty: Option<PoseUncertainty>,
}

/// A registration's standard uncertainty, as the fit's residuals give it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseUncertainty {
    /// About the least determined axis, in degrees.
    pub rotation_deg: f64,
    /// Along the least determined direction, in the length unit.
    pub translation: f64,
    /// The residuals' standard deviation (point to surface, over N − 6
    /// degrees of freedom), in the length unit.
    pub residual_sigma: f64,
}

/// One region of a segmentation, as its run reported it.
#[derive(Debug, Clone)]
pub struct SegmentedRegion {
    pub id: usize,
    /// Table 3-1's type label: −4 spherical cup … 4 spherical cap, 5 plane.
    pub surface_type: Option<i32>,
    /// plane, sphere, cylinder, cone, torus, or freeform.
    pub primitive: String,
    pub faces: usize,
    /// In the run's length unit, squared.
    pub area: f64,
    /// The primitive fit's RMS residual and form deviation, in the length unit.
    pub rms: Option<f64>,
    pub form_deviation: Option<f64>,
    /// The id of the nominal feature it was matched to, if any.
    pub matches: Option<String>,
}

/// What a run generated.
#[derive(Debug, Clone)]
pub enum RunResult {
    /// A registration (`<run>/registered`): one transform per data set moved.
    Registered(Vec<RegisteredTransform>),
    /// Per-vertex normals, principal curvatures, shape index and curvedness
    /// (`<run>/differential-properties`), of a mesh of this many vertices.
    DifferentialProperties { vertices: usize },
    /// A segmentation (`<run>/segmentation`) and its regions.
    Segmentation(Vec<SegmentedRegion>),
}

impl RunResult {
    fn class_and_path(&self) -> (&'static str, &'static str) {
        match self {
            RunResult::Registered(_) => ("RegisteredShape", "registered"),
            RunResult::DifferentialProperties { .. } => ("DifferentialProperties", "differential-properties"),
            RunResult::Segmentation(_) => ("Segmentation", "segmentation"),
        }
    }
}

/// Everything the analysis graph says about one run.
#[derive(Debug, Clone)]
pub struct GeometryRun {
    pub iri: String,
    pub label: String,
    /// Local name of the `mg:Algorithm` individual (`algorithm-…`).
    pub algorithm: &'static str,
    /// `xsd:dateTime` lexical forms.
    pub started: String,
    pub ended: String,
    pub parameters: Vec<(String, ParamValue)>,
    pub inputs: Vec<RunFile>,
    /// QUDT local name of the coordinates' length unit (`MilliM`, …).
    pub unit: &'static str,
    pub result: RunResult,
    /// The file the run wrote (path, SHA-256), which the result entity is.
    pub output: Option<(String, String)>,
    pub software_build: Option<String>,
}

impl GeometryRun {
    /// A fresh run IRI: the start time and a hash over the command, the
    /// start, this instant's nanoseconds, the process and the inputs, so
    /// two runs never share one (a run's graph is never replaced).
    pub fn new_iri(command: &str, started: &str, inputs: &[RunFile]) -> String {
        let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let mut key = format!("{command}\n{started}\n{nanos}\n{}\n", std::process::id());
        for f in inputs {
            key.push_str(&f.sha256);
            key.push('\n');
        }
        let hash = crate::store::sha256_hex(key.as_bytes());
        let stamp: String = started.chars().filter(|c| c.is_ascii_alphanumeric()).collect();
        format!("{ANALYSIS_BASE}{stamp}-{}", &hash[..12])
    }

    /// The entity the run generated: `<run>/registered`, `…/differential-properties`
    /// or `…/segmentation`.
    pub fn result_iri(&self) -> String {
        format!("{}/{}", self.iri, self.result.class_and_path().1)
    }

    /// The entity standing for input `k`: the store's, or one named by its hash.
    pub fn input_node(&self, k: usize) -> NamedNode {
        let f = &self.inputs[k];
        match &f.entity {
            Some(e) => nn(e),
            None => nn(format!("{FILE_BASE}{}", f.sha256)),
        }
    }
}

/// Flattens a JSON object of options into named parameters: nested
/// objects by dotted names, arrays as their JSON text; nulls are left out
/// (an option not set).
pub fn parameters_from_json(prefix: &str, v: &serde_json::Value, out: &mut Vec<(String, ParamValue)>) {
    let name = |k: &str| if prefix.is_empty() { k.to_owned() } else { format!("{prefix}.{k}") };
    match v {
        serde_json::Value::Object(map) => {
            for (k, x) in map {
                parameters_from_json(&name(k), x, out);
            }
        }
        serde_json::Value::Null => {}
        serde_json::Value::Bool(b) => out.push((prefix.to_owned(), ParamValue::Bool(*b))),
        serde_json::Value::Number(n) => match n.as_i64() {
            Some(i) => out.push((prefix.to_owned(), ParamValue::Integer(i))),
            None => out.push((prefix.to_owned(), ParamValue::Number(n.as_f64().unwrap_or(f64::NAN)))),
        },
        serde_json::Value::String(s) => out.push((prefix.to_owned(), ParamValue::Text(s.clone()))),
        serde_json::Value::Array(_) => out.push((prefix.to_owned(), ParamValue::Text(v.to_string()))),
    }
}

/// The QUDT area unit of a length unit, where the ontology declares one.
fn area_unit(length: &str) -> Option<&'static str> {
    match length {
        "MilliM" => Some("MilliM2"),
        "M" => Some("M2"),
        "MicroM" => Some("MicroM2"),
        _ => None,
    }
}

fn matrix_text(m: &[[f64; 4]; 4]) -> String {
    // `{}` of an f64 is the shortest text that reads back to the same value.
    m.iter().flatten().map(|x| format!("{}", if *x == 0.0 { 0.0 } else { *x })).collect::<Vec<_>>().join(" ")
}

/// The run's graph as a document for `Store::load` (the load puts it in
/// `<run>/graph`, the graph its `mg:AnalysisRun` root names).
pub fn run_document(r: &GeometryRun) -> RdfDocument {
    let mut e = Emitter::new("run", &r.iri);
    let label = nn(vocab::RDFS_LABEL);
    let run = nn(&r.iri);
    let sw = e.software(r.software_build.as_deref());

    e.a(run.clone(), mg("AnalysisRun"));
    e.t(run.clone(), label.clone(), string(&r.label));
    e.t(run.clone(), mg("usedAlgorithm"), mg(r.algorithm));
    e.t(run.clone(), prov("wasAssociatedWith"), sw);
    e.t(run.clone(), prov("startedAtTime"), typed(&r.started, XSD_DATETIME));
    e.t(run.clone(), prov("endedAtTime"), typed(&r.ended, XSD_DATETIME));
    let mut executions: Vec<&str> = Vec::new();
    for (k, f) in r.inputs.iter().enumerate() {
        let node = r.input_node(k);
        e.t(run.clone(), prov("used"), node.clone());
        if f.entity.is_none() {
            e.a(node.clone(), prov("Entity"));
            e.t(node.clone(), mg("sha256"), string(&f.sha256));
            e.t(node, mg("filePath"), string(&f.file));
        }
        if let Some(x) = f.execution.as_deref().filter(|x| !executions.contains(x)) {
            executions.push(x);
        }
    }
    for x in executions {
        e.t(run.clone(), mg("inspectionOf"), nn(x));
    }
    for (name, value) in &r.parameters {
        let p = e.bnode();
        e.t(run.clone(), mg("hasParameter"), p.clone());
        e.a(p.clone(), mg("ParameterSetting"));
        e.t(p.clone(), mg("parameterName"), string(name));
        let v = match value {
            ParamValue::Number(x) => double(*x),
            ParamValue::Integer(i) => typed(i.to_string(), crate::graph_emitter::XSD_INTEGER),
            ParamValue::Bool(b) => boolean(*b),
            ParamValue::Text(s) => string(s),
        };
        e.t(p, mg("parameterValue"), v);
    }

    let shape = nn(r.result_iri());
    e.a(shape.clone(), mg(r.result.class_and_path().0));
    e.t(shape.clone(), label.clone(), string(&format!("{}: result", r.label)));
    e.t(shape.clone(), prov("wasGeneratedBy"), run);
    for k in 0..r.inputs.len() {
        e.t(shape.clone(), prov("wasDerivedFrom"), r.input_node(k));
    }
    if let Some((file, sha)) = &r.output {
        e.t(shape.clone(), mg("sha256"), string(sha));
        e.t(shape.clone(), mg("filePath"), string(file));
    }
    match &r.result {
        RunResult::Registered(transforms) => {
            for (k, t) in transforms.iter().enumerate() {
                let node = nn(format!("{}/transform/{}", r.iri, k + 1));
                e.t(shape.clone(), mg("registrationTransform"), node.clone());
                e.a(node.clone(), mg("RigidTransform"));
                if t.input < r.inputs.len() {
                    e.t(node.clone(), mg("appliesTo"), r.input_node(t.input));
                }
                e.t(node.clone(), mg("sourceFrame"), string(&t.source_frame));
                e.t(node.clone(), mg("targetFrame"), string(&t.target_frame));
                e.t(node.clone(), mg("matrix4x4"), string(&matrix_text(&t.matrix)));
                e.t(node.clone(), nn(format!("{}unit", vocab::QUDT)), nn(format!("{}{}", vocab::UNIT, r.unit)));
                let q = e.qv(t.rmse, r.unit);
                e.t(node.clone(), mg("rmsResidual"), q);
                e.t(node.clone(), mg("overlapProportion"), double(t.overlap.clamp(0.0, 1.0)));
                e.t(node.clone(), mg("pairCount"), integer(t.pairs));
                if let Some(u) = t.uncertainty {
                    let q = e.qv(u.rotation_deg, "DEG");
                    e.t(node.clone(), mg("rotationStandardUncertainty"), q);
                    let q = e.qv(u.translation, r.unit);
                    e.t(node.clone(), mg("translationStandardUncertainty"), q);
                    let q = e.qv(u.residual_sigma, r.unit);
                    e.t(node.clone(), mg("residualStandardDeviation"), q);
                }
                if let Some(a) = &t.ambiguity {
                    e.t(node, mg("ambiguity"), string(a));
                }
            }
        }
        RunResult::DifferentialProperties { vertices } => e.t(shape.clone(), mg("pointCount"), integer(*vertices)),
        RunResult::Segmentation(regions) => {
            let area_unit = area_unit(r.unit);
            for g in regions {
                let node = nn(format!("{}/region/{}", r.iri, g.id));
                e.t(shape.clone(), mg("hasRegion"), node.clone());
                e.a(node.clone(), mg("RecognisedRegion"));
                e.t(node.clone(), prov("wasGeneratedBy"), nn(&r.iri));
                e.t(node.clone(), mg("regionIndex"), integer(g.id));
                if let Some(t) = g.surface_type {
                    e.t(node.clone(), mg("surfaceTypeCode"), typed(t.to_string(), crate::graph_emitter::XSD_INTEGER));
                }
                e.t(node.clone(), mg("primitiveKind"), string(&g.primitive));
                e.t(node.clone(), mg("faceCount"), integer(g.faces));
                if let Some(u) = area_unit {
                    let q = e.qv(g.area, u);
                    e.t(node.clone(), mg("regionArea"), q);
                }
                if let Some(x) = g.rms {
                    let q = e.qv(x, r.unit);
                    e.t(node.clone(), mg("rmsResidual"), q);
                }
                if let Some(x) = g.form_deviation {
                    let q = e.qv(x, r.unit);
                    e.t(node.clone(), mg("formDeviation"), q);
                }
                if let Some(m) = &g.matches {
                    e.t(node, mg("matchesNominal"), string(m));
                }
            }
        }
    }
    e.into_document(format!("analysis run {}", r.iri))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(name: &str, known: Option<&str>) -> RunFile {
        RunFile { file: name.into(), sha256: crate::store::sha256_hex(name.as_bytes()), entity: known.map(str::to_owned), class: None, execution: known.map(|_| "https://example.org/execution/1".to_owned()) }
    }

    fn run() -> GeometryRun {
        let inputs = vec![file("scene.ply", Some("https://example.org/raw/scene")), file("model.ply", None)];
        let mut m = [[0.0; 4]; 4];
        for (i, row) in m.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        m[0][3] = -12.5;
        GeometryRun {
            iri: "https://w3id.org/metrograph/analysis/20261225T010000Z-0123456789ab".into(),
            label: "geom register scene.ply onto model.ply".into(),
            algorithm: "algorithm-point-to-plane-registration",
            started: "2026-12-25T01:00:00Z".into(),
            ended: "2026-12-25T01:00:02Z".into(),
            parameters: vec![("fine".into(), ParamValue::Text("point-to-plane".into())), ("lambda".into(), ParamValue::Number(0.8)), ("symmetric".into(), ParamValue::Bool(false))],
            inputs,
            unit: "MilliM",
            result: RunResult::Registered(vec![RegisteredTransform {
                input: 0,
                source_frame: "scene.ply".into(),
                target_frame: "model.ply".into(),
                matrix: m,
                rmse: 0.01,
                overlap: 0.93,
                pairs: 1000,
                ambiguity: None,
                uncertainty: Some(PoseUncertainty { rotation_deg: 0.001, translation: 0.002, residual_sigma: 0.01 }),
            }]),
            output: None,
            software_build: Some("abc1234".into()),
        }
    }

    #[test]
    fn run_document_names_known_inputs_and_mints_unknown_ones() {
        let doc = run_document(&run());
        let text: Vec<String> = doc.quads.iter().map(|q| q.to_string()).collect();
        let has = |s: &str| text.iter().any(|t| t.contains(s));
        assert!(has("<http://www.w3.org/ns/prov#used> <https://example.org/raw/scene>"));
        let minted = format!("{FILE_BASE}{}", crate::store::sha256_hex(b"model.ply"));
        assert!(has(&format!("<{minted}> <https://w3id.org/metrograph#filePath> \"model.ply\"")));
        assert!(!has("<https://example.org/raw/scene> <https://w3id.org/metrograph#sha256>"), "a known input is not restated");
        assert!(has("<https://w3id.org/metrograph#inspectionOf> <https://example.org/execution/1>"));
        assert!(has("\"1 0 0 -12.5 0 1 0 0 0 0 1 0 0 0 0 1\""));
        assert!(has("<https://w3id.org/metrograph#rotationStandardUncertainty>"));
        // The same run gives the same document and hash.
        assert_eq!(run_document(&run()).sha256, doc.sha256);
    }

    #[test]
    fn parameters_from_json_flattens_objects_and_keeps_types() {
        let v = serde_json::json!({ "fine": "cfr", "lambda": 0.5, "trials": 3, "nested": { "on": true, "none": null }, "axis": [0, 0, 1] });
        let mut out = Vec::new();
        parameters_from_json("", &v, &mut out);
        out.sort_by(|a, b| a.0.cmp(&b.0));
        assert_eq!(
            out,
            vec![
                ("axis".into(), ParamValue::Text("[0,0,1]".into())),
                ("fine".into(), ParamValue::Text("cfr".into())),
                ("lambda".into(), ParamValue::Number(0.5)),
                ("nested.on".into(), ParamValue::Bool(true)),
                ("trials".into(), ParamValue::Integer(3)),
            ]
        );
    }

    #[test]
    fn new_iris_differ_between_runs() {
        let inputs = vec![file("a.ply", None)];
        let a = GeometryRun::new_iri("geom register", "2026-12-25T01:00:00Z", &inputs);
        let b = GeometryRun::new_iri("geom register", "2026-12-25T01:00:00Z", &inputs);
        assert!(a.starts_with(&format!("{ANALYSIS_BASE}20261225T010000Z-")));
        assert_ne!(a, b);
    }
}
