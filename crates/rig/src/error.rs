//! Errors of the rig crate.

use granular_core::error::GranularError;

/// An error of a rig builder or analysis.
#[derive(Debug, thiserror::Error)]
pub enum RigError {
    /// A parameter outside its valid range.
    #[error("invalid {name} = {value}: expected {expected}")]
    Invalid {
        /// Parameter name.
        name: String,
        /// The value given.
        value: String,
        /// What is accepted.
        expected: String,
    },
    /// An error of the engine.
    #[error(transparent)]
    Core(#[from] GranularError),
}

impl RigError {
    /// An invalid-parameter error.
    pub fn invalid(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        RigError::Invalid {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Result alias of the rig crate.
pub type Result<T> = std::result::Result<T, RigError>;

/// Checks that a value is finite and > 0.
pub(crate) fn positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(RigError::invalid(name, v, "a finite value > 0"))
    }
}

/// Checks that a value is finite.
pub(crate) fn finite(name: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(RigError::invalid(name, v, "a finite value"))
    }
}
