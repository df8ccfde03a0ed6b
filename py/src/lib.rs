//! `ldcore._ldcore`: the native module of the Python package `ldcore` (PyO3).
//!
//! The one crate of the workspace that uses PyO3; the core crates stay free of it. The
//! Python API is `Scene`, `plan(...) -> Plan`, `Plan`, the metrics `mae` / `ssim`, and the
//! kinematics `ur5e` (a `Robot`), `JointLimits` and `Cell` ([`kin`]), and the dual-arm
//! `schedule(plan, cell) -> Schedule` ([`sched`]), and the flight recorder `CellLog`
//! ([`cell_log`]), with NumPy arrays in and out. Errors are
//! the classes of `ldcore.errors`, mapped from the Rust errors in one place ([`errors`]).

mod cell_log;
mod convert;
mod errors;
mod evaluation;
mod kin;
mod params;
mod plan_class;
mod scene_class;
mod sched;

use std::borrow::Cow;

use numpy::{PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::core_err;
use crate::plan_class::Plan;
use crate::scene_class::Scene;

/// Plans and paints a scene: N strokes in k colours (or their sampled colours when `k` is
/// `None`) and the order to draw them. Extra keyword parameters are the planner's
/// (`width_px`, `min_length_px`, `max_length_px`, `curvature`, `blur_sigma_px`,
/// `gradient_sigma_px`, `slic_compactness`, `slic_iterations`, `depth_bins`, `grid`,
/// `interleave_layers`, `color_space`); see `default_params()`. The GIL is released while
/// planning.
#[pyfunction]
#[pyo3(signature = (scene, n=2000, k=None, order="layered", seed=0, **params))]
fn plan(
    py: Python<'_>,
    scene: &Bound<'_, Scene>,
    n: i64,
    k: Option<i64>,
    order: &str,
    seed: i128,
    params: Option<&Bound<'_, PyDict>>,
) -> PyResult<Plan> {
    let p = params::build(py, n, k, order, seed, params)?;
    let scene = &scene.get().inner;
    let painting = py
        .detach(|| ld_core::plan_scene(scene, &p, &mut |_, _, _| {}))
        .map_err(core_err)?;
    Plan::from_painting(py, painting)
}

/// The planner's default parameters as a dict (what `plan` uses for those not given).
#[pyfunction]
fn default_params(py: Python<'_>) -> PyResult<Bound<'_, PyAny>> {
    convert::to_py(py, &ld_core::PlanParams::default())
}

/// Two same-size RGB images' pixels (borrowed when C-contiguous), width and height.
type ImagePair<'a> = (Cow<'a, [u8]>, Cow<'a, [u8]>, usize, usize);

fn same_rgb_images<'a>(
    a: &'a PyReadonlyArrayDyn<'_, u8>,
    b: &'a PyReadonlyArrayDyn<'_, u8>,
) -> PyResult<ImagePair<'a>> {
    let (sa, sb) = (a.shape(), b.shape());
    let &[h, w, 3] = sa else {
        return Err(PyValueError::new_err(format!(
            "images must be (H, W, 3) uint8, got shape {sa:?}"
        )));
    };
    if sa != sb {
        return Err(PyValueError::new_err(format!(
            "images must have the same shape, got {sa:?} and {sb:?}"
        )));
    }
    Ok((convert::row_major(a), convert::row_major(b), w, h))
}

/// Mean absolute error per channel (0–255) between two (H, W, 3) uint8 images.
#[pyfunction]
fn mae(a: PyReadonlyArrayDyn<'_, u8>, b: PyReadonlyArrayDyn<'_, u8>) -> PyResult<f64> {
    let (x, y, _, _) = same_rgb_images(&a, &b)?;
    Ok(ld_core::metrics::mae(&x, &y))
}

/// SSIM of two (H, W, 3) uint8 images, as scikit-image's
/// `structural_similarity(a, b, channel_axis=-1)` computes it; both sides must be ≥ 7 px.
#[pyfunction]
fn ssim(
    py: Python<'_>,
    a: PyReadonlyArrayDyn<'_, u8>,
    b: PyReadonlyArrayDyn<'_, u8>,
) -> PyResult<f64> {
    let (x, y, w, h) = same_rgb_images(&a, &b)?;
    if w < 7 || h < 7 {
        return Err(PyValueError::new_err(format!(
            "SSIM needs images of at least 7x7 px (its window), got {w}x{h}"
        )));
    }
    // Owned copies, so that no Python thread can write into them while the GIL is released.
    let (x, y) = (x.into_owned(), y.into_owned());
    Ok(py.detach(|| ld_core::metrics::ssim(&x, &y, w, h)))
}

#[pymodule]
fn _ldcore(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add(
        "ORDERS",
        ld_core::Order::ALL.map(ld_core::Order::name).to_vec(),
    )?;
    m.add(
        "COLOR_SPACES",
        ld_core::ColorSpace::ALL
            .map(ld_core::ColorSpace::name)
            .to_vec(),
    )?;
    m.add("SCENE_VERSION", ld_core::scene::SCENE_VERSION)?;
    m.add("SCENE_KEYS", scene_class::scene_keys(m.py())?)?;
    m.add("PLAN_VERSION", ld_core::plan::PLAN_VERSION)?;
    m.add_class::<Scene>()?;
    m.add_class::<Plan>()?;
    m.add_function(wrap_pyfunction!(plan, m)?)?;
    m.add_function(wrap_pyfunction!(default_params, m)?)?;
    m.add_function(wrap_pyfunction!(mae, m)?)?;
    m.add_function(wrap_pyfunction!(ssim, m)?)?;
    kin::register(m)?;
    evaluation::register(m)?;
    sched::register(m)?;
    cell_log::register(m)?;
    Ok(())
}
