//! Workers: claim a job, run its handler while heartbeating, and record the outcome.
//!
//! A worker holds a lease on the job it runs and renews it with every heartbeat. If the
//! worker dies, the lease runs out and another worker takes the job over; the dead
//! worker's result, should it ever arrive, is refused because completion is fenced by the
//! lease. A heartbeat also carries the job's progress and brings back a cancellation
//! request, on which the worker drops the attempt and marks the job cancelled.

use super::handler::{JobFailure, JobHandlers, JobProgress};
use crate::service::config::WorkerConfig;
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

/// A set of workers running in this process.
pub struct WorkerPool {
    tasks: JoinSet<()>,
    shutdown: CancellationToken,
}

impl WorkerPool {
    /// Starts `config.workers` workers named `<name>-<n>`. `wake` is notified when this
    /// process enqueues jobs, so idle workers start at once instead of at the next poll.
    pub fn spawn(
        name: &str,
        storage: Arc<dyn Storage>,
        handlers: JobHandlers,
        config: WorkerConfig,
        wake: Arc<Notify>,
    ) -> Self {
        let shutdown = CancellationToken::new();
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
            };
            let span = info_span!("worker", name = %worker.name);
            tasks.spawn(worker.run().instrument(span));
        }
        Self { tasks, shutdown }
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
        let (progress, progress_rx) = JobProgress::new();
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
            loop {
                tokio::select! {
                    result = &mut work => break Ended::Finished(result),
                    _ = beat.tick() => {
                        let current = progress_rx.borrow().clone();
                        match self.storage.heartbeat(&lease, &current, now_millis(), lease_ms).await {
                            Ok(Heartbeat::Extended) => {}
                            Ok(Heartbeat::CancelRequested) => {
                                progress.cancel();
                                break Ended::CancelRequested;
                            }
                            Ok(Heartbeat::Lost) => {
                                // Another worker runs the job now: this computation stops
                                // at its next check rather than run to the end beside it.
                                progress.cancel();
                                break Ended::LeaseLost;
                            }
                            // The lease still runs; the next heartbeat may get through.
                            Err(e) => warn!("heartbeat failed: {e}"),
                        }
                    }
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
