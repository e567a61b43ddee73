//! The `Paper` model on many independent trials at once, several per SIMD register.
//!
//! A Monte Carlo run solves the same small problem — eqs. (7) and (13) by Greville's
//! pseudo-inverse (eqs. 8 and 14), two-vector alignments (eq. 1) — for thousands of trials.
//! One trial is serial, branchy code at a few thousand flops; [`PaperBatch`] runs `L` trials in
//! the lanes of a lane vector `F64s<L>` (`L` values side by side), so every instruction does the work of
//! `L` trials (`L` = 8 with AVX2 or AVX-512, chosen at run time by [`Simd::detect`]).
//!
//! The lanes compute what [`Procedure`] computes with the same operations in the same order
//! (the entries Greville's recursion knows to be zero are skipped, which adds exact zeros), so
//! every lane width gives the same bits as [`Simd::Scalar`], and those are [`Procedure`]'s:
//! the tests compare every estimate, σ and attitude with `==`. Where a decision of
//! the procedure could go either way — an invalid or implausible reading, a turn the readings do
//! not show, nearly parallel vectors in the two-vector method, a rank or observability decision
//! or a choice between series within 10⁻⁶ of its threshold — the lane is flagged and that trial
//! is run by [`Procedure`] itself, so the errors, and the results near the thresholds, are
//! exactly its own.
//!
//! ```
//! use nalgebra::Vector3;
//! use sins_core::filters::PositionReading;
//! use sins_core::prelude::*;
//! use sins_core::procedure::batch::PaperBatch;
//! use sins_core::procedure::{Procedure, ProcedureConfig, Series};
//!
//! let mut cfg = ProcedureConfig::default();
//! cfg.model = ObservationModel::Paper;
//! let (g_n, w_n) = (cfg.site.specific_force(LocalFrame::Onhe), cfg.site.earth_rate(LocalFrame::Onhe));
//! // 10 trials of the paper's schedule, each with its own gyro bias.
//! let mut readings = Vec::new();
//! for trial in 0..10 {
//!     let bias_w = Vector3::new(0.01, -0.01, 0.01 * trial as f64) * DEG_PER_HOUR;
//!     let mut c = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
//!     for series in [Series::One, Series::Two] {
//!         if series == Series::Two {
//!             c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
//!         }
//!         for i in 0..=cfg.n_turns {
//!             if i > 0 {
//!                 c = series.turn_axis().turn_matrix(cfg.delta_rad) * c;
//!             }
//!             readings.push(PositionReading::from_means(c * w_n + bias_w, c * g_n, 60.0));
//!         }
//!     }
//! }
//! let batch = PaperBatch::new(cfg)?;
//! assert_eq!(batch.positions_per_trial(), 10);
//! let mut out = vec![Err(ProcedureError::Incomplete { missing: batch.tags()[0] }); 10];
//! batch.solve(&readings, &mut out)?;
//! let one = Procedure::run(cfg, batch.tags().iter().zip(&readings[90..]).map(|(t, r)| (*t, *r, None)))?;
//! let last = out[9].as_ref().unwrap();
//! let d = last.gyro_bias_rad_s[2].value.unwrap() - one.gyro_bias_rad_s[2].value.unwrap();
//! assert_eq!(d, 0.0); // the same operations in the same order: the same bits
//! # use sins_core::procedure::{ObservationModel, ProcedureError};
//! # Ok::<(), ProcedureError>(())
//! ```

use nalgebra::{Matrix3, Vector3};

pub use super::joint::batch::{JointBatch, JointBatchWorkspace};
use super::{
    Calibration, Estimate, ObservationModel, PositionTag, Procedure, ProcedureConfig,
    ProcedureError, Series, TurnSource, MAX_POSITIONS, MAX_STATIC_RATE_RAD_S,
    MAX_STATIC_SPECIFIC_FORCE_M_S2,
};
use crate::attitude::Attitude;
use crate::filters::PositionReading;
use crate::filters::BATCH_S;
use crate::frame::LocalFrame;
pub use crate::lanes::Simd;
use crate::lanes::{F64s, Mask};
use crate::lsq::{greville_scaled, GrevilleBuffers};
use crate::math;

/// A decision within this relative distance of its threshold is left to [`Procedure`].
const NEAR: f64 = 1e-6;

