//! Shared pieces of the fitting estimators: neighbourhood coordinates in a
//! tangent frame, the quadric monomials, and the curvature at the origin of
//! a fitted surface z = a x² + b xy + c y² + d x + e y + f z² + g xz + h yz
//! (a height quadric when f = g = h = 0).

use super::sym2_eigen;
use crate::geom::vec3::*;

/// Local coordinates (x, y, z) of the neighbours `nb` of the vertex at `pv` in frame (t1, t2, n),
/// divided by the RMS distance `s` (returned) for conditioning.
pub(crate) fn local_coordinates(p: &[V3], pv: V3, nb: &[u32], t1: V3, t2: V3, n: V3, out: &mut Vec<[f64; 3]>) -> f64 {
    out.clear();
    let mut ms = 0.0;
    for &w in nb {
        let q = sub(p[w as usize], pv);
        let l = [dot(q, t1), dot(q, t2), dot(q, n)];
        ms += l[0] * l[0] + l[1] * l[1] + l[2] * l[2];
        out.push(l);
    }
    let s = (ms / nb.len().max(1) as f64).sqrt();
    let inv = if s > 0.0 { 1.0 / s } else { 0.0 };
    for l in out.iter_mut() {
        *l = [l[0] * inv, l[1] * inv, l[2] * inv];
    }
    s
}

/// The quadratic monomials of the height quadric at (x, y).
#[inline(always)]
pub(crate) fn monomials(x: f64, y: f64) -> [f64; 5] {
    [x * x, x * y, y * y, x, y]
}

/// κ1, κ2, direction of κ1 (in the fit frame) and the normal (fit frame) of
/// the surface F = (1) − z = 0 at the origin.
pub(crate) fn curvature_at_origin(q: &[f64; 8]) -> (f64, f64, V3, V3) {
    let (a, b, c, d, e, f, g, h) = (q[0], q[1], q[2], q[3], q[4], q[5], q[6], q[7]);
    let grad = [d, e, -1.0];
    let gn = norm(grad);
    let nrm = scale(grad, -1.0 / gn);
    let hess = [[2.0 * a, b, g], [b, 2.0 * c, h], [g, h, 2.0 * f]];
    let hv = |u: V3| [dot(hess[0], u), dot(hess[1], u), dot(hess[2], u)];
    let u1 = normalize(sub([1.0, 0.0, 0.0], scale(nrm, nrm[0])));
    let u2 = cross(nrm, u1);
    let (h1, h2) = (hv(u1), hv(u2));
    let (l, m, nn) = (-dot(u1, h1) / gn, -dot(u1, h2) / gn, -dot(u2, h2) / gn);
    let (k1, k2, e1) = sym2_eigen(l, m, nn);
    (k1, k2, add(scale(u1, e1[0]), scale(u2, e1[1])), nrm)
}
