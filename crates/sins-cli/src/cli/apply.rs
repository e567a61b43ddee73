//! `sins apply CAL.json IN -o OUT`: a table-free calibration applied to a record.
//!
//! `CAL.json` is a `sins.imu-calibration/1` document (`sins calibrate --method
//! ferraris|poses -o`) or imucal's calibration JSON of data in m/s^2 (or g) and deg/s (or
//! rad/s). `IN` is any record `sins_log::read_record` reads; `OUT` is an MCAP session log of
//! the corrected samples (as `sins convert` writes), in the record's own axes, with the
//! calibration attached as `results/imu_calibration.json` and the input's site and axes in its
//! `sins.source` metadata.

use std::collections::BTreeMap;
use std::error::Error;
use std::path::{Path, PathBuf};

use sins_core::correction::ImuCorrection;
use sins_core::units::DEG;
use sins_lab::imu_calibration::imucal::{CountsScale, ImucalCalibration};
use sins_lab::imu_calibration::{apply_to_samples, ImuCalibrationDoc};
use sins_log::{SessionWriter, WriterOptions, SOURCE_METADATA};

use super::calibrate_hand::CsvArgs;
use super::{progress_of, CompressionArg};

/// Arguments of `sins apply`.
#[derive(Debug, Clone, clap::Args)]
pub struct ApplyArgs {
    /// The calibration: a sins.imu-calibration/1 document or imucal's calibration JSON.
    pub calibration: PathBuf,
    /// The record to correct (MCAP, rosbag2 folder, PSINS, CSV).
    pub input: PathBuf,
    /// The MCAP log of the corrected samples. An existing file is replaced, only once the new
    /// one is complete; the inputs themselves are refused.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The IMU topic of an MCAP input (default: the only one).
    #[arg(long)]
    pub topic: Option<String>,
    /// How a CSV input is read.
    #[command(flatten)]
    pub csv: CsvArgs,
    /// Chunk compression.
    #[arg(long, value_enum, default_value = "zstd")]
    pub compression: CompressionArg,
    /// No progress bar or summary line.
    #[arg(short, long)]
    pub quiet: bool,
}

/// The calibration in a file: our document, or imucal's JSON (told by its `cal_type` key).
pub fn read_calibration(path: &Path) -> Result<(ImuCorrection, ImuCalibrationDoc), Box<dyn Error>> {
    let in_file = |e: &dyn Error| format!("{}: {e}", path.display());
    let text = std::fs::read_to_string(path).map_err(|e| in_file(&e))?;
    let is_imucal = serde_json::from_str::<serde_json::Value>(&text)
        .ok()
        .is_some_and(|v| v.get("cal_type").is_some() && v.get("schema").is_none());
    if is_imucal {
        let c = ImucalCalibration::from_json(&text)
            .and_then(|i| i.to_correction(CountsScale::default()))
            .map_err(|e| in_file(&e))?;
        let mut doc =
            ImuCalibrationDoc::new("imucal", &c, sins_core::ferraris::IMUCAL_GRAVITY_M_S2);
        doc.source = Some(path.display().to_string());
        return Ok((c, doc));
    }
    let doc = ImuCalibrationDoc::from_json(&text).map_err(|e| in_file(&e))?;
    Ok((doc.correction()?, doc))
}

/// Runs `sins apply`.
pub fn run(args: &ApplyArgs) -> Result<(), Box<dyn Error>> {
    sins_log::output::check_not_input(&args.output, &[&args.calibration, &args.input])?;
    let (cal, doc) = read_calibration(&args.calibration)?;
    let mut record = sins_log::read_record(&args.input, &args.csv.options(args.topic.as_deref()))?;
    apply_to_samples(&cal, &mut record.samples);
    let opts = WriterOptions {
        compression: args.compression.into(),
        chunk_size: 1 << 20,
    };
    let mut w = SessionWriter::create_with(&args.output, &opts)?;
    let mut meta = BTreeMap::from([
        (
            "format".to_string(),
            format!("{} (calibrated)", record.format),
        ),
        ("file".to_string(), args.input.display().to_string()),
        (
            "calibration".to_string(),
            args.calibration.display().to_string(),
        ),
        ("sensor_axes".to_string(), record.axes.to_string()),
    ]);
    if let Some((lat, h)) = record.site {
        meta.insert("latitude_deg".into(), format!("{}", lat / DEG));
        meta.insert("height_m".into(), format!("{h}"));
    }
    w.write_metadata(SOURCE_METADATA, meta)?;
    let pb = progress_of(record.samples.len() as u64, args.quiet, "apply", "samples");
    for (k, s) in record.samples.iter().enumerate() {
        w.write_sample(s)?;
        if k as u64 % super::PROGRESS_STEP == 0 {
            pb.set_position(k as u64);
        }
    }
    w.write_result("imu_calibration", &doc)?;
    w.finish()?;
    pb.finish_and_clear();
    if !args.quiet {
        errln!(
            "sins: wrote {} corrected samples to {}",
            record.samples.len(),
            args.output.display()
        );
    }
    Ok(())
}
