//! The firmware's recorded session (`examples/embedded/data/session.bin`) and the host's side
//! of the firmware check: the stream is a closed-loop session of the controller on the
//! simulated table (written when `SINS_WRITE_EMBEDDED_STREAM=1`, else compared with the file in
//! the repo byte for byte), and the host runs the stream through the same code as the
//! firmware (`examples/embedded/src/session.rs`, included below) and compares its report with
//! the firmware's printed one when `SINS_EMBEDDED_REPORT_PAPER` / `SINS_EMBEDDED_REPORT_JOINT`
//! name a file of QEMU's output (`scripts/embedded.sh`).

#[allow(dead_code)]
#[path = "../../../examples/embedded/src/session.rs"]
mod session;

use std::path::PathBuf;

use sins_core::controller::{Command, Controller};
use sins_core::procedure::{JointWorkspace, ObservationModel, ProcedureConfig};
use sins_core::sample::ImuSample;
use sins_rig::device::{run_session, DeviceError, DeviceSample, RotaryDevice, SimulatedTable};
use sins_rig::prelude::*;

/// Relative tolerance of the host's numbers against the firmware's when the text differs: the
/// firmware's sins-core does its float maths with `libm` (the Rust port of musl's), the host's
/// with the platform's (glibc); `sin`, `cos`, `atan2`, `sqrt` may differ in the last bit, and
/// the least squares carry that through its conditioning.
const REL_TOL: f64 = 1e-9;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn stream_path() -> PathBuf {
    repo().join("examples/embedded/data/session.bin")
}

/// The paper's schedule on a navigation-grade IMU, a table with random turn errors, 100 Hz.
fn scenario() -> Scenario {
    let mut sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: session::DWELL_S,
            ..Default::default()
        },
    );
    sc.seed = 27;
    sc.turntable.errors.per_turn_sigma_rad = 2e-5;
    sc
}

/// A device that hands out its samples as the stream stores them (`dt` and the increments
/// rounded to `f32`: an IMU with single-precision output), so that the recording's controller
/// sees what the firmware will, and records them with their flags.
struct Recorder<D> {
    inner: D,
    records: Vec<(ImuSample, u32)>,
}

impl<D: RotaryDevice> RotaryDevice for Recorder<D> {
    fn command(&mut self, command: Command) -> Result<(), DeviceError> {
        if let Some(last) = self.records.last_mut() {
            last.1 |= session::FLAG_COMMAND;
        }
        self.inner.command(command)
    }

    fn next_sample(&mut self) -> Result<Option<DeviceSample>, DeviceError> {
        let mut ds = self.inner.next_sample()?;
        if let Some(ds) = &mut ds {
            let mut rec = [0u8; session::RECORD_BYTES];
            session::encode(&ds.sample, 0, &mut rec);
            ds.sample = session::decode(&rec).sample;
            let flags = if ds.ack.is_some() {
                session::FLAG_ACK
            } else {
                0
            };
            self.records.push((ds.sample, flags));
        }
        Ok(ds)
    }
}

