//! Bad input gets the right 4xx, says what and where, and stores nothing.

use crate::helpers::{TestApp, assert_problem, spawn_app};
use bearing_transfer::survey::seed_data;
use reqwest::StatusCode;
use serde_json::{Value, json};

async fn campaign_count(app: &TestApp) -> usize {
    app.get_json("/api/v1/campaigns")
        .await
        .as_array()
        .unwrap()
        .len()
}

/// A campaign's body with its head at `latitude_deg`, following a lineage that does not
/// exist.
fn campaign_at(latitude_deg: Value) -> Value {
    json!({"name": "c", "site": "s", "net": {"lineage": "00000000-0000-0000-0000-000000000000"},
        "head_position": {"latitude_deg": latitude_deg, "longitude_deg": 8.0, "height_m": 1.0}})
}

#[tokio::test]
async fn malformed_and_mistyped_json_bodies() {
    let app = spawn_app().await;
    let malformed = app
        .post("/api/v1/campaigns", &app.admin_token)
        .header("content-type", "application/json")
        .body("{\"name\": \"c\",\n \"site\": }")
        .send()
        .await
        .unwrap();
    let problem = assert_problem(malformed, StatusCode::BAD_REQUEST).await;
    assert_eq!(problem["errors"][0]["line"], 2);
    assert_eq!(problem["errors"][0]["column"], 10);

    let mistyped = app
        .post_json("/api/v1/campaigns", &campaign_at(json!("north")))
        .await;
    let problem = assert_problem(mistyped, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(
        problem["errors"][0]["pointer"],
        "/head_position/latitude_deg"
    );

    let out_of_range = app
        .post_json("/api/v1/campaigns", &campaign_at(json!(96.0)))
        .await;
    let problem = assert_problem(out_of_range, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(
        problem["errors"][0]["pointer"],
        "/head_position/latitude_deg"
    );

    // A latitude on the globe but too near the pole for the navigation to align at is
    // refused here, not by the campaign's navigation later.
    let near_the_pole = app
        .post_json("/api/v1/campaigns", &campaign_at(json!(89.5)))
        .await;
    let problem = assert_problem(near_the_pole, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"].as_array().unwrap().len(), 1, "{problem}");
    assert_eq!(
        problem["errors"][0]["pointer"],
        "/head_position/latitude_deg"
    );
    assert!(
        problem["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("89")
    );

    let unknown_lineage = app
        .post_json("/api/v1/campaigns", &campaign_at(json!(46.0)))
        .await;
    let problem = assert_problem(unknown_lineage, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert!(problem["detail"].as_str().unwrap().contains("net lineage"));
    assert_eq!(problem["errors"][0]["pointer"], "/net/lineage");

    // Both keys: named, not "not valid JSON".
    let both = app
        .post_json(
            "/api/v1/campaigns",
            &json!({"name": "c", "site": "s",
                "net": {"lineage": "00000000-0000-0000-0000-000000000000",
                        "version": "00000000-0000-0000-0000-000000000000"},
                "head_position": {"latitude_deg": 46.0, "longitude_deg": 8.0, "height_m": 1.0}}),
        )
        .await;
    let problem = assert_problem(both, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["pointer"], "/net");
    assert!(
        problem["errors"][0]["message"]
            .as_str()
            .unwrap()
            .contains("not both"),
        "{problem}"
    );

    // A bad query or path parameter names it in errors[].
    let bad_limit = app
        .get_response("/api/v1/jobs?limit=many", &app.admin_token)
        .await;
    let problem = assert_problem(bad_limit, StatusCode::BAD_REQUEST).await;
    assert_eq!(problem["errors"][0]["pointer"], "limit", "{problem}");
    let bad_id = app
        .get_response("/api/v1/campaigns/not-a-uuid", &app.admin_token)
        .await;
    let problem = assert_problem(bad_id, StatusCode::BAD_REQUEST).await;
    assert!(
        problem["errors"][0]["message"].as_str().is_some(),
        "{problem}"
    );

    let not_json = app
        .post("/api/v1/campaigns", &app.admin_token)
        .header("content-type", "text/plain")
        .body("name=c")
        .send()
        .await
        .unwrap();
    assert_problem(not_json, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;
    let xml_net = app
        .post("/api/v1/nets", &app.admin_token)
        .header("content-type", "application/xml")
        .body("<net/>")
        .send()
        .await
        .unwrap();
    assert_problem(xml_net, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;

    assert_eq!(campaign_count(&app).await, 0);
    assert!(
        app.get_json("/api/v1/nets")
            .await
            .as_array()
            .unwrap()
            .is_empty()
    );
}

#[tokio::test]
async fn bad_nets_are_refused_with_the_point_named() {
    let app = spawn_app().await;
    let duplicate = app
        .post_json(
            "/api/v1/nets",
            &json!({"name": "v", "lineage": "l", "points": [
                {"id": "A", "e_m": 0.0, "n_m": 0.0}, {"id": "B", "e_m": 1.0, "n_m": 0.0}, {"id": "A", "e_m": 2.0, "n_m": 0.0}]}),
        )
        .await;
    let problem = assert_problem(duplicate, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["pointer"], "/points/2/id");

    let bad_csv = app
        .post("/api/v1/nets/csv?name=v&lineage=l", &app.admin_token)
        .header("content-type", "text/csv")
        .body("id,e_m,n_m\nA,1,2\nB,1,north\n")
        .send()
        .await
        .unwrap();
    let problem = assert_problem(bad_csv, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["line"], 3);
    assert_eq!(problem["errors"][0]["pointer"], "n_m");
    assert!(
        app.get_json("/api/v1/lineages")
            .await
            .as_array()
            .unwrap()
            .is_empty()
    );

    // A revision must supersede the newest version of its lineage.
    let v1 = app.create_lineage("l", &seed_data::april_2004_net()).await;
    let revise = |name: &str| json!({"name": name, "supersedes": v1["id"], "points": [{"id": "A", "e_m": 0.0, "n_m": 0.0}]});
    let v2 = app.post_json("/api/v1/nets", &revise("v2")).await;
    assert_eq!(v2.status(), StatusCode::CREATED);
    let fork = app.post_json("/api/v1/nets", &revise("v3")).await;
    let problem = assert_problem(fork, StatusCode::CONFLICT).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains("already superseded")
    );
    let both = app
        .post_json(
            "/api/v1/nets",
            &json!({"name": "x", "lineage": "m", "supersedes": v1["id"], "points": [{"id": "A", "e_m": 0.0, "n_m": 0.0}]}),
        )
        .await;
    assert_problem(both, StatusCode::UNPROCESSABLE_ENTITY).await;

    let unknown_point = app
        .get_response(
            &format!(
                "/api/v1/nets/{}/bearing?from=SK2004&to=NOWHERE",
                v1["id"].as_str().unwrap()
            ),
            &app.admin_token,
        )
        .await;
    let problem = assert_problem(unknown_point, StatusCode::NOT_FOUND).await;
    assert!(problem["detail"].as_str().unwrap().contains("NOWHERE"));
}

#[tokio::test]
async fn bad_protocols_are_refused_and_leave_nothing() {
    let app = spawn_app().await;
    let (_, _, campaign) = app.seed_2004().await;
    let stored_before = app.blob_files();
    assert_eq!(app.file_count(&campaign).await, 1);

    // A far target that the campaign's net does not have.
    let mut protocol: Value = serde_json::from_str(seed_data::CAMPAIGN_2005_JSON).unwrap();
    protocol["foot"]["far_targets"][1]["point"] = json!("NOWHERE");
    let unknown = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            protocol.to_string(),
        )
        .await;
    let problem = assert_problem(unknown, StatusCode::UNPROCESSABLE_ENTITY).await;
    let errors = problem["errors"].as_array().unwrap();
    // The 2005 protocol's stations are not in the April 2004 net either: all are named.
    assert!(
        errors
            .iter()
            .any(|e| e["pointer"] == "/foot/far_targets/1/point"
                && e["message"].as_str().unwrap().contains("NOWHERE"))
    );
    assert!(errors.iter().any(|e| e["pointer"] == "/head/station"));

    let malformed = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            "{\"campaign\": \"x\",\n  \"head\": [}",
        )
        .await;
    let problem = assert_problem(malformed, StatusCode::BAD_REQUEST).await;
    assert_eq!(problem["errors"][0]["line"], 2);

    let wrong_type = app
        .upload(
            &campaign,
            "protocol",
            "image/png",
            vec![0x89, b'P', b'N', b'G'],
        )
        .await;
    assert_problem(wrong_type, StatusCode::UNSUPPORTED_MEDIA_TYPE).await;

    let bad_attitude = app
        .upload(
            &campaign,
            "attitude",
            "text/csv",
            "100.0 0.1 0.2 45.0 1 1 1\n101.0 0.1 0.2\n",
        )
        .await;
    let problem = assert_problem(bad_attitude, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(problem["errors"][0]["line"], 2);

    let no_campaign = app
        .upload(
            "00000000-0000-0000-0000-000000000000",
            "protocol",
            "application/json",
            "{}",
        )
        .await;
    assert_problem(no_campaign, StatusCode::NOT_FOUND).await;
    let no_kind = app
        .post(
            &format!("/api/v1/campaigns/{campaign}/files"),
            &app.admin_token,
        )
        .body("x")
        .send()
        .await
        .unwrap();
    assert_problem(no_kind, StatusCode::BAD_REQUEST).await;

    assert_eq!(app.file_count(&campaign).await, 1);
    assert_eq!(app.blob_files(), stored_before);
}

#[tokio::test]
async fn oversize_uploads_get_413_and_leave_nothing() {
    let app = spawn_app().await;
    let campaign = app
        .create_campaign("c", json!({"lineage": app.create_lineage("l", &seed_data::april_2004_net()).await["lineage_id"]}))
        .await;
    let campaign = campaign["id"].as_str().unwrap();
    let limit = 4 << 20;

    // Announced by Content-Length: refused before the body is read.
    let announced = app
        .upload(
            campaign,
            "imu",
            "application/octet-stream",
            vec![0u8; limit + 1],
        )
        .await;
    let problem = assert_problem(announced, StatusCode::PAYLOAD_TOO_LARGE).await;
    assert!(
        problem["detail"]
            .as_str()
            .unwrap()
            .contains(&limit.to_string())
    );

    // Streamed without a length: refused when the limit is passed.
    let chunks: Vec<Result<Vec<u8>, std::io::Error>> =
        (0..5).map(|_| Ok(vec![7u8; 1 << 20])).collect();
    let streamed = app
        .upload(
            campaign,
            "imu",
            "application/octet-stream",
            reqwest::Body::wrap_stream(futures::stream::iter(chunks)),
        )
        .await;
    assert_problem(streamed, StatusCode::PAYLOAD_TOO_LARGE).await;

    // At the limit it is accepted (named as a format: these bytes are no recording any
    // format recognises, which an upload without one is refused for).
    let fits = app
        .upload(
            campaign,
            "imu&format=psins",
            "application/octet-stream",
            vec![1u8; limit],
        )
        .await;
    assert_eq!(fits.status(), StatusCode::CREATED);
    let stored = app.blob_files();
    assert_eq!(stored.len(), 1, "{stored:?}");
    assert!(stored[0].to_str().unwrap().contains("sha256"));
    assert_eq!(app.file_count(campaign).await, 1);
}
