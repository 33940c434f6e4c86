//! The [`Storage`] trait implemented by the including backend's `Store`: every method is
//! one of this folder's statements or transactions, or the backend's own.

use super::Store;
use crate::service::storage::{
    Campaign, CampaignFacts, CampaignNavigation, Chain, ClaimedJob, Enqueued, EvaluationRecord,
    FileFormat, FileKind, FileRecord, Heartbeat, Job, JobCounts, JobError, JobFilter, JobKind,
    JobOutput, Lease, NavigationRecord, NavigationRef, NetLineage, NetVersionRecord,
    NetVersionSummary, NewFile, NewJob, NewNetVersion, NewToken, Progress, PublishedNetVersion,
    Reconciled, Result, Storage, StoredUpload, TokenRecord, UpdatedCampaign,
};
use crate::service::time::UnixMillis;
use async_trait::async_trait;
use std::sync::Arc;
use tokio::sync::Notify;
use tokio_util::task::AbortOnDropHandle;
use uuid::Uuid;

#[async_trait]
impl Storage for Store {
    async fn migrate(&self) -> Result<()> {
        self.migrate_impl().await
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
        super::facts::campaign_facts(&mut conn, campaign_id).await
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
        self.backup_into_impl(path).await
    }

    fn job_wakeups(&self, wake: Arc<Notify>) -> Option<AbortOnDropHandle<()>> {
        self.job_wakeups_impl(wake)
    }
}
