//! The tests' reference for the joint solve, written from the model's definition and none
//! of the solver's arithmetic: the whitened residual vector r(x) of every reading, every
//! tie of a gyro-measured turn to its commanded one and every prior, evaluated at the
//! linearisation point moved by a scaled step x; its Jacobian by central differences (no
//! analytic derivative at all); Gauss–Newton on it with nalgebra's dense Cholesky; the
//! covariance as nalgebra's inverse of JᵀJ, and the attitude's as A (JᵀJ)⁻¹ Aᵀ with A, too,
//! by differences of the attitude chain.
//!
//! What it shares with the solver is the problem's definition only: the layout (columns,
//! units, priors), the noise covariance of each axis, a measured turn's error rotation (the
//! model of the gyro errors over a turn), the step of the linearisation point and the
//! conditioning figure's definition.
//!
//! The solver linearises the error rotations at zero (a right Jacobian of `exp` taken as the
//! identity) and the tie's `log` likewise; the differences here take the model exactly. The
//! two therefore meet to the size of those rotations (about 10⁻⁵ rad), not to rounding: a
//! wrong or missing term in the solver's Jacobian shows as a discrepancy of order one.

extern crate std;

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, UnitQuaternion, Vector3};
use std::vec;
use std::vec::Vec;

use super::*;

/// The scaled step of the central differences. The units make every column O(1) at the
/// size of its parameter, and the model is linear to 10⁻⁵ over that range, so truncation is
/// negligible; a larger step keeps the rounding of readings near 1 g (whitened to ~10⁶) small.
const FD_STEP: f64 = 1e-2;

/// The weights of one Gauss–Newton pass, frozen at its linearisation point (as the solver
/// holds them): the noise factors of the six axes and each tie's whitening.
struct Weights {
    /// Lower Cholesky factor of each sensor axis's noise covariance over the positions.
    axis: Vec<DMatrix<f64>>,
    /// Per position: the whitening of its measured turn's tie to the commanded one.
    tie: Vec<Option<Matrix3<f64>>>,
    /// The lower Cholesky factor of the commanded turns' scaled prior covariance.
    turns: Option<DMatrix<f64>>,
}

/// The attitude chain of a linearisation point: the attitude at every position, and for each
/// measured turn tied to a commanded one the attitude before it.
fn chain(pb: &Problem<'_, '_>, nom: &Nominal) -> (Vec<Matrix3<f64>>, Vec<Option<Matrix3<f64>>>) {
    let q = pb.cfg.q_sensor_from_platform;
    let mut cs = Vec::with_capacity(pb.np);
    let mut before = vec![None; pb.np];
    let mut c = nom.c0;
    for (j, slot) in before.iter_mut().enumerate() {
        c = match pb.position(j).link {
            Link::First => nom.c0,
            Link::Commanded {
                axis, angle_rad, ..
            } => q * axis.turn_matrix(angle_rad + nom.link[j].x) * q.transpose() * c,
            Link::Measured {
                turn, commanded, ..
            } => {
                if commanded.is_some() {
                    *slot = Some(c);
                }
                let e = turn.error_rotation(&nom.bg, &nom.kg, &nom.gs) + nom.link[j];
                turn.rotation * exp_so3(&e) * c * exp_so3(&(pb.w_n * turn.duration_s))
            }
            Link::Free { .. } => nom.free_c[j],
        };
        cs.push(c);
    }
    (cs, before)
}

/// The rotation vector of the residual rotation between the commanded step from `c_prev`
/// and the measured attitude `c_meas` (sensor-axes turn axis `a_s`), from its quaternion.
fn tie_residual(
    c_prev: &Matrix3<f64>,
    c_meas: &Matrix3<f64>,
    a_s: &Vector3<f64>,
    angle_rad: f64,
) -> Vector3<f64> {
    // The passive matrix of a right-handed turn by θ about a: exp(−θ [a×]).
    let step = exp_so3(&(-angle_rad * a_s));
    let resid = (step * c_prev).transpose() * c_meas;
    UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(resid)).scaled_axis()
}

/// The sensor-axes direction of platform axis `axis`.
fn sensor_axis(pb: &Problem<'_, '_>, axis: PlatformAxis) -> Vector3<f64> {
    let mut e = Vector3::zeros();
    e[axis.index()] = 1.0;
    pb.cfg.q_sensor_from_platform * e
}

