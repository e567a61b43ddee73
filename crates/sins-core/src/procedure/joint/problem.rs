//! The joint problem at a linearisation point: the predicted readings and their Jacobian at
//! every position, the fusion of measured with commanded turns, the noise covariances of the
//! readings, and the step of the linearisation point.

use super::*;

/// The current linearisation point, SI.
#[derive(Debug, Clone, Copy)]
pub(super) struct Nominal {
    pub(super) c0: Matrix3<f64>,
    pub(super) bg: Vector3<f64>,
    pub(super) ba: Vector3<f64>,
    pub(super) ka: Matrix3<f64>,
    pub(super) kg: Matrix3<f64>,
    pub(super) gs: Matrix3<f64>,
    /// Link estimates: ε (commanded, index 0), ν (measured), the free attitude.
    pub(super) link: [Vector3<f64>; MAX_ALL_POSITIONS],
    pub(super) free_c: [Matrix3<f64>; MAX_ALL_POSITIONS],
    /// Accumulated scaled value of every column (for the prior terms).
    pub(super) total: [f64; MAX_UNKNOWNS],
}

impl Nominal {
    /// The starting point: attitude `c0`, the free links' attitudes, every other value zero.
    pub(super) fn start(c0: Matrix3<f64>, free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS]) -> Nominal {
        Nominal {
            c0,
            bg: Vector3::zeros(),
            ba: Vector3::zeros(),
            ka: Matrix3::zeros(),
            kg: Matrix3::zeros(),
            gs: Matrix3::zeros(),
            link: [Vector3::zeros(); MAX_ALL_POSITIONS],
            free_c: *free_c,
            total: [0.0; MAX_UNKNOWNS],
        }
    }
}

pub(super) fn slot_value(nom: &Nominal, slot: usize) -> f64 {
    match slot {
        BG..=5 => nom.bg[slot - BG],
        BA..=8 => nom.ba[slot - BA],
        KA..=17 => nom.ka[((slot - KA) / 3, (slot - KA) % 3)],
        KG..=26 => nom.kg[((slot - KG) / 3, (slot - KG) % 3)],
        GS..=35 => nom.gs[((slot - GS) / 3, (slot - GS) % 3)],
        _ => 0.0,
    }
}

/// Everything the solve needs besides the scratch.
pub(crate) struct Problem<'p, 'a> {
    pub cfg: &'p ProcedureConfig,
    pub pos: &'p [Option<Position<'a>>],
    pub np: usize,
    pub layout: &'p Layout,
    /// The noise model's white densities are used for the weights (the bound without data).
    pub model_weights_only: bool,
    /// Earth rate and specific force in ONHE (the site's, computed once).
    pub w_n: Vector3<f64>,
    pub g_n: Vector3<f64>,
}

/// Where [`Problem::fuse`] adds its rows: the lower triangle of the global block (when
/// assembling) and its gradient (solver order).
pub(crate) struct Fusion<'n> {
    pub(super) ngg: &'n mut [f64],
    pub(super) rhs: &'n mut [f64],
    pub(super) assemble: bool,
    /// The sum of the whitened ties' squares (their share of the cost the damped solve
    /// compares, `super::damped`).
    pub(super) cost: f64,
}

/// The readings' linearisation at one position: `Ĉω_n`, `Ĉg_n` and the sensitivity of the
/// gyro and accelerometer readings to the attitude error Φ (nalgebra's products: the tests'
/// reference for `lane::rows_at`, which the solve runs).
#[cfg(test)]
pub(super) struct Linearised {
    pub(super) cw: Vector3<f64>,
    pub(super) cg: Vector3<f64>,
    /// −(K_g Ĉ [ω_n×] + G Ĉ [g_n×]).
    pub(super) gyro: Matrix3<f64>,
    /// −K_a Ĉ [g_n×].
    pub(super) accel: Matrix3<f64>,
}

