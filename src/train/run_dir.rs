//! Run directories: `runs/<config>-<UTC timestamp>/`, and finding the newest one.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// `YYYYMMDD-HHMMSS` in UTC for `t`.
pub fn utc_timestamp(t: SystemTime) -> String {
    let secs = t.duration_since(UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0);
    let (days, rem) = (secs / 86_400, secs % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}{m:02}{d:02}-{:02}{:02}{:02}", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// Gregorian date of day `z` since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    (yoe + era * 400 + (m <= 2) as i64, m, d)
}

/// `<root>/<name>-<timestamp>`, with `-2`, `-3`, ... appended if that exists.
pub fn default_run_dir(root: &Path, name: &str) -> PathBuf {
    let base = format!("{name}-{}", utc_timestamp(SystemTime::now()));
    let mut dir = root.join(&base);
    let mut i = 2;
    while dir.exists() {
        dir = root.join(format!("{base}-{i}"));
        i += 1;
    }
    dir
}

/// The run directory under `root` with the newest `checkpoints/latest` (or
/// `previous`), by modification time; `None` when there is none.
pub fn newest_run(root: &Path) -> Option<PathBuf> {
    let entries = std::fs::read_dir(root).ok()?;
    let mut best: Option<(SystemTime, PathBuf)> = None;
    for e in entries.flatten() {
        let run = e.path();
        let Ok(ckpt) = super::checkpoint::find_checkpoint(&run) else { continue };
        let Ok(time) = std::fs::metadata(ckpt.join("loop.json")).and_then(|m| m.modified()) else { continue };
        if best.as_ref().is_none_or(|(t, p)| time > *t || (time == *t && run > *p)) {
            best = Some((time, run));
        }
    }
    best.map(|(_, p)| p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::Duration;

    #[test]
    fn timestamps_are_utc_calendar_dates() {
        assert_eq!(utc_timestamp(UNIX_EPOCH), "19700101-000000");
        // 2000-02-29 12:34:56 UTC = 951827696
        assert_eq!(utc_timestamp(UNIX_EPOCH + Duration::from_secs(951_827_696)), "20000229-123456");
        assert_eq!(utc_timestamp(UNIX_EPOCH + Duration::from_secs(1_798_761_600)), "20270101-000000");
    }
}
