//! `bearing-transfer migrate-data`: moves a whole installation (every record of the
//! database and every blob it references) to another database and data directory, of
//! either backend, so a team that outgrows one machine keeps its history and provenance.
//!
//! Order of work, so that a failure never leaves the target half-filled:
//! 1. both databases are opened and migrated to this version's schema; the target must be
//!    empty;
//! 2. one snapshot of the source is read (refused while a live worker holds a job);
//! 3. every blob the snapshot references that the target's blob store lacks is copied
//!    into it (a directory or an object store, from either), its sha-256 computed while
//!    copying and compared with its name; then every referenced blob is checked in the
//!    target: re-hashed in a directory, listed in an object store (whose own upload
//!    checks the parts). With one store for both, nothing is copied;
//! 4. the rows are copied in one transaction that commits only when every table's count
//!    and digest read back from the target equal the source's.
//!
//! A failure in step 4 leaves the copied blobs in the target's blob store, unreferenced
//! (the service removes unreferenced blobs, and a second run reuses them).

use crate::service::app::open_blob_store;
use crate::service::blobs::BlobStore;
use crate::service::config::StorageConfig;
use crate::service::storage::transfer::{Database, SourceSnapshot, TableTransfer};
use anyhow::{Context, bail};
use bytes::Bytes;
use serde::Serialize;
use std::collections::HashSet;
use std::path::{Path, PathBuf};
use tokio::io::AsyncReadExt;

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The database to move from: `sqlite://PATH` or `postgres://…`.
    #[arg(long)]
    from: String,
    /// The data directory whose `blobs/` the source's files are in (with
    /// `--from-blob-store`, the cache they are downloaded through).
    #[arg(long, default_value = "./data")]
    from_data_dir: PathBuf,
    /// The object store the source's files are in (`s3://bucket/prefix`, as the
    /// service's `--blob-store`), if they are not in `--from-data-dir`.
    #[arg(long)]
    from_blob_store: Option<String>,
    /// The database to move to, empty (created and migrated if it is a new SQLite file; a
    /// PostgreSQL database must exist).
    #[arg(long)]
    to: String,
    /// The data directory to copy the blobs into; defaults to the source's (then nothing
    /// is copied: both databases use the same blobs).
    #[arg(long)]
    to_data_dir: Option<PathBuf>,
    /// The object store to copy the files into, if they are to live in one.
    #[arg(long)]
    to_blob_store: Option<String>,
}

/// What was moved, printed as JSON on stdout.
#[derive(Debug, Serialize)]
struct Report {
    from: String,
    to: String,
    tables: Vec<TableTransfer>,
    blobs: BlobReport,
}

#[derive(Debug, Default, Serialize)]
struct BlobReport {
    /// Blobs the records reference, all present in the target with their sha-256.
    referenced: usize,
    bytes: u64,
    /// Of those, copied now (the others were there already).
    copied: usize,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let from_dir = args.from_data_dir.clone();
    let to_dir = args.to_data_dir.clone().unwrap_or_else(|| from_dir.clone());
    let config = |url: &str, dir: &Path, blob_store: &Option<String>| {
        let mut config = StorageConfig::in_dir(dir);
        config.database_url = Some(url.to_owned());
        config.blob_store = blob_store.clone();
        config
    };
    let from_config = config(&args.from, &from_dir, &args.from_blob_store);
    let to_config = config(&args.to, &to_dir, &args.to_blob_store);
    if from_config.effective_database_url() == to_config.effective_database_url() {
        bail!("--from and --to name the same database");
    }
    let runtime = tokio::runtime::Runtime::new()?;
    let report = runtime.block_on(async {
        let source = Database::open(&from_config)
            .await
            .context("opening the source")?;
        std::fs::create_dir_all(&to_dir)
            .with_context(|| format!("creating the data directory {}", to_dir.display()))?;
        let target = Database::open(&to_config)
            .await
            .context("opening the target")?;
        let snapshot = SourceSnapshot::take(&source, crate::service::time::now_millis()).await?;
        let from_blobs = open_blob_store(&from_config).await?;
        let to_blobs = open_blob_store(&to_config).await?;
        let blobs = copy_blobs(&from_blobs, &to_blobs, &snapshot.blobs).await?;
        let tables = snapshot.copy_into(&target).await?;
        anyhow::Ok(Report {
            from: source.label().to_owned(),
            to: target.label().to_owned(),
            tables,
            blobs,
        })
    })?;
    let rows: u64 = report.tables.iter().map(|t| t.rows).sum();
    eprintln!(
        "moved {rows} rows in {} tables and {} blobs ({} bytes, {} copied) from {} to {}; \
         counts and sha-256 verified",
        report.tables.len(),
        report.blobs.referenced,
        report.blobs.bytes,
        report.blobs.copied,
        report.from,
        report.to
    );
    println!("{}", serde_json::to_string_pretty(&report)?);
    Ok(())
}

