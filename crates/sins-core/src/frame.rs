//! Local-level frames (ONHE, NED, ENU) and the site with its reference vectors.
//!
//! The paper works in ONHE (north, up, east — right-handed). NED and ENU are offered because
//! that is what most tools use. Internally everything physical is the same whatever frame the
//! caller picks; only the components change.
//!
//! # Examples
//!
//! A site's specific force points up with the magnitude of normal gravity, and its Earth rate
//! has the same length in every frame:
//!
//! ```
//! use sins_core::earth::{normal_gravity, EARTH_RATE_RAD_S};
//! use sins_core::frame::{LocalFrame, Site};
//! use sins_core::units::DEG;
//!
//! let site = Site::new(55.0 * DEG, 150.0)?;
//! assert_eq!(site.gravity_m_s2, normal_gravity(55.0 * DEG, 150.0));
//! // NED: up is −z, so the specific force on a fixed base is (0, 0, −g)
//! let f = site.specific_force(LocalFrame::Ned);
//! assert!((f.z + site.gravity_m_s2).abs() < 1e-12);
//! for frame in LocalFrame::ALL {
//!     assert!((site.earth_rate(frame).norm() - EARTH_RATE_RAD_S).abs() < 1e-18);
//! }
//! assert!((site.horizontal_earth_rate() - EARTH_RATE_RAD_S * (55.0 * DEG).cos()).abs() < 1e-18);
//! // ONHE → NED → ONHE is the identity
//! let t = LocalFrame::Ned.to(LocalFrame::Onhe) * LocalFrame::Onhe.to(LocalFrame::Ned);
//! assert!((t - nalgebra::Matrix3::identity()).norm() < 1e-15);
//! // a site beyond the pole is refused
//! assert!(Site::new(95.0 * DEG, 0.0).is_err());
//! # Ok::<(), sins_core::error::Error>(())
//! ```

use nalgebra::{Matrix3, Vector3};

use crate::earth::{normal_gravity, EARTH_RATE_RAD_S};
use crate::error::Error;
use crate::math;

/// A local-level (navigation) frame at the site.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum LocalFrame {
    /// The paper's frame: x north, y up (H), z east.
    #[default]
    Onhe,
    /// x north, y east, z down.
    Ned,
    /// x east, y north, z up.
    Enu,
}

impl LocalFrame {
    /// All three frames, for iteration in tests and tools.
    pub const ALL: [LocalFrame; 3] = [LocalFrame::Onhe, LocalFrame::Ned, LocalFrame::Enu];

    /// The DCM `T` with `x_frame = T x_onhe`.
    pub fn from_onhe(self) -> Matrix3<f64> {
        match self {
            LocalFrame::Onhe => Matrix3::identity(),
            // (N, E, D) = (N, E, −U)
            LocalFrame::Ned => Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0),
            // (E, N, U)
            LocalFrame::Enu => Matrix3::new(0.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0),
        }
    }

    /// The DCM with `x_onhe = T x_frame` (the transpose of [`LocalFrame::from_onhe`]).
    pub fn to_onhe(self) -> Matrix3<f64> {
        self.from_onhe().transpose()
    }

    /// The DCM `T` with `x_to = T x_self`.
    pub fn to(self, to: LocalFrame) -> Matrix3<f64> {
        to.from_onhe() * self.to_onhe()
    }

    /// The unit "up" vector in this frame.
    pub fn up(self) -> Vector3<f64> {
        self.from_onhe() * Vector3::new(0.0, 1.0, 0.0)
    }

    /// The unit "north" vector in this frame.
    pub fn north(self) -> Vector3<f64> {
        self.from_onhe() * Vector3::new(1.0, 0.0, 0.0)
    }

    /// The unit "east" vector in this frame.
    pub fn east(self) -> Vector3<f64> {
        self.from_onhe() * Vector3::new(0.0, 0.0, 1.0)
    }

    /// A short name: `"ONHE"`, `"NED"` or `"ENU"`.
    pub fn name(self) -> &'static str {
        match self {
            LocalFrame::Onhe => "ONHE",
            LocalFrame::Ned => "NED",
            LocalFrame::Enu => "ENU",
        }
    }
}

