//! Persistence behind one trait, [`Storage`], with one implementation per database.
//!
//! SQLite ([`sqlite::SqliteStorage`]) is the embedded default; its migrations are in
//! `migrations/sqlite/`. PostgreSQL ([`postgres::PgStorage`]), for several worker
//! machines, has its own in `migrations/postgres/`; [`connect`] picks the backend from the
//! URL scheme. Both run the same statements and transactions (`sql/`, compiled once per
//! backend) and decode the same rows ([`rows`]). Every operation that must be atomic (publishing a revision with its
//! re-evaluations, completing a job with its result) is one trait method, so each backend
//! owns its transaction. Which jobs follow a change is not the storage's to decide: the
//! methods that can start work take a [`Chain`] (the service's workflow), ask it inside
//! the transaction and insert what it answers (see [`chain`]).

pub(crate) mod analysis;
mod chain;
mod changes;
mod error;
mod ids;
mod payloads;
pub mod postgres;
mod queue;
mod records;
mod rows;
pub mod sqlite;
mod stored;
pub mod transfer;

pub use analysis::{
    AbandonedDecode, AttitudeTableAnalysis, DecodeFailure, FileAnalysis, FileFormat,
    ProtocolAnalysis, RecordingAnalysis, SessionAnalysis, SessionSetSummary,
    SetMeasurementAnalysis, SetupAnalysis,
};
pub use chain::{
    CampaignFacts, Chain, Committed, EvaluationFact, FileFact, NavigationFact, NothingFollows,
    Outcome,
};
pub use changes::{
    EvaluationChanges, FarTargetBearingChange, FootBearingChange, MeanDeviationChange,
};
pub use error::StorageError;
pub use ids::{CampaignId, FileId, JobId, NavigationId, NetVersionId};
pub use payloads::{DecodeJob, EvaluateJob, JobPayload, NavigateJob};
pub use queue::{JobKind, JobState};
pub use records::{
    AnalysisState, Campaign, CampaignNavigation, ClaimedJob, Enqueued, EvaluationRecord, FileKind,
    FileRecord, HeadPosition, HeadingProvenance, HeadingSource, Heartbeat, Job, JobCounts,
    JobError, JobFilter, JobOutput, Lease, MIN_ALIGNMENT_WINDOW_S, NavigationOutcome,
    NavigationProvenance, NavigationRecord, NavigationRef, NetLineage, NetPlacement, NetSelection,
    NetVersionRecord, NetVersionSummary, NewEvaluation, NewFile, NewJob, NewNavigation,
    NewNetVersion, NewToken, Progress, Provenance, PublishedNetVersion, Reconciled,
    SetMeasurementFile, StoredUpload, TokenRecord, Trigger, UpdatedCampaign,
};
pub use stored::Stored;

use crate::service::config::StorageConfig;
use crate::service::time::UnixMillis;
use async_trait::async_trait;
use std::sync::Arc;
use uuid::Uuid;

pub type Result<T, E = StorageError> = std::result::Result<T, E>;

/// Opens the database named by the configuration, picking the backend from the URL scheme.
/// Does not migrate.
pub async fn connect(config: &StorageConfig) -> anyhow::Result<Arc<dyn Storage>> {
    let url = config.effective_database_url();
    match url.split_once(':').map(|(scheme, _)| scheme) {
        Some("sqlite") => Ok(Arc::new(sqlite::SqliteStorage::open(config).await?)),
        Some("postgres" | "postgresql") => Ok(Arc::new(postgres::PgStorage::open(config).await?)),
        _ => anyhow::bail!(
            "database URL {url:?}: unknown scheme; expected sqlite://PATH or postgres://…"
        ),
    }
}

