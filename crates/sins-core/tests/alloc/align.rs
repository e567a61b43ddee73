//! Alignment on a standing, disturbed base (`sins_core::align`):
//!
//! - a synthetic base with angular sway and a slow tilt drift, exact increments and
//!   navigation-grade noise: the Kalman method's heading error against its own σ over 100
//!   seeded trials; the inertial method's heading against the span, beside the two-vector
//!   method's;
//! - the real record `psins-lasergyro/lasergyro.imu` of `$SINS_DATA_DIR` (default
//!   `../shared/data` from the repository root): the three spans 0–300 s, 0–600 s and the
//!   whole record agree within their σ;
//! - no allocation from construction to result.
//!
//! In the allocation-test binary: its counting allocator checks the streaming path.

use std::path::PathBuf;

use sins_testkit::alloc::allocations_of;

use nalgebra::{Matrix3, Vector3};
use sins_core::align::{AlignConfig, AlignError, AlignMethod, Aligner, Alignment};
use sins_core::attitude::wrap_pi;
use sins_core::prelude::*;

// ---------------------------------------------------------------------------------------------
// A seeded normal generator: xorshift64* and Box–Muller (sins-core has no rand dependency).

struct Normal {
    state: u64,
    spare: Option<f64>,
}

impl Normal {
    fn new(seed: u64) -> Self {
        // SplitMix64 of the seed, so that neighbouring seeds give unrelated streams.
        let mut z = seed.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        Normal {
            state: (z ^ (z >> 31)) | 1,
            spare: None,
        }
    }

    /// Uniform in (0, 1).
    fn uniform(&mut self) -> f64 {
        self.state ^= self.state >> 12;
        self.state ^= self.state << 25;
        self.state ^= self.state >> 27;
        let x = self.state.wrapping_mul(0x2545_F491_4F6C_DD1D);
        ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn sample(&mut self) -> f64 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let (u1, u2) = (self.uniform(), self.uniform());
        let r = (-2.0 * u1.ln()).sqrt();
        let a = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some(r * a.sin());
        r * a.cos()
    }

    fn vector(&mut self) -> Vector3<f64> {
        Vector3::new(self.sample(), self.sample(), self.sample())
    }
}

// ---------------------------------------------------------------------------------------------
// The disturbed base: heading, pitch and roll as functions of time, exact increments.

/// One sinusoid `a sin(2π f t + p)` \[rad\].
#[derive(Clone, Copy)]
struct Sway {
    amp_rad: f64,
    freq_hz: f64,
    phase_rad: f64,
}

impl Sway {
    fn value_rate(&self, t: f64) -> (f64, f64) {
        let w = 2.0 * std::f64::consts::PI * self.freq_hz;
        let x = w * t + self.phase_rad;
        (self.amp_rad * x.sin(), self.amp_rad * w * x.cos())
    }
}

/// A base standing at `site`: every Euler angle is its mean plus sways (two per angle: the
/// fast sway and the slow tilt drift, a sway of a very long period).
struct Base {
    site: Site,
    frame: LocalFrame,
    mean: Euler,
    sways: [[Sway; 2]; 3],
    gyro_bias_rad_s: Vector3<f64>,
    accel_bias_m_s2: Vector3<f64>,
    arw: f64,
    vrw: f64,
}

impl Base {
    /// Euler angles and their rates at `t`.
    fn euler(&self, t: f64) -> (Euler, Vector3<f64>) {
        let mut e = self.mean.to_vector();
        let mut r = Vector3::zeros();
        for (i, sw) in self.sways.iter().enumerate() {
            for s in sw {
                let (v, d) = s.value_rate(t);
                e[i] += v;
                r[i] += d;
            }
        }
        (Euler::new(e.x, e.y, e.z), r)
    }

    fn attitude(&self, t: f64) -> Attitude {
        Attitude::from_euler(self.frame, self.euler(t).0)
    }

