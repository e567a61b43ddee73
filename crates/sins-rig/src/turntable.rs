//! The turntable: the platform frame OXYZ, the mount matrix Q, the motion profile of a turn and
//! the errors of a real rotary device.
//!
//! # Kinematics
//! The platform attitude is `P` with `x_p = P x_n` (ONHE → platform); the sensor attitude is
//! `C = Q P` (`q_sensor_from_platform`). Every turn is about an axis fixed to the platform (the
//! paper's model: the turned axis is the innermost gimbal), so a turn by θ about the unit axis
//! `u` (platform axes) gives `P(θ) = exp(−θ[u×]) P_start`, which for the nominal axes is the
//! paper's ΔC (see [`crate::schedule`]). The platform's angular rate relative to ONHE is then
//! `θ̇ u` in platform axes, and the sensors see `Q θ̇ u + C ω_n` (Earth rate included).
//!
//! # Motion profile
//! A turn accelerates at `max_accel_rad_s2` up to `max_rate_rad_s`, cruises, and decelerates
//! (a trapezoidal rate profile; triangular for short turns), so turns take real time and the
//! gyros see them. The duration follows from the commanded angle; the realised angle differs by
//! the turn error, run on the same time profile (scaled).
//!
//! # Errors ([`TurntableErrors`])
//! - `per_turn_sigma_rad`: a random error of every turn angle; it accumulates along the schedule.
//! - `encoder_sigma_rad`: an absolute position error at every stop (fresh for every stop,
//!   relative to the axis's start position): it does not accumulate, each turn's error is the
//!   difference of the errors of its two stops.
//! - `scale_error`: a systematic angle-scale error, the realised angle being `(1 + s)·δ`.
//! - `fixed_turn_errors_rad`: explicit errors of the k-th turn of the schedule (k = 0, 1, …;
//!   e.g. the worst-case ±0.1 mrad sign combinations of the paper).
//! - `axis_misalignment_rad`: the realised axis of each platform axis is tilted by two small
//!   angles toward the next two axes (X toward Y and Z, Y toward Z and X, Z toward X and Y):
//!   axis non-orthogonality.
//! - `wobble_amplitude_rad`: while turning, the platform tilts by this amplitude about an axis
//!   perpendicular to the turned one that goes round once per revolution of the bearing:
//!   `P = exp(−[ε(φ)×]) exp(−θ[u×]) exp([ε(φ₀)×]) P_start`, `ε(φ) = w (cos φ e_b + sin φ e_c)`,
//!   φ the axis's realised bearing angle.
//!
//! The base: `base_azimuth_rad` (clockwise seen from above, like a heading) and
//! `base_misleveling_rad` (right-handed about north and east) rotate the whole table, i.e. the
//! scenario's nominal initial platform attitude `P₀` becomes `P₀ Bᵀ`,
//! `B = exp([(m_N, 0, m_E)×]) exp([(0, −a, 0)×])` in ONHE (azimuth first, then the tilt).
//!
//! # Examples
//!
//! A turn by 90° on a table limited to 10 deg/s and 10 deg/s² accelerates for 1 s, cruises
//! for 8 s and brakes for 1 s, and ends at rest on the commanded angle:
//!
//! ```
//! use sins_rig::turntable::{TurnProfile, Turntable};
//! use sins_rig::units::{DEG, DEG_PER_S};
//!
//! let p = TurnProfile::new(90.0 * DEG, 10.0 * DEG_PER_S, 10.0 * DEG_PER_S);
//! assert!((p.duration_s() - 10.0).abs() < 1e-12);
//! assert_eq!(p.breakpoints(), [1.0, 9.0]);
//! let (angle, rate) = p.at(p.duration_s());
//! assert!((angle - 90.0 * DEG).abs() < 1e-12 && rate == 0.0);
//! assert_eq!(p.at(5.0).1, 10.0 * DEG_PER_S); // cruising
//! // the ideal table has exactly these limits
//! assert_eq!(Turntable::ideal().profile(90.0 * DEG), p);
//! ```

