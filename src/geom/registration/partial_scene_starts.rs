//! Starts for a scene that covers only part of the model (half a
//! workpiece scanned onto its CAD mesh). The principal poses align the two
//! centroids and principal axes, which a partial scene does not share with
//! the whole: for half of a pump-cover scan view the centroid sits 20–30 mm
//! from where it belongs and the in-plane axes are turned, so no start lies
//! in the true pose's basin. These starts assume neither.
//!
//! Rotation: the scene's dominant normal direction (the one most normals
//! lie within 5° of: on a prismatic part, its largest plane's) onto each
//! sign of the model's one or two dominant directions, then every spin
//! about that direction in `VOTE_SPINS` steps. The tilt is then as good as
//! the normals (about a degree), the spin within half a step of the truth.
//! Translation: a vote (a Hough transform over translations) by the
//! scene's curved points, each for the model points of nearly the same
//! curvature whose normal the rotation matches. The best-voted
//! (rotation, translation) pairs are the starts.
//!
//! Knows only point sets and their local shape; what refines and ranks the
//! starts is `coarse_pca`'s.

use rayon::prelude::*;

use super::rigid::Rigid;
use super::Prepared;
use crate::geom::vec3::*;

/// A second dominant direction of the model is tried when at least this
/// share of the first one's normals lie near it.
const SECOND_DIRECTION: f64 = 0.3;

/// Normal directions of `set` sampled at about 500 points, with how many
/// of the samples lie within 5° of each (sign-free), most first; a
/// direction within 30° of one listed before is skipped. At most `k`.
pub(super) fn dominant_normals(set: &Prepared, k: usize) -> Vec<(V3, usize)> {
    let step = (set.points.len() / 500).max(1);
    let ns: Vec<V3> = set.input_strided(step).map(|i| set.shape_at(i).normal).filter(|n| n.iter().all(|c| c.is_finite())).collect();
    let cos5 = 5f64.to_radians().cos();
    let cos30 = 30f64.to_radians().cos();
    let mut counted: Vec<(V3, usize)> = ns.iter().map(|a| (*a, ns.iter().filter(|b| dot(*a, **b).abs() >= cos5).count())).collect();
    // Most first; ties by sample order, so the choice is deterministic.
    counted.sort_by_key(|a| std::cmp::Reverse(a.1));
    let mut out: Vec<(V3, usize)> = Vec::new();
    for (n, c) in counted {
        if out.len() == k {
            break;
        }
        if out.iter().all(|(m, _)| dot(n, *m).abs() < cos30) {
            out.push((n, c));
        }
    }
    out
}

/// The shortest rotation taking unit `a` onto unit `b`.
pub(crate) fn rotation_onto(a: V3, b: V3) -> Rigid {
    let c = dot(a, b).clamp(-1.0, 1.0);
    let axis = cross(a, b);
    if norm(axis) < 1e-9 {
        if c > 0.0 {
            return Rigid::IDENTITY;
        }
        let any = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        return Rigid::rotation(normalize(cross(a, any)), std::f64::consts::PI);
    }
    Rigid::rotation(normalize(axis), c.acos())
}

/// Spins for the vote: 5° apart (the vote is cheap; its cells must catch
/// a rotation's error times the scene's size).
pub(crate) const VOTE_SPINS: usize = 72;

/// Starts kept from the vote, best first.
pub(crate) const KEPT: usize = 24;

/// Scene points and model candidates per scene point in the vote.
const VOTERS: usize = 300;
const CANDIDATES: usize = 64;

/// Largest angle between a voter's turned normal and its candidate's, in
/// degrees.
const NORMAL_TOLERANCE: f64 = 20.0;

