//! Exact nearest and k nearest points through a uniform grid of cubic
//! cells, for queries near dense, evenly spaced points: a scan's own
//! points asking for their 17 nearest to fit a local shape, an ICP pairing
//! a scene point already near the model. The cells around the query's are
//! searched; an answer stands when it lies closer than the nearest face of
//! the cells searched, since no point beyond them can be closer. Otherwise
//! (a sparse neighbourhood, a scan's border, a query far off the points, an
//! overfull cell) the grid says it cannot tell, and the caller asks its
//! k-d tree (`kdtree`, the grid's one user). Knows nothing of what the
//! points are.
//!
//! Why beside the k-d tree: a one-thread profile of the 100,000-point pair
//! of `registration_scale` had kiddo's exact nearest search at about a
//! quarter of the CPU and its k-nearest search (a sorted vector per query,
//! its insertions and moves) at about another fifth
//! (docs/registration-log.md, session 30).

use super::vec3::V3;

/// What [`NearestKGrid::nearest_within`] can tell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Nearest {
    /// The nearest point within the ball: (caller's index, squared distance).
    Found((u32, f64)),
    /// No point lies within the ball.
    NoneWithin,
    /// The grid cannot tell: ask the tree.
    Unknown,
}

impl Nearest {
    /// The search's answer (the nearest point within the ball, or none),
    /// if the grid knows it.
    #[inline]
    pub fn known(self) -> Option<Option<(u32, f64)>> {
        match self {
            Nearest::Found(hit) => Some(Some(hit)),
            Nearest::NoneWithin => Some(None),
            Nearest::Unknown => None,
        }
    }
}

/// A grid over `#P` points. Memory is linear in `#P`: only occupied cells
/// are stored, in an open-addressing table.
pub struct NearestKGrid {
    /// The low corner of cell (0, 0, 0), one cell below the points' box,
    /// so every point's cell and its neighbours have non-negative indices.
    origin: V3,
    /// The cell edge, in input units, and its inverse.
    h: f64,
    inv_h: f64,
    /// Cells along each axis of the points' box (their cells are 1..=dims).
    dims: [i64; 3],
    /// `#P` points, grouped by cell.
    points: Vec<V3>,
    /// `#P`: the caller's index of each of `points`.
    index: Vec<u32>,
    /// Occupied cells: (key, first, end) into `points`; `EMPTY` keys are free slots.
    table: Vec<(u64, u32, u32)>,
    /// 64 − log2(table length), for the multiplicative hash.
    shift: u32,
}

const EMPTY: u64 = u64::MAX;

/// Fibonacci hashing's multiplier (2⁶⁴ / φ).
const HASH: u64 = 0x9E37_79B9_7F4A_7C15;

/// A cell index fits 21 bits; two are kept for the cells around the box.
const AXIS_LIMIT: i64 = (1 << 21) - 2;

/// More candidates than this many times k, or than `CANDIDATES_PER_K` ×
/// `CAP_K_FLOOR` for a smaller k (a cell holding many copies of a point,
/// a cluster far denser than the rest) and the grid gives up: a query then
/// costs at most this much more than the tree's. (The floor, because a
/// grid sized for 17 neighbours holds 60–140 points around a query, and
/// a search for 2 should not give up on them.)
const CANDIDATES_PER_K: usize = 24;
const CAP_K_FLOOR: usize = 16;

/// What an answer must keep clear of the faces of the cells read, as a
/// share of the squared distance to them. A point's cell is computed from
/// (p − origin) / h, whose rounding is below 1e-9 of a cell (the box spans
/// under 2²¹ cells); so a point in another cell may lie that much nearer
/// than the faces say, and this leaves a thousand times that.
const MARGIN: f64 = 1e-6;

/// How much of a cell a point may lie inside a neighbour cell's face and
/// still be assigned to that cell: its rounding is below 1e-9 of a cell
/// (see `MARGIN`), so this leaves a thousand times that.
const FACE_SLACK: f64 = 1e-6;

/// The 26 cells around a cell: the 6 that share a face, the 12 that share
/// an edge, the 8 that share a corner.
const NEIGHBOURS: [[i64; 3]; 26] = neighbours();

