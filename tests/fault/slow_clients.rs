//! Slow and many clients against the real binary: a client trickling its request head is
//! closed at the header timeout; 600 stalled uploads delay neither a download nor a job;
//! more idle connections than descriptors allow wait for a slot instead of exhausting the
//! descriptors; a failed authentication is logged with the address and without the secret.

use crate::support::{Api, QUICK, Server, small_campaign};
use reqwest::StatusCode;
use serde_json::Value;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::TcpStream;

fn address(server: &Server) -> String {
    server.base.trim_start_matches("http://").to_owned()
}

/// Raises this process's descriptor limit to its hard limit (hundreds of client sockets).
fn raise_own_descriptor_limit() {
    use rustix::process::{Resource, Rlimit, getrlimit, setrlimit};
    let limit = getrlimit(Resource::Nofile);
    let _ = setrlimit(
        Resource::Nofile,
        Rlimit {
            current: limit.maximum,
            maximum: limit.maximum,
        },
    );
}

#[tokio::test]
async fn a_client_trickling_its_request_head_is_closed_at_the_header_timeout() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(
        &dir.path().join("data"),
        &["--header-read-timeout-secs", "1", "--min-free-space", "0"],
    );
    let mut stream = TcpStream::connect(address(&server)).await.unwrap();
    let started = Instant::now();
    let head = b"GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Slow: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa";
    let mut closed_after = None;
    for byte in head.iter() {
        if stream.write_all(&[*byte]).await.is_err() {
            closed_after = Some(started.elapsed());
            break;
        }
        let mut buffer = [0u8; 64];
        match tokio::time::timeout(Duration::from_millis(100), stream.read(&mut buffer)).await {
            Ok(Ok(0)) | Ok(Err(_)) => {
                closed_after = Some(started.elapsed());
                break;
            }
            _ => {}
        }
    }
    let closed_after = closed_after.expect("the server kept a trickling client for 8 s");
    eprintln!("a trickling client was closed after {closed_after:?} (timeout 1 s)");
    assert!(
        closed_after >= Duration::from_millis(900),
        "{closed_after:?}"
    );
    assert!(closed_after < Duration::from_secs(5), "{closed_after:?}");
}

/// Downloads `file` and returns how long it took.
async fn download(api: &Api, file: &str) -> Duration {
    let started = Instant::now();
    let response = api
        .client
        .get(format!("{}/api/v1/files/{file}/content", api.base))
        .bearer_auth(&api.token)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    response.bytes().await.unwrap();
    started.elapsed()
}

/// Uploads a recording and returns how long until its decode job had finished.
async fn decoded(api: &Api, campaign: &str, bytes: Vec<u8>) -> Duration {
    let started = Instant::now();
    let response = api
        .upload(campaign, "imu", "application/octet-stream", bytes)
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::CREATED);
    let file: Value = response.json().await.unwrap();
    let id = file["id"].as_str().unwrap();
    loop {
        let record = api.get(&format!("/api/v1/files/{id}")).await;
        if record["analysis_state"] != "pending" {
            assert_eq!(record["analysis_state"], "valid", "{record}");
            return started.elapsed();
        }
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "decode starved"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
}

