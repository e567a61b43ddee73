//! The options of the [`Controller`](super::Controller) and the session plan it derives from
//! the procedure's options: which position comes after which, and the move between them.

use crate::align::{AlignConfig, AlignMethod};
use crate::frame::LocalFrame;
use crate::platform::PlatformAxis;
use crate::procedure::{PositionTag, ProcedureConfig, Reposition, Series, MAX_POSITIONS};
use crate::two_vector::TwoVectorConfig;
use crate::units::DEG;

use super::ControllerError;

/// The largest number of positions of a session: three series of [`MAX_POSITIONS`].
pub const MAX_SESSION_POSITIONS: usize = 3 * MAX_POSITIONS;

/// Options of the controller: how long to dwell, what counts as motion, the timeouts and the
/// tolerances of the turn check. The defaults suit a navigation- or tactical-grade IMU at
/// 50–1000 Hz on a laboratory rate table.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct ControllerConfig {
    /// Averaging time of every position \[s\] (Σ dt of the averaged samples). Default 60 s (the
    /// paper's dwell).
    pub dwell_s: f64,
    /// Quiet time before averaging starts \[s\]: after a turn, after a disturbance, and at the
    /// start of the session. Default 2 s.
    pub settle_s: f64,
    /// A sample whose angular rate |Δθ/dt| exceeds this is motion \[rad/s\]: the start of a turn,
    /// or a disturbance of a dwell. Default 0.2 deg/s (50 times the Earth rate, 12σ of the
    /// per-sample noise of a 0.1 deg/√h gyro at 100 Hz, far below a turn).
    pub motion_rate_rad_s: f64,
    /// A sample whose specific force differs from its recent mean (time constant 1 s) by more
    /// than this is a disturbance \[m/s²\] (a bump). Default 0.3 m/s².
    pub bump_force_m_s2: f64,
    /// A turn has ended after this long without motion \[s\]. Default 0.5 s.
    pub still_s: f64,
    /// A device that has not started to move this long after a command has missed it \[s\].
    /// Default 5 s.
    pub start_timeout_s: f64,
    /// The longest turn \[s\]: motion that lasts longer is [`ControllerError::TurnTimeout`].
    /// Default 120 s.
    pub max_turn_s: f64,
    /// The longest wait for a quiet base before a position \[s\]. Default 300 s.
    pub settle_timeout_s: f64,
    /// A turn is accepted when its gyro-measured angle (Earth rotation taken out) is within
    /// this of the commanded one \[rad\]. Default 1° (a gyro scale error of 1000 ppm turns the
    /// repositioning by 0.18°; a missed step of a stepper table is several degrees).
    pub turn_tol_rad: f64,
    /// Retries of a turn that did not happen or went wrong. Default 1.
    pub turn_retries: u8,
    /// Restarts of one position's dwell after disturbances. Default 3.
    pub max_restarts: u8,
    /// A gap in the time stamps longer than this (beyond the sample's own `dt_s`) breaks the
    /// dwell or the turn it falls in \[s\] (a power cut, lost samples). Default 0.1 s.
    pub max_gap_s: f64,
    /// The moves between series 1 and 2 and between series 2 and 3 (the paper's: π about OZ,
    /// then no motion). Where the procedure ties the series
    /// ([`ProcedureConfig::reposition`]), the two must agree.
    pub reposition: [Reposition; 2],
    /// Whether the calibration is solved inside [`step`](super::Controller::step) on the
    /// sample after the last position (default `true`; the `Joint` model then needs its
    /// ~150 kB workspace on the stack). `false`: the caller calls
    /// [`solve_in`](super::Controller::solve_in) with a workspace of its own.
    pub solve_in_step: bool,
    /// Kalman fine alignment on the last position after the calibration \[s\] (0: none).
    /// Default 0.
    pub fine_align_s: f64,
    /// The fine alignment's sensor model and tuning (its `frame` is not used: the fine
    /// alignment runs in the procedure's output frame, the calibration's).
    pub align: AlignConfig,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        ControllerConfig {
            dwell_s: 60.0,
            settle_s: 2.0,
            motion_rate_rad_s: 0.2 * DEG,
            bump_force_m_s2: 0.3,
            still_s: 0.5,
            start_timeout_s: 5.0,
            max_turn_s: 120.0,
            settle_timeout_s: 300.0,
            turn_tol_rad: 1.0 * DEG,
            turn_retries: 1,
            max_restarts: 3,
            max_gap_s: 0.1,
            reposition: PAPER_REPOSITION,
            solve_in_step: true,
            fine_align_s: 0.0,
            align: AlignConfig::default(),
        }
    }
}

