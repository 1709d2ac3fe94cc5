//! The library side of the `granular` tool: the scenario-file schema, its validation and the
//! located error messages (shared by the binary, the tests and the fuzz target), and the
//! commands the binary dispatches to (one module each). The binary is `main.rs`: argument
//! parsing and the exit codes.

pub mod analyse;
pub mod bench;
pub mod build;
pub mod compare;
pub mod inspect;
pub mod output;
pub mod plot;
pub mod run_lock;
pub mod runner;
pub mod scenario;
pub mod soil;
pub mod stepper;

/// An error of a command: bad input (exit 2) or a failure while running (exit 1).
#[derive(Debug)]
pub enum CliError {
    /// The user's input is invalid.
    Input(String),
    /// Something failed while running.
    Run(String),
}

impl From<granular_core::error::GranularError> for CliError {
    fn from(e: granular_core::error::GranularError) -> Self {
        use granular_core::error::GranularError as G;
        match e {
            G::InvalidParameter { .. } | G::Unknown { .. } => CliError::Input(e.to_string()),
            _ => CliError::Run(e.to_string()),
        }
    }
}
