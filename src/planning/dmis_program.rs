//! An approved plan as a DMIS (ISO 22093, DMIS 5.x) part program: header,
//! units, sensor definitions and selection, feature nominals, datums,
//! tolerances, MEAS blocks with GOTO and PTMEAS, and OUTPUT.
//!
//! DMIS has no statement for a laser stripe pass or a confocal raster line
//! in the subset this program uses: those are written as documented
//! comments (`$$ MG-SCAN …`, `$$ MG-RASTER …`, `$$ MG-EVALUATE …`), one per
//! pass, never dropped. The statement forms are those
//! [`super::dmis_grammar`] accepts; docs/planning.md lists them.

use std::collections::BTreeMap;
use std::fmt::Write;

use super::inputs::{self, local, num as fl, select as rows, text as st, FeatureGeom, Row};
use super::lifecycle::{status, Status};
use super::lifecycle::{stored_probe_steps, stored_scan_steps};
use super::sequence::stylus_of;
use super::PlanError;
use crate::store::Store;
use crate::vocab;

/// A written program.
#[derive(Debug, Clone)]
pub struct Program {
    pub text: String,
    pub sha256: String,
    pub statements: usize,
    pub characteristics: usize,
}

/// A DMIS label: upper-case letters, digits and `_`, at most 64 characters.
pub fn label(iri: &str) -> String {
    let mut s: String = local(iri).chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect();
    s.truncate(64);
    if s.is_empty() || s.as_bytes()[0].is_ascii_digit() {
        s.insert(0, 'L');
    }
    s
}

fn n(v: f64) -> String {
    format!("{:.4}", if v == 0.0 { 0.0 } else { v })
}

struct Tol {
    class: String,
    feature: String,
    zone: Option<f64>,
    lo: Option<f64>,
    hi: Option<f64>,
    datums: Vec<String>,
    diametral: bool,
}

/// How a tolerance's values are written after its DMIS keyword.
#[derive(Clone, Copy)]
enum TolForm {
    /// lower, upper deviation
    Limits,
    /// zone width
    Zone,
    /// zone width, datums
    ZoneDatums,
    /// 2D|3D, zone width, datums
    Position,
}

/// The DMIS TOL/ keyword and form of a characteristic class (local name);
/// `None` for a class DMIS has no tolerance for (and for super-classes).
fn tol_kind(class: &str) -> Option<(&'static str, TolForm)> {
    use TolForm::*;
    Some(match class {
        "DiameterDimension" => ("DIAM", Limits),
        "RadiusDimension" => ("RAD", Limits),
        "DistanceDimension" => ("DISTB", Limits),
        "SizeDimension" => ("WIDTH", Limits),
        "AngleDimension" => ("ANGL", Limits),
        "Flatness" => ("FLAT", Zone),
        "Straightness" => ("STRGHT", Zone),
        "Roundness" => ("CIRLTY", Zone),
        "Cylindricity" => ("CYLCTY", Zone),
        "ProfileOfLine" => ("PROFL", Zone),
        "ProfileOfSurface" => ("PROFS", Zone),
        "Parallelism" => ("PARLEL", ZoneDatums),
        "Perpendicularity" => ("PERP", ZoneDatums),
        "Angularity" => ("ANGLB", ZoneDatums),
        "Position" => ("POS", Position),
        "Concentricity" | "Coaxiality" => ("COAXL", ZoneDatums),
        "Symmetry" => ("SYM", ZoneDatums),
        "CircularRunout" => ("CRNOUT", ZoneDatums),
        "TotalRunout" => ("TRNOUT", ZoneDatums),
        _ => return None,
    })
}

/// The DMIS TOL/ form of a characteristic; `None` when its values are missing.
fn tol_statement(t: &Tol) -> Option<String> {
    let (kw, form) = tol_kind(&t.class)?;
    let dat = t.datums.iter().map(|d| format!(",DAT({d})")).collect::<String>();
    Some(match form {
        TolForm::Limits => format!("TOL/{kw},{},{}", n(t.lo?), n(t.hi?)),
        TolForm::Zone => format!("TOL/{kw},{}", n(t.zone?)),
        TolForm::ZoneDatums => format!("TOL/{kw},{}{dat}", n(t.zone?)),
        TolForm::Position => format!("TOL/{kw},{},{}{dat}", if t.diametral { "3D" } else { "2D" }, n(t.zone?)),
    })
}

