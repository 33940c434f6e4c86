//! Start-up: one [`Application::build`] that opens and migrates the database, opens the blob
//! store, starts the in-process workers and binds the listener, so `serve` and the
//! integration tests start exactly the same thing.

use super::auth::{AuthFailures, ensure_initial_admin};
use super::blobs::{BlobStore, STALE_TEMP_AGE, ServeLock};
use super::config::{HttpConfig, StorageConfig, WorkerConfig};
use super::http::{self, AppInner, AppState};
use super::jobs::{DecodeHandler, EvaluateHandler, JobHandlers, NavigateHandler, WorkerPool};
use super::storage::{self, Storage};
use super::workflow::Workflow;
use anyhow::Context;
use axum::extract::ConnectInfo;
use hyper_util::rt::{TokioIo, TokioTimer};
use hyper_util::server::graceful::GracefulShutdown;
use hyper_util::service::TowerToHyperService;
use std::future::Future;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;
use tokio::net::TcpListener;
use tokio::sync::{Notify, Semaphore};
use tokio_util::task::AbortOnDropHandle;
use tower::ServiceExt;

/// Everything `serve` needs.
#[derive(Debug, Clone)]
pub struct ServeConfig {
    pub storage: StorageConfig,
    pub http: HttpConfig,
    pub workers: WorkerConfig,
}

/// The handlers of every job kind this build runs.
pub fn standard_handlers(storage: Arc<dyn Storage>, blobs: BlobStore) -> JobHandlers {
    JobHandlers::new()
        .with(Arc::new(EvaluateHandler::new(
            storage.clone(),
            blobs.clone(),
        )))
        .with(Arc::new(DecodeHandler::new(storage.clone(), blobs.clone())))
        .with(Arc::new(NavigateHandler::new(storage, blobs)))
}

/// Opens the database (migrating it) and the blob store of a configuration.
pub async fn open_stores(config: &StorageConfig) -> anyhow::Result<(Arc<dyn Storage>, BlobStore)> {
    std::fs::create_dir_all(config.data_dir()).with_context(|| {
        format!(
            "creating the data directory {}",
            config.data_dir().display()
        )
    })?;
    let storage = storage::connect(config).await?;
    storage.migrate().await.context("migrating the database")?;
    let blobs = open_blob_store(config).await?;
    match blobs.object_store_url() {
        Some(url) => tracing::info!(
            "files in the object store {url}, cached in {}",
            blobs.root().display()
        ),
        None => tracing::info!("files in {}", blobs.root().display()),
    }
    Ok((storage, blobs))
}

/// Opens the blob store of a configuration: its directory, or the object store it names
/// with its cache in that directory.
pub async fn open_blob_store(config: &StorageConfig) -> anyhow::Result<BlobStore> {
    Ok(match &config.blob_store {
        None => BlobStore::open(config.blob_dir())
            .with_context(|| format!("opening the blob store {}", config.blob_dir().display()))?,
        Some(url) => BlobStore::open_object_store(url, config.blob_dir(), config.blob_cache_bytes)
            .await
            .with_context(|| {
                format!(
                    "opening the blob store {url} (its cache in {})",
                    config.blob_dir().display()
                )
            })?,
    })
}

/// A built, bound, not yet serving application.
pub struct Application {
    listener: TcpListener,
    address: SocketAddr,
    state: AppState,
    workers: WorkerPool,
    initial_admin_token: Option<String>,
    max_connections: usize,
    /// The periodic sweep of stale temporaries; ends with the application.
    sweeper: AbortOnDropHandle<()>,
    _serve_lock: ServeLock,
}

/// Descriptors kept free of connections: the database's, the blob store's, the job
/// computations' files, the listener, logs.
const RESERVED_DESCRIPTORS: u64 = 256;
/// How often temporaries untouched for [`STALE_TEMP_AGE`] are removed while serving.
const SWEEP_EVERY: Duration = Duration::from_secs(600);