/// The closed-loop session as the stream's bytes.
fn generate() -> Vec<u8> {
    let sc = scenario();
    // The firmware builds its procedure from the paper's plan and the header's datasheet
    // (`session::procedure_config`): the same plan, site, priors and noise as the scenario's.
    let scp = sc.procedure_config(ProcedureConfig::default()).unwrap();
    let config = session::config_values(&scp);
    let pc = session::procedure_config(ObservationModel::Paper, &config);
    assert_eq!(
        (scp.n_turns, scp.delta_rad, scp.series3, scp.reposition[0]),
        (pc.n_turns, pc.delta_rad, pc.series3, pc.reposition[0]),
        "the plan (no series 3: the move to it does not matter)"
    );
    assert_eq!(scp.q_sensor_from_platform, pc.q_sensor_from_platform);
    assert_eq!(scp.site.latitude_rad, pc.site.latitude_rad);
    assert_eq!(scp.site.height_m, pc.site.height_m);
    assert!((scp.site.gravity_m_s2 - pc.site.gravity_m_s2).abs() < 1e-12);
    assert_eq!(scp.priors, pc.priors);
    assert_eq!(scp.noise, pc.noise);
    assert_eq!(scp.gyro_quantization_rad, pc.gyro_quantization_rad);
    assert_eq!(scp.accel_quantization_m_s, pc.accel_quantization_m_s);

    let mut ctl = Controller::new(pc, session::controller_config(ObservationModel::Paper)).unwrap();
    let mut dev = Recorder {
        inner: SimulatedTable::new(&sc).unwrap().with_acks(true),
        records: Vec::new(),
    };
    run_session(&mut ctl, &mut dev, 1_000_000, |_, _| {}).unwrap();
    let records: Vec<[u8; session::RECORD_BYTES]> = dev
        .records
        .iter()
        .map(|(s, flags)| {
            let mut rec = [0u8; session::RECORD_BYTES];
            session::encode(s, *flags, &mut rec);
            rec
        })
        .collect();
    stream_bytes(&config, &records)
}

