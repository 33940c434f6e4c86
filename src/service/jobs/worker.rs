//! Workers: claim a job, run its handler while heartbeating, and record the outcome.
//!
//! A worker holds a lease on the job it runs and renews it with every heartbeat. If the
//! worker dies, the lease runs out and another worker takes the job over; the dead
//! worker's result, should it ever arrive, is refused because completion is fenced by the
//! lease. A heartbeat also carries the job's progress and brings back a cancellation
//! request, on which the worker drops the attempt and marks the job cancelled. Progress is
//! also written as soon as it changes (throttled), and a result is recorded only if no
//! cancel was requested meanwhile, so a short job is cancellable too.

use super::handler::{JobFailure, JobHandlers, JobProgress};
use crate::service::config::WorkerConfig;
use crate::service::metrics::Metrics;
use crate::service::storage::JobState;
use crate::service::storage::{ClaimedJob, Heartbeat, JobError, Storage, StorageError};
use crate::service::time::{after, now_millis};
use crate::service::workflow::Workflow;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Notify;
use tokio::task::JoinSet;
use tokio_util::sync::CancellationToken;
use tracing::{Instrument, error, info, info_span, warn};

/// How many times a completion refused as stale is brought up to date and retried.
const STALE_REFRESHES: usize = 5;

/// The shortest interval between two progress writes of a job (each is one small UPDATE
/// that also brings back a cancellation request).
const PROGRESS_INTERVAL: Duration = Duration::from_millis(200);

/// A set of workers running in this process.
pub struct WorkerPool {
    tasks: JoinSet<()>,
    shutdown: CancellationToken,
    /// Forwards the database's announcements of new jobs (from any process) to `wake`,
    /// where the backend has them; ends with the pool.
    _wakeups: Option<tokio_util::task::AbortOnDropHandle<()>>,
}

impl WorkerPool {
    /// Starts `config.workers` workers named `<name>-<n>`. `wake` is notified when this
    /// process enqueues jobs, and, on a backend that announces them (PostgreSQL), when any
    /// process does, so idle workers start at once instead of at the next poll.
    pub fn spawn(
        name: &str,
        storage: Arc<dyn Storage>,
        handlers: JobHandlers,
        config: WorkerConfig,
        wake: Arc<Notify>,
        metrics: Arc<Metrics>,
    ) -> Self {
        let shutdown = CancellationToken::new();
        let wakeups = (config.workers > 0)
            .then(|| storage.job_wakeups(wake.clone()))
            .flatten();
        let mut tasks = JoinSet::new();
        for n in 0..config.workers {
            let worker = Worker {
                name: format!("{name}-{n}"),
                storage: storage.clone(),
                handlers: handlers.clone(),
                workflow: Workflow::new(config.max_attempts),
                config: config.clone(),
                wake: wake.clone(),
                shutdown: shutdown.clone(),
                metrics: metrics.clone(),
            };
            let span = info_span!("worker", name = %worker.name);
            tasks.spawn(worker.run().instrument(span));
        }
        Self {
            tasks,
            shutdown,
            _wakeups: wakeups,
        }
    }

    /// Stops claiming jobs, lets the running ones finish, and waits for the workers.
    pub async fn shutdown(mut self) {
        self.shutdown.cancel();
        while let Some(joined) = self.tasks.join_next().await {
            if let Err(e) = joined {
                error!("a worker task ended abnormally: {e}");
            }
        }
    }
}

struct Worker {
    name: String,
    storage: Arc<dyn Storage>,
    handlers: JobHandlers,
    /// Decides the jobs that follow a completed one.
    workflow: Workflow,
    config: WorkerConfig,
    wake: Arc<Notify>,
    shutdown: CancellationToken,
    metrics: Arc<Metrics>,
}

fn lease_ms(config: &WorkerConfig) -> i64 {
    i64::try_from(config.lease().as_millis()).unwrap_or(i64::MAX)
}

