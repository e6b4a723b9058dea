//! Principal curvatures from a local implicit quadric fitted to the k-ring
//! (default two):
//! exact wherever the surface is a quadric (plane, sphere, cylinder, cone,
//! the saddle z = (x² − y²)/2R), whatever the tessellation.
//!
//! Why: a height-function quadric h = a x² + b xy + c y² + d x + e y, fitted
//! by least squares (`curvature_quadric`), is biased by the surface's
//! higher-order terms — on a sphere z = r²/2R + r⁴/8R³ + …, and the r⁴ part
//! leaks into a, c by an amount that depends on how the ring is sampled.
//! Machined parts are mostly quadrics, and every quadric surface through the
//! origin can be written as
//!
//!   z = a x² + b xy + c y² + d x + e y + f z² + g xz + h yz,        (1)
//!
//! so fitting (1) has a zero-residual solution on them. Using the measured z
//! inside the regressors (z², xz, yz) would regress z on itself (an
//! errors-in-variables trap that fits noise), so the regressors use ẑ, the
//! current fit's prediction at (x, y): start from the height quadric, refit
//! (1) with ẑ until the error left is negligible (`CONVERGED`). The exact surface is a fixed point of that iteration, and
//! each pass leaves about the square of the relative change it made.
//! On noisy data the extra terms only fit noise (measured: RMS errors in the
//! thousands of percent at σ = 2 % of the edge), so (1) is kept only where
//! it explains what the height quadric could not: its residual sum of
//! squares at most `ACCEPT_RATIO` of the height fit's. Elsewhere the vertex
//! gets the height quadric, as `curvature_quadric` would.
//!
//! Curvature of F(x, y, z) = (1) − z = 0 at the origin: with N = −∇F/|∇F|
//! (the side of the input normal) and an orthonormal tangent basis (u1, u2),
//! II_ij = −u_iᵀ ∇²F u_j / |∇F|; its eigenpairs are κ1 ≥ κ2 and the
//! principal directions. The fitted N is also a better vertex normal than
//! the averaged ones, and is returned as such.
//!
//! Fallbacks (counted nowhere, visible as the height fit's result): where the
//! z-regressors vanish or are collinear with the others (a plane, a ring on
//! two circles) the height quadric is kept; with fewer than 5 neighbours the
//! vertex gets NaN.

use super::local_fit::{curvature_at_origin, local_coordinates, monomials};
use super::{tangent_frame, Curvatures};
use crate::geom::mesh::{k_ring, KRingScratch, Mesh, VertexAdjacency};
use crate::geom::normals::{vertex_normals, NormalWeighting};
use crate::geom::small_lsq::{solve_bordered, Cholesky, NormalEquations};
use crate::geom::vec3::*;

/// At most this many refits of (1) after the height quadric. The next one
/// runs only while the error it would remove is above `CONVERGED`
/// (relative): a refit shrinks the error by about ρ = (ring radius × κ)²,
/// so what remains after a refit that changed the curvature terms by δ
/// (relative) is about δ·ρ. Measured: one refit on million-vertex meshes,
/// up to six on coarse ones such as 24-segment holes; none after a refit
/// that explained too little to be kept (noise).
const MAX_PASSES: usize = 6;
const CONVERGED: f64 = 1e-9;
/// The implicit fit replaces the height fit only when its residual sum of
/// squares is at most this fraction of the height fit's.
const ACCEPT_RATIO: f64 = 0.25;
/// Points wanted in the neighbourhood: one more ring is added below this.
const MIN_POINTS: usize = 12;

/// Predicted height of (1) at (x, y), starting from `z0` (one fixed-point
/// step of z = q / (1 − g x − h y − f z)).
#[inline(always)]
fn predict(q: &[f64; 8], x: f64, y: f64, z0: f64) -> f64 {
    let quad = q[0] * x * x + q[1] * x * y + q[2] * y * y + q[3] * x + q[4] * y;
    let den = 1.0 - q[6] * x - q[7] * y - q[5] * z0;
    if den.abs() > 1e-6 {
        quad / den
    } else {
        z0
    }
}

/// Column-independence threshold of the fits (relative Cholesky pivot):
/// about a condition number of 1e7 after equilibration.
const PIVOT: f64 = 1e-14;

