//! The normal equations of the joint problem in blocks.
//!
//! A sensor axis's own parameters — a gyro's bias, its row of K_g and of G; an
//! accelerometer's bias and its row of K_a — enter only that axis's readings (and their
//! diagonal priors), unless gyro-measured turns carry the gyro's parameters into the attitude
//! chain. Ordered locals first, the normal matrix is block-arrowhead:
//!
//! ```text
//! N = ⎡ S₁         B₁ ⎤   S_a: the local block of axis a (≤ 7 × 7)
//!     ⎢    ⋱       ⋮  ⎥   B_a: its coupling to the global unknowns (attitude, turn errors,
//!     ⎢       S₆   B₆ ⎥        measured turns' noise and the gyro parameters they carry)
//!     ⎣ B₁ᵀ ⋯ B₆ᵀ  N_g⎦
//! ```
//!
//! and its Cholesky factor is `L = [L_S 0; Wᵀ L_g]` with `S_a = L_a L_aᵀ`, `W_a = L_a⁻¹ B_a`,
//! `L_g L_gᵀ = N_g − Σ W_aᵀ W_a` (the Schur complement): the same factor as the dense one of
//! the permuted matrix, at the cost of the small blocks and the global one.

use super::{Layout, BA, BG, GS, JOINT_MATRIX, KA, KG, MAX_UNKNOWNS};
use crate::lsq::cholesky::{cholesky_in, dot};
use crate::lsq::LsqError;

/// The most local unknowns of one sensor axis: a gyro's bias, its row of K_g and of G.
pub(super) const MAX_LOCAL: usize = 7;
/// Storage of the six local blocks (each `MAX_LOCAL` × `MAX_LOCAL`, row-major).
pub(super) const LOCAL_STORE: usize = 6 * MAX_LOCAL * MAX_LOCAL;

/// Which unknowns are local to a sensor axis and the solver's order of all of them: the
/// global ones first (in the layout's order), then each axis's locals.
#[derive(Debug, Clone)]
pub(super) struct Partition {
    /// Global unknowns.
    pub g: usize,
    /// Local unknowns in all.
    pub nl: usize,
    /// Solver index of every layout column.
    pub sidx: [usize; MAX_UNKNOWNS],
    /// Layout column of every solver index.
    pub col: [usize; MAX_UNKNOWNS],
    /// Axis a's locals are solver indices `g + off[a] .. g + off[a + 1]`.
    pub off: [usize; 7],
    /// The sensor parameters in each axis's row: `terms[a][..n_terms[a]]`.
    pub terms: [[SensorTerm; MAX_LOCAL]; 6],
    pub n_terms: [usize; 6],
}

/// A sensor parameter's entry in the rows of one axis: `unit × factor` at `at`.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct SensorTerm {
    /// Index in the triad's row (see `solve_problem`: global unknown c of axis i at 3c + i,
    /// the three residuals, then the triad's locals in order).
    pub at: usize,
    /// SI per scaled unit of the parameter.
    pub unit: f64,
    /// Its factor: 0 for 1 (a bias), 1 + j for the j-th component of Ĉω_n (gyro) or Ĉg_n
    /// (accelerometer) (a row of K), 4 + j for the j-th of Ĉg_n (a row of G).
    pub factor: usize,
}

