//! Registration of partial scans and probe points (thesis chapter 4): bring a
//! scene into a model's frame without known correspondences.
//!
//! - [`coarse_pca`]: principal poses (eq. 4-1 to 4-8), every proper
//!   rotation between the two principal frames tried and kept by a short
//!   trimmed ICP, so PCA's sign and order ambiguity cannot pick a wrong one;
//! - [`icp`]: the fine step, trimmed, with four pairings on one code path:
//!   point-to-point (Besl–McKay), point-to-plane, the thesis' CFR
//!   geometric distance d_g = λ d_e + (1 − λ) k d_c (eq. 4-12 to 4-16), and
//!   point-to-plane onto the model's IMLS surface;
//! - [`pose_covariance`]: the result's standard uncertainty from its final
//!   pairs;
//! - [`undetermined_motions`]: what the final pairs leave free (a located
//!   rotation axis, a screw, a slide), named;
//! - [`accelerate_besl_mckay`]: Besl–McKay's line/parabola extrapolation
//!   of steady point-to-point and CFR steps;
//! - [`rigid`]: the transform and its estimators (SVD with the reflection
//!   fix, Horn's quaternion, the linearised point-to-plane step);
//! - [`Prepared`] (`prepared.rs`): a point set made ready, its tree,
//!   frame, spacing and per-point local shape;
//! - `planar_scene_on_a_plane.rs`: whether a planar scene lies on one of
//!   the model's planes, and which others it would fit as well.
//!
//! Knows nothing of files or the store: arrays in, a transform and figures
//! out. Degenerate input (too few points, collinear or coplanar sets, no
//! overlap) is an error or a reported ambiguity, never a confident answer.

pub mod accelerate_besl_mckay;
pub mod coarse_overlap;
pub mod coarse_pca;
pub mod icp;
pub mod multi_view;
pub mod partial_scene_starts;
mod planar_scene_on_a_plane;
pub mod pose_covariance;
mod prepared;
pub mod refine_onto_nominal;
pub mod rigid;
pub mod scan_view_axis;
pub mod undetermined_motions;

use rayon::prelude::*;

pub use coarse_pca::CoarseMemo;
use planar_scene_on_a_plane::{planar_scene_note, planar_scene_on_a_plane};
pub(crate) use prepared::median_spacing;
pub use prepared::{Facing, Prepared, SHAPE_NEIGHBOURS};
pub use undetermined_motions::{undetermined_note, Undetermined};

use crate::geom::point_cloud::PointCloud;
use crate::geom::vec3::*;

/// Why a registration could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RegistrationError {
    #[error("{what} has {n} points; at least {min} are needed")]
    TooFewPoints { what: &'static str, n: usize, min: usize },
    #[error("{what}: all points are (nearly) collinear, so no rotation about that line is determined")]
    Collinear { what: &'static str },
    #[error("{what}: all points coincide, so no rotation is determined")]
    Coincident { what: &'static str },
    #[error("no pairs within reach: the scene does not overlap the model from this start")]
    NoOverlap,
    #[error("the pairs do not determine a rigid motion (degenerate correspondence set)")]
    Degenerate,
    #[error("the facing given does not fit the points: one unit outward normal per point, or one unit sensor direction")]
    BadFacing,
    #[error("{what}: {shapes} local shapes given for {points} points")]
    ShapeCount { what: &'static str, points: usize, shapes: usize },
}

/// The coarse step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Coarse {
    /// Principal poses and a uniform grid of rotations about the centroids,
    /// each refined by a short ICP, kept by the largest common point set.
    Search,
    /// Principal poses only (eq. 4-1 to 4-8), all proper candidates.
    Pca,
    /// Principal poses refined by the overlapping alignment on
    /// (surface type, curvedness) matches (eq. 4-9 to 4-11).
    Overlap,
    /// Start from the identity (the data are roughly aligned already).
    None,
}

/// Everything a registration run depends on (recorded as its parameters).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Options {
    pub coarse: Coarse,
    pub fine: icp::Fine,
    pub icp: icp::IcpParams,
    /// Scene points used by the fine iterations (evenly strided); a last
    /// pass runs on all of them.
    pub sample: usize,
    /// The overlapping alignment's feature threshold and iterations.
    pub overlap: coarse_overlap::OverlapParams,
    /// Point-to-plane only: also register the model onto the scene and
    /// average the two results (cancels the role-dependent bias).
    pub symmetric: bool,
    /// The scene may cover only part of the model: the coarse step also
    /// refines [`partial_scene_starts`](partial_scene_starts::partial_scene_starts)
    /// (no centroid or principal-axis alignment). Costs about 1.5 s on the
    /// pump cover, so off by default; `geom register` retries with it when
    /// a pose leaves a mesh model's scene off the mesh.
    pub partial_scene: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options { coarse: Coarse::Overlap, fine: icp::Fine::PointToPlane, icp: icp::IcpParams::default(), sample: 20_000, overlap: coarse_overlap::OverlapParams::default(), symmetric: false, partial_scene: false }
    }
}

/// A registration result.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Registration {
    /// Maps scene coordinates into the model frame.
    pub transform: rigid::Rigid,
    pub iterations: usize,
    pub rmse: f64,
    pub pairs: usize,
    pub overlap: f64,
    /// Null, or what the data leave undetermined.
    pub ambiguity: Option<String>,
    pub coarse_candidates: usize,
    /// ξ0, ξ1 of the overlapping alignment at the chosen pose (eq. 4-10,
    /// 4-11), with `Coarse::Overlap`.
    pub coarse_overlap: Option<(f64, f64)>,
    /// Smallest over largest eigenvalue of the point-to-plane normal matrix
    /// at the final pairs (rotations scaled by the model size): how well the
    /// data pin the least constrained motion.
    pub conditioning: f64,
    /// The motions the final pairs leave undetermined (model frame): a
    /// turned part's rotation about its located axis, a plane's spin and
    /// slides; empty when the pose is determined. Named in `ambiguity` too.
    pub undetermined: Vec<Undetermined>,
    /// The pose's standard uncertainty from the final pairs (what the noise
    /// alone allows: a lower bound, see [`pose_covariance`]); None when a
    /// motion is undetermined. With `--symmetric`, the forward run's.
    pub uncertainty: Option<pose_covariance::PoseCovariance>,
    /// With `Options::symmetric`: how far apart the two runs that the pose
    /// averages ended, an estimate of the fine step's bias that
    /// `uncertainty` cannot see (see [`RoleSwap`]); None otherwise.
    pub role_swap: Option<RoleSwap>,
}

/// The forward run (scene onto model) and the inverse of the reverse run
/// (model onto scene, from the forward result), both scene → model, and
/// half their difference, which is how far the kept mean lies from either.
///
/// Why it is reported: on partial views the fine step's fixed point is
/// biased by how sampled edges and fillets are paired, the bias changes
/// when scene and model swap roles, and the least-squares `uncertainty`
/// (the residuals' scatter) cannot see it. Were the two runs' errors
/// independent and alike, half their difference would scatter as the
/// mean's error does. Measured on the pump-cover views
/// (docs/registration.md, *The translation bias*).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct RoleSwap {
    pub forward: rigid::Rigid,
    pub reverse: rigid::Rigid,
    /// Half the angle of the rotation between them, degrees.
    pub rotation_deg: f64,
    /// Half the distance between where they put the scene's centroid
    /// (input units), along `direction` (model frame, unit; zero when
    /// they agree exactly).
    pub translation: f64,
    pub direction: V3,
    /// Midway between the two (model frame): where the kept mean pose puts
    /// the scene's centroid, up to the square of their angle.
    pub at: V3,
}

