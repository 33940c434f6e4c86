//! Moving an installation's records from one database to another, of either backend
//! (`bearing-transfer migrate-data`): every row of every table, copied from one consistent
//! snapshot of the source into one transaction on an empty target, and verified there,
//! before that transaction commits, by a count and a sha-256 of every table's rows read
//! back in the same order.
//!
//! Both backends hold the same columns with the same types (`migrations/postgres/` says
//! so), so a row is copied value by value: text, 64-bit integers, doubles, booleans and
//! NULL. The column types are read from each database's catalogue, and the tables and
//! columns of source and target must agree, so a table or column added by a later
//! migration is never left behind silently.

use super::Storage;
use super::postgres::PgStorage;
use super::sqlite::SqliteStorage;
use crate::service::config::StorageConfig;
use anyhow::{Context, bail, ensure};
use sha2::{Digest, Sha256};
// The statements are built from the names of TABLES and of the columns the databases'
// own catalogues list (checked to be plain identifiers), never from input.
use sqlx::{AssertSqlSafe, Postgres, Row, Sqlite, Transaction};
use std::collections::BTreeSet;

/// The tables, parents before children (foreign keys), each with the order its rows are
/// copied and compared in: a row that refers to another row of its own table (a net
/// version's predecessor, an evaluation's predecessor) comes after it.
const TABLES: &[(&str, &str)] = &[
    ("tokens", "id"),
    ("net_lineages", "id"),
    ("net_versions", "lineage_id, revision"),
    ("campaigns", "id"),
    ("files", "id"),
    ("jobs", "id"),
    ("navigations", "id"),
    ("evaluations", "campaign_id, sequence"),
];

/// Tables of the migration tools themselves: each database has its own, written when it
/// is migrated, and they differ between the backends' migration histories.
const MIGRATION_TABLE: &str = "_sqlx_migrations";

/// Rows read and written per round trip.
const PAGE_ROWS: i64 = 200;

/// One table's rows as moved.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct TableTransfer {
    pub table: String,
    pub rows: u64,
    /// Sha-256 (hex) of the rows in copy order, each value tagged with its type: equal in
    /// source and target when every value arrived.
    pub rows_sha256: String,
}

/// The value types both schemas use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum ColumnType {
    Text,
    Integer,
    Double,
    Boolean,
}

