//! The solve: Gauss–Newton passes on the normal equations in blocks ([`blocks`]), whitened by
//! the readings' noise factors, the covariance of the estimates, and the calibration they give.

use super::*;

/// The solution of the joint problem.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointSolution {
    /// Attitude at the last position (ONHE → sensor).
    pub c_last: Matrix3<f64>,
    /// Covariance of Φ at the last position \[rad²\].
    pub phi_last_cov: Matrix3<f64>,
    /// Estimates of the 36 slots (SI; 0 for known-zero slots) and their σ (0 when known).
    pub value: [f64; N_SLOTS],
    pub std: [f64; N_SLOTS],
    pub observable: [bool; N_SLOTS],
    pub estimated: [bool; N_SLOTS],
    /// Whether the slot has a datasheet (not flat) prior.
    pub proper_prior: [bool; N_SLOTS],
    /// Attitude at position 0 of each series.
    pub c_series0: [Matrix3<f64>; 3],
    /// Residual RMS per series (gyro rad/s, accel m/s²).
    pub residual_rms: [(f64, f64); 3],
    pub unknowns: usize,
    pub condition_number: f64,
    /// Gauss–Newton passes run, and whether a σ rule ended them ([`STOP_STEP_SIGMA`] with
    /// commanded turns, [`contracted`] with measured ones; not the pass limit or the 10⁻⁵
    /// rule).
    pub passes: usize,
    pub sigma_stop: bool,
    /// When the pass limit ended the solve (from the second pass on, not a stopping rule):
    /// the last step's largest share of an unknown's σ; 0 otherwise. The estimating paths
    /// refuse a solution at or above [`NOT_CONVERGED_STEP_SIGMA`] ([`converged`]).
    pub out_of_passes_step_sigma: f64,
    /// The damped solve's steps tried (accepted or not) when it gave this solution
    /// ([`super::damped`]); 0 for Gauss–Newton's.
    pub damped_steps: usize,
    /// The linearisation point it was computed at (the tests' cost of it; None from the
    /// reference).
    #[cfg(test)]
    pub nom: Option<Nominal>,
}

/// Runs the joint solve (at most `iterations` Gauss–Newton passes: from the second on it stops
/// after a step below [`STOP_STEP_SIGMA`] of every σ — with gyro-measured turns, from the
/// third on, after one that [`contracted`] — or below 10⁻⁵ of every unit) and the
/// covariance from the factors of its last pass, on the normal equations in blocks
/// ([`blocks`]).
pub(super) fn solve_problem(
    pb: &Problem<'_, '_>,
    part: &Partition,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
    sc: &mut Scratch<'_>,
) -> Result<JointSolution, ProcedureError> {
    let l = pb.layout;
    let k = l.k;
    let np = pb.np;
    let g = part.g;
    if np > MAX_FIXED_POSITIONS || !sc.fits(np, part) || sc.r.len() < 6 * np * np {
        return Err(ProcedureError::TooManyUnknowns {
            needed: np.max(k),
            max: MAX_UNKNOWNS,
        });
    }
    let mut nom = Nominal::start(c0, free_c);
    let (diagonal, shared) = noise_factors(pb, sc.r, sc.key.as_deref_mut())?;
    // The inverse of the commanded turns' prior block (once; a workspace keeps it, and the
    // storage of its own is zeroed only where there is none).
    let mut turn_own;
    let (turn_inv, nt): (&[f64], usize) = match sc.turn.as_deref_mut() {
        Some(tc) => {
            let nt = tc.get(pb.cfg, l)?;
            (&tc.inv, nt)
        }
        None => {
            turn_own = [0.0f64; MAX_TURN_COLS * MAX_TURN_COLS];
            let nt = turn_block_inverse(pb.cfg, l, &mut turn_own)?;
            (&turn_own, nt)
        }
    };
    // Each triad's rows: P rows (one per position) of V_t values — every global unknown for
    // the three axes (index 3·column + axis), the three residuals, each axis's locals — and
    // after both triads, room for one triad's values by columns (V_t columns of P values).
    let (rows, _) = triad_layout(np, part);
    let mut rhs = [0.0f64; MAX_UNKNOWNS];
    let mut dx = [0.0f64; MAX_UNKNOWNS];
    let mut nll = [0.0f64; LOCAL_STORE];
    // The chain's Jacobian, one storage for every walk.
    let mut chain = [[0.0f64; MAX_UNKNOWNS]; 3];
    let mut sdiag = [0.0f64; MAX_UNKNOWNS];
    let passes = iterations.max(1);
    // Commanded turns: the quarter-σ rule; gyro-measured turns: the contraction rule, which
    // needs the previous pass's step.
    let sigma_rule = !pb.has_measured_turns();
    let mut prev_dx = [0.0f64; MAX_UNKNOWNS];
    for pass in 0..passes {
        // The sums of the pass start from zero: the global block's lower triangle (the upper
        // is never read) and the gradient; the local blocks and their couplings are written
        // whole by each pass (`lane::accumulate_triad`).
        let ngg = &mut sc.n[..g * g];
        lane::zero_lower(ngg, g);
        rhs[..k].iter_mut().for_each(|x| *x = 0.0);
        // One walk: the rows and residuals of every position, and the measured turns' ties
        // to the commanded ones straight into the global block.
        {
            let h = &mut *sc.h;
            let mut fu = Fusion {
                ngg: &mut *ngg,
                rhs: &mut rhs[..g],
                assemble: true,
                cost: 0.0,
            };
            walk_rows(pb, part, &nom, &rows, &mut fu, &mut chain, h);
        }
        let sh = lane::Shared {
            r: sc.r,
            diagonal,
            shared,
            turn_inv,
            nt,
        };
        let mut fail = [lane::OK];
        let cond = scalar_step(
            pb, part, &sh, sc.h, sc.n, &mut nll, &mut rhs, &nom, &mut fail,
        );
        if fail[0] != lane::OK {
            return Err(not_positive(fail[0]));
        }
        for c in 0..k {
            dx[c] = rhs[part.sidx[c]];
        }
        apply_step(pb, &mut nom, &dx[..k]);
        let last = pass + 1 == passes;
        let tiny = tiny_step(pass, &dx[..k]);
        // The contraction rule needs two steps of the solve's own: from the third pass on.
        let may_stop = (sigma_rule || pass >= 2) && within_prior(pass, l, &dx[..k]);
        if last || tiny || may_stop {
            // The diagonal of N⁻¹ and L_g⁻¹ from this pass's factors, into the rows' storage
            // (the next pass writes its rows whole): the covariance if the solve stops here.
            let (ngg, nlg) = sc.n[..g * k].split_at(g * g);
            let linv = &mut *sc.h;
            blocks::inverse_diagonal::<f64>(part, ngg, nlg, &nll, linv, &mut sdiag);
            let sigma_stop = !(last || tiny);
            let rule = if sigma_rule {
                within_sigma(part, &dx[..k], &sdiag)
            } else {
                contracted(part, &dx[..k], &prev_dx[..k], &sdiag)
            };
            if !sigma_stop || rule {
                let mut sol = solution_from(pb, part, &nom, &sdiag, linv, cond);
                sol.passes = pass + 1;
                sol.sigma_stop = sigma_stop;
                if last && !tiny {
                    sol.out_of_passes_step_sigma = step_sigma(pass, part, &dx[..k], &sdiag);
                }
                return Ok(sol);
            }
        }
        prev_dx[..k].copy_from_slice(&dx[..k]);
    }
    unreachable_pass()
}

