//! Region merging (thesis eq. 5-12 to 5-17): adjacent regions are merged in
//! decreasing order of D_ij = d_m · p · n through a priority queue, until a
//! target region count or until no pair reaches a threshold.
//!
//! The queue holds every adjacent pair once, with the versions of its two
//! regions; a merge bumps the survivor's version, so stale entries are
//! skipped when popped (lazy deletion) and only the survivor's pairs are
//! pushed again. Each merge costs O(deg · log E).

use std::collections::BinaryHeap;

use rustc_hash::FxHashMap;

use crate::geom::mesh::{next, prev, Mesh, NONE};
use crate::geom::vec3::*;

use super::cluster_refine::PLANE;

/// When merging stops.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Stop {
    /// Merge until this many regions remain.
    Regions(usize),
    /// Merge while the largest D_ij is at least this.
    Threshold(f64),
}

/// A region's surface type for eq. 5-13: a type −4…5, or `None` for a
/// region of sharp-edge / high-curvature vertices, which carries no type
/// (d_m = 1: only its boundary and area decide).
pub type RegionType = Option<i32>;

/// d_m of eq. 5-13 with ξ of eq. 5-14.
pub fn type_similarity(a: RegionType, b: RegionType) -> f64 {
    match (a, b) {
        (Some(a), Some(b)) => {
            let xi = if a == PLANE || b == PLANE { 1.0 / 9.0 } else { 1.0 / 8.0 };
            1.0 - (a - b).abs() as f64 * xi
        }
        _ => 1.0,
    }
}

/// D_ij of eq. 5-12: d_m · p (eq. 5-16) · n (eq. 5-17).
pub fn region_distance(ta: RegionType, tb: RegionType, common: f64, perimeter_a: f64, perimeter_b: f64, area_a: f64, area_b: f64) -> f64 {
    let p = common / perimeter_a.min(perimeter_b).max(1e-300);
    let n = (area_a - area_b).abs() / area_a.max(area_b).max(1e-300);
    type_similarity(ta, tb) * p * n
}

#[derive(PartialEq)]
struct Entry(f64, u32, u32, u32, u32);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Entry {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        // Largest D first; ties by the smaller labels, so runs are reproducible.
        self.0.total_cmp(&o.0).then_with(|| (o.1, o.2).cmp(&(self.1, self.2)))
    }
}

/// What merging did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct MergeReport {
    pub regions_before: usize,
    pub regions_after: usize,
    pub merges: usize,
    /// Merges the caller's geometric test refused.
    pub vetoed: usize,
    /// Merges after the stop criterion, of regions too small to stand
    /// (fewer than `min_faces` triangles) or, with `absorb_edges`, untyped.
    pub leftovers_absorbed: usize,
}