/// A fixed site on the Earth: where the rig stands.
///
/// Built by [`Site::new`] or [`Site::with_gravity`], which check the physical ranges; the
/// fields are public to read, and a struct literal outside this crate is not possible
/// (`#[non_exhaustive]`), so every `Site` passed the checks. Deserialising checks them too:
/// the file form has exactly one of `latitude_rad` / `latitude_deg`, an optional `height_m`
/// (default 0) and an optional `gravity_m_s2` (default: normal gravity at the latitude and
/// height); it is written back with `latitude_rad` and the gravity used.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "serde",
    derive(serde::Serialize, serde::Deserialize),
    serde(try_from = "SiteRepr", into = "SiteRepr")
)]
#[non_exhaustive]
pub struct Site {
    /// Geodetic latitude φ \[rad\], positive north.
    pub latitude_rad: f64,
    /// Height above the WGS-84 ellipsoid \[m\].
    pub height_m: f64,
    /// Magnitude of the apparent acceleration (local gravity) g \[m/s²\].
    pub gravity_m_s2: f64,
}

/// The gravity magnitudes [`Site::with_gravity`] accepts \[m/s²\].
pub const GRAVITY_RANGE_M_S2: (f64, f64) = (9.0, 10.5);

/// The file form of a [`Site`]; checked by [`Site::with_gravity`] on the way in.
#[cfg(feature = "serde")]
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct SiteRepr {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    latitude_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    latitude_deg: Option<f64>,
    #[serde(default)]
    height_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gravity_m_s2: Option<f64>,
}

#[cfg(feature = "serde")]
impl TryFrom<SiteRepr> for Site {
    type Error = Error;
    fn try_from(r: SiteRepr) -> Result<Self, Error> {
        let latitude_rad = match (r.latitude_rad, r.latitude_deg) {
            (Some(l), None) => l,
            (None, Some(d)) => d.to_radians(),
            // Neither or both: the NaN makes the message "latitude_rad = NaN"; say which.
            (None, None) => {
                return Err(Error::InvalidSite {
                    what: "latitude (none of latitude_rad, latitude_deg given)",
                    value: f64::NAN,
                })
            }
            (Some(_), Some(d)) => {
                return Err(Error::InvalidSite {
                    what: "latitude_deg (latitude_rad given too; give one)",
                    value: d,
                })
            }
        };
        match r.gravity_m_s2 {
            Some(g) => Site::with_gravity(latitude_rad, r.height_m, g),
            None => Site::new(latitude_rad, r.height_m),
        }
    }
}

#[cfg(feature = "serde")]
impl From<Site> for SiteRepr {
    fn from(s: Site) -> Self {
        SiteRepr {
            latitude_rad: Some(s.latitude_rad),
            latitude_deg: None,
            height_m: s.height_m,
            gravity_m_s2: Some(s.gravity_m_s2),
        }
    }
}

impl Site {
    /// A site with normal gravity from [`normal_gravity`] (Somigliana + free-air).
    pub fn new(latitude_rad: f64, height_m: f64) -> Result<Self, Error> {
        let g = normal_gravity(latitude_rad, height_m);
        Self::with_gravity(latitude_rad, height_m, g)
    }

    /// A site with a given gravity magnitude \[m/s²\] (e.g. a measured value).
    pub fn with_gravity(
        latitude_rad: f64,
        height_m: f64,
        gravity_m_s2: f64,
    ) -> Result<Self, Error> {
        if !latitude_rad.is_finite() || latitude_rad.abs() > core::f64::consts::FRAC_PI_2 {
            return Err(Error::InvalidSite {
                what: "latitude_rad",
                value: latitude_rad,
            });
        }
        if !height_m.is_finite() || height_m.abs() > 1.0e5 {
            return Err(Error::InvalidSite {
                what: "height_m",
                value: height_m,
            });
        }
        // Gravity anywhere within ±100 km of the ellipsoid lies in 9.47–9.84 m/s²; the range
        // leaves room for a measured value and refuses a unit slip (g in ft/s², cm/s², 1e6).
        if !(GRAVITY_RANGE_M_S2.0..=GRAVITY_RANGE_M_S2.1).contains(&gravity_m_s2) {
            return Err(Error::InvalidSite {
                what: "gravity_m_s2",
                value: gravity_m_s2,
            });
        }
        Ok(Site {
            latitude_rad,
            height_m,
            gravity_m_s2,
        })
    }

