//! The recorded session and the report, shared by the firmware (`src/main.rs`, `no_std`,
//! sins-core on `libm`) and the host check (`crates/sins-rig/tests/embedded_stream.rs`, which
//! includes this file with `#[path]`), so both run exactly the same code on the same samples.
//!
//! The stream (`data/session.bin`, little-endian): a header — magic `SINSEMB1`, `u32` sample
//! count, `u32` record size (40), then the IMU's datasheet for the procedure as
//! [`CONFIG_VALUES`] `f64`s ([`config_values`]: priors, noise, quantization; NaN for "none") —
//! then one 40-byte record per sample: `t_s`
//! (`f64`), `dt_s`, Δθ x y z \[rad\], Δv x y z \[m/s\] (`f32` each: the increments are stored in
//! single precision to keep the stream small; both sides widen the same `f32`s to `f64`, so
//! they see the same samples), and a `u32` of flags: [`FLAG_COMMAND`] (the recording's
//! controller sent a command after this sample), [`FLAG_ACK`] (the device reported the turn
//! done with this sample).

use core::fmt::{self, Write};

use nalgebra::Vector3;
use sins_core::controller::{
    Ack, Controller, ControllerConfig, ControllerError, State, StepOutput,
};
use sins_core::procedure::{
    Calibration, Estimate, JointWorkspace, ObservationModel, Priors, ProcedureConfig, SensorNoise,
    TablePrior, TriadNoise,
};
use sins_core::sample::ImuSample;

/// The stream's magic bytes.
pub const MAGIC: &[u8; 8] = b"SINSEMB1";
/// Number of the datasheet's values in the header.
pub const CONFIG_VALUES: usize = 21;
/// Size of the header \[bytes\].
pub const HEADER_BYTES: usize = 16 + 8 * CONFIG_VALUES;
/// Size of one sample's record \[bytes\].
pub const RECORD_BYTES: usize = 40;
/// The recording's controller sent a command after this sample.
pub const FLAG_COMMAND: u32 = 1;
/// The device reported the commanded turn done with this sample.
pub const FLAG_ACK: u32 = 2;

/// Averaging time of every position \[s\]: the paper's 60 s compressed to keep the stream
/// under 1 MB.
pub const DWELL_S: f64 = 3.0;
/// Quiet time before each position \[s\].
pub const SETTLE_S: f64 = 1.0;

/// What is wrong with a stream.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StreamError {
    /// Not a stream: the magic bytes are wrong.
    Magic,
    /// The record size is not [`RECORD_BYTES`].
    RecordSize(u32),
    /// The stream is shorter than its header says.
    Truncated {
        /// Bytes expected.
        expected: usize,
        /// Bytes present.
        actual: usize,
    },
}

impl fmt::Display for StreamError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StreamError::Magic => write!(f, "not a session stream (magic)"),
            StreamError::RecordSize(n) => write!(f, "record size {n}, expected {RECORD_BYTES}"),
            StreamError::Truncated { expected, actual } => {
                write!(
                    f,
                    "stream truncated: {actual} bytes, header says {expected}"
                )
            }
        }
    }
}

/// One recorded sample with the recording's flags.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Recorded {
    /// The sample.
    pub sample: ImuSample,
    /// [`FLAG_COMMAND`], [`FLAG_ACK`].
    pub flags: u32,
}

impl Recorded {
    /// The device's acknowledgement to hand to the controller before stepping this sample.
    pub fn ack(&self) -> Option<Ack> {
        (self.flags & FLAG_ACK != 0).then_some(Ack::TurnDone {
            encoder_angle_rad: None,
        })
    }

    /// Whether the recording's controller sent a command after this sample.
    pub fn commanded(&self) -> bool {
        self.flags & FLAG_COMMAND != 0
    }
}

/// A parsed view of a stream.
#[derive(Debug, Clone, Copy)]
pub struct Stream<'a> {
    config: [f64; CONFIG_VALUES],
    records: &'a [u8],
    len: usize,
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}

fn f32_at(b: &[u8], at: usize) -> f64 {
    f64::from(f32::from_bits(u32_at(b, at)))
}