    /// The sensor's rate against inertial space \[rad/s\] and the specific force \[m/s²\], sensor
    /// axes (forward, left, up), at `t`.
    fn rate_force(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let (e, d) = self.euler(t);
        let (sr, cr) = e.roll_rad.sin_cos();
        let (sp, cp) = e.pitch_rad.sin_cos();
        let (psi_d, th_d, ga_d) = (d.x, d.y, d.z);
        // Body rate of the z-y-x Euler angles in forward-right-down axes, then (x, −y, −z).
        let p = ga_d - psi_d * sp;
        let q = th_d * cr + psi_d * sr * cp;
        let r = -th_d * sr + psi_d * cr * cp;
        let c = Attitude::from_euler(self.frame, e).dcm();
        let w_nb = Vector3::new(p, -q, -r);
        let w = w_nb + c * self.site.earth_rate(self.frame);
        let f = c * self.site.specific_force(self.frame);
        (w, f)
    }

    /// The increments of the sample over `[t0, t0 + dt]`: Gauss–Legendre quadrature with three
    /// nodes (exact to degree 5: the 2-Hz sway at 100 Hz leaves 10⁻¹² of the increment), plus
    /// biases and white noise.
    fn sample(&self, t0: f64, dt: f64, rng: &mut Normal) -> (Vector3<f64>, Vector3<f64>) {
        const GL: [(f64, f64); 3] = [
            (-0.774_596_669_241_483_4, 5.0 / 9.0),
            (0.0, 8.0 / 9.0),
            (0.774_596_669_241_483_4, 5.0 / 9.0),
        ];
        let (mut a, mut u) = (Vector3::zeros(), Vector3::zeros());
        for (x, w) in GL {
            let (wi, fi) = self.rate_force(t0 + 0.5 * dt * (1.0 + x));
            a += wi * (0.5 * dt * w);
            u += fi * (0.5 * dt * w);
        }
        a += self.gyro_bias_rad_s * dt + rng.vector() * (self.arw * dt.sqrt());
        u += self.accel_bias_m_s2 * dt + rng.vector() * (self.vrw * dt.sqrt());
        (a, u)
    }
}

const DT: f64 = 0.01;
const ARW: f64 = 0.002 * DEG_PER_SQRT_HOUR;
const VRW: f64 = 5.0 * MICRO_G_PER_SQRT_HZ;

fn config() -> AlignConfig {
    let mut cfg = AlignConfig::default();
    cfg.frame = LocalFrame::Ned;
    cfg.gyro_arw_rad_sqrt_s = ARW;
    cfg.accel_vrw_m_s_sqrt_s = VRW;
    // The synthetic base has no lever arm: its velocity is exactly zero.
    cfg.zero_velocity_sigma_m_s = 1e-3;
    cfg
}

/// A random disturbed base: heading anywhere, a few degrees of tilt, sway of 1–4 arcmin at
/// 0.1–2 Hz about every axis, and a slow tilt drift (0.05–0.15° over a period of 2000–4000 s,
/// i.e. up to ~1 deg/h of base rate, as on the real record); the biases drawn from the
/// configured priors.
fn random_base(rng: &mut Normal, cfg: &AlignConfig) -> Base {
    let lat = (20.0 + 40.0 * rng.uniform()) * DEG;
    let mean = Euler::new(
        (360.0 * rng.uniform() - 180.0) * DEG,
        (4.0 * rng.uniform() - 2.0) * DEG,
        (4.0 * rng.uniform() - 2.0) * DEG,
    );
    let two_pi = 2.0 * std::f64::consts::PI;
    let mut sways = [[Sway {
        amp_rad: 0.0,
        freq_hz: 0.0,
        phase_rad: 0.0,
    }; 2]; 3];
    for (i, s) in sways.iter_mut().enumerate() {
        s[0] = Sway {
            amp_rad: (1.0 + 3.0 * rng.uniform()) * ARCMIN,
            freq_hz: 0.1 + 1.9 * rng.uniform(),
            phase_rad: two_pi * rng.uniform(),
        };
        // The drift in pitch and roll only.
        s[1] = Sway {
            amp_rad: if i == 0 {
                0.0
            } else {
                (0.05 + 0.1 * rng.uniform()) * DEG
            },
            freq_hz: 1.0 / (2000.0 + 2000.0 * rng.uniform()),
            phase_rad: two_pi * rng.uniform(),
        };
    }
    Base {
        site: Site::new(lat, 100.0).unwrap(),
        frame: cfg.frame,
        mean,
        sways,
        gyro_bias_rad_s: rng.vector() * cfg.gyro_bias_sigma_rad_s,
        accel_bias_m_s2: rng.vector() * cfg.accel_bias_sigma_m_s2,
        arw: ARW,
        vrw: VRW,
    }
}

