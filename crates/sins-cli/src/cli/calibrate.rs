//! `sins calibrate FILE.mcap`: the procedure on a session log (simulated or real).
//!
//! The samples are read from the log's IMU topic; the static positions are found by the static
//! detector (the log need not carry the table state), the turns between them integrated from
//! the gyros. The procedure's settings come from the scenario stored in a simulated log
//! (latitude, series 3, δ, n) or from the options. The result is printed (text or JSON) and, with
//! `--output`, written into a new log as the attachment `results/calibration.json`: an MCAP
//! input is copied whole (every channel, metadata record and attachment,
//! [`sins_log::annotate`]), a PSINS record becomes a log of its samples.

use std::error::Error;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sins_core::axes::SensorAxes;
use sins_core::frame::Site;
use sins_core::procedure::{Calibration, Estimate, ObservationModel, ProcedureConfig, TurnSource};
use sins_core::units::{ARCMIN, DEG, DEG_PER_HOUR, G0, PPM};

use sins_core::attitude::Attitude;
use sins_core::pipeline::{calibrate_detected, calibrate_with_table, PipelineConfig, TableState};
use sins_core::sample::ImuSample;
use sins_log::{LogError, SessionWriter, WriterOptions};
use sins_rig::imu::ImuErrors;
use sins_rig::sim::{Scenario, Simulator};
use sins_rig::RigError;

use sins_lab::records::{is_psins_path, read_record_with, samples_to_flu, Record};

/// The observation model, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ModelArg {
    /// Eqs. (7) and (13) exactly as printed.
    Paper,
    /// The physically consistent model.
    Consistent,
    /// The joint estimator: one attitude carried through every turn, priors, noise weights.
    Joint,
}

impl From<ModelArg> for ObservationModel {
    fn from(m: ModelArg) -> Self {
        match m {
            ModelArg::Paper => ObservationModel::Paper,
            ModelArg::Consistent => ObservationModel::Consistent,
            ModelArg::Joint => ObservationModel::Joint,
        }
    }
}

impl From<TurnsArg> for TurnSource {
    fn from(t: TurnsArg) -> Self {
        match t {
            TurnsArg::Commanded => TurnSource::Commanded,
            TurnsArg::Measured => TurnSource::Measured,
        }
    }
}

/// Where the turns come from, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TurnsArg {
    /// The commanded turn δ (eq. 5).
    Commanded,
    /// The turns integrated from the gyros.
    Measured,
}

/// Options of `sins calibrate`.
#[derive(Debug, Clone, clap::Args)]
pub struct CalibrateArgs {
    /// The record: an MCAP session log (sensor_msgs/msg/Imu) or a PSINS `.imu` text file.
    pub file: PathBuf,
    /// The IMU topic (default: the only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// Latitude (deg) (default: the one the log states — a simulated log's scenario, a
    /// converted record's source metadata, a PSINS header).
    #[arg(long)]
    pub latitude_deg: Option<f64>,
    /// Height (m) (with --latitude-deg).
    #[arg(long, default_value_t = 0.0)]
    pub height_m: f64,
    /// Where the sensor's x, y, z axes point, three letters of f(orward), b(ack), l(eft),
    /// r(ight), u(p), d(own) (default: what the log states, `rfu` for PSINS records, else
    /// `flu`). The samples are turned into (forward, left, up) axes first, so the calibration
    /// and the attitude are reported in those axes.
    #[arg(long)]
    pub sensor_axes: Option<SensorAxes>,
    /// Turns per series n (default: the scenario's, else 4).
    #[arg(long)]
    pub n: Option<usize>,
    /// Turn angle δ (deg) (default: the scenario's, else 22.5).
    #[arg(long)]
    pub delta_deg: Option<f64>,
    /// A series 3 was run (default: the scenario's, else no).
    #[arg(long)]
    pub series3: bool,
    /// Observation model.
    #[arg(long, value_enum, default_value = "joint")]
    pub model: ModelArg,
    /// Turn source. `measured` takes the turntable's errors out, but a gyro quantization of
    /// the order of the turn accuracy sought (1 arcsec LSB, say) is not yet modelled in it.
    #[arg(long, value_enum, default_value = "commanded")]
    pub turns: TurnsArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write a new MCAP log: the input's every channel, metadata record and attachment (a
    /// PSINS record: its samples) and the result. An existing file is replaced, only once the
    /// new one is complete; the input itself is refused.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Detect the static positions from the samples even when the log has the table state.
    #[arg(long)]
    pub detect: bool,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

/// One calibrated parameter in datasheet units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParamReport {
    /// The estimate (`null` when unobservable).
    pub value: Option<f64>,
    /// Its 1σ (`null` when unobservable).
    pub std_dev: Option<f64>,
    /// Whether the data determine it.
    pub observable: bool,
    /// The simulator's truth (simulated logs only; a bias's turn-on part).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
    /// (estimate − truth) / σ (simulated logs, observable parameters).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error_sigmas: Option<f64>,
}

