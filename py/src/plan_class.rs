//! `ldcore.Plan`: the ordered strokes (contract 2) as NumPy arrays, rendering and plan files.

use std::path::PathBuf;

use ld_core::atomic::write_bytes;
use ld_core::plan_io::{read_plan, write_plan_json, write_plan_mcap};
use ld_core::plotter::{PaperFit, check_paper_mm, parse_size};
use ld_core::render::{render_on_paper, snapshot_counts};
use ld_core::svg::{SvgLayers, plan_to_svg};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PySlice};

use crate::convert::{array_from_vec, image_array, read_only, to_py};
use crate::errors::{core_err, invalid_param};

/// The per-stroke arrays, made in one pass on first access.
struct StrokeArrays {
    points: Py<PyArray2<f32>>,
    offsets: Py<PyArray1<i64>>,
    color: Py<PyArray1<i32>>,
    rgb: Py<PyArray2<u8>>,
    width_px: Py<PyArray1<f32>>,
    segment: Py<PyArray1<i32>>,
    frame: Py<PyArray1<i32>>,
    depth_bin: Py<PyArray1<i32>>,
}

/// A stroke plan: N strokes in drawing order plus what produced them. Immutable; the
/// arrays it hands out are read-only views of its own data, except `render`'s results,
/// which are new arrays owned by the caller.
#[pyclass(frozen, module = "ldcore._ldcore", name = "Plan")]
pub(crate) struct Plan {
    pub(crate) inner: ld_core::Plan,
    painting: PyOnceLock<Py<PyArray3<u8>>>,
    snapshots: PyOnceLock<Vec<(usize, Py<PyArray3<u8>>)>>,
    arrays: PyOnceLock<StrokeArrays>,
}

fn to_i32(v: usize) -> i32 {
    i32::try_from(v).unwrap_or(i32::MAX)
}

impl Plan {
    fn new(inner: ld_core::Plan) -> Self {
        Self {
            inner,
            painting: PyOnceLock::new(),
            snapshots: PyOnceLock::new(),
            arrays: PyOnceLock::new(),
        }
    }

    /// Wraps the planner's output; the painting and snapshots move into NumPy arrays.
    pub(crate) fn from_painting(py: Python<'_>, painting: ld_core::Painting) -> PyResult<Self> {
        let plan = Self::new(painting.plan);
        let image = read_only(image_array(py, painting.image)?)?.unbind();
        // A fresh lock: setting it cannot fail.
        let _ = plan.painting.set(py, image);
        let shots = painting
            .snapshots
            .into_iter()
            .map(|(n, img)| Ok((n, read_only(image_array(py, img)?)?.unbind())))
            .collect::<PyResult<Vec<_>>>()?;
        let _ = plan.snapshots.set(py, shots);
        Ok(plan)
    }

    fn size(&self) -> (usize, usize) {
        let c = self.inner.meta.canvas;
        (c.width_px, c.height_px)
    }

    fn stroke_arrays(&self, py: Python<'_>) -> PyResult<&StrokeArrays> {
        self.arrays
            .get_or_try_init(py, || -> PyResult<StrokeArrays> {
                let strokes = &self.inner.strokes;
                let n = strokes.len();
                let total: usize = strokes.iter().map(|s| s.points.len()).sum();
                let mut points = Vec::with_capacity(total * 2);
                let mut offsets = Vec::with_capacity(n + 1);
                offsets.push(0i64);
                for s in strokes {
                    points.extend(s.points.iter().flatten());
                    offsets.push((points.len() / 2) as i64);
                }
                let col =
                    |f: &dyn Fn(&ld_core::Stroke) -> i32| strokes.iter().map(f).collect::<Vec<_>>();
                let rgb: Vec<u8> = strokes.iter().flat_map(|s| s.rgb).collect();
                let widths: Vec<f32> = strokes.iter().map(|s| s.width_px).collect();
                let ro2f = |v: Vec<f32>, shape: (usize, usize)| -> PyResult<Py<PyArray2<f32>>> {
                    Ok(read_only(array_from_vec(py, shape, v)?)?.unbind())
                };
                let ro1 = |v: Vec<i32>| -> PyResult<Py<PyArray1<i32>>> {
                    Ok(read_only(array_from_vec(py, n, v)?)?.unbind())
                };
                Ok(StrokeArrays {
                    points: ro2f(points, (total, 2))?,
                    offsets: read_only(array_from_vec(py, n + 1, offsets)?)?.unbind(),
                    color: ro1(col(&|s| to_i32(s.color)))?,
                    rgb: read_only(array_from_vec(py, (n, 3), rgb)?)?.unbind(),
                    width_px: read_only(array_from_vec(py, n, widths)?)?.unbind(),
                    segment: ro1(col(&|s| s.segment))?,
                    frame: ro1(col(&|s| to_i32(s.frame)))?,
                    depth_bin: ro1(col(&|s| to_i32(s.depth_bin)))?,
                })
            })
    }

