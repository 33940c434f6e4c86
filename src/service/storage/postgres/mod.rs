//! The PostgreSQL backend, for a database that several machines' workers share.
//!
//! The statements and transactions are SQLite's (`../sql/`, compiled here with this
//! module's `Store`, `Db` and `Conn`); the schema (`migrations/postgres/`) stores the same
//! column types, so rows decode the same way ([`super::rows`]). What is PostgreSQL's own:
//!
//! - Writes are serialised as SQLite serialises them: every writing transaction first
//!   takes one transaction-level advisory lock ([`WRITE_LOCK`]), so the read-then-write
//!   steps inside it (the newest evaluation a new one supersedes, an idempotency key, the
//!   jobs that follow a change) see what the previous writer committed, under PostgreSQL's
//!   default READ COMMITTED isolation, with no serialisation failures to retry.
//! - A claim takes that lock shared: claims run beside each other (not beside writes) and
//!   each locks the job it takes with `FOR UPDATE SKIP LOCKED`, so workers on several
//!   machines never take the same job and never wait for each other's pick.
//! - Every inserted job is announced with `NOTIFY` by a trigger (delivered at commit), and
//!   [`Storage::job_wakeups`](super::Storage::job_wakeups) forwards the notifications to
//!   the workers of each process; their poll stays the fallback.
//! - `backup_into` refuses: a PostgreSQL database is backed up with `pg_dump`.

// Included by both backends on purpose: one text of the SQL, compiled for each database.
#[allow(
    clippy::duplicate_mod,
    reason = "the shared statements are compiled once per backend"
)]
#[path = "../sql/mod.rs"]
mod sql;
pub mod testing;

use super::{Result, StorageError};
use crate::service::config::StorageConfig;
use anyhow::Context;
use sqlx::postgres::{PgConnectOptions, PgListener, PgPoolOptions};
use sqlx::{PgPool, Postgres, Transaction};
use std::str::FromStr;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::Notify;
use tokio_util::task::AbortOnDropHandle;

/// Migrations of this backend, embedded in the binary.
static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/postgres");

/// The PostgreSQL implementation of [`Storage`](super::Storage).
#[derive(Debug, Clone)]
pub struct PgStorage {
    pool: PgPool,
}

/// The names the shared statements (`../sql/`) are written against.
type Store = PgStorage;
type Db = Postgres;
type Conn = sqlx::PgConnection;
type QueryResult = sqlx::postgres::PgQueryResult;

/// The key of the advisory lock that serialises writing transactions (any constant no
/// other application on the database uses: "bt" in ASCII).
const WRITE_LOCK: i64 = 0x6274;

/// The channel new jobs are announced on, by the trigger `jobs_announce`
/// (`migrations/postgres/`).
const JOBS_CHANNEL: &str = "bearing_transfer_jobs";

/// A claim locks only the job it picks, and passes over those another claim holds.
const CLAIM_LOCK: &str = " FOR UPDATE SKIP LOCKED";

/// How long a lost listener waits before it connects again.
const RELISTEN_AFTER: Duration = Duration::from_secs(1);

impl PgStorage {
    /// Connects to the database of `config`, a `postgres://` or `postgresql://` URL (which
    /// must exist; the service creates its tables, not the database).
    pub async fn open(config: &StorageConfig) -> anyhow::Result<Self> {
        let url = config.effective_database_url();
        let options = PgConnectOptions::from_str(&url)
            // Not the URL itself: it may carry a password.
            .context("the database URL is not a valid postgres:// URL")?
            // A write waits for the write lock (and any lock) as long as SQLite's busy
            // timeout lets it, then fails as retryable, instead of queueing without end
            // behind a stuck transaction.
            .options([(
                "lock_timeout",
                format!("{}ms", config.busy_timeout().as_millis()),
            )]);
        let pool = PgPoolOptions::new()
            .max_connections(config.db_max_connections.max(1))
            .connect_with(options)
            .await
            .with_context(|| format!("connecting to the database {}", redacted(&url)))?;
        Ok(Self { pool })
    }

