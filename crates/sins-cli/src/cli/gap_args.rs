//! The time-gap options of every command that reads a record leniently (`sins align`,
//! `sins calibrate`, `sins info`): one set of flags, so that an error naming a flag names one
//! the command has.

use std::error::Error;

use clap::Args;
use sins_core::units::DEG;
use sins_lab::gaps::GapLimits;

/// How long a time gap (dropped samples) may be before the record is refused.
#[derive(Args, Debug, Clone, Copy, Default, PartialEq)]
pub struct GapArgs {
    /// The longest time gap (dropped samples) bridged inside a dwell, s (default: 50 sample
    /// periods, at most a tenth of a quarter turn at the table's rate — a simulated log's,
    /// else 10 deg/s: 0.5 s at 100 Hz). A bridged gap shortens its position's average and is
    /// reported; a longer one is an error naming its time and length.
    #[arg(long)]
    pub max_gap_s: Option<f64>,
    /// The largest angle a time gap during a turn may leave unmeasured, deg (the rate beside
    /// the gap times its length; default: what the table turns in 5 sample periods at its
    /// rate — a simulated log's, else 10 deg/s —, at most 0.9°: 0.5° at 100 Hz and 10 deg/s).
    /// A bridged turn gap is reported with that angle; a larger one is an error naming the gap
    /// and the turn.
    #[arg(long)]
    pub max_turn_gap_deg: Option<f64>,
}

impl GapArgs {
    /// The limits the flags give, checked (`--max-gap-s` 0 to 3600 s, `--max-turn-gap-deg` 0
    /// to 90 deg); the defaults where a flag is absent.
    pub fn limits(&self) -> Result<GapLimits, Box<dyn Error>> {
        if let Some(g) = self.max_gap_s {
            if !(g.is_finite() && (0.0..=3600.0).contains(&g)) {
                return Err(format!("--max-gap-s: expected 0 to 3600 s, got {g}").into());
            }
        }
        let mut limits = GapLimits {
            max_gap_s: self.max_gap_s,
            ..Default::default()
        };
        if let Some(a) = self.max_turn_gap_deg {
            if !(a.is_finite() && (0.0..=90.0).contains(&a)) {
                return Err(format!("--max-turn-gap-deg: expected 0 to 90 deg, got {a}").into());
            }
            limits.max_turn_gap_rad = Some(a * DEG);
        }
        Ok(limits)
    }
}
