//! One API process (`serve --no-workers`) and `worker` processes of the real binary on one
//! database and one data directory (issue 14 §3): a worker killed with SIGKILL in the
//! middle of a navigation has its job taken over by another once the lease runs out, every
//! job completes exactly once, and a net revision's re-evaluations spread over the live
//! workers. On SQLite (the processes share its file, as on one machine) or, with
//! `BEARING_TRANSFER_TEST_DATABASE_URL`, on a PostgreSQL database of its own.

use crate::cli::{BINARY, serve_with};
use crate::simulated::{self, Admin, campaign_body};
use bearing_transfer::pipeline::simulated_campaign::{SimulatedCampaign, sedrun_like};
use bearing_transfer::service::config::StorageConfig;
use serde_json::{Value, json};
use std::collections::BTreeSet;
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

/// The workers' lease and heartbeat: short, so the takeover comes within seconds, with the
/// heartbeat well inside the lease, so a live worker on a busy test machine keeps its job.
const LEASE_SECS: &str = "3";
const HEARTBEAT_SECS: &str = "0.5";
/// Campaigns besides the one whose navigation is interrupted.
const SHORT_CAMPAIGNS: u64 = 5;
/// How long any awaited condition may take: generous, for two cores shared with other tests.
const WITHIN: Duration = Duration::from_secs(180);

/// 20 runs at 200 Hz after a 20-minute alignment, 2.7 million samples (86 MB of IMR): its
/// navigation takes a few seconds in the test profile, time to kill its worker in the
/// middle of it.
fn long_campaign() -> (SimulatedCampaign, Vec<u8>) {
    let (nav, survey) = sedrun_like(141, 20);
    simulated::simulate(nav, &survey)
}

/// Two runs at 100 Hz after a 5-minute alignment: navigated in a fraction of a second.
fn short_campaign(seed: u64) -> (SimulatedCampaign, Vec<u8>) {
    let (mut nav, survey) = sedrun_like(seed, 2);
    nav.rate_hz = 100.0;
    nav.alignment_s = 300.0;
    simulated::simulate(nav, &survey)
}

/// A `worker` process with one worker, named `name` in its leases (`<name>-0/…`); killed
/// with SIGKILL when dropped.
struct WorkerProcess {
    name: String,
    child: Child,
    /// Its stderr so far, for the failure messages.
    lines: Arc<Mutex<Vec<String>>>,
}

impl WorkerProcess {
    /// With an object store (`shared.blob_store`) the worker has a data directory of its
    /// own below `shared.data_dir`, as on another machine: it shares only the database and
    /// the bucket, and fetches the files into its own cache. Otherwise it shares the API's
    /// data directory, as workers on one machine do.
    fn start(name: &str, shared: &StorageConfig) -> Self {
        let own;
        let data_dir = if shared.blob_store.is_some() {
            own = shared.data_dir.join(format!("worker-{name}"));
            own.as_path()
        } else {
            shared.data_dir.as_path()
        };
        let database_url = shared.effective_database_url();
        let mut child = Command::new(BINARY)
            .args(["worker", "--name", name, "--workers", "1"])
            .args([
                "--lease-secs",
                LEASE_SECS,
                "--heartbeat-secs",
                HEARTBEAT_SECS,
            ])
            .args(["--poll-secs", "0.1", "--retry-base-secs", "0.1"])
            .arg("--data-dir")
            .arg(data_dir)
            .args(["--database-url", &database_url])
            .args(
                shared
                    .blob_store
                    .iter()
                    .flat_map(|store| ["--blob-store", store.as_str()]),
            )
            .env("RUST_LOG", "info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let stderr = child.stderr.take().unwrap();
        let lines = Arc::new(Mutex::new(Vec::new()));
        let collected = lines.clone();
        std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                collected.lock().unwrap().push(line);
            }
        });
        Self {
            name: name.to_owned(),
            child,
            lines,
        }
    }

    /// Waits until its workers run (the database is open and migrated).
    async fn wait_ready(&mut self) {
        let deadline = Instant::now() + WITHIN;
        let ready = format!("1 workers as {}", self.name);
        loop {
            if self
                .lines
                .lock()
                .unwrap()
                .iter()
                .any(|l| l.contains(&ready))
            {
                return;
            }
            if let Some(status) = self.child.try_wait().unwrap() {
                panic!("worker {} exited ({status}): {:#?}", self.name, self.lines);
            }
            assert!(
                Instant::now() < deadline,
                "worker {} did not start: {:#?}",
                self.name,
                self.lines
            );
            tokio::time::sleep(Duration::from_millis(20)).await;
        }
    }

    /// SIGKILL (what `Child::kill` sends on Unix): no chance to give its job back.
    fn kill(&mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }
}

