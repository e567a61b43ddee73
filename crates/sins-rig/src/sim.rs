//! The simulator: scenario in, a stream of IMU samples and their truth out.
//!
//! # What it computes
//! For every sample interval `[t − dt, t]` the true increments are the exact integrals of the
//! true inertial rate and specific force in sensor axes,
//! `Δθ = ∫ (Q ω_p(τ) + C(τ) ω_n) dτ`, `Δv = ∫ C(τ) g_n dτ`, where ω_p is the platform's rate from
//! the analytic turn profile ([`crate::turntable`]). While the table dwells `C` is constant and the
//! integrals are `C ω_n dt` and `C g_n dt`, precomputed once per dwell; across turns they are
//! computed by Gauss–Legendre quadrature on pieces split at the profile's kinks and at most
//! 0.2 rad long, 5 points per piece, 3 on pieces shorter than 0.02 rad, which is exact to
//! rounding. The increments are the raw integrals a real
//! IMU outputs: coning and sculling are in them, their compensation is the consumer's. The
//! sensor is at the centre of rotation (no lever arm).
//!
//! The IMU error model ([`crate::imu`]) is then applied to the increments.
//!
//! # Streams and seeds
//! [`Simulator`] is an [`Iterator`] of `(ImuSample, Truth)` with memory independent of the
//! duration (it holds one entry per schedule step). A trial's random numbers come from
//! ChaCha8 keyed by [`seed_for_trial`]`(seed, trial)`, with separate streams for the turntable
//! errors, the IMU's turn-on constants and the noise, so [`Simulator::dwells`] reproduces the
//! simulator's attitudes without generating samples, and trials are independent. The noise
//! itself is drawn from xoshiro256++ keyed by the noise stream ([`noise_rng`], [`crate::noise`]).
//!
//! # Cost per sample
//! Inside a dwell a sample costs its noise draws and the quantizer: the true increments and
//! the constant error terms (`K Δθ + b dt + G Δv`) are computed once per dwell. A sample in a
//! turn evaluates the turn at 3 quadrature nodes (at ordinary rates), each one `sin_cos` and a
//! few vector products ([`TurnFast`]).

use std::path::Path;

use nalgebra::{Matrix3, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use sins_core::attitude::{exp_so3, skew, Attitude};
use sins_core::frame::{LocalFrame, Site};

use crate::error::{finite, non_negative, RigError};
use crate::imu::{ImuErrors, TriadState};
use crate::noise::NoiseRng;
use crate::schedule::{PaperSchedule, Schedule, SeriesTag, Step};
use crate::turntable::{InitialPlatform, TurnErrorRealisation, TurnProfile, Turntable};

/// Where the rig stands, in a file-friendly form (`latitude_rad` or `latitude_deg`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "SiteRepr", into = "SiteRepr")]
pub struct SiteConfig {
    /// Geodetic latitude [rad].
    pub latitude_rad: f64,
    /// Height above the ellipsoid [m].
    pub height_m: f64,
    /// Gravity magnitude [m/s²]; `None` = normal gravity at the latitude and height.
    pub gravity_m_s2: Option<f64>,
}

impl SiteConfig {
    /// A site with normal gravity.
    pub fn new(latitude_rad: f64, height_m: f64) -> Self {
        SiteConfig {
            latitude_rad,
            height_m,
            gravity_m_s2: None,
        }
    }

    /// The `sins-core` site (validated there).
    pub fn site(&self) -> Result<Site, RigError> {
        Ok(match self.gravity_m_s2 {
            Some(g) => Site::with_gravity(self.latitude_rad, self.height_m, g)?,
            None => Site::new(self.latitude_rad, self.height_m)?,
        })
    }
}

#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct SiteRepr {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    latitude_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    latitude_deg: Option<f64>,
    #[serde(default)]
    height_m: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    gravity_m_s2: Option<f64>,
}

