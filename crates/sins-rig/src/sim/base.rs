//! The base the rig stands on, when it is not perfectly still: angular sway, a slow tilt (and
//! heading) drift and translational vibration of the sensor — the disturbances of a vehicle
//! standing with its engine running, so alignment methods can be tested against a known truth.
//!
//! # Model
//! The base's rotation from its nominal position is the rotation vector β(t) in ONHE
//! components, its displacement r(t) in ONHE \[m\]:
//!
//! ```text
//! β(t) = ρ t + Σ_k a_k sin(2π f_k t + φ_k) e_k        ρ: drift [rad/s], a_k [rad], e_k an axis
//! r(t) = Σ_j d_j sin(2π f_j t + φ_j) e_j               d_j [m] (the band-limited random part
//!                                                      is a sum of sinusoids too, see below)
//! B(t) = exp(−[β×])                                    ONHE → base axes
//! C(t) = Q P(t) B(t)                                   ONHE → sensor (P: the table, rel. base)
//! ω_s  = Q ω_p + Q P (J_l(−β) β̇ + B ω_n)              sensed inertial rate
//! f_s  = C (g_n + r̈ + 2 ω_n × ṙ)                      sensed specific force
//! ```
//!
//! `J_l(−β) β̇` is the base's rate relative to ONHE in base axes (`Ḃ = −[(J_l(−β)β̇)×] B`, the
//! left Jacobian of SO(3)); the sensor is at the centre of rotation, so the sway has no lever
//! arm. The specific force in the Earth-fixed, rotating local-level frame is the relative
//! acceleration plus the Coriolis term; the centripetal term `ω_n × (ω_n × r)` and the gravity
//! gradient over r (both below 10⁻¹¹ m/s² for millimetres) are left out. Every term of r is
//! a sinusoid, so the mean velocity is zero: the base stands still, it only shakes.
//!
//! The phases φ are drawn per Monte Carlo trial from their own random stream
//! ([`RngStream::Base`](super::RngStream::Base)), so a base does not change any other stream
//! and a scenario without one is the same run as before, bit for bit.
//!
//! ## Band-limited random displacement
//! A [`RandomVibration`] of RMS σ in the band `[f_lo, f_hi]` is a random-phase multisine: the
//! band is cut into N equal sub-bands, each carries one sinusoid of amplitude `σ √(2/N)` at a
//! frequency drawn uniformly within it and a uniform phase. Its spectrum is flat over the band
//! to within the sub-band width, its RMS is σ exactly, and it stays an exact integrand.
//!
//! # Integration
//! With a base the dwells are no longer constant: the simulator integrates every sample by
//! 5-point Gauss–Legendre quadrature on pieces of at most 0.5 rad of phase of the fastest
//! component (the rule's relative error is `(ωh)¹⁰ (5!)⁴/(11 (10!)³) ≈ 4·10⁻¹⁶` there), split
//! at the turn profile's kinks as the fixed-base turns are. The sinusoids are evaluated once
//! per piece (one `sin_cos` per component) and moved to the other nodes by the addition
//! theorem; `exp(−[β×])` and `J_l(−β)` come from their power series while |β| < 0.05 rad
//! (truncation below 10⁻²⁰), so a node costs no other transcendental call.

use nalgebra::{Matrix3, Vector3};
use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::error::{finite, in_range, non_negative, RigError};
use crate::units::{ARCSEC, DEG};

/// An axis of the local-level frame, named for what it points at (the components of the
/// base's rotation and displacement are ONHE: north, up, east).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LevelAxis {
    /// North (ONHE x).
    North,
    /// Up (ONHE y): a sway about it turns the heading.
    Up,
    /// East (ONHE z).
    East,
}

impl LevelAxis {
    /// All three, in ONHE order.
    pub const ALL: [LevelAxis; 3] = [LevelAxis::North, LevelAxis::Up, LevelAxis::East];