impl Weights {
    /// The weights at linearisation point `nom`.
    fn at(pb: &Problem<'_, '_>, nom: &Nominal) -> Result<Self, ProcedureError> {
        let np = pb.np;
        let not_pd = |column| ProcedureError::LeastSquares {
            series: None,
            source: LsqError::NotPositiveDefinite {
                what: "joint noise covariance",
                column,
            },
        };
        let mut axis = Vec::with_capacity(6);
        let mut slow = vec![0.0; np * np];
        for a in 0..6 {
            let mut r = vec![0.0; np * np];
            pb.axis_covariance(a, &mut r, &mut slow, a % 3 == 0);
            // Only the lower triangle is filled.
            let full = DMatrix::from_fn(np, np, |i, j| r[i.max(j) * np + i.min(j)]);
            axis.push(full.cholesky().ok_or_else(|| not_pd(a))?.l());
        }
        let (_, before) = chain(pb, nom);
        let mut tie = vec![None; np];
        if let Some(tp) = pb.cfg.priors.table {
            for j in 0..np {
                let (
                    Some(c_prev),
                    Link::Measured {
                        commanded: Some((ax, angle)),
                        ..
                    },
                ) = (before[j], pb.position(j).link)
                else {
                    continue;
                };
                // Σ = σ_angle² u uᵀ + σ_axis² (I − u uᵀ), u the turn axis in the attitude's
                // components; whitened in a frame whose x is u.
                let u = (c_prev.transpose() * sensor_axis(pb, ax)).normalize();
                let floor = 1e-8;
                let (s_angle, s_axis) = (tp.angle_sigma(angle).max(floor), tp.axis_rad.max(floor));
                let r = Rotation3::rotation_between(&Vector3::x(), &u).unwrap_or_else(|| {
                    Rotation3::from_axis_angle(&Vector3::z_axis(), core::f64::consts::PI)
                });
                tie[j] = Some(
                    Matrix3::from_diagonal(&Vector3::new(
                        1.0 / s_angle,
                        1.0 / s_axis,
                        1.0 / s_axis,
                    )) * r.matrix().transpose(),
                );
            }
        }
        let l = pb.layout;
        let t = l.n_turn_cols;
        let turns = if t == 0 {
            None
        } else {
            let tp = pb.cfg.priors.table.unwrap_or(TablePrior::EXACT);
            let s = DMatrix::from_fn(t, t, |m, n| {
                turn_prior_cov(&tp, l, m, n) / (l.unit[l.turn_cols[m].0] * l.unit[l.turn_cols[n].0])
            });
            Some(s.cholesky().ok_or_else(|| not_pd(0))?.l())
        };
        Ok(Weights { axis, tie, turns })
    }

    /// The whitened residual vector at `nom` moved by the scaled step `dx`.
    fn residuals(&self, pb: &Problem<'_, '_>, nom: &Nominal, dx: &[f64]) -> DVector<f64> {
        let mut at = *nom;
        apply_step(pb, &mut at, dx);
        let np = pb.np;
        let (cs, before) = chain(pb, &at);
        let mut out = Vec::new();
        // The readings, axis by axis over the positions: L_a⁻¹ (reading − predicted).
        let i3 = Matrix3::identity();
        for a in 0..6 {
            let y = DVector::from_fn(np, |j, _| {
                let c = cs[j];
                let rd = pb.position(j).reading;
                if a < 3 {
                    let w = (i3 + at.kg) * (c * pb.w_n) + at.bg + at.gs * (c * pb.g_n);
                    rd.rate_rad_s[a] - w[a]
                } else {
                    let f = (i3 + at.ka) * (c * pb.g_n) + at.ba;
                    rd.specific_force_m_s2[a - 3] - f[a - 3]
                }
            });
            let z = self.axis[a]
                .solve_lower_triangular(&y)
                .expect("a Cholesky factor has a non-zero diagonal");
            out.extend(z.iter());
        }
        // The ties of measured turns to the commanded ones.
        for j in 0..np {
            if let (
                Some(w),
                Some(c_prev),
                Link::Measured {
                    commanded: Some((ax, angle)),
                    ..
                },
            ) = (self.tie[j], before[j], pb.position(j).link)
            {
                let rho = tie_residual(&c_prev, &cs[j], &sensor_axis(pb, ax), angle);
                out.extend((w * rho).iter());
            }
        }
        // The diagonal priors on the totals, and the commanded turns' dense prior.
        let l = pb.layout;
        for c in 0..l.k {
            if l.info[c] > 0.0 {
                out.push(math::sqrt(l.info[c]) * at.total[c]);
            }
        }
        if let Some(lt) = &self.turns {
            let t = l.n_turn_cols;
            let x = DVector::from_fn(t, |m, _| at.total[l.turn_cols[m].0]);
            let z = lt.solve_lower_triangular(&x).expect("non-zero diagonal");
            out.extend(z.iter());
        }
        DVector::from_vec(out)
    }

