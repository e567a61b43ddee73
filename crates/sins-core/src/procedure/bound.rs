//! The Cramér–Rao bound of a procedure without data: what any unbiased estimator can reach on
//! a schedule with a given IMU (priors and noise), turntable and site — the tool to design a
//! schedule before running it.
//!
//! The bound is the inverse Fisher information of the joint model
//! ([`super::ObservationModel::Joint`]): the readings the schedule would give on the true
//! attitudes, weighted by the noise model of [`ProcedureConfig::noise`] (white noise, the
//! quanta, the slowly varying terms correlated across positions) and the priors of
//! [`ProcedureConfig::priors`]. It depends on the attitudes (through the Earth rate and gravity
//! in sensor axes), hence on the initial attitude, but on no measured value.

use nalgebra::Matrix3;

use super::{
    synthetic_turn, Bound, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
    MAX_POSITIONS,
};
use crate::attitude::exp_so3;
use crate::filters::PositionReading;
use crate::frame::LocalFrame;
use crate::platform::PlatformAxis;

/// The timing of a schedule of the paper's shape ([`ProcedureConfig`]'s δ, n, series 3 and
/// repositioning turns), and the attitude it starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct Design {
    /// The true attitude (ONHE → sensor) at series 1 position 0.
    pub initial_attitude: Matrix3<f64>,
    /// The averaged time at every position \[s\].
    pub dwell_s: f64,
    /// The duration of a turn of the series \[s\] (and of a repositioning turn, scaled by its
    /// angle); what gyro-measured turns integrate over.
    pub turn_s: f64,
    /// The averaged time at the positions of series 1, 2 and 3 \[s\], when they differ
    /// ([`Design::with_series_dwells`]); `None`: [`Design::dwell_s`] everywhere.
    pub series_dwell_s: Option<[f64; 3]>,
    /// Time the table stands still after every turn before the next position's averaging
    /// starts (settling) \[s\]: no reading, but the slowly varying noise terms decorrelate
    /// over it. Default 0.
    pub settle_s: f64,
    /// The duration of a turn of series 1, 2 and 3 \[s\], when their angles differ
    /// ([`ProcedureConfig::series_turns`], [`Design::with_series_turn_times`]); `None`:
    /// [`Design::turn_s`] everywhere.
    pub series_turn_s: Option<[f64; 3]>,
    /// The averaged time at every position \[s\] (`[series][position]`), when the positions
    /// of a series differ ([`Design::with_position_dwells`]); `None`: the series' dwell. Takes
    /// precedence over [`Design::series_dwell_s`].
    pub position_dwell_s: Option<[[f64; MAX_POSITIONS]; 3]>,
}

impl Design {
    /// A design: the initial attitude, the dwell and the turn duration.
    pub fn new(initial_attitude: Matrix3<f64>, dwell_s: f64, turn_s: f64) -> Self {
        Design {
            initial_attitude,
            dwell_s,
            turn_s,
            series_dwell_s: None,
            settle_s: 0.0,
            series_turn_s: None,
            position_dwell_s: None,
        }
    }

    /// The same design with its own dwell in each series \[s\] (series 1, 2, 3; the third is
    /// unused without series 3).
    pub fn with_series_dwells(mut self, dwell_s: [f64; 3]) -> Self {
        self.series_dwell_s = Some(dwell_s);
        self
    }

    /// The same design with `settle_s` of settling after every turn \[s\].
    pub fn with_settle(mut self, settle_s: f64) -> Self {
        self.settle_s = settle_s;
        self
    }

    /// The same design with its own turn duration in each series \[s\] (series 1, 2, 3).
    pub fn with_series_turn_times(mut self, turn_s: [f64; 3]) -> Self {
        self.series_turn_s = Some(turn_s);
        self
    }

    /// The same design with its own dwell at every position \[s\] (`[series][position]`;
    /// the entries beyond a series' n + 1 positions are unused).
    pub fn with_position_dwells(mut self, dwell_s: [[f64; MAX_POSITIONS]; 3]) -> Self {
        self.position_dwell_s = Some(dwell_s);
        self
    }

