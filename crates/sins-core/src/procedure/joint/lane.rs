//! The arithmetic of one Gauss–Newton pass of the joint solve, written once over the lane type:
//! one problem (`f64`, the [`crate::procedure::Procedure`] path) or `L` problems side by side in
//! SIMD lanes ([`F64s<L>`], [`super::batch::JointBatch`]). Both paths run this code, so a lane
//! computes what the scalar path computes, bit for bit (the operations are the IEEE ones in the
//! same order; no fused multiply–add).
//!
//! What depends on a lane's own data — the readings, the linearisation point, the chain — is in
//! lanes; what is the same for every trial of a schedule — the noise factors of the readings,
//! the layout of the unknowns, the Schur-complement partition, the prior blocks — is one `f64`
//! shared by all lanes.

use core::ops::{Add, Mul, MulAssign, Sub, SubAssign};

use super::blocks::{Partition, LOCAL_STORE, MAX_LOCAL};
use super::{Layout, MAX_UNKNOWNS};
use crate::lanes::{F64s, Lanes, Mask};
use crate::lsq::cholesky::{factor_in, lower_solve, upper_solve};
// The dot product of the blocks and solves, shared with the scalar kernels (same bits).
pub(super) use crate::lsq::cholesky::dot;

/// The most lanes of a [`Jl`] type.
const MAX_LANES: usize = 8;

/// No failure recorded for a lane (see [`cholesky`]).
pub(super) const OK: usize = usize::MAX;

/// The lane type of the joint solve: [`Lanes`] with the few extra operations it needs.
pub(crate) trait Jl:
    Lanes
    + SubAssign
    + MulAssign
    + Mul<f64, Output = Self>
    + Add<f64, Output = Self>
    + Sub<f64, Output = Self>
{
    /// Problems side by side.
    const N: usize;
    /// The value of lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Lane `i` is `f(i)`.
    fn of(f: impl FnMut(usize) -> f64) -> Self;
    /// Whether every lane is exactly zero.
    fn all_zero(self) -> bool;
    /// Whether some lane is exactly zero.
    fn any_zero(self) -> bool;
    /// Lanes that are exactly zero.
    fn zero_mask(self) -> Self::Mask;
    /// The mask whose lane `i` is `f(i)`.
    fn mask_of(f: impl FnMut(usize) -> bool) -> Self::Mask;
    /// Whether every lane of `m` is set.
    fn all_set(m: Self::Mask) -> bool;
}

impl Jl for f64 {
    const N: usize = 1;
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn of(mut f: impl FnMut(usize) -> f64) -> Self {
        f(0)
    }
    #[inline(always)]
    fn all_zero(self) -> bool {
        self == 0.0
    }
    #[inline(always)]
    fn any_zero(self) -> bool {
        self == 0.0
    }
    #[inline(always)]
    fn zero_mask(self) -> bool {
        self == 0.0
    }
    #[inline(always)]
    fn mask_of(mut f: impl FnMut(usize) -> bool) -> bool {
        f(0)
    }
    #[inline(always)]
    fn all_set(m: bool) -> bool {
        m
    }
}

impl<const L: usize> Jl for F64s<L> {
    const N: usize = L;
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn of(f: impl FnMut(usize) -> f64) -> Self {
        F64s::from_fn(f)
    }
    #[inline(always)]
    fn all_zero(self) -> bool {
        self.0.iter().all(|x| *x == 0.0)
    }
    #[inline(always)]
    fn any_zero(self) -> bool {
        self.0.contains(&0.0)
    }
    #[inline(always)]
    fn zero_mask(self) -> Mask<L> {
        let mut m = [false; L];
        for (b, x) in m.iter_mut().zip(&self.0) {
            *b = *x == 0.0;
        }
        Mask(m)
    }
    #[inline(always)]
    fn mask_of(mut f: impl FnMut(usize) -> bool) -> Mask<L> {
        let mut m = [false; L];
        for (i, b) in m.iter_mut().enumerate() {
            *b = f(i);
        }
        Mask(m)
    }
    #[inline(always)]
    fn all_set(m: Mask<L>) -> bool {
        m.all()
    }
}