/// What [`PaperBatch`] returns per trial: the estimates and the attitudes of [`Calibration`]
/// (the diagnostics, the predicted errors and the bound are [`Procedure`]'s alone).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BatchCalibration {
    /// Gyro biases Δω in sensor axes \[rad/s\] (series 1, eq. 7).
    pub gyro_bias_rad_s: [Estimate; 3],
    /// Accelerometer biases Δa in sensor axes \[m/s²\] (eq. 13).
    pub accel_bias_m_s2: [Estimate; 3],
    /// Accelerometer scale-factor errors d11, d22, d33 \[1\] (eq. 13).
    pub accel_scale: [Estimate; 3],
    /// The final attitude: two-vector method on the corrected readings of the last position,
    /// in [`ProcedureConfig::output_frame`] ([`Calibration::attitude`]).
    pub attitude: Attitude,
    /// The two-vector attitude from the uncorrected readings of the same position.
    pub two_vector_attitude: Attitude,
}

impl From<&Calibration> for BatchCalibration {
    fn from(c: &Calibration) -> Self {
        BatchCalibration {
            gyro_bias_rad_s: c.gyro_bias_rad_s,
            accel_bias_m_s2: c.accel_bias_m_s2,
            accel_scale: c.accel_scale,
            attitude: c.attitude,
            two_vector_attitude: c.two_vector_attitude,
        }
    }
}

/// The `Paper` model prepared for batches of trials with one configuration.
///
/// The readings of a batch are trial after trial, each in feeding order (series 1 positions
/// 0..=n, series 2, then series 3 if run: [`tags`](Self::tags)). Allocation-free.
#[derive(Debug, Clone)]
pub struct PaperBatch {
    cfg: ProcedureConfig,
    simd: Simd,
    tags: [PositionTag; 3 * MAX_POSITIONS],
    positions: usize,
    /// The commanded step `Q ΔC Qᵀ` of each series (eq. 5).
    step: [[[f64; 3]; 3]; 3],
    /// The turn axis of each series in sensor axes.
    axis_s: [[f64; 3]; 3],
    /// `frame.to_onhe()` of the output frame.
    to_frame: [[f64; 3]; 3],
    /// The turn check by lanes: `Some((cos δ, sin δ, cos rtol·|δ|))` where it is exact.
    turn_fast: Option<(f64, f64, f64)>,
    /// `(cos m, sin m)` of the two-vector method's smallest angle m.
    tv_cs: (f64, f64),
}

