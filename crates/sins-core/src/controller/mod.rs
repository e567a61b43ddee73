//! The procedure as a real-time controller of its own rotary device: fed one IMU sample at a
//! time, it runs the whole session — settles, averages every position, commands every turn,
//! checks it in the gyro data, and at the end solves the calibration and the attitude (and,
//! if asked, goes on with the Kalman fine alignment on the last position).
//!
//! ```text
//!             ┌───────────── disturbance (restart, ≤ max_restarts) ─────────────┐
//!             ▼                                                                 │
//! start → Settling ──quiet settle_s──▶ Averaging ──dwell_s averaged──▶ (next position)
//!             ▲                                                       │ move ≠ 0
//!             │ turn accepted                                         ▼
//!          Turning ◀──motion── Commanded ◀──────────────────────── CommandDue
//!             │ wrong way / angle    │ no motion (timeout, or done-ack without motion)
//!             └──── retry ≤ turn_retries, then TurnFailed / DeviceNotMoving ───┘
//! last position → Solving → (FineAligning) → Done;  any error → Failed
//! ```
//!
//! The samples go through the same filters in the same order as on the offline path
//! ([`crate::pipeline::calibrate_with_table`] with the controller's segmentation, settle 0),
//! so the controller's [`Calibration`] is that path's bit for bit (see
//! [`StepOutput::segment`]). Every transition is an [`Event`] (at most one per sample);
//! the device's acknowledgements ([`Ack`]) are optional.
//!
//! No allocation and no `std`: the state is fixed-size (the procedure's arrays of readings,
//! one averager, two turn integrators); [`Controller`] is [`Clone`], and a clone taken at any
//! sample is a snapshot from which the session resumes with the same result; for flash,
//! [`Controller::write_snapshot`] writes it as bytes and [`Controller::from_snapshot`] reads it
//! back (versioned, checksummed, no allocation). On a microcontroller the controller is a
//! `static` built by the compiler ([`Controller::unconfigured`], a `const fn`) and configured
//! in place ([`Controller::configure`], [`Controller::restore_snapshot`]): built by value it
//! may pass through the stack.
//!
//! # Examples
//!
//! A perfect IMU on a perfect table, simulated in a few lines (every turn at 10 deg/s):
//!
//! ```
//! use nalgebra::{Matrix3, Vector3};
//! use sins_core::controller::{Command, Controller, ControllerConfig, Event, State};
//! use sins_core::prelude::*;
//! use sins_core::procedure::{ObservationModel, ProcedureConfig};
//!
//! let mut pc = ProcedureConfig::default();
//! pc.model = ObservationModel::Paper;
//! let mut cc = ControllerConfig::default();
//! cc.dwell_s = 5.0;
//! let mut ctl = Controller::new(pc, cc).unwrap();
//! let (w_n, g_n) = (pc.site.earth_rate(LocalFrame::Onhe), pc.site.specific_force(LocalFrame::Onhe));
//! // OX west, OZ up: ONHE → platform (= sensor, Q = I)
//! let mut c = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
//! let dt = 0.01;
//! let mut turn: Option<(Vector3<f64>, f64)> = None; // (axis, angle left)
//! for k in 1..200_000 {
//!     let mut dtheta = c * w_n * dt;
//!     if let Some((u, left)) = turn.as_mut() {
//!         let step = (10.0 * DEG * dt).min(*left);
//!         c = nalgebra::Rotation3::new(*u * step).matrix().transpose() * c;
//!         dtheta += *u * step;
//!         *left -= step;
//!         if *left <= 0.0 { turn = None; }
//!     }
//!     let s = ImuSample { t_s: k as f64 * dt, dt_s: dt, dtheta_rad: dtheta, dv_m_s: c * g_n * dt };
//!     let out = ctl.step(&s).unwrap();
//!     if let Some(Command::Turn { axis, angle_rad }) = out.command() {
//!         turn = Some((Vector3::ith(axis.index(), 1.0), angle_rad));
//!     }
//!     if ctl.state() == State::Done { break; }
//! }
//! assert_eq!(ctl.state(), State::Done);
//! let cal = ctl.calibration().unwrap();
//! assert!(cal.gyro_bias_rad_s[2].value.unwrap().abs() < 1e-3 * DEG_PER_HOUR);
//! # let _ = Matrix3::<f64>::identity();
//! ```

