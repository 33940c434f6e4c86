//! The embedded SQLite backend: one database file, WAL journal, foreign keys enforced, a
//! busy timeout for concurrent writers, and `synchronous=FULL` so a committed transaction
//! survives a power cut. Writing transactions start with `BEGIN IMMEDIATE`, taking the
//! write lock up front, so two of them never deadlock upgrading a read lock.
//!
//! The SQL is written to stay portable: `$1` placeholders, standard types, `RETURNING`.

mod campaigns;
mod evaluations;
mod facts;
mod files;
mod jobs;
mod navigations;
mod nets;
mod rows;
mod tokens;

use super::{
    Campaign, CampaignFacts, CampaignNavigation, Chain, ClaimedJob, Enqueued, EvaluationRecord,
    FileFormat, FileKind, FileRecord, Heartbeat, Job, JobCounts, JobError, JobFilter, JobKind,
    JobOutput, Lease, NavigationRecord, NavigationRef, NetLineage, NetVersionRecord,
    NetVersionSummary, NewFile, NewJob, NewNetVersion, NewToken, Progress, PublishedNetVersion,
    Reconciled, Result, Storage, StorageError, StoredUpload, TokenRecord, UpdatedCampaign,
};
use crate::service::config::StorageConfig;
use crate::service::time::UnixMillis;
use anyhow::Context;
use async_trait::async_trait;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Sqlite, SqlitePool, Transaction};
use std::str::FromStr;
use uuid::Uuid;

/// Migrations of this backend, embedded in the binary.
static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/sqlite");

/// The SQLite implementation of [`Storage`].
#[derive(Debug, Clone)]
pub struct SqliteStorage {
    pool: SqlitePool,
}

impl SqliteStorage {
    /// Opens (creating if missing) the database of `config`, which must be a `sqlite:` URL.
    pub async fn open(config: &StorageConfig) -> anyhow::Result<Self> {
        let url = config.effective_database_url();
        let options = SqliteConnectOptions::from_str(&url)
            .with_context(|| format!("database URL {url:?} is not a valid sqlite URL"))?;
        if let Some(parent) = options
            .get_filename()
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
        {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating the database directory {}", parent.display()))?;
        }
        let options = options
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .foreign_keys(true)
            .busy_timeout(config.busy_timeout())
            .synchronous(SqliteSynchronous::Full);
        let pool = SqlitePoolOptions::new()
            .max_connections(config.db_max_connections.max(1))
            .connect_with(options)
            .await
            .with_context(|| format!("opening the database {url}"))?;
        Ok(Self { pool })
    }

    /// The connection pool, for tests that need to reach below the trait.
    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    async fn write_tx(&self) -> Result<Transaction<'static, Sqlite>> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }
}

/// Parses a stored UUID.
fn uuid(text: &str, what: &'static str) -> Result<Uuid> {
    Uuid::parse_str(text).map_err(|e| StorageError::corrupt(what, format!("{text:?}: {e}")))
}

fn opt_uuid(text: Option<String>, what: &'static str) -> Result<Option<Uuid>> {
    text.map(|t| uuid(&t, what)).transpose()
}

/// Parses a stored JSON column into its record type; `what` names the column.
fn json<T: serde::de::DeserializeOwned>(text: &str, what: &'static str) -> Result<T> {
    serde_json::from_str(text).map_err(|e| StorageError::corrupt(what, e))
}

/// Reads a stored JSON document that may be of an older shape (see [`Stored`]).
fn stored<T: serde::de::DeserializeOwned>(
    text: &str,
    what: &'static str,
) -> Result<crate::service::storage::Stored<T>> {
    crate::service::storage::Stored::from_json(text).map_err(|e| StorageError::corrupt(what, e))
}

fn to_json_text(value: &impl serde::Serialize) -> String {
    // Serialising our own record types to JSON cannot fail: no maps with non-string keys.
    serde_json::to_string(value).expect("records serialise to JSON")
}

/// Turns a unique-constraint violation into a [`StorageError::Conflict`] with `message`.
fn conflict_on_unique(error: sqlx::Error, message: impl FnOnce() -> String) -> StorageError {
    match &error {
        sqlx::Error::Database(db) if db.is_unique_violation() => StorageError::Conflict(message()),
        _ => StorageError::Database(error),
    }
}