/// One walk of the chain at `nom` (Gauss–Newton's passes and the damped solve's
/// linearisations): every position's rows and residuals into `h` in the triads' layout `rows`
/// ([`triad_layout`]), the measured turns' ties to the commanded ones into `fu`.
#[inline(always)]
pub(super) fn walk_rows(
    pb: &Problem<'_, '_>,
    part: &Partition,
    nom: &Nominal,
    rows: &[usize; 3],
    fu: &mut Fusion<'_>,
    chain: &mut [[f64; MAX_UNKNOWNS]; 3],
    h: &mut [f64],
) {
    let (np, g) = (pb.np, part.g);
    let sens = sensor_lanes(nom);
    let (w_n, g_n): ([f64; 3], [f64; 3]) = (pb.w_n.into(), pb.g_n.into());
    pb.walk(nom, part, true, Some(fu), chain, |j, c, a| {
        let rd = pb.position(j).reading;
        lane::rows_at::<f64>(
            part,
            np,
            rows,
            &sens,
            &w_n,
            &g_n,
            &m3(c),
            [&a[0][..g], &a[1][..g], &a[2][..g]],
            &rd.rate_rad_s.into(),
            &rd.specific_force_m_s2.into(),
            j,
            h,
        );
    });
}

/// Below this fraction of every unknown's σ (at the pass's linearisation point) a pass's step
/// ends the solve (from the second pass on), when no gyro-measured turn is in the chain. The
/// next pass would move the estimate by far less (issue 28, 2000 seeded trials of the paper's
/// scenario: pass 3 after such a pass 2 moves it by ≤ 4.1·10⁻⁵ σ on the navigation grade,
/// where 1980 of the 2000 stop there, and by ≤ 4.2·10⁻³ σ on the tactical grade, 79 of 2000,
/// whose third pass itself still leaves up to 0.05 σ to later ones; on the reference test's
/// random designs with commanded turns the pass after such a step is ≤ 2.3·10⁻³ of it). With
/// measured turns Gauss–Newton can converge linearly (0.4 a pass on one of those random
/// designs: a step of 0.09 σ left 0.05 σ), so they take the rate into account
/// ([`contracted`]).
pub(super) const STOP_STEP_SIGMA: f64 = 0.25;

