//! Segmentation, fitting and recognition (issue 5) on the CAD-derived
//! meshes, on generated meshes for the thesis' three boundary types
//! (section 5.7.1), and on bad input. `face_id` is ground truth read by
//! this test only.

use metrograph::geom::curvature::{estimate, Curvatures, Method};
use metrograph::geom::fit::Primitive;
use metrograph::geom::io::ply::read_ply;
use metrograph::geom::mesh::{build_mesh, BuildOptions, Mesh};
use metrograph::geom::recognition::{default_tolerance, merge_test, recognise, refine_boundaries, RegionFit};
use metrograph::geom::segmentation::{segment, segment_with, Params, SegmentError, Segmentation, Stop};
use std::collections::BTreeMap;

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad").join(name)
}

/// The PLY's per-face `face_id` (binary little endian; vertex records are
/// 3 doubles and an int, face records a uchar count, 3 ints and the id).
fn face_ids(bytes: &[u8], n_vertices: usize, n_faces: usize) -> Vec<i32> {
    let h = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let mut pos = h + n_vertices * 28;
    (0..n_faces)
        .map(|_| {
            pos += 13;
            let id = i32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap());
            pos += 4;
            id
        })
        .collect()
}

fn load(part: &str, noise: f64) -> (Mesh, Vec<i32>, serde_json::Value) {
    let bytes = std::fs::read(data(&format!("{part}_20k.ply"))).unwrap();
    let (mut p, f) = read_ply(&bytes).unwrap();
    let ids = face_ids(&bytes, p.len(), f.len());
    let mut rng = metrograph::geom::mesh::generate::SplitMix(7);
    for q in p.iter_mut().filter(|_| noise > 0.0) {
        for c in q.iter_mut() {
            // Irwin–Hall: the sum of 12 uniforms on [0, 1) less 6 is close to a standard normal.
            *c += noise * ((0..12).map(|_| 0.5 * rng.symmetric() + 0.5).sum::<f64>() - 6.0);
        }
    }
    let (mesh, repairs) = build_mesh(p, f, BuildOptions::default()).unwrap();
    assert_eq!(repairs, Default::default(), "the face ids must stay aligned with the triangles");
    let truth = serde_json::from_slice(&std::fs::read(data(&format!("{part}.faces.json"))).unwrap()).unwrap();
    (mesh, ids, truth)
}

/// The pipeline `geom segment` runs by default.
fn run(mesh: &Mesh) -> (Curvatures, Segmentation, Vec<RegionFit>) {
    let c = estimate(mesh, Method::ImplicitQuadric);
    let tol = default_tolerance(mesh, &c);
    let test = merge_test(mesh, &c, tol);
    let params = Params { stop: Stop::Threshold(0.0), ..Params::default() };
    let mut s = segment_with(mesh, &c, &params, Some(&test)).unwrap();
    drop(test);
    let mut fits = recognise(mesh, &c, &s, tol);
    refine_boundaries(mesh, &c, &mut s, &mut fits, tol, 5);
    (c, s, fits)
}

struct Score {
    /// Share of the area in a region whose majority (by area) B-rep face is its own face.
    area_correct: f64,
    /// Share of the area in a region recognised as its majority face's type.
    type_correct: f64,
    /// (majority face, share of the region that is that face, share of the face the region covers) per region.
    majority: Vec<(i32, f64, f64)>,
}

fn score(mesh: &Mesh, ids: &[i32], truth: &serde_json::Value, s: &Segmentation, fits: &[RegionFit]) -> Score {
    let mut by: BTreeMap<(u32, i32), f64> = BTreeMap::new();
    let mut face_area: BTreeMap<i32, f64> = BTreeMap::new();
    let mut total = 0.0;
    for t in 0..mesh.n_faces() {
        let a = mesh.face_area(t);
        *by.entry((s.face_region[t], ids[t])).or_default() += a;
        *face_area.entry(ids[t]).or_default() += a;
        total += a;
    }
    let mut majority = vec![(-1, 0.0, 0.0); s.regions.len()];
    for (&(r, id), &a) in &by {
        let m = &mut majority[r as usize];
        if a > m.1 {
            *m = (id, a, 0.0);
        }
    }
    let (mut correct, mut typed) = (0.0, 0.0);
    for (r, m) in majority.iter_mut().enumerate() {
        correct += m.1;
        let kind = truth["faces"][m.0 as usize]["type"].as_str().unwrap();
        if fits[r].primitive_name() == kind {
            typed += s.regions[r].area;
        }
        m.2 = m.1 / face_area[&m.0];
        m.1 /= s.regions[r].area;
    }
    Score { area_correct: correct / total, type_correct: typed / total, majority }
}

