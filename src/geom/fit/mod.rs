//! Least-squares fits of primitives to points, on the geometric
//! (orthogonal) distance: plane, sphere, cylinder, cone, torus. One file
//! per primitive; initial values from normals and curvature, then
//! Levenberg–Marquardt ([`levenberg_marquardt`]). Points, normals and
//! parameters are in the caller's frame and length unit.
//!
//! It knows points, not meshes or regions: the segmentation's caller
//! gathers each region's points.

pub mod fit_cone;
pub mod fit_cylinder;
pub mod fit_plane;
pub mod fit_sphere;
pub mod fit_torus;
pub mod levenberg_marquardt;

use nalgebra::{Matrix3, SymmetricEigen};

use crate::geom::vec3::*;

/// A fitted primitive. Directions are unit vectors.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(tag = "primitive", rename_all = "snake_case")]
pub enum Primitive {
    /// `normal` points out of the material (along the points' normals).
    Plane {
        point: V3,
        normal: V3,
    },
    Sphere {
        center: V3,
        radius: f64,
    },
    /// `axis_point`: the axis point nearest the points' centroid.
    Cylinder {
        axis_point: V3,
        axis_direction: V3,
        radius: f64,
    },
    /// `axis_direction` points from the apex into the cone (radius grows along it).
    Cone {
        apex: V3,
        axis_direction: V3,
        half_angle_deg: f64,
    },
    Torus {
        center: V3,
        axis_direction: V3,
        major_radius: f64,
        minor_radius: f64,
    },
}

/// The kinds, simplest first (fewest parameters).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    Plane,
    Sphere,
    Cylinder,
    Cone,
    Torus,
}

impl Kind {
    pub fn name(self) -> &'static str {
        match self {
            Kind::Plane => "plane",
            Kind::Sphere => "sphere",
            Kind::Cylinder => "cylinder",
            Kind::Cone => "cone",
            Kind::Torus => "torus",
        }
    }
    pub fn parse(s: &str) -> Option<Kind> {
        Some(match s {
            "plane" => Kind::Plane,
            "sphere" => Kind::Sphere,
            "cylinder" => Kind::Cylinder,
            "cone" => Kind::Cone,
            "torus" => Kind::Torus,
            _ => return None,
        })
    }
    /// Degrees of freedom of the surface (the least points that determine it).
    pub fn dof(self) -> usize {
        match self {
            Kind::Plane => 3,
            Kind::Sphere => 4,
            Kind::Cylinder => 5,
            Kind::Cone => 6,
            Kind::Torus => 7,
        }
    }
}

impl Primitive {
    pub fn kind(&self) -> Kind {
        match self {
            Primitive::Plane { .. } => Kind::Plane,
            Primitive::Sphere { .. } => Kind::Sphere,
            Primitive::Cylinder { .. } => Kind::Cylinder,
            Primitive::Cone { .. } => Kind::Cone,
            Primitive::Torus { .. } => Kind::Torus,
        }
    }

    /// Signed orthogonal distance of `q` (positive outside a sphere,
    /// cylinder, cone or torus tube; along the normal for a plane).
    pub fn distance(&self, q: V3) -> f64 {
        match *self {
            Primitive::Plane { point, normal } => dot(sub(q, point), normal),
            Primitive::Sphere { center, radius } => norm(sub(q, center)) - radius,
            Primitive::Cylinder { axis_point, axis_direction, radius } => {
                let v = sub(q, axis_point);
                norm(sub(v, scale(axis_direction, dot(v, axis_direction)))) - radius
            }
            Primitive::Cone { apex, axis_direction, half_angle_deg } => {
                let t = half_angle_deg.to_radians();
                let v = sub(q, apex);
                let h = dot(v, axis_direction);
                let rho = norm(sub(v, scale(axis_direction, h)));
                rho * t.cos() - h * t.sin()
            }
            Primitive::Torus { center, axis_direction, major_radius, minor_radius } => {
                let v = sub(q, center);
                let h = dot(v, axis_direction);
                let rho = norm(sub(v, scale(axis_direction, h)));
                ((rho - major_radius).powi(2) + h * h).sqrt() - minor_radius
            }
        }
    }
}

