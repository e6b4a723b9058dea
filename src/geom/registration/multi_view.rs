//! Several views into one frame, the first view's (thesis chapter 6's case
//! study registers its scans one after another):
//!
//! 1. placement through the view pairs that fit: every pair of views is
//!    registered (coarse + fine, the later view onto the earlier). Then,
//!    from view 0 outwards, the next view placed is the first in the order
//!    given that fits well (rmse at most `PAIR_FIT` model spacings) onto a
//!    view already placed; it is placed through each such fit, each
//!    placement refined onto the union of the placed views, and the lowest
//!    residual kept. Only when no view left fits well is one placed through
//!    a poor fit (the best-paired one), and its record says so. (Placing
//!    the views strictly in the order given put 4 of the 10 Stanford bunny
//!    scans 2.3° to 92° off: bun180 and bun270 share little with the views
//!    listed before them, and their fits onto those are poor;
//!    docs/registration-log.md.)
//! 2. global refinement: each view k ≥ 1 in turn is re-registered, fine step
//!    only, onto the union of all the other views at their current poses
//!    (Gauss–Seidel over the views, view 0 fixed), so the error of early
//!    placements does not stay frozen into later ones along the chain.
//!
//! Each view's local shape (normals, curvature, borders) is computed once on
//! its own points and carried along with its pose: shaping a union would mix
//! two noisy scans in one neighbourhood.

use rayon::prelude::*;

use super::{register_prepared, rigid::Rigid, Coarse, Options, Prepared, RegistrationError};
use crate::geom::point_cloud::{LocalShape, PointCloud};
use crate::geom::vec3::*;

/// One view's place in the common frame.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ViewPose {
    /// Maps the view's coordinates into view 0's frame.
    pub transform: Rigid,
    /// Fine-step figures of the last registration of this view (onto the
    /// union of the others); zeros for view 0.
    pub rmse: f64,
    pub pairs: usize,
    pub overlap: f64,
    pub ambiguity: Option<String>,
    /// The motions that registration leaves free (view 0's frame: it is
    /// onto the union of the placed views); empty for view 0.
    pub undetermined: Vec<super::Undetermined>,
    /// The pose's standard uncertainty from that registration (view 0's
    /// frame; None for view 0 and where a motion is undetermined).
    pub uncertainty: Option<super::pose_covariance::PoseCovariance>,
    /// With `Options::symmetric`, that registration's two runs (mapping the
    /// view into view 0's frame) and half their difference.
    pub role_swap: Option<super::RoleSwap>,
}

/// The outcome of a multi-view registration.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MultiView {
    pub views: Vec<ViewPose>,
    /// The poses after the placement through the view pairs, before the
    /// global refinement.
    pub sequential: Vec<Rigid>,
    /// Refinement rounds whose poses are kept (the rounds may stop early:
    /// `settled`, `stalled`; a round that raised the residual is undone and
    /// not counted).
    pub rounds: usize,
    /// Largest pose change in the last round: (degrees, length units at the view's centroid).
    pub last_change: (f64, f64),
    /// Whether the rounds stopped because no view moved (under `SETTLED_DEG`
    /// and `SETTLED_SPACINGS` of the finest view spacing) rather than at the
    /// round limit; None when no round ran. Not settled is common: on the
    /// pump cover's three views the rounds move views 2 and 3 together by
    /// about 0.001 mm a round along a weakly held direction, 0.025 mm in 16
    /// rounds (docs/registration-log.md, session 33).
    pub settled: Option<bool>,
    /// Whether the rounds stopped because a round no longer lowered the
    /// views' residual (pair-weighted mean of their rmse², each onto the
    /// others) by more than `STALLED_RELATIVE` of it: what the views still
    /// moved then, the data did not resist. Also true when that round
    /// raised it by more, and was undone.
    pub stalled: bool,
}

/// The rounds stop once no view moved by more than this (degrees) ...
pub const SETTLED_DEG: f64 = 1e-4;
/// ... and this many of the finest view spacing (at the view's centroid).
pub const SETTLED_SPACINGS: f64 = 1e-3;

/// ... or once a round lowers the views' pair-weighted mean squared
/// residual by less than this fraction of it (compared from the second
/// round on: the placement's residuals are onto fewer views). Measured on
/// the pump cover's three views: rounds 1, 2, 4 and 8 left view 2's rmse at
/// 0.141777, 0.141781, 0.141784 and 0.141776 mm and view 3's at 0.152191,
/// 0.152187, 0.152193 and 0.152198 mm, while the two views slid 0.025 mm
/// in 16 rounds (docs/registration-log.md, session 33): a round that does
/// not lower the residual only moves the views along what it leaves free.
pub const STALLED_RELATIVE: f64 = 1e-4;

