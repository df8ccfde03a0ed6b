//! Dual-arm scheduling (ld-sched): `schedule(plan, cell=None, **params)` → [`Schedule`]
//! (summary, per-stroke arrays, per-arm [`ArmTimeline`]s of joint samples, run.mcap,
//! URScript, the executor's programs), the same run `ld-cli run` makes; and
//! `read_run_programs(run_dir, cell=None)`, the executor's programs a run folder holds; and
//! `body_distance(left_q, right_q, cell=None)`, how far apart the arms' bodies are; and
//! `urscript_resume(part_text, window, actual_q, cell=None)`, the scripts route's resume
//! inside a part.
//!
//! The parameters are `ld_sched::RunParams` flattened, with the same names and defaults:
//! `centre_band_mm`, `clearance_mm` (scheduler), `arm_margin_mm`, `table_margin_mm`,
//! `sample_interval_s`, `table_z_m` (verification), `max_rounds`, `single_arm`, `arms`.

use std::path::PathBuf;

use ld_core::atomic::write_bytes;
use ld_kin::{JOINTS, Placement, Side};
use ld_sched::body::ArmsDistance;
use ld_sched::program::activity_name;
use ld_sched::program_files::PROGRAMS_DIR;
use ld_sched::timeline::{Activity, ArmTimeline as ArmSegments, SampleTimes};
use ld_sched::trace::{TraceParams, run_mcap_bytes};
use ld_sched::urscript::{RunId, SyncTarget};
use ld_sched::{ProgramFiles, Run, RunOverrides, RunParams};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyBytes, PyDict, PyTuple};

use crate::convert::{array_from_vec, read_only, to_py};
use crate::errors::{core_err, kin_err, kin_input, sched_err, sched_param};
use crate::kin::{Cell, Floats, joint_rows_of};
use crate::plan_class::Plan;

/// Sample interval of `Schedule.left` / `Schedule.right` (s): run.mcap's default 20 Hz.
const DEFAULT_DT_S: f64 = 0.05;

/// At most this many joint samples per arm from `Schedule.sample`.
const MAX_SAMPLES: usize = 10_000_000;

/// The parameters as `schedule` takes them (every one set), as a dict.
fn params_dict<'py>(py: Python<'py>, p: &RunParams) -> PyResult<Bound<'py, PyDict>> {
    let d = pythonize::pythonize(py, &RunOverrides::from(p))?;
    Ok(d.cast_into::<PyDict>()?)
}

pub(crate) fn parse_side(side: &str) -> PyResult<Side> {
    match side {
        "left" => Ok(Side::Left),
        "right" => Ok(Side::Right),
        _ => Err(PyValueError::new_err(format!(
            "side must be 'left' or 'right', got {side:?}"
        ))),
    }
}

fn index_or_minus_one(v: Option<usize>) -> i64 {
    v.and_then(|i| i64::try_from(i).ok()).unwrap_or(-1)
}

/// Joint states (T × 6) and world pen-tip positions (T × 3) of one arm at `times`.
fn sample_arm(
    arm: &ArmSegments,
    placement: &Placement,
    times: &SampleTimes,
) -> (Vec<f64>, Vec<f64>) {
    let pa = placement.arm(arm.side);
    let mut q = Vec::with_capacity(times.count * JOINTS);
    let mut tip = Vec::with_capacity(times.count * 3);
    let mut cursor = arm.cursor();
    for t in times.iter() {
        let qt = cursor.q(t);
        q.extend_from_slice(&qt);
        let p = pa.world_from_tip(&qt).translation.vector;
        tip.extend_from_slice(&[p.x, p.y, p.z]);
    }
    (q, tip)
}

/// One arm's part of a schedule: its segments (waits, pen changes, travels, strokes,
/// retreats, the way home) and its joint states sampled every `dt_s` from 0 to the makespan
/// of the run (both arms on the same times). Immutable; its arrays are read-only.
#[pyclass(frozen, module = "ldcore._ldcore", name = "ArmTimeline")]
pub(crate) struct ArmTimeline {
    side: Side,
    dt_s: f64,
    end_s: f64,
    pen_changes: usize,
    retreats: usize,
    times_s: Py<PyArray1<f64>>,
    q: Py<PyArray2<f64>>,
    tip_m: Py<PyArray2<f64>>,
    segment_start_s: Py<PyArray1<f64>>,
    segment_end_s: Py<PyArray1<f64>>,
    segment_activity: Vec<&'static str>,
    segment_stroke: Py<PyArray1<i64>>,
    segment_color: Py<PyArray1<i64>>,
    strokes: Py<PyArray1<i64>>,
}

