//! Triangulating a single-view range scan (a laser line scan): the points
//! are a height field along the sensor's view direction, so a 2D Delaunay
//! triangulation of their projection meshes them; triangles that bridge an
//! occlusion or a depth-of-field gap are dropped.
//!
//! The view direction is not in the file (a scan is given in some frame of
//! its own), so it is estimated: along the true direction no two points
//! project onto one spot (each ray gives one point), along a wrong one
//! surfaces at different depths overlap. The direction minimising the
//! overlaps of the projected points on a grid of half the point spacing is
//! searched over the hemisphere, then refined. Spade, the Delaunay
//! crate, is used only here.

use rayon::prelude::*;
use rustc_hash::FxHashSet;
use spade::{DelaunayTriangulation, HasPosition, Point2, Triangulation};

use crate::geom::kdtree::KdTree;
use crate::geom::vec3::*;

/// Why a scan cannot be triangulated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TriangulateError {
    #[error("{0} points: at least 3 are needed")]
    TooFew(usize),
    #[error("the points are collinear or coincident: no surface to triangulate")]
    Degenerate,
    #[error("point {0} has a coordinate that is not a finite number")]
    NonFinite(usize),
}

/// The triangulated scan.
#[derive(Debug, Clone)]
pub struct ScanMesh {
    /// Triangles over the input points' indices, oriented so the surface is
    /// convex on balance. That is a guess: a single height field does not say
    /// which side the sensor was on. It gave inward normals on 4 of the 5
    /// simulated scans. Segmentation and fits do not depend on it; the
    /// convex/concave surface-type labels do.
    pub faces: Vec<[u32; 3]>,
    /// A direction along which the scan is a height field (unit). Any
    /// direction with no overlaps serves, so it need not be the laser's:
    /// on the five simulated scans it is 13–40° off (the camera's tilt
    /// limits what is seen as much as the laser does).
    /// Its sign is left open by the data and chosen with the orientation.
    pub view: V3,
    /// Median nearest-neighbour distance, the scan's point spacing.
    pub spacing: f64,
    /// Projected points sharing a grid cell along `view` (0 for a clean height field).
    pub overlaps: usize,
    /// Delaunay triangles dropped as too long (gaps, occlusion jumps) or too steep.
    pub dropped: usize,
}

struct Pt {
    p: Point2<f64>,
    i: u32,
}

impl HasPosition for Pt {
    type Scalar = f64;
    fn position(&self) -> Point2<f64> {
        self.p
    }
}

fn overlaps(points: &[V3], d: V3, cell: f64) -> usize {
    let (u, v) = crate::geom::curvature::tangent_frame(d);
    let mut seen = FxHashSet::default();
    seen.reserve(points.len());
    points.iter().filter(|p| !seen.insert(((dot(**p, u) / cell).floor() as i64, (dot(**p, v) / cell).floor() as i64))).count()
}

/// Unit vectors spread over the hemisphere z ≥ 0 (Fibonacci lattice).
fn hemisphere(n: usize) -> Vec<V3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|i| {
            let z = 1.0 - (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * i as f64;
            [r * a.cos(), r * a.sin(), z]
        })
        .collect()
}

