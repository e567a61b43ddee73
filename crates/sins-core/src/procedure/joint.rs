//! The `Joint` observation model (the default): one weighted least-squares / MAP problem over
//! every position of every series, in which the attitude at each position is the initial
//! attitude carried through the turns.
//!
//! # Unknowns
//! In units of their prior σ (or, where the prior is flat, of their expected size):
//! - Φ₀ (3): the error of the two-vector attitude Ĉ₀ at series 1 position 0, `C₀ = Ĉ₀(I + [Φ₀×])`;
//! - b_g, b_a (3 + 3): gyro and accelerometer biases \[rad/s, m/s²\];
//! - k_a = K_a − I (9): accelerometer scale factors (diagonal) and misalignments;
//! - k_g = K_g − I (9): gyro scale factors and misalignments;
//! - G (9): gyro g-sensitivity, `ω̃ = K_g ω + b_g + G f`;
//! - per link between consecutive positions: the angle error ε of a commanded turn (1, when the
//!   table is not exact), the noise ν of a gyro-measured turn (3, ARW·√T and the quantum), or a
//!   free attitude Ψ (3) where nothing ties a position to the previous one.
//!
//! A parameter whose prior is `Some(0)` is not an unknown (known zero).
//!
//! # Observations
//! With `Ĉ_p` the attitude predicted at position p and `Φ_p = A_p x` its error (linear in the
//! unknowns through the chain below), the mean readings of position p are (eqs. 3 and 9 with
//! the whole error model):
//!
//! ```text
//! ω̃_p = K_g C_p ω_n + b_g + G C_p g_n     C_p = Ĉ_p (I + [Φ_p×])
//! f̃_p = K_a C_p g_n + b_a
//! ```
//!
//! and the chain (eq. 5 generalised):
//!
//! ```text
//! commanded turn by α about a (sensor axes a_s = Q a):  Ĉ_p = Q ΔC(α + ε̂) Qᵀ Ĉ_{p−1},
//!                                                       Φ_p = Φ_{p−1} − ε Ĉ_{p−1}ᵀ a_s
//! measured turn G̃, T (filters::MeasuredTurn):          Ĉ_p = G̃ exp([ê×]) Ĉ_{p−1} exp([ω_n×]T),
//!                                                       Φ_p = Eᵀ(Φ_{p−1} + Ĉ_{p−1}ᵀ δe),
//!                                                       e = M b_g + Σ W_j k_g,·j + Σ V_j G·j + ν
//! free:                                                 Ĉ_p = two-vector(p) exp([Ψ̂×]), Φ_p = Ψ
//! ```
//!
//! # Weights
//! The readings of one sensor axis over all positions have the covariance
//! `R = diag(white) + slow`: white noise `N²/T` (or the reading's standard error when no
//! density is given) plus the floors and the quantization `LSB²/(6T²)`, correlated between
//! positions whose averaging intervals overlap; the Gauss–Markov and random-walk terms as the
//! exact covariance of their interval means ([`TriadNoise::slow_covariance`]). Each axis is
//! whitened by the Cholesky factor of its R. The priors enter as pseudo-observations
//! (the commanded turns' block is dense: encoder errors correlate consecutive turns on an axis,
//! a scale error all of them).
//!
//! # Solution
//! Gauss–Newton on the normal equations in scaled units, `N = Hᵀ R⁻¹ H + P₀⁻¹`, assembled and
//! factored (Cholesky) at every pass's linearisation point; it stops after a pass whose step is
//! below 10⁻⁵ of every unknown's unit (from the second pass on), or after
//! `ProcedureConfig::iterations`. The covariance is `N⁻¹` at the last point: with the noise
//! model of the data it is the Cramér–Rao bound of the linearised model.
//!
//! The solve uses the problem's structure ([`blocks`]): a sensor axis's own parameters enter
//! only that axis's readings, so N is block-arrowhead and their blocks are eliminated by a
//! Schur complement onto the attitude and turn unknowns; the chain's Jacobian is carried over
//! those global unknowns only; each triad's rows are whitened together when its three axes
//! share one noise covariance (white noise from the model), and enter N as dot products over
//! the positions. The dense solve it replaced is kept as the tests' reference
//! (`joint::reference`, agreement to 10⁻⁹ on random designs).
//!
//! # Bias definition
//! `b_g`, `b_a` are the constant (turn-on) biases; the Gauss–Markov and random-walk terms are
//! zero-mean noise around them (the random walk from 0 at the start of the first reading).

mod blocks;
#[cfg(test)]
mod reference;

use nalgebra::{Matrix3, Vector3};

use blocks::{Partition, LOCAL_STORE, MAX_LOCAL};

use super::priors::{Priors, TriadNoise};
use super::{
    Bound, Estimate, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
    SeriesDiagnostics, TurnSource, MAX_POSITIONS,
};
use crate::attitude::{exp_so3, log_so3, skew, Attitude, AttitudeError, Euler};
use crate::filters::{MeasuredTurn, PositionReading};
use crate::frame::LocalFrame;
use crate::lsq::LsqError;
use crate::math;
use crate::platform::PlatformAxis;
use crate::units::{DEG_PER_HOUR, G0};

/// The most unknowns of the fixed-size (allocation-free) path: 36 sensor and attitude
/// parameters and the links of the paper's schedule with series 3 and measured turns (14 × 3).
pub const MAX_UNKNOWNS: usize = 80;
/// The most positions of the fixed-size path (three series of five positions).
pub const MAX_FIXED_POSITIONS: usize = 15;
/// The most positions of any procedure (three series of [`MAX_POSITIONS`]).
pub const MAX_ALL_POSITIONS: usize = 3 * MAX_POSITIONS;

