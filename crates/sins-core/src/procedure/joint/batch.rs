//! The `Joint` model (the default) on many independent trials at once, several per SIMD
//! register, as [`crate::procedure::batch::PaperBatch`] runs the `Paper` model.
//!
//! A Monte Carlo run of one schedule solves the same joint problem — the same unknowns, the
//! same Schur-complement partition of the normal matrix, the same noise covariance of the
//! readings and so the same factor of it — for thousands of sets of readings. [`JointBatch`]
//! computes what is the same for every trial once (the layout and the partition per batch step,
//! the noise factors and the turns' prior block once per schedule, kept in the workspace) and
//! runs the rest of `L` trials in the lanes of `F64s<L>`: the rows of every position, their
//! whitening, the normal blocks' dot products, the block factorisation and the solve of every
//! Gauss–Newton pass (`lane.rs`, the same code the one-trial path runs), and the diagonal of
//! N⁻¹ and L_g⁻¹ at a trial's last pass (`blocks::inverse_diagonal`, also shared with the
//! one-trial path). The chain's walk, the step of the linearisation point, the attitude's
//! covariance and the results run per trial, with the one-trial path's own functions. So
//! every lane gives [`Procedure::finish_in`]'s result bit for bit (tested per lane width with
//! `==`).
//!
//! Trials that stop after different numbers of passes are finished each at its own pass; a
//! trial whose normal matrix is not positive definite or whose passes run out without
//! converging (the procedure then runs the damped solve, `super::damped`), a chunk whose
//! trials do not share the
//! schedule's averaging intervals, readings whose standard errors weight the solve (no white
//! noise density in the model) or a problem too large for the lanes' buffers are left to
//! [`Procedure::finish_in`] itself, so their results and errors are exactly its own.
//!
//! ```
//! use sins_core::prelude::*;
//! use sins_core::procedure::batch::{JointBatch, JointBatchWorkspace};
//! use sins_core::procedure::{JointWorkspace, PositionTag, Procedure, ProcedureConfig};
//! use sins_core::filters::PositionReading;
//! use nalgebra::Vector3;
//!
//! let cfg = ProcedureConfig::default(); // the Joint model
//! let (g_n, w_n) = (cfg.site.specific_force(LocalFrame::Onhe), cfg.site.earth_rate(LocalFrame::Onhe));
//! let mut procs = Vec::new();
//! for trial in 0..10 {
//!     let bias_w = Vector3::new(0.01, -0.01, 0.001 * trial as f64) * DEG_PER_HOUR;
//!     let mut p = Procedure::new(cfg)?;
//!     let mut c = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-90.0 * DEG, 0.0, 0.0)).dcm();
//!     let mut t = 0.0;
//!     while let Some(tag) = p.expected() {
//!         if tag.index > 0 {
//!             c = tag.series.turn_axis().turn_matrix(cfg.delta_rad) * c;
//!         } else if tag.series != Series::One {
//!             c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
//!         }
//!         let r = PositionReading {
//!             t_start_s: t,
//!             t_end_s: t + 60.0,
//!             ..PositionReading::from_means(c * w_n + bias_w, c * g_n, 60.0)
//!         };
//!         t += 65.0;
//!         p.feed(tag, &r)?;
//!     }
//!     procs.push(p);
//! }
//! let batch = JointBatch::new(cfg)?;
//! let mut ws = Box::new(JointBatchWorkspace::new());
//! let mut out = vec![Err(ProcedureError::Incomplete { missing: PositionTag::new(Series::One, 0) }); 10];
//! batch.finish(&procs, &mut ws, &mut out)?;
//! let one = procs[9].finish_in(&mut JointWorkspace::new())?;
//! assert_eq!(out[9].as_ref().unwrap(), &one); // the same bits
//! # use sins_core::procedure::{ProcedureError, Series};
//! # Ok::<(), ProcedureError>(())
//! ```

use nalgebra::Matrix3;

use super::lane::{self, Jl, SensorLanes, M3, OK};
use super::solve::{
    converged, noise_factors, output, solution_from, step_sigma, tiny_step, within_prior,
    within_sigma,
};
use super::*;
use crate::lanes::{F64s, Simd};
use crate::procedure::Calibration;

/// The most global unknowns of a batch step (the attitude, the commanded turns' errors and
/// free links of the paper's schedule with series 3 fit).
const LANE_GLOBALS: usize = 24;
/// Lane values of the normal blocks and of the rows: series 3 with a table prior (14
/// commanded turns' errors among the unknowns) and every sensor parameter fits.
const LANE_N: usize = 1024;
const LANE_H: usize = 3584;

/// The buffers of one batch step of `L` trials.
struct LaneBuffers<const L: usize> {
    /// The global block and the locals' couplings (see `solve_problem`).
    n: [F64s<L>; LANE_N],
    /// The rows of both triads, then one triad's by columns.
    h: [F64s<L>; LANE_H],
    /// The chain's attitude at each position.
    c: [M3<F64s<L>>; MAX_FIXED_POSITIONS],
    /// The chain's Jacobian at each position (3 rows of the global unknowns).
    a: [[[F64s<L>; LANE_GLOBALS]; 3]; MAX_FIXED_POSITIONS],
    /// Each trial's linearisation point.
    nom: [Nominal; L],
}

