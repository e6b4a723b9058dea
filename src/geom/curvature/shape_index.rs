//! Shape index (thesis eq. 3-35), curvedness (eq. 3-36) and the ten surface
//! types of table 3-1 / eq. 5-4.

/// s = −(2/π) atan((κ1 + κ2)/(κ1 − κ2)) ∈ [−1, 1]; umbilics give ±1.
///
/// With the sign convention "positive bends away from the outward normal",
/// a convex cap has κ1, κ2 > 0; Koenderink's formula as printed in the
/// thesis then gives s = −1 for a cap. The thesis' table 3-1 calls s near −1
/// a *cup*, so it measures curvature with the opposite sign; we negate
/// (s = +1 for a convex cap) to keep table 3-1's labels right.
pub fn shape_index(k1: f64, k2: f64) -> f64 {
    let (k1, k2) = (-k2, -k1); // thesis convention, keeping κ1 ≥ κ2
    if (k1 - k2).abs() < 1e-300 {
        return if k1 > 0.0 {
            -1.0
        } else if k1 < 0.0 {
            1.0
        } else {
            0.0
        };
    }
    -(2.0 / std::f64::consts::PI) * ((k1 + k2) / (k1 - k2)).atan()
}

/// c = √((κ1² + κ2²)/2), in 1/length.
pub fn curvedness(k1: f64, k2: f64) -> f64 {
    ((k1 * k1 + k2 * k2) / 2.0).sqrt()
}

/// Table 3-1's type label: −4 spherical cup … 4 spherical cap, 5 plane
/// (curvedness below `plane_curvedness`).
pub fn surface_type(k1: f64, k2: f64, plane_curvedness: f64) -> i32 {
    if !(k1.is_finite() && k2.is_finite()) {
        return i32::MIN;
    }
    if curvedness(k1, k2) < plane_curvedness {
        return 5;
    }
    let s = shape_index(k1, k2);
    // Intervals of width 1/4 centred on −1, −3/4, …, 1 (eq. 5-4).
    let bounds = [-7.0 / 8.0, -5.0 / 8.0, -3.0 / 8.0, -1.0 / 8.0, 1.0 / 8.0, 3.0 / 8.0, 5.0 / 8.0, 7.0 / 8.0];
    let mut t = -4;
    for b in bounds {
        if s > b {
            t += 1;
        }
    }
    t
}

/// The default plane threshold: curvedness of a radius ten times the
/// bounding-box diagonal (flatter than anything the part can hold).
pub fn default_plane_curvedness(bbox_diagonal: f64) -> f64 {
    1.0 / (10.0 * bbox_diagonal.max(1e-300))
}
