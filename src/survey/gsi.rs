//! Leica GSI-8 and GSI-16 direction readings: import into a [`SetMeasurement`] and export
//! from one.
//!
//! # Format (public Leica GSI description, e.g. the TPS1100 user manual, "Data format")
//!
//! A line is a block of words separated by blanks; a GSI-16 block starts with `*`. A word
//! is: positions 1–2 the word index (WI), 3–6 information (for WI 11 the block number; for
//! measured values position 3 is reserved, 4 the automatic-index information, 5 the input
//! mode and 6 the unit code), 7 the sign, then 8 data characters (GSI-8) or 16 (GSI-16).
//! Numbers carry no decimal point; the unit code fixes the decimals.
//!
//! Words read here:
//! - 11 point number (leading zeros are padding and are removed);
//! - 21 horizontal circle reading, 22 vertical (zenith) angle: unit 2 = 400 gon with 5
//!   decimals, 3 = 360° decimal with 5 decimals, 4 = 360° sexagesimal DDD.MMSSs (last digit
//!   tenths of a second); 5 (mil) is rejected;
//! - 31 slope distance: unit 0 = metres with 3 decimals, 6 = 4 decimals, 8 = 5 decimals;
//!   feet (1, 7) are rejected (international or US survey foot cannot be told apart);
//! - 51 ppm and prism constant: data = ppm digits, then the constant's sign and 3 digits
//!   in millimetres;
//! - 87 reflector height, 88 instrument height: distance units as for 31.
//!
//! Every other word index is kept and reported ([`UnknownWord`]). A malformed word is an
//! error with its line and column.
//!
//! The face comes from the zenith angle: below 200 gon (180°) face I, above face II.
//! Consecutive pointings to the same target in the same face are the repeated pointings of
//! one reading; a new set begins when a target is read again in a face it was already
//! read in within the current set. The caller names the measurement, its station and time
//! and maps point numbers of non-net targets (mirrors, GAP1) to [`Target`]s.

use super::protocol::{Face, Pointing, Protocol, Reading, SetMeasurement, Target};
use crate::units::Angle;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// GSI word length.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GsiFormat {
    /// 8 data characters per word.
    Gsi8,
    /// 16 data characters per word; blocks start with `*`.
    Gsi16,
}

impl GsiFormat {
    fn data_len(self) -> usize {
        match self {
            GsiFormat::Gsi8 => 8,
            GsiFormat::Gsi16 => 16,
        }
    }
}

/// Angle unit codes written by [`write_set_measurement`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GsiAngleUnit {
    /// Code 2: 400 gon, 5 decimals.
    Gon,
    /// Code 3: 360° decimal, 5 decimals.
    Degrees,
    /// Code 4: 360° sexagesimal DDD.MMSSs.
    Dms,
}

/// How point numbers map to targets. Ids not listed are far targets with that point id.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TargetName {
    /// GSI point number (without padding zeros).
    pub point_id: String,
    /// The target it denotes.
    pub target: Target,
}

/// The default names of the non-net targets: `AM` anchor mirror, `PM` plate mirror,
/// `GAP1` levelled GAP1, `GAP1U` unlevelled GAP1.
pub fn default_target_names() -> Vec<TargetName> {
    [
        ("AM", Target::AnchorMirror),
        ("PM", Target::PlateMirror),
        ("GAP1", Target::Gap1Levelled),
        ("GAP1U", Target::Gap1Unlevelled),
    ]
    .into_iter()
    .map(|(p, t)| TargetName {
        point_id: p.into(),
        target: t,
    })
    .collect()
}

/// What the importer needs besides the text.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GsiImportOptions {
    /// Id of the resulting set measurement.
    pub id: String,
    /// Station point id.
    pub station: String,
    /// Time of the measurement, seconds on the campaign's time scale.
    pub time_s: Option<f64>,
    /// Declare the whole measurement single-face (then readings without a zenith angle
    /// are taken as face I).
    pub single_face: bool,
    /// Targets declared single-face.
    pub single_face_targets: Vec<Target>,
    /// Names of the non-net targets; default [`default_target_names`].
    pub target_names: Vec<TargetName>,
}

impl GsiImportOptions {
    /// Options with the default target names.
    pub fn new(id: impl Into<String>, station: impl Into<String>) -> Self {
        GsiImportOptions {
            id: id.into(),
            station: station.into(),
            time_s: None,
            single_face: false,
            single_face_targets: Vec::new(),
            target_names: default_target_names(),
        }
    }
}

/// A word with an index this importer does not use, kept for the report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct UnknownWord {
    /// 1-based line.
    pub line: usize,
    /// 1-based column where the word starts.
    pub column: usize,
    /// The word index.
    pub word_index: String,
    /// The whole word.
    pub text: String,
}

