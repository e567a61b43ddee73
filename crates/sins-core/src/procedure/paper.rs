//! The `Paper` observation model: eqs. (7) and (13) exactly as printed, each series solved on
//! its own with Greville's pseudo-inverse (eqs. 8 and 14).
//!
//! The matrices are stacked into fixed-size arrays of `MAX_POSITIONS` positions; the rows of
//! positions not run are zero and skipped. The unknowns are expressed in units of their expected
//! size before the recursion (a change of units only, so that the rank tolerance compares like
//! with like); their observability comes from the projector H⁺H of the same recursion.
//!
//! # The estimate's covariance with the last reading
//! The final alignment corrects and uses the reading of the last position of the last series,
//! which the estimate contains too, so its σ needs `Cov(x̂ − x, e)` with that reading's noise
//! `e` ([`solve`] returns it with the estimate). The model is linear in that reading, and the
//! reading enters it in no other way (read off [`solve_rows`]):
//! - the specific force `ã_n` of the last position (n ≥ 1: `ProcedureConfig::validate`) enters
//!   eq. (13) `y_ai = ã_i − Ĉ_i g_n` once, in rows 3n..3n+2 of its series, with coefficient +1:
//!   each position's reading stands on its own (no differences of readings);
//! - `H` and the weights do not depend on it: `Ĉ_i = (Q ΔC Qᵀ)ⁱ Ĉ₀` with the commanded ΔC of
//!   eq. (11) (of eq. 5, about OZ, for series 3) as printed (the `Paper` model takes commanded
//!   turns whatever the configured turn source, so no measured turn and no gyro bias enters
//!   the chain), `Ĉ₀` is eq. (1) on position 0's reading alone (never the last: n ≥ 1), and
//!   `row_sigmas` reads a reading's standard errors and dwell, not its means. Nor, then, do the
//!   rank, the observability and the choice of series of each accelerometer parameter;
//! - the rate `ω̃_n` of the last position enters nothing: series 2 and 3 have no gyro rows
//!   (eq. 13), series 1 (eq. 7) is solved from its own positions, and its gyro bias enters the
//!   accelerometer series only through measured turns, which this model does not use.
//!
//! Hence, with `x̂ = D (H D)⁺ y` (eq. 14) and the readings' noises independent (the `Σ` of
//! `H⁺ Σ H⁺ᵀ`), `∂x̂/∂ã_n,k = D (H D)⁺ e_{3n+k} = G_k`, a column of the gain already computed,
//! and `Cov(x̂ − x, e_{a,k}) = G_k σ_k²` for the parameters taken from the last series; 0 for
//! those from another series (series 2 when series 3 runs), for the gyro biases and for the
//! rate components. (Until issue 28 this was six more solves with the reading moved by its σ,
//! one component at a time; that computation is this module's test oracle.)

use nalgebra::{SMatrix, SVector, Vector3};

use super::{
    Estimate, PositionTag, Procedure, ProcedureError, Series, SeriesDiagnostics, SolveOutput,
    MAX_POSITIONS,
};
use crate::attitude::AttitudeError;
use crate::frame::LocalFrame;
use crate::lsq::greville_rows;
use crate::math;

const ROWS: usize = 3 * MAX_POSITIONS;

/// The least-squares result of one series of the paper's model.
struct PaperSeries<const N: usize> {
    x: SVector<f64, N>,
    std: SVector<f64, N>,
    observable: [bool; N],
    cov: SMatrix<f64, N, N>,
    rank: usize,
    condition: f64,
    residual_rms: f64,
    /// `G_k σ_k²` for the rows of the series' last position, k = 0..2: the covariance of the
    /// error of `x` with that reading's noise (module doc) \[SI²\].
    last_cross: SMatrix<f64, N, 3>,
}