    /// The residuals at `nom` and their Jacobian by central differences in the scaled step.
    fn linearise(&self, pb: &Problem<'_, '_>, nom: &Nominal) -> (DVector<f64>, DMatrix<f64>) {
        let k = pb.layout.k;
        let zero = vec![0.0; k];
        let r0 = self.residuals(pb, nom, &zero);
        let mut j = DMatrix::zeros(r0.len(), k);
        let mut dx = zero;
        for c in 0..k {
            dx[c] = FD_STEP;
            let plus = self.residuals(pb, nom, &dx);
            dx[c] = -FD_STEP;
            let minus = self.residuals(pb, nom, &dx);
            dx[c] = 0.0;
            j.set_column(c, &((plus - minus) / (2.0 * FD_STEP)));
        }
        (r0, j)
    }
}

/// The attitude error at the last position (right perturbation, `C = Ĉ exp([Φ×])`) per
/// scaled unit of every column, by central differences: 3×K.
fn last_attitude_jacobian(pb: &Problem<'_, '_>, nom: &Nominal) -> DMatrix<f64> {
    let k = pb.layout.k;
    let last = |dx: &[f64]| {
        let mut at = *nom;
        apply_step(pb, &mut at, dx);
        *chain(pb, &at).0.last().expect("a problem has positions")
    };
    let mut dx = vec![0.0; k];
    let c_hat = last(&dx);
    let mut a = DMatrix::zeros(3, k);
    for c in 0..k {
        dx[c] = FD_STEP;
        let plus = log_so3(&(c_hat.transpose() * last(&dx)));
        dx[c] = -FD_STEP;
        let minus = log_so3(&(c_hat.transpose() * last(&dx)));
        dx[c] = 0.0;
        let d = (plus - minus) / (2.0 * FD_STEP);
        for i in 0..3 {
            a[(i, c)] = d[i];
        }
    }
    a
}

