//! `flexcrank._flexcrank`: the Python bindings of the flexcrank core (issue 21).
//!
//! Every function goes through the command layer the binary uses (`flexcrank::app`) or
//! the same core calls it makes, so that the numbers are the command line's to the bit.
//! Bad input raises `flexcrank.Error` (a `ValueError`) with the command line's one-line
//! message; nothing here prints or exits the process.

use flexcrank::app::{self, CommandError};
use flexcrank::experiment::LoadedExperiment;
use flexcrank::identify::design::RigTemplate;
use flexcrank::identify::Identification;
use flexcrank::problem::Problem as _;
use flexcrank::rig::Rig;
use numpy::prelude::*;
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc;
use std::sync::{Arc, Mutex};
use std::time::Duration;

create_exception!(
    _flexcrank,
    Error,
    pyo3::exceptions::PyValueError,
    "Bad input to flexcrank (a ValueError): the message is the command line's one line."
);

/// `repr(obj)` for messages.
fn repr(obj: &Bound<'_, PyAny>) -> String {
    obj.repr()
        .map_or_else(|_| "<object>".to_string(), |r| r.to_string())
}

fn err(e: impl std::fmt::Display) -> PyErr {
    Error::new_err(app::input_error(e).to_string())
}

fn cmd(e: CommandError) -> PyErr {
    Error::new_err(e.to_string())
}

/// A Python value as the TOML value of a rig table.
fn toml_value(obj: &Bound<'_, PyAny>) -> PyResult<toml::Value> {
    if obj.is_instance_of::<PyBool>() {
        return Ok(toml::Value::Boolean(obj.extract()?));
    }
    if obj.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(obj.extract()?));
    }
    if obj.is_instance_of::<PyFloat>() {
        return Ok(toml::Value::Float(obj.extract()?));
    }
    if obj.is_instance_of::<PyString>() {
        return Ok(toml::Value::String(obj.extract()?));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        return Ok(toml::Value::Table(toml_table(d)?));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let mut out = Vec::new();
        for item in obj.try_iter()? {
            out.push(toml_value(&item?)?);
        }
        return Ok(toml::Value::Array(out));
    }
    // numpy scalars and anything else float-like
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(toml::Value::Float(v));
    }
    Err(Error::new_err(format!(
        "rig value {}: must be a bool, int, float, str, list or dict",
        repr(obj)
    )))
}

fn toml_table(d: &Bound<'_, PyDict>) -> PyResult<toml::Table> {
    let mut t = toml::Table::new();
    for (k, v) in d.iter() {
        let key: String = k
            .extract()
            .map_err(|_| Error::new_err(format!("rig key {}: must be a str", repr(&k))))?;
        t.insert(key, toml_value(&v)?);
    }
    Ok(t)
}

/// `set` (a dict from dotted key to value, or None) as the command line's `--set`
/// assignments: floats are written exactly (shortest round trip), strings as they are.
fn overrides(set: Option<&Bound<'_, PyDict>>) -> PyResult<Vec<String>> {
    let mut out = Vec::new();
    if let Some(d) = set {
        for (k, v) in d.iter() {
            let key: String = k
                .extract()
                .map_err(|_| Error::new_err(format!("set key {}: must be a str", repr(&k))))?;
            out.push(format!("{key}={}", literal(&v)?));
        }
    }
    Ok(out)
}

fn literal(v: &Bound<'_, PyAny>) -> PyResult<String> {
    if v.is_instance_of::<PyString>() {
        return v.extract();
    }
    Ok(match toml_value(v)? {
        toml::Value::Float(f) => format!("{f:?}"),
        other => other.to_string(),
    })
}

/// What `rig` is: a path (str or os.PathLike naming a file), TOML text, or a dict.
enum RigSource {
    Path(PathBuf),
    Text(String),
}

fn rig_source(rig: &Bound<'_, PyAny>) -> PyResult<RigSource> {
    if let Ok(d) = rig.cast::<PyDict>() {
        let table = toml_table(d)?;
        let text = toml::to_string(&table).map_err(err)?;
        return Ok(RigSource::Text(text));
    }
    if let Ok(s) = rig.extract::<String>() {
        if !Path::new(&s).is_file() && (s.contains('\n') || s.contains('=')) {
            return Ok(RigSource::Text(s));
        }
        return Ok(RigSource::Path(PathBuf::from(s)));
    }
    if let Ok(p) = rig.extract::<PathBuf>() {
        return Ok(RigSource::Path(p));
    }
    Err(Error::new_err(format!(
        "rig {}: must be a path, a TOML string or a dict",
        repr(rig)
    )))
}

