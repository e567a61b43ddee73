//! A span read without the rest of the record (issue 29 item 11): `sins align` and `sins
//! calibrate` with `--end` stop reading at the end of the span, and what they compute from the
//! streamed span equals what they computed from the whole record read at once (the old path,
//! `sins_lab::records::read_record`, cut to the same span) — on the real PSINS record and on a
//! simulated MCAP log much longer than the span.

use std::path::{Path, PathBuf};

use sins_core::sample::ImuSample;
use sins_lab::records::{read_record, scenario_record, table_record};
use sins_lab::span::{read_span, SpanRead, SpanRequest};
use sins_rig::prelude::*;

use crate::cli::align::{align, align_read, span_of, AlignArgs, MethodArg};
use crate::cli::calibrate::{self, calibrate_read};
use crate::cli::gap_args::GapArgs;

fn align_args(file: PathBuf, start: f64, end: Option<f64>) -> AlignArgs {
    AlignArgs {
        file,
        start,
        end,
        latitude_deg: None,
        method: MethodArg::Auto,
        sensor_axes: None,
        json: false,
        imu: None,
        gaps: GapArgs::default(),
    }
}

/// The whole record read at once as the commands read it before they streamed (strict
/// timing, every sample held), cut to `span`: the oracle.
fn whole(path: &Path, span: SpanRequest) -> SpanRead {
    let record = read_record(path, None).unwrap();
    let first = record.samples[0];
    SpanRead {
        record,
        leading: None,
        trailing: None,
        first_index: 0,
        t0_s: first.t_s - first.dt_s,
        read_to_end: true,
        span,
        irregularities: Vec::new(),
    }
}

#[test]
fn a_streamed_span_of_the_real_record_aligns_as_the_whole_record() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let all = read_record(&p, None).unwrap().samples.len();
    for (start, end) in [
        (0.0, Some(300.0)),
        (100.0, Some(400.0)),
        (600.0, Some(610.0)),
        (0.0, None),
    ] {
        let a = align_args(p.clone(), start, end);
        let limits = GapArgs::default().limits().unwrap();
        let streamed = read_span(&p, None, &span_of(&a), &mut |_, _| {}).unwrap();
        let s = align_read(&a, &streamed, &limits).unwrap();
        let w = align_read(&a, &whole(&p, span_of(&a)), &limits).unwrap();
        assert_eq!(s, w, "{start}–{end:?} s");
        assert_eq!(align(&a).unwrap(), s);
        if end.is_some() {
            // The reading stopped after the span: the samples held are the span's, the
            // record's first sample and those touching the span's bounds (one ending at its
            // start, one starting at its end, the first past it), not the record's.
            assert!(!streamed.read_to_end);
            let held = streamed.record.samples.len() + usize::from(streamed.leading.is_some());
            assert!(
                held <= s.samples as usize + 4,
                "{held} held for {}",
                s.samples
            );
            assert!(held < all / 2, "{held} of {all}");
        } else {
            assert!(streamed.read_to_end);
        }
    }
}

/// A paper session of `dwell_s` dwells, then a still tail of `tail_s`: a record much longer
/// than the session a span of it calibrates.
fn long_session(path: &Path, dwell_s: f64, tail_s: f64) -> f64 {
    let p = PaperSchedule {
        dwell_s,
        ..PaperSchedule::default()
    };
    let mut sc = Scenario::paper(ImuErrors::navigation_grade(), p);
    sc.seed = 29;
    let mut w = sins_log::SessionWriter::create(path).unwrap();
    w.set_scenario(&scenario_record(&sc, None).unwrap())
        .unwrap();
    let mut last: Option<ImuSample> = None;
    for (s, t) in Simulator::new(&sc).unwrap() {
        w.write_sample(&s).unwrap();
        w.write_table_state(&table_record(&t)).unwrap();
        last = Some(s);
    }
    let last = last.unwrap();
    let session_s = last.t_s;
    // The last position held on (its last sample's increments repeated).
    let n = (tail_s / last.dt_s) as usize;
    for k in 1..=n {
        w.write_sample(&ImuSample {
            t_s: last.t_s + last.dt_s * k as f64,
            ..last
        })
        .unwrap();
    }
    w.finish().unwrap();
    session_s
}

#[test]
fn a_streamed_span_of_a_simulated_log_calibrates_and_aligns_as_the_whole_log() {
    let dir = std::env::temp_dir().join(format!("sins-span-read-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("long.mcap");
    let session_s = long_session(&path, 10.0, 900.0);
    let all = read_record(&path, None).unwrap().samples.len();

    let mut a = super::calibrate_log::args(path.clone());
    a.end = Some(session_s + 1.0);
    let span = calibrate::span_of(&a).unwrap();
    let limits = a.gaps.limits().unwrap();
    let streamed = read_span(&path, None, &span, &mut |_, _| {}).unwrap();
    assert!(!streamed.read_to_end);
    let held = streamed.record.samples.len();
    assert!(held < all / 3, "{held} of {all} samples held");
    let s = calibrate_read(&a, streamed, &limits).unwrap();
    let w = calibrate_read(&a, whole(&path, span), &limits).unwrap();
    assert_eq!(s, w);
    assert_eq!(calibrate::calibrate(&a).unwrap(), s);
    assert!(s.warnings.is_empty(), "{:?}", s.warnings);
    // A span is calibrated on its detected positions (the table state is the whole log's).
    assert_eq!(s.positions, "detected");

    // An alignment on the first dwell, and one starting inside the tail.
    for (start, end) in [
        (0.0, Some(8.0)),
        (session_s + 100.0, Some(session_s + 200.0)),
    ] {
        let a = align_args(path.clone(), start, end);
        let lim = GapArgs::default().limits().unwrap();
        let streamed = read_span(&path, None, &span_of(&a), &mut |_, _| {}).unwrap();
        assert!(!streamed.read_to_end);
        let r = align_read(&a, &streamed, &lim).unwrap();
        assert_eq!(r, align_read(&a, &whole(&path, span_of(&a)), &lim).unwrap());
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_span_that_is_no_span_or_past_the_end_is_refused_as_before() {
    let Some(p) = sins_testkit::data::lasergyro_file() else {
        return;
    };
    let lim = GapArgs::default().limits().unwrap();
    for (start, end, says) in [
        (1e6, None, "outside the record"),
        (0.0, Some(1e5), "outside the record"),
        (20.0, Some(10.0), "start < end"),
        (f64::NAN, Some(10.0), "outside the record"),
    ] {
        let a = align_args(p.clone(), start, end);
        let streamed = align(&a).unwrap_err().to_string();
        let w = align_read(&a, &whole(&p, span_of(&a)), &lim)
            .unwrap_err()
            .to_string();
        assert_eq!(streamed, w, "{start}–{end:?}");
        assert!(streamed.contains(says), "{streamed}");
    }
    let mut c = super::calibrate_log::args(p);
    c.start = 20.0;
    c.end = Some(10.0);
    let e = calibrate::calibrate(&c).unwrap_err().to_string();
    assert!(e.contains("--start 20 --end 10"), "{e}");
}