impl<const L: usize> LaneBuffers<L> {
    const fn new() -> Self {
        let z = F64s([0.0; L]);
        LaneBuffers {
            n: [z; LANE_N],
            h: [z; LANE_H],
            c: [[[z; 3]; 3]; MAX_FIXED_POSITIONS],
            a: [[[z; LANE_GLOBALS]; 3]; MAX_FIXED_POSITIONS],
            nom: [NOMINAL0; L],
        }
    }
}

/// A linearisation point to start from (every value set per chunk by `restart`).
const NOMINAL0: Nominal = {
    let z3 = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    let i3 = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0);
    let v0 = Vector3::new(0.0, 0.0, 0.0);
    Nominal {
        c0: i3,
        bg: v0,
        ba: v0,
        ka: z3,
        kg: z3,
        gs: z3,
        link: [v0; MAX_ALL_POSITIONS],
        free_c: [i3; MAX_ALL_POSITIONS],
        total: [0.0; MAX_UNKNOWNS],
    }
};

/// The caller-owned scratch of [`JointBatch::finish`] (about 620 kB: keep one per thread and
/// reuse it): the one-trial workspace (which keeps the schedule's noise factors) and the lanes'
/// buffers of each lane width.
pub struct JointBatchWorkspace {
    one: JointWorkspace,
    two: LaneBuffers<2>,
    eight: LaneBuffers<8>,
}

impl Default for JointBatchWorkspace {
    fn default() -> Self {
        Self::new()
    }
}

impl core::fmt::Debug for JointBatchWorkspace {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("JointBatchWorkspace")
    }
}

impl JointBatchWorkspace {
    /// A zeroed workspace.
    pub const fn new() -> Self {
        JointBatchWorkspace {
            one: JointWorkspace::new(),
            two: LaneBuffers::new(),
            eight: LaneBuffers::new(),
        }
    }
}

/// The `Joint` model prepared for batches of trials with one configuration.
#[derive(Debug, Clone)]
pub struct JointBatch {
    cfg: ProcedureConfig,
    simd: Simd,
}

