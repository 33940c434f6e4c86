//! A campaign from the instrument's own files, with nothing written by hand: a set-up that
//! names the roles of the surveyor's point names, one GSI-16 file per station for the
//! whole session (with and without time words), the net as a `;`-separated CSV with
//! decimal commas, and the IMU recording. No protocol JSON: the service assembles the
//! protocol on the recording's stops, and t_u comes out within the navigation's accuracy.
//! Also every refusal of a field file: status, message with line and name, nothing stored.

use crate::chain::{t_u_errors, tolerance_mgon};
use crate::helpers::{TestApp, assert_problem, spawn_app_with};
use crate::simulated::{self, campaign_body};
use bearing_transfer::pipeline::simulated_campaign::{SimulatedCampaign, sedrun_like};
use bearing_transfer::survey::Net;
use bearing_transfer::survey::gsi::GsiClock;
use bearing_transfer::survey::gsi_session::read_session;
use bearing_transfer::survey::simulation::field_files::{FieldFiles, field_files};
use reqwest::StatusCode;
use serde_json::Value;

/// The instrument's clock: campaign time 345 600 s (the simulation's start, GPS seconds
/// of week) is midnight of 9 January.
const CLOCK: GsiClock = GsiClock {
    offset_s: 345_600.0,
    month: 1,
    day: 9,
};

/// Two runs with the seed's IMU at 100 Hz after a 5-minute alignment.
fn simulate() -> (SimulatedCampaign, Vec<u8>) {
    let (mut nav, mut survey) = sedrun_like(53, 2);
    nav.rate_hz = 100.0;
    nav.alignment_s = 300.0;
    survey.net_foot_rotation_mgon = 0.7;
    simulated::simulate(nav, &survey)
}

async fn app() -> TestApp {
    spawn_app_with(|config| {
        config.http.max_upload_bytes = 64 << 20;
        config.workers.lease_secs = 10.0;
        config.workers.heartbeat_secs = 0.5;
    })
    .await
}

/// The net as a Swiss office exports it: `;` between the columns, decimal commas, every
/// digit of the coordinates kept.
fn net_csv(net: &Net) -> String {
    let mut csv = String::from("Punkt;E;N;H\n");
    for p in &net.points {
        let number = |v: f64| format!("{v}").replace('.', ",");
        csv += &format!(
            "{};{};{};{}\n",
            p.id,
            number(p.e_m),
            number(p.n_m),
            p.h_m.map(number).unwrap_or_default()
        );
    }
    csv
}

/// The net published from its CSV as the lineage `lineage`, and a campaign following it.
async fn campaign_from_csv(app: &TestApp, simulated: &SimulatedCampaign, name: &str) -> String {
    let response = app
        .post(
            &format!("/api/v1/nets/csv?name={name}%20net&lineage={name}"),
            &app.admin_token,
        )
        .header("content-type", "text/csv")
        .body(net_csv(&simulated.survey.net))
        .send()
        .await
        .unwrap();
    let status = response.status();
    let version: Value = response.json().await.unwrap();
    assert_eq!(status, StatusCode::CREATED, "{version}");
    let campaign = app
        .admin()
        .post_created(
            "/api/v1/campaigns",
            &campaign_body(simulated, name, &version["lineage_id"]),
        )
        .await;
    campaign["id"].as_str().unwrap().to_owned()
}

async fn upload_setup(app: &TestApp, campaign: &str, files: &FieldFiles) -> reqwest::Response {
    app.upload(
        campaign,
        "protocol&filename=setup.json",
        "application/json",
        serde_json::to_vec(&files.setup).unwrap(),
    )
    .await
}

async fn upload_session(
    app: &TestApp,
    campaign: &str,
    station: &str,
    text: &str,
) -> reqwest::Response {
    app.upload(
        campaign,
        &format!("protocol&station={station}&filename={station}.gsi"),
        "text/plain",
        text.to_owned(),
    )
    .await
}

