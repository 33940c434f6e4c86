//! Service settings. Every setting is a command-line flag and an environment variable
//! (`BEARING_TRANSFER_*`); the defaults are the embedded single-machine set-up: SQLite and
//! blobs under `./data`, listening on 127.0.0.1:8080, workers in the same process.

use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// Where the data lives: the database and the blob store.
#[derive(Debug, Clone, clap::Args)]
pub struct StorageConfig {
    /// Directory holding the SQLite database (unless --database-url points elsewhere) and the
    /// content-addressed blob store of uploaded files.
    #[arg(long, env = "BEARING_TRANSFER_DATA_DIR", default_value = "./data")]
    pub data_dir: PathBuf,

    /// Database URL. The scheme picks the backend; `sqlite://PATH` is the embedded
    /// default. Defaults to `sqlite://<data-dir>/bearing-transfer.sqlite3`.
    #[arg(long, env = "BEARING_TRANSFER_DATABASE_URL")]
    pub database_url: Option<String>,

    /// How long a statement waits for a lock held by another connection before failing,
    /// in milliseconds (SQLite `busy_timeout`).
    #[arg(
        long,
        env = "BEARING_TRANSFER_DB_BUSY_TIMEOUT_MS",
        default_value_t = 5_000
    )]
    pub db_busy_timeout_ms: u64,

    /// Maximum number of pooled database connections.
    #[arg(long, env = "BEARING_TRANSFER_DB_MAX_CONNECTIONS", default_value_t = 8)]
    pub db_max_connections: u32,

    /// Where the uploaded files live: unset, in `<data-dir>/blobs`; `s3://BUCKET/PREFIX`,
    /// in an S3-compatible object store that every machine of an installation reaches
    /// (endpoint, region, credentials and plain HTTP from the `AWS_*` environment
    /// variables), with a cache of the files used on this machine in `<data-dir>/blobs`.
    #[arg(long, env = "BEARING_TRANSFER_BLOB_STORE")]
    pub blob_store: Option<String>,

    /// Largest size of the local cache of an object store's files, size syntax; the least
    /// recently used go first. Ignored without --blob-store.
    #[arg(long = "blob-cache", env = "BEARING_TRANSFER_BLOB_CACHE", default_value = "8GiB", value_parser = parse_byte_size)]
    pub blob_cache_bytes: u64,
}

impl StorageConfig {
    /// Settings for a database and blob store under `data_dir`, everything else default.
    pub fn in_dir(data_dir: impl Into<PathBuf>) -> Self {
        Self {
            data_dir: data_dir.into(),
            database_url: None,
            db_busy_timeout_ms: 5_000,
            db_max_connections: 8,
            blob_store: None,
            blob_cache_bytes: 8 << 30,
        }
    }

    /// The database URL in effect: the explicit one, or the SQLite file in the data dir.
    pub fn effective_database_url(&self) -> String {
        match &self.database_url {
            Some(url) => url.clone(),
            None => format!(
                "sqlite://{}",
                self.data_dir.join("bearing-transfer.sqlite3").display()
            ),
        }
    }

    /// Root of the blob store in the data directory (with an object store: its cache).
    pub fn blob_dir(&self) -> PathBuf {
        self.data_dir.join("blobs")
    }

    pub fn busy_timeout(&self) -> Duration {
        Duration::from_millis(self.db_busy_timeout_ms)
    }

    pub fn data_dir(&self) -> &Path {
        &self.data_dir
    }
}