impl PaperBatch {
    /// Prepares the `Paper` model with `cfg` for the instruction set [`Simd::detect`] picks.
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] for what [`ProcedureConfig::validate`]
    /// refuses, and for a model other than [`ObservationModel::Paper`], gyro-measured turns
    /// (a batch takes readings only) or [`ProcedureConfig::report_crlb`] (it reports no bound).
    pub fn new(cfg: ProcedureConfig) -> Result<Self, ProcedureError> {
        cfg.validate()?;
        let refuse = |what, value| Err(ProcedureError::InvalidConfig { what, value });
        if cfg.model != ObservationModel::Paper {
            return refuse("model: a batch runs the Paper model only", f64::NAN);
        }
        if cfg.turns != TurnSource::Commanded {
            return refuse(
                "turns: a batch takes readings only (commanded turns)",
                f64::NAN,
            );
        }
        if cfg.report_crlb {
            return refuse("report_crlb: a batch reports no bound", 1.0);
        }
        let mut tags = [PositionTag::new(Series::One, 0); 3 * MAX_POSITIONS];
        let mut positions = 0;
        let mut step = [[[0.0; 3]; 3]; 3];
        let mut axis_s = [[0.0; 3]; 3];
        let q = cfg.q_sensor_from_platform;
        for series in [Series::One, Series::Two, Series::Three] {
            let t = cfg.turns_in(series);
            let m = q * series.turn_axis().turn_matrix(t.delta_rad) * q.transpose();
            let a = q * Vector3::ith(series.turn_axis().index(), 1.0);
            for r in 0..3 {
                axis_s[series.index()][r] = a[r];
                for c in 0..3 {
                    step[series.index()][r][c] = m[(r, c)];
                }
            }
            if series == Series::Three && !cfg.series3 {
                continue;
            }
            for i in 0..=t.n_turns {
                tags[positions] = PositionTag::new(series, i);
                positions += 1;
            }
        }
        let to = cfg.output_frame.to_onhe();
        let to_frame = [0, 1, 2].map(|r| [0, 1, 2].map(|c| to[(r, c)]));
        // |θ − δ| ≤ r ⇔ cos(θ − δ) ≥ cos r for every θ in [−π, π] when |δ| + r < π; outside
        // that (and for a tolerance too small to test by its cosine) the procedure decides.
        let delta = cfg.delta_rad;
        let turn_fast = cfg.turn_check_rtol.and_then(|rtol| {
            let r = rtol * delta.abs();
            (delta.abs() + r < core::f64::consts::PI - 1e-3 && r > 1e-3)
                .then(|| (math::cos(delta), math::sin(delta), math::cos(r)))
        });
        let m = cfg.two_vector.min_angle_rad;
        Ok(PaperBatch {
            cfg,
            simd: Simd::detect(),
            tags,
            positions,
            step,
            axis_s,
            to_frame,
            turn_fast,
            tv_cs: (math::cos(m), math::sin(m)),
        })
    }

    /// The same batch on the instruction set `simd` (to compare the paths, or to pin one).
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] when this CPU lacks it.
    pub fn with_simd(mut self, simd: Simd) -> Result<Self, ProcedureError> {
        if !simd.is_available() {
            return Err(ProcedureError::InvalidConfig {
                what: "simd: this CPU lacks the instruction set (lanes given)",
                value: simd.lanes() as f64,
            });
        }
        self.simd = simd;
        Ok(self)
    }

    /// The instruction set the batch runs on.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// The configuration.
    pub fn config(&self) -> &ProcedureConfig {
        &self.cfg
    }

    /// Positions per trial: 2(n + 1), or 3(n + 1) with series 3.
    pub fn positions_per_trial(&self) -> usize {
        self.positions
    }

    /// The positions of a trial in the order its readings are given.
    pub fn tags(&self) -> &[PositionTag] {
        &self.tags[..self.positions]
    }

    /// Solves `out.len()` trials from their readings (`positions_per_trial()` each, trial after
    /// trial); trial k's result or error goes to `out[k]`. Each equals what [`Procedure`] fed
    /// the same readings returns, bit for bit, its errors included. Returns how
    /// many trials were left to [`Procedure`] (errors, and decisions near their thresholds).
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] when `readings.len()` is not
    /// `positions_per_trial() · out.len()` (nothing is solved).
    pub fn solve(
        &self,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> Result<usize, ProcedureError> {
        if readings.len() != self.positions * out.len() {
            return Err(ProcedureError::InvalidConfig {
                what: "readings: not positions_per_trial × trials (length given)",
                value: readings.len() as f64,
            });
        }
        Ok(dispatch::run(self, readings, out))
    }

    /// The chunks of `L` trials, then the rest one by one; the row count `R` of the matrices
    /// is sized for the schedule, `R ≥ 3(n + 1)`.
    #[inline(always)]
    fn run<const L: usize>(
        &self,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        match 3 * (self.cfg.n_turns + 1) {
            r if r <= 15 => self.run_rows::<L, 15>(readings, out),
            r if r <= 27 => self.run_rows::<L, 27>(readings, out),
            _ => self.run_rows::<L, { 3 * MAX_POSITIONS }>(readings, out),
        }
    }

    #[inline(always)]
    fn run_rows<const L: usize, const R: usize>(
        &self,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        let p = self.positions;
        let full = out.len() / L * L;
        let (head, tail) = out.split_at_mut(full);
        let mut scalar = 0;
        for (k, o) in head.chunks_exact_mut(L).enumerate() {
            scalar += self.chunk::<L, R>(&readings[k * L * p..(k + 1) * L * p], o);
        }
        for (k, o) in tail.chunks_exact_mut(1).enumerate() {
            let t = full + k;
            scalar += self.chunk::<1, R>(&readings[t * p..(t + 1) * p], o);
        }
        scalar
    }

    /// The readings of trial `l` of a chunk.
    fn trial<'a>(&self, readings: &'a [PositionReading], l: usize) -> &'a [PositionReading] {
        &readings[l * self.positions..(l + 1) * self.positions]
    }

    /// The trial the procedure itself runs.
    fn scalar(&self, readings: &[PositionReading]) -> Result<BatchCalibration, ProcedureError> {
        let mut p = Procedure::new(self.cfg)?;
        for (tag, r) in self.tags().iter().zip(readings) {
            p.feed(*tag, r)?;
        }
        p.finish().map(|c| BatchCalibration::from(&c))
    }

    /// Position `pos` of the `L` trials of `readings` into `lane`.
    #[inline(always)]
    fn load<const L: usize>(&self, readings: &[PositionReading], pos: usize, lane: &mut Lane<L>) {
        let p = self.positions;
        for l in 0..L {
            let r = &readings[l * p + pos];
            for j in 0..3 {
                lane.w[j].0[l] = r.rate_rad_s[j];
                lane.f[j].0[l] = r.specific_force_m_s2[j];
                lane.we[j].0[l] = r.rate_std_err_rad_s[j];
                lane.fe[j].0[l] = r.specific_force_std_err_m_s2[j];
            }
            lane.dur.0[l] = r.duration_s;
        }
    }

    /// `L` trials: the lanes, then the procedure for the flagged ones (how many, returned).
    #[inline(always)]
    fn chunk<const L: usize, const R: usize>(
        &self,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        let mut flag = Mask::<L>::splat(false);
        let cfg = &self.cfg;
        let n = cfg.n_turns;
        let rows = 3 * (n + 1);
        let p0 = |s: Series| s.index() * (n + 1);
        // Every position of the L trials, gathered once (R ≥ 3(n + 1) ≥ the positions).
        let mut lanes = [Lane::<L>::ZERO; R];
        for (pos, lane) in lanes.iter_mut().enumerate().take(self.positions) {
            self.load::<L>(readings, pos, lane);
        }

        // What `Procedure::feed` checks: finite, plausible readings, and every turn seen.
        for lane in &lanes[..self.positions] {
            flag |= implausible(lane);
        }
        if cfg.turn_check_rtol.is_some() {
            match self.turn_fast {
                None => flag = Mask::splat(true),
                Some(cs) => {
                    for s in self.series() {
                        for i in 1..=n {
                            let (a, b) = (&lanes[p0(s) + i - 1], &lanes[p0(s) + i]);
                            flag |= self.turn_suspect(s, a, b, cs);
                        }
                    }
                }
            }
        }
        if flag.all() {
            for (l, o) in out.iter_mut().enumerate() {
                *o = self.scalar(self.trial(readings, l));
            }
            return L;
        }

        let site = &cfg.site;
        let w_n = site.earth_rate(LocalFrame::Onhe);
        let g_n = site.specific_force(LocalFrame::Onhe);
        let g = site.gravity_m_s2;
        let omega_cos = site.horizontal_earth_rate();
        let sc = &cfg.scales;

        // Series 1, eq. (7): y = ω̃_i − Ĉ_i ω_n = [E3 | −Ω cos φ Ĉ_i(:,3)] (Δω, Δψ₀).
        let scale1 = [
            sc.gyro_bias_rad_s,
            sc.gyro_bias_rad_s,
            sc.gyro_bias_rad_s,
            sc.attitude_rad,
        ];
        let mut h1 = [[F64s::<L>::default(); 4]; R];
        let mut y = [F64s::<L>::default(); R];
        let mut sig = [F64s::<L>::default(); R];
        let r0 = &lanes[p0(Series::One)];
        let mut c = self.two_vector(&r0.f, &r0.w, &mut flag);
        for i in 0..=n {
            if i > 0 {
                c = mat_mul_const(&self.step[0], &c);
            }
            let r = &lanes[p0(Series::One) + i];
            let cw = mat_vec_const(&c, &w_n);
            let (sw, _) = self.row_sigmas(r);
            for j in 0..3 {
                let row = 3 * i + j;
                h1[row][j] = F64s::splat(scale1[j]);
                h1[row][3] = c[j][2] * (-omega_cos) * scale1[3];
                y[row] = r.w[j] - cw[j];
                sig[row] = sw[j];
            }
        }
        let s1 = self.solve_series::<L, R, 4>(&h1, &y, &sig, &scale1, rows, &mut flag);

        // Series 2 (and 3), eq. (13): y = ã_i − Ĉ_i g_n
        //   = [E3 | −g Ĉ_i(:,1) | g Ĉ_i(:,3) | diag(g Ĉ_i(:,2))] (Δa, Δϑ₀, Δγ₀, d11, d22, d33).
        let scale2 = [
            sc.accel_bias_m_s2,
            sc.accel_bias_m_s2,
            sc.accel_bias_m_s2,
            sc.attitude_rad,
            sc.attitude_rad,
            sc.accel_scale,
            sc.accel_scale,
            sc.accel_scale,
        ];
        let mut accel: [Option<LaneSeries<L, 8>>; 2] = [None, None];
        for s in self.series().skip(1) {
            let mut h = [[F64s::<L>::default(); 8]; R];
            let r0 = &lanes[p0(s)];
            let mut c = self.two_vector(&r0.f, &r0.w, &mut flag);
            for i in 0..=n {
                if i > 0 {
                    c = mat_mul_const(&self.step[s.index()], &c);
                }
                let r = &lanes[p0(s) + i];
                let cg = mat_vec_const(&c, &g_n);
                let (_, sa) = self.row_sigmas(r);
                for j in 0..3 {
                    let row = 3 * i + j;
                    h[row][j] = F64s::splat(scale2[j]);
                    h[row][3] = c[j][0] * (-g) * scale2[3];
                    h[row][4] = c[j][2] * g * scale2[4];
                    h[row][5 + j] = c[j][1] * g * scale2[5 + j];
                    y[row] = r.f[j] - cg[j];
                    sig[row] = sa[j];
                }
            }
            accel[s.index() - 1] =
                Some(self.solve_series::<L, R, 8>(&h, &y, &sig, &scale2, rows, &mut flag));
        }
        self.finish_lanes::<L>(readings, &lanes[self.positions - 1], out, flag, s1, accel)
    }

    /// The series run, in order.
    fn series(&self) -> impl Iterator<Item = Series> {
        let s3 = self.cfg.series3;
        [Series::One, Series::Two, Series::Three]
            .into_iter()
            .filter(move |s| *s != Series::Three || s3)
    }

    /// Each accelerometer parameter from its best series, the final alignment, the results.
    #[inline(always)]
    fn finish_lanes<const L: usize>(
        &self,
        readings: &[PositionReading],
        last: &Lane<L>,
        out: &mut [Result<BatchCalibration, ProcedureError>],
        mut flag: Mask<L>,
        s1: LaneSeries<L, 4>,
        accel: [Option<LaneSeries<L, 8>>; 2],
    ) -> usize {
        let est = super::paper::estimate;
        let mut gyro = [[Estimate::UNOBSERVABLE; 3]; L];
        let mut ab = [[Estimate::UNOBSERVABLE; 3]; L];
        let mut ad = [[Estimate::UNOBSERVABLE; 3]; L];
        for l in 0..L {
            for j in 0..3 {
                gyro[l][j] = est(s1.x[j].0[l], s1.std[j].0[l], s1.obs[j].0[l]);
                for (col, o) in [(j, &mut ab[l][j]), (5 + j, &mut ad[l][j])] {
                    let mut best: Option<f64> = None;
                    for sol in accel.iter().flatten() {
                        if !sol.obs[col].0[l] {
                            continue;
                        }
                        let s = sol.std[col].0[l];
                        if let Some(b) = best {
                            // A near tie between series 2 and 3 is the procedure's to break.
                            if (s - b).abs() <= NEAR * s.max(b) {
                                flag.0[l] = true;
                            }
                        }
                        if s < o.std_dev {
                            *o = est(sol.x[col].0[l], s, true);
                        }
                        best = Some(best.map_or(s, |b: f64| b.min(s)));
                    }
                }
            }
        }
        // The final alignment on the corrected readings of the last position.
        let mut w = last.w;
        let mut f = last.f;
        for j in 0..3 {
            let bw = F64s::from_fn(|l| gyro[l][j].correction());
            let ba = F64s::from_fn(|l| ab[l][j].correction());
            let d = F64s::from_fn(|l| ad[l][j].correction());
            w[j] -= bw;
            f[j] = (f[j] - ba) / (d + 1.0);
        }
        let att = mat_mul_right(&self.two_vector(&f, &w, &mut flag), &self.to_frame);
        let raw = mat_mul_right(
            &self.two_vector(&last.f, &last.w, &mut flag),
            &self.to_frame,
        );
        let frame = self.cfg.output_frame;
        let mut scalar = 0;
        for (l, o) in out.iter_mut().enumerate() {
            let dcm = |m: &[[F64s<L>; 3]; 3]| Matrix3::from_fn(|r, c| m[r][c].0[l]);
            let (a, b) = (dcm(&att), dcm(&raw));
            let finite = a.iter().chain(b.iter()).all(|x| x.is_finite());
            *o = if flag.0[l] || !finite {
                scalar += 1;
                self.scalar(self.trial(readings, l))
            } else {
                Ok(BatchCalibration {
                    gyro_bias_rad_s: gyro[l],
                    accel_bias_m_s2: ab[l],
                    accel_scale: ad[l],
                    attitude: Attitude::from_dcm_unchecked(frame, a),
                    two_vector_attitude: Attitude::from_dcm_unchecked(frame, b),
                })
            };
        }
        scalar
    }

    /// Standard errors of a reading with the floors and the quantization of the means
    /// (`Procedure::row_sigmas`, the same operations lane by lane).
    #[inline(always)]
    fn row_sigmas<const L: usize>(&self, r: &Lane<L>) -> ([F64s<L>; 3], [F64s<L>; 3]) {
        let cfg = &self.cfg;
        let dur = r.dur.max(F64s::splat(f64::MIN_POSITIVE));
        let t = dur * 2.449_489_742_783_178;
        let (gq, aq) = (cfg.gyro_quantization_rad, cfg.accel_quantization_m_s);
        let qg = F64s::splat(gq) / t;
        let qa = F64s::splat(aq) / t;
        let fg2 = qg * qg + cfg.gyro_floor_rad_s * cfg.gyro_floor_rad_s;
        let fa2 = qa * qa + cfg.accel_floor_m_s2 * cfg.accel_floor_m_s2;
        let (ng, na) = (cfg.noise.gyro.white_density, cfg.noise.accel.white_density);
        let root_t = dur.sqrt();
        let tb_t = dur * BATCH_S;
        let (bg2, ba2) = (F64s::splat(gq * gq) / tb_t, F64s::splat(aq * aq) / tb_t);
        let (wg, wa) = (F64s::splat(ng) / root_t, F64s::splat(na) / root_t);
        let sigma = |s: F64s<L>, on: bool, b2: F64s<L>, w: F64s<L>, f2: F64s<L>| {
            let s = if on { super::white_share(s, b2, w) } else { s };
            (s * s + f2).sqrt()
        };
        (
            arr3(|j| sigma(r.we[j], ng > 0.0, bg2, wg, fg2)),
            arr3(|j| sigma(r.fe[j], na > 0.0, ba2, wa, fa2)),
        )
    }

    /// The two-vector method (eq. 1) in ONHE, as [`crate::two_vector::two_vector`]; lanes
    /// where it fails or the angle is near its limit are flagged.
    #[inline(always)]
    fn two_vector<const L: usize>(
        &self,
        f: &[F64s<L>; 3],
        w: &[F64s<L>; 3],
        flag: &mut Mask<L>,
    ) -> [[F64s<L>; 3]; 3] {
        let unit = |v: &[F64s<L>; 3], flag: &mut Mask<L>| {
            let s = v[0].abs().max(v[1].abs()).max(v[2].abs());
            let s = F64s::select(s.gt(F64s::splat(0.0)), s, F64s::splat(1.0));
            let v = arr3(|j| v[j] / s);
            let nv = norm(&v);
            *flag |= !nv.gt(F64s::splat(f64::MIN_POSITIVE));
            arr3(|j| v[j] / nv)
        };
        let h = unit(f, flag);
        let w = unit(w, flag);
        let e = cross(&w, &h);
        let sin = norm(&e);
        let cos = dot3(&w, &h).abs();
        // atan2(sin, cos) ≥ m ⇔ sin cos m ≥ cos sin m (both in [0, 1]); near it, or NaN: flag.
        let (cm, sm) = self.tv_cs;
        let margin = sin * cm - cos * sm;
        *flag |= !margin.gt(F64s::splat(NEAR));
        let e = arr3(|j| e[j] / sin);
        let nn = cross(&h, &e);
        arr3(|r| [nn[r], h[r], e[r]])
    }

    /// Whether the turn into `b` from `a` might fail `Procedure`'s check of it (or lies within
    /// [`NEAR`] of a decision of that check).
    #[inline(always)]
    fn turn_suspect<const L: usize>(
        &self,
        series: Series,
        a: &Lane<L>,
        b: &Lane<L>,
        (cd, sd, cr): (f64, f64, f64),
    ) -> Mask<L> {
        let ax = self.axis_s[series.index()];
        let axis = arr3(|j| F64s::<L>::splat(ax[j]));
        let g = self.cfg.site.gravity_m_s2;
        let nf = norm(&a.f);
        let f_along = arr3(|j| a.f[j] / nf);
        let f_along = dot3(&f_along, &axis).abs();
        let use_f = f_along.lt(F64s::splat(0.7));
        let mut suspect = (f_along - 0.7).abs().lt(F64s::splat(NEAR));
        let pick = |x: &[F64s<L>; 3], y: &[F64s<L>; 3]| arr3(|j| F64s::select(use_f, x[j], y[j]));
        let (va, vb) = (pick(&a.f, &a.w), pick(&b.f, &b.w));
        let (ea, eb) = (pick(&a.fe, &a.we), pick(&b.fe, &b.we));
        let project = |v: &[F64s<L>; 3]| {
            let along = dot3(&axis, v);
            arr3(|j| v[j] - axis[j] * along)
        };
        let (pa, pb) = (project(&va), project(&vb));
        let (na, nb) = (norm(&pa), norm(&pb));
        let scale = F64s::select(
            use_f,
            F64s::splat(0.05 * g),
            F64s::splat(0.2 * self.cfg.site.horizontal_earth_rate()),
        );
        let near = |x: F64s<L>, t: F64s<L>| (x - t).abs().le(t.abs() * NEAR);
        suspect = suspect | near(na, scale) | near(nb, scale);
        let mut verdict = !(na.lt(scale) | nb.lt(scale));
        let sigma = (dot3(&ea, &ea) / (na * na) + dot3(&eb, &eb) / (nb * nb)).sqrt();
        let lim = F64s::splat(0.1 * self.cfg.delta_rad.abs());
        suspect |= near(sigma, lim);
        verdict = verdict & !sigma.gt(lim);
        // The angle θ = atan2(sin, cos) against δ by cos(θ − δ) ≥ cos r (see `new`).
        let sin = dot3(&axis, &cross(&pb, &pa));
        let cos = dot3(&pa, &pb);
        let rho = (sin * sin + cos * cos).sqrt();
        let pass = (cos * cd + sin * sd).gt(rho * cr + rho * NEAR);
        // NaN lanes compare false everywhere: they fail `pass` and are suspect.
        suspect | (verdict & !pass)
    }

    /// Greville's pseudo-inverse of the scaled H and the series' estimates, σ and
    /// observability (`paper::solve_series`).
    #[inline(always)]
    fn solve_series<const L: usize, const R: usize, const N: usize>(
        &self,
        hs: &[[F64s<L>; N]; R],
        y: &[F64s<L>; R],
        sigma: &[F64s<L>; R],
        scale: &[f64; N],
        rows: usize,
        flag: &mut Mask<L>,
    ) -> LaneSeries<L, N> {
        let cfg = &self.cfg;
        // p[i]: column i of (H D)⁺ scaled by 1/s, i.e. row j of p[i] is (H D)⁺_ji · s.
        let mut p = [[F64s::<L>::default(); N]; R];
        let (s, share) = greville_lanes::<L, R, N>(hs, rows, cfg.paper_rank_rtol, flag, &mut p);
        let mut x = [F64s::<L>::default(); N];
        let mut std = [F64s::<L>::default(); N];
        let mut obs = [Mask::<L>::splat(false); N];
        let tol = F64s::splat(cfg.observability_tol);
        for j in 0..N {
            let mut z = F64s::<L>::default();
            let mut cov = F64s::<L>::default();
            for i in 0..rows {
                let pji = p[i][j] / s;
                z += pji * y[i];
                let ck = pji * sigma[i];
                cov += ck * ck;
            }
            x[j] = z * scale[j];
            let cov = cov * (scale[j] * scale[j]);
            obs[j] = share[j].le(tol);
            *flag |= (share[j] - tol).abs().le(F64s::splat(NEAR));
            std[j] = F64s::select(
                obs[j],
                cov.max(F64s::splat(0.0)).sqrt(),
                F64s::splat(f64::INFINITY),
            );
        }
        LaneSeries { x, std, obs }
    }
}

