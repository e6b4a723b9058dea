//! Torus: the tube radius from the larger principal curvature, the points
//! moved by it along their normals onto the spine circle (both ways: a
//! convex round has its spine inside the material, a concave fillet
//! outside), a plane and circle fitted to those spine points, then
//! Levenberg–Marquardt on √((ρ − R)² + h²) − r. The better of the two
//! starts is kept.

use super::levenberg_marquardt::levenberg_marquardt;
use super::{axis_at, canonical_axis, centred_and_scaled, centroid, circle_2d, normalise_axis, scatter_axes, FitError, Primitive, PrimitiveModel, Sample};
use crate::geom::vec3::*;

/// Parameters: centre (3), axis (3), major radius, minor radius.
fn torus_at(x: &[f64]) -> Primitive {
    Primitive::Torus { center: [x[0], x[1], x[2]], axis_direction: axis_at(x), major_radius: x[6], minor_radius: x[7] }
}

pub fn fit_torus(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let (o, k, pts) = centred_and_scaled(s.points);
    let mut ks: Vec<f64> = s.k1.iter().zip(s.k2).map(|(a, b)| a.abs().max(b.abs())).filter(|k| k.is_finite() && *k > 0.0).collect();
    if ks.is_empty() {
        return Err(FitError::Degenerate { kind: "torus", why: "no curvature to start the tube radius from" });
    }
    ks.sort_by(f64::total_cmp);
    // The tube radius in the scaled points' unit.
    let r0 = 1.0 / ks[ks.len() / 2] / k;
    let mut best: Option<(f64, Vec<f64>)> = None;
    for side in [1.0, -1.0] {
        let spine: Vec<V3> = pts.iter().zip(s.normals).map(|(p, n)| sub(*p, scale(*n, side * r0))).collect();
        let (_, axes) = scatter_axes(&spine, true);
        let d = axes[0];
        let m = centroid(&spine);
        let u = crate::geom::curvature::tangent_frame(d);
        let flat: Vec<[f64; 2]> = spine.iter().map(|p| [dot(sub(*p, m), u.0), dot(sub(*p, m), u.1)]).collect();
        let Some((c2, big_r)) = circle_2d(&flat) else { continue };
        let c = add(m, add(scale(u.0, c2[0]), scale(u.1, c2[1])));
        let model = PrimitiveModel { points: &pts, n_params: 8, at: torus_at, normalise: normalise_axis };
        let (x, rms) = levenberg_marquardt(&model, vec![c[0], c[1], c[2], d[0], d[1], d[2], big_r, r0], 50);
        if rms.is_finite() && best.as_ref().is_none_or(|b| rms < b.0) {
            best = Some((rms, x));
        }
    }
    let (_, x) = best.ok_or(FitError::Degenerate { kind: "torus", why: "the spine points do not lie on a circle" })?;
    Ok(Primitive::Torus { center: add(scale([x[0], x[1], x[2]], k), o), axis_direction: canonical_axis([x[3], x[4], x[5]]), major_radius: k * x[6].abs(), minor_radius: k * x[7].abs() })
}
