//! The controller built in place (`Controller::unconfigured`, `const`, then
//! `Controller::configure`), as a firmware builds it in a `static` so that no copy of it is
//! built on the stack: it is `Controller::new`'s controller field for field and runs the same
//! whole closed-loop session bit for bit (commands, events, roles, segments, calibration,
//! fine alignment), also when it is reconfigured after a session that ended, failed or was
//! cut off in any state; bad options are the typed errors `new` gives and leave the
//! controller as it was; an unconfigured controller refuses every sample. The same for
//! `Procedure::configure` against `Procedure::new`, and for `Controller::restore_snapshot`
//! (the byte snapshot restored in place) against `Controller::from_snapshot`.

use nalgebra::Vector3;
use proptest::prelude::*;
use sins_core::controller::{
    Ack, Controller, ControllerConfig, ControllerError, SnapshotError, State, StepOutput,
};
use sins_core::filters::PositionReading;
use sins_core::prelude::*;
use sins_core::procedure::{
    Calibration, ObservationModel, PositionTag, Procedure, ProcedureConfig, ProcedureError, Series,
};
use sins_core::sample::ImuSample;

mod exact_rig;
use exact_rig::Rig;

/// `const`: a controller can be a `static`'s initialiser (a firmware's, in a
/// `static_cell::ConstStaticCell`). A `static` also needs it to be `Sync`.
static UNCONFIGURED: Controller = Controller::unconfigured();

/// The paper's model with a short dwell and a fine alignment after the solve: every part of
/// the controller's state is used (the fine alignment's filter too).
fn configs() -> (ProcedureConfig, ControllerConfig) {
    let mut pc = ProcedureConfig::default();
    pc.model = ObservationModel::Paper;
    let mut cc = ControllerConfig::default();
    cc.dwell_s = 3.0;
    cc.settle_s = 0.5;
    cc.fine_align_s = 20.0;
    cc.align.gyro_arw_rad_sqrt_s = 0.005 * DEG_PER_SQRT_HOUR;
    (pc, cc)
}

/// Other options: series 3, longer dwells, no fine alignment.
fn other_configs() -> (ProcedureConfig, ControllerConfig) {
    let mut pc = ProcedureConfig::default();
    pc.model = ObservationModel::Paper;
    pc.series3 = true;
    pc.n_turns = 3;
    let mut cc = ControllerConfig::default();
    cc.dwell_s = 4.0;
    cc.settle_s = 1.0;
    (pc, cc)
}

/// The sample at which the session's rig bumps the base (during the first dwell: a restart).
const BUMP_AT: u64 = 120;

/// Everything a session showed, sample by sample, and how it ended.
#[derive(Debug, Clone, PartialEq)]
struct Trace {
    steps: Vec<StepOutput>,
    states: Vec<State>,
    calibration: Calibration,
    attitude: Attitude,
    samples: u64,
}

/// The session's samples: the exact rig, a bump in the first dwell, the device's "turn done"
/// acknowledgements with an encoder angle. `stop` ends it early after that many samples
/// (then `None`).
fn session(ctl: &mut Controller, pc: &ProcedureConfig, stop: Option<u64>) -> Option<Trace> {
    let mut rig = Rig::new(pc);
    let (mut steps, mut states) = (Vec::new(), Vec::new());
    let mut turning = false;
    while ctl.state() != State::Done {
        assert!(rig.k < 200_000, "the session does not end");
        if stop == Some(rig.k) {
            return None;
        }
        let mut s = rig.sample();
        if rig.k == BUMP_AT {
            s.dv_m_s.x += 1.0 * s.dt_s;
        }
        if turning && rig.turn.is_none() {
            ctl.ack(Ack::TurnDone {
                encoder_angle_rad: Some(0.25),
            });
        }
        turning = rig.turn.is_some();
        let out = ctl.step(&s).unwrap();
        if let Some(c) = out.command() {
            rig.command(c);
        }
        steps.push(out);
        states.push(ctl.state());
    }
    Some(Trace {
        steps,
        states,
        calibration: *ctl.calibration().unwrap(),
        attitude: ctl.attitude().unwrap(),
        samples: ctl.samples(),
    })
}

/// The reference session's inputs (each sample with the acknowledgement handed over before
/// it) and outputs, recorded from `Controller::new`'s controller: to resume it anywhere.
fn recorded() -> (Vec<(ImuSample, Option<Ack>)>, Vec<StepOutput>) {
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    let (mut inputs, mut outputs) = (Vec::new(), Vec::new());
    let mut turning = false;
    while ctl.state() != State::Done {
        let mut s = rig.sample();
        if rig.k == BUMP_AT {
            s.dv_m_s.x += 1.0 * s.dt_s;
        }
        let ack = (turning && rig.turn.is_none()).then_some(Ack::TurnDone {
            encoder_angle_rad: Some(0.25),
        });
        turning = rig.turn.is_some();
        if let Some(a) = ack {
            ctl.ack(a);
        }
        let out = ctl.step(&s).unwrap();
        if let Some(c) = out.command() {
            rig.command(c);
        }
        inputs.push((s, ack));
        outputs.push(out);
    }
    (inputs, outputs)
}

