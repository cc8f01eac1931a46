//! The archive of runs: every `sim` and `real` run gets its own folder under `runs/` (UTC date,
//! time and world in the name), as the seed archived every run.

use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// The folder under which runs are archived, relative to the working directory.
pub const RUNS_DIR: &str = "runs";

/// `runs/<YYYY-MM-DD>T<HH-MM-SS>Z-<world>` for a run starting now; a numeric suffix keeps it unique.
pub fn new_run_dir(world_name: &str) -> PathBuf {
    let secs = SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let stem = Path::new(world_name.split(':').next_back().unwrap_or(world_name))
        .file_stem()
        .map_or_else(|| "world".to_string(), |s| s.to_string_lossy().into_owned());
    let safe: String = stem.chars().map(|c| if c.is_ascii_alphanumeric() || c == '-' { c } else { '_' }).collect();
    let base = PathBuf::from(RUNS_DIR).join(format!("{}-{safe}", utc_stamp(secs)));
    let mut dir = base.clone();
    let mut n = 2;
    while dir.exists() {
        dir = PathBuf::from(format!("{}-{n}", base.display()));
        n += 1;
    }
    dir
}

/// `YYYY-MM-DDTHH-MM-SSZ` of a Unix time (colons are not portable in file names).
pub fn utc_stamp(unix_s: u64) -> String {
    let (days, rem) = (unix_s / 86_400, unix_s % 86_400);
    let (y, m, d) = civil_from_days(days as i64);
    format!("{y:04}-{m:02}-{d:02}T{:02}-{:02}-{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// The proleptic Gregorian date of a day count since 1970-01-01 (Howard Hinnant's algorithm).
fn civil_from_days(z: i64) -> (i64, u32, u32) {
    let z = z + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = (doy - (153 * mp + 2) / 5 + 1) as u32;
    let m = if mp < 10 { mp + 3 } else { mp - 9 } as u32;
    let y = yoe + era * 400 + i64::from(m <= 2);
    (y, m, d)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stamps_by_hand() {
        assert_eq!(utc_stamp(0), "1970-01-01T00-00-00Z");
        assert_eq!(utc_stamp(951_782_400), "2000-02-29T00-00-00Z");
        // 2026-12-14 01:03:20 UTC
        assert_eq!(utc_stamp(1_797_210_200), "2026-12-14T01-03-20Z");
    }
}