impl Drop for WorkerProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// The shared database, read below the API: the Job record does not say which worker holds
/// a job, but its lease's owner (`<worker>/<fencing token>`) does, and stays after success.
enum Database {
    Sqlite(sqlx::SqlitePool),
    Postgres(sqlx::PgPool),
}

impl Database {
    async fn connect(url: &str) -> Self {
        if url.starts_with("postgres") {
            Database::Postgres(sqlx::PgPool::connect(url).await.unwrap())
        } else {
            Database::Sqlite(sqlx::SqlitePool::connect(url).await.unwrap())
        }
    }

    /// The worker process that holds, or last held, the job's lease.
    async fn worker_of(&self, job_id: &str) -> Option<String> {
        const SQL: &str = "SELECT lease_owner FROM jobs WHERE id = $1";
        let owner: Option<String> = match self {
            Database::Sqlite(pool) => sqlx::query_scalar(SQL).bind(job_id).fetch_one(pool).await,
            Database::Postgres(pool) => sqlx::query_scalar(SQL).bind(job_id).fetch_one(pool).await,
        }
        .unwrap();
        // `<process name>-<worker number>/<fencing token>`
        owner.map(|owner| {
            let worker = owner.split('/').next().unwrap();
            worker
                .rsplit_once('-')
                .map_or(worker, |(name, _)| name)
                .to_owned()
        })
    }
}

/// GETs the job until it has finished; its record.
async fn finished(admin: &Admin<'_>, job_id: &str) -> Value {
    let deadline = Instant::now() + WITHIN;
    loop {
        let job = admin.get_json(&format!("/api/v1/jobs/{job_id}")).await;
        if ["succeeded", "failed", "cancelled"].contains(&job["state"].as_str().unwrap()) {
            return job;
        }
        assert!(Instant::now() < deadline, "the job did not finish: {job:#}");
        tokio::time::sleep(Duration::from_millis(25)).await;
    }
}