/// The result of an import.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GsiImport {
    /// The readings as a set measurement.
    pub measurement: SetMeasurement,
    /// Number of pointings read.
    pub pointings: usize,
    /// Words with indices not used, in file order.
    pub unknown_words: Vec<UnknownWord>,
    /// Lines that hold no horizontal reading (station set-up, codes), 1-based.
    pub other_lines: Vec<usize>,
}

/// Errors of the importer and the writer.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum GsiError {
    /// A word that does not follow the format.
    #[error("GSI line {line}, column {column}: {message}")]
    Malformed {
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What is wrong.
        message: String,
    },
    /// A measurement line without a word it needs.
    #[error("GSI line {line}: {message}")]
    Incomplete {
        /// 1-based line.
        line: usize,
        /// What is missing.
        message: String,
    },
    /// No measurement in the text.
    #[error("GSI text has no measurement lines (word 21)")]
    Empty,
    /// A value the writer cannot encode.
    #[error("GSI export, set {set}, {target}, {face}, pointing {pointing}: {message}")]
    Unwritable {
        /// Set number.
        set: u32,
        /// Target.
        target: Target,
        /// Face.
        face: Face,
        /// 1-based pointing.
        pointing: usize,
        /// What is wrong.
        message: String,
    },
}

struct Word<'a> {
    column: usize,
    index: &'a str,
    info: &'a [u8],
    negative: bool,
    data: &'a str,
    text: &'a str,
}

fn malformed(line: usize, column: usize, message: impl Into<String>) -> GsiError {
    GsiError::Malformed {
        line,
        column,
        message: message.into(),
    }
}

/// Split one line into words, checking the structure of each.
fn words(line_no: usize, line: &str) -> Result<Vec<Word<'_>>, GsiError> {
    let (format, body, offset) = match line.strip_prefix('*') {
        Some(rest) => (GsiFormat::Gsi16, rest, 1),
        None => (GsiFormat::Gsi8, line, 0),
    };
    let len = 7 + format.data_len();
    let mut out = Vec::new();
    let mut pos = 0;
    let bytes = body.as_bytes();
    while pos < bytes.len() {
        if bytes[pos] == b' ' || bytes[pos] == b'\t' {
            pos += 1;
            continue;
        }
        let start = pos;
        while pos < bytes.len() && bytes[pos] != b' ' && bytes[pos] != b'\t' {
            pos += 1;
        }
        let column = offset + start + 1;
        let Some(text) = body.get(start..pos) else {
            return Err(malformed(line_no, column, "not valid text"));
        };
        if !text.is_ascii() {
            return Err(malformed(
                line_no,
                column,
                format!("word {text:?} has non-ASCII characters"),
            ));
        }
        if text.len() != len {
            let name = match format {
                GsiFormat::Gsi8 => "GSI-8",
                GsiFormat::Gsi16 => "GSI-16",
            };
            return Err(malformed(
                line_no,
                column,
                format!(
                    "word {text:?} has {} characters; a {name} word has {len}",
                    text.len()
                ),
            ));
        }
        let index = &text[0..2];
        if !index.bytes().all(|b| b.is_ascii_digit()) {
            return Err(malformed(
                line_no,
                column,
                format!("word index {index:?} is not two digits"),
            ));
        }
        let negative = match text.as_bytes()[6] {
            b'+' => false,
            b'-' => true,
            other => {
                return Err(malformed(
                    line_no,
                    column + 6,
                    format!("sign {:?} is neither + nor -", char::from(other)),
                ));
            }
        };
        out.push(Word {
            column,
            index,
            info: &text.as_bytes()[2..6],
            negative,
            data: &text[7..],
            text,
        });
    }
    Ok(out)
}

fn digits(line: usize, w: &Word<'_>, s: &str, at: usize) -> Result<u64, GsiError> {
    if let Some(bad) = s.bytes().position(|b| !b.is_ascii_digit()) {
        return Err(malformed(
            line,
            w.column + at + bad,
            format!(
                "word {}: {:?} is not a digit",
                w.index,
                char::from(s.as_bytes()[bad])
            ),
        ));
    }
    s.parse::<u64>().map_err(|_| {
        malformed(
            line,
            w.column + at,
            format!("word {}: number too long", w.index),
        )
    })
}

/// The unit code, position 6 of the word.
fn unit_code(w: &Word<'_>) -> u8 {
    w.info[3]
}