/// Runs the reference solve (`iterations` Gauss–Newton passes, the solver's stopping rule)
/// and the covariance.
pub(super) fn solve_problem_fd(
    pb: &Problem<'_, '_>,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
) -> Result<JointSolution, ProcedureError> {
    let l = pb.layout;
    let k = l.k;
    let mut nom = Nominal {
        c0,
        bg: Vector3::zeros(),
        ba: Vector3::zeros(),
        ka: Matrix3::zeros(),
        kg: Matrix3::zeros(),
        gs: Matrix3::zeros(),
        link: [Vector3::zeros(); MAX_ALL_POSITIONS],
        free_c: *free_c,
        total: [0.0; MAX_UNKNOWNS],
    };
    let singular = ProcedureError::LeastSquares {
        series: None,
        source: LsqError::NotPositiveDefinite {
            what: "joint normal matrix",
            column: 0,
        },
    };
    let mut cov = DMatrix::zeros(k, k);
    let mut cond = f64::NAN;
    let mut prev = DVector::zeros(k);
    for pass in 0..iterations.max(1) {
        let w = Weights::at(pb, &nom)?;
        let (r, j) = w.linearise(pb, &nom);
        let n = j.transpose() * &j;
        let n_flat: Vec<f64> = (0..k * k).map(|i| n[(i / k, i % k)]).collect();
        cond = frobenius_diag_ratio(&n_flat, k);
        let chol = n.cholesky().ok_or(singular)?;
        let dx = -chol.solve(&(j.transpose() * r));
        cov = chol.inverse();
        apply_step(pb, &mut nom, dx.as_slice());
        // The solver's stopping rule: a step below 10⁻⁵ of every unit, or (without measured
        // turns) below `STOP_STEP_SIGMA` of every σ at this pass, or (with them, from the
        // third pass on) a step s and the one before it, s_prev, in σ at this pass, with
        // s < STOP_STEP_SIGMA, s ≤ s_prev / 2 and s² / (s_prev − s) below
        // `CONTRACTION_REMAINDER_SIGMA`.
        let within = |c: usize| dx[c] * dx[c] < STOP_STEP_SIGMA * STOP_STEP_SIGMA * cov[(c, c)];
        let share = |v: &DVector<f64>| {
            (0..k)
                .map(|c| v[c].abs() / cov[(c, c)].sqrt())
                .fold(0.0f64, f64::max)
        };
        let stop_rule = if pb.has_measured_turns() {
            let (s, s_prev) = (share(&dx), share(&prev));
            pass >= 2
                && s < STOP_STEP_SIGMA
                && s_prev.is_finite()
                && 2.0 * s <= s_prev
                && s * s < CONTRACTION_REMAINDER_SIGMA * (s_prev - s)
        } else {
            (0..k).all(within)
        };
        if pass >= 1 && (dx.iter().all(|d| d.abs() < 1e-5) || stop_rule) {
            break;
        }
        prev = dx;
    }
    let a_last = last_attitude_jacobian(pb, &nom);
    let phi_cov_d = &a_last * &cov * a_last.transpose();
    let phi_last_cov = Matrix3::from_fn(|i, m| phi_cov_d[(i, m)]);
    let (cs, _) = chain(pb, &nom);
    let mut c_series0 = [Matrix3::identity(); 3];
    let mut sums = [(0.0f64, 0.0f64, 0usize); 3];
    for (j, c) in cs.iter().enumerate() {
        let pj = pb.position(j);
        if pj.tag.index == 0 {
            c_series0[pj.tag.series.index()] = *c;
        }
        let (wp, fp) = pb.predicted(&nom, c);
        let e = &mut sums[pj.tag.series.index()];
        e.0 += (pj.reading.rate_rad_s - wp).norm_squared();
        e.1 += (pj.reading.specific_force_m_s2 - fp).norm_squared();
        e.2 += 3;
    }
    let mut value = [0.0; N_SLOTS];
    let mut std = [0.0; N_SLOTS];
    let mut observable = [false; N_SLOTS];
    let mut estimated = [false; N_SLOTS];
    let mut proper_prior = [false; N_SLOTS];
    for slot in 0..N_SLOTS {
        if let Some(c) = l.slot_col[slot] {
            estimated[slot] = true;
            value[slot] = slot_value(&nom, slot);
            std[slot] = math::sqrt(cov[(c, c)].max(0.0)) * l.unit[c];
            // Observable: posterior variance below half the prior's (or, flat, the unit's).
            let reference = if l.flat[c] { 1.0 } else { 1.0 / l.info[c] };
            observable[slot] = cov[(c, c)] < 0.5 * reference;
            proper_prior[slot] = !l.flat[c];
        }
    }
    let mut residual_rms = [(0.0, 0.0); 3];
    for (r, s) in residual_rms.iter_mut().zip(sums) {
        if s.2 > 0 {
            *r = (math::sqrt(s.0 / s.2 as f64), math::sqrt(s.1 / s.2 as f64));
        }
    }
    Ok(JointSolution {
        c_last: *cs.last().expect("a problem has positions"),
        phi_last_cov,
        value,
        std,
        observable,
        estimated,
        proper_prior,
        c_series0,
        residual_rms,
        unknowns: k,
        condition_number: cond,
        passes: 0,
        sigma_stop: false,
        out_of_passes_step_sigma: 0.0,
        damped_steps: 0,
        nom: None,
    })
}

#[cfg(test)]
mod tests {
    use super::super::tests::Normal;
    use super::*;
    use crate::procedure::{synthetic_turn, Reposition, SensorNoise, TablePrior};
    use crate::units::{DEG, DEG_PER_HOUR, G0};

