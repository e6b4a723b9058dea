//! The coordinates the kernel can compute with, checked once where points
//! enter it (the mesh builder, `PointCloud::new`).
//!
//! The kernel's fits form products of up to four lengths (a height
//! quadric's normal equations hold x⁴; a face's squared area is a length
//! to the fourth) and sums of millions of them, in f64. A part whose
//! coordinates reach 1e200 overflows those to infinity, and one spanning
//! 1e-200 underflows them to zero: before this check a sphere of radius
//! 1e200 came out of `geom curvature` with a third of its faces "degenerate"
//! and no curvature (exit 0), one of radius 1e-200 as "no faces left", and a
//! cloud of either scale was "collinear" to `geom register`. The bounds are
//! far outside any real part in any unit (a kilometre in nanometres is
//! 1e12) and far inside f64's range ((1e30)⁴ = 1e120). A large offset with
//! a small extent (scan coordinates in a plant frame) is fine: only f64's
//! own resolution limits it, and it degrades gracefully.

use super::vec3::{bounding_size, V3};

/// The largest coordinate magnitude accepted, in the input's unit.
pub const MAX_COORDINATE: f64 = 1e30;

/// The smallest nonzero extent (the bounding box's largest side) accepted, in the
/// input's unit. Points that all coincide (extent 0) pass: what they mean
/// is for the user of the set to judge (no faces, no rotation).
pub const MIN_EXTENT: f64 = 1e-30;

/// Why a set of finite points is outside what the kernel computes with.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RangeError {
    #[error("point {index} has the coordinate {value:e}, beyond ±{MAX_COORDINATE:e}: products of such lengths overflow f64")]
    TooLarge { index: usize, value: f64 },
    #[error("the points span only {extent:e} (the bounding box's largest side), below {MIN_EXTENT:e}: products of such lengths underflow f64")]
    TooSmall { extent: f64 },
}

/// Checks finite points (`#P`) against [`MAX_COORDINATE`] and [`MIN_EXTENT`].
pub fn check_coordinate_range(points: &[V3]) -> Result<(), RangeError> {
    if let Some((index, value)) = points.iter().enumerate().find_map(|(i, p)| p.iter().find(|c| c.abs() > MAX_COORDINATE).map(|&c| (i, c))) {
        return Err(RangeError::TooLarge { index, value });
    }
    // The largest side, not the diagonal: its squares would underflow first.
    let extent = bounding_size(points);
    if extent > 0.0 && extent < MIN_EXTENT {
        return Err(RangeError::TooSmall { extent });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(points: &[V3], expected: Result<(), RangeError>) {
        assert_eq!(check_coordinate_range(points), expected, "{points:?}");
    }

    #[test]
    fn check_coordinate_range_at_and_past_its_bounds() {
        check(&[], Ok(()));
        check(&[[1.0, 2.0, 3.0]; 4], Ok(()));
        check(&[[1e13, 0.0, 0.0], [1e13 + 10.0, 5.0, 0.0]], Ok(()));
        check(&[[-1e30, 0.0, 0.0], [1e30, 1e30, 1e30]], Ok(()));
        check(&[[0.0; 3], [0.0, -2e30, 0.0]], Err(RangeError::TooLarge { index: 1, value: -2e30 }));
        check(&[[0.0; 3], [1e-20, 0.0, 0.0]], Ok(()));
        check(&[[0.0; 3], [3e-200, 0.0, 4e-200]], Err(RangeError::TooSmall { extent: 4e-200 }));
        // Subnormal differences are still nonzero.
        check(&[[0.0; 3], [1e-310, 0.0, 0.0]], Err(RangeError::TooSmall { extent: 1e-310 }));
    }
}
