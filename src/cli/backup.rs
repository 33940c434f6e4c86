//! `bearing-transfer backup DEST` and `bearing-transfer restore SOURCE`: a consistent copy
//! of a data directory, taken while the service runs, and bringing it back.
//!
//! The database is copied first, in one read transaction (SQLite's `VACUUM INTO`), which
//! other connections keep writing beside. Then every blob that copy references is copied,
//! its sha-256 checked against its name. Blobs are content-addressed and never change, and
//! a referenced blob is never removed (records of files are never deleted), so the blobs
//! read after the database snapshot are the ones it references, whatever the service
//! stores meanwhile. A backup is a directory:
//!
//! ```text
//! DEST/manifest.json              what, when, which software, how many blobs and bytes
//! DEST/bearing-transfer.sqlite3   the database
//! DEST/blobs/sha256/ab/abcd…      the referenced blobs
//! ```
//!
//! `restore` copies it into a data directory that has no database yet (checking every
//! blob's hash again), applies any newer migrations, and checks the database's integrity.
//!
//! Both are SQLite's: a PostgreSQL database is backed up with `pg_dump` (both commands
//! say so and stop).

use crate::service::blobs::BlobStore;
use crate::service::config::StorageConfig;
use crate::service::storage;
use anyhow::{Context, bail, ensure};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

const DATABASE_FILE: &str = "bearing-transfer.sqlite3";
const MANIFEST_FILE: &str = "manifest.json";
const FORMAT: &str = "bearing-transfer backup 1";

#[derive(Debug, clap::Args)]
pub struct BackupArgs {
    /// The directory to write the backup to; it must not exist yet, or be empty.
    pub dest: PathBuf,
    #[command(flatten)]
    pub storage: StorageConfig,
}

#[derive(Debug, clap::Args)]
pub struct RestoreArgs {
    /// A directory written by `bearing-transfer backup`.
    pub source: PathBuf,
    /// The data directory (and database) to restore into: its database must not exist yet.
    #[command(flatten)]
    pub storage: StorageConfig,
}

/// What a backup holds, written last: a backup without it is incomplete.
#[derive(Debug, Serialize, Deserialize)]
struct Manifest {
    format: String,
    software_version: String,
    /// RFC 3339.
    created_at: String,
    database: String,
    blob_count: usize,
    blob_bytes: u64,
}

/// Refuses an installation whose files are in an object store.
fn files_in_data_dir(config: &StorageConfig) -> anyhow::Result<()> {
    if let Some(store) = &config.blob_store {
        // The objects of a bucket are copied, versioned and replicated by the object store
        // itself, across sites if need be; copying them through one machine would be slower
        // and no more consistent.
        bail!(
            "backup and restore copy installations whose files are in the data directory; \
             the files of this one are in the object store {store}: keep them with the object \
             store's own versioning or replication (and back up the database beside them)"
        );
    }
    Ok(())
}

/// The SQLite file a configuration's database URL names.
fn database_path(config: &StorageConfig) -> anyhow::Result<PathBuf> {
    let url = config.effective_database_url();
    if url.starts_with("postgres:") || url.starts_with("postgresql:") {
        // A consistent copy of a PostgreSQL database while it is written is pg_dump's
        // (one snapshot for every table, the schema and sequences, restorable into any
        // version): the service does not imitate it.
        bail!(
            "backup and restore copy SQLite installations; back up a PostgreSQL database \
             with pg_dump (restore it with pg_restore) and copy the blob directory ({}) \
             beside it",
            config.blob_dir().display()
        );
    }
    let options: sqlx::sqlite::SqliteConnectOptions = url
        .parse()
        .with_context(|| format!("database URL {url:?}: backup and restore need sqlite://PATH"))?;
    Ok(options.get_filename().to_owned())
}

/// Copies `from` to `to` (a new file), checking that its content has the sha-256 `expected`
/// if one is given, and makes it durable. Returns its size.
fn copy_verified(from: &Path, to: &Path, expected: Option<&str>) -> anyhow::Result<u64> {
    let mut input =
        std::fs::File::open(from).with_context(|| format!("opening {}", from.display()))?;
    let parent = to.parent().expect("blob paths have a parent");
    std::fs::create_dir_all(parent)?;
    let temp = to.with_extension("partial");
    let mut output =
        std::fs::File::create(&temp).with_context(|| format!("creating {}", temp.display()))?;
    let (actual, size) = hashed_stream(&mut input, |chunk| output.write_all(chunk))?;
    output.sync_all()?;
    if let Some(expected) = expected
        && actual != expected
    {
        let _ = std::fs::remove_file(&temp);
        bail!(
            "{} is damaged: its content has sha-256 {actual}, not {expected}",
            from.display()
        );
    }
    std::fs::rename(&temp, to)?;
    std::fs::File::open(parent)?.sync_all()?;
    Ok(size)
}

/// Reads `input` to its end in 1 MiB chunks, handing each to `each`; returns the
/// content's sha-256 (hex) and length.
pub(super) fn hashed_stream(
    input: &mut impl Read,
    mut each: impl FnMut(&[u8]) -> std::io::Result<()>,
) -> std::io::Result<(String, u64)> {
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    let mut size = 0u64;
    loop {
        let n = input.read(&mut buffer)?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
        each(&buffer[..n])?;
        size += n as u64;
    }
    Ok((hex::encode(hasher.finalize()), size))
}

