//! The `Consistent` observation model: every position of every series in one weighted
//! square-root least-squares problem, with the full attitude error of each series' initial
//! two-vector estimate (the tilt terms that eq. (7) drops, method.md §6) and gyro and
//! accelerometer rows at every position; relinearised by Gauss–Newton.
//!
//! Unknowns (K = 18, in units of [`super::ParameterScales`]):
//! `Δω (0..3), Δa (3..6), d (6..9), Φ₁ (9..12), Φ₂ (12..15), Φ₃ (15..18)`.
//! Rows of position i of series s, with `Ĉ_i = Q ΔC^i Qᵀ Ĉ_s` (eq. 5) and
//! `C_i = Ĉ_i (I + [Φ_s×])` (eq. 6):
//!
//! ```text
//! ω̃_i − Ĉ_i ω_n = Δω − Ĉ_i [ω_n×] Φ_s                     (eq. 4 with the whole of Φ_s)
//! ã_i − Ĉ_i g_n = Δa + diag(Ĉ_i g_n) d − Ĉ_i [g_n×] Φ_s     (eq. 10)
//! ```
//!
//! A series not run leaves its Φ columns zero: they are unobservable and the minimum-norm
//! solution sets them to 0 without touching the others.

use nalgebra::{Matrix3, SVector, Vector3};

use super::{
    Estimate, PositionTag, Procedure, ProcedureError, Series, SeriesDiagnostics, SolveOutput,
};
use crate::attitude::{exp_so3, log_so3, skew, AttitudeError};
use crate::frame::LocalFrame;
use crate::lsq::{LsqConfig, LsqSolution, SqrtInfoAccumulator};
use crate::math;

const K: usize = 18;

fn scales(p: &Procedure) -> SVector<f64, K> {
    let s = &p.cfg.scales;
    let mut d = SVector::<f64, K>::zeros();
    for j in 0..3 {
        d[j] = s.gyro_bias_rad_s;
        d[3 + j] = s.accel_bias_m_s2;
        d[6 + j] = s.accel_scale;
    }
    for j in 9..K {
        d[j] = s.attitude_rad;
    }
    d
}

/// Rows of one position: (gyro rows, accel rows) as 3×K blocks in scaled units, and the
/// observations.
fn position_rows(
    series: Series,
    ci: &Matrix3<f64>,
    ei: &Matrix3<f64>,
    d: &SVector<f64, K>,
    w_n: &Vector3<f64>,
    g_n: &Vector3<f64>,
) -> (nalgebra::SMatrix<f64, 6, K>, Vector3<f64>, Vector3<f64>) {
    let mut h = nalgebra::SMatrix::<f64, 6, K>::zeros();
    let phi = 9 + 3 * series.index();
    // Φ at position i is E_iᵀ Φ_s (Earth rotation since position 0 with measured turns).
    let hw = -(ci * skew(w_n) * ei.transpose());
    let ha = -(ci * skew(g_n) * ei.transpose());
    let f_pred = ci * g_n;
    for j in 0..3 {
        h[(j, j)] = d[j];
        h[(3 + j, 3 + j)] = d[3 + j];
        h[(3 + j, 6 + j)] = f_pred[j] * d[6 + j];
        for m in 0..3 {
            h[(j, phi + m)] = hw[(j, m)] * d[phi + m];
            h[(3 + j, phi + m)] = ha[(j, m)] * d[phi + m];
        }
    }
    (h, ci * w_n, f_pred)
}

/// A solve in which a direction counts as observable when the data determine it to better than
/// its expected size: singular value ≥ 1 of the scaled, weighted problem.
fn solve_thresholded(
    acc: &SqrtInfoAccumulator<K>,
    observability_tol: f64,
) -> Result<LsqSolution<K>, ProcedureError> {
    let cfg = LsqConfig::default()
        .with_rank_rtol(1e-15)
        .with_rank_atol(1.0)
        .with_observability_tol(observability_tol);
    acc.solve(&cfg)
        .map_err(|source| ProcedureError::LeastSquares {
            series: None,
            source,
        })
}

