//! The dense solver the block solver replaced, kept as the tests' reference: the same
//! problem assembled into full K×K normal equations from full-width rows, each sensor axis
//! whitened over the positions, one Cholesky of the whole matrix per pass.

extern crate std;

use nalgebra::{Matrix3, Vector3};
use std::vec;
use std::vec::Vec;

use super::*;

/// Where [`Problem::fuse_dense`] adds its rows: the lower triangle of N (when assembling) and
/// the gradient.
pub(super) struct Fusion<'n> {
    n: &'n mut [f64],
    rhs: &'n mut [f64; MAX_UNKNOWNS],
    assemble: bool,
}

/// Per-position quantities of one chain evaluation.
#[derive(Debug, Clone, Copy)]
struct ChainAt {
    c: Matrix3<f64>,
}

impl Problem<'_, '_> {
    /// The attitude chain at the nominal point, with `visit(j, Ĉ_j, A_j)` at every position
    /// (A_j: 3×K, `Φ_j = A_j x`, in scaled units) when `with_jacobian`.
    fn walk_dense(
        &self,
        nom: &Nominal,
        with_jacobian: bool,
        mut fusion: Option<&mut Fusion<'_>>,
        mut visit: impl FnMut(usize, &ChainAt, &[[f64; MAX_UNKNOWNS]; 3]),
    ) {
        let cfg = self.cfg;
        let l = self.layout;
        let k = l.k;
        let q = cfg.q_sensor_from_platform;
        let w_n = self.w_n;
        let mut a = [[0.0f64; MAX_UNKNOWNS]; 3];
        let mut c = nom.c0;
        for j in 0..self.np {
            let pj = self.position(j);
            match pj.link {
                Link::First => {
                    c = nom.c0;
                    if with_jacobian {
                        for (i, row) in a.iter_mut().enumerate() {
                            row[..k].iter_mut().for_each(|x| *x = 0.0);
                            if let Some(col) = l.slot_col[PHI0 + i] {
                                row[col] = l.unit[col];
                            }
                        }
                    }
                }
                Link::Commanded {
                    axis,
                    angle_rad,
                    col,
                } => {
                    let eps = nom.link[j].x;
                    let step = q * axis.turn_matrix(angle_rad + eps) * q.transpose();
                    if with_jacobian {
                        if let Some(col) = col {
                            let a_s = q.column(axis.index()).into_owned();
                            let v = c.transpose() * a_s;
                            for i in 0..3 {
                                a[i][col] -= v[i] * l.unit[col];
                            }
                        }
                    }
                    c = step * c;
                }
                Link::Measured {
                    turn,
                    col,
                    commanded,
                } => {
                    let e_hat = turn.error_rotation(&nom.bg, &nom.kg, &nom.gs) + nom.link[j];
                    let e_earth = exp_so3(&(w_n * turn.duration_s));
                    let c_next = turn.rotation * exp_so3(&e_hat) * c * e_earth;
                    if with_jacobian {
                        // D: ∂e/∂x (3×K) in scaled units, then A ← Eᵀ(A + Ĉᵀ D).
                        let ct = c.transpose();
                        let mut d = [[0.0f64; MAX_UNKNOWNS]; 3];
                        for m in 0..3 {
                            if let Some(cc) = l.slot_col[BG + m] {
                                for i in 0..3 {
                                    d[i][cc] += turn.bias_sensitivity_s[(i, m)] * l.unit[cc];
                                }
                            }
                        }
                        for r in 0..3 {
                            for s in 0..3 {
                                // k_g[r][s] contributes W_s[:, r]; G[r][s] contributes V_s[:, r].
                                if let Some(cc) = l.slot_col[KG + 3 * r + s] {
                                    for i in 0..3 {
                                        d[i][cc] +=
                                            turn.scale_sensitivity_rad[s][(i, r)] * l.unit[cc];
                                    }
                                }
                                if let Some(cc) = l.slot_col[GS + 3 * r + s] {
                                    for i in 0..3 {
                                        d[i][cc] += turn.g_sensitivity_m_s[s][(i, r)] * l.unit[cc];
                                    }
                                }
                            }
                        }
                        if let Some(col) = col {
                            for i in 0..3 {
                                d[i][col + i] += l.unit[col + i];
                            }
                        }
                        let et = e_earth.transpose();
                        if let (Some(fu), Some((axis, angle))) = (fusion.as_deref_mut(), commanded)
                        {
                            let wt = -skew(&(w_n * turn.duration_s));
                            self.fuse_dense(fu, &c, &c_next, &et, &d, &a, &wt, axis, angle);
                        }
                        let mut na = [[0.0f64; MAX_UNKNOWNS]; 3];
                        for cc in 0..k {
                            let v = Vector3::new(
                                a[0][cc]
                                    + ct[(0, 0)] * d[0][cc]
                                    + ct[(0, 1)] * d[1][cc]
                                    + ct[(0, 2)] * d[2][cc],
                                a[1][cc]
                                    + ct[(1, 0)] * d[0][cc]
                                    + ct[(1, 1)] * d[1][cc]
                                    + ct[(1, 2)] * d[2][cc],
                                a[2][cc]
                                    + ct[(2, 0)] * d[0][cc]
                                    + ct[(2, 1)] * d[1][cc]
                                    + ct[(2, 2)] * d[2][cc],
                            );
                            let w = et * v;
                            na[0][cc] = w[0];
                            na[1][cc] = w[1];
                            na[2][cc] = w[2];
                        }
                        a = na;
                    }
                    c = c_next;
                }
                Link::Free { col } => {
                    c = nom.free_c[j];
                    if with_jacobian {
                        for (i, row) in a.iter_mut().enumerate() {
                            row[..k].iter_mut().for_each(|x| *x = 0.0);
                            row[col + i] = l.unit[col + i];
                        }
                    }
                }
            }
            visit(j, &ChainAt { c }, &a);
        }
    }