    /// The ONHE index: 0, 1, 2.
    pub const fn index(self) -> usize {
        match self {
            LevelAxis::North => 0,
            LevelAxis::Up => 1,
            LevelAxis::East => 2,
        }
    }
}

/// One sinusoid of angular sway: the base turns by `amplitude_rad · sin(2π f t + φ)` about
/// `axis`, φ drawn per trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sway {
    /// The axis turned about.
    pub axis: LevelAxis,
    /// Amplitude \[rad\] (0 … π).
    pub amplitude_rad: f64,
    /// Frequency \[Hz\] (0 … the Nyquist frequency of the scenario's sample rate).
    pub frequency_hz: f64,
}

impl Sway {
    /// A sway of `amplitude_rad` \[rad\] at `frequency_hz` \[Hz\] about `axis`.
    pub fn new(axis: LevelAxis, amplitude_rad: f64, frequency_hz: f64) -> Self {
        Sway {
            axis,
            amplitude_rad,
            frequency_hz,
        }
    }
}

/// One sinusoid of translational vibration: the sensor moves by
/// `amplitude_m · sin(2π f t + φ)` along `axis`, φ drawn per trial.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Vibration {
    /// The axis moved along.
    pub axis: LevelAxis,
    /// Displacement amplitude \[m\].
    pub amplitude_m: f64,
    /// Frequency \[Hz\] (0 … the Nyquist frequency).
    pub frequency_hz: f64,
}

impl Vibration {
    /// A vibration of `amplitude_m` \[m\] at `frequency_hz` \[Hz\] along `axis`.
    pub fn new(axis: LevelAxis, amplitude_m: f64, frequency_hz: f64) -> Self {
        Vibration {
            axis,
            amplitude_m,
            frequency_hz,
        }
    }
}

/// Band-limited random displacement along one axis (a random-phase multisine, see the
/// [module docs](self#band-limited-random-displacement)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RandomVibration {
    /// The axis moved along.
    pub axis: LevelAxis,
    /// RMS displacement \[m\].
    pub rms_m: f64,
    /// Lower edge of the band \[Hz\].
    pub low_hz: f64,
    /// Upper edge of the band \[Hz\] (≥ `low_hz`, ≤ the Nyquist frequency).
    pub high_hz: f64,
    /// Number of sinusoids (1 … [`MAX_RANDOM_COMPONENTS`]); each costs about as much as one
    /// [`Vibration`].
    #[serde(default = "default_components")]
    pub components: u32,
}

fn default_components() -> u32 {
    8
}

/// The most sinusoids one [`RandomVibration`] may have.
pub const MAX_RANDOM_COMPONENTS: u32 = 256;

impl RandomVibration {
    /// `rms_m` \[m\] of displacement along `axis`, flat over `[low_hz, high_hz]` \[Hz\], with 8
    /// sinusoids.
    pub fn new(axis: LevelAxis, rms_m: f64, low_hz: f64, high_hz: f64) -> Self {
        RandomVibration {
            axis,
            rms_m,
            low_hz,
            high_hz,
            components: default_components(),
        }
    }

    /// The RMS velocity \[m/s\] of the displacement, averaged over the draws of the frequencies
    /// (uniform within their sub-bands): `σ·2π·√(mean f²)`.
    pub fn velocity_rms_m_s(&self) -> f64 {
        let n = f64::from(self.components.max(1));
        let w = (self.high_hz - self.low_hz) / n;
        // Mean of f² over each sub-band [l, l + w]: l² + l w + w²/3.
        let mean_f2 = (0..self.components.max(1))
            .map(|k| {
                let l = self.low_hz + f64::from(k) * w;
                l * l + l * w + w * w / 3.0
            })
            .sum::<f64>()
            / n;
        self.rms_m * 2.0 * std::f64::consts::PI * mean_f2.sqrt()
    }
}