// Slots of the sensor and attitude parameters.
const PHI0: usize = 0;
const BG: usize = 3;
const BA: usize = 6;
const KA: usize = 9;
const KG: usize = 18;
const GS: usize = 27;
const N_SLOTS: usize = 36;

/// Information of a flat prior, in units of the parameter's expected size: a vanishing
/// regularisation (σ = 10³ × the expected size) that only decides directions the data leave
/// free (where it acts as the minimum-norm choice).
const FLAT_INFO: f64 = 1e-6;

/// Expected sizes of the parameters without a [`super::ParameterScales`] field, for flat priors.
const GYRO_SCALE_UNIT: f64 = 1e-5;
const MISALIGNMENT_UNIT_RAD: f64 = 1e-5;
const G_SENSITIVITY_UNIT: f64 = 0.01 * DEG_PER_HOUR / G0;

/// How position p's attitude follows from position p − 1.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Link<'a> {
    /// The first position.
    First,
    /// A commanded turn by `angle_rad` about platform axis `axis`; `col` its angle error's
    /// column (None: the table is exact for it).
    Commanded {
        axis: PlatformAxis,
        angle_rad: f64,
        col: Option<usize>,
    },
    /// A gyro-measured turn; `col` the first of its three noise columns (None: exact).
    Measured {
        turn: &'a MeasuredTurn,
        col: Option<usize>,
        /// The commanded turn it is fused with (platform axis, angle), when the table's
        /// accuracy is stated.
        commanded: Option<(PlatformAxis, f64)>,
    },
    /// Nothing ties the position to the previous one: a free attitude (three columns).
    Free { col: usize },
}

/// One position of the problem: its reading and how it is reached.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Position<'a> {
    pub tag: PositionTag,
    pub reading: &'a PositionReading,
    pub link: Link<'a>,
}

/// The layout of the unknowns: which slots are estimated, their columns and units.
#[derive(Debug, Clone)]
pub(crate) struct Layout {
    /// Column of each slot (None: known zero).
    pub slot_col: [Option<usize>; N_SLOTS],
    /// Unknowns in all.
    pub k: usize,
    /// SI per scaled unit of every column.
    pub unit: [f64; MAX_UNKNOWNS],
    /// Prior information (scaled) of every column that has a diagonal prior (0 for the
    /// commanded-turn block, which is dense).
    pub info: [f64; MAX_UNKNOWNS],
    /// Whether the column's prior is flat (for the observability and the bound).
    pub flat: [bool; MAX_UNKNOWNS],
    /// The commanded-turn columns, in order, with their platform axis and angle.
    pub turn_cols: [(usize, PlatformAxis, f64); MAX_ALL_POSITIONS],
    pub n_turn_cols: usize,
}

fn slot_prior(pr: &Priors, slot: usize) -> Option<f64> {
    let off = |i: usize| i % 3 != i / 3 % 3; // i = 3·row + col within a 9-block
    match slot {
        PHI0..=2 => None,
        BG..=5 => pr.gyro_bias_rad_s,
        BA..=8 => pr.accel_bias_m_s2,
        KA..=17 => {
            if off(slot - KA) {
                pr.accel_misalignment_rad
            } else {
                pr.accel_scale
            }
        }
        KG..=26 => {
            if off(slot - KG) {
                pr.gyro_misalignment_rad
            } else {
                pr.gyro_scale
            }
        }
        _ => pr.gyro_g_sensitivity_rad_s_per_m_s2,
    }
}

fn slot_unit(cfg: &ProcedureConfig, slot: usize) -> f64 {
    let s = &cfg.scales;
    let off = |i: usize| i % 3 != i / 3 % 3;
    match slot {
        PHI0..=2 => s.attitude_rad,
        BG..=5 => s.gyro_bias_rad_s,
        BA..=8 => s.accel_bias_m_s2,
        KA..=17 => {
            if off(slot - KA) {
                MISALIGNMENT_UNIT_RAD
            } else {
                s.accel_scale
            }
        }
        KG..=26 => {
            if off(slot - KG) {
                MISALIGNMENT_UNIT_RAD
            } else {
                GYRO_SCALE_UNIT
            }
        }
        _ => G_SENSITIVITY_UNIT,
    }
}

/// σ² of a measured turn's noise per axis: ARW over its duration and the quantum at each end.
fn measured_turn_var(cfg: &ProcedureConfig, t: &MeasuredTurn) -> f64 {
    let n = cfg.noise.gyro.white_density;
    let q = cfg.gyro_quantization_rad;
    n * n * t.duration_s.max(0.0) + q * q / 6.0
}

