//! Rigid transforms p ↦ R p + t and their least-squares estimates from
//! paired points: the SVD solution with the reflection fix (thesis eq.
//! 4-20 to 4-24), Horn's closed-form unit quaternion (eq. 4-25 to 4-29), and
//! the linearised point-to-plane step.

use nalgebra::{Matrix3, Matrix4, SymmetricEigen};

use crate::geom::small_lsq::NormalEquations;
use crate::geom::vec3::*;

/// A proper rigid motion: `apply(p) = r p + t`, r orthonormal, det r = +1.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Rigid {
    /// Row-major rotation.
    pub r: [[f64; 3]; 3],
    pub t: V3,
}

impl Rigid {
    pub const IDENTITY: Rigid = Rigid { r: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]], t: [0.0; 3] };

    #[inline]
    pub fn rotate(&self, p: V3) -> V3 {
        [dot(self.r[0], p), dot(self.r[1], p), dot(self.r[2], p)]
    }

    #[inline]
    pub fn apply(&self, p: V3) -> V3 {
        add(self.rotate(p), self.t)
    }

    /// `self ∘ first`: first `first`, then `self`.
    pub fn after(&self, first: &Rigid) -> Rigid {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                r[i][j] = (0..3).map(|k| self.r[i][k] * first.r[k][j]).sum();
            }
        }
        Rigid { r, t: self.apply(first.t) }
    }

    pub fn inverse(&self) -> Rigid {
        let mut rt = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                rt[i][j] = self.r[j][i];
            }
        }
        let inv = Rigid { r: rt, t: [0.0; 3] };
        Rigid { r: rt, t: scale(inv.rotate(self.t), -1.0) }
    }

    /// The 4×4 homogeneous matrix, row-major.
    pub fn matrix(&self) -> [[f64; 4]; 4] {
        let mut m = [[0.0; 4]; 4];
        for i in 0..3 {
            m[i][..3].copy_from_slice(&self.r[i]);
            m[i][3] = self.t[i];
        }
        m[3][3] = 1.0;
        m
    }

    /// From a row-major 4×4 whose upper-left block is a rotation.
    pub fn from_matrix(m: &[[f64; 4]; 4]) -> Rigid {
        let mut r = [[0.0; 3]; 3];
        for i in 0..3 {
            r[i].copy_from_slice(&m[i][..3]);
        }
        Rigid { r, t: [m[0][3], m[1][3], m[2][3]] }
    }

    /// Rotation angle in degrees (0 … 180).
    pub fn angle_deg(&self) -> f64 {
        let tr = self.r[0][0] + self.r[1][1] + self.r[2][2];
        ((tr - 1.0) / 2.0).clamp(-1.0, 1.0).acos().to_degrees()
    }

    /// Unit rotation axis (sign: right-handed with the angle in [0, π]);
    /// [0, 0, 1] for the identity. Near a half turn the skew part vanishes,
    /// so the axis is read from R + I = 2 a aᵀ there.
    pub fn axis(&self) -> V3 {
        let r = &self.r;
        let w = [r[2][1] - r[1][2], r[0][2] - r[2][0], r[1][0] - r[0][1]];
        let half_turnish = self.angle_deg() > 90.0;
        if (!half_turnish && norm(w) > 1e-300) || norm(w) > 1e-3 {
            return normalize(w);
        }
        if !half_turnish {
            return [0.0, 0.0, 1.0];
        }
        let cols: [V3; 3] = [[r[0][0] + 1.0, r[1][0], r[2][0]], [r[0][1], r[1][1] + 1.0, r[2][1]], [r[0][2], r[1][2], r[2][2] + 1.0]];
        let best = cols.iter().copied().fold([0.0; 3], |a: V3, c| if norm(c) > norm(a) { c } else { a });
        if norm(best) > 1e-12 {
            normalize(best)
        } else {
            [0.0, 0.0, 1.0]
        }
    }

    /// Mean squared distance from each `src[i]` moved by this motion to
    /// `dst[i]` (`#pairs` each; NaN when empty): e_al of eq. 4-30 after a
    /// step.
    pub fn mean_squared_distance(&self, src: &[V3], dst: &[V3]) -> f64 {
        src.iter()
            .zip(dst)
            .map(|(a, b)| {
                let r = sub(self.apply(*a), *b);
                dot(r, r)
            })
            .sum::<f64>()
            / src.len() as f64
    }

    /// The mean of two nearby motions: the rotation nearest (Frobenius) to
    /// the mean of the matrices, projected back by SVD, and the mean
    /// translation. Exact to second order in their difference.
    pub fn mean(a: &Rigid, b: &Rigid) -> Rigid {
        let m = nalgebra::Matrix3::from_fn(|i, j| 0.5 * (a.r[i][j] + b.r[i][j]));
        let svd = m.svd(true, true);
        let (Some(u), Some(vt)) = (svd.u, svd.v_t) else { return *a };
        let r = u * vt;
        if r.determinant() < 0.0 {
            return *a;
        }
        Rigid { r: std::array::from_fn(|i| std::array::from_fn(|j| r[(i, j)])), t: scale(add(a.t, b.t), 0.5) }
    }

    /// Rotation about unit `axis` by `angle` (radians), Rodrigues.
    pub fn rotation(axis: V3, angle: f64) -> Rigid {
        let [x, y, z] = normalize(axis);
        let (c, s) = (angle.cos(), angle.sin());
        let v = 1.0 - c;
        Rigid { r: [[c + x * x * v, x * y * v - z * s, x * z * v + y * s], [y * x * v + z * s, c + y * y * v, y * z * v - x * s], [z * x * v - y * s, z * y * v + x * s, c + z * z * v]], t: [0.0; 3] }
    }
}