/// A stream of `records`.
fn stream_bytes(
    config: &[f64; session::CONFIG_VALUES],
    records: &[[u8; session::RECORD_BYTES]],
) -> Vec<u8> {
    let mut bytes =
        Vec::with_capacity(session::HEADER_BYTES + records.len() * session::RECORD_BYTES);
    bytes.extend_from_slice(session::MAGIC);
    bytes.extend_from_slice(&(records.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&(session::RECORD_BYTES as u32).to_le_bytes());
    for v in config {
        bytes.extend_from_slice(&v.to_le_bytes());
    }
    for r in records {
        bytes.extend_from_slice(r);
    }
    bytes
}

#[test]
fn the_stream_in_the_repo_is_the_generated_one() {
    let bytes = generate();
    assert!(bytes.len() < 1 << 20, "stream of {} bytes", bytes.len());
    if std::env::var_os("SINS_WRITE_EMBEDDED_STREAM").is_some() {
        std::fs::write(stream_path(), &bytes).unwrap();
    }
    let committed = std::fs::read(stream_path()).unwrap();
    assert!(
        committed == bytes,
        "examples/embedded/data/session.bin is not the generated stream (rewrite it with \
         SINS_WRITE_EMBEDDED_STREAM=1)"
    );
}

/// The host's report of the stream for `model`: the firmware's code on the host.
fn host_report(model: ObservationModel) -> String {
    let bytes = std::fs::read(stream_path()).unwrap();
    let stream = session::Stream::parse(&bytes).unwrap();
    // Configured in place as on the target (`session::configure`), the same code.
    let mut ctl = Box::new(Controller::unconfigured());
    session::configure(&mut ctl, model, stream.config()).unwrap();
    let mut ws = Box::new(JointWorkspace::new());
    let ws = (model == ObservationModel::Joint).then_some(&mut *ws);
    let outcome = session::drive(&stream, &mut ctl, ws, |_| 0).unwrap();
    assert_eq!(outcome.commands, 9, "the paper's plan has 9 turns");
    let mut text = String::new();
    session::report(
        &mut text,
        outcome.samples,
        outcome.commands,
        ctl.calibration().unwrap(),
    )
    .unwrap();
    text
}

/// Compares the firmware's report lines (QEMU's output without the `#` lines) with the
/// host's; returns the largest relative difference of a number (0 when the text is equal).
fn compare(host: &str, firmware: &str) -> Result<f64, String> {
    let fw: Vec<&str> = firmware
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .collect();
    let ho: Vec<&str> = host.lines().collect();
    if fw.len() != ho.len() {
        return Err(format!(
            "{} lines from the firmware, {} from the host",
            fw.len(),
            ho.len()
        ));
    }
    let mut worst = 0.0f64;
    for (f, h) in fw.iter().zip(&ho) {
        if f == h {
            continue;
        }
        let (fs, hs): (Vec<&str>, Vec<&str>) = (
            f.split_whitespace().collect(),
            h.split_whitespace().collect(),
        );
        if fs.len() != hs.len() || fs[0] != hs[0] {
            return Err(format!("firmware `{f}`, host `{h}`"));
        }
        for (a, b) in fs[1..].iter().zip(&hs[1..]) {
            if a == b {
                continue;
            }
            let (x, y) = match (a.parse::<f64>(), b.parse::<f64>()) {
                (Ok(x), Ok(y)) => (x, y),
                _ => return Err(format!("firmware `{f}`, host `{h}`")),
            };
            let rel = (x - y).abs() / x.abs().max(y.abs());
            if !(rel <= REL_TOL) {
                return Err(format!("firmware `{f}`, host `{h}`: {rel:e} > {REL_TOL:e}"));
            }
            worst = worst.max(rel);
        }
    }
    Ok(worst)
}

/// The RAM of the part the `Paper` firmware must fit (issue 27: 128 kB of RAM and 512 kB of
/// flash) \[bytes\].
const PAPER_RAM_BYTES: u64 = 128 * 1024;

/// The firmware's RAM as its report gives it (`# ram_bytes`, `# stack_peak_bytes`).
#[derive(Debug, Clone, Copy, PartialEq)]
struct RamUse {
    /// The RAM of the memory layout it was linked with (the stack's top) \[bytes\].
    ram: u64,
    /// The static data below the stack (`.data`, `.bss`, `.uninit`) \[bytes\].
    static_bytes: u64,
    /// The stack between them \[bytes\].
    stack_size: u64,
    /// The largest painted peak of the run (configure, steps, solve) \[bytes\].
    peak: u64,
}

impl RamUse {
    /// The RAM the firmware needs: its static data and its deepest stack.
    fn need(&self) -> u64 {
        self.static_bytes + self.peak
    }
}

/// The values of the `# {tag} name value …` line of a report.
fn figures(report: &str, tag: &str) -> Result<Vec<(String, u64)>, String> {
    let line = report
        .lines()
        .find_map(|l| l.strip_prefix("# ")?.strip_prefix(tag)?.strip_prefix(' '))
        .ok_or_else(|| format!("no `# {tag}` line"))?;
    let words: Vec<&str> = line.split_whitespace().collect();
    if words.is_empty() || words.len() % 2 != 0 {
        return Err(format!("`# {tag} {line}`: not name-value pairs"));
    }
    words
        .chunks(2)
        .map(|w| {
            w[1].parse()
                .map(|v| (w[0].to_string(), v))
                .map_err(|_| format!("`# {tag} {line}`: {} is not a byte count", w[1]))
        })
        .collect()
}

fn ram_use(report: &str) -> Result<RamUse, String> {
    let ram = figures(report, "ram_bytes")?;
    let get = |name: &str| {
        ram.iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| *v)
            .ok_or_else(|| format!("`# ram_bytes` has no {name}"))
    };
    let peaks = figures(report, "stack_peak_bytes")?;
    Ok(RamUse {
        ram: get("ram")?,
        static_bytes: get("static")?,
        stack_size: get("stack_size")?,
        peak: peaks.iter().map(|(_, v)| *v).max().unwrap_or(0),
    })
}

/// Whether the firmware's run fits `part_bytes` of RAM: its static data and deepest stack
/// within it, and the stack's paint not used up (a peak of the whole stack is a stack that ran
/// into the static data below it, whatever the sum says).
fn fits(ram: &RamUse, part_bytes: u64) -> Result<(), String> {
    if ram.peak >= ram.stack_size {
        return Err(format!(
            "the stack overflowed: peak {} of its {} bytes",
            ram.peak, ram.stack_size
        ));
    }
    if ram.need() > part_bytes {
        return Err(format!(
            "needs {} bytes of RAM ({} static + {} stack), over {part_bytes}",
            ram.need(),
            ram.static_bytes,
            ram.peak
        ));
    }
    Ok(())
}

