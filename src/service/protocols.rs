//! The survey library's documents as the service keeps them: net versions as
//! [`survey::Net`](crate::survey::Net), uploaded protocols and attitude tables parsed and
//! checked, with errors that name line, column and field.

use super::blobs::Received;
use super::content::{Inspection, unparseable};
use super::http::{ApiError, AppState, ProblemLocation, parse_json};
use super::storage::{
    AnalysisState, Campaign, GSI_8, GSI_16, NetVersionRecord, PROTOCOL_JSON, StorageError,
};
use super::workflow;
use crate::survey::gsi::{GsiError, GsiImportOptions, default_target_names, read_set_measurement};
use crate::survey::headings::AttitudeParseError;
use crate::survey::net::NetIndex;
use crate::survey::protocol::{SetMeasurement, Target};
use crate::survey::{AttitudeRecord, Net, NetPoint, Protocol, parse_attitude_table};
use serde_json::json;
use sha2::{Digest, Sha256};
use uuid::Uuid;

/// `detected_format` of an attitude table.
pub const ATTITUDE_TABLE: &str = "attitude-table";

/// The survey library's view of a stored net version: its id is the version's UUID, and
/// `supersedes` the UUID of the version it revises.
pub fn net_of(record: &NetVersionRecord) -> Result<Net, StorageError> {
    let points: Vec<NetPoint> = serde_json::from_value(record.points.clone())
        .map_err(|e| StorageError::corrupt("net_versions.points", e))?;
    Ok(Net {
        id: record.summary.id.to_string(),
        name: record.summary.name.clone(),
        description: record.summary.description.clone(),
        supersedes: record.summary.supersedes_id.map(|id| id.to_string()),
        points,
    })
}

/// sha-256 of canonical bytes, hex.
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex::encode(Sha256::digest(bytes))
}

fn utf8<'a>(what: &str, bytes: &'a [u8]) -> Result<&'a str, ApiError> {
    std::str::from_utf8(bytes).map_err(|e| {
        ApiError::unprocessable(
            format!("the {what} is not UTF-8 text"),
            vec![ProblemLocation {
                message: e.to_string(),
                byte_offset: Some(e.valid_up_to() as u64),
                ..ProblemLocation::default()
            }],
        )
    })
}

/// The UTF-8 byte order mark some editors write at the start of a text file.
const UTF8_BOM: &[u8] = b"\xEF\xBB\xBF";

/// Text without a leading byte order mark (it says "UTF-8", nothing else).
fn without_bom(bytes: &[u8]) -> &[u8] {
    bytes.strip_prefix(UTF8_BOM).unwrap_or(bytes)
}

/// Whether protocol text is JSON (else it is read as Leica GSI).
pub fn is_json_protocol(bytes: &[u8]) -> bool {
    without_bom(bytes)
        .iter()
        .find(|b| !b.is_ascii_whitespace())
        .is_some_and(|&b| b == b'{')
}

