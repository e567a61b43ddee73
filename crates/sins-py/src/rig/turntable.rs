//! `sins_rig::turntable`: the turntable and its errors.

use pyo3::prelude::*;
use pyo3::types::PyType;

use super::{dumps, loads, to_json};
use crate::errors::{json_err, Result};
use sins_rig::turntable::Turntable;
use sins_rig::RigError;

/// The turntable: mount matrix Q (`x_s = Q x_p`), turn profile and the table's errors.
#[pyclass(name = "Turntable", module = "sins_py", frozen)]
#[derive(Clone)]
pub struct PyTurntable(pub Turntable);
serde_class!(PyTurntable, "Turntable", Turntable, |v| v.validate(), {
    /// An ideal table (Q = I, 10 deg/s, 10 deg/s², no errors).
    #[new]
    fn new() -> Self {
        PyTurntable(Turntable::ideal())
    }
});
