//! lithos as a Python module: `lithos._lithos`, wrapped by the package in `python/lithos`.
//!
//! The module is a thin layer, like the command line: a `Case` is a case file's text, checked
//! by the library's own reader (so a script gets the CLI's messages, as exceptions that name
//! the key); `Case.run` is `lithos run`; a `Simulation` is the world of a job = "simulation"
//! case stepped by the script, its arrays NumPy views of the world's own. Rust computes with
//! the interpreter released, so that other Python threads and a sweep's cases run meanwhile.

mod case;
mod convert;
mod errors;
mod simulation;

use lithos::driver::StopRequest;
use pyo3::prelude::*;

/// The worker threads of a call: a pool of `threads`, or rayon's global pool (every core).
/// Results are the same bits for any number.
pub(crate) fn pool(threads: Option<usize>) -> PyResult<Option<std::sync::Arc<rayon::ThreadPool>>> {
    match threads {
        None => Ok(None),
        Some(0) => Err(pyo3::exceptions::PyValueError::new_err(
            "threads is 0; give at least 1, or None for every core",
        )),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(|p| Some(std::sync::Arc::new(p)))
            .map_err(|e| {
                pyo3::exceptions::PyRuntimeError::new_err(format!(
                    "cannot start the worker threads: {e}"
                ))
            }),
    }
}

/// Runs `f` in `pool` (or the global pool).
pub(crate) fn in_pool<R: Send>(
    pool: &Option<std::sync::Arc<rayon::ThreadPool>>,
    f: impl FnOnce() -> R + Send,
) -> R {
    match pool {
        Some(p) => p.install(f),
        None => f(),
    }
}

/// Ctrl-C while Rust computes: the signal sets the stop request (and still reaches Python's
/// own handler, which raises KeyboardInterrupt once the call returns).
pub struct SigintGuard(Option<signal_hook::SigId>);

impl SigintGuard {
    pub fn new(stop: &StopRequest) -> Self {
        Self(
            signal_hook::flag::register_usize(
                signal_hook::consts::SIGINT,
                stop.0.clone(),
                StopRequest::INTERRUPT,
            )
            .ok(),
        )
    }
}

impl Drop for SigintGuard {
    fn drop(&mut self) {
        if let Some(id) = self.0.take() {
            signal_hook::low_level::unregister(id);
        }
    }
}

#[pymodule]
fn _lithos(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<case::Case>()?;
    m.add_class::<simulation::Simulation>()?;
    m.add_function(wrap_pyfunction!(case::sweep, m)?)?;
    Ok(())
}
