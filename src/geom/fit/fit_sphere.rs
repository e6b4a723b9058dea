//! Sphere: the algebraic fit |q|² = 2 c·q + k for a start, then
//! Levenberg–Marquardt on |q − c| − r.

use super::levenberg_marquardt::levenberg_marquardt;
use super::{centred_and_scaled, FitError, Primitive, PrimitiveModel, Sample};
use crate::geom::small_lsq::NormalEquations;
use crate::geom::vec3::*;

pub fn fit_sphere(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let (o, k, pts) = centred_and_scaled(s.points);
    let mut lsq = NormalEquations::<4>::new();
    for p in &pts {
        lsq.add(&[2.0 * p[0], 2.0 * p[1], 2.0 * p[2], 1.0], dot(*p, *p));
    }
    let a = lsq.solve(1e-12).ok_or(FitError::Degenerate { kind: "sphere", why: "the points are coplanar or collinear" })?;
    let c = [a[0], a[1], a[2]];
    let r2 = a[3] + dot(c, c);
    if !(r2 > 0.0) {
        return Err(FitError::Degenerate { kind: "sphere", why: "no real radius" });
    }
    let model = PrimitiveModel { points: &pts, n_params: 4, at: |x| Primitive::Sphere { center: [x[0], x[1], x[2]], radius: x[3] }, normalise: |_| {} };
    let (x, _) = levenberg_marquardt(&model, vec![c[0], c[1], c[2], r2.sqrt()], 50);
    Ok(Primitive::Sphere { center: add(scale([x[0], x[1], x[2]], k), o), radius: k * x[3].abs() })
}
