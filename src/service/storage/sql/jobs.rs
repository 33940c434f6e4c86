//! The durable job queue: enqueue with idempotency keys, claim with a lease, heartbeat,
//! completion fenced by the lease in the same transaction as the output, retries, and
//! cancellation.

use super::evaluations::{EncodedEvaluation, insert_evaluation};
use super::facts::campaign_facts;
use super::files::settle_pending_files;
use super::navigations::{EncodedNavigation, insert_navigation, navigation_exists};
use super::rows::JobRow;
use super::{CLAIM_LOCK, Conn, Db, QueryResult};
use super::{Result, StorageError, Store, to_json_text, uuid};
use crate::service::storage::{
    Chain, ClaimedJob, Committed, Enqueued, FileFormat, Heartbeat, Job, JobCounts, JobError,
    JobFilter, JobKind, JobOutput, JobState, Lease, NavigationOutcome, NewJob, Outcome, Progress,
};
use crate::service::time::{UnixMillis, to_millis};
use sqlx::{QueryBuilder, Transaction};
use uuid::Uuid;

macro_rules! select_jobs {
    ($tail:literal) => {
        concat!(
            "SELECT j.id, j.kind, j.payload, j.state, j.attempts, j.max_attempts, j.run_after, \
             j.lease_expires_at, j.cancel_requested, j.progress_fraction, j.progress_message, \
             j.last_error, j.idempotency_key, j.campaign_id, j.file_id, \
             e.id AS evaluation_id, j.created_by, j.created_at, j.updated_at, j.started_at, \
             j.finished_at \
             FROM jobs j LEFT JOIN evaluations e ON e.job_id = j.id ",
            $tail
        )
    };
}

/// Inserts a job in the caller's transaction. With an idempotency key already in use, returns
/// the existing job's id and `false` if the request is the same, an error if it differs.
pub(super) async fn insert_job(conn: &mut Conn, job: &NewJob) -> Result<(Uuid, bool)> {
    if let Some(key) = &job.idempotency_key {
        let existing: Option<(String, Option<String>)> =
            sqlx::query_as("SELECT id, request_sha256 FROM jobs WHERE idempotency_key = $1")
                .bind(key)
                .fetch_optional(&mut *conn)
                .await?;
        if let Some((id, request_sha256)) = existing {
            if request_sha256 != job.request_sha256 {
                return Err(StorageError::IdempotencyMismatch { key: key.clone() });
            }
            return Ok((uuid(&id, "jobs.id")?, false));
        }
    }
    let created_at = to_millis(job.created_at);
    sqlx::query(
        "INSERT INTO jobs (id, kind, payload, state, attempts, max_attempts, run_after, \
         cancel_requested, progress_fraction, progress_message, idempotency_key, request_sha256, \
         campaign_id, file_id, created_by, created_at, updated_at) \
         VALUES ($1, $2, $3, 'queued', 0, $4, $5, FALSE, 0, 'queued', $6, $7, $8, $9, $10, $11, $11)",
    )
    .bind(job.id.to_string())
    .bind(job.payload.kind().as_str())
    .bind(job.payload.to_json())
    .bind(i64::from(job.max_attempts.max(1)))
    .bind(created_at)
    .bind(&job.idempotency_key)
    .bind(&job.request_sha256)
    .bind(job.campaign_id.map(|c| c.to_string()))
    .bind(job.file_id.map(|f| f.to_string()))
    .bind(&job.created_by)
    .bind(created_at)
    .execute(&mut *conn)
    .await?;
    Ok((job.id, true))
}

/// Asks `chain` which jobs follow `committed`, on the facts of `campaign_id` as they are in
/// the caller's transaction, and inserts them. Returns each job's id (the one found under
/// its idempotency key, if any) and whether it is new.
pub(super) async fn insert_follow_ups(
    conn: &mut Conn,
    chain: &dyn Chain,
    committed: Committed<'_>,
    campaign_id: Uuid,
) -> Result<Vec<(Uuid, bool)>> {
    let facts = campaign_facts(conn, campaign_id).await?;
    let mut inserted = Vec::new();
    for job in chain.follow_ups(committed, &facts)? {
        inserted.push(insert_job(conn, &job).await?);
    }
    Ok(inserted)
}

