//! Nearest-neighbour search over 3D points: the only file that names kiddo.
//! An immutable, balanced k-d tree over a point slice; items are the
//! points' indices. Distances returned are squared Euclidean.
//!
//! The tree splits along the axes of a fixed oblique frame, not the input
//! frame. Parts in their CAD or machine frame have large faces normal to
//! the input axes, and an axis-aligned split then cuts a face into slabs
//! that a query near it must all visit: measured on 100,000 samples of the
//! pump cover's CAD mesh in its own frame, the 17 nearest points took
//! 5.2 µs a query on an input-frame tree and 2.4 µs on a turned one.
//! Distances are the tree's, in its frame: they differ from the input
//! frame's by rounding only, and the same point turned twice is the same
//! point (a scan onto itself is at 0). The one-leaf search
//! (`nearest_approx`), whose answer depends on the leaves, keeps a tree in
//! the input frame (see there).
//!
//! The exact searches (`nearest`, `nearest_within`, `nearest_k`) ask a
//! uniform grid over the same points first (`grid_nearest_k`), which
//! answers only what it can vouch for, and the tree the rest: the same
//! answers (the grid's distances are the tree's, computed alike; only the
//! choice among points at equal distances may differ), at a fraction of
//! the cost near the points. Measured on the 100,000-point pair of
//! `registration_scale`, one thread: 0.854 / 0.858 s against 0.926 / 0.890 s
//! (docs/registration-log.md, session 30).
//!
//! Both trees are built over the points in Morton order and map kiddo's
//! items back to input indices (`item`): kiddo's build partitions an index
//! array by coordinates read through it, one cache miss a read for points
//! in random order (measured on a million area-uniform samples of the pump
//! cover, in the random order they are drawn in: 0.64–0.68 s a tree in that
//! order, 0.23 s in Morton order). The splits are medians, so the exact
//! searches answer as before but for points at equal distances; where
//! coordinates tie at a split (samples of a CAD mesh's axis-aligned faces)
//! the leaves, and so the one-leaf search's answers, may differ.

use std::num::NonZero;
use std::sync::OnceLock;

use kiddo::SquaredEuclidean;

use super::grid_nearest_k::NearestKGrid;
use super::morton_order::morton_order;
use super::vec3::V3;

/// A k-d tree over `#P` points (indices into the slice it was built from).
pub struct KdTree {
    /// Over the points turned by `OBLIQUE`.
    tree: kiddo::ImmutableKdTree<f64, 3>,
    /// Over the points as given, built on the first one-leaf search.
    input_frame: OnceLock<kiddo::ImmutableKdTree<f64, 3>>,
    /// The points in Morton order (`#P`), for `input_frame`. (Not for
    /// distances: reading them at every answer, in input order, cost a
    /// cache miss a point and made a million-point registration 20 %
    /// slower.)
    points: Vec<V3>,
    /// `#P`: the input index of the trees' `k`-th point.
    item: Vec<u32>,
    /// The grid that answers the exact searches first, for sets of
    /// `GRID_MIN` points or more: built on the first search that asks for
    /// it; None where no grid could be built.
    grid: OnceLock<Option<NearestKGrid>>,
}

/// Below this many points the tree alone answers.
const GRID_MIN: usize = 4096;

/// The grid's cells are sized for this many nearest points (the local
/// shape's 16 neighbours and the point itself), and queries for more than
/// `GRID_K_MAX` go to the tree at once.
const GRID_K: usize = 17;
const GRID_K_MAX: usize = 2 * GRID_K;

/// The cell edge over the median distance of a point's `GRID_K`-th
/// nearest point.
const GRID_CELL: f64 = 1.3;

/// A rotation by about 51.6° about (0.3, −0.5, 0.7): no input axis or
/// coordinate plane stays near an axis or plane of the tree's frame.
const OBLIQUE: [[f64; 3]; 3] = oblique();

