//! Coarse registration by principal poses (thesis eq. 4-1 to 4-8), made
//! robust: PCA axes have a sign (and, for near-equal variances, an order)
//! ambiguity, so every proper rotation mapping the scene's principal frame
//! onto the model's is tried — 4 sign choices, or all 24 signed axis
//! permutations when two variances are within `NEAR_EQUAL` — and each is
//! refined by a short trimmed point-to-point ICP on a sample of the scene.
//!
//! Partial views have different principal frames, so principal poses alone
//! often start outside ICP's basin (measured on the pump cover views: 131–150°
//! off). The `search` variant adds a uniform grid of rotations (Shoemake's
//! uniform quaternions, fixed seed) about the centroids. Candidates are
//! ranked by the largest common point set — the share of scene points within
//! a few model spacings of the model after refinement — not by the trimmed
//! residual, which a wrong pose matching the flange plate onto itself keeps
//! small. With `partial` (a scene covering only part of the model), the
//! `partial_scene_starts` are refined and ranked as well, and the winner's
//! twins are also turned about the model's centroid (see `turned`).

use nalgebra::{Matrix3, SymmetricEigen};
use rayon::prelude::*;

use super::coarse_overlap::{ClassIndex, Features, Matcher, OverlapParams, OverlapState};
use super::icp::{icp_unmeasured, Fine, IcpParams};
use super::rigid::Rigid;
use super::{Prepared, RegistrationError};
use crate::geom::vec3::*;

/// Variances closer than this ratio make the axis order ambiguous.
const NEAR_EQUAL: f64 = 0.85;
/// Scene points used to refine and score each candidate.
const SAMPLE: usize = 1000;
/// Rotations of the search grid.
const GRID: usize = 240;
/// Distinct candidates (more than 5° apart) refined again, point-to-plane,
/// on a larger sample and ranked by their residual.
const FINALISTS: usize = 6;

/// Centroid, principal axes (descending variance, right-handed) and variances.
pub fn principal_frame(points: &[V3]) -> (V3, [V3; 3], [f64; 3]) {
    let n = points.len().max(1) as f64;
    let c = scale(points.iter().fold([0.0; 3], |a, p| add(a, *p)), 1.0 / n);
    let mut cov = Matrix3::zeros();
    for p in points {
        let d = sub(*p, c);
        for i in 0..3 {
            for j in 0..3 {
                cov[(i, j)] += d[i] * d[j] / n;
            }
        }
    }
    let eig: SymmetricEigen<f64, nalgebra::U3> = SymmetricEigen::new(cov);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[b].total_cmp(&eig.eigenvalues[a]));
    let col = |i: usize| [eig.eigenvectors[(0, i)], eig.eigenvectors[(1, i)], eig.eigenvectors[(2, i)]];
    let (a0, a1) = (col(idx[0]), col(idx[1]));
    let a2 = cross(a0, a1);
    (c, [a0, a1, a2], [eig.eigenvalues[idx[0]].max(0.0), eig.eigenvalues[idx[1]].max(0.0), eig.eigenvalues[idx[2]].max(0.0)])
}

/// A scored coarse pose.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    pub transform: Rigid,
    /// Trimmed RMS distance after the short ICP, in input units.
    pub rmse: f64,
    /// Share of the scored sample within reach of the model (largest common point set).
    pub common: f64,
    /// Finalists: RMS point-to-plane residual over the sample points within
    /// two model spacings of the model, and their share (see [`plane_score`]);
    /// 0 before.
    pub score: f64,
    pub share: f64,
}

/// Iterations after which a tier's candidates are compared and the hopeless
/// ones stop (see [`refine_in_rounds`]).
const ROUND: usize = 10;

/// Refines every start by point-to-plane ICP on `pts` for up to
/// `p.max_iterations`, in two rounds: `ROUND` iterations for all; then a
/// candidate whose rmse exceeds both `ratio` × the round's best and `floor`
/// is dropped from the result, and the others that have not converged go
/// on. The continuation starts from the round's pose with its rmse as the
/// reach (`IcpParams::start_rmse`), which is what its next iteration would
/// have used. Deterministic: the cut depends on the round's results only,
/// not on which thread finished first.
///
/// Each start comes with the rmse that bounds its first pairing (0: none,
/// see `IcpParams::start_rmse`).
fn refine_in_rounds(starts: &[(Rigid, f64)], pts: &[V3], facing: Option<&[V3]>, model: &Prepared, p: &IcpParams, ratio: f64, floor: f64) -> Vec<(Rigid, f64)> {
    let round = IcpParams { max_iterations: ROUND.min(p.max_iterations), ..*p };
    let first: Vec<Option<super::icp::Outcome>> = starts.par_iter().map(|&(t, start_rmse)| icp_unmeasured(pts, None, facing, model, t, Fine::PointToPlane, &IcpParams { start_rmse, ..round }).ok()).collect();
    let best = first.iter().flatten().map(|o| o.rmse).fold(f64::INFINITY, f64::min);
    let rest = p.max_iterations.saturating_sub(ROUND);
    first
        .into_par_iter()
        .flatten()
        .filter(|o| o.rmse <= ratio * best || o.rmse <= floor)
        .filter_map(|o| {
            if o.iterations < round.max_iterations || rest == 0 {
                return Some((o.transform, o.rmse));
            }
            let more = IcpParams { max_iterations: rest, start_rmse: o.rmse, ..*p };
            icp_unmeasured(pts, None, facing, model, o.transform, Fine::PointToPlane, &more).ok().map(|m| (m.transform, m.rmse))
        })
        .collect()
}

