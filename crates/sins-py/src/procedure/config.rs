//! `ProcedureConfig` through the core's serde layout: keyword arguments and `from_dict`
//! overlay the JSON form of the defaults, `to_dict`, the getters and pickling read it back (see
//! [`view`] for the four fields whose Python form differs).

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyType};
use serde_json::{Map, Value};
use sins_core::procedure::ProcedureConfig;

use crate::array::{mat3, out_mat3, rows3};
use crate::errors::{config, core_err, json_err, Error, Result, SinsError};
use crate::frame::{frame_arg, PyLocalFrame, PySite};
use crate::json::{json_to_py, py_to_json, repr, to_json_value};

/// The Python view of a `ProcedureConfig`, field by field: the core's serde layout, except for
/// the four fields Python callers give in another form (the only hand mapping):
/// `q_sensor_from_platform` as a list of rows (serde: nalgebra's column-major array of 9),
/// `output_frame` by name (`"ONHE"`; serde: `"Onhe"`), the fields of `two_vector` flattened to
/// `two_vector_<field>`, and `site` (a dict as in serde; on input also a `Site` or a dict without
/// `height_m` / `gravity_m_s2`, normal gravity filled in).
fn view(c: &ProcedureConfig) -> Result<Vec<(String, Value)>> {
    let mut m = Vec::new();
    for (k, v) in fields_in_order(c)? {
        match (k.as_str(), v) {
            ("q_sensor_from_platform", _) => {
                let q = rows3(&c.q_sensor_from_platform);
                m.push((
                    k,
                    q.chunks(3).map(|r| r.to_vec()).collect::<Vec<_>>().into(),
                ));
            }
            ("output_frame", _) => m.push((k, c.output_frame.name().into())),
            (TWO_VECTOR, Value::Object(tv)) => {
                m.extend(
                    tv.into_iter()
                        .map(|(f, x)| (format!("{TWO_VECTOR}_{f}"), x)),
                );
            }
            (_, v) => m.push((k, v)),
        }
    }
    Ok(m)
}

/// The top-level fields of `c`'s serde layout in declaration order (`serde_json::Map` sorts
/// its keys; the Python dict and repr keep the struct's order).
fn fields_in_order(c: &ProcedureConfig) -> Result<Vec<(String, Value)>> {
    struct Fields(Vec<(String, Value)>);
    impl<'de> serde::Deserialize<'de> for Fields {
        fn deserialize<D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
            struct Entries;
            impl<'de> serde::de::Visitor<'de> for Entries {
                type Value = Fields;
                fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                    f.write_str("a map")
                }
                fn visit_map<A: serde::de::MapAccess<'de>>(
                    self,
                    mut a: A,
                ) -> std::result::Result<Fields, A::Error> {
                    let mut v = Vec::new();
                    while let Some(e) = a.next_entry()? {
                        v.push(e);
                    }
                    Ok(Fields(v))
                }
            }
            d.deserialize_map(Entries)
        }
    }
    let text = serde_json::to_string(c).map_err(json_err)?;
    Ok(serde_json::from_str::<Fields>(&text).map_err(json_err)?.0)
}

const TWO_VECTOR: &str = "two_vector";

/// The serde key and value of the Python keyword `key = v` (the inverse of [`view`]); `m` is the
/// serde layout being overlaid (for the nested `two_vector`).
fn serde_field(m: &Map<String, Value>, key: &str, v: &Bound<'_, PyAny>) -> Result<(String, Value)> {
    let what = format!("ProcedureConfig.{key}");
    let value = match key {
        "site" => to_json_value(&site_arg(v)?)?,
        "q_sensor_from_platform" => to_json_value(&mat3(v, &what)?)?,
        "output_frame" => to_json_value(&frame_arg(v)?)?,
        // Enum names are case-insensitive.
        "model" | "turns" => match v.extract::<String>() {
            Ok(s) => Value::String(s.to_ascii_lowercase()),
            Err(_) => py_to_json(v, &what)?,
        },
        // None resets the nested models to the defaults (priors: none, no noise).
        "priors" | "noise" if v.is_none() => {
            to_json_value(&ProcedureConfig::default())?[key].take()
        }
        _ => match key
            .strip_prefix(TWO_VECTOR)
            .and_then(|f| f.strip_prefix('_'))
        {
            Some(f) => match m.get(TWO_VECTOR) {
                Some(Value::Object(tv)) if tv.contains_key(f) => {
                    let mut tv = tv.clone();
                    tv.insert(f.to_owned(), py_to_json(v, &what)?);
                    return Ok((TWO_VECTOR.to_owned(), Value::Object(tv)));
                }
                _ => return Err(unknown_field(key)),
            },
            None => py_to_json(v, &what)?,
        },
    };
    Ok((key.to_owned(), value))
}