/// With gyro-measured turns, below this estimate of the distance still to go, in σ of every
/// unknown, a pass's step ends the solve (from the third pass on; [`contracted`]). Measured
/// turns take the error rotations' `exp` as linear over a turn, so Gauss–Newton can converge
/// linearly there and a small step alone does not say that the rest is small: the rate seen
/// between the last two steps does.
pub(super) const CONTRACTION_REMAINDER_SIGMA: f64 = 1e-6;

/// Whether the step `dx` of a pass (the third or later), after the step `prev` of the pass
/// before it, leaves less than [`CONTRACTION_REMAINDER_SIGMA`] to go: with `s` and `s_prev`
/// the largest shares of an unknown's σ at this pass (`sdiag`, scaled, solver order) in the
/// two steps and `r = s / s_prev` the contraction they show, a contraction by `r` a pass
/// moves the estimate by at most `s r / (1 − r)` more. It asks for `r ≤ 1/2` (a rate that is
/// seen, not one step that happens to be small: one random design of the reference test
/// converged at 0.4 a pass, a step of 0.09 σ leaving 0.05 σ) and for `s` below
/// [`STOP_STEP_SIGMA`], as the commanded turns' rule.
pub(super) fn contracted(
    part: &Partition,
    dx: &[f64],
    prev: &[f64],
    sdiag: &[f64; MAX_UNKNOWNS],
) -> bool {
    let s = step_sigma(1, part, dx, sdiag);
    let s_prev = step_sigma(1, part, prev, sdiag);
    // s r / (1 − r) = s² / (s_prev − s); a NaN share is infinite and refuses.
    s < STOP_STEP_SIGMA
        && s_prev.is_finite()
        && 2.0 * s <= s_prev
        && s * s < CONTRACTION_REMAINDER_SIGMA * (s_prev - s)
}

/// The old stopping rule, kept: after a step below 10⁻⁵ of every unknown's unit (from the
/// second pass on) another would move it by ~10⁻¹⁰ (rounding on noise-free data), whatever σ is.
#[inline(always)]
pub(super) fn tiny_step(pass: usize, dx: &[f64]) -> bool {
    pass >= 1 && dx.iter().all(|d| d.abs() < 1e-5)
}

/// Whether a step (from the second pass on) can be below [`STOP_STEP_SIGMA`] of every σ: σ
/// never exceeds the prior's σ (1 in scaled units, 10³ for a flat prior: `N ≥ P₀⁻¹`), so a
/// larger step needs no covariance to be refused.
#[inline(always)]
pub(super) fn within_prior(pass: usize, l: &Layout, dx: &[f64]) -> bool {
    let flat_sd = 1.0 / math::sqrt(FLAT_INFO);
    pass >= 1
        && dx.iter().enumerate().all(|(c, d)| {
            let sd = if l.flat[c] { flat_sd } else { 1.0 };
            d.abs() < STOP_STEP_SIGMA * sd
        })
}

/// Whether every unknown's step is below [`STOP_STEP_SIGMA`] of its σ (`sdiag`: the diagonal
/// of N⁻¹ at the pass, scaled, solver order).
#[inline(always)]
pub(super) fn within_sigma(part: &Partition, dx: &[f64], sdiag: &[f64; MAX_UNKNOWNS]) -> bool {
    dx.iter()
        .enumerate()
        .all(|(c, d)| d * d < STOP_STEP_SIGMA * STOP_STEP_SIGMA * sdiag[part.sidx[c]])
}

/// Below this share of every unknown's σ the last step of a solve that ran out of passes
/// leaves a usable estimate; at or above it the solve has not converged and is refused
/// ([`ProcedureError::NotConverged`]). Not 1: on the consumer grade's paper schedule (heading
/// σ ≈ 30°, far from linear) a few trials in 400 swing by 1.4–1.8 σ from pass to pass for as
/// many passes as they are given (20 or 50), while over the trials RMS/σ stays 0.97–1.08 in
/// pitch and roll; a diverging solve steps by millions of σ (the same grade with gyro-measured
/// turns), three passes on the MEMS grades by hundreds. Such a solve is re-solved by the
/// damped method ([`super::damped`]) before it is refused.
pub(super) const NOT_CONVERGED_STEP_SIGMA: f64 = 3.0;

/// The largest share of an unknown's σ in the step `dx` of pass `pass` (0 for the first pass:
/// one pass is a linearised estimate by choice, as the classic models' bound takes it; `sdiag`:
/// the diagonal of N⁻¹ at the pass, scaled, solver order). A NaN share counts as infinite.
#[inline(always)]
pub(super) fn step_sigma(
    pass: usize,
    part: &Partition,
    dx: &[f64],
    sdiag: &[f64; MAX_UNKNOWNS],
) -> f64 {
    if pass == 0 {
        return 0.0;
    }
    let mut worst = 0.0f64;
    for (c, d) in dx.iter().enumerate() {
        let r = if *d == 0.0 {
            0.0
        } else {
            d.abs() / math::sqrt(sdiag[part.sidx[c]])
        };
        if r.is_nan() {
            worst = f64::INFINITY;
        } else if r > worst {
            worst = r;
        }
    }
    worst
}

