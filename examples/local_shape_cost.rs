//! What the local shape (`point_cloud::point_shape`: 17 nearest points,
//! PCA normal, border test, height quadric) costs a point, over the
//! vertices of a PLY file, as the registration computes it (a `Prepared`
//! set, points in Morton order). Run it on one thread for a per-point cost:
//!
//! `RAYON_NUM_THREADS=1 cargo run --example local_shape_cost FILE.ply [REPS]`
//!
//! (e.g. the model written by `registration_scale 100000 1 --write DIR`).
//! Prints the median over REPS (default 5) passes, the number of border
//! points and a checksum of the normals and curvatures. `DUMP=FILE` also
//! writes every point's border flag, κ_max, κ_min and |normal| components,
//! to compare two builds point by point.
use metrograph::geom::io::ply::read_ply;
use metrograph::geom::point_cloud::PointCloud;
use metrograph::geom::registration::Prepared;

fn main() {
    let path = std::env::args().nth(1).expect("PLY");
    let reps: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(5);
    let (pts, _) = read_ply(&std::fs::read(&path).unwrap()).unwrap();
    let cloud = PointCloud::new(pts).unwrap();
    let mut times = Vec::new();
    let mut sig = 0.0;
    let mut nb = 0usize;
    for _ in 0..reps {
        let p = Prepared::new(&cloud, "model").unwrap();
        let t = std::time::Instant::now();
        let s = p.local_shape_strided(1);
        times.push(t.elapsed().as_secs_f64() / cloud.len() as f64 * 1e6);
        sig = s.normals.iter().map(|n| n[0].abs() + n[1].abs() + n[2].abs()).sum::<f64>() + s.kappa_max.iter().filter(|k| k.is_finite()).sum::<f64>();
        nb = s.boundary.iter().filter(|b| **b).count();
        if let Ok(out) = std::env::var("DUMP") {
            let txt: String = (0..s.len()).map(|i| format!("{} {:.6e} {:.6e} {:.9} {:.9} {:.9}\n", s.boundary[i] as u8, s.kappa_max[i], s.kappa_min[i], s.normals[i][0].abs(), s.normals[i][1].abs(), s.normals[i][2].abs())).collect();
            std::fs::write(out, txt).unwrap();
        }
    }
    times.sort_by(f64::total_cmp);
    println!("{} points: median {:.3} µs a point (min {:.3}, max {:.3}); borders {nb}; checksum {sig:.9e}", cloud.len(), times[reps / 2], times[0], times[reps - 1]);
}