/// The HTTP listener and request limits.
#[derive(Debug, Clone, clap::Args)]
pub struct HttpConfig {
    /// Address and port to listen on. Port 0 picks a free port (printed at start-up).
    #[arg(
        long,
        env = "BEARING_TRANSFER_LISTEN",
        default_value = "127.0.0.1:8080"
    )]
    pub listen: SocketAddr,

    /// Largest accepted file upload, in bytes, or with a suffix: KiB, MiB, GiB (also K, M,
    /// G, binary). Larger uploads get 413 and leave nothing behind.
    #[arg(long = "max-upload", env = "BEARING_TRANSFER_MAX_UPLOAD", default_value = "4GiB", value_parser = parse_byte_size)]
    pub max_upload_bytes: u64,

    /// Largest accepted JSON or CSV request body (nets, campaigns, triggers), same syntax.
    #[arg(long = "max-json-body", env = "BEARING_TRANSFER_MAX_JSON_BODY", default_value = "16MiB", value_parser = parse_byte_size)]
    pub max_json_body_bytes: u64,

    /// Seconds a connection may take to send a complete request head, counted from when
    /// the server starts waiting for it: a new connection, or an idle keep-alive one
    /// between requests. A slower (or idle) connection is closed.
    #[arg(
        long,
        env = "BEARING_TRANSFER_HEADER_READ_TIMEOUT_SECS",
        default_value_t = 20.0
    )]
    pub header_read_timeout_secs: f64,

    /// Seconds a request other than an upload may take, its body included; then it is
    /// answered 408.
    #[arg(
        long,
        env = "BEARING_TRANSFER_REQUEST_TIMEOUT_SECS",
        default_value_t = 120.0
    )]
    pub request_timeout_secs: f64,

    /// Seconds an upload may go without a byte arriving before it is answered 408 and
    /// discarded. Also the grace period of --upload-min-rate.
    #[arg(
        long,
        env = "BEARING_TRANSFER_UPLOAD_IDLE_TIMEOUT_SECS",
        default_value_t = 30.0
    )]
    pub upload_idle_timeout_secs: f64,

    /// Slowest average rate an upload may arrive at, in bytes per second (size syntax, e.g.
    /// 4KiB): after the grace period, an upload that has received less than rate × (time
    /// − grace) is answered 408 and discarded.
    #[arg(long = "upload-min-rate", env = "BEARING_TRANSFER_UPLOAD_MIN_RATE", default_value = "4KiB", value_parser = parse_byte_size)]
    pub upload_min_rate_bytes_per_s: u64,

    /// Most connections served at once; further clients wait in the listen backlog until
    /// one closes. Held below the process's file descriptor limit (each upload needs two
    /// descriptors), which `serve` raises to its hard limit.
    #[arg(long, env = "BEARING_TRANSFER_MAX_CONNECTIONS", default_value_t = 1024)]
    pub max_connections: usize,

    /// Free space the data directory's file system must keep: below it /readyz says not
    /// ready, and uploads that would go below it are answered 507. Size syntax.
    #[arg(long = "min-free-space", env = "BEARING_TRANSFER_MIN_FREE_SPACE", default_value = "256MiB", value_parser = parse_byte_size)]
    pub min_free_space_bytes: u64,

    /// Failed authentications allowed from one client address per window; more are
    /// answered 429 with Retry-After until the window ends.
    #[arg(
        long,
        env = "BEARING_TRANSFER_AUTH_FAILURE_LIMIT",
        default_value_t = 20
    )]
    pub auth_failure_limit: u32,

    /// Length of the failed-authentication window, in seconds.
    #[arg(
        long,
        env = "BEARING_TRANSFER_AUTH_FAILURE_WINDOW_SECS",
        default_value_t = 60.0
    )]
    pub auth_failure_window_secs: f64,
}

impl Default for HttpConfig {
    fn default() -> Self {
        Self {
            listen: SocketAddr::from(([127, 0, 0, 1], 8080)),
            max_upload_bytes: 4 << 30,
            max_json_body_bytes: 16 << 20,
            header_read_timeout_secs: 20.0,
            request_timeout_secs: 120.0,
            upload_idle_timeout_secs: 30.0,
            upload_min_rate_bytes_per_s: 4 << 10,
            max_connections: 1024,
            min_free_space_bytes: 256 << 20,
            auth_failure_limit: 20,
            auth_failure_window_secs: 60.0,
        }
    }
}

