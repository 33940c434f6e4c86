//! GSI parts: one Leica GSI-8/GSI-16 file holds the readings of one set measurement, which
//! the JSON protocol's runs reference by id; the upload names it (`set_id`, `station`, …).

use super::{DocumentError, Inspection, Location, text};
use crate::service::storage::{
    AnalysisState, FileAnalysis, FileFormat, SetMeasurementAnalysis, Stored,
};
use crate::survey::Net;
use crate::survey::gsi::{GsiError, GsiImportOptions, default_target_names, read_set_measurement};
use crate::survey::net::NetIndex;
use crate::survey::protocol::{SetMeasurement, Target};
use uuid::Uuid;

/// What a GSI upload needs besides its text: a GSI file holds the readings of one set
/// measurement, which the JSON protocol's runs reference by id.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GsiParams {
    /// Id of the set measurement (e.g. `H1`), as the protocol's runs reference it.
    pub set_id: Option<String>,
    /// Point id of the station.
    pub station: Option<String>,
    /// Time of the measurement, seconds on the campaign's time scale.
    pub time_s: Option<f64>,
    /// The whole measurement is single-face.
    pub single_face: bool,
    /// Comma-separated GSI point names of targets measured in one face only (`GAP1U`, …).
    pub single_face_targets: Option<String>,
}

impl GsiParams {
    pub fn is_empty(&self) -> bool {
        *self == GsiParams::default()
    }

    fn import_options(&self) -> Result<GsiImportOptions, DocumentError> {
        let missing = |name: &str| {
            DocumentError::parameters(
                format!(
                    "a GSI protocol file holds one set measurement: name it with the query \
                     parameters set_id and station ({name} is missing)"
                ),
                vec![Location::at_pointer("missing", name)],
            )
        };
        let set_id = self.set_id.clone().filter(|s| !s.trim().is_empty());
        let station = self.station.clone().filter(|s| !s.trim().is_empty());
        let mut options = GsiImportOptions::new(
            set_id.ok_or_else(|| missing("set_id"))?,
            station.ok_or_else(|| missing("station"))?,
        );
        options.time_s = self.time_s;
        options.single_face = self.single_face;
        let names = default_target_names();
        for name in self.single_face_targets.iter().flat_map(|s| s.split(',')) {
            let name = name.trim();
            if name.is_empty() {
                continue;
            }
            let target = names
                .iter()
                .find(|t| t.point_id == name)
                .map(|t| t.target.clone())
                .unwrap_or_else(|| Target::FarTarget {
                    point: name.to_owned(),
                });
            options.single_face_targets.push(target);
        }
        Ok(options)
    }
}

fn gsi_error(error: GsiError) -> DocumentError {
    let (line, column) = match &error {
        GsiError::Malformed { line, column, .. } => (Some(*line as u64), Some(*column as u64)),
        GsiError::Incomplete { line, .. } => (Some(*line as u64), None),
        _ => (None, None),
    };
    DocumentError::unparseable("GSI protocol", error.to_string(), line, column)
}

/// `gsi-16` if the measurement lines are GSI-16 blocks (starting with `*`), else `gsi-8`.
pub(super) fn gsi_format(text: &str) -> FileFormat {
    let first = text.lines().map(str::trim).find(|l| !l.is_empty());
    if first.is_some_and(|l| l.starts_with('*')) {
        FileFormat::Gsi16
    } else {
        FileFormat::Gsi8
    }
}

/// A GSI part read as the upload names it: the set measurement, and what the upload
/// records (format and analysis, with the import options that read it back).
#[derive(Debug, Clone)]
pub struct GsiPart {
    pub measurement: SetMeasurement,
    pub inspection: Inspection,
}

/// Reads an uploaded GSI file into the set measurement `params` name, at a station of
/// `net` (version `version_id`, whose index is `index`).
pub fn read_gsi_part(
    bytes: &[u8],
    params: &GsiParams,
    net: &Net,
    index: &NetIndex<'_>,
    version_id: Uuid,
) -> Result<GsiPart, DocumentError> {
    let text = text::utf8("GSI protocol", bytes)?;
    let options = params.import_options()?;
    let import = read_set_measurement(text, &options).map_err(gsi_error)?;
    if index.point(&options.station, "station").is_err() {
        return Err(DocumentError::invalid(
            format!(
                "the station {:?} is not in net version {:?}",
                options.station, net.name
            ),
            vec![Location::at_pointer("unknown point", "station")],
        ));
    }
    let sets = import
        .measurement
        .readings
        .iter()
        .map(|r| r.set)
        .max()
        .unwrap_or(0);
    let inspection = Inspection {
        detected_format: Some(gsi_format(text)),
        analysis_state: AnalysisState::Valid,
        analysis: Some(FileAnalysis::SetMeasurement(SetMeasurementAnalysis {
            set_measurement_id: options.id.clone(),
            station: options.station.clone(),
            sets,
            pointings: import.pointings,
            unknown_words: import.unknown_words,
            other_lines: import.other_lines,
            import_options: options,
            checked_against_net_version_id: version_id,
        })),
    };
    Ok(GsiPart {
        measurement: import.measurement,
        inspection,
    })
}

/// Reads the set measurement of a stored GSI file with the import options recorded in its
/// analysis at upload.
pub fn stored_set_measurement(
    bytes: &[u8],
    analysis: Option<&Stored<FileAnalysis>>,
) -> Result<SetMeasurement, String> {
    let options = match analysis.map(Stored::require) {
        Some(Ok(FileAnalysis::SetMeasurement(a))) => &a.import_options,
        Some(Err(reason)) => {
            return Err(format!("the file's GSI analysis is unreadable: {reason}"));
        }
        _ => return Err("the file has no GSI analysis".to_owned()),
    };
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))?;
    read_set_measurement(text, options)
        .map(|import| import.measurement)
        .map_err(|e| e.to_string())
}
