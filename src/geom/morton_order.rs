//! A spatially coherent visiting order for 3D points: the Morton (Z-order)
//! code of each point on a 2²¹-cell grid over the set's bounding box.
//! Consecutive points of the order lie close together, so a run of
//! nearest-point queries made in that order reads the same tree leaves and
//! per-point arrays while they are still in cache. Knows nothing of what
//! the points are.

use rayon::prelude::*;

use super::vec3::V3;

/// Spreads the low 21 bits of `v` to every third bit of a u64.
fn spread_21(v: u64) -> u64 {
    let mut x = v & 0x1f_ffff;
    x = (x | x << 32) & 0x001f_0000_0000_ffff;
    x = (x | x << 16) & 0x001f_0000_ff00_00ff;
    x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
    x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
    x = (x | x << 2) & 0x1249_2492_4924_9249;
    x
}

/// The indices of `points` (`#P` finite points, any frame) in Morton order;
/// ties keep index order, so the result is deterministic. Non-finite
/// coordinates sort as the box's low corner.
pub fn morton_order(points: &[V3]) -> Vec<u32> {
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for k in 0..3 {
            if p[k].is_finite() {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    let cells = ((1u64 << 21) - 1) as f64;
    let scale: [f64; 3] = std::array::from_fn(|k| if hi[k] > lo[k] { cells / (hi[k] - lo[k]) } else { 0.0 });
    let mut keyed: Vec<(u64, u32)> = points
        .par_iter()
        .enumerate()
        .map(|(i, p)| {
            let c = |k: usize| {
                let v = (p[k] - lo[k]) * scale[k];
                if v.is_finite() {
                    v.clamp(0.0, cells) as u64
                } else {
                    0
                }
            };
            (spread_21(c(0)) | spread_21(c(1)) << 1 | spread_21(c(2)) << 2, i as u32)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spread_21_interleaves() {
        assert_eq!(spread_21(0b1), 0b1);
        assert_eq!(spread_21(0b11), 0b1001);
        assert_eq!(spread_21(0x1f_ffff), 0x1249_2492_4924_9249);
    }

    /// The eight corners of a unit cube come out in Z order (x fastest),
    /// and every index appears once.
    #[test]
    fn morton_order_of_a_cube() {
        let mut corners = Vec::new();
        for i in [5, 3, 0, 6, 1, 7, 2, 4] {
            corners.push([(i & 1) as f64, (i >> 1 & 1) as f64, (i >> 2 & 1) as f64]);
        }
        let order = morton_order(&corners);
        let codes: Vec<usize> = order
            .iter()
            .map(|&i| {
                let p = corners[i as usize];
                p[0] as usize | (p[1] as usize) << 1 | (p[2] as usize) << 2
            })
            .collect();
        assert_eq!(codes, (0..8).collect::<Vec<_>>());
    }

    /// A flat set (zero extent in z) and a NaN do not panic, and the order
    /// is a permutation.
    #[test]
    fn morton_order_of_a_flat_set_with_a_nan() {
        let pts = vec![[1.0, 2.0, 0.0], [f64::NAN, 0.0, 0.0], [0.0, 0.0, 0.0], [3.0, 1.0, 0.0]];
        let mut order = morton_order(&pts);
        order.sort();
        assert_eq!(order, vec![0, 1, 2, 3]);
    }
}