/// Merges the regions of `labels` (#F, 0..n_regions) in place and renumbers
/// them 0..m by decreasing area. `types`: per region. `face_area`: #F.
/// After the stop criterion, regions of fewer than `min_faces` triangles
/// are merged into their best neighbour anyway (too few points to fit or
/// to stand as a feature), and with `absorb_edges` untyped regions too
/// (edge points bound regions, they are not regions: thesis 5.5.1).
/// Returns the new per-region types.
///
/// `accept(faces_a, type_a, faces_b, type_b)` may veto a merge of two regions that are
/// both big enough to stand (the caller's geometric test, e.g. that the
/// union still fits one primitive); a vetoed pair is not offered again
/// until one of them changes.
pub fn region_merge(mesh: &Mesh, labels: &mut [u32], types: &[RegionType], face_area: &[f64], stop: Stop, absorb_edges: bool, min_faces: usize, accept: Option<super::MergeTest>) -> (Vec<RegionType>, MergeReport) {
    let n = types.len();
    let p = mesh.positions();
    let mut area = vec![0.0; n];
    let mut faces = vec![0usize; n];
    let mut perimeter = vec![0.0; n];
    let mut common: Vec<FxHashMap<u32, f64>> = vec![FxHashMap::default(); n];
    for (f, &l) in labels.iter().enumerate() {
        area[l as usize] += face_area[f];
        faces[l as usize] += 1;
        for k in 0..3u32 {
            let c = 3 * f as u32 + k;
            let o = mesh.opposite(c);
            let other = if o == NONE { None } else { Some(labels[(o / 3) as usize]) };
            if other == Some(l) {
                continue;
            }
            let len = norm(sub(p[mesh.corner_vertex(next(c)) as usize], p[mesh.corner_vertex(prev(c)) as usize]));
            perimeter[l as usize] += len;
            if let Some(m) = other {
                *common[l as usize].entry(m).or_insert(0.0) += len;
            }
        }
    }
    let mut types = types.to_vec();
    let mut alive = vec![true; n];
    let mut version = vec![0u32; n];
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut members: Vec<Vec<u32>> = vec![Vec::new(); n];
    if accept.is_some() {
        for (f, &l) in labels.iter().enumerate() {
            members[l as usize].push(f as u32);
        }
    }
    let mut vetoed = 0usize;
    let mut heap = BinaryHeap::new();
    let distance = |i: usize, j: usize, c: f64, t: &[RegionType], per: &[f64], ar: &[f64]| region_distance(t[i], t[j], c, per[i], per[j], ar[i], ar[j]);
    for i in 0..n {
        for (&j, &c) in &common[i] {
            if (i as u32) < j {
                heap.push(Entry(distance(i, j as usize, c, &types, &perimeter, &area), i as u32, j, 0, 0));
            }
        }
    }
    let leftover = |i: usize, types: &[RegionType], faces: &[usize]| faces[i] < min_faces || (absorb_edges && types[i].is_none());
    let mut count = n;
    let mut merges = 0;
    let mut absorbed = 0;
    let mut phase_two = false;
    loop {
        let Some(Entry(d, i, j, vi, vj)) = heap.pop() else {
            if !phase_two {
                // Re-queue the pairs of the leftover regions.
                phase_two = true;
                for i in (0..n).filter(|&i| alive[i] && leftover(i, &types, &faces)) {
                    for (&j, &c) in &common[i] {
                        heap.push(Entry(distance(i, j as usize, c, &types, &perimeter, &area), i as u32, j, version[i], version[j as usize]));
                    }
                }
                if heap.is_empty() {
                    break;
                }
                continue;
            }
            break;
        };
        let (i, j) = (i as usize, j as usize);
        if !alive[i] || !alive[j] || version[i] != vi || version[j] != vj {
            continue;
        }
        if !phase_two {
            let stop_now = match stop {
                Stop::Regions(m) => count <= m,
                Stop::Threshold(t) => d < t,
            };
            if stop_now {
                heap.clear();
                continue;
            }
        } else if !leftover(i, &types, &faces) && !leftover(j, &types, &faces) {
            continue;
        }
        // The larger region survives, with its type and label (thesis).
        if let Some(accept) = accept {
            if faces[i] >= min_faces && faces[j] >= min_faces && !accept(&members[i], types[i], &members[j], types[j]) {
                vetoed += 1;
                continue;
            }
        }
        let (keep, gone) = if area[i] > area[j] || (area[i] == area[j] && i < j) { (i, j) } else { (j, i) };
        if accept.is_some() {
            let moved = std::mem::take(&mut members[gone]);
            members[keep].extend(moved);
        }
        let c_kg = common[keep].remove(&(gone as u32)).unwrap_or(0.0);
        let gone_common = std::mem::take(&mut common[gone]);
        for (&k, &c) in &gone_common {
            if k as usize == keep {
                continue;
            }
            *common[keep].entry(k).or_insert(0.0) += c;
            let ck = &mut common[k as usize];
            ck.remove(&(gone as u32));
            *ck.entry(keep as u32).or_insert(0.0) += c;
        }
        area[keep] += area[gone];
        faces[keep] += faces[gone];
        perimeter[keep] = (perimeter[keep] + perimeter[gone] - 2.0 * c_kg).max(0.0);
        if types[keep].is_none() {
            types[keep] = types[gone];
        }
        alive[gone] = false;
        parent[gone] = keep as u32;
        version[keep] += 1;
        count -= 1;
        merges += 1;
        if phase_two {
            absorbed += 1;
        }
        for (&k, &c) in &common[keep] {
            let k = k as usize;
            if phase_two && !leftover(keep, &types, &faces) && !leftover(k, &types, &faces) {
                continue;
            }
            let (a, b) = if keep < k { (keep, k) } else { (k, keep) };
            heap.push(Entry(distance(a, b, c, &types, &perimeter, &area), a as u32, b as u32, version[a], version[b]));
        }
    }
    // Renumber survivors by decreasing area.
    let root = |mut r: usize| {
        while parent[r] as usize != r {
            r = parent[r] as usize;
        }
        r
    };
    let mut survivors: Vec<usize> = (0..n).filter(|&i| alive[i]).collect();
    survivors.sort_by(|&a, &b| area[b].total_cmp(&area[a]).then(a.cmp(&b)));
    let mut new_id = vec![u32::MAX; n];
    for (k, &r) in survivors.iter().enumerate() {
        new_id[r] = k as u32;
    }
    let map: Vec<u32> = (0..n).map(|i| new_id[root(i)]).collect();
    for l in labels.iter_mut() {
        *l = map[*l as usize];
    }
    let new_types = survivors.iter().map(|&r| types[r]).collect();
    (new_types, MergeReport { regions_before: n, regions_after: survivors.len(), merges, vetoed, leftovers_absorbed: absorbed })
}
