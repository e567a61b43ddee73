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

use super::lane::{dot, Jl};
use super::{Layout, BA, BG, GS, KA, KG, MAX_UNKNOWNS};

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

// The factorisation of these blocks and the solve with them are `lane::factor` and
// `lane::solve` (one problem or many in SIMD lanes).

/// The diagonal of N⁻¹ (solver order) into `pdiag`, and L_g⁻¹ (g × g, lower) into `linv`,
/// for one problem (`f64`) or `L` in SIMD lanes (the same operations in the same order: a
/// lane is the one-problem result bit for bit).
///
/// Column c of `L⁻¹` is `L_g⁻¹ e_c` for a global unknown; for a local one of axis a it is
/// `L_a⁻¹ e_c` over the axis's block and `−L_g⁻¹ W_aᵀ L_a⁻¹ e_c` over the global one; the
/// diagonal of `N⁻¹ = L⁻ᵀ L⁻¹` is the squared norms of these columns.
#[inline(always)]
pub(super) fn inverse_diagonal<T: Jl>(
    p: &Partition,
    ngg: &[T],
    nlg: &[T],
    nll: &[T; LOCAL_STORE],
    linv: &mut [T],
    pdiag: &mut [T; MAX_UNKNOWNS],
) {
    let g = p.g;
    lower_inverse(ngg, g, g, linv);
    for (c, pd) in pdiag.iter_mut().enumerate().take(g) {
        // A sum of squares from +0 (the bits of `Iterator::sum`, which starts from −0).
        let mut s = T::default();
        for i in c..g {
            s += linv[i * g + c] * linv[i * g + c];
        }
        *pd = s;
    }
    let mut t = [T::default(); MAX_UNKNOWNS];
    for a in 0..6 {
        let la = p.len(a);
        if la == 0 {
            continue;
        }
        let s = &nll[a * MAX_LOCAL * MAX_LOCAL..];
        let mut m = [T::default(); MAX_LOCAL * MAX_LOCAL];
        lower_inverse(s, la, MAX_LOCAL, &mut m);
        for i in 0..la {
            // t = W_aᵀ L_a⁻¹ e_i (g), then u = L_g⁻¹ t.
            for x in &mut t[..g] {
                *x = T::default();
            }
            for mm in i..la {
                let f = m[mm * MAX_LOCAL + i];
                let wm = &nlg[(p.off[a] + mm) * g..(p.off[a] + mm + 1) * g];
                for (x, w) in t[..g].iter_mut().zip(wm) {
                    *x += *w * f;
                }
            }
            let mut d = T::default();
            for mm in i..la {
                d += m[mm * MAX_LOCAL + i] * m[mm * MAX_LOCAL + i];
            }
            for r in 0..g {
                let u = dot(&linv[r * g..r * g + r + 1], &t[..=r]);
                d += u * u;
            }
            pdiag[g + p.off[a] + i] = d;
        }
    }
}

/// The inverse of the n × n lower factor `l` (stride `stride`) into `out` (lower, the same
/// stride), by forward substitution (n³/6).
#[inline(always)]
fn lower_inverse<T: Jl>(l: &[T], n: usize, stride: usize, out: &mut [T]) {
    for i in 0..n {
        for x in &mut out[i * stride..i * stride + n] {
            *x = T::default();
        }
    }
    for c in 0..n {
        out[c * stride + c] = T::splat(1.0) / l[c * stride + c];
        for i in c + 1..n {
            let mut s = T::default();
            for m in c..i {
                s += l[i * stride + m] * out[m * stride + c];
            }
            out[i * stride + c] = -s / l[i * stride + i];
        }
    }
}