/// The RAM the firmware needs, from its report: the `Paper` firmware must fit a part with
/// 128 kB, and is linked with RAM limited to that (`examples/embedded/memory-128k.x`).
fn check_ram(model: ObservationModel, firmware: &str) {
    let ram = ram_use(firmware).unwrap_or_else(|e| panic!("{model:?}: {e}"));
    println!(
        "{model:?}: RAM {} bytes needed ({} static + {} stack peak), layout {}",
        ram.need(),
        ram.static_bytes,
        ram.peak,
        ram.ram
    );
    if model == ObservationModel::Paper {
        assert_eq!(ram.ram, PAPER_RAM_BYTES, "the Paper firmware's layout");
        fits(&ram, PAPER_RAM_BYTES).unwrap_or_else(|e| panic!("{model:?}: {e}"));
    } else {
        fits(&ram, ram.ram).unwrap_or_else(|e| panic!("{model:?}: {e}"));
    }
}

fn check_against_firmware(model: ObservationModel, var: &str) {
    let host = host_report(model);
    println!("{host}");
    let out = repo().join(format!("target/embedded-host-{model:?}.txt"));
    std::fs::create_dir_all(out.parent().unwrap()).unwrap();
    std::fs::write(&out, &host).unwrap();
    if let Some(path) = std::env::var_os(var) {
        let firmware = std::fs::read_to_string(&path).unwrap();
        match compare(&host, &firmware) {
            Ok(0.0) => println!("{model:?}: the firmware's report equals the host's (bit for bit)"),
            Ok(rel) => println!("{model:?}: largest relative difference {rel:e}"),
            Err(e) => panic!("{model:?}: the firmware's report differs from the host's: {e}"),
        }
        check_ram(model, &firmware);
    }
}

#[test]
fn paper_report_matches_the_firmware() {
    check_against_firmware(ObservationModel::Paper, "SINS_EMBEDDED_REPORT_PAPER");
}

#[test]
fn joint_report_matches_the_firmware() {
    check_against_firmware(ObservationModel::Joint, "SINS_EMBEDDED_REPORT_JOINT");
}

#[test]
fn a_changed_number_is_caught() {
    let host = "a 1e0 2e0\nb none\n";
    assert_eq!(compare(host, "a 1e0 2e0\n# x\nb none\n"), Ok(0.0));
    assert!(compare(host, "a 1e0 2.000000000001e0\nb none\n").unwrap() > 0.0);
    assert!(compare(host, "a 1e0 2.1e0\nb none\n").is_err());
    assert!(compare(host, "a 1e0 2e0\n").is_err());
    assert!(compare(host, "a 1e0 2e0\nb 1e0\n").is_err());
}

#[test]
fn a_firmware_over_128_kb_is_caught() {
    // The figures of the Paper firmware before the controller was configured in place: the
    // 92 kB construction frame on top of 44 kB of static data.
    let before = "model Paper\n# stack_peak_bytes construction 92172 run_frame 648 steps 5360 \
                  solve 32516\n# ram_bytes ram 4194304 static 43928 stack_size 4150376\n";
    let ram = ram_use(before).unwrap();
    assert_eq!(ram.need(), 43928 + 92172);
    assert!(fits(&ram, PAPER_RAM_BYTES).is_err());
    let after = "# stack_peak_bytes configure 3484 run_frame 656 steps 5368 solve 32524\n\
                 # ram_bytes ram 131072 static 43928 stack_size 87144\n";
    let ram = ram_use(after).unwrap();
    assert_eq!(ram.need(), 43928 + 32524);
    assert_eq!(fits(&ram, PAPER_RAM_BYTES), Ok(()));
    // A stack that used all of its paint ran into the static data: refused whatever the sum.
    let overflow = "# stack_peak_bytes configure 87144 steps 5368 solve 32524\n\
                    # ram_bytes ram 131072 static 43928 stack_size 87144\n";
    assert!(fits(&ram_use(overflow).unwrap(), PAPER_RAM_BYTES).is_err());
    assert!(ram_use("# stack_peak_bytes solve 1\n").is_err());
    assert!(ram_use("# ram_bytes ram x\n# stack_peak_bytes solve 1\n").is_err());
}
