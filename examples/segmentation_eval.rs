//! Segments a CAD ground-truth mesh and scores it against its per-face
//! `face_id` (read here only, for evaluation): the share of area whose
//! region's majority B-rep face is its own face.
//!
//! cargo run --release --example segmentation_eval -- MESH.ply [NOISE_MM] [DELTA] [THRESHOLD]
//!
//! DELTA 0: no curvedness edges; THRESHOLD: D_ij stop (0 with the fit guard
//! merges every pair whose union fits). Environment: NO_GUARD=1 (merge on
//! D_ij alone), RATIO=r (curvedness ratio for joining, 0 = off), RINGS=k,
//! CREASE=0, FLOOD=0, ABSORB=1 (the thesis' own choices).

use metrograph::geom::curvature::{estimate_with, Method, Params as CurvParams};
use metrograph::geom::io::ply::read_ply;
use metrograph::geom::mesh::{build_mesh, BuildOptions};
use metrograph::geom::segmentation::{Params, Stop};

#[path = "common/segmentation_score.rs"]
mod segmentation_score;
use segmentation_score::Score;

fn face_ids(bytes: &[u8], n_vertices: usize, n_faces: usize) -> Vec<i32> {
    let h = bytes.windows(11).position(|w| w == b"end_header\n").unwrap() + 11;
    let mut pos = h + n_vertices * 28;
    let mut out = Vec::with_capacity(n_faces);
    for _ in 0..n_faces {
        pos += 1 + 12;
        out.push(i32::from_le_bytes(bytes[pos..pos + 4].try_into().unwrap()));
        pos += 4;
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).unwrap();
    let noise: f64 = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0.0);
    let mut params = Params::default();
    if let Some(d) = args.get(3) {
        let d: f64 = d.parse().unwrap();
        params.edge_delta = (d > 0.0).then_some(d);
    }
    // Thesis-only switches: CREASE=0 (no dihedral creases), FLOOD=0, ABSORB=1.
    if std::env::var("CREASE").is_ok_and(|v| v == "0") {
        params.crease_angle = None;
    }
    if std::env::var("FLOOD").is_ok_and(|v| v == "0") {
        params.flood_edges = false;
    }
    if std::env::var("ABSORB").is_ok_and(|v| v == "1") {
        params.absorb_edges = true;
    }
    if let Ok(r) = std::env::var("RATIO") {
        let r: f64 = r.parse().unwrap();
        params.curvedness_ratio = (r > 0.0).then_some(r);
    }
    if let Some(t) = args.get(4) {
        params.stop = Stop::Threshold(t.parse().unwrap());
    }
    let (mut p, f) = read_ply(&bytes).unwrap();
    let ids = face_ids(&bytes, p.len(), f.len());
    let mut rng = metrograph::geom::mesh::generate::SplitMix(7);
    for q in p.iter_mut() {
        for c in q.iter_mut() {
            // Sum of 12 uniforms: Gaussian enough for noise.
            let g: f64 = (0..12).map(|_| rng.symmetric() * 0.5 + 0.5).sum::<f64>() - 6.0;
            *c += noise * g;
        }
    }
    let (mesh, _) = build_mesh(p, f, BuildOptions::default()).unwrap();
    let t0 = std::time::Instant::now();
    let rings = std::env::var("RINGS").ok().map(|r| r.parse().unwrap()).unwrap_or(2);
    params.crease_rings = rings;
    let c = estimate_with(&mesh, Method::ImplicitQuadric, CurvParams { rings });
    let t1 = std::time::Instant::now();
    let tol = metrograph::geom::recognition::default_tolerance(&mesh, &c);
    let test = metrograph::geom::recognition::merge_test(&mesh, &c, tol);
    let mut s = metrograph::geom::segmentation::segment_with(&mesh, &c, &params, if std::env::var("NO_GUARD").is_ok() { None } else { Some(&test) }).unwrap();
    drop(test);
    let t3 = std::time::Instant::now();
    let mut fits0 = metrograph::geom::recognition::recognise(&mesh, &c, &s, tol);
    if std::env::var("NO_REFINE").is_err() {
        let moved = metrograph::geom::recognition::refine_boundaries(&mesh, &c, &mut s, &mut fits0, tol, 5);
        eprintln!("boundary refinement moved {moved} triangles");
    }
    eprintln!("fits and boundary refinement {:.3} s", t3.elapsed().as_secs_f64());
    let t2 = std::time::Instant::now();
    eprintln!("curvature {:.3} s, segmentation {:.3} s; {:?}", (t1 - t0).as_secs_f64(), (t2 - t1).as_secs_f64(), s.report);
    if let Ok(fid) = std::env::var("DUMP_FACE") {
        let fid: i32 = fid.parse().unwrap();
        let mut hist: std::collections::BTreeMap<(i32, i32), usize> = Default::default();
        for (t, tri) in mesh.faces().iter().enumerate() {
            if ids[t] == fid {
                for &v in tri {
                    *hist.entry((s.vertex_type_initial[v as usize], s.vertex_type[v as usize])).or_default() += 1;
                }
            }
        }
        eprintln!("face {fid}: (initial, refined) type counts {hist:?}");
    }
    let score = Score::of(&mesh, &s.face_region, |t| ids[t]);
    let (majority, total) = (&score.majority, score.total);
    println!("regions {}, faces found {}, area correct {:.2} %", s.regions.len(), score.faces_found(), 100.0 * score.area_correct());
    let fits = fits0;
    let faces_json = args[1].replace("_20k.ply", ".faces.json").replace("_200k.ply", ".faces.json").replace("_cadexport.ply", ".faces.json");
    let truth: serde_json::Value = serde_json::from_slice(&std::fs::read(&faces_json).unwrap()).unwrap();
    let ftype = |id: i32| truth["faces"][id as usize]["type"].as_str().unwrap().to_string();
    let mut type_ok = 0.0;
    for (r, rf) in s.regions.iter().zip(&fits) {
        let m = majority[&r.id];
        let name = rf.primitive_name();
        if name == ftype(m.0) {
            type_ok += r.area;
        }
        if let Some(f) = &rf.fit {
            let face = &truth["faces"][m.0 as usize];
            let rel = |a: f64, key: &str| face[key].as_f64().map(|b| (a - b) / b);
            let err = match &f.primitive {
                metrograph::geom::fit::Primitive::Cylinder { radius, .. } => rel(*radius, "radius"),
                metrograph::geom::fit::Primitive::Sphere { radius, .. } => rel(*radius, "radius"),
                _ => None,
            };
            if r.area > 50.0 {
                println!("    region {} {} (true {}) rms {:.2e} radius rel err {:?}", r.id, name, ftype(m.0), f.rms, err);
            }
        } else if r.area > 50.0 {
            println!("    region {} freeform (true {}): {:?}", r.id, ftype(m.0), rf.note);
        }
    }
    println!("primitive type right for {:.2} % of the area", 100.0 * type_ok / total);
}
