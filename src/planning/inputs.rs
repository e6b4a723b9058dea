//! What planning reads from the store: the answers of the library queries
//! that evaluate the knowledge (requirements, checks, fired rules, point
//! counts), the features' nominal geometry and the sensors' parameters.
//! Everything is converted to typed rows here, so the rest of the module
//! never sees RDF terms.

use std::collections::{BTreeMap, HashMap, HashSet};

use super::{PlanError, SensorKind};
use crate::query;
use crate::store::{QueryOutcome, Store};
use crate::vocab;

pub(super) use crate::query::rows::{boolean, iri, num, text, Row};

fn to_rows(outcome: QueryOutcome, what: &str) -> Result<Vec<Row>, PlanError> {
    query::rows::solution_rows(outcome).ok_or_else(|| PlanError::Input(format!("{what} is not a SELECT query")))
}

/// Runs a SELECT text (planning's own reads of plan graphs and the catalogue).
pub(super) fn select(store: &Store, q: &str) -> Result<Vec<Row>, PlanError> {
    to_rows(store.query(q)?, "a planning query")
}

fn run(store: &Store, name: &str, params: &[(String, String)]) -> Result<Vec<Row>, PlanError> {
    let bound = query::bind_library(name, params)?;
    let timing = crate::util::Timing::new("query");
    let rows = to_rows(store.query_bound(bound)?, name)?;
    timing.mark(&format!("{name}: {} rows", rows.len()));
    Ok(rows)
}

/// The query parameters for a workpiece and an optional rule set.
pub fn params(workpiece: &str, ruleset: Option<&str>) -> Vec<(String, String)> {
    let mut p = vec![("workpiece".to_owned(), workpiece.to_owned())];
    if let Some(r) = ruleset {
        p.push(("ruleset".to_owned(), r.to_owned()));
    }
    p
}

/// One toleranced characteristic and its requirement.
#[derive(Debug, Clone)]
pub struct Requirement {
    pub feature: String,
    pub characteristic: String,
    pub label: String,
    /// Local name of its class (e.g. `DiameterDimension`).
    pub class: String,
    pub tolerance_mm: Option<f64>,
    pub rule_set: String,
    pub decision_rule: Option<String>,
    pub ratio: Option<f64>,
    pub target_mm: Option<f64>,
    pub problem: Option<String>,
}

pub fn requirements(store: &Store, p: &[(String, String)]) -> Result<Vec<Requirement>, PlanError> {
    let mut out: Vec<Requirement> = Vec::new();
    let mut seen: HashSet<String> = HashSet::new();
    for r in run(store, "select_measurement_requirements", p)? {
        let (Some(feature), Some(characteristic)) = (iri(&r, "feature"), iri(&r, "characteristic")) else { continue };
        let class = iri(&r, "characteristicClass").unwrap_or_default();
        // A characteristic typed with a class and its super-class gives two rows: keep the first (ordered by IRI).
        if !seen.insert(characteristic.clone()) {
            continue;
        }
        out.push(Requirement {
            label: text(&r, "characteristicLabel").unwrap_or_else(|| local(&characteristic).to_owned()),
            class: local(&class).to_owned(),
            tolerance_mm: num(&r, "toleranceMm"),
            rule_set: iri(&r, "ruleSet").unwrap_or_default(),
            decision_rule: iri(&r, "decisionRule"),
            ratio: num(&r, "ratio"),
            target_mm: num(&r, "targetUncertaintyMm"),
            problem: text(&r, "problem"),
            feature,
            characteristic,
        });
    }
    Ok(out)
}

/// Accuracy, scale and surface checks of one sensor for one characteristic.
#[derive(Debug, Clone)]
pub struct SensorCheck {
    pub sensor_error_mm: Option<f64>,
    pub accuracy: (bool, String),
    pub scale: (bool, String),
    pub surface: (bool, String),
}

/// Keyed by (characteristic, sensor).
pub fn sensor_checks(store: &Store, p: &[(String, String)]) -> Result<HashMap<(String, String), SensorCheck>, PlanError> {
    let mut out = HashMap::new();
    for r in run(store, "select_sensor_checks", p)? {
        let (Some(c), Some(s)) = (iri(&r, "characteristic"), iri(&r, "sensor")) else { continue };
        out.insert(
            (c, s),
            SensorCheck {
                sensor_error_mm: num(&r, "sensorErrorMm"),
                accuracy: (boolean(&r, "accuracyPasses").unwrap_or(false), text(&r, "accuracyNote").unwrap_or_default()),
                scale: (boolean(&r, "scalePasses").unwrap_or(false), text(&r, "scaleNote").unwrap_or_default()),
                surface: (boolean(&r, "surfacePasses").unwrap_or(false), text(&r, "surfaceNote").unwrap_or_default()),
            },
        );
    }
    Ok(out)
}

