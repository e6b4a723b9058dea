//! Area-uniform random points on a triangle mesh's surface: what a model
//! mesh becomes for registration. A CAD tessellation's vertices are dense
//! on curved faces and sparse on planes (the pump cover's 20,438-vertex
//! mesh has triangles several mm across on its plate), so tangent planes
//! at its vertices, and pairs with them, are coarse exactly where a scan is
//! dense. Samples at a uniform density are not. Also the triangle table
//! that [`super::sample_visible_points`] draws from.

use crate::geom::mesh::generate::SplitMix;
use crate::geom::vec3::*;

/// The triangles of a mesh kept by a test, with their cumulative doubled
/// areas, to draw area-uniform points from.
pub(crate) struct AreaTable {
    tris: Vec<(V3, V3, V3)>,
    /// Index in `faces` of each kept triangle.
    source: Vec<usize>,
    /// Unit normal of each triangle, by its winding.
    normals: Vec<V3>,
    cum: Vec<f64>,
    total: f64,
}

impl AreaTable {
    /// Triangles of `faces` (indices into `positions`; out-of-range ones are
    /// skipped) with a positive area for which `keep(doubled normal,
    /// doubled area)` holds.
    pub(crate) fn new(positions: &[V3], faces: &[[u64; 3]], keep: impl Fn(V3, f64) -> bool) -> Self {
        let (mut tris, mut source, mut normals, mut cum, mut total) = (Vec::new(), Vec::new(), Vec::new(), Vec::new(), 0.0);
        for (index, f) in faces.iter().enumerate() {
            let corner = |k: usize| usize::try_from(f[k]).ok().and_then(|i| positions.get(i)).copied();
            let (Some(a), Some(b), Some(c)) = (corner(0), corner(1), corner(2)) else { continue };
            let nrm = cross(sub(b, a), sub(c, a));
            let area2 = norm(nrm);
            if !(area2 > 0.0 && area2.is_finite() && keep(nrm, area2)) {
                continue;
            }
            total += area2;
            cum.push(total);
            tris.push((a, b, c));
            source.push(index);
            normals.push(normalize(nrm));
        }
        AreaTable { tris, source, normals, cum, total }
    }

    pub(crate) fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// One area-uniform point; draws three numbers from `u` (uniform on
    /// [0, 1]): the triangle, then the two barycentric coordinates.
    pub(crate) fn pick(&self, u: &mut impl FnMut() -> f64) -> V3 {
        self.pick_triangle(u).0
    }

    /// As [`pick`](Self::pick), with the position of the point's triangle
    /// among the kept ones.
    fn pick_triangle(&self, u: &mut impl FnMut() -> f64) -> (V3, usize) {
        let x = u() * self.total;
        let k = self.cum.partition_point(|&c| c < x).min(self.tris.len() - 1);
        let (a, b, c) = self.tris[k];
        let (mut r1, mut r2) = (u(), u());
        if r1 + r2 > 1.0 {
            (r1, r2) = (1.0 - r1, 1.0 - r2);
        }
        (add(a, add(scale(sub(b, a), r1), scale(sub(c, a), r2))), k)
    }
}

/// `n` area-uniform points on the triangles of `positions` (#V × 3) /
/// `faces` (#F × 3), in their frame and units. Deterministic in `seed`.
/// Empty when no triangle has an area (or `n` is 0).
pub fn sample_surface_points(positions: &[V3], faces: &[[u64; 3]], n: usize, seed: u64) -> Vec<V3> {
    sample_surface_points_with_normals(positions, faces, n, seed).0
}

/// As [`sample_surface_points`] (the same points for the same seed), with
/// each point's triangle's unit normal (#P × 3, by the faces' winding: for
/// a closed, consistently wound mesh with a positive signed volume, the
/// outward normal).
pub fn sample_surface_points_with_normals(positions: &[V3], faces: &[[u64; 3]], n: usize, seed: u64) -> (Vec<V3>, Vec<V3>) {
    let table = AreaTable::new(positions, faces, |_, _| true);
    draw(&table, n, seed).map(|(p, k)| (p, table.normals[k])).unzip()
}