/// A twin within this rotation (degrees) of a candidate is held by it.
const HELD: f64 = 2.0;

/// Adds `c` to `picked` unless a candidate there has its pose to rounding
/// (rotation matrix entries within 1e-9, the scene's centroid within 1e-9
/// of the model's size): runs that end on a repeated pair set end on that
/// pair set's pose, so different half-turn twins can meet, and the first
/// tier would refine each copy. Three of the eight twins on the
/// 100,000-point pair of `registration_scale` meet so: entries 1.4e-10
/// apart, centroids 2e-9 mm (`angle_deg` reads 0: its arccos cannot see
/// such angles).
fn push_new_pose(picked: &mut Vec<Candidate>, c: Candidate, centroid: V3, size: f64) {
    let same = |a: &Rigid| (0..9).all(|k| (a.r[k / 3][k % 3] - c.transform.r[k / 3][k % 3]).abs() <= 1e-9) && norm(sub(a.apply(centroid), c.transform.apply(centroid))) <= 1e-9 * size;
    if !picked.iter().any(|p| same(&p.transform)) {
        picked.push(c);
    }
}

/// Passes of the overlapping alignment after which the starts are compared
/// and the hopeless ones stop (see [`overlap_in_rounds`]).
const OVERLAP_ROUND: usize = 5;

/// Every start refined by up to `iterations` passes of the overlapping
/// alignment (`m`), in two rounds: `OVERLAP_ROUND` passes for all; then a
/// start whose rmse exceeds both 10 × the round's best and `floor` is
/// dropped, and the others go on from where they stood, so their results
/// are those of an uninterrupted run. Measured on the pump-cover views
/// 1 → 2 (one thread, ten passes each): of the 24 starts, 7 converged in
/// 0.015–0.10 s, 15 ended 7–14 mm off after 0.16–0.28 s each, and 2 came
/// down late (0.29 and 0.49 mm at the 10th pass, 0.15 and 0.23 s). After 5
/// passes the 7 were at 0.24–0.86 mm, the other 17 at 9–20 mm: those stop,
/// the 2 late ones with them.
/// Deterministic: the cut depends on the round's results only. Returns
/// (pose, rmse) per kept start, in the starts' order.
fn overlap_in_rounds(starts: &[Rigid], m: &Matcher, iterations: usize, floor: f64) -> Vec<(Rigid, f64)> {
    let round = OVERLAP_ROUND.min(iterations);
    let first: Vec<Option<OverlapState>> = starts.par_iter().map(|t| m.passes(&OverlapState::at(*t), round)).collect();
    let best = first.iter().flatten().map(|s| s.rmse).fold(f64::INFINITY, f64::min);
    first.into_par_iter().flatten().filter(|s| s.rmse <= 10.0 * best || s.rmse <= floor).filter_map(|s| m.passes(&s, iterations - round)).map(|s| (s.transform, s.rmse)).collect()
}

/// (RMS of r, share of `sample`) over the moved sample points whose nearest
/// model point is within `cap`, r the distance to that point's tangent
/// plane. (Tried as the rank of partial views, neither the share nor the
/// RMS separates the pump cover's true pose from its 180° twin: the twin
/// covers more of the other view, 0.71 against 0.58 of view 1 on view 2.)
pub fn plane_score(sample: &[V3], model: &Prepared, t: &Rigid, cap: f64) -> (f64, f64) {
    let c2 = cap * cap;
    let (sum, n) = sample
        .par_iter()
        .map(|p| {
            let q = t.apply(*p);
            let Some((j, _)) = model.tree.nearest_within(&q, c2) else { return (0.0, 0usize) };
            let r = dot(sub(q, model.points[j as usize]), model.shape_at(j as usize).normal);
            (r * r, 1)
        })
        .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    ((sum / n.max(1) as f64).sqrt(), n as f64 / sample.len().max(1) as f64)
}

/// `n` rotations uniform over SO(3) (Shoemake), deterministic.
fn uniform_rotations(n: usize, seed: u64) -> Vec<Rigid> {
    let mut rng = crate::geom::mesh::generate::SplitMix(seed);
    let mut u = || 0.5 * (rng.symmetric() + 1.0);
    (0..n)
        .map(|_| {
            let (u1, u2, u3) = (u(), u(), u());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let tau = 2.0 * std::f64::consts::PI;
            let (w, x, y, z) = (a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos());
            Rigid {
                r: [
                    [1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)],
                    [2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)],
                    [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)],
                ],
                t: [0.0; 3],
            }
        })
        .collect()
}

