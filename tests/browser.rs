//! The browser page, end to end: the real server on 127.0.0.1 with a fresh data directory,
//! and `tests/browser/page.test.mjs` driving Debian's headless Chromium through
//! Playwright against it (sign in, create a campaign, upload through the page, watch the
//! jobs, open the evaluation and its plots, download JSON and CSV, phone size).
//!
//! It needs Node.js ≥ 20, Chromium (`/usr/bin/chromium`, or `BEARING_TRANSFER_CHROMIUM`)
//! and the npm packages of `tests/browser` (`npm ci --prefix tests/browser`). Where one is
//! missing the test says what and passes, so `cargo test` works on a machine without a
//! browser, unless `BEARING_TRANSFER_BROWSER_TEST=require` is set: then a missing piece
//! fails the test. `.ci/run` installs all three and sets it.
//!
//! Screenshots (desktop and 390 × 844) are left in `target/tmp/browser-screenshots/`.

#[path = "server_support/app.rs"]
mod server_support;
#[path = "server_support/simulated.rs"]
mod simulated;

use bearing_transfer::pipeline::simulated_campaign::sedrun_like;
use bearing_transfer::survey::gsi::GsiClock;
use bearing_transfer::survey::seed_data;
use bearing_transfer::survey::simulation::field_files::field_files;
use serde_json::{Value, json};
use server_support::Server;
use sha2::{Digest, Sha256};
use simulated::Admin;
use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

const REQUIRE: &str = "BEARING_TRANSFER_BROWSER_TEST";
const LINEAGE: &str = "Sedrun project net";
const SURVEYOR: &str = "browser surveyor";
/// The whole browser session; it takes about 10 s here.
const SCRIPT_TIMEOUT: Duration = Duration::from_secs(240);

struct Tools {
    node: PathBuf,
    chromium: PathBuf,
    script_dir: PathBuf,
}

fn on_path(program: &str) -> Option<PathBuf> {
    std::env::split_paths(&std::env::var_os("PATH")?)
        .map(|dir| dir.join(program))
        .find(|candidate| candidate.is_file())
}

fn node_major_version(node: &Path) -> Option<u32> {
    let output = std::process::Command::new(node)
        .arg("--version")
        .output()
        .ok()?;
    let text = String::from_utf8(output.stdout).ok()?;
    text.trim()
        .strip_prefix('v')?
        .split('.')
        .next()?
        .parse()
        .ok()
}

/// The node binary, Chromium and the script's directory, or what is missing and how to
/// get it.
fn find_tools() -> Result<Tools, Vec<String>> {
    let mut missing = Vec::new();
    let script_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/browser");
    let node = std::env::var_os("BEARING_TRANSFER_NODE")
        .map(PathBuf::from)
        .or_else(|| on_path("node"));
    match &node {
        None => missing.push("node (apt-get install nodejs, or set BEARING_TRANSFER_NODE)".into()),
        Some(node) => match node_major_version(node) {
            Some(major) if major >= 20 => {}
            found => missing.push(format!(
                "Node.js 20 or newer for playwright-core ({} reports {found:?})",
                node.display()
            )),
        },
    }
    let chromium = std::env::var_os("BEARING_TRANSFER_CHROMIUM")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("/usr/bin/chromium"));
    if !chromium.is_file() {
        missing.push(format!(
            "Chromium at {} (apt-get install chromium, or set BEARING_TRANSFER_CHROMIUM)",
            chromium.display()
        ));
    }
    if !script_dir
        .join("node_modules/playwright-core/package.json")
        .is_file()
    {
        missing.push("playwright-core (npm ci --prefix tests/browser)".into());
    }
    match (node, missing.is_empty()) {
        (Some(node), true) => Ok(Tools {
            node,
            chromium,
            script_dir,
        }),
        _ => Err(missing),
    }
}

impl Server {
    /// The application as `serve` builds it, on a free port, with quick workers.
    async fn start() -> Self {
        server_support::start(|_| {}, false).await
    }

