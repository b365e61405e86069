//! The one error type of the library. A failed optimisation or a fall in a simulation is not an
//! error: it is an outcome on the result ([`crate::predict::Status`],
//! [`crate::simulate::Outcome`]), and the result is still returned and written.

use std::path::PathBuf;
use thiserror::Error;

/// Everything that stops a prediction, a simulation or the reading and writing of results
/// before there is a result: bad options, a guess or trajectory that does not fit the model,
/// a model the prediction cannot use, a file that cannot be read or written.
#[derive(Debug, Error)]
pub enum Error {
    /// An option out of range.
    #[error("invalid option {field} = {value}: {reason}")]
    InvalidOption {
        /// Option name.
        field: String,
        /// Given value.
        value: String,
        /// Why.
        reason: String,
    },
    /// A guess that does not fit the model.
    #[error("invalid initial guess: {0}")]
    InvalidGuess(String),
    /// A trajectory (a simulation's reference) that does not fit the model.
    #[error("invalid reference trajectory: {0}")]
    InvalidTrajectory(String),
    /// A model the prediction cannot use (e.g. a skeleton without root translations).
    #[error("model: {0}")]
    Model(String),
    /// The model could not be built.
    #[error(transparent)]
    ModelBuild(#[from] gait::model::ModelError),
    /// The transcription or the integrator rejected the problem.
    #[error(transparent)]
    Collocation(#[from] collocation::CollocationError),
    /// A file or directory that cannot be read or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// What was being done: `read`, `write`, `create directory`.
        action: &'static str,
        /// The file or directory.
        path: PathBuf,
        /// The system's reason.
        source: std::io::Error,
    },
    /// Malformed data in a file: names the file, the row (1-based, data rows) and the column.
    #[error("{}{}{}: {reason}", path.display(),
        row.map(|r| format!(" row {r}")).unwrap_or_default(),
        column.as_ref().map(|c| format!(" column '{c}'")).unwrap_or_default())]
    Data {
        /// The file.
        path: PathBuf,
        /// Data row, 1-based.
        row: Option<usize>,
        /// Column name.
        column: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// An experiment file that does not parse: the file, the line (1-based) and the key.
    #[error("{}{}{}: {reason}", path.display(),
        line.map(|l| format!(" line {l}")).unwrap_or_default(),
        key.as_ref().map(|k| format!(", key '{k}'")).unwrap_or_default())]
    Config {
        /// The file.
        path: PathBuf,
        /// Line, 1-based.
        line: Option<usize>,
        /// The key on that line.
        key: Option<String>,
        /// What is wrong.
        reason: String,
    },
    /// A summary that could not be serialised.
    #[error("serialising {what}: {source}")]
    Json {
        /// What was being serialised.
        what: &'static str,
        /// serde_json's reason.
        source: serde_json::Error,
    },
}

impl Error {
    /// An [`Error::InvalidOption`].
    pub fn invalid(field: &str, value: impl ToString, reason: &str) -> Self {
        Self::InvalidOption {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// An [`Error::Io`] of `action` (`read`, `write`, `create directory`) on `path`.
    pub fn io(
        action: &'static str,
        path: impl Into<PathBuf>,
    ) -> impl FnOnce(std::io::Error) -> Self {
        let path = path.into();
        move |source| Self::Io {
            action,
            path,
            source,
        }
    }

    /// An [`Error::Data`].
    pub fn data(
        path: impl Into<PathBuf>,
        row: Option<usize>,
        column: Option<&str>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Data {
            path: path.into(),
            row,
            column: column.map(str::to_string),
            reason: reason.into(),
        }
    }
}
