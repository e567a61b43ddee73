//! End to end from a session log: simulate → MCAP file → read → static detection → procedure,
//! equal to the calibration of the same samples straight from the simulator; and a log with no
//! static interval gets a clear error.

use crate::cli::calibrate::{procedure_config, CalibrateArgs, ModelArg, TurnsArg};
use crate::cli::gap_args::GapArgs;
use sins_core::pipeline::{
    calibrate_detected, calibrate_with_table, PipelineConfig, PipelineError, TableState,
};
use sins_core::procedure::{ProcedureConfig, TurnSource};
use sins_core::units::*;
use sins_lab::records::scenario_record;
use sins_log::{read_imu, SessionWriter, WriterOptions};
use sins_rig::prelude::*;

/// The options of `sins calibrate FILE` with the consistent model and no output.
pub(crate) fn args(file: std::path::PathBuf) -> CalibrateArgs {
    CalibrateArgs {
        file,
        topic: None,
        latitude_deg: None,
        height_m: 0.0,
        n: None,
        delta_deg: None,
        series3: false,
        model: ModelArg::Consistent,
        turns: TurnsArg::Commanded,
        json: false,
        output: None,
        sensor_axes: None,
        detect: false,
        quiet: true,
        method: None,
        sections: None,
        hand: Default::default(),
        imu: None,
        robust: false,
        gaps: GapArgs::default(),
        start: 0.0,
        end: None,
    }
}

