//! The S3-compatible object store backend of [`BlobStore`](super::BlobStore).
//!
//! Keys under the configured prefix: `sha256/<64 hex digits>` for stored blobs,
//! `tmp/upload-<uuid>` for an upload between the end of its body and its commit. An upload
//! is sent as a multipart upload while it arrives (parts of [`PART_BYTES`]), to the
//! temporary key since its address is known only at the end; its commit copies it to its
//! address unless that exists already (the same bytes: then the copy is dropped) and
//! deletes the temporary. An upload dropped before its end aborts the multipart upload;
//! a finished one dropped before its commit deletes its temporary object.
//!
//! Jobs and downloads read files on disk: the local directory of the store keeps a cache of
//! blobs in the local layout (`sha256/<ab>/<sha>`), filled by commits (the bytes are on disk
//! already) and on first use by a download whose sha-256 is checked before it is used,
//! and kept below a size by evicting the least recently used.

use super::{BlobError, LocalFiles};
use bytes::Bytes;
use futures::StreamExt;
use object_store::aws::AmazonS3Builder;
use object_store::path::Path as Key;
use object_store::{ObjectStore, ObjectStoreExt, WriteMultipart};
use sha2::{Digest, Sha256};
use std::collections::HashSet;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::{Duration, SystemTime};
use tokio::io::AsyncWriteExt;

/// Size of the parts of a multipart upload: above S3's minimum of 5 MiB for every part
/// but the last, small enough that an upload buffers little.
pub const PART_BYTES: usize = 8 << 20;

/// A cached blob used this recently is not evicted: a job or a download that has just
/// been given its path opens it a moment later (an open file stays readable after its
/// name is removed, a path does not). The cache may pass its limit by what was used in
/// this time.
pub const CACHE_GRACE: Duration = Duration::from_secs(60);

/// Parts of one upload in flight at once; the next chunk waits (back-pressure on the
/// client) while they are.
const PARTS_IN_FLIGHT: usize = 2;

/// A bucket (and key prefix) of an S3-compatible object store.
#[derive(Debug)]
pub struct ObjectBlobs {
    store: Arc<dyn ObjectStore>,
    /// `s3://bucket/prefix` as configured, for messages.
    url: String,
    prefix: Key,
    /// Largest size of the local cache, in bytes.
    cache_limit_bytes: u64,
    /// See [`CACHE_GRACE`].
    cache_grace: Duration,
}

impl ObjectBlobs {
    /// The store at `url` (`s3://bucket` or `s3://bucket/prefix`), with the endpoint,
    /// region, credentials and the like from the `AWS_*` environment variables. Checks
    /// that the bucket answers.
    pub async fn connect(url: &str, cache_limit_bytes: u64) -> Result<Self, BlobError> {
        let Some(rest) = url.strip_prefix("s3://") else {
            return Err(BlobError::Config(format!(
                "the blob store {url:?} is neither a directory nor an s3://bucket/prefix URL"
            )));
        };
        let (bucket, prefix) = rest.split_once('/').unwrap_or((rest, ""));
        if bucket.is_empty() {
            return Err(BlobError::Config(format!(
                "the blob store URL {url:?} names no bucket"
            )));
        }
        let prefix = Key::parse(prefix.trim_matches('/')).map_err(|e| {
            BlobError::Config(format!("the key prefix of the blob store {url:?}: {e}"))
        })?;
        let store = AmazonS3Builder::from_env()
            .with_bucket_name(bucket)
            .build()
            .map_err(|e| BlobError::Config(format!("the object store {url:?}: {e}")))?;
        let blobs = Self {
            store: Arc::new(store),
            url: url.to_owned(),
            prefix,
            cache_limit_bytes,
            cache_grace: CACHE_GRACE,
        };
        // Fail at start-up, not at the first upload, when the bucket is not there.
        blobs
            .store
            .list_with_delimiter(Some(&blobs.prefix))
            .await
            .map_err(|e| blobs.failed("listing", &blobs.prefix, e))?;
        Ok(blobs)
    }

    /// The configured URL.
    pub fn url(&self) -> &str {
        &self.url
    }

    fn key(&self, sha256: &str) -> Key {
        self.prefix.clone().join("sha256").join(sha256)
    }

    fn temporaries(&self) -> Key {
        self.prefix.clone().join("tmp")
    }

    fn failed(&self, what: &str, key: &Key, source: object_store::Error) -> BlobError {
        BlobError::ObjectStore {
            what: format!("{what} {key} in {}", self.url),
            source,
        }
    }

