//! The rules over what a campaign holds: the net version in force, the default inputs of
//! an evaluation, what a re-evaluation reuses, the recording a protocol upload navigates.
//! Plain functions of [`CampaignFacts`], so every backend and every caller (the HTTP
//! request, the chain inside a transaction) applies the same rule.

use crate::service::storage::{
    AnalysisState, CampaignFacts, FileFact, FileFormat, FileKind, HeadingSource, NetSelection,
    StorageError,
};
use crate::survey::EvaluationParams;
use std::collections::BTreeMap;
use uuid::Uuid;

/// The files a campaign's evaluation reads.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluationInputs {
    /// The protocol document: a JSON protocol, or a set-up from which the protocol is
    /// assembled with the GSI session files and the navigation.
    pub protocol_file_id: Uuid,
    /// The heading input, at most one of these two: the newest of the campaign's attitude
    /// tables and navigated IMU recordings (a recording counts once a navigation of it is
    /// stored); neither means the protocol's own heading changes.
    pub attitude_file_id: Option<Uuid>,
    /// The newest stored navigation of the campaign's IMU recordings.
    pub navigation_id: Option<Uuid>,
    /// GSI files: with a JSON protocol the parts adding set measurements to it, one per
    /// set measurement id; with a set-up the session files, one per station.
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
    f.kind == FileKind::Protocol && f.detected_format == Some(FileFormat::ProtocolJson)
}

fn is_setup(f: &FileFact) -> bool {
    f.kind == FileKind::Protocol && f.detected_format == Some(FileFormat::SetupJson)
}

/// The campaign's newest JSON protocol.
pub fn newest_protocol(facts: &CampaignFacts) -> Option<Uuid> {
    newest(facts, is_json_protocol).map(|f| f.id)
}

/// The campaign's newest set-up.
pub fn newest_setup(facts: &CampaignFacts) -> Option<Uuid> {
    newest(facts, is_setup).map(|f| f.id)
}

/// The campaign's newest protocol document, which its evaluations read by default: a JSON
/// protocol or a set-up, whichever was uploaded last.
pub fn newest_protocol_document(facts: &CampaignFacts) -> Option<&FileFact> {
    newest(facts, |f| is_json_protocol(f) || is_setup(f))
}

/// Whether the campaign's protocol is assembled from its set-up (the newest protocol
/// document is a set-up).
pub fn assembles_protocol(facts: &CampaignFacts) -> bool {
    newest_protocol_document(facts).is_some_and(is_setup)
}

/// For every station, the campaign's newest GSI session file of it, in the order of the
/// stations' point ids.
pub fn newest_session_files(facts: &CampaignFacts) -> Vec<Uuid> {
    let mut by_station = BTreeMap::new();
    for f in &facts.files {
        if let Some(station) = &f.session_station {
            by_station.insert(station.clone(), f.id);
        }
    }
    by_station.into_values().collect()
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
        f.kind == FileKind::Protocol
            && f.detected_format.is_some_and(FileFormat::is_gsi)
            && f.session_station.is_none()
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

/// What an evaluation of the campaign reads by default: its newest protocol document; as
/// heading input the newest of its attitude tables and stored navigations (the one that
/// became available last wins); with a JSON protocol for every set measurement id its
/// newest GSI part, with a set-up for every station its newest session file. `None`
/// without a protocol document.
pub fn default_inputs(facts: &CampaignFacts) -> Result<Option<EvaluationInputs>, StorageError> {
    let Some(protocol) = newest_protocol_document(facts) else {
        return Ok(None);
    };
    let protocol_file_id = protocol.id;
    let set_measurement_file_ids = if is_setup(protocol) {
        newest_session_files(facts)
    } else {
        newest_set_measurement_files(facts)?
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
        set_measurement_file_ids,
    }))
}