impl RoleSwap {
    /// `centroid`: the scene's, in the scene frame.
    pub fn between(forward: rigid::Rigid, reverse: rigid::Rigid, centroid: V3) -> RoleSwap {
        let rotation_deg = 0.5 * forward.after(&reverse.inverse()).angle_deg();
        let (f, r) = (forward.apply(centroid), reverse.apply(centroid));
        let d = sub(f, r);
        let length = norm(d);
        let direction = if length > 0.0 { scale(d, 1.0 / length) } else { [0.0; 3] };
        RoleSwap { forward, reverse, rotation_deg, translation: 0.5 * length, direction, at: scale(add(f, r), 0.5) }
    }

    /// For a scene that had been moved by `first` before it was registered:
    /// both runs composed after it, so they map the unmoved scene (the
    /// halves and `at` are unchanged).
    pub fn after(&self, first: &rigid::Rigid) -> RoleSwap {
        RoleSwap { forward: self.forward.after(first), reverse: self.reverse.after(first), ..*self }
    }
}

/// Final rmse above this many model point spacings is reported as a poor fit.
pub const POOR_FIT: f64 = 3.0;

/// A second distinct coarse pose whose residual is within this factor of
/// the best one's is reported as an ambiguity.
const AMBIGUOUS: f64 = 1.02;

/// Two clearly different coarse poses (best first, `finals`) that fit
/// equally well: what is undetermined, in words. A pose that differs from
/// the best by a turn is named by its angle and axis; one that differs only
/// by a shift (under 1°, the scene's centroid `centroid` moved more than 1 %
/// of the model's `size`), by the shift's length and direction.
///
/// "Equally well" is what ranked them: the rmse, or, when some pose puts
/// (nearly) the whole scene on the model (`coarse_pca::FULL_OVERLAP`), the
/// share and the plane residual. (Judged by rmse there, the half turn of
/// scan view 1 on its CAD mesh, sensor side given, was reported as fitting
/// as well, rmse 0.2229 against 0.2237, while it left 2.8 % more of the
/// scan off the mesh and had a 31 % larger plane residual.)
///
/// A sparse scene of `n` points (probe points) is judged with the margins
/// its few residual degrees of freedom leave ([`sparse_margins`]).
fn coarse_ambiguity(finals: &[coarse_pca::Candidate], centroid: V3, size: f64, n: usize) -> Option<String> {
    let best = finals.first()?;
    let (second, apart) = finals.iter().skip(1).find_map(|k| poses_apart(&best.transform, &k.transform, centroid, size).map(|a| (k, a)))?;
    let full = finals.iter().map(|f| f.share).fold(0.0, f64::max);
    let (ratio, share_gap) = if n < SPARSE_SCENE { sparse_margins(n, full, second.share) } else { (AMBIGUOUS, 0.02) };
    let (equal, fit) = match full >= coarse_pca::FULL_OVERLAP {
        true => (
            second.share >= full - share_gap && second.score <= ratio * best.score,
            format!("fit equally well (plane residual {:.4} vs {:.4}, {:.1} % and {:.1} % of the scene on the model)", best.score, second.score, 100.0 * best.share, 100.0 * second.share),
        ),
        false => (second.rmse <= ratio * best.rmse, format!("fit equally well (rmse {:.4} vs {:.4})", best.rmse, second.rmse)),
    };
    if !equal {
        return None;
    }
    let fit = match n < SPARSE_SCENE {
        true => format!("{fit}, as far as {n} points can tell ({} beyond the pose's 6 degrees of freedom)", n.saturating_sub(6)),
        false => fit,
    };
    let (words, turn) = apart;
    Some(match turn {
        true => format!("coarse: {words} {fit}; the shape may be symmetric"),
        false => format!("coarse: {words} {fit}; the shape may repeat along it"),
    })
}

/// A sparse scene with less of it than this within reach of the model at
/// the final pose carries a note.
const SPARSE_OVERLAP: f64 = 0.5;

/// Scenes with fewer points (fewer residual degrees of freedom than the
/// pose's 6) always carry a note that other poses may fit as well.
pub const FEW_POINTS: usize = 12;

/// How far apart two poses of a sparse scene of `n` points may score and
/// still fit "equally well": (the factor on the residual, the share of the
/// scene on the model, given the two shares `a` and `b`). With `n` points
/// a pose leaves d = n − 6 residual degrees of freedom, and the ratio of
/// two residual sums of squares over d each that the noise alone gives is
/// below exp(2 · 1.645 / √d) 19 times in 20 (log F(d, d) is near normal
/// with variance 4/d; F(4, 4)'s 95 % point is 6.39, this gives 5.18;
/// F(34, 34) 1.77 and 1.76), so residuals, their square roots, within
/// exp(1.645 / √d). The shares as two proportions of n: within 1.96
/// standard deviations of their difference, √(2 p̄ (1 − p̄) / n) at their
/// mean p̄, and at least one point (1.5 / n). Never tighter than a dense
/// scene's (`AMBIGUOUS`, 2 %). Why: random subsets of 8 to 20 of the pump
/// cover's 208 probe points went to its near-symmetric twin with no note
/// (docs/registration-log.md, *Few probe points*): their twin and truth
/// 16–24 % apart in plane residual, and the truth with 2 or 3 of 20 points
/// farther from the faceted CAD mesh than two spacings (points in the pin
/// holes), where the twin had 1. Six points (d = 0) fit any pose they
/// reach exactly. The whole probe's twin leaves 16 of 208 points off
/// (7.7 %), beyond the 3.7 % this allows.
fn sparse_margins(n: usize, a: f64, b: f64) -> (f64, f64) {
    let d = n.saturating_sub(6);
    let ratio = if d == 0 { f64::INFINITY } else { (1.645 / (d as f64).sqrt()).exp() };
    let n = n.max(1) as f64;
    let mean = (0.5 * (a + b)).clamp(0.0, 1.0);
    let gap = (1.96 * (2.0 * mean * (1.0 - mean) / n).sqrt()).max(1.5 / n);
    (ratio.max(AMBIGUOUS), gap.max(0.02))
}

/// The nudge of the valley test ([`sparse_valley`]): the largest
/// displacement of a scene point, in model spacings. Within the fine
/// step's reach (at least 2 spacings), so a determined motion's pairs
/// pull the pose back.
const VALLEY_NUDGE: f64 = 1.5;

/// A nudged pose that keeps more than this share of the nudge along the
/// nudged motion has not come back.
const VALLEY_STAYED: f64 = 0.2;