#[test]
fn euler_rates_of_the_generator_match_the_attitude() {
    let cfg = config();
    let mut rng = Normal::new(7);
    let mut base = random_base(&mut rng, &cfg);
    base.sways[0][0].amp_rad = 0.3; // large angles make a convention error visible
    base.sways[1][0].amp_rad = 0.2;
    for t in [0.3, 1.7, 12.9] {
        let h = 1e-5;
        let (c, cp, cm) = (
            base.attitude(t).dcm(),
            base.attitude(t + h).dcm(),
            base.attitude(t - h).dcm(),
        );
        // Ċ = −[ω_nb×] C for C = C_sensor←local.
        let wx = -(cp - cm) / (2.0 * h) * c.transpose();
        let w_fd = Vector3::new(wx[(2, 1)], wx[(0, 2)], wx[(1, 0)]);
        let (w, _) = base.rate_force(t);
        let w_nb = w - c * base.site.earth_rate(base.frame);
        assert!((w_nb - w_fd).norm() < 1e-8, "{t}: {w_nb:?} {w_fd:?}");
    }
}

/// Feeds `seconds` of the base to `aligners` (each takes samples until its own span ends).
fn run(base: &Base, rng: &mut Normal, aligners: &mut [(f64, Aligner)], seconds: f64) {
    let n = (seconds / DT).round() as usize;
    for k in 0..n {
        let t0 = k as f64 * DT;
        let (a, u) = base.sample(t0, DT, rng);
        for (span, al) in aligners.iter_mut() {
            if t0 + 0.5 * DT < *span {
                al.push(DT, &a, &u).unwrap();
            }
        }
    }
}

fn heading_error(r: &Alignment, base: &Base) -> f64 {
    wrap_pi(r.euler.heading_rad - base.attitude(r.span_s).euler().heading_rad)
}