const fn oblique() -> [[f64; 3]; 3] {
    let (c, s) = (0.6216099682706644, 0.7833269096274834);
    let n = 0.9110433579144299; // |(0.3, -0.5, 0.7)|
    let (x, y, z) = (0.3 / n, -0.5 / n, 0.7 / n);
    let k = 1.0 - c;
    [[c + x * x * k, x * y * k - z * s, x * z * k + y * s], [y * x * k + z * s, c + y * y * k, y * z * k - x * s], [z * x * k - y * s, z * y * k + x * s, c + z * z * k]]
}

/// `p` in the tree's frame.
#[inline]
fn turn(p: &V3) -> V3 {
    let r = &OBLIQUE;
    [r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2], r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2], r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2]]
}

impl KdTree {
    /// Builds the tree; the points must be finite (a `PointCloud` or a
    /// `Mesh` guarantees it).
    pub fn build(points: &[V3]) -> Self {
        let item = morton_order(points);
        let sorted: Vec<V3> = item.iter().map(|&i| points[i as usize]).collect();
        KdTree { item, ..Self::build_ordered(&sorted) }
    }

    /// [`build`](Self::build) for points already in a spatially coherent
    /// order (Morton order, or any rigid motion of a set in it): built in
    /// the order given.
    pub fn build_ordered(points: &[V3]) -> Self {
        let turned: Vec<V3> = points.iter().map(turn).collect();
        KdTree { tree: kiddo::ImmutableKdTree::new_from_slice(&turned), input_frame: OnceLock::new(), points: points.to_vec(), item: (0..points.len() as u32).collect(), grid: OnceLock::new() }
    }

    /// The input index of a tree item.
    #[inline]
    fn input(&self, item: u64) -> u32 {
        self.item[item as usize]
    }

    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The nearest point to `q`: (index, squared distance).
    #[inline]
    pub fn nearest(&self, q: &V3) -> (u32, f64) {
        let t = turn(q);
        if let Some(Some(hit)) = self.grid().and_then(|g| g.nearest_within(&t, f64::INFINITY).known()) {
            return hit;
        }
        let n = self.tree.nearest_one::<SquaredEuclidean>(&t);
        (self.input(n.item), n.distance)
    }

    /// A near point to `q`, not always the nearest: the best of the one
    /// leaf `q` falls in (no backtracking). For the coarse stages, whose
    /// poses the exact fine step refines anyway. On a tree in the input
    /// frame: which near point this returns depends on the leaves, and the
    /// coarse step's choice between a near-symmetric part's two poses
    /// (residuals 1.5 % apart) depends on these answers; on the oblique
    /// tree the pump cover's views 2 → 3 went to the twin
    /// (docs/registration-log.md, *The oblique tree, landed*).
    #[inline]
    pub fn nearest_approx(&self, q: &V3) -> (u32, f64) {
        let tree = self.input_frame.get_or_init(|| kiddo::ImmutableKdTree::new_from_slice(&self.points));
        let n = tree.approx_nearest_one::<SquaredEuclidean>(q);
        // When the query's leaf holds no point, kiddo answers (item 0,
        // f64::MAX): a pair with point 0 that the first, unbounded, pairing
        // of an ICP would keep. Its trees can leave leaves empty (met in
        // `kdtree_on_axis_aligned_faces_matches_a_brute_force_scan`, and by
        // scan view 1 onto the CAD mesh's samples); the exact search answers.
        if n.distance == f64::MAX {
            return self.nearest(q);
        }
        (self.input(n.item), n.distance)
    }

