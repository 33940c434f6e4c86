//! What the service recognised in an uploaded file: its format ([`FileFormat`]) and what
//! its inspection or decoding found ([`FileAnalysis`]), as a file record carries them.
//!
//! Both are stored as text (`files.detected_format`, JSON in `files.analysis`) and typed
//! once, when a backend maps the row; the API shows the format by its name and the
//! analysis as the object of its variant.

use super::records::{AnalysisState, FileKind};
use crate::imu::{DecodeError, ImuFormat, ImuSummary};
use crate::survey::gsi::{GsiImportOptions, UnknownWord};
use crate::survey::protocol::Target;
use crate::survey::setup::ShaftStation;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use std::collections::BTreeMap;
use std::fmt;
use uuid::Uuid;

/// The format of an uploaded file, recognised from its content or named by the upload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FileFormat {
    /// An IMU recording's binary or text format.
    Imu(ImuFormat),
    /// The project's JSON protocol (`survey::Protocol`).
    ProtocolJson,
    /// A campaign set-up in JSON (`survey::setup::CampaignSetup`): with the GSI session
    /// files and a navigated recording, the campaign's protocol is assembled from it.
    SetupJson,
    /// Leica GSI with 8-character words: one set measurement, or a station's session.
    Gsi8,
    /// Leica GSI with 16-character words: one set measurement, or a station's session.
    Gsi16,
    /// A KINGSPAD-style attitude table (time, roll, pitch, heading per line).
    AttitudeTable,
}

impl FileFormat {
    /// The name the API and the database use (`imr`, `protocol-json`, `gsi-16`, …).
    pub fn name(self) -> &'static str {
        match self {
            FileFormat::Imu(format) => format.name(),
            FileFormat::ProtocolJson => "protocol-json",
            FileFormat::SetupJson => "setup-json",
            FileFormat::Gsi8 => "gsi-8",
            FileFormat::Gsi16 => "gsi-16",
            FileFormat::AttitudeTable => "attitude-table",
        }
    }

    /// The format of this name; `None` for a name no version of the service wrote.
    pub fn from_name(name: &str) -> Option<FileFormat> {
        match name {
            "protocol-json" => Some(FileFormat::ProtocolJson),
            "setup-json" => Some(FileFormat::SetupJson),
            "gsi-8" => Some(FileFormat::Gsi8),
            "gsi-16" => Some(FileFormat::Gsi16),
            "attitude-table" => Some(FileFormat::AttitudeTable),
            // The IMU formats' own names only, not the aliases an upload may use.
            _ => ImuFormat::ALL
                .into_iter()
                .find(|f| f.name() == name)
                .map(FileFormat::Imu),
        }
    }

    /// A GSI file (one set measurement, or a station's session).
    pub fn is_gsi(self) -> bool {
        matches!(self, FileFormat::Gsi8 | FileFormat::Gsi16)
    }

    /// The IMU format, for a recording.
    pub fn imu(self) -> Option<ImuFormat> {
        match self {
            FileFormat::Imu(format) => Some(format),
            _ => None,
        }
    }
}

impl fmt::Display for FileFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl From<ImuFormat> for FileFormat {
    fn from(format: ImuFormat) -> Self {
        FileFormat::Imu(format)
    }
}

impl Serialize for FileFormat {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for FileFormat {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        FileFormat::from_name(&name)
            .ok_or_else(|| serde::de::Error::custom(format!("unknown file format {name:?}")))
    }
}

/// What the inspection of an uploaded file found, by kind and outcome. In JSON it is the
/// object of its variant (the file's `kind`, `detected_format` and `analysis_state` say
/// which).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum FileAnalysis {
    /// A decoded IMU recording (boxed: its summary is ten times the size of the others).
    Recording(Box<RecordingAnalysis>),
    /// An IMU recording its decoder refused.
    DecodeFailed(DecodeFailure),
    /// An IMU recording whose decode job failed or was cancelled without a decoder's
    /// verdict (settled at start-up).
    DecodeAbandoned(AbandonedDecode),
    /// A JSON protocol.
    Protocol(ProtocolAnalysis),
    /// A GSI file holding one set measurement.
    SetMeasurement(SetMeasurementAnalysis),
    /// A campaign set-up.
    Setup(SetupAnalysis),
    /// A GSI file holding a station's whole session.
    GsiSession(SessionAnalysis),
    /// An attitude table.
    AttitudeTable(AttitudeTableAnalysis),
}

/// A decoded recording's summary, bounded in size: beyond a limit the lists of
/// stationary periods and skipped stretches keep their first entries, and
/// `lists_truncated` says how many each had.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordingAnalysis {
    #[serde(flatten)]
    pub summary: ImuSummary,
    /// Per truncated list, its length before truncation.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lists_truncated: Option<BTreeMap<String, usize>>,
}

/// The decoder's error, with byte offset, record index and what it expected.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DecodeFailure {
    pub message: String,
    pub error: DecodeError,
}

