//! Sensor-axes conventions: how a record's sensor axes point in the vehicle.
//!
//! Heading, pitch and roll in this crate read the sensor triad as (forward, left, up) — the
//! convention `"flu"`. Records come in others: PSINS's are X right, Y forward, Z up (`"rfu"`),
//! aircraft IMUs often forward, right, down (`"frd"`). A [`SensorAxes`] names where each sensor
//! axis points, one letter per axis (`f`/`b` forward/back, `l`/`r` left/right, `u`/`d` up/down),
//! and maps increments into the (forward, left, up) triad before alignment:
//! `x_flu = M x_sensor` ([`SensorAxes::matrix`]).
//!
//! # Examples
//! ```
//! use nalgebra::Vector3;
//! use sins_core::axes::SensorAxes;
//! let psins: SensorAxes = "rfu".parse().unwrap();
//! // The record's Y axis points forward: it becomes the first (forward) component.
//! assert_eq!(psins.to_flu(&Vector3::new(1.0, 2.0, 3.0)), Vector3::new(2.0, -1.0, 3.0));
//! assert_eq!(psins.as_str(), "rfu");
//! assert!("rrr".parse::<SensorAxes>().is_err()); // not three different directions
//! assert!("flx".parse::<SensorAxes>().is_err()); // 'x' is not a direction
//! ```

use core::fmt;
use core::str::FromStr;

use nalgebra::{Matrix3, Vector3};

/// Where each sensor axis points, as three letters of `f b l r u d` (a right-handed set).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct SensorAxes {
    /// The letters, lower case ASCII.
    letters: [u8; 3],
    /// For sensor axis i: the (forward, left, up) component it feeds and its sign.
    map: [(u8, i8); 3],
}

/// Why a sensor-axes convention was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum AxesError {
    /// Not exactly three letters.
    Length {
        /// The number of characters given.
        len: usize,
    },
    /// A character that is not one of `f b l r u d`.
    Letter {
        /// The character.
        letter: char,
    },
    /// Two axes along the same line (e.g. `"fbu"`, `"rrr"`).
    Repeated,
    /// A left-handed set (e.g. `"fru"`): no rotation maps it to (forward, left, up).
    LeftHanded,
}

impl fmt::Display for AxesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AxesError::Length { len } => write!(
                f,
                "sensor axes: {len} characters, expected three letters of f, b, l, r, u, d (e.g. rfu)"
            ),
            AxesError::Letter { letter } => write!(
                f,
                "sensor axes: {letter:?} is not one of f, b, l, r, u, d"
            ),
            AxesError::Repeated => write!(f, "sensor axes: two axes point along the same line"),
            AxesError::LeftHanded => write!(f, "sensor axes: not a right-handed set of axes"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for AxesError {}

impl SensorAxes {
    /// Forward, left, up: the convention heading, pitch and roll are defined in (identity).
    pub const FLU: SensorAxes = SensorAxes {
        letters: *b"flu",
        map: [(0, 1), (1, 1), (2, 1)],
    };

    /// The convention named by three letters (case-insensitive), e.g. `"rfu"` for PSINS.
    pub fn new(letters: &str) -> Result<Self, AxesError> {
        let len = letters.chars().count();
        if len != 3 {
            return Err(AxesError::Length { len });
        }
        let mut out = [0u8; 3];
        let mut map = [(0u8, 0i8); 3];
        for (i, c) in letters.chars().enumerate() {
            let c = c.to_ascii_lowercase();
            let m = match c {
                'f' => (0, 1),
                'b' => (0, -1),
                'l' => (1, 1),
                'r' => (1, -1),
                'u' => (2, 1),
                'd' => (2, -1),
                _ => return Err(AxesError::Letter { letter: c }),
            };
            out[i] = c as u8;
            map[i] = m;
        }
        if map[0].0 == map[1].0 || map[0].0 == map[2].0 || map[1].0 == map[2].0 {
            return Err(AxesError::Repeated);
        }
        let axes = SensorAxes { letters: out, map };
        if axes.matrix().determinant() < 0.0 {
            return Err(AxesError::LeftHanded);
        }
        Ok(axes)
    }

    /// The three letters, e.g. `"rfu"`.
    pub fn as_str(&self) -> &str {
        // Only ASCII letters from the table above are stored.
        core::str::from_utf8(&self.letters).unwrap_or("flu")
    }

    /// `M` with `x_flu = M x_sensor` (a signed permutation, det +1).
    pub fn matrix(&self) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for (i, &(k, s)) in self.map.iter().enumerate() {
            m[(k as usize, i)] = f64::from(s);
        }
        m
    }

    /// A vector in sensor axes expressed in (forward, left, up) axes — exact (a permutation
    /// with signs, no rounding).
    pub fn to_flu(&self, x_sensor: &Vector3<f64>) -> Vector3<f64> {
        let mut out = Vector3::zeros();
        for (i, &(k, s)) in self.map.iter().enumerate() {
            out[k as usize] = if s > 0 { x_sensor[i] } else { -x_sensor[i] };
        }
        out
    }

    /// A sample with its increments expressed in (forward, left, up) axes.
    pub fn sample_to_flu(&self, s: &crate::sample::ImuSample) -> crate::sample::ImuSample {
        crate::sample::ImuSample {
            dtheta_rad: self.to_flu(&s.dtheta_rad),
            dv_m_s: self.to_flu(&s.dv_m_s),
            ..*s
        }
    }

    /// Every sample's increments expressed in (forward, left, up) axes, in place (nothing to
    /// do for `flu`).
    pub fn samples_to_flu(&self, samples: &mut [crate::sample::ImuSample]) {
        if self.is_flu() {
            return;
        }
        for s in samples {
            *s = self.sample_to_flu(s);
        }
    }

    /// Whether this is the (forward, left, up) convention itself.
    pub fn is_flu(&self) -> bool {
        *self == SensorAxes::FLU
    }
}

