//! Conversions between Rust values and Python/NumPy objects.

use std::borrow::Cow;

use ld_core::render::RgbImage;
use numpy::ndarray::{Array, Dimension, IntoDimension};
use numpy::{
    Element, IntoPyArray, PyArray, PyArray3, PyReadonlyArrayDyn, PyUntypedArray,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A Rust value with `serde::Serialize` as a Python object (dicts, lists, numbers, strings),
/// through the standard `json` module.
pub(crate) fn to_py<'py>(
    py: Python<'py>,
    value: &impl serde::Serialize,
) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value).map_err(|e| PyValueError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// `json.dumps` fallback for NumPy scalars and arrays (anything with `tolist`).
#[pyfunction]
fn json_default<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
    if obj.hasattr("tolist")? {
        return obj.call_method0("tolist");
    }
    Err(PyTypeError::new_err(format!(
        "{} is not JSON serialisable",
        obj.get_type().name()?
    )))
}

/// A Python object (typically a dict) as JSON; NumPy scalars and arrays become numbers and
/// lists. NaN and infinities are refused (JSON has none).
pub(crate) fn from_py(obj: &Bound<'_, PyAny>) -> PyResult<serde_json::Value> {
    let py = obj.py();
    let kwargs = PyDict::new(py);
    kwargs.set_item("allow_nan", false)?;
    kwargs.set_item("default", wrap_pyfunction!(json_default, py)?)?;
    let text: String = py
        .import("json")?
        .call_method("dumps", (obj,), Some(&kwargs))?
        .extract()?;
    serde_json::from_str(&text).map_err(|e| PyValueError::new_err(e.to_string()))
}

/// Marks an array read-only (for arrays whose data the object owning them must keep).
pub(crate) fn read_only<T>(array: Bound<'_, T>) -> PyResult<Bound<'_, T>> {
    array
        .as_any()
        .getattr("flags")?
        .setattr("writeable", false)?;
    Ok(array)
}

/// Moves a row-major buffer into a NumPy array of the given shape, without copying.
pub(crate) fn array_from_vec<T: Element, D: Dimension>(
    py: Python<'_>,
    shape: impl IntoDimension<Dim = D>,
    data: Vec<T>,
) -> PyResult<Bound<'_, PyArray<T, D>>> {
    let array = Array::from_shape_vec(shape.into_dimension(), data)
        .map_err(|e| PyValueError::new_err(format!("internal shape error: {e}")))?;
    Ok(array.into_pyarray(py))
}

/// An RGB image as an (H, W, 3) uint8 array, moved without copying.
pub(crate) fn image_array(py: Python<'_>, image: RgbImage) -> PyResult<Bound<'_, PyArray3<u8>>> {
    array_from_vec(py, (image.height_px, image.width_px, 3), image.data)
}

/// The dtype name of an array, as NumPy spells it (`uint8`, `float64`, ...).
pub(crate) fn dtype_name(array: &Bound<'_, PyUntypedArray>) -> String {
    array
        .dtype()
        .str()
        .map_or_else(|_| "unknown".to_string(), |s| s.to_string())
}

/// The elements of an array in row-major (C) order, whatever its memory layout: borrowed
/// when the array is C-contiguous, collected otherwise.
pub(crate) fn row_major<'a, T: Element + Copy>(
    view: &'a PyReadonlyArrayDyn<'_, T>,
) -> Cow<'a, [T]> {
    // `as_slice` also accepts Fortran-contiguous arrays (memory order): only take it for C order.
    match view.as_slice() {
        Ok(s) if view.is_c_contiguous() => Cow::Borrowed(s),
        _ => Cow::Owned(view.as_array().iter().copied().collect()),
    }
}

/// How a function taking keyword parameters names them in its errors.
#[derive(Debug)]
pub(crate) struct KwargsCall {
    /// The function as Python shows it, e.g. `plan()`.
    pub function: &'static str,
    /// What its parameters are, e.g. `planner parameters`.
    pub what: &'static str,
    /// The parameters of its signature, listed first (the others follow, sorted).
    pub leading: &'static [&'static str],
}

