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
//! The thesis takes the Euclidean nearest of Ψ(p), the model points within
//! the feature threshold, by a scan of all N_M points. Here the starts
//! search a [`ClassIndex`]: one k-d tree per surface class, so a plane
//! point's match is the nearest plane point of the model, and a curved
//! point's the nearest of the `CANDIDATES` nearest points of its class
//! whose curvedness is within the threshold. (Before, Ψ(p) was searched
//! among the `CANDIDATES` nearest model points of any class: from a
//! far-off start that k-nearest search walked most of the tree, and a
//! point with no same-class point among them went unmatched; the one pass
//! that measures ξ0 and ξ1 at the chosen pose, within 3 model spacings,
//! still matches so.) Pairs are solved by Horn's quaternion (section
//! 4.5.4).

use super::rigid::{fit_rigid_quaternion, Rigid};
use super::Prepared;
use crate::geom::kdtree::KdTree;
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

/// A model's points split by surface class ([`Features::at`]), a k-d tree
/// for each class: a scene point's feature match is then searched among
/// the model points of its own class only, nearest first, as the thesis
/// defines it (the Euclidean nearest of Ψ(p)), instead of among the
/// `CANDIDATES` nearest model points of any class. From a far-off start
/// those candidates came from a k-nearest search that walked most of the
/// tree: the 24 starts of the pump-cover views 1 → 2 took 2.4–2.7 s, 0.75 s
/// by class.
///
/// Over every `step`-th model point (input order), at most
/// `CLASS_INDEX_POINTS`: the index needs every indexed point's local
/// shape, and the starts only propose poses, which the tiers after them
/// refine on the whole model.
pub struct ClassIndex {
    /// Per class 0–5; None for a class no indexed point has.
    classes: Vec<Option<ClassTree>>,
}

/// The indexed model points of one class: their tree, and per tree item
/// its position in the model's stored points and its curvedness.
struct ClassTree {
    tree: KdTree,
    ids: Vec<u32>,
    curvedness: Vec<f32>,
}

/// Largest number of model points a [`ClassIndex`] holds.
pub const CLASS_INDEX_POINTS: usize = 65_536;

impl ClassIndex {
    pub fn new(model: &Prepared, fm: &Features) -> Self {
        let step = model.points.len().div_ceil(CLASS_INDEX_POINTS).max(1);
        let idx: Vec<usize> = model.input_strided(step).collect();
        let feats: Vec<(u8, f32)> = idx.par_iter().map(|&j| fm.at(model, j)).collect();
        let classes = (0..6u8)
            .into_par_iter()
            .map(|c| {
                let (ids, curvedness): (Vec<u32>, Vec<f32>) = idx.iter().zip(&feats).filter(|(_, f)| f.0 == c).map(|(&j, f)| (j as u32, f.1)).unzip();
                if ids.is_empty() {
                    return None;
                }
                let pts: Vec<V3> = ids.iter().map(|&j| model.points[j as usize]).collect();
                Some(ClassTree { tree: KdTree::build(&pts), ids, curvedness })
            })
            .collect();
        ClassIndex { classes }
    }
}

/// The plane level of two clouds: 1.5 × the smaller median curvedness (the
/// k-NN curvature noise of the flat majority on a machined part); when
/// both medians are below a radius of a million times the larger cloud's
/// size, that radius. (Two exact planes have medians of rounding, 1e-17 or
/// 0: no point was below 1.5 × it, each fell into a shape-index bin by its
/// rounding, and none matched another's curvedness within 0.3 × 1e-17, so a
/// plane onto a turned copy of itself found no pairs and failed with "no
/// overlap". The floor is for that case only: a scan onto exact CAD samples
/// keeps 1.5 × the samples' median, as the partial-scene starts were
/// measured with; the floor there put three of the nine CAD halves on
/// their twin with no note.)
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
    let (ma, mb) = (median(a), median(b));
    let flat = 1e-6 / a.size.max(b.size).max(1e-300);
    if 1.5 * ma.max(mb) < flat {
        return flat;
    }
    1.5 * ma.min(mb)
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

/// [`feature_match`] by class: the nearest model point of the scene
/// point's class (plane points), or the nearest of the `CANDIDATES`
/// nearest of its class whose curvedness is within the threshold.
fn feature_match_by_class(q: &V3, fs: (u8, f32), index: &ClassIndex, th: f64, bound2: Option<f64>, buf: &mut Vec<(u32, f64)>) -> Option<(u32, f64)> {
    let ClassTree { tree, ids, curvedness } = index.classes.get(fs.0 as usize)?.as_ref()?;
    if fs.0 == 5 {
        let (k, d2) = match bound2 {
            Some(r2) => tree.nearest_within(q, r2)?,
            None => tree.nearest(q),
        };
        return Some((ids[k as usize], d2));
    }
    let matches = |&(k, _): &(u32, f64)| {
        let c = curvedness[k as usize];
        ((fs.1 - c).abs() as f64) <= th * fs.1.max(c) as f64
    };
    for k in [FIRST_CANDIDATES, CANDIDATES] {
        match bound2 {
            Some(r2) => tree.nearest_k_within(q, k, r2, buf),
            None => tree.nearest_k(q, k, buf),
        }
        if let Some(&(k, d2)) = buf.iter().find(|x| matches(x)) {
            return Some((ids[k as usize], d2));
        }
        if buf.len() < k {
            return None;
        }
    }
    None
}