/// The positions of the procedure in feeding order with their links, and the layout.
pub(crate) fn build<'a>(
    p: &'a Procedure,
    positions: &mut [Option<Position<'a>>; MAX_ALL_POSITIONS],
) -> Result<(usize, Layout), ProcedureError> {
    let cfg = &p.cfg;
    let mut links = [Link::First; MAX_ALL_POSITIONS];
    let mut tags = [PositionTag::new(Series::One, 0); MAX_ALL_POSITIONS];
    let mut readings: [Option<&PositionReading>; MAX_ALL_POSITIONS] = [None; MAX_ALL_POSITIONS];
    let mut np = 0;
    for s in p.series_run() {
        let d = &p.data[s.index()];
        let turns = cfg.turns_in(s);
        for i in 0..=turns.n_turns {
            let tag = PositionTag::new(s, i);
            let measured = match (cfg.turns, d.turns[i].as_ref()) {
                (TurnSource::Measured, Some(t)) if np > 0 => Some(t),
                _ => None,
            };
            let commanded = if i > 0 {
                Some((s.turn_axis(), turns.delta_rad))
            } else if np > 0 {
                cfg.reposition[s.index() - 1].map(|r| (r.axis, r.angle_rad))
            } else {
                None
            };
            links[np] = if np == 0 {
                Link::First
            } else if let Some(t) = measured {
                Link::Measured {
                    turn: t,
                    col: None,
                    // Fused with the commanded turn when the table's accuracy is stated.
                    commanded: commanded.filter(|_| cfg.priors.table.is_some()),
                }
            } else if i > 0 {
                Link::Commanded {
                    axis: s.turn_axis(),
                    angle_rad: turns.delta_rad,
                    col: None,
                }
            } else {
                match cfg.reposition[s.index() - 1] {
                    Some(r) => Link::Commanded {
                        axis: r.axis,
                        angle_rad: r.angle_rad,
                        col: None,
                    },
                    None => Link::Free { col: 0 },
                }
            };
            tags[np] = tag;
            readings[np] = Some(&d.readings[i]);
            np += 1;
        }
    }
    let layout = layout_for(cfg, &mut links[..np])?;
    for j in 0..np {
        if let Some(r) = readings[j] {
            positions[j] = Some(Position {
                tag: tags[j],
                reading: r,
                link: links[j],
            });
        }
    }
    Ok((np, layout))
}

/// Assigns the columns: the estimated slots first, then the links' unknowns.
pub(crate) fn layout_for(
    cfg: &ProcedureConfig,
    links: &mut [Link<'_>],
) -> Result<Layout, ProcedureError> {
    let mut l = Layout {
        slot_col: [None; N_SLOTS],
        k: 0,
        unit: [0.0; MAX_UNKNOWNS],
        info: [0.0; MAX_UNKNOWNS],
        flat: [false; MAX_UNKNOWNS],
        turn_cols: [(0, PlatformAxis::Z, 0.0); MAX_ALL_POSITIONS],
        n_turn_cols: 0,
    };
    let too_many = |needed: usize| ProcedureError::TooManyUnknowns {
        needed,
        max: MAX_UNKNOWNS,
    };
    let push = |l: &mut Layout, unit: f64, prior: Option<f64>| -> Result<usize, usize> {
        if l.k >= MAX_UNKNOWNS {
            return Err(l.k + 1);
        }
        let c = l.k;
        match prior {
            Some(s) => {
                l.unit[c] = s;
                l.info[c] = 1.0;
            }
            None => {
                l.unit[c] = unit;
                l.info[c] = FLAT_INFO;
                l.flat[c] = true;
            }
        }
        l.k += 1;
        Ok(c)
    };
    for slot in 0..N_SLOTS {
        let prior = slot_prior(&cfg.priors, slot);
        if prior == Some(0.0) {
            continue;
        }
        l.slot_col[slot] = Some(push(&mut l, slot_unit(cfg, slot), prior).map_err(too_many)?);
    }
    let t = &cfg.priors.table.unwrap_or(super::TablePrior::EXACT);
    for link in links.iter_mut() {
        match link {
            Link::First => {}
            Link::Commanded {
                axis,
                angle_rad,
                col,
            } => {
                // A turn commanded as 0 does not move; an exact table makes every turn exact.
                if *angle_rad != 0.0 && !t.is_exact() {
                    // The unit: the marginal σ (first turn on the axis: one encoder stop).
                    let s2 = t.per_turn_rad * t.per_turn_rad
                        + 2.0 * t.encoder_rad * t.encoder_rad
                        + (t.scale * *angle_rad) * (t.scale * *angle_rad);
                    let c = push(&mut l, math::sqrt(s2), Some(math::sqrt(s2))).map_err(too_many)?;
                    // The dense block is added separately.
                    l.info[c] = 0.0;
                    l.turn_cols[l.n_turn_cols] = (c, *axis, *angle_rad);
                    l.n_turn_cols += 1;
                    *col = Some(c);
                }
            }
            Link::Measured { turn, col, .. } => {
                let v = measured_turn_var(cfg, turn);
                if v > 0.0 {
                    let s = math::sqrt(v);
                    let c = push(&mut l, s, Some(s)).map_err(too_many)?;
                    push(&mut l, s, Some(s)).map_err(too_many)?;
                    push(&mut l, s, Some(s)).map_err(too_many)?;
                    *col = Some(c);
                }
            }
            Link::Free { col } => {
                let c = push(&mut l, cfg.scales.attitude_rad, None).map_err(too_many)?;
                push(&mut l, cfg.scales.attitude_rad, None).map_err(too_many)?;
                push(&mut l, cfg.scales.attitude_rad, None).map_err(too_many)?;
                *col = c;
            }
        }
    }
    Ok(l)
}

/// The prior covariance of two commanded turns' angle errors (m before n in the schedule) in
/// the rig's table model: per-turn (independent), encoder (the stop between consecutive turns
/// of one axis is shared), scale (common to all turns).
fn turn_prior_cov(t: &super::TablePrior, l: &Layout, m: usize, n: usize) -> f64 {
    let (_, am, gm) = l.turn_cols[m];
    let (_, an, gn) = l.turn_cols[n];
    let mut c = t.scale * t.scale * gm * gn;
    let e2 = t.encoder_rad * t.encoder_rad;
    if m == n {
        // The first turn on an axis starts from the exact initial stop.
        let first = (0..m).all(|j| l.turn_cols[j].1 != am);
        c += t.per_turn_rad * t.per_turn_rad + if first { e2 } else { 2.0 * e2 };
    } else if am == an {
        // Consecutive turns of the same axis share the stop between them.
        let (lo, hi) = if m < n { (m, n) } else { (n, m) };
        if (lo + 1..hi).all(|j| l.turn_cols[j].1 != am) {
            c -= e2;
        }
    }
    c
}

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
    fn fits(&self, np: usize, part: &Partition) -> bool {
        fits([self.n.len(), self.h.len(), self.r.len()], np, part)
    }
}