#[test]
fn mcap_session_to_calibration() {
    // The paper's IMU errors plus white noise, so the log is not trivially clean.
    let imu = ImuErrors::paper([1, -1, 1, 1, 1, -1, -1, 1, 1])
        .gyro_arw_deg_sqrt_h(0.002)
        .accel_vrw_ug_sqrt_hz(5.0);
    let sc = Scenario::paper(
        imu,
        PaperSchedule {
            dwell_s: 20.0,
            ..Default::default()
        },
    );
    let dir = std::env::temp_dir().join(format!("sins-calibrate-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("session.mcap");
    let mut w = SessionWriter::create_with(&path, &WriterOptions::default()).unwrap();
    let all: Vec<_> = Simulator::new(&sc).unwrap().collect();
    for (s, _) in &all {
        w.write_sample(s).unwrap();
    }
    w.set_scenario(&scenario_record(&sc, None).unwrap())
        .unwrap();
    w.finish().unwrap();

    // The settings come from the scenario stored in the log.
    let stored = sins_lab::records::stored_scenario(&sins_log::info(&path).unwrap())
        .expect("scenario metadata");
    assert_eq!(stored, sc);
    let cfg = procedure_config(&args(path.clone()), Some(&stored), None).unwrap();
    assert_eq!((cfg.n_turns, cfg.series3), (4, false));
    assert!((cfg.delta_rad - std::f64::consts::FRAC_PI_8).abs() < 1e-15);
    let samples = read_imu(&path, None).unwrap();
    assert_eq!(samples.len(), all.len());
    let pc = PipelineConfig::new(cfg);
    let from_log = calibrate_detected(&samples, &pc).unwrap();
    let direct = calibrate_with_table(
        all.iter().map(|(s, t)| (*s, TableState::from(t))),
        &sc.schedule.position_tags(),
        &pc,
    )
    .unwrap();
    // Detection drops a second at each end of every dwell: the estimates differ by noise only,
    // well inside their standard deviations.
    for j in 0..3 {
        let (a, b) = (from_log.gyro_bias_rad_s[j], direct.gyro_bias_rad_s[j]);
        assert!(
            (a.value.unwrap() - b.value.unwrap()).abs() < a.std_dev,
            "gyro {j}: {a:?} vs {b:?}"
        );
        let truth = sc.imu.gyro.bias_rad_s[j];
        assert!(
            (a.value.unwrap() - truth).abs() < 4.0 * a.std_dev,
            "gyro {j}: {a:?} vs {truth}"
        );
    }
    let site = sc.site;
    let truth = Simulator::dwells(&sc).unwrap().last().unwrap().attitude;
    let err = from_log.attitude.error_to(&truth);
    assert!(err.tilt_rad() < 0.05 * ARCMIN, "{err:?}");
    let _ = (
        site,
        ProcedureConfig::default(),
        TurnSource::Commanded,
        DEG_PER_HOUR,
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn log_without_static_intervals() {
    let spin = Scenario {
        schedule: Schedule::new(vec![Step::turn(
            PlatformAxis::Z,
            40.0 * std::f64::consts::PI,
            1,
        )]),
        ..Scenario::paper(ImuErrors::default(), PaperSchedule::default())
    };
    let dir = std::env::temp_dir().join(format!("sins-spin-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("spin.mcap");
    let mut w = SessionWriter::create_with(&path, &WriterOptions::default()).unwrap();
    for (s, _) in Simulator::new(&spin).unwrap() {
        w.write_sample(&s).unwrap();
    }
    w.finish().unwrap();
    let samples = read_imu(&path, None).unwrap();
    let site = spin.site;
    let pc = PipelineConfig::new({
        let mut cfg = ProcedureConfig::default();
        cfg.site = site;
        cfg
    });
    assert_eq!(
        calibrate_detected(&samples, &pc),
        Err(PipelineError::NoStaticIntervals)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn numbers_read_as_numbers() {
    use crate::cli::significant;
    assert_eq!(significant(0.0), "0");
    assert_eq!(significant(3.0291), "3.029");
    assert_eq!(significant(0.0012346), "0.001235");
    assert_eq!(significant(123.456), "123.5");
    assert_eq!(significant(-2.5e-7), "-2.500e-7");
    assert_eq!(significant(4.2e6), "4.200e6");
}

/// A simulated log is calibrated with the table state it recorded (the same numbers as the
/// procedure on the simulator's stream), the truth is printed beside every estimate, and
/// `--output` keeps every channel.
#[test]
fn simulated_log_uses_its_table_state_and_truth() {
    use crate::cli::calibrate::calibrate;
    use sins_lab::records::{table_record, truth_record};
    // The paper's schedule (60-s dwells): every bias observable.
    let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default());
    let dir = std::env::temp_dir().join(format!("sins-cal-truth-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sim.mcap");
    let mut w = SessionWriter::create_with(&path, &WriterOptions::default()).unwrap();
    let all: Vec<_> = Simulator::new(&sc).unwrap().collect();
    for (s, t) in &all {
        w.write_sample(s).unwrap();
        w.write_table_state(&table_record(t)).unwrap();
        w.write_truth(&truth_record(t)).unwrap();
    }
    w.set_scenario(&scenario_record(&sc, None).unwrap())
        .unwrap();
    w.finish().unwrap();

    let mut a = args(path.clone());
    a.model = ModelArg::Joint;
    a.output = Some(dir.join("out.mcap"));
    let report = calibrate(&a).unwrap();
    assert_eq!(report.positions, "table");
    let cfg = procedure_config(&a, Some(&sc), None).unwrap();
    let direct = calibrate_with_table(
        all.iter().map(|(s, t)| (*s, TableState::from(t))),
        &sc.schedule.position_tags(),
        &PipelineConfig::new(cfg),
    )
    .unwrap();
    // The same estimate (to the unit conversion's rounding).
    assert!(
        (report.heading_pitch_roll_deg[0] - direct.euler.heading_rad.to_degrees()).abs() < 1e-12
    );
    // The truth beside every observable estimate, in σ units: a seeded run with honest σ.
    let truth = report.truth_heading_pitch_roll_deg.expect("truth");
    assert!((truth[0] - report.heading_pitch_roll_deg[0]).abs() < 0.1);
    for z in report.attitude_error_sigmas.unwrap() {
        assert!(z.abs() < 4.0, "{z}");
    }
    let mut checked = 0;
    for p in report.gyro_bias_deg_h.iter().chain(&report.accel_bias_ug) {
        assert!(p.truth.is_some());
        if p.observable {
            assert!(p.error_sigmas.unwrap().abs() < 4.0, "{p:?}");
            checked += 1;
        }
    }
    assert_eq!(checked, 6, "observable biases");
    // The truth is the realised constant, not the datasheet's nominal value.
    assert_ne!(report.gyro_bias_deg_h[0].truth, Some(0.0));
    // Every channel is in the new log.
    let out = dir.join("out.mcap");
    assert_eq!(sins_log::read_table(&out).unwrap().len(), all.len());
    assert_eq!(sins_log::read_truth(&out).unwrap().len(), all.len());
    assert_eq!(read_imu(&out, None).unwrap().len(), all.len());
    // Detection on request.
    a.detect = true;
    a.output = None;
    assert_eq!(calibrate(&a).unwrap().positions, "detected");
    std::fs::remove_dir_all(&dir).ok();
}

/// Wrong but valid sensor axes make a turn read reversed: the error says the axes are the
/// likely cause and how to give them, and only then, and names the axes under which the
/// record calibrates — the log's own (FLU) among them (issue 30 item 4).
#[test]
fn reversed_turns_point_to_the_sensor_axes() {
    use crate::cli::calibrate::calibrate;
    let sc = Scenario::paper(
        ImuErrors::navigation_grade(),
        PaperSchedule {
            dwell_s: 10.0,
            ..Default::default()
        },
    );
    let dir = std::env::temp_dir().join(format!("sins-cal-axes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("sim.mcap");
    let mut w = SessionWriter::create_with(&path, &WriterOptions::default()).unwrap();
    for (s, _) in Simulator::new(&sc).unwrap() {
        w.write_sample(&s).unwrap();
    }
    w.set_scenario(&scenario_record(&sc, None).unwrap())
        .unwrap();
    w.finish().unwrap();
    let letters = ["f", "b", "l", "r", "u", "d"];
    let (mut hinted, mut tried) = (0, 0);
    for x in letters {
        for y in letters {
            for z in letters {
                let Ok(axes) = format!("{x}{y}{z}").parse::<sins_core::axes::SensorAxes>() else {
                    continue;
                };
                let mut a = args(path.clone());
                a.model = ModelArg::Joint;
                a.detect = true;
                a.sensor_axes = Some(axes);
                tried += 1;
                if let Err(e) = calibrate(&a) {
                    let m = e.to_string();
                    if m.contains("measured the commanded turn reversed") {
                        hinted += 1;
                        assert!(m.contains("--sensor-axes"), "{m}");
                        // The axes that fit are tried and named: the log's own among them.
                        let fit = m
                            .split("the record calibrates with --sensor-axes ")
                            .nth(1)
                            .unwrap_or_else(|| panic!("no axes named: {m}"));
                        assert!(fit.split(" or ").any(|a| a.trim() == "flu"), "{m}");
                    }
                }
            }
        }
    }
    assert!(tried >= 24, "{tried}");
    assert!(hinted >= 1, "no axes gave a reversed turn");
    // The log's own axes calibrate without a hint.
    let mut a = args(path.clone());
    a.detect = true;
    assert!(calibrate(&a).is_ok());
    std::fs::remove_dir_all(&dir).ok();
}

/// A navigation-grade session of the paper's schedule written as a real rig writes it: the
/// samples only (no scenario, no table state, no truth).
fn samples_only_log(
    name: &str,
    glitch: Option<(usize, f64)>,
) -> (std::path::PathBuf, Vec<ImuSample>) {
    let sc = Scenario::paper(ImuErrors::navigation_grade(), PaperSchedule::default()).with_trial(2);
    let mut samples: Vec<ImuSample> = Simulator::new(&sc).unwrap().map(|(s, _)| s).collect();
    if let Some((dwell, size)) = glitch {
        let iv =
            sins_lab::noise_from_record::static_intervals(&samples, &Default::default()).unwrap();
        let mid = 0.5 * (iv[dwell].0 + iv[dwell].1);
        let i = samples.partition_point(|s| s.t_s < mid);
        samples[i].dtheta_rad.y += size;
    }
    let dir = std::env::temp_dir().join(format!("sins-cal-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("rig.mcap");
    let mut w = SessionWriter::create_with(&path, &WriterOptions::default()).unwrap();
    for s in &samples {
        w.write_sample(s).unwrap();
    }
    w.finish().unwrap();
    (path, samples)
}

/// `--imu navigation` and no `--imu` on a samples-only log: the report says where the noise
/// came from (the grade; the record, with its estimate and the matched grade's priors), prints
/// the bound of the problem solved, and equals the library's calibration of the same samples
/// in memory (what the Monte Carlo tests of `sins-lab` run).
#[test]
fn samples_only_log_noise_from_datasheet_or_record() {
    use sins_lab::log_calibration::{calibrate_samples, NoiseChoice};
    let (path, samples) = samples_only_log("noise", None);
    let mut a = args(path.clone());
    a.model = ModelArg::Joint;
    a.latitude_deg = Some(60.0);
    a.imu = Some("navigation".into());
    let nav = crate::cli::calibrate::calibrate(&a).unwrap();
    let noise = nav.noise.as_ref().unwrap();
    assert_eq!(
        (noise.source, noise.imu.as_deref()),
        ("grade", Some("navigation"))
    );
    assert!((noise.gyro_white_deg_sqrt_h - 0.002).abs() < 1e-12);
    assert_eq!(nav.warnings, Vec::<String>::new());
    let b = nav.bound_heading_pitch_roll_arcmin.unwrap();
    assert!((b[0] - nav.predicted_error_std_arcmin[0]).abs() < 1e-9 * b[0]);
    let lib = calibrate_samples(
        &mut samples.clone(),
        ProcedureConfig::default(),
        &NoiseChoice::Datasheet {
            source: "grade",
            label: "navigation".into(),
            imu: Box::new(ImuErrors::navigation_grade()),
        },
        false,
    )
    .unwrap();
    assert_eq!(
        nav.heading_pitch_roll_deg[0],
        lib.cal.euler.heading_rad / DEG
    );

    // The same datasheet from an IMU file: the same calibration, its path in the report; a
    // name that is neither a grade nor a file is refused with the grades listed.
    let file = path.with_file_name("nav.json");
    std::fs::write(
        &file,
        serde_json::to_string(&ImuErrors::navigation_grade()).unwrap(),
    )
    .unwrap();
    a.imu = Some(file.display().to_string());
    let from_file = crate::cli::calibrate::calibrate(&a).unwrap();
    let noise = from_file.noise.as_ref().unwrap();
    assert_eq!(noise.source, "file");
    assert_eq!(noise.imu, a.imu);
    assert_eq!(from_file.heading_pitch_roll_deg, nav.heading_pitch_roll_deg);
    a.imu = Some("navigaton".into());
    let e = crate::cli::calibrate::calibrate(&a)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("navigation, tactical, industrial, consumer"),
        "{e}"
    );

    a.imu = None;
    let rec = crate::cli::calibrate::calibrate(&a).unwrap();
    let noise = rec.noise.as_ref().unwrap();
    assert_eq!(
        (noise.source, noise.imu.as_deref()),
        ("record", Some("navigation"))
    );
    let est = noise.estimated.as_ref().unwrap();
    assert_eq!(est.dwells, 10);
    assert!((noise.gyro_quantum_arcsec - 1.0).abs() < 1e-9);
    assert!(
        (noise.gyro_white_deg_sqrt_h / 0.002 - 1.0).abs() < 0.25,
        "{noise:?}"
    );
    // Never held at zero while σ pretends they are known: 10× the navigation datasheet.
    assert_eq!(noise.priors.gyro_misalignment_urad, Some(100.0));
    let text = rec.to_text();
    assert!(
        text.contains("estimated from the record (Allan variance of 10 dwells"),
        "{text}"
    );
    assert!(
        text.contains("10× the navigation grade's datasheet"),
        "{text}"
    );
    assert!(text.contains("Cramér–Rao bound of this problem"), "{text}");
    let lib = calibrate_samples(
        &mut samples.clone(),
        ProcedureConfig::default(),
        &NoiseChoice::Record,
        false,
    )
    .unwrap();
    assert_eq!(
        rec.heading_pitch_roll_deg[0],
        lib.cal.euler.heading_rad / DEG
    );
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

/// `--latitude-deg 0` on a 60° log warns with the latitude the gyros
/// measured; a glitch is named with its position and `--robust` removes it.
#[test]
fn wrong_latitude_and_glitch_warn_and_robust_removes_the_glitch() {
    let (path, _) = samples_only_log("lat0", None);
    // `run` prints each of these warnings to stderr as `warning: …`, and `--json` puts them in
    // the report's `warnings`.
    let mut a = args(path.clone());
    a.latitude_deg = Some(0.0);
    let r = crate::cli::calibrate::calibrate(&a).unwrap();
    let err = r.warnings.join("\n");
    let measured: f64 = err
        .split("the gyros measured the Earth rate of latitude ")
        .nth(1)
        .and_then(|t| t.split('°').next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{err}"));
    assert!((measured - 60.0).abs() < 0.5, "{err}");
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("check --latitude-deg")),
        "{:?}",
        r.warnings
    );
    std::fs::remove_dir_all(path.parent().unwrap()).ok();

    let (path, _) = samples_only_log("glitch", Some((3, 5e-4)));
    let mut a = args(path.clone());
    a.model = ModelArg::Joint;
    a.latitude_deg = Some(60.0);
    let r = crate::cli::calibrate::calibrate(&a).unwrap();
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("series 1 position 3") && w.contains("--robust")),
        "{:?}",
        r.warnings
    );
    a.robust = true;
    let rr = crate::cli::calibrate::calibrate(&a).unwrap();
    assert_eq!(rr.rejected_samples.len(), 1);
    assert_eq!(rr.rejected_samples[0].channel, "gyro y");
    assert_eq!(rr.warnings.len(), 1, "{:?}", rr.warnings);
    assert!(rr.warnings[0].starts_with("--robust replaced 1 increment"));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();

    // A glitch that splits its dwell: an error that points to --robust, and --robust mends it.
    let (path, _) = samples_only_log("split", Some((3, 1e-3)));
    let mut a = args(path.clone());
    a.model = ModelArg::Joint;
    a.latitude_deg = Some(60.0);
    let e = crate::cli::calibrate::calibrate(&a)
        .unwrap_err()
        .to_string();
    assert!(e.contains("try --robust"), "{e}");
    a.robust = true;
    assert_eq!(
        crate::cli::calibrate::calibrate(&a)
            .unwrap()
            .rejected_samples
            .len(),
        1
    );
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}
