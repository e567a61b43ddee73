//! The damped fallback of the joint solve: Levenberg–Marquardt on the same whitened normal
//! equations, for a problem whose Gauss–Newton passes ran out without converging
//! ([`super::solve::converged`]; the consumer MEMS grade, heading σ ≈ 30°, far from linear,
//! where a few trials in 400 swing or diverge).
//!
//! From the same start as Gauss–Newton, each step solves `(N + λ diag N) h = b` — N, b the
//! normal matrix (priors included) and gradient of the pass ([`lane::normal_equations`]) — and
//! is taken only when it lowers the cost Gauss–Newton minimises: the squared norm of the
//! whitened residuals of the readings (each axis's over the positions by its noise factor, as
//! the rows are whitened), of the measured turns' ties to the commanded ones and of the
//! priors (`Σ P₀⁻¹ x̂²` and the commanded turns' block). Marquardt's scaling (`diag N`, not the
//! identity): in the solver's scaled units a proper prior's unknown has information ≥ 1 and a
//! flat one 10⁻⁶, and the data add orders of magnitude more to some than to others, so one λ
//! times the identity would either leave the weakly determined heading undamped or freeze the
//! well determined biases;
//! `diag N` damps each unknown in proportion to what determines it (what Ceres's
//! Levenberg–Marquardt does with `diag JᵀJ`, as imu_tk and imucal run it). λ follows Nielsen's
//! rule (Madsen, Nielsen & Tingleff, *Methods for non-linear least squares problems*, 2004,
//! eq. 3.16 and §3.2): after a step with gain ratio ϱ (the cost's decrease over the decrease
//! the damped model predicts) λ ← λ·max(1/3, 1 − (2ϱ − 1)³); after a refused one λ ← λ·ν,
//! ν ← 2ν.
//!
//! It stops as Gauss–Newton does, on the undamped step at the current point: at every accepted
//! point it factors N alone, and when that step is below [`super::solve::STOP_STEP_SIGMA`] of
//! every σ (or below 10⁻⁵ of every unit) it takes that step and returns — so the covariance is
//! the undamped N⁻¹ at the last linearisation point, as Gauss–Newton's (the damped
//! `(N + λ diag N)⁻¹` is smaller than what the data support), and σ keeps its meaning. With
//! gyro-measured turns Gauss–Newton's Jacobian takes the error rotations' `exp` as linear, so
//! its point is not quite the cost's minimum: within a quarter σ the damped solve hands over to
//! Gauss–Newton's own passes until the contraction rule ([`super::solve::contracted`]) holds,
//! and only if such a pass leaves the quarter σ (Gauss–Newton does not settle there) does the
//! quarter-σ rule end the damped steps. It tries at most [`DAMPED_STEPS_PER_PASS`] steps per
//! pass allowed (`ProcedureConfig::joint_max_passes`), the handed-over passes included, so a
//! configuration that asks for few passes still refuses what they cannot settle.
//!
//! Cost: two linearisations (walks, rows, normal equations) per damped step — one at the
//! trial point for its cost, whose normal equations serve the next undamped check when the
//! step is taken, one to restore N at the current point after the check's (or a refused
//! step's) factorisation — and no storage beyond Gauss–Newton's scratch.

use super::lane::{self, Shared};
use super::solve::{
    contracted, noise_factors, solution_from, tiny_step, turn_block_inverse, walk_rows,
    within_sigma, JointSolution, MAX_TURN_COLS,
};
use super::*;

/// λ of the first damped step, relative to the diagonal of N. Gauss–Newton itself (λ = 0) has
/// run out of passes from this start: the first steps are shortened by about 10⁻³ and λ grows
/// as steps are refused.
pub(super) const DAMPED_START_LAMBDA: f64 = 1e-3;

/// The damped solve tries at most this many steps per Gauss–Newton pass allowed
/// (`ProcedureConfig::joint_max_passes`, 20 by default: 80 steps). Its steps converge
/// linearly far from the solution (each takes 30–60 % of the cost: the model is far from
/// linear in the heading there): the consumer grade's trials that Gauss–Newton does not settle
/// in 20 passes take 19–51 steps (8 of them in 3200 trials, seeds 0–7).
pub(super) const DAMPED_STEPS_PER_PASS: usize = 4;

/// Above this λ a damped step is the gradient scaled by less than 10⁻¹² of N's diagonal: the
/// cost does not fall along it (rounding), and the damped solve gives up.
const DAMPED_MAX_LAMBDA: f64 = 1e12;

