//! Closed loop on the host: the session controller (`sins_core::controller`) drives the
//! simulated table (`sins_rig::device`) sample by sample — a clean session, whose calibration
//! the offline pipeline gives bit for bit on the same samples, and the fault injections, each
//! with the outcome it must give.

use sins_core::controller::{
    Command, Controller, ControllerConfig, ControllerError, Disturbance, Event, State, TurnFault,
};
use sins_core::pipeline::{calibrate_detected, calibrate_with_table, PipelineConfig};
use sins_core::procedure::{Calibration, PositionTag, ProcedureConfig, Series, TurnSource};
use sins_core::units::{ARCSEC, DEG, DEG_PER_HOUR};
use sins_rig::device::{
    run_session, Bump, FaultInjector, FaultPlan, SessionEnd, SessionError, SessionRecord,
    SimulatedTable,
};
use sins_rig::prelude::*;

const DWELL_S: f64 = 10.0;
const MAX_SAMPLES: u64 = 100_000;

/// The paper's schedule on a navigation-grade IMU and a table with random turn errors.
fn scenario() -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: DWELL_S,
            ..Default::default()
        },
    );
    sc.seed = 7;
    sc.turntable.errors.per_turn_sigma_rad = 2e-5;
    sc
}

fn controller(sc: &Scenario) -> Controller {
    controller_with(sc, ProcedureConfig::default())
}

fn controller_with(sc: &Scenario, base: ProcedureConfig) -> Controller {
    let pc = sc.procedure_config(base).unwrap();
    let mut cc = ControllerConfig::default();
    cc.dwell_s = DWELL_S;
    cc.settle_s = 1.0;
    Controller::new(pc, cc).unwrap()
}

struct Run {
    ctl: Controller,
    end: Result<SessionEnd, SessionError>,
    record: SessionRecord,
    table: FaultInjector<SimulatedTable>,
}

fn run(plan: FaultPlan, acks: bool) -> Run {
    let sc = scenario();
    let mut ctl = controller(&sc);
    let mut table = FaultInjector::new(SimulatedTable::new(&sc).unwrap().with_acks(acks), plan);
    let mut record = SessionRecord::new();
    let end = run_session(&mut ctl, &mut table, MAX_SAMPLES, |s, out| {
        record.push(s, out)
    });
    Run {
        ctl,
        end,
        record,
        table,
    }
}

/// The offline path on the session's samples with the controller's segmentation.
fn offline(r: &Run) -> Calibration {
    let pc = *r.ctl.procedure().config();
    calibrate_with_table(
        r.record.samples.iter().copied(),
        &r.record.tags,
        &PipelineConfig::new(pc),
    )
    .unwrap()
}

fn events(r: &Run) -> Vec<Event> {
    r.record.events.iter().map(|(_, e)| *e).collect()
}

/// The controller's error that ended a session that must have failed.
fn controller_error(r: &Run) -> ControllerError {
    match r.end {
        Err(SessionError::Controller(e)) => e,
        ref end => panic!("the session did not fail in its controller: {end:?}"),
    }
}

fn clean() -> Run {
    let r = run(FaultPlan::default(), false);
    assert!(r.end.is_ok(), "{:?}", r.end);
    r
}

/// Checks that a session with faults calibrated as well as the clean one: the same gyro
/// biases to 0.01 deg/h, the same tilt to 10 arcsec, the same heading within the noise of
/// two independent estimates (4σ of their difference: other samples were averaged).
fn assert_close(a: &Calibration, b: &Calibration) {
    for j in 0..3 {
        let d = a.gyro_bias_rad_s[j].correction() - b.gyro_bias_rad_s[j].correction();
        assert!(
            d.abs() < 0.01 * DEG_PER_HOUR,
            "gyro {j}: {} deg/h",
            d / DEG_PER_HOUR
        );
    }
    let e = a.attitude.error_to(&b.attitude);
    assert!(
        e.tilt_rad() < 10.0 * ARCSEC,
        "tilt {} arcsec",
        e.tilt_rad() / ARCSEC
    );
    let sigma = a
        .predicted_error_std
        .heading_rad
        .hypot(b.predicted_error_std.heading_rad);
    assert!(
        e.vertical_rad().abs() < 4.0 * sigma,
        "heading {} vs σ {sigma}",
        e.vertical_rad()
    );
}