impl Primitive {
    /// [`distance`](Self::distance) and its gradient at `q` (a unit vector:
    /// the surface normal at the foot of `q`, on the side where the distance
    /// grows). None where the gradient is not defined: on a sphere's centre,
    /// a cylinder's or cone's axis, a torus' core circle or axis.
    pub fn distance_and_gradient(&self, q: V3) -> Option<(f64, V3)> {
        // "On" the axis, centre or core circle: within 1e-12 of the
        // primitive's own length (its radius, or for a cone the point's
        // distance from the apex), so that the test is the same in any unit.
        // The unit radial direction of `v` away from the axis `u`, and its
        // length, unless that is within 1e-12 of `size`.
        let radial = |v: V3, u: V3, size: f64| -> Option<(V3, f64)> {
            let r = sub(v, scale(u, dot(v, u)));
            let l = norm(r);
            (l > 1e-12 * size.abs()).then(|| (scale(r, 1.0 / l), l))
        };
        let out = match *self {
            Primitive::Plane { point, normal } => (dot(sub(q, point), normal), normal),
            Primitive::Sphere { center, radius } => {
                let v = sub(q, center);
                let l = norm(v);
                if !(l > 1e-12 * radius.abs()) {
                    return None;
                }
                (l - radius, scale(v, 1.0 / l))
            }
            Primitive::Cylinder { axis_point, axis_direction, radius } => {
                let (e, rho) = radial(sub(q, axis_point), axis_direction, radius)?;
                (rho - radius, e)
            }
            Primitive::Cone { apex, axis_direction, half_angle_deg } => {
                let t = half_angle_deg.to_radians();
                let v = sub(q, apex);
                let h = dot(v, axis_direction);
                let (e, rho) = radial(v, axis_direction, norm(v))?;
                (rho * t.cos() - h * t.sin(), sub(scale(e, t.cos()), scale(axis_direction, t.sin())))
            }
            Primitive::Torus { center, axis_direction, major_radius, minor_radius } => {
                let v = sub(q, center);
                let h = dot(v, axis_direction);
                let (e, rho) = radial(v, axis_direction, major_radius)?;
                // From the nearest point of the core circle to q.
                let w = add(scale(e, rho - major_radius), scale(axis_direction, h));
                let l = norm(w);
                if !(l > 1e-12 * minor_radius.abs()) {
                    return None;
                }
                (l - minor_radius, scale(w, 1.0 / l))
            }
        };
        (out.0.is_finite() && out.1.iter().all(|c| c.is_finite())).then_some(out)
    }
}

/// A fit and its quality.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Fit {
    pub primitive: Primitive,
    /// Root mean square of the orthogonal distances, length.
    pub rms: f64,
    /// Peak-to-valley of the signed distances (flatness, sphericity,
    /// cylindricity-style form error; minimum-zone would be a little less).
    pub form_deviation: f64,
    pub points: usize,
}

/// Why a fit is not given.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FitError {
    #[error("{kind} needs at least {needed} points, the region has {got}")]
    TooFewPoints { kind: &'static str, needed: usize, got: usize },
    #[error("{kind}: the points do not determine one ({why})")]
    Degenerate { kind: &'static str, why: &'static str },
}

/// Points for a fit: positions with their unit normals (outward) and, for
/// initial values, principal curvatures (κ1 ≥ κ2; may be NaN).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    pub points: &'a [V3],
    pub normals: &'a [V3],
    pub k1: &'a [f64],
    pub k2: &'a [f64],
}

/// Fits one kind.
pub fn fit(kind: Kind, s: &Sample<'_>) -> Result<Fit, FitError> {
    let needed = kind.dof() + 1;
    if s.points.len() < needed {
        return Err(FitError::TooFewPoints { kind: kind.name(), needed, got: s.points.len() });
    }
    let primitive = match kind {
        Kind::Plane => fit_plane::fit_plane(s)?,
        Kind::Sphere => fit_sphere::fit_sphere(s)?,
        Kind::Cylinder => fit_cylinder::fit_cylinder(s)?,
        Kind::Cone => fit_cone::fit_cone(s)?,
        Kind::Torus => fit_torus::fit_torus(s)?,
    };
    Ok(quality(primitive, s.points))
}

