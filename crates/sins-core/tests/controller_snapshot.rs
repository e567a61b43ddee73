//! The controller's byte snapshot (`Controller::write_snapshot` / `from_snapshot`): a session
//! resumed from the bytes written in any state up to the solve ends with the uninterrupted
//! session's commands, events and calibration bit for bit; every truncation, every corrupted
//! byte, other options, another version and a state after the solve are typed errors, never a
//! panic or a controller.

use proptest::prelude::*;
use sins_core::controller::{
    Command, Controller, ControllerConfig, Event, SnapshotError, State, MAX_SNAPSHOT_BYTES,
    SNAPSHOT_VERSION,
};
use sins_core::prelude::*;
use sins_core::procedure::{Calibration, ObservationModel, ProcedureConfig};

mod exact_rig;
use exact_rig::Rig;

fn configs() -> (ProcedureConfig, ControllerConfig) {
    let mut pc = ProcedureConfig::default();
    pc.model = ObservationModel::Paper;
    pc.series3 = true;
    let mut cc = ControllerConfig::default();
    cc.dwell_s = 3.0;
    cc.settle_s = 0.5;
    (pc, cc)
}

/// The uninterrupted session: its samples, what each caused, its states, its calibration.
struct Session {
    samples: Vec<ImuSample>,
    outputs: Vec<(Option<Event>, Option<Command>)>,
    states: Vec<State>,
    cal: Calibration,
}

fn session() -> Session {
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut rig = Rig::new(&pc);
    let (mut samples, mut outputs, mut states) = (Vec::new(), Vec::new(), Vec::new());
    while ctl.state() != State::Done {
        assert!(samples.len() < 200_000, "the session does not end");
        let s = rig.sample();
        let out = ctl.step(&s).unwrap();
        if let Some(c) = out.command() {
            rig.command(c);
        }
        samples.push(s);
        outputs.push((out.event, out.command()));
        states.push(ctl.state());
    }
    let cal = *ctl.calibration().unwrap();
    Session {
        samples,
        outputs,
        states,
        cal,
    }
}

/// The controller after the first `n` samples of the session.
fn after(s: &Session, n: usize) -> Controller {
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    for x in &s.samples[..n] {
        ctl.step(x).unwrap();
    }
    ctl
}

fn bytes_of(ctl: &Controller) -> Vec<u8> {
    let mut buf = vec![0u8; MAX_SNAPSHOT_BYTES];
    let n = ctl.write_snapshot(&mut buf).unwrap();
    assert_eq!(n, ctl.snapshot_len().unwrap());
    buf.truncate(n);
    buf
}

fn restore(bytes: &[u8]) -> Result<Controller, SnapshotError> {
    let (pc, cc) = configs();
    Controller::from_snapshot(pc, cc, bytes)
}

#[test]
fn a_session_resumed_from_bytes_in_every_state_ends_as_the_uninterrupted_one() {
    let s = session();
    // The first sample after which the controller is in each state, and a few more.
    let mut points: Vec<usize> = [
        State::Settling,
        State::Averaging,
        State::CommandDue,
        State::Commanded,
        State::Turning,
        State::Solving,
    ]
    .iter()
    .map(|st| s.states.iter().position(|x| x == st).unwrap() + 1)
    .collect();
    let n = s.samples.len();
    points.extend([n / 3, n / 2, 2 * n / 3, n - 2]);
    // Every state of the controller up to the solve is among the points.
    let (pc, cc) = configs();
    let mut ctl = Controller::new(pc, cc).unwrap();
    let mut seen = Vec::new();
    let mut longest = 0;
    for (i, x) in s.samples.iter().enumerate() {
        if points.contains(&i) {
            let bytes = bytes_of(&ctl);
            longest = longest.max(bytes.len());
            let mut resumed = restore(&bytes).unwrap();
            assert_eq!(resumed.state(), ctl.state(), "at {i}");
            assert_eq!(resumed.samples(), ctl.samples());
            seen.push(ctl.state());
            for (j, y) in s.samples.iter().enumerate().skip(i) {
                let out = resumed.step(y).unwrap();
                assert_eq!(
                    (out.event, out.command()),
                    s.outputs[j],
                    "resumed at {i}, sample {j}"
                );
            }
            assert_eq!(resumed.state(), State::Done);
            assert_eq!(resumed.calibration(), Some(&s.cal), "resumed at {i}");
        }
        ctl.step(x).unwrap();
    }
    for st in [
        State::Averaging,
        State::CommandDue,
        State::Commanded,
        State::Turning,
        State::Solving,
    ] {
        assert!(seen.contains(&st), "{st:?} not snapshotted");
    }
    assert!(longest <= MAX_SNAPSHOT_BYTES);
    println!(
        "snapshot: {} bytes at the start, {longest} bytes at most in this session (15 positions), MAX_SNAPSHOT_BYTES = {MAX_SNAPSHOT_BYTES}",
        bytes_of(&after(&s, 1)).len()
    );
}