impl JointBatch {
    /// Prepares the `Joint` model with `cfg` for the instruction set [`Simd::detect`] picks.
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] for what [`ProcedureConfig::validate`]
    /// refuses, for a model other than [`super::super::ObservationModel::Joint`] and for
    /// gyro-measured turns (each trial's turns would be its own chain).
    pub fn new(cfg: ProcedureConfig) -> Result<Self, ProcedureError> {
        cfg.validate()?;
        let refuse = |what| {
            Err(ProcedureError::InvalidConfig {
                what,
                value: f64::NAN,
            })
        };
        if cfg.model != super::super::ObservationModel::Joint {
            return refuse("model: a joint batch runs the Joint model only");
        }
        if cfg.turns != TurnSource::Commanded {
            return refuse("turns: a joint batch takes commanded turns only");
        }
        Ok(JointBatch {
            cfg,
            simd: Simd::detect(),
        })
    }

    /// The same batch on the instruction set `simd` (to compare the paths, or to pin one).
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] when this CPU lacks it.
    pub fn with_simd(mut self, simd: Simd) -> Result<Self, ProcedureError> {
        if !simd.is_available() {
            return Err(ProcedureError::InvalidConfig {
                what: "simd: this CPU lacks the instruction set (lanes given)",
                value: simd.lanes() as f64,
            });
        }
        self.simd = simd;
        Ok(self)
    }

    /// The instruction set the batch runs on.
    pub fn simd(&self) -> Simd {
        self.simd
    }

    /// The configuration.
    pub fn config(&self) -> &ProcedureConfig {
        &self.cfg
    }

    /// Finishes every procedure of `procs` (each fed with one trial's readings): `out[k]` is
    /// what `procs[k].finish_in(..)` returns, bit for bit, its errors included. A procedure
    /// with another configuration than the batch's is finished on its own. Returns how many
    /// were finished one by one (see the module's notes). Allocation-free.
    ///
    /// Errors: [`ProcedureError::InvalidConfig`] when `out` and `procs` differ in length
    /// (nothing is solved).
    pub fn finish(
        &self,
        procs: &[Procedure],
        ws: &mut JointBatchWorkspace,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> Result<usize, ProcedureError> {
        if procs.len() != out.len() {
            return Err(ProcedureError::InvalidConfig {
                what: "out: not one result per procedure (results given)",
                value: out.len() as f64,
            });
        }
        Ok(dispatch::run(self, procs, ws, out))
    }

    /// The chunks of `L` trials in lanes, the rest one by one.
    #[inline(always)]
    fn run<const L: usize>(
        &self,
        procs: &[Procedure],
        one: &mut JointWorkspace,
        buf: &mut LaneBuffers<L>,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> usize {
        let full = procs.len() / L * L;
        let mut scalar = 0;
        for (p, o) in procs[..full].chunks_exact(L).zip(out.chunks_exact_mut(L)) {
            scalar += self.chunk::<L>(p, one, buf, o);
        }
        for (p, o) in procs[full..].iter().zip(&mut out[full..]) {
            *o = p.finish_in(one);
            scalar += 1;
        }
        scalar
    }

    /// One chunk of `L` trials; returns how many were left to the procedure.
    #[inline(always)]
    fn chunk<const L: usize>(
        &self,
        procs: &[Procedure],
        one: &mut JointWorkspace,
        buf: &mut LaneBuffers<L>,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> usize {
        let mut alone = [false; L];
        if !self.lanes::<L>(procs, one, buf, out, &mut alone) {
            alone = [true; L];
        }
        let mut scalar = 0;
        for ((p, o), a) in procs.iter().zip(out.iter_mut()).zip(alone) {
            if a {
                *o = p.finish_in(one);
                scalar += 1;
            }
        }
        scalar
    }

    /// The lanes of one chunk: writes the results of the trials it finishes and flags in
    /// `alone` those left to the procedure; false when the chunk does not fit the lanes (every
    /// trial is then left to the procedure).
    #[inline(always)]
    fn lanes<const L: usize>(
        &self,
        procs: &[Procedure],
        one: &mut JointWorkspace,
        buf: &mut LaneBuffers<L>,
        out: &mut [Result<Calibration, ProcedureError>],
        alone: &mut [bool; L],
    ) -> bool {
        let cfg = &self.cfg;
        if procs.iter().any(|p| p.cfg != *cfg || p.next.is_some()) {
            return false;
        }
        // The positions and the layout of the first trial; the others' positions are its
        // own with their readings (one configuration, commanded turns: the same links).
        let mut positions = [[None; MAX_ALL_POSITIONS]; L];
        let Ok((np, layout)) = build(&procs[0], &mut positions[0]) else {
            return false;
        };
        if np == 0 || np > MAX_FIXED_POSITIONS {
            return false;
        }
        let k = layout.k;
        for l in 1..L {
            for j in 0..np {
                let Some(q) = positions[0][j] else {
                    return false;
                };
                positions[l][j] = Some(Position {
                    reading: procs[l].reading(q.tag.series, q.tag.index),
                    ..q
                });
            }
        }
        // Starting points: the two-vector attitude at the first position and at free links.
        for (l, p) in procs.iter().enumerate() {
            let Some(q0) = positions[l][0].as_ref() else {
                return false;
            };
            let Ok(c0) = p.two_vector_at(q0.tag, q0.reading) else {
                return false;
            };
            let nom = &mut buf.nom[l];
            restart(nom, c0, np, k);
            for (j, q) in positions[l].iter().enumerate().take(np) {
                match q {
                    Some(q) => match q.link {
                        Link::Free { .. } => match p.two_vector_at(q.tag, q.reading) {
                            Ok(c) => nom.free_c[j] = c,
                            Err(_) => return false,
                        },
                        Link::Measured { .. } => return false,
                        _ => {}
                    },
                    None => return false,
                }
            }
        }
        let (w_n, g_n) = (
            cfg.site.earth_rate(LocalFrame::Onhe),
            cfg.site.specific_force(LocalFrame::Onhe),
        );
        let pbs: [Problem<'_, '_>; L] = core::array::from_fn(|l| Problem {
            cfg: &procs[l].cfg,
            pos: &positions[l],
            np,
            layout: &layout,
            model_weights_only: false,
            w_n,
            g_n,
        });
        let part = Partition::new(&layout, true);
        let g = part.g;
        if g > LANE_GLOBALS || !workspace::fits([LANE_N, LANE_H, usize::MAX], np, &part) {
            return false;
        }
        // The noise factors: the schedule's, shared by the lanes when every trial has the
        // same averaging intervals (the key of the workspace's cache).
        let Some(key0) = NoiseKey::of(&pbs[0]) else {
            return false;
        };
        for pb in &pbs[1..] {
            match NoiseKey::of(pb) {
                Some(kl) if kl.same(&key0) => {}
                _ => return false,
            }
        }
        let Scratch {
            n: _,
            h: one_h,
            r: one_r,
            key,
            turn,
        } = one.scratch();
        let Ok((diagonal, shared)) = noise_factors(&pbs[0], &mut *one_r, key) else {
            return false;
        };
        let Some(turn) = turn else {
            return false;
        };
        let Ok(nt) = turn.get(cfg, &layout) else {
            return false;
        };
        let sh = lane::Shared {
            r: &*one_r,
            diagonal,
            shared,
            turn_inv: &turn.inv,
            nt,
        };
        // The readings in lanes.
        let mut rate = [[F64s::<L>::default(); 3]; MAX_FIXED_POSITIONS];
        let mut force = rate;
        for j in 0..np {
            for l in 0..L {
                let rd = pbs[l].position(j).reading;
                for i in 0..3 {
                    rate[j][i].0[l] = rd.rate_rad_s[i];
                    force[j][i].0[l] = rd.specific_force_m_s2[i];
                }
            }
        }
        let (rows, _) = triad_layout(np, &part);
        let mut active = [true; L];
        let mut fail = [OK; L];
        let mut nll = [F64s::<L>::default(); LOCAL_STORE];
        let mut rhs = [F64s::<L>::default(); MAX_UNKNOWNS];
        let mut chain = [[0.0f64; MAX_UNKNOWNS]; 3];
        let mut dx = [[0.0f64; MAX_UNKNOWNS]; L];
        let mut tiny = [false; L];
        let (wn, gn) = (w_n.into(), g_n.into());
        let passes = cfg.joint_max_passes.max(1);
        for pass in 0..passes {
            // As `solve_problem`: the local blocks and couplings are written whole by the pass.
            lane::zero_lower(&mut buf.n[..g * g], g);
            for x in &mut rhs[..k] {
                *x = F64s::default();
            }
            // The chain of every trial, with its Jacobian over the global unknowns. A lane that
            // has stopped keeps its point, so its chain is the one in the buffers already.
            let nom = &mut buf.nom;
            for (l, pb) in pbs.iter().enumerate() {
                if !active[l] {
                    continue;
                }
                let (cs, a_s) = (&mut buf.c, &mut buf.a);
                pb.walk(&nom[l], &part, true, None, &mut chain, |j, c, a| {
                    for r in 0..3 {
                        for q in 0..3 {
                            cs[j][r][q].0[l] = c[(r, q)];
                        }
                        for cc in 0..g {
                            a_s[j][r][cc].0[l] = a[r][cc];
                        }
                    }
                });
            }
            let sens = sensor_lanes::<L>(nom);
            for j in 0..np {
                let aj = &buf.a[j];
                lane::rows_at::<F64s<L>>(
                    &part,
                    np,
                    &rows,
                    &sens,
                    &wn,
                    &gn,
                    &buf.c[j],
                    [&aj[0][..g], &aj[1][..g], &aj[2][..g]],
                    &rate[j],
                    &force[j],
                    j,
                    &mut buf.h,
                );
            }
            let cond = lane::with_paper_sizes!(
                np,
                g,
                lane::normal_step::<F64s<L>>(
                    &part,
                    &layout,
                    np,
                    g,
                    &sh,
                    &mut buf.h,
                    &mut buf.n,
                    &mut nll,
                    &mut rhs,
                    |c| F64s::from_fn(|l| nom[l].total[c]),
                    &mut fail,
                )
            );
            // Each lane's step, and whether it may stop here (as `solve_problem`).
            let last = pass + 1 == passes;
            let mut check = [false; L];
            for l in 0..L {
                if !active[l] {
                    continue;
                }
                if fail[l] != OK {
                    // The procedure returns the error itself.
                    active[l] = false;
                    alone[l] = true;
                    continue;
                }
                let dx = &mut dx[l];
                for c in 0..k {
                    dx[c] = rhs[part.sidx[c]].0[l];
                }
                apply_step(&pbs[l], &mut nom[l], &dx[..k]);
                tiny[l] = tiny_step(pass, &dx[..k]);
                // The lanes take commanded turns only: the σ rule applies (as `solve_problem`).
                check[l] = last || tiny[l] || within_prior(pass, &layout, &dx[..k]);
            }
            if check.iter().any(|c| *c) {
                self.stop_lanes::<L>(
                    procs,
                    &pbs,
                    &part,
                    buf,
                    &nll,
                    &cond,
                    &dx,
                    &tiny,
                    &check,
                    pass,
                    last,
                    one_h,
                    out,
                    &mut active,
                    alone,
                );
            }
            if !active.iter().any(|a| *a) {
                break;
            }
        }
        true
    }

    /// The lanes of `check` that stop at this pass (the last, a tiny step, or a step within
    /// [`super::solve::STOP_STEP_SIGMA`] of every σ): their covariance and results into `out`.
    /// The diagonal of N⁻¹ and L_g⁻¹ run in lanes, into the rows' storage (the next pass
    /// writes its rows whole).
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn stop_lanes<const L: usize>(
        &self,
        procs: &[Procedure],
        pbs: &[Problem<'_, '_>; L],
        part: &Partition,
        buf: &mut LaneBuffers<L>,
        nll: &[F64s<L>; LOCAL_STORE],
        cond: &F64s<L>,
        dx: &[[f64; MAX_UNKNOWNS]; L],
        tiny: &[bool; L],
        check: &[bool; L],
        pass: usize,
        last: bool,
        one_h: &mut [f64],
        out: &mut [Result<Calibration, ProcedureError>],
        active: &mut [bool; L],
        alone: &mut [bool; L],
    ) {
        let (g, k) = (part.g, pbs[0].layout.k);
        let mut sdiag = [F64s::<L>::default(); MAX_UNKNOWNS];
        let (ngg, nlg) = buf.n[..g * k].split_at(g * g);
        super::blocks::inverse_diagonal::<F64s<L>>(
            part,
            ngg,
            nlg,
            nll,
            &mut buf.h[..g * g],
            &mut sdiag,
        );
        for l in 0..L {
            if !check[l] {
                continue;
            }
            // Index loops (a zip's `next` is not always inlined here).
            let mut sdiag_l = [0.0f64; MAX_UNKNOWNS];
            for i in 0..k {
                sdiag_l[i] = sdiag[i].0[l];
            }
            if !(last || tiny[l] || within_sigma(part, &dx[l][..k], &sdiag_l)) {
                continue;
            }
            // This trial's covariance (from every lane's factors at this pass: a lane is
            // the one-trial computation) and results.
            for i in 0..g * g {
                one_h[i] = buf.h[i].0[l];
            }
            let mut sol = solution_from(&pbs[l], part, &buf.nom[l], &sdiag_l, one_h, cond.0[l]);
            sol.passes = pass + 1;
            if last && !tiny[l] {
                sol.out_of_passes_step_sigma = step_sigma(pass, part, &dx[l][..k], &sdiag_l);
            }
            active[l] = false;
            if converged(&sol).is_err() {
                // The procedure runs the damped solve (`super::damped`) and returns its result
                // or its refusal itself.
                alone[l] = true;
                continue;
            }
            let (o, extra) = output(&procs[l], &sol);
            out[l] = procs[l].joint_alignment(o, extra);
        }
    }
}

/// The sensor parameters of every lane's linearisation point.
#[inline(always)]
fn sensor_lanes<const L: usize>(nom: &[Nominal; L]) -> SensorLanes<F64s<L>> {
    let z = F64s::<L>::default();
    let mut s = SensorLanes {
        bg: [z; 3],
        ba: [z; 3],
        ka: [[z; 3]; 3],
        kg: [[z; 3]; 3],
        gs: [[z; 3]; 3],
        gs_zero: <F64s<L> as Jl>::mask_of(|l| nom[l].gs == Matrix3::zeros()),
    };
    for (l, n) in nom.iter().enumerate() {
        for r in 0..3 {
            s.bg[r].0[l] = n.bg[r];
            s.ba[r].0[l] = n.ba[r];
            for q in 0..3 {
                s.ka[r][q].0[l] = n.ka[(r, q)];
                s.kg[r][q].0[l] = n.kg[(r, q)];
                s.gs[r][q].0[l] = n.gs[(r, q)];
            }
        }
    }
    s
}

/// `nom` as `Nominal::start(c0, ..)` for the first `np` positions and `k` columns (in place:
/// the rest is never read), with the free links' attitudes set by the caller.
#[inline(always)]
fn restart(nom: &mut Nominal, c0: Matrix3<f64>, np: usize, k: usize) {
    nom.c0 = c0;
    nom.bg = Vector3::zeros();
    nom.ba = Vector3::zeros();
    nom.ka = Matrix3::zeros();
    nom.kg = Matrix3::zeros();
    nom.gs = Matrix3::zeros();
    nom.link[..np]
        .iter_mut()
        .for_each(|v| *v = Vector3::zeros());
    nom.total[..k].iter_mut().for_each(|x| *x = 0.0);
}

/// The run-time choice of the instruction set: the same generic code compiled with AVX2 or
/// AVX-512F enabled, called only where the CPU reports them.
#[allow(unsafe_code)]
mod dispatch {
    use super::{Calibration, JointBatch, JointBatchWorkspace, Procedure, ProcedureError, Simd};

    pub(super) fn run(
        b: &JointBatch,
        procs: &[Procedure],
        ws: &mut JointBatchWorkspace,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> usize {
        let JointBatchWorkspace { one, two, eight } = ws;
        // Eight lanes run with AVX2 or AVX-512 only.
        #[cfg(not(target_arch = "x86_64"))]
        let _ = eight;
        match b.simd {
            // SAFETY: the arm is taken only where the CPU reports AVX-512F.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx512 if Simd::Avx512.is_available() => unsafe {
                avx512(b, procs, one, eight, out)
            },
            // SAFETY: the arm is taken only where the CPU reports AVX2.
            #[cfg(target_arch = "x86_64")]
            Simd::Avx2 if Simd::Avx2.is_available() => unsafe { avx2(b, procs, one, eight, out) },
            Simd::Scalar => {
                for (p, o) in procs.iter().zip(out.iter_mut()) {
                    *o = p.finish_in(one);
                }
                procs.len()
            }
            // Lanes2, and a wider set on a CPU without it (which `with_simd` refuses).
            _ => b.run::<2>(procs, one, two, out),
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn avx512(
        b: &JointBatch,
        procs: &[Procedure],
        one: &mut super::JointWorkspace,
        buf: &mut super::LaneBuffers<8>,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> usize {
        b.run::<8>(procs, one, buf, out)
    }

    // Eight lanes, two 256-bit registers per value (as the Paper batch).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn avx2(
        b: &JointBatch,
        procs: &[Procedure],
        one: &mut super::JointWorkspace,
        buf: &mut super::LaneBuffers<8>,
        out: &mut [Result<Calibration, ProcedureError>],
    ) -> usize {
        b.run::<8>(procs, one, buf, out)
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::Normal;
    use super::*;
    use crate::attitude::{Attitude, Euler};
    use crate::procedure::{Priors, SensorNoise, TablePrior, TriadNoise};
    use crate::units::{ARCSEC, DEG, DEG_PER_HOUR, G0, HOUR};
    use std::vec::Vec;

    /// The joint model with every datasheet term: priors on all sensor parameters, a table
    /// prior (the commanded turns' errors are unknowns), white and Gauss–Markov noise (a dense
    /// noise factor), quantization; `series3` as given.
    fn config(series3: bool) -> ProcedureConfig {
        let mut cfg = ProcedureConfig {
            series3,
            turn_check_rtol: None,
            gyro_quantization_rad: 0.5 * ARCSEC,
            accel_quantization_m_s: 1e-5,
            ..Default::default()
        };
        let mut pr = Priors::none();
        pr.gyro_bias_rad_s = Some(0.01 * DEG_PER_HOUR);
        pr.gyro_scale = Some(5e-6);
        pr.gyro_misalignment_rad = Some(1e-5);
        pr.gyro_g_sensitivity_rad_s_per_m_s2 = Some(1e-9);
        pr.accel_bias_m_s2 = Some(25e-6 * G0);
        pr.accel_scale = Some(2e-5);
        pr.accel_misalignment_rad = Some(1e-5);
        pr.table = Some(TablePrior::new(2.0 * ARCSEC, 2.0 * ARCSEC, 0.0));
        cfg.priors = pr;
        let mut g = TriadNoise::white(0.002 * DEG / 60.0);
        g.gauss_markov_sigma = 0.003 * DEG_PER_HOUR;
        g.gauss_markov_tau_s = HOUR;
        cfg.noise = SensorNoise {
            gyro: g,
            accel: TriadNoise::white(5e-6 * G0),
        };
        cfg
    }

    /// One trial: its own constant errors and white noise on exact mean readings of the
    /// schedule, 60 s dwells 5 s apart.
    fn trial(cfg: &ProcedureConfig, rng: &mut Normal) -> Procedure {
        trial_with_gyro_bias(cfg, rng, 0.01 * DEG_PER_HOUR)
    }

    /// [`trial`] with gyro biases of σ `gyro_bias_rad_s`.
    fn trial_with_gyro_bias(
        cfg: &ProcedureConfig,
        rng: &mut Normal,
        gyro_bias_rad_s: f64,
    ) -> Procedure {
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let bw = rng.v3(gyro_bias_rad_s);
        let ba = rng.v3(25e-6 * G0);
        let ka = Matrix3::from_diagonal(&rng.v3(2e-5)) + rng.m3_off(1e-5);
        let kg = Matrix3::from_diagonal(&rng.v3(5e-6)) + rng.m3_off(1e-5);
        let heading = -90.0 * DEG + rng.next() * DEG;
        let mut c =
            Attitude::from_euler(LocalFrame::Onhe, Euler::new(heading, 0.001, -0.002)).dcm();
        let mut p = Procedure::new(*cfg).unwrap();
        let mut t = 0.0;
        let dwell: f64 = 60.0;
        while let Some(tag) = p.expected() {
            if tag.index > 0 {
                let turn = cfg.turns_in(tag.series).delta_rad + rng.next() * ARCSEC;
                c = tag.series.turn_axis().turn_matrix(turn) * c;
            } else if tag.series != Series::One {
                let r = cfg.reposition[tag.series.index() - 1].unwrap();
                c = r.axis.turn_matrix(r.angle_rad) * c;
            }
            let w = (Matrix3::identity() + kg) * (c * w_n)
                + bw
                + rng.v3(1e-4 / dwell.sqrt() * DEG_PER_HOUR);
            let f = (Matrix3::identity() + ka) * (c * g_n) + ba + rng.v3(5e-6 * G0 / dwell.sqrt());
            let r = PositionReading {
                t_start_s: t,
                t_end_s: t + dwell,
                ..PositionReading::from_means(w, f, dwell)
            };
            t += dwell + 5.0;
            p.feed(tag, &r).unwrap();
        }
        p
    }

    fn procedures(cfg: &ProcedureConfig, n: usize, seed: u64) -> Vec<Procedure> {
        let mut rng = Normal(seed, None);
        (0..n).map(|_| trial(cfg, &mut rng)).collect()
    }

    fn placeholder(n: usize) -> Vec<Result<Calibration, ProcedureError>> {
        std::vec![
            Err(ProcedureError::Incomplete {
                missing: PositionTag::new(Series::One, 0)
            });
            n
        ]
    }

    /// The batch of the eight `procs` gives `want` at two lanes and at the detected width.
    fn batch_is(
        cfg: ProcedureConfig,
        procs: &[Procedure],
        want: &[Result<Calibration, ProcedureError>],
    ) {
        let mut ws = std::boxed::Box::new(JointBatchWorkspace::new());
        for simd in [Simd::Lanes2, Simd::detect()] {
            let batch = JointBatch::new(cfg).unwrap().with_simd(simd).unwrap();
            let mut out = placeholder(8);
            assert_eq!(batch.finish(procs, &mut ws, &mut out).unwrap(), 0);
            assert_eq!(out, want, "{simd:?}");
        }
    }

    /// Every lane width gives `Procedure::finish_in`'s results bit for bit (`==` on every
    /// estimate, σ, attitude and diagnostic), on two and three series, and the lanes run every
    /// full chunk (only the remainder is left to the procedure).
    #[test]
    fn every_lane_width_is_the_procedure_bit_for_bit() {
        for series3 in [false, true] {
            let cfg = config(series3);
            let procs = procedures(&cfg, 21, 0x5eed_0001 + series3 as u64);
            let mut one = JointWorkspace::new();
            let want: Vec<_> = procs.iter().map(|p| p.finish_in(&mut one)).collect();
            assert!(want.iter().all(|w| w.is_ok()));
            let mut ws = std::boxed::Box::new(JointBatchWorkspace::new());
            for simd in Simd::ALL.into_iter().filter(|s| s.is_available()) {
                let batch = JointBatch::new(cfg).unwrap().with_simd(simd).unwrap();
                let mut out = placeholder(procs.len());
                let scalar = batch.finish(&procs, &mut ws, &mut out).unwrap();
                let lanes = simd.lanes();
                let expect = if lanes == 1 { 21 } else { 21 % lanes };
                assert_eq!(scalar, expect, "{simd:?} series3 {series3}");
                for (k, (o, w)) in out.iter().zip(&want).enumerate() {
                    assert_eq!(o, w, "{simd:?} series3 {series3} trial {k}");
                }
            }
        }
    }

    /// Trials that converge after different numbers of passes in one chunk: a noise-free trial
    /// (two passes) beside noisy ones (three) — each is finished at its own pass.
    #[test]
    fn lanes_stopping_at_different_passes_are_each_the_procedure() {
        let mut cfg = config(false);
        cfg.joint_max_passes = 6;
        let mut procs = procedures(&cfg, 8, 77);
        // A noise-free, error-free trial converges in two passes.
        let mut exact = Procedure::new(cfg).unwrap();
        let (g_n, w_n) = (
            cfg.site.specific_force(LocalFrame::Onhe),
            cfg.site.earth_rate(LocalFrame::Onhe),
        );
        let mut c = Attitude::from_euler(LocalFrame::Onhe, Euler::new(-1.5, 0.0, 0.0)).dcm();
        let mut t = 0.0;
        while let Some(tag) = exact.expected() {
            if tag.index > 0 {
                c = tag.series.turn_axis().turn_matrix(cfg.delta_rad) * c;
            } else if tag.series != Series::One {
                c = PlatformAxis::Z.turn_matrix(core::f64::consts::PI) * c;
            }
            let r = PositionReading {
                t_start_s: t,
                t_end_s: t + 60.0,
                ..PositionReading::from_means(c * w_n, c * g_n, 60.0)
            };
            t += 65.0;
            exact.feed(tag, &r).unwrap();
        }
        procs[3] = exact;
        let mut one = JointWorkspace::new();
        let want: Vec<_> = procs.iter().map(|p| p.finish_in(&mut one)).collect();
        batch_is(cfg, &procs, &want);
    }

    /// The σ rule ends the default workload's solve after two passes: navigation-grade
    /// datasheet terms (priors, a table prior, white and Gauss–Markov noise, quanta), the
    /// default pass limit (20). Every trial stops there by the σ rule (not the 10⁻⁵ one), and
    /// its result is the one of a two-pass limit bit for bit.
    #[test]
    fn the_sigma_rule_stops_the_default_workload_after_two_passes() {
        let cfg = config(false);
        assert_eq!(
            cfg.joint_max_passes,
            ProcedureConfig::default().joint_max_passes
        );
        let mut two = cfg;
        two.joint_max_passes = 2;
        let mut ws = JointWorkspace::new();
        for (t, p) in procedures(&cfg, 12, 0x5eed_0003).iter().enumerate() {
            let sol = run_joint(p, None, false, cfg.joint_max_passes).unwrap();
            assert_eq!((sol.passes, sol.sigma_stop), (2, true), "trial {t}");
            let mut q = Procedure::new(two).unwrap();
            while let Some(tag) = q.expected() {
                q.feed(tag, p.reading(tag.series, tag.index)).unwrap();
            }
            assert_eq!(p.finish_in(&mut ws), q.finish_in(&mut ws), "trial {t}");
        }
    }

    /// A lane the σ rule stops after two passes, in a chunk whose other lanes run on (gyro
    /// biases of 2 deg/h: the two-vector heading is ~15° off and Gauss–Newton takes more
    /// passes), keeps its point and is its scalar run bit for bit, as are the others.
    #[test]
    fn a_lane_the_sigma_rule_stops_is_its_scalar_run_beside_lanes_that_run_on() {
        let mut cfg = config(false);
        cfg.joint_max_passes = 8;
        cfg.priors.gyro_bias_rad_s = Some(2.0 * DEG_PER_HOUR);
        let mut rng = Normal(0x5eed_0004, None);
        let procs: Vec<Procedure> = (0..8)
            .map(|l| {
                let bias = if l % 2 == 0 { 0.01 } else { 2.0 } * DEG_PER_HOUR;
                trial_with_gyro_bias(&cfg, &mut rng, bias)
            })
            .collect();
        let passes: Vec<_> = procs
            .iter()
            .map(|p| {
                let sol = run_joint(p, None, false, cfg.joint_max_passes).unwrap();
                (sol.passes, sol.sigma_stop)
            })
            .collect();
        for (l, &(n, by_sigma)) in passes.iter().enumerate() {
            if l % 2 == 0 {
                assert_eq!((n, by_sigma), (2, true), "lane {l}: {passes:?}");
            } else {
                assert!((3..8).contains(&n), "lane {l}: {passes:?}");
            }
        }
        let mut one = JointWorkspace::new();
        let want: Vec<_> = procs.iter().map(|p| p.finish_in(&mut one)).collect();
        assert!(want.iter().all(|w| w.is_ok()));
        batch_is(cfg, &procs, &want);
    }

    /// A lane whose Gauss–Newton passes run out without converging (two passes for gyro
    /// biases of 2 deg/h: the two-vector heading is ~15° off) is left to the procedure, which
    /// runs the damped solve (`super::damped`) and converges it; beside it the lanes Gauss–Newton
    /// settles give their results: every lane is `Procedure::finish_in` bit for bit, at every
    /// lane width.
    #[test]
    fn a_lane_that_needs_the_damped_solve_is_the_procedure_beside_lanes_that_do_not() {
        let mut cfg = config(false);
        cfg.joint_max_passes = 2;
        cfg.priors.gyro_bias_rad_s = Some(2.0 * DEG_PER_HOUR);
        let mut rng = Normal(0x5eed_0005, None);
        let procs: Vec<Procedure> = (0..8)
            .map(|l| {
                let bias = if l % 3 == 1 { 2.0 } else { 0.01 } * DEG_PER_HOUR;
                trial_with_gyro_bias(&cfg, &mut rng, bias)
            })
            .collect();
        // Which lanes Gauss–Newton leaves, and that the damped solve settles them.
        let mut damped = 0;
        for (l, p) in procs.iter().enumerate() {
            let gn = run_joint(p, None, false, cfg.joint_max_passes).unwrap();
            let est = run_method(p, None, false, cfg.joint_max_passes, Method::Estimate).unwrap();
            if l % 3 == 1 {
                assert!(
                    converged(&gn).is_err(),
                    "lane {l}: {}",
                    gn.out_of_passes_step_sigma
                );
                assert!(est.damped_steps > 0 && est.sigma_stop, "lane {l}");
                damped += 1;
            } else {
                assert!(converged(&gn).is_ok() && est.damped_steps == 0, "lane {l}");
            }
        }
        assert_eq!(damped, 3);
        let mut one = JointWorkspace::new();
        let want: Vec<_> = procs.iter().map(|p| p.finish_in(&mut one)).collect();
        assert!(want.iter().all(|w| w.is_ok()), "{want:?}");
        let mut ws = std::boxed::Box::new(JointBatchWorkspace::new());
        for simd in Simd::ALL.into_iter().filter(|s| s.is_available()) {
            let batch = JointBatch::new(cfg).unwrap().with_simd(simd).unwrap();
            let mut out = placeholder(8);
            let alone = batch.finish(&procs, &mut ws, &mut out).unwrap();
            assert_eq!(out, want, "{simd:?}");
            // Only the lanes the damped solve settles were left to the procedure (every trial
            // without lanes).
            let expect = if simd == Simd::Scalar { 8 } else { damped };
            assert_eq!(alone, expect, "{simd:?}");
        }
    }

    /// A chunk with an incomplete procedure, one of another configuration, or one whose
    /// averaging intervals differ from the others' is left to the procedure: the same results
    /// and errors.
    #[test]
    fn chunks_the_lanes_cannot_share_are_the_procedures_own() {
        let cfg = config(false);
        let base = procedures(&cfg, 8, 99);
        let mut cases = Vec::new();
        let mut incomplete = base.clone();
        incomplete[5] = Procedure::new(cfg).unwrap();
        cases.push(incomplete);
        let mut other = base.clone();
        let mut c2 = cfg;
        c2.joint_max_passes = 2;
        let mut p = Procedure::new(c2).unwrap();
        while let Some(tag) = p.expected() {
            p.feed(tag, base[0].reading(tag.series, tag.index)).unwrap();
        }
        other[2] = p;
        cases.push(other);
        let mut shifted = base.clone();
        let mut p = Procedure::new(cfg).unwrap();
        while let Some(tag) = p.expected() {
            let mut r = *base[0].reading(tag.series, tag.index);
            r.t_start_s += 1.0;
            r.t_end_s += 1.0;
            p.feed(tag, &r).unwrap();
        }
        shifted[7] = p;
        cases.push(shifted);
        let mut ws = std::boxed::Box::new(JointBatchWorkspace::new());
        let batch = JointBatch::new(cfg).unwrap();
        for (i, procs) in cases.iter().enumerate() {
            let mut one = JointWorkspace::new();
            let want: Vec<_> = procs.iter().map(|p| p.finish_in(&mut one)).collect();
            let mut out = placeholder(8);
            let scalar = batch.finish(procs, &mut ws, &mut out).unwrap();
            assert_eq!(out, want, "case {i}");
            assert_eq!(scalar, 8, "case {i}");
        }
        assert!(matches!(
            cases[0][5].finish(),
            Err(ProcedureError::Incomplete { .. })
        ));
        // Lengths that differ are refused before anything is solved.
        assert!(matches!(
            batch.finish(&base, &mut ws, &mut placeholder(3)),
            Err(ProcedureError::InvalidConfig { .. })
        ));
        // Only the Joint model with commanded turns is batched.
        let mut paper = cfg;
        paper.model = crate::procedure::ObservationModel::Paper;
        assert!(JointBatch::new(paper).is_err());
        let mut measured = cfg;
        measured.turns = TurnSource::Measured;
        assert!(JointBatch::new(measured).is_err());
    }
}
