//! `sins calibrate FILE.mcap`: the procedure on a session log (simulated or real).
//!
//! The samples are read from the log's IMU topic; the static positions are found by the static
//! detector (the log need not carry the table state), the turns between them integrated from
//! the gyros. The procedure's settings come from the scenario stored in a simulated log
//! (latitude, series 3, δ, n) or from the options. The result is printed (text or JSON) and, with
//! `--output`, written with the samples into a new log as the attachment
//! `results/calibration.json`.

use std::error::Error;
use std::path::{Path, PathBuf};

use serde::Serialize;
use sins_core::axes::SensorAxes;
use sins_core::frame::Site;
use sins_core::procedure::{Calibration, Estimate, ObservationModel, ProcedureConfig, TurnSource};
use sins_core::units::{ARCMIN, DEG, DEG_PER_HOUR, G0, PPM};

use sins_core::pipeline::{calibrate_detected, PipelineConfig};
use sins_log::{LogError, SessionWriter, WriterOptions};
use sins_rig::sim::Scenario;

use crate::records::{read_record, samples_to_flu, scenario_record, Record};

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
    #[arg(long, value_enum, default_value = "consistent")]
    pub model: ModelArg,
    /// Turn source. `measured` takes the turntable's errors out, but a gyro quantization of
    /// the order of the turn accuracy sought (1 arcsec LSB, say) is not yet modelled in it.
    #[arg(long, value_enum, default_value = "commanded")]
    pub turns: TurnsArg,
    /// Print JSON instead of text.
    #[arg(long)]
    pub json: bool,
    /// Write the samples and the result into this new MCAP file.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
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
}

impl ParamReport {
    fn new(e: &Estimate, unit: f64) -> Self {
        ParamReport {
            value: e.value.map(|v| v / unit),
            std_dev: e.std_dev.is_finite().then(|| e.std_dev / unit),
            observable: e.observable,
        }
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
        }
    }

    /// The report as text.
    pub fn to_text(&self) -> String {
        let f = |p: &ParamReport| match (p.value, p.std_dev) {
            (Some(v), Some(s)) => format!("{v:>12.6} ± {:<10}", significant(s)),
            _ => format!("{:>12} {:<12}", "unobservable", ""),
        };
        let mut s = format!("calibration ({} model)\n", self.model);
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
        let [h, p, r] = self.two_vector_heading_pitch_roll_deg;
        s += &format!("two-vector on raw readings: heading {h:.5}°, pitch {p:.5}°, roll {r:.5}°\n");
        for d in &self.series {
            s += &format!(
                "series {}: {} positions, rank {}/{}, residual RMS {} deg/h, {} µg\n",
                d.series,
                d.positions,
                d.rank,
                d.unknowns,
                significant(d.gyro_residual_rms_deg_h),
                significant(d.accel_residual_rms_ug)
            );
        }
        s
    }
}

/// A number with four significant digits, in plain notation where that reads well
/// (0.001 … 10⁵) and in scientific notation otherwise; zero as `0`.
pub fn significant(x: f64) -> String {
    let a = x.abs();
    if x == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.3e}")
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
    cfg.site = site;
    if let Some(sc) = scenario {
        cfg.q_sensor_from_platform = sc.turntable.q_sensor_from_platform;
        cfg.gyro_quantization_rad = sc.imu.gyro.quantization_lsb;
        cfg.accel_quantization_m_s = sc.imu.accel.quantization_lsb;
        // δ, n and series 3 from the schedule.
        sc.schedule.procedure_shape().apply_to(&mut cfg);
    }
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
    Ok(crate::records::stored_scenario(&sins_log::info(path)?))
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

/// Runs `sins calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<(), Box<dyn Error>> {
    let Record {
        mut samples,
        site,
        axes,
        scenario,
    } = read_record(&args.file, args.topic.as_deref())?;
    let cfg = procedure_config(args, scenario.as_ref(), site)?;
    let axes = args.sensor_axes.unwrap_or(axes);
    samples_to_flu(&mut samples, axes);
    let pc = PipelineConfig::new(cfg);
    let cal = calibrate_detected(&samples, &pc).map_err(|e| no_turns_hint(e, &args.file))?;
    let report = CalibrationReport::new(&cal);
    if let Some(out) = &args.output {
        let mut w = SessionWriter::create_with(out, &WriterOptions::default())?;
        for s in &samples {
            w.write_sample(s)?;
        }
        if let Some(sc) = &scenario {
            w.set_scenario(&scenario_record(sc, None)?)?;
        }
        w.write_result("calibration", &report)?;
        w.finish()?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", report.to_text());
    }
    Ok(())
}
