//! The content-addressed blob store for uploaded files, on one of two backends: a local
//! directory (the default) or an S3-compatible object store ([`object`]) that every
//! machine of an installation reaches.
//!
//! Layout of the local directory: `sha256/<first two hex digits>/<all 64 hex digits>` for
//! stored blobs (with an object store: the cache of blobs used on this machine), `tmp/` for
//! uploads in progress, `serve.lock` held by every `serve` using the directory. An upload
//! is hashed as it arrives and written to a temporary file with asynchronous writes
//! (`tokio::fs`): a write occupies a thread of the runtime's blocking pool only while the
//! kernel copies its bytes, so a client that stalls holds a file descriptor and nothing
//! else, and a thousand slow uploads do not take the threads that downloads need (job
//! computations have threads of their own, see `jobs::compute`). With an object store the
//! same bytes also go out as a multipart upload while they arrive. When the body ends the
//! file is fsynced; once the caller has accepted the content it is renamed to its address
//! and the directory fsynced (and the shard's parent, when the shard directory is new).
//! Storing bytes that are already there is a no-op. Dropping an unfinished upload removes
//! its temporary file (and aborts its multipart upload), so an aborted or rejected upload
//! leaves nothing behind; a crash's leftovers are removed at the next start of a single
//! `serve` ([`BlobStore::claim`]), or by the periodic sweep once they are stale.

pub mod object;

pub use object::testing;

use bytes::Bytes;
use object::{ObjectBlobs, RemoteTemp, RemoteUpload};
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};
use tokio::io::AsyncWriteExt;

/// Temporary files untouched for this long are leftovers of a crash (an upload in progress
/// writes at least every `--upload-idle-timeout-secs`, or is cut off).
pub const STALE_TEMP_AGE: Duration = Duration::from_secs(3600);

/// What went wrong in the blob store.
#[derive(Debug, thiserror::Error)]
pub enum BlobError {
    /// The upload exceeded the size limit; nothing was kept.
    #[error("the upload exceeds the limit of {limit_bytes} bytes")]
    TooLarge { limit_bytes: u64 },
    /// The local directory (the store, or the object store's cache) failed.
    #[error("blob store I/O: {0}")]
    Io(#[from] io::Error),
    /// A request to the object store failed; `what` says which, on which key and bucket.
    #[error("object store: {what}: {source}")]
    ObjectStore {
        what: String,
        source: object_store::Error,
    },
    /// The object store settings are not usable.
    #[error("{0}")]
    Config(String),
}

impl BlobError {
    /// Whether the store failed because its file system is full (or over its quota).
    pub fn is_disk_full(&self) -> bool {
        matches!(self, BlobError::Io(e) if is_disk_full(e))
    }

    /// Whether the blob asked for is not stored.
    pub fn is_not_found(&self) -> bool {
        matches!(self, BlobError::Io(e) if e.kind() == io::ErrorKind::NotFound)
    }
}

/// Whether an I/O error says the file system is full or the quota exhausted.
pub fn is_disk_full(error: &io::Error) -> bool {
    error.kind() == io::ErrorKind::StorageFull
        || rustix::io::Errno::from_io_error(error) == Some(rustix::io::Errno::DQUOT)
}

/// Bytes free for unprivileged writers on the file system holding `path`.
pub fn free_bytes(path: &Path) -> io::Result<u64> {
    let stat = rustix::fs::statvfs(path)?;
    Ok(stat.f_bavail.saturating_mul(stat.f_frsize))
}

/// Whether `name` is a sha-256 in 64 lower-case hex digits (the only valid addresses).
fn is_sha256(name: &str) -> bool {
    name.len() == 64
        && name
            .bytes()
            .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b))
}

/// The blob store: a local directory, with or without an object store behind it. Every
/// upload passes through the directory (its temporary file is what the content checks
/// read), and jobs and downloads read blobs from it: with an object store it holds the
/// cache of the blobs this machine used, so its free space still matters.
#[derive(Debug, Clone)]
pub struct BlobStore {
    local: LocalFiles,
    /// `None`: the directory is the store.
    remote: Option<Arc<ObjectBlobs>>,
}

