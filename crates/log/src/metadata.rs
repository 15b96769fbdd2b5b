//! The metadata record of a run log: what ran, which version and revision,
//! the command line, when and on how many threads.

use std::collections::BTreeMap;
use std::time::{SystemTime, UNIX_EPOCH};

use serde_json::Value;

use super::channels::{
    METADATA_COMMAND_LINE_KEY, METADATA_CONFIG_KEY, METADATA_REVISION_KEY, METADATA_START_TIME_KEY,
    METADATA_THREADS_KEY, METADATA_VERSION_KEY, PROGRAM_REVISION,
};

/// The entries of the metadata record [`METADATA_NAME`](super::channels::METADATA_NAME) of a log created now
/// by this process.
pub(crate) fn run_metadata(config_json: &Value, program_version: &str) -> BTreeMap<String, String> {
    let command_line: Vec<String> = std::env::args_os()
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    BTreeMap::from([
        (METADATA_CONFIG_KEY.to_string(), config_json.to_string()),
        (
            METADATA_VERSION_KEY.to_string(),
            program_version.to_string(),
        ),
        (
            METADATA_REVISION_KEY.to_string(),
            PROGRAM_REVISION.to_string(),
        ),
        (
            METADATA_COMMAND_LINE_KEY.to_string(),
            Value::from(command_line).to_string(),
        ),
        (
            METADATA_START_TIME_KEY.to_string(),
            utc_rfc3339(SystemTime::now()),
        ),
        (
            METADATA_THREADS_KEY.to_string(),
            rayon::current_num_threads().to_string(),
        ),
    ])
}

/// `time` in UTC as RFC 3339 with whole seconds, e.g.
/// `2026-05-01T12:34:56Z` (times before 1970 give the epoch).
///
/// Written by hand (Howard Hinnant's `civil_from_days`) rather than with a
/// date crate: this is the only date the program formats.
pub fn utc_rfc3339(time: SystemTime) -> String {
    let secs = time.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let days = secs / 86_400;
    let rem = secs % 86_400;
    let (year, month, day) = civil_from_days(days);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The proleptic Gregorian (year, month, day) of `days` after 1970-01-01
/// (<https://howardhinnant.github.io/date_algorithms.html#civil_from_days>,
/// for days ≥ 0).
fn civil_from_days(days: u64) -> (u64, u64, u64) {
    let z = days + 719_468;
    let era = z / 146_097;
    let doe = z - era * 146_097; // [0, 146096]
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365; // [0, 399]
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100); // [0, 365]
    let mp = (5 * doy + 2) / 153; // [0, 11], March-based
    let day = doy - (153 * mp + 2) / 5 + 1; // [1, 31]
    let month = if mp < 10 { mp + 3 } else { mp - 9 }; // [1, 12]
    let year = yoe + era * 400 + u64::from(month <= 2);
    (year, month, day)
}

#[cfg(test)]
mod tests {
    use std::time::Duration;

    use super::*;

    #[test]
    fn utc_rfc3339_formats_known_instants() {
        let at = |s: u64| utc_rfc3339(UNIX_EPOCH + Duration::from_secs(s));
        assert_eq!(at(0), "1970-01-01T00:00:00Z");
        assert_eq!(at(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(at(951_868_799), "2000-02-29T23:59:59Z");
        assert_eq!(at(1_709_210_096), "2024-02-29T12:34:56Z");
        assert_eq!(at(4_102_444_800), "2100-01-01T00:00:00Z");
        assert_eq!(at(4_107_542_399), "2100-02-28T23:59:59Z");
        assert_eq!(at(4_107_542_400), "2100-03-01T00:00:00Z");
        assert_eq!(
            utc_rfc3339(UNIX_EPOCH - Duration::from_secs(5)),
            "1970-01-01T00:00:00Z"
        );
    }
}