const fn neighbours() -> [[i64; 3]; 26] {
    let mut out = [[0i64; 3]; 26];
    let mut n = 0;
    let mut shared = 1;
    while shared <= 3 {
        let mut i = 0;
        while i < 27 {
            let d = [i % 3 - 1, i / 3 % 3 - 1, i / 9 - 1];
            let nonzero = (d[0] != 0) as i64 + (d[1] != 0) as i64 + (d[2] != 0) as i64;
            if nonzero == shared {
                out[n] = d;
                n += 1;
            }
            i += 1;
        }
        shared += 1;
    }
    out
}

#[inline]
fn key(c: [i64; 3]) -> u64 {
    c[0] as u64 | (c[1] as u64) << 21 | (c[2] as u64) << 42
}

/// The table slot a cell's search starts at: the cell's (y, z) row hashed,
/// plus its x index, so that the three cells of a row of the block sit in
/// consecutive slots, mostly in one cache line.
#[inline]
fn home(key: u64, shift: u32, mask: usize) -> usize {
    (((key >> 21).wrapping_mul(HASH) >> shift) as usize).wrapping_add((key & 0x1f_ffff) as usize) & mask
}

impl NearestKGrid {
    /// The grid of cell edge `h` over `points` (finite), whose indices the
    /// answers give as `index[i]` (`#P`). None when `h` is not a positive
    /// finite length or the box spans more than 2²¹ − 2 cells on an axis
    /// (outliers far from the rest): the tree alone answers then.
    pub fn build(points: &[V3], index: &[u32], h: f64) -> Option<Self> {
        if !(h.is_finite() && h > 0.0) || points.is_empty() || index.len() != points.len() || points.len() >= u32::MAX as usize {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
        for p in points {
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
        }
        let inv_h = 1.0 / h;
        let origin = [lo[0] - h, lo[1] - h, lo[2] - h];
        let mut dims = [0i64; 3];
        for a in 0..3 {
            let span = ((hi[a] - origin[a]) * inv_h).floor();
            if !(span.is_finite() && span < AXIS_LIMIT as f64) {
                return None;
            }
            dims[a] = span as i64;
        }
        let grid = NearestKGrid { origin, h, inv_h, dims, points: Vec::new(), index: Vec::new(), table: Vec::new(), shift: 0 };
        // A counting sort by cell, on one thread: the grid is built inside
        // a `OnceLock` that rayon's workers may wait on, and a worker that
        // stole a job of this build could re-enter it. Cells go in the
        // order of their first point, points within a cell in input order:
        // points given in a spatially coherent order (the tree's Morton
        // order) keep neighbouring cells near each other in memory.
        // (Per point: one key, one hash probe and one scatter.)
        // Each point's cell, numbered in order of first appearance, through
        // a table sized for the worst case (every point its own cell);
        // `cells` holds each cell's key and point count.
        let (cell_of_point, cells) = {
            let bits = (2 * points.len()).next_power_of_two().trailing_zeros().max(4);
            let mut ids = vec![(EMPTY, 0u32); 1 << bits];
            let mask = ids.len() - 1;
            let mut cells: Vec<(u64, u32)> = Vec::new();
            let cell_of_point: Vec<u32> = points
                .iter()
                .map(|p| {
                    let k = key(grid.cell_of(p));
                    let mut slot = (k.wrapping_mul(HASH) >> (64 - bits)) as usize;
                    while ids[slot].0 != EMPTY && ids[slot].0 != k {
                        slot = (slot + 1) & mask;
                    }
                    if ids[slot].0 == EMPTY {
                        ids[slot] = (k, cells.len() as u32);
                        cells.push((k, 0));
                    }
                    cells[ids[slot].1 as usize].1 += 1;
                    ids[slot].1
                })
                .collect();
            (cell_of_point, cells)
        };
        // (key, first, end) of each cell's run in the sorted points.
        let mut start = 0u32;
        let runs: Vec<(u64, u32, u32)> = cells
            .iter()
            .map(|&(k, n)| {
                start += n;
                (k, start - n, start)
            })
            .collect();
        let mut fill: Vec<u32> = runs.iter().map(|r| r.1).collect();
        let mut sorted = vec![[0.0; 3]; points.len()];
        let mut order = vec![0u32; points.len()];
        for (i, &c) in cell_of_point.iter().enumerate() {
            let at = fill[c as usize] as usize;
            sorted[at] = points[i];
            order[at] = index[i];
            fill[c as usize] += 1;
        }
        // The lookup table, sized for the occupied cells only, so that it
        // stays in cache (sized for the points, 4 MB at 100,000 points, a
        // neighbour lookup was a cache miss).
        let bits = (2 * runs.len()).next_power_of_two().trailing_zeros().max(4);
        let mut table = vec![(EMPTY, 0u32, 0u32); 1 << bits];
        let shift = 64 - bits;
        let mask = table.len() - 1;
        for run in runs {
            let mut slot = home(run.0, shift, mask);
            while table[slot].0 != EMPTY {
                slot = (slot + 1) & mask;
            }
            table[slot] = run;
        }
        Some(NearestKGrid { points: sorted, index: order, table, shift, ..grid })
    }

    /// `p` in cell units, (p − origin) / h. Points and queries both go
    /// through this one formula, so their cells agree (the answers' proof
    /// rests on it).
    #[inline]
    fn in_cells(&self, p: &V3) -> V3 {
        [(p[0] - self.origin[0]) * self.inv_h, (p[1] - self.origin[1]) * self.inv_h, (p[2] - self.origin[2]) * self.inv_h]
    }

    /// The cell holding `p`, unchecked (the caller checks the range).
    #[inline]
    fn cell_of(&self, p: &V3) -> [i64; 3] {
        self.in_cells(p).map(|x| x.floor() as i64)
    }

    /// A query in cell units, and its cell, when that cell is one of the
    /// points' (so its neighbours are indexed too); None otherwise, and for
    /// a NaN, which fails every comparison.
    #[inline]
    fn locate(&self, q: &V3) -> Option<(V3, [i64; 3])> {
        let f = self.in_cells(q);
        (0..3).all(|a| f[a] >= 1.0 && f[a] < (self.dims[a] + 1) as f64).then(|| (f, f.map(|x| x.floor() as i64)))
    }

    /// The run of `points` in the cell of `key`, if occupied.
    #[inline]
    fn run(&self, key: u64) -> Option<(usize, usize)> {
        let mask = self.table.len() - 1;
        let mut slot = home(key, self.shift, mask);
        loop {
            let (k, first, end) = self.table[slot];
            if k == key {
                return Some((first as usize, end as usize));
            }
            if k == EMPTY {
                return None;
            }
            slot = (slot + 1) & mask;
        }
    }

    /// The `k` (≥ 1) nearest points to `q` as (caller's index, squared
    /// distance), nearest first and, at equal distances, lower index first,
    /// into `out`; true when they are certainly the set's `k` nearest,
    /// false (and `out` unspecified) when the grid cannot tell.
    pub fn nearest_k(&self, q: &V3, k: usize, out: &mut Vec<(u32, f64)>) -> bool {
        out.clear();
        let Some((f, c)) = self.locate(q).filter(|_| k > 0) else { return false };
        // The distance from q to the block's nearest face: every point
        // outside the block is at least this far. (In cell units, as the
        // cells were assigned, not from the origin's coordinates: far from
        // the coordinates' zero those would round by more than the margin.)
        let mut reach = f64::INFINITY;
        for a in 0..3 {
            reach = reach.min(f[a] - (c[a] - 1) as f64).min((c[a] + 2) as f64 - f[a]);
        }
        let reach = reach * self.h;
        let cap = CANDIDATES_PER_K * k.max(CAP_K_FLOOR);
        // Only points inside the ball of radius `reach` can be an answer
        // the grid vouches for (see the end), so only they are kept.
        let limit = reach * reach * (1.0 - MARGIN);
        // `out` is kept as the k nearest so far, sorted by (distance,
        // index): a candidate that beats the k-th is inserted in place.
        // (Collecting every point in the ball and selecting the k nearest
        // after, as before, cost 4.7k of a query's 8.8k instructions,
        // most of it the selection: session 31.) Cells are scanned own cell
        // first, then faces, edges, corners, so the k-th tightens early.
        // The order of a scan changes the cost only: the answer is the k
        // least by a total order.
        let less = |a: &(u32, f64), b: &(u32, f64)| a.1 < b.1 || (a.1 == b.1 && a.0 < b.0);
        // A neighbour cell none of whose points can enter is not read: all
        // lie outside the ball, or farther than the k-th so far once there
        // are k (strictly, so none ties it). It saves little: 1.6 % of this
        // search's instructions at 100,000 points (session 34), since a
        // point's 17 nearest reach about 0.77 of a cell and few occupied
        // cells lie beyond them.
        let gaps = self.face_gaps(&f, &c);
        let mut scanned = 0;
        for d in std::iter::once(&[0i64; 3]).chain(NEIGHBOURS.iter()) {
            let gap2 = gaps[0][(d[0] + 1) as usize] + gaps[1][(d[1] + 1) as usize] + gaps[2][(d[2] + 1) as usize];
            if gap2 >= limit || (out.len() == k && gap2 > out[k - 1].1) {
                continue;
            }
            let Some((first, end)) = self.run(key([c[0] + d[0], c[1] + d[1], c[2] + d[2]])) else { continue };
            scanned += end - first;
            if scanned > cap {
                return false;
            }
            for j in first..end {
                let p = &self.points[j];
                let e = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                let d2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
                if d2 >= limit {
                    continue;
                }
                let hit = (self.index[j], d2);
                if out.len() == k {
                    if !less(&hit, &out[k - 1]) {
                        continue;
                    }
                    out.pop();
                }
                let mut at = out.len();
                out.push(hit);
                while at > 0 && less(&hit, &out[at - 1]) {
                    out[at] = out[at - 1];
                    at -= 1;
                }
                out[at] = hit;
            }
        }
        // Every kept point lies strictly inside the ball, by `MARGIN`: a
        // point of a cell outside the block could otherwise tie the k-th.
        out.len() == k
    }

    /// The nearest point to `q` within squared distance `r2` (may be
    /// infinite), as (caller's index, squared distance), when the grid can
    /// vouch for the answer. Its own cell first, then the neighbours nearer
    /// than the best so far. At equal distances the lower index wins.
    pub fn nearest_within(&self, q: &V3, r2: f64) -> Nearest {
        let Some((f, c)) = self.locate(q) else { return Nearest::Unknown };
        // Per axis, q's distance to the low and the high face of its cell.
        let low = [(f[0] - c[0] as f64) * self.h, (f[1] - c[1] as f64) * self.h, (f[2] - c[2] as f64) * self.h];
        let high = [self.h - low[0], self.h - low[1], self.h - low[2]];
        // Every point outside q's cell is farther than `inner`, and every
        // point outside the 3 × 3 × 3 block farther than `inner` + h.
        let inner = low[0].min(low[1]).min(low[2]).min(high[0]).min(high[1]).min(high[2]);
        let mut best = (u32::MAX, f64::INFINITY);
        let scan = |first: usize, end: usize, best: &mut (u32, f64)| {
            for j in first..end {
                let p = &self.points[j];
                let d = [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
                let d2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if d2 < best.1 || (d2 == best.1 && self.index[j] < best.0) {
                    *best = (self.index[j], d2);
                }
            }
        };
        if let Some((first, end)) = self.run(key(c)) {
            scan(first, end, &mut best);
        }
        // (Clear of the faces by `MARGIN`.)
        let vouched = |best: &(u32, f64), reach: f64| {
            let r = reach * reach * (1.0 - MARGIN);
            if best.1 < r {
                Some(if best.1 <= r2 { Nearest::Found(*best) } else { Nearest::NoneWithin })
            } else if r2 < r {
                Some(Nearest::NoneWithin)
            } else {
                None
            }
        };
        if let Some(answer) = vouched(&best, inner) {
            return answer;
        }
        // An empty cell whose six face neighbours are empty too: q is far
        // from the points (or in a hole), where the tree is quicker than
        // the other 20 lookups.
        if best.1 == f64::INFINITY && NEIGHBOURS[..6].iter().all(|d| self.run(key([c[0] + d[0], c[1] + d[1], c[2] + d[2]])).is_none()) {
            return Nearest::Unknown;
        }
        // Faces, then edges, then corners, each only if its box is nearer
        // than the best so far (or than the ball): the near boxes first, so
        // that the best found there rules the far ones out.
        let gaps = self.face_gaps(&f, &c);
        for d in &NEIGHBOURS {
            let gap2 = gaps[0][(d[0] + 1) as usize] + gaps[1][(d[1] + 1) as usize] + gaps[2][(d[2] + 1) as usize];
            if gap2 > best.1.min(r2) {
                continue;
            }
            if let Some((first, end)) = self.run(key([c[0] + d[0], c[1] + d[1], c[2] + d[2]])) {
                scan(first, end, &mut best);
            }
        }
        vouched(&best, inner + self.h).unwrap_or(Nearest::Unknown)
    }

    /// Per axis, a lower bound on the squared distance from q (`f` in cell
    /// units, in cell `c`) to any point of the cell below, of q's own (0)
    /// and of the one above: q's gap to that face, less `FACE_SLACK` of a
    /// cell for the rounding of the points' cells, so that a cell whose
    /// bound exceeds a distance surely holds no point nearer (a gap taken
    /// as exact could skip a point nearer by a rounding, and an exact
    /// search must not). Summed over a neighbour's three offsets, the
    /// bound for that neighbour (a table, not a match per neighbour and
    /// axis: that match was the most expensive line of the search).
    #[inline]
    fn face_gaps(&self, f: &V3, c: &[i64; 3]) -> [[f64; 3]; 3] {
        let gap = |g: f64| {
            let g = (g - FACE_SLACK).max(0.0) * self.h;
            g * g
        };
        let axis = |a: usize| {
            let low = f[a] - c[a] as f64;
            [gap(low), 0.0, gap(1.0 - low)]
        };
        [axis(0), axis(1), axis(2)]
    }

    /// The cell edge, in input units.
    pub fn cell(&self) -> f64 {
        self.h
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// k nearest by a full scan, in the grid's order.
    fn brute(points: &[V3], q: &V3, k: usize) -> Vec<(u32, f64)> {
        let mut all: Vec<(u32, f64)> = points.iter().enumerate().map(|(i, p)| (i as u32, (0..3).map(|a| (p[a] - q[a]).powi(2)).sum())).collect();
        all.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        all.truncate(k);
        all
    }

    /// A wavy sheet sampled on a jittered grid, with a sparse corner.
    fn sheet() -> Vec<V3> {
        let mut s = 12345u64;
        let mut rnd = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut pts = Vec::new();
        for i in 0..80 {
            for j in 0..60 {
                let (x, y) = (i as f64 + 0.3 * rnd(), j as f64 + 0.3 * rnd());
                if x > 60.0 && y > 40.0 && rnd() < 0.8 {
                    continue;
                }
                pts.push([x, y, 3.0 * (x / 9.0).sin() * (y / 7.0).cos()]);
            }
        }
        pts
    }

    /// Queries: every 7th point, the same lifted off the sheet by 0.3 and
    /// by 2, and a few far off or not numbers.
    fn queries(points: &[V3]) -> Vec<V3> {
        let mut q: Vec<V3> = points.iter().step_by(7).copied().collect();
        q.extend(points.iter().step_by(11).map(|p| [p[0], p[1], p[2] + 0.3]));
        q.extend(points.iter().step_by(13).map(|p| [p[0], p[1], p[2] + 2.0]));
        q.extend([[40.5, 30.5, 10.0], [-5.0, 0.0, 0.0], [200.0, 1.0, 1.0], [f64::NAN, 1.0, 1.0]]);
        q
    }

    /// The grid of edge `h` over `points`, indexed in reverse (so the
    /// answers' indices are the caller's, not the grid's), against a full
    /// scan: each k-nearest answer given must be the scan's, and at least
    /// `share` of the queries must be answered.
    fn check(points: &[V3], h: f64, k: usize, share: f64) {
        let n = points.len() as u32;
        let index: Vec<u32> = (0..n).map(|i| n - 1 - i).collect();
        let as_given: Vec<V3> = (0..n).map(|i| points[(n - 1 - i) as usize]).collect();
        let grid = NearestKGrid::build(&as_given, &index, h).expect("grid");
        let qs = queries(points);
        let mut out = Vec::new();
        let mut answered = 0;
        for q in &qs {
            if grid.nearest_k(q, k, &mut out) {
                assert_eq!(out, brute(points, q, k), "h {h} k {k} query {q:?}");
                answered += 1;
            }
        }
        assert!(answered as f64 >= share * qs.len() as f64, "h {h} k {k}: {answered} of {}", qs.len());
        // (The NaN and the two far queries are never answered.)
        assert!(answered + 3 <= qs.len(), "h {h} k {k}");
    }

    #[test]
    fn grid_nearest_k_is_the_brute_force_k_nearest_when_it_answers() {
        let pts = sheet();
        for (h, k, share) in [(2.5, 17, 0.6), (1.0, 17, 0.0), (4.0, 5, 0.6), (3.0, 40, 0.0), (2.0, 5, 0.6), (2.5, 2, 0.6)] {
            check(&pts, h, k, share);
        }
    }

    #[test]
    fn grid_nearest_k_far_from_the_coordinates_zero() {
        // A part in a machine frame a million kilometres off (in mm): the
        // cells' faces computed from the origin's coordinates would round
        // by 1e-7, a tenth of a thousandth of a cell here.
        let pts: Vec<V3> = sheet().iter().map(|p| [p[0] + 1e12, p[1] - 3e11, p[2] + 5e11]).collect();
        check(&pts, 2.5, 17, 0.6);
    }

    #[test]
    fn grid_nearest_k_breaks_ties_by_index() {
        // A lattice: many neighbours at equal distances.
        let pts: Vec<V3> = (0..40).flat_map(|i| (0..40).map(move |j| [i as f64, j as f64, 0.0])).collect();
        check(&pts, 2.5, 17, 0.5);
    }

    /// The nearest point within `r2` by a full scan.
    fn brute_within(points: &[V3], q: &V3, r2: f64) -> Option<(u32, f64)> {
        brute(points, q, 1).into_iter().next().filter(|n| n.1 <= r2)
    }

    #[test]
    fn grid_nearest_within_is_the_brute_force_nearest_when_it_answers() {
        // The sheet, a lattice (ties at every distance), and the sheet in a
        // frame far from the coordinates' zero (cells' faces rounded).
        let far: Vec<V3> = sheet().iter().map(|p| [p[0] + 1e12, p[1] - 3e11, p[2] + 5e11]).collect();
        for pts in [sheet(), (0..40).flat_map(|i| (0..40).map(move |j| [i as f64, j as f64, 0.0])).collect(), far] {
            let index: Vec<u32> = (0..pts.len() as u32).collect();
            let grid = NearestKGrid::build(&pts, &index, 2.0).unwrap();
            let qs = queries(&pts);
            for r2 in [0.01, 0.25, 1.0, 9.0, 100.0, f64::INFINITY] {
                let mut told = 0;
                for q in &qs {
                    match grid.nearest_within(q, r2) {
                        Nearest::Found(hit) => assert_eq!(Some(hit), brute_within(&pts, q, r2), "r2 {r2} query {q:?}"),
                        Nearest::NoneWithin => assert_eq!(None, brute_within(&pts, q, r2), "r2 {r2} query {q:?}"),
                        Nearest::Unknown => continue,
                    }
                    told += 1;
                }
                assert!(told * 2 > qs.len(), "r2 {r2}: {told} of {}", qs.len());
            }
        }
    }

    #[test]
    fn neighbours_are_the_26_cells_around_faces_first() {
        let mut all: Vec<[i64; 3]> = NEIGHBOURS.to_vec();
        let shared = |d: &[i64; 3]| d.iter().filter(|&&x| x != 0).count();
        assert!(NEIGHBOURS.windows(2).all(|w| shared(&w[0]) <= shared(&w[1])));
        assert_eq!(NEIGHBOURS.iter().map(shared).collect::<Vec<_>>().iter().filter(|&&s| s == 1).count(), 6);
        all.sort();
        all.dedup();
        assert_eq!(all.len(), 26);
        assert!(all.iter().all(|d| d.iter().all(|x| (-1..=1).contains(x)) && *d != [0, 0, 0]));
    }

    #[test]
    fn grid_nearest_k_gives_up_on_an_overfull_cell() {
        let mut pts = sheet();
        pts.extend(std::iter::repeat_n([10.2, 10.2, 3.0 * (10.2f64 / 9.0).sin() * (10.2f64 / 7.0).cos()], 1000));
        let index: Vec<u32> = (0..pts.len() as u32).collect();
        let grid = NearestKGrid::build(&pts, &index, 2.5).unwrap();
        let mut out = Vec::new();
        assert!(!grid.nearest_k(&[10.0, 10.0, 1.0], 17, &mut out));
    }

    #[test]
    fn grid_nearest_k_refuses_boxes_it_cannot_index() {
        let pts = [[0.0, 0.0, 0.0], [1e9, 0.0, 0.0]];
        assert!(NearestKGrid::build(&pts, &[0, 1], 1e-3).is_none());
        assert!(NearestKGrid::build(&pts, &[0, 1], f64::NAN).is_none());
        assert!(NearestKGrid::build(&pts, &[0, 1], 0.0).is_none());
    }
}
