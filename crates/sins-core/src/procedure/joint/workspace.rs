//! The caller-owned scratch of the joint solve ([`JointWorkspace`]) and the fixed-size buffers
//! on the stack for the problems that fit them.

use super::*;

/// Scratch of the solve, for P positions, K unknowns of which g are global and n_l local
/// ([`blocks::Partition`]): `n` ≥ g·K (row-major: the global block g × g, then the locals'
/// couplings n_l × g), `h` ≥ max(P·(6g + 6 + n_l), g²) (the rows and residuals of each
/// triad by columns over the positions, whitened in place; after the last pass, L_g⁻¹),
/// `r` ≥ 6P² (the noise factors of the six axes).
pub(crate) struct Scratch<'s> {
    pub n: &'s mut [f64],
    pub h: &'s mut [f64],
    pub r: &'s mut [f64],
}

impl Scratch<'_> {
    /// Whether it holds the problem of `np` positions and partition `part`.
    pub(super) fn fits(&self, np: usize, part: &Partition) -> bool {
        fits([self.n.len(), self.h.len(), self.r.len()], np, part)
    }
}

/// Whether buffers of `[n, h, r]` values hold the problem.
pub(super) fn fits([n, h, r]: [usize; 3], np: usize, part: &Partition) -> bool {
    let (g, k) = (part.g, part.g + part.nl);
    let (rows, cols) = triad_layout(np, part);
    // One triad's values by columns after the rows.
    let by_cols = (rows[1] - rows[0]).max(rows[2] - rows[1]);
    np <= MAX_FIXED_POSITIONS && n >= g * k && h >= (cols + by_cols).max(g * g) && r >= 6 * np * np
}

/// Where the triads' rows go in `h`: triad t's P rows in `rows[t]..rows[t + 1]`, the
/// columns of one triad from the second value on.
pub(super) fn triad_layout(np: usize, part: &Partition) -> ([usize; 3], usize) {
    let mut rows = [0usize; 3];
    for t in 0..2 {
        let locals = part.off[3 * t + 3] - part.off[3 * t];
        rows[t + 1] = rows[t] + np * (3 * part.g + 3 + locals);
    }
    (rows, rows[2])
}

/// Fixed-size buffers of a [`Scratch`].
pub(super) struct Buffers<const N: usize, const H: usize, const R: usize> {
    pub(super) n: [f64; N],
    pub(super) h: [f64; H],
    pub(super) r: [f64; R],
}

impl<const N: usize, const H: usize, const R: usize> Buffers<N, H, R> {
    pub(super) const SIZES: [usize; 3] = [N, H, R];

    pub(super) const fn new() -> Self {
        Buffers {
            n: [0.0; N],
            h: [0.0; H],
            r: [0.0; R],
        }
    }

    pub(super) fn scratch(&mut self) -> Scratch<'_> {
        Scratch {
            n: &mut self.n,
            h: &mut self.h,
            r: &mut self.r,
        }
    }
}

/// The buffers of a [`JointWorkspace`]: any problem of the fixed-size path.
pub(super) type FullBuffers = Buffers<
    { MAX_UNKNOWNS * MAX_UNKNOWNS },
    FULL_H,
    { 6 * MAX_FIXED_POSITIONS * MAX_FIXED_POSITIONS },
>;

/// `h` of any problem of the fixed-size path: P·(2·(3g + 3) + n_l) rows and one triad's
/// P·(3g + 3 + 3·7) by columns, with g + n_l ≤ K (largest at g = K).
pub(super) const FULL_H: usize = MAX_FIXED_POSITIONS * (9 * MAX_UNKNOWNS + 6 + 3 + 21);

/// Buffers for the common problems, which [`crate::procedure::Procedure::finish`] puts on its
/// stack (zeroing the full workspace would cost a good part of the solve): commanded turns in
/// two series (26 kB), and in three (44 kB).
pub(super) type SmallBuffers = Buffers<640, 2048, 600>;
pub(super) type MediumBuffers = Buffers<1024, 3072, 1350>;

/// The fixed-size scratch of the allocation-free path (about 150 kB):
/// [`crate::procedure::Procedure::finish_in`] takes one the caller owns (reuse one across
/// runs); [`crate::procedure::Procedure::finish`] keeps a smaller one on its stack when the
/// problem fits it, else one of these.
pub struct JointWorkspace(FullBuffers);

impl Default for JointWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl core::fmt::Debug for JointWorkspace {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("JointWorkspace")
    }
}

impl JointWorkspace {
    /// A zeroed workspace.
    pub const fn new() -> Self {
        JointWorkspace(Buffers::new())
    }

    pub(crate) fn scratch(&mut self) -> Scratch<'_> {
        self.0.scratch()
    }
}