impl Partition {
    /// The split of layout `l`; `gyro_local`: the gyro parameters are local (no measured turn
    /// carries them into the chain).
    pub fn new(l: &Layout, gyro_local: bool) -> Partition {
        let k = l.k;
        let mut is_local = [false; MAX_UNKNOWNS];
        let mut local_slots = [[None; MAX_LOCAL]; 6];
        // Every axis's sensor slots, in the order of the row's terms.
        let mut axis_slots = [[usize::MAX; MAX_LOCAL]; 6];
        for i in 0..3 {
            let gyro = [
                BG + i,
                KG + 3 * i,
                KG + 3 * i + 1,
                KG + 3 * i + 2,
                GS + 3 * i,
                GS + 3 * i + 1,
                GS + 3 * i + 2,
            ];
            let accel = [BA + i, KA + 3 * i, KA + 3 * i + 1, KA + 3 * i + 2];
            axis_slots[i] = gyro;
            axis_slots[3 + i][..4].copy_from_slice(&accel);
            if gyro_local {
                for (m, s) in gyro.into_iter().enumerate() {
                    local_slots[i][m] = l.slot_col[s];
                }
            }
            for (m, s) in accel.into_iter().enumerate() {
                local_slots[3 + i][m] = l.slot_col[s];
            }
        }
        for c in local_slots.iter().flatten().flatten() {
            is_local[*c] = true;
        }
        let mut p = Partition {
            g: 0,
            nl: 0,
            sidx: [0; MAX_UNKNOWNS],
            col: [0; MAX_UNKNOWNS],
            off: [0; 7],
            terms: [[SensorTerm::default(); MAX_LOCAL]; 6],
            n_terms: [0; 6],
        };
        for c in (0..k).filter(|&c| !is_local[c]) {
            p.sidx[c] = p.g;
            p.col[p.g] = c;
            p.g += 1;
        }
        for (a, slots) in local_slots.iter().enumerate() {
            p.off[a] = p.nl;
            for &c in slots.iter().flatten() {
                p.sidx[c] = p.g + p.nl;
                p.col[p.g + p.nl] = c;
                p.nl += 1;
            }
        }
        p.off[6] = p.nl;
        for (a, slots) in axis_slots.iter().enumerate() {
            for (factor, &slot) in slots.iter().enumerate() {
                if let Some(c) = l.slot_col.get(slot).copied().flatten() {
                    let s = p.sidx[c];
                    // The triad's row: globals interleaved by axis, the residuals, then
                    // the triad's locals.
                    let t = a / 3;
                    p.terms[a][p.n_terms[a]] = SensorTerm {
                        at: if s < p.g {
                            3 * s + a % 3
                        } else {
                            3 * p.g + 3 + s - p.g - p.off[3 * t]
                        },
                        unit: l.unit[c],
                        factor,
                    };
                    p.n_terms[a] += 1;
                }
            }
        }
        p
    }

    /// Local unknowns of axis `a`.
    pub fn len(&self, a: usize) -> usize {
        self.off[a + 1] - self.off[a]
    }
}

/// Factors the blocks in place: `nll` (the six local blocks) into L_a, `nlg` (n_l × g: the
/// B_a stacked) into W_a = L_a⁻¹ B_a, `ngg` (g × g, lower triangle) into the
/// factor of the Schur complement. Errors name the layout column that is not positive.
pub(super) fn factor(
    p: &Partition,
    ngg: &mut [f64],
    nlg: &mut [f64],
    nll: &mut [f64; LOCAL_STORE],
) -> Result<(), LsqError> {
    let g = p.g;
    let rename = |e: LsqError, base: usize| match e {
        LsqError::NotPositiveDefinite { what, column } => LsqError::NotPositiveDefinite {
            what,
            column: p.col[base + column],
        },
        other => other,
    };
    for a in 0..6 {
        let la = p.len(a);
        if la == 0 {
            continue;
        }
        let s = &mut nll[a * MAX_LOCAL * MAX_LOCAL..(a + 1) * MAX_LOCAL * MAX_LOCAL];
        cholesky_in(s, la, MAX_LOCAL, JOINT_MATRIX).map_err(|e| rename(e, g + p.off[a]))?;
        // W_a = L_a⁻¹ B_a, all g columns at once: row i of W from the rows above it.
        let w = &mut nlg[p.off[a] * g..p.off[a + 1] * g];
        for i in 0..la {
            let (done, rest) = w.split_at_mut(i * g);
            let wi = &mut rest[..g];
            for m in 0..i {
                let lim = s[i * MAX_LOCAL + m];
                let wm = &done[m * g..(m + 1) * g];
                for (x, y) in wi.iter_mut().zip(wm) {
                    *x -= lim * y;
                }
            }
            let inv = 1.0 / s[i * MAX_LOCAL + i];
            wi.iter_mut().for_each(|x| *x *= inv);
        }
        // The Schur complement: N_g − W_aᵀ W_a (lower triangle).
        for i in 0..la {
            let wi = &w[i * g..(i + 1) * g];
            for (r, &wr) in wi.iter().enumerate() {
                if wr == 0.0 {
                    continue;
                }
                let row = &mut ngg[r * g..r * g + r + 1];
                for (x, y) in row.iter_mut().zip(wi) {
                    *x -= wr * y;
                }
            }
        }
    }
    cholesky_in(ngg, g, g, JOINT_MATRIX).map_err(|e| rename(e, 0))
}