/// An angle word's value in gon. Gon values are taken digit for digit (no detour through
/// radians), so a reading written by [`write_set_measurement`] reads back as the same
/// double.
fn angle_gon(line: usize, w: &Word<'_>) -> Result<f64, GsiError> {
    let n = digits(line, w, w.data, 7)?;
    let sign = if w.negative { -1.0 } else { 1.0 };
    let a = match unit_code(w) {
        b'2' => return Ok(sign * (n as f64 / 1e5)),
        b'3' => Angle::from_deg(n as f64 / 1e5),
        b'4' => {
            let deg = n / 100_000;
            let minutes = (n / 1000) % 100;
            let tenths = n % 1000;
            if minutes >= 60 || tenths >= 600 {
                return Err(malformed(
                    line,
                    w.column + 7,
                    format!(
                        "word {}: {} is not DDD.MMSSs (minutes or seconds ≥ 60)",
                        w.index, w.data
                    ),
                ));
            }
            Angle::from_deg(deg as f64)
                + Angle::from_arcsec(minutes as f64 * 60.0 + tenths as f64 / 10.0)
        }
        b'5' => {
            return Err(malformed(
                line,
                w.column + 5,
                format!("word {}: unit code 5 (mil) is not supported", w.index),
            ));
        }
        other => {
            return Err(malformed(
                line,
                w.column + 5,
                format!(
                    "word {}: unit code {:?} is not an angle unit (2 gon, 3 degrees, 4 DMS)",
                    w.index,
                    char::from(other)
                ),
            ));
        }
    };
    Ok(sign * a.gon())
}

fn distance_m(line: usize, w: &Word<'_>) -> Result<f64, GsiError> {
    let n = digits(line, w, w.data, 7)? as f64;
    let v = match unit_code(w) {
        b'0' => n / 1e3,
        b'6' => n / 1e4,
        b'8' => n / 1e5,
        b'1' | b'7' => {
            return Err(malformed(
                line,
                w.column + 5,
                format!("word {}: distances in feet are not supported", w.index),
            ));
        }
        other => {
            return Err(malformed(
                line,
                w.column + 5,
                format!(
                    "word {}: unit code {:?} is not a distance unit (0, 6, 8: metres)",
                    w.index,
                    char::from(other)
                ),
            ));
        }
    };
    Ok(if w.negative { -v } else { v })
}

fn ppm_and_prism(line: usize, w: &Word<'_>) -> Result<(f64, f64), GsiError> {
    let n = w.data.len();
    let (ppm, rest) = w.data.split_at(n - 4);
    let ppm = digits(line, w, ppm, 7)? as f64;
    let negative_constant = match rest.as_bytes()[0] {
        b'+' => false,
        b'-' => true,
        other => {
            return Err(malformed(
                line,
                w.column + 7 + n - 4,
                format!(
                    "word 51: prism constant sign {:?} is neither + nor -",
                    char::from(other)
                ),
            ));
        }
    };
    let mm = digits(line, w, &rest[1..], 7 + n - 3)? as f64;
    Ok((
        if w.negative { -ppm } else { ppm },
        if negative_constant { -mm } else { mm },
    ))
}

/// One pointing as a line of the file holds it: the instrument's point name, the face
/// its zenith angle gives, the readings and, when the line carries word 19, the minute of
/// the instrument's clock.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LinePointing {
    /// 1-based line.
    pub line: usize,
    /// Point name (word 11, padding zeros removed).
    pub name: String,
    pub face: Face,
    pub pointing: Pointing,
    /// Word 19, if the line has it.
    pub clock: Option<ClockMinute>,
}

/// A GSI time word (word 19): month, day, hour and minute of the instrument's clock; the
/// format has no year and no seconds.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct ClockMinute {
    pub month: u8,
    pub day: u8,
    pub hour: u8,
    pub minute: u8,
}

impl ClockMinute {
    /// Seconds from midnight of `first`'s day to the start of this minute, counting whole
    /// days between the two dates (a session that runs past midnight, or past the end of a
    /// year: a date before `first`'s is taken to be in the next year).
    pub fn seconds_since_midnight_of(&self, first: &ClockMinute) -> f64 {
        // Day of year in a leap year, so that 29 February has a place.
        const DAYS_BEFORE: [u32; 12] = [0, 31, 60, 91, 121, 152, 182, 213, 244, 274, 305, 335];
        let day_of_year =
            |c: &ClockMinute| DAYS_BEFORE[usize::from(c.month - 1)] + u32::from(c.day);
        let (a, b) = (day_of_year(first), day_of_year(self));
        let days = if b >= a { b - a } else { b + 366 - a };
        f64::from(days) * 86_400.0 + f64::from(self.hour) * 3600.0 + f64::from(self.minute) * 60.0
    }
}

/// What the lines of a GSI text hold: their pointings, in file order.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct PointingLines {
    pub pointings: Vec<LinePointing>,
    pub unknown_words: Vec<UnknownWord>,
    pub other_lines: Vec<usize>,
    /// Word 88, the last one given.
    pub instrument_height_m: Option<f64>,
}

/// A time word's clock minute, `MMDDhhmm` in its last 8 data characters.
fn clock_minute(line: usize, w: &Word<'_>) -> Result<ClockMinute, GsiError> {
    let at = w.data.len().saturating_sub(8);
    let n = digits(line, w, &w.data[at..], 7 + at)?;
    let field = |k: u32| ((n / 10u64.pow(k)) % 100) as u8;
    let clock = ClockMinute {
        month: field(6),
        day: field(4),
        hour: field(2),
        minute: field(0),
    };
    let valid = (1..=12).contains(&clock.month)
        && (1..=31).contains(&clock.day)
        && clock.hour < 24
        && clock.minute < 60;
    if !valid || w.data[..at].bytes().any(|b| b != b'0') {
        return Err(malformed(
            line,
            w.column,
            format!(
                "time word {:?} is not month, day, hour and minute (MMDDhhmm)",
                w.text
            ),
        ));
    }
    Ok(clock)
}