/// Records in `fail` the pivot `column` of every lane of `d` that is not positive and finite
/// (the first one per lane: later ones leave it). Returns whether the one problem of a scalar
/// run failed (it stops there, as [`crate::lsq::cholesky::cholesky_in`] does).
#[inline(always)]
fn check_pivot<T: Jl>(d: T, column: usize, fail: &mut [usize]) -> bool {
    for (i, f) in fail.iter_mut().enumerate().take(T::N) {
        let x = d.lane(i);
        if !(x > 0.0 && x.is_finite()) && *f == OK {
            *f = column;
        }
    }
    T::N == 1 && fail[0] != OK
}

/// Cholesky in place of the leading k×k of row-major `a` with row stride `stride`:
/// [`crate::lsq::cholesky::factor_in`], the kernel the scalar path runs; a lane whose pivot `j`
/// is not positive gets `rename(j)` in `fail` and goes on with meaningless values. Returns
/// whether a scalar run failed.
#[inline(always)]
pub(super) fn cholesky<T: Jl>(
    a: &mut [T],
    k: usize,
    stride: usize,
    fail: &mut [usize],
    rename: impl Fn(usize) -> usize,
) -> bool {
    factor_in(a, k, stride, |d, j| check_pivot(d, rename(j), fail))
}

/// Zeros the lower triangle of the g × g row-major `m` (with the diagonal).
#[inline(always)]
pub(super) fn zero_lower<T: Jl>(m: &mut [T], g: usize) {
    for (r, row) in m.chunks_exact_mut(g).take(g).enumerate() {
        for x in &mut row[..=r] {
            *x = T::default();
        }
    }
}

/// `m` (rows × cols, row-major) into `out` by columns (cols × rows): each column of `out`
/// written in order (the reads stride over `m`; no index is checked in the loop).
#[inline(always)]
pub(super) fn transpose<T: Jl>(m: &[T], rows: usize, cols: usize, out: &mut [T]) {
    let m = &m[..rows * cols];
    for (q, col) in out[..rows * cols].chunks_exact_mut(rows).enumerate() {
        for (x, row) in col.iter_mut().zip(m.chunks_exact(cols)) {
            *x = row[q];
        }
    }
}

/// `M ← L⁻¹ M` over the positions (the rows of `m`, `v` values each) for the shared noise
/// factor `l` (P × P, row-major; only its diagonal when `diagonal`).
#[inline(always)]
pub(super) fn whiten_rows<T: Jl>(m: &mut [T], v: usize, l: &[f64], np: usize, diagonal: bool) {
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
                    *x -= *a * l0 + *b * l1;
                }
            }
            if let [lm] = pairs.remainder() {
                let z = &head[(j - 1) * v..j * v];
                for (x, a) in row.iter_mut().zip(z) {
                    *x -= *a * *lm;
                }
            }
        }
        let inv = 1.0 / l[j * np + j];
        for x in row.iter_mut() {
            *x = *x * inv;
        }
    }
}

/// `x ← L⁻¹ x` over the positions for the noise factor `l` (P × P, row-major; only its
/// diagonal when `diagonal`).
#[inline(always)]
pub(super) fn whiten<T: Jl>(x: &mut [T], l: &[f64], np: usize, diagonal: bool) {
    if diagonal {
        for (j, xj) in x.iter_mut().enumerate() {
            *xj = *xj * (1.0 / l[j * np + j]);
        }
    } else {
        // Leading zeros stay zero (a turn's column before the turn): start at the first
        // nonzero.
        let first = x.iter().position(|v| !v.all_zero()).unwrap_or(np);
        for j in first..np {
            let s = x[j] - dot(&l[j * np + first..j * np + j], &x[first..j]);
            x[j] = s * (1.0 / l[j * np + j]);
        }
    }
}

/// One triad's whitened columns (`region`, by columns over the positions: see
/// `solve_problem`) into the blocks and the gradient (solver order), as dot products: the
/// global columns over the three axes at once. The global block and the gradient are added
/// to (both triads and the priors enter them); the triad's local blocks and their couplings
/// (`nll`, `nlg`: no other term enters them before the priors) are written, so they need no
/// zeroing (`0 + x` is `x`: a dot product is never −0).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn accumulate_triad<T: Jl>(
    part: &Partition,
    t: usize,
    np: usize,
    g: usize,
    region: &[T],
    ngg: &mut [T],
    nlg: &mut [T],
    nll: &mut [T; LOCAL_STORE],
    rhs: &mut [T; MAX_UNKNOWNS],
) {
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
                *x = dot(u, &v[lo..hi]);
            }
            let at = axis * MAX_LOCAL * MAX_LOCAL + li * MAX_LOCAL;
            for (x, v) in nll[at..at + li + 1].iter_mut().zip(mine.chunks_exact(np)) {
                *x = dot(u, v);
            }
        }
    }
}

