//! Overlapping alignment (thesis section 4.4.3, eq. 4-9 to 4-11): refine a
//! principal pose on correspondences chosen by local shape, then estimate
//! the minimal overlap proportions ξ0 = N_C / N_S and ξ1 = N_C / N_M.
//!
//! Feature distance (eq. 4-9): d_F = |c_p − c_q| when the surface types of p
//! and q agree, ∞ otherwise. Two deviations, both forced by point clouds:
//!
//! - A cloud's normals have no sign, and flipping a normal negates the shape
//!   index, so the surface type is compared up to that sign: the ten types
//!   of table 3-1 fold into six classes (plane, and |type| 0–4: saddle …
//!   cap/cup).
//! - The threshold th_dF is relative, |c_p − c_q| ≤ th · max(c_p, c_q): the
//!   thesis' absolute [1e-7, 1e-3] assumes noise-free mesh curvature at its
//!   scale, while k-NN curvature of a scan with 0.01 mm noise is itself
//!   uncertain by ~0.02 /mm. Plane points (curvedness below the clouds'
//!   noise level) match plane points.
//!
//! Ψ(p), the model points within the feature threshold, is searched among
//! the `CANDIDATES` Euclidean nearest model points of the moved scene point
//! (k-d tree), nearest first, instead of over all N_M points: the thesis'
//! rule takes the Euclidean nearest of Ψ(p), so a match farther than the
//! 32nd neighbour only matters far from the basin, where the pose is wrong
//! anyway. Pairs are solved by Horn's quaternion (section 4.5.4).

use super::rigid::{fit_rigid_quaternion, Rigid};
use super::Prepared;
use rayon::prelude::*;

use crate::geom::vec3::*;

/// Euclidean candidates searched for a feature match per scene point.
pub const CANDIDATES: usize = 32;

/// Parameters of the overlapping alignment (recorded with the run).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct OverlapParams {
    /// th_dF, relative to the larger curvedness of the two points.
    pub threshold: f64,
    /// Iterations (the thesis: "normally less than 10").
    pub iterations: usize,
}

impl Default for OverlapParams {
    fn default() -> Self {
        OverlapParams { threshold: 0.3, iterations: 10 }
    }
}

/// The sign-free surface class of a point (5 plane, else |table 3-1 type|)
/// and its curvedness, read from the set's local shape when asked for, so
/// only the points a match looks at have theirs computed.
#[derive(Debug, Clone, Copy)]
pub struct Features {
    /// Curvedness below which a point is plane.
    pub plane: f64,
}

impl Features {
    /// (class, curvedness) of point `i` of `p`; class `u8::MAX` (never
    /// matches) where the local fit failed.
    #[inline]
    pub fn at(&self, p: &Prepared, i: usize) -> (u8, f32) {
        let shape = p.shape_at(i);
        let c = shape.curvedness();
        let s = shape.abs_shape_index;
        let k = if !(c.is_finite() && s.is_finite()) {
            u8::MAX
        } else if c < self.plane {
            5
        } else {
            // |s| in bins of width 1/4 centred on 0, 1/4, …, 1 (eq. 5-4 folded).
            ((s * 4.0 + 0.5).floor() as i64).clamp(0, 4) as u8
        };
        (k, c as f32)
    }
}

