//! Starting the real application on 127.0.0.1:0 with a fresh data directory, and talking
//! to it over HTTP. Its database is SQLite in the data directory, or, with
//! `BEARING_TRANSFER_TEST_DATABASE_URL=postgres://…`, a database of its own on that
//! PostgreSQL server (see `server_support/database.rs`).

use crate::simulated::Admin;
use bearing_transfer::imu::ImuSample;
use bearing_transfer::imu::imr::{ImrHeader, ImrWriter};
use bearing_transfer::service::app::{Application, ServeConfig};
use bearing_transfer::service::config::{HttpConfig, WorkerConfig};
use bearing_transfer::service::http::AppState;
use bearing_transfer::survey::seed_data;
use nalgebra::Vector3;
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::time::Duration;
use tokio::sync::oneshot;

pub struct TestApp {
    pub base: String,
    pub admin_token: String,
    pub client: reqwest::Client,
    pub state: AppState,
    pub data_dir: tempfile::TempDir,
    /// The server's database, SQLite's or PostgreSQL's.
    pub database_url: String,
    shutdown: Option<oneshot::Sender<()>>,
}

impl Drop for TestApp {
    fn drop(&mut self) {
        if let Some(shutdown) = self.shutdown.take() {
            let _ = shutdown.send(());
        }
    }
}

/// Settings of a test server: quick workers, small limits.
pub fn test_config(dir: &Path) -> ServeConfig {
    ServeConfig {
        storage: crate::database::storage_config(dir),
        http: HttpConfig {
            listen: "127.0.0.1:0".parse().unwrap(),
            max_upload_bytes: 4 << 20,
            max_json_body_bytes: 1 << 20,
            // A test machine's disk may be fuller than a server's.
            min_free_space_bytes: 0,
            ..HttpConfig::default()
        },
        workers: WorkerConfig {
            workers: 2,
            lease_secs: 2.0,
            heartbeat_secs: 0.5,
            poll_secs: 0.1,
            max_attempts: 3,
            retry_base_secs: 0.1,
            retry_max_secs: 1.0,
        },
    }
}

pub async fn spawn_app() -> TestApp {
    spawn_app_with(|_| {}).await
}

pub async fn spawn_app_with(adjust: impl FnOnce(&mut ServeConfig)) -> TestApp {
    let data_dir = tempfile::tempdir().unwrap();
    let mut config = test_config(data_dir.path());
    adjust(&mut config);
    crate::database::prepare(&config.storage).await;
    let database_url = config.storage.effective_database_url();
    let mut app = Application::build(config)
        .await
        .expect("the application builds");
    let admin_token = app
        .take_initial_admin_token()
        .expect("a fresh database gets an admin token");
    let base = format!("http://{}", app.address());
    let state = app.state().clone();
    let (shutdown, stopped) = oneshot::channel::<()>();
    tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));
    TestApp {
        base,
        admin_token,
        client: reqwest::Client::new(),
        state,
        data_dir,
        database_url,
        shutdown: Some(shutdown),
    }
}

impl TestApp {
    /// Runs `sql` with the one text parameter `arg` on the server's database, below the
    /// API (to damage a record as an older version or a failing disk would).
    pub async fn execute_below_api(&self, sql: &str, arg: &str) {
        execute(&self.database_url, sql, arg).await;
    }