    /// A random design: priors each flat, known zero or stated; a table prior or none; white
    /// noise from the model or from each reading's standard error, with or without slow
    /// terms; commanded or gyro-measured turns; series 3; a free or a tied repositioning.
    fn random_procedure(rng: &mut Normal) -> Procedure {
        let mut pick = |n: usize| ((rng.uniform() * n as f64) as usize).min(n - 1);
        let mut prior = |sigma: f64| match pick(3) {
            0 => None,
            1 => Some(0.0),
            _ => Some(sigma),
        };
        let priors = Priors {
            gyro_bias_rad_s: prior(0.01 * DEG_PER_HOUR),
            gyro_scale: prior(5e-6),
            gyro_misalignment_rad: prior(1e-5),
            gyro_g_sensitivity_rad_s_per_m_s2: prior(1e-9),
            accel_bias_m_s2: prior(25e-6 * G0),
            accel_scale: prior(2e-5),
            accel_misalignment_rad: prior(1e-5),
            table: None,
        };
        let mut pick = |n: usize| ((rng.uniform() * n as f64) as usize).min(n - 1);
        let table = [
            None,
            Some(TablePrior::new(1e-4, 1e-4, 0.0)),
            Some(TablePrior::new(2e-5, 5e-5, 1e-5)),
        ][pick(3)];
        let from_std_err = pick(4) == 0;
        let mut gyro = TriadNoise::white(if from_std_err {
            0.0
        } else {
            0.002 * DEG / 60.0
        });
        let mut accel = TriadNoise::white(if from_std_err { 0.0 } else { 5e-6 * G0 });
        if pick(2) == 0 {
            gyro.gauss_markov_sigma = 0.003 * DEG_PER_HOUR;
            gyro.gauss_markov_tau_s = 3600.0;
            accel.gauss_markov_sigma = 5e-6 * G0;
            accel.gauss_markov_tau_s = 600.0;
        }
        if pick(3) == 0 {
            gyro.random_walk = 1e-9;
        }
        let mut cfg = ProcedureConfig {
            priors: Priors { table, ..priors },
            noise: SensorNoise { gyro, accel },
            turns: [TurnSource::Commanded, TurnSource::Measured][pick(2)],
            series3: pick(3) == 0,
            gyro_quantization_rad: [0.0, 1e-6][pick(2)],
            accel_quantization_m_s: [0.0, 1e-5][pick(2)],
            joint_max_passes: 1 + pick(3),
            turn_check_rtol: None,
            ..Default::default()
        };
        if pick(4) == 0 {
            cfg.reposition[0] = None;
        }
        if pick(3) == 0 {
            cfg.reposition[1] = Some(Reposition {
                axis: PlatformAxis::X,
                angle_rad: core::f64::consts::FRAC_PI_2,
            });
        }
        feed(Procedure::new(cfg).unwrap(), rng, from_std_err)
    }

    /// Noisy readings of the schedule with random sensor errors and turn errors.
    fn feed(mut p: Procedure, rng: &mut Normal, std_err: bool) -> Procedure {
        let cfg = *p.config();
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let bw = rng.v3(0.01 * DEG_PER_HOUR);
        let ba = rng.v3(25e-6 * G0);
        let ka = Matrix3::from_diagonal(&rng.v3(2e-5)) + rng.m3_off(1e-5);
        let kg = Matrix3::from_diagonal(&rng.v3(5e-6)) + rng.m3_off(1e-5);
        let heading = -90.0 * DEG + rng.next() * 20.0 * DEG;
        let mut c = Attitude::from_euler(
            LocalFrame::Onhe,
            Euler::new(heading, 0.3 * DEG * rng.next(), 0.3 * DEG * rng.next()),
        )
        .dcm();
        let (dwell, turn_s): (f64, f64) = (60.0, 3.0);
        let mut t = 0.0;
        let series = [Series::One, Series::Two, Series::Three];
        for (k, s) in series
            .into_iter()
            .take(if cfg.series3 { 3 } else { 2 })
            .enumerate()
        {
            for i in 0..=cfg.n_turns {
                let mut turn = None;
                if k > 0 || i > 0 {
                    let (axis, angle) = if i > 0 {
                        (s.turn_axis(), cfg.delta_rad)
                    } else {
                        cfg.reposition[k - 1]
                            .map_or((PlatformAxis::X, 0.7), |r| (r.axis, r.angle_rad))
                    };
                    let err = if angle != 0.0 { 2e-5 * rng.next() } else { 0.0 };
                    let c_next = axis.turn_matrix(angle + err) * c;
                    let gm = c_next * exp_so3(&(-w_n * turn_s)) * c.transpose();
                    turn = Some(synthetic_turn(&gm, turn_s, &(c * g_n)));
                    c = c_next;
                    t += turn_s;
                }
                let sw = 0.002 * DEG / 60.0 / dwell.sqrt();
                let sf = 5e-6 * G0 / dwell.sqrt();
                let w = (Matrix3::identity() + kg) * (c * w_n) + bw + rng.v3(sw);
                let f = (Matrix3::identity() + ka) * (c * g_n) + ba + rng.v3(sf);
                let mut r = PositionReading {
                    t_start_s: t,
                    t_end_s: t + dwell,
                    ..PositionReading::from_means(w, f, dwell)
                };
                if std_err {
                    // Different on every axis: the triad's axes do not share a covariance.
                    r.rate_std_err_rad_s = Vector3::new(1.0, 1.3, 0.8) * sw;
                    r.specific_force_std_err_m_s2 = Vector3::new(0.9, 1.0, 1.2) * sf;
                }
                t += dwell;
                p.feed_with_turn(PositionTag::new(s, i), &r, turn.as_ref())
                    .unwrap();
            }
        }
        p
    }

