//! The job queue through the API: a worker dying mid-job, retries, permanent failures,
//! cancellation and idempotency keys.

use crate::helpers::{assert_problem, spawn_app, spawn_app_with};
use bearing_transfer::service::app::standard_handlers;
use bearing_transfer::service::jobs::EvaluateHandler;
use bearing_transfer::service::jobs::{JobHandler, JobKind, JobProgress, WorkerPool};
use bearing_transfer::service::storage::{Heartbeat, NothingFollows, StorageError};
use bearing_transfer::service::time::now_millis;
use bearing_transfer::survey::seed_data;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::sync::Arc;

#[tokio::test]
async fn a_job_whose_worker_died_is_taken_over_and_completes_exactly_once() {
    let app = spawn_app_with(|config| config.workers.workers = 0).await;
    let (_, _, campaign) = app.seed_2004().await;
    let job = app.evaluate(&campaign).await;
    let job_id = job["id"].as_str().unwrap().to_owned();
    let storage = app.state.storage.clone();

    // A worker claims the job and computes its result, but stops heartbeating: its lease
    // of 1 ms runs out at once.
    let doomed = storage
        .claim_job("doomed", &[JobKind::Evaluate], now_millis(), 1)
        .await
        .unwrap()
        .expect("the queued job");
    assert_eq!(doomed.job.id.to_string(), job_id);
    let handler = EvaluateHandler::new(storage.clone(), app.state.blobs.clone());
    let (progress, _) = JobProgress::new();
    let late_output = handler.run(&doomed.job, &progress).await.unwrap();
    tokio::time::sleep(std::time::Duration::from_millis(5)).await;

    // A live worker takes it over.
    let config = crate::helpers::test_config(app.data_dir.path()).workers;
    let pool = WorkerPool::spawn(
        "rescuer",
        storage.clone(),
        standard_handlers(storage.clone(), app.state.blobs.clone()),
        config,
        Arc::new(tokio::sync::Notify::new()),
        app.state.metrics.clone(),
    );
    let finished = app.wait_for_job(&job_id).await;
    assert_eq!(finished["state"], "succeeded", "{finished}");
    assert_eq!(finished["attempts"], 2);
    assert!(
        finished["error"]["message"]
            .as_str()
            .unwrap()
            .contains("taken over")
    );

    // The dead worker comes back: it is fenced out and writes nothing.
    let heartbeat = storage
        .heartbeat(&doomed.lease, &doomed.job.progress, now_millis(), 10_000)
        .await
        .unwrap();
    assert_eq!(heartbeat, Heartbeat::Lost);
    let refused = storage
        .complete_job(&doomed.lease, &late_output, now_millis(), &NothingFollows)
        .await
        .unwrap_err();
    assert!(
        matches!(refused, StorageError::LeaseLost { .. }),
        "{refused:?}"
    );
    pool.shutdown().await;

    let evaluations = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
        .await;
    let evaluations = evaluations.as_array().unwrap();
    assert_eq!(evaluations.len(), 1, "exactly one evaluation");
    assert_eq!(evaluations[0]["job_id"], job_id);
    assert_eq!(evaluations[0]["id"], finished["evaluation_id"]);
}

#[tokio::test]
async fn transient_failures_are_retried_then_fail_and_bad_input_fails_at_once() {
    let app = spawn_app().await;
    let (_, _, campaign) = app.seed_2004().await;

    // A protocol whose evaluation cannot work: no runs at all.
    let mut protocol: Value = serde_json::from_str(seed_data::CAMPAIGN_2004_JSON).unwrap();
    protocol["runs"] = json!([]);
    let response = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            protocol.to_string(),
        )
        .await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let job = app.evaluate_and_wait(&campaign).await;
    assert_eq!(job["state"], "failed");
    assert_eq!(job["attempts"], 1);
    assert_eq!(job["error"]["retryable"], false);
    assert!(
        job["error"]["message"]
            .as_str()
            .unwrap()
            .contains("no_runs_with_data"),
        "{job}"
    );

    // The protocol's bytes cannot be read (a directory stands where the blob was): an I/O
    // failure that may pass, retried with backoff until the attempts run out.
    let file: Value = response.json().await.unwrap();
    let blob = app
        .data_dir
        .path()
        .join("blobs/sha256")
        .join(&file["sha256"].as_str().unwrap()[..2])
        .join(file["sha256"].as_str().unwrap());
    std::fs::remove_file(&blob).unwrap();
    std::fs::create_dir(&blob).unwrap();
    let job = app.evaluate_and_wait(&campaign).await;
    assert_eq!(job["state"], "failed");
    assert_eq!(job["attempts"], 3);
    assert_eq!(job["error"]["retryable"], true);
    assert!(
        job["error"]["message"].as_str().unwrap().contains(" blob "),
        "{job}"
    );

    // The bytes are gone (from an object store too): no retry brings them back, so the
    // job fails at once.
    std::fs::remove_dir(&blob).unwrap();
    app.state
        .blobs
        .remove(file["sha256"].as_str().unwrap())
        .await
        .unwrap();
    let job = app.evaluate_and_wait(&campaign).await;
    assert_eq!(job["state"], "failed");
    assert_eq!(job["attempts"], 1, "{job}");
    assert_eq!(job["error"]["retryable"], false);
    assert!(
        job["error"]["message"].as_str().unwrap().contains(" blob "),
        "{job}"
    );
    assert!(
        app.get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
            .await
            .as_array()
            .unwrap()
            .is_empty()
    );
}

