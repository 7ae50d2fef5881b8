//! The library's error type: every fallible operation in rlbook returns [`Result`].

use std::path::PathBuf;

/// What went wrong, and where.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A reproduction id that the registry does not know; `valid` lists the ids it does know.
    #[error("unknown reproduction id `{id}`; valid ids: {}", valid.join(", "))]
    UnknownId {
        /// The id that was asked for.
        id: String,
        /// Every id in the registry, in registry order.
        valid: Vec<String>,
    },
    /// A configuration value outside its allowed range.
    #[error("invalid config `{field}`: {reason}")]
    InvalidConfig {
        /// The name of the offending field.
        field: &'static str,
        /// Why the value is not allowed.
        reason: String,
    },
    /// A computation produced NaN or an infinity.
    #[error("non-finite value in {what} at step {step}")]
    NonFinite {
        /// Which quantity went non-finite.
        what: String,
        /// The step (sweep, update, episode: the caller says) at which it happened.
        step: u64,
    },
    /// An iterative method hit its sweep limit before reaching its tolerance.
    #[error("{what} did not converge within {sweeps} sweeps")]
    NoConvergence {
        /// Which method.
        what: &'static str,
        /// The sweep limit that was reached.
        sweeps: usize,
    },
    /// A linear system that has no unique solution.
    #[error("singular linear system: {0}")]
    Singular(String),
    /// An environment was used outside its contract (bad action, finished episode, bad state).
    #[error("environment {env}: {reason}")]
    Env {
        /// The environment's Gymnasium id.
        env: &'static str,
        /// What the caller did wrong.
        reason: String,
    },
    /// Reading or writing a file failed.
    ///
    /// The message includes the operating system's, so the I/O error is not also exposed as
    /// the error's `source()` (a reporter that prints the chain would print it twice).
    #[error("{path}: {cause}")]
    Io {
        /// The file or directory involved.
        path: PathBuf,
        /// The underlying I/O error.
        cause: std::io::Error,
    },
    /// Serialising or parsing JSON or CSV failed.
    #[error("{context}: {message}")]
    Format {
        /// What was being read or written.
        context: String,
        /// The serialiser's message.
        message: String,
    },
}

/// `std::result::Result` with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            cause: source,
        }
    }

    /// Wraps a serialiser error with what was being processed.
    pub fn format(context: impl Into<String>, message: impl std::fmt::Display) -> Self {
        Error::Format {
            context: context.into(),
            message: message.to_string(),
        }
    }
}

/// Fails with [`Error::NonFinite`] unless `x` is finite.
pub fn ensure_finite(x: f64, what: &str, step: u64) -> Result<f64> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::NonFinite {
            what: what.to_string(),
            step,
        })
    }
}
