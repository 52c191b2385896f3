//! Values across the boundary: Python dicts and lists to JSON (the form `vehicle_sim`
//! reads settings and scenario pins in) and back, seeds, and the actions array, each
//! checked with an error that names what was expected.

use crate::errors::{bad_value, type_error};
use numpy::{dtype, PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};
use vehicle_sim::{ScenarioPin, SimError, ACTION_SIZE};

/// A Python value (dict, list, tuple, str, int, float, bool, None, or a NumPy scalar)
/// as JSON; `path` names it in errors (`config.road.friction`).
pub fn to_json(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if obj.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = obj.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if obj.is_instance_of::<PyInt>() {
        return int_to_json(obj, path);
    }
    if obj.is_instance_of::<PyFloat>() {
        return float_to_json(obj.extract()?, path);
    }
    if let Ok(s) = obj.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (key, value) in d.iter() {
            let Ok(key) = key.cast::<PyString>() else {
                return Err(type_error(&format!("the keys of {path}"), "str", key.get_type().name()?));
            };
            let key = key.to_str()?;
            let child = if path.is_empty() { key.to_owned() } else { format!("{path}.{key}") };
            map.insert(key.to_owned(), to_json(&value, &child)?);
        }
        return Ok(Value::Object(map));
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj.try_iter()?.enumerate().map(|(i, item)| to_json(&item?, &format!("{path}[{i}]")));
        return items.collect::<PyResult<Vec<_>>>().map(Value::Array);
    }
    // NumPy scalars: integers have `__index__`, floats `__float__`.
    if obj.hasattr("__index__")? {
        return int_to_json(obj, path);
    }
    if obj.hasattr("__float__")? && !obj.is_instance_of::<PyUntypedArray>() {
        return float_to_json(obj.extract()?, path);
    }
    Err(type_error(path, "a dict, list, str, int, float, bool or None", obj.get_type().name()?))
}

fn int_to_json(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    if let Ok(u) = obj.extract::<u64>() {
        return Ok(Value::Number(u.into()));
    }
    match obj.extract::<i64>() {
        Ok(i) => Ok(Value::Number(i.into())),
        Err(_) => Err(bad_value(path, "an integer within 64 bits", obj.repr()?)),
    }
}

fn float_to_json(x: f64, path: &str) -> PyResult<Value> {
    Number::from_f64(x).map(Value::Number).ok_or_else(|| bad_value(path, "a finite number", x))
}

/// JSON as the Python value it came from (objects become dicts).
pub fn to_py<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_u64(), n.as_i64()) {
            (Some(u), _) => u.into_pyobject(py)?.into_any(),
            (None, Some(i)) => i.into_pyobject(py)?.into_any(),
            _ => n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(items) => {
            PyList::new(py, items.iter().map(|v| to_py(py, v)).collect::<PyResult<Vec<_>>>()?)?.into_any()
        }
        Value::Object(map) => {
            let dict = PyDict::new(py);
            for (k, v) in map {
                dict.set_item(k, to_py(py, v)?)?;
            }
            dict.into_any()
        }
    })
}

/// A seed: a Python integer in [0, 2⁶⁴).
pub fn seed(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    if !obj.hasattr("__index__")? || obj.is_instance_of::<PyBool>() {
        return Err(type_error("seed", "an int or None", obj.get_type().name()?));
    }
    obj.extract::<u64>().map_err(|_| {
        bad_value("seed", "an integer in [0, 2**64)", obj.repr().map(|r| r.to_string()).unwrap_or_default())
    })
}

/// A fresh seed from the operating system's entropy, for `seed=None`.
pub fn entropy_seed(py: Python<'_>) -> PyResult<u64> {
    let bytes: Vec<u8> = py.import("os")?.call_method1("urandom", (8,))?.extract()?;
    Ok(u64::from_le_bytes(bytes.try_into().expect("os.urandom(8) returns 8 bytes")))
}