mod config;
mod error;
mod event;
mod snapshot;

pub use config::{ControllerConfig, Move, SessionPlan, MAX_SESSION_POSITIONS, PAPER_REPOSITION};
pub use error::{ControllerError, Disturbance, TurnFault};
pub use event::{Ack, Command, Event, SampleRole, State, StepOutput};
pub use snapshot::{SnapshotError, MAX_SNAPSHOT_BYTES, SNAPSHOT_VERSION};

use nalgebra::Vector3;

use crate::align::FineAlignment;
use crate::attitude::Attitude;
use crate::filters::{MeasuredTurn, PositionAverager, TurnIntegrator};
use crate::procedure::{
    Calibration, JointWorkspace, PositionTag, Procedure, ProcedureConfig, ProcedureError,
};
use crate::sample::ImuSample;

/// Time constant of the running mean of the specific force that a bump is judged against
/// \[s\].
const FORCE_MEAN_TAU_S: f64 = 1.0;

/// The state with its data.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    Settling {
        quiet_s: f64,
        waited_s: f64,
    },
    Averaging,
    CommandDue {
        mv: Move,
        angle_rad: f64,
        attempt: u8,
    },
    Commanded {
        mv: Move,
        attempt: u8,
        waited_s: f64,
    },
    Turning {
        mv: Move,
        attempt: u8,
        elapsed_s: f64,
        still_s: f64,
    },
    Solving {
        announced: bool,
    },
    FineAligning {
        elapsed_s: f64,
    },
    Done,
    Failed(ControllerError),
}

/// The session controller: [`step`](Self::step) it with every IMU sample, send the
/// [`Command`]s it returns to the rotary device, and read the [`Calibration`] and the
/// attitude when its [`state`](Self::state) is [`State::Done`].
#[derive(Debug, Clone)]
pub struct Controller {
    cfg: ControllerConfig,
    plan: SessionPlan,
    proc: Procedure,
    phase: Phase,
    /// The current position: index into the plan.
    k: usize,
    averager: PositionAverager,
    /// The turn since the last averaged window (frozen while a window is open, as on the
    /// offline path).
    turn: TurnIntegrator,
    /// `turn` continued through the open window: what `turn` becomes if the window is dropped.
    shadow: TurnIntegrator,
    /// The turn captured when the open window started: fed with its reading.
    captured: MeasuredTurn,
    /// Σ Qᵀ Δθ (platform axes) and Σ dt since the last window closed: the swept angle about
    /// a turn's axis without the wrap of a rotation's logarithm at π.
    swept_p: Vector3<f64>,
    swept_s: f64,
    /// The mean rate of the last position (sensor axes): its Earth rate and gyro bias, taken
    /// out of the swept angle.
    last_rate_s: Vector3<f64>,
    /// Running mean of the specific force (sensor axes) \[m/s²\].
    force_mean: Option<Vector3<f64>>,
    restarts: u8,
    segment: u32,
    samples: u64,
    t_prev_s: Option<f64>,
    ack: Option<Ack>,
    encoder_rad: Option<f64>,
    calibration: Option<Calibration>,
    fine: Option<FineAlignment>,
}

