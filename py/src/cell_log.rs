//! `CellLog`: the flight recorder of a run on the cell (`cell_log.mcap`), ld-sched's
//! [`ld_sched::trace::CellLog`] for Python. The executor (`python -m ldcore.cell run`) calls
//! it from several threads: each call takes the writer's lock; after `close()` every call
//! fails.

use std::fs::File;
use std::io::BufWriter;
use std::path::PathBuf;
use std::sync::Mutex;

use ld_kin::{JOINTS, Joints};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

use crate::errors::sched_err;
use crate::kin::Cell;
use crate::sched::{parse_side, place};

type Writer = ld_sched::trace::CellLog<BufWriter<File>>;

/// The flight recorder writing `path` (`cell_log.mcap`) for the arms of `cell` (default:
/// `Cell.default()`): actual joint states, TCP poses, controller states and events, in
/// run.mcap's encodings (`/left/actual/joint_states`, … ; ld-sched's trace module lists the
/// topics). Times are seconds from the start of the run.
#[pyclass(frozen, module = "ldcore._ldcore", name = "CellLog")]
pub(crate) struct CellLog {
    path: PathBuf,
    inner: Mutex<Option<Writer>>,
}

/// Six finite numbers named `what`.
fn six(v: &[f64], what: &str) -> PyResult<[f64; JOINTS]> {
    let arr: [f64; JOINTS] = v.try_into().map_err(|_| {
        PyValueError::new_err(format!("{what} must hold 6 numbers, got {}", v.len()))
    })?;
    if !arr.iter().all(|x| x.is_finite()) {
        return Err(PyValueError::new_err(format!("non-finite {what}: {arr:?}")));
    }
    Ok(arr)
}

fn time(t_s: f64) -> PyResult<f64> {
    if t_s.is_finite() {
        Ok(t_s)
    } else {
        Err(PyValueError::new_err(format!("non-finite t_s: {t_s}")))
    }
}

impl CellLog {
    /// Runs `f` on the open writer; an error once closed.
    fn with(&self, f: impl FnOnce(&mut Writer) -> ld_sched::Result<()>) -> PyResult<()> {
        let mut guard = self
            .inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the flight recorder's lock is poisoned"))?;
        let w = guard
            .as_mut()
            .ok_or_else(|| PyRuntimeError::new_err(format!("{} is closed", self.path.display())))?;
        f(w).map_err(|e| sched_err(e, Some(&self.path)))
    }
}

#[pymethods]
impl CellLog {
    #[new]
    #[pyo3(signature = (path, cell=None))]
    fn new(py: Python<'_>, path: PathBuf, cell: Option<&Bound<'_, Cell>>) -> PyResult<Self> {
        let placement = place(py, cell)?;
        let file = File::create(&path).map_err(|e| {
            sched_err(
                ld_sched::SchedError::Write {
                    what: path.display().to_string(),
                    reason: e.to_string(),
                },
                Some(&path),
            )
        })?;
        let w = ld_sched::trace::CellLog::new(BufWriter::new(file), &placement)
            .map_err(|e| sched_err(e, Some(&path)))?;
        Ok(Self {
            path,
            inner: Mutex::new(Some(w)),
        })
    }

    /// The file written.
    #[getter]
    fn path(&self) -> PathBuf {
        self.path.clone()
    }

    /// `side`'s actual joints `q` (rad) and speeds `qd` (rad/s, if known) at `t_s`.
    #[pyo3(signature = (side, t_s, q, qd=None))]
    fn joint_state(&self, side: &str, t_s: f64, q: Vec<f64>, qd: Option<Vec<f64>>) -> PyResult<()> {
        let side = parse_side(side)?;
        let t_s = time(t_s)?;
        let q: Joints = six(&q, "q")?;
        let qd: Option<Joints> = qd.map(|v| six(&v, "qd")).transpose()?;
        self.with(|w| w.joint_state(side, t_s, &q, qd.as_ref()))
    }

    /// `side`'s actual TCP pose at `t_s` as the controller reports it (its base frame):
    /// `[x, y, z, rx, ry, rz]` (m, rotation vector in rad).
    fn tcp(&self, side: &str, t_s: f64, pose: Vec<f64>) -> PyResult<()> {
        let side = parse_side(side)?;
        let t_s = time(t_s)?;
        let pose = six(&pose, "pose")?;
        self.with(|w| w.tcp(side, t_s, &pose))
    }

    /// `side`'s robot mode, safety status and program state at `t_s`.
    fn state(
        &self,
        side: &str,
        t_s: f64,
        robot_mode: &str,
        safety_status: &str,
        program_state: &str,
    ) -> PyResult<()> {
        let side = parse_side(side)?;
        let t_s = time(t_s)?;
        self.with(|w| w.state(side, t_s, robot_mode, safety_status, program_state))
    }

    /// An event at `t_s`: a step, a window released, a fault (`FAULT…`, logged as an error).
    fn event(&self, t_s: f64, text: &str) -> PyResult<()> {
        let t_s = time(t_s)?;
        self.with(|w| w.event(t_s, text))
    }

    /// Ends the file (its summary and index); closing twice does nothing.
    fn close(&self) -> PyResult<()> {
        let mut guard = self
            .inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("the flight recorder's lock is poisoned"))?;
        match guard.take() {
            Some(w) => {
                let file = w.finish().map_err(|e| sched_err(e, Some(&self.path)))?;
                file.into_inner()
                    .map_err(|e| e.into_error())
                    .and_then(|f| f.sync_all())
                    .map_err(|e| {
                        sched_err(
                            ld_sched::SchedError::Write {
                                what: self.path.display().to_string(),
                                reason: e.to_string(),
                            },
                            Some(&self.path),
                        )
                    })
            }
            None => Ok(()),
        }
    }

    fn __enter__(slf: Py<Self>) -> Py<Self> {
        slf
    }

    #[pyo3(signature = (*_args))]
    fn __exit__(&self, _args: &Bound<'_, pyo3::types::PyTuple>) -> PyResult<bool> {
        self.close()?;
        Ok(false)
    }

    fn __repr__(&self) -> String {
        let open = self.inner.lock().map(|g| g.is_some()).unwrap_or(false);
        format!(
            "CellLog({:?}, {})",
            self.path.display().to_string(),
            if open { "open" } else { "closed" }
        )
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<CellLog>()
}
