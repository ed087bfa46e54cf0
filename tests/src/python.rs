//! One way for the Rust tests to run Python (scipy, numpy, mcap: readers we
//! did not write). [`python`] finds an interpreter that imports what a test
//! needs; without one the test is skipped with a message, except when
//! `DASFA_REQUIRE_PY=1` (set by `.ci/run`), where a missing package fails
//! the test: CI never skips a check silently.

use std::ffi::OsStr;
use std::path::PathBuf;
use std::process::Command;

/// A Python interpreter that imports a test's modules.
#[derive(Debug, Clone)]
pub struct Python {
    exe: PathBuf,
}

/// Whether a missing Python package fails the test (`DASFA_REQUIRE_PY=1`).
pub fn python_required() -> bool {
    std::env::var("DASFA_REQUIRE_PY").is_ok_and(|v| v == "1")
}

/// The interpreter (`DASFA_PYTHON`, default `python3`) when it imports every
/// module of `modules` (e.g. `"scipy.io, numpy"`); `None` when it does not,
/// after printing that `test` skips the check; a panic instead when
/// [`python_required`].
pub fn python(test: &str, modules: &str) -> Option<Python> {
    let exe = PathBuf::from(std::env::var_os("DASFA_PYTHON").unwrap_or_else(|| "python3".into()));
    let ok = Command::new(&exe)
        .args(["-c", &format!("import {modules}")])
        .output();
    match ok {
        Ok(o) if o.status.success() => Some(Python { exe }),
        other => {
            let why = match other {
                Ok(o) => String::from_utf8_lossy(&o.stderr).trim().to_string(),
                Err(e) => format!("{}: {e}", exe.display()),
            };
            let msg = format!(
                "{test}: Python with `{modules}` is not available ({why}); pip install the packages"
            );
            if python_required() {
                panic!("{msg} (DASFA_REQUIRE_PY=1: a missing package fails the test)");
            }
            eprintln!("SKIPPED {msg}");
            None
        }
    }
}

impl Python {
    /// Run `script` (`python -c`) with `args`; returns its stdout, panics
    /// with stdout and stderr when it fails.
    pub fn run<I, A>(&self, script: &str, args: I) -> String
    where
        I: IntoIterator<Item = A>,
        A: AsRef<OsStr>,
    {
        let out = Command::new(&self.exe)
            .arg("-c")
            .arg(script)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("{}: {e}", self.exe.display()));
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        assert!(
            out.status.success(),
            "python failed:\n{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        stdout
    }
}