impl Controller {
    /// A controller for the procedure `proc` with the options `cfg`, at the start of the
    /// session (settling before the first position).
    ///
    /// The controller is returned by value (44 kB on a 32-bit target, most of it the
    /// procedure's storage), and the compiler may build it, and the procedure inside it, on the
    /// stack before moving it where it goes: on a Cortex-M4F that was a 90 kB frame, more than
    /// the session itself needs. On a microcontroller build the controller in a `static` with
    /// [`unconfigured`](Self::unconfigured) and give it its options with
    /// [`configure`](Self::configure); `new` is that pair, so both give the same controller.
    ///
    /// Errors: [`ControllerError::InvalidConfig`], [`ControllerError::Procedure`] (the
    /// procedure's options).
    pub fn new(proc: ProcedureConfig, cfg: ControllerConfig) -> Result<Self, ControllerError> {
        let mut c = Controller::unconfigured();
        c.configure(proc, cfg)?;
        Ok(c)
    }

    /// A controller without options, in `const` context: for a `static` (in RAM from the
    /// start, no copy of it ever on the stack), which [`configure`](Self::configure) then
    /// makes the controller of a session, in place.
    ///
    /// Why: a microcontroller's RAM is the static data plus the deepest the stack goes, and
    /// [`new`](Self::new) may put a controller-sized temporary (and a procedure-sized one) on
    /// the stack; built this way the construction needs no more stack than a step. Until it is
    /// configured the controller refuses every sample: its [`state`](Self::state) is
    /// [`State::Failed`] with [`ControllerError::NotConfigured`], and its options
    /// ([`config`](Self::config), [`procedure`](Self::procedure), [`plan`](Self::plan)) are
    /// placeholders (every number 0), not valid options. Its bytes are not all zero (an
    /// identity matrix, enum tags), so a `static` of it is in `.data`: its initialiser takes
    /// as much flash as the controller takes RAM.
    ///
    /// ```
    /// use sins_core::controller::{Controller, ControllerConfig, ControllerError, State};
    /// use sins_core::procedure::ProcedureConfig;
    ///
    /// // `const`: on a microcontroller the initialiser of a `static` (e.g. a
    /// // `static_cell::ConstStaticCell<Controller>`, taken once as `&'static mut`).
    /// const IDLE: Controller = Controller::unconfigured();
    /// let mut ctl = IDLE;
    /// assert_eq!(ctl.error(), Some(ControllerError::NotConfigured));
    /// ctl.configure(ProcedureConfig::default(), ControllerConfig::default())?;
    /// assert_eq!(ctl.state(), State::Settling);
    /// # Ok::<(), ControllerError>(())
    /// ```
    pub const fn unconfigured() -> Self {
        Controller {
            cfg: ControllerConfig::UNCONFIGURED,
            plan: SessionPlan::new(
                &crate::procedure::UNCONFIGURED,
                ControllerConfig::UNCONFIGURED.reposition,
            ),
            proc: Procedure::unconfigured(),
            phase: Phase::Failed(ControllerError::NotConfigured),
            k: 0,
            averager: PositionAverager::new(),
            turn: TurnIntegrator::new(),
            shadow: TurnIntegrator::new(),
            captured: MeasuredTurn::exact(crate::filters::IDENTITY_33, 0.0),
            swept_p: crate::filters::ZERO_3,
            swept_s: 0.0,
            last_rate_s: crate::filters::ZERO_3,
            force_mean: None,
            restarts: 0,
            segment: 0,
            samples: 0,
            t_prev_s: None,
            ack: None,
            encoder_rad: None,
            calibration: None,
            fine: None,
        }
    }

