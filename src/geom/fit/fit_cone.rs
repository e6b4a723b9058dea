//! Cone: normals make a constant angle with the axis (least eigenvector of
//! their centred scatter gives the axis, their mean projection the half
//! angle); every normal line through a point passes the axis and the
//! generator through the apex is perpendicular to it, so the apex solves
//! Σ (n·(a − q))² → min. Then Levenberg–Marquardt on ρ cos θ − h sin θ.

use super::levenberg_marquardt::levenberg_marquardt;
use super::{axis_at, centred_and_scaled, normalise_axis, scatter_axes, FitError, Primitive, PrimitiveModel, Sample};
use crate::geom::small_lsq::NormalEquations;
use crate::geom::vec3::*;

/// Parameters: apex (3), axis (3), half angle in radians.
fn cone_at(x: &[f64]) -> Primitive {
    Primitive::Cone { apex: [x[0], x[1], x[2]], axis_direction: axis_at(x), half_angle_deg: x[6].to_degrees() }
}

pub fn fit_cone(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let (o, k, pts) = centred_and_scaled(s.points);
    let (_, axes) = scatter_axes(s.normals, true);
    let mut d = axes[0];
    let mut lsq = NormalEquations::<3>::new();
    for (p, n) in pts.iter().zip(s.normals) {
        lsq.add(n, dot(*n, *p));
    }
    let apex = lsq.solve(1e-9).ok_or(FitError::Degenerate { kind: "cone", why: "the normals do not meet in an apex (a cylinder or a plane)" })?;
    // The axis points from the apex into the points.
    let mean_h = pts.iter().map(|p| dot(sub(*p, apex), d)).sum::<f64>() / pts.len() as f64;
    if mean_h < 0.0 {
        d = scale(d, -1.0);
    }
    let mean_nd = s.normals.iter().map(|n| dot(*n, d)).sum::<f64>() / s.normals.len() as f64;
    let theta = mean_nd.abs().min(1.0).asin();
    let model = PrimitiveModel { points: &pts, n_params: 7, at: cone_at, normalise: normalise_axis };
    let (x, _) = levenberg_marquardt(&model, vec![apex[0], apex[1], apex[2], d[0], d[1], d[2], theta.max(1e-3)], 50);
    let mut d = [x[3], x[4], x[5]];
    let mut t = x[6];
    // (d, θ) and (−d, −θ) are one cone; report θ in (0°, 90°).
    if t < 0.0 {
        t = -t;
        d = scale(d, -1.0);
    }
    if !(t > 0.0 && t < std::f64::consts::FRAC_PI_2) {
        return Err(FitError::Degenerate { kind: "cone", why: "the half angle left (0°, 90°)" });
    }
    Ok(Primitive::Cone { apex: add(scale([x[0], x[1], x[2]], k), o), axis_direction: normalize(d), half_angle_deg: t.to_degrees() })
}