    /// The dwell at the positions of `series` \[s\] (without per-position dwells).
    pub fn dwell_of(&self, series: Series) -> f64 {
        self.series_dwell_s
            .map_or(self.dwell_s, |d| d[series.index()])
    }

    /// The dwell at position `tag` \[s\].
    pub fn dwell_at(&self, tag: PositionTag) -> f64 {
        match self.position_dwell_s {
            Some(d) if tag.index < MAX_POSITIONS => d[tag.series.index()][tag.index],
            _ => self.dwell_of(tag.series),
        }
    }

    /// The duration of a turn of `series` \[s\].
    pub fn turn_s_of(&self, series: Series) -> f64 {
        self.series_turn_s
            .map_or(self.turn_s, |t| t[series.index()])
    }
}

/// The Cramér–Rao bound of the schedule of `cfg` run as `design` (the model, the weights
/// and the design are described in `docs/method.md` §10). The model is always the joint one; `cfg.turns` says whether the turns are
/// commanded or gyro-measured.
///
/// Errors: [`ProcedureError::InvalidConfig`] for a bad configuration or design,
/// [`ProcedureError::TooManyUnknowns`] for a schedule beyond the fixed-size path.
pub fn cramer_rao_bound(cfg: &ProcedureConfig, design: &Design) -> Result<Bound, ProcedureError> {
    let bad = |what, value: f64| ProcedureError::InvalidConfig { what, value };
    if !(design.dwell_s > 0.0 && design.dwell_s <= super::MAX_POSITION_DURATION_S) {
        return Err(bad("design.dwell_s", design.dwell_s));
    }
    if !(design.turn_s > 0.0 && design.turn_s <= super::MAX_POSITION_DURATION_S) {
        return Err(bad("design.turn_s", design.turn_s));
    }
    if let Some(d) = design.series_dwell_s {
        if let Some(&x) = d
            .iter()
            .find(|x| !(**x > 0.0 && **x <= super::MAX_POSITION_DURATION_S))
        {
            return Err(bad("design.series_dwell_s", x));
        }
    }
    if let Some(t) = design.series_turn_s {
        if let Some(&x) = t.iter().find(|x| !(x.is_finite() && **x > 0.0)) {
            return Err(bad("design.series_turn_s", x));
        }
    }
    if !(design.settle_s.is_finite() && design.settle_s >= 0.0) {
        return Err(bad("design.settle_s", design.settle_s));
    }
    let c = design.initial_attitude;
    if !c.iter().all(|x| x.is_finite())
        || (c.transpose() * c - Matrix3::identity()).abs().max() > 1e-9
    {
        return Err(bad("design.initial_attitude (not a rotation)", f64::NAN));
    }
    let mut cfg = *cfg;
    cfg.model = super::ObservationModel::Joint;
    cfg.turn_check_rtol = None;
    let mut p = Procedure::new(cfg)?;
    let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
    let g_n = cfg.site.specific_force(LocalFrame::Onhe);
    let q = cfg.q_sensor_from_platform;
    let mut c = design.initial_attitude;
    let mut t = 0.0;
    let mut first = true;
    let series: &[Series] = if cfg.series3 {
        &[Series::One, Series::Two, Series::Three]
    } else {
        &[Series::One, Series::Two]
    };
    for &s in series {
        let turns = cfg.turns_in(s);
        for i in 0..=turns.n_turns {
            let (axis, angle) = if i > 0 {
                (s.turn_axis(), turns.delta_rad)
            } else if !first {
                match cfg.reposition[s.index() - 1] {
                    Some(r) => (r.axis, r.angle_rad),
                    None => (PlatformAxis::Z, 0.0),
                }
            } else {
                (PlatformAxis::Z, 0.0)
            };
            let mut turn = None;
            if !first {
                let step = q * axis.turn_matrix(angle) * q.transpose();
                // A repositioning turn takes the common turn's time scaled by its angle.
                let turn_s = if i > 0 {
                    design.turn_s_of(s)
                } else {
                    design.turn_s * (angle / cfg.delta_rad).abs().max(1e-3)
                };
                let c_next = step * c;
                // C_next = G C exp([ω_n×] T)  ⇒  G = C_next exp(−[ω_n×] T) Cᵀ.
                let g = c_next * exp_so3(&(-w_n * turn_s)) * c.transpose();
                turn = Some(synthetic_turn(&g, turn_s, &(c * g_n)));
                c = c_next;
                t += turn_s + design.settle_s;
            }
            first = false;
            let dwell_s = design.dwell_at(PositionTag::new(s, i));
            if !(dwell_s > 0.0 && dwell_s <= super::MAX_POSITION_DURATION_S) {
                return Err(bad("design.position_dwell_s", dwell_s));
            }
            let r = PositionReading {
                t_start_s: t,
                t_end_s: t + dwell_s,
                ..PositionReading::from_means(c * w_n, c * g_n, dwell_s)
            };
            t += dwell_s;
            p.feed_with_turn(PositionTag::new(s, i), &r, turn.as_ref())?;
        }
    }
    let mut ws = super::JointWorkspace::new();
    super::joint::bound(&p, &mut ws)
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use crate::attitude::Attitude;
    use crate::procedure::{Priors, TablePrior, TriadNoise};
    use crate::units::{DEG, DEG_PER_HOUR, G0};
    use nalgebra::{DMatrix, Vector3};
    use proptest::prelude::*;
    use std::vec::Vec;

    /// An independent forward model of the readings of the paper's schedule: parameters
    /// θ = (φ₀ 3, b_g 3, b_a 3, k_a 9, k_g 9, ε 9 turn errors) → (readings, heading at the end).
    fn forward(cfg: &ProcedureConfig, c_true0: &Matrix3<f64>, th: &[f64]) -> (Vec<f64>, f64) {
        let w_n = cfg.site.earth_rate(LocalFrame::Onhe);
        let g_n = cfg.site.specific_force(LocalFrame::Onhe);
        let v3 = |i: usize| Vector3::new(th[i], th[i + 1], th[i + 2]);
        let m3 = |i: usize| Matrix3::from_row_slice(&th[i..i + 9]);
        let (bg, ba, ka, kg) = (v3(3), v3(6), m3(9), m3(18));
        let mut c = c_true0 * exp_so3(&v3(0));
        let mut y = Vec::new();
        let mut eps = 36;
        for s in [Series::One, Series::Two] {
            let turns = cfg.turns_in(s);
            for i in 0..=turns.n_turns {
                let (axis, angle) = if i > 0 {
                    (s.turn_axis(), turns.delta_rad)
                } else if s == Series::Two {
                    (PlatformAxis::Z, core::f64::consts::PI)
                } else {
                    (PlatformAxis::Z, 0.0)
                };
                if angle != 0.0 {
                    c = axis.turn_matrix(angle + th[eps]) * c;
                    eps += 1;
                }
                let w = (Matrix3::identity() + kg) * (c * w_n) + bg;
                let f = (Matrix3::identity() + ka) * (c * g_n) + ba;
                y.extend(w.iter().chain(f.iter()).copied());
            }
        }
        let h = Attitude::from_dcm_unchecked(LocalFrame::Onhe, c)
            .euler()
            .heading_rad;
        (y, h)
    }

    /// Per-series dwells equal to the common dwell change nothing; a longer series 2 improves
    /// the accelerometer biases it calibrates; settling alone (no slow noise) changes nothing.
    #[test]
    fn series_dwells_and_settling() {
        let mut cfg = ProcedureConfig::default();
        let mut pr = Priors::none();
        pr.gyro_bias_rad_s = Some(0.01 * DEG_PER_HOUR);
        cfg.priors = pr;
        cfg.noise.gyro = TriadNoise::white(0.002 * DEG / 60.0);
        cfg.noise.accel = TriadNoise::white(5e-6 * G0);
        let c0 = Attitude::from_euler(
            LocalFrame::Onhe,
            crate::attitude::Euler::new(-90.0 * DEG, 0.0, 0.0),
        )
        .dcm();
        let d = Design::new(c0, 60.0, 3.0);
        let b = cramer_rao_bound(&cfg, &d).unwrap();
        let same = cramer_rao_bound(&cfg, &d.with_series_dwells([60.0; 3])).unwrap();
        assert_eq!(b, same);
        let settled = cramer_rao_bound(&cfg, &d.with_settle(5.0)).unwrap();
        assert_eq!(b, settled);
        let long2 = cramer_rao_bound(&cfg, &d.with_series_dwells([60.0, 240.0, 60.0])).unwrap();
        assert!(long2.accel_bias_m_s2[1] < 0.9 * b.accel_bias_m_s2[1]);
        for bad in [0.0, -1.0, f64::NAN] {
            assert!(cramer_rao_bound(&cfg, &d.with_series_dwells([60.0, bad, 60.0])).is_err());
            assert!(
                cramer_rao_bound(&cfg, &d.with_settle(if bad == 0.0 { -2.0 } else { bad }))
                    .is_err()
            );
        }
    }

    /// The σ of `b` against the inverse Fisher information assembled from the numerically
    /// differentiated, independent forward model, with the priors of the test and white
    /// noise over each position's dwell (`dwells`, in feeding order).
    #[allow(clippy::too_many_arguments)]
    fn check_against_fisher(
        cfg: &ProcedureConfig,
        c0: &Matrix3<f64>,
        b: &Bound,
        dwells: &[f64],
        (arw, vrw): (f64, f64),
        (sbg, sba, ssa, ssg, smis, sturn): (f64, f64, f64, f64, f64, f64),
    ) -> Result<(), TestCaseError> {
        // φ₀ 3, b_g 3, b_a 3, k_a 9, k_g 9, one error per turn (repositioning included).
        let turns = cfg.turns_in(Series::One).n_turns + cfg.turns_in(Series::Two).n_turns + 1;
        let n = 36 + turns;
        let mut sig = std::vec![0.0; n];
        for s in &mut sig[3..6] {
            *s = sbg;
        }
        for s in &mut sig[6..9] {
            *s = sba;
        }
        for i in 0..9 {
            sig[9 + i] = if i % 4 == 0 { ssa } else { smis };
            sig[18 + i] = if i % 4 == 0 { ssg } else { smis };
        }
        for s in sig.iter_mut().skip(36) {
            *s = sturn;
        }
        // Numerical Jacobian (central differences) of readings and heading.
        let th0 = std::vec![0.0; n];
        let (y0, _) = forward(cfg, c0, &th0);
        let m = y0.len();
        prop_assert_eq!(m, 6 * dwells.len());
        let mut j = DMatrix::<f64>::zeros(m, n);
        let mut gh = DMatrix::<f64>::zeros(1, n);
        for k in 0..n {
            let step = if k < 3 {
                1e-6
            } else {
                1e-3 * sig[k].max(1e-12)
            };
            let (mut tp, mut tm) = (th0.clone(), th0.clone());
            tp[k] += step;
            tm[k] -= step;
            let (yp, hp) = forward(cfg, c0, &tp);
            let (ym, hm) = forward(cfg, c0, &tm);
            for r in 0..m {
                j[(r, k)] = (yp[r] - ym[r]) / (2.0 * step);
            }
            gh[(0, k)] = crate::attitude::wrap_pi(hp - hm) / (2.0 * step);
        }
        // Weights: white noise over the dwell and the floors (as the model's rows).
        let mut fisher = DMatrix::<f64>::zeros(n, n);
        for r in 0..m {
            let gyro = r % 6 < 3;
            let (d, fl) = if gyro {
                (arw, cfg.gyro_floor_rad_s)
            } else {
                (vrw, cfg.accel_floor_m_s2)
            };
            let w = 1.0 / (d * d / dwells[r / 6] + fl * fl);
            let jr = j.row(r);
            fisher += jr.transpose() * jr * w;
        }
        for k in 3..n {
            fisher[(k, k)] += 1.0 / (sig[k] * sig[k]);
        }
        let p = fisher.try_inverse().unwrap();
        let sh = (&gh * &p * gh.transpose())[(0, 0)].sqrt();
        prop_assert!(
            (b.euler_std.heading_rad / sh - 1.0).abs() < 2e-3,
            "heading {} vs {}",
            b.euler_std.heading_rad,
            sh
        );
        for i in 0..3 {
            let s = p[(3 + i, 3 + i)].sqrt();
            prop_assert!(
                (b.gyro_bias_rad_s[i] / s - 1.0).abs() < 2e-3,
                "gyro {i}: {} vs {}",
                b.gyro_bias_rad_s[i],
                s
            );
            let s = p[(6 + i, 6 + i)].sqrt();
            prop_assert!(
                (b.accel_bias_m_s2[i] / s - 1.0).abs() < 2e-3,
                "accel {i}: {} vs {}",
                b.accel_bias_m_s2[i],
                s
            );
            let s = p[(9 + 4 * i, 9 + 4 * i)].sqrt();
            prop_assert!(
                (b.accel_scale[i] / s - 1.0).abs() < 2e-3,
                "accel scale {i}: {} vs {}",
                b.accel_scale[i],
                s
            );
        }
        Ok(())
    }

    /// The test's IMU: white noise (ARW, VRW) and the priors (b_g, b_a, k_a, k_g, δ, turn).
    const NOISE: (f64, f64) = (0.002 * DEG / 60.0, 5e-6 * G0);
    const PRIORS: (f64, f64, f64, f64, f64, f64) =
        (0.01 * DEG_PER_HOUR, 25e-6 * G0, 20e-6, 5e-6, 10e-6, 1e-4);

    fn test_config(lat_deg: f64) -> ProcedureConfig {
        let (arw, vrw) = NOISE;
        let (sbg, sba, ssa, ssg, smis, sturn) = PRIORS;
        let mut cfg = ProcedureConfig {
            site: crate::frame::Site::new(lat_deg * DEG, 0.0).unwrap(),
            ..Default::default()
        };
        let mut pr = Priors::none();
        pr.gyro_bias_rad_s = Some(sbg);
        pr.accel_bias_m_s2 = Some(sba);
        pr.accel_scale = Some(ssa);
        pr.gyro_scale = Some(ssg);
        pr.gyro_misalignment_rad = Some(smis);
        pr.accel_misalignment_rad = Some(smis);
        pr.table = Some(TablePrior::new(sturn, 0.0, 0.0));
        cfg.priors = pr;
        cfg.noise.gyro = TriadNoise::white(arw);
        cfg.noise.accel = TriadNoise::white(vrw);
        cfg
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(8))]
        /// The bound equals the inverse Fisher information assembled from a numerically
        /// differentiated, independent forward model.
        #[test]
        fn bound_is_the_inverse_fisher_information(
            lat in 20.0f64..70.0,
            heading0 in -100.0f64..-80.0,
            dwell in 30.0f64..300.0,
        ) {
            let cfg = test_config(lat);
            let c0 = Attitude::from_euler(LocalFrame::Onhe, crate::attitude::Euler::new(heading0 * DEG, 0.2 * DEG, -0.1 * DEG)).dcm();
            let b = cramer_rao_bound(&cfg, &Design::new(c0, dwell, 3.0)).unwrap();
            let dwells = std::vec![dwell; 2 * (cfg.n_turns + 1)];
            check_against_fisher(&cfg, &c0, &b, &dwells, NOISE, PRIORS)?;
        }

        /// The same with each series' own n and δ and each position's own dwell (what the
        /// planner's stages 2 and 3 design).
        #[test]
        fn bound_with_own_turns_and_dwells_is_the_inverse_fisher_information(
            lat in 20.0f64..70.0,
            n1 in 1usize..=6,
            n2 in 1usize..=5,
            d1 in prop_oneof![Just(core::f64::consts::FRAC_PI_8), Just(core::f64::consts::FRAC_PI_2), 0.3f64..2.0],
            d2 in prop_oneof![Just(core::f64::consts::FRAC_PI_4), 0.3f64..2.0],
            dwell_seed in proptest::collection::vec(20.0f64..400.0, 13),
        ) {
            let mut cfg = test_config(lat);
            cfg.model = super::super::ObservationModel::Joint;
            cfg.n_turns = n1;
            cfg.delta_rad = d1;
            cfg.series_turns[1] = Some(super::super::SeriesTurns { n_turns: n2, delta_rad: d2 });
            let c0 = Attitude::from_euler(LocalFrame::Onhe, crate::attitude::Euler::new(-95.0 * DEG, 0.2 * DEG, -0.1 * DEG)).dcm();
            let mut pd = [[0.0; MAX_POSITIONS]; 3];
            let mut dwells = std::vec::Vec::new();
            let mut it = dwell_seed.iter();
            for (k, n) in [n1, n2].into_iter().enumerate() {
                for slot in pd[k].iter_mut().take(n + 1) {
                    *slot = *it.next().unwrap();
                    dwells.push(*slot);
                }
            }
            let d = Design::new(c0, 60.0, 3.0).with_series_turn_times([3.0, 5.0, 3.0]).with_position_dwells(pd);
            let b = cramer_rao_bound(&cfg, &d).unwrap();
            check_against_fisher(&cfg, &c0, &b, &dwells, NOISE, PRIORS)?;
        }
    }

    /// Own turns equal to the common ones and per-position dwells equal to the series' dwell
    /// change nothing; the `Paper` and `Consistent` models refuse series of other shapes.
    #[test]
    fn own_turns_and_dwells_equal_to_the_common_change_nothing() {
        let cfg = test_config(50.0);
        let c0 = Attitude::from_euler(
            LocalFrame::Onhe,
            crate::attitude::Euler::new(-90.0 * DEG, 0.0, 0.0),
        )
        .dcm();
        let d = Design::new(c0, 60.0, 3.0).with_series_dwells([60.0, 90.0, 60.0]);
        let b = cramer_rao_bound(&cfg, &d).unwrap();
        let mut same = cfg;
        same.series_turns = [Some(super::super::SeriesTurns {
            n_turns: cfg.n_turns,
            delta_rad: cfg.delta_rad,
        }); 3];
        assert!(same.uniform_turns());
        let mut pd = [[60.0; MAX_POSITIONS]; 3];
        pd[1] = [90.0; MAX_POSITIONS];
        let d2 = d.with_position_dwells(pd).with_series_turn_times([3.0; 3]);
        assert_eq!(cramer_rao_bound(&same, &d2).unwrap(), b);
        let mut other = cfg;
        other.series_turns[1] = Some(super::super::SeriesTurns {
            n_turns: 3,
            delta_rad: 0.5,
        });
        assert!(!other.uniform_turns());
        for m in [
            super::super::ObservationModel::Paper,
            super::super::ObservationModel::Consistent,
        ] {
            other.model = m;
            assert!(matches!(
                other.validate(),
                Err(ProcedureError::InvalidConfig { what, .. }) if what.starts_with("series_turns")
            ));
        }
        other.model = super::super::ObservationModel::Joint;
        assert!(other.validate().is_ok());
        // Series 3 off: its own turns do not matter.
        let mut s3 = cfg;
        s3.model = super::super::ObservationModel::Paper;
        s3.series_turns[2] = Some(super::super::SeriesTurns {
            n_turns: 2,
            delta_rad: 0.5,
        });
        assert!(s3.validate().is_ok());
        let mut pd_bad = pd;
        pd_bad[0][2] = -1.0;
        assert!(cramer_rao_bound(&cfg, &d.with_position_dwells(pd_bad)).is_err());
        assert!(cramer_rao_bound(&cfg, &d.with_series_turn_times([3.0, f64::NAN, 3.0])).is_err());
    }
}
