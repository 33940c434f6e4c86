//! The payloads of the job kinds: everything a job depends on is fixed when it is
//! enqueued, so a retry or a takeover computes the same thing.

use crate::service::storage::{JobKind, Trigger};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use uuid::Uuid;

/// Payload of an [`JobKind::Evaluate`] job: everything the evaluation depends on is fixed
/// when the job is enqueued, so a retry or a takeover computes the same thing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvaluateJob {
    pub campaign_id: Uuid,
    pub net_version_id: Uuid,
    pub protocol_file_id: Uuid,
    /// An uploaded attitude table giving the headings; without one (and without a
    /// navigation) the heading changes come from the protocol itself.
    pub attitude_file_id: Option<Uuid>,
    /// A stored navigation giving the heading changes per travel (excludes an attitude
    /// table).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub navigation_id: Option<Uuid>,
    /// GSI files that each add one set measurement to the protocol.
    #[serde(default)]
    pub set_measurement_file_ids: Vec<Uuid>,
    /// Evaluation parameters (screening, budgets, gyro comparison), as the survey library
    /// defines them.
    #[schema(value_type = Object)]
    pub parameters: serde_json::Value,
    pub trigger: Trigger,
}

/// Payload of a [`JobKind::Decode`] job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DecodeJob {
    pub file_id: Uuid,
    /// Decode as this format instead of recognising it from the first bytes.
    #[schema(value_type = Option<String>)]
    pub format: Option<crate::imu::ImuFormat>,
}

/// Payload of a [`JobKind::Navigate`] job. The navigation parameters are derived when the
/// job runs, from the campaign's head position and navigation settings and the protocol's
/// travel windows (see `jobs::navigate::navigation_params`), so the payload names only the
/// inputs; a change of the settings enqueues a navigation of its own.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct NavigateJob {
    pub campaign_id: Uuid,
    /// The decoded IMU recording.
    pub imu_file_id: Uuid,
    /// The JSON protocol whose windows give the stops and which the evaluation that follows
    /// uses; without one the stops are detected and no evaluation follows.
    pub protocol_file_id: Option<Uuid>,
}

impl EvaluateJob {
    /// The kind of the jobs that carry this payload.
    pub const KIND: JobKind = JobKind::Evaluate;
}

impl DecodeJob {
    /// The kind of the jobs that carry this payload.
    pub const KIND: JobKind = JobKind::Decode;
}

impl NavigateJob {
    /// The kind of the jobs that carry this payload.
    pub const KIND: JobKind = JobKind::Navigate;
}