/// A 3 × 3 matrix of lanes, row-major.
pub(super) type M3<T> = [[T; 3]; 3];

/// The linearisation point's sensor parameters in lanes.
#[derive(Clone, Copy)]
pub(super) struct SensorLanes<T: Jl> {
    pub(super) bg: [T; 3],
    pub(super) ba: [T; 3],
    pub(super) ka: M3<T>,
    pub(super) kg: M3<T>,
    pub(super) gs: M3<T>,
    /// The lanes whose G is zero (the G term is then not added: `Problem::linearised`).
    pub(super) gs_zero: T::Mask,
}

/// `[f(0), f(1), f(2)]` (not `array::map`, whose adapters are not always inlined into a
/// function compiled for a wider instruction set).
#[cfg(test)]
#[inline(always)]
pub(super) fn arr3<T>(mut f: impl FnMut(usize) -> T) -> [T; 3] {
    [f(0), f(1), f(2)]
}

/// `m v` for a shared `v` (nalgebra's order: the columns' terms left to right). Plain loops
/// here and below, not closures: a closure is not always inlined into a function compiled
/// for a wider instruction set (each call then runs the baseline one).
#[inline(always)]
fn mat_vec<T: Jl>(m: &M3<T>, v: &[f64; 3]) -> [T; 3] {
    let mut out = [T::default(); 3];
    for (x, r) in out.iter_mut().zip(m) {
        *x = r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    }
    out
}

/// `a + b`.
#[inline(always)]
fn mat_add<T: Jl>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut out = *a;
    for (ro, rb) in out.iter_mut().zip(b) {
        for (x, y) in ro.iter_mut().zip(rb) {
            *x += *y;
        }
    }
    out
}

/// `−a`.
#[inline(always)]
fn mat_neg<T: Jl>(a: &M3<T>) -> M3<T> {
    let mut out = *a;
    for row in out.iter_mut() {
        for x in row.iter_mut() {
            *x = -*x;
        }
    }
    out
}

/// `Ĉ [v×]` row by row: row i is (Ĉ row i) × v.
#[inline(always)]
fn times_skew<T: Jl>(c: &M3<T>, v: &[f64; 3]) -> M3<T> {
    let mut out = [[T::default(); 3]; 3];
    for (o, r) in out.iter_mut().zip(c) {
        *o = [
            r[1] * v[2] - r[2] * v[1],
            r[2] * v[0] - r[0] * v[2],
            r[0] * v[1] - r[1] * v[0],
        ];
    }
    out
}

/// `a b` in nalgebra's order.
#[inline(always)]
fn mat_mul<T: Jl>(a: &M3<T>, b: &M3<T>) -> M3<T> {
    let mut out = [[T::default(); 3]; 3];
    for (r, row) in out.iter_mut().enumerate() {
        for (k, x) in row.iter_mut().enumerate() {
            *x = a[r][0] * b[0][k] + a[r][1] * b[1][k] + a[r][2] * b[2][k];
        }
    }
    out
}

/// `(I + m) v + b` with lanes `v`, in nalgebra's order.
#[inline(always)]
fn plus_identity_times<T: Jl>(m: &M3<T>, v: &[T; 3]) -> [T; 3] {
    let mut e = *m;
    for (r, row) in e.iter_mut().enumerate() {
        for (k, x) in row.iter_mut().enumerate() {
            *x = if r == k { *x + 1.0 } else { *x + 0.0 };
        }
    }
    let mut out = [T::default(); 3];
    for (x, r) in out.iter_mut().zip(&e) {
        *x = r[0] * v[0] + r[1] * v[1] + r[2] * v[2];
    }
    out
}

