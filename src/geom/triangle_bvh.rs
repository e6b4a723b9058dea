//! A bounding-volume hierarchy over a triangle soup, for the two queries
//! planning asks of a workpiece mesh: the first hit of a ray (visibility,
//! free space along a normal) and "is any triangle closer than r to this
//! segment" (a capsule — a stylus, a sensor body — against the part).
//!
//! Median split on the longest axis of the centroids' box, leaves of at most
//! 4 triangles: O(n log n) to build, about O(log n) a query on meshes whose
//! triangles are of similar size. parry3d does this too, but its 0.31 API
//! speaks glam types; these 200 lines keep one vector type in the kernel.

use super::distance_segment_triangle::{distance_segment_triangle, ray_triangle};
use super::vec3::V3;

const LEAF: usize = 4;

#[derive(Debug, Clone, Copy)]
struct Aabb {
    lo: V3,
    hi: V3,
}

impl Aabb {
    fn empty() -> Self {
        Aabb { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3] }
    }
    fn grow(&mut self, p: V3) {
        for k in 0..3 {
            self.lo[k] = self.lo[k].min(p[k]);
            self.hi[k] = self.hi[k].max(p[k]);
        }
    }
    fn union(a: &Aabb, b: &Aabb) -> Aabb {
        let mut c = *a;
        c.grow(b.lo);
        c.grow(b.hi);
        c
    }
    /// Squared distance from the box to segment `a`–`b`, a lower bound
    /// (distance from the box to the segment's own box).
    fn distance2_to_box(&self, lo: V3, hi: V3) -> f64 {
        let mut d2 = 0.0;
        for k in 0..3 {
            let gap = (lo[k] - self.hi[k]).max(self.lo[k] - hi[k]).max(0.0);
            d2 += gap * gap;
        }
        d2
    }
    /// Entry parameter of the ray into the box within [0, tmax], if any (slabs).
    fn ray_entry(&self, o: V3, inv_d: V3, tmax: f64) -> Option<f64> {
        let (mut t0, mut t1) = (0.0f64, tmax);
        for k in 0..3 {
            let a = (self.lo[k] - o[k]) * inv_d[k];
            let b = (self.hi[k] - o[k]) * inv_d[k];
            let (a, b) = if a <= b { (a, b) } else { (b, a) };
            // NaN (0 · ∞ when the origin lies on a slab plane) keeps the slab open.
            if a > t0 {
                t0 = a;
            }
            if b < t1 {
                t1 = b;
            }
            if t0 > t1 {
                return None;
            }
        }
        Some(t0)
    }
}

#[derive(Debug, Clone)]
enum Node {
    Leaf { bbox: Aabb, start: u32, end: u32 },
    Inner { bbox: Aabb, left: u32, right: u32 },
}

impl Node {
    fn bbox(&self) -> &Aabb {
        match self {
            Node::Leaf { bbox, .. } | Node::Inner { bbox, .. } => bbox,
        }
    }
}

/// Triangles (#T × 3 corners, in the mesh's frame and units) under a BVH.
#[derive(Debug, Clone)]
pub struct TriangleBvh {
    tris: Vec<[V3; 3]>,
    /// Input index of each triangle in `tris` order.
    order: Vec<u32>,
    nodes: Vec<Node>,
}

impl TriangleBvh {
    /// Builds the hierarchy over `triangles` (any order; degenerate ones are kept and never hit).
    pub fn new(triangles: &[[V3; 3]]) -> Self {
        let mut idx: Vec<u32> = (0..triangles.len() as u32).collect();
        let centroids: Vec<V3> = triangles.iter().map(|t| [(t[0][0] + t[1][0] + t[2][0]) / 3.0, (t[0][1] + t[1][1] + t[2][1]) / 3.0, (t[0][2] + t[1][2] + t[2][2]) / 3.0]).collect();
        let mut nodes = Vec::new();
        if !triangles.is_empty() {
            build(&mut nodes, triangles, &centroids, &mut idx, 0);
        }
        let tris = idx.iter().map(|&i| triangles[i as usize]).collect();
        TriangleBvh { tris, order: idx, nodes }
    }

    /// The number of triangles.
    pub fn len(&self) -> usize {
        self.tris.len()
    }

    /// Whether there are no triangles.
    pub fn is_empty(&self) -> bool {
        self.tris.is_empty()
    }

