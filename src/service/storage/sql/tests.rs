//! The storage's behaviour against a fresh database: the job queue's guarantees, the net
//! lineage, the evaluation chain. One suite, compiled into each backend (like the rest of
//! `sql/`), so the same tests run on SQLite and on PostgreSQL; a backend that is not
//! configured here (PostgreSQL without a server) skips with a printed reason, or fails
//! where CI requires it (see `postgres::testing`). (The job chain through the SQLite
//! backend is tested in `service::workflow`, with these helpers.)

use super::Store;
use crate::service::storage::{
    AnalysisState, Campaign, ClaimedJob, EvaluateJob, FileFormat, FileKind, FileRecord,
    HeadPosition, HeadingProvenance, HeadingSource, Heartbeat, JobError, JobFilter, JobKind,
    JobOutput, JobState, NetPlacement, NetSelection, NetVersionRecord, NewEvaluation, NewFile,
    NewJob, NewNetVersion, NothingFollows, Progress, Provenance, Storage, StorageError, Trigger,
};
use crate::service::time::{UnixMillis, now_millis};
use crate::survey::EvaluationParams;
use time::OffsetDateTime;
use uuid::Uuid;

/// A migrated fresh database of this backend and what keeps it (a temporary directory, a
/// scratch database), or `None` when the backend is not there to test (said on stderr).
pub(crate) async fn storage() -> Option<(impl Sized, Store)> {
    let (keep, storage) = super::test_storage().await?;
    storage.migrate().await.unwrap();
    Some((keep, storage))
}

pub(crate) fn new_job(key: Option<&str>, request: Option<&str>) -> NewJob {
    NewJob {
        id: Uuid::now_v7(),
        payload: EvaluateJob {
            campaign_id: Uuid::nil(),
            net_version_id: Uuid::nil(),
            protocol_file_id: Uuid::nil(),
            attitude_file_id: None,
            navigation_id: None,
            set_measurement_file_ids: Vec::new(),
            parameters: EvaluationParams::default(),
            trigger: Trigger::User {
                token_name: "test".to_owned(),
            },
        }
        .into(),
        max_attempts: 2,
        idempotency_key: key.map(str::to_owned),
        request_sha256: request.map(str::to_owned),
        campaign_id: None,
        file_id: None,
        created_by: "test".to_owned(),
        created_at: OffsetDateTime::now_utc(),
    }
}

/// The next evaluate job `worker` claims at `now`, if any.
async fn claim(storage: &Store, worker: &str, now: UnixMillis) -> Option<ClaimedJob> {
    storage
        .claim_job(worker, &[JobKind::Evaluate], now, LEASE_MS)
        .await
        .unwrap()
}

/// The seed's 2004 campaign evaluated on its net: a real result to store.
fn seed_evaluation() -> crate::survey::Evaluation {
    use crate::survey::{evaluate, seed_data};
    evaluate(
        &seed_data::august_2004_net(),
        &seed_data::campaign_2004(),
        None,
        &EvaluationParams::default(),
    )
    .unwrap()
}

fn progress(fraction: f64) -> Progress {
    Progress {
        fraction,
        message: "working".to_owned(),
    }
}

pub(crate) const LEASE_MS: i64 = 10_000;

#[tokio::test]
async fn idempotency_key_returns_the_same_job_or_refuses_a_different_request() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let first = storage
        .enqueue_job(&new_job(Some("k1"), Some("aaa")))
        .await
        .unwrap();
    assert!(first.created);
    let again = storage
        .enqueue_job(&new_job(Some("k1"), Some("aaa")))
        .await
        .unwrap();
    assert!(!again.created);
    assert_eq!(again.job.id, first.job.id);
    let different = storage
        .enqueue_job(&new_job(Some("k1"), Some("bbb")))
        .await
        .unwrap_err();
    assert!(matches!(
        different,
        StorageError::IdempotencyMismatch { .. }
    ));
    let jobs = storage
        .list_jobs(&JobFilter {
            after: None,
            limit: 100,
            ..JobFilter::default()
        })
        .await
        .unwrap();
    assert_eq!(jobs.len(), 1);
}

