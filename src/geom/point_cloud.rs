//! Point clouds (scans, probe points) and the local shape of each point
//! from its k nearest neighbours: normal (PCA), principal curvatures (a
//! height quadric in the normal's frame) and a boundary flag. Normals of a
//! cloud have no consistent orientation, so users of the curvature take
//! magnitudes.

use rayon::prelude::*;

use super::curvature::local_fit::{curvature_at_origin, local_coordinates, monomials};
use super::curvature::tangent_frame;
use super::kdtree::KdTree;
use super::small_lsq::NormalEquations;
use super::smallest_eigenvector_symmetric3::smallest_eigenvector_symmetric3;
use super::vec3::*;

/// A validated point cloud: every coordinate finite and in the kernel's
/// range ([`super::coordinate_range`]).
#[derive(Debug, Clone)]
pub struct PointCloud {
    positions: Vec<V3>,
}

/// Why points are not a usable cloud.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CloudError {
    #[error("point {index} has a non-finite coordinate")]
    NonFinite { index: usize },
    #[error("no points")]
    Empty,
    #[error(transparent)]
    Range(#[from] super::coordinate_range::RangeError),
}

impl PointCloud {
    pub fn new(positions: Vec<V3>) -> Result<Self, CloudError> {
        if positions.is_empty() {
            return Err(CloudError::Empty);
        }
        if let Some(index) = positions.iter().position(|p| !p.iter().all(|c| c.is_finite())) {
            return Err(CloudError::NonFinite { index });
        }
        super::coordinate_range::check_coordinate_range(&positions)?;
        Ok(PointCloud { positions })
    }

    pub fn positions(&self) -> &[V3] {
        &self.positions
    }

    pub fn len(&self) -> usize {
        self.positions.len()
    }

    pub fn is_empty(&self) -> bool {
        self.positions.is_empty()
    }
}

/// Per-point local shape (#P each).
#[derive(Debug, Clone, Default)]
pub struct LocalShape {
    /// Unit normals, sign arbitrary.
    pub normals: Vec<V3>,
    /// |κ| larger and smaller, in 1/(length unit).
    pub kappa_max: Vec<f64>,
    pub kappa_min: Vec<f64>,
    /// On the cloud's border: the neighbours, seen in the tangent plane,
    /// leave an angular gap wider than `BORDER_GAP`. (A centroid-offset test
    /// also flagged points along sharp edges and sparse patches; rejecting
    /// those biased a point-to-plane step at the true pose of two pump-cover
    /// views by 0.17 mm, against 0.011 mm with no rejection.)
    pub boundary: Vec<bool>,
    /// |s|, the shape index (eq. 3-35) up to its sign: the normal's sign is
    /// arbitrary in a cloud, and flipping it negates s (NaN where the fit
    /// failed). With curvedness (from `kappa_max`, `kappa_min`) it is the
    /// feature of the overlapping alignment (eq. 4-9).
    pub abs_shape_index: Vec<f64>,
}

/// Widest angular gap between neighbours (tangent plane) of an inner point.
const BORDER_GAP: f64 = std::f64::consts::FRAC_PI_2 * 1.5;

/// The local shape of one point (one entry of a [`LocalShape`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PointShape {
    pub normal: V3,
    pub kappa_max: f64,
    pub kappa_min: f64,
    pub boundary: bool,
    pub abs_shape_index: f64,
}

impl PointShape {
    /// Curvedness c = √((κ1² + κ2²)/2) (eq. 3-36), sign-free.
    pub fn curvedness(&self) -> f64 {
        crate::geom::curvature::shape_index::curvedness(self.kappa_max, self.kappa_min)
    }
}

impl FromIterator<PointShape> for LocalShape {
    fn from_iter<I: IntoIterator<Item = PointShape>>(iter: I) -> Self {
        let mut out = LocalShape::default();
        for s in iter {
            out.push(s);
        }
        out
    }
}

impl LocalShape {
    /// Appends `other`, its normals turned by `rotate` (curvatures and
    /// shape index are invariant; border flags stay those of each part).
    pub fn append_rotated(&mut self, other: &LocalShape, rotate: impl Fn(V3) -> V3) {
        self.normals.extend(other.normals.iter().map(|n| rotate(*n)));
        self.kappa_max.extend_from_slice(&other.kappa_max);
        self.kappa_min.extend_from_slice(&other.kappa_min);
        self.boundary.extend_from_slice(&other.boundary);
        self.abs_shape_index.extend_from_slice(&other.abs_shape_index);
    }

