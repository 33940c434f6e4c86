//! The job chain in one place: which job follows which, with what inputs and idempotency
//! key.
//!
//! ```text
//!  upload IMU recording ──► decode ──(valid)──► navigate ──(protocol named)──► evaluate
//!                                                  ▲
//!  upload JSON protocol ──(a decoded recording)────┤   (whichever arrives last starts it;
//!  or set-up                                       │    one key per recording + protocol)
//!                                                  │
//!  upload GSI session ──(the newest protocol document is a set-up, a navigation is
//!                        stored, sessions of two stations)──────────────────► evaluate
//!  upload GSI part / attitude table ──► nothing (read by the next evaluation)
//!  user request (POST …/evaluations) ──────────────────────────────────────► evaluate
//!  net revision ──(every campaign following the lineage, with a protocol)──► evaluate
//!  navigation settings changed (PATCH …/campaigns/{id}) ──(a decoded recording)──► navigate
//!  start-up: a pending recording without a decode job ──► decode
//! ```
//!
//! The storage runs the transactions: a write that can start work reads what the campaign
//! holds ([`CampaignFacts`]) inside its transaction and asks a
//! [`Chain`] — [`Workflow`] here — for the jobs to insert with it. The rules over those
//! facts (the net version in force, the default inputs of an evaluation, what a
//! re-evaluation reuses) are plain functions in [`inputs`]; the idempotency keys are in
//! [`keys`]. The payloads of the job kinds are the queue's record types
//! (`storage::JobPayload`); a new job kind gets its payload there, its place in
//! [`Workflow::follow_ups`] here, and its handler in `service::jobs`.

pub mod inputs;
pub mod keys;
#[cfg(test)]
mod tests;

pub use crate::service::storage::{DecodeJob, EvaluateJob, JobPayload, NavigateJob};
pub use inputs::{EvaluationInputs, default_inputs, net_version_in_force, net_version_of};

use crate::imu::ImuFormat;
use crate::service::storage::{
    CampaignFacts, CampaignId, Chain, Committed, FileFormat, FileId, FileKind, FileRecord, Job,
    JobId, NetVersionId, NewJob, Outcome, Result, Storage, StorageError, Trigger,
};
use crate::survey::EvaluationParams;
use time::OffsetDateTime;
use uuid::Uuid;

/// The chain's settings: how many attempts the jobs it enqueues get.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Workflow {
    /// Attempts of jobs started by a request (an upload, a user's evaluation, a net
    /// revision). Jobs that follow a job inherit that job's attempts.
    pub max_attempts: u32,
}

/// Who asked: a token, by id (for its idempotency keys) and name (recorded on the jobs).
#[derive(Debug, Clone, Copy)]
pub struct Requester<'a> {
    pub token_id: Uuid,
    pub name: &'a str,
}

/// What a user asked to evaluate; `None` takes the campaign's default (see
/// [`default_inputs`]). The ids are checked by the caller to be the campaign's files of
/// the right kind.
#[derive(Debug, Clone, Default)]
pub struct EvaluationRequest {
    pub protocol_file_id: Option<Uuid>,
    pub attitude_file_id: Option<Uuid>,
    pub navigation_id: Option<Uuid>,
    pub set_measurement_file_ids: Option<Vec<Uuid>>,
    pub parameters: EvaluationParams,
}

/// Why a user's evaluation cannot be enqueued.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    /// The campaign has no JSON protocol and the request named none.
    #[error(
        "campaign {campaign_id} has no JSON protocol yet; upload one with POST \
         /api/v1/campaigns/{campaign_id}/files?kind=protocol"
    )]
    NoProtocol { campaign_id: Uuid },
    #[error(transparent)]
    Storage(#[from] StorageError),
}

/// How a job is set up: its attempts, who it is recorded as made by, and when.
struct Origin<'a> {
    max_attempts: u32,
    created_by: &'a str,
    created_at: OffsetDateTime,
}