#[test]
fn kalman_heading_error_matches_its_sigma_on_a_disturbed_base() {
    let cfg = config();
    let trials = 100;
    let span = 300.0;
    let (mut sq, mut sig, mut worst) = (0.0, 0.0, 0.0_f64);
    let (mut sq_i, mut sig_i, mut worst_i) = (0.0, 0.0, 0.0_f64);
    let mut pitch_sq = 0.0;
    let mut pitch_sig = 0.0;
    for trial in 0..trials {
        let mut rng = Normal::new(1000 + trial);
        let base = random_base(&mut rng, &cfg);
        let mut al = [(span, Aligner::new(base.site, cfg).unwrap())];
        run(&base, &mut rng, &mut al, span);
        let k = al[0].1.finish().unwrap();
        let e = heading_error(&k, &base);
        let s = k.std_dev.heading_rad;
        assert!(
            e.abs() < 3.0 * s,
            "trial {trial}: heading error {:.3}′, σ {:.3}′",
            e / ARCMIN,
            s / ARCMIN
        );
        sq += e * e;
        sig += s;
        worst = worst.max(e.abs() / s);
        let ep = k.euler.pitch_rad - base.attitude(span).euler().pitch_rad;
        pitch_sq += ep * ep;
        pitch_sig += k.std_dev.pitch_rad;
        let i = al[0].1.finish_with(AlignMethod::Inertial).unwrap();
        let ei = heading_error(&i, &base);
        sq_i += ei * ei;
        sig_i += i.std_dev.heading_rad;
        worst_i = worst_i.max(ei.abs() / i.std_dev.heading_rad);
    }
    let n = trials as f64;
    let (rms, mean_sigma) = ((sq / n).sqrt(), sig / n);
    let (rms_i, mean_sigma_i) = ((sq_i / n).sqrt(), sig_i / n);
    println!(
        "Kalman, {trials} trials of {span} s: heading RMS {:.3}′, mean σ {:.3}′ (ratio {:.3}), \
         worst |error|/σ {worst:.2}; pitch RMS {:.3}″, mean σ {:.3}″",
        rms / ARCMIN,
        mean_sigma / ARCMIN,
        rms / mean_sigma,
        (pitch_sq / n).sqrt() / ARCSEC,
        pitch_sig / n / ARCSEC
    );
    println!(
        "inertial: heading RMS {:.3}′, mean σ {:.3}′ (ratio {:.3}), worst |error|/σ {worst_i:.2}",
        rms_i / ARCMIN,
        mean_sigma_i / ARCMIN,
        rms_i / mean_sigma_i
    );
    assert!(
        (rms / mean_sigma - 1.0).abs() < 0.15,
        "RMS {rms} vs mean σ {mean_sigma}"
    );
}

#[test]
fn inertial_heading_does_not_depend_on_the_span() {
    let cfg = config();
    let spans = [300.0, 600.0, 1200.0];
    let mut rng = Normal::new(42);
    let mut base = random_base(&mut rng, &cfg);
    // A pronounced drift: 0.15° in pitch and roll over a 2400-s period.
    for i in 1..3 {
        base.sways[i][1].amp_rad = 0.15 * DEG;
        base.sways[i][1].freq_hz = 1.0 / 2400.0;
    }
    let mut al: Vec<(f64, Aligner)> = spans
        .iter()
        .map(|&s| (s, Aligner::new(base.site, cfg).unwrap()))
        .collect();
    run(&base, &mut rng, &mut al, 1200.0);
    let mut e_inertial = Vec::new();
    let mut e_two = Vec::new();
    for (span, a) in &al {
        let i = a.finish_with(AlignMethod::Inertial).unwrap();
        let k = a.finish().unwrap();
        let t = a.finish_with(AlignMethod::TwoVector).unwrap();
        let (ei, ek, et) = (
            heading_error(&i, &base),
            heading_error(&k, &base),
            heading_error(&t, &base),
        );
        println!(
            "span {span:6.0} s: heading error inertial {:+.3}′ (σ {:.3}′), Kalman {:+.3}′ (σ {:.3}′), two-vector {:+.3}′ (σ {:.3}′)",
            ei / ARCMIN,
            i.std_dev.heading_rad / ARCMIN,
            ek / ARCMIN,
            k.std_dev.heading_rad / ARCMIN,
            et / ARCMIN,
            t.std_dev.heading_rad / ARCMIN
        );
        assert!(ei.abs() < 3.0 * i.std_dev.heading_rad);
        e_inertial.push(ei);
        e_two.push(et);
    }
    let spread = |v: &[f64]| {
        v.iter().cloned().fold(f64::MIN, f64::max) - v.iter().cloned().fold(f64::MAX, f64::min)
    };
    let (si, st) = (spread(&e_inertial), spread(&e_two));
    println!(
        "spread over the spans: inertial {:.3}′, two-vector {:.3}′",
        si / ARCMIN,
        st / ARCMIN
    );
    assert!(si < 5.0 * ARCMIN, "{}", si / ARCMIN);
    assert!(
        st > 30.0 * ARCMIN && st > 10.0 * si,
        "{} {}",
        st / ARCMIN,
        si / ARCMIN
    );
}

