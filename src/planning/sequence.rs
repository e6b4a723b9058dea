//! Steps from assignments (one step per feature, sensor and configuration),
//! each planned by its sensor's planner (A22–A24), then ordered as the
//! thesis orders them — laser, then probe, then confocal (section 2.2.2 (3)
//! (e)) — by setup within a sensor and nearest neighbour within a setup,
//! with an execution-time estimate.

use std::collections::{BTreeMap, HashMap};

use super::collision::{check_scan_passes, SensorBody, Stylus};
use super::inputs::{FeatureGeom, SensorInfo};
use super::laser_views::{plan_nominal, plan_views, Scanner};
use super::probe_points::{place_nominal, place_on_mesh};
use super::selection::Assignment;
use super::workpiece_mesh::WorkpieceMesh;
use super::{confocal_raster, Configuration, Gap, SensorKind, Step};
use crate::geom::vec3::{norm, sub, V3};

/// Time to turn the workpiece over between setups (s): an assumption, not a measurement.
pub const SETUP_CHANGE_S: f64 = 120.0;

fn or(v: Option<f64>, d: f64) -> f64 {
    v.filter(|x| x.is_finite() && *x > 0.0).unwrap_or(d)
}

/// The stylus of a probe from its catalogue entry (mm); the stem is taken as 0.75 of the ball.
pub fn stylus_of(s: &SensorInfo, clearance: Option<f64>) -> Stylus {
    let tip = or(s.mm("tipDiameter"), 2.0);
    Stylus { tip_radius: tip / 2.0, stem_radius: 0.75 * tip / 2.0, reach: or(s.mm("stylusReach"), 20.0), clearance: clearance.unwrap_or(or(s.mm("probeClearance"), 0.5)) }
}

/// A non-contact sensor's body as the catalogue gives it (standoff,
/// mechanical diameter and length), or `None` when it lacks one of them.
pub fn body_of(s: &SensorInfo) -> Option<SensorBody> {
    Some(SensorBody { standoff: s.mm("standoffDistance")?, radius: s.mm("mechanicalDiameter")? / 2.0, length: s.mm("mechanicalLength")? })
}

/// The clearance planning keeps between a non-contact sensor's body and the
/// part (validation takes its own, `--clearance`).
pub const BODY_CLEARANCE_MM: f64 = 0.5;

fn path_length(ps: &[V3]) -> f64 {
    ps.windows(2).map(|w| norm(sub(w[1], w[0]))).sum()
}

