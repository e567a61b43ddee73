//! Exact per-position readings of the paper's schedule from a true attitude: the input of the
//! procedure's tests (no simulator, no samples).

use nalgebra::{Matrix3, Vector3};
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::frame::LocalFrame;
use sins_core::platform::PlatformAxis;
use sins_core::procedure::{PositionTag, ProcedureConfig, Series};

/// Constant sensor errors applied to the true readings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct SensorErrors {
    /// Gyro biases, sensor axes \[rad/s\].
    pub gyro_bias_rad_s: Vector3<f64>,
    /// Accelerometer biases, sensor axes \[m/s²\].
    pub accel_bias_m_s2: Vector3<f64>,
    /// Accelerometer scale-factor errors \[1\].
    pub accel_scale: Vector3<f64>,
}

impl Default for SensorErrors {
    /// No errors.
    fn default() -> Self {
        SensorErrors {
            gyro_bias_rad_s: Vector3::zeros(),
            accel_bias_m_s2: Vector3::zeros(),
            accel_scale: Vector3::zeros(),
        }
    }
}

impl SensorErrors {
    /// Biases and scale factors as given.
    pub fn new(
        gyro_bias_rad_s: Vector3<f64>,
        accel_bias_m_s2: Vector3<f64>,
        accel_scale: Vector3<f64>,
    ) -> Self {
        SensorErrors {
            gyro_bias_rad_s,
            accel_bias_m_s2,
            accel_scale,
        }
    }
}

/// One position of [`PaperReadings`]: its tag, its exact mean readings, the exact turn from the
/// previous position of its series (`None` at position 0) and the true DCM there.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Position {
    /// The position.
    pub tag: PositionTag,
    /// Its mean readings over `dwell_s`.
    pub reading: PositionReading,
    /// The exact turn to it (no time passes, so no Earth rotation).
    pub turn: Option<MeasuredTurn>,
    /// The true DCM ONHE → sensor at the position.
    pub c: Matrix3<f64>,
}

/// The positions of the paper's schedule in feeding order: series 1 from `c0`, the
/// repositioning by 180° about OZ, series 2 about OX, series 3 about OZ when `cfg.series3`.
/// `turn_error(k)` is the error \[rad\] of the k-th commanded turn (the repositioning turn has
/// none).
pub struct PaperReadings<F> {
    cfg: ProcedureConfig,
    errors: SensorErrors,
    turn_error: F,
    dwell_s: f64,
    c: Matrix3<f64>,
    g_n: Vector3<f64>,
    w_n: Vector3<f64>,
    series: usize,
    index: usize,
    turn: usize,
}

impl<F: FnMut(usize) -> f64> PaperReadings<F> {
    /// The readings of `cfg`'s schedule (δ, n, series 3, site) from the true DCM `c0`.
    pub fn new(
        cfg: &ProcedureConfig,
        c0: Matrix3<f64>,
        errors: SensorErrors,
        dwell_s: f64,
        turn_error: F,
    ) -> Self {
        PaperReadings {
            cfg: *cfg,
            errors,
            turn_error,
            dwell_s,
            c: c0,
            g_n: cfg.site.specific_force(LocalFrame::Onhe),
            w_n: cfg.site.earth_rate(LocalFrame::Onhe),
            series: 0,
            index: 0,
            turn: 0,
        }
    }
}

impl<F: FnMut(usize) -> f64> Iterator for PaperReadings<F> {
    type Item = Position;

    fn next(&mut self) -> Option<Position> {
        if self.index > self.cfg.n_turns {
            self.series += 1;
            self.index = 0;
        }
        let n_series = if self.cfg.series3 { 3 } else { 2 };
        if self.series >= n_series {
            return None;
        }
        let s = Series::from_index(self.series)?;
        let i = self.index;
        if s == Series::Two && i == 0 {
            self.c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * self.c;
        }
        let mut turn = None;
        if i > 0 {
            let dc = s
                .turn_axis()
                .turn_matrix(self.cfg.delta_rad + (self.turn_error)(self.turn));
            self.c = dc * self.c;
            self.turn += 1;
            turn = Some(MeasuredTurn::exact(dc, 0.0));
        }
        let e = &self.errors;
        let f = (Matrix3::identity() + Matrix3::from_diagonal(&e.accel_scale))
            * (self.c * self.g_n)
            + e.accel_bias_m_s2;
        let w = self.c * self.w_n + e.gyro_bias_rad_s;
        self.index += 1;
        Some(Position {
            tag: PositionTag::new(s, i),
            reading: PositionReading::from_means(w, f, self.dwell_s),
            turn,
            c: self.c,
        })
    }
}