fn load_rig(rig: &Bound<'_, PyAny>, set: &[String]) -> PyResult<Rig> {
    match rig_source(rig)? {
        RigSource::Path(p) => Rig::load(&p, set).map_err(err),
        RigSource::Text(t) => Rig::from_toml_str(&t, set).map_err(err),
    }
}

/// A 1-D float array (numpy float64 array, or any sequence of floats) as a vector.
fn vec_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    if let Ok(a) = obj.extract::<PyReadonlyArray1<f64>>() {
        return Ok(a.as_array().to_vec());
    }
    obj.extract::<Vec<f64>>()
        .map_err(|_| Error::new_err(format!("{what}: must be a 1-D array of floats")))
}

fn path_of(obj: &Bound<'_, PyAny>) -> PyResult<PathBuf> {
    obj.extract::<PathBuf>()
        .map_err(|_| Error::new_err(format!("{}: must be a path", repr(obj))))
}

/// The rayon pool of a call's `threads` argument: None uses rayon's global pool (one
/// thread per core, or RAYON_NUM_THREADS); n builds a pool of n threads for this call.
fn pool(threads: Option<usize>) -> PyResult<Option<rayon::ThreadPool>> {
    match threads {
        None => Ok(None),
        Some(0) => Err(Error::new_err("threads = 0: must be at least 1")),
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map(Some)
            .map_err(err),
    }
}

/// Run `f` on `pool` (None: on the calling thread, with rayon's global pool).
fn on_pool<T: Send>(pool: Option<&rayon::ThreadPool>, f: impl FnOnce() -> T + Send) -> T {
    match pool {
        None => f(),
        Some(p) => p.install(f),
    }
}

/// How often the calling thread checks for Ctrl-C while the work runs on a worker.
const POLL: Duration = Duration::from_millis(20);

/// What a worker reports to the calling thread (for the `progress` callback).
enum Event {
    Batch {
        method: String,
        batch: u64,
        evaluations: u64,
        budget: u64,
        best: Option<(Vec<f64>, f64)>,
    },
    Run {
        finished: usize,
        total: usize,
        method: String,
        instance: String,
        seed: u64,
        evaluations: u64,
        best_error: f64,
        success: bool,
    },
}

impl Event {
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match self {
            Event::Batch {
                method,
                batch,
                evaluations,
                budget,
                best,
            } => {
                d.set_item("method", method)?;
                d.set_item("batch", batch)?;
                d.set_item("generation", batch - 1)?;
                d.set_item("evaluations", evaluations)?;
                d.set_item("budget", (*budget != u64::MAX).then_some(*budget))?;
                d.set_item("best_error", best.as_ref().map_or(f64::NAN, |b| b.1))?;
                match best {
                    Some((x, _)) => d.set_item("best", PyArray1::from_vec(py, x.clone()))?,
                    None => d.set_item("best", py.None())?,
                }
            }
            Event::Run {
                finished,
                total,
                method,
                instance,
                seed,
                evaluations,
                best_error,
                success,
            } => {
                d.set_item("finished", finished)?;
                d.set_item("total", total)?;
                d.set_item("method", method)?;
                d.set_item("instance", instance)?;
                d.set_item("seed", seed)?;
                d.set_item("evaluations", evaluations)?;
                d.set_item("best_error", best_error)?;
                d.set_item("success", success)?;
            }
        }
        Ok(d)
    }
}

/// The worker's side of [`drive`]: where to send progress events (only when someone
/// listens), and the flag that asks the work to stop. The calling thread knows the work
/// has ended when every copy of the link is dropped.
#[derive(Clone)]
struct Link {
    events: mpsc::Sender<Event>,
    listening: bool,
    stop: Arc<AtomicBool>,
}

impl Link {
    fn send(&self, event: impl FnOnce() -> Event) {
        if self.listening {
            let _ = self.events.send(event());
        }
    }
    fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }
}