impl Origin<'_> {
    fn job(
        &self,
        payload: JobPayload,
        idempotency_key: Option<String>,
        campaign_id: CampaignId,
        file_id: Option<FileId>,
    ) -> NewJob {
        NewJob {
            id: Uuid::now_v7(),
            payload,
            max_attempts: self.max_attempts,
            idempotency_key,
            request_sha256: None,
            campaign_id: Some(campaign_id.0),
            file_id: file_id.map(|f| f.0),
            created_by: self.created_by.to_owned(),
            created_at: self.created_at,
        }
    }

    fn decode(&self, file: &FileRecord, format: Option<ImuFormat>, key: Option<String>) -> NewJob {
        let body = DecodeJob {
            file_id: file.id,
            format,
        };
        self.job(
            body.into(),
            key,
            CampaignId(file.campaign_id),
            Some(FileId(file.id)),
        )
    }

    fn navigate(
        &self,
        campaign_id: CampaignId,
        imu_file_id: FileId,
        protocol: Option<FileId>,
    ) -> NewJob {
        self.navigate_keyed(
            campaign_id,
            imu_file_id,
            protocol,
            keys::navigate(imu_file_id, protocol),
        )
    }

    fn navigate_keyed(
        &self,
        campaign_id: CampaignId,
        imu_file_id: FileId,
        protocol: Option<FileId>,
        key: String,
    ) -> NewJob {
        let body = NavigateJob {
            campaign_id: campaign_id.0,
            imu_file_id: imu_file_id.0,
            protocol_file_id: protocol.map(|p| p.0),
        };
        self.job(body.into(), Some(key), campaign_id, Some(imu_file_id))
    }
}

impl Workflow {
    pub fn new(max_attempts: u32) -> Self {
        Self { max_attempts }
    }

