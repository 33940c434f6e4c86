//! The IMU chain over HTTP: a simulated campaign's IMR recording, protocol and net go in as
//! a user's files do; the workers decode, navigate (storing the solution under its cache
//! key) and evaluate; a net revision re-evaluates with the stored navigation. Also: the
//! protocol after the recording, failures naming their step (navigate, evaluate) with the
//! files intact, a running navigation cancelled, and the demo's simulated campaign.
//!
//! # Tolerance of t_u
//!
//! The navigation issue measured (tests/nav_accuracy.rs, the seed's IMU of Table 4.1, this
//! campaign shape: 10-minute alignment, 800-m shaft, 70-s travels) an RMS heading-change
//! error per travel of 0.286 mgon. Ψ of a run is half the difference of its descent and
//! ascent, so its IMU error has σ = 0.286/√2 mgon, and the mean over N runs σ/√N. The
//! theodolites add at most 0.1 mgon to σ(t_u) with the default noise (see
//! the survey simulator's tests in `pipeline::simulated_campaign`). The margin is 3σ of
//! the sum: 3·√(0.286²/(2N) + 0.1²) = 0.52 mgon for the two runs here. The failures it guards
//! against are far larger: a travel given to the wrong run or direction is off by ~100
//! mgon, a wrong sign of the re-seat correction by ~2 mgon.

use crate::helpers::{TestApp, assert_problem, spawn_app_with};
use crate::simulated;
use bearing_transfer::pipeline::simulated_campaign::{SimulatedCampaign, sedrun_like};
use bearing_transfer::survey::Protocol;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// RMS heading-change error per travel of the seed's IMU, mgon (tests/nav_accuracy.rs).
const NAV_TRAVEL_RMS_MGON: f64 = 0.286;
/// Bound of the theodolites' share of σ(t_u) with the default noise, mgon.
const THEODOLITE_SD_MGON: f64 = 0.1;

pub(crate) fn tolerance_mgon(runs: usize) -> f64 {
    let psi_sd = NAV_TRAVEL_RMS_MGON / 2f64.sqrt();
    3.0 * (psi_sd * psi_sd / runs as f64 + THEODOLITE_SD_MGON * THEODOLITE_SD_MGON).sqrt()
}

/// A campaign of `runs` runs with the seed's IMU and a 10-minute (or shorter) alignment.
fn simulate(seed: u64, runs: usize, alignment_s: f64) -> (SimulatedCampaign, Vec<u8>) {
    let (mut nav, mut survey) = sedrun_like(seed, runs);
    nav.alignment_s = alignment_s;
    survey.net_foot_rotation_mgon = 0.7;
    simulated::simulate(nav, &survey)
}

async fn app() -> TestApp {
    spawn_app_with(|config| {
        config.http.max_upload_bytes = 64 << 20;
        // Navigations take seconds in the dev profile; the lease must outlive heartbeats.
        config.workers.lease_secs = 10.0;
        config.workers.heartbeat_secs = 0.5;
    })
    .await
}

fn of_kind<'a>(jobs: &'a [Value], kind: &str) -> Vec<&'a Value> {
    jobs.iter().filter(|j| j["kind"] == kind).collect()
}

/// The kinds of `jobs`, in their order.
fn kinds_of(jobs: &[Value]) -> Vec<&str> {
    jobs.iter().map(|j| j["kind"].as_str().unwrap()).collect()
}

/// Every t_u deviation of the combined reflectors minus the known deviation, mgon.
pub(crate) fn t_u_errors(evaluation: &Value, known_mgon: f64) -> Vec<f64> {
    let errors: Vec<f64> = evaluation["result"]["all_runs"]["foot_bearings"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|b| b["reflector"] == "combined")
        .map(|b| b["deviation_mgon"].as_f64().unwrap() - known_mgon)
        .collect();
    assert!(!errors.is_empty(), "{evaluation}");
    errors
}

