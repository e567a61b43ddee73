//! The streaming simulator: an iterator of `(ImuSample, Truth)` over a scenario's schedule.

use nalgebra::{Matrix3, Vector3};
use sins_core::attitude::Attitude;
use sins_core::frame::LocalFrame;
use sins_core::sample::ImuSample;

use super::kinematics::{TurnSeg, GL3, GL5, MAX_PIECE_ANGLE_GL3_RAD, MAX_PIECE_ANGLE_RAD};
use super::rng::{noise_rng, trial_rng, RngStream};
use super::scenario::Scenario;
use super::timeline::{build_timeline, for_each_dwell, SegKind, Segment};
use super::truth::{DwellTruth, Truth};
use crate::error::{finite, RigError};
use crate::imu::{ImuErrors, TriadState};
use crate::noise::NoiseRng;
use crate::turntable::TurnErrorRealisation;

/// The truth state at an instant: segment index, `C`, rate and specific force in sensor axes,
/// commanded and realised table angles.
type TruthAt = (
    usize,
    Matrix3<f64>,
    Vector3<f64>,
    Vector3<f64>,
    Vector3<f64>,
    Vector3<f64>,
);

/// The streaming simulator: an iterator of `(ImuSample, Truth)`, deterministic for a given
/// scenario (seed and trial included).
///
/// ```
/// use sins_rig::prelude::*;
/// let sc = Scenario::paper(ImuErrors::paper([1; 9]), PaperSchedule { dwell_s: 2.0, ..Default::default() });
/// let sim = Simulator::new(&sc).unwrap();
/// let n = sim.len();
/// let static_samples = sim.filter(|(_, truth)| !truth.moving).count();
/// assert!(static_samples > 0 && static_samples < n);
/// ```
#[derive(Debug, Clone)]
pub struct Simulator {
    dt: f64,
    n_samples: u64,
    k: u64,
    q: Matrix3<f64>,
    w_n: Vector3<f64>,
    g_n: Vector3<f64>,
    segments: Vec<Segment>,
    seg: usize,
    duration_s: f64,
    imu: ImuErrors,
    gyro: TriadState,
    accel: TriadState,
    g_sens: Option<Matrix3<f64>>,
    rng: NoiseRng,
    turntable: TurnErrorRealisation,
}

impl Simulator {
    /// Validate the scenario, draw the trial's turntable errors and IMU constants, and set up.
    pub fn new(sc: &Scenario) -> Result<Simulator, RigError> {
        sc.validate()?;
        let site = sc.site.site()?;
        let w_n = site.earth_rate(LocalFrame::Onhe);
        let g_n = site.specific_force(LocalFrame::Onhe);
        let q = sc.turntable.q_sensor_from_platform;
        let tt = sc.turntable.errors.realise(
            &sc.schedule,
            &mut trial_rng(sc.seed, sc.trial, RngStream::Turntable),
        );
        let imu = sc
            .imu
            .realise(&mut trial_rng(sc.seed, sc.trial, RngStream::ImuConstants));
        let mut tl = build_timeline(sc, &q, &w_n, &g_n, &tt)?;
        let dt = 1.0 / sc.sample_rate_hz;
        let mut rng = noise_rng(sc.seed, sc.trial);
        let gyro = TriadState::new(&imu.gyro, dt, &mut rng);
        let accel = TriadState::new(&imu.accel, dt, &mut rng);
        let g = imu.gyro_g_sensitivity_rad_s_per_m_s2;
        let g_sens = (g != Matrix3::zeros()).then_some(g);
        for s in &mut tl.segments {
            if let SegKind::Dwell {
                w_s,
                f_s,
                gyro_dt,
                accel_dt,
                ..
            } = &mut s.kind
            {
                let (w_dt, f_dt) = (*w_s * dt, *f_s * dt);
                *gyro_dt =
                    gyro.constant_part(&w_dt, &g_sens.map_or(Vector3::zeros(), |g| g * f_dt), dt);
                *accel_dt = accel.constant_part(&f_dt, &Vector3::zeros(), dt);
            }
        }
        finite(tl.duration_s, || "schedule duration".into())?;
        let n_samples = (tl.duration_s * sc.sample_rate_hz - 1e-6).ceil().max(0.0) as u64;
        Ok(Simulator {
            dt,
            n_samples,
            k: 0,
            q,
            w_n,
            g_n,
            segments: tl.segments,
            seg: 0,
            duration_s: tl.duration_s,
            g_sens,
            imu,
            gyro,
            accel,
            rng,
            turntable: tt,
        })
    }

