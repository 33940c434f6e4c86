//! One bad file, one slow client, one bad name: refused with a clear answer, bounded in
//! what it costs, and leaving nothing behind. (The faults that need the real binary, a
//! kill or a full file system are in `tests/fault/`.)

use crate::helpers::{
    TestApp, assert_problem, spawn_app, spawn_app_with, stationary_recording, test_config,
};
use bearing_transfer::imu::ImuFormat;
use bearing_transfer::imu::imr::ImrHeader;
use bearing_transfer::service::app::Application;
use bearing_transfer::service::storage::{AnalysisState, FileFormat, FileKind, NewFile};
use bearing_transfer::survey::seed_data;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::io::{Read, Write};
use std::net::TcpStream;
use std::time::{Duration, Instant};

async fn upload_as(app: &TestApp, campaign: &str, query: &str, body: Vec<u8>) -> reqwest::Response {
    app.post(
        &format!("/api/v1/campaigns/{campaign}/files?kind=imu{query}"),
        &app.admin_token,
    )
    .header("content-type", "application/octet-stream")
    .body(body)
    .send()
    .await
    .unwrap()
}

/// The record of `file` once its analysis is no longer pending.
async fn analysed(app: &TestApp, file: &str) -> Value {
    for _ in 0..400 {
        let record = app.get_json(&format!("/api/v1/files/{file}")).await;
        if record["analysis_state"] != "pending" {
            return record;
        }
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
    panic!("file {file} stayed pending");
}

async fn campaign(app: &TestApp) -> String {
    app.seed_2004().await.2
}

#[tokio::test]
async fn empty_uploads_and_recordings_without_samples_are_refused_and_store_nothing() {
    let app = spawn_app().await;
    let campaign = campaign(&app).await;
    let before = app.blob_files().len();
    let empty = upload_as(&app, &campaign, "", Vec::new()).await;
    let problem = assert_problem(empty, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert!(
        problem["detail"].as_str().unwrap().contains("empty"),
        "{problem}"
    );

    let header_only = ImrHeader::new(100.0).bytes().to_vec();
    let response = upload_as(&app, &campaign, "", header_only).await;
    let problem = assert_problem(response, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["byte_offset"], 512, "{problem}");
    assert!(problem["detail"].as_str().unwrap().contains("no samples"));

    let csv_header =
        b"time[s],dtheta_x[rad],dtheta_y[rad],dtheta_z[rad],dv_x[m/s],dv_y[m/s],dv_z[m/s]\n";
    let response = upload_as(&app, &campaign, "&format=csv", csv_header.to_vec()).await;
    assert_problem(response, StatusCode::UNPROCESSABLE_ENTITY).await;

    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    assert_eq!(
        files.as_array().unwrap().len(),
        1,
        "only the protocol: {files}"
    );
    assert_eq!(app.blob_files().len(), before);
}

#[tokio::test]
async fn an_overlong_csv_header_makes_the_file_invalid_with_a_short_error() {
    let app = spawn_app().await;
    let campaign = campaign(&app).await;
    // 3 MiB of one header line naming a time column: recognised as CSV, never ending.
    let mut body = b"time[s],".to_vec();
    body.resize(3 << 20, b'a');
    let response = upload_as(&app, &campaign, "", body).await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let file: Value = response.json().await.unwrap();
    let record = analysed(&app, file["id"].as_str().unwrap()).await;
    assert_eq!(record["analysis_state"], "invalid", "{record}");
    let analysis = record["analysis"].to_string();
    assert!(
        analysis.len() < 2_000,
        "{} bytes: {analysis}",
        analysis.len()
    );
    assert!(analysis.contains("65536"), "{analysis}");
    // Listing the campaign's files stays small.
    let listing = app
        .get_bytes(
            &format!("/api/v1/campaigns/{campaign}/files"),
            &app.admin_token,
        )
        .await;
    assert!(listing.len() < 10_000, "{} bytes", listing.len());
}

#[tokio::test]
async fn absurd_imr_header_values_make_the_file_invalid_naming_field_and_offset() {
    let app = spawn_app().await;
    let campaign = campaign(&app).await;
    let mut header = ImrHeader::new(100.0);
    header.set_scale_factors(1e300, 1e-8);
    let response = upload_as(&app, &campaign, "", stationary_recording(&header, 100)).await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let file: Value = response.json().await.unwrap();
    let record = analysed(&app, file["id"].as_str().unwrap()).await;
    assert_eq!(record["analysis_state"], "invalid", "{record}");
    assert_eq!(record["analysis"]["error"]["field"], "dGyroScaleFactor");
    assert_eq!(record["analysis"]["error"]["byte_offset"], 33);
}

#[tokio::test]
async fn the_same_bytes_with_another_format_are_decoded_again() {
    let app = spawn_app().await;
    let campaign = campaign(&app).await;
    let bytes = stationary_recording(&ImrHeader::new(100.0), 300);
    let wrong = upload_as(&app, &campaign, "&format=psins", bytes.clone()).await;
    assert_eq!(wrong.status(), StatusCode::CREATED);
    let file: Value = wrong.json().await.unwrap();
    let id = file["id"].as_str().unwrap().to_owned();
    assert_eq!(analysed(&app, &id).await["analysis_state"], "invalid");

    let right = upload_as(&app, &campaign, "&format=imr", bytes.clone()).await;
    assert_eq!(right.status(), StatusCode::OK);
    let record: Value = right.json().await.unwrap();
    assert_eq!(record["id"], id.as_str());
    assert_eq!(record["analysis_state"], "pending");
    let record = analysed(&app, &id).await;
    assert_eq!(record["analysis_state"], "valid", "{record}");
    assert_eq!(record["detected_format"], "imr");

    // Once more with the format it has: nothing to do.
    let same = upload_as(&app, &campaign, "&format=imr", bytes).await;
    assert_eq!(same.status(), StatusCode::OK);
    let jobs = app
        .get_json(&format!("/api/v1/jobs?campaign_id={campaign}"))
        .await;
    let decodes = jobs
        .as_array()
        .unwrap()
        .iter()
        .filter(|j| j["kind"] == "decode" && j["file_id"] == id.as_str())
        .count();
    assert_eq!(decodes, 2, "{jobs:#}");
}

#[tokio::test]
async fn a_pending_recording_without_a_job_gets_one_at_the_next_start() {
    let app = spawn_app().await;
    let campaign = campaign(&app).await;
    // What an older version could leave after a crash between its two transactions: the
    // recording's blob and record, pending, and no decode job.
    let bytes = stationary_recording(&ImrHeader::new(100.0), 200);
    let mut upload = app.state.blobs.begin(1 << 20).await.unwrap();
    upload.write(bytes.clone().into()).await.unwrap();
    let received = upload.finish().await.unwrap();
    let sha256 = received.sha256.clone();
    received.commit().await.unwrap();
    let (stranded, created) = app
        .state
        .storage
        .insert_file(&NewFile {
            id: uuid::Uuid::now_v7(),
            campaign_id: campaign.parse().unwrap(),
            kind: FileKind::Imu,
            filename: Some("stranded.imr".into()),
            media_type: "application/octet-stream".into(),
            size_bytes: bytes.len() as i64,
            sha256,
            detected_format: Some(FileFormat::Imu(ImuFormat::Imr)),
            analysis_state: AnalysisState::Pending,
            analysis: None,
            uploaded_at: time::OffsetDateTime::now_utc(),
            uploaded_by: "test".into(),
        })
        .await
        .unwrap();
    assert!(created);
    // A second start on the same data directory reconciles it; the running workers decode.
    let restarted = Application::build(test_config(app.data_dir.path()))
        .await
        .unwrap();
    drop(restarted);
    let record = analysed(&app, &stranded.id.to_string()).await;
    assert_eq!(record["analysis_state"], "valid", "{record}");
}

/// The server's address, for a raw connection.
fn address(app: &TestApp) -> String {
    app.base.trim_start_matches("http://").to_owned()
}

/// Writes raw bytes to the server at `address` and returns how long until it closed the
/// connection, and what it answered.
fn closed_after(address: &str, request: &[u8], limit: Duration) -> (Duration, Vec<u8>) {
    let mut stream = TcpStream::connect(address).unwrap();
    stream.set_read_timeout(Some(limit)).unwrap();
    let started = Instant::now();
    stream.write_all(request).unwrap();
    let mut answer = Vec::new();
    let mut buffer = [0u8; 4096];
    loop {
        match stream.read(&mut buffer) {
            Ok(0) => break,
            Ok(n) => answer.extend_from_slice(&buffer[..n]),
            Err(e) if e.kind() == std::io::ErrorKind::ConnectionReset => break,
            Err(e) => panic!("the server kept the connection open for {limit:?}: {e}"),
        }
    }
    (started.elapsed(), answer)
}

/// The server's answer to the raw `request`, read on a blocking thread until it closes the
/// connection (within 20 s).
async fn answer_to(app: &TestApp, request: String) -> Vec<u8> {
    let address = address(app);
    tokio::task::spawn_blocking(move || {
        closed_after(&address, request.as_bytes(), Duration::from_secs(20)).1
    })
    .await
    .unwrap()
}

#[tokio::test]
async fn slow_and_idle_connections_are_closed_after_the_header_timeout() {
    let app = spawn_app_with(|c| c.http.header_read_timeout_secs = 0.5).await;
    let probe = address(&app);
    tokio::task::spawn_blocking(move || {
        // Half a request head, then nothing.
        let (took, _) = closed_after(
            &probe,
            b"GET /healthz HTTP/1.1\r\nHost: x\r\n",
            Duration::from_secs(20),
        );
        assert!(took >= Duration::from_millis(400), "{took:?}");
        // Nothing at all.
        let (took, answer) = closed_after(&probe, b"", Duration::from_secs(20));
        assert!(answer.is_empty());
        assert!(took >= Duration::from_millis(400), "{took:?}");
        // A keep-alive connection idle after its request.
        let (took, answer) = closed_after(
            &probe,
            b"GET /healthz HTTP/1.1\r\nHost: x\r\n\r\n",
            Duration::from_secs(20),
        );
        assert!(String::from_utf8_lossy(&answer).starts_with("HTTP/1.1 200"));
        assert!(took >= Duration::from_millis(400), "{took:?}");
    })
    .await
    .unwrap();
}

#[tokio::test]
async fn a_stalled_upload_is_answered_408_and_leaves_nothing() {
    let app = spawn_app_with(|c| c.http.upload_idle_timeout_secs = 0.5).await;
    let campaign = campaign(&app).await;
    let blobs_before = app.blob_files().len();
    let request = format!(
        "POST /api/v1/campaigns/{campaign}/files?kind=imu HTTP/1.1\r\nHost: x\r\n\
         Authorization: Bearer {}\r\nContent-Type: application/octet-stream\r\n\
         Content-Length: 1000000\r\n\r\n0123456789",
        app.admin_token
    );
    let answer = answer_to(&app, request).await;
    let answer = String::from_utf8_lossy(&answer);
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains("too slowly"), "{answer}");
    assert_eq!(app.blob_files().len(), blobs_before, "no temporary is left");
}

#[tokio::test]
async fn a_request_body_that_does_not_arrive_is_answered_408() {
    let app = spawn_app_with(|c| c.http.request_timeout_secs = 0.5).await;
    let request = format!(
        "POST /api/v1/campaigns HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {}\r\n\
         Content-Type: application/json\r\nContent-Length: 1000\r\n\r\n{{\"name\":",
        app.admin_token
    );
    let answer = answer_to(&app, request).await;
    assert!(String::from_utf8_lossy(&answer).starts_with("HTTP/1.1 408"));
}

#[tokio::test]
async fn the_role_is_checked_before_the_body_is_read() {
    let app = spawn_app().await;
    let reader = app.token("reader").await;
    // The body is announced and never sent: the answer comes anyway.
    let request = format!(
        "POST /api/v1/campaigns HTTP/1.1\r\nHost: x\r\nAuthorization: Bearer {reader}\r\n\
         Content-Type: application/json\r\nContent-Length: 1000000\r\n\r\n"
    );
    let address = address(&app);
    let answer = tokio::task::spawn_blocking(move || {
        let mut stream = TcpStream::connect(address).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(10)))
            .unwrap();
        stream.write_all(request.as_bytes()).unwrap();
        let mut buffer = [0u8; 4096];
        let n = stream.read(&mut buffer).expect("answered before the body");
        String::from_utf8_lossy(&buffer[..n]).into_owned()
    })
    .await
    .unwrap();
    assert!(answer.starts_with("HTTP/1.1 403"), "{answer}");
}