    pub fn push(&mut self, s: PointShape) {
        self.normals.push(s.normal);
        self.kappa_max.push(s.kappa_max);
        self.kappa_min.push(s.kappa_min);
        self.boundary.push(s.boundary);
        self.abs_shape_index.push(s.abs_shape_index);
    }

    pub fn get(&self, i: usize) -> PointShape {
        PointShape { normal: self.normals[i], kappa_max: self.kappa_max[i], kappa_min: self.kappa_min[i], boundary: self.boundary[i], abs_shape_index: self.abs_shape_index[i] }
    }

    pub fn len(&self) -> usize {
        self.normals.len()
    }

    pub fn is_empty(&self) -> bool {
        self.normals.is_empty()
    }
}

/// Scratch space of [`point_shape`], reused across points.
#[derive(Debug, Default)]
pub struct ShapeScratch {
    knn: Vec<(u32, f64)>,
    nb: Vec<u32>,
    xyz: Vec<[f64; 3]>,
    /// Each neighbour's direction in the tangent plane: (pseudo-angle, unit x, unit y).
    plane: Vec<(f64, f64, f64)>,
}

/// Fewer distinct neighbours give no tangent plane: the point is then a
/// border point with no curvature ([`point_shape`]).
pub const MIN_NEIGHBOURS: usize = 5;

/// How far [`point_shape`] widens its search past copies: at most this
/// many times k + 1 nearest points (8 copies of every point still give
/// about k distinct neighbours).
const MAX_COPY_SEARCH: usize = 8;

/// Local shape of point `i` of `points` (indexed by `tree`) from its `k`
/// nearest neighbours (k ≥ 6), distinct positions other than its own (up
/// to `MAX_COPY_SEARCH` × (k + 1) nearest points are searched past copies):
/// a pure function of the set and `i`, so
/// computing it point by point, in any order, gives [`local_shape`].
pub fn point_shape(points: &[V3], tree: &KdTree, k: usize, i: usize, scratch: &mut ShapeScratch) -> PointShape {
    let k = k.max(6);
    let p = &points[i];
    let ShapeScratch { knn, nb, xyz, plane } = scratch;
    // The k nearest distinct positions: copies of the point or of a
    // neighbour (a triangle soup's vertices, merged scans) would leave a
    // point tripled everywhere with 5 distinct neighbours of 16, and its
    // normal and curvature from those. A copy lies at the same distance as
    // its original, so only runs of equal distances are compared; without
    // copies the first search answers, as before.
    let mut want = k + 1;
    loop {
        tree.nearest_k(p, want, knn);
        nb.clear();
        for (at, &(i, d2)) in knn.iter().enumerate() {
            let q = points[i as usize];
            let copy = q == *p || knn[..at].iter().rev().take_while(|e| e.1 == d2).any(|e| points[e.0 as usize] == q);
            if !copy {
                nb.push(i);
            }
        }
        if nb.len() >= k || knn.len() < want || want >= MAX_COPY_SEARCH * (k + 1) {
            break;
        }
        want *= 2;
    }
    nb.truncate(k);
    if nb.len() < MIN_NEIGHBOURS {
        return PointShape { normal: [0.0, 0.0, 1.0], kappa_max: f64::NAN, kappa_min: f64::NAN, boundary: true, abs_shape_index: f64::NAN };
    }
    let c = scale(nb.iter().fold([0.0; 3], |a, &i| add(a, points[i as usize])), 1.0 / nb.len() as f64);
    let mut cov = [[0.0; 3]; 3];
    for &i in nb.iter() {
        let d = sub(points[i as usize], c);
        for a in 0..3 {
            for b in a..3 {
                cov[a][b] += d[a] * d[b];
            }
        }
    }
    let (n, _) = smallest_eigenvector_symmetric3(&cov);
    let (t1, t2) = tangent_frame(n);
    let tangent = |i: &u32| {
        let d = sub(points[*i as usize], *p);
        (dot(d, t1), dot(d, t2))
    };
    // Most points' neighbours leave no gap near the limit, which 32
    // sectors tell (`widest_gap_surely_under_limit`); only the others sort
    // their directions (the sort was 2.2k of a point's 16.9k instructions:
    // session 31). The same flag either way.
    let boundary = !widest_gap_surely_under_limit(nb.iter().map(tangent)) && {
        plane.clear();
        plane.extend(nb.iter().map(tangent).map(|(x, y)| tangent_direction(x, y)));
        plane.sort_by(|a, b| a.0.total_cmp(&b.0));
        widest_gap_exceeds(plane, BORDER_GAP)
    };
    let s = local_coordinates(points, *p, nb, t1, t2, n, xyz);
    let mut ne = NormalEquations::<5>::new();
    for &[x, y, z] in xyz.iter() {
        ne.add(&monomials(x, y), z);
    }
    let (kappa_max, kappa_min, abs_shape_index) = match ne.solve(1e-14) {
        Some(h) => {
            let (k1, k2, _, _) = curvature_at_origin(&[h[0], h[1], h[2], h[3], h[4], 0.0, 0.0, 0.0]);
            let (a, b) = ((k1 / s).abs(), (k2 / s).abs());
            let si = crate::geom::curvature::shape_index::shape_index(k1.max(k2), k1.min(k2)).abs();
            (a.max(b), a.min(b), si)
        }
        None => (f64::NAN, f64::NAN, f64::NAN),
    };
    PointShape { normal: n, kappa_max, kappa_min, boundary, abs_shape_index }
}