/// What a refinement round's residual says against the last round's
/// (`previous` NaN: no round to compare with yet).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum RoundVerdict {
    /// Lower by more than `STALLED_RELATIVE` of it: go on.
    Improved,
    /// Within `STALLED_RELATIVE` of it (or not a number): stop, keep it.
    Stalled,
    /// Higher by more than `STALLED_RELATIVE` of it: stop, and undo it,
    /// since the round before fitted the views better.
    Worse,
}

fn round_verdict(previous: f64, now: f64) -> RoundVerdict {
    if !previous.is_finite() || previous - now > STALLED_RELATIVE * previous {
        RoundVerdict::Improved
    } else if now - previous > STALLED_RELATIVE * previous {
        RoundVerdict::Worse
    } else {
        RoundVerdict::Stalled
    }
}

/// A view that could not be registered.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("view {index}: {source}")]
pub struct ViewError {
    pub index: usize,
    pub source: RegistrationError,
}

/// The union of `parts` (each moved by its pose), except `skip`.
fn union(parts: &[Prepared], poses: &[Rigid], skip: Option<usize>) -> Result<Prepared, RegistrationError> {
    let which: Vec<usize> = (0..parts.len()).filter(|&k| Some(k) != skip).collect();
    union_of(parts, poses, &which)
}

/// The union of the parts `which` (each moved by its pose).
fn union_of(parts: &[Prepared], poses: &[Rigid], which: &[usize]) -> Result<Prepared, RegistrationError> {
    let mut points = Vec::new();
    let mut shape = LocalShape::default();
    for &k in which {
        let (p, t) = (&parts[k], &poses[k]);
        points.extend(p.points_strided(1).iter().map(|q| t.apply(*q)));
        shape.append_rotated(&p.local_shape_strided(1), |n| t.rotate(n));
    }
    Prepared::with_shape(points, shape, "union of the other views")
}

/// A pairwise fit is good when its rmse is at most this many model point
/// spacings. Measured on the 45 pairs of the ten Stanford bunny scans (each
/// later scan onto each earlier one): the 16 pairs that landed within 0.35°
/// of `bun.conf` fit at 0.67–1.01 spacings, the 28 that landed 71–179° off
/// at 2.27–12.4, and one 2.3° off at 1.60. (`geom register` retries a fit
/// onto a point cloud above the same 1.5.)
pub const PAIR_FIT: f64 = 1.5;

/// The registration of view `scene` onto view `model` (`scene` > `model`).
struct PairFit {
    scene: usize,
    model: usize,
    fit: super::Registration,
    good: bool,
}

/// What the placement order reads of a pair's fit.
#[derive(Debug, Clone, Copy)]
struct FitQuality {
    scene: usize,
    model: usize,
    /// rmse within `PAIR_FIT` model spacings.
    good: bool,
    /// Pairs kept by its fine step.
    pairs: usize,
}

/// The next view to place and the fits (indices into `fits`) to place it
/// through: the first view not `placed` (in the order given) with a good
/// fit either way onto a placed one, through each such good fit; when no
/// such view is left, the view of the best-paired fit joining the placed
/// views to the rest, through all of its fits onto placed views. None when
/// no fit joins them.
fn next_view(placed: &[bool], fits: &[FitQuality]) -> Option<(usize, Vec<usize>)> {
    let joins = |f: &FitQuality, k: usize| (f.scene == k && placed[f.model]) || (f.model == k && placed[f.scene]);
    let through = |k: usize, good_only: bool| -> Vec<usize> { (0..fits.len()).filter(|&i| joins(&fits[i], k) && (fits[i].good || !good_only)).collect() };
    if let Some(k) = (0..placed.len()).filter(|&k| !placed[k]).find(|&k| fits.iter().any(|f| f.good && joins(f, k))) {
        return Some((k, through(k, true)));
    }
    let best = fits.iter().filter(|f| placed[f.scene] != placed[f.model]).max_by(|a, b| a.pairs.cmp(&b.pairs).then((b.scene, b.model).cmp(&(a.scene, a.model))))?;
    let k = if placed[best.model] { best.scene } else { best.model };
    Some((k, through(k, false)))
}