impl ControllerConfig {
    /// The options of a controller that has not been configured
    /// ([`Controller::unconfigured`](super::Controller::unconfigured)): placeholders that are
    /// not valid options (every number 0), built in `const` context; never used to compute.
    pub(crate) const UNCONFIGURED: ControllerConfig = ControllerConfig {
        dwell_s: 0.0,
        settle_s: 0.0,
        motion_rate_rad_s: 0.0,
        bump_force_m_s2: 0.0,
        still_s: 0.0,
        start_timeout_s: 0.0,
        max_turn_s: 0.0,
        settle_timeout_s: 0.0,
        turn_tol_rad: 0.0,
        turn_retries: 0,
        max_restarts: 0,
        max_gap_s: 0.0,
        reposition: [NO_REPOSITION; 2],
        solve_in_step: false,
        fine_align_s: 0.0,
        align: AlignConfig {
            method: AlignMethod::TwoVector,
            frame: LocalFrame::Onhe,
            coarse_s: 0.0,
            min_fine_s: 0.0,
            min_two_vector_s: 0.0,
            update_interval_s: 0.0,
            gyro_arw_rad_sqrt_s: 0.0,
            accel_vrw_m_s_sqrt_s: 0.0,
            gyro_bias_sigma_rad_s: 0.0,
            accel_bias_sigma_m_s2: 0.0,
            gyro_bias_rw_rad_s_sqrt_s: 0.0,
            accel_bias_rw_m_s2_sqrt_s: 0.0,
            initial_tilt_sigma_rad: 0.0,
            initial_heading_sigma_rad: 0.0,
            zero_velocity_sigma_m_s: 0.0,
            max_dt_s: 0.0,
            max_rate_rad_s: 0.0,
            max_specific_force_m_s2: 0.0,
            max_gravity_deviation_m_s2: 0.0,
            max_velocity_residual_m_s: 0.0,
            max_velocity_m_s: 0.0,
            two_vector: TwoVectorConfig { min_angle_rad: 0.0 },
        },
    };
}

/// No move (the placeholder of [`ControllerConfig::UNCONFIGURED`]).
const NO_REPOSITION: Reposition = Reposition {
    axis: PlatformAxis::X,
    angle_rad: 0.0,
};

/// The paper's moves between the series: π about OZ (OX from south to north), then none.
pub const PAPER_REPOSITION: [Reposition; 2] = [
    Reposition {
        axis: PlatformAxis::Z,
        angle_rad: core::f64::consts::PI,
    },
    Reposition {
        axis: PlatformAxis::Z,
        angle_rad: 0.0,
    },
];

impl ControllerConfig {
    /// Checks every option against the procedure's: the error names the first field out of
    /// range ([`ControllerError::InvalidConfig`]).
    pub fn validate(&self, proc: &ProcedureConfig) -> Result<(), ControllerError> {
        let bad = |what, value| Err(ControllerError::InvalidConfig { what, value });
        for (what, v) in [
            ("dwell_s", self.dwell_s),
            ("motion_rate_rad_s", self.motion_rate_rad_s),
            ("bump_force_m_s2", self.bump_force_m_s2),
            ("still_s", self.still_s),
            ("start_timeout_s", self.start_timeout_s),
            ("max_turn_s", self.max_turn_s),
            ("settle_timeout_s", self.settle_timeout_s),
            ("turn_tol_rad", self.turn_tol_rad),
            ("max_gap_s", self.max_gap_s),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(what, v);
            }
        }
        for (what, v) in [
            ("settle_s", self.settle_s),
            ("fine_align_s", self.fine_align_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(what, v);
            }
        }
        if self.settle_s >= self.settle_timeout_s {
            return bad("settle_s (not below settle_timeout_s)", self.settle_s);
        }
        for (k, r) in self.reposition.iter().enumerate() {
            if !r.angle_rad.is_finite() {
                return bad("reposition.angle_rad", r.angle_rad);
            }
            if let Some(p) = proc.reposition[k] {
                if p != *r {
                    return bad("reposition (differs from the procedure's; index)", k as f64);
                }
            }
        }
        if self.fine_align_s > 0.0 {
            self.align
                .validate()
                .map_err(|_| ControllerError::InvalidConfig {
                    what: "align",
                    value: f64::NAN,
                })?;
        }
        Ok(())
    }
}

/// A move of the rotary device: `angle_rad` about platform axis `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The platform axis.
    pub axis: PlatformAxis,
    /// The angle \[rad\], right-handed about the axis.
    pub angle_rad: f64,
}

/// The positions of a session in order, and the move before each (from the procedure's
/// series, their n and δ, series 3 and the repositioning of the controller's options). No
/// storage: every entry is computed from the options.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SessionPlan {
    proc: ProcedureConfig,
    reposition: [Reposition; 2],
}

impl SessionPlan {
    /// The plan of `proc` with the moves between series `reposition`.
    ///
    /// `const` (the plan of [`Controller::unconfigured`](super::Controller::unconfigured) is
    /// built in a `static` initialiser).
    pub const fn new(proc: &ProcedureConfig, reposition: [Reposition; 2]) -> Self {
        SessionPlan {
            proc: *proc,
            reposition,
        }
    }

    fn series_run(&self) -> usize {
        if self.proc.series3 {
            3
        } else {
            2
        }
    }

    /// The number of positions.
    pub fn len(&self) -> usize {
        (0..self.series_run())
            .filter_map(Series::from_index)
            .map(|s| self.proc.turns_in(s).n_turns + 1)
            .sum()
    }

    /// Always `false`: a session has at least two series of two positions.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Position `k` of the session (0-based) and the move that reaches it from position
    /// `k − 1` (`None` for the first position and for a move of angle 0). `None` past the end.
    pub fn position(&self, k: usize) -> Option<(PositionTag, Option<Move>)> {
        let mut first = 0;
        for s in 0..self.series_run() {
            let series = Series::from_index(s)?;
            let turns = self.proc.turns_in(series);
            if k <= first + turns.n_turns {
                let index = k - first;
                let mv = if index > 0 {
                    Some(Move {
                        axis: series.turn_axis(),
                        angle_rad: turns.delta_rad,
                    })
                } else if s > 0 {
                    let r = self.reposition[s - 1];
                    (r.angle_rad != 0.0).then_some(Move {
                        axis: r.axis,
                        angle_rad: r.angle_rad,
                    })
                } else {
                    None
                };
                return Some((PositionTag::new(series, index), mv));
            }
            first += turns.n_turns + 1;
        }
        None
    }
}
