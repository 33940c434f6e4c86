//! What every handler shares.

use crate::service::auth::{AuthFailures, TokenCache};
use crate::service::blobs::BlobStore;
use crate::service::config::HttpConfig;
use crate::service::metrics::Metrics;
use crate::service::storage::Storage;
use crate::service::workflow::Workflow;
use std::sync::Arc;
use tokio::sync::Notify;

#[derive(Clone)]
pub struct AppState(Arc<AppInner>);

pub struct AppInner {
    pub storage: Arc<dyn Storage>,
    pub blobs: BlobStore,
    pub http: HttpConfig,
    /// The job chain, with the attempts given to jobs enqueued through the API.
    pub workflow: Workflow,
    /// Wakes this process's idle workers when a job is enqueued.
    pub wake_workers: Arc<Notify>,
    /// Recently looked-up tokens.
    pub tokens: TokenCache,
    /// Failed authentications per client address.
    pub auth_failures: AuthFailures,
    /// What `/metrics` reports; shared with this process's workers.
    pub metrics: Arc<Metrics>,
}

impl AppState {
    pub fn new(inner: AppInner) -> Self {
        Self(Arc::new(inner))
    }
}

impl std::ops::Deref for AppState {
    type Target = AppInner;

    fn deref(&self) -> &AppInner {
        &self.0
    }
}