    /// The connection pool, for tests that need to reach below the trait.
    pub fn pool(&self) -> &PgPool {
        &self.pool
    }

    pub(super) async fn write_tx(&self) -> Result<Transaction<'static, Postgres>> {
        let mut tx = self.pool.begin().await?;
        sqlx::query("SELECT pg_advisory_xact_lock($1)")
            .bind(WRITE_LOCK)
            .execute(&mut *tx)
            .await?;
        Ok(tx)
    }

    async fn claim_tx(&self) -> Result<Transaction<'static, Postgres>> {
        let mut tx = self.pool.begin().await?;
        sqlx::query("SELECT pg_advisory_xact_lock_shared($1)")
            .bind(WRITE_LOCK)
            .execute(&mut *tx)
            .await?;
        Ok(tx)
    }

    async fn migrate_impl(&self) -> Result<()> {
        MIGRATOR.run(&self.pool).await?;
        Ok(())
    }

    async fn backup_into_impl(&self, _path: &std::path::Path) -> Result<()> {
        Err(StorageError::Unsupported(
            "the service does not copy a PostgreSQL database: back it up with pg_dump \
             (e.g. `pg_dump --format=custom`), and the blob directory beside it"
                .to_owned(),
        ))
    }

    fn job_wakeups_impl(&self, wake: Arc<Notify>) -> Option<AbortOnDropHandle<()>> {
        let pool = self.pool.clone();
        Some(AbortOnDropHandle::new(tokio::spawn(async move {
            loop {
                if let Err(e) = forward_notifications(&pool, &wake).await {
                    tracing::warn!(
                        "listening for new jobs failed (the workers poll meanwhile): {e}"
                    );
                }
                // The poll covers what was announced while nobody listened; a wake-up now
                // makes up for the gap at once.
                wake.notify_waiters();
                tokio::time::sleep(RELISTEN_AFTER).await;
            }
        })))
    }
}

/// Listens on [`JOBS_CHANNEL`] and wakes the workers on every notification, until the
/// connection fails.
async fn forward_notifications(pool: &PgPool, wake: &Notify) -> Result<()> {
    let mut listener = PgListener::connect_with(pool).await?;
    listener.listen(JOBS_CHANNEL).await?;
    tracing::info!("listening for new jobs on {JOBS_CHANNEL}");
    loop {
        // `None`: the connection was lost and is being re-established, so announcements
        // may have been missed; the workers look once more.
        let _ = listener.try_recv().await?;
        wake.notify_waiters();
    }
}

/// A database URL without its password, for messages.
pub(super) fn redacted(url: &str) -> String {
    match PgConnectOptions::from_str(url) {
        Ok(options) => format!(
            "{} on {}:{}",
            options.get_database().unwrap_or("(default)"),
            options.get_host(),
            options.get_port()
        ),
        Err(_) => "(unparsable URL)".to_owned(),
    }
}

#[cfg(test)]
pub(crate) async fn test_storage() -> Option<(testing::ScratchDatabase, PgStorage)> {
    let server = testing::server_from_env()?;
    let database = testing::ScratchDatabase::create(&server)
        .await
        .expect("a scratch database on the PostgreSQL test server");
    let storage = PgStorage::open(&StorageConfig {
        database_url: Some(database.url.clone()),
        ..StorageConfig::in_dir("unused-by-postgres")
    })
    .await
    .expect("the scratch database opens");
    Some((database, storage))
}

#[cfg(test)]
mod settings {
    #[tokio::test]
    async fn a_write_waits_for_locks_as_long_as_the_busy_timeout() {
        let Some((_db, storage)) = super::test_storage().await else {
            return;
        };
        let lock_timeout: String = sqlx::query_scalar("SHOW lock_timeout")
            .fetch_one(storage.pool())
            .await
            .unwrap();
        assert_eq!(lock_timeout, "5s");
    }
}
