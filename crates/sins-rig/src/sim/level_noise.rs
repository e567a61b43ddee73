//! Readings-level Monte Carlo trials **with noise**: the mean readings of every dwell and the
//! gyro-measured turns between them, with the errors the sample path would put into them,
//! drawn from their exact distributions instead of from 100 samples a second.
//!
//! Per triad axis, over the time line of the schedule (dwells and turns):
//! - white noise: the mean of a dwell of length T has σ = N/√T; a turn of length T adds
//!   N√T to the measured rotation (isotropic: the rotating axes do not change its law);
//! - Gauss–Markov bias instability: the exact joint law of the interval mean and the end value
//!   given the start value (stationary start, as the simulator's);
//! - random walk: likewise (from 0 at t = 0, as the simulator's);
//! - quantization with the remainder carried: the output over an interval is the true one plus
//!   `r_start − r_end`, the remainders at its ends; one uniform remainder per dwell boundary,
//!   shared by the dwell mean and the measured turn that meet there (the correlation the
//!   sample path has);
//! - a measured turn's systematic errors: bias × M, scale factor and misalignment × W, and
//!   g-sensitivity × V (the sensitivities of [`sins_core::filters::MeasuredTurn`], integrated
//!   along the turn's profile).
//!
//! The constant errors (turn-on biases, scale factors, misalignments) and the turntable's
//! errors are those of the trial ([`ImuErrors::realise`], [`crate::sim::for_each_dwell`]).
//!
//! # Examples
//!
//! With white gyro noise only, every reading's standard error is the noise density over the
//! square root of its dwell, and the readings scatter about the truth by that much:
//!
//! ```
//! use sins_rig::prelude::*;
//! use sins_rig::sim::level_noise::for_each_noisy_reading;
//! use sins_rig::sim::LevelError;
//! use sins_rig::units::DEG_PER_SQRT_HOUR;
//!
//! let imu = ImuErrors::none().gyro_arw_deg_sqrt_h(0.002);
//! let sc = Scenario::paper(imu, PaperSchedule { dwell_s: 10.0, ..Default::default() });
//! let dwells = Simulator::dwells(&sc)?;
//! let sigma = 0.002 * DEG_PER_SQRT_HOUR / 10f64.sqrt(); // [rad/s]
//! let mut k = 0;
//! let truth = for_each_noisy_reading(&sc, |r| {
//!     assert!((r.reading.rate_std_err_rad_s.x - sigma).abs() < 1e-12 * sigma);
//!     let err = r.reading.rate_rad_s - dwells[k].rate_s;
//!     assert!(err.amax() < 6.0 * sigma);
//!     k += 1;
//!     Ok(())
//! })?;
//! assert_eq!(k, 10);
//! assert_eq!(truth.gyro_bias_mean_rad_s, nalgebra::Vector3::zeros());
//! # Ok::<(), LevelError>(())
//! ```

use nalgebra::{Matrix3, Vector3};
use sins_core::attitude::exp_so3;
use sins_core::filters::{MeasuredTurn, PositionReading};
use sins_core::frame::LocalFrame;
use sins_core::procedure::{synthetic_turn, synthetic_turn_along, PositionTag};

use super::level::{LevelError, LevelReading};
use super::rng::{trial_rng, RngStream};
use super::scenario::Scenario;
use super::timeline::{for_each_dwell, table_draws, walk_dwells, DwellStart};
use super::truth::DwellTruth;
use crate::imu::{ImuErrors, MeanModel, Triad};
use crate::noise::NoiseRng;
use crate::schedule::{PositionCounter, Step};
use crate::turntable::TurnProfile;

/// The truth of one noisy readings-level trial.
#[derive(Debug, Clone)]
pub struct LevelTruth {
    /// The trial's realised IMU model (its constant errors are the truth of the calibration).
    pub imu: ImuErrors,
    /// The true attitude (ONHE → sensor) at the last position fed.
    pub last_attitude: Matrix3<f64>,
    /// The mean over the procedure's positions (time-weighted) of the total gyro bias
    /// (constant + Gauss–Markov + random walk) \[rad/s\].
    pub gyro_bias_mean_rad_s: Vector3<f64>,
    /// The same for the accelerometers \[m/s²\].
    pub accel_bias_mean_m_s2: Vector3<f64>,
}

/// The slowly varying and quantization state of one triad.
struct TriadNoiseState {
    white: f64,
    gm_sigma: f64,
    gm_tau: f64,
    gm: Vector3<f64>,
    rw_q: f64,
    rw: Vector3<f64>,
    lsb: f64,
    remainder: Vector3<f64>,
}

/// The exact laws of one triad's slow terms over an interval of `t` seconds, from the triad's
/// noise parameters and `t` alone: a [`LevelPlan`] computes them once for every trial (the
/// exponential, the square roots and the divisions of [`TriadNoiseState::advance`]).
#[derive(Debug, Clone, Copy)]
struct IntervalLaw {
    /// The bits of the Gauss–Markov σ and τ, the random walk's q and `t` it was computed for.
    key: [u64; 4],
    gm: Option<GmLaw>,
    rw: Option<RwLaw>,
}

