//! The library's errors as the Python exceptions of `lithos._errors` (pure Python, so that
//! they carry attributes and several bases: a `CaseError` is also a `ValueError`).

use lithos::io::case::CaseError as LibCaseError;
use lithos::run::RunError;
use pyo3::prelude::*;

/// An instance of `lithos._errors.<class>(message, **attrs)` as a `PyErr`.
fn raise(py: Python<'_>, class: &str, message: String, exit_code: i32) -> PyErr {
    raise_with(py, class, message, exit_code, |_| Ok(()))
}

fn raise_with(
    py: Python<'_>,
    class: &str,
    message: String,
    exit_code: i32,
    attrs: impl FnOnce(&Bound<'_, PyAny>) -> PyResult<()>,
) -> PyErr {
    let made = (|| -> PyResult<PyErr> {
        let cls = py.import("lithos._errors")?.getattr(class)?;
        let e = cls.call1((message.clone(),))?;
        e.setattr("exit_code", exit_code)?;
        attrs(&e)?;
        Ok(PyErr::from_value(e))
    })();
    made.unwrap_or_else(|e| e)
}

/// The key a case error names: the dotted path between the first two backticks.
fn key_of(message: &str) -> Option<String> {
    let rest = message.strip_prefix('`')?;
    Some(rest[..rest.find('`')?].to_string())
}

pub fn case_error(py: Python<'_>, e: &LibCaseError) -> PyErr {
    raise_with(py, "CaseError", e.to_string(), 2, |x| {
        x.setattr("key", key_of(&e.message))?;
        x.setattr("line", e.line)?;
        x.setattr("file", e.file.clone())?;
        Ok(())
    })
}

/// A run's error as the exception of its kind, with the CLI's exit code on it.
pub fn run_error(py: Python<'_>, e: RunError) -> PyErr {
    let code = e.exit_code();
    match &e {
        RunError::Case(c) => case_error(py, c),
        RunError::Sim(_) => raise(py, "UnstableError", e.to_string(), code),
        RunError::Io(_) => raise(py, "OutputError", e.to_string(), code),
        RunError::Output(_) => raise(py, "OutputError", e.to_string(), code),
        RunError::Checkpoint(_) | RunError::State(_) => {
            raise(py, "CheckpointError", e.to_string(), code)
        }
        RunError::OutOfReach(_) => raise(py, "OutOfReachError", e.to_string(), code),
        RunError::Fit(_) => raise(py, "FitError", e.to_string(), code),
        // (a module's runs are not split among processes)
        RunError::Split(_) => raise(py, "CaseError", e.to_string(), code),
    }
}

/// An instability of a script's step.
pub fn unstable(py: Python<'_>, e: lithos::SimError) -> PyErr {
    run_error(py, RunError::Sim(e))
}