/// Why a recording was settled as invalid without a decoder's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AbandonedDecode {
    pub message: String,
    /// The decode job that failed or was cancelled.
    pub job_id: Uuid,
}

/// A JSON protocol as its upload checked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolAnalysis {
    pub campaign: String,
    pub date: Option<String>,
    pub head_station: String,
    pub foot_station: String,
    pub run_count: usize,
    pub set_measurement_count: usize,
    /// The net version whose points the protocol was checked against.
    pub checked_against_net_version_id: Uuid,
}

/// A GSI set measurement as its upload read it, with the options that read it back.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetMeasurementAnalysis {
    pub set_measurement_id: String,
    pub station: String,
    /// Number of direction sets (the highest set number read).
    pub sets: u32,
    pub pointings: usize,
    pub unknown_words: Vec<UnknownWord>,
    /// Lines holding no horizontal reading, 1-based.
    pub other_lines: Vec<usize>,
    pub import_options: GsiImportOptions,
    /// The net version whose station the file was checked against.
    pub checked_against_net_version_id: Uuid,
}

/// A campaign set-up as its upload checked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetupAnalysis {
    pub campaign: String,
    pub head_station: String,
    pub foot_station: String,
    /// The net version whose points the set-up was checked against.
    pub checked_against_net_version_id: Uuid,
}

/// A station's GSI session as its upload split it (with the set-up then in force); the
/// evaluation splits it again with the set-up it reads, and assigns the sets to stops.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionAnalysis {
    /// Point id of the station.
    pub station: String,
    /// Which end of the shaft.
    pub shaft_station: ShaftStation,
    /// The sets, in file order.
    pub sets: Vec<SessionSetSummary>,
    pub pointings: usize,
    /// Whether the pointings carry time words.
    pub timed: bool,
    pub single_face_targets: Vec<Target>,
    pub unknown_words: Vec<UnknownWord>,
    /// Lines holding no horizontal reading, 1-based.
    pub other_lines: Vec<usize>,
    /// The set-up file whose names the session was read with.
    pub setup_file_id: Uuid,
    /// The net version whose points the names were checked against.
    pub checked_against_net_version_id: Uuid,
}

/// One set of a session, for review.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SessionSetSummary {
    pub number: usize,
    pub first_line: usize,
    pub last_line: usize,
    /// Seconds since midnight of the file's first time word's day, when timed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub clock_s: Option<f64>,
    /// Targets × faces read.
    pub readings: usize,
}

/// An attitude table as its upload parsed it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AttitudeTableAnalysis {
    pub record_count: usize,
    /// Time of the first and last record, s.
    pub first_time_s: Option<f64>,
    pub last_time_s: Option<f64>,
}

impl FileAnalysis {
    /// Reads the stored analysis of a file of `kind` in `state` and `format`.
    pub fn from_json(
        kind: FileKind,
        state: AnalysisState,
        format: Option<FileFormat>,
        json: &serde_json::Value,
    ) -> Result<FileAnalysis, serde_json::Error> {
        use serde::de::Error;
        Ok(match (kind, state) {
            (FileKind::Imu, AnalysisState::Valid) => {
                FileAnalysis::Recording(Box::new(RecordingAnalysis::deserialize(json)?))
            }
            (FileKind::Imu, _) if json.get("error").is_some() => {
                FileAnalysis::DecodeFailed(DecodeFailure::deserialize(json)?)
            }
            (FileKind::Imu, _) => {
                FileAnalysis::DecodeAbandoned(AbandonedDecode::deserialize(json)?)
            }
            (FileKind::Protocol, _) => match format {
                Some(FileFormat::ProtocolJson) => {
                    FileAnalysis::Protocol(ProtocolAnalysis::deserialize(json)?)
                }
                Some(FileFormat::SetupJson) => {
                    FileAnalysis::Setup(SetupAnalysis::deserialize(json)?)
                }
                // A session names no set measurement; a part always does.
                Some(f) if f.is_gsi() && json.get("set_measurement_id").is_none() => {
                    FileAnalysis::GsiSession(SessionAnalysis::deserialize(json)?)
                }
                Some(f) if f.is_gsi() => {
                    FileAnalysis::SetMeasurement(SetMeasurementAnalysis::deserialize(json)?)
                }
                other => {
                    return Err(serde_json::Error::custom(format!(
                        "a protocol file of format {other:?} has no analysis"
                    )));
                }
            },
            (FileKind::Attitude, _) => {
                FileAnalysis::AttitudeTable(AttitudeTableAnalysis::deserialize(json)?)
            }
        })
    }

    /// A decoded recording's summary.
    pub fn recording(&self) -> Option<&RecordingAnalysis> {
        match self {
            FileAnalysis::Recording(analysis) => Some(analysis),
            _ => None,
        }
    }

    /// The set measurement a GSI file supplies.
    pub fn set_measurement(&self) -> Option<&SetMeasurementAnalysis> {
        match self {
            FileAnalysis::SetMeasurement(analysis) => Some(analysis),
            _ => None,
        }
    }

