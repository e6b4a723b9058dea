//! Meyer, Desbrun, Schröder and Barr's discrete operators (thesis eq. 3-28,
//! 3-30): mean curvature from the cotangent Laplace–Beltrami operator and
//! Gaussian curvature from the angle deficit, both over the mixed Voronoi
//! area; κ1,2 = H ± √max(H² − K, 0). Principal directions come from a
//! least-squares fit of the edges' normal curvatures (Meyer et al. §5.3).

use rayon::prelude::*;

use super::{lift, sym2_eigen, tangent_frame, Curvatures};
use crate::geom::mesh::{next, prev, Mesh};
use crate::geom::normals::{vertex_normals, NormalWeighting};
use crate::geom::vec3::*;
use crate::geom::voronoi_area::{cot, mixed_area_at};

/// Meyer curvatures of every vertex. Boundary vertices get NaN: the angle
/// deficit is undefined there.
pub fn curvature_meyer(mesh: &Mesh) -> Curvatures {
    let p = mesh.positions();
    let normals = vertex_normals(mesh, NormalWeighting::AreaOverDistanceSquared);
    let per_vertex: Vec<(f64, f64, V3, V3)> = (0..mesh.n_vertices() as u32)
        .into_par_iter()
        .map(|v| {
            let pv = p[v as usize];
            let n = normals[v as usize];
            let (t1, t2) = tangent_frame(n);
            if mesh.is_boundary_vertex(v) {
                return (f64::NAN, f64::NAN, t1, t2);
            }
            let (mut area, mut angles) = (0.0, 0.0);
            let mut lap = [0.0; 3];
            // Normal-curvature fit: Σ w (x², 2xy, y²) ⊗ … = Σ w κ_e (x², 2xy, y²).
            let mut ata = [[0.0; 3]; 3];
            let mut atb = [0.0; 3];
            for c in mesh.corners_around(v) {
                let (pa, pb) = (p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize]);
                area += mixed_area_at(pv, pa, pb);
                angles += angle(sub(pa, pv), sub(pb, pv));
                let cot_at_b = cot(sub(pv, pb), sub(pa, pb));
                let cot_at_a = cot(sub(pv, pa), sub(pb, pa));
                lap = add(lap, add(scale(sub(pv, pa), cot_at_b), scale(sub(pv, pb), cot_at_a)));
                let e = sub(pa, pv);
                let l2 = dot(e, e);
                let kappa = -2.0 * dot(e, n) / l2;
                let (x, y) = (dot(e, t1), dot(e, t2));
                let tn = (x * x + y * y).max(1e-300);
                let row = [x * x / tn, 2.0 * x * y / tn, y * y / tn];
                for i in 0..3 {
                    for j in 0..3 {
                        ata[i][j] += row[i] * row[j];
                    }
                    atb[i] += row[i] * kappa;
                }
            }
            let h = dot(lap, n) / (4.0 * area);
            let k = (2.0 * std::f64::consts::PI - angles) / area;
            let d = (h * h - k).max(0.0).sqrt();
            let (k1, k2) = (h + d, h - d);
            let dirs = solve3(ata, atb).map(|b| sym2_eigen(b[0], b[1], b[2]).2);
            let (d1, d2) = match dirs {
                Some(e1) => lift(t1, t2, e1),
                None => (t1, t2),
            };
            (k1, k2, d1, d2)
        })
        .collect();
    Curvatures::from_per_vertex(normals, per_vertex)
}

/// Solves a 3×3 system by Cramer's rule; None when singular.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let det = |m: [[f64; 3]; 3]| m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    let d = det(a);
    if d.abs() < 1e-12 * (a[0][0].abs() + a[1][1].abs() + a[2][2].abs()).powi(3).max(1e-300) {
        return None;
    }
    let mut x = [0.0; 3];
    for k in 0..3 {
        let mut m = a;
        for i in 0..3 {
            m[i][k] = b[i];
        }
        x[k] = det(m) / d;
    }
    Some(x)
}