    /// The largest discrepancy between two solutions of one design, relative: estimates to
    /// the larger of their size and σ, σ, the attitudes to Σ_Φ's σ, Σ_Φ to its diagonal, the
    /// residuals, the conditioning figure; infinite where the flags or the unknowns differ.
    fn discrepancy(a: &JointSolution, b: &JointSolution) -> f64 {
        if a.estimated != b.estimated || a.observable != b.observable || a.unknowns != b.unknowns {
            return f64::INFINITY;
        }
        let rel = |x: f64, y: f64, scale: f64| {
            let s = x.abs().max(y.abs()).max(scale);
            if s == 0.0 {
                0.0
            } else {
                (x - y).abs() / s
            }
        };
        let mut worst = 0.0f64;
        for slot in 0..N_SLOTS {
            worst = worst.max(rel(a.std[slot], b.std[slot], 0.0));
            worst = worst.max(rel(a.value[slot], b.value[slot], a.std[slot]));
        }
        let sig = a.phi_last_cov.diagonal().map(|v| v.sqrt());
        for i in 0..3 {
            for j in 0..3 {
                let (x, y) = (a.phi_last_cov[(i, j)], b.phi_last_cov[(i, j)]);
                worst = worst.max(rel(x, y, sig[i] * sig[j]));
            }
        }
        let angle = |c: &Matrix3<f64>, d: &Matrix3<f64>| log_so3(&(c.transpose() * d)).norm();
        worst = worst.max(angle(&a.c_last, &b.c_last) / sig.norm());
        for k in 0..3 {
            worst = worst.max(angle(&a.c_series0[k], &b.c_series0[k]) / sig.norm());
            worst = worst.max(rel(a.residual_rms[k].0, b.residual_rms[k].0, 0.0));
            worst = worst.max(rel(a.residual_rms[k].1, b.residual_rms[k].1, 0.0));
        }
        worst.max(rel(a.condition_number, b.condition_number, 0.0))
    }

    /// The reference's solve of one design with `iterations` passes.
    fn reference(p: &Procedure, weights_only: bool, iterations: usize) -> JointSolution {
        with_problem(p, weights_only, |pb, c0, free_c| {
            solve_problem_fd(pb, c0, free_c, iterations)
        })
        .unwrap()
    }

    /// The block solver against the finite-difference reference on 60 random designs, in
    /// every estimate (to its σ), σ, the attitude and its covariance, the residuals and the
    /// conditioning figure.
    ///
    /// One Gauss–Newton pass from the same start tests the Jacobian, the weights, the solve
    /// and the covariance at one point: commanded turns to 10⁻⁵ (the differences' rounding),
    /// gyro-measured turns to 5·10⁻³ (the solver takes the error rotations' `exp` as linear
    /// over a turn, 10⁻⁵ rad, where the differences take it exactly; conditioning to 10⁵
    /// amplifies it). The design's own number of passes tests where the two arrive, to 10⁻⁵
    /// and 3·10⁻³, except, for measured turns, where one more pass would move the reference
    /// by more than a tenth of a σ: random designs that Gauss–Newton has not settled in the
    /// one to three passes they are given (5 of the 60; at most 6).
    #[test]
    fn block_solver_matches_finite_difference_reference() {
        let mut rng = Normal(0x05ee_d0fb_10c5_u64, None);
        let mut ws = JointWorkspace::new();
        let (mut measured, mut unconverged) = (0, 0);
        let designs = 60;
        for design in 0..designs {
            let p = random_procedure(&mut rng);
            let weights_only = design % 5 == 4;
            let is_measured = p.cfg.turns == TurnSource::Measured;
            measured += usize::from(is_measured);
            let it = p.cfg.joint_max_passes;
            let block = run_joint(&p, Some(&mut ws), weights_only, it).unwrap();
            let stack = run_joint(&p, None, weights_only, it).unwrap();
            // The stack's workspace runs the same arithmetic on other buffers: bit for bit.
            assert_eq!(
                (block.value, block.std),
                (stack.value, stack.std),
                "design {design}"
            );

            let one = discrepancy(
                &reference(&p, weights_only, 1),
                &run_joint(&p, None, weights_only, 1).unwrap(),
            );
            let tol_one = if is_measured { 5e-3 } else { 1e-5 };
            assert!(
                one <= tol_one,
                "design {design} ({:?}, {} unknowns): one pass, block vs reference {one:e}",
                p.cfg.turns,
                block.unknowns
            );

            let fd = reference(&p, weights_only, it);
            // Gyro-measured turns: where one more pass would move the reference by more than a
            // tenth of a σ, the two paths have not arrived and need not meet.
            if is_measured && discrepancy(&fd, &reference(&p, weights_only, it + 1)) > 0.1 {
                unconverged += 1;
                continue;
            }
            let tol = if is_measured { 3e-3 } else { 1e-5 };
            let e = discrepancy(&fd, &block);
            assert!(
                e <= tol,
                "design {design} ({:?}, {} unknowns): block vs reference {e:e}",
                p.cfg.turns,
                block.unknowns
            );
        }
        // Both kinds of turns were drawn; nearly every design was compared where it arrives.
        assert!(measured > 10 && measured < 50, "{measured}");
        assert!(
            unconverged <= 6,
            "{unconverged} of {designs} designs not converged"
        );
    }