pub(super) async fn fetch_job(conn: &mut Conn, id: Uuid) -> Result<Job> {
    let row: Option<JobRow> = sqlx::query_as(select_jobs!("WHERE j.id = $1"))
        .bind(id.to_string())
        .fetch_optional(&mut *conn)
        .await?;
    row.ok_or_else(|| StorageError::not_found("job", id))?
        .try_into()
}

impl Store {
    pub(super) async fn enqueue_job_impl(&self, job: &NewJob) -> Result<Enqueued> {
        let mut tx = self.write_tx().await?;
        let (id, created) = insert_job(&mut tx, job).await?;
        let job = fetch_job(&mut tx, id).await?;
        tx.commit().await?;
        Ok(Enqueued { job, created })
    }

    pub(super) async fn job_impl(&self, id: Uuid) -> Result<Job> {
        let mut conn = self.pool.acquire().await?;
        fetch_job(&mut conn, id).await
    }

    pub(super) async fn list_jobs_impl(&self, filter: &JobFilter) -> Result<Vec<Job>> {
        let mut query = QueryBuilder::<Db>::new(select_jobs!("WHERE 1 = 1"));
        if let Some(campaign) = filter.campaign_id {
            query
                .push(" AND j.campaign_id = ")
                .push_bind(campaign.to_string());
        }
        if let Some(state) = filter.state {
            query.push(" AND j.state = ").push_bind(state.as_str());
        }
        if let Some(after) = filter.after {
            query
                .push(" AND (j.created_at, j.id) < (SELECT created_at, id FROM jobs WHERE id = ")
                .push_bind(after.to_string())
                .push(")");
        }
        query
            .push(" ORDER BY j.created_at DESC, j.id DESC LIMIT ")
            .push_bind(filter.limit.clamp(1, 1000));
        let rows: Vec<JobRow> = query.build_query_as().fetch_all(&self.pool).await?;
        rows.into_iter().map(TryInto::try_into).collect()
    }

