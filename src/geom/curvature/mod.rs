//! Discrete principal curvatures per vertex (thesis chapter 3).
//!
//! Every estimator returns κ1 ≥ κ2 and the principal directions, with the
//! sign convention of the CAD ground truth: positive where the surface
//! bends away from its outward normal (a sphere of radius R: 1/R, 1/R).
//! Methods, one file each:
//! - [`curvature_zhao`]: the thesis' weighted tensor over the mixed Voronoi region (eq. 3-33, 3-34);
//! - [`curvature_csm`]: Cohen-Steiner–Morvan's normal-cycle tensor (eq. 3-32), with the region
//!   measured consistently, so no correction factor (docs/curvature-csm-factor.md);
//! - [`curvature_meyer`]: Meyer et al.'s cotangent mean curvature and angle-deficit Gaussian
//!   curvature (eq. 3-28, 3-30);
//! - [`curvature_quadric`]: a least-squares height quadric over the two-ring in a frame refined
//!   by a second fit;
//! - [`curvature_implicit_quadric`]: a local implicit quadric over the two-ring, exact on every
//!   quadric surface (plane, sphere, cylinder, cone) whatever the tessellation; the default.

pub mod curvature_csm;
pub mod curvature_implicit_quadric;
pub mod curvature_meyer;
pub mod curvature_quadric;
pub mod curvature_zhao;
pub(crate) mod local_fit;
pub mod shape_index;

use super::vec3::*;

/// Per-vertex principal curvatures and directions (#V each).
#[derive(Debug, Clone, Default)]
pub struct Curvatures {
    /// κ1 ≥ κ2, in 1/(input length unit).
    pub k1: Vec<f64>,
    pub k2: Vec<f64>,
    /// Unit principal directions (tangent), in the mesh frame.
    pub d1: Vec<V3>,
    pub d2: Vec<V3>,
    /// The unit vertex normals the estimate used.
    pub normals: Vec<V3>,
}

impl Curvatures {
    /// Gathers per-vertex `(k1, k2, d1, d2)` results, in vertex order.
    pub(crate) fn from_per_vertex(normals: Vec<V3>, per_vertex: Vec<(f64, f64, V3, V3)>) -> Self {
        let mut out = Curvatures { normals, ..Default::default() };
        for (k1, k2, d1, d2) in per_vertex {
            out.k1.push(k1);
            out.k2.push(k2);
            out.d1.push(d1);
            out.d2.push(d2);
        }
        out
    }

    /// Every vertex's (κ1, κ2, d1, d2, normal) from `fit(scratch, v)`, for
    /// `n` vertices, in parallel in few, large tasks: each task's scratch
    /// (from `init`) holds a #V mark array for its k-rings, so many small
    /// tasks would each allocate and clear one.
    pub(crate) fn per_vertex_in_large_tasks<S>(n: usize, init: impl Fn() -> S + Sync + Send, fit: impl Fn(&mut S, usize) -> (f64, f64, V3, V3, V3) + Sync + Send) -> Self {
        Self::per_vertex_in_tasks(n, n / (8 * rayon::current_num_threads()).max(1) + 1, init, fit)
    }

    /// As [`Self::per_vertex_in_large_tasks`], with tasks of at least
    /// `min_len` vertices (1: rayon's own split, for a small scratch).
    pub(crate) fn per_vertex_in_tasks<S>(n: usize, min_len: usize, init: impl Fn() -> S + Sync + Send, fit: impl Fn(&mut S, usize) -> (f64, f64, V3, V3, V3) + Sync + Send) -> Self {
        use rayon::prelude::*;
        let mut out = Curvatures { k1: vec![0.0; n], k2: vec![0.0; n], d1: vec![[0.0; 3]; n], d2: vec![[0.0; 3]; n], normals: vec![[0.0; 3]; n] };
        (&mut out.k1[..], &mut out.k2[..], &mut out.d1[..], &mut out.d2[..], &mut out.normals[..]).into_par_iter().enumerate().with_min_len(min_len).for_each_init(init, |s, (v, (k1, k2, d1, d2, nv))| {
            (*k1, *k2, *d1, *d2, *nv) = fit(s, v);
        });
        out
    }
}

/// The estimators `geom curvature --method` accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Zhao,
    Csm,
    Meyer,
    Quadric,
    ImplicitQuadric,
}

impl Method {
    pub fn name(self) -> &'static str {
        match self {
            Method::Zhao => "zhao",
            Method::Csm => "csm",
            Method::Meyer => "meyer",
            Method::Quadric => "quadric",
            Method::ImplicitQuadric => "implicit-quadric",
        }
    }
}

/// Estimator parameters (recorded with every run).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Params {
    /// Neighbourhood of the fitting estimators (`quadric`,
    /// `implicit-quadric`), in rings; the tensor and cotangent methods
    /// always use the mixed Voronoi region of the one-ring.
    pub rings: usize,
}

impl Default for Params {
    fn default() -> Self {
        Params { rings: 2 }
    }
}

impl Method {
    /// Whether the estimator reads `Params::rings`.
    pub fn uses_rings(self) -> bool {
        matches!(self, Method::Quadric | Method::ImplicitQuadric)
    }
}

/// Runs one estimator with the default parameters.
pub fn estimate(mesh: &super::mesh::Mesh, method: Method) -> Curvatures {
    estimate_with(mesh, method, Params::default())
}

/// Runs one estimator.
pub fn estimate_with(mesh: &super::mesh::Mesh, method: Method, params: Params) -> Curvatures {
    match method {
        Method::Zhao => curvature_zhao::curvature_zhao(mesh),
        Method::Csm => curvature_csm::curvature_csm(mesh),
        Method::Meyer => curvature_meyer::curvature_meyer(mesh),
        Method::Quadric => curvature_quadric::curvature_quadric(mesh, params.rings),
        Method::ImplicitQuadric => curvature_implicit_quadric::curvature_implicit_quadric(mesh, params.rings),
    }
}

/// An orthonormal tangent frame (t1, t2) for unit normal `n`.
pub(crate) fn tangent_frame(n: V3) -> (V3, V3) {
    let a = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let t1 = normalize(cross(n, a));
    (t1, cross(n, t1))
}

/// Eigen-decomposition of the symmetric 2×2 [[a, b], [b, c]]: (λ1 ≥ λ2, unit eigenvector of λ1).
pub(crate) fn sym2_eigen(a: f64, b: f64, c: f64) -> (f64, f64, [f64; 2]) {
    let m = 0.5 * (a + c);
    let d = (0.25 * (a - c) * (a - c) + b * b).sqrt();
    let (l1, l2) = (m + d, m - d);
    let v = if b.abs() > 1e-300 {
        [l1 - c, b]
    } else if a >= c {
        [1.0, 0.0]
    } else {
        [0.0, 1.0]
    };
    let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
    (l1, l2, [v[0] / n, v[1] / n])
}

/// Directions in 3D from a 2D eigenvector in frame (t1, t2): (along, across).
pub(crate) fn lift(t1: V3, t2: V3, e: [f64; 2]) -> (V3, V3) {
    let d = normalize(add(scale(t1, e[0]), scale(t2, e[1])));
    let o = normalize(add(scale(t1, -e[1]), scale(t2, e[0])));
    (d, o)
}
