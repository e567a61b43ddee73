//! The autocalibration + alignment procedure (`sins_core::procedure`): `ProcedureConfig`,
//! `Procedure` (fed position by position), the `Calibration` result, `calibrate_readings` and
//! `cramer_rao_bound`.
//!
//! `ProcedureConfig` goes through the core's serde layout: keyword arguments and `from_dict`
//! overlay the JSON form of the defaults, `to_dict`, the getters and pickling read it back (see
//! [`view`] for the four fields whose Python form differs).

use nalgebra::Vector3;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};
use serde_json::{Map, Value};
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::procedure::{
    cramer_rao_bound as core_crlb, Bound as CrlbBound, Calibration, Design, Estimate,
    ObservationModel, PositionTag, Procedure, ProcedureConfig, Series, SeriesDiagnostics,
};

use crate::array::{expect_shape, mat3, out_mat3, out_vec3, rows3, to_arr, vec3, Arr};
use crate::attitude::{PyAttitude, PyAttitudeError};
use crate::errors::{config, core_err, json_err, shape, Error, Result, SinsError};
use crate::frame::{frame_arg, PyLocalFrame, PySite};
use crate::json::{json_to_py, py_to_json, repr, to_json_value};

fn model_name(m: ObservationModel) -> &'static str {
    m.as_str()
}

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

/// A measured turn from `(rotation (3, 3), duration_s)` or
/// `(rotation, duration_s, bias_sensitivity_s (3, 3))`.
fn turn_arg(obj: &Bound<'_, PyAny>, name: &str) -> Result<MeasuredTurn> {
    let t = obj.cast::<PyTuple>().map_err(|_| {
        config(format!(
            "{name}: expected (rotation, duration_s[, bias_sensitivity_s]) or None, got {}",
            repr(obj)
        ))
    })?;
    if !(2..=3).contains(&t.len()) {
        return Err(config(format!(
            "{name}: expected (rotation, duration_s[, bias_sensitivity_s]), got {} items",
            t.len()
        )));
    }
    let rotation = mat3(&t.get_item(0)?, &format!("{name}[0] (rotation)"))?;
    let duration_s: f64 = t
        .get_item(1)?
        .extract()
        .map_err(|_| config(format!("{name}[1] (duration_s): expected a float")))?;
    let mut turn = MeasuredTurn::exact(rotation, duration_s);
    if t.len() == 3 {
        turn.bias_sensitivity_s =
            mat3(&t.get_item(2)?, &format!("{name}[2] (bias_sensitivity_s)"))?;
    }
    Ok(turn)
}

fn series_arg(series: &Bound<'_, PyAny>) -> Result<Series> {
    let s = crate::args::int_in(series, "series", 1, 3)?;
    Ok(Series::from_index(s as usize - 1).unwrap_or(Series::One))
}

/// The procedure as a state machine: feed the averaged readings of every static position in
/// order (series 1 positions 0..n, series 2, then series 3 if configured), then ``finish``.
///
/// Args:
///     config: ProcedureConfig (the paper's defaults when None).
///
/// Raises:
///     ConfigError: an invalid configuration.
#[pyclass(name = "Procedure", module = "sins_py")]
pub struct PyProcedure(Procedure);

#[pymethods]
impl PyProcedure {
    #[new]
    #[pyo3(signature = (config = None))]
    fn new(config: Option<&PyProcedureConfig>) -> Result<Self> {
        Ok(PyProcedure(Procedure::new(opt_config(config))?))
    }

