//! `bearing-transfer token create --role ROLE --name NAME`: prints a new token, alone, on
//! stdout. Also `token list` and `token revoke ID`.
//!
//! Each works on an existing database (the server's: the same `--data-dir` or
//! `--database-url`): a token made in a new database elsewhere would be one the running
//! server refuses. `token create --create-database` makes the database when asked.

use crate::service::app::open_stores;
use crate::service::auth::{Role, issue_token};
use crate::service::config::StorageConfig;
use crate::service::time::now_millis;
use anyhow::bail;
use std::io::Write;
use std::path::PathBuf;
use uuid::Uuid;

#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    action: Action,
}

#[derive(Debug, clap::Subcommand)]
enum Action {
    /// Create a token and print its secret (only now; the database keeps its hash).
    Create {
        /// reader, surveyor, net-admin or admin.
        #[arg(long, value_enum)]
        role: Role,
        /// Who or what the token is for.
        #[arg(long)]
        name: String,
        /// Create the database if there is none yet (e.g. to make the first admin token
        /// before the first `serve`); without it a missing database is an error.
        #[arg(long)]
        create_database: bool,
        #[command(flatten)]
        storage: StorageConfig,
    },
    /// List tokens as JSON lines (without secrets).
    List {
        #[command(flatten)]
        storage: StorageConfig,
    },
    /// Revoke a token by id.
    Revoke {
        id: Uuid,
        #[command(flatten)]
        storage: StorageConfig,
    },
}

impl Action {
    fn storage(&self) -> &StorageConfig {
        match self {
            Action::Create { storage, .. }
            | Action::List { storage }
            | Action::Revoke { storage, .. } => storage,
        }
    }
}

/// The SQLite file a database URL names (`sqlite://PATH`, `sqlite:PATH`, with or without
/// `?options`); `None` for an in-memory database or another backend.
fn sqlite_file(url: &str) -> Option<PathBuf> {
    let rest = url
        .strip_prefix("sqlite://")
        .or_else(|| url.strip_prefix("sqlite:"))?;
    let path = rest.split('?').next().unwrap_or(rest);
    (!path.is_empty() && !path.contains(":memory:")).then(|| PathBuf::from(path))
}

/// Refuses to work on a database that does not exist, unless it may be created.
fn require_database(storage: &StorageConfig, may_create: bool) -> anyhow::Result<()> {
    let url = storage.effective_database_url();
    let Some(file) = sqlite_file(&url) else {
        return Ok(());
    };
    if may_create || file.exists() {
        return Ok(());
    }
    bail!(
        "there is no database at {} (from {}): name the server's with --data-dir or \
         --database-url (or BEARING_TRANSFER_DATA_DIR / BEARING_TRANSFER_DATABASE_URL), or \
         pass --create-database to make a new one",
        file.display(),
        if storage.database_url.is_some() {
            "--database-url".to_owned()
        } else {
            format!("--data-dir {}", storage.data_dir.display())
        }
    )
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let may_create = matches!(
        args.action,
        Action::Create {
            create_database: true,
            ..
        }
    );
    require_database(args.action.storage(), may_create)?;
    let runtime = tokio::runtime::Runtime::new()?;
    runtime.block_on(async move {
        let (storage, _) = open_stores(args.action.storage()).await?;
        match args.action {
            Action::Create { role, name, .. } => {
                let name = name.trim();
                anyhow::ensure!(!name.is_empty(), "--name must not be empty");
                let issued = issue_token(&storage, name, role, "cli").await?;
                super::write_stdout(format!("{}\n", issued.secret).as_bytes())?;
            }
            Action::List { .. } => {
                let mut out = Vec::new();
                for token in storage.list_tokens().await? {
                    serde_json::to_writer(&mut out, &token)?;
                    out.write_all(b"\n")?;
                }
                super::write_stdout(&out)?;
            }
            Action::Revoke { id, .. } => {
                let token = storage.revoke_token(id, now_millis()).await?;
                eprintln!("revoked {:?} ({})", token.name, token.id);
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sqlite_file_of_a_database_url() {
        assert_eq!(
            sqlite_file("sqlite://data/x.sqlite3"),
            Some(PathBuf::from("data/x.sqlite3"))
        );
        assert_eq!(
            sqlite_file("sqlite:/abs/x.db?mode=rwc"),
            Some(PathBuf::from("/abs/x.db"))
        );
        assert_eq!(sqlite_file("sqlite::memory:"), None);
        assert_eq!(sqlite_file("postgres://host/db"), None);
    }
}