#[test]
fn clean_session_gives_the_offline_calibration_bit_for_bit() {
    let r = clean();
    assert_eq!(r.ctl.state(), State::Done);
    let cal = *r.ctl.calibration().unwrap();
    assert_eq!(offline(&r), cal);
    // Ten positions, nine moves (eight turns and the repositioning), one command each.
    let commands: Vec<Command> = r.record.commands().collect();
    assert_eq!(commands.len(), 9);
    assert_eq!(
        commands[4],
        Command::Turn {
            axis: PlatformAxis::Z,
            angle_rad: std::f64::consts::PI
        }
    );
    let done = events(&r)
        .iter()
        .filter(|e| matches!(e, Event::PositionDone { .. }))
        .count();
    assert_eq!(done, 10);
    // The simulated table's replay: each command regenerates the samples so far.
    let (n, replayed) = (
        r.record.samples.len() as u64,
        r.table.inner().replayed_samples(),
    );
    eprintln!("{n} samples, {replayed} replayed");
    assert!(replayed > n && replayed < 9 * n, "{replayed} for {n}");
    // It calibrated: the gyro biases to a few 0.001 deg/h of the trial's, the attitude of the
    // last position to arcminutes.
    let truth_bias = Simulator::new(&scenario()).unwrap().imu().gyro.bias_rad_s;
    for j in 0..3 {
        let e = cal.gyro_bias_rad_s[j].value.unwrap() - truth_bias[j];
        assert!(
            e.abs() < 0.01 * DEG_PER_HOUR,
            "axis {j}: {} deg/h",
            e / DEG_PER_HOUR
        );
    }
    // the tilt to arcseconds, the heading within 4σ of its predicted error (0.14° with 10 s
    // dwells of a 0.002 deg/√h gyro).
    let truth = r.table.inner().truth().unwrap().attitude;
    let err = cal.attitude.error_to(&truth);
    assert!(
        err.tilt_rad() < 10.0 * ARCSEC,
        "{} arcsec",
        err.tilt_rad() / ARCSEC
    );
    let sigma = cal.predicted_error_std.heading_rad;
    assert!(sigma > 0.0 && sigma < 0.5 * DEG);
    assert!(
        err.vertical_rad().abs() < 4.0 * sigma,
        "{} vs σ {sigma}",
        err.vertical_rad()
    );
    // The samples alone (a log without the controller's segmentation: what `sins calibrate`
    // does with a record without table state) calibrate as well: other windows, the same
    // estimates within their noise.
    let samples: Vec<ImuSample> = r.record.samples.iter().map(|(s, _)| *s).collect();
    let pc = PipelineConfig::new(*r.ctl.procedure().config());
    let detected = calibrate_detected(&samples, &pc).unwrap();
    assert_close(&detected, &cal);
}

/// With the gyro-measured turns in the model (the table's angle errors drop out) the
/// controller hands the procedure the same measured turns as the offline path.
#[test]
fn measured_turns_give_the_offline_calibration_bit_for_bit() {
    let sc = scenario();
    let mut base = ProcedureConfig::default();
    base.turns = TurnSource::Measured;
    let mut ctl = controller_with(&sc, base);
    let mut table = SimulatedTable::new(&sc).unwrap();
    let mut record = SessionRecord::new();
    run_session(&mut ctl, &mut table, MAX_SAMPLES, |s, out| {
        record.push(s, out)
    })
    .unwrap();
    let cal = *ctl.calibration().unwrap();
    let pc = *ctl.procedure().config();
    let offline = calibrate_with_table(
        record.samples.iter().copied(),
        &record.tags,
        &PipelineConfig::new(pc),
    )
    .unwrap();
    assert_eq!(offline, cal);
    assert_close(&cal, clean().ctl.calibration().unwrap());
}

