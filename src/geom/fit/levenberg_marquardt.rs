//! A small Levenberg–Marquardt solver for geometric (orthogonal-distance)
//! fits: residuals and Jacobian from the caller, normal equations solved by
//! Cholesky with Marquardt's diagonal scaling. Over-parametrised models
//! (an axis as a 3-vector) are fine: the damping fixes the gauge, and the
//! caller's `normalise` puts the parameters back on their manifold.

use nalgebra::{DMatrix, DVector};

/// Residual r_i(x): the signed orthogonal distance of point i. The
/// Jacobian is taken by forward differences (the models are a few lines of
/// closed-form distance; 2 × #params evaluations per row cost less than a
/// hand-derived Jacobian costs to keep right).
pub trait Model {
    fn n_params(&self) -> usize;
    fn n_residuals(&self) -> usize;
    fn residual(&self, x: &[f64], i: usize) -> f64;
    /// Back onto the model's manifold (unit axes, …) after a step.
    fn normalise(&self, _x: &mut [f64]) {}
    fn residuals(&self, x: &[f64], r: &mut [f64]) {
        for (i, v) in r.iter_mut().enumerate() {
            *v = self.residual(x, i);
        }
    }
    fn jacobian_row(&self, x: &[f64], i: usize, row: &mut [f64]) {
        // Forward differences: #params + 1 evaluations a row instead of
        // 2 × #params. The Jacobian only steers the steps; the residuals
        // that decide convergence are exact, so the optimum is the same.
        let mut y = x.to_vec();
        let r0 = self.residual(x, i);
        for j in 0..x.len() {
            let h = 1e-7 * x[j].abs().max(1.0);
            y[j] = x[j] + h;
            row[j] = (self.residual(&y, i) - r0) / h;
            y[j] = x[j];
        }
    }
}

/// Minimises Σ r² from `x`, at most `max_iterations`; returns (x, rms).
pub fn levenberg_marquardt(model: &dyn Model, mut x: Vec<f64>, max_iterations: usize) -> (Vec<f64>, f64) {
    let (m, n) = (model.n_residuals(), model.n_params());
    let mut r = vec![0.0; m];
    let mut row = vec![0.0; n];
    model.residuals(&x, &mut r);
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    for _ in 0..max_iterations {
        let mut jtj = DMatrix::<f64>::zeros(n, n);
        let mut jtr = DVector::<f64>::zeros(n);
        for i in 0..m {
            model.jacobian_row(&x, i, &mut row);
            for a in 0..n {
                jtr[a] += row[a] * r[i];
                for b in a..n {
                    jtj[(a, b)] += row[a] * row[b];
                }
            }
        }
        for a in 0..n {
            for b in 0..a {
                jtj[(a, b)] = jtj[(b, a)];
            }
        }
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for k in 0..n {
                a[(k, k)] += lambda * (jtj[(k, k)].max(1e-12));
            }
            let Some(ch) = a.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let step = ch.solve(&(-&jtr));
            let mut trial: Vec<f64> = x.iter().zip(step.iter()).map(|(a, b)| a + b).collect();
            model.normalise(&mut trial);
            let mut rt = vec![0.0; m];
            model.residuals(&trial, &mut rt);
            let c: f64 = rt.iter().map(|v| v * v).sum();
            if c.is_finite() && c <= cost {
                let gain = cost - c;
                x = trial;
                r = rt;
                cost = c;
                lambda = (lambda / 3.0).max(1e-12);
                improved = true;
                if gain <= 1e-8 * cost.max(1e-300) {
                    return (x, (cost / m as f64).sqrt());
                }
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    (x, (cost / m.max(1) as f64).sqrt())
}