impl ParamReport {
    fn new(e: &Estimate, unit: f64) -> Self {
        ParamReport {
            value: e.value.map(|v| v / unit),
            std_dev: e.std_dev.is_finite().then(|| e.std_dev / unit),
            observable: e.observable,
            truth: None,
            error_sigmas: None,
        }
    }

    /// With the truth `truth_si` (SI) beside it.
    fn with_truth(mut self, truth_si: f64, unit: f64) -> Self {
        let t = truth_si / unit;
        self.truth = Some(t);
        self.error_sigmas = match (self.value, self.std_dev) {
            (Some(v), Some(s)) if s > 0.0 => Some((v - t) / s),
            _ => None,
        };
        self
    }
}

/// The result of `sins calibrate` (JSON schema `sins.calibration/1`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CalibrationReport {
    /// `"sins.calibration/1"`.
    pub schema: &'static str,
    /// `"paper"` or `"consistent"`.
    pub model: &'static str,
    /// Gyro biases, sensor axes (deg/h).
    pub gyro_bias_deg_h: [ParamReport; 3],
    /// Accelerometer biases, sensor axes (µg).
    pub accel_bias_ug: [ParamReport; 3],
    /// Accelerometer scale-factor errors (ppm).
    pub accel_scale_ppm: [ParamReport; 3],
    /// Final attitude: heading, pitch, roll (deg) (sensor axes read forward, left, up).
    pub heading_pitch_roll_deg: [f64; 3],
    /// Final attitude as the DCM ONHE → sensor, row-major.
    pub dcm_onhe_to_sensor: [[f64; 3]; 3],
    /// Final attitude as a unit quaternion (w, x, y, z), ONHE → sensor.
    pub quaternion_wxyz: [f64; 4],
    /// Predicted 1σ errors of heading, pitch, roll (arcmin).
    pub predicted_error_std_arcmin: [f64; 3],
    /// The two-vector method on the raw readings of the same position: heading, pitch, roll
    /// (deg).
    pub two_vector_heading_pitch_roll_deg: [f64; 3],
    /// Per series: positions, rank, unknowns, gyro and accelerometer residual RMS
    /// (deg/h, µg).
    pub series: Vec<SeriesReport>,
    /// How the static positions were found: `"table"` (the log's `/rig/table` state and the
    /// scenario's schedule) or `"detected"` (static detection on the samples).
    pub positions: &'static str,
    /// The simulator's true heading, pitch, roll at the last position (deg) (simulated logs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub truth_heading_pitch_roll_deg: Option<[f64; 3]>,
    /// (estimate − truth) / σ of heading, pitch, roll (simulated logs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub attitude_error_sigmas: Option<[f64; 3]>,
}

/// The truth of a simulated log: its realised IMU errors and the true attitude at the last
/// position, from the scenario (which reproduces the run exactly).
#[derive(Debug, Clone, PartialEq)]
pub struct LogTruth {
    /// The realised IMU errors of the log's trial.
    pub imu: ImuErrors,
    /// The true attitude at the last position of the procedure.
    pub last_attitude: Attitude,
}

impl LogTruth {
    /// The truth of the scenario's trial.
    pub fn of(sc: &Scenario) -> Result<Self, RigError> {
        let imu = Simulator::new(sc)?.imu().clone();
        let last_attitude =
            sins_lab::scenario_mc::last_position_attitude(sc)?.ok_or_else(|| {
                RigError::Invalid {
                    what: "schedule".into(),
                    reason: "it has no position of the procedure".into(),
                }
            })?;
        Ok(LogTruth { imu, last_attitude })
    }
}

