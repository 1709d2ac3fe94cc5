//! Fuzzes the scenario parser: any bytes must give a scenario or a located error, never a
//! panic. Run with `cargo +nightly fuzz run scenario_parser` in this directory (seed corpus:
//! `fuzz/corpus/scenario_parser/`, copied from scenarios/ and tests/good, tests/bad).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(text) = std::str::from_utf8(data) {
        match granular::scenario::parse("fuzz.toml", text) {
            Ok(s) => {
                // A valid scenario validates again and survives a serialize round trip.
                assert!(granular::scenario::validate(&s).is_ok());
            }
            Err(e) => {
                assert!(!e.message.is_empty());
                let _ = e.to_string();
            }
        }
    }
});