    /// Every dwell of the scenario's schedule with its true attitude, without generating
    /// samples (the same realisation of the turntable errors as [`Simulator::new`]; see
    /// [`for_each_dwell`] for the same without the `Vec`).
    pub fn dwells(sc: &Scenario) -> Result<Vec<DwellTruth>, RigError> {
        let mut out = Vec::with_capacity(sc.schedule.steps.len());
        for_each_dwell(sc, |d| {
            out.push(*d);
            Ok::<(), RigError>(())
        })?;
        Ok(out)
    }

    /// The sample interval \[s\].
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    /// The schedule's duration \[s\]; the last sample may end up to one `dt` after it.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The total number of samples.
    pub fn n_samples(&self) -> u64 {
        self.n_samples
    }

    /// This trial's realised IMU errors (turn-on constants drawn): the true error parameters.
    pub fn imu(&self) -> &ImuErrors {
        &self.imu
    }

    /// This trial's realised turntable errors.
    pub fn turntable_errors(&self) -> &TurnErrorRealisation {
        &self.turntable
    }

    /// The accumulated quantization remainders (gyro \[rad\], accel \[m/s\]) not yet output.
    pub fn quantization_remainder(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro.remainder, self.accel.remainder)
    }

    /// Integrate the true rate and specific force over `[a, b]` within turn segment `seg`.
    fn integrate_turn(
        &self,
        seg: &Segment,
        ts: &TurnSeg,
        a: f64,
        b: f64,
    ) -> (Vector3<f64>, Vector3<f64>) {
        // Sums in platform axes; the constant mount Q is applied once at the end.
        let (mut dth, mut dv) = (Vector3::zeros(), Vector3::zeros());
        let (la, lb) = (a - seg.t0, b - seg.t0);
        let [k1, k2] = ts.profile.breakpoints();
        let mut cuts = [la, k1.clamp(la, lb), k2.clamp(la, lb), lb];
        cuts.sort_by(f64::total_cmp);
        let max_rate = ts.profile.peak_rate_rad_s * ts.scale.abs();
        for w in cuts.windows(2) {
            let (x0, x1) = (w[0], w[1]);
            if x1 <= x0 {
                continue;
            }
            let m = ((x1 - x0) * max_rate / MAX_PIECE_ANGLE_RAD).ceil().max(1.0) as usize;
            let h = (x1 - x0) / m as f64;
            let rule: &[(f64, f64)] = if h * max_rate <= MAX_PIECE_ANGLE_GL3_RAD {
                &GL3
            } else {
                &GL5
            };
            for j in 0..m {
                let mid = x0 + (j as f64 + 0.5) * h;
                for &(x, wgt) in rule {
                    let (wi, fi) = ts.integrand(mid + 0.5 * h * x);
                    let wq = 0.5 * h * wgt;
                    dth += wi * wq;
                    dv += fi * wq;
                }
            }
        }
        (self.q * dth, self.q * dv)
    }

    /// The true increments over `[a, b]` that straddle segments or lie in a turn, and whether
    /// anything moved (the caller has handled a sample inside one dwell).
    fn true_increments(&self, a: f64, b: f64) -> (Vector3<f64>, Vector3<f64>, bool) {
        let (mut dth, mut dv, mut moving) = (Vector3::zeros(), Vector3::zeros(), false);
        let mut j = self.seg;
        while j < self.segments.len() && self.segments[j].t0 < b {
            let s = &self.segments[j];
            let (x0, x1) = (a.max(s.t0), b.min(s.t1));
            if x1 > x0 {
                match &s.kind {
                    SegKind::Dwell { w_s, f_s, .. } => {
                        dth += w_s * (x1 - x0);
                        dv += f_s * (x1 - x0);
                    }
                    SegKind::Turn(ts) => {
                        let (d1, d2) = self.integrate_turn(s, ts, x0, x1);
                        dth += d1;
                        dv += d2;
                        moving = true;
                    }
                }
            }
            j += 1;
        }
        (dth, dv, moving)
    }

    /// The truth state at time `b`, which lies in `[segments[seg].t0, …)`.
    fn truth_at(&self, b: f64) -> TruthAt {
        let mut j = self.seg;
        while self.segments[j].t1 < b && j + 1 < self.segments.len() {
            j += 1;
        }
        let s = &self.segments[j];
        match &s.kind {
            SegKind::Dwell { c, w_s, f_s, .. } => (j, *c, *w_s, *f_s, s.angles_cmd0, s.angles_act0),
            SegKind::Turn(ts) => {
                let lt = b - s.t0;
                let (p, wp, th) = ts.state(lt);
                let c = self.q * p;
                let mut cmd = s.angles_cmd0;
                let mut act = s.angles_act0;
                cmd[ts.axis] += ts.sign * ts.profile.at(lt).0;
                act[ts.axis] += th;
                (j, c, self.q * wp + c * self.w_n, c * self.g_n, cmd, act)
            }
        }
    }

    /// The next sample without its truth (a little faster when the truth is not wanted).
    #[inline]
    pub fn next_sample(&mut self) -> Option<ImuSample> {
        self.next_inner().map(|(s, _)| s)
    }

    #[inline(always)]
    fn next_inner(&mut self) -> Option<(ImuSample, bool)> {
        if self.k >= self.n_samples {
            return None;
        }
        let a = self.k as f64 * self.dt;
        self.k += 1;
        let b = self.k as f64 * self.dt;
        while self.segments[self.seg].t1 <= a && self.seg + 1 < self.segments.len() {
            self.seg += 1;
        }
        let s = &self.segments[self.seg];
        let (y_gyro, y_accel, moving) = match &s.kind {
            // Inside one dwell the constant parts are the dwell's.
            SegKind::Dwell {
                gyro_dt, accel_dt, ..
            } if b <= s.t1 => (*gyro_dt, *accel_dt, false),
            _ => {
                let (dth, dv, moving) = self.true_increments(a, b);
                let extra = match &self.g_sens {
                    Some(g) => g * dv,
                    None => Vector3::zeros(),
                };
                (
                    self.gyro.constant_part(&dth, &extra, self.dt),
                    self.accel.constant_part(&dv, &Vector3::zeros(), self.dt),
                    moving,
                )
            }
        };
        // A local copy of the generator stays in registers for the sample's 18 draws.
        let mut rng = self.rng.clone();
        let dtheta = self.gyro.finish(&y_gyro, self.dt, &mut rng);
        let dvm = self.accel.finish(&y_accel, self.dt, &mut rng);
        self.rng = rng;
        Some((
            ImuSample {
                t_s: b,
                dt_s: self.dt,
                dtheta_rad: dtheta,
                dv_m_s: dvm,
            },
            moving,
        ))
    }
}

