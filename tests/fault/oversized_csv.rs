//! 1 GB of zeros uploaded as a CSV recording: the server stays under 200 MB of memory, the
//! file ends `invalid` with a short error, and other writes are answered in their normal
//! time throughout (before the bound, the CSV reader grew an 11-GB record and the decode
//! job held the database's write lock for minutes).

use crate::support::{Api, QUICK, Server};
use bytes::Bytes;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const UPLOAD_BYTES: usize = 1 << 30;
const CHUNK: usize = 1 << 20;
static ZEROS: [u8; CHUNK] = [0; CHUNK];
/// The server's resident memory must stay below this (the bound).
const MAX_RSS_KIB: u64 = 200 * 1024;
/// A write answered later than this was blocked: the bound is generous (a normal write
/// takes milliseconds) and still far below the minutes the lock was held, or the database's
/// busy timeout after which a write would fail.
const MAX_WRITE_S: f64 = 10.0;

#[tokio::test]
async fn a_gigabyte_of_zeros_as_csv_stays_small_and_blocks_no_write() {
    // On the build's disk, not a memory-backed /tmp.
    let dir = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let data = dir.path().join("data");
    let args: Vec<&str> = QUICK
        .iter()
        .copied()
        .chain(["--max-upload", "2GiB", "--min-free-space", "0"])
        .collect();
    let server = Server::start(&data, &args);
    let token = server.admin_token();
    let api = Api::new(&server, &token);
    let lineage = api
        .post_json(
            "/api/v1/nets",
            json!({"name": "n", "lineage": "zeros net",
                   "points": [{"id": "A", "e_m": 0.0, "n_m": 0.0}, {"id": "B", "e_m": 1.0, "n_m": 1.0}]}),
        )
        .await
        .json::<Value>()
        .await
        .unwrap()["lineage_id"]
        .clone();
    let campaign_json = move |name: String| {
        json!({"name": name, "site": "s",
               "head_position": {"latitude_deg": 46.0, "longitude_deg": 8.0, "height_m": 1000.0},
               "net": {"lineage": lineage}})
    };
    let campaign: Value = api
        .post_json("/api/v1/campaigns", campaign_json("zeros".into()))
        .await
        .json()
        .await
        .unwrap();
    let campaign = campaign["id"].as_str().unwrap().to_owned();

    // Normal time: a few writes before anything else happens.
    let mut normal = Vec::new();
    for i in 0..5 {
        let started = Instant::now();
        let response = api
            .post_json("/api/v1/campaigns", campaign_json(format!("before {i}")))
            .await;
        assert_eq!(response.status(), StatusCode::CREATED);
        normal.push(started.elapsed().as_secs_f64());
    }

    // Memory sampled, and a write every 200 ms, while the upload and its decode run.
    let done = Arc::new(AtomicBool::new(false));
    let peak_rss = Arc::new(AtomicU64::new(0));
    let sampler = {
        let (done, peak_rss) = (done.clone(), peak_rss.clone());
        let pid = server.pid();
        tokio::spawn(async move {
            while !done.load(Ordering::Relaxed) {
                if let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status"))
                    && let Some(kib) = status
                        .lines()
                        .find_map(|l| l.strip_prefix("VmRSS:"))
                        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
                {
                    peak_rss.fetch_max(kib, Ordering::Relaxed);
                }
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
        })
    };
    let writer = {
        let (done, api, campaign_json) = (done.clone(), api.clone(), campaign_json.clone());
        tokio::spawn(async move {
            let mut latencies = Vec::new();
            let mut n = 0;
            while !done.load(Ordering::Relaxed) {
                n += 1;
                let started = Instant::now();
                let response = api
                    .post_json("/api/v1/campaigns", campaign_json(format!("during {n}")))
                    .await;
                let status = response.status();
                let text = response.text().await.unwrap_or_default();
                latencies.push((started.elapsed().as_secs_f64(), status, text));
                tokio::time::sleep(Duration::from_millis(200)).await;
            }
            latencies
        })
    };

    let started = Instant::now();
    let body = futures::stream::iter(
        (0..UPLOAD_BYTES / CHUNK).map(|_| Ok::<_, std::io::Error>(Bytes::from_static(&ZEROS))),
    );
    let response = api
        .client
        .post(format!(
            "{}/api/v1/campaigns/{campaign}/files?kind=imu&format=csv",
            api.base
        ))
        .bearer_auth(&token)
        .header("content-type", "text/csv")
        .header("content-length", UPLOAD_BYTES.to_string())
        .body(reqwest::Body::wrap_stream(body))
        .send()
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::CREATED);
    let upload_s = started.elapsed().as_secs_f64();
    let file: Value = response.json().await.unwrap();
    let file_id = file["id"].as_str().unwrap().to_owned();
    let record = loop {
        let record = api.get(&format!("/api/v1/files/{file_id}")).await;
        if record["analysis_state"] != "pending" {
            break record;
        }
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "still pending"
        );
        tokio::time::sleep(Duration::from_millis(100)).await;
    };
    let decoded_s = started.elapsed().as_secs_f64();
    // A little longer, for writes after the decode.
    tokio::time::sleep(Duration::from_secs(1)).await;
    done.store(true, Ordering::Relaxed);
    sampler.await.unwrap();
    let writes = writer.await.unwrap();
    let peak_hwm = server.memory_kib("VmHWM");

    let analysis = record["analysis"].to_string();
    let slowest = writes.iter().map(|w| w.0).fold(0.0, f64::max);
    let normal_s = normal.iter().copied().fold(0.0, f64::max);
    eprintln!(
        "1 GiB of zeros as CSV: uploaded in {upload_s:.1} s, invalid after {decoded_s:.1} s; \
         server RSS peak {} MiB (VmHWM {} MiB); {} writes meanwhile, slowest {slowest:.3} s \
         (before: slowest {normal_s:.3} s); error {} bytes",
        peak_rss.load(Ordering::Relaxed) / 1024,
        peak_hwm / 1024,
        writes.len(),
        analysis.len()
    );
    assert_eq!(record["analysis_state"], "invalid", "{record}");
    assert!(analysis.len() < 2_000, "{analysis}");
    assert!(analysis.contains("65536"), "{analysis}");
    assert!(peak_hwm < MAX_RSS_KIB, "peak RSS {peak_hwm} KiB");
    assert!(writes.len() >= 3, "{writes:?}");
    for (seconds, status, text) in &writes {
        assert_eq!(*status, StatusCode::CREATED, "{text}");
        assert!(*seconds < MAX_WRITE_S, "a write took {seconds} s");
    }
    drop(server);
}