    fn origin<'a>(&self, created_by: &'a str) -> Origin<'a> {
        Origin {
            max_attempts: self.max_attempts,
            created_by,
            created_at: OffsetDateTime::now_utc(),
        }
    }

    /// The chain of an upload: an IMU recording named with `imu_format` is decoded as
    /// that format (otherwise it is recognised from its first bytes).
    pub fn upload(&self, imu_format: Option<ImuFormat>) -> UploadChain {
        UploadChain {
            workflow: *self,
            imu_format,
        }
    }

    /// Decoding a stored recording again as `format` (it was misdetected, or named with the
    /// wrong format the first time). No idempotency key: the first decode's is taken.
    pub fn redecode(&self, file: &FileRecord, format: ImuFormat, requester: &str) -> NewJob {
        self.origin(requester).decode(file, Some(format), None)
    }

    /// A user's evaluation of the campaign the facts describe: on the net version in
    /// force, with what the request names and the campaign's defaults for the rest (an
    /// attitude table asked for excludes the default navigation, and a navigation asked
    /// for the default attitude table). With an `Idempotency-Key`, `key` and the hash of
    /// the request (`request_sha256`) make it safe to repeat.
    pub fn requested_evaluation(
        &self,
        facts: &CampaignFacts,
        request: &EvaluationRequest,
        requester: Requester<'_>,
        key: Option<(&str, String)>,
    ) -> Result<NewJob, RequestError> {
        let campaign_id = facts.campaign_id;
        let defaults = default_inputs(facts)?;
        let protocol_file_id = match (request.protocol_file_id, &defaults) {
            (Some(id), _) => id,
            (None, Some(d)) => d.protocol_file_id,
            (None, None) => return Err(RequestError::NoProtocol { campaign_id }),
        };
        let attitude_file_id = request
            .attitude_file_id
            .or_else(|| defaults.as_ref().and_then(|d| d.attitude_file_id));
        let navigation_id = match (request.navigation_id, request.attitude_file_id) {
            (Some(id), None) => Some(id),
            (_, Some(_)) => None,
            (None, None) => defaults.as_ref().and_then(|d| d.navigation_id),
        };
        let set_measurement_file_ids = match &request.set_measurement_file_ids {
            Some(ids) => ids.clone(),
            None => defaults
                .map(|d| d.set_measurement_file_ids)
                .unwrap_or_default(),
        };
        let body = EvaluateJob {
            campaign_id,
            net_version_id: net_version_of(facts)?,
            protocol_file_id,
            attitude_file_id,
            navigation_id,
            set_measurement_file_ids,
            parameters: request.parameters.clone(),
            trigger: Trigger::User {
                token_name: requester.name.to_owned(),
            },
        };
        let (idempotency_key, request_sha256) = match key {
            Some((key, sha256)) => (
                Some(keys::user_request(requester.token_id, key)),
                Some(sha256),
            ),
            None => (None, None),
        };
        let mut job = self.origin(requester.name).job(
            body.into(),
            idempotency_key,
            CampaignId(campaign_id),
            None,
        );
        job.request_sha256 = request_sha256;
        Ok(job)
    }

    /// What follows a change the storage committed (see the chain at the top of this
    /// module).
    pub fn follow_ups(
        &self,
        committed: Committed<'_>,
        facts: &CampaignFacts,
        imu_format: Option<ImuFormat>,
    ) -> Result<Vec<NewJob>> {
        match committed {
            Committed::Upload(file) => {
                let origin = self.origin(&file.uploaded_by);
                Ok(match file.kind {
                    FileKind::Imu => {
                        vec![origin.decode(file, imu_format, Some(keys::decode(FileId(file.id))))]
                    }
                    // A JSON protocol navigates the newest decoded recording with its
                    // travel windows, which evaluates the campaign when it finishes; a
                    // set-up navigates it with the stops detected (the navigation is
                    // then found in the cache), which assembles the protocol and
                    // evaluates it.
                    FileKind::Protocol
                        if matches!(
                            file.detected_format,
                            Some(FileFormat::ProtocolJson | FileFormat::SetupJson)
                        ) =>
                    {
                        inputs::newest_decoded_recording(facts)
                            .map(|imu| {
                                origin.navigate(
                                    CampaignId(file.campaign_id),
                                    FileId(imu),
                                    Some(FileId(file.id)),
                                )
                            })
                            .into_iter()
                            .collect()
                    }
                    // A session file assembles the protocol anew, on the newest
                    // navigation, once both stations have one.
                    FileKind::Protocol
                        if facts
                            .files
                            .iter()
                            .any(|f| f.id == file.id && f.session_station.is_some()) =>
                    {
                        session_evaluation(&origin, file, facts)?
                            .into_iter()
                            .collect()
                    }
                    FileKind::Protocol | FileKind::Attitude => Vec::new(),
                })
            }
            Committed::StrandedRecording(file) => {
                // The format the upload named or the one detected then: decoding with it
                // reproduces what the upload asked for.
                let format = file.detected_format.and_then(FileFormat::imu);
                let origin = self.origin(&file.uploaded_by);
                Ok(vec![origin.decode(
                    file,
                    format,
                    Some(keys::decode(FileId(file.id))),
                )])
            }
            Committed::Job { job, outcome } => after_job(job, outcome, facts),
            // New navigation settings: the newest decoded recording is navigated again
            // with them (and the newest JSON protocol's windows, which evaluates the
            // campaign when it finishes); nothing before a recording is decoded.
            Committed::NavigationSettings {
                campaign,
                updated_by,
            } => {
                let origin = self.origin(updated_by);
                let protocol = inputs::newest_protocol_document(facts).map(|f| FileId(f.id));
                Ok(inputs::newest_decoded_recording(facts)
                    .map(|imu| {
                        origin.navigate_keyed(
                            CampaignId(campaign.id),
                            FileId(imu),
                            protocol,
                            keys::renavigate(FileId(imu), protocol, campaign.navigation_revision),
                        )
                    })
                    .into_iter()
                    .collect())
            }
            Committed::NetRevision {
                version,
                supersedes,
            } => {
                let Some((inputs, parameters)) = inputs::reevaluation_inputs(facts)? else {
                    return Ok(Vec::new()); // Nothing to evaluate before a protocol is uploaded.
                };
                let summary = &version.summary;
                let body = EvaluateJob {
                    campaign_id: facts.campaign_id,
                    net_version_id: summary.id,
                    protocol_file_id: inputs.protocol_file_id,
                    attitude_file_id: inputs.attitude_file_id,
                    navigation_id: inputs.navigation_id,
                    set_measurement_file_ids: inputs.set_measurement_file_ids,
                    parameters,
                    trigger: Trigger::NetRevision {
                        net_version_id: summary.id,
                        supersedes_net_version_id: supersedes,
                    },
                };
                let created_by = format!("net revision {:?}", summary.name);
                let origin = Origin {
                    max_attempts: self.max_attempts,
                    created_by: &created_by,
                    created_at: summary.created_at,
                };
                let key =
                    keys::reevaluation(NetVersionId(summary.id), CampaignId(facts.campaign_id));
                Ok(vec![origin.job(
                    body.into(),
                    Some(key),
                    CampaignId(facts.campaign_id),
                    None,
                )])
            }
        }
    }
}