/// The Gauss–Markov term over an interval: `e1 = e^{−t/τ}`, the end value's σ `sx` given the
/// start, and the mean's coefficients on the end value's draw (`a`) and its own (`b`).
#[derive(Debug, Clone, Copy)]
struct GmLaw {
    e1: f64,
    one_minus_e1: f64,
    sx: f64,
    a: f64,
    b: f64,
}

/// The random walk over an interval: `q √t` and `q √(t/12)`.
#[derive(Debug, Clone, Copy)]
struct RwLaw {
    q_sqrt_t: f64,
    q_sqrt_t_12: f64,
}

impl IntervalLaw {
    /// The laws of a triad with Gauss–Markov σ `s` and τ `tau` and random walk `q` over `t`
    /// seconds (a term that is off has none).
    fn new(s: f64, tau: f64, q: f64, t: f64) -> Self {
        let gm = (s > 0.0).then(|| {
            let e1 = (-t / tau).exp();
            let var_x = s * s * (1.0 - e1 * e1);
            let var_m = s * s * tau * tau / (t * t) * (2.0 * t / tau - 3.0 + 4.0 * e1 - e1 * e1);
            let cov = s * s * tau * (1.0 - e1) * (1.0 - e1) / t;
            let sx = var_x.max(0.0).sqrt();
            let (a, b) = if sx > 0.0 {
                (cov / sx, (var_m - cov * cov / var_x).max(0.0).sqrt())
            } else {
                (0.0, var_m.max(0.0).sqrt())
            };
            GmLaw {
                e1,
                one_minus_e1: 1.0 - e1,
                sx,
                a,
                b,
            }
        });
        let rw = (q > 0.0).then(|| RwLaw {
            q_sqrt_t: q * t.sqrt(),
            q_sqrt_t_12: q * (t / 12.0).sqrt(),
        });
        IntervalLaw {
            key: Self::key(s, tau, q, t),
            gm,
            rw,
        }
    }

    fn key(s: f64, tau: f64, q: f64, t: f64) -> [u64; 4] {
        [s.to_bits(), tau.to_bits(), q.to_bits(), t.to_bits()]
    }
}

impl TriadNoiseState {
    fn new(t: &Triad, rng: &mut NoiseRng) -> Self {
        let gm = if t.gauss_markov.is_on() {
            rng.normal3() * t.gauss_markov.sigma
        } else {
            Vector3::zeros()
        };
        TriadNoiseState {
            white: t.noise_density,
            gm_sigma: t.gauss_markov.sigma,
            gm_tau: t.gauss_markov.tau_s,
            gm,
            rw_q: t.random_walk,
            rw: Vector3::zeros(),
            lsb: t.quantization,
            remainder: Vector3::zeros(),
        }
    }

    /// The laws of this triad's slow terms over `t` seconds.
    fn law(&self, t: f64) -> IntervalLaw {
        IntervalLaw::new(self.gm_sigma, self.gm_tau, self.rw_q, t)
    }

    /// Advances the slow terms over `t` seconds; returns their mean over the interval. `law`
    /// is the interval's [`IntervalLaw`] if known (it is used only if it was computed for this
    /// triad's parameters and `t`, else computed here).
    fn advance(&mut self, t: f64, law: Option<&IntervalLaw>, rng: &mut NoiseRng) -> Vector3<f64> {
        let mut mean = Vector3::zeros();
        if t <= 0.0 {
            return self.gm + self.rw;
        }
        let key = IntervalLaw::key(self.gm_sigma, self.gm_tau, self.rw_q, t);
        let fresh;
        let law = match law {
            Some(l) if l.key == key => l,
            _ => {
                fresh = self.law(t);
                &fresh
            }
        };
        if let Some(g) = &law.gm {
            let tau = self.gm_tau;
            for i in 0..3 {
                let x0 = self.gm[i];
                let (z1, z2) = (rng.standard_normal(), rng.standard_normal());
                mean[i] += x0 * tau * g.one_minus_e1 / t + g.a * z1 + g.b * z2;
                self.gm[i] = x0 * g.e1 + g.sx * z1;
            }
        }
        if let Some(r) = &law.rw {
            for i in 0..3 {
                let (z1, z2) = (rng.standard_normal(), rng.standard_normal());
                let dw = r.q_sqrt_t * z1;
                mean[i] += self.rw[i] + dw / 2.0 + r.q_sqrt_t_12 * z2;
                self.rw[i] += dw;
            }
        }
        mean
    }

    /// A fresh remainder at an interval boundary; returns `r_old − r_new` (the error of the
    /// output summed up to the boundary since the previous one).
    fn boundary(&mut self, rng: &mut NoiseRng) -> Vector3<f64> {
        if self.lsb <= 0.0 {
            return Vector3::zeros();
        }
        let r = Vector3::new(
            rng.uniform01() - 0.5,
            rng.uniform01() - 0.5,
            rng.uniform01() - 0.5,
        ) * self.lsb;
        let d = self.remainder - r;
        self.remainder = r;
        d
    }
}

/// How the table turns between two positions, as the synthetic turn integrates it: along the
/// profile of the one turn step in between, if there is exactly one, else at a constant rate
/// over the interval.
#[derive(Debug, Clone, Copy)]
enum TurnShape {
    Profile(TurnProfile),
    ConstantRate,
}

