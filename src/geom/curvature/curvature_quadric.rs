//! Principal curvatures from a least-squares quadric over the two-ring.
//!
//! In a tangent frame at the vertex (normal from the A/d² weights), fit
//! h(x, y) = a x² + b xy + c y² + d x + e y to the two-ring's heights; tilt
//! the frame to the fitted surface's normal and fit again, which removes the
//! first-order bias an estimated normal leaves on irregular meshes. The
//! curvatures are those of the fitted graph at the vertex.

use rayon::prelude::*;

use super::{lift, sym2_eigen, tangent_frame, Curvatures};
use crate::geom::mesh::Mesh;
use crate::geom::normals::{vertex_normals, NormalWeighting};
use crate::geom::vec3::*;

/// The quadric coefficients (a, b, c, d, e) fitted to `pts` (relative to
/// the vertex) in frame (t1, t2, n); None with fewer than 5 points or a
/// singular system.
fn fit(pts: &[V3], t1: V3, t2: V3, n: V3) -> Option<[f64; 5]> {
    if pts.len() < 5 {
        return None;
    }
    let mut ata = nalgebra::Matrix5::<f64>::zeros();
    let mut atb = nalgebra::Vector5::<f64>::zeros();
    for &q in pts {
        let (x, y, z) = (dot(q, t1), dot(q, t2), dot(q, n));
        let row = nalgebra::Vector5::new(x * x, x * y, y * y, x, y);
        ata += row * row.transpose();
        atb += row * z;
    }
    let sol = ata.cholesky()?.solve(&atb);
    Some([sol[0], sol[1], sol[2], sol[3], sol[4]])
}

/// Quadric-fit curvatures of every vertex.
pub fn curvature_quadric(mesh: &Mesh) -> Curvatures {
    let p = mesh.positions();
    let normals0 = vertex_normals(mesh, NormalWeighting::AreaOverDistanceSquared);
    let per_vertex: Vec<(f64, f64, V3, V3, V3)> = (0..mesh.n_vertices() as u32)
        .into_par_iter()
        .map_init(
            || (Vec::new(), Vec::new(), Vec::new()),
            |(ring, ring2, pts): &mut (Vec<u32>, Vec<u32>, Vec<V3>), v| {
                let pv = p[v as usize];
                // Two-ring, without repeats.
                mesh.one_ring(v, ring);
                pts.clear();
                let mut seen: Vec<u32> = Vec::with_capacity(32);
                seen.push(v);
                for &w in ring.iter() {
                    if !seen.contains(&w) {
                        seen.push(w);
                    }
                }
                let first = seen.len();
                for i in 1..first {
                    mesh.one_ring(seen[i], ring2);
                    for &w in ring2.iter() {
                        if !seen.contains(&w) {
                            seen.push(w);
                        }
                    }
                }
                for &w in &seen[1..] {
                    pts.push(sub(p[w as usize], pv));
                }
                let mut n = normals0[v as usize];
                let (mut t1, mut t2) = tangent_frame(n);
                let Some(mut q) = fit(pts, t1, t2, n) else {
                    return (f64::NAN, f64::NAN, t1, t2, n);
                };
                // Tilt to the fitted normal, refit.
                let tilted = normalize(sub(n, add(scale(t1, q[3]), scale(t2, q[4]))));
                if dot(tilted, n) > 0.5 {
                    n = tilted;
                    (t1, t2) = tangent_frame(n);
                    if let Some(q2) = fit(pts, t1, t2, n) {
                        q = q2;
                    }
                }
                let (a, b, c, d, e) = (q[0], q[1], q[2], q[3], q[4]);
                // Fundamental forms of the graph at the origin; curvature
                // positive where it bends away from n (so the second form is negated).
                let (ee, ff, gg) = (1.0 + d * d, d * e, 1.0 + e * e);
                let w = (1.0 + d * d + e * e).sqrt();
                let (l, m, nn) = (-2.0 * a / w, -b / w, -2.0 * c / w);
                let det = ee * gg - ff * ff;
                let h = (ee * nn - 2.0 * ff * m + gg * l) / (2.0 * det);
                let k = (l * nn - m * m) / det;
                let s = (h * h - k).max(0.0).sqrt();
                let (_, _, e1) = sym2_eigen(l, m, nn);
                let (d1, d2) = lift(t1, t2, e1);
                (h + s, h - s, d1, d2, n)
            },
        )
        .collect();
    let mut out = Curvatures::default();
    for (k1, k2, d1, d2, n) in per_vertex {
        out.k1.push(k1);
        out.k2.push(k2);
        out.d1.push(d1);
        out.d2.push(d2);
        out.normals.push(n);
    }
    out
}
