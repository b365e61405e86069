//! Error type of the crate.

/// Errors for bad input. Non-convergence is never an error: it is a [`crate::SolveStatus`] on the
/// returned solution.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum CollocationError {
    /// A vector has the wrong length.
    #[error("{field}: expected length {expected}, got {got}")]
    DimensionMismatch {
        /// Name of the offending field.
        field: String,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A value is NaN or infinite where a finite number is required.
    #[error("{field}[{index}] is not finite: {value}")]
    NonFinite {
        /// Name of the offending field.
        field: String,
        /// Index inside the field.
        index: usize,
        /// The value.
        value: f64,
    },
    /// A lower bound exceeds its upper bound (or a bound is NaN).
    #[error("{field}[{index}]: lower bound {lower} > upper bound {upper}")]
    InvalidBounds {
        /// Name of the offending field.
        field: String,
        /// Index inside the field.
        index: usize,
        /// Lower bound.
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
    /// A setting is out of its valid range.
    #[error("setting {field} = {value} is invalid: {reason}")]
    InvalidSetting {
        /// Name of the setting.
        field: String,
        /// Its value.
        value: f64,
        /// Why it is invalid.
        reason: String,
    },
    /// A structurally invalid problem (e.g. an out-of-range sparsity index).
    #[error("invalid problem structure in {field}: {reason}")]
    InvalidStructure {
        /// Name of the offending field.
        field: String,
        /// Description.
        reason: String,
    },
}

pub(crate) fn check_len(field: &str, expected: usize, got: usize) -> Result<(), CollocationError> {
    if expected != got {
        return Err(CollocationError::DimensionMismatch {
            field: field.to_string(),
            expected,
            got,
        });
    }
    Ok(())
}

pub(crate) fn check_finite(field: &str, v: &[f64]) -> Result<(), CollocationError> {
    for (index, &value) in v.iter().enumerate() {
        if !value.is_finite() {
            return Err(CollocationError::NonFinite {
                field: field.to_string(),
                index,
                value,
            });
        }
    }
    Ok(())
}