impl ArmTimeline {
    fn build(
        py: Python<'_>,
        sched: &Schedule,
        side: Side,
        dt_s: f64,
        times: &[f64],
        q: Vec<f64>,
        tip: Vec<f64>,
    ) -> PyResult<Self> {
        let arm = sched.run.schedule.timeline.arm(side);
        let segs = &arm.segments;
        let ro1f = |v: Vec<f64>| -> PyResult<Py<PyArray1<f64>>> {
            Ok(read_only(array_from_vec(py, v.len(), v)?)?.unbind())
        };
        let ro1i = |v: Vec<i64>| -> PyResult<Py<PyArray1<i64>>> {
            Ok(read_only(array_from_vec(py, v.len(), v)?)?.unbind())
        };
        let strokes: Vec<i64> = segs
            .iter()
            .filter_map(|s| match s.activity {
                Activity::Stroke { stroke } => Some(index_or_minus_one(Some(stroke))),
                _ => None,
            })
            .collect();
        Ok(Self {
            side,
            dt_s,
            end_s: arm.end_s(),
            pen_changes: sched.run.schedule.pen_changes[side],
            retreats: sched.run.schedule.retreats[side],
            times_s: ro1f(times.to_vec())?,
            q: read_only(array_from_vec(py, (times.len(), JOINTS), q)?)?.unbind(),
            tip_m: read_only(array_from_vec(py, (times.len(), 3), tip)?)?.unbind(),
            segment_start_s: ro1f(segs.iter().map(|s| s.t0_s).collect())?,
            segment_end_s: ro1f(segs.iter().map(|s| s.t1_s()).collect())?,
            segment_activity: segs.iter().map(|s| activity_name(&s.activity)).collect(),
            segment_stroke: ro1i(
                segs.iter()
                    .map(|s| index_or_minus_one(s.activity.stroke()))
                    .collect(),
            )?,
            segment_color: ro1i(
                segs.iter()
                    .map(|s| match s.activity {
                        Activity::Rack { color, .. } => index_or_minus_one(Some(color)),
                        _ => -1,
                    })
                    .collect(),
            )?,
            strokes: ro1i(strokes)?,
        })
    }
}

#[pymethods]
impl ArmTimeline {
    /// `"left"` or `"right"`.
    #[getter]
    fn side(&self) -> &'static str {
        self.side.name()
    }

    /// Interval of the joint samples (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// When this arm is done, back home (s).
    #[getter]
    fn end_s(&self) -> f64 {
        self.end_s
    }

    /// Pens this arm picks.
    #[getter]
    fn pen_changes(&self) -> usize {
        self.pen_changes
    }

    /// Moves out of the other arm's way.
    #[getter]
    fn retreats(&self) -> usize {
        self.retreats
    }

    /// Sample times (T,), s: 0, dt, 2 dt, …, the run's makespan.
    #[getter]
    fn times_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.times_s.bind(py).clone()
    }

    /// Joint states at `times_s` (T, 6), rad.
    #[getter]
    fn q<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.q.bind(py).clone()
    }

    /// Pen-tip positions at `times_s` in the world frame (T, 3), m.
    #[getter]
    fn tip_m<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.tip_m.bind(py).clone()
    }

    /// Start of each segment (S,), s.
    #[getter]
    fn segment_start_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.segment_start_s.bind(py).clone()
    }

    /// End of each segment (S,), s.
    #[getter]
    fn segment_end_s<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        self.segment_end_s.bind(py).clone()
    }

    /// What each segment is: `wait`, `rack_to_slot`, `rack_place`, `rack_pick`,
    /// `rack_lift`, `travel` (pen up to a stroke), `stroke`, `retreat` or `home`.
    #[getter]
    fn segment_activity(&self) -> Vec<&'static str> {
        self.segment_activity.clone()
    }

    /// The stroke of each `travel` / `stroke` segment (S,), −1 for the others.
    #[getter]
    fn segment_stroke<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.segment_stroke.bind(py).clone()
    }

    /// The rack slot (colour) of each `rack_*` segment (S,), −1 for the others.
    #[getter]
    fn segment_color<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.segment_color.bind(py).clone()
    }

    /// The strokes this arm draws, in the order it draws them (plan indices).
    #[getter]
    fn strokes<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<i64>> {
        self.strokes.bind(py).clone()
    }

    fn __repr__(&self, py: Python<'_>) -> String {
        format!(
            "ArmTimeline({:?}, {} strokes, {} segments, {} samples every {} s, ends at {:.3} s)",
            self.side.name(),
            self.strokes.bind(py).len().unwrap_or(0),
            self.segment_activity.len(),
            self.times_s.bind(py).len().unwrap_or(0),
            self.dt_s,
            self.end_s
        )
    }
}

