//! Heading input: the plate's heading change over each travel, from this project's
//! navigation engine or from an attitude table written by other software.
//!
//! Headings run clockwise from north, in degrees. Only heading *changes* enter the
//! transfer, so the reference of the heading (true or grid north, a constant offset of the
//! IMU on the plate) does not matter.
//!
//! Two forms:
//! - [`HeadingInput::Travels`]: one heading change per travel, e.g. the navigation
//!   engine's `{depart_s, arrive_s, heading_change_deg, heading_change_sd_deg,
//!   height_change_m}`. A travel names its run and direction, or is matched to the
//!   protocol's travel windows by time overlap.
//! - [`HeadingInput::Attitude`]: an attitude table (KINGSPAD's ATT output, seed Table 4.2:
//!   time, roll, pitch, heading and their standard deviations). The heading change of a
//!   travel is the heading of the first record at or after the arrival minus that of the
//!   last record at or before the departure (the seed took azimuth differences at the ends
//!   of the ZUPTs, ch. 4.5).

use super::error::EvaluationError;
use super::protocol::{Protocol, TravelDirection};
use crate::units::Angle;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Heading data for the runs of a protocol.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum HeadingInput {
    /// One heading change per travel.
    Travels {
        /// What produced the values (software, version, file).
        source: String,
        /// The travels.
        travels: Vec<TravelHeading>,
    },
    /// An attitude table; heading changes are taken over the protocol's travel windows.
    Attitude {
        /// What produced the table.
        source: String,
        /// Records in increasing time.
        records: Vec<AttitudeRecord>,
    },
}

/// The heading change over one travel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TravelHeading {
    /// Run number, if known; otherwise matched by time to the protocol's travel windows.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub run: Option<u32>,
    /// Descent or ascent, if known (required together with `run`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub direction: Option<TravelDirection>,
    /// Last epoch before the departure, seconds on the campaign's time scale.
    pub depart_s: f64,
    /// First epoch after the arrival, seconds.
    pub arrive_s: f64,
    /// Heading after minus heading before, degrees, clockwise, in (−180, 180].
    pub heading_change_deg: f64,
    /// Standard deviation of the heading change, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_change_sd_deg: Option<f64>,
    /// Height after minus height before, metres (negative for a descent).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_change_m: Option<f64>,
    /// Why the source could not measure this travel (e.g. samples missing while the cage
    /// moved): `heading_change_deg` is then not a measurement, and the run is excluded
    /// and left out of `all_runs`, with this reason.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub failure: Option<String>,
    /// What makes the measurement doubtful (e.g. a stop at either end that failed the
    /// ZUPT test): the run stays in `all_runs` but is excluded from the screened result
    /// with these reasons.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub flags: Vec<String>,
}

/// One attitude record (KINGSPAD ATT, seed Table 4.2).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct AttitudeRecord {
    /// Epoch, seconds on the campaign's time scale (KINGSPAD: TIME or TMOD).
    pub time_s: f64,
    /// Roll φ, degrees.
    pub roll_deg: f64,
    /// Pitch θ, degrees.
    pub pitch_deg: f64,
    /// Heading (azimuth) ψ, degrees, clockwise from north.
    pub heading_deg: f64,
    /// σ of the roll, arc seconds.
    pub roll_sd_arcsec: f64,
    /// σ of the pitch, arc seconds.
    pub pitch_sd_arcsec: f64,
    /// σ of the heading, arc seconds.
    pub heading_sd_arcsec: f64,
}

impl From<&crate::nav::solution::TravelSummary> for TravelHeading {
    /// A travel of the navigation engine, unlabelled (matched to the protocol by time).
    fn from(t: &crate::nav::solution::TravelSummary) -> Self {
        TravelHeading {
            run: None,
            direction: None,
            depart_s: t.depart_s,
            arrive_s: t.arrive_s,
            heading_change_deg: t.heading_change_deg,
            heading_change_sd_deg: Some(t.heading_change_sd_deg),
            height_change_m: Some(t.height_change_m),
            failure: None,
            flags: Vec::new(),
        }
    }
}

impl HeadingInput {
    /// Build a travel input from the navigation engine's travels (unlabelled; matched to
    /// the protocol's travel windows by time).
    pub fn from_travels(
        source: impl Into<String>,
        travels: impl IntoIterator<Item = TravelHeading>,
    ) -> Self {
        HeadingInput::Travels {
            source: source.into(),
            travels: travels.into_iter().collect(),
        }
    }

    /// What produced the heading data.
    pub fn source(&self) -> &str {
        match self {
            HeadingInput::Travels { source, .. } | HeadingInput::Attitude { source, .. } => source,
        }
    }
}