/// Fits one vertex: (κ1, κ2, d1, d2, n) in the mesh frame.
fn fit_vertex(mesh: &Mesh, adj: &VertexAdjacency, v: u32, rings: usize, n0: V3, s: &mut Scratch) -> (f64, f64, V3, V3, V3) {
    let p = mesh.positions();
    let pv = p[v as usize];
    k_ring(adj, v, rings, MIN_POINTS, &mut s.ring, &mut s.nb);
    let (t1, t2) = tangent_frame(n0);
    let nan = (f64::NAN, f64::NAN, t1, t2, n0);
    if s.nb.len() < 5 {
        return nan;
    }
    let scale_s = local_coordinates(p, pv, &s.nb, t1, t2, n0, &mut s.xyz);
    // Height quadric; its normal equations are the top-left block of (1)'s.
    let mut height = NormalEquations::<5>::new();
    for &[x, y, z] in &s.xyz {
        height.add(&monomials(x, y), z);
    }
    let Some(fa) = Cholesky::factor(&height.ata, PIVOT) else { return nan };
    let h = fa.backward(&fa.forward(&height.atb));
    let mut q = [h[0], h[1], h[2], h[3], h[4], 0.0, 0.0, 0.0];
    s.zhat.clear();
    let mut height_residual = 0.0;
    for &[x, y, z] in &s.xyz {
        let zh = h[0] * x * x + h[1] * x * y + h[2] * y * y + h[3] * x + h[4] * y;
        height_residual += (z - zh) * (z - zh);
        s.zhat.push(zh);
    }
    if s.xyz.len() >= 8 && height_residual > 0.0 {
        let mut implicit: Option<[f64; 8]> = None;
        let mut residual = height_residual;
        for _ in 0..MAX_PASSES {
            // Only the border of (1)'s normal equations depends on ẑ.
            let (mut b, mut c, mut rc) = ([[0.0; 5]; 3], [[0.0; 3]; 3], [0.0; 3]);
            for (&[x, y, z], &zh) in s.xyz.iter().zip(&s.zhat) {
                let m = monomials(x, y);
                let r = [zh * zh, x * zh, y * zh];
                for j in 0..3 {
                    for i in 0..5 {
                        b[j][i] += m[i] * r[j];
                    }
                    for k in j..3 {
                        c[j][k] += r[j] * r[k];
                    }
                    rc[j] += r[j] * z;
                }
            }
            let Some((x1, x2)) = solve_bordered(&fa, &b, &c, &height.atb, &rc, PIVOT) else { break };
            let q2 = [x1[0], x1[1], x1[2], x1[3], x1[4], x2[0], x2[1], x2[2]];
            let mut r = 0.0;
            for (zh, &[x, y, z]) in s.zhat.iter_mut().zip(&s.xyz) {
                *zh = predict(&q2, x, y, *zh);
                r += (z - *zh) * (z - *zh);
            }
            let before = implicit.unwrap_or(q);
            implicit = Some(q2);
            residual = r;
            if r > ACCEPT_RATIO * height_residual {
                break; // noise: (1) will not be kept
            }
            // In coordinates scaled to the ring's RMS radius, κ ≈ 2a, 2c.
            let size = q2[..3].iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let change = (0..3).fold(0.0f64, |m, i| m.max((q2[i] - before[i]).abs())) / size.max(1e-300);
            let rho = (2.0 * size).powi(2).min(1.0);
            if change * rho <= CONVERGED || r <= CONVERGED * height_residual {
                break;
            }
        }
        // Model selection: keep (1) only where it explains what the height
        // quadric could not (residual at most ACCEPT_RATIO of it). On a
        // sampled quadric the ratio is ~1e-20; on noise it is ~1, and the
        // extra terms would only fit the noise.
        if let Some(q2) = implicit {
            if residual <= ACCEPT_RATIO * height_residual {
                q = q2;
            }
        }
    }
    let (k1, k2, e1, nl) = curvature_at_origin(&q);
    // Back to the mesh frame; curvature scales with 1/s.
    let to_world = |u: V3| add(add(scale(t1, u[0]), scale(t2, u[1])), scale(n0, u[2]));
    let n = normalize(to_world(nl));
    let d1 = normalize(to_world(e1));
    (k1 / scale_s, k2 / scale_s, d1, cross(n, d1), n)
}

/// Per-thread buffers.
#[derive(Default)]
struct Scratch {
    ring: KRingScratch,
    nb: Vec<u32>,
    xyz: Vec<[f64; 3]>,
    zhat: Vec<f64>,
}

/// Implicit-quadric curvatures of every vertex, fitted over its `rings`-ring
/// (2 is the default; more rings average noise at the cost of resolution).
pub fn curvature_implicit_quadric(mesh: &Mesh, rings: usize) -> Curvatures {
    // The frame only sets the side and the conditioning (the fit is exact in
    // any frame): area weights, because the A/d² weights let one folded
    // sliver with short edges flip a vertex's normal.
    // The adjacency is built in one sequential scan: overlap it with the
    // (parallel) normals.
    let (normals0, adj) = rayon::join(|| vertex_normals(mesh, NormalWeighting::Area), || VertexAdjacency::of(mesh));
    Curvatures::per_vertex_in_large_tasks(mesh.n_vertices(), Scratch::default, |s, v| fit_vertex(mesh, &adj, v as u32, rings, normals0[v], s))
}
