//! Small dense least squares by normal equations and Cholesky, on stack
//! arrays (N ≤ 8): the per-vertex fits run a million times, so no heap and
//! no generic matrix machinery in the hot loop.

/// Accumulated normal equations AᵀA x = Aᵀb (upper triangle of AᵀA kept).
#[derive(Clone, Copy)]
pub(crate) struct NormalEquations<const N: usize> {
    pub ata: [[f64; N]; N],
    pub atb: [f64; N],
}

impl<const N: usize> NormalEquations<N> {
    pub fn new() -> Self {
        NormalEquations { ata: [[0.0; N]; N], atb: [0.0; N] }
    }

    /// Adds one observation `row · x = b`.
    #[inline(always)]
    pub fn add(&mut self, row: &[f64; N], b: f64) {
        for i in 0..N {
            let ri = row[i];
            self.atb[i] += ri * b;
            for j in i..N {
                self.ata[i][j] += ri * row[j];
            }
        }
    }

    /// The least-squares solution, or None when a column is (nearly) in the
    /// span of the previous ones: its Cholesky pivot falls below `rel` times
    /// its diagonal. The test is invariant to column scaling, so callers need
    /// not equilibrate.
    pub fn solve(&self, rel: f64) -> Option<[f64; N]> {
        let mut l = [[0.0; N]; N];
        for j in 0..N {
            let mut d = self.ata[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if !(d > rel * self.ata[j][j]) || !(d > 0.0) {
                return None;
            }
            let dj = d.sqrt();
            l[j][j] = dj;
            let inv = 1.0 / dj;
            for i in j + 1..N {
                let mut s = self.ata[j][i];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s * inv;
            }
        }
        let mut y = [0.0; N];
        for i in 0..N {
            let mut s = self.atb[i];
            for k in 0..i {
                s -= l[i][k] * y[k];
            }
            y[i] = s / l[i][i];
        }
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            let mut s = y[i];
            for k in i + 1..N {
                s -= l[k][i] * x[k];
            }
            x[i] = s / l[i][i];
        }
        Some(x)
    }
}

/// A Cholesky factor L (lower, row-major) of an N×N normal matrix.
#[derive(Clone, Copy)]
pub(crate) struct Cholesky<const N: usize> {
    pub l: [[f64; N]; N],
}

impl<const N: usize> Cholesky<N> {
    /// Factors the upper triangle `a`; None under the pivot test of
    /// [`NormalEquations::solve`].
    pub fn factor(a: &[[f64; N]; N], rel: f64) -> Option<Self> {
        let mut l = [[0.0; N]; N];
        for j in 0..N {
            let mut d = a[j][j];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if !(d > rel * a[j][j]) || !(d > 0.0) {
                return None;
            }
            let dj = d.sqrt();
            l[j][j] = dj;
            let inv = 1.0 / dj;
            for i in j + 1..N {
                let mut s = a[j][i];
                for k in 0..j {
                    s -= l[i][k] * l[j][k];
                }
                l[i][j] = s * inv;
            }
        }
        Some(Cholesky { l })
    }

    /// y with L y = b.
    #[inline]
    pub fn forward(&self, b: &[f64; N]) -> [f64; N] {
        let mut y = [0.0; N];
        for i in 0..N {
            let mut s = b[i];
            for k in 0..i {
                s -= self.l[i][k] * y[k];
            }
            y[i] = s / self.l[i][i];
        }
        y
    }

    /// x with Lᵀ x = y.
    #[inline]
    pub fn backward(&self, y: &[f64; N]) -> [f64; N] {
        let mut x = [0.0; N];
        for i in (0..N).rev() {
            let mut s = y[i];
            for k in i + 1..N {
                s -= self.l[k][i] * x[k];
            }
            x[i] = s / self.l[i][i];
        }
        x
    }
}

