//! The controller's state as bytes, for a power cut: [`Controller::write_snapshot`] writes it
//! into a caller's buffer (flash, FRAM, a file), [`Controller::from_snapshot`] restores it. No
//! allocation, no `serde`: plain little-endian fields, so it works `no_std`.
//!
//! Layout (every integer little endian, every `f64` its IEEE bits):
//!
//! | bytes | content |
//! |---|---|
//! | 0–3 | magic `SNCS` |
//! | 4 | version ([`SNAPSHOT_VERSION`]) |
//! | 5–12 | fingerprint of the procedure's and the controller's options (FNV-1a 64 of their `Debug` text) |
//! | 13–16 | payload length L |
//! | 17 … 17 + L | payload: the state (phase, position, filters, sums, counters) and the reading and measured turn of every position fed so far |
//! | 17 + L … 25 + L | FNV-1a 64 of bytes 0 … 17 + L |
//!
//! The options are not stored (the firmware has them as constants): the restore takes them and
//! refuses a snapshot of other options ([`SnapshotError::ConfigMismatch`]). The procedure is
//! rebuilt by feeding its readings again, in order, so its state — and the session's result —
//! is the uninterrupted one bit for bit. A snapshot is taken in any state up to
//! [`State::Solving`]; after the solve the calibration is the session's result (store it) and
//! the fine alignment's filter is not written ([`SnapshotError::Unsupported`]).

use core::fmt;

use nalgebra::{Matrix3, Vector3};

use super::{Ack, Controller, ControllerConfig, ControllerError, Move, Phase, State};
use crate::filters::{MeasuredTurn, PositionAverager, PositionReading, TurnIntegrator};
use crate::platform::PlatformAxis;
use crate::procedure::ProcedureConfig;

/// The version of the snapshot's layout.
pub const SNAPSHOT_VERSION: u8 = 1;

const MAGIC: [u8; 4] = *b"SNCS";
const HEADER_BYTES: usize = 17;
const CHECKSUM_BYTES: usize = 8;

/// What a snapshot could not be written or read for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum SnapshotError {
    /// The buffer is too small for the snapshot.
    BufferTooSmall {
        /// Bytes the snapshot needs.
        needed: usize,
        /// Bytes the buffer has.
        got: usize,
    },
    /// The snapshot is shorter than its header says (cut off).
    Short {
        /// Bytes it should have (at least).
        needed: usize,
        /// Bytes it has.
        got: usize,
    },
    /// More bytes than the header says.
    TooLong {
        /// Bytes it should have.
        expected: usize,
        /// Bytes it has.
        got: usize,
    },
    /// Not a snapshot: the magic bytes are wrong.
    NotASnapshot,
    /// A layout version this code does not read.
    Version {
        /// The version found.
        found: u8,
    },
    /// The checksum does not match: the bytes were corrupted.
    Checksum,
    /// The snapshot was taken with other options than those given to the restore.
    ConfigMismatch,
    /// A field out of its range (a snapshot of a bug, not of corruption: the checksum held).
    Corrupt {
        /// The field.
        what: &'static str,
    },
    /// No snapshot is written in this state (after the solve, or a failed session).
    Unsupported {
        /// The state.
        state: State,
    },
}

impl fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SnapshotError::BufferTooSmall { needed, got } => {
                write!(f, "the snapshot needs {needed} bytes, the buffer has {got}")
            }
            SnapshotError::Short { needed, got } => {
                write!(f, "the snapshot is cut off: {got} bytes of {needed}")
            }
            SnapshotError::TooLong { expected, got } => {
                write!(
                    f,
                    "the snapshot has {got} bytes, its header says {expected}"
                )
            }
            SnapshotError::NotASnapshot => f.write_str("not a controller snapshot (magic)"),
            SnapshotError::Version { found } => write!(
                f,
                "snapshot version {found} (this code reads {SNAPSHOT_VERSION})"
            ),
            SnapshotError::Checksum => f.write_str("the snapshot's checksum does not match"),
            SnapshotError::ConfigMismatch => {
                f.write_str("the snapshot was taken with other options than those given")
            }
            SnapshotError::Corrupt { what } => write!(f, "the snapshot's {what} is out of range"),
            SnapshotError::Unsupported { state } => {
                write!(f, "no snapshot is written in state {}", state.as_str())
            }
        }
    }
}