    /// The admin's requests, as the API tests send them too.
    fn admin(&self) -> Admin<'_> {
        Admin::new(&self.client, &self.base, &self.admin_token)
    }

    /// A simulated campaign with a navigation whose first foot stop swings (it fails the
    /// ZUPT test), uploaded and evaluated through the API: the campaign and its
    /// evaluation.
    async fn navigated_evaluation(&self) -> (String, String) {
        let (simulated, imr) = tokio::task::spawn_blocking(simulated::swinging_foot_stop)
            .await
            .unwrap();
        let evaluated = self
            .admin()
            .evaluate_simulated(&simulated, imr, "Simulated, navigated")
            .await;
        let jobs = &evaluated.jobs;
        assert!(
            !jobs.iter().any(|j| j["state"] == "failed"),
            "a job failed: {jobs:#?}"
        );
        let evaluate = jobs
            .iter()
            .find(|j| j["kind"] == "evaluate" && j["state"] == "succeeded")
            .expect("the navigated campaign was not evaluated");
        (
            evaluated.campaign,
            evaluate["evaluation_id"].as_str().unwrap().to_owned(),
        )
    }
}

impl Server {
    /// A simulated campaign from field files alone (set-up, timed GSI sessions, the
    /// recording), evaluated through the API: its id.
    async fn field_campaign(&self) -> String {
        let (simulated, imr) = tokio::task::spawn_blocking(|| {
            let (mut nav, survey) = sedrun_like(61, 1);
            nav.rate_hz = 100.0;
            nav.alignment_s = 300.0;
            simulated::simulate(nav, &survey)
        })
        .await
        .unwrap();
        let clock = GsiClock {
            offset_s: 345_600.0,
            month: 1,
            day: 9,
        };
        let files = field_files(&simulated.survey.protocol, Some(&clock)).unwrap();
        let (_, campaign) = self
            .admin()
            .simulated_campaign(&simulated, "Field files")
            .await;
        let jobs = self
            .admin()
            .evaluate_field_files(&campaign, &files, imr)
            .await;
        assert!(
            jobs.iter().all(|j| j["state"] == "succeeded"),
            "a job of the field campaign failed: {jobs:#?}"
        );
        campaign
    }
}