/// The plane level of two clouds: 1.5 × the smaller median curvedness (the
/// k-NN curvature noise of the flat majority on a machined part).
pub fn plane_level(a: &Prepared, b: &Prepared) -> f64 {
    let median = |p: &Prepared| {
        let step = (p.points.len() / 2000).max(1);
        let idx: Vec<usize> = p.input_strided(step).collect();
        let mut v: Vec<f64> = idx.par_iter().map(|&i| p.shape_at(i).curvedness()).filter(|c| c.is_finite()).collect();
        if v.is_empty() {
            return 0.0;
        }
        let mid = v.len() / 2;
        *v.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    1.5 * median(a).min(median(b))
}

/// Result of the overlapping alignment.
#[derive(Debug, Clone, Copy)]
pub struct OverlapOutcome {
    pub transform: Rigid,
    /// Minimal overlap proportion of the scene, eq. 4-10.
    pub xi0: f64,
    /// Of the model, eq. 4-11.
    pub xi1: f64,
    /// RMS pair distance at the last iteration.
    pub rmse: f64,
}

/// The feature-matched pair of scene point `q` (already moved), if any:
/// the Euclidean-nearest candidate within the feature threshold.
fn feature_match(q: &V3, fs: (u8, f32), model: &Prepared, fm: &Features, th: f64, bound2: Option<f64>, buf: &mut Vec<(u32, f64)>) -> Option<(u32, f64)> {
    if fs.0 == u8::MAX {
        return None;
    }
    let matches = |&(j, _): &(u32, f64)| {
        let (class, c) = fm.at(model, j as usize);
        class == fs.0 && (fs.0 == 5 || ((fs.1 - c).abs() as f64) <= th * fs.1.max(c) as f64)
    };
    // The first few nearest are the head of the `CANDIDATES` nearest, so a
    // match among them is the match among all: most points (the plane
    // majority) match at once, and a search for 4 costs less than one for
    // 32. (Whole command on views 3 → 1: 5.55–5.81 s against 5.88–6.07 s
    // without; within this machine's noise.)
    for k in [FIRST_CANDIDATES, CANDIDATES] {
        match bound2 {
            Some(r2) => model.tree.nearest_k_within(q, k, r2, buf),
            None => model.tree.nearest_k(q, k, buf),
        }
        if let Some(hit) = buf.iter().copied().find(matches) {
            return Some(hit);
        }
        if buf.len() < k {
            // The ball holds no more points.
            return None;
        }
    }
    None
}

/// Nearest candidates tried before all `CANDIDATES`.
const FIRST_CANDIDATES: usize = 4;

/// Refines `init` on the feature-matched pairs of every `step`-th scene
/// point. Pairs farther than 3 × their median distance are left out of the
/// solve, and the next pass searches only within that distance. (Not in the
/// thesis: a partial view's points outside the overlap still find a
/// same-type point somewhere, and would drag the pose.)
pub fn overlap_alignment(scene: &Prepared, fs: &Features, model: &Prepared, fm: &Features, init: Rigid, step: usize, p: &OverlapParams) -> Option<OverlapOutcome> {
    let mut t = init;
    let mut buf = Vec::new();
    let mut rmse = f64::NAN;
    // After the first pass, matches beyond the previous pass's cut would be
    // left out of the solve anyway: search only that ball (a search from a
    // far-off pose otherwise walks much of the tree).
    let mut bound2: Option<f64> = None;
    for _ in 0..p.iterations.max(1) {
        let mut pairs: Vec<(V3, V3, f64)> = Vec::new();
        for i in scene.input_strided(step) {
            let q = t.apply(scene.points[i]);
            if let Some((j, d2)) = feature_match(&q, fs.at(scene, i), model, fm, p.threshold, bound2, &mut buf) {
                pairs.push((q, model.points[j as usize], d2));
            }
        }
        if pairs.len() < 6 {
            return None;
        }
        let mut d: Vec<f64> = pairs.iter().map(|x| x.2).collect();
        let mid = d.len() / 2;
        let cut = 9.0 * *d.select_nth_unstable_by(mid, f64::total_cmp).1;
        pairs.retain(|x| x.2 <= cut.max(1e-300));
        bound2 = Some(cut.max(1e-300));
        let (src, dst): (Vec<V3>, Vec<V3>) = pairs.iter().map(|x| (x.0, x.1)).unzip();
        let step_t = fit_rigid_quaternion(&src, &dst)?;
        t = step_t.after(&t);
        rmse = (src.iter().zip(&dst).map(|(s, d)| { let r = sub(step_t.apply(*s), *d); dot(r, r) }).sum::<f64>() / src.len() as f64).sqrt();
        if step_t.angle_deg() < 1e-3 && norm(step_t.t) < 1e-3 * model.spacing {
            break;
        }
    }
    // N_C: scene points whose feature match lies within 3 model spacings.
    let reach2 = (3.0 * model.spacing).powi(2);
    let (mut nc, mut ns) = (0usize, 0usize);
    for i in scene.input_strided(step) {
        ns += 1;
        let q = t.apply(scene.points[i]);
        if feature_match(&q, fs.at(scene, i), model, fm, p.threshold, Some(reach2), &mut buf).is_some() {
            nc += 1;
        }
    }
    let xi0 = nc as f64 / ns.max(1) as f64;
    let xi1 = (xi0 * scene.points.len() as f64 / model.points.len().max(1) as f64).min(1.0);
    Some(OverlapOutcome { transform: t, xi0, xi1, rmse })
}
