//! Filters on the sample stream: averaging of a static position, a static-interval detector and
//! the integration of the gyros over a turn.
//!
//! Both take raw increments (Δθ \[rad\], Δv \[m/s\] in sensor axes over `dt` \[s\]) — what a strapdown
//! IMU outputs — and hand on a [`PositionReading`] per static position: the input of
//! [`crate::procedure`]. Neither allocates; both hold a fixed, small state whatever the length of
//! the record.
//!
//! # Examples
//!
//! A synthetic record at 100 Hz: 12 s at rest, a 90° turn about the sensor z axis at 10 deg/s,
//! 12 s at rest. The [`StaticDetector`] finds the two dwells, the [`PositionAverager`] of a
//! dwell gives the mean of its increments, and the [`TurnIntegrator`] measures the turn:
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::filters::{PositionAverager, StaticDetector, StaticDetectorConfig, TurnIntegrator};
//! use sins_core::platform::PlatformAxis;
//! use sins_core::units::{DEG, DEG_PER_HOUR, DEG_PER_S, G0};
//!
//! let dt_s = 0.01;
//! let w_rest = Vector3::new(10.0, 0.0, 8.0) * DEG_PER_HOUR; // [rad/s]: the Earth rate
//! let w_turn = Vector3::new(0.0, 0.0, 10.0 * DEG_PER_S);
//! let f = Vector3::new(0.0, 0.0, G0); // [m/s²]
//! let (n_rest, n_turn) = (1200, 900); // 12 s, 9 s
//!
//! let mut detector = StaticDetector::new(StaticDetectorConfig::default())?;
//! let mut averager = PositionAverager::new();
//! let mut turn = TurnIntegrator::new();
//! let mut found = Vec::new();
//! for k in 0..(2 * n_rest + n_turn) {
//!     let t_s = (k + 1) as f64 * dt_s;
//!     let moving = (n_rest..n_rest + n_turn).contains(&k);
//!     let w = if moving { w_turn } else { w_rest };
//!     let (dtheta, dv) = (w * dt_s, f * dt_s);
//!     found.extend(detector.push(t_s, dt_s, &dtheta, &dv)?);
//!     if k < n_rest {
//!         averager.push(t_s, dt_s, &dtheta, &dv)?;
//!     } else if moving {
//!         turn.push(dt_s, &dtheta)?;
//!     }
//! }
//! found.extend(detector.finish());
//!
//! // two dwells, each at least the detector's shortest interval, each at rest
//! assert_eq!(found.len(), 2);
//! for r in &found {
//!     assert!(r.duration_s >= 5.0 && r.duration_s <= 12.0);
//!     assert!((r.rate_rad_s - w_rest).norm() < 1e-12);
//! }
//! assert!(found[0].t_end_s <= 12.0 && found[1].t_start_s >= 21.0);
//!
//! // the mean of the first dwell is the mean of its input
//! let first = averager.reading()?;
//! assert_eq!(first.samples, 1200);
//! assert!((first.duration_s - 12.0).abs() < 1e-9);
//! assert!((first.rate_rad_s - w_rest).norm() < 1e-15);
//! assert!((first.specific_force_m_s2 - f).norm() < 1e-12);
//!
//! // the gyros measured a right-handed turn by 90° about z
//! let g = turn.turn().rotation;
//! assert!((g - PlatformAxis::Z.turn_matrix(90.0 * DEG)).norm() < 1e-9);
//! # Ok::<(), sins_core::filters::FilterError>(())
//! ```

mod averaging;
mod static_detector;
mod turn_integrator;

pub use averaging::{PositionAverager, PositionReading};
// The batch length behind the readings' standard errors, for the procedure's weights.
pub(crate) use averaging::BATCH_S;
pub use static_detector::{StaticDetector, StaticDetectorConfig};
pub use turn_integrator::{MeasuredTurn, TurnIntegrator};

use core::fmt;

use nalgebra::{ArrayStorage, Matrix3, Vector3};

// nalgebra's `zeros()` and `identity()` are not `const fn`: these are, for the filters' `const`
// constructors (a controller built in a `static`, not on a microcontroller's stack).
/// The zero vector, in `const` context.
pub(crate) const ZERO_3: Vector3<f64> = Vector3::from_array_storage(ArrayStorage([[0.0; 3]]));
/// The zero matrix, in `const` context.
pub(crate) const ZERO_33: Matrix3<f64> = Matrix3::from_array_storage(ArrayStorage([[0.0; 3]; 3]));
/// The identity, in `const` context.
pub(crate) const IDENTITY_33: Matrix3<f64> = Matrix3::from_array_storage(ArrayStorage([
    [1.0, 0.0, 0.0],
    [0.0, 1.0, 0.0],
    [0.0, 0.0, 1.0],
]));

