//! The error type of the attitude mathematics (frames, two-vector method, error model).

use core::fmt;

/// What went wrong in the frame and attitude mathematics. Every variant names the offending input.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// An input contains NaN or infinity.
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A vector that must have a direction is zero (or below the smallest normal magnitude).
    ZeroVector {
        /// Which input.
        what: &'static str,
    },
    /// The specific force and the angular rate are too close to parallel to define a frame
    /// (at the poles, or with garbage input).
    NearlyParallel {
        /// The angle between the two vectors \[rad\] (0 ≤ angle ≤ π/2 taken as the acute angle).
        angle_rad: f64,
        /// The smallest acute angle accepted \[rad\] ([`crate::two_vector::TwoVectorConfig`]).
        min_angle_rad: f64,
    },
    /// The horizontal Earth rate vanishes (or nearly) at this latitude: no azimuth reference.
    PolarLatitude {
        /// The latitude \[rad\].
        latitude_rad: f64,
        /// The largest |latitude| accepted \[rad\].
        max_latitude_rad: f64,
    },
    /// A latitude outside \[−π/2, π/2\], a height outside ±100 km or a gravity outside
    /// [`crate::frame::GRAVITY_RANGE_M_S2`].
    InvalidSite {
        /// Which input.
        what: &'static str,
        /// Its value (SI).
        value: f64,
    },
    /// A matrix that must be a rotation (orthonormal, determinant +1) is not.
    NotRotation {
        /// Which input.
        what: &'static str,
        /// ‖MᵀM − I‖_max, or |det − 1| for a reflection.
        deviation: f64,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            Error::ZeroVector { what } => write!(f, "{what} is a zero vector"),
            Error::NearlyParallel { angle_rad, min_angle_rad } => write!(
                f,
                "specific force and angular rate are nearly parallel: {:.6} deg apart, need at least {:.6} deg",
                Num(angle_rad.to_degrees()),
                Num(min_angle_rad.to_degrees())
            ),
            Error::PolarLatitude { latitude_rad, max_latitude_rad } => write!(
                f,
                "latitude {:.6} deg is too close to a pole: the horizontal Earth rate vanishes (limit ±{:.6} deg)",
                Num(latitude_rad.to_degrees()),
                Num(max_latitude_rad.to_degrees())
            ),
            Error::InvalidSite { what, value } => write!(f, "invalid site: {what} = {}", Num(value)),
            Error::NotRotation { what, deviation } => {
                write!(f, "{what} is not a rotation matrix (deviation {deviation:.3e})")
            }
        }
    }
}

impl core::error::Error for Error {}

/// An `f64` for a message: as `{}` (or `{:.p}`) for magnitudes in \[1e-4, 1e6), in exponent
/// form otherwise, so an absurd input never prints as 300 digits. NaN and ±inf as `{}`.
///
/// ```
/// use sins_core::error::Num;
/// assert_eq!(Num(0.25).to_string(), "0.25");
/// assert_eq!(Num(1e300).to_string(), "1e300");
/// assert_eq!(format!("{:.2}", Num(1e-9)), "1.00e-9");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        let plain = !x.is_finite() || x == 0.0 || (1e-4..1e6).contains(&x.abs());
        match (plain, f.precision()) {
            (true, Some(p)) => write!(f, "{x:.p$}"),
            (true, None) => write!(f, "{x}"),
            (false, Some(p)) => write!(f, "{x:.p$e}"),
            (false, None) => write!(f, "{x:e}"),
        }
    }
}

/// `Err(NonFinite)` unless every element is finite.
pub(crate) fn check_finite<const R: usize, const C: usize>(
    m: &nalgebra::SMatrix<f64, R, C>,
    what: &'static str,
) -> Result<(), Error> {
    if m.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { what })
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    /// Issue 15 item 11: messages printed 300-digit numbers (`{}` of a huge f64).
    #[test]
    fn error_messages_print_huge_numbers_in_exponent_form() {
        use crate::lsq::LsqError;
        use crate::procedure::ProcedureError;
        let msgs = [
            Error::InvalidSite {
                what: "height_m",
                value: 1e300,
            }
            .to_string(),
            Error::NearlyParallel {
                angle_rad: 1e300,
                min_angle_rad: f64::NAN,
            }
            .to_string(),
            ProcedureError::InvalidConfig {
                what: "delta_rad",
                value: -1e300,
            }
            .to_string(),
            LsqError::InvalidConfig {
                what: "rank_rtol",
                value: 1e300,
            }
            .to_string(),
            crate::filters::FilterError::BadInterval {
                sample: 0,
                dt_s: 1e300,
            }
            .to_string(),
        ];
        for m in msgs {
            assert!(m.len() < 200 && !m.contains("0000000000"), "{m}");
        }
        assert_eq!(Num(1.5).to_string(), "1.5");
        assert_eq!(Num(-2e-9).to_string(), "-2e-9");
        assert_eq!(std::format!("{:.3}", Num(1e300)), "1.000e300");
    }
}
