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

use super::{lift, sym2_eigen, tangent_frame, Curvatures};
use crate::geom::mesh::{next, prev, Mesh, NONE};
use crate::geom::normals::face_normals;
use crate::geom::vec3::*;
use crate::geom::voronoi_area::mixed_area_at;

/// Per incident interior edge of `v`: (unit edge vector, signed dihedral β, length, face normals).
#[inline(always)]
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
    let p = mesh.positions();
    let fnormals = face_normals(mesh);
    // One fan walk per vertex gathers everything: the A/d² normal, the
    // region's area and the edge tensor, accumulated in 3D (Σ w ê êᵀ) and
    // projected onto the tangent plane once the normal is known.
    Curvatures::per_vertex_in_tasks(mesh.n_vertices(), 1, Vec::new, |edges: &mut Vec<(V3, f64, V3)>, v| {
        let v = v as u32;
        let pv = p[v as usize];
        let (mut acc_n, mut area) = ([0.0; 3], 0.0);
        let mut t3 = [0.0; 6]; // xx, xy, xz, yy, yz, zz
        edges.clear();
        for c in mesh.corners_around(v) {
            let (pa, pb) = (p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize]);
            let cr = cross(sub(pa, pv), sub(pb, pv));
            let area2 = norm(cr);
            if area2 > 0.0 {
                let g = scale(add(add(pv, pa), pb), 1.0 / 3.0);
                let d2g = dot(sub(g, pv), sub(g, pv));
                acc_n = add(acc_n, scale(cr, 0.5 / d2g)); // (cr/|cr|) · (|cr|/2) / d²
            }
            area += match region {
                Region::Voronoi => mixed_area_at(pv, pa, pb),
                Region::OneRingFullEdges => 0.5 * area2,
            };
        }
        incident_edges(mesh, &fnormals, v, |e, beta, len, n1, n2| {
            let w = match region {
                Region::Voronoi => beta * len / 2.0,
                Region::OneRingFullEdges => beta * len,
            };
            if weighted {
                edges.push((e, w, add(n1, n2)));
            } else {
                add_outer(&mut t3, e, w);
            }
        });
        let n = normalize(acc_n);
        let (t1, t2) = tangent_frame(n);
        if weighted {
            // λ_e = θ_e / Σθ (eq. 3-34), θ_e the angle between the vertex
            // normal and the edge normal, scaled by the edge count so the
            // weights average 1 and the estimate keeps Cohen-Steiner's scale.
            let thetas_sum: f64 = edges.iter().map(|&(_, _, ne)| angle(n, ne)).sum();
            let k = edges.len() as f64;
            for &(e, w, ne) in edges.iter() {
                let lambda = if thetas_sum > 1e-15 { k * angle(n, ne) / thetas_sum } else { 1.0 };
                add_outer(&mut t3, e, lambda * w);
            }
        }
        let count = mesh.corners_around(v).next().is_some();
        if !count || area <= 0.0 {
            return (f64::NAN, f64::NAN, t1, t2, n);
        }
        let (ta, tb, tc) = (quad_form(&t3, t1, t1), quad_form(&t3, t1, t2), quad_form(&t3, t2, t2));
        let (l1, l2, e1) = sym2_eigen(ta / area, tb / area, tc / area);
        let (dir_l1, dir_l2) = lift(t1, t2, e1);
        // Swapped: the largest eigenvalue's eigenvector is the least-curved direction.
        (l1, l2, dir_l2, dir_l1, n)
    })
}

/// t3 += w e eᵀ (upper triangle: xx, xy, xz, yy, yz, zz).
#[inline(always)]
fn add_outer(t3: &mut [f64; 6], e: V3, w: f64) {
    t3[0] += w * e[0] * e[0];
    t3[1] += w * e[0] * e[1];
    t3[2] += w * e[0] * e[2];
    t3[3] += w * e[1] * e[1];
    t3[4] += w * e[1] * e[2];
    t3[5] += w * e[2] * e[2];
}

/// uᵀ T v for the symmetric T stored as in [`add_outer`].
#[inline(always)]
fn quad_form(t: &[f64; 6], u: V3, v: V3) -> f64 {
    let tv = [t[0] * v[0] + t[1] * v[1] + t[2] * v[2], t[1] * v[0] + t[3] * v[1] + t[4] * v[2], t[2] * v[0] + t[4] * v[1] + t[5] * v[2]];
    dot(u, tv)
}

/// Cohen-Steiner–Morvan curvatures of every vertex.
pub fn curvature_csm(mesh: &Mesh) -> Curvatures {
    tensor_curvatures(mesh, false)
}
