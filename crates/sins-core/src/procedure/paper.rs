//! The `Paper` observation model: eqs. (7) and (13) exactly as printed, each series solved on
//! its own with Greville's pseudo-inverse (eqs. 8 and 14).
//!
//! The matrices are stacked into fixed-size arrays of `MAX_POSITIONS` positions; the rows of
//! positions not run are zero and skipped. The unknowns are expressed in units of their expected
//! size before the recursion (a change of units only, so that the rank tolerance compares like
//! with like); their observability comes from the projector H⁺H of the same recursion.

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

pub(super) fn solve(p: &Procedure) -> Result<SolveOutput, ProcedureError> {
    // The matrices are sized for the schedule's rows, 3(n + 1): the paper's n = 4 fills 15,
    // and every product of the solve costs in proportion to the rows it is sized for.
    match 3 * (p.cfg.n_turns + 1) {
        r if r <= 15 => solve_rows::<15>(p),
        r if r <= 27 => solve_rows::<27>(p),
        _ => solve_rows::<ROWS>(p),
    }
}

/// [`solve`] with `R ≥ 3(n + 1)` rows in the fixed-size matrices.
fn solve_rows<const R: usize>(p: &Procedure) -> Result<SolveOutput, ProcedureError> {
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
    Ok(SolveOutput {
        gyro_bias,
        accel_bias,
        accel_scale,
        covariance,
        series: series_diag,
    })
}