    /// Starts the multipart upload of a new temporary object.
    pub(super) async fn begin(self: &Arc<Self>) -> Result<RemoteUpload, BlobError> {
        let key = self
            .temporaries()
            .join(format!("upload-{}", uuid::Uuid::new_v4()));
        let upload = self
            .store
            .put_multipart(&key)
            .await
            .map_err(|e| self.failed("starting the upload of", &key, e))?;
        Ok(RemoteUpload {
            blobs: self.clone(),
            key,
            writer: Some(WriteMultipart::new_with_chunk_size(upload, PART_BYTES)),
            empty: true,
        })
    }

    /// Moves the temporary object `temp` to the address `sha256`; whether it was new.
    async fn commit(&self, temp: &Key, sha256: &str) -> Result<bool, BlobError> {
        let target = self.key(sha256);
        let new = match self.store.head(&target).await {
            Ok(_) => false,
            Err(object_store::Error::NotFound { .. }) => {
                // Two uploads of the same bytes may both copy: the content is the same.
                self.store
                    .copy(temp, &target)
                    .await
                    .map_err(|e| self.failed("copying to", &target, e))?;
                true
            }
            Err(e) => return Err(self.failed("looking up", &target, e)),
        };
        self.delete(temp).await?;
        Ok(new)
    }

    async fn delete(&self, key: &Key) -> Result<(), BlobError> {
        match self.store.delete(key).await {
            Ok(()) | Err(object_store::Error::NotFound { .. }) => Ok(()),
            Err(e) => Err(self.failed("deleting", key, e)),
        }
    }

    /// Every stored blob's sha-256 with its last modification.
    async fn listed(&self) -> Result<Vec<(String, SystemTime)>, BlobError> {
        let prefix = self.prefix.clone().join("sha256");
        let mut listing = self.store.list(Some(&prefix));
        let mut blobs = Vec::new();
        while let Some(meta) = listing.next().await {
            let meta = meta.map_err(|e| self.failed("listing", &prefix, e))?;
            if let Some(name) = meta.location.filename().filter(|n| super::is_sha256(n)) {
                blobs.push((name.to_owned(), SystemTime::from(meta.last_modified)));
            }
        }
        Ok(blobs)
    }

    /// Every stored blob's sha-256.
    pub(super) async fn stored(&self) -> Result<Vec<String>, BlobError> {
        Ok(self
            .listed()
            .await?
            .into_iter()
            .map(|(sha, _)| sha)
            .collect())
    }

    /// Removes the blob (missing is fine).
    pub(super) async fn remove(&self, sha256: &str) -> Result<(), BlobError> {
        self.delete(&self.key(sha256)).await
    }

    /// Removes the stored blobs no record references and older than `min_age` (the store
    /// passes [`super::STALE_TEMP_AGE`]): other machines upload into the same bucket, and
    /// one of theirs may have committed its blob a moment before writing its record.
    pub(super) async fn collect_unreferenced(
        &self,
        referenced: &HashSet<String>,
        cache: &LocalFiles,
        min_age: Duration,
    ) -> Result<usize, BlobError> {
        let now = SystemTime::now();
        let mut removed = 0;
        for (sha256, modified) in self.listed().await? {
            let age = now.duration_since(modified).unwrap_or_default();
            if !referenced.contains(&sha256) && age >= min_age {
                self.remove(&sha256).await?;
                cache.remove(&sha256)?;
                removed += 1;
            }
        }
        Ok(removed)
    }

    /// Removes temporary objects untouched for `older_than` (the store passes at least
    /// [`super::STALE_TEMP_AGE`]: uploads on other machines use the same bucket). The
    /// unfinished multipart uploads of a crashed process are not objects: the bucket's
    /// lifecycle rule (`AbortIncompleteMultipartUpload`) removes those.
    pub(super) async fn remove_temporaries(
        &self,
        older_than: Duration,
    ) -> Result<usize, BlobError> {
        let prefix = self.temporaries();
        let now = SystemTime::now();
        let mut listing = self.store.list(Some(&prefix));
        let mut stale = Vec::new();
        while let Some(meta) = listing.next().await {
            let meta = meta.map_err(|e| self.failed("listing", &prefix, e))?;
            let modified = SystemTime::from(meta.last_modified);
            if now.duration_since(modified).unwrap_or_default() >= older_than {
                stale.push(meta.location);
            }
        }
        for key in &stale {
            self.delete(key).await?;
        }
        Ok(stale.len())
    }

