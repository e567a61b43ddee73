//! The schedule laid out in time: one segment per dwell and turn with the attitudes the
//! realised turntable errors give ([`build_timeline`]), and the same walk without storing it
//! ([`for_each_dwell`]).

use nalgebra::{Matrix3, Vector3};
use sins_core::attitude::Attitude;
use sins_core::frame::{LocalFrame, Site};

use super::kinematics::{turn_attitude, wobble_of, TurnFast, TurnSeg};
use super::rng::{trial_rng, RngStream};
use super::scenario::Scenario;
use super::truth::DwellTruth;
use crate::error::RigError;
use crate::schedule::{SeriesTag, Step};
use crate::turntable::TurnErrorRealisation;

#[derive(Debug, Clone)]
pub(super) enum SegKind {
    Dwell {
        c: Matrix3<f64>,
        w_s: Vector3<f64>,
        f_s: Vector3<f64>,
        /// The constant parts of the gyro and accelerometer outputs of one sample
        /// ([`TriadState::constant_part`] of `C ω_n dt`, `C g_n dt`): the same for every
        /// sample of the dwell.
        gyro_dt: Vector3<f64>,
        accel_dt: Vector3<f64>,
    },
    Turn(Box<TurnSeg>),
}

#[derive(Debug, Clone)]
pub(super) struct Segment {
    pub(super) t0: f64,
    pub(super) t1: f64,
    pub(super) step_index: usize,
    pub(super) series: SeriesTag,
    pub(super) angles_cmd0: Vector3<f64>,
    pub(super) angles_act0: Vector3<f64>,
    pub(super) kind: SegKind,
}

pub(super) struct Timeline {
    pub(super) segments: Vec<Segment>,
    pub(super) duration_s: f64,
}

pub(super) fn build_timeline(
    sc: &Scenario,
    q: &Matrix3<f64>,
    w_n: &Vector3<f64>,
    g_n: &Vector3<f64>,
    tt: &TurnErrorRealisation,
) -> Result<Timeline, RigError> {
    let mut p = sc.turntable.initial_platform(&sc.initial_platform)?;
    let mut t = 0.0f64;
    let mut cmd = Vector3::zeros();
    let mut act = Vector3::zeros();
    let mut segments = Vec::with_capacity(sc.schedule.steps.len() + 1);
    let mut k_turn = 0usize;
    let dwell_kind = |p: &Matrix3<f64>| {
        let c = q * p;
        SegKind::Dwell {
            c,
            w_s: c * w_n,
            f_s: c * g_n,
            gyro_dt: Vector3::zeros(),
            accel_dt: Vector3::zeros(),
        }
    };
    for (i, step) in sc.schedule.steps.iter().enumerate() {
        match *step {
            Step::Dwell { duration_s, series } => {
                if duration_s > 0.0 {
                    segments.push(Segment {
                        t0: t,
                        t1: t + duration_s,
                        step_index: i,
                        series,
                        angles_cmd0: cmd,
                        angles_act0: act,
                        kind: dwell_kind(&p),
                    });
                }
                t += duration_s;
            }
            Step::Turn {
                axis,
                angle_rad,
                series,
            } => {
                let err = tt.angle_error_rad[k_turn];
                k_turn += 1;
                if angle_rad == 0.0 {
                    continue;
                }
                let a = axis.index();
                let u = tt.axes_platform[a];
                let profile = sc.turntable.profile(angle_rad);
                let wobble = wobble_of(&u, a, tt.wobble_amplitude_rad, act[a]);
                let fast = TurnFast::new(&u, &p, wobble.as_ref(), w_n, g_n);
                let seg = TurnSeg {
                    axis: a,
                    u,
                    p0: p,
                    profile,
                    scale: (angle_rad + err) / profile.angle_rad,
                    sign: angle_rad.signum(),
                    wobble,
                    fast,
                };
                let dur = profile.duration_s();
                let (p_end, _, _) = seg.state_exact(dur);
                segments.push(Segment {
                    t0: t,
                    t1: t + dur,
                    step_index: i,
                    series,
                    angles_cmd0: cmd,
                    angles_act0: act,
                    kind: SegKind::Turn(Box::new(seg)),
                });
                p = p_end;
                cmd[a] += angle_rad;
                act[a] += angle_rad + err;
                t += dur;
            }
        }
    }
    // After the schedule the table stays where it is.
    let last = sc.schedule.steps.len().saturating_sub(1);
    segments.push(Segment {
        t0: t,
        t1: f64::INFINITY,
        step_index: last,
        series: sc
            .schedule
            .steps
            .last()
            .map_or(SeriesTag::NONE, |s| s.series()),
        angles_cmd0: cmd,
        angles_act0: act,
        kind: dwell_kind(&p),
    });
    Ok(Timeline {
        segments,
        duration_s: t,
    })
}