#[tokio::test]
async fn an_imu_upload_is_navigated_evaluated_and_reevaluated_from_the_cache() {
    let runs = 2;
    let (simulated, imr) = tokio::task::spawn_blocking(move || simulate(41, runs, 600.0))
        .await
        .unwrap();
    let app = app().await;
    let admin = app.admin();
    let (version, campaign) = admin
        .simulated_campaign(&simulated, "Simulated chain")
        .await;
    let (protocol, imu) = admin
        .upload_protocol_and_recording(&campaign, &simulated.survey.protocol, imr.clone())
        .await;

    let mut messages = Vec::new();
    let jobs = admin
        .settle_watching(
            &campaign,
            |jobs| !of_kind(jobs, "evaluate").is_empty(),
            &mut messages,
        )
        .await;
    let kinds = kinds_of(&jobs);
    assert_eq!(kinds, ["decode", "navigate", "evaluate"], "{jobs:#?}");
    for job in &jobs {
        assert_eq!(job["state"], "succeeded", "{job}");
    }
    let navigate = of_kind(&jobs, "navigate")[0];
    assert_eq!(navigate["file_id"], imu["id"]);
    assert_eq!(navigate["payload"]["protocol_file_id"], protocol["id"]);
    // What the heartbeats carried (a navigation this short may finish between two).
    eprintln!("progress seen: {messages:#?}");

    let evaluation_id = of_kind(&jobs, "evaluate")[0]["evaluation_id"]
        .as_str()
        .unwrap()
        .to_owned();
    let evaluation = app
        .get_json(&format!("/api/v1/evaluations/{evaluation_id}"))
        .await;
    let provenance = &evaluation["provenance"];
    assert_eq!(provenance["heading"]["source"], "navigation");
    assert_eq!(provenance["heading"]["file_id"], imu["id"]);
    assert_eq!(provenance["heading"]["sha256"], imu["sha256"]);
    assert_eq!(provenance["navigation"]["imu_sha256"], imu["sha256"]);
    let navigation_id = provenance["navigation"]["navigation_id"].clone();
    let cache_key = provenance["navigation"]["cache_key"].as_str().unwrap();
    assert_eq!(cache_key.len(), 64);
    assert_eq!(provenance["protocol_file_id"], protocol["id"]);

    // The stored navigation is the one the evaluation used, with the protocol's stops.
    let stored = app
        .state
        .storage
        .navigation_of_evaluation(evaluation_id.parse().unwrap())
        .await
        .unwrap()
        .expect("the evaluation has a navigation");
    assert_eq!(json!(stored.id), navigation_id);
    assert_eq!(stored.cache_key, cache_key);
    assert_eq!(stored.solution.travels.len(), 2 * runs);
    assert!(
        !stored.solution.series.is_empty(),
        "the figures need the series"
    );
    assert!(matches!(
        stored.parameters.stops,
        bearing_transfer::pipeline::navigation::StopSource::Given { .. }
    ));

    crate::plots::assert_navigation_figures(&app, &evaluation_id, runs).await;
    crate::navigations::assert_navigation_report(&app, navigation_id.as_str().unwrap(), &imu, runs)
        .await;

    let tolerance = tolerance_mgon(runs);
    let known = simulated.survey.truth.known_deviation_mgon;
    let errors = t_u_errors(&evaluation, known);
    eprintln!("t_u errors {errors:.3?} mgon, tolerance {tolerance:.2} mgon");
    for error in errors {
        assert!(
            error.abs() < tolerance,
            "t_u error {error} mgon > {tolerance}"
        );
    }

    // A net revision re-evaluates with the stored navigation: no second navigate job.
    let net = &simulated.survey.net;
    let response = app
        .post_json(
            "/api/v1/nets",
            &json!({"name": format!("{} (revised)", net.name), "supersedes": version["id"],
            "description": "the same points, republished", "points": net.points}),
        )
        .await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let jobs = admin
        .settle_watching(
            &campaign,
            |jobs| of_kind(jobs, "evaluate").len() == 2,
            &mut messages,
        )
        .await;
    let kinds = kinds_of(&jobs);
    assert_eq!(
        kinds,
        ["decode", "navigate", "evaluate", "evaluate"],
        "{jobs:#?}"
    );
    let reevaluation = of_kind(&jobs, "evaluate")[1];
    assert_eq!(reevaluation["state"], "succeeded", "{reevaluation}");
    assert_eq!(reevaluation["payload"]["navigation_id"], navigation_id);
    let second = app
        .get_json(&format!(
            "/api/v1/evaluations/{}",
            reevaluation["evaluation_id"].as_str().unwrap()
        ))
        .await;
    assert_eq!(second["provenance"]["navigation"], provenance["navigation"]);
    assert_eq!(second["provenance"]["trigger"]["kind"], "net_revision");
    assert_eq!(
        second["provenance"]["supersedes_evaluation_id"],
        evaluation_id
    );
    assert_eq!(
        second["result"]["all_runs"], evaluation["result"]["all_runs"],
        "the same points and the same navigation give the same result"
    );

    // So does an evaluation the user asks for, by default or by naming the navigation.
    let job = app.evaluate(&campaign).await;
    assert_eq!(job["payload"]["navigation_id"], navigation_id);
    let trigger = |body: Value| {
        app.post(
            &format!("/api/v1/campaigns/{campaign}/evaluations"),
            &app.admin_token,
        )
        .json(&body)
        .send()
    };
    let response = trigger(json!({"navigation_id": navigation_id}))
        .await
        .unwrap();
    assert_eq!(response.status(), StatusCode::ACCEPTED);
    let job: Value = response.json().await.unwrap();
    assert_eq!(job["payload"]["navigation_id"], navigation_id);
    for body in [
        json!({"navigation_id": uuid::Uuid::now_v7()}),
        json!({"navigation_id": navigation_id, "attitude_file_id": imu["id"]}),
    ] {
        let problem = assert_problem(
            trigger(body).await.unwrap(),
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        assert_eq!(
            problem["errors"][0]["pointer"], "/navigation_id",
            "{problem}"
        );
    }
}

#[tokio::test]
async fn a_protocol_after_the_recording_starts_the_evaluation_and_a_misfit_names_the_step() {
    let (simulated, imr) = tokio::task::spawn_blocking(|| simulate(5, 1, 200.0))
        .await
        .unwrap();
    let app = app().await;
    let admin = app.admin();
    let (_, campaign) = admin.simulated_campaign(&simulated, "Late protocol").await;

    // The recording first: decoded and navigated with detected stops, nothing to evaluate.
    let imu = admin.upload_recording(&campaign, imr.clone()).await;
    let jobs = admin
        .settle(&campaign, |jobs| !of_kind(jobs, "navigate").is_empty())
        .await;
    let kinds = kinds_of(&jobs);
    assert_eq!(kinds, ["decode", "navigate"], "{jobs:#?}");
    assert_eq!(jobs[1]["state"], "succeeded", "{:#?}", jobs[1]);

    // Then a protocol whose times are on another time base (a day later): no stops from
    // it, so the stored navigation is reused, and no travel fits its windows.
    let mut protocol: Protocol = simulated.survey.protocol.clone();
    for run in &mut protocol.runs {
        for travel in [&mut run.descent, &mut run.ascent] {
            travel.depart_s = travel.depart_s.map(|t| t + 86_400.0);
            travel.arrive_s = travel.arrive_s.map(|t| t + 86_400.0);
        }
    }
    let protocol_bytes = serde_json::to_vec(&protocol).unwrap();
    let protocol_file = admin
        .upload_created(
            &campaign,
            "protocol",
            "application/json",
            protocol_bytes.clone(),
        )
        .await;
    let jobs = admin.settle_evaluated(&campaign).await;
    let kinds = kinds_of(&jobs);
    assert_eq!(
        kinds,
        ["decode", "navigate", "navigate", "evaluate"],
        "{jobs:#?}"
    );
    assert_eq!(jobs[2]["state"], "succeeded", "{:#?}", jobs[2]);
    // The second navigate job found the first one's navigation in the cache.
    let navigation_id = jobs[3]["payload"]["navigation_id"].as_str().unwrap();
    let stored = app
        .state
        .storage
        .navigation(navigation_id.parse().unwrap())
        .await
        .unwrap();
    assert_eq!(json!(stored.job_id), jobs[1]["id"]);
    let failed = &jobs[3];
    assert_eq!(failed["state"], "failed", "{failed}");
    assert_eq!(failed["error"]["retryable"], false);
    let message = failed["error"]["message"].as_str().unwrap();
    assert!(
        message.starts_with(
            "evaluate: matching the navigation's travels to the protocol's runs: run 1, descent"
        ),
        "{message}"
    );
    assert!(message.contains("time base"), "{message}");
    let evaluations = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
        .await;
    assert_eq!(evaluations, json!([]));

    // The files stay as they were uploaded.
    for (file, bytes) in [(&imu, &imr), (&protocol_file, &protocol_bytes)] {
        let record = app
            .get_json(&format!("/api/v1/files/{}", file["id"].as_str().unwrap()))
            .await;
        assert_eq!(record["sha256"], file["sha256"]);
        let content = app
            .get_bytes(
                &format!("/api/v1/files/{}/content", file["id"].as_str().unwrap()),
                &app.admin_token,
            )
            .await;
        assert_eq!(content.as_ref(), bytes.as_slice());
    }
    assert_eq!(
        app.get_json(&format!("/api/v1/files/{}", imu["id"].as_str().unwrap()))
            .await["analysis_state"],
        "valid"
    );
}

#[tokio::test]
async fn the_demo_uploads_a_simulated_campaign_that_the_workers_evaluate_end_to_end() {
    use bearing_transfer::service::demo;
    let app = app().await;
    let report = demo::seed(&app.state).await.unwrap();
    let (campaign, created) = report.simulated.expect("the simulated campaign");
    assert!(created);
    let campaign = campaign.to_string();
    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    let kinds: Vec<&str> = files
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["kind"].as_str().unwrap())
        .collect();
    assert_eq!(kinds, ["protocol", "imu"]);
    let jobs = app.admin().settle_evaluated(&campaign).await;
    let kinds = kinds_of(&jobs);
    assert_eq!(kinds, ["decode", "navigate", "evaluate"], "{jobs:#?}");
    assert!(jobs.iter().all(|j| j["state"] == "succeeded"), "{jobs:#?}");
    let evaluations = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
        .await;
    let evaluation = &evaluations[0];
    assert_eq!(evaluation["provenance"]["heading"]["source"], "navigation");
    // The simulation's truth is −0.7 mgon (see the campaign's description).
    let tolerance = tolerance_mgon(demo::SIMULATED_RUNS);
    let mean = evaluation["screened_mean_deviation_mgon"].as_f64().unwrap();
    assert!((mean + 0.7).abs() < tolerance, "mean deviation {mean} mgon");

    // A second start finds it and seeds nothing, not even a token.
    let tokens = app.state.storage.count_tokens().await.unwrap();
    let again = demo::seed(&app.state).await.unwrap();
    assert!(again.already_present);
    assert_eq!(again.simulated, Some((campaign.parse().unwrap(), false)));
    assert_eq!(app.state.storage.count_tokens().await.unwrap(), tokens);
}

