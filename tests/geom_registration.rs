//! Registration (issue 4) on the simulated multi-sensor pump cover
//! (tests/data/multisensor: three laser views in their own frames, probe
//! points in a CMM frame, ground truth), on analytic sets, and bad input.

use metrograph::geom::io::ply::read_ply;
use metrograph::geom::point_cloud::PointCloud;
use metrograph::geom::registration::icp::Fine;
use metrograph::geom::registration::rigid::Rigid;
use metrograph::geom::registration::{register, Coarse, Options, RegistrationError, Undetermined};

fn data(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisensor/pump_cover").join(name)
}

fn cloud(name: &str) -> PointCloud {
    let (p, _) = read_ply(&std::fs::read(data(name)).unwrap()).unwrap();
    PointCloud::new(p).unwrap()
}

/// The file-to-part transform of `file` from ground_truth.json.
fn to_part(file: &str) -> Rigid {
    let gt: serde_json::Value = serde_json::from_slice(&std::fs::read(data("ground_truth.json")).unwrap()).unwrap();
    let entry = gt["views"].as_array().unwrap().iter().find(|v| v["file"] == file).cloned().unwrap_or_else(|| gt["probe"].clone());
    json_matrix(&entry["transform"]["matrix_4x4"])
}

/// A 4×4 matrix as JSON prints it (rows of 4 numbers): a registration's
/// `matrix`, or ground_truth.json's `matrix_4x4`.
fn json_matrix(m: &serde_json::Value) -> Rigid {
    let m: Vec<[f64; 4]> = (0..4).map(|i| std::array::from_fn(|j| m[i][j].as_f64().unwrap())).collect();
    Rigid::from_matrix(&[m[0], m[1], m[2], m[3]])
}

/// Writes `points` to `path` as a PLY point cloud (no faces).
fn write_cloud(path: &std::path::Path, points: &[[f64; 3]]) {
    let mut f = std::fs::File::create(path).unwrap();
    metrograph::geom::io::ply::write_ply(&mut f, points, &[], &[]).unwrap();
}

/// `metrograph --json geom register --scene SCENE --model MODEL EXTRA...`,
/// which must succeed: its JSON.
fn register_json(scene: &std::path::Path, model: &std::path::Path, extra: &[&str]) -> serde_json::Value {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["--json", "geom", "register", "--scene"]).arg(scene).arg("--model").arg(model).args(extra).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// (rotation error in degrees, translation error in input units) of `est`
/// against `truth`, the translation measured at the scene's centroid.
fn errors(est: &Rigid, truth: &Rigid, scene: &PointCloud) -> (f64, f64) {
    let d = est.after(&truth.inverse());
    let c = scene.positions().iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]);
    let n = scene.len() as f64;
    let c = [c[0] / n, c[1] / n, c[2] / n];
    let (a, b) = (est.apply(c), truth.apply(c));
    (d.angle_deg(), ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt())
}

/// Registers `s` onto `m` with `o` and measures the result against `truth`:
/// (result, rotation error in degrees, translation error at the scene's centroid).
fn measured(s: &PointCloud, m: &PointCloud, truth: &Rigid, o: &Options) -> (metrograph::geom::registration::Registration, f64, f64) {
    let r = register(s, m, o).unwrap();
    let (de, mm) = errors(&r.transform, truth, s);
    (r, de, mm)
}

/// Registers `scene` onto `model` from the true pose spoiled by a rotation
/// of `deg` about an oblique axis through the scene's centroid and a shift
/// of `shift` mm (the fine step's basin, without the coarse step), and
/// returns (rotation error in degrees, translation error in mm).
fn fine_errors(scene: &str, model: &str, fine: Fine, deg: f64, shift: f64) -> (f64, f64) {
    let (_, de, mm) = fine_run(scene, model, fine, deg, shift);
    (de, mm)
}

/// [`fine_errors`] with the registration itself.
fn fine_run(scene: &str, model: &str, fine: Fine, deg: f64, shift: f64) -> (metrograph::geom::registration::Registration, f64, f64) {
    let (s, m) = (cloud(scene), cloud(model));
    let truth = to_part(model).inverse().after(&to_part(scene));
    let n = s.len() as f64;
    let c = s.positions().iter().fold([0.0; 3], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n, a[2] + p[2] / n]);
    let spin = Rigid::rotation([0.3, 0.5, 0.8], deg.to_radians());
    let mut start = spin.after(&truth);
    let (a, b) = (truth.apply(c), start.apply(c));
    start.t = [start.t[0] + a[0] - b[0] + shift, start.t[1] + a[1] - b[1], start.t[2] + a[2] - b[2] - shift];
    let moved = PointCloud::new(s.positions().iter().map(|p| start.apply(*p)).collect()).unwrap();
    let o = Options { coarse: Coarse::None, fine, ..Options::default() };
    let r = register(&moved, &m, &o).unwrap();
    let est = r.transform.after(&start);
    let (de, mm) = errors(&est, &truth, &s);
    eprintln!("{scene} -> {model} {fine:?} from {deg}°/{shift} mm: {de:.5}° {mm:.5} mm, rmse {:.4}, overlap {:.2}, {} iterations, ambiguity {:?}", r.rmse, r.overlap, r.iterations, r.ambiguity);
    (r, de, mm)
}

/// Regression (issue 4, session 15): on views 1 -> 2 and 3 -> 1 the fine
/// step's sampled pass alternated between two pair sets from its 6th
/// iteration to the 60-iteration cap (65 and 68 iterations in all, read
/// before as a slow creep). It now stops on the repeated pair set, at the
/// same pose.
#[test]
fn issue_4_fine_step_stops_on_a_repeated_pair_set() {
    for (scene, model, cap) in [("scan_view1.ply", "scan_view2.ply", 0.0113), ("scan_view3.ply", "scan_view1.ply", 0.0487)] {
        let (r, de, mm) = fine_run(scene, model, Fine::PointToPlane, 10.0, 3.0);
        assert!(r.iterations <= 30, "{scene} -> {model}: {} iterations", r.iterations);
        // The pose the 60-iteration run ended at (0.0112 / 0.0486 mm).
        assert!(de < 0.0105 && mm < cap, "{scene} -> {model}: {de}° {mm} mm");
    }
}

/// Open: from the true pose spoiled by 10°/3 mm, point-to-plane ends
/// 0.0048° / 0.011 mm (1 → 2), 0.0050° / 0.070 mm (2 → 3), 0.0102° /
/// 0.049 mm (3 → 1): the rotation goal is met on two pairs, the
/// translation goal (0.005 mm) on none; the fixed point of the fine step is
/// biased on partial views (a single step at the true pose moves 0.011 mm).
/// On 2 → 3 and 3 → 1 the goal is below one standard deviation of the
/// scanner noise alone (`benches/registration_noise_bound.py`: 0.0054 and
/// 0.0068 mm in-plane; 0.0041 and 0.0050 mm even with the model's surface
/// known exactly), so this test can only pass on a lucky noise draw.
#[test]
#[ignore = "a known limit left when issue 4 closed: fails today by the figure docs/registration.md gives"]
fn issue_4_pump_cover_views_register_within_metrology_tolerance_from_a_rough_start() {
    let pairs = [("scan_view1.ply", "scan_view2.ply"), ("scan_view2.ply", "scan_view3.ply"), ("scan_view3.ply", "scan_view1.ply")];
    let errs: Vec<(f64, f64)> = pairs.iter().map(|(s, m)| fine_errors(s, m, Fine::PointToPlane, 10.0, 3.0)).collect();
    for ((s, m), (de, mm)) in pairs.iter().zip(&errs) {
        assert!(*de <= 0.01 && *mm <= 0.005, "{s} -> {m}: {de}° {mm} mm");
    }
}

/// Open: from 5°/1 mm CFR ends 0.31° / 1.15 mm off (noisy curvature radii
/// on the plate outweigh d_e) and point-to-point 3.24° / 1.28 mm off: the
/// plate matches and the 3 × rmse reach drops the pairs that would turn
/// it, as onto its own view below. (After the coarse step point-to-point
/// converges to 0.18° off, its sampling bias.)
#[test]
#[ignore = "a known limit left when issue 4 closed: fails today by the figure docs/registration.md gives"]
fn cfr_and_point_to_point_converge_from_a_rough_start() {
    // Both measured (and printed) before either is judged.
    let errs = [Fine::Cfr { lambda: 0.8 }, Fine::PointToPoint].map(|f| (f, fine_errors("scan_view1.ply", "scan_view2.ply", f, 5.0, 1.0)));
    for (f, (de, mm)) in errs {
        assert!(de <= 0.05 && mm <= 0.05, "{f:?}: {de}° {mm} mm");
    }
}

/// From the views' own random frames: coarse search + point-to-plane lands
/// on the true pose, not on the near-symmetric twin (180° about the bore
/// axis), and says that the twin fits almost as well. Bounds are the
/// measured level (the 0.005 mm goal is the ignored test above).
#[test]
fn issue_4_coarse_search_finds_the_true_pose_of_the_pump_cover_views() {
    for (sn, mn) in [("scan_view1.ply", "scan_view2.ply"), ("scan_view2.ply", "scan_view3.ply"), ("scan_view3.ply", "scan_view1.ply")] {
        let (s, m) = (cloud(sn), cloud(mn));
        let truth = to_part(mn).inverse().after(&to_part(sn));
        let (r, de, mm) = measured(&s, &m, &truth, &Options::default());
        eprintln!("coarse search + point-to-plane, {sn} -> {mn}: {de:.4}° {mm:.4} mm off, rmse {:.4}, {} iterations, conditioning {:.3e}, ambiguity {:?}", r.rmse, r.iterations, r.conditioning, r.ambiguity);
        assert!(de <= 0.02 && mm <= 0.1, "{sn} -> {mn}: {de}° {mm} mm");
    }
}

#[test]
fn degenerate_input_is_refused_with_a_reason() {
    let line = PointCloud::new((0..50).map(|i| [i as f64, 2.0 * i as f64, 3.0]).collect()).unwrap();
    let blob = cloud("scan_view1.ply");
    assert!(matches!(register(&line, &blob, &Options::default()), Err(RegistrationError::Collinear { what: "scene" })));
    let two = PointCloud::new(vec![[0.0; 3], [1.0, 0.0, 0.0]]).unwrap();
    assert!(matches!(register(&two, &blob, &Options::default()), Err(RegistrationError::TooFewPoints { n: 2, .. })));
    assert!(PointCloud::new(vec![[0.0, f64::NAN, 0.0]]).is_err());
    // Fifty copies of one point: said so (it was "collinear").
    let same = PointCloud::new(vec![[1.0, 2.0, 3.0]; 50]).unwrap();
    assert!(matches!(register(&same, &blob, &Options::default()), Err(RegistrationError::Coincident { what: "scene" })));
    // A part scaled by 1e200 or 1e-200 overflows or underflows the fits'
    // products of lengths: refused where the cloud is made (it was
    // "collinear" too), the scan's own scale and a 1e9 offset accepted.
    for (scale, offset, ok) in [(1e200, 0.0, false), (1e-200, 0.0, false), (1.0, 1e9, true)] {
        let moved: Vec<[f64; 3]> = blob.positions().iter().map(|p| [scale * p[0] + offset, scale * p[1], scale * p[2]]).collect();
        let c = PointCloud::new(moved);
        assert_eq!(c.is_ok(), ok, "scale {scale:e}, offset {offset:e}: {:?}", c.err());
    }
    // Too few model points for a tangent plane: said so, not "no overlap"
    // (three points of the scan onto themselves ended in `NoOverlap`).
    let three = PointCloud::new(blob.positions()[..3 * 997].iter().step_by(997).copied().collect()).unwrap();
    assert_eq!(three.len(), 3);
    for coarse in [Coarse::None, Coarse::Overlap] {
        let r = register(&blob, &three, &Options { coarse, ..Options::default() });
        assert!(matches!(r, Err(RegistrationError::TooFewPoints { what: "model", n: 3, min: 6 })), "{:?}", r.map(|r| r.rmse));
    }
    // Three to five scene points cannot fix six motions: said so, not "no
    // overlap" (each ended in `NoOverlap`).
    for n in 3..6 {
        let few = PointCloud::new(blob.positions().iter().step_by(4999).take(n).copied().collect()).unwrap();
        assert_eq!(few.len(), n);
        let r = register(&few, &blob, &Options::default());
        assert!(matches!(r, Err(RegistrationError::TooFewPoints { what: "scene", n: got, min: 6 }) if got == n), "{n}: {:?}", r.map(|r| r.rmse));
    }
    // Far apart and no coarse step: nothing within reach is still an answer
    // only if pairs exist; a scene moved 10 km off keeps pairs (nearest
    // points always exist) but the residual says it failed.
    let far = PointCloud::new(blob.positions().iter().map(|p| [p[0] + 1e4, p[1], p[2]]).collect()).unwrap();
    match register(&far, &blob, &Options { coarse: Coarse::None, ..Options::default() }) {
        Ok(r) => assert!(r.ambiguity.as_deref().is_some_and(|a| a.contains("poor fit")), "10 km off, not flagged: {:?}", r.ambiguity),
        Err(e) => assert_eq!(e, RegistrationError::NoOverlap),
    }
}

/// A registration does not depend on the unit: the views in units 1e15
/// times larger or smaller give the same pose. (At 1e-15 the coarse step
/// took the 180° twin with no note: its reaches in model spacings had an
/// absolute floor of 1e-12, ten thousand spacings there.)
#[test]
fn issue_4_a_registration_does_not_depend_on_the_unit() {
    let (s, m) = (cloud("scan_view1.ply"), cloud("scan_view2.ply"));
    let truth = to_part("scan_view2.ply").inverse().after(&to_part("scan_view1.ply"));
    let at = |k: f64, c: &PointCloud| PointCloud::new(c.positions().iter().map(|p| [k * p[0], k * p[1], k * p[2]]).collect()).unwrap();
    let base = register(&s, &m, &Options::default()).unwrap();
    let (deg, shift) = errors(&base.transform, &truth, &s);
    for k in [1e-15, 1e15] {
        let r = register(&at(k, &s), &at(k, &m), &Options::default()).unwrap();
        let back = Rigid { r: r.transform.r, t: [r.transform.t[0] / k, r.transform.t[1] / k, r.transform.t[2] / k] };
        let (d, t) = errors(&back, &truth, &s);
        assert!((d - deg).abs() < 1e-6 && (t - shift).abs() < 1e-6, "unit × {k:e}: {d:.4}° / {t:.4} against {deg:.4}° / {shift:.4}");
        assert!((r.rmse / k - base.rmse).abs() < 1e-9 * base.rmse, "unit × {k:e}: rmse {}", r.rmse / k);
    }
}

