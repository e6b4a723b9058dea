//! Trimmed ICP with four pairings on one code path (thesis eq. 4-12 to
//! 4-30 for CFR):
//!
//! - `PointToPoint`: nearest model point, Horn's closed form (Besl–McKay);
//! - `PointToPlane`: nearest model point, linearised point-to-plane step
//!   on the model's normals;
//! - `Cfr { lambda }`: the model point minimising
//!   d_g = λ d_e + (1 − λ) k d_c, d_c the distance between the two points'
//!   principal-curvature radii, then Horn's closed form;
//! - `Imls { width }`: nearest model point, the point-to-plane step
//!   towards the model's implicit moving-least-squares surface (a weighted
//!   mean of its nearest points' tangent planes) rather than the nearest
//!   point's own plane.
//!
//! The thesis scans all N_M model points per scene point (O(N_S N_M)). Here
//! d_g is searched exactly through the k-d tree: take the Euclidean
//! k-nearest, rank them by d_g; since d_g ≥ λ d_e, no point farther than
//! d_g(best)/λ can win, so when that radius exceeds the k-th candidate's
//! distance the candidates within it are ranked too. Radii are capped at
//! the part size (a plane's infinite radius would make eq. 4-16's k vanish
//! and switch the curvature term off wherever there is a plane).
//!
//! Each iteration keeps the `overlap` fraction ξ0 of pairs with the
//! smallest distance and drops pairs with a border point (a scan's edge,
//! where nearest points are not corresponding points); it stops when the
//! alignment error e_al (eq. 4-30) changes by less than `tolerance`
//! (relative), when the kept pair set repeats one of the last four (from
//! there the iteration cycles), when a step, or all the steps still to
//! come as the last two contract, is negligible (under 1e-4° and 1e-3
//! model spacings), or after `max_iterations`. Point-to-point and CFR steps are
//! accelerated (Besl–McKay): measured on the pump-cover views 1 → 2 after
//! the coarse step, the sampled point-to-point pass reached its fixed point
//! in 55 iterations instead of 148.

use nalgebra::{Matrix6, SymmetricEigen};
use rayon::prelude::*;

use super::accelerate_besl_mckay::Accelerator;
use super::rigid::{fit_point_to_plane, fit_rigid_quaternion, Rigid};
use super::undetermined_motions::{noise_level_directions, undetermined_motions, Undetermined};
use super::{Prepared, RegistrationError};
use crate::geom::morton_order::morton_order;
use crate::geom::point_cloud::{LocalShape, PointShape};
use crate::geom::vec3::*;

/// The pairing and estimator of the fine step.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "kebab-case", tag = "method")]
pub enum Fine {
    PointToPoint,
    PointToPlane,
    Cfr {
        lambda: f64,
    },
    /// Point-to-plane onto the implicit moving-least-squares surface of the
    /// model (Kolluri's IMLS) instead of the nearest point's tangent plane:
    /// the offset is the Gaussian-weighted mean of the offsets from the
    /// `IMLS_NEIGHBOURS` nearest model points' tangent planes, weight
    /// exp(−d² / h²), h = `width` × the model's point spacing. A smooth
    /// function of the scene point's position, so it does not jump when the
    /// nearest model point changes.
    Imls {
        width: f64,
    },
}

/// Model points in an IMLS offset (weights beyond the 8th were measured
/// negligible at the widths used: docs/registration-log.md, *The IMLS surface*).
pub const IMLS_NEIGHBOURS: usize = 8;