/// Copies the blobs `hashes` from one store to another, verified; returns (count, bytes).
fn copy_blobs(from: &BlobStore, to: &BlobStore, hashes: &[String]) -> anyhow::Result<(usize, u64)> {
    let mut bytes = 0;
    for sha256 in hashes {
        let source = from
            .path(sha256)
            .with_context(|| format!("{sha256:?} is not a content address"))?;
        let target = to.path(sha256).expect("the same address");
        bytes += copy_verified(&source, &target, Some(sha256))
            .with_context(|| format!("copying blob {sha256}"))?;
    }
    std::fs::File::open(to.root().join("sha256"))?.sync_all()?;
    Ok((hashes.len(), bytes))
}

/// A database file opened for reading only (a backup may sit on read-only media).
async fn read_only(path: &Path) -> anyhow::Result<sqlx::SqlitePool> {
    let options = sqlx::sqlite::SqliteConnectOptions::new()
        .filename(path)
        .read_only(true);
    sqlx::sqlite::SqlitePoolOptions::new()
        .max_connections(1)
        .connect_with(options)
        .await
        .with_context(|| format!("opening {}", path.display()))
}

/// The sha-256 of every file's content that a database references, sorted.
async fn referenced_blobs(database: &Path) -> anyhow::Result<Vec<String>> {
    let pool = read_only(database).await?;
    let hashes: Vec<String> =
        sqlx::query_scalar("SELECT DISTINCT sha256 FROM files ORDER BY sha256")
            .fetch_all(&pool)
            .await?;
    pool.close().await;
    Ok(hashes)
}

pub fn backup(args: BackupArgs) -> anyhow::Result<()> {
    let dest = &args.dest;
    // Before anything is created: an installation with its files in an object store, or
    // on PostgreSQL, is refused here.
    files_in_data_dir(&args.storage)?;
    database_path(&args.storage)?;
    if dest.exists() {
        ensure!(
            std::fs::read_dir(dest)?.next().is_none(),
            "{} exists and is not empty; back up into a new directory",
            dest.display()
        );
    }
    std::fs::create_dir_all(dest).with_context(|| format!("creating {}", dest.display()))?;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let source_db = database_path(&args.storage)?;
        ensure!(
            source_db.exists(),
            "there is no database at {} to back up",
            source_db.display()
        );
        let live = storage::connect(&args.storage).await?;
        let snapshot_path = dest.join(DATABASE_FILE);
        live.backup_into(&snapshot_path)
            .await
            .context("copying the database")?;
        let hashes = referenced_blobs(&snapshot_path).await?;
        let from = BlobStore::existing(args.storage.blob_dir());
        let to = BlobStore::open(dest.join("blobs"))?;
        let (blob_count, blob_bytes) = copy_blobs(&from, &to, &hashes)?;
        // An empty tmp/ came with opening the store; a backup has none.
        let _ = std::fs::remove_dir(dest.join("blobs/tmp"));
        let manifest = Manifest {
            format: FORMAT.to_owned(),
            software_version: crate::build_info::software_version(),
            created_at: time::OffsetDateTime::now_utc()
                .format(&time::format_description::well_known::Rfc3339)?,
            database: DATABASE_FILE.to_owned(),
            blob_count,
            blob_bytes,
        };
        let mut file = std::fs::File::create(dest.join(MANIFEST_FILE))?;
        serde_json::to_writer_pretty(&mut file, &manifest)?;
        file.write_all(b"\n")?;
        file.sync_all()?;
        std::fs::File::open(dest)?.sync_all()?;
        eprintln!(
            "backed up the database and {blob_count} blobs ({blob_bytes} bytes) to {}",
            dest.display()
        );
        Ok(())
    })
}

pub fn restore(args: RestoreArgs) -> anyhow::Result<()> {
    files_in_data_dir(&args.storage)?;
    let source = &args.source;
    let manifest: Manifest =
        serde_json::from_slice(&std::fs::read(source.join(MANIFEST_FILE)).with_context(|| {
            format!(
                "{} has no {MANIFEST_FILE}: not a complete backup",
                source.display()
            )
        })?)
        .context("reading the manifest")?;
    ensure!(
        manifest.format == FORMAT,
        "{} is a {:?}, not a {FORMAT:?}",
        source.display(),
        manifest.format
    );
    let target_db = database_path(&args.storage)?;
    ensure!(
        !target_db.exists(),
        "{} already has a database; restore into a new data directory",
        target_db.display()
    );
    std::fs::create_dir_all(args.storage.data_dir())?;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async {
        let database = source.join(&manifest.database);
        let hashes = referenced_blobs(&database).await?;
        ensure!(
            hashes.len() == manifest.blob_count,
            "the backup's database references {} blobs, its manifest says {}",
            hashes.len(),
            manifest.blob_count
        );
        let from = BlobStore::existing(source.join("blobs"));
        let to = BlobStore::open(args.storage.blob_dir())?;
        copy_blobs(&from, &to, &hashes)?;
        // The database last: a restore that stopped early leaves no database, and can
        // simply be run again.
        if let Some(parent) = target_db.parent() {
            std::fs::create_dir_all(parent)?;
        }
        copy_verified(&database, &target_db, None)?;
        let restored = storage::connect(&args.storage).await?;
        restored
            .migrate()
            .await
            .context("migrating the restored database")?;
        drop(restored);
        let pool = read_only(&target_db).await?;
        let check: String = sqlx::query_scalar("PRAGMA integrity_check")
            .fetch_one(&pool)
            .await?;
        pool.close().await;
        ensure!(
            check == "ok",
            "the restored database fails its integrity check: {check}"
        );
        eprintln!(
            "restored the database and {} blobs ({} bytes) of {} (taken {} by {}) into {}",
            manifest.blob_count,
            manifest.blob_bytes,
            source.display(),
            manifest.created_at,
            manifest.software_version,
            args.storage.data_dir().display()
        );
        Ok(())
    })
}