/// The Levenberg–Marquardt model of a fit: the residual of point i is
/// [`Primitive::distance`] of the primitive `at(x)`, so every fit minimises
/// exactly the distance its rms and form deviation report.
pub(crate) struct PrimitiveModel<'a> {
    pub points: &'a [V3],
    pub n_params: usize,
    /// The primitive a parameter vector stands for (unit axes normalised here,
    /// as the Jacobian's differences move them off unit length).
    pub at: fn(&[f64]) -> Primitive,
    /// Back onto the parameters' manifold after a step.
    pub normalise: fn(&mut [f64]),
}

impl levenberg_marquardt::Model for PrimitiveModel<'_> {
    fn n_params(&self) -> usize {
        self.n_params
    }
    fn n_residuals(&self) -> usize {
        self.points.len()
    }
    fn residual(&self, x: &[f64], i: usize) -> f64 {
        (self.at)(x).distance(self.points[i])
    }
    fn normalise(&self, x: &mut [f64]) {
        (self.normalise)(x)
    }
}

/// The unit axis stored at x[3..6].
pub(crate) fn axis_at(x: &[f64]) -> V3 {
    normalize([x[3], x[4], x[5]])
}

/// Puts the axis at x[3..6] back to unit length.
pub(crate) fn normalise_axis(x: &mut [f64]) {
    let d = axis_at(x);
    x[3..6].copy_from_slice(&d);
}

/// rms and peak-to-valley of `primitive` on `points`.
pub fn quality(primitive: Primitive, points: &[V3]) -> Fit {
    let (mut lo, mut hi, mut ss) = (f64::INFINITY, f64::NEG_INFINITY, 0.0);
    for &q in points {
        let d = primitive.distance(q);
        lo = lo.min(d);
        hi = hi.max(d);
        ss += d * d;
    }
    Fit { primitive, rms: (ss / points.len().max(1) as f64).sqrt(), form_deviation: hi - lo, points: points.len() }
}

/// `points` about their centroid `o` and in units of their RMS distance
/// `s` from it: (o, s, (p − o) / s). The iterative fits work on these, so
/// that a fit does not depend on the input's unit: Levenberg–Marquardt's
/// difference step and damping floor are fixed numbers, and on a block
/// scaled by 1e-9 the segmentation gave 34 regions where it gives 25 from
/// 1e-6 to 1e15. A point lies at `o + s · p'`; lengths scale by `s`.
pub(crate) fn centred_and_scaled(points: &[V3]) -> (V3, f64, Vec<V3>) {
    let o = centroid(points);
    let ms = points
        .iter()
        .map(|p| {
            let d = sub(*p, o);
            dot(d, d)
        })
        .sum::<f64>()
        / points.len().max(1) as f64;
    let s = if ms.sqrt() > 0.0 { ms.sqrt() } else { 1.0 };
    (o, s, points.iter().map(|p| scale(sub(*p, o), 1.0 / s)).collect())
}

/// Mean of `points`.
pub(crate) fn centroid(points: &[V3]) -> V3 {
    let mut c = [0.0; 3];
    for p in points {
        c = add(c, *p);
    }
    scale(c, 1.0 / points.len().max(1) as f64)
}

/// Eigenvectors of Σ (x − m)(x − m)ᵀ (m = mean if `centred`), by ascending eigenvalue.
pub(crate) fn scatter_axes(xs: &[V3], centred: bool) -> ([f64; 3], [V3; 3]) {
    let m = if centred { centroid(xs) } else { [0.0; 3] };
    let mut a = Matrix3::<f64>::zeros();
    for x in xs {
        let d = sub(*x, m);
        for i in 0..3 {
            for j in 0..3 {
                a[(i, j)] += d[i] * d[j];
            }
        }
    }
    let e = SymmetricEigen::new(a);
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| e.eigenvalues[i].total_cmp(&e.eigenvalues[j]));
    let col = |k: usize| [e.eigenvectors[(0, k)], e.eigenvectors[(1, k)], e.eigenvectors[(2, k)]];
    ([e.eigenvalues[idx[0]], e.eigenvalues[idx[1]], e.eigenvalues[idx[2]]], [col(idx[0]), col(idx[1]), col(idx[2])])
}

/// A sign for an undirected axis, so reports are reproducible: the
/// largest component positive.
pub(crate) fn canonical_axis(d: V3) -> V3 {
    let d = normalize(d);
    let k = (0..3).max_by(|&a, &b| d[a].abs().total_cmp(&d[b].abs())).unwrap();
    if d[k] < 0.0 {
        scale(d, -1.0)
    } else {
        d
    }
}