#[tokio::test]
async fn a_recording_too_short_to_navigate_fails_naming_the_step_and_nothing_is_evaluated() {
    let (simulated, imr) = tokio::task::spawn_blocking(|| simulate(6, 1, 200.0))
        .await
        .unwrap();
    // The first 10 s only, cut at a record boundary (512-byte header, 32-byte records):
    // a valid recording, too short to align.
    let short = imr[..512 + 32 * 2000].to_vec();
    let app = app().await;
    let admin = app.admin();
    let (_, campaign) = admin
        .simulated_campaign(&simulated, "Short recording")
        .await;
    let (_, imu) = admin
        .upload_protocol_and_recording(&campaign, &simulated.survey.protocol, short.clone())
        .await;
    let jobs = admin
        .settle(&campaign, |jobs| !of_kind(jobs, "navigate").is_empty())
        .await;
    let kinds = kinds_of(&jobs);
    assert_eq!(
        kinds,
        ["decode", "navigate"],
        "no evaluation follows: {jobs:#?}"
    );
    assert_eq!(jobs[0]["state"], "succeeded");
    let failed = &jobs[1];
    assert_eq!(failed["state"], "failed", "{failed}");
    assert_eq!(failed["error"]["retryable"], false);
    let message = failed["error"]["message"].as_str().unwrap();
    eprintln!("{message}");
    assert!(
        message.starts_with("navigate: segmentation: ")
            || message.starts_with("navigate: navigation: "),
        "{message}"
    );
    let record = app
        .get_json(&format!("/api/v1/files/{}", imu["id"].as_str().unwrap()))
        .await;
    assert_eq!(record["analysis_state"], "valid");
    assert_eq!(record["analysis"]["sample_count"], 2000);
    let content = app
        .get_bytes(
            &format!("/api/v1/files/{}/content", imu["id"].as_str().unwrap()),
            &app.admin_token,
        )
        .await;
    assert_eq!(content.as_ref(), short.as_slice());
}