#[tokio::test]
async fn a_claimed_job_is_not_claimed_twice_and_heartbeats_extend_the_lease() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    storage.enqueue_job(&new_job(None, None)).await.unwrap();
    let now = now_millis();
    let claimed = claim(&storage, "w1", now).await.expect("a queued job");
    assert_eq!(claimed.job.state, JobState::Running);
    assert_eq!(claimed.job.attempts, 1);
    assert!(claim(&storage, "w2", now).await.is_none());
    // Renewed before it ran out, the lease outlives its first term.
    let beat = storage
        .heartbeat(&claimed.lease, &progress(0.5), now + LEASE_MS - 1, LEASE_MS)
        .await
        .unwrap();
    assert_eq!(beat, Heartbeat::Extended);
    assert!(claim(&storage, "w2", now + LEASE_MS + 1).await.is_none());
    let job = storage.job(claimed.job.id).await.unwrap();
    assert_eq!(job.progress, progress(0.5));
}

#[tokio::test]
async fn an_expired_lease_is_taken_over_and_the_old_owner_is_fenced_out() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    storage.enqueue_job(&new_job(None, None)).await.unwrap();
    let now = now_millis();
    let dead = claim(&storage, "dead", now).await.unwrap();
    let later = now + LEASE_MS + 1;
    let alive = claim(&storage, "alive", later)
        .await
        .expect("the expired job is taken over");
    assert_eq!(alive.job.id, dead.job.id);
    assert_eq!(alive.job.attempts, 2);
    assert!(
        alive
            .job
            .error
            .as_ref()
            .unwrap()
            .message
            .contains("taken over")
    );

    let output = JobOutput::FileAnalysis {
        file_id: Uuid::now_v7(),
        state: AnalysisState::Valid,
        detected_format: None,
        analysis: Box::new(crate::service::storage::analysis::fixtures::recording(
            0.0, 1.0,
        )),
    };
    assert_eq!(
        storage
            .heartbeat(&dead.lease, &progress(0.9), later, LEASE_MS)
            .await
            .unwrap(),
        Heartbeat::Lost
    );
    let refused = storage
        .complete_job(&dead.lease, &output, later, &NothingFollows)
        .await
        .unwrap_err();
    assert!(matches!(refused, StorageError::LeaseLost { .. }));
    let refused = storage
        .fail_job(
            &dead.lease,
            &JobError {
                message: "x".into(),
                retryable: false,
            },
            None,
            later,
        )
        .await
        .unwrap_err();
    assert!(matches!(refused, StorageError::LeaseLost { .. }));
    assert_eq!(
        storage.job(dead.job.id).await.unwrap().state,
        JobState::Running
    );
}

#[tokio::test]
async fn completion_rolls_back_when_its_output_cannot_be_written() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    storage.enqueue_job(&new_job(None, None)).await.unwrap();
    let claimed = claim(&storage, "w", now_millis()).await.unwrap();
    let missing_file = Uuid::now_v7();
    let output = JobOutput::FileAnalysis {
        file_id: missing_file,
        state: AnalysisState::Valid,
        detected_format: None,
        analysis: Box::new(crate::service::storage::analysis::fixtures::recording(
            0.0, 1.0,
        )),
    };
    let error = storage
        .complete_job(&claimed.lease, &output, now_millis(), &NothingFollows)
        .await
        .unwrap_err();
    assert!(matches!(
        error,
        StorageError::NotFound { entity: "file", .. }
    ));
    // The job is still running under the same lease: nothing half-written.
    let job = storage.job(claimed.job.id).await.unwrap();
    assert_eq!(job.state, JobState::Running);
}