/// The motion of the base (see the [module docs](self)). `Default` is a still base; on a
/// [`Scenario`](super::Scenario) the field `base` is `None` unless set.
///
/// ```
/// use sins_rig::sim::base::{BaseMotion, LevelAxis, Sway};
/// let mut b = BaseMotion::default();
/// assert!(b.is_still());
/// b.sway.push(Sway::new(LevelAxis::North, 1e-4, 1.5));
/// b.tilt_drift_rad_s = [1e-6, 0.0];
/// b.validate(100.0).unwrap();
/// assert!(BaseMotion::vehicle_idling().velocity_rms_m_s() > 1e-3);
/// ```
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
#[non_exhaustive]
pub struct BaseMotion {
    /// Angular sway, a sum of sinusoids.
    pub sway: Vec<Sway>,
    /// Constant tilt rate about north and east \[rad/s\].
    pub tilt_drift_rad_s: [f64; 2],
    /// Constant heading rate, about up \[rad/s\].
    pub heading_drift_rad_s: f64,
    /// Translational vibration, a sum of sinusoids.
    pub vibration: Vec<Vibration>,
    /// Band-limited random translational vibration.
    pub random_vibration: Vec<RandomVibration>,
}

impl BaseMotion {
    /// Whether the base does not move at all (every amplitude and rate zero): the simulator
    /// then takes its fixed-base path.
    pub fn is_still(&self) -> bool {
        self.sway.iter().all(|s| s.amplitude_rad == 0.0)
            && self.tilt_drift_rad_s == [0.0, 0.0]
            && self.heading_drift_rad_s == 0.0
            && self.vibration.iter().all(|v| v.amplitude_m == 0.0)
            && self.random_vibration.iter().all(|v| v.rms_m == 0.0)
    }

    /// A vehicle standing with its engine idling, after the real record
    /// `psins-lasergyro/lasergyro.imu` (a ring-laser IMU in a vehicle "with some
    /// disturbance": its zero-velocity innovations are 3 mm/s RMS, its two-vector heading moves
    /// by 5° between spans of 300 s and 1800 s):
    /// - sway of 5–25″ at 0.5–2.9 Hz, two sinusoids per axis (frequencies not round numbers:
    ///   a sinusoid with a whole number of cycles in a span of round length would leave the
    ///   span's mean rate untouched, which a real sway does not);
    /// - a tilt drift of 0.2° over 30 min, split equally between north and east; no heading
    ///   drift;
    /// - random horizontal displacement of 0.5 mm RMS at 0.3–2 Hz, vertical 0.2 mm RMS, 8
    ///   sinusoids each (about 4 mm/s and 1.5 mm/s RMS velocity).
    pub fn vehicle_idling() -> Self {
        use LevelAxis::*;
        let drift = 0.2 * DEG / 1800.0 / std::f64::consts::SQRT_2;
        BaseMotion {
            sway: vec![
                Sway::new(North, 20.0 * ARCSEC, 0.7137),
                Sway::new(North, 8.0 * ARCSEC, 2.2913),
                Sway::new(East, 25.0 * ARCSEC, 1.1071),
                Sway::new(East, 10.0 * ARCSEC, 2.8749),
                Sway::new(Up, 10.0 * ARCSEC, 0.5353),
                Sway::new(Up, 5.0 * ARCSEC, 1.6457),
            ],
            tilt_drift_rad_s: [drift, drift],
            heading_drift_rad_s: 0.0,
            vibration: Vec::new(),
            random_vibration: vec![
                RandomVibration::new(North, 0.5e-3, 0.3, 2.0),
                RandomVibration::new(East, 0.5e-3, 0.3, 2.0),
                RandomVibration::new(Up, 0.2e-3, 0.3, 2.0),
            ],
        }
    }

    /// The largest RMS velocity of the base along one axis \[m/s\] (sinusoids `ω d/√2`, random
    /// parts as [`RandomVibration::velocity_rms_m_s`]): what a zero-velocity measurement sees
    /// as noise.
    pub fn velocity_rms_m_s(&self) -> f64 {
        let mut v2 = [0.0f64; 3];
        for v in &self.vibration {
            let w = 2.0 * std::f64::consts::PI * v.frequency_hz * v.amplitude_m;
            v2[v.axis.index()] += 0.5 * w * w;
        }
        for r in &self.random_vibration {
            let s = r.velocity_rms_m_s();
            v2[r.axis.index()] += s * s;
        }
        v2.iter().fold(0.0f64, |a, &x| a.max(x)).sqrt()
    }