/// Raises the soft limit of open file descriptors to the hard limit (the default soft
/// limit of 1024 is far below what a server with a thousand connections needs) and
/// returns the limit in force, `None` where it cannot be read.
fn raise_descriptor_limit() -> Option<u64> {
    use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
    let limit = getrlimit(Resource::Nofile);
    if let Some(hard) = limit.maximum
        && limit.current.is_some_and(|soft| soft < hard)
    {
        let raised = Rlimit {
            current: Some(hard),
            maximum: Some(hard),
        };
        if let Err(e) = setrlimit(Resource::Nofile, raised) {
            tracing::warn!("cannot raise the open-file limit to {hard}: {e}");
        }
    }
    getrlimit(Resource::Nofile).current
}

/// The connection cap in force: the configured one, held below the descriptor limit
/// (a connection with an upload in progress holds two descriptors).
fn connection_cap(configured: usize) -> usize {
    let Some(limit) = raise_descriptor_limit() else {
        return configured;
    };
    let fitting = usize::try_from(limit.saturating_sub(RESERVED_DESCRIPTORS) / 2)
        .unwrap_or(usize::MAX)
        .max(1);
    if fitting < configured {
        tracing::warn!(
            "--max-connections {configured} lowered to {fitting}: the open-file limit is {limit}"
        );
    }
    configured.min(fitting)
}

/// A crash's leftovers, before anything is served: when this `serve` is alone with the
/// blob store, every temporary (no upload is in progress) and every blob no record
/// references (committed by an upload that crashed before its record); otherwise only
/// stale temporaries. Then every pending recording without a job gets its decode job.
async fn recover(
    storage: &Arc<dyn Storage>,
    blobs: &BlobStore,
    max_attempts: u32,
) -> anyhow::Result<ServeLock> {
    let lock = blobs.claim().context("locking the blob store")?;
    if lock.alone {
        let temporaries = blobs
            .remove_temporaries(None)
            .await
            .context("removing upload temporaries")?;
        let referenced = storage.referenced_blobs().await?;
        let orphans = blobs
            .collect_unreferenced(&referenced)
            .await
            .context("removing unreferenced blobs")?;
        if temporaries + orphans > 0 {
            tracing::info!(
                "removed {temporaries} upload temporaries and {orphans} unreferenced blobs \
                 left by an earlier crash"
            );
        }
        lock.share().context("sharing the blob store")?;
    } else {
        let stale = blobs
            .remove_temporaries(Some(STALE_TEMP_AGE))
            .await
            .context("removing stale upload temporaries")?;
        if stale > 0 {
            tracing::info!("removed {stale} stale upload temporaries");
        }
    }
    let reconciled = storage
        .reconcile_uploads(&Workflow::new(max_attempts))
        .await?;
    if reconciled != Default::default() {
        tracing::info!(
            "pending recordings: {} decode jobs enqueued, {} settled as invalid",
            reconciled.decode_jobs_enqueued,
            reconciled.files_settled
        );
    }
    Ok(lock)
}

impl Application {
    pub async fn build(config: ServeConfig) -> anyhow::Result<Self> {
        config
            .workers
            .validate()
            .map_err(anyhow::Error::msg)
            .context("worker settings")?;
        config
            .http
            .validate()
            .map_err(anyhow::Error::msg)
            .context("HTTP settings")?;
        let (storage, blobs) = open_stores(&config.storage).await?;
        let serve_lock = recover(&storage, &blobs, config.workers.max_attempts).await?;
        let initial_admin_token = ensure_initial_admin(&storage).await?;
        let wake = Arc::new(Notify::new());
        let metrics = Arc::new(crate::service::metrics::Metrics::new());
        let workers = WorkerPool::spawn(
            "serve",
            storage.clone(),
            standard_handlers(storage.clone(), blobs.clone()),
            config.workers.clone(),
            wake.clone(),
            metrics.clone(),
        );
        let listener = TcpListener::bind(config.http.listen)
            .await
            .with_context(|| format!("listening on {}", config.http.listen))?;
        let address = listener.local_addr()?;
        let max_connections = connection_cap(config.http.max_connections);
        let sweeper = AbortOnDropHandle::new(tokio::spawn({
            let blobs = blobs.clone();
            async move {
                let mut every = tokio::time::interval(SWEEP_EVERY);
                every.tick().await;
                loop {
                    every.tick().await;
                    match blobs.remove_temporaries(Some(STALE_TEMP_AGE)).await {
                        Ok(0) => {}
                        Ok(n) => tracing::info!("removed {n} stale upload temporaries"),
                        Err(e) => tracing::warn!("sweeping upload temporaries failed: {e}"),
                    }
                }
            }
        }));
        let state = AppState::new(AppInner {
            storage,
            blobs,
            auth_failures: AuthFailures::new(
                config.http.auth_failure_limit,
                config.http.auth_failure_window(),
            ),
            http: config.http,
            workflow: Workflow::new(config.workers.max_attempts),
            wake_workers: wake,
            tokens: Default::default(),
            metrics,
        });
        Ok(Self {
            listener,
            address,
            state,
            workers,
            initial_admin_token,
            max_connections,
            sweeper,
            _serve_lock: serve_lock,
        })
    }