fn centroids(src: &[V3], dst: &[V3]) -> (V3, V3) {
    let n = src.len().max(1) as f64;
    let cs = src.iter().fold([0.0; 3], |a, p| add(a, *p));
    let cd = dst.iter().fold([0.0; 3], |a, p| add(a, *p));
    (scale(cs, 1.0 / n), scale(cd, 1.0 / n))
}

/// Cross-covariance H = Σ (s − μs)(d − μd)ᵀ (eq. 4-20).
fn cross_covariance(src: &[V3], dst: &[V3], ms: V3, md: V3) -> Matrix3<f64> {
    let mut h = Matrix3::zeros();
    for (s, d) in src.iter().zip(dst) {
        let (a, b) = (sub(*s, ms), sub(*d, md));
        for i in 0..3 {
            for j in 0..3 {
                h[(i, j)] += a[i] * b[j];
            }
        }
    }
    h
}

/// The rigid motion minimising Σ |R s + t − d|² by SVD of the
/// cross-covariance, with the reflection fix of eq. 4-24. None with fewer
/// than 3 pairs or when the pairs do not determine a rotation (collinear):
/// the second singular value vanishes.
pub fn fit_rigid_svd(src: &[V3], dst: &[V3]) -> Option<Rigid> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let (ms, md) = centroids(src, dst);
    let h = cross_covariance(src, dst, ms, md);
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u?, svd.v_t?);
    let sv = svd.singular_values;
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| sv[b].total_cmp(&sv[a]));
    if !(sv[order[1]] > 1e-12 * sv[order[0]]) {
        return None;
    }
    // R = V diag(1, 1, det(V Uᵀ)) Uᵀ (H = U Σ Vᵀ with H = Σ s dᵀ).
    let v = vt.transpose();
    let d = (v * u.transpose()).determinant().signum();
    let mut dm = Matrix3::identity();
    // The reflection fix flips the axis of the smallest singular value.
    dm[(order[2], order[2])] = d;
    let r = v * dm * u.transpose();
    let mut out = Rigid::IDENTITY;
    for i in 0..3 {
        for j in 0..3 {
            out.r[i][j] = r[(i, j)];
        }
    }
    out.t = sub(md, out.rotate(ms));
    Some(out)
}

/// The same minimiser by Horn's unit quaternion (eq. 4-25 to 4-29): the
/// eigenvector of the largest eigenvalue of the symmetric 4×4 W.
pub fn fit_rigid_quaternion(src: &[V3], dst: &[V3]) -> Option<Rigid> {
    if src.len() < 3 || src.len() != dst.len() {
        return None;
    }
    let (ms, md) = centroids(src, dst);
    let m = cross_covariance(src, dst, ms, md) / src.len() as f64; // M_qx (eq. 4-25)
    let a = m - m.transpose(); // eq. 4-26
    let delta = [a[(1, 2)], a[(2, 0)], a[(0, 1)]];
    let tr = m.trace();
    let s = m + m.transpose() - Matrix3::identity() * tr;
    let mut w = Matrix4::zeros(); // eq. 4-27
    w[(0, 0)] = tr;
    for i in 0..3 {
        w[(0, i + 1)] = delta[i];
        w[(i + 1, 0)] = delta[i];
        for j in 0..3 {
            w[(i + 1, j + 1)] = s[(i, j)];
        }
    }
    let eig = SymmetricEigen::new(w);
    let mut idx = [0usize, 1, 2, 3];
    idx.sort_by(|&x, &y| eig.eigenvalues[y].total_cmp(&eig.eigenvalues[x]));
    let (l0, l1) = (eig.eigenvalues[idx[0]], eig.eigenvalues[idx[1]]);
    // A repeated top eigenvalue: the rotation is not determined.
    let span = eig.eigenvalues.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if !(l0 - l1 > 1e-12 * span.max(1e-300)) {
        return None;
    }
    let q = eig.eigenvectors.column(idx[0]);
    let sign = if q[0] < 0.0 { -1.0 } else { 1.0 };
    let mut out = Rigid { r: rotation_from_quaternion([sign * q[0], sign * q[1], sign * q[2], sign * q[3]]), t: [0.0; 3] };
    out.t = sub(md, out.rotate(ms)); // eq. 4-29
    Some(out)
}

