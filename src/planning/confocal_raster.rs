//! A24: the chromatic confocal raster of the thesis' figure 2-6 (2) for a
//! micro-scale region: parallel lines `spacing` apart across a square of the
//! region's nominal area, traversed in serpentine order (each line in the
//! opposite direction of the last) so that neighbouring lines are measured
//! one after the other and the pen never jumps back across the region.

use super::ScanPass;
use crate::geom::vec3::{add, cross, normalize, scale, V3};

/// The most lines one raster may have (a bound on what an input area can ask for).
pub const MAX_LINES: usize = 20_000;

/// Lines over a square of `area_mm2` centred on `centre`, normal `normal`,
/// `spacing_mm` apart.
pub fn raster(centre: V3, normal: V3, area_mm2: f64, spacing_mm: f64) -> Result<Vec<ScanPass>, String> {
    if !(spacing_mm > 0.0) || !(area_mm2 > 0.0) || !area_mm2.is_finite() {
        return Err(format!("a raster needs a positive area and line spacing (area {area_mm2} mm2, spacing {spacing_mm} mm)"));
    }
    let side = area_mm2.sqrt();
    let lines = (side / spacing_mm).floor() as usize + 1;
    if lines > MAX_LINES {
        return Err(format!("{lines} raster lines ({side:.3} mm at {spacing_mm} mm): more than {MAX_LINES}; the region is not micro-scale"));
    }
    let n = normalize(normal);
    let helper = if n[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
    let e1 = normalize(cross(n, helper));
    let e2 = cross(n, e1);
    let view = scale(n, -1.0);
    Ok((0..lines)
        .map(|k| {
            let off = -side / 2.0 + spacing_mm * k as f64;
            let base = add(centre, scale(e1, off));
            let (a, b) = if k % 2 == 0 { (-side / 2.0, side / 2.0) } else { (side / 2.0, -side / 2.0) };
            ScanPass { start: add(base, scale(e2, a)), end: add(base, scale(e2, b)), view, head_a: 0.0, head_b: 0.0 }
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raster_is_serpentine_and_spaced() {
        let lines = raster([0.0; 3], [0.0, 0.0, 1.0], 0.04, 0.004).unwrap(); // 0.2 mm square
        assert_eq!(lines.len(), 51);
        for w in lines.windows(2) {
            // Each line starts where the previous one ended, one spacing over.
            let d = ((w[1].start[0] - w[0].end[0]).powi(2) + (w[1].start[1] - w[0].end[1]).powi(2)).sqrt();
            assert!((d - 0.004).abs() < 1e-12, "{d}");
        }
        assert!(raster([0.0; 3], [0.0, 0.0, 1.0], 1e4, 0.004).is_err());
    }
}
