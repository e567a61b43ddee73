//! `sins convert`: a PSINS `.imu` or CSV recording to a session MCAP file, streamed: one line
//! is read and one sample written at a time, so memory does not grow with the file. The format
//! is found from the content ([`sins_log::detect_format`]), not the extension; a CSV is read
//! with the `--columns`, `--rate-hz`, `--accel-unit`, `--gyro-unit`, `--increments` options.

use std::collections::BTreeMap;
use std::error::Error;
use std::path::PathBuf;

use sins_core::units::{ARCSEC, DEG};
use sins_log::csv::CsvReader;
use sins_log::psins::{PsinsHeader, PsinsReader};
use sins_log::{LogError, RecordFormat, SessionWriter, WriterOptions};

use super::calibrate_hand::CsvArgs;
use super::{progress_of, CompressionArg, PROGRESS_STEP};

pub use sins_log::SOURCE_METADATA;

/// Arguments of `sins convert`.
#[derive(Debug, Clone, clap::Args)]
pub struct ConvertArgs {
    /// Input recording: PSINS text (.imu) or CSV (the format is read from the content).
    pub input: PathBuf,
    /// Output MCAP file (default: the input with extension .mcap). An existing file is
    /// replaced, only once the new one is complete; the input itself is refused.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Chunk compression.
    #[arg(long, value_enum, default_value = "zstd")]
    pub compression: CompressionArg,
    /// No progress bar or summary line.
    #[arg(short, long)]
    pub quiet: bool,
    /// How a CSV input is read.
    #[command(flatten)]
    pub csv: CsvArgs,
}

/// A streamed text recording.
enum Source {
    Psins(Box<PsinsReader<std::io::BufReader<std::fs::File>>>),
    Csv(Box<CsvReader<std::io::BufReader<std::fs::File>>>),
}

impl Source {
    fn next(&mut self) -> Option<Result<sins_core::sample::ImuSample, LogError>> {
        match self {
            Source::Psins(r) => r.next(),
            Source::Csv(r) => r.next(),
        }
    }

    fn bytes_read(&self) -> u64 {
        match self {
            Source::Psins(r) => r.bytes_read(),
            Source::Csv(r) => r.bytes_read(),
        }
    }
}

/// The `sins.source` metadata of a PSINS header: every field, so nothing of the source is lost.
fn psins_metadata(h: &PsinsHeader, file: &std::path::Path) -> BTreeMap<String, String> {
    let v3 = |v: nalgebra::Vector3<f64>, k: f64| format!("{} {} {}", v.x / k, v.y / k, v.z / k);
    BTreeMap::from([
        ("format".to_string(), "PSINS text (.imu)".to_string()),
        ("file".to_string(), file.display().to_string()),
        (
            "pitch_roll_yaw0_deg".to_string(),
            v3(h.pitch_roll_yaw0_rad, DEG),
        ),
        (
            "velocity0_enu_m_s".to_string(),
            v3(h.velocity0_enu_m_s, 1.0),
        ),
        (
            "latitude_deg".to_string(),
            format!("{}", h.latitude_rad / DEG),
        ),
        (
            "longitude_deg".to_string(),
            format!("{}", h.longitude_rad / DEG),
        ),
        ("height_m".to_string(), format!("{}", h.height_m)),
        ("t0_s".to_string(), format!("{}", h.t0_s)),
        ("ts_s".to_string(), format!("{}", h.ts_s)),
        ("g_m_s2".to_string(), format!("{}", h.g_m_s2)),
        ("gyro_lsb_arcsec".to_string(), v3(h.gyro_lsb_rad, ARCSEC)),
        ("accel_lsb_m_s".to_string(), v3(h.accel_lsb_m_s, 1.0)),
        ("sensor_axes".to_string(), "rfu".to_string()),
    ])
}

/// Runs `sins convert`.
pub fn run(args: &ConvertArgs) -> Result<(), Box<dyn Error>> {
    let in_file = |e| sins_lab::records::in_file(&args.input, e);
    let out = args
        .output
        .clone()
        .unwrap_or_else(|| args.input.with_extension("mcap"));
    // Before anything is read or written: `sins convert a.imu -o a.imu` (or a PSINS file
    // named `rec.mcap` converted to its default output) would replace the only copy.
    sins_log::output::check_not_input(&out, &[&args.input])?;
    let format = sins_log::detect_format(&args.input).map_err(in_file)?;
    let (mut reader, meta) = match format {
        RecordFormat::Psins => {
            let r = PsinsReader::open(&args.input).map_err(in_file)?;
            let meta = psins_metadata(r.header(), &args.input);
            (Source::Psins(Box::new(r)), meta)
        }
        RecordFormat::Csv => {
            let opts = args.csv.options(None).csv;
            let r = CsvReader::open(&args.input, &opts).map_err(in_file)?;
            let meta = BTreeMap::from([
                ("format".to_string(), "CSV".to_string()),
                ("file".to_string(), args.input.display().to_string()),
                ("columns".to_string(), opts.columns.names().join(",")),
                ("sensor_axes".to_string(), "flu".to_string()),
            ]);
            (Source::Csv(Box::new(r)), meta)
        }
        other => {
            return Err(format!(
                "{}: is {other} already: `sins convert` reads PSINS text or CSV (an MCAP log \
                 needs no conversion)",
                args.input.display()
            )
            .into())
        }
    };
    let input_bytes = std::fs::metadata(&args.input).map_or(0, |m| m.len());
    let opts = WriterOptions {
        compression: args.compression.into(),
        chunk_size: 1 << 20,
    };
    let mut w = SessionWriter::create_with(&out, &opts)?;
    w.write_metadata(SOURCE_METADATA, meta)?;
    // The sample count is not known before the end: the bar counts bytes of the input.
    let pb = progress_of(input_bytes, args.quiet, "convert", "bytes");
    let mut copy = || -> Result<u64, Box<dyn Error>> {
        while let Some(s) = reader.next() {
            w.write_sample(&s.map_err(in_file)?)?;
            if w.samples() % PROGRESS_STEP == 0 {
                pb.set_position(reader.bytes_read());
            }
        }
        Ok(w.samples())
    };
    // Streaming finds a bad row only once the output is half written: the unfinished log is a
    // temporary file that dropping the writer removes, and a file already at `out` stays.
    let n = copy()?;
    w.finish()?;
    pb.finish_and_clear();
    if !args.quiet {
        errln!("sins: wrote {n} samples to {}", out.display());
    }
    Ok(())
}