/// A verified two-arm run of a plan (what `ld-cli run` makes): the summary, per-stroke
/// arrays, both arms' timelines, run.mcap and the URScript programs. Immutable.
#[pyclass(frozen, module = "ldcore._ldcore", name = "Schedule")]
pub(crate) struct Schedule {
    plan: Py<Plan>,
    placement: Placement,
    params: RunParams,
    run: Run,
    arms: PyOnceLock<(Py<ArmTimeline>, Py<ArmTimeline>)>,
    /// The run id of this schedule's scripts when none is given (random, drawn once).
    run_id: std::sync::OnceLock<RunId>,
}

impl Schedule {
    fn sampled(&self, py: Python<'_>, dt_s: f64) -> PyResult<(ArmTimeline, ArmTimeline)> {
        ld_kin::check::positive("dt_s", dt_s).map_err(|e| sched_err(e.into(), None))?;
        let makespan = self.run.schedule.timeline.makespan_s();
        if makespan / dt_s >= MAX_SAMPLES as f64 {
            return Err(sched_param(
                "dt_s",
                format!(
                    "{dt_s} s would make more than {MAX_SAMPLES} samples of a {makespan:.1} s run"
                ),
            ));
        }
        let timeline = &self.run.schedule.timeline;
        let placement = &self.placement;
        let (times, l, r) = py.detach(|| {
            let times = timeline.sample_times(dt_s);
            let l = sample_arm(timeline.arm(Side::Left), placement, &times);
            let r = sample_arm(timeline.arm(Side::Right), placement, &times);
            (times.iter().collect::<Vec<f64>>(), l, r)
        });
        Ok((
            ArmTimeline::build(py, self, Side::Left, dt_s, &times, l.0, l.1)?,
            ArmTimeline::build(py, self, Side::Right, dt_s, &times, r.0, r.1)?,
        ))
    }

    /// The scripts' coordinator address and run id from the optional arguments (default: the
    /// built-in address, and one random id per schedule).
    fn sync_and_run_id(
        &self,
        sync: Option<&str>,
        run_id: Option<&str>,
    ) -> PyResult<(SyncTarget, RunId)> {
        let target = match sync {
            None => SyncTarget::default(),
            Some(s) => s
                .parse::<SyncTarget>()
                .map_err(|e: String| sched_param("sync", e))?,
        };
        let run_id = match run_id {
            None => *self.run_id.get_or_init(RunId::random),
            Some(s) => s
                .parse::<RunId>()
                .map_err(|e: String| sched_param("run_id", e))?,
        };
        Ok((target, run_id))
    }

    fn arms(&self, py: Python<'_>) -> PyResult<&(Py<ArmTimeline>, Py<ArmTimeline>)> {
        self.arms.get_or_try_init(py, || {
            let (l, r) = self.sampled(py, DEFAULT_DT_S)?;
            Ok((Py::new(py, l)?, Py::new(py, r)?))
        })
    }
}

#[pymethods]
impl Schedule {
    /// The plan scheduled.
    #[getter]
    fn plan(&self, py: Python<'_>) -> Py<Plan> {
        self.plan.clone_ref(py)
    }

    /// The cell it was scheduled on.
    #[getter]
    fn cell(&self) -> Cell {
        Cell {
            inner: self.placement.cell().clone(),
        }
    }