/// Registers `views` into the first one's frame; `rounds` of global
/// refinement follow the placement (0 = placement only).
pub fn register_views(views: &[PointCloud], o: &Options, rounds: usize) -> Result<MultiView, ViewError> {
    let err = |index: usize| move |source: RegistrationError| ViewError { index, source };
    if views.len() < 2 {
        return Err(ViewError { index: views.len(), source: RegistrationError::TooFewPoints { what: "view list (views)", n: views.len(), min: 2 } });
    }
    // The trees in parallel; the first bad view (lowest index) is reported.
    let built: Vec<Result<Prepared, RegistrationError>> = views.par_iter().map(|v| Prepared::new(v, "view")).collect();
    let parts: Vec<Prepared> = built.into_iter().enumerate().map(|(k, r)| r.map_err(err(k))).collect::<Result<_, _>>()?;
    let n = parts.len();
    // Every pair, in parallel (each registration is deterministic, so the
    // order they finish in changes nothing).
    let pairs: Vec<(usize, usize)> = (1..n).flat_map(|k| (0..k).map(move |j| (k, j))).collect();
    let fits: Vec<Result<PairFit, RegistrationError>> = pairs
        .par_iter()
        .map(|&(k, j)| {
            let fit = register_prepared(&parts[k], &parts[j], o)?;
            let good = fit.rmse <= PAIR_FIT * parts[j].spacing;
            Ok(PairFit { scene: k, model: j, fit, good })
        })
        .collect();
    let mut poses = vec![Rigid::IDENTITY; n];
    let mut out: Vec<Option<ViewPose>> = (0..n).map(|_| None).collect();
    out[0] = Some(ViewPose { transform: Rigid::IDENTITY, rmse: 0.0, pairs: 0, overlap: 1.0, ambiguity: None, undetermined: Vec::new(), uncertainty: None, role_swap: None });
    let mut placed = vec![false; n];
    placed[0] = true;
    let fine_only = Options { coarse: Coarse::None, ..*o };
    // The fits that ran, and what the placement order reads of them.
    let mut failed: Vec<((usize, usize), RegistrationError)> = Vec::new();
    let mut ran: Vec<PairFit> = Vec::new();
    for (&pair, f) in pairs.iter().zip(fits) {
        match f {
            Ok(f) => ran.push(f),
            Err(e) => failed.push((pair, e)),
        }
    }
    let mut quality: Vec<FitQuality> = ran.iter().map(|f| FitQuality { scene: f.scene, model: f.model, good: f.good, pairs: f.fit.pairs }).collect();
    // A poor fit may be retried once with the partial-scene starts, as
    // `geom register` retries a loose fit onto a point cloud: only when
    // nothing better is left to place a view through, since a retry costs
    // about a registration and a half.
    let can_retry = !o.partial_scene && o.coarse != Coarse::None;
    let partial = Options { partial_scene: true, ..*o };
    let mut retried = vec![false; ran.len()];
    for _ in 1..n {
        let mut choice = next_view(&placed, &quality);
        let poor_only = |c: &Option<(usize, Vec<usize>)>, q: &[FitQuality]| c.as_ref().is_some_and(|(_, t)| t.iter().all(|&i| !q[i].good));
        if can_retry && poor_only(&choice, &quality) {
            let todo: Vec<usize> = (0..ran.len()).filter(|&i| !retried[i] && !quality[i].good && placed[ran[i].scene] != placed[ran[i].model]).collect();
            let again: Vec<(usize, Option<super::Registration>)> = todo.par_iter().map(|&i| (i, register_prepared(&parts[ran[i].scene], &parts[ran[i].model], &partial).ok())).collect();
            for (i, r) in again {
                retried[i] = true;
                let spacing = parts[ran[i].model].spacing;
                if let Some(r) = r.filter(|r| super::better_registration(r, &ran[i].fit, spacing)) {
                    ran[i].good = r.rmse <= PAIR_FIT * spacing;
                    quality[i] = FitQuality { good: ran[i].good, pairs: r.pairs, ..quality[i] };
                    ran[i].fit = r;
                }
            }
            if !todo.is_empty() {
                choice = next_view(&placed, &quality);
            }
        }
        let Some((k, through)) = choice else {
            // No registered pair reaches the rest: report the lowest such
            // view with the first error of its pairs.
            let k = (0..n).find(|&k| !placed[k]).unwrap_or(0);
            let source = failed.iter().find(|((a, b), _)| *a == k || *b == k).map(|(_, e)| e.clone());
            return Err(ViewError { index: k, source: source.unwrap_or(RegistrationError::NoOverlap) });
        };
        // View k placed through each of those fits, each placement refined
        // onto the union of the placed views; the lowest residual wins.
        // (Onto the union directly, the pump cover's view 3 took the 180°
        // twin; onto view 2 alone it ended 60° off, onto view 1 it was
        // right: one pairing is not enough.)
        let through: Vec<&PairFit> = through.iter().map(|&i| &ran[i]).collect();
        let placed_views: Vec<usize> = (0..n).filter(|&j| placed[j]).collect();
        let onto = union_of(&parts, &poses, &placed_views).map_err(err(k))?;
        let mut best: Option<(Rigid, super::Registration, &PairFit)> = None;
        let mut spread = 0.0f64;
        for f in through {
            // Through the placed view's pose: onto it, or the inverse of its fit onto view k.
            let start = if f.scene == k { poses[f.model].after(&f.fit.transform) } else { poses[f.scene].after(&f.fit.transform.inverse()) };
            let Ok(mut r) = register_prepared(&parts[k].moved(&start), &onto, &fine_only) else { continue };
            let pose = r.transform.after(&start);
            r.role_swap = r.role_swap.map(|w| w.after(&start));
            if let Some((b, _, _)) = &best {
                spread = spread.max(pose.after(&b.inverse()).angle_deg());
            }
            if best.as_ref().is_none_or(|(_, b, _)| r.rmse < b.rmse) {
                best = Some((pose, r, f));
            }
        }
        let (pose, r, edge) = best.ok_or(ViewError { index: k, source: RegistrationError::NoOverlap })?;
        poses[k] = pose;
        placed[k] = true;
        let mut ambiguity = r.ambiguity.or(edge.fit.ambiguity.clone());
        if spread > 1.0 {
            let note = format!("placements through different views disagreed by up to {spread:.1}°; the one with the lowest residual on the placed views was kept");
            super::add_note(&mut ambiguity, note);
        }
        if !edge.good {
            let via = if k == edge.scene { edge.model } else { edge.scene };
            let spacing = parts[edge.model].spacing.max(1e-300);
            let note = format!("placed through view {via}, whose registration with it fits poorly (rmse {:.4} = {:.1} model spacings): no pair of it with a placed view fits better", edge.fit.rmse, edge.fit.rmse / spacing);
            super::add_note(&mut ambiguity, note);
        }
        out[k] = Some(ViewPose { transform: poses[k], rmse: r.rmse, pairs: r.pairs, overlap: r.overlap, ambiguity, undetermined: r.undetermined, uncertainty: r.uncertainty, role_swap: r.role_swap });
    }
    // (Each pass above placed one more view or returned.)
    let mut out: Vec<ViewPose> = out.into_iter().enumerate().map(|(k, v)| v.ok_or(ViewError { index: k, source: RegistrationError::NoOverlap })).collect::<Result<_, _>>()?;
    let sequential = poses.clone();
    let mut done = 0;
    let mut last_change = (0.0, 0.0);
    let mut settled = None;
    let mut stalled = false;
    // The pair-weighted mean squared residual after the last round.
    let residual = |out: &[ViewPose]| {
        let (sw, s2) = out[1..].iter().fold((0.0, 0.0), |(w, s), v| (w + v.pairs as f64, s + v.pairs as f64 * v.rmse * v.rmse));
        if sw > 0.0 {
            s2 / sw
        } else {
            f64::NAN
        }
    };
    let mut previous = f64::NAN;
    // The last round's records (poses included) and change, for undoing a
    // worse one.
    let mut kept: Option<(Vec<ViewPose>, (f64, f64))> = None;
    for _ in 0..rounds {
        done += 1;
        last_change = (0.0f64, 0.0f64);
        for k in 1..parts.len() {
            let model = union(&parts, &poses, Some(k)).map_err(err(k))?;
            let scene = parts[k].moved(&poses[k]);
            let r = register_prepared(&scene, &model, &fine_only).map_err(err(k))?;
            let c = scene.centroid;
            last_change.0 = last_change.0.max(r.transform.angle_deg());
            last_change.1 = last_change.1.max(norm(sub(r.transform.apply(c), c)));
            let role_swap = r.role_swap.map(|w| w.after(&poses[k]));
            poses[k] = r.transform.after(&poses[k]);
            let amb = r.ambiguity.or(out[k].ambiguity.take());
            out[k] = ViewPose { transform: poses[k], rmse: r.rmse, pairs: r.pairs, overlap: r.overlap, ambiguity: amb, undetermined: r.undetermined, uncertainty: r.uncertainty, role_swap };
        }
        // No view moved by more than a thousandth of the sampling: converged.
        let spacing = parts.iter().map(|p| p.spacing).fold(f64::INFINITY, f64::min);
        let still = last_change.0 < SETTLED_DEG && last_change.1 < SETTLED_SPACINGS * spacing;
        settled = Some(still);
        if still {
            break;
        }
        let now = residual(&out);
        if super::timing_level() >= 1 {
            eprintln!("[views] round {done}: residual {:.9e} (rms {:.6}), last change {:.2e}° / {:.2e}", now, now.sqrt(), last_change.0, last_change.1);
        }
        match round_verdict(previous, now) {
            RoundVerdict::Improved => {}
            RoundVerdict::Stalled => {
                stalled = true;
                break;
            }
            RoundVerdict::Worse => {
                stalled = true;
                if let Some((o, c)) = kept.take() {
                    (out, last_change) = (o, c);
                    done -= 1;
                }
                break;
            }
        }
        previous = now;
        kept = Some((out.clone(), last_change));
    }
    Ok(MultiView { views: out, sequential, rounds: done, last_change, settled, stalled })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A round goes on while its residual falls by more than
    /// `STALLED_RELATIVE`, stops within it, and is undone above it.
    #[test]
    fn round_verdict_stops_within_the_threshold_and_undoes_a_rise() {
        let check = |previous: f64, now: f64, expected: RoundVerdict| assert_eq!(round_verdict(previous, now), expected, "{previous} -> {now}");
        check(f64::NAN, 1.0, RoundVerdict::Improved);
        check(1.0, 0.99, RoundVerdict::Improved);
        // The pump cover's rounds 1 and 2 (docs/registration-log.md).
        check(2.182714742e-2, 2.182695722e-2, RoundVerdict::Stalled);
        check(1.0, 1.0, RoundVerdict::Stalled);
        check(1.0, 1.0 + 0.5 * STALLED_RELATIVE, RoundVerdict::Stalled);
        check(1.0, 1.0 + 2.0 * STALLED_RELATIVE, RoundVerdict::Worse);
        check(1.0, f64::NAN, RoundVerdict::Stalled);
    }

    fn fit(scene: usize, model: usize, good: bool, pairs: usize) -> FitQuality {
        FitQuality { scene, model, good, pairs }
    }

    /// Places every view from view 0 by `next_view`: (view, fits it went through).
    fn check(n: usize, fits: &[FitQuality], expected: &[(usize, &[usize])]) {
        let mut placed = vec![false; n];
        placed[0] = true;
        let mut order = Vec::new();
        while let Some((k, through)) = next_view(&placed, fits) {
            placed[k] = true;
            order.push((k, through));
        }
        let expected: Vec<(usize, Vec<usize>)> = expected.iter().map(|(k, t)| (*k, t.to_vec())).collect();
        assert_eq!(order, expected);
    }

    /// The ten Stanford bunny scans (bun000, bun045, bun090, bun180, bun270,
    /// bun315, chin, ear_back, top2, top3: each later one registered onto
    /// each earlier one): the 16 fits within 1.5 spacings, measured in
    /// session 22, are the ones that landed within 0.35° of `bun.conf`; the
    /// others here stand for the 29 poor ones. Every view goes through good
    /// fits only, bun180 (3) and bun270 (4) after the views they fit.
    #[test]
    fn next_view_places_through_good_fits_first() {
        let good = [(1, 0), (2, 0), (2, 1), (5, 0), (5, 1), (6, 0), (6, 4), (7, 3), (8, 2), (8, 3), (8, 4), (8, 7), (9, 0), (9, 1), (9, 2), (9, 5)];
        let mut fits: Vec<FitQuality> = good.iter().map(|&(s, m)| fit(s, m, true, 20_000)).collect();
        // Poor fits with many pairs: never chosen while a good one joins.
        fits.extend([(3, 0), (3, 2), (4, 0), (4, 3), (7, 0)].map(|(s, m)| fit(s, m, false, 40_000)));
        check(10, &fits, &[(1, &[0]), (2, &[1, 2]), (5, &[3, 4]), (6, &[5]), (4, &[6]), (8, &[8, 10]), (3, &[9]), (7, &[7, 11]), (9, &[12, 13, 14, 15])]);
    }

    /// With no good fit left, the best-paired fit's view goes next, through
    /// all its fits onto placed views (view 2 onto 0; 2 onto 1 has more pairs
    /// but does not join yet); then a good fit is first again (3 onto 2); a
    /// view no fit reaches (4) is never placed.
    #[test]
    fn next_view_falls_back_to_the_best_paired_fit() {
        let fits = [fit(1, 0, false, 900), fit(2, 0, false, 1200), fit(2, 1, false, 5000), fit(3, 2, true, 100)];
        check(5, &fits, &[(2, &[1]), (3, &[3]), (1, &[0, 2])]);
    }
}