/// Run `work` on a worker thread (the GIL released) while the calling thread, holding
/// the GIL, calls `progress` with each event the worker sends (in order, as dicts) and
/// checks for Ctrl-C every [`POLL`]. A KeyboardInterrupt, or an exception raised by
/// `progress`, asks the worker to stop (`Link::stop`), waits for it and is raised; the
/// worker's result is then discarded.
fn drive<T: Send>(
    py: Python<'_>,
    progress: Option<&Bound<'_, PyAny>>,
    work: impl FnOnce(Link) -> T + Send,
) -> PyResult<T> {
    let (tx, rx) = mpsc::channel::<Event>();
    let link = Link {
        events: tx,
        listening: progress.is_some(),
        stop: Arc::new(AtomicBool::new(false)),
    };
    let stop = Arc::clone(&link.stop);
    let rx = Mutex::new(rx);
    std::thread::scope(|s| {
        let worker = s.spawn(move || work(link));
        let fail = |e: PyErr| {
            stop.store(true, Ordering::Relaxed);
            e
        };
        let outcome = (|| -> PyResult<()> {
            loop {
                let got = py.detach(|| {
                    let rx = rx.lock().expect("the receiver is not poisoned");
                    if worker.is_finished() {
                        // Everything the worker sent is queued: deliver it, then end.
                        rx.try_recv()
                            .map_err(|_| mpsc::RecvTimeoutError::Disconnected)
                    } else {
                        rx.recv_timeout(POLL)
                    }
                });
                match got {
                    Ok(event) => {
                        if let Some(f) = progress {
                            let info = event.to_dict(py).map_err(fail)?;
                            f.call1((info,)).map_err(fail)?;
                        }
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => return Ok(()),
                }
                py.check_signals().map_err(fail)?;
            }
        })();
        let joined = py.detach(|| worker.join());
        outcome?;
        joined.map_err(|_| Error::new_err("the work panicked"))
    })
}

/// simulate(rig, set=None) -> dict[str, numpy.ndarray]
///
/// The trajectory of `flexcrank simulate RIG --set ...`: one float64 array per CSV
/// column, in the CSV's order, with the CSV's values to the bit. `rig` is a path, a
/// TOML string or a dict; `set` a dict of `--set` overrides (dotted key -> value).
#[pyfunction]
#[pyo3(signature = (rig, set=None))]
fn simulate<'py>(
    py: Python<'py>,
    rig: &Bound<'py, PyAny>,
    set: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let set = overrides(set)?;
    let rig = load_rig(rig, &set)?;
    let (header, rows) = py
        .detach(|| {
            app::simulate_rig(&rig).map(|traj| {
                (
                    flexcrank::io::trajectory_header(&rig),
                    flexcrank::io::trajectory_rows(&traj),
                )
            })
        })
        .map_err(cmd)?;
    let out = PyDict::new(py);
    for (j, name) in header.iter().enumerate() {
        let col: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        out.set_item(name, PyArray1::from_vec(py, col))?;
    }
    Ok(out)
}

/// responses(rig, designs, set=None, threads=None) -> numpy.ndarray
///
/// The mid-span deflection w_mid (m) of many designs of one rig: a (designs x samples)
/// float64 array whose row i is, to the bit, the `w_mid` column of
/// `simulate(rig, set | {key: designs[key][i] for key in designs})`. `designs` maps rig
/// keys (e.g. "crank.length", SI) to 1-D arrays of one length. Each design's rig is
/// built, health-checked (the command line's checks) and simulated in the vector lanes,
/// in parallel (`threads` threads; default all) with the GIL released, and its row
/// written straight into the result; Ctrl-C stops the designs not yet started. A
/// design that cannot be simulated raises flexcrank.Error `design i: <message>`, for
/// the first such design by index (for any thread count).
#[pyfunction]
#[pyo3(signature = (rig, designs, set=None, threads=None))]
fn responses<'py>(
    py: Python<'py>,
    rig: &Bound<'py, PyAny>,
    designs: &Bound<'py, PyDict>,
    set: Option<&Bound<'py, PyDict>>,
    threads: Option<usize>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let set = overrides(set)?;
    let base = load_rig(rig, &set)?;
    let mut keys: Vec<Vec<String>> = Vec::new();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for (k, v) in designs.iter() {
        let key: String = k
            .extract()
            .map_err(|_| Error::new_err(format!("design key {}: must be a str", repr(&k))))?;
        let col = vec_of(&v, &format!("designs[{key:?}]"))?;
        keys.push(key.split('.').map(str::to_string).collect());
        cols.push(col);
    }
    let n = cols.first().map_or(0, Vec::len);
    if let Some((i, c)) = cols.iter().enumerate().find(|(_, c)| c.len() != n) {
        return Err(Error::new_err(format!(
            "designs[{:?}]: {} values, the first key has {n}: every array must have one value per design",
            keys[i].join("."),
            c.len()
        )));
    }
    let template = RigTemplate::new(&base).map_err(err)?;
    let samples = flexcrank::mechanism::Simulator::new(&base).times.len();
    let rows: Vec<Vec<f64>> = (0..n)
        .map(|i| cols.iter().map(|c| c[i]).collect())
        .collect();
    let xs: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
    let pool = pool(threads)?;
    // One parallel pass on the pool, on a worker thread, with the GIL released: each
    // design's rig is built, health-checked and simulated and its row written straight
    // into the result array. The calling thread checks for Ctrl-C every POLL and then
    // sets the pass's stop flag, which every batch of designs checks before it starts.
    let arr = PyArray2::<f64>::zeros(py, [n, samples], false);
    let got = {
        let mut rw = arr.readwrite();
        let out = rw.as_slice_mut().map_err(err)?;
        let (template, keys, xs) = (&template, &keys, &xs);
        drive(py, None, move |link| {
            on_pool(pool.as_ref(), || {
                template.responses_until(keys, xs, "w_mid", out, &link.stop)
            })
        })?
    };
    if let Some((i, Err(e))) = got.into_iter().enumerate().find(|(_, r)| r.is_err()) {
        return Err(Error::new_err(format!(
            "design {i}: {}",
            app::input_error(e)
        )));
    }
    Ok(arr)
}