/// The motions a sparse scene's fit does not hold (its valley test): each
/// direction of the final normal matrix above `FLAT_SHARE` of the largest
/// eigenvalue (`out.directions`, unit (ω·L, t) about `out.centre`, L the
/// model size), flattest first, is nudged both ways (`VALLEY_NUDGE`) and
/// the fine step run again from there. A determined motion comes back
/// (the point-to-plane step is a Gauss–Newton one: the linear part of a
/// determined motion is undone in one step); a free one stays, fitting as
/// well. Returns the free directions, each with the share of its nudge
/// its pose kept along it, and the best-fitting pose any nudge reached if
/// it fits better than `out` beyond `sparse_margins`' ratio: a direction is
/// free when its pose kept more than `VALLEY_STAYED` of the nudge with an
/// rmse and pair count within `sparse_margins` of `out`'s. The nudged runs
/// are point-to-plane ones, so `out` must be a point-to-plane or IMLS
/// result: a point-to-point or CFR fixed point lies elsewhere (0.2° off on
/// the pump-cover views), and a run from it would not come back to it.
///
/// Why: the noise test of the normal matrix (`noise_level_directions`)
/// needs dense pairs; probe points give too few. 88 probe points on the
/// pump cover's planes and its boss's coaxial fillet, onto scan view 3,
/// whose spin about the boss axis nothing in them fixes, ended 1.5–2.1°
/// off about it with an uncertainty of 0.03–0.05° and no note: a point or
/// two by the plate's rim (normals blended with the chamfer) and the
/// noise of the scan's normals held the spin at that pose. Probe points
/// on three parallel planes (plate top and the two boss tops) onto view 1
/// leave the spin and both slides free, and one such plan ended 0.79° /
/// 1.1 mm off with an uncertainty and no note when only the flattest
/// direction was tested.
fn sparse_valley(s: &Prepared, m: &Prepared, out: &icp::Outcome, o: &Options) -> (Vec<([f64; 6], f64)>, Option<icp::Outcome>) {
    let mut free = Vec::new();
    let mut best: Option<icp::Outcome> = None;
    if !(out.rmse.is_finite()) {
        return (free, best);
    }
    let l = m.size.max(1e-300);
    let moved: Vec<V3> = s.points.iter().map(|p| out.transform.apply(*p)).collect();
    let nudge = VALLEY_NUDGE * m.spacing_floored();
    let (ratio, _) = sparse_margins(s.points.len(), 1.0, 1.0);
    // The nudged runs are point-to-plane ones after an IMLS fit too:
    // its smooth surface across a rim held the free spin of two view-3
    // plans (their nudged IMLS runs came back to 0.0001 of the nudge). The
    // question is what the data hold, and the Gauss–Newton step on the
    // tangent planes asks it; its poses are then not kept (the caller).
    let o = Options { fine: icp::Fine::PointToPlane, icp: icp::IcpParams { start_rmse: out.rmse, ..o.icp }, ..*o };
    // (Those below `FLAT_SHARE` are free already. The others all: a pose
    // that is no minimum along a well-conditioned motion is found so too,
    // 20 probe points 179.98° off at a loose fit among them.)
    for &(v, _) in out.directions.iter().filter(|d| d.1 >= icp::FLAT_SHARE) {
        let omega = scale([v[0], v[1], v[2]], 1.0 / l);
        let slide = [v[3], v[4], v[5]];
        let unit = moved.iter().map(|x| norm(add(cross(omega, sub(*x, out.centre)), slide))).fold(0.0, f64::max);
        if !(unit > 0.0) {
            continue;
        }
        let k = nudge / unit;
        for sign in [1.0, -1.0] {
            let w = scale(omega, sign * k);
            let turn = match norm(w) {
                a if a > 0.0 => rigid::Rigid::rotation(w, a),
                _ => rigid::Rigid::IDENTITY,
            };
            // x ↦ turn(x − c) + c + t, c the centre the motion is about.
            let t = add(sub(out.centre, turn.apply(out.centre)), scale(slide, sign * k));
            let start = rigid::Rigid { r: turn.r, t }.after(&out.transform);
            let Ok((again, _)) = fine(s, m, start, &o) else { continue };
            // What is left of the nudge: the relative motion's component
            // along `v`, in (ω·L, t) about the centre, over the nudge's. (Not
            // the pose's whole displacement: along a motion that is free too,
            // the run drifts, and that drift says nothing of this one.)
            let d = again.transform.after(&out.transform.inverse());
            let omega_d = scale(d.axis(), d.angle_deg().to_radians() * l);
            let t_d = sub(d.apply(out.centre), out.centre);
            let along = (0..3).map(|r| omega_d[r] * v[r] + t_d[r] * v[r + 3]).sum::<f64>();
            let stayed = sign * along / k;
            let (_, gap) = sparse_margins(s.points.len(), again.pairs as f64 / s.points.len() as f64, out.pairs as f64 / s.points.len() as f64);
            let kept = again.pairs as f64 >= out.pairs as f64 - gap * s.points.len() as f64;
            if timing_level() >= 2 {
                eprintln!(
                    "[valley] nudged {nudge:.4} ({sign:+}) along [{:.3}, {:.3}, {:.3} | {:.3}, {:.3}, {:.3}]: {:.1} % of it kept, rmse {:.4} against {:.4}, pairs {} against {}",
                    v[0],
                    v[1],
                    v[2],
                    v[3],
                    v[4],
                    v[5],
                    100.0 * stayed,
                    again.rmse,
                    out.rmse,
                    again.pairs,
                    out.pairs
                );
            }
            if stayed > VALLEY_STAYED && again.rmse <= ratio * out.rmse && kept {
                // The motion the run kept, as the free direction: the fine
                // step undid the nudge's determined part (an eigenvector of
                // a noisy matrix mixes in some), so this is where the valley
                // runs. (Three parallel planes' spin read 8° off their
                // normal from the eigenvector.)
                let u = [omega_d[0], omega_d[1], omega_d[2], t_d[0], t_d[1], t_d[2]];
                let n = u.iter().map(|x| x * x).sum::<f64>().sqrt();
                free.push((if n > 0.0 { u.map(|x| x / n) } else { v }, stayed));
                if again.rmse * ratio < out.rmse && best.as_ref().is_none_or(|b| again.rmse < b.rmse) {
                    best = Some(again);
                }
                break;
            }
        }
    }
    (free, best)
}

/// Model points (about this many) moved by a candidate's turn relative to
/// the best, for [`model_symmetry`].
const SYMMETRY_SAMPLE: usize = 8000;
/// Share of them that must land on the model for it to map onto itself.
const SYMMETRY_SHARE: f64 = 0.9;

/// A distinct coarse candidate (`finals`, best first) whose turn relative
/// to the best maps the model `m` onto itself: the moved model points lie
/// on the model (`SYMMETRY_SHARE` of them within two spacings) no farther
/// from its tangent planes than the scene lies at the best pose. Then the
/// two poses are equally valid whatever their scores say, and the pose
/// about that turn's axis is not determined; in words, as
/// [`coarse_ambiguity`]. Why both: the scores of two poses of a symmetric
/// part differ by how the model's samples fall (a noisy top view of a
/// plate with four symmetric holes: plane residuals 0.0367 and 0.0379,
/// 3.4 % apart, beyond `AMBIGUOUS`, so the pose was given with no note
/// and an uncertainty of 0.0012°), while the model's own symmetry does not.
/// A partial model (a scan view) seldom maps onto itself over 90 % of its
/// points; its near-twins are `coarse_ambiguity`'s.
fn model_symmetry(finals: &[coarse_pca::Candidate], m: &Prepared, centroid: V3) -> Option<String> {
    let best = finals.first()?;
    if !(best.score > 0.0) {
        return None;
    }
    let sample = m.points_strided((m.points.len() / SYMMETRY_SAMPLE).max(1));
    let cap = 2.0 * m.spacing_floored();
    // Every symmetric turn among the finals, not only the first (a plate
    // maps onto itself under a half turn about each of its three axes).
    let mut found: Vec<(String, f64, f64, f64, rigid::Rigid)> = Vec::new();
    for k in finals.iter().skip(1) {
        let Some((words, true)) = poses_apart(&best.transform, &k.transform, centroid, m.size) else { continue };
        let turn = k.transform.after(&best.transform.inverse());
        // A final at a turn already found (within 1°) says nothing new.
        if found.iter().any(|f| turn.after(&f.4.inverse()).angle_deg() <= 1.0) {
            continue;
        }
        let (rms, share) = coarse_pca::plane_score(&sample, m, &turn, cap);
        if share >= SYMMETRY_SHARE && rms <= best.score {
            found.push((words, k.score, rms, share, turn));
        }
    }
    let ((words, score, rms, share, _), rest) = found.split_first()?;
    let mut what = format!("coarse: {words} fit the scene alike (plane residual {:.4} vs {score:.4}): the model maps onto itself under that turn ({:.1} % of it within two spacings, plane residual {rms:.4}), so the shape is symmetric and the pose about that axis is not determined", best.score, 100.0 * share);
    for (words, _, rms, share, _) in rest {
        let words = words.strip_suffix(" (model frame)").unwrap_or(words);
        what += &format!("; it maps onto itself too between {words} (model frame; {:.1} % within two spacings, plane residual {rms:.4})", 100.0 * share);
    }
    Some(what)
}