/// The scene's curved points among every `step`-th (input order), with
/// the level they pass: the κ_max above which a point counts as curved is
/// `CURVED` × the median κ_max of those points, and at least 1 / the set's
/// size; the points above it come in input order with their κ_max. None
/// when none of them has a finite κ_max. Their local shapes are computed
/// in parallel here (the second tier's 8,334 on the 100,000-point pair of
/// `registration_scale` were most of its ranking's time when each
/// finalist read them in turn).
pub(super) fn curved_points(scene: &Prepared, step: usize) -> Option<(f64, Vec<(usize, f64)>)> {
    let idx: Vec<usize> = scene.input_strided(step).collect();
    let all: Vec<(usize, f64)> = idx.par_iter().map(|&i| (i, scene.shape_at(i).kappa_max)).collect();
    let mut ks: Vec<f64> = all.iter().map(|&(_, k)| k).filter(|k| k.is_finite()).collect();
    if ks.is_empty() {
        return None;
    }
    let mid = ks.len() / 2;
    let median = *ks.select_nth_unstable_by(mid, f64::total_cmp).1;
    let level = (CURVED * median).max(1.0 / scene.size.max(1e-300));
    Some((level, all.into_iter().filter(|&(_, k)| k > level).collect()))
}

/// Share of the scene's `curved` points ([`curved_points`]) whose nearest
/// model point after `t` lies within `reach` and has κ_max within 30 %.
fn curvature_agreement(curved: &[(usize, f64)], scene: &Prepared, model: &Prepared, t: &Rigid, reach: f64) -> f64 {
    let agree = curved.par_iter().filter(|&&(i, k)| model.tree.nearest_within(&t.apply(scene.points[i]), reach * reach).is_some_and(|(j, _)| (model.shape_at(j as usize).kappa_max - k).abs() <= 0.3 * k)).count();
    agree as f64 / curved.len().max(1) as f64
}

/// The most common normal direction of the model (a sample of 500 normals,
/// each counted by how many others lie within 5° of it, sign ignored): the
/// flange plate's normal on a plate-like part, the axis of its near-symmetry.
fn dominant_normal(model: &Prepared) -> V3 {
    super::partial_scene_starts::dominant_normals(model, 1).first().map_or([0.0, 0.0, 1.0], |d| d.0)
}

/// Partial-scene candidates handed to the first tier.
const PARTIAL_FINALISTS: usize = 4;

/// The [`partial_scene_starts`](super::partial_scene_starts::partial_scene_starts),
/// each refined point-to-plane on `small` (its oriented normals `facing`,
/// when both sides are known) with exact searches, in rounds that stop
/// those above 3 × the best rmse. Ranked as the second
/// tier ranks a scene that lies inside the model: the poses putting (within
/// 0.02) the largest share of the sample within two spacings of the model
/// first, then by their point-to-plane residual there. (By coverage and
/// curvature agreement, as the starts are ranked, a half scan on the pump
/// cover's plate sat as well at many wrong poses.) Returns up to
/// `PARTIAL_FINALISTS`, each distinct from `picked` and from each other
/// (2° or 2 % of the model's size apart at the scene's centroid).
fn partial_candidates(scene: &Prepared, model: &Prepared, small: &[V3], facing: Option<&[V3]>, picked: &[Candidate]) -> Vec<Candidate> {
    let starts: Vec<(Rigid, f64)> = super::partial_scene_starts::partial_scene_starts(scene, model).into_iter().map(|t| (t, 0.0)).collect();
    // Exact searches, not the twins' one-leaf search: the starts are the
    // vote's, within a few degrees and millimetres or far off, and the
    // one-leaf answers on the CAD model's samples can lie across a face
    // (a moved quarter of scan view 1: from a start 0.6° / 1.04 mm off,
    // 10 iterations ended 2.2° off at rmse 4.56 with them, 0.035° at
    // 0.219 exactly; from the truth itself 6.4° off). Exact costs about
    // 0.2 s more on the side whose starts are all wrong.
    let p = IcpParams { max_iterations: 30, approximate_iterations: 0, ..IcpParams::default() };
    let cap = 2.0 * model.spacing_floored();
    let mut scored: Vec<Candidate> = refine_in_rounds(&starts, small, facing, model, &p, 3.0, 0.0)
        .into_par_iter()
        .map(|(transform, rmse)| {
            let (score, share) = plane_score(small, model, &transform, cap);
            Candidate { transform, rmse, common: 0.0, score, share }
        })
        .collect();
    if super::timing_level() >= 2 {
        eprintln!("[partial] {} starts, {} refined", starts.len(), scored.len());
        for c in &scored {
            eprintln!("[partial] refined: share {:.3}, plane rms {:.4e}, rmse {:.4}", c.share, c.score, c.rmse);
        }
    }
    let full = scored.iter().map(|c| c.share).fold(0.0, f64::max);
    let inside = |c: &Candidate| c.share >= full - 0.02;
    scored.sort_by(|a, b| inside(b).cmp(&inside(a)).then(a.score.total_cmp(&b.score)));
    let distinct = |a: &Candidate, b: &Candidate| a.transform.after(&b.transform.inverse()).angle_deg() > 2.0 || norm(sub(a.transform.apply(scene.centroid), b.transform.apply(scene.centroid))) > 0.02 * model.size;
    let mut out: Vec<Candidate> = Vec::new();
    for c in scored {
        if picked.iter().chain(&out).all(|p| distinct(&c, p)) {
            out.push(c);
            if out.len() == PARTIAL_FINALISTS {
                break;
            }
        }
    }
    out
}

/// Distinct candidates refined in the second tier.
const TIER2: usize = 4;

/// After the second tier's first round, a candidate above this many times
/// the best rmse stops. The twins it must keep were within 2 % of the truth
/// on every pair measured. The losers it drops sat at 2.1–2.3 × (the
/// 100,000-point pair: 0.39 and 0.42 against 0.19) and ran all 30
/// iterations, the longest of the tier.
const SECOND_CUT: f64 = 1.5;

