//! The session controller on a small exact rig written here (constant-rate turns about
//! platform axes, a perfect IMU with constant biases): its plan, its checks of the options,
//! the sessions that must fail (a bad sample, a base that never settles, a table that never
//! stops) and the ones that must end well (manual solve with a caller's workspace, the fine
//! alignment after the calibration), and the size of its state.

use nalgebra::Vector3;
use sins_core::controller::{
    Controller, ControllerConfig, ControllerError, Event, Move, SessionPlan, State,
    PAPER_REPOSITION,
};
use sins_core::filters::FilterError;
use sins_core::prelude::*;
use sins_core::procedure::{
    JointWorkspace, ObservationModel, PositionTag, ProcedureConfig, Reposition, Series,
};

mod exact_rig;
use exact_rig::{Rig, DT};

fn paper_cfg() -> ProcedureConfig {
    let mut pc = ProcedureConfig::default();
    pc.model = ObservationModel::Paper;
    pc
}

fn short(cc: &mut ControllerConfig) {
    cc.dwell_s = 3.0;
    cc.settle_s = 0.5;
}

/// Runs until done or failed (at most `max` samples); the events in order.
fn run(ctl: &mut Controller, rig: &mut Rig, max: u64) -> (Result<(), ControllerError>, Vec<Event>) {
    let mut events = Vec::new();
    for _ in 0..max {
        let s = rig.sample();
        match ctl.step(&s) {
            Ok(out) => {
                if let Some(c) = out.command() {
                    rig.command(c);
                }
                events.extend(out.event);
                if ctl.state() == State::Done {
                    return (Ok(()), events);
                }
            }
            Err(e) => return (Err(e), events),
        }
    }
    (Ok(()), events)
}

#[test]
fn the_plan_is_the_papers_schedule() {
    let mut pc = ProcedureConfig::default();
    pc.series3 = true;
    let plan = SessionPlan::new(&pc, PAPER_REPOSITION);
    assert_eq!(plan.len(), 15);
    let z = |a| {
        Some(Move {
            axis: PlatformAxis::Z,
            angle_rad: a,
        })
    };
    let delta = pc.delta_rad;
    assert_eq!(
        plan.position(0),
        Some((PositionTag::new(Series::One, 0), None))
    );
    assert_eq!(
        plan.position(4),
        Some((PositionTag::new(Series::One, 4), z(delta)))
    );
    assert_eq!(
        plan.position(5),
        Some((PositionTag::new(Series::Two, 0), z(core::f64::consts::PI)))
    );
    let x = Some(Move {
        axis: PlatformAxis::X,
        angle_rad: delta,
    });
    assert_eq!(
        plan.position(6),
        Some((PositionTag::new(Series::Two, 1), x))
    );
    // Series 3 starts where series 2 ended: no move, its own dwell.
    assert_eq!(
        plan.position(10),
        Some((PositionTag::new(Series::Three, 0), None))
    );
    assert_eq!(
        plan.position(14),
        Some((PositionTag::new(Series::Three, 4), z(delta)))
    );
    assert_eq!(plan.position(15), None);
}

#[test]
fn bad_options_are_refused_by_name() {
    let pc = ProcedureConfig::default();
    let mut cc = ControllerConfig::default();
    cc.dwell_s = 0.0;
    assert!(matches!(
        Controller::new(pc, cc),
        Err(ControllerError::InvalidConfig {
            what: "dwell_s",
            ..
        })
    ));
    let mut cc = ControllerConfig::default();
    cc.motion_rate_rad_s = f64::NAN;
    assert!(matches!(
        Controller::new(pc, cc),
        Err(ControllerError::InvalidConfig {
            what: "motion_rate_rad_s",
            ..
        })
    ));
    // The procedure ties the series with π about OZ: a controller turning π/2 would lie to it.
    let mut cc = ControllerConfig::default();
    cc.reposition[0] = Reposition {
        axis: PlatformAxis::Z,
        angle_rad: core::f64::consts::FRAC_PI_2,
    };
    let e = Controller::new(pc, cc).unwrap_err();
    assert!(matches!(e, ControllerError::InvalidConfig { .. }), "{e:?}");
    assert!(e.to_string().contains("reposition"), "{e}");
    let mut bad = pc;
    bad.n_turns = 0;
    assert!(matches!(
        Controller::new(bad, ControllerConfig::default()),
        Err(ControllerError::Procedure(_))
    ));
}

