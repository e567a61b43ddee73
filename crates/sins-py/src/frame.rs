//! Units and WGS-84 constants, the local-level frames and the site.

use pyo3::prelude::*;
use pyo3::types::PyType;
use sins_core::earth;
use sins_core::frame::{LocalFrame, Site};
use sins_core::units;

use crate::array::{out_mat3, out_vec3};
use crate::errors::{config, Result};

/// Adds the unit and Earth constants to the module.
pub fn register_constants(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let consts: &[(&str, f64)] = &[
        ("DEG", units::DEG),
        ("ARCMIN", units::ARCMIN),
        ("ARCSEC", units::ARCSEC),
        ("MRAD", units::MRAD),
        ("URAD", units::URAD),
        ("HOUR", units::HOUR),
        ("DEG_PER_HOUR", units::DEG_PER_HOUR),
        ("DEG_PER_S", units::DEG_PER_S),
        ("DEG_PER_SQRT_HOUR", units::DEG_PER_SQRT_HOUR),
        (
            "DEG_PER_HOUR_PER_SQRT_HOUR",
            units::DEG_PER_HOUR_PER_SQRT_HOUR,
        ),
        ("G0", units::G0),
        ("MILLI_G", units::MILLI_G),
        ("MICRO_G", units::MICRO_G),
        ("MICRO_G_PER_SQRT_HZ", units::MICRO_G_PER_SQRT_HZ),
        ("M_S_PER_SQRT_HOUR", units::M_S_PER_SQRT_HOUR),
        ("PPM", units::PPM),
        ("WGS84_A_M", earth::WGS84_A_M),
        ("WGS84_F", earth::WGS84_F),
        ("WGS84_B_M", earth::WGS84_B_M),
        ("WGS84_E2", earth::WGS84_E2),
        ("WGS84_GM_M3_S2", earth::WGS84_GM_M3_S2),
        ("EARTH_RATE_RAD_S", earth::EARTH_RATE_RAD_S),
        ("WGS84_GAMMA_E_M_S2", earth::WGS84_GAMMA_E_M_S2),
        ("WGS84_GAMMA_P_M_S2", earth::WGS84_GAMMA_P_M_S2),
    ];
    for (name, value) in consts {
        m.add(*name, *value)?;
    }
    Ok(())
}

/// Normal gravity [m/s²] at geodetic latitude `latitude_rad` [rad] and ellipsoidal height
/// `height_m` [m]: Somigliana's formula on WGS-84 with the second-order free-air correction.
///
/// Args:
///     latitude_rad: geodetic latitude [rad].
///     height_m: height above the WGS-84 ellipsoid [m].
///
/// Returns:
///     The magnitude of normal gravity [m/s²].
///
/// Raises:
///     ConfigError: a latitude outside [-π/2, π/2] or a height beyond ±100 km (NaN included),
///         the ranges of `Site` (the formula would return NaN or an absurd value).
#[pyfunction]
#[pyo3(signature = (latitude_rad, height_m = 0.0))]
pub fn normal_gravity(latitude_rad: f64, height_m: f64) -> Result<f64> {
    // The site's validation: the same ranges and messages as `Site(...)`.
    sins_core::frame::Site::new(latitude_rad, height_m)?;
    Ok(earth::normal_gravity(latitude_rad, height_m))
}

/// A local-level (navigation) frame: `LocalFrame.ONHE` (the paper's north, up, east),
/// `LocalFrame.NED` or `LocalFrame.ENU`. Wherever a frame is asked for, its name as a string
/// (`"ONHE"`, `"NED"`, `"ENU"`, any case) is accepted too.
#[pyclass(
    name = "LocalFrame",
    module = "sins_py",
    eq,
    eq_int,
    frozen,
    hash,
    from_py_object
)]
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
pub enum PyLocalFrame {
    /// x north, y up (H), z east: the paper's frame.
    #[pyo3(name = "ONHE")]
    Onhe,
    /// x north, y east, z down.
    #[pyo3(name = "NED")]
    Ned,
    /// x east, y north, z up.
    #[pyo3(name = "ENU")]
    Enu,
}