/// Parses an uploaded JSON protocol (a leading byte order mark is skipped; line and
/// column of errors count from after it).
pub fn parse_protocol(bytes: &[u8]) -> Result<Protocol, ApiError> {
    let bytes = without_bom(bytes);
    utf8("protocol", bytes)?;
    parse_json::<Protocol>(bytes)
}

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

    fn import_options(&self) -> Result<GsiImportOptions, ApiError> {
        let missing = |name: &str| ApiError::BadRequest {
            detail: format!(
                "a GSI protocol file holds one set measurement: name it with the query \
                 parameters set_id and station ({name} is missing)"
            ),
            errors: vec![ProblemLocation::at_pointer("missing", name)],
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

fn gsi_problem(error: GsiError) -> ApiError {
    let (line, column) = match &error {
        GsiError::Malformed { line, column, .. } => (Some(*line as u64), Some(*column as u64)),
        GsiError::Incomplete { line, .. } => (Some(*line as u64), None),
        _ => (None, None),
    };
    unparseable("GSI protocol", error.to_string(), line, column)
}

/// `gsi-16` if the measurement lines are GSI-16 blocks (starting with `*`), else `gsi-8`.
fn gsi_format(text: &str) -> &'static str {
    let first = text.lines().map(str::trim).find(|l| !l.is_empty());
    if first.is_some_and(|l| l.starts_with('*')) {
        GSI_16
    } else {
        GSI_8
    }
}

/// Reads the set measurement of a stored GSI file with the import options recorded in its
/// analysis at upload.
pub fn stored_set_measurement(
    bytes: &[u8],
    analysis: &serde_json::Value,
) -> Result<SetMeasurement, String> {
    let options: GsiImportOptions = serde_json::from_value(analysis["import_options"].clone())
        .map_err(|e| format!("the file's GSI import options are unreadable: {e}"))?;
    let text = std::str::from_utf8(bytes).map_err(|e| format!("not UTF-8 text: {e}"))?;
    read_set_measurement(text, &options)
        .map(|import| import.measurement)
        .map_err(|e| e.to_string())
}

/// Adds set measurements from GSI files to a protocol. A set measurement given both in the
/// JSON and in a GSI file is an error naming both.
pub fn complete_protocol(
    protocol: &mut Protocol,
    measurements: Vec<(uuid::Uuid, SetMeasurement)>,
) -> Result<(), String> {
    for (file_id, measurement) in measurements {
        if protocol
            .set_measurements
            .iter()
            .any(|m| m.id == measurement.id)
        {
            return Err(format!(
                "set measurement {:?} is in the JSON protocol and in GSI file {file_id}; \
                 remove it from one of them",
                measurement.id
            ));
        }
        protocol.set_measurements.push(measurement);
    }
    Ok(())
}

/// Checks that every point the protocol names is in the net.
pub fn check_points(protocol: &Protocol, net: &Net) -> Result<(), ApiError> {
    let index = NetIndex::new(net).map_err(|e| {
        ApiError::Internal(anyhow::anyhow!("stored net {} is invalid: {e}", net.id))
    })?;
    let mut errors = Vec::new();
    for (end_name, end) in [("head", &protocol.head), ("foot", &protocol.foot)] {
        let mut check = |id: &str, pointer: String| {
            if index.point(id, &pointer).is_err() {
                errors.push(ProblemLocation::at_pointer(
                    format!(
                        "point {id:?} is not in net version {:?} ({})",
                        net.name, net.id
                    ),
                    pointer,
                ));
            }
        };
        check(&end.station, format!("/{end_name}/station"));
        for (i, target) in end.far_targets.iter().enumerate() {
            check(&target.point, format!("/{end_name}/far_targets/{i}/point"));
        }
    }
    if errors.is_empty() {
        Ok(())
    } else {
        Err(ApiError::unprocessable(
            format!(
                "the protocol names {} point(s) that net version {:?} does not contain",
                errors.len(),
                net.name
            ),
            errors,
        ))
    }
}

/// sha-256 of the heading data a protocol carries itself: the descent and ascent of every
/// run (their windows and heading changes), in canonical JSON.
pub fn protocol_heading_sha256(protocol: &Protocol) -> String {
    let travels: Vec<_> = protocol
        .runs
        .iter()
        .map(|r| json!({"run": r.number, "descent": r.descent, "ascent": r.ascent}))
        .collect();
    sha256_hex(
        serde_json::to_string(&travels)
            .unwrap_or_default()
            .as_bytes(),
    )
}

/// Parses an attitude table, with the line and column of what is wrong.
pub fn parse_attitude(bytes: &[u8]) -> Result<Vec<AttitudeRecord>, ApiError> {
    let text = utf8("attitude table", bytes)?;
    parse_attitude_table(text).map_err(|e| {
        let (line, column) = match &e {
            AttitudeParseError::NotANumber { line, column, .. } => (*line, Some(*column)),
            AttitudeParseError::FieldCount { line, .. }
            | AttitudeParseError::Header { line, .. } => (*line, None),
        };
        unparseable(
            "attitude table",
            e.to_string(),
            Some(line as u64),
            column.map(|c| c as u64),
        )
    })
}

async fn read_received(received: &Received) -> Result<Vec<u8>, ApiError> {
    tokio::fs::read(received.path())
        .await
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("reading an upload back")))
}

/// Checks an uploaded protocol: a JSON protocol parses and the points it names are in the
/// campaign's current net version; a GSI file parses into a set measurement at a station of
/// that net.
pub async fn inspect_protocol(
    state: &AppState,
    campaign: &Campaign,
    received: &Received,
    gsi: &GsiParams,
) -> Result<Inspection, ApiError> {
    let bytes = read_received(received).await?;
    let version_id = workflow::current_net_version(&*state.storage, campaign).await?;
    let net = net_of(&state.storage.net_version(version_id).await?)?;
    if !is_json_protocol(&bytes) {
        return inspect_gsi(&bytes, gsi, &net, version_id);
    }
    if !gsi.is_empty() {
        return Err(ApiError::bad_request(
            "set_id, station, time_s and single-face parameters apply to GSI files; a JSON \
             protocol carries them itself",
        ));
    }
    let protocol = parse_protocol(&bytes)?;
    check_points(&protocol, &net)?;
    Ok(Inspection {
        detected_format: Some(PROTOCOL_JSON.to_owned()),
        analysis_state: AnalysisState::Valid,
        analysis: Some(json!({
            "campaign": protocol.campaign,
            "date": protocol.date,
            "head_station": protocol.head.station,
            "foot_station": protocol.foot.station,
            "run_count": protocol.runs.len(),
            "set_measurement_count": protocol.set_measurements.len(),
            "checked_against_net_version_id": version_id,
        })),
    })
}

