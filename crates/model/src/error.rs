//! The model layer's error type: every message names the field, the value and the allowed range.

/// Why a configuration, a parameter override or a road file was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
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
    /// The TOML text could not be read (syntax, type or unknown key).
    #[error("configuration: {0}")]
    Parse(String),
    /// An override `--set key=value` names no known parameter.
    #[error("unknown parameter '{key}' (known: {known})")]
    UnknownParameter {
        /// The key given.
        key: String,
        /// The keys that exist.
        known: String,
    },
    /// A road profile file that cannot be used.
    #[error("road file {path}: {message}")]
    RoadFile {
        /// The path given.
        path: String,
        /// What is wrong, with line number where known.
        message: String,
    },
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
}
