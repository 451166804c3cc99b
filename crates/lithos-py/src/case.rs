//! `lithos.Case`: a case file's text, checked by the library's reader, and what runs it.

use crate::convert::{json_to_py, py_to_toml, toml_to_py};
use crate::errors::{case_error, run_error};
use crate::{in_pool, pool};
use lithos::io::case::CaseFile;
use lithos::run::{self, Progress, RunOptions, StopRequest};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A case: the text of a case file (TOML), with the folder its relative paths (meshes,
/// specimen files) are read from. Made from a file, a TOML text or a dict that mirrors the
/// file; checked when made, with the errors of `lithos run`.
#[pyclass(frozen, module = "lithos")]
#[derive(Clone)]
pub struct Case {
    source: String,
    /// The file it came from ("<dict>" or "<text>" otherwise), for messages.
    origin: String,
    dir: PathBuf,
    /// The text is the user's (a file's, or given as text): its lines locate keys. A text
    /// made from a dict (or changed by `with_values`) is not: the key alone locates them.
    own_lines: bool,
    job: String,
    dimension: u8,
}

impl Case {
    fn new(
        py: Python<'_>,
        source: String,
        origin: String,
        dir: PathBuf,
        own_lines: bool,
    ) -> PyResult<Self> {
        let cf = parse(py, &source, &origin, &dir, own_lines)?;
        // (the command line refuses another dimension when the case runs; a script's case
        // is refused when made)
        if !matches!(cf.case.dimension, 2 | 3) {
            let mut e = cf.err(
                "dimension",
                format!("is {}; allowed are 2 and 3", cf.case.dimension),
            );
            if !own_lines {
                e.line = None;
            }
            return Err(case_error(py, &e));
        }
        Ok(Self {
            job: cf.case.job.name().to_string(),
            dimension: cf.case.dimension,
            source,
            origin,
            dir,
            own_lines,
        })
    }

    /// The case read afresh (with no notes yet), for one run.
    pub fn file(&self, py: Python<'_>) -> PyResult<CaseFile> {
        parse(py, &self.source, &self.origin, &self.dir, self.own_lines)
    }

    pub fn dimension(&self) -> u8 {
        self.dimension
    }

    /// A run's error as its exception; a case error of a text made from a dict names its key
    /// only (the lines are those of the text made from it).
    pub fn error(&self, py: Python<'_>, e: lithos::run::RunError) -> PyErr {
        match e {
            lithos::run::RunError::Case(mut c) if !self.own_lines => {
                c.line = None;
                case_error(py, &c)
            }
            e => run_error(py, e),
        }
    }
}

fn parse(
    py: Python<'_>,
    source: &str,
    origin: &str,
    dir: &Path,
    own_lines: bool,
) -> PyResult<CaseFile> {
    CaseFile::parse(source, origin, dir).map_err(|mut e| {
        if !own_lines {
            e.line = None;
        }
        case_error(py, &e)
    })
}

/// The folder a case made in Python reads its relative paths from: `base_dir`, or the
/// working directory.
fn base(base_dir: Option<PathBuf>) -> PathBuf {
    base_dir.unwrap_or_else(|| PathBuf::from("."))
}

/// Sets `value` at a dotted path (`bonds.normal_strength`, `walls[1].velocity`) of a TOML
/// table, making the tables on the way; `None` removes the key.
fn set_path(root: &mut toml::Table, path: &str, value: Option<toml::Value>) -> Result<(), String> {
    // the segments: names, each followed by any number of [index]
    let mut steps: Vec<(&str, Vec<usize>)> = vec![];
    for seg in path.split('.') {
        let (name, rest) = seg.split_at(seg.find('[').unwrap_or(seg.len()));
        if name.is_empty() {
            return Err(format!("`{path}` is not a dotted key (a.b, a.b[1].c)"));
        }
        let mut idx = vec![];
        let mut r = rest;
        while let Some(s) = r.strip_prefix('[') {
            let end = s
                .find(']')
                .ok_or(format!("`{path}`: an index lacks its ]"))?;
            idx.push(
                s[..end]
                    .parse()
                    .map_err(|_| format!("`{path}`: the index `{}` is not a number", &s[..end]))?,
            );
            r = &s[end + 1..];
        }
        if !r.is_empty() {
            return Err(format!("`{path}` is not a dotted key (a.b, a.b[1].c)"));
        }
        steps.push((name, idx));
    }
    let mut table = root;
    let last = steps.len() - 1;
    for (n, (name, idx)) in steps.into_iter().enumerate() {
        if idx.is_empty() && n == last {
            match value {
                Some(v) => table.insert(name.to_string(), v),
                None => table.remove(name),
            };
            return Ok(());
        }
        let mut slot = table
            .entry(name.to_string())
            .or_insert_with(|| toml::Value::Table(Default::default()));
        for (m, &i) in idx.iter().enumerate() {
            let toml::Value::Array(a) = slot else {
                return Err(format!("`{path}`: `{name}` is not an array"));
            };
            let len = a.len();
            slot = a.get_mut(i).ok_or(format!(
                "`{path}`: `{name}` has {len} elements; the index {i} is past its end"
            ))?;
            if n == last && m == idx.len() - 1 {
                *slot = value.ok_or(format!(
                    "`{path}`: an array element cannot be removed; give the whole array"
                ))?;
                return Ok(());
            }
        }
        let toml::Value::Table(t) = slot else {
            return Err(format!("`{path}`: `{name}` is not a table"));
        };
        table = t;
    }
    unreachable!("the last segment sets the value")
}

#[pymethods]
impl Case {
    /// Reads a case file (relative paths in it are read from its folder).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let origin = path.display().to_string();
        let source = std::fs::read_to_string(&path).map_err(|e| {
            case_error(
                py,
                &lithos::io::case::CaseError {
                    file: origin.clone(),
                    line: None,
                    message: format!("cannot read the case file: {e}"),
                },
            )
        })?;
        let dir = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::new(py, source, origin, dir, true)
    }

    /// A case from the text of a case file.
    #[staticmethod]
    #[pyo3(signature = (text, base_dir=None))]
    fn from_toml(py: Python<'_>, text: String, base_dir: Option<PathBuf>) -> PyResult<Self> {
        Self::new(py, text, "<text>".into(), base(base_dir), true)
    }

    /// A case from a dict that mirrors the case file: `{"dimension": 2, "bonds": {...},
    /// "walls": [{...}, ...]}`. A value of None leaves its key out.
    #[staticmethod]
    #[pyo3(signature = (d, base_dir=None))]
    fn from_dict(
        py: Python<'_>,
        d: &Bound<'_, PyDict>,
        base_dir: Option<PathBuf>,
    ) -> PyResult<Self> {
        let toml::Value::Table(t) = py_to_toml(d.as_any(), "")? else {
            unreachable!("a dict is a table")
        };
        let text = toml::to_string(&t)
            .map_err(|e| PyValueError::new_err(format!("the dict is not a case: {e}")))?;
        Self::new(py, text, "<dict>".into(), base(base_dir), false)
    }

    /// The case as a dict that mirrors its file.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let t: toml::Table = toml::from_str(&self.source)
            .map_err(|e| PyValueError::new_err(format!("the case's text: {e}")))?;
        toml_to_py(py, &toml::Value::Table(t))
    }

    /// A copy with some values changed, by dotted keys: `case.with_values({"bonds.
    /// normal_strength": 20e6, "walls[1].velocity": [0, -0.1], "stop": None})` (None removes
    /// a key). Checked like any case.
    fn with_values(&self, py: Python<'_>, values: &Bound<'_, PyDict>) -> PyResult<Self> {
        let mut t: toml::Table = toml::from_str(&self.source)
            .map_err(|e| PyValueError::new_err(format!("the case's text: {e}")))?;
        for (k, v) in values.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("the key {k} is not a string")))?;
            let v = if v.is_none() {
                None
            } else {
                Some(py_to_toml(&v, &k)?)
            };
            set_path(&mut t, &k, v).map_err(PyValueError::new_err)?;
        }
        let text = toml::to_string(&t)
            .map_err(|e| PyValueError::new_err(format!("the case is not TOML: {e}")))?;
        let origin = if self.origin.starts_with('<') {
            self.origin.clone()
        } else {
            format!("{} (values changed)", self.origin)
        };
        Self::new(py, text, origin, self.dir.clone(), false)
    }

    /// The case file's text.
    #[getter]
    fn toml(&self) -> &str {
        &self.source
    }

    /// The job: "simulation", "ucs", "brazilian", "biaxial", "triaxial", "specimen",
    /// "calibrate".
    #[getter]
    fn job(&self) -> &str {
        &self.job
    }

    #[getter(dimension)]
    fn py_dimension(&self) -> u8 {
        self.dimension
    }

    /// The folder relative paths are read from.
    #[getter]
    fn base_dir(&self) -> PathBuf {
        self.dir.clone()
    }

    fn __repr__(&self) -> String {
        format!(
            "Case(job=\"{}\", dimension={}, from {})",
            self.job, self.dimension, self.origin
        )
    }

    /// Runs the case as `lithos run CASE --out OUT` does, whatever its job, with the same
    /// outputs; returns the summary (summary.json) as a dict. `progress` is called a few
    /// times a second with a dict (step, total_steps, estimated, time, steps_per_s, eta_s,
    /// unit, stage). Ctrl-C stops the run cleanly (outputs and a checkpoint written), then
    /// raises KeyboardInterrupt.
    #[pyo3(signature = (out, threads=None, resume=false, progress=None))]
    fn run<'py>(
        &self,
        py: Python<'py>,
        out: PathBuf,
        threads: Option<usize>,
        resume: bool,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let cf = self.file(py)?;
        let pool = pool(threads)?;
        let stop = StopRequest::default();
        let _sigint = crate::SigintGuard::new(&stop);
        let failed: Mutex<Option<PyErr>> = Mutex::new(None);
        let cb = |p: &Progress| {
            let Some(f) = &progress else { return };
            Python::attach(|py| {
                let r = progress_dict(py, p).and_then(|d| f.call1(py, (d,)));
                if let Err(e) = r {
                    // the callback's exception stops the run and is raised after it
                    stop.0
                        .store(StopRequest::INTERRUPT, std::sync::atomic::Ordering::Relaxed);
                    *failed.lock().unwrap_or_else(|e| e.into_inner()) = Some(e);
                }
            })
        };
        let opts = RunOptions {
            out_dir: out,
            progress: Some(&cb),
            stop: stop.clone(),
            resume,
            ranks: None,
        };
        let result = py.detach(|| in_pool(&pool, || run::run_case(&cf, &opts)));
        if let Some(e) = failed.lock().unwrap_or_else(|e| e.into_inner()).take() {
            return Err(e);
        }
        match result {
            Ok(v) => {
                warn_notes(py, &v)?;
                json_to_py(py, &v)
            }
            Err(e) => Err(self.error(py, e)),
        }
    }

    /// The world of this (job = "simulation") case, ready for its first step.
    #[pyo3(signature = (threads=None))]
    fn simulation(
        &self,
        py: Python<'_>,
        threads: Option<usize>,
    ) -> PyResult<crate::simulation::Simulation> {
        crate::simulation::Simulation::build(py, self, threads)
    }
}