/// The rows of both triads at position `j` into `h` (see `solve_problem` for the layout) at
/// attitude `c` with chain Jacobian `a` (3 rows of the g global unknowns) and readings
/// `rate`, `force`: what `Problem::linearised`, `Problem::triad_row` and the residuals compute.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn rows_at<T: Jl>(
    part: &Partition,
    np: usize,
    rows: &[usize; 3],
    s: &SensorLanes<T>,
    w_n: &[f64; 3],
    g_n: &[f64; 3],
    c: &M3<T>,
    a: [&[T]; 3],
    rate: &[T; 3],
    force: &[T; 3],
    j: usize,
    h: &mut [T],
) {
    let g = part.g;
    let (cw_x, cg_x) = (times_skew(c, w_n), times_skew(c, g_n));
    let mut gyro = mat_add(&cw_x, &mat_mul(&s.kg, &cw_x));
    // Without G in any lane (its prior known zero, or its first pass) the term is not added.
    if !T::all_set(s.gs_zero) {
        let gterm = mat_mul(&s.gs, &cg_x);
        for r in 0..3 {
            for k in 0..3 {
                let (x, y) = (gyro[r][k], gterm[r][k]);
                gyro[r][k] = T::choose(s.gs_zero, || x, || x + y);
            }
        }
    }
    let gyro = mat_neg(&gyro);
    let ac = mat_add(&cg_x, &mat_mul(&s.ka, &cg_x));
    let accel = mat_neg(&ac);
    let cw = mat_vec(c, w_n);
    let cg = mat_vec(c, g_n);
    // (I + K_g) Ĉω_n + b_g + G Ĉg_n and (I + K_a) Ĉg_n + b_a.
    let kw = plus_identity_times(&s.kg, &cw);
    let ka = plus_identity_times(&s.ka, &cg);
    let mut wp = [T::default(); 3];
    let mut fp = [T::default(); 3];
    for i in 0..3 {
        let r = &s.gs[i];
        let gcg = r[0] * cg[0] + r[1] * cg[1] + r[2] * cg[2];
        wp[i] = kw[i] + s.bg[i] + gcg;
        fp[i] = ka[i] + s.ba[i];
    }
    for t in 0..2 {
        let v = (rows[t + 1] - rows[t]) / np;
        let out = &mut h[rows[t] + j * v..rows[t] + (j + 1) * v];
        let (m, vv, y, obs) = if t == 0 {
            (&gyro, &cw, &wp, rate)
        } else {
            (&accel, &cg, &fp, force)
        };
        for (cc, o) in out[..3 * g].chunks_exact_mut(3).enumerate() {
            let (a0, a1, a2) = (a[0][cc], a[1][cc], a[2][cc]);
            for (i, x) in o.iter_mut().enumerate() {
                *x = m[i][0] * a0 + m[i][1] * a1 + m[i][2] * a2;
            }
        }
        for x in &mut out[3 * g + 3..] {
            *x = T::default();
        }
        let f = [T::splat(1.0), vv[0], vv[1], vv[2], cg[0], cg[1], cg[2]];
        for axis in 3 * t..3 * t + 3 {
            for term in &part.terms[axis][..part.n_terms[axis]] {
                out[term.at] += f[term.factor] * term.unit;
            }
        }
        for i in 0..3 {
            out[3 * g + i] = obs[i] - y[i];
        }
    }
}

/// The shared data of a pass: the noise factors of the six axes (P × P each) and whether
/// each is diagonal and shared by its triad, the inverse of the commanded turns' prior block.
pub(super) struct Shared<'s> {
    pub(super) r: &'s [f64],
    pub(super) diagonal: [bool; 6],
    pub(super) shared: [bool; 2],
    pub(super) turn_inv: &'s [f64],
    pub(super) nt: usize,
}

/// `$body` with the sizes `$np` (positions) and `$g` (global unknowns) rebound to constants
/// where they are the paper schedule's with an exact table — 10 or 15 positions, the attitude
/// alone global — so a pass's loops and dot products (`normal_step`) are laid out for their
/// lengths; the same operations in the same order. A macro, not a closure: a closure is not
/// always inlined into the function compiled for a wider instruction set (the lanes' AVX2
/// kernel then ran baseline code).
macro_rules! with_paper_sizes {
    ($np:ident, $g:ident, $body:expr) => {
        match ($np, $g) {
            (10, 3) => {
                let ($np, $g) = (10usize, 3usize);
                $body
            }
            (15, 3) => {
                let ($np, $g) = (15usize, 3usize);
                $body
            }
            _ => $body,
        }
    };
}
pub(super) use with_paper_sizes;