/// One position of `L` trials.
#[derive(Clone, Copy)]
struct Lane<const L: usize> {
    w: [F64s<L>; 3],
    f: [F64s<L>; 3],
    we: [F64s<L>; 3],
    fe: [F64s<L>; 3],
    dur: F64s<L>,
}

impl<const L: usize> Lane<L> {
    const ZERO: Self = Lane {
        w: [F64s([0.0; L]); 3],
        f: [F64s([0.0; L]); 3],
        we: [F64s([0.0; L]); 3],
        fe: [F64s([0.0; L]); 3],
        dur: F64s([0.0; L]),
    };
}

/// A series' estimates in lanes.
struct LaneSeries<const L: usize, const N: usize> {
    x: [F64s<L>; N],
    std: [F64s<L>; N],
    obs: [Mask<L>; N],
}

/// `Procedure::feed`'s checks: a lane with a non-finite or implausible value is flagged.
#[inline(always)]
fn implausible<const L: usize>(r: &Lane<L>) -> Mask<L> {
    let mut ok = r.dur.gt(F64s::splat(0.0)) & r.dur.is_finite();
    for v in r.w.iter().chain(&r.f) {
        ok = ok & v.is_finite();
    }
    for (v, max) in [
        (&r.we, MAX_STATIC_RATE_RAD_S),
        (&r.fe, MAX_STATIC_SPECIFIC_FORCE_M_S2),
    ] {
        for x in v {
            ok = ok & x.ge(F64s::splat(0.0)) & x.le(F64s::splat(max));
        }
    }
    ok = ok & norm(&r.w).le(F64s::splat(MAX_STATIC_RATE_RAD_S * (1.0 - NEAR)));
    ok = ok & norm(&r.f).le(F64s::splat(MAX_STATIC_SPECIFIC_FORCE_M_S2 * (1.0 - NEAR)));
    !ok
}

