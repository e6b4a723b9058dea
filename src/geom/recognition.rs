//! Recognition (thesis activity A46): each segmented region is fitted with
//! the primitives its surface type allows and named the simplest one that
//! fits within a tolerance, or free-form; then matched to nominal features.
//!
//! Knows meshes, segmentations and fits; not files, RDF or reports.

use rayon::prelude::*;

use crate::geom::curvature::Curvatures;
use crate::geom::fit::{fit, Fit, FitError, Kind, Primitive, Sample};
use crate::geom::mesh::Mesh;
use crate::geom::segmentation::{RegionType, Segmentation};
use crate::geom::vec3::*;

/// The kinds a region of this surface type may be, simplest first.
/// A plane is tried first everywhere (under scanner noise a plane's
/// vertices take every surface type, and a plane fits within the tolerance
/// before a huge cylinder does); spheres come from umbilic regions (caps
/// and cups); ridges, ruts and their neighbours on the shape-index scale are
/// cylinders, cones or tori (a torus shows every type between its inner
/// saddle and outer dome); untyped regions (crease-bounded patches) try all.
pub fn candidate_kinds(t: RegionType) -> &'static [Kind] {
    match t {
        Some(5) => &[Kind::Plane],
        Some(4) | Some(-4) => &[Kind::Plane, Kind::Sphere, Kind::Torus],
        Some(_) => &[Kind::Plane, Kind::Cylinder, Kind::Cone, Kind::Torus, Kind::Sphere],
        None => &[Kind::Plane, Kind::Sphere, Kind::Cylinder, Kind::Cone, Kind::Torus],
    }
}

/// One region's recognition.
#[derive(Debug, Clone, serde::Serialize)]
pub struct RegionFit {
    pub region: u32,
    /// None: free-form (nothing fitted within the tolerance) or not fitted.
    pub fit: Option<Fit>,
    /// Why there is no fit, when there is none.
    pub note: Option<String>,
}

impl RegionFit {
    pub fn primitive_name(&self) -> &'static str {
        self.fit.as_ref().map_or("freeform", |f| f.primitive.kind().name())
    }
}

/// The default fit tolerance: the larger of 5 % of the median edge length
/// (well above a CAD mesh's vertices, which lie on the surface; well below
/// the gap between a cylinder and a 1° cone over a hole) and three times
/// the noise [`noise_sigma`] estimates (a dense scan: 0.3 mm spacing and
/// 0.01 mm noise would otherwise put the noise at the tolerance).
pub fn default_tolerance(mesh: &Mesh, curv: &Curvatures) -> f64 {
    let p = mesh.positions();
    let mut e: Vec<f64> = mesh.faces().iter().step_by(1 + mesh.n_faces() / 20_000).map(|t| norm(sub(p[t[0] as usize], p[t[1] as usize]))).collect();
    if e.is_empty() {
        return 0.0;
    }
    e.sort_by(f64::total_cmp);
    (0.05 * e[e.len() / 2]).max(3.0 * noise_sigma(mesh, curv))
}

/// The vertex noise along the normal, estimated from the umbrella operator:
/// a vertex's offset from the centroid of its one-ring along its normal,
/// less what the estimated mean curvature explains (H times the mean
/// squared neighbour distance over 2), as a robust spread (1.4826 × the
/// median absolute value, over ≤ 20,000 interior vertices). i.i.d. noise
/// σ gives an offset spread of σ √(1 + 1/k) for k neighbours; the factor is
/// left in (it errs towards a larger tolerance). 0 on a CAD mesh.
pub fn noise_sigma(mesh: &Mesh, curv: &Curvatures) -> f64 {
    let p = mesh.positions();
    let mut ring = Vec::new();
    let step = 1 + mesh.n_vertices() / 20_000;
    let mut r: Vec<f64> = Vec::new();
    for v in (0..mesh.n_vertices()).step_by(step) {
        if mesh.is_boundary_vertex(v as u32) {
            continue;
        }
        let n = curv.normals[v];
        let h = 0.5 * (curv.k1[v] + curv.k2[v]);
        if !(h.is_finite() && n.iter().all(|x| x.is_finite())) {
            continue;
        }
        mesh.one_ring(v as u32, &mut ring);
        if ring.len() < 3 {
            continue;
        }
        let mut c = [0.0; 3];
        let mut d2 = 0.0;
        for &u in &ring {
            c = add(c, p[u as usize]);
            d2 += dot(sub(p[u as usize], p[v]), sub(p[u as usize], p[v]));
        }
        let k = ring.len() as f64;
        let offset = dot(sub(p[v], scale(c, 1.0 / k)), n);
        // A surface bending away from the normal puts the vertex above its
        // ring's centroid by about H · mean(d²) / 2.
        r.push((offset - 0.5 * h * d2 / k).abs());
    }
    if r.is_empty() {
        return 0.0;
    }
    r.sort_by(f64::total_cmp);
    1.4826 * r[r.len() / 2]
}

