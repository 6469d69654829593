//! What numpy users pass, converted: array-likes of real numbers to
//! contiguous `float64`, and Python values to the JSON the testbed and sweep
//! specs are read from. Every refusal is a `HafcError` naming the argument
//! or the key.

use crate::errors::HafcError;
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::Value;

/// Any array-like of real numbers (a list, a tuple, an integer or float
/// array of any width, a strided slice, a pandas Series) as contiguous
/// `float64` values. Input of more than one dimension, complex, boolean or
/// non-numeric input, and non-finite elements are refused, naming `name`.
pub(crate) fn real_vector(
    py: Python<'_>,
    name: &str,
    obj: &Bound<'_, PyAny>,
) -> PyResult<Vec<f64>> {
    let refuse = |why: String| HafcError::new_err(format!("{name}: {why}"));
    let np = py.import("numpy")?;
    let a = np.call_method1("asarray", (obj,)).map_err(|e| {
        refuse(format!(
            "expected an array-like of real numbers ({})",
            e.value(py)
        ))
    })?;
    let dtype = a.getattr("dtype")?;
    let kind: String = dtype.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "i" | "u" | "f" | "O") {
        return Err(refuse(format!(
            "expected real numbers, got an array of {}",
            dtype.str()?
        )));
    }
    let ndim: usize = a.getattr("ndim")?.extract()?;
    if ndim != 1 {
        return Err(refuse(format!(
            "expected a 1-D array of numbers, got shape {}",
            a.getattr("shape")?.str()?
        )));
    }
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let f = np
        .call_method("ascontiguousarray", (a,), Some(&kwargs))
        .map_err(|e| refuse(format!("expected real numbers ({})", e.value(py))))?;
    let arr: numpy::PyReadonlyArray1<'_, f64> = f.extract()?;
    let v = arr.as_slice()?.to_vec();
    if let Some(i) = v.iter().position(|x| !x.is_finite()) {
        return Err(HafcError::new_err(format!(
            "{name}[{i}]: must be finite, got {}",
            v[i]
        )));
    }
    Ok(v)
}

/// A Python value (dicts, lists, tuples, numbers including numpy scalars,
/// strings, booleans, None) as JSON; `path` is the key it sits at, for the
/// errors: a non-finite number is a `HafcError` naming it, a value of
/// another type a `TypeError` naming it.
pub(crate) fn json_of(obj: &Bound<'_, PyAny>, path: &str) -> PyResult<Value> {
    let at = |key: &str| {
        if path.is_empty() {
            key.to_string()
        } else {
            format!("{path}.{key}")
        }
    };
    if obj.is_none() {
        Ok(Value::Null)
    } else if let Ok(b) = obj.cast::<PyBool>() {
        Ok(Value::Bool(b.is_true()))
    } else if obj.is_instance_of::<PyInt>() {
        match obj.extract::<i64>() {
            Ok(i) => Ok(Value::from(i)),
            Err(_) => Ok(Value::from(obj.extract::<u64>().map_err(|_| {
                HafcError::new_err(format!("{path}: the integer is out of range"))
            })?)),
        }
    } else if obj.is_instance_of::<PyFloat>() {
        let x: f64 = obj.extract()?;
        if !x.is_finite() {
            return Err(HafcError::new_err(format!(
                "{path}: must be finite, got {x}"
            )));
        }
        Ok(Value::from(x))
    } else if let Ok(s) = obj.cast::<PyString>() {
        Ok(Value::String(s.to_cow()?.into_owned()))
    } else if let Ok(d) = obj.cast::<PyDict>() {
        let mut m = serde_json::Map::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| PyTypeError::new_err(format!("{}: keys must be strings", at("?"))))?;
            let value = json_of(&v, &at(&k))?;
            m.insert(k, value);
        }
        Ok(Value::Object(m))
    } else if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let items = obj
            .try_iter()?
            .enumerate()
            .map(|(i, v)| json_of(&v?, &format!("{path}[{i}]")))
            .collect::<PyResult<Vec<_>>>()?;
        Ok(Value::Array(items))
    } else if obj.hasattr("dtype")?
        && obj.hasattr("item")?
        && obj.getattr("ndim")?.extract::<usize>().ok() == Some(0)
    {
        // a numpy scalar (np.float32(1.5), np.int64(3), np.bool_(True))
        json_of(&obj.call_method0("item")?, path)
    } else if obj.hasattr("tolist")? {
        // a numpy array: its elements, as a list
        json_of(&obj.call_method0("tolist")?, path)
    } else {
        Err(PyTypeError::new_err(format!(
            "{path}: expected a number, a string, a boolean, a list or a dict, got {}",
            obj.get_type().name()?
        )))
    }
}
