//! XYZ point clouds: one point per line, `x y z` first, further columns
//! (normals, intensity) ignored; `#` comments and blank lines skipped.

use super::ply::PlyError as IoError;

/// Parses XYZ text into points; NaN or infinite coordinates are refused
/// with their line.
pub fn read_xyz(text: &str) -> Result<Vec<[f64; 3]>, IoError> {
    let mut points = Vec::new();
    for (i, line) in text.lines().enumerate() {
        let line_no = i + 1;
        let content = line.split('#').next().unwrap_or("").trim();
        if content.is_empty() {
            continue;
        }
        let mut it = content.split(|c: char| c.is_whitespace() || c == ',').filter(|s| !s.is_empty());
        let mut p = [0.0; 3];
        for (k, slot) in p.iter_mut().enumerate() {
            let s = it.next().ok_or_else(|| IoError(format!("line {line_no}: {} of 3 coordinates", k)))?;
            let v: f64 = s.parse().map_err(|_| IoError(format!("line {line_no}: `{s}` is not a number")))?;
            if !v.is_finite() {
                return Err(IoError(format!("line {line_no}: coordinate `{s}` is not finite")));
            }
            *slot = v;
        }
        points.push(p);
    }
    if points.is_empty() {
        return Err(IoError("no points".into()));
    }
    Ok(points)
}