/// The directory layout (`sha256/`, `tmp/`) and the operations on it.
#[derive(Debug, Clone)]
pub(crate) struct LocalFiles {
    root: PathBuf,
}

/// A `serve`'s hold on the store (a shared lock on `serve.lock`), kept while it runs.
#[derive(Debug)]
pub struct ServeLock {
    file: std::fs::File,
    /// No other `serve` held the store's directory when this one started, so nothing in
    /// `tmp/` was in progress and nothing was being committed on this machine.
    pub alone: bool,
}

impl BlobStore {
    /// Opens (creating) the store in the directory `root`.
    pub fn open(root: impl Into<PathBuf>) -> io::Result<Self> {
        let local = LocalFiles::open(root.into())?;
        Ok(Self {
            local,
            remote: None,
        })
    }

    /// Opens the object store at `url` (`s3://bucket/prefix`; endpoint, region and
    /// credentials from the `AWS_*` environment variables) with its cache and upload
    /// temporaries in the directory `cache_root`, the cache kept below `cache_limit_bytes`.
    pub async fn open_object_store(
        url: &str,
        cache_root: impl Into<PathBuf>,
        cache_limit_bytes: u64,
    ) -> Result<Self, BlobError> {
        let local = LocalFiles::open(cache_root.into())?;
        let remote = ObjectBlobs::connect(url, cache_limit_bytes).await?;
        Ok(Self {
            local,
            remote: Some(Arc::new(remote)),
        })
    }

    /// The store in the directory `root` as it is, creating nothing (for reading a backup).
    pub fn existing(root: impl Into<PathBuf>) -> Self {
        Self {
            local: LocalFiles { root: root.into() },
            remote: None,
        }
    }

    /// The local directory: the store itself, or the object store's cache.
    pub fn root(&self) -> &Path {
        &self.local.root
    }

    /// The object store's URL, when the blobs live in one.
    pub fn object_store_url(&self) -> Option<&str> {
        self.remote.as_deref().map(ObjectBlobs::url)
    }

    /// Takes this process's hold on the store's directory. When no other `serve` holds it,
    /// the hold is exclusive for a moment, during which `alone` work (removing every
    /// temporary, collecting unreferenced blobs) is safe; the caller does it and then calls
    /// [`ServeLock::share`]. With an object store, other machines are not covered: its
    /// sweeps go by age instead (see [`object`]).
    pub fn claim(&self) -> io::Result<ServeLock> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(self.local.root.join("serve.lock"))?;
        let alone = match file.try_lock() {
            Ok(()) => true,
            Err(std::fs::TryLockError::WouldBlock) => {
                file.lock_shared()?;
                false
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(e),
        };
        Ok(ServeLock { file, alone })
    }

    /// Removes temporaries: all local ones (`older_than` `None`: only when this `serve`
    /// is alone with the directory), or those untouched for `older_than`; in an object
    /// store only stale ones in any case. Returns how many.
    pub async fn remove_temporaries(
        &self,
        older_than: Option<Duration>,
    ) -> Result<usize, BlobError> {
        let mut removed = self.local.remove_temporaries(older_than)?;
        if let Some(remote) = &self.remote {
            removed += remote
                .remove_temporaries(older_than.unwrap_or_default().max(STALE_TEMP_AGE))
                .await?;
        }
        Ok(removed)
    }

    /// Every stored blob's sha-256.
    pub async fn stored(&self) -> Result<Vec<String>, BlobError> {
        match &self.remote {
            None => Ok(self.local.stored()?),
            Some(remote) => remote.stored().await,
        }
    }

    /// Removes the stored blobs no record references (committed by an upload that crashed
    /// before its record was written). Only while alone with the store; in an object store
    /// only those older than [`STALE_TEMP_AGE`]. Returns how many.
    pub async fn collect_unreferenced(
        &self,
        referenced: &HashSet<String>,
    ) -> Result<usize, BlobError> {
        match &self.remote {
            None => {
                let mut removed = 0;
                for sha256 in self.local.stored()? {
                    if !referenced.contains(&sha256) {
                        self.local.remove(&sha256)?;
                        removed += 1;
                    }
                }
                Ok(removed)
            }
            Some(remote) => {
                remote
                    .collect_unreferenced(referenced, &self.local, STALE_TEMP_AGE)
                    .await
            }
        }
    }

