//! A campaign uploaded the way a field team has it: a JSON protocol skeleton, one Leica GSI
//! file per set measurement, and an attitude table; evaluated over HTTP to the known t_u of
//! the survey library's synthetic example.

use crate::example::{ExampleCampaign, ExampleGeometry, attitude_rows, generate};
use crate::helpers::{TestApp, assert_problem, spawn_app};
use bearing_transfer::survey::HeadingInput;
use bearing_transfer::survey::gsi::{GsiWriteOptions, write_set_measurement};
use bearing_transfer::survey::headings::ATTITUDE_COLUMNS;
use bearing_transfer::survey::protocol::Target;
use reqwest::StatusCode;
use serde_json::{Value, json};

/// The example's net as a lineage, and a campaign following it: the net's version and the
/// campaign's id.
async fn example_campaign(app: &TestApp, example: &ExampleCampaign) -> (Value, String) {
    let net = app.create_lineage("example net", &example.net).await;
    let campaign = app
        .create_campaign("example", json!({"lineage": net["lineage_id"]}))
        .await;
    (net, campaign["id"].as_str().unwrap().to_owned())
}

#[tokio::test]
async fn gsi_set_measurements_and_an_attitude_table_evaluate_to_the_known_transfer() {
    let app = spawn_app().await;
    let example = generate(&ExampleGeometry::default());
    let (_, campaign) = example_campaign(&app, &example).await;

    // The JSON protocol without its readings.
    let mut skeleton = example.protocol.clone();
    let measurements = std::mem::take(&mut skeleton.set_measurements);
    let response = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            serde_json::to_string(&skeleton).unwrap(),
        )
        .await;
    assert_eq!(response.status(), StatusCode::CREATED);

    // One GSI-16 file per set measurement, as `curl --data-binary` sends it.
    for m in &measurements {
        let gsi = write_set_measurement(m, &GsiWriteOptions::default()).unwrap();
        let single_face: Vec<&str> = m
            .single_face_targets
            .iter()
            .map(|t| match t {
                Target::Gap1Unlevelled => "GAP1U",
                other => panic!("unexpected single-face target {other}"),
            })
            .collect();
        let mut path = format!(
            "/api/v1/campaigns/{campaign}/files?kind=protocol&set_id={}&station={}&filename={}.gsi",
            m.id, m.station, m.id
        );
        if let Some(t) = m.time_s {
            path += &format!("&time_s={t}");
        }
        if !single_face.is_empty() {
            path += &format!("&single_face_targets={}", single_face.join(","));
        }
        let response = app
            .post(&path, &app.admin_token)
            .header("content-type", "application/x-www-form-urlencoded")
            .body(gsi)
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::CREATED, "{}", m.id);
        let file: Value = response.json().await.unwrap();
        assert_eq!(file["detected_format"], "gsi-16");
        assert_eq!(file["analysis"]["set_measurement_id"], m.id);
        assert_eq!(file["analysis"]["unknown_words"], json!([]));
    }

    // The heading input as an attitude table.
    let HeadingInput::Attitude { records, .. } = &example.attitude else {
        panic!("the example's attitude input")
    };
    let table = ATTITUDE_COLUMNS.join(",") + "\n" + &attitude_rows(records, ",");
    let response = app.upload(&campaign, "attitude", "text/csv", table).await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let attitude: Value = response.json().await.unwrap();

    let job = app.evaluate_and_wait(&campaign).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let evaluation = app
        .get_json(&format!(
            "/api/v1/evaluations/{}",
            job["evaluation_id"].as_str().unwrap()
        ))
        .await;
    let provenance = &evaluation["provenance"];
    assert_eq!(
        provenance["set_measurement_files"]
            .as_array()
            .unwrap()
            .len(),
        measurements.len()
    );
    assert_eq!(provenance["heading"]["source"], "attitude_file");
    assert_eq!(provenance["heading"]["file_id"], attitude["id"]);
    assert_eq!(provenance["heading"]["sha256"], attitude["sha256"]);
    let bearings = evaluation["result"]["screened"]["foot_bearings"]
        .as_array()
        .unwrap();
    assert_eq!(bearings.len(), 12);
    for b in bearings {
        let deviation = b["deviation_mgon"].as_f64().unwrap();
        assert!(
            (deviation - example.known_deviation_mgon).abs() < 0.01,
            "{b}"
        );
    }

    // A malformed GSI word is refused with its line and column; a GSI file needs its names.
    let bad = app
        .post(
            &format!(
                "/api/v1/campaigns/{campaign}/files?kind=protocol&set_id=X&station={}",
                measurements[0].station
            ),
            &app.admin_token,
        )
        .body("*110001+000000000000AM01 21.022+0000000012345x78\n")
        .send()
        .await
        .unwrap();
    let problem = assert_problem(bad, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["line"], 1);
    assert!(problem["errors"][0]["column"].is_number());
    let unnamed = app
        .post(
            &format!("/api/v1/campaigns/{campaign}/files?kind=protocol"),
            &app.admin_token,
        )
        .body(write_set_measurement(&measurements[0], &GsiWriteOptions::default()).unwrap())
        .send()
        .await
        .unwrap();
    let problem = assert_problem(unnamed, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert!(problem["detail"].as_str().unwrap().contains("set_id"));
}

