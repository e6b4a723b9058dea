//! Per-vertex mixed Voronoi areas (Meyer, Desbrun, Schröder, Barr 2002):
//! the Voronoi region of each incident non-obtuse triangle, and for an
//! obtuse triangle half its area to the obtuse vertex, a quarter to the
//! others. The areas tile the surface without overlap.

use rayon::prelude::*;

use super::mesh::{next, prev, Mesh};
use super::vec3::*;

/// Cotangent of the angle between `a` and `b`.
#[inline]
pub fn cot(a: V3, b: V3) -> f64 {
    dot(a, b) / norm(cross(a, b)).max(1e-300)
}

/// The mixed area triangle (v, a, b) gives to v.
#[inline]
pub fn mixed_area_at(pv: V3, pa: V3, pb: V3) -> f64 {
    let (e_a, e_b) = (sub(pa, pv), sub(pb, pv));
    let area = 0.5 * norm(cross(e_a, e_b));
    if dot(e_a, e_b) < 0.0 {
        return area / 2.0; // obtuse at v
    }
    let (ab, ba) = (sub(pb, pa), sub(pa, pb));
    if dot(sub(pv, pa), ab) < 0.0 || dot(sub(pv, pb), ba) < 0.0 {
        return area / 4.0; // obtuse elsewhere
    }
    // Voronoi: (|v a|² cot(angle at b) + |v b|² cot(angle at a)) / 8.
    let cot_a = cot(sub(pv, pa), sub(pb, pa));
    let cot_b = cot(sub(pv, pb), sub(pa, pb));
    (dot(e_a, e_a) * cot_b + dot(e_b, e_b) * cot_a) / 8.0
}

/// #V mixed Voronoi areas.
pub fn mixed_voronoi_areas(mesh: &Mesh) -> Vec<f64> {
    let p = mesh.positions();
    (0..mesh.n_vertices() as u32).into_par_iter().map(|v| mesh.corners_around(v).map(|c| mixed_area_at(p[v as usize], p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize])).sum()).collect()
}