    /// The parameters used (every one, defaults filled in), as `schedule` takes them.
    #[getter]
    fn params<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        params_dict(py, &self.params)
    }

    /// The run summary, as `ld-cli run --json` prints it (without the CLI's file paths,
    /// timings and plan summary): `arms` (`both`, or the arm that drew alone), `makespan_s`,
    /// `two_arm_makespan_s`, `single_arm_makespan_s` (`None` with `single_arm=False`),
    /// `single_arm_method`, `makespan_ratio`, `strokes`, `shared_strokes`,
    /// `serialised_strokes`, `rounds`, `pen_changes`, `retreats`, `pen_up_travel_mm`,
    /// `pen_down_mm`, `wait_s`, `time_s` (per arm: `{"left": …, "right": …}`; `time_s` by
    /// activity), `min_separation`,
    /// `arm_margin_mm`, `min_table_clearance`, `min_canvas_clearance`, `verified_samples`,
    /// `sample_interval_s`, `max_joint_speed`.
    #[getter]
    fn summary<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.run.summary)
    }

    /// When the later arm is done (s).
    #[getter]
    fn makespan_s(&self) -> f64 {
        self.run.summary.makespan_s
    }

    /// The closest approach of the two arms over the verified run: `distance_mm` (surface
    /// to surface), `margin_mm` (required), `time_s`, `between` (the two shapes),
    /// `point_m` (world, midway between the closest points), and per arm (`left`, `right`)
    /// its joint state `q` (6,), `activity` and `stroke` (or `None`) at that time.
    #[getter]
    fn min_separation<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = &self.run.summary;
        let m = &s.min_separation;
        let d = PyDict::new(py);
        d.set_item("distance_mm", m.distance_mm)?;
        d.set_item("margin_mm", s.arm_margin_mm)?;
        d.set_item("time_s", m.time_s)?;
        d.set_item("between", &m.between)?;
        d.set_item("point_m", PyTuple::new(py, m.point_m)?)?;
        for side in Side::BOTH {
            let arm = self.run.schedule.timeline.arm(side);
            let a = PyDict::new(py);
            a.set_item(
                "q",
                array_from_vec(py, JOINTS, arm.q_at(m.time_s).to_vec())?,
            )?;
            let seg = arm.segment_at(m.time_s).and_then(|i| arm.segments.get(i));
            a.set_item("activity", seg.map(|s| activity_name(&s.activity)))?;
            a.set_item("stroke", seg.and_then(|s| s.activity.stroke()))?;
            d.set_item(side.name(), a)?;
        }
        Ok(d)
    }

    /// Which arm draws each stroke (N,): 0 = left, 1 = right.
    #[getter]
    fn stroke_arm<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        let a = &self.run.schedule.assignments;
        let v: Vec<u8> = a.iter().map(|a| a.side.index() as u8).collect();
        array_from_vec(py, v.len(), v)
    }

    /// Whether each stroke (N,) is shared: drawn while the other arm stands still (it
    /// touches the centre band, or verification serialised it).
    #[getter]
    fn stroke_shared<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        let v: Vec<bool> = self
            .run
            .schedule
            .assignments
            .iter()
            .map(|a| a.shared)
            .collect();
        array_from_vec(py, v.len(), v)
    }

    /// Start of each stroke's drawing motion (descend, approach, draw, lift) (N,), s.
    #[getter]
    fn stroke_start_s<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v: Vec<f64> = self
            .run
            .schedule
            .stroke_times_s
            .iter()
            .map(|t| t.start_s)
            .collect();
        array_from_vec(py, v.len(), v)
    }

    /// End of each stroke's drawing motion (N,), s.
    #[getter]
    fn stroke_end_s<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v: Vec<f64> = self
            .run
            .schedule
            .stroke_times_s
            .iter()
            .map(|t| t.end_s)
            .collect();
        array_from_vec(py, v.len(), v)
    }

    /// The left arm's timeline, joint states every 0.05 s (run.mcap's 20 Hz).
    #[getter]
    fn left(&self, py: Python<'_>) -> PyResult<Py<ArmTimeline>> {
        Ok(self.arms(py)?.0.clone_ref(py))
    }

    /// The right arm's timeline, joint states every 0.05 s.
    #[getter]
    fn right(&self, py: Python<'_>) -> PyResult<Py<ArmTimeline>> {
        Ok(self.arms(py)?.1.clone_ref(py))
    }

    /// Both arms' timelines (left, right) with joint states every `dt_s` seconds, on the
    /// same times. `ScheduleParameterError` for a `dt_s` that is not > 0 or would make more
    /// than 10 million samples.
    fn sample(&self, py: Python<'_>, dt_s: f64) -> PyResult<(ArmTimeline, ArmTimeline)> {
        self.sampled(py, dt_s)
    }

    /// Writes the run as `run.mcap` (ld-sched's trace: joint states, transforms, the scene,
    /// canvas images, the plan; URDFs attached), as `ld-cli run` does. `rate_hz`: joint
    /// states per second (default 20, lowered to keep at most 50 000 samples; a rate given
    /// is kept). Written atomically; `LdIOError` if it cannot be. The GIL is released.
    #[pyo3(signature = (path, rate_hz=None))]
    fn to_mcap(&self, py: Python<'_>, path: PathBuf, rate_hz: Option<f64>) -> PyResult<()> {
        let trace = TraceParams::at_rate(rate_hz).map_err(|e| sched_err(e, None))?;
        let plan = &self.plan.get().inner;
        let bytes = py
            .detach(|| run_mcap_bytes(plan, &self.placement, &self.run, &trace))
            .map_err(|e| sched_err(e, Some(&path)))?;
        py.detach(|| write_bytes(&path, &bytes)).map_err(core_err)
    }

    /// The whole URScript program of one arm (`"left"` or `"right"`), uncut: what
    /// `ld-cli run` writes as `left.001.script` when it fits in one part (see
    /// `urscript_parts`); `sync` is where it reaches the handshake coordinator
    /// (`python -m ldcore.sync`), `"HOST[:PORT]"` (default `"192.168.1.100:30100"`);
    /// `run_id` (32 hex digits) is the id both scripts of a run carry in their hello (default:
    /// one random id per schedule, the same for both arms).
    #[pyo3(signature = (side, sync=None, run_id=None))]
    fn urscript(&self, side: &str, sync: Option<&str>, run_id: Option<&str>) -> PyResult<String> {
        let side = parse_side(side)?;
        let (target, run_id) = self.sync_and_run_id(sync, run_id)?;
        Ok(ld_sched::urscript::program(
            &self.placement,
            &self.run.schedule.timeline,
            side,
            &target,
            run_id,
        ))
    }

    /// Both arms' programs in parts, as `ld-cli run` writes them to `scripts/`: a dict with
    /// `files`, `{file name: program text}` (`left.001.script`, ..., then the right arm's),
    /// and `manifest`, what `scripts.json` holds (format, handshake protocol, run id, plan
    /// hash, coordinator, per arm TCP, payload, windows and the parts with their moves, sync
    /// range, entry count, count at the end, `start_q` (the joints the part's position check
    /// expects), bytes and FNV-1a 64).
    /// `max_moves_per_part` (default and most 2000, at least 20) bounds each part's motion
    /// statements; `sync` and `run_id` as for `urscript`. Raises `ScheduleParameterError` for
    /// a size out of range and `ScheduleError` (`reason == "part too long"`) if an arm moves
    /// more often than that without stopping anywhere a part could end.
    #[pyo3(signature = (sync=None, run_id=None, max_moves_per_part=None))]
    fn urscript_parts<'py>(
        &self,
        py: Python<'py>,
        sync: Option<&str>,
        run_id: Option<&str>,
        max_moves_per_part: Option<usize>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let (target, run_id) = self.sync_and_run_id(sync, run_id)?;
        let max_moves = max_moves_per_part.unwrap_or(ld_sched::urscript::MAX_MOVES_PER_PART);
        let timeline = &self.run.schedule.timeline;
        let parts = py
            .detach(|| {
                ld_sched::urscript::program_parts_max(
                    &self.placement,
                    timeline,
                    &target,
                    run_id,
                    max_moves,
                )
            })
            .map_err(|e| sched_err(e, None))?;
        let files = PyDict::new(py);
        for side in Side::BOTH {
            for part in &parts.arms[side].parts {
                files.set_item(&part.file, &part.text)?;
            }
        }
        let out = PyDict::new(py);
        out.set_item("files", files)?;
        out.set_item("manifest", to_py(py, &parts.manifest())?)?;
        Ok(out.into_any())
    }

    /// One arm's program for a PC-side executor (`ldcore.cell`): a dict with `side`, `tcp`,
    /// `start_q`, `start_pose` (pen tip in the base frame, our forward kinematics), `windows`,
    /// `end_s` and `steps`, a list of dicts keyed by `kind` (`movej`, `movel`, `grip`,
    /// `payload`, `done`, `wait`); see `ld_sched::program`. Pen-down polylines are simplified
    /// to `tolerance_mm` (default 0.1). `ld-cli run` writes the same programs (at the default
    /// tolerance) into the run folder (`read_run_programs`); `ldcore.cell.program` makes typed
    /// steps of either.
    #[pyo3(signature = (side, tolerance_mm=None))]
    fn program<'py>(
        &self,
        py: Python<'py>,
        side: &str,
        tolerance_mm: Option<f64>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let side = parse_side(side)?;
        let mut params = ld_sched::ProgramParams::default();
        if let Some(t) = tolerance_mm {
            ld_kin::check::positive("tolerance_mm", t).map_err(|e| sched_err(e.into(), None))?;
            params.tolerance_mm = t;
        }
        let timeline = &self.run.schedule.timeline;
        let placement = &self.placement;
        let prog = py.detach(|| ld_sched::arm_program(placement, timeline, side, &params));
        Ok(pythonize::pythonize(py, &prog)?)
    }

    /// The first pair of windows `(left, right)` (indices) that may not be under way at the
    /// same time (`ld_sched::handshake::conflict`: the scheduler would not have let them
    /// overlap in planned time) among the windows planned wholly within `left` and `right`
    /// (`(start_s, end_s)` each); `None` if there is none. For checking a real run: two
    /// stretches between sync points that ran together must give `None`.
    fn conflicting_windows(
        &self,
        py: Python<'_>,
        left: (f64, f64),
        right: (f64, f64),
    ) -> Option<(usize, usize)> {
        let timeline = &self.run.schedule.timeline;
        py.detach(|| ld_sched::handshake::conflicting_within(timeline, left, right))
    }

    /// Number of strokes scheduled.
    fn __len__(&self) -> usize {
        self.run.schedule.assignments.len()
    }

    fn __repr__(&self) -> String {
        let s = &self.run.summary;
        format!(
            "Schedule({} strokes ({} left, {} right), makespan {:.1} s, closest approach {:.1} mm)",
            self.run.schedule.assignments.len(),
            s.strokes.left,
            s.strokes.right,
            s.makespan_s,
            s.min_separation.distance_mm
        )
    }
}

