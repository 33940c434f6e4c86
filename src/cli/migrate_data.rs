//! `bearing-transfer migrate-data`: moves a whole installation (every record of the
//! database and every blob it references) to another database and data directory, of
//! either backend, so a team that outgrows one machine keeps its history and provenance.
//!
//! Order of work, so that a failure never leaves the target half-filled:
//! 1. both databases are opened and migrated to this version's schema; the target must be
//!    empty;
//! 2. one snapshot of the source is read (refused while a live worker holds a job);
//! 3. every blob the snapshot references is copied into the target's blob directory, its
//!    sha-256 checked while copying and again on the copy (blobs already there are
//!    checked, not copied; with one shared data directory nothing is copied);
//! 4. the rows are copied in one transaction that commits only when every table's count
//!    and digest read back from the target equal the source's.
//!
//! A failure in step 4 leaves the copied blobs in the target's blob directory, unreferenced
//! (the service removes unreferenced blobs, and a second run reuses them).

use crate::service::blobs::BlobStore;
use crate::service::config::StorageConfig;
use crate::service::storage::transfer::{Database, SourceSnapshot, TableTransfer};
use anyhow::{Context, bail};
use serde::Serialize;
use sha2::{Digest, Sha256};
use std::io::Read;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    /// The database to move from: `sqlite://PATH` or `postgres://…`.
    #[arg(long)]
    from: String,
    /// The data directory whose `blobs/` the source's files are in.
    #[arg(long, default_value = "./data")]
    from_data_dir: PathBuf,
    /// The database to move to, empty (created and migrated if it is a new SQLite file; a
    /// PostgreSQL database must exist).
    #[arg(long)]
    to: String,
    /// The data directory to copy the blobs into; defaults to the source's (then nothing
    /// is copied: both databases use the same blobs).
    #[arg(long)]
    to_data_dir: Option<PathBuf>,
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
    let config = |url: &str, dir: &Path| {
        let mut config = StorageConfig::in_dir(dir);
        config.database_url = Some(url.to_owned());
        config
    };
    let (from_config, to_config) = (config(&args.from, &from_dir), config(&args.to, &to_dir));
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
        let blobs = copy_blobs(
            &from_config.blob_dir(),
            &to_config.blob_dir(),
            &snapshot.blobs,
        )?;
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
fn copy_blobs(from: &Path, to: &Path, hashes: &[String]) -> anyhow::Result<BlobReport> {
    let source = BlobStore::existing(from);
    let target = BlobStore::open(to).with_context(|| format!("opening {}", to.display()))?;
    let mut report = BlobReport::default();
    for sha256 in hashes {
        let there = target
            .path(sha256)
            .with_context(|| format!("the records name {sha256:?}, which is no content address"))?;
        if !there.exists() {
            let origin = source.path(sha256).expect("the same address");
            ensure_exists(&origin, sha256)?;
            super::backup::copy_verified(&origin, &there, Some(sha256))
                .with_context(|| format!("copying blob {sha256}"))?;
            report.copied += 1;
        }
        // The copy as it is now on the target's disk, or the blob found there.
        let (actual, size) = file_sha256(&there)?;
        if actual != *sha256 {
            bail!(
                "blob {} has the sha-256 {actual}, not its name: the target's blob store \
                 is damaged; nothing was written to the target database",
                there.display()
            );
        }
        report.referenced += 1;
        report.bytes += size;
    }
    Ok(report)
}

fn ensure_exists(path: &Path, sha256: &str) -> anyhow::Result<()> {
    if !path.exists() {
        bail!(
            "the source references blob {sha256}, but {} does not exist: is --from-data-dir \
             the source's data directory?",
            path.display()
        );
    }
    Ok(())
}

/// The sha-256 (hex) and size of a file's content.
fn file_sha256(path: &Path) -> anyhow::Result<(String, u64)> {
    let mut file =
        std::fs::File::open(path).with_context(|| format!("opening {}", path.display()))?;
    let mut hasher = Sha256::new();
    let mut buffer = vec![0u8; 1 << 20];
    let mut size = 0u64;
    loop {
        let n = file
            .read(&mut buffer)
            .with_context(|| format!("reading {}", path.display()))?;
        if n == 0 {
            break;
        }
        hasher.update(&buffer[..n]);
        size += n as u64;
    }
    Ok((hex::encode(hasher.finalize()), size))
}
