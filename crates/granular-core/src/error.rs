//! Errors the engine reports for bad user data; the engine never panics on user input.

use thiserror::Error;

/// An error of the engine.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GranularError {
    /// A parameter has an invalid value.
    #[error("{name} = {value} is invalid: expected {expected}")]
    InvalidParameter {
        /// The parameter (a path such as `materials[corn].density`).
        name: String,
        /// The offending value, printed.
        value: String,
        /// What was expected.
        expected: String,
    },
    /// A reference to something that does not exist.
    #[error("{what} '{name}' does not exist")]
    Unknown {
        /// What kind of thing (material, part, wall body).
        what: &'static str,
        /// Its name or index.
        name: String,
    },
    /// The simulation became numerically unstable (non-finite or exploding state).
    #[error("the simulation became unstable at step {step}: {reason}")]
    Unstable {
        /// The step at which it was detected.
        step: u64,
        /// Why.
        reason: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        message: String,
    },
}

impl GranularError {
    /// Convenience constructor for [`GranularError::InvalidParameter`].
    pub fn invalid(
        name: impl Into<String>,
        value: impl std::fmt::Display,
        expected: impl Into<String>,
    ) -> Self {
        GranularError::InvalidParameter {
            name: name.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }
}

/// Result alias.
pub type Result<T> = std::result::Result<T, GranularError>;

/// Checks that a value is finite and positive (> 0).
pub fn check_positive(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GranularError::invalid(name, value, "a finite number > 0"))
    }
}

/// Checks that a value is finite and non-negative (>= 0).
pub fn check_non_negative(name: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(GranularError::invalid(name, value, "a finite number >= 0"))
    }
}

/// Checks that a value is finite.
pub fn check_finite(name: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(GranularError::invalid(name, value, "a finite number"))
    }
}