#[tokio::test]
async fn failures_retry_with_backoff_until_attempts_run_out() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    storage.enqueue_job(&new_job(None, None)).await.unwrap();
    let now = now_millis();
    let transient = JobError {
        message: "disk hiccup".into(),
        retryable: true,
    };
    let first = claim(&storage, "w", now).await.unwrap();
    let job = storage
        .fail_job(&first.lease, &transient, Some(now + 2_000), now)
        .await
        .unwrap();
    assert_eq!(job.state, JobState::Queued);
    assert_eq!(job.error.as_ref(), Some(&transient));
    // Not before the backoff has passed.
    assert!(claim(&storage, "w", now + 1_999).await.is_none());
    let second = claim(&storage, "w", now + 2_000).await.unwrap();
    assert_eq!(second.job.attempts, 2);
    // The second of two attempts: even a retryable failure is final.
    let job = storage
        .fail_job(&second.lease, &transient, Some(now + 10_000), now + 2_001)
        .await
        .unwrap();
    assert_eq!(job.state, JobState::Failed);
    assert!(job.finished_at.is_some());
}

#[tokio::test]
async fn an_expired_last_attempt_fails_instead_of_running_again() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let mut job = new_job(None, None);
    job.max_attempts = 1;
    storage.enqueue_job(&job).await.unwrap();
    let now = now_millis();
    claim(&storage, "dead", now).await.unwrap();
    assert!(claim(&storage, "w", now + LEASE_MS + 1).await.is_none());
    let job = storage.job(job.id).await.unwrap();
    assert_eq!(job.state, JobState::Failed);
    assert!(job.error.unwrap().message.contains("lease expired"));
}

#[tokio::test]
async fn cancellation_of_queued_running_and_finished_jobs() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let queued = storage.enqueue_job(&new_job(None, None)).await.unwrap().job;
    let cancelled = storage.cancel_job(queued.id, now_millis()).await.unwrap();
    assert_eq!(cancelled.state, JobState::Cancelled);
    let again = storage
        .cancel_job(queued.id, now_millis())
        .await
        .unwrap_err();
    assert!(matches!(again, StorageError::Conflict(m) if m.contains("already finished")));

    storage.enqueue_job(&new_job(None, None)).await.unwrap();
    let running = claim(&storage, "w", now_millis()).await.unwrap();
    let asked = storage
        .cancel_job(running.job.id, now_millis())
        .await
        .unwrap();
    assert_eq!(asked.state, JobState::Running);
    assert!(asked.cancel_requested);
    let beat = storage
        .heartbeat(&running.lease, &progress(0.1), now_millis(), LEASE_MS)
        .await
        .unwrap();
    assert_eq!(beat, Heartbeat::CancelRequested);
    let done = storage
        .finish_cancelled(&running.lease, now_millis())
        .await
        .unwrap();
    assert_eq!(done.state, JobState::Cancelled);
}

pub(crate) async fn make_lineage(storage: &Store, name: &str) -> NetVersionRecord {
    storage
        .publish_net_version(&first_version(name), &NothingFollows)
        .await
        .unwrap()
        .version
}

/// An empty first version of a new lineage `name`.
fn first_version(name: &str) -> NewNetVersion {
    NewNetVersion {
        id: Uuid::now_v7(),
        placement: NetPlacement::NewLineage {
            name: name.to_owned(),
        },
        name: "April 2004".to_owned(),
        description: String::new(),
        points: Vec::new(),
        point_count: 0,
        points_sha256: "0".repeat(64),
        created_at: OffsetDateTime::now_utc(),
        created_by: "test".to_owned(),
    }
}