/// A snapshot in series 2 (positions and turns fed), for the corruption tests.
fn mid_session() -> (Session, Vec<u8>) {
    let s = session();
    let k = s
        .outputs
        .iter()
        .position(|(e, _)| {
            matches!(e, Some(Event::TurnStarted { target }) if target.series == sins_core::procedure::Series::Two && target.index == 2)
        })
        .unwrap();
    let bytes = bytes_of(&after(&s, k + 50));
    (s, bytes)
}

#[test]
fn every_truncation_and_every_corrupted_byte_is_a_typed_error() {
    let (_, bytes) = mid_session();
    assert!(restore(&bytes).is_ok());
    for n in 0..bytes.len() {
        let e = restore(&bytes[..n]).map(|_| ()).unwrap_err();
        assert!(
            matches!(e, SnapshotError::Short { got, .. } if got == n),
            "{n} bytes: {e}"
        );
    }
    let mut longer = bytes.clone();
    longer.push(0);
    assert!(matches!(
        restore(&longer).map(|_| ()),
        Err(SnapshotError::TooLong { .. })
    ));
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 0xa5;
        let e = restore(&b).map(|_| ()).unwrap_err();
        let expected = match i {
            0..=3 => matches!(e, SnapshotError::NotASnapshot),
            4 => matches!(e, SnapshotError::Version { found } if found == SNAPSHOT_VERSION ^ 0xa5),
            13..=16 => matches!(
                e,
                SnapshotError::Short { .. } | SnapshotError::TooLong { .. }
            ),
            _ => matches!(e, SnapshotError::Checksum),
        };
        assert!(expected, "byte {i}: {e}");
    }
}

#[test]
fn other_options_a_small_buffer_and_a_finished_session_are_refused() {
    let (s, bytes) = mid_session();
    let (pc, mut cc) = configs();
    cc.dwell_s = 4.0;
    assert_eq!(
        Controller::from_snapshot(pc, cc, &bytes).map(|_| ()),
        Err(SnapshotError::ConfigMismatch)
    );
    let ctl = after(&s, 1000);
    let mut small = vec![0u8; 100];
    assert!(matches!(
        ctl.write_snapshot(&mut small),
        Err(SnapshotError::BufferTooSmall { got: 100, .. })
    ));
    let done = after(&s, s.samples.len());
    assert_eq!(done.state(), State::Done);
    assert_eq!(
        done.write_snapshot(&mut vec![0u8; MAX_SNAPSHOT_BYTES]),
        Err(SnapshotError::Unsupported { state: State::Done })
    );
    // Each error says what it is.
    let e = SnapshotError::Short { needed: 25, got: 3 };
    assert!(e.to_string().contains("cut off"), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    /// Any bit flipped, any cut, any bytes in place of a snapshot: an error, never a panic.
    #[test]
    fn damaged_snapshots_never_restore(flip in 0usize..100_000, bit in 0u8..8, cut in 0usize..100_000,
                                       junk in proptest::collection::vec(any::<u8>(), 0..64)) {
        let bytes = MID.with(|m| m.clone());
        let i = flip % bytes.len();
        let mut b = bytes.clone();
        b[i] ^= 1 << bit;
        prop_assert!(restore(&b).is_err());
        let n = cut % bytes.len();
        prop_assert!(restore(&bytes[..n]).is_err());
        prop_assert!(restore(&junk).is_err());
    }
}

thread_local! {
    static MID: Vec<u8> = mid_session().1;
}
