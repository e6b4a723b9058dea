//! Crease vertices by dihedral angle, and the band around them whose
//! curvature estimate straddles the crease.
//!
//! Not in the thesis, which detects edges by curvedness alone (eq. 5-5) to
//! avoid normals. Curvedness misses two things on real parts: a crease
//! between two faces of the same surface type whose angle is shallow (a
//! cylinder into a taper at 28°: the fitted curvedness there is no larger
//! than a small hole's), and the vertices a few rings off a crease whose
//! fitting neighbourhood reaches across it (their curvature is a blend of
//! both faces, so they get a wrong type that cluster refining then
//! spreads). A mesh edge bent by more than `min_angle` is a crease whatever
//! the noise (0.01 mm on 1 mm edges tilts a triangle by about 1°), and
//! the band is exactly the estimator's support.

use std::collections::VecDeque;

use crate::geom::mesh::{next, prev, Mesh, VertexAdjacency, NONE};

/// #V: `Some(convex)` for vertices on an edge whose |dihedral| exceeds
/// `min_angle` (radians), or within `rings` one-ring steps of one (then
/// convex like the crease it is nearest to); None elsewhere.
/// `dihedral`: #3F signed angles per corner ([`crate::geom::dihedral_angles`]).
pub fn edges_dihedral(mesh: &Mesh, adj: &VertexAdjacency, dihedral: &[f64], min_angle: f64, rings: usize) -> Vec<Option<bool>> {
    let mut out: Vec<Option<bool>> = vec![None; mesh.n_vertices()];
    let mut queue = VecDeque::new();
    let mut depth = vec![u32::MAX; mesh.n_vertices()];
    for c in 0..3 * mesh.n_faces() as u32 {
        let a = dihedral[c as usize];
        if mesh.opposite(c) == NONE || !(a.abs() > min_angle) {
            continue;
        }
        for v in [mesh.corner_vertex(next(c)), mesh.corner_vertex(prev(c))] {
            let v = v as usize;
            if depth[v] == u32::MAX {
                depth[v] = 0;
                out[v] = Some(a > 0.0);
                queue.push_back(v as u32);
            } else if a > 0.0 {
                // On a convex and a concave crease (a corner): convex wins, as the sign of H would.
                out[v] = Some(true);
            }
        }
    }
    while let Some(v) = queue.pop_front() {
        let d = depth[v as usize];
        if d as usize >= rings {
            continue;
        }
        for &u in adj.neighbours(v) {
            if depth[u as usize] == u32::MAX {
                depth[u as usize] = d + 1;
                out[u as usize] = out[v as usize];
                queue.push_back(u);
            }
        }
    }
    out
}