    /// Removes one stored blob (missing is fine), and its cached copy.
    pub async fn remove(&self, sha256: &str) -> Result<(), BlobError> {
        if !is_sha256(sha256) {
            return Ok(());
        }
        if let Some(remote) = &self.remote {
            remote.remove(sha256).await?;
        }
        Ok(self.local.remove(sha256)?)
    }

    /// Where the blob with this sha-256 (64 lower-case hex digits) lives in the local
    /// directory (with an object store: its place in the cache, which may be empty; see
    /// [`BlobStore::local_path`]); `None` for anything that is not such a digest.
    pub fn path(&self, sha256: &str) -> Option<PathBuf> {
        is_sha256(sha256).then(|| self.local.address(sha256))
    }

    /// A file on this machine with the blob's bytes: the blob itself, or its cached copy,
    /// downloaded from the object store (and its sha-256 checked) if this machine has none.
    /// A blob that is not stored is an error for which [`BlobError::is_not_found`] holds.
    pub async fn local_path(&self, sha256: &str) -> Result<PathBuf, BlobError> {
        let path = self.path(sha256).ok_or_else(|| {
            BlobError::Io(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{sha256:?} is not a sha-256"),
            ))
        })?;
        match &self.remote {
            None => Ok(path),
            Some(remote) => remote.cached(&self.local, sha256).await,
        }
    }

    /// Opens a stored blob for reading.
    pub async fn open_blob(&self, sha256: &str) -> Result<tokio::fs::File, BlobError> {
        let path = self.local_path(sha256).await?;
        Ok(tokio::fs::File::open(path).await?)
    }

    /// Starts an upload of at most `limit_bytes`.
    pub async fn begin(&self, limit_bytes: u64) -> Result<Upload, BlobError> {
        let temp = tempfile::Builder::new()
            .prefix("upload-")
            .tempfile_in(self.local.temporaries())?;
        let (file, temp_path) = temp.into_parts();
        let remote = match &self.remote {
            None => None,
            Some(remote) => Some(remote.begin().await?),
        };
        Ok(Upload {
            store: self.clone(),
            temp_path: Some(temp_path),
            file: Some(tokio::fs::File::from_std(file)),
            remote,
            hasher: Sha256::new(),
            written: 0,
            writeback_at: WRITEBACK_EVERY,
            limit_bytes,
        })
    }
}

impl LocalFiles {
    fn open(root: PathBuf) -> io::Result<Self> {
        std::fs::create_dir_all(root.join("sha256"))?;
        std::fs::create_dir_all(root.join("tmp"))?;
        Ok(Self { root })
    }

    fn temporaries(&self) -> PathBuf {
        self.root.join("tmp")
    }

    /// The path of a valid sha-256's blob.
    fn address(&self, sha256: &str) -> PathBuf {
        self.root.join("sha256").join(&sha256[..2]).join(sha256)
    }

    fn remove_temporaries(&self, older_than: Option<Duration>) -> io::Result<usize> {
        let mut removed = 0;
        let now = SystemTime::now();
        for entry in std::fs::read_dir(self.temporaries())? {
            let entry = entry?;
            // A `worker` in the same directory, which holds no `serve.lock`, may be
            // downloading into the cache: its temporaries go only once they are stale.
            let download = entry.file_name().to_string_lossy().starts_with("download-");
            let older_than = match older_than {
                None if download => Some(STALE_TEMP_AGE),
                other => other,
            };
            if let Some(age) = older_than {
                let modified = entry.metadata()?.modified()?;
                if now.duration_since(modified).unwrap_or_default() < age {
                    continue;
                }
            }
            match std::fs::remove_file(entry.path()) {
                Ok(()) => removed += 1,
                // Finished (persisted or dropped) meanwhile.
                Err(e) if e.kind() == io::ErrorKind::NotFound => {}
                Err(e) => return Err(e),
            }
        }
        Ok(removed)
    }