/// Fits every region of `seg`. Points: the region's vertices none of whose
/// triangles lie in another region (its boundary belongs to two surfaces
/// and, on a measured part, to neither), or all its vertices when those
/// are too few.
pub fn recognise(mesh: &Mesh, curv: &Curvatures, seg: &Segmentation, tolerance: f64) -> Vec<RegionFit> {
    let nv = mesh.n_vertices();
    const SHARED: u32 = u32::MAX - 1;
    let mut owner = vec![u32::MAX; nv];
    for (f, t) in mesh.faces().iter().enumerate() {
        let r = seg.face_region[f];
        for &v in t {
            let o = &mut owner[v as usize];
            *o = if *o == u32::MAX || *o == r { r } else { SHARED };
        }
    }
    let mut inner: Vec<Vec<u32>> = vec![Vec::new(); seg.regions.len()];
    let mut all: Vec<Vec<u32>> = vec![Vec::new(); seg.regions.len()];
    let mut seen = vec![u32::MAX; nv];
    for (f, t) in mesh.faces().iter().enumerate() {
        let r = seg.face_region[f];
        for &v in t {
            if seen[v as usize] != r {
                seen[v as usize] = r;
                all[r as usize].push(v);
            }
        }
    }
    for v in 0..nv {
        if owner[v] < SHARED {
            inner[owner[v] as usize].push(v as u32);
        }
    }
    seg.regions
        .par_iter()
        .map(|region| {
            let r = region.id as usize;
            let kinds = candidate_kinds(region.surface_type);
            let idx = if inner[r].len() >= 2 * Kind::Torus.dof() { &inner[r] } else { &all[r] };
            let finite = |v: &u32| curv.normals[*v as usize].iter().all(|x| x.is_finite());
            let idx: Vec<u32> = idx.iter().copied().filter(finite).collect();
            let points: Vec<V3> = idx.iter().map(|&v| mesh.positions()[v as usize]).collect();
            let normals: Vec<V3> = idx.iter().map(|&v| curv.normals[v as usize]).collect();
            let k1: Vec<f64> = idx.iter().map(|&v| curv.k1[v as usize]).collect();
            let k2: Vec<f64> = idx.iter().map(|&v| curv.k2[v as usize]).collect();
            let sample = Sample { points: &points, normals: &normals, k1: &k1, k2: &k2 };
            let mut notes = Vec::new();
            let mut best_miss: Option<(f64, &'static str)> = None;
            for &kind in kinds {
                match fit_trimmed(kind, &sample, tolerance) {
                    Ok(f) if f.rms <= tolerance => return RegionFit { region: region.id, fit: Some(f), note: None },
                    Ok(f) => {
                        if best_miss.is_none_or(|b| f.rms < b.0) {
                            best_miss = Some((f.rms, kind.name()));
                        }
                    }
                    Err(e @ FitError::TooFewPoints { .. }) => {
                        notes.push(e.to_string());
                        break;
                    }
                    Err(e) => notes.push(e.to_string()),
                }
            }
            if let Some((rms, name)) = best_miss {
                notes.insert(0, format!("free-form: the closest primitive ({name}) has rms {rms:.3e}, above the tolerance {tolerance:.3e}"));
            }
            RegionFit { region: region.id, fit: None, note: Some(notes.join("; ")) }
        })
        .collect()
}

/// Moves triangles across region boundaries to the neighbouring region
/// whose fitted primitive they lie on: a triangle goes to an edge-adjacent
/// region when all three of its vertices are within the tolerance of that
/// region's primitive and less than half as far from it as from its own
/// region's. Then every region is refitted, for up to `rounds` rounds. This
/// undoes what curvature blending does at tangent (G1) boundaries, where the
/// first rings of a wall take the type of the fillet or corner they run
/// into and its region then fits a compromise (measured on the block's R4
/// pocket corners: 4 % off in radius before). Regions left without
/// triangles are dropped and the rest renumbered by decreasing area, as the
/// segmentation numbers them. Returns the triangles moved.
pub fn refine_boundaries(mesh: &Mesh, curv: &Curvatures, seg: &mut Segmentation, fits: &mut Vec<RegionFit>, tolerance: f64, rounds: usize) -> usize {
    let p = mesh.positions();
    let mut moved = 0;
    for _ in 0..rounds {
        let labels = &seg.face_region;
        let current: &[RegionFit] = fits;
        let err = |reg: u32, t: &[u32; 3]| current[reg as usize].fit.as_ref().map(|x| t.iter().map(|&v| x.primitive.distance(p[v as usize]).abs()).fold(0.0, f64::max));
        let proposals: Vec<(usize, u32)> = (0..mesh.n_faces())
            .into_par_iter()
            .filter_map(|f| {
                let r = labels[f];
                let t = &mesh.faces()[f];
                let mut best: Option<(f64, u32)> = None;
                for k in 0..3 {
                    let o = mesh.opposite(3 * f as u32 + k);
                    if o == crate::geom::mesh::NONE {
                        continue;
                    }
                    let g = labels[(o / 3) as usize];
                    if g == r {
                        continue;
                    }
                    if let Some(e) = err(g, t) {
                        if best.is_none_or(|b| e < b.0) {
                            best = Some((e, g));
                        }
                    }
                }
                let (e, g) = best?;
                let own = err(r, t).unwrap_or(f64::INFINITY);
                (e <= tolerance && e < 0.5 * own).then_some((f, g))
            })
            .collect();
        if proposals.is_empty() {
            break;
        }
        moved += proposals.len();
        for (f, g) in proposals {
            seg.face_region[f] = g;
        }
        renumber_regions(mesh, seg);
        *fits = recognise(mesh, curv, seg, tolerance);
    }
    moved
}

/// Recounts regions' areas and triangles from `face_region`, drops empty
/// ones and renumbers by decreasing area (ties by the old id).
fn renumber_regions(mesh: &Mesh, seg: &mut Segmentation) {
    let n = seg.regions.len();
    let mut area = vec![0.0; n];
    let mut faces = vec![0usize; n];
    for (f, &r) in seg.face_region.iter().enumerate() {
        area[r as usize] += mesh.face_area(f);
        faces[r as usize] += 1;
    }
    let mut order: Vec<usize> = (0..n).filter(|&r| faces[r] > 0).collect();
    order.sort_by(|&a, &b| area[b].total_cmp(&area[a]).then(a.cmp(&b)));
    let mut new_id = vec![u32::MAX; n];
    for (k, &r) in order.iter().enumerate() {
        new_id[r] = k as u32;
    }
    for l in seg.face_region.iter_mut() {
        *l = new_id[*l as usize];
    }
    seg.regions = order.iter().enumerate().map(|(k, &r)| crate::geom::segmentation::Region { id: k as u32, surface_type: seg.regions[r].surface_type, area: area[r], faces: faces[r] }).collect();
}

/// Fits `kind`, then refits up to three times on the points within 2.5 rms
/// of the previous fit while at least 60 % of the points are: the
/// few points a segmentation boundary takes from a tangent neighbour (a
/// fillet's first ring on a plane) would otherwise bias a small radius by
/// several per cent. `Fit::points` says how many were kept.
pub fn fit_trimmed(kind: Kind, s: &Sample<'_>, tolerance: f64) -> Result<Fit, FitError> {
    let mut f = fit(kind, s)?;
    for _ in 0..3 {
        // Noise-level fits are left alone; otherwise points beyond 2.5 rms
        // (and beyond a hundredth of the tolerance) go.
        let cut = (2.5 * f.rms).max(0.01 * tolerance);
        if f.rms <= 0.01 * tolerance {
            break;
        }
        let keep: Vec<usize> = (0..s.points.len()).filter(|&i| f.primitive.distance(s.points[i]).abs() <= cut).collect();
        if keep.len() < (s.points.len() * 3).div_ceil(5) || keep.len() == f.points || keep.len() <= kind.dof() {
            break;
        }
        let pick = |a: &[V3]| keep.iter().map(|&i| a[i]).collect::<Vec<V3>>();
        let pick_f = |a: &[f64]| keep.iter().map(|&i| a[i]).collect::<Vec<f64>>();
        let (p, n, k1, k2) = (pick(s.points), pick(s.normals), pick_f(s.k1), pick_f(s.k2));
        match fit(kind, &Sample { points: &p, normals: &n, k1: &k1, k2: &k2 }) {
            Ok(g) if g.rms < f.rms => f = g,
            _ => break,
        }
    }
    Ok(f)
}

/// Vertices a merge test fits at most (evenly taken).
pub const MERGE_TEST_POINTS: usize = 200;

/// A merge test for [`crate::geom::segmentation::segment_with`]: two
/// regions may merge only if their union (up to [`MERGE_TEST_POINTS`] of
/// its vertices, evenly taken) fits one primitive within `tolerance`. The
/// thesis' D_ij looks at surface types, shared boundary and areas only, so
/// on its own it merges a fillet into the cylinder it rounds (both ridges,
/// one much smaller).
///
/// Only kinds both regions' surface types allow are tried ([`candidate_kinds`];
/// a plane region merges only as a plane). A union fits a kind only if each
/// part does, so whether a part fits a kind is computed once per region
/// state (keyed by its first triangle and size; regions are disjoint) and
/// the union is tried only where both do: most refusals cost a cache look-up.
pub fn merge_test<'a>(mesh: &'a Mesh, curv: &'a Curvatures, tolerance: f64) -> impl Fn(&[u32], RegionType, &[u32], RegionType) -> bool + Sync + 'a {
    let cache: std::sync::Mutex<rustc_hash::FxHashMap<(u32, usize, Kind), bool>> = Default::default();
    let fits = move |faces: &[&[u32]], kind: Kind| -> bool {
        // Every step-th triangle's corners, cycling, so the cost is set by
        // MERGE_TEST_POINTS and not by the regions' size (a plate of 400k
        // triangles is tested against each fragment it meets).
        let total: usize = faces.iter().map(|fs| fs.len()).sum();
        let step = total.div_ceil(MERGE_TEST_POINTS).max(1);
        let mut vs: Vec<u32> = faces.iter().flat_map(|fs| fs.iter()).step_by(step).enumerate().map(|(k, &f)| mesh.faces()[f as usize][k % 3]).collect();
        if total < MERGE_TEST_POINTS {
            // Small regions: all their vertices.
            vs = faces.iter().flat_map(|fs| fs.iter()).flat_map(|&f| mesh.faces()[f as usize]).collect();
        }
        vs.sort_unstable();
        vs.dedup();
        vs.retain(|&v| curv.normals[v as usize].iter().all(|x| x.is_finite()));
        let points: Vec<V3> = vs.iter().map(|&v| mesh.positions()[v as usize]).collect();
        let normals: Vec<V3> = vs.iter().map(|&v| curv.normals[v as usize]).collect();
        let k1: Vec<f64> = vs.iter().map(|&v| curv.k1[v as usize]).collect();
        let k2: Vec<f64> = vs.iter().map(|&v| curv.k2[v as usize]).collect();
        let sample = Sample { points: &points, normals: &normals, k1: &k1, k2: &k2 };
        fit(kind, &sample).is_ok_and(|f| f.rms <= tolerance)
    };
    move |a: &[u32], ta: RegionType, b: &[u32], tb: RegionType| {
        let part_fits = |fs: &[u32], kind: Kind| -> bool {
            // A region that did not fit a kind is not tried on it again as it
            // grows (its first triangle stays its own): adding points to a
            // set that misses a surface does not make it fit (bar rms averaging
            // down, which the union test below still guards).
            if cache.lock().unwrap().get(&(fs[0], 0, kind)) == Some(&false) {
                return false;
            }
            let key = (fs[0], fs.len(), kind);
            if let Some(&k) = cache.lock().unwrap().get(&key) {
                return k;
            }
            let k = fits(&[fs], kind);
            cache.lock().unwrap().insert(if k { key } else { (fs[0], 0, kind) }, k);
            k
        };
        // Kinds both surface types allow, simplest first; a kind is tried
        // on the union only where each part fits it.
        let kb = candidate_kinds(tb);
        candidate_kinds(ta).iter().filter(|k| kb.contains(k)).any(|&k| part_fits(a, k) && part_fits(b, k) && fits(&[a, b], k))
    }
}

/// A nominal feature of the product model, in the part frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Nominal {
    pub id: String,
    pub primitive: Primitive,
}