/// Calls `f` with the truth of every dwell of the scenario's trial, in schedule order, without
/// generating samples or allocating: the schedule is walked with the trial's turntable errors
/// drawn as the turns come (the draws and the attitudes of [`Simulator::new`](super::Simulator::new), bit for bit).
/// This is the set-up of a readings-level Monte Carlo trial, so it builds no timeline. Stops at
/// the first error of `f`.
///
/// Errors: the scenario's, and [`RigError::Invalid`] for a moving base (its dwells have no
/// single attitude, and the readings-level model assumes a fixed base: simulate samples).
pub fn for_each_dwell<E: From<RigError>>(
    sc: &Scenario,
    f: impl FnMut(&DwellTruth) -> Result<(), E>,
) -> Result<(), E> {
    let start = DwellStart::of(sc)?;
    walk_dwells(sc, sc.trial, &start, f)
}

/// What [`for_each_dwell`] checks and computes before its walk, the same for every trial of a
/// scenario: the site and the realised initial platform attitude.
#[derive(Debug, Clone, Copy)]
pub(super) struct DwellStart {
    site: Site,
    p0: Matrix3<f64>,
}

impl DwellStart {
    /// Checks the scenario ([`Scenario::validate`] and a fixed base).
    pub(super) fn of(sc: &Scenario) -> Result<Self, RigError> {
        let (site, p0) = sc.checked()?;
        if sc.has_moving_base() {
            return Err(RigError::Invalid {
                what: "base".into(),
                reason: "the dwell truth and the readings-level model need a fixed base; \
                         simulate the samples (Simulator) for a moving one"
                    .into(),
            });
        }
        Ok(DwellStart { site, p0 })
    }
}

/// Whether the dwells' attitudes differ from trial to trial: the table draws random turn
/// errors ([`crate::turntable::TurntableErrors::turn_errors`] draws only then; every other
/// table error is fixed). Without them [`for_each_dwell`] gives every trial of a scenario the
/// same dwells, bit for bit.
pub(super) fn table_draws(sc: &Scenario) -> bool {
    let e = &sc.turntable.errors;
    e.per_turn_sigma_rad != 0.0 || e.encoder_sigma_rad != 0.0
}

/// [`for_each_dwell`] for trial `trial` of `sc` after its checks (`start`, from the same
/// scenario).
pub(super) fn walk_dwells<E: From<RigError>>(
    sc: &Scenario,
    trial: u64,
    start: &DwellStart,
    mut f: impl FnMut(&DwellTruth) -> Result<(), E>,
) -> Result<(), E> {
    let (site, mut p) = (start.site, start.p0);
    let w_n = site.earth_rate(LocalFrame::Onhe);
    let g_n = site.specific_force(LocalFrame::Onhe);
    let q = sc.turntable.q_sensor_from_platform;
    let errors = &sc.turntable.errors;
    let axes = errors.axes_platform();
    let mut rng = trial_rng(sc.seed, trial, RngStream::Turntable);
    let mut turn_errors = errors.turn_errors(&sc.schedule.steps, &mut rng);
    let mut t = 0.0f64;
    let mut act = Vector3::<f64>::zeros();
    for (i, step) in sc.schedule.steps.iter().enumerate() {
        match *step {
            Step::Dwell { duration_s, series } => {
                let c = q * p;
                f(&DwellTruth {
                    step_index: i,
                    series,
                    start_s: t,
                    end_s: t + duration_s,
                    attitude: Attitude::from_dcm_unchecked(LocalFrame::Onhe, c),
                    rate_s: c * w_n,
                    specific_force_s: c * g_n,
                })?;
                t += duration_s;
            }
            Step::Turn {
                axis, angle_rad, ..
            } => {
                let err = turn_errors.next().unwrap_or(0.0);
                if angle_rad == 0.0 {
                    continue;
                }
                let a = axis.index();
                let profile = sc.turntable.profile(angle_rad);
                let wobble = wobble_of(&axes[a], a, errors.wobble_amplitude_rad, act[a]);
                // As TurnSeg::state_exact at the turn's end.
                let dur = profile.duration_s();
                let th = (angle_rad + err) / profile.angle_rad * profile.at(dur).0;
                p = turn_attitude(&axes[a], &p, wobble.as_ref(), th);
                act[a] += angle_rad + err;
                t += dur;
            }
        }
    }
    Ok(())
}
