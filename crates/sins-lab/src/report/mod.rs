//! The report types of the toolkit's JSON documents, each with its schema in `docs/schemas/`,
//! shared by the `sins` command, the Python bindings and the examples.
//!
//! - [`calibration`]: `sins.calibration/1`, the calibration and attitude of one session
//!   (`sins calibrate --json`, the attachment `results/calibration.json` of `sins calibrate
//!   -o`), with [`noise`]: where its noise model and priors came from.
//!
//! The Monte Carlo reports are [`crate::scenario_mc::McReport`] (`sins.mc/1`) and the paper's
//! experiment's (`sins.paper/1`, [`crate::experiment`]).

pub mod calibration;
pub mod noise;

pub use calibration::{CalibrationReport, LogTruth, ParamReport, SeriesReport};
pub use noise::{NoiseReport, PriorsReport};

/// A number with four significant digits, in plain notation where that reads well
/// (0.001 … 10⁵) and in scientific notation otherwise; zero as `0`.
///
/// ```
/// use sins_lab::report::significant;
/// assert_eq!(significant(3.0291), "3.029");
/// assert_eq!(significant(-2.5e-7), "-2.500e-7");
/// assert_eq!(significant(0.0), "0");
/// ```
pub fn significant(x: f64) -> String {
    let a = x.abs();
    if !x.is_finite() {
        format!("{x}")
    } else if x == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
    }
}