/// What a firing rule says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Effect {
    Must,
    MustNot,
    May,
}

/// A selection rule that fired (or could not be evaluated) for a (feature, sensor).
#[derive(Debug, Clone)]
pub struct FiredRule {
    pub rule: String,
    pub label: String,
    pub effect: Effect,
    pub desirability: Option<f64>,
    pub configuration: Option<String>,
    pub guides: Option<String>,
    pub undetermined: bool,
    pub comparisons: String,
}

/// Keyed by (feature, sensor).
pub fn fired_rules(store: &Store, p: &[(String, String)]) -> Result<HashMap<(String, String), Vec<FiredRule>>, PlanError> {
    let mut out: HashMap<(String, String), Vec<FiredRule>> = HashMap::new();
    for r in run(store, "select_fired_selection_rules", p)? {
        let (Some(f), Some(s), Some(rule)) = (iri(&r, "feature"), iri(&r, "sensor"), iri(&r, "rule")) else { continue };
        let effect = match iri(&r, "effect").as_deref().map(local) {
            Some("Must") => Effect::Must,
            Some("MustNot") => Effect::MustNot,
            Some("May") => Effect::May,
            other => return Err(PlanError::Input(format!("rule <{rule}> has an unknown effect {other:?}"))),
        };
        out.entry((f, s)).or_default().push(FiredRule {
            label: text(&r, "ruleLabel").unwrap_or_else(|| local(&rule).to_owned()),
            effect,
            desirability: num(&r, "desirability"),
            configuration: iri(&r, "configuration").map(|c| local(&c).to_owned()),
            guides: iri(&r, "guides"),
            undetermined: text(&r, "status").as_deref() == Some("undetermined"),
            comparisons: text(&r, "comparisons").unwrap_or_default(),
            rule,
        });
    }
    Ok(out)
}

/// Recommended and minimum touch points per feature (the largest of the rules that apply).
pub fn point_counts(store: &Store, p: &[(String, String)]) -> Result<HashMap<String, (usize, usize, String)>, PlanError> {
    let mut out: HashMap<String, (usize, usize, String)> = HashMap::new();
    for r in run(store, "select_touch_point_counts", p)? {
        let Some(f) = iri(&r, "feature") else { continue };
        let (Some(min), Some(rec)) = (num(&r, "minimum"), num(&r, "recommended")) else { continue };
        let (min, rec) = (min.clamp(1.0, 1000.0) as usize, rec.clamp(1.0, 1000.0) as usize);
        let src = format!("{} rule ({}: {rec} points, minimum {min})", text(&r, "ruleLabel").unwrap_or_default(), text(&r, "source").unwrap_or_default());
        let e = out.entry(f).or_insert((0, 0, String::new()));
        if rec > e.0 {
            *e = (rec, min.max(e.1), src);
        }
    }
    Ok(out)
}

/// A feature's nominal geometry (workpiece frame, mm).
#[derive(Debug, Clone, Default)]
pub struct FeatureGeom {
    pub iri: String,
    pub label: String,
    /// Local names of its classes.
    pub classes: Vec<String>,
    pub internal: bool,
    pub point: Option<[f64; 3]>,
    pub normal: Option<[f64; 3]>,
    pub diameter_mm: Option<f64>,
    pub length_mm: Option<f64>,
    pub area_mm2: Option<f64>,
    pub faces: Vec<i64>,
    pub conditions: Vec<String>,
    pub members: Vec<String>,
}

impl FeatureGeom {
    pub fn is(&self, class: &str) -> bool {
        self.classes.iter().any(|c| c == class)
    }
    /// The DMIS/fit geometry type it is measured as.
    pub fn geometry(&self) -> &'static str {
        let c = |k: &str| self.is(k);
        if c("PlaneFeature") {
            "plane"
        } else if c("CylinderFeature") || c("Hole") || c("Bore") || c("Boss") {
            "cylinder"
        } else if c("ConeFeature") || c("Chamfer") {
            "cone"
        } else if c("SphereFeature") {
            "sphere"
        } else if c("TorusFeature") {
            "torus"
        } else if c("FeaturePattern") {
            "pattern"
        } else {
            "surface"
        }
    }
}