    /// The contraction rule's algebra: a step that shows a slow rate does not stop the solve
    /// however small it is (one random design converged at 0.4 a pass: 0.09 σ after 0.225 σ
    /// leaves 0.06 σ), a fast rate stops it once `s² / (s_prev − s)` is below the remainder, a
    /// step of a quarter σ or more never does, nor a NaN step.
    #[test]
    fn the_contraction_rule_asks_for_a_seen_rate() {
        let mut l = [Link::First; 3];
        let layout = layout::layout_for(&ProcedureConfig::default(), &mut l).unwrap();
        let part = Partition::new(&layout, true);
        let k = layout.k;
        let sdiag = [4.0f64; MAX_UNKNOWNS]; // σ = 2 scaled units
        let step = |share: f64| {
            let mut v = vec![0.0; k];
            v[k - 1] = 2.0 * share;
            v
        };
        let stops = |s: f64, s_prev: f64| contracted(&part, &step(s), &step(s_prev), &sdiag);
        assert!(!stops(0.09, 0.225));
        assert!(!stops(1e-4, 2.5e-4));
        assert!(stops(1e-4, 0.1));
        // At the remainder's edge: s² / (s_prev − s) just below and just above it.
        let r = CONTRACTION_REMAINDER_SIGMA;
        assert!(stops(1e-3, 1e-3 + 1.01 * 1e-6 / r) && !stops(1e-3, 1e-3 + 0.99 * 1e-6 / r));
        assert!(!stops(0.26, 100.0));
        assert!(!stops(f64::NAN, 1.0) && !stops(1e-9, f64::NAN));
    }

    /// Gyro-measured turns on a navigation-grade design: the contraction rule ends the solve
    /// after the third pass (where the 10⁻⁵ rule alone took a fourth), and the reference with
    /// the same rule arrives at the same point (to the tolerance of measured turns).
    #[test]
    fn the_contraction_rule_stops_measured_turns_after_three_passes() {
        let mut rng = Normal(0x0c0a_7ac7, None);
        let cfg = ProcedureConfig {
            priors: Priors {
                gyro_bias_rad_s: Some(0.01 * DEG_PER_HOUR),
                gyro_scale: Some(5e-6),
                gyro_misalignment_rad: Some(1e-5),
                gyro_g_sensitivity_rad_s_per_m_s2: Some(0.0),
                accel_bias_m_s2: Some(25e-6 * G0),
                accel_scale: Some(2e-5),
                accel_misalignment_rad: Some(1e-5),
                table: Some(TablePrior::new(2e-5, 5e-5, 1e-5)),
            },
            noise: SensorNoise {
                gyro: TriadNoise::white(0.002 * DEG / 60.0),
                accel: TriadNoise::white(5e-6 * G0),
            },
            turns: TurnSource::Measured,
            turn_check_rtol: None,
            ..Default::default()
        };
        assert_eq!(cfg.joint_max_passes, 20);
        for trial in 0..4 {
            let p = feed(Procedure::new(cfg).unwrap(), &mut rng, false);
            let sol = run_joint(&p, None, false, cfg.joint_max_passes).unwrap();
            assert_eq!((sol.passes, sol.sigma_stop), (3, true), "trial {trial}");
            let e = discrepancy(&reference(&p, false, cfg.joint_max_passes), &sol);
            assert!(e <= 3e-3, "trial {trial}: block vs reference {e:e}");
        }
    }

