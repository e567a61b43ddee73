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
}

/// `m` (rows × cols, row-major) into `out` by columns (cols × rows).
pub(super) fn transpose(m: &[f64], rows: usize, cols: usize, out: &mut [f64]) {
    for (j, row) in m.chunks_exact(cols).take(rows).enumerate() {
        for (q, &x) in row.iter().enumerate() {
            out[q * rows + j] = x;
        }
    }
}

/// `M ← L⁻¹ M` over the positions (the rows of `m`, `v` values each) for the noise factor `l`
/// (P × P, row-major; only its diagonal when `diagonal`).
#[inline(never)]
pub(super) fn whiten_rows(m: &mut [f64], v: usize, l: &[f64], np: usize, diagonal: bool) {
    for j in 0..np {
        let (head, tail) = m.split_at_mut(j * v);
        let row = &mut tail[..v];
        if !diagonal {
            // Two earlier rows per sweep over this one (half the loads and stores of it).
            let lj = &l[j * np..j * np + j];
            let mut pairs = lj.chunks_exact(2);
            for (q, lp) in (&mut pairs).enumerate() {
                let (l0, l1) = (lp[0], lp[1]);
                let z0 = &head[2 * q * v..(2 * q + 1) * v];
                let z1 = &head[(2 * q + 1) * v..(2 * q + 2) * v];
                for ((x, a), b) in row.iter_mut().zip(z0).zip(z1) {
                    *x -= l0 * a + l1 * b;
                }
            }
            if let [lm] = pairs.remainder() {
                let z = &head[(j - 1) * v..j * v];
                for (x, a) in row.iter_mut().zip(z) {
                    *x -= lm * a;
                }
            }
        }
        let inv = 1.0 / l[j * np + j];
        row.iter_mut().for_each(|x| *x *= inv);
    }
}