#[async_trait]
impl Storage for SqliteStorage {
    async fn migrate(&self) -> Result<()> {
        MIGRATOR.run(&self.pool).await?;
        Ok(())
    }

    async fn ping(&self) -> Result<()> {
        sqlx::query("SELECT 1").execute(&self.pool).await?;
        Ok(())
    }

    async fn count_tokens(&self) -> Result<i64> {
        self.count_tokens_impl().await
    }
    async fn insert_token(&self, token: &NewToken) -> Result<TokenRecord> {
        self.insert_token_impl(token).await
    }
    async fn token_by_secret(&self, secret_sha256: &str) -> Result<Option<TokenRecord>> {
        self.token_by_secret_impl(secret_sha256).await
    }
    async fn list_tokens(&self) -> Result<Vec<TokenRecord>> {
        self.list_tokens_impl().await
    }
    async fn revoke_token(&self, id: Uuid, at: UnixMillis) -> Result<TokenRecord> {
        self.revoke_token_impl(id, at).await
    }

    async fn publish_net_version(
        &self,
        version: &NewNetVersion,
        chain: &dyn Chain,
    ) -> Result<PublishedNetVersion> {
        self.publish_net_version_impl(version, chain).await
    }
    async fn net_version(&self, id: Uuid) -> Result<NetVersionRecord> {
        self.net_version_impl(id).await
    }
    async fn list_net_versions(&self, lineage_id: Option<Uuid>) -> Result<Vec<NetVersionSummary>> {
        self.list_net_versions_impl(lineage_id).await
    }
    async fn net_lineage(&self, id: Uuid) -> Result<NetLineage> {
        self.net_lineage_impl(id).await
    }
    async fn list_net_lineages(&self) -> Result<Vec<NetLineage>> {
        self.list_net_lineages_impl().await
    }

    async fn insert_campaign(&self, campaign: &Campaign) -> Result<Campaign> {
        self.insert_campaign_impl(campaign).await
    }
    async fn campaign(&self, id: Uuid) -> Result<Campaign> {
        self.campaign_impl(id).await
    }
    async fn list_campaigns(&self) -> Result<Vec<Campaign>> {
        self.list_campaigns_impl().await
    }
    async fn update_campaign_navigation(
        &self,
        id: Uuid,
        navigation: &CampaignNavigation,
        updated_by: &str,
        chain: &dyn Chain,
    ) -> Result<UpdatedCampaign> {
        self.update_campaign_navigation_impl(id, navigation, updated_by, chain)
            .await
    }

    async fn store_upload(&self, file: &NewFile, chain: &dyn Chain) -> Result<StoredUpload> {
        self.store_upload_impl(file, chain).await
    }
    async fn redecode_file(
        &self,
        file_id: Uuid,
        detected_format: Option<FileFormat>,
        job: &NewJob,
    ) -> Result<FileRecord> {
        self.redecode_file_impl(file_id, detected_format, job).await
    }
    async fn reconcile_uploads(&self, chain: &dyn Chain) -> Result<Reconciled> {
        self.reconcile_uploads_impl(chain).await
    }
    async fn referenced_blobs(&self) -> Result<std::collections::HashSet<String>> {
        self.referenced_blobs_impl().await
    }
    async fn file(&self, id: Uuid) -> Result<FileRecord> {
        self.file_impl(id).await
    }
    async fn list_files(&self, campaign_id: Option<Uuid>) -> Result<Vec<FileRecord>> {
        self.list_files_impl(campaign_id).await
    }
    async fn archive_campaign(
        &self,
        id: Uuid,
        archived_by: &str,
        at: time::OffsetDateTime,
    ) -> Result<Campaign> {
        self.archive_campaign_impl(id, archived_by, at).await
    }
    async fn restore_campaign(&self, id: Uuid) -> Result<Campaign> {
        self.restore_campaign_impl(id).await
    }
    async fn retire_file(
        &self,
        id: Uuid,
        retired_by: &str,
        at: time::OffsetDateTime,
    ) -> Result<FileRecord> {
        self.retire_file_impl(id, retired_by, at).await
    }
    async fn newest_file(&self, campaign_id: Uuid, kind: FileKind) -> Result<Option<FileRecord>> {
        self.newest_file_impl(campaign_id, kind).await
    }
    async fn campaign_facts(&self, campaign_id: Uuid) -> Result<CampaignFacts> {
        let mut conn = self.pool.acquire().await?;
        facts::campaign_facts(&mut conn, campaign_id).await
    }

