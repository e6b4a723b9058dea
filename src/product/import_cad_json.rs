//! Derives a product model (Turtle) from a CAD export's feature and face
//! lists (`<part>.features.json`, `<part>.faces.json`) plus a small
//! hand-written overlay (`part.json`: administrative data, material,
//! surface conditions), the way `examples/pump-cover/product.ttl` is made.
//!
//! Everything the JSON does not say is an error, not a guess: an unknown
//! tolerance type, a face id that is not in the face list, a unit we have
//! no QUDT term for.

use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;

use serde::Deserialize;

use crate::turtle_text::{esc, num, slug, TurtleWriter};

/// `<part>.features.json`.
#[derive(Debug, Deserialize)]
pub struct FeatureList {
    pub part: String,
    pub units: String,
    #[serde(default)]
    pub step_file: Option<String>,
    pub features: Vec<FeatureEntry>,
}

#[derive(Debug, Deserialize)]
pub struct FeatureEntry {
    pub name: String,
    pub kind: String,
    #[serde(default)]
    pub datum: Option<String>,
    #[serde(default)]
    pub face_ids: Vec<usize>,
    #[serde(default)]
    pub members: Vec<String>,
    #[serde(default)]
    pub nominal: BTreeMap<String, serde_json::Value>,
    #[serde(default)]
    pub tolerances: Vec<ToleranceEntry>,
}

#[derive(Debug, Deserialize)]
pub struct ToleranceEntry {
    #[serde(rename = "type")]
    pub kind: String,
    #[serde(default)]
    pub value: Option<f64>,
    #[serde(default)]
    pub upper: Option<f64>,
    #[serde(default)]
    pub lower: Option<f64>,
    #[serde(default)]
    pub datums: Vec<String>,
    #[serde(default)]
    pub zone: Option<String>,
    #[serde(default)]
    pub note: Option<String>,
}

/// `<part>.faces.json` (only what the product model uses).
#[derive(Debug, Deserialize)]
pub struct FaceList {
    pub faces: Vec<FaceEntry>,
    #[serde(default)]
    pub edges: Vec<EdgeEntry>,
}

#[derive(Debug, Deserialize)]
pub struct FaceEntry {
    pub id: usize,
    #[serde(rename = "type")]
    pub kind: String,
    pub area: f64,
    #[serde(default)]
    pub neighbours: Vec<usize>,
    #[serde(default)]
    pub convex: Option<bool>,
    #[serde(default)]
    pub center: Option<[f64; 3]>,
    #[serde(default)]
    pub axis_direction: Option<[f64; 3]>,
    #[serde(default)]
    pub major_radius: Option<f64>,
    #[serde(default)]
    pub minor_radius: Option<f64>,
    #[serde(default)]
    pub apex: Option<[f64; 3]>,
    #[serde(default)]
    pub semi_angle_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
pub struct EdgeEntry {
    pub id: usize,
    pub faces: Vec<usize>,
    #[serde(default)]
    pub continuity: Option<String>,
}

/// `part.json`: what the CAD export does not carry.
#[derive(Debug, Deserialize)]
pub struct Overlay {
    /// The workpiece IRI; features etc. are minted under `IRI/`.
    pub iri: String,
    pub identifier: String,
    pub title: String,
    pub version: String,
    pub material: Option<MaterialEntry>,
    /// Surface conditions (`machined`, `rough`, `reflective`, `soft`) of
    /// features not listed in `surface_conditions`.
    #[serde(default)]
    pub default_surface_conditions: Vec<String>,
    #[serde(default)]
    pub surface_conditions: BTreeMap<String, Vec<String>>,
    /// Class overrides (a local name of mg:), by feature name.
    #[serde(default)]
    pub classes: BTreeMap<String, Vec<String>>,
}

#[derive(Debug, Deserialize)]
pub struct MaterialEntry {
    pub id: String,
    pub label: String,
}

/// The CAD file the features came from, pinned by hash.
#[derive(Debug, Clone)]
pub struct CadReference {
    pub file_name: String,
    pub sha256: String,
    pub format: String,
}

fn unit_term(units: &str) -> Result<&'static str, String> {
    match units {
        "mm" => Ok("unit:MilliM"),
        "m" => Ok("unit:M"),
        "um" | "µm" => Ok("unit:MicroM"),
        other => Err(format!("units `{other}` has no QUDT term here (mm, m, um)")),
    }
}