/// Keyword arguments as one of the crates' parameter structs, through serde: `T` fills what
/// is not given from its `Default` and refuses unknown fields
/// (`#[serde(default, deny_unknown_fields)]`). The errors are Python's:
///
/// - an unknown keyword: `TypeError` naming it and listing the known ones;
/// - a value of the wrong type (a string for a number, anything but a bool for a flag):
///   `TypeError` naming the parameter;
/// - a value the field cannot hold (a negative count) or does not know (an unknown order):
///   `invalid(name, reason)`, the crate's parameter error.
///
/// Range rules are the struct's own `validate()`, not checked here.
pub(crate) fn from_kwargs<T>(
    kwargs: &Bound<'_, PyDict>,
    call: &KwargsCall,
    invalid: impl Fn(&'static str, String) -> PyErr,
) -> PyResult<T>
where
    T: serde::de::DeserializeOwned + serde::Serialize + Default,
{
    let fields = struct_fields::<T>();
    // pythonize reads a bool as the value's truthiness: a flag given "no" must not mean True.
    let defaults = serde_json::to_value(T::default())
        .map_err(|e| PyValueError::new_err(format!("internal: default parameters ({e})")))?;
    for (key, value) in kwargs.iter() {
        let key: String = key.extract()?;
        let flag = defaults
            .get(&key)
            .is_some_and(serde_json::Value::is_boolean);
        if flag && value.extract::<bool>().is_err() {
            return Err(PyTypeError::new_err(format!(
                "{} argument '{key}' must be a bool, got {}",
                call.function,
                value.get_type().name()?
            )));
        }
    }
    // A keyword not given takes `T::default()`'s value (not serde's field default, which is
    // what a recorded file that lacks the field means).
    let merged = pythonize::pythonize(kwargs.py(), &defaults)
        .map_err(|e| PyValueError::new_err(format!("internal: default parameters ({e})")))?
        .cast_into::<PyDict>()?;
    merged.update(kwargs.as_mapping())?;
    let whole = match pythonize::depythonize::<T>(merged.as_any()) {
        Ok(params) => return Ok(params),
        Err(e) => e,
    };
    // serde does not say which field failed: find the keyword that fails on its own.
    for (key, value) in kwargs.iter() {
        let one = PyDict::new(kwargs.py());
        one.set_item(&key, &value)?;
        let Err(err) = pythonize::depythonize::<T>(one.as_any()) else {
            continue;
        };
        let key: String = key.extract()?;
        let Some(&name) = fields.iter().find(|f| **f == key) else {
            return Err(unexpected_keyword(call, fields, &key));
        };
        return Err(value_error(call, name, &value, err.into(), invalid));
    }
    Err(whole.into())
}

/// `TypeError`: `key` is none of `fields`.
fn unexpected_keyword(call: &KwargsCall, fields: &[&str], key: &str) -> PyErr {
    let mut rest: Vec<&str> = fields
        .iter()
        .copied()
        .filter(|f| !call.leading.contains(f))
        .collect();
    rest.sort_unstable();
    let known: Vec<&str> = call.leading.iter().copied().chain(rest).collect();
    PyTypeError::new_err(format!(
        "{} got an unexpected keyword argument '{key}' ({}: {})",
        call.function,
        call.what,
        known.join(", ")
    ))
}

/// The Python error for a keyword whose value serde refused.
fn value_error(
    call: &KwargsCall,
    name: &'static str,
    value: &Bound<'_, PyAny>,
    err: PyErr,
    invalid: impl Fn(&'static str, String) -> PyErr,
) -> PyErr {
    let py = value.py();
    if err.is_instance_of::<PyTypeError>(py) {
        PyTypeError::new_err(format!(
            "{} argument '{name}': {}",
            call.function,
            err.value(py)
        ))
    } else if err.is_instance_of::<PyOverflowError>(py) {
        invalid(
            name,
            format!("out of range, got {value} ({})", err.value(py)),
        )
    } else {
        invalid(name, err.value(py).to_string())
    }
}

/// The field names of a struct, as its `#[derive(Deserialize)]` hands them to a deserializer.
fn struct_fields<T: serde::de::DeserializeOwned>() -> &'static [&'static str] {
    use serde::de::{Error, Visitor, value::Error as Stop};

    struct Fields(&'static [&'static str]);

    impl<'de> serde::Deserializer<'de> for &mut Fields {
        type Error = Stop;

        fn deserialize_any<V: Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop::custom("not a struct"))
        }

        fn deserialize_struct<V: Visitor<'de>>(
            self,
            _name: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Stop> {
            self.0 = fields;
            Err(Stop::custom("only the field names were asked for"))
        }

        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }

    let mut fields = Fields(&[]);
    // Always an error: the deserializer stops as soon as it has the names.
    let _ = T::deserialize(&mut fields);
    fields.0
}