/// The set-up, both sessions and the recording of `files` uploaded to a new campaign; the
/// evaluation once the chain settles.
async fn evaluated_from_field_files(
    app: &TestApp,
    simulated: &SimulatedCampaign,
    imr: &[u8],
    files: &FieldFiles,
    name: &str,
) -> (String, Value) {
    let campaign = campaign_from_csv(app, simulated, name).await;
    let jobs = app
        .admin()
        .evaluate_field_files(&campaign, files, imr.to_vec())
        .await;
    for job in &jobs {
        assert_eq!(job["state"], "succeeded", "{job:#}");
    }
    let session_formats: Vec<Value> = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await
        .as_array()
        .unwrap()
        .iter()
        .filter(|f| f["analysis"]["shaft_station"].is_string())
        .map(|f| f["detected_format"].clone())
        .collect();
    assert_eq!(session_formats, ["gsi-16", "gsi-16"]);
    let evaluation_id =
        jobs.iter().rev().find(|j| j["kind"] == "evaluate").unwrap()["evaluation_id"]
            .as_str()
            .unwrap()
            .to_owned();
    (
        campaign,
        app.get_json(&format!("/api/v1/evaluations/{evaluation_id}"))
            .await,
    )
}

#[tokio::test]
async fn instrument_files_and_a_recording_give_t_u_within_the_navigation_accuracy() {
    let (simulated, imr) = tokio::task::spawn_blocking(simulate).await.unwrap();
    let app = app().await;
    let runs = simulated.survey.protocol.runs.len();
    let known = simulated.survey.truth.known_deviation_mgon;
    let tolerance = tolerance_mgon(runs);

    for (clock, name) in [(Some(&CLOCK), "timed"), (None, "untimed")] {
        let files = field_files(&simulated.survey.protocol, clock).unwrap();
        assert_eq!(files.head_session.contains("19....+"), clock.is_some());
        let (campaign, evaluation) =
            evaluated_from_field_files(&app, &simulated, &imr, &files, name).await;

        let provenance = &evaluation["provenance"];
        assert_eq!(provenance["heading"]["source"], "navigation");
        let sessions = provenance["set_measurement_files"].as_array().unwrap();
        assert_eq!(sessions.len(), 2, "{provenance:#}");
        let errors = t_u_errors(&evaluation, known);
        eprintln!("{name}: t_u errors {errors:.3?} mgon, tolerance {tolerance:.2} mgon");
        for error in errors {
            assert!(error.abs() < tolerance, "{name}: t_u error {error} mgon");
        }

        // The assembled protocol, with how every set was placed.
        let id = evaluation["id"].as_str().unwrap();
        let assembly = app
            .get_json(&format!("/api/v1/evaluations/{id}/assembly"))
            .await;
        let protocol = &assembly["protocol"];
        // The assembly names the files it came from by their hashes, as the provenance does.
        let hashes = |list: &Value| -> Vec<String> {
            list.as_array()
                .unwrap()
                .iter()
                .map(|f| f["sha256"].as_str().unwrap().to_owned())
                .collect()
        };
        assert_eq!(
            hashes(&assembly["sources"]),
            hashes(&provenance["set_measurement_files"])
        );
        assert_eq!(protocol["runs"].as_array().unwrap().len(), runs);
        let ids: Vec<&str> = protocol["set_measurements"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m["id"].as_str().unwrap())
            .collect();
        assert_eq!(ids, ["H1", "H2", "H3", "F1", "F2"]);
        let by = if clock.is_some() { "time" } else { "order" };
        let assignments = assembly["assignments"].as_array().unwrap();
        let sets: u32 = simulated
            .survey
            .protocol
            .set_measurements
            .iter()
            .map(|m| m.readings.iter().map(|r| r.set).max().unwrap())
            .sum();
        assert_eq!(assignments.len(), sets as usize, "{assembly:#}");
        assert!(
            assignments.iter().all(|a| a["assigned_by"] == by),
            "{assembly:#}"
        );
        // The runs' windows are the navigation's travels.
        for (run, truth) in protocol["runs"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&simulated.survey.protocol.runs)
        {
            let depart = run["descent"]["depart_s"].as_f64().unwrap();
            assert!(
                (depart - truth.descent.depart_s.unwrap()).abs() < 5.0,
                "{run}"
            );
        }
        assert_eq!(
            app.file_count(&campaign).await,
            4,
            "set-up, two sessions, recording"
        );

        assert_cli_gives_the_same_numbers(&app, &evaluation, &files).await;

        // With the navigation stored, a session whose sets do not fit the stops is
        // refused at the upload: the first set once more at the end.
        let head = &files.setup.head;
        let parsed = read_session(&files.head_session, head, &simulated.survey.net).unwrap();
        let first_set: Vec<&str> = files
            .head_session
            .lines()
            .take(parsed.sets[0].last_line)
            .collect();
        // Timed, the copy is read at 23:59, after the recording: in no stop.
        let retime = |line: &str| -> String {
            line.split(' ')
                .map(|w| match (clock, w.strip_prefix("19....+")) {
                    (Some(_), Some(data)) => {
                        format!("19....+{}01092359", &data[..data.len() - 8])
                    }
                    _ => w.to_owned(),
                })
                .collect::<Vec<_>>()
                .join(" ")
        };
        let copy: Vec<String> = first_set.iter().map(|l| retime(l)).collect();
        let copy = copy.join("\n");
        let longer = format!("{}{copy}\n", files.head_session);
        let problem = assert_problem(
            upload_session(&app, &campaign, &head.station, &longer).await,
            StatusCode::UNPROCESSABLE_ENTITY,
        )
        .await;
        let detail = problem["detail"].as_str().unwrap();
        let expected = if clock.is_some() {
            "falls in no stop"
        } else {
            "cannot be spread evenly"
        };
        assert!(detail.contains(expected), "{name}: {detail}");
        assert!(detail.contains("lines"), "{detail}");
        assert_eq!(app.file_count(&campaign).await, 4, "nothing stored");
    }
}