/// The reference: `Controller::new`'s session.
fn reference() -> Trace {
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    session(&mut ctl, &pc, None).unwrap()
}

/// `Debug` text: every field of the controller (the procedure's stored readings included).
fn fields(ctl: &Controller) -> String {
    format!("{ctl:?}")
}

#[test]
fn the_reference_session_uses_every_part_of_the_state() {
    let t = reference();
    use sins_core::controller::Event;
    let events: Vec<Event> = t.steps.iter().filter_map(|s| s.event).collect();
    assert!(events
        .iter()
        .any(|e| matches!(e, Event::DwellRestarted { .. })));
    assert!(events.iter().any(|e| matches!(
        e,
        Event::TurnEnded {
            encoder_rad: Some(_),
            ..
        }
    )));
    assert!(t.states.contains(&State::FineAligning));
    assert_eq!(t.states.last(), Some(&State::Done));
    // The session did calibrate: the rig's gyro bias, to the Paper model's 0.0015 deg/h of
    // Earth rate through the tilt terms it drops (tests/controller.rs).
    let bias = t.calibration.gyro_bias_rad_s[2].value.unwrap();
    assert!(
        (bias - 0.01 * DEG_PER_HOUR).abs() < 3e-3 * DEG_PER_HOUR,
        "{bias:e}"
    );
}

#[test]
fn configured_in_place_is_new_field_for_field_and_runs_its_session_bit_for_bit() {
    let (pc, cc) = configs();
    let new = Controller::new(pc, cc).unwrap();
    let mut ctl = UNCONFIGURED.clone();
    ctl.configure(pc, cc).unwrap();
    assert_eq!(fields(&ctl), fields(&new));
    assert_eq!(session(&mut ctl, &pc, None).unwrap(), reference());
}

#[test]
fn reconfigured_after_a_session_the_next_session_is_the_first_bit_for_bit() {
    let (pc, cc) = configs();
    let first = reference();
    let new = fields(&Controller::new(pc, cc).unwrap());
    let mut ctl = Controller::new(pc, cc).unwrap();
    session(&mut ctl, &pc, None).unwrap();
    // Done, with a calibration and a fine alignment: all of it goes.
    ctl.configure(pc, cc).unwrap();
    assert_eq!(ctl.state(), State::Settling);
    assert!(ctl.calibration().is_none() && ctl.fine_alignment().is_none());
    assert_eq!(fields(&ctl), new);
    assert_eq!(session(&mut ctl, &pc, None).unwrap(), first);
    // After a session of other options (another plan, series 3, other dwells).
    let (opc, occ) = other_configs();
    ctl.configure(opc, occ).unwrap();
    let other = session(&mut ctl, &opc, None).unwrap();
    assert_ne!(other.samples, first.samples);
    ctl.configure(pc, cc).unwrap();
    assert_eq!(fields(&ctl), new);
    assert_eq!(session(&mut ctl, &pc, None).unwrap(), first);
}

#[test]
fn reconfigured_after_a_failed_session_the_next_session_is_the_first() {
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    for _ in 0..500 {
        ctl.step(&rig.sample()).unwrap();
    }
    let mut bad = rig.sample();
    bad.dtheta_rad.y = f64::NAN;
    assert!(ctl.step(&bad).is_err());
    assert_eq!(ctl.state(), State::Failed);
    ctl.configure(pc, cc).unwrap();
    assert_eq!(ctl.error(), None);
    assert_eq!(fields(&ctl), fields(&Controller::new(pc, cc).unwrap()));
    assert_eq!(session(&mut ctl, &pc, None).unwrap(), reference());
}

