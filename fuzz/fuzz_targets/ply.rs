//! Any bytes: the ply reader and the mesh builder answer Ok or Err, never panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use metrograph::geom::mesh::{build_mesh, BuildOptions};

fuzz_target!(|data: &[u8]| {
    if let Ok((p, f)) = metrograph::geom::io::ply::read_ply(data) {
        let _ = build_mesh(p, f, BuildOptions { weld_relative: Some(1e-7) });
    }
});
