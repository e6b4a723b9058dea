//! Cluster refining (thesis eq. 5-7 to 5-11, with the tie rules of section
//! 5.5.2): each vertex takes the surface type of highest possibility among
//! its one-ring, iterated to a fixed point or a maximum count.
//!
//! Updates are synchronous (every vertex reads the previous iteration's
//! labels), so the result does not depend on vertex order and each
//! iteration runs in parallel; the thesis does not say which it used.

use rayon::prelude::*;

use crate::geom::mesh::VertexAdjacency;

/// Surface-type label of a plane (table 3-1).
pub const PLANE: i32 = 5;

/// The cluster distance d_c between a vertex of type `ti` and a neighbour
/// of type `tj` (eq. 5-7, 5-8 for a non-planar vertex; 5-11 for a planar one).
pub fn cluster_distance(ti: i32, tj: i32) -> f64 {
    if ti == PLANE {
        if tj == PLANE {
            0.0
        } else {
            1.0 / 9.0
        }
    } else {
        (tj - ti).abs() as f64 / 8.0
    }
}

/// The refined label of one vertex, from its own label and its neighbours'
/// (edge vertices are left out by the caller). None: keep the current one.
fn refine_one(ti: i32, neighbours: impl Iterator<Item = i32>) -> Option<i32> {
    // Counts of the ≤ 10 types present (index t + 4).
    let mut count = [0u32; 10];
    for tj in neighbours {
        // A non-planar vertex ignores planar neighbours (section 5.5.2 (1)).
        if ti != PLANE && tj == PLANE {
            continue;
        }
        count[(tj + 4) as usize] += 1;
    }
    // Possibility up to the common denominator of eq. 5-9: (1 − d_c)·n_j.
    let mut ranked: Vec<(f64, i32)> = (0..10)
        .filter(|&k| count[k] > 0)
        .map(|k| {
            let tj = k as i32 - 4;
            ((1.0 - cluster_distance(ti, tj)) * count[k] as f64, tj)
        })
        .collect();
    if ranked.is_empty() {
        return None;
    }
    ranked.sort_by(|a, b| b.0.total_cmp(&a.0));
    if ranked.len() >= 2 && ranked[0].0 == ranked[1].0 {
        // A tie: with a third type present keep T(v_i); otherwise take the
        // closer of the two (eq. 5-7); equally close: keep T(v_i).
        if ranked.len() > 2 {
            return None;
        }
        let (a, b) = (ranked[0].1, ranked[1].1);
        let (da, db) = (cluster_distance(ti, a), cluster_distance(ti, b));
        return if da < db {
            Some(a)
        } else if db < da {
            Some(b)
        } else {
            None
        };
    }
    Some(ranked[0].1)
}

/// Refines `types` in place (#V, −4…5; vertices with `edge[v]` are neither
/// refined nor counted as neighbours). Returns the iterations run (the last
/// one changed nothing, unless `max_iterations` was reached).
pub fn cluster_refine(adj: &VertexAdjacency, edge: &[bool], types: &mut [i32], max_iterations: usize) -> usize {
    let mut iterations = 0;
    while iterations < max_iterations {
        iterations += 1;
        let current: &[i32] = types;
        let next: Vec<i32> = (0..current.len() as u32)
            .into_par_iter()
            .map(|v| {
                let ti = current[v as usize];
                if edge[v as usize] {
                    return ti;
                }
                let ring = adj.neighbours(v).iter().filter(|&&u| !edge[u as usize]).map(|&u| current[u as usize]);
                refine_one(ti, ring).unwrap_or(ti)
            })
            .collect();
        let changed = next.iter().zip(current.iter()).filter(|(a, b)| a != b).count();
        types.copy_from_slice(&next);
        if changed == 0 {
            break;
        }
    }
    iterations
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check(ti: i32, ring: &[i32], expected: Option<i32>) {
        assert_eq!(refine_one(ti, ring.iter().copied()), expected, "T(v_i) = {ti}, ring {ring:?}");
    }

    #[test]
    fn refine_one_follows_eq_5_9_and_the_tie_rules() {
        // Unanimous ring: that type.
        check(2, &[1, 1, 1, 1, 1, 1], Some(1));
        // Majority weighted by similarity: 3 × ridge (d 0) beat 3 × cap (d 2/8).
        check(2, &[2, 2, 2, 4, 4, 4], Some(2));
        // A planar vertex among mostly non-planar: 4 × (1 − 1/9) > 2 × 1.
        check(PLANE, &[PLANE, PLANE, 2, 2, 2, 2], Some(2));
        // A non-planar vertex ignores planar neighbours.
        check(2, &[PLANE, PLANE, PLANE, PLANE, 1], Some(1));
        // Tie between two types, nothing else: the closer one
        // (6 × (1 − 1/8) = 7 × (1 − 2/8) = 5.25; 1 is closer to 2 than 4 is).
        check(2, &[1, 1, 1, 1, 1, 1, 4, 4, 4, 4, 4, 4, 4], Some(1));
        // Tie, equally close: keep.
        check(2, &[1, 1, 3, 3], None);
        // Tie with a third type present: keep.
        check(0, &[1, 1, -1, -1, 3], None);
    }
}