/// `Err(NotConverged)` for a solution the pass limit ended with a last step of at least
/// [`NOT_CONVERGED_STEP_SIGMA`] of some unknown's σ: not a solution, and its σ would claim too
/// much. The estimating paths check it (one trial: [`Method::Estimate`], which then runs the
/// damped solve; the lanes, which leave such a trial to the one-trial path); the classic
/// models' bound and the tests of the algebra take the solution as it is.
pub(super) fn converged(sol: &JointSolution) -> Result<(), ProcedureError> {
    if sol.out_of_passes_step_sigma < NOT_CONVERGED_STEP_SIGMA {
        Ok(())
    } else {
        Err(ProcedureError::NotConverged {
            passes: sol.passes,
            step_sigma: sol.out_of_passes_step_sigma,
        })
    }
}

/// The pass loop always returns at its last pass (at least one pass runs).
#[cold]
fn unreachable_pass() -> Result<JointSolution, ProcedureError> {
    Err(ProcedureError::InvalidConfig {
        what: "joint_max_passes",
        value: 0.0,
    })
}

/// The error of a normal matrix that is not positive definite at layout column `column`.
pub(super) fn not_positive(column: usize) -> ProcedureError {
    ProcedureError::LeastSquares {
        series: None,
        source: LsqError::NotPositiveDefinite {
            what: JOINT_MATRIX,
            column,
        },
    }
}

/// A 3 × 3 matrix as rows.
pub(super) fn m3(c: &Matrix3<f64>) -> lane::M3<f64> {
    [0, 1, 2].map(|r| [0, 1, 2].map(|k| c[(r, k)]))
}

/// The sensor parameters of the linearisation point for [`lane::rows_at`].
pub(super) fn sensor_lanes(nom: &Nominal) -> lane::SensorLanes<f64> {
    lane::SensorLanes {
        bg: nom.bg.into(),
        ba: nom.ba.into(),
        ka: m3(&nom.ka),
        kg: m3(&nom.kg),
        gs: m3(&nom.gs),
        gs_zero: nom.gs == Matrix3::zeros(),
    }
}

/// [`lane::normal_step`] on one problem (out of line, as the pieces it replaced).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
fn scalar_step(
    pb: &Problem<'_, '_>,
    part: &Partition,
    sh: &lane::Shared<'_>,
    h: &mut [f64],
    n: &mut [f64],
    nll: &mut [f64; LOCAL_STORE],
    rhs: &mut [f64; MAX_UNKNOWNS],
    nom: &Nominal,
    fail: &mut [usize; 1],
) -> f64 {
    let (np, g) = (pb.np, part.g);
    lane::with_paper_sizes!(
        np,
        g,
        lane::normal_step::<f64>(
            part,
            pb.layout,
            np,
            g,
            sh,
            h,
            n,
            nll,
            rhs,
            |c| nom.total[c],
            fail,
        )
    )
}

/// The noise factors L_a of the six axes (independent of the linearisation) into `r`, and
/// whether each is diagonal (no slow terms, no shared samples: whitening is a scaling) and
/// each triad's shared by its three axes. The three axes of a triad share one covariance when
/// the white noise comes from the model (not from each axis's standard error): it is factored
/// once. With `key` (a workspace's), factors computed for the same noise model and averaging
/// intervals are taken as they are: they are the same for every trial of a schedule.
pub(super) fn noise_factors(
    pb: &Problem<'_, '_>,
    r: &mut [f64],
    key: Option<&mut NoiseKey>,
) -> Result<([bool; 6], [bool; 2]), ProcedureError> {
    let new_key = NoiseKey::of(pb);
    if let (Some(k), Some(nk)) = (&key, &new_key) {
        if k.same(nk) {
            return Ok((k.diagonal, k.shared));
        }
    }
    let lsq = |source| ProcedureError::LeastSquares {
        series: None,
        source,
    };
    let np = pb.np;
    let mut diagonal = [true; 6];
    let mut shared = [false; 2];
    let mut slow = [0.0f64; MAX_FIXED_POSITIONS * MAX_FIXED_POSITIONS];
    let pp = np * np;
    // Invalid until these factors are complete (an error leaves them half written).
    let mut key = key;
    if let Some(k) = key.as_deref_mut() {
        k.invalidate();
    }
    for axis in 0..6 {
        let tn = if axis < 3 {
            &pb.cfg.noise.gyro
        } else {
            &pb.cfg.noise.accel
        };
        if axis % 3 != 0 && (tn.white_density > 0.0 || pb.model_weights_only) {
            let first = axis - axis % 3;
            r.copy_within(first * pp..(first + 1) * pp, axis * pp);
            diagonal[axis] = diagonal[first];
            shared[axis / 3] = true;
            continue;
        }
        let r = &mut r[axis * pp..(axis + 1) * pp];
        pb.axis_covariance(axis, r, &mut slow, axis % 3 == 0);
        let diag = (0..np).all(|j| (0..j).all(|m| r[j * np + m] == 0.0));
        diagonal[axis] = diag;
        if diag {
            for j in 0..np {
                let d = r[j * np + j];
                if !(d > 0.0 && d.is_finite()) {
                    return Err(lsq(LsqError::NotPositiveDefinite {
                        what: "joint noise covariance",
                        column: j,
                    }));
                }
                r[j * np + j] = math::sqrt(d);
            }
        } else {
            cholesky(r, np, JOINT_MATRIX).map_err(lsq)?;
        }
    }
    if let (Some(k), Some(nk)) = (key, new_key) {
        *k = nk.with_factors(diagonal, shared);
    }
    Ok((diagonal, shared))
}