fn unknown_field(key: &str) -> Error {
    let fields = view(&ProcedureConfig::default())
        .map(|m| m.into_iter().map(|(k, _)| k).collect::<Vec<_>>().join(", "))
        .unwrap_or_default();
    config(format!(
        "ProcedureConfig: unknown field {key:?}; the fields are {fields}"
    ))
}

/// The first key of `given` (a value as the caller wrote it) that `kept` (the same value
/// serialised back from the core type) does not have: a key serde ignored.
fn ignored_key(given: &Value, kept: &Value) -> Option<(String, Vec<String>)> {
    match (given, kept) {
        (Value::Object(g), Value::Object(k)) => g.iter().find_map(|(name, x)| match k.get(name) {
            None => Some((name.clone(), k.keys().cloned().collect())),
            Some(y) => ignored_key(x, y),
        }),
        (Value::Array(g), Value::Array(k)) => g.iter().zip(k).find_map(|(x, y)| ignored_key(x, y)),
        _ => None,
    }
}

/// `base` with the keyword arguments overlaid through the core's serde, then validated (as
/// `Procedure` does). A nested dict (``scales``, ``priors``, ``noise``, a ``reposition`` entry)
/// replaces the field as a whole, its missing keys the serde defaults.
fn with_kwargs(
    base: &ProcedureConfig,
    kwargs: Option<&Bound<'_, PyDict>>,
) -> Result<ProcedureConfig> {
    let Some(kw) = kwargs else {
        base.validate()?;
        return Ok(*base);
    };
    let Value::Object(mut m) = to_json_value(base)? else {
        return Err(Error::from(SinsError::new_err(
            "ProcedureConfig: the serde layout is not a map",
        )));
    };
    let mut given = Vec::new();
    for (k, v) in kw.iter() {
        let key: String = k.extract()?;
        let (serde_key, value) = serde_field(&m, &key, &v)?;
        if !m.contains_key(&serde_key) {
            return Err(unknown_field(&key));
        }
        m.insert(serde_key.clone(), value.clone());
        given.push((key, serde_key, value));
    }
    let cfg: ProcedureConfig = serde_json::from_value(Value::Object(m)).map_err(|e| {
        // Name the field: the first given one that does not deserialise on its own.
        given
            .iter()
            .find_map(|(key, serde_key, value)| {
                let one = Value::Object(Map::from_iter([(serde_key.clone(), value.clone())]));
                serde_json::from_value::<ProcedureConfig>(one)
                    .err()
                    .map(|e| config(format!("ProcedureConfig.{key}: {e}")))
            })
            .unwrap_or_else(|| config(format!("ProcedureConfig: {e}")))
    })?;
    let back = to_json_value(&cfg)?;
    for (key, serde_key, value) in &given {
        if let Some((name, known)) = ignored_key(value, &back[serde_key.as_str()]) {
            return Err(config(format!(
                "ProcedureConfig.{key}: unknown key {name:?} ({})",
                known.join(", ")
            )));
        }
    }
    cfg.validate()?;
    Ok(cfg)
}

