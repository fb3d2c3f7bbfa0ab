//! Thin PyO3 binding of `couplersim-core`. It only converts: JSON text in (the serde form of
//! `ModelSpec` and `Options`), a dict of flat little-endian `f64` buffers (handed over without a
//! copy, [`F64Series`]) and JSON texts out.
//! The typed Python package `couplersim` builds on this module; users do not import it.
//!
//! All core errors become Python exceptions in one place, [`to_pyerr`].
use couplersim_core::batch::panic_message;
use couplersim_core::element::branch;
use couplersim_core::{Model, ModelSpec, Options, SimError, SimResult};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyBytes, PyDict};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::panic::{catch_unwind, AssertUnwindSafe};

pyo3::create_exception!(couplersim._core, CouplerSimError, PyException, "Base class of all couplersim errors.");
pyo3::create_exception!(
    couplersim._core,
    ModelError,
    CouplerSimError,
    "The model (or the solver options) is invalid. Attributes: `path` (the offending item, e.g. \
     'cars[0].mass') and `reason` (what was expected)."
);
pyo3::create_exception!(
    couplersim._core,
    SimulationError,
    CouplerSimError,
    "The run stopped early. Attributes: `kind`, `time_s` and `location` (None where not known)."
);
pyo3::create_exception!(couplersim._core, Cancelled, CouplerSimError, "The run was cancelled through its progress callback. Attribute: `time_s`.");

/// How often a run without a progress callback looks for pending signals (Ctrl-C).
const SIGNAL_CHECK: std::time::Duration = std::time::Duration::from_millis(50);

/// Version of the JSON model format this binding reads.
const SCHEMA_VERSION: &str = "1";

/// The one place where core errors become Python exceptions.
fn to_pyerr(err: SimError) -> PyErr {
    Python::with_gil(|py| {
        let msg = err.to_string();
        let (e, attrs): (PyErr, Vec<(&str, PyObject)>) = {
            let f = |x: f64| x.into_pyobject(py).unwrap().into_any().unbind();
            let s = |x: &str| x.into_pyobject(py).unwrap().into_any().unbind();
            match err {
                SimError::InvalidModel { path, reason } => (ModelError::new_err(msg), vec![("path", s(&path)), ("reason", s(&reason))]),
                SimError::NonFinite { time_s, location } => {
                    (SimulationError::new_err(msg), vec![("kind", s("non_finite")), ("time_s", f(time_s)), ("location", s(&location))])
                }
                SimError::StepUnderflow { time_s, step_s, location } => (
                    SimulationError::new_err(msg),
                    vec![("kind", s("step_underflow")), ("time_s", f(time_s)), ("location", s(&location)), ("step_s", f(step_s))],
                ),
                SimError::NoConvergence { time_s, location } => {
                    (SimulationError::new_err(msg), vec![("kind", s("no_convergence")), ("time_s", f(time_s)), ("location", s(&location))])
                }
                SimError::TooManySteps { time_s, steps } => (
                    SimulationError::new_err(msg),
                    vec![("kind", s("too_many_steps")), ("time_s", f(time_s)), ("location", py.None()), ("steps", steps.into_pyobject(py).unwrap().into_any().unbind())],
                ),
                SimError::Cancelled { time_s } => (Cancelled::new_err(msg), vec![("time_s", f(time_s))]),
                SimError::Internal { .. } => (CouplerSimError::new_err(msg), vec![]),
            }
        };
        let value = e.value(py);
        for (k, v) in attrs {
            // setting an attribute on a fresh exception instance does not fail
            let _ = value.setattr(k, v);
        }
        e
    })
}

/// Parse JSON text into `T`; a failure is an `InvalidModel` whose path is the JSON path of the
/// offending item (prefixed with `root` when given) and whose reason carries serde's message
/// with line and column.
fn parse<T: serde::de::DeserializeOwned>(text: &str, root: &str) -> Result<T, SimError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        // "." is the top level; "?" marks a position serde could not name (a syntax error)
        let p = e.path().to_string().trim_end_matches(".?").to_string();
        let top = p == "." || p == "?" || p.is_empty();
        let path = match (root.is_empty(), top) {
            (true, true) => "(top level)".to_string(),
            (true, false) => p,
            (false, true) => root.to_string(),
            (false, false) => format!("{root}.{p}"),
        };
        SimError::InvalidModel { path, reason: e.into_inner().to_string() }
    })
}