/// Parameters of the fine step (recorded with every run).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct IcpParams {
    pub max_iterations: usize,
    /// ξ0: fraction of pairs kept (the rest, the worst, are rejected);
    /// 1 keeps all pairs within reach.
    pub overlap: f64,
    /// Stop when e_al changes by less than this fraction.
    pub tolerance: f64,
    /// Euclidean candidates per scene point for CFR.
    pub candidates: usize,
    /// Point-to-plane only: also drop pairs whose residual exceeds 3 σ (σ
    /// from the median absolute residual). Only safe near convergence: while
    /// misaligned, the few pairs that fix the in-plane motion (bore, boss,
    /// holes on the pump cover) have the largest residuals, and cutting them
    /// lets the plate slide (measured: 1 mm off from a 1° start).
    pub residual_cut: bool,
    /// Point-to-point and point-to-plane: for this many first iterations,
    /// pair with the k-d tree's approximate nearest point (one leaf, no
    /// backtracking: from a misaligned pose an exact search walks much of
    /// the tree). For coarse stages only; the fine step pairs exactly (0).
    pub approximate_iterations: usize,
    /// The rmse of the stage that produced the start (the coarse step, or
    /// the fine step's sampled pass before its last pass on every point):
    /// it bounds the first iteration's search and reach like a previous
    /// iteration's would. 0: unknown, the first iteration pairs every scene
    /// point with its nearest model point however far. Measured on two
    /// 50,000-point pump-cover views sampled without occlusion, whose
    /// non-overlap lies far from the model: the unbounded first iteration
    /// had rmse 5.6 mm at the true pose, set a reach of several mm, and the
    /// fine step settled 6.5° off at rmse 0.27 mm. (A cut at 10 × the median
    /// pair distance fixed that case too; not kept, because while
    /// misaligned the plate's pairs set the median and the few pairs that
    /// stop a sliding motion are the far ones, as with `residual_cut`.)
    pub start_rmse: f64,
    /// Point-to-point and CFR: Besl–McKay's acceleration (see
    /// [`accelerate_besl_mckay`](super::accelerate_besl_mckay)). Not used
    /// with point-to-plane, whose steps do not creep.
    pub accelerate: bool,
}

impl Default for IcpParams {
    fn default() -> Self {
        IcpParams { max_iterations: 60, overlap: 1.0, tolerance: 1e-7, candidates: 8, residual_cut: false, approximate_iterations: 0, start_rmse: 0.0, accelerate: true }
    }
}

/// What a fine registration found.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Maps scene coordinates into the model frame.
    pub transform: Rigid,
    pub iterations: usize,
    /// RMS distance over the kept pairs, in input units.
    pub rmse: f64,
    pub pairs: usize,
    /// Share of scene points with a model point within 3 × rmse (ξ0 as
    /// measured after convergence, eq. 4-10); NaN from [`icp_unmeasured`].
    pub overlap: f64,
    /// Every unit eigenvector (ω·L, t) of the point-to-plane normal matrix
    /// at the final pairs with its eigenvalue over the largest, flattest
    /// first (empty when the fit failed); the flattest's is the conditioning.
    pub directions: Vec<([f64; 6], f64)>,
    /// The moved scene points' centroid over the final pairs (model frame),
    /// about which the `directions`' motions are linearised.
    pub centre: V3,
    /// The motions the data leave undetermined: those of the flat directions
    /// of that matrix, eigenvalues below `FLAT_SHARE` of the largest (three
    /// rotations about its centre on a sphere).
    pub undetermined: Vec<Undetermined>,
    /// The pose's covariance from the final pairs (see
    /// [`pose_covariance`](super::pose_covariance)); None from
    /// [`icp_unmeasured`].
    pub covariance: Option<super::pose_covariance::PoseCovariance>,
}

/// See [`Outcome::undetermined`]: flat directions below this eigenvalue
/// over the largest are undetermined motions (measured: 1.6e-5 for half the
/// turned part onto itself, 1.2e-4 to 4.5e-4 for the pump-cover view pairs).
pub const FLAT_SHARE: f64 = 5e-5;

/// Principal-curvature radii (ρ_max-curvature, ρ_min-curvature) capped at `cap`.
fn radii(shape: &PointShape, cap: f64) -> (f64, f64) {
    let r = |k: f64| if k.is_finite() && k > 1.0 / cap { 1.0 / k } else { cap };
    (r(shape.kappa_max), r(shape.kappa_min))
}

/// Runs the fine step from `init`. `scene_shape` (one entry per scene
/// point) is read by CFR only, for the scene points' curvature; borders are
/// the model's (see the pairing below). `scene_facing` (one oriented unit
/// normal per scene point, scene frame), with a model whose
/// [`Facing`](super::Facing) is known, refuses pairs whose oriented normals
/// are more than 90° apart at the current pose: the two surfaces face
/// opposite ways there, so the pair lies across material, not on one
/// surface (normal compatibility).
pub fn icp(scene: &[V3], scene_shape: Option<&LocalShape>, scene_facing: Option<&[V3]>, model: &Prepared, init: Rigid, fine: Fine, p: &IcpParams) -> Result<Outcome, RegistrationError> {
    run(scene, scene_shape, scene_facing, model, init, fine, p, true)
}