#[test]
fn bad_spans_and_a_moving_base_are_named() {
    let cfg = config();
    let mut rng = Normal::new(3);
    let base = random_base(&mut rng, &cfg);
    let mut al = [(20.0, Aligner::new(base.site, cfg).unwrap())];
    run(&base, &mut rng, &mut al, 20.0);
    let a = &al[0].1;
    for (m, min) in [(AlignMethod::Inertial, 30.0), (AlignMethod::Kalman, 90.0)] {
        match a.finish_with(m) {
            Err(e @ AlignError::SpanTooShort { min_span_s, .. }) => {
                assert_eq!(min_span_s, min);
                let msg = e.to_string();
                assert!(msg.contains(m.name()) && msg.contains("too short"), "{msg}");
            }
            other => panic!("{other:?}"),
        }
    }
    // A vehicle that drives: the specific force has a 2 m/s² horizontal part for 5 s.
    let mut a = Aligner::new(base.site, cfg).unwrap();
    let mut err = None;
    for k in 0..20_000 {
        let (dth, mut dv) = base.sample(k as f64 * DT, DT, &mut rng);
        if (5000..5500).contains(&k) {
            dv.x += 2.0 * DT;
        }
        if let Err(e) = a.push(DT, &dth, &dv) {
            err = Some(e);
            break;
        }
    }
    match err {
        Some(e @ AlignError::MovingBase { at_s, .. }) => {
            assert!(at_s > 50.0 && at_s < 56.0, "{e}");
            assert!(e.to_string().contains("moving"));
        }
        other => panic!("{other:?}"),
    }
}

// ---------------------------------------------------------------------------------------------
// The real record.

fn lasergyro_file() -> Option<PathBuf> {
    sins_testkit::data::lasergyro_file()
}

/// The PSINS text format (see `psins-lasergyro/README.md`): `%` comments, three header rows,
/// then `dθ_x dθ_y dθ_z dv_x dv_y dv_z` per sample in LSBs; sensor axes right, forward, up.
struct Record {
    latitude_rad: f64,
    height_m: f64,
    ts_s: f64,
    /// (dθ \[rad\], dv \[m/s\]) in (forward, left, up) axes.
    samples: Vec<(Vector3<f64>, Vector3<f64>)>,
}

fn read_record(text: &str) -> Record {
    let mut header: Vec<Vec<f64>> = Vec::new();
    let mut samples = Vec::new();
    let flu_from_rfu = Matrix3::new(0.0, 1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, 1.0);
    let (mut gyro_lsb, mut accel_lsb) = (Vector3::zeros(), Vector3::zeros());
    for line in text.lines() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('%') {
            continue;
        }
        let v: Vec<f64> = line
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        assert_eq!(v.len(), 6, "{line}");
        if header.len() < 3 {
            header.push(v);
            if header.len() == 3 {
                let g = header[1][5];
                gyro_lsb = Vector3::new(header[2][0], header[2][1], header[2][2]) * ARCSEC;
                accel_lsb = Vector3::new(header[2][3], header[2][4], header[2][5]) * (1e-6 * g);
            }
            continue;
        }
        let dth = Vector3::new(v[0], v[1], v[2]).component_mul(&gyro_lsb);
        let dv = Vector3::new(v[3], v[4], v[5]).component_mul(&accel_lsb);
        samples.push((flu_from_rfu * dth, flu_from_rfu * dv));
    }
    Record {
        latitude_rad: header[1][0] * DEG,
        height_m: header[1][2],
        ts_s: header[1][4] * 1e-3,
        samples,
    }
}