/// `bearing-transfer evaluate --setup … --session … --navigation …` on the same files (the
/// net version and the navigation as the service serves them) gives the same evaluation.
async fn assert_cli_gives_the_same_numbers(app: &TestApp, evaluation: &Value, files: &FieldFiles) {
    let provenance = &evaluation["provenance"];
    let dir = tempfile::tempdir().unwrap();
    let version = app
        .get_json(&format!(
            "/api/v1/nets/{}",
            provenance["net_version_id"].as_str().unwrap()
        ))
        .await;
    let net = serde_json::json!({"id": version["id"], "name": version["name"],
        "description": version["description"], "points": version["points"]});
    let navigation = app
        .get_json(&format!(
            "/api/v1/navigations/{}?series=true",
            provenance["navigation"]["navigation_id"].as_str().unwrap()
        ))
        .await;
    let write = |name: &str, bytes: Vec<u8>| {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    };
    let net_path = write("net.json", serde_json::to_vec(&net).unwrap());
    let navigation_path = write(
        "navigation.json",
        serde_json::to_vec(&navigation["solution"]).unwrap(),
    );
    let setup_path = write("setup.json", serde_json::to_vec(&files.setup).unwrap());
    let head_path = write("head.gsi", files.head_session.clone().into_bytes());
    let foot_path = write("foot.gsi", files.foot_session.clone().into_bytes());
    let output = std::process::Command::new(crate::cli::BINARY)
        .arg("evaluate")
        .arg("--net")
        .arg(&net_path)
        .arg("--setup")
        .arg(&setup_path)
        .arg("--session")
        .arg(format!(
            "{}={}",
            files.setup.head.station,
            head_path.display()
        ))
        .arg("--session")
        .arg(format!(
            "{}={}",
            files.setup.foot.station,
            foot_path.display()
        ))
        .arg("--navigation")
        .arg(&navigation_path)
        .output()
        .unwrap();
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let cli: Value = serde_json::from_slice(&output.stdout).unwrap();
    let bearings = |e: &Value| -> Vec<(String, f64)> {
        e["all_runs"]["foot_bearings"]
            .as_array()
            .unwrap()
            .iter()
            .map(|b| {
                (
                    format!(
                        "{} {} {}",
                        b["reflector"], b["head_far_target"], b["foot_far_target"]
                    ),
                    b["deviation_mgon"].as_f64().unwrap(),
                )
            })
            .collect()
    };
    let (service, offline) = (bearings(&evaluation["result"]), bearings(&cli));
    assert!(!service.is_empty());
    assert_eq!(service.len(), offline.len());
    for ((name, s), (other, c)) in service.iter().zip(&offline) {
        assert_eq!(name, other);
        // The same code on the same numbers, JSON in between.
        assert!(
            (s - c).abs() < 1e-9,
            "{name}: service {s} mgon, CLI {c} mgon"
        );
    }
}

