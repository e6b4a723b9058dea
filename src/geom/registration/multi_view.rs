//! Several views into one frame, the first view's (thesis chapter 6's case
//! study registers its scans one after another):
//!
//! 1. sequential accumulation: view k is registered (coarse + fine) onto
//!    each view already placed, each such placement is refined onto the
//!    union of the placed views, and the lowest residual is kept — a single
//!    pairing (onto the predecessor or onto the union) measured wrong on the
//!    pump cover's third view;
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
    /// The pose's standard uncertainty from that registration (view 0's
    /// frame; None for view 0 and where a motion is undetermined).
    pub uncertainty: Option<super::pose_covariance::PoseCovariance>,
}

/// The outcome of a multi-view registration.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MultiView {
    pub views: Vec<ViewPose>,
    /// The poses after the sequential pass, before refinement.
    pub sequential: Vec<Rigid>,
    /// Refinement rounds run (may stop early when no view moves).
    pub rounds: usize,
    /// Largest pose change in the last round: (degrees, length units at the view's centroid).
    pub last_change: (f64, f64),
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
    let mut points = Vec::new();
    let mut shape = LocalShape::default();
    for (k, (p, t)) in parts.iter().zip(poses).enumerate() {
        if Some(k) == skip {
            continue;
        }
        points.extend(p.points_strided(1).iter().map(|q| t.apply(*q)));
        shape.append_rotated(&p.local_shape_strided(1), |n| t.rotate(n));
    }
    Prepared::with_shape(points, shape, "union of the other views")
}

/// Registers `views` into the first one's frame; `rounds` of global
/// refinement follow the sequential pass (0 = sequential only).
pub fn register_views(views: &[PointCloud], o: &Options, rounds: usize) -> Result<MultiView, ViewError> {
    let err = |index: usize| move |source: RegistrationError| ViewError { index, source };
    if views.len() < 2 {
        return Err(ViewError { index: views.len(), source: RegistrationError::TooFewPoints { what: "view list (views)", n: views.len(), min: 2 } });
    }
    // The trees in parallel; the first bad view (lowest index) is reported.
    let built: Vec<Result<Prepared, RegistrationError>> = views.par_iter().map(|v| Prepared::new(v, "view")).collect();
    let parts: Vec<Prepared> = built.into_iter().enumerate().map(|(k, r)| r.map_err(err(k))).collect::<Result<_, _>>()?;
    let mut poses = vec![Rigid::IDENTITY; parts.len()];
    let mut out: Vec<ViewPose> = vec![ViewPose { transform: Rigid::IDENTITY, rmse: 0.0, pairs: 0, overlap: 1.0, ambiguity: None, uncertainty: None }];
    let fine_only = Options { coarse: Coarse::None, ..*o };
    for k in 1..parts.len() {
        // View k onto each placed view j, placed through it, then each such
        // pose refined onto the union of the placed views; the lowest
        // residual wins. (Onto the union directly, the pump cover's view 3
        // took the 180° twin; onto view 2 alone it ended 60° off, onto view
        // 1 it was right: one pairing is not enough.)
        let placed = union(&parts[..k], &poses[..k], None).map_err(err(k))?;
        let mut best: Option<(Rigid, super::Registration)> = None;
        let mut first_err = None;
        let mut spread = 0.0f64;
        for j in 0..k {
            let pair = match register_prepared(&parts[k], &parts[j], o) {
                Ok(r) => r,
                Err(e) => {
                    first_err.get_or_insert(e);
                    continue;
                }
            };
            let start = poses[j].after(&pair.transform);
            let Ok(r) = register_prepared(&parts[k].moved(&start), &placed, &fine_only) else { continue };
            let pose = r.transform.after(&start);
            if let Some((b, _)) = &best {
                spread = spread.max(pose.after(&b.inverse()).angle_deg());
            }
            let r = super::Registration { ambiguity: r.ambiguity.or(pair.ambiguity), ..r };
            if best.as_ref().is_none_or(|(_, b)| r.rmse < b.rmse) {
                best = Some((pose, r));
            }
        }
        let (pose, r) = best.ok_or_else(|| ViewError { index: k, source: first_err.unwrap_or(RegistrationError::NoOverlap) })?;
        poses[k] = pose;
        let mut ambiguity = r.ambiguity;
        if spread > 1.0 {
            let note = format!("placements through different views disagreed by up to {spread:.1}°; the one with the lowest residual on the placed views was kept");
            super::add_note(&mut ambiguity, note);
        }
        out.push(ViewPose { transform: pose, rmse: r.rmse, pairs: r.pairs, overlap: r.overlap, ambiguity, uncertainty: r.uncertainty });
    }
    let sequential = poses.clone();
    let mut done = 0;
    let mut last_change = (0.0, 0.0);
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
            poses[k] = r.transform.after(&poses[k]);
            let amb = r.ambiguity.or(out[k].ambiguity.take());
            out[k] = ViewPose { transform: poses[k], rmse: r.rmse, pairs: r.pairs, overlap: r.overlap, ambiguity: amb, uncertainty: r.uncertainty };
        }
        // No view moved by more than a thousandth of the sampling: converged.
        let spacing = parts.iter().map(|p| p.spacing).fold(f64::INFINITY, f64::min);
        if last_change.0 < 1e-4 && last_change.1 < 1e-3 * spacing {
            break;
        }
    }
    Ok(MultiView { views: out, sequential, rounds: done, last_change })
}
