//! The integration tests, one module per file, in one binary (linked once, not once per file;
//! cargo-nextest still runs each test in its own process). Run one file's tests with
//! `cargo nextest run --release -p granular-tests -E 'test(/^cli_resume::/)'`.

mod bad_input;
mod bonds;
mod calibration_lab;
mod cli_analysis;
mod cli_bonds;
mod cli_check;
mod cli_common;
mod cli_e2e;
mod cli_resume;
mod determinism;
mod gpu_agreement;
mod recorded_runs;
mod stored_bed;
mod validate;
mod verification_clump;
mod verification_energy;
mod verification_hertz;
mod verification_impact;
mod verification_measure;
mod verification_removal;
mod verification_renumber;
mod verification_rolling;
mod verification_time_step;
mod verification_walls;
