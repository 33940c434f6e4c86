//! `backup` while the service runs, `restore` into a fresh directory: every record, hash,
//! file and evaluation of the restored service equals the original's.

use crate::cli::{BINARY, serve_with};
use reqwest::Client;
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::path::Path;
use std::process::{Command, Output};
use std::time::Duration;

/// `bearing-transfer <command> <backup> --data-dir <data_dir>` (backup or restore).
fn run(command: &str, backup: &Path, data_dir: &Path) -> Output {
    Command::new(BINARY)
        .arg(command)
        .arg(backup)
        .arg("--data-dir")
        .arg(data_dir)
        .output()
        .unwrap()
}

/// GETs `path`; anything but 200 fails the test.
async fn fetch(client: &Client, base: &str, token: &str, path: &str) -> reqwest::Response {
    let response = client
        .get(format!("{base}{path}"))
        .bearer_auth(token)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), 200, "GET {path}");
    response
}

async fn get(client: &Client, base: &str, token: &str, path: &str) -> Value {
    fetch(client, base, token, path).await.json().await.unwrap()
}

async fn bytes(client: &Client, base: &str, token: &str, path: &str) -> Vec<u8> {
    fetch(client, base, token, path)
        .await
        .bytes()
        .await
        .unwrap()
        .to_vec()
}

/// Everything the API shows of a service, as (path, document) pairs, file contents as
/// their sha-256.
pub(crate) async fn everything(client: &Client, base: &str, token: &str) -> Vec<(String, Value)> {
    let mut seen = Vec::new();
    for path in [
        "/api/v1/nets",
        "/api/v1/lineages",
        "/api/v1/campaigns",
        "/api/v1/tokens",
        "/api/v1/jobs?limit=1000",
    ] {
        seen.push((path.to_owned(), get(client, base, token, path).await));
    }
    let campaigns = get(client, base, token, "/api/v1/campaigns").await;
    for campaign in campaigns.as_array().unwrap() {
        let id = campaign["id"].as_str().unwrap();
        let files_path = format!("/api/v1/campaigns/{id}/files");
        let files = get(client, base, token, &files_path).await;
        for file in files.as_array().unwrap() {
            let content = format!("/api/v1/files/{}/content", file["id"].as_str().unwrap());
            let sha256 = hex::encode(Sha256::digest(bytes(client, base, token, &content).await));
            assert_eq!(
                file["sha256"],
                sha256.as_str(),
                "{content} matches its record"
            );
            seen.push((content, Value::String(sha256)));
        }
        seen.push((files_path, files));
        let evaluations_path = format!("/api/v1/campaigns/{id}/evaluations");
        let evaluations = get(client, base, token, &evaluations_path).await;
        for evaluation in evaluations.as_array().unwrap() {
            let path = format!("/api/v1/evaluations/{}", evaluation["id"].as_str().unwrap());
            seen.push((path.clone(), get(client, base, token, &path).await));
            if let Some(navigation) =
                evaluation["provenance"]["navigation"]["navigation_id"].as_str()
            {
                let path = format!("/api/v1/navigations/{navigation}?series=true");
                seen.push((path.clone(), get(client, base, token, &path).await));
            }
        }
        seen.push((evaluations_path, evaluations));
    }
    seen
}

pub(crate) async fn wait_for_jobs(client: &Client, base: &str, token: &str) {
    for _ in 0..600 {
        let jobs = get(client, base, token, "/api/v1/jobs?limit=1000").await;
        let jobs = jobs.as_array().unwrap();
        if !jobs.is_empty()
            && jobs.iter().all(|j| {
                ["succeeded", "failed", "cancelled"].contains(&j["state"].as_str().unwrap())
            })
        {
            return;
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    panic!("the demo's jobs did not finish");
}

#[tokio::test]
async fn a_backup_taken_while_serving_restores_every_record_hash_and_evaluation() {
    let dir = tempfile::tempdir().unwrap();
    let (original, data, backup, restored) = (
        dir.path().join("original"),
        dir.path().join("original/data"),
        dir.path().join("backup"),
        dir.path().join("restored"),
    );
    std::fs::create_dir_all(&original).unwrap();
    let (_server, base, stderr) = serve_with(&data, &["--demo"]);
    let token = stderr
        .iter()
        .find_map(|l| l.strip_prefix("admin token: "))
        .expect("a first start prints the admin token")
        .to_owned();
    let client = Client::new();
    wait_for_jobs(&client, &base, &token).await;

    // Taken while the service runs (and keeps answering).
    let output = run("backup", &backup, &data);
    assert!(output.status.success(), "{output:?}");
    let manifest: Value =
        serde_json::from_slice(&std::fs::read(backup.join("manifest.json")).unwrap()).unwrap();
    assert!(manifest["blob_count"].as_u64().unwrap() >= 4, "{manifest}");

    // A second backup into the same directory is refused.
    let again = run("backup", &backup, &data);
    assert!(!again.status.success());

    let output = run("restore", &backup, &restored);
    assert!(output.status.success(), "{output:?}");
    // Restoring over a database is refused.
    let over = run("restore", &backup, &restored);
    assert!(!over.status.success());
    assert!(String::from_utf8_lossy(&over.stderr).contains("already has a database"));

    let (_copy, copy_base, copy_stderr) = serve_with(&restored, &[]);
    assert!(
        !copy_stderr.iter().any(|l| l.contains("admin token:")),
        "the restored database has its tokens: {copy_stderr:#?}"
    );
    let before = everything(&client, &base, &token).await;
    let after = everything(&client, &copy_base, &token).await;
    let count = |prefix: &str| before.iter().filter(|(p, _)| p.starts_with(prefix)).count();
    assert!(count("/api/v1/evaluations/") >= 3, "{before:#?}");
    assert!(
        count("/api/v1/navigations/") >= 1,
        "the demo navigates its simulated campaign"
    );
    assert!(
        count("/api/v1/files/") >= 4,
        "the demo's protocols and recording"
    );
    assert_eq!(before.len(), after.len());
    for ((path, a), (path_b, b)) in before.iter().zip(&after) {
        assert_eq!(path, path_b);
        assert_eq!(a, b, "{path} differs after the restore");
    }
}

#[test]
fn a_postgresql_installation_is_sent_to_pg_dump_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("backup");
    let output = Command::new(BINARY)
        .arg("backup")
        .arg(&dest)
        .arg("--data-dir")
        .arg(dir.path())
        // Never connected to: the URL alone says which backend it is.
        .args(["--database-url", "postgres://nobody@127.0.0.1:9/none"])
        .output()
        .unwrap();
    assert!(!output.status.success());
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("pg_dump"), "{stderr}");
    assert!(!dest.exists());
}

#[test]
fn files_in_an_object_store_are_left_to_its_replication_before_anything_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let dest = dir.path().join("backup");
    for command in ["backup", "restore"] {
        let output = Command::new(BINARY)
            .arg(command)
            .arg(&dest)
            .arg("--data-dir")
            .arg(dir.path().join("data"))
            // Never connected to: the setting alone says where the files are.
            .args(["--blob-store", "s3://survey-files/bt"])
            .output()
            .unwrap();
        assert!(!output.status.success());
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert!(
            stderr.contains("object store s3://survey-files/bt") && stderr.contains("replication"),
            "{command}: {stderr}"
        );
        assert!(!dest.exists());
    }
}