impl HttpConfig {
    /// Checks the settings, naming the flag that is wrong.
    pub fn validate(&self) -> Result<(), String> {
        for (flag, value) in [
            ("--header-read-timeout-secs", self.header_read_timeout_secs),
            ("--request-timeout-secs", self.request_timeout_secs),
            ("--upload-idle-timeout-secs", self.upload_idle_timeout_secs),
            ("--auth-failure-window-secs", self.auth_failure_window_secs),
        ] {
            if !(value.is_finite() && value > 0.0 && value < 1e9) {
                return Err(format!(
                    "{flag} must be a positive number of seconds, got {value}"
                ));
            }
        }
        if self.max_connections == 0 {
            return Err("--max-connections must be at least 1".to_owned());
        }
        if self.upload_min_rate_bytes_per_s == 0 {
            return Err("--upload-min-rate must be at least 1 byte per second".to_owned());
        }
        Ok(())
    }

    pub fn header_read_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.header_read_timeout_secs)
    }

    pub fn request_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.request_timeout_secs)
    }

    pub fn upload_idle_timeout(&self) -> Duration {
        Duration::from_secs_f64(self.upload_idle_timeout_secs)
    }

    pub fn auth_failure_window(&self) -> Duration {
        Duration::from_secs_f64(self.auth_failure_window_secs)
    }
}

/// The job workers.
#[derive(Debug, Clone, clap::Args)]
pub struct WorkerConfig {
    /// Number of concurrent job workers in this process.
    #[arg(long, env = "BEARING_TRANSFER_WORKERS", default_value_t = 2)]
    pub workers: usize,

    /// How long a claimed job stays leased without a heartbeat, in seconds. A job whose
    /// worker died is taken over by another worker after this time.
    #[arg(long, env = "BEARING_TRANSFER_LEASE_SECS", default_value_t = 30.0)]
    pub lease_secs: f64,

    /// Interval between heartbeats of a running job, in seconds; must be well below the
    /// lease.
    #[arg(long, env = "BEARING_TRANSFER_HEARTBEAT_SECS", default_value_t = 5.0)]
    pub heartbeat_secs: f64,

    /// How often an idle worker looks for new jobs, in seconds (jobs enqueued by this
    /// process wake its workers at once).
    #[arg(long, env = "BEARING_TRANSFER_POLL_SECS", default_value_t = 1.0)]
    pub poll_secs: f64,

    /// Attempts per job before it fails for good.
    #[arg(long, env = "BEARING_TRANSFER_MAX_ATTEMPTS", default_value_t = 5)]
    pub max_attempts: u32,

    /// Delay before the first retry, in seconds; it doubles with every further attempt.
    #[arg(long, env = "BEARING_TRANSFER_RETRY_BASE_SECS", default_value_t = 2.0)]
    pub retry_base_secs: f64,

    /// Upper bound of the retry delay, in seconds.
    #[arg(long, env = "BEARING_TRANSFER_RETRY_MAX_SECS", default_value_t = 300.0)]
    pub retry_max_secs: f64,
}

impl Default for WorkerConfig {
    fn default() -> Self {
        Self {
            workers: 2,
            lease_secs: 30.0,
            heartbeat_secs: 5.0,
            poll_secs: 1.0,
            max_attempts: 5,
            retry_base_secs: 2.0,
            retry_max_secs: 300.0,
        }
    }
}