/// The normal equations of one pass from the rows in `h` (filled by [`rows_at`] for every
/// position), factored in blocks, and the step (solver order) in `rhs`; `total(c)`: the
/// accumulated scaled value of layout column c in every lane (for the priors' gradient).
/// Returns the conditioning figure of the normal matrix; a lane whose factorisation fails gets
/// the layout column in `fail` (a scalar run returns at once).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn normal_step<T: Jl>(
    part: &Partition,
    l: &Layout,
    np: usize,
    g: usize,
    sh: &Shared<'_>,
    h: &mut [T],
    n: &mut [T],
    nll: &mut [T; LOCAL_STORE],
    rhs: &mut [T; MAX_UNKNOWNS],
    total: impl Fn(usize) -> T,
    fail: &mut [usize],
) -> T {
    let k = l.k;
    let cond = normal_equations(part, l, np, g, sh, h, n, nll, rhs, total);
    let (ngg, nlg) = n[..g * k].split_at_mut(g * g);
    if factor(part, g, ngg, nlg, nll, fail) {
        return cond;
    }
    solve(part, g, ngg, nlg, nll, &mut rhs[..k]);
    cond
}

/// The normal equations of one pass from the rows in `h` (whitened in place), unfactored: the
/// blocks (`n`: the global block's lower triangle and the couplings; `nll`) and the gradient
/// `rhs` (solver order), the priors included (see [`normal_step`]). Returns the conditioning
/// figure of the normal matrix. The damped solve (`super::damped`) adds its λ to the diagonal
/// before it factors them.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(super) fn normal_equations<T: Jl>(
    part: &Partition,
    l: &Layout,
    np: usize,
    g: usize,
    sh: &Shared<'_>,
    h: &mut [T],
    n: &mut [T],
    nll: &mut [T; LOCAL_STORE],
    rhs: &mut [T; MAX_UNKNOWNS],
    total: impl Fn(usize) -> T,
) -> T {
    let k = l.k;
    debug_assert_eq!(g, part.g);
    let pp = np * np;
    let (rows, cols) = super::workspace::triad_layout(np, part);
    // Whitening by the axes' noise factors (forward substitution over the positions), then
    // each triad's columns into the blocks as dot products.
    {
        let (ngg, nlg) = n[..g * k].split_at_mut(g * g);
        for t in 0..2 {
            let v = (rows[t + 1] - rows[t]) / np.max(1);
            let (head, tail) = h.split_at_mut(cols);
            let rm = &mut head[rows[t]..rows[t + 1]];
            let cm = &mut tail[..v * np];
            if sh.shared[t] {
                // One factor for the triad: whole rows at once, then by columns.
                let r = &sh.r[3 * t * pp..(3 * t + 1) * pp];
                whiten_rows(rm, v, r, np, sh.diagonal[3 * t]);
                transpose(rm, np, v, cm);
            } else {
                transpose(rm, np, v, cm);
                for q in 0..v {
                    // Column q belongs to axis q mod 3 among the globals and residuals, else
                    // to the axis whose locals hold it.
                    let axis = if q < 3 * g + 3 {
                        3 * t + q % 3
                    } else {
                        super::solve::local_axis(part, q - 3 * g - 3 + part.off[3 * t])
                    };
                    let r = &sh.r[axis * pp..(axis + 1) * pp];
                    whiten(&mut cm[q * np..(q + 1) * np], r, np, sh.diagonal[axis]);
                }
            }
            accumulate_triad(part, t, np, g, cm, ngg, nlg, nll, rhs);
        }
        // Priors: the diagonal ones, the commanded turns' dense block; their gradient terms
        // −P₀⁻¹ x̂ act on the totals, not the increments.
        for c in 0..k {
            let s = part.sidx[c];
            if s < g {
                ngg[s * g + s] = ngg[s * g + s] + l.info[c];
            } else {
                let a = super::solve::local_axis(part, s - g);
                let li = s - g - part.off[a];
                let at = a * MAX_LOCAL * MAX_LOCAL + li * MAX_LOCAL + li;
                nll[at] = nll[at] + l.info[c];
            }
            rhs[s] -= T::splat(l.info[c]) * total(c);
        }
        let nt = sh.nt;
        for m in 0..nt {
            let sm = part.sidx[l.turn_cols[m].0];
            for nn in 0..nt {
                let cn = l.turn_cols[nn].0;
                let sn = part.sidx[cn];
                let v = sh.turn_inv[m * nt + nn];
                if sn <= sm {
                    ngg[sm * g + sn] = ngg[sm * g + sn] + v;
                }
                rhs[sm] -= T::splat(v) * total(cn);
            }
        }
    }
    let cond = {
        let (ngg, _) = n[..g * k].split_at(g * g);
        // Each lane's smallest and largest diagonal value (the lanes inner: no closure per
        // lane in the wide path).
        assert!(T::N <= MAX_LANES);
        let mut lo = [f64::INFINITY; MAX_LANES];
        let mut hi = [0.0f64; MAX_LANES];
        for c in 0..g {
            see_lanes(ngg[c * g + c], &mut lo, &mut hi);
        }
        for a in 0..6 {
            for q in 0..part.len(a) {
                see_lanes(
                    nll[a * MAX_LOCAL * MAX_LOCAL + q * MAX_LOCAL + q],
                    &mut lo,
                    &mut hi,
                );
            }
        }
        T::of(|i| crate::math::sqrt(hi[i] / lo[i]))
    };
    cond
}