#[tokio::test]
async fn a_running_navigation_is_cancelled_and_nothing_follows() {
    // Six runs: a navigation of ~1–2 s on this machine, long against the heartbeats.
    let (simulated, imr) = tokio::task::spawn_blocking(|| simulate(8, 6, 600.0))
        .await
        .unwrap();
    let app = spawn_app_with(|config| {
        config.http.max_upload_bytes = 64 << 20;
        config.workers.lease_secs = 10.0;
        config.workers.heartbeat_secs = 0.02;
    })
    .await;
    let admin = app.admin();
    let (_, campaign) = admin.simulated_campaign(&simulated, "Cancelled").await;
    admin
        .upload_protocol_and_recording(&campaign, &simulated.survey.protocol, imr)
        .await;

    let deadline = Instant::now() + Duration::from_secs(60);
    let navigate = loop {
        let jobs = admin.campaign_jobs(&campaign).await;
        // Running, and its heartbeats carry the navigation's progress.
        if let Some(j) = jobs.iter().find(|j| {
            j["kind"] == "navigate"
                && j["state"] == "running"
                && j["progress"]["message"]
                    .as_str()
                    .is_some_and(|m| m.starts_with("navigation: aligning, filtering and smoothing"))
        }) {
            break j.clone();
        }
        assert!(
            jobs.iter()
                .all(|j| j["state"] != "succeeded" || j["kind"] == "decode"),
            "the navigation finished before it could be cancelled: {jobs:#?}"
        );
        assert!(Instant::now() < deadline, "{jobs:#?}");
        tokio::time::sleep(Duration::from_millis(5)).await;
    };
    let fraction = navigate["progress"]["fraction"].as_f64().unwrap();
    assert!(fraction > 0.0 && fraction < 1.0, "{navigate}");
    let id = navigate["id"].as_str().unwrap();
    let asked = app
        .post(&format!("/api/v1/jobs/{id}/cancel"), &app.admin_token)
        .send()
        .await
        .unwrap();
    assert_eq!(asked.status(), StatusCode::OK);
    let jobs = admin.settle(&campaign, |_| true).await;
    let kinds = kinds_of(&jobs);
    assert_eq!(kinds, ["decode", "navigate"], "{jobs:#?}");
    assert_eq!(jobs[1]["state"], "cancelled", "{:#?}", jobs[1]);
    eprintln!("progress when cancelled: {}", navigate["progress"]);
}