impl From<PyLocalFrame> for LocalFrame {
    fn from(f: PyLocalFrame) -> Self {
        match f {
            PyLocalFrame::Onhe => LocalFrame::Onhe,
            PyLocalFrame::Ned => LocalFrame::Ned,
            PyLocalFrame::Enu => LocalFrame::Enu,
        }
    }
}

impl From<LocalFrame> for PyLocalFrame {
    fn from(f: LocalFrame) -> Self {
        match f {
            LocalFrame::Ned => PyLocalFrame::Ned,
            LocalFrame::Enu => PyLocalFrame::Enu,
            _ => PyLocalFrame::Onhe,
        }
    }
}

/// A frame argument: a `LocalFrame` or its name.
pub fn frame_arg(obj: &Bound<'_, PyAny>) -> Result<LocalFrame> {
    if let Ok(f) = obj.extract::<PyLocalFrame>() {
        return Ok(f.into());
    }
    if let Ok(s) = obj.extract::<String>() {
        return parse_frame(&s);
    }
    Err(config(format!(
        "frame: expected a LocalFrame or one of 'ONHE', 'NED', 'ENU', got {}",
        crate::args::short_repr(obj)
    )))
}

fn parse_frame(s: &str) -> Result<LocalFrame> {
    match s.to_ascii_uppercase().as_str() {
        "ONHE" => Ok(LocalFrame::Onhe),
        "NED" => Ok(LocalFrame::Ned),
        "ENU" => Ok(LocalFrame::Enu),
        _ => Err(config(format!(
            "frame: expected one of 'ONHE', 'NED', 'ENU', got {s:?}"
        ))),
    }
}

#[pymethods]
impl PyLocalFrame {
    /// The frame of the given name (`"ONHE"`, `"NED"`, `"ENU"`, any case).
    #[classmethod]
    fn from_name(_cls: &Bound<'_, PyType>, name: &str) -> Result<Self> {
        parse_frame(name).map(Into::into)
    }

    /// Its short name: `"ONHE"`, `"NED"` or `"ENU"`.
    #[getter]
    fn name(&self) -> &'static str {
        LocalFrame::from(*self).name()
    }

    /// The DCM `T` (3, 3) with `x_frame = T x_onhe`.
    fn from_onhe<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        out_mat3(py, &LocalFrame::from(*self).from_onhe())
    }

    /// The DCM `T` (3, 3) with `x_onhe = T x_frame`.
    fn to_onhe<'py>(&self, py: Python<'py>) -> Result<Bound<'py, PyAny>> {
        out_mat3(py, &LocalFrame::from(*self).to_onhe())
    }

    /// The DCM `T` (3, 3) with `x_to = T x_self`.
    fn to<'py>(&self, py: Python<'py>, to: &Bound<'py, PyAny>) -> Result<Bound<'py, PyAny>> {
        out_mat3(py, &LocalFrame::from(*self).to(frame_arg(to)?))
    }

    /// The unit "up" vector in this frame, shape (3,).
    fn up<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        out_vec3(py, &LocalFrame::from(*self).up()).into_any()
    }

    /// The unit "north" vector in this frame, shape (3,).
    fn north<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        out_vec3(py, &LocalFrame::from(*self).north()).into_any()
    }

    /// The unit "east" vector in this frame, shape (3,).
    fn east<'py>(&self, py: Python<'py>) -> Bound<'py, PyAny> {
        out_vec3(py, &LocalFrame::from(*self).east()).into_any()
    }

    fn __repr__(&self) -> String {
        format!("LocalFrame.{}", self.name())
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, (&'static str,))> {
        let from_name = py.get_type::<PyLocalFrame>().getattr("from_name")?;
        Ok((from_name, (self.name(),)))
    }
}