    /// The nearest point within squared distance `r2` of `q`, if any. Much
    /// cheaper than [`nearest`](Self::nearest) for a query far from every
    /// point (a misaligned scene): the search never leaves the ball.
    ///
    /// Two stages, because kiddo's bounded search (`nearest_n_within`, a
    /// heap and a returned `Vec` per query) costs several times its
    /// `nearest_one`: when the leaf `q` falls in holds a point within the
    /// ball, the nearest point is within it too, and the unbounded exact
    /// search (which visits that leaf first) answers; only otherwise does
    /// the bounded search run. Same answer either way.
    #[inline]
    pub fn nearest_within(&self, q: &V3, r2: f64) -> Option<(u32, f64)> {
        const ONE: NonZero<usize> = NonZero::new(1).unwrap();
        if self.is_empty() {
            return None;
        }
        let t = &turn(q);
        if let Some(answer) = self.grid().and_then(|g| g.nearest_within(t, r2).known()) {
            return answer;
        }
        if self.tree.approx_nearest_one::<SquaredEuclidean>(t).distance <= r2 {
            let n = self.tree.nearest_one::<SquaredEuclidean>(t);
            return Some((self.input(n.item), n.distance));
        }
        self.tree.nearest_n_within::<SquaredEuclidean>(t, r2, ONE, false).first().map(|n| (self.input(n.item), n.distance))
    }

    /// [`nearest_within`](Self::nearest_within), the same answer, for a
    /// query whose point was `last_d2` from its nearest point in a previous
    /// search (an ICP's last pairing). When that was within the ball, the
    /// point almost surely still is (the pose moves little between
    /// pairings), so the exact search runs at once: the one-leaf probe that
    /// protects far queries from a long unbounded search would only repeat
    /// its first descent (measured at a million points near the model: the
    /// probe alone took half of `nearest_within`'s time).
    #[inline]
    pub fn nearest_within_hinted(&self, q: &V3, r2: f64, last_d2: f32) -> Option<(u32, f64)> {
        if (last_d2 as f64) <= r2 {
            let t = turn(q);
            // (Only for a query that was within a cell of its nearest
            // point: farther ones seldom find it in the cells around them.)
            if let Some(answer) = self.grid().filter(|g| (last_d2 as f64) <= g.cell() * g.cell()).and_then(|g| g.nearest_within(&t, r2).known()) {
                return answer;
            }
            let n = self.tree.nearest_one::<SquaredEuclidean>(&t);
            Some((self.input(n.item), n.distance)).filter(|hit| hit.1 <= r2)
        } else {
            self.nearest_within(q, r2)
        }
    }

    /// The `k` nearest points to `q`, nearest first, into `out`.
    pub fn nearest_k(&self, q: &V3, k: usize, out: &mut Vec<(u32, f64)>) {
        out.clear();
        let Some(k) = NonZero::new(k.min(self.len())) else { return };
        let t = turn(q);
        if k.get() <= GRID_K_MAX {
            if let Some(grid) = self.grid() {
                if grid.nearest_k(&t, k.get(), out) {
                    return;
                }
                out.clear();
            }
        }
        out.extend(self.tree.nearest_n::<SquaredEuclidean>(&t, k).into_iter().map(|n| (self.input(n.item), n.distance)));
    }

    /// The grid, built on first use, over the points in the tree's frame
    /// (so its squared distances are the tree's to the bit).
    #[inline]
    fn grid(&self) -> Option<&NearestKGrid> {
        if self.len() < GRID_MIN {
            return None;
        }
        self.grid.get_or_init(|| self.build_grid()).as_ref()
    }

    /// Its cell edge is `GRID_CELL` times the median distance of the
    /// `GRID_K`-th nearest point of 255 points spread over the set (in
    /// Morton order, so a stride spreads them).
    fn build_grid(&self) -> Option<NearestKGrid> {
        let k = NonZero::new(GRID_K.min(self.len()))?;
        let step = (self.len() / 255).max(1);
        let mut reach: Vec<f64> = self.points.iter().step_by(step).filter_map(|p| self.tree.nearest_n::<SquaredEuclidean>(&turn(p), k).last().map(|n| n.distance.sqrt())).collect();
        let mid = reach.len() / 2;
        let (_, median, _) = reach.select_nth_unstable_by(mid, f64::total_cmp);
        let turned: Vec<V3> = self.points.iter().map(turn).collect();
        NearestKGrid::build(&turned, &self.item, GRID_CELL * *median)
    }