#[test]
fn bad_options_are_the_errors_of_new_and_leave_the_controller_as_it_was() {
    let (pc, cc) = configs();
    let mut bad_dwell = cc;
    bad_dwell.dwell_s = -1.0;
    let mut bad_turns = pc;
    bad_turns.n_turns = 0;
    // A procedure that ties the series with π about OZ and a controller that turns π/2.
    let mut bad_move = cc;
    bad_move.reposition[0].angle_rad = core::f64::consts::FRAC_PI_2;
    let cases = [
        (
            pc,
            bad_dwell,
            ControllerError::InvalidConfig {
                what: "dwell_s",
                value: -1.0,
            },
        ),
        (
            bad_turns,
            cc,
            ControllerError::Procedure(ProcedureError::InvalidConfig {
                what: "n_turns",
                value: 0.0,
            }),
        ),
        // Both bad: the procedure's options are checked first, as by `new`.
        (
            bad_turns,
            bad_dwell,
            ControllerError::Procedure(ProcedureError::InvalidConfig {
                what: "n_turns",
                value: 0.0,
            }),
        ),
        (
            pc,
            bad_move,
            ControllerError::InvalidConfig {
                what: "reposition (differs from the procedure's; index)",
                value: 0.0,
            },
        ),
    ];
    // A controller in the middle of its session: a refused configure leaves it there, and it
    // ends the session as if nothing had been asked.
    let first = reference();
    let cut = first
        .states
        .iter()
        .position(|s| *s == State::Turning)
        .unwrap() as u64
        + 3;
    let mut ctl = Controller::new(pc, cc).unwrap();
    assert!(session(&mut ctl, &pc, Some(cut)).is_none());
    let before = fields(&ctl);
    for (p, c, e) in cases {
        assert_eq!(Controller::new(p, c).unwrap_err(), e);
        assert_eq!(ctl.configure(p, c), Err(e));
        assert_eq!(fields(&ctl), before);
    }
    let mut nan = cc;
    nan.settle_s = f64::NAN;
    assert!(matches!(
        ctl.configure(pc, nan),
        Err(ControllerError::InvalidConfig {
            what: "settle_s",
            ..
        })
    ));
    assert_eq!(fields(&ctl), before);
    // An unconfigured controller stays unconfigured.
    let mut idle = Controller::unconfigured();
    let idle_fields = fields(&idle);
    assert_eq!(idle.configure(pc, bad_dwell).unwrap_err(), cases[0].2);
    assert_eq!(fields(&idle), idle_fields);
    assert_eq!(idle.error(), Some(ControllerError::NotConfigured));
}

#[test]
fn an_unconfigured_controller_refuses_every_sample() {
    let (pc, _) = configs();
    let mut ctl = Controller::unconfigured();
    assert_eq!(ctl.state(), State::Failed);
    assert_eq!(ctl.error(), Some(ControllerError::NotConfigured));
    assert!(ctl.calibration().is_none() && ctl.attitude().is_none());
    let mut rig = Rig::new(&pc);
    for _ in 0..3 {
        assert_eq!(ctl.step(&rig.sample()), Err(ControllerError::NotConfigured));
    }
    assert_eq!(ctl.samples(), 0);
    let mut ws = sins_core::procedure::JointWorkspace::new();
    assert_eq!(
        ctl.solve_in(&mut ws).unwrap_err(),
        ControllerError::NotReady
    );
    let mut buf = [0u8; 64];
    assert_eq!(
        ctl.write_snapshot(&mut buf),
        Err(SnapshotError::Unsupported {
            state: State::Failed
        })
    );
    let text = ControllerError::NotConfigured.to_string();
    assert!(text.contains("configure"), "{text}");
}

/// A plausible static reading, a little different for each `k` (the procedure only stores
/// it here).
fn reading(k: usize) -> PositionReading {
    PositionReading::from_means(
        Vector3::new(1e-5, 5e-5 + 1e-7 * k as f64, 2e-5),
        Vector3::new(0.1, 9.8, 0.2 + 1e-3 * k as f64),
        10.0,
    )
}

#[test]
fn procedure_configure_is_new_and_refuses_bad_options_unchanged() {
    let (pc, _) = configs();
    let mut p = Procedure::new(pc).unwrap();
    p.feed(PositionTag::new(Series::One, 0), &reading(0))
        .unwrap();
    let mut other = pc;
    other.series3 = true;
    other.model = ObservationModel::Joint;
    p.configure(other).unwrap();
    assert_eq!(
        format!("{p:?}"),
        format!("{:?}", Procedure::new(other).unwrap())
    );
    assert_eq!(p.expected(), Some(PositionTag::new(Series::One, 0)));
    p.feed(PositionTag::new(Series::One, 0), &reading(1))
        .unwrap();
    let before = format!("{p:?}");
    let mut bad = pc;
    bad.delta_rad = f64::INFINITY;
    let e = Procedure::new(bad).unwrap_err();
    assert!(matches!(
        e,
        ProcedureError::InvalidConfig {
            what: "delta_rad",
            ..
        }
    ));
    assert_eq!(p.configure(bad), Err(e));
    assert_eq!(format!("{p:?}"), before);
    assert_eq!(p.config(), &other);
}