/// A number that increases with the angle of (x, y) from the x axis
/// counter-clockwise over [0, 2π), in [0, 4): sorting by it sorts by angle,
/// without an `atan2` (which took 8 % of a point's local shape). (x, y)
/// must not be (0, 0).
#[inline]
fn pseudo_angle(x: f64, y: f64) -> f64 {
    match (x >= 0.0, y >= 0.0) {
        (true, true) => y / (x + y),
        (false, true) => 1.0 + -x / (y - x),
        (false, false) => 2.0 + -y / (-x - y),
        (true, false) => 3.0 + x / (x - y),
    }
}

/// The direction of (x, y) in the tangent plane as the border test sorts
/// and compares it: (pseudo-angle, unit x, unit y). (0, 0) counts as
/// angle 0, as `atan2(0, 0)` does: a neighbour straight above the point.
#[inline]
fn tangent_direction(x: f64, y: f64) -> (f64, f64, f64) {
    let r = (x * x + y * y).sqrt();
    if r > 0.0 {
        (pseudo_angle(x, y), x / r, y / r)
    } else {
        (0.0, 1.0, 0.0)
    }
}

/// tan 11.25°, tan 22.5°, tan 33.75°: the bounds of the sectors within an
/// eighth of the plane, for [`widest_gap_surely_under_limit`].
const SECTOR_TAN: [f64; 3] = [0.198_912_367_379_658, 0.414_213_562_373_095, 0.668_178_637_919_299];

/// Whether the widest angular gap between the finite directions `dirs`
/// (as (x, y), any length; (0, 0) counts as 0°, as in
/// [`tangent_direction`]) is surely under `BORDER_GAP`, so that
/// [`widest_gap_exceeds`] would say false. The plane is cut into 32
/// sectors of 11.25° (by the signs of x and y, which of |x|, |y| is larger,
/// and the smaller's ratio to the larger against tan 11.25°, tan 22.5°,
/// tan 33.75°: comparisons, no division). A gap wider than 11 sectors
/// (123.75°) holds 10 whole sectors with no direction in them; so when no
/// 10 sectors in a row are empty, every gap is at most 123.75°, 11.25°
/// under the limit (no rounding of the sector bounds or of the full test
/// comes near that). False does not mean a border: the full test decides.
/// A non-finite direction answers false.
fn widest_gap_surely_under_limit(dirs: impl Iterator<Item = (f64, f64)>) -> bool {
    let mut seen = 0u32;
    for (x, y) in dirs {
        if !(x.is_finite() && y.is_finite()) {
            return false;
        }
        let (ax, ay) = (x.abs(), y.abs());
        let steep = ay > ax;
        let (lo, hi) = if steep { (ax, ay) } else { (ay, ax) };
        let sub = (lo > SECTOR_TAN[0] * hi) as u32 + (lo > SECTOR_TAN[1] * hi) as u32 + (lo > SECTOR_TAN[2] * hi) as u32;
        // The sector in counter-clockwise order from +x: each quadrant's
        // eight, its flat half (|y| ≤ |x|) nearest the x axis.
        let sector = match (x < 0.0, y < 0.0, steep) {
            (false, false, false) => sub,
            (false, false, true) => 7 - sub,
            (true, false, true) => 8 + sub,
            (true, false, false) => 15 - sub,
            (true, true, false) => 16 + sub,
            (true, true, true) => 23 - sub,
            (false, true, true) => 24 + sub,
            (false, true, false) => 31 - sub,
        };
        seen |= 1 << sector;
    }
    let empty = !seen;
    let run = (1..10).fold(empty, |run, i| run & empty.rotate_right(i));
    run == 0
}