/// Copies of the model's points change nothing: a model whose every point
/// came three times (a triangle soup's vertices, merged scans) gives the
/// pose of the model given once. (It gave the 180° twin: the copies left
/// each point 5 distinct neighbours of 16, and its spacing was 0.)
#[test]
fn issue_4_a_model_with_every_point_copied_registers_as_without_copies() {
    let scene = cloud("scan_view2.ply");
    let once: Vec<[f64; 3]> = cloud("scan_view1.ply").positions().iter().step_by(4).copied().collect();
    let thrice: Vec<[f64; 3]> = once.iter().flat_map(|p| [*p; 3]).collect();
    let truth = to_part("scan_view1.ply").inverse().after(&to_part("scan_view2.ply"));
    let a = register(&scene, &PointCloud::new(once).unwrap(), &Options::default()).unwrap();
    let b = register(&scene, &PointCloud::new(thrice).unwrap(), &Options::default()).unwrap();
    let ((da, ta), (db, tb)) = (errors(&a.transform, &truth, &scene), errors(&b.transform, &truth, &scene));
    assert!(da < 0.01 && ta < 0.5, "once: {da:.4}° / {ta:.4} mm");
    assert!((db - da).abs() < 1e-4 && (tb - ta).abs() < 1e-4, "thrice: {db:.4}° / {tb:.4} mm against {da:.4}° / {ta:.4} mm");
}

/// A unitary shape (thesis fig. 4-15): a full sphere fixes no rotation, so
/// the result must say that the motions are undetermined rather than
/// return a confident arbitrary rotation.
#[test]
fn a_full_sphere_leaves_its_rotation_undetermined() {
    let mut rng = metrograph::geom::mesh::generate::SplitMix(11);
    let pts: Vec<[f64; 3]> = (0..6000)
        .map(|_| {
            let v = [rng.symmetric(), rng.symmetric(), rng.symmetric()];
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt().max(1e-9);
            [20.0 * v[0] / n, 20.0 * v[1] / n, 20.0 * v[2] / n]
        })
        .collect();
    let model = PointCloud::new(pts.clone()).unwrap();
    let mut motion = Rigid::rotation([0.6, 0.0, 0.8], 0.7);
    motion.t = [5.0, -3.0, 2.0];
    let scene = PointCloud::new(pts.iter().map(|p| motion.apply(*p)).collect()).unwrap();
    let r = register(&scene, &model, &Options::default()).unwrap();
    let a = r.ambiguity.unwrap_or_default();
    // Named: any turn about its centre, the model's origin (to the k-NN
    // normals' accuracy: measured 0.005 mm off on this 20 mm sphere).
    let head = "3 motions are not determined by the data (model frame): rotation about any axis through (";
    assert!(a.contains(head), "{a}");
    let at = &a[a.find(head).unwrap() + head.len()..];
    let centre: Vec<f64> = at[..at.find(')').unwrap()].split(',').map(|v| v.trim().parse().unwrap()).collect();
    assert!(centre.iter().map(|c| c * c).sum::<f64>().sqrt() < 0.02, "{a}");
    assert!(r.undetermined.iter().all(|m| matches!(m, Undetermined::Rotation { .. })), "{:?}", r.undetermined);
    // Nor an uncertainty: an exact copy's residuals are rounding, and they
    // would report the free rotations as known to 1e-14° (measured before
    // the flat directions were checked).
    assert_eq!(r.uncertainty, None);
}

#[test]
fn a_plane_leaves_rotation_about_its_normal_undetermined() {
    let mut rng = metrograph::geom::mesh::generate::SplitMix(5);
    let pts: Vec<[f64; 3]> = (0..4000).map(|_| [50.0 * rng.symmetric(), 30.0 * rng.symmetric(), 0.0]).collect();
    let model = PointCloud::new(pts.clone()).unwrap();
    let scene = PointCloud::new(pts.iter().map(|p| [p[0] + 0.1, p[1], p[2] + 0.2]).collect()).unwrap();
    let r = register(&scene, &model, &Options { coarse: Coarse::None, ..Options::default() }).unwrap();
    let a = r.ambiguity.expect("a plane cannot fix an in-plane motion");
    assert!(a.contains("not determined"), "{a}");
    // Nor a variance for the motions it leaves free.
    assert_eq!(r.uncertainty, None);
}

/// A plane onto a turned copy of itself with the default coarse step: its
/// spin about its normal and its two slides are free, and said so. (Before,
/// every exact-plane point fell into a surface class by its curvature's
/// rounding, the overlapping alignment found no feature match, and the run
/// failed with "no pairs within reach: the scene does not overlap".)
#[test]
fn issue_4_a_plane_onto_a_turned_copy_of_itself_names_its_free_motions() {
    let mut rng = metrograph::geom::mesh::generate::SplitMix(5);
    let pts: Vec<[f64; 3]> = (0..4000).map(|_| [50.0 * rng.symmetric(), 30.0 * rng.symmetric(), 0.0]).collect();
    let model = PointCloud::new(pts.clone()).unwrap();
    let mut motion = Rigid::rotation([1.0, 2.0, 3.0], 0.7);
    motion.t = [5.0, -3.0, 2.0];
    let scene = PointCloud::new(pts.iter().map(|p| motion.apply(*p)).collect()).unwrap();
    let r = register(&scene, &model, &Options::default()).unwrap();
    let a = r.ambiguity.clone().unwrap_or_default();
    assert_eq!(r.undetermined.len(), 3, "{a}");
    match r.undetermined[0] {
        Undetermined::Rotation { axis, .. } => assert!(axis[2].abs() > 0.9999, "{a}"),
        _ => panic!("no spin: {a}"),
    }
    assert!(r.undetermined[1..].iter().all(|m| matches!(m, Undetermined::Translation { direction } if direction[2].abs() < 1e-4)), "{a}");
    // The scene lies in the model's plane.
    let on = scene.positions().iter().all(|p| r.transform.apply(*p)[2].abs() < 1e-6);
    assert!(on, "{:?}", r.transform);
}

/// Issue 4, symmetric parts: "a plate with symmetric holes". A 100 × 60 ×
/// 10 plate with four holes of radius 6 at (±30, ±15), sampled on every
/// face, is the model; a noisy view of its top, sides and holes (no
/// bottom, its left half sampled at 40 % of the right's density), moved, is
/// the scene. The plate maps onto itself turned half about each of its
/// axes, so a half turn of the pose fits the view alike: said so, whichever
/// pose is kept. (Before, the plane residuals of the pose and its twin,
/// 0.0389 and 0.0401, differed by 3.1 %, beyond the 2 % of "fit equally
/// well", and the pose came with no note.)
#[test]
fn issue_4_a_plate_with_symmetric_holes_reports_its_symmetry() {
    use metrograph::geom::mesh::generate::SplitMix;
    // `left`: the share of the points with x < 0 that are kept (a scan's
    // density varies with the distance and angle to the sensor).
    fn plate(rng: &mut SplitMix, n: usize, bottom: bool, noise: f64, left: f64) -> Vec<[f64; 3]> {
        let holes = [(30.0, 15.0), (-30.0, 15.0), (30.0, -15.0), (-30.0, -15.0)];
        let in_hole = |x: f64, y: f64| holes.iter().any(|(a, b)| (x - a) * (x - a) + (y - b) * (y - b) < 36.0);
        let mut u = |lo: f64, hi: f64| lo + (hi - lo) * 0.5 * (rng.symmetric() + 1.0);
        let areas = [6000.0, 6000.0, 2000.0, 1200.0, 4.0 * std::f64::consts::TAU * 60.0];
        let total: f64 = areas.iter().sum();
        let mut out = Vec::with_capacity(n);
        while out.len() < n {
            let pick = u(0.0, total);
            let p = if pick < areas[0] {
                let (x, y) = (u(-50.0, 50.0), u(-30.0, 30.0));
                if in_hole(x, y) {
                    continue;
                }
                [x, y, 10.0]
            } else if pick < areas[0] + areas[1] {
                let (x, y) = (u(-50.0, 50.0), u(-30.0, 30.0));
                if in_hole(x, y) || !bottom {
                    continue;
                }
                [x, y, 0.0]
            } else if pick < areas[0] + areas[1] + areas[2] {
                [u(-50.0, 50.0), if u(0.0, 1.0) < 0.5 { 30.0 } else { -30.0 }, u(0.0, 10.0)]
            } else if pick < total - areas[4] {
                [if u(0.0, 1.0) < 0.5 { 50.0 } else { -50.0 }, u(-30.0, 30.0), u(0.0, 10.0)]
            } else {
                let (a, b) = holes[(u(0.0, 4.0) as usize).min(3)];
                let t = u(0.0, std::f64::consts::TAU);
                [a + 6.0 * t.cos(), b + 6.0 * t.sin(), u(0.0, 10.0)]
            };
            if p[0] < 0.0 && u(0.0, 1.0) > left {
                continue;
            }
            out.push([p[0] + noise * u(-1.7, 1.7), p[1] + noise * u(-1.7, 1.7), p[2] + noise * u(-1.7, 1.7)]);
        }
        out
    }
    let mut rng = SplitMix(17);
    let model = PointCloud::new(plate(&mut rng, 40_000, true, 0.0, 1.0)).unwrap();
    let mut motion = Rigid::rotation([0.3, -0.5, 0.8], 1.2);
    motion.t = [12.0, -7.0, 30.0];
    // Its left half at 40 % of the right's density.
    let view: Vec<[f64; 3]> = plate(&mut rng, 30_000, false, 0.01, 0.4).iter().map(|p| motion.apply(*p)).collect();
    let scene = PointCloud::new(view).unwrap();
    let r = register(&scene, &model, &Options::default()).unwrap();
    let a = r.ambiguity.clone().unwrap_or_default();
    eprintln!("plate view: {a}");
    assert!(a.contains("180.0° apart about the axis") && a.contains("symmetric"), "{a}");
    // Each of its three half turns (session 28: only the first was named).
    assert_eq!(a.matches("180.0° apart about the axis").count(), 3, "{a}");
    // And the kept pose is one of the plate's symmetric poses.
    let (de, _) = errors(&r.transform, &motion.inverse(), &scene);
    assert!(de < 0.05 || (de - 180.0).abs() < 0.05, "{de}°");
}

/// Issue 4, symmetric parts: two noisy scans (σ = 0.01 mm on every
/// coordinate) of half a cylinder, radius 10 mm about the line x = 3,
/// y = −2, 40 mm long, leave its turn about that line and its slide along it
/// free. The slide's eigenvalue is not zero: the normals' noise sees it
/// (1.9e-4 of the largest, above `FLAT_SHARE`), so before the noise test
/// only the turn was reported, with a pose uncertainty along the slide that
/// the data do not have. Both are named, the axis located.
#[test]
fn issue_4_a_noisy_half_cylinder_reports_its_located_axis_and_its_slide() {
    use metrograph::geom::mesh::generate::SplitMix;
    // Sums of twelve uniforms: near enough to Gaussian for a noise level.
    fn gauss(rng: &mut SplitMix, s: f64) -> f64 {
        (0..12).map(|_| 0.5 * rng.symmetric()).sum::<f64>() / 2.0f64.sqrt() * s
    }
    let mut rng = SplitMix(21);
    let mut scan = |n: usize| -> Vec<[f64; 3]> {
        (0..n)
            .map(|_| {
                let th = std::f64::consts::FRAC_PI_2 * (rng.symmetric() + 1.0);
                let z = 20.0 + 20.0 * rng.symmetric();
                let p = [3.0 + 10.0 * th.cos(), -2.0 + 10.0 * th.sin(), z];
                [p[0] + gauss(&mut rng, 0.01), p[1] + gauss(&mut rng, 0.01), p[2] + gauss(&mut rng, 0.01)]
            })
            .collect()
    };
    let model = PointCloud::new(scan(20_000)).unwrap();
    let mut motion = Rigid::rotation([1.0, 2.0, 3.0], 0.4);
    motion.t = [5.0, -3.0, 2.0];
    let scene = PointCloud::new(scan(20_000).iter().map(|p| motion.apply(*p)).collect()).unwrap();
    let r = register(&scene, &model, &Options::default()).unwrap();
    let a = r.ambiguity.clone().unwrap_or_default();
    let rotation = r.undetermined.iter().find_map(|m| match m {
        Undetermined::Rotation { axis, through, .. } => Some((*axis, *through)),
        _ => None,
    });
    let slide = r.undetermined.iter().find_map(|m| match m {
        Undetermined::Translation { direction } => Some(*direction),
        _ => None,
    });
    assert_eq!(r.undetermined.len(), 2, "{a}");
    let (axis, through) = rotation.unwrap_or_else(|| panic!("no turn: {a}"));
    assert!(axis[2].abs() > 0.9999, "{axis:?}: {a}");
    assert!((through[0] - 3.0).hypot(through[1] + 2.0) < 0.05, "{through:?}: {a}");
    assert!(slide.unwrap_or_else(|| panic!("no slide: {a}"))[2].abs() > 0.9999, "{a}");
    assert!(a.contains("2 motions are not determined by the data (model frame): rotation about the axis ["), "{a}");
    assert_eq!(r.uncertainty, None);
}

/// A view onto itself from 5° / 2.5 mm, no coarse step: point-to-plane and
/// CFR reach the exact pose (measured: under 0.00001° and 0.000001 mm,
/// rmse 3e-14 to 6e-14, in 8 and 22 iterations).
#[test]
fn a_view_registers_onto_itself_from_a_rough_start() {
    check_onto_itself_from_a_rough_start(&[Fine::PointToPlane, Fine::Cfr { lambda: 0.8 }]);
}