/// Nearest candidates tried before all `CANDIDATES`.
const FIRST_CANDIDATES: usize = 4;

/// Refines `init` on the feature-matched pairs of every `step`-th scene
/// point, each scene point's match searched among the `CANDIDATES` nearest
/// model points of any class (a [`Matcher`] without a [`ClassIndex`]).
/// Pairs farther than 3 × their median distance are left out of the solve,
/// and the next pass searches only within that distance. (Not in the
/// thesis: a partial view's points outside the overlap still find a
/// same-type point somewhere, and would drag the pose.)
pub fn overlap_alignment(scene: &Prepared, fs: &Features, model: &Prepared, fm: &Features, init: Rigid, step: usize, p: &OverlapParams) -> Option<OverlapOutcome> {
    let m = Matcher { scene, fs, model, fm, index: None, step, p };
    let run = m.passes(&OverlapState::at(init), p.iterations.max(1))?;
    let (xi0, xi1) = m.overlap_at(&run.transform);
    Some(OverlapOutcome { transform: run.transform, xi0, xi1, rmse: run.rmse })
}

/// Where a run of the overlapping alignment stands after some passes: its
/// pose and rmse, the squared distance its next pass searches within, and
/// whether its last step was negligible. Passes from a state continue the
/// run exactly as if it had not stopped.
#[derive(Debug, Clone, Copy)]
pub struct OverlapState {
    pub transform: Rigid,
    pub rmse: f64,
    bound2: Option<f64>,
    pub converged: bool,
}

/// The scene sample, the model and how a scene point finds its match.
pub struct Matcher<'a> {
    pub scene: &'a Prepared,
    pub fs: &'a Features,
    pub model: &'a Prepared,
    pub fm: &'a Features,
    pub index: Option<&'a ClassIndex>,
    /// Every `step`-th scene point (input order) is matched.
    pub step: usize,
    pub p: &'a OverlapParams,
}

impl OverlapState {
    /// A run about to start from `t`.
    pub fn at(t: Rigid) -> Self {
        OverlapState { transform: t, rmse: f64::NAN, bound2: None, converged: false }
    }
}