use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use sins_core::attitude::{exp_so3, Attitude, Euler};
use sins_core::frame::LocalFrame;
use sins_core::platform::PlatformAxis;

use crate::error::{finite_all, in_range, non_negative, rotation, RigError};
use crate::schedule::{PaperSchedule, Schedule, Step};
use crate::serde_util::mat3_rows;
use crate::units::DEG;

/// The initial (nominal) attitude of the platform relative to ONHE, before the base errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum InitialPlatform {
    /// Heading, pitch and roll of the platform axes read as (forward, left, up) — the
    /// convention of [`sins_core::attitude`]. "OX west, OZ up" (the paper's series 1) is heading
    /// −90°, pitch 0, roll 0.
    Euler {
        /// Heading of OX, clockwise from north \[rad\].
        heading_rad: f64,
        /// Pitch, OX up \[rad\].
        pitch_rad: f64,
        /// Roll, OY down \[rad\].
        roll_rad: f64,
    },
    /// The DCM `P` itself (`x_p = P x_n`, ONHE), rows as written.
    Dcm {
        /// `P` \[1\].
        #[serde(with = "mat3_rows")]
        platform_from_onhe: Matrix3<f64>,
    },
}

impl Default for InitialPlatform {
    /// OX west, OZ up (the paper's series 1 start).
    fn default() -> Self {
        InitialPlatform::Euler {
            heading_rad: -90.0 * DEG,
            pitch_rad: 0.0,
            roll_rad: 0.0,
        }
    }
}

impl InitialPlatform {
    /// OX west, OY south, OZ up.
    pub fn ox_west_oz_up() -> Self {
        Self::default()
    }

    /// The initial platform attitude of the paper's series 1 ([`Schedule::paper`]): OX near
    /// west, OZ near up, with the offsets of `p`.
    pub fn paper(p: &PaperSchedule) -> Self {
        InitialPlatform::Euler {
            heading_rad: -std::f64::consts::PI / 2.0 + p.heading_offset_rad,
            pitch_rad: p.pitch_offset_rad,
            roll_rad: p.roll_offset_rad,
        }
    }

    /// The DCM `P` (ONHE → platform), checked.
    pub fn dcm(&self) -> Result<Matrix3<f64>, RigError> {
        match *self {
            InitialPlatform::Euler {
                heading_rad,
                pitch_rad,
                roll_rad,
            } => {
                finite_all([heading_rad, pitch_rad, roll_rad].iter(), || {
                    "initial_platform (heading, pitch, roll)".into()
                })?;
                Ok(Attitude::from_euler(
                    LocalFrame::Onhe,
                    Euler::new(heading_rad, pitch_rad, roll_rad),
                )
                .dcm())
            }
            InitialPlatform::Dcm { platform_from_onhe } => {
                rotation(&platform_from_onhe, 1e-9, || {
                    "initial_platform.platform_from_onhe".into()
                })?;
                Ok(platform_from_onhe)
            }
        }
    }
}

/// The largest error angle of a turntable the simulator accepts \[rad\] (≈ 5.7°: a thousand
/// times a poor table): per-turn and encoder σ, fixed turn errors, axis misalignment, wobble.
/// Beyond it the quadrature of a turn needs unbounded work per sample.
pub const MAX_TABLE_ERROR_RAD: f64 = 0.1;

/// The largest |angle-scale error| of a turntable \[1\].
pub const MAX_TABLE_SCALE_ERROR: f64 = 0.1;

/// The range of the table's rate limit \[rad/s\]: from 1e-4 (0.006 deg/s) to the filters'
/// largest plausible rate (`sins_core::filters::MAX_SAMPLE_RATE_RAD_S`).
pub const TABLE_RATE_RANGE_RAD_S: (f64, f64) = (1.0e-4, 100.0);