/// The damped solve (see the module's notes) of the problem `pb` from `c0`, `free_c` (the
/// start Gauss–Newton took) within `max_steps` damped steps, in the scratch `sc`. `Ok(None)`
/// when it does not converge within them (or λ exceeds [`DAMPED_MAX_LAMBDA`]).
pub(super) fn solve_damped(
    pb: &Problem<'_, '_>,
    part: &Partition,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    max_steps: usize,
    sc: &mut Scratch<'_>,
) -> Result<Option<JointSolution>, ProcedureError> {
    let k = pb.layout.k;
    if pb.np > MAX_FIXED_POSITIONS || !sc.fits(pb.np, part) || sc.r.len() < 6 * pb.np * pb.np {
        return Err(ProcedureError::TooManyUnknowns {
            needed: pb.np.max(k),
            max: MAX_UNKNOWNS,
        });
    }
    with_linearisation(pb, part, sc, |lin| damped_in(lin, c0, free_c, max_steps))?
}

/// `f` on the linearisation of `pb` in the scratch `sc` (the noise factors and the commanded
/// turns' prior block set up as [`super::solve::solve_problem`] sets them up).
fn with_linearisation<R>(
    pb: &Problem<'_, '_>,
    part: &Partition,
    sc: &mut Scratch<'_>,
    f: impl FnOnce(&mut Linearisation<'_, '_, '_>) -> R,
) -> Result<R, ProcedureError> {
    let l = pb.layout;
    let Scratch { n, h, r, key, turn } = sc;
    let (diagonal, shared) = noise_factors(pb, r, key.as_deref_mut())?;
    let turn_own;
    let (turn_inv, nt): (&[f64], usize) = match turn.as_deref_mut() {
        Some(tc) => {
            let nt = tc.get(pb.cfg, l)?;
            (&tc.inv, nt)
        }
        None => {
            let mut own = [0.0f64; MAX_TURN_COLS * MAX_TURN_COLS];
            let nt = turn_block_inverse(pb.cfg, l, &mut own)?;
            turn_own = own;
            (&turn_own, nt)
        }
    };
    let sh = Shared {
        r,
        diagonal,
        shared,
        turn_inv,
        nt,
    };
    let mut lin = Linearisation {
        pb,
        part,
        sh: &sh,
        n: &mut n[..],
        h: &mut h[..],
        nll: [0.0; LOCAL_STORE],
        rhs: [0.0; MAX_UNKNOWNS],
        chain: [[0.0; MAX_UNKNOWNS]; 3],
    };
    Ok(f(&mut lin))
}

/// The cost (see the module's notes) at `nom` (the tests' check of it).
#[cfg(test)]
pub(super) fn cost_at(
    pb: &Problem<'_, '_>,
    part: &Partition,
    nom: &Nominal,
    sc: &mut Scratch<'_>,
) -> Result<f64, ProcedureError> {
    with_linearisation(pb, part, sc, |lin| lin.at(nom).0)
}

/// The damped solve's steps (see [`solve_damped`]).
fn damped_in(
    lin: &mut Linearisation<'_, '_, '_>,
    c0: Matrix3<f64>,
    free_c: &[Matrix3<f64>; MAX_ALL_POSITIONS],
    max_steps: usize,
) -> Result<Option<JointSolution>, ProcedureError> {
    let (pb, part) = (lin.pb, lin.part);
    let k = pb.layout.k;
    let sigma_rule = !pb.has_measured_turns();
    let mut nom = Nominal::start(c0, free_c);
    let (mut cost, mut cond) = lin.at(&nom);
    let (mut lambda, mut nu) = (DAMPED_START_LAMBDA, 2.0f64);
    let max_steps = DAMPED_STEPS_PER_PASS * max_steps.max(1);
    // The last undamped step taken and how many were taken in a row (the contraction rule's).
    let mut prev = [0.0f64; MAX_UNKNOWNS];
    let mut run = 0usize;
    let mut unsettled = false;
    // Whether the current point's undamped step is still to be checked (its normal equations
    // are in the buffers).
    let mut check = false;
    let mut tried = 0usize;
    loop {
        if check {
            // Gauss–Newton's step and σ at the current point: its stopping rules.
            let mut dx = [0.0f64; MAX_UNKNOWNS];
            let sdiag = lin.undamped(&mut dx)?;
            let tiny = tiny_step(1, &dx[..k]);
            let small = within_sigma(part, &dx[..k], &sdiag);
            let rule = if sigma_rule || unsettled {
                small
            } else {
                run >= 1 && contracted(part, &dx[..k], &prev[..k], &sdiag)
            };
            if tiny || rule {
                apply_step(pb, &mut nom, &dx[..k]);
                let mut sol = solution_from(pb, part, &nom, &sdiag, &*lin.h, cond);
                sol.passes = tried + 1;
                sol.sigma_stop = rule && !tiny;
                sol.damped_steps = tried;
                return Ok(Some(sol));
            }
            if small && !unsettled && tried < max_steps {
                // Gyro-measured turns, within a quarter σ: Gauss–Newton's own passes from
                // here, as many as the contraction rule asks for. Its Jacobian takes the error
                // rotations' `exp` as linear over a turn, so its point is not quite the cost's
                // minimum (by up to 0.1 σ on the reference's random designs), where the damped
                // steps would end without the rate the rule looks for; Gauss–Newton's point is
                // the estimate, as when Gauss–Newton converges alone.
                apply_step(pb, &mut nom, &dx[..k]);
                prev[..k].copy_from_slice(&dx[..k]);
                run += 1;
                tried += 1;
                (cost, cond) = lin.at(&nom);
                continue;
            }
            // A Gauss–Newton pass from within a quarter σ that leaves it: Gauss–Newton does
            // not settle here (its steps swing by 2–4 σ on one random design of the reference
            // test, as on the consumer grade). The damped steps go on, and the quarter-σ rule
            // ends them, as with commanded turns.
            unsettled |= run >= 1;
            run = 0;
            check = false;
            // The check's factorisation overwrote N: again at the same point (the same cost
            // and figure).
            lin.at(&nom);
        }
        if tried >= max_steps || !cost.is_finite() {
            return Ok(None);
        }
        tried += 1;
        // (N + λ diag N) h = b, and the decrease the damped model predicts, hᵀ(b + λ diag(N) h)
        // (Madsen et al. eq. 3.9 for this cost, twice their F).
        let mut d = [0.0f64; MAX_UNKNOWNS];
        let b = lin.rhs;
        let mut step = [0.0f64; MAX_UNKNOWNS];
        lin.damped(lambda, &mut d, &mut step)?;
        let predicted: f64 = (0..k)
            .map(|s| step[s] * (b[s] + lambda * d[s] * step[s]))
            .sum();
        let mut dx = [0.0f64; MAX_UNKNOWNS];
        for c in 0..k {
            dx[c] = step[part.sidx[c]];
        }
        let mut trial = nom;
        apply_step(pb, &mut trial, &dx[..k]);
        let (trial_cost, trial_cond) = lin.at(&trial);
        if trial_cost < cost {
            let gain = (cost - trial_cost) / predicted;
            let x = 2.0 * gain - 1.0;
            lambda *= (1.0 - x * x * x).max(1.0 / 3.0);
            nu = 2.0;
            (nom, cost, cond) = (trial, trial_cost, trial_cond);
            check = true;
        } else {
            lambda *= nu;
            nu *= 2.0;
            if lambda > DAMPED_MAX_LAMBDA {
                return Ok(None);
            }
            lin.at(&nom);
        }
    }
}

/// The buffers of a linearisation: the scratch's normal blocks (`n`) and rows (`h`), the local
/// blocks, the gradient (then the step) and the chain's Jacobian.
struct Linearisation<'a, 'p, 'q> {
    pb: &'a Problem<'p, 'q>,
    part: &'a Partition,
    sh: &'a Shared<'a>,
    n: &'a mut [f64],
    h: &'a mut [f64],
    nll: [f64; LOCAL_STORE],
    rhs: [f64; MAX_UNKNOWNS],
    chain: [[f64; MAX_UNKNOWNS]; 3],
}