impl Iterator for Simulator {
    type Item = (ImuSample, Truth);

    #[inline]
    fn next(&mut self) -> Option<Self::Item> {
        // The bias in force during the sample is the one before the states advance.
        let gb = self.gyro.current_bias();
        let ab = self.accel.current_bias();
        let (sample, moving) = self.next_inner()?;
        let b = sample.t_s;
        let s = &self.segments[self.seg];
        let fast = matches!(s.kind, SegKind::Dwell { .. }) && b <= s.t1;
        let (j, c, w, f, cmd, act) = if fast {
            match &s.kind {
                SegKind::Dwell { c, w_s, f_s, .. } => {
                    (self.seg, *c, *w_s, *f_s, s.angles_cmd0, s.angles_act0)
                }
                SegKind::Turn(_) => unreachable!(),
            }
        } else {
            self.truth_at(b)
        };
        let seg = &self.segments[j];
        Some((
            sample,
            Truth {
                t_s: b,
                attitude: Attitude::from_dcm_unchecked(LocalFrame::Onhe, c),
                rate_s: w,
                specific_force_s: f,
                step_index: seg.step_index,
                series: seg.series,
                moving,
                gyro_bias_rad_s: gb,
                accel_bias_m_s2: ab,
                table_angle_commanded_rad: cmd,
                table_angle_actual_rad: act,
            },
        ))
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = (self.n_samples - self.k) as usize;
        (n, Some(n))
    }
}

impl ExactSizeIterator for Simulator {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::PaperSchedule;
    use crate::turntable::TurntableErrors;