/// Diagnostics of one series.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SeriesReport {
    /// 1, 2 or 3.
    pub series: u8,
    /// Positions.
    pub positions: usize,
    /// Rank of the solve.
    pub rank: usize,
    /// Unknowns of the solve.
    pub unknowns: usize,
    /// Gyro residual RMS (deg/h).
    pub gyro_residual_rms_deg_h: f64,
    /// Accelerometer residual RMS (µg).
    pub accel_residual_rms_ug: f64,
}

impl CalibrationReport {
    /// The report of a calibration.
    pub fn new(cal: &Calibration) -> Self {
        let ug = 1e-6 * G0;
        let e = cal.euler;
        let t = cal.two_vector_attitude.euler();
        let m = cal
            .attitude
            .in_frame(sins_core::frame::LocalFrame::Onhe)
            .dcm();
        let q = cal
            .attitude
            .in_frame(sins_core::frame::LocalFrame::Onhe)
            .quaternion();
        CalibrationReport {
            schema: "sins.calibration/1",
            model: cal.model.as_str(),
            gyro_bias_deg_h: cal
                .gyro_bias_rad_s
                .map(|p| ParamReport::new(&p, DEG_PER_HOUR)),
            accel_bias_ug: cal.accel_bias_m_s2.map(|p| ParamReport::new(&p, ug)),
            accel_scale_ppm: cal.accel_scale.map(|p| ParamReport::new(&p, PPM)),
            heading_pitch_roll_deg: [e.heading_rad / DEG, e.pitch_rad / DEG, e.roll_rad / DEG],
            dcm_onhe_to_sensor: [0, 1, 2].map(|i| [0, 1, 2].map(|j| m[(i, j)])),
            quaternion_wxyz: [q.w, q.i, q.j, q.k],
            predicted_error_std_arcmin: [
                cal.predicted_error_std.heading_rad / ARCMIN,
                cal.predicted_error_std.pitch_rad / ARCMIN,
                cal.predicted_error_std.roll_rad / ARCMIN,
            ],
            two_vector_heading_pitch_roll_deg: [
                t.heading_rad / DEG,
                t.pitch_rad / DEG,
                t.roll_rad / DEG,
            ],
            series: cal
                .series
                .iter()
                .flatten()
                .map(|d| SeriesReport {
                    series: d.series.number(),
                    positions: d.positions,
                    rank: d.rank,
                    unknowns: d.unknowns,
                    gyro_residual_rms_deg_h: d.gyro_residual_rms_rad_s / DEG_PER_HOUR,
                    accel_residual_rms_ug: d.accel_residual_rms_m_s2 / ug,
                })
                .collect(),
            positions: "detected",
            truth_heading_pitch_roll_deg: None,
            attitude_error_sigmas: None,
        }
    }

    /// The report with the truth of a simulated log beside every estimate.
    pub fn with_truth(mut self, cal: &Calibration, truth: &LogTruth) -> Self {
        let ug = 1e-6 * G0;
        let (g, a) = (&truth.imu.gyro, &truth.imu.accel);
        for k in 0..3 {
            self.gyro_bias_deg_h[k] = self.gyro_bias_deg_h[k].with_truth(g.bias[k], DEG_PER_HOUR);
            self.accel_bias_ug[k] = self.accel_bias_ug[k].with_truth(a.bias[k], ug);
            self.accel_scale_ppm[k] = self.accel_scale_ppm[k].with_truth(a.scale_factor[k], PPM);
        }
        let t = truth.last_attitude.in_frame(cal.attitude.frame()).euler();
        let e = cal.euler;
        let s = cal.predicted_error_std;
        // Heading differences wrap at ±180°.
        let dh = (e.heading_rad - t.heading_rad + std::f64::consts::PI)
            .rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        self.truth_heading_pitch_roll_deg =
            Some([t.heading_rad / DEG, t.pitch_rad / DEG, t.roll_rad / DEG]);
        self.attitude_error_sigmas = Some([
            dh / s.heading_rad,
            (e.pitch_rad - t.pitch_rad) / s.pitch_rad,
            (e.roll_rad - t.roll_rad) / s.roll_rad,
        ]);
        self
    }