impl WorkerConfig {
    /// Checks the relations between the settings, naming the flag that is wrong.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("--lease-secs", self.lease_secs),
            ("--heartbeat-secs", self.heartbeat_secs),
            ("--poll-secs", self.poll_secs),
            ("--retry-base-secs", self.retry_base_secs),
            ("--retry-max-secs", self.retry_max_secs),
        ];
        for (flag, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!(
                    "{flag} must be a positive number of seconds, got {value}"
                ));
            }
        }
        if self.heartbeat_secs * 2.0 > self.lease_secs {
            return Err(format!(
                "--heartbeat-secs ({}) must be at most half of --lease-secs ({}), or a live \
                 worker would lose its lease",
                self.heartbeat_secs, self.lease_secs
            ));
        }
        if self.max_attempts == 0 {
            return Err("--max-attempts must be at least 1".to_owned());
        }
        Ok(())
    }

    pub fn lease(&self) -> Duration {
        Duration::from_secs_f64(self.lease_secs)
    }

    pub fn heartbeat(&self) -> Duration {
        Duration::from_secs_f64(self.heartbeat_secs)
    }

    pub fn poll(&self) -> Duration {
        Duration::from_secs_f64(self.poll_secs)
    }

    /// Delay before retrying after failed attempt number `attempt` (1-based):
    /// base · 2^(attempt−1), capped at the maximum.
    pub fn retry_delay(&self, attempt: u32) -> Duration {
        let exponent = attempt.saturating_sub(1).min(62) as i32;
        let secs = (self.retry_base_secs * 2f64.powi(exponent)).min(self.retry_max_secs);
        Duration::from_secs_f64(secs)
    }
}

/// Parses `1048576`, `512KiB`, `64MiB`, `4GiB` (also `K`, `M`, `G`, `KB`…, all binary
/// multiples) into bytes.
pub fn parse_byte_size(text: &str) -> Result<u64, String> {
    let trimmed = text.trim();
    let split = trimmed
        .find(|c: char| !c.is_ascii_digit())
        .unwrap_or(trimmed.len());
    let (digits, suffix) = trimmed.split_at(split);
    if digits.is_empty() {
        return Err(format!("{text:?} does not start with a number of bytes"));
    }
    let number: u64 = digits
        .parse()
        .map_err(|_| format!("{digits:?} is too large a number"))?;
    let shift = match suffix.trim().to_ascii_lowercase().as_str() {
        "" | "b" => 0,
        "k" | "kb" | "kib" => 10,
        "m" | "mb" | "mib" => 20,
        "g" | "gb" | "gib" => 30,
        "t" | "tb" | "tib" => 40,
        other => {
            return Err(format!(
                "unknown size suffix {other:?} in {text:?}; use KiB, MiB, GiB or TiB"
            ));
        }
    };
    number
        .checked_mul(1u64 << shift)
        .ok_or_else(|| format!("{text:?} does not fit in 64 bits"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_sizes_parse_with_binary_suffixes() {
        assert_eq!(parse_byte_size("1024"), Ok(1024));
        assert_eq!(parse_byte_size("4GiB"), Ok(4 << 30));
        assert_eq!(parse_byte_size("16 MiB"), Ok(16 << 20));
        assert_eq!(parse_byte_size("3k"), Ok(3 << 10));
        assert!(parse_byte_size("MiB").unwrap_err().contains("number"));
        assert!(
            parse_byte_size("3 furlongs")
                .unwrap_err()
                .contains("suffix")
        );
        assert!(
            parse_byte_size("99999999999TiB")
                .unwrap_err()
                .contains("64 bits")
        );
    }

    #[test]
    fn retry_delay_doubles_up_to_the_cap() {
        let config = WorkerConfig {
            retry_base_secs: 2.0,
            retry_max_secs: 10.0,
            ..WorkerConfig::default()
        };
        assert_eq!(config.retry_delay(1), Duration::from_secs(2));
        assert_eq!(config.retry_delay(2), Duration::from_secs(4));
        assert_eq!(config.retry_delay(3), Duration::from_secs(8));
        assert_eq!(config.retry_delay(4), Duration::from_secs(10));
        assert_eq!(config.retry_delay(400), Duration::from_secs(10));
    }

    #[test]
    fn heartbeat_must_fit_the_lease() {
        let config = WorkerConfig {
            lease_secs: 4.0,
            heartbeat_secs: 3.0,
            ..WorkerConfig::default()
        };
        assert!(config.validate().unwrap_err().contains("--heartbeat-secs"));
        assert!(WorkerConfig::default().validate().is_ok());
    }
}
