//! The rules over what a campaign holds: the net version in force, the default inputs of
//! an evaluation, what a re-evaluation reuses, the recording a protocol upload navigates.
//! Plain functions of [`CampaignFacts`], so every backend and every caller (the HTTP
//! request, the chain inside a transaction) applies the same rule.

use crate::service::storage::{
    AnalysisState, CampaignFacts, FileFact, FileKind, GSI_8, GSI_16, HeadingSource, NetSelection,
    PROTOCOL_JSON, StorageError,
};
use std::collections::BTreeMap;
use uuid::Uuid;

/// The files a campaign's evaluation reads.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluationInputs {
    /// The JSON protocol.
    pub protocol_file_id: Uuid,
    /// The heading input, at most one of these two: the newest of the campaign's attitude
    /// tables and navigated IMU recordings (a recording counts once a navigation of it is
    /// stored); neither means the protocol's own heading changes.
    pub attitude_file_id: Option<Uuid>,
    /// The newest stored navigation of the campaign's IMU recordings.
    pub navigation_id: Option<Uuid>,
    /// GSI files adding set measurements to the protocol, one per set measurement id.
    pub set_measurement_file_ids: Vec<Uuid>,
}

/// The net version a campaign is evaluated on now: its pinned version, or the newest of
/// the lineage it follows (`lineage_head`, the head of that lineage).
pub fn net_version_in_force(
    net: &NetSelection,
    lineage_head: Option<Uuid>,
) -> Result<Uuid, StorageError> {
    match (net, lineage_head) {
        (NetSelection::Version(id), _) => Ok(*id),
        (NetSelection::Lineage(_), Some(head)) => Ok(head),
        (NetSelection::Lineage(lineage), None) => Err(StorageError::corrupt(
            "net_versions",
            format!("net lineage {lineage} has no version"),
        )),
    }
}

/// [`net_version_in_force`] of the campaign the facts describe.
pub fn net_version_of(facts: &CampaignFacts) -> Result<Uuid, StorageError> {
    net_version_in_force(&facts.net, facts.lineage_head)
}

fn newest(facts: &CampaignFacts, pick: impl Fn(&FileFact) -> bool) -> Option<&FileFact> {
    // Files are oldest first, so the last that fits is the newest.
    facts.files.iter().rev().find(|f| pick(f))
}

fn is_json_protocol(f: &FileFact) -> bool {
    f.kind == FileKind::Protocol && f.detected_format.as_deref() == Some(PROTOCOL_JSON)
}

/// The campaign's newest JSON protocol.
pub fn newest_protocol(facts: &CampaignFacts) -> Option<Uuid> {
    newest(facts, is_json_protocol).map(|f| f.id)
}

/// The campaign's newest IMU recording that decoded, which a protocol upload navigates.
pub fn newest_decoded_recording(facts: &CampaignFacts) -> Option<Uuid> {
    newest(facts, |f| {
        f.kind == FileKind::Imu && f.analysis_state == AnalysisState::Valid
    })
    .map(|f| f.id)
}

/// For every set measurement id, the campaign's newest GSI file supplying it, in the
/// order of the set ids.
pub fn newest_set_measurement_files(facts: &CampaignFacts) -> Result<Vec<Uuid>, StorageError> {
    let mut by_set = BTreeMap::new();
    for f in facts.files.iter().filter(|f| {
        f.kind == FileKind::Protocol && matches!(f.detected_format.as_deref(), Some(GSI_8 | GSI_16))
    }) {
        let Some(set_id) = &f.set_measurement_id else {
            return Err(StorageError::corrupt(
                "files.analysis",
                format!("GSI file {} names no set measurement", f.id),
            ));
        };
        by_set.insert(set_id.clone(), f.id);
    }
    Ok(by_set.into_values().collect())
}

/// What an evaluation of the campaign reads by default: its newest JSON protocol; as
/// heading input the newest of its attitude tables and stored navigations (the one that
/// became available last wins); for every set measurement id its newest GSI file. `None`
/// without a JSON protocol.
pub fn default_inputs(facts: &CampaignFacts) -> Result<Option<EvaluationInputs>, StorageError> {
    let Some(protocol_file_id) = newest_protocol(facts) else {
        return Ok(None);
    };
    let attitude = newest(facts, |f| f.kind == FileKind::Attitude);
    let navigation = facts.navigations.last();
    let (attitude_file_id, navigation_id) = match (attitude, navigation) {
        (Some(a), Some(n)) if n.created_at > a.uploaded_at => (None, Some(n.id)),
        (Some(a), _) => (Some(a.id), None),
        (None, n) => (None, n.map(|n| n.id)),
    };
    Ok(Some(EvaluationInputs {
        protocol_file_id,
        attitude_file_id,
        navigation_id,
        set_measurement_file_ids: newest_set_measurement_files(facts)?,
    }))
}

/// The inputs and parameters a re-evaluation of the campaign on a new net version reuses:
/// those of its newest evaluation, so that only the net changes (a stored navigation is
/// reused as it is: the net does not enter it); or, if it was never evaluated, its
/// default inputs with `default_parameters`. `None` without a protocol.
pub fn reevaluation_inputs(
    facts: &CampaignFacts,
    default_parameters: &serde_json::Value,
) -> Result<Option<(EvaluationInputs, serde_json::Value)>, StorageError> {
    if let Some(newest) = &facts.newest_evaluation {
        let inputs = EvaluationInputs {
            protocol_file_id: newest.protocol_file_id,
            attitude_file_id: match newest.heading_source {
                HeadingSource::AttitudeFile => newest.heading_file_id,
                _ => None,
            },
            navigation_id: match newest.heading_source {
                HeadingSource::Navigation => newest.navigation_id,
                _ => None,
            },
            set_measurement_file_ids: newest.set_measurement_file_ids.clone(),
        };
        return Ok(Some((inputs, newest.parameters.clone())));
    }
    Ok(default_inputs(facts)?.map(|inputs| (inputs, default_parameters.clone())))
}

/// The parameters an evaluation the chain enqueues uses: the newest evaluation's, so a
/// surveyor's choice carries over, or `default_parameters` for a first one.
pub fn carried_parameters(
    facts: &CampaignFacts,
    default_parameters: &serde_json::Value,
) -> serde_json::Value {
    facts
        .newest_evaluation
        .as_ref()
        .map_or_else(|| default_parameters.clone(), |e| e.parameters.clone())
}