/// Whether the widest angular gap between consecutive directions of
/// `sorted` ((pseudo-angle, unit x, unit y), sorted by pseudo-angle) exceeds `limit`
/// (in (0, π)), the wrap-around gap included; true for no directions.
/// A gap past π is one whose pseudo-angles differ by more than 2 (the
/// pseudo-angle of the opposite direction is 2 more, and it increases with
/// the angle); one of at most π is past `limit` when the cosine of its
/// directions is below `cos(limit)`. Nearly equal directions, whose cross
/// product can round either way, are told apart from a full turn so.
fn widest_gap_exceeds(sorted: &[(f64, f64, f64)], limit: f64) -> bool {
    let (Some(first), Some(last)) = (sorted.first(), sorted.last()) else { return true };
    let cos_limit = limit.cos();
    let wider = |a: &(f64, f64, f64), b: &(f64, f64, f64), turn: f64| turn > 2.0 || a.1 * b.1 + a.2 * b.2 < cos_limit;
    sorted.windows(2).any(|w| wider(&w[0], &w[1], w[1].0 - w[0].0)) || wider(last, first, 4.0 - (last.0 - first.0))
}

/// Local shape of every point from its `k` nearest neighbours (k ≥ 6).
pub fn local_shape(points: &[V3], tree: &KdTree, k: usize) -> LocalShape {
    let per: Vec<PointShape> = (0..points.len()).into_par_iter().map_init(ShapeScratch::default, |scratch, i| point_shape(points, tree, k, i, scratch)).collect();
    per.into_iter().collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mesh::generate::sphere;

    /// Points of a sphere of radius 10 (an icosphere's vertices, jittered).
    fn sphere_points() -> Vec<V3> {
        sphere(10.0, 4, 0.2, 7).0.positions().to_vec()
    }

    #[test]
    fn point_shape_matches_local_shape_in_any_order() {
        let points = sphere_points();
        let tree = KdTree::build(&points);
        let all = local_shape(&points, &tree, 16);
        let mut scratch = ShapeScratch::default();
        for i in (0..points.len()).rev() {
            assert_eq!(point_shape(&points, &tree, 16, i, &mut scratch), all.get(i), "point {i}");
        }
    }

    /// Copies of the points change nothing: a cloud given three times over,
    /// and one point ten times more, has the shapes of the cloud given once.
    #[test]
    fn point_shape_of_copied_points_is_that_of_the_points() {
        let points = sphere_points();
        let n = points.len();
        let mut copied: Vec<V3> = points.iter().chain(&points).chain(&points).copied().collect();
        copied.extend(std::iter::repeat_n(points[5], 10));
        let (tree, copied_tree) = (KdTree::build(&points), KdTree::build(&copied));
        let mut scratch = ShapeScratch::default();
        for i in (0..n).step_by(7).chain([5]) {
            let once = point_shape(&points, &tree, 16, i, &mut scratch);
            for j in [i, i + n, i + 2 * n] {
                assert_eq!(point_shape(&copied, &copied_tree, 16, j, &mut scratch), once, "point {i} as {j}");
            }
        }
    }

    #[test]
    fn point_shape_on_a_sphere() {
        let points = sphere_points();
        let tree = KdTree::build(&points);
        let mut scratch = ShapeScratch::default();
        for i in (0..points.len()).step_by(97) {
            let s = point_shape(&points, &tree, 16, i, &mut scratch);
            let radial = normalize(points[i]);
            assert!(dot(s.normal, radial).abs() > 0.99, "point {i}: normal {:?}", s.normal);
            for k in [s.kappa_max, s.kappa_min] {
                assert!((k - 0.1).abs() < 0.02, "point {i}: κ {k}, expected 0.1");
            }
            assert!(!s.boundary, "point {i} of a closed sphere is not on a border");
        }
    }

    /// The border test as it was written first: atan2 angles, sorted, the
    /// widest gap (wrap-around included) against the limit.
    fn widest_gap_by_atan2(dirs: &[(f64, f64)], limit: f64) -> bool {
        let mut a: Vec<f64> = dirs.iter().map(|&(x, y)| y.atan2(x)).collect();
        a.sort_by(f64::total_cmp);
        let wrap = a[0] + 2.0 * std::f64::consts::PI - a[a.len() - 1];
        a.windows(2).map(|w| w[1] - w[0]).fold(wrap, f64::max) > limit
    }

    /// `check(directions, expected)`: the pseudo-angle border test against
    /// the expected flag (and so against the atan2 one, checked too).
    fn check(dirs: &[(f64, f64)], expected: bool) {
        let mut plane: Vec<(f64, f64, f64)> = dirs.iter().map(|&(x, y)| tangent_direction(x, y)).collect();
        plane.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(widest_gap_by_atan2(dirs, BORDER_GAP), expected, "{dirs:?}: the reference");
        assert_eq!(widest_gap_exceeds(&plane, BORDER_GAP), expected, "{dirs:?}");
        // The shortcut only ever says "inner", and only for gaps of 123.75° or less.
        if widest_gap_surely_under_limit(dirs.iter().copied()) {
            assert!(!expected, "{dirs:?}: the shortcut says inner, the full test a border");
            assert!(!widest_gap_by_atan2(dirs, 123.75_f64.to_radians() + 1e-9), "{dirs:?}: the shortcut says inner, a gap past 123.75°");
        }
    }

    #[test]
    fn widest_gap_surely_under_limit_reads_sectors_of_11_25_degrees() {
        let at = |deg: f64| (deg.to_radians().cos(), deg.to_radians().sin());
        // The constants are the tangents they name.
        for (i, t) in [11.25f64, 22.5, 33.75].iter().enumerate() {
            assert!((t.to_radians().tan() - SECTOR_TAN[i]).abs() < 1e-14);
        }
        // Every sector's middle: each in its own sector, so a gap of one
        // sector left empty is fine and ten in a row are not.
        let mids: Vec<(f64, f64)> = (0..32).map(|i| at(5.625 + 11.25 * i as f64)).collect();
        assert!(widest_gap_surely_under_limit(mids.iter().copied()));
        for start in 0..32 {
            let keep = |empty: usize| mids.iter().enumerate().filter(move |(i, _)| (i + 32 - start) % 32 >= empty).map(|(_, d)| *d);
            assert!(widest_gap_surely_under_limit(keep(9)), "9 empty from sector {start}");
            assert!(!widest_gap_surely_under_limit(keep(10)), "10 empty from sector {start}");
        }
        // A gap under 112.5° (which no 10 whole sectors fit in) passes, one
        // over 123.75° does not (nor, of course, a border's 140°), whichever
        // way the set is turned.
        for turn in [0.0, 3.0, 17.0, 45.0, 90.0, 200.0, 333.3] {
            let spread = |gap: f64| (0..12).map(move |i| at(turn + gap + (360.0 - gap) * i as f64 / 11.0));
            assert!(widest_gap_surely_under_limit(spread(112.0)), "turned {turn}");
            assert!(!widest_gap_surely_under_limit(spread(125.0)), "turned {turn}");
            assert!(!widest_gap_surely_under_limit(spread(140.0)), "turned {turn}");
        }
        assert!(!widest_gap_surely_under_limit(mids.iter().copied().chain([(f64::NAN, 0.0)])));
        assert!(!widest_gap_surely_under_limit(std::iter::empty()));
    }

    #[test]
    fn widest_gap_exceeds_as_atan2_angles_say() {
        let at = |deg: f64| (deg.to_radians().cos(), deg.to_radians().sin());
        // Inner: every 60°; every 120° (gaps of 120°, under 135°).
        check(&[0.0, 60.0, 120.0, 180.0, 240.0, 300.0].map(at), false);
        check(&[10.0, 130.0, 250.0].map(at), false);
        // Border: a half plane (gap 180°), a quarter (270°), gaps of 140°
        // across the wrap and inside.
        check(&[0.0, 45.0, 90.0, 135.0, 180.0].map(at), true);
        check(&[0.0, 30.0, 90.0].map(at), true);
        check(&[-70.0, 0.0, 70.0, 110.0].map(at), true);
        check(&[0.0, 100.0, 110.0, 250.0].map(at), true);
        // One direction (repeated, and scaled): a full turn; two opposite
        // ones: 180°; a neighbour straight above the point counts at 0°.
        check(&[(1.0, 1.0), (2.0, 2.0), (0.5, 0.5)], true);
        check(&[(1.0, 0.0), (-1.0, 0.0)], true);
        check(&[(0.0, 0.0), (-0.5, 0.87), (-0.5, -0.87)], false);
        // Random sets, against the reference.
        let mut rng = crate::geom::mesh::generate::SplitMix(21);
        for n in [5usize, 8, 16] {
            for _ in 0..3000 {
                let dirs: Vec<(f64, f64)> = (0..n).map(|_| (rng.symmetric(), rng.symmetric().abs() * rng.symmetric())).collect();
                let expected = widest_gap_by_atan2(&dirs, BORDER_GAP);
                check(&dirs, expected);
            }
        }
    }
}
