//! The catalogue of the quantities the procedure estimates: heading, pitch and roll at the last
//! position, then every sensor parameter of the joint model — one [`Param`] each, with its
//! name, its unit in SI and on a datasheet, and where it lives in a [`Calibration`], a
//! [`Bound`] and the [`Priors`].
//!
//! Everything that lists the quantities reads this table: the scenario Monte Carlo's report
//! (`sins.mc/1`), the planner's predicted σ (`sins.plan/2`), the Python bindings'
//! `Calibration.values`. The names are those of the JSON schemas; the order is the table's.
//!
//! ```
//! use sins_core::params::{self, Group, QUANTITIES};
//! use sins_core::units::MICRO_G;
//!
//! let p = params::find("accel_bias_y").unwrap();
//! assert_eq!((p.group, p.index), (Group::AccelBias, 1));
//! assert_eq!((p.datasheet_unit, p.datasheet_unit_display), ("ug", "µg"));
//! assert_eq!(p.to_datasheet(5.0 * MICRO_G), 5.0);
//! let attitude: Vec<&str> = QUANTITIES[..3].iter().map(|q| q.name).collect();
//! assert_eq!(attitude, ["heading", "pitch", "roll"]);
//! assert_eq!(Group::GyroMisalignment.params().len(), 6);
//! ```

use crate::attitude::Euler;
use crate::procedure::{Bound, Calibration, Estimate, Priors};
use crate::units::{ARCMIN, DEG_PER_HOUR, G0, MICRO_G, PPM, URAD};

/// The off-diagonal entries `(row, column)` of a misalignment matrix in the order of
/// [`Calibration::gyro_misalignment_rad`]: xy, xz, yx, yz, zx, zy.
pub const OFF_DIAGONAL: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

/// The array of `$s` (a [`Calibration`] or a [`Bound`]: their fields have the same names)
/// that holds group `$g`; `None` for the attitude.
macro_rules! group_field {
    ($g:expr, $s:expr) => {
        match $g {
            Group::Attitude => None,
            Group::GyroBias => Some(&$s.gyro_bias_rad_s[..]),
            Group::AccelBias => Some(&$s.accel_bias_m_s2[..]),
            Group::AccelScale => Some(&$s.accel_scale[..]),
            Group::GyroScale => Some(&$s.gyro_scale[..]),
            Group::GyroMisalignment => Some(&$s.gyro_misalignment_rad[..]),
            Group::AccelMisalignment => Some(&$s.accel_misalignment_rad[..]),
            Group::GyroGSensitivity => Some(&$s.gyro_g_sensitivity[..]),
        }
    };
}

/// What a quantity is part of: the attitude, or one array of sensor parameters (a field of
/// [`Calibration`] and [`Bound`] of the same name, [`Group::field`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Group {
    /// Heading, pitch and roll at the last position ([`Calibration::euler`]) \[rad\].
    Attitude,
    /// Gyro biases Δω in sensor axes \[rad/s\].
    GyroBias,
    /// Accelerometer biases Δa in sensor axes \[m/s²\].
    AccelBias,
    /// Accelerometer scale-factor errors d11, d22, d33 \[1\].
    AccelScale,
    /// Gyro scale-factor errors (diagonal of K_g − I) \[1\].
    GyroScale,
    /// Gyro misalignments (off-diagonal of K_g − I, [`OFF_DIAGONAL`] order) \[rad\].
    GyroMisalignment,
    /// Accelerometer misalignments (off-diagonal of K_a − I, [`OFF_DIAGONAL`] order) \[rad\].
    AccelMisalignment,
    /// Gyro g-sensitivity G, row-major \[rad/s per m/s²\].
    GyroGSensitivity,
}

impl Group {
    /// Every group, in the catalogue's order.
    pub const ALL: [Group; 8] = [
        Group::Attitude,
        Group::GyroBias,
        Group::AccelBias,
        Group::AccelScale,
        Group::GyroScale,
        Group::GyroMisalignment,
        Group::AccelMisalignment,
        Group::GyroGSensitivity,
    ];

