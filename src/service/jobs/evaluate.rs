//! The evaluate job: a campaign's protocol and heading input on a net version, through
//! [`survey::evaluate`](crate::survey::evaluate), into a new evaluation that records its
//! provenance and its changes against the evaluation it supersedes. The heading changes
//! come from the protocol itself, an uploaded attitude table, or a stored navigation of an
//! uploaded IMU recording ([`evaluate_navigated`]: travels matched to runs).

use super::compute::{on_own_thread, unreadable_path};
use super::handler::{JobFailure, JobHandler, JobProgress};
use super::{JobKind, JobPayload};
use crate::nav::NavigationSolution;
use crate::pipeline::assembly::{SessionInput, assemble_on_navigation};
use crate::pipeline::position_transfer::PositionTransferParams;
use crate::pipeline::{EvaluateNavigatedError, evaluate_navigated};
use crate::service::blobs::BlobStore;
use crate::service::documents::{
    net_of, parse_attitude, parse_protocol, parse_setup, protocol_heading_sha256,
    read_session_file, stored_set_measurement,
};
use crate::service::reports::{EvaluationChanges, compare};
use crate::service::storage::{
    EvaluationRecord, FileAnalysis, FileFormat, FileRecord, HeadingProvenance, HeadingSource, Job,
    JobOutput, NavigationProvenance, NavigationRef, NewEvaluation, Provenance, SetMeasurementFile,
    Storage, StorageError,
};
use crate::survey::set_parts::add_set_part;
use crate::survey::{self, HeadingInput};
use async_trait::async_trait;
use std::sync::Arc;
use time::OffsetDateTime;
use uuid::Uuid;

pub struct EvaluateHandler {
    storage: Arc<dyn Storage>,
    blobs: BlobStore,
}

impl EvaluateHandler {
    pub fn new(storage: Arc<dyn Storage>, blobs: BlobStore) -> Self {
        Self { storage, blobs }
    }

    async fn read_blob(&self, sha256: &str) -> Result<Vec<u8>, JobFailure> {
        let path = self
            .blobs
            .local_path(sha256)
            .await
            .map_err(|e| JobFailure::blob_fetch(sha256, &e))?;
        tokio::fs::read(&path)
            .await
            .map_err(|e| JobFailure::blob_read(sha256, &e))
    }

    /// A stored file's record and its bytes.
    async fn read_file(&self, file_id: Uuid) -> Result<(FileRecord, Vec<u8>), JobFailure> {
        let file = self
            .storage
            .file(file_id)
            .await
            .map_err(JobFailure::storage)?;
        let bytes = self.read_blob(&file.sha256).await?;
        Ok((file, bytes))
    }

    /// The supersession and changes of `evaluation` against the campaign's newest
    /// evaluation as it is now.
    async fn relate_to_newest(&self, evaluation: &mut NewEvaluation) -> Result<(), JobFailure> {
        let newest = self
            .storage
            .newest_evaluation(evaluation.campaign_id)
            .await
            .map_err(JobFailure::storage)?;
        evaluation.provenance.supersedes_evaluation_id = newest.as_ref().map(|n| n.id);
        evaluation.changes = match newest {
            Some(old) => changes_against(&old, evaluation),
            None => None,
        };
        Ok(())
    }
}

/// The changes of `new` against `old`; none when `old` was stored by an older version in
/// a shape this one does not read: then there is nothing to compare field by field.
fn changes_against(old: &EvaluationRecord, new: &NewEvaluation) -> Option<EvaluationChanges> {
    let old_result = old.result.read()?;
    Some(compare(
        old.id,
        &old.provenance,
        old_result,
        &new.provenance,
        &new.result,
    ))
}

#[async_trait]
impl JobHandler for EvaluateHandler {
    fn kind(&self) -> JobKind {
        JobKind::Evaluate
    }

    async fn run(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
        self.evaluate(job, progress)
            .await
            .map_err(|f| f.in_step("evaluate"))
    }

    async fn refresh(&self, _job: &Job, output: JobOutput) -> Result<JobOutput, JobFailure> {
        let JobOutput::Evaluation(mut evaluation) = output else {
            return Err(JobFailure::Transient(
                "an evaluate job produced something other than an evaluation".to_owned(),
            ));
        };
        self.relate_to_newest(&mut evaluation).await?;
        Ok(JobOutput::Evaluation(evaluation))
    }
}

/// Where an evaluation's heading changes come from.
enum Headings {
    /// The protocol's own.
    Protocol,
    /// An attitude table's headings at the travels' ends.
    Attitude(HeadingInput),
    /// A stored navigation's heading change per travel.
    Navigation(Box<NavigationSolution>),
}

