//! A22: laser scanner views and stripe passes covering a feature.
//!
//! A triangle of the feature counts as seen from a head orientation when the
//! angle between its normal and the direction to the sensor is within the
//! scanner's incidence limit, and the ray from it towards the sensor meets
//! neither the workpiece (BVH ray cast, up to standoff + half the depth of
//! field) nor the table. Views are the PH10M grid (A 0–105°, B in 15°
//! steps); a greedy set cover adds the view that sees the most unseen area
//! until 98 % is seen or a view adds under 2 %. Each view sweeps parallel
//! passes one stripe width (less 20 % overlap) apart across the area it
//! adds. Coverage is the area-weighted fraction of the feature seen.

use super::collision::{check_scan_passes, setup_up, SensorBody};
use super::probe_points::stylus_direction;
use super::workpiece_mesh::WorkpieceMesh;
use super::ScanPass;
use crate::geom::vec3::{add, cross, dot, normalize, scale, sub, V3};

/// The scanner's parameters, mm and radians.
#[derive(Debug, Clone, Copy)]
pub struct Scanner {
    pub standoff: f64,
    pub depth_of_field: f64,
    pub stripe: f64,
    pub max_incidence: f64,
}

#[derive(Debug, Clone)]
pub struct LaserPlan {
    pub passes: Vec<ScanPass>,
    pub coverage: f64,
    pub setup: u8,
    pub views: usize,
}

pub fn plan_views(mesh: &WorkpieceMesh, tris: &[u32], sc: &Scanner, body: Option<(&SensorBody, f64)>) -> LaserPlan {
    let stride = (tris.len() / 400).max(1);
    let sample: Vec<u32> = tris.iter().step_by(stride).copied().collect();
    let total: f64 = sample.iter().map(|&t| mesh.areas[t as usize]).sum();
    let mut best = LaserPlan { passes: Vec::new(), coverage: 0.0, setup: 1, views: 0 };
    if total <= 0.0 {
        return best;
    }
    for setup in [1u8, 2] {
        let (up, table) = setup_up(mesh.lo, mesh.hi, setup);
        let mut views: Vec<(f64, f64, V3, Vec<bool>)> = Vec::new();
        for a in (0..=7).map(|k| k as f64 * 15.0) {
            let bs: Vec<f64> = if a == 0.0 { vec![0.0] } else { (0..24).map(|k| k as f64 * 15.0).collect() };
            for b in bs {
                let to_sensor = stylus_direction(a, b, setup);
                let seen: Vec<bool> = sample
                    .iter()
                    .map(|&t| {
                        let n = mesh.normals[t as usize];
                        if dot(n, to_sensor) < sc.max_incidence.cos() {
                            return false;
                        }
                        let c = mesh.centroid(t);
                        let reach = sc.standoff + sc.depth_of_field / 2.0;
                        let descent = -dot(to_sensor, up);
                        if descent > 0.0 && (dot(c, up) - table) / descent < reach {
                            return false;
                        }
                        mesh.bvh.ray_first_hit(add(c, scale(n, 1e-4)), to_sensor, reach).is_none()
                    })
                    .collect();
                views.push((a, b, to_sensor, seen));
            }
        }
        let mut covered = vec![false; sample.len()];
        let mut passes = Vec::new();
        let mut used = 0;
        loop {
            let gain = |v: &Vec<bool>| -> f64 { (0..sample.len()).filter(|&i| v[i] && !covered[i]).map(|i| mesh.areas[sample[i] as usize]).sum() };
            let Some((k, g)) = views.iter().enumerate().map(|(k, v)| (k, gain(&v.3))).max_by(|x, y| x.1.total_cmp(&y.1).then(y.0.cmp(&x.0))) else { break };
            let seen_area: f64 = (0..sample.len()).filter(|&i| covered[i]).map(|i| mesh.areas[sample[i] as usize]).sum();
            if g / total < 0.02 || seen_area / total >= 0.98 {
                break;
            }
            let (a, b, to_sensor, seen) = &views[k];
            let new: Vec<V3> = (0..sample.len()).filter(|&i| seen[i] && !covered[i]).map(|i| mesh.centroid(sample[i])).collect();
            let swept = sweep(&new, scale(*to_sensor, -1.0), *a, *b, sc.stripe);
            if let Some((body, clearance)) = body {
                if check_scan_passes(mesh, &swept, body, setup, clearance).is_err() {
                    views[k].3.iter_mut().for_each(|v| *v = false);
                    continue;
                }
            }
            passes.extend(swept);
            for i in 0..sample.len() {
                covered[i] |= seen[i];
            }
            used += 1;
        }
        let cov: f64 = (0..sample.len()).filter(|&i| covered[i]).map(|i| mesh.areas[sample[i] as usize]).sum::<f64>() / total;
        if cov > best.coverage + 1e-9 {
            best = LaserPlan { passes, coverage: cov, setup, views: used };
        }
        if best.coverage >= 0.9 {
            break;
        }
    }
    best
}

/// Parallel passes over `pts` seen along `view`: one per stripe width (80 %).
fn sweep(pts: &[V3], view: V3, a: f64, b: f64, stripe: f64) -> Vec<ScanPass> {
    if pts.is_empty() {
        return Vec::new();
    }
    let helper = if view[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = normalize(cross(view, helper));
    let e2 = cross(view, e1);
    let c = scale(pts.iter().fold([0.0; 3], |s, p| add(s, *p)), 1.0 / pts.len() as f64);
    let (mut lo1, mut hi1, mut lo2, mut hi2) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for p in pts {
        let d = sub(*p, c);
        lo1 = lo1.min(dot(d, e1));
        hi1 = hi1.max(dot(d, e1));
        lo2 = lo2.min(dot(d, e2));
        hi2 = hi2.max(dot(d, e2));
    }
    let width = stripe * 0.8;
    let n = (((hi1 - lo1) / width).ceil() as usize).clamp(1, 1000);
    (0..n)
        .map(|k| {
            let off = lo1 + (hi1 - lo1) * (k as f64 + 0.5) / n as f64;
            let base = add(c, scale(e1, off));
            let (s, e) = if k % 2 == 0 { (lo2, hi2) } else { (hi2, lo2) };
            ScanPass { start: add(base, scale(e2, s)), end: add(base, scale(e2, e)), view, head_a: a, head_b: b }
        })
        .collect()
}

/// Without a mesh: one view along the feature's normal (or from above),
/// passes over the square of its nominal area; coverage unknown.
pub fn plan_nominal(point: V3, normal: Option<V3>, area_mm2: f64, stripe: f64) -> Vec<ScanPass> {
    let n = normalize(normal.unwrap_or([0.0, 0.0, 1.0]));
    let side = area_mm2.max(0.0).sqrt();
    let pts = [add(point, scale(cross(n, [0.3, 0.5, 0.8]), side / 2.0)), add(point, scale(cross(n, [0.3, 0.5, 0.8]), -side / 2.0)), point];
    let mut p = sweep(&pts, scale(n, -1.0), 0.0, 0.0, stripe);
    if p.is_empty() {
        p.push(ScanPass { start: point, end: point, view: scale(n, -1.0), head_a: 0.0, head_b: 0.0 });
    }
    p
}