#[tokio::test]
async fn failed_authentications_are_limited_per_address_with_retry_after() {
    let app = spawn_app_with(|c| c.http.auth_failure_limit = 3).await;
    for _ in 0..3 {
        let response = app
            .get_response("/api/v1/campaigns", "bt_not-a-token")
            .await;
        assert_problem(response, StatusCode::UNAUTHORIZED).await;
    }
    let limited = app
        .get_response("/api/v1/campaigns", "bt_not-a-token")
        .await;
    let retry_after: u64 = limited.headers()["retry-after"]
        .to_str()
        .unwrap()
        .parse()
        .unwrap();
    assert!((1..=61).contains(&retry_after), "{retry_after}");
    assert_problem(limited, StatusCode::TOO_MANY_REQUESTS).await;
    // The address is limited whatever it sends, until its window ends.
    let valid = app
        .get_response("/api/v1/campaigns", &app.admin_token)
        .await;
    assert_eq!(valid.status(), StatusCode::TOO_MANY_REQUESTS);
    // Open endpoints stay open.
    let health = app.client.get(app.url("/healthz")).send().await.unwrap();
    assert_eq!(health.status(), StatusCode::OK);
}

#[tokio::test]
async fn api_answers_are_not_stored_or_sniffed_and_the_docs_cannot_be_framed() {
    let app = spawn_app().await;
    let (_, _, campaign) = app.seed_2004().await;
    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    for path in [
        format!("/api/v1/campaigns/{campaign}"),
        format!("/api/v1/files/{}/content", files[0]["id"].as_str().unwrap()),
    ] {
        let response = app.get_response(&path, &app.admin_token).await;
        assert_eq!(response.status(), StatusCode::OK, "{path}");
        assert_eq!(response.headers()["x-content-type-options"], "nosniff");
        assert_eq!(response.headers()["cache-control"], "no-store", "{path}");
    }
    let docs = app.client.get(app.url("/docs/")).send().await.unwrap();
    assert_eq!(docs.headers()["x-frame-options"], "DENY");
    let csp = docs.headers()["content-security-policy"].to_str().unwrap();
    assert!(csp.contains("frame-ancestors 'none'") && csp.contains("script-src 'self'"));
}

