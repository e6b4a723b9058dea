//! Principal curvatures from a least-squares height quadric over the k-ring
//! (default two).
//!
//! In a tangent frame at the vertex (normal from the A/d² weights, thesis
//! eq. 3-16), fit h(x, y) = a x² + b xy + c y² + d x + e y to the ring's
//! heights; tilt the frame to the fitted surface's normal and fit again,
//! which removes the first-order bias an estimated normal leaves on
//! irregular meshes. The curvatures are those of the fitted graph at the
//! vertex. Biased by the surface's higher-order terms (on a sphere, by
//! about (ring radius / R)²); `curvature_implicit_quadric` removes that.

use super::local_fit::{curvature_at_origin, local_coordinates, monomials};
use super::{tangent_frame, Curvatures};
use crate::geom::mesh::{k_ring, KRingScratch, Mesh, VertexAdjacency};
use crate::geom::normals::{vertex_normals, NormalWeighting};
use crate::geom::small_lsq::NormalEquations;
use crate::geom::vec3::*;

/// Column-independence threshold (relative Cholesky pivot).
const PIVOT: f64 = 1e-14;

/// The height quadric in frame (t1, t2, n): (a, b, c, d, e, 0, 0, 0) in
/// coordinates divided by the returned scale; None when singular.
fn fit(p: &[V3], pv: V3, nb: &[u32], t1: V3, t2: V3, n: V3, xyz: &mut Vec<[f64; 3]>) -> Option<([f64; 8], f64)> {
    let s = local_coordinates(p, pv, nb, t1, t2, n, xyz);
    let mut ne = NormalEquations::<5>::new();
    for &[x, y, z] in xyz.iter() {
        ne.add(&monomials(x, y), z);
    }
    let h = ne.solve(PIVOT)?;
    Some(([h[0], h[1], h[2], h[3], h[4], 0.0, 0.0, 0.0], s))
}

/// Quadric-fit curvatures of every vertex over its `rings`-ring (default 2).
pub fn curvature_quadric(mesh: &Mesh, rings: usize) -> Curvatures {
    let p = mesh.positions();
    let (normals0, adj) = rayon::join(|| vertex_normals(mesh, NormalWeighting::AreaOverDistanceSquared), || VertexAdjacency::of(mesh));
    Curvatures::per_vertex_in_large_tasks(
        mesh.n_vertices(),
        || (KRingScratch::default(), Vec::new(), Vec::new()),
        |(scratch, nb, xyz): &mut (KRingScratch, Vec<u32>, Vec<[f64; 3]>), v| {
            let pv = p[v];
            k_ring(&adj, v as u32, rings, 5, scratch, nb);
            let mut nrm = normals0[v];
            let (mut t1, mut t2) = tangent_frame(nrm);
            let Some((mut q, mut s)) = fit(p, pv, nb, t1, t2, nrm, xyz) else {
                return (f64::NAN, f64::NAN, t1, t2, nrm);
            };
            // Tilt to the fitted normal, refit.
            let tilted = normalize(sub(nrm, add(scale(t1, q[3]), scale(t2, q[4]))));
            if dot(tilted, nrm) > 0.5 {
                let (u1, u2) = tangent_frame(tilted);
                if let Some(refit) = fit(p, pv, nb, u1, u2, tilted, xyz) {
                    (q, s) = refit;
                    (nrm, t1, t2) = (tilted, u1, u2);
                }
            }
            let (c1, c2, e1, nl) = curvature_at_origin(&q);
            let to_world = |u: V3| add(add(scale(t1, u[0]), scale(t2, u[1])), scale(nrm, u[2]));
            let nw = normalize(to_world(nl));
            let dir = normalize(to_world(e1));
            (c1 / s, c2 / s, dir, cross(nw, dir), nw)
        },
    )
}