impl TurnShape {
    /// The shape of the turn from the dwell of step `step_prev` to that of step `step_index`.
    fn between(sc: &Scenario, step_prev: usize, step_index: usize) -> Self {
        let mut turns = sc.schedule.steps[step_prev + 1..step_index]
            .iter()
            .filter_map(|s| match *s {
                Step::Turn { angle_rad, .. } if angle_rad != 0.0 => Some(angle_rad),
                _ => None,
            });
        match (turns.next(), turns.next()) {
            (Some(angle_rad), None) => TurnShape::Profile(sc.turntable.profile(angle_rad)),
            _ => TurnShape::ConstantRate,
        }
    }
}

/// The turn a perfect gyro triad would measure from the position of attitude `c_prev` to that
/// of `c`, `t` seconds later (rotation, sensitivities: [`synthetic_turn_along`]); `w_n` and `f_n`
/// are the site's Earth rate and specific force (ONHE).
fn turn_truth(
    c_prev: &Matrix3<f64>,
    c: &Matrix3<f64>,
    t: f64,
    w_n: &Vector3<f64>,
    f_n: &Vector3<f64>,
    shape: &TurnShape,
) -> MeasuredTurn {
    // C_i = G C_{i−1} exp([ω_n×] T).
    let g_true = c * exp_so3(&(-w_n * t)) * c_prev.transpose();
    let f0 = c_prev * f_n;
    match *shape {
        TurnShape::Profile(prof) => {
            let dur = prof.duration_s();
            let total = prof.at(dur).0;
            // The profile's phases: accelerate, cruise, brake, rest.
            let (ta, tc) = (prof.t_accel_s, prof.t_cruise_s);
            let knots = [ta / t, (ta + tc) / t, dur / t];
            synthetic_turn_along(
                &g_true,
                t,
                &f0,
                |tau| {
                    let tt = tau * t;
                    if tt >= dur || total == 0.0 {
                        1.0
                    } else {
                        prof.at(tt).0 / total
                    }
                },
                &knots,
            )
        }
        TurnShape::ConstantRate => synthetic_turn(&g_true, t, &f0),
    }
}

/// The four laws of a position's slow terms: gyros and accelerometers over the gap since the
/// previous position and over the dwell.
#[derive(Debug, Clone, Copy)]
struct PositionLaws {
    gyro_gap: IntervalLaw,
    accel_gap: IntervalLaw,
    gyro_dwell: IntervalLaw,
    accel_dwell: IntervalLaw,
}

/// One trial's state as its positions come: the realised IMU, the noise generator and the
/// triads' slow terms, and the sums of the truth.
struct TrialDraws {
    imu: ImuErrors,
    mean: MeanModel,
    k_gyro_err: Matrix3<f64>,
    rng: NoiseRng,
    gyro: TriadNoiseState,
    accel: TriadNoiseState,
    t_now: f64,
    last: Matrix3<f64>,
    sum_bg: Vector3<f64>,
    sum_ba: Vector3<f64>,
    sum_t: f64,
}

impl TrialDraws {
    /// Trial `trial` of `sc` before its first position: the turn-on errors drawn, the slow
    /// terms at their (stationary) start.
    fn new(sc: &Scenario, trial: u64) -> Self {
        let imu = sc
            .imu
            .realise(&mut trial_rng(sc.seed, trial, RngStream::ImuConstants));
        let mean: MeanModel = imu.mean_model();
        let mut rng = NoiseRng::from_rng(&mut trial_rng(sc.seed, trial, RngStream::Noise));
        let gyro = TriadNoiseState::new(&imu.gyro.core(), &mut rng);
        let accel = TriadNoiseState::new(&imu.accel.core(), &mut rng);
        let k_gyro_err = mean.k_gyro - Matrix3::identity();
        TrialDraws {
            imu,
            mean,
            k_gyro_err,
            rng,
            gyro,
            accel,
            t_now: 0.0,
            last: Matrix3::identity(),
            sum_bg: Vector3::zeros(),
            sum_ba: Vector3::zeros(),
            sum_t: 0.0,
        }
    }

