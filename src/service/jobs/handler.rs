//! What a job kind does: a [`JobHandler`] turns a claimed job into the output that is
//! committed with its completion.

use super::JobKind;
use crate::service::storage::{Job, JobOutput, Progress, StorageError};
use async_trait::async_trait;
use std::collections::HashMap;
use std::sync::Arc;
use tokio::sync::watch;
use tokio_util::sync::CancellationToken;

/// Why an attempt failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum JobFailure {
    /// The input is wrong (a protocol naming a point the net lacks, a corrupt file): the
    /// same attempt would fail again, so the job fails at once with this message.
    #[error("{0}")]
    Permanent(String),
    /// Something outside the input failed (I/O, the database): retried with backoff.
    #[error("{0}")]
    Transient(String),
}

impl JobFailure {
    pub fn transient(error: impl std::fmt::Display) -> Self {
        JobFailure::Transient(error.to_string())
    }

    /// A storage error as a failure: what a retry cannot change (a missing or unreadable
    /// record, a violated constraint) fails the job at once; a busy, locked, full or
    /// unreachable database is retried.
    pub fn storage(error: StorageError) -> Self {
        if error.is_permanent() {
            JobFailure::Permanent(error.to_string())
        } else {
            JobFailure::Transient(error.to_string())
        }
    }

    /// Reading a stored blob failed: a missing blob does not come back by itself (it is
    /// permanent); any other I/O error may pass.
    pub fn blob_read(sha256: &str, error: &std::io::Error) -> Self {
        let message = format!("reading blob {sha256}: {error}");
        if error.kind() == std::io::ErrorKind::NotFound {
            JobFailure::Permanent(message)
        } else {
            JobFailure::Transient(message)
        }
    }

    /// Getting a stored blob onto this machine failed (with an object store: downloading
    /// it into the cache): a blob that is missing, or whose bytes are not what its address
    /// says, does not come back by itself (permanent); an object store that does not
    /// answer, or any other I/O error, may pass.
    pub fn blob_fetch(sha256: &str, error: &crate::service::blobs::BlobError) -> Self {
        use std::io::ErrorKind;
        let message = format!("getting blob {sha256}: {error}");
        match error {
            crate::service::blobs::BlobError::Io(e)
                if matches!(
                    e.kind(),
                    ErrorKind::NotFound | ErrorKind::InvalidInput | ErrorKind::InvalidData
                ) =>
            {
                JobFailure::Permanent(message)
            }
            _ => JobFailure::Transient(message),
        }
    }

    /// The same failure, its message prefixed with the step of the chain that failed
    /// (`decode`, `navigate`, `evaluate`).
    pub fn in_step(self, step: &str) -> Self {
        match self {
            JobFailure::Permanent(m) => JobFailure::Permanent(format!("{step}: {m}")),
            JobFailure::Transient(m) => JobFailure::Transient(format!("{step}: {m}")),
        }
    }
}

/// The handle a running job reports progress through and learns of cancellation from. The
/// worker sends the latest progress with each heartbeat.
#[derive(Debug, Clone)]
pub struct JobProgress {
    progress: Arc<watch::Sender<Progress>>,
    cancelled: CancellationToken,
}

impl JobProgress {
    /// A new handle and the receiving end of its progress (a worker sends it with its
    /// heartbeats; a caller running a handler directly may ignore it).
    pub fn new() -> (Self, watch::Receiver<Progress>) {
        let (sender, receiver) = watch::channel(Progress {
            fraction: 0.0,
            message: "started".to_owned(),
        });
        (
            Self {
                progress: Arc::new(sender),
                cancelled: CancellationToken::new(),
            },
            receiver,
        )
    }

    /// Records how far the job is (0 to 1) and what it is doing.
    pub fn report(&self, fraction: f64, message: impl Into<String>) {
        self.progress.send_replace(Progress {
            fraction: fraction.clamp(0.0, 1.0),
            message: message.into(),
        });
    }

    /// Whether the job was asked to stop; long computations check this between steps.
    pub fn is_cancelled(&self) -> bool {
        self.cancelled.is_cancelled()
    }

    /// Asks the job's computation to stop at its next check (cancellation requested, or
    /// the lease lost to another worker).
    pub(super) fn cancel(&self) {
        self.cancelled.cancel();
    }
}

#[async_trait]
pub trait JobHandler: Send + Sync + 'static {
    fn kind(&self) -> JobKind;

    /// Does the work of one attempt. Must not write results itself: the returned output is
    /// committed together with the job's completion, only if the lease still holds.
    async fn run(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure>;

    /// Called when the output could not be committed because what it was computed against
    /// changed meanwhile (another evaluation of the same campaign was recorded): returns
    /// the output brought up to date. By default the attempt fails and is retried.
    async fn refresh(&self, _job: &Job, _output: JobOutput) -> Result<JobOutput, JobFailure> {
        Err(JobFailure::Transient(
            "the job's output went stale before it could be recorded".to_owned(),
        ))
    }
}

/// The handlers a worker runs, one per kind.
#[derive(Clone, Default)]
pub struct JobHandlers {
    by_kind: HashMap<JobKind, Arc<dyn JobHandler>>,
}

impl JobHandlers {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn with(mut self, handler: Arc<dyn JobHandler>) -> Self {
        self.by_kind.insert(handler.kind(), handler);
        self
    }

    pub fn get(&self, kind: JobKind) -> Option<&Arc<dyn JobHandler>> {
        self.by_kind.get(&kind)
    }

    /// The kinds these handlers can run, in a stable order.
    pub fn kinds(&self) -> Vec<JobKind> {
        let mut kinds: Vec<JobKind> = self.by_kind.keys().copied().collect();
        kinds.sort_by_key(|k| k.as_str());
        kinds
    }
}
