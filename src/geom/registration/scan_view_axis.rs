//! The axis a single-view scan was seen along, up to its sign: what lets a
//! scan's k-NN normals (lines) become directions when the sensor's side is
//! not recorded. Knows only a prepared point set and its local shape.
//!
//! Every surface one range view sees faces its sensor, so the normals of a
//! view lie on one side of a plane: some unit u has n·u > 0 for every
//! outward normal n. The u maximising Σ |n·u| is found by fixed-point
//! iteration (u ← the mean of the normals flipped onto u's side), started
//! from the dominant axis of Σ n nᵀ. Measured on the three simulated
//! pump-cover views (Open3D normals, a scratch script): u is 24–30° from the
//! laser, and sign(n·u) equals the sign towards the true sensor for 100 % of
//! the points (the dominant axis alone: 99.98–100 %). Whole parts have their
//! normals all round (mean |n·u| 0.53–0.68 on the three CAD parts' samples,
//! against 0.89–0.99 on the views), which is what the gate below tells apart.

use nalgebra::{Matrix3, SymmetricEigen};

use super::Prepared;
use crate::geom::vec3::*;

/// Mean |n·u| at or above which the normals are taken for one view's.
/// Strict on purpose: below it nothing changes (the sides stay unknown),
/// above it a whole part taken for a view would have half its normals
/// turned the wrong way. A view of a strongly curved part can fall below
/// it (a sphere seen up to 60° incidence: about 0.75).
pub const SINGLE_VIEW: f64 = 0.8;

/// Normals read (evenly strided).
const SAMPLE: usize = 2000;

/// (u, mean |n·u|) for the scene's normals, u a unit vector with its sign
/// arbitrary; None when the mean is below [`SINGLE_VIEW`] (not one view:
/// normals all round, or a merged cloud) or there are no usable normals.
pub fn scan_view_axis(scene: &Prepared) -> Option<(V3, f64)> {
    let step = (scene.points.len() / SAMPLE).max(1);
    let normals: Vec<V3> = scene.input_strided(step).map(|i| scene.shape_at(i).normal).filter(|n| n.iter().all(|c| c.is_finite()) && norm(*n) > 0.5).collect();
    if normals.is_empty() {
        return None;
    }
    let mut m = Matrix3::<f64>::zeros();
    for n in &normals {
        for i in 0..3 {
            for j in 0..3 {
                m[(i, j)] += n[i] * n[j];
            }
        }
    }
    let eig = SymmetricEigen::new(m);
    let top = (0..3).max_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
    let mut u = [eig.eigenvectors[(0, top)], eig.eigenvectors[(1, top)], eig.eigenvectors[(2, top)]];
    for _ in 0..20 {
        let sum = normals.iter().fold([0.0; 3], |a, n| add(a, if dot(*n, u) < 0.0 { scale(*n, -1.0) } else { *n }));
        let next = normalize(sum);
        if !next.iter().all(|c| c.is_finite()) {
            return None;
        }
        let settled = dot(next, u) > 1.0 - 1e-12;
        u = next;
        if settled {
            break;
        }
    }
    let mean = normals.iter().map(|n| dot(*n, u).abs()).sum::<f64>() / normals.len() as f64;
    (mean >= SINGLE_VIEW).then_some((u, mean))
}
