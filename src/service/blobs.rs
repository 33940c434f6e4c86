//! The content-addressed blob store for uploaded files.
//!
//! Layout under the root: `sha256/<first two hex digits>/<all 64 hex digits>` for stored
//! blobs, `tmp/` for uploads in progress, `serve.lock` held by every `serve` using the
//! store. An upload is hashed as it arrives and written to a temporary file with
//! asynchronous writes (`tokio::fs`): a write occupies a thread of the runtime's blocking
//! pool only while the kernel copies its bytes, so a client that stalls holds a file
//! descriptor and nothing else, and a thousand slow uploads do not take the threads that
//! downloads need (job computations have threads of their own, see `jobs::compute`).
//! When the body ends the file is fsynced; once the caller has accepted the content it is
//! renamed to its address and the directory fsynced (and the shard's parent, when the
//! shard directory is new). Storing bytes that are already there is a no-op. Dropping an
//! unfinished upload removes its temporary file, so an aborted or rejected upload leaves
//! nothing behind; a crash's leftovers are removed at the next start of a single `serve`
//! ([`BlobStore::claim`]), or by the periodic sweep once they are stale.

use bytes::Bytes;
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::io;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};
use tokio::io::AsyncWriteExt;

/// Temporary files untouched for this long are leftovers of a crash (an upload in progress
/// writes at least every `--upload-idle-timeout-secs`, or is cut off).
pub const STALE_TEMP_AGE: Duration = Duration::from_secs(3600);

#[derive(Debug, thiserror::Error)]
pub enum BlobError {
    /// The upload exceeded the size limit; nothing was kept.
    #[error("the upload exceeds the limit of {limit_bytes} bytes")]
    TooLarge { limit_bytes: u64 },
    #[error("blob store I/O: {0}")]
    Io(#[from] io::Error),
}

impl BlobError {
    /// Whether the store failed because its file system is full (or over its quota).
    pub fn is_disk_full(&self) -> bool {
        matches!(self, BlobError::Io(e) if is_disk_full(e))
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

/// The blob store rooted at a directory.
#[derive(Debug, Clone)]
pub struct BlobStore {
    root: PathBuf,
}

/// A `serve`'s hold on the store (a shared lock on `serve.lock`), kept while it runs.
#[derive(Debug)]
pub struct ServeLock {
    file: std::fs::File,
    /// No other `serve` held the store when this one started, so nothing in `tmp/` was in
    /// progress and nothing was being committed.
    pub alone: bool,
}

impl BlobStore {
    /// Opens (creating) the store under `root`.
    pub fn open(root: impl Into<PathBuf>) -> io::Result<Self> {
        let root = root.into();
        std::fs::create_dir_all(root.join("sha256"))?;
        std::fs::create_dir_all(root.join("tmp"))?;
        Ok(Self { root })
    }

    /// The store under `root` as it is, creating nothing (for reading a backup).
    pub fn existing(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The root directory.
    pub fn root(&self) -> &Path {
        &self.root
    }

    /// Takes this process's hold on the store. When no other `serve` holds it, the hold is
    /// exclusive for a moment, during which `alone` work (removing every temporary,
    /// collecting unreferenced blobs) is safe; the caller does it and then calls
    /// [`ServeLock::share`].
    pub fn claim(&self) -> io::Result<ServeLock> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(self.root.join("serve.lock"))?;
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

    /// Removes temporary files: all of them (`older_than` `None`: only when this `serve`
    /// is alone with the store), or those untouched for `older_than`. Returns how many.
    pub fn remove_temporaries(&self, older_than: Option<Duration>) -> io::Result<usize> {
        let mut removed = 0;
        let now = SystemTime::now();
        for entry in std::fs::read_dir(self.root.join("tmp"))? {
            let entry = entry?;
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

    /// Every stored blob's sha-256.
    pub fn stored(&self) -> io::Result<Vec<String>> {
        let mut blobs = Vec::new();
        for shard in std::fs::read_dir(self.root.join("sha256"))? {
            let shard = shard?;
            if !shard.file_type()?.is_dir() {
                continue;
            }
            for blob in std::fs::read_dir(shard.path())? {
                let name = blob?.file_name();
                if let Some(name) = name.to_str().filter(|n| self.path(n).is_some()) {
                    blobs.push(name.to_owned());
                }
            }
        }
        Ok(blobs)
    }

    /// Removes the stored blobs no record references (committed by an upload that crashed
    /// before its record was written). Only while alone with the store. Returns how many.
    pub fn collect_unreferenced(&self, referenced: &HashSet<String>) -> io::Result<usize> {
        let mut removed = 0;
        for sha256 in self.stored()? {
            if !referenced.contains(&sha256) {
                self.remove(&sha256)?;
                removed += 1;
            }
        }
        Ok(removed)
    }

    /// Removes one stored blob (missing is fine).
    pub fn remove(&self, sha256: &str) -> io::Result<()> {
        let Some(path) = self.path(sha256) else {
            return Ok(());
        };
        match std::fs::remove_file(path) {
            Err(e) if e.kind() != io::ErrorKind::NotFound => Err(e),
            _ => Ok(()),
        }
    }

    /// Where the blob with this sha-256 (64 lower-case hex digits) lives; `None` for
    /// anything that is not such a digest.
    pub fn path(&self, sha256: &str) -> Option<PathBuf> {
        let valid = sha256.len() == 64
            && sha256
                .bytes()
                .all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b));
        valid.then(|| self.root.join("sha256").join(&sha256[..2]).join(sha256))
    }

    /// Opens a stored blob for reading.
    pub async fn open_blob(&self, sha256: &str) -> io::Result<tokio::fs::File> {
        let path = self.path(sha256).ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{sha256:?} is not a sha-256"),
            )
        })?;
        tokio::fs::File::open(path).await
    }