    /// Feeds the readings of one static position.
    ///
    /// Args:
    ///     series: 1, 2 or 3 (the paper's numbering).
    ///     index: position in the series, 0 (before the first turn) .. n.
    ///     rate_rad_s: mean angular rate (3,) in sensor axes [rad/s].
    ///     specific_force_m_s2: mean specific force (3,) in sensor axes [m/s²].
    ///     duration_s: length of the averaging interval [s].
    ///     rate_std_err: standard error of the mean rate (3,) [rad/s]; 0 when None.
    ///     force_std_err: standard error of the mean specific force (3,) [m/s²]; 0 when None.
    ///     turn: the turn the gyros measured since the previous position of the series,
    ///         ``(rotation (3, 3), duration_s)`` or ``(rotation, duration_s,
    ///         bias_sensitivity_s (3, 3))``; needed with ``turns="measured"`` for index > 0.
    ///
    /// Raises:
    ///     ProcedureError: out of order, a turn not detected, a measured turn missing.
    ///     NonFiniteError: NaN or infinity in the reading.
    ///     ShapeError: a vector of the wrong shape.
    ///     ConfigError: series not an int 1..=3, index not an int ≥ 0.
    #[pyo3(signature = (series, index, rate_rad_s, specific_force_m_s2, duration_s,
        rate_std_err = None, force_std_err = None, turn = None))]
    #[allow(clippy::too_many_arguments)]
    fn feed(
        &mut self,
        series: &Bound<'_, PyAny>,
        index: &Bound<'_, PyAny>,
        rate_rad_s: &Bound<'_, PyAny>,
        specific_force_m_s2: &Bound<'_, PyAny>,
        duration_s: f64,
        rate_std_err: Option<&Bound<'_, PyAny>>,
        force_std_err: Option<&Bound<'_, PyAny>>,
        turn: Option<&Bound<'_, PyAny>>,
    ) -> Result<()> {
        let mut r = PositionReading::from_means(
            vec3(rate_rad_s, "rate_rad_s")?,
            vec3(specific_force_m_s2, "specific_force_m_s2")?,
            duration_s,
        );
        if let Some(e) = rate_std_err {
            r.rate_std_err_rad_s = vec3(e, "rate_std_err")?;
        }
        if let Some(e) = force_std_err {
            r.specific_force_std_err_m_s2 = vec3(e, "force_std_err")?;
        }
        let turn = turn
            .filter(|t| !t.is_none())
            .map(|t| turn_arg(t, "turn"))
            .transpose()?;
        // Past the largest n the procedure takes no position: the error of `feed` names it.
        let index = crate::args::int_in(index, "index", 0, u32::MAX.into())? as usize;
        let tag = PositionTag::new(series_arg(series)?, index);
        Ok(self.0.feed_with_turn(tag, &r, turn.as_ref())?)
    }

    /// The position expected next as ``(series, index)``, None when every position is fed.
    #[getter]
    fn expected(&self) -> Option<(u8, usize)> {
        self.0.expected().map(|t| (t.series.number(), t.index))
    }

    /// The configuration.
    #[getter]
    fn config(&self) -> PyProcedureConfig {
        PyProcedureConfig(*self.0.config())
    }

    /// Forgets every reading fed so far.
    fn reset(&mut self) {
        self.0.reset()
    }

    /// Runs the calibration and the final alignment on the readings fed.
    ///
    /// Returns:
    ///     Calibration.
    ///
    /// Raises:
    ///     ProcedureError: positions missing (the first is named).
    ///     DegenerateGeometryError: the two-vector method failed at a position.
    ///     RankDeficientError, ConvergenceError: the least-squares solve failed.
    fn finish(&self, py: Python<'_>) -> Result<PyCalibration> {
        let p = self.0.clone();
        Ok(PyCalibration(py.detach(move || p.finish())?))
    }

    fn __repr__(&self) -> String {
        match self.0.expected() {
            Some(t) => format!("<Procedure: next {t}>"),
            None => "<Procedure: complete>".into(),
        }
    }
}

/// One calibrated parameter: ``value`` (SI, None when the data cannot determine it),
/// ``std_dev`` (SI, inf when unobservable) and ``observable``.
#[pyclass(name = "Estimate", module = "sins_py", frozen)]
#[derive(Clone, Copy)]
pub struct PyEstimate(pub Estimate);

#[pymethods]
impl PyEstimate {
    /// The estimate (SI), None when unobservable.
    #[getter]
    fn value(&self) -> Option<f64> {
        self.0.value
    }
    /// Its standard deviation (SI), inf when unobservable.
    #[getter]
    fn std_dev(&self) -> f64 {
        self.0.std_dev
    }
    /// Whether the data determine it.
    #[getter]
    fn observable(&self) -> bool {
        self.0.observable
    }
    fn __repr__(&self) -> String {
        match self.0.value {
            Some(v) => format!("Estimate(value={v:?}, std_dev={:?})", self.0.std_dev),
            None => "Estimate(unobservable)".into(),
        }
    }
}