/// `obj` as a numpy array of element type `T` (named `type_name` in messages) and exactly
/// `shape`, or the TypeError / ValueError that names `name` and what was expected.
fn typed_array<'a, 'py, T: numpy::Element>(
    obj: &'a Bound<'py, PyAny>,
    name: &str,
    type_name: &str,
    shape: &[usize],
) -> PyResult<&'a Bound<'py, PyUntypedArray>> {
    let dims = shape.iter().map(usize::to_string).collect::<Vec<_>>().join(", ");
    let shape_text = if shape.len() == 1 { format!("({dims},)") } else { format!("({dims})") };
    let expected = format!("a numpy.ndarray of {type_name} with shape {shape_text}");
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(type_error(name, &expected, obj.get_type().name()?));
    };
    let got = untyped.dtype();
    if !got.is_equiv_to(&dtype::<T>(obj.py())) {
        return Err(type_error(name, &expected, format!("dtype {}", got.str()?)));
    }
    if untyped.shape() != shape {
        return Err(bad_value(name, &format!("of shape {shape_text}"), format!("{:?}", untyped.shape())));
    }
    Ok(untyped)
}

/// The actions of a step: a float32 array of shape (`num_envs`, 2), any strides,
/// copied so that Rust works on memory no Python thread can change meanwhile.
pub fn actions(obj: &Bound<'_, PyAny>, num_envs: usize) -> PyResult<Vec<f32>> {
    let untyped = typed_array::<f32>(obj, "actions", "float32", &[num_envs, ACTION_SIZE])?;
    let array = untyped.cast::<PyArray2<f32>>()?.try_readonly().map_err(|e| bad_value("actions", "readable", e))?;
    // `as_slice` also accepts Fortran order, whose memory is column-major: only a
    // C-contiguous array can be copied as it lies.
    Ok(match array.as_slice() {
        Ok(contiguous) if untyped.is_c_contiguous() => contiguous.to_vec(),
        _ => array.as_array().iter().copied().collect(),
    })
}

/// A per-env mask: a numpy bool array of shape (`num_envs`,).
pub fn mask(obj: &Bound<'_, PyAny>, num_envs: usize) -> PyResult<Vec<bool>> {
    let untyped = typed_array::<bool>(obj, "active", "bool", &[num_envs])?;
    let array = untyped.cast::<PyArray1<bool>>()?.try_readonly().map_err(|e| bad_value("active", "readable", e))?;
    Ok(array.as_array().iter().copied().collect())
}

/// Scenario pins for a reset: `None`, or a list with one dict (or `None`) per env.
pub fn scenario_pins(obj: Option<&Bound<'_, PyAny>>, num_envs: usize) -> PyResult<Option<Vec<Option<ScenarioPin>>>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let expected = format!("a list of {num_envs} dicts or None (one per env)");
    if !(obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>()) {
        return Err(type_error("scenarios", &expected, obj.get_type().name()?));
    }
    let mut pins = Vec::with_capacity(num_envs);
    for (i, item) in obj.try_iter()?.enumerate() {
        let item = item?;
        if item.is_none() {
            pins.push(None);
            continue;
        }
        if !item.is_instance_of::<PyDict>() {
            return Err(type_error(&format!("scenarios[{i}]"), "a dict or None", item.get_type().name()?));
        }
        let value = to_json(&item, &format!("scenarios[{i}]"))?;
        let pin = serde_path_to_error::deserialize(value).map_err(|e| {
            crate::errors::value_error(SimError::InvalidScenario {
                env: Some(i),
                field: e.path().to_string(),
                reason: e.inner().to_string(),
            })
        })?;
        pins.push(Some(pin));
    }
    Ok(Some(pins))
}

/// Settings overrides: `None` or a dict shaped like `BatchSim.default_config()`.
pub fn config_overrides(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Value> {
    match obj.filter(|o| !o.is_none()) {
        None => Ok(Value::Object(Map::new())),
        Some(o) if o.is_instance_of::<PyDict>() => to_json(o, ""),
        Some(o) => Err(type_error("config", "a dict of settings or None", o.get_type().name()?)),
    }
}