/// The starts (scene → model), best first; empty when either set has no
/// usable normal or no curved point.
///
/// For each rotation (dominant directions, signs and `VOTE_SPINS` spins),
/// every curved scene voter votes for the translations m − R s that would
/// put it on each of up to `CANDIDATES` model points of nearly the same
/// κ_max (within 30 %, as the curvature agreement accepts), in cells of
/// `CELL` × the model's size. Each rotation's `PEAKS` best peaks (votes
/// summed over a cell's neighbours, see [`peaks`]) are its candidates; the
/// `KEPT` best (rotation, peak mean) pairs over all rotations are the
/// starts. A translation grid instead (the scene's box slid through the
/// model's, 0.06–0.15 × the size apart, 24 or 36 spins) cost 1.5–45 s a
/// side on half pump-cover scans and still missed the truth on one of
/// nine: its ranking, by share and plane residual after a short
/// refinement, cannot tell the truth from the many poses that lay a half
/// scan on the plate.
pub fn partial_scene_starts(scene: &Prepared, model: &Prepared) -> Vec<Rigid> {
    let Some(&(ns, _)) = dominant_normals(scene, 1).first() else { return Vec::new() };
    let dirs = dominant_normals(model, 2);
    let Some(&(_, lead)) = dirs.first() else { return Vec::new() };
    let kappa = |set: &Prepared, i: usize| set.shape_at(i).kappa_max;
    // The scene's curved points (about `VOTERS`, strided in input order).
    let step = (scene.points.len() / 20_000).max(1);
    let Some((curved, all)) = super::coarse_pca::curved_points(scene, step) else { return Vec::new() };
    // Each voter with its normal, oriented when the scene's side is known.
    let normal = |set: &Prepared, i: usize| set.oriented_normal(i).unwrap_or(set.shape_at(i).normal);
    let sided = !matches!(scene.facing, super::Facing::Unknown) && !matches!(model.facing, super::Facing::Unknown);
    let voters: Vec<(V3, f64, V3)> = all.iter().step_by((all.len() / VOTERS).max(1)).map(|&(i, k)| (scene.points[i], k, normal(scene, i))).collect();
    // The model's points by κ_max (at most about 50,000 read).
    let mstep = (model.points.len() / 50_000).max(1);
    let mut by_kappa: Vec<(f64, V3, V3)> = (0..model.points.len()).step_by(mstep).map(|j| (kappa(model, j), model.points[j], normal(model, j))).filter(|(k, _, _)| k.is_finite() && *k > 0.5 * curved).collect();
    by_kappa.sort_by(|a, b| a.0.total_cmp(&b.0));
    if voters.is_empty() || by_kappa.is_empty() {
        return Vec::new();
    }
    // Each voter's candidates: up to `CANDIDATES` spread evenly over the
    // model points whose κ_max is within 30 % of its own.
    let candidates: Vec<Vec<(V3, V3)>> = voters
        .iter()
        .map(|&(_, k, _)| {
            let lo = by_kappa.partition_point(|(m, _, _)| *m < k / 1.3);
            let hi = by_kappa.partition_point(|(m, _, _)| *m <= 1.3 * k);
            let n = hi.saturating_sub(lo);
            let stride = (n / CANDIDATES).max(1);
            (lo..hi).step_by(stride).take(CANDIDATES).map(|j| (by_kappa[j].1, by_kappa[j].2)).collect()
        })
        .collect();
    // A pair votes only when the rotation turns the voter's normal within
    // `NORMAL_TOLERANCE` of its candidate's (as lines, or, with both sides
    // known, as directions): a pair the rotation misorients cannot be a
    // correspondence under it.
    let cos_tol = NORMAL_TOLERANCE.to_radians().cos();
    let cell = CELL * model.size;
    let mut rotations = Vec::new();
    for &(nm, _) in dirs.iter().filter(|(_, c)| *c as f64 >= SECOND_DIRECTION * lead as f64) {
        for sign in [1.0, -1.0] {
            let tilt = rotation_onto(ns, scale(nm, sign));
            for k in 0..VOTE_SPINS {
                rotations.push(Rigid::rotation(nm, std::f64::consts::TAU * k as f64 / VOTE_SPINS as f64).after(&tilt));
            }
        }
    }
    let key = |t: V3| [(t[0] / cell).floor() as i64, (t[1] / cell).floor() as i64, (t[2] / cell).floor() as i64];
    // (votes, rotation's index, translation), `PEAKS` per rotation.
    let mut best: Vec<(usize, usize, V3)> = rotations
        .par_iter()
        .enumerate()
        .flat_map_iter(|(ri, r)| {
            let mut cells: rustc_hash::FxHashMap<[i64; 3], (usize, V3)> = rustc_hash::FxHashMap::default();
            for ((s, _, ns), cands) in voters.iter().zip(&candidates) {
                let rs = r.rotate(*s);
                let rn = r.rotate(*ns);
                for (m, nm) in cands {
                    let c = dot(rn, *nm);
                    if (if sided { c } else { c.abs() }) < cos_tol {
                        continue;
                    }
                    let t = sub(*m, rs);
                    let e = cells.entry(key(t)).or_insert((0, [0.0; 3]));
                    e.0 += 1;
                    e.1 = add(e.1, t);
                }
            }
            peaks(&cells).into_iter().map(|(n, t)| (n, ri, t)).collect::<Vec<_>>()
        })
        .collect();
    best.sort_by(|a, b| b.0.cmp(&a.0).then(a.1.cmp(&b.1)));
    best.into_iter().filter(|b| b.0 > 0).take(KEPT).map(|(_, ri, t)| Rigid { r: rotations[ri].r, t }).collect()
}