fn inspect_gsi(
    bytes: &[u8],
    gsi: &GsiParams,
    net: &Net,
    version_id: Uuid,
) -> Result<Inspection, ApiError> {
    let text = utf8("GSI protocol", bytes)?;
    let options = gsi.import_options()?;
    let import = read_set_measurement(text, &options).map_err(gsi_problem)?;
    let index = NetIndex::new(net).map_err(|e| {
        ApiError::Internal(anyhow::anyhow!("stored net {} is invalid: {e}", net.id))
    })?;
    if index.point(&options.station, "station").is_err() {
        return Err(ApiError::unprocessable(
            format!(
                "the station {:?} is not in net version {:?}",
                options.station, net.name
            ),
            vec![ProblemLocation::at_pointer("unknown point", "station")],
        ));
    }
    let sets = import
        .measurement
        .readings
        .iter()
        .map(|r| r.set)
        .max()
        .unwrap_or(0);
    Ok(Inspection {
        detected_format: Some(gsi_format(text).to_owned()),
        analysis_state: AnalysisState::Valid,
        analysis: Some(json!({
            "set_measurement_id": options.id,
            "station": options.station,
            "sets": sets,
            "pointings": import.pointings,
            "unknown_words": import.unknown_words,
            "other_lines": import.other_lines,
            "import_options": options,
            "checked_against_net_version_id": version_id,
        })),
    })
}

/// Checks an uploaded attitude table: it parses.
pub async fn inspect_attitude(received: &Received) -> Result<Inspection, ApiError> {
    let bytes = read_received(received).await?;
    let records = parse_attitude(&bytes)?;
    Ok(Inspection {
        detected_format: Some(ATTITUDE_TABLE.to_owned()),
        analysis_state: AnalysisState::Valid,
        analysis: Some(json!({
            "record_count": records.len(),
            "first_time_s": records.first().map(|r| r.time_s),
            "last_time_s": records.last().map(|r| r.time_s),
        })),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::seed_data;

    #[test]
    fn seed_protocols_parse_and_fit_their_net() {
        let net = seed_data::august_2004_net();
        for campaign in seed_data::CAMPAIGNS {
            assert!(is_json_protocol(campaign.json.as_bytes()));
            let protocol = parse_protocol(campaign.json.as_bytes()).unwrap();
            check_points(&protocol, &net).unwrap();
        }
    }

    #[test]
    fn unknown_points_are_named_with_their_pointer() {
        let net = seed_data::august_2004_net();
        let mut protocol = seed_data::campaign_2004();
        protocol.foot.far_targets[0].point = "NOWHERE".to_owned();
        let ApiError::Unprocessable { errors, .. } = check_points(&protocol, &net).unwrap_err()
        else {
            panic!("expected 422")
        };
        assert_eq!(errors.len(), 1);
        assert_eq!(
            errors[0].pointer.as_deref(),
            Some("/foot/far_targets/0/point")
        );
        assert!(errors[0].message.contains("NOWHERE"));
    }

    #[test]
    fn attitude_errors_have_line_and_column() {
        let text = "# KINGSPAD ATT\n100.0 0.1 0.2 45.0 1 1 1\n101.0 0.1 x 45.1 1 1 1\n";
        let ApiError::Unprocessable { errors, .. } = parse_attitude(text.as_bytes()).unwrap_err()
        else {
            panic!("expected 422")
        };
        assert_eq!(errors[0].line, Some(3));
        assert!(errors[0].column.is_some());
        let bad_utf8 = parse_attitude(b"100.0 \xff").unwrap_err();
        assert!(
            matches!(bad_utf8, ApiError::Unprocessable { errors, .. } if errors[0].byte_offset == Some(6))
        );
    }

    #[test]
    fn heading_hash_follows_the_travels_only() {
        let protocol = seed_data::campaign_2005();
        let mut renamed = protocol.clone();
        renamed.campaign = "another name".to_owned();
        assert_eq!(
            protocol_heading_sha256(&protocol),
            protocol_heading_sha256(&renamed)
        );
        let mut changed = protocol.clone();
        changed.runs[0].descent.heading_change_deg = Some(1.0);
        assert_ne!(
            protocol_heading_sha256(&protocol),
            protocol_heading_sha256(&changed)
        );
    }
}