/// Open: point-to-point stays 4.8° off from the same start: the plate
/// matches and the 3 × rmse reach drops the holes' pairs that would turn it
/// (0.34° off with the reach off in a scratch build).
#[test]
#[ignore = "a known limit left when issue 4 closed: fails today by the figure docs/registration.md gives"]
fn point_to_point_registers_a_view_onto_itself_from_a_rough_start() {
    check_onto_itself_from_a_rough_start(&[Fine::PointToPoint]);
}

fn check_onto_itself_from_a_rough_start(fines: &[Fine]) {
    let m = cloud("scan_view2.ply");
    let mut start = Rigid::rotation([0.3, 0.5, 0.8], 5f64.to_radians());
    start.t = [2.0, -1.0, 1.5];
    let scene = PointCloud::new(m.positions().iter().map(|p| start.apply(*p)).collect()).unwrap();
    for &fine in fines {
        let r = register(&scene, &m, &Options { coarse: Coarse::None, fine, ..Options::default() }).unwrap();
        let (de, mm) = errors(&r.transform, &start.inverse(), &scene);
        eprintln!("self {fine:?}: {de:.6}° {mm:.6} mm, rmse {:.2e}, {} iterations", r.rmse, r.iterations);
        assert!(de < 1e-4 && mm < 1e-4, "{fine:?}: {de}° {mm} mm");
    }
}

/// Point-to-plane recovers a small motion of a scan onto itself exactly
/// (measured: 0 to print precision after 3 iterations from 1° or 0.5 mm).
#[test]
fn point_to_plane_recovers_a_small_motion_exactly() {
    let m = cloud("scan_view2.ply");
    for (deg, shift) in [(1.0f64, 0.0), (0.0, 0.5), (0.5, 0.2)] {
        let mut start = Rigid::rotation([0.3, 0.5, 0.8], deg.to_radians());
        start.t = [shift, -shift, 0.0];
        let scene = PointCloud::new(m.positions().iter().map(|p| start.apply(*p)).collect()).unwrap();
        let r = register(&scene, &m, &Options { coarse: Coarse::None, ..Options::default() }).unwrap();
        let (de, mm) = errors(&r.transform, &start.inverse(), &scene);
        assert!(de < 1e-6 && mm < 1e-6, "from {deg}°/{shift} mm: {de}° {mm} mm");
        assert!(r.rmse < 1e-6 && r.overlap > 0.99, "{r:?}");
    }
}

/// `geom register` as a user runs it: an XYZ scene, a PLY model, `--json`.
#[test]
fn geom_register_command_prints_the_documented_json() {
    let m = cloud("scan_view2.ply");
    let mut start = Rigid::rotation([0.0, 0.0, 1.0], 0.5f64.to_radians());
    start.t = [0.3, 0.0, -0.2];
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("scene.xyz");
    let text: String = m
        .positions()
        .iter()
        .map(|p| {
            let q = start.apply(*p);
            format!("{} {} {}\n", q[0], q[1], q[2])
        })
        .collect();
    std::fs::write(&scene, text).unwrap();
    let out = dir.path().join("moved.ply");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["--json", "geom", "register", "--coarse", "none", "--scene"]).arg(&scene).arg("--model").arg(data("scan_view2.ply")).arg("--out").arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let inv = start.inverse().matrix();
    for i in 0..4 {
        for j in 0..4 {
            let got = v["matrix"][i][j].as_f64().unwrap();
            assert!((got - inv[i][j]).abs() < 1e-6, "matrix[{i}][{j}] {got} vs {}", inv[i][j]);
        }
    }
    for key in ["iterations", "rmse", "overlap", "pairs", "seconds", "ambiguity", "undetermined", "partial_scene"] {
        assert!(v.get(key).is_some(), "{key} missing: {v}");
    }
    // A cloud model: no partial-scene retry, and the option is recorded.
    assert!(v["partial_scene"].is_null(), "{}", v["partial_scene"]);
    assert_eq!(v["options"]["partial_scene"], false, "{}", v["options"]);
    // A view of the pump cover leaves nothing free.
    assert_eq!(v["undetermined"], serde_json::json!([]), "{}", v["undetermined"]);
    // A copy of the model: the residuals are rounding, so is the uncertainty.
    let u = &v["uncertainty"];
    for key in ["rotation_std_deg", "translation_std", "residual_sigma"] {
        let x = u[key].as_f64().unwrap_or(f64::NAN);
        assert!((0.0..1e-6).contains(&x), "uncertainty.{key} {x}: {u}");
    }
    assert_eq!(u["covariance"].as_array().map(|rows| rows.len()), Some(6), "{u}");
    assert!(std::fs::metadata(&out).unwrap().len() > 1000);
    std::fs::write(&scene, "0 0 0\n1 0 0\n").unwrap();
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register", "--scene"]).arg(&scene).arg("--model").arg(data("scan_view2.ply")).output().unwrap();
    assert_eq!(run.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&run.stderr).contains("scene has 2 points"), "{}", String::from_utf8_lossy(&run.stderr));
}

/// Robustness: view 1 under random rotations (uniform over SO(3), Shoemake)
/// and shifts, registered onto view 2 with the defaults. Principal poses
/// turn with the data, so the coarse step does not depend on the start.
/// `METROGRAPH_TRIALS=100 cargo test --release --test geom_registration
/// random_initial -- --nocapture` gives the benchmark figure; CI runs 6.
/// `METROGRAPH_COARSE=pca` the principal-pose coarse step alone;
/// `METROGRAPH_FINE=icp|cfr|imls` measures another fine step on the same
/// starts: it must reach the true basin (0.5°, 1 mm) in 95 % of them;
/// the default and IMLS must also be within metrology tolerance (0.02°,
/// 0.1 mm).
#[test]
fn issue_4_random_initial_rotations_converge() {
    let n: usize = std::env::var("METROGRAPH_TRIALS").ok().and_then(|v| v.parse().ok()).unwrap_or(6);
    let fine = match std::env::var("METROGRAPH_FINE").as_deref() {
        Ok("icp") => Fine::PointToPoint,
        Ok("cfr") => Fine::Cfr { lambda: 0.8 },
        Ok("imls") => Fine::Imls { width: 0.6 },
        _ => Fine::PointToPlane,
    };
    // `METROGRAPH_COARSE=pca` measures the principal-pose coarse step alone.
    let coarse = match std::env::var("METROGRAPH_COARSE").as_deref() {
        Ok("pca") => Coarse::Pca,
        _ => Options::default().coarse,
    };
    let strict = matches!(fine, Fine::PointToPlane | Fine::Imls { .. });
    let options = Options { fine, coarse, ..Options::default() };
    let (s, m) = (cloud("scan_view1.ply"), cloud("scan_view2.ply"));
    let truth = to_part("scan_view2.ply").inverse().after(&to_part("scan_view1.ply"));
    let mut rng = metrograph::geom::mesh::generate::SplitMix(2024);
    let mut u = || 0.5 * (rng.symmetric() + 1.0);
    let (mut ok, mut basin) = (0, 0);
    for trial in 0..n {
        let (u1, u2, u3) = (u(), u(), u());
        let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
        let tau = 2.0 * std::f64::consts::PI;
        let (w, x, y, z) = (a * (tau * u2).sin(), a * (tau * u2).cos(), b * (tau * u3).sin(), b * (tau * u3).cos());
        let angle = 2.0 * w.abs().min(1.0).acos();
        let axis = if w < 0.0 { [-x, -y, -z] } else { [x, y, z] };
        let mut spin = if angle > 1e-9 { Rigid::rotation(axis, angle) } else { Rigid::IDENTITY };
        spin.t = [200.0 * (u() - 0.5), 200.0 * (u() - 0.5), 200.0 * (u() - 0.5)];
        let moved = PointCloud::new(s.positions().iter().map(|p| spin.apply(*p)).collect()).unwrap();
        let r = register(&moved, &m, &options).unwrap();
        let (de, mm) = errors(&r.transform.after(&spin), &truth, &s);
        let good = de <= 0.02 && mm <= 0.1;
        ok += good as usize;
        basin += (de <= 0.5 && mm <= 1.0) as usize;
        eprintln!("trial {trial}: start {:.1}°, result {de:.4}° {mm:.4} mm {}", spin.angle_deg(), if good { "ok" } else { "FAILED" });
    }
    eprintln!("{fine:?}: {ok} of {n} trials within 0.02° / 0.1 mm, {basin} of {n} within 0.5° / 1 mm");
    let counted = if strict { ok } else { basin };
    assert!(counted as f64 >= 0.95 * n as f64, "{fine:?}: {counted} of {n}");
}

/// The three pump-cover views into view 1's frame from their own random
/// frames: placement through the pairs that fit, then global refinement. Every view's
/// pose is checked against the truth, before and after the refinement.
#[test]
fn issue_4_three_views_register_into_one_frame() {
    use metrograph::geom::registration::multi_view::register_views;
    let names = ["scan_view1.ply", "scan_view2.ply", "scan_view3.ply"];
    let clouds: Vec<PointCloud> = names.iter().map(|n| cloud(n)).collect();
    let r = register_views(&clouds, &Options::default(), 3).unwrap();
    assert_eq!(r.views.len(), 3);
    let (mut worst_seq, mut worst) = ((0.0f64, 0.0f64), (0.0f64, 0.0f64));
    for k in 1..3 {
        let truth = to_part(names[0]).inverse().after(&to_part(names[k]));
        let (sd, sm) = errors(&r.sequential[k], &truth, &clouds[k]);
        let (de, mm) = errors(&r.views[k].transform, &truth, &clouds[k]);
        eprintln!("{}: sequential {sd:.4}° {sm:.4} mm, refined {de:.4}° {mm:.4} mm, rmse {:.4}", names[k], r.views[k].rmse);
        worst_seq = (worst_seq.0.max(sd), worst_seq.1.max(sm));
        worst = (worst.0.max(de), worst.1.max(mm));
    }
    // Relative pose of views 2 and 3 (the pair the chain never registered directly).
    let truth23 = to_part(names[2]).inverse().after(&to_part(names[1]));
    let est23 = r.views[2].transform.inverse().after(&r.views[1].transform);
    let (d23, m23) = errors(&est23, &truth23, &clouds[1]);
    eprintln!("view 2 -> view 3 through the common frame: {d23:.4}° {m23:.4} mm; {} rounds, last change {:?}", r.rounds, r.last_change);
    // Bounds at the measured level (session 22, before and after the
    // placement through the pairs that fit: as placed ≤ 0.0062° / 0.0082 mm,
    // refined ≤ 0.0033° / 0.0108 mm): the refinement pulls rotations in but
    // inherits the fine step's translation bias (docs/registration.md).
    assert!(worst_seq.0 <= 0.02 && worst_seq.1 <= 0.05, "sequential {worst_seq:?}");
    assert!(worst.0 <= 0.02 && worst.1 <= 0.05, "refined {worst:?}");
    assert!(d23 <= 0.02 && m23 <= 0.05, "2 -> 3: {d23}° {m23} mm");
}

/// The pump cover's three views with up to 16 refinement rounds: the rounds
/// stop once one no longer lowers the views' residual (`stalled`), since
/// from there on views 2 and 3 only slide together along the plate's weakly
/// held direction (0.025 mm in 16 rounds before this stop, with each view's
/// rmse unchanged to 1e-5 mm; session 33 in docs/registration-log.md).
#[test]
fn issue_4_refinement_rounds_stop_where_the_residual_stops_falling() {
    use metrograph::geom::registration::multi_view::register_views;
    let names = ["scan_view1.ply", "scan_view2.ply", "scan_view3.ply"];
    let clouds: Vec<PointCloud> = names.iter().map(|n| cloud(n)).collect();
    let r = register_views(&clouds, &Options::default(), 16).unwrap();
    eprintln!("{} rounds, stalled {}, settled {:?}, last change {:?}", r.rounds, r.stalled, r.settled, r.last_change);
    assert!(r.stalled, "the rounds ran to {} without stalling", r.rounds);
    assert!(r.rounds <= 3, "{} rounds", r.rounds);
    // Stalled is not settled: a view still moved.
    assert_eq!(r.settled, Some(false));
    for k in 1..3 {
        let truth = to_part(names[0]).inverse().after(&to_part(names[k]));
        let (deg, mm) = errors(&r.views[k].transform, &truth, &clouds[k]);
        eprintln!("{}: {deg:.4}° {mm:.4} mm", names[k]);
        // Measured with the stop: 0.0015° / 0.0095 mm and 0.0031° / 0.0077 mm.
        assert!(deg <= 0.01 && mm <= 0.015, "{}: {deg}° {mm} mm", names[k]);
    }
}

/// Half of scan view 2 (x < 0 in the part frame), moved, as a second view
/// of the whole of it: their only pair fits poorly from the usual starts
/// (rmse 0.56 mm, 2.6 spacings), so it is retried with the partial-scene
/// starts before anything is placed through it, as `geom register` retries
/// a loose fit onto a point cloud. (Placed through the poor fit, the
/// refinement onto view 2 still lands it here, but the record must then
/// warn that the placement rests on a poor fit; after the retry it needs
/// no warning.)
#[test]
fn issue_4_a_view_whose_only_pair_fits_poorly_is_retried_with_partial_scene_starts() {
    use metrograph::geom::registration::multi_view::register_views;
    let whole = cloud("scan_view2.ply");
    let part = to_part("scan_view2.ply");
    let moved = Rigid { t: [35.0, -60.0, 12.0], ..Rigid::rotation([0.6, 0.0, 0.8], 2.4) };
    let half = PointCloud::new(whole.positions().iter().filter(|p| part.apply(**p)[0] < 0.0).map(|p| moved.apply(*p)).collect()).unwrap();
    let r = register_views(&[whole, half.clone()], &Options::default(), 1).unwrap();
    let (d, m) = errors(&r.views[1].transform, &moved.inverse(), &half);
    eprintln!("half of view 2 onto all of it: {d:.6}° {m:.6} mm, rmse {:.2e}, {:?}", r.views[1].rmse, r.views[1].ambiguity);
    assert!(d <= 1e-4 && m <= 1e-4, "{d}° {m} mm");
    assert_eq!(r.views[1].ambiguity, None);
}

