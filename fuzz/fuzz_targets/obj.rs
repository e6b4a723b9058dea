//! Any text: the obj reader and the mesh builder answer Ok or Err, never panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use metrograph::geom::mesh::{build_mesh, BuildOptions};

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        if let Ok((p, f)) = metrograph::geom::io::off_obj::read_obj(text) {
            let _ = build_mesh(p, f, BuildOptions::default());
        }
    }
});