/// Problem(experiment)
///
/// The identification problem of an experiment file (what `flexcrank synth` solves):
/// design vector x in SI units in the order of `.keys`; `.residuals(x)` the weighted
/// residuals whose RMS is `.cost(x)` (paper eq. 7), so that
/// `scipy.optimize.least_squares(p.residuals, x0, bounds=p.bounds)` works as it is.
#[pyclass(module = "flexcrank", frozen)]
struct Problem {
    inner: Identification,
    keys: Vec<String>,
    reference: Option<Vec<f64>>,
    initial: Option<Vec<Vec<f64>>>,
    evaluations: AtomicU64,
}

impl Problem {
    fn design<'a>(&self, x: &'a [f64]) -> PyResult<&'a [f64]> {
        if x.len() != self.keys.len() {
            return Err(Error::new_err(format!(
                "x: {} values, the problem has {} design variables ({})",
                x.len(),
                self.keys.len(),
                self.keys.join(", ")
            )));
        }
        Ok(x)
    }
}

#[pymethods]
impl Problem {
    #[new]
    fn new(experiment: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path = path_of(experiment)?;
        let exp = LoadedExperiment::load(&path, &[]).map_err(err)?;
        let (_, inner) = flexcrank::experiment::studies::synth::problem_for(&exp).map_err(err)?;
        Ok(Self {
            keys: exp
                .experiment
                .keys()
                .iter()
                .map(|k| k.to_string())
                .collect(),
            reference: exp.experiment.reference(),
            initial: exp.experiment.initial_chromosomes(),
            inner,
            evaluations: AtomicU64::new(0),
        })
    }

    /// The design keys (rig fields), in the order of x.
    #[getter]
    fn keys(&self) -> Vec<String> {
        self.keys.clone()
    }