fn feat_statement(f: &FeatureGeom) -> String {
    let io = if f.internal { "INNER" } else { "OUTER" };
    let (p, d) = (f.point.unwrap_or([0.0; 3]), f.normal.unwrap_or([0.0, 0.0, 1.0]));
    let pd = format!("{},{},{},{},{},{}", n(p[0]), n(p[1]), n(p[2]), n(d[0]), n(d[1]), n(d[2]));
    match (f.geometry(), f.diameter_mm) {
        ("plane", _) if f.point.is_some() => format!("FEAT/PLANE,CART,{pd}"),
        ("cylinder", Some(dia)) => format!("FEAT/CYLNDR,{io},CART,{pd},{},{}", n(dia), n(f.length_mm.unwrap_or(0.0))),
        ("pattern", _) => format!("FEAT/PATERN,{}", f.members.iter().map(|m| format!("F({})", label(m))).collect::<Vec<_>>().join(",")),
        _ => "FEAT/GSURF".to_owned(),
    }
}

fn meas_type(f: &FeatureGeom) -> &'static str {
    match f.geometry() {
        "plane" => "PLANE",
        "cylinder" => "CYLNDR",
        _ => "GSURF",
    }
}

/// Exports an approved plan (the only status that may be executed).
pub fn export(store: &Store, plan: &str) -> Result<Program, PlanError> {
    let (s, workpiece) = status(store, plan)?;
    if s != Status::Approved {
        return Err(PlanError::Refused(format!("<{plan}> is {}: only an approved plan can be exported for execution", s.local_name().to_lowercase())));
    }
    let features = inputs::features(store, &workpiece)?;
    let sensors = inputs::sensors(store)?;
    let mg = vocab::MG;
    let q = format!(
        "PREFIX mg: <{mg}> PREFIX qudt: <{q}> PREFIX prov: <{prov}> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>
         SELECT ?i ?feature ?sensor ?c ?conf ?a ?b ?sx ?sy ?sz WHERE {{
           <{plan}> mg:hasStep ?step . ?step mg:stepIndex ?i ; mg:measuresFeature ?feature ; mg:usesSensor ?sensor ; mg:measuresCharacteristic ?c .
           OPTIONAL {{ ?step mg:sensorConfiguration ?conf }}
           OPTIONAL {{ ?step mg:headA ?a ; mg:headB ?b }}
           OPTIONAL {{ ?step mg:viewDirection [ mg:x ?sx ; mg:y ?sy ; mg:z ?sz ] }}
         }} ORDER BY ?i ?c",
        q = vocab::QUDT,
        prov = vocab::PROV
    );
    let step_rows = rows(store, &q)?;
    let probe_steps = stored_probe_steps(store, plan)?;
    let scan_steps = stored_scan_steps(store, plan)?;
    let approval = rows(
        store,
        &format!(
            "PREFIX mg: <{mg}> PREFIX prov: <{prov}> PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#> SELECT ?who ?t WHERE {{ ?a a mg:PlanApproval ; prov:used <{plan}> ; prov:wasAssociatedWith/rdfs:label ?who ; prov:endedAtTime ?t }}",
            prov = vocab::PROV
        ),
    )?;
    let tols = rows(store, &format!(
        "PREFIX mg: <{mg}> PREFIX qudt: <{q}>
         SELECT ?c ?class ?f ?w ?u ?l ?nom ?dz ?d1 ?d2 ?d3 WHERE {{
           <{workpiece}> mg:hasFeature ?f . ?c mg:appliesTo ?f ; a ?class .
           OPTIONAL {{ ?c mg:toleranceValue [ qudt:numericValue ?wv ; qudt:unit/qudt:conversionMultiplier ?wm ] BIND(?wv * ?wm * 1000 AS ?w) }}
           OPTIONAL {{ ?c mg:upperDeviation [ qudt:numericValue ?uv ; qudt:unit/qudt:conversionMultiplier ?um ] ; mg:lowerDeviation [ qudt:numericValue ?lv ; qudt:unit/qudt:conversionMultiplier ?lm ] BIND(?uv * ?um * 1000 AS ?u) BIND(?lv * ?lm * 1000 AS ?l) }}
           OPTIONAL {{ ?c mg:diametralZone ?dz }}
           OPTIONAL {{ ?c mg:primaryDatum/mg:datumLabel ?d1 }} OPTIONAL {{ ?c mg:secondaryDatum/mg:datumLabel ?d2 }} OPTIONAL {{ ?c mg:tertiaryDatum/mg:datumLabel ?d3 }}
         }} ORDER BY ?c", q = vocab::QUDT))?;
    let datums = rows(store, &format!("PREFIX mg: <{mg}> SELECT ?l ?f WHERE {{ <{workpiece}> mg:hasDatum ?d . ?d mg:datumLabel ?l ; mg:datumFeature ?f }} ORDER BY ?l"))?;

    let mut tol_of: BTreeMap<String, Tol> = BTreeMap::new();
    for r in &tols {
        let (Some(c), Some(class)) = (st(r, "c"), st(r, "class")) else { continue };
        let class = local(&class).to_owned();
        if tol_kind(&class).is_none() {
            continue; // a super-class row
        }
        tol_of
            .insert(c, Tol { class, feature: st(r, "f").unwrap_or_default(), zone: fl(r, "w"), lo: fl(r, "l"), hi: fl(r, "u"), datums: ["d1", "d2", "d3"].iter().filter_map(|k| st(r, k)).collect(), diametral: st(r, "dz").as_deref() == Some("true") });
    }

    let mut t = String::new();
    let plan_no = local(plan).to_owned();
    let _ = writeln!(t, "$$ DMIS program of metrograph plan <{plan}>");
    let _ = writeln!(t, "$$ workpiece <{workpiece}>");
    for a in &approval {
        let _ = writeln!(t, "$$ approved by {} at {}", st(a, "who").unwrap_or_default().replace('\n', " "), st(a, "t").unwrap_or_default());
    }
    let _ = writeln!(t, "$$ statements DMIS cannot express (laser passes, confocal lines) are MG- comments, one per pass");
    let _ = writeln!(t, "DMISMN/'metrograph plan {plan_no} of {}',05.3", label(&workpiece));
    t.push_str("UNITS/MM,ANGDEG\n");
    // Sensors used, in step order.
    let mut used: Vec<String> = Vec::new();
    for r in &step_rows {
        if let Some(s) = st(r, "sensor") {
            if !used.contains(&s) {
                used.push(s);
            }
        }
    }
    for s in &used {
        let info = &sensors[s];
        match info.kind {
            Some(super::SensorKind::Probe) => {
                let _ = writeln!(t, "S({})=SNSDEF/PROBE,INDEX,POL,0.0000,0.0000,0.0000,0.0000,1.0000,{},{}", label(s), n(info.mm("tipDiameter").unwrap_or(2.0)), n(info.mm("stylusReach").unwrap_or(20.0)));
            }
            _ => {
                let _ = writeln!(
                    t,
                    "$$ MG-SENSOR S({}) {} ({}): standoff {} mm; DMIS SNSDEF is not written for it",
                    label(s),
                    info.label,
                    format!("{:?}", info.kind.unwrap_or(super::SensorKind::Laser)).to_lowercase(),
                    n(info.mm("standoffDistance").unwrap_or(0.0))
                );
            }
        }
    }
    // Features measured, then patterns, then datums and tolerances.
    let mut feats: Vec<String> = Vec::new();
    for r in &step_rows {
        if let Some(f) = st(r, "feature") {
            if !feats.contains(&f) {
                feats.push(f);
            }
        }
    }
    let mut patterns: Vec<String> = Vec::new();
    for (c, tol) in &tol_of {
        let planned = step_rows.iter().any(|r| st(r, "c").as_deref() == Some(c.as_str()));
        if planned && !feats.contains(&tol.feature) && !patterns.contains(&tol.feature) {
            patterns.push(tol.feature.clone());
        }
    }
    for f in feats.iter().chain(patterns.iter()) {
        if let Some(g) = features.get(f) {
            let _ = writeln!(t, "F({})={}", label(f), feat_statement(g));
        }
    }
    for d in &datums {
        if let (Some(l), Some(f)) = (st(d, "l"), st(d, "f")) {
            if feats.contains(&f) {
                let _ = writeln!(t, "DATDEF/FA({}),DAT({l})", label(&f));
            }
        }
    }
    let mut planned_c: Vec<String> = Vec::new();
    for r in &step_rows {
        if let Some(c) = st(r, "c") {
            if !planned_c.contains(&c) && tol_of.contains_key(&c) {
                planned_c.push(c);
            }
        }
    }
    for c in &planned_c {
        if let Some(s) = tol_statement(&tol_of[c]) {
            let _ = writeln!(t, "T({})={s}", label(c));
        }
    }
    // Steps.
    let mut by_step: BTreeMap<usize, Vec<&Row>> = BTreeMap::new();
    for r in &step_rows {
        by_step.entry(fl(r, "i").unwrap_or(0.0) as usize).or_default().push(r);
    }
    let mut output_done: Vec<String> = Vec::new();
    let mut current_sensor = String::new();
    for (i, rs) in &by_step {
        let r = rs[0];
        let (f, s) = (st(r, "feature").unwrap_or_default(), st(r, "sensor").unwrap_or_default());
        let kind = sensors.get(&s).and_then(|x| x.kind);
        let conf = st(r, "conf").map(|c| local(&c).to_lowercase()).unwrap_or_default();
        let _ = writeln!(t, "$$ step {i}: {} with {} ({conf})", features.get(&f).map_or(local(&f), |g| g.label.as_str()), sensors.get(&s).map_or(local(&s), |x| x.label.as_str()));
        let chars: Vec<String> = rs.iter().filter_map(|r| st(r, "c")).filter(|c| tol_of.get(c).is_some_and(|t| t.feature == f)).collect();
        match kind {
            Some(super::SensorKind::Probe) => {
                if current_sensor != s {
                    let _ = writeln!(t, "SNSLCT/S({})", label(&s));
                    current_sensor = s.clone();
                }
                let stored = probe_steps.iter().find(|p| p.index == *i);
                let mine = stored.map_or(&[][..], |p| &p.points[..]);
                let Some(probe) = sensors.get(&s) else {
                    return Err(PlanError::Input(format!("step {i} uses <{s}>, which the catalogue does not describe")));
                };
                let tip = stylus_of(probe, None).tip_radius;
                // The step's stored approach: the least of its points', so
                // the controller never starts a touch further out than
                // validation checked.
                let approach = stored.map_or(2.0, |p| p.approach_mm);
                let _ = writeln!(t, "SNSET/APPRCH,{}", n(approach));
                let _ = writeln!(t, "SNSET/RETRCT,{}", n(approach));
                if let (Some(a), Some(b)) = (fl(r, "a"), fl(r, "b")) {
                    let _ = writeln!(t, "$$ MG-HEAD A {} B {}", n(a), n(b));
                }
                let g = features.get(&f);
                let _ = writeln!(t, "MEAS/{},F({}),{}", g.map_or("GSURF", meas_type), label(&f), mine.len());
                for (_, q) in mine {
                    let (p, nrm) = (q.position, q.normal);
                    // GOTO the tip centre at the point's own approach
                    // distance out along the normal (the pre-touch position
                    // validation checked), then the touch against the normal.
                    let out = tip + q.approach_mm;
                    let _ = writeln!(t, "GOTO/{},{},{}", n(p[0] + nrm[0] * out), n(p[1] + nrm[1] * out), n(p[2] + nrm[2] * out));
                    let _ = writeln!(t, "PTMEAS/CART,{},{},{},{},{},{}", n(p[0]), n(p[1]), n(p[2]), n(nrm[0]), n(nrm[1]), n(nrm[2]));
                }
                t.push_str("ENDMES\n");
                for c in &chars {
                    if !output_done.contains(c) {
                        let _ = writeln!(t, "OUTPUT/FA({}),TA({})", label(&f), label(c));
                        output_done.push(c.clone());
                    }
                }
            }
            _ => {
                let tag = if kind == Some(super::SensorKind::Confocal) { "MG-RASTER" } else { "MG-SCAN" };
                let mine = scan_steps.iter().find(|p| p.index == *i).map_or(&[][..], |p| &p.passes[..]);
                for sp in mine {
                    let Some((a, b)) = sp.heads else { continue };
                    let (p0, p1, vw) = (sp.pass.start, sp.pass.end, sp.pass.view);
                    let _ = writeln!(
                        t,
                        "$$ {tag} S({}) F({}) PASS {} START {},{},{} END {},{},{} VIEW {},{},{} HEAD {},{}",
                        label(&s),
                        label(&f),
                        n(sp.index as f64),
                        n(p0[0]),
                        n(p0[1]),
                        n(p0[2]),
                        n(p1[0]),
                        n(p1[1]),
                        n(p1[2]),
                        n(vw[0]),
                        n(vw[1]),
                        n(vw[2]),
                        n(a),
                        n(b)
                    );
                }
                for c in &chars {
                    if !output_done.contains(c) {
                        let _ = writeln!(t, "$$ MG-EVALUATE F({}) T({}) FROM S({}) DATA", label(&f), label(c), label(&s));
                        output_done.push(c.clone());
                    }
                }
            }
        }
    }
    // Pattern characteristics after their members.
    for c in &planned_c {
        if !output_done.contains(c) && patterns.contains(&tol_of[c].feature) {
            let _ = writeln!(t, "OUTPUT/FA({}),TA({})", label(&tol_of[c].feature), label(c));
            output_done.push(c.clone());
        }
    }
    t.push_str("ENDFIL\n");
    let summary = super::dmis_grammar::check(&t).map_err(|errs| PlanError::Input(format!("the generated program breaks the DMIS grammar: {}", errs.join("; "))))?;
    Ok(Program { sha256: crate::store::sha256_hex(t.as_bytes()), statements: summary.statements, characteristics: summary.tolerances, text: t })
}