#[async_trait]
pub trait Storage: Send + Sync + 'static {
    /// Applies pending migrations of this backend.
    async fn migrate(&self) -> Result<()>;
    /// Whether the database answers (for `/readyz`).
    async fn ping(&self) -> Result<()>;

    // --- tokens ---
    async fn count_tokens(&self) -> Result<i64>;
    async fn insert_token(&self, token: &NewToken) -> Result<TokenRecord>;
    /// The unrevoked or revoked token with this secret hash.
    async fn token_by_secret(&self, secret_sha256: &str) -> Result<Option<TokenRecord>>;
    async fn list_tokens(&self) -> Result<Vec<TokenRecord>>;
    async fn revoke_token(&self, id: Uuid, at: UnixMillis) -> Result<TokenRecord>;

    // --- nets ---
    /// Stores a net version. A revision (`NetPlacement::Supersedes`) must supersede the
    /// newest version of its lineage; in the same transaction, every campaign following
    /// that lineage gets the jobs `chain` answers to [`Committed::NetRevision`].
    async fn publish_net_version(
        &self,
        version: &NewNetVersion,
        chain: &dyn Chain,
    ) -> Result<PublishedNetVersion>;
    async fn net_version(&self, id: Uuid) -> Result<NetVersionRecord>;
    async fn list_net_versions(&self, lineage_id: Option<Uuid>) -> Result<Vec<NetVersionSummary>>;
    async fn net_lineage(&self, id: Uuid) -> Result<NetLineage>;
    async fn list_net_lineages(&self) -> Result<Vec<NetLineage>>;

    // --- campaigns ---
    async fn insert_campaign(&self, campaign: &Campaign) -> Result<Campaign>;
    async fn campaign(&self, id: Uuid) -> Result<Campaign>;
    async fn list_campaigns(&self) -> Result<Vec<Campaign>>;
    /// Replaces the campaign's navigation settings. When they change, the change counts as
    /// a revision (`Campaign::navigation_revision`) and, in the same transaction, the
    /// campaign gets the jobs `chain` answers to [`Committed::NavigationSettings`]; the
    /// same settings again change nothing and enqueue nothing.
    async fn update_campaign_navigation(
        &self,
        id: Uuid,
        navigation: &CampaignNavigation,
        updated_by: &str,
        chain: &dyn Chain,
    ) -> Result<UpdatedCampaign>;

    // --- files ---
    /// Records an uploaded file and, in the same transaction, the jobs `chain` answers to
    /// [`Committed::Upload`]. The same content uploaded again as the same kind to the same
    /// campaign returns the existing record, `created` false, and enqueues nothing; but a
    /// GSI file uploaded again with other labels ([`FileAnalysis::gsi_labels`]) takes the
    /// new ones, and the chain answers as for an upload.
    async fn store_upload(&self, file: &NewFile, chain: &dyn Chain) -> Result<StoredUpload>;
    /// Records an uploaded file with nothing following it.
    async fn insert_file(&self, file: &NewFile) -> Result<(FileRecord, bool)> {
        let stored = self.store_upload(file, &NothingFollows).await?;
        Ok((stored.file, stored.created))
    }
    /// Decodes an analysed IMU recording again with `job` (a decode job naming another
    /// format): in one transaction the file becomes `pending` with `detected_format` and
    /// the job is enqueued. [`StorageError::Conflict`] while a decode of the file is
    /// pending.
    async fn redecode_file(
        &self,
        file_id: Uuid,
        detected_format: Option<FileFormat>,
        job: &NewJob,
    ) -> Result<FileRecord>;
    /// At start-up: every pending IMU recording without a decode job gets the jobs `chain`
    /// answers to [`Committed::StrandedRecording`], and one whose decode job failed or was
    /// cancelled becomes invalid with that job's error.
    async fn reconcile_uploads(&self, chain: &dyn Chain) -> Result<Reconciled>;
    /// The sha-256 of every file's content (the blobs the store must keep).
    async fn referenced_blobs(&self) -> Result<std::collections::HashSet<String>>;
    async fn file(&self, id: Uuid) -> Result<FileRecord>;
    async fn list_files(&self, campaign_id: Option<Uuid>) -> Result<Vec<FileRecord>>;
    /// Archives a campaign (see [`Campaign::archived_at`]); one archived before keeps its
    /// first archiving. [`StorageError::NotFound`] without such a campaign.
    async fn archive_campaign(
        &self,
        id: Uuid,
        archived_by: &str,
        at: time::OffsetDateTime,
    ) -> Result<Campaign>;
    /// Takes an archived campaign back into use: it takes uploads, evaluations and settings
    /// again, and net revisions re-evaluate it. A campaign in use stays as it is.
    /// [`StorageError::NotFound`] without such a campaign.
    async fn restore_campaign(&self, id: Uuid) -> Result<Campaign>;
    /// Retires a file (see [`FileRecord::retired_at`]); a file retired before keeps its
    /// first retirement. [`StorageError::NotFound`] without such a file.
    async fn retire_file(
        &self,
        id: Uuid,
        retired_by: &str,
        at: time::OffsetDateTime,
    ) -> Result<FileRecord>;
    /// The newest file of this kind in the campaign that is not retired.
    async fn newest_file(&self, campaign_id: Uuid, kind: FileKind) -> Result<Option<FileRecord>>;
    /// What the campaign holds, for the workflow's rules (as a write reads it inside its
    /// transaction before asking the chain).
    async fn campaign_facts(&self, campaign_id: Uuid) -> Result<CampaignFacts>;

    // --- jobs ---
    /// Enqueues a job, or returns the job an earlier request with the same idempotency key
    /// enqueued (an error if that request differed).
    async fn enqueue_job(&self, job: &NewJob) -> Result<Enqueued>;
    async fn job(&self, id: Uuid) -> Result<Job>;
    async fn list_jobs(&self, filter: &JobFilter) -> Result<Vec<Job>>;
    /// How many jobs there are of each kind in each state (pairs without jobs left out),
    /// and how many queued jobs are due at `now` (for `/metrics`).
    async fn job_counts(&self, now: UnixMillis) -> Result<JobCounts>;
    /// Cancels a queued job at once; asks a running one to stop (its worker finishes it as
    /// cancelled). Finished jobs cannot be cancelled.
    async fn cancel_job(&self, id: Uuid, now: UnixMillis) -> Result<Job>;
    /// Claims the next runnable job of these kinds: queued and due, or running with an
    /// expired lease (its worker is presumed dead). Expired jobs without attempts left fail,
    /// and expired jobs asked to cancel are cancelled, in the same transaction.
    async fn claim_job(
        &self,
        worker: &str,
        kinds: &[JobKind],
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Option<ClaimedJob>>;
    /// Extends the lease and records progress, if the lease is still held.
    async fn heartbeat(
        &self,
        lease: &Lease,
        progress: &Progress,
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Heartbeat>;
    /// Marks the job succeeded and writes its output and the jobs `chain` answers to
    /// [`Committed::Job`], in one transaction, only if `lease` still holds it
    /// ([`StorageError::LeaseLost`] otherwise, and nothing is written) and no cancellation
    /// was requested ([`StorageError::CancelRequested`]: nothing written, the lease still
    /// held for [`Storage::finish_cancelled`]).
    async fn complete_job(
        &self,
        lease: &Lease,
        output: &JobOutput,
        now: UnixMillis,
        chain: &dyn Chain,
    ) -> Result<Job>;
    /// Records a failed attempt: back to `queued` at `retry_at`, or `failed` for good when
    /// `retry_at` is `None`. Fenced by the lease like completion.
    async fn fail_job(
        &self,
        lease: &Lease,
        error: &JobError,
        retry_at: Option<UnixMillis>,
        now: UnixMillis,
    ) -> Result<Job>;
    /// Marks a job whose cancellation was requested as cancelled. Fenced by the lease.
    async fn finish_cancelled(&self, lease: &Lease, now: UnixMillis) -> Result<Job>;

    // --- evaluations ---
    async fn evaluation(&self, id: Uuid) -> Result<EvaluationRecord>;
    /// All evaluations of a campaign, oldest first.
    async fn list_evaluations(&self, campaign_id: Uuid) -> Result<Vec<EvaluationRecord>>;
    /// The campaign's newest evaluation, which the next one supersedes.
    async fn newest_evaluation(&self, campaign_id: Uuid) -> Result<Option<EvaluationRecord>>;

    // --- navigations ---
    /// A stored navigation with its solution.
    async fn navigation(&self, id: Uuid) -> Result<NavigationRecord>;
    /// The navigation stored under this cache key
    /// ([`NavigationParams::cache_key`](crate::pipeline::navigation::NavigationParams::cache_key)),
    /// if any.
    async fn navigation_by_key(&self, cache_key: &str) -> Result<Option<NavigationRecord>>;
    /// The readable navigations of the campaign's IMU recordings (by their sha-256, so a
    /// cached navigation of the same bytes uploaded elsewhere counts), newest first; with
    /// [`StorageError::NotFound`] when there is no such campaign.
    async fn campaign_navigations(&self, campaign_id: Uuid) -> Result<Vec<NavigationRecord>>;
    /// The navigation whose heading changes the evaluation used, with its solution (for the
    /// navigation figures); `None` when the evaluation's headings came from elsewhere, and
    /// [`StorageError::NotFound`] when there is no such evaluation.
    async fn navigation_of_evaluation(
        &self,
        evaluation_id: Uuid,
    ) -> Result<Option<NavigationRecord>>;
    /// Takes a navigation that does not read back out of the cache and out of the
    /// campaigns' default heading inputs, recording why; it stays (unreadable) for the
    /// evaluations that name it. A no-op for one already taken out.
    async fn quarantine_navigation(&self, which: NavigationRef<'_>, reason: &str) -> Result<()>;

    // --- operations ---
    /// Writes a consistent copy of the whole database to `path` (a new file), while the
    /// service runs. PostgreSQL refuses with [`StorageError::Unsupported`]: its backups
    /// are `pg_dump`'s.
    async fn backup_into(&self, path: &std::path::Path) -> Result<()>;

    /// Wakes `wake`'s waiters whenever a job is enqueued through any connection to the
    /// database, other processes' included, for as long as the returned task lives; `None`
    /// where the backend cannot tell (SQLite: this process's handlers wake its own workers,
    /// and other processes' workers find the job by their poll). The poll stays the
    /// fallback everywhere, for a notification missed while a listener reconnects.
    fn job_wakeups(
        &self,
        wake: Arc<tokio::sync::Notify>,
    ) -> Option<tokio_util::task::AbortOnDropHandle<()>>;
}