impl Worker {
    async fn run(self) {
        let kinds = self.handlers.kinds();
        let lease_ms = lease_ms(&self.config);
        while !self.shutdown.is_cancelled() {
            // Register for a wake-up before looking, so a job enqueued in between is not
            // missed until the next poll.
            let woken = self.wake.notified();
            tokio::pin!(woken);
            woken.as_mut().enable();
            match self
                .storage
                .claim_job(&self.name, &kinds, now_millis(), lease_ms)
                .await
            {
                Ok(Some(claimed)) => {
                    let span = info_span!("job", id = %claimed.job.id, kind = %claimed.job.kind,
                        attempt = claimed.job.attempts);
                    self.run_claimed(claimed).instrument(span).await;
                }
                Ok(None) => {
                    tokio::select! {
                        _ = woken => {}
                        _ = tokio::time::sleep(self.config.poll()) => {}
                        _ = self.shutdown.cancelled() => {}
                    }
                }
                Err(e) => {
                    warn!("claiming a job failed: {e}");
                    tokio::select! {
                        _ = tokio::time::sleep(self.config.poll()) => {}
                        _ = self.shutdown.cancelled() => {}
                    }
                }
            }
        }
    }

    async fn run_claimed(&self, claimed: ClaimedJob) {
        let ClaimedJob { lease, job } = claimed;
        let Some(handler) = self.handlers.get(job.kind).cloned() else {
            // Claimed only kinds we handle; reaching this is a bug, so give the job back.
            error!("no handler for job kind {}", job.kind);
            let error = JobError {
                message: format!("worker {} has no handler for {}", self.name, job.kind),
                retryable: true,
            };
            let retry = after(now_millis(), self.config.retry_delay(1));
            if let Err(e) = self
                .storage
                .fail_job(&lease, &error, Some(retry), now_millis())
                .await
            {
                warn!("returning the job failed: {e}");
            }
            return;
        };
        info!("started");
        let started = std::time::Instant::now();
        let (progress, mut progress_rx) = JobProgress::new();
        let lease_ms = lease_ms(&self.config);

        enum Ended {
            Finished(Result<crate::service::storage::JobOutput, JobFailure>),
            CancelRequested,
            LeaseLost,
        }
        let ended = {
            let work = handler.run(&job, &progress);
            tokio::pin!(work);
            let mut beat = tokio::time::interval(self.config.heartbeat());
            beat.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            beat.tick().await; // The first tick is immediate; the claim just set the lease.
            // Progress is written when it changes, at most every PROGRESS_INTERVAL, so a
            // job of a second shows its steps and learns of a cancel while it runs; the
            // heartbeat writes it besides when nothing changes.
            let mut last_write = tokio::time::Instant::now();
            let mut unwritten = false;
            let mut progress_open = true;
            loop {
                let write_at = last_write + PROGRESS_INTERVAL;
                let write = tokio::select! {
                    result = &mut work => break Ended::Finished(result),
                    _ = beat.tick() => true,
                    changed = progress_rx.changed(), if progress_open && !unwritten => {
                        match changed {
                            Ok(()) => {
                                unwritten = true;
                                tokio::time::Instant::now() >= write_at
                            }
                            Err(_) => {
                                progress_open = false;
                                false
                            }
                        }
                    }
                    _ = tokio::time::sleep_until(write_at), if unwritten => true,
                };
                if !write {
                    continue;
                }
                let current = progress_rx.borrow_and_update().clone();
                unwritten = false;
                last_write = tokio::time::Instant::now();
                match self
                    .storage
                    .heartbeat(&lease, &current, now_millis(), lease_ms)
                    .await
                {
                    Ok(Heartbeat::Extended) => {}
                    Ok(Heartbeat::CancelRequested) => {
                        progress.cancel();
                        break Ended::CancelRequested;
                    }
                    Ok(Heartbeat::Lost) => {
                        // Another worker runs the job now: this computation stops at its
                        // next check rather than run to the end beside it.
                        progress.cancel();
                        break Ended::LeaseLost;
                    }
                    // The lease still runs; the next heartbeat may get through.
                    Err(e) => warn!("heartbeat failed: {e}"),
                }
            }
        };

        match ended {
            Ended::Finished(Ok(output)) => self.complete(&*handler, &job, &lease, output).await,
            Ended::Finished(Err(failure)) => {
                let (retryable, message) = match &failure {
                    JobFailure::Permanent(m) => (false, m.clone()),
                    JobFailure::Transient(m) => (true, m.clone()),
                };
                let attempt = u32::try_from(job.attempts).unwrap_or(u32::MAX);
                let retry_at =
                    retryable.then(|| after(now_millis(), self.config.retry_delay(attempt)));
                let error = JobError { message, retryable };
                match self
                    .storage
                    .fail_job(&lease, &error, retry_at, now_millis())
                    .await
                {
                    Ok(job) => warn!(state = job.state.as_str(), "attempt failed: {failure}"),
                    Err(e) => warn!("recording the failure ({failure}) failed: {e}"),
                }
            }
            Ended::CancelRequested => {
                match self.storage.finish_cancelled(&lease, now_millis()).await {
                    Ok(_) => info!("cancelled"),
                    Err(e) => warn!("recording the cancellation failed: {e}"),
                }
            }
            Ended::LeaseLost => {
                warn!("lost the lease (taken over or finished elsewhere); result discarded")
            }
        }
        // How the attempt ended, as the database now has it (a failed attempt that will be
        // retried is queued again; one still running belongs to another worker).
        let outcome = match self.storage.job(job.id).await.map(|j| j.state) {
            Ok(JobState::Queued) => "retried",
            Ok(JobState::Running) => "lost",
            Ok(state) => state.as_str(),
            Err(_) => "unknown",
        };
        self.metrics.job_ended(job.kind, outcome, started.elapsed());
    }