/// A GSI file for a set measurement the campaign's JSON protocol already carries with its
/// readings is refused at upload (the one rule of `survey::set_parts`), naming the set, and
/// nothing is stored: the campaign's default evaluation is not broken by it later.
#[tokio::test]
async fn a_gsi_file_duplicating_a_set_measurement_of_the_protocol_is_refused_at_upload() {
    let app = spawn_app().await;
    let example = generate(&ExampleGeometry::default());
    let (net, campaign) = example_campaign(&app, &example).await;
    let response = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            serde_json::to_string(&example.protocol).unwrap(),
        )
        .await;
    assert_eq!(response.status(), StatusCode::CREATED);
    let files_before = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;

    let m = &example.protocol.set_measurements[0];
    let mut path = format!(
        "/api/v1/campaigns/{campaign}/files?kind=protocol&set_id={}&station={}",
        m.id, m.station
    );
    if let Some(t) = m.time_s {
        path += &format!("&time_s={t}");
    }
    let duplicate = app
        .post(&path, &app.admin_token)
        .body(write_set_measurement(m, &GsiWriteOptions::default()).unwrap())
        .send()
        .await
        .unwrap();
    let problem = assert_problem(duplicate, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains(&format!("{:?}", m.id)),
        "{problem}"
    );
    assert_eq!(problem["errors"][0]["pointer"], "set_id");
    let files_after = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    assert_eq!(files_after, files_before, "nothing stored");

    // The other way round: a campaign with a GSI part for the set, then a JSON protocol
    // carrying its readings.
    let other = app
        .create_campaign("example 2", json!({"lineage": net["lineage_id"]}))
        .await;
    let other = other["id"].as_str().unwrap().to_owned();
    let part = app
        .post(&path.replace(&campaign, &other), &app.admin_token)
        .body(write_set_measurement(m, &GsiWriteOptions::default()).unwrap())
        .send()
        .await
        .unwrap();
    assert_eq!(part.status(), StatusCode::CREATED);
    let protocol = app
        .upload(
            &other,
            "protocol",
            "application/json",
            serde_json::to_string(&example.protocol).unwrap(),
        )
        .await;
    let problem = assert_problem(protocol, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"].as_array().unwrap().len(), 1, "{problem}");
    assert_eq!(problem["errors"][0]["pointer"], "/set_measurements/0/id");
}

/// The same GSI bytes uploaded again with other labels relabel the file: never the old
/// labels kept silently, never a second record.
#[tokio::test]
async fn the_same_gsi_bytes_with_another_set_id_relabel_the_file() {
    let app = spawn_app().await;
    let example = generate(&ExampleGeometry::default());
    let (_, campaign) = example_campaign(&app, &example).await;
    let m = &example.protocol.set_measurements[0];
    let gsi = write_set_measurement(m, &GsiWriteOptions::default()).unwrap();
    let upload = |set_id: &str| {
        app.post(
            &format!(
                "/api/v1/campaigns/{campaign}/files?kind=protocol&set_id={set_id}&station={}",
                m.station
            ),
            &app.admin_token,
        )
        .body(gsi.clone())
        .send()
    };
    let first = upload(&m.id).await.unwrap();
    assert_eq!(first.status(), StatusCode::CREATED);
    let first: Value = first.json().await.unwrap();
    let again = upload(&m.id).await.unwrap();
    assert_eq!(
        again.status(),
        StatusCode::OK,
        "the same labels: the same record"
    );
    let relabelled = upload("RELABELLED").await.unwrap();
    assert_eq!(relabelled.status(), StatusCode::OK);
    let relabelled: Value = relabelled.json().await.unwrap();
    assert_eq!(relabelled["id"], first["id"]);
    assert_eq!(relabelled["analysis"]["set_measurement_id"], "RELABELLED");
    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    assert_eq!(files.as_array().unwrap().len(), 1);
    assert_eq!(files[0]["analysis"]["set_measurement_id"], "RELABELLED");
}