    /// The sensor parameters' groups (every group but the attitude), in the catalogue's order.
    pub const SENSOR: [Group; 7] = [
        Group::GyroBias,
        Group::AccelBias,
        Group::AccelScale,
        Group::GyroScale,
        Group::GyroMisalignment,
        Group::AccelMisalignment,
        Group::GyroGSensitivity,
    ];

    /// The field of [`Calibration`] (and [`Bound`]) that holds the group: `"gyro_bias_rad_s"`,
    /// …; `"euler"` for the attitude.
    pub const fn field(self) -> &'static str {
        match self {
            Group::Attitude => "euler",
            Group::GyroBias => "gyro_bias_rad_s",
            Group::AccelBias => "accel_bias_m_s2",
            Group::AccelScale => "accel_scale",
            Group::GyroScale => "gyro_scale",
            Group::GyroMisalignment => "gyro_misalignment_rad",
            Group::AccelMisalignment => "accel_misalignment_rad",
            Group::GyroGSensitivity => "gyro_g_sensitivity",
        }
    }

    /// The number of quantities in the group.
    pub const fn len(self) -> usize {
        match self {
            Group::Attitude
            | Group::GyroBias
            | Group::AccelBias
            | Group::AccelScale
            | Group::GyroScale => 3,
            Group::GyroMisalignment | Group::AccelMisalignment => 6,
            Group::GyroGSensitivity => 9,
        }
    }

    /// Whether the group is empty (never: every group has quantities).
    pub const fn is_empty(self) -> bool {
        self.len() == 0
    }

    /// The position of the group's first quantity in [`QUANTITIES`].
    pub const fn start(self) -> usize {
        match self {
            Group::Attitude => 0,
            Group::GyroBias => 3,
            Group::AccelBias => 6,
            Group::AccelScale => 9,
            Group::GyroScale => 12,
            Group::GyroMisalignment => 15,
            Group::AccelMisalignment => 21,
            Group::GyroGSensitivity => 27,
        }
    }

    /// The group's quantities, a slice of [`QUANTITIES`].
    pub const fn params(self) -> &'static [Param] {
        QUANTITIES.split_at(self.start()).1.split_at(self.len()).0
    }

    /// The SI unit.
    pub const fn si_unit(self) -> &'static str {
        match self {
            Group::Attitude | Group::GyroMisalignment | Group::AccelMisalignment => "rad",
            Group::GyroBias => "rad/s",
            Group::AccelBias => "m/s²",
            Group::AccelScale | Group::GyroScale => "1",
            Group::GyroGSensitivity => "rad/s per m/s²",
        }
    }

    /// The datasheet unit in ASCII (what the reports and the JSON schemas write).
    pub const fn datasheet_unit(self) -> &'static str {
        self.unit().0
    }

    /// The datasheet unit as printed for a reader (`"µg"` for `"ug"`).
    pub const fn datasheet_unit_display(self) -> &'static str {
        self.unit().1
    }

    /// The size of one datasheet unit in SI.
    pub const fn per_datasheet_unit(self) -> f64 {
        self.unit().2
    }

    const fn unit(self) -> (&'static str, &'static str, f64) {
        match self {
            Group::Attitude => ("arcmin", "′", ARCMIN),
            Group::GyroBias => ("deg/h", "°/h", DEG_PER_HOUR),
            Group::AccelBias => ("ug", "µg", MICRO_G),
            Group::AccelScale | Group::GyroScale => ("ppm", "ppm", PPM),
            Group::GyroMisalignment | Group::AccelMisalignment => ("urad", "µrad", URAD),
            Group::GyroGSensitivity => ("deg/h/g", "°/h/g", DEG_PER_HOUR / G0),
        }
    }

    /// The group's estimates in `cal` (`None` for the attitude, which is an [`Euler`]:
    /// [`Param::estimate`] reads it).
    pub fn estimates(self, cal: &Calibration) -> Option<&[Estimate]> {
        group_field!(self, cal)
    }

    /// The group's σ in `bound` (`None` for the attitude: [`Param::bound`] reads it).
    pub fn bounds(self, bound: &Bound) -> Option<&[f64]> {
        group_field!(self, bound)
    }

    /// The datasheet prior σ of every quantity of the group (SI; `None`: flat, or the
    /// attitude, which has none; `Some(0)`: known zero).
    pub fn prior(self, priors: &Priors) -> Option<f64> {
        match self {
            Group::Attitude => None,
            Group::GyroBias => priors.gyro_bias_rad_s,
            Group::AccelBias => priors.accel_bias_m_s2,
            Group::AccelScale => priors.accel_scale,
            Group::GyroScale => priors.gyro_scale,
            Group::GyroMisalignment => priors.gyro_misalignment_rad,
            Group::AccelMisalignment => priors.accel_misalignment_rad,
            Group::GyroGSensitivity => priors.gyro_g_sensitivity_rad_s_per_m_s2,
        }
    }
}