    async fn complete(
        &self,
        handler: &dyn super::JobHandler,
        job: &crate::service::storage::Job,
        lease: &crate::service::storage::Lease,
        mut output: crate::service::storage::JobOutput,
    ) {
        for _ in 0..=STALE_REFRESHES {
            match self
                .storage
                .complete_job(lease, &output, now_millis(), &self.workflow)
                .await
            {
                Ok(_) => {
                    info!("succeeded");
                    return;
                }
                Err(StorageError::StaleSupersedes { .. }) => {
                    match handler.refresh(job, output).await {
                        Ok(refreshed) => output = refreshed,
                        Err(failure) => {
                            let error = JobError {
                                message: failure.to_string(),
                                retryable: true,
                            };
                            let attempt = u32::try_from(job.attempts).unwrap_or(u32::MAX);
                            let retry = after(now_millis(), self.config.retry_delay(attempt));
                            if let Err(e) = self
                                .storage
                                .fail_job(lease, &error, Some(retry), now_millis())
                                .await
                            {
                                warn!("recording the failure failed: {e}");
                            }
                            return;
                        }
                    }
                }
                Err(StorageError::LeaseLost { .. }) => {
                    warn!("completion refused: the lease was taken over; result discarded");
                    return;
                }
                Err(StorageError::CancelRequested { .. }) => {
                    match self.storage.finish_cancelled(lease, now_millis()).await {
                        Ok(_) => info!("cancelled as it finished; result discarded"),
                        Err(e) => warn!("recording the cancellation failed: {e}"),
                    }
                    return;
                }
                Err(e) => {
                    // Released at once rather than left to the lease: retried after the
                    // backoff if the database may answer then, failed for good if the same
                    // write would fail again (a constraint, an unreadable record).
                    error!("recording the result failed: {e}");
                    let retryable = !e.is_permanent();
                    let error = JobError {
                        message: format!("recording the result failed: {e}"),
                        retryable,
                    };
                    let attempt = u32::try_from(job.attempts).unwrap_or(u32::MAX);
                    let retry =
                        retryable.then(|| after(now_millis(), self.config.retry_delay(attempt)));
                    if let Err(e) = self
                        .storage
                        .fail_job(lease, &error, retry, now_millis())
                        .await
                    {
                        // The lease runs out and another worker redoes the job.
                        warn!("releasing the job failed too: {e}");
                    }
                    return;
                }
            }
        }
        let error = JobError {
            message: "other evaluations of the campaign kept being recorded first".to_owned(),
            retryable: true,
        };
        let retry = after(now_millis(), Duration::from_secs(1));
        if let Err(e) = self
            .storage
            .fail_job(lease, &error, Some(retry), now_millis())
            .await
        {
            warn!("recording the failure failed: {e}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::config::StorageConfig;
    use crate::service::jobs::{JobHandler, JobKind, JobState};
    use crate::service::storage::{AnalysisState, Job, JobOutput};
    use async_trait::async_trait;
    use uuid::Uuid;

    /// Reports one step at once, then waits for the test to let it finish: a job far
    /// shorter than a heartbeat, whose timing the test controls.
    struct OneStep {
        release: Arc<Notify>,
    }

    #[async_trait]
    impl JobHandler for OneStep {
        fn kind(&self) -> JobKind {
            JobKind::Decode
        }
        async fn run(&self, _job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
            progress.report(0.5, "halfway");
            self.release.notified().await;
            Ok(JobOutput::FileAnalysis {
                file_id: Uuid::now_v7(),
                state: AnalysisState::Valid,
                detected_format: None,
                analysis: Box::new(crate::service::storage::analysis::fixtures::recording(
                    0.0, 1.0,
                )),
            })
        }
    }

    #[tokio::test]
    async fn a_short_job_shows_its_progress_and_a_cancel_wins_over_its_result() {
        let dir = tempfile::tempdir().unwrap();
        let storage = crate::service::storage::connect(&StorageConfig::in_dir(dir.path()))
            .await
            .unwrap();
        storage.migrate().await.unwrap();
        let mut job = crate::service::storage::sqlite::tests::new_job(None, None);
        job.payload = crate::service::storage::DecodeJob {
            file_id: Uuid::now_v7(),
            format: None,
        }
        .into();
        job.max_attempts = 1;
        let id = job.id;
        storage.enqueue_job(&job).await.unwrap();
        let release = Arc::new(Notify::new());
        let config = WorkerConfig {
            workers: 1,
            // A heartbeat far beyond the test: only a change of progress writes it.
            lease_secs: 600.0,
            heartbeat_secs: 300.0,
            poll_secs: 0.05,
            max_attempts: 1,
            retry_base_secs: 0.1,
            retry_max_secs: 1.0,
        };
        let pool = WorkerPool::spawn(
            "test",
            storage.clone(),
            JobHandlers::new().with(Arc::new(OneStep {
                release: release.clone(),
            })),
            config,
            Arc::new(Notify::new()),
            Arc::new(Metrics::new()),
        );

        let job = wait_for(&*storage, id, |j| j.progress.message == "halfway").await;
        assert_eq!(job.state, JobState::Running);
        assert_eq!(job.progress.fraction, 0.5);

        let asked = storage.cancel_job(id, now_millis()).await.unwrap();
        assert!(asked.cancel_requested);
        release.notify_one();
        let job = wait_for(&*storage, id, |j| j.state != JobState::Running).await;
        assert_eq!(job.state, JobState::Cancelled, "{job:?}");
        assert_eq!(job.progress.message, "cancelled");
        pool.shutdown().await;
    }

    async fn wait_for(storage: &dyn Storage, id: Uuid, done: impl Fn(&Job) -> bool) -> Job {
        for _ in 0..1_000 {
            let job = storage.job(id).await.unwrap();
            if done(&job) {
                return job;
            }
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
        panic!("job {id} did not get there: {:?}", storage.job(id).await);
    }
}