/// The range of the table's acceleration limit \[rad/s²\].
pub const TABLE_ACCEL_RANGE_RAD_S2: (f64, f64) = (1.0e-4, 1.0e4);

/// The errors of the rotary device. `Default` is a perfect table. See the [module docs](self).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TurntableErrors {
    /// 1σ of a random, accumulating error of every turn angle \[rad\].
    pub per_turn_sigma_rad: f64,
    /// 1σ of a random absolute (encoder) position error at every stop, not accumulating \[rad\].
    pub encoder_sigma_rad: f64,
    /// Systematic angle-scale error s: the realised angle is `(1 + s)` times the commanded \[1\].
    pub scale_error: f64,
    /// Fixed errors added to the k-th turn of the schedule (missing entries are 0) \[rad\].
    pub fixed_turn_errors_rad: Vec<f64>,
    /// Fixed tilts of the realised X, Y, Z axes toward the next two axes (cyclic) \[rad\].
    pub axis_misalignment_rad: [[f64; 2]; 3],
    /// Amplitude of the wobble of the platform while it turns \[rad\].
    pub wobble_amplitude_rad: f64,
}

impl TurntableErrors {
    /// A table whose only errors are the given fixed errors of the turns (in schedule order).
    pub fn fixed(turn_errors_rad: Vec<f64>) -> Self {
        TurntableErrors {
            fixed_turn_errors_rad: turn_errors_rad,
            ..Default::default()
        }
    }

    /// Checks every field: the σ and the wobble within \[0, [`MAX_TABLE_ERROR_RAD`]\], the
    /// fixed errors and the axis misalignment within ±[`MAX_TABLE_ERROR_RAD`], the scale
    /// error within ±[`MAX_TABLE_SCALE_ERROR`].
    pub fn validate(&self) -> Result<(), RigError> {
        let m = MAX_TABLE_ERROR_RAD;
        for (v, what) in [
            (self.per_turn_sigma_rad, "per_turn_sigma_rad"),
            (self.encoder_sigma_rad, "encoder_sigma_rad"),
            (self.wobble_amplitude_rad, "wobble_amplitude_rad"),
        ] {
            non_negative(v, || format!("turntable.errors.{what}"))?;
            in_range(v, 0.0, m, || format!("turntable.errors.{what}"))?;
        }
        in_range(
            self.scale_error,
            -MAX_TABLE_SCALE_ERROR,
            MAX_TABLE_SCALE_ERROR,
            || "turntable.errors.scale_error".into(),
        )?;
        for (k, v) in self.fixed_turn_errors_rad.iter().enumerate() {
            in_range(*v, -m, m, || {
                format!("turntable.errors.fixed_turn_errors_rad[{k}]")
            })?;
        }
        for (k, v) in self.axis_misalignment_rad.iter().flatten().enumerate() {
            in_range(*v, -m, m, || {
                format!(
                    "turntable.errors.axis_misalignment_rad[{}][{}]",
                    k / 2,
                    k % 2
                )
            })?;
        }
        Ok(())
    }

    /// Draw this trial's turn errors for `schedule` from `rng`. Two normals are drawn per turn
    /// step whatever is on, so the stream does not depend on which terms are enabled. A turn
    /// commanded as 0 does not move and gets no error.
    pub fn realise<R: Rng + ?Sized>(
        &self,
        schedule: &Schedule,
        rng: &mut R,
    ) -> TurnErrorRealisation {
        TurnErrorRealisation {
            angle_error_rad: self.turn_errors(&schedule.steps, rng).collect(),
            axes_platform: self.axes_platform(),
            wobble_amplitude_rad: self.wobble_amplitude_rad,
        }
    }

