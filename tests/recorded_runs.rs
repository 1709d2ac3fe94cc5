//! No behaviour change: every fast shipped scenario, run through the `granular` binary, ends
//! in the state hash and the series recorded in `tests/recorded_runs.txt` (recorded on
//! 2026-12-20 before the scenario, build and run code moved from the CLI into the `granular`
//! library; issue 17). A hash that changes is a behaviour change: intended ones are recorded
//! again with `GRANULAR_RECORD=1` and said so in the commit.

use crate::cli_common::*;

/// The scenarios that run in a few seconds each.
const FAST: [&str; 9] = [
    "tests/good/all_features.toml",
    "tests/good/analysis_blade.toml",
    "tests/good/resume_bed.toml",
    "tests/good/tiny_blade.toml",
    "tests/good/tiny_bucket.toml",
    "tests/good/tiny_push.toml",
    "scenarios/settle_box.toml",
    "scenarios/verification/drop_restitution.toml",
    "scenarios/verification/incline_roll.toml",
];

const RECORD: &str = "tests/recorded_runs.txt";

/// `SCENARIO STATE_HASH SERIES_XXH3` of one run.
fn record_of(file: &str) -> String {
    let out = scratch(&format!("recorded-{}", file.replace('/', "-")));
    let o = run_scenario(file, &out.join("run"), &[]);
    assert_eq!(o.status.code(), Some(0), "{file}: {}", text(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run/summary.json")).unwrap())
            .unwrap();
    let series = std::fs::read(out.join("run/series.csv")).unwrap();
    format!(
        "{file} {} {:016x}",
        summary["state_hash"].as_str().unwrap(),
        xxhash_rust::xxh3::xxh3_64(&series)
    )
}

#[test]
fn shipped_scenarios_end_in_their_recorded_state_and_series() {
    let records: Vec<String> = FAST.iter().map(|f| record_of(f)).collect();
    let path = root().join(RECORD);
    if std::env::var_os("GRANULAR_RECORD").is_some() {
        std::fs::write(&path, records.join("\n") + "\n").unwrap();
        return;
    }
    let recorded = std::fs::read_to_string(&path).unwrap();
    let recorded: Vec<&str> = recorded.lines().collect();
    assert_eq!(recorded.len(), FAST.len(), "{RECORD} lists other scenarios");
    for (now, then) in records.iter().zip(recorded) {
        assert_eq!(now, then, "the run differs from the recorded one");
    }
}
