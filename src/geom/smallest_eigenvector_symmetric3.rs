//! The unit eigenvector of a symmetric 3 × 3 matrix's smallest eigenvalue,
//! in closed form: a k-NN normal is the covariance matrix's smallest
//! eigenvector, and an iterative solver (nalgebra's `SymmetricEigen`:
//! tridiagonalisation and QR sweeps) spent about a tenth of every point's
//! local shape on it. Knows nothing about points.
//!
//! The eigenvalue comes from the trigonometric solution of the
//! characteristic cubic (Smith 1961); the vector is the longest cross
//! product of two rows of A − λI, which are orthogonal to it. The smallest
//! eigenvalue is the well-conditioned root where a normal matters: when
//! the two larger ones are near-equal (a round patch of a plane) the cubic's
//! angle is near π/3 and the smallest root's cosine is flat there, so the
//! loss of precision in that angle does not reach it.

use super::vec3::*;

/// The unit eigenvector (sign arbitrary) of the smallest eigenvalue of the
/// symmetric `a` (only its upper triangle is read), and that eigenvalue.
/// `a` must be finite. Where the smallest eigenvalue is repeated the
/// eigenvector is any unit vector of its eigenspace (for a multiple of the
/// identity, the z axis), and the eigenvalue is good to about √ε of the
/// spread only (the cubic's angle is near 0 there).
pub fn smallest_eigenvector_symmetric3(a: &[[f64; 3]; 3]) -> (V3, f64) {
    let (a00, a01, a02, a11, a12, a22) = (a[0][0], a[0][1], a[0][2], a[1][1], a[1][2], a[2][2]);
    let off = a01 * a01 + a02 * a02 + a12 * a12;
    let q = (a00 + a11 + a22) / 3.0;
    let (b00, b11, b22) = (a00 - q, a11 - q, a22 - q);
    let p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * off;
    if !(p2 > 0.0) {
        return ([0.0, 0.0, 1.0], q);
    }
    let p = (p2 / 6.0).sqrt();
    // det((A − qI) / p) / 2, in [−1, 1] up to rounding.
    let det = b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02);
    let r = (det / (2.0 * p * p * p)).clamp(-1.0, 1.0);
    let phi = r.acos() / 3.0;
    let lambda = q + 2.0 * p * (phi + 2.0 * std::f64::consts::FRAC_PI_3).cos();
    let r0 = [a00 - lambda, a01, a02];
    let r1 = [a01, a11 - lambda, a12];
    let r2 = [a02, a12, a22 - lambda];
    let (c01, c02, c12) = (cross(r0, r1), cross(r0, r2), cross(r1, r2));
    let (n01, n02, n12) = (dot(c01, c01), dot(c02, c02), dot(c12, c12));
    let (best, len2) = if n01 >= n02 && n01 >= n12 {
        (c01, n01)
    } else if n02 >= n12 {
        (c02, n02)
    } else {
        (c12, n12)
    };
    if len2 > 0.0 {
        return (scale(best, 1.0 / len2.sqrt()), lambda);
    }
    // A − λI has rank 1 or less (the smallest eigenvalue repeated): any
    // vector orthogonal to its largest row is an eigenvector.
    let row = [r0, r1, r2].into_iter().max_by(|u, v| dot(*u, *u).total_cmp(&dot(*v, *v))).unwrap_or(r0);
    if dot(row, row) > 0.0 {
        let helper = if row[0].abs() < 0.9 * norm(row) { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        return (normalize(cross(row, helper)), lambda);
    }
    ([0.0, 0.0, 1.0], lambda)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix3, SymmetricEigen};

    /// R · diag(l) · Rᵀ for the rotation by `angle` about `axis`.
    fn rotated_diagonal(l: [f64; 3], axis: V3, angle: f64) -> ([[f64; 3]; 3], [[f64; 3]; 3]) {
        let u = normalize(axis);
        let (c, s) = (angle.cos(), angle.sin());
        let k = 1.0 - c;
        let r =
            [[c + u[0] * u[0] * k, u[0] * u[1] * k - u[2] * s, u[0] * u[2] * k + u[1] * s], [u[1] * u[0] * k + u[2] * s, c + u[1] * u[1] * k, u[1] * u[2] * k - u[0] * s], [u[2] * u[0] * k - u[1] * s, u[2] * u[1] * k + u[0] * s, c + u[2] * u[2] * k]];
        let mut a = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                a[i][j] = (0..3).map(|m| r[i][m] * l[m] * r[j][m]).sum();
            }
        }
        (a, r)
    }

    /// `check(eigenvalues, axis, angle)`: the result is column m of the
    /// rotation (m the smallest eigenvalue's index) up to sign, and the
    /// eigenvalue is that value, both to `tol`.
    fn check(l: [f64; 3], axis: V3, angle: f64, tol: f64) {
        let (a, r) = rotated_diagonal(l, axis, angle);
        let (v, lambda) = smallest_eigenvector_symmetric3(&a);
        let m = (0..3).min_by(|&i, &j| l[i].total_cmp(&l[j])).unwrap();
        let want = [r[0][m], r[1][m], r[2][m]];
        assert!((norm(v) - 1.0).abs() < 1e-12, "{l:?}: |v| = {}", norm(v));
        assert!(1.0 - dot(v, want).abs() < tol, "{l:?}: {v:?} against {want:?}");
        assert!((lambda - l[m]).abs() < tol * l.iter().fold(1.0f64, |a, b| a.max(b.abs())), "{l:?}: λ {lambda} against {}", l[m]);
    }

    #[test]
    fn smallest_eigenvector_symmetric3_of_rotated_diagonals() {
        let axis = [0.3, -0.5, 0.7];
        // Distinct; a plane patch (two large equal, one zero); a noisy
        // plane; a line-like spread (the two small ones close but distinct);
        // negative and mixed eigenvalues; the already diagonal case.
        check([3.0, 2.0, 1.0], axis, 0.9, 1e-12);
        check([1.0, 1.0, 0.0], axis, 0.4, 1e-12);
        check([0.8, 0.8, 1e-6], axis, 1.3, 1e-12);
        check([0.05, 0.8, 1e-5], [1.0, 2.0, 3.0], 2.1, 1e-10);
        check([5.0, 1e-3, 2e-3], axis, 0.2, 1e-9);
        check([-1.0, 2.0, 0.5], axis, 0.7, 1e-12);
        check([4.0, 9.0, 1.0], [0.0, 0.0, 1.0], 0.0, 1e-12);
        // Scale: a spread of 1e-4 mm (micro scale) and of 1e3 mm.
        check([1e-8, 2e-8, 3e-10], axis, 0.5, 1e-10);
        check([1e6, 3e5, 2e2], axis, 0.5, 1e-10);
    }

    #[test]
    fn smallest_eigenvector_symmetric3_of_degenerate_matrices() {
        // The identity and zero: any unit vector; the z axis by contract.
        assert_eq!(smallest_eigenvector_symmetric3(&[[2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.0, 2.0]]), ([0.0, 0.0, 1.0], 2.0));
        assert_eq!(smallest_eigenvector_symmetric3(&[[0.0; 3]; 3]).0, [0.0, 0.0, 1.0]);
        // A repeated smallest eigenvalue (a line's covariance): a unit
        // vector orthogonal to the line.
        let (a, r) = rotated_diagonal([2.0, 0.0, 0.0], [0.3, -0.5, 0.7], 0.8);
        let (v, lambda) = smallest_eigenvector_symmetric3(&a);
        assert!((norm(v) - 1.0).abs() < 1e-12 && dot(v, [r[0][0], r[1][0], r[2][0]]).abs() < 1e-9, "{v:?}");
        // (A repeated root is found to about √ε of the spread only.)
        assert!(lambda.abs() < 1e-7, "{lambda}");
    }

    /// Against nalgebra's iterative solver on random covariance matrices of
    /// point spreads (what `point_shape` gives it).
    #[test]
    fn smallest_eigenvector_symmetric3_agrees_with_nalgebra() {
        let mut rng = crate::geom::mesh::generate::SplitMix(3);
        for _ in 0..2000 {
            let mut a = [[0.0; 3]; 3];
            for _ in 0..17 {
                let d = [rng.symmetric(), rng.symmetric(), 0.05 * rng.symmetric()];
                for i in 0..3 {
                    for j in 0..3 {
                        a[i][j] += d[i] * d[j];
                    }
                }
            }
            let (v, _) = smallest_eigenvector_symmetric3(&a);
            let eig: SymmetricEigen<f64, nalgebra::U3> = SymmetricEigen::new(Matrix3::from_fn(|i, j| a[i][j]));
            let m = (0..3).min_by(|&i, &j| eig.eigenvalues[i].total_cmp(&eig.eigenvalues[j])).unwrap();
            let w = [eig.eigenvectors[(0, m)], eig.eigenvectors[(1, m)], eig.eigenvectors[(2, m)]];
            assert!(1.0 - dot(v, w).abs() < 1e-12, "{a:?}: {v:?} against {w:?}");
        }
    }
}