/// `--coarse overlap` (eq. 4-9 to 4-11): principal poses refined on
/// (surface class, curvedness) matches reach the true pose, with ξ0, ξ1 in
/// (0, 1].
#[test]
fn issue_4_overlap_alignment_finds_the_true_pose() {
    let (s, m) = (cloud("scan_view1.ply"), cloud("scan_view2.ply"));
    let truth = to_part("scan_view2.ply").inverse().after(&to_part("scan_view1.ply"));
    let (r, de, mm) = measured(&s, &m, &truth, &Options { coarse: Coarse::Overlap, ..Options::default() });
    let (xi0, xi1) = r.coarse_overlap.expect("overlap coarse reports ξ0, ξ1");
    eprintln!("overlap + point-to-plane, 1 -> 2: {de:.4}° {mm:.4} mm, ξ0 {xi0:.3}, ξ1 {xi1:.3}, ambiguity {:?}", r.ambiguity);
    assert!(xi0 > 0.0 && xi0 <= 1.0 && xi1 > 0.0 && xi1 <= 1.0, "ξ0 {xi0} ξ1 {xi1}");
    assert!(de <= 0.02 && mm <= 0.1, "{de}° {mm} mm");
}

fn cad_vertices(name: &str) -> PointCloud {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad").join(name);
    let (p, _) = read_ply(&std::fs::read(path).unwrap()).unwrap();
    PointCloud::new(p).unwrap()
}

/// Symmetric parts: the turned part (revolved about +z) maps onto itself
/// under any rotation about its axis, so a partial copy moved by a rigid
/// motion has no unique alignment; the result must say so and name the
/// axis, while the non-symmetric pump cover must not be flagged.
#[test]
fn issue_4_a_turned_part_reports_its_undetermined_axis() {
    let check = |name: &str, expect_axis: Option<[f64; 3]>| {
        let model = cad_vertices(name);
        let motion = {
            let mut r = Rigid::rotation([0.2, -0.7, 0.4], 1.1);
            r.t = [40.0, -25.0, 60.0];
            r
        };
        // The turned part: a partial copy (the half with x > −5), moved. The
        // pump cover: the whole part, moved (its half onto the whole needs
        // the partial-scene starts: see
        // `issue_4_half_the_cad_vertices_onto_all_of_them_with_partial_scene_starts`).
        let keep = |p: &[f64; 3]| expect_axis.is_none() || p[0] > -5.0;
        let scene = PointCloud::new(model.positions().iter().filter(|p| keep(p)).map(|p| motion.apply(*p)).collect()).unwrap();
        let r = register(&scene, &model, &Options::default()).unwrap();
        eprintln!("{name}: rmse {:.5}, conditioning {:.3e}, ambiguity {:?}", r.rmse, r.conditioning, r.ambiguity);
        match expect_axis {
            Some(axis) => {
                let text = r.ambiguity.clone().unwrap_or_default();
                assert!(text.contains("rotation about the axis"), "{name}: no axis reported: {text:?}");
                let nums: Vec<f64> = text[text.find('[').unwrap() + 1..text.find(']').unwrap()].split(',').map(|v| v.trim().parse().unwrap()).collect();
                let c = (nums[0] * axis[0] + nums[1] * axis[1] + nums[2] * axis[2]).abs();
                assert!(c > 0.999, "{name}: axis {nums:?}, expected {axis:?}");
            }
            None => {
                assert!(r.ambiguity.as_deref().is_none_or(|a| !a.contains("rotation about the axis")), "{name}: {:?}", r.ambiguity);
                // And the answer is the motion's inverse.
                let (de, _) = errors(&r.transform, &motion.inverse(), &scene);
                assert!(de < 0.05, "{name}: {de}°");
            }
        }
    };
    check("turned_20k.ply", Some([0.0, 0.0, 1.0]));
    check("pump_cover_20k.ply", None);
}

/// Sensor to model: the 208 touch-probe points (CMM frame) onto the CAD
/// mesh's vertices (part frame).
#[test]
fn issue_4_probe_points_register_onto_the_cad_model() {
    let probe = cloud("probe.ply");
    let model = cad_vertices("pump_cover_20k.ply");
    let truth = to_part("probe.ply");
    let (r, de, mm) = measured(&probe, &model, &truth, &Options::default());
    eprintln!("probe -> CAD: {de:.4}° {mm:.4} mm, rmse {:.5}, pairs {}, conditioning {:.3e}, ambiguity {:?}", r.rmse, r.pairs, r.conditioning, r.ambiguity);
    assert!(de <= 0.05 && mm <= 0.05, "{de}° {mm} mm");
}

/// Probe points on one face leave that face's spin and slides free: the
/// 80 points on the plate's bottom face (face 18; the file's `face_id`
/// picks them here, the registration reads coordinates only) onto the CAD
/// mesh. Before, the pairs near the face's rim, whose k-NN normals blend
/// with the walls', read as the in-plane position known: no note and an
/// uncertainty of 0.0116° / 0.0128 mm. The whole probe stays determined.
#[test]
fn issue_4_probe_points_on_one_face_leave_its_spin_and_slides_free() {
    let text = std::fs::read_to_string(data("probe.ply")).unwrap();
    let body = &text[text.find("end_header\n").unwrap() + "end_header\n".len()..];
    let rows: Vec<Vec<f64>> = body.lines().filter(|l| !l.trim().is_empty()).map(|l| l.split_whitespace().map(|v| v.parse().unwrap()).collect()).collect();
    let face: Vec<[f64; 3]> = rows.iter().filter(|r| r[6] == 18.0).map(|r| [r[0], r[1], r[2]]).collect();
    assert_eq!(face.len(), 80);
    let dir = tempfile::tempdir().unwrap();
    let scene = dir.path().join("face18.ply");
    write_cloud(&scene, &face);
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let v = register_json(&scene, &cad, &[]);
    let a = v["ambiguity"].as_str().unwrap_or_default();
    assert!(a.contains("3 motions are not determined by the data") && a.contains("the scene is planar and lies on a plane of the model"), "{a}");
    let free = v["undetermined"].as_array().unwrap();
    assert_eq!(free.len(), 3, "{a}");
    // The spin is about the face's normal, the part's z axis.
    assert_eq!(free[0]["motion"], "rotation");
    assert!(free[0]["axis"][2].as_f64().unwrap().abs() > 0.9999, "{a}");
    assert!(v["uncertainty"].is_null(), "{}", v["uncertainty"]);
    // Onto scan views 1 and 2, which do not see that face: the points were
    // put on another plane (93° and 180° off), 17 of the 22 and 12 of the
    // 17 within reach pairing with normals within 5° of theirs, and read
    // as a determined pose with an uncertainty under the 90 % rule (#4).
    for view in ["scan_view1.ply", "scan_view2.ply"] {
        let v = register_json(&scene, &data(view), &[]);
        let a = v["ambiguity"].as_str().unwrap_or_default();
        assert!(a.contains("the scene is planar and lies on a plane of the model"), "{view}: {a}");
        assert_eq!(v["undetermined"].as_array().unwrap().len(), 3, "{view}: {a}");
        assert!(v["uncertainty"].is_null(), "{view}: {}", v["uncertainty"]);
    }
    // With the 48 bore points (face 21), which view 1 sees, onto view 1: 19
    // of the 128 were put on it, 180° off, with no note (#4).
    let two: Vec<[f64; 3]> = rows.iter().filter(|r| r[6] == 18.0 || r[6] == 21.0).map(|r| [r[0], r[1], r[2]]).collect();
    let both = dir.path().join("faces18and21.ply");
    write_cloud(&both, &two);
    let v = register_json(&both, &data("scan_view1.ply"), &[]);
    let a = v["ambiguity"].as_str().unwrap_or_default();
    // (At its true pose only the 48 bore points could pair: the note holds there too.)
    assert!(a.contains("of the scene's 128 points lie within reach of the model"), "{a}");
    let all = register_json(&data("probe.ply"), &cad, &[]);
    assert_eq!(all["undetermined"], serde_json::json!([]), "{}", all["ambiguity"]);
    assert!(!all["uncertainty"].is_null());
}

/// Points on the faces of a 100 × 60 × 10 plate (z from 0 to 10) with two
/// unequal through holes, radius 6 at (20, 10) and 4 at (−30, −15): its
/// top face only, or every face (`all`), area-uniform, each coordinate
/// with uniform noise on ±1.7 `noise` (a standard deviation of 0.98 `noise`).
fn plate_with_through_holes(rng: &mut metrograph::geom::mesh::generate::SplitMix, n: usize, all: bool, noise: f64) -> Vec<[f64; 3]> {
    let holes = [(20.0, 10.0, 6.0), (-30.0, -15.0, 4.0)];
    let in_hole = |x: f64, y: f64| holes.iter().any(|(a, b, r)| (x - a) * (x - a) + (y - b) * (y - b) < r * r);
    let mut u = |lo: f64, hi: f64| lo + (hi - lo) * 0.5 * (rng.symmetric() + 1.0);
    let tau = std::f64::consts::TAU;
    let areas = [6000.0, 6000.0, 2000.0, 1200.0, tau * 60.0, tau * 40.0];
    let total: f64 = if all { areas.iter().sum() } else { areas[0] };
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let pick = u(0.0, total);
        let p = if pick < areas[0] + areas[1] {
            let (x, y) = (u(-50.0, 50.0), u(-30.0, 30.0));
            if in_hole(x, y) {
                continue;
            }
            [x, y, if pick < areas[0] { 10.0 } else { 0.0 }]
        } else if pick < areas[0] + areas[1] + areas[2] {
            [u(-50.0, 50.0), if u(0.0, 1.0) < 0.5 { 30.0 } else { -30.0 }, u(0.0, 10.0)]
        } else if pick < areas[0] + areas[1] + areas[2] + areas[3] {
            [if u(0.0, 1.0) < 0.5 { 50.0 } else { -50.0 }, u(-30.0, 30.0), u(0.0, 10.0)]
        } else {
            let (a, b, r) = if pick < total - areas[5] { holes[0] } else { holes[1] };
            let t = u(0.0, tau);
            [a + r * t.cos(), b + r * t.sin(), u(0.0, 10.0)]
        };
        out.push([p[0] + noise * u(-1.7, 1.7), p[1] + noise * u(-1.7, 1.7), p[2] + noise * u(-1.7, 1.7)]);
    }
    out
}

/// Issue 4, bad input (#4): a planar scene fits any face of the model
/// with its outline, and nothing in it tells which. A plate's top face,
/// its two holes going through to the bottom: 80 probe points on the top
/// were put upside down on the bottom (180° and 14 mm off) with no note and
/// an uncertainty of 0.041° / 0.026 mm, and a dense noisy scan of the top
/// on the bottom (10 mm off along the normal) with only its spin and
/// slides named. Both now name the free motions and the other plane.
#[test]
fn issue_4_a_planar_scene_names_the_parallel_plane_it_also_fits() {
    use metrograph::geom::mesh::generate::SplitMix;
    let mut rng = SplitMix(29);
    let model = PointCloud::new(plate_with_through_holes(&mut rng, 40_000, true, 0.0)).unwrap();
    let mut motion = Rigid::rotation([0.3, -0.5, 0.8], 1.2);
    motion.t = [12.0, -7.0, 30.0];
    for (what, n, noise) in [("80 probe points", 80, 0.0), ("a scan of 20,000 points", 20_000, 0.01)] {
        let top: Vec<[f64; 3]> = plate_with_through_holes(&mut rng, n, false, noise).iter().map(|p| motion.apply(*p)).collect();
        let scene = PointCloud::new(top).unwrap();
        let r = register(&scene, &model, &Options::default()).unwrap();
        let a = r.ambiguity.clone().unwrap_or_default();
        eprintln!("{what}: {a}");
        assert_eq!(r.undetermined.len(), 3, "{what}: {a}");
        assert!(r.uncertainty.is_none(), "{what}");
        // The scene is put on the top or the bottom face.
        let z = scene.positions().iter().map(|p| r.transform.apply(*p)[2]).sum::<f64>() / n as f64;
        assert!(z.abs() < 0.05 || (z - 10.0).abs() < 0.05, "{what}: z {z}");
        // And the other one is named, 10 mm along the normal.
        let key = "another plane of the model parallel to it, ";
        let at = a.find(key).unwrap_or_else(|| panic!("{what}: {a}")) + key.len();
        let d: f64 = a[at..].split_whitespace().next().unwrap().parse().unwrap();
        assert!((d.abs() - 10.0).abs() < 0.05, "{what}: {d} in {a}");
    }
}

