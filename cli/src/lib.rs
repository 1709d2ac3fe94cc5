//! The library side of the `granular` tool: the scenario-file schema, its validation and the
//! located error messages (shared by the binary, the tests and the fuzz target), and the
//! commands the binary dispatches to (one module each). The binary is `main.rs`: argument
//! parsing and the exit codes.

pub mod analyse;
pub mod bench;
pub mod calibrate;
pub mod compare;
pub mod h5;
pub mod inspect;
pub mod output;
pub mod plot;
pub mod run_lock;
pub mod runner;
pub mod soil;
pub mod validate;

/// An error of a command: bad input (exit 2) or a failure while running (exit 1); the
/// library's error.
pub use granular::Error as CliError;
pub use granular::{build, scenario, stepper};
