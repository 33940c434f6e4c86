//! Retiring a file: out of new evaluations, kept with its record, its bytes and the
//! evaluations that used it; the same bytes again put it back in use.

use crate::helpers::{assert_problem, spawn_app};
use bearing_transfer::survey::seed_data;
use reqwest::StatusCode;
use serde_json::{Value, json};

#[tokio::test]
async fn a_retired_protocol_feeds_no_evaluation_and_loses_nothing() {
    let app = spawn_app().await;
    let (_, _, campaign) = app.seed_2004().await;
    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    let protocol = files[0]["id"].as_str().unwrap().to_owned();
    let job = app.evaluate(&campaign).await;
    let job = app.wait_for_job(job["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let evaluation = job["evaluation_id"].as_str().unwrap().to_owned();

    let retire = |token: &str| {
        app.client
            .delete(app.url(&format!("/api/v1/files/{protocol}")))
            .bearer_auth(token)
            .send()
    };
    let reader = app.token("reader").await;
    assert_problem(retire(&reader).await.unwrap(), StatusCode::FORBIDDEN).await;
    let unknown = app
        .client
        .delete(app.url(&format!("/api/v1/files/{}", uuid::Uuid::now_v7())))
        .bearer_auth(&app.admin_token)
        .send()
        .await
        .unwrap();
    assert_problem(unknown, StatusCode::NOT_FOUND).await;

    let response = retire(&app.admin_token).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let retired: Value = response.json().await.unwrap();
    assert!(retired["retired_at"].is_string(), "{retired}");
    assert_eq!(retired["retired_by"], "initial admin");
    // Again: the first retirement stands.
    let again: Value = retire(&app.admin_token)
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(again["retired_at"], retired["retired_at"]);

    // No new evaluation reads it: not by default, not when named.
    let default = app
        .post(
            &format!("/api/v1/campaigns/{campaign}/evaluations"),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap();
    assert_problem(default, StatusCode::CONFLICT).await;
    let named = app
        .post(
            &format!("/api/v1/campaigns/{campaign}/evaluations"),
            &app.admin_token,
        )
        .json(&json!({"protocol_file_id": protocol}))
        .send()
        .await
        .unwrap();
    let problem = assert_problem(named, StatusCode::UNPROCESSABLE_ENTITY).await;
    assert_eq!(
        problem["errors"][0]["pointer"], "/protocol_file_id",
        "{problem}"
    );
    assert!(problem["detail"].as_str().unwrap().contains("retired"));

    // Nothing is lost: the bytes, the record, the evaluation that used it.
    let bytes = app
        .get(
            &format!("/api/v1/files/{protocol}/content"),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap()
        .bytes()
        .await
        .unwrap();
    assert_eq!(&bytes[..], seed_data::CAMPAIGN_2004_JSON.as_bytes());
    let stored = app
        .get_json(&format!("/api/v1/evaluations/{evaluation}"))
        .await;
    assert_eq!(stored["provenance"]["protocol_file_id"], protocol);

    // The same bytes again put it back in use.
    let back = app
        .upload(
            &campaign,
            "protocol",
            "application/json",
            seed_data::CAMPAIGN_2004_JSON,
        )
        .await;
    assert_eq!(back.status(), StatusCode::OK);
    let back: Value = back.json().await.unwrap();
    assert_eq!(back["id"], protocol);
    assert!(back["retired_at"].is_null(), "{back}");
    let job = app.evaluate(&campaign).await;
    let job = app.wait_for_job(job["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
}

#[tokio::test]
async fn an_archived_campaign_takes_nothing_new_and_is_not_reevaluated() {
    let app = spawn_app().await;
    let (_, april, archived) = app.seed_2004().await;
    let lineage =
        app.get_json(&format!("/api/v1/campaigns/{archived}")).await["net"]["lineage"].clone();
    let active = app
        .create_campaign("Sedrun 2004, active", json!({"lineage": lineage}))
        .await["id"]
        .as_str()
        .unwrap()
        .to_owned();
    let upload = app
        .upload(
            &active,
            "protocol",
            "application/json",
            seed_data::CAMPAIGN_2004_JSON,
        )
        .await;
    assert_eq!(upload.status(), StatusCode::CREATED);

    let archive = |token: &str, id: &str| {
        app.client
            .delete(app.url(&format!("/api/v1/campaigns/{id}")))
            .bearer_auth(token)
            .send()
    };
    let reader = app.token("reader").await;
    assert_problem(
        archive(&reader, &archived).await.unwrap(),
        StatusCode::FORBIDDEN,
    )
    .await;
    let unknown = uuid::Uuid::now_v7().to_string();
    assert_problem(
        archive(&app.admin_token, &unknown).await.unwrap(),
        StatusCode::NOT_FOUND,
    )
    .await;
    let response = archive(&app.admin_token, &archived).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let campaign: Value = response.json().await.unwrap();
    assert!(campaign["archived_at"].is_string(), "{campaign}");
    assert_eq!(campaign["archived_by"], "initial admin");
    let again: Value = archive(&app.admin_token, &archived)
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    assert_eq!(again["archived_at"], campaign["archived_at"]);

    // Nothing new: files, evaluations, settings.
    let upload = app
        .upload(
            &archived,
            "attitude",
            "text/plain",
            "# KINGSPAD ATT\n100.0 0.1 0.2 45.0 1 1 1\n",
        )
        .await;
    let problem = assert_problem(upload, StatusCode::CONFLICT).await;
    assert!(problem["detail"].as_str().unwrap().contains("archived"));
    let evaluation = app
        .post(
            &format!("/api/v1/campaigns/{archived}/evaluations"),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap();
    assert_problem(evaluation, StatusCode::CONFLICT).await;
    let settings = app
        .client
        .patch(app.url(&format!("/api/v1/campaigns/{archived}")))
        .bearer_auth(&app.admin_token)
        .json(&json!({"navigation": {"alignment_window": {"start_s": 0.0, "end_s": 60.0}}}))
        .send()
        .await
        .unwrap();
    assert_problem(settings, StatusCode::CONFLICT).await;

    // A revision of the net re-evaluates the active campaign only.
    let august = seed_data::august_2004_net();
    let revision = app
        .post_json(
            "/api/v1/nets",
            &json!({"name": august.name, "supersedes": april,
                "description": august.description, "points": august.points}),
        )
        .await;
    assert_eq!(revision.status(), StatusCode::CREATED);
    let revision: Value = revision.json().await.unwrap();
    let jobs = revision["reevaluation_job_ids"].as_array().unwrap();
    assert_eq!(jobs.len(), 1, "{revision}");
    let job = app.wait_for_job(jobs[0].as_str().unwrap()).await;
    assert_eq!(job["campaign_id"], active);

    // What it holds stays readable.
    let files = app
        .get_json(&format!("/api/v1/campaigns/{archived}/files"))
        .await;
    assert_eq!(files.as_array().unwrap().len(), 1);

    // Restored, it takes evaluations again (a reader may not restore it).
    let restore = |token: &str| {
        app.post(&format!("/api/v1/campaigns/{archived}/restore"), token)
            .send()
    };
    assert_problem(restore(&reader).await.unwrap(), StatusCode::FORBIDDEN).await;
    let restored = restore(&app.admin_token).await.unwrap();
    assert_eq!(restored.status(), StatusCode::OK);
    let restored: Value = restored.json().await.unwrap();
    assert!(restored["archived_at"].is_null(), "{restored}");
    assert!(restored["archived_by"].is_null(), "{restored}");
    let again = restore(&app.admin_token).await.unwrap();
    assert_eq!(
        again.status(),
        StatusCode::OK,
        "restoring a campaign in use changes nothing"
    );
    let evaluation = app
        .post(
            &format!("/api/v1/campaigns/{archived}/evaluations"),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap();
    assert_eq!(evaluation.status(), StatusCode::ACCEPTED);
    let job: Value = evaluation.json().await.unwrap();
    let job = app.wait_for_job(job["id"].as_str().unwrap()).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    let unknown_restore = app
        .post(
            &format!("/api/v1/campaigns/{}/restore", uuid::Uuid::nil()),
            &app.admin_token,
        )
        .send()
        .await
        .unwrap();
    assert_problem(unknown_restore, StatusCode::NOT_FOUND).await;
}
