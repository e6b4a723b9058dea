//! Segmentation time against vertex count: a mesh, optionally split by
//! midpoint subdivision (each triangle into four, ~4× the vertices; new
//! vertices on curved faces lie on the chords, which only matters for
//! accuracy, not for time). Prints the median of 3 runs of the default
//! pipeline (with the fit veto) and of the thesis' D_ij-only merging, from
//! curvatures to merged regions, and the curvature time as the baseline.
//!
//! cargo run --release --example segmentation_scaling -- MESH.ply [SUBDIVISIONS]

use metrograph::geom::curvature::{estimate, Method};
use metrograph::geom::io::ply::read_ply;
use metrograph::geom::mesh::{build_mesh, BuildOptions};
use metrograph::geom::recognition::{default_tolerance, merge_test};
use metrograph::geom::segmentation::{segment, segment_with, Params, Stop};
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let (mut p, mut f) = read_ply(&std::fs::read(&args[1]).unwrap()).unwrap();
    let levels: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(0);
    for _ in 0..levels {
        let mut mid: std::collections::HashMap<(u64, u64), u64> = Default::default();
        let mut nf = Vec::with_capacity(4 * f.len());
        for t in &f {
            let mut m = [0u64; 3];
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let key = (a.min(b), a.max(b));
                m[k] = *mid.entry(key).or_insert_with(|| {
                    let (pa, pb) = (p[a as usize], p[b as usize]);
                    p.push([(pa[0] + pb[0]) / 2.0, (pa[1] + pb[1]) / 2.0, (pa[2] + pb[2]) / 2.0]);
                    (p.len() - 1) as u64
                });
            }
            nf.push([t[0], m[0], m[2]]);
            nf.push([t[1], m[1], m[0]]);
            nf.push([t[2], m[2], m[1]]);
            nf.push([m[0], m[1], m[2]]);
        }
        f = nf;
    }
    let (mesh, _) = build_mesh(p, f, BuildOptions::default()).unwrap();
    let (mut tc, mut tg, mut tt) = (Vec::new(), Vec::new(), Vec::new());
    let (mut rg, mut rt) = (0, 0);
    for _ in 0..3 {
        let t0 = Instant::now();
        let c = estimate(&mesh, Method::ImplicitQuadric);
        tc.push(t0.elapsed().as_secs_f64());
        let test = merge_test(&mesh, &c, default_tolerance(&mesh, &c));
        let t1 = Instant::now();
        let s = segment_with(&mesh, &c, &Params { stop: Stop::Threshold(0.0), ..Params::default() }, Some(&test)).unwrap();
        tg.push(t1.elapsed().as_secs_f64());
        rg = s.regions.len();
        let t2 = Instant::now();
        let s = segment(&mesh, &c, &Params::default()).unwrap();
        tt.push(t2.elapsed().as_secs_f64());
        rt = s.regions.len();
    }
    println!("{} vertices: curvature {:.3} s; segmentation with the fit veto {:.3} s ({} regions), D_ij only {:.3} s ({} regions)", mesh.n_vertices(), median(tc), median(tg), rg, median(tt), rt);
}