impl TryFrom<SiteRepr> for SiteConfig {
    type Error = String;
    fn try_from(r: SiteRepr) -> Result<Self, String> {
        let lat = match (r.latitude_rad, r.latitude_deg) {
            (Some(l), None) => l,
            (None, Some(d)) => d.to_radians(),
            _ => return Err("site needs exactly one of latitude_rad, latitude_deg".into()),
        };
        Ok(SiteConfig {
            latitude_rad: lat,
            height_m: r.height_m,
            gravity_m_s2: r.gravity_m_s2,
        })
    }
}

impl From<SiteConfig> for SiteRepr {
    fn from(s: SiteConfig) -> Self {
        SiteRepr {
            latitude_rad: Some(s.latitude_rad),
            latitude_deg: None,
            height_m: s.height_m,
            gravity_m_s2: s.gravity_m_s2,
        }
    }
}

/// Everything that defines a run: a file holding a scenario reproduces it exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// The site.
    pub site: SiteConfig,
    /// The IMU error model (before the per-trial draws).
    #[serde(default)]
    pub imu: ImuErrors,
    /// The turntable.
    #[serde(default)]
    pub turntable: Turntable,
    /// The schedule.
    pub schedule: Schedule,
    /// The nominal initial platform attitude (the base errors of the turntable act on it).
    #[serde(default)]
    pub initial_platform: InitialPlatform,
    /// Output rate [Hz] (typically 1 … 2000).
    pub sample_rate_hz: f64,
    /// The Monte Carlo seed.
    #[serde(default)]
    pub seed: u64,
    /// The trial number (see [`seed_for_trial`]).
    #[serde(default)]
    pub trial: u64,
}

/// The highest accepted sample rate [Hz].
pub const MAX_SAMPLE_RATE_HZ: f64 = 1.0e5;

impl Scenario {
    /// The paper's case: φ = 60°, height 0, Q = I, an ideal turntable (10 deg/s, 10 deg/s²), the
    /// paper's schedule and initial attitude from `p`, 100 Hz, seed 0.
    pub fn paper(imu: ImuErrors, p: PaperSchedule) -> Self {
        Scenario {
            site: SiteConfig::new(60f64.to_radians(), 0.0),
            imu,
            turntable: Turntable::ideal(),
            schedule: Schedule::paper(p),
            initial_platform: p.initial_platform(),
            sample_rate_hz: 100.0,
            seed: 0,
            trial: 0,
        }
    }

    /// The same scenario as Monte Carlo trial `trial`.
    pub fn with_trial(&self, trial: u64) -> Self {
        Scenario {
            trial,
            ..self.clone()
        }
    }

    /// Checks everything (the simulator's constructor calls this).
    pub fn validate(&self) -> Result<(), RigError> {
        self.checked().map(|_| ())
    }

    /// [`Self::validate`], returning what the checks computed: the site and the realised
    /// initial platform attitude (so a trial's set-up computes them once).
    fn checked(&self) -> Result<(Site, Matrix3<f64>), RigError> {
        let site = self.site.site()?;
        self.imu.validate()?;
        self.turntable.validate()?;
        self.schedule.validate()?;
        let p0 = self.turntable.initial_platform(&self.initial_platform)?;
        non_negative(self.sample_rate_hz, || "sample_rate_hz".into())?;
        if !(self.sample_rate_hz > 0.0 && self.sample_rate_hz <= MAX_SAMPLE_RATE_HZ) {
            return Err(RigError::OutOfRange {
                what: "sample_rate_hz".into(),
                value: self.sample_rate_hz,
                min: f64::MIN_POSITIVE,
                max: MAX_SAMPLE_RATE_HZ,
            });
        }
        Ok((site, p0))
    }

    /// The duration of the schedule [s].
    pub fn duration_s(&self) -> f64 {
        self.schedule
            .steps
            .iter()
            .map(|s| match *s {
                Step::Dwell { duration_s, .. } => duration_s,
                Step::Turn { angle_rad, .. } => self.turntable.profile(angle_rad).duration_s(),
            })
            .sum()
    }