impl Default for SensorAxes {
    fn default() -> Self {
        SensorAxes::FLU
    }
}

impl FromStr for SensorAxes {
    type Err = AxesError;
    fn from_str(s: &str) -> Result<Self, AxesError> {
        SensorAxes::new(s)
    }
}

impl fmt::Display for SensorAxes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(feature = "serde")]
impl serde::Serialize for SensorAxes {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

#[cfg(feature = "serde")]
impl<'de> serde::Deserialize<'de> for SensorAxes {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = SensorAxes;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("three letters of f, b, l, r, u, d, e.g. \"rfu\"")
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<SensorAxes, E> {
                SensorAxes::new(v).map_err(E::custom)
            }
        }
        d.deserialize_str(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_letter_triple_is_classified() {
        let l = ['f', 'b', 'l', 'r', 'u', 'd'];
        let mut right_handed = 0;
        for a in l {
            for b in l {
                for c in l {
                    let s = [a, b, c];
                    let name: [u8; 3] = [a as u8, b as u8, c as u8];
                    let name = core::str::from_utf8(&name).unwrap();
                    match SensorAxes::new(name) {
                        Ok(axes) => {
                            right_handed += 1;
                            let m = axes.matrix();
                            assert!((m.determinant() - 1.0).abs() < 1e-15, "{s:?}");
                            let x = Vector3::new(0.25, -1.5, 3.0);
                            assert_eq!(axes.to_flu(&x), m * x);
                            let sample = crate::sample::ImuSample {
                                t_s: 1.0,
                                dt_s: 0.01,
                                dtheta_rad: x,
                                dv_m_s: -x,
                            };
                            let flu = axes.sample_to_flu(&sample);
                            assert_eq!((flu.dtheta_rad, flu.dv_m_s), (m * x, -(m * x)));
                            assert_eq!((flu.t_s, flu.dt_s), (1.0, 0.01));
                            assert_eq!(axes.as_str(), name);
                        }
                        Err(AxesError::Repeated) | Err(AxesError::LeftHanded) => {}
                        Err(e) => panic!("{s:?}: {e:?}"),
                    }
                }
            }
        }
        // 6 × 4 × 2 = 48 ordered triples along three distinct lines, half of them right-handed.
        assert_eq!(right_handed, 24);
    }

    #[test]
    fn errors_name_the_problem() {
        assert_eq!(SensorAxes::new("fl"), Err(AxesError::Length { len: 2 }));
        assert_eq!(
            SensorAxes::new("flx"),
            Err(AxesError::Letter { letter: 'x' })
        );
        assert_eq!(SensorAxes::new("fru"), Err(AxesError::LeftHanded));
        assert_eq!(SensorAxes::new("ffu"), Err(AxesError::Repeated));
        assert_eq!(SensorAxes::new("RFU").unwrap().as_str(), "rfu");
        assert!(SensorAxes::new("flu").unwrap().is_flu());
    }
}
