//! Python bindings for `sins-core` and `sins-rig` (the private native module `sins_py._sins_py`).
use pyo3::prelude::*;

/// The native module; `python/sins_py/__init__.py` re-exports it.
#[pymodule]
fn _sins_py(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
