//! Plain Python values ⇄ `serde_json` values: how the core's serde types (configurations,
//! priors, noise models) cross the boundary as dicts without a hand mapping per field.

use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use serde_json::{Map, Number, Value};

use crate::errors::{config, Result};

/// `repr(v)` cut to 40 characters for a message, `?` if even that fails.
pub fn repr(v: &Bound<'_, PyAny>) -> String {
    crate::args::short_repr(v)
}

/// A plain Python value as JSON: None, bool, int, float (numpy scalars included: anything with
/// `__index__` or `__float__`), str, dict with str keys, list or tuple. `what` names the value in
/// the `ConfigError` of anything else, and of NaN or infinity (JSON has neither; no field of the
/// core's configurations accepts them).
pub fn py_to_json(v: &Bound<'_, PyAny>, what: &str) -> Result<Value> {
    if v.is_none() {
        return Ok(Value::Null);
    }
    if let Ok(b) = v.cast::<PyBool>() {
        return Ok(Value::Bool(b.is_true()));
    }
    if let Ok(s) = v.cast::<PyString>() {
        return Ok(Value::String(s.to_str()?.to_owned()));
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut m = Map::new();
        for (k, x) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| config(format!("{what}: expected str keys, got {}", repr(&k))))?;
            let x = py_to_json(&x, &format!("{what}.{k}"))?;
            m.insert(k, x);
        }
        return Ok(Value::Object(m));
    }
    if v.cast::<PyList>().is_ok() || v.cast::<PyTuple>().is_ok() {
        let mut items = Vec::new();
        for (i, x) in v.try_iter()?.enumerate() {
            items.push(py_to_json(&x?, &format!("{what}[{i}]"))?);
        }
        return Ok(Value::Array(items));
    }
    // Integers before floats: `extract::<i64>` takes `__index__` only, so 2.5 is not truncated.
    if let Ok(i) = v.extract::<i64>() {
        return Ok(i.into());
    }
    if let Ok(x) = v.extract::<f64>() {
        return Number::from_f64(x)
            .map(Value::Number)
            .ok_or_else(|| config(format!("{what}: expected a finite number, got {x}")));
    }
    Err(config(format!(
        "{what}: expected a plain value (number, bool, str, None, dict or list), got {}",
        repr(v)
    )))
}

/// A JSON value as the plain Python value `json.loads` would give.
pub fn json_to_py<'py>(py: Python<'py>, v: &Value) -> Result<Bound<'py, PyAny>> {
    Ok(match v {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => PyBool::new(py, *b).to_owned().into_any(),
        Value::Number(n) => match (n.as_i64(), n.as_u64()) {
            (Some(i), _) => PyInt::new(py, i).into_any(),
            (None, Some(u)) => PyInt::new(py, u).into_any(),
            // serde_json holds finite floats only.
            _ => PyFloat::new(py, n.as_f64().unwrap_or(f64::NAN)).into_any(),
        },
        Value::String(s) => PyString::new(py, s).into_any(),
        Value::Array(a) => {
            let l = PyList::empty(py);
            for x in a {
                l.append(json_to_py(py, x)?)?;
            }
            l.into_any()
        }
        Value::Object(m) => {
            let d = PyDict::new(py);
            for (k, x) in m {
                d.set_item(k, json_to_py(py, x)?)?;
            }
            d.into_any()
        }
    })
}

/// `serde_json::to_value` with the error as a Python exception.
pub fn to_json_value<T: serde::Serialize>(v: &T) -> Result<Value> {
    serde_json::to_value(v).map_err(crate::errors::json_err)
}