    /// The angle errors of [`Self::realise`], one per turn step of `steps` in order, drawn as
    /// they are taken: the readings-level path walks the schedule with them without storing
    /// them. A table without random terms draws nothing (the draws would be multiplied by 0;
    /// nothing else uses this stream, so the result is the same).
    pub fn turn_errors<'a, R: Rng + ?Sized>(
        &'a self,
        steps: &'a [Step],
        rng: &'a mut R,
    ) -> impl Iterator<Item = f64> + 'a {
        let mut encoder_now = [0.0f64; 3];
        let mut k = 0usize;
        let random = self.per_turn_sigma_rad != 0.0 || self.encoder_sigma_rad != 0.0;
        steps.iter().filter_map(move |s| {
            let Step::Turn {
                axis, angle_rad, ..
            } = *s
            else {
                return None;
            };
            let (n1, n2): (f64, f64) = if random {
                (rng.sample(StandardNormal), rng.sample(StandardNormal))
            } else {
                (0.0, 0.0)
            };
            let fixed = self.fixed_turn_errors_rad.get(k).copied().unwrap_or(0.0);
            k += 1;
            if angle_rad == 0.0 {
                return Some(0.0);
            }
            let a = axis.index();
            let enc = self.encoder_sigma_rad * n2;
            let e = self.scale_error * angle_rad
                + self.per_turn_sigma_rad * n1
                + fixed
                + (enc - encoder_now[a]);
            encoder_now[a] = enc;
            Some(e)
        })
    }

    /// The realised unit axes of platform X, Y, Z in platform axes (the axis misalignment).
    pub fn axes_platform(&self) -> [Vector3<f64>; 3] {
        std::array::from_fn(|i| {
            let mut u = Vector3::zeros();
            u[i] = 1.0;
            u[(i + 1) % 3] = self.axis_misalignment_rad[i][0];
            u[(i + 2) % 3] = self.axis_misalignment_rad[i][1];
            u.normalize()
        })
    }
}

/// One trial's realised turntable errors: part of the truth.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TurnErrorRealisation {
    /// Realised minus commanded angle of every turn step, in schedule order \[rad\].
    pub angle_error_rad: Vec<f64>,
    /// The realised unit axes of platform X, Y, Z in platform axes \[1\].
    pub axes_platform: [Vector3<f64>; 3],
    /// Wobble amplitude \[rad\].
    pub wobble_amplitude_rad: f64,
}

/// A trapezoidal (or triangular) rate profile for a turn of |angle|.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TurnProfile {
    /// The magnitude of the commanded angle \[rad\].
    pub angle_rad: f64,
    /// Angular acceleration \[rad/s²\].
    pub accel_rad_s2: f64,
    /// The highest rate reached \[rad/s\].
    pub peak_rate_rad_s: f64,
    /// Duration of the acceleration (and of the deceleration) phase \[s\].
    pub t_accel_s: f64,
    /// Duration of the constant-rate phase \[s\].
    pub t_cruise_s: f64,
}

impl TurnProfile {
    /// The fastest profile for |`angle_rad`| with the limits (both > 0).
    pub fn new(angle_rad: f64, max_rate_rad_s: f64, max_accel_rad_s2: f64) -> Self {
        let a = angle_rad.abs();
        let (t_acc, t_cr, peak) = if a * max_accel_rad_s2 >= max_rate_rad_s * max_rate_rad_s {
            let t_acc = max_rate_rad_s / max_accel_rad_s2;
            (t_acc, a / max_rate_rad_s - t_acc, max_rate_rad_s)
        } else {
            let t_acc = (a / max_accel_rad_s2).sqrt();
            (t_acc, 0.0, t_acc * max_accel_rad_s2)
        };
        TurnProfile {
            angle_rad: a,
            accel_rad_s2: max_accel_rad_s2,
            peak_rate_rad_s: peak,
            t_accel_s: t_acc,
            t_cruise_s: t_cr.max(0.0),
        }
    }

    /// Total duration \[s\].
    pub fn duration_s(&self) -> f64 {
        2.0 * self.t_accel_s + self.t_cruise_s
    }