fn internal(p: Box<dyn std::any::Any + Send>) -> PyErr {
    CouplerSimError::new_err(format!("internal error: {} (please report this with the model file)", panic_message(p)))
}

/// A series of the core, handed to Python without a copy: a read-only buffer of its values as
/// little-endian f64 bytes (what `numpy.frombuffer(s, dtype="<f8")` reads). It pickles as bytes.
#[pyclass(frozen, module = "couplersim._core")]
struct F64Series {
    values: Vec<f64>,
}

/// The values of `v` with the bytes of each in little-endian order, in place (nothing to do on
/// a little-endian machine).
fn into_le(mut v: Vec<f64>) -> Vec<f64> {
    if cfg!(target_endian = "big") {
        v.iter_mut().for_each(|x| *x = f64::from_bits(x.to_bits().to_le()));
    }
    v
}

impl F64Series {
    fn new(values: Vec<f64>) -> F64Series {
        F64Series { values: into_le(values) }
    }

    fn bytes(&self) -> &[u8] {
        // SAFETY: any 8 bytes are valid u8s; the slice borrows the values' memory
        unsafe { std::slice::from_raw_parts(self.values.as_ptr().cast::<u8>(), self.values.len() * 8) }
    }
}

#[pymethods]
impl F64Series {
    /// The buffer protocol, read-only, one-dimensional bytes.
    unsafe fn __getbuffer__(slf: Bound<'_, Self>, view: *mut pyo3::ffi::Py_buffer, flags: std::os::raw::c_int) -> PyResult<()> {
        use pyo3::ffi;
        if view.is_null() {
            return Err(pyo3::exceptions::PyBufferError::new_err("the buffer view is null"));
        }
        if flags & ffi::PyBUF_WRITABLE == ffi::PyBUF_WRITABLE {
            return Err(pyo3::exceptions::PyBufferError::new_err("a result series is read-only"));
        }
        let data = slf.get().bytes();
        (*view).buf = data.as_ptr() as *mut std::os::raw::c_void;
        (*view).len = data.len() as isize;
        (*view).readonly = 1;
        (*view).itemsize = 1;
        (*view).format = if flags & ffi::PyBUF_FORMAT == ffi::PyBUF_FORMAT { c"B".as_ptr() as *mut std::os::raw::c_char } else { std::ptr::null_mut() };
        (*view).ndim = 1;
        (*view).shape = if flags & ffi::PyBUF_ND == ffi::PyBUF_ND { &mut (*view).len } else { std::ptr::null_mut() };
        (*view).strides = if flags & ffi::PyBUF_STRIDES == ffi::PyBUF_STRIDES { &mut (*view).itemsize } else { std::ptr::null_mut() };
        (*view).suboffsets = std::ptr::null_mut();
        (*view).internal = std::ptr::null_mut();
        // the view keeps the series alive
        (*view).obj = slf.into_any().into_ptr();
        Ok(())
    }

    unsafe fn __releasebuffer__(&self, _view: *mut pyo3::ffi::Py_buffer) {}

    fn __len__(&self) -> usize {
        self.values.len() * 8
    }

    /// Pickled as the bytes it holds.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (Bound<'py, PyBytes>,))> {
        Ok((py.get_type::<PyBytes>().into_any(), (PyBytes::new(py, self.bytes()),)))
    }
}

fn result_to_dict(py: Python<'_>, mut r: SimResult) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("car_names", &r.car_names)?;
    d.set_item("iface_names", &r.iface_names)?;
    d.set_item("elem_names", &r.elem_names)?;
    let js = |e: serde_json::Error| CouplerSimError::new_err(format!("internal error: cannot serialise the result: {e}"));
    d.set_item("summary_json", serde_json::to_string(&r.summary).map_err(js)?)?;
    d.set_item("stats_json", serde_json::to_string(&r.stats).map_err(js)?)?;
    d.set_item("events_json", serde_json::to_string(&r.events).map_err(js)?)?;
    for (k, v) in couplersim_core::result::SERIES.into_iter().zip(r.series_mut()) {
        d.set_item(k, Py::new(py, F64Series::new(std::mem::take(v)))?)?;
    }
    Ok(d)
}