/// [`icp`] for a stage that reads only the pose and the rmse (the coarse
/// step's refinements, the fine step's sampled pass): `Outcome::overlap`
/// is not measured (NaN), which saves one more search per scene point.
pub(crate) fn icp_unmeasured(scene: &[V3], scene_shape: Option<&LocalShape>, scene_facing: Option<&[V3]>, model: &Prepared, init: Rigid, fine: Fine, p: &IcpParams) -> Result<Outcome, RegistrationError> {
    run(scene, scene_shape, scene_facing, model, init, fine, p, false)
}

#[allow(clippy::too_many_arguments)]
fn run(scene: &[V3], scene_shape: Option<&LocalShape>, scene_facing: Option<&[V3]>, model: &Prepared, init: Rigid, fine: Fine, p: &IcpParams, measure_overlap: bool) -> Result<Outcome, RegistrationError> {
    if scene.len() < 3 {
        return Err(RegistrationError::TooFewPoints { what: "scene", n: scene.len(), min: 3 });
    }
    let facing = scene_facing.filter(|n| n.len() == scene.len() && !matches!(model.facing, super::Facing::Unknown));
    let overlap = p.overlap.clamp(0.05, 1.0);
    let clock0 = std::time::Instant::now();
    let cap = model.size.max(1e-300);
    let (lambda, kc) = match fine {
        Fine::Cfr { lambda } => {
            let shape = scene_shape.ok_or(RegistrationError::Degenerate)?;
            // eq. 4-16 with capped radii: k = max(l) / max(Σ max ρ).
            let sum_max = |n: usize, at: &(dyn Fn(usize) -> PointShape + Sync)| {
                let (a, b) = (0..n).into_par_iter().map(|i| radii(&at(i), cap)).reduce(|| (0.0f64, 0.0f64), |m, r| (m.0.max(r.0), m.1.max(r.1)));
                a + b
            };
            let denom = sum_max(scene.len(), &|i| shape.get(i)).max(sum_max(model.points.len(), &|j| *model.shape_at(j))).max(1e-300);
            (lambda.clamp(0.05, 1.0), cap / denom)
        }
        _ => (1.0, 0.0),
    };
    let mut t = init;
    let mut prev_e = f64::INFINITY;
    // The last plain step (angle in degrees, motion of the pairs' centroid),
    // for the contraction stop below; None after a jump.
    let mut prev_step: Option<(f64, f64)> = None;
    let mut iterations = 0;
    let (mut rmse, mut kept_n) = (if p.start_rmse > 0.0 { p.start_rmse } else { f64::NAN }, 0);
    let mut last: (Vec<V3>, Vec<V3>, Vec<V3>) = Default::default();
    // (scene index, model index (u32::MAX: refused), squared distance, IMLS
    // offset: NaN unless `Fine::Imls`).
    let mut pairs: Vec<(u32, u32, f64, f64)> = Vec::with_capacity(scene.len());
    let mut accelerator = (p.accelerate && matches!(fine, Fine::PointToPoint | Fine::Cfr { .. })).then(|| Accelerator::new(crate::geom::fit::centroid(scene), model.size));
    let mut jumps = 0;
    // The pose before the last jump: should the jump leave too few pairs,
    // the run goes back there and on without acceleration.
    let mut before_jump: Option<Rigid> = None;
    let trace = super::timing_level() >= 3;
    // The scene's centroid, whose place under each iteration's pose the
    // trace prints: a slide along a weakly held direction moves it one way,
    // jitter back and forth.
    let trace_centroid = trace.then(|| crate::geom::fit::centroid(scene));
    // The last `CYCLE` kept pair sets (`pair_set_hash`): see the stop below.
    let mut recent: Vec<u64> = Vec::with_capacity(CYCLE);
    let mut cycled = false;
    // Queries in Morton order: consecutive ones read the same tree leaves
    // and model points (measured at 1,000,000 random-order points: one
    // nearest pass 4.0 s in input order, 2.8 s in this order).
    let order = morton_order(scene);
    let imls_h2 = match fine {
        Fine::Imls { width } => (width * model.spacing).powi(2).max(1e-300),
        _ => f64::NAN,
    };
    // Each scene point's squared distance to its model point in the last
    // pairing (infinite: none within reach), which tells the next search
    // whether the one-leaf probe of `nearest_within` is worth making.
    let mut last_d2: Vec<f32> = vec![f32::INFINITY; scene.len()];
    for it in 0..p.max_iterations {
        iterations = it + 1;
        pairs.clear();
        let bound2 = (rmse.is_finite() && overlap >= 1.0).then(|| (3.0 * rmse).powi(2).max(4.0 * model.spacing * model.spacing));
        pairs.par_extend(order.par_iter().map_init(Vec::new, |buf: &mut Vec<(u32, f64)>, &i| {
            let i = i as usize;
            let q = t.apply(scene[i]);
            let (j, d2) = match fine {
                Fine::Cfr { .. } => {
                    let shape = scene_shape.expect("checked above");
                    let (ra, rb) = radii(&shape.get(i), cap);
                    let dg = |j: u32, d2: f64| {
                        let (ma, mb) = radii(model.shape_at(j as usize), cap);
                        lambda * d2.sqrt() + (1.0 - lambda) * kc * ((ra - ma).powi(2) + (rb - mb).powi(2)).sqrt()
                    };
                    model.tree.nearest_k(&q, p.candidates, buf);
                    let (mut bj, mut bd2, mut bg) = (0u32, f64::INFINITY, f64::INFINITY);
                    for &(j, d2) in buf.iter() {
                        let g = dg(j, d2);
                        if g < bg {
                            (bj, bd2, bg) = (j, d2, g);
                        }
                    }
                    let reach = bg / lambda;
                    if let Some(&(_, dk2)) = buf.last() {
                        if reach * reach > dk2 && buf.len() == p.candidates {
                            model.tree.within(&q, reach * reach, buf);
                            for &(j, d2) in buf.iter() {
                                let g = dg(j, d2);
                                if g < bg {
                                    (bj, bd2, bg) = (j, d2, g);
                                }
                            }
                        }
                    }
                    (bj, bd2)
                }
                // The nearest model points within the reach (all of them
                // without one): the first is the pair's, all of them weigh
                // in its IMLS offset below.
                Fine::Imls { .. } => {
                    match bound2 {
                        Some(r2) => model.tree.nearest_k_within(&q, IMLS_NEIGHBOURS, r2, buf),
                        None => model.tree.nearest_k(&q, IMLS_NEIGHBOURS, buf),
                    }
                    let Some(&(j, d2)) = buf.first() else { return (i as u32, u32::MAX, f64::INFINITY, f64::NAN) };
                    (j, d2)
                }
                // Once a reach is known (and nothing is trimmed by rank),
                // pairs beyond it are dropped below anyway: search only the
                // ball, which is what makes misaligned starts cheap.
                _ if it < p.approximate_iterations => {
                    let (j, d2) = model.tree.nearest_approx(&q);
                    if bound2.is_some_and(|r2| d2 > r2) {
                        return (i as u32, u32::MAX, f64::INFINITY, f64::NAN);
                    }
                    (j, d2)
                }
                _ => match bound2 {
                    Some(r2) => match model.tree.nearest_within_hinted(&q, r2, last_d2[i]) {
                        Some(hit) => hit,
                        None => return (i as u32, u32::MAX, f64::INFINITY, f64::NAN),
                    },
                    None => model.tree.nearest(&q),
                },
            };
            // Border pairs out (here, so the paired model points' local
            // shape is computed in parallel), then, below, the worst (1 − ξ0).
            // Only the model's border: a scene point whose nearest model
            // point lies on the model's border has its counterpart missing.
            // Rejecting the scene's own border points too biased the step at
            // the true pose (0.088 mm against 0.011 mm for the pump cover
            // views 1 → 2).
            // (Refused pairs keep their distance: it steers the next search.)
            if model.shape_at(j as usize).boundary {
                return (i as u32, u32::MAX, d2, f64::NAN);
            }
            if let Some(ns) = facing {
                if model.oriented_normal(j as usize).is_some_and(|nm| dot(t.rotate(ns[i]), nm) < 0.0) {
                    return (i as u32, u32::MAX, d2, f64::NAN);
                }
            }
            let offset = match fine {
                // The neighbours' normals turned to agree with the nearest
                // one's (a k-NN normal's sign is arbitrary).
                Fine::Imls { .. } => {
                    let n0 = model.shape_at(j as usize).normal;
                    let (mut sw, mut swr) = (0.0, 0.0);
                    for &(k, dk2) in buf.iter() {
                        let nk = model.shape_at(k as usize).normal;
                        let nk = if dot(nk, n0) < 0.0 { scale(nk, -1.0) } else { nk };
                        let w = (-dk2 / imls_h2).exp();
                        sw += w;
                        swr += w * dot(sub(q, model.points[k as usize]), nk);
                    }
                    if sw > 0.0 {
                        swr / sw
                    } else {
                        dot(sub(q, model.points[j as usize]), n0)
                    }
                }
                _ => f64::NAN,
            };
            (i as u32, j, d2, offset)
        }));
        for pr in &pairs {
            last_d2[pr.0 as usize] = pr.2 as f32;
        }
        pairs.retain(|pr| pr.1 != u32::MAX);
        // Back to scene order, so that every sum below is the same as with
        // the queries made in index order.
        pairs.par_sort_unstable_by_key(|pr| pr.0);
        // (Fewer than 6 pairs: nothing to trim; the check below fails.)
        let keep = ((pairs.len() as f64 * overlap).ceil() as usize).max(6);
        if keep < pairs.len() {
            pairs.select_nth_unstable_by(keep - 1, |a, b| a.2.total_cmp(&b.2));
            pairs.truncate(keep);
        }
        // Reach: pairs farther than 3 × the previous iteration's rmse (at
        // least 2 model spacings) are not in the overlap. A fixed ξ0 trim
        // alone throws away exactly the pairs that disagree — on the pump
        // cover the bore and boss, the only features that pin the in-plane
        // motion — and settles in a wrong minimum with the plate matched
        // (measured: 2.6° off from a 5° start onto itself).
        if rmse.is_finite() {
            let reach2 = (3.0 * rmse).powi(2).max(4.0 * model.spacing * model.spacing);
            pairs.retain(|pr| pr.2 <= reach2);
        }
        if pairs.len() < 6 {
            if let Some(back) = before_jump.take() {
                (t, accelerator) = (back, None);
                continue;
            }
            return Err(RegistrationError::NoOverlap);
        }
        before_jump = None;
        if p.residual_cut && fine == Fine::PointToPlane {
            let res: Vec<f64> = pairs.iter().map(|&(i, j, _, _)| dot(sub(t.apply(scene[i as usize]), model.points[j as usize]), model.shape_at(j as usize).normal).abs()).collect();
            let mut sorted = res.clone();
            let mid = sorted.len() / 2;
            let cut = 3.0 * 1.4826 * *sorted.select_nth_unstable_by(mid, f64::total_cmp).1;
            let mut k = 0;
            pairs.retain(|_| {
                k += 1;
                res[k - 1] <= cut
            });
            if pairs.len() < 6 {
                return Err(RegistrationError::NoOverlap);
            }
        }
        let h = pair_set_hash(&pairs);
        let repeated = recent.contains(&h);
        if recent.len() == CYCLE {
            recent.remove(0);
        }
        recent.push(h);
        let src: Vec<V3> = pairs.iter().map(|&(i, _, _, _)| t.apply(scene[i as usize])).collect();
        let dst: Vec<V3> = pairs.iter().map(|&(_, j, _, _)| model.points[j as usize]).collect();
        // IMLS: each scene point's target is its foot on the IMLS surface
        // along the nearest model point's normal, so the plane fit's
        // residual is the IMLS offset.
        // The paired model points' normals, read once: the step, the IMLS
        // feet and the final pairs all use them.
        let normals: Vec<V3> = pairs.iter().map(|&(_, j, _, _)| model.shape_at(j as usize).normal).collect();
        let dst_fit: Vec<V3> = match fine {
            Fine::Imls { .. } => pairs.iter().zip(&src).zip(&normals).map(|((pr, s), n)| sub(*s, scale(*n, pr.3))).collect(),
            _ => Vec::new(),
        };
        let target = if dst_fit.is_empty() { &dst } else { &dst_fit };
        let step = match fine {
            Fine::PointToPlane | Fine::Imls { .. } => fit_point_to_plane(&src, target, &normals, model.size.max(1e-300)).ok_or(RegistrationError::Degenerate)?.0,
            _ => fit_rigid_quaternion(&src, &dst).ok_or(RegistrationError::Degenerate)?,
        };
        t = step.after(&t);
        // e_al after the update (eq. 4-30), over the kept pairs.
        let e = step.mean_squared_distance(&src, &dst);
        rmse = e.sqrt();
        kept_n = src.len();
        // (IMLS: against the feet on the surface, so the final residuals
        // are IMLS offsets.)
        let moved_src: Vec<V3> = src.iter().map(|s| step.apply(*s)).collect();
        last = (moved_src, if dst_fit.is_empty() { dst } else { dst_fit }, normals);
        // Also stop once the step is below what can matter: pair sets keep
        // changing near the optimum, so e_al alone rarely settles (the pump
        // cover views ran to the iteration cap before this).
        let moved = {
            let c = scale(src.iter().fold([0.0; 3], |a, q| add(a, *q)), 1.0 / src.len() as f64);
            norm(sub(step.apply(c), c))
        };
        let (angle, still) = (step.angle_deg(), 1e-3 * model.spacing);
        // Or once the steps contract so fast that all the steps still to
        // come add up to a negligible one: near the optimum ICP converges
        // linearly, step k+1 ≈ r·step k, so what remains after this step
        // is about r/(1−r) of it. Only for a clear contraction (r ≤ 1/2 in
        // both angle and motion), which a slide along a weakly held
        // direction (r near 1) never shows. Measured on the last pass of
        // the 100,000-point pair of `registration_scale`: steps 0.0064,
        // 0.00082, 0.00017, 0.00001 mm; this stops after the second, at
        // 0.0002 mm from where the fourth ended.
        let ahead = prev_step.and_then(|(a0, m0)| {
            let r = (angle / a0.max(1e-300)).max(moved / m0.max(1e-300));
            (r <= 0.5).then(|| r / (1.0 - r))
        });
        let negligible = (angle < 1e-4 && moved < still) || ahead.is_some_and(|k| k * angle < 1e-4 && k * moved < still);
        prev_step = Some((angle, moved));
        if let Some(c) = trace_centroid {
            let at = t.apply(c);
            eprintln!("[icp-it] {it} e {e:.6e} pairs {} step {angle:.5}° moved {moved:.5} at [{:.5}, {:.5}, {:.5}]", src.len(), at[0], at[1], at[2]);
        }
        // A jump moves the pose past what this iteration's pairs measured:
        // the next iteration pairs again from there before any stop (so
        // none on the last iteration: the result is always a paired pose).
        let jump = accelerator.as_mut().and_then(|a| a.push(&t, e)).filter(|_| it + 1 < p.max_iterations);
        if let Some(jump) = jump {
            before_jump = Some(t);
            prev_step = None;
            t = jump;
            jumps += 1;
            prev_e = e;
            // The poses after a jump are not the plain iteration's: a pair
            // set seen before it says nothing about a cycle.
            recent.clear();
            continue;
        }
        // A pair set seen in the last `CYCLE` iterations: the step is a
        // function of the pair set (exactly for Horn's, to second order in
        // the step for the linearised point-to-plane one), so from here the
        // iteration repeats itself and no test below would ever fire.
        // Measured on the pump-cover views 1 -> 2: from the 6th iteration the
        // sampled pass alternated between two pair sets (14,534 and 14,537
        // pairs, poses 0.00014° / 0.0013 mm apart) up to the 60-iteration cap.
        if repeated {
            cycled = true;
            break;
        }
        if (prev_e.is_finite() && (prev_e - e).abs() <= p.tolerance * prev_e) || e == 0.0 || negligible {
            break;
        }
        prev_e = e;
    }
    // The point-to-plane normal matrix at the final pairs tells which motions
    // the data leave undetermined, whatever the pairing used.
    let length = model.size.max(1e-300);
    let centre = if last.0.is_empty() { [0.0; 3] } else { crate::geom::fit::centroid(&last.0) };
    let (undetermined, directions) = match fit_point_to_plane(&last.0, &last.1, &last.2, length) {
        Some((_, m)) => {
            let directions = normal_matrix_directions(&m);
            let mut flat = flat_directions(&directions);
            // About the moved scene's centroid (`centre`), as the fit linearises.
            // A result's, not a proposal's: the directions that only the
            // normals' noise sees are free too.
            if measure_overlap {
                flat.extend(noise_level_directions(&directions, &last.0, &last.2, centre, length, model.spacing, FLAT_SHARE).into_iter().map(|d| d.0));
            }
            (undetermined_motions(&flat, centre, length), directions)
        }
        None => (Vec::new(), Vec::new()),
    };
    // None where a motion is undetermined (the same test as the ambiguity
    // notes): its variance would be a figure of rounding.
    let covariance = (measure_overlap && undetermined.is_empty()).then(|| super::pose_covariance::pose_covariance(&last.0, &last.1, &last.2)).flatten();
    // Measured overlap: scene points with a model point within 3 rmse (at
    // least a billionth of the model's size: an exact fit's rmse is
    // rounding, and so is whether a point lies within 3 × rounding).
    let reach2 = (3.0 * rmse).powi(2).max((1e-9 * model.size).powi(2)).max(1e-300);
    let overlap = match measure_overlap {
        true => order.par_iter().filter(|&&i| model.tree.nearest_within_hinted(&t.apply(scene[i as usize]), reach2, last_d2[i as usize]).is_some()).count() as f64 / scene.len() as f64,
        false => f64::NAN,
    };
    if super::timing_level() >= 2 {
        let cycle = if cycled { ", stopped on a repeated pair set" } else { "" };
        eprintln!("[icp] {} points, {} iterations ({jumps} accelerated{cycle}), {:?}: {:.4} s, rmse {:.4}", scene.len(), iterations, fine, clock0.elapsed().as_secs_f64(), rmse);
    }
    Ok(Outcome { transform: t, iterations, rmse, pairs: kept_n, overlap, directions, centre, undetermined, covariance })
}