/// A heading change resolved for one travel of one run.
#[derive(Clone, Debug, PartialEq)]
pub struct ResolvedTravel {
    /// Heading change (after − before), clockwise.
    pub heading_change: Angle,
    /// Its standard deviation, if known.
    pub heading_change_sd: Option<Angle>,
    /// Departure and arrival epochs used, seconds.
    pub depart_s: Option<f64>,
    /// See `depart_s`.
    pub arrive_s: Option<f64>,
    /// Where the heading change came from, for the report.
    pub source: String,
    /// The source's reason it has no measurement (see [`TravelHeading::failure`]).
    pub failure: Option<String>,
    /// Doubts about the measurement (see [`TravelHeading::flags`]).
    pub flags: Vec<String>,
}

/// A travel window of the protocol, as the matcher needs it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Window {
    pub run: u32,
    pub direction: TravelDirection,
    pub depart_s: Option<f64>,
    pub arrive_s: Option<f64>,
}

/// Resolve heading changes of the protocol's travels from a heading input. Returns, per
/// window in the given order, the resolved travel or `None` when the input does not cover
/// it.
pub(crate) fn resolve(
    input: &HeadingInput,
    windows: &[Window],
    max_gap_s: f64,
) -> Result<Vec<Option<ResolvedTravel>>, EvaluationError> {
    match input {
        HeadingInput::Travels { source, travels } => {
            validate_travels(travels)?;
            windows
                .iter()
                .map(|w| match_travel(travels, w, source))
                .collect()
        }
        HeadingInput::Attitude { source, records } => {
            validate_attitude(records)?;
            windows
                .iter()
                .map(|w| attitude_change(records, w, source, max_gap_s))
                .collect()
        }
    }
}

fn validate_travels(travels: &[TravelHeading]) -> Result<(), EvaluationError> {
    for (index, t) in travels.iter().enumerate() {
        let bad = |field: &'static str, message: String| EvaluationError::InvalidHeadingInput {
            item: format!("travels[{index}]"),
            field,
            message,
        };
        for (field, v) in [
            ("depart_s", t.depart_s),
            ("arrive_s", t.arrive_s),
            ("heading_change_deg", t.heading_change_deg),
        ] {
            if !v.is_finite() {
                return Err(bad(field, format!("{v} is not a finite number")));
            }
        }
        if t.arrive_s < t.depart_s {
            return Err(bad(
                "arrive_s",
                format!(
                    "arrival {} s is before departure {} s",
                    t.arrive_s, t.depart_s
                ),
            ));
        }
        if !(t.heading_change_deg > -180.0 && t.heading_change_deg <= 180.0) {
            return Err(EvaluationError::AngleOutOfRange {
                item: format!("heading input travels[{index}]"),
                field: "heading_change_deg".into(),
                value: t.heading_change_deg,
                range: "(-180, 180] degrees".into(),
            });
        }
        if let Some(sd) = t.heading_change_sd_deg
            && !(sd.is_finite() && sd >= 0.0)
        {
            return Err(bad(
                "heading_change_sd_deg",
                format!("{sd} is not a non-negative number"),
            ));
        }
        if t.run.is_some() != t.direction.is_some() {
            return Err(bad(
                "run",
                "give both `run` and `direction`, or neither (then the travel is matched by time)"
                    .into(),
            ));
        }
    }
    Ok(())
}

fn match_travel(
    travels: &[TravelHeading],
    w: &Window,
    source: &str,
) -> Result<Option<ResolvedTravel>, EvaluationError> {
    let labelled: Vec<usize> = travels
        .iter()
        .enumerate()
        .filter(|(_, t)| t.run == Some(w.run) && t.direction == Some(w.direction))
        .map(|(i, _)| i)
        .collect();
    let chosen = match labelled.as_slice() {
        [i] => Some(*i),
        [] => {
            // Unlabelled travels are matched by overlap with the protocol's window.
            let (Some(d), Some(a)) = (w.depart_s, w.arrive_s) else {
                return Ok(None);
            };
            let overlapping: Vec<usize> = travels
                .iter()
                .enumerate()
                .filter(|(_, t)| t.run.is_none() && t.depart_s.max(d) < t.arrive_s.min(a))
                .map(|(i, _)| i)
                .collect();
            match overlapping.as_slice() {
                [] => None,
                [i] => Some(*i),
                many => {
                    return Err(EvaluationError::AmbiguousTravel {
                        run: w.run,
                        travel: w.direction,
                        candidates: many.to_vec(),
                    });
                }
            }
        }
        many => {
            return Err(EvaluationError::AmbiguousTravel {
                run: w.run,
                travel: w.direction,
                candidates: many.to_vec(),
            });
        }
    };
    Ok(chosen.map(|i| {
        let t = &travels[i];
        ResolvedTravel {
            heading_change: Angle::from_deg(t.heading_change_deg),
            heading_change_sd: t.heading_change_sd_deg.map(Angle::from_deg),
            depart_s: Some(t.depart_s),
            arrive_s: Some(t.arrive_s),
            source: format!("{source}, travels[{i}]"),
            failure: t.failure.clone(),
            flags: t.flags.clone(),
        }
    }))
}