    /// Angle turned \[rad\] and rate \[rad/s\] at `t` s after the start (clamped to the turn).
    #[inline]
    pub fn at(&self, t: f64) -> (f64, f64) {
        let (ta, tc, al, w) = (
            self.t_accel_s,
            self.t_cruise_s,
            self.accel_rad_s2,
            self.peak_rate_rad_s,
        );
        if t <= 0.0 {
            (0.0, 0.0)
        } else if t < ta {
            (0.5 * al * t * t, al * t)
        } else if t < ta + tc {
            (0.5 * al * ta * ta + w * (t - ta), w)
        } else {
            let r = (2.0 * ta + tc - t).max(0.0);
            (self.angle_rad - 0.5 * al * r * r, al * r)
        }
    }

    /// The times where the rate profile has a kink (end of acceleration, start of deceleration).
    pub fn breakpoints(&self) -> [f64; 2] {
        [self.t_accel_s, self.t_accel_s + self.t_cruise_s]
    }
}

/// The rotary device: mount, limits, base and errors.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Turntable {
    /// Q: `x_sensor = Q x_platform` \[1\].
    #[serde(with = "mat3_rows")]
    pub q_sensor_from_platform: Matrix3<f64>,
    /// Maximum turn rate \[rad/s\] (> 0).
    pub max_rate_rad_s: f64,
    /// Maximum angular acceleration \[rad/s²\] (> 0).
    pub max_accel_rad_s2: f64,
    /// Azimuth of the base, clockwise seen from above, added to the initial heading \[rad\].
    pub base_azimuth_rad: f64,
    /// Misleveling of the base, right-handed about north and about east \[rad\].
    pub base_misleveling_rad: [f64; 2],
    /// The device's errors.
    pub errors: TurntableErrors,
}

impl Default for Turntable {
    fn default() -> Self {
        Turntable::ideal()
    }
}

impl Turntable {
    /// A perfect table with Q = I, 10 deg/s and 10 deg/s².
    pub fn ideal() -> Self {
        Turntable {
            q_sensor_from_platform: Matrix3::identity(),
            max_rate_rad_s: 10.0 * DEG,
            max_accel_rad_s2: 10.0 * DEG,
            base_azimuth_rad: 0.0,
            base_misleveling_rad: [0.0; 2],
            errors: TurntableErrors::default(),
        }
    }

    /// Checks Q (a rotation to 1e-9), the limits (> 0) and the errors.
    pub fn validate(&self) -> Result<(), RigError> {
        rotation(&self.q_sensor_from_platform, 1e-9, || {
            "turntable.q_sensor_from_platform".into()
        })?;
        for (v, what, (lo, hi)) in [
            (
                self.max_rate_rad_s,
                "turntable.max_rate_rad_s",
                TABLE_RATE_RANGE_RAD_S,
            ),
            (
                self.max_accel_rad_s2,
                "turntable.max_accel_rad_s2",
                TABLE_ACCEL_RANGE_RAD_S2,
            ),
        ] {
            non_negative(v, || what.into())?;
            if v == 0.0 {
                return Err(RigError::Invalid {
                    what: what.into(),
                    reason: "must be > 0".into(),
                });
            }
            in_range(v, lo, hi, || what.into())?;
        }
        in_range(
            self.base_azimuth_rad,
            -2.0 * std::f64::consts::PI,
            2.0 * std::f64::consts::PI,
            || "turntable.base_azimuth_rad".into(),
        )?;
        for (k, v) in self.base_misleveling_rad.iter().enumerate() {
            in_range(*v, -MAX_TABLE_ERROR_RAD, MAX_TABLE_ERROR_RAD, || {
                format!("turntable.base_misleveling_rad[{k}]")
            })?;
        }
        self.errors.validate()
    }

    /// The motion profile of a turn by `angle_rad`.
    pub fn profile(&self, angle_rad: f64) -> TurnProfile {
        TurnProfile::new(angle_rad, self.max_rate_rad_s, self.max_accel_rad_s2)
    }