/// Largest model the proposing stages (starts, twins, first tier) run on;
/// a larger one is strided down to it for them. At a million points the
/// first tier spent 2.6–2.9 s, most of it in the local shape of model
/// points met for the first time and in exact searches from far-off poses.
/// (The default CAD model, 200,000 surface samples, is not thinned.)
const COARSE_MODEL: usize = 200_000;

/// A twin of the winner goes on to the second tier's refinement only if,
/// after the short refinement on the small sample, its rmse is within this
/// factor of the winner's (measured on the 100,000-point pair: the true
/// pose 0.212 against the winner's 0.188 when proposals had lost it; the
/// other twins 12–17).
const CHALLENGE: f64 = 3.0;

/// A final within 2° of a twin, with an rmse within this factor of the
/// winner's, already stands for that twin.
const KNOWN: f64 = 1.1;

/// A share of the scene this close to the model means the scene lies inside it.
pub(crate) const FULL_OVERLAP: f64 = 0.9;

/// Curved points: κ_max above this multiple of the median κ_max.
const CURVED: f64 = 4.0;

/// Share of `sample` within `reach` of the model after `t`.
fn common_share(sample: &[V3], model: &Prepared, t: &Rigid, reach: f64) -> f64 {
    let r2 = reach * reach;
    sample.iter().filter(|p| model.tree.nearest_within(&t.apply(**p), r2).is_some()).count() as f64 / sample.len().max(1) as f64
}

/// Signed permutation matrices with det +1 (all 24, or the 4 sign flips).
fn axis_maps(all: bool) -> Vec<[[f64; 3]; 3]> {
    let perms: &[[usize; 3]] = if all { &[[0, 1, 2], [0, 2, 1], [1, 0, 2], [1, 2, 0], [2, 0, 1], [2, 1, 0]] } else { &[[0, 1, 2]] };
    let mut out = Vec::new();
    for p in perms {
        for s in 0..8u32 {
            let sg = [if s & 1 == 0 { 1.0 } else { -1.0 }, if s & 2 == 0 { 1.0 } else { -1.0 }, if s & 4 == 0 { 1.0 } else { -1.0 }];
            let mut m = [[0.0; 3]; 3];
            for i in 0..3 {
                m[i][p[i]] = sg[i];
            }
            let det = Matrix3::from_fn(|i, j| m[i][j]).determinant();
            if det > 0.0 {
                out.push(m);
            }
        }
    }
    out
}

/// Every candidate, best (largest common point set) first, each refined by
/// a short trimmed ICP; `search` adds the rotation grid to the principal poses.
///
/// With `overlap` (features of scene and model, parameters), the first
/// stage refines each pose by the overlapping alignment (eq. 4-9) instead of
/// point-to-point ICP.
pub fn coarse_pca(scene: &Prepared, model: &Prepared, search: bool, overlap: Option<(&Features, &Features, &OverlapParams)>) -> Result<Vec<Candidate>, RegistrationError> {
    coarse_pca_sharing(scene, model, search, false, overlap, None)
}

/// What one run of [`coarse_pca`] leaves for another on the same two sets
/// with the same options (but for the partial-scene starts): a run with
/// the scene facing the other way, or the partial-scene retry. Everything
/// kept is what the later run would compute again, to the bit.
///
/// - The overlapping alignment's refined starts. They read no side
///   ([`Facing`](super::Facing)), so both sides share them (the
///   point-to-point starts of `pca` refuse pairs by side: never kept).
/// - Per side of the scene, the first tier's candidates before the
///   partial-scene starts join them (the starts' finalists and their
///   half-turn twins): the retry adds the partial-scene starts to these
///   instead of refining the same starts and twins again (view 1's x > 0
///   half onto the CAD mesh: 0.77 s of its retry's 3.6 s on the first
///   side, 0.17 s on the second).
#[derive(Default)]
pub struct CoarseMemo {
    starts: std::sync::OnceLock<Vec<Candidate>>,
    picked: std::sync::Mutex<Vec<(SideKey, Vec<Candidate>)>>,
}

/// Which side a scene faces, as the memo tells runs apart: unknown,
/// outward normals, or the sensor's direction (bit for bit).
type SideKey = (u8, [u64; 3]);

fn side_key(scene: &Prepared) -> SideKey {
    match &scene.facing {
        super::Facing::Unknown => (0, [0; 3]),
        super::Facing::Outward(_) => (1, [0; 3]),
        super::Facing::Toward(d) => (2, d.map(f64::to_bits)),
    }
}

impl CoarseMemo {
    fn picked_for(&self, key: SideKey) -> Option<Vec<Candidate>> {
        let kept = self.picked.lock().unwrap_or_else(|e| e.into_inner());
        kept.iter().find(|(k, _)| *k == key).map(|(_, p)| p.clone())
    }

    fn remember(&self, key: SideKey, picked: &[Candidate]) {
        let mut kept = self.picked.lock().unwrap_or_else(|e| e.into_inner());
        if kept.iter().all(|(k, _)| *k != key) {
            kept.push((key, picked.to_vec()));
        }
    }
}