/// The inputs and parameters a re-evaluation of the campaign on a new net version reuses:
/// those of its newest evaluation, so that only the net changes (a stored navigation is
/// reused as it is: the net does not enter it); or, if it was never evaluated, its
/// default inputs with the default parameters (the seed's values). When a file or the
/// navigation the newest evaluation read is no longer in use (retired), the campaign's
/// default inputs are taken with its parameters. `None` without a protocol.
pub fn reevaluation_inputs(
    facts: &CampaignFacts,
) -> Result<Option<(EvaluationInputs, EvaluationParams)>, StorageError> {
    if let Some(newest) = &facts.newest_evaluation {
        let in_use = |id: Uuid| facts.files.iter().any(|f| f.id == id);
        let all_in_use = in_use(newest.protocol_file_id)
            && newest.heading_file_id.is_none_or(in_use)
            && newest
                .navigation_id
                .is_none_or(|n| facts.navigations.iter().any(|f| f.id == n))
            && newest.set_measurement_file_ids.iter().all(|&id| in_use(id));
        if !all_in_use {
            return Ok(default_inputs(facts)?.map(|inputs| (inputs, newest.parameters.clone())));
        }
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
    Ok(default_inputs(facts)?.map(|inputs| (inputs, EvaluationParams::default())))
}

/// The parameters an evaluation the chain enqueues uses: the newest evaluation's, so a
/// surveyor's choice carries over, or the default parameters for a first one.
pub fn carried_parameters(facts: &CampaignFacts) -> EvaluationParams {
    facts
        .newest_evaluation
        .as_ref()
        .map_or_else(EvaluationParams::default, |e| e.parameters.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::storage::{EvaluationFact, NavigationFact};
    use time::OffsetDateTime;

    fn at(s: i64) -> OffsetDateTime {
        OffsetDateTime::from_unix_timestamp(1_700_000_000 + s).unwrap()
    }

    fn file(kind: FileKind, format: Option<FileFormat>, s: i64) -> FileFact {
        FileFact {
            id: Uuid::now_v7(),
            kind,
            detected_format: format,
            analysis_state: AnalysisState::Valid,
            uploaded_at: at(s),
            set_measurement_id: None,
            session_station: None,
        }
    }

    fn gsi(set: &str, s: i64) -> FileFact {
        FileFact {
            set_measurement_id: Some(set.to_owned()),
            ..file(FileKind::Protocol, Some(FileFormat::Gsi16), s)
        }
    }

    fn facts(files: Vec<FileFact>, navigations: Vec<NavigationFact>) -> CampaignFacts {
        CampaignFacts {
            campaign_id: Uuid::now_v7(),
            net: NetSelection::Lineage(Uuid::now_v7()),
            lineage_head: Some(Uuid::now_v7()),
            files,
            navigations,
            newest_evaluation: None,
        }
    }

    #[test]
    fn the_net_version_in_force_is_the_pinned_one_or_the_lineage_head() {
        let (pinned, head) = (Uuid::now_v7(), Uuid::now_v7());
        assert_eq!(
            net_version_in_force(&NetSelection::Version(pinned), Some(head)).unwrap(),
            pinned
        );
        assert_eq!(
            net_version_in_force(&NetSelection::Lineage(Uuid::now_v7()), Some(head)).unwrap(),
            head
        );
        assert!(net_version_in_force(&NetSelection::Lineage(Uuid::now_v7()), None).is_err());
    }

    #[test]
    fn defaults_take_the_newest_protocol_heading_input_and_part_per_set() {
        let old_protocol = file(FileKind::Protocol, Some(FileFormat::ProtocolJson), 0);
        let protocol = file(FileKind::Protocol, Some(FileFormat::ProtocolJson), 10);
        let attitude = file(FileKind::Attitude, Some(FileFormat::AttitudeTable), 20);
        let (h1_old, h1, f1) = (gsi("H1", 1), gsi("H1", 30), gsi("F1", 2));
        let mut f = facts(
            vec![
                old_protocol,
                h1_old,
                f1.clone(),
                protocol.clone(),
                attitude.clone(),
                h1.clone(),
            ],
            vec![NavigationFact {
                id: Uuid::now_v7(),
                created_at: at(15),
            }],
        );
        let d = default_inputs(&f).unwrap().unwrap();
        assert_eq!(d.protocol_file_id, protocol.id);
        // The attitude table came after the navigation: it wins.
        assert_eq!(
            (d.attitude_file_id, d.navigation_id),
            (Some(attitude.id), None)
        );
        // Per set id the newest part, in the order of the set ids (F1, H1).
        assert_eq!(d.set_measurement_file_ids, vec![f1.id, h1.id]);

        let later = Uuid::now_v7();
        f.navigations.push(NavigationFact {
            id: later,
            created_at: at(25),
        });
        let d = default_inputs(&f).unwrap().unwrap();
        assert_eq!((d.attitude_file_id, d.navigation_id), (None, Some(later)));

        f.files
            .retain(|x| x.detected_format != Some(FileFormat::ProtocolJson));
        assert_eq!(
            default_inputs(&f).unwrap(),
            None,
            "no JSON protocol, no defaults"
        );
    }

    #[test]
    fn a_gsi_part_without_its_set_id_is_corrupt() {
        let mut part = gsi("H1", 0);
        part.set_measurement_id = None;
        let f = facts(
            vec![
                file(FileKind::Protocol, Some(FileFormat::ProtocolJson), 0),
                part,
            ],
            vec![],
        );
        assert!(matches!(
            default_inputs(&f),
            Err(StorageError::Corrupt { .. })
        ));
    }

    #[test]
    fn a_reevaluation_reuses_the_newest_evaluation_or_the_defaults() {
        let protocol = file(FileKind::Protocol, Some(FileFormat::ProtocolJson), 0);
        let attitude = file(FileKind::Attitude, None, 5);
        let mut f = facts(vec![protocol.clone(), attitude.clone()], vec![]);
        let (inputs, parameters) = reevaluation_inputs(&f).unwrap().unwrap();
        assert_eq!(inputs.attitude_file_id, Some(attitude.id));
        assert_eq!(parameters, EvaluationParams::default());
        let chosen = EvaluationParams {
            attitude_max_gap_s: 42.0,
            ..EvaluationParams::default()
        };

        let navigation = Uuid::now_v7();
        f.navigations.push(NavigationFact {
            id: navigation,
            created_at: at(1),
        });
        f.newest_evaluation = Some(EvaluationFact {
            protocol_file_id: protocol.id,
            heading_source: HeadingSource::Navigation,
            heading_file_id: None,
            navigation_id: Some(navigation),
            set_measurement_file_ids: vec![],
            parameters: chosen.clone(),
        });
        let (inputs, parameters) = reevaluation_inputs(&f).unwrap().unwrap();
        assert_eq!(
            (inputs.attitude_file_id, inputs.navigation_id),
            (None, Some(navigation))
        );
        assert_eq!(parameters, chosen);
        assert_eq!(carried_parameters(&f), chosen);

        // Its protocol retired (out of the facts) and another uploaded: the campaign's
        // defaults, with the parameters the surveyor chose.
        let newer = file(FileKind::Protocol, Some(FileFormat::ProtocolJson), 10);
        f.files.retain(|x| x.id != protocol.id);
        f.files.push(newer.clone());
        let (inputs, parameters) = reevaluation_inputs(&f).unwrap().unwrap();
        assert_eq!(inputs.protocol_file_id, newer.id);
        assert_eq!(inputs.attitude_file_id, Some(attitude.id));
        assert_eq!(parameters, chosen);
    }

    #[test]
    fn a_protocol_upload_navigates_the_newest_decoded_recording() {
        let decoded = file(
            FileKind::Imu,
            Some(FileFormat::Imu(crate::imu::ImuFormat::Imr)),
            0,
        );
        let pending = FileFact {
            analysis_state: AnalysisState::Pending,
            ..file(
                FileKind::Imu,
                Some(FileFormat::Imu(crate::imu::ImuFormat::Imr)),
                10,
            )
        };
        let f = facts(vec![decoded.clone(), pending], vec![]);
        assert_eq!(newest_decoded_recording(&f), Some(decoded.id));
    }
}