    /// Checks every component for a scenario sampled at `sample_rate_hz`: amplitudes finite and
    /// ≥ 0 (sway ≤ π), frequencies finite, ≥ 0 and at most the Nyquist frequency, bands
    /// ordered, 1 … [`MAX_RANDOM_COMPONENTS`] sinusoids, drift rates finite.
    pub fn validate(&self, sample_rate_hz: f64) -> Result<(), RigError> {
        let nyquist = 0.5 * sample_rate_hz;
        let freq = |f: f64, what: String| -> Result<(), RigError> {
            non_negative(f, || what.clone())?;
            if f > nyquist {
                return Err(RigError::OutOfRange {
                    what,
                    value: f,
                    min: 0.0,
                    max: nyquist,
                });
            }
            Ok(())
        };
        for (i, s) in self.sway.iter().enumerate() {
            let what = |f: &str| format!("base.sway[{i}].{f}");
            non_negative(s.amplitude_rad, || what("amplitude_rad"))?;
            if s.amplitude_rad > std::f64::consts::PI {
                return Err(RigError::OutOfRange {
                    what: what("amplitude_rad"),
                    value: s.amplitude_rad,
                    min: 0.0,
                    max: std::f64::consts::PI,
                });
            }
            freq(s.frequency_hz, what("frequency_hz"))?;
        }
        // Drifts beyond 1 rad/s and displacements beyond 1 m are no standing base; beyond
        // them the sums of a sample overflow.
        for (i, r) in self.tilt_drift_rad_s.iter().enumerate() {
            finite(*r, || format!("base.tilt_drift_rad_s[{i}]"))?;
            in_range(*r, -1.0, 1.0, || format!("base.tilt_drift_rad_s[{i}]"))?;
        }
        in_range(self.heading_drift_rad_s, -1.0, 1.0, || {
            "base.heading_drift_rad_s".into()
        })?;
        for (i, v) in self.vibration.iter().enumerate() {
            let what = |f: &str| format!("base.vibration[{i}].{f}");
            non_negative(v.amplitude_m, || what("amplitude_m"))?;
            in_range(v.amplitude_m, 0.0, 1.0, || what("amplitude_m"))?;
            freq(v.frequency_hz, what("frequency_hz"))?;
        }
        for (i, r) in self.random_vibration.iter().enumerate() {
            let what = |f: &str| format!("base.random_vibration[{i}].{f}");
            non_negative(r.rms_m, || what("rms_m"))?;
            in_range(r.rms_m, 0.0, 1.0, || what("rms_m"))?;
            freq(r.low_hz, what("low_hz"))?;
            freq(r.high_hz, what("high_hz"))?;
            if r.high_hz < r.low_hz {
                return Err(RigError::OutOfRange {
                    what: what("high_hz"),
                    value: r.high_hz,
                    min: r.low_hz,
                    max: nyquist,
                });
            }
            if !(1..=MAX_RANDOM_COMPONENTS).contains(&r.components) {
                return Err(RigError::OutOfRange {
                    what: what("components"),
                    value: f64::from(r.components),
                    min: 1.0,
                    max: f64::from(MAX_RANDOM_COMPONENTS),
                });
            }
        }
        Ok(())
    }

