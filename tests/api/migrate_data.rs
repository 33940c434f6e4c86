//! `bearing-transfer migrate-data` (issue 14 §3): an installation moved to another database
//! (PostgreSQL when the tests have a server, another SQLite file otherwise) and data
//! directory serves exactly what the original served; a move into a database that is not
//! empty, and one from a damaged blob store, are refused with nothing written.

use crate::backup::{everything, wait_for_jobs};
use crate::cli::{BINARY, serve_with};
use reqwest::Client;
use serde_json::Value;
use std::path::Path;
use std::process::{Command, Output};

/// An installation's database and data directory, and its object store if it has one.
struct Installation<'a> {
    url: String,
    dir: &'a Path,
    blob_store: Option<String>,
}

fn migrate_data(from: &Installation, to: &Installation) -> Output {
    let mut command = Command::new(BINARY);
    command
        .args(["migrate-data", "--from", &from.url, "--to", &to.url])
        .arg("--from-data-dir")
        .arg(from.dir)
        .arg("--to-data-dir")
        .arg(to.dir);
    if let Some(store) = &from.blob_store {
        command.args(["--from-blob-store", store]);
    }
    if let Some(store) = &to.blob_store {
        command.args(["--to-blob-store", store]);
    }
    command.output().unwrap()
}

/// An installation on SQLite and its data directory alone.
fn local(dir: &Path) -> Installation<'_> {
    Installation {
        url: sqlite_url(dir),
        dir,
        blob_store: None,
    }
}

fn sqlite_url(dir: &Path) -> String {
    format!(
        "sqlite://{}",
        dir.join("bearing-transfer.sqlite3").display()
    )
}

/// Rows per table in a report, by table name.
fn rows(report: &Value, table: &str) -> u64 {
    report["tables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|t| t["table"] == table)
        .unwrap_or_else(|| panic!("no {table} in {report:#}"))["rows"]
        .as_u64()
        .unwrap()
}

async fn campaign_count(url: &str) -> i64 {
    let pool = sqlx::SqlitePool::connect(url).await.unwrap();
    sqlx::query_scalar("SELECT COUNT(*) FROM campaigns")
        .fetch_one(&pool)
        .await
        .unwrap()
}

#[tokio::test]
async fn a_moved_installation_serves_every_record_hash_and_evaluation_of_the_original() {
    let dir = tempfile::tempdir().unwrap();
    let original = dir.path().join("original");
    let (server, base, stderr) = serve_with(&original, &["--demo"]);
    let token = stderr
        .iter()
        .find_map(|l| l.strip_prefix("admin token: "))
        .expect("a first start prints the admin token")
        .to_owned();
    let client = Client::new();
    wait_for_jobs(&client, &base, &token).await;
    let before = everything(&client, &base, &token).await;
    drop(server);

    let moved = dir.path().join("moved");
    let target = crate::database::storage_config(&moved);
    crate::database::prepare(&target).await;
    let target_url = target.effective_database_url();
    // PostgreSQL and an object store where the tests have them: what a team moves to.
    let moved_installation = Installation {
        url: target_url.clone(),
        dir: &moved,
        blob_store: target.blob_store.clone(),
    };
    let source = local(&original);
    let output = migrate_data(&source, &moved_installation);
    assert!(output.status.success(), "{output:?}");
    let report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert!(rows(&report, "evaluations") >= 3, "{report:#}");
    assert!(rows(&report, "navigations") >= 1, "{report:#}");
    assert!(rows(&report, "tokens") >= 1, "{report:#}");
    let blobs = &report["blobs"];
    assert!(blobs["referenced"].as_u64().unwrap() >= 4, "{report:#}");
    assert_eq!(blobs["copied"], blobs["referenced"], "{report:#}");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("counts and sha-256 verified"), "{stderr}");

    let mut serve_args = vec!["--database-url", &target_url];
    if let Some(store) = &target.blob_store {
        serve_args.extend(["--blob-store", store]);
    }
    let (_moved_server, moved_base, moved_stderr) = serve_with(&moved, &serve_args);
    assert!(
        !moved_stderr.iter().any(|l| l.contains("admin token:")),
        "the moved database has its tokens: {moved_stderr:#?}"
    );
    let after = everything(&client, &moved_base, &token).await;
    assert!(
        before.iter().any(|(p, _)| p.starts_with("/api/v1/files/")),
        "{before:#?}"
    );
    assert_eq!(before.len(), after.len());
    for ((path, a), (path_b, b)) in before.iter().zip(&after) {
        assert_eq!(path, path_b);
        assert_eq!(a, b, "{path} differs after the move");
    }

    // Into a database that is not empty: refused, and it keeps what it had.
    let again = migrate_data(&source, &moved_installation);
    assert!(!again.status.success());
    let message = String::from_utf8_lossy(&again.stderr);
    assert!(message.contains("is not empty"), "{message}");
    assert_eq!(everything(&client, &moved_base, &token).await, after);

    // And on again, from the moved installation (PostgreSQL and an object store, where the
    // tests have them) to a SQLite file and a directory: the same digests of every table.
    let back = dir.path().join("back");
    let output = migrate_data(&moved_installation, &local(&back));
    assert!(output.status.success(), "{output:?}");
    let back_report: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(back_report["tables"], report["tables"]);
    assert_eq!(back_report["blobs"]["bytes"], report["blobs"]["bytes"]);

    // A blob damaged on disk: refused before any record is written.
    let damaged_blob = std::fs::read_dir(original.join("blobs/sha256"))
        .unwrap()
        .flat_map(|d| std::fs::read_dir(d.unwrap().path()).unwrap())
        .map(|f| f.unwrap().path())
        .find(|p| p.is_file())
        .unwrap();
    let mut bytes = std::fs::read(&damaged_blob).unwrap();
    bytes[0] ^= 0xff;
    std::fs::write(&damaged_blob, bytes).unwrap();
    let broken = dir.path().join("broken");
    let output = migrate_data(&source, &local(&broken));
    assert!(!output.status.success());
    let message = String::from_utf8_lossy(&output.stderr);
    assert!(message.contains("is damaged"), "{message}");
    assert_eq!(campaign_count(&sqlite_url(&broken)).await, 0);
}
