//! Cohen-Steiner and Morvan's normal-cycle curvature tensor (thesis eq. 3-32):
//! T = (1/|B|) Σ_e β(e) |e ∩ B| ē ēᵀ, whose eigenvalues are the principal
//! curvatures with the eigenvectors swapped (the largest eigenvalue belongs to
//! the direction of least curvature).
//!
//! The region B is the vertex's mixed Voronoi cell: it meets each incident
//! edge over half its length, and nothing else. Measured that way no
//! correction factor is needed; docs/curvature-csm-factor.md shows where
//! the thesis' factor 1.5 comes from (full edge lengths over the one-ring's
//! area, which is three Voronoi cells: (1/2)/(1/3) = 1.5 short).

use rayon::prelude::*;

use super::{lift, sym2_eigen, tangent_frame, Curvatures};
use crate::geom::mesh::{next, prev, Mesh, NONE};
use crate::geom::normals::{face_normals, vertex_normals, NormalWeighting};
use crate::geom::vec3::*;
use crate::geom::voronoi_area::mixed_voronoi_areas;

/// Per incident interior edge of `v`: (unit edge vector, signed dihedral β, length, face normals).
pub(crate) fn incident_edges(mesh: &Mesh, fnormals: &[V3], v: u32, mut f: impl FnMut(V3, f64, f64, V3, V3)) {
    let p = mesh.positions();
    let pv = p[v as usize];
    for c in mesh.corners_around(v) {
        // Edge (v, a) with a the next vertex; the face across it holds opposite(prev(c)).
        let o = mesh.opposite(prev(c));
        if o == NONE {
            continue;
        }
        let a = p[mesh.corner_vertex(next(c)) as usize];
        let x = p[mesh.corner_vertex(o) as usize];
        let (n1, n2) = (fnormals[(c / 3) as usize], fnormals[(o / 3) as usize]);
        let e = sub(a, pv);
        let len = norm(e);
        let mut beta = angle(n1, n2);
        // Convex (bending away from the normals) when the far vertex lies below face 1.
        if dot(sub(x, pv), n1) > 0.0 {
            beta = -beta;
        }
        f(scale(e, 1.0 / len), beta, len, n1, n2);
    }
}

/// How the region B of eq. 3-32 is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Region {
    /// The mixed Voronoi cell: half of each incident edge, the cell's area.
    Voronoi,
    /// Incident edges at full length over the one-ring's area: the
    /// bookkeeping that makes the thesis need its factor 1.5 (kept to measure it).
    OneRingFullEdges,
}

/// The tensor estimate; `weighted` applies the thesis' λ_e (eq. 3-34).
pub(crate) fn tensor_curvatures(mesh: &Mesh, weighted: bool) -> Curvatures {
    tensor_curvatures_in(mesh, weighted, Region::Voronoi)
}

/// Cohen-Steiner–Morvan with a chosen region bookkeeping (for the factor study).
pub fn curvature_csm_with_region(mesh: &Mesh, region: Region) -> Curvatures {
    tensor_curvatures_in(mesh, false, region)
}

fn tensor_curvatures_in(mesh: &Mesh, weighted: bool, region: Region) -> Curvatures {
    let fnormals = face_normals(mesh);
    let vnormals = vertex_normals(mesh, NormalWeighting::AreaOverDistanceSquared);
    let areas = mixed_voronoi_areas(mesh);
    let per_vertex: Vec<(f64, f64, V3, V3)> = (0..mesh.n_vertices() as u32)
        .into_par_iter()
        .map_init(Vec::new, |edges: &mut Vec<(f64, f64, f64, f64)>, v| {
            let n = vnormals[v as usize];
            let (t1, t2) = tangent_frame(n);
            // Collect (x, y, β·|e|/2, θ_e) per edge; weights need the sum of θ.
            edges.clear();
            let mut count = 0usize;
            let mut theta_sum = 0.0;
            let (mut ta, mut tb, mut tc) = (0.0, 0.0, 0.0);
            incident_edges(mesh, &fnormals, v, |e, beta, len, n1, n2| {
                let (x, y) = (dot(e, t1), dot(e, t2));
                let w = match region {
                    Region::Voronoi => beta * len / 2.0,
                    Region::OneRingFullEdges => beta * len,
                };
                if weighted {
                    let theta = angle(n, normalize(add(n1, n2)));
                    theta_sum += theta;
                    edges.push((x, y, w, theta));
                } else {
                    ta += w * x * x;
                    tb += w * x * y;
                    tc += w * y * y;
                }
                count += 1;
            });
            if weighted {
                // λ_e = θ_e / Σθ (eq. 3-34), scaled by the edge count so that the
                // weights average 1 and the estimate keeps Cohen-Steiner's scale.
                let k = edges.len();
                for &(x, y, w, theta) in edges.iter() {
                    let lambda = if theta_sum > 1e-15 { k as f64 * theta / theta_sum } else { 1.0 };
                    ta += lambda * w * x * x;
                    tb += lambda * w * x * y;
                    tc += lambda * w * y * y;
                }
            }
            let area = match region {
                Region::Voronoi => areas[v as usize],
                Region::OneRingFullEdges => one_ring_area(mesh, v),
            };
            if count == 0 || area <= 0.0 {
                return (f64::NAN, f64::NAN, t1, t2);
            }
            let (l1, l2, e1) = sym2_eigen(ta / area, tb / area, tc / area);
            let (dir_l1, dir_l2) = lift(t1, t2, e1);
            // Swapped: the largest eigenvalue's eigenvector is the least-curved direction.
            (l1, l2, dir_l2, dir_l1)
        })
        .collect();
    Curvatures::from_per_vertex(vnormals, per_vertex)
}

/// Cohen-Steiner–Morvan curvatures of every vertex.
pub fn curvature_csm(mesh: &Mesh) -> Curvatures {
    tensor_curvatures(mesh, false)
}

/// Sum of the areas of the faces around `v`.
fn one_ring_area(mesh: &Mesh, v: u32) -> f64 {
    let p = mesh.positions();
    mesh.corners_around(v)
        .map(|c| {
            let (a, b) = (p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize]);
            0.5 * norm(cross(sub(a, p[v as usize]), sub(b, p[v as usize])))
        })
        .sum()
}
