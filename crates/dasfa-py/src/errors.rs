//! The exception hierarchy and the mapping from `dasfa_core::Error`.
//!
//! `DasfaError` is the base of everything dasfa raises on its own account;
//! `ModelError`, `ParseError` and `NumericalError` derive from it. A missing
//! file is Python's `FileNotFoundError` (other I/O failures `OSError`), and an
//! array of the wrong shape or a bad value given from Python is `ValueError`.
//! Every exception carries the core's message (file, line, key).

use pyo3::create_exception;
use pyo3::exceptions::{
    PyException, PyFileNotFoundError, PyOSError, PyPermissionError, PyValueError,
};
use pyo3::types::PyAnyMethods;
use pyo3::{PyErr, Python};

create_exception!(
    dasfa,
    DasfaError,
    PyException,
    "Base class of the errors dasfa raises (the core's message names the file, line and key)."
);
create_exception!(
    dasfa,
    ModelError,
    DasfaError,
    "A model (model.toml, a model dict, or the modal data it names) is invalid: a key is missing, unknown or out of range."
);
create_exception!(
    dasfa,
    ParseError,
    DasfaError,
    "A file does not follow its format, or lacks a table the computation needs."
);
create_exception!(
    dasfa,
    NumericalError,
    DasfaError,
    "A numerical step failed (a matrix not positive definite, an eigensolver that did not converge)."
);

/// An error on its way out of a binding: a core error or a Python one.
/// `?` converts both, and pyo3 turns it into the exception described above.
#[derive(Debug)]
pub enum BindError {
    /// From dasfa-core.
    Core(dasfa_core::Error),
    /// Already a Python exception (bad argument type, bad shape, ...).
    Py(PyErr),
}

/// Result of binding code.
pub type BindResult<T> = Result<T, BindError>;

impl From<dasfa_core::Error> for BindError {
    fn from(e: dasfa_core::Error) -> Self {
        BindError::Core(e)
    }
}

impl From<PyErr> for BindError {
    fn from(e: PyErr) -> Self {
        BindError::Py(e)
    }
}

impl From<BindError> for PyErr {
    fn from(e: BindError) -> PyErr {
        match e {
            BindError::Py(e) => e,
            BindError::Core(e) => core_to_py(e),
        }
    }
}

/// The Python exception for a core error, with the core's message and the
/// attributes `path` (the file, or None), `key` (the key path, or None) and
/// `line` (1-based, or None) that say where the problem is.
pub fn core_to_py(e: dasfa_core::Error) -> PyErr {
    use dasfa_core::Error as E;
    let msg = e.to_string();
    let (path, key, line) = match &e {
        E::Model {
            path, key, line, ..
        } => (
            Some(path.display().to_string()),
            (!key.is_empty()).then(|| key.clone()),
            (*line > 0).then_some(*line),
        ),
        E::Spec { key, .. } => (None, Some(key.clone()), None),
        E::Io { path, .. } | E::Parse { path, .. } | E::MissingTable { path, .. } => {
            (Some(path.display().to_string()), None, None)
        }
        _ => (None, None, None),
    };
    let err = match e {
        E::Io { source, .. } => match source.kind() {
            std::io::ErrorKind::NotFound => PyFileNotFoundError::new_err(msg),
            std::io::ErrorKind::PermissionDenied => PyPermissionError::new_err(msg),
            _ => PyOSError::new_err(msg),
        },
        E::Parse { .. } | E::MissingTable { .. } => ParseError::new_err(msg),
        E::Model { .. } | E::Spec { .. } | E::InvalidData { .. } => ModelError::new_err(msg),
        E::Numerical { .. } => NumericalError::new_err(msg),
        _ => DasfaError::new_err(msg),
    };
    with_location(err, path, key, line)
}

/// `err` with the attributes `path`, `key` and `line` set (None when unknown).
pub fn with_location(
    err: PyErr,
    path: Option<String>,
    key: Option<String>,
    line: Option<usize>,
) -> PyErr {
    Python::attach(|py| {
        let v = err.value(py);
        // Setting attributes on a fresh exception instance does not fail.
        let _ = v.setattr("path", path);
        let _ = v.setattr("key", key);
        let _ = v.setattr("line", line);
    });
    err
}

/// Invalid modal data given as arrays is a bad value from Python: `ValueError`.
pub fn invalid_as_value_error(e: dasfa_core::Error) -> BindError {
    match e {
        dasfa_core::Error::InvalidData { .. } => {
            BindError::Py(PyValueError::new_err(e.to_string()))
        }
        other => BindError::Core(other),
    }
}