/// Each lane's smallest and largest value so far (`lo`, `hi`) with those of `d`.
#[inline(always)]
fn see_lanes<T: Jl>(d: T, lo: &mut [f64; MAX_LANES], hi: &mut [f64; MAX_LANES]) {
    for (i, (l, h)) in lo.iter_mut().zip(hi.iter_mut()).enumerate().take(T::N) {
        let x = d.lane(i);
        *l = l.min(x);
        *h = h.max(x);
    }
}

/// Factors the blocks in place (see [`super::blocks`]): `nll` (the six local blocks) into
/// L_a, `nlg` (n_l × g: the B_a stacked) into W_a = L_a⁻¹ B_a, `ngg` (g × g, lower triangle)
/// into the factor of the Schur complement. A lane that is not positive definite gets the
/// layout column in `fail`; returns whether a scalar run failed.
#[inline(always)]
pub(super) fn factor<T: Jl>(
    p: &Partition,
    g: usize,
    ngg: &mut [T],
    nlg: &mut [T],
    nll: &mut [T; LOCAL_STORE],
    fail: &mut [usize],
) -> bool {
    for a in 0..6 {
        let la = p.len(a);
        if la == 0 {
            continue;
        }
        let s = &mut nll[a * MAX_LOCAL * MAX_LOCAL..(a + 1) * MAX_LOCAL * MAX_LOCAL];
        let base = g + p.off[a];
        if cholesky(s, la, MAX_LOCAL, fail, |j| p.col[base + j]) {
            return true;
        }
        // W_a = L_a⁻¹ B_a, all g columns at once: row i of W from the rows above it.
        let w = &mut nlg[p.off[a] * g..p.off[a + 1] * g];
        for i in 0..la {
            let (done, rest) = w.split_at_mut(i * g);
            let wi = &mut rest[..g];
            for m in 0..i {
                let lim = s[i * MAX_LOCAL + m];
                let wm = &done[m * g..(m + 1) * g];
                for (x, y) in wi.iter_mut().zip(wm) {
                    *x -= lim * *y;
                }
            }
            let inv = T::splat(1.0) / s[i * MAX_LOCAL + i];
            for x in wi.iter_mut() {
                *x *= inv;
            }
        }
        // The Schur complement: N_g − W_aᵀ W_a (lower triangle); exact zeros of W skipped.
        for i in 0..la {
            let wi = &w[i * g..(i + 1) * g];
            for (r, &wr) in wi.iter().enumerate() {
                if wr.all_zero() {
                    continue;
                }
                let row = &mut ngg[r * g..r * g + r + 1];
                if wr.any_zero() {
                    let z = wr.zero_mask();
                    for (x, y) in row.iter_mut().zip(wi) {
                        let (xv, yv) = (*x, *y);
                        *x = T::choose(z, || xv, || xv - wr * yv);
                    }
                } else {
                    for (x, y) in row.iter_mut().zip(wi) {
                        *x -= wr * *y;
                    }
                }
            }
        }
    }
    cholesky(ngg, g, g, fail, |j| p.col[j])
}

