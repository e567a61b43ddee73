//! imucal's section lists and the Ferraris method on a record.
//!
//! A section list marks each Ferraris section by rows of the record (0-based, `end`
//! excluded — pandas' `iloc[start:end]`), as imucal's `example_ferraris_session_list.json`:
//! `{"x_p": {"start": 540, "end": 1271}, …}`. The transposed form pandas'
//! `DataFrame.to_json()` writes for imucal's section-list frame (`{"start": {"x_p": 540, …},
//! "end": {…}}`) is read too.

use std::collections::BTreeMap;

use serde::Deserialize;
use sins_core::ferraris::{ferraris, FerrarisConfig, FerrarisResult, FerrarisSections, Section};
use sins_core::frame::Site;
use sins_core::poses::{quality, StaticIntervals};
use sins_core::sample::ImuSample;

use super::document::{ImuCalibrationDoc, IntervalDoc, RotationDoc};
use super::ImuCalibrationError;

/// Rows `start..end` of a record (0-based, `end` excluded).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SectionRange {
    /// First row.
    pub start: u64,
    /// One past the last row.
    pub end: u64,
}

/// The nine sections of a Ferraris session as rows of a record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SectionList {
    /// In the order of [`Section::ALL`].
    pub ranges: [SectionRange; 9],
}

impl SectionList {
    /// Reads imucal's JSON section list (either form of the [module](self)).
    ///
    /// # Errors
    ///
    /// Not JSON of that shape, a label that is no Ferraris section, a section missing.
    pub fn from_json(text: &str) -> Result<Self, ImuCalibrationError> {
        let json = |e: serde_json::Error| ImuCalibrationError::Json {
            what: "section list",
            message: e.to_string(),
        };
        let v: serde_json::Value = serde_json::from_str(text).map_err(json)?;
        let transposed = v
            .as_object()
            .is_some_and(|o| o.len() == 2 && o.contains_key("start") && o.contains_key("end"));
        let by_label: BTreeMap<String, SectionRange> = if transposed {
            let cols: BTreeMap<String, BTreeMap<String, u64>> =
                serde_json::from_value(v).map_err(json)?;
            let (starts, ends) = (&cols["start"], &cols["end"]);
            let mut out = BTreeMap::new();
            for (label, &start) in starts {
                let end = *ends.get(label).ok_or_else(|| ImuCalibrationError::Json {
                    what: "section list",
                    message: format!("section \"{label}\" has a start but no end"),
                })?;
                out.insert(label.clone(), SectionRange { start, end });
            }
            out
        } else {
            serde_json::from_value(v).map_err(json)?
        };
        Self::from_labels(by_label.iter().map(|(k, v)| (k.as_str(), *v)))
    }

    /// From `(imucal label, rows)` pairs.
    ///
    /// # Errors
    ///
    /// A label that is no Ferraris section, a section missing.
    pub fn from_labels<'a>(
        pairs: impl IntoIterator<Item = (&'a str, SectionRange)>,
    ) -> Result<Self, ImuCalibrationError> {
        let mut ranges: [Option<SectionRange>; 9] = [None; 9];
        for (label, r) in pairs {
            let s =
                Section::from_label(label).ok_or_else(|| ImuCalibrationError::SectionUnknown {
                    label: label.to_string(),
                })?;
            ranges[s as usize] = Some(r);
        }
        let mut out = [SectionRange { start: 0, end: 0 }; 9];
        for s in Section::ALL {
            out[s as usize] = ranges[s as usize]
                .ok_or(ImuCalibrationError::SectionMissing { label: s.label() })?;
        }
        Ok(SectionList { ranges: out })
    }

    /// The rows of a section.
    pub fn range(&self, s: Section) -> SectionRange {
        self.ranges[s as usize]
    }

    /// The sections of a record whose rows carry labels (imucal's `annotated_session.csv`
    /// `part` column): each label's rows, which must be consecutive.
    ///
    /// # Errors
    ///
    /// A label that is no Ferraris section, a section missing or split in two runs.
    pub fn from_row_labels<S: AsRef<str>>(labels: &[S]) -> Result<Self, ImuCalibrationError> {
        let mut runs: Vec<(&str, SectionRange)> = Vec::new();
        for (k, l) in labels.iter().enumerate() {
            let l = l.as_ref();
            let k = k as u64;
            match runs.last_mut() {
                Some((last, r)) if *last == l => r.end = k + 1,
                _ => {
                    if runs.iter().any(|(x, _)| *x == l) {
                        return Err(ImuCalibrationError::Json {
                            what: "section labels",
                            message: format!("section \"{l}\" is split in two runs of rows"),
                        });
                    }
                    runs.push((
                        l,
                        SectionRange {
                            start: k,
                            end: k + 1,
                        },
                    ));
                }
            }
        }
        Self::from_labels(runs)
    }
}

/// The Ferraris calibration of a record and its document.
#[derive(Debug, Clone, PartialEq)]
pub struct FerrarisRecord {
    /// The closed form's result (raw units = the record's: SI).
    pub result: FerrarisResult,
    /// The `sins.imu-calibration/1` document.
    pub doc: ImuCalibrationDoc,
}

