//! A23: where a touch probe touches a feature, from which direction, and
//! with the stylus oriented how.
//!
//! With a workpiece mesh: candidates are the centroids of the feature's
//! triangles at least tip radius + 0.5 mm from the feature's boundary, with
//! room along the normal for the ball to approach (a ray cast), and whose
//! touch is collision-free for a stylus orientation; the orientation is the
//! least-tilted one (PH10M grid, 15° steps) in setup 1, then setup 2, that
//! reaches the most candidates. The N points are spread by farthest-point
//! sampling from the candidate nearest the feature's centroid. Without a
//! mesh, points are placed on the nominal geometry (cylinders in rings,
//! planes in a grid within the square of the nominal area) and cannot be
//! checked for collisions.

use std::collections::{HashMap, HashSet};

use super::collision::{check_touch, Stylus};
use super::inputs::FeatureGeom;
use super::workpiece_mesh::WorkpieceMesh;
use super::ProbePoint;
use crate::geom::vec3::{add, cross, dot, norm, normalize, scale, sub, V3};

/// Points, stylus direction (workpiece frame), head A/B (degrees), setup.
#[derive(Debug, Clone)]
pub struct ProbePlan {
    pub points: Vec<ProbePoint>,
    pub stylus: V3,
    pub head_a: f64,
    pub head_b: f64,
    pub setup: u8,
    pub note: String,
}

fn dist_point_segment(p: V3, a: V3, b: V3) -> f64 {
    let ab = sub(b, a);
    let t = (dot(sub(p, a), ab) / dot(ab, ab).max(1e-300)).clamp(0.0, 1.0);
    norm(sub(p, add(a, scale(ab, t))))
}

/// Stylus direction for head angles in a setup: tilt `a` from up, azimuth `b`.
pub fn stylus_direction(a_deg: f64, b_deg: f64, setup: u8) -> V3 {
    let (a, b) = (a_deg.to_radians(), b_deg.to_radians());
    let d = [a.sin() * b.cos(), a.sin() * b.sin(), a.cos()];
    if setup == 2 {
        [d[0], -d[1], -d[2]]
    } else {
        d
    }
}

/// Farthest-point sampling of `n` of `cands` (positions), from index `start`.
fn spread(cands: &[V3], n: usize, start: usize) -> Vec<usize> {
    let mut chosen = vec![start];
    let mut d: Vec<f64> = cands.iter().map(|p| norm(sub(*p, cands[start]))).collect();
    while chosen.len() < n.min(cands.len()) {
        let (i, _) = d.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1).then(b.0.cmp(&a.0))).unwrap();
        chosen.push(i);
        for (k, p) in cands.iter().enumerate() {
            d[k] = d[k].min(norm(sub(*p, cands[i])));
        }
    }
    chosen
}

pub fn place_on_mesh(mesh: &WorkpieceMesh, feature: &FeatureGeom, n: usize, min: usize, approach: f64, s: &Stylus) -> Result<ProbePlan, String> {
    if feature.faces.is_empty() {
        return Err("the feature names no B-rep faces (mg:hasFace/mg:brepFaceId), so its triangles cannot be found".into());
    }
    let tris = mesh.triangles_of(&feature.faces);
    if tris.is_empty() {
        return Err(format!("the mesh has no triangles labelled with faces {:?}", feature.faces));
    }
    let own: HashSet<u32> = tris.iter().copied().collect();
    // Boundary edges: edges used once within the feature (positions rounded to weld duplicates).
    let key = |p: V3| [(p[0] * 1e6).round() as i64, (p[1] * 1e6).round() as i64, (p[2] * 1e6).round() as i64];
    let mut edges: HashMap<([i64; 3], [i64; 3]), (V3, V3, u32)> = HashMap::new();
    for &t in &tris {
        let c = mesh.tris[t as usize];
        for k in 0..3 {
            let (a, b) = (c[k], c[(k + 1) % 3]);
            let (ka, kb) = (key(a), key(b));
            let e = if ka <= kb { (ka, kb) } else { (kb, ka) };
            edges.entry(e).and_modify(|x| x.2 += 1).or_insert((a, b, 1));
        }
    }
    let boundary: Vec<(V3, V3)> = edges.values().filter(|e| e.2 == 1).map(|e| (e.0, e.1)).collect();
    let margin = s.tip_radius + 0.5;
    // At most ~600 candidates: every k-th triangle.
    let stride = (tris.len() / 600).max(1);
    let mut cands: Vec<ProbePoint> = Vec::new();
    for &t in tris.iter().step_by(stride) {
        let p = mesh.centroid(t);
        if boundary.iter().any(|(a, b)| dist_point_segment(p, *a, *b) < margin) {
            continue;
        }
        let nrm = mesh.normals[t as usize];
        let free = mesh.bvh.ray_first_hit(add(p, scale(nrm, 1e-6)), nrm, 1e4).map_or(1e4, |h| h.0);
        let room = free - 2.0 * s.tip_radius - s.clearance;
        if room < 0.2 {
            continue;
        }
        cands.push(ProbePoint { position: p, normal: nrm, approach_mm: approach.min(room), triangle: Some(t) });
    }
    if cands.len() < min {
        return Err(format!("only {} places on the feature lie {margin} mm from its edges with room for a {} mm ball (at least {min} needed)", cands.len(), 2.0 * s.tip_radius));
    }
    // (A, B, setup, indices of the candidates it reaches)
    let mut best: Option<(f64, f64, u8, Vec<usize>)> = None;
    'setups: for setup in [1u8, 2] {
        for a in [0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0] {
            let bs: &[f64] = if a == 0.0 { &[0.0] } else { &[0.0, 45.0, 90.0, 135.0, 180.0, 225.0, 270.0, 315.0] };
            for &b in bs {
                let dir = stylus_direction(a, b, setup);
                let ok: Vec<usize> = (0..cands.len()).filter(|&i| check_touch(mesh, &cands[i], dir, setup, s, &own).is_ok()).collect();
                let enough = ok.len() >= n.max(min);
                if best.as_ref().is_none_or(|x| ok.len() > x.3.len()) {
                    best = Some((a, b, setup, ok));
                }
                if enough {
                    break 'setups;
                }
            }
        }
    }
    let (a, b, setup, ok) = best.expect("at least one orientation was tried");
    if ok.len() < min {
        return Err(format!("no stylus orientation reaches {min} points without collision (best: {} of {} candidates at A {a}°, B {b}°, setup {setup})", ok.len(), cands.len()));
    }
    let pos: Vec<V3> = ok.iter().map(|&i| cands[i].position).collect();
    let centroid = scale(pos.iter().fold([0.0; 3], |acc, p| add(acc, *p)), 1.0 / pos.len() as f64);
    let start = (0..pos.len()).min_by(|&i, &j| norm(sub(pos[i], centroid)).total_cmp(&norm(sub(pos[j], centroid)))).unwrap_or(0);
    let picked = spread(&pos, n, start);
    let mut points: Vec<ProbePoint> = picked.iter().map(|&k| cands[ok[k]].clone()).collect();
    order_nearest(&mut points);
    let note = if points.len() < n { format!("; only {} of {n} points are reachable", points.len()) } else { String::new() };
    Ok(ProbePlan { points, stylus: stylus_direction(a, b, setup), head_a: a, head_b: b, setup, note })
}