/// How pose `other` differs from pose `best`, in words, when the two are
/// clearly different: "poses A° apart about the axis [..] (model frame)"
/// for a turn of more than 1°, else "poses L apart by a shift along [..]
/// (model frame)" when the scene's centroid `centroid` moves by more than
/// 1 % of the model's `size`; with whether it is a turn. None: the same
/// pose, to those bounds.
fn poses_apart(best: &rigid::Rigid, other: &rigid::Rigid, centroid: V3, size: f64) -> Option<(String, bool)> {
    let d = other.after(&best.inverse());
    let at = best.apply(centroid);
    let shift = sub(d.apply(at), at);
    if d.angle_deg() > 1.0 {
        let a = d.axis();
        Some((format!("poses {:.1}° apart about the axis {} (model frame)", d.angle_deg(), undetermined_motions::direction_text(a)), true))
    } else if norm(shift) > 0.01 * size {
        let u = normalize(shift);
        Some((format!("poses {:.4} apart by a shift along {} (model frame)", norm(shift), undetermined_motions::direction_text(u)), false))
    } else {
        None
    }
}

/// Registers `scene` onto `model`.
pub fn register(scene: &PointCloud, model: &PointCloud, o: &Options) -> Result<Registration, RegistrationError> {
    let t0 = std::time::Instant::now();
    // Both trees at once: kiddo builds each on one thread (1.1 s for a
    // million points here).
    let (s, m) = rayon::join(|| Prepared::new(scene, "scene"), || Prepared::new(model, "model"));
    let (s, m) = (s?, m?);
    phase("prepare (trees, local shape)", t0);
    register_prepared(&s, &m, o)
}

/// Fewer model points leave no tangent plane (see `Prepared::check`): a
/// point and its `MIN_NEIGHBOURS` others.
pub const MIN_MODEL_POINTS: usize = crate::geom::point_cloud::MIN_NEIGHBOURS + 1;

/// Fewest scene points a registration takes: a rigid motion has six
/// degrees of freedom, and each fit needs six pairs.
pub const MIN_SCENE_POINTS: usize = 6;

/// Scenes with fewer points are sparse (probe points): `coarse_pca` searches
/// them differently and the symmetric fine step skips them.
pub const SPARSE_SCENE: usize = 1000;

/// The fine step on a strided sample of `s` (`Options::sample` points), then
/// a last pass on every point.
fn fine(s: &Prepared, m: &Prepared, init: rigid::Rigid, o: &Options) -> Result<(icp::Outcome, usize), RegistrationError> {
    // The sample is every `step`-th input point, as everywhere, but handed
    // to the ICP in stored (Morton) order: its queries then read the scene
    // in order and its pairs come back nearly sorted.
    let at = |step: usize| -> Vec<usize> {
        let mut idx: Vec<usize> = s.input_strided(step).collect();
        idx.sort_unstable();
        idx
    };
    // Only CFR reads the scene's curvature.
    let cfr = matches!(o.fine, icp::Fine::Cfr { .. });
    let shape = |idx: &[usize]| cfr.then(|| s.local_shape_at(idx.par_iter().copied()));
    let facing = |idx: &[usize]| s.oriented_normals_at(idx.par_iter().copied(), m);
    let points = |idx: &[usize]| -> Vec<V3> { idx.iter().map(|&k| s.points[k]).collect() };
    let step = (s.points.len() / o.sample.max(1)).max(1);
    // The same for every stored point, in stored order (no index list).
    let n = s.points.len();
    let whole = || (cfr.then(|| s.local_shape_at(0..n)), s.oriented_normals_at(0..n, m));
    if step == 1 {
        let (sh, fa) = whole();
        let out = icp::icp(&s.points, sh.as_ref(), fa.as_deref(), m, init, o.fine, &o.icp)?;
        let iterations = out.iterations;
        return Ok((out, iterations));
    }
    let idx = at(step);
    let first = icp::icp_unmeasured(&points(&idx), shape(&idx).as_ref(), facing(&idx).as_deref(), m, init, o.fine, &o.icp)?;
    // A last pass on every scene point. (A 3σ cut on the point-to-plane
    // residual here made the pump-cover views worse: 0.025 mm against
    // 0.011 mm; `IcpParams::residual_cut` stays off by default.)
    // Its first pairing is bounded by the sampled pass's rmse (see
    // `IcpParams::start_rmse`).
    let last = icp::IcpParams { max_iterations: 10, start_rmse: first.rmse, ..o.icp };
    if timing_level() >= 2 {
        eprintln!("[shape] before the last pass: model {} of {} points", m.shapes_computed(), m.points.len());
    }
    let (sh, fa) = whole();
    let out = icp::icp(&s.points, sh.as_ref(), fa.as_deref(), m, first.transform, o.fine, &last)?;
    let iterations = first.iterations + out.iterations;
    Ok((out, iterations))
}

/// Appends `what` to an ambiguity report ("; "-separated).
pub(crate) fn add_note(ambiguity: &mut Option<String>, what: String) {
    *ambiguity = Some(match ambiguity.take() {
        Some(prev) => format!("{prev}; {what}"),
        None => what,
    });
}

/// Profiling output on stderr (`util::timing_level`): at 1 the phase times,
/// at 2 also every ICP run and how many points had their local shape computed,
/// at 3 also every ICP iteration.
pub(crate) use crate::util::timing_level;

/// Phase timing on stderr at timing level 1 or more.
pub(crate) fn phase(name: &str, since: std::time::Instant) {
    if timing_level() >= 1 {
        eprintln!("[timing] {name}: {:.3} s", since.elapsed().as_secs_f64());
    }
}

/// Two registrations whose overlaps differ by less than this are ranked by rmse.
const SAME_OVERLAP: f64 = 0.02;

/// Whether `a` is a better registration of one scene onto a model of point
/// spacing `spacing` than `b`: a fit that is not poor (rmse at most
/// `POOR_FIT` spacings) beats a poor one; then the one putting more of the
/// scene on the model (by more than `SAME_OVERLAP`); then the smaller rmse.
///
/// (The overlap is the share within 3 × rmse, so a poor fit's is near 1
/// whatever the pose: a quarter of pump-cover scan view 1, laid on the CAD
/// mesh with the wrong sensor side at rmse 2.11 (11 spacings), had overlap
/// 1.000 and beat the right side's 0.948 at rmse 0.231.)
pub fn better_registration(a: &Registration, b: &Registration, spacing: f64) -> bool {
    let poor = |r: &Registration| r.rmse > POOR_FIT * spacing.max(1e-300);
    match (poor(a), poor(b)) {
        (false, true) => true,
        (true, false) => false,
        _ if (a.overlap - b.overlap).abs() > SAME_OVERLAP => a.overlap > b.overlap,
        _ => a.rmse < b.rmse,
    }
}

