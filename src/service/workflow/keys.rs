//! The idempotency keys of the jobs the chain enqueues: a job asked for twice (a retried
//! request, two completions racing, a restart) is enqueued once.

use crate::service::storage::{CampaignId, FileId, JobId, NetVersionId};
use uuid::Uuid;

/// The decode job of an uploaded recording (its first decode; a re-decode with another
/// format has no key, the first one's is taken).
pub fn decode(file_id: FileId) -> String {
    format!("decode:{file_id}")
}

/// One key per recording and protocol: a decode and a protocol upload finishing at the
/// same time both ask for this navigation, and get one job.
pub fn navigate(imu_file_id: FileId, protocol_file_id: Option<FileId>) -> String {
    match protocol_file_id {
        Some(p) => format!("navigate:{imu_file_id}:protocol:{p}"),
        None => format!("navigate:{imu_file_id}:detected-stops"),
    }
}

/// The navigation a change of the campaign's navigation settings starts: one per
/// recording, protocol and settings revision (the revision, not the settings, so that a
/// window set back to an earlier value is navigated, and evaluated, again).
pub fn renavigate(
    imu_file_id: FileId,
    protocol_file_id: Option<FileId>,
    navigation_revision: i64,
) -> String {
    format!(
        "{}:navigation-settings:{navigation_revision}",
        navigate(imu_file_id, protocol_file_id)
    )
}

/// The evaluation that follows a navigate job.
pub fn evaluate_after_navigation(navigate_job_id: JobId) -> String {
    format!("navigate-job:{navigate_job_id}:evaluate")
}

/// The evaluation that follows the upload of a GSI session file (its protocol is
/// assembled anew with it).
pub fn evaluate_after_session(session_file_id: FileId) -> String {
    format!("session:{session_file_id}:evaluate")
}

/// The re-evaluation of a campaign on a net revision.
pub fn reevaluation(net_version_id: NetVersionId, campaign_id: CampaignId) -> String {
    format!("net-revision:{net_version_id}:campaign:{campaign_id}")
}

/// A user's request with an `Idempotency-Key` header: keys are per token, so two users'
/// keys never collide.
pub fn user_request(token_id: Uuid, key: &str) -> String {
    format!("token:{token_id}:{key}")
}
