//! The session controller of sins-core on a Cortex-M4F (QEMU's `mps2-an386`): a recorded
//! session (`data/session.bin`, in flash) is fed to the controller one sample at a time, the
//! recording's acknowledgements handed over and every command checked against the recording;
//! the calibration and the attitude are printed over semihosting (the same text as the host's
//! check, `crates/sins-rig/tests/embedded_stream.rs`), then the measurements (lines starting
//! with `#`): instructions per step and for the solve, the stack's peaks, the RAM. QEMU exits
//! with status 0 on success, 1 on any error.
//!
//! The controller is a `static` built `const` ([`Controller::unconfigured`]) and configured in
//! place ([`Controller::configure`]): built by value, it was a 92 kB stack peak, more than the
//! session's own, and the paper's model did not fit a part with 128 kB of RAM — the RAM this
//! firmware is linked with (`memory-128k.x`; `memory-4m.x` with `joint`).
//!
//! Peak stack: painted at the start of `main`, again before the steps and before the solve,
//! and scanned after each (`cortex-m-stack`).
//! Instructions: QEMU runs with `-icount shift=0` (one instruction = 1 ns of virtual time) and
//! the SysTick counts the 25 MHz system clock, so one tick is 40 instructions.

#![no_std]
#![no_main]

use core::fmt::Write;
use core::sync::atomic::{AtomicU32, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;
use cortex_m_rt::{entry, exception};
use cortex_m_semihosting::{debug, hio};
use panic_halt as _;
use sins_core::controller::Controller;
use sins_core::procedure::ObservationModel;

// Its host-only items (the stream's encoder) are used by the host's check.
#[allow(dead_code)]
mod session;

/// The recorded session (written by `crates/sins-rig/tests/embedded_stream.rs`).
static STREAM: &[u8] = include_bytes!("../data/session.bin");

/// SysTick reload: the 24-bit counter's full range.
const RELOAD: u32 = 0x00FF_FFFF;
/// Instructions per SysTick tick: 1 ns per instruction (`-icount shift=0`), 25 MHz clock.
const INSN_PER_TICK: u64 = 40;

/// SysTick wraps, counted by its exception.
static WRAPS: AtomicU32 = AtomicU32::new(0);

#[exception]
fn SysTick() {
    WRAPS.fetch_add(1, Ordering::Relaxed);
}

/// Instructions since the SysTick started (a wrap between the two reads of `WRAPS` is read
/// again).
fn instructions() -> u64 {
    loop {
        let w0 = WRAPS.load(Ordering::Relaxed);
        let cur = SYST::get_current();
        let w1 = WRAPS.load(Ordering::Relaxed);
        if w0 == w1 {
            let ticks = u64::from(w0) * (u64::from(RELOAD) + 1) + u64::from(RELOAD - cur);
            return ticks * INSN_PER_TICK;
        }
    }
}

/// The session's controller: built by the compiler (`const`, in `.data`), never on the
/// stack, and given the stream's options in place (`session::configure`).
static CONTROLLER: static_cell::ConstStaticCell<Controller> =
    static_cell::ConstStaticCell::new(Controller::unconfigured());

/// The start of RAM in `memory-4m.x` and `memory-128k.x` (the board's data SSRAM).
const RAM_ORIGIN: usize = 0x2000_0000;

/// The deepest the stack has been since it was last painted \[bytes\].
fn stack_peak() -> u32 {
    cortex_m_stack::stack_size() - cortex_m_stack::stack_painted()
}

#[cfg(feature = "joint")]
const MODEL: ObservationModel = ObservationModel::Joint;
#[cfg(not(feature = "joint"))]
const MODEL: ObservationModel = ObservationModel::Paper;

/// The `Joint` model's workspace: a static (in `.bss`, built in place), not on the stack.
#[cfg(feature = "joint")]
static WS: static_cell::ConstStaticCell<sins_core::procedure::JointWorkspace> =
    static_cell::ConstStaticCell::new(sins_core::procedure::JointWorkspace::new());

#[inline(never)]
fn run(out: &mut hio::HostStream) -> Result<(), core::fmt::Error> {
    let stream = match session::Stream::parse(STREAM) {
        Ok(s) => s,
        Err(e) => {
            writeln!(out, "error: {e}")?;
            return Err(core::fmt::Error);
        }
    };
    // The controller in a static, configured in place from a frame of its own.
    let ctl = CONTROLLER.take();
    if let Err(e) = session::configure(ctl, MODEL, stream.config()) {
        writeln!(out, "error: {e}")?;
        return Err(core::fmt::Error);
    }
    // The stack's peak so far (the controller configured), then of the steps, then of the
    // solve: painted again below the current frame after each.
    let stack_configure = stack_peak();
    let in_use = cortex_m_stack::current_stack_in_use();
    cortex_m_stack::repaint_stack();
    let mut stack_steps = 0;
    let meter = |m: session::Mark| {
        if m == session::Mark::SolveStart {
            stack_steps = stack_peak();
            cortex_m_stack::repaint_stack();
        }
        instructions()
    };
    #[cfg(feature = "joint")]
    let result = session::drive(&stream, ctl, Some(WS.take()), meter);
    #[cfg(not(feature = "joint"))]
    let result = session::drive(&stream, ctl, None, meter);
    let stack_solve = stack_peak();
    let outcome = match result {
        Ok(o) => o,
        Err(e) => {
            writeln!(out, "error: {e}")?;
            return Err(core::fmt::Error);
        }
    };
    let Some(cal) = ctl.calibration() else {
        writeln!(out, "error: done without a calibration")?;
        return Err(core::fmt::Error);
    };
    session::report(out, outcome.samples, outcome.commands, cal)?;
    let stepped = outcome.samples.saturating_sub(1).max(1);
    writeln!(
        out,
        "# insn_per_step_mean {} insn_per_step_max {} insn_solve {} (QEMU -icount, ±{} per reading)",
        outcome.step_total / stepped,
        outcome.step_max,
        outcome.solve,
        INSN_PER_TICK
    )?;
    writeln!(
        out,
        "# size_of_bytes Controller {} Procedure {} Calibration {}",
        core::mem::size_of::<Controller>(),
        core::mem::size_of::<sins_core::procedure::Procedure>(),
        core::mem::size_of::<sins_core::procedure::Calibration>()
    )?;
    // Each from the stack's top: the peak while the controller was configured, the frame
    // that holds the reference during the session, the peaks of the steps and of the solve
    // (painted again before each).
    writeln!(
        out,
        "# stack_peak_bytes configure {stack_configure} run_frame {in_use} steps {stack_steps} solve {stack_solve}"
    )?;
    // The RAM of the memory layout (`ram`: the stack's top, from RAM's start), the static data
    // below the stack (`.data`, `.bss`, `.uninit`: the stack's bottom) and the stack between
    // them: the RAM the firmware needs is `static` + the largest peak (checked by the host,
    // `crates/sins-rig/tests/embedded_stream.rs`).
    let stack = cortex_m_stack::stack();
    writeln!(
        out,
        "# ram_bytes ram {} static {} stack_size {}",
        (stack.start as usize).wrapping_sub(RAM_ORIGIN),
        (stack.end as usize).wrapping_sub(RAM_ORIGIN),
        cortex_m_stack::stack_size()
    )?;
    Ok(())
}

#[entry]
fn main() -> ! {
    // Paint the stack below this frame: the peak is where the paint ends at the end.
    cortex_m_stack::repaint_stack();
    let mut syst = match cortex_m::Peripherals::take() {
        Some(p) => p.SYST,
        None => debug_exit(false),
    };
    syst.set_clock_source(SystClkSource::Core);
    syst.set_reload(RELOAD);
    syst.clear_current();
    syst.enable_interrupt();
    syst.enable_counter();
    let ok = match hio::hstdout() {
        Ok(mut out) => run(&mut out).is_ok(),
        Err(()) => false,
    };
    debug_exit(ok)
}

fn debug_exit(ok: bool) -> ! {
    debug::exit(if ok {
        debug::EXIT_SUCCESS
    } else {
        debug::EXIT_FAILURE
    });
    loop {
        cortex_m::asm::wfi();
    }
}