/// A site from a `Site` or a dict with latitude_rad and optionally height_m (0) and
/// gravity_m_s2 (normal gravity).
fn site_arg(v: &Bound<'_, PyAny>) -> Result<sins_core::frame::Site> {
    if let Ok(s) = v.extract::<PySite>() {
        return Ok(s.0);
    }
    let d = v.cast::<PyDict>().map_err(|_| {
        config(format!(
            "ProcedureConfig.site: expected a Site or a dict, got {}",
            repr(v)
        ))
    })?;
    const KEYS: [&str; 3] = ["latitude_rad", "height_m", "gravity_m_s2"];
    for k in d.keys() {
        if !k
            .extract::<String>()
            .is_ok_and(|k| KEYS.contains(&k.as_str()))
        {
            return Err(config(format!(
                "ProcedureConfig.site: unknown key {} ({})",
                repr(&k),
                KEYS.join(", ")
            )));
        }
    }
    let num = |name: &str| -> Result<Option<f64>> {
        d.get_item(name)?
            .filter(|x| !x.is_none())
            .map(|x| {
                x.extract::<f64>().map_err(|_| {
                    config(format!(
                        "ProcedureConfig.site: expected a float {name}, got {}",
                        repr(&x)
                    ))
                })
            })
            .transpose()
    };
    let lat =
        num("latitude_rad")?.ok_or_else(|| config("ProcedureConfig.site: latitude_rad missing"))?;
    let h = num("height_m")?.unwrap_or(0.0);
    match num("gravity_m_s2")? {
        Some(g) => sins_core::frame::Site::with_gravity(lat, h, g),
        None => sins_core::frame::Site::new(lat, h),
    }
    .map_err(|e| Error::from(core_err(&e, "ProcedureConfig.site: ")))
}

/// Options of the procedure; every field a keyword argument, the defaults the paper's
/// (δ = π/8, n = 4, Q = I, φ = 60°, commanded turns, ONHE) and the joint model. A scenario's
/// datasheet and rig fill the priors and noise: ``Scenario.procedure_config(base)``.
///
/// Args:
///     site: Site (or a dict with latitude_rad [rad], height_m [m], gravity_m_s2 [m/s²]).
///     model: "joint" (the default: one MAP problem over every position, the initial attitude
///         carried through the turns, datasheet priors, readings weighted by ``noise``),
///         "paper" (eqs. 7, 13 with Greville's pseudo-inverse) or "consistent" (all series
///         in one problem with the full attitude error of every series).
///     delta_rad: turn angle δ of every turn [rad].
///     n_turns: turns per series n (1..16).
///     q_sensor_from_platform: mount matrix Q (3, 3), platform → sensor, ``x_s = Q x_p``.
///     series3: whether series 3 (turns about OZ after series 2) is run.
///     turns: "commanded" (ΔC of eq. 5) or "measured" (the gyros' turn, given to ``feed``).
///     output_frame: local-level frame of the reported attitude (LocalFrame or its name).
///     two_vector_min_angle_rad: smallest accepted angle between f and ω [rad].
///     scales: dict of the expected sizes the unknowns are solved in: gyro_bias_rad_s [rad/s],
///         accel_bias_m_s2 [m/s²], accel_scale [1], attitude_rad [rad] (missing keys keep
///         their defaults).
///     gyro_floor_rad_s: smallest standard error of a mean gyro reading [rad/s].
///     accel_floor_m_s2: smallest standard error of a mean accelerometer reading [m/s²].
///     gyro_quantization_rad: LSB of the angle increments [rad], 0 if unknown.
///     accel_quantization_m_s: LSB of the velocity increments [m/s], 0 if unknown.
///     paper_rank_rtol: rank tolerance of the Paper model's Greville recursion (relative to ‖H‖_F).
///     observability_tol: share of a parameter in the undetermined directions above which it
///         is reported unobservable.
///     iterations: Gauss–Newton relinearisations of the consistent model (1..20).
///     joint_max_passes: the most Gauss–Newton passes of the joint model (1..100; it stops
///         earlier once converged).
///     turn_check_rtol: relative tolerance of the check that every turn happened; None skips
///         the check.
///     priors: dict of the prior σ of every error term, SI names (missing keys keep the
///         defaults of ``Priors::none``; None resets them): gyro_bias_rad_s, gyro_scale,
///         gyro_misalignment_rad, gyro_g_sensitivity_rad_s_per_m_s2, accel_bias_m_s2,
///         accel_scale, accel_misalignment_rad — each None (flat: estimated from the data
///         alone), 0.0 (known zero, not estimated) or σ > 0 — and table: None or a dict
///         with per_turn_rad, encoder_rad, scale, axis_rad. ``ImuErrors.priors()`` gives the
///         datasheet's; multiply datasheet units by the constants (``0.01 * DEG_PER_HOUR``).
///     noise: dict ``{"gyro": {...}, "accel": {...}}``, each with white_density (rad/√s or
///         m/s/√s), gauss_markov_sigma, gauss_markov_tau_s [s], random_walk (SI); missing keys
///         0. ``ImuErrors.sensor_noise()`` gives the datasheet's.
///     reposition: the turns between series 1→2 and 2→3, a list of two (None or a dict
///         with axis 0/1/2 and angle_rad).
///     report_crlb: whether the Paper and Consistent models also report the Cramér–Rao bound
///         (``crlb``; the joint model always does).
///
/// Raises:
///     ConfigError: an unknown field, a value of the wrong type or out of range.
#[pyclass(name = "ProcedureConfig", module = "sins_py", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PyProcedureConfig(pub ProcedureConfig);