    /// This trial's base: the phases (and the random vibration's frequencies) drawn from
    /// `rng` — sway in order, then vibration, then each random vibration's sub-bands in order.
    pub fn realise<R: Rng + ?Sized>(&self, rng: &mut R) -> BaseRealisation {
        let two_pi = 2.0 * std::f64::consts::PI;
        let mut sway = Vec::with_capacity(self.sway.len());
        for s in &self.sway {
            let phase = two_pi * rng.random::<f64>();
            if s.amplitude_rad > 0.0 {
                sway.push(Component::new(
                    s.axis,
                    s.amplitude_rad,
                    s.frequency_hz,
                    phase,
                ));
            }
        }
        let mut vib = Vec::new();
        for v in &self.vibration {
            let phase = two_pi * rng.random::<f64>();
            if v.amplitude_m > 0.0 {
                vib.push(Component::new(v.axis, v.amplitude_m, v.frequency_hz, phase));
            }
        }
        for r in &self.random_vibration {
            let n = r.components.max(1);
            let w = (r.high_hz - r.low_hz) / f64::from(n);
            let amp = r.rms_m * (2.0 / f64::from(n)).sqrt();
            for k in 0..n {
                let f = r.low_hz + w * (f64::from(k) + rng.random::<f64>());
                let phase = two_pi * rng.random::<f64>();
                if amp > 0.0 {
                    vib.push(Component::new(r.axis, amp, f, phase));
                }
            }
        }
        let mut drift = Vector3::zeros();
        drift[LevelAxis::North.index()] = self.tilt_drift_rad_s[0];
        drift[LevelAxis::East.index()] = self.tilt_drift_rad_s[1];
        drift[LevelAxis::Up.index()] = self.heading_drift_rad_s;
        let max_omega = sway
            .iter()
            .chain(&vib)
            .fold(0.0f64, |m, c| m.max(c.omega_rad_s));
        BaseRealisation {
            drift,
            max_omega,
            std_hh: f64::NAN,
            sway_axis: by_axis(&sway),
            vib_axis: by_axis(&vib),
            sway,
            vib,
        }
    }
}

/// One realised sinusoid `amp · sin(ω t + phase)` along ONHE axis `axis`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Component {
    /// ONHE index of the axis.
    pub axis: usize,
    /// Amplitude \[rad\] (sway) or \[m\] (vibration).
    pub amplitude: f64,
    /// Angular frequency ω \[rad/s\].
    pub omega_rad_s: f64,
    /// Phase \[rad\].
    pub phase_rad: f64,
}

impl Component {
    fn new(axis: LevelAxis, amplitude: f64, frequency_hz: f64, phase_rad: f64) -> Self {
        Component {
            axis: axis.index(),
            amplitude,
            omega_rad_s: 2.0 * std::f64::consts::PI * frequency_hz,
            phase_rad,
        }
    }
}

/// One trial's base motion: every sinusoid with its phase drawn ([`BaseMotion::realise`]).
#[derive(Debug, Clone, PartialEq)]
pub struct BaseRealisation {
    sway: Vec<Component>,
    vib: Vec<Component>,
    drift: Vector3<f64>,
    max_omega: f64,
    /// The half-width of a standard quadrature piece \[s\] ([`Self::prepare`]).
    std_hh: f64,
    /// The components grouped by axis, for the evaluation.
    sway_axis: [Vec<Fast>; 3],
    vib_axis: [Vec<Fast>; 3],
}

/// A component in the form the evaluation wants: `a`, `a ω`, `a ω²`, and `sincos(ω x_j hh)` at
/// the two positive GL5 nodes of the standard piece.
#[derive(Debug, Clone, PartialEq)]
struct Fast {
    amp: f64,
    amp_w: f64,
    amp_w2: f64,
    omega: f64,
    phase: f64,
    rot: [(f64, f64); 2],
}

impl Fast {
    /// `(sin, cos)` of the phase at the nodes `mid + hh·(0, −x₀, x₀, −x₁, x₁)`: one `sin_cos`
    /// at `mid`, the others by the addition theorem with the offsets' rotations (`rot` for
    /// the standard piece).
    #[inline(always)]
    fn nodes(&self, mid: f64, rot: [(f64, f64); 2]) -> [(f64, f64); 5] {
        let (s0, c0) = (self.omega * mid + self.phase).sin_cos();
        let [(s1, c1), (s2, c2)] = rot;
        [
            (s0, c0),
            (s0 * c1 - c0 * s1, c0 * c1 + s0 * s1),
            (s0 * c1 + c0 * s1, c0 * c1 - s0 * s1),
            (s0 * c2 - c0 * s2, c0 * c2 + s0 * s2),
            (s0 * c2 + c0 * s2, c0 * c2 - s0 * s2),
        ]
    }