/// The rotation matrix (row-major) of the unit quaternion (w, x, y, z).
pub fn rotation_from_quaternion([w, x, y, z]: [f64; 4]) -> [[f64; 3]; 3] {
    [[w * w + x * x - y * y - z * z, 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)], [2.0 * (x * y + w * z), w * w - x * x + y * y - z * z, 2.0 * (y * z - w * x)], [2.0 * (x * z - w * y), 2.0 * (y * z + w * x), w * w - x * x - y * y + z * z]]
}

/// One linearised point-to-plane step: the small motion (ω, t) minimising
/// Σ ((s + ω × s + t − d) · n)², made exact by Rodrigues. Also returns the
/// 6×6 normal matrix (rotation rows scaled by `length`, so its eigenvalues
/// compare), whose near-null directions are the undetermined motions.
pub fn fit_point_to_plane(src: &[V3], dst: &[V3], normals: &[V3], length: f64) -> Option<(Rigid, [[f64; 6]; 6])> {
    if src.len() < 6 {
        return None;
    }
    let (ms, _) = centroids(src, dst);
    let inv_l = 1.0 / length.max(1e-300);
    let mut ne = NormalEquations::<6>::new();
    for ((s, d), n) in src.iter().zip(dst).zip(normals) {
        let sc = sub(*s, ms); // rotate about the centroid: better conditioned
        let c = cross(sc, *n);
        let row = [c[0] * inv_l, c[1] * inv_l, c[2] * inv_l, n[0], n[1], n[2]];
        ne.add(&row, dot(sub(*d, *s), *n));
    }
    let mut full = ne.ata;
    for i in 0..6 {
        for j in 0..i {
            full[i][j] = full[j][i];
        }
    }
    // A tiny ridge: motions the data do not determine (a plane's in-plane
    // slide and spin) stay at zero instead of failing the solve; the caller
    // reads them off `full`'s flat directions.
    let ridge = 1e-10 * (0..6).map(|i| ne.ata[i][i]).fold(0.0, f64::max);
    if !(ridge > 0.0) {
        return None;
    }
    for i in 0..6 {
        ne.ata[i][i] += ridge;
    }
    let x = ne.solve(1e-14)?;
    let omega = [x[0] * inv_l, x[1] * inv_l, x[2] * inv_l];
    let angle = norm(omega);
    let rot = if angle > 0.0 { Rigid::rotation(omega, angle) } else { Rigid::IDENTITY };
    // p ↦ R (p − ms) + ms + t
    let t = add(sub(ms, rot.rotate(ms)), [x[3], x[4], x[5]]);
    Some((Rigid { r: rot.r, t }, full))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn random_points(n: usize, seed: u64) -> Vec<V3> {
        let mut rng = crate::geom::mesh::generate::SplitMix(seed);
        (0..n).map(|_| [10.0 * rng.symmetric(), 5.0 * rng.symmetric(), 2.0 * rng.symmetric()]).collect()
    }

    #[test]
    fn svd_and_quaternion_recover_a_known_motion() {
        let src = random_points(50, 1);
        let mut truth = Rigid::rotation([1.0, 2.0, 3.0], 2.5);
        truth.t = [100.0, -20.0, 3.0];
        let dst: Vec<V3> = src.iter().map(|p| truth.apply(*p)).collect();
        for est in [fit_rigid_svd(&src, &dst).unwrap(), fit_rigid_quaternion(&src, &dst).unwrap()] {
            for i in 0..3 {
                for j in 0..3 {
                    assert!((est.r[i][j] - truth.r[i][j]).abs() < 1e-10, "{est:?}");
                }
                assert!((est.t[i] - truth.t[i]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn reflection_is_never_returned_and_collinear_points_are_refused() {
        // A planar set mirrored: the best orthogonal map is a reflection; the
        // fix must return a rotation (det +1).
        let src: Vec<V3> = random_points(30, 2).into_iter().map(|p| [p[0], p[1], 0.0]).collect();
        let dst: Vec<V3> = src.iter().map(|p| [p[0], -p[1], 0.0]).collect();
        let r = fit_rigid_svd(&src, &dst).unwrap();
        let m = Matrix3::from_fn(|i, j| r.r[i][j]);
        assert!((m.determinant() - 1.0).abs() < 1e-9);
        let line: Vec<V3> = (0..10).map(|i| [i as f64, 2.0 * i as f64, 0.0]).collect();
        assert!(fit_rigid_svd(&line, &line).is_none());
        assert!(fit_rigid_quaternion(&line, &line).is_none());
        assert!(fit_rigid_svd(&line[..2], &line[..2]).is_none());
    }

    #[test]
    fn rigid_composition_and_inverse() {
        let mut a = Rigid::rotation([0.0, 0.0, 1.0], 0.3);
        a.t = [1.0, 2.0, 3.0];
        let id = a.inverse().after(&a);
        let p = [4.0, -5.0, 6.0];
        let q = id.apply(p);
        assert!((0..3).all(|i| (q[i] - p[i]).abs() < 1e-12));
    }
}