#[test]
fn a_clean_session_walks_every_state_in_order() {
    // The Consistent model keeps the tilt terms the Paper model drops (which leave it
    // 0.0015 deg/h of the Earth rate through the accelerometer biases' 2e-4 rad of tilt): on
    // exact readings it recovers the biases to rounding.
    let mut pc = paper_cfg();
    pc.model = ObservationModel::Consistent;
    let mut cc = ControllerConfig::default();
    short(&mut cc);
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    let (r, events) = run(&mut ctl, &mut rig, 100_000);
    r.unwrap();
    assert_eq!(ctl.state(), State::Done);
    // Per position: Settled, PositionDone; per move: Command, TurnStarted, TurnEnded.
    let count = |f: fn(&Event) -> bool| events.iter().filter(|e| f(e)).count();
    assert_eq!(count(|e| matches!(e, Event::Settled { .. })), 10);
    assert_eq!(count(|e| matches!(e, Event::PositionDone { .. })), 10);
    assert_eq!(count(|e| matches!(e, Event::Command { attempt: 1, .. })), 9);
    assert_eq!(count(|e| matches!(e, Event::TurnStarted { .. })), 9);
    assert_eq!(count(|e| matches!(e, Event::TurnEnded { .. })), 9);
    let tail: Vec<Event> = events[events.len() - 2..].to_vec();
    assert_eq!(tail, [Event::ReadyToSolve, Event::Done]);
    // The turns were measured to the Earth rotation's residue: the rig's turns are exact.
    for e in &events {
        if let Event::TurnEnded {
            commanded_rad,
            measured_rad,
            ..
        } = e
        {
            assert!(
                (measured_rad - commanded_rad).abs() < 1e-5,
                "{measured_rad} {commanded_rad}"
            );
        }
    }
    let cal = ctl.calibration().unwrap();
    for j in 0..3 {
        let e = cal.gyro_bias_rad_s[j].value.unwrap() - rig.bias_w[j];
        assert!(e.abs() < 1e-4 * DEG_PER_HOUR, "{j}: {e}");
    }
    let truth = Attitude::from_dcm(LocalFrame::Onhe, rig.c).unwrap();
    assert!(ctl.attitude().unwrap().error_to(&truth).angle_rad() < 1.0 * ARCSEC);
    // Done stays done, and reports no more events.
    let out = ctl.step(&rig.sample()).unwrap();
    assert_eq!(out.event, None);
}

#[test]
fn a_bad_sample_fails_the_session_with_its_index() {
    let pc = paper_cfg();
    let mut ctl = Controller::new(pc, ControllerConfig::default()).unwrap();
    let mut rig = Rig::new(&pc);
    for _ in 0..10 {
        ctl.step(&rig.sample()).unwrap();
    }
    let mut s = rig.sample();
    s.dv_m_s.y = f64::NAN;
    let e = ctl.step(&s).unwrap_err();
    assert_eq!(
        e,
        ControllerError::Sample {
            index: 10,
            source: FilterError::NonFinite { sample: 10 }
        }
    );
    assert_eq!(ctl.state(), State::Failed);
    assert_eq!(ctl.step(&rig.sample()), Err(e));
}

#[test]
fn a_base_that_never_settles_times_out() {
    let pc = paper_cfg();
    let mut cc = ControllerConfig::default();
    cc.settle_timeout_s = 20.0;
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    // The base rocks: 0.5 deg/s, changing direction every second.
    for k in 0..2100u64 {
        let mut s = rig.sample();
        let sign = if (k / 100) % 2 == 0 { 1.0 } else { -1.0 };
        s.dtheta_rad.x += sign * 0.5 * DEG * DT;
        if let Err(e) = ctl.step(&s) {
            assert!(
                matches!(e, ControllerError::NotSettled { position, waited_s }
                    if position == PositionTag::new(Series::One, 0) && (waited_s - 20.0).abs() < 0.02),
                "{e:?}"
            );
            return;
        }
    }
    panic!("no timeout: {:?}", ctl.state());
}

#[test]
fn a_table_that_never_stops_times_out() {
    let pc = paper_cfg();
    let mut cc = ControllerConfig::default();
    short(&mut cc);
    cc.max_turn_s = 30.0;
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    rig.endless_turns = true;
    let (r, events) = run(&mut ctl, &mut rig, 100_000);
    let e = r.unwrap_err();
    assert!(
        matches!(e, ControllerError::TurnTimeout { target, elapsed_s }
            if target == PositionTag::new(Series::One, 1) && elapsed_s > 30.0 && elapsed_s < 30.02),
        "{e:?}"
    );
    assert!(matches!(events.last(), Some(Event::TurnStarted { .. })));
}

