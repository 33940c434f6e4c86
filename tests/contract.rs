//! The API's contract, checked by a fuzzer: the real server on 127.0.0.1 with a fresh data
//! directory and the demo data (nets, campaigns, files, evaluations and a navigation to
//! reach deep), and schemathesis run against its served OpenAPI document with every check,
//! all phases (examples, coverage, fuzzing, stateful along the document's links) and a
//! bounded number of examples. It passes only when schemathesis finds no failure and no
//! error. `tests/contract/schemathesis.toml` holds what the fuzzer must know beyond the
//! document, each item with its reason.
//!
//! It needs schemathesis (`pip install -r tests/contract/requirements.txt`; the binary on
//! PATH or in `BEARING_TRANSFER_SCHEMATHESIS`). Where it is missing the test says so and
//! passes, unless `BEARING_TRANSFER_CONTRACT_TEST=require` is set: then it fails. `.ci/run`
//! installs it and sets that. `BEARING_TRANSFER_CONTRACT_EXAMPLES` (default 25) and
//! `BEARING_TRANSFER_CONTRACT_SEED` (default 1, for a reproducible run) tune the run.

#[path = "server_support/app.rs"]
mod server_support;

use bearing_transfer::service::http::openapi_document;
use serde_json::Value;
use server_support::Server;
use std::path::PathBuf;
use std::time::{Duration, Instant};

const REQUIRE: &str = "BEARING_TRANSFER_CONTRACT_TEST";
/// The whole fuzzer run; it takes about a minute here.
const RUN_TIMEOUT: Duration = Duration::from_secs(900);
/// How long the demo's simulated recording may take to be decoded, navigated, evaluated.
const CHAIN_TIMEOUT: Duration = Duration::from_secs(300);

fn schemathesis() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("BEARING_TRANSFER_SCHEMATHESIS") {
        return Some(PathBuf::from(path));
    }
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|dir| dir.join("schemathesis"))
        .find(|candidate| candidate.is_file())
}

/// The application as `serve --demo` builds it, on a free port. The fuzzer sends
/// thousands of requests without or with broken credentials on purpose: the
/// failed-authentication limit would answer them 429 and hide what they test.
async fn start_with_demo() -> Server {
    server_support::start(|http| http.auth_failure_limit = u32::MAX, true).await
}

async fn get(client: &reqwest::Client, server: &Server, path: &str) -> Value {
    let response = client
        .get(format!("{}{path}", server.base))
        .bearer_auth(&server.admin_token)
        .send()
        .await
        .unwrap();
    assert!(response.status().is_success(), "GET {path}");
    response.json().await.unwrap()
}

/// An evaluation that used a stored navigation, once the demo's simulated chain is done:
/// its id and the navigation's, so the fuzzer reaches both.
async fn evaluation_with_navigation(server: &Server) -> (String, String) {
    let client = &server.client;
    let started = Instant::now();
    loop {
        for campaign in get(client, server, "/api/v1/campaigns")
            .await
            .as_array()
            .unwrap()
        {
            let id = campaign["id"].as_str().unwrap();
            let evaluations = get(
                client,
                server,
                &format!("/api/v1/campaigns/{id}/evaluations"),
            )
            .await;
            for evaluation in evaluations.as_array().unwrap() {
                if let Some(navigation) =
                    evaluation["provenance"]["navigation"]["navigation_id"].as_str()
                {
                    return (
                        evaluation["id"].as_str().unwrap().to_owned(),
                        navigation.to_owned(),
                    );
                }
            }
        }
        assert!(
            started.elapsed() < CHAIN_TIMEOUT,
            "the demo's simulated campaign was not evaluated from its navigation in {CHAIN_TIMEOUT:?}"
        );
        tokio::time::sleep(Duration::from_millis(500)).await;
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_api_keeps_its_openapi_contract() {
    let Some(schemathesis) = schemathesis() else {
        let hint = "schemathesis (pip install -r tests/contract/requirements.txt, or set \
                    BEARING_TRANSFER_SCHEMATHESIS)";
        if std::env::var(REQUIRE).as_deref() == Ok("require") {
            panic!("{REQUIRE}=require, but the contract test cannot run: missing {hint}");
        }
        eprintln!("contract test skipped: missing {hint} (set {REQUIRE}=require to fail)");
        return;
    };
    let server = start_with_demo().await;
    let (evaluation, navigation) = evaluation_with_navigation(&server).await;

    // The committed settings, and the ids only this run knows: no operation creates an
    // evaluation or a navigation synchronously, so the fuzzer is told where they are.
    let committed = std::fs::read_to_string(
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/contract/schemathesis.toml"),
    )
    .unwrap();
    let config = format!(
        "{committed}\n\
         [[operations]]\ninclude-operation-id = [\"get_evaluation\", \"list_evaluation_plots\", \"get_evaluation_plot\"]\n\
         parameters = {{ id = \"{evaluation}\" }}\n\n\
         [[operations]]\ninclude-operation-id = \"get_navigation\"\n\
         parameters = {{ id = \"{navigation}\" }}\n"
    );
    let dir = tempfile::tempdir().unwrap();
    let config_path = dir.path().join("schemathesis.toml");
    std::fs::write(&config_path, config).unwrap();

    let examples =
        std::env::var("BEARING_TRANSFER_CONTRACT_EXAMPLES").unwrap_or_else(|_| "25".into());
    let seed = std::env::var("BEARING_TRANSFER_CONTRACT_SEED").unwrap_or_else(|_| "1".into());
    let mut command = tokio::process::Command::new(&schemathesis);
    command
        .arg("--config-file")
        .arg(&config_path)
        .arg("run")
        .arg(format!("{}/openapi.json", server.base))
        .args(["--checks", "all"])
        .args(["--max-examples", &examples])
        .args(["--seed", &seed])
        .args(["--workers", "2"])
        .arg("--no-color")
        .arg("--header")
        .arg(format!("Authorization: Bearer {}", server.admin_token))
        // Its example database would carry failures from one run into the next.
        .env(
            "HYPOTHESIS_STORAGE_DIRECTORY",
            dir.path().join("hypothesis"),
        )
        .current_dir(dir.path())
        .kill_on_drop(true);
    let output = tokio::time::timeout(RUN_TIMEOUT, command.output())
        .await
        .expect("schemathesis finishes in time")
        .expect("schemathesis starts");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        output.status.success(),
        "schemathesis found failures ({}):\n{stdout}\n{stderr}",
        output.status
    );
    // A run that tested nothing would also exit 0: every operation of the document is.
    let document = serde_json::to_value(openapi_document()).unwrap();
    let operations: usize = document["paths"]
        .as_object()
        .unwrap()
        .values()
        .map(|item| item.as_object().unwrap().len())
        .sum();
    assert!(
        stdout.contains(&format!("Tested: {operations}")),
        "schemathesis did not test all {operations} operations:\n{stdout}"
    );
    println!("{stdout}");
}
