//! Small helpers with no better home: timestamps, phase timing.

use std::time::{SystemTime, UNIX_EPOCH};

/// The current UTC time as an `xsd:dateTime` lexical form, e.g. `2026-12-12T07:00:00Z`.
pub fn now_rfc3339() -> String {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    rfc3339_from_unix(secs as i64)
}

/// Formats seconds since the Unix epoch as UTC `YYYY-MM-DDThh:mm:ssZ`
/// (civil-from-days, H. Hinnant's algorithm).
pub fn rfc3339_from_unix(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let y = yoe + era * 400;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = if m <= 2 { y + 1 } else { y };
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// The profiling level asked for on stderr: `METROGRAPH_TIMING=1` phase
/// times, `2` also finer traces (each registration ICP run), `3` every ICP
/// iteration; 0 when unset or not a number.
pub fn timing_level() -> u8 {
    std::env::var("METROGRAPH_TIMING").ok().and_then(|v| v.parse().ok()).unwrap_or(0)
}

/// Phase timing on stderr when `METROGRAPH_TIMING` is 1 or more: how the
/// 1,000-feature planning benchmark was taken apart. Silent otherwise.
pub struct Timing {
    what: &'static str,
    on: bool,
    last: std::cell::Cell<std::time::Instant>,
}

impl Timing {
    pub fn new(what: &'static str) -> Self {
        Timing { what, on: timing_level() >= 1, last: std::cell::Cell::new(std::time::Instant::now()) }
    }
    pub fn mark(&self, phase: &str) {
        if self.on {
            let now = std::time::Instant::now();
            eprintln!("metrograph: {}: {phase}: {:.3} s", self.what, (now - self.last.get()).as_secs_f64());
            self.last.set(now);
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rfc3339_from_unix_known_dates() {
        assert_eq!(super::rfc3339_from_unix(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::rfc3339_from_unix(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::rfc3339_from_unix(1_797_066_000), "2026-12-12T09:00:00Z");
    }
}