    fn rot(&self, hh: f64, x: [f64; 2]) -> [(f64, f64); 2] {
        [
            (self.omega * x[0] * hh).sin_cos(),
            (self.omega * x[1] * hh).sin_cos(),
        ]
    }
}

fn by_axis(cs: &[Component]) -> [Vec<Fast>; 3] {
    let mut out: [Vec<Fast>; 3] = Default::default();
    for c in cs {
        out[c.axis].push(Fast {
            amp: c.amplitude,
            amp_w: c.amplitude * c.omega_rad_s,
            amp_w2: c.amplitude * c.omega_rad_s * c.omega_rad_s,
            omega: c.omega_rad_s,
            phase: c.phase_rad,
            rot: [(0.0, 1.0); 2],
        });
    }
    out
}

/// The base at an instant (ONHE components unless said otherwise).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseState {
    /// The rotation vector β of the base from its nominal position \[rad\].
    pub rotation_vector_rad: Vector3<f64>,
    /// `B = exp(−[β×])`: ONHE → base axes (`x_base = B x_onhe`).
    pub onhe_to_base: Matrix3<f64>,
    /// The base's angular rate relative to ONHE, base axes: `J_l(−β) β̇` \[rad/s\].
    pub rate_base_rad_s: Vector3<f64>,
    /// The sensor's displacement r \[m\].
    pub displacement_m: Vector3<f64>,
    /// Its velocity ṙ \[m/s\].
    pub velocity_m_s: Vector3<f64>,
    /// Its acceleration r̈ \[m/s²\].
    pub acceleration_m_s2: Vector3<f64>,
}

/// The sums of the sinusoids at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Sums {
    beta: Vector3<f64>,
    beta_dot: Vector3<f64>,
    r: Vector3<f64>,
    v: Vector3<f64>,
    a: Vector3<f64>,
}

/// `exp(−[β×])` and `J_l(−β)` as `I − α[β×] + b[β×]²`, `I − b[β×] + c[β×]²`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rot {
    beta: Vector3<f64>,
    alpha: f64,
    b: f64,
    c: f64,
}

impl Rot {
    #[inline(always)]
    fn new(beta: Vector3<f64>) -> Self {
        let t2 = beta.norm_squared();
        let (alpha, b, c) = if t2 < 0.0025 {
            // Power series; the first omitted terms are below 10⁻²⁰ at |β| = 0.05.
            (
                1.0 - t2 / 6.0 * (1.0 - t2 / 20.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0))),
                0.5 - t2 / 24.0 * (1.0 - t2 / 30.0 * (1.0 - t2 / 56.0 * (1.0 - t2 / 90.0))),
                1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0 * (1.0 - t2 / 72.0 * (1.0 - t2 / 110.0))),
            )
        } else {
            // Half-angle form of (1 − cos t)/t²: no cancellation.
            let t = t2.sqrt();
            let (s, sh) = (t.sin(), (0.5 * t).sin());
            (s / t, 2.0 * sh * sh / t2, (t - s) / (t2 * t))
        };
        Rot { beta, alpha, b, c }
    }

    /// `exp(−[β×]) x`.
    #[inline(always)]
    fn rotate(&self, x: &Vector3<f64>) -> Vector3<f64> {
        let bx = self.beta.cross(x);
        x - bx * self.alpha + self.beta.cross(&bx) * self.b
    }

    /// `J_l(−β) d`.
    #[inline(always)]
    fn jacobian(&self, d: &Vector3<f64>) -> Vector3<f64> {
        let bd = self.beta.cross(d);
        d - bd * self.b + self.beta.cross(&bd) * self.c
    }

    fn matrix(&self) -> Matrix3<f64> {
        Matrix3::from_columns(&[
            self.rotate(&Vector3::x()),
            self.rotate(&Vector3::y()),
            self.rotate(&Vector3::z()),
        ])
    }
}