/// FNV-1a 64, the snapshot's checksum (to forge a snapshot whose checksum holds).
fn fnv(b: &[u8]) -> u64 {
    b.iter().fold(0xcbf2_9ce4_8422_2325, |h, x| {
        (h ^ u64::from(*x)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

#[test]
fn a_snapshot_restored_in_place_is_from_snapshots_controller_and_ends_the_session() {
    let (pc, cc) = configs();
    let (inputs, outputs) = recorded();
    let first = reference();
    assert_eq!(outputs, first.steps);
    // A controller busy with a session of other options, into which every snapshot goes.
    let (opc, occ) = other_configs();
    let mut ctl = Controller::new(opc, occ).unwrap();
    assert!(session(&mut ctl, &opc, Some(700)).is_none());
    let mut writer = Controller::new(pc, cc).unwrap();
    let mut buf = vec![0u8; sins_core::controller::MAX_SNAPSHOT_BYTES];
    let cuts: Vec<usize> = [
        State::Averaging,
        State::Commanded,
        State::Turning,
        State::Solving,
    ]
    .iter()
    .map(|st| first.states.iter().position(|x| x == st).unwrap() + 1)
    .chain([inputs.len() / 2])
    .collect();
    for (i, (s, ack)) in inputs.iter().enumerate() {
        if cuts.contains(&i) {
            let n = writer.write_snapshot(&mut buf).unwrap();
            ctl.restore_snapshot(pc, cc, &buf[..n]).unwrap();
            let by_value = Controller::from_snapshot(pc, cc, &buf[..n]).unwrap();
            assert_eq!(fields(&ctl), fields(&by_value), "at {i}");
            let mut rest = ctl.clone();
            for (j, (s, ack)) in inputs.iter().enumerate().skip(i) {
                if let Some(a) = ack {
                    rest.ack(*a);
                }
                assert_eq!(rest.step(s).unwrap(), outputs[j], "resumed at {i}");
            }
            assert_eq!(rest.calibration(), Some(&first.calibration));
        }
        if let Some(a) = ack {
            writer.ack(*a);
        }
        writer.step(s).unwrap();
    }
    // Corrupted bytes and other options: refused before anything changes.
    let mut at = Controller::new(pc, cc).unwrap();
    for (s, _) in &inputs[..cuts[2]] {
        at.step(s).unwrap();
    }
    let n = at.write_snapshot(&mut buf).unwrap();
    let before = fields(&ctl);
    let mut flipped = buf[..n].to_vec();
    flipped[40] ^= 1;
    assert_eq!(
        ctl.restore_snapshot(pc, cc, &flipped),
        Err(SnapshotError::Checksum)
    );
    assert_eq!(
        ctl.restore_snapshot(opc, occ, &buf[..n]),
        Err(SnapshotError::ConfigMismatch)
    );
    assert_eq!(
        ctl.restore_snapshot(pc, cc, &buf[..n - 1]),
        Err(SnapshotError::Short {
            needed: n,
            got: n - 1
        })
    );
    assert_eq!(fields(&ctl), before);
    // A payload out of range under a checksum that holds (a snapshot of a bug): found while
    // loading, and the controller is left unconfigured.
    let mut forged = buf[..n].to_vec();
    forged[17] = 9; // the state's tag
    let sum = fnv(&forged[..n - 8]);
    forged[n - 8..].copy_from_slice(&sum.to_le_bytes());
    assert_eq!(
        Controller::from_snapshot(pc, cc, &forged).unwrap_err(),
        SnapshotError::Corrupt { what: "state" }
    );
    assert_eq!(
        ctl.restore_snapshot(pc, cc, &forged),
        Err(SnapshotError::Corrupt { what: "state" })
    );
    assert_eq!(ctl.error(), Some(ControllerError::NotConfigured));
    assert_eq!(ctl.step(&inputs[0].0), Err(ControllerError::NotConfigured));
    // Restored again, it runs on.
    ctl.restore_snapshot(pc, cc, &buf[..n]).unwrap();
    assert_eq!(fields(&ctl), fields(&at));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]
    /// Cut off after any number of samples — in any state, with an acknowledgement pending —
    /// and configured again, the controller runs the first session bit for bit.
    #[test]
    fn reconfigured_after_a_session_cut_off_anywhere_it_runs_the_first(
        fraction in 0.0f64..1.0,
        pending_ack in proptest::bool::ANY,
        other in proptest::bool::ANY,
    ) {
        let first = reference();
        let (pc, cc) = configs();
        let (opc, occ) = if other { other_configs() } else { (pc, cc) };
        let mut ctl = Controller::new(opc, occ).unwrap();
        let cut = (fraction * first.samples as f64) as u64;
        // (A session of the other options may end before the cut: then it is done.)
        let _ = session(&mut ctl, &opc, Some(cut));
        if pending_ack {
            ctl.ack(Ack::TurnDone { encoder_angle_rad: Some(-1.0) });
        }
        ctl.configure(pc, cc).unwrap();
        prop_assert_eq!(fields(&ctl), fields(&Controller::new(pc, cc).unwrap()));
        prop_assert_eq!(session(&mut ctl, &pc, None).unwrap(), first);
    }
}