    /// Makes this controller the one [`new`](Self::new) returns for `proc` and `cfg`, in
    /// place: at the start of a session (settling before the first position), every field
    /// reset — whatever it was doing before (a session done, failed or cut off, or
    /// [`unconfigured`](Self::unconfigured)), the session it runs next is the one a new
    /// controller would run, bit for bit.
    ///
    /// Why: the controller and its procedure are written field by field where they are (a
    /// `static` on a microcontroller), so that no copy of either is built on the stack; see
    /// [`unconfigured`](Self::unconfigured).
    ///
    /// Errors (both options are checked before anything changes, and on an error the
    /// controller is unchanged): [`ControllerError::Procedure`] (the procedure's options,
    /// checked first, as by `new`), [`ControllerError::InvalidConfig`].
    pub fn configure(
        &mut self,
        proc: ProcedureConfig,
        cfg: ControllerConfig,
    ) -> Result<(), ControllerError> {
        proc.validate()?;
        cfg.validate(&proc)?;
        self.proc.install(proc);
        self.cfg = cfg;
        self.plan = SessionPlan::new(&proc, cfg.reposition);
        self.phase = Self::settling();
        self.k = 0;
        self.averager.reset();
        self.turn = TurnIntegrator::new();
        self.shadow = TurnIntegrator::new();
        self.captured = MeasuredTurn::exact(crate::filters::IDENTITY_33, 0.0);
        self.swept_p = Vector3::zeros();
        self.swept_s = 0.0;
        self.last_rate_s = Vector3::zeros();
        self.force_mean = None;
        self.restarts = 0;
        self.segment = 0;
        self.samples = 0;
        self.t_prev_s = None;
        self.ack = None;
        self.encoder_rad = None;
        self.calibration = None;
        self.fine = None;
        Ok(())
    }

    /// The options.
    pub fn config(&self) -> &ControllerConfig {
        &self.cfg
    }

    /// The session's positions and moves.
    pub fn plan(&self) -> &SessionPlan {
        &self.plan
    }

    /// The procedure, with the readings fed so far.
    pub fn procedure(&self) -> &Procedure {
        &self.proc
    }

    /// The state.
    pub fn state(&self) -> State {
        match self.phase {
            Phase::Settling { .. } => State::Settling,
            Phase::Averaging => State::Averaging,
            Phase::CommandDue { .. } => State::CommandDue,
            Phase::Commanded { .. } => State::Commanded,
            Phase::Turning { .. } => State::Turning,
            Phase::Solving { .. } => State::Solving,
            Phase::FineAligning { .. } => State::FineAligning,
            Phase::Done => State::Done,
            Phase::Failed(_) => State::Failed,
        }
    }

    /// The position being settled, averaged or turned to (`None` after the last).
    pub fn position(&self) -> Option<PositionTag> {
        self.plan.position(self.k).map(|(t, _)| t)
    }

    /// The error that ended the session, if one did.
    pub fn error(&self) -> Option<ControllerError> {
        match self.phase {
            Phase::Failed(e) => Some(e),
            _ => None,
        }
    }

