//! `plan(scene, n=…, k=…, order=…, seed=…, **params)` → `ld_core::PlanParams`, through serde.
//! `pens=` may also name a pen file (`"pens.toml"`, `"vpype.toml:NAME"`, a path), read by
//! `ld_core::pen_file::PenFile::load`; a dict of the file's keys goes through serde.

use std::path::PathBuf;

use ld_core::PlanParams;
use ld_core::pen_file::PenFile;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::convert::{KwargsCall, from_kwargs, to_py};
use crate::errors::{core_err, invalid_param};

/// How `plan()` names its parameters in errors.
const PLAN_CALL: KwargsCall = KwargsCall {
    function: "plan()",
    what: "planner parameters",
    leading: &["n", "k", "order", "seed"],
};

/// The planner parameters for one call: a value the parameter cannot hold raises
/// `InvalidParameterError` naming it, an unknown keyword or a wrong type raises `TypeError`.
/// The ranges are checked by the planner (`PlanParams::validate_for`).
pub(crate) fn build(
    py: Python<'_>,
    n: i64,
    k: Option<i64>,
    order: &str,
    seed: i128,
    extra: Option<&Bound<'_, PyDict>>,
) -> PyResult<PlanParams> {
    let kwargs = match extra {
        Some(extra) => extra.copy()?,
        None => PyDict::new(py),
    };
    if let Some(spec) = kwargs.get_item("pens")?.filter(|p| !p.is_none()) {
        // A pen file by name (a str or an os.PathLike): read as `--pens` reads it.
        let named = if spec.is_instance_of::<PyString>() {
            Some(spec.extract::<String>()?)
        } else {
            spec.extract::<PathBuf>()
                .ok()
                .map(|p| p.display().to_string())
        };
        if let Some(named) = named {
            let file = PenFile::load(&named).map_err(core_err)?;
            kwargs.set_item("pens", to_py(py, &file)?)?;
        }
    }
    kwargs.set_item("n", n)?;
    kwargs.set_item("k", k)?;
    kwargs.set_item("order", order)?;
    kwargs.set_item("seed", seed)?;
    from_kwargs(&kwargs, &PLAN_CALL, |name, reason| {
        invalid_param(name, reason)
    })
}
