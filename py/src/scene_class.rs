//! `ldcore.Scene`: a validated contract-1 scene (photo, depth, panoptic segmentation).
//!
//! The rules of the contract live in `ld_core::Scene::from_arrays`; this module only turns
//! Python array-likes into its arrays (converting dtypes losslessly) and back.

use std::path::PathBuf;

use ld_core::scene::{
    Dim, KeyArray, MetaJson, SCENE_KEYS, SCENE_VERSION, SceneArrays, SceneKey, Segment,
};
use numpy::{
    Element, PyArray1, PyArray2, PyArray3, PyArrayDescrMethods, PyArrayDyn, PyArrayMethods,
    PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::IntoPyObjectExt;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{array_from_vec, dtype_name, from_py, read_only, row_major, to_py};
use crate::errors::{core_err, scene_invalid};

/// A validated scene (contract 1). Immutable: its arrays are read-only views of the
/// scene's own data, made once on first access.
#[pyclass(frozen, module = "ldcore._ldcore", name = "Scene")]
pub(crate) struct Scene {
    pub(crate) inner: ld_core::Scene,
    image: PyOnceLock<Py<PyArray3<u8>>>,
    depth: PyOnceLock<Py<PyArray2<f32>>>,
    panoptic: PyOnceLock<Py<PyArray2<i32>>>,
    segment_id: PyOnceLock<Py<PyArray1<i32>>>,
    segment_isthing: PyOnceLock<Py<PyArray1<u8>>>,
    segment_category: PyOnceLock<Py<PyArray1<i32>>>,
    segment_score: PyOnceLock<Py<PyArray1<f32>>>,
}

impl Scene {
    pub(crate) fn wrap(inner: ld_core::Scene) -> Self {
        Self {
            inner,
            image: PyOnceLock::new(),
            depth: PyOnceLock::new(),
            panoptic: PyOnceLock::new(),
            segment_id: PyOnceLock::new(),
            segment_isthing: PyOnceLock::new(),
            segment_category: PyOnceLock::new(),
            segment_score: PyOnceLock::new(),
        }
    }

    fn hw(&self) -> (usize, usize) {
        (self.inner.height_px, self.inner.width_px)
    }

    fn segments<T>(&self, f: impl Fn(&Segment) -> T) -> Vec<T> {
        self.inner.segments.iter().map(f).collect()
    }
}

/// Returns the cached read-only array, making it with `make` the first time.
fn cached<'py, A>(
    py: Python<'py>,
    cell: &PyOnceLock<Py<A>>,
    make: impl FnOnce() -> PyResult<Bound<'py, A>>,
) -> PyResult<Bound<'py, A>> {
    let array = cell.get_or_try_init(py, || -> PyResult<Py<A>> {
        Ok(read_only(make()?)?.unbind())
    })?;
    Ok(array.bind(py).clone())
}

/// One array of contract 1 from any array-like, checked and converted to the key's dtype.
///
/// The key's own dtype is taken as it is. Integer and boolean arrays are accepted for an
/// integer key when every value fits its dtype; any real array is accepted for a float key.
/// Anything else is a `SceneError` naming the key.
fn contract_array<T: Element + Copy>(
    value: &Bound<'_, PyAny>,
    key: &SceneKey,
) -> PyResult<KeyArray<T>> {
    let (want, key) = (key.dtype, key.name);
    let py = value.py();
    let np = py.import("numpy")?;
    let array = np
        .call_method1("asarray", (value,))
        .map_err(|e| scene_invalid(key, format!("cannot be read as an array ({e})")))?;
    let untyped = array.cast::<PyUntypedArray>()?;
    let target = numpy::dtype::<T>(py);
    let source = untyped.dtype();
    let converted = if source.is_equiv_to(&target) {
        array.clone()
    } else {
        let (from, to) = (source.kind(), target.kind());
        let integer = |k: u8| matches!(k, b'b' | b'i' | b'u');
        let wrong = || {
            scene_invalid(
                key,
                format!("must have dtype {want}, got {}", dtype_name(untyped)),
            )
        };
        if to == b'f' && (integer(from) || from == b'f') {
            array.call_method1("astype", (&target,))?
        } else if integer(to) && integer(from) {
            let cast = array.call_method1("astype", (&target,))?;
            let same: bool = np.call_method1("array_equal", (&cast, &array))?.extract()?;
            if !same {
                return Err(scene_invalid(
                    key,
                    format!(
                        "must have dtype {want}; its {} values do not all fit",
                        dtype_name(untyped)
                    ),
                ));
            }
            cast
        } else {
            return Err(wrong());
        }
    };
    let typed = converted.cast_into::<PyArrayDyn<T>>()?;
    let view = typed.readonly();
    Ok(KeyArray {
        shape: view.shape().to_vec(),
        data: row_major(&view).into_owned(),
    })
}