/// Solves the bordered normal equations [[A, B], [Bᵀ, C]] x = [a; c] given
/// the factor of A (N×N), B (N×M, as M columns), C (M×M, upper triangle):
/// the first N columns of the full factor are A's, so only the border is
/// factored (about a fifth of the work of a fresh 8×8 factorisation for
/// N = 5, M = 3). None under the same pivot test, applied to C's diagonal.
pub(crate) fn solve_bordered<const N: usize, const M: usize>(fa: &Cholesky<N>, b: &[[f64; N]; M], c: &[[f64; M]; M], rhs_a: &[f64; N], rhs_c: &[f64; M], rel: f64) -> Option<([f64; N], [f64; M])> {
    // L21 rows: L11 l_j = b_j.
    let mut l21 = [[0.0; N]; M];
    for j in 0..M {
        l21[j] = fa.forward(&b[j]);
    }
    // Schur complement S = C − L21 L21ᵀ, then its factor.
    let mut sch = [[0.0; M]; M];
    for i in 0..M {
        for j in i..M {
            let mut v = c[i][j];
            for k in 0..N {
                v -= l21[i][k] * l21[j][k];
            }
            sch[i][j] = v;
        }
    }
    // Pivot test relative to C's own diagonal (as in the full factorisation).
    let mut l22 = [[0.0; M]; M];
    for j in 0..M {
        let mut d = sch[j][j];
        for k in 0..j {
            d -= l22[j][k] * l22[j][k];
        }
        if !(d > rel * c[j][j]) || !(d > 0.0) {
            return None;
        }
        let dj = d.sqrt();
        l22[j][j] = dj;
        for i in j + 1..M {
            let mut v = sch[j][i];
            for k in 0..j {
                v -= l22[i][k] * l22[j][k];
            }
            l22[i][j] = v / dj;
        }
    }
    // Forward: y1 = L11⁻¹ a; y2 = L22⁻¹ (c − L21 y1).
    let y1 = fa.forward(rhs_a);
    let mut y2 = [0.0; M];
    for i in 0..M {
        let mut v = rhs_c[i];
        for k in 0..N {
            v -= l21[i][k] * y1[k];
        }
        for k in 0..i {
            v -= l22[i][k] * y2[k];
        }
        y2[i] = v / l22[i][i];
    }
    // Backward: L22ᵀ x2 = y2; L11ᵀ x1 = y1 − L21ᵀ x2.
    let mut x2 = [0.0; M];
    for i in (0..M).rev() {
        let mut v = y2[i];
        for k in i + 1..M {
            v -= l22[k][i] * x2[k];
        }
        x2[i] = v / l22[i][i];
    }
    let mut z = y1;
    for k in 0..N {
        for j in 0..M {
            z[k] -= l21[j][k] * x2[j];
        }
    }
    Some((fa.backward(&z), x2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bordered_solve_matches_the_full_solve() {
        let mut ne = NormalEquations::<5>::new();
        let mut full = NormalEquations::<8>::new();
        let mut b = [[0.0; 5]; 3];
        let mut c = [[0.0; 3]; 3];
        let mut rc = [0.0; 3];
        for i in 0..20 {
            let (x, y) = ((i as f64 * 0.37).sin(), (i as f64 * 0.91).cos());
            let m = [x * x, x * y, y * y, x, y];
            let r = [x * x * x, x * x * y + 0.3, y * y * y];
            let z = 0.3 * x - 0.2 * y + x * x * y;
            ne.add(&m, z);
            let row = [m[0], m[1], m[2], m[3], m[4], r[0], r[1], r[2]];
            full.add(&row, z);
            for j in 0..3 {
                for k in 0..5 {
                    b[j][k] += m[k] * r[j];
                }
                for k in j..3 {
                    c[j][k] += r[j] * r[k];
                }
                rc[j] += r[j] * z;
            }
        }
        let fa = Cholesky::factor(&ne.ata, 1e-14).unwrap();
        let (x1, x2) = solve_bordered(&fa, &b, &c, &ne.atb, &rc, 1e-14).unwrap();
        let x = full.solve(1e-14).unwrap();
        for k in 0..5 {
            assert!((x1[k] - x[k]).abs() < 1e-9, "{k}: {} vs {}", x1[k], x[k]);
        }
        for k in 0..3 {
            assert!((x2[k] - x[5 + k]).abs() < 1e-9);
        }
    }

    #[test]
    fn solves_an_exact_system_and_refuses_a_collinear_one() {
        // y = 1 + 2x − 3x², sampled exactly.
        let mut ne = NormalEquations::<3>::new();
        for i in 0..7 {
            let x = i as f64 * 0.5 - 1.0;
            ne.add(&[1.0, x, x * x], 1.0 + 2.0 * x - 3.0 * x * x);
        }
        let s = ne.solve(1e-12).unwrap();
        assert!((s[0] - 1.0).abs() < 1e-12 && (s[1] - 2.0).abs() < 1e-12 && (s[2] + 3.0).abs() < 1e-12);
        let mut bad = NormalEquations::<2>::new();
        for i in 0..5 {
            let x = i as f64;
            bad.add(&[x, 2.0 * x], x);
        }
        assert!(bad.solve(1e-12).is_none());
    }
}