    /// Every blob in the directory: sha-256, size and last use.
    fn listed(&self) -> io::Result<Vec<(String, u64, SystemTime)>> {
        let mut blobs = Vec::new();
        for shard in std::fs::read_dir(self.root.join("sha256"))? {
            let shard = shard?;
            if !shard.file_type()?.is_dir() {
                continue;
            }
            for blob in std::fs::read_dir(shard.path())? {
                let blob = blob?;
                let name = blob.file_name();
                if let Some(name) = name.to_str().filter(|n| is_sha256(n)) {
                    let meta = match blob.metadata() {
                        Ok(meta) => meta,
                        // Removed meanwhile (an eviction beside this one).
                        Err(e) if e.kind() == io::ErrorKind::NotFound => continue,
                        Err(e) => return Err(e),
                    };
                    blobs.push((name.to_owned(), meta.len(), meta.modified()?));
                }
            }
        }
        Ok(blobs)
    }

    fn stored(&self) -> io::Result<Vec<String>> {
        Ok(self.listed()?.into_iter().map(|(sha, ..)| sha).collect())
    }

    /// Removes a valid sha-256's blob (missing is fine).
    fn remove(&self, sha256: &str) -> io::Result<()> {
        match std::fs::remove_file(self.address(sha256)) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }

    /// Moves a complete, fsynced temporary to the address `sha256`, durably. Returns
    /// whether it was new (if not, the temporary is removed).
    async fn persist(
        &self,
        temp_path: tempfile::TempPath,
        sha256: &str,
    ) -> Result<bool, BlobError> {
        let target = self.address(sha256);
        tokio::task::spawn_blocking(move || -> io::Result<bool> {
            let dir = target.parent().expect("blob paths have a parent");
            if target.exists() {
                return Ok(false); // Dropping temp_path removes the duplicate.
            }
            if !dir.exists() {
                match std::fs::create_dir(dir) {
                    Err(e) if e.kind() != io::ErrorKind::AlreadyExists => return Err(e),
                    _ => {}
                }
                // The new shard's own entry must survive a power cut too.
                let shards = dir.parent().expect("shards have a parent");
                std::fs::File::open(shards)?.sync_all()?;
            }
            temp_path.persist(&target).map_err(|e| e.error)?;
            // Make the new directory entry durable too.
            std::fs::File::open(dir)?.sync_all()?;
            Ok(true)
        })
        .await
        .map_err(|join| BlobError::Io(io::Error::other(format!("blob commit panicked: {join}"))))?
        .map_err(BlobError::Io)
    }

    /// Removes the least recently used blobs but `keep` and those used within `grace`
    /// until the directory holds at most `limit_bytes` (a cache: the object store keeps
    /// every blob). A blob a job or a download has open stays readable to it: removing a
    /// name does not end an open file.
    fn evict(&self, limit_bytes: u64, keep: &Path, grace: Duration) -> io::Result<()> {
        let mut blobs = self.listed()?;
        let mut total: u64 = blobs.iter().map(|(_, size, _)| size).sum();
        if total <= limit_bytes {
            return Ok(());
        }
        let recent = SystemTime::now() - grace;
        blobs.sort_by_key(|(_, _, used)| *used);
        for (sha256, size, used) in blobs {
            if total <= limit_bytes || used > recent {
                break;
            }
            if self.address(&sha256) == keep {
                continue;
            }
            self.remove(&sha256)?;
            total -= size;
        }
        Ok(())
    }
}

impl ServeLock {
    /// Ends the moment of exclusive hold: other `serve`s may start beside this one.
    pub fn share(&self) -> io::Result<()> {
        if self.alone {
            self.file.lock_shared()?;
        }
        Ok(())
    }
}

/// Writeback of the file so far is started every this many bytes.
const WRITEBACK_EVERY: u64 = 16 << 20;

/// Starts writing the file's dirty pages to disk without waiting for it, so that the fsync
/// at the end has little left to flush instead of the whole upload.
#[cfg(target_os = "linux")]
async fn start_writeback(file: &tokio::fs::File) {
    use std::os::fd::AsRawFd;
    let fd = file.as_raw_fd();
    let _ = tokio::task::spawn_blocking(move || {
        // SAFETY: sync_file_range reads only its integer arguments and the descriptor,
        // which stays open: the caller holds the file until this call has returned (it
        // awaits it). Its result is only a hint: a failure leaves the work to the final
        // fsync, whose error is reported.
        unsafe {
            libc::sync_file_range(fd, 0, 0, libc::SYNC_FILE_RANGE_WRITE);
        }
    })
    .await;
}