/// Data-first: part, noise (mm), and the least area share and type share.
fn check(part: &str, noise: f64, min_area: f64, min_type: f64) -> (Mesh, Vec<i32>, serde_json::Value, Segmentation, Vec<RegionFit>, Score) {
    let (mesh, ids, truth) = load(part, noise);
    let (_, s, fits) = run(&mesh);
    let sc = score(&mesh, &ids, &truth, &s, &fits);
    eprintln!("{part} noise {noise}: {} regions, area correct {:.2} %, type correct {:.2} %", s.regions.len(), 100.0 * sc.area_correct, 100.0 * sc.type_correct);
    assert!(sc.area_correct >= min_area, "{part} noise {noise}: area correct {:.4} < {min_area}", sc.area_correct);
    assert!(sc.type_correct >= min_type, "{part} noise {noise}: type correct {:.4} < {min_type}", sc.type_correct);
    (mesh, ids, truth, s, fits, sc)
}

/// The block in another unit segments into the same regions with the
/// same primitives, their lengths scaled. (At 1e-9 it gave 34 regions
/// instead of 25: the fits' Levenberg–Marquardt difference step had an
/// absolute floor; the fits now run on points in their own RMS unit.)
#[test]
fn segmentation_does_not_depend_on_the_unit() {
    let (mesh, _, _) = load("block", 0.0);
    let (_, s, fits) = run(&mesh);
    let kinds = |fits: &[RegionFit]| -> Vec<(String, Option<f64>)> {
        fits.iter()
            .map(|r| {
                let kind = r.fit.as_ref().map_or("free-form", |f| f.primitive.kind().name()).to_string();
                match r.fit.as_ref().map(|f| &f.primitive) {
                    Some(Primitive::Cylinder { radius, .. }) | Some(Primitive::Sphere { radius, .. }) => (kind, Some(*radius)),
                    _ => (kind, None),
                }
            })
            .collect()
    };
    for k in [1e-9, 1e9] {
        let p: Vec<[f64; 3]> = mesh.positions().iter().map(|q| [k * q[0], k * q[1], k * q[2]]).collect();
        let f: Vec<[u64; 3]> = mesh.faces().iter().map(|t| t.map(u64::from)).collect();
        let (scaled, _) = build_mesh(p, f, BuildOptions::default()).unwrap();
        let (_, sk, fk) = run(&scaled);
        assert_eq!(sk.regions.len(), s.regions.len(), "× {k:e}");
        for ((a, ra), (b, rb)) in kinds(&fits).into_iter().zip(kinds(&fk)) {
            assert_eq!(a, b, "× {k:e}");
            if let (Some(ra), Some(rb)) = (ra, rb) {
                assert!((rb / k - ra).abs() < 1e-9 * ra, "× {k:e}: radius {} against {ra}", rb / k);
            }
        }
    }
}

#[test]
fn issue5_cad_meshes_segment_into_their_faces() {
    for part in ["pump_cover", "block", "turned"] {
        let (_, _, truth, s, fits, sc) = check(part, 0.0, 0.95, 0.90);
        // Every region recognised as a cylinder or sphere whose majority face
        // is one: radius within 0.1 % of nominal.
        let mut checked = 0;
        for (r, rf) in fits.iter().enumerate() {
            let (face, purity, cover) = sc.majority[r];
            let nominal = &truth["faces"][face as usize];
            let radius = match rf.fit.as_ref().map(|f| &f.primitive) {
                Some(Primitive::Cylinder { radius, .. }) if nominal["type"] == "cylinder" => *radius,
                Some(Primitive::Sphere { radius, .. }) if nominal["type"] == "sphere" => *radius,
                _ => continue,
            };
            let _ = (purity, cover);
            let want = nominal["radius"].as_f64().unwrap();
            assert!(((radius - want) / want).abs() < 1e-3, "{part} region {r} (face {face}): radius {radius} vs {want}");
            checked += 1;
        }
        eprintln!("{part}: {checked} cylinder/sphere radii within 0.1 %; {} regions", s.regions.len());
        assert!(checked >= 4, "{part}: only {checked} cylinders or spheres to check");
    }
}

