//! `bearing-transfer serve`: the HTTP API with in-process workers, or (`--no-workers`) the
//! API alone, beside `bearing-transfer worker` processes sharing its database and data
//! directory.

use crate::service::app::{Application, ServeConfig, shutdown_signal};
use crate::service::config::{HttpConfig, StorageConfig, WorkerConfig};
use crate::service::demo;
use crate::service::telemetry::{self, LogArgs};
use anyhow::Context;
use std::io::Write;
use std::path::{Path, PathBuf};

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    storage: StorageConfig,
    #[command(flatten)]
    http: HttpConfig,
    #[command(flatten)]
    workers: WorkerConfig,
    /// Serve the HTTP API only, with no job workers in this process (as `--workers 0`): the
    /// jobs are run by `bearing-transfer worker` processes sharing the database and the data
    /// directory.
    #[arg(long, env = "BEARING_TRANSFER_NO_WORKERS", conflicts_with = "workers")]
    no_workers: bool,
    /// Seed the demo data on first start: the April 2004 net and its August 2004 revision,
    /// the 2004 and 2005 Sedrun campaigns, evaluated on both versions.
    #[arg(long, env = "BEARING_TRANSFER_DEMO")]
    demo: bool,
    /// On a first start, write the one-time admin token to this file (mode 0600) instead
    /// of printing it on stderr, which container logs keep.
    #[arg(long, env = "BEARING_TRANSFER_ADMIN_TOKEN_FILE")]
    admin_token_file: Option<PathBuf>,
    #[command(flatten)]
    log: LogArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    telemetry::init(&args.log);
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async move {
        let mut workers = args.workers;
        if args.no_workers {
            workers.workers = 0;
        }
        let mut app = Application::build(ServeConfig {
            storage: args.storage,
            http: args.http,
            workers,
        })
        .await?;
        if let Some(token) = app.take_initial_admin_token() {
            match &args.admin_token_file {
                Some(path) => {
                    write_secret(path, &token).with_context(|| {
                        format!(
                            "writing the admin token to {}; make another with `bearing-transfer \
                             token create --role admin --name …`",
                            path.display()
                        )
                    })?;
                    eprintln!(
                        "admin token written to {} (mode 0600; the database keeps only its hash)",
                        path.display()
                    );
                }
                None => {
                    eprintln!("admin token: {token}");
                    eprintln!("(shown once; the database keeps only its hash)");
                }
            }
        }
        if args.demo {
            let report = demo::seed(app.state()).await?;
            eprintln!("{report}");
        }
        if args.no_workers {
            // Said at start-up, because jobs then wait for worker processes: without any,
            // uploads stay undecoded and evaluations queued.
            tracing::info!(
                "no workers in this process: `bearing-transfer worker` processes run the jobs"
            );
        }
        tracing::info!(
            version = %crate::build_info::software_version(),
            "listening on http://{} (API documentation at /docs)",
            app.address()
        );
        app.run_until(shutdown_signal()).await
    })
}

/// Writes a secret to a file only its owner can read, durably.
fn write_secret(path: &Path, secret: &str) -> std::io::Result<()> {
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        options.mode(0o600);
        let mut file = options.open(path)?;
        // An existing file keeps its mode on open: set it.
        file.set_permissions(std::fs::Permissions::from_mode(0o600))?;
        writeln!(file, "{secret}")?;
        file.sync_all()
    }
    #[cfg(not(unix))]
    {
        let mut file = options.open(path)?;
        writeln!(file, "{secret}")?;
        file.sync_all()
    }
}