#[test]
fn encoder_acknowledgements_are_reported_with_every_turn() {
    let r = run(FaultPlan::default(), true);
    assert!(r.end.is_ok(), "{:?}", r.end);
    let ended: Vec<(f64, f64, Option<f64>)> = events(&r)
        .iter()
        .filter_map(|e| match *e {
            Event::TurnEnded {
                commanded_rad,
                measured_rad,
                encoder_rad,
                ..
            } => Some((commanded_rad, measured_rad, encoder_rad)),
            _ => None,
        })
        .collect();
    assert_eq!(ended.len(), 9);
    for (c, m, e) in ended {
        let e = e.expect("the table reports its encoder angle");
        // The encoder reads the realised angle (20 µrad errors), the gyros the same plus
        // their errors over the turn.
        assert!((e - c).abs() < 2e-4, "{e} vs {c}");
        assert!((m - e).abs() < 1e-3, "{m} vs {e}");
    }
    // The acknowledgements change no sample of the session.
    assert_eq!(
        *r.ctl.calibration().unwrap(),
        *clean().ctl.calibration().unwrap()
    );
}

#[test]
fn a_missed_turn_is_commanded_again() {
    let r = run(
        FaultPlan {
            drop_commands: vec![2],
            ..Default::default()
        },
        false,
    );
    assert!(r.end.is_ok(), "{:?}", r.end);
    let ev = events(&r);
    let rejected: Vec<&Event> = ev
        .iter()
        .filter(|e| matches!(e, Event::TurnRejected { .. }))
        .collect();
    assert_eq!(rejected.len(), 1);
    assert!(matches!(
        rejected[0],
        Event::TurnRejected {
            fault: TurnFault::NoMotion,
            target: PositionTag {
                series: Series::One,
                index: 3
            },
            ..
        }
    ));
    assert_eq!(r.table.commands(), 10);
    assert!(ev
        .iter()
        .any(|e| matches!(e, Event::Command { attempt: 2, .. })));
    // The same calibration as the offline path, and (up to the noise of other samples)
    // as the clean session.
    let cal = *r.ctl.calibration().unwrap();
    assert_eq!(offline(&r), cal);
    assert_close(&cal, clean().ctl.calibration().unwrap());
}