#[test]
fn solve_in_a_callers_workspace_and_fine_align() {
    let pc = ProcedureConfig::default(); // Joint
    let mut cc = ControllerConfig::default();
    short(&mut cc);
    cc.solve_in_step = false;
    cc.fine_align_s = 60.0;
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    let mut ws = JointWorkspace::new();
    assert_eq!(
        ctl.solve_in(&mut ws).unwrap_err(),
        ControllerError::NotReady
    );
    // Without the solve the controller waits in Solving.
    for _ in 0..200_000 {
        let out = ctl.step(&rig.sample()).unwrap();
        if let Some(c) = out.command() {
            rig.command(c);
        }
        if ctl.state() == State::Solving && out.event.is_none() {
            break;
        }
    }
    assert_eq!(ctl.state(), State::Solving);
    assert!(ctl.calibration().is_none());
    let cal = *ctl.solve_in(&mut ws).unwrap();
    assert_eq!(cal, ctl.procedure().finish().unwrap());
    assert_eq!(ctl.state(), State::FineAligning);
    let (r, events) = run(&mut ctl, &mut rig, 10_000);
    r.unwrap();
    assert_eq!(events, [Event::Done]);
    assert_eq!(ctl.state(), State::Done);
    let fine = ctl.fine_alignment().unwrap();
    assert!((fine.elapsed_s() - 60.0).abs() < 0.011);
    // The Kalman filter started from the calibrated attitude and stayed at it: a perfect IMU
    // with the calibrated biases taken out.
    let truth = Attitude::from_dcm(LocalFrame::Onhe, rig.c).unwrap();
    let att = ctl.attitude().unwrap();
    assert!(
        att.error_to(&truth).tilt_rad() < 5.0 * ARCSEC,
        "{:?}",
        att.error_to(&truth)
    );
    assert!(
        att.error_to(&truth).angle_rad() < 1.0 * ARCMIN,
        "{:?}",
        att.error_to(&truth)
    );
}

/// The controller's state is fixed-size: the procedure's readings, an averager, two turn
/// integrators and the fine alignment's filter.
#[test]
fn the_state_is_small() {
    let size = core::mem::size_of::<Controller>();
    eprintln!("size_of::<Controller>() = {size} bytes");
    assert!(size < 64 * 1024, "{size}");
}

/// A device that reports a turn done without turning is caught at once, without waiting for
/// the start timeout, and after its retry the session fails.
#[test]
fn a_done_report_without_motion_is_a_missed_turn_at_once() {
    let pc = paper_cfg();
    let mut cc = ControllerConfig::default();
    short(&mut cc);
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    let mut commanded_at = Vec::new();
    let mut rejected_at = None;
    for k in 0..100_000u64 {
        match ctl.step(&rig.sample()) {
            Ok(out) => {
                if out.command().is_some() {
                    commanded_at.push(k);
                    ctl.ack(sins_core::controller::Ack::TurnDone {
                        encoder_angle_rad: None,
                    });
                }
                if let Some(Event::TurnRejected { fault, .. }) = out.event {
                    assert_eq!(fault, sins_core::controller::TurnFault::NoMotion);
                    rejected_at.get_or_insert(k);
                }
            }
            Err(e) => {
                assert!(
                    matches!(e, ControllerError::DeviceNotMoving { attempts: 2, waited_s, .. }
                        if waited_s < 0.02),
                    "{e:?}"
                );
                assert_eq!(commanded_at.len(), 2);
                assert_eq!(rejected_at, Some(commanded_at[0] + 1));
                return;
            }
        }
    }
    panic!("no failure");
}

proptest::proptest! {
    /// For any shape of the series (their own n and δ, series 3 or not) the plan has every
    /// position once, in the procedure's order (series by series, index 0 … n), each reached
    /// by its series' turn or by the repositioning; and the procedure accepts its positions
    /// in that order.
    #[test]
    fn the_plan_visits_every_position_in_the_procedures_order(
        n in proptest::array::uniform3(1usize..=16),
        delta_deg in proptest::array::uniform3(5.0f64..60.0),
        series3 in proptest::bool::ANY,
    ) {
        let mut pc = ProcedureConfig::default(); // Joint: series of different shapes
        pc.series3 = series3;
        pc.turn_check_rtol = None; // the readings below do not turn
        for s in 0..3 {
            pc.series_turns[s] = Some(sins_core::procedure::SeriesTurns {
                n_turns: n[s],
                delta_rad: delta_deg[s] * DEG,
            });
        }
        let plan = SessionPlan::new(&pc, PAPER_REPOSITION);
        let run = if series3 { 3 } else { 2 };
        proptest::prop_assert_eq!(plan.len(), (0..run).map(|s| n[s] + 1).sum::<usize>());
        let mut proc = sins_core::procedure::Procedure::new(pc).unwrap();
        for k in 0..plan.len() {
            let (tag, mv) = plan.position(k).unwrap();
            proptest::prop_assert_eq!(Some(tag), proc.expected());
            let s = tag.series.index();
            let expected = if tag.index > 0 {
                Some(Move { axis: tag.series.turn_axis(), angle_rad: delta_deg[s] * DEG })
            } else if s == 1 {
                Some(Move { axis: PlatformAxis::Z, angle_rad: core::f64::consts::PI })
            } else {
                None
            };
            proptest::prop_assert_eq!(mv, expected);
            let r = sins_core::filters::PositionReading::from_means(
                Vector3::new(1e-5, 5e-5, 2e-5),
                Vector3::new(0.1, 9.8, 0.2),
                10.0,
            );
            proptest::prop_assert!(proc.feed(tag, &r).is_ok());
        }
        proptest::prop_assert_eq!(plan.position(plan.len()), None);
    }
}