    /// The address actually bound (the port is chosen by the OS for port 0).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// The secret of the admin token created because the database had no token, once.
    pub fn take_initial_admin_token(&mut self) -> Option<String> {
        self.initial_admin_token.take()
    }

    pub fn state(&self) -> &AppState {
        &self.state
    }

    /// Serves until `shutdown` completes, then lets running requests (up to the request
    /// timeout) and jobs finish.
    ///
    /// Each connection is HTTP/1.1 (hyper) with a header-read timeout, which also closes
    /// idle keep-alive connections; at most `--max-connections` are served at once, and
    /// the next one is accepted only when one closes, so idle clients cannot exhaust the
    /// descriptors. HTTP/2 is not offered: without TLS no browser uses it, and its idle
    /// streams would need timeouts of their own.
    pub async fn run_until(
        self,
        shutdown: impl Future<Output = ()> + Send + 'static,
    ) -> anyhow::Result<()> {
        let router = http::router(self.state.clone());
        let slots = Arc::new(Semaphore::new(self.max_connections));
        let graceful = GracefulShutdown::new();
        let mut builder = hyper::server::conn::http1::Builder::new();
        builder
            .timer(TokioTimer::new())
            .header_read_timeout(self.state.http.header_read_timeout())
            .keep_alive(true);
        tokio::pin!(shutdown);
        loop {
            let slot = tokio::select! {
                slot = slots.clone().acquire_owned() => slot.expect("the semaphore is never closed"),
                () = &mut shutdown => break,
            };
            let (stream, peer) = tokio::select! {
                accepted = self.listener.accept() => match accepted {
                    Ok(accepted) => accepted,
                    Err(e) => {
                        // Out of descriptors or a connection reset before it was accepted:
                        // wait a little rather than spin.
                        tracing::warn!("accepting a connection failed: {e}");
                        tokio::time::sleep(Duration::from_millis(100)).await;
                        continue;
                    }
                },
                () = &mut shutdown => break,
            };
            let _ = stream.set_nodelay(true);
            let service = TowerToHyperService::new(router.clone().map_request(
                move |mut request: axum::http::Request<hyper::body::Incoming>| {
                    request.extensions_mut().insert(ConnectInfo(peer));
                    request
                },
            ));
            let connection =
                graceful.watch(builder.serve_connection(TokioIo::new(stream), service));
            tokio::spawn(async move {
                if let Err(e) = connection.await {
                    tracing::debug!(%peer, "connection ended: {e}");
                }
                drop(slot);
            });
        }
        drop(self.listener);
        drop(self.sweeper);
        let grace = self.state.http.request_timeout();
        if tokio::time::timeout(grace, graceful.shutdown())
            .await
            .is_err()
        {
            tracing::warn!(
                "connections still open {} s after the shutdown began were dropped",
                grace.as_secs_f64()
            );
        }
        self.workers.shutdown().await;
        Ok(())
    }
}

/// Completes on Ctrl-C or SIGTERM.
pub async fn shutdown_signal() {
    let ctrl_c = async {
        if let Err(e) = tokio::signal::ctrl_c().await {
            tracing::error!("cannot listen for Ctrl-C: {e}");
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut signal) => {
                signal.recv().await;
            }
            Err(e) => {
                tracing::error!("cannot listen for SIGTERM: {e}");
                std::future::pending::<()>().await;
            }
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        _ = ctrl_c => {}
        _ = terminate => {}
    }
    tracing::info!("shutting down: finishing requests and running jobs");
}