/// Reads every line of a GSI-8 or GSI-16 text (both may be mixed line by line) into its
/// pointings. Without a zenith angle a pointing is face I when `single_face`, an error
/// otherwise.
pub(crate) fn read_pointings(text: &str, single_face: bool) -> Result<PointingLines, GsiError> {
    let mut unknown_words = Vec::new();
    let mut other_lines = Vec::new();
    let mut pointings = Vec::new();
    let mut instrument_height_m = None;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let content = raw.trim_end_matches(['\r', ' ', '\t']);
        if content.trim().is_empty() {
            continue;
        }
        let ws = words(line, content)?;
        let mut point = None;
        let mut hz = None;
        let mut zenith = None;
        let mut clock = None;
        let mut pointing = Pointing::new(0.0, None);
        for w in &ws {
            match w.index {
                "11" => {
                    let id = w.data.trim_start_matches('0');
                    point = Some(if id.is_empty() {
                        "0".to_owned()
                    } else {
                        id.to_owned()
                    });
                }
                "19" => clock = Some(clock_minute(line, w)?),
                "21" => hz = Some(angle_gon(line, w)?),
                "22" => zenith = Some((angle_gon(line, w)?, w.column)),
                "31" => pointing.slope_distance_m = Some(distance_m(line, w)?),
                "51" => {
                    let (ppm, mm) = ppm_and_prism(line, w)?;
                    pointing.ppm = Some(ppm);
                    pointing.prism_constant_mm = Some(mm);
                }
                "87" => pointing.reflector_height_m = Some(distance_m(line, w)?),
                "88" => instrument_height_m = Some(distance_m(line, w)?),
                _ => unknown_words.push(UnknownWord {
                    line,
                    column: w.column,
                    word_index: w.index.to_owned(),
                    text: w.text.to_owned(),
                }),
            }
        }
        let Some(hz_gon) = hz else {
            other_lines.push(line);
            continue;
        };
        let Some(name) = point else {
            return Err(GsiError::Incomplete {
                line,
                message: "horizontal angle (word 21) without a point number (word 11)".into(),
            });
        };
        if !(0.0..400.0).contains(&hz_gon) {
            return Err(GsiError::Incomplete {
                line,
                message: format!("horizontal angle {hz_gon} gon is outside [0, 400)"),
            });
        }
        pointing.hz_gon = hz_gon;
        let face = match zenith {
            Some((g, column)) => {
                pointing.zenith_gon = Some(g);
                if g > 0.0 && g < 200.0 {
                    Face::One
                } else if g > 200.0 && g < 400.0 {
                    Face::Two
                } else {
                    return Err(malformed(
                        line,
                        column,
                        format!(
                            "zenith angle {g} gon gives no face (it must be in (0, 200) or (200, 400) gon)"
                        ),
                    ));
                }
            }
            None if single_face => Face::One,
            None => {
                return Err(GsiError::Incomplete {
                    line,
                    message: "no zenith angle (word 22), so the face is unknown (declare the measurement single-face to read face I)".into(),
                });
            }
        };
        pointings.push(LinePointing {
            line,
            name,
            face,
            pointing,
            clock,
        });
    }
    Ok(PointingLines {
        pointings,
        unknown_words,
        other_lines,
        instrument_height_m,
    })
}

/// A reading and the lines its pointings came from.
#[derive(Clone, Debug, PartialEq)]
pub(crate) struct LineReading {
    pub reading: Reading,
    pub first_line: usize,
    pub last_line: usize,
}

/// The one rule that groups pointings into readings and sets: consecutive pointings to
/// the same target in the same face are the repeated pointings of one reading; a new set
/// begins when a target is read again in a face it was already read in within the current
/// set.
pub(crate) fn group_readings(
    pointings: impl IntoIterator<Item = (usize, Target, Face, Pointing)>,
) -> Vec<LineReading> {
    let mut readings: Vec<LineReading> = Vec::new();
    let mut set = 1;
    let mut closed: Vec<(Target, Face)> = Vec::new();
    for (line, target, face, pointing) in pointings {
        if let Some(last) = readings.last_mut()
            && last.reading.target == target
            && last.reading.face == face
        {
            last.reading.pointings.push(pointing);
            last.last_line = line;
            continue;
        }
        if let Some(last) = readings.last() {
            closed.push((last.reading.target.clone(), last.reading.face));
        }
        if closed.contains(&(target.clone(), face)) {
            set += 1;
            closed.clear();
        }
        readings.push(LineReading {
            reading: Reading {
                set,
                face,
                target,
                pointings: vec![pointing],
            },
            first_line: line,
            last_line: line,
        });
    }
    readings
}

