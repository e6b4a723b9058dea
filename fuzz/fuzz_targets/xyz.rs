//! Any text: the XYZ reader answers Ok or Err, never panics.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        let _ = metrograph::geom::io::xyz::read_xyz(text);
    }
});