/// simulate_json(model_json, options_json, progress=None) -> dict
///
/// Compile and simulate with the GIL released. `progress(t_s)` is called now and then with the
/// simulated time; returning False cancels the run (raises `Cancelled`). An exception raised by
/// the callback, or a signal such as Ctrl-C (KeyboardInterrupt), cancels the run and propagates.
#[pyfunction]
#[pyo3(signature = (model_json, options_json, progress=None))]
fn simulate_json<'py>(py: Python<'py>, model_json: &str, options_json: &str, progress: Option<PyObject>) -> PyResult<Bound<'py, PyDict>> {
    let spec: ModelSpec = parse(model_json, "").map_err(to_pyerr)?;
    let opts: Options = parse(options_json, "solver").map_err(to_pyerr)?;
    let mut callback_error: Option<PyErr> = None;
    let outcome = py.allow_threads(|| {
        catch_unwind(AssertUnwindSafe(|| {
            let model = Model::compile(&spec)?;
            // called every few hundred steps: take the GIL briefly to call the Python callback
            // and to deliver pending signals (Ctrl-C cancels a run with KeyboardInterrupt).
            // Without a callback, only every SIGNAL_CHECK: taking the GIL can wait for another
            // busy thread's switch interval.
            let mut last_check = std::time::Instant::now();
            let mut cb = |t: f64| -> bool {
                if progress.is_none() && last_check.elapsed() < SIGNAL_CHECK {
                    return true;
                }
                last_check = std::time::Instant::now();
                Python::with_gil(|py| {
                    let outcome = py.check_signals().and_then(|()| match &progress {
                        None => Ok(true),
                        // only an explicit False cancels (None, True, anything else: go on)
                        Some(f) => f.call1(py, (t,)).map(|ret| ret.bind(py).downcast::<PyBool>().map_or(true, |b| b.is_true())),
                    });
                    outcome.unwrap_or_else(|e| {
                        callback_error = Some(e);
                        false
                    })
                })
            };
            couplersim_core::simulate(&model, &opts, &mut cb)
        }))
    });
    match outcome {
        Err(p) => Err(internal(p)),
        Ok(Err(e)) => Err(match callback_error {
            Some(cb_err) => cb_err,
            None => to_pyerr(e),
        }),
        Ok(Ok(r)) => result_to_dict(py, r),
    }
}

/// The Python exception class name and its attributes for a core error (for batch entries).
fn error_entry<'py>(py: Python<'py>, err: SimError) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let e = to_pyerr(err);
    let value = e.value(py);
    d.set_item("error", value.get_type().name()?)?;
    d.set_item("message", value.str()?)?;
    d.set_item("exception", value)?;
    Ok(d)
}

/// What a worker of [`simulate_many_stream`] hands back for a run that did not fail: the whole
/// result, or (without `full`) the summary, statistics and events already as JSON text.
enum Finished {
    Full(Box<SimResult>),
    Texts([String; 3]),
}