/// `x = D (H D)⁺ y` by Greville (eqs. 8, 14), with observability and the covariance
/// `H⁺ Σ H⁺ᵀ`, from the scaled `hs = H D`; only its first `rows` rows are live.
fn solve_series<const R: usize, const N: usize>(
    p: &Procedure,
    series: Series,
    hs: &SMatrix<f64, R, N>,
    y: &SVector<f64, R>,
    sigma: &SVector<f64, R>,
    scale: &SVector<f64, N>,
    rows: usize,
) -> Result<PaperSeries<N>, ProcedureError> {
    let lsq_err = |source| ProcedureError::LeastSquares {
        series: Some(series),
        source,
    };
    // Greville's recursion on the scaled H with the configured rank tolerance: the exact
    // degeneracies of eq. (13) — Δa₁, Δϑ₀ and d₁₁ all enter only the constant X rows — leave
    // residuals at rounding level, far below any physical direction, and are taken as
    // dependent columns. Which parameters the data determine follows from the same H⁺: the
    // null-space share √(1 − (H⁺H)_jj) of each unit vector.
    let g = greville_rows(hs, p.cfg.paper_rank_rtol, rows).map_err(lsq_err)?;
    let z = g.pinv * y;
    let x = z.component_mul(scale);
    // Covariance of the Greville estimate itself: H⁺ Σ H⁺ᵀ, in SI units.
    let mut cov = SMatrix::<f64, N, N>::zeros();
    for (k, sk) in sigma.iter().enumerate().take(rows) {
        let ck = g.pinv.column(k) * *sk;
        cov.ger(1.0, &ck, &ck, 1.0);
    }
    for a in 0..N {
        for b in 0..N {
            cov[(a, b)] *= scale[a] * scale[b];
        }
    }
    let mut std = SVector::<f64, N>::zeros();
    let mut observable = [false; N];
    for j in 0..N {
        observable[j] = g.null_space_share[j] <= p.cfg.observability_tol;
        std[j] = if observable[j] {
            math::sqrt(cov[(j, j)].max(0.0))
        } else {
            f64::INFINITY
        };
    }
    // The last position's rows, rows − 3..rows: their columns of the gain D (H D)⁺ times the
    // rows' variances (module doc: that reading enters these rows alone, with coefficient 1).
    let mut last_cross = SMatrix::<f64, N, 3>::zeros();
    for k in 0..3 {
        let row = rows - 3 + k;
        let var = sigma[row] * sigma[row];
        for a in 0..N {
            last_cross[(a, k)] = g.pinv[(a, row)] * scale[a] * var;
        }
    }
    let mut rss = 0.0;
    for i in 0..rows {
        let ri = y[i] - hs.row(i).transpose().dot(&z);
        rss += ri * ri;
    }
    Ok(PaperSeries {
        x,
        std,
        observable,
        cov,
        rank: g.rank,
        condition: hs.norm() * g.pinv.norm(),
        residual_rms: math::sqrt(rss / rows as f64),
        last_cross,
    })
}

/// An estimate with its σ, or [`Estimate::UNOBSERVABLE`].
pub(super) fn estimate(value: f64, std: f64, observable: bool) -> Estimate {
    if observable {
        Estimate {
            value: Some(value),
            std_dev: std,
            observable: true,
        }
    } else {
        Estimate::UNOBSERVABLE
    }
}

/// The `Paper` model's estimate, and `Cov(x̂ − x, e)` of its error of (Δω, Δa, d) with the noise
/// `e` (rate, specific force) of the last position's reading \[SI²\] (module doc).
pub(super) fn solve(p: &Procedure) -> Result<(SolveOutput, SMatrix<f64, 9, 6>), ProcedureError> {
    // The matrices are sized for the schedule's rows, 3(n + 1): the paper's n = 4 fills 15,
    // and every product of the solve costs in proportion to the rows it is sized for.
    match 3 * (p.cfg.n_turns + 1) {
        r if r <= 15 => solve_rows::<15>(p),
        r if r <= 27 => solve_rows::<27>(p),
        _ => solve_rows::<ROWS>(p),
    }
}