fn validate_attitude(records: &[AttitudeRecord]) -> Result<(), EvaluationError> {
    let mut previous: Option<f64> = None;
    for (index, r) in records.iter().enumerate() {
        let item = format!("attitude record {index}");
        let fields = [
            ("time_s", r.time_s),
            ("roll_deg", r.roll_deg),
            ("pitch_deg", r.pitch_deg),
            ("heading_deg", r.heading_deg),
            ("roll_sd_arcsec", r.roll_sd_arcsec),
            ("pitch_sd_arcsec", r.pitch_sd_arcsec),
            ("heading_sd_arcsec", r.heading_sd_arcsec),
        ];
        for (field, v) in fields {
            if !v.is_finite() {
                return Err(EvaluationError::InvalidHeadingInput {
                    item,
                    field,
                    message: format!("{v} is not a finite number"),
                });
            }
            if field.ends_with("_sd_arcsec") && v < 0.0 {
                return Err(EvaluationError::InvalidHeadingInput {
                    item,
                    field,
                    message: format!("standard deviation {v} is negative"),
                });
            }
        }
        for (field, v, lo, hi) in [
            ("heading_deg", r.heading_deg, -180.0, 360.0),
            ("roll_deg", r.roll_deg, -180.0, 180.0),
            ("pitch_deg", r.pitch_deg, -90.0, 90.0),
        ] {
            if !(lo..=hi).contains(&v) {
                return Err(EvaluationError::AngleOutOfRange {
                    item,
                    field: field.into(),
                    value: v,
                    range: format!("[{lo}, {hi}] degrees"),
                });
            }
        }
        if let Some(p) = previous
            && r.time_s <= p
        {
            return Err(EvaluationError::InvalidHeadingInput {
                item,
                field: "time_s",
                message: format!("time {} s does not increase (previous {p} s)", r.time_s),
            });
        }
        previous = Some(r.time_s);
    }
    Ok(())
}

fn attitude_change(
    records: &[AttitudeRecord],
    w: &Window,
    source: &str,
    max_gap_s: f64,
) -> Result<Option<ResolvedTravel>, EvaluationError> {
    let (Some(depart), Some(arrive)) = (w.depart_s, w.arrive_s) else {
        return Ok(None);
    };
    let before = records.partition_point(|r| r.time_s <= depart);
    let after = records.partition_point(|r| r.time_s < arrive);
    let (Some(b), Some(a)) = (
        before.checked_sub(1).and_then(|i| records.get(i)),
        records.get(after),
    ) else {
        return Err(EvaluationError::AttitudeNotCovering {
            run: w.run,
            travel: w.direction,
            depart_s: depart,
            arrive_s: arrive,
        });
    };
    let gap = (depart - b.time_s).max(a.time_s - arrive);
    if gap > max_gap_s {
        return Err(EvaluationError::AttitudeGapTooLarge {
            run: w.run,
            travel: w.direction,
            gap_s: gap,
            limit_s: max_gap_s,
        });
    }
    let change = (Angle::from_deg(a.heading_deg) - Angle::from_deg(b.heading_deg)).difference();
    Ok(Some(ResolvedTravel {
        heading_change: change,
        // The absolute-heading σ of a filter are strongly correlated between epochs, so
        // the σ of their difference cannot be derived from the table.
        heading_change_sd: None,
        depart_s: Some(b.time_s),
        arrive_s: Some(a.time_s),
        source: format!("{source}, records at {} s and {} s", b.time_s, a.time_s),
        failure: None,
        flags: Vec::new(),
    }))
}