    /// Parse and validate TOML.
    pub fn from_toml_str(s: &str) -> Result<Self, RigError> {
        let sc: Scenario = toml::from_str(s).map_err(|e| RigError::Parse {
            format: "toml",
            message: e.to_string(),
        })?;
        sc.validate()?;
        Ok(sc)
    }

    /// Parse and validate JSON.
    pub fn from_json_str(s: &str) -> Result<Self, RigError> {
        let sc: Scenario = serde_json::from_str(s).map_err(|e| RigError::Parse {
            format: "json",
            message: e.to_string(),
        })?;
        sc.validate()?;
        Ok(sc)
    }

    /// Read a `.toml` or `.json` file (by extension; anything else is tried as TOML).
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, RigError> {
        let (text, is_json) = crate::read_text(path.as_ref())?;
        if is_json {
            Self::from_json_str(&text)
        } else {
            Self::from_toml_str(&text)
        }
    }

    /// As TOML.
    pub fn to_toml_string(&self) -> Result<String, RigError> {
        toml::to_string(self).map_err(|e| RigError::Parse {
            format: "toml",
            message: e.to_string(),
        })
    }

    /// As pretty JSON.
    pub fn to_json_string(&self) -> Result<String, RigError> {
        serde_json::to_string_pretty(self).map_err(|e| RigError::Parse {
            format: "json",
            message: e.to_string(),
        })
    }
}

/// The random streams of a trial.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum RngStream {
    /// Turntable errors.
    Turntable = 0,
    /// The IMU's per-trial constants (turn-on bias, scale factor, misalignment).
    ImuConstants = 1,
    /// The IMU noise (white, Gauss–Markov, random walk).
    Noise = 2,
}

fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 256-bit ChaCha key of trial `trial` of a run seeded with `seed`. Distinct
/// `(seed, trial)` pairs give distinct keys (the first two words are bijections of `seed` and
/// `trial`), so trials are independent streams.
pub fn seed_for_trial(seed: u64, trial: u64) -> [u8; 32] {
    let w0 = splitmix64(seed);
    let w1 = splitmix64(trial ^ 0x5EED_0F_7121A1);
    let w2 = splitmix64(w0 ^ w1.rotate_left(17));
    let w3 = splitmix64(w2.wrapping_add(trial));
    let mut key = [0u8; 32];
    for (i, w) in [w0, w1, w2, w3].iter().enumerate() {
        key[8 * i..8 * i + 8].copy_from_slice(&w.to_le_bytes());
    }
    key
}

/// The generator of one stream of one trial.
pub fn trial_rng(seed: u64, trial: u64, stream: RngStream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::from_seed(seed_for_trial(seed, trial));
    rng.set_stream(stream as u64);
    rng
}

/// The noise generator of trial `trial` of a run seeded with `seed`: xoshiro256++ keyed by
/// the trial's ChaCha8 [`RngStream::Noise`] stream (ChaCha8 is too slow for 18 normals per
/// sample; it still derives the key, so trials are independent streams).
pub fn noise_rng(seed: u64, trial: u64) -> NoiseRng {
    NoiseRng::from_rng(&mut trial_rng(seed, trial, RngStream::Noise))
}

/// One IMU output sample: increments over `[t_s − dt_s, t_s]` in sensor axes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct ImuSample {
    /// End of the sample interval [s].
    pub t_s: f64,
    /// Length of the sample interval [s].
    pub dt_s: f64,
    /// Angle increment ∫ω dt in sensor axes [rad].
    pub dtheta_rad: Vector3<f64>,
    /// Velocity increment ∫f dt in sensor axes [m/s].
    pub dv_m_s: Vector3<f64>,
}

impl ImuSample {
    /// The mean angular rate over the sample [rad/s].
    pub fn rate_rad_s(&self) -> Vector3<f64> {
        self.dtheta_rad / self.dt_s
    }

    /// The mean specific force over the sample [m/s²].
    pub fn specific_force_m_s2(&self) -> Vector3<f64> {
        self.dv_m_s / self.dt_s
    }
}