/// The covariance and the estimates at the solution `nom` from the diagonal of N⁻¹ (`sdiag`,
/// scaled, solver order) and L_g⁻¹ (`linv`, g × g lower) of its last pass's factors.
pub(super) fn solution_from(
    pb: &Problem<'_, '_>,
    part: &Partition,
    nom: &Nominal,
    sdiag: &[f64; MAX_UNKNOWNS],
    linv: &[f64],
    cond: f64,
) -> JointSolution {
    let l = pb.layout;
    let k = l.k;
    let np = pb.np;
    let g = part.g;
    let mut chain = [[0.0f64; MAX_UNKNOWNS]; 3];
    let mut value = [0.0; N_SLOTS];
    let mut std = [0.0; N_SLOTS];
    let mut observable = [false; N_SLOTS];
    let mut estimated = [false; N_SLOTS];
    let mut proper_prior = [false; N_SLOTS];
    // A_last (scaled, global) and the chain's last attitude at the solution.
    let mut a_last = [[0.0f64; MAX_UNKNOWNS]; 3];
    let mut c_last = nom.c0;
    let mut c_series0 = [Matrix3::identity(); 3];
    let mut sums = [(0.0f64, 0.0f64, 0usize); 3];
    pb.walk(nom, part, true, None, &mut chain, |j, c, a| {
        let pj = pb.position(j);
        if pj.tag.index == 0 {
            c_series0[pj.tag.series.index()] = *c;
        }
        let (wp, fp) = pb.predicted(nom, c);
        let e = &mut sums[pj.tag.series.index()];
        e.0 += (pj.reading.rate_rad_s - wp).norm_squared();
        e.1 += (pj.reading.specific_force_m_s2 - fp).norm_squared();
        e.2 += 3;
        if j + 1 == np {
            for (dst, src) in a_last.iter_mut().zip(a) {
                dst[..g].copy_from_slice(&src[..g]);
            }
            c_last = *c;
        }
    });
    // Σ_Φ = A N⁻¹ Aᵀ with A over the global unknowns only: (L_g⁻¹Aᵀ)ᵀ(L_g⁻¹Aᵀ).
    let mut la = [[0.0f64; MAX_UNKNOWNS]; 3];
    for i in 0..3 {
        for r in 0..g {
            la[i][r] = dot(&linv[r * g..r * g + r + 1], &a_last[i][..=r]);
        }
    }
    let mut phi_cov = Matrix3::zeros();
    for i in 0..3 {
        for m in 0..3 {
            phi_cov[(i, m)] = dot(&la[i][..g], &la[m][..g]);
        }
    }
    for slot in 0..N_SLOTS {
        if let Some(c) = l.slot_col[slot] {
            let pd = sdiag[part.sidx[c]];
            estimated[slot] = true;
            value[slot] = slot_value(nom, slot);
            std[slot] = math::sqrt(pd.max(0.0)) * l.unit[c];
            // The data carry more information about it than its prior (or, flat, than its
            // expected size): posterior variance below half the reference variance.
            let reference = if l.flat[c] { 1.0 } else { 1.0 / l.info[c] };
            observable[slot] = pd < 0.5 * reference;
            proper_prior[slot] = !l.flat[c];
        }
    }
    let mut residual_rms = [(0.0, 0.0); 3];
    for (r, s) in residual_rms.iter_mut().zip(sums) {
        if s.2 > 0 {
            *r = (math::sqrt(s.0 / s.2 as f64), math::sqrt(s.1 / s.2 as f64));
        }
    }
    JointSolution {
        c_last,
        phi_last_cov: phi_cov,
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
        #[cfg(test)]
        nom: Some(*nom),
    }
}

/// The axis whose locals include local index `li`.
pub(super) fn local_axis(part: &Partition, li: usize) -> usize {
    (0..6).find(|&a| li < part.off[a + 1]).unwrap_or(5)
}