#[tokio::test]
async fn field_files_that_cannot_be_read_without_guessing_are_refused_with_line_and_name() {
    let (simulated, _) = tokio::task::spawn_blocking(|| {
        let (nav, survey) = sedrun_like(7, 1);
        let campaign =
            bearing_transfer::pipeline::simulated_campaign::SimulatedCampaign::new(nav, &survey)
                .unwrap();
        (campaign, ())
    })
    .await
    .unwrap();
    let app = app().await;
    let campaign = campaign_from_csv(&app, &simulated, "refusals").await;
    let files = field_files(&simulated.survey.protocol, None).unwrap();
    let head = files.setup.head.station.clone();

    // A session before the set-up: nothing to read its names with.
    let problem = assert_problem(
        upload_session(&app, &campaign, &head, &files.head_session).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert!(
        problem["detail"].as_str().unwrap().contains("set-up"),
        "{problem}"
    );
    assert_eq!(app.file_count(&campaign).await, 0);

    // A set-up naming a far target the net does not have.
    let mut wrong = files.clone();
    wrong.setup.foot.far_targets[0].point = "NOT-IN-NET".into();
    let problem = assert_problem(
        upload_setup(&app, &campaign, &wrong).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(
        problem["errors"][0]["pointer"], "/foot/far_targets/0/point",
        "{problem}"
    );
    assert_eq!(app.file_count(&campaign).await, 0);

    assert_eq!(
        upload_setup(&app, &campaign, &files).await.status(),
        StatusCode::CREATED
    );

    // A point name that is neither a role nor a net point: the line and the name.
    let renamed = files.head_session.replacen("OAKS", "OAKX", 1);
    let line = renamed.lines().position(|l| l.contains("OAKX")).unwrap() + 1;
    let problem = assert_problem(
        upload_session(&app, &campaign, &head, &renamed).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(problem["errors"][0]["line"], line, "{problem}");
    assert!(
        problem["detail"].as_str().unwrap().contains("\"OAKX\""),
        "{problem}"
    );

    // A set cut short: the last set loses its last reading (every pointing of its last
    // target in face II).
    let mut lines: Vec<&str> = files.head_session.lines().collect();
    let point = |line: &str| line.split(' ').next().unwrap()[7..].to_owned();
    let last = point(lines.last().unwrap());
    while lines.last().is_some_and(|l| point(l) == last) {
        lines.pop();
    }
    let cut = lines.join("\n");
    let problem = assert_problem(
        upload_session(&app, &campaign, &head, &cut).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains("lacks") && detail.contains("GSI lines"),
        "{detail}"
    );

    // A target read in face I only throughout (its face-II lines dropped): a face missing
    // where two are required, named with its line.
    let anchor_face_two = |l: &&str| {
        let zenith = l.split(' ').find(|w| w.starts_with("22.")).unwrap();
        let gon_e5: u64 = zenith[zenith.len() - 8..].parse().unwrap();
        l.contains("OAKS") && gon_e5 > 20_000_000
    };
    let one_face: String = files
        .head_session
        .lines()
        .filter(|l| !anchor_face_two(l))
        .map(|l| format!("{l}\n"))
        .collect();
    assert!(
        one_face.len() < files.head_session.len(),
        "face-II lines of the anchor mirror"
    );
    let problem = assert_problem(
        upload_session(&app, &campaign, &head, &one_face).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains("anchor mirror is read in face I only"),
        "{detail}"
    );
    assert!(problem["errors"][0]["line"].is_number(), "{problem}");

    // A station that is not one of the set-up's.
    let problem = assert_problem(
        upload_session(&app, &campaign, "ELSEWHERE", &files.head_session).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    assert_eq!(problem["errors"][0]["pointer"], "station", "{problem}");
    assert_eq!(app.file_count(&campaign).await, 1, "only the set-up");

    // The session read; then a set-up that renames the anchor mirror cannot read it.
    assert_eq!(
        upload_session(&app, &campaign, &head, &files.head_session)
            .await
            .status(),
        StatusCode::CREATED
    );
    let mut renaming = files.clone();
    renaming.setup.head.anchor_mirror = vec!["AM".into()];
    let problem = assert_problem(
        upload_setup(&app, &campaign, &renaming).await,
        StatusCode::UNPROCESSABLE_ENTITY,
    )
    .await;
    let detail = problem["detail"].as_str().unwrap();
    assert!(
        detail.contains("\"OAKS\"") && detail.contains(&head),
        "{detail}"
    );
    assert_eq!(app.file_count(&campaign).await, 2);
}