/// The cell's placement (its reach check) with the GIL released.
pub(crate) fn place(py: Python<'_>, cell: Option<&Bound<'_, Cell>>) -> PyResult<Placement> {
    let default;
    let cell = match cell {
        Some(c) => &c.get().inner,
        None => {
            default = ld_kin::Cell::default();
            &default
        }
    };
    py.detach(|| Placement::new(cell))
        .map_err(|e| kin_err(e, None))
}

/// Schedules `plan` on the two arms of `cell` (default: `Cell.default()`), verifies the run
/// and, if the arms come too close, serialises the strokes involved and schedules again (at
/// most `max_rounds` rounds): the same run as `ld-cli run`. The parameters are ld-sched's
/// `RunParams`; `None` takes its default for the cell:
///
/// - `centre_band_mm` (0): strokes touching this band around the middle line are drawn
///   while the other arm stands still;
/// - `clearance_mm` (the cell's arm margin + 3): between the arms' reservations;
/// - `arm_margin_mm` (the cell's `safety.arm_margin_mm`): verified arm-to-arm distance;
/// - `table_margin_mm` (5): verified distance above the table and the canvas;
/// - `sample_interval_s` (the cell's `safety.sample_interval_s`): verification interval;
/// - `table_z_m` (the canvas origin's height): the table top;
/// - `max_rounds` (4); `single_arm` (True): also time one arm drawing everything;
/// - `arms` (`"both"`): each arm its half; `"left"` / `"right"`: that arm draws everything,
///   the other stays parked; `"auto"`: both, unless the single-arm comparison finds one arm
///   alone faster — then that arm (`summary["arms"]` says which);
/// - `keep_paint_order` (False): a stroke laid over another colour goes down only after the
///   strokes it covers (`ld-cli run --keep-paint-order`; `summary["paint_order"]`).
///
/// `ScheduleParameterError` for a value out of range, `ScheduleError` when the run cannot
/// be built (e.g. a colour without a rack slot) or stays unsafe, a `KinematicsError` when an
/// arm cannot reach or follow a motion. The GIL is released meanwhile.
#[pyfunction]
#[pyo3(
    signature = (plan, cell=None, **params),
    text_signature = "(plan, cell=None, *, centre_band_mm=None, clearance_mm=None, arm_margin_mm=None, table_margin_mm=None, sample_interval_s=None, table_z_m=None, max_rounds=None, single_arm=None, arms=None, keep_paint_order=None)"
)]
fn schedule(
    py: Python<'_>,
    plan: &Bound<'_, Plan>,
    cell: Option<&Bound<'_, Cell>>,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<Schedule> {
    let overrides: RunOverrides = match params {
        Some(kwargs) => pythonize::depythonize(kwargs.as_any())
            .map_err(|e| PyTypeError::new_err(format!("schedule(): {e}")))?,
        None => RunOverrides::default(),
    };
    let placement = place(py, cell)?;
    let params = overrides
        .apply(RunParams::for_placement(&placement))
        .map_err(|e| sched_err(e, None))?;
    let inner = &plan.get().inner;
    let run = py
        .detach(|| ld_sched::run(inner, &placement, &params))
        .map_err(|e| sched_err(e, None))?;
    Ok(Schedule {
        plan: plan.clone().unbind(),
        placement,
        params,
        run,
        arms: PyOnceLock::new(),
        run_id: std::sync::OnceLock::new(),
    })
}