    /// The pseudo-observations that tie a gyro-measured turn to the commanded one under the
    /// table's accuracy, written independently of `Problem::fuse` (which it checks): there the
    /// rotation ρ is projected on a basis (u, v₁, v₂) built from a helper vector, one scalar row
    /// per direction; here it is the 3-vector observation `ρ ~ N(0, Σ)` with the covariance
    /// `Σ = σ_angle² u uᵀ + σ_axis² (I − u uᵀ)` (u the turn axis in the attitude's components),
    /// whitened as a whole and added as `Jᵀ Σ⁻¹ J` and `−Jᵀ Σ⁻¹ ρ` with nalgebra's dense
    /// matrices, the commanded step as
    /// `exp(−θ [a×])` of the sensor-axes turn axis a (not the platform turn matrix) and ρ from
    /// the quaternion of the residual rotation (not `log_so3`). The Jacobian of ρ is
    /// `J = Eᵀ Ĉ_{p−1}ᵀ D − [ω_n T×] A_{p−1}` (D: the measured turn's error sensitivities, A:
    /// the attitude error's), with `e_t` = Eᵀ and `w_t` = −[ω_n T×] as the walk passes them.
    #[allow(clippy::too_many_arguments)]
    fn fuse_dense(
        &self,
        fu: &mut Fusion<'_>,
        c_prev: &Matrix3<f64>,
        c_meas: &Matrix3<f64>,
        e_t: &Matrix3<f64>,
        d: &[[f64; MAX_UNKNOWNS]; 3],
        a_prev: &[[f64; MAX_UNKNOWNS]; 3],
        w_t: &Matrix3<f64>,
        axis: PlatformAxis,
        angle_rad: f64,
    ) {
        use nalgebra::{DMatrix, DVector, Rotation3, UnitQuaternion};
        let Some(tp) = self.cfg.priors.table else {
            return;
        };
        let k = self.layout.k;
        let q = self.cfg.q_sensor_from_platform;
        let mut e_axis = Vector3::zeros();
        e_axis[axis.index()] = 1.0;
        let a_s = q * e_axis;
        // The passive matrix of a right-handed turn by θ about a: exp(−θ [a×]).
        let step = exp_so3(&(-angle_rad * a_s));
        let resid = (step * c_prev).transpose() * c_meas;
        let rho = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(resid))
            .scaled_axis();
        let u = (c_prev.transpose() * a_s).normalize();
        let floor = 1e-8;
        let (s_angle, s_axis) = (tp.angle_sigma(angle_rad).max(floor), tp.axis_rad.max(floor));
        // Σ⁻¹ = R diag(σ_angle⁻², σ_axis⁻², σ_axis⁻²) Rᵀ for any rotation R taking x to u (the
        // directions across u are alike): R from nalgebra's shortest-arc rotation. Whitening in
        // that frame, rather than forming Σ⁻¹ = u uᵀ/σ_angle² + (I − u uᵀ)/σ_axis², keeps the
        // cancellation in I − u uᵀ (ε/σ_axis², against 1/σ_angle² along u) out of N.
        let r = Rotation3::rotation_between(&Vector3::x(), &u).unwrap_or_else(|| {
            Rotation3::from_axis_angle(&Vector3::z_axis(), core::f64::consts::PI)
        });
        let whiten =
            Matrix3::from_diagonal(&Vector3::new(1.0 / s_angle, 1.0 / s_axis, 1.0 / s_axis))
                * r.matrix().transpose();
        let dm = DMatrix::from_fn(3, k, |i, c| d[i][c]);
        let am = DMatrix::from_fn(3, k, |i, c| a_prev[i][c]);
        let to_d = |m: Matrix3<f64>| DMatrix::from_fn(3, 3, |i, j| m[(i, j)]);
        let j = to_d(e_t * c_prev.transpose()) * dm + to_d(*w_t) * am;
        let wj = to_d(whiten) * j;
        let wrho = whiten * rho;
        let g = wj.transpose() * DVector::from_column_slice(wrho.as_slice());
        for a in 0..k {
            fu.rhs[a] -= g[a];
        }
        if fu.assemble {
            let n = wj.transpose() * &wj;
            for a in 0..k {
                for b in 0..=a {
                    fu.n[a * k + b] += n[(a, b)];
                }
            }
        }
    }

    /// The row of sensor axis `axis` (0..3 gyro, 3..6 accel) at attitude `c` with Jacobian `a`
    /// into `out[..K]` (scaled units).
    fn row_dense(
        &self,
        nom: &Nominal,
        axis: usize,
        c: &Matrix3<f64>,
        a: &[[f64; MAX_UNKNOWNS]; 3],
        out: &mut [f64],
    ) {
        let l = self.layout;
        let k = l.k;
        let (w_n, g_n) = (self.w_n, self.g_n);
        let i3 = Matrix3::identity();
        let (lin, bslot, kslot, v) = if axis < 3 {
            // −(K_g Ĉ [ω_n×] + G Ĉ [g_n×]) Φ.
            let m = -((i3 + nom.kg) * c * skew(&w_n) + nom.gs * c * skew(&g_n));
            (m, BG + axis, KG + 3 * axis, c * w_n)
        } else {
            let m = -((i3 + nom.ka) * c * skew(&g_n));
            (m, BA + axis - 3, KA + 3 * (axis - 3), c * g_n)
        };
        let ax = axis % 3;
        let (m0, m1, m2) = (lin[(ax, 0)], lin[(ax, 1)], lin[(ax, 2)]);
        for cc in 0..k {
            out[cc] = m0 * a[0][cc] + m1 * a[1][cc] + m2 * a[2][cc];
        }
        if let Some(cc) = l.slot_col[bslot] {
            out[cc] += l.unit[cc];
        }
        for jj in 0..3 {
            if let Some(cc) = l.slot_col[kslot + jj] {
                out[cc] += v[jj] * l.unit[cc];
            }
        }
        if axis < 3 {
            let cg = c * g_n;
            for jj in 0..3 {
                if let Some(cc) = l.slot_col[GS + 3 * axis + jj] {
                    out[cc] += cg[jj] * l.unit[cc];
                }
            }
        }
    }
}