/// Peaks kept per rotation.
const PEAKS: usize = 3;

/// Cells whose neighbourhoods are summed when looking for the peaks.
const PEAK_CELLS: usize = 16;

/// The `PEAKS` best translations of one rotation's vote (`cells`: each
/// cell's votes and the sum of their translations), as (votes, mean
/// translation), most first. A cell's votes are those of its 3 × 3 × 3
/// neighbourhood, so a peak split over neighbouring cells counts whole (at
/// the true rotation of a quarter of pump-cover scan view 1, the cells
/// 0.3, 2.7 and 4.6 mm from the truth held 17, 21 and 20 votes, against
/// 18 for the best wrong cell); only the `PEAK_CELLS` fullest cells are
/// looked at, and the peaks kept are not neighbours of one another.
fn peaks(cells: &rustc_hash::FxHashMap<[i64; 3], (usize, V3)>) -> Vec<(usize, V3)> {
    let mut full: Vec<(&[i64; 3], &(usize, V3))> = cells.iter().collect();
    // Ties by key, so the result does not depend on the map's order.
    let by_votes = |a: &(&[i64; 3], &(usize, V3)), b: &(&[i64; 3], &(usize, V3))| b.1 .0.cmp(&a.1 .0).then(a.0.cmp(b.0));
    let n = full.len().min(PEAK_CELLS);
    if n < full.len() {
        full.select_nth_unstable_by(n, by_votes);
        full.truncate(n);
    }
    full.sort_by(by_votes);
    let mut summed: Vec<([i64; 3], usize, V3)> = full
        .iter()
        .map(|(k, _)| {
            let (mut votes, mut sum) = (0, [0.0; 3]);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        if let Some((c, t)) = cells.get(&[k[0] + dx, k[1] + dy, k[2] + dz]) {
                            votes += c;
                            sum = add(sum, *t);
                        }
                    }
                }
            }
            (**k, votes, scale(sum, 1.0 / votes.max(1) as f64))
        })
        .collect();
    summed.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut out: Vec<([i64; 3], usize, V3)> = Vec::new();
    for c in summed {
        if out.iter().all(|o| (0..3).any(|i| (o.0[i] - c.0[i]).abs() > 1)) {
            out.push(c);
            if out.len() == PEAKS {
                break;
            }
        }
    }
    out.into_iter().map(|(_, v, t)| (v, t)).collect()
}