    /// Starts an upload of at most `limit_bytes`.
    pub fn begin(&self, limit_bytes: u64) -> io::Result<Upload> {
        let temp = tempfile::Builder::new()
            .prefix("upload-")
            .tempfile_in(self.root.join("tmp"))?;
        let (file, temp_path) = temp.into_parts();
        Ok(Upload {
            store: self.clone(),
            temp_path: Some(temp_path),
            file: Some(tokio::fs::File::from_std(file)),
            hasher: Sha256::new(),
            written: 0,
            writeback_at: WRITEBACK_EVERY,
            limit_bytes,
        })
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
        self.written = written;
        if self.written >= self.writeback_at {
            start_writeback(file).await;
            self.writeback_at = self.written + WRITEBACK_EVERY;
        }
        Ok(())
    }

    /// Bytes received so far.
    pub fn written(&self) -> u64 {
        self.written
    }

    /// Ends the upload: all bytes are on disk (fsynced) under a temporary name, hashed.
    pub async fn finish(mut self) -> Result<Received, BlobError> {
        let mut file = self.file.take().expect("finish once");
        file.flush().await?;
        file.sync_all().await?;
        drop(file);
        Ok(Received {
            store: self.store.clone(),
            temp_path: self.temp_path.take().expect("finish once"),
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
    pub sha256: String,
    pub size_bytes: u64,
}

impl Received {
    /// The temporary file, for validating the content before committing it.
    pub fn path(&self) -> &Path {
        &self.temp_path
    }

    /// Moves the content to its address. Returns whether it was new (the same bytes may
    /// have been stored before, which makes this a no-op).
    pub async fn commit(self) -> Result<bool, BlobError> {
        let target = self
            .store
            .path(&self.sha256)
            .expect("a hex sha-256 is a valid address");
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
            self.temp_path.persist(&target).map_err(|e| e.error)?;
            // Make the new directory entry durable too.
            std::fs::File::open(dir)?.sync_all()?;
            Ok(true)
        })
        .await
        .map_err(|join| BlobError::Io(io::Error::other(format!("blob commit panicked: {join}"))))?
        .map_err(BlobError::Io)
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

    #[tokio::test]
    async fn stores_by_content_and_is_idempotent() {
        let dir = tempfile::tempdir().unwrap();
        let store = BlobStore::open(dir.path()).unwrap();
        let content = b"direction sets, faces I and II".repeat(1000);
        for expected_new in [true, false] {
            let mut upload = store.begin(1 << 20).unwrap();
            for chunk in content.chunks(777) {
                upload.write(Bytes::copy_from_slice(chunk)).await.unwrap();
            }
            let received = upload.finish().await.unwrap();
            assert_eq!(received.sha256, sha_hex(&content));
            assert_eq!(received.size_bytes, content.len() as u64);
            assert_eq!(std::fs::read(received.path()).unwrap(), content);
            assert_eq!(received.commit().await.unwrap(), expected_new);
        }
        let stored = std::fs::read(store.path(&sha_hex(&content)).unwrap()).unwrap();
        assert_eq!(stored, content);
        assert_eq!(temp_count(dir.path()), 0);
    }

    #[tokio::test]
    async fn over_the_limit_and_aborted_uploads_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let store = BlobStore::open(dir.path()).unwrap();

        let mut upload = store.begin(10).unwrap();
        upload
            .write(Bytes::from_static(b"0123456789"))
            .await
            .unwrap();
        let error = upload.write(Bytes::from_static(b"!")).await.unwrap_err();
        assert!(matches!(error, BlobError::TooLarge { limit_bytes: 10 }));
        drop(upload);

        let mut aborted = store.begin(1000).unwrap();
        aborted
            .write(Bytes::from_static(b"half a file"))
            .await
            .unwrap();
        drop(aborted);

        let received = {
            let mut upload = store.begin(1000).unwrap();
            upload.write(Bytes::from_static(b"rejected")).await.unwrap();
            upload.finish().await.unwrap()
        };
        drop(received);

        assert_eq!(temp_count(dir.path()), 0);
        let stored: Vec<_> = walk(&dir.path().join("sha256"));
        assert!(stored.is_empty(), "unexpected blobs {stored:?}");
    }

    #[tokio::test]
    async fn sweeps_remove_temporaries_and_unreferenced_blobs() {
        let dir = tempfile::tempdir().unwrap();
        let store = BlobStore::open(dir.path()).unwrap();
        let mut kept = store.begin(100).unwrap();
        kept.write(Bytes::from_static(b"kept")).await.unwrap();
        let kept = kept.finish().await.unwrap();
        let kept_sha = kept.sha256.clone();
        kept.commit().await.unwrap();
        let mut orphan = store.begin(100).unwrap();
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
        assert_eq!(store.remove_temporaries(Some(STALE_TEMP_AGE)).unwrap(), 0);
        assert_eq!(store.remove_temporaries(None).unwrap(), 1);
        assert_eq!(temp_count(dir.path()), 0);
        let referenced = HashSet::from([kept_sha.clone()]);
        assert_eq!(store.collect_unreferenced(&referenced).unwrap(), 1);
        assert_eq!(store.stored().unwrap(), vec![kept_sha]);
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