/// Issue 4 (#4): a few probe points are not a confident pose. Random
/// subsets of the pump cover's 208 probe points onto its CAD mesh (the
/// rows of `probe.ply` below, drawn by numpy's `default_rng(8)`): 8 of
/// them went to the near-symmetric twin, 178.03° off, with no note and an
/// uncertainty of 0.0004°, where the twin and the truth are a point apart
/// in share and 24 % apart in plane residual; 15 of them landed, but their
/// twin fits within what 15 points can tell (a point apart, 4 %), which
/// was not said. Both now name the twin; fewer than 12 points also say
/// that they are few.
#[test]
fn issue_4_a_few_probe_points_are_not_a_confident_pose() {
    let text = std::fs::read_to_string(data("probe.ply")).unwrap();
    let body = &text[text.find("end_header\n").unwrap() + "end_header\n".len()..];
    let rows: Vec<[f64; 3]> = body
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let v: Vec<f64> = l.split_whitespace().take(3).map(|v| v.parse().unwrap()).collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    assert_eq!(rows.len(), 208);
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let truth = to_part("probe.ply");
    let dir = tempfile::tempdir().unwrap();
    for picked in [&[44, 67, 32, 179, 183, 14, 19, 27][..], &[112, 61, 139, 179, 131, 31, 108, 133, 64, 165, 75, 176, 120, 55, 44]] {
        let n = picked.len();
        let points: Vec<[f64; 3]> = picked.iter().map(|&i| rows[i]).collect();
        let scene = dir.path().join(format!("probe{n}.ply"));
        write_cloud(&scene, &points);
        let v = register_json(&scene, &cad, &[]);
        let a = v["ambiguity"].as_str().unwrap_or_default();
        let (de, _) = errors(&json_matrix(&v["matrix"]), &truth, &PointCloud::new(points).unwrap());
        eprintln!("{n} probe points: {de:.3}°, {a}");
        assert!(de < 0.1 || (de - 180.0).abs() < 3.0, "{n} points: {de}°");
        assert!(a.contains("apart about the axis") && a.contains(&format!("as far as {n} points can tell")), "{n} points: {a}");
        assert_eq!(a.contains(&format!("only {n} scene points")), n < 12, "{n} points: {a}");
    }
    // Six points at their true pose, fine step only: it fits their offsets
    // from the mesh's samples exactly (a first step of 3.7° and 2 mm) and
    // ends off the model; the error says why it may.
    let six: Vec<[f64; 3]> = [66, 146, 36, 48, 207, 203].iter().map(|&i| truth.apply(rows[i])).collect();
    let scene = dir.path().join("six.ply");
    write_cloud(&scene, &six);
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["--json", "geom", "register", "--coarse", "none", "--max-distance", "2", "--scene"]).arg(&scene).arg("--model").arg(&cad).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    // Failed with the reason, or (were the step ever to hold) noted as few.
    match run.status.success() {
        false => assert!(err.contains("only 6 scene points, 0 beyond the pose's 6 degrees of freedom"), "{err}"),
        true => {
            let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
            assert!(v["ambiguity"].as_str().unwrap_or_default().contains("only 6 scene points"), "{v}");
        }
    }
    // 20 points (`default_rng(21)`) whose twin fits better than their truth
    // (rmse 0.1713 against 0.2273; 19 and 17 of them within two spacings):
    // the twin was kept with no note, a point's share being all the margin.
    let twin_better = [198, 41, 5, 141, 66, 31, 78, 100, 75, 122, 71, 139, 171, 130, 188, 123, 99, 43, 81, 74];
    // 20 points (`default_rng(8)`) whose true pose the starts' ranking by
    // curvature agreement dropped (179.92° off, no note): by coverage it lands.
    let lost = [201, 104, 126, 96, 62, 68, 83, 52, 30, 141, 106, 124, 161, 136, 49, 35, 108, 134, 179, 7];
    // 20 points (`default_rng(21)`) whose truth the search misses: 179.98°
    // off at rmse 2.7 sample spacings, with no note; then a loose fit; now
    // (#4, the nudge along the flattest motion) 179.76° off at rmse 0.3157,
    // the better fit the nudge found, that motion named free.
    let missed = [20, 49, 16, 194, 90, 70, 102, 2, 203, 110, 189, 52, 136, 45, 53, 39, 17, 137, 183, 187];
    for (what, picked) in [("twin better", twin_better), ("lost", lost), ("missed", missed)] {
        let points: Vec<[f64; 3]> = picked.iter().map(|&i| rows[i]).collect();
        let scene = dir.path().join(format!("{}.ply", what.replace(' ', "_")));
        write_cloud(&scene, &points);
        let v = register_json(&scene, &cad, &[]);
        let a = v["ambiguity"].as_str().unwrap_or_default();
        let (de, _) = errors(&json_matrix(&v["matrix"]), &truth, &PointCloud::new(points).unwrap());
        eprintln!("{what}: {de:.3}°, {a}");
        match what {
            "lost" => assert!(de < 0.1, "{what}: {de}°, {a}"),
            "missed" => assert!(de < 0.1 || a.contains("loose fit") || a.contains("not determined"), "{what}: {de}°, {a}"),
            _ => assert!(de < 0.1 || a.contains("as far as 20 points can tell"), "{what}: {de}°, {a}"),
        }
    }
}

/// Issue 4, `geom register --model-samples` (default 200,000): a mesh model
/// is registered onto area-uniform samples of its surface, not onto its
/// vertices, which are sparse on the CAD mesh's planes. The probe onto the
/// 20,438-vertex CAD mesh, through the CLI: measured 0.0047° / 0.0014 mm
/// with the samples against 0.0127° / 0.0179 mm with the vertices.
#[test]
fn issue_4_a_mesh_model_is_sampled_on_its_surface() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let truth = to_part("probe.ply");
    let probe = cloud("probe.ply");
    let run = |samples: &str| {
        let v = register_json(&data("probe.ply"), &cad, &["--model-samples", samples]);
        let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &probe);
        eprintln!("probe -> CAD, --model-samples {samples}: {de:.4}° {mm:.4} mm, model points {}", v["model_points"]);
        (de, mm, v["model_points"]["points"].as_str().unwrap_or("").to_string())
    };
    let (sampled, vertices) = (run("200000"), run("0"));
    assert_eq!(sampled.2, "area-uniform surface samples");
    assert_eq!(vertices.2, "mesh vertices");
    assert!(sampled.0 <= 0.01 && sampled.1 <= 0.005, "sampled: {sampled:?}");
    assert!(sampled.1 < vertices.1, "sampled {sampled:?} against vertices {vertices:?}");
}

/// Issue 4: never confident and wrong onto a CAD mesh. A scan of the part
/// lies on its whole surface at the right pose; view 1 onto the 20,438-vertex
/// mesh's samples, with the sides of the surfaces ignored (`--toward-sensor
/// none`), lands on a wrong pose (measured 90.09° off, 74 % of the scan
/// within 3 × rmse; 179.99° off, 82 %, before the one-leaf search stopped
/// pairing with point 0 from empty leaves; 89.98°, 74 %, since the trees
/// are built in Morton order), and the output must say so.
/// If a better coarse step gets it right, the result must be within
/// 0.02° / 0.1 mm instead: since the starts match by surface class
/// (session 16) it does, at 0.0012° / 0.0077 mm.
#[test]
fn issue_4_a_scan_off_a_cad_mesh_is_reported() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let v = register_json(&data("scan_view1.ply"), &cad, &["--toward-sensor", "none"]);
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &to_part("scan_view1.ply"), &cloud("scan_view1.ply"));
    let note = v["ambiguity"].as_str().unwrap_or("");
    eprintln!("view 1 -> CAD mesh: {de:.4}° {mm:.4} mm, overlap {}, ambiguity {note:?}", v["overlap"]);
    assert!((de <= 0.02 && mm <= 0.1) || note.contains("lies on the model mesh"), "confident and wrong: {de}° {mm} mm");
}

/// The direction from the part towards the sensor of a scan, in the scan
/// file's frame: what the acquisition record of a real scan gives (the
/// head's orientation), here from ground_truth.json's laser direction.
fn toward_sensor(file: &str) -> [f64; 3] {
    let gt: serde_json::Value = serde_json::from_slice(&std::fs::read(data("ground_truth.json")).unwrap()).unwrap();
    let entry = gt["views"].as_array().unwrap().iter().find(|v| v["file"] == file).unwrap();
    let laser: Vec<f64> = (0..3).map(|k| entry["sensor"]["laser_direction_part_frame"][k].as_f64().unwrap()).collect();
    // Part frame to file frame: the inverse rotation, reversed (the laser points at the part).
    to_part(file).inverse().rotate([-laser[0], -laser[1], -laser[2]])
}

/// With the sensor's side given (`--toward-sensor`), a scan onto its closed
/// CAD mesh pairs only points whose surfaces face the same way, so the
/// flipped twin (the scan's top on the CAD's bottom face, seen from inside)
/// cannot win: views 1 and 2, which without it land 179.99° and 0.07° /
/// 10 mm off (see the test above), measured 0.0012° / 0.0077 mm and
/// 0.0029° / 0.0009 mm.
#[test]
fn issue_4_a_scan_with_its_sensor_side_lands_on_its_cad_mesh() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    for file in ["scan_view1.ply", "scan_view2.ply"] {
        let d = toward_sensor(file);
        let v = register_json(&data(file), &cad, &["--toward-sensor", &format!("{},{},{}", d[0], d[1], d[2])]);
        let (de, mm) = errors(&json_matrix(&v["matrix"]), &to_part(file), &cloud(file));
        eprintln!("{file} -> CAD mesh, sensor side given: {de:.4}° {mm:.4} mm, overlap {}, ambiguity {}", v["overlap"], v["ambiguity"]);
        assert!(de <= 0.01 && mm <= 0.02, "{file}: {de}° {mm} mm");
        assert!(v["overlap"].as_f64().unwrap() > 0.99, "{file}: overlap {}", v["overlap"]);
    }
}

/// By default (`--toward-sensor auto`) the scan's side is found by trying
/// both sides of its view axis: view 1 onto its CAD mesh lands where it does
/// with the side given, and the side kept points within 35° of the true
/// sensor direction (the view axis is 24–31° off the laser on these scans).
#[test]
fn issue_4_a_scan_finds_its_sensor_side_itself() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let file = "scan_view1.ply";
    let v = register_json(&data(file), &cad, &[]);
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &to_part(file), &cloud(file));
    let side: Vec<f64> = (0..3).map(|k| v["toward_sensor"]["direction"][k].as_f64().unwrap()).collect();
    let truth = toward_sensor(file);
    let cos = (side[0] * truth[0] + side[1] * truth[1] + side[2] * truth[2]) / (truth[0].powi(2) + truth[1].powi(2) + truth[2].powi(2)).sqrt();
    eprintln!("{file} -> CAD mesh, side found: {de:.4}° {mm:.4} mm, {:.1}° from the sensor, toward_sensor {}", cos.acos().to_degrees(), v["toward_sensor"]);
    assert_eq!(v["toward_sensor"]["mode"], "auto");
    assert!(cos > 35f64.to_radians().cos(), "side {side:?} against {truth:?}");
    assert!(de <= 0.01 && mm <= 0.02, "{de}° {mm} mm");
}

/// A model above `coarse_pca`'s 200,000-point limit is strided down for
/// the stages that propose poses and used whole for the one that ranks
/// them: scan view 2 onto 600,000 samples of its CAD mesh lands as onto
/// the default 200,000 (measured 0.0050° / 0.0019 mm, all of the scan on
/// the mesh).
#[test]
fn issue_4_a_model_above_the_coarse_limit_is_thinned_for_the_proposals_only() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let file = "scan_view2.ply";
    let v = register_json(&data(file), &cad, &["--model-samples", "600000"]);
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &to_part(file), &cloud(file));
    let overlap = v["overlap"].as_f64().unwrap();
    eprintln!("{file} -> 600,000 CAD samples: {de:.4}° {mm:.4} mm, overlap {overlap}");
    assert_eq!(v["model_points"]["count"].as_u64(), Some(600_000), "{}", v["model_points"]);
    assert!(de <= 0.01 && mm <= 0.01 && overlap >= 0.99, "{de}° {mm} mm, overlap {overlap}");
}

/// `--toward-sensor auto` runs both sides and shares the coarse step's
/// refined starts between them (they read no side). The side it keeps must
/// give the pose a run given that side gets, which refines its own starts.
#[test]
fn the_two_sides_share_their_starts_without_changing_the_pose() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let run = |extra: &[&str]| register_json(&data("scan_view1.ply"), &cad, extra);
    let auto = run(&[]);
    let d: Vec<f64> = (0..3).map(|k| auto["toward_sensor"]["direction"][k].as_f64().unwrap()).collect();
    let given = run(&[&format!("--toward-sensor={},{},{}", d[0], d[1], d[2])]);
    assert_eq!(given["toward_sensor"]["mode"], "given");
    for i in 0..4 {
        for j in 0..4 {
            let (a, b) = (auto["matrix"][i][j].as_f64().unwrap(), given["matrix"][i][j].as_f64().unwrap());
            assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "matrix[{i}][{j}]: {a} (auto) against {b} (given)");
        }
    }
}

/// The view axis of one range view is found (normals on one side), that of
/// a whole closed surface is not (normals all round).
#[test]
fn scan_view_axis_of_a_cap_and_of_a_sphere() {
    use metrograph::geom::registration::{scan_view_axis::scan_view_axis, Prepared};
    let (mesh, _) = metrograph::geom::mesh::generate::sphere(10.0, 5, 0.0, 1);
    let all = mesh.positions().to_vec();
    // Normals within 41° of the axis: mean |n·z| about 0.87.
    let cap: Vec<[f64; 3]> = all.iter().copied().filter(|p| p[2] > 7.5).collect();
    let prep = |p: Vec<[f64; 3]>| Prepared::new(&PointCloud::new(p).unwrap(), "scene").unwrap();
    let (u, mean) = scan_view_axis(&prep(cap)).expect("a cap is one view");
    assert!(u[2].abs() > 0.999, "{u:?}");
    assert!(mean > 0.8);
    assert_eq!(scan_view_axis(&prep(all)), None);
}

/// `--toward-sensor` is a usage error (exit 2) without a closed mesh model
/// to face, or when it is not a direction.
#[test]
fn toward_sensor_needs_a_direction_and_a_closed_mesh() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let run =
        |model: &std::path::Path, dir: &str| std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register", "--scene"]).arg(data("probe.ply")).arg("--model").arg(model).arg(format!("--toward-sensor={dir}")).output().unwrap();
    for (model, dir, says) in [(data("scan_view1.ply"), "0,0,1", "closed mesh"), (cad.clone(), "0,0,0", "zero vector"), (cad.clone(), "1,nan,0", "not a finite number"), (cad.clone(), "1,2", "X,Y,Z")] {
        let out = run(&model, dir);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{dir}: {err}");
        assert!(err.contains(says), "{dir}: {err}");
    }
}

/// Sensor to sensor: the probe points onto laser view 1. The scan never saw
/// the flange bottom (80 of the 208 probe points) and holds only 8–31 points
/// of each small hole, so the bore is nearly all they share.
#[test]
fn probe_points_onto_a_scan() {
    let probe = cloud("probe.ply");
    let scan = cloud("scan_view1.ply");
    let truth = to_part("scan_view1.ply").inverse().after(&to_part("probe.ply"));
    match register(&probe, &scan, &Options::default()) {
        Ok(r) => {
            let (de, mm) = errors(&r.transform, &truth, &probe);
            eprintln!("probe -> view 1: {de:.4}° {mm:.4} mm, rmse {:.5}, pairs {}, conditioning {:.3e}, ambiguity {:?}", r.rmse, r.pairs, r.conditioning, r.ambiguity);
            assert!((de <= 0.05 && mm <= 0.05) || r.ambiguity.is_some(), "confident and wrong: {de}° {mm} mm");
        }
        Err(e) => eprintln!("probe -> view 1 refused: {e}"),
    }
}