/// [`solve`] with `R ≥ 3(n + 1)` rows in the fixed-size matrices. In a frame of its own: the
/// three sizes inlined into [`solve`] shared one frame of the largest's size and more (26 kB on
/// the Cortex-M4F, `examples/embedded`), whatever the schedule.
#[inline(never)]
fn solve_rows<const R: usize>(
    p: &Procedure,
) -> Result<(SolveOutput, SMatrix<f64, 9, 6>), ProcedureError> {
    let cfg = &p.cfg;
    let n = cfg.n_turns;
    let rows = 3 * (n + 1);
    let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
    let g_n = cfg.site.specific_force(LocalFrame::Onhe);
    let g = cfg.site.gravity_m_s2;
    let omega_cos = cfg.site.horizontal_earth_rate();
    let s = &cfg.scales;

    let scale1 = SVector::<f64, 4>::new(
        s.gyro_bias_rad_s,
        s.gyro_bias_rad_s,
        s.gyro_bias_rad_s,
        s.attitude_rad,
    );
    // Series 1, eq. (7): y_ωi = ω̃_i − Ĉ_i ω_n = [E3 | −Ω cos φ Ĉ_i(:,3)] (Δω, Δψ₀); `h` holds
    // H D, the columns in the units of `scale1`.
    let c0 = p.two_vector_at(PositionTag::new(Series::One, 0), p.reading(Series::One, 0))?;
    let mut h = SMatrix::<f64, R, 4>::zeros();
    let mut y = SVector::<f64, R>::zeros();
    let mut sig = SVector::<f64, R>::zeros();
    let (chain, _) = p.predicted_chain(Series::One, &c0, &Vector3::zeros());
    for i in 0..=n {
        let r = p.reading(Series::One, i);
        let ci = chain[i];
        let yi = r.rate_rad_s - ci * w_n;
        let (sw, _) = p.row_sigmas(r);
        for j in 0..3 {
            let row = 3 * i + j;
            h[(row, j)] = scale1[j];
            h[(row, 3)] = -omega_cos * ci[(j, 2)] * scale1[3];
            y[row] = yi[j];
            sig[row] = sw[j];
        }
    }
    let s1 = solve_series(p, Series::One, &h, &y, &sig, &scale1, rows)?;
    let gyro_bias = [0, 1, 2].map(|j| estimate(s1.x[j], s1.std[j], s1.observable[j]));
    let diag1 = SeriesDiagnostics {
        series: Series::One,
        positions: n + 1,
        rank: s1.rank,
        unknowns: 4,
        condition_number: s1.condition,
        gyro_residual_rms_rad_s: s1.residual_rms,
        accel_residual_rms_m_s2: 0.0,
        initial_attitude_error: AttitudeError {
            phi_onhe_rad: Vector3::new(0.0, s1.x[3], 0.0),
        },
        max_turn_deviation_rad: p.data[0].max_turn_deviation_rad,
    };

    // Series 2 (and 3), eq. (13): y_ai = ã_i − Ĉ_i g_n
    //   = [E3 | −g Ĉ_i(:,1) | g Ĉ_i(:,3) | diag(g Ĉ_i(:,2))] (Δa, Δϑ₀, Δγ₀, d11, d22, d33).
    let scale2 = SVector::<f64, 8>::from_column_slice(&[
        s.accel_bias_m_s2,
        s.accel_bias_m_s2,
        s.accel_bias_m_s2,
        s.attitude_rad,
        s.attitude_rad,
        s.accel_scale,
        s.accel_scale,
        s.accel_scale,
    ]);
    let mut accel: [Option<PaperSeries<8>>; 2] = [None, None];
    let mut series_diag = [Some(diag1), None, None];
    for series in [Series::Two, Series::Three] {
        if series == Series::Three && !cfg.series3 {
            continue;
        }
        let c0 = p.two_vector_at(PositionTag::new(series, 0), p.reading(series, 0))?;
        let mut h = SMatrix::<f64, R, 8>::zeros();
        let mut y = SVector::<f64, R>::zeros();
        let mut sig = SVector::<f64, R>::zeros();
        // The gyro bias of series 1 takes its effect out of measured turns.
        let bias = Vector3::new(s1.x[0], s1.x[1], s1.x[2]);
        let (chain, _) = p.predicted_chain(series, &c0, &bias);
        for i in 0..=n {
            let r = p.reading(series, i);
            let ci = chain[i];
            let yi = r.specific_force_m_s2 - ci * g_n;
            let (_, sa) = p.row_sigmas(r);
            for j in 0..3 {
                let row = 3 * i + j;
                h[(row, j)] = scale2[j];
                h[(row, 3)] = -g * ci[(j, 0)] * scale2[3];
                h[(row, 4)] = g * ci[(j, 2)] * scale2[4];
                h[(row, 5 + j)] = g * ci[(j, 1)] * scale2[5 + j];
                y[row] = yi[j];
                sig[row] = sa[j];
            }
        }
        let sol = solve_series(p, series, &h, &y, &sig, &scale2, rows)?;
        series_diag[series.index()] = Some(SeriesDiagnostics {
            series,
            positions: n + 1,
            rank: sol.rank,
            unknowns: 8,
            condition_number: sol.condition,
            gyro_residual_rms_rad_s: 0.0,
            accel_residual_rms_m_s2: sol.residual_rms,
            initial_attitude_error: AttitudeError {
                phi_onhe_rad: Vector3::new(sol.x[4], 0.0, sol.x[3]),
            },
            max_turn_deviation_rad: p.data[series.index()].max_turn_deviation_rad,
        });
        accel[series.index() - 1] = Some(sol);
    }

    // Each accelerometer parameter from the series that determines it best.
    let mut accel_bias = [Estimate::UNOBSERVABLE; 3];
    let mut accel_scale = [Estimate::UNOBSERVABLE; 3];
    // Which series each of the 6 accelerometer parameters (Δa, d) came from (index into
    // `accel`) and its column there.
    let mut source: [Option<(usize, usize)>; 6] = [None; 6];
    for (k, sol) in accel.iter().enumerate() {
        let Some(sol) = sol else { continue };
        for j in 0..3 {
            for (slot, col, out) in [
                (j, j, &mut accel_bias[j]),
                (3 + j, 5 + j, &mut accel_scale[j]),
            ] {
                if sol.observable[col] && sol.std[col] < out.std_dev {
                    *out = estimate(sol.x[col], sol.std[col], true);
                    source[slot] = Some((k, col));
                }
            }
        }
    }
    let mut covariance = SMatrix::<f64, 9, 9>::zeros();
    for a in 0..3 {
        for b in 0..3 {
            covariance[(a, b)] = s1.cov[(a, b)];
        }
    }
    for a in 0..6 {
        for b in 0..6 {
            if let (Some((ka, ca)), Some((kb, cb))) = (source[a], source[b]) {
                if ka == kb {
                    if let Some(sol) = &accel[ka] {
                        covariance[(3 + a, 3 + b)] = sol.cov[(ca, cb)];
                    }
                }
            }
        }
    }
    // The cross with the last reading: the accelerometer parameters taken from the last
    // series, their rows of that series' `last_cross` (module doc; the rest is 0).
    let last = if cfg.series3 { 1 } else { 0 };
    let mut cross = SMatrix::<f64, 9, 6>::zeros();
    if let Some(sol) = &accel[last] {
        for (slot, src) in source.iter().enumerate() {
            if let Some((series, col)) = *src {
                if series == last {
                    for k in 0..3 {
                        cross[(3 + slot, 3 + k)] = sol.last_cross[(col, k)];
                    }
                }
            }
        }
    }
    let out = SolveOutput {
        gyro_bias,
        accel_bias,
        accel_scale,
        covariance,
        series: series_diag,
    };
    Ok((out, cross))
}

