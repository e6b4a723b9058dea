//! The standard uncertainty of a registered pose, from its final
//! point-to-plane pairs (a least-squares covariance, as GUM's type A
//! evaluation does it).
//!
//! At the fixed point the pose minimises Σ rᵢ², rᵢ = (dᵢ − sᵢ) · nᵢ, over a
//! small motion (ω, t) about the paired scene points' centroid c. Each pair's
//! row is Jᵢ = [(sᵢ − c) × nᵢ, nᵢ]; with H = Σ Jᵢ Jᵢᵀ and
//! σ² = Σ rᵢ² / (N − 6), the covariance of (ω, t) is σ² H⁻¹.
//!
//! It assumes independent residuals of one variance and excludes bias.
//! Where that holds it is calibrated (a noisy cube: the errors' spread over
//! the report 0.95 for translation, 0.98 for rotation). On partial scans
//! the pairs that pin the weakest motion are few and change with the noise,
//! which the linearisation does not see: for the pump-cover views the
//! rotation came within 30 % of re-noised trials' spread and the
//! translation 1.6–3.4× under it, so read the translation as a lower bound
//! (docs/registration-log.md, *The pose's uncertainty*). Knows nothing of how the pairs were found.

use nalgebra::{Matrix3, Matrix6, SymmetricEigen};

use super::rigid::fit_point_to_plane;
use crate::geom::vec3::*;

/// The covariance of a pose's small motion (ω in radians, t in input
/// units) about `about`, the paired scene points' centroid in the model
/// frame, with what it was estimated from.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PoseCovariance {
    /// 6×6, row-major, over (ω_x, ω_y, ω_z, t_x, t_y, t_z).
    pub covariance: [[f64; 6]; 6],
    /// Where the translation is measured (model frame).
    pub about: V3,
    /// RMS point-to-plane residual, over N − 6 degrees of freedom.
    pub sigma: f64,
    pub pairs: usize,
}

/// `pose_covariance` refuses a pose whose normal matrix has an eigenvalue
/// below this share of the largest (an undetermined motion: its variance
/// would be a rounding artefact, not a figure).
const SINGULAR: f64 = 1e-12;

/// From the final pairs: moved scene points `src`, their model points `dst`
/// and the model's unit normals there (`#pairs` each, model frame). None with
/// fewer than 7 pairs or an undetermined motion.
pub fn pose_covariance(src: &[V3], dst: &[V3], normals: &[V3]) -> Option<PoseCovariance> {
    let n = src.len();
    if n < 7 || dst.len() != n || normals.len() != n {
        return None;
    }
    let about = scale(src.iter().fold([0.0; 3], |a, s| add(a, *s)), 1.0 / n as f64);
    // H is the point-to-plane step's own normal matrix (about the same
    // centroid), its rotation rows scaled by the spread about it so both
    // blocks are of one size before it is inverted.
    let spread = (src.iter().map(|s| dot(sub(*s, about), sub(*s, about))).sum::<f64>() / n as f64).sqrt().max(1e-300);
    let (_, full) = fit_point_to_plane(src, dst, normals, spread)?;
    let h = Matrix6::from_fn(|i, j| full[i][j]);
    let rr: f64 = src.iter().zip(dst).zip(normals).map(|((s, d), nn)| dot(sub(*d, *s), *nn).powi(2)).sum();
    let sigma2 = rr / (n - 6) as f64;
    let eig = SymmetricEigen::new(h);
    let top = eig.eigenvalues.iter().copied().fold(0.0, f64::max);
    if !(top > 0.0) || eig.eigenvalues.iter().any(|&e| !(e > SINGULAR * top)) {
        return None;
    }
    let inv = eig.eigenvectors * Matrix6::from_diagonal(&eig.eigenvalues.map(|e| 1.0 / e)) * eig.eigenvectors.transpose();
    let mut covariance = [[0.0; 6]; 6];
    for i in 0..6 {
        for j in 0..6 {
            let unscale = if i < 3 { 1.0 / spread } else { 1.0 } * if j < 3 { 1.0 / spread } else { 1.0 };
            covariance[i][j] = sigma2 * inv[(i, j)] * unscale;
        }
    }
    Some(PoseCovariance { covariance, about, sigma: sigma2.sqrt(), pairs: n })
}

