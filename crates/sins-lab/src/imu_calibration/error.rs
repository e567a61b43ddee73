//! The error of reading, writing and computing table-free calibrations.

use std::fmt;

use sins_core::ferraris::FerrarisError;

/// What is wrong with a calibration document, an imucal file, a section list or a session.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum ImuCalibrationError {
    /// The text is not JSON or not of the document's shape.
    Json {
        /// What was read (`sins.imu-calibration/1`, `imucal calibration`, `section list`).
        what: &'static str,
        /// The parser's message.
        message: String,
    },
    /// A document of another schema or version.
    Schema {
        /// The schema expected.
        expected: &'static str,
        /// The schema found (`None`: no `schema` key).
        found: Option<String>,
    },
    /// A matrix that must be invertible is (numerically) singular.
    SingularMatrix {
        /// Which one (`accel.matrix`, `K_g`, …).
        what: &'static str,
        /// Its determinant.
        determinant: f64,
    },
    /// A value that must be finite is not.
    NonFinite {
        /// Which one.
        what: &'static str,
    },
    /// A section the method needs is not in the section list.
    SectionMissing {
        /// imucal's label of the section.
        label: &'static str,
    },
    /// A section list names a section the method does not know.
    SectionUnknown {
        /// The label.
        label: String,
    },
    /// A section's rows are not inside the record.
    SectionOutOfRange {
        /// The label.
        label: String,
        /// First row (0-based).
        start: u64,
        /// One past the last row.
        end: u64,
        /// Rows (samples) in the record.
        samples: usize,
    },
    /// An imucal unit this reader does not convert.
    ImucalUnit {
        /// The field (`acc_unit`, `from_gyr_unit`, …).
        field: &'static str,
        /// Its value.
        found: String,
    },
    /// An imucal calibration of raw counts (`a.u.`) needs the counts per SI unit to become SI.
    ImucalCounts {
        /// `acc` or `gyr`.
        sensor: &'static str,
    },
    /// An imucal `cal_type` other than Ferraris or Turntable.
    ImucalCalType {
        /// The value found.
        found: String,
    },
    /// An imucal `_format_version` other than 2.0.
    ImucalVersion {
        /// The value found.
        found: String,
    },
    /// The Ferraris method refused the session.
    Ferraris(FerrarisError),
}

impl fmt::Display for ImuCalibrationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use ImuCalibrationError as E;
        match self {
            E::Json { what, message } => write!(f, "not a valid {what}: {message}"),
            E::Schema { expected, found } => match found {
                Some(s) => write!(f, "a {s} document, not {expected}"),
                None => write!(f, "no \"schema\" key: not a {expected} document"),
            },
            E::SingularMatrix { what, determinant } => write!(
                f,
                "{what} is singular (determinant {:.3e}): not a calibration",
                determinant
            ),
            E::NonFinite { what } => write!(f, "{what} contains NaN or infinity"),
            E::SectionMissing { label } => write!(
                f,
                "the section list has no \"{label}\" (the Ferraris method needs x_p, x_a, y_p, \
                 y_a, z_p, z_a, x_rot, y_rot, z_rot)"
            ),
            E::SectionUnknown { label } => write!(
                f,
                "the section list names \"{label}\", not a Ferraris section (x_p, x_a, y_p, \
                 y_a, z_p, z_a, x_rot, y_rot, z_rot)"
            ),
            E::SectionOutOfRange {
                label,
                start,
                end,
                samples,
            } => write!(
                f,
                "section \"{label}\" spans rows {start}..{end}, the record has {samples} rows \
                 (start < end <= rows needed)"
            ),
            E::ImucalUnit { field, found } => write!(
                f,
                "imucal calibration: {field} = \"{found}\" is not a unit this reader converts \
                 (m/s^2, g, deg/s, rad/s, a.u.)"
            ),
            E::ImucalCounts { sensor } => write!(
                f,
                "imucal calibration of raw {sensor} counts (a.u.): give the counts per SI unit \
                 to convert it"
            ),
            E::ImucalCalType { found } => write!(
                f,
                "imucal calibration of type \"{found}\": only Ferraris and Turntable are read"
            ),
            E::ImucalVersion { found } => {
                write!(f, "imucal calibration format {found}: only 2.0 is read")
            }
            E::Ferraris(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ImuCalibrationError {}

impl From<FerrarisError> for ImuCalibrationError {
    fn from(e: FerrarisError) -> Self {
        ImuCalibrationError::Ferraris(e)
    }
}