#[tokio::test]
async fn an_api_process_and_worker_processes_share_the_database_and_survive_a_killed_worker() {
    let began = Instant::now();
    let simulations = tokio::task::spawn_blocking(|| {
        let shorts: Vec<_> = (0..SHORT_CAMPAIGNS)
            .map(|n| short_campaign(200 + n))
            .collect();
        (long_campaign(), shorts)
    });
    let dir = tempfile::tempdir().unwrap();
    let storage = crate::database::storage_config(dir.path());
    crate::database::prepare(&storage).await;
    let database_url = storage.effective_database_url();
    let backend = format!(
        "{}{}",
        if database_url.starts_with("postgres") {
            "PostgreSQL"
        } else {
            "SQLite"
        },
        if storage.blob_store.is_some() {
            " and an object store (a data directory per worker)"
        } else {
            " and one shared data directory"
        }
    );
    let mut serve_args = vec![
        "--no-workers",
        "--database-url",
        &database_url,
        "--min-free-space",
        "0",
    ];
    if let Some(store) = &storage.blob_store {
        serve_args.extend(["--blob-store", store]);
    }
    let (_api, base, stderr) = serve_with(dir.path(), &serve_args);
    let token = stderr
        .iter()
        .find_map(|l| l.strip_prefix("admin token: "))
        .expect("a fresh database prints its admin token")
        .to_owned();
    assert!(
        stderr
            .iter()
            .any(|l| l.contains("no workers in this process")),
        "{stderr:#?}"
    );
    let database = Database::connect(&database_url).await;
    let mut workers = vec![
        WorkerProcess::start("alpha", &storage),
        WorkerProcess::start("beta", &storage),
    ];
    for worker in &mut workers {
        worker.wait_ready().await;
    }
    let client = reqwest::Client::new();
    let admin = Admin::new(&client, &base, &token);
    let ((long, long_imr), shorts) = simulations.await.unwrap();

    // One lineage that every campaign follows, so that its revision re-evaluates them all.
    let version = admin.create_lineage("shared net", &long.survey.net).await;
    let create = |simulated: &SimulatedCampaign, name: &str| {
        let body = campaign_body(simulated, name, &version["lineage_id"]);
        let admin = &admin;
        async move {
            let campaign = admin.post_created("/api/v1/campaigns", &body).await;
            campaign["id"].as_str().unwrap().to_owned()
        }
    };
    let interrupted = create(&long, "interrupted").await;
    admin
        .upload_protocol_and_recording(&interrupted, &long.survey.protocol, long_imr)
        .await;

    // Its navigation in the middle: running, with progress past the start and short of
    // the end.
    let deadline = Instant::now() + WITHIN;
    let navigate = loop {
        let jobs = admin.campaign_jobs(&interrupted).await;
        if let Some(job) = jobs.iter().find(|j| j["kind"] == "navigate") {
            let fraction = job["progress"]["fraction"].as_f64().unwrap_or(0.0);
            match job["state"].as_str().unwrap() {
                "running" if fraction > 0.05 && fraction < 0.8 => break job.clone(),
                "running" | "queued" => {}
                _ => panic!("the navigation ended before it was interrupted: {job:#}"),
            }
        }
        assert!(Instant::now() < deadline, "no navigation ran: {jobs:#?}");
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    let navigate_id = navigate["id"].as_str().unwrap().to_owned();
    let holder = database
        .worker_of(&navigate_id)
        .await
        .expect("a running job has a lease");
    let at = workers
        .iter()
        .position(|w| w.name == holder)
        .unwrap_or_else(|| panic!("{holder} is no worker process of the test"));
    let mut killed = workers.remove(at);
    let survivor = workers.pop().unwrap();
    let killed_at = Instant::now();
    killed.kill();

    // The other worker takes the job over once the lease has run out, and navigates anew.
    let deadline = Instant::now() + WITHIN;
    let takeover = loop {
        let job = admin.get_json(&format!("/api/v1/jobs/{navigate_id}")).await;
        if job["attempts"].as_u64().unwrap() >= 2 {
            break killed_at.elapsed();
        }
        assert!(
            Instant::now() < deadline,
            "the job was not taken over: {job:#}"
        );
        tokio::time::sleep(Duration::from_millis(20)).await;
    };
    // Not before the lease ran out: it was renewed at most a heartbeat before the SIGKILL.
    assert!(
        takeover.as_secs_f64() >= 3.0 - 0.5,
        "taken over after {takeover:?}, inside the lease"
    );
    let navigated = finished(&admin, &navigate_id).await;
    let renavigated = killed_at.elapsed();
    assert_eq!(navigated["state"], "succeeded", "{navigated:#}");
    assert_eq!(navigated["attempts"], 2, "{navigated:#}");
    assert!(
        navigated["error"]["message"]
            .as_str()
            .unwrap()
            .contains("taken over"),
        "{navigated:#}"
    );
    assert_eq!(
        database.worker_of(&navigate_id).await.as_deref(),
        Some(survivor.name.as_str())
    );
    eprintln!(
        "takeover on {backend}: SIGKILL of {} at {:.0} % of the navigation; taken over by {} \
         {:.1} s later, navigated anew {:.1} s after the SIGKILL (lease {LEASE_SECS} s, \
         heartbeat {HEARTBEAT_SECS} s)",
        killed.name,
        navigate["progress"]["fraction"].as_f64().unwrap() * 100.0,
        survivor.name,
        takeover.as_secs_f64(),
        renavigated.as_secs_f64(),
    );

    // Two live workers again, and the other campaigns.
    let mut restarted = WorkerProcess::start("gamma", &storage);
    restarted.wait_ready().await;
    let live = [survivor, restarted];
    let mut campaigns = vec![interrupted];
    for (n, (simulated, imr)) in shorts.into_iter().enumerate() {
        let campaign = create(&simulated, &format!("campaign {n}")).await;
        admin
            .upload_protocol_and_recording(&campaign, &simulated.survey.protocol, imr)
            .await;
        campaigns.push(campaign);
    }

    // Every job exactly once: one decode, one navigation and one evaluation per campaign,
    // all succeeded, none left queued or running, and none run by the API process.
    for campaign in &campaigns {
        let jobs = admin.settle_evaluated(campaign).await;
        let kinds: Vec<&str> = jobs.iter().map(|j| j["kind"].as_str().unwrap()).collect();
        assert_eq!(kinds, ["decode", "navigate", "evaluate"], "{jobs:#?}");
        for job in &jobs {
            assert_eq!(job["state"], "succeeded", "{job:#}");
        }
        let navigations = admin
            .get_json(&format!("/api/v1/campaigns/{campaign}/navigations"))
            .await;
        assert_eq!(navigations.as_array().unwrap().len(), 1, "{navigations:#}");
        let evaluations = admin
            .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
            .await;
        assert_eq!(evaluations.as_array().unwrap().len(), 1, "{evaluations:#}");
    }
    let all = admin.get_json("/api/v1/jobs?limit=1000").await;
    let all = all.as_array().unwrap();
    assert_eq!(all.len(), 3 * campaigns.len(), "{all:#?}");
    for job in all {
        assert_eq!(job["state"], "succeeded", "{job:#}");
        let worker = database.worker_of(job["id"].as_str().unwrap()).await;
        assert!(
            worker.as_deref().is_some_and(|w| w != "serve"),
            "run by {worker:?}: {job:#}"
        );
    }

    // A net revision: its re-evaluations go to whichever worker asks first, so with jobs
    // this short one revision may, on a stalled machine, all fall to one worker; the next
    // revision then shows them spread.
    let live_names: BTreeSet<String> = live.iter().map(|w| w.name.clone()).collect();
    let mut newest = version["id"].clone();
    let mut points = long.survey.net.points.clone();
    let mut spread = BTreeSet::new();
    let mut revisions = 0;
    while spread != live_names && revisions < 3 {
        revisions += 1;
        points[0].e_m += 0.001;
        let revision = admin
            .post_created(
                "/api/v1/nets",
                &json!({"name": format!("shared net rev {}", revisions + 1),
                    "supersedes": newest, "description": "moved by a millimetre",
                    "points": points}),
            )
            .await;
        newest = revision["id"].clone();
        let jobs = revision["reevaluation_job_ids"].as_array().unwrap();
        assert_eq!(jobs.len(), campaigns.len(), "{revision:#}");
        spread.clear();
        for job in jobs {
            let job = finished(&admin, job.as_str().unwrap()).await;
            assert_eq!(job["state"], "succeeded", "{job:#}");
            spread.insert(
                database
                    .worker_of(job["id"].as_str().unwrap())
                    .await
                    .unwrap(),
            );
        }
        eprintln!("revision {}: re-evaluated by {spread:?}", revisions + 1);
    }
    assert_eq!(spread, live_names, "after {revisions} revisions");
    for campaign in &campaigns {
        let evaluations = admin
            .get_json(&format!("/api/v1/campaigns/{campaign}/evaluations"))
            .await;
        assert_eq!(
            evaluations.as_array().unwrap().len(),
            1 + revisions,
            "{evaluations:#}"
        );
    }
    let all = admin.get_json("/api/v1/jobs?limit=1000").await;
    assert!(
        all.as_array()
            .unwrap()
            .iter()
            .all(|j| j["state"] == "succeeded"),
        "{all:#}"
    );
    eprintln!(
        "{backend}: {} campaigns, {} jobs, in {:.1} s",
        campaigns.len(),
        all.as_array().unwrap().len(),
        began.elapsed().as_secs_f64()
    );
}
