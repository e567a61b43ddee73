//! The layout of the joint problem: how each position's attitude follows from the previous one
//! (a [`Link`]), which columns the unknowns take, their units and priors.

use super::*;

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

pub(super) fn slot_prior(pr: &Priors, slot: usize) -> Option<f64> {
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

pub(super) fn slot_unit(cfg: &ProcedureConfig, slot: usize) -> f64 {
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
pub(super) fn measured_turn_var(cfg: &ProcedureConfig, t: &MeasuredTurn) -> f64 {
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
    let t = &cfg.priors.table.unwrap_or(TablePrior::EXACT);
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
pub(super) fn turn_prior_cov(t: &TablePrior, l: &Layout, m: usize, n: usize) -> f64 {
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
