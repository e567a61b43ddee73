//! A small exact rig for the controller's tests (each test binary includes it): a perfect
//! table turning at 10 deg/s about the commanded platform axis (Q = I) under a perfect IMU with
//! constant biases, sampled at 100 Hz. Written here, not taken from sins-rig, so that the
//! controller in sins-core is tested without the crate built on it.

use nalgebra::{Matrix3, Rotation3, Vector3};
use sins_core::controller::Command;
use sins_core::prelude::*;
use sins_core::procedure::ProcedureConfig;

/// The sample interval \[s\].
pub const DT: f64 = 0.01;

/// The rig's state: the attitude, the local vectors, the biases and the turn in progress.
pub struct Rig {
    /// C_sensor←local.
    pub c: Matrix3<f64>,
    /// The Earth rate in the local frame \[rad/s\].
    pub w_n: Vector3<f64>,
    /// The specific force of the site in the local frame \[m/s²\].
    pub g_n: Vector3<f64>,
    /// The gyro bias \[rad/s\].
    pub bias_w: Vector3<f64>,
    /// The accelerometer bias \[m/s²\].
    pub bias_a: Vector3<f64>,
    /// The turn in progress: its unit axis (signed) and the angle left \[rad\].
    pub turn: Option<(Vector3<f64>, f64)>,
    /// Turns that never end (a table that never stops).
    pub endless_turns: bool,
    /// Samples given so far.
    pub k: u64,
}

impl Rig {
    /// Heading −90° at `cfg.site`, biases 0.01 deg/h and 200 µg per axis.
    pub fn new(cfg: &ProcedureConfig) -> Self {
        Rig {
            c: Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm(),
            w_n: cfg.site.earth_rate(LocalFrame::Onhe),
            g_n: cfg.site.specific_force(LocalFrame::Onhe),
            bias_w: Vector3::new(0.01, -0.01, 0.01) * DEG_PER_HOUR,
            bias_a: Vector3::new(2e-4, 2e-4, -2e-4) * G0,
            turn: None,
            endless_turns: false,
            k: 0,
        }
    }

    /// Starts the commanded turn.
    pub fn command(&mut self, c: Command) {
        let Command::Turn { axis, angle_rad } = c;
        let u = Vector3::ith(axis.index(), 1.0) * angle_rad.signum();
        self.turn = Some((u, angle_rad.abs()));
    }

    /// The next sample (the turn advanced by one interval).
    pub fn sample(&mut self) -> ImuSample {
        self.k += 1;
        let mut dtheta = (self.c * self.w_n + self.bias_w) * DT;
        if let Some((u, left)) = self.turn.as_mut() {
            let step = (10.0 * DEG * DT).min(*left);
            self.c = Rotation3::new(*u * step).matrix().transpose() * self.c;
            dtheta += *u * step;
            if !self.endless_turns {
                *left -= step;
            }
            if *left <= 0.0 {
                self.turn = None;
            }
        }
        ImuSample {
            t_s: self.k as f64 * DT,
            dt_s: DT,
            dtheta_rad: dtheta,
            dv_m_s: (self.c * self.g_n + self.bias_a) * DT,
        }
    }
}
