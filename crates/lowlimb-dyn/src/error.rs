use thiserror::Error;

/// Invalid skeleton data or input. Each variant names the field and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SkeletonError {
    /// A field that must be finite is NaN or infinite.
    #[error("{field} must be finite, got {value}")]
    NotFinite {
        /// Field, e.g. `thigh.mass_kg`.
        field: String,
        /// The value given.
        value: f64,
    },
    /// A field that must be strictly positive is not.
    #[error("{field} must be > 0, got {value}")]
    NotPositive {
        /// Field.
        field: String,
        /// The value given.
        value: f64,
    },
    /// A field that must be non-negative is negative.
    #[error("{field} must be >= 0, got {value}")]
    Negative {
        /// Field.
        field: String,
        /// The value given.
        value: f64,
    },
    /// A range whose lower end is not below its upper end.
    #[error("{field}: lower limit {lower} must be below upper limit {upper}")]
    BadRange {
        /// Field.
        field: String,
        /// Lower end.
        lower: f64,
        /// Upper end.
        upper: f64,
    },
    /// A vector argument of the wrong length.
    #[error("{field} must have length {expected}, got {got}")]
    Dimension {
        /// Argument name.
        field: &'static str,
        /// Expected length.
        expected: usize,
        /// Actual length.
        got: usize,
    },
    /// A coordinate order that is not a permutation of `0..n`.
    #[error("coordinate order {order:?} is not a permutation of 0..{n}")]
    NotPermutation {
        /// The order given.
        order: Vec<usize>,
        /// The number of coordinates.
        n: usize,
    },
    /// A fraction outside the open interval (0, 1).
    #[error("{field} must lie in {range}, got {value}")]
    OutOfRange {
        /// Field.
        field: String,
        /// The value given.
        value: f64,
        /// The allowed range, e.g. `(0, 1)`.
        range: &'static str,
    },
    /// The mass matrix could not be factorised (non-finite state).
    #[error("mass matrix is not positive definite at this state (non-finite input?)")]
    Singular,
}

pub(crate) fn positive(field: &str, value: f64) -> Result<(), SkeletonError> {
    finite(field, value)?;
    if value <= 0.0 {
        return Err(SkeletonError::NotPositive {
            field: field.to_string(),
            value,
        });
    }
    Ok(())
}

pub(crate) fn non_negative(field: &str, value: f64) -> Result<(), SkeletonError> {
    finite(field, value)?;
    if value < 0.0 {
        return Err(SkeletonError::Negative {
            field: field.to_string(),
            value,
        });
    }
    Ok(())
}

pub(crate) fn finite(field: &str, value: f64) -> Result<(), SkeletonError> {
    if !value.is_finite() {
        return Err(SkeletonError::NotFinite {
            field: field.to_string(),
            value,
        });
    }
    Ok(())
}
