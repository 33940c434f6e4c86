//! How the storage hands a committed change to the job chain and inserts what the chain
//! answers, in the same transaction.
//!
//! The storage does not know which job follows which: a write that can start work (an
//! upload, a job's completion, a net revision, the start-up reconciliation) reads what the
//! campaign holds ([`CampaignFacts`]) inside its transaction, asks the [`Chain`] (the
//! service's workflow, `service::workflow`) for the jobs that follow, and inserts them
//! before it commits. So a crash or a full disk leaves the change and its follow-ups
//! together or neither, and a second backend implements the same primitives without
//! copying a rule.

use super::{
    AnalysisState, Campaign, FileKind, FileRecord, HeadingSource, Job, NetSelection, NewJob,
};
use super::{FileFormat, NetVersionRecord, Result};
use crate::survey::EvaluationParams;
use time::OffsetDateTime;
use uuid::Uuid;

/// What a write transaction has just done, for the chain to answer with the jobs that
/// follow it.
#[derive(Debug, Clone, Copy)]
pub enum Committed<'a> {
    /// A new file was recorded (not the same bytes again).
    Upload(&'a FileRecord),
    /// A pending IMU recording has no decode job (left by an older version that committed
    /// the file and its job separately); found at start-up.
    StrandedRecording(&'a FileRecord),
    /// A job succeeded and its output is written.
    Job { job: &'a Job, outcome: Outcome },
    /// The campaign's navigation settings changed (its new revision is in `campaign`).
    NavigationSettings {
        campaign: &'a Campaign,
        /// Who changed them (a token's name).
        updated_by: &'a str,
    },
    /// A net revision was published; the campaign follows its lineage.
    NetRevision {
        version: &'a NetVersionRecord,
        /// The version the revision superseded.
        supersedes: Uuid,
    },
}

/// What a succeeded job left behind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// An evaluation was stored.
    Evaluation,
    /// A file's analysis was written.
    FileAnalysis { file_id: Uuid, state: AnalysisState },
    /// A navigation is in the cache (computed by this job, or by another one under the
    /// same key): its id.
    Navigation { navigation_id: Uuid },
}

/// Decides which jobs follow a committed change. Implemented by the service's workflow;
/// tests may give their own.
pub trait Chain: Send + Sync {
    /// The jobs that follow `committed`, given what the campaign holds now (inside the
    /// transaction, after the change).
    fn follow_ups(&self, committed: Committed<'_>, campaign: &CampaignFacts)
    -> Result<Vec<NewJob>>;
}

/// A chain after which nothing follows (a file recorded on its own, tests).
#[derive(Debug, Clone, Copy, Default)]
pub struct NothingFollows;

impl Chain for NothingFollows {
    fn follow_ups(&self, _: Committed<'_>, _: &CampaignFacts) -> Result<Vec<NewJob>> {
        Ok(Vec::new())
    }
}

/// What a campaign holds, as the workflow's rules read it: which net it follows, its
/// files, the navigations it can use and its newest evaluation. Read by the backend in
/// one transaction; the rules over it (the default inputs of an evaluation, the net
/// version in force, ...) are the workflow's.
#[derive(Debug, Clone, PartialEq)]
pub struct CampaignFacts {
    pub campaign_id: Uuid,
    /// The net the campaign is evaluated on.
    pub net: NetSelection,
    /// The newest version of the lineage it follows (`None` for a pinned version).
    pub lineage_head: Option<Uuid>,
    /// Its files, oldest first (upload time, then id).
    pub files: Vec<FileFact>,
    /// The readable navigations of its recordings, or used by its evaluations (one found
    /// in the cache may have been computed from the same bytes in another campaign),
    /// oldest first (creation time, then id).
    pub navigations: Vec<NavigationFact>,
    /// Its newest evaluation's inputs.
    pub newest_evaluation: Option<EvaluationFact>,
}

/// One file of a campaign.
#[derive(Debug, Clone, PartialEq)]
pub struct FileFact {
    pub id: Uuid,
    pub kind: FileKind,
    pub detected_format: Option<FileFormat>,
    pub analysis_state: AnalysisState,
    pub uploaded_at: OffsetDateTime,
    /// The set measurement a GSI protocol file supplies (from its analysis).
    pub set_measurement_id: Option<String>,
    /// The station a GSI session file holds the session of (from its analysis).
    pub session_station: Option<String>,
}

/// One stored navigation a campaign can use.
#[derive(Debug, Clone, PartialEq)]
pub struct NavigationFact {
    pub id: Uuid,
    pub created_at: OffsetDateTime,
}

/// The inputs of a campaign's newest evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct EvaluationFact {
    pub protocol_file_id: Uuid,
    pub heading_source: HeadingSource,
    /// The attitude table, for heading source `attitude_file`.
    pub heading_file_id: Option<Uuid>,
    /// The navigation, for heading source `navigation`.
    pub navigation_id: Option<Uuid>,
    pub set_measurement_file_ids: Vec<Uuid>,
    /// Its parameters.
    pub parameters: EvaluationParams,
}