/// The quantities of the base at a quadrature node that the integrands need: `u_w = J_l(−β)β̇
/// + B ω_n` (base axes) and `u_f = B (g_n + r̈ + 2 ω_n × ṙ)` (base axes).
#[inline(always)]
pub(super) fn node_terms(
    s: &Sums,
    w_n: &Vector3<f64>,
    g_n: &Vector3<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    let rot = Rot::new(s.beta);
    let u_w = rot.jacobian(&s.beta_dot) + rot.rotate(w_n);
    let f_n = g_n + s.a + w_n.cross(&s.v) * 2.0;
    (u_w, rot.rotate(&f_n))
}

/// [`node_terms`] with `B` itself and the velocity ṙ (ONHE): the truth at an instant.
pub(super) fn instant_terms(
    s: &Sums,
    w_n: &Vector3<f64>,
    g_n: &Vector3<f64>,
) -> (Matrix3<f64>, Vector3<f64>, Vector3<f64>, Vector3<f64>) {
    let (u_w, u_f) = node_terms(s, w_n, g_n);
    (Rot::new(s.beta).matrix(), u_w, u_f, s.v)
}

/// The largest phase of the fastest component over one quadrature piece \[rad\] (module docs).
pub(super) const MAX_PIECE_PHASE_RAD: f64 = 0.5;

impl BaseRealisation {
    /// The realised angular sway components (amplitudes \[rad\]).
    pub fn sway(&self) -> &[Component] {
        &self.sway
    }

    /// The realised vibration components, sinusoids and random parts (amplitudes \[m\]).
    pub fn vibration(&self) -> &[Component] {
        &self.vib
    }

    /// The drift rate ρ (ONHE) \[rad/s\].
    pub fn drift_rad_s(&self) -> Vector3<f64> {
        self.drift
    }

    /// The largest angular frequency of any component \[rad/s\].
    pub fn max_omega_rad_s(&self) -> f64 {
        self.max_omega
    }

    /// The number of quadrature pieces for an interval of `len_s` seconds.
    #[inline]
    pub(super) fn pieces(&self, len_s: f64) -> usize {
        ((len_s * self.max_omega / MAX_PIECE_PHASE_RAD).ceil() as usize).max(1)
    }

    /// The sums at `t`.
    #[inline]
    pub(super) fn sums(&self, t: f64) -> Sums {
        let mut s = Sums {
            beta: self.drift * t,
            beta_dot: self.drift,
            ..Sums::default()
        };
        for i in 0..3 {
            for f in &self.sway_axis[i] {
                let (sn, cs) = (f.omega * t + f.phase).sin_cos();
                s.beta[i] += f.amp * sn;
                s.beta_dot[i] += f.amp_w * cs;
            }
            for f in &self.vib_axis[i] {
                let (sn, cs) = (f.omega * t + f.phase).sin_cos();
                s.r[i] += f.amp * sn;
                s.v[i] += f.amp_w * cs;
                s.a[i] -= f.amp_w2 * sn;
            }
        }
        s
    }

    /// Sets the standard quadrature piece for samples of `dt_s`: [`Self::pieces`]`(dt_s)`
    /// pieces of half-width `hh`, returned as `(pieces, hh)`; [`Self::sums_gl5`] at that `hh`
    /// takes the nodes' rotations from a table. `x` are the two positive GL5 abscissae.
    pub(super) fn prepare(&mut self, dt_s: f64, x: [f64; 2]) -> (usize, f64) {
        let m = self.pieces(dt_s);
        let hh = dt_s / (2 * m) as f64;
        self.std_hh = hh;
        for f in self
            .sway_axis
            .iter_mut()
            .chain(&mut self.vib_axis)
            .flatten()
        {
            f.rot = f.rot(hh, x);
        }
        (m, hh)
    }