/// Circle through 2D points by the algebraic (Kåsa) fit: (centre, radius).
pub(crate) fn circle_2d(pts: &[[f64; 2]]) -> Option<([f64; 2], f64)> {
    // x² + y² = 2 a x + 2 b y + c
    let mut lsq = crate::geom::small_lsq::NormalEquations::<3>::new();
    for p in pts {
        lsq.add(&[2.0 * p[0], 2.0 * p[1], 1.0], p[0] * p[0] + p[1] * p[1]);
    }
    let s = lsq.solve(1e-12)?;
    let r2 = s[2] + s[0] * s[0] + s[1] * s[1];
    (r2 > 0.0).then(|| ([s[0], s[1]], r2.sqrt()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The gradient is the distance's own (central differences) and a unit
    /// vector, for every kind at points around it; None on the axis.
    #[test]
    fn distance_and_gradient_agree_with_the_distance() {
        let u = normalize([0.2, -0.3, 0.9]);
        let shapes = [
            Primitive::Plane { point: [1.0, 2.0, 3.0], normal: u },
            Primitive::Sphere { center: [1.0, 2.0, 3.0], radius: 2.0 },
            Primitive::Cylinder { axis_point: [1.0, 2.0, 3.0], axis_direction: u, radius: 2.0 },
            Primitive::Cone { apex: [1.0, 2.0, 3.0], axis_direction: u, half_angle_deg: 30.0 },
            Primitive::Torus { center: [1.0, 2.0, 3.0], axis_direction: u, major_radius: 5.0, minor_radius: 1.5 },
        ];
        let mut rng = crate::geom::mesh::generate::SplitMix(7);
        for s in &shapes {
            for _ in 0..200 {
                let q = [1.0 + 6.0 * rng.symmetric(), 2.0 + 6.0 * rng.symmetric(), 3.0 + 6.0 * rng.symmetric()];
                let (d, g) = s.distance_and_gradient(q).unwrap();
                assert!((d - s.distance(q)).abs() < 1e-12);
                assert!((norm(g) - 1.0).abs() < 1e-12);
                let h = 1e-6;
                for k in 0..3 {
                    let (mut a, mut b) = (q, q);
                    a[k] += h;
                    b[k] -= h;
                    let fd = (s.distance(a) - s.distance(b)) / (2.0 * h);
                    assert!((fd - g[k]).abs() < 1e-6, "{s:?} at {q:?}: d/dx{k} {fd} against {}", g[k]);
                }
            }
        }
        let on_axis = add([1.0, 2.0, 3.0], scale(u, 0.7));
        assert_eq!(shapes[2].distance_and_gradient(on_axis), None);
        assert_eq!(shapes[1].distance_and_gradient([1.0, 2.0, 3.0]), None);
        // In another unit: the distance scales, the gradient does not, and
        // "on the axis" is the same test (it was an absolute 1e-12).
        for k in [1e-15, 1e15] {
            let scaled = |p: &Primitive| match *p {
                Primitive::Plane { point, normal } => Primitive::Plane { point: scale(point, k), normal },
                Primitive::Sphere { center, radius } => Primitive::Sphere { center: scale(center, k), radius: k * radius },
                Primitive::Cylinder { axis_point, axis_direction, radius } => Primitive::Cylinder { axis_point: scale(axis_point, k), axis_direction, radius: k * radius },
                Primitive::Cone { apex, axis_direction, half_angle_deg } => Primitive::Cone { apex: scale(apex, k), axis_direction, half_angle_deg },
                Primitive::Torus { center, axis_direction, major_radius, minor_radius } => Primitive::Torus { center: scale(center, k), axis_direction, major_radius: k * major_radius, minor_radius: k * minor_radius },
            };
            for s in &shapes {
                for q in [[4.0, -1.0, 2.5], [0.5, 3.0, 7.0]] {
                    let ((d, g), (dk, gk)) = (s.distance_and_gradient(q).unwrap(), scaled(s).distance_and_gradient(scale(q, k)).unwrap());
                    assert!((dk / k - d).abs() < 1e-9 && norm(sub(g, gk)) < 1e-9, "{s:?} × {k:e}");
                }
            }
            assert_eq!(scaled(&shapes[2]).distance_and_gradient(scale(on_axis, k)), None, "× {k:e}");
        }
    }
}