/// How close a fit must be to a nominal feature to realise it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct MatchTolerance {
    /// Axis or normal directions, degrees.
    pub angle_deg: f64,
    /// Axis lines, centres, apexes and plane offsets, length.
    pub position: f64,
    /// Radii, relative.
    pub size: f64,
}

impl MatchTolerance {
    /// 2°, 1 % of the mesh's bounding-box diagonal, 5 % of a radius.
    pub fn for_mesh(mesh: &Mesh) -> Self {
        MatchTolerance { angle_deg: 2.0, position: 0.01 * mesh.bbox_diagonal(), size: 0.05 }
    }
}

fn line_distance(p: V3, a: V3, d: V3) -> f64 {
    let v = sub(p, a);
    norm(sub(v, scale(d, dot(v, d))))
}

/// A normalised misfit (≤ 1 in every term to match), or None for another kind.
pub fn misfit(fit: &Primitive, nominal: &Primitive, tol: &MatchTolerance) -> Option<f64> {
    let ang = |a: V3, b: V3, signed: bool| {
        let c = dot(normalize(a), normalize(b));
        let c = if signed { c } else { c.abs() };
        c.clamp(-1.0, 1.0).acos().to_degrees() / tol.angle_deg
    };
    let size = |a: f64, b: f64| (a - b).abs() / (b.abs().max(1e-300) * tol.size);
    let terms: Vec<f64> = match (fit, nominal) {
        (Primitive::Plane { point: p, normal: n }, Primitive::Plane { point: q, normal: m }) => vec![ang(*n, *m, true), dot(sub(*p, *q), *m).abs() / tol.position],
        (Primitive::Sphere { center: c, radius: r }, Primitive::Sphere { center: d, radius: s }) => vec![norm(sub(*c, *d)) / tol.position, size(*r, *s)],
        (Primitive::Cylinder { axis_point: a, axis_direction: d, radius: r }, Primitive::Cylinder { axis_point: b, axis_direction: e, radius: s }) => {
            vec![ang(*d, *e, false), line_distance(*b, *a, *d) / tol.position, size(*r, *s)]
        }
        (Primitive::Cone { apex: a, axis_direction: d, half_angle_deg: t }, Primitive::Cone { apex: b, axis_direction: e, half_angle_deg: u }) => {
            vec![ang(*d, *e, false), norm(sub(*a, *b)) / tol.position, (t - u).abs() / tol.angle_deg]
        }
        (Primitive::Torus { center: c, axis_direction: d, major_radius: r1, minor_radius: r2 }, Primitive::Torus { center: e, axis_direction: f, major_radius: s1, minor_radius: s2 }) => {
            vec![ang(*d, *f, false), norm(sub(*c, *e)) / tol.position, size(*r1, *s1), size(*r2, *s2)]
        }
        _ => return None,
    };
    let worst = terms.iter().cloned().fold(0.0, f64::max);
    (worst <= 1.0).then(|| terms.iter().sum())
}

/// For each fit (in order), the index of the nominal feature it realises
/// (the smallest misfit within tolerance), or None. Several regions may
/// realise one nominal face (a face split by the segmentation); a region
/// realises at most one.
pub fn match_nominals(fits: &[RegionFit], nominals: &[Nominal], tol: &MatchTolerance) -> Vec<Option<usize>> {
    fits.iter()
        .map(|rf| {
            let f = rf.fit.as_ref()?;
            nominals.iter().enumerate().filter_map(|(i, n)| misfit(&f.primitive, &n.primitive, tol).map(|m| (m, i))).min_by(|a, b| a.0.total_cmp(&b.0)).map(|(_, i)| i)
        })
        .collect()
}
