//! `ldcore.eval(plan, scene, ...)`: the order quality of a plan against its scene, as
//! `ld-cli eval --json` prints it (ld-core's `evaluation`), as a dict; with `lpips=True`
//! also LPIPS of the finished painting through `ldcore.lpips` (the `models` extra); the face
//! onset with the sidecar's face detector in-process (`ldcore.face`).

use std::path::PathBuf;

use ld_core::evaluation::{
    DEFAULT_BAND_PX, DEFAULT_EARLY_FRACTION, EvalParams, FaceBox, FaceOnset, evaluate_for_faces,
    evaluate_keeping,
};
use pyo3::prelude::*;

use crate::convert::{image_array, to_py};
use crate::errors::{core_err, kin_err};
use crate::kin::Cell;
use crate::plan_class::Plan;
use crate::scene_class::Scene;

/// Measures `plan`'s drawing order against `scene` (the scene it was planned from): the
/// progress curve (MAE / SSIM / PSNR after 2.5, 5, 10, 25, 50, 100 % of the strokes, and its
/// area), the same inside the things' masks, silhouette-first and things-first shares,
/// locality, raster monotonicity, pen-up travel (mm on `cell`'s canvas, the built-in cell by
/// default), colour changes, overdraw and the final MAE / SSIM — the dict `ld-cli eval
/// --json` prints (docs/evaluation.md lists every key). `lpips=True` adds LPIPS of the finished
/// painting (needs the `models` extra and the weights in `lpips_weights`, see
/// `ldcore.lpips`). `band_px` (the silhouette band, 4 px) and `early_fraction` (0.25) take
/// ld-core's defaults when not given. `face=True` (the default) measures the face onset with
/// the face detector in this process (`ldcore.perception`, weights from `models_dir` or the
/// models dirs); without it `face` is `{"status": "no detector", "why": ...}`. The GIL is
/// released while measuring.
#[pyfunction]
#[pyo3(signature = (plan, scene, band_px=None, early_fraction=None, row_band_px=None, cell=None, lpips=false, lpips_weights=None, face=true, models_dir=None))]
#[allow(clippy::too_many_arguments)]
fn eval<'py>(
    py: Python<'py>,
    plan: &Bound<'py, Plan>,
    scene: &Bound<'py, Scene>,
    band_px: Option<f32>,
    early_fraction: Option<f64>,
    row_band_px: Option<f64>,
    cell: Option<&Bound<'py, Cell>>,
    lpips: bool,
    lpips_weights: Option<PathBuf>,
    face: bool,
    models_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let plan = &plan.get().inner;
    let scene = &scene.get().inner;
    let cell = cell.map_or_else(ld_kin::Cell::default, |c| c.get().inner.clone());
    let c = plan.meta.canvas;
    let mm_per_px = ld_kin::Placement::new(&cell)
        .and_then(|p| p.px_to_mm([c.width_px as f64, c.height_px as f64]))
        .map_err(|e| kin_err(e, None))?
        .scale_mm_per_px;
    let params = EvalParams {
        band_px: band_px.unwrap_or(DEFAULT_BAND_PX),
        early_fraction: early_fraction.unwrap_or(DEFAULT_EARLY_FRACTION),
        row_band_px,
        mm_per_px: Some(mm_per_px),
        ..EvalParams::default()
    };
    let keep: &[f64] = if lpips { &[1.0] } else { &[] };
    let (mut evaluation, mut finished) = if face {
        let (mut e, shots, frames) = py
            .detach(|| evaluate_for_faces(plan, scene, &params, keep))
            .map_err(core_err)?;
        e.face = face_onset(py, &frames, models_dir)?;
        (e, shots)
    } else {
        let (mut e, shots) = py
            .detach(|| evaluate_keeping(plan, scene, &params, keep))
            .map_err(core_err)?;
        e.face = FaceOnset::not_measured("face=False");
        (e, shots)
    };
    if let Some(last) = finished.pop().filter(|_| lpips) {
        let painting = image_array(py, last.image)?;
        let photo = image_array(
            py,
            ld_core::render::RgbImage {
                width_px: scene.width_px,
                height_px: scene.height_px,
                data: scene.image.clone(),
            },
        )?;
        let (value, note): (f64, String) = py
            .import("ldcore.lpips")?
            .call_method1("distance_and_note", (painting, photo, lpips_weights))?
            .extract()?;
        evaluation.lpips = Some(value);
        evaluation.lpips_note = note;
    }
    to_py(py, &evaluation)
}

/// A face as `ldcore.face.boxes` gives it: x0, y0, x1, y1 (px), score.
type DetectedBox = (f64, f64, f64, f64, f64);

/// The face onset of `frames` with `ldcore.face.boxes` (the detector in this process).
fn face_onset(
    py: Python<'_>,
    frames: &ld_core::evaluation::face::FaceFrames,
    models_dir: Option<PathBuf>,
) -> PyResult<FaceOnset> {
    let images = frames
        .images
        .iter()
        .map(|im| image_array(py, im.clone()))
        .collect::<PyResult<Vec<_>>>()?;
    let dir = models_dir.map(|d| d.display().to_string());
    let found = py
        .import("ldcore.face")?
        .call_method1("boxes", (images, dir))?;
    if let Ok(why) = found.extract::<String>() {
        return Ok(FaceOnset::no_detector(why));
    }
    let lists: Vec<Vec<DetectedBox>> = found.extract()?;
    let boxes: Vec<Vec<FaceBox>> = lists
        .into_iter()
        .map(|l| {
            l.into_iter()
                .map(|(x0, y0, x1, y1, score)| FaceBox {
                    x0,
                    y0,
                    x1,
                    y1,
                    score,
                })
                .collect()
        })
        .collect();
    frames.onset(&boxes).map_err(core_err)
}

/// Registers `eval` in the module.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(eval, m)?)
}
