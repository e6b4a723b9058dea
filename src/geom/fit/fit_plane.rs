//! Plane by total least squares: the centroid and the direction of least
//! scatter, which is the orthogonal-distance optimum in closed form.

use super::{centroid, scatter_axes, FitError, Primitive, Sample};
use crate::geom::vec3::*;

pub fn fit_plane(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let c = centroid(s.points);
    let (l, axes) = scatter_axes(s.points, true);
    if !(l[1] > 1e-12 * l[2]) {
        return Err(FitError::Degenerate { kind: "plane", why: "the points are collinear" });
    }
    let mut n = axes[0];
    let mean_normal = s.normals.iter().fold([0.0; 3], |a, b| add(a, *b));
    if dot(n, mean_normal) < 0.0 {
        n = scale(n, -1.0);
    }
    Ok(Primitive::Plane { point: c, normal: n })
}
