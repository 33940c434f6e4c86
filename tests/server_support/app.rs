//! The application as `serve` builds it, in the test's process, on a free port of
//! 127.0.0.1 with a fresh data directory and quick workers; shared by the tests that hand
//! the server to an outside program (the browser session, the API fuzzer). Its database
//! is chosen as the API tests' is (`database.rs`).

#[path = "database.rs"]
mod database;

use bearing_transfer::service::app::{Application, ServeConfig};
use bearing_transfer::service::config::{HttpConfig, WorkerConfig};
use tokio::sync::oneshot;

pub struct Server {
    pub base: String,
    pub admin_token: String,
    pub client: reqwest::Client,
    _data_dir: tempfile::TempDir,
    shutdown: Option<oneshot::Sender<()>>,
}

impl Drop for Server {
    fn drop(&mut self) {
        if let Some(shutdown) = self.shutdown.take() {
            let _ = shutdown.send(());
        }
    }
}

/// Starts the server with `http` adjusted by `configure`; with `demo`, the demo data is
/// seeded (as `serve --demo`) before it listens.
pub async fn start(configure: impl FnOnce(&mut HttpConfig), demo: bool) -> Server {
    let data_dir = tempfile::tempdir().unwrap();
    let mut http = HttpConfig {
        listen: "127.0.0.1:0".parse().unwrap(),
        max_upload_bytes: 64 << 20,
        max_json_body_bytes: 1 << 20,
        // A test machine's disk may be fuller than a server's.
        min_free_space_bytes: 0,
        ..HttpConfig::default()
    };
    configure(&mut http);
    let config = ServeConfig {
        storage: database::storage_config(data_dir.path()),
        http,
        workers: WorkerConfig {
            workers: 2,
            lease_secs: 5.0,
            heartbeat_secs: 0.5,
            poll_secs: 0.1,
            max_attempts: 2,
            retry_base_secs: 0.1,
            retry_max_secs: 1.0,
        },
    };
    database::prepare(&config.storage).await;
    let mut app = Application::build(config).await.expect("the server builds");
    let admin_token = app
        .take_initial_admin_token()
        .expect("a fresh database gets an admin token");
    if demo {
        bearing_transfer::service::demo::seed(app.state())
            .await
            .expect("the demo data seeds");
    }
    let base = format!("http://{}", app.address());
    let (shutdown, stopped) = oneshot::channel::<()>();
    tokio::spawn(app.run_until(async {
        let _ = stopped.await;
    }));
    Server {
        base,
        admin_token,
        client: reqwest::Client::new(),
        _data_dir: data_dir,
        shutdown: Some(shutdown),
    }
}