/// A cheap conditioning figure of the normal matrix: max/min of its diagonal (scaled units).
#[cfg(test)]
pub(super) fn frobenius_diag_ratio(n: &[f64], k: usize) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for c in 0..k {
        let d = n[c * k + c];
        lo = lo.min(d);
        hi = hi.max(d);
    }
    math::sqrt(hi / lo)
}

/// The most commanded-turn unknowns of the fixed-size path (the paper's schedule with
/// series 3 has 14 links).
pub(super) const MAX_TURN_COLS: usize = 16;

/// The inverse of the scaled prior covariance of the commanded turns (unit diagonal) into
/// `out` (t×t, row-major); returns t.
pub(super) fn turn_block_inverse(
    cfg: &ProcedureConfig,
    l: &Layout,
    out: &mut [f64; MAX_TURN_COLS * MAX_TURN_COLS],
) -> Result<usize, ProcedureError> {
    let t = l.n_turn_cols;
    if t == 0 {
        return Ok(0);
    }
    if t > MAX_TURN_COLS {
        return Err(ProcedureError::TooManyUnknowns {
            needed: t,
            max: MAX_TURN_COLS,
        });
    }
    let tp = &cfg.priors.table.unwrap_or(TablePrior::EXACT);
    let mut s = [0.0f64; MAX_TURN_COLS * MAX_TURN_COLS];
    for m in 0..t {
        for n in 0..t {
            let um = l.unit[l.turn_cols[m].0];
            let un = l.unit[l.turn_cols[n].0];
            s[m * t + n] = turn_prior_cov(tp, l, m, n) / (um * un);
        }
    }
    cholesky(&mut s, t, JOINT_MATRIX).map_err(|source| ProcedureError::LeastSquares {
        series: None,
        source,
    })?;
    for c in 0..t {
        let mut e = [0.0f64; MAX_TURN_COLS];
        e[c] = 1.0;
        cholesky_solve(&s, t, &mut e[..t]);
        for r in 0..t {
            out[r * t + c] = e[r];
        }
    }
    Ok(t)
}

/// The joint problem of a procedure's readings solved with `iterations` Gauss–Newton passes
/// (the solution as they leave it: [`converged`] is not checked); with `model_weights_only`
/// the noise model alone weights the readings (the bound of the design).
///
/// `ws`: the caller's workspace, or None for one on the stack (compact when the problem fits).
pub(super) fn run_joint(
    p: &Procedure,
    ws: Option<&mut JointWorkspace>,
    model_weights_only: bool,
    iterations: usize,
) -> Result<JointSolution, ProcedureError> {
    run_method(p, ws, model_weights_only, iterations, Method::GaussNewton)
}

/// Which solve [`run_method`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Method {
    /// Gauss–Newton alone ([`solve_problem`]), its solution as the passes leave it.
    GaussNewton,
    /// What the estimating paths run: Gauss–Newton, and when it runs out of passes without
    /// converging ([`converged`]), the damped solve from the same start
    /// ([`super::damped::solve_damped`], within the same number of steps); a solution only
    /// when one of them converged, else Gauss–Newton's [`ProcedureError::NotConverged`].
    Estimate,
    /// The damped solve alone (the tests' cross-check of the two methods); `NotConverged` with
    /// its own steps when it does not converge.
    #[cfg(test)]
    Damped,
}

/// The joint problem of a procedure's readings solved by `method` within `iterations` passes
/// (see [`run_joint`] for the other arguments).
pub(super) fn run_method(
    p: &Procedure,
    ws: Option<&mut JointWorkspace>,
    model_weights_only: bool,
    iterations: usize,
    method: Method,
) -> Result<JointSolution, ProcedureError> {
    with_problem(p, model_weights_only, |pb, c0, free_c| {
        let part = Partition::new(pb.layout, !pb.has_measured_turns());
        let run = |sc: &mut Scratch<'_>| method_in(pb, &part, c0, free_c, iterations, method, sc);
        match ws {
            Some(ws) => run(&mut ws.scratch()),
            None if fits(SmallBuffers::SIZES, pb.np, &part) => {
                let mut b = SmallBuffers::new();
                run(&mut b.scratch())
            }
            None if fits(MediumBuffers::SIZES, pb.np, &part) => {
                let mut b = MediumBuffers::new();
                run(&mut b.scratch())
            }
            None => solve_in_full(pb, &part, c0, free_c, iterations, method),
        }
    })
}

