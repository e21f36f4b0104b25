//! The command line's one error type: a one-line message, lines that show where in a file the
//! error is (a TOML excerpt), and the exit code that says what kind of failure it is.

use hvrs_integrator::SimError;
use hvrs_model::ModelError;
use hvrs_sweep::SweepError;

/// What kind of failure, and so the exit code.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Failure {
    /// Bad input or an unusable file or folder: exit code 2.
    Input,
    /// Stopped by Ctrl-C or SIGTERM with every finished row on disk: exit code 130.
    Interrupted,
    /// A bug (a broken invariant of the engine): exit code 70 (EX_SOFTWARE).
    Internal,
}

/// A user-facing failure.
#[derive(Debug)]
pub struct CliError {
    /// What kind.
    pub kind: Failure,
    /// One line.
    pub message: String,
    /// Lines to print after it (the place in a file), or empty.
    pub excerpt: String,
}

impl CliError {
    /// Bad input.
    pub fn input(message: impl Into<String>) -> Self {
        CliError {
            kind: Failure::Input,
            message: message.into(),
            excerpt: String::new(),
        }
    }

    /// A bug.
    pub fn internal(message: impl Into<String>) -> Self {
        CliError {
            kind: Failure::Internal,
            message: message.into(),
            excerpt: String::new(),
        }
    }

    /// The same error with its message prefixed by `what` (the file it came from).
    pub fn context(mut self, what: &str) -> Self {
        self.message = format!("{what}: {}", self.message);
        self
    }

    /// The process exit code.
    pub fn code(&self) -> i32 {
        match self.kind {
            Failure::Input => 2,
            Failure::Interrupted => 130,
            Failure::Internal => 70,
        }
    }
}

impl From<ModelError> for CliError {
    fn from(e: ModelError) -> Self {
        CliError {
            kind: Failure::Input,
            message: e.to_string(),
            excerpt: e.excerpt().to_string(),
        }
    }
}

impl From<SimError> for CliError {
    fn from(e: SimError) -> Self {
        match e {
            SimError::Model(m) => m.into(),
            SimError::Internal(_) => CliError::internal(e.to_string()),
            other => CliError::input(other.to_string()),
        }
    }
}

impl From<SweepError> for CliError {
    fn from(e: SweepError) -> Self {
        let kind = match &e {
            SweepError::Interrupted { .. } => Failure::Interrupted,
            SweepError::Internal(_) => Failure::Internal,
            _ => Failure::Input,
        };
        CliError {
            kind,
            excerpt: e.excerpt().to_string(),
            message: e.to_string(),
        }
    }
}
