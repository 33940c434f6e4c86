//! Campaign set-ups and GSI session files: the set-up (JSON) recognised, parsed and
//! checked against a net version; a station's session file split with the set-up's names,
//! every name a role or a net point, every set complete (errors with the line).

use super::{DocumentError, Inspection, Location, parse_json, text};
use crate::service::storage::{
    AnalysisState, FileAnalysis, FileFormat, SessionAnalysis, SessionSetSummary, SetupAnalysis,
};
use crate::survey::Net;
use crate::survey::gsi::GsiError;
use crate::survey::gsi_session::{GsiSession, SessionError, read_session};
use crate::survey::setup::CampaignSetup;
use uuid::Uuid;

/// Whether a JSON document is a set-up rather than a protocol: an object without runs
/// whose head names the instrument's anchor mirror. A protocol always has runs.
pub fn is_setup(bytes: &[u8]) -> bool {
    let Ok(serde_json::Value::Object(doc)) =
        serde_json::from_slice::<serde_json::Value>(text::without_bom(bytes))
    else {
        return false;
    };
    !doc.contains_key("runs")
        && doc
            .get("head")
            .and_then(|h| h.as_object())
            .is_some_and(|h| h.contains_key("anchor_mirror") || h.contains_key("plate_mirror"))
}

/// Parses an uploaded set-up (errors with JSON pointer, line and column).
pub fn parse_setup(bytes: &[u8]) -> Result<CampaignSetup, DocumentError> {
    let bytes = text::without_bom(bytes);
    text::utf8("set-up", bytes)?;
    parse_json::<CampaignSetup>(bytes)
}

/// Checks a set-up against the net its campaign is evaluated on (version `version_id`).
pub fn check_setup(setup: &CampaignSetup, net: &Net) -> Result<(), DocumentError> {
    setup.check(net).map_err(|e| {
        DocumentError::invalid(
            format!("the set-up does not fit net version {:?}: {e}", net.name),
            vec![Location::at_pointer(e.message.clone(), e.field.clone())],
        )
    })
}

/// What a set-up's upload records.
pub fn setup_inspection(setup: &CampaignSetup, version_id: Uuid) -> Inspection {
    Inspection {
        detected_format: Some(FileFormat::SetupJson),
        analysis_state: AnalysisState::Valid,
        analysis: Some(FileAnalysis::Setup(SetupAnalysis {
            campaign: setup.campaign.clone(),
            head_station: setup.head.station.clone(),
            foot_station: setup.foot.station.clone(),
            checked_against_net_version_id: version_id,
        })),
    }
}

fn session_error(error: SessionError, file: &str) -> DocumentError {
    let column = match &error {
        SessionError::Gsi(GsiError::Malformed { column, .. }) => Some(*column as u64),
        _ => None,
    };
    DocumentError::invalid(
        format!("the GSI session {file}cannot be split: {error}"),
        vec![Location {
            message: error.to_string(),
            line: error.line().map(|l| l as u64),
            column,
            ..Location::default()
        }],
    )
}

/// Splits a station's session file (`station`, a station of `setup`) with the set-up's
/// names; `file` names it in messages (empty for the upload itself).
pub fn read_session_file(
    bytes: &[u8],
    setup: &CampaignSetup,
    station: &str,
    net: &Net,
    file: &str,
) -> Result<GsiSession, DocumentError> {
    let Some(which) = setup.end_of(station) else {
        return Err(DocumentError::parameters(
            format!(
                "station {station:?} is neither the set-up's head station {:?} nor its foot \
                 station {:?}",
                setup.head.station, setup.foot.station
            ),
            vec![Location::at_pointer(
                "not a station of the set-up",
                "station",
            )],
        ));
    };
    let text = text::utf8("GSI session", bytes)?;
    read_session(text, setup.station(which), net).map_err(|e| session_error(e, file))
}

/// What a session file's upload records.
pub fn session_inspection(
    text: &[u8],
    session: &GsiSession,
    setup: &CampaignSetup,
    setup_file_id: Uuid,
    version_id: Uuid,
) -> Inspection {
    Inspection {
        detected_format: Some(super::gsi::gsi_format(&String::from_utf8_lossy(text))),
        analysis_state: AnalysisState::Valid,
        analysis: Some(FileAnalysis::GsiSession(SessionAnalysis {
            station: session.station.clone(),
            shaft_station: setup
                .end_of(&session.station)
                .expect("the session was read at a station of the set-up"),
            sets: session
                .sets
                .iter()
                .map(|s| SessionSetSummary {
                    number: s.number,
                    first_line: s.first_line,
                    last_line: s.last_line,
                    clock_s: s.clock_s,
                    readings: s.readings.len(),
                })
                .collect(),
            pointings: session.pointings,
            timed: session.sets.iter().all(|s| s.clock_s.is_some()),
            single_face_targets: session.single_face_targets.clone(),
            unknown_words: session.unknown_words.clone(),
            other_lines: session.other_lines.clone(),
            setup_file_id,
            checked_against_net_version_id: version_id,
        })),
    }
}