/// One estimated quantity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// Its name in the reports and the JSON schemas (`"heading"`, `"gyro_bias_x"`,
    /// `"gyro_misalignment_xy"`, `"gyro_g_sensitivity_zx"`).
    pub name: &'static str,
    /// The group it is part of.
    pub group: Group,
    /// Its place in the group: the axis (x, y, z) of a triad or of the attitude's (heading,
    /// pitch, roll), the place in [`OFF_DIAGONAL`] of a misalignment, row-major of G.
    pub index: usize,
    /// The SI unit of its values ([`Group::si_unit`]).
    pub si_unit: &'static str,
    /// The datasheet unit in ASCII (`"ug"`), as the reports write it.
    pub datasheet_unit: &'static str,
    /// The datasheet unit as printed for a reader (`"µg"`).
    pub datasheet_unit_display: &'static str,
    /// The size of one datasheet unit in SI (`MICRO_G` for `"ug"`).
    pub per_datasheet_unit: f64,
}

const fn param(name: &'static str, group: Group, index: usize) -> Param {
    Param {
        name,
        group,
        index,
        si_unit: group.si_unit(),
        datasheet_unit: group.datasheet_unit(),
        datasheet_unit_display: group.datasheet_unit_display(),
        per_datasheet_unit: group.per_datasheet_unit(),
    }
}

impl Param {
    /// Its estimate in `cal`; the attitude's is the final attitude's angle with
    /// [`Calibration::predicted_error_std`] as its σ, always observable.
    pub fn estimate(&self, cal: &Calibration) -> Estimate {
        match self.group.estimates(cal) {
            Some(e) => e[self.index],
            None => Estimate {
                value: Some(euler_component(&cal.euler, self.index)),
                std_dev: euler_component(&cal.predicted_error_std, self.index),
                observable: true,
            },
        }
    }

    /// Its σ in `bound` (SI).
    pub fn bound(&self, bound: &Bound) -> f64 {
        match self.group.bounds(bound) {
            Some(b) => b[self.index],
            None => euler_component(&bound.euler_std, self.index),
        }
    }

    /// Its datasheet prior σ (SI; `None` for a flat prior or the attitude; `Some(0)` for a
    /// term known zero, not estimated).
    pub fn prior(&self, priors: &Priors) -> Option<f64> {
        self.group.prior(priors)
    }

    /// Its component of `euler` (`None` for a sensor parameter): where an attitude's truth is
    /// read.
    pub fn of_euler(&self, euler: &Euler) -> Option<f64> {
        match self.group {
            Group::Attitude => Some(euler_component(euler, self.index)),
            _ => None,
        }
    }

    /// Its entry `(row, column)` in the matrix of its group: the diagonal of a scale factor
    /// (`(j, j)`), [`OFF_DIAGONAL`] for a misalignment, row-major for G; `(j, 0)` of a
    /// bias or attitude column. Where a truth held as a matrix is read.
    pub const fn entry(&self) -> (usize, usize) {
        match self.group {
            Group::Attitude | Group::GyroBias | Group::AccelBias => (self.index, 0),
            Group::AccelScale | Group::GyroScale => (self.index, self.index),
            Group::GyroMisalignment | Group::AccelMisalignment => OFF_DIAGONAL[self.index],
            Group::GyroGSensitivity => (self.index / 3, self.index % 3),
        }
    }

    /// A value in SI in the datasheet unit.
    pub fn to_datasheet(&self, si: f64) -> f64 {
        si / self.per_datasheet_unit
    }

    /// A value in the datasheet unit in SI.
    pub fn from_datasheet(&self, value: f64) -> f64 {
        value * self.per_datasheet_unit
    }
}