/// [`run_method`]'s solve in the scratch `sc` (inlined: the solution is not moved once more
/// on the common path).
#[inline(always)]
fn method_in(
    pb: &Problem<'_, '_>,
    part: &Partition,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
    method: Method,
    sc: &mut Scratch<'_>,
) -> Result<JointSolution, ProcedureError> {
    match method {
        Method::GaussNewton => solve_problem(pb, part, c0, free_c, iterations, sc),
        Method::Estimate => {
            // Returned as it is when it converged (not moved out and back: the common path).
            let first = solve_problem(pb, part, c0, free_c, iterations, sc);
            if let Some(Err(e)) = first.as_ref().ok().map(converged) {
                // A damped solve that fails in any way leaves Gauss–Newton's refusal, which
                // says why the estimate is not one.
                return match super::damped::solve_damped(pb, part, c0, free_c, iterations, sc) {
                    Ok(Some(damped)) => Ok(damped),
                    _ => Err(e),
                };
            }
            first
        }
        #[cfg(test)]
        Method::Damped => super::damped::solve_damped(pb, part, c0, free_c, iterations, sc)?.ok_or(
            ProcedureError::NotConverged {
                passes: iterations,
                step_sigma: f64::INFINITY,
            },
        ),
    }
}

/// The problem of a procedure's readings and its starting point (the two-vector attitude at
/// the first position and at every free link), handed to `f`.
pub(super) fn with_problem<R>(
    p: &Procedure,
    model_weights_only: bool,
    f: impl FnOnce(
        &Problem<'_, '_>,
        Matrix3<f64>,
        &[Matrix3<f64>; MAX_ALL_POSITIONS],
    ) -> Result<R, ProcedureError>,
) -> Result<R, ProcedureError> {
    let mut positions = [None; MAX_ALL_POSITIONS];
    let (np, layout) = build(p, &mut positions)?;
    if np > MAX_FIXED_POSITIONS {
        return Err(ProcedureError::TooManyUnknowns {
            needed: np,
            max: MAX_FIXED_POSITIONS,
        });
    }
    // Initial attitudes: the two-vector estimate at the first position; free links start
    // from their own two-vector estimate.
    let Some((tag0, r0)) = positions[0].as_ref().map(|q| (q.tag, q.reading)) else {
        return Err(ProcedureError::Incomplete {
            missing: PositionTag::new(Series::One, 0),
        });
    };
    let c0 = p.two_vector_at(tag0, r0)?;
    let mut free_c = [Matrix3::identity(); MAX_ALL_POSITIONS];
    for (j, q) in positions.iter().enumerate().take(np) {
        if let Some(q) = q {
            if matches!(q.link, Link::Free { .. }) {
                free_c[j] = p.two_vector_at(q.tag, q.reading)?;
            }
        }
    }
    let pb = Problem {
        cfg: &p.cfg,
        pos: &positions,
        np,
        layout: &layout,
        model_weights_only,
        w_n: p.cfg.site.earth_rate(LocalFrame::Onhe),
        g_n: p.cfg.site.specific_force(LocalFrame::Onhe),
    };
    f(&pb, c0, &free_c)
}

/// [`method_in`] in a full workspace on the stack (out of line: the common path's frame stays
/// small).
#[inline(never)]
pub(super) fn solve_in_full(
    pb: &Problem<'_, '_>,
    part: &Partition,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
    method: Method,
) -> Result<JointSolution, ProcedureError> {
    let mut ws = JointWorkspace::new();
    method_in(pb, part, c0, free_c, iterations, method, &mut ws.scratch())
}

/// The `Joint` model on the readings of a procedure, written into the output of the models:
/// Gauss–Newton, with the damped solve when it does not converge ([`Method::Estimate`]).
pub(crate) fn solve(
    p: &Procedure,
    ws: &mut JointWorkspace,
) -> Result<(SolveOutput, JointExtra), ProcedureError> {
    let sol = run_method(p, Some(ws), false, p.cfg.joint_max_passes, Method::Estimate)?;
    Ok(output(p, &sol))
}

/// [`solve`] with a workspace of its own on the stack.
pub(crate) fn solve_on_stack(p: &Procedure) -> Result<(SolveOutput, JointExtra), ProcedureError> {
    let sol = run_method(p, None, false, p.cfg.joint_max_passes, Method::Estimate)?;
    Ok(output(p, &sol))
}

/// The Cramér–Rao bound of the procedure's design: the joint problem on the readings fed
/// (noise-free, at the true attitudes), weighted by the noise model alone.
pub(crate) fn bound(p: &Procedure, ws: &mut JointWorkspace) -> Result<Bound, ProcedureError> {
    let sol = run_joint(p, Some(ws), true, 1)?;
    Ok(output(p, &sol).1.bound)
}

/// What the joint model adds to the common output.
#[derive(Debug, Clone, Copy)]
pub(crate) struct JointExtra {
    pub attitude: Matrix3<f64>,
    pub gyro_scale: [Estimate; 3],
    pub gyro_misalignment: [Estimate; 6],
    pub accel_misalignment: [Estimate; 6],
    pub g_sensitivity: [Estimate; 9],
    pub bound: Bound,
}