#[cfg(test)]
mod tests {
    use super::super::{LastReadingNoise, ObservationModel, ProcedureConfig, TriadNoise};
    use super::*;
    use crate::attitude::{exp_so3, Attitude, Euler};
    use crate::filters::PositionReading;
    use crate::platform::PlatformAxis;
    use crate::units::{ARCSEC, DEG, DEG_PER_HOUR, DEG_PER_SQRT_HOUR, G0};
    use nalgebra::Matrix3;

    /// The corrections the final alignment applies: Δω̂, Δâ, d̂ (0 where not observable).
    fn corrections(out: &SolveOutput) -> [f64; 9] {
        let mut c = [0.0; 9];
        for j in 0..3 {
            c[j] = out.gyro_bias[j].correction();
            c[3 + j] = out.accel_bias[j].correction();
            c[6 + j] = out.accel_scale[j].correction();
        }
        c
    }

    /// The oracle, the six solves that computed the cross before issue 28: the model is
    /// linear in the readings, so the corrections' response `Δx̂_k` to the last reading moved
    /// along component k by a step `h_k` is the gain's column times the step, and
    /// `Cov(x̂ − x, e_k) = G_k σ_k² = Δx̂_k σ_k² / h_k`.
    ///
    /// The step is `steps` σ_k, as applied: `h_k = fl(r_k + steps σ_k) − r_k` (exact where
    /// `|r_k| ≥ steps σ_k`, Dekker's Fast2Sum; within ε relative otherwise). Returns that
    /// cross, and `Δx̂_k σ_k / steps` as the cross was computed (with `steps` = 1, the same
    /// operations as before), which carries the step's rounding, `ε |r_k| / σ_k` relative
    /// (about 1e-11 for a specific force of g read to 5e-6 g). The difference of two estimates
    /// carries theirs, `ε Σ_i |G_ai y_i| σ_k / h_k`: a longer step (the model is linear) makes
    /// it smaller. A column whose solve fails is 0.
    fn finite_difference_cross(
        p: &Procedure,
        sigma: &[f64; 6],
        steps: f64,
    ) -> (SMatrix<f64, 9, 6>, SMatrix<f64, 9, 6>) {
        let last = p.series_run().last().unwrap_or(Series::Two);
        let n_last = p.cfg.turns_in(last).n_turns;
        let r = *p.reading(last, n_last);
        let (out, _) = solve(p).unwrap();
        let base = corrections(&out);
        let mut exact_step = SMatrix::<f64, 9, 6>::zeros();
        let mut as_was = SMatrix::<f64, 9, 6>::zeros();
        let mut moved = p.clone();
        for (k, s) in sigma.iter().enumerate() {
            let mut rk = r;
            let component = if k < 3 {
                &mut rk.rate_rad_s[k]
            } else {
                &mut rk.specific_force_m_s2[k - 3]
            };
            let before = *component;
            *component += steps * s;
            let h = *component - before;
            moved.data[last.index()].readings[n_last] = rk;
            if let Ok((o, _)) = solve(&moved) {
                let c = corrections(&o);
                for a in 0..9 {
                    exact_step[(a, k)] = (c[a] - base[a]) / h * s * s;
                    as_was[(a, k)] = (c[a] - base[a]) / steps * s;
                }
            }
        }
        (exact_step, as_was)
    }

