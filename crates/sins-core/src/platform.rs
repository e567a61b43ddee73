//! The platform axes of a turntable (the frame OXYZ) and the paper's turn matrices about them.
//!
//! # Sign convention
//! A positive turn is right-handed about the platform axis, and the platform attitude
//! `P` (`x_p = P x_n`) becomes `ΔC · P` with, for a turn by δ about OZ,
//! `ΔC = [[cos δ, sin δ, 0], [−sin δ, cos δ, 0], [0, 0, 1]]` (the paper's eq. 5) and about OX
//! `ΔC = [[1, 0, 0], [0, cos δ, sin δ], [0, −sin δ, cos δ]]` (eq. 11).
//!
//! # Examples
//!
//! A turn by δ about OZ leaves OZ where it is, and four quarter turns bring the platform back:
//!
//! ```
//! use nalgebra::{Matrix3, Vector3};
//! use sins_core::platform::PlatformAxis;
//! use sins_core::units::DEG;
//!
//! let dc = PlatformAxis::Z.turn_matrix(30.0 * DEG);
//! assert!((dc * Vector3::z() - Vector3::z()).norm() < 1e-15);
//! assert!((dc[(0, 1)] - (30.0 * DEG).sin()).abs() < 1e-15); // eq. (5)
//!
//! let quarter = PlatformAxis::X.turn_matrix(90.0 * DEG);
//! let full = quarter * quarter * quarter * quarter;
//! assert!((full - Matrix3::identity()).norm() < 1e-12);
//! assert_eq!(PlatformAxis::from_index(2), Some(PlatformAxis::Z));
//! ```

use core::fmt;

use nalgebra::Matrix3;

use crate::math;

/// A platform axis of the turntable (the frame OXYZ). In a file (`serde`): `"X"`, `"Y"`,
/// `"Z"`, or lower case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum PlatformAxis {
    /// OX.
    #[cfg_attr(feature = "serde", serde(alias = "x"))]
    X,
    /// OY.
    #[cfg_attr(feature = "serde", serde(alias = "y"))]
    Y,
    /// OZ.
    #[cfg_attr(feature = "serde", serde(alias = "z"))]
    Z,
}

impl PlatformAxis {
    /// X, Y, Z in index order.
    pub const ALL: [PlatformAxis; 3] = [PlatformAxis::X, PlatformAxis::Y, PlatformAxis::Z];

    /// 0, 1, 2 for X, Y, Z.
    pub const fn index(self) -> usize {
        match self {
            PlatformAxis::X => 0,
            PlatformAxis::Y => 1,
            PlatformAxis::Z => 2,
        }
    }

    /// The axis of index 0, 1 or 2; `None` for any other index.
    pub const fn from_index(i: usize) -> Option<Self> {
        match i {
            0 => Some(PlatformAxis::X),
            1 => Some(PlatformAxis::Y),
            2 => Some(PlatformAxis::Z),
            _ => None,
        }
    }

    /// `"X"`, `"Y"` or `"Z"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            PlatformAxis::X => "X",
            PlatformAxis::Y => "Y",
            PlatformAxis::Z => "Z",
        }
    }

    /// The paper's passive turn matrix ΔC(δ) about this axis, `P_new = ΔC P_old` (eqs. 5, 11;
    /// see the module docs).
    pub fn turn_matrix(self, angle_rad: f64) -> Matrix3<f64> {
        let (s, c) = (math::sin(angle_rad), math::cos(angle_rad));
        match self {
            PlatformAxis::X => Matrix3::new(1.0, 0.0, 0.0, 0.0, c, s, 0.0, -s, c),
            PlatformAxis::Y => Matrix3::new(c, 0.0, -s, 0.0, 1.0, 0.0, s, 0.0, c),
            PlatformAxis::Z => Matrix3::new(c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0),
        }
    }
}

impl From<PlatformAxis> for usize {
    fn from(a: PlatformAxis) -> usize {
        a.index()
    }
}

/// A platform-axis index that is not 0, 1 or 2.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct InvalidAxisIndex {
    /// The index given.
    pub index: usize,
}

impl fmt::Display for InvalidAxisIndex {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "platform axis index {} (expected 0 = OX, 1 = OY or 2 = OZ)",
            self.index
        )
    }
}

impl core::error::Error for InvalidAxisIndex {}

impl TryFrom<usize> for PlatformAxis {
    type Error = InvalidAxisIndex;
    fn try_from(index: usize) -> Result<Self, InvalidAxisIndex> {
        PlatformAxis::from_index(index).ok_or(InvalidAxisIndex { index })
    }
}

impl fmt::Display for PlatformAxis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn turn_matrix_matches_paper() {
        let d = 0.3f64;
        let m = PlatformAxis::Z.turn_matrix(d);
        assert_eq!(m[(0, 1)], math::sin(d));
        assert_eq!(m[(1, 0)], -math::sin(d));
        let m = PlatformAxis::X.turn_matrix(d);
        assert_eq!(m[(1, 2)], math::sin(d));
        assert_eq!(m[(2, 1)], -math::sin(d));
        for a in PlatformAxis::ALL {
            // ΔC = exp(−δ[e×]): the passive matrix of a right-handed turn
            let mut e = nalgebra::Vector3::zeros();
            e[a.index()] = -d;
            assert!((crate::attitude::exp_so3(&e) - a.turn_matrix(d)).norm() < 1e-15);
            assert_eq!(PlatformAxis::from_index(a.index()), Some(a));
        }
        assert_eq!(PlatformAxis::from_index(3), None);
        assert_eq!(
            PlatformAxis::try_from(7),
            Err(InvalidAxisIndex { index: 7 })
        );
        assert_eq!(PlatformAxis::try_from(1), Ok(PlatformAxis::Y));
    }
}