impl Linearisation<'_, '_, '_> {
    /// The normal equations at `nom` into the buffers (unfactored; the gradient in `rhs`), and
    /// the cost there (see the module's notes) with the conditioning figure of N.
    fn at(&mut self, nom: &Nominal) -> (f64, f64) {
        let (pb, part, sh) = (self.pb, self.part, self.sh);
        let l = pb.layout;
        let (k, np, g) = (l.k, pb.np, part.g);
        let ngg = &mut self.n[..g * g];
        lane::zero_lower(ngg, g);
        self.rhs[..k].iter_mut().for_each(|x| *x = 0.0);
        let (rows, _) = triad_layout(np, part);
        let mut fu = Fusion {
            ngg,
            rhs: &mut self.rhs[..g],
            assemble: true,
            cost: 0.0,
        };
        let h = &mut *self.h;
        walk_rows(pb, part, nom, &rows, &mut fu, &mut self.chain, h);
        let mut cost = fu.cost;
        // The readings' residuals (each row's after its unknowns) whitened axis by axis, as
        // the rows are (`lane::normal_equations` whitens them in place next).
        let pp = np * np;
        for t in 0..2 {
            let v = (rows[t + 1] - rows[t]) / np;
            for i in 0..3 {
                let axis = 3 * t + i;
                let mut y = [0.0f64; MAX_FIXED_POSITIONS];
                for (j, yj) in y.iter_mut().enumerate().take(np) {
                    *yj = h[rows[t] + j * v + 3 * g + i];
                }
                let f = &sh.r[axis * pp..(axis + 1) * pp];
                lane::whiten::<f64>(&mut y[..np], f, np, sh.diagonal[axis]);
                cost += y[..np].iter().map(|x| x * x).sum::<f64>();
            }
        }
        // The priors: the terms whose gradient the normal equations take (−P₀⁻¹ x̂).
        let total = &nom.total;
        for c in 0..k {
            cost += l.info[c] * total[c] * total[c];
        }
        let nt = sh.nt;
        for m in 0..nt {
            for q in 0..nt {
                let (cm, cq) = (l.turn_cols[m].0, l.turn_cols[q].0);
                cost += total[cm] * sh.turn_inv[m * nt + q] * total[cq];
            }
        }
        let cond = lane::normal_equations::<f64>(
            part,
            l,
            np,
            g,
            sh,
            h,
            self.n,
            &mut self.nll,
            &mut self.rhs,
            |c| total[c],
        );
        (cost, cond)
    }

    /// The diagonal of N (solver order) into `d`.
    fn diagonal(&self, d: &mut [f64; MAX_UNKNOWNS]) {
        let g = self.part.g;
        for (s, x) in d.iter_mut().enumerate().take(self.pb.layout.k) {
            *x = if s < g {
                self.n[s * g + s]
            } else {
                self.nll[self.local_at(s)]
            };
        }
    }

    /// Where solver index `s` (a local unknown) has its diagonal in `nll`.
    fn local_at(&self, s: usize) -> usize {
        let part = self.part;
        let a = super::solve::local_axis(part, s - part.g);
        let li = s - part.g - part.off[a];
        a * blocks::MAX_LOCAL * blocks::MAX_LOCAL + li * blocks::MAX_LOCAL + li
    }

    /// Factors the normal equations in the buffers and solves them into `rhs`.
    fn factor_solve(&mut self) -> Result<(), ProcedureError> {
        let (part, g, k) = (self.part, self.part.g, self.pb.layout.k);
        let (ngg, nlg) = self.n[..g * k].split_at_mut(g * g);
        let mut fail = [lane::OK];
        lane::factor::<f64>(part, g, ngg, nlg, &mut self.nll, &mut fail);
        if fail[0] != lane::OK {
            return Err(super::solve::not_positive(fail[0]));
        }
        lane::solve::<f64>(part, g, ngg, nlg, &self.nll, &mut self.rhs[..k]);
        Ok(())
    }

    /// The undamped (Gauss–Newton) step of the normal equations in the buffers into `dx`
    /// (layout order), and the diagonal of N⁻¹ (scaled, solver order) returned, with L_g⁻¹ in
    /// `h` (for [`solution_from`]). The buffers' N is factored.
    fn undamped(
        &mut self,
        dx: &mut [f64; MAX_UNKNOWNS],
    ) -> Result<[f64; MAX_UNKNOWNS], ProcedureError> {
        self.factor_solve()?;
        let (part, g, k) = (self.part, self.part.g, self.pb.layout.k);
        for c in 0..k {
            dx[c] = self.rhs[part.sidx[c]];
        }
        let mut sdiag = [0.0f64; MAX_UNKNOWNS];
        let (ngg, nlg) = self.n[..g * k].split_at(g * g);
        blocks::inverse_diagonal::<f64>(part, ngg, nlg, &self.nll, self.h, &mut sdiag);
        Ok(sdiag)
    }

    /// The damped step `(N + λ diag N)⁻¹ b` (solver order) of the normal equations in the
    /// buffers into `step`, with N's diagonal in `d`. The buffers' N is factored.
    fn damped(
        &mut self,
        lambda: f64,
        d: &mut [f64; MAX_UNKNOWNS],
        step: &mut [f64; MAX_UNKNOWNS],
    ) -> Result<(), ProcedureError> {
        let (g, k) = (self.part.g, self.pb.layout.k);
        self.diagonal(d);
        for (s, ds) in d.iter().enumerate().take(k) {
            if s < g {
                self.n[s * g + s] += lambda * ds;
            } else {
                let at = self.local_at(s);
                self.nll[at] += lambda * ds;
            }
        }
        self.factor_solve()?;
        step[..k].copy_from_slice(&self.rhs[..k]);
        Ok(())
    }
}