impl EvaluateHandler {
    async fn evaluate(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
        let JobPayload::Evaluate(payload) = &job.payload else {
            return Err(JobFailure::Permanent(format!(
                "job {} is a {} job, not an evaluation",
                job.id, job.kind
            )));
        };
        let parameters = payload.parameters.clone();

        progress.report(0.1, "loading the net version and the protocol");
        let version = self
            .storage
            .net_version(payload.net_version_id)
            .await
            .map_err(JobFailure::storage)?;
        let net = net_of(&version);
        let (protocol_file, protocol_bytes) = self.read_file(payload.protocol_file_id).await?;
        // A set-up: the protocol is assembled below, on the navigation's stops.
        let setup =
            match protocol_file.detected_format {
                Some(FileFormat::SetupJson) => Some(parse_setup(&protocol_bytes).map_err(|e| {
                    JobFailure::Permanent(format!("set-up {}: {e}", protocol_file.id))
                })?),
                _ => None,
            };
        let mut protocol = match setup {
            Some(_) => None,
            None => Some(parse_protocol(&protocol_bytes).map_err(|e| {
                JobFailure::Permanent(format!("protocol {}: {e}", protocol_file.id))
            })?),
        };
        let mut set_measurement_files = Vec::new();
        let mut sessions = Vec::new();
        for &file_id in &payload.set_measurement_file_ids {
            let (file, bytes) = self.read_file(file_id).await?;
            let session_station = file
                .analysis
                .as_ref()
                .and_then(|a| a.read())
                .and_then(FileAnalysis::session)
                .map(|a| a.station.clone());
            let set_measurement_id = match (&setup, session_station, &mut protocol) {
                (Some(setup), Some(station), _) => {
                    let name = file.filename.as_deref().unwrap_or("without name");
                    let session = read_session_file(
                        &bytes,
                        setup,
                        &station,
                        &net,
                        &format!("file {file_id} ({name}) "),
                    )
                    .map_err(|e| JobFailure::Permanent(format!("GSI session {file_id}: {e}")))?;
                    sessions.push(SessionInput {
                        source: format!("{name} ({file_id})"),
                        sha256: file.sha256.clone(),
                        session,
                    });
                    format!("session:{station}")
                }
                (None, None, Some(protocol)) => {
                    let measurement = stored_set_measurement(&bytes, file.analysis.as_ref())
                        .map_err(|e| JobFailure::Permanent(format!("GSI file {file_id}: {e}")))?;
                    let id = measurement.id.clone();
                    // The rule the upload checked already; a protocol and parts named
                    // explicitly are checked here.
                    add_set_part(protocol, measurement)
                        .map_err(|e| JobFailure::Permanent(format!("GSI file {file_id}: {e}")))?;
                    id
                }
                (Some(_), None, _) => {
                    return Err(JobFailure::Permanent(format!(
                        "GSI file {file_id} holds one set measurement, but the protocol is \
                         assembled from set-up {}: upload the station's whole session instead",
                        protocol_file.id
                    )));
                }
                (None, Some(station), _) => {
                    return Err(JobFailure::Permanent(format!(
                        "GSI file {file_id} is the session of station {station:?}, which only a \
                         set-up can assemble into a protocol, and protocol {} is a JSON protocol",
                        protocol_file.id
                    )));
                }
                (None, None, None) => unreachable!("a protocol without a set-up is parsed"),
            };
            set_measurement_files.push(SetMeasurementFile {
                file_id,
                set_measurement_id,
                sha256: file.sha256.clone(),
            });
        }
        if setup.is_some() && payload.navigation_id.is_none() {
            return Err(JobFailure::Permanent(format!(
                "set-up {}: the protocol is assembled on the stops of a navigated IMU \
                 recording, and this evaluation names none: upload the recording",
                protocol_file.id
            )));
        }

        let mut navigation_provenance = None;
        let (headings, heading_provenance) = match (payload.attitude_file_id, payload.navigation_id)
        {
            (Some(_), Some(_)) => {
                return Err(JobFailure::Permanent(
                    "the job names both an attitude table and a navigation as heading input"
                        .to_owned(),
                ));
            }
            (None, Some(navigation_id)) => {
                progress.report(0.2, format!("loading navigation {navigation_id}"));
                let record = match self.storage.navigation(navigation_id).await {
                    Ok(record) => record,
                    // Never used, and out of the cache so that nothing else uses it.
                    Err(e @ StorageError::Corrupt { .. }) => {
                        let reason = e.to_string();
                        self.storage
                            .quarantine_navigation(NavigationRef::Id(navigation_id), &reason)
                            .await
                            .map_err(JobFailure::storage)?;
                        return Err(JobFailure::Permanent(format!(
                            "navigation {navigation_id} is unreadable ({reason}); it was taken \
                             out of the navigation cache, so the recording's next navigation \
                             computes it again"
                        )));
                    }
                    Err(e) => return Err(JobFailure::storage(e)),
                };
                navigation_provenance = Some(NavigationProvenance {
                    navigation_id: record.id,
                    cache_key: record.cache_key.clone(),
                    imu_file_id: record.imu_file_id,
                    imu_sha256: record.imu_sha256.clone(),
                });
                (
                    Headings::Navigation(Box::new(record.solution)),
                    HeadingProvenance {
                        source: HeadingSource::Navigation,
                        file_id: Some(record.imu_file_id),
                        sha256: record.imu_sha256,
                    },
                )
            }
            (Some(file_id), None) => {
                progress.report(0.2, "reading the attitude table");
                let (file, bytes) = self.read_file(file_id).await?;
                let records = parse_attitude(&bytes).map_err(|e| {
                    JobFailure::Permanent(format!("attitude table {}: {e}", file.id))
                })?;
                let source = format!(
                    "attitude table {} (sha-256 {})",
                    file.filename.as_deref().unwrap_or("without name"),
                    file.sha256
                );
                (
                    Headings::Attitude(HeadingInput::Attitude { source, records }),
                    HeadingProvenance {
                        source: HeadingSource::AttitudeFile,
                        file_id: Some(file.id),
                        sha256: file.sha256,
                    },
                )
            }
            (None, None) => (
                Headings::Protocol,
                HeadingProvenance {
                    source: HeadingSource::Protocol,
                    file_id: None,
                    sha256: protocol
                        .as_ref()
                        .map(protocol_heading_sha256)
                        .unwrap_or_default(),
                },
            ),
        };

        // The protocol of a set-up: its sessions on the navigation's stops.
        let assembly = match (&setup, &headings) {
            (Some(setup), Headings::Navigation(solution)) => {
                let assembly = assemble_on_navigation(setup, &sessions, solution)
                    .map_err(|e| JobFailure::Permanent(format!("assembling the protocol: {e}")))?;
                protocol = Some(assembly.protocol.clone());
                Some(assembly)
            }
            _ => None,
        };
        let Some(protocol) = protocol else {
            return Err(JobFailure::Permanent(
                "a set-up needs a navigation as heading input".to_owned(),
            ));
        };

        progress.report(0.4, format!("evaluating on net version {:?}", net.name));
        let source = navigation_provenance.as_ref().map(|n| {
            format!(
                "navigation {} of IMU recording {} (sha-256 {})",
                n.navigation_id, n.imu_file_id, n.imu_sha256
            )
        });
        // The site's figures for the position transfer are the campaign's settings as they
        // are now (recorded in the report).
        let transfer = match &headings {
            Headings::Navigation(_) => {
                self.storage
                    .campaign(payload.campaign_id)
                    .await
                    .map_err(JobFailure::storage)?
                    .navigation
                    .position_transfer
            }
            _ => PositionTransferParams::default(),
        };
        let (result, mut navigation_report) = on_own_thread("evaluation", move || match headings {
            Headings::Navigation(solution) => evaluate_navigated(
                &net,
                &protocol,
                &solution,
                source.as_deref().unwrap_or("navigation"),
                &parameters,
                &transfer,
            )
            .map(|navigated| (navigated.evaluation, Some(navigated.report)))
            .map_err(|e| match e {
                EvaluateNavigatedError::Evaluation(e) => format!("{}: {e}", e.code()),
                matching => matching.to_string(),
            }),
            Headings::Attitude(input) => {
                survey::evaluate(&net, &protocol, Some(&input), &parameters)
                    .map(|e| (e, None))
                    .map_err(|e| format!("{}: {e}", e.code()))
            }
            Headings::Protocol => survey::evaluate(&net, &protocol, None, &parameters)
                .map(|e| (e, None))
                .map_err(|e| format!("{}: {e}", e.code())),
        })
        .await?
        .map_err(JobFailure::Permanent)?;
        if let Some(report) = navigation_report.as_mut() {
            report.assembly = assembly.map(Box::new);
        }
        if let Some(at) = unreadable_path(&result) {
            return Err(JobFailure::Permanent(format!(
                "the evaluation's result is not finite (NaN or infinity) at {at}; nothing was \
                 stored"
            )));
        }
        if let Some(at) = navigation_report.as_ref().and_then(unreadable_path) {
            return Err(JobFailure::Permanent(format!(
                "the evaluation's navigation report is not finite (NaN or infinity) at \
                 navigation_report{at}; nothing was stored"
            )));
        }

        progress.report(0.9, "recording the evaluation");
        let mut evaluation = NewEvaluation {
            id: Uuid::now_v7(),
            campaign_id: payload.campaign_id,
            provenance: Provenance {
                net_version_id: version.summary.id,
                net_version_name: version.summary.name.clone(),
                protocol_file_id: protocol_file.id,
                protocol_sha256: protocol_file.sha256.clone(),
                set_measurement_files,
                heading: heading_provenance,
                navigation: navigation_provenance,
                parameters: payload.parameters.clone(),
                software_version: crate::build_info::software_version(),
                trigger: payload.trigger.clone(),
                supersedes_evaluation_id: None,
            },
            result,
            changes: None,
            navigation_report,
            created_at: OffsetDateTime::now_utc(),
        };
        self.relate_to_newest(&mut evaluation).await?;
        Ok(JobOutput::Evaluation(Box::new(evaluation)))
    }
}