pub fn features(store: &Store, workpiece: &str) -> Result<BTreeMap<String, FeatureGeom>, PlanError> {
    let mut out = BTreeMap::new();
    for r in run(store, "select_feature_nominal_geometry", &[("workpiece".into(), workpiece.into())])? {
        let Some(f) = iri(&r, "feature") else { continue };
        let v3 = |a: &str, b: &str, c: &str| Some([num(&r, a)?, num(&r, b)?, num(&r, c)?]);
        let words = |k: &str| text(&r, k).map(|s| s.split_whitespace().map(str::to_owned).collect::<Vec<_>>()).unwrap_or_default();
        out.insert(
            f.clone(),
            FeatureGeom {
                label: text(&r, "label").unwrap_or_else(|| local(&f).to_owned()),
                classes: words("classes").iter().map(|c| local(c).to_owned()).collect(),
                internal: boolean(&r, "internal").unwrap_or(false),
                point: v3("px", "py", "pz"),
                normal: v3("nx", "ny", "nz"),
                diameter_mm: num(&r, "diameterMm"),
                length_mm: num(&r, "lengthMm"),
                area_mm2: num(&r, "areaMm2"),
                faces: words("faces").iter().filter_map(|s| s.parse().ok()).collect(),
                conditions: words("conditions").iter().map(|c| local(c).to_owned()).collect(),
                members: words("members"),
                iri: f,
            },
        );
    }
    Ok(out)
}

/// A sensor of the catalogue and its numeric parameters in SI units.
#[derive(Debug, Clone)]
pub struct SensorInfo {
    pub iri: String,
    pub label: String,
    pub kind: Option<SensorKind>,
    /// Capability local name → value in SI (m, s, Hz, rad).
    pub params: BTreeMap<String, f64>,
}

impl SensorInfo {
    /// A length parameter in mm.
    pub fn mm(&self, name: &str) -> Option<f64> {
        self.params.get(name).map(|v| v * 1000.0)
    }
    pub fn si(&self, name: &str) -> Option<f64> {
        self.params.get(name).copied()
    }
}

pub fn sensors(store: &Store) -> Result<BTreeMap<String, SensorInfo>, PlanError> {
    let q = format!(
        "PREFIX mg: <{mg}> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> PREFIX qudt: <{qudt}>
         SELECT ?sensor ?label ?kind ?p ?v WHERE {{
           ?sensor a/rdfs:subClassOf* mg:Sensor .
           OPTIONAL {{ ?sensor rdfs:label ?label }}
           OPTIONAL {{ ?sensor a/rdfs:subClassOf* ?kind VALUES ?kind {{ mg:LaserLineScanner mg:TouchTriggerProbe mg:ChromaticConfocalSensor }} }}
           OPTIONAL {{ ?sensor ?p ?q . ?p rdfs:subPropertyOf mg:capability . ?q qudt:numericValue ?n ; qudt:unit/qudt:conversionMultiplier ?m . BIND(?n * ?m AS ?v) }}
         }}",
        mg = vocab::MG,
        qudt = vocab::QUDT
    );
    let mut out: BTreeMap<String, SensorInfo> = BTreeMap::new();
    for r in select(store, &q)? {
        let Some(s) = iri(&r, "sensor") else { continue };
        let e = out.entry(s.clone()).or_insert_with(|| SensorInfo { label: local(&s).to_owned(), iri: s.clone(), kind: None, params: BTreeMap::new() });
        if let Some(l) = text(&r, "label") {
            e.label = l;
        }
        if let Some(k) = iri(&r, "kind") {
            e.kind = match local(&k) {
                "LaserLineScanner" => Some(SensorKind::Laser),
                "TouchTriggerProbe" => Some(SensorKind::Probe),
                "ChromaticConfocalSensor" => Some(SensorKind::Confocal),
                _ => e.kind,
            };
        }
        if let (Some(p), Some(v)) = (iri(&r, "p"), num(&r, "v")) {
            e.params.insert(local(&p).to_owned(), v);
        }
    }
    Ok(out)
}

/// The local name of an IRI (after the last `#` or `/`).
pub fn local(iri: &str) -> &str {
    iri.rsplit(['#', '/']).next().unwrap_or(iri)
}
