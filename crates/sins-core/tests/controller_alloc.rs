//! The session controller allocates nothing: a whole session — settling, averaging, every
//! command and turn check, the `Joint` solve and the Kalman fine alignment — stepped sample by
//! sample under a counting allocator (a binary of its own: a global allocator is per binary).
//! The byte snapshot too: written and restored mid-session, it allocates nothing.

use nalgebra::Vector3;
use sins_core::controller::{Controller, ControllerConfig, State, MAX_SNAPSHOT_BYTES};
use sins_core::procedure::ProcedureConfig;
use sins_testkit::alloc::allocations;

mod exact_rig;
use exact_rig::Rig;

#[global_allocator]
static GLOBAL: sins_testkit::alloc::Counting = sins_testkit::alloc::Counting;

#[test]
fn stepping_a_whole_session_allocates_nothing() {
    let pc = ProcedureConfig::default();
    let mut cc = ControllerConfig::default();
    cc.dwell_s = 3.0;
    cc.settle_s = 0.5;
    cc.fine_align_s = 30.0;
    let mut ctl = Controller::new(pc, cc).unwrap();
    // The rig without an accelerometer bias.
    let mut rig = Rig::new(&pc);
    rig.bias_a = Vector3::zeros();
    let mut commands = 0;
    let mut snapshot = vec![0u8; MAX_SNAPSHOT_BYTES];
    let before = allocations();
    for k in 1..100_000u64 {
        let s = rig.sample();
        let out = ctl.step(&s).unwrap();
        if k == 3000 {
            // A power cut in series 1: the state to bytes and back (a caller's buffer).
            let n = ctl.write_snapshot(&mut snapshot).unwrap();
            ctl = Controller::from_snapshot(pc, cc, &snapshot[..n]).unwrap();
        }
        if let Some(c) = out.command() {
            commands += 1;
            rig.command(c);
        }
        if ctl.state() == State::Done {
            break;
        }
    }
    let n = allocations() - before;
    assert_eq!(ctl.state(), State::Done);
    assert_eq!(commands, 9);
    assert!(ctl.fine_alignment().is_some());
    assert_eq!(n, 0, "{n} allocations");
}