/// As [`sample_surface_points`] (the same points for the same seed), with
/// the index in `faces` of each point's triangle (#P), e.g. to carry a
/// per-triangle label such as a CAD mesh's `face_id` to its samples.
pub fn sample_surface_points_with_triangles(positions: &[V3], faces: &[[u64; 3]], n: usize, seed: u64) -> (Vec<V3>, Vec<usize>) {
    let table = AreaTable::new(positions, faces, |_, _| true);
    draw(&table, n, seed).map(|(p, k)| (p, table.source[k])).unzip()
}

/// The samplers' common draw from `table`: `n` points, each with the
/// position of its triangle among the kept ones (none when no triangle has
/// an area).
fn draw(table: &AreaTable, n: usize, seed: u64) -> impl Iterator<Item = (V3, usize)> + '_ {
    let mut rng = SplitMix(seed);
    let mut u = move || 0.5 * (rng.symmetric() + 1.0);
    let n = if table.is_empty() { 0 } else { n };
    (0..n).map(move |_| table.pick_triangle(&mut u))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit cube's 12 triangles: every point on a face, about a sixth
    /// of them on each face (area-uniform), the same points for the same seed.
    #[test]
    fn sample_surface_points_on_a_cube() {
        let p: Vec<V3> = (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
        let quads = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]];
        let f: Vec<[u64; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let pts = sample_surface_points(&p, &f, 6000, 3);
        assert_eq!(pts.len(), 6000);
        let on_face = |q: &V3| q.iter().any(|&c| c == 0.0 || c == 1.0) && q.iter().all(|&c| (0.0..=1.0).contains(&c));
        assert!(pts.iter().all(on_face));
        for axis in 0..3 {
            for side in [0.0, 1.0] {
                let k = pts.iter().filter(|q| q[axis] == side).count();
                assert!((850..1150).contains(&k), "axis {axis} side {side}: {k}");
            }
        }
        assert_eq!(pts, sample_surface_points(&p, &f, 6000, 3));
    }

    /// Each sample carries its triangle's winding normal: on the cube, the
    /// unit axis of the face it lies on, one sign per face; the points are
    /// those of `sample_surface_points`.
    #[test]
    fn sample_surface_points_with_normals_on_a_cube() {
        let p: Vec<V3> = (0..8).map(|i| [(i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64]).collect();
        // Wound outward: counter-clockwise seen from outside.
        let quads = [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
        let f: Vec<[u64; 3]> = quads.iter().flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]).collect();
        let (pts, normals) = sample_surface_points_with_normals(&p, &f, 3000, 5);
        assert_eq!(pts, sample_surface_points(&p, &f, 3000, 5));
        assert_eq!(normals.len(), pts.len());
        for (q, n) in pts.iter().zip(&normals) {
            // Outward: from the cube's centre towards the face.
            let axis = (0..3).max_by(|&a, &b| n[a].abs().total_cmp(&n[b].abs())).unwrap();
            assert!((n[axis].abs() - 1.0).abs() < 1e-12, "{n:?}");
            assert!(n[axis] * (q[axis] - 0.5) > 0.0, "{q:?} {n:?}");
        }
    }

    /// Each sample names the input triangle it lies on (skipped degenerate
    /// triangles shift no index), and the points are those of
    /// `sample_surface_points`.
    #[test]
    fn sample_surface_points_with_triangles_on_two_squares() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [2.0, 0.0, 0.0]];
        // Triangle 1 has no area; 0 covers x + y < 1 of the square, 2 the rest.
        let f = [[0, 1, 3], [0, 1, 4], [1, 2, 3]];
        let (pts, tri) = sample_surface_points_with_triangles(&p, &f, 2000, 9);
        assert_eq!(pts, sample_surface_points(&p, &f, 2000, 9));
        for (q, &k) in pts.iter().zip(&tri) {
            let expected = if q[0] + q[1] < 1.0 { 0 } else { 2 };
            assert!(k == expected || (q[0] + q[1] - 1.0).abs() < 1e-12, "{q:?} on {k}");
        }
        assert!(tri.iter().filter(|&&k| k == 0).count() > 900 && tri.iter().filter(|&&k| k == 2).count() > 900);
    }

    /// Degenerate and out-of-range triangles are skipped, never indexed.
    #[test]
    fn sample_surface_points_skips_what_has_no_area() {
        let p = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]];
        assert!(sample_surface_points(&p, &[[0, 1, 2], [0, 1, 9], [u64::MAX, 0, 1]], 10, 1).is_empty());
        assert!(sample_surface_points(&p, &[], 10, 1).is_empty());
    }
}