/// The truth beside a sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Truth {
    /// End of the sample interval [s].
    pub t_s: f64,
    /// The true attitude `C` (ONHE → sensor) at `t_s`.
    pub attitude: Attitude,
    /// The true inertial angular rate in sensor axes at `t_s` [rad/s].
    pub rate_s: Vector3<f64>,
    /// The true specific force in sensor axes at `t_s` [m/s²].
    pub specific_force_s: Vector3<f64>,
    /// Index of the schedule step in force at `t_s`.
    pub step_index: usize,
    /// Its series label.
    pub series: SeriesTag,
    /// Whether the table moved at any time within the sample interval.
    pub moving: bool,
    /// The gyro bias in force during the sample (fixed + Gauss–Markov + random walk) [rad/s].
    pub gyro_bias_rad_s: Vector3<f64>,
    /// The accelerometer bias in force during the sample [m/s²].
    pub accel_bias_m_s2: Vector3<f64>,
    /// Commanded cumulative angle of each platform axis X, Y, Z since the start [rad].
    pub table_angle_commanded_rad: Vector3<f64>,
    /// Realised cumulative angle of each platform axis X, Y, Z since the start [rad].
    pub table_angle_actual_rad: Vector3<f64>,
}

/// The truth of one dwell: what a readings-level Monte Carlo needs without generating samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwellTruth {
    /// Index of the dwell step in the schedule.
    pub step_index: usize,
    /// Its series label.
    pub series: SeriesTag,
    /// Start [s].
    pub start_s: f64,
    /// End [s].
    pub end_s: f64,
    /// The true attitude `C` (ONHE → sensor) during the dwell.
    pub attitude: Attitude,
    /// The true angular rate `C ω_n` in sensor axes [rad/s].
    pub rate_s: Vector3<f64>,
    /// The true specific force `C g_n` in sensor axes [m/s²].
    pub specific_force_s: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct Wobble {
    amp: f64,
    eb: Vector3<f64>,
    ec: Vector3<f64>,
    /// Bearing angle of the axis at the start of the turn [rad].
    phi0: f64,
    /// exp([ε(φ₀)×]).
    a0_inv: Matrix3<f64>,
}

impl Wobble {
    fn eps(&self, phi: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (s, c) = phi.sin_cos();
        (
            self.amp * (self.eb * c + self.ec * s),
            self.amp * (self.ec * c - self.eb * s),
        )
    }
}

/// The constants of a wobbling turn that make one evaluation of the turn's state cost one
/// `sin_cos`: |ε(φ)| is the amplitude for every φ (e_b ⟂ e_c), so the coefficients of
/// `exp(−[ε×])` and of the left Jacobian are constant, and `sincos(φ₀ + θ)` follows from
/// `sincos θ` by the addition theorem.
#[derive(Debug, Clone)]
struct WobbleFast {
    amp: f64,
    eb: Vector3<f64>,
    ec: Vector3<f64>,
    sin_phi0: f64,
    cos_phi0: f64,
    /// `exp(−[ε×]) = I − α[ε×] + β[ε×]²` (exp_so3's coefficients at |ε|).
    alpha: f64,
    beta: f64,
    /// `J_l(−ε) = I − b[ε×] + c[ε×]²` (left_jacobian's coefficients at |ε|).
    jb: f64,
    jc: f64,
}

impl WobbleFast {
    fn new(wb: &Wobble) -> Self {
        let t2 = wb.amp * wb.amp;
        let (alpha, beta) = if t2 < 1e-12 {
            (
                1.0 - t2 / 6.0 + t2 * t2 / 120.0,
                0.5 - t2 / 24.0 + t2 * t2 / 720.0,
            )
        } else {
            (wb.amp.sin() / wb.amp, (1.0 - wb.amp.cos()) / t2)
        };
        let (jb, jc) = left_jacobian_coefficients(t2);
        let (sin_phi0, cos_phi0) = wb.phi0.sin_cos();
        WobbleFast {
            amp: wb.amp,
            eb: wb.eb,
            ec: wb.ec,
            sin_phi0,
            cos_phi0,
            alpha,
            beta,
            jb,
            jc,
        }
    }

