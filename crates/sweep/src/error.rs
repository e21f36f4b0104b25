//! The sweep layer's error type: what went wrong, the file or field it concerns, and whether it
//! is the user's input (exit code 2) or a bug.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hvrs_integrator::SimError;
use hvrs_model::ModelError;

/// Why a sweep could not start, resume, merge or write.
#[derive(Debug, Clone, thiserror::Error)]
pub enum SweepError {
    /// A sweep-spec field out of range or malformed.
    #[error("{field}{}{message}", if message.starts_with("= ") { " " } else { ": " })]
    Spec {
        /// Dotted field, e.g. `axis[2].count`.
        field: String,
        /// What is wrong, with the value and the allowed range.
        message: String,
    },
    /// The baseline or reference configuration is invalid, or the spec is not TOML.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// A file cannot be read or written.
    #[error("cannot {action} {}: {source}", path.display())]
    Io {
        /// "read", "write", "create", "lock", …
        action: &'static str,
        /// The file.
        path: PathBuf,
        /// What the system said.
        source: Arc<std::io::Error>,
    },
    /// A table file that is not what it must be (not a sweep output, another spec, damaged).
    #[error("{}: {message}", path.display())]
    Table {
        /// The file.
        path: PathBuf,
        /// What is wrong and the way out.
        message: String,
    },
    /// An output that another process is writing.
    #[error("another hvrs process (pid {pid}) is writing {}", path.display())]
    Locked {
        /// The output.
        path: PathBuf,
        /// The process holding it.
        pid: String,
    },
    /// The sweep was interrupted (Ctrl-C, SIGTERM); finished rows are on disk.
    #[error("interrupted after {done} of {total} configurations; rerun with --resume to finish")]
    Interrupted {
        /// Rows on disk.
        done: u64,
        /// Rows in the sweep (or shard).
        total: u64,
    },
    /// A broken invariant of the sweep engine: a bug, not a property of the input.
    #[error("internal error (please report): {0}")]
    Internal(String),
}

impl SweepError {
    /// Shorthand for a spec error.
    pub fn spec(field: impl Into<String>, message: impl Into<String>) -> Self {
        SweepError::Spec {
            field: field.into(),
            message: message.into(),
        }
    }

    /// Shorthand for an I/O error on a path.
    pub fn io(action: &'static str, path: &Path, e: std::io::Error) -> Self {
        SweepError::Io {
            action,
            path: path.to_path_buf(),
            source: Arc::new(e),
        }
    }

    /// Shorthand for a damaged or foreign table.
    pub fn table(path: &Path, message: impl Into<String>) -> Self {
        SweepError::Table {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }

    /// True when the error is a bug rather than something about the input or environment.
    pub fn is_internal(&self) -> bool {
        matches!(self, SweepError::Internal(_))
    }

    /// Lines that show where in a file the error is (a TOML excerpt), or empty.
    pub fn excerpt(&self) -> &str {
        match self {
            SweepError::Model(m) => m.excerpt(),
            _ => "",
        }
    }
}

impl From<SimError> for SweepError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Model(m) => SweepError::Model(m),
            SimError::Internal(m) => SweepError::Internal(m),
            other => SweepError::spec("reference", other.to_string()),
        }
    }
}