/// Diagnostics of one series of the procedure.
#[pyclass(name = "SeriesDiagnostics", module = "sins_py", frozen)]
#[derive(Clone, Copy)]
pub struct PySeriesDiagnostics(pub SeriesDiagnostics);

#[pymethods]
impl PySeriesDiagnostics {
    /// 1, 2 or 3.
    #[getter]
    fn series(&self) -> u8 {
        self.0.series.number()
    }
    /// Positions used.
    #[getter]
    fn positions(&self) -> usize {
        self.0.positions
    }
    /// Numerical rank of the solve the series went into.
    #[getter]
    fn rank(&self) -> usize {
        self.0.rank
    }
    /// Unknowns of that solve.
    #[getter]
    fn unknowns(&self) -> usize {
        self.0.unknowns
    }
    /// Condition number of the scaled, weighted design matrix.
    #[getter]
    fn condition_number(&self) -> f64 {
        self.0.condition_number
    }
    /// RMS of the gyro residuals of the series [rad/s].
    #[getter]
    fn gyro_residual_rms_rad_s(&self) -> f64 {
        self.0.gyro_residual_rms_rad_s
    }
    /// RMS of the accelerometer residuals of the series [m/s²].
    #[getter]
    fn accel_residual_rms_m_s2(&self) -> f64 {
        self.0.accel_residual_rms_m_s2
    }
    /// Estimated error Φ (ONHE) of the series' initial two-vector attitude.
    #[getter]
    fn initial_attitude_error(&self) -> PyAttitudeError {
        PyAttitudeError(self.0.initial_attitude_error)
    }
    /// Largest |measured − commanded| turn angle of the series [rad].
    #[getter]
    fn max_turn_deviation_rad(&self) -> f64 {
        self.0.max_turn_deviation_rad
    }
    /// As a plain dict (Φ as ``initial_attitude_error_onhe_rad``, a list of 3).
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let s = &self.0;
        let d = PyDict::new(py);
        d.set_item("series", s.series.number())?;
        d.set_item("positions", s.positions)?;
        d.set_item("rank", s.rank)?;
        d.set_item("unknowns", s.unknowns)?;
        d.set_item("condition_number", s.condition_number)?;
        d.set_item("gyro_residual_rms_rad_s", s.gyro_residual_rms_rad_s)?;
        d.set_item("accel_residual_rms_m_s2", s.accel_residual_rms_m_s2)?;
        d.set_item(
            "initial_attitude_error_onhe_rad",
            s.initial_attitude_error
                .phi_onhe_rad
                .iter()
                .copied()
                .collect::<Vec<_>>(),
        )?;
        d.set_item("max_turn_deviation_rad", s.max_turn_deviation_rad)?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        format!(
            "<SeriesDiagnostics series {}: {} positions, rank {}/{}>",
            self.0.series.number(),
            self.0.positions,
            self.0.rank,
            self.0.unknowns
        )
    }
}

const PARAMS: [&str; 7] = [
    "gyro_bias_rad_s",
    "accel_bias_m_s2",
    "accel_scale",
    "gyro_scale",
    "gyro_misalignment_rad",
    "accel_misalignment_rad",
    "gyro_g_sensitivity",
];

/// The result of the procedure: the calibration (per-parameter estimates with their
/// observability and standard deviation) and the final alignment.
///
/// The parameters come two ways: as ``Estimate`` objects (``gyro_bias_rad_s`` etc., a tuple of
/// three, ``value`` None when unobservable), and as arrays keyed by parameter name in
/// ``values`` (NaN where unobservable), ``observable`` (bool) and ``std_dev`` (inf where
/// unobservable). Sensor axes; gyro biases [rad/s], accelerometer biases [m/s²], scale-factor
/// errors d11, d22, d33 [1]; the joint model also estimates gyro scale factors [1],
/// misalignments [rad] (order xy, xz, yx, yz, zx, zy) and the gyro g-sensitivity (3×3 row by
/// row) [rad/s per m/s²] — ``Estimate(value=None, std_dev=0)`` where the model does not.
/// ``crlb`` is the Cramér–Rao bound of the data model (a dict, or None).
#[pyclass(name = "Calibration", module = "sins_py", frozen)]
#[derive(Clone, Copy)]
pub struct PyCalibration(pub Calibration);