/// Errors reading an attitude table, with the line and column.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AttitudeParseError {
    /// A field that is not a number.
    #[error("attitude table line {line}, column {column}: {field} {text:?} is not a number")]
    NotANumber {
        /// 1-based line.
        line: usize,
        /// 1-based column (characters) where the field starts.
        column: usize,
        /// Field name.
        field: &'static str,
        /// The text found.
        text: String,
    },
    /// A line with the wrong number of fields.
    #[error(
        "attitude table line {line}: expected 7 fields (time, roll, pitch, heading and their standard deviations), found {found}"
    )]
    FieldCount {
        /// 1-based line.
        line: usize,
        /// Fields found.
        found: usize,
    },
    /// A header that does not name the expected columns.
    #[error("attitude table line {line}: header {header:?} does not name the columns {expected:?}")]
    Header {
        /// 1-based line.
        line: usize,
        /// The header found.
        header: String,
        /// The expected column names.
        expected: &'static [&'static str],
    },
}

/// Column names of a CSV attitude table with a header row, in KINGSPAD's order.
pub const ATTITUDE_COLUMNS: [&str; 7] = [
    "time_s",
    "roll_deg",
    "pitch_deg",
    "heading_deg",
    "roll_sd_arcsec",
    "pitch_sd_arcsec",
    "heading_sd_arcsec",
];

/// Read an attitude table: seven numeric columns in KINGSPAD ATT order (seed Table 4.2:
/// time [s], roll, pitch, heading [deg], σ roll, σ pitch, σ heading [arc seconds]),
/// separated by whitespace or commas. Blank lines and lines starting with `#` or `%` are
/// comments. A first non-comment line that is not numeric must be a header naming
/// [`ATTITUDE_COLUMNS`] in that order.
pub fn parse_attitude_table(text: &str) -> Result<Vec<AttitudeRecord>, AttitudeParseError> {
    let mut records = Vec::new();
    let mut seen_data_or_header = false;
    for (line_index, line) in text.lines().enumerate() {
        let line_no = line_index + 1;
        let trimmed = line.trim();
        if trimmed.is_empty() || trimmed.starts_with('#') || trimmed.starts_with('%') {
            continue;
        }
        let fields = split_fields(line);
        let first_is_number = fields
            .first()
            .is_some_and(|(_, f)| f.parse::<f64>().is_ok());
        if !seen_data_or_header && !first_is_number {
            seen_data_or_header = true;
            let names: Vec<&str> = fields.iter().map(|(_, f)| *f).collect();
            if names != ATTITUDE_COLUMNS {
                return Err(AttitudeParseError::Header {
                    line: line_no,
                    header: trimmed.to_owned(),
                    expected: &ATTITUDE_COLUMNS,
                });
            }
            continue;
        }
        seen_data_or_header = true;
        if fields.len() != 7 {
            return Err(AttitudeParseError::FieldCount {
                line: line_no,
                found: fields.len(),
            });
        }
        let mut values = [0.0; 7];
        for (slot, ((column, text), name)) in
            values.iter_mut().zip(fields.iter().zip(ATTITUDE_COLUMNS))
        {
            *slot = text.parse().map_err(|_| AttitudeParseError::NotANumber {
                line: line_no,
                column: *column,
                field: name,
                text: (*text).to_owned(),
            })?;
        }
        let [
            time_s,
            roll_deg,
            pitch_deg,
            heading_deg,
            roll_sd,
            pitch_sd,
            heading_sd,
        ] = values;
        records.push(AttitudeRecord {
            time_s,
            roll_deg,
            pitch_deg,
            heading_deg,
            roll_sd_arcsec: roll_sd,
            pitch_sd_arcsec: pitch_sd,
            heading_sd_arcsec: heading_sd,
        });
    }
    Ok(records)
}

/// Fields of a line split at whitespace and commas, with their 1-based character columns.
fn split_fields(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start: Option<usize> = None;
    let mut column_of_start = 0;
    for (column, (byte, ch)) in line.char_indices().enumerate() {
        let sep = ch.is_whitespace() || ch == ',';
        match (sep, start) {
            (false, None) => {
                start = Some(byte);
                column_of_start = column + 1;
            }
            (true, Some(s)) => {
                out.push((column_of_start, &line[s..byte]));
                start = None;
            }
            _ => {}
        }
    }
    if let Some(s) = start {
        out.push((column_of_start, &line[s..]));
    }
    out
}