fn f64_at(b: &[u8], at: usize) -> f64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[at..at + 8]);
    f64::from_le_bytes(a)
}

impl<'a> Stream<'a> {
    /// Checks the header and the length.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, StreamError> {
        if bytes.len() < HEADER_BYTES || &bytes[..8] != MAGIC {
            return Err(StreamError::Magic);
        }
        let len = u32_at(bytes, 8) as usize;
        let rec = u32_at(bytes, 12);
        if rec as usize != RECORD_BYTES {
            return Err(StreamError::RecordSize(rec));
        }
        let expected = HEADER_BYTES + len * RECORD_BYTES;
        if bytes.len() != expected {
            return Err(StreamError::Truncated {
                expected,
                actual: bytes.len(),
            });
        }
        let mut config = [0.0; CONFIG_VALUES];
        for (i, c) in config.iter_mut().enumerate() {
            *c = f64_at(bytes, 16 + 8 * i);
        }
        Ok(Stream {
            config,
            records: &bytes[HEADER_BYTES..],
            len,
        })
    }

    /// The datasheet's values of the header ([`config_values`]).
    pub fn config(&self) -> &[f64; CONFIG_VALUES] {
        &self.config
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether the stream has no sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The k-th sample (`None` past the end).
    pub fn get(&self, k: usize) -> Option<Recorded> {
        if k >= self.len {
            return None;
        }
        Some(decode(
            &self.records[k * RECORD_BYTES..(k + 1) * RECORD_BYTES],
        ))
    }
}

/// Decodes one record (`r` is [`RECORD_BYTES`] long).
pub fn decode(r: &[u8]) -> Recorded {
    Recorded {
        sample: ImuSample {
            t_s: f64_at(r, 0),
            dt_s: f32_at(r, 8),
            dtheta_rad: Vector3::new(f32_at(r, 12), f32_at(r, 16), f32_at(r, 20)),
            dv_m_s: Vector3::new(f32_at(r, 24), f32_at(r, 28), f32_at(r, 32)),
        },
        flags: u32_at(r, 36),
    }
}

/// Encodes one record (the host's generator).
pub fn encode(s: &ImuSample, flags: u32, out: &mut [u8; RECORD_BYTES]) {
    out[0..8].copy_from_slice(&s.t_s.to_le_bytes());
    let f = [
        s.dt_s,
        s.dtheta_rad.x,
        s.dtheta_rad.y,
        s.dtheta_rad.z,
        s.dv_m_s.x,
        s.dv_m_s.y,
        s.dv_m_s.z,
    ];
    for (i, v) in f.iter().enumerate() {
        out[8 + 4 * i..12 + 4 * i].copy_from_slice(&(*v as f32).to_le_bytes());
    }
    out[36..40].copy_from_slice(&flags.to_le_bytes());
}

fn opt(v: Option<f64>) -> f64 {
    v.unwrap_or(f64::NAN)
}

fn unopt(v: f64) -> Option<f64> {
    (!v.is_nan()).then_some(v)
}

/// The IMU's datasheet as the procedure takes it (priors, noise, quantization), as the
/// header's values: the firmware knows its IMU and table as the host's scenario does.
pub fn config_values(pc: &ProcedureConfig) -> [f64; CONFIG_VALUES] {
    let p = &pc.priors;
    let t = p.table;
    let n = &pc.noise;
    [
        opt(p.gyro_bias_rad_s),
        opt(p.gyro_scale),
        opt(p.gyro_misalignment_rad),
        opt(p.gyro_g_sensitivity_rad_s_per_m_s2),
        opt(p.accel_bias_m_s2),
        opt(p.accel_scale),
        opt(p.accel_misalignment_rad),
        opt(t.map(|t| t.per_turn_rad)),
        opt(t.map(|t| t.encoder_rad)),
        opt(t.map(|t| t.scale)),
        opt(t.map(|t| t.axis_rad)),
        n.gyro.white_density,
        n.gyro.gauss_markov_sigma,
        n.gyro.gauss_markov_tau_s,
        n.gyro.random_walk,
        n.accel.white_density,
        n.accel.gauss_markov_sigma,
        n.accel.gauss_markov_tau_s,
        n.accel.random_walk,
        pc.gyro_quantization_rad,
        pc.accel_quantization_m_s,
    ]
}

