//! The caller-owned scratch of the joint solve ([`JointWorkspace`]) and the fixed-size buffers
//! on the stack for the problems that fit them.

use super::solve::{turn_block_inverse, MAX_TURN_COLS};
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
    /// What the noise factors in `r` were computed for (a workspace's: they are kept between
    /// solves), or None (buffers on the stack: computed every time).
    pub key: Option<&'s mut NoiseKey>,
    /// The inverse of the commanded turns' prior block of the last solve and what it was
    /// computed for (a workspace's), or None (computed every time).
    pub turn: Option<&'s mut TurnCache>,
}

/// The inverse of the commanded turns' prior block ([`super::solve::turn_block_inverse`]) and
/// what it depends on: the table's prior and each turn column's axis, angle and unit. The same
/// for every trial of a schedule: kept, not recomputed.
#[derive(Clone, Copy)]
pub(crate) struct TurnCache {
    /// None: nothing valid is stored.
    table: Option<TablePrior>,
    /// Each turn column's axis, angle and unit (bit patterns).
    cols: [(PlatformAxis, u64, u64); MAX_TURN_COLS],
    t: usize,
    pub(super) inv: [f64; MAX_TURN_COLS * MAX_TURN_COLS],
}

impl TurnCache {
    /// Nothing stored.
    pub(super) const NONE: TurnCache = TurnCache {
        table: None,
        cols: [(PlatformAxis::Z, 0, 0); MAX_TURN_COLS],
        t: 0,
        inv: [0.0; MAX_TURN_COLS * MAX_TURN_COLS],
    };

    /// The inverse for `cfg` and layout `l` in `inv` (computed unless it is stored); returns
    /// the number of turn columns.
    pub(super) fn get(
        &mut self,
        cfg: &ProcedureConfig,
        l: &Layout,
    ) -> Result<usize, ProcedureError> {
        let table = cfg.priors.table.unwrap_or(TablePrior::EXACT);
        let t = l.n_turn_cols;
        let col = |m: usize| {
            let (c, axis, angle) = l.turn_cols[m];
            (axis, angle.to_bits(), l.unit[c].to_bits())
        };
        if self.table == Some(table) && self.t == t && (0..t).all(|m| self.cols[m] == col(m)) {
            return Ok(t);
        }
        // Invalid until the inverse is complete (an error leaves it half written).
        self.table = None;
        let t = turn_block_inverse(cfg, l, &mut self.inv)?;
        for m in 0..t {
            self.cols[m] = col(m);
        }
        self.t = t;
        self.table = Some(table);
        Ok(t)
    }
}

/// Everything the noise factors of the readings depend on when each triad's white noise
/// comes from the model (not from the readings' standard errors): the noise model, the floors
/// and quanta, and the averaging intervals of the positions. Equal keys, the same factors:
/// every trial of a schedule shares them.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NoiseKey {
    /// None: nothing valid is stored.
    noise: Option<(TriadNoise, TriadNoise)>,
    weights_only: bool,
    np: usize,
    /// Floors and quanta, bit patterns.
    floors: [u64; 4],
    /// Each position's (t_start, t_end, duration), bit patterns.
    times: [[u64; 3]; MAX_FIXED_POSITIONS],
    pub(super) diagonal: [bool; 6],
    pub(super) shared: [bool; 2],
}

impl NoiseKey {
    /// No factors stored.
    pub(super) const NONE: NoiseKey = NoiseKey {
        noise: None,
        weights_only: false,
        np: 0,
        floors: [0; 4],
        times: [[0; 3]; MAX_FIXED_POSITIONS],
        diagonal: [false; 6],
        shared: [false; 2],
    };

    /// The key of the problem's noise factors, when they depend on the key's data alone (both
    /// triads' white noise from the model, and a problem of the fixed-size path).
    pub(super) fn of(pb: &Problem<'_, '_>) -> Option<NoiseKey> {
        let cfg = pb.cfg;
        let model = |tn: &TriadNoise| tn.white_density > 0.0 || pb.model_weights_only;
        if !(model(&cfg.noise.gyro) && model(&cfg.noise.accel)) || pb.np > MAX_FIXED_POSITIONS {
            return None;
        }
        let mut times = [[0u64; 3]; MAX_FIXED_POSITIONS];
        for (j, t) in times.iter_mut().enumerate().take(pb.np) {
            let r = pb.position(j).reading;
            *t = [
                r.t_start_s.to_bits(),
                r.t_end_s.to_bits(),
                r.duration_s.to_bits(),
            ];
        }
        Some(NoiseKey {
            noise: Some((cfg.noise.gyro, cfg.noise.accel)),
            weights_only: pb.model_weights_only,
            np: pb.np,
            floors: [
                cfg.gyro_floor_rad_s.to_bits(),
                cfg.accel_floor_m_s2.to_bits(),
                cfg.gyro_quantization_rad.to_bits(),
                cfg.accel_quantization_m_s.to_bits(),
            ],
            times,
            ..NoiseKey::NONE
        })
    }

    /// Whether `other` (a key of [`NoiseKey::of`]) names the factors stored under this one.
    pub(super) fn same(&self, other: &NoiseKey) -> bool {
        self.noise.is_some()
            && self.noise == other.noise
            && self.weights_only == other.weights_only
            && self.np == other.np
            && self.floors == other.floors
            && self.times[..self.np] == other.times[..other.np]
    }

    /// This key with the factors' structure it names.
    pub(super) fn with_factors(self, diagonal: [bool; 6], shared: [bool; 2]) -> NoiseKey {
        NoiseKey {
            diagonal,
            shared,
            ..self
        }
    }

    /// Forgets the stored factors.
    pub(super) fn invalidate(&mut self) {
        self.noise = None;
    }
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
            key: None,
            turn: None,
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

/// The fixed-size scratch of the allocation-free path (about 150 kB), with the readings' noise
/// factors of its last solve (the same for every trial of a schedule: kept, not recomputed):
/// [`crate::procedure::Procedure::finish_in`] takes one the caller owns (reuse one across
/// runs); [`crate::procedure::Procedure::finish`] keeps a smaller one on its stack when the
/// problem fits it, else one of these. The inverse of the commanded turns' prior block is kept
/// the same way.
pub struct JointWorkspace(FullBuffers, NoiseKey, TurnCache);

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
        JointWorkspace(Buffers::new(), NoiseKey::NONE, TurnCache::NONE)
    }

    pub(crate) fn scratch(&mut self) -> Scratch<'_> {
        Scratch {
            key: Some(&mut self.1),
            turn: Some(&mut self.2),
            ..self.0.scratch()
        }
    }
}