/// simulate_many_stream(jobs, count, options_json, threads=0, full=False, on_result) -> None
///
/// Run the models of `jobs`, an iterable of `(index, model JSON text)` (`count` of them, at
/// most), with the same options on `threads` workers (0: one per core), the GIL released while
/// they run. The jobs are taken as they come, so a generator that writes each model's JSON does
/// so while the first runs go on. `on_result(index, entry)` is called on this thread (with the
/// GIL) for each run as it ends, in the order they end: with `full` the dict of `simulate_json`,
/// else only `summary_json`, `stats_json` and `events_json`; a run that fails gives
/// `{"error": <exception class name>, "message": ..., "exception": <the exception>}` and does
/// not stop the others. Ctrl-C, or an exception raised by `jobs` or `on_result`, cancels the
/// remaining runs and propagates once the workers have stopped.
#[pyfunction]
#[pyo3(signature = (jobs, count, options_json, threads=0, full=false, on_result=None))]
fn simulate_many_stream(py: Python<'_>, jobs: &Bound<'_, PyAny>, count: usize, options_json: &str, threads: usize, full: bool, on_result: Option<PyObject>) -> PyResult<()> {
    let opts: Options = parse(options_json, "solver").map_err(to_pyerr)?;
    let threads = couplersim_core::batch::workers(threads, count);
    let cancel = AtomicBool::new(false);
    // a few jobs wait for a worker: the next is ready when one is free
    let (to_workers, waiting) = mpsc::sync_channel::<(usize, String)>(2 * threads);
    let (done, finished) = mpsc::channel::<(usize, Result<Finished, SimError>)>();
    let finish = |i: usize, text: &str| -> Result<Finished, SimError> {
        let spec: ModelSpec = parse(text, &format!("models[{i}]"))?;
        // without `full`, the runs keep no time series (and evaluate no output samples)
        let r = couplersim_core::batch::run_one(&spec, &opts, full, &cancel)?;
        if full {
            return Ok(Finished::Full(Box::new(r)));
        }
        let js = |e: serde_json::Error| SimError::Internal { reason: format!("cannot serialise the result: {e}") };
        Ok(Finished::Texts([
            serde_json::to_string(&r.summary).map_err(js)?,
            serde_json::to_string(&r.stats).map_err(js)?,
            serde_json::to_string(&r.events).map_err(js)?,
        ]))
    };
    // (a panic in any of it is an error of that run only)
    let work = |i: usize, text: String| -> Result<Finished, SimError> {
        catch_unwind(AssertUnwindSafe(|| finish(i, &text))).unwrap_or_else(|p| Err(SimError::Internal { reason: panic_message(p) }))
    };
    let deliver = |py: Python<'_>, (i, outcome): (usize, Result<Finished, SimError>)| -> PyResult<()> {
        let entry = match outcome {
            Err(e) => error_entry(py, e)?,
            Ok(Finished::Full(r)) => result_to_dict(py, *r)?,
            Ok(Finished::Texts([summary, stats, events])) => {
                let d = PyDict::new(py);
                d.set_item("summary_json", summary)?;
                d.set_item("stats_json", stats)?;
                d.set_item("events_json", events)?;
                d
            }
        };
        match &on_result {
            Some(f) => f.call1(py, (i, entry)).map(|_| ()),
            None => Ok(()),
        }
    };
    let finished = std::sync::Mutex::new(finished);
    // the next outcome, waited for without the GIL: None when there is none within SIGNAL_CHECK
    let next_outcome = |py: Python<'_>| -> PyResult<Option<(usize, Result<Finished, SimError>)>> {
        match py.allow_threads(|| finished.lock().unwrap_or_else(|e| e.into_inner()).recv_timeout(SIGNAL_CHECK)) {
            Ok(o) => Ok(Some(o)),
            Err(mpsc::RecvTimeoutError::Timeout) => Ok(None),
            Err(mpsc::RecvTimeoutError::Disconnected) => Err(CouplerSimError::new_err("internal error: the batch workers stopped before every run had ended")),
        }
    };
    std::thread::scope(|s| {
        let workers = s.spawn(|| couplersim_core::batch::pool(waiting, done, threads, work));
        // feed the jobs and deliver the runs done meanwhile; waiting (for a free worker, for the
        // last runs) wakes every SIGNAL_CHECK for Ctrl-C
        let feed = || -> PyResult<()> {
            let mut pending = 0usize;
            for item in jobs.try_iter()? {
                let mut job: (usize, String) = item?.extract()?;
                while let Err(full) = to_workers.try_send(job) {
                    job = match full {
                        mpsc::TrySendError::Full(j) => j,
                        mpsc::TrySendError::Disconnected(_) => return Err(CouplerSimError::new_err("internal error: the batch workers have stopped")),
                    };
                    if let Some(o) = next_outcome(py)? {
                        pending -= 1;
                        deliver(py, o)?;
                    }
                    py.check_signals()?;
                }
                pending += 1;
                while let Ok(o) = finished.lock().unwrap_or_else(|e| e.into_inner()).try_recv() {
                    pending -= 1;
                    deliver(py, o)?;
                }
                py.check_signals()?;
            }
            drop(to_workers);
            while pending > 0 {
                if let Some(o) = next_outcome(py)? {
                    pending -= 1;
                    deliver(py, o)?;
                }
                py.check_signals()?;
            }
            Ok(())
        };
        let outcome = feed();
        if outcome.is_err() {
            cancel.store(true, Ordering::Relaxed);
        }
        // (the jobs' sender has gone with `feed`: the workers end once the runs they hold have)
        py.allow_threads(|| workers.join()).map_err(internal)?;
        outcome
    })
}