/// The procedure's options of the session: the paper's plan (60° N, n = 4, δ = π/8, the
/// repositioning π about OZ) with `model` and the datasheet `values` ([`config_values`]).
pub fn procedure_config(model: ObservationModel, v: &[f64; CONFIG_VALUES]) -> ProcedureConfig {
    let mut pc = ProcedureConfig::default();
    pc.model = model;
    let mut p = Priors::none();
    p.gyro_bias_rad_s = unopt(v[0]);
    p.gyro_scale = unopt(v[1]);
    p.gyro_misalignment_rad = unopt(v[2]);
    p.gyro_g_sensitivity_rad_s_per_m_s2 = unopt(v[3]);
    p.accel_bias_m_s2 = unopt(v[4]);
    p.accel_scale = unopt(v[5]);
    p.accel_misalignment_rad = unopt(v[6]);
    p.table = unopt(v[7]).map(|per_turn_rad| {
        let mut t = TablePrior::EXACT;
        t.per_turn_rad = per_turn_rad;
        t.encoder_rad = v[8];
        t.scale = v[9];
        t.axis_rad = v[10];
        t
    });
    pc.priors = p;
    let triad = |w: &[f64]| {
        let mut t = TriadNoise::white(w[0]);
        t.gauss_markov_sigma = w[1];
        t.gauss_markov_tau_s = w[2];
        t.random_walk = w[3];
        t
    };
    let mut n = SensorNoise::default();
    n.gyro = triad(&v[11..15]);
    n.accel = triad(&v[15..19]);
    pc.noise = n;
    pc.gyro_quantization_rad = v[19];
    pc.accel_quantization_m_s = v[20];
    pc
}

/// The controller's options: the compressed dwell; for the `Joint` model the solve is left to
/// the caller ([`Controller::solve_in`] with a workspace it owns, not ~150 kB on the stack),
/// the `Paper` model solves inside `step` (it needs no workspace).
pub fn controller_config(model: ObservationModel) -> ControllerConfig {
    let mut cc = ControllerConfig::default();
    cc.dwell_s = DWELL_S;
    cc.settle_s = SETTLE_S;
    cc.solve_in_step = model != ObservationModel::Joint;
    cc
}

/// One step, in a frame of its own (not inlined into the caller's: the peak stack is then
/// the step's, not the sum of everything inlined into one frame).
#[inline(never)]
fn step(ctl: &mut Controller, s: &ImuSample) -> Result<StepOutput, ControllerError> {
    ctl.step(s)
}

/// Makes `ctl` the session's controller, in place ([`Controller::configure`]: on the target
/// `ctl` is a `static` built `const` by [`Controller::unconfigured`], so no copy of the
/// controller or its procedure is built on the stack). Its own frame (not inlined), so that
/// the stack's peak while configuring is measured apart from the caller's.
#[inline(never)]
pub fn configure(
    ctl: &mut Controller,
    model: ObservationModel,
    config: &[f64; CONFIG_VALUES],
) -> Result<(), ControllerError> {
    ctl.configure(procedure_config(model, config), controller_config(model))
}

/// What stopped a run of the stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RunError {
    /// The controller failed.
    Controller(ControllerError),
    /// The controller's command (or its absence) differs from the recording's at this sample:
    /// the stream does not belong to this controller.
    CommandMismatch {
        /// Index of the sample.
        sample: usize,
    },
    /// The stream ended before the session.
    Unfinished {
        /// The controller's state then.
        state: State,
    },
    /// The controller waits for the solve and no workspace was given.
    NoWorkspace,
}

impl fmt::Display for RunError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            RunError::Controller(e) => write!(f, "controller: {e}"),
            RunError::CommandMismatch { sample } => {
                write!(f, "command differs from the recording at sample {sample}")
            }
            RunError::Unfinished { state } => {
                write!(f, "stream ended in state {}", state.as_str())
            }
            RunError::NoWorkspace => write!(f, "the Joint solve needs a workspace"),
        }
    }
}

/// Where in a run the meter is read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// Before a step.
    StepStart,
    /// After a step.
    StepEnd,
    /// Before the solve (`solve_in`, or the step it runs in).
    SolveStart,
    /// After the solve.
    SolveEnd,
}