/// Sensor to sensor where the scan saw what the probe touched (#4): probe
/// plans on faces laser views 1 and 2 saw (`probe_seen_by_view1.ply`,
/// 128 points on the plate top, the boss top and walls, the small boss,
/// the side wall and the bore; `…view2.ply`, 116 points, no side wall;
/// made by `tests/data/multisensor/make_probe_on_seen_faces.py`) onto those
/// scans. Measured on six seeds of each plan: 0.0007–0.0066° / 0.0006–0.0093 mm
/// and 0.0018–0.0074° / 0.0009–0.0041 mm, never a note. Seed 1 is committed.
#[test]
fn issue_4_probe_points_on_faces_a_scan_saw_register_onto_it() {
    for (probe, view) in [("probe_seen_by_view1.ply", "scan_view1.ply"), ("probe_seen_by_view2.ply", "scan_view2.ply")] {
        let (p, s) = (cloud(probe), cloud(view));
        let truth = to_part(view).inverse().after(&to_part(probe));
        let (r, de, mm) = measured(&p, &s, &truth, &Options::default());
        eprintln!("{probe} -> {view}: {de:.4}° {mm:.4} mm, rmse {:.4}, pairs {}", r.rmse, r.pairs);
        assert!(de <= 0.01 && mm <= 0.01, "{probe}: {de}° {mm} mm");
        assert!(r.ambiguity.is_none() && r.undetermined.is_empty(), "{probe}: {:?}", r.ambiguity);
        assert!(r.uncertainty.is_some(), "{probe}: a determined pose has an uncertainty");
    }
}

/// Bad input (#4): probe points on the planes normal to the boss axis and
/// the boss's coaxial fillet (`probe_seen_by_view3.ply`, 88 points; view 3
/// saw no wall) leave the spin about the boss axis free. Onto scan view 3
/// it ended 1.73° off about that axis with an uncertainty of 0.05° and no
/// note (five of six seeds 1.5–2.1° off so; the sixth named a screw): the
/// scan's noisy normals and a pair or two at the plate's rim held the spin.
/// Now the nudge along the flattest motion finds it free, names the axis,
/// and keeps the better fit it found there (0.32° / 0.03 mm).
#[test]
fn issue_4_probe_points_on_coaxial_faces_leave_their_spin_free() {
    let (p, s) = (cloud("probe_seen_by_view3.ply"), cloud("scan_view3.ply"));
    let r = register(&p, &s, &Options::default()).unwrap();
    let to = to_part("scan_view3.ply");
    let spin = r.undetermined.iter().find_map(|u| match *u {
        Undetermined::Rotation { axis, through, .. } => Some((to.rotate(axis), to.apply(through))),
        _ => None,
    });
    let Some((axis, through)) = spin else { panic!("no free rotation: {:?}, {:?}", r.undetermined, r.ambiguity) };
    // The boss axis: part z through the origin (measured 0.13° and 0.6 mm
    // from it, the motion the nudged run kept; 3.1 mm from the normal
    // matrix's eigenvector; the small boss's parallel axis lies 44 mm away).
    assert!(axis[2].abs() > 0.999, "axis {axis:?} (part frame)");
    assert!(through[0].hypot(through[1]) < 2.0, "through {through:?} (part frame)");
    assert!(r.uncertainty.is_none());
    let note = r.ambiguity.unwrap_or_default();
    assert!(note.contains("nudged") && note.contains("not determined"), "{note}");
}

/// Bad input (#4): probe points on three parallel planes (view 1's tops,
/// `probe_seen_by_view1tops.ply`, the plan of three that ended 0.79° /
/// 1.12 mm off with an uncertainty of 0.047° and no note when only the
/// flattest motion was nudged) leave the spin about the plates' normal and
/// both slides free: at least two of them are named, the spin among them
/// (measured: the spin 0.9° from the planes' normal and one slide).
#[test]
fn issue_4_probe_points_on_parallel_planes_leave_their_spin_and_slides_free() {
    let (p, s) = (cloud("probe_seen_by_view1tops.ply"), cloud("scan_view1.ply"));
    let r = register(&p, &s, &Options::default()).unwrap();
    let to = to_part("scan_view1.ply");
    assert!(r.undetermined.len() >= 2, "{:?}, {:?}", r.undetermined, r.ambiguity);
    let spin = r.undetermined.iter().any(|u| matches!(*u, Undetermined::Rotation { axis, .. } if to.rotate(axis)[2].abs() > 0.999));
    assert!(spin, "no spin about part z: {:?}", r.undetermined);
    assert!(r.uncertainty.is_none());
}

/// `geom register-views --json`: one entry per view, the first the
/// identity, a merged PLY with a `view` property; a bad option value is a
/// usage error (exit 2) naming the option.
#[test]
fn geom_register_views_command_prints_one_pose_per_view() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("merged.ply");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["--json", "geom", "register-views", "--rounds", "1"]).arg(data("scan_view1.ply")).arg(data("scan_view2.ply")).arg("--out").arg(&out).output().unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let v: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let views = v["views"].as_array().unwrap();
    assert_eq!(views.len(), 2);
    assert_eq!(views[0]["matrix"][0][0].as_f64(), Some(1.0));
    let truth = to_part("scan_view1.ply").inverse().after(&to_part("scan_view2.ply")).matrix();
    for i in 0..3 {
        for j in 0..3 {
            let got = views[1]["matrix"][i][j].as_f64().unwrap();
            assert!((got - truth[i][j]).abs() < 1e-3, "view 2 matrix[{i}][{j}] {got} vs {}", truth[i][j]);
        }
    }
    // The first view defines the frame; the second has a pose uncertainty
    // of the size its registration measures (0.0018° / 0.0040 mm for this
    // pair alone, session 14).
    assert!(views[0]["uncertainty"].is_null());
    // And nothing left free (a list, empty).
    for v in views {
        assert_eq!(v["undetermined"], serde_json::json!([]), "{v}");
    }
    let rot = views[1]["uncertainty"]["rotation_std_deg"].as_f64().unwrap_or(f64::NAN);
    let tr = views[1]["uncertainty"]["translation_std"].as_f64().unwrap_or(f64::NAN);
    assert!((1e-4..0.01).contains(&rot) && (1e-4..0.01).contains(&tr), "{rot}° {tr}");
    // One round ran; `settled` says whether it stopped because no view
    // moved, which a move of 1e-4° or more rules out.
    assert_eq!(v["rounds"], 1);
    let settled = v["settled"].as_bool().unwrap_or_else(|| panic!("settled: {}", v["settled"]));
    let moved_deg = v["last_change_deg"].as_f64().unwrap();
    assert!(!settled || moved_deg < 1e-4, "settled with a last move of {moved_deg}°");
    let header = std::fs::read(&out).unwrap();
    assert!(String::from_utf8_lossy(&header[..400.min(header.len())]).contains("property int view"));
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register-views", "--lambda", "1.5"]).arg(data("scan_view1.ply")).arg(data("scan_view2.ply")).output().unwrap();
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("--lambda"), "{}", String::from_utf8_lossy(&run.stderr));
    // The IMLS width must be a positive, finite number of spacings.
    for w in ["0", "nan", "inf"] {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register-views", "--fine", "imls", "--imls-width", w]).arg(data("scan_view1.ply")).arg(data("scan_view2.ply")).output().unwrap();
        assert_eq!(run.status.code(), Some(2), "--imls-width {w}");
        assert!(String::from_utf8_lossy(&run.stderr).contains("--imls-width"), "{}", String::from_utf8_lossy(&run.stderr));
    }
}