impl Problem<'_, '_> {
    /// Whether a gyro-measured turn links two positions (its noise and the gyro parameters it
    /// carries enter the attitude chain).
    pub(super) fn has_measured_turns(&self) -> bool {
        self.pos[..self.np]
            .iter()
            .flatten()
            .any(|q| matches!(q.link, Link::Measured { .. }))
    }

    pub(super) fn position(&self, j: usize) -> &Position<'_> {
        // Every index below `np` was filled by `build`.
        self.pos[j]
            .as_ref()
            .unwrap_or_else(|| unreachable_position())
    }

    /// The attitude chain at the nominal point, with `visit(j, Ĉ_j, A_j)` at every position
    /// (A_j: 3 × g over the global unknowns in solver order, `Φ_j = A_j x_g` in scaled units)
    /// when `with_jacobian`. The local unknowns ([`Partition`]) never enter the chain.
    pub(super) fn walk(
        &self,
        nom: &Nominal,
        part: &Partition,
        with_jacobian: bool,
        mut fusion: Option<&mut Fusion<'_>>,
        a: &mut [[f64; MAX_UNKNOWNS]; 3],
        mut visit: impl FnMut(usize, &Matrix3<f64>, &[[f64; MAX_UNKNOWNS]; 3]),
    ) {
        let cfg = self.cfg;
        let l = self.layout;
        let g = part.g;
        let si = &part.sidx;
        let q = cfg.q_sensor_from_platform;
        let w_n = self.w_n;
        let mut c = nom.c0;
        let mut memo: Option<(usize, u64, Matrix3<f64>)> = None;
        for j in 0..self.np {
            let pj = self.position(j);
            match pj.link {
                Link::First => {
                    c = nom.c0;
                    if with_jacobian {
                        for (i, row) in a.iter_mut().enumerate() {
                            row[..g].iter_mut().for_each(|x| *x = 0.0);
                            if let Some(col) = l.slot_col[PHI0 + i] {
                                row[si[col]] = l.unit[col];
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
                    // Q ΔC(α + ε̂) Qᵀ: the turn about the sensor-axes vector a_s (Rodrigues);
                    // the turns of a series repeat one axis and angle: the last step is kept.
                    let a_s = q.column(axis.index()).into_owned();
                    let theta = angle_rad + eps;
                    let step = match memo {
                        Some((ax, bits, m)) if ax == axis.index() && bits == theta.to_bits() => m,
                        _ => {
                            let m = sensor_turn(&a_s, theta);
                            memo = Some((axis.index(), theta.to_bits(), m));
                            m
                        }
                    };
                    if with_jacobian {
                        if let Some(col) = col {
                            let v = c.transpose() * a_s;
                            for i in 0..3 {
                                a[i][si[col]] -= v[i] * l.unit[col];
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
                        // D: ∂e/∂x (3 × g) in scaled units, then A ← Eᵀ(A + Ĉᵀ D). The gyro
                        // parameters are global when a turn is measured.
                        let ct = c.transpose();
                        let mut d = [[0.0f64; MAX_UNKNOWNS]; 3];
                        for m in 0..3 {
                            if let Some(cc) = l.slot_col[BG + m] {
                                for i in 0..3 {
                                    d[i][si[cc]] += turn.bias_sensitivity_s[(i, m)] * l.unit[cc];
                                }
                            }
                        }
                        for r in 0..3 {
                            for s in 0..3 {
                                // k_g[r][s] contributes W_s[:, r]; G[r][s] contributes V_s[:, r].
                                if let Some(cc) = l.slot_col[KG + 3 * r + s] {
                                    for i in 0..3 {
                                        d[i][si[cc]] +=
                                            turn.scale_sensitivity_rad[s][(i, r)] * l.unit[cc];
                                    }
                                }
                                if let Some(cc) = l.slot_col[GS + 3 * r + s] {
                                    for i in 0..3 {
                                        d[i][si[cc]] +=
                                            turn.g_sensitivity_m_s[s][(i, r)] * l.unit[cc];
                                    }
                                }
                            }
                        }
                        if let Some(col) = col {
                            for i in 0..3 {
                                d[i][si[col + i]] += l.unit[col + i];
                            }
                        }
                        let et = e_earth.transpose();
                        if let (Some(fu), Some((axis, angle))) = (fusion.as_deref_mut(), commanded)
                        {
                            self.fuse(fu, g, &c, &c_next, &et, &d, a, axis, angle);
                        }
                        for cc in 0..g {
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
                            a[0][cc] = w[0];
                            a[1][cc] = w[1];
                            a[2][cc] = w[2];
                        }
                    }
                    c = c_next;
                }
                Link::Free { col } => {
                    c = nom.free_c[j];
                    if with_jacobian {
                        for (i, row) in a.iter_mut().enumerate() {
                            row[..g].iter_mut().for_each(|x| *x = 0.0);
                            row[si[col + i]] = l.unit[col + i];
                        }
                    }
                }
            }
            visit(j, &c, a);
        }
    }

    /// The pseudo-observations that tie a gyro-measured turn to the commanded one under the
    /// table's accuracy: the rotation ρ from the commanded to the measured prediction of the
    /// attitude (ONHE components) is, in truth, the table's angle error about the turn axis
    /// (σ of the angle) and zero across it (σ of the axis), each floored at 10⁻⁸ rad. Its
    /// Jacobian is `Eᵀ Ĉ_{p−1}ᵀ D + (Eᵀ − Xᵀ) A_{p−1}` (X the residual rotation, ρ = log X):
    /// the measured turn's error sensitivities D, and the attitude error, through the Earth's
    /// rotation over the turn that the gyros see and the table does not make and through the
    /// residual itself. D and A are over the `g` global unknowns.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn fuse(
        &self,
        fu: &mut Fusion<'_>,
        g: usize,
        c_prev: &Matrix3<f64>,
        c_meas: &Matrix3<f64>,
        e_t: &Matrix3<f64>,
        d: &[[f64; MAX_UNKNOWNS]; 3],
        a_prev: &[[f64; MAX_UNKNOWNS]; 3],
        axis: PlatformAxis,
        angle_rad: f64,
    ) {
        let Some(tp) = self.cfg.priors.table else {
            return;
        };
        let q = self.cfg.q_sensor_from_platform;
        let step = q * axis.turn_matrix(angle_rad) * q.transpose();
        // X: the residual rotation, ρ = log X. With C_{p−1} = Ĉ exp([Φ×]) the residual is
        // X exp([(Eᵀ − Xᵀ) Φ ×]) to first order, so ρ's sensitivity to Φ is Eᵀ − Xᵀ: the Earth's
        // rotation over the turn (≈ −[ω_n T×]) and ρ itself (≈ +[ρ×]). ρ, the table's error
        // (2–10·10⁻⁵ rad in the tests), is a tenth or more of ω_n T (2·10⁻⁴ rad over 3 s):
        // dropping it moved estimates by up to 2σ from the minimum (found by the
        // finite-difference oracle in reference.rs).
        let x = (step * c_prev).transpose() * c_meas;
        let rho = log_so3(&x);
        let w_t = e_t - x.transpose();
        let a_s = q.column(axis.index()).into_owned();
        let u = c_prev.transpose() * a_s;
        // Two unit vectors across the axis.
        let helper = if u.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let v1 = u.cross(&helper).normalize();
        let v2 = u.cross(&v1);
        let m = e_t * c_prev.transpose();
        let floor = 1e-8;
        for (b, sigma) in [
            (u, tp.angle_sigma(angle_rad).max(floor)),
            (v1, tp.axis_rad.max(floor)),
            (v2, tp.axis_rad.max(floor)),
        ] {
            let bm = m.transpose() * b; // bᵀ Eᵀ Ĉᵀ, as a column
            let bw = w_t.transpose() * b; // bᵀ (Eᵀ − Xᵀ)
            let mut h = [0.0f64; MAX_UNKNOWNS];
            for (cc, hc) in h.iter_mut().enumerate().take(g) {
                *hc = (bm[0] * d[0][cc]
                    + bm[1] * d[1][cc]
                    + bm[2] * d[2][cc]
                    + bw[0] * a_prev[0][cc]
                    + bw[1] * a_prev[1][cc]
                    + bw[2] * a_prev[2][cc])
                    / sigma;
            }
            let y = -b.dot(&rho) / sigma;
            fu.cost += y * y;
            for a in 0..g {
                if h[a] == 0.0 {
                    continue;
                }
                fu.rhs[a] += h[a] * y;
                if fu.assemble {
                    let row = &mut fu.ngg[a * g..a * g + a + 1];
                    for (x, hb) in row.iter_mut().zip(&h[..=a]) {
                        *x += h[a] * hb;
                    }
                }
            }
        }
    }

    /// The predicted mean readings (ω̃, f̃) at attitude `c`.
    pub(super) fn predicted(
        &self,
        nom: &Nominal,
        c: &Matrix3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let (w_n, g_n) = (self.w_n, self.g_n);
        let cw = c * w_n;
        let cg = c * g_n;
        let i = Matrix3::identity();
        (
            (i + nom.kg) * cw + nom.bg + nom.gs * cg,
            (i + nom.ka) * cg + nom.ba,
        )
    }

    /// The readings' linearisation at attitude `c` ([`Linearised`]).
    #[cfg(test)]
    pub(super) fn linearised(&self, nom: &Nominal, c: &Matrix3<f64>) -> Linearised {
        let (w_n, g_n) = (self.w_n, self.g_n);
        // Ĉ [v×] row by row: row i is (Ĉ row i) × v.
        let times_skew = |v: &Vector3<f64>| {
            let mut m = Matrix3::zeros();
            for i in 0..3 {
                let r = Vector3::new(c[(i, 0)], c[(i, 1)], c[(i, 2)]).cross(v);
                m.set_row(i, &r.transpose());
            }
            m
        };
        let (cw_x, cg_x) = (times_skew(&w_n), times_skew(&g_n));
        let mut gyro = cw_x + nom.kg * cw_x;
        if nom.gs != Matrix3::zeros() {
            gyro += nom.gs * cg_x;
        }
        Linearised {
            cw: c * w_n,
            cg: c * g_n,
            gyro: -gyro,
            accel: -(cg_x + nom.ka * cg_x),
        }
    }

    /// The rows of triad `t` (gyros 0, accelerometers 1) at one position with Jacobian `a`
    /// (3 × g) into `out` (scaled units; see [`solve_problem`] for the order), except the
    /// residuals.
    #[cfg(test)]
    pub(super) fn triad_row(
        &self,
        part: &Partition,
        t: usize,
        lin: &Linearised,
        a: &[[f64; MAX_UNKNOWNS]; 3],
        out: &mut [f64],
    ) {
        let g = part.g;
        let (m, v) = if t == 0 {
            (&lin.gyro, &lin.cw)
        } else {
            (&lin.accel, &lin.cg)
        };
        for (cc, o) in out[..3 * g].chunks_exact_mut(3).enumerate() {
            let (a0, a1, a2) = (a[0][cc], a[1][cc], a[2][cc]);
            for (i, x) in o.iter_mut().enumerate() {
                *x = m[(i, 0)] * a0 + m[(i, 1)] * a1 + m[(i, 2)] * a2;
            }
        }
        out[3 * g + 3..].iter_mut().for_each(|x| *x = 0.0);
        let f = [1.0, v[0], v[1], v[2], lin.cg[0], lin.cg[1], lin.cg[2]];
        for axis in 3 * t..3 * t + 3 {
            for term in &part.terms[axis][..part.n_terms[axis]] {
                out[term.at] += f[term.factor] * term.unit;
            }
        }
    }

    /// The noise covariance of sensor axis `axis` over the positions into `r` (P×P, row-major).
    ///
    /// `slow`: the triad's slow-term matrix (P×P), computed into it when `fill_slow` (the
    /// first axis of the triad) and reused by the other two.
    pub(super) fn axis_covariance(
        &self,
        axis: usize,
        r: &mut [f64],
        slow: &mut [f64],
        fill_slow: bool,
    ) {
        let cfg = self.cfg;
        let np = self.np;
        let gyro = axis < 3;
        let tn: &TriadNoise = if gyro {
            &cfg.noise.gyro
        } else {
            &cfg.noise.accel
        };
        let floor = if gyro {
            cfg.gyro_floor_rad_s
        } else {
            cfg.accel_floor_m_s2
        };
        let lsb = if gyro {
            cfg.gyro_quantization_rad
        } else {
            cfg.accel_quantization_m_s
        };
        let times = self.times();
        let t0 = times[0].0;
        let mut white = [0.0f64; MAX_ALL_POSITIONS];
        for j in 0..np {
            let rd = self.position(j).reading;
            let t = rd.duration_s.max(f64::MIN_POSITIVE);
            white[j] = if tn.white_density > 0.0 || self.model_weights_only {
                tn.white_density * tn.white_density / t
            } else {
                let se = if gyro {
                    rd.rate_std_err_rad_s[axis]
                } else {
                    rd.specific_force_std_err_m_s2[axis - 3]
                };
                se * se
            };
        }
        // The endpoints relative to t0 and e^(±t/τ) of each, when that cannot overflow.
        let mut ends = [0.0f64; 2 * MAX_FIXED_POSITIONS];
        let mut gm_exps = None;
        let tau = tn.gauss_markov_tau_s;
        if fill_slow && tn.gauss_markov_sigma > 0.0 && tau > 0.0 && np <= MAX_FIXED_POSITIONS {
            let mut ep = [0.0f64; 2 * MAX_FIXED_POSITIONS];
            let mut en = [0.0f64; 2 * MAX_FIXED_POSITIONS];
            let mut ok = true;
            for j in 0..np {
                for (h, t) in [times[j].0, times[j].1].into_iter().enumerate() {
                    let x = (t - t0) / tau;
                    ok &= x.abs() < 300.0;
                    ends[2 * j + h] = t - t0;
                    ep[2 * j + h] = math::exp(x);
                    en[2 * j + h] = math::exp(-x);
                }
            }
            if ok {
                gm_exps = Some((ep, en));
            }
        }
        for j in 0..np {
            let (aj0, aj1) = times[j];
            let rd = self.position(j).reading;
            let tj = rd.duration_s.max(f64::MIN_POSITIVE);
            for m in 0..=j {
                let (am0, am1) = times[m];
                let mut v = 0.0;
                if m == j {
                    let q = lsb / (tj * 2.449_489_742_783_178);
                    v += white[j] + floor * floor + q * q;
                } else {
                    // White noise of overlapping intervals (the same samples averaged twice).
                    let overlap = (aj1.min(am1) - aj0.max(am0)).max(0.0);
                    if overlap > 0.0 {
                        let tm = (am1 - am0).max(f64::MIN_POSITIVE);
                        let span = (aj1 - aj0).max(f64::MIN_POSITIVE);
                        v += math::sqrt(white[j] * white[m]) * overlap / math::sqrt(span * tm);
                    }
                }
                if tn.has_slow_terms() {
                    if fill_slow {
                        slow[j * np + m] = if let Some((ep, en)) = &gm_exps {
                            // e^(−|t_i − t_k|/τ) from one exponential per endpoint.
                            let e = |i: usize, k: usize| {
                                if ends[i] >= ends[k] {
                                    en[i] * ep[k]
                                } else {
                                    ep[i] * en[k]
                                }
                            };
                            let (ja0, ja1, mb0, mb1) = (2 * j, 2 * j + 1, 2 * m, 2 * m + 1);
                            tn.slow_covariance_with(
                                aj0 - t0,
                                aj1 - t0,
                                am0 - t0,
                                am1 - t0,
                                [e(ja1, mb0), e(ja0, mb0), e(ja1, mb1), e(ja0, mb1)],
                            )
                        } else {
                            tn.slow_covariance(aj0 - t0, aj1 - t0, am0 - t0, am1 - t0)
                        };
                    }
                    v += slow[j * np + m];
                }
                r[j * np + m] = v;
                r[m * np + j] = v;
            }
        }
    }

    /// The averaging intervals of the positions: the readings' times when they are
    /// consistent (each interval as long as its duration, none starting before the previous
    /// one started), else laid end to end.
    pub(super) fn times(&self) -> [(f64, f64); MAX_ALL_POSITIONS] {
        let mut t = [(0.0, 0.0); MAX_ALL_POSITIONS];
        let mut ok = true;
        let mut prev_start = f64::NEG_INFINITY;
        for (j, tj) in t.iter_mut().enumerate().take(self.np) {
            let r = self.position(j).reading;
            let span = r.t_end_s - r.t_start_s;
            if !(span > 0.0 && (span - r.duration_s).abs() <= 1e-6 * span.max(1.0) + 0.05)
                || r.t_start_s < prev_start
            {
                ok = false;
            }
            prev_start = r.t_start_s;
            *tj = (r.t_start_s, r.t_end_s);
        }
        if !ok {
            let mut s = 0.0;
            for (j, tj) in t.iter_mut().enumerate().take(self.np) {
                let d = self.position(j).reading.duration_s.max(0.0);
                *tj = (s, s + d);
                s += d;
            }
        }
        t
    }
}

#[cold]
pub(super) fn unreachable_position() -> &'static Position<'static> {
    // `build` fills every index below np; this is never reached.
    panic!("joint: position index past the positions built")
}

/// `Q ΔC(θ) Qᵀ` for the turn by θ about the unit vector `a` (sensor axes; `a` = Q's column
/// of the platform axis): `cos θ I − sin θ [a×] + (1 − cos θ) a aᵀ`, the form of
/// [`PlatformAxis::turn_matrix`] about any axis.
pub(super) fn sensor_turn(a: &Vector3<f64>, theta_rad: f64) -> Matrix3<f64> {
    let (s, c) = (math::sin(theta_rad), math::cos(theta_rad));
    Matrix3::identity() * c - skew(a) * s + a * a.transpose() * (1.0 - c)
}

/// Moves the linearisation point by the scaled step `dx`.
pub(super) fn apply_step(pb: &Problem<'_, '_>, nom: &mut Nominal, dx: &[f64]) {
    let l = pb.layout;
    for (c, d) in dx.iter().enumerate() {
        nom.total[c] += d;
    }
    let si = |slot: usize| l.slot_col[slot].map(|c| dx[c] * l.unit[c]).unwrap_or(0.0);
    let phi = Vector3::new(si(PHI0), si(PHI0 + 1), si(PHI0 + 2));
    nom.c0 *= exp_so3(&phi);
    for i in 0..3 {
        nom.bg[i] += si(BG + i);
        nom.ba[i] += si(BA + i);
        for j in 0..3 {
            nom.ka[(i, j)] += si(KA + 3 * i + j);
            nom.kg[(i, j)] += si(KG + 3 * i + j);
            nom.gs[(i, j)] += si(GS + 3 * i + j);
        }
    }
    for j in 0..pb.np {
        match pb.position(j).link {
            Link::Commanded { col: Some(c), .. } => nom.link[j].x += dx[c] * l.unit[c],
            Link::Measured { col: Some(c), .. } => {
                for i in 0..3 {
                    nom.link[j][i] += dx[c + i] * l.unit[c + i];
                }
            }
            Link::Free { col } => {
                let psi = Vector3::new(
                    dx[col] * l.unit[col],
                    dx[col + 1] * l.unit[col + 1],
                    dx[col + 2] * l.unit[col + 2],
                );
                nom.free_c[j] *= exp_so3(&psi);
            }
            _ => {}
        }
    }
}