    /// The base rotation B (ONHE components, active): platform axes `a = B a_nominal`. The
    /// azimuth turn about the vertical comes first, then the tilt of the floor:
    /// `B = exp([(m_N, 0, m_E)×]) exp([(0, −a, 0)×])`.
    pub fn base_rotation(&self) -> Matrix3<f64> {
        let [m_n, m_e] = self.base_misleveling_rad;
        exp_so3(&Vector3::new(m_n, 0.0, m_e))
            * exp_so3(&Vector3::new(0.0, -self.base_azimuth_rad, 0.0))
    }

    /// The realised initial platform attitude `P₀ Bᵀ` for a nominal `initial`.
    pub fn initial_platform(&self, initial: &InitialPlatform) -> Result<Matrix3<f64>, RigError> {
        Ok(initial.dcm()? * self.base_rotation().transpose())
    }
}

/// The axis unit vector of a platform axis.
pub fn axis_unit(axis: PlatformAxis) -> Vector3<f64> {
    let mut u = Vector3::zeros();
    u[axis.index()] = 1.0;
    u
}

impl TurntableErrors {
    /// The table's accuracy as the estimator's prior ([`sins_core::procedure::TablePrior`]):
    /// the per-turn and encoder σ, and the size of the systematic scale error (fixed turn
    /// errors are not in the prior; the axis misalignment and the wobble bound the rotation
    /// across the turn axis).
    pub fn table_prior(&self) -> sins_core::procedure::TablePrior {
        let mut t = sins_core::procedure::TablePrior::new(
            self.per_turn_sigma_rad,
            self.encoder_sigma_rad,
            self.scale_error.abs(),
        );
        let mis = self
            .axis_misalignment_rad
            .iter()
            .flatten()
            .fold(0.0f64, |a, x| a.max(x.abs()));
        t.axis_rad = mis + self.wobble_amplitude_rad;
        t
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[allow(clippy::approx_constant)] // angles near π/8 and π, not the constants themselves
    fn profile_reaches_angle() {
        for a in [0.01, 0.3927, 3.14159] {
            let p = TurnProfile::new(a, 0.2, 0.5);
            let (th, w) = p.at(p.duration_s());
            assert!((th - a).abs() < 1e-14 && w.abs() < 1e-12, "{a} {th} {w}");
            assert!(p.peak_rate_rad_s <= 0.2 + 1e-15);
            // continuity at the kinks
            for b in p.breakpoints() {
                let (x0, w0) = p.at(b - 1e-9);
                let (x1, w1) = p.at(b + 1e-9);
                assert!((x0 - x1).abs() < 1e-9 && (w0 - w1).abs() < 1e-8);
            }
        }
    }

    #[test]
    fn base_azimuth_is_clockwise() {
        let t = Turntable {
            base_azimuth_rad: 0.1,
            ..Turntable::ideal()
        };
        let p = t
            .initial_platform(&InitialPlatform::Euler {
                heading_rad: 0.0,
                pitch_rad: 0.0,
                roll_rad: 0.0,
            })
            .unwrap();
        let e = Attitude::from_dcm(LocalFrame::Onhe, p).unwrap().euler();
        assert!((e.heading_rad - 0.1).abs() < 1e-12, "{e:?}");
    }

    #[test]
    fn encoder_errors_do_not_accumulate() {
        let sch = Schedule::paper(Default::default());
        let e = TurntableErrors {
            encoder_sigma_rad: 1e-4,
            ..Default::default()
        };
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(3);
        let r = e.realise(&sch, &mut rng);
        // The sum of the errors of the turns about one axis is the last stop's encoder error:
        // bounded by a few σ, not growing with the number of turns.
        let total: f64 = r.angle_error_rad.iter().sum();
        assert!(total.abs() < 1e-3);
        assert_eq!(r.angle_error_rad.len(), sch.n_turns());
    }
}