/// How widely `scene` spreads against `model`: the product of its two
/// largest principal standard deviations over the model's (1 for sets of
/// one extent; about 0.5 for half of a plate's scan against the whole).
/// Measured on the pump cover's views: halves onto the other whole views
/// 0.37–0.70, quarters 0.25–0.40, whole views onto each other 0.83–1.21;
/// the Stanford bunny's scans onto each other 0.76 and up, the Happy
/// Buddha's 0.86 and up.
pub fn spread_ratio(scene: &Prepared, model: &Prepared) -> f64 {
    let spread = |v: &[f64; 3]| (v[0].max(0.0) * v[1].max(0.0)).sqrt();
    spread(&scene.variances) / spread(&model.variances).max(1e-300)
}

/// Least share of the scene on the model for a pose to count as a rival
/// in [`rival_pose`].
const RIVAL_OVERLAP: f64 = 0.1;

/// Two registrations of one scene, `kept` and `other`, whose poses differ
/// (by more than 1°, or the scene's centroid `centroid` moved by more than
/// 1 % of the model's `size`) while both fit (neither rmse above
/// `POOR_FIT` model spacings, `other`'s at most `AMBIGUOUS` times
/// `kept`'s, or below it: `kept` may have won on overlap): what is
/// undetermined, in words; None otherwise.
///
/// For a scene onto a point-cloud model that is itself a partial scan:
/// there a pose that puts less of the scene on the model is not ruled out
/// (the model's scan need not have seen the rest), so equal residuals
/// leave the pose undetermined. Half of pump-cover view 3 onto view 2:
/// the 180° twin at rmse 0.1672 over 87 % of the half, the truth at
/// 0.1669 over 39 %.
///
/// A pose that puts under `RIVAL_OVERLAP` of the scene on the model is no
/// rival, however small its rmse: that rmse is over a sliver. (The same
/// x < 0 half, once the fine step stopped on contracting steps: its first
/// run ended 119.8° off at rmse 0.1698 over 2 % of the half, against the
/// retry's truth at 0.1673 over 92 %.)
pub fn rival_pose(kept: &Registration, other: &Registration, centroid: V3, size: f64, spacing: f64) -> Option<String> {
    let fits = |r: &Registration| r.rmse <= POOR_FIT * spacing.max(1e-300) && r.overlap >= RIVAL_OVERLAP;
    if !fits(kept) || !fits(other) || other.rmse > AMBIGUOUS * kept.rmse {
        return None;
    }
    let (words, _) = poses_apart(&kept.transform, &other.transform, centroid, size)?;
    Some(format!(
        "{words} both fit (rmse {:.4} with {:.0} % of the scene on the model, {:.4} with {:.0} %); the model is a point cloud, which may not show all of the scene, so the pose is not determined: register onto the part's mesh",
        kept.rmse,
        100.0 * kept.overlap,
        other.rmse,
        100.0 * other.overlap
    ))
}

/// Registers a scene whose side is unknown onto a model whose outward side
/// is known (a closed CAD mesh's samples), when the scene looks like one
/// range view ([`scan_view_axis::scan_view_axis`]): once with each of the
/// two sensor directions ±u the view's axis allows, keeping the result that
/// puts more of the scene on the model (the wrong side can only lay the
/// scan on the model from inside, on the pump cover 71 % of it), then the
/// smaller rmse ([`better_registration`]). Returns the registration and
/// the direction towards the sensor it settled on; without a known model
/// side or a single view, it is [`register_prepared`] and None. The scene's local shape is computed once
/// for both runs.
pub fn register_either_side(scene: Prepared, model: &Prepared, o: &Options) -> Result<(Registration, Option<V3>), RegistrationError> {
    register_either_side_remembering(scene, model, o, &CoarseMemo::default())
}

/// [`register_either_side`] with what its coarse steps compute kept in
/// `memo` for a later run on the same two sets and options but for
/// `Options::partial_scene` (the partial-scene retry), and taken from it
/// when an earlier run left it there (see [`CoarseMemo`]).
pub fn register_either_side_remembering(scene: Prepared, model: &Prepared, o: &Options, memo: &CoarseMemo) -> Result<(Registration, Option<V3>), RegistrationError> {
    let axis = match (&scene.facing, &model.facing) {
        (Facing::Unknown, Facing::Outward(_)) if scene.points.len() >= SPARSE_SCENE => scan_view_axis::scan_view_axis(&scene),
        _ => None,
    };
    let Some((u, _)) = axis else { return register_prepared_sharing(&scene, model, o, Some(memo)).map(|r| (r, None)) };
    let mut best: Option<(Registration, V3)> = None;
    let mut failure = None;
    let mut scene = scene;
    // The overlapping alignment's starts read no side: both runs share them
    // through the memo (view 1 onto the CAD mesh: 2.0–2.4 s of each run's 5 s).
    for d in [u, scale(u, -1.0)] {
        scene = scene.with_facing(Facing::Toward(d))?;
        match register_prepared_sharing(&scene, model, o, Some(memo)) {
            Ok(r) => {
                let better = best.as_ref().is_none_or(|(b, _)| better_registration(&r, b, model.spacing));
                if timing_level() >= 1 {
                    eprintln!("[side] towards [{:.4}, {:.4}, {:.4}]: overlap {:.3}, rmse {:.4}", d[0], d[1], d[2], r.overlap, r.rmse);
                }
                if better {
                    best = Some((r, d));
                }
            }
            Err(e) => failure = Some(e),
        }
    }
    match best {
        Some((r, d)) => Ok((r, Some(d))),
        None => Err(failure.unwrap_or(RegistrationError::NoOverlap)),
    }
}

/// Registers prepared sets (reuse a prepared model for several scenes).
pub fn register_prepared(s: &Prepared, m: &Prepared, o: &Options) -> Result<Registration, RegistrationError> {
    register_prepared_sharing(s, m, o, None)
}

/// [`register_prepared`] with a [`CoarseMemo`], as
/// [`register_either_side_remembering`] keeps one.
pub fn register_prepared_remembering(s: &Prepared, m: &Prepared, o: &Options, memo: &CoarseMemo) -> Result<Registration, RegistrationError> {
    register_prepared_sharing(s, m, o, Some(memo))
}