impl PyCalibration {
    fn triads(&self) -> [&[Estimate]; 7] {
        let c = &self.0;
        [
            &c.gyro_bias_rad_s,
            &c.accel_bias_m_s2,
            &c.accel_scale,
            &c.gyro_scale,
            &c.gyro_misalignment_rad,
            &c.accel_misalignment_rad,
            &c.gyro_g_sensitivity,
        ]
    }

    fn per_param<'py, F>(&self, py: Python<'py>, f: F) -> Result<Bound<'py, PyDict>>
    where
        F: Fn(&[Estimate]) -> Bound<'py, PyAny>,
    {
        let d = PyDict::new(py);
        for (name, t) in PARAMS.iter().zip(self.triads()) {
            d.set_item(name, f(t))?;
        }
        Ok(d)
    }
}

fn estimates(py: Python<'_>, e: &[Estimate]) -> Result<Py<PyTuple>> {
    Ok(PyTuple::new(py, e.iter().map(|e| PyEstimate(*e)))?.unbind())
}

#[pymethods]
impl PyCalibration {
    /// "joint", "paper" or "consistent".
    #[getter]
    fn model(&self) -> &'static str {
        model_name(self.0.model)
    }
    /// Gyro scale-factor errors [1]: a tuple of three Estimate.
    #[getter]
    fn gyro_scale(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.gyro_scale)
    }
    /// Gyro misalignments (xy, xz, yx, yz, zx, zy) [rad]: a tuple of six Estimate.
    #[getter]
    fn gyro_misalignment_rad(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.gyro_misalignment_rad)
    }
    /// Accelerometer misalignments (xy, xz, yx, yz, zx, zy) [rad]: a tuple of six Estimate.
    #[getter]
    fn accel_misalignment_rad(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.accel_misalignment_rad)
    }
    /// Gyro g-sensitivity G (row by row) [rad/s per m/s²]: a tuple of nine Estimate.
    #[getter]
    fn gyro_g_sensitivity(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.gyro_g_sensitivity)
    }
    /// The Cramér–Rao bound of the data model (see ``cramer_rao_bound``), None when not
    /// reported.
    #[getter]
    fn crlb<'py>(&self, py: Python<'py>) -> Result<Option<Bound<'py, PyDict>>> {
        self.0.crlb.as_ref().map(|b| bound_dict(py, b)).transpose()
    }
    /// Gyro biases Δω in sensor axes [rad/s]: a tuple of three Estimate.
    #[getter]
    fn gyro_bias_rad_s(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.gyro_bias_rad_s)
    }
    /// Accelerometer biases Δa in sensor axes [m/s²]: a tuple of three Estimate.
    #[getter]
    fn accel_bias_m_s2(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.accel_bias_m_s2)
    }
    /// Accelerometer scale-factor errors d11, d22, d33 [1]: a tuple of three Estimate.
    #[getter]
    fn accel_scale(&self, py: Python<'_>) -> Result<Py<PyTuple>> {
        estimates(py, &self.0.accel_scale)
    }
    /// Dict parameter name → (3,) float array of the estimates, NaN where unobservable.
    #[getter]
    fn values<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        self.per_param(py, |t| {
            PyArray1::from_vec(py, t.iter().map(|e| e.value.unwrap_or(f64::NAN)).collect())
                .into_any()
        })
    }
    /// Dict parameter name → (3,) bool array: whether the data determine each parameter.
    #[getter]
    fn observable<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        self.per_param(py, |t| {
            PyArray1::from_vec(py, t.iter().map(|e| e.observable).collect()).into_any()
        })
    }
    /// Dict parameter name → (3,) float array of standard deviations (SI), inf where
    /// unobservable.
    #[getter]
    fn std_dev<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        self.per_param(py, |t| {
            PyArray1::from_vec(py, t.iter().map(|e| e.std_dev).collect()).into_any()
        })
    }
    /// The final attitude: two-vector method on the corrected readings of the last position,
    /// in the configured output frame.
    #[getter]
    fn attitude(&self) -> PyAttitude {
        PyAttitude(self.0.attitude)
    }
    /// (heading, pitch, roll) of ``attitude`` [rad], shape (3,).
    #[getter]
    fn euler<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        out_vec3(py, &self.0.euler.to_vector()).into_any()
    }
    /// Predicted 1σ errors of (heading, pitch, roll) from the calibration's uncertainty [rad],
    /// shape (3,).
    #[getter]
    fn predicted_error_std<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        out_vec3(py, &self.0.predicted_error_std.to_vector()).into_any()
    }
    /// The two-vector attitude from the uncorrected readings of the same position (the known
    /// method, for comparison).
    #[getter]
    fn two_vector_attitude(&self) -> PyAttitude {
        PyAttitude(self.0.two_vector_attitude)
    }
    /// Diagnostics of the series run, in order: a list of SeriesDiagnostics.
    #[getter]
    fn series(&self) -> Vec<PySeriesDiagnostics> {
        self.0
            .series
            .iter()
            .flatten()
            .map(|s| PySeriesDiagnostics(*s))
            .collect()
    }

    /// Everything as plain Python values: per parameter a list of three dicts (value: float or
    /// None, std_dev, observable), ``dcm`` and ``two_vector_dcm`` (lists of rows),
    /// ``euler_rad``, ``predicted_error_std_rad``, ``frame`` and ``series`` (list of dicts).
    fn to_dict<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyDict>> {
        let c = &self.0;
        let d = PyDict::new(py);
        d.set_item("model", model_name(c.model))?;
        for (name, t) in PARAMS.iter().zip(self.triads()) {
            let l = PyList::empty(py);
            for e in t {
                let x = PyDict::new(py);
                x.set_item("value", e.value)?;
                x.set_item("std_dev", e.std_dev)?;
                x.set_item("observable", e.observable)?;
                l.append(x)?;
            }
            d.set_item(name, l)?;
        }
        let m = |a: &sins_core::attitude::Attitude| {
            let r = rows3(&a.dcm());
            vec![r[0..3].to_vec(), r[3..6].to_vec(), r[6..9].to_vec()]
        };
        d.set_item("frame", c.attitude.frame().name())?;
        d.set_item("dcm", m(&c.attitude))?;
        d.set_item(
            "euler_rad",
            c.euler.to_vector().iter().copied().collect::<Vec<_>>(),
        )?;
        d.set_item(
            "predicted_error_std_rad",
            c.predicted_error_std
                .to_vector()
                .iter()
                .copied()
                .collect::<Vec<_>>(),
        )?;
        d.set_item("two_vector_dcm", m(&c.two_vector_attitude))?;
        let l = PyList::empty(py);
        for s in self.series() {
            l.append(s.to_dict(py)?)?;
        }
        d.set_item("series", l)?;
        d.set_item("crlb", self.crlb(py)?)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let e = self.0.euler;
        format!(
            "<Calibration ({}): heading {:.6} deg, pitch {:.6} deg, roll {:.6} deg>",
            model_name(self.0.model),
            e.heading_rad.to_degrees(),
            e.pitch_rad.to_degrees(),
            e.roll_rad.to_degrees()
        )
    }
}