/// How many past pair sets a pair set is compared with: cycles of up to
/// this period stop the iteration (1: a fixed point).
const CYCLE: usize = 4;

/// An order-independent 64-bit hash of the kept (scene, model) index pairs,
/// with their count: two iterations that keep the same pairs hash alike.
fn pair_set_hash(pairs: &[(u32, u32, f64, f64)]) -> u64 {
    // SplitMix64's finaliser: a bijection that spreads every input bit.
    let mix = |mut z: u64| {
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let sum = pairs.par_iter().map(|&(i, j, _, _)| mix((u64::from(i) << 32) | u64::from(j))).reduce(|| 0, u64::wrapping_add);
    sum ^ mix(pairs.len() as u64)
}

/// The unit eigenvectors (ω·L, t) of a 6×6 point-to-plane normal matrix,
/// each with its eigenvalue over the largest, flattest first: the flattest
/// is the conditioning, those below `FLAT_SHARE` the undetermined motions'
/// basis ([`flat_directions`]), and the noise test reads the rest
/// (`undetermined_motions::noise_level_directions`), from one
/// decomposition.
pub(crate) fn normal_matrix_directions(m: &[[f64; 6]; 6]) -> Vec<([f64; 6], f64)> {
    let eig = SymmetricEigen::new(Matrix6::from_fn(|i, j| m[i][j]));
    let top = eig.eigenvalues.iter().copied().fold(f64::NEG_INFINITY, f64::max).max(1e-300);
    let mut out: Vec<([f64; 6], f64)> = (0..6)
        .map(|i| {
            let v = eig.eigenvectors.column(i);
            ([v[0], v[1], v[2], v[3], v[4], v[5]], eig.eigenvalues[i] / top)
        })
        .collect();
    out.sort_by(|a, b| a.1.total_cmp(&b.1));
    out
}

/// The directions of `directions` ([`normal_matrix_directions`]) below
/// `FLAT_SHARE` of the largest eigenvalue.
pub(crate) fn flat_directions(directions: &[([f64; 6], f64)]) -> Vec<[f64; 6]> {
    directions.iter().filter(|d| d.1 < FLAT_SHARE).map(|d| d.0).collect()
}