#[test]
fn a_turn_to_the_wrong_angle_is_corrected_and_a_second_one_fails() {
    // 1.3 δ: the retry turns the rest back, −0.3 δ.
    let r = run(
        FaultPlan {
            scale_commands: vec![(1, 1.3)],
            ..Default::default()
        },
        false,
    );
    assert!(r.end.is_ok(), "{:?}", r.end);
    let ev = events(&r);
    let retry: Vec<Command> = r.record.commands().collect();
    assert_eq!(retry.len(), 10);
    let Command::Turn { axis, angle_rad } = retry[2];
    assert_eq!(axis, PlatformAxis::Z);
    let delta = std::f64::consts::FRAC_PI_8;
    assert!((angle_rad + 0.3 * delta).abs() < 1e-3, "{angle_rad}");
    assert!(ev.iter().any(|e| matches!(
        e,
        Event::TurnRejected {
            fault: TurnFault::WrongAngle,
            ..
        }
    )));
    let cal = *r.ctl.calibration().unwrap();
    assert_eq!(offline(&r), cal);
    assert_close(&cal, clean().ctl.calibration().unwrap());

    // The wrong way, twice: the retry goes wrong too → a typed error after two commands.
    let r = run(
        FaultPlan {
            scale_commands: vec![(1, -1.0), (2, -1.0)],
            ..Default::default()
        },
        false,
    );
    let e = controller_error(&r);
    assert!(
        matches!(
            e,
            ControllerError::TurnFailed {
                target: PositionTag {
                    series: Series::One,
                    index: 2
                },
                attempts: 2,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(r.ctl.state(), State::Failed);
    assert_eq!(r.ctl.error(), Some(e));
}

#[test]
fn the_wrong_way_once_is_turned_back() {
    let r = run(
        FaultPlan {
            scale_commands: vec![(0, -1.0)],
            ..Default::default()
        },
        false,
    );
    assert!(r.end.is_ok(), "{:?}", r.end);
    assert!(events(&r).iter().any(|e| matches!(
        e,
        Event::TurnRejected {
            fault: TurnFault::WrongDirection,
            ..
        }
    )));
    // The retry turns 2δ: from −δ to +δ.
    let Command::Turn { angle_rad, .. } = r.record.commands().nth(1).unwrap();
    assert!(
        (angle_rad - std::f64::consts::FRAC_PI_4).abs() < 1e-3,
        "{angle_rad}"
    );
    assert_eq!(offline(&r), *r.ctl.calibration().unwrap());
}

#[test]
fn a_bump_mid_dwell_restarts_that_dwell() {
    // Position 3 (series 1) is averaged from about 1 + 3·11 + 3·3 s on: knock it half-way.
    let c = clean();
    let (start, _) = c
        .record
        .events
        .iter()
        .find(|(_, e)| {
            matches!(e, Event::Settled { position } if *position == PositionTag::new(Series::One, 3))
        })
        .copied()
        .unwrap();
    let t_bump = c.record.samples[start as usize].0.t_s + 0.5 * DWELL_S;
    let r = run(
        FaultPlan {
            bumps: vec![Bump {
                t_s: t_bump,
                duration_s: 0.2,
                rate_rad_s: 2.0 * DEG,
                force_m_s2: 1.0,
            }],
            ..Default::default()
        },
        false,
    );
    assert!(r.end.is_ok(), "{:?}", r.end);
    let restarts: Vec<Event> = events(&r)
        .into_iter()
        .filter(|e| matches!(e, Event::DwellRestarted { .. }))
        .collect();
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    let Event::DwellRestarted {
        position,
        segment,
        reason,
        restarts: n,
    } = restarts[0]
    else {
        unreachable!()
    };
    assert_eq!(position, PositionTag::new(Series::One, 3));
    assert!(matches!(reason, Disturbance::Rate | Disturbance::Force));
    assert_eq!(n, 1);
    // The dropped window has no position in the record; the dwell was averaged in full after.
    assert_eq!(r.record.tags[segment.unwrap() as usize], None);
    let done = events(&r)
        .into_iter()
        .find_map(|e| match e {
            Event::PositionDone {
                position,
                duration_s,
                ..
            } if position == PositionTag::new(Series::One, 3) => Some(duration_s),
            _ => None,
        })
        .unwrap();
    assert!((done - DWELL_S).abs() < 0.011, "{done}");
    let cal = *r.ctl.calibration().unwrap();
    assert_eq!(offline(&r), cal);
    assert_close(&cal, c.ctl.calibration().unwrap());
    // Seen with the knock's first samples.
    let (k, _) = r
        .record
        .events
        .iter()
        .find(|(_, e)| matches!(e, Event::DwellRestarted { .. }))
        .unwrap();
    let t = r.record.samples[*k as usize].0.t_s;
    assert!(t > t_bump && t < t_bump + 0.1, "{t} vs {t_bump}");
}

#[test]
fn a_device_that_never_answers_times_out_after_one_retry() {
    let r = run(
        FaultPlan {
            ignore_all: true,
            ..Default::default()
        },
        false,
    );
    let e = controller_error(&r);
    let ControllerError::DeviceNotMoving {
        target,
        attempts,
        waited_s,
    } = e
    else {
        panic!("{e:?}")
    };
    assert_eq!(target, PositionTag::new(Series::One, 1));
    assert_eq!(attempts, 2);
    let timeout = r.ctl.config().start_timeout_s;
    assert!((waited_s - timeout).abs() < 0.011, "{waited_s}");
    assert_eq!(r.table.commands(), 2);
    // It failed two timeouts after the first command, and stays failed.
    let (k_cmd, _) = r
        .record
        .events
        .iter()
        .find(|(_, e)| matches!(e, Event::Command { .. }))
        .unwrap();
    let t_cmd = r.record.samples[*k_cmd as usize].0.t_s;
    let t_end = r.record.samples.last().unwrap().0.t_s;
    assert!(
        (t_end - t_cmd - 2.0 * timeout).abs() < 0.05,
        "{}",
        t_end - t_cmd
    );
    let mut ctl = r.ctl.clone();
    let s = r.record.samples.last().unwrap().0;
    assert_eq!(ctl.step(&s), Err(e));
}

/// A power cut: the controller's state is kept (its byte snapshot, `write_snapshot`, taken at
/// a sample), the controller itself is gone; restored from the bytes (`from_snapshot`), it
/// resumes with the next sample and ends with the uninterrupted session's calibration bit for
/// bit — from a dwell and from a turn.
#[test]
fn a_session_resumed_from_a_snapshot_gives_the_same_result() {
    let c = clean();
    let reference = *c.ctl.calibration().unwrap();
    let after = |f: &dyn Fn(&Event) -> bool, k: u64| {
        c.record.events.iter().find(|(_, e)| f(e)).unwrap().0 + k
    };
    let in_dwell = after(&|e| matches!(e, Event::Settled { .. }), 300);
    let in_turn = after(&|e| matches!(e, Event::TurnStarted { .. }), 100);
    let sc = scenario();
    for (cut_at, expected) in [(in_dwell, State::Averaging), (in_turn, State::Turning)] {
        let mut table = SimulatedTable::new(&sc).unwrap();
        let snapshot = {
            let mut ctl = controller(&sc);
            let first = run_session(&mut ctl, &mut table, cut_at, |_, _| {});
            assert!(
                matches!(first, Err(SessionError::TooLong { .. })),
                "{first:?}"
            );
            let mut bytes = vec![0u8; sins_core::controller::MAX_SNAPSHOT_BYTES];
            let n = ctl.write_snapshot(&mut bytes).unwrap();
            bytes.truncate(n);
            bytes
        }; // the controller is gone, its bytes kept
        let fresh = controller(&sc);
        let (pc, cc) = (*fresh.procedure().config(), *fresh.config());
        let mut resumed = Controller::from_snapshot(pc, cc, &snapshot).unwrap();
        let state = resumed.state();
        assert_eq!(state, expected);
        run_session(&mut resumed, &mut table, MAX_SAMPLES, |_, _| {}).unwrap();
        assert_eq!(
            *resumed.calibration().unwrap(),
            reference,
            "cut in {state:?}"
        );
    }
}

/// A power cut that loses samples: in a dwell the controller sees the gap and averages that
/// position again; in a turn the measured turn is lost, a typed error.
#[test]
fn lost_samples_restart_a_dwell_and_fail_a_turn() {
    let c = clean();
    let settled = |p: PositionTag| {
        c.record
            .events
            .iter()
            .find(|(_, e)| matches!(e, Event::Settled { position } if *position == p))
            .unwrap()
            .0
    };
    // 5 s lost in the middle of series 2, position 1.
    let k = settled(PositionTag::new(Series::Two, 1)) + 500;
    let r = run(
        FaultPlan {
            lose_samples: Some((k, 500)),
            ..Default::default()
        },
        false,
    );
    assert!(r.end.is_ok(), "{:?}", r.end);
    assert!(events(&r).iter().any(|e| matches!(
        e,
        Event::DwellRestarted {
            reason: Disturbance::Gap,
            position: PositionTag {
                series: Series::Two,
                index: 1
            },
            ..
        }
    )));
    let cal = *r.ctl.calibration().unwrap();
    assert_eq!(offline(&r), cal);
    assert_close(&cal, c.ctl.calibration().unwrap());

    // 1 s lost during the repositioning.
    let (k_turn, _) = c
        .record
        .events
        .iter()
        .find(|(_, e)| {
            matches!(e, Event::TurnStarted { target } if *target == PositionTag::new(Series::Two, 0))
        })
        .unwrap();
    let r = run(
        FaultPlan {
            lose_samples: Some((k_turn + 300, 100)),
            ..Default::default()
        },
        false,
    );
    let e = controller_error(&r);
    assert!(
        matches!(
            e,
            ControllerError::SampleGap {
                state: State::Turning,
                ..
            }
        ),
        "{e:?}"
    );
}