/// Read the direction readings of one set measurement from GSI-8 or GSI-16 text (both may
/// be mixed line by line).
pub fn read_set_measurement(text: &str, options: &GsiImportOptions) -> Result<GsiImport, GsiError> {
    let lines = read_pointings(text, options.single_face)?;
    if lines.pointings.is_empty() {
        return Err(GsiError::Empty);
    }
    let target_of = |id: &str| -> Target {
        options
            .target_names
            .iter()
            .find(|n| n.point_id == id)
            .map(|n| n.target.clone())
            .unwrap_or_else(|| Target::FarTarget {
                point: id.to_owned(),
            })
    };
    let pointings = lines.pointings.len();
    let readings = group_readings(
        lines
            .pointings
            .into_iter()
            .map(|p| (p.line, target_of(&p.name), p.face, p.pointing)),
    )
    .into_iter()
    .map(|r| r.reading)
    .collect();
    Ok(GsiImport {
        measurement: SetMeasurement {
            id: options.id.clone(),
            station: options.station.clone(),
            time_s: options.time_s,
            instrument_height_m: lines.instrument_height_m,
            single_face: options.single_face,
            single_face_targets: options.single_face_targets.clone(),
            reference: None,
            readings,
        },
        pointings,
        unknown_words: lines.unknown_words,
        other_lines: lines.other_lines,
    })
}

/// How to write GSI.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GsiWriteOptions {
    /// Word length.
    pub format: GsiFormat,
    /// Angle unit.
    pub angle_unit: GsiAngleUnit,
    /// Names of the non-net targets; default [`default_target_names`].
    pub target_names: Vec<TargetName>,
}

impl Default for GsiWriteOptions {
    fn default() -> Self {
        GsiWriteOptions {
            format: GsiFormat::Gsi16,
            angle_unit: GsiAngleUnit::Gon,
            target_names: default_target_names(),
        }
    }
}

/// Digits of an angle given in gon, in [0, 400); a value that rounds up to the full
/// circle is written as 0.
fn encode_angle(gon: f64, unit: GsiAngleUnit) -> u64 {
    let a = Angle::from_gon(gon);
    match unit {
        GsiAngleUnit::Gon => ((gon * 1e5).round() as u64) % 40_000_000,
        GsiAngleUnit::Degrees => ((a.deg() * 1e5).round() as u64) % 36_000_000,
        GsiAngleUnit::Dms => {
            let tenths_total = ((a.arcsec() * 10.0).round() as u64) % 12_960_000;
            let deg = tenths_total / 36_000;
            let rest = tenths_total % 36_000;
            deg * 100_000 + (rest / 600) * 1000 + rest % 600
        }
    }
}

/// Write a set measurement as GSI, one block (line) per pointing with words 11, 21, 22
/// and, when present, 31, 51, 87 (and 88, the instrument height, on the first line). Every
/// pointing needs a zenith angle, which is how GSI tells the faces apart.
pub fn write_set_measurement(
    m: &SetMeasurement,
    options: &GsiWriteOptions,
) -> Result<String, GsiError> {
    let mut out = String::new();
    write_blocks(m, options, None, &mut 1, &mut out)?;
    Ok(out)
}

/// The instrument's clock for [`write_session`]: campaign time `offset_s` is midnight of
/// `month`/`day` on the instrument (see `CampaignSetup::gsi_clock_offset_s`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GsiClock {
    /// Campaign time of the instrument's midnight starting `month`/`day`, s.
    pub offset_s: f64,
    /// Month of that midnight, 1–12.
    pub month: u8,
    /// Day of that midnight, 1–31.
    pub day: u8,
}

impl GsiClock {
    /// The time word (data `MMDDhhmm`) of campaign time `t_s`, truncated to the minute as
    /// the instrument records it.
    fn word_data(&self, t_s: f64) -> Option<u64> {
        let since = t_s - self.offset_s;
        if !since.is_finite() || since < 0.0 {
            return None;
        }
        let start =
            time::Date::from_calendar_date(2000, time::Month::try_from(self.month).ok()?, self.day)
                .ok()?;
        let days = (since / 86_400.0).floor();
        let date = start.checked_add(time::Duration::days(days as i64))?;
        let minute_of_day = ((since - days * 86_400.0) / 60.0).floor() as u64;
        Some(
            u64::from(u8::from(date.month())) * 1_000_000
                + u64::from(date.day()) * 10_000
                + (minute_of_day / 60) * 100
                + minute_of_day % 60,
        )
    }
}