    /// The cost the damped solve compares (`damped::cost_at`) is the squared norm of the
    /// reference's whitened residual vector — readings, measured turns' ties, priors — written
    /// from the model's definition alone, at the start and at Gauss–Newton's solution of
    /// random designs (to 10⁻⁹ of it: rounding).
    #[test]
    fn the_damped_cost_is_the_reference_residuals_squared_norm() {
        let mut rng = Normal(0x00c0_570f_da3b, None);
        let mut ws = JointWorkspace::new();
        for design in 0..40 {
            let p = random_procedure(&mut rng);
            let sol = run_joint(&p, None, false, p.cfg.joint_max_passes).unwrap();
            with_problem(&p, false, |pb, c0, free_c| {
                let part = Partition::new(pb.layout, !pb.has_measured_turns());
                for nom in [Nominal::start(c0, free_c), sol.nom.unwrap()] {
                    let mine = damped::cost_at(pb, &part, &nom, &mut ws.scratch())?;
                    let r = Weights::at(pb, &nom)?.residuals(pb, &nom, &vec![0.0; pb.layout.k]);
                    let want = r.norm_squared();
                    assert!(
                        (mine - want).abs() <= 1e-9 * want,
                        "design {design} ({:?}): cost {mine:e} vs reference {want:e}",
                        p.cfg.turns
                    );
                }
                Ok(())
            })
            .unwrap();
        }
    }

    /// The two methods on random designs Gauss–Newton settles by its own rules in 20 passes
    /// (commanded and measured turns): the damped solve run alone from the same start arrives
    /// where Gauss–Newton does, in every estimate (to its σ), σ, the attitude and its
    /// covariance, the residuals. With commanded turns each stops after an undamped step below
    /// a quarter σ, from different points, and what such a step leaves is quadratic in it:
    /// the two meet to 1.8·10⁻³ here (3·10⁻³ allowed), not to 10⁻⁶; with measured turns both
    /// end at Gauss–Newton's point by the contraction rule (a remainder of 10⁻⁶ σ): to
    /// 1.8·10⁻⁶ (5·10⁻⁶ allowed).
    #[test]
    fn the_damped_solve_arrives_where_gauss_newton_does() {
        let mut rng = Normal(0xda3b_ed50, None);
        let mut worst = [0.0f64; 2];
        let mut compared = [0usize; 2];
        for _ in 0..60 {
            let mut p = random_procedure(&mut rng);
            p.cfg.joint_max_passes = 20;
            let gn = run_joint(&p, None, false, 20).unwrap();
            if !(gn.sigma_stop || gn.passes < 20) {
                continue;
            }
            let damped = run_method(&p, None, false, 20, Method::Damped).unwrap();
            assert!(damped.damped_steps > 0);
            let m = usize::from(p.cfg.turns == TurnSource::Measured);
            worst[m] = worst[m].max(discrepancy(&gn, &damped));
            compared[m] += 1;
        }
        assert!(compared[0] >= 15 && compared[1] >= 15, "{compared:?}");
        assert!(worst[0] <= 3e-3 && worst[1] <= 5e-6, "{worst:?}");
    }

    /// A design Gauss–Newton leaves unsettled in two passes (gyro-measured turns, a last step
    /// of 5 σ): the estimating path's damped solve converges it within its steps, to a cost no
    /// higher than Gauss–Newton's last iterate's, and to the point Gauss–Newton reaches with
    /// 20 passes (within the measured turns' tolerance above).
    #[test]
    fn the_damped_solve_settles_a_design_gauss_newton_leaves() {
        let mut rng = Normal(0x0fe3_0a55, None);
        let mut p = random_procedure(&mut rng);
        for _ in 0..30 {
            p = random_procedure(&mut rng);
        }
        p.cfg.joint_max_passes = 2;
        let gn = run_joint(&p, None, false, 2).unwrap();
        assert_eq!(p.cfg.turns, TurnSource::Measured);
        assert!(
            matches!(converged(&gn), Err(ProcedureError::NotConverged { passes: 2, step_sigma }) if step_sigma > 4.0),
            "{}",
            gn.out_of_passes_step_sigma
        );
        let est = run_method(&p, None, false, 2, Method::Estimate).unwrap();
        assert!(
            est.sigma_stop && (1..=8).contains(&est.damped_steps),
            "{}",
            est.damped_steps
        );
        let mut ws = JointWorkspace::new();
        let (c_gn, c_est) = with_problem(&p, false, |pb, _, _| {
            let part = Partition::new(pb.layout, !pb.has_measured_turns());
            let mut cost =
                |s: &JointSolution| damped::cost_at(pb, &part, &s.nom.unwrap(), &mut ws.scratch());
            Ok((cost(&gn)?, cost(&est)?))
        })
        .unwrap();
        assert!(c_est <= c_gn, "{c_est} vs {c_gn}");
        let settled = run_joint(&p, None, false, 20).unwrap();
        assert!(settled.sigma_stop);
        let e = discrepancy(&settled, &est);
        assert!(e <= 5e-6, "{e:e}");
    }
}