/// The bound as a dict with the field names of `sins_core::procedure::Bound` (lists of floats,
/// inf kept: JSON would turn it into None).
fn bound_dict<'py>(py: Python<'py>, b: &CrlbBound) -> Result<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("gyro_bias_rad_s", b.gyro_bias_rad_s.to_vec())?;
    d.set_item("accel_bias_m_s2", b.accel_bias_m_s2.to_vec())?;
    d.set_item("accel_scale", b.accel_scale.to_vec())?;
    d.set_item("gyro_scale", b.gyro_scale.to_vec())?;
    d.set_item("gyro_misalignment_rad", b.gyro_misalignment_rad.to_vec())?;
    d.set_item("accel_misalignment_rad", b.accel_misalignment_rad.to_vec())?;
    d.set_item("gyro_g_sensitivity", b.gyro_g_sensitivity.to_vec())?;
    d.set_item(
        "attitude_error_std_rad",
        b.attitude_error_std_rad.iter().copied().collect::<Vec<_>>(),
    )?;
    let e = b.euler_std;
    d.set_item("euler_std", vec![e.heading_rad, e.pitch_rad, e.roll_rad])?;
    Ok(d)
}

/// The Cramér–Rao bound of the procedure configured by ``config`` without data: what any
/// unbiased estimator can reach on that schedule (δ, n, series 3, repositioning), with that
/// IMU (``priors``, ``noise``, quanta), table accuracy (``priors["table"]``) and site. The
/// model is always the joint one; ``config.turns`` says whether the turns are commanded or
/// gyro-measured. Runs with the GIL released.
///
/// Args:
///     config: ProcedureConfig, typically ``scenario.procedure_config(...)`` (the defaults
///         when None: no noise, so a zero bound but for the priors).
///     initial_attitude: the true DCM C (ONHE → sensor) at series 1 position 0, (3, 3) or an
///         Attitude; the identity when None.
///     dwell_s: the averaged time at every position [s].
///     turn_s: the duration of one turn of a series [s].
///
/// Returns:
///     dict with gyro_bias_rad_s (3), accel_bias_m_s2 (3), accel_scale (3), gyro_scale (3),
///     gyro_misalignment_rad (6), accel_misalignment_rad (6), gyro_g_sensitivity (9),
///     attitude_error_std_rad (3, ONHE: north, up, east) and euler_std (heading, pitch, roll)
///     [rad]: lists of 1σ, 0 for terms the model holds at zero.
///
/// Raises:
///     ConfigError: a bad configuration, dwell or turn duration.
///     NotRotationError: an initial attitude that is not a rotation.
///     ProcedureError: a schedule beyond the fixed-size path.
#[pyfunction]
#[pyo3(signature = (config = None, initial_attitude = None, dwell_s = 60.0, turn_s = 3.25))]
pub fn cramer_rao_bound<'py>(
    py: Python<'py>,
    config: Option<&PyProcedureConfig>,
    initial_attitude: Option<&Bound<'py, PyAny>>,
    dwell_s: f64,
    turn_s: f64,
) -> Result<Bound<'py, PyDict>> {
    let cfg = opt_config(config);
    let c = match initial_attitude.filter(|a| !a.is_none()) {
        None => nalgebra::Matrix3::identity(),
        Some(a) => match a.extract::<PyAttitude>() {
            Ok(att) => att.0.in_frame(sins_core::frame::LocalFrame::Onhe).dcm(),
            Err(_) => {
                let m = mat3(a, "initial_attitude")?;
                sins_core::attitude::Attitude::from_dcm(sins_core::frame::LocalFrame::Onhe, m)?
                    .dcm()
            }
        },
    };
    let design = Design::new(c, dwell_s, turn_s);
    let b = py.detach(move || core_crlb(&cfg, &design))?;
    bound_dict(py, &b)
}