/// The `meta` of `from_arrays` as JSON (an empty object when not given).
fn meta_value(meta: Option<&Bound<'_, PyAny>>) -> PyResult<serde_json::Value> {
    match meta {
        Some(m) => from_py(m).map_err(|e| {
            scene_invalid(
                SceneKey::META_JSON.name,
                format!("must be JSON-serialisable ({e})"),
            )
        }),
        None => Ok(serde_json::Value::Object(serde_json::Map::new())),
    }
}

#[pymethods]
impl Scene {
    /// Reads and validates a `scene.npz` (contract 1).
    #[staticmethod]
    fn from_npz(py: Python<'_>, path: PathBuf) -> PyResult<Self> {
        let inner = py
            .detach(|| ld_core::Scene::read_npz(&path))
            .map_err(core_err)?;
        Ok(Self::wrap(inner))
    }

    /// Builds a scene from arrays with the rules of contract 1; errors name the key.
    #[staticmethod]
    #[pyo3(signature = (image, depth, panoptic, segment_id, segment_isthing, segment_category=None, segment_score=None, meta=None))]
    #[allow(clippy::too_many_arguments)]
    fn from_arrays(
        image: &Bound<'_, PyAny>,
        depth: &Bound<'_, PyAny>,
        panoptic: &Bound<'_, PyAny>,
        segment_id: &Bound<'_, PyAny>,
        segment_isthing: &Bound<'_, PyAny>,
        segment_category: Option<&Bound<'_, PyAny>>,
        segment_score: Option<&Bound<'_, PyAny>>,
        meta: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let arrays = SceneArrays {
            version: KeyArray::scalar(SCENE_VERSION),
            image: contract_array(image, &SceneKey::IMAGE)?,
            depth: contract_array(depth, &SceneKey::DEPTH)?,
            panoptic: contract_array(panoptic, &SceneKey::PANOPTIC)?,
            segment_id: contract_array(segment_id, &SceneKey::SEGMENT_ID)?,
            segment_isthing: contract_array(segment_isthing, &SceneKey::SEGMENT_ISTHING)?,
            segment_category: segment_category
                .map(|v| contract_array(v, &SceneKey::SEGMENT_CATEGORY))
                .transpose()?,
            segment_score: segment_score
                .map(|v| contract_array(v, &SceneKey::SEGMENT_SCORE))
                .transpose()?,
            meta_json: MetaJson::Value(meta_value(meta)?),
        };
        let inner = ld_core::Scene::from_arrays(arrays).map_err(core_err)?;
        Ok(Self::wrap(inner))
    }

    /// Builds a scene from any object with the contract-1 attributes (`image`, `depth`,
    /// `panoptic`, `segment_id`, `segment_isthing`, `segment_category`, `segment_score`,
    /// `meta`), such as the `Scene` that `ldcore.perception.perceive` returns.
    #[staticmethod]
    fn from_perception(scene: &Bound<'_, PyAny>) -> PyResult<Self> {
        let get = |name: &str| scene.getattr(name);
        Self::from_arrays(
            &get("image")?,
            &get("depth")?,
            &get("panoptic")?,
            &get("segment_id")?,
            &get("segment_isthing")?,
            Some(&get("segment_category")?),
            Some(&get("segment_score")?),
            Some(&get("meta")?),
        )
    }

