//! Errors that carry their context: which file, which line, and why.
//!
//! Every failure a user can cause (bad input, bad options) is an [`Error`]
//! with exit code 2; failures of the analysis itself (a solve that cannot be
//! trusted) exit with 1. A panic (exit 101) is always a bug.

use std::fmt;
use std::path::{Path, PathBuf};

/// The error type of the whole library.
#[derive(Debug)]
pub enum Error {
    /// A problem at a known place in an input file (1-based line; 0 = whole file).
    Input {
        /// The file that holds the problem.
        path: PathBuf,
        /// 1-based line number, 0 when the problem is the file as a whole.
        line: usize,
        /// What is wrong, in words a user can act on.
        message: String,
    },
    /// An I/O failure on a named path.
    Io {
        /// The path being read or written.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A bad command-line option or configuration value.
    Usage(String),
    /// The data were read but cannot give a trustworthy answer (degenerate
    /// geometry, too many outliers, no convergence).
    Analysis(String),
}

impl Error {
    /// An input error at `path:line`.
    pub fn input(path: impl AsRef<Path>, line: usize, message: impl Into<String>) -> Self {
        Error::Input {
            path: path.as_ref().to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// The process exit code for this error: 2 for bad input or usage, 1 for
    /// an analysis that cannot be trusted or an I/O failure.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Usage(_) => 2,
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 2,
            Error::Io { .. } | Error::Analysis(_) => 1,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input {
                path,
                line: 0,
                message,
            } => write!(f, "{}: {}", path.display(), message),
            Error::Input {
                path,
                line,
                message,
            } => write!(f, "{}:{}: {}", path.display(), line, message),
            Error::Io { path, source } => write!(f, "{}: {}", path.display(), source),
            Error::Usage(m) => write!(f, "usage: {m}"),
            Error::Analysis(m) => write!(f, "analysis: {m}"),
        }
    }
}

impl std::error::Error for Error {}

/// Result alias used throughout rangefit.
pub type Result<T> = std::result::Result<T, Error>;
