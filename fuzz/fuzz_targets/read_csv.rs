//! Any bytes into the CSV reader, with option sets the first byte picks (imucal's defaults
//! with a rate, a time column, raw counts with offsets, increments), and any bytes as the
//! option strings: an error or samples, never a panic.
#![no_main]

use libfuzzer_sys::fuzz_target;
use sins_log::csv::{parse_csv, AccelUnit, CsvColumns, CsvOptions, GyroUnit};

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    // The option strings parse or fail, never panic.
    if let Ok(text) = std::str::from_utf8(rest) {
        let first = text.lines().next().unwrap_or("");
        let _ = first.parse::<AccelUnit>();
        let _ = first.parse::<GyroUnit>();
        let _ = first.parse::<CsvColumns>();
    }
    let mut opts = CsvOptions::default();
    match pick % 4 {
        0 => opts.rate_hz = Some(102.4),
        1 => {
            opts.columns = "t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z".parse().unwrap();
        }
        2 => {
            opts.rate_hz = Some(204.8);
            opts.accel_unit = "counts:208.9:32768".parse().unwrap();
            opts.gyro_unit = "counts:938.7:-5".parse().unwrap();
        }
        _ => {
            opts.columns = "t,acc_x,acc_y,acc_z,gyr_x,gyr_y,gyr_z".parse().unwrap();
            opts.increments = true;
            opts.accel_unit = AccelUnit::G;
            opts.gyro_unit = GyroUnit::RadPerS;
        }
    }
    if let Ok(samples) = parse_csv(rest, &opts) {
        // What comes out is finite and in time order.
        for w in samples.windows(2) {
            assert!(w[1].t_s > w[0].t_s);
        }
        for s in &samples {
            assert!(s.t_s.is_finite() && s.dt_s.is_finite());
        }
    }
});
