//! The sweep layer's error type.

use hvrs_model::ModelError;

/// Why a sweep could not start, resume, merge or write.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SweepError {
    /// A sweep-spec field out of range or malformed.
    #[error("{field}: {message}")]
    Spec {
        /// Dotted field, e.g. `axis[2].count`.
        field: String,
        /// What is wrong, with the value and the allowed range.
        message: String,
    },
    /// The baseline or reference configuration is invalid.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// An output file cannot be read, written or resumed.
    #[error("{0}")]
    Output(String),
    /// The sweep was interrupted (Ctrl-C); finished rows are on disk.
    #[error("interrupted after {done} of {total} configurations; rerun with --resume to finish")]
    Interrupted {
        /// Rows on disk.
        done: u64,
        /// Rows in the sweep (or shard).
        total: u64,
    },
}

impl SweepError {
    /// Shorthand for a spec error.
    pub fn spec(field: impl Into<String>, message: impl Into<String>) -> Self {
        SweepError::Spec {
            field: field.into(),
            message: message.into(),
        }
    }
}