/// The travel windows of a protocol's runs, descent then ascent per run.
pub(crate) fn windows(protocol: &Protocol) -> Vec<Window> {
    protocol
        .runs
        .iter()
        .flat_map(|r| {
            [
                (TravelDirection::Descent, &r.descent),
                (TravelDirection::Ascent, &r.ascent),
            ]
            .map(|(direction, t)| Window {
                run: r.number,
                direction,
                depart_s: t.depart_s,
                arrive_s: t.arrive_s,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(time_s: f64, heading_deg: f64) -> AttitudeRecord {
        AttitudeRecord {
            time_s,
            roll_deg: 0.1,
            pitch_deg: -0.2,
            heading_deg,
            roll_sd_arcsec: 5.0,
            pitch_sd_arcsec: 5.0,
            heading_sd_arcsec: 60.0,
        }
    }

    fn window(run: u32, direction: TravelDirection, d: f64, a: f64) -> Window {
        Window {
            run,
            direction,
            depart_s: Some(d),
            arrive_s: Some(a),
        }
    }

    #[test]
    fn attitude_change_uses_the_epochs_around_the_travel() {
        let records = vec![
            record(90.0, 359.9),
            record(100.0, 359.95),
            record(180.0, 10.0),
            record(190.0, 10.05),
        ];
        let input = HeadingInput::Attitude {
            source: "test".into(),
            records,
        };
        let w = [window(1, TravelDirection::Descent, 110.0, 170.0)];
        let r = resolve(&input, &w, 300.0).unwrap().remove(0).unwrap();
        // Across the 360° seam: 10.0 − 359.95 = +10.05°.
        assert!((r.heading_change.deg() - 10.05).abs() < 1e-9);
        assert_eq!(r.depart_s, Some(100.0));
        assert_eq!(r.arrive_s, Some(180.0));
        assert_eq!(r.heading_change_sd, None);
    }

    #[test]
    fn attitude_gaps_and_coverage_are_errors() {
        let input = HeadingInput::Attitude {
            source: "test".into(),
            records: vec![record(100.0, 1.0), record(900.0, 2.0)],
        };
        let w = [window(2, TravelDirection::Ascent, 110.0, 170.0)];
        let err = resolve(&input, &w, 300.0).unwrap_err().to_string();
        assert!(err.contains("run 2") && err.contains("ascent"), "{err}");
        let w = [window(3, TravelDirection::Descent, 50.0, 170.0)];
        let err = resolve(&input, &w, 1e9).unwrap_err().to_string();
        assert!(err.contains("run 3"), "{err}");
    }

    #[test]
    fn unlabelled_travels_match_by_time_and_ambiguity_is_an_error() {
        let t = |d: f64, a: f64, h: f64| TravelHeading {
            run: None,
            direction: None,
            depart_s: d,
            arrive_s: a,
            heading_change_deg: h,
            heading_change_sd_deg: Some(1e-4),
            height_change_m: None,
            failure: None,
            flags: Vec::new(),
        };
        let input =
            HeadingInput::from_travels("nav", vec![t(100.0, 170.0, 5.0), t(400.0, 470.0, -5.0)]);
        let w = [
            window(1, TravelDirection::Descent, 105.0, 165.0),
            window(1, TravelDirection::Ascent, 405.0, 465.0),
            window(2, TravelDirection::Descent, 900.0, 965.0),
        ];
        let r = resolve(&input, &w, 300.0).unwrap();
        assert!((r[0].as_ref().unwrap().heading_change.deg() - 5.0).abs() < 1e-12);
        assert!((r[1].as_ref().unwrap().heading_change.deg() + 5.0).abs() < 1e-12);
        assert!(r[2].is_none());
        let w = [window(1, TravelDirection::Descent, 0.0, 1000.0)];
        let err = resolve(&input, &w, 300.0).unwrap_err().to_string();
        assert!(err.contains("ambiguous"), "{err}");
    }

    #[test]
    fn attitude_table_text_with_and_without_header() {
        let text =
            "# KINGSPAD ATT\n100.0 0.1 -0.2 359.95 5 5 60\n180.0, 0.1, -0.2, 10.0, 5, 5, 60\n";
        let r = parse_attitude_table(text).unwrap();
        assert_eq!(r.len(), 2);
        assert_eq!(r[1].heading_deg, 10.0);
        let csv = "time_s,roll_deg,pitch_deg,heading_deg,roll_sd_arcsec,pitch_sd_arcsec,heading_sd_arcsec\n1,0,0,5,1,1,1\n";
        assert_eq!(parse_attitude_table(csv).unwrap().len(), 1);
        let bad = "100.0 0.1 -0.2 x 5 5 60\n";
        let err = parse_attitude_table(bad).unwrap_err();
        assert_eq!(
            err,
            AttitudeParseError::NotANumber {
                line: 1,
                column: 16,
                field: "heading_deg",
                text: "x".into()
            }
        );
        assert!(matches!(
            parse_attitude_table("time heading\n").unwrap_err(),
            AttitudeParseError::Header { line: 1, .. }
        ));
        assert!(matches!(
            parse_attitude_table("1 2 3\n").unwrap_err(),
            AttitudeParseError::FieldCount { line: 1, found: 3 }
        ));
    }
}