/// validate_json(model_json) -> None: compile the model only; raises ModelError when invalid.
#[pyfunction]
fn validate_json(py: Python<'_>, model_json: &str) -> PyResult<()> {
    let spec: ModelSpec = parse(model_json, "").map_err(to_pyerr)?;
    let outcome = py.allow_threads(|| catch_unwind(AssertUnwindSafe(|| Model::compile(&spec).map(|_| ()))));
    match outcome {
        Err(p) => Err(internal(p)),
        Ok(r) => r.map_err(to_pyerr),
    }
}

/// canonical_model_json(model_json) -> str: the model read by the core and written back in its
/// serde form (all defaults filled in). The Python package tests its own JSON against it.
#[pyfunction]
fn canonical_model_json(model_json: &str) -> PyResult<String> {
    let spec: ModelSpec = parse(model_json, "").map_err(to_pyerr)?;
    serde_json::to_string(&spec).map_err(|e| CouplerSimError::new_err(format!("internal error: cannot serialise the model: {e}")))
}

/// schema_version() -> str: version of the JSON model format.
#[pyfunction]
fn schema_version() -> &'static str {
    SCHEMA_VERSION
}

/// branch_names() -> dict[int, str]: names of the element regime codes in `elem_branch`.
#[pyfunction]
fn branch_names(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let d = PyDict::new(py);
    for code in 0..=12u8 {
        d.set_item(code, branch::name(code))?;
    }
    Ok(d)
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("CouplerSimError", py.get_type::<CouplerSimError>())?;
    m.add("ModelError", py.get_type::<ModelError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    m.add("Cancelled", py.get_type::<Cancelled>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate_json, m)?)?;
    m.add_function(wrap_pyfunction!(simulate_many_stream, m)?)?;
    m.add_function(wrap_pyfunction!(validate_json, m)?)?;
    m.add_function(wrap_pyfunction!(canonical_model_json, m)?)?;
    m.add_function(wrap_pyfunction!(schema_version, m)?)?;
    m.add_function(wrap_pyfunction!(branch_names, m)?)?;
    m.add_class::<F64Series>()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    //! Pure-Rust tests of the conversions (no Python interpreter needed).
    use super::*;

    fn invalid(e: SimError) -> (String, String) {
        match e {
            SimError::InvalidModel { path, reason } => (path, reason),
            other => panic!("expected InvalidModel, got {other:?}"),
        }
    }

    #[test]
    fn json_errors_name_the_path_and_position() {
        let text = r#"{"cars": [{"name": "a", "mass": "heavy"}], "interfaces": []}"#;
        let (path, reason) = invalid(parse::<ModelSpec>(text, "").unwrap_err());
        assert_eq!(path, "cars[0].mass");
        assert!(reason.contains("line 1 column"), "{reason}");
        let (path, _) = invalid(parse::<Options>(r#"{"t_end": "x"}"#, "solver").unwrap_err());
        assert_eq!(path, "solver.t_end");
        let (path, reason) = invalid(parse::<ModelSpec>("{not json", "").unwrap_err());
        assert_eq!(path, "(top level)");
        assert!(reason.contains("line 1 column 2"), "{reason}");
    }

    #[test]
    fn unknown_fields_are_rejected() {
        let text = r#"{"cars": [{"name": "a", "mass": 1.0, "colour": "red"}], "interfaces": []}"#;
        let (path, reason) = invalid(parse::<ModelSpec>(text, "").unwrap_err());
        assert!(path.starts_with("cars[0]"), "{path}");
        assert!(reason.contains("colour"), "{reason}");
    }

    #[test]
    fn buffers_are_little_endian_f64() {
        let s = F64Series::new(vec![1.0, -2.5]);
        let b = s.bytes();
        assert_eq!(b.len(), 16);
        assert_eq!(f64::from_le_bytes(b[..8].try_into().unwrap()), 1.0);
        assert_eq!(f64::from_le_bytes(b[8..16].try_into().unwrap()), -2.5);
    }

    #[test]
    fn panics_are_caught_with_their_message() {
        let p = catch_unwind(|| -> () { panic!("boom {}", 1) }).unwrap_err();
        assert_eq!(panic_message(p), "boom 1");
    }
}