fn condition_term(c: &str) -> Result<&'static str, String> {
    match c {
        "machined" => Ok("mg:Machined"),
        "rough" => Ok("mg:Rough"),
        "reflective" => Ok("mg:Reflective"),
        "soft" => Ok("mg:Soft"),
        other => Err(format!("surface condition `{other}` is not machined, rough, reflective or soft")),
    }
}

/// ISO 1101 and dimension kinds of features.json, to ontology classes.
fn characteristic_class(kind: &str) -> Result<(&'static str, bool), String> {
    // (class, is a dimension with nominal value and limit deviations)
    Ok(match kind {
        "diameter" => ("mg:DiameterDimension", true),
        "radius" => ("mg:RadiusDimension", true),
        "size" => ("mg:SizeDimension", true),
        "distance" => ("mg:DistanceDimension", true),
        "angle" => ("mg:AngleDimension", true),
        "flatness" => ("mg:Flatness", false),
        "straightness" => ("mg:Straightness", false),
        "roundness" | "circularity" => ("mg:Roundness", false),
        "cylindricity" => ("mg:Cylindricity", false),
        "profile_of_surface" => ("mg:ProfileOfSurface", false),
        "profile_of_line" => ("mg:ProfileOfLine", false),
        "parallelism" => ("mg:Parallelism", false),
        "perpendicularity" => ("mg:Perpendicularity", false),
        "angularity" => ("mg:Angularity", false),
        "position" => ("mg:Position", false),
        "concentricity" => ("mg:Concentricity", false),
        "coaxiality" => ("mg:Coaxiality", false),
        "symmetry" => ("mg:Symmetry", false),
        "circular_runout" | "runout" => ("mg:CircularRunout", false),
        "total_runout" => ("mg:TotalRunout", false),
        other => return Err(format!("tolerance type `{other}` is not an ISO 1101 characteristic or dimension kind metrograph knows")),
    })
}

fn vec3(v: &serde_json::Value, what: &str) -> Result<[f64; 3], String> {
    let arr = v.as_array().filter(|a| a.len() == 3).ok_or_else(|| format!("{what} is not a 3-vector"))?;
    let mut out = [0.0; 3];
    for (i, x) in arr.iter().enumerate() {
        out[i] = x.as_f64().filter(|f| f.is_finite()).ok_or_else(|| format!("{what} has a non-finite component"))?;
    }
    Ok(out)
}

fn scalar(v: &serde_json::Value, what: &str) -> Result<f64, String> {
    v.as_f64().filter(|f| f.is_finite()).ok_or_else(|| format!("{what} is not a finite number"))
}