/// Whether buffers of `[n, h, r]` values hold the problem.
fn fits([n, h, r]: [usize; 3], np: usize, part: &Partition) -> bool {
    let (g, k) = (part.g, part.g + part.nl);
    let (rows, cols) = triad_layout(np, part);
    // One triad's values by columns after the rows.
    let by_cols = (rows[1] - rows[0]).max(rows[2] - rows[1]);
    np <= MAX_FIXED_POSITIONS && n >= g * k && h >= (cols + by_cols).max(g * g) && r >= 6 * np * np
}

/// Where the triads' rows go in `h`: triad t's P rows in `rows[t]..rows[t + 1]`, the
/// columns of one triad from the second value on.
fn triad_layout(np: usize, part: &Partition) -> ([usize; 3], usize) {
    let mut rows = [0usize; 3];
    for t in 0..2 {
        let locals = part.off[3 * t + 3] - part.off[3 * t];
        rows[t + 1] = rows[t] + np * (3 * part.g + 3 + locals);
    }
    (rows, rows[2])
}

/// `m` (rows × cols, row-major) into `out` by columns (cols × rows).
fn transpose(m: &[f64], rows: usize, cols: usize, out: &mut [f64]) {
    for (j, row) in m.chunks_exact(cols).take(rows).enumerate() {
        for (q, &x) in row.iter().enumerate() {
            out[q * rows + j] = x;
        }
    }
}

/// `M ← L⁻¹ M` over the positions (the rows of `m`, `v` values each) for the noise factor `l`
/// (P × P, row-major; only its diagonal when `diagonal`).
#[inline(never)]
fn whiten_rows(m: &mut [f64], v: usize, l: &[f64], np: usize, diagonal: bool) {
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

/// Fixed-size buffers of a [`Scratch`].
struct Buffers<const N: usize, const H: usize, const R: usize> {
    n: [f64; N],
    h: [f64; H],
    r: [f64; R],
}

impl<const N: usize, const H: usize, const R: usize> Buffers<N, H, R> {
    const SIZES: [usize; 3] = [N, H, R];

    const fn new() -> Self {
        Buffers {
            n: [0.0; N],
            h: [0.0; H],
            r: [0.0; R],
        }
    }

    fn scratch(&mut self) -> Scratch<'_> {
        Scratch {
            n: &mut self.n,
            h: &mut self.h,
            r: &mut self.r,
        }
    }
}

/// The buffers of a [`JointWorkspace`]: any problem of the fixed-size path.
type FullBuffers = Buffers<
    { MAX_UNKNOWNS * MAX_UNKNOWNS },
    FULL_H,
    { 6 * MAX_FIXED_POSITIONS * MAX_FIXED_POSITIONS },
>;

/// `h` of any problem of the fixed-size path: P·(2·(3g + 3) + n_l) rows and one triad's
/// P·(3g + 3 + 3·7) by columns, with g + n_l ≤ K (largest at g = K).
const FULL_H: usize = MAX_FIXED_POSITIONS * (9 * MAX_UNKNOWNS + 6 + 3 + 21);

/// Buffers for the common problems, which [`crate::procedure::Procedure::finish`] puts on its
/// stack (zeroing the full workspace would cost a good part of the solve): commanded turns in
/// two series (26 kB), and in three (44 kB).
type SmallBuffers = Buffers<640, 2048, 600>;
type MediumBuffers = Buffers<1024, 3072, 1350>;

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

/// The current linearisation point, SI.
#[derive(Debug, Clone, Copy)]
struct Nominal {
    c0: Matrix3<f64>,
    bg: Vector3<f64>,
    ba: Vector3<f64>,
    ka: Matrix3<f64>,
    kg: Matrix3<f64>,
    gs: Matrix3<f64>,
    /// Link estimates: ε (commanded, index 0), ν (measured), the free attitude.
    link: [Vector3<f64>; MAX_ALL_POSITIONS],
    free_c: [Matrix3<f64>; MAX_ALL_POSITIONS],
    /// Accumulated scaled value of every column (for the prior terms).
    total: [f64; MAX_UNKNOWNS],
}

fn slot_value(nom: &Nominal, slot: usize) -> f64 {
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
    ngg: &'n mut [f64],
    rhs: &'n mut [f64],
    assemble: bool,
}

/// The readings' linearisation at one position: `Ĉω_n`, `Ĉg_n` and the sensitivity of the
/// gyro and accelerometer readings to the attitude error Φ.
struct Linearised {
    cw: Vector3<f64>,
    cg: Vector3<f64>,
    /// −(K_g Ĉ [ω_n×] + G Ĉ [g_n×]).
    gyro: Matrix3<f64>,
    /// −K_a Ĉ [g_n×].
    accel: Matrix3<f64>,
}