    /// The checks of [`Site::with_gravity`] on a site whose public fields may have been edited
    /// after it was built.
    pub fn validate(&self) -> Result<(), Error> {
        Site::with_gravity(self.latitude_rad, self.height_m, self.gravity_m_s2).map(|_| ())
    }

    /// Apparent acceleration (specific force on a fixed base, `g_n = (0, g, 0)` in ONHE) in
    /// `frame` \[m/s²\]: it points up.
    pub fn specific_force(&self, frame: LocalFrame) -> Vector3<f64> {
        frame.up() * self.gravity_m_s2
    }

    /// Earth rate `ω_n = (Ω cos φ, Ω sin φ, 0)` in ONHE, given in `frame` \[rad/s\].
    pub fn earth_rate(&self, frame: LocalFrame) -> Vector3<f64> {
        let (s, c) = (math::sin(self.latitude_rad), math::cos(self.latitude_rad));
        frame.from_onhe() * Vector3::new(EARTH_RATE_RAD_S * c, EARTH_RATE_RAD_S * s, 0.0)
    }

    /// Horizontal Earth rate `Ω cos φ` \[rad/s\].
    pub fn horizontal_earth_rate(&self) -> f64 {
        EARTH_RATE_RAD_S * math::cos(self.latitude_rad)
    }

    /// `Err(PolarLatitude)` if |φ| exceeds `max_latitude_rad`, where the horizontal Earth rate is
    /// too small to give an azimuth; `Err(NonFinite)` for a NaN limit and `Err(InvalidSite)`
    /// for a limit outside \[0, π/2\].
    pub fn check_alignable(&self, max_latitude_rad: f64) -> Result<(), Error> {
        // A NaN limit would pass every site (every comparison with NaN is false).
        if max_latitude_rad.is_nan() {
            return Err(Error::NonFinite {
                what: "max_latitude_rad",
            });
        }
        if !(0.0..=core::f64::consts::FRAC_PI_2).contains(&max_latitude_rad) {
            return Err(Error::InvalidSite {
                what: "max_latitude_rad (the limit, within [0, π/2])",
                value: max_latitude_rad,
            });
        }
        if self.latitude_rad.abs() > max_latitude_rad {
            Err(Error::PolarLatitude {
                latitude_rad: self.latitude_rad,
                max_latitude_rad,
            })
        } else {
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_are_rotations_and_agree() {
        for f in LocalFrame::ALL {
            let t = f.from_onhe();
            assert!((t * t.transpose() - Matrix3::identity()).norm() < 1e-15);
            assert!((t.determinant() - 1.0).abs() < 1e-15);
            // north × up = east in every right-handed frame with these axes
            assert!((f.north().cross(&f.up()) - f.east()).norm() < 1e-15);
        }
        let site = Site::new(0.7, 100.0).unwrap();
        let w_ned = site.earth_rate(LocalFrame::Ned);
        let w_enu = site.earth_rate(LocalFrame::Enu);
        assert!((LocalFrame::Ned.to(LocalFrame::Enu) * w_ned - w_enu).norm() < 1e-20);
        assert!(
            w_ned.z < 0.0,
            "Earth rate points up in the north: negative down component"
        );
    }

    #[test]
    fn bad_sites() {
        assert!(matches!(
            Site::new(f64::NAN, 0.0),
            Err(Error::InvalidSite { .. })
        ));
        assert!(matches!(
            Site::new(2.0, 0.0),
            Err(Error::InvalidSite { .. })
        ));
        assert!(matches!(
            Site::with_gravity(0.5, 0.0, -1.0),
            Err(Error::InvalidSite { .. })
        ));
    }
}