    /// The box bounds (SI) as the (lower, upper) pair of arrays SciPy takes.
    #[getter]
    fn bounds<'py>(
        &self,
        py: Python<'py>,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let b = self.inner.bounds();
        (
            PyArray1::from_vec(py, b.iter().map(|b| b.lower).collect()),
            PyArray1::from_vec(py, b.iter().map(|b| b.upper).collect()),
        )
    }

    /// The reference design (SI), or None when the experiment has none.
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.reference
            .as_ref()
            .map(|r| PyArray1::from_vec(py, r.clone()))
    }

    /// The experiment's initial designs (SI, one row per design), or None.
    #[getter]
    fn initial<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyArray2<f64>>>> {
        match &self.initial {
            None => Ok(None),
            Some(rows) => Ok(Some(PyArray2::from_vec2(py, rows).map_err(err)?)),
        }
    }

    /// Simulations run by this problem so far (one per design evaluated).
    #[getter]
    fn evaluations(&self) -> u64 {
        self.evaluations.load(Ordering::Relaxed)
    }

    /// The weighted residuals r(x) (one simulation); raises flexcrank.Error when the
    /// design cannot be simulated.
    fn residuals<'py>(
        &self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let x = vec_of(x, "x")?;
        let x = self.design(&x)?;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        let r = py.detach(|| self.inner.residuals(x)).map_err(err)?;
        Ok(PyArray1::from_vec(py, r))
    }

    /// The cost sqrt(mean(r(x)^2)) (paper eq. 7; one simulation).
    fn cost(&self, py: Python<'_>, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let x = vec_of(x, "x")?;
        let x = self.design(&x)?;
        self.evaluations.fetch_add(1, Ordering::Relaxed);
        py.detach(|| self.inner.cost(x)).map_err(err)
    }

    /// residuals_batch(X, threads=None) -> numpy.ndarray
    ///
    /// The residuals of every row of X (designs x variables), simulated in the vector
    /// lanes and in parallel with the GIL released (`threads` threads; default rayon's
    /// global pool, one per core): a (designs x residuals) array, each row to the bit
    /// `.residuals(X[i])` for any thread count; rows of designs that cannot be simulated
    /// are NaN.
    #[pyo3(signature = (xs, threads=None))]
    fn residuals_batch<'py>(
        &self,
        py: Python<'py>,
        xs: &Bound<'py, PyAny>,
        threads: Option<usize>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = match xs.extract::<PyReadonlyArray2<f64>>() {
            Ok(a) => a.as_array().outer_iter().map(|r| r.to_vec()).collect(),
            Err(_) => xs.extract::<Vec<Vec<f64>>>().map_err(|_| {
                Error::new_err("X: must be a 2-D array of floats (designs x variables)")
            })?,
        };
        for r in &rows {
            self.design(r)?;
        }
        let pool = pool(threads)?;
        let refs: Vec<&[f64]> = rows.iter().map(Vec::as_slice).collect();
        self.evaluations
            .fetch_add(rows.len() as u64, Ordering::Relaxed);
        let inner = &self.inner;
        let got = py.detach(|| {
            on_pool(pool.as_ref(), || {
                flexcrank::problem::par_batches(
                    &refs,
                    inner.batch_width(),
                    |chunk| inner.residuals_batch(chunk),
                    || Err(flexcrank::problem::CostError::no_outcome()),
                )
            })
        });
        let m = got
            .iter()
            .find_map(|r| r.as_ref().ok().map(Vec::len))
            .unwrap_or(0);
        let out: Vec<Vec<f64>> = got
            .into_iter()
            .map(|r| r.unwrap_or_else(|_| vec![f64::NAN; m]))
            .collect();
        if out.is_empty() {
            return Ok(PyArray2::zeros(py, [0, m], false));
        }
        PyArray2::from_vec2(py, &out).map_err(err)
    }

    fn __repr__(&self) -> String {
        format!("flexcrank.Problem(keys={:?})", self.keys)
    }
}