    /// The `k` nearest points within squared distance `r2` of `q`, nearest
    /// first, into `out` (fewer when the ball holds fewer).
    pub fn nearest_k_within(&self, q: &V3, k: usize, r2: f64, out: &mut Vec<(u32, f64)>) {
        out.clear();
        let Some(k) = NonZero::new(k.min(self.len())) else { return };
        out.extend(self.tree.nearest_n_within::<SquaredEuclidean>(&turn(q), r2, k, true).into_iter().map(|n| (self.input(n.item), n.distance)));
    }

    /// Every point within squared distance `r2` of `q`, into `out` (unsorted).
    pub fn within(&self, q: &V3, r2: f64, out: &mut Vec<(u32, f64)>) {
        out.clear();
        out.extend(self.tree.within_unsorted::<SquaredEuclidean>(&turn(q), r2).into_iter().map(|n| (self.input(n.item), n.distance)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The case the oblique frame is for: points on faces normal to the
    /// input axes (a box's, on a 0.5 grid, so distances tie), queries near
    /// them. Every exact answer is at the brute-force distance.
    #[test]
    fn kdtree_on_axis_aligned_faces_matches_a_brute_force_scan() {
        let mut pts: Vec<V3> = Vec::new();
        for i in 0..=20 {
            for j in 0..=20 {
                let (u, v) = (0.5 * i as f64, 0.5 * j as f64);
                pts.extend([[u, v, 0.0], [u, v, 10.0], [u, 0.0, v], [0.0, u, v]]);
            }
        }
        let tree = KdTree::build(&pts);
        let mut rng = crate::geom::mesh::generate::SplitMix(5);
        let mut out = Vec::new();
        for _ in 0..200 {
            let q = [5.0 + 6.0 * rng.symmetric(), 5.0 + 6.0 * rng.symmetric(), 5.0 + 6.0 * rng.symmetric()];
            let d2 = |p: &V3| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
            let mut all: Vec<f64> = pts.iter().map(d2).collect();
            all.sort_by(f64::total_cmp);
            let (i, d) = tree.nearest(&q);
            assert!((d - all[0]).abs() <= 1e-9 * all[0].max(1.0) && (d2(&pts[i as usize]) - d).abs() <= 1e-9 * d.max(1.0), "{q:?}");
            tree.nearest_k(&q, 8, &mut out);
            for (k, &(j, dk)) in out.iter().enumerate() {
                assert!((dk - all[k]).abs() <= 1e-9 * all[k].max(1.0) && (d2(&pts[j as usize]) - dk).abs() <= 1e-9 * dk.max(1.0), "{q:?}: neighbour {k}");
            }
            let (a, ad) = tree.nearest_approx(&q);
            // A real point at its distance, never nearer than the nearest
            // (also when the query's leaf is empty, as some are here).
            assert!(ad >= all[0] * (1.0 - 1e-12) && (d2(&pts[a as usize]) - ad).abs() <= 1e-12 * ad.max(1.0), "{q:?}: one-leaf {a} at {ad}, point at {}, nearest {}", d2(&pts[a as usize]), all[0]);
        }
    }

    /// A set large enough for the grid: a wavy jittered sheet of 6,400
    /// points, queried on it, near it and far from it. Every exact search
    /// gives the brute-force answer, whoever (grid or tree) answers it.
    #[test]
    fn kdtree_with_its_grid_matches_a_brute_force_scan() {
        let mut rng = crate::geom::mesh::generate::SplitMix(7);
        let pts: Vec<V3> = (0..80)
            .flat_map(|i| (0..80).map(move |j| (i, j)))
            .map(|(i, j)| {
                let (x, y) = (0.5 * i as f64 + 0.1 * rng.symmetric(), 0.5 * j as f64 + 0.1 * rng.symmetric());
                [x, y, (x / 3.0).sin() * (y / 5.0).cos()]
            })
            .collect();
        assert!(pts.len() >= GRID_MIN);
        let tree = KdTree::build(&pts);
        let mut out = Vec::new();
        for t in 0..600 {
            let p = pts[(t * 37) % pts.len()];
            let lift = [0.0, 0.05, 0.3, 3.0][t % 4];
            let q = [p[0] + 0.2 * rng.symmetric(), p[1] + 0.2 * rng.symmetric(), p[2] + lift];
            let d2 = |p: &V3| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
            let mut all: Vec<(u32, f64)> = pts.iter().enumerate().map(|(i, p)| (i as u32, d2(p))).collect();
            all.sort_by(|a, b| a.1.total_cmp(&b.1));
            let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.max(1e-300);
            let (i, d) = tree.nearest(&q);
            assert!(close(d, all[0].1) && close(d2(&pts[i as usize]), d), "{q:?}");
            tree.nearest_k(&q, 17, &mut out);
            assert_eq!(out.len(), 17);
            for (k, &(j, dk)) in out.iter().enumerate() {
                assert!(close(dk, all[k].1) && close(d2(&pts[j as usize]), dk), "{q:?}: neighbour {k}");
            }
            for r2 in [0.01, 0.1, 1.0, 100.0] {
                let hit = tree.nearest_within(&q, r2);
                assert_eq!(hit.is_some(), all[0].1 <= r2, "{q:?} r2 {r2}");
                if let Some((j, dj)) = hit {
                    assert!(close(dj, all[0].1) && close(d2(&pts[j as usize]), dj), "{q:?} r2 {r2}");
                }
                for hint in [0.0, 0.01, f32::INFINITY] {
                    assert_eq!(tree.nearest_within_hinted(&q, r2, hint).map(|h| h.1), hit.map(|h| h.1), "{q:?} r2 {r2} hint {hint}");
                }
            }
        }
    }

    #[test]
    fn kdtree_matches_a_brute_force_scan() {
        let mut rng = crate::geom::mesh::generate::SplitMix(3);
        let pts: Vec<V3> = (0..2000).map(|_| [rng.symmetric(), rng.symmetric(), rng.symmetric()]).collect();
        let tree = KdTree::build(&pts);
        let mut out = Vec::new();
        for _ in 0..100 {
            let q = [rng.symmetric(), rng.symmetric(), rng.symmetric()];
            let d2 = |p: &V3| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2);
            let best = (0..pts.len()).min_by(|&a, &b| d2(&pts[a]).total_cmp(&d2(&pts[b]))).unwrap();
            assert_eq!(tree.nearest(&q).0 as usize, best);
            tree.nearest_k(&q, 5, &mut out);
            assert_eq!(out[0].0 as usize, best);
            assert!(out.windows(2).all(|w| w[0].1 <= w[1].1));
            tree.nearest_k_within(&q, 5, 0.04, &mut out);
            let inside: Vec<u32> = {
                let mut all: Vec<(usize, f64)> = (0..pts.len()).map(|i| (i, d2(&pts[i]))).filter(|x| x.1 <= 0.04).collect();
                all.sort_by(|a, b| a.1.total_cmp(&b.1));
                all.iter().take(5).map(|x| x.0 as u32).collect()
            };
            assert_eq!(out.iter().map(|x| x.0).collect::<Vec<_>>(), inside);
            // The approximate nearest is a real point, never nearer than the nearest.
            let (ai, ad) = tree.nearest_approx(&q);
            assert!((d2(&pts[ai as usize]) - ad).abs() < 1e-12 && ad >= d2(&pts[best]) - 1e-15);
            // Both stages: a ball the first leaf usually answers, and one
            // it usually does not (the bounded search then decides).
            for r2 in [0.04, 0.003, 1e-4] {
                let hit = tree.nearest_within(&q, r2);
                let inside = d2(&pts[best]) <= r2;
                assert_eq!(hit.map(|h| h.0 as usize), inside.then_some(best), "r2 {r2}");
                // Whatever the hint, the same answer.
                for hint in [0.0, f32::INFINITY] {
                    assert_eq!(tree.nearest_within_hinted(&q, r2, hint), hit, "r2 {r2}, hint {hint}");
                }
            }
            tree.within(&q, 0.04, &mut out);
            assert_eq!(out.len(), pts.iter().filter(|p| d2(p) <= 0.04).count());
        }
    }
}