    /// SplitMix64's next value, uniform in [−1, 1).
    fn signed(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        2.0 * ((z >> 11) as f64 / (1u64 << 53) as f64) - 1.0
    }

    /// A procedure fed the whole schedule of `cfg` (series 1 from OX near west, the
    /// repositioning by π about OZ, series 2 about OX, series 3 about OZ; the platform axes
    /// `Qᵀ` of the sensor axes) with the paper's size of sensor errors, signs from `seed`, and
    /// standard errors that vary from position to position; with `noisy`, the means carry
    /// noise of about their standard error.
    fn fed(cfg: ProcedureConfig, seed: u64, noisy: bool) -> Procedure {
        let mut state = seed;
        let mut sign = || if signed(&mut state) < 0.0 { -1.0 } else { 1.0 };
        let bias_w = Vector3::new(sign(), sign(), sign()) * 0.01 * DEG_PER_HOUR;
        let bias_a = Vector3::new(sign(), sign(), sign()) * 2e-4 * G0;
        let scale_a = Vector3::new(sign(), sign(), sign()) * 1e-5;
        let q = cfg.q_sensor_from_platform;
        let (g_n, w_n) = (
            cfg.site.specific_force(LocalFrame::Onhe),
            cfg.site.earth_rate(LocalFrame::Onhe),
        );
        let mut c = Attitude::from_euler(
            LocalFrame::Onhe,
            Euler::new(-88.0 * DEG, 0.3 * DEG, -0.2 * DEG),
        )
        .dcm();
        let mut p = Procedure::new(cfg).unwrap();
        for series in p.series_run().collect::<Vec<_>>() {
            if series == Series::Two {
                c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
            }
            for i in 0..=cfg.n_turns {
                if i > 0 {
                    c = series.turn_axis().turn_matrix(cfg.delta_rad) * c;
                }
                let cs = q * c;
                let se_w =
                    Vector3::from_fn(|_, _| (1.0 + 0.5 * signed(&mut state)) * 3e-3) * DEG_PER_HOUR;
                let se_a = Vector3::from_fn(|_, _| (1.0 + 0.5 * signed(&mut state)) * 5e-6) * G0;
                let mut w = cs * w_n + bias_w;
                let mut f =
                    (Matrix3::identity() + Matrix3::from_diagonal(&scale_a)) * (cs * g_n) + bias_a;
                if noisy {
                    // Uniform on ±√3 σ: the standard deviation σ.
                    for j in 0..3 {
                        w[j] += 1.732 * se_w[j] * signed(&mut state);
                        f[j] += 1.732 * se_a[j] * signed(&mut state);
                    }
                }
                let r = PositionReading {
                    rate_std_err_rad_s: se_w,
                    specific_force_std_err_m_s2: se_a,
                    ..PositionReading::from_means(w, f, 60.0)
                };
                p.feed(PositionTag::new(series, i), &r).unwrap();
            }
        }
        p
    }

