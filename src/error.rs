//! Errors that carry their context: which file, which line, and why.
//!
//! Exit codes ([`Error::exit_code`]), as `rangefit --help` and the README
//! state them:
//!
//! | code | meaning | variants |
//! |---|---|---|
//! | 0 | success | |
//! | 1 | the data were read but cannot give a trustworthy answer | [`Error::Analysis`] |
//! | 2 | bad input or usage: the user can fix it | [`Error::Input`], [`Error::Usage`], [`Error::Io`] on a missing file, a folder given for a file (or the reverse), or a file in the way |
//! | 3 | an I/O failure (disk full, permission) or an internal failure | [`Error::Io`], [`Error::Internal`] |
//!
//! A panic (exit 101) is always a bug.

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
    /// A failure of rangefit itself (a worker thread panicked, a value
    /// could not be serialised): not the user's doing, exit 3.
    Internal(String),
}

/// Exit code of a bad input or usage.
pub const EXIT_USAGE: i32 = 2;
/// Exit code of data that cannot give a trustworthy answer.
pub const EXIT_UNTRUSTWORTHY: i32 = 1;
/// Exit code of an I/O or internal failure.
pub const EXIT_IO_INTERNAL: i32 = 3;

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

    /// The process exit code for this error (see the module's table): 2 for
    /// bad input or usage (a missing input file included, and a path that
    /// names a folder where a file is wanted, a file where a folder is, or
    /// something that must not exist yet: the user's path, not a failing
    /// disk), 1 for an analysis that cannot be trusted, 3 for other I/O and
    /// internal failures.
    pub fn exit_code(&self) -> i32 {
        use std::io::ErrorKind as K;
        match self {
            Error::Input { .. } | Error::Usage(_) => EXIT_USAGE,
            Error::Io { source, .. }
                if matches!(
                    source.kind(),
                    K::NotFound | K::IsADirectory | K::NotADirectory | K::AlreadyExists
                ) =>
            {
                EXIT_USAGE
            }
            Error::Analysis(_) => EXIT_UNTRUSTWORTHY,
            Error::Io { .. } | Error::Internal(_) => EXIT_IO_INTERNAL,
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
            Error::Internal(m) => write!(f, "internal error (please report it): {m}"),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Result alias used throughout rangefit.
pub type Result<T> = std::result::Result<T, Error>;

/// A number as an error message shows it: 1e300 as `1e300`, not as its 301
/// digits, and 1e-9 as `1e-9`; ordinary values as Rust prints them.
pub fn shown_number(v: f64) -> String {
    if v.is_finite() && (v.abs() >= 1e9 || (v != 0.0 && v.abs() < 1e-6)) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}