/// Plans every (feature, sensor, configuration) group of `assignments`.
pub fn build_steps(
    assignments: &[Assignment],
    features: &BTreeMap<String, FeatureGeom>,
    sensors: &BTreeMap<String, SensorInfo>,
    point_counts: &HashMap<String, (usize, usize, String)>,
    mesh: Option<&WorkpieceMesh>,
    labels: &HashMap<String, String>,
) -> (Vec<Step>, Vec<Gap>) {
    let mut groups: BTreeMap<(String, String, Configuration), Vec<&Assignment>> = BTreeMap::new();
    for a in assignments {
        if features.get(&a.feature).is_some_and(|f| f.is("FeaturePattern")) {
            continue; // evaluated from its members' steps (see plan_graph)
        }
        groups.entry((a.feature.clone(), a.sensor.clone(), a.configuration)).or_default().push(a);
    }
    let mut steps = Vec::new();
    let mut gaps = Vec::new();
    for ((fi, si, conf), members) in groups {
        let f = &features[&fi];
        let s = &sensors[&si];
        let kind = s.kind.expect("selection only assigns known kinds");
        let mut reasons: Vec<String> = Vec::new();
        for m in &members {
            if !reasons.contains(&m.reason) {
                reasons.push(m.reason.clone());
            }
        }
        let mut step = Step {
            index: 0,
            feature: fi.clone(),
            feature_label: f.label.clone(),
            characteristics: members.iter().map(|m| m.characteristic.clone()).collect(),
            sensor: si.clone(),
            sensor_label: s.label.clone(),
            kind,
            configuration: conf,
            setup: 1,
            stylus: None,
            head_a: None,
            head_b: None,
            points: Vec::new(),
            passes: Vec::new(),
            coverage: None,
            duration_s: 0.0,
            reason: String::new(),
        };
        let planned: Result<String, String> = match kind {
            SensorKind::Probe => {
                let (n, min, src) = point_counts.get(&fi).cloned().unwrap_or((9, 3, "no point-count rule applies: 9 points".into()));
                let st = stylus_of(s, None);
                let approach = or(s.mm("approachDistance"), 2.0);
                let r = match mesh {
                    Some(m) => place_on_mesh(m, f, n, min, approach, &st),
                    None => place_nominal(f, n, approach, st.tip_radius),
                };
                r.map(|p| {
                    step.setup = p.setup;
                    step.stylus = Some(p.stylus);
                    step.head_a = Some(p.head_a);
                    step.head_b = Some(p.head_b);
                    let pos: Vec<V3> = p.points.iter().map(|q| q.position).collect();
                    let rate = or(s.si("acquisitionRate"), 1.0);
                    let speed = or(s.mm("moveSpeed"), 50.0);
                    let approach_total: f64 = p.points.iter().map(|q| 2.0 * q.approach_mm).sum();
                    step.duration_s = p.points.len() as f64 / rate + (path_length(&pos) + approach_total) / speed;
                    step.points = p.points;
                    format!("{} points by the {src}{}", step.points.len(), p.note)
                })
            }
            SensorKind::Laser => {
                let sc = Scanner { standoff: or(s.mm("standoffDistance"), 90.0), depth_of_field: or(s.mm("depthOfField"), 50.0), stripe: or(s.mm("stripeLength"), 25.0), max_incidence: or(s.si("maxSurfaceSlope"), 60f64.to_radians()) };
                let r = match mesh {
                    Some(m) => {
                        let tris = m.triangles_of(&f.faces);
                        if tris.is_empty() {
                            Err(format!("the mesh has no triangles labelled with the feature's faces {:?}", f.faces))
                        } else {
                            let body = body_of(s);
                            let lp = plan_views(m, &tris, &sc, body.as_ref().map(|b| (b, BODY_CLEARANCE_MM)));
                            step.setup = lp.setup;
                            step.coverage = Some(lp.coverage);
                            step.passes = lp.passes;
                            if step.passes.is_empty() {
                                Err("no head orientation sees the feature within the incidence limit without occlusion".into())
                            } else {
                                Ok(format!("{} passes from {} views, estimated coverage {:.1} %", step.passes.len(), lp.views, lp.coverage * 100.0))
                            }
                        }
                    }
                    None => match (f.point, f.area_mm2) {
                        (Some(p), Some(a)) => {
                            step.passes = plan_nominal(p, f.normal, a, sc.stripe);
                            Ok(format!("{} passes over the nominal area (no mesh: coverage not estimated)", step.passes.len()))
                        }
                        _ => Err("no mesh, and the feature has no nominal point and area to plan passes over".into()),
                    },
                };
                if r.is_ok() {
                    let len: f64 = step.passes.iter().map(|p| norm(sub(p.end, p.start))).sum();
                    let gaps: f64 = step.passes.windows(2).map(|w| norm(sub(w[1].start, w[0].end))).sum();
                    step.duration_s = len / or(s.mm("scanSpeed"), 20.0) + gaps / or(s.mm("moveSpeed"), 50.0);
                }
                r
            }
            SensorKind::Confocal => match (f.point, f.normal, f.area_mm2) {
                (Some(p), Some(n), Some(a)) => confocal_raster::raster(p, n, a, or(s.mm("lineSpacing"), 0.004)).and_then(|lines| {
                    // With a mesh, the pen's body is kept clear of the part along the raster.
                    if let (Some(m), Some(body)) = (mesh, body_of(s)) {
                        check_scan_passes(m, &lines, &body, step.setup, BODY_CLEARANCE_MM).map_err(|e| format!("the pen would collide: {e}"))?;
                    }
                    let len: f64 = lines.iter().map(|l| norm(sub(l.end, l.start))).sum();
                    step.duration_s = len / or(s.mm("scanSpeed"), 1.0);
                    step.passes = lines;
                    Ok(format!("{} serpentine raster lines {} mm apart", step.passes.len(), or(s.mm("lineSpacing"), 0.004)))
                }),
                _ => Err("a confocal raster needs the region's nominal point, normal and area".into()),
            },
        };
        match planned {
            Ok(how) => {
                step.reason = format!("{}; {how}", reasons.join("; "));
                steps.push(step);
            }
            Err(why) => {
                for m in members {
                    gaps.push(Gap {
                        characteristic: m.characteristic.clone(),
                        characteristic_label: labels.get(&m.characteristic).cloned().unwrap_or_default(),
                        feature: fi.clone(),
                        reason: format!("{} was chosen but cannot be planned: {why}", s.label),
                    });
                }
            }
        }
    }
    order(&mut steps);
    (steps, gaps)
}

fn anchor(s: &Step) -> V3 {
    s.points.first().map(|p| p.position).or_else(|| s.passes.first().map(|p| p.start)).unwrap_or([0.0; 3])
}

/// Laser → probe → confocal; setup 1 before 2; nearest neighbour within.
fn order(steps: &mut [Step]) {
    steps.sort_by(|a, b| (a.kind.sequence_rank(), a.setup, a.sensor.as_str(), a.feature.as_str()).cmp(&(b.kind.sequence_rank(), b.setup, b.sensor.as_str(), b.feature.as_str())));
    let mut i = 0;
    while i < steps.len() {
        let key = (steps[i].kind, steps[i].setup, steps[i].sensor.clone());
        let mut j = i;
        while j < steps.len() && (steps[j].kind, steps[j].setup, steps[j].sensor.clone()) == key {
            j += 1;
        }
        for k in i + 1..j {
            let last = anchor(&steps[k - 1]);
            let (m, _) = steps[k..j].iter().enumerate().min_by(|x, y| norm(sub(anchor(x.1), last)).total_cmp(&norm(sub(anchor(y.1), last))).then(x.0.cmp(&y.0))).unwrap();
            steps.swap(k, k + m);
        }
        i = j;
    }
    for (k, s) in steps.iter_mut().enumerate() {
        s.index = k + 1;
    }
}

/// The plan's estimated time: steps, sensor changes, setup changes (s).
pub fn total_duration(steps: &[Step], sensors: &BTreeMap<String, SensorInfo>) -> (f64, usize, usize) {
    let mut t: f64 = steps.iter().map(|s| s.duration_s).sum();
    let mut changes = 0;
    let mut setups = 0;
    for w in steps.windows(2) {
        if w[1].sensor != w[0].sensor {
            changes += 1;
            t += sensors.get(&w[1].sensor).and_then(|s| s.si("sensorChangeTime")).unwrap_or(20.0);
        }
        if w[1].setup != w[0].setup {
            setups += 1;
            t += SETUP_CHANGE_S;
        }
    }
    (t, changes, setups)
}