    /// The position `tag` at the dwell `d`: the slow terms over the gap since the previous
    /// position and the measured turn over it (`turn`, the perfect triad's, `None` at the first
    /// position), then the dwell's mean readings; calls `f` with them. `laws` are the
    /// position's, if known.
    fn position(
        &mut self,
        tag: PositionTag,
        d: &DwellTruth,
        turn: Option<&MeasuredTurn>,
        laws: Option<&PositionLaws>,
        f: &mut impl FnMut(&LevelReading) -> Result<(), LevelError>,
    ) -> Result<(), LevelError> {
        let rng = &mut self.rng;
        let (gyro, accel) = (&mut self.gyro, &mut self.accel);
        let c = d.attitude.dcm();
        // The interval since the previous position: its slow terms, its measured turn.
        let gap = d.start_s - self.t_now;
        let bg_gap = self.imu.gyro.bias_rad_s + gyro.advance(gap, laws.map(|l| &l.gyro_gap), rng);
        accel.advance(gap, laws.map(|l| &l.accel_gap), rng);
        let turn = match turn {
            Some(sens) => {
                let t = sens.duration_s;
                // The measured rotation's error: e with G_true = G_meas exp([e×]).
                let e = sens.error_rotation(&bg_gap, &self.k_gyro_err, &self.mean.g_sensitivity)
                    + rng.normal3() * (gyro.white * t.max(0.0).sqrt())
                    + gyro.boundary(rng);
                Some(MeasuredTurn {
                    rotation: sens.rotation * exp_so3(&(-e)),
                    duration_s: t,
                    ..*sens
                })
            }
            None => {
                // Up to the first position: only the remainders' boundary.
                gyro.boundary(rng);
                None
            }
        };
        accel.boundary(rng);
        // The dwell.
        let dur = d.end_s - d.start_s;
        let bg_mean = gyro.advance(dur, laws.map(|l| &l.gyro_dwell), rng);
        let ba_mean = accel.advance(dur, laws.map(|l| &l.accel_dwell), rng);
        let (w0, f0) = self.mean.apply(&d.rate_s, &d.specific_force_s);
        let sw = gyro.white / dur.sqrt();
        let sa = accel.white / dur.sqrt();
        let w = w0 + bg_mean + rng.normal3() * sw + gyro.boundary(rng) / dur;
        let fs = f0 + ba_mean + rng.normal3() * sa + accel.boundary(rng) / dur;
        self.sum_bg += (self.imu.gyro.bias_rad_s + bg_mean) * dur;
        self.sum_ba += (self.imu.accel.bias_m_s2 + ba_mean) * dur;
        self.sum_t += dur;
        let reading = PositionReading {
            rate_std_err_rad_s: Vector3::repeat(sw),
            specific_force_std_err_m_s2: Vector3::repeat(sa),
            t_start_s: d.start_s,
            t_end_s: d.end_s,
            ..PositionReading::from_means(w, fs, dur)
        };
        self.t_now = d.end_s;
        self.last = c;
        f(&LevelReading {
            tag,
            reading,
            turn,
            attitude: d.attitude,
        })
    }

    /// The trial's truth after its last position.
    fn finish(self) -> LevelTruth {
        let n = self.sum_t.max(f64::MIN_POSITIVE);
        LevelTruth {
            imu: self.imu,
            last_attitude: self.last,
            gyro_bias_mean_rad_s: self.sum_bg / n,
            accel_bias_mean_m_s2: self.sum_ba / n,
        }
    }
}

/// Calls `f` with every reading of the procedure's positions in feeding order — the dwell
/// means and the gyro-measured turns from the previous position (also across series) — with
/// the trial's sensor noise drawn as described in the [module docs](self). The readings'
/// standard errors are the white noise's σ. Returns the trial's truth.
///
/// For many trials of one scenario, [`LevelPlan`] gives the same readings bit for bit and
/// computes what does not change from trial to trial once.
pub fn for_each_noisy_reading(
    sc: &Scenario,
    mut f: impl FnMut(&LevelReading) -> Result<(), LevelError>,
) -> Result<LevelTruth, LevelError> {
    let w_n = sc.site.earth_rate(LocalFrame::Onhe);
    let f_n = sc.site.specific_force(LocalFrame::Onhe);
    let mut draws = TrialDraws::new(sc, sc.trial);
    let mut count = PositionCounter::default();
    // (attitude, end time, step index) of the previous position.
    let mut prev: Option<(Matrix3<f64>, f64, usize)> = None;
    for_each_dwell(sc, |d| -> Result<(), LevelError> {
        let Some(tag) = count.next_tag(&sc.schedule.steps[d.step_index]) else {
            return Ok(());
        };
        let c = d.attitude.dcm();
        let turn = prev.map(|(c_prev, t_prev, step_prev)| {
            let shape = TurnShape::between(sc, step_prev, d.step_index);
            turn_truth(&c_prev, &c, d.start_s - t_prev, &w_n, &f_n, &shape)
        });
        prev = Some((c, d.end_s, d.step_index));
        draws.position(tag, d, turn.as_ref(), None, &mut f)
    })?;
    Ok(draws.finish())
}

/// One position of a [`LevelPlan`]: what its readings need that is the same in every trial.
#[derive(Debug, Clone)]
struct PlannedPosition {
    tag: PositionTag,
    step_index: usize,
    laws: PositionLaws,
    /// The turn from the previous position (`None` at the first).
    shape: Option<TurnShape>,
}

/// A position's truth where the table draws no random errors: its dwell and the perfect triad's
/// turn from the previous position, the same in every trial.
#[derive(Debug, Clone)]
struct FixedPosition {
    dwell: DwellTruth,
    turn: Option<MeasuredTurn>,
}