pub(crate) async fn make_campaign(storage: &Store, name: &str, net: NetSelection) -> Campaign {
    storage
        .insert_campaign(&Campaign {
            id: Uuid::now_v7(),
            name: name.to_owned(),
            site: "Sedrun".to_owned(),
            description: String::new(),
            head_position: HeadPosition {
                latitude_deg: 46.68,
                longitude_deg: 8.78,
                height_m: 1400.0,
            },
            net,
            navigation: Default::default(),
            navigation_revision: 0,
            created_at: OffsetDateTime::now_utc(),
            created_by: "test".to_owned(),
            archived_at: None,
            archived_by: None,
        })
        .await
        .unwrap()
}

pub(crate) async fn upload_protocol(storage: &Store, campaign: Uuid, sha: &str) -> FileRecord {
    upload(storage, campaign, sha).await.0
}

pub(crate) async fn upload(storage: &Store, campaign: Uuid, sha: &str) -> (FileRecord, bool) {
    storage
        .insert_file(&NewFile {
            id: Uuid::now_v7(),
            campaign_id: campaign,
            kind: FileKind::Protocol,
            filename: Some("protocol.json".into()),
            media_type: "application/json".into(),
            size_bytes: 10,
            sha256: sha.to_owned(),
            detected_format: Some(FileFormat::ProtocolJson),
            analysis_state: AnalysisState::NotApplicable,
            analysis: None,
            uploaded_at: OffsetDateTime::now_utc(),
            uploaded_by: "test".into(),
        })
        .await
        .unwrap()
}

#[tokio::test]
async fn evaluations_form_a_chain_per_campaign() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let net = make_lineage(&storage, "net").await;
    let campaign = make_campaign(&storage, "c", NetSelection::Version(net.summary.id)).await;
    let protocol = upload_protocol(&storage, campaign.id, &"c".repeat(64)).await;
    let result = seed_evaluation();
    let evaluation = |supersedes: Option<Uuid>| NewEvaluation {
        id: Uuid::now_v7(),
        campaign_id: campaign.id,
        provenance: Provenance {
            net_version_id: net.summary.id,
            net_version_name: net.summary.name.clone(),
            protocol_file_id: protocol.id,
            protocol_sha256: protocol.sha256.clone(),
            set_measurement_files: Vec::new(),
            heading: HeadingProvenance {
                source: HeadingSource::Protocol,
                file_id: None,
                sha256: "d".repeat(64),
            },
            navigation: None,
            parameters: EvaluationParams::default(),
            software_version: "test".into(),
            trigger: Trigger::User {
                token_name: "t".into(),
            },
            supersedes_evaluation_id: supersedes,
        },
        result: result.clone(),
        changes: None,
        navigation_report: None,
        created_at: OffsetDateTime::now_utc(),
    };
    let mut ids = Vec::new();
    for _ in 0..2 {
        storage.enqueue_job(&new_job(None, None)).await.unwrap();
        let claimed = claim(&storage, "w", now_millis()).await.unwrap();
        let stale = evaluation(Some(Uuid::now_v7()));
        let error = storage
            .complete_job(
                &claimed.lease,
                &JobOutput::Evaluation(Box::new(stale)),
                now_millis(),
                &NothingFollows,
            )
            .await
            .unwrap_err();
        assert!(matches!(error, StorageError::StaleSupersedes { .. }));
        let fresh = evaluation(ids.last().copied());
        ids.push(fresh.id);
        let job = storage
            .complete_job(
                &claimed.lease,
                &JobOutput::Evaluation(Box::new(fresh)),
                now_millis(),
                &NothingFollows,
            )
            .await
            .unwrap();
        assert_eq!(job.state, JobState::Succeeded);
        assert_eq!(job.evaluation_id, ids.last().copied());
    }
    let all = storage.list_evaluations(campaign.id).await.unwrap();
    assert_eq!(all.iter().map(|e| e.sequence).collect::<Vec<_>>(), [1, 2]);
    assert_eq!(all[0].superseded_by_id, Some(ids[1]));
    assert_eq!(all[1].provenance.supersedes_evaluation_id, Some(ids[0]));
    let newest = storage
        .newest_evaluation(campaign.id)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(newest.id, ids[1]);
}

