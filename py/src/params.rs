//! `plan(scene, n=…, k=…, order=…, seed=…, **params)` → `ld_core::PlanParams`, through serde.

use ld_core::PlanParams;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{KwargsCall, from_kwargs};
use crate::errors::invalid_param;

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
    kwargs.set_item("n", n)?;
    kwargs.set_item("k", k)?;
    kwargs.set_item("order", order)?;
    kwargs.set_item("seed", seed)?;
    from_kwargs(&kwargs, &PLAN_CALL, |name, reason| {
        invalid_param(name, reason)
    })
}