/// The note on what the Ferraris σ contains.
pub const FERRARIS_SIGMA_NOTE: &str = "sensor noise of the sections only (white noise, each \
     face mean's scatter over its samples, the rotations' integrals from the faces' pooled \
     scatter); the placement of the faces by hand and the axis and angle of each rotation, \
     which the method cannot see, are not in it: a lower bound";

/// The Ferraris method on the rows `list` marks in `samples` (rates and specific forces in
/// the record's axes), `site` stated in the document if given (the method uses its gravity
/// only through `cfg.gravity_m_s2`).
///
/// # Errors
///
/// A section outside the record, or what [`ferraris`] refuses.
pub fn ferraris_record(
    samples: &[ImuSample],
    list: &SectionList,
    cfg: &FerrarisConfig,
    site: Option<&Site>,
) -> Result<FerrarisRecord, ImuCalibrationError> {
    let mut sections = FerrarisSections::default();
    for s in Section::ALL {
        let r = list.range(s);
        let rows = samples.len();
        if !(r.start < r.end && r.end <= rows as u64) {
            return Err(ImuCalibrationError::SectionOutOfRange {
                label: s.label().into(),
                start: r.start,
                end: r.end,
                samples: rows,
            });
        }
        for x in &samples[r.start as usize..r.end as usize] {
            sections[s].push(&x.dtheta_rad, &x.dv_m_s, x.dt_s);
        }
    }
    let result = ferraris(&sections, cfg)?;
    let c = &result.correction;
    let g = cfg.gravity_m_s2;
    let mut doc = ImuCalibrationDoc::new("ferraris", c, g);
    doc.set_covariance(&result.covariance, FERRARIS_SIGMA_NOTE);
    if let Some(site) = site {
        doc.site.latitude_rad = Some(site.latitude_rad);
        doc.site.height_m = site.height_m;
    }
    let span = |r: crate::imu_calibration::SectionRange| {
        let first = &samples[r.start as usize];
        (first.t_s - first.dt_s, samples[r.end as usize - 1].t_s)
    };
    let mut residuals = Vec::with_capacity(6);
    for s in Section::FACES {
        let r = list.range(s);
        let (start_s, end_s) = span(r);
        let mean = sections[s].mean_accel();
        let resid = c.accel.apply(&mean).norm() - g.abs();
        residuals.push(resid);
        doc.static_intervals.push(IntervalDoc {
            label: Some(s.label().into()),
            start_s,
            end_s,
            samples: sections[s].samples(),
            mean_specific_force_m_s2: mean.into(),
            norm_residual_m_s2: resid,
        });
    }
    // Record order, as the document promises.
    doc.static_intervals
        .sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    for (k, s) in Section::ROTATIONS.into_iter().enumerate() {
        let r = list.range(s);
        let (start_s, end_s) = span(r);
        doc.rotations.push(RotationDoc {
            label: Some(s.label().into()),
            start_s,
            end_s,
            samples: sections[s].samples(),
            integrated_angle_rad: result.integrated_angles_rad[k],
            stated_angle_rad: Some(cfg.rotation_angle_rad),
        });
        if result.reversed_rotations[k] {
            doc.warnings.push(format!(
                "rotation {s} was measured the other way ({:.1} deg) than stated ({:.1} deg): \
                 the gyro matrix has a negative diagonal entry for it",
                result.integrated_angles_rad[k].to_degrees(),
                cfg.rotation_angle_rad.to_degrees()
            ));
        }
    }
    doc.rotations
        .sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
    if result.gyro_mirrored {
        doc.warnings.push(
            "the gyro matrix has a negative determinant: the corrected gyro frame is a mirror \
             image of the raw one (reversed rotations, or a left-handed triad)"
                .into(),
        );
    }
    // The moves between the faces are transitions the closed form never used: the gravity
    // direction the calibrated gyros carry across them against the next face's is a
    // held-out figure of the gyro calibration.
    let mut faces: Vec<(usize, usize)> = Section::FACES
        .iter()
        .map(|s| {
            let r = list.range(*s);
            (r.start as usize, r.end as usize)
        })
        .collect();
    faces.sort_unstable();
    if let Ok(ivs) = StaticIntervals::from_ranges(samples, &faces) {
        if let Ok(q) = quality(samples, &ivs, c, site, None, g.abs()) {
            if q.transitions > 0 {
                doc.quality.gravity_transfer_rms_deg = Some(q.carry_rms_deg);
                doc.quality.gravity_transfer_max_deg = Some(q.carry_worst_deg);
            }
        }
    }
    let n = residuals.len() as f64;
    doc.quality.pose_norm_rms_m_s2 =
        Some((residuals.iter().map(|r| r * r).sum::<f64>() / n).sqrt());
    doc.quality.pose_norm_max_m_s2 = Some(residuals.iter().fold(0.0, |m, r| f64::max(m, r.abs())));
    doc.quality.accel_bias_spread_m_s2 = Some(result.bias_spread_raw.into());
    Ok(FerrarisRecord { result, doc })
}