/// Runs the procedure on per-position mean readings, in the order the procedure expects
/// them (series 1 positions 0..n, series 2 positions 0..n, then series 3 if configured).
///
/// Args:
///     readings: (N, 2, 3) array: ``readings[k, 0]`` the mean angular rate [rad/s] and
///         ``readings[k, 1]`` the mean specific force [m/s²] of position k, sensor axes;
///         N = (n + 1) × (number of series).
///     config: ProcedureConfig (the paper's defaults when None).
///     duration_s: averaging interval of every position [s], a float or an (N,) array (it
///         matters only with quantization set in the config).
///     std_err: (N, 2, 3) standard errors of the means in the same layout, 0 when None.
///     turns: with ``turns="measured"``: a sequence of N measured turns (None for position 0
///         of each series), each as ``Procedure.feed`` takes it.
///     t_start_s: (N,) start of every averaging interval [s] (its end is ``t_start_s +
///         duration_s``): the joint model's correlated noise terms use these times; laid end
///         to end when None.
///
/// Returns:
///     Calibration.
///
/// Raises:
///     ShapeError: arrays of the wrong shape or N not the number of positions.
///     NonFiniteError, ProcedureError, DegenerateGeometryError: as ``Procedure.feed`` /
///         ``finish`` (the message names the position).
#[pyfunction]
#[pyo3(signature = (readings, config = None, duration_s = None, std_err = None, turns = None,
    t_start_s = None))]
