//! The embedded SQLite backend: one database file, WAL journal, foreign keys enforced, a
//! busy timeout for concurrent writers, and `synchronous=FULL` so a committed transaction
//! survives a power cut. Writing transactions start with `BEGIN IMMEDIATE`, taking the
//! write lock up front, so two of them never deadlock upgrading a read lock.
//!
//! The statements and transactions are shared with PostgreSQL (`../sql/`, compiled here
//! with this module's `Store`, `Db` and `Conn`); this module holds what is SQLite's own.

// Included by both backends on purpose: one text of the SQL, compiled for each database.
#[allow(
    clippy::duplicate_mod,
    reason = "the shared statements are compiled once per backend"
)]
#[path = "../sql/mod.rs"]
mod sql;

use super::{Result, StorageError};
use crate::service::config::StorageConfig;
use anyhow::Context;
use sqlx::sqlite::{SqliteConnectOptions, SqliteJournalMode, SqlitePoolOptions, SqliteSynchronous};
use sqlx::{Sqlite, SqlitePool, Transaction};
use std::str::FromStr;
use std::sync::Arc;
use tokio::sync::Notify;
use tokio_util::task::AbortOnDropHandle;

/// Migrations of this backend, embedded in the binary.
static MIGRATOR: sqlx::migrate::Migrator = sqlx::migrate!("./migrations/sqlite");

/// The SQLite implementation of [`Storage`](super::Storage).
#[derive(Debug, Clone)]
pub struct SqliteStorage {
    pool: SqlitePool,
}

/// The names the shared statements (`../sql/`) are written against.
type Store = SqliteStorage;
type Db = Sqlite;
type Conn = sqlx::SqliteConnection;
type QueryResult = sqlx::sqlite::SqliteQueryResult;

/// A claim takes the write lock like any write (`BEGIN IMMEDIATE`), so no row lock is
/// needed: nobody else writes until it commits.
const CLAIM_LOCK: &str = "";

impl SqliteStorage {
    /// Opens (creating if missing) the database of `config`, which must be a `sqlite:` URL.
    pub async fn open(config: &StorageConfig) -> anyhow::Result<Self> {
        let url = config.effective_database_url();
        let options = SqliteConnectOptions::from_str(&url)
            .with_context(|| format!("database URL {url:?} is not a valid sqlite URL"))?;
        if let Some(parent) = options
            .get_filename()
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
        {
            std::fs::create_dir_all(parent)
                .with_context(|| format!("creating the database directory {}", parent.display()))?;
        }
        let options = options
            .create_if_missing(true)
            .journal_mode(SqliteJournalMode::Wal)
            .foreign_keys(true)
            .busy_timeout(config.busy_timeout())
            .synchronous(SqliteSynchronous::Full);
        let pool = SqlitePoolOptions::new()
            .max_connections(config.db_max_connections.max(1))
            .connect_with(options)
            .await
            .with_context(|| format!("opening the database {url}"))?;
        Ok(Self { pool })
    }

    /// The connection pool, for tests that need to reach below the trait.
    pub fn pool(&self) -> &SqlitePool {
        &self.pool
    }

    pub(super) async fn write_tx(&self) -> Result<Transaction<'static, Sqlite>> {
        Ok(self.pool.begin_with("BEGIN IMMEDIATE").await?)
    }

    async fn claim_tx(&self) -> Result<Transaction<'static, Sqlite>> {
        self.write_tx().await
    }

    async fn migrate_impl(&self) -> Result<()> {
        MIGRATOR.run(&self.pool).await?;
        Ok(())
    }

    async fn backup_into_impl(&self, path: &std::path::Path) -> Result<()> {
        let path = path.to_str().ok_or_else(|| {
            StorageError::Conflict(format!("{} is not a UTF-8 path", path.display()))
        })?;
        // One read transaction: a consistent snapshot of every table, written while
        // others go on writing (WAL).
        sqlx::query("VACUUM INTO $1")
            .bind(path)
            .execute(&self.pool)
            .await?;
        Ok(())
    }

    fn job_wakeups_impl(&self, _wake: Arc<Notify>) -> Option<AbortOnDropHandle<()>> {
        None
    }
}

#[cfg(test)]
pub(crate) async fn test_storage() -> Option<(tempfile::TempDir, SqliteStorage)> {
    let dir = tempfile::tempdir().unwrap();
    let storage = SqliteStorage::open(&StorageConfig::in_dir(dir.path()))
        .await
        .unwrap();
    Some((dir, storage))
}

/// The storage suite's helpers, for the job chain's tests (`service::workflow`).
#[cfg(test)]
pub(crate) use sql::tests;

#[cfg(test)]
mod pragmas {
    use crate::service::storage::Storage;

    #[tokio::test]
    async fn sqlite_pragmas_are_in_force() {
        let (_dir, storage) = super::test_storage().await.unwrap();
        storage.migrate().await.unwrap();
        let pool = storage.pool();
        let journal: String = sqlx::query_scalar("PRAGMA journal_mode")
            .fetch_one(pool)
            .await
            .unwrap();
        let foreign_keys: i64 = sqlx::query_scalar("PRAGMA foreign_keys")
            .fetch_one(pool)
            .await
            .unwrap();
        let synchronous: i64 = sqlx::query_scalar("PRAGMA synchronous")
            .fetch_one(pool)
            .await
            .unwrap();
        let busy: i64 = sqlx::query_scalar("PRAGMA busy_timeout")
            .fetch_one(pool)
            .await
            .unwrap();
        assert_eq!(journal, "wal");
        assert_eq!(foreign_keys, 1);
        assert_eq!(synchronous, 2, "FULL");
        assert_eq!(busy, 5_000);
    }
}
