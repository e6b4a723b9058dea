//! Sharp-edge and high-curvature vertices by curvedness (thesis eq. 5-5,
//! 5-6): `c_i − c_min > δ · (c_max + c_min) / 2`, optionally on curvedness
//! normalised to [0, 1]. Edge vertices are classed convex or concave by the
//! sign of their mean curvature (the thesis classes them "according to their
//! vicinities"; the sign of κ1 + κ2 is that, measured at the vertex).

use crate::geom::curvature::shape_index::curvedness;

/// Per-vertex: `Some(convex)` for an edge / high-curvature vertex, `None`
/// otherwise. Non-finite curvatures are edge vertices too (they cannot
/// name a surface type; the caller counts them), classed concave.
///
/// `k1`, `k2`: #V principal curvatures (κ1 ≥ κ2, positive bending away from
/// the outward normal), 1/length. `delta`: δ of eq. 5-6. With `normalised`,
/// curvedness is first mapped to [0, 1] by (c − c_min)/(c_max − c_min), so
/// the criterion reads c' > δ/2 and δ is unit-free.
pub fn edges_curvedness(k1: &[f64], k2: &[f64], delta: f64, normalised: bool) -> Vec<Option<bool>> {
    let c: Vec<f64> = k1.iter().zip(k2).map(|(&a, &b)| curvedness(a, b)).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &x in c.iter().filter(|x| x.is_finite()) {
        lo = lo.min(x);
        hi = hi.max(x);
    }
    let threshold = if !lo.is_finite() {
        f64::INFINITY
    } else if normalised {
        // c' − 0 > δ (1 + 0)/2, back in curvedness units.
        delta * 0.5 * (hi - lo)
    } else {
        delta * 0.5 * (hi + lo)
    };
    c.iter()
        .zip(k1.iter().zip(k2))
        .map(|(&ci, (&a, &b))| {
            if !ci.is_finite() {
                Some(false)
            } else if ci - lo > threshold {
                Some(a + b >= 0.0)
            } else {
                None
            }
        })
        .collect()
}