#[test]
fn lasergyro_spans_agree_within_their_sigma() {
    let Some(path) = lasergyro_file() else {
        return;
    };
    let rec = read_record(&std::fs::read_to_string(&path).unwrap());
    assert_eq!(rec.samples.len(), 184_718);
    assert!((rec.latitude_rad / DEG - 34.246).abs() < 0.01);
    let site = Site::new(rec.latitude_rad, rec.height_m).unwrap();
    let mut cfg = AlignConfig::default();
    cfg.frame = LocalFrame::Ned;
    let whole = rec.samples.len() as f64 * rec.ts_s;
    let spans = [300.0, 600.0, whole];
    let mut results: Vec<[Alignment; 3]> = Vec::new();
    for &span in &spans {
        let n = ((span / rec.ts_s).round() as usize).min(rec.samples.len());
        let mut a = Aligner::new(site, cfg).unwrap();
        for (dth, dv) in &rec.samples[..n] {
            a.push(rec.ts_s, dth, dv).unwrap();
        }
        let r = [
            a.finish_with(AlignMethod::TwoVector).unwrap(),
            a.finish_with(AlignMethod::Inertial).unwrap(),
            a.finish().unwrap(),
        ];
        let k = r[2].convergence.kalman.unwrap();
        println!(
            "0–{span:.0} s: heading two-vector {:.3}° (σ {:.3}′) | inertial {:.4}° ± {:.3}′ | \
             Kalman {:.4}° ± {:.3}′; pitch {:.4}° roll {:.4}° (Kalman); inertial residual {:.4} m/s; \
             Kalman innovation RMS {:.4} m/s, NIS {:.2}, gyro bias {:.4?} deg/h, accel bias {:.1?} µg",
            r[0].euler.heading_rad / DEG,
            r[0].std_dev.heading_rad / ARCMIN,
            r[1].euler.heading_rad / DEG,
            r[1].std_dev.heading_rad / ARCMIN,
            r[2].euler.heading_rad / DEG,
            r[2].std_dev.heading_rad / ARCMIN,
            r[2].euler.pitch_rad / DEG,
            r[2].euler.roll_rad / DEG,
            r[1].convergence.inertial_residual_rms_m_s.unwrap(),
            k.innovation_rms_m_s,
            k.nis_mean,
            (k.gyro_bias_rad_s / DEG_PER_HOUR).as_slice(),
            (k.accel_bias_m_s2 / MICRO_G).as_slice(),
        );
        results.push(r);
    }
    // The two-vector figures of the issue: 83.3°, 85.1°, 88.6°.
    for (r, want) in results.iter().zip([83.3, 85.1, 88.6]) {
        assert!((r[0].euler.heading_rad / DEG - want).abs() < 0.1);
    }
    for m in [1, 2] {
        for i in 0..3 {
            for j in i + 1..3 {
                let (a, b) = (&results[i][m], &results[j][m]);
                let d = wrap_pi(a.euler.heading_rad - b.euler.heading_rad);
                let s = a.std_dev.heading_rad.hypot(b.std_dev.heading_rad);
                assert!(
                    d.abs() < s,
                    "{}: spans {i} and {j} differ by {:.3}′, combined σ {:.3}′",
                    a.method.name(),
                    d / ARCMIN,
                    s / ARCMIN
                );
            }
        }
    }
}

#[test]
fn streaming_alignment_does_not_allocate() {
    let cfg = config();
    let mut rng = Normal::new(11);
    let base = random_base(&mut rng, &cfg);
    let n = allocations_of(|| {
        let mut a = Aligner::new(base.site, cfg).unwrap();
        let mut epochs = 0;
        for k in 0..12_000 {
            let (dth, dv) = base.sample(k as f64 * DT, DT, &mut rng);
            epochs += a.push(DT, &dth, &dv).unwrap().is_some() as u32;
        }
        let r = [
            a.finish().unwrap(),
            a.finish_with(AlignMethod::Inertial).unwrap(),
            a.finish_with(AlignMethod::TwoVector).unwrap(),
        ];
        (epochs, r)
    });
    assert_eq!(n, 0, "{n} allocations");
}
