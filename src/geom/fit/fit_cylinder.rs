//! Cylinder: the axis as the direction the normals avoid (least eigenvector
//! of Σ n nᵀ), a circle fitted to the points projected along it, then
//! Levenberg–Marquardt on the distance to the axis minus the radius.

use super::levenberg_marquardt::{levenberg_marquardt, Model};
use super::{canonical_axis, centroid, circle_2d, scatter_axes, FitError, Primitive, Sample};
use crate::geom::vec3::*;

struct CylinderModel<'a>(&'a [V3]);

impl Model for CylinderModel<'_> {
    fn n_params(&self) -> usize {
        7
    }
    fn n_residuals(&self) -> usize {
        self.0.len()
    }
    fn residual(&self, x: &[f64], i: usize) -> f64 {
        let d = normalize([x[3], x[4], x[5]]);
        let v = sub(self.0[i], [x[0], x[1], x[2]]);
        norm(sub(v, scale(d, dot(v, d)))) - x[6]
    }
    fn normalise(&self, x: &mut [f64]) {
        let d = normalize([x[3], x[4], x[5]]);
        let p = [x[0], x[1], x[2]];
        let p = sub(p, scale(d, dot(p, d))); // the axis point nearest the centroid (origin)
        x[..3].copy_from_slice(&p);
        x[3..6].copy_from_slice(&d);
    }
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
    let o = centroid(s.points);
    let pts: Vec<V3> = s.points.iter().map(|p| sub(*p, o)).collect();
    let (p, d, r) = cylinder_start(&pts, s.normals).ok_or(FitError::Degenerate { kind: "cylinder", why: "the normals do not turn about an axis" })?;
    let model = CylinderModel(&pts);
    let mut x0 = vec![p[0], p[1], p[2], d[0], d[1], d[2], r];
    model.normalise(&mut x0);
    let (x, _) = levenberg_marquardt(&model, x0, 50);
    let d = canonical_axis([x[3], x[4], x[5]]);
    Ok(Primitive::Cylinder { axis_point: add([x[0], x[1], x[2]], o), axis_direction: d, radius: x[6].abs() })
}
