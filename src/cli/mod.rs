//! The `bearing-transfer` command line. Each subcommand lives in its own file with its
//! `Args` and a `run` function; this file only dispatches.

mod backup;
mod bearing;
mod convert;
mod docs;
mod evaluate;
mod inspect;
mod migrate;
mod migrate_data;
mod navigate;
mod progress;
mod recording;
mod serve;
mod simulate;
mod token;
mod worker;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// Bearing transfer down a shaft by IMU and theodolite autocollimation.
#[derive(Debug, Parser)]
#[command(name = "bearing-transfer", version = version(), about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Grid bearing and distance between two points of the project grid.
    Bearing(bearing::Args),
    /// Validate an IMU recording and print its summary as JSON.
    Inspect(inspect::Args),
    /// Convert an IMU recording to another format, optionally cutting a time window.
    Convert(convert::Args),
    /// Evaluate a campaign offline: net version + protocol (+ headings) → JSON or CSV.
    Evaluate(evaluate::Args),
    /// Align, filter and smooth an IMU record: stops, travels, heading changes (JSON).
    Navigate(navigate::Args),
    /// Simulate a shaft campaign: IMR record and truth JSON.
    Simulate(Box<simulate::Args>),
    /// Run the HTTP API with in-process job workers.
    Serve(serve::Args),
    /// Run job workers only, on the database and data directory of a `serve`.
    Worker(worker::Args),
    /// Apply the database migrations.
    Migrate(migrate::Args),
    /// Move a whole installation (every record, and the blobs) to another database and
    /// data directory, e.g. from SQLite to PostgreSQL, verifying counts and hashes.
    MigrateData(migrate_data::Args),
    /// Create, list or revoke API tokens.
    Token(token::Args),
    /// Copy the database and the blobs it references to a new directory, consistently,
    /// while the service runs.
    Backup(backup::BackupArgs),
    /// Restore a backup into a data directory that has no database yet.
    Restore(backup::RestoreArgs),
    /// Print the shell completion script for bash, zsh, fish, elvish or PowerShell.
    Completions(docs::CompletionsArgs),
    /// Print the man page (roff), or write one per subcommand with --out-dir.
    Man(docs::ManArgs),
}

/// Writes `bytes` to stdout and flushes: an error (a closed pipe among them) is returned,
/// where `println!` would panic.
pub(crate) fn write_stdout(bytes: &[u8]) -> anyhow::Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(bytes)?;
    out.flush()?;
    Ok(())
}

/// Whether an error (or one of its causes) is a write to a closed pipe.
fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|cause| {
        let kind = match cause.downcast_ref::<std::io::Error>() {
            Some(e) => Some(e.kind()),
            None => cause
                .downcast_ref::<serde_json::Error>()
                .and_then(serde_json::Error::io_error_kind),
        };
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}

fn version() -> &'static str {
    static VERSION: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    VERSION.get_or_init(crate::build_info::software_version)
}

/// Parse the command line, run the subcommand, and print any error (with its causes) on
/// stderr with a non-zero exit status.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bearing(args) => bearing::run(args),
        Command::Inspect(args) => inspect::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Evaluate(args) => evaluate::run(args),
        Command::Navigate(args) => navigate::run(args),
        Command::Simulate(args) => simulate::run(*args),
        Command::Serve(args) => serve::run(args),
        Command::Worker(args) => worker::run(args),
        Command::Migrate(args) => migrate::run(args),
        Command::MigrateData(args) => migrate_data::run(args),
        Command::Token(args) => token::run(args),
        Command::Backup(args) => backup::backup(args),
        Command::Restore(args) => backup::restore(args),
        Command::Completions(args) => docs::completions(args),
        Command::Man(args) => docs::man(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        // The reader went away (`token list | head -1`): what it wanted it has; no message.
        Err(e) if is_broken_pipe(&e) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