fn euler_component(e: &Euler, index: usize) -> f64 {
    match index {
        0 => e.heading_rad,
        1 => e.pitch_rad,
        _ => e.roll_rad,
    }
}

/// Every estimated quantity: heading, pitch and roll, then the sensor parameters group by
/// group ([`Group::ALL`] order).
pub const QUANTITIES: [Param; 36] = [
    param("heading", Group::Attitude, 0),
    param("pitch", Group::Attitude, 1),
    param("roll", Group::Attitude, 2),
    param("gyro_bias_x", Group::GyroBias, 0),
    param("gyro_bias_y", Group::GyroBias, 1),
    param("gyro_bias_z", Group::GyroBias, 2),
    param("accel_bias_x", Group::AccelBias, 0),
    param("accel_bias_y", Group::AccelBias, 1),
    param("accel_bias_z", Group::AccelBias, 2),
    param("accel_scale_x", Group::AccelScale, 0),
    param("accel_scale_y", Group::AccelScale, 1),
    param("accel_scale_z", Group::AccelScale, 2),
    param("gyro_scale_x", Group::GyroScale, 0),
    param("gyro_scale_y", Group::GyroScale, 1),
    param("gyro_scale_z", Group::GyroScale, 2),
    param("gyro_misalignment_xy", Group::GyroMisalignment, 0),
    param("gyro_misalignment_xz", Group::GyroMisalignment, 1),
    param("gyro_misalignment_yx", Group::GyroMisalignment, 2),
    param("gyro_misalignment_yz", Group::GyroMisalignment, 3),
    param("gyro_misalignment_zx", Group::GyroMisalignment, 4),
    param("gyro_misalignment_zy", Group::GyroMisalignment, 5),
    param("accel_misalignment_xy", Group::AccelMisalignment, 0),
    param("accel_misalignment_xz", Group::AccelMisalignment, 1),
    param("accel_misalignment_yx", Group::AccelMisalignment, 2),
    param("accel_misalignment_yz", Group::AccelMisalignment, 3),
    param("accel_misalignment_zx", Group::AccelMisalignment, 4),
    param("accel_misalignment_zy", Group::AccelMisalignment, 5),
    param("gyro_g_sensitivity_xx", Group::GyroGSensitivity, 0),
    param("gyro_g_sensitivity_xy", Group::GyroGSensitivity, 1),
    param("gyro_g_sensitivity_xz", Group::GyroGSensitivity, 2),
    param("gyro_g_sensitivity_yx", Group::GyroGSensitivity, 3),
    param("gyro_g_sensitivity_yy", Group::GyroGSensitivity, 4),
    param("gyro_g_sensitivity_yz", Group::GyroGSensitivity, 5),
    param("gyro_g_sensitivity_zx", Group::GyroGSensitivity, 6),
    param("gyro_g_sensitivity_zy", Group::GyroGSensitivity, 7),
    param("gyro_g_sensitivity_zz", Group::GyroGSensitivity, 8),
];

/// Heading, pitch and roll: the first three of [`QUANTITIES`].
pub const ATTITUDE: &[Param] = Group::Attitude.params();

/// The sensor parameters: [`QUANTITIES`] after the attitude.
pub const SENSOR_PARAMS: &[Param] = QUANTITIES.split_at(3).1;

/// The position of quantity `name` in [`QUANTITIES`].
pub fn index_of(name: &str) -> Option<usize> {
    QUANTITIES.iter().position(|q| q.name == name)
}

