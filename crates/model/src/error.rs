//! The model layer's error type: every message names the field, the value and the allowed range.

use std::path::PathBuf;
use std::sync::Arc;

/// Why a configuration, a parameter override or a road file was refused.
#[derive(Debug, Clone, thiserror::Error)]
pub enum ModelError {
    /// A numeric field outside its physical range.
    #[error("{field} = {value} is out of range: must be {range}")]
    OutOfRange {
        /// Dotted field name, e.g. `vehicle.m_s`.
        field: String,
        /// The offending value as the user wrote it.
        value: String,
        /// The allowed range in words.
        range: String,
    },
    /// A value that is not of the field's kind (a word for a number, an unknown choice).
    #[error("{field} = '{value}': expected {expected}")]
    Value {
        /// Dotted field name.
        field: String,
        /// The text given.
        value: String,
        /// What the field takes.
        expected: String,
    },
    /// A field the configuration needs but does not have.
    #[error("{field} is missing: {hint}")]
    Missing {
        /// Dotted field name.
        field: String,
        /// What to give instead.
        hint: String,
    },
    /// Two settings that exclude each other, or a field that does not apply.
    #[error("{field}: {message}")]
    Conflict {
        /// Dotted field name.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A value given for a part the configuration does not have (see [`crate::uses`]).
    #[error("{field} = {value} is not used: {why}; leave it out")]
    Unused {
        /// Dotted field name.
        field: String,
        /// The value given.
        value: String,
        /// Why the configuration does not read it, and what would.
        why: String,
    },
    /// The TOML text could not be read (syntax, type or unknown key): one line with the
    /// parser's message, line and column; [`ModelError::excerpt`] shows the place.
    #[error("{message}")]
    Toml {
        /// What is wrong and where (line, column).
        message: String,
        /// The source line with a caret under the place (empty when unknown).
        excerpt: String,
    },
    /// An override `--set key=value` names no known parameter.
    #[error("unknown parameter '{key}' (known: {known})")]
    UnknownParameter {
        /// The key given.
        key: String,
        /// The keys that exist.
        known: String,
    },
    /// A road profile file whose contents cannot be used.
    #[error("road file {}: {message}", path.display())]
    RoadFile {
        /// The path given.
        path: PathBuf,
        /// What is wrong, with line number where known.
        message: String,
    },
    /// A file that cannot be read (a relative path that is not there says where it was looked
    /// for: the current folder, not the folder of the file that names it).
    #[error("cannot read {}: {source}{}", path.display(), looked_in(path, source))]
    Io {
        /// The path.
        path: PathBuf,
        /// What the system said.
        source: Arc<std::io::Error>,
    },
}

/// Where a relative path that was not found was looked for, as a clause for the message.
fn looked_in(path: &std::path::Path, e: &std::io::Error) -> String {
    if path.is_absolute() || e.kind() != std::io::ErrorKind::NotFound {
        return String::new();
    }
    match std::env::current_dir() {
        Ok(d) => format!(
            " (a relative path is read from the current folder, {}; give it from there or absolute)",
            d.display()
        ),
        Err(_) => String::new(),
    }
}

impl ModelError {
    /// Shorthand for [`ModelError::OutOfRange`].
    pub fn range(field: &str, value: impl std::fmt::Display, range: &str) -> Self {
        ModelError::OutOfRange {
            field: field.to_string(),
            value: value.to_string(),
            range: range.to_string(),
        }
    }

    /// Shorthand for [`ModelError::OutOfRange`] of a real value (written as [`crate::fmt::num`]).
    pub fn real(field: &str, value: f64, range: &str) -> Self {
        ModelError::range(field, crate::fmt::num(value), range)
    }

    /// Shorthand for [`ModelError::Io`].
    pub fn io(path: impl Into<PathBuf>, e: std::io::Error) -> Self {
        ModelError::Io {
            path: path.into(),
            source: Arc::new(e),
        }
    }

    /// Lines that show where in a file the error is (a TOML source line and a caret), to
    /// print after the one-line message; empty for other errors.
    pub fn excerpt(&self) -> &str {
        match self {
            ModelError::Toml { excerpt, .. } => excerpt,
            _ => "",
        }
    }

    /// The dotted field the error is about, where there is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ModelError::OutOfRange { field, .. }
            | ModelError::Value { field, .. }
            | ModelError::Missing { field, .. }
            | ModelError::Conflict { field, .. }
            | ModelError::Unused { field, .. } => Some(field),
            ModelError::UnknownParameter { key, .. } => Some(key),
            _ => None,
        }
    }
}