/// The run's notes for the user (a section the job ignores, a picture not drawn), as Python
/// warnings: what the command line prints.
fn warn_notes(py: Python<'_>, summary: &serde_json::Value) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
    for note in summary["notes"].as_array().into_iter().flatten() {
        if let Some(n) = note.as_str() {
            let text = std::ffi::CString::new(n.replace('\0', " ")).unwrap_or_default();
            PyErr::warn(py, &category, &text, 1)?;
        }
    }
    Ok(())
}

fn progress_dict<'py>(py: Python<'py>, p: &Progress) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("step", p.step)?;
    d.set_item("total_steps", p.total_steps)?;
    d.set_item("estimated", p.estimated)?;
    d.set_item("time", p.time)?;
    d.set_item("steps_per_s", p.steps_per_s)?;
    d.set_item("eta_s", p.eta_s)?;
    d.set_item("unit", p.unit)?;
    d.set_item("stage", p.stage)?;
    Ok(d)
}

/// Runs several cases at once, each into its own output folder, on `workers` threads (every
/// core by default); returns their summaries in order. Each case's numbers are the bits of
/// its own `lithos run` (they do not depend on the threads). The first case that fails
/// raises its error once all have ended; the others' outputs are written.
#[pyfunction]
#[pyo3(signature = (cases, outs, workers=None))]
pub fn sweep<'py>(
    py: Python<'py>,
    cases: Vec<Py<Case>>,
    outs: Vec<PathBuf>,
    workers: Option<usize>,
) -> PyResult<Vec<Bound<'py, PyAny>>> {
    if cases.len() != outs.len() {
        return Err(PyValueError::new_err(format!(
            "{} cases and {} output folders; give one folder per case",
            cases.len(),
            outs.len()
        )));
    }
    let mut dirs = std::collections::BTreeSet::new();
    for o in &outs {
        if !dirs.insert(o.clone()) {
            return Err(PyValueError::new_err(format!(
                "the output folder {} is given twice; each case needs its own",
                o.display()
            )));
        }
    }
    let files = cases
        .iter()
        .map(|c| c.get().file(py))
        .collect::<PyResult<Vec<_>>>()?;
    let pool = pool(workers)?;
    let stop = StopRequest::default();
    let _sigint = crate::SigintGuard::new(&stop);
    let results: Vec<_> = py.detach(|| {
        in_pool(&pool, || {
            files
                .par_iter()
                .zip(&outs)
                .map(|(cf, out)| {
                    let opts = RunOptions {
                        out_dir: out.clone(),
                        progress: None,
                        stop: stop.clone(),
                        resume: false,
                        ranks: None,
                    };
                    run::run_case(cf, &opts)
                })
                .collect()
        })
    });
    let mut summaries = vec![];
    for (r, c) in results.into_iter().zip(&cases) {
        match r {
            Ok(v) => {
                warn_notes(py, &v)?;
                summaries.push(json_to_py(py, &v)?)
            }
            Err(e) => return Err(c.get().error(py, e)),
        }
    }
    Ok(summaries)
}