#[test]
fn issue5_turned_part_with_scanner_noise() {
    // 0.01 mm Gaussian on every coordinate (laser-scanner level).
    check("turned", 0.01, 0.90, 0.90);
}

/// A height field z = f(x) over x ∈ [−a, a], y ∈ [0, a], `n` cells across x.
fn height_field(a: f64, n: usize, f: impl Fn(f64) -> f64) -> Mesh {
    let (nx, ny) = (n, n / 2);
    let h = 2.0 * a / nx as f64;
    let mut p = Vec::new();
    for j in 0..=ny {
        for i in 0..=nx {
            let x = -a + i as f64 * h;
            p.push([x, j as f64 * h, f(x)]);
        }
    }
    let id = |i: usize, j: usize| (j * (nx + 1) + i) as u64;
    let mut t = Vec::new();
    for j in 0..ny {
        for i in 0..nx {
            let (q, r, s, u) = (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
            t.push([q, r, s]);
            t.push([q, s, u]);
        }
    }
    build_mesh(p, t, BuildOptions::default()).unwrap().0
}

/// Two regions, split at x = 0: the region holding most of each side, and
/// the share of the area on the right side of the split.
fn check_boundary(name: &str, mesh: &Mesh, kinds: [&str; 2], min_correct: f64) {
    let (_, s, fits) = run(mesh);
    let p = mesh.positions();
    let mut side: BTreeMap<(bool, u32), f64> = BTreeMap::new();
    let mut total = 0.0;
    for (t, tri) in mesh.faces().iter().enumerate() {
        let cx = (p[tri[0] as usize][0] + p[tri[1] as usize][0] + p[tri[2] as usize][0]) / 3.0;
        let a = mesh.face_area(t);
        *side.entry((cx > 0.0, s.face_region[t])).or_default() += a;
        total += a;
    }
    let best = |right: bool| side.iter().filter(|(k, _)| k.0 == right).max_by(|a, b| a.1.total_cmp(b.1)).map(|(k, a)| (k.1, *a)).unwrap();
    let (l, r) = (best(false), best(true));
    let correct = (l.1 + r.1) / total;
    let names = [fits[l.0 as usize].primitive_name(), fits[r.0 as usize].primitive_name()];
    eprintln!("{name}: {} regions, {:.2} % of the area on its side, recognised {names:?}; {:?}; {:?}", s.regions.len(), 100.0 * correct, s.report, fits.iter().map(|f| f.note.clone()).collect::<Vec<_>>());
    assert_ne!(l.0, r.0, "{name}: both sides in one region");
    assert!(correct >= min_correct, "{name}: {correct:.4} of the area on its side");
    assert_eq!(names, kinds, "{name}: recognised kinds");
}

#[test]
fn thesis_5_7_1_sharp_tangent_and_curvature_edges() {
    // G0: two planes meeting at a 30° crease.
    let t30 = 30f64.to_radians().tan();
    check_boundary("G0 sharp edge", &height_field(20.0, 80, |x| if x > 0.0 { t30 * x } else { 0.0 }), ["plane", "plane"], 0.99);
    // G1: a plane running tangentially into a cylinder of radius 15.
    check_boundary("G1 tangent edge", &height_field(12.0, 96, |x| if x > 0.0 { 15.0 - (225.0 - x * x).sqrt() } else { 0.0 }), ["plane", "cylinder"], 0.95);
    // G2: a plane into a cubic, z = x³/200: curvature starts from zero, so
    // the boundary shows only in how the curvature grows.
    check_boundary("G2 curvature edge", &height_field(12.0, 96, |x| if x > 0.0 { x * x * x / 200.0 } else { 0.0 }), ["plane", "freeform"], 0.85);
}

#[test]
fn connected_labelling_is_the_connected_components() {
    use metrograph::geom::mesh::VertexAdjacency;
    use metrograph::geom::segmentation::regions_connected::regions_connected;
    let mesh = height_field(10.0, 60, |_| 0.0);
    let adj = VertexAdjacency::of(&mesh);
    let mut rng = metrograph::geom::mesh::generate::SplitMix(3);
    let class: Vec<i32> = (0..mesh.n_vertices()).map(|_| (rng.next_u64() % 3) as i32).collect();
    let (labels, n) = regions_connected(&adj, &class);
    // Breadth-first search from each unlabelled vertex gives the same partition.
    let mut bfs = vec![u32::MAX; mesh.n_vertices()];
    let mut count = 0;
    for s in 0..mesh.n_vertices() {
        if bfs[s] != u32::MAX {
            continue;
        }
        let mut stack = vec![s as u32];
        bfs[s] = count;
        while let Some(v) = stack.pop() {
            for &u in adj.neighbours(v) {
                if bfs[u as usize] == u32::MAX && class[u as usize] == class[v as usize] {
                    bfs[u as usize] = count;
                    stack.push(u);
                }
            }
        }
        count += 1;
    }
    assert_eq!(n, count as usize);
    assert_eq!(labels, bfs, "numbered by lowest vertex, the two labellings agree");
}

#[test]
fn bad_input_is_reported_not_guessed() {
    // One triangle: no vertex has a curvature, so there is nothing to classify.
    let (tri, _) = build_mesh(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]], vec![[0, 1, 2]], BuildOptions::default()).unwrap();
    let c = estimate(&tri, Method::ImplicitQuadric);
    assert_eq!(segment(&tri, &c, &Params::default()).unwrap_err(), SegmentError::NoFiniteCurvature(3));

    // A region too small to fit (one triangle, 3 points): not fitted, and why.
    let mesh = height_field(10.0, 40, |_| 0.0);
    let (_, mut s, _) = run(&mesh);
    let id = s.regions.len() as u32;
    s.face_region[0] = id;
    s.regions.push(metrograph::geom::segmentation::Region { id, surface_type: Some(5), area: 0.0, faces: 1 });
    let c = estimate(&mesh, Method::ImplicitQuadric);
    let fits = recognise(&mesh, &c, &s, default_tolerance(&mesh, &c));
    assert!(fits[id as usize].fit.is_none());
    assert!(fits[id as usize].note.as_deref().unwrap_or("").contains("needs at least 4 points, the region has 3"), "{:?}", fits[id as usize].note);

    // A strip one cell wide: every vertex on the boundary, none with a
    // curvature: the same clear error.
    let (strip, _) = build_mesh((0..20).flat_map(|i| [[i as f64, 0.0, 0.0], [i as f64, 1.0, 0.0]]).collect(), (0..19u64).flat_map(|i| [[2 * i, 2 * i + 2, 2 * i + 1], [2 * i + 1, 2 * i + 2, 2 * i + 3]]).collect(), BuildOptions::default()).unwrap();
    let c = estimate(&strip, Method::ImplicitQuadric);
    assert_eq!(segment(&strip, &c, &Params::default()).unwrap_err(), SegmentError::NoFiniteCurvature(40));

    // A single planar face: one region, a plane.
    let (_, s, fits) = run(&height_field(10.0, 40, |_| 0.0));
    assert_eq!(s.regions.len(), 1, "one planar face, one region");
    assert_eq!(fits[0].primitive_name(), "plane");

    // Every vertex an edge vertex (δ = 0): untyped crease patches, still a partition.
    let mesh = height_field(10.0, 40, |x| (x * 0.3).sin());
    let c = estimate(&mesh, Method::ImplicitQuadric);
    let s = segment(&mesh, &c, &Params { edge_delta: Some(0.0), edge_normalised: false, ..Params::default() }).unwrap();
    // (All but the vertices at the minimum curvedness, the sine's inflexion line.)
    assert!(s.report.edge_vertices * 100 >= 95 * mesh.n_vertices(), "{} edge vertices of {}", s.report.edge_vertices, mesh.n_vertices());
    assert_eq!(s.face_region.len(), mesh.n_faces());
    assert!(s.face_region.iter().all(|&r| (r as usize) < s.regions.len()));

    // NaN curvatures: counted where some are; an error where all are.
    let mut bad = c.clone();
    for v in 0..10 {
        bad.k1[v] = f64::NAN;
    }
    let s = segment(&mesh, &bad, &Params::default()).unwrap();
    assert_eq!(s.report.non_finite_curvatures, 10);
    bad.k1.iter_mut().for_each(|k| *k = f64::NAN);
    assert_eq!(segment(&mesh, &bad, &Params::default()).unwrap_err(), SegmentError::NoFiniteCurvature(mesh.n_vertices()));
    // Scans that cannot be meshed: too few points, a NaN, all on one line.
    use metrograph::geom::triangulate_scan::{triangulate_scan, TriangulateError};
    assert_eq!(triangulate_scan(&[[0.0; 3], [1.0, 0.0, 0.0]], 4.0).unwrap_err(), TriangulateError::TooFew(2));
    assert_eq!(triangulate_scan(&[[0.0; 3], [1.0, 0.0, 0.0], [0.0, f64::NAN, 0.0]], 4.0).unwrap_err(), TriangulateError::NonFinite(2));
    let line: Vec<[f64; 3]> = (0..50).map(|i| [i as f64 * 0.1, 0.0, 0.0]).collect();
    assert_eq!(triangulate_scan(&line, 4.0).unwrap_err(), TriangulateError::Degenerate);
    // Arrays of another mesh.
    bad.k1.truncate(5);
    assert!(matches!(segment(&mesh, &bad, &Params::default()), Err(SegmentError::Mismatch { .. })));
}