/// The solve, and `Cov(x̂ − x, e)` of the estimate's (Δω, Δa, d) with the noise `e` of the
/// last position's reading (rate, specific force) \[SI²\]: with the rows `A_l` of that
/// reading and their weights `W_l = Σ_l⁻¹`, `x̂ = P Aᵀ W y` gives `P A_lᵀ W_l Σ_l = P A_lᵀ`
/// (0 for a parameter the geometry does not determine: it corrects nothing).
///
/// In a frame of its own: inlined into `Procedure::finish_classic`, its matrices made that
/// frame 46 kB on the Cortex-M4F (`examples/embedded`), on the stack of the `Paper` model's
/// solve as well.
#[inline(never)]
pub(super) fn solve(
    p: &Procedure,
) -> Result<(SolveOutput, nalgebra::SMatrix<f64, 9, 6>), ProcedureError> {
    let cfg = &p.cfg;
    let n = cfg.n_turns;
    let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
    let g_n = cfg.site.specific_force(LocalFrame::Onhe);
    let d = scales(p);
    let runs = [Series::One, Series::Two, Series::Three].map(|s| s != Series::Three || cfg.series3);

    // Initial estimates Ĉ_s from the raw readings at position 0 of every series.
    let mut c0 = [Matrix3::identity(); 3];
    for s in p.series_run() {
        c0[s.index()] = p.two_vector_at(PositionTag::new(s, 0), p.reading(s, 0))?;
    }
    let c_start = c0;
    let mut sol = None;
    let mut structure: Option<LsqSolution<K>> = None;
    let mut bias = Vector3::zeros();
    let (fg, fa) = (cfg.gyro_floor_rad_s, cfg.accel_floor_m_s2);
    for _ in 0..cfg.iterations {
        // `acc`: rows weighted by the standard errors of the readings (the estimate and its
        // covariance); `acc_geometry`: the same rows weighted by the floors alone, i.e. by the
        // accuracy of the model — which parameters the schedule can determine at all, whatever
        // the noise of this record (built once: the geometry does not change between
        // relinearisations).
        let mut acc = SqrtInfoAccumulator::<K>::new();
        let mut acc_geometry = SqrtInfoAccumulator::<K>::new();
        let lsq = |s| {
            move |source| ProcedureError::LeastSquares {
                series: Some(s),
                source,
            }
        };
        for s in p.series_run() {
            let (chain, earth) = p.predicted_chain(s, &c0[s.index()], &bias);
            for i in 0..=n {
                let r = p.reading(s, i);
                let (h, w_pred, f_pred) = position_rows(s, &chain[i], &earth[i], &d, &w_n, &g_n);
                let (sw, sa) = p.row_sigmas(r);
                let mut y = SVector::<f64, 6>::zeros();
                let mut wt = SVector::<f64, 6>::zeros();
                let mut wg = SVector::<f64, 6>::zeros();
                for j in 0..3 {
                    y[j] = r.rate_rad_s[j] - w_pred[j];
                    y[3 + j] = r.specific_force_m_s2[j] - f_pred[j];
                    wt[j] = 1.0 / (sw[j] * sw[j]);
                    wt[3 + j] = 1.0 / (sa[j] * sa[j]);
                    wg[j] = 1.0 / (fg * fg);
                    wg[3 + j] = 1.0 / (fa * fa);
                }
                acc.add_rows(&h, &y, Some(&wt)).map_err(lsq(s))?;
                if structure.is_none() {
                    acc_geometry.add_rows(&h, &y, Some(&wg)).map_err(lsq(s))?;
                }
            }
        }
        if structure.is_none() {
            structure = Some(solve_thresholded(&acc_geometry, cfg.observability_tol)?);
        }
        let Some(geometry) = structure.as_ref() else {
            break;
        };
        // The directions the geometry cannot determine are held at zero (the minimum-norm
        // choice) by heavy pseudo-observations, far above any information in the data.
        let heavy = 1e8 * acc.r().norm_squared().max(f64::MIN_POSITIVE);
        for v in geometry.null_space() {
            acc.add_row(&v, 0.0, heavy)
                .map_err(|source| ProcedureError::LeastSquares {
                    series: None,
                    source,
                })?;
        }
        // Full rank by construction: back substitution. The SVD only for a pathological R.
        let (x, cov) = match acc.solve_regular(1.0) {
            Some(s) => s,
            None => acc
                .solve(
                    &LsqConfig::default()
                        .with_rank_rtol(1e-14)
                        .with_observability_tol(cfg.observability_tol),
                )
                .map(|s| (s.x, s.covariance))
                .map_err(|source| ProcedureError::LeastSquares {
                    series: None,
                    source,
                })?,
        };
        // Relinearise: Ĉ_s ← Ĉ_s exp([Φ_s×]) (C_true = C_est (I + [Φ×])).
        for s in p.series_run() {
            let k = 9 + 3 * s.index();
            let phi = Vector3::new(x[k] * d[k], x[k + 1] * d[k + 1], x[k + 2] * d[k + 2]);
            c0[s.index()] = c0[s.index()] * exp_so3(&phi);
        }
        bias = Vector3::new(x[0] * d[0], x[1] * d[1], x[2] * d[2]);
        sol = Some((x, cov));
    }
    let (Some((x, cov)), Some(geometry)) = (sol, structure) else {
        return Err(ProcedureError::InvalidConfig {
            what: "iterations",
            value: 0.0,
        });
    };
    // Observability is the geometry's; rank and condition too (the data solve is full rank by
    // construction).
    let observable = geometry.observable;
    let rank = geometry.rank;
    // The diagnostics' condition number ‖A‖_F‖A⁺‖_F over the determined directions (the null
    // space of a series not run would make σ₁/σ_K infinite).
    let sv = &geometry.singular_values;
    let inv2: f64 = (0..geometry.rank).map(|j| 1.0 / (sv[j] * sv[j])).sum();
    let condition_number = sv.norm() * math::sqrt(inv2);

    let est = |j: usize| -> Estimate {
        if observable[j] {
            Estimate {
                value: Some(x[j] * d[j]),
                std_dev: math::sqrt(cov[(j, j)].max(0.0)) * d[j],
                observable: true,
            }
        } else {
            Estimate::UNOBSERVABLE
        }
    };
    let gyro_bias = [0, 1, 2].map(est);
    let accel_bias = [3, 4, 5].map(est);
    let accel_scale = [6, 7, 8].map(est);
    let mut covariance = nalgebra::SMatrix::<f64, 9, 9>::zeros();
    for a in 0..9 {
        for b in 0..9 {
            covariance[(a, b)] = cov[(a, b)] * d[a] * d[b];
        }
    }

    // Residuals per series after the last relinearisation, with the final estimates.
    let mut x_si = SVector::<f64, K>::zeros();
    for j in 0..9 {
        x_si[j] = if observable[j] { x[j] } else { 0.0 };
    }
    let mut series = [None; 3];
    let unknowns = 9 + 3 * runs.iter().filter(|r| **r).count();
    for s in p.series_run() {
        let (mut sw2, mut sa2) = (0.0, 0.0);
        let (chain, earth) = p.predicted_chain(s, &c0[s.index()], &bias);
        for i in 0..=n {
            let r = p.reading(s, i);
            let (h, w_pred, f_pred) = position_rows(s, &chain[i], &earth[i], &d, &w_n, &g_n);
            let pred = h * x_si;
            for j in 0..3 {
                let ew = r.rate_rad_s[j] - w_pred[j] - pred[j];
                let ea = r.specific_force_m_s2[j] - f_pred[j] - pred[3 + j];
                sw2 += ew * ew;
                sa2 += ea * ea;
            }
        }
        let m = (3 * (n + 1)) as f64;
        series[s.index()] = Some(SeriesDiagnostics {
            series: s,
            positions: n + 1,
            rank,
            unknowns,
            condition_number,
            gyro_residual_rms_rad_s: math::sqrt(sw2 / m),
            accel_residual_rms_m_s2: math::sqrt(sa2 / m),
            initial_attitude_error: AttitudeError {
                phi_onhe_rad: log_so3(&(c_start[s.index()].transpose() * c0[s.index()])),
            },
            max_turn_deviation_rad: p.data[s.index()].max_turn_deviation_rad,
        });
    }
    let last = p.series_run().last().unwrap_or(Series::Two);
    let (chain, earth) = p.predicted_chain(last, &c0[last.index()], &bias);
    let (h, _, _) = position_rows(last, &chain[n], &earth[n], &d, &w_n, &g_n);
    let ph = cov * h.transpose();
    let mut cross = nalgebra::SMatrix::<f64, 9, 6>::zeros();
    for a in (0..9).filter(|a| observable[*a]) {
        for k in 0..6 {
            cross[(a, k)] = ph[(a, k)] * d[a];
        }
    }
    Ok((
        SolveOutput {
            gyro_bias,
            accel_bias,
            accel_scale,
            covariance,
            series,
        },
        cross,
    ))
}
