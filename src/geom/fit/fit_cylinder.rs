//! Cylinder: the axis as the direction the normals avoid (least eigenvector
//! of Σ n nᵀ), a circle fitted to the points projected along it, then
//! Levenberg–Marquardt on the distance to the axis minus the radius.

use super::levenberg_marquardt::levenberg_marquardt;
use super::{axis_at, canonical_axis, centred_and_scaled, circle_2d, normalise_axis, scatter_axes, FitError, Primitive, PrimitiveModel, Sample};
use crate::geom::vec3::*;

/// Parameters: axis point (3), axis (3), radius.
fn cylinder_at(x: &[f64]) -> Primitive {
    Primitive::Cylinder { axis_point: [x[0], x[1], x[2]], axis_direction: axis_at(x), radius: x[6] }
}

/// Unit axis, and the axis point nearest the centroid (the origin).
fn normalise_cylinder(x: &mut [f64]) {
    normalise_axis(x);
    let (d, p) = (axis_at(x), [x[0], x[1], x[2]]);
    x[..3].copy_from_slice(&sub(p, scale(d, dot(p, d))));
}

/// Axis and circle from normals and points (centred at the origin).
pub(crate) fn cylinder_start(pts: &[V3], normals: &[V3]) -> Option<(V3, V3, f64)> {
    let (l, axes) = scatter_axes(normals, false);
    if !(l[1] > 1e-9 * l[2].max(1e-300)) {
        return None; // all normals parallel: a plane
    }
    let d = axes[0];
    let u = crate::geom::curvature::tangent_frame(d);
    let flat: Vec<[f64; 2]> = pts.iter().map(|p| [dot(*p, u.0), dot(*p, u.1)]).collect();
    let (c, r) = circle_2d(&flat)?;
    Some((add(scale(u.0, c[0]), scale(u.1, c[1])), d, r))
}

pub fn fit_cylinder(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let (o, k, pts) = centred_and_scaled(s.points);
    let (p, d, r) = cylinder_start(&pts, s.normals).ok_or(FitError::Degenerate { kind: "cylinder", why: "the normals do not turn about an axis" })?;
    let model = PrimitiveModel { points: &pts, n_params: 7, at: cylinder_at, normalise: normalise_cylinder };
    let mut x0 = vec![p[0], p[1], p[2], d[0], d[1], d[2], r];
    normalise_cylinder(&mut x0);
    let (x, _) = levenberg_marquardt(&model, x0, 50);
    let d = canonical_axis([x[3], x[4], x[5]]);
    Ok(Primitive::Cylinder { axis_point: add(scale([x[0], x[1], x[2]], k), o), axis_direction: d, radius: k * x[6].abs() })
}