    /// First hit of the ray `origin + t·dir`, `0 ≤ t ≤ tmax` (`dir` need not
    /// be unit; `t` is in its multiples): the parameter and the input index
    /// of the triangle hit.
    pub fn ray_first_hit(&self, origin: V3, dir: V3, tmax: f64) -> Option<(f64, u32)> {
        if self.nodes.is_empty() {
            return None;
        }
        let inv = [1.0 / dir[0], 1.0 / dir[1], 1.0 / dir[2]];
        let mut best: Option<(f64, u32)> = None;
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            let limit = best.map_or(tmax, |b| b.0);
            if node.bbox().ray_entry(origin, inv, limit).is_none() {
                continue;
            }
            match node {
                Node::Leaf { start, end, .. } => {
                    for i in *start..*end {
                        if let Some(t) = ray_triangle(origin, dir, &self.tris[i as usize]) {
                            if t <= limit && best.is_none_or(|b| t < b.0) {
                                best = Some((t, self.order[i as usize]));
                            }
                        }
                    }
                }
                Node::Inner { left, right, .. } => {
                    stack.push(*left);
                    stack.push(*right);
                }
            }
        }
        best
    }

    /// A triangle (input index) closer than `r` to the segment `a`–`b`, if
    /// any, skipping those `skip` accepts (e.g. the faces being touched).
    pub fn segment_within(&self, a: V3, b: V3, r: f64, skip: &dyn Fn(u32) -> bool) -> Option<(u32, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let lo = [a[0].min(b[0]), a[1].min(b[1]), a[2].min(b[2])];
        let hi = [a[0].max(b[0]), a[1].max(b[1]), a[2].max(b[2])];
        let mut stack = vec![0u32];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n as usize];
            if node.bbox().distance2_to_box(lo, hi) >= r * r {
                continue;
            }
            match node {
                Node::Leaf { start, end, .. } => {
                    for i in *start..*end {
                        let input = self.order[i as usize];
                        if skip(input) {
                            continue;
                        }
                        let d = distance_segment_triangle(a, b, &self.tris[i as usize]);
                        if d < r {
                            return Some((input, d));
                        }
                    }
                }
                Node::Inner { left, right, .. } => {
                    stack.push(*left);
                    stack.push(*right);
                }
            }
        }
        None
    }
}

fn build(nodes: &mut Vec<Node>, tris: &[[V3; 3]], centroids: &[V3], idx: &mut [u32], offset: u32) -> u32 {
    let mut bbox = Aabb::empty();
    let mut cbox = Aabb::empty();
    for &i in idx.iter() {
        for p in tris[i as usize] {
            bbox.grow(p);
        }
        cbox.grow(centroids[i as usize]);
    }
    let me = nodes.len() as u32;
    if idx.len() <= LEAF {
        nodes.push(Node::Leaf { bbox, start: offset, end: offset + idx.len() as u32 });
        return me;
    }
    let ext = [cbox.hi[0] - cbox.lo[0], cbox.hi[1] - cbox.lo[1], cbox.hi[2] - cbox.lo[2]];
    let axis = if ext[0] >= ext[1] && ext[0] >= ext[2] {
        0
    } else if ext[1] >= ext[2] {
        1
    } else {
        2
    };
    let mid = idx.len() / 2;
    idx.select_nth_unstable_by(mid, |&a, &b| centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis]));
    nodes.push(Node::Leaf { bbox, start: 0, end: 0 }); // placeholder, replaced below
    let (l, r) = idx.split_at_mut(mid);
    let left = build(nodes, tris, centroids, l, offset);
    let right = build(nodes, tris, centroids, r, offset + mid as u32);
    let bbox = Aabb::union(nodes[left as usize].bbox(), nodes[right as usize].bbox());
    nodes[me as usize] = Node::Inner { bbox, left, right };
    me
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit cube's 12 triangles, brute force against the BVH.
    fn cube() -> Vec<[V3; 3]> {
        let v = |x: f64, y: f64, z: f64| [x, y, z];
        let q = |a: V3, b: V3, c: V3, d: V3| [[a, b, c], [a, c, d]];
        let mut t = Vec::new();
        t.extend(q(v(0., 0., 0.), v(1., 0., 0.), v(1., 1., 0.), v(0., 1., 0.)));
        t.extend(q(v(0., 0., 1.), v(1., 0., 1.), v(1., 1., 1.), v(0., 1., 1.)));
        t.extend(q(v(0., 0., 0.), v(1., 0., 0.), v(1., 0., 1.), v(0., 0., 1.)));
        t.extend(q(v(0., 1., 0.), v(1., 1., 0.), v(1., 1., 1.), v(0., 1., 1.)));
        t.extend(q(v(0., 0., 0.), v(0., 1., 0.), v(0., 1., 1.), v(0., 0., 1.)));
        t.extend(q(v(1., 0., 0.), v(1., 1., 0.), v(1., 1., 1.), v(1., 0., 1.)));
        t
    }

    #[test]
    fn triangle_bvh_answers_as_brute_force_on_a_cube() {
        let tris = cube();
        let bvh = TriangleBvh::new(&tris);
        let hit = bvh.ray_first_hit([0.5, 0.5, 3.0], [0.0, 0.0, -1.0], 10.0).unwrap();
        assert!((hit.0 - 2.0).abs() < 1e-12);
        assert!(bvh.ray_first_hit([0.5, 0.5, 3.0], [0.0, 0.0, 1.0], 10.0).is_none());
        assert!(bvh.ray_first_hit([0.5, 0.5, 3.0], [0.0, 0.0, -1.0], 1.5).is_none());
        // A capsule axis 0.3 above the top face: within 0.31, not within 0.29.
        let none = |_: u32| false;
        assert!(bvh.segment_within([-1.0, 0.5, 1.3], [2.0, 0.5, 1.3], 0.31, &none).is_some());
        assert!(bvh.segment_within([-1.0, 0.5, 1.3], [2.0, 0.5, 1.3], 0.29, &none).is_none());
        // Skipping every face: nothing is near.
        assert!(bvh.segment_within([0.5, 0.5, 0.5], [0.6, 0.5, 0.5], 1.0, &|_| true).is_none());
    }
}