/// Runs the joint solve (`iterations` Gauss–Newton passes) and the covariance, on the
/// normal equations in blocks ([`blocks`]).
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
    let lsq = |source| ProcedureError::LeastSquares {
        series: None,
        source,
    };
    if np > MAX_FIXED_POSITIONS || !sc.fits(np, part) || sc.r.len() < 6 * np * np {
        return Err(ProcedureError::TooManyUnknowns {
            needed: np.max(k),
            max: MAX_UNKNOWNS,
        });
    }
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
    // The noise factors L_a of the six axes (independent of the linearisation), and whether
    // each is diagonal (no slow terms, no shared samples: whitening is a scaling). The three
    // axes of a triad share one covariance when the white noise comes from the model (not
    // from each axis's standard error): factor it once.
    let mut diagonal = [true; 6];
    let mut shared = [false; 2];
    let mut slow = [0.0f64; MAX_FIXED_POSITIONS * MAX_FIXED_POSITIONS];
    let pp = np * np;
    for axis in 0..6 {
        let tn = if axis < 3 {
            &pb.cfg.noise.gyro
        } else {
            &pb.cfg.noise.accel
        };
        if axis % 3 != 0 && (tn.white_density > 0.0 || pb.model_weights_only) {
            let first = axis - axis % 3;
            sc.r.copy_within(first * pp..(first + 1) * pp, axis * pp);
            diagonal[axis] = diagonal[first];
            shared[axis / 3] = true;
            continue;
        }
        let r = &mut sc.r[axis * pp..(axis + 1) * pp];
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
    // The inverse of the commanded turns' prior block (once).
    let mut turn_inv = [0.0f64; MAX_TURN_COLS * MAX_TURN_COLS];
    let nt = turn_block_inverse(pb.cfg, l, &mut turn_inv)?;
    // Each triad's rows: P rows (one per position) of V_t values — every global unknown for
    // the three axes (index 3·column + axis), the three residuals, each axis's locals — and
    // after both triads, room for one triad's values by columns (V_t columns of P values).
    let (rows, cols) = triad_layout(np, part);
    let mut rhs = [0.0f64; MAX_UNKNOWNS];
    let mut dx = [0.0f64; MAX_UNKNOWNS];
    let mut nll = [0.0f64; LOCAL_STORE];
    // The chain's Jacobian, one storage for every walk.
    let mut chain = [[0.0f64; MAX_UNKNOWNS]; 3];
    let mut cond = f64::NAN;
    for pass in 0..iterations.max(1) {
        let (ngg, nlg) = sc.n[..g * k].split_at_mut(g * g);
        ngg.iter_mut().for_each(|x| *x = 0.0);
        nlg.iter_mut().for_each(|x| *x = 0.0);
        nll.iter_mut().for_each(|x| *x = 0.0);
        rhs[..k].iter_mut().for_each(|x| *x = 0.0);
        // One walk: the rows and residuals of every position, and the measured turns' ties
        // to the commanded ones straight into the global block.
        {
            let h = &mut *sc.h;
            let mut fu = Fusion {
                ngg: &mut *ngg,
                rhs: &mut rhs[..g],
                assemble: true,
            };
            pb.walk(&nom, part, true, Some(&mut fu), &mut chain, |j, c, a| {
                let lin = pb.linearised(&nom, c);
                let wp = (Matrix3::identity() + nom.kg) * lin.cw + nom.bg + nom.gs * lin.cg;
                let fp = (Matrix3::identity() + nom.ka) * lin.cg + nom.ba;
                let rd = pb.position(j).reading;
                for (t, residual) in [rd.rate_rad_s - wp, rd.specific_force_m_s2 - fp]
                    .into_iter()
                    .enumerate()
                {
                    let v = (rows[t + 1] - rows[t]) / np;
                    let out = &mut h[rows[t] + j * v..rows[t] + (j + 1) * v];
                    pb.triad_row(part, t, &lin, a, out);
                    out[3 * g..3 * g + 3].copy_from_slice(residual.as_slice());
                }
            });
        }
        // Whitening by the axes' noise factors (forward substitution over the positions),
        // then each triad's columns into the blocks as dot products.
        for t in 0..2 {
            let v = (rows[t + 1] - rows[t]) / np.max(1);
            let (head, tail) = sc.h.split_at_mut(cols);
            let rm = &mut head[rows[t]..rows[t + 1]];
            let cm = &mut tail[..v * np];
            if shared[t] {
                // One factor for the triad: whole rows at once, then by columns.
                let r = &sc.r[3 * t * pp..(3 * t + 1) * pp];
                whiten_rows(rm, v, r, np, diagonal[3 * t]);
                transpose(rm, np, v, cm);
            } else {
                transpose(rm, np, v, cm);
                for q in 0..v {
                    // Column q belongs to axis q mod 3 among the globals and residuals, else
                    // to the axis whose locals hold it.
                    let axis = if q < 3 * g + 3 {
                        3 * t + q % 3
                    } else {
                        local_axis(part, q - 3 * g - 3 + part.off[3 * t])
                    };
                    let r = &sc.r[axis * pp..(axis + 1) * pp];
                    whiten(&mut cm[q * np..(q + 1) * np], r, np, diagonal[axis]);
                }
            }
            accumulate_triad(part, t, np, cm, ngg, nlg, &mut nll, &mut rhs);
        }
        // Priors: the diagonal ones, the commanded turns' dense block; their gradient terms
        // −P₀⁻¹ x̂ act on the totals, not the increments.
        for c in 0..k {
            let s = part.sidx[c];
            if s < g {
                ngg[s * g + s] += l.info[c];
            } else {
                let a = local_axis(part, s - g);
                let li = s - g - part.off[a];
                nll[a * MAX_LOCAL * MAX_LOCAL + li * MAX_LOCAL + li] += l.info[c];
            }
            rhs[s] -= l.info[c] * nom.total[c];
        }
        for m in 0..nt {
            let sm = part.sidx[l.turn_cols[m].0];
            for n in 0..nt {
                let cn = l.turn_cols[n].0;
                let sn = part.sidx[cn];
                let v = turn_inv[m * nt + n];
                if sn <= sm {
                    ngg[sm * g + sn] += v;
                }
                rhs[sm] -= v * nom.total[cn];
            }
        }
        cond = diag_ratio(part, ngg, &nll);
        blocks::factor(part, ngg, nlg, &mut nll).map_err(lsq)?;
        blocks::solve(part, ngg, nlg, &nll, &mut rhs[..k]);
        for c in 0..k {
            dx[c] = rhs[part.sidx[c]];
        }
        apply_step(pb, &mut nom, &dx[..k]);
        // Converged: Gauss–Newton squares the error each pass, so after a step below 10⁻⁵ of
        // the parameters' units another would move them by ~10⁻¹⁰ (rounding on noise-free
        // data): stop, the factor at this point gives the covariance.
        if pass >= 1 && dx[..k].iter().all(|d| d.abs() < 1e-5) {
            break;
        }
    }
    // The diagonal of N⁻¹ (scaled) and L_g⁻¹, into the rows' storage (no longer needed).
    let (ngg, nlg) = sc.n[..g * k].split_at(g * g);
    let linv = &mut *sc.h;
    let mut sdiag = [0.0f64; MAX_UNKNOWNS];
    blocks::inverse_diagonal(part, ngg, nlg, &nll, linv, &mut sdiag);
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
    pb.walk(&nom, part, true, None, &mut chain, |j, c, a| {
        let pj = pb.position(j);
        if pj.tag.index == 0 {
            c_series0[pj.tag.series.index()] = *c;
        }
        let (wp, fp) = pb.predicted(&nom, c);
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
            value[slot] = slot_value(&nom, slot);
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
    Ok(JointSolution {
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
    })
}

/// One triad's whitened columns (`region`, by columns over the positions: see
/// [`solve_problem`]) into the blocks and the gradient (solver order), as dot products: the
/// global columns over the three axes at once.
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub(super) fn accumulate_triad(
    part: &Partition,
    t: usize,
    np: usize,
    region: &[f64],
    ngg: &mut [f64],
    nlg: &mut [f64],
    nll: &mut [f64; LOCAL_STORE],
    rhs: &mut [f64; MAX_UNKNOWNS],
) {
    let g = part.g;
    let n3 = 3 * np;
    let (globals, rest) = region.split_at(g * n3);
    let (yt, locals) = rest.split_at(n3);
    for (ca, u) in globals.chunks_exact(n3).enumerate() {
        rhs[ca] += dot(u, yt);
        let row = &mut ngg[ca * g..ca * g + ca + 1];
        for (x, v) in row.iter_mut().zip(globals.chunks_exact(n3)) {
            *x += dot(u, v);
        }
    }
    let mut lb = 0;
    for i in 0..3 {
        let axis = 3 * t + i;
        let (off, la) = (part.off[axis], part.len(axis));
        let (lo, hi) = (i * np, (i + 1) * np);
        let yi = &yt[lo..hi];
        let mine = &locals[lb * np..(lb + la) * np];
        lb += la;
        for (li, u) in mine.chunks_exact(np).enumerate() {
            rhs[g + off + li] += dot(u, yi);
            let cpl = &mut nlg[(off + li) * g..(off + li + 1) * g];
            for (x, v) in cpl.iter_mut().zip(globals.chunks_exact(n3)) {
                *x += dot(u, &v[lo..hi]);
            }
            let at = axis * MAX_LOCAL * MAX_LOCAL + li * MAX_LOCAL;
            for (x, v) in nll[at..at + li + 1].iter_mut().zip(mine.chunks_exact(np)) {
                *x += dot(u, v);
            }
        }
    }
}

/// `x ← L⁻¹ x` over the positions for the noise factor `l` (P × P, row-major; only its
/// diagonal when `diagonal`).
#[inline(never)]
pub(super) fn whiten(x: &mut [f64], l: &[f64], np: usize, diagonal: bool) {
    if diagonal {
        for (j, xj) in x.iter_mut().enumerate() {
            *xj *= 1.0 / l[j * np + j];
        }
    } else {
        // Leading zeros stay zero (a turn's column before the turn): start at the first
        // nonzero.
        let first = x.iter().position(|v| *v != 0.0).unwrap_or(np);
        for j in first..np {
            let s = x[j] - dot(&l[j * np + first..j * np + j], &x[first..j]);
            x[j] = s * (1.0 / l[j * np + j]);
        }
    }
}

/// The axis whose locals include local index `li`.
pub(super) fn local_axis(part: &Partition, li: usize) -> usize {
    (0..6).find(|&a| li < part.off[a + 1]).unwrap_or(5)
}

/// A cheap conditioning figure of the normal matrix: max/min of its diagonal (scaled units),
/// from the global block and the local ones.
pub(super) fn diag_ratio(part: &Partition, ngg: &[f64], nll: &[f64; LOCAL_STORE]) -> f64 {
    let g = part.g;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    let mut see = |d: f64| {
        lo = lo.min(d);
        hi = hi.max(d);
    };
    for c in 0..g {
        see(ngg[c * g + c]);
    }
    for a in 0..6 {
        for i in 0..part.len(a) {
            see(nll[a * MAX_LOCAL * MAX_LOCAL + i * MAX_LOCAL + i]);
        }
    }
    math::sqrt(hi / lo)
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

/// The joint problem of a procedure's readings solved with `iterations` passes; with
/// `model_weights_only` the noise model alone weights the readings (the bound of the design).
///
/// `ws`: the caller's workspace, or None for one on the stack (compact when the problem fits).
pub(super) fn run_joint(
    p: &Procedure,
    ws: Option<&mut JointWorkspace>,
    model_weights_only: bool,
    iterations: usize,
) -> Result<JointSolution, ProcedureError> {
    with_problem(p, model_weights_only, |pb, c0, free_c| {
        let gyro_local = !pb.pos[..pb.np]
            .iter()
            .flatten()
            .any(|q| matches!(q.link, Link::Measured { .. }));
        let part = Partition::new(pb.layout, gyro_local);
        match ws {
            Some(ws) => solve_problem(pb, &part, c0, free_c, iterations, &mut ws.scratch()),
            None if fits(SmallBuffers::SIZES, pb.np, &part) => {
                let mut b = SmallBuffers::new();
                solve_problem(pb, &part, c0, free_c, iterations, &mut b.scratch())
            }
            None if fits(MediumBuffers::SIZES, pb.np, &part) => {
                let mut b = MediumBuffers::new();
                solve_problem(pb, &part, c0, free_c, iterations, &mut b.scratch())
            }
            None => solve_in_full(pb, &part, c0, free_c, iterations),
        }
    })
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

/// [`solve_problem`] in a full workspace on the stack (out of line: the common path's frame
/// stays small).
#[inline(never)]
pub(super) fn solve_in_full(
    pb: &Problem<'_, '_>,
    part: &Partition,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
) -> Result<JointSolution, ProcedureError> {
    let mut ws = JointWorkspace::new();
    solve_problem(pb, part, c0, free_c, iterations, &mut ws.scratch())
}

/// The `Joint` model on the readings of a procedure, written into the output of the models.
pub(crate) fn solve(
    p: &Procedure,
    ws: &mut JointWorkspace,
) -> Result<(SolveOutput, JointExtra), ProcedureError> {
    let sol = run_joint(p, Some(ws), false, p.cfg.iterations)?;
    Ok(output(p, &sol))
}

/// [`solve`] with a workspace of its own on the stack.
pub(crate) fn solve_on_stack(p: &Procedure) -> Result<(SolveOutput, JointExtra), ProcedureError> {
    let sol = run_joint(p, None, false, p.cfg.iterations)?;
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