#[tokio::test]
async fn readiness_and_uploads_follow_the_free_space_threshold() {
    let app = spawn_app_with(|c| c.http.min_free_space_bytes = u64::MAX / 4).await;
    let ready = app.client.get(app.url("/readyz")).send().await.unwrap();
    let problem = assert_problem(ready, StatusCode::SERVICE_UNAVAILABLE).await;
    assert!(
        problem["detail"].as_str().unwrap().contains("full"),
        "{problem}"
    );
    let campaign = app
        .create_campaign(
            "Full disk",
            json!({"lineage": app.create_lineage("Full disk net", &seed_data::april_2004_net()).await["lineage_id"]}),
        )
        .await;
    let response = app
        .upload(
            campaign["id"].as_str().unwrap(),
            "protocol",
            "application/json",
            seed_data::CAMPAIGN_2004_JSON,
        )
        .await;
    let problem = assert_problem(response, StatusCode::INSUFFICIENT_STORAGE).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("storage is full")
    );
    assert!(app.blob_files().is_empty());
}

#[tokio::test]
async fn bad_names_numbers_and_a_byte_order_mark() {
    let app = spawn_app().await;
    let (lineage, _, campaign) = app.seed_2004().await;

    // A protocol saved with a UTF-8 byte order mark is still JSON.
    let other = app
        .create_campaign("With BOM", json!({"lineage": lineage}))
        .await;
    let mut bom = b"\xEF\xBB\xBF".to_vec();
    bom.extend_from_slice(seed_data::CAMPAIGN_2004_JSON.as_bytes());
    let response = app
        .upload(
            other["id"].as_str().unwrap(),
            "protocol",
            "application/json",
            bom,
        )
        .await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let record: Value = response.json().await.unwrap();
    assert_eq!(record["detected_format"], "protocol-json");

    // time_s=NaN for a GSI file.
    let response = app
        .post(
            &format!(
                "/api/v1/campaigns/{campaign}/files?kind=protocol&set_id=H1&station=SK2004&time_s=NaN"
            ),
            &app.admin_token,
        )
        .header("content-type", "text/plain")
        .body("110001+0000SK2004 21.324+00000000 22.324+10000000\n")
        .send()
        .await
        .unwrap();
    let problem = assert_problem(response, StatusCode::BAD_REQUEST).await;
    assert!(
        problem["detail"].as_str().unwrap().contains("time_s"),
        "{problem}"
    );

    // Names with NUL or bidirectional overrides.
    for name in ["nul\u{0}name", "evil\u{202e}gpj.exe"] {
        let response = app
            .post_json(
                "/api/v1/campaigns",
                &json!({
                    "name": name, "site": "Sedrun",
                    "head_position": {"latitude_deg": 46.68, "longitude_deg": 8.77, "height_m": 1390.0},
                    "net": {"lineage": lineage},
                }),
            )
            .await;
        let problem = assert_problem(response, StatusCode::UNPROCESSABLE_ENTITY).await;
        assert_eq!(problem["errors"][0]["pointer"], "/name", "{problem}");
    }
    let response = app
        .post_json(
            "/api/v1/tokens",
            &json!({"name": "a\u{2066}b", "role": "reader"}),
        )
        .await;
    assert_problem(response, StatusCode::UNPROCESSABLE_ENTITY).await;

    // Coordinates of ±1e308 are finite but no coordinate.
    for e_m in [1e308, -1e308] {
        let response = app
            .post_json(
                "/api/v1/nets",
                &json!({"name": "huge", "lineage": format!("huge {e_m}"),
                    "points": [{"id": "A", "e_m": e_m, "n_m": 0.0}, {"id": "B", "e_m": 1.0, "n_m": 1.0}]}),
            )
            .await;
        let problem = assert_problem(response, StatusCode::UNPROCESSABLE_ENTITY).await;
        assert!(problem.to_string().contains("e_m"), "{problem}");
    }
}