/// [`coarse_pca`], taking what a previous run on the same sets left in
/// `memo` (see [`CoarseMemo`]), and leaving there what this run computes.
pub(crate) fn coarse_pca_sharing(scene: &Prepared, model: &Prepared, search: bool, partial: bool, overlap: Option<(&Features, &Features, &OverlapParams)>, memo: Option<&CoarseMemo>) -> Result<Vec<Candidate>, RegistrationError> {
    let near = |v: &[f64; 3]| v[1] > NEAR_EQUAL * v[0] || v[2] > NEAR_EQUAL * v[1];
    let maps = axis_maps(search || near(&scene.variances) || near(&model.variances));
    let (es, em) = (scene.axes, model.axes);
    let mut starts: Vec<Rigid> = maps
        .iter()
        .map(|m| {
            // R = Em · M · Esᵀ maps scene axis j to ± model axis.
            let mut r = [[0.0; 3]; 3];
            for i in 0..3 {
                for j in 0..3 {
                    r[i][j] = (0..3).map(|a| (0..3).map(|b| em[a][i] * m[a][b] * es[b][j]).sum::<f64>()).sum();
                }
            }
            Rigid { r, t: [0.0; 3] }
        })
        .collect();
    // A sparse scene (probe points: hundreds) has no principal frame worth
    // trusting against a dense model, and each start costs little: always
    // search the grid, refined point-to-plane.
    let sparse = scene.points.len() < super::SPARSE_SCENE;
    // ... and its k-NN curvature is meaningless, so no feature matching.
    let overlap = if sparse { None } else { overlap };
    // (After the line above: a sparse scene's starts are point-to-plane
    // runs that read the side, so they are never shared.)
    let shared = memo.map(|m| &m.starts).filter(|_| overlap.is_some());
    if search || sparse {
        starts.extend(uniform_rotations(GRID, 0x5EED));
    }
    for s in starts.iter_mut() {
        s.t = sub(model.centroid, s.rotate(scene.centroid));
    }
    // The stages that only propose poses (starts, twins, first tier) run on
    // a model of at most `COARSE_MODEL` points; the second tier, which
    // ranks, on the whole model.
    let thinned = match model.points.len() > COARSE_MODEL {
        true => Some(model.thinned(model.points.len().div_ceil(COARSE_MODEL))?),
        false => None,
    };
    let full_model = model;
    let proposing: &Prepared = thinned.as_ref().unwrap_or(full_model);
    let model = proposing;
    // Every sample of about `n` scene points is strided by `step_of(n)`, and
    // its oriented normals (when both sides are known, see `Facing`) by the
    // same step, so the two stay index for index.
    let step_of = |n: usize| (scene.points.len() / n).max(1);
    let sample_of = |n: usize| -> Vec<V3> { scene.points_strided(step_of(n)) };
    let facing_of = |n: usize| scene.oriented_normals_strided(step_of(n), model);
    let (small, large) = (sample_of(SAMPLE), sample_of(8 * SAMPLE));
    let (small_step, large_step) = (step_of(SAMPLE), step_of(8 * SAMPLE));
    let (small_facing, large_facing) = (facing_of(SAMPLE), facing_of(8 * SAMPLE));
    let reach = 3.0 * model.spacing_floored();
    // The starts and the twins pair with the k-d tree's approximate nearest
    // point: from poses tens of degrees off, an exact search backtracks
    // through much of the tree (views 1 -> 2: 24 starts 0.90 s exact, 0.08 s
    // approximate; twins 0.36 s and 0.03 s; same poses out of the second
    // tier on all three view pairs). The tiers that rank pair exactly:
    // approximate pairs there let the twin win on views 3 -> 1. Besl–McKay
    // acceleration is off: in 12 iterations it seldom fires (views 3 -> 1:
    // the same candidates, poses and times, 4.8–5.6 s either way).
    let short = IcpParams { max_iterations: if sparse { 30 } else { 12 }, approximate_iterations: usize::MAX, accelerate: false, ..IcpParams::default() };
    let first_fine = if sparse { Fine::PointToPlane } else { Fine::PointToPoint };
    let axes = [model.axes[0], model.axes[1], model.axes[2], dominant_normal(model)];
    // A pose's half turn about `axis`, translation re-aligned on the
    // centroids of the scene and of `on`; each is refined (`twin`) on the
    // small sample. The principal axis is only near the symmetry axis (5.7°
    // off on pump-cover view 2), so the turned pose starts ~10° off and far
    // in translation: point-to-plane, which converges from there.
    // `about_centre`: instead, the pose turned about the line along `axis`
    // through the model's centroid, which keeps a partial scene where it
    // lay on the model (re-aligned on the centroids, half a part goes to
    // the middle of the whole: so for partial scenes both are tried).
    let turned = |pose: &Rigid, axis: V3, on: &Prepared, about_centre: bool| {
        let turn = Rigid::rotation(axis, std::f64::consts::PI);
        let mut t = Rigid { r: turn.after(pose).r, t: [0.0; 3] };
        t.t = if about_centre { add(sub(on.centroid, turn.rotate(on.centroid)), turn.rotate(pose.t)) } else { sub(on.centroid, t.rotate(scene.centroid)) };
        t
    };
    let twin = IcpParams { max_iterations: 30, approximate_iterations: usize::MAX, ..IcpParams::default() };
    // The starts, their finalists and the twins, or what a previous run on
    // the same sets and side left in `memo`.
    let key = side_key(scene);
    let remembered = memo.and_then(|m| m.picked_for(key));
    let mut picked: Vec<Candidate> = match remembered {
        Some(picked) => picked,
        None => {
            let clock = std::time::Instant::now();
            let run = || -> Vec<Candidate> {
                let refined: Vec<(Rigid, f64)> = match overlap {
                    Some((fs, fm, op)) => {
                        // (Built here: a run that takes shared starts needs none.)
                        let index = ClassIndex::new(model, fm);
                        super::phase("coarse: starts' class index", clock);
                        let m = Matcher { scene, fs, model, fm, index: Some(&index), step: small_step, p: op };
                        overlap_in_rounds(&starts, &m, op.iterations.max(1), 10.0 * model.spacing)
                    }
                    None => starts.par_iter().filter_map(|t| icp_unmeasured(&small, None, small_facing.as_deref(), model, *t, first_fine, &short).ok()).map(|o| (o.transform, o.rmse)).collect(),
                };
                // Each refined start scored for the ranking below: coverage picks
                // poses that put the scene on the model at all; curvature agreement
                // separates a near-symmetric twin from the truth.
                let curved = if sparse { Vec::new() } else { curved_points(scene, small_step).map(|(_, c)| c).unwrap_or_default() };
                refined
                    .into_par_iter()
                    .map(|(transform, rmse)| {
                        // (Not for a sparse scene: the k-NN curvature of probe points
                        // spread over the part is meaningless, and ranking its starts
                        // by it lost the true pose of a 20-point subset of the pump
                        // cover's probe, which then went 179.9° off; by coverage alone
                        // it lands.)
                        let agree = if sparse { 1.0 } else { curvature_agreement(&curved, scene, model, &transform, reach) };
                        let cover = common_share(&small, model, &transform, reach);
                        Candidate { transform, rmse, common: agree * cover.sqrt(), score: 0.0, share: 0.0 }
                    })
                    .collect()
            };
            let mut cands: Vec<Candidate> = match shared {
                Some(cache) => cache.get_or_init(run).clone(),
                None => run(),
            };
            super::phase(&format!("coarse: {} starts", starts.len()), clock);
            if super::timing_level() >= 2 {
                eprintln!("[shape] after the starts: model {} of {} points", model.shapes_computed(), model.points.len());
            }
            if cands.is_empty() {
                return Err(RegistrationError::NoOverlap);
            }
            let by_common = |a: &Candidate, b: &Candidate| b.common.total_cmp(&a.common).then(a.rmse.total_cmp(&b.rmse));
            cands.sort_by(by_common);
            // Distinct finalists (first-stage rank: coverage × curvature agreement of
            // the curved points), refined point-to-plane on a larger sample.
            let mut picked: Vec<Candidate> = Vec::new();
            for c in &cands {
                if picked.iter().all(|p| c.transform.after(&p.transform.inverse()).angle_deg() > 5.0) {
                    picked.push(*c);
                    if picked.len() == FINALISTS {
                        break;
                    }
                }
            }
            // Near-symmetric parts: the twin of a pose is a half turn about one of
            // the model's principal axes (for a plate, the normal — the pump cover's
            // bore axis). Its basin is as large as the truth's, but the rotation grid
            // fell into the twin's every time; so each leading pose's three half-turn
            // twins are tried too, translation re-aligned on the centroids (from the
            // true rotation so aligned, ICP reaches the true pose: measured 0.04°).
            let clock = std::time::Instant::now();
            let leaders: Vec<Candidate> = picked.iter().take(2).copied().collect();
            // In parallel, in a fixed order (each refinement is deterministic).
            let turns: Vec<(Rigid, V3)> = leaders.iter().flat_map(|c| axes.map(|axis| (c.transform, axis))).collect();
            // In rounds: a twin still far off after the first 10 iterations (10 ×
            // the best twin's rmse and 10 model spacings, the first tier's own cut)
            // stops there. On the 100,000-point pair of `registration_scale` the 4
            // that stop were at 14–25 mm after 10 and 13–32 mm after 30, the 4 that
            // converge at 0.33–0.69 after 10 (0.20–0.21 after 30).
            // A twin whose rotation a candidate already holds (within `HELD`) is
            // not refined: that candidate stands for it in the first tier, which
            // refines it from its own, already refined, pose. On the
            // 100,000-point pair of `registration_scale` all 8 twins were within
            // 0.4–1.7° of a candidate, and their refinements ended where those
            // candidates' did (the first tier's rmse 0.1856, 0.1916 twice each).
            let held = |t: &Rigid| picked.iter().any(|c| t.after(&c.transform.inverse()).angle_deg() <= HELD);
            let turned_starts: Vec<(Rigid, f64)> = turns.iter().map(|(pose, axis)| (turned(pose, *axis, model, false), 0.0)).filter(|(t, _)| !held(t)).collect();
            let twins: Vec<Candidate> =
                refine_in_rounds(&turned_starts, &small, small_facing.as_deref(), model, &twin, 10.0, 10.0 * model.spacing).into_iter().map(|(transform, rmse)| Candidate { transform, rmse, common: 0.0, score: 0.0, share: 0.0 }).collect();
            // Twins that stayed far off after their 30 iterations go now, by the
            // same cut: the first tier would spend its first round on them and
            // then drop them.
            let best_twin = twins.iter().map(|c| c.rmse).fold(f64::INFINITY, f64::min);
            for c in twins.into_iter().filter(|c| c.rmse <= 10.0 * best_twin || c.rmse <= 10.0 * model.spacing) {
                push_new_pose(&mut picked, c, scene.centroid, model.size);
            }
            super::phase("coarse: twins", clock);
            if super::timing_level() >= 2 {
                eprintln!("[shape] after the twins: model {} of {} points", model.shapes_computed(), model.points.len());
            }
            if let Some(m) = memo {
                m.remember(key, &picked);
            }
            picked
        }
    };
    if partial && !sparse {
        let clock = std::time::Instant::now();
        let found = partial_candidates(scene, model, &small, small_facing.as_deref(), &picked);
        if super::timing_level() >= 1 {
            for c in &found {
                eprintln!("[partial] candidate: share {:.3}, plane rms {:.4e}, rmse {:.4}", c.share, c.score, c.rmse);
            }
        }
        picked.extend(found);
        super::phase("coarse: partial-scene starts", clock);
    }
    // Two tiers: every candidate refined on 2,000 points, those converging
    // to one pose merged, the `TIER2` best distinct ones refined on 8,000.
    // (Ranking on 4,000 points and 20 iterations alone picked the twin on
    // views 1 → 2: the residuals differ by 1.5 %; here the twin and the
    // truth both reach the second tier.)
    let clock = std::time::Instant::now();
    let mid = sample_of(2 * SAMPLE);
    let mid_facing = facing_of(2 * SAMPLE);
    let first = IcpParams { max_iterations: 20, ..IcpParams::default() };
    // After the first round, candidates with 10 × the best rmse and more
    // than 10 model spacings stop: on the pump-cover views and the
    // 100,000-point pair these sat at 10–14 mm from the first iteration to
    // the last, and cost the most (their pairs are far, the searches long).
    // (Its first pairing is unbounded: bounded by each start's own rmse, it
    // sent other losers to the second tier and gained no time.)
    let starts: Vec<(Rigid, f64)> = picked.iter().map(|c| (c.transform, 0.0)).collect();
    let mut pre: Vec<Candidate> = refine_in_rounds(&starts, &mid, mid_facing.as_deref(), model, &first, 10.0, 10.0 * model.spacing)
        .into_par_iter()
        .map(|(transform, rmse)| Candidate { transform, rmse, common: 0.0, score: 0.0, share: common_share(&mid, model, &transform, reach) })
        .collect();
    if super::timing_level() >= 2 {
        for c in &pre {
            let d = c.transform.after(&pre[0].transform.inverse());
            eprintln!("[tier1] candidate {:.2}° from the first: rmse {:.4}, share {:.3}", d.angle_deg(), c.rmse, c.share);
        }
    }
    let full_pre = pre.iter().map(|c| c.share).fold(0.0, f64::max);
    pre.sort_by(|a, b| {
        let inside = |c: &Candidate| full_pre >= FULL_OVERLAP && c.share >= full_pre - 0.02;
        inside(b).cmp(&inside(a)).then(a.rmse.total_cmp(&b.rmse))
    });
    let mut kept: Vec<Candidate> = Vec::new();
    for c in pre {
        let distinct = kept.iter().all(|k| {
            let d = c.transform.after(&k.transform.inverse());
            let q = k.transform.apply(scene.centroid);
            d.angle_deg() > 1.0 || norm(sub(d.apply(q), q)) > 0.01 * model.size
        });
        if distinct {
            kept.push(c);
            if kept.len() == TIER2 {
                break;
            }
        }
    }
    super::phase(&format!("coarse: first tier ({} candidates)", picked.len()), clock);
    if super::timing_level() >= 2 {
        eprintln!("[shape] after the first tier: model {} of {} points", model.shapes_computed(), model.points.len());
    }
    let model = full_model;
    let reach = 3.0 * model.spacing_floored();
    let clock = std::time::Instant::now();
    // In two rounds too, with a tighter cut (`SECOND_CUT`). (Before the
    // first pairing was bounded, below, no cut was safe here: the true pose
    // of the 100,000-point pair was at 1.00 after 10 iterations, still
    // sliding, against its twin's 0.19; a cut at 3 × the best picked the
    // twin. Bounded, it converges in 6.)
    let longer = IcpParams { max_iterations: 30, ..IcpParams::default() };
    // The first pairing bounded by the first tier's rmse, like any later
    // one: unbounded, the non-overlap's far pairs dragged the true pose of
    // the 100,000-point pair from rmse 0.19 to 5.6 in one step, and it took
    // 16 more to come back.
    let starts: Vec<(Rigid, f64)> = kept.iter().map(|c| (c.transform, c.rmse)).collect();
    // A second-tier pose scored for the ranking below.
    let large_curved = curved_points(scene, large_step).map(|(_, c)| c).unwrap_or_default();
    let finalist = |(transform, rmse): (Rigid, f64)| {
        let agree = curvature_agreement(&large_curved, scene, model, &transform, reach);
        let (score, share) = plane_score(&large, model, &transform, 2.0 * model.spacing_floored());
        Candidate { transform, rmse, common: agree, score, share }
    };
    let mut finals: Vec<Candidate> = refine_in_rounds(&starts, &large, large_facing.as_deref(), model, &longer, SECOND_CUT, 0.0).into_par_iter().map(finalist).collect();
    super::phase("coarse: second tier", clock);
    if finals.is_empty() {
        return Err(RegistrationError::NoOverlap);
    }
    // Ranked by the point-to-plane residual. (Curvature agreement, tried as
    // the rank, preferred the twin: 0.25 against 0.10 for the true pose on
    // pump-cover views 1 → 2, whose residuals are 0.1689 against 0.1664.)
    // Ranked by the point-to-point residual over the kept pairs — except
    // when some pose puts (nearly) the whole scene on the model: then the
    // scene lies inside the model (probe points on a CAD model, ξ0 ≈ 1),
    // and a pose leaving points off the model is wrong however well the
    // rest fits (the 180° twin of the pump cover's probe points leaves the
    // 16 pin-hole points off and fits the others as well as the truth).
    let rank = |finals: &mut Vec<Candidate>| {
        let full = finals.iter().map(|f| f.share).fold(0.0, f64::max);
        let inside = |f: &Candidate| full >= FULL_OVERLAP && f.share >= full - 0.02;
        finals.sort_by(|a, b| inside(b).cmp(&inside(a)).then(if full >= FULL_OVERLAP { a.score.total_cmp(&b.score) } else { a.rmse.total_cmp(&b.rmse) }));
    };
    rank(&mut finals);
    // The winner's half-turn twins, refined as the second tier refines: the
    // truth is its twin's twin, so proposing stages that lost the truth
    // cannot hand the twin an unchallenged win. Their short refinement
    // proposes, so it runs on the proposing model (at a million points, on
    // the full model it spent 0.45 s building the one-leaf search's tree).
    let clock = std::time::Instant::now();
    let winner = finals[0].transform;
    let variants: &[bool] = if partial && !sparse { &[false, true] } else { &[false] };
    let winner_turns: Vec<(V3, bool)> = axes.iter().flat_map(|&axis| variants.iter().map(move |&v| (axis, v))).collect();
    // Not when a final already holds that pose at nearly the winner's
    // rmse: before the short refinement, by the turned start's rotation
    // (the held twins above), and after it.
    let known = |t: &Rigid| finals.iter().any(|f| t.after(&f.transform.inverse()).angle_deg() <= HELD && f.rmse <= KNOWN * finals[0].rmse);
    let turned_winner: Vec<(Rigid, f64)> = winner_turns.iter().map(|&(axis, about_centre)| (turned(&winner, axis, proposing, about_centre), 0.0)).filter(|(t, _)| !known(t)).collect();
    // The short refinement in rounds, as the twins'.
    let challengers: Vec<Candidate> = refine_in_rounds(&turned_winner, &small, small_facing.as_deref(), proposing, &twin, 10.0, 10.0 * proposing.spacing)
        .into_par_iter()
        .filter_map(|(transform, rmse)| {
            // Only a twin that fits nearly as well goes on (the others cost
            // the most: far pairs).
            if known(&transform) || rmse > CHALLENGE * finals[0].rmse {
                return None;
            }
            refine_in_rounds(&[(transform, rmse)], &large, large_facing.as_deref(), model, &longer, SECOND_CUT, 0.0).into_iter().next().map(finalist)
        })
        .collect();
    // A challenger at a final's pose replaces it when it fits better (that
    // final had stopped short of converging), and joins them otherwise.
    for c in challengers {
        match finals.iter_mut().find(|f| c.transform.after(&f.transform.inverse()).angle_deg() <= 1.0) {
            Some(f) if c.rmse < f.rmse => *f = c,
            Some(_) => {}
            None => finals.push(c),
        }
    }
    rank(&mut finals);
    super::phase("coarse: the winner's twins", clock);
    if super::timing_level() >= 1 {
        for f in &finals {
            let d = f.transform.after(&finals[0].transform.inverse());
            eprintln!("[coarse] final {:.2}° from best: plane rms {:.4e} over {:.3}, rmse {:.4}, agreement {:.2}", d.angle_deg(), f.score, f.share, f.rmse, f.common);
        }
    }
    Ok(finals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_new_pose_drops_a_pose_met_to_rounding_only() {
        let at = |t: Rigid| Candidate { transform: t, rmse: 0.2, common: 0.0, score: 0.0, share: 0.0 };
        let pose = Rigid { t: [10.0, -4.0, 2.5], ..Rigid::rotation(normalize([0.2, 0.9, -0.3]), 1.1) };
        let centroid = [30.0, 5.0, -2.0];
        let mut picked = vec![at(pose)];
        // Turned by 1.4e-10 rad and shifted by 2e-9 (a 100 mm part), as
        // twins met on the 100,000-point pair: dropped.
        let met = Rigid::rotation([0.0, 0.0, 1.0], 1.4e-10).after(&pose);
        push_new_pose(&mut picked, at(Rigid { t: add(met.t, [2e-9, 0.0, 0.0]), ..met }), centroid, 100.0);
        assert_eq!(picked.len(), 1);
        // 1e-4° or 1e-6 mm away is another pose.
        push_new_pose(&mut picked, at(Rigid::rotation([0.0, 0.0, 1.0], 1e-4_f64.to_radians()).after(&pose)), centroid, 100.0);
        push_new_pose(&mut picked, at(Rigid { t: add(pose.t, [0.0, 1e-6, 0.0]), ..pose }), centroid, 100.0);
        assert_eq!(picked.len(), 3);
    }
}
