//! The averaging intervals' times of readings given without samples: laid end to end in order
//! when the caller gives none (as documented), checked when given — never silently replaced.
//! The joint model's correlated noise terms (Gauss–Markov and random-walk biases) use these
//! times: dwells all put at `[0, d]` made every dwell share one bias realisation, and the σ
//! over 60 seeded sessions read 2.6 × too small (issue 29).

use crate::errors::{config, Result};

/// The start of every interval \[s\] for `durations_s`: `starts_s` checked (finite, each at or
/// after the end of the one before: in order, not overlapping), or, without them, laid end to
/// end from 0. `name` names the argument in errors, `context` goes in front of them
/// (`"trial 3: "`, or empty). The durations are the procedure's to check (a zero, negative or
/// non-finite one is its `ProcedureError` naming the field).
pub fn interval_starts(
    durations_s: &[f64],
    starts_s: Option<&[f64]>,
    name: &str,
    context: &str,
) -> Result<Vec<f64>> {
    let Some(starts) = starts_s else {
        let mut t = 0.0;
        return Ok(durations_s
            .iter()
            .map(|d| {
                let s = t;
                t += d;
                s
            })
            .collect());
    };
    let mut previous_end = f64::NEG_INFINITY;
    for (k, (s, d)) in starts.iter().zip(durations_s).enumerate() {
        if !s.is_finite() {
            return Err(config(format!(
                "{context}{name}[{k}]: expected a finite start time [s], got {}",
                sins_core::error::Num(*s)
            )));
        }
        // A little slack for times that are sums of rounded intervals.
        if *s < previous_end - 1e-9 * previous_end.abs().max(1.0) {
            return Err(config(format!(
                "{context}{name}[{k}] = {} s starts before interval {} ends ({} s): the intervals must \
                 be in order and not overlap",
                sins_core::error::Num(*s),
                k - 1,
                sins_core::error::Num(previous_end)
            )));
        }
        previous_end = s + d;
    }
    Ok(starts.to_vec())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_to_end_by_default_and_checked_when_given() {
        assert_eq!(
            interval_starts(&[2.0, 3.0, 1.0], None, "t", "").unwrap(),
            vec![0.0, 2.0, 5.0]
        );
        let ok = [0.0, 10.0, 20.0];
        assert_eq!(interval_starts(&[5.0; 3], Some(&ok), "t", "").unwrap(), ok);
        for bad in [[0.0, 3.0, 20.0], [0.0, f64::NAN, 20.0], [10.0, 0.0, 20.0]] {
            assert!(
                interval_starts(&[5.0; 3], Some(&bad), "t", "").is_err(),
                "{bad:?}"
            );
        }
    }
}