/// Triangulates `points` (one view of a range scanner, any frame).
/// `max_edge`: triangles with a longer edge are dropped, as a multiple of
/// the point spacing (4 is a good default: bridges one missing point, not a gap).
pub fn triangulate_scan(points: &[V3], max_edge: f64) -> Result<ScanMesh, TriangulateError> {
    let n = points.len();
    if n < 3 {
        return Err(TriangulateError::TooFew(n));
    }
    if let Some(i) = points.iter().position(|p| !p.iter().all(|x| x.is_finite())) {
        return Err(TriangulateError::NonFinite(i));
    }
    let tree = KdTree::build(points);
    let mut nn: Vec<f64> = points
        .par_iter()
        .step_by(1.max(n / 5000))
        .map_init(Vec::new, |out, q| {
            tree.nearest_k(q, 2, out);
            out.get(1).map_or(0.0, |x| x.1.sqrt())
        })
        .filter(|d| *d > 0.0)
        .collect();
    if nn.is_empty() {
        return Err(TriangulateError::Degenerate);
    }
    nn.sort_by(f64::total_cmp);
    let spacing = nn[nn.len() / 2];
    let cell = 0.5 * spacing;
    // Coarse search (1,000 directions, about 6° apart), then three rounds
    // of 200 around the best, each in a cone a third as wide.
    let mut best = hemisphere(1000).into_par_iter().map(|d| (overlaps(points, d, cell), d)).min_by(|a, b| a.0.cmp(&b.0)).unwrap();
    let mut cone = 6f64.to_radians();
    for _ in 0..3 {
        let (t1, t2) = crate::geom::curvature::tangent_frame(best.1);
        let round: Vec<V3> = hemisphere(200).into_iter().map(|h| normalize(add(best.1, add(scale(t1, h[0] * cone.tan()), scale(t2, h[1] * cone.tan()))))).collect();
        let r = round.into_par_iter().map(|d| (overlaps(points, d, cell), d)).min_by(|a, b| a.0.cmp(&b.0)).unwrap();
        if r.0 <= best.0 {
            best = r;
        }
        cone /= 3.0;
    }
    let (overlap_count, mut d) = best;
    let (u, v) = crate::geom::curvature::tangent_frame(d);
    let pts: Vec<Pt> = points.iter().enumerate().map(|(i, p)| Pt { p: Point2::new(dot(*p, u), dot(*p, v)), i: i as u32 }).collect();
    let t = DelaunayTriangulation::<Pt>::bulk_load(pts).map_err(|_| TriangulateError::Degenerate)?;
    let limit = max_edge * spacing;
    let mut faces = Vec::new();
    let mut dropped = 0;
    for f in t.inner_faces() {
        let [a, b, c] = f.vertices().map(|h| h.data().i);
        let (pa, pb, pc) = (points[a as usize], points[b as usize], points[c as usize]);
        let long = norm(sub(pa, pb)).max(norm(sub(pb, pc))).max(norm(sub(pc, pa))) > limit;
        // Steeper than 85° to the view: a wall seen edge-on, or a jump.
        let nrm = normalize(cross(sub(pb, pa), sub(pc, pa)));
        if long || dot(nrm, d).abs() < 5f64.to_radians().sin() {
            dropped += 1;
            continue;
        }
        faces.push([a, b, c]);
    }
    if faces.is_empty() {
        return Err(TriangulateError::Degenerate);
    }
    // Which way the sensor looked is not determined by the overlaps (d and
    // −d overlap alike). The part is seen from outside, and a solid's
    // outside is convex on balance (∫H dA > 0): orient so that the
    // length-weighted signed dihedral angles, the discrete ∫H, are positive.
    let h = integrated_mean_curvature(points, &faces);
    if h < 0.0 {
        for f in faces.iter_mut() {
            f.swap(1, 2);
        }
        d = scale(d, -1.0);
    }
    Ok(ScanMesh { faces, view: d, spacing, overlaps: overlap_count, dropped })
}

/// Σ over interior edges of length × signed dihedral angle (positive convex),
/// for triangles counter-clockwise about their normals.
fn integrated_mean_curvature(points: &[V3], faces: &[[u32; 3]]) -> f64 {
    let mut edges: rustc_hash::FxHashMap<(u32, u32), (usize, u32)> = Default::default();
    let normal = |f: &[u32; 3]| normalize(cross(sub(points[f[1] as usize], points[f[0] as usize]), sub(points[f[2] as usize], points[f[0] as usize])));
    let mut total = 0.0;
    for (k, f) in faces.iter().enumerate() {
        for j in 0..3 {
            let (a, b, far) = (f[j], f[(j + 1) % 3], f[(j + 2) % 3]);
            let key = (a.min(b), a.max(b));
            match edges.remove(&key) {
                None => {
                    edges.insert(key, (k, far));
                }
                Some((g, _)) => {
                    let (n1, n2) = (normal(f), normal(&faces[g]));
                    let beta = angle(n1, n2);
                    // The other face's far vertex below this face's plane: convex.
                    let other_far = faces[g].iter().copied().find(|&v| v != a && v != b).unwrap_or(far);
                    let below = dot(sub(points[other_far as usize], points[a as usize]), n1) < 0.0;
                    total += norm(sub(points[a as usize], points[b as usize])) * if below { beta } else { -beta };
                }
            }
        }
    }
    total
}
