//! The one error type of dasfa-core.
//!
//! Every variant carries enough context to act on: the file, the place in it
//! (line, key, record or byte offset) and what was expected.

use std::path::PathBuf;

/// Result alias used throughout dasfa-core.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Errors of dasfa-core. Input never panics: it ends in one of these.
#[non_exhaustive]
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be opened, read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        #[source]
        source: std::io::Error,
    },
    /// A file's content does not follow its format.
    #[error("{}: {location}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// Where in the file: `line 12`, `record 4 (byte 1024)`, `key modes.shapes`.
        location: String,
        /// What was found and what was expected.
        message: String,
    },
    /// A model.toml key is missing, unknown or out of range. Shown as
    /// `FILE: line N: key `KEY`: MESSAGE`; without `line N` when the line is
    /// unknown (0) and without the key when there is none (a syntax error).
    #[error("{}", model_message(path, *line, key, message))]
    Model {
        /// The model file.
        path: PathBuf,
        /// The dotted key, e.g. `appendage[1].orientation.dcm`.
        key: String,
        /// 1-based line of the key in the file (0 when unknown).
        line: usize,
        /// What is wrong and what is expected.
        message: String,
    },
    /// A key of a spec that is not in a file (a Python dict, a spec built in
    /// code) is missing, unknown or out of range: `key `KEY`: MESSAGE`. The
    /// TOML front turns it into [`Error::Model`] with the file and line.
    #[error("key `{key}`: {message}")]
    Spec {
        /// The key path, e.g. `appendage[1].hinge.axis`.
        key: String,
        /// What is wrong and what is expected.
        message: String,
    },
    /// Modal data that parsed but is physically or structurally invalid.
    #[error("{source_name}: {message}")]
    InvalidData {
        /// The component or file the data came from.
        source_name: String,
        /// What is wrong.
        message: String,
    },
    /// A table the computation needs is absent from a solver output file.
    #[error("{}: no {what} found; add `{request}` to the NASTRAN deck", path.display())]
    MissingTable {
        /// The results file.
        path: PathBuf,
        /// The table, e.g. `REAL EIGENVALUES`.
        what: String,
        /// The NASTRAN request that produces it, e.g. `DISP(PRINT)=ALL`.
        request: String,
    },
    /// A numerical step failed (a matrix not positive definite, no convergence).
    #[error("numerical failure in {context}: {message}")]
    Numerical {
        /// The computation, e.g. `system modes`.
        context: String,
        /// What went wrong.
        message: String,
    },
    /// A run was stopped on request (its cancel flag; SIGINT / SIGTERM in
    /// the CLI) after closing its outputs.
    #[error("{what}")]
    Interrupted {
        /// What stopped and when, e.g. `interrupted by SIGINT at t = 3.2 s`.
        what: String,
    },
}

fn model_message(path: &std::path::Path, line: usize, key: &str, message: &str) -> String {
    let mut s = path.display().to_string();
    if line > 0 {
        s += &format!(": line {line}");
    }
    if !key.is_empty() {
        s += &format!(": key `{key}`");
    }
    format!("{s}: {message}")
}

impl Error {
    /// Build an [`Error::Spec`] for the key path `key`.
    pub fn spec(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Spec {
            key: key.into(),
            message: message.into(),
        }
    }

    /// Build an [`Error::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// Build an [`Error::Parse`].
    pub fn parse(
        path: impl Into<PathBuf>,
        location: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Parse {
            path: path.into(),
            location: location.into(),
            message: message.into(),
        }
    }

    /// Build an [`Error::InvalidData`].
    pub fn invalid(source_name: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidData {
            source_name: source_name.into(),
            message: message.into(),
        }
    }

    /// Build an [`Error::Numerical`].
    pub fn numerical(context: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Numerical {
            context: context.into(),
            message: message.into(),
        }
    }
}