/// The trials of one scenario at the readings level with noise, with what they share computed
/// once: the checks of the scenario, the positions and their times, the exact laws of the slow
/// noise terms over every interval, and, on a table without random turn errors, the dwells'
/// truth and the synthetic turns between them (their integrals along the turn profiles).
/// [`LevelPlan::for_each_noisy_reading`] gives trial k the readings of
/// [`for_each_noisy_reading`]`(&sc.with_trial(k), …)` bit for bit, without allocating.
///
/// ```
/// use sins_rig::prelude::*;
/// use sins_rig::sim::level_noise::{for_each_noisy_reading, LevelPlan};
/// use sins_rig::sim::LevelError;
///
/// let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule { dwell_s: 10.0, ..Default::default() });
/// let plan = LevelPlan::new(&sc)?;
/// for k in 0..3 {
///     let (mut a, mut b) = (Vec::new(), Vec::new());
///     plan.for_each_noisy_reading(k, |r| {
///         a.push(*r);
///         Ok(())
///     })?;
///     for_each_noisy_reading(&sc.with_trial(k), |r| {
///         b.push(*r);
///         Ok(())
///     })?;
///     assert_eq!(a, b);
/// }
/// # Ok::<(), LevelError>(())
/// ```
#[derive(Debug, Clone)]
pub struct LevelPlan<'a> {
    sc: &'a Scenario,
    start: DwellStart,
    positions: Vec<PlannedPosition>,
    /// `Some` (one per position) where the table draws no random errors.
    fixed: Option<Vec<FixedPosition>>,
}

impl<'a> LevelPlan<'a> {
    /// The plan of the scenario's trials. Errors: those of [`for_each_dwell`] (an invalid
    /// scenario, a moving base).
    pub fn new(sc: &'a Scenario) -> Result<Self, LevelError> {
        let start = DwellStart::of(sc)?;
        let (gyro, accel) = (sc.imu.gyro.core(), sc.imu.accel.core());
        let law = |t: &Triad, s: f64| {
            IntervalLaw::new(t.gauss_markov.sigma, t.gauss_markov.tau_s, t.random_walk, s)
        };
        let w_n = sc.site.earth_rate(LocalFrame::Onhe);
        let f_n = sc.site.specific_force(LocalFrame::Onhe);
        let draws = table_draws(sc);
        let mut positions = Vec::new();
        let mut fixed = Vec::new();
        let mut count = PositionCounter::default();
        let mut prev: Option<(Matrix3<f64>, f64, usize)> = None;
        walk_dwells(sc, sc.trial, &start, |d| -> Result<(), LevelError> {
            let Some(tag) = count.next_tag(&sc.schedule.steps[d.step_index]) else {
                return Ok(());
            };
            let c = d.attitude.dcm();
            let (gap, dur) = (d.start_s - prev.map_or(0.0, |p| p.1), d.end_s - d.start_s);
            let shape =
                prev.map(|(_, _, step_prev)| TurnShape::between(sc, step_prev, d.step_index));
            if !draws {
                let turn = prev.zip(shape).map(|((c_prev, t_prev, _), s)| {
                    turn_truth(&c_prev, &c, d.start_s - t_prev, &w_n, &f_n, &s)
                });
                fixed.push(FixedPosition { dwell: *d, turn });
            }
            positions.push(PlannedPosition {
                tag,
                step_index: d.step_index,
                laws: PositionLaws {
                    gyro_gap: law(&gyro, gap),
                    accel_gap: law(&accel, gap),
                    gyro_dwell: law(&gyro, dur),
                    accel_dwell: law(&accel, dur),
                },
                shape,
            });
            prev = Some((c, d.end_s, d.step_index));
            Ok(())
        })?;
        Ok(LevelPlan {
            sc,
            start,
            positions,
            fixed: (!draws).then_some(fixed),
        })
    }