    async fn enqueue_job(&self, job: &NewJob) -> Result<Enqueued> {
        self.enqueue_job_impl(job).await
    }
    async fn job(&self, id: Uuid) -> Result<Job> {
        self.job_impl(id).await
    }
    async fn list_jobs(&self, filter: &JobFilter) -> Result<Vec<Job>> {
        self.list_jobs_impl(filter).await
    }
    async fn job_counts(&self, now: UnixMillis) -> Result<JobCounts> {
        self.job_counts_impl(now).await
    }
    async fn cancel_job(&self, id: Uuid, now: UnixMillis) -> Result<Job> {
        self.cancel_job_impl(id, now).await
    }
    async fn claim_job(
        &self,
        worker: &str,
        kinds: &[JobKind],
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Option<ClaimedJob>> {
        self.claim_job_impl(worker, kinds, now, lease_ms).await
    }
    async fn heartbeat(
        &self,
        lease: &Lease,
        progress: &Progress,
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Heartbeat> {
        self.heartbeat_impl(lease, progress, now, lease_ms).await
    }
    async fn complete_job(
        &self,
        lease: &Lease,
        output: &JobOutput,
        now: UnixMillis,
        chain: &dyn Chain,
    ) -> Result<Job> {
        self.complete_job_impl(lease, output, now, chain).await
    }
    async fn fail_job(
        &self,
        lease: &Lease,
        error: &JobError,
        retry_at: Option<UnixMillis>,
        now: UnixMillis,
    ) -> Result<Job> {
        self.fail_job_impl(lease, error, retry_at, now).await
    }
    async fn finish_cancelled(&self, lease: &Lease, now: UnixMillis) -> Result<Job> {
        self.finish_cancelled_impl(lease, now).await
    }

    async fn evaluation(&self, id: Uuid) -> Result<EvaluationRecord> {
        self.evaluation_impl(id).await
    }
    async fn list_evaluations(&self, campaign_id: Uuid) -> Result<Vec<EvaluationRecord>> {
        self.list_evaluations_impl(campaign_id).await
    }
    async fn newest_evaluation(&self, campaign_id: Uuid) -> Result<Option<EvaluationRecord>> {
        self.newest_evaluation_impl(campaign_id).await
    }

    async fn navigation(&self, id: Uuid) -> Result<NavigationRecord> {
        self.navigation_impl(id).await
    }
    async fn navigation_by_key(&self, cache_key: &str) -> Result<Option<NavigationRecord>> {
        self.navigation_by_key_impl(cache_key).await
    }
    async fn campaign_navigations(&self, campaign_id: Uuid) -> Result<Vec<NavigationRecord>> {
        self.campaign_navigations_impl(campaign_id).await
    }
    async fn navigation_of_evaluation(
        &self,
        evaluation_id: Uuid,
    ) -> Result<Option<NavigationRecord>> {
        self.navigation_of_evaluation_impl(evaluation_id).await
    }
    async fn quarantine_navigation(&self, which: NavigationRef<'_>, reason: &str) -> Result<()> {
        self.quarantine_navigation_impl(which, reason).await
    }

    async fn backup_into(&self, path: &std::path::Path) -> Result<()> {
        let path = path.to_str().ok_or_else(|| {
            StorageError::Conflict(format!("{} is not a UTF-8 path", path.display()))
        })?;
        // One read transaction: a consistent snapshot of every table, written while
        // others go on writing (WAL).
        sqlx::query("VACUUM INTO $1")
            .bind(path)
            .execute(&self.pool)
            .await?;
        Ok(())
    }
}

#[cfg(test)]
pub(crate) mod tests;