    /// The schedules of the test: the paper's (series 1 and 2, n = 4, δ = π/8), with series 3,
    /// longer ones of every row size the solve is built for (15, 27 and 51 rows) with negative
    /// and other turn angles, sensor axes turned from the platform's, and a white-noise model
    /// with quanta (the floor of `row_sigmas`). (The table priors are the `Joint` model's and
    /// the bound's alone: `solve` does not read them.)
    fn scenarios() -> Vec<(&'static str, ProcedureConfig, bool)> {
        let mut out = Vec::new();
        let cfg = ProcedureConfig {
            model: ObservationModel::Paper,
            ..ProcedureConfig::default()
        };
        out.push(("paper schedule", cfg, false));
        out.push(("paper schedule, noisy", cfg, true));
        let mut s3 = cfg;
        s3.series3 = true;
        out.push(("series 3", s3, false));
        out.push(("series 3, noisy", s3, true));
        let mut long = s3;
        long.n_turns = 8;
        long.delta_rad = -core::f64::consts::PI / 6.0;
        long.q_sensor_from_platform = exp_so3(&Vector3::new(0.01, -0.02, 0.015));
        out.push(("series 3, n = 8, δ = −π/6, Q ≠ I, noisy", long, true));
        let mut longest = cfg;
        longest.n_turns = 12;
        longest.delta_rad = core::f64::consts::PI / 12.0;
        longest.noise.gyro = TriadNoise::white(0.003 * DEG_PER_SQRT_HOUR);
        longest.noise.accel = TriadNoise::white(5e-6 * G0);
        longest.gyro_quantization_rad = ARCSEC;
        longest.accel_quantization_m_s = 1e-5;
        out.push((
            "n = 12, δ = π/12, noise model and quanta, noisy",
            longest,
            true,
        ));
        let mut longest3 = longest;
        longest3.series3 = true;
        out.push((
            "series 3, n = 12, noise model and quanta, noisy",
            longest3,
            true,
        ));
        out
    }

