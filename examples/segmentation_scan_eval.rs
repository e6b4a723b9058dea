//! Segments a simulated laser scan (../shared/data/multisensor_sim/), once
//! triangulated along its estimated view direction, and scores it against
//! the per-point `face_id` (read here only, for evaluation; a triangle's
//! true face is the one most of its three points carry).
//!
//! cargo run --release --example segmentation_scan_eval -- SCAN.ply FACES.json

use metrograph::geom::curvature::{estimate, Method};
use metrograph::geom::io::ply::read_ply;
use metrograph::geom::mesh::{build_mesh, BuildOptions};
use metrograph::geom::recognition::{default_tolerance, merge_test, recognise};
use metrograph::geom::segmentation::{segment_with, Params, Stop};
use metrograph::geom::triangulate_scan::triangulate_scan;

#[path = "common/segmentation_score.rs"]
mod segmentation_score;
use segmentation_score::Score;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).unwrap();
    let (p, _) = read_ply(&bytes).unwrap();
    let h = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    // Records: 3 doubles, int face_id, float range_noise.
    let ids: Vec<i32> = (0..p.len()).map(|i| i32::from_le_bytes(bytes[h + 32 * i + 24..h + 32 * i + 28].try_into().unwrap())).collect();
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(&args[2]).unwrap()).unwrap();
    let t0 = std::time::Instant::now();
    let scan = triangulate_scan(&p, 4.0).unwrap();
    let t1 = std::time::Instant::now();
    let faces: Vec<[u64; 3]> = scan.faces.iter().map(|f| f.map(|i| i as u64)).collect();
    let (mesh, repairs) = build_mesh(p.clone(), faces, BuildOptions::default()).unwrap();
    eprintln!("triangulation {:.3} s: view {:?}, spacing {:.3}, overlaps {}, dropped {}, {} triangles; repairs {repairs:?}", (t1 - t0).as_secs_f64(), scan.view, scan.spacing, scan.overlaps, scan.dropped, mesh.n_faces());
    let c = estimate(&mesh, Method::ImplicitQuadric);
    let tol = default_tolerance(&mesh, &c);
    eprintln!("tolerance {tol:.4}, noise sigma {:.4}", metrograph::geom::recognition::noise_sigma(&mesh, &c));
    let test = merge_test(&mesh, &c, tol);
    let t2 = std::time::Instant::now();
    let mut s = segment_with(&mesh, &c, &Params { stop: Stop::Threshold(0.0), ..Params::default() }, Some(&test)).unwrap();
    drop(test);
    let mut fits = recognise(&mesh, &c, &s, tol);
    metrograph::geom::recognition::refine_boundaries(&mesh, &c, &mut s, &mut fits, tol, 5);
    eprintln!("segmentation + fits {:.3} s", t2.elapsed().as_secs_f64());
    // The builder may split non-manifold vertices and drop isolated ones:
    // find each mesh vertex's input point by its coordinates.
    let pos = mesh.positions();
    let by_bits: std::collections::HashMap<[u64; 3], usize> = p.iter().enumerate().map(|(i, q)| (q.map(f64::to_bits), i)).collect();
    let vid: Vec<i32> = pos.iter().map(|q| ids[by_bits[&q.map(f64::to_bits)]]).collect();
    let tri_truth = |t: &[u32; 3]| {
        let v = t.map(|i| vid[i as usize]);
        if v[1] == v[2] {
            v[1]
        } else {
            v[0]
        }
    };
    let score = Score::of(&mesh, &s.face_region, |t| tri_truth(&mesh.faces()[t]));
    let majority = &score.majority;
    let mut typed = 0.0;
    for (r, rf) in s.regions.iter().zip(&fits) {
        let m = majority[&r.id];
        let want = truth["faces"][m.0 as usize]["type"].as_str().unwrap();
        if rf.primitive_name() == want {
            typed += r.area;
        } else if std::env::var("SHOW").is_ok() && r.area > 0.01 * s.regions[0].area {
            eprintln!("  region {} area {:.1} type {:?}: {} (true {want}, face {}) {:?}", r.id, r.area, r.surface_type, rf.primitive_name(), m.0, rf.note);
        }
    }
    println!("{}: {} points, {} regions, faces found {}, area correct {:.2} %, type correct {:.2} %", args[1], mesh.n_vertices(), s.regions.len(), score.faces_found(), 100.0 * score.area_correct(), 100.0 * typed / score.total);
}
