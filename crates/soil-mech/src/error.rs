//! Error type of every soil-mech entry point.

/// Bad input or a configuration without a solution. Never NaN: every public function
/// returns one of these instead.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SoilError {
    /// A parameter outside its admissible range.
    #[error("{name} = {value}{unit} is out of range: expected {expected}")]
    OutOfRange {
        /// Parameter name as in the CLI (`phi`, `delta`, `alpha`, `depth`, ...).
        name: &'static str,
        /// The offending value, in the unit given by `unit`.
        value: f64,
        /// Unit suffix with a leading space (" deg", " m", " Pa"), or empty.
        unit: &'static str,
        /// The expectation, e.g. `0 < phi < 90`.
        expected: String,
    },
    /// The model has no (finite, admissible) solution for this configuration.
    #[error("no solution: {0}")]
    NoSolution(String),
    /// The configuration is valid physics but this method does not handle it.
    #[error("not supported: {0}")]
    Unsupported(String),
}

impl SoilError {
    pub(crate) fn range(
        name: &'static str,
        value: f64,
        unit: &'static str,
        expected: impl Into<String>,
    ) -> Self {
        SoilError::OutOfRange {
            name,
            value,
            unit,
            expected: expected.into(),
        }
    }
}

/// Check that a computed value is finite; turn it into a `NoSolution` error otherwise.
pub(crate) fn finite(value: f64, what: &str) -> Result<f64, SoilError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(SoilError::NoSolution(format!("{what} is not finite")))
    }
}