/// The scheduler's default parameters for `cell` (default: `Cell.default()`), as a dict
/// of what `schedule` takes.
#[pyfunction]
#[pyo3(signature = (cell=None))]
fn default_schedule_params<'py>(
    py: Python<'py>,
    cell: Option<&Bound<'py, Cell>>,
) -> PyResult<Bound<'py, PyDict>> {
    let placement = place(py, cell)?;
    params_dict(py, &RunParams::for_placement(&placement))
}

/// The executor's programs of the run folder `run_dir` (`executor/`, as `ld-cli run` writes
/// it; ld-sched's `program_files`), checked against the folder and against `cell` (default:
/// `Cell.default()`), the cell the arms stand in. Returns `(manifest, programs)`: the
/// manifest `executor/programs.json` as a dict (`format`, `run_id`, `plan_hash`, `cell_hash`,
/// `cell`, and per arm `file`, `bytes`, `fnv1a64`, `steps`, `windows`) and `{"left": (path,
/// bytes), "right": …}`, each arm's program file: the JSON of what `Schedule.program` gives.
/// `RunFolderError` (its `path` the file) for a file missing or unreadable, edited since it
/// was written, of another run, or a run made for another cell. The GIL is released meanwhile.
#[pyfunction]
#[pyo3(signature = (run_dir, cell=None))]
fn read_run_programs<'py>(
    py: Python<'py>,
    run_dir: PathBuf,
    cell: Option<&Bound<'py, Cell>>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
    let default;
    let (cell, name) = match cell {
        Some(c) => (&c.get().inner, "the cell given"),
        None => {
            default = ld_kin::Cell::default();
            (&default, "the built-in cell")
        }
    };
    let files = py
        .detach(|| ProgramFiles::read(&run_dir, cell, name))
        .map_err(|e| sched_err(e, None))?;
    let programs = PyDict::new(py);
    for side in Side::BOTH {
        let path = run_dir
            .join(PROGRAMS_DIR)
            .join(&files.manifest.file(side).file);
        let bytes = PyBytes::new(py, &files.programs[side]);
        programs.set_item(side.name(), (path.display().to_string(), bytes))?;
    }
    Ok((to_py(py, &files.manifest)?, programs))
}