    pub(super) async fn job_counts_impl(&self, now: UnixMillis) -> Result<JobCounts> {
        let rows: Vec<(String, String, i64)> =
            sqlx::query_as("SELECT kind, state, COUNT(*) FROM jobs GROUP BY kind, state")
                .fetch_all(&self.pool)
                .await?;
        let by_kind_and_state = rows
            .into_iter()
            .map(|(kind, state, n)| {
                let corrupt = |what: &str| StorageError::Corrupt {
                    what: "job counts",
                    detail: format!("unknown job {what} {kind:?}/{state:?}"),
                };
                Ok((
                    kind.parse::<JobKind>().map_err(|_| corrupt("kind"))?,
                    state.parse::<JobState>().map_err(|_| corrupt("state"))?,
                    n,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        let due: i64 = sqlx::query_scalar(
            "SELECT COUNT(*) FROM jobs WHERE state = 'queued' AND run_after <= $1",
        )
        .bind(now)
        .fetch_one(&self.pool)
        .await?;
        Ok(JobCounts {
            by_kind_and_state,
            due,
        })
    }

    pub(super) async fn cancel_job_impl(&self, id: Uuid, now: UnixMillis) -> Result<Job> {
        let mut tx = self.write_tx().await?;
        let job = fetch_job(&mut tx, id).await?;
        match job.state {
            JobState::Queued => {
                sqlx::query(
                    "UPDATE jobs SET state = 'cancelled', cancel_requested = TRUE, \
                     progress_message = 'cancelled before it started', finished_at = $1, \
                     updated_at = $1 WHERE id = $2",
                )
                .bind(now)
                .bind(id.to_string())
                .execute(&mut *tx)
                .await?;
                if job.kind == JobKind::Decode {
                    settle_pending_files(&mut tx).await?;
                }
            }
            JobState::Running => {
                sqlx::query(
                    "UPDATE jobs SET cancel_requested = TRUE, updated_at = $1 WHERE id = $2",
                )
                .bind(now)
                .bind(id.to_string())
                .execute(&mut *tx)
                .await?;
            }
            state => {
                return Err(StorageError::Conflict(format!(
                    "job {id} has already finished ({}); only queued or running jobs can be \
                     cancelled",
                    state.as_str()
                )));
            }
        }
        let job = fetch_job(&mut tx, id).await?;
        tx.commit().await?;
        Ok(job)
    }

    pub(super) async fn claim_job_impl(
        &self,
        worker: &str,
        kinds: &[JobKind],
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Option<ClaimedJob>> {
        if kinds.is_empty() {
            return Ok(None);
        }
        let mut tx = self.claim_tx().await?;

        // Jobs whose worker vanished while asked to stop: they are cancelled.
        let lost_cancelled = sqlx::query(
            "UPDATE jobs SET state = 'cancelled', finished_at = $1, updated_at = $1, \
             lease_expires_at = NULL, progress_message = 'cancelled; its worker was lost' \
             WHERE state = 'running' AND lease_expires_at <= $1 AND cancel_requested = TRUE",
        )
        .bind(now)
        .execute(&mut *tx)
        .await?;
        // Jobs whose worker vanished on the last allowed attempt: they fail.
        let exhausted = JobError {
            message: "the worker running the last allowed attempt stopped sending heartbeats \
                      and its lease expired"
                .to_owned(),
            retryable: false,
        };
        let lost_exhausted = sqlx::query(
            "UPDATE jobs SET state = 'failed', finished_at = $1, updated_at = $1, \
             lease_expires_at = NULL, last_error = $2 \
             WHERE state = 'running' AND lease_expires_at <= $1 AND attempts >= max_attempts",
        )
        .bind(now)
        .bind(to_json_text(&exhausted))
        .execute(&mut *tx)
        .await?;
        if lost_cancelled.rows_affected() + lost_exhausted.rows_affected() > 0 {
            settle_pending_files(&mut tx).await?;
        }

        let mut pick = QueryBuilder::<Db>::new(
            "SELECT id, state, attempts FROM jobs WHERE ((state = 'queued' AND run_after <= ",
        );
        pick.push_bind(now)
            .push(") OR (state = 'running' AND lease_expires_at <= ")
            .push_bind(now)
            .push(")) AND kind IN (");
        let mut kinds_list = pick.separated(", ");
        for kind in kinds {
            kinds_list.push_bind(kind.as_str());
        }
        pick.push(") ORDER BY run_after, created_at, id LIMIT 1")
            .push(CLAIM_LOCK);
        let candidate: Option<(String, String, i64)> =
            pick.build_query_as().fetch_optional(&mut *tx).await?;
        let Some((id, state, attempts)) = candidate else {
            tx.commit().await?;
            return Ok(None);
        };
        let job_id = uuid(&id, "jobs.id")?;
        // A fresh fencing token per claim.
        let owner = format!("{worker}/{}", Uuid::now_v7());
        let taken_over = (state == "running").then(|| {
            to_json_text(&JobError {
                message: format!(
                    "attempt {attempts} stopped sending heartbeats (its worker was lost); \
                     taken over after its lease expired"
                ),
                retryable: true,
            })
        });
        sqlx::query(
            "UPDATE jobs SET state = 'running', lease_owner = $1, lease_expires_at = $2, \
             attempts = attempts + 1, started_at = COALESCE(started_at, $3), updated_at = $3, \
             progress_message = 'started', last_error = COALESCE($4, last_error) WHERE id = $5",
        )
        .bind(&owner)
        .bind(now.saturating_add(lease_ms))
        .bind(now)
        .bind(taken_over)
        .bind(&id)
        .execute(&mut *tx)
        .await?;
        let job = fetch_job(&mut tx, job_id).await?;
        tx.commit().await?;
        Ok(Some(ClaimedJob {
            lease: Lease { job_id, owner },
            job,
        }))
    }

    pub(super) async fn heartbeat_impl(
        &self,
        lease: &Lease,
        progress: &Progress,
        now: UnixMillis,
        lease_ms: i64,
    ) -> Result<Heartbeat> {
        let cancel: Option<bool> = sqlx::query_scalar(
            "UPDATE jobs SET lease_expires_at = $1, progress_fraction = $2, progress_message = $3, \
             updated_at = $4 WHERE id = $5 AND lease_owner = $6 AND state = 'running' \
             RETURNING cancel_requested",
        )
        .bind(now.saturating_add(lease_ms))
        .bind(progress.fraction.clamp(0.0, 1.0))
        .bind(&progress.message)
        .bind(now)
        .bind(lease.job_id.to_string())
        .bind(&lease.owner)
        .fetch_optional(&self.pool)
        .await?;
        Ok(match cancel {
            None => Heartbeat::Lost,
            Some(true) => Heartbeat::CancelRequested,
            Some(false) => Heartbeat::Extended,
        })
    }

    pub(super) async fn complete_job_impl(
        &self,
        lease: &Lease,
        output: &JobOutput,
        now: UnixMillis,
        chain: &dyn Chain,
    ) -> Result<Job> {
        // Everything proportional to the input is serialised before the write lock is
        // taken, so the lock is held for the statements alone.
        let encoded = Encoded::of(output);
        let mut tx = self.write_tx().await?;
        let fenced = sqlx::query(
            "UPDATE jobs SET state = 'succeeded', progress_fraction = 1, progress_message = 'done', \
             finished_at = $1, updated_at = $1, lease_expires_at = NULL \
             WHERE id = $2 AND lease_owner = $3 AND state = 'running' AND NOT cancel_requested",
        )
        .bind(now)
        .bind(lease.job_id.to_string())
        .bind(&lease.owner)
        .execute(&mut *tx)
        .await?;
        if fenced.rows_affected() == 0 {
            // A cancel that arrived while the job ran wins over its result, however short
            // the job: tell it apart from a lost lease so the worker records the cancel.
            let held: Option<bool> = sqlx::query_scalar(
                "SELECT cancel_requested FROM jobs \
                 WHERE id = $1 AND lease_owner = $2 AND state = 'running'",
            )
            .bind(lease.job_id.to_string())
            .bind(&lease.owner)
            .fetch_optional(&mut *tx)
            .await?;
            if held == Some(true) {
                return Err(StorageError::CancelRequested {
                    job_id: lease.job_id,
                });
            }
        }
        ensure_fenced(&fenced, lease)?;
        let outcome = match output {
            JobOutput::Evaluation(evaluation) => {
                let Encoded::Evaluation(encoded) = &encoded else {
                    unreachable!("encoded as an evaluation")
                };
                insert_evaluation(&mut tx, lease.job_id, evaluation, encoded).await?;
                Outcome::Evaluation
            }
            JobOutput::FileAnalysis {
                file_id,
                state,
                detected_format,
                ..
            } => {
                let updated = sqlx::query(
                    "UPDATE files SET analysis_state = $1, analysis = $2, \
                     detected_format = COALESCE($3, detected_format) WHERE id = $4",
                )
                .bind(state.as_str())
                .bind(match &encoded {
                    Encoded::Analysis(text) => text.as_str(),
                    _ => unreachable!("encoded as an analysis"),
                })
                .bind(detected_format.map(FileFormat::name))
                .bind(file_id.to_string())
                .execute(&mut *tx)
                .await?;
                if updated.rows_affected() != 1 {
                    return Err(StorageError::not_found("file", file_id));
                }
                Outcome::FileAnalysis {
                    file_id: *file_id,
                    state: *state,
                }
            }
            JobOutput::Navigation { navigation } => {
                let navigation_id = match navigation {
                    NavigationOutcome::Computed(new) => {
                        let Encoded::Navigation(encoded) = &encoded else {
                            unreachable!("encoded as a navigation")
                        };
                        insert_navigation(&mut tx, lease.job_id, new, encoded).await?
                    }
                    NavigationOutcome::Reused { navigation_id } => {
                        navigation_exists(&mut tx, *navigation_id).await?;
                        *navigation_id
                    }
                };
                Outcome::Navigation { navigation_id }
            }
        };
        if let Some(failure) = output.failure() {
            let error_text = to_json_text(&JobError {
                message: crate::bounded::prefix(&failure.message, MAX_ERROR_CHARS),
                retryable: false,
            });
            sqlx::query(
                "UPDATE jobs SET state = 'failed', progress_message = 'failed', last_error = $1 \
                 WHERE id = $2",
            )
            .bind(error_text)
            .bind(lease.job_id.to_string())
            .execute(&mut *tx)
            .await?;
        }
        let job = fetch_job(&mut tx, lease.job_id).await?;
        if let Some(campaign_id) = job.campaign_id {
            let committed = Committed::Job { job: &job, outcome };
            insert_follow_ups(&mut tx, chain, committed, campaign_id).await?;
        }
        tx.commit().await?;
        Ok(job)
    }

    pub(super) async fn fail_job_impl(
        &self,
        lease: &Lease,
        error: &JobError,
        retry_at: Option<UnixMillis>,
        now: UnixMillis,
    ) -> Result<Job> {
        // An error message is kept to a prefix and its length: it may quote the input.
        let error_text = to_json_text(&JobError {
            message: crate::bounded::prefix(&error.message, MAX_ERROR_CHARS),
            retryable: error.retryable,
        });
        let mut tx = self.write_tx().await?;
        // A requested cancellation wins over a retry; a retry needs attempts left.
        let updated = sqlx::query(
            "UPDATE jobs SET \
             state = CASE WHEN cancel_requested THEN 'cancelled' \
                          WHEN $1 AND attempts < max_attempts THEN 'queued' \
                          ELSE 'failed' END, \
             run_after = CASE WHEN $1 THEN $2 ELSE run_after END, \
             finished_at = CASE WHEN NOT $1 OR cancel_requested OR attempts >= max_attempts \
                                THEN $3 ELSE NULL END, \
             lease_owner = NULL, lease_expires_at = NULL, last_error = $4, updated_at = $3, \
             progress_message = CASE WHEN $1 AND attempts < max_attempts \
                                     THEN 'waiting to retry' ELSE 'failed' END \
             WHERE id = $5 AND lease_owner = $6 AND state = 'running'",
        )
        .bind(retry_at.is_some())
        .bind(retry_at.unwrap_or(now))
        .bind(now)
        .bind(error_text)
        .bind(lease.job_id.to_string())
        .bind(&lease.owner)
        .execute(&mut *tx)
        .await?;
        finish_fenced(tx, &updated, lease).await
    }

    pub(super) async fn finish_cancelled_impl(
        &self,
        lease: &Lease,
        now: UnixMillis,
    ) -> Result<Job> {
        let mut tx = self.write_tx().await?;
        let updated = sqlx::query(
            "UPDATE jobs SET state = 'cancelled', finished_at = $1, updated_at = $1, \
             lease_expires_at = NULL, progress_message = 'cancelled' \
             WHERE id = $2 AND lease_owner = $3 AND state = 'running'",
        )
        .bind(now)
        .bind(lease.job_id.to_string())
        .bind(&lease.owner)
        .execute(&mut *tx)
        .await?;
        finish_fenced(tx, &updated, lease).await
    }
}

/// Ends a lease holder's write that may have finished its job: fenced (see
/// [`ensure_fenced`]); a decode job that ended for good settles the recordings it leaves
/// pending, in the same transaction.
async fn finish_fenced(
    mut tx: Transaction<'_, Db>,
    updated: &QueryResult,
    lease: &Lease,
) -> Result<Job> {
    ensure_fenced(updated, lease)?;
    let job = fetch_job(&mut tx, lease.job_id).await?;
    if job.kind == JobKind::Decode && job.state.is_terminal() {
        settle_pending_files(&mut tx).await?;
    }
    tx.commit().await?;
    Ok(job)
}

/// Longest job error message kept, in characters.
const MAX_ERROR_CHARS: usize = 4_000;

/// A job's output as the text the database stores.
enum Encoded {
    Evaluation(EncodedEvaluation),
    Analysis(String),
    Navigation(EncodedNavigation),
    Nothing,
}

impl Encoded {
    fn of(output: &JobOutput) -> Self {
        match output {
            JobOutput::Evaluation(evaluation) => {
                Encoded::Evaluation(EncodedEvaluation::of(evaluation))
            }
            JobOutput::FileAnalysis { analysis, .. } => Encoded::Analysis(to_json_text(analysis)),
            JobOutput::Navigation {
                navigation: NavigationOutcome::Computed(new),
                ..
            } => Encoded::Navigation(EncodedNavigation::of(new)),
            JobOutput::Navigation { .. } => Encoded::Nothing,
        }
    }
}

/// The fence of a lease holder's write: the UPDATE matched the running job under this
/// owner, or the lease was lost (expired and taken over) and nothing may be written.
fn ensure_fenced(updated: &QueryResult, lease: &Lease) -> Result<()> {
    if updated.rows_affected() == 1 {
        Ok(())
    } else {
        Err(StorageError::LeaseLost {
            job_id: lease.job_id,
            owner: lease.owner.clone(),
        })
    }
}