/// Orders points by nearest neighbour from the first (short moves).
fn order_nearest(points: &mut [ProbePoint]) {
    for i in 1..points.len() {
        let last = points[i - 1].position;
        let (j, _) = points[i..].iter().enumerate().min_by(|a, b| norm(sub(a.1.position, last)).total_cmp(&norm(sub(b.1.position, last)))).unwrap();
        points.swap(i, i + j);
    }
}

fn basis(n: V3) -> (V3, V3) {
    let helper = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let u = normalize(cross(n, helper));
    (u, cross(n, u))
}

/// Points on the nominal geometry alone (no mesh, no collision check).
pub fn place_nominal(f: &FeatureGeom, n: usize, approach: f64, tip_radius: f64) -> Result<ProbePlan, String> {
    let (Some(p0), Some(axis)) = (f.point, f.normal) else {
        return Err("the feature has no nominal point and direction to place points on".into());
    };
    let axis = normalize(axis);
    let (u, v) = basis(axis);
    let mut points = Vec::new();
    match f.geometry() {
        "cylinder" => {
            let (Some(d), Some(len)) = (f.diameter_mm, f.length_mm) else {
                return Err("a cylinder needs a nominal diameter and length to place points on".into());
            };
            let r = d / 2.0;
            let levels = if n >= 8 { 3 } else { 2 };
            let per = n.div_ceil(levels);
            let margin = (tip_radius + 0.5).min(len / 4.0);
            for l in 0..levels {
                let h = margin + (len - 2.0 * margin) * l as f64 / (levels - 1) as f64;
                for k in 0..per {
                    if points.len() == n {
                        break;
                    }
                    let t = std::f64::consts::TAU * (k as f64 + 0.5 * l as f64) / per as f64;
                    let radial = add(scale(u, t.cos()), scale(v, t.sin()));
                    let pos = add(add(p0, scale(axis, h)), scale(radial, r));
                    let normal = if f.internal { scale(radial, -1.0) } else { radial };
                    points.push(ProbePoint { position: pos, normal, approach_mm: approach.min(if f.internal { (d - 2.0 * tip_radius) * 0.45 } else { approach }), triangle: None });
                }
            }
        }
        "plane" => {
            let side = f.area_mm2.map_or(10.0, f64::sqrt) * 0.6;
            let k = (n as f64).sqrt().ceil() as usize;
            for i in 0..k {
                for j in 0..k {
                    if points.len() == n {
                        break;
                    }
                    let (a, b) = (side * (i as f64 / (k - 1).max(1) as f64 - 0.5), side * (j as f64 / (k - 1).max(1) as f64 - 0.5));
                    points.push(ProbePoint { position: add(p0, add(scale(u, a), scale(v, b))), normal: axis, approach_mm: approach, triangle: None });
                }
            }
        }
        other => return Err(format!("without a workpiece mesh, touch points can be placed on planes and cylinders only (this feature is a {other})")),
    }
    let setup = if axis[2] < -0.5 && f.geometry() == "plane" { 2 } else { 1 };
    Ok(ProbePlan { points, stylus: stylus_direction(0.0, 0.0, setup), head_a: 0.0, head_b: 0.0, setup, note: "; placed on the nominal geometry (no mesh: not checked for collisions)".into() })
}
