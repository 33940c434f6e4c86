//! `bearing-transfer worker`: job workers only, sharing the database and data directory of
//! a `serve` process (or of other workers).

use crate::service::app::{open_stores, shutdown_signal, standard_handlers};
use crate::service::config::{StorageConfig, WorkerConfig};
use crate::service::jobs::WorkerPool;
use crate::service::telemetry::{self, LogArgs};
use anyhow::Context;
use std::sync::Arc;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    storage: StorageConfig,
    #[command(flatten)]
    workers: WorkerConfig,
    /// Name of this worker in leases and logs; defaults to `<host>-<pid>`.
    #[arg(long, env = "BEARING_TRANSFER_WORKER_NAME")]
    name: Option<String>,
    #[command(flatten)]
    log: LogArgs,
}

fn default_name() -> String {
    let host = std::env::var("HOSTNAME")
        .ok()
        .or_else(|| std::fs::read_to_string("/etc/hostname").ok())
        .map(|h| h.trim().to_owned())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "worker".to_owned());
    format!("{host}-{}", std::process::id())
}

pub fn run(args: Args) -> anyhow::Result<()> {
    telemetry::init(&args.log);
    args.workers
        .validate()
        .map_err(anyhow::Error::msg)
        .context("worker settings")?;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async move {
        let (storage, blobs) = open_stores(&args.storage).await?;
        let name = args.name.unwrap_or_else(default_name);
        tracing::info!("{} workers as {name}", args.workers.workers);
        let pool = WorkerPool::spawn(
            &name,
            storage.clone(),
            standard_handlers(storage, blobs),
            args.workers,
            // Nothing in this process enqueues jobs: the workers poll, and are woken by the
            // database's announcements where it makes them (PostgreSQL).
            Arc::new(tokio::sync::Notify::new()),
            // Not served (this process has no HTTP); `serve`'s /metrics reads the job
            // counts from the shared database.
            Arc::new(crate::service::metrics::Metrics::new()),
        );
        shutdown_signal().await;
        pool.shutdown().await;
        Ok(())
    })
}