/// [`register_prepared`] with the coarse step's work shared with other
/// runs on the same two sets (see [`CoarseMemo`]).
fn register_prepared_sharing(s: &Prepared, m: &Prepared, o: &Options, shared: Option<&CoarseMemo>) -> Result<Registration, RegistrationError> {
    // (Both sets have at least `MIN_SCENE_POINTS` and `MIN_MODEL_POINTS`:
    // `Prepared::check` refuses fewer.)
    let mut ambiguity = None;
    let t0 = std::time::Instant::now();
    let mut xi = None;
    let (init, n_cands, coarse_rmse) = match o.coarse {
        Coarse::None => (rigid::Rigid::IDENTITY, 0, o.icp.start_rmse),
        Coarse::Pca | Coarse::Search | Coarse::Overlap => {
            let feats = (o.coarse == Coarse::Overlap).then(|| {
                let plane = coarse_overlap::plane_level(s, m);
                (coarse_overlap::Features { plane }, coarse_overlap::Features { plane })
            });
            let c = coarse_pca::coarse_pca_sharing(s, m, o.coarse == Coarse::Search, o.partial_scene, feats.as_ref().map(|(a, b)| (a, b, &o.overlap)), shared)?;
            if let Some((fs, fm)) = &feats {
                let step = (s.points.len() / 2000).max(1);
                // ξ0, ξ1 at the chosen pose (one more pass, from there).
                let at = coarse_overlap::OverlapParams { iterations: 1, ..o.overlap };
                xi = coarse_overlap::overlap_alignment(s, fs, m, fm, c[0].transform, step, &at).map(|r| (r.xi0, r.xi1));
            }
            if let Some(a) = coarse_ambiguity(&c, s.centroid, m.size, s.points.len()).or_else(|| model_symmetry(&c, m, s.centroid)) {
                ambiguity = Some(a);
            }
            (c[0].transform, c.len(), c[0].rmse)
        }
    };
    phase("coarse", t0);
    let t0 = std::time::Instant::now();
    // The coarse pose's rmse bounds the fine step's first pairing (see
    // `IcpParams::start_rmse`).
    let o_fine = Options { icp: icp::IcpParams { start_rmse: coarse_rmse, ..o.icp }, ..*o };
    let (mut out, mut iterations) = fine(s, m, init, &o_fine)?;
    let mut role_swap = None;
    // (Point-to-plane only: the CLI refuses the others; the library ignores them.)
    let symmetric = o.symmetric && o.fine == icp::Fine::PointToPlane;
    if symmetric && s.points.len() < SPARSE_SCENE {
        add_note(&mut ambiguity, format!("--symmetric: not run for a scene of {} points (under {SPARSE_SCENE}: probe points carry no surface to register the model onto), so the pose is the forward run's alone", s.points.len()));
    } else if symmetric {
        // The fine step's fixed point on partial views is biased, and the
        // bias changes when scene and model swap roles (pump cover 1 → 2:
        // 0.0112 mm forward, 0.0093 mm for the inverse of 2 → 1, 0.0010 mm
        // for their mean). So the model is also registered onto the scene,
        // from the inverse of the forward result, and the two are averaged.
        // Off by default: it measures 0.0038 / 0.0188 / 0.0148 mm on the
        // three pairs against 0.0112 / 0.0700 / 0.0486 mm without it
        // (session 33; in the mean over 40 re-noised trials 0.015 / 0.023 /
        // 0.032 against 0.020 / 0.076 / 0.042 mm), but its reverse run
        // costs the scene's local shape and a pass over every model point
        // (1.20 × the instructions of a run without it at 50,000 points a
        // side). (Never for sparse scenes: probe points carry no surface.)
        // Its first pairing is bounded by the forward run's rmse, as the
        // forward run's is by the coarse pose's (`IcpParams::start_rmse`):
        // unbounded, the model's points off the scene pulled the good start
        // away and the run spent its iterations coming back.
        // It is one pass over every point, without the forward run's
        // sampled pass first: from a fine pose, a sample only leads to its
        // own fixed point, which the full pass must then creep back from
        // along the weakly held direction (pump cover 3 → 1: the sample's
        // at 0.156 mm, the full pass's at 0.081 mm, reached after 14
        // iterations from the start; the sampled pass then a full pass
        // capped at 10 stopped at 0.086 mm, still moving).
        let o_back = Options { icp: icp::IcpParams { start_rmse: out.rmse, ..o.icp }, sample: usize::MAX, ..*o };
        match fine(m, s, out.transform.inverse(), &o_back) {
            Ok((back, it)) => {
                let (forward, reverse) = (out.transform, back.transform.inverse());
                out.transform = rigid::Rigid::mean(&forward, &reverse);
                role_swap = Some(RoleSwap::between(forward, reverse, s.centroid));
                iterations += it;
            }
            // Asked for and not done: said, not left to a null `role_swap`.
            Err(e) => add_note(&mut ambiguity, format!("--symmetric: the reverse run (model onto scene) failed ({e}), so the pose is the forward run's alone")),
        }
    }
    phase("fine", t0);
    if timing_level() >= 2 {
        eprintln!("[shape] computed for scene {} of {} points, model {} of {}", s.shapes_computed(), s.points.len(), m.shapes_computed(), m.points.len());
    }
    // A sparse scene's least determined motions, tested by nudging the
    // pose along them (from a point-to-plane or IMLS result: see there).
    let tangent_planes = matches!(o.fine, icp::Fine::PointToPlane | icp::Fine::Imls { .. });
    if s.points.len() < SPARSE_SCENE && tangent_planes {
        let (free, best) = sparse_valley(s, m, &out, &o_fine);
        if !free.is_empty() {
            let (digits, fixed) = (undetermined_motions::digits_for(m.size), undetermined_motions::fixed);
            // (A point-to-plane pose is not an IMLS result.)
            let best = best.filter(|_| o.fine == icp::Fine::PointToPlane);
            let stayed: Vec<String> = free.iter().map(|f| format!("{:.0} %", 100.0 * f.1)).collect();
            let what = if free.len() == 1 { "the motion named next" } else { "each of the motions named next" };
            add_note(
                &mut ambiguity,
                format!(
                    "nudged {} along {what}, the fine step did not bring the pose back: it kept {} of the nudge{}",
                    fixed(VALLEY_NUDGE * m.spacing_floored(), digits),
                    stayed.join(", "),
                    match &best {
                        Some(b) => format!(", and found a better fit there (rmse {:.4} against {:.4}), which is kept", b.rmse, out.rmse),
                        None => String::new(),
                    }
                ),
            );
            // The free motions: the normal matrix's flat ones and the nudged
            // ones, named together (at the first pose's linearisation).
            let centre = out.centre;
            let mut flat = icp::flat_directions(&out.directions);
            flat.extend(free.iter().map(|f| f.0));
            if let Some(b) = best {
                out = b;
            }
            out.undetermined = undetermined_motions::undetermined_motions(&flat, centre, m.size.max(1e-300));
            out.covariance = None;
        }
    }
    // (Only when the normal matrix left fewer than the plane's three motions
    // free: tested first, as the plane search reads thousands of shapes.)
    let planar = (out.undetermined.len() < 3).then(|| planar_scene_on_a_plane(s, m, &out.transform, (3.0 * out.rmse).max(2.0 * m.spacing_floored()))).flatten();
    if let Some(planar) = planar {
        out.undetermined = planar.free.clone();
        out.covariance = None;
        if let Some(what) = planar_scene_note(&planar, m.size) {
            add_note(&mut ambiguity, what);
        }
    } else if let Some(what) = undetermined_note(&out.undetermined, m.size) {
        add_note(&mut ambiguity, what);
    }
    // Probe points most of which have no model point near them: whatever
    // the rest fit, the pose rests on a few (80 bottom-face and 48 side-face
    // points onto scan view 1, which sees only the side face, went 180° off
    // on 19 of them with no note).
    if s.points.len() < SPARSE_SCENE && out.overlap < SPARSE_OVERLAP {
        add_note(
            &mut ambiguity,
            format!("only {:.0} % of the scene's {} points lie within reach of the model (3 × rmse): the pose rests on them, and the rest may lie where the model has no data or the pose is wrong", 100.0 * out.overlap, s.points.len()),
        );
    }
    // Fewer residual degrees of freedom than the pose has: the search can
    // end on a wrong pose that fits as well with no rival left to compare
    // (8 random probe points of the pump cover went 57° and 171° off so).
    if s.points.len() < FEW_POINTS {
        let n = s.points.len();
        add_note(&mut ambiguity, format!("only {n} scene points: {} degrees of freedom beyond the pose's 6, too few for a search over the whole model to rule out other poses that fit as well", n.saturating_sub(6)));
    }
    // A converged fit has its point-to-point rmse near half the sampling
    // (0.5–0.6 spacings scan to scan on the pump cover and the bunny, and
    // the probe onto the CAD mesh's vertices: 0.575 at a spacing of 1.04);
    // onto a mesh's area-uniform samples about 1.2 (a point on the surface
    // lies about 1.1 spacings rms from the nearest sample); several
    // spacings mean the pose is wrong or the sets barely overlap.
    if out.rmse > POOR_FIT * m.spacing.max(1e-300) {
        let what = format!("poor fit: rmse {:.4} is {:.1} × the model's point spacing; the alignment is unreliable", out.rmse, out.rmse / m.spacing.max(1e-300));
        add_note(&mut ambiguity, what);
    }
    Ok(Registration {
        transform: out.transform,
        iterations,
        rmse: out.rmse,
        pairs: out.pairs,
        overlap: out.overlap,
        ambiguity,
        coarse_candidates: n_cands,
        coarse_overlap: xi,
        conditioning: out.directions.first().map_or(0.0, |f| f.1),
        undetermined: out.undetermined,
        uncertainty: out.covariance,
        role_swap,
    })
}