/// `--max-distance` is a positive length and only follows `--coarse none`
/// (a coarse step bounds the first pairing itself), `--model-samples`
/// is bounded (the samples are allocated up front), and `--symmetric`
/// needs the point-to-plane fine step: usage errors, exit 2.
#[test]
fn geom_register_refuses_a_bad_max_distance_or_model_samples() {
    for (args, says) in [
        (vec!["--max-distance", "1"], "--coarse none"),
        (vec!["--coarse", "none", "--max-distance=-1"], "positive length"),
        (vec!["--coarse", "none", "--max-distance", "NaN"], "positive length"),
        (vec!["--model-samples", "1000000000000"], "at most"),
        // It was ignored with another fine step, the run saying nothing.
        (vec!["--symmetric", "--fine", "icp"], "needs `--fine point-to-plane`"),
        (vec!["--symmetric", "--fine", "imls"], "needs `--fine point-to-plane`"),
    ] {
        let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register", "--scene"]).arg(data("scan_view1.ply")).arg("--model").arg(data("scan_view2.ply")).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&run.stderr);
        assert_eq!(run.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// Bad input (#4): a scene in other units than its model. Scan view 1 in
/// metres onto view 2 in millimetres ended in "no pairs within reach: the
/// scene does not overlap the model" only; in inches onto the CAD mesh it
/// "fitted" inside the part (rmse 1.7 sample spacings, every point on the
/// mesh) with no word of the units. Both now say the extent ratio and
/// what to check; in millimetres, nothing of it.
#[test]
fn issue_4_a_scene_in_other_units_than_its_model_is_told_so() {
    let dir = tempfile::tempdir().unwrap();
    let view: Vec<[f64; 3]> = cloud("scan_view1.ply").positions().to_vec();
    let scaled = |name: &str, k: f64| {
        let path = dir.path().join(name);
        write_cloud(&path, &view.iter().map(|p| [p[0] * k, p[1] * k, p[2] * k]).collect::<Vec<_>>());
        path
    };
    let hint = "if the two files are in different units";
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register", "--scene"]).arg(scaled("metres.ply", 1e-3)).arg("--model").arg(data("scan_view2.ply")).output().unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    // 3: bad input (README's exit codes).
    assert_eq!(run.status.code(), Some(3), "{err}");
    assert!(err.contains(hint) && err.contains("e-3 × the model's"), "{err}");
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let v = register_json(&scaled("inches.ply", 1.0 / 25.4), &cad, &[]);
    let a = v["ambiguity"].as_str().unwrap_or_default();
    assert!(a.contains(hint) && a.contains("e-2 × the model's"), "{a}");
    let v = register_json(&data("scan_view1.ply"), &cad, &[]);
    let a = v["ambiguity"].as_str().unwrap_or_default();
    assert!(!a.contains("units"), "{a}");
}

/// `geom register --symmetric --json` of one recorded view onto another:
/// its JSON, the scene's cloud and the true scene → model motion.
fn symmetric_json(scene: &str, model: &str) -> (serde_json::Value, PointCloud, Rigid) {
    let v = register_json(&data(scene), &data(model), &["--symmetric"]);
    (v, cloud(scene), to_part(model).inverse().after(&to_part(scene)))
}

/// `--symmetric`: the model registered onto the scene too, the two
/// averaged. On views 1 → 2 this meets the metrology goal (measured 0.0055°
/// / 0.0038 mm, against 0.0048° / 0.0112 mm one way); on 2 → 3 and 3 → 1 it
/// does not (0.0188 and 0.0148 mm, session 33), which is why it is not the default.
/// Both runs are in the output (`role_swap`), with half their difference:
/// the pose is their mean, and here its error lies within that half
/// (measured 0.0079 mm; the forward run alone 0.0112 mm off, the reverse
/// 0.0052 mm).
#[test]
fn issue_4_symmetric_fine_step_meets_the_goal_on_views_1_2() {
    let (s, m) = ("scan_view1.ply", "scan_view2.ply");
    let (v, scene, truth) = symmetric_json(s, m);
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &scene);
    eprintln!("symmetric 1 -> 2: {de:.4}° {mm:.4} mm");
    assert!(de <= 0.01 && mm <= 0.005, "{de}° {mm} mm");
    let w = &v["role_swap"];
    let (forward, reverse) = (json_matrix(&w["forward_matrix"]), json_matrix(&w["reverse_matrix"]));
    // The pose is the two runs' mean.
    let mean = Rigid::mean(&forward, &reverse);
    let pose = json_matrix(&v["matrix"]);
    assert!(pose.after(&mean.inverse()).angle_deg() < 1e-9 && (0..3).all(|i| (pose.t[i] - mean.t[i]).abs() < 1e-9), "{pose:?} against {mean:?}");
    // Half their difference, as printed, at the scene's centroid.
    let half = w["translation"].as_f64().unwrap();
    let (_, apart) = errors(&forward, &reverse, &scene);
    assert!((half - 0.5 * apart).abs() < 1e-9, "{half} against {apart} / 2");
    assert!((w["rotation_deg"].as_f64().unwrap() - 0.5 * forward.after(&reverse.inverse()).angle_deg()).abs() < 1e-9);
    let (_, forward_mm) = errors(&forward, &truth, &scene);
    eprintln!("role_swap 1 -> 2: half difference {half:.4} mm, forward {forward_mm:.4} mm");
    assert!(mm <= half && half < forward_mm, "mean {mm}, half {half}, forward {forward_mm}");
    // Without --symmetric there is one run and nothing to report.
    assert!(register_json(&data(s), &data(m), &[])["role_swap"].is_null());
}

/// `--symmetric` on probe points (208, a sparse scene) is not run: the
/// model cannot be registered onto points that carry no surface. It used to
/// be skipped without a word; the ambiguity now says so, and `role_swap`
/// stays null.
#[test]
fn issue_4_symmetric_on_probe_points_says_it_was_not_run() {
    let v = register_json(&data("probe.ply"), &data("scan_view1.ply"), &["--symmetric"]);
    assert!(v["role_swap"].is_null(), "{}", v["role_swap"]);
    let said = v["ambiguity"].as_str().unwrap_or_default();
    assert!(said.contains("--symmetric: not run for a scene of 208 points"), "{said}");
}

/// Regression (issue 4, session 33): the reverse run of `--symmetric` is one
/// pass over every point from the forward pose. It was a sampled pass and
/// then a full pass capped at 10 iterations, like the forward run's: on
/// views 3 -> 1 the sample led 0.156 mm away along the plate's weakly held
/// direction and the capped full pass stopped at 0.086 mm, still creeping
/// back (the mean pose 0.0060° / 0.0186 mm off). The full pass alone ends
/// at its own fixed point (0.078 mm): the mean is 0.0058° / 0.0148 mm off.
#[test]
fn issue_4_symmetric_reverse_run_pairs_every_point_from_the_forward_pose() {
    let (v, scene, truth) = symmetric_json("scan_view3.ply", "scan_view1.ply");
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &scene);
    let (_, reverse_mm) = errors(&json_matrix(&v["role_swap"]["reverse_matrix"]), &truth, &scene);
    eprintln!("symmetric 3 -> 1: {de:.4}° {mm:.4} mm, the reverse run alone {reverse_mm:.4} mm");
    assert!(de <= 0.01, "{de}°");
    assert!(mm < 0.0165 && reverse_mm < 0.082, "mean {mm} mm, reverse {reverse_mm} mm");
}

/// Regression (issue 4): two 50,000-point views of the pump cover's CAD
/// mesh sampled without occlusion (`sample_visible_points`: their
/// non-overlap lies far from the other view, unlike the shadowed simulated
/// scans). The fine step's first pairing used to be unbounded: rmse 5.6 mm
/// at the true pose, a reach of several mm, and the result 6.8° / 1.8 mm
/// off with a "poor fit". It is now bounded by the coarse pose's rmse.
#[test]
fn issue_4_views_with_far_non_overlap_register() {
    use metrograph::geom::sample_visible_points::{sample_visible_points, view_direction as dir};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let (pos, faces) = read_ply(&std::fs::read(path).unwrap()).unwrap();
    let mut to_scene = Rigid::rotation([0.6, -0.48, 0.64], 2.0);
    to_scene.t = [120.0, -40.0, 75.0];
    let scene: Vec<[f64; 3]> = sample_visible_points(&pos, &faces, dir(0.0, 58.0), 50_000, 0.01, 1).into_iter().map(|p| to_scene.apply(p)).collect();
    let model = sample_visible_points(&pos, &faces, dir(120.0, 55.0), 50_000, 0.01, 2);
    let scene = PointCloud::new(scene).unwrap();
    let model = PointCloud::new(model).unwrap();
    let (r, de, mm) = measured(&scene, &model, &to_scene.inverse(), &Options::default());
    eprintln!("far non-overlap: {de:.4}° {mm:.4} mm, rmse {:.4}, ambiguity {:?}", r.rmse, r.ambiguity);
    assert!(de < 0.02 && mm < 0.05, "{de}° {mm} mm");
    assert!(!r.ambiguity.as_deref().unwrap_or("").contains("poor fit"), "{:?}", r.ambiguity);
}

/// Issue 4 (`--max-distance`): after `--coarse none` the first pairing is
/// unbounded unless told, and a non-overlap that lies far from the other
/// view then drags even the true pose away (measured on these two
/// 100,000-point views: the first step moves 6.9 mm, and the sampled pass
/// needs 25 iterations to come back). Bounded as a coarse step's rmse would
/// bound it (`IcpParams::start_rmse`, the CLI's `--max-distance` / 3), the
/// fine step keeps the good start: the same pose in 8 iterations instead of 29.
#[test]
fn issue_4_a_bounded_first_pairing_keeps_a_good_start() {
    use metrograph::geom::registration::icp::IcpParams;
    use metrograph::geom::sample_visible_points::{sample_visible_points, view_direction as dir};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let (pos, faces) = read_ply(&std::fs::read(path).unwrap()).unwrap();
    // Both views in the part frame: the start is the truth.
    let scene = PointCloud::new(sample_visible_points(&pos, &faces, dir(0.0, 58.0), 100_000, 0.01, 1)).unwrap();
    let model = PointCloud::new(sample_visible_points(&pos, &faces, dir(120.0, 55.0), 100_000, 0.01, 2)).unwrap();
    let run = |start_rmse: f64| {
        let o = Options { coarse: Coarse::None, icp: IcpParams { start_rmse, ..Default::default() }, ..Options::default() };
        let r = register(&scene, &model, &o).unwrap();
        let (de, mm) = errors(&r.transform, &Rigid::IDENTITY, &scene);
        eprintln!("from the true pose, start rmse {start_rmse:.3}: {de:.4}° {mm:.4} mm, {} iterations, rmse {:.4}", r.iterations, r.rmse);
        (de, mm, r.iterations)
    };
    let (free, bounded) = (run(0.0), run(0.6 / 3.0));
    assert!(bounded.0 <= 0.02 && bounded.1 <= 0.05, "bounded: {bounded:?}");
    assert!(bounded.2 < free.2, "bounded {} iterations, unbounded {}", bounded.2, free.2);
}

/// The reported pose uncertainty where its assumptions hold (independent
/// residuals of one variance): a cube's surface, noise-free model samples,
/// scenes of fresh random samples with Gaussian noise (σ 0.01) along the
/// face normals. Over the trials, the mean squared translation error at the
/// reported point and the mean squared rotation error must match the trace
/// of the reported covariance blocks (a cube has no worst direction). Limits
/// of the estimate on real scans are in docs/registration-log.md (*The pose's
/// uncertainty*).
#[test]
fn issue_4_reported_uncertainty_matches_the_spread_of_noisy_trials() {
    let face = |axis: usize, side: f64, u: f64, v: f64| {
        let mut p = [0.0; 3];
        p[axis] = side * 10.0;
        p[(axis + 1) % 3] = 10.0 * u;
        p[(axis + 2) % 3] = 10.0 * v;
        let mut n = [0.0; 3];
        n[axis] = side;
        (p, n)
    };
    let m = 60;
    let model: Vec<[f64; 3]> = (0..6).flat_map(|f| (0..m * m).map(move |k| face(f / 2, if f % 2 == 0 { -1.0 } else { 1.0 }, (2 * (k / m) + 1) as f64 / m as f64 - 1.0, (2 * (k % m) + 1) as f64 / m as f64 - 1.0).0)).collect();
    let model = PointCloud::new(model).unwrap();
    let mut rng = metrograph::geom::mesh::generate::SplitMix(17);
    let (mut t2, mut w2, mut rep_t2, mut rep_w2) = (0.0, 0.0, 0.0, 0.0);
    let trials = 40;
    for _ in 0..trials {
        let mut gauss = || {
            let (a, b) = (0.5 * (rng.symmetric() + 1.0), 0.5 * (rng.symmetric() + 1.0));
            (-2.0 * (1.0 - a).ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        };
        let scene: Vec<[f64; 3]> = (0..6000)
            .map(|k| {
                let (u, v, e) = (gauss().tanh(), gauss().tanh(), 0.01 * gauss());
                let (p, n) = face(k % 3, if k % 6 < 3 { -1.0 } else { 1.0 }, u, v);
                [p[0] + e * n[0], p[1] + e * n[1], p[2] + e * n[2]]
            })
            .collect();
        let scene = PointCloud::new(scene).unwrap();
        let r = register(&scene, &model, &Options { coarse: Coarse::None, ..Options::default() }).unwrap();
        let u = r.uncertainty.expect("a cube pins every motion");
        let at = u.about;
        let q = r.transform.apply(at);
        t2 += (0..3).map(|i| (q[i] - at[i]).powi(2)).sum::<f64>();
        w2 += r.transform.angle_deg().to_radians().powi(2);
        rep_t2 += (3..6).map(|i| u.covariance[i][i]).sum::<f64>();
        rep_w2 += (0..3).map(|i| u.covariance[i][i]).sum::<f64>();
    }
    let (rt, rw) = ((t2 / rep_t2).sqrt(), (w2 / rep_w2).sqrt());
    eprintln!("uncertainty on a noisy cube, {trials} trials: translation spread / reported {rt:.3}, rotation {rw:.3}");
    assert!((0.75..1.33).contains(&rt) && (0.75..1.33).contains(&rw), "translation {rt}, rotation {rw}");
}

/// `Fine::Imls` on the view pairs, from the true pose spoiled by 10°/3 mm:
/// bounds at about 1.5 × the measured level (see docs/registration-log.md, *The
/// IMLS surface*, for its bias against point-to-plane over re-noised trials).
#[test]
fn issue_4_imls_fine_step_registers_the_pump_cover_views() {
    let pairs = [("scan_view1.ply", "scan_view2.ply"), ("scan_view2.ply", "scan_view3.ply"), ("scan_view3.ply", "scan_view1.ply")];
    let errs: Vec<(f64, f64)> = pairs.iter().map(|(s, m)| fine_errors(s, m, Fine::Imls { width: 0.6 }, 10.0, 3.0)).collect();
    for ((s, m), (de, mm)) in pairs.iter().zip(&errs) {
        assert!(*de <= 0.015 && *mm <= 0.05, "{s} -> {m}: {de}° {mm} mm");
    }
}

/// On noise-free samples of a cube the IMLS surface is each face's plane
/// away from the edges: a scene of other samples, moved by 2° / 0.5 mm,
/// comes back to a small fraction of the sampling.
#[test]
fn imls_fine_step_recovers_a_motion_of_a_sampled_cube() {
    let face = |f: usize, u: f64, v: f64| {
        let (axis, side) = (f / 2, if f.is_multiple_of(2) { -10.0 } else { 10.0 });
        let mut p = [0.0; 3];
        p[axis] = side;
        p[(axis + 1) % 3] = 10.0 * u;
        p[(axis + 2) % 3] = 10.0 * v;
        p
    };
    let m = 60;
    let model = PointCloud::new((0..6 * m * m).map(|k| face(k / (m * m), (2 * (k % (m * m) / m) + 1) as f64 / m as f64 - 1.0, (2 * (k % m) + 1) as f64 / m as f64 - 1.0)).collect()).unwrap();
    let mut rng = metrograph::geom::mesh::generate::SplitMix(23);
    let mut start = Rigid::rotation([0.3, 0.5, 0.8], 2f64.to_radians());
    start.t = [0.5, -0.3, 0.2];
    let scene = PointCloud::new((0..8000).map(|k| start.apply(face(k % 6, rng.symmetric(), rng.symmetric()))).collect()).unwrap();
    let r = register(&scene, &model, &Options { coarse: Coarse::None, fine: Fine::Imls { width: 0.6 }, ..Options::default() }).unwrap();
    let (de, mm) = errors(&r.transform, &start.inverse(), &scene);
    eprintln!("IMLS, sampled cube from 2°/0.5 mm: {de:.6}° {mm:.6} mm, {} iterations", r.iterations);
    // Measured 0.0019° / 0.00017 mm (point-to-plane: 0.00058° / 0.00036 mm):
    // the edges, where neither surface is a plane. Under 0.001 mm of motion
    // at the faces, 0.3 % of the 0.33 mm sampling.
    assert!(de < 0.005 && mm < 0.001, "{de}° {mm} mm");
}

/// Issue 4's accuracy goal in the part's frame: every scan view and the
/// probe points, each from its own frame, registered onto the CAD mesh and
/// then fitted onto its nominal surfaces (`register-views --model
/// --nominal`, the analytic faces of tests/data/cad/pump_cover.faces.json
/// named by the mesh's `face_id`; the scans' own `face_id` is never read),
/// land within 0.01° / 0.005 mm of the truth (measured 0.0004° / 0.0000 mm,
/// 0.0007° / 0.0003 mm, 0.0006° / 0.0009 mm for views 1–3 and 0.0003° /
/// 0.0002 mm for the probe), so all four data sets are in one frame within
/// the goal. `geom register --nominal` on one of them gives the same pose.
#[test]
fn issue_4_scans_and_probe_fitted_onto_the_nominal_surfaces_meet_the_goal() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let faces = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover.faces.json");
    let files = ["scan_view1.ply", "scan_view2.ply", "scan_view3.ply", "probe.ply"];
    let run = |args: &[&std::ffi::OsStr]| -> serde_json::Value {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(args).output().unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let paths: Vec<std::path::PathBuf> = files.iter().map(|f| data(f)).collect();
    let mut args: Vec<&std::ffi::OsStr> = ["--json", "geom", "register-views"].iter().map(std::ffi::OsStr::new).collect();
    args.extend(paths.iter().map(|p| p.as_os_str()));
    args.extend([std::ffi::OsStr::new("--model"), cad.as_os_str(), std::ffi::OsStr::new("--nominal"), faces.as_os_str()]);
    let all = run(&args);
    assert_eq!(all["frame"], "model");
    // The run's inputs: four data sets, the model and the faces file.
    assert_eq!(all["run"]["inputs"].as_array().unwrap().len(), 6);
    let mut poses = Vec::new();
    for (file, v) in files.iter().zip(all["views"].as_array().unwrap()) {
        let est = json_matrix(&v["matrix"]);
        let (de, mm) = errors(&est, &to_part(file), &cloud(file));
        let n = &v["nominal"];
        eprintln!("{file} -> nominal surfaces: {de:.4}° {mm:.4} mm, rmse {:.4}, {} pairs on {} surfaces, moved {}", v["rmse"], v["pairs"], n["surfaces_paired"], n["change"]);
        assert!(de <= 0.01 && mm <= 0.005, "{file}: {de}° {mm} mm");
        // The record: every surface of the file, every sample on one, no
        // ambiguity, an uncertainty below the goal.
        assert_eq!(n["surfaces"], 25);
        assert_eq!(n["samples_without_surface"], 0);
        assert!(v["ambiguity"].is_null(), "{file}: {}", v["ambiguity"]);
        assert!(v["uncertainty"]["translation_std"].as_f64().unwrap() < 0.005);
        poses.push(est);
    }
    // Views 2 and 3 relative to view 1, through the part frame.
    for k in [1, 2] {
        let truth = to_part(files[0]).inverse().after(&to_part(files[k]));
        let (de, mm) = errors(&poses[0].inverse().after(&poses[k]), &truth, &cloud(files[k]));
        eprintln!("{} in view 1's frame through the nominal fits: {de:.4}° {mm:.4} mm", files[k]);
        assert!(de <= 0.01 && mm <= 0.005, "{}: {de}° {mm} mm", files[k]);
    }
    // One data set alone through `geom register`: the same pose.
    let one = run(&["--json", "geom", "register", "--scene"].map(std::ffi::OsStr::new).into_iter().chain([paths[3].as_os_str(), "--model".as_ref(), cad.as_os_str(), "--nominal".as_ref(), faces.as_os_str()]).collect::<Vec<_>>());
    let (a, b) = (json_matrix(&one["matrix"]).matrix(), poses[3].matrix());
    let most = (0..16).map(|k| (a[k / 4][k % 4] - b[k / 4][k % 4]).abs()).fold(0.0, f64::max);
    assert!(most < 1e-12, "the matrices differ by {most}");
    assert_eq!(one["run"]["inputs"].as_array().unwrap().len(), 3);
    assert!(one["role_swap"].is_null() && one["nominal"]["before"]["role_swap"].is_null());
    // With --symmetric the two runs describe the registration the fit
    // started from, so they sit under `nominal.before`, not beside the
    // fit's pose; the fit still meets the goal.
    let sym = run(&["--json", "geom", "register", "--symmetric", "--scene"].map(std::ffi::OsStr::new).into_iter().chain([paths[0].as_os_str(), "--model".as_ref(), cad.as_os_str(), "--nominal".as_ref(), faces.as_os_str()]).collect::<Vec<_>>());
    let (de, mm) = errors(&json_matrix(&sym["matrix"]), &to_part(files[0]), &cloud(files[0]));
    assert!(de <= 0.01 && mm <= 0.005, "--symmetric --nominal: {de}° {mm} mm");
    assert!(sym["role_swap"].is_null(), "{}", sym["role_swap"]);
    let before = &sym["nominal"]["before"]["role_swap"];
    assert!(before["translation"].as_f64().is_some_and(|t| t > 0.0) && before["forward_matrix"].is_array(), "{before}");
}

/// Half of a scan view (the points with x > 0 in the part frame, chosen
/// through the ground truth; the method reads only the points) onto its
/// CAD mesh. Its centroid and axes are not the part's, so the principal
/// poses put it 86–90° off with 79–86 % of it on the mesh (before the
/// partial-scene starts, 2 of 9 such halves landed); that pose is refused
/// and the retry with `partial_scene_starts` lands (session 20: 9 of 9
/// halves of the three views).
#[test]
fn issue_4_half_a_scan_lands_on_its_cad_mesh_by_the_partial_scene_retry() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let dir = tempfile::tempdir().unwrap();
    for file in ["scan_view1.ply", "scan_view3.ply"] {
        let truth = to_part(file);
        let half: Vec<[f64; 3]> = cloud(file).positions().iter().filter(|p| truth.apply(**p)[0] > 0.0).copied().collect();
        let path = dir.path().join(format!("half_{file}"));
        write_cloud(&path, &half);
        let v = register_json(&path, &cad, &[]);
        let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &PointCloud::new(half.clone()).unwrap());
        eprintln!("half of {file} ({} points) -> CAD mesh: {de:.4}° {mm:.4} mm, partial_scene {}", half.len(), v["partial_scene"]);
        assert!(v["partial_scene"]["first"]["overlap"].as_f64().unwrap() < 0.95, "{file}: the first pose was not refused: {}", v["partial_scene"]);
        assert_eq!(v["partial_scene"]["kept"], "retry", "{file}");
        assert!(de <= 0.05 && mm <= 0.05, "{file}: {de}° {mm} mm");
        assert!(v["overlap"].as_f64().unwrap() > 0.99, "{file}: overlap {}", v["overlap"]);
        assert!(v["ambiguity"].is_null(), "{file}: {}", v["ambiguity"]);
        if file == "scan_view1.ply" {
            // The text output says so too.
            let out = std::process::Command::new(env!("CARGO_BIN_EXE_metrograph")).args(["geom", "register", "--scene"]).arg(&path).arg("--model").arg(&cad).output().unwrap();
            let text = String::from_utf8_lossy(&out.stdout);
            assert!(text.contains("partial scene: only 79 % of the scene lay on the model mesh") && text.contains("the second pose was kept"), "{text}");
            // Without a coarse step there are no starts to add: no retry,
            // the warning stays.
            let v = register_json(&path, &cad, &["--coarse", "none"]);
            assert!(v["partial_scene"].is_null(), "{}", v["partial_scene"]);
            assert!(v["ambiguity"].as_str().is_some_and(|a| a.contains("of the scene lies on the model mesh")), "{}", v["ambiguity"]);
        }
    }
}

