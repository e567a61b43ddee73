//! Quality figures of a calibration on a hand session that do not need a truth and are not
//! true by construction: the poses' |f| − g, and the gravity direction carried by the
//! corrected gyros from one pose to the next against the next pose's own.

use nalgebra::{Matrix3, Vector3};

use super::error::PoseError;
use super::session::StaticIntervals;
use super::solve::integrate;
use super::MAX_POSES;
use crate::attitude::exp_so3;
use crate::correction::ImuCorrection;
use crate::frame::{LocalFrame, Site};
use crate::math;
use crate::sample::ImuSample;
use crate::units::DEG;

/// The quality figures of one calibration on one session.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Quality {
    /// Number of poses (entries of [`Self::norm_error_m_s2`]).
    pub poses: usize,
    /// Per pose, |f| − g of the corrected mean specific force \[m/s²\].
    pub norm_error_m_s2: [f64; MAX_POSES],
    /// RMS of [`Self::norm_error_m_s2`] \[m/s²\].
    pub norm_error_rms_m_s2: f64,
    /// Largest |entry| of [`Self::norm_error_m_s2`] \[m/s²\].
    pub norm_error_worst_m_s2: f64,
    /// Number of transitions (entries of [`Self::carry_error_rad`]).
    pub transitions: usize,
    /// Per transition k → k+1, the angle between the gravity direction of pose k carried by
    /// the corrected gyros and pose k+1's own corrected direction \[rad\].
    pub carry_error_rad: [f64; MAX_POSES],
    /// RMS of [`Self::carry_error_rad`] \[deg\].
    pub carry_rms_deg: f64,
    /// Largest entry of [`Self::carry_error_rad`] \[deg\].
    pub carry_worst_deg: f64,
    /// RMS carry error on transitions held out of the fit \[deg\] (filled by
    /// [`super::calibrate_in`]: fitted on half the transitions, tested on the other half).
    pub held_out_rms_deg: Option<f64>,
    /// Largest held-out carry error \[deg\].
    pub held_out_worst_deg: Option<f64>,
}

/// The carry errors of `c` on the transitions of `intervals` into `out` (one per transition);
/// returns their number. With `site` and the pose `attitudes` (ENU → sensor) the Earth's turn
/// during the transition is taken out of the carried direction; otherwise it is not (0.004°
/// per second of transition, below a MEMS gyro's figures).
pub(crate) fn carry_errors(
    samples: &[ImuSample],
    intervals: &StaticIntervals,
    c: &ImuCorrection,
    site: Option<&Site>,
    attitudes: Option<&[Matrix3<f64>]>,
    out: &mut [f64; MAX_POSES],
) -> usize {
    let k = intervals.len();
    let w_n = site.map_or(Vector3::zeros(), |s| s.earth_rate(LocalFrame::Enu));
    let mut m = 0;
    for j in 0..k.saturating_sub(1) {
        let (a, b) = (intervals[j].end, intervals[j + 1].first);
        let tr = integrate(&samples[a..b], c, false);
        let f0 = c.accel.apply(&intervals[j].specific_force_m_s2);
        let f1 = c.accel.apply(&intervals[j + 1].specific_force_m_s2);
        // A vector fixed in inertial space: x_{k+1} = Aᵀ x_k. Gravity is fixed in ENU, which
        // turns with the Earth: with R_{k+1} = exp(−[ω_n×]T) R_k A,
        // f_{k+1} = Aᵀ C_k exp([ω_n×]T) C_kᵀ f_k.
        let mut carried = tr.a.transpose() * f0;
        if let (Some(_), Some(att)) = (site, attitudes) {
            let ck = att[j];
            let e = exp_so3(&(w_n * tr.t_s));
            let g_n = ck.transpose() * f0;
            carried = tr.a.transpose() * (ck * (e * g_n));
        }
        let cosang = carried.normalize().dot(&f1.normalize()).clamp(-1.0, 1.0);
        let sinang = carried.normalize().cross(&f1.normalize()).norm();
        out[m] = math::atan2(sinang, cosang);
        m += 1;
    }
    m
}

/// The quality figures of any correction `c` (this estimator's, Ferraris', a datasheet's) on
/// the static `intervals` of `samples`: per-pose |f| − g (g the site's, else `gravity_m_s2`),
/// and the carry of the gravity direction across every transition by the corrected gyros
/// (RMS and worst). `attitudes` (ENU → sensor per pose, e.g.
/// [`super::PoseCalibration::attitudes`]) with a `site` take the Earth's turn out of the carry.
/// The held-out figures are left `None` (only a fit can hold out).
///
/// Errors: [`PoseError::BadIntervals`] when an interval lies beyond the samples,
/// [`PoseError::InvalidConfig`] for a gravity that is not positive.
pub fn quality(
    samples: &[ImuSample],
    intervals: &StaticIntervals,
    c: &ImuCorrection,
    site: Option<&Site>,
    attitudes: Option<&[Matrix3<f64>]>,
    gravity_m_s2: f64,
) -> Result<Quality, PoseError> {
    if !(gravity_m_s2.is_finite() && gravity_m_s2 > 0.0) {
        return Err(PoseError::InvalidConfig {
            what: "gravity_m_s2",
            value: gravity_m_s2,
        });
    }
    for (i, iv) in intervals.iter().enumerate() {
        if iv.end > samples.len() || iv.first >= iv.end {
            return Err(PoseError::BadIntervals { interval: i });
        }
    }
    let attitudes = attitudes.filter(|a| a.len() >= intervals.len());
    let g = site.map_or(gravity_m_s2, |s| s.gravity_m_s2);
    let k = intervals.len();
    let mut norm = [0.0f64; MAX_POSES];
    for (e, iv) in norm.iter_mut().zip(intervals.iter()) {
        *e = c.accel.apply(&iv.specific_force_m_s2).norm() - g;
    }
    let mut carry = [0.0f64; MAX_POSES];
    let m = carry_errors(samples, intervals, c, site, attitudes, &mut carry);
    let rms = |x: &[f64]| {
        if x.is_empty() {
            0.0
        } else {
            math::sqrt(x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64)
        }
    };
    let worst = |x: &[f64]| x.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    Ok(Quality {
        poses: k,
        norm_error_m_s2: norm,
        norm_error_rms_m_s2: rms(&norm[..k]),
        norm_error_worst_m_s2: worst(&norm[..k]),
        transitions: m,
        carry_error_rad: carry,
        carry_rms_deg: rms(&carry[..m]) / DEG,
        carry_worst_deg: worst(&carry[..m]) / DEG,
        held_out_rms_deg: None,
        held_out_worst_deg: None,
    })
}