    fn upto(&self, upto: Option<i64>) -> PyResult<usize> {
        let n = self.inner.strokes.len();
        match upto {
            None => Ok(n),
            Some(u) => usize::try_from(u).ok().filter(|&u| u <= n).ok_or_else(|| {
                invalid_param(
                    "upto",
                    format!("must be in 0..={n} (the plan's strokes), got {u}"),
                )
            }),
        }
    }
}

#[pymethods]
impl Plan {
    /// Reads a plan file: `plan.mcap` (by content) or `plan.json` (by extension).
    #[staticmethod]
    fn from_file(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py.detach(|| read_plan(&path)).map_err(core_err)?;
        Ok(Self::new(inner))
    }

    /// Writes the plan as MCAP (contract 2's canonical form), atomically.
    fn to_mcap(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| write_plan_mcap(&self.inner, &path))
            .map_err(core_err)
    }

    /// Writes the plan as one JSON document `{"meta": …, "strokes": […]}`, atomically.
    fn to_json(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| write_plan_json(&self.inner, &path))
            .map_err(core_err)
    }

    /// Writes a layered SVG for pen plotters (vpype, AxiDraw, Inkscape), atomically: paper
    /// `size` as `"160x200mm"`, `"21x29.7cm"`, `"8.5x11in"` or `(width_mm, height_mm)`
    /// (default: the paper a plan drawn with pens was planned for, else 160 mm wide, the
    /// canvas' aspect), a blank `margin_mm` on every side, and
    /// `pen_order` `"by-color"` (one layer per pen) or `"exact"` (the drawing order, a pause
    /// at every pen swap). Returns what the SVG holds (layers, paths, pen changes, scale).
    #[pyo3(signature = (path, size=None, margin_mm=0.0, pen_order="by-color"))]
    fn to_svg<'py>(
        &self,
        py: Python<'py>,
        path: PathBuf,
        size: Option<&Bound<'py, PyAny>>,
        margin_mm: f64,
        pen_order: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        let layers: SvgLayers = pen_order
            .parse()
            .map_err(|reason: String| invalid_param("pen_order", reason))?;
        let paper = match size {
            None => None,
            Some(s) => match s.extract::<String>() {
                Ok(text) => Some(parse_size(&text).map_err(core_err)?),
                Err(_) => {
                    let (w, h): (f64, f64) = s.extract()?;
                    Some(check_paper_mm(w, h).map_err(core_err)?)
                }
            },
        };
        let fit = PaperFit::of_plan(&self.inner, paper, margin_mm).map_err(core_err)?;
        let summary = py
            .detach(|| {
                let (svg, summary) = plan_to_svg(&self.inner, &fit, layers);
                write_bytes(&path, svg.as_bytes()).map(|()| summary)
            })
            .map_err(core_err)?;
        let d = PyDict::new(py);
        d.set_item("layers", summary.layers)?;
        d.set_item("paths", summary.paths)?;
        d.set_item("pen_changes", summary.pen_changes)?;
        d.set_item("paper_mm", (fit.paper_width_mm, fit.paper_height_mm))?;
        d.set_item("mm_per_px", fit.mm_per_px)?;
        Ok(d)
    }

    /// The canvas after the first `upto` strokes (all when `None`): a new (H, W, 3) uint8
    /// array owned by the caller.
    #[pyo3(signature = (upto=None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        upto: Option<i64>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let upto = self.upto(upto)?;
        if upto == self.inner.strokes.len()
            && let Some(painting) = self.painting.get(py)
        {
            // The planner's own painting: copying it is cheaper than drawing N strokes again.
            return Ok(painting.bind(py).to_owned_array().into_pyarray(py));
        }
        let (canvas, paper) = (self.size(), self.inner.paper_rgb());
        let strokes = &self.inner.strokes[..upto];
        let order: Vec<usize> = (0..upto).collect();
        let (image, _) = py
            .detach(|| render_on_paper(paper, canvas, strokes, &order, &[]))
            .map_err(core_err)?;
        image_array(py, image)
    }

    /// The finished painting, (H, W, 3) uint8, read-only.
    #[getter]
    fn painting<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let img = self.painting.get_or_try_init(py, || -> PyResult<_> {
            Ok(read_only(self.render(py, None)?)?.unbind())
        })?;
        Ok(img.bind(py).clone())
    }

    /// Snapshots after 50, 250, 500, 1000 and N strokes (those ≤ N), as a new dict
    /// ``{strokes drawn: (H, W, 3) uint8 read-only array}``.
    #[getter]
    fn snapshots<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let shots = self.snapshots.get_or_try_init(py, || -> PyResult<_> {
            let (canvas, paper) = (self.size(), self.inner.paper_rgb());
            let strokes = &self.inner.strokes;
            let order: Vec<usize> = (0..strokes.len()).collect();
            let counts = snapshot_counts(strokes.len());
            let (_, shots) = py
                .detach(|| render_on_paper(paper, canvas, strokes, &order, &counts))
                .map_err(core_err)?;
            shots
                .into_iter()
                .map(|(n, img)| Ok((n, read_only(image_array(py, img)?)?.unbind())))
                .collect::<PyResult<Vec<_>>>()
        })?;
        let d = PyDict::new(py);
        for (n, img) in shots {
            d.set_item(n, img.bind(py))?;
        }
        Ok(d)
    }

    /// Number of strokes N.
    fn __len__(&self) -> usize {
        self.inner.strokes.len()
    }

    #[getter]
    fn width(&self) -> usize {
        self.size().0
    }

    #[getter]
    fn height(&self) -> usize {
        self.size().1
    }

    /// The drawing order's name (`layered`, `interleaved`, ...).
    #[getter]
    fn order(&self) -> &'static str {
        self.inner.meta.order.name()
    }

    #[getter]
    fn seed(&self) -> u64 {
        self.inner.meta.seed
    }

    /// The requested palette size, or `None` (strokes keep their sampled colours).
    #[getter]
    fn k(&self) -> Option<usize> {
        self.inner.meta.k
    }

    /// Palette colours, (P, 3) uint8; `color` indexes into it.
    #[getter]
    fn palette<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let pal = &self.inner.meta.palette;
        array_from_vec(py, (pal.len(), 3), pal.iter().flatten().copied().collect())
    }

    /// The `/plan/meta` message as a new dict (version, canvas, palette, parameters, scene,
    /// predictions, ...).
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.meta)
    }

    /// The plan's pens, a new list of dicts (`color`: palette index, `width_px`; and for a
    /// plan drawn with the user's pens `name`, `rgb`, `width_mm`): one per palette colour
    /// and width its strokes use (`Plan::pens`).
    #[getter]
    fn pens<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.pens())
    }

    /// The paper's colour, (r, g, b): the pen file's, white for a plan without pens.
    #[getter]
    fn paper(&self) -> (u8, u8, u8) {
        let [r, g, b] = self.inner.paper_rgb();
        (r, g, b)
    }

    /// Every stroke's points, (P, 2) float32 [x, y] in canvas px (y down), stroke after
    /// stroke; stroke i is `points[offsets[i]:offsets[i + 1]]`.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        Ok(self.stroke_arrays(py)?.points.bind(py).clone())
    }

    /// (N + 1,) int64 offsets of each stroke's points in `points`.
    #[getter]
    fn offsets<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i64>>> {
        Ok(self.stroke_arrays(py)?.offsets.bind(py).clone())
    }

    /// Each stroke's points as a list of N (M_i, 2) float32 views into `points`.
    #[getter]
    fn stroke_points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let arrays = self.stroke_arrays(py)?;
        let points = arrays.points.bind(py);
        let offsets = arrays.offsets.bind(py).readonly();
        let offsets = offsets.as_slice()?;
        let list = PyList::empty(py);
        for w in offsets.windows(2) {
            let slice = PySlice::new(py, w[0] as isize, w[1] as isize, 1);
            list.append(points.get_item(slice)?)?;
        }
        Ok(list)
    }

    /// (N,) int32 palette index of each stroke.
    #[getter]
    fn color<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        Ok(self.stroke_arrays(py)?.color.bind(py).clone())
    }

    /// (N, 3) uint8 colour of each stroke (`palette[color]`).
    #[getter]
    fn rgb<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        Ok(self.stroke_arrays(py)?.rgb.bind(py).clone())
    }

    /// (N,) float32 width of each stroke in px.
    #[getter]
    fn width_px<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        Ok(self.stroke_arrays(py)?.width_px.bind(py).clone())
    }

    /// (N,) int32 segment id of each stroke's prediction.
    #[getter]
    fn segment<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        Ok(self.stroke_arrays(py)?.segment.bind(py).clone())
    }

    /// (N,) int32 layered-depth frame index of each stroke.
    #[getter]
    fn frame<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        Ok(self.stroke_arrays(py)?.frame.bind(py).clone())
    }

    /// (N,) int32 depth-histogram bin of each stroke's seed (0 = farthest).
    #[getter]
    fn depth_bin<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        Ok(self.stroke_arrays(py)?.depth_bin.bind(py).clone())
    }

    fn __repr__(&self) -> String {
        let (w, h) = self.size();
        format!(
            "Plan({} strokes, {} colours, order {}, {w}x{h})",
            self.inner.strokes.len(),
            self.inner.meta.palette.len(),
            self.inner.meta.order.name()
        )
    }
}