/// What follows a job that succeeded: a decoded recording is navigated (with the
/// campaign's newest JSON protocol as it is now, if any); a navigation that named a
/// protocol is evaluated, on the net version in force, with the campaign's GSI set
/// measurements as they are now and the newest evaluation's parameters. The follow-ups
/// inherit the job's attempts and its author (the uploader who started the chain).
fn after_job(job: &Job, outcome: Outcome, facts: &CampaignFacts) -> Result<Vec<NewJob>> {
    let origin = Origin {
        max_attempts: u32::try_from(job.max_attempts).unwrap_or(1),
        created_by: &job.created_by,
        created_at: OffsetDateTime::now_utc(),
    };
    match outcome {
        Outcome::Evaluation => Ok(Vec::new()),
        Outcome::FileAnalysis { file_id, state } => {
            let decoded = matches!(job.payload, JobPayload::Decode(_));
            if !decoded || state != crate::service::storage::AnalysisState::Valid {
                return Ok(Vec::new());
            }
            let protocol = inputs::newest_protocol_document(facts).map(|f| f.id);
            Ok(vec![origin.navigate(
                CampaignId(facts.campaign_id),
                FileId(file_id),
                protocol.map(FileId),
            )])
        }
        Outcome::Navigation { navigation_id } => {
            let JobPayload::Navigate(navigate) = &job.payload else {
                return Err(StorageError::corrupt(
                    "jobs.payload",
                    format!("job {} made a navigation but is a {} job", job.id, job.kind),
                ));
            };
            let Some(protocol_file_id) = navigate.protocol_file_id else {
                return Ok(Vec::new()); // Stops detected: nothing to evaluate with.
            };
            let from_setup = facts.files.iter().any(|f| {
                f.id == protocol_file_id && f.detected_format == Some(FileFormat::SetupJson)
            });
            let set_measurement_file_ids = if from_setup {
                inputs::newest_session_files(facts)
            } else {
                inputs::newest_set_measurement_files(facts)?
            };
            let body = EvaluateJob {
                campaign_id: navigate.campaign_id,
                net_version_id: net_version_of(facts)?,
                protocol_file_id,
                attitude_file_id: None,
                navigation_id: Some(navigation_id),
                set_measurement_file_ids,
                parameters: inputs::carried_parameters(facts),
                // The chain was started by the upload of this token.
                trigger: Trigger::User {
                    token_name: job.created_by.clone(),
                },
            };
            Ok(vec![origin.job(
                body.into(),
                Some(keys::evaluate_after_navigation(JobId(job.id))),
                CampaignId(navigate.campaign_id),
                None,
            )])
        }
    }
}

/// The evaluation a GSI session upload starts: the campaign's default inputs, when its
/// protocol is assembled from a set-up, a navigation is stored, and session files of two
/// stations are there (the set-up has two: head and foot).
fn session_evaluation(
    origin: &Origin<'_>,
    file: &FileRecord,
    facts: &CampaignFacts,
) -> Result<Option<NewJob>> {
    let stations: std::collections::BTreeSet<&str> = facts
        .files
        .iter()
        .filter_map(|f| f.session_station.as_deref())
        .collect();
    if !inputs::assembles_protocol(facts) || stations.len() < 2 {
        return Ok(None);
    }
    let Some(inputs) = default_inputs(facts)? else {
        return Ok(None);
    };
    if inputs.navigation_id.is_none() {
        return Ok(None); // The recording's navigation evaluates when it is stored.
    }
    let body = EvaluateJob {
        campaign_id: facts.campaign_id,
        net_version_id: net_version_of(facts)?,
        protocol_file_id: inputs.protocol_file_id,
        attitude_file_id: None,
        navigation_id: inputs.navigation_id,
        set_measurement_file_ids: inputs.set_measurement_file_ids,
        parameters: inputs::carried_parameters(facts),
        trigger: Trigger::User {
            token_name: file.uploaded_by.clone(),
        },
    };
    Ok(Some(origin.job(
        body.into(),
        Some(keys::evaluate_after_session(FileId(file.id))),
        CampaignId(facts.campaign_id),
        None,
    )))
}

impl Chain for Workflow {
    fn follow_ups(
        &self,
        committed: Committed<'_>,
        campaign: &CampaignFacts,
    ) -> Result<Vec<NewJob>> {
        Workflow::follow_ups(self, committed, campaign, None)
    }
}

/// The chain of one upload (see [`Workflow::upload`]).
#[derive(Debug, Clone, Copy)]
pub struct UploadChain {
    workflow: Workflow,
    imu_format: Option<ImuFormat>,
}

impl Chain for UploadChain {
    fn follow_ups(
        &self,
        committed: Committed<'_>,
        campaign: &CampaignFacts,
    ) -> Result<Vec<NewJob>> {
        self.workflow
            .follow_ups(committed, campaign, self.imu_format)
    }
}

/// The net version the campaign is evaluated on now, read from the storage (the same
/// rule as [`net_version_in_force`] inside a transaction).
pub async fn current_net_version(
    storage: &dyn Storage,
    campaign: &crate::service::storage::Campaign,
) -> Result<Uuid> {
    let head = match campaign.net {
        crate::service::storage::NetSelection::Version(_) => None,
        crate::service::storage::NetSelection::Lineage(id) => {
            Some(storage.net_lineage(id).await?.head_version_id)
        }
    };
    net_version_in_force(&campaign.net, head)
}