    /// The sums at the 5 Gauss–Legendre nodes `mid + hh·x_j` (the order of `GL5`, `x` its two
    /// positive abscissae): one `sin_cos` per component at `mid`, the other nodes by the
    /// addition theorem.
    #[inline]
    pub(super) fn sums_gl5(&self, mid: f64, hh: f64, x: [f64; 2]) -> [Sums; 5] {
        let mut out = [Sums::default(); 5];
        let offs = [0.0, -x[0] * hh, x[0] * hh, -x[1] * hh, x[1] * hh];
        for (o, d) in out.iter_mut().zip(offs) {
            o.beta = self.drift * (mid + d);
            o.beta_dot = self.drift;
        }
        let cached = hh == self.std_hh;
        for i in 0..3 {
            let (mut b, mut bd) = ([0.0f64; 5], [0.0f64; 5]);
            for f in &self.sway_axis[i] {
                let rot = if cached { f.rot } else { f.rot(hh, x) };
                for (j, (sn, cs)) in f.nodes(mid, rot).into_iter().enumerate() {
                    b[j] += f.amp * sn;
                    bd[j] += f.amp_w * cs;
                }
            }
            let (mut r, mut v, mut a) = ([0.0f64; 5], [0.0f64; 5], [0.0f64; 5]);
            for f in &self.vib_axis[i] {
                let rot = if cached { f.rot } else { f.rot(hh, x) };
                for (j, (sn, cs)) in f.nodes(mid, rot).into_iter().enumerate() {
                    r[j] += f.amp * sn;
                    v[j] += f.amp_w * cs;
                    a[j] -= f.amp_w2 * sn;
                }
            }
            for (j, o) in out.iter_mut().enumerate() {
                o.beta[i] += b[j];
                o.beta_dot[i] += bd[j];
                o.r[i] = r[j];
                o.v[i] = v[j];
                o.a[i] = a[j];
            }
        }
        out
    }

    /// The base at `t` \[s\].
    pub fn state(&self, t: f64) -> BaseState {
        let s = self.sums(t);
        let rot = Rot::new(s.beta);
        BaseState {
            rotation_vector_rad: s.beta,
            onhe_to_base: rot.matrix(),
            rate_base_rad_s: rot.jacobian(&s.beta_dot),
            displacement_m: s.r,
            velocity_m_s: s.v,
            acceleration_m_s2: s.a,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The nodes by the addition theorem equal the direct evaluation, cached or not.
    #[test]
    fn nodes_by_addition_equal_the_direct_sums() {
        let mut b = BaseMotion::vehicle_idling();
        b.vibration.push(Vibration::new(LevelAxis::Up, 5e-6, 21.3));
        b.heading_drift_rad_s = 1e-5;
        let mut r = b.realise(&mut rand_chacha::ChaCha8Rng::seed_from_u64(3));
        let x = [0.538_469_310_105_683_1, 0.906_179_845_938_664];
        let (m, hh) = r.prepare(0.01, x);
        assert_eq!(m, 3);
        for (mid, hh) in [(123.4567, hh), (5.0, 0.0031)] {
            let got = r.sums_gl5(mid, hh, x);
            let offs = [0.0, -x[0], x[0], -x[1], x[1]];
            for (g, o) in got.iter().zip(offs) {
                let want = r.sums(mid + o * hh);
                let d = |a: Vector3<f64>, b: Vector3<f64>| (a - b).norm() / b.norm().max(1e-300);
                assert!(d(g.beta, want.beta) < 1e-12, "{:?} {:?}", g.beta, want.beta);
                assert!(d(g.beta_dot, want.beta_dot) < 1e-12);
                assert!(d(g.r, want.r) < 1e-12);
                assert!(d(g.v, want.v) < 1e-12, "{:?} {:?}", g.v, want.v);
                assert!(d(g.a, want.a) < 1e-12, "{:?} {:?}", g.a, want.a);
            }
        }
    }
}