/// The closest distance (mm) between the two arms' bodies — the shapes the verification's
/// arm–arm check measures (`ld_sched::body`: the capsules fitted to UR's meshes, the tool's
/// capsules and boxes, the pen) — with the left arm at `left_q` and the right at `right_q`,
/// in `cell` (default: `Cell.default()`); negative: they overlap by that much. Each joint
/// argument is one vector (6,) or N rows (N, 6) (a single vector stands against every row):
/// a float for two vectors, else an (N,) array. `KinematicsInputError` for another shape,
/// different row counts or a value that is not finite. The GIL is released meanwhile.
#[pyfunction]
#[pyo3(signature = (left_q, right_q, cell=None))]
fn body_distance<'py>(
    py: Python<'py>,
    left_q: Floats<'py>,
    right_q: Floats<'py>,
    cell: Option<&Bound<'py, Cell>>,
) -> PyResult<Bound<'py, PyAny>> {
    let (left, left_rows) = joint_rows_of(&left_q, "left_q")?;
    let (right, right_rows) = joint_rows_of(&right_q, "right_q")?;
    let rows = match (left_rows, right_rows) {
        (Some(a), Some(b)) if a != b => {
            return Err(kin_input(format!(
                "left_q has {a} rows, right_q {b}: give the same number, or one vector"
            )));
        }
        (a, b) => a.or(b),
    };
    let placement = place(py, cell)?;
    let mm = py.detach(|| {
        let mut arms = ArmsDistance::new(&placement);
        (0..rows.unwrap_or(1))
            .map(|i| {
                let l = &left[if left_rows.is_some() { i } else { 0 }];
                let r = &right[if right_rows.is_some() { i } else { 0 }];
                arms.distance_m(&placement, l, r) * 1e3
            })
            .collect::<Vec<f64>>()
    });
    if rows.is_some() {
        return Ok(PyArray1::from_vec(py, mm).into_any());
    }
    let d_mm = mm.first().copied().unwrap_or(f64::INFINITY);
    Ok(d_mm.into_pyobject(py)?.into_any())
}