    /// The analytic rate of a wobbling turn agrees with a finite difference of its attitude.
    #[test]
    fn turn_rate_matches_attitude_derivative() {
        let mut sc = Scenario::paper(ImuErrors::none(), PaperSchedule::default());
        sc.turntable.errors = TurntableErrors {
            wobble_amplitude_rad: 1e-3,
            axis_misalignment_rad: [[1e-3, -2e-3], [0.0, 0.0], [3e-3, 1e-3]],
            ..Default::default()
        };
        let sim = Simulator::new(&sc).unwrap();
        let seg = sim
            .segments
            .iter()
            .find(|s| matches!(s.kind, SegKind::Turn(_)))
            .unwrap();
        let SegKind::Turn(ts) = &seg.kind else {
            unreachable!()
        };
        for t in [0.3, 1.2, 2.0, 2.9] {
            let h = 1e-5;
            let (p1, _, _) = ts.state_exact(t - h);
            let (p2, _, _) = ts.state_exact(t + h);
            let (p, w, _) = ts.state_exact(t);
            // Ṗ = −[ω×] P
            let om = -(p2 - p1) / (2.0 * h) * p.transpose();
            let w_fd = Vector3::new(om[(2, 1)], om[(0, 2)], om[(1, 0)]);
            assert!(
                (w_fd - w).norm() < 1e-9 * w.norm().max(1e-3),
                "{t}: {w_fd} vs {w}"
            );
        }
    }

    /// The fast evaluation of a turn (one `sin_cos`, per-turn constants) equals the definition
    /// to rounding, with and without wobble.
    #[test]
    fn fast_turn_state_equals_exact() {
        for wobble in [0.0, 1e-3, 0.05] {
            let mut sc = Scenario::paper(ImuErrors::none(), PaperSchedule::default());
            sc.turntable.errors = TurntableErrors {
                wobble_amplitude_rad: wobble,
                axis_misalignment_rad: [[1e-3, -2e-3], [0.0, 0.0], [3e-3, 1e-3]],
                per_turn_sigma_rad: 1e-4,
                ..Default::default()
            };
            let sim = Simulator::new(&sc).unwrap();
            for seg in &sim.segments {
                let SegKind::Turn(ts) = &seg.kind else {
                    continue;
                };
                for k in 0..=20 {
                    let t = ts.profile.duration_s() * k as f64 / 20.0;
                    let (p, w, th) = ts.state_exact(t);
                    let (pf, wf, thf) = ts.state(t);
                    assert_eq!(th, thf);
                    assert!((p - pf).abs().max() < 1e-15, "{wobble} {t}: {}", p - pf);
                    assert!((w - wf).norm() < 1e-15 * w.norm().max(1e-3), "{w} {wf}");
                    let (wi, fi) = ts.integrand(t);
                    assert!((wi - (w + p * sim.w_n)).norm() < 1e-15 * wi.norm(), "{wi}");
                    assert!((fi - p * sim.g_n).norm() < 1e-15 * fi.norm(), "{fi}");
                }
            }
        }
    }

    /// The allocation-free dwell walk gives the simulator's dwell attitudes bit for bit (the
    /// readings level and the sample path start from the same truth).
    #[test]
    fn for_each_dwell_equals_the_timeline() {
        let mut sc = Scenario::paper(
            ImuErrors::none(),
            PaperSchedule {
                series3: true,
                ..Default::default()
            },
        );
        sc.turntable.errors = TurntableErrors {
            per_turn_sigma_rad: 1e-4,
            encoder_sigma_rad: 2e-5,
            scale_error: 1e-4,
            fixed_turn_errors_rad: vec![1e-4; 5],
            axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
            wobble_amplitude_rad: 1e-5,
        };
        sc.seed = 3;
        let sim = Simulator::new(&sc).unwrap();
        let timeline: Vec<(usize, Matrix3<f64>, f64)> = sim
            .segments
            .iter()
            .filter_map(|s| match &s.kind {
                SegKind::Dwell { c, .. } if s.t1.is_finite() => Some((s.step_index, *c, s.t0)),
                _ => None,
            })
            .collect();
        let dwells = Simulator::dwells(&sc).unwrap();
        assert_eq!(dwells.len(), timeline.len());
        for (d, (i, c, t0)) in dwells.iter().zip(&timeline) {
            assert_eq!((d.step_index, d.start_s), (*i, *t0));
            assert_eq!(d.attitude.dcm(), *c);
        }
    }
}