/// What went wrong in a filter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum FilterError {
    /// A sample contains NaN or infinity.
    NonFinite {
        /// Index of the sample in the stream fed to this filter (0-based).
        sample: u64,
    },
    /// A sample interval is zero, negative or not finite.
    BadInterval {
        /// Index of the sample (0-based).
        sample: u64,
        /// The interval \[s\].
        dt_s: f64,
    },
    /// A reading was asked for before any sample was added.
    Empty,
    /// An invalid configuration value.
    InvalidConfig {
        /// Which field.
        what: &'static str,
        /// Its value.
        value: f64,
    },
    /// A finite sample no strapdown IMU gives: an angular rate above
    /// [`MAX_SAMPLE_RATE_RAD_S`], a specific force above [`MAX_SAMPLE_SPECIFIC_FORCE_M_S2`] or
    /// an interval above [`MAX_SAMPLE_INTERVAL_S`]. Refused before it enters a filter, where
    /// it would overflow the sums into NaN.
    Implausible {
        /// Index of the sample (0-based).
        sample: u64,
        /// Which quantity (`"|dtheta|/dt [rad/s]"`, `"|dv|/dt [m/s²]"`, `"dt_s"`).
        what: &'static str,
        /// Its value (SI).
        value: f64,
    },
}

/// The largest angular rate of one sample the filters accept \[rad/s\] (≈ 5700 deg/s, beyond
/// the range of any strapdown gyro): a larger |Δθ|/dt is a corrupt record.
pub const MAX_SAMPLE_RATE_RAD_S: f64 = 100.0;

/// The largest specific force of one sample the filters accept \[m/s²\] (≈ 1000 g, beyond the
/// range of any navigation accelerometer).
pub const MAX_SAMPLE_SPECIFIC_FORCE_M_S2: f64 = 1.0e4;

/// The longest sample interval the filters accept \[s\]: an hour between two samples is a
/// gap in the record, not an IMU output rate.
pub const MAX_SAMPLE_INTERVAL_S: f64 = 3600.0;

/// Checks one sample where it enters a filter: the interval finite, > 0 and at most
/// [`MAX_SAMPLE_INTERVAL_S`], the increments finite and within [`MAX_SAMPLE_RATE_RAD_S`] /
/// [`MAX_SAMPLE_SPECIFIC_FORCE_M_S2`] of the interval. Past this check no sum of a filter can
/// overflow, so no NaN reaches the re-orthonormalisation of a turn or the procedure. The
/// record readers run it too, so a sample no command can use is refused when it is read
/// (`sample` is its index, for the message).
#[inline]
pub fn check_sample(
    sample: u64,
    dt_s: f64,
    dtheta_rad: &nalgebra::Vector3<f64>,
    dv_m_s: &nalgebra::Vector3<f64>,
) -> Result<(), FilterError> {
    // The usual sample, without a division or a square root: |v|² against (limit · dt)² with
    // a margin of 10⁻¹² for the rounding of both sides (a few ulp each), so a sample passed
    // here passes the exact test below too; whatever fails here (NaN, infinity, an overflow of
    // the squares, a rate near the limit, an interval outside [10⁻¹⁰⁰, MAX_SAMPLE_INTERVAL_S])
    // is decided by the exact test. Above 10⁻¹⁰⁰ s, (limit · dt)² cannot underflow, and a
    // |v|² that underflows is far below it.
    if (1e-100..=MAX_SAMPLE_INTERVAL_S).contains(&dt_s) {
        const MARGIN: f64 = 1.0 - 1e-12;
        let dt2 = dt_s * dt_s;
        let w_ok = dtheta_rad.norm_squared()
            <= dt2 * (MAX_SAMPLE_RATE_RAD_S * MAX_SAMPLE_RATE_RAD_S * MARGIN);
        let f_ok = dv_m_s.norm_squared()
            <= dt2 * (MAX_SAMPLE_SPECIFIC_FORCE_M_S2 * MAX_SAMPLE_SPECIFIC_FORCE_M_S2 * MARGIN);
        if w_ok & f_ok {
            return Ok(());
        }
    }
    check_sample_exact(sample, dt_s, dtheta_rad, dv_m_s)
}

/// [`check_sample`]'s exact test, which names what is wrong.
#[cold]
#[inline(never)]
fn check_sample_exact(
    sample: u64,
    dt_s: f64,
    dtheta_rad: &nalgebra::Vector3<f64>,
    dv_m_s: &nalgebra::Vector3<f64>,
) -> Result<(), FilterError> {
    if !(dt_s.is_finite() && dt_s > 0.0) {
        return Err(FilterError::BadInterval { sample, dt_s });
    }
    if !dtheta_rad
        .iter()
        .chain(dv_m_s.iter())
        .all(|x| x.is_finite())
    {
        return Err(FilterError::NonFinite { sample });
    }
    if dt_s > MAX_SAMPLE_INTERVAL_S {
        return Err(FilterError::Implausible {
            sample,
            what: "dt_s",
            value: dt_s,
        });
    }
    // amax first: |v| of a vector near 1e200 would overflow to inf (and still be refused, but
    // with inf as the value in the message).
    let rate = scaled_norm(dtheta_rad) / dt_s;
    if !(rate <= MAX_SAMPLE_RATE_RAD_S) {
        return Err(FilterError::Implausible {
            sample,
            what: "|dtheta|/dt [rad/s]",
            value: rate,
        });
    }
    let force = scaled_norm(dv_m_s) / dt_s;
    if !(force <= MAX_SAMPLE_SPECIFIC_FORCE_M_S2) {
        return Err(FilterError::Implausible {
            sample,
            what: "|dv|/dt [m/s²]",
            value: force,
        });
    }
    Ok(())
}