/// The quantity named `name`.
pub fn find(name: &str) -> Option<&'static Param> {
    index_of(name).map(|i| &QUANTITIES[i])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::attitude::Attitude;
    use crate::frame::LocalFrame;
    use crate::procedure::ObservationModel;
    use nalgebra::{Matrix3, Vector3};

    const MARKER: f64 = 1234.5;
    const ANGLES: [&str; 3] = ["heading", "pitch", "roll"];
    const AXES: [&str; 3] = ["x", "y", "z"];
    const OFF: [&str; 6] = ["xy", "xz", "yx", "yz", "zx", "zy"];
    const G: [&str; 9] = ["xx", "xy", "xz", "yx", "yy", "yz", "zx", "zy", "zz"];

    /// The element of `fields` that `name` names, found from the name alone (the prefix names
    /// the field, the suffix the element; no prefix: the name is the element's): written
    /// apart from the catalogue's groups and indices.
    fn element<'a, T>(name: &str, fields: [(&str, &'a mut [T], &[&str]); 8]) -> &'a mut T {
        for (prefix, field, suffixes) in fields {
            let suffix = match prefix {
                "" => Some(name),
                _ => name.strip_prefix(prefix).and_then(|s| s.strip_prefix('_')),
            };
            if let Some(k) = suffix.and_then(|s| suffixes.iter().position(|x| *x == s)) {
                return &mut field[k];
            }
        }
        panic!("{name}: no field");
    }

    /// The fields of a `Calibration` or a `Bound` (the same names) and `angles` standing for
    /// heading, pitch and roll, as [`element`] takes them.
    macro_rules! fields {
        ($c:ident, $angles:ident) => {
            [
                ("", &mut $angles, &ANGLES),
                ("gyro_bias", &mut $c.gyro_bias_rad_s, &AXES),
                ("accel_bias", &mut $c.accel_bias_m_s2, &AXES),
                ("accel_scale", &mut $c.accel_scale, &AXES),
                ("gyro_scale", &mut $c.gyro_scale, &AXES),
                ("gyro_misalignment", &mut $c.gyro_misalignment_rad, &OFF),
                ("accel_misalignment", &mut $c.accel_misalignment_rad, &OFF),
                ("gyro_g_sensitivity", &mut $c.gyro_g_sensitivity, &G),
            ]
        };
    }

    fn calibration() -> Calibration {
        let zero = Euler::new(0.0, 0.0, 0.0);
        let att = Attitude::from_dcm_unchecked(LocalFrame::Onhe, Matrix3::identity());
        Calibration {
            model: ObservationModel::Joint,
            gyro_bias_rad_s: [Estimate::NOT_ESTIMATED; 3],
            accel_bias_m_s2: [Estimate::NOT_ESTIMATED; 3],
            accel_scale: [Estimate::NOT_ESTIMATED; 3],
            attitude: att,
            euler: zero,
            predicted_error_std: zero,
            two_vector_attitude: att,
            series: [None; 3],
            gyro_scale: [Estimate::NOT_ESTIMATED; 3],
            gyro_misalignment_rad: [Estimate::NOT_ESTIMATED; 6],
            accel_misalignment_rad: [Estimate::NOT_ESTIMATED; 6],
            gyro_g_sensitivity: [Estimate::NOT_ESTIMATED; 9],
            crlb: None,
        }
    }

    fn bound() -> Bound {
        Bound {
            gyro_bias_rad_s: [0.0; 3],
            accel_bias_m_s2: [0.0; 3],
            accel_scale: [0.0; 3],
            gyro_scale: [0.0; 3],
            gyro_misalignment_rad: [0.0; 6],
            accel_misalignment_rad: [0.0; 6],
            gyro_g_sensitivity: [0.0; 9],
            attitude_error_std_rad: Vector3::zeros(),
            euler_std: Euler::new(0.0, 0.0, 0.0),
        }
    }

    #[test]
    fn names_are_unique_and_in_group_order() {
        for (i, p) in QUANTITIES.iter().enumerate() {
            assert_eq!(index_of(p.name), Some(i), "{} is not unique", p.name);
            assert_eq!(p.group.params()[p.index], *p);
            assert_eq!(i, p.group.start() + p.index);
        }
        let lens: usize = Group::ALL.iter().map(|g| g.len()).sum();
        assert_eq!(lens, QUANTITIES.len());
        assert_eq!(ATTITUDE.len() + SENSOR_PARAMS.len(), QUANTITIES.len());
        assert!(SENSOR_PARAMS.iter().all(|p| p.group != Group::Attitude));
        assert_eq!(find("gyro_bias"), None);
    }

    #[test]
    fn every_estimate_accessor_reads_its_own_field() {
        let marked = Estimate {
            value: Some(MARKER),
            std_dev: 2.0 * MARKER,
            observable: true,
        };
        for (i, p) in QUANTITIES.iter().enumerate() {
            let mut c = calibration();
            let mut angles = [Estimate::NOT_ESTIMATED; 3];
            *element(p.name, fields!(c, angles)) = marked;
            let [h, p_, r] = angles.map(|e| (e.value.unwrap_or(0.0), e.std_dev));
            c.euler = Euler::new(h.0, p_.0, r.0);
            c.predicted_error_std = Euler::new(h.1, p_.1, r.1);
            for (j, q) in QUANTITIES.iter().enumerate() {
                let e = q.estimate(&c);
                assert_eq!(
                    e.value == Some(MARKER) && e.std_dev == 2.0 * MARKER,
                    i == j,
                    "{} marked, {} read {e:?}",
                    p.name,
                    q.name
                );
            }
        }
    }

    #[test]
    fn every_bound_accessor_reads_its_own_field() {
        for (i, p) in QUANTITIES.iter().enumerate() {
            let mut b = bound();
            let mut angles = [0.0; 3];
            *element(p.name, fields!(b, angles)) = MARKER;
            b.euler_std = Euler::new(angles[0], angles[1], angles[2]);
            for (j, q) in QUANTITIES.iter().enumerate() {
                assert_eq!(
                    q.bound(&b) == MARKER,
                    i == j,
                    "{} marked, {} read",
                    p.name,
                    q.name
                );
            }
        }
    }

    #[test]
    fn priors_euler_and_entries_follow_the_name() {
        let priors = Priors {
            gyro_bias_rad_s: Some(1.0),
            accel_bias_m_s2: Some(2.0),
            accel_scale: Some(3.0),
            gyro_scale: Some(4.0),
            gyro_misalignment_rad: Some(5.0),
            accel_misalignment_rad: Some(6.0),
            gyro_g_sensitivity_rad_s_per_m_s2: Some(7.0),
            table: None,
        };
        let by_prefix = [
            ("gyro_bias", 1.0),
            ("accel_bias", 2.0),
            ("accel_scale", 3.0),
            ("gyro_scale", 4.0),
            ("gyro_misalignment", 5.0),
            ("accel_misalignment", 6.0),
            ("gyro_g_sensitivity", 7.0),
        ];
        let e = Euler::new(1.0, 2.0, 3.0);
        let axis = |c: u8| usize::from(c - b'x');
        for p in &QUANTITIES {
            let want = by_prefix
                .iter()
                .find(|(n, _)| p.name.starts_with(n))
                .map(|x| x.1);
            assert_eq!(p.prior(&priors), want, "{}", p.name);
            let angle = ANGLES.iter().position(|n| *n == p.name);
            assert_eq!(p.of_euler(&e), angle.map(|k| k as f64 + 1.0), "{}", p.name);
            // The suffix's letters are the row and column (one letter: the row).
            let s = p.name.rsplit('_').next().unwrap_or("").as_bytes();
            if angle.is_none() {
                let want = match s {
                    [r] if p.name.contains("scale") => (axis(*r), axis(*r)),
                    [r] => (axis(*r), 0),
                    [r, c] => (axis(*r), axis(*c)),
                    _ => panic!("{}", p.name),
                };
                assert_eq!(p.entry(), want, "{}", p.name);
            }
        }
    }

    #[test]
    fn units_are_the_reports() {
        let units: [(&str, &str, f64); 8] = [
            ("heading", "arcmin", ARCMIN),
            ("gyro_bias_z", "deg/h", DEG_PER_HOUR),
            ("accel_bias_x", "ug", 1e-6 * G0),
            ("accel_scale_x", "ppm", 1e-6),
            ("gyro_scale_y", "ppm", 1e-6),
            ("gyro_misalignment_zy", "urad", 1e-6),
            ("accel_misalignment_xy", "urad", 1e-6),
            ("gyro_g_sensitivity_yx", "deg/h/g", DEG_PER_HOUR / G0),
        ];
        for (name, unit, si) in units {
            let p = find(name).expect("in the catalogue");
            assert_eq!(p.datasheet_unit, unit);
            assert_eq!(p.per_datasheet_unit, si);
            assert!((p.from_datasheet(p.to_datasheet(0.3)) - 0.3).abs() < 1e-15);
        }
        assert!(QUANTITIES
            .iter()
            .all(|p| p.datasheet_unit.is_ascii() && !p.datasheet_unit_display.is_empty()));
    }
}