    /// The cached copy of blob `sha256`, downloaded (and checked) first if there is none.
    pub(super) async fn cached(
        &self,
        cache: &LocalFiles,
        sha256: &str,
    ) -> Result<PathBuf, BlobError> {
        let path = cache.address(sha256);
        match std::fs::File::options().write(true).open(&path) {
            Ok(file) => {
                // Marks it used, for the eviction of the least recently used.
                let _ = file.set_modified(SystemTime::now());
                return Ok(path);
            }
            Err(e) if e.kind() == io::ErrorKind::NotFound => {}
            Err(e) => return Err(e.into()),
        }
        let key = self.key(sha256);
        let result = match self.store.get(&key).await {
            Ok(result) => result,
            Err(object_store::Error::NotFound { .. }) => {
                return Err(BlobError::Io(io::Error::new(
                    io::ErrorKind::NotFound,
                    format!("the blob {sha256} is not in the object store {}", self.url),
                )));
            }
            Err(e) => return Err(self.failed("downloading", &key, e)),
        };
        let temp = tempfile::Builder::new()
            .prefix("download-")
            .tempfile_in(cache.temporaries())?;
        let (file, temp_path) = temp.into_parts();
        let mut file = tokio::fs::File::from_std(file);
        let mut hasher = Sha256::new();
        let mut body = result.into_stream();
        while let Some(chunk) = body.next().await {
            let chunk: Bytes = chunk.map_err(|e| self.failed("downloading", &key, e))?;
            hasher.update(&chunk);
            file.write_all(&chunk).await?;
        }
        file.flush().await?;
        file.sync_all().await?;
        drop(file);
        let actual = hex::encode(hasher.finalize());
        if actual != sha256 {
            return Err(BlobError::Io(io::Error::new(
                io::ErrorKind::InvalidData,
                format!(
                    "the object {key} in {} has the sha-256 {actual}, not the {sha256} of its \
                     key; it was not used",
                    self.url
                ),
            )));
        }
        cache.persist(temp_path, sha256).await?;
        self.evict(cache, &path).await?;
        Ok(path)
    }

    /// Keeps the cache below its limit, removing the least recently used blobs but `keep`
    /// and those used within the grace.
    pub(super) async fn evict(&self, cache: &LocalFiles, keep: &Path) -> Result<(), BlobError> {
        let cache = cache.clone();
        let keep = keep.to_owned();
        let limit = self.cache_limit_bytes;
        let grace = self.cache_grace;
        tokio::task::spawn_blocking(move || cache.evict(limit, &keep, grace))
            .await
            .map_err(|join| io::Error::other(format!("the cache eviction panicked: {join}")))?
            .map_err(BlobError::Io)
    }
}

#[cfg(test)]
impl ObjectBlobs {
    /// Evicts without the grace, so that a test sees the limit kept at once.
    pub(super) fn without_cache_grace(&mut self) {
        self.cache_grace = Duration::ZERO;
    }

    /// Every key under the prefix, relative to it (what a listing of the bucket shows).
    pub(super) async fn keys(&self) -> Vec<String> {
        let mut listing = self.store.list(Some(&self.prefix));
        let mut keys = Vec::new();
        while let Some(meta) = listing.next().await {
            let key = meta.unwrap().location;
            let relative: Vec<_> = key.prefix_match(&self.prefix).unwrap().collect();
            keys.push(
                relative
                    .iter()
                    .map(|p| p.as_ref())
                    .collect::<Vec<_>>()
                    .join("/"),
            );
        }
        keys.sort();
        keys
    }

    /// Stores `bytes` under the address `sha256` as they are, past every check.
    pub(super) async fn put_raw(&self, sha256: &str, bytes: &'static [u8]) {
        self.store
            .put(&self.key(sha256), Bytes::from_static(bytes).into())
            .await
            .unwrap();
    }

    /// Multipart uploads under the prefix that were started and neither completed nor
    /// aborted, asked of the server with a plain ListMultipartUploads (object_store has
    /// no call for it); `None` without an `AWS_ENDPOINT` to send it to. The test server
    /// takes unsigned requests.
    pub(super) async fn open_multipart_uploads(&self) -> Option<usize> {
        let endpoint = std::env::var("AWS_ENDPOINT").ok()?;
        let bucket = std::env::var(testing::BLOB_STORE_VAR).ok()?;
        let bucket = bucket.strip_prefix("s3://")?.trim_end_matches('/');
        let url = format!(
            "{}/{bucket}?uploads&prefix={}/",
            endpoint.trim_end_matches('/'),
            self.prefix
        );
        let answer = reqwest::get(&url).await.unwrap().text().await.unwrap();
        Some(answer.matches("<Upload>").count())
    }
}

/// The remote half of an upload in progress. Dropped unfinished, it aborts the multipart
/// upload (in a task of its own: dropping cannot wait).
#[derive(Debug)]
pub(super) struct RemoteUpload {
    blobs: Arc<ObjectBlobs>,
    key: Key,
    writer: Option<WriteMultipart>,
    empty: bool,
}

impl RemoteUpload {
    /// Queues a chunk, after waiting for the parts in flight to leave room.
    pub(super) async fn write(&mut self, chunk: Bytes) -> Result<(), BlobError> {
        let writer = self.writer.as_mut().expect("write after finish");
        writer
            .wait_for_capacity(PARTS_IN_FLIGHT)
            .await
            .map_err(|e| self.blobs.failed("uploading", &self.key, e))?;
        self.empty &= chunk.is_empty();
        writer.put(chunk);
        Ok(())
    }