/// Whether the API offers SVG plots (then the page must show one).
fn offers_plots(openapi: &Value) -> bool {
    openapi["paths"].as_object().is_some_and(|paths| {
        paths.values().any(|item| {
            item["get"]["responses"]["200"]["content"]
                .as_object()
                .is_some_and(|content| content.keys().any(|k| k.starts_with("image/svg+xml")))
        })
    })
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_works_in_headless_chromium() {
    let tools = match find_tools() {
        Ok(tools) => tools,
        Err(missing) => {
            let list = missing.join("; ");
            if std::env::var(REQUIRE).as_deref() == Ok("require") {
                panic!("{REQUIRE}=require, but the browser test cannot run: missing {list}");
            }
            eprintln!("browser test skipped: missing {list} (set {REQUIRE}=require to fail)");
            return;
        }
    };

    let server = Server::start().await;
    let admin = server.admin();
    let april = admin
        .create_lineage(LINEAGE, &seed_data::april_2004_net())
        .await;
    let august = seed_data::august_2004_net();
    let surveyor = admin
        .post_created(
            "/api/v1/tokens",
            &json!({"name": SURVEYOR, "role": "surveyor"}),
        )
        .await["token"]
        .as_str()
        .unwrap()
        .to_owned();
    let openapi = admin.get_json("/openapi.json").await;
    let expect_plots = offers_plots(&openapi);
    let (navigated_campaign, navigated) = server.navigated_evaluation().await;
    let field_campaign = server.field_campaign().await;

    let files = tempfile::tempdir().unwrap();
    let protocol = files.path().join("campaign_2004_04_05.json");
    std::fs::write(&protocol, seed_data::CAMPAIGN_2004_JSON).unwrap();
    let broken = files.path().join("broken-protocol.json");
    std::fs::write(
        &broken,
        "{\n  \"campaign\": \"unfinished\",\n  \"runs\": [\n",
    )
    .unwrap();
    let revision = files.path().join("net-revision.json");
    std::fs::write(
        &revision,
        json!({"name": august.name, "supersedes": april["id"], "description": august.description, "points": august.points})
            .to_string(),
    )
    .unwrap();
    let imu = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/corpus/imr/ok-little-endian-increments.imr");
    let shots = Path::new(env!("CARGO_TARGET_TMPDIR")).join("browser-screenshots");
    let _ = std::fs::remove_dir_all(&shots);
    std::fs::create_dir_all(&shots).unwrap();

    let mut command = tokio::process::Command::new(&tools.node);
    command
        .arg("page.test.mjs")
        .current_dir(&tools.script_dir)
        .env("BASE_URL", &server.base)
        .env("TOKEN", &surveyor)
        .env("NET_NAME", LINEAGE)
        .env("NET_REVISION_FILE", &revision)
        .env("NET_ADMIN_TOKEN", &server.admin_token)
        .env("PROTOCOL_FILE", &protocol)
        .env("BROKEN_PROTOCOL_FILE", &broken)
        .env("IMU_FILE", &imu)
        .env("NAVIGATED_EVALUATION", &navigated)
        .env("NAVIGATED_CAMPAIGN", &navigated_campaign)
        .env("FIELD_CAMPAIGN", &field_campaign)
        .env("EXPECT_PLOTS", if expect_plots { "1" } else { "0" })
        .env("SCREENSHOT_DIR", &shots)
        .env("CHROMIUM", &tools.chromium)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .kill_on_drop(true);
    let output = tokio::time::timeout(SCRIPT_TIMEOUT, command.output())
        .await
        .unwrap_or_else(|_| panic!("the browser session took longer than {SCRIPT_TIMEOUT:?}"))
        .expect("node starts");
    let stdout = String::from_utf8_lossy(&output.stdout);
    let stderr = String::from_utf8_lossy(&output.stderr);
    println!("{stdout}");
    eprintln!("{stderr}");
    assert!(
        output.status.success(),
        "the browser session failed ({}); screenshots in {}\n{stdout}\n{stderr}",
        output.status,
        shots.display()
    );
    assert!(stdout.contains("all steps passed"), "{stdout}");

    // What the page did is in the database, as the API shows it.
    let campaigns = admin.get_json("/api/v1/campaigns").await;
    let campaign = campaigns
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"].as_str().unwrap().starts_with("Browser test "))
        .expect("the page created a campaign");
    assert_eq!(campaign["created_by"], SURVEYOR);
    assert_eq!(campaign["site"], "Sedrun shaft, Gotthard base tunnel");
    let id = campaign["id"].as_str().unwrap();
    let stored = admin
        .get_json(&format!("/api/v1/campaigns/{id}/files"))
        .await;
    let stored = stored.as_array().unwrap();
    let sha = |bytes: &[u8]| hex::encode(Sha256::digest(bytes));
    let protocol_sha = sha(seed_data::CAMPAIGN_2004_JSON.as_bytes());
    let imu_sha = sha(&std::fs::read(&imu).unwrap());
    assert!(
        stored
            .iter()
            .any(|f| f["sha256"] == protocol_sha.as_str() && f["kind"] == "protocol"),
        "the uploaded protocol is not stored byte for byte: {stored:?}"
    );
    assert!(
        stored
            .iter()
            .any(|f| f["sha256"] == imu_sha.as_str() && f["kind"] == "imu"),
        "the uploaded IMU recording is not stored byte for byte: {stored:?}"
    );
    assert_eq!(stored.len(), 2, "the broken protocol was kept: {stored:?}");
    let evaluations = admin
        .get_json(&format!("/api/v1/campaigns/{id}/evaluations"))
        .await;
    let evaluations = evaluations.as_array().unwrap();
    assert_eq!(evaluations.len(), 2, "{evaluations:?}");
    assert_eq!(
        evaluations[0]["provenance"]["trigger"],
        json!({"kind": "user", "token_name": SURVEYOR})
    );
    assert_eq!(
        evaluations[0]["provenance"]["protocol_sha256"],
        protocol_sha.as_str()
    );
    assert_eq!(
        evaluations[1]["provenance"]["trigger"]["kind"],
        "net_revision"
    );
    assert_eq!(evaluations[0]["superseded_by_id"], evaluations[1]["id"]);
}