    /// The scenario planned.
    pub fn scenario(&self) -> &'a Scenario {
        self.sc
    }

    /// [`for_each_noisy_reading`] of trial `trial` of the scenario (`sc.with_trial(trial)`),
    /// bit for bit, without allocating.
    pub fn for_each_noisy_reading(
        &self,
        trial: u64,
        mut f: impl FnMut(&LevelReading) -> Result<(), LevelError>,
    ) -> Result<LevelTruth, LevelError> {
        let sc = self.sc;
        let mut draws = TrialDraws::new(sc, trial);
        if let Some(fixed) = &self.fixed {
            for (p, x) in self.positions.iter().zip(fixed) {
                draws.position(p.tag, &x.dwell, x.turn.as_ref(), Some(&p.laws), &mut f)?;
            }
            return Ok(draws.finish());
        }
        // The table's random errors: this trial's dwells, and the turns between them.
        let w_n = sc.site.earth_rate(LocalFrame::Onhe);
        let f_n = sc.site.specific_force(LocalFrame::Onhe);
        let mut next = self.positions.iter().peekable();
        let mut prev: Option<(Matrix3<f64>, f64)> = None;
        walk_dwells(sc, trial, &self.start, |d| -> Result<(), LevelError> {
            let Some(p) = next.next_if(|p| p.step_index == d.step_index) else {
                return Ok(());
            };
            let c = d.attitude.dcm();
            let turn = prev.zip(p.shape).map(|((c_prev, t_prev), s)| {
                turn_truth(&c_prev, &c, d.start_s - t_prev, &w_n, &f_n, &s)
            });
            prev = Some((c, d.end_s));
            draws.position(p.tag, d, turn.as_ref(), Some(&p.laws), &mut f)
        })?;
        Ok(draws.finish())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::schedule::PaperSchedule;
    use crate::turntable::TurntableErrors;
    use sins_core::attitude::{wrap_pi, Attitude};
    use sins_core::procedure::{
        Calibration, Estimate, ObservationModel, Procedure, ProcedureConfig, TurnSource,
    };
    use sins_core::units::ARCMIN;

    /// Every turntable error on (random per-turn and encoder errors, scale, fixed errors of
    /// the first nine turns, axis misalignments, wobble), as sins-testkit's table.
    fn all_turntable_errors() -> TurntableErrors {
        TurntableErrors {
            per_turn_sigma_rad: 1e-4,
            encoder_sigma_rad: 2e-5,
            scale_error: 1e-4,
            fixed_turn_errors_rad: vec![1e-4; 9],
            axis_misalignment_rad: [[1e-4, -1e-4], [5e-5, 0.0], [-1e-4, 2e-4]],
            wobble_amplitude_rad: 1e-5,
        }
    }

    /// The procedure's configuration for a scenario: its site, mount, quanta, the IMU's
    /// datasheet priors and noise, and the table's accuracy.
    fn config(sc: &Scenario, model: ObservationModel, turns: TurnSource) -> ProcedureConfig {
        let mut cfg = {
            let mut cfg = ProcedureConfig::default();
            cfg.site = sc.site;
            cfg.model = model;
            cfg.turns = turns;
            cfg.turn_check_rtol = None;
            cfg.q_sensor_from_platform = sc.turntable.q_sensor_from_platform;
            cfg.gyro_quantization_rad = sc.imu.gyro.quantization_rad;
            cfg.accel_quantization_m_s = sc.imu.accel.quantization_m_s;
            cfg
        };
        cfg.priors = sc.imu.priors();
        cfg.priors.table = Some(sc.turntable.errors.table_prior());
        cfg.noise = sc.imu.sensor_noise();
        cfg
    }

    const OFF: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

    /// (name, estimate, truth) of every sensor parameter of a calibration.
    fn parameters(cal: &Calibration, imu: &ImuErrors) -> Vec<(String, Estimate, f64)> {
        let mut v = Vec::new();
        for j in 0..3 {
            v.push((
                format!("gyro bias {j}"),
                cal.gyro_bias_rad_s[j],
                imu.gyro.bias_rad_s[j],
            ));
            v.push((
                format!("accel bias {j}"),
                cal.accel_bias_m_s2[j],
                imu.accel.bias_m_s2[j],
            ));
            v.push((
                format!("accel scale {j}"),
                cal.accel_scale[j],
                imu.accel.scale_factor[j],
            ));
            v.push((
                format!("gyro scale {j}"),
                cal.gyro_scale[j],
                imu.gyro.scale_factor[j],
            ));
        }
        for (k, (i, j)) in OFF.iter().enumerate() {
            v.push((
                format!("gyro mis {i}{j}"),
                cal.gyro_misalignment_rad[k],
                imu.gyro.misalignment_rad[(*i, *j)],
            ));
            v.push((
                format!("accel mis {i}{j}"),
                cal.accel_misalignment_rad[k],
                imu.accel.misalignment_rad[(*i, *j)],
            ));
        }
        v
    }

    /// Per-parameter Monte Carlo statistics: RMS error, mean reported σ, mean bound, share
    /// of trials in which it was observable.
    #[derive(Debug, Default, Clone)]
    struct Acc {
        e2: f64,
        sigma: f64,
        crlb: f64,
        observable: f64,
    }

    struct Stats {
        trials: f64,
        heading: Acc,
        two_vector_e2: f64,
        params: Vec<(String, Acc)>,
    }

    fn run(sc: &Scenario, cfg: &ProcedureConfig, trials: u64) -> Stats {
        let mut p = Procedure::new(*cfg).unwrap();
        let mut st = Stats {
            trials: trials as f64,
            heading: Acc::default(),
            two_vector_e2: 0.0,
            params: Vec::new(),
        };
        for k in 0..trials {
            p.reset();
            let truth = for_each_noisy_reading(&sc.with_trial(k), |r| {
                p.feed_with_turn(r.tag, &r.reading, r.turn.as_ref())?;
                Ok(())
            })
            .unwrap();
            let cal = p.finish().unwrap();
            let t = Attitude::from_dcm_unchecked(LocalFrame::Onhe, truth.last_attitude)
                .in_frame(cfg.output_frame)
                .euler();
            let eh = wrap_pi(cal.euler.heading_rad - t.heading_rad);
            st.heading.e2 += eh * eh;
            st.heading.sigma += cal.predicted_error_std.heading_rad;
            st.heading.crlb += cal.crlb.unwrap().euler_std.heading_rad;
            let etv = wrap_pi(cal.two_vector_attitude.euler().heading_rad - t.heading_rad);
            st.two_vector_e2 += etv * etv;
            let b = cal.crlb.unwrap();
            let bounds: Vec<f64> = (0..3)
                .flat_map(|j| {
                    [
                        b.gyro_bias_rad_s[j],
                        b.accel_bias_m_s2[j],
                        b.accel_scale[j],
                        b.gyro_scale[j],
                    ]
                })
                .chain(
                    (0..6).flat_map(|k| [b.gyro_misalignment_rad[k], b.accel_misalignment_rad[k]]),
                )
                .collect();
            for (n, (name, e, truth)) in parameters(&cal, &truth.imu).into_iter().enumerate() {
                if st.params.len() <= n {
                    st.params.push((name, Acc::default()));
                }
                let a = &mut st.params[n].1;
                let err = e.value.unwrap_or(0.0) - truth;
                a.e2 += err * err;
                a.sigma += e.std_dev;
                a.crlb += bounds[n];
                a.observable += f64::from(u8::from(e.observable));
            }
        }
        st
    }

    /// Checks the bound and the honesty of σ: heading and every parameter observable in most
    /// trials; returns the report lines.
    fn check(name: &str, st: &Stats, bias_at_bound: bool) -> Vec<String> {
        let n = st.trials;
        let rms = |a: &Acc| (a.e2 / n).sqrt();
        let mut bad = Vec::new();
        let h = &st.heading;
        println!(
            "{name}: heading RMS {:.3}′ σ {:.3}′ CRLB {:.3}′, two-vector {:.3}′",
            rms(h) / ARCMIN,
            h.sigma / n / ARCMIN,
            h.crlb / n / ARCMIN,
            (st.two_vector_e2 / n).sqrt() / ARCMIN
        );
        if rms(h) > 1.1 * h.crlb / n {
            bad.push(format!(
                "{name}: heading RMS {} > 1.1 CRLB {}",
                rms(h),
                h.crlb / n
            ));
        }
        if (rms(h) / (h.sigma / n) - 1.0).abs() > 0.12 {
            bad.push(format!(
                "{name}: heading RMS/σ = {}",
                rms(h) / (h.sigma / n)
            ));
        }
        for (pname, a) in &st.params {
            if a.observable < 0.5 * n || a.sigma == 0.0 {
                continue;
            }
            let (r, s, c) = (rms(a), a.sigma / n, a.crlb / n);
            println!("  {pname}: RMS/σ {:.3}, RMS/CRLB {:.3}", r / s, r / c);
            if (r / s - 1.0).abs() > 0.12 {
                bad.push(format!("{name}: {pname} RMS/σ = {}", r / s));
            }
            if bias_at_bound && pname.contains("bias") && r > 1.1 * c {
                bad.push(format!("{name}: {pname} RMS/CRLB = {}", r / c));
            }
        }
        bad
    }

    /// The plan's trials are `for_each_noisy_reading`'s bit for bit (readings, turns, truth):
    /// navigation grade (Gauss–Markov terms), tactical (random walk too), on a perfect table
    /// (the plan's fixed dwells and turns) and on one with every error (its per-trial walk).
    #[test]
    fn planned_trials_are_the_unplanned_ones() {
        let mut tactical = ImuErrors::tactical_grade();
        tactical.accel.random_walk_m_s2_sqrt_s = 1e-5;
        for imu in [ImuErrors::navigation_grade(), tactical] {
            for table in [TurntableErrors::default(), all_turntable_errors()] {
                let mut sc = Scenario::paper(imu.clone(), PaperSchedule::default());
                sc.turntable.errors = table.clone();
                sc.seed = 11;
                let plan = LevelPlan::new(&sc).unwrap();
                assert_eq!(plan.fixed.is_some(), !table_draws(&sc));
                for k in 0..6 {
                    let (mut a, mut b) = (Vec::new(), Vec::new());
                    let ta = plan
                        .for_each_noisy_reading(k, |r| {
                            a.push(*r);
                            Ok(())
                        })
                        .unwrap();
                    let tb = for_each_noisy_reading(&sc.with_trial(k), |r| {
                        b.push(*r);
                        Ok(())
                    })
                    .unwrap();
                    assert_eq!(a.len(), 10);
                    // `{:?}` prints every number shortest round-trip: equal strings, equal bits.
                    assert_eq!(format!("{a:?}"), format!("{b:?}"));
                    assert_eq!(format!("{ta:?}"), format!("{tb:?}"));
                }
            }
        }
    }

    /// A table without random turn errors gives every trial the same dwells (what lets the
    /// plan keep them), one with them does not.
    #[test]
    fn only_random_turn_errors_change_the_dwells_between_trials() {
        let mut sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
        let dwells = |sc: &Scenario, k: u64| {
            let mut v = Vec::new();
            for_each_dwell(&sc.with_trial(k), |d| -> Result<(), LevelError> {
                v.push(*d);
                Ok(())
            })
            .unwrap();
            v
        };
        let mut fixed = all_turntable_errors();
        fixed.per_turn_sigma_rad = 0.0;
        fixed.encoder_sigma_rad = 0.0;
        sc.turntable.errors = fixed;
        assert!(!table_draws(&sc));
        assert_eq!(dwells(&sc, 0), dwells(&sc, 1));
        sc.turntable.errors = all_turntable_errors();
        assert!(table_draws(&sc));
        assert_ne!(dwells(&sc, 0), dwells(&sc, 1));
    }

    const TRIALS: u64 = 400;

    /// Navigation grade on the paper's schedule (60° N, 10 × 60 s): heading and every
    /// observable bias at the Cramér–Rao bound, every σ honest, for commanded and measured
    /// turns on a perfect table; with ±0.1 mrad per-turn and encoder table errors the measured
    /// turns at their bound and the commanded ones honestly reported.
    #[test]
    fn navigation_grade_at_the_bound_with_honest_sigma() {
        let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
        let mut bad = Vec::new();
        let mut heading = Vec::new();
        for (table, te) in [
            ("perfect table", TurntableErrors::default()),
            (
                "per-turn 0.1 mrad",
                TurntableErrors {
                    per_turn_sigma_rad: 1e-4,
                    ..Default::default()
                },
            ),
            (
                "encoder 0.1 mrad",
                TurntableErrors {
                    encoder_sigma_rad: 1e-4,
                    ..Default::default()
                },
            ),
        ] {
            let mut sc = sc.clone();
            sc.turntable.errors = te;
            for turns in [TurnSource::Commanded, TurnSource::Measured] {
                let cfg = config(&sc, ObservationModel::Joint, turns);
                let st = run(&sc, &cfg, TRIALS);
                heading.push((
                    (st.heading.e2 / st.trials).sqrt(),
                    (st.two_vector_e2 / st.trials).sqrt(),
                ));
                bad.extend(check(&format!("{table}, {turns:?}"), &st, true));
            }
        }
        // The estimator beats the two-vector method by more than 3× in every case.
        for (h, tv) in &heading {
            assert!(*h < tv / 3.0, "heading {h} vs two-vector {tv}");
        }
        assert!(bad.is_empty(), "{bad:#?}");
    }

    /// Tactical grade (the preset with its g-sensitivity drawn as the prior says, not fixed):
    /// the same checks.
    #[test]
    fn tactical_grade_at_the_bound_with_honest_sigma() {
        let mut imu = ImuErrors::tactical_grade();
        imu.gyro_g_sensitivity_rad_s_per_m_s2 = Matrix3::zeros();
        let sc = Scenario::paper(imu, PaperSchedule::default());
        let mut bad = Vec::new();
        for turns in [TurnSource::Commanded, TurnSource::Measured] {
            let cfg = config(&sc, ObservationModel::Joint, turns);
            bad.extend(check(
                &format!("tactical, {turns:?}"),
                &run(&sc, &cfg, TRIALS),
                true,
            ));
        }
        assert!(bad.is_empty(), "{bad:#?}");
    }

    /// The same statistics at sample level: the simulator's 100 Hz samples through the
    /// averaging filters and the turn integration (`pipeline::calibrate_with_table`), a smaller
    /// set; its RMS and σ agree with the readings-level ones (which is what licenses the
    /// readings-level tests above).
    #[test]
    fn sample_level_agrees_with_the_readings_level() {
        use crate::sim::Simulator;
        use sins_core::pipeline::{calibrate_with_table, PipelineConfig, TableState};
        let trials = 120;
        let mut sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
        sc.turntable.errors.per_turn_sigma_rad = 1e-4;
        let mut bad = Vec::new();
        for turns in [TurnSource::Commanded, TurnSource::Measured] {
            let cfg = config(&sc, ObservationModel::Joint, turns);
            let (mut e2, mut s, mut g2, mut gs) = (0.0, 0.0, 0.0, 0.0);
            for k in 0..trials {
                let trial = sc.with_trial(k);
                let sim = Simulator::new(&trial).unwrap();
                let imu = sim.imu().clone();
                let pc = PipelineConfig::new(cfg);
                let cal = calibrate_with_table(
                    sim.map(|(s, t)| (s, TableState::from(&t))),
                    &trial.schedule.position_tags(),
                    &pc,
                )
                .unwrap();
                let mut last = Matrix3::identity();
                for_each_dwell(&trial, |d| -> Result<(), LevelError> {
                    last = d.attitude.dcm();
                    Ok(())
                })
                .unwrap();
                let t = Attitude::from_dcm_unchecked(LocalFrame::Onhe, last).euler();
                let eh = wrap_pi(cal.euler.heading_rad - t.heading_rad);
                e2 += eh * eh;
                s += cal.predicted_error_std.heading_rad;
                let eg = cal.gyro_bias_rad_s[2].value.unwrap_or(0.0) - imu.gyro.bias_rad_s.z;
                g2 += eg * eg;
                gs += cal.gyro_bias_rad_s[2].std_dev;
            }
            let n = trials as f64;
            let (rms, sig) = ((e2 / n).sqrt(), s / n);
            let (grms, gsig) = ((g2 / n).sqrt(), gs / n);
            let level = run(&sc, &cfg, TRIALS);
            let lrms = (level.heading.e2 / level.trials).sqrt();
            println!(
                "samples, {turns:?}: heading RMS {:.3}′ σ {:.3}′ (readings level: RMS {:.3}′); gyro z RMS/σ {:.3}",
                rms / ARCMIN,
                sig / ARCMIN,
                lrms / ARCMIN,
                grms / gsig
            );
            // 120 trials: the RMS is known to ±6.5 % (1σ); 20 % is three of those.
            if (rms / sig - 1.0).abs() > 0.2 {
                bad.push(format!("{turns:?}: heading RMS/σ {}", rms / sig));
            }
            if (rms / lrms - 1.0).abs() > 0.2 {
                bad.push(format!("{turns:?}: sample/readings RMS {}", rms / lrms));
            }
            if (grms / gsig - 1.0).abs() > 0.2 {
                bad.push(format!("{turns:?}: gyro z RMS/σ {}", grms / gsig));
            }
        }
        assert!(bad.is_empty(), "{bad:#?}");
    }
}