/// Runs the joint solve (`iterations` Gauss–Newton passes) and the covariance.
pub(super) fn solve_problem_dense(
    pb: &Problem<'_, '_>,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    iterations: usize,
) -> Result<JointSolution, ProcedureError> {
    let l = pb.layout;
    let k = l.k;
    let np = pb.np;
    let mut dense = DenseScratch {
        n: vec![0.0; k * k],
        h: vec![0.0; (6 * np * k).max(k * k)],
        y: vec![0.0; 6 * np],
        r: vec![0.0; 6 * np * np],
    };
    let sc = &mut dense;
    let lsq = |source| ProcedureError::LeastSquares {
        series: None,
        source,
    };
    if np > MAX_ALL_POSITIONS
        || sc.h.len() < 6 * np * k
        || sc.y.len() < 6 * np
        || sc.r.len() < 6 * np * np
        || sc.n.len() < k * k
        || sc.h.len() < k * k
    {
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
    // each is diagonal (no slow terms, no shared samples: whitening is a scaling).
    let mut diagonal = [true; 6];
    let mut slow = [0.0f64; MAX_FIXED_POSITIONS * MAX_FIXED_POSITIONS];
    if np > MAX_FIXED_POSITIONS {
        return Err(ProcedureError::TooManyUnknowns {
            needed: np,
            max: MAX_FIXED_POSITIONS,
        });
    }
    for (axis, diag) in diagonal.iter_mut().enumerate() {
        let r = &mut sc.r[axis * np * np..(axis + 1) * np * np];
        pb.axis_covariance(axis, r, &mut slow, axis % 3 == 0);
        *diag = (0..np).all(|j| (0..j).all(|m| r[j * np + m] == 0.0));
        if *diag {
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
    let mut rhs = [0.0f64; MAX_UNKNOWNS];
    let mut cond = f64::NAN;
    let mut nz = [0usize; MAX_UNKNOWNS];
    for pass in 0..iterations.max(1) {
        sc.n[..k * k].iter_mut().for_each(|x| *x = 0.0);
        rhs[..k].iter_mut().for_each(|x| *x = 0.0);
        // One walk: the rows and residuals of every position (row 6j + axis), and the
        // measured turns' ties to the commanded ones straight into N.
        {
            let (h, y) = (&mut *sc.h, &mut *sc.y);
            let mut fu = Fusion {
                n: &mut sc.n,
                rhs: &mut rhs,
                assemble: true,
            };
            pb.walk_dense(&nom, true, Some(&mut fu), |j, at, a| {
                let (wp, fp) = pb.predicted(&nom, &at.c);
                let rd = pb.position(j).reading;
                for axis in 0..6 {
                    let row = 6 * j + axis;
                    y[row] = if axis < 3 {
                        rd.rate_rad_s[axis] - wp[axis]
                    } else {
                        rd.specific_force_m_s2[axis - 3] - fp[axis - 3]
                    };
                    pb.row_dense(&nom, axis, &at.c, a, &mut h[row * k..(row + 1) * k]);
                }
            });
        }
        for (axis, &diag) in diagonal.iter().enumerate() {
            let r = &sc.r[axis * np * np..(axis + 1) * np * np];
            for j in 0..np {
                let row = 6 * j + axis;
                let (head, tail) = sc.h.split_at_mut(row * k);
                let hr = &mut tail[..k];
                if !diag {
                    // Forward substitution over the positions of this axis.
                    for m in 0..j {
                        let lm = r[j * np + m];
                        if lm != 0.0 {
                            let prev = 6 * m + axis;
                            let zm = &head[prev * k..(prev + 1) * k];
                            for (x, z) in hr.iter_mut().zip(zm) {
                                *x -= lm * z;
                            }
                            sc.y[row] -= lm * sc.y[prev];
                        }
                    }
                }
                let inv = 1.0 / r[j * np + j];
                let mut nnz = 0;
                for (c, x) in hr.iter_mut().enumerate() {
                    *x *= inv;
                    if *x != 0.0 {
                        nz[nnz] = c;
                        nnz += 1;
                    }
                }
                sc.y[row] *= inv;
                let yr = sc.y[row];
                for (ia, &ca) in nz[..nnz].iter().enumerate() {
                    let za = hr[ca];
                    rhs[ca] += za * yr;
                    let base = ca * k;
                    for &cb in &nz[..=ia] {
                        sc.n[base + cb] += za * hr[cb];
                    }
                }
            }
        }
        // Priors: the diagonal ones, the commanded turns' dense block; their gradient terms
        // −P₀⁻¹ x̂ act on the totals, not the increments.
        for c in 0..k {
            sc.n[c * k + c] += l.info[c];
            rhs[c] -= l.info[c] * nom.total[c];
        }
        for m in 0..nt {
            let cm = l.turn_cols[m].0;
            for n in 0..nt {
                let cn = l.turn_cols[n].0;
                let v = turn_inv[m * nt + n];
                if cn <= cm {
                    sc.n[cm * k + cn] += v;
                }
                rhs[cm] -= v * nom.total[cn];
            }
        }
        for a in 0..k {
            for b in 0..a {
                sc.n[b * k + a] = sc.n[a * k + b];
            }
        }
        cond = frobenius_diag_ratio(&sc.n, k);
        cholesky(&mut sc.n, k, JOINT_MATRIX).map_err(lsq)?;
        cholesky_solve(&sc.n, k, &mut rhs[..k]);
        apply_step(pb, &mut nom, &rhs[..k]);
        // Converged: Gauss–Newton squares the error each pass, so after a step below 10⁻⁵ of
        // the parameters' units another would move them by ~10⁻¹⁰ (rounding on noise-free
        // data): stop, the factor at this point gives the covariance.
        if pass >= 1 && rhs[..k].iter().all(|d| d.abs() < 1e-5) {
            break;
        }
    }
    // Covariance N⁻¹ = L⁻ᵀ L⁻¹ (scaled): L⁻¹ by forward substitution, K³/6, into the rows'
    // storage (no longer needed).
    let linv = &mut *sc.h;
    linv[..k * k].iter_mut().for_each(|x| *x = 0.0);
    for c in 0..k {
        linv[c * k + c] = 1.0 / sc.n[c * k + c];
        for i in c + 1..k {
            let mut s = 0.0;
            for m in c..i {
                s += sc.n[i * k + m] * linv[m * k + c];
            }
            linv[i * k + c] = -s / sc.n[i * k + i];
        }
    }
    let mut pdiag = [0.0f64; MAX_UNKNOWNS];
    for (c, pd) in pdiag.iter_mut().enumerate().take(k) {
        *pd = (c..k).map(|i| linv[i * k + c] * linv[i * k + c]).sum();
    }
    let mut value = [0.0; N_SLOTS];
    let mut std = [0.0; N_SLOTS];
    let mut observable = [false; N_SLOTS];
    let mut estimated = [false; N_SLOTS];
    let mut proper_prior = [false; N_SLOTS];
    // A_last (scaled) and the chain's last attitude at the solution.
    let mut a_last = [[0.0f64; MAX_UNKNOWNS]; 3];
    let mut c_last = nom.c0;
    let mut c_series0 = [Matrix3::identity(); 3];
    let mut sums = [(0.0f64, 0.0f64, 0usize); 3];
    pb.walk_dense(&nom, true, None, |j, at, a| {
        let pj = pb.position(j);
        if pj.tag.index == 0 {
            c_series0[pj.tag.series.index()] = at.c;
        }
        let (wp, fp) = pb.predicted(&nom, &at.c);
        let e = &mut sums[pj.tag.series.index()];
        e.0 += (pj.reading.rate_rad_s - wp).norm_squared();
        e.1 += (pj.reading.specific_force_m_s2 - fp).norm_squared();
        e.2 += 3;
        if j + 1 == np {
            a_last = *a;
            c_last = at.c;
        }
    });
    // Σ_Φ = A N⁻¹ Aᵀ = (L⁻¹Aᵀ)ᵀ(L⁻¹Aᵀ).
    let mut la = [[0.0f64; MAX_UNKNOWNS]; 3];
    for i in 0..3 {
        for r in 0..k {
            la[i][r] = (0..=r).map(|c| linv[r * k + c] * a_last[i][c]).sum();
        }
    }
    let mut phi_cov = Matrix3::zeros();
    for i in 0..3 {
        for m in 0..3 {
            phi_cov[(i, m)] = (0..k).map(|r| la[i][r] * la[m][r]).sum();
        }
    }
    for slot in 0..N_SLOTS {
        if let Some(c) = l.slot_col[slot] {
            estimated[slot] = true;
            value[slot] = slot_value(&nom, slot);
            std[slot] = math::sqrt(pdiag[c].max(0.0)) * l.unit[c];
            // The data carry more information about it than its prior (or, flat, than its
            // expected size): posterior variance below half the reference variance.
            let reference = if l.flat[c] { 1.0 } else { 1.0 / l.info[c] };
            observable[slot] = pdiag[c] < 0.5 * reference;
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

/// The dense solve's scratch, allocated for the problem's size.
struct DenseScratch {
    n: Vec<f64>,
    h: Vec<f64>,
    y: Vec<f64>,
    r: Vec<f64>,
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
            iterations: 1 + pick(3),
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
    /// residuals, the conditioning figure. The flags and the unknowns must agree exactly.
    fn discrepancy(a: &JointSolution, b: &JointSolution) -> f64 {
        assert_eq!(a.estimated, b.estimated);
        assert_eq!(a.observable, b.observable);
        assert_eq!(a.unknowns, b.unknowns);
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

    /// The dense solve with the sensor parameters' columns in reverse order: the same
    /// arithmetic in another order, whose spread from the dense solve is the design's rounding
    /// level.
    fn dense_reordered(p: &Procedure, weights_only: bool) -> JointSolution {
        with_problem(p, weights_only, |pb, c0, free_c| {
            let mut l = pb.layout.clone();
            let n = l.slot_col.iter().flatten().count();
            for c in l.slot_col.iter_mut().flatten() {
                *c = n - 1 - *c;
            }
            for c in 0..n {
                l.unit[n - 1 - c] = pb.layout.unit[c];
                l.info[n - 1 - c] = pb.layout.info[c];
                l.flat[n - 1 - c] = pb.layout.flat[c];
            }
            let reordered = Problem { layout: &l, ..*pb };
            solve_problem_dense(&reordered, c0, free_c, p.cfg.iterations)
        })
        .unwrap()
    }

    /// The block solver agrees with the dense one on random designs to 1e-9 relative in
    /// every estimate, σ, the attitude and its covariance, the residuals and the conditioning
    /// figure — or, where flat priors leave directions nearly free (condition numbers up to
    /// 10¹³), to within 10× the spread of the dense solve itself under a reordering of the
    /// unknowns.
    #[test]
    fn block_solver_matches_dense_reference() {
        let mut rng = Normal(0x05ee_d0fb_10c5_u64, None);
        let mut ws = JointWorkspace::new();
        let (mut measured, mut tight) = (0, 0);
        let designs = 60;
        for design in 0..designs {
            let p = random_procedure(&mut rng);
            let weights_only = design % 5 == 4;
            let it = p.cfg.iterations;
            let dense = with_problem(&p, weights_only, |pb, c0, free_c| {
                solve_problem_dense(pb, c0, free_c, it)
            });
            let block = run_joint(&p, Some(&mut ws), weights_only, it);
            let stack = run_joint(&p, None, weights_only, it);
            let (d, b, s) = match (dense, block, stack) {
                (Ok(d), Ok(b), Ok(s)) => (d, b, s),
                (d, b, s) => panic!("design {design}: {:?} {:?} {:?}", d.err(), b.err(), s.err()),
            };
            measured += usize::from(p.cfg.turns == TurnSource::Measured);
            // The stack's workspace runs the same arithmetic on other buffers: bit for bit.
            assert_eq!((b.value, b.std), (s.value, s.std), "design {design}");
            let spread = discrepancy(&d, &dense_reordered(&p, weights_only));
            let tol = (10.0 * spread).max(1e-9);
            tight += usize::from(tol == 1e-9);
            let e = discrepancy(&d, &b);
            assert!(
                e <= tol,
                "design {design} ({:?}, {} unknowns): block vs dense {e:e}, dense spread {spread:e}",
                p.cfg.turns,
                d.unknowns
            );
        }
        // Both kinds of turns were drawn, and most designs were held to 1e-9.
        assert!(measured > 10 && measured < 50, "{measured}");
        assert!(tight * 10 >= designs * 8, "{tight} of {designs} at 1e-9");
    }
}