    /// Sends the rest and completes the multipart upload: the temporary object exists.
    pub(super) async fn finish(mut self) -> Result<RemoteTemp, BlobError> {
        let writer = self.writer.take().expect("finish once");
        if self.empty {
            // A multipart upload needs a part; an empty file is one plain PUT instead.
            writer
                .abort()
                .await
                .map_err(|e| self.blobs.failed("aborting the upload of", &self.key, e))?;
            self.blobs
                .store
                .put(&self.key, object_store::PutPayload::default())
                .await
                .map_err(|e| self.blobs.failed("storing", &self.key, e))?;
            return Ok(RemoteTemp {
                blobs: self.blobs.clone(),
                key: Some(self.key.clone()),
            });
        }
        if let Err(e) = writer.finish().await {
            // `finish` aborts the upload itself when a part fails; on a failed completion
            // the object may be there all the same.
            let temp = RemoteTemp {
                blobs: self.blobs.clone(),
                key: Some(self.key.clone()),
            };
            drop(temp);
            return Err(self.blobs.failed("completing the upload of", &self.key, e));
        }
        Ok(RemoteTemp {
            blobs: self.blobs.clone(),
            key: Some(self.key.clone()),
        })
    }
}

impl Drop for RemoteUpload {
    fn drop(&mut self) {
        if let Some(writer) = self.writer.take() {
            let key = self.key.clone();
            let url = self.blobs.url.clone();
            in_background(async move {
                if let Err(e) = writer.abort().await {
                    tracing::warn!("aborting the upload of {key} in {url}: {e}");
                }
            });
        }
    }
}

/// A finished upload's temporary object. Dropped before [`RemoteTemp::commit`], it is
/// deleted (in a task of its own).
#[derive(Debug)]
pub(super) struct RemoteTemp {
    blobs: Arc<ObjectBlobs>,
    key: Option<Key>,
}

impl RemoteTemp {
    /// Moves the object to its address; whether it was new.
    pub(super) async fn commit(mut self, sha256: &str) -> Result<bool, BlobError> {
        let key = self.key.take().expect("commit once");
        let result = self.blobs.commit(&key, sha256).await;
        if result.is_err() {
            self.key = Some(key);
        }
        result
    }
}

impl Drop for RemoteTemp {
    fn drop(&mut self) {
        if let Some(key) = self.key.take() {
            let blobs = self.blobs.clone();
            in_background(async move {
                if let Err(e) = blobs.delete(&key).await {
                    tracing::warn!("deleting a discarded upload: {e}");
                }
            });
        }
    }
}

/// Runs clean-up on the runtime, if there is one (there always is while serving); without
/// one the periodic sweep and the bucket's lifecycle rule remove what is left.
fn in_background(work: impl Future<Output = ()> + Send + 'static) {
    match tokio::runtime::Handle::try_current() {
        Ok(runtime) => {
            runtime.spawn(work);
        }
        Err(_) => tracing::warn!("no runtime to clean up a discarded upload on"),
    }
}

pub mod testing {
    //! What the test suites (the library's blob tests and `tests/api`) use to run against
    //! an S3-compatible server:
    //!
    //! - `BEARING_TRANSFER_TEST_BLOB_STORE=s3://BUCKET`: a bucket the tests may write to,
    //!   reached with the `AWS_*` variables of the environment; each test store gets a key
    //!   prefix of its own, so tests stay independent and run in parallel.
    //! - `BEARING_TRANSFER_S3_TEST=require`: CI's word that the server must be there; a
    //!   missing bucket then fails the tests instead of skipping them.

    /// The environment variable naming the bucket to test against.
    pub const BLOB_STORE_VAR: &str = "BEARING_TRANSFER_TEST_BLOB_STORE";
    /// The environment variable that makes the object store required (`require`).
    pub const REQUIRE_VAR: &str = "BEARING_TRANSFER_S3_TEST";

    /// Whether the environment requires the object store tests to run.
    pub fn required() -> bool {
        std::env::var(REQUIRE_VAR).is_ok_and(|v| v == "require")
    }

    /// The blob store URL of a test store named `name` (a prefix in the test bucket), or
    /// `None` when no bucket is configured. Panics when none is but [`required`].
    pub fn store_url(name: &str) -> Option<String> {
        match std::env::var(BLOB_STORE_VAR) {
            Ok(url) if !url.is_empty() => Some(format!("{}/{name}", url.trim_end_matches('/'))),
            _ if required() => panic!(
                "{REQUIRE_VAR}=require, but {BLOB_STORE_VAR} names no bucket to test against"
            ),
            _ => None,
        }
    }
}