impl PyProcedureConfig {
    /// One field of the [`view`] as a plain Python value.
    fn field<'py>(&self, py: Python<'py>, key: &str) -> Result<Bound<'py, PyAny>> {
        let v = view(&self.0)?.into_iter().find(|(k, _)| k == key);
        json_to_py(py, &v.map_or(Value::Null, |(_, v)| v))
    }
}

/// The `#[pymethods]` of `ProcedureConfig`: a getter for every listed field of the [`view`],
/// returned as it is there, then the methods given in braces.
macro_rules! procedure_config_methods {
    ($($(#[doc = $doc:literal])* $name:ident),* $(,)? ; { $($methods:tt)* }) => {
        #[pymethods]
        impl PyProcedureConfig {
            $(
                $(#[doc = $doc])*
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
                    self.field(py, stringify!($name))
                }
            )*
            $($methods)*
        }
    };
}

procedure_config_methods! {
    /// "joint", "paper" or "consistent".
    model,
    /// The priors of the sensor errors and the table (dict, SI names; None = flat, 0 = known
    /// zero, σ otherwise).
    priors,
    /// The noise model of the readings: ``{"gyro": {...}, "accel": {...}}``, each with
    /// white_density, gauss_markov_sigma, gauss_markov_tau_s, random_walk (SI).
    noise,
    /// The turns between series 1→2 and 2→3: a list of two ``{"axis", "angle_rad"}`` or None.
    reposition,
    /// Whether the Paper and Consistent models also report the Cramér–Rao bound (the joint
    /// model always does).
    report_crlb,
    /// Turn angle δ [rad].
    delta_rad,
    /// Turns per series n.
    n_turns,
    /// Whether series 3 is run.
    series3,
    /// "commanded" or "measured".
    turns,
    /// Smallest accepted angle between f and ω of the two-vector method [rad].
    two_vector_min_angle_rad,
    /// The expected sizes of the unknowns (dict, SI).
    scales,
    /// Smallest standard error of a mean gyro reading [rad/s].
    gyro_floor_rad_s,
    /// Smallest standard error of a mean accelerometer reading [m/s²].
    accel_floor_m_s2,
    /// LSB of the angle increments [rad].
    gyro_quantization_rad,
    /// LSB of the velocity increments [m/s].
    accel_quantization_m_s,
    /// Relative rank tolerance of the Paper model.
    paper_rank_rtol,
    /// Observability threshold on the null-space share.
    observability_tol,
    /// Gauss–Newton relinearisations (consistent model).
    iterations,
    /// The most Gauss–Newton passes of the joint model (it stops earlier once converged).
    joint_max_passes,
    /// Relative tolerance of the turn check (None: off).
    turn_check_rtol;
    {
        #[new]
        #[pyo3(signature = (**kwargs))]
        fn new(kwargs: Option<&Bound<'_, PyDict>>) -> Result<Self> {
            Ok(PyProcedureConfig(with_kwargs(&ProcedureConfig::default(), kwargs)?))
        }

        /// A copy with the given fields changed (validated).
        #[pyo3(signature = (**kwargs))]
        fn replace(&self, kwargs: Option<&Bound<'_, PyDict>>) -> Result<Self> {
            Ok(PyProcedureConfig(with_kwargs(&self.0, kwargs)?))
        }

        /// Every field as a plain dict (site and scales as dicts, Q as a list of rows, enums
        /// and the frame as strings): ``ProcedureConfig.from_dict(c.to_dict()) == c``.
        fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
            let d = PyDict::new(py);
            for (k, v) in view(&self.0)? {
                d.set_item(k, json_to_py(py, &v)?)?;
            }
            Ok(d.into_any())
        }

        /// From a dict of fields (as ``to_dict`` gives; missing fields keep their defaults).
        #[classmethod]
        fn from_dict(_cls: &Bound<'_, PyType>, d: &Bound<'_, PyDict>) -> Result<Self> {
            Self::new(Some(d))
        }

        /// Where the rig stands.
        #[getter]
        fn site(&self) -> PySite {
            PySite(self.0.site)
        }
        /// Mount matrix Q (3, 3), ``x_s = Q x_p``.
        #[getter]
        fn q_sensor_from_platform<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
            out_mat3(py, &self.0.q_sensor_from_platform)
        }
        /// The local-level frame of the reported attitude.
        #[getter]
        fn output_frame(&self) -> PyLocalFrame {
            self.0.output_frame.into()
        }
        /// Positions the procedure needs: (n + 1) per series run.
        #[getter]
        fn positions(&self) -> usize {
            positions(&self.0)
        }

        fn __repr__(&self, py: Python<'_>) -> Result<String> {
            let mut parts = Vec::new();
            for (k, v) in view(&self.0)? {
                let r = if k == "site" {
                    let s = &self.0.site;
                    format!(
                        "Site(latitude_rad={:?}, height_m={:?}, gravity_m_s2={:?})",
                        s.latitude_rad, s.height_m, s.gravity_m_s2
                    )
                } else {
                    json_to_py(py, &v)?.repr()?.to_string()
                };
                parts.push(format!("{k}={r}"));
            }
            Ok(format!("ProcedureConfig({})", parts.join(", ")))
        }

        fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
            other
                .extract::<PyProcedureConfig>()
                .is_ok_and(|o| o.0 == self.0)
        }

        fn __reduce__<'py>(
            &self,
            py: Python<'py>,
        ) -> Result<(Bound<'py, PyAny>, (Bound<'py, PyAny>,))> {
            let f = py.get_type::<PyProcedureConfig>().getattr("from_dict")?;
            Ok((f, (self.to_dict(py)?,)))
        }
    }
}