pub(super) const OFF_DIAGONAL: [(usize, usize); 6] =
    [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

pub(super) fn output(p: &Procedure, s: &JointSolution) -> (SolveOutput, JointExtra) {
    let est = |slot: usize| -> Estimate {
        if !s.estimated[slot] {
            Estimate::NOT_ESTIMATED
        } else if s.observable[slot] || s.proper_prior[slot] {
            // With a datasheet prior the posterior mean is never worse than the prior's (its
            // error has the posterior σ reported): withholding it when the data add little
            // would leave the prior's σ while σ says less. `observable` still tells whether
            // the data dominate.
            Estimate {
                value: Some(s.value[slot]),
                std_dev: s.std[slot],
                observable: s.observable[slot],
            }
        } else {
            Estimate {
                value: None,
                std_dev: s.std[slot],
                observable: false,
            }
        }
    };
    let gyro_bias = [0, 1, 2].map(|i| est(BG + i));
    let accel_bias = [0, 1, 2].map(|i| est(BA + i));
    let accel_scale = [0, 1, 2].map(|i| est(KA + 4 * i));
    let gyro_scale = [0, 1, 2].map(|i| est(KG + 4 * i));
    let gyro_misalignment = OFF_DIAGONAL.map(|(i, j)| est(KG + 3 * i + j));
    let accel_misalignment = OFF_DIAGONAL.map(|(i, j)| est(KA + 3 * i + j));
    let g_sensitivity = core::array::from_fn(|i| est(GS + i));
    let bound_of = |slot: usize| -> f64 {
        if !s.estimated[slot] {
            0.0
        } else {
            s.std[slot]
        }
    };
    let bound = Bound {
        gyro_bias_rad_s: [0, 1, 2].map(|i| bound_of(BG + i)),
        accel_bias_m_s2: [0, 1, 2].map(|i| bound_of(BA + i)),
        accel_scale: [0, 1, 2].map(|i| bound_of(KA + 4 * i)),
        gyro_scale: [0, 1, 2].map(|i| bound_of(KG + 4 * i)),
        gyro_misalignment_rad: OFF_DIAGONAL.map(|(i, j)| bound_of(KG + 3 * i + j)),
        accel_misalignment_rad: OFF_DIAGONAL.map(|(i, j)| bound_of(KA + 3 * i + j)),
        gyro_g_sensitivity: core::array::from_fn(|i| bound_of(GS + i)),
        attitude_error_std_rad: Vector3::new(
            math::sqrt(s.phi_last_cov[(0, 0)].max(0.0)),
            math::sqrt(s.phi_last_cov[(1, 1)].max(0.0)),
            math::sqrt(s.phi_last_cov[(2, 2)].max(0.0)),
        ),
        euler_std: euler_std(&s.c_last, &s.phi_last_cov, p.cfg.output_frame),
    };
    let mut series = [None; 3];
    for sr in p.series_run() {
        let k = sr.index();
        let r = p.reading(sr, 0);
        let raw = p
            .two_vector_at(PositionTag::new(sr, 0), r)
            .unwrap_or(s.c_series0[k]);
        series[k] = Some(SeriesDiagnostics {
            series: sr,
            positions: p.cfg.turns_in(sr).n_turns + 1,
            rank: s.unknowns,
            unknowns: s.unknowns,
            condition_number: s.condition_number,
            gyro_residual_rms_rad_s: s.residual_rms[k].0,
            accel_residual_rms_m_s2: s.residual_rms[k].1,
            initial_attitude_error: AttitudeError {
                phi_onhe_rad: log_so3(&(raw.transpose() * s.c_series0[k])),
            },
            max_turn_deviation_rad: p.data[k].max_turn_deviation_rad,
        });
    }
    // The 9×9 covariance of (Δω, Δa, d) is not needed: the joint model's attitude comes from
    // the chain, with its own covariance.
    let out = SolveOutput {
        gyro_bias,
        accel_bias,
        accel_scale,
        covariance: nalgebra::SMatrix::<f64, 9, 9>::zeros(),
        series,
    };
    (
        out,
        JointExtra {
            attitude: s.c_last,
            gyro_scale,
            gyro_misalignment,
            accel_misalignment,
            g_sensitivity,
            bound,
        },
    )
}

/// 1σ heading, pitch, roll from the covariance of Φ at attitude `c` (ONHE → sensor).
pub(crate) fn euler_std(c: &Matrix3<f64>, phi_cov: &Matrix3<f64>, frame: LocalFrame) -> Euler {
    let att = Attitude::from_dcm_unchecked(LocalFrame::Onhe, *c).in_frame(frame);
    match att.euler_error_jacobian() {
        Some(j) => {
            let e = j * phi_cov * j.transpose();
            Euler::new(
                math::sqrt(e[(0, 0)].max(0.0)),
                math::sqrt(e[(1, 1)].max(0.0)),
                math::sqrt(e[(2, 2)].max(0.0)),
            )
        }
        None => Euler::new(f64::INFINITY, f64::INFINITY, f64::INFINITY),
    }
}