/// The vote's cell side, as a share of the model's size: about 3 mm on the
/// pump cover, which a 2.5° spin error moves a point 60 mm from the
/// rotation's centre by.
pub(crate) const CELL: f64 = 0.02;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::point_cloud::PointCloud;

    /// Points on the six faces of a box 60 × 40 × `h`, 1 apart.
    fn box_points(h: usize) -> Vec<V3> {
        let mut p = Vec::new();
        let top = h as f64;
        for i in 0..=60 {
            for j in 0..=40 {
                p.push([i as f64, j as f64, 0.0]);
                p.push([i as f64, j as f64, top]);
            }
            for k in 1..h {
                p.push([i as f64, 0.0, k as f64]);
                p.push([i as f64, 40.0, k as f64]);
            }
        }
        for j in 1..40 {
            for k in 1..h {
                p.push([0.0, j as f64, k as f64]);
                p.push([60.0, j as f64, k as f64]);
            }
        }
        p
    }

    /// A plate 60 × 40 × 4.
    fn plate() -> Prepared {
        Prepared::new(&PointCloud::new(box_points(4)).unwrap(), "plate").unwrap()
    }

    #[test]
    fn rotation_onto_maps_one_direction_onto_another() {
        let check = |a: V3, b: V3| {
            let (a, b) = (normalize(a), normalize(b));
            let r = rotation_onto(a, b);
            let got = r.rotate(a);
            assert!(norm(sub(got, b)) < 1e-12, "{a:?} -> {got:?}, expected {b:?}");
        };
        check([1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        check([0.3, -0.2, 0.9], [0.3, -0.2, 0.9]);
        // Opposite directions: any half turn about a perpendicular axis.
        check([0.0, 0.0, 1.0], [0.0, 0.0, -1.0]);
        check([1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]);
    }

    #[test]
    fn dominant_normals_of_a_box_are_its_faces_largest_first() {
        // 60 × 40 × 20: the top and bottom hold the most points, then the
        // long sides (normal y). (On the 4-thick plate the second is the
        // edges' k-NN normals, 45° between two faces.)
        let set = Prepared::new(&PointCloud::new(box_points(20)).unwrap(), "box").unwrap();
        let d = dominant_normals(&set, 3);
        assert_eq!(d.len(), 3);
        assert!(d[0].0[2].abs() > 0.99, "first {:?}", d[0]);
        assert!(d[1].0[1].abs() > 0.99, "second {:?}", d[1]);
        assert!(d[0].1 > d[1].1 && d[1].1 > d[2].1, "{d:?}");
        let plate = dominant_normals(&plate(), 1);
        assert!(plate[0].0[2].abs() > 0.99, "{plate:?}");
    }

    /// The plate's points plus two round bosses on its top (radius 5 at
    /// (15, 10), radius 3 at (45, 30), 6 high), sampled about 1 apart.
    fn plate_with_bosses() -> Vec<V3> {
        let mut p: Vec<V3> = plate().points_strided(1);
        for (cx, cy, r) in [(15.0, 10.0, 5.0), (45.0, 30.0, 3.0)] {
            let n = (std::f64::consts::TAU * r).ceil() as usize;
            for h in 0..=6 {
                for a in 0..n {
                    let t = std::f64::consts::TAU * a as f64 / n as f64;
                    p.push([cx + r * t.cos(), cy + r * t.sin(), 4.0 + h as f64]);
                }
            }
            // The boss's top disc.
            for i in -5i32..=5 {
                for j in -5i32..=5 {
                    let (x, y) = (i as f64, j as f64);
                    if x * x + y * y < (r - 0.5) * (r - 0.5) {
                        p.push([cx + x, cy + y, 10.0]);
                    }
                }
            }
        }
        p
    }

    /// The plate with bosses as the model, and as the scene its half with
    /// the larger boss (x < 30) moved by the returned motion.
    fn half_plate_moved() -> (Prepared, Prepared, Rigid) {
        let all = plate_with_bosses();
        let model = Prepared::new(&PointCloud::new(all.clone()).unwrap(), "model").unwrap();
        let mut motion = Rigid::rotation(normalize([0.3, 0.5, 0.8]), 0.7);
        motion.t = [10.0, -20.0, 5.0];
        let half: Vec<V3> = all.iter().filter(|p| p[0] < 30.0).map(|p| motion.apply(*p)).collect();
        let scene = Prepared::new(&PointCloud::new(half).unwrap(), "scene").unwrap();
        (scene, model, motion)
    }

    /// A retry with the partial-scene starts that takes the first run's
    /// starts and twins from a `CoarseMemo` ends where a retry computing
    /// them again does, to the bit (half the plate with bosses, moved, onto
    /// all of it).
    #[test]
    fn coarse_memo_gives_the_retry_the_same_pose_to_the_bit() {
        use crate::geom::registration::{register_prepared, register_prepared_remembering, CoarseMemo, Options};
        let (scene, model, _) = half_plate_moved();
        let retry = Options { partial_scene: true, ..Options::default() };
        let fresh = register_prepared(&scene, &model, &retry).unwrap();
        let memo = CoarseMemo::default();
        let first = register_prepared_remembering(&scene, &model, &Options::default(), &memo).unwrap();
        let again = register_prepared_remembering(&scene, &model, &retry, &memo).unwrap();
        assert_eq!(again.transform, fresh.transform, "first run {:?}", first.transform);
        assert_eq!(again.rmse.to_bits(), fresh.rmse.to_bits());
    }

    /// `peaks` of cells given as (key, votes), each vote's translation the
    /// cell's key itself, against the expected (votes, mean translation).
    fn check_peaks(cells: &[([i64; 3], usize)], expected: &[(usize, V3)]) {
        let map: rustc_hash::FxHashMap<[i64; 3], (usize, V3)> = cells.iter().map(|&(k, n)| (k, (n, scale(k.map(|c| c as f64), n as f64)))).collect();
        let got = peaks(&map);
        assert_eq!(got.len(), expected.len(), "{got:?}");
        for ((n, t), (en, et)) in got.iter().zip(expected) {
            assert_eq!(n, en, "{got:?}");
            assert!(norm(sub(*t, *et)) < 1e-12, "{got:?}");
        }
    }

    /// A peak split over neighbouring cells (17 + 21 + 20) beats a single
    /// fuller cell (30); a cell next to a kept peak is not a peak of its
    /// own; at most `PEAKS`.
    #[test]
    fn peaks_sum_neighbouring_cells() {
        let split = [([0, 0, 0], 17), ([1, 0, 0], 21), ([1, 1, 0], 20)];
        let lone = ([10, 0, 0], 30);
        let mean = scale([0.0 * 17.0 + 21.0 + 20.0, 20.0, 0.0], 1.0 / 58.0);
        check_peaks(&[split[0], split[1], split[2], lone], &[(58, mean), (30, [10.0, 0.0, 0.0])]);
        // Four separate cells: the three fullest.
        check_peaks(&[([0, 0, 0], 5), ([5, 0, 0], 4), ([0, 5, 0], 3), ([0, 0, 5], 2)], &[(5, [0.0; 3]), (4, [5.0, 0.0, 0.0]), (3, [0.0, 5.0, 0.0])]);
        check_peaks(&[], &[]);
    }

    /// Half of the part (x < 30: the plate's half with the larger boss),
    /// moved: one of the starts lies within 5° and 3 units of the truth
    /// (at the scene's centroid), though the half's centroid is 15 from
    /// where the whole part's centroid would put it.
    #[test]
    fn partial_scene_starts_of_half_a_plate_with_bosses() {
        let (scene, model, motion) = half_plate_moved();
        let truth = motion.inverse();
        let starts = partial_scene_starts(&scene, &model);
        assert!(!starts.is_empty() && starts.len() <= KEPT);
        let c = scene.centroid;
        let best = starts.iter().map(|t| (t.after(&truth.inverse()).angle_deg(), norm(sub(t.apply(c), truth.apply(c))))).min_by(|a, b| (a.0 + a.1).total_cmp(&(b.0 + b.1))).unwrap();
        eprintln!("nearest start {:.3}° / {:.3}, of {}", best.0, best.1, starts.len());
        assert!(best.0 < 5.0 && best.1 < 3.0, "nearest start {:.2}° / {:.2} off", best.0, best.1);
    }
}