/// Builds the Turtle product model. `source` names the feature file for
/// `dcterms:source`.
pub fn product_model_turtle(features: &FeatureList, faces: &FaceList, overlay: &Overlay, cad: Option<&CadReference>, source: &str) -> Result<String, String> {
    let unit = unit_term(&features.units)?;
    let base = overlay.iri.trim_end_matches('/');
    let wp = format!("<{base}>");
    let feature_iri = |name: &str| format!("<{base}/feature/{}>", slug(name));
    let face_iri = |id: usize| format!("<{base}/face/{id}>");
    let face_by_id: BTreeMap<usize, &FaceEntry> = faces.faces.iter().map(|f| (f.id, f)).collect();
    let names: BTreeSet<&str> = features.features.iter().map(|f| f.name.as_str()).collect();
    for name in overlay.surface_conditions.keys().chain(overlay.classes.keys()) {
        if !names.contains(name.as_str()) {
            return Err(format!("part.json names feature `{name}`, which the feature list does not have"));
        }
    }

    let mut w = TurtleWriter::new();
    w.prefixes(&[
        ("mg", "https://w3id.org/metrograph#"),
        ("rdfs", "http://www.w3.org/2000/01/rdf-schema#"),
        ("xsd", "http://www.w3.org/2001/XMLSchema#"),
        ("dcterms", "http://purl.org/dc/terms/"),
        ("qudt", "http://qudt.org/schema/qudt/"),
        ("unit", "http://qudt.org/vocab/unit/"),
    ]);
    w.comment(&format!("Product model of {} derived by `metrograph product import` from {source}. Do not edit: regenerate.", features.part));

    // Workpiece and administrative data.
    let mut s = format!(
        "{wp} a mg:Workpiece ;\n    dcterms:identifier \"{}\" ;\n    dcterms:title \"{}\"@en ;\n    mg:version \"{}\" ;\n    dcterms:source \"{}\" ;\n    mg:unitOfLength {unit}",
        esc(&overlay.identifier),
        esc(&overlay.title),
        esc(&overlay.version),
        esc(source)
    );
    if let Some(m) = &overlay.material {
        let _ = write!(s, " ;\n    mg:material <{base}/material/{}>", slug(&m.id));
    }
    if cad.is_some() {
        let _ = write!(s, " ;\n    mg:cadModel <{base}/cad>");
    }
    for f in &features.features {
        let _ = write!(s, " ;\n    mg:hasFeature {}", feature_iri(&f.name));
    }
    s.push_str(" .\n");
    w.block(&s);
    if let Some(m) = &overlay.material {
        w.block(&format!("<{base}/material/{}> a mg:Material ;\n    rdfs:label \"{}\"@en .\n", slug(&m.id), esc(&m.label)));
    }
    if let Some(c) = cad {
        w.block(&format!("<{base}/cad> a mg:CadModel ;\n    rdfs:label \"{}\" ;\n    mg:filePath \"{}\" ;\n    dcterms:format \"{}\" ;\n    mg:sha256 \"{}\" .\n", esc(&c.file_name), esc(&c.file_name), esc(&c.format), c.sha256));
    }

    // Datums.
    let mut datum_of: BTreeMap<String, String> = BTreeMap::new();
    for f in &features.features {
        if let Some(label) = &f.datum {
            let iri = format!("<{base}/datum/{}>", slug(label));
            if datum_of.insert(label.clone(), iri.clone()).is_some() {
                return Err(format!("datum {label} is defined twice"));
            }
            w.block(&format!("{iri} a mg:Datum ;\n    rdfs:label \"datum {l}\"@en ;\n    mg:datumLabel \"{l}\" ;\n    mg:datumFeature {} .\n", feature_iri(&f.name), l = esc(label)));
        }
    }
    if !datum_of.is_empty() {
        let mut s = wp.clone();
        for (i, d) in datum_of.values().enumerate() {
            let _ = write!(s, "{} mg:hasDatum {d}", if i == 0 { "" } else { " ;\n   " });
        }
        s.push_str(" .\n");
        w.block(&s);
    }

    // Features.
    let qv = |v: f64, u: &str| format!("[ a qudt:QuantityValue ; qudt:numericValue {} ; qudt:unit {u} ]", num(v));
    let point = |p: [f64; 3]| format!("[ a mg:CartesianPoint ; mg:x {} ; mg:y {} ; mg:z {} ; qudt:unit {unit} ]", num(p[0]), num(p[1]), num(p[2]));
    let dir = |d: [f64; 3]| {
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        format!("[ a mg:Direction ; mg:x {} ; mg:y {} ; mg:z {} ]", num(d[0] / n), num(d[1] / n), num(d[2] / n))
    };
    let mut characteristics: Vec<String> = Vec::new();
    for f in &features.features {
        let ctx = |m: String| format!("feature `{}`: {m}", f.name);
        let mut face_entries = Vec::new();
        for id in &f.face_ids {
            face_entries.push(*face_by_id.get(id).ok_or_else(|| ctx(format!("face id {id} is not in the face list")))?);
        }
        let internal = face_entries.first().and_then(|fe| fe.convex).map(|c| !c);
        let mut classes: Vec<String> = match overlay.classes.get(&f.name) {
            Some(c) => c.iter().map(|c| format!("mg:{c}")).collect(),
            None => match f.kind.as_str() {
                "plane" => vec!["mg:PlaneFeature".into()],
                "cylinder" => match internal {
                    Some(true) => vec!["mg:Hole".into()],
                    Some(false) => vec!["mg:Boss".into()],
                    None => vec!["mg:CylinderFeature".into()],
                },
                "cone" => vec!["mg:ConeFeature".into()],
                "sphere" => vec!["mg:SphereFeature".into()],
                "torus" => vec!["mg:TorusFeature".into(), "mg:Fillet".into()],
                "plane_set" => vec!["mg:Chamfer".into()],
                "pattern" => vec!["mg:FeaturePattern".into()],
                "freeform" | "bspline" => vec!["mg:FreeFormSurface".into()],
                other => return Err(ctx(format!("kind `{other}` is not a feature kind metrograph knows"))),
            },
        };
        classes.dedup();
        let mut s = format!("{} a {} ;\n    rdfs:label \"{}\"", feature_iri(&f.name), classes.join(" , "), esc(&f.name.replace('_', " ")));
        if let Some(i) = internal {
            if f.kind != "plane" && f.kind != "plane_set" {
                let _ = write!(s, " ;\n    mg:isInternal {i}");
            }
        }
        let nominal = |key: &str| f.nominal.get(key);
        match f.kind.as_str() {
            "plane" => {
                let p = vec3(nominal("point").ok_or_else(|| ctx("plane needs nominal.point".into()))?, "point").map_err(ctx)?;
                let n = vec3(nominal("normal").ok_or_else(|| ctx("plane needs nominal.normal".into()))?, "normal").map_err(ctx)?;
                let _ = write!(s, " ;\n    mg:nominalPoint {} ;\n    mg:nominalNormal {}", point(p), dir(n));
            }
            "cylinder" => {
                let p = vec3(nominal("axis_point").ok_or_else(|| ctx("cylinder needs nominal.axis_point".into()))?, "axis_point").map_err(ctx)?;
                let d = vec3(nominal("axis_direction").ok_or_else(|| ctx("cylinder needs nominal.axis_direction".into()))?, "axis_direction").map_err(ctx)?;
                let _ = write!(s, " ;\n    mg:axisPoint {} ;\n    mg:axisDirection {}", point(p), dir(d));
                if let Some(v) = nominal("diameter") {
                    let _ = write!(s, " ;\n    mg:nominalDiameter {}", qv(scalar(v, "diameter").map_err(ctx)?, unit));
                }
                if let Some(v) = nominal("radius") {
                    let _ = write!(s, " ;\n    mg:nominalRadius {}", qv(scalar(v, "radius").map_err(ctx)?, unit));
                }
                if let Some(v) = nominal("length") {
                    let _ = write!(s, " ;\n    mg:nominalLength {}", qv(scalar(v, "length").map_err(ctx)?, unit));
                }
            }
            "torus" => {
                let fe = face_entries.first().ok_or_else(|| ctx("torus needs a face".into()))?;
                if let (Some(c), Some(a), Some(big), Some(small)) = (fe.center, fe.axis_direction, fe.major_radius, fe.minor_radius) {
                    let _ = write!(s, " ;\n    mg:center {} ;\n    mg:axisDirection {} ;\n    mg:majorRadius {} ;\n    mg:minorRadius {}", point(c), dir(a), qv(big, unit), qv(small, unit));
                }
                if let Some(v) = nominal("radius") {
                    let _ = write!(s, " ;\n    mg:nominalRadius {}", qv(scalar(v, "radius").map_err(ctx)?, unit));
                }
            }
            "plane_set" => {
                if let Some(v) = nominal("size") {
                    let _ = write!(s, " ;\n    mg:nominalSize {}", qv(scalar(v, "size").map_err(ctx)?, unit));
                }
                if let Some(v) = nominal("angle_deg") {
                    let _ = write!(s, " ;\n    mg:halfAngle {}", qv(scalar(v, "angle_deg").map_err(ctx)?, "unit:DEG"));
                }
            }
            "pattern" => {
                for m in &f.members {
                    if !names.contains(m.as_str()) {
                        return Err(ctx(format!("pattern member `{m}` is not a feature")));
                    }
                    let _ = write!(s, " ;\n    mg:patternMember {}", feature_iri(m));
                }
            }
            _ => {}
        }
        if !face_entries.is_empty() {
            let area: f64 = face_entries.iter().map(|fe| fe.area).sum();
            let _ = write!(s, " ;\n    mg:nominalArea {}", qv(area, if unit == "unit:MilliM" { "unit:MilliM2" } else { "unit:M2" }));
            for fe in &face_entries {
                let _ = write!(s, " ;\n    mg:hasFace {}", face_iri(fe.id));
            }
        }
        let conditions = overlay.surface_conditions.get(&f.name).unwrap_or(&overlay.default_surface_conditions);
        if f.kind != "pattern" {
            for c in conditions {
                let _ = write!(s, " ;\n    mg:surfaceCondition {}", condition_term(c).map_err(ctx)?);
            }
        }
        s.push_str(" .\n");
        w.block(&s);

        // Characteristics.
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        for t in &f.tolerances {
            let (class, is_dimension) = characteristic_class(&t.kind).map_err(ctx)?;
            let n = seen.entry(t.kind.clone()).or_insert(0);
            *n += 1;
            let local = if *n == 1 { format!("{}-{}", slug(&f.name), slug(&t.kind)) } else { format!("{}-{}-{n}", slug(&f.name), slug(&t.kind)) };
            let iri = format!("<{base}/characteristic/{local}>");
            characteristics.push(iri.clone());
            let angle = t.kind == "angle";
            let u = if angle { "unit:DEG" } else { unit };
            let mut c = format!("{iri} a {class} ;\n    rdfs:label \"{} {}\"@en ;\n    mg:appliesTo {}", esc(&f.name.replace('_', " ")), esc(&t.kind.replace('_', " ")), feature_iri(&f.name));
            if is_dimension {
                let nominal_value = match (t.value, t.kind.as_str()) {
                    (Some(v), _) => Some(v),
                    (None, "diameter") => nominal("diameter").and_then(|v| v.as_f64()).or_else(|| nominal("radius").and_then(|v| v.as_f64()).map(|r| 2.0 * r)),
                    (None, "radius") => nominal("radius").and_then(|v| v.as_f64()),
                    _ => None,
                };
                if let Some(v) = nominal_value {
                    let _ = write!(c, " ;\n    mg:nominalValue {}", qv(v, u));
                }
                match (t.upper, t.lower) {
                    (Some(up), Some(lo)) => {
                        let _ = write!(c, " ;\n    mg:upperDeviation {} ;\n    mg:lowerDeviation {}", qv(up, u), qv(lo, u));
                    }
                    _ => return Err(ctx(format!("{} needs both upper and lower deviations", t.kind))),
                }
            } else {
                let v = t.value.ok_or_else(|| ctx(format!("{} needs a value (the zone width)", t.kind)))?;
                let _ = write!(c, " ;\n    mg:toleranceValue {}", qv(v, u));
                if t.zone.as_deref() == Some("diametral") {
                    c.push_str(" ;\n    mg:diametralZone true");
                }
            }
            for (i, d) in t.datums.iter().enumerate() {
                let datum = datum_of.get(d).ok_or_else(|| ctx(format!("{} references datum {d}, which no feature defines", t.kind)))?;
                let prop = ["mg:primaryDatum", "mg:secondaryDatum", "mg:tertiaryDatum"].get(i).ok_or_else(|| ctx("more than three datums".into()))?;
                let _ = write!(c, " ;\n    {prop} {datum}");
            }
            if let Some(note) = &t.note {
                let _ = write!(c, " ;\n    rdfs:comment \"{}\"@en", esc(note));
            }
            c.push_str(" .\n");
            w.block(&c);
        }
    }
    if !characteristics.is_empty() {
        let mut s = wp.clone();
        for (i, c) in characteristics.iter().enumerate() {
            let _ = write!(s, "{} mg:hasCharacteristic {c}", if i == 0 { "" } else { " ;\n   " });
        }
        s.push_str(" .\n");
        w.block(&s);
    }

    // Topology: faces and their adjacency, edges with continuity.
    for fe in &faces.faces {
        let kind = match fe.kind.as_str() {
            "plane" => "mg:PlaneSurface",
            "cylinder" => "mg:CylinderSurface",
            "cone" => "mg:ConeSurface",
            "sphere" => "mg:SphereSurface",
            "torus" => "mg:TorusSurface",
            _ => "mg:FreeFormSurfaceKind",
        };
        let mut s = format!("{} a mg:Face ;\n    mg:brepFaceId {} ;\n    mg:surfaceType {kind} ;\n    mg:faceOf {wp}", face_iri(fe.id), fe.id);
        for n in &fe.neighbours {
            if !face_by_id.contains_key(n) {
                return Err(format!("face {} lists neighbour {n}, which is not in the face list", fe.id));
            }
            let _ = write!(s, " ;\n    mg:adjoins {}", face_iri(*n));
        }
        s.push_str(" .\n");
        w.block(&s);
    }
    for e in &faces.edges {
        let continuity = match e.continuity.as_deref() {
            Some("C0") => "mg:C0",
            Some("G1") => "mg:G1",
            Some("G2") => "mg:G2",
            _ => continue, // seams of periodic surfaces are not real edges
        };
        let mut s = format!("<{base}/edge/{}> a mg:Edge ;\n    mg:continuity {continuity}", e.id);
        for f in &e.faces {
            if !face_by_id.contains_key(f) {
                return Err(format!("edge {} bounds face {f}, which is not in the face list", e.id));
            }
            let _ = write!(s, " ;\n    mg:bounds {}", face_iri(*f));
        }
        s.push_str(" .\n");
        w.block(&s);
    }
    Ok(w.finish())
}