/// The resume of a URScript part inside it (`ld_sched::urscript::resume`): the part's text
/// (as it ships), the arm's count of finished windows (`window`) and its actual joints
/// (`actual_q`, (6,) rad), in `cell` (default: `Cell.default()`) → a dict: `text` (the resume
/// part: its hello entering at `window`, its position check where that window starts, the
/// rest of the part), `recovery` (a program that takes the arm from `actual_q` back along the
/// window's path to its start), `start_q` (that start, the joints the recovery ends at) and
/// `distance_rad` (how far the arm stood from the path). `ScheduleError` (`reason = "off
/// path"`) when the arm stands farther than 0.02 rad from every point of the path, (`reason =
/// "script"`) for a text the motion model does not read or a window the part does not hold;
/// `KinematicsInputError` for `actual_q` not six finite numbers.
#[pyfunction]
#[pyo3(signature = (part_text, window, actual_q, cell=None))]
fn urscript_resume<'py>(
    py: Python<'py>,
    part_text: &str,
    window: usize,
    actual_q: Floats<'py>,
    cell: Option<&Bound<'py, Cell>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (rows, many) = joint_rows_of(&actual_q, "actual_q")?;
    let q = match (rows.first(), many) {
        (Some(q), None) => *q,
        _ => return Err(kin_input("actual_q must be one joint vector (6,)")),
    };
    let placement = place(py, cell)?;
    let text = part_text.to_owned();
    let r = py
        .detach(|| ld_sched::urscript::resume(&placement, &text, window, q))
        .map_err(|e| sched_err(e, None))?;
    let d = PyDict::new(py);
    d.set_item("text", r.text)?;
    d.set_item("recovery", r.recovery)?;
    d.set_item("start_q", r.start_q.to_vec())?;
    d.set_item("distance_rad", r.distance_rad)?;
    Ok(d)
}

/// Adds the scheduling function and classes to the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Schedule>()?;
    m.add_class::<ArmTimeline>()?;
    m.add_function(wrap_pyfunction!(schedule, m)?)?;
    m.add_function(wrap_pyfunction!(default_schedule_params, m)?)?;
    m.add_function(wrap_pyfunction!(read_run_programs, m)?)?;
    m.add_function(wrap_pyfunction!(body_distance, m)?)?;
    m.add_function(wrap_pyfunction!(urscript_resume, m)?)?;
    Ok(())
}