/// A station's whole session as one GSI file, the way an instrument records it: the set
/// measurements one after another, block numbers running on, each pointing with a time word
/// (word 19) of its measurement's time when `clock` is given.
pub fn write_session(
    measurements: &[&SetMeasurement],
    options: &GsiWriteOptions,
    clock: Option<&GsiClock>,
) -> Result<String, GsiError> {
    let mut out = String::new();
    let mut block = 1;
    for m in measurements {
        let time_word = match (clock, m.time_s) {
            (Some(c), Some(t)) => Some(c.word_data(t).ok_or_else(|| {
                GsiError::Unwritable {
                    set: 1,
                    target: m
                        .readings
                        .first()
                        .map_or(Target::AnchorMirror, |r| r.target.clone()),
                    face: Face::One,
                    pointing: 1,
                    message: format!("time {t} s is before the clock's midnight or not a date"),
                }
            })?),
            _ => None,
        };
        write_blocks(m, options, time_word, &mut block, &mut out)?;
    }
    Ok(out)
}

fn write_blocks(
    m: &SetMeasurement,
    options: &GsiWriteOptions,
    time_word: Option<u64>,
    block: &mut u32,
    out: &mut String,
) -> Result<(), GsiError> {
    let len = options.format.data_len();
    let star = if options.format == GsiFormat::Gsi16 {
        "*"
    } else {
        ""
    };
    let unit = match options.angle_unit {
        GsiAngleUnit::Gon => '2',
        GsiAngleUnit::Degrees => '3',
        GsiAngleUnit::Dms => '4',
    };
    let limit = 10u64.pow(len as u32);
    let number = |v: f64, scale: f64| -> Option<(char, u64)> {
        let n = (v.abs() * scale).round();
        (n.is_finite() && n < limit as f64).then_some((if v < 0.0 { '-' } else { '+' }, n as u64))
    };
    // Word 88 rides on the first measurement line.
    let mut instrument_height = match m.instrument_height_m {
        Some(h) => Some(number(h, 1e4).ok_or_else(|| {
            GsiError::Unwritable {
                set: m.readings.first().map_or(1, |r| r.set),
                target: m
                    .readings
                    .first()
                    .map_or(Target::AnchorMirror, |r| r.target.clone()),
                face: m.readings.first().map_or(Face::One, |r| r.face),
                pointing: 1,
                message: "instrument height does not fit the word".into(),
            }
        })?),
        None => None,
    };
    for r in &m.readings {
        let name = options
            .target_names
            .iter()
            .find(|n| n.target == r.target)
            .map(|n| n.point_id.clone());
        let id = match (&r.target, name) {
            (_, Some(n)) => n,
            (Target::FarTarget { point }, None) => point.clone(),
            (t, None) => {
                return Err(GsiError::Unwritable {
                    set: r.set,
                    target: t.clone(),
                    face: r.face,
                    pointing: 1,
                    message: "no point number is given for this target".into(),
                });
            }
        };
        for (k, p) in r.pointings.iter().enumerate() {
            let fail = |message: String| GsiError::Unwritable {
                set: r.set,
                target: r.target.clone(),
                face: r.face,
                pointing: k + 1,
                message,
            };
            if id.is_empty() || id.len() > len || !id.is_ascii() || id.contains([' ', '\t']) {
                return Err(fail(format!(
                    "point number {id:?} does not fit a {len}-character word"
                )));
            }
            let Some(z) = p.zenith_gon else {
                return Err(fail(
                    "no zenith angle, so GSI cannot record the face".into(),
                ));
            };
            if !(p.hz_gon.is_finite() && (0.0..400.0).contains(&p.hz_gon)) {
                return Err(fail(format!(
                    "horizontal reading {} gon is outside [0, 400)",
                    p.hz_gon
                )));
            }
            if !(z.is_finite() && z > 0.0 && z < 400.0 && z != 200.0) {
                return Err(fail(format!("zenith angle {z} gon gives no face")));
            }
            let hz = encode_angle(p.hz_gon, options.angle_unit);
            let v = encode_angle(z, options.angle_unit);
            if hz >= limit || v >= limit {
                return Err(fail("angle does not fit the word".into()));
            }
            let mut line = format!(
                "{star}11{:04}+{id:0>len$} 21.10{unit}+{hz:0len$} 22.10{unit}+{v:0len$} ",
                *block % 10_000
            );
            if let Some(d) = p.slope_distance_m {
                let (sign, n) =
                    number(d, 1e5).ok_or_else(|| fail("slope distance does not fit".into()))?;
                line.push_str(&format!("31...8{sign}{n:0len$} "));
            }
            if let (Some(ppm), Some(mm)) = (p.ppm, p.prism_constant_mm) {
                let (ps, pn) = number(ppm, 1.0).ok_or_else(|| fail("ppm does not fit".into()))?;
                let (ms, mn) = number(mm, 1.0)
                    .filter(|(_, n)| *n < 1000)
                    .ok_or_else(|| fail("prism constant does not fit 3 digits".into()))?;
                let w = len - 4;
                if pn >= 10u64.pow(w as u32) {
                    return Err(fail("ppm does not fit".into()));
                }
                line.push_str(&format!("51....{ps}{pn:0w$}{ms}{mn:03} "));
            }
            if let Some((sign, n)) = instrument_height.take() {
                line.push_str(&format!("88...6{sign}{n:0len$} "));
            }
            if let Some(h) = p.reflector_height_m {
                let (sign, n) =
                    number(h, 1e5).ok_or_else(|| fail("reflector height does not fit".into()))?;
                line.push_str(&format!("87...8{sign}{n:0len$} "));
            }
            if let Some(t) = time_word {
                line.push_str(&format!("19....+{t:0len$} "));
            }
            out.push_str(line.trim_end());
            out.push('\n');
            *block += 1;
        }
    }
    Ok(())
}