    /// ε, ε̇/θ̇ and the maps `exp(−[ε×])`, `J_l(−ε)` at the bearing φ₀ + θ given `sincos θ`.
    #[inline(always)]
    fn at(&self, s: f64, c: f64) -> (Vector3<f64>, Vector3<f64>) {
        let sp = self.sin_phi0 * c + self.cos_phi0 * s;
        let cp = self.cos_phi0 * c - self.sin_phi0 * s;
        (
            self.amp * (self.eb * cp + self.ec * sp),
            self.amp * (self.ec * cp - self.eb * sp),
        )
    }

    /// `exp(−[ε×]) x`.
    #[inline(always)]
    fn rotate(&self, eps: &Vector3<f64>, x: &Vector3<f64>) -> Vector3<f64> {
        let ex = eps.cross(x);
        x - ex * self.alpha + eps.cross(&ex) * self.beta
    }

    /// `J_l(−ε) d`.
    #[inline(always)]
    fn jacobian(&self, eps: &Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
        let ed = eps.cross(d);
        d - ed * self.jb + eps.cross(&ed) * self.jc
    }
}

#[derive(Debug, Clone)]
struct TurnSeg {
    axis: usize,
    /// Realised axis, platform components.
    u: Vector3<f64>,
    p0: Matrix3<f64>,
    profile: TurnProfile,
    /// Realised angle per unit of the profile's angle (signed).
    scale: f64,
    /// Sign of the commanded angle.
    sign: f64,
    wobble: Option<Wobble>,
    fast: TurnFast,
}

/// Per-turn constants of the fast evaluation (quadrature nodes and the truth during turns):
/// `P(θ) = A(θ) R(θ) M₀` with `R(θ) = exp(−θ[u×]) = cos θ I − sin θ [u×] + (1 − cos θ) u uᵀ`,
/// `M₀ = exp([ε(φ₀)×]) P_start` and `A = exp(−[ε(φ₀+θ)×])` (I without wobble), so the
/// integrands `P ω_n`, `P g_n` need `R` only on the two constant vectors `M₀ ω_n`, `M₀ g_n`.
#[derive(Debug, Clone)]
struct TurnFast {
    m0: Matrix3<f64>,
    /// `[u×] M₀` and `u uᵀ M₀`.
    k_m0: Matrix3<f64>,
    uu_m0: Matrix3<f64>,
    /// `M₀ ω_n`, `u × M₀ ω_n`, `u (u · M₀ ω_n)`; the same for `g_n`.
    vw: [Vector3<f64>; 3],
    vg: [Vector3<f64>; 3],
    wobble: Option<WobbleFast>,
}

impl TurnFast {
    fn new(
        u: &Vector3<f64>,
        p0: &Matrix3<f64>,
        wobble: Option<&Wobble>,
        w_n: &Vector3<f64>,
        g_n: &Vector3<f64>,
    ) -> Self {
        let m0 = wobble.map_or(*p0, |wb| wb.a0_inv * p0);
        let split = |v: Vector3<f64>| [v, u.cross(&v), u * u.dot(&v)];
        TurnFast {
            m0,
            k_m0: skew(u) * m0,
            uu_m0: (u * u.transpose()) * m0,
            vw: split(m0 * w_n),
            vg: split(m0 * g_n),
            wobble: wobble.map(WobbleFast::new),
        }
    }
}

impl TurnSeg {
    /// Platform attitude `P` and platform rate relative to ONHE (platform axes) at `t` s into
    /// the turn, from the definitions (`exp_so3`, left Jacobian). The timeline takes the end
    /// attitude of every turn from here, so the dwells' truth does not depend on the fast path.
    fn state_exact(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let p = turn_attitude(&self.u, &self.p0, self.wobble.as_ref(), th);
        match &self.wobble {
            None => (p, self.u * thd, th),
            Some(wb) => {
                let (eps, deps) = wb.eps(wb.phi0 + th);
                let w = (exp_so3(&-eps) * self.u + left_jacobian(&-eps) * deps) * thd;
                (p, w, th)
            }
        }
    }

