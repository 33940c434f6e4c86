//! The job queue's vocabulary as the storage keeps it: the kinds of work and the states of
//! a job. What a kind's payload holds and which job follows which is the workflow's
//! (`service::workflow`); the storage stores payloads as JSON and never reads them.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;
use utoipa::ToSchema;

// `super::handler` in the kinds' description (which the OpenAPI document carries) is
// `service::jobs::handler`.

/// The kinds of work the queue carries. Each kind has one handler (see
/// [`super::handler`]); a worker only claims kinds it has a handler for, so a kind added
/// by a newer version waits for a worker that knows it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobKind {
    /// Evaluate a campaign: protocol + heading input on a net version → an evaluation.
    Evaluate,
    /// Decode an uploaded IMU recording in one streaming pass and record its summary, or
    /// the error with byte offset and record index, on the file.
    Decode,
    /// Navigate a decoded IMU recording (align, filter, smooth) with the campaign's head
    /// position and the protocol's stop windows, store the solution under its cache key
    /// (or find it there), and enqueue the campaign's evaluation with it.
    Navigate,
}

impl JobKind {
    pub const ALL: [JobKind; 3] = [JobKind::Evaluate, JobKind::Decode, JobKind::Navigate];

    pub fn as_str(self) -> &'static str {
        match self {
            JobKind::Evaluate => "evaluate",
            JobKind::Decode => "decode",
            JobKind::Navigate => "navigate",
        }
    }
}

impl fmt::Display for JobKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for JobKind {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JobKind::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown job kind {s:?}"))
    }
}

/// Life cycle: `queued` → `running` → `succeeded` | `failed` | `cancelled`; a failed
/// attempt with attempts left goes back to `queued` with a later `run_after`, and a
/// `running` job whose lease expired is claimed again by another worker.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum JobState {
    Queued,
    Running,
    Succeeded,
    Failed,
    Cancelled,
}

impl JobState {
    pub const ALL: [JobState; 5] = [
        JobState::Queued,
        JobState::Running,
        JobState::Succeeded,
        JobState::Failed,
        JobState::Cancelled,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            JobState::Queued => "queued",
            JobState::Running => "running",
            JobState::Succeeded => "succeeded",
            JobState::Failed => "failed",
            JobState::Cancelled => "cancelled",
        }
    }

    /// Whether the job will not change any more.
    pub fn is_terminal(self) -> bool {
        matches!(
            self,
            JobState::Succeeded | JobState::Failed | JobState::Cancelled
        )
    }
}

impl FromStr for JobState {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        JobState::ALL
            .into_iter()
            .find(|k| k.as_str() == s)
            .ok_or_else(|| format!("unknown job state {s:?}"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip() {
        for kind in JobKind::ALL {
            assert_eq!(kind.as_str().parse::<JobKind>(), Ok(kind));
        }
        for state in JobState::ALL {
            assert_eq!(state.as_str().parse::<JobState>(), Ok(state));
            assert_eq!(serde_json::to_value(state).unwrap(), state.as_str());
        }
    }
}