#[tokio::test]
async fn six_hundred_stalled_uploads_delay_neither_a_download_nor_a_job() {
    raise_own_descriptor_limit();
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    let args: Vec<&str> = QUICK
        .iter()
        .copied()
        .chain([
            "--max-connections",
            "1000",
            "--upload-idle-timeout-secs",
            "120",
            "--header-read-timeout-secs",
            "60",
            "--min-free-space",
            "0",
        ])
        .collect();
    let server = Server::start(&data, &args);
    let token = server.admin_token();
    let api = Api::new(&server, &token);
    let (simulated, imr) = tokio::task::spawn_blocking(|| small_campaign(44))
        .await
        .unwrap();
    let campaign = api.campaign_for(&simulated, "Stalled").await;
    let short = |n: u8| {
        let mut bytes = imr[..512 + 32 * 20_000].to_vec();
        let last = bytes.len() - 1;
        bytes[last] ^= n;
        bytes
    };
    let response = api
        .upload(&campaign, "imu", "application/octet-stream", imr.clone())
        .await
        .unwrap();
    let big: Value = response.json().await.unwrap();
    let big = big["id"].as_str().unwrap().to_owned();
    api.settle(Duration::from_secs(120)).await;

    let download_before = download(&api, &big).await;
    let decode_before = decoded(&api, &campaign, short(1)).await;

    // 600 uploads that send their head and a first kilobyte, then nothing.
    let head = format!(
        "POST /api/v1/campaigns/{campaign}/files?kind=imu HTTP/1.1\r\nHost: localhost\r\n\
         Authorization: Bearer {token}\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: 10000000\r\n\r\n"
    );
    let mut stalled = Vec::new();
    for _ in 0..600 {
        let mut stream = TcpStream::connect(address(&server)).await.unwrap();
        stream.write_all(head.as_bytes()).await.unwrap();
        stream.write_all(&[0u8; 1024]).await.unwrap();
        stalled.push(stream);
    }
    // Every one of them has reached its handler: 600 temporaries in the blob store.
    let deadline = Instant::now() + Duration::from_secs(30);
    while std::fs::read_dir(data.join("blobs/tmp")).unwrap().count() < 600 {
        assert!(
            Instant::now() < deadline,
            "the stalled uploads did not all start"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }

    let download_during = download(&api, &big).await;
    let decode_during = decoded(&api, &campaign, short(2)).await;
    eprintln!(
        "with 600 stalled uploads: download {download_during:?} (before {download_before:?}), \
         upload and decode {decode_during:?} (before {decode_before:?})"
    );
    // Generous: the point is that they finish at all (before, they waited for the
    // stalled uploads to give up).
    assert!(download_during < Duration::from_secs(20));
    assert!(decode_during < Duration::from_secs(30));

    // The clients go away: every temporary goes with them.
    drop(stalled);
    let deadline = Instant::now() + Duration::from_secs(20);
    while std::fs::read_dir(data.join("blobs/tmp")).unwrap().count() > 0 {
        assert!(
            Instant::now() < deadline,
            "temporaries of closed uploads remain"
        );
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
}

#[tokio::test]
async fn more_idle_connections_than_descriptors_wait_for_a_slot() {
    if std::process::Command::new("prlimit")
        .arg("--version")
        .output()
        .is_err()
    {
        assert!(
            !crate::support::required(),
            "BEARING_TRANSFER_FAULT_TESTS=require, but prlimit (util-linux) is missing"
        );
        eprintln!("skipped: prlimit (util-linux) is not installed");
        return;
    }
    raise_own_descriptor_limit();
    let dir = tempfile::tempdir().unwrap();
    // 512 descriptors for the server: it caps itself at (512 − 256) / 2 = 128 connections.
    let server = Server::start_with(
        &["prlimit", "--nofile=512:512", "--"],
        &dir.path().join("data"),
        &["--header-read-timeout-secs", "1", "--min-free-space", "0"],
    );
    assert!(
        server
            .logs()
            .iter()
            .any(|l| l.contains("--max-connections 1024 lowered to 128")),
        "{:#?}",
        server.logs()
    );
    // 600 idle connections (held in the listen backlog beyond the cap).
    let mut idle = Vec::new();
    for _ in 0..600 {
        if let Ok(Ok(stream)) =
            tokio::time::timeout(Duration::from_secs(2), TcpStream::connect(address(&server))).await
        {
            idle.push(stream);
        }
    }
    let started = Instant::now();
    let health = reqwest::Client::new()
        .get(server.url("/healthz"))
        .timeout(Duration::from_secs(60))
        .send()
        .await
        .unwrap();
    assert_eq!(health.status(), StatusCode::OK);
    eprintln!(
        "{} idle connections against a cap of 128: a new client answered after {:?}",
        idle.len(),
        started.elapsed()
    );
    let exhausted: Vec<String> = server
        .logs()
        .into_iter()
        .filter(|l| l.contains("accepting a connection failed"))
        .collect();
    assert!(exhausted.is_empty(), "{exhausted:#?}");
    drop(idle);
}

#[tokio::test]
async fn a_failed_authentication_is_logged_with_the_address_and_without_the_secret() {
    let dir = tempfile::tempdir().unwrap();
    let server = Server::start(&dir.path().join("data"), &["--min-free-space", "0"]);
    let secret = "bt_0123456789abcdef-not-a-real-token";
    let response = reqwest::Client::new()
        .get(server.url("/api/v1/campaigns"))
        .bearer_auth(secret)
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::UNAUTHORIZED);
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        let logs = server.logs();
        if let Some(line) = logs.iter().find(|l| l.contains("failed authentication")) {
            assert!(line.contains("127.0.0.1"), "{line}");
            break;
        }
        assert!(Instant::now() < deadline, "{logs:#?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    }
    assert!(!server.logs().iter().any(|l| l.contains(secret)));
}