    pub fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }

    pub fn get(&self, path: &str, token: &str) -> reqwest::RequestBuilder {
        self.client.get(self.url(path)).bearer_auth(token)
    }

    pub fn post(&self, path: &str, token: &str) -> reqwest::RequestBuilder {
        self.client.post(self.url(path)).bearer_auth(token)
    }

    /// A new token of `role`, made by the admin.
    pub async fn token(&self, role: &str) -> String {
        self.admin()
            .post_created(
                "/api/v1/tokens",
                &json!({"name": format!("test {role}"), "role": role}),
            )
            .await["token"]
            .as_str()
            .unwrap()
            .to_owned()
    }

    /// The admin's requests, as the browser test sends them too.
    pub fn admin(&self) -> Admin<'_> {
        Admin::new(&self.client, &self.base, &self.admin_token)
    }

    /// Publishes the first version of a lineage from a seed net.
    pub async fn create_lineage(
        &self,
        lineage: &str,
        net: &bearing_transfer::survey::Net,
    ) -> Value {
        self.admin().create_lineage(lineage, net).await
    }

    pub async fn create_campaign(&self, name: &str, net: Value) -> Value {
        self.admin()
            .post_created(
                "/api/v1/campaigns",
                &json!({
                    "name": name,
                    "site": "Sedrun",
                    "head_position": {"latitude_deg": 46.68, "longitude_deg": 8.77, "height_m": 1390.0},
                    "net": net,
                }),
            )
            .await
    }

    pub async fn upload(
        &self,
        campaign: &str,
        kind: &str,
        content_type: &str,
        body: impl Into<reqwest::Body>,
    ) -> reqwest::Response {
        self.admin()
            .upload(campaign, kind, content_type, body)
            .await
    }

    /// Triggers an evaluation and returns the job.
    pub async fn evaluate(&self, campaign: &str) -> Value {
        let response = self
            .post(
                &format!("/api/v1/campaigns/{campaign}/evaluations"),
                &self.admin_token,
            )
            .send()
            .await
            .unwrap();
        assert_eq!(
            response.status(),
            StatusCode::ACCEPTED,
            "{:?}",
            response.text().await
        );
        response.json().await.unwrap()
    }

    /// Triggers an evaluation and returns its job once finished.
    pub async fn evaluate_and_wait(&self, campaign: &str) -> Value {
        let job = self.evaluate(campaign).await;
        self.wait_for_job(job["id"].as_str().unwrap()).await
    }

    /// Polls a job until it is finished.
    pub async fn wait_for_job(&self, job_id: &str) -> Value {
        for _ in 0..400 {
            let job = self.get_json(&format!("/api/v1/jobs/{job_id}")).await;
            if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap()) {
                return job;
            }
            tokio::time::sleep(Duration::from_millis(25)).await;
        }
        panic!("job {job_id} did not finish");
    }

    /// How many files a campaign has (retired ones included).
    pub async fn file_count(&self, campaign: &str) -> usize {
        self.get_json(&format!("/api/v1/campaigns/{campaign}/files"))
            .await
            .as_array()
            .unwrap()
            .len()
    }

    pub async fn get_json(&self, path: &str) -> Value {
        self.admin().get_json(path).await
    }

    /// GETs `path` with `token`: the response, whatever its status.
    pub async fn get_response(&self, path: &str, token: &str) -> reqwest::Response {
        self.get(path, token).send().await.unwrap()
    }

    /// GETs `path` with `token` and the header `name: value`: the response, whatever its
    /// status.
    pub async fn get_with(
        &self,
        path: &str,
        token: &str,
        name: &str,
        value: &str,
    ) -> reqwest::Response {
        self.get(path, token)
            .header(name, value)
            .send()
            .await
            .unwrap()
    }

    /// GETs `path` with `token`: the body as text, whatever the status.
    pub async fn get_text(&self, path: &str, token: &str) -> String {
        self.get_response(path, token).await.text().await.unwrap()
    }

    /// GETs `path` with `token`: the body's bytes, whatever the status.
    pub async fn get_bytes(&self, path: &str, token: &str) -> bytes::Bytes {
        self.get_response(path, token).await.bytes().await.unwrap()
    }

    /// POSTs `body` as JSON to `path` with the admin's token: the response, whatever its
    /// status.
    pub async fn post_json(&self, path: &str, body: &Value) -> reqwest::Response {
        self.post(path, &self.admin_token)
            .json(body)
            .send()
            .await
            .unwrap()
    }

    /// Every file under the blob store (stored blobs and temporaries; not the lock that
    /// a running `serve` holds).
    pub fn blob_files(&self) -> Vec<PathBuf> {
        fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
            for entry in std::fs::read_dir(dir).unwrap() {
                let path = entry.unwrap().path();
                if path.is_dir() {
                    walk(&path, out);
                } else if !path.ends_with("serve.lock") {
                    out.push(path);
                }
            }
        }
        let mut files = Vec::new();
        walk(&self.data_dir.path().join("blobs"), &mut files);
        files
    }

    /// The seed's 2004 set-up: the April 2004 net starting a lineage, and a campaign following it
    /// with its protocol uploaded. Returns (lineage id, version id, campaign id).
    pub async fn seed_2004(&self) -> (String, String, String) {
        let net = self
            .create_lineage("Sedrun project net", &seed_data::april_2004_net())
            .await;
        let lineage = net["lineage_id"].as_str().unwrap().to_owned();
        let campaign = self
            .create_campaign("Sedrun 2004", json!({"lineage": lineage}))
            .await;
        let campaign = campaign["id"].as_str().unwrap().to_owned();
        self.admin()
            .upload_created(
                &campaign,
                "protocol",
                "application/json",
                seed_data::CAMPAIGN_2004_JSON,
            )
            .await;
        (lineage, net["id"].as_str().unwrap().to_owned(), campaign)
    }
}

/// A recording of an IMU at rest (Earth rate and gravity only) at 100 Hz: `samples` of
/// them after `header`.
pub fn stationary_recording(header: &ImrHeader, samples: usize) -> Vec<u8> {
    let rate = 100.0;
    let mut out = Vec::new();
    let mut writer = ImrWriter::new(&mut out, header).unwrap();
    for i in 0..samples {
        writer
            .write_sample(&ImuSample {
                time_s: 345_600.0 + (i + 1) as f64 / rate,
                delta_theta_rad: Vector3::new(5.0e-5, 0.0, -5.6e-5) / rate,
                delta_velocity_mps: Vector3::new(0.0, 0.0, -9.806) / rate,
                temperature_c: None,
            })
            .unwrap();
    }
    writer.finish().unwrap();
    out
}

/// Asserts a problem+json response with this status and returns the problem.
pub async fn assert_problem(response: reqwest::Response, status: StatusCode) -> Value {
    assert_eq!(response.status(), status);
    assert_eq!(
        response.headers()["content-type"].to_str().unwrap(),
        "application/problem+json"
    );
    let problem: Value = response.json().await.unwrap();
    assert_eq!(problem["status"], status.as_u16());
    assert!(
        problem["type"]
            .as_str()
            .unwrap()
            .starts_with("urn:bearing-transfer:problem:")
    );
    assert!(!problem["detail"].as_str().unwrap().is_empty());
    problem
}

/// Runs `sql` with the one text parameter `arg` on the database at `url`, either backend.
pub async fn execute(url: &str, sql: &str, arg: &str) {
    if url.starts_with("postgres") {
        let pool = sqlx::PgPool::connect(url).await.unwrap();
        sqlx::query(sqlx::AssertSqlSafe(sql.to_owned()))
            .bind(arg)
            .execute(&pool)
            .await
            .unwrap();
        pool.close().await;
    } else {
        let pool = sqlx::SqlitePool::connect(url).await.unwrap();
        sqlx::query(sqlx::AssertSqlSafe(sql.to_owned()))
            .bind(arg)
            .execute(&pool)
            .await
            .unwrap();
        pool.close().await;
    }
}