    /// Samples stepped so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// The calibration, once solved.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calibration.as_ref()
    }

    /// The best attitude so far (local-level → sensor, at the last position, in the
    /// procedure's output frame): the fine alignment's while it runs and after, else the
    /// calibration's; `None` before the solve.
    pub fn attitude(&self) -> Option<Attitude> {
        match &self.fine {
            Some(f) => Some(f.attitude()),
            None => self.calibration.map(|c| c.attitude),
        }
    }

    /// The fine alignment, once started.
    pub fn fine_alignment(&self) -> Option<&FineAlignment> {
        self.fine.as_ref()
    }

    /// Hands the controller a report of the device; it is used with the next sample.
    pub fn ack(&mut self, ack: Ack) {
        self.ack = Some(ack);
    }

    /// Solves the calibration with a caller-owned workspace for the `Joint` model (when
    /// [`ControllerConfig::solve_in_step`] is off); the controller goes on to the fine
    /// alignment or is done (no event: the caller made the transition). Errors:
    /// [`ControllerError::NotReady`] before every position is in, the procedure's errors (the
    /// session then fails).
    pub fn solve_in(&mut self, ws: &mut JointWorkspace) -> Result<&Calibration, ControllerError> {
        if !matches!(self.phase, Phase::Solving { .. }) {
            return Err(ControllerError::NotReady);
        }
        let r = self.proc.finish_in(ws);
        self.solved(r)?;
        self.calibration.as_ref().ok_or(ControllerError::NotReady)
    }

    fn solved(&mut self, r: Result<Calibration, ProcedureError>) -> Result<(), ControllerError> {
        match r {
            Ok(cal) => {
                self.calibration = Some(cal);
                self.phase = if self.cfg.fine_align_s > 0.0 {
                    let site = self.proc.config().site;
                    // In the calibration's frame, so that the attitude keeps its frame.
                    let mut align = self.cfg.align;
                    align.frame = cal.attitude.frame();
                    match FineAlignment::new(&site, &align, &cal.attitude, 0.0, 0.0) {
                        Ok(f) => {
                            self.fine = Some(f);
                            Phase::FineAligning { elapsed_s: 0.0 }
                        }
                        Err(e) => return Err(self.fail(ControllerError::Align(e))),
                    }
                } else {
                    Phase::Done
                };
                Ok(())
            }
            Err(e) => Err(self.fail(e.into())),
        }
    }

    fn fail(&mut self, e: ControllerError) -> ControllerError {
        self.phase = Phase::Failed(e);
        e
    }

    /// Feeds one sample: increments `dtheta_rad` \[rad\], `dv_m_s` \[m/s\] (sensor axes) over
    /// `dt_s`, ending at `t_s`. Returns what the sample caused (a command for the device among
    /// the events) and what became of it.
    ///
    /// Errors (the session then fails, and every later call returns the same error): a bad
    /// sample ([`ControllerError::Sample`]), and every failure of the session
    /// ([`ControllerError`]).
    pub fn step(&mut self, s: &ImuSample) -> Result<StepOutput, ControllerError> {
        if let Phase::Failed(e) = self.phase {
            return Err(e);
        }
        let index = self.samples;
        if let Err(source) = crate::filters::check_sample(index, s.dt_s, &s.dtheta_rad, &s.dv_m_s) {
            return Err(self.fail(ControllerError::Sample { index, source }));
        }
        if !s.t_s.is_finite() {
            let source = crate::filters::FilterError::NonFinite { sample: index };
            return Err(self.fail(ControllerError::Sample { index, source }));
        }
        self.samples += 1;
        let gap_s = self.t_prev_s.map_or(0.0, |t| s.t_s - s.dt_s - t);
        self.t_prev_s = Some(s.t_s);
        let gap = gap_s > self.cfg.max_gap_s;
        match self.step_inner(s, gap, gap_s) {
            Ok(out) => Ok(out),
            Err(e) => Err(self.fail(e)),
        }
    }

    fn between(&mut self, s: &ImuSample, event: Option<Event>, moving: bool) -> StepOutput {
        // Checked in `step`: the integrator accepts every sample that got here.
        let _ = self.turn.push_increments(s.dt_s, &s.dtheta_rad, &s.dv_m_s);
        let q = self.proc.config().q_sensor_from_platform;
        self.swept_p += q.transpose() * s.dtheta_rad;
        self.swept_s += s.dt_s;
        StepOutput {
            event,
            role: SampleRole::Between,
            segment: self.segment,
            moving,
        }
    }

    /// The disturbance a sample shows, if any (and the running mean of the specific force
    /// moves on).
    fn disturbance(&mut self, s: &ImuSample) -> Option<Disturbance> {
        let f = s.dv_m_s / s.dt_s;
        let mean = *self.force_mean.get_or_insert(f);
        let a = (s.dt_s / FORCE_MEAN_TAU_S).min(1.0);
        self.force_mean = Some(mean + (f - mean) * a);
        if s.dtheta_rad.norm() / s.dt_s > self.cfg.motion_rate_rad_s {
            Some(Disturbance::Rate)
        } else if (f - mean).norm() > self.cfg.bump_force_m_s2 {
            Some(Disturbance::Force)
        } else {
            None
        }
    }

    fn moving(&self, s: &ImuSample) -> bool {
        s.dtheta_rad.norm() / s.dt_s > self.cfg.motion_rate_rad_s
    }

    /// The angle turned about platform axis `mv.axis` since the last window closed, with the
    /// last position's rate (Earth rate and gyro bias) over that time taken out \[rad\]: about
    /// the turn axis that rate does not change as the table turns.
    fn swept_rad(&self, mv: &Move) -> f64 {
        let q = self.proc.config().q_sensor_from_platform;
        let a = mv.axis.index();
        self.swept_p[a] - (q.transpose() * self.last_rate_s)[a] * self.swept_s
    }

    fn settling() -> Phase {
        Phase::Settling {
            quiet_s: 0.0,
            waited_s: 0.0,
        }
    }

    fn target(&self) -> PositionTag {
        self.plan
            .position(self.k)
            .map_or(PositionTag::new(crate::procedure::Series::One, 0), |p| p.0)
    }

    fn step_inner(
        &mut self,
        s: &ImuSample,
        gap: bool,
        gap_s: f64,
    ) -> Result<StepOutput, ControllerError> {
        let ack = self.ack.take();
        match self.phase {
            Phase::Settling {
                mut quiet_s,
                mut waited_s,
            } => {
                let position = self.target();
                let disturbed = self.disturbance(s).is_some() || gap;
                quiet_s = if disturbed { 0.0 } else { quiet_s + s.dt_s };
                waited_s += s.dt_s;
                if waited_s > self.cfg.settle_timeout_s {
                    return Err(ControllerError::NotSettled { position, waited_s });
                }
                let moving = self.moving(s);
                if quiet_s >= self.cfg.settle_s * (1.0 - 1e-9) {
                    self.phase = Phase::Averaging;
                    Ok(self.between(s, Some(Event::Settled { position }), moving))
                } else {
                    self.phase = Phase::Settling { quiet_s, waited_s };
                    Ok(self.between(s, None, moving))
                }
            }
            Phase::Averaging => self.average(s, gap),
            Phase::CommandDue {
                mv,
                angle_rad,
                attempt,
            } => {
                self.phase = Phase::Commanded {
                    mv,
                    attempt,
                    waited_s: 0.0,
                };
                self.encoder_rad = None;
                let event = Event::Command {
                    command: Command::Turn {
                        axis: mv.axis,
                        angle_rad,
                    },
                    target: self.target(),
                    attempt,
                };
                Ok(self.between(s, Some(event), false))
            }
            Phase::Commanded {
                mv,
                attempt,
                mut waited_s,
            } => {
                if gap {
                    return Err(self.gap_error(s, gap_s));
                }
                let target = self.target();
                if self.moving(s) {
                    self.phase = Phase::Turning {
                        mv,
                        attempt,
                        elapsed_s: 0.0,
                        still_s: 0.0,
                    };
                    return Ok(self.between(s, Some(Event::TurnStarted { target }), true));
                }
                waited_s += s.dt_s;
                let done_ack = matches!(ack, Some(Ack::TurnDone { .. }));
                if done_ack || waited_s >= self.cfg.start_timeout_s {
                    let out = self.between(s, None, false);
                    if attempt > self.cfg.turn_retries {
                        return Err(ControllerError::DeviceNotMoving {
                            target,
                            attempts: attempt,
                            waited_s,
                        });
                    }
                    let measured_rad = self.swept_rad(&mv);
                    return Ok(self.reject(out, mv, attempt, TurnFault::NoMotion, measured_rad));
                }
                self.phase = Phase::Commanded {
                    mv,
                    attempt,
                    waited_s,
                };
                Ok(self.between(s, None, false))
            }
            Phase::Turning {
                mv,
                attempt,
                mut elapsed_s,
                mut still_s,
            } => {
                if gap {
                    return Err(self.gap_error(s, gap_s));
                }
                if let Some(Ack::TurnDone { encoder_angle_rad }) = ack {
                    self.encoder_rad = encoder_angle_rad;
                }
                let target = self.target();
                let moving = self.moving(s);
                elapsed_s += s.dt_s;
                still_s = if moving { 0.0 } else { still_s + s.dt_s };
                let out = self.between(s, None, moving);
                if elapsed_s > self.cfg.max_turn_s {
                    return Err(ControllerError::TurnTimeout { target, elapsed_s });
                }
                if still_s < self.cfg.still_s {
                    self.phase = Phase::Turning {
                        mv,
                        attempt,
                        elapsed_s,
                        still_s,
                    };
                    return Ok(out);
                }
                let measured_rad = self.swept_rad(&mv);
                let err = measured_rad - mv.angle_rad;
                let fault = if err.abs() <= self.cfg.turn_tol_rad {
                    None
                } else if measured_rad * mv.angle_rad < 0.0 {
                    Some(TurnFault::WrongDirection)
                } else {
                    Some(TurnFault::WrongAngle)
                };
                match fault {
                    None => {
                        self.phase = Self::settling();
                        self.force_mean = None;
                        Ok(StepOutput {
                            event: Some(Event::TurnEnded {
                                target,
                                commanded_rad: mv.angle_rad,
                                measured_rad,
                                encoder_rad: self.encoder_rad,
                            }),
                            ..out
                        })
                    }
                    Some(fault) if attempt > self.cfg.turn_retries => {
                        Err(ControllerError::TurnFailed {
                            target,
                            fault,
                            commanded_rad: mv.angle_rad,
                            measured_rad,
                            attempts: attempt,
                        })
                    }
                    Some(fault) => Ok(self.reject(out, mv, attempt, fault, measured_rad)),
                }
            }
            Phase::Solving { announced } => {
                if !announced {
                    self.phase = Phase::Solving { announced: true };
                    return Ok(self.between(s, Some(Event::ReadyToSolve), false));
                }
                if self.cfg.solve_in_step {
                    let r = self.proc.finish();
                    self.solved(r)?;
                    let event = if self.fine.is_some() {
                        Event::Solved
                    } else {
                        Event::Done
                    };
                    return Ok(self.between(s, Some(event), false));
                }
                Ok(self.between(s, None, false))
            }
            Phase::FineAligning { mut elapsed_s } => {
                if gap {
                    return Err(self.gap_error(s, gap_s));
                }
                let (dtheta, dv) = self.corrected(s);
                if let Some(f) = self.fine.as_mut() {
                    f.push(s.dt_s, &dtheta, &dv)
                        .map_err(ControllerError::Align)?;
                }
                elapsed_s += s.dt_s;
                if elapsed_s >= self.cfg.fine_align_s * (1.0 - 1e-9) {
                    self.phase = Phase::Done;
                    return Ok(self.between(s, Some(Event::Done), false));
                }
                self.phase = Phase::FineAligning { elapsed_s };
                Ok(self.between(s, None, false))
            }
            Phase::Done => Ok(self.between(s, None, false)),
            Phase::Failed(e) => Err(e),
        }
    }

    /// A rejected turn: the retry of the rest of the move goes out with the next sample.
    fn reject(
        &mut self,
        out: StepOutput,
        mv: Move,
        attempt: u8,
        fault: TurnFault,
        measured_rad: f64,
    ) -> StepOutput {
        // A table that did not move is sent the whole move again, one that went wrong the
        // rest of it: the gyros measured where it is.
        let angle_rad = match fault {
            TurnFault::NoMotion => mv.angle_rad,
            _ => mv.angle_rad - measured_rad,
        };
        self.phase = Phase::CommandDue {
            mv,
            angle_rad,
            attempt: attempt + 1,
        };
        StepOutput {
            event: Some(Event::TurnRejected {
                target: self.target(),
                fault,
                commanded_rad: mv.angle_rad,
                measured_rad,
            }),
            ..out
        }
    }

    fn gap_error(&self, s: &ImuSample, gap_s: f64) -> ControllerError {
        ControllerError::SampleGap {
            state: self.state(),
            t_s: s.t_s,
            gap_s,
        }
    }

    /// The increments corrected with the calibration (fine alignment).
    fn corrected(&self, s: &ImuSample) -> (Vector3<f64>, Vector3<f64>) {
        let Some(cal) = &self.calibration else {
            return (s.dtheta_rad, s.dv_m_s);
        };
        let mut dtheta = s.dtheta_rad;
        let mut dv = s.dv_m_s;
        for j in 0..3 {
            dtheta[j] -= cal.gyro_bias_rad_s[j].correction() * s.dt_s;
            dv[j] = (dv[j] - cal.accel_bias_m_s2[j].correction() * s.dt_s)
                / (1.0 + cal.accel_scale[j].correction());
        }
        (dtheta, dv)
    }

    /// One sample of an averaging window: averaged, or the window dropped on a disturbance.
    fn average(&mut self, s: &ImuSample, gap: bool) -> Result<StepOutput, ControllerError> {
        let position = self.target();
        let disturbance = if gap {
            let _ = self.disturbance(s);
            Some(Disturbance::Gap)
        } else {
            self.disturbance(s)
        };
        if let Some(reason) = disturbance {
            let opened = self.averager.samples() > 0;
            let dropped = self.segment;
            if opened {
                // The window's samples become turn samples, as on the offline path when its
                // segment has no position.
                self.turn = self.shadow;
                self.averager.reset();
                self.segment += 1;
            }
            if self.restarts >= self.cfg.max_restarts {
                return Err(ControllerError::TooManyDisturbances {
                    position,
                    restarts: self.restarts,
                    last: reason,
                });
            }
            self.restarts += 1;
            self.phase = Self::settling();
            let moving = self.moving(s);
            let event = Event::DwellRestarted {
                position,
                segment: opened.then_some(dropped),
                reason,
                restarts: self.restarts,
            };
            return Ok(self.between(s, Some(event), moving));
        }
        if self.averager.samples() == 0 {
            // Open the window: the turn so far goes with its reading (`calibrate_with_table`).
            self.captured = self.turn.turn();
            self.shadow = self.turn;
            self.turn.reset();
            self.segment += 1;
        }
        let bad = |source| ControllerError::Sample {
            index: self.samples - 1,
            source,
        };
        self.averager
            .push(s.t_s, s.dt_s, &s.dtheta_rad, &s.dv_m_s)
            .map_err(bad)?;
        self.shadow
            .push_increments(s.dt_s, &s.dtheta_rad, &s.dv_m_s)
            .map_err(bad)?;
        let mut out = StepOutput {
            event: None,
            role: SampleRole::Averaged(position),
            segment: self.segment,
            moving: false,
        };
        if self.averager.duration_s() >= self.cfg.dwell_s * (1.0 - 1e-9) {
            let r = self
                .averager
                .reading()
                .map_err(|source| ControllerError::Sample {
                    index: self.samples - 1,
                    source,
                })?;
            let turn = (self.k > 0).then_some(&self.captured);
            self.proc.feed_with_turn(position, &r, turn)?;
            out.event = Some(Event::PositionDone {
                position,
                duration_s: r.duration_s,
                samples: r.samples,
            });
            self.averager.reset();
            self.segment += 1;
            self.restarts = 0;
            self.last_rate_s = r.rate_rad_s;
            self.swept_p = Vector3::zeros();
            self.swept_s = 0.0;
            self.k += 1;
            self.phase = match self.plan.position(self.k) {
                None => Phase::Solving { announced: false },
                Some((_, None)) => {
                    self.force_mean = None;
                    Self::settling()
                }
                Some((_, Some(mv))) => Phase::CommandDue {
                    mv,
                    angle_rad: mv.angle_rad,
                    attempt: 1,
                },
            };
        }
        Ok(out)
    }
}