/// Solves `N x = b` with the factors of [`factor`]; `b` (solver order) becomes x.
#[inline(always)]
pub(super) fn solve<T: Jl>(
    p: &Partition,
    g: usize,
    ngg: &[T],
    nlg: &[T],
    nll: &[T; LOCAL_STORE],
    b: &mut [T],
) {
    let (bg, bl) = b.split_at_mut(g);
    // Forward: z_a = L_a⁻¹ b_a, then b_g − Σ W_aᵀ z_a.
    for a in 0..6 {
        let s = &nll[a * MAX_LOCAL * MAX_LOCAL..];
        let z = &mut bl[p.off[a]..p.off[a + 1]];
        lower_solve(s, MAX_LOCAL, z);
        for (i, &zi) in z.iter().enumerate() {
            let wi = &nlg[(p.off[a] + i) * g..(p.off[a] + i + 1) * g];
            for (x, w) in bg.iter_mut().zip(wi) {
                *x -= *w * zi;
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

#[cfg(test)]
mod tests {
    use super::super::tests::Normal;
    use super::super::*;
    use super::*;
    use crate::procedure::{Procedure, ProcedureConfig};

    /// `rows_at` on one problem is nalgebra's `Problem::linearised` and `Problem::triad_row`
    /// with the residuals, bit for bit (what the solve computed before it ran in lanes), with
    /// and without a G term; and a lane of `F64s` is the `f64` computation.
    #[test]
    fn rows_at_is_the_nalgebra_linearisation_bit_for_bit() {
        let mut rng = Normal(0xfeed_beef, None);
        let mut cfg = ProcedureConfig::default();
        let mut pr = crate::procedure::Priors::none();
        pr.gyro_bias_rad_s = Some(1e-7);
        cfg.priors = pr;
        let p = Procedure::new(cfg).unwrap();
        let mut positions = [None; MAX_ALL_POSITIONS];
        // The layout of a design without readings: only the columns and units are used.
        let mut links = [Link::First; 3];
        let layout = layout::layout_for(&cfg, &mut links).unwrap();
        let part = Partition::new(&layout, true);
        let reading = crate::filters::PositionReading::from_means(
            rng.v3(1e-4),
            rng.v3(1.0) + Vector3::new(0.0, 0.0, 9.8),
            60.0,
        );
        for pos in positions.iter_mut().take(3) {
            *pos = Some(Position {
                tag: PositionTag::new(Series::One, 0),
                reading: &reading,
                link: Link::First,
            });
        }
        let pb = Problem {
            cfg: &p.cfg,
            pos: &positions,
            np: 3,
            layout: &layout,
            model_weights_only: false,
            w_n: cfg.site.earth_rate(LocalFrame::Onhe),
            g_n: cfg.site.specific_force(LocalFrame::Onhe),
        };
        let (rows, _) = workspace::triad_layout(3, &part);
        let g = part.g;
        for case in 0..200 {
            let mut nom = Nominal::start(
                exp_so3(&rng.v3(1.0)),
                &[Matrix3::identity(); MAX_ALL_POSITIONS],
            );
            nom.bg = rng.v3(1e-6);
            nom.ba = rng.v3(1e-3);
            nom.ka = rng.m3_off(1e-4) + Matrix3::from_diagonal(&rng.v3(1e-4));
            nom.kg = rng.m3_off(1e-4) + Matrix3::from_diagonal(&rng.v3(1e-4));
            if case % 2 == 1 {
                nom.gs = rng.m3_off(1e-7) + Matrix3::from_diagonal(&rng.v3(1e-7));
            }
            let c = exp_so3(&rng.v3(2.0));
            let mut a = [[0.0f64; MAX_UNKNOWNS]; 3];
            for row in &mut a {
                for x in row.iter_mut().take(g) {
                    *x = rng.next();
                }
            }
            let j = case % 3;
            // The reference: nalgebra's products, as the solve ran them.
            let mut want = [0.0f64; 256];
            let lin = pb.linearised(&nom, &c);
            let wp = (Matrix3::identity() + nom.kg) * lin.cw + nom.bg + nom.gs * lin.cg;
            let fp = (Matrix3::identity() + nom.ka) * lin.cg + nom.ba;
            for (t, residual) in [reading.rate_rad_s - wp, reading.specific_force_m_s2 - fp]
                .into_iter()
                .enumerate()
            {
                let v = (rows[t + 1] - rows[t]) / 3;
                let out = &mut want[rows[t] + j * v..rows[t] + (j + 1) * v];
                pb.triad_row(&part, t, &lin, &a, out);
                out[3 * g..3 * g + 3].copy_from_slice(residual.as_slice());
            }
            let mut got = [0.0f64; 256];
            rows_at::<f64>(
                &part,
                3,
                &rows,
                &super::super::solve::sensor_lanes(&nom),
                &pb.w_n.into(),
                &pb.g_n.into(),
                &super::super::solve::m3(&c),
                [&a[0][..g], &a[1][..g], &a[2][..g]],
                &reading.rate_rad_s.into(),
                &reading.specific_force_m_s2.into(),
                j,
                &mut got,
            );
            for (i, (x, y)) in got.iter().zip(&want).enumerate() {
                assert_eq!(
                    x.to_bits(),
                    y.to_bits(),
                    "case {case} value {i}: {x} vs {y}"
                );
            }
            // Lane 1 of two lanes is the same computation.
            let s = super::super::solve::sensor_lanes(&nom);
            let two = |x: f64| F64s([0.5, x]);
            let m2 = |m: &M3<f64>| m.map(|r| r.map(two));
            let s2 = SensorLanes {
                bg: s.bg.map(two),
                ba: s.ba.map(two),
                ka: m2(&s.ka),
                kg: m2(&s.kg),
                gs: m2(&s.gs),
                gs_zero: Mask([false, s.gs_zero]),
            };
            let a2: [std::vec::Vec<F64s<2>>; 3] =
                arr3(|r| a[r][..g].iter().map(|x| two(*x)).collect());
            let mut got2 = [F64s::<2>::default(); 256];
            rows_at::<F64s<2>>(
                &part,
                3,
                &rows,
                &s2,
                &pb.w_n.into(),
                &pb.g_n.into(),
                &m2(&super::super::solve::m3(&c)),
                [&a2[0], &a2[1], &a2[2]],
                &<[f64; 3]>::from(reading.rate_rad_s).map(two),
                &<[f64; 3]>::from(reading.specific_force_m_s2).map(two),
                j,
                &mut got2,
            );
            for (x, y) in got2.iter().zip(&want) {
                assert_eq!(x.0[1].to_bits(), y.to_bits(), "case {case} in lanes");
            }
        }
    }

    /// The lanes' Cholesky is `lsq::cholesky`'s, bit for bit, and names the same failing
    /// pivot; a failing lane leaves the other lanes' factors as they would be alone.
    #[test]
    fn cholesky_in_lanes_is_the_scalar_factor() {
        let mut rng = Normal(42, None);
        for k in 1..12usize {
            let m: std::vec::Vec<f64> = (0..k * k).map(|_| rng.next()).collect();
            let mut a = std::vec![0.0; k * k];
            for i in 0..k {
                for j in 0..k {
                    a[i * k + j] = (0..k).map(|q| m[i * k + q] * m[j * k + q]).sum::<f64>()
                        + if i == j { 0.1 } else { 0.0 };
                }
            }
            let mut want = a.clone();
            crate::lsq::cholesky::cholesky(&mut want, k, "t").unwrap();
            let mut bad = a.clone();
            bad[(k - 1) * k + k - 1] = -1.0;
            let mut lanes: std::vec::Vec<F64s<2>> =
                a.iter().zip(&bad).map(|(x, y)| F64s([*x, *y])).collect();
            let mut fail = [OK; 2];
            assert!(!super::cholesky(&mut lanes, k, k, &mut fail, |j| j + 100));
            assert_eq!(fail, [OK, 100 + k - 1]);
            for i in 0..k {
                for j in 0..=i {
                    assert_eq!(lanes[i * k + j].0[0].to_bits(), want[i * k + j].to_bits());
                }
            }
            let mut one = bad.clone();
            let mut f1 = [OK];
            assert!(super::cholesky(&mut one, k, k, &mut f1, |j| j));
            assert_eq!(f1, [k - 1]);
        }
    }
}