/// `[f(0), f(1), f(2)]` (not `array::map`, whose adapters are not always inlined into a
/// function compiled for a wider instruction set).
#[inline(always)]
fn arr3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

#[inline(always)]
fn dot3<const L: usize>(a: &[F64s<L>; 3], b: &[F64s<L>; 3]) -> F64s<L> {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn norm<const L: usize>(a: &[F64s<L>; 3]) -> F64s<L> {
    dot3(a, a).sqrt()
}

#[inline(always)]
fn cross<const L: usize>(a: &[F64s<L>; 3], b: &[F64s<L>; 3]) -> [F64s<L>; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// `m c` for a constant `m`.
#[inline(always)]
fn mat_mul_const<const L: usize>(m: &[[f64; 3]; 3], c: &[[F64s<L>; 3]; 3]) -> [[F64s<L>; 3]; 3] {
    arr3(|r| arr3(|k| c[0][k] * m[r][0] + c[1][k] * m[r][1] + c[2][k] * m[r][2]))
}

/// `c m` for a constant `m`.
#[inline(always)]
fn mat_mul_right<const L: usize>(c: &[[F64s<L>; 3]; 3], m: &[[f64; 3]; 3]) -> [[F64s<L>; 3]; 3] {
    arr3(|r| arr3(|k| c[r][0] * m[0][k] + c[r][1] * m[1][k] + c[r][2] * m[2][k]))
}

/// `c v` for a constant `v`.
#[inline(always)]
fn mat_vec_const<const L: usize>(c: &[[F64s<L>; 3]; 3], v: &Vector3<f64>) -> [F64s<L>; 3] {
    arr3(|r| c[r][0] * v[0] + c[r][1] * v[1] + c[r][2] * v[2])
}

/// Greville's recursion on `L` matrices at once: [`crate::lsq::greville`]'s own
/// (`greville_scaled`, generic over the lanes), so every lane computes what the scalar path
/// computes. Writes the columns of (A/s)⁺ per row into `p` (zero on entry; `p[i][j]` =
/// ((A/s)⁺)_ji) and returns the scale s and the null-space shares. A lane whose matrix is zero,
/// or a rank decision within [`NEAR`] of the threshold, is flagged.
#[inline(always)]
fn greville_lanes<const L: usize, const R: usize, const N: usize>(
    a: &[[F64s<L>; N]; R],
    live: usize,
    tol: f64,
    flag: &mut Mask<L>,
    p: &mut [[F64s<L>; N]; R],
) -> (F64s<L>, [F64s<L>; N]) {
    let zero = F64s::<L>::default();
    let mut scale = zero;
    for row in a.iter().take(live) {
        for x in row {
            scale = scale.max(x.abs());
        }
    }
    *flag |= !scale.gt(zero);
    let mut rows = [[zero; N]; R];
    let mut c = [zero; R];
    let (mut d, mut d2) = ([zero; N], [zero; N]);
    let mut share = [zero; N];
    greville_scaled(
        |i, j| a[i][j],
        scale,
        tol,
        &mut GrevilleBuffers {
            rows: &mut rows[..live],
            p: &mut p[..live],
            c: &mut c[..live],
            d: &mut d,
            d2: &mut d2,
        },
        N,
        |_, cn, threshold, _| *flag |= (cn - threshold).abs().le(threshold * NEAR),
        |j, s| share[j] = s,
    );
    (scale, share)
}

/// The run-time choice of the instruction set: the same generic code compiled with AVX2 or
/// AVX-512F enabled, called only where the CPU reports them.
#[allow(unsafe_code)]
mod dispatch {
    use super::{BatchCalibration, PaperBatch, PositionReading, ProcedureError, Simd};

    pub(super) fn run(
        b: &PaperBatch,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        match b.simd {
            // SAFETY: the arm is taken only where the CPU reports AVX-512F.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 if Simd::Avx512.is_available() => unsafe { avx512(b, readings, out) },
            // SAFETY: the arm is taken only where the CPU reports AVX2.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 if Simd::Avx2.is_available() => unsafe { avx2(b, readings, out) },
            Simd::Scalar => b.run::<1>(readings, out),
            // Lanes2, and a wider set on a CPU without it (which `with_simd` refuses).
            _ => b.run::<2>(readings, out),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(
        b: &PaperBatch,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        b.run::<8>(readings, out)
    }

    // Eight lanes, two 256-bit registers per value: two independent chains of adds and
    // multiplies hide their latency (measured 5–10 % faster than four lanes).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn avx2(
        b: &PaperBatch,
        readings: &[PositionReading],
        out: &mut [Result<BatchCalibration, ProcedureError>],
    ) -> usize {
        b.run::<8>(readings, out)
    }
}