    /// [`Self::state_exact`] with the per-turn constants of [`TurnFast`] (one `sin_cos`; equal
    /// to rounding).
    #[inline]
    fn state(&self, t: f64) -> (Matrix3<f64>, Vector3<f64>, f64) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let (s, c) = th.sin_cos();
        let f = &self.fast;
        let rm0 = f.m0 * c - f.k_m0 * s + f.uu_m0 * (1.0 - c);
        match &f.wobble {
            None => (rm0, self.u * thd, th),
            Some(wb) => {
                let (eps, deps) = wb.at(s, c);
                let p = Matrix3::from_columns(&[
                    wb.rotate(&eps, &rm0.column(0).into_owned()),
                    wb.rotate(&eps, &rm0.column(1).into_owned()),
                    wb.rotate(&eps, &rm0.column(2).into_owned()),
                ]);
                let w = (wb.rotate(&eps, &self.u) + wb.jacobian(&eps, &deps)) * thd;
                (p, w, th)
            }
        }
    }

    /// The integrands at `t` s into the turn, platform axes: the sensed rate `ω_p + P ω_n`
    /// and specific force `P g_n` (the mount Q is applied to the integrals).
    #[inline(always)]
    fn integrand(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (th_p, w_p) = self.profile.at(t);
        let th = self.scale * th_p;
        let thd = self.scale * w_p;
        let (s, c) = th.sin_cos();
        let f = &self.fast;
        let rot = |v: &[Vector3<f64>; 3]| v[0] * c - v[1] * s + v[2] * (1.0 - c);
        let (rw, rg) = (rot(&f.vw), rot(&f.vg));
        match &f.wobble {
            None => (self.u * thd + rw, rg),
            Some(wb) => {
                let (eps, deps) = wb.at(s, c);
                let wp = (wb.rotate(&eps, &self.u) + wb.jacobian(&eps, &deps)) * thd;
                (wp + wb.rotate(&eps, &rw), wb.rotate(&eps, &rg))
            }
        }
    }
}

/// The platform attitude `θ` into a turn about the realised axis `u` that started at `p0`
/// (module docs of [`crate::turntable`]): `exp(−θ[u×]) P₀`, with wobble
/// `exp(−[ε(φ₀+θ)×]) exp(−θ[u×]) exp([ε(φ₀)×]) P₀`. The timeline and [`for_each_dwell`] take
/// every turn's end from here, so their dwell attitudes are the same bit for bit.
fn turn_attitude(
    u: &Vector3<f64>,
    p0: &Matrix3<f64>,
    wobble: Option<&Wobble>,
    th: f64,
) -> Matrix3<f64> {
    let r = exp_so3(&(u * -th));
    match wobble {
        None => r * p0,
        Some(wb) => {
            let (eps, _) = wb.eps(wb.phi0 + th);
            exp_so3(&-eps) * r * wb.a0_inv * p0
        }
    }
}

/// The wobble of a turn about platform axis `a` (realised unit axis `u`) that starts at the
/// axis's realised bearing `phi0`; `None` for a table without wobble.
fn wobble_of(u: &Vector3<f64>, a: usize, amp: f64, phi0: f64) -> Option<Wobble> {
    (amp > 0.0).then(|| {
        // Two unit vectors perpendicular to the realised axis.
        let mut b = Vector3::zeros();
        b[(a + 1) % 3] = 1.0;
        let eb = (b - u * u.dot(&b)).normalize();
        let ec = u.cross(&eb);
        let mut wb = Wobble {
            amp,
            eb,
            ec,
            phi0,
            a0_inv: Matrix3::identity(),
        };
        wb.a0_inv = exp_so3(&wb.eps(wb.phi0).0);
        wb
    })
}

/// The coefficients `(b, c)` of the left Jacobian `I + b[a×] + c[a×]²` at `|a|² = t2`.
fn left_jacobian_coefficients(t2: f64) -> (f64, f64) {
    if t2 < 1e-8 {
        (0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0)
    } else {
        let t = t2.sqrt();
        ((1.0 - t.cos()) / t2, (t - t.sin()) / (t2 * t))
    }
}