impl Problem<'_, '_> {
    fn position(&self, j: usize) -> &Position<'_> {
        // Every index below `np` was filled by `build`.
        self.pos[j]
            .as_ref()
            .unwrap_or_else(|| unreachable_position())
    }

    /// The attitude chain at the nominal point, with `visit(j, Ĉ_j, A_j)` at every position
    /// (A_j: 3 × g over the global unknowns in solver order, `Φ_j = A_j x_g` in scaled units)
    /// when `with_jacobian`. The local unknowns ([`Partition`]) never enter the chain.
    fn walk(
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
                    // Q ΔC(α + ε̂) Qᵀ: the turn about the sensor-axes vector a_s (Rodrigues).
                    let a_s = q.column(axis.index()).into_owned();
                    let step = sensor_turn(&a_s, angle_rad + eps);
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
                            let wt = -skew(&(w_n * turn.duration_s));
                            self.fuse(fu, g, &c, &c_next, &et, &d, a, &wt, axis, angle);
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
    /// Jacobian is `Eᵀ Ĉ_{p−1}ᵀ D − [ω_n T×] A_{p−1}`: the measured turn's error
    /// sensitivities D, and the attitude error, through the Earth's rotation over the turn that
    /// the gyros see and the table does not make. D and A are over the `g` global unknowns.
    #[allow(clippy::too_many_arguments)]
    fn fuse(
        &self,
        fu: &mut Fusion<'_>,
        g: usize,
        c_prev: &Matrix3<f64>,
        c_meas: &Matrix3<f64>,
        e_t: &Matrix3<f64>,
        d: &[[f64; MAX_UNKNOWNS]; 3],
        a_prev: &[[f64; MAX_UNKNOWNS]; 3],
        w_t: &Matrix3<f64>,
        axis: PlatformAxis,
        angle_rad: f64,
    ) {
        let Some(tp) = self.cfg.priors.table else {
            return;
        };
        let q = self.cfg.q_sensor_from_platform;
        let step = q * axis.turn_matrix(angle_rad) * q.transpose();
        let rho = log_so3(&((step * c_prev).transpose() * c_meas));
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
            let bw = w_t.transpose() * b; // bᵀ [ω_n T×]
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
    fn predicted(&self, nom: &Nominal, c: &Matrix3<f64>) -> (Vector3<f64>, Vector3<f64>) {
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
    fn linearised(&self, nom: &Nominal, c: &Matrix3<f64>) -> Linearised {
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
    fn triad_row(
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
    fn axis_covariance(&self, axis: usize, r: &mut [f64], slow: &mut [f64], fill_slow: bool) {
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
    fn times(&self) -> [(f64, f64); MAX_ALL_POSITIONS] {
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
fn unreachable_position() -> &'static Position<'static> {
    // `build` fills every index below np; this is never reached.
    panic!("joint: position index past the positions built")
}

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

/// `Σ aᵢ bᵢ` in four independent sums (the compiler keeps them in vector registers).
#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let mut ca = a.chunks_exact(4);
    let mut cb = b.chunks_exact(4);
    for (x, y) in (&mut ca).zip(&mut cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ca.remainder().iter().zip(cb.remainder()) {
        s += x * y;
    }
    s
}

/// Cholesky in place of the leading k×k of row-major `a` (stride k): the lower factor.
fn cholesky(a: &mut [f64], k: usize) -> Result<(), LsqError> {
    cholesky_in(a, k, k)
}

/// Cholesky in place of the leading k×k of row-major `a` with row stride `stride` (only the
/// lower triangle is read): the lower factor.
fn cholesky_in(a: &mut [f64], k: usize, stride: usize) -> Result<(), LsqError> {
    for j in 0..k {
        let row_j = &mut a[j * stride..j * stride + k];
        let d = row_j[j] - dot(&row_j[..j], &row_j[..j]);
        if !(d > 0.0 && d.is_finite()) {
            return Err(LsqError::NotPositiveDefinite {
                what: "joint covariance or normal matrix",
                column: j,
            });
        }
        let d = math::sqrt(d);
        row_j[j] = d;
        let inv = 1.0 / d;
        // Column j below the diagonal: rows i > j use row j's first j entries.
        let (upto, below) = a.split_at_mut((j + 1) * stride);
        let row_j = &upto[j * stride..j * stride + j];
        for i in 0..k - j - 1 {
            let row_i = &mut below[i * stride..i * stride + k];
            let s = row_i[j] - dot(&row_i[..j], row_j);
            row_i[j] = s * inv;
        }
    }
    Ok(())
}

/// Solves `L Lᵀ x = b` in place with the factor of [`cholesky`].
fn cholesky_solve(l: &[f64], k: usize, b: &mut [f64]) {
    for i in 0..k {
        let s = b[i] - dot(&l[i * k..i * k + i], &b[..i]);
        b[i] = s / l[i * k + i];
    }
    for i in (0..k).rev() {
        let mut s = b[i];
        for m in i + 1..k {
            s -= l[m * k + i] * b[m];
        }
        b[i] = s / l[i * k + i];
    }
}

/// Runs the joint solve (`iterations` Gauss–Newton passes) and the covariance, on the
/// normal equations in blocks ([`blocks`]).
fn solve_problem(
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
            cholesky(r, np).map_err(lsq)?;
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
fn accumulate_triad(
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
fn whiten(x: &mut [f64], l: &[f64], np: usize, diagonal: bool) {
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

/// `Q ΔC(θ) Qᵀ` for the turn by θ about the unit vector `a` (sensor axes; `a` = Q's column
/// of the platform axis): `cos θ I − sin θ [a×] + (1 − cos θ) a aᵀ`, the form of
/// [`turn_matrix`] about any axis.
fn sensor_turn(a: &Vector3<f64>, theta_rad: f64) -> Matrix3<f64> {
    let (s, c) = (math::sin(theta_rad), math::cos(theta_rad));
    Matrix3::identity() * c - skew(a) * s + a * a.transpose() * (1.0 - c)
}

/// The axis whose locals include local index `li`.
fn local_axis(part: &Partition, li: usize) -> usize {
    (0..6).find(|&a| li < part.off[a + 1]).unwrap_or(5)
}

/// A cheap conditioning figure of the normal matrix: max/min of its diagonal (scaled units),
/// from the global block and the local ones.
fn diag_ratio(part: &Partition, ngg: &[f64], nll: &[f64; LOCAL_STORE]) -> f64 {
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
fn frobenius_diag_ratio(n: &[f64], k: usize) -> f64 {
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
const MAX_TURN_COLS: usize = 16;

/// The inverse of the scaled prior covariance of the commanded turns (unit diagonal) into
/// `out` (t×t, row-major); returns t.
fn turn_block_inverse(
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
    let tp = &cfg.priors.table.unwrap_or(super::TablePrior::EXACT);
    let mut s = [0.0f64; MAX_TURN_COLS * MAX_TURN_COLS];
    for m in 0..t {
        for n in 0..t {
            let um = l.unit[l.turn_cols[m].0];
            let un = l.unit[l.turn_cols[n].0];
            s[m * t + n] = turn_prior_cov(tp, l, m, n) / (um * un);
        }
    }
    cholesky(&mut s, t).map_err(|source| ProcedureError::LeastSquares {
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

/// Moves the linearisation point by the scaled step `dx`.
fn apply_step(pb: &Problem<'_, '_>, nom: &mut Nominal, dx: &[f64]) {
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

/// The joint problem of a procedure's readings solved with `iterations` passes; with
/// `model_weights_only` the noise model alone weights the readings (the bound of the design).
///
/// `ws`: the caller's workspace, or None for one on the stack (compact when the problem fits).
fn run_joint(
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
fn with_problem<R>(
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
fn solve_in_full(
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
pub(super) fn solve(
    p: &Procedure,
    ws: &mut JointWorkspace,
) -> Result<(super::SolveOutput, JointExtra), ProcedureError> {
    let sol = run_joint(p, Some(ws), false, p.cfg.iterations)?;
    Ok(output(p, &sol))
}

/// [`solve`] with a workspace of its own on the stack.
pub(super) fn solve_on_stack(
    p: &Procedure,
) -> Result<(super::SolveOutput, JointExtra), ProcedureError> {
    let sol = run_joint(p, None, false, p.cfg.iterations)?;
    Ok(output(p, &sol))
}

/// The Cramér–Rao bound of the procedure's design: the joint problem on the readings fed
/// (noise-free, at the true attitudes), weighted by the noise model alone.
pub(super) fn bound(p: &Procedure, ws: &mut JointWorkspace) -> Result<Bound, ProcedureError> {
    let sol = run_joint(p, Some(ws), true, 1)?;
    Ok(output(p, &sol).1.bound)
}

/// What the joint model adds to the common output.
#[derive(Debug, Clone, Copy)]
pub(super) struct JointExtra {
    pub attitude: Matrix3<f64>,
    pub gyro_scale: [Estimate; 3],
    pub gyro_misalignment: [Estimate; 6],
    pub accel_misalignment: [Estimate; 6],
    pub g_sensitivity: [Estimate; 9],
    pub bound: Bound,
}

const OFF_DIAGONAL: [(usize, usize); 6] = [(0, 1), (0, 2), (1, 0), (1, 2), (2, 0), (2, 1)];

fn output(p: &Procedure, s: &JointSolution) -> (super::SolveOutput, JointExtra) {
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
    let out = super::SolveOutput {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::procedure::{Procedure, ProcedureConfig};
    use crate::units::{ARCMIN, DEG};

    /// Exact mean readings of the paper's schedule for the given errors; returns the true
    /// attitude at the last position.
    fn feed_paper(
        p: &mut Procedure,
        bias_w: Vector3<f64>,
        bias_a: Vector3<f64>,
        scale_a: Vector3<f64>,
    ) -> Matrix3<f64> {
        let cfg = *p.config();
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let mut c = Attitude::from_euler(
            LocalFrame::Onhe,
            Euler::new(-88.0 * DEG, 0.3 * DEG, -0.2 * DEG),
        )
        .dcm();
        let mut t = 0.0;
        for series in [Series::One, Series::Two] {
            if series == Series::Two {
                c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
            }
            let turns = cfg.turns_in(series);
            for i in 0..=turns.n_turns {
                if i > 0 {
                    c = series.turn_axis().turn_matrix(turns.delta_rad) * c;
                }
                let f =
                    (Matrix3::identity() + Matrix3::from_diagonal(&scale_a)) * (c * g_n) + bias_a;
                let r = PositionReading {
                    t_start_s: t,
                    t_end_s: t + 60.0,
                    ..PositionReading::from_means(c * w_n + bias_w, f, 60.0)
                };
                t += 65.0;
                p.feed(PositionTag::new(series, i), &r).unwrap();
            }
        }
        c
    }

    #[test]
    fn noise_free_paper_schedule_is_exact() {
        let cfg = ProcedureConfig::default();
        assert_eq!(cfg.model, crate::procedure::ObservationModel::Joint);
        let mut p = Procedure::new(cfg).unwrap();
        let bw = Vector3::new(0.01, -0.01, 0.01) * DEG_PER_HOUR;
        let ba = Vector3::new(2e-4, 2e-4, -2e-4) * G0;
        let sa = Vector3::new(1e-5, -1e-5, 1e-5);
        let c = feed_paper(&mut p, bw, ba, sa);
        let cal = p.finish().unwrap();
        let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        let err = cal.attitude.error_to(&truth);
        for j in 0..3 {
            let e = cal.gyro_bias_rad_s[j].value.unwrap() - bw[j];
            assert!(e.abs() < 1e-9 * DEG_PER_HOUR, "gyro {j}: {e}");
        }
        assert!(err.angle_rad() < 1e-8 * ARCMIN, "{:?}", err);
        let b = cal.crlb.unwrap();
        assert!(b.euler_std.heading_rad > 0.0);
    }

    /// A parameter with a datasheet prior that the data barely inform keeps its posterior
    /// mean (never worse than the prior's) and says `observable: false`; one without a prior
    /// that the data cannot determine has no value.
    #[test]
    fn weakly_informed_prior_parameter_keeps_its_value() {
        let mut cfg = ProcedureConfig::default();
        let mut pr = crate::procedure::Priors::none();
        pr.gyro_bias_rad_s = Some(0.01 * DEG_PER_HOUR);
        pr.gyro_scale = Some(1e-5);
        cfg.priors = pr;
        cfg.gyro_floor_rad_s = 1.0 * DEG_PER_HOUR; // readings 100× noisier than the prior
        let mut p = Procedure::new(cfg).unwrap();
        let _ = feed_paper(&mut p, Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let cal = p.finish().unwrap();
        for e in cal.gyro_bias_rad_s {
            assert!(!e.observable);
            assert!(e.value.is_some());
            assert!(e.std_dev <= 0.01 * DEG_PER_HOUR * (1.0 + 1e-9) && e.std_dev > 0.0);
        }
    }

    /// Series of their own n and δ (3 turns of 90° about OZ, 5 of 30° about OX): the joint
    /// model is exact on noise-free readings, and the procedure expects each series' own
    /// number of positions.
    #[test]
    fn noise_free_own_series_turns_are_exact() {
        let mut cfg = ProcedureConfig {
            n_turns: 3,
            delta_rad: core::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        cfg.series_turns[1] = Some(crate::procedure::SeriesTurns {
            n_turns: 5,
            delta_rad: core::f64::consts::FRAC_PI_6,
        });
        let mut p = Procedure::new(cfg).unwrap();
        let bw = Vector3::new(0.01, -0.02, 0.015) * DEG_PER_HOUR;
        let ba = Vector3::new(2e-4, -1e-4, -2e-4) * G0;
        let sa = Vector3::new(1e-5, -2e-5, 1e-5);
        let c = feed_paper(&mut p, bw, ba, sa);
        assert_eq!(p.expected(), None);
        let cal = p.finish().unwrap();
        let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
        assert!(cal.attitude.error_to(&truth).angle_rad() < 1e-8 * ARCMIN);
        for j in 0..3 {
            let e = cal.gyro_bias_rad_s[j].value.unwrap() - bw[j];
            assert!(e.abs() < 1e-9 * DEG_PER_HOUR, "gyro {j}: {e}");
            let e = cal.accel_bias_m_s2[j].value.unwrap() - ba[j];
            assert!(e.abs() < 1e-9 * G0, "accel {j}: {e}");
        }
        let s = cal.series[1].unwrap();
        assert_eq!(s.positions, 6);
        assert_eq!(cal.series[0].unwrap().positions, 4);
        // Fed as the common shape, series 2 runs out of order at its fifth position.
        let mut q = Procedure::new(ProcedureConfig {
            series_turns: [None; 3],
            turn_check_rtol: None,
            ..cfg
        })
        .unwrap();
        let r = PositionReading::from_means(Vector3::zeros(), Vector3::new(0.0, 0.0, 9.8), 1.0);
        for i in 0..=3 {
            q.feed(PositionTag::new(Series::One, i), &r).unwrap();
        }
        for i in 0..=3 {
            q.feed(PositionTag::new(Series::Two, i), &r).unwrap();
        }
        assert!(matches!(
            q.feed(PositionTag::new(Series::Two, 4), &r),
            Err(ProcedureError::OutOfOrder { .. })
        ));
    }

    /// A small deterministic normal generator (xorshift64* + Box–Muller) for the tests.
    pub(super) struct Normal(pub u64, pub Option<f64>);
    impl Normal {
        pub fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            ((self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        }
        pub fn next(&mut self) -> f64 {
            if let Some(x) = self.1.take() {
                return x;
            }
            let (u, v) = (self.uniform(), self.uniform());
            let r = (-2.0 * u.ln()).sqrt();
            let t = 2.0 * core::f64::consts::PI * v;
            self.1 = Some(r * t.sin());
            r * t.cos()
        }
        pub fn v3(&mut self, s: f64) -> Vector3<f64> {
            Vector3::new(self.next() * s, self.next() * s, self.next() * s)
        }
        pub fn m3_off(&mut self, s: f64) -> Matrix3<f64> {
            let mut m = Matrix3::zeros();
            for (i, j) in OFF_DIAGONAL {
                m[(i, j)] = self.next() * s;
            }
            m
        }
    }

    /// Navigation-grade white noise and constants, exact turns: the reported σ of heading and
    /// biases is the Monte Carlo RMS, and the heading beats the two-vector method.
    #[test]
    fn white_noise_sigma_is_honest() {
        let arw = 0.002 * DEG / 60.0; // rad/√s
        let vrw = 5e-6 * G0; // m/s/√s
        let (sbg, sba, ssa, ssg, smis) = (0.01 * DEG_PER_HOUR, 25e-6 * G0, 20e-6, 5e-6, 10e-6);
        let cfg = ProcedureConfig {
            priors: Priors {
                gyro_bias_rad_s: Some(sbg),
                gyro_scale: Some(ssg),
                gyro_misalignment_rad: Some(smis),
                gyro_g_sensitivity_rad_s_per_m_s2: Some(0.0),
                accel_bias_m_s2: Some(sba),
                accel_scale: Some(ssa),
                accel_misalignment_rad: Some(smis),
                table: None,
            },
            noise: super::super::SensorNoise {
                gyro: TriadNoise::white(arw),
                accel: TriadNoise::white(vrw),
            },
            turn_check_rtol: None,
            ..Default::default()
        };
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let mut rng = Normal(0x1234_5678_9abc_def1, None);
        let trials = 300;
        let (mut e2_h, mut s_h, mut e2_bg, mut s_bg, mut e2_tv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        let mut e2_ba = 0.0;
        let mut s_ba = 0.0;
        for _ in 0..trials {
            let bw = rng.v3(sbg);
            let ba = rng.v3(sba);
            let ka = Matrix3::from_diagonal(&rng.v3(ssa)) + rng.m3_off(smis);
            let kg = Matrix3::from_diagonal(&rng.v3(ssg)) + rng.m3_off(smis);
            let mut p = Procedure::new(cfg).unwrap();
            let mut c =
                Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
            let mut t = 0.0;
            let dwell: f64 = 60.0;
            for series in [Series::One, Series::Two] {
                if series == Series::Two {
                    c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
                }
                for i in 0..=cfg.n_turns {
                    if i > 0 {
                        c = series.turn_axis().turn_matrix(cfg.delta_rad) * c;
                    }
                    let w =
                        (Matrix3::identity() + kg) * (c * w_n) + bw + rng.v3(arw / dwell.sqrt());
                    let f =
                        (Matrix3::identity() + ka) * (c * g_n) + ba + rng.v3(vrw / dwell.sqrt());
                    let r = PositionReading {
                        t_start_s: t,
                        t_end_s: t + dwell,
                        ..PositionReading::from_means(w, f, dwell)
                    };
                    t += dwell + 3.0;
                    p.feed(PositionTag::new(series, i), &r).unwrap();
                }
            }
            let cal = p.finish().unwrap();
            let truth = Attitude::from_dcm(LocalFrame::Onhe, c).unwrap();
            let eh = crate::attitude::wrap_pi(cal.euler.heading_rad - truth.euler().heading_rad);
            let etv = crate::attitude::wrap_pi(
                cal.two_vector_attitude.euler().heading_rad - truth.euler().heading_rad,
            );
            e2_h += eh * eh;
            e2_tv += etv * etv;
            s_h += cal.predicted_error_std.heading_rad;
            let gb = cal.gyro_bias_rad_s[2];
            let v = if gb.observable {
                gb.value.unwrap()
            } else {
                0.0
            };
            e2_bg += (v - bw[2]) * (v - bw[2]);
            s_bg += gb.std_dev;
            let ab = cal.accel_bias_m_s2[1];
            let v = ab.value.unwrap_or(0.0);
            e2_ba += (v - ba[1]) * (v - ba[1]);
            s_ba += ab.std_dev;
        }
        let n = trials as f64;
        let (rms_h, sig_h) = ((e2_h / n).sqrt(), s_h / n);
        let (rms_bg, sig_bg) = ((e2_bg / n).sqrt(), s_bg / n);
        let (rms_ba, sig_ba) = ((e2_ba / n).sqrt(), s_ba / n);
        let rms_tv = (e2_tv / n).sqrt();
        std::println!(
            "heading rms {:.3}′ σ {:.3}′ two-vector {:.3}′; gyro z rms {:.5} σ {:.5} deg/h; accel y rms {:.2} σ {:.2} µg",
            rms_h / ARCMIN,
            sig_h / ARCMIN,
            rms_tv / ARCMIN,
            rms_bg / DEG_PER_HOUR,
            sig_bg / DEG_PER_HOUR,
            rms_ba / G0 * 1e6,
            sig_ba / G0 * 1e6
        );
        assert!(
            (rms_h / sig_h - 1.0).abs() < 0.12,
            "heading rms/σ = {}",
            rms_h / sig_h
        );
        assert!(
            (rms_bg / sig_bg - 1.0).abs() < 0.12,
            "gyro rms/σ = {}",
            rms_bg / sig_bg
        );
        assert!(
            (rms_ba / sig_ba - 1.0).abs() < 0.12,
            "accel rms/σ = {}",
            rms_ba / sig_ba
        );
        assert!(rms_h < 0.6 * rms_tv);
    }
}