    /// Writes the scene as a `scene.npz` (atomically: a temporary file renamed into place).
    fn to_npz(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        py.detach(|| self.inner.write_npz(&path)).map_err(core_err)
    }

    #[getter]
    fn width(&self) -> usize {
        self.inner.width_px
    }

    #[getter]
    fn height(&self) -> usize {
        self.inner.height_px
    }

    #[getter]
    fn num_segments(&self) -> usize {
        self.inner.segments.len()
    }

    /// The photo, (H, W, 3) uint8 RGB, read-only.
    #[getter]
    fn image<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let (h, w) = self.hw();
        cached(py, &self.image, || {
            array_from_vec(py, (h, w, 3), self.inner.image.clone())
        })
    }

    /// Relative depth, (H, W) float32 in [0, 1], 1 = nearest; read-only.
    #[getter]
    fn depth<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let (h, w) = self.hw();
        cached(py, &self.depth, || {
            array_from_vec(py, (h, w), self.inner.depth.clone())
        })
    }

    /// Segment id of each pixel, (H, W) int32; read-only.
    #[getter]
    fn panoptic<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<i32>>> {
        let (h, w) = self.hw();
        cached(py, &self.panoptic, || {
            array_from_vec(py, (h, w), self.inner.panoptic.clone())
        })
    }

    #[getter]
    fn segment_id<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        cached(py, &self.segment_id, || {
            array_from_vec(py, self.num_segments(), self.segments(|s| s.id))
        })
    }

    #[getter]
    fn segment_isthing<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u8>>> {
        cached(py, &self.segment_isthing, || {
            array_from_vec(
                py,
                self.num_segments(),
                self.segments(|s| u8::from(s.is_thing)),
            )
        })
    }

    #[getter]
    fn segment_category<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<i32>>> {
        cached(py, &self.segment_category, || {
            array_from_vec(py, self.num_segments(), self.segments(|s| s.category))
        })
    }

    #[getter]
    fn segment_score<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f32>>> {
        cached(py, &self.segment_score, || {
            array_from_vec(py, self.num_segments(), self.segments(|s| s.score))
        })
    }

    /// The scene's `meta_json` as a new dict.
    #[getter]
    fn meta<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.meta)
    }

    /// The arrays of the archive by contract-1 key (``meta`` as a dict), e.g. for
    /// ``np.savez`` or ``ldcore.perception.write_scene``.
    fn arrays<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(slf.py());
        // Every key but the version, with `meta_json` as the `meta` dict.
        for key in &SCENE_KEYS[1..] {
            let name = if *key == SceneKey::META_JSON {
                "meta"
            } else {
                key.name
            };
            d.set_item(name, slf.getattr(name)?)?;
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let things = self.inner.segments.iter().filter(|s| s.is_thing).count();
        format!(
            "Scene({}x{}, {} segments, {} things)",
            self.inner.width_px,
            self.inner.height_px,
            self.inner.segments.len(),
            things
        )
    }
}

/// Contract 1's table for Python: a tuple of `(key, dtype, shape)` in the table's order, the
/// shape a tuple of `"H"`, `"W"`, `"S"`, `"B"` (sizes shared between keys) and fixed ints,
/// e.g. `("image", "uint8", ("H", "W", 3))`, `("version", "int32", ())`.
pub(crate) fn scene_keys(py: Python<'_>) -> PyResult<Bound<'_, PyTuple>> {
    let rows = SCENE_KEYS
        .iter()
        .map(|key| {
            let dims = key
                .shape
                .iter()
                .map(|&d| match d {
                    Dim::Fixed(n) => n.into_bound_py_any(py),
                    symbolic => symbolic.symbol().into_bound_py_any(py),
                })
                .collect::<PyResult<Vec<_>>>()?;
            (key.name, key.dtype, PyTuple::new(py, dims)?).into_pyobject(py)
        })
        .collect::<PyResult<Vec<_>>>()?;
    PyTuple::new(py, rows)
}