    /// The report as text.
    pub fn to_text(&self) -> String {
        let f = |p: &ParamReport| {
            let est = match (p.value, p.std_dev) {
                (Some(v), Some(s)) => format!("{v:>12.6} ± {:<10}", super::significant(s)),
                _ => format!("{:>12} {:<12}", "unobservable", ""),
            };
            match (p.truth, p.error_sigmas) {
                (Some(t), Some(z)) => format!("{est}  truth {t:>12.6}  error {z:>+6.2}σ"),
                (Some(t), None) => format!("{est}  truth {t:>12.6}"),
                _ => est,
            }
        };
        let positions = match self.positions {
            "table" => "positions from the log's table state",
            _ => "positions detected from the samples",
        };
        let mut s = format!("calibration ({} model, {positions})\n", self.model);
        for (name, unit, p) in [
            ("gyro bias", "deg/h", &self.gyro_bias_deg_h),
            ("accel bias", "µg", &self.accel_bias_ug),
            ("accel scale", "ppm", &self.accel_scale_ppm),
        ] {
            for (k, axis) in ["x", "y", "z"].iter().enumerate() {
                s += &format!("  {name:<12} {axis} [{unit:<5}] {}\n", f(&p[k]));
            }
        }
        let [h, p, r] = self.heading_pitch_roll_deg;
        let [sh, sp, sr] = self.predicted_error_std_arcmin;
        s += &format!(
            "attitude at the last position (sensor axes read as forward, left, up): heading {h:.5}°, pitch {p:.5}°, roll {r:.5}° (1σ {sh:.3}′, {sp:.3}′, {sr:.3}′)\n"
        );
        if let (Some([h, p, r]), Some([zh, zp, zr])) = (
            self.truth_heading_pitch_roll_deg,
            self.attitude_error_sigmas,
        ) {
            s += &format!(
                "truth (simulated): heading {h:.5}°, pitch {p:.5}°, roll {r:.5}° (error {zh:+.2}σ, {zp:+.2}σ, {zr:+.2}σ)\n"
            );
        }
        let [h, p, r] = self.two_vector_heading_pitch_roll_deg;
        s += &format!("two-vector on raw readings: heading {h:.5}°, pitch {p:.5}°, roll {r:.5}°\n");
        for d in &self.series {
            s += &format!(
                "series {}: {} positions, rank {}/{}, residual RMS {} deg/h, {} µg\n",
                d.series,
                d.positions,
                d.rank,
                d.unknowns,
                super::significant(d.gyro_residual_rms_deg_h),
                super::significant(d.accel_residual_rms_ug)
            );
        }
        s
    }
}

/// The procedure settings for a log: from its scenario (simulated logs) and the site it
/// states (`stated_site`, latitude and height \[rad, m\]), overridden by the options.
pub fn procedure_config(
    args: &CalibrateArgs,
    scenario: Option<&Scenario>,
    stated_site: Option<(f64, f64)>,
) -> Result<ProcedureConfig, Box<dyn Error>> {
    let mut cfg = ProcedureConfig::default();
    let site = match (args.latitude_deg, scenario, stated_site) {
        (Some(lat), _, _) => Site::new(lat * DEG, args.height_m)?,
        (None, Some(sc), _) => sc.site.site()?,
        (None, None, Some((lat, h))) => Site::new(lat, h)?,
        (None, None, None) => {
            return Err(format!(
            "{}: the log states no latitude (no scenario, no source metadata): give --latitude-deg",
            args.file.display()
        )
            .into())
        }
    };
    if let Some(sc) = scenario {
        // The mount, δ, n, series 3, the repositioning turns, the quanta, the datasheet
        // priors and noise, the table's accuracy: what the rig and the datasheet tell.
        cfg = sc.procedure_config(cfg)?;
    }
    cfg.site = site;
    if let Some(n) = args.n {
        cfg.n_turns = n;
    }
    if let Some(d) = args.delta_deg {
        cfg.delta_rad = d * DEG;
    }
    cfg.series3 |= args.series3;
    cfg.model = args.model.into();
    cfg.turns = args.turns.into();
    Ok(cfg)
}

/// The scenario stored in a simulated log, if any.
pub fn stored_scenario(path: &Path) -> Result<Option<Scenario>, LogError> {
    Ok(sins_lab::records::stored_scenario(&sins_log::info(path)?))
}