/// Workers claiming side by side (several machines' on PostgreSQL, with `SKIP LOCKED`)
/// take every job exactly once.
#[tokio::test]
async fn concurrent_claims_take_each_job_exactly_once() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    const JOBS: usize = 24;
    let mut enqueued = std::collections::HashSet::new();
    for _ in 0..JOBS {
        enqueued.insert(
            storage
                .enqueue_job(&new_job(None, None))
                .await
                .unwrap()
                .job
                .id,
        );
    }
    let now = now_millis();
    let mut workers = tokio::task::JoinSet::new();
    for w in 0..4 {
        let storage = storage.clone();
        workers.spawn(async move {
            let mut taken = Vec::new();
            while let Some(claimed) = claim(&storage, &format!("w{w}"), now).await {
                taken.push(claimed.job.id);
            }
            taken
        });
    }
    let mut claimed = Vec::new();
    while let Some(taken) = workers.join_next().await {
        claimed.extend(taken.unwrap());
    }
    assert_eq!(
        claimed.len(),
        JOBS,
        "a job was claimed twice, or one not at all"
    );
    assert_eq!(
        claimed
            .into_iter()
            .collect::<std::collections::HashSet<_>>(),
        enqueued
    );
}

/// Where the backend announces new jobs (PostgreSQL's LISTEN/NOTIFY), a job enqueued
/// through any connection wakes the listening workers; SQLite has no such announcement
/// (other processes' workers find jobs by their poll).
#[tokio::test]
async fn an_enqueued_job_wakes_the_listening_workers() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let wake = std::sync::Arc::new(tokio::sync::Notify::new());
    let Some(_listener) = storage.job_wakeups(wake.clone()) else {
        return;
    };
    // The listener subscribes in the background: announce until it has heard one, as a
    // job enqueued before it listened is the poll's to find.
    let mut heard = false;
    for _ in 0..50 {
        let woken = wake.notified();
        tokio::pin!(woken);
        woken.as_mut().enable();
        storage.enqueue_job(&new_job(None, None)).await.unwrap();
        if tokio::time::timeout(std::time::Duration::from_millis(200), woken)
            .await
            .is_ok()
        {
            heard = true;
            break;
        }
    }
    assert!(heard, "no wake-up within 10 s of enqueuing");
}

/// A name taken already is a conflict, not a database error, on every backend.
#[tokio::test]
async fn a_taken_name_is_a_conflict() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    let net = make_lineage(&storage, "net").await;
    let again = storage
        .publish_net_version(&first_version("net"), &NothingFollows)
        .await
        .unwrap_err();
    assert!(matches!(again, StorageError::Conflict(_)), "{again:?}");
    let campaign = make_campaign(&storage, "c", NetSelection::Version(net.summary.id)).await;
    let twin = storage
        .insert_campaign(&Campaign {
            id: Uuid::now_v7(),
            ..campaign
        })
        .await
        .unwrap_err();
    assert!(matches!(twin, StorageError::Conflict(_)), "{twin:?}");
    assert!(twin.is_permanent());
}

/// A backup is a copy of the database (SQLite), or a refusal that names the tool that
/// makes one (PostgreSQL: pg_dump).
#[tokio::test]
async fn a_backup_is_a_copy_or_points_to_pg_dump() {
    let Some((_db, storage)) = storage().await else {
        return;
    };
    make_lineage(&storage, "net").await;
    let dir = tempfile::tempdir().unwrap();
    let copy = dir.path().join("copy");
    match storage.backup_into(&copy).await {
        Ok(()) => assert!(copy.metadata().unwrap().len() > 0),
        Err(StorageError::Unsupported(message)) => {
            assert!(message.contains("pg_dump"), "{message}");
            assert!(!copy.exists());
        }
        Err(e) => panic!("{e:?}"),
    }
}
