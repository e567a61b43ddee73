//! The WGS-84 Earth: constants, Earth rate and normal gravity.
//!
//! # Examples
//!
//! Normal gravity grows from the equator to the poles, and the Earth turns by 15 deg/h:
//!
//! ```
//! use sins_core::earth::{normal_gravity, EARTH_RATE_RAD_S, WGS84_GAMMA_E_M_S2};
//! use sins_core::units::{DEG, DEG_PER_HOUR};
//!
//! let g_equator = normal_gravity(0.0, 0.0); // [m/s²]
//! assert!((g_equator - 9.78).abs() < 1e-3);
//! assert!((g_equator - WGS84_GAMMA_E_M_S2).abs() < 1e-12);
//! assert!(normal_gravity(90.0 * DEG, 0.0) > normal_gravity(45.0 * DEG, 0.0));
//! // gravity falls off with height (about 3.1e-6 m/s² per metre)
//! assert!(normal_gravity(45.0 * DEG, 1000.0) < normal_gravity(45.0 * DEG, 0.0));
//! assert!((EARTH_RATE_RAD_S / DEG_PER_HOUR - 15.04).abs() < 0.01);
//! ```

use crate::math;

/// WGS-84 semi-major axis \[m\].
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS-84 flattening \[1\].
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 semi-minor axis \[m\].
pub const WGS84_B_M: f64 = WGS84_A_M * (1.0 - WGS84_F);
/// WGS-84 first eccentricity squared \[1\].
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 geocentric gravitational constant GM \[m³/s²\].
pub const WGS84_GM_M3_S2: f64 = 3.986_004_418e14;
/// Earth rotation rate (WGS-84) \[rad/s\]; the paper's ω_з.
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;
/// Normal gravity at the equator (WGS-84) \[m/s²\].
pub const WGS84_GAMMA_E_M_S2: f64 = 9.780_325_335_9;
/// Normal gravity at the poles (WGS-84) \[m/s²\].
pub const WGS84_GAMMA_P_M_S2: f64 = 9.832_184_937_8;

/// Normal gravity \[m/s²\] at geodetic latitude `latitude_rad` and ellipsoidal height `height_m`.
///
/// Somigliana's closed formula on the WGS-84 ellipsoid, with the second-order free-air
/// correction of NIMA TR8350.2 (eq. 4-3) for the height:
/// `γ_h = γ (1 − 2/a (1 + f + m − 2 f sin²φ) h + 3 h²/a²)`.
///
/// ```
/// use sins_core::{earth::normal_gravity, units::DEG};
/// let g = normal_gravity(45.0 * DEG, 0.0);
/// assert!((g - 9.806_197_77).abs() < 1e-7);
/// ```
pub fn normal_gravity(latitude_rad: f64, height_m: f64) -> f64 {
    let s = math::sin(latitude_rad);
    let s2 = s * s;
    let k = (WGS84_B_M * WGS84_GAMMA_P_M_S2) / (WGS84_A_M * WGS84_GAMMA_E_M_S2) - 1.0;
    let gamma = WGS84_GAMMA_E_M_S2 * (1.0 + k * s2) / math::sqrt(1.0 - WGS84_E2 * s2);
    // m = ω² a² b / GM
    let m =
        EARTH_RATE_RAD_S * EARTH_RATE_RAD_S * WGS84_A_M * WGS84_A_M * WGS84_B_M / WGS84_GM_M3_S2;
    let a = WGS84_A_M;
    gamma
        * (1.0 - 2.0 / a * (1.0 + WGS84_F + m - 2.0 * WGS84_F * s2) * height_m
            + 3.0 * height_m * height_m / (a * a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::DEG;

    #[test]
    fn somigliana_reference_values() {
        // WGS-84 normal gravity on the ellipsoid (NIMA TR8350.2, Table 4.1 derived values).
        assert!((normal_gravity(0.0, 0.0) - WGS84_GAMMA_E_M_S2).abs() < 1e-12);
        assert!((normal_gravity(90.0 * DEG, 0.0) - WGS84_GAMMA_P_M_S2).abs() < 1e-9);
        // Free-air gradient ≈ −3.086e-6 s⁻² near the surface.
        let grad = (normal_gravity(45.0 * DEG, 100.0) - normal_gravity(45.0 * DEG, 0.0)) / 100.0;
        assert!((grad + 3.086e-6).abs() < 0.01e-6, "{grad}");
    }
}