/// Solves `N x = b` with the factors of [`factor`]; `b` (solver order) becomes x.
pub(super) fn solve(
    p: &Partition,
    ngg: &[f64],
    nlg: &[f64],
    nll: &[f64; LOCAL_STORE],
    b: &mut [f64],
) {
    let g = p.g;
    let (bg, bl) = b.split_at_mut(g);
    // Forward: z_a = L_a⁻¹ b_a, then b_g − Σ W_aᵀ z_a.
    for a in 0..6 {
        let s = &nll[a * MAX_LOCAL * MAX_LOCAL..];
        let z = &mut bl[p.off[a]..p.off[a + 1]];
        lower_solve(s, MAX_LOCAL, z);
        for (i, &zi) in z.iter().enumerate() {
            let wi = &nlg[(p.off[a] + i) * g..(p.off[a] + i + 1) * g];
            for (x, w) in bg.iter_mut().zip(wi) {
                *x -= w * zi;
            }
        }
    }
    lower_solve(ngg, g, bg);
    upper_solve(ngg, g, bg);
    // Back: x_a = L_a⁻ᵀ (z_a − W_a x_g).
    for a in 0..6 {
        let s = &nll[a * MAX_LOCAL * MAX_LOCAL..];
        let z = &mut bl[p.off[a]..p.off[a + 1]];
        for (i, zi) in z.iter_mut().enumerate() {
            let wi = &nlg[(p.off[a] + i) * g..(p.off[a] + i + 1) * g];
            *zi -= dot(wi, bg);
        }
        upper_solve(s, MAX_LOCAL, z);
    }
}

/// The diagonal of N⁻¹ (solver order) into `pdiag`, and L_g⁻¹ (g × g, lower) into `linv`.
///
/// Column c of `L⁻¹` is `L_g⁻¹ e_c` for a global unknown; for a local one of axis a it is
/// `L_a⁻¹ e_c` over the axis's block and `−L_g⁻¹ W_aᵀ L_a⁻¹ e_c` over the global one; the
/// diagonal of `N⁻¹ = L⁻ᵀ L⁻¹` is the squared norms of these columns.
pub(super) fn inverse_diagonal(
    p: &Partition,
    ngg: &[f64],
    nlg: &[f64],
    nll: &[f64; LOCAL_STORE],
    linv: &mut [f64],
    pdiag: &mut [f64; MAX_UNKNOWNS],
) {
    let g = p.g;
    lower_inverse(ngg, g, g, linv);
    for (c, pd) in pdiag.iter_mut().enumerate().take(g) {
        *pd = (c..g).map(|i| linv[i * g + c] * linv[i * g + c]).sum();
    }
    let mut t = [0.0f64; MAX_UNKNOWNS];
    for a in 0..6 {
        let la = p.len(a);
        if la == 0 {
            continue;
        }
        let s = &nll[a * MAX_LOCAL * MAX_LOCAL..];
        let mut m = [0.0f64; MAX_LOCAL * MAX_LOCAL];
        lower_inverse(s, la, MAX_LOCAL, &mut m);
        for i in 0..la {
            // t = W_aᵀ L_a⁻¹ e_i (g), then u = L_g⁻¹ t.
            t[..g].iter_mut().for_each(|x| *x = 0.0);
            for mm in i..la {
                let f = m[mm * MAX_LOCAL + i];
                let wm = &nlg[(p.off[a] + mm) * g..(p.off[a] + mm + 1) * g];
                for (x, w) in t[..g].iter_mut().zip(wm) {
                    *x += w * f;
                }
            }
            let mut d: f64 = (i..la)
                .map(|mm| m[mm * MAX_LOCAL + i] * m[mm * MAX_LOCAL + i])
                .sum();
            for r in 0..g {
                let u = dot(&linv[r * g..r * g + r + 1], &t[..=r]);
                d += u * u;
            }
            pdiag[g + p.off[a] + i] = d;
        }
    }
}

/// `x ← L⁻¹ x` for the lower factor `l` (stride `stride`), n = x.len().
fn lower_solve(l: &[f64], stride: usize, x: &mut [f64]) {
    for i in 0..x.len() {
        let s = x[i] - dot(&l[i * stride..i * stride + i], &x[..i]);
        x[i] = s / l[i * stride + i];
    }
}

/// `x ← L⁻ᵀ x` for the lower factor `l` (stride `stride`), n = x.len().
fn upper_solve(l: &[f64], stride: usize, x: &mut [f64]) {
    for i in (0..x.len()).rev() {
        let mut s = x[i];
        for m in i + 1..x.len() {
            s -= l[m * stride + i] * x[m];
        }
        x[i] = s / l[i * stride + i];
    }
}

/// The inverse of the n × n lower factor `l` (stride `stride`) into `out` (lower, the same
/// stride), by forward substitution (n³/6).
fn lower_inverse(l: &[f64], n: usize, stride: usize, out: &mut [f64]) {
    for i in 0..n {
        out[i * stride..i * stride + n]
            .iter_mut()
            .for_each(|x| *x = 0.0);
    }
    for c in 0..n {
        out[c * stride + c] = 1.0 / l[c * stride + c];
        for i in c + 1..n {
            let mut s = 0.0;
            for m in c..i {
                s += l[i * stride + m] * out[m * stride + c];
            }
            out[i * stride + c] = -s / l[i * stride + i];
        }
    }
}
