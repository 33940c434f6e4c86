//! Storage errors, in terms the HTTP layer maps to statuses in one place.

/// Why a storage operation failed.
#[derive(Debug, thiserror::Error)]
pub enum StorageError {
    /// The named record does not exist.
    #[error("{entity} {id} does not exist")]
    NotFound { entity: &'static str, id: String },
    /// The operation contradicts what is stored (a duplicate name, a revision of a version
    /// that is no longer the newest, cancelling a finished job, …).
    #[error("{0}")]
    Conflict(String),
    /// An idempotency key was used again with a different request.
    #[error("idempotency key {key:?} was first used with a different request")]
    IdempotencyMismatch { key: String },
    /// The caller no longer holds the lease on the job; nothing was written.
    #[error("the lease {owner:?} on job {job_id} is no longer held")]
    LeaseLost { job_id: uuid::Uuid, owner: String },
    /// The job was asked to stop while it ran: its output is not recorded (the worker
    /// still holds the lease and marks the job cancelled).
    #[error("job {job_id} was asked to stop; its result is not recorded")]
    CancelRequested { job_id: uuid::Uuid },
    /// Another evaluation of the campaign was recorded since this one was computed, so its
    /// comparison must be redone against the new newest.
    #[error("campaign {campaign_id} has a newer evaluation than the one this supersedes")]
    StaleSupersedes { campaign_id: uuid::Uuid },
    /// A stored value could not be read back (a bug or a damaged database).
    #[error("stored {what} is unreadable: {detail}")]
    Corrupt { what: &'static str, detail: String },
    /// The backend cannot do this (a PostgreSQL database is not backed up by the service).
    #[error("{0}")]
    Unsupported(String),
    #[error("database error: {0}")]
    Database(#[from] sqlx::Error),
    #[error("migration failed: {0}")]
    Migrate(#[from] sqlx::migrate::MigrateError),
}

/// SQLite's primary result codes that say what kind of failure a database error is
/// (the extended code's low byte).
const SQLITE_CONSTRAINT: i64 = 19;
const SQLITE_FULL: i64 = 13;
const SQLITE_CORRUPT: i64 = 11;
const SQLITE_NOTADB: i64 = 26;
const SQLITE_MISMATCH: i64 = 20;
const SQLITE_TOOBIG: i64 = 18;

/// PostgreSQL's SQLSTATE classes and codes that say what kind of failure an error is: data
/// exceptions (a value the column cannot hold, a NUL in text), integrity violations, and a
/// full disk.
const PG_DATA_EXCEPTION: &str = "22";
const PG_INTEGRITY_VIOLATION: &str = "23";
const PG_DISK_FULL: &str = "53100";

impl StorageError {
    /// SQLite's primary result code of a database error, if it is one of SQLite's.
    fn sqlite_code(&self) -> Option<i64> {
        match self {
            StorageError::Database(sqlx::Error::Database(db))
                if db.try_downcast_ref::<sqlx::sqlite::SqliteError>().is_some() =>
            {
                db.code()
                    .and_then(|c| c.parse::<i64>().ok())
                    .map(|c| c & 0xff)
            }
            _ => None,
        }
    }

    /// PostgreSQL's SQLSTATE of a database error, if it is one of PostgreSQL's.
    fn pg_sqlstate(&self) -> Option<&str> {
        match self {
            StorageError::Database(sqlx::Error::Database(db)) => db
                .try_downcast_ref::<sqlx::postgres::PgDatabaseError>()
                .map(|e| e.code()),
            _ => None,
        }
    }

    /// Whether the same operation would fail the same way however often it is retried: a
    /// missing or unreadable record, a contradiction, a violated constraint, a value the
    /// database cannot hold. A database that is busy, locked, full or unreachable may
    /// answer the retry.
    pub fn is_permanent(&self) -> bool {
        match self {
            StorageError::NotFound { .. }
            | StorageError::Conflict(_)
            | StorageError::IdempotencyMismatch { .. }
            | StorageError::Corrupt { .. }
            | StorageError::Unsupported(_) => true,
            StorageError::LeaseLost { .. }
            | StorageError::CancelRequested { .. }
            | StorageError::StaleSupersedes { .. }
            | StorageError::Migrate(_) => false,
            StorageError::Database(error) => match error {
                sqlx::Error::Database(db) => {
                    !matches!(db.kind(), sqlx::error::ErrorKind::Other)
                        || matches!(
                            self.sqlite_code(),
                            Some(
                                SQLITE_CONSTRAINT
                                    | SQLITE_MISMATCH
                                    | SQLITE_TOOBIG
                                    | SQLITE_CORRUPT
                                    | SQLITE_NOTADB
                            )
                        )
                        || self.pg_sqlstate().is_some_and(|state| {
                            state.starts_with(PG_DATA_EXCEPTION)
                                || state.starts_with(PG_INTEGRITY_VIOLATION)
                        })
                }
                sqlx::Error::RowNotFound
                | sqlx::Error::TypeNotFound { .. }
                | sqlx::Error::ColumnIndexOutOfBounds { .. }
                | sqlx::Error::ColumnNotFound(_)
                | sqlx::Error::ColumnDecode { .. }
                | sqlx::Error::Encode(_)
                | sqlx::Error::Decode(_)
                | sqlx::Error::InvalidArgument(_) => true,
                _ => false,
            },
        }
    }

    /// Whether the database failed because its disk is full.
    pub fn is_storage_full(&self) -> bool {
        match self {
            StorageError::Database(sqlx::Error::Io(io)) => crate::service::blobs::is_disk_full(io),
            _ => {
                self.sqlite_code() == Some(SQLITE_FULL) || self.pg_sqlstate() == Some(PG_DISK_FULL)
            }
        }
    }

    pub fn not_found(entity: &'static str, id: impl ToString) -> Self {
        StorageError::NotFound {
            entity,
            id: id.to_string(),
        }
    }

    pub fn corrupt(what: &'static str, detail: impl ToString) -> Self {
        StorageError::Corrupt {
            what,
            detail: detail.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn what_retrying_cannot_change_is_permanent() {
        assert!(StorageError::not_found("file", 1).is_permanent());
        assert!(StorageError::corrupt("navigations.solution", "null").is_permanent());
        assert!(StorageError::Conflict("x".into()).is_permanent());
        assert!(!StorageError::Database(sqlx::Error::PoolTimedOut).is_permanent());
        let io = std::io::Error::other("reset");
        assert!(!StorageError::Database(sqlx::Error::Io(io)).is_permanent());
        assert!(StorageError::Database(sqlx::Error::RowNotFound).is_permanent());
    }
}
