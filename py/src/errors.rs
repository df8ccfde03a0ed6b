//! The one place where Rust errors become the Python exceptions of `ldcore.errors`.
//!
//! The exception classes are pure Python (`py/python/ldcore/errors.py`), so that they can be
//! imported and caught without the native module; this module looks them up by name and
//! fills in their structured fields (`key`, `parameter`, `path`, `reason`, `stroke`, ...).

use ld_core::CoreError;
use ld_kin::{IkFailure, KinError, PathFailure, Singularity};
use ld_sched::SchedError;
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// Converts an ld-core error into the matching `ldcore.errors` exception.
///
/// | `CoreError` | Python |
/// |---|---|
/// | `SceneUnreadable`, `SceneMissingKey`, `SceneInvalid` | `SceneError` (`key`, `path`) |
/// | `InvalidParameter` | `InvalidParameterError` (a `PlanError` and a `ValueError`; `parameter`) |
/// | `PlanInvalid` | `PlanError` (`path`) |
/// | `Write`, `PhotoInvalid` | `LdIOError` (an `OSError`; `path`) |
pub(crate) fn core_err(err: CoreError) -> PyErr {
    raise(&err.to_string(), |kwargs| core_class(kwargs, &err))
}

/// Instantiates the `ldcore.errors` class that `fill` names (after filling in its keyword
/// fields) with `message`.
fn raise(message: &str, fill: impl FnOnce(&Bound<'_, PyDict>) -> PyResult<&'static str>) -> PyErr {
    Python::attach(|py| {
        let build = || -> PyResult<PyErr> {
            let kwargs = PyDict::new(py);
            let class = fill(&kwargs)?;
            let value = py
                .import("ldcore.errors")?
                .getattr(class)?
                .call((message,), Some(&kwargs))?;
            Ok(PyErr::from_value(value))
        };
        match build() {
            Ok(e) => e,
            // The exception classes themselves could not be loaded: say so, with the message.
            Err(cause) => {
                let e = PyRuntimeError::new_err(format!(
                    "{message} (and ldcore.errors failed: {cause})"
                ));
                e.set_cause(py, Some(cause));
                e
            }
        }
    })
}

fn core_class(kwargs: &Bound<'_, PyDict>, err: &CoreError) -> PyResult<&'static str> {
    let class = match err {
        CoreError::SceneUnreadable { path, .. } => {
            kwargs.set_item("path", path.display().to_string())?;
            "SceneError"
        }
        CoreError::SceneMissingKey { key } | CoreError::SceneInvalid { key, .. } => {
            kwargs.set_item("key", *key)?;
            "SceneError"
        }
        CoreError::InvalidParameter { name, .. } => {
            kwargs.set_item("parameter", *name)?;
            "InvalidParameterError"
        }
        CoreError::PlanInvalid { path, .. } => {
            kwargs.set_item("path", path.display().to_string())?;
            "PlanError"
        }
        CoreError::Write { path, .. } | CoreError::PhotoInvalid { path, .. } => {
            kwargs.set_item("path", path.display().to_string())?;
            "LdIOError"
        }
    };
    Ok(class)
}

/// A scene-contract error raised by the binding itself (e.g. a wrong dtype in `from_arrays`).
pub(crate) fn scene_invalid(key: &'static str, rule: impl Into<String>) -> PyErr {
    core_err(CoreError::SceneInvalid {
        key,
        rule: rule.into(),
    })
}

/// A parameter error raised by the binding itself (e.g. a negative `n`).
pub(crate) fn invalid_param(name: &'static str, reason: impl Into<String>) -> PyErr {
    core_err(CoreError::InvalidParameter {
        name,
        reason: reason.into(),
    })
}

/// Converts an ld-kin error into the matching `ldcore.errors` exception; `path` is the file
/// the error is about (a `cell.toml`), if any.
///
/// | `KinError` | Python |
/// |---|---|
/// | `Ik` beyond reach / too close, `CanvasOutOfReach`, `RackOutOfReach` | `UnreachableError` (`excess_m`) |
/// | `Ik` singular | `SingularError` (`singularity`: `shoulder`, `elbow`, `wrist`) |
/// | `Ik` outside the limits | `KinematicsError` (`reason = "joint limit"`) |
/// | `Path` | by its reason: `UnreachableError`, `SingularError` or `KinematicsError` (`reason` `joint limit` / `jump`), with `stroke` |
/// | `NonFinite`, `BadStroke` | `KinematicsInputError` (a `KinematicsError` and a `ValueError`; `stroke`) |
/// | `Urdf`, `Model` | `KinematicsError` (`reason = "model"`) |
/// | `Timing` | `KinematicsError` (`reason = "timing"`) |
/// | `CellSyntax`, `CellValue`, `NoRackSlot` | `CellError` (`key`, `line`, `path`) |
pub(crate) fn kin_err(err: KinError, path: Option<&std::path::Path>) -> PyErr {
    kin_raise(&err.to_string(), &err, path)
}

/// [`kin_err`] with another message (e.g. the error with its scheduling context).
fn kin_raise(message: &str, err: &KinError, path: Option<&std::path::Path>) -> PyErr {
    raise(message, |kwargs| {
        let class = kin_class(kwargs, err, path)?;
        if class != "CellError" {
            kwargs.set_item("stroke", err.stroke())?;
        }
        Ok(class)
    })
}

fn singularity_name(s: Singularity) -> &'static str {
    match s {
        Singularity::Shoulder => "shoulder",
        Singularity::Elbow => "elbow",
        Singularity::Wrist => "wrist",
    }
}

/// The class (and its fields) for an IK failure.
fn ik_class(kwargs: &Bound<'_, PyDict>, failure: &IkFailure) -> PyResult<&'static str> {
    Ok(match failure {
        IkFailure::BeyondReach { excess_m } | IkFailure::TooClose { excess_m } => {
            kwargs.set_item("excess_m", *excess_m)?;
            "UnreachableError"
        }
        IkFailure::Singular(s) => {
            kwargs.set_item("singularity", singularity_name(*s))?;
            "SingularError"
        }
        IkFailure::OutsideLimits => {
            kwargs.set_item("reason", "joint limit")?;
            "KinematicsError"
        }
    })
}

fn kin_class(
    kwargs: &Bound<'_, PyDict>,
    err: &KinError,
    path: Option<&std::path::Path>,
) -> PyResult<&'static str> {
    Ok(match err {
        KinError::Ik { reason } => ik_class(kwargs, reason)?,
        KinError::Path { reason, .. } => match reason {
            PathFailure::Ik(failure) => ik_class(kwargs, failure)?,
            PathFailure::JointLimit { .. } | PathFailure::Jump { .. } => {
                kwargs.set_item("reason", reason.kind())?;
                "KinematicsError"
            }
        },
        KinError::CanvasOutOfReach { by_mm, .. } | KinError::RackOutOfReach { by_mm, .. } => {
            kwargs.set_item("excess_m", by_mm * 1e-3)?;
            "UnreachableError"
        }
        KinError::NonFinite { .. } | KinError::BadStroke { .. } => "KinematicsInputError",
        KinError::Urdf { .. } | KinError::Model { .. } => {
            kwargs.set_item("reason", "model")?;
            "KinematicsError"
        }
        KinError::Timing { .. } => {
            kwargs.set_item("reason", "timing")?;
            "KinematicsError"
        }
        KinError::CellSyntax { line, .. } => {
            kwargs.set_item("line", *line)?;
            kwargs.set_item("path", path.map(|p| p.display().to_string()))?;
            "CellError"
        }
        KinError::CellValue { key, .. } => {
            kwargs.set_item("key", key)?;
            kwargs.set_item("path", path.map(|p| p.display().to_string()))?;
            "CellError"
        }
        KinError::ShapeFile { file, key, .. } => {
            kwargs.set_item("key", key)?;
            kwargs.set_item("path", file)?;
            "CellError"
        }
        KinError::NoRackSlot { arm, .. } => {
            kwargs.set_item("key", format!("arms.{arm}.rack.slots"))?;
            kwargs.set_item("path", path.map(|p| p.display().to_string()))?;
            "CellError"
        }
    })
}

/// A malformed kinematics input found by the binding itself (a wrong shape, a NaN, a (4, 4)
/// matrix that is not a rigid transform): `KinematicsInputError`.
pub(crate) fn kin_input(message: impl Into<String>) -> PyErr {
    raise(&message.into(), |_| Ok("KinematicsInputError"))
}

/// Converts an ld-sched error into the matching `ldcore.errors` exception; `path` is the
/// output being written, if any.
///
/// | `SchedError` | Python |
/// |---|---|
/// | `Kin` | as [`kin_err`] maps its source (`UnreachableError`, `SingularError`, `KinematicsError`, …), the message with its context |
/// | `Plan` | `ScheduleError` (`reason = "plan"`) |
/// | `NoRackSlot` | `ScheduleError` (`reason = "no rack slot"`, `arm`, `stroke` = the first stroke; `details`: `color`, `slots`, `strokes`) |
/// | `RackInOtherHalf` | `ScheduleError` (`reason = "rack in other half"`, `arm`; `details`: `slot`, `by_mm`, `mid_mm`) |
/// | `PenChangeIntrudes` | `ScheduleError` (`reason = "pen change intrudes"`, `arm`; `details`: `color`, `by_mm`) |
/// | `Param` | `ScheduleParameterError` (a `ScheduleError` and an `InvalidParameterError`; `parameter`) |
/// | `Unsafe` | `ScheduleError` (`reason = "unsafe"`; `details`: `what`, `distance_mm`, `required_mm`, `time_s`, `point_m`, `violations`, `rounds`) |
/// | `Script` | `ScheduleError` (`reason = "script"`; `details`: `file`, `line`) |
/// | `MotionStrays` | `ScheduleError` (`reason = "motion strays"`, `arm`; `details`: `file`, `line` (a script's) or `step` (an executor program's), `what`, `distance_mm`, `limit_mm`) |
/// | `OffPath` | `ScheduleError` (`reason = "off path"`, `arm`; `details`: `part`, `window`, `distance_rad`, `limit_rad`) |
/// | `RunFolder` | `RunFolderError` (`path`: the file) |
/// | `Write` | `LdIOError` (an `OSError`; `path`) |
pub(crate) fn sched_err(err: SchedError, path: Option<&std::path::Path>) -> PyErr {
    let message = err.to_string();
    if let SchedError::Kin { source, .. } = &err {
        return kin_raise(&message, source, None);
    }
    raise(&message, |kwargs| {
        let py = kwargs.py();
        let details = PyDict::new(py);
        let schedule_error = |reason: &str, arm: Option<&str>| -> PyResult<&'static str> {
            kwargs.set_item("reason", reason)?;
            kwargs.set_item("arm", arm)?;
            Ok("ScheduleError")
        };
        let class = match &err {
            // handled above
            SchedError::Kin { .. } => "KinematicsError",
            SchedError::Plan { .. } => schedule_error("plan", None)?,
            SchedError::NoRackSlot {
                arm,
                color,
                slots,
                strokes,
                first_stroke,
            } => {
                kwargs.set_item("stroke", *first_stroke)?;
                details.set_item("color", *color)?;
                details.set_item("slots", *slots)?;
                details.set_item("strokes", *strokes)?;
                schedule_error("no rack slot", Some(arm))?
            }
            SchedError::RackInOtherHalf {
                arm,
                slot,
                by_mm,
                mid_mm,
            } => {
                details.set_item("slot", *slot)?;
                details.set_item("by_mm", *by_mm)?;
                details.set_item("mid_mm", *mid_mm)?;
                schedule_error("rack in other half", Some(arm))?
            }
            SchedError::PenChangeIntrudes { arm, color, by_mm } => {
                details.set_item("color", *color)?;
                details.set_item("by_mm", *by_mm)?;
                schedule_error("pen change intrudes", Some(arm))?
            }
            SchedError::PartTooLong {
                arm,
                file,
                moves,
                max_moves,
            } => {
                details.set_item("file", file)?;
                details.set_item("moves", *moves)?;
                details.set_item("max_moves", *max_moves)?;
                schedule_error("part too long", Some(arm))?
            }
            SchedError::Blocked {
                left,
                right,
                gap_mm,
                need_mm,
            } => {
                details.set_item("left", left)?;
                details.set_item("right", right)?;
                details.set_item("gap_mm", *gap_mm)?;
                details.set_item("need_mm", *need_mm)?;
                schedule_error("arms block each other", None)?
            }
            SchedError::Param { name, .. } => {
                kwargs.set_item("parameter", *name)?;
                "ScheduleParameterError"
            }
            SchedError::Unsafe {
                what,
                distance_mm,
                required_mm,
                time_s,
                x,
                y,
                z,
                violations,
                rounds,
            } => {
                details.set_item("what", what)?;
                details.set_item("distance_mm", *distance_mm)?;
                details.set_item("required_mm", *required_mm)?;
                details.set_item("time_s", *time_s)?;
                details.set_item("point_m", (*x, *y, *z))?;
                details.set_item("violations", *violations)?;
                details.set_item("rounds", *rounds)?;
                schedule_error("unsafe", None)?
            }
            SchedError::Script { file, line, .. } => {
                details.set_item("file", file)?;
                details.set_item("line", *line)?;
                schedule_error("script", None)?
            }
            SchedError::MotionStrays {
                arm,
                file,
                unit,
                line,
                what,
                distance_mm,
                limit_mm,
            } => {
                details.set_item("file", file)?;
                details.set_item(*unit, *line)?;
                details.set_item("what", what)?;
                details.set_item("distance_mm", *distance_mm)?;
                details.set_item("limit_mm", *limit_mm)?;
                schedule_error("motion strays", Some(arm))?
            }
            SchedError::OffPath {
                arm,
                part,
                window,
                distance_rad,
                limit_rad,
            } => {
                details.set_item("part", *part)?;
                details.set_item("window", *window)?;
                details.set_item("distance_rad", *distance_rad)?;
                details.set_item("limit_rad", *limit_rad)?;
                schedule_error("off path", Some(arm))?
            }
            SchedError::RunFolder { file, .. } => {
                kwargs.set_item("path", file)?;
                "RunFolderError"
            }
            SchedError::Write { .. } => {
                kwargs.set_item("path", path.map(|p| p.display().to_string()))?;
                "LdIOError"
            }
        };
        if class == "ScheduleError" {
            kwargs.set_item("details", details)?;
        }
        Ok(class)
    })
}

/// A scheduler parameter error raised by the binding itself (e.g. `max_rounds = 0`):
/// `ScheduleParameterError`.
pub(crate) fn sched_param(name: &'static str, reason: impl Into<String>) -> PyErr {
    sched_err(
        SchedError::Param {
            name,
            reason: reason.into(),
        },
        None,
    )
}