    /// The closed form (the gain's columns of the last position's rows times their variances)
    /// is the six-solve response of the estimate to the last reading to rounding, on every
    /// scenario, with steps of 10⁴ σ (where the oracle's own rounding is below what is
    /// checked): the gyro rows and the rate columns exactly 0 in both, as the rows of the
    /// parameters from another series (series 2 when series 3 runs) and of the unobservable
    /// ones; every other entry within 1e-12 of the largest it could be, `√P_aa σ_k`, and,
    /// in a column the estimate responds to (its largest entry above 1e-6 of that), within
    /// 1e-12 of its column's largest. The attitude σ of the final alignment with either cross
    /// agrees to 1e-12 relative; with the cross as it was computed (steps of one σ), to that
    /// one's rounding; and the estimate is the same bits.
    #[test]
    fn the_closed_form_cross_is_the_six_solve_response() {
        for (seed, (name, cfg, noisy)) in scenarios().into_iter().enumerate() {
            let p = fed(cfg, 1000 + seed as u64, noisy);
            let sigma = p.last_reading_sigma();
            let (out, cross) = solve(&p).unwrap();
            let (fd, _) = finite_difference_cross(&p, &sigma, 1e4);
            let (_, as_was) = finite_difference_cross(&p, &sigma, 1.0);
            assert!(fd.amax() > 0.0, "{name}: a vacuous oracle");
            // The largest the entries could be (Cauchy–Schwarz), from the estimate's σ.
            let bound = |a: usize, k: usize| math::sqrt(out.covariance[(a, a)]) * sigma[k];
            let (mut worst_bound, mut worst_col, mut worst_as_was) = (0.0f64, 0.0f64, 0.0f64);
            for k in 0..6 {
                let col_max = fd.column(k).amax();
                let largest = (0..9).map(|a| bound(a, k)).fold(0.0, f64::max);
                let responds = col_max > 1e-6 * largest;
                for a in 0..9 {
                    let (c, d) = (cross[(a, k)], fd[(a, k)]);
                    if a < 3 || k < 3 {
                        assert_eq!(
                            (c, d, as_was[(a, k)]),
                            (0.0, 0.0, 0.0),
                            "{name}: ({a}, {k})"
                        );
                        continue;
                    }
                    let diff = (c - d).abs();
                    assert!(
                        diff <= 1e-12 * bound(a, k),
                        "{name}: ({a}, {k}): {c:e} vs {d:e}"
                    );
                    if bound(a, k) > 0.0 {
                        worst_bound = worst_bound.max(diff / bound(a, k));
                    }
                    if responds {
                        assert!(
                            diff <= 1e-12 * col_max,
                            "{name}: ({a}, {k}): {c:e} vs {d:e}"
                        );
                        worst_col = worst_col.max(diff / col_max);
                        worst_as_was = worst_as_was.max((c - as_was[(a, k)]).abs() / col_max);
                    }
                }
            }
            // The parameters with a cross are those of the last series, in both.
            let with_cross = (3..9).filter(|a| cross.row(*a).amax() > 0.0).count();
            assert!(with_cross > 0, "{name}");
            for a in 3..9 {
                let zero = |m: &SMatrix<f64, 9, 6>| m.row(a).amax() == 0.0;
                assert_eq!(zero(&cross), zero(&fd), "{name}: row {a}");
            }
            let cal = p.finish().unwrap();
            let mut sigma_rel = [0.0; 2];
            for (rel, oracle) in sigma_rel.iter_mut().zip([fd, as_was]) {
                let noise = LastReadingNoise {
                    sigma,
                    cross: oracle,
                };
                let old = p.final_alignment(out, &noise).unwrap();
                assert_eq!(cal.gyro_bias_rad_s, old.gyro_bias_rad_s, "{name}");
                assert_eq!(cal.accel_bias_m_s2, old.accel_bias_m_s2, "{name}");
                assert_eq!(cal.accel_scale, old.accel_scale, "{name}");
                assert_eq!(cal.attitude.dcm(), old.attitude.dcm(), "{name}");
                let (a, b) = (
                    cal.predicted_error_std.to_vector(),
                    old.predicted_error_std.to_vector(),
                );
                *rel = (a - b).abs().component_div(&b).max();
            }
            assert!(sigma_rel[0] < 1e-12, "{name}: {sigma_rel:?}");
            assert!(sigma_rel[1] < 1e-9, "{name}: {sigma_rel:?}");
            std::println!(
                "{name}: cross within {worst_bound:.1e} of √P_aa σ_k, {worst_col:.1e} of its \
                 columns' largest ({worst_as_was:.1e} as it was computed); attitude σ within \
                 {:.1e} ({:.1e}); {with_cross} accelerometer parameters with a cross",
                sigma_rel[0],
                sigma_rel[1]
            );
        }
    }
}