/// A fixed site on the Earth, where the rig stands.
///
/// Args:
///     latitude_rad: geodetic latitude φ [rad], positive north, within ±π/2.
///     height_m: height above the WGS-84 ellipsoid [m], within ±100 km.
///     gravity_m_s2: magnitude of the local gravity g [m/s²]; normal gravity (Somigliana +
///         free-air) when None.
///
/// Raises:
///     ConfigError: a latitude, height or gravity out of range (or NaN).
#[pyclass(name = "Site", module = "sins_py", frozen, from_py_object)]
#[derive(Clone, Copy)]
pub struct PySite(pub Site);

#[pymethods]
impl PySite {
    #[new]
    #[pyo3(signature = (latitude_rad, height_m = 0.0, gravity_m_s2 = None))]
    fn new(latitude_rad: f64, height_m: f64, gravity_m_s2: Option<f64>) -> Result<Self> {
        let site = match gravity_m_s2 {
            Some(g) => Site::with_gravity(latitude_rad, height_m, g)?,
            None => Site::new(latitude_rad, height_m)?,
        };
        Ok(PySite(site))
    }

    /// Geodetic latitude φ [rad].
    #[getter]
    fn latitude_rad(&self) -> f64 {
        self.0.latitude_rad
    }

    /// Height above the WGS-84 ellipsoid [m].
    #[getter]
    fn height_m(&self) -> f64 {
        self.0.height_m
    }

    /// Local gravity magnitude g [m/s²].
    #[getter]
    fn gravity_m_s2(&self) -> f64 {
        self.0.gravity_m_s2
    }

    /// Horizontal Earth rate Ω cos φ [rad/s].
    #[getter]
    fn horizontal_earth_rate(&self) -> f64 {
        self.0.horizontal_earth_rate()
    }

    /// Apparent acceleration on a fixed base (pointing up, magnitude g) in `frame` [m/s²],
    /// shape (3,).
    #[pyo3(signature = (frame = None))]
    fn specific_force<'py>(
        &self,
        py: Python<'py>,
        frame: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyAny>> {
        let f = opt_frame(frame)?;
        Ok(out_vec3(py, &self.0.specific_force(f)).into_any())
    }

    /// Earth rate ω_n = (Ω cos φ, Ω sin φ, 0) in ONHE, given in `frame` [rad/s], shape (3,).
    #[pyo3(signature = (frame = None))]
    fn earth_rate<'py>(
        &self,
        py: Python<'py>,
        frame: Option<&Bound<'py, PyAny>>,
    ) -> Result<Bound<'py, PyAny>> {
        let f = opt_frame(frame)?;
        Ok(out_vec3(py, &self.0.earth_rate(f)).into_any())
    }

    /// Raises DegenerateGeometryError if |φ| exceeds `max_latitude_rad` [rad], where the
    /// horizontal Earth rate is too small to give an azimuth.
    fn check_alignable(&self, max_latitude_rad: f64) -> Result<()> {
        Ok(self.0.check_alignable(max_latitude_rad)?)
    }

    fn __repr__(&self) -> String {
        format!(
            "Site(latitude_rad={:?}, height_m={:?}, gravity_m_s2={:?})",
            self.0.latitude_rad, self.0.height_m, self.0.gravity_m_s2
        )
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PySite>().is_ok_and(|o| o.0 == self.0)
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> (Bound<'py, PyType>, (f64, f64, f64)) {
        (
            py.get_type::<PySite>(),
            (self.0.latitude_rad, self.0.height_m, self.0.gravity_m_s2),
        )
    }
}

/// `frame` or ONHE when None.
pub fn opt_frame(frame: Option<&Bound<'_, PyAny>>) -> Result<LocalFrame> {
    frame.map_or(Ok(LocalFrame::Onhe), frame_arg)
}