pub fn calibrate_readings(
    py: Python<'_>,
    readings: &Bound<'_, PyAny>,
    config: Option<&PyProcedureConfig>,
    duration_s: Option<&Bound<'_, PyAny>>,
    std_err: Option<&Bound<'_, PyAny>>,
    turns: Option<&Bound<'_, PyAny>>,
    t_start_s: Option<&Bound<'_, PyAny>>,
) -> Result<PyCalibration> {
    let cfg = opt_config(config);
    let n = positions(&cfg);
    let r = to_arr(readings, "readings")?;
    expect_shape(&r, "readings", &[None, Some(2), Some(3)])?;
    if r.shape[0] != n {
        return Err(shape(format!(
            "readings: the procedure (n = {}, series3 = {}) needs {n} positions, got {}",
            cfg.n_turns, cfg.series3, r.shape[0]
        )));
    }
    let durations = match duration_s {
        None => vec![1.0; n],
        Some(d) => {
            let a = to_arr(d, "duration_s")?;
            match a.ndim() {
                0 => vec![a.data[0]; n],
                _ => {
                    expect_shape(&a, "duration_s", &[Some(n)])?;
                    a.data
                }
            }
        }
    };
    let se = std_err
        .map(|s| -> Result<Arr> {
            let a = to_arr(s, "std_err")?;
            expect_shape(&a, "std_err", &[Some(n), Some(2), Some(3)])?;
            Ok(a)
        })
        .transpose()?;
    let starts = t_start_s
        .map(|t| -> Result<Vec<f64>> {
            let a = to_arr(t, "t_start_s")?;
            expect_shape(&a, "t_start_s", &[Some(n)])?;
            Ok(a.data)
        })
        .transpose()?;
    let mut measured: Vec<Option<MeasuredTurn>> = vec![None; n];
    if let Some(t) = turns.filter(|t| !t.is_none()) {
        let items: Vec<Bound<'_, PyAny>> = t
            .try_iter()
            .map_err(|_| config_err_turns())?
            .collect::<PyResult<_>>()?;
        if items.len() != n {
            return Err(shape(format!(
                "turns: expected {n} entries (None for position 0), got {}",
                items.len()
            )));
        }
        for (k, it) in items.iter().enumerate() {
            if !it.is_none() {
                measured[k] = Some(turn_arg(it, &format!("turns[{k}]"))?);
            }
        }
    }
    let v = |a: &Arr, k: usize, j: usize| Vector3::from_column_slice(&a.data[6 * k + 3 * j..][..3]);
    let mut items = Vec::with_capacity(n);
    for k in 0..n {
        let mut reading = PositionReading::from_means(v(&r, k, 0), v(&r, k, 1), durations[k]);
        if let Some(t) = &starts {
            reading.t_start_s = t[k];
            reading.t_end_s = t[k] + durations[k];
        }
        if let Some(s) = &se {
            reading.rate_std_err_rad_s = v(s, k, 0);
            reading.specific_force_std_err_m_s2 = v(s, k, 1);
        }
        items.push((reading, measured[k]));
    }
    let cal = py.detach(
        move || -> std::result::Result<Calibration, sins_core::procedure::ProcedureError> {
            let mut p = Procedure::new(cfg)?;
            for (reading, turn) in &items {
                // The tags come from the procedure itself: the readings are in its order.
                if let Some(tag) = p.expected() {
                    let turn = turn.as_ref().filter(|_| tag.index > 0);
                    p.feed_with_turn(tag, reading, turn)?;
                }
            }
            p.finish()
        },
    )?;
    Ok(PyCalibration(cal))
}

fn config_err_turns() -> Error {
    config("turns: expected a sequence of measured turns (or None)")
}

/// Adds the procedure classes and functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyProcedureConfig>()?;
    m.add_class::<PyProcedure>()?;
    m.add_class::<PyEstimate>()?;
    m.add_class::<PySeriesDiagnostics>()?;
    m.add_class::<PyCalibration>()?;
    m.add_function(wrap_pyfunction!(calibrate_readings, m)?)?;
    m.add_function(wrap_pyfunction!(cramer_rao_bound, m)?)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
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
        let rotated = ProcedureConfig {
            q_sensor_from_platform: nalgebra::Matrix3::new(0., 1., 0., -1., 0., 0., 0., 0., 1.),
            ..Default::default()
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