impl core::error::Error for SnapshotError {}

/// FNV-1a, 64 bits: a checksum that any change of a single byte changes (every step is a
/// bijection of the state).
#[derive(Clone, Copy)]
struct Fnv(u64);

impl Fnv {
    const fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ u64::from(x)).wrapping_mul(0x0000_0100_0000_01b3);
        }
    }
}

impl fmt::Write for Fnv {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        self.bytes(s.as_bytes());
        Ok(())
    }
}

/// The fingerprint of the options: FNV-1a of their `Debug` text (every field, the `f64`s in
/// their shortest round-trip form).
fn fingerprint(proc: &ProcedureConfig, cfg: &ControllerConfig) -> u64 {
    let mut h = Fnv::new();
    // Writing into the hasher cannot fail.
    let _ = fmt::write(&mut h, format_args!("{proc:?}|{cfg:?}"));
    h.0
}

/// A writer that counts when it has no buffer.
struct Out<'a> {
    buf: Option<&'a mut [u8]>,
    pos: usize,
}

impl Out<'_> {
    fn bytes(&mut self, b: &[u8]) {
        if let Some(buf) = self.buf.as_deref_mut() {
            if let Some(dst) = buf.get_mut(self.pos..self.pos + b.len()) {
                dst.copy_from_slice(b);
            }
        }
        self.pos += b.len();
    }
    fn u8(&mut self, v: u8) {
        self.bytes(&[v]);
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.bytes(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.u64(v.to_bits());
    }
    fn opt_f64(&mut self, v: Option<f64>) {
        match v {
            Some(x) => {
                self.u8(1);
                self.f64(x);
            }
            None => self.u8(0),
        }
    }
    fn vec3(&mut self, v: &Vector3<f64>) {
        v.iter().for_each(|x| self.f64(*x));
    }
    fn mat3(&mut self, m: &Matrix3<f64>) {
        // Column-major, nalgebra's storage order.
        m.iter().for_each(|x| self.f64(*x));
    }
    fn mv(&mut self, m: &Move) {
        self.u8(m.axis.index() as u8);
        self.f64(m.angle_rad);
    }
    fn averager(&mut self, a: &PositionAverager) {
        self.vec3(&a.sum_dtheta);
        self.vec3(&a.sum_dv);
        self.f64(a.sum_dt);
        for m in [&a.samples, &a.batches] {
            self.u64(m.n);
            self.vec3(&m.mean_w);
            self.vec3(&m.m2_w);
            self.vec3(&m.mean_f);
            self.vec3(&m.m2_f);
        }
        self.vec3(&a.batch_dtheta);
        self.vec3(&a.batch_dv);
        self.f64(a.batch_dt);
        self.f64(a.t_start_s);
        self.f64(a.t_end_s);
    }
    fn integrator(&mut self, t: &TurnIntegrator) {
        self.mat3(&t.g);
        self.mat3(&t.m);
        t.w.iter().for_each(|m| self.mat3(m));
        t.v.iter().for_each(|m| self.mat3(m));
        self.vec3(&t.prev);
        self.f64(t.t_s);
        self.u64(t.samples);
    }
    fn turn(&mut self, t: &MeasuredTurn) {
        self.mat3(&t.rotation);
        self.f64(t.duration_s);
        self.mat3(&t.bias_sensitivity_s);
        t.scale_sensitivity_rad.iter().for_each(|m| self.mat3(m));
        t.g_sensitivity_m_s.iter().for_each(|m| self.mat3(m));
    }
    fn reading(&mut self, r: &PositionReading) {
        self.vec3(&r.rate_rad_s);
        self.vec3(&r.specific_force_m_s2);
        self.vec3(&r.rate_std_err_rad_s);
        self.vec3(&r.specific_force_std_err_m_s2);
        self.f64(r.duration_s);
        self.u64(r.samples);
        self.f64(r.t_start_s);
        self.f64(r.t_end_s);
    }
}

/// A reader of the payload (whose length the header checked).
struct In<'a> {
    b: &'a [u8],
    pos: usize,
}