/// synth(experiment, seed=None, method=None, budget=None, threads=None, progress=None) -> dict
///
/// `flexcrank synth EXPERIMENT --seed SEED` without its result folder: the dict that
/// `summary.json` holds. `method` and `budget` set the experiment's
/// `optimizer.method` and `optimizer.budget`; `threads` the threads that simulate
/// (default rayon's global pool; the result is the same for any count).
///
/// `progress`, if given, is called as `progress(info)` after every batch of designs
/// the method evaluated (a GA generation, a simplex step, ...), in order, on the calling
/// thread with the GIL held; `info` is a dict: `method`, `batch` (1-based), `generation`
/// (batch - 1: for the GA and the other population methods the generation, 0 the initial
/// population), `evaluations` (simulations so far), `budget` (None when the method has
/// none, as the paper's GA), `best_error` (the best cost so far, RMS in m) and `best`
/// (its design, SI, in the order of the keys). An exception raised by `progress` stops
/// the run and is raised here; so is KeyboardInterrupt (Ctrl-C is checked every 20 ms,
/// and the run stops after its current batch). Nothing is printed.
#[pyfunction]
#[pyo3(signature = (experiment, seed=None, method=None, budget=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn synth<'py>(
    py: Python<'py>,
    experiment: &Bound<'py, PyAny>,
    seed: Option<u64>,
    method: Option<String>,
    budget: Option<u64>,
    threads: Option<usize>,
    progress: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let path = path_of(experiment)?;
    let mut set = Vec::new();
    if let Some(m) = method {
        set.push(format!("optimizer.method={}", toml::Value::String(m)));
    }
    if let Some(b) = budget {
        set.push(format!("optimizer.budget={b}"));
    }
    let pool = pool(threads)?;
    let progress = progress.filter(|p| !p.is_none());
    let json = drive(py, progress, |link| {
        on_pool(pool.as_ref(), || -> Result<String, CommandError> {
            let exp = LoadedExperiment::load(&path, &set).map_err(app::input_error)?;
            let seed = seed.unwrap_or(exp.experiment.seed);
            let (rig, problem) = flexcrank::experiment::studies::synth::problem_for(&exp)
                .map_err(app::input_error)?;
            let method = exp.experiment.method().to_string();
            let watch = std::rc::Rc::new(move |b: &flexcrank::solve::BatchRecord<'_>| {
                link.send(|| Event::Batch {
                    method: method.clone(),
                    batch: b.batch,
                    evaluations: b.evaluations,
                    budget: b.budget,
                    best: b.best.map(|(x, c)| (x.to_vec(), c)),
                });
                !link.stopped()
            });
            let mut quiet = flexcrank::solve::ga::NoopObserver;
            let (_, summary) = flexcrank::solve::watched(watch, || {
                app::synth_run(&exp, &rig, &problem, seed, &mut quiet)
            })?;
            serde_json::to_string(&summary).map_err(app::input_error)
        })
    })?
    .map_err(cmd)?;
    py.import("json")?.call_method1("loads", (json,))
}

/// compare_csv(experiment, methods=None, budget=None, seeds=None, threads=None, progress=None) -> str
///
/// `flexcrank compare EXPERIMENT --methods M --budget B --seeds S` without its result
/// folder: the text of `runs.csv` (`flexcrank.compare` parses it into columns). Runs in
/// parallel on `threads` threads (default rayon's global pool; the rows are the same for
/// any count). `progress(info)` is called on the calling thread after every finished
/// run (see `flexcrank.compare`). Ctrl-C, or an exception raised by `progress`, stops
/// the comparison (the runs under way spend their budget without simulating) and is
/// raised within a fraction of a second.
#[pyfunction]
#[pyo3(signature = (experiment, methods=None, budget=None, seeds=None, threads=None, progress=None))]
#[allow(clippy::too_many_arguments)]
fn compare_csv(
    py: Python<'_>,
    experiment: &Bound<'_, PyAny>,
    methods: Option<&Bound<'_, PyAny>>,
    budget: Option<u64>,
    seeds: Option<u64>,
    threads: Option<usize>,
    progress: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let path = path_of(experiment)?;
    let methods: Option<String> = match methods {
        None => None,
        Some(m) => match m.extract::<String>() {
            Ok(s) => Some(s),
            Err(_) => Some(m.extract::<Vec<String>>()?.join(",")),
        },
    };
    let budget = budget.unwrap_or(1000);
    let seeds = seeds.unwrap_or(20);
    let pool = pool(threads)?;
    let progress = progress.filter(|p| !p.is_none());
    let c = drive(py, progress, |link| {
        // Called on the pool's threads as the runs finish (an mpsc sender is Sync).
        let on_run = |done: flexcrank::experiment::compare::RunDone<'_>| {
            link.send(|| Event::Run {
                finished: done.finished,
                total: done.total,
                method: done.run.method.clone(),
                instance: done.run.instance.clone(),
                seed: done.run.seed,
                evaluations: done.run.evaluations,
                best_error: done.run.best_error,
                success: done.run.success,
            });
        };
        let stop = || link.stopped();
        on_pool(pool.as_ref(), || {
            app::compare_runs_watched(&path, methods.as_deref(), budget, seeds, &on_run, &stop)
        })
    })?
    .map_err(cmd)?;
    String::from_utf8(c.runs_csv()).map_err(err)
}

#[pymodule]
fn _flexcrank(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("Error", m.py().get_type::<Error>())?;
    m.add(
        "METHODS",
        PyTuple::new(m.py(), flexcrank::solve::METHODS.iter().map(|x| x.name))?,
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(responses, m)?)?;
    m.add_function(wrap_pyfunction!(synth, m)?)?;
    m.add_function(wrap_pyfunction!(compare_csv, m)?)?;
    m.add_class::<Problem>()?;
    Ok(())
}