pub(crate) fn positions(c: &ProcedureConfig) -> usize {
    (c.n_turns + 1) * if c.series3 { 3 } else { 2 }
}

pub(crate) fn opt_config(config: Option<&PyProcedureConfig>) -> ProcedureConfig {
    config.map_or_else(ProcedureConfig::default, |c| c.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use sins_core::procedure::ObservationModel;
    use std::ffi::CString;

    /// `with_kwargs` over the defaults with the keyword arguments of the Python dict `code`:
    /// the config, or the Python class and message of the error.
    fn overlay(code: &str) -> std::result::Result<ProcedureConfig, (String, String)> {
        Python::attach(|py| {
            let code = CString::new(code).expect("no NUL in the test code");
            let d = py.eval(&code, None, None).expect("a valid dict expression");
            let d = d.cast::<PyDict>().expect("a dict");
            with_kwargs(&ProcedureConfig::default(), Some(d)).map_err(|e| {
                let e = PyErr::from(e);
                let class = e.get_type(py).name().map(|n| n.to_string());
                (class.unwrap_or_default(), e.value(py).to_string())
            })
        })
    }

    /// (Q goes through numpy, which the embedded interpreter of `cargo test` may not have:
    /// its Python side is in tests/test_procedure.py, its layout checked here.)
    #[test]
    fn the_view_round_trips_through_the_core_serde() {
        Python::initialize();
        let rotated = {
            let mut cfg = ProcedureConfig::default();
            cfg.q_sensor_from_platform =
                nalgebra::Matrix3::new(0., 1., 0., -1., 0., 0., 0., 0., 1.);
            cfg
        };
        let q = view(&rotated)
            .unwrap()
            .into_iter()
            .find(|(k, _)| k == "q_sensor_from_platform");
        let rows = serde_json::json!([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]);
        assert_eq!(q.map(|(_, v)| v), Some(rows));
        let c = overlay(
            "dict(model='PAPER', series3=True, turns='measured', output_frame='NED', n_turns=5, \
             two_vector_min_angle_rad=0.02, scales={'gyro_bias_rad_s': 1e-7}, \
             turn_check_rtol=None, site={'latitude_rad': 0.5}, \
             reposition=[None, {'axis': 0, 'angle_rad': 1.5}])",
        )
        .expect("a valid config");
        assert_eq!(c.model, ObservationModel::Paper);
        assert_eq!(c.output_frame, sins_core::frame::LocalFrame::Ned);
        assert_eq!(c.two_vector.min_angle_rad, 0.02);
        assert_eq!(c.scales.gyro_bias_rad_s, 1e-7);
        // The keys the dict left out keep the serde defaults.
        let d = ProcedureConfig::default();
        assert_eq!(c.scales.accel_scale, d.scales.accel_scale);
        assert_eq!(c.site, sins_core::frame::Site::new(0.5, 0.0).unwrap());
        assert_eq!((c.turn_check_rtol, c.reposition[0]), (None, None));
        Python::attach(|py| {
            let view = PyProcedureConfig(c).to_dict(py).unwrap();
            let view = view.cast::<PyDict>().unwrap();
            view.del_item("q_sensor_from_platform").unwrap();
            let back = with_kwargs(&d, Some(view)).unwrap();
            assert_eq!(back, c);
        });
    }

    #[test]
    fn bad_keywords_are_config_errors_naming_the_key() {
        Python::initialize();
        for (code, words) in [
            ("dict(modle='paper')", &["unknown field", "modle"][..]),
            (
                "dict(two_vector_foo=1.0)",
                &["unknown field", "two_vector_foo"],
            ),
            (
                "dict(scales={'gyro_bias': 1.0})",
                &["ProcedureConfig.scales", "gyro_bias"],
            ),
            (
                "dict(reposition=[{'axis': 2, 'angle_rad': 0.0, 'x': 1}, None])",
                &["ProcedureConfig.reposition", "\"x\""],
            ),
            (
                "dict(site={'latitude_rad': 0.5, 'lat': 1})",
                &["site", "'lat'"],
            ),
            // The field that fails is named even when others are given with it.
            (
                "dict(n_turns=5, delta_rad='big')",
                &["ProcedureConfig.delta_rad", "string"],
            ),
            ("dict(iterations=2.5)", &["ProcedureConfig.iterations"]),
            (
                "dict(delta_rad=float('inf'))",
                &["ProcedureConfig.delta_rad", "finite"],
            ),
            ("dict(n_turns=0)", &["n_turns"]),
        ] {
            let (class, msg) = overlay(code).expect_err(code);
            assert_eq!(class, "ConfigError", "{code}: {msg}");
            for w in words {
                assert!(msg.contains(w), "{code}: {msg:?} lacks {w:?}");
            }
        }
    }
}