#[cfg(not(target_os = "linux"))]
async fn start_writeback(_file: &tokio::fs::File) {}

/// An upload in progress. Dropping it before [`Received::commit`] removes its data.
#[derive(Debug)]
pub struct Upload {
    store: BlobStore,
    temp_path: Option<tempfile::TempPath>,
    file: Option<tokio::fs::File>,
    /// The multipart upload to the object store, if there is one.
    remote: Option<RemoteUpload>,
    hasher: Sha256,
    written: u64,
    writeback_at: u64,
    limit_bytes: u64,
}

impl Upload {
    /// Appends a chunk. Fails with [`BlobError::TooLarge`] as soon as the limit is passed.
    pub async fn write(&mut self, chunk: Bytes) -> Result<(), BlobError> {
        let written = self.written.saturating_add(chunk.len() as u64);
        if written > self.limit_bytes {
            return Err(BlobError::TooLarge {
                limit_bytes: self.limit_bytes,
            });
        }
        if chunk.is_empty() {
            return Ok(());
        }
        self.hasher.update(&chunk);
        let file = self.file.as_mut().expect("write after finish");
        file.write_all(&chunk).await?;
        if let Some(remote) = &mut self.remote {
            remote.write(chunk).await?;
        }
        self.written = written;
        if self.written >= self.writeback_at {
            start_writeback(self.file.as_ref().expect("write after finish")).await;
            self.writeback_at = self.written + WRITEBACK_EVERY;
        }
        Ok(())
    }

    /// Bytes received so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Ends the upload: all bytes are on disk (fsynced) under a temporary name, hashed,
    /// and in the object store under a temporary key.
    pub async fn finish(mut self) -> Result<Received, BlobError> {
        let mut file = self.file.take().expect("finish once");
        file.flush().await?;
        file.sync_all().await?;
        drop(file);
        let remote = match self.remote.take() {
            None => None,
            Some(remote) => Some(remote.finish().await?),
        };
        Ok(Received {
            store: self.store.clone(),
            temp_path: self.temp_path.take().expect("finish once"),
            remote,
            sha256: hex::encode(std::mem::take(&mut self.hasher).finalize()),
            size_bytes: self.written,
        })
    }
}

/// A complete upload, not yet in the store: the caller may inspect it ([`Received::path`])
/// and then [`commit`](Received::commit) it, or drop it to discard it.
#[derive(Debug)]
pub struct Received {
    store: BlobStore,
    temp_path: tempfile::TempPath,
    remote: Option<RemoteTemp>,
    /// The content's sha-256, 64 lower-case hex digits: its address.
    pub sha256: String,
    /// The content's length.
    pub size_bytes: u64,
}

impl Received {
    /// The temporary file, for validating the content before committing it.
    pub fn path(&self) -> &Path {
        &self.temp_path
    }

