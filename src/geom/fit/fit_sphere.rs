//! Sphere: the algebraic fit |q|² = 2 c·q + k for a start, then
//! Levenberg–Marquardt on |q − c| − r.

use super::levenberg_marquardt::{levenberg_marquardt, Model};
use super::{centroid, FitError, Primitive, Sample};
use crate::geom::small_lsq::NormalEquations;
use crate::geom::vec3::*;

struct SphereModel<'a>(&'a [V3]);

impl Model for SphereModel<'_> {
    fn n_params(&self) -> usize {
        4
    }
    fn n_residuals(&self) -> usize {
        self.0.len()
    }
    fn residual(&self, x: &[f64], i: usize) -> f64 {
        norm(sub(self.0[i], [x[0], x[1], x[2]])) - x[3]
    }
}

pub fn fit_sphere(s: &Sample<'_>) -> Result<Primitive, FitError> {
    let o = centroid(s.points);
    let pts: Vec<V3> = s.points.iter().map(|p| sub(*p, o)).collect();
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
    let (x, _) = levenberg_marquardt(&SphereModel(&pts), vec![c[0], c[1], c[2], r2.sqrt()], 50);
    Ok(Primitive::Sphere { center: add([x[0], x[1], x[2]], o), radius: x[3].abs() })
}