/// What a run counted: samples stepped, commands sent, and the meter's readings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Outcome {
    /// Samples stepped.
    pub samples: u64,
    /// Commands sent.
    pub commands: u32,
    /// Σ of the meter over the steps (the solving step left out).
    pub step_total: u64,
    /// The largest meter reading of one step.
    pub step_max: u64,
    /// The meter over the solve (`solve_in`, or the step it ran in with `solve_in_step`).
    pub solve: u64,
}

/// Runs `ctl` on the stream one sample at a time, the recording's acknowledgements handed
/// over before their samples, every command checked against the recording; with the `Joint`
/// model the solve runs in `ws`. `meter` is read before and after every step and around the
/// solve, told which ([`Mark`]): an instruction counter on the target (which also takes the
/// stack's peak of the steps at [`Mark::SolveStart`]); anything monotonic on the host.
#[inline(never)]
pub fn drive(
    stream: &Stream<'_>,
    ctl: &mut Controller,
    mut ws: Option<&mut JointWorkspace>,
    mut meter: impl FnMut(Mark) -> u64,
) -> Result<Outcome, RunError> {
    let mut out = Outcome::default();
    let mut k = 0;
    while ctl.state() != State::Done {
        let solving = ctl.state() == State::Solving;
        if solving && !ctl.config().solve_in_step {
            let ws = ws.as_deref_mut().ok_or(RunError::NoWorkspace)?;
            let m0 = meter(Mark::SolveStart);
            ctl.solve_in(ws).map_err(RunError::Controller)?;
            out.solve = meter(Mark::SolveEnd).saturating_sub(m0);
            continue;
        }
        let Some(r) = stream.get(k) else {
            return Err(RunError::Unfinished { state: ctl.state() });
        };
        if let Some(a) = r.ack() {
            ctl.ack(a);
        }
        let (start, end) = if solving {
            (Mark::SolveStart, Mark::SolveEnd)
        } else {
            (Mark::StepStart, Mark::StepEnd)
        };
        let m0 = meter(start);
        let step = step(ctl, &r.sample).map_err(RunError::Controller)?;
        let m = meter(end).saturating_sub(m0);
        if solving {
            // The solve ran inside this step (`solve_in_step`).
            out.solve = m;
        } else {
            out.step_total += m;
            out.step_max = out.step_max.max(m);
        }
        out.samples += 1;
        let commanded = step.command().is_some();
        if commanded != r.commanded() {
            return Err(RunError::CommandMismatch { sample: k });
        }
        out.commands += u32::from(commanded);
        k += 1;
    }
    Ok(out)
}

fn line(w: &mut impl Write, name: &str, values: &[Estimate]) -> fmt::Result {
    write!(w, "{name}")?;
    for e in values {
        match e.value {
            // `{:e}` prints the shortest decimal that reads back to the same f64: equal text
            // is equal bits.
            Some(v) => write!(w, " {v:e}")?,
            None => write!(w, " none")?,
        }
    }
    writeln!(w)
}

/// The report both sides print: the calibration and the attitude, one quantity a line.
pub fn report(w: &mut impl Write, samples: u64, commands: u32, cal: &Calibration) -> fmt::Result {
    writeln!(w, "model {:?}", cal.model)?;
    writeln!(w, "samples {samples}")?;
    writeln!(w, "commands {commands}")?;
    line(w, "gyro_bias_rad_s", &cal.gyro_bias_rad_s)?;
    line(w, "accel_bias_m_s2", &cal.accel_bias_m_s2)?;
    line(w, "accel_scale", &cal.accel_scale)?;
    if cal.model == ObservationModel::Joint {
        line(w, "gyro_scale", &cal.gyro_scale)?;
        line(w, "gyro_misalignment_rad", &cal.gyro_misalignment_rad)?;
        line(w, "accel_misalignment_rad", &cal.accel_misalignment_rad)?;
    }
    let e = cal.euler;
    writeln!(
        w,
        "heading_pitch_roll_rad {:e} {:e} {:e}",
        e.heading_rad, e.pitch_rad, e.roll_rad
    )
}
