//! The thesis' λ study (table 4-5) on the simulated pump cover: CFR's
//! iterations and errors against λ, from the true pose spoiled by a rotation
//! and a shift, in two situations:
//!
//! - `full`: the even-indexed points of view 1 onto its odd-indexed points
//!   (full overlap, different samples — the thesis' setting of one shape
//!   registered onto another scan of itself);
//! - `partial`: view 1 onto view 2 (57–76 % overlap).
//!
//! Run: `cargo run --release --example registration_lambda_study [DEG] [MM]`
//! (default 5° and 1 mm). Prints a Markdown table; errors are against
//! tests/data/multisensor/pump_cover/ground_truth.json, the translation at
//! the scene's centroid.

use metrograph::geom::io::ply::read_ply;
use metrograph::geom::point_cloud::PointCloud;
use metrograph::geom::registration::icp::Fine;
use metrograph::geom::registration::rigid::Rigid;
use metrograph::geom::registration::{register, Coarse, Options};

fn dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/multisensor/pump_cover")
}

fn points(file: &str) -> Result<Vec<[f64; 3]>, String> {
    let bytes = std::fs::read(dir().join(file)).map_err(|e| format!("{file}: {e}"))?;
    Ok(read_ply(&bytes).map_err(|e| format!("{file}: {e}"))?.0)
}

fn to_part(file: &str) -> Result<Rigid, String> {
    let text = std::fs::read(dir().join("ground_truth.json")).map_err(|e| e.to_string())?;
    let gt: serde_json::Value = serde_json::from_slice(&text).map_err(|e| e.to_string())?;
    let view = gt["views"].as_array().and_then(|v| v.iter().find(|v| v["file"] == file)).ok_or(format!("{file} not in ground truth"))?;
    let mut m = [[0.0; 4]; 4];
    for (i, row) in m.iter_mut().enumerate() {
        for (j, x) in row.iter_mut().enumerate() {
            *x = view["transform"]["matrix_4x4"][i][j].as_f64().ok_or("bad matrix")?;
        }
    }
    Ok(Rigid::from_matrix(&m))
}

fn centroid(p: &[[f64; 3]]) -> [f64; 3] {
    let n = p.len().max(1) as f64;
    p.iter().fold([0.0; 3], |a, q| [a[0] + q[0] / n, a[1] + q[1] / n, a[2] + q[2] / n])
}

fn main() -> Result<(), String> {
    let args: Vec<f64> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let (deg, mm) = (args.first().copied().unwrap_or(5.0), args.get(1).copied().unwrap_or(1.0));
    let v1 = points("scan_view1.ply")?;
    let v2 = points("scan_view2.ply")?;
    let even: Vec<[f64; 3]> = v1.iter().step_by(2).copied().collect();
    let odd: Vec<[f64; 3]> = v1.iter().skip(1).step_by(2).copied().collect();
    let cases = [("full (view 1 even → odd points)", even, odd, Rigid::IDENTITY), ("partial (view 1 → view 2)", v1, v2, to_part("scan_view2.ply")?.inverse().after(&to_part("scan_view1.ply")?))];
    println!("Start: true pose spoiled by {deg}° about [0.3, 0.5, 0.8] and a {mm} mm shift.\n");
    println!("| case | λ | iterations | rotation error (°) | translation error (mm) | e_al rmse (mm) | seconds |");
    println!("|---|---|---|---|---|---|---|");
    for (name, scene, model, truth) in &cases {
        let c = centroid(scene);
        let spin = Rigid::rotation([0.3, 0.5, 0.8], deg.to_radians());
        let mut start = spin.after(truth);
        let (a, b) = (truth.apply(c), start.apply(c));
        start.t = [start.t[0] + a[0] - b[0] + mm, start.t[1] + a[1] - b[1], start.t[2] + a[2] - b[2]];
        let moved = PointCloud::new(scene.iter().map(|p| start.apply(*p)).collect()).map_err(|e| e.to_string())?;
        let model = PointCloud::new(model.clone()).map_err(|e| e.to_string())?;
        for lambda in [1.0, 0.9, 0.8, 0.75, 0.65, 0.5, 0.35, 0.1, 0.05] {
            let o = Options { coarse: Coarse::None, fine: Fine::Cfr { lambda }, ..Options::default() };
            let t0 = std::time::Instant::now();
            let r = register(&moved, &model, &o).map_err(|e| format!("{name}, λ {lambda}: {e}"))?;
            let secs = t0.elapsed().as_secs_f64();
            let est = r.transform.after(&start);
            let d = est.after(&truth.inverse());
            let (p, q) = (est.apply(c), truth.apply(c));
            let te = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt();
            println!("| {name} | {lambda} | {} | {:.4} | {:.4} | {:.4} | {secs:.2} |", r.iterations, d.angle_deg(), te, r.rmse);
        }
    }
    Ok(())
}