/// Makes every blob of `hashes` present and intact in `to` (which may be `from` itself).
async fn copy_blobs(
    from: &BlobStore,
    to: &BlobStore,
    hashes: &[String],
) -> anyhow::Result<BlobReport> {
    let present: HashSet<String> = to
        .stored()
        .await
        .context("listing the target's blobs")?
        .into_iter()
        .collect();
    let mut report = BlobReport::default();
    for sha256 in hashes {
        if !present.contains(sha256) {
            copy_blob(from, to, sha256)
                .await
                .with_context(|| format!("copying blob {sha256}"))?;
            report.copied += 1;
        }
    }
    // What the target holds now: in a directory each file re-hashed; in an object store
    // each address listed (its bytes were hashed on the way in, and the store checks the
    // parts it receives).
    // Listed once, and only where there is no file to re-hash.
    let listed: HashSet<String> = match to.object_store_url() {
        Some(_) => to.stored().await?.into_iter().collect(),
        None => HashSet::new(),
    };
    for sha256 in hashes {
        if to.object_store_url().is_none() {
            let path = to.path(sha256).expect("a content address");
            let (actual, size) = file_sha256(&path)?;
            if actual != *sha256 {
                bail!(
                    "blob {} has the sha-256 {actual}, not its name: the target's blob \
                     store is damaged; nothing was written to the target database",
                    path.display()
                );
            }
            report.bytes += size;
        } else {
            if !listed.contains(sha256) {
                bail!("blob {sha256} is not in the target's object store after copying it");
            }
            report.bytes += std::fs::metadata(to.local_path(sha256).await?)?.len();
        }
        report.referenced += 1;
    }
    Ok(report)
}

/// Streams one blob from `from` into `to` by the service's own upload path (multipart
/// into an object store), refusing content whose sha-256 is not its name.
async fn copy_blob(from: &BlobStore, to: &BlobStore, sha256: &str) -> anyhow::Result<()> {
    let origin = from.local_path(sha256).await.map_err(|e| {
        if e.is_not_found() {
            anyhow::anyhow!(
                "the source references blob {sha256}, which its blob store does not have: \
                 are --from-data-dir and --from-blob-store the source's?"
            )
        } else {
            anyhow::Error::new(e)
        }
    })?;
    let mut file = tokio::fs::File::open(&origin).await.map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            anyhow::anyhow!(
                "the source references blob {sha256}, but {} does not exist: is \
                     --from-data-dir the source's data directory?",
                origin.display()
            )
        } else {
            anyhow::Error::new(e).context(format!("opening {}", origin.display()))
        }
    })?;
    let mut upload = to.begin(u64::MAX).await?;
    loop {
        let mut buffer = vec![0u8; 1 << 20];
        let n = file.read(&mut buffer).await?;
        if n == 0 {
            break;
        }
        buffer.truncate(n);
        upload.write(Bytes::from(buffer)).await?;
    }
    let received = upload.finish().await?;
    if received.sha256 != sha256 {
        // Dropped, not committed: the target keeps nothing of it.
        bail!(
            "{} is damaged: its content has sha-256 {}, not {sha256}",
            origin.display(),
            received.sha256
        );
    }
    received.commit().await?;
    Ok(())
}

/// The sha-256 (hex) and size of a file's content.
fn file_sha256(path: &Path) -> anyhow::Result<(String, u64)> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    super::backup::hashed_stream(&mut file, |_| Ok(()))
        .with_context(|| format!("reading {}", path.display()))
}
