//! The library's error: bad input (a scenario, an argument: the CLI's exit 2) or a failure
//! while running (a file that cannot be written, an instability: exit 1).

use granular_core::error::GranularError;

/// An error of a scenario, a run or an analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// The user's input is invalid (the message names the key, the value and the expectation,
    /// located in the file where there is one).
    #[error("{0}")]
    Input(String),
    /// Something failed while running.
    #[error("{0}")]
    Run(String),
}

impl From<GranularError> for Error {
    fn from(e: GranularError) -> Self {
        match e {
            GranularError::InvalidParameter { .. } | GranularError::Unknown { .. } => {
                Error::Input(e.to_string())
            }
            _ => Error::Run(e.to_string()),
        }
    }
}