/// The left Jacobian of SO(3): `d/dt exp([a×]) = [(J_l(a) ȧ)×] exp([a×])`.
fn left_jacobian(a: &Vector3<f64>) -> Matrix3<f64> {
    let (b, c) = left_jacobian_coefficients(a.norm_squared());
    let k = skew(a);
    Matrix3::identity() + k * b + k * k * c
}

#[derive(Debug, Clone)]
enum SegKind {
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
struct Segment {
    t0: f64,
    t1: f64,
    step_index: usize,
    series: SeriesTag,
    angles_cmd0: Vector3<f64>,
    angles_act0: Vector3<f64>,
    kind: SegKind,
}

/// Gauss–Legendre nodes and weights on [−1, 1], 5 points.
const GL5: [(f64, f64); 5] = [
    (0.0, 0.568_888_888_888_888_9),
    (-0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (0.538_469_310_105_683_1, 0.478_628_670_499_366_5),
    (-0.906_179_845_938_664, 0.236_926_885_056_189_08),
    (0.906_179_845_938_664, 0.236_926_885_056_189_08),
];

/// Gauss–Legendre nodes and weights on [−1, 1], 3 points.
const GL3: [(f64, f64); 3] = [
    (0.0, 8.0 / 9.0),
    (-0.774_596_669_241_483_4, 5.0 / 9.0),
    (0.774_596_669_241_483_4, 5.0 / 9.0),
];

/// The longest angle a quadrature piece may span [rad].
const MAX_PIECE_ANGLE_RAD: f64 = 0.2;

/// The longest angle a piece may span for the 3-point rule [rad]. Its relative error is about
/// `θ⁶/2·10⁶` (the 6th derivative of a rotation by θ over the piece, and the rule's error
/// constant `h⁷(3!)⁴/(7·(6!)³)`): 3·10⁻¹⁷ at 0.02 rad, below rounding, as the 5-point rule
/// is up to 0.2 rad. A 100 Hz sample of a 10 deg/s turn spans 1.7 mrad.
const MAX_PIECE_ANGLE_GL3_RAD: f64 = 0.02;

struct Timeline {
    segments: Vec<Segment>,
    duration_s: f64,
}

fn build_timeline(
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
        series: sc.schedule.steps.last().map_or(0, |s| s.series()),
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
/// drawn as the turns come (the draws and the attitudes of [`Simulator::new`], bit for bit).
/// This is the set-up of a readings-level Monte Carlo trial, so it builds no timeline. Stops at
/// the first error of `f`.
pub fn for_each_dwell<E: From<RigError>>(
    sc: &Scenario,
    mut f: impl FnMut(&DwellTruth) -> Result<(), E>,
) -> Result<(), E> {
    let (site, mut p) = sc.checked()?;
    let w_n = site.earth_rate(LocalFrame::Onhe);
    let g_n = site.specific_force(LocalFrame::Onhe);
    let q = sc.turntable.q_sensor_from_platform;
    let errors = &sc.turntable.errors;
    let axes = errors.axes_platform();
    let mut rng = trial_rng(sc.seed, sc.trial, RngStream::Turntable);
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

    /// The sample interval [s].
    pub fn dt_s(&self) -> f64 {
        self.dt
    }

    /// The schedule's duration [s]; the last sample may end up to one `dt` after it.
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

    /// The accumulated quantization remainders (gyro [rad], accel [m/s]) not yet output.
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
    fn truth_at(
        &self,
        b: f64,
    ) -> (
        usize,
        Matrix3<f64>,
        Vector3<f64>,
        Vector3<f64>,
        Vector3<f64>,
        Vector3<f64>,
    ) {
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

    #[test]
    fn trial_keys_differ() {
        assert_ne!(seed_for_trial(0, 0), seed_for_trial(0, 1));
        assert_ne!(seed_for_trial(0, 1), seed_for_trial(1, 0));
    }
}