impl ColumnType {
    /// From a declared type: SQLite's as written in its `CREATE TABLE`, PostgreSQL's as
    /// `information_schema` names it.
    fn of_declared(table: &str, column: &str, declared: &str) -> anyhow::Result<Self> {
        let upper = declared.to_ascii_uppercase();
        Ok(if upper.contains("INT") {
            ColumnType::Integer
        } else if upper.contains("DOUBLE") || upper.contains("REAL") || upper.contains("FLOAT") {
            ColumnType::Double
        } else if upper.contains("BOOL") {
            ColumnType::Boolean
        } else if upper.contains("TEXT") || upper.contains("CHAR") {
            ColumnType::Text
        } else {
            bail!("column {table}.{column} has the type {declared:?}, which is not copied")
        })
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Value {
    Null,
    Text(String),
    Integer(i64),
    Double(f64),
    Boolean(bool),
}

impl Value {
    /// Feeds the value into a digest, tagged so that no two different rows encode alike.
    fn digest_into(&self, hasher: &mut Sha256) {
        match self {
            Value::Null => hasher.update([0]),
            Value::Text(text) => {
                hasher.update([1]);
                hasher.update((text.len() as u64).to_le_bytes());
                hasher.update(text.as_bytes());
            }
            Value::Integer(n) => {
                hasher.update([2]);
                hasher.update(n.to_le_bytes());
            }
            // Bit for bit: a double that came back rounded is a difference.
            Value::Double(x) => {
                hasher.update([3]);
                hasher.update(x.to_bits().to_le_bytes());
            }
            Value::Boolean(b) => hasher.update([4, u8::from(*b)]),
        }
    }
}

type Column = (String, ColumnType);

/// A transaction on either backend.
enum Tx {
    Sqlite(Transaction<'static, Sqlite>),
    Postgres(Transaction<'static, Postgres>),
}

/// Decodes one row of either backend into values, by the column types.
macro_rules! decode_row {
    ($row:expr, $columns:expr) => {{
        let row = $row;
        let mut values = Vec::with_capacity($columns.len());
        for (index, (_, kind)) in $columns.iter().enumerate() {
            let value = match kind {
                ColumnType::Text => row.try_get::<Option<String>, _>(index)?.map(Value::Text),
                ColumnType::Integer => row.try_get::<Option<i64>, _>(index)?.map(Value::Integer),
                ColumnType::Double => row.try_get::<Option<f64>, _>(index)?.map(Value::Double),
                ColumnType::Boolean => row.try_get::<Option<bool>, _>(index)?.map(Value::Boolean),
            }
            .unwrap_or(Value::Null);
            values.push(value);
        }
        values
    }};
}

/// Binds the values of a row to a query of either backend; a NULL with its column's type
/// (PostgreSQL takes an untyped NULL for text).
macro_rules! bind_row {
    ($query:expr, $columns:expr, $values:expr) => {{
        let mut query = $query;
        for ((_, kind), value) in $columns.iter().zip($values) {
            query = match value {
                Value::Null => match kind {
                    ColumnType::Text => query.bind(None::<String>),
                    ColumnType::Integer => query.bind(None::<i64>),
                    ColumnType::Double => query.bind(None::<f64>),
                    ColumnType::Boolean => query.bind(None::<bool>),
                },
                Value::Text(text) => query.bind(text.clone()),
                Value::Integer(n) => query.bind(*n),
                Value::Double(x) => query.bind(*x),
                Value::Boolean(b) => query.bind(*b),
            };
        }
        query
    }};
}

impl Tx {
    /// The tables of the database, without the migration tool's.
    async fn tables(&mut self) -> anyhow::Result<BTreeSet<String>> {
        let names: Vec<String> = match self {
            Tx::Sqlite(tx) => {
                sqlx::query_scalar(
                    "SELECT name FROM sqlite_master WHERE type = 'table' \
                     AND name NOT LIKE 'sqlite\\_%' ESCAPE '\\'",
                )
                .fetch_all(&mut **tx)
                .await?
            }
            Tx::Postgres(tx) => {
                sqlx::query_scalar(
                    "SELECT table_name::TEXT FROM information_schema.tables \
                     WHERE table_schema = current_schema() AND table_type = 'BASE TABLE'",
                )
                .fetch_all(&mut **tx)
                .await?
            }
        };
        Ok(names.into_iter().filter(|n| n != MIGRATION_TABLE).collect())
    }

    /// The columns of `table` in their declared order, with their types.
    async fn columns(&mut self, table: &str) -> anyhow::Result<Vec<Column>> {
        let declared: Vec<(String, String)> = match self {
            // `table` is one of TABLES, never user input.
            Tx::Sqlite(tx) => {
                sqlx::query_as(AssertSqlSafe(format!(
                    "SELECT name, type FROM pragma_table_info('{table}') ORDER BY cid"
                )))
                .fetch_all(&mut **tx)
                .await?
            }
            Tx::Postgres(tx) => {
                sqlx::query_as(
                    "SELECT column_name::TEXT, data_type::TEXT FROM information_schema.columns \
                     WHERE table_schema = current_schema() AND table_name = $1 \
                     ORDER BY ordinal_position",
                )
                .bind(table)
                .fetch_all(&mut **tx)
                .await?
            }
        };
        declared
            .into_iter()
            .map(|(name, declared)| {
                ensure!(
                    !name.is_empty()
                        && name
                            .bytes()
                            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_'),
                    "the table {table} has a column {name:?} that is no plain identifier"
                );
                let kind = ColumnType::of_declared(table, &name, &declared)?;
                Ok((name, kind))
            })
            .collect()
    }

    async fn count(&mut self, table: &str) -> anyhow::Result<i64> {
        let sql = format!("SELECT COUNT(*) FROM {table}");
        Ok(match self {
            Tx::Sqlite(tx) => {
                sqlx::query_scalar(AssertSqlSafe(sql.as_str()))
                    .fetch_one(&mut **tx)
                    .await?
            }
            Tx::Postgres(tx) => {
                sqlx::query_scalar(AssertSqlSafe(sql.as_str()))
                    .fetch_one(&mut **tx)
                    .await?
            }
        })
    }

    /// Rows `offset..offset + PAGE_ROWS` of `table` in `order`.
    async fn page(
        &mut self,
        table: &str,
        columns: &[Column],
        order: &str,
        offset: i64,
    ) -> anyhow::Result<Vec<Vec<Value>>> {
        let names: Vec<&str> = columns.iter().map(|(name, _)| name.as_str()).collect();
        let sql = format!(
            "SELECT {} FROM {table} ORDER BY {order} LIMIT $1 OFFSET $2",
            names.join(", ")
        );
        let mut rows = Vec::new();
        match self {
            Tx::Sqlite(tx) => {
                for row in sqlx::query(AssertSqlSafe(sql.as_str()))
                    .bind(PAGE_ROWS)
                    .bind(offset)
                    .fetch_all(&mut **tx)
                    .await?
                {
                    rows.push(decode_row!(row, columns));
                }
            }
            Tx::Postgres(tx) => {
                for row in sqlx::query(AssertSqlSafe(sql.as_str()))
                    .bind(PAGE_ROWS)
                    .bind(offset)
                    .fetch_all(&mut **tx)
                    .await?
                {
                    rows.push(decode_row!(row, columns));
                }
            }
        }
        Ok(rows)
    }

    async fn insert(
        &mut self,
        table: &str,
        columns: &[Column],
        row: &[Value],
    ) -> Result<(), sqlx::Error> {
        let names: Vec<&str> = columns.iter().map(|(name, _)| name.as_str()).collect();
        let placeholders: Vec<String> = (1..=columns.len()).map(|n| format!("${n}")).collect();
        let sql = format!(
            "INSERT INTO {table} ({}) VALUES ({})",
            names.join(", "),
            placeholders.join(", ")
        );
        match self {
            Tx::Sqlite(tx) => {
                bind_row!(sqlx::query(AssertSqlSafe(sql.as_str())), columns, row)
                    .execute(&mut **tx)
                    .await?;
            }
            Tx::Postgres(tx) => {
                bind_row!(sqlx::query(AssertSqlSafe(sql.as_str())), columns, row)
                    .execute(&mut **tx)
                    .await?;
            }
        }
        Ok(())
    }

    async fn commit(self) -> Result<(), sqlx::Error> {
        match self {
            Tx::Sqlite(tx) => tx.commit().await,
            Tx::Postgres(tx) => tx.commit().await,
        }
    }

    /// The content addresses of every file's bytes, sorted.
    async fn referenced_blobs(&mut self) -> anyhow::Result<Vec<String>> {
        const SQL: &str = "SELECT DISTINCT sha256 FROM files ORDER BY sha256";
        Ok(match self {
            Tx::Sqlite(tx) => sqlx::query_scalar(SQL).fetch_all(&mut **tx).await?,
            Tx::Postgres(tx) => sqlx::query_scalar(SQL).fetch_all(&mut **tx).await?,
        })
    }

    /// Jobs a live worker holds: `(id, kind, lease owner)`.
    async fn leased_jobs(&mut self, now_ms: i64) -> anyhow::Result<Vec<(String, String, String)>> {
        const SQL: &str = "SELECT id, kind, lease_owner FROM jobs \
                           WHERE state = 'running' AND lease_expires_at > $1 ORDER BY id";
        Ok(match self {
            Tx::Sqlite(tx) => {
                sqlx::query_as(SQL)
                    .bind(now_ms)
                    .fetch_all(&mut **tx)
                    .await?
            }
            Tx::Postgres(tx) => {
                sqlx::query_as(SQL)
                    .bind(now_ms)
                    .fetch_all(&mut **tx)
                    .await?
            }
        })
    }
}

/// An open database of either backend, migrated to this version's schema.
pub struct Database {
    label: String,
    backend: Backend,
}

enum Backend {
    Sqlite(SqliteStorage),
    Postgres(PgStorage),
}

impl Database {
    /// Opens (and migrates, as `serve` would) the database `config` names.
    pub async fn open(config: &StorageConfig) -> anyhow::Result<Self> {
        let url = config.effective_database_url();
        let (label, backend) = match url.split_once(':').map(|(scheme, _)| scheme) {
            Some("sqlite") => (
                url.clone(),
                Backend::Sqlite(SqliteStorage::open(config).await?),
            ),
            Some("postgres" | "postgresql") => (
                super::postgres::redacted(&url),
                Backend::Postgres(PgStorage::open(config).await?),
            ),
            _ => bail!(
                "database URL {url:?}: unknown scheme; expected sqlite://PATH or postgres://…"
            ),
        };
        match &backend {
            Backend::Sqlite(storage) => storage.migrate().await,
            Backend::Postgres(storage) => storage.migrate().await,
        }
        .with_context(|| format!("migrating {label}"))?;
        Ok(Self { label, backend })
    }

    /// A transaction that reads one snapshot of every table, whatever is written beside it.
    async fn snapshot(&self) -> anyhow::Result<Tx> {
        Ok(match &self.backend {
            // A deferred transaction's first read fixes its snapshot (WAL) until it ends.
            Backend::Sqlite(storage) => Tx::Sqlite(storage.pool().begin().await?),
            Backend::Postgres(storage) => {
                let mut tx = storage.pool().begin().await?;
                sqlx::query("SET TRANSACTION ISOLATION LEVEL REPEATABLE READ, READ ONLY")
                    .execute(&mut *tx)
                    .await?;
                Tx::Postgres(tx)
            }
        })
    }

    /// The transaction the copy is written in, holding the backend's write lock as the
    /// service's writes do, so no service process writes meanwhile.
    async fn writer(&self) -> anyhow::Result<Tx> {
        Ok(match &self.backend {
            Backend::Sqlite(storage) => Tx::Sqlite(storage.write_tx().await?),
            Backend::Postgres(storage) => Tx::Postgres(storage.write_tx().await?),
        })
    }

    /// What the database is, for messages, without a password.
    pub fn label(&self) -> &str {
        &self.label
    }
}

/// The source's snapshot, open while its blobs are copied and its rows moved.
pub struct SourceSnapshot {
    tx: Tx,
    label: String,
    /// The content addresses of every file the snapshot holds, sorted.
    pub blobs: Vec<String>,
}

impl SourceSnapshot {
    /// Opens the snapshot, refusing while a live worker holds a job (its result would be
    /// written to the source after the snapshot and never reach the target).
    pub async fn take(source: &Database, now_ms: i64) -> anyhow::Result<Self> {
        let mut tx = source.snapshot().await?;
        let leased = tx.leased_jobs(now_ms).await?;
        if let Some((id, kind, owner)) = leased.first() {
            bail!(
                "{} job(s) are running in {}, e.g. {kind} job {id} on worker {owner}: stop \
                 the service and its workers before moving the installation",
                leased.len(),
                source.label
            );
        }
        let blobs = tx.referenced_blobs().await?;
        Ok(Self {
            tx,
            label: source.label.clone(),
            blobs,
        })
    }

    /// Copies every row into `target`, which must be empty, in one transaction that
    /// commits only when every table's count and digest read back from the target equal
    /// the source's. Nothing is written to the target when anything fails.
    pub async fn copy_into(mut self, target: &Database) -> anyhow::Result<Vec<TableTransfer>> {
        let source_tables = self.tx.tables().await?;
        let known: BTreeSet<String> = TABLES.iter().map(|(t, _)| (*t).to_owned()).collect();
        if let Some(unknown) = source_tables.difference(&known).next() {
            bail!(
                "{} has a table {unknown:?} this version does not know how to move; use \
                 the bearing-transfer that wrote it",
                self.label
            );
        }
        let mut writer = target.writer().await?;
        let target_tables = writer.tables().await?;
        ensure!(
            target_tables == known,
            "{} has the tables {target_tables:?}, not this version's {known:?}",
            target.label
        );
        for (table, _) in TABLES {
            let rows = writer.count(table).await?;
            ensure!(
                rows == 0,
                "{} is not empty: its table {table} has {rows} row(s); moving an installation \
                 needs an empty database (a fresh one, created and migrated)",
                target.label
            );
        }
        let mut transfers = Vec::new();
        for (table, order) in TABLES {
            let columns = self.tx.columns(table).await?;
            let target_columns = writer.columns(table).await?;
            ensure!(
                columns == target_columns,
                "the table {table} has the columns {columns:?} in {} but {target_columns:?} in \
                 {}",
                self.label,
                target.label
            );
            let mut source_digest = Sha256::new();
            let mut rows = 0u64;
            loop {
                let page = self.tx.page(table, &columns, order, rows as i64).await?;
                for row in &page {
                    row.iter().for_each(|v| v.digest_into(&mut source_digest));
                    writer
                        .insert(table, &columns, row)
                        .await
                        .with_context(|| format!("inserting row {} of {table}", rows + 1))?;
                    rows += 1;
                }
                if (page.len() as i64) < PAGE_ROWS {
                    break;
                }
            }
            let source_sha256 = hex::encode(source_digest.finalize());
            // Read back in the same order, inside the writing transaction: what the target
            // will hold once it commits.
            let mut target_digest = Sha256::new();
            let mut read_back = 0u64;
            loop {
                let page = writer
                    .page(table, &columns, order, read_back as i64)
                    .await?;
                for row in &page {
                    row.iter().for_each(|v| v.digest_into(&mut target_digest));
                }
                read_back += page.len() as u64;
                if (page.len() as i64) < PAGE_ROWS {
                    break;
                }
            }
            let target_sha256 = hex::encode(target_digest.finalize());
            ensure!(
                read_back == rows && target_sha256 == source_sha256,
                "the table {table} read back from {} differs from {}: {read_back} rows with \
                 sha-256 {target_sha256}, not {rows} with {source_sha256}; nothing was written",
                target.label,
                self.label
            );
            transfers.push(TableTransfer {
                table: (*table).to_owned(),
                rows,
                rows_sha256: source_sha256,
            });
        }
        writer.commit().await.context("committing the copy")?;
        Ok(transfers)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::storage::JobKind;
    use crate::service::storage::sqlite::tests::{LEASE_MS, new_job};
    use crate::service::time::now_millis;

    async fn sqlite_in(dir: &std::path::Path) -> Database {
        Database::open(&StorageConfig::in_dir(dir)).await.unwrap()
    }

    fn storage_of(database: &Database) -> &SqliteStorage {
        match &database.backend {
            Backend::Sqlite(storage) => storage,
            Backend::Postgres(_) => unreachable!("a SQLite test"),
        }
    }

    #[tokio::test]
    async fn a_job_a_live_worker_holds_stops_the_move_and_an_expired_one_moves() {
        let (from, to) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let source = sqlite_in(from.path()).await;
        let storage = storage_of(&source);
        storage.enqueue_job(&new_job(None, None)).await.unwrap();
        let now = now_millis();
        storage
            .claim_job("far-away-7", &[JobKind::Evaluate], now, LEASE_MS)
            .await
            .unwrap()
            .expect("the queued job");
        let Err(refused) = SourceSnapshot::take(&source, now + 1).await else {
            panic!("moved while a worker holds a job");
        };
        let message = refused.to_string();
        assert!(
            message.contains("far-away-7") && message.contains("stop the service"),
            "{message}"
        );
        // Once the lease has run out, the worker is gone: the job moves, as `running`, and
        // a worker of the target takes it over.
        let snapshot = SourceSnapshot::take(&source, now + LEASE_MS + 1)
            .await
            .unwrap();
        let target = sqlite_in(to.path()).await;
        let moved = snapshot.copy_into(&target).await.unwrap();
        let jobs = moved.iter().find(|t| t.table == "jobs").unwrap();
        assert_eq!(jobs.rows, 1);
        let taken_over = storage_of(&target)
            .claim_job("here-1", &[JobKind::Evaluate], now + LEASE_MS + 1, LEASE_MS)
            .await
            .unwrap()
            .expect("the moved job, its lease expired");
        assert_eq!(taken_over.job.attempts, 2);
    }

    #[tokio::test]
    async fn a_target_that_holds_records_is_refused_and_keeps_them() {
        let (from, to) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
        let source = sqlite_in(from.path()).await;
        storage_of(&source)
            .enqueue_job(&new_job(None, None))
            .await
            .unwrap();
        let target = sqlite_in(to.path()).await;
        let mine = new_job(None, None);
        storage_of(&target).enqueue_job(&mine).await.unwrap();
        let snapshot = SourceSnapshot::take(&source, now_millis()).await.unwrap();
        let refused = snapshot.copy_into(&target).await.unwrap_err().to_string();
        assert!(
            refused.contains("is not empty") && refused.contains("jobs has 1 row"),
            "{refused}"
        );
        let kept = storage_of(&target)
            .list_jobs(&crate::service::storage::JobFilter {
                limit: 10,
                ..Default::default()
            })
            .await
            .unwrap();
        assert_eq!(kept.len(), 1);
        assert_eq!(kept[0].id, mine.id);
    }

    #[test]
    fn declared_types_of_both_schemas_map_to_the_copied_types() {
        for (declared, kind) in [
            ("TEXT", ColumnType::Text),
            ("text", ColumnType::Text),
            ("INTEGER", ColumnType::Integer),
            ("bigint", ColumnType::Integer),
            ("DOUBLE PRECISION", ColumnType::Double),
            ("double precision", ColumnType::Double),
            ("REAL", ColumnType::Double),
            ("BOOLEAN", ColumnType::Boolean),
            ("boolean", ColumnType::Boolean),
        ] {
            assert_eq!(ColumnType::of_declared("t", "c", declared).unwrap(), kind);
        }
        let error = ColumnType::of_declared("files", "content", "BLOB").unwrap_err();
        assert!(error.to_string().contains("files.content"), "{error}");
    }

    #[test]
    fn the_digest_tells_apart_rows_that_would_concatenate_alike() {
        let digest = |values: &[Value]| {
            let mut hasher = Sha256::new();
            values.iter().for_each(|v| v.digest_into(&mut hasher));
            hasher.finalize()
        };
        let ab = [Value::Text("ab".into()), Value::Text(String::new())];
        let a_b = [Value::Text("a".into()), Value::Text("b".into())];
        assert_ne!(digest(&ab), digest(&a_b));
        assert_ne!(
            digest(&[Value::Null]),
            digest(&[Value::Text(String::new())])
        );
        assert_ne!(
            digest(&[Value::Integer(1)]),
            digest(&[Value::Boolean(true)])
        );
        assert_ne!(
            digest(&[Value::Double(0.1)]),
            digest(&[Value::Double(f64::from_bits(0.1f64.to_bits() + 1))])
        );
    }
}
