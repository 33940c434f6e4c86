//! The files of a server whose blob store is an object store
//! (`BEARING_TRANSFER_TEST_BLOB_STORE`): what another machine, whose cache does not have
//! them, reads. On the local directory there is no other copy, so these tests say so and
//! pass.

use crate::helpers::{TestApp, spawn_app};
use bearing_transfer::survey::seed_data;
use reqwest::StatusCode;
use serde_json::Value;

/// Empties the server's local cache of the object store's files.
fn empty_the_cache(app: &TestApp) -> usize {
    let cache = app.data_dir.path().join("blobs/sha256");
    let mut removed = 0;
    for shard in std::fs::read_dir(&cache).unwrap() {
        for blob in std::fs::read_dir(shard.unwrap().path()).unwrap() {
            std::fs::remove_file(blob.unwrap().path()).unwrap();
            removed += 1;
        }
    }
    removed
}

fn on_an_object_store(app: &TestApp) -> bool {
    let on = app.state.blobs.object_store_url().is_some();
    if !on {
        eprintln!("the blobs are in the data directory: nothing to fetch from an object store");
    }
    on
}

#[tokio::test]
async fn downloads_and_evaluations_fetch_files_the_cache_does_not_have() {
    let app = spawn_app().await;
    if !on_an_object_store(&app) {
        return;
    }
    let (_, _, campaign) = app.seed_2004().await;
    let files = app
        .get_json(&format!("/api/v1/campaigns/{campaign}/files"))
        .await;
    let protocol: &Value = &files.as_array().unwrap()[0];
    let id = protocol["id"].as_str().unwrap();
    let sha256 = protocol["sha256"].as_str().unwrap();
    assert_eq!(empty_the_cache(&app), 1, "the upload went into the cache");

    let downloaded = app
        .get_response(&format!("/api/v1/files/{id}/content"), &app.admin_token)
        .await;
    assert_eq!(downloaded.status(), StatusCode::OK);
    assert_eq!(
        downloaded.bytes().await.unwrap().as_ref(),
        seed_data::CAMPAIGN_2004_JSON.as_bytes()
    );
    let cached = app.state.blobs.path(sha256).unwrap();
    assert!(cached.exists(), "the download was cached");

    // The evaluation reads the protocol from the bucket again.
    assert_eq!(empty_the_cache(&app), 1);
    let job = app.evaluate_and_wait(&campaign).await;
    assert_eq!(job["state"], "succeeded", "{job}");
    assert!(cached.exists());

    // Gone from the bucket too: the download says the file's content is missing.
    app.state.blobs.remove(sha256).await.unwrap();
    let response = app
        .get_response(&format!("/api/v1/files/{id}/content"), &app.admin_token)
        .await;
    assert_eq!(response.status(), StatusCode::INTERNAL_SERVER_ERROR);
}
