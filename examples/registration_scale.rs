//! Registration speed at scale (issue 4's performance goal: two 100,000-point
//! partial views in ≤ 0.5 s, a 1,000,000-point scan against a 1,000,000-point
//! model in ≤ 5 s).
//!
//! Two partial views of the pump cover are sampled from its CAD mesh
//! (`tests/data/cad/pump_cover_20k.ply`, outward-oriented) by
//! `geom::sample_visible_points`: area-uniform points on the triangles
//! facing each view direction (incidence under 60°, no occlusion test),
//! Gaussian noise σ = 0.01 mm along the view direction, each view then
//! written in a frame of its own (a fixed random rigid motion). The view
//! directions are those of the simulated scans 1 and 2 (azimuth 0°/120°,
//! elevation 58°/55°).
//!
//! Run: `cargo run --release --example registration_scale [N] [RUNS] [--write DIR] [--imls] [--symmetric]`
//! (defaults 100000 and 3; `--imls` runs the fine step as `Fine::Imls`,
//! `--symmetric` sets `Options::symmetric`). Prints, per run, the registration's wall time
//! (coarse + fine, from the two point arrays: trees and local shape
//! included) and the baseline measured in the same run: building a k-d tree
//! of the model and finding every scene point's exact nearest model point
//! once, at the true pose, the queries in Morton order (the least any ICP
//! does once). Then the medians
//! and their ratio, and the pose error against the construction.
//! `--write DIR` also writes `scene.ply`, `model.ply` and `T_true.txt`
//! (4×4 row-major, scene → model), so peers can run on the same inputs.

use metrograph::geom::io::ply::{read_ply, write_ply};
use metrograph::geom::kdtree::KdTree;
use metrograph::geom::mesh::generate::SplitMix;
use metrograph::geom::morton_order::morton_order;
use metrograph::geom::point_cloud::PointCloud;
use metrograph::geom::registration::rigid::Rigid;
use metrograph::geom::registration::{register, Options};
use metrograph::geom::sample_visible_points::{sample_visible_points, view_direction};
use metrograph::geom::vec3::{norm, normalize, sub, V3};
use rayon::prelude::*;

fn random_motion(seed: u64) -> Rigid {
    let mut rng = SplitMix(seed);
    let axis = normalize([rng.symmetric(), rng.symmetric(), rng.symmetric()]);
    let mut t = Rigid::rotation(axis, std::f64::consts::PI * (0.5 * rng.symmetric() + 0.5));
    t.t = [300.0 * rng.symmetric(), 300.0 * rng.symmetric(), 300.0 * rng.symmetric()];
    t
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let nums: Vec<usize> = args.iter().filter_map(|a| a.parse().ok()).collect();
    let n = nums.first().copied().unwrap_or(100_000);
    let runs = nums.get(1).copied().unwrap_or(3).max(1);
    let write = args.iter().position(|a| a == "--write").and_then(|i| args.get(i + 1)).map(std::path::PathBuf::from);
    let options = match args.iter().any(|a| a == "--imls") {
        true => Options { fine: metrograph::geom::registration::icp::Fine::Imls { width: 0.6 }, ..Options::default() },
        false => Options::default(),
    };
    let options = Options { symmetric: args.iter().any(|a| a == "--symmetric"), ..options };

    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/cad/pump_cover_20k.ply");
    let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (pos, faces) = read_ply(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;

    let (to_scene, to_model) = (random_motion(11), random_motion(23));
    let scene_part = sample_visible_points(&pos, &faces, view_direction(0.0, 58.0), n, 0.01, 1);
    let model_part = sample_visible_points(&pos, &faces, view_direction(120.0, 55.0), n, 0.01, 2);
    let scene: Vec<V3> = scene_part.iter().map(|p| to_scene.apply(*p)).collect();
    let model: Vec<V3> = model_part.iter().map(|p| to_model.apply(*p)).collect();
    let truth = to_model.after(&to_scene.inverse());
    if let Some(dir) = &write {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        for (name, pts) in [("scene.ply", &scene), ("model.ply", &model)] {
            let mut f = std::io::BufWriter::new(std::fs::File::create(dir.join(name)).map_err(|e| e.to_string())?);
            write_ply(&mut f, pts, &[], &[]).map_err(|e| e.to_string())?;
        }
        let m = truth.matrix();
        let text: String = std::iter::once("# scene -> model, row-major\n".to_string()).chain(m.iter().map(|r| format!("{:.17} {:.17} {:.17} {:.17}\n", r[0], r[1], r[2], r[3]))).collect();
        std::fs::write(dir.join("T_true.txt"), text).map_err(|e| e.to_string())?;
    }
    let scene_cloud = PointCloud::new(scene.clone()).map_err(|e| e.to_string())?;
    let model_cloud = PointCloud::new(model.clone()).map_err(|e| e.to_string())?;
    let centroid = scene.iter().fold([0.0; 3], |a, p| [a[0] + p[0], a[1] + p[1], a[2] + p[2]]).map(|c| c / n as f64);

    println!("{n} + {n} points, {runs} runs; times in seconds (wall)\n");
    println!("| run | baseline (tree + one exact nearest pass) | registration | ratio | rotation error (°) | translation error at the scene centroid (mm) | ambiguity |");
    println!("|---|---|---|---|---|---|---|");
    let (mut base, mut reg) = (Vec::new(), Vec::new());
    for run in 0..runs {
        let t0 = std::time::Instant::now();
        let tree = KdTree::build(&model);
        // In Morton order, as the registration queries (input order: 4.0 s
        // against 2.8 s at a million points, one run).
        let order = morton_order(&scene);
        let sum: f64 = order.par_iter().map(|&i| tree.nearest(&truth.apply(scene[i as usize])).1).sum();
        let b = t0.elapsed().as_secs_f64();
        std::hint::black_box(sum);
        let t0 = std::time::Instant::now();
        let r = register(&scene_cloud, &model_cloud, &options).map_err(|e| e.to_string())?;
        let s = t0.elapsed().as_secs_f64();
        let err = r.transform.after(&truth.inverse());
        let off = sub(r.transform.apply(centroid), truth.apply(centroid));
        println!("| {} | {b:.3} | {s:.3} | {:.1} | {:.4} | {:.4} | {} |", run + 1, s / b, err.angle_deg(), norm(off), r.ambiguity.as_deref().unwrap_or("—"));
        base.push(b);
        reg.push(s);
    }
    let (mb, mr) = (median(base), median(reg));
    println!("\nmedian: baseline {mb:.3} s, registration {mr:.3} s, ratio {:.1}", mr / mb);
    Ok(())
}