#[cfg(test)]
mod tests {
    use super::coarse_pca::Candidate;
    use super::rigid::Rigid;
    use super::*;

    fn candidate(transform: Rigid, rmse: f64) -> Candidate {
        Candidate { transform, rmse, common: 0.0, score: 0.0, share: 0.0 }
    }

    /// A determined registration with these figures (10 pairs, no notes).
    fn registration(transform: Rigid, overlap: f64, rmse: f64) -> Registration {
        Registration { transform, iterations: 1, rmse, pairs: 10, overlap, ambiguity: None, coarse_candidates: 1, coarse_overlap: None, conditioning: 1.0, undetermined: Vec::new(), uncertainty: None, role_swap: None }
    }

    /// Half the difference of two poses: half their relative angle, half
    /// the gap between where they put the centroid, and its midpoint.
    #[test]
    fn role_swap_between_halves_the_difference() {
        let check = |forward: Rigid, reverse: Rigid, centroid: V3, deg: f64, length: f64, direction: V3, at: V3| {
            let w = RoleSwap::between(forward, reverse, centroid);
            assert!((w.rotation_deg - deg).abs() < 1e-9, "{} against {deg}", w.rotation_deg);
            assert!((w.translation - length).abs() < 1e-12, "{} against {length}", w.translation);
            assert!(norm(sub(w.direction, direction)) < 1e-9, "{:?} against {direction:?}", w.direction);
            assert!(norm(sub(w.at, at)) < 1e-12, "{:?} against {at:?}", w.at);
        };
        let shifted = |t: V3| Rigid { t, ..Rigid::IDENTITY };
        // A pure shift of 0.02 along x: 0.01 each side of the midpoint.
        check(shifted([0.02, 0.0, 0.0]), Rigid::IDENTITY, [5.0, 1.0, 0.0], 0.0, 0.01, [1.0, 0.0, 0.0], [5.01, 1.0, 0.0]);
        // The same both ways: nothing apart, no direction.
        check(shifted([3.0, -2.0, 1.0]), shifted([3.0, -2.0, 1.0]), [1.0, 2.0, 3.0], 0.0, 0.0, [0.0; 3], [4.0, 0.0, 4.0]);
        // A 0.02° turn about z through the origin, the centroid 10 along x:
        // it moves 10 · 0.02 · π/180 along y (to first order).
        let turn = Rigid::rotation([0.0, 0.0, 1.0], 0.02f64.to_radians());
        let arc = 10.0 * 0.02f64.to_radians();
        let (c, moved) = ([10.0, 0.0, 0.0], turn.apply([10.0, 0.0, 0.0]));
        let gap = sub(moved, c);
        check(turn, Rigid::IDENTITY, c, 0.01, 0.5 * norm(gap), normalize(gap), scale(add(moved, c), 0.5));
        assert!((0.5 * norm(gap) - 0.5 * arc).abs() < 1e-9);
        // Opposite turns: each is the difference's half.
        check(Rigid::rotation([1.0, 0.0, 0.0], 0.3), Rigid::rotation([1.0, 0.0, 0.0], -0.3), [0.0; 3], 0.3f64.to_degrees(), 0.0, [0.0; 3], [0.0; 3]);
    }

    /// A scene inside the model (shares near 1): poses are equal by share
    /// and plane residual, not by rmse.
    #[test]
    fn coarse_ambiguity_inside_the_model_compares_share_and_plane_residual() {
        let half_turn = Rigid::rotation([0.0, 0.0, 1.0], std::f64::consts::PI);
        let inside = |t: Rigid, rmse: f64, score: f64, share: f64| Candidate { transform: t, rmse, common: 0.0, score, share };
        let run = |finals: &[Candidate]| coarse_ambiguity(finals, [10.0, 0.0, 0.0], 100.0, 50_000);
        // Scan view 1 on its CAD mesh: a lower rmse, but less on the mesh
        // and a worse plane residual.
        assert_eq!(run(&[inside(Rigid::IDENTITY, 0.2237, 0.016216, 0.938), inside(half_turn, 0.2229, 0.021276, 0.910)]), None);
        // As much on the mesh but a worse plane residual: none either.
        assert_eq!(run(&[inside(Rigid::IDENTITY, 0.2237, 0.016, 0.938), inside(half_turn, 0.2229, 0.021, 0.935)]), None);
        // As much on the mesh, the plane residual within 2 %: the turn.
        let a = run(&[inside(Rigid::IDENTITY, 0.2237, 0.016, 0.938), inside(half_turn, 0.2400, 0.0162, 0.935)]);
        assert_eq!(a.as_deref(), Some("coarse: poses 180.0° apart about the axis [0.0000, 0.0000, 1.0000] (model frame) fit equally well (plane residual 0.0160 vs 0.0162, 93.8 % and 93.5 % of the scene on the model); the shape may be symmetric"));
    }

    /// A poor fit never wins by its overlap, which at 11 spacings of rmse
    /// is near 1 whatever the pose (a quarter of pump-cover scan view 1 on
    /// the CAD mesh, wrong side against right side); otherwise overlap,
    /// then rmse.
    #[test]
    fn better_registration_puts_a_poor_fit_last() {
        let r = |overlap: f64, rmse: f64| registration(Rigid::IDENTITY, overlap, rmse);
        let spacing = 0.187;
        let check = |a: Registration, b: Registration, expected: bool| assert_eq!(better_registration(&a, &b, spacing), expected, "{a:?} against {b:?}");
        check(r(0.948, 0.2311), r(1.000, 2.1100), true);
        check(r(1.000, 2.1100), r(0.948, 0.2311), false);
        check(r(0.95, 0.30), r(0.80, 0.20), true);
        check(r(0.95, 0.30), r(0.94, 0.20), false);
        check(r(1.0, 2.0), r(0.5, 3.0), true);
    }

    /// A 120 × 90 grid plate against itself and against its 60 × 90 half:
    /// the spreads' ratio is the sides' (1 and 90·60 / (120·90) = 0.5, to
    /// the grid's discreteness).
    #[test]
    fn spread_ratio_of_a_half_plate_is_a_half() {
        let plate = |nx: usize| -> Prepared {
            let pts: Vec<V3> = (0..nx).flat_map(|i| (0..91).map(move |j| [i as f64, j as f64, 0.01 * ((i * 7 + j * 3) % 5) as f64])).collect();
            Prepared::new(&PointCloud::new(pts).unwrap(), "plate").unwrap()
        };
        let (whole, half) = (plate(121), plate(61));
        assert!((spread_ratio(&whole, &whole) - 1.0).abs() < 1e-12);
        let r = spread_ratio(&half, &whole);
        assert!((r - 0.5).abs() < 0.01, "{r}");
        assert!((spread_ratio(&whole, &half) - 1.0 / r).abs() < 1e-9);
    }