#[tokio::test]
async fn cancelling_queued_and_running_jobs() {
    let app = spawn_app_with(|config| config.workers.workers = 0).await;
    let (_, _, campaign) = app.seed_2004().await;
    let queued = app.evaluate(&campaign).await;
    let path = format!("/api/v1/jobs/{}/cancel", queued["id"].as_str().unwrap());
    let cancelled: Value = app
        .post(&path, &app.admin_token)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(cancelled["state"], "cancelled");
    let again = app.post(&path, &app.admin_token).send().await.unwrap();
    assert_problem(again, StatusCode::CONFLICT).await;

    let running = app.evaluate(&campaign).await;
    let storage = app.state.storage.clone();
    let claimed = storage
        .claim_job("w", &[JobKind::Evaluate], now_millis(), 60_000)
        .await
        .unwrap()
        .unwrap();
    assert_eq!(claimed.job.id.to_string(), running["id"].as_str().unwrap());
    let asked: Value = app
        .post(
            &format!("/api/v1/jobs/{}/cancel", claimed.job.id),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(asked["state"], "running");
    assert_eq!(asked["cancel_requested"], true);
    let beat = storage
        .heartbeat(&claimed.lease, &claimed.job.progress, now_millis(), 60_000)
        .await
        .unwrap();
    assert_eq!(beat, Heartbeat::CancelRequested);
    storage
        .finish_cancelled(&claimed.lease, now_millis())
        .await
        .unwrap();
    let job = app
        .get_json(&format!("/api/v1/jobs/{}", claimed.job.id))
        .await;
    assert_eq!(job["state"], "cancelled");
}

#[tokio::test]
async fn idempotency_keys_make_triggers_safe_to_repeat() {
    let app = spawn_app_with(|config| config.workers.workers = 0).await;
    let (_, _, campaign) = app.seed_2004().await;
    let trigger = |key: &str, body: Value| {
        app.post(
            &format!("/api/v1/campaigns/{campaign}/evaluations"),
            &app.admin_token,
        )
        .header("idempotency-key", key)
        .json(&body)
    };
    let first = trigger("k-1", json!({})).send().await.unwrap();
    assert_eq!(first.status(), StatusCode::ACCEPTED);
    let first: Value = first.json().await.unwrap();
    let repeated = trigger("k-1", json!({})).send().await.unwrap();
    assert_eq!(repeated.status(), StatusCode::OK);
    let repeated: Value = repeated.json().await.unwrap();
    assert_eq!(repeated["id"], first["id"]);

    let different = trigger(
        "k-1",
        json!({"parameters": {"max_travel_duration_s": 100.0}}),
    )
    .send()
    .await
    .unwrap();
    assert_problem(different, StatusCode::UNPROCESSABLE_ENTITY).await;
    let other_key = trigger("k-2", json!({})).send().await.unwrap();
    assert_eq!(other_key.status(), StatusCode::ACCEPTED);

    let bad_parameter = trigger("k-3", json!({"parameters": {"attitude_max_gap_s": -1.0}}))
        .send()
        .await
        .unwrap();
    let problem = assert_problem(bad_parameter, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(
        problem["errors"][0]["pointer"],
        "/parameters/attitude_max_gap_s"
    );

    let jobs = app
        .get_json(&format!("/api/v1/jobs?campaign_id={campaign}"))
        .await;
    assert_eq!(jobs.as_array().unwrap().len(), 2);
}

#[tokio::test]
async fn an_evaluation_needs_a_protocol() {
    let app = spawn_app().await;
    let net = app.create_lineage("l", &seed_data::april_2004_net()).await;
    let campaign = app
        .create_campaign("empty", json!({"lineage": net["lineage_id"]}))
        .await;
    let response = app
        .post(
            &format!(
                "/api/v1/campaigns/{}/evaluations",
                campaign["id"].as_str().unwrap()
            ),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap();
    let problem = assert_problem(response, StatusCode::CONFLICT).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("kind=protocol")
    );
}

/// A `worker` process that would not poll for a minute starts a job another process
/// enqueued at once: the database announces it (PostgreSQL's LISTEN/NOTIFY). SQLite has no
/// announcement between processes (their workers poll), so the test is PostgreSQL's.
#[tokio::test]
async fn a_worker_process_hears_at_once_of_a_job_another_process_enqueued() {
    use std::io::{BufRead, BufReader};
    use std::process::{Command, Stdio};

    let app = spawn_app_with(|config| config.workers.workers = 0).await;
    if !app.database_url.starts_with("postgres") {
        eprintln!("skipped on SQLite: it announces no job to another process");
        return;
    }
    let (_, _, campaign) = app.seed_2004().await;

    struct Killed(std::process::Child);
    impl Drop for Killed {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let mut worker = Killed(
        Command::new(crate::cli::BINARY)
            .args([
                "worker",
                "--name",
                "elsewhere",
                "--poll-secs",
                "60",
                "--data-dir",
            ])
            .arg(app.data_dir.path())
            .args(["--database-url", &app.database_url])
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap(),
    );
    // Enqueued once the worker listens (one enqueued before is the poll's to find).
    let stderr = worker.0.stderr.take().unwrap();
    let (listening, heard) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if line.contains("listening for new jobs") {
                let _ = listening.send(());
            }
        }
    });
    heard
        .recv_timeout(std::time::Duration::from_secs(30))
        .expect("the worker listens for new jobs");

    // The first job the worker may also find by the look it takes when it starts; once it
    // has run it, it waits for the next poll, a minute away, unless it is told. (The wait
    // for a job gives up after about 10 s.)
    for _ in 0..2 {
        let job = app.evaluate_and_wait(&campaign).await;
        assert_eq!(job["state"], "succeeded", "{job}");
        assert_eq!(job["attempts"], 1, "{job}");
    }
}