/// A record without the rig's turns (one static interval, or the first turn missing) is a
/// standing base: say so and point to `sins align`.
fn no_turns_hint(e: sins_core::pipeline::PipelineError, file: &Path) -> Box<dyn Error> {
    use sins_core::pipeline::PipelineError as P;
    use sins_core::procedure::{ProcedureError, Series};
    let standing = match &e {
        P::TooFewPositions { found, .. } => *found <= 1,
        P::Procedure(ProcedureError::TurnNotDetected { position, .. }) => {
            position.series == Series::One && position.index == 1
        }
        _ => false,
    };
    if standing {
        format!(
            "{e}\n{}: the record shows no turn of the rig — for an IMU on a standing base use `sins align {}`",
            file.display(),
            file.display()
        )
        .into()
    } else {
        e.into()
    }
}

/// The samples' table state from the log's `/rig/table`, when it has one sample for sample
/// (`None`: detect the positions instead).
fn table_states(path: &Path, samples: &[ImuSample]) -> Option<Vec<TableState>> {
    let table = sins_log::read_table(path).ok()?;
    let same = table.len() == samples.len()
        && table
            .iter()
            .zip(samples)
            .all(|(t, s)| (t.t_s - s.t_s).abs() <= 1e-9 * s.t_s.abs().max(1.0));
    same.then(|| {
        table
            .iter()
            .map(|t| TableState {
                step_index: t.step_index,
                moving: t.moving,
            })
            .collect()
    })
}

/// The calibration of a log as the arguments say (and, with `--output`, the new log).
pub fn calibrate(args: &CalibrateArgs) -> Result<CalibrationReport, Box<dyn Error>> {
    // Refused before the work, not after it: `-o` naming the input would replace the only copy.
    if let Some(out) = &args.output {
        sins_log::output::check_not_input(out, &[&args.file])?;
    }
    let Record {
        mut samples,
        site,
        axes,
        scenario,
    } = {
        let pb = super::progress(0, args.quiet || args.json, "read");
        let r = read_record_with(&args.file, args.topic.as_deref(), &mut |done, total| {
            pb.set_length(total.max(done));
            pb.set_position(done);
        })?;
        pb.finish_and_clear();
        r
    };
    let cfg = procedure_config(args, scenario.as_ref(), site)?;
    let axes = args.sensor_axes.unwrap_or(axes);
    samples_to_flu(&mut samples, axes);
    let pc = PipelineConfig::new(cfg);
    // The table state the log recorded gives the positions exactly; detection otherwise.
    let table = match (&scenario, args.detect || is_psins_path(&args.file)) {
        (Some(sc), false) => table_states(&args.file, &samples).map(|t| (sc, t)),
        _ => None,
    };
    let (cal, positions) = match &table {
        Some((sc, states)) => (
            calibrate_with_table(
                samples.iter().copied().zip(states.iter().copied()),
                &sc.schedule.position_tags(),
                &pc,
            )?,
            "table",
        ),
        None => (
            calibrate_detected(&samples, &pc).map_err(|e| no_turns_hint(e, &args.file))?,
            "detected",
        ),
    };
    let mut report = CalibrationReport::new(&cal);
    report.positions = positions;
    // A simulated log in its own axes: the truth beside every estimate.
    if let (Some(sc), true) = (&scenario, axes.is_flu()) {
        report = report.with_truth(&cal, &LogTruth::of(sc)?);
    }
    if let Some(out) = &args.output {
        write_output(out, &args.file, &samples, &report)?;
    }
    Ok(report)
}

/// Runs `sins calibrate` and prints the result.
pub fn run(args: &CalibrateArgs) -> Result<(), Box<dyn Error>> {
    let report = calibrate(args)?;
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        out!("{}", report.to_text());
    }
    Ok(())
}

/// The new log of `calibrate --output`: an MCAP input copied whole with the result attached;
/// a PSINS record's samples (in forward-left-up axes) with the result.
fn write_output(
    out: &Path,
    input: &Path,
    samples: &[ImuSample],
    report: &CalibrationReport,
) -> Result<(), Box<dyn Error>> {
    if !is_psins_path(input) {
        let result = sins_log::annotate::ResultAttachment::json("calibration", report)?;
        sins_log::annotate::copy_with_results(input, out, &[result])?;
        return Ok(());
    }
    // A PSINS record has no table state, truth or scenario: its samples and the result.
    let mut w = SessionWriter::create_with(out, &WriterOptions::default())?;
    for s in samples {
        w.write_sample(s)?;
    }
    w.write_result("calibration", report)?;
    w.finish()?;
    Ok(())
}