    /// The labels an upload gives a GSI file, as comparable text: a part's import options
    /// (set measurement id, station, time, single-face declarations), a session's station.
    /// The same bytes uploaded again with other labels relabel the file (see
    /// `Storage::store_upload`); `None` for every other file.
    pub fn gsi_labels(&self) -> Option<String> {
        match self {
            FileAnalysis::SetMeasurement(a) => Some(format!(
                "part {}",
                serde_json::to_string(&a.import_options).unwrap_or_default()
            )),
            FileAnalysis::GsiSession(a) => Some(format!("session {:?}", a.station)),
            _ => None,
        }
    }

    /// The session a GSI session file holds.
    pub fn session(&self) -> Option<&SessionAnalysis> {
        match self {
            FileAnalysis::GsiSession(analysis) => Some(analysis),
            _ => None,
        }
    }
}

/// Analyses for the tests of the storage, the chain and the handlers.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::{FileAnalysis, RecordingAnalysis};
    use crate::imu::imr::{ImrHeader, ImrWriter};
    use crate::imu::{DecodeOptions, ImuDecoder, ImuSample, ImuSummary, SummaryOptions, summarize};

    /// The summary of a real IMR recording of `samples` samples at 100 Hz, at rest.
    pub(crate) fn still_summary(samples: u32) -> ImuSummary {
        let mut bytes = Vec::new();
        let mut writer = ImrWriter::new(&mut bytes, &ImrHeader::new(100.0)).unwrap();
        for i in 0..samples {
            writer
                .write_sample(&ImuSample {
                    time_s: f64::from(i) / 100.0,
                    delta_theta_rad: nalgebra::Vector3::zeros(),
                    delta_velocity_mps: nalgebra::Vector3::new(0.0, 0.0, -0.0981),
                    temperature_c: None,
                })
                .unwrap();
        }
        writer.finish().unwrap();
        let mut decoder = ImuDecoder::open(&bytes[..], &DecodeOptions::default()).unwrap();
        summarize(&mut decoder, SummaryOptions::default(), &mut |_| {}).unwrap()
    }

    /// The analysis of a short recording at rest, its first and last sample times set to
    /// `first_s` and `last_s`.
    pub(crate) fn recording(first_s: f64, last_s: f64) -> FileAnalysis {
        let mut summary = still_summary(200);
        summary.first_time_s = Some(first_s);
        summary.last_time_s = Some(last_s);
        FileAnalysis::Recording(Box::new(RecordingAnalysis {
            summary,
            lists_truncated: None,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn format_names_read_back_and_unknown_names_do_not() {
        let all = ImuFormat::ALL.into_iter().map(FileFormat::Imu).chain([
            FileFormat::ProtocolJson,
            FileFormat::Gsi8,
            FileFormat::Gsi16,
            FileFormat::AttitudeTable,
        ]);
        for format in all {
            assert_eq!(FileFormat::from_name(format.name()), Some(format));
            let json = serde_json::to_string(&format).unwrap();
            assert_eq!(json, format!("\"{}\"", format.name()));
            assert_eq!(serde_json::from_str::<FileFormat>(&json).unwrap(), format);
        }
        assert_eq!(
            FileFormat::from_name("kfgins"),
            None,
            "an upload alias only"
        );
        assert_eq!(FileFormat::from_name("gsi"), None);
    }

    #[test]
    fn an_analysis_reads_back_as_the_variant_of_its_file() {
        let recording = fixtures::recording(1.0, 2.0);
        let json = serde_json::to_value(&recording).unwrap();
        assert!(
            json.get("sample_count").is_some(),
            "the summary's own fields"
        );
        let back = FileAnalysis::from_json(
            FileKind::Imu,
            AnalysisState::Valid,
            Some(FileFormat::Imu(ImuFormat::Imr)),
            &json,
        )
        .unwrap();
        // What is stored reads back to the same JSON (the in-memory IMR header is not
        // stored, so the values themselves differ).
        assert!(matches!(back, FileAnalysis::Recording(_)));
        assert_eq!(serde_json::to_value(&back).unwrap(), json);

        let abandoned = FileAnalysis::DecodeAbandoned(AbandonedDecode {
            message: "the decode job was cancelled".into(),
            job_id: Uuid::nil(),
        });
        let json = serde_json::to_value(&abandoned).unwrap();
        let back =
            FileAnalysis::from_json(FileKind::Imu, AnalysisState::Invalid, None, &json).unwrap();
        assert_eq!(back, abandoned);

        let table = FileAnalysis::AttitudeTable(AttitudeTableAnalysis {
            record_count: 2,
            first_time_s: Some(0.0),
            last_time_s: Some(1.0),
        });
        let json = serde_json::to_value(&table).unwrap();
        // A protocol file's analysis is not read as an attitude table's.
        assert!(
            FileAnalysis::from_json(
                FileKind::Protocol,
                AnalysisState::Valid,
                Some(FileFormat::ProtocolJson),
                &json
            )
            .is_err()
        );
    }
}