impl Matcher<'_> {
    fn find(&self, q: &V3, f: (u8, f32), bound2: Option<f64>, buf: &mut Vec<(u32, f64)>) -> Option<(u32, f64)> {
        match self.index {
            Some(ix) => feature_match_by_class(q, f, ix, self.p.threshold, bound2, buf),
            None => feature_match(q, f, self.model, self.fm, self.p.threshold, bound2, buf),
        }
    }

    /// Up to `n` more passes from `from` (none if it has converged); None
    /// when a pass finds fewer than 6 pairs or no rigid motion.
    pub fn passes(&self, from: &OverlapState, n: usize) -> Option<OverlapState> {
        let (scene, model) = (self.scene, self.model);
        let mut s = *from;
        let mut buf = Vec::new();
        // After the first pass, matches beyond the previous pass's cut would
        // be left out of the solve anyway: search only that ball (a search
        // from a far-off pose otherwise walks much of the tree).
        for _ in 0..n {
            if s.converged {
                break;
            }
            let mut pairs: Vec<(V3, V3, f64)> = Vec::new();
            for i in scene.input_strided(self.step) {
                let q = s.transform.apply(scene.points[i]);
                if let Some((j, d2)) = self.find(&q, self.fs.at(scene, i), s.bound2, &mut buf) {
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
            s.bound2 = Some(cut.max(1e-300));
            let (src, dst): (Vec<V3>, Vec<V3>) = pairs.iter().map(|x| (x.0, x.1)).unzip();
            let step_t = fit_rigid_quaternion(&src, &dst)?;
            s.transform = step_t.after(&s.transform);
            s.rmse = step_t.mean_squared_distance(&src, &dst).sqrt();
            s.converged = step_t.angle_deg() < 1e-3 && norm(step_t.t) < 1e-3 * model.spacing;
        }
        Some(s)
    }

    /// ξ0 (eq. 4-10: the share of the matched scene points whose feature
    /// match lies within 3 model spacings, N_C / N_S) and ξ1 (eq. 4-11) at `t`.
    pub fn overlap_at(&self, t: &Rigid) -> (f64, f64) {
        let (scene, model) = (self.scene, self.model);
        let reach2 = (3.0 * model.spacing).powi(2);
        let mut buf = Vec::new();
        let (mut nc, mut ns) = (0usize, 0usize);
        for i in scene.input_strided(self.step) {
            ns += 1;
            let q = t.apply(scene.points[i]);
            if self.find(&q, self.fs.at(scene, i), Some(reach2), &mut buf).is_some() {
                nc += 1;
            }
        }
        let xi0 = nc as f64 / ns.max(1) as f64;
        let xi1 = (xi0 * scene.points.len() as f64 / model.points.len().max(1) as f64).min(1.0);
        (xi0, xi1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mesh::generate::SplitMix;
    use crate::geom::point_cloud::PointCloud;

    /// A plane patch (z = 0, 60 × 60 mm) and a cylinder of radius 5 mm
    /// standing on it, jittered samples: two surface classes.
    fn plane_and_cylinder() -> Prepared {
        let mut rng = SplitMix(17);
        let mut pts: Vec<V3> = (0..6000).map(|_| [30.0 * rng.symmetric(), 30.0 * rng.symmetric(), 0.002 * rng.symmetric()]).collect();
        pts.retain(|p| p[0].hypot(p[1]) > 5.0);
        for _ in 0..4000 {
            let a = std::f64::consts::PI * rng.symmetric();
            pts.push([5.0 * a.cos(), 5.0 * a.sin(), 10.0 * (0.5 * rng.symmetric() + 0.5)]);
        }
        Prepared::new(&PointCloud::new(pts).unwrap(), "model").unwrap()
    }

    /// A run stopped after some passes and continued from its state ends
    /// where the uninterrupted run ends (what the starts' rounds rely on).
    #[test]
    fn overlap_passes_continue_exactly() {
        let model = plane_and_cylinder();
        let scene = Prepared::new(&PointCloud::new(model.points_strided(3)).unwrap(), "scene").unwrap();
        let fm = Features { plane: plane_level(&scene, &model) };
        let index = ClassIndex::new(&model, &fm);
        let p = OverlapParams::default();
        let m = Matcher { scene: &scene, fs: &fm, model: &model, fm: &fm, index: Some(&index), step: 5, p: &p };
        // (About an axis in the plane: the part turns freely about z.)
        let mut start = Rigid::rotation([1.0, 0.3, 0.1], 5f64.to_radians());
        start.t = [0.5, -0.4, 0.8];
        let whole = m.passes(&OverlapState::at(start), 10).unwrap();
        let parts = m.passes(&m.passes(&OverlapState::at(start), 4).unwrap(), 6).unwrap();
        assert_eq!((whole.transform.r, whole.transform.t, whole.rmse), (parts.transform.r, parts.transform.t, parts.rmse));
        // And it got somewhere: the scene is a subset of the model, so the
        // tilt goes (a turn about z is free).
        let first = m.passes(&OverlapState::at(start), 1).unwrap();
        let tilt = whole.transform.rotate([0.0, 0.0, 1.0]);
        assert!(whole.rmse < 0.5 * first.rmse && tilt[2] > 0.9999, "rmse {} after one pass, {} after ten; z turned to {tilt:?}", first.rmse, whole.rmse);
    }

    /// The match by class is the nearest model point of the query's class
    /// (and, off the plane, of a curvedness within the threshold), as a
    /// scan over every model point finds it.
    #[test]
    fn feature_match_by_class_is_the_nearest_point_of_the_class() {
        let model = plane_and_cylinder();
        let fm = Features { plane: plane_level(&model, &model) };
        let index = ClassIndex::new(&model, &fm);
        let th = OverlapParams::default().threshold;
        let feats: Vec<(u8, f32)> = (0..model.points.len()).map(|j| fm.at(&model, j)).collect();
        let brute = |q: &V3, f: (u8, f32), r2: f64| -> Option<(u32, f64)> {
            let ok = |g: &(u8, f32)| g.0 == f.0 && (f.0 == 5 || ((f.1 - g.1).abs() as f64) <= th * f.1.max(g.1) as f64);
            (0..model.points.len())
                .filter(|&j| ok(&feats[j]))
                .map(|j| {
                    (j as u32, {
                        let d = sub(*q, model.points[j]);
                        dot(d, d)
                    })
                })
                .filter(|&(_, d2)| d2 <= r2)
                .min_by(|a, b| a.1.total_cmp(&b.1))
        };
        let mut rng = SplitMix(4);
        let mut buf = Vec::new();
        let (mut plane, mut curved) = (0, 0);
        for _ in 0..400 {
            // A model point's own features, asked from near it (and, for a
            // quarter of the queries, within a ball that may hold none).
            let j = (0.5 * (rng.symmetric() + 1.0) * (model.points.len() - 1) as f64) as usize;
            let f = feats[j];
            if f.0 == u8::MAX {
                continue;
            }
            let q = add(model.points[j], [rng.symmetric(), rng.symmetric(), rng.symmetric()]);
            let r2 = if rng.symmetric() > 0.5 { 0.3 } else { f64::INFINITY };
            let bound = r2.is_finite().then_some(r2);
            let got = feature_match_by_class(&q, f, &index, th, bound, &mut buf);
            assert_eq!(got.map(|g| g.0), brute(&q, f, r2).map(|b| b.0), "query near point {j}, features {f:?}");
            if f.0 == 5 {
                plane += 1
            } else {
                curved += 1
            }
        }
        assert!(plane > 50 && curved > 50, "both classes asked: {plane} plane, {curved} curved");
        // A failed local fit (class u8::MAX) matches nothing.
        assert_eq!(feature_match_by_class(&[0.0; 3], (u8::MAX, 1.0), &index, th, None, &mut buf), None);
    }
}