impl In<'_> {
    fn take<const N: usize>(&mut self) -> Result<[u8; N], SnapshotError> {
        let s = self
            .b
            .get(self.pos..self.pos + N)
            .ok_or(SnapshotError::Corrupt {
                what: "payload length",
            })?;
        self.pos += N;
        let mut a = [0u8; N];
        a.copy_from_slice(s);
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8, SnapshotError> {
        Ok(self.take::<1>()?[0])
    }
    fn u32(&mut self) -> Result<u32, SnapshotError> {
        Ok(u32::from_le_bytes(self.take()?))
    }
    fn u64(&mut self) -> Result<u64, SnapshotError> {
        Ok(u64::from_le_bytes(self.take()?))
    }
    fn f64(&mut self) -> Result<f64, SnapshotError> {
        Ok(f64::from_bits(self.u64()?))
    }
    fn flag(&mut self, what: &'static str) -> Result<bool, SnapshotError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(SnapshotError::Corrupt { what }),
        }
    }
    fn opt_f64(&mut self, what: &'static str) -> Result<Option<f64>, SnapshotError> {
        Ok(if self.flag(what)? {
            Some(self.f64()?)
        } else {
            None
        })
    }
    fn vec3(&mut self) -> Result<Vector3<f64>, SnapshotError> {
        Ok(Vector3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn mat3(&mut self) -> Result<Matrix3<f64>, SnapshotError> {
        let mut m = Matrix3::zeros();
        for x in m.iter_mut() {
            *x = self.f64()?;
        }
        Ok(m)
    }
    fn mat3x3(&mut self) -> Result<[Matrix3<f64>; 3], SnapshotError> {
        Ok([self.mat3()?, self.mat3()?, self.mat3()?])
    }
    fn mv(&mut self) -> Result<Move, SnapshotError> {
        let axis = PlatformAxis::from_index(self.u8()? as usize)
            .ok_or(SnapshotError::Corrupt { what: "move axis" })?;
        Ok(Move {
            axis,
            angle_rad: self.f64()?,
        })
    }
    fn averager(&mut self) -> Result<PositionAverager, SnapshotError> {
        // Field by field, in the order written (the moments' type is the filters' own).
        let mut a = PositionAverager::new();
        a.sum_dtheta = self.vec3()?;
        a.sum_dv = self.vec3()?;
        a.sum_dt = self.f64()?;
        for m in [&mut a.samples, &mut a.batches] {
            m.n = self.u64()?;
            m.mean_w = self.vec3()?;
            m.m2_w = self.vec3()?;
            m.mean_f = self.vec3()?;
            m.m2_f = self.vec3()?;
        }
        a.batch_dtheta = self.vec3()?;
        a.batch_dv = self.vec3()?;
        a.batch_dt = self.f64()?;
        a.t_start_s = self.f64()?;
        a.t_end_s = self.f64()?;
        Ok(a)
    }
    fn integrator(&mut self) -> Result<TurnIntegrator, SnapshotError> {
        Ok(TurnIntegrator {
            g: self.mat3()?,
            m: self.mat3()?,
            w: self.mat3x3()?,
            v: self.mat3x3()?,
            prev: self.vec3()?,
            t_s: self.f64()?,
            samples: self.u64()?,
        })
    }
    fn turn(&mut self) -> Result<MeasuredTurn, SnapshotError> {
        Ok(MeasuredTurn {
            rotation: self.mat3()?,
            duration_s: self.f64()?,
            bias_sensitivity_s: self.mat3()?,
            scale_sensitivity_rad: self.mat3x3()?,
            g_sensitivity_m_s: self.mat3x3()?,
        })
    }
    fn reading(&mut self) -> Result<PositionReading, SnapshotError> {
        Ok(PositionReading {
            rate_rad_s: self.vec3()?,
            specific_force_m_s2: self.vec3()?,
            rate_std_err_rad_s: self.vec3()?,
            specific_force_std_err_m_s2: self.vec3()?,
            duration_s: self.f64()?,
            samples: self.u64()?,
            t_start_s: self.f64()?,
            t_end_s: self.f64()?,
        })
    }
}

/// Bytes of one fed position: its reading, a flag and its measured turn.
const FED_BYTES: usize = 16 * 8 + 1 + 73 * 8;

/// The longest snapshot \[bytes\]: every position of the largest session fed
/// ([`MAX_SESSION_POSITIONS`](super::MAX_SESSION_POSITIONS)). A buffer of this size holds any
/// snapshot; [`Controller::snapshot_len`] gives the exact length of one.
pub const MAX_SNAPSHOT_BYTES: usize =
    HEADER_BYTES + FIXED_PAYLOAD_BYTES + super::MAX_SESSION_POSITIONS * FED_BYTES + CHECKSUM_BYTES;

/// The payload without the fed positions: phase (1 + at most 34), position index 4, averager
/// 2 × 8 + 4 × 24 + 4 × 8 + 2 × (8 + 96) = 352, two integrators 2 × (72 × 8 + 24 + 16) = 1232,
/// the captured turn 584, the sweep 32, the last rate 24, the force mean 25, counters 1 + 4 +
/// 8, last time 9, the acknowledgement 10, the encoder angle 9, the positions fed 4.
const FIXED_PAYLOAD_BYTES: usize = 35 + 4 + 352 + 1232 + 584 + 32 + 24 + 25 + 13 + 9 + 10 + 9 + 4;

impl Controller {
    /// The exact length of this controller's snapshot \[bytes\] (at most
    /// [`MAX_SNAPSHOT_BYTES`]). Errors: [`SnapshotError::Unsupported`] after the solve.
    pub fn snapshot_len(&self) -> Result<usize, SnapshotError> {
        let mut out = Out { buf: None, pos: 0 };
        self.payload(&mut out)?;
        Ok(HEADER_BYTES + out.pos + CHECKSUM_BYTES)
    }

    /// Writes the controller's state into `buf`; returns the bytes written. Errors:
    /// [`SnapshotError::BufferTooSmall`], [`SnapshotError::Unsupported`] (after the solve, or
    /// a failed session).
    pub fn write_snapshot(&self, buf: &mut [u8]) -> Result<usize, SnapshotError> {
        let len = self.snapshot_len()?;
        if buf.len() < len {
            return Err(SnapshotError::BufferTooSmall {
                needed: len,
                got: buf.len(),
            });
        }
        let payload = len - HEADER_BYTES - CHECKSUM_BYTES;
        let buf = &mut buf[..len];
        buf[..4].copy_from_slice(&MAGIC);
        buf[4] = SNAPSHOT_VERSION;
        let fp = fingerprint(self.proc.config(), &self.cfg);
        buf[5..13].copy_from_slice(&fp.to_le_bytes());
        buf[13..17].copy_from_slice(&(payload as u32).to_le_bytes());
        {
            let mut out = Out {
                buf: Some(&mut buf[HEADER_BYTES..HEADER_BYTES + payload]),
                pos: 0,
            };
            self.payload(&mut out)?;
        }
        let mut h = Fnv::new();
        h.bytes(&buf[..HEADER_BYTES + payload]);
        buf[HEADER_BYTES + payload..].copy_from_slice(&h.0.to_le_bytes());
        Ok(len)
    }

    /// The controller of the options `proc` and `cfg` in the state `bytes` holds (written by
    /// [`write_snapshot`](Self::write_snapshot) with the same options): fed the samples that
    /// follow, it ends the session as the controller that wrote it would have, bit for bit.
    ///
    /// The controller is returned by value (as by [`new`](Self::new)): on a microcontroller,
    /// [`restore_snapshot`](Self::restore_snapshot) into one that exists.
    ///
    /// Errors: [`SnapshotError::Short`] (cut off), [`SnapshotError::TooLong`],
    /// [`SnapshotError::NotASnapshot`], [`SnapshotError::Version`], [`SnapshotError::Checksum`]
    /// (corrupted), [`SnapshotError::ConfigMismatch`], [`SnapshotError::Corrupt`]; the
    /// options' own errors are [`SnapshotError::Corrupt`] `{ what: "options" }` (the snapshot
    /// could only have been written with valid ones).
    pub fn from_snapshot(
        proc: ProcedureConfig,
        cfg: ControllerConfig,
        bytes: &[u8],
    ) -> Result<Self, SnapshotError> {
        let mut ctl = Controller::unconfigured();
        ctl.restore_snapshot(proc, cfg, bytes)?;
        Ok(ctl)
    }

    /// [`from_snapshot`](Self::from_snapshot) in place: this controller becomes the one
    /// `from_snapshot` returns, whatever it was doing, without a copy of it on the stack (the
    /// restore after a power cut of a controller in a `static`; see
    /// [`unconfigured`](Self::unconfigured)).
    ///
    /// Errors: those of `from_snapshot`. The bytes and the options are checked first (length,
    /// magic, version, checksum, fingerprint, the options themselves), and on those errors
    /// the controller is unchanged; a payload out of range ([`SnapshotError::Corrupt`], a
    /// snapshot of a bug, whose checksum held) is found while it is loaded, and leaves the
    /// controller unconfigured ([`ControllerError::NotConfigured`]: it refuses every sample
    /// until it is configured or restored again).
    pub fn restore_snapshot(
        &mut self,
        proc: ProcedureConfig,
        cfg: ControllerConfig,
        bytes: &[u8],
    ) -> Result<(), SnapshotError> {
        if bytes.len() < HEADER_BYTES {
            // A cut in the header: the magic and the version are judged on what there is.
            if bytes.len() >= 4 && bytes[..4] != MAGIC {
                return Err(SnapshotError::NotASnapshot);
            }
            return Err(SnapshotError::Short {
                needed: HEADER_BYTES + CHECKSUM_BYTES,
                got: bytes.len(),
            });
        }
        if bytes[..4] != MAGIC {
            return Err(SnapshotError::NotASnapshot);
        }
        if bytes[4] != SNAPSHOT_VERSION {
            return Err(SnapshotError::Version { found: bytes[4] });
        }
        let payload = u32::from_le_bytes([bytes[13], bytes[14], bytes[15], bytes[16]]) as usize;
        let total = HEADER_BYTES
            .saturating_add(payload)
            .saturating_add(CHECKSUM_BYTES);
        if bytes.len() < total {
            return Err(SnapshotError::Short {
                needed: total,
                got: bytes.len(),
            });
        }
        if bytes.len() > total {
            return Err(SnapshotError::TooLong {
                expected: total,
                got: bytes.len(),
            });
        }
        let mut h = Fnv::new();
        h.bytes(&bytes[..HEADER_BYTES + payload]);
        let stored = u64::from_le_bytes(
            bytes[HEADER_BYTES + payload..]
                .try_into()
                .map_err(|_| SnapshotError::Corrupt { what: "checksum" })?,
        );
        if h.0 != stored {
            return Err(SnapshotError::Checksum);
        }
        let fp =
            u64::from_le_bytes(
                bytes[5..13]
                    .try_into()
                    .map_err(|_| SnapshotError::Corrupt {
                        what: "fingerprint",
                    })?,
            );
        if fp != fingerprint(&proc, &cfg) {
            return Err(SnapshotError::ConfigMismatch);
        }
        self.configure(proc, cfg)
            .map_err(|_| SnapshotError::Corrupt { what: "options" })?;
        let mut r = In {
            b: &bytes[HEADER_BYTES..HEADER_BYTES + payload],
            pos: 0,
        };
        let mut loaded = self.load(&mut r);
        if loaded.is_ok() && r.pos != payload {
            loaded = Err(SnapshotError::Corrupt {
                what: "payload length",
            });
        }
        if loaded.is_err() {
            self.phase = Phase::Failed(ControllerError::NotConfigured);
        }
        loaded
    }

    fn payload(&self, o: &mut Out<'_>) -> Result<(), SnapshotError> {
        match self.phase {
            Phase::Settling { quiet_s, waited_s } => {
                o.u8(0);
                o.f64(quiet_s);
                o.f64(waited_s);
            }
            Phase::Averaging => o.u8(1),
            Phase::CommandDue {
                mv,
                angle_rad,
                attempt,
            } => {
                o.u8(2);
                o.mv(&mv);
                o.f64(angle_rad);
                o.u8(attempt);
            }
            Phase::Commanded {
                mv,
                attempt,
                waited_s,
            } => {
                o.u8(3);
                o.mv(&mv);
                o.u8(attempt);
                o.f64(waited_s);
            }
            Phase::Turning {
                mv,
                attempt,
                elapsed_s,
                still_s,
            } => {
                o.u8(4);
                o.mv(&mv);
                o.u8(attempt);
                o.f64(elapsed_s);
                o.f64(still_s);
            }
            Phase::Solving { announced } => {
                o.u8(5);
                o.u8(announced.into());
            }
            Phase::FineAligning { .. } | Phase::Done | Phase::Failed(_) => {
                return Err(SnapshotError::Unsupported {
                    state: self.state(),
                })
            }
        }
        o.u32(self.k as u32);
        o.averager(&self.averager);
        o.integrator(&self.turn);
        o.integrator(&self.shadow);
        o.turn(&self.captured);
        o.vec3(&self.swept_p);
        o.f64(self.swept_s);
        o.vec3(&self.last_rate_s);
        match &self.force_mean {
            Some(f) => {
                o.u8(1);
                o.vec3(f);
            }
            None => o.u8(0),
        }
        o.u8(self.restarts);
        o.u32(self.segment);
        o.u64(self.samples);
        o.opt_f64(self.t_prev_s);
        match self.ack {
            Some(Ack::TurnDone { encoder_angle_rad }) => {
                o.u8(1);
                o.opt_f64(encoder_angle_rad);
            }
            None => o.u8(0),
        }
        o.opt_f64(self.encoder_rad);
        // The positions fed: their readings and turns, fed again on restore.
        o.u32(self.k as u32);
        for j in 0..self.k {
            let Some((tag, _)) = self.plan.position(j) else {
                break;
            };
            let (reading, turn) = self.proc.fed_input(tag);
            o.reading(&reading);
            match &turn {
                Some(t) => {
                    o.u8(1);
                    o.turn(t);
                }
                None => {
                    o.u8(0);
                    // A fixed size per position: the turn's bytes are there either way.
                    o.turn(&MeasuredTurn::exact(Matrix3::zeros(), 0.0));
                }
            }
        }
        Ok(())
    }

    fn load(&mut self, r: &mut In<'_>) -> Result<(), SnapshotError> {
        self.phase = match r.u8()? {
            0 => Phase::Settling {
                quiet_s: r.f64()?,
                waited_s: r.f64()?,
            },
            1 => Phase::Averaging,
            2 => Phase::CommandDue {
                mv: r.mv()?,
                angle_rad: r.f64()?,
                attempt: r.u8()?,
            },
            3 => Phase::Commanded {
                mv: r.mv()?,
                attempt: r.u8()?,
                waited_s: r.f64()?,
            },
            4 => Phase::Turning {
                mv: r.mv()?,
                attempt: r.u8()?,
                elapsed_s: r.f64()?,
                still_s: r.f64()?,
            },
            5 => Phase::Solving {
                announced: r.flag("solving flag")?,
            },
            _ => return Err(SnapshotError::Corrupt { what: "state" }),
        };
        self.k = r.u32()? as usize;
        if self.k > self.plan.len() {
            return Err(SnapshotError::Corrupt { what: "position" });
        }
        self.averager = r.averager()?;
        self.turn = r.integrator()?;
        self.shadow = r.integrator()?;
        self.captured = r.turn()?;
        self.swept_p = r.vec3()?;
        self.swept_s = r.f64()?;
        self.last_rate_s = r.vec3()?;
        self.force_mean = if r.flag("force mean flag")? {
            Some(r.vec3()?)
        } else {
            None
        };
        self.restarts = r.u8()?;
        self.segment = r.u32()?;
        self.samples = r.u64()?;
        self.t_prev_s = r.opt_f64("time flag")?;
        self.ack = if r.flag("acknowledgement flag")? {
            Some(Ack::TurnDone {
                encoder_angle_rad: r.opt_f64("encoder flag")?,
            })
        } else {
            None
        };
        self.encoder_rad = r.opt_f64("encoder flag")?;
        let fed = r.u32()? as usize;
        if fed != self.k {
            return Err(SnapshotError::Corrupt {
                what: "positions fed",
            });
        }
        for j in 0..fed {
            let (tag, _) = self
                .plan
                .position(j)
                .ok_or(SnapshotError::Corrupt { what: "position" })?;
            let reading = r.reading()?;
            let has_turn = r.flag("turn flag")?;
            let turn = r.turn()?;
            self.proc
                .feed_with_turn(tag, &reading, has_turn.then_some(&turn))
                .map_err(|_| SnapshotError::Corrupt {
                    what: "fed reading",
                })?;
        }
        Ok(())
    }
}