    /// `rival_pose` names a distinct pose only when both fit and the
    /// rival's rmse is at most 2 % above the kept one's; the text says the
    /// pose is not determined.
    #[test]
    fn rival_pose_needs_two_distinct_equal_fits() {
        let r = registration;
        let half_turn = Rigid::rotation([0.0, 0.0, 1.0], std::f64::consts::PI);
        let (spacing, size, centroid) = (0.3, 120.0, [30.0, 0.0, 0.0]);
        let check = |a: Registration, b: Registration, expected: Option<&str>| assert_eq!(rival_pose(&a, &b, centroid, size, spacing).as_deref(), expected);
        // Half of pump-cover view 3 onto view 2: twin kept, truth the rival.
        check(r(Rigid::IDENTITY, 0.873, 0.1672), r(half_turn, 0.394, 0.1669), Some("poses 180.0° apart about the axis [0.0000, 0.0000, 1.0000] (model frame) both fit (rmse 0.1672 with 87 % of the scene on the model, 0.1669 with 39 %); the model is a point cloud, which may not show all of the scene, so the pose is not determined: register onto the part's mesh"));
        // 4.7 % apart (its x < 0 half, 89.9° off against the truth): none.
        check(r(Rigid::IDENTITY, 0.918, 0.1673), r(half_turn, 0.711, 0.1752), None);
        // The rival 2.1 % better (half of view 3 onto view 1: the truth
        // against the twin kept for its overlap): named.
        assert!(rival_pose(&r(Rigid::IDENTITY, 0.891, 0.1664), &r(half_turn, 0.437, 0.1630), centroid, size, spacing).is_some());
        // The rival a poor fit (above 3 spacings): none.
        check(r(Rigid::IDENTITY, 0.9, 0.95), r(half_turn, 1.0, 0.95), None);
        // The rival fits, but over 2 % of the scene (the x < 0 half's
        // first run, 119.8° off): none.
        check(r(Rigid::IDENTITY, 0.918, 0.1673), r(half_turn, 0.024, 0.1698), None);
        // The same pose to 0.5° and 0.1 (under 1 % of the size): none.
        let mut near = Rigid::rotation([0.0, 0.0, 1.0], 0.5f64.to_radians());
        near.t = [0.1, 0.0, 0.0];
        check(r(Rigid::IDENTITY, 0.9, 0.17), r(near, 0.8, 0.17), None);
        // A shift alone, 5 along y.
        let mut shifted = Rigid::IDENTITY;
        shifted.t = [0.0, 5.0, 0.0];
        let note = rival_pose(&r(Rigid::IDENTITY, 0.9, 0.17), &r(shifted, 0.8, 0.17), centroid, size, spacing).unwrap();
        assert!(note.starts_with("poses 5.0000 apart by a shift along [0.0000, 1.0000, 0.0000]"), "{note}");
    }

    /// `coarse_ambiguity(finals, centroid, size)` of a dense scene against
    /// the expected text (None: nothing to report), finals given as (pose, rmse).
    fn check(finals: &[(Rigid, f64)], expected: Option<&str>) {
        let finals: Vec<Candidate> = finals.iter().map(|&(t, r)| candidate(t, r)).collect();
        assert_eq!(coarse_ambiguity(&finals, [10.0, 0.0, 0.0], 100.0, 50_000).as_deref(), expected);
    }

    /// A few probe points cannot tell two poses apart by a point on the
    /// model or a residual some tens of per cent worse; many can. The
    /// figures of 8 and 15 random probe points of the pump cover on its
    /// CAD mesh (#4, *Few probe points*), and of a dense scene.
    #[test]
    fn coarse_ambiguity_of_a_few_points_allows_for_their_few_degrees_of_freedom() {
        let half_turn = Rigid::rotation([0.0, 0.0, 1.0], std::f64::consts::PI);
        let inside = |t: Rigid, score: f64, share: f64| Candidate { transform: t, rmse: 0.2, common: 0.0, score, share };
        let run = |n: usize, second: (f64, f64)| coarse_ambiguity(&[inside(Rigid::IDENTITY, 7.967e-5, 1.0), inside(half_turn, second.0, second.1)], [10.0, 0.0, 0.0], 100.0, n);
        // 8 points, the twin one point off the model and 24 % worse: equal.
        let a = run(8, (9.847e-5, 0.875)).unwrap_or_default();
        assert!(a.contains("180.0° apart") && a.contains("as far as 8 points can tell (2 beyond the pose's 6 degrees of freedom)"), "{a}");
        // Two points off is within what 8 points tell; half of them is not.
        assert!(run(8, (9.847e-5, 0.75)).is_some());
        assert_eq!(run(8, (9.847e-5, 0.5)), None);
        // 208 points (the whole probe): a point off and 24 % worse is told apart,
        // 10 % worse is not.
        assert_eq!(run(208, (9.847e-5, 0.995)), None);
        assert!(run(208, (8.76e-5, 0.995)).is_some());
        // Six points fit any pose exactly: any rival on the model is equal.
        assert!(run(6, (1e-2, 1.0)).is_some());
        // A dense scene keeps 2 %.
        assert_eq!(run(50_000, (8.2e-5, 1.0)), None);
        assert!(run(50_000, (8.1e-5, 1.0)).is_some());
        assert_eq!(sparse_margins(999, 1.0, 1.0).1, 0.02);
        // 20 points, shares 0.95 and 0.85 (the twin of a 20-point subset
        // better than its truth): within 1.96 σ = 0.186.
        assert!((sparse_margins(20, 0.95, 0.85).1 - 0.186).abs() < 1e-3);
        // The whole probe's twin, 16 of 208 points off: not within.
        assert!(sparse_margins(208, 1.0, 192.0 / 208.0).1 < 1.0 - 192.0 / 208.0);
    }

    #[test]
    fn coarse_ambiguity_names_a_turn_a_shift_or_nothing() {
        let best = Rigid::IDENTITY;
        let half_turn = Rigid::rotation([0.0, 0.0, 1.0], std::f64::consts::PI);
        let mut shifted = Rigid::IDENTITY;
        shifted.t = [0.0, 0.0, 5.0];
        // A half turn that fits as well.
        check(&[(best, 0.1), (half_turn, 0.101)], Some("coarse: poses 180.0° apart about the axis [0.0000, 0.0000, 1.0000] (model frame) fit equally well (rmse 0.1000 vs 0.1010); the shape may be symmetric"));
        // A shift along z, no turn: named as a shift, not as "0.0° apart".
        check(&[(best, 0.1), (shifted, 0.1)], Some("coarse: poses 5.0000 apart by a shift along [0.0000, 0.0000, 1.0000] (model frame) fit equally well (rmse 0.1000 vs 0.1000); the shape may repeat along it"));
        // A worse second pose, or one that is the same pose: nothing.
        check(&[(best, 0.1), (half_turn, 0.2)], None);
        let mut tiny = Rigid::rotation([0.0, 0.0, 1.0], 0.5f64.to_radians());
        tiny.t = [0.0, 0.0, 0.5];
        check(&[(best, 0.1), (tiny, 0.1)], None);
        check(&[(best, 0.1)], None);
    }
}