#[tokio::test]
async fn an_unreadable_stored_navigation_fails_its_evaluation_once_and_is_never_reused() {
    let (simulated, imr) = tokio::task::spawn_blocking(|| simulate(8, 1, 200.0))
        .await
        .unwrap();
    let app = app().await;
    let admin = app.admin();
    let simulated::Evaluated { campaign, jobs } = admin
        .evaluate_simulated(&simulated, imr, "Unreadable navigation")
        .await;
    assert!(jobs.iter().all(|j| j["state"] == "succeeded"), "{jobs:#?}");
    let evaluations = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
        .await;
    let navigation_id = evaluations[0]["provenance"]["navigation"]["navigation_id"]
        .as_str()
        .unwrap()
        .to_owned();

    // The stored solution stops reading back, as one with NaN stored by an older version
    // (serde wrote `null`) does.
    app.execute_below_api(
        "UPDATE navigations SET solution = '{\"travels\": null}' WHERE id = $1",
        &navigation_id,
    )
    .await;

    // Its evaluation fails at once, for good, naming it.
    let job = app.evaluate(&campaign).await;
    assert_eq!(job["payload"]["navigation_id"], navigation_id.as_str());
    let job = app.wait_for_job(job["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "failed", "{job}");
    assert_eq!(job["attempts"], 1, "{job}");
    assert_eq!(job["error"]["retryable"], false);
    let message = job["error"]["message"].as_str().unwrap();
    assert!(
        message.contains(&navigation_id) && message.contains("unreadable"),
        "{message}"
    );

    // It is out of the cache: the next evaluation does not default to it.
    let job = app.evaluate(&campaign).await;
    assert!(job["payload"]["navigation_id"].is_null(), "{job}");
    app.wait_for_job(job["id"].as_str().unwrap()).await;

    // A new protocol navigates the recording again under the same cache key.
    let mut protocol = simulated.survey.protocol.clone();
    protocol.notes = Some("re-uploaded after the navigation became unreadable".to_owned());
    admin.upload_protocol(&campaign, &protocol).await;
    let jobs = admin
        .settle(&campaign, |jobs| of_kind(jobs, "evaluate").len() == 4)
        .await;
    let last = of_kind(&jobs, "evaluate").last().copied().unwrap().clone();
    assert_eq!(last["state"], "succeeded", "{jobs:#?}");
    let evaluation = app
        .get_json(&format!(
            "/api/v1/evaluations/{}",
            last["evaluation_id"].as_str().unwrap()
        ))
        .await;
    let renavigated = evaluation["provenance"]["navigation"].clone();
    assert_ne!(renavigated["navigation_id"], navigation_id.as_str());
    assert_eq!(
        renavigated["cache_key"],
        evaluations[0]["provenance"]["navigation"]["cache_key"]
    );
}