impl PoseCovariance {
    /// The largest standard deviation of a 3×3 block and its direction.
    fn worst(&self, offset: usize) -> (f64, V3) {
        let m = Matrix3::from_fn(|i, j| self.covariance[offset + i][offset + j]);
        let eig = SymmetricEigen::new(m);
        let k = (0..3).max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b])).unwrap_or(0);
        let v = eig.eigenvectors.column(k);
        // A direction's sign is arbitrary: the first nonzero component positive.
        let mut d = [v[0], v[1], v[2]];
        if d.iter().find(|c| c.abs() > 1e-12).is_some_and(|c| *c < 0.0) {
            d = scale(d, -1.0);
        }
        (eig.eigenvalues[k].max(0.0).sqrt(), d)
    }

    /// Largest standard deviation of the rotation (degrees) and its axis.
    pub fn rotation_std_deg(&self) -> (f64, V3) {
        let (s, axis) = self.worst(0);
        (s.to_degrees(), axis)
    }

    /// Largest standard deviation of the translation at `about` (input
    /// units) and its direction.
    pub fn translation_std(&self) -> (f64, V3) {
        self.worst(3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The six faces of the cube [−1, 1]³ on an m × m cell-centred grid
    /// each, residuals ±e alternating: by symmetry the centroid is the
    /// origin and H is diagonal, with n/3 for each translation (two faces
    /// pin it) and 4 (n/6) E[v²] for each rotation (four faces turn with
    /// it, E[v²] = (m² − 1)/(3m²) over the grid), so the covariance is
    /// known in closed form.
    #[test]
    fn pose_covariance_on_a_cube() {
        let (mut src, mut dst, mut normals) = (Vec::new(), Vec::new(), Vec::new());
        let (e, m) = (0.01, 20usize);
        for axis in 0..3 {
            for side in [-1.0, 1.0] {
                for i in 0..m {
                    for j in 0..m {
                        let (u, v) = ((2 * i + 1) as f64 / m as f64 - 1.0, (2 * j + 1) as f64 / m as f64 - 1.0);
                        let mut p = [0.0; 3];
                        let mut nn = [0.0; 3];
                        p[axis] = side;
                        p[(axis + 1) % 3] = u;
                        p[(axis + 2) % 3] = v;
                        nn[axis] = side;
                        let sign = if (i + j) % 2 == 0 { 1.0 } else { -1.0 };
                        src.push(p);
                        dst.push(add(p, scale(nn, sign * e)));
                        normals.push(nn);
                    }
                }
            }
        }
        let c = pose_covariance(&src, &dst, &normals).expect("a cube pins every motion");
        let n = src.len();
        let sigma2 = n as f64 * e * e / (n - 6) as f64;
        assert!((c.sigma - sigma2.sqrt()).abs() < 1e-15, "{}", c.sigma);
        assert_eq!(c.pairs, n);
        assert!(norm(c.about) < 1e-12, "{:?}", c.about);
        let ev2 = (m * m - 1) as f64 / (3 * m * m) as f64;
        let (var_w, var_t) = (sigma2 / (4.0 * (n / 6) as f64 * ev2), sigma2 / (n / 3) as f64);
        for i in 0..6 {
            for j in 0..6 {
                let expected = if i != j {
                    0.0
                } else if i < 3 {
                    var_w
                } else {
                    var_t
                };
                assert!((c.covariance[i][j] - expected).abs() < 1e-9 * var_t, "({i}, {j}): {} against {expected}", c.covariance[i][j]);
            }
        }
        let (rs, _) = c.rotation_std_deg();
        let (ts, _) = c.translation_std();
        assert!((rs - var_w.sqrt().to_degrees()).abs() < 1e-6 * rs && (ts - var_t.sqrt()).abs() < 1e-6 * ts, "{rs}° {ts}");
        // One face alone leaves three motions free: refused.
        let k = m * m;
        assert_eq!(pose_covariance(&src[..k], &dst[..k], &normals[..k]), None);
    }
}