/// |v| without overflow for any finite v.
fn scaled_norm(v: &nalgebra::Vector3<f64>) -> f64 {
    let m = v.amax();
    if m > 0.0 {
        m * (v / m).norm()
    } else {
        0.0
    }
}

impl fmt::Display for FilterError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            FilterError::NonFinite { sample } => {
                write!(f, "sample {sample} contains NaN or infinity")
            }
            FilterError::BadInterval { sample, dt_s } => {
                write!(
                    f,
                    "sample {sample} has a bad interval dt = {dt_s:e} s (must be finite and > 0)"
                )
            }
            FilterError::Empty => write!(f, "no samples were averaged"),
            FilterError::InvalidConfig { what, value } => {
                write!(f, "invalid filter configuration: {what} = {value:e}")
            }
            FilterError::Implausible {
                sample,
                what,
                value,
            } => write!(
                f,
                "sample {sample} is implausible: {what} = {value:.4e} (accepted: rate ≤ \
                 {MAX_SAMPLE_RATE_RAD_S} rad/s, specific force ≤ \
                 {MAX_SAMPLE_SPECIFIC_FORCE_M_S2} m/s², dt ≤ {MAX_SAMPLE_INTERVAL_S} s)"
            ),
        }
    }
}

impl core::error::Error for FilterError {}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;
    use proptest::prelude::*;

    /// The fast test may only answer `Ok` where the exact one does; everything else is the
    /// exact test's answer, so the two always agree.
    fn agree(dt_s: f64, w: Vector3<f64>, f: Vector3<f64>) {
        // By their Debug text: an error that carries a NaN is not `==` to itself.
        assert_eq!(
            format!("{:?}", check_sample(7, dt_s, &w, &f)),
            format!("{:?}", check_sample_exact(7, dt_s, &w, &f)),
            "dt {dt_s:e}, w {w:?}, f {f:?}"
        );
    }

    /// A vector of norm `limit · dt · (1 + k ε)` in direction `d`.
    fn at_limit(d: Vector3<f64>, limit: f64, dt_s: f64, k: i32) -> Vector3<f64> {
        d.normalize() * (limit * dt_s * (1.0 + f64::from(k) * f64::EPSILON))
    }

    proptest! {
        #[test]
        fn fast_and_exact_checks_agree_near_the_limits(
            dt_exp in -12.0f64..3.5,
            dw in prop::array::uniform3(-1.0f64..1.0),
            df in prop::array::uniform3(-1.0f64..1.0),
            k in -8i32..8,
            scale in prop::sample::select(vec![1e-300, 1e-3, 0.5, 1.0, 2.0, 1e300]),
        ) {
            let dt_s = 10f64.powf(dt_exp);
            let (dw, df) = (Vector3::from(dw), Vector3::from(df));
            prop_assume!(dw.norm() > 1e-3 && df.norm() > 1e-3);
            // Right at the limits (the rounding margin), and far from them either way.
            let w = at_limit(dw, MAX_SAMPLE_RATE_RAD_S, dt_s, k);
            let f = at_limit(df, MAX_SAMPLE_SPECIFIC_FORCE_M_S2, dt_s, k);
            agree(dt_s, w, f);
            agree(dt_s, w * scale, f);
            agree(dt_s, w, f * scale);
            agree(dt_s, dw * scale, df * scale);
        }
    }

    #[test]
    fn fast_and_exact_checks_agree_on_bad_samples() {
        let w = Vector3::new(1e-4, 2e-5, 0.0);
        let f = Vector3::new(0.0, 0.0, 0.098);
        let mut cases = vec![];
        for dt_s in [
            0.01,
            0.0,
            -0.01,
            f64::NAN,
            f64::INFINITY,
            1e-300,
            1e-100,
            MAX_SAMPLE_INTERVAL_S,
            MAX_SAMPLE_INTERVAL_S * (1.0 + f64::EPSILON),
            5e-324,
        ] {
            for bad in [f64::NAN, f64::INFINITY, -f64::INFINITY, 1e200, 1e-170, 0.0] {
                let mut wb = w;
                wb[1] = bad;
                let mut fb = f;
                fb[2] = bad;
                cases.push((dt_s, wb, f));
                cases.push((dt_s, w, fb));
            }
            cases.push((dt_s, w, f));
        }
        for (dt_s, w, f) in cases {
            agree(dt_s, w, f);
        }
        // The fast test does pass the usual sample, and an error still names its quantity.
        assert_eq!(check_sample(0, 0.01, &w, &f), Ok(()));
        assert!(matches!(
            check_sample(3, 1e-300, &Vector3::new(1e-170, 0.0, 0.0), &f),
            Err(FilterError::Implausible {
                sample: 3,
                what: "|dtheta|/dt [rad/s]",
                ..
            })
        ));
    }
}