/// The set measurements of a protocol as Leica GSI text, one file per measurement, named
/// by measurement id, with what the importer needs to read them back.
pub fn protocol_gsi(
    protocol: &Protocol,
    options: &GsiWriteOptions,
) -> Result<Vec<GsiSetFile>, GsiError> {
    protocol
        .set_measurements
        .iter()
        .map(|m| {
            Ok(GsiSetFile {
                text: write_set_measurement(m, options)?,
                import: GsiImportOptions {
                    id: m.id.clone(),
                    station: m.station.clone(),
                    time_s: m.time_s,
                    single_face: m.single_face,
                    single_face_targets: m.single_face_targets.clone(),
                    target_names: options.target_names.clone(),
                },
            })
        })
        .collect()
}

/// One set measurement as GSI text.
#[derive(Clone, Debug, PartialEq)]
pub struct GsiSetFile {
    /// The GSI text.
    pub text: String,
    /// The options that read it back into the same set measurement.
    pub import: GsiImportOptions,
}

impl GsiSetFile {
    /// Read the text back.
    pub fn read(&self) -> Result<SetMeasurement, GsiError> {
        read_set_measurement(&self.text, &self.import).map(|i| i.measurement)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_gsi8_with_faces_units_and_unknown_words() {
        let text = "\
110001+00003650 21.102+17920860 22.102+07567500 31..00+00003387 51....+0012-034 87...0+00001500
410002+00000013 42....+000TREES
*110003+0000000000003650 21.102+0000000037920860 22.102+0000000032432500
110004+0000PM01 21.104+12345120 22.104+09000000
";
        let mut o = GsiImportOptions::new("H1", "SK");
        o.target_names.push(TargetName {
            point_id: "PM01".into(),
            target: Target::PlateMirror,
        });
        let r = read_set_measurement(text, &o).unwrap();
        let m = &r.measurement;
        assert_eq!(r.pointings, 3);
        assert_eq!(m.readings.len(), 3);
        let first = &m.readings[0];
        assert_eq!(
            first.target,
            Target::FarTarget {
                point: "3650".into()
            }
        );
        assert_eq!(first.face, Face::One);
        let p = &first.pointings[0];
        assert!((p.hz_gon - 179.2086).abs() < 1e-12);
        assert!((p.zenith_gon.unwrap() - 75.675).abs() < 1e-12);
        assert_eq!(p.slope_distance_m, Some(3.387));
        assert_eq!(p.ppm, Some(12.0));
        assert_eq!(p.prism_constant_mm, Some(-34.0));
        assert_eq!(p.reflector_height_m, Some(1.5));
        assert_eq!(m.readings[1].face, Face::Two);
        // DMS: 123°45'12.0" and 90° zenith.
        let dms = &m.readings[2].pointings[0];
        assert!(
            (Angle::from_gon(dms.hz_gon).deg() - (123.0 + 45.0 / 60.0 + 12.0 / 3600.0)).abs()
                < 1e-9
        );
        assert!((dms.zenith_gon.unwrap() - 100.0).abs() < 1e-9);
        assert_eq!(m.readings[2].target, Target::PlateMirror);
        assert_eq!(r.other_lines, vec![2]);
        assert_eq!(r.unknown_words.len(), 2);
        assert_eq!(r.unknown_words[1].word_index, "42");
        assert_eq!(r.unknown_words[1].line, 2);
        assert_eq!(r.unknown_words[1].column, 17);
    }

    #[test]
    fn malformed_words_name_line_and_column() {
        let o = GsiImportOptions::new("H1", "SK");
        let e = read_set_measurement("110001+00003650 21.102+1792086X 22.102+07567500\n", &o)
            .unwrap_err();
        assert_eq!(
            e,
            GsiError::Malformed {
                line: 1,
                column: 31,
                message: "word 21: 'X' is not a digit".into()
            }
        );
        let e = read_set_measurement("\n110001+00003650 21.102+1792086 22.102+07567500\n", &o)
            .unwrap_err();
        assert!(
            matches!(
                e,
                GsiError::Malformed {
                    line: 2,
                    column: 17,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_set_measurement("110001+00003650 21.105+17920860 22.102+07567500\n", &o)
            .unwrap_err();
        assert!(e.to_string().contains("mil"), "{e}");
        let e = read_set_measurement("110001+00003650 21.102*17920860\n", &o).unwrap_err();
        assert!(
            matches!(
                e,
                GsiError::Malformed {
                    line: 1,
                    column: 23,
                    ..
                }
            ),
            "{e}"
        );
        let e = read_set_measurement("110001+00003650 21.102+17920860\n", &o).unwrap_err();
        assert!(e.to_string().contains("word 22"), "{e}");
        let e = read_set_measurement("110001+00003650 21.104+12375120 22.102+07567500\n", &o)
            .unwrap_err();
        assert!(e.to_string().contains("DDD.MMSSs"), "{e}");
        assert_eq!(
            read_set_measurement("410002+00000013\n", &o).unwrap_err(),
            GsiError::Empty
        );
    }

    #[test]
    fn sets_start_when_a_target_recurs_in_a_face() {
        let line =
            |id: &str, hz: u64, z: u64| format!("110001+{id:0>8} 21.102+{hz:08} 22.102+{z:08}\n");
        let mut text = String::new();
        for _ in 0..2 {
            text += &line("1", 1_000_000, 10_000_000);
            text += &line("1", 1_000_010, 10_000_000);
            text += &line("AM", 2_000_000, 10_000_000);
            text += &line("AM", 22_000_000, 30_000_000);
            text += &line("1", 21_000_000, 30_000_000);
        }
        let r = read_set_measurement(&text, &GsiImportOptions::new("H", "S")).unwrap();
        let sets: Vec<u32> = r.measurement.readings.iter().map(|r| r.set).collect();
        assert_eq!(sets, vec![1, 1, 1, 1, 2, 2, 2, 2]);
        assert_eq!(r.measurement.readings[0].pointings.len(), 2);
        assert_eq!(r.measurement.readings[1].target, Target::AnchorMirror);
    }

    #[test]
    fn write_and_read_back_in_every_unit() {
        let reading = |face, target, hz: f64, z: f64| Reading {
            set: 1,
            face,
            target,
            pointings: vec![Pointing {
                hz_gon: hz,
                zenith_gon: Some(z),
                slope_distance_m: Some(123.45678),
                ppm: Some(-12.0),
                prism_constant_mm: Some(17.0),
                reflector_height_m: Some(0.5),
            }],
        };
        let m = SetMeasurement {
            id: "H1".into(),
            station: "SK".into(),
            time_s: Some(5.0),
            instrument_height_m: Some(1.6123),
            single_face: false,
            single_face_targets: vec![],
            reference: None,
            readings: vec![
                reading(
                    Face::One,
                    Target::FarTarget {
                        point: "20008637".into(),
                    },
                    12.34567,
                    99.87654,
                ),
                reading(Face::One, Target::AnchorMirror, 399.99999, 100.00123),
                reading(Face::Two, Target::AnchorMirror, 199.99998, 299.99877),
            ],
        };
        for format in [GsiFormat::Gsi8, GsiFormat::Gsi16] {
            let text = write_set_measurement(
                &m,
                &GsiWriteOptions {
                    format,
                    ..GsiWriteOptions::default()
                },
            )
            .unwrap();
            let mut o = GsiImportOptions::new("H1", "SK");
            o.time_s = Some(5.0);
            let back = read_set_measurement(&text, &o).unwrap();
            assert_eq!(back.measurement, m, "{format:?}:\n{text}");
            assert!(back.unknown_words.is_empty());
        }
        for unit in [GsiAngleUnit::Degrees, GsiAngleUnit::Dms] {
            let text = write_set_measurement(
                &m,
                &GsiWriteOptions {
                    angle_unit: unit,
                    ..GsiWriteOptions::default()
                },
            )
            .unwrap();
            let back = read_set_measurement(&text, &GsiImportOptions::new("H1", "SK")).unwrap();
            // Degrees keep 1e-5°, DMS 0.1": 0.011 and 0.031 mgon.
            let tolerance = if unit == GsiAngleUnit::Dms {
                0.016e-3
            } else {
                0.006e-3
            };
            for (a, b) in back.measurement.readings.iter().zip(&m.readings) {
                let d = (Angle::from_gon(a.pointings[0].hz_gon)
                    - Angle::from_gon(b.pointings[0].hz_gon))
                .difference()
                .gon();
                assert!(d.abs() < tolerance, "{unit:?}: {d}");
                assert_eq!(a.face, b.face);
            }
        }
    }

    #[test]
    fn the_writer_needs_a_zenith_angle() {
        let m = SetMeasurement {
            id: "H1".into(),
            station: "SK".into(),
            time_s: None,
            instrument_height_m: None,
            single_face: false,
            single_face_targets: vec![],
            reference: None,
            readings: vec![Reading {
                set: 2,
                face: Face::Two,
                target: Target::PlateMirror,
                pointings: vec![Pointing::new(10.0, None)],
            }],
        };
        let e = write_set_measurement(&m, &GsiWriteOptions::default()).unwrap_err();
        assert!(
            e.to_string()
                .contains("set 2, plate mirror, face II, pointing 1"),
            "{e}"
        );
    }
}
