//! Face and vertex normals. Vertex normals are weighted averages of the
//! incident face normals (thesis eq. 3-14), with the thesis' weight A/d²
//! (eq. 3-16, 3-17: face area over squared distance from the vertex to the
//! face barycentre) or the area- and angle-weighted variants.

use rayon::prelude::*;

use super::mesh::{next, prev, Mesh};
use super::vec3::*;

/// How incident faces are weighted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NormalWeighting {
    /// A/d², thesis eq. 3-16.
    AreaOverDistanceSquared,
    /// Face area.
    Area,
    /// Angle of the face at the vertex.
    Angle,
}

/// #F unit face normals (counter-clockwise orientation, outward).
pub fn face_normals(mesh: &Mesh) -> Vec<V3> {
    mesh.faces()
        .par_iter()
        .map(|t| {
            let p = mesh.positions();
            let (a, b, c) = (p[t[0] as usize], p[t[1] as usize], p[t[2] as usize]);
            normalize(cross(sub(b, a), sub(c, a)))
        })
        .collect()
}

/// #V unit vertex normals.
pub fn vertex_normals(mesh: &Mesh, weighting: NormalWeighting) -> Vec<V3> {
    let p = mesh.positions();
    (0..mesh.n_vertices() as u32)
        .into_par_iter()
        .map(|v| {
            let pv = p[v as usize];
            let mut acc = [0.0; 3];
            for c in mesh.corners_around(v) {
                let (a, b) = (p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize]);
                let cr = cross(sub(a, pv), sub(b, pv));
                let area2 = norm(cr);
                if area2 == 0.0 {
                    continue;
                }
                let n = scale(cr, 1.0 / area2);
                let w = match weighting {
                    NormalWeighting::Area => area2,
                    NormalWeighting::Angle => angle(sub(a, pv), sub(b, pv)),
                    NormalWeighting::AreaOverDistanceSquared => {
                        let g = scale(add(add(pv, a), b), 1.0 / 3.0);
                        let d2 = dot(sub(g, pv), sub(g, pv));
                        0.5 * area2 / d2
                    }
                };
                acc = add(acc, scale(n, w));
            }
            normalize(acc)
        })
        .collect()
}