    /// Moves the content to its address. Returns whether it was new (the same bytes may
    /// have been stored before, which makes this a no-op). With an object store the file
    /// goes into the cache: the jobs that follow an upload read it at once.
    pub async fn commit(self) -> Result<bool, BlobError> {
        let Received {
            store,
            temp_path,
            remote,
            sha256,
            ..
        } = self;
        match (remote, &store.remote) {
            (Some(temp), Some(blobs)) => {
                let new = temp.commit(&sha256).await?;
                store.local.persist(temp_path, &sha256).await?;
                blobs
                    .evict(&store.local, &store.local.address(&sha256))
                    .await?;
                Ok(new)
            }
            _ => store.local.persist(temp_path, &sha256).await,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sha_hex(bytes: &[u8]) -> String {
        hex::encode(Sha256::digest(bytes))
    }

    fn temp_count(root: &Path) -> usize {
        std::fs::read_dir(root.join("tmp")).unwrap().count()
    }

    /// A store on each backend there is to test: the local directory always, the object
    /// store when the environment names a test bucket (a prefix of its own per store).
    async fn backends() -> Vec<(BlobStore, tempfile::TempDir)> {
        backends_with_cache(u64::MAX).await
    }

    /// The same, the object store's cache kept below `cache_limit_bytes` without grace.
    async fn backends_with_cache(cache_limit_bytes: u64) -> Vec<(BlobStore, tempfile::TempDir)> {
        let local = tempfile::tempdir().unwrap();
        let mut stores = vec![(BlobStore::open(local.path()).unwrap(), local)];
        let name = format!("unit-{}", uuid::Uuid::new_v4());
        if let Some(url) = testing::store_url(&name) {
            let cache = tempfile::tempdir().unwrap();
            let mut store = BlobStore::open_object_store(&url, cache.path(), cache_limit_bytes)
                .await
                .unwrap_or_else(|e| panic!("the test object store {url}: {e}"));
            if cache_limit_bytes < u64::MAX {
                let remote = store.remote.as_mut().expect("an object store");
                Arc::get_mut(remote)
                    .expect("not shared yet")
                    .without_cache_grace();
            }
            stores.push((store, cache));
        } else {
            eprintln!(
                "object store backend skipped: set {}=s3://BUCKET (and AWS_ENDPOINT and the \
                 like) to run it",
                testing::BLOB_STORE_VAR
            );
        }
        stores
    }

    async fn store_bytes(store: &BlobStore, content: &[u8]) -> (String, bool) {
        let mut upload = store.begin(u64::MAX).await.unwrap();
        for chunk in content.chunks(64 << 10) {
            upload.write(Bytes::copy_from_slice(chunk)).await.unwrap();
        }
        let received = upload.finish().await.unwrap();
        let sha256 = received.sha256.clone();
        (sha256, received.commit().await.unwrap())
    }

    /// Every blob file and temporary in the directory.
    fn local_files(root: &Path) -> Vec<PathBuf> {
        let mut files = walk(&root.join("sha256"));
        files.extend(walk(&root.join("tmp")));
        files
    }

    /// Waits (a few seconds at most) for the background clean-up of discarded uploads,
    /// then says what the bucket holds under the store's prefix: its keys, and how many
    /// multipart uploads are open.
    async fn remote_leftovers(store: &BlobStore) -> (Vec<String>, Option<usize>) {
        let remote = store.remote.as_ref().expect("an object store");
        let deadline = std::time::Instant::now() + Duration::from_secs(10);
        loop {
            let keys = remote.keys().await;
            let open = remote.open_multipart_uploads().await;
            let clean = keys.is_empty() && open.unwrap_or(0) == 0;
            if clean || std::time::Instant::now() > deadline {
                return (keys, open);
            }
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    }

    #[tokio::test]
    async fn stores_by_content_and_is_idempotent() {
        for (store, dir) in backends().await {
            let content = b"direction sets, faces I and II".repeat(1000);
            for expected_new in [true, false] {
                let mut upload = store.begin(1 << 20).await.unwrap();
                for chunk in content.chunks(777) {
                    upload.write(Bytes::copy_from_slice(chunk)).await.unwrap();
                }
                let received = upload.finish().await.unwrap();
                assert_eq!(received.sha256, sha_hex(&content));
                assert_eq!(received.size_bytes, content.len() as u64);
                assert_eq!(std::fs::read(received.path()).unwrap(), content);
                assert_eq!(received.commit().await.unwrap(), expected_new);
            }
            let sha256 = sha_hex(&content);
            let stored = std::fs::read(store.local_path(&sha256).await.unwrap()).unwrap();
            assert_eq!(stored, content);
            assert_eq!(store.stored().await.unwrap(), vec![sha256.clone()]);
            assert_eq!(temp_count(dir.path()), 0);
            if let Some(remote) = &store.remote {
                assert_eq!(remote.keys().await, vec![format!("sha256/{sha256}")]);
                // Another machine, with an empty cache, downloads it.
                std::fs::remove_file(store.path(&sha256).unwrap()).unwrap();
                let fetched = store.local_path(&sha256).await.unwrap();
                assert_eq!(std::fs::read(fetched).unwrap(), content);
                assert_eq!(temp_count(dir.path()), 0);
            }
        }
    }

    #[tokio::test]
    async fn uploads_of_several_parts_and_empty_ones_round_trip() {
        for (store, _dir) in backends().await {
            // Three parts of a multipart upload, the last one short.
            let large: Vec<u8> = (0..(2 * object::PART_BYTES + 12345))
                .map(|i| (i % 251) as u8)
                .collect();
            for content in [large.as_slice(), b""] {
                let (sha256, new) = store_bytes(&store, content).await;
                assert!(new);
                assert_eq!(sha256, sha_hex(content));
                if store.remote.is_some() {
                    // Read back from the bucket, not from the copy the commit cached.
                    std::fs::remove_file(store.path(&sha256).unwrap()).unwrap();
                }
                let read = std::fs::read(store.local_path(&sha256).await.unwrap()).unwrap();
                assert!(read == content, "{} bytes read back", read.len());
            }
        }
    }

    #[tokio::test]
    async fn over_the_limit_and_aborted_uploads_leave_nothing() {
        for (store, dir) in backends().await {
            let mut upload = store.begin(10).await.unwrap();
            upload
                .write(Bytes::from_static(b"0123456789"))
                .await
                .unwrap();
            let error = upload.write(Bytes::from_static(b"!")).await.unwrap_err();
            assert!(matches!(error, BlobError::TooLarge { limit_bytes: 10 }));
            drop(upload);

            // Past the first part of a multipart upload, then abandoned.
            let mut aborted = store.begin(1 << 30).await.unwrap();
            let part = Bytes::from(vec![7u8; object::PART_BYTES + 1]);
            aborted.write(part).await.unwrap();
            aborted
                .write(Bytes::from_static(b"half a file"))
                .await
                .unwrap();
            drop(aborted);

            let received = {
                let mut upload = store.begin(1000).await.unwrap();
                upload.write(Bytes::from_static(b"rejected")).await.unwrap();
                upload.finish().await.unwrap()
            };
            drop(received);

            let files = local_files(dir.path());
            assert!(files.is_empty(), "unexpected files {files:?}");
            if store.remote.is_some() {
                let (keys, open) = remote_leftovers(&store).await;
                assert!(keys.is_empty(), "unexpected objects {keys:?}");
                assert_eq!(open.unwrap_or(0), 0, "multipart uploads left open");
            }
        }
    }

    #[tokio::test]
    async fn removed_blobs_are_gone_and_missing_ones_are_not_found() {
        for (store, _dir) in backends().await {
            let (sha256, _) = store_bytes(&store, b"a net revision").await;
            store.remove(&sha256).await.unwrap();
            store.remove(&sha256).await.unwrap(); // Missing is fine.
            assert!(store.stored().await.unwrap().is_empty());
            if store.remote.is_some() {
                let error = store.local_path(&sha256).await.unwrap_err();
                assert!(error.is_not_found(), "{error}");
                assert!(error.to_string().contains(&sha256), "{error}");
                assert!(remote_leftovers(&store).await.0.is_empty());
            }
            assert!(!store.path(&sha256).unwrap().exists());
            let error = store.open_blob(&sha256).await.unwrap_err();
            assert!(error.is_not_found(), "{error}");
        }
    }

    #[tokio::test]
    async fn sweeps_remove_temporaries_and_unreferenced_blobs() {
        let dir = tempfile::tempdir().unwrap();
        let store = BlobStore::open(dir.path()).unwrap();
        let mut kept = store.begin(100).await.unwrap();
        kept.write(Bytes::from_static(b"kept")).await.unwrap();
        let kept = kept.finish().await.unwrap();
        let kept_sha = kept.sha256.clone();
        kept.commit().await.unwrap();
        let mut orphan = store.begin(100).await.unwrap();
        orphan.write(Bytes::from_static(b"orphan")).await.unwrap();
        orphan.finish().await.unwrap().commit().await.unwrap();
        // A crash's leftover: a temporary nobody removes.
        let (_, leftover) = tempfile::Builder::new()
            .prefix("upload-")
            .tempfile_in(dir.path().join("tmp"))
            .unwrap()
            .keep()
            .unwrap();
        assert!(leftover.exists());
        assert_eq!(
            store
                .remove_temporaries(Some(STALE_TEMP_AGE))
                .await
                .unwrap(),
            0
        );
        assert_eq!(store.remove_temporaries(None).await.unwrap(), 1);
        assert_eq!(temp_count(dir.path()), 0);
        let referenced = HashSet::from([kept_sha.clone()]);
        assert_eq!(store.collect_unreferenced(&referenced).await.unwrap(), 1);
        assert_eq!(store.stored().await.unwrap(), vec![kept_sha]);
    }

    #[tokio::test]
    async fn the_object_store_collects_only_unreferenced_blobs_that_are_old_enough() {
        for (store, _dir) in backends().await {
            let Some(remote) = store.remote.clone() else {
                continue;
            };
            let (kept, _) = store_bytes(&store, b"kept").await;
            let (orphan, _) = store_bytes(&store, b"orphan").await;
            let referenced = HashSet::from([kept.clone()]);
            // Just committed: maybe by another machine about to write its record.
            assert_eq!(store.collect_unreferenced(&referenced).await.unwrap(), 0);
            assert_eq!(store.remove_temporaries(None).await.unwrap(), 0);
            let collected = remote
                .collect_unreferenced(&referenced, &store.local, Duration::ZERO)
                .await
                .unwrap();
            assert_eq!(collected, 1);
            assert_eq!(store.stored().await.unwrap(), vec![kept.clone()]);
            assert!(!store.path(&orphan).unwrap().exists(), "cached copy left");
            assert_eq!(remote.keys().await, vec![format!("sha256/{kept}")]);
        }
    }

    #[tokio::test]
    async fn a_downloaded_blob_that_is_not_what_its_address_says_is_refused() {
        for (store, dir) in backends().await {
            let Some(remote) = store.remote.clone() else {
                continue;
            };
            let claimed = sha_hex(b"the real bytes");
            remote.put_raw(&claimed, b"something else").await;
            let error = store.local_path(&claimed).await.unwrap_err();
            assert!(!error.is_not_found());
            assert!(error.to_string().contains("not the"), "{error}");
            assert!(local_files(dir.path()).is_empty(), "the download was kept");
        }
    }

    #[tokio::test]
    async fn the_cache_keeps_below_its_limit_and_refetches() {
        for (store, dir) in backends_with_cache(2500).await {
            if store.remote.is_none() {
                continue;
            }
            let contents: Vec<Vec<u8>> = (0..4u8).map(|i| vec![i; 1000]).collect();
            let mut hashes = Vec::new();
            for content in &contents {
                hashes.push(store_bytes(&store, content).await.0);
                let cached: u64 = walk(&dir.path().join("sha256"))
                    .iter()
                    .map(|p| p.metadata().unwrap().len())
                    .sum();
                assert!(cached <= 2500, "{cached} bytes cached");
            }
            for (sha256, content) in hashes.iter().zip(&contents) {
                let path = store.local_path(sha256).await.unwrap();
                assert_eq!(&std::fs::read(path).unwrap(), content);
            }
        }
    }

    #[test]
    fn the_first_serve_is_alone_and_the_second_shares() {
        let dir = tempfile::tempdir().unwrap();
        let store = BlobStore::open(dir.path()).unwrap();
        let first = store.claim().unwrap();
        assert!(first.alone);
        first.share().unwrap();
        let second = store.claim().unwrap();
        assert!(!second.alone);
        drop((first, second));
        assert!(store.claim().unwrap().alone);
    }

    #[test]
    fn only_digests_are_addresses() {
        let store = BlobStore::open(tempfile::tempdir().unwrap().path()).unwrap();
        assert!(store.path("../../etc/passwd").is_none());
        assert!(store.path(&"A".repeat(64)).is_none());
        let path = store.path(&"ab".repeat(32)).unwrap();
        assert!(path.ends_with(format!("sha256/ab/{}", "ab".repeat(32))));
    }

    #[tokio::test]
    async fn object_store_urls_are_checked() {
        let dir = tempfile::tempdir().unwrap();
        for (url, said) in [
            ("/srv/blobs", "neither a directory nor"),
            ("s3://", "names no bucket"),
        ] {
            let error = BlobStore::open_object_store(url, dir.path(), 1)
                .await
                .unwrap_err();
            assert!(error.to_string().contains(said), "{url}: {error}");
        }
    }

    fn walk(dir: &Path) -> Vec<PathBuf> {
        let mut files = Vec::new();
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                files.extend(walk(&path));
            } else {
                files.push(path);
            }
        }
        files
    }
}