#[test]
fn issue5_simulated_laser_scan_once_triangulated() {
    use metrograph::geom::triangulate_scan::triangulate_scan;
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisensor/pump_cover/scan_view3.ply");
    let bytes = std::fs::read(path).unwrap();
    let (p, f) = read_ply(&bytes).unwrap();
    assert!(f.is_empty(), "a scan is points only");
    // Records: 3 doubles, int face_id (ground truth, read here only), float range_noise.
    let h = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let ids: Vec<i32> = (0..p.len()).map(|i| i32::from_le_bytes(bytes[h + 32 * i + 24..h + 32 * i + 28].try_into().unwrap())).collect();
    let scan = triangulate_scan(&p, 4.0).unwrap();
    assert_eq!(scan.overlaps, 0, "along the estimated view no two points coincide");
    let by_bits: std::collections::HashMap<[u64; 3], usize> = p.iter().enumerate().map(|(i, q)| (q.map(f64::to_bits), i)).collect();
    let (mesh, _) = build_mesh(p.clone(), scan.faces.iter().map(|t| t.map(u64::from)).collect(), BuildOptions::default()).unwrap();
    // A triangle's true face: the one most of its points carry (the builder
    // may split a non-manifold vertex, so points are found by coordinates).
    let vid: Vec<i32> = mesh.positions().iter().map(|q| ids[by_bits[&q.map(f64::to_bits)]]).collect();
    let tri_ids: Vec<i32> = mesh.faces().iter().map(|t| if vid[t[1] as usize] == vid[t[2] as usize] { vid[t[1] as usize] } else { vid[t[0] as usize] }).collect();
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(data("pump_cover.faces.json")).unwrap()).unwrap();
    let (_, s, fits) = run(&mesh);
    let sc = score(&mesh, &tri_ids, &truth, &s, &fits);
    eprintln!("pump cover scan view 3: {} regions, area correct {:.2} %, type correct {:.2} %", s.regions.len(), 100.0 * sc.area_correct, 100.0 * sc.type_correct);
    assert!(sc.area_correct >= 0.90, "area correct {:.4}", sc.area_correct);
}