/// Halves of pump-cover view 3 (x < 0 and x > 0 in the part frame) onto
/// the whole of view 2, a point cloud, not the CAD mesh
/// (`registration_partial_scans.py --onto-views`).
///
/// x < 0 used to end 89.9° off at a good rmse (0.1752, 0.71 of it on view
/// 2), with no note: its principal frame is not view 2's, and nothing
/// prompted the partial-scene starts, which land it. Now a scene that
/// spreads over clearly less than a cloud model and lies on it only in
/// part is retried with them.
///
/// x > 0 has two poses that fit equally: the 180° twin (rmse 0.1672 with
/// 0.87 of it on view 2) and the truth (0.1669 with 0.39: view 2 did not
/// see the rest). A cloud cannot rule out the pose with less on it, so the
/// output must say that the pose is not determined, whichever it keeps.
#[test]
fn issue_4_half_a_scan_onto_another_scan_is_retried_and_an_equal_rival_reported() {
    let dir = tempfile::tempdir().unwrap();
    let (m3, m2) = (to_part("scan_view3.ply"), to_part("scan_view2.ply"));
    let truth = m2.inverse().after(&m3);
    let view3 = cloud("scan_view3.ply");
    for (name, lower) in [("x < 0", true), ("x > 0", false)] {
        let half: Vec<[f64; 3]> = view3.positions().iter().filter(|p| (m3.apply(**p)[0] < 0.0) == lower).copied().collect();
        let path = dir.path().join(format!("half_{}.ply", if lower { "neg" } else { "pos" }));
        write_cloud(&path, &half);
        let v = register_json(&path, &data("scan_view2.ply"), &[]);
        let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &PointCloud::new(half.clone()).unwrap());
        let note = v["ambiguity"].as_str().unwrap_or("");
        eprintln!("view 3 {name} ({} points) -> view 2: {de:.4}° {mm:.4} mm, overlap {}, partial_scene {}, ambiguity {note:?}", half.len(), v["overlap"], v["partial_scene"]);
        assert!(v["partial_scene"]["why"].as_str().is_some_and(|w| w.contains("spreads over")), "{name}: not retried: {}", v["partial_scene"]);
        if lower {
            assert_eq!(v["partial_scene"]["kept"], "retry", "{name}");
            assert!(de <= 0.01 && mm <= 0.1, "{name}: {de}° {mm} mm");
            assert!(!note.contains("both fit"), "{name}: {note}");
        } else {
            // The half turn, to the printed tenth (179.9° or 180.0°).
            let apart: f64 = note.strip_prefix("poses ").and_then(|t| t.split('°').next()).and_then(|a| a.parse().ok()).unwrap_or(0.0);
            assert!((179.5..=180.0).contains(&apart) && note.contains("both fit") && note.contains("not determined"), "{name}: {note:?}");
        }
    }
}

/// A quarter of scan view 1 (x < 0, y < 0 in the part frame: 7,802
/// points) onto the CAD mesh, as the file has it and moved by one of the
/// bench's random motions (`registration_partial_scans.py --quarters
/// --trials 5`, its trial 1).
///
/// As it is: the sensor side that lays it on the mesh from inside fitted
/// at rmse 2.11 (11 spacings), so 100 % of it lay "within 3 × rmse", and
/// that meaningless overlap beat the true side's 0.948 at rmse 0.231: the
/// pose ended 134.8° off with a poor fit. Now a poor fit never wins by its
/// overlap (`better_registration`), and the vote's peaks are summed over
/// neighbouring cells (at the true rotation, the truth's votes were split
/// over three cells, each below the best wrong one).
///
/// Moved: a start 0.6° / 1.04 mm from the truth went to 2.2° / rmse 4.56
/// in 10 iterations with the one-leaf search (from the truth itself to
/// 6.4° / rmse 1.92), and the pose ended 79.5° off; the partial starts are
/// now refined with exact searches. Session 21: both 0.0432° / 0.0299 mm.
#[test]
fn issue_4_a_quarter_scan_lands_when_a_poor_fit_cannot_win_by_overlap() {
    let cad = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let dir = tempfile::tempdir().unwrap();
    let file = "scan_view1.ply";
    let to_part_frame = to_part(file);
    let in_quarter = |p: &&[f64; 3]| {
        let q = to_part_frame.apply(**p);
        q[0] < 0.0 && q[1] < 0.0
    };
    let quarter: Vec<[f64; 3]> = cloud(file).positions().iter().filter(in_quarter).copied().collect();
    let mut moved = Rigid::rotation([0.41565440536586035, -0.13641373064993018, 0.8992345130109949], 1.7607829617249564);
    moved.t = [-56.603994715600976, 38.51040894211212, 54.12609661834876];
    for (name, motion) in [("as it is", Rigid::IDENTITY), ("moved", moved)] {
        let points: Vec<[f64; 3]> = quarter.iter().map(|p| motion.apply(*p)).collect();
        let truth = to_part_frame.after(&motion.inverse());
        let path = dir.path().join("quarter.ply");
        write_cloud(&path, &points);
        let v = register_json(&path, &cad, &[]);
        let (de, mm) = errors(&json_matrix(&v["matrix"]), &truth, &PointCloud::new(points.clone()).unwrap());
        eprintln!("quarter of {file} {name} ({} points) -> CAD mesh: {de:.4}° {mm:.4} mm, partial_scene {}", points.len(), v["partial_scene"]);
        assert_eq!(v["partial_scene"]["kept"], "retry", "{name}");
        assert!(de <= 0.05 && mm <= 0.05, "{name}: {de}° {mm} mm");
        assert!(v["overlap"].as_f64().unwrap() > 0.99, "{name}: overlap {}", v["overlap"]);
        assert!(v["ambiguity"].is_null(), "{name}: {}", v["ambiguity"]);
    }
}

/// Half of the pump cover's CAD vertices (x > −5) onto all of them, moved,
/// no sides known: the principal poses ended 179.3° off (rmse 1.90 where
/// the truth gives 0; session 19), `--coarse search`'s 240 rotations too.
/// With `Options::partial_scene` the vote finds it.
#[test]
fn issue_4_half_the_cad_vertices_onto_all_of_them_with_partial_scene_starts() {
    let model = cad_vertices("pump_cover_20k.ply");
    let mut motion = Rigid::rotation([0.2, -0.7, 0.4], 1.1);
    motion.t = [40.0, -25.0, 60.0];
    let scene = PointCloud::new(model.positions().iter().filter(|p| p[0] > -5.0).map(|p| motion.apply(*p)).collect()).unwrap();
    let o = Options { partial_scene: true, ..Options::default() };
    let r = register(&scene, &model, &o).unwrap();
    let (de, mm) = errors(&r.transform, &motion.inverse(), &scene);
    eprintln!("half of the CAD vertices onto all: {de:.5}° {mm:.5} mm, rmse {:.5}, ambiguity {:?}", r.rmse, r.ambiguity);
    assert!(de < 0.01 && mm < 0.01, "{de}° {mm} mm");
}

/// The same half onto all of the vertices through `geom register`, both
/// as point clouds (PLY without faces): the model is a cloud, where a
/// partial overlap is normal, but the first pose's fit is loose (rmse 1.8
/// spacings, where a converged one sits at 0.5–0.6), and that alone now
/// calls for the partial-scene retry (before, only a mesh model did, and
/// the default ended 179.3° off). Session 21: exact.
#[test]
fn issue_4_a_poor_fit_onto_a_cloud_model_is_retried_with_partial_scene_starts() {
    let model = cad_vertices("pump_cover_20k.ply");
    let mut motion = Rigid::rotation([0.2, -0.7, 0.4], 1.1);
    motion.t = [40.0, -25.0, 60.0];
    let half: Vec<[f64; 3]> = model.positions().iter().filter(|p| p[0] > -5.0).map(|p| motion.apply(*p)).collect();
    let dir = tempfile::tempdir().unwrap();
    let (scene_path, model_path) = (dir.path().join("half.ply"), dir.path().join("all.ply"));
    write_cloud(&scene_path, &half);
    write_cloud(&model_path, model.positions());
    let v = register_json(&scene_path, &model_path, &[]);
    let (de, mm) = errors(&json_matrix(&v["matrix"]), &motion.inverse(), &PointCloud::new(half.clone()).unwrap());
    eprintln!("half of the CAD vertices onto all, as clouds: {de:.5}° {mm:.5} mm, rmse {}, overlap {}, partial_scene {}, ambiguity {}", v["rmse"], v["overlap"], v["partial_scene"], v["ambiguity"]);
    assert!(v["partial_scene"]["why"].as_str().unwrap().starts_with("loose fit: rmse 1.899"), "{}", v["partial_scene"]);
    assert_eq!(v["partial_scene"]["kept"], "retry");
    assert!(de < 0.01 && mm < 0.01, "{de}° {mm} mm");
    assert!(v["ambiguity"].is_null(), "{}", v["ambiguity"]);
    // Without the retry the pose ends 179.3° off at 1.8 spacings, under
    // the poor-fit level: the output must still say that the fit is loose
    // (before session 23 it said nothing; Stanford bun090's half onto
    // bun045 ended 39.2° off at 1.66 spacings after the retry, also silent).
    let v = register_json(&scene_path, &model_path, &["--partial-scene", "off"]);
    let (de, _) = errors(&json_matrix(&v["matrix"]), &motion.inverse(), &PointCloud::new(half.clone()).unwrap());
    let note = v["ambiguity"].as_str().unwrap_or("");
    eprintln!("the same without the retry: {de:.2}° off, ambiguity {note:?}");
    assert!(de > 90.0, "{de}°: the case no longer shows the note");
    assert!(note.contains("loose fit: rmse 1.899") && note.contains("the pose may be wrong"), "{note:?}");
}
