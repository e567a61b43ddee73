//! What the procedure gives: the [`Calibration`] (every parameter an [`Estimate`] with its σ and
//! observability, the attitude, per-series diagnostics) and the Cramér–Rao [`Bound`] of a design.

use super::*;

/// One calibrated parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Estimate {
    /// The estimate (SI); `None` when the data cannot determine it and no datasheet prior
    /// does (the `Joint` model with a prior always gives its posterior mean, which is never
    /// worse than the prior's).
    pub value: Option<f64>,
    /// Its standard deviation (SI) from the standard errors of the readings (with the floors of
    /// [`ProcedureConfig`]) and the prior; infinite when unobservable without a prior.
    pub std_dev: f64,
    /// Whether the data determine it (`Joint` model: its posterior variance is below half
    /// its prior's, or below its expected size squared without a prior).
    pub observable: bool,
}

impl Estimate {
    /// An unobservable parameter.
    pub const UNOBSERVABLE: Estimate = Estimate {
        value: None,
        std_dev: f64::INFINITY,
        observable: false,
    };

    /// A parameter the model does not estimate (its prior says it is zero, or the model has
    /// no such unknown): no value, σ 0.
    pub const NOT_ESTIMATED: Estimate = Estimate {
        value: None,
        std_dev: 0.0,
        observable: false,
    };

    /// The value used to correct the readings: the estimate, or 0 when unobservable.
    pub fn correction(&self) -> f64 {
        self.value.unwrap_or(0.0)
    }
}

/// Diagnostics of one series.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SeriesDiagnostics {
    /// The series.
    pub series: Series,
    /// Positions used.
    pub positions: usize,
    /// Numerical rank of the solve the series went into.
    pub rank: usize,
    /// Unknowns of that solve.
    pub unknowns: usize,
    /// Condition number `‖A‖_F·‖A⁺‖_F` of the scaled (weighted) design matrix A of that solve
    /// over the directions it determines (Frobenius norms; between σ₁/σ_r and r·σ₁/σ_r for rank
    /// r). Finite whatever the null space: the unobservable directions are left out.
    pub condition_number: f64,
    /// RMS of the gyro residuals `y − H x` of the series \[rad/s\] (0 for `Paper` series 2 and 3,
    /// whose model has no gyro rows).
    pub gyro_residual_rms_rad_s: f64,
    /// RMS of the accelerometer residuals of the series \[m/s²\] (`Paper` series 1: 0).
    pub accel_residual_rms_m_s2: f64,
    /// The estimated error Φ of the initial two-vector attitude of the series (components not
    /// in the model are 0: the `Paper` model estimates Φ_H in series 1 and Φ_N, Φ_E in series 2).
    pub initial_attitude_error: AttitudeError,
    /// The largest |measured − commanded| turn angle of the series from the readings \[rad\]
    /// (NaN-free: 0 when the turn check is off).
    pub max_turn_deviation_rad: f64,
}

/// The Cramér–Rao bound of the data model: the 1σ that no unbiased estimator of the same
/// readings (with the configured noise model and priors) can beat, for every parameter and
/// for the attitude at the last position. Parameters the model holds at zero have 0.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Bound {
    /// Gyro biases \[rad/s\].
    pub gyro_bias_rad_s: [f64; 3],
    /// Accelerometer biases \[m/s²\].
    pub accel_bias_m_s2: [f64; 3],
    /// Accelerometer scale-factor errors \[1\].
    pub accel_scale: [f64; 3],
    /// Gyro scale-factor errors \[1\].
    pub gyro_scale: [f64; 3],
    /// Gyro misalignments, off-diagonal of K_g − I in the order xy, xz, yx, yz, zx, zy \[rad\].
    pub gyro_misalignment_rad: [f64; 6],
    /// Accelerometer misalignments, same order \[rad\].
    pub accel_misalignment_rad: [f64; 6],
    /// Gyro g-sensitivity G, row-major \[rad/s per m/s²\].
    pub gyro_g_sensitivity: [f64; 9],
    /// Φ = (Φ_N, Φ_H, Φ_E) at the last position \[rad\].
    pub attitude_error_std_rad: Vector3<f64>,
    /// Heading, pitch, roll at the last position \[rad\].
    pub euler_std: Euler,
}

/// The result of the procedure.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Calibration {
    /// The model used.
    pub model: ObservationModel,
    /// Gyro biases Δω in sensor axes \[rad/s\].
    pub gyro_bias_rad_s: [Estimate; 3],
    /// Accelerometer biases Δa in sensor axes \[m/s²\].
    pub accel_bias_m_s2: [Estimate; 3],
    /// Accelerometer scale-factor errors d11, d22, d33 \[1\].
    pub accel_scale: [Estimate; 3],
    /// The final attitude: two-vector method on the corrected readings of the last position,
    /// in [`ProcedureConfig::output_frame`].
    pub attitude: Attitude,
    /// Heading, pitch, roll of [`Calibration::attitude`].
    pub euler: Euler,
    /// Predicted 1σ errors of heading, pitch, roll from the uncertainty of the calibration
    /// (eq. 2 applied to the residual sensor errors; unobservable parameters count with their
    /// expected size, [`ProcedureConfig::scales`]) \[rad\].
    pub predicted_error_std: Euler,
    /// The two-vector attitude from the uncorrected readings of the same position (the known
    /// method, for comparison).
    pub two_vector_attitude: Attitude,
    /// Diagnostics per series (`None` for a series not run).
    pub series: [Option<SeriesDiagnostics>; 3],
    /// Gyro scale-factor errors (diagonal of K_g − I) \[1\] (`Joint` model).
    pub gyro_scale: [Estimate; 3],
    /// Gyro misalignments, off-diagonal of K_g − I in the order xy, xz, yx, yz, zx, zy \[rad\]
    /// (`Joint` model).
    pub gyro_misalignment_rad: [Estimate; 6],
    /// Accelerometer misalignments, same order \[rad\] (`Joint` model).
    pub accel_misalignment_rad: [Estimate; 6],
    /// Gyro g-sensitivity G, row-major \[rad/s per m/s²\] (`Joint` model).
    pub gyro_g_sensitivity: [Estimate; 9],
    /// The Cramér–Rao bound of the data model (`None` when not computed:
    /// [`ProcedureConfig::report_crlb`]).
    pub crlb: Option<Bound>,
}
