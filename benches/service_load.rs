//! Load benchmarks of the HTTP service, against the release binary started as a separate
//! process on 127.0.0.1 with a fresh data directory (so its memory is measured alone):
//!
//! - `upload`: streams a 1 GiB IMU recording over loopback; throughput and the server's
//!   resident memory (VmRSS sampled every 20 ms, and VmHWM) before and during the upload;
//! - `reevaluate`: 100 campaigns following a lineage, each evaluated once; then a net
//!   revision is published and the time until all 100 re-evaluations have succeeded is
//!   measured;
//! - `get`: 100 concurrent clients GET one evaluation for 10 s; requests per second,
//!   errors and latency percentiles;
//! - `chain`: a simulated Sedrun-like campaign (5 runs, 20-minute alignment, 200 Hz) as a
//!   user uploads it, protocol then IMR; the time from the upload to the evaluation, each
//!   job's samples per second, and the re-evaluation after a net revision, which reuses the
//!   stored navigation.
//!
//! - `scale`: the backends side by side (see [`scale`]): 1000 campaigns re-evaluated on
//!   SQLite and on PostgreSQL with 1, 2 and 4 `worker` processes, and `get` on each.
//!
//! `cargo bench --bench service_load` runs all five; name one (`-- upload`) to run only
//! it. `SERVICE_BENCH_UPLOAD_MIB`, `SERVICE_BENCH_CAMPAIGNS`, `SERVICE_BENCH_CLIENTS`,
//! `SERVICE_BENCH_GET_SECS` and `SERVICE_BENCH_CHAIN_RUNS` change the sizes. The load generator shares the machine with
//! the server, so on a small machine the figures are lower bounds.

use bearing_transfer::service::storage::postgres::testing::ScratchDatabase;
use bearing_transfer::survey::seed_data;
use bytes::Bytes;
use serde_json::{Value, json};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

const BINARY: &str = env!("CARGO_BIN_EXE_bearing-transfer");

fn env_or(name: &str, default: u64) -> u64 {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

struct Server {
    child: Child,
    /// `bearing-transfer worker` processes, when the API runs without workers.
    workers: Vec<Child>,
    base: String,
    token: String,
    _dir: tempfile::TempDir,
}

impl Drop for Server {
    fn drop(&mut self) {
        for child in self.workers.iter_mut().chain([&mut self.child]) {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}

/// Where a benchmarked server keeps its records and who runs its jobs.
#[derive(Debug, Clone, Copy)]
enum Setup<'a> {
    /// SQLite in the data directory, the API's own in-process workers (the default 2).
    Sqlite,
    /// A fresh database on this PostgreSQL server, with the API's in-process workers.
    Postgres(&'a str),
    /// A fresh database on this PostgreSQL server, `serve --no-workers` and this many
    /// `worker` processes of one worker each.
    PostgresWorkers(&'a str, usize),
    /// SQLite, the files in this object store (`s3://bucket`, a fresh prefix of its own).
    ObjectStore(&'a str),
}

impl Setup<'_> {
    fn describe(&self) -> String {
        match self {
            Setup::Sqlite => "SQLite, 2 in-process workers".to_owned(),
            Setup::Postgres(_) => "PostgreSQL, 2 in-process workers".to_owned(),
            Setup::PostgresWorkers(_, n) => format!("PostgreSQL, {n} worker process(es)"),
            Setup::ObjectStore(url) => format!("SQLite, files in the object store {url}"),
        }
    }
}

/// The PostgreSQL server the scale benchmarks may create databases on, if any.
fn postgres_server() -> Option<String> {
    std::env::var("SERVICE_BENCH_POSTGRES_URL")
        .ok()
        .filter(|url| !url.is_empty())
}

impl Server {
    fn start() -> Server {
        Self::start_with(Setup::Sqlite)
    }

    fn start_with(setup: Setup) -> Server {
        let dir = tempfile::tempdir().expect("a temporary data directory");
        let database_url = match setup {
            Setup::Sqlite | Setup::ObjectStore(_) => None,
            Setup::Postgres(server) | Setup::PostgresWorkers(server, _) => {
                // On a thread of its own with its own runtime: this runs inside the bench's.
                let database = std::thread::scope(|scope| {
                    scope
                        .spawn(|| {
                            tokio::runtime::Builder::new_current_thread()
                                .enable_all()
                                .build()
                                .unwrap()
                                .block_on(ScratchDatabase::create(server))
                        })
                        .join()
                        .unwrap()
                })
                .expect("a database on SERVICE_BENCH_POSTGRES_URL");
                Some(database.url)
            }
        };
        let mut serve = Command::new(BINARY);
        serve
            .args([
                "serve",
                "--listen",
                "127.0.0.1:0",
                "--max-upload",
                "8GiB",
                "--data-dir",
            ])
            .arg(dir.path());
        if let Some(url) = &database_url {
            serve.args(["--database-url", url]);
        }
        if let Setup::PostgresWorkers(..) = setup {
            serve.arg("--no-workers");
        }
        if let Setup::ObjectStore(url) = setup {
            let prefix = uuid::Uuid::new_v4().simple();
            serve.args([
                "--blob-store",
                &format!("{}/bench-{prefix}", url.trim_end_matches('/')),
            ]);
        }
        let mut child = serve
            .env("RUST_LOG", "warn,bearing_transfer::cli=info")
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the release binary starts");
        let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
        let mut token = None;
        let base = loop {
            let line = lines
                .next()
                .expect("serve writes its address")
                .expect("stderr is readable");
            if let Some(t) = line.strip_prefix("admin token: ") {
                token = Some(t.to_owned());
            }
            if let Some(at) = line.find("listening on http://") {
                break line[at + "listening on ".len()..]
                    .split_whitespace()
                    .next()
                    .unwrap()
                    .to_owned();
            }
        };
        // Keep draining stderr so the server never blocks on a full pipe.
        std::thread::spawn(move || for _ in lines {});
        let mut workers = Vec::new();
        if let (Setup::PostgresWorkers(_, count), Some(url)) = (setup, &database_url) {
            for n in 0..count {
                let worker = Command::new(BINARY)
                    .args(["worker", "--workers", "1", "--name", &format!("bench-{n}")])
                    .args(["--database-url", url])
                    .arg("--data-dir")
                    .arg(dir.path())
                    .env("RUST_LOG", "warn")
                    .stdout(Stdio::null())
                    .stderr(Stdio::null())
                    .spawn()
                    .expect("a worker process starts");
                workers.push(worker);
            }
        }
        Server {
            child,
            workers,
            base,
            token: token.expect("a fresh database prints the admin token"),
            _dir: dir,
        }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    fn url(&self, path: &str) -> String {
        format!("{}{path}", self.base)
    }
}

/// (VmRSS, VmHWM) of a process in KiB.
fn memory_kib(pid: u32) -> (u64, u64) {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).unwrap_or_default();
    let field = |name: &str| {
        status
            .lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
            .unwrap_or(0)
    };
    (field("VmRSS:"), field("VmHWM:"))
}

async fn json_of(response: reqwest::Response) -> Value {
    let status = response.status();
    let text = response.text().await.unwrap();
    assert!(status.is_success(), "{status}: {text}");
    serde_json::from_str(&text).unwrap_or(Value::Null)
}

async fn post_json(client: &reqwest::Client, server: &Server, path: &str, body: &Value) -> Value {
    json_of(
        client
            .post(server.url(path))
            .bearer_auth(&server.token)
            .json(body)
            .send()
            .await
            .unwrap(),
    )
    .await
}

async fn wait_for_jobs(client: &reqwest::Client, server: &Server, ids: &[String]) {
    for id in ids {
        loop {
            let job = json_of(
                client
                    .get(server.url(&format!("/api/v1/jobs/{id}")))
                    .bearer_auth(&server.token)
                    .send()
                    .await
                    .unwrap(),
            )
            .await;
            match job["state"].as_str().unwrap() {
                "succeeded" => break,
                "failed" | "cancelled" => panic!("job {id}: {job}"),
                _ => tokio::time::sleep(Duration::from_millis(10)).await,
            }
        }
    }
}

async fn lineage_and_campaign(
    client: &reqwest::Client,
    server: &Server,
    name: &str,
) -> (Value, String) {
    let april = seed_data::april_2004_net();
    let net = post_json(
        client,
        server,
        "/api/v1/nets",
        &json!({"name": april.name, "lineage": name, "points": april.points}),
    )
    .await;
    let campaign = post_json(
        client,
        server,
        "/api/v1/campaigns",
        &json!({"name": format!("{name} campaign"), "site": "Sedrun",
            "head_position": {"latitude_deg": 46.68, "longitude_deg": 8.77, "height_m": 1390.0},
            "net": {"lineage": net["lineage_id"]}}),
    )
    .await;
    (net, campaign["id"].as_str().unwrap().to_owned())
}

/// Three uploads of `mib` MiB each; prints each one's throughput and returns the best.
async fn upload(client: &reqwest::Client, server: &Server, mib: u64) -> f64 {
    let mut best: f64 = 0.0;
    let (_, campaign) = lineage_and_campaign(client, server, "upload bench").await;
    for round in 0..3u8 {
        let (rss_before, _) = memory_kib(server.pid());
        let peak = Arc::new(AtomicU64::new(rss_before));
        let done = Arc::new(AtomicBool::new(false));
        let sampler = {
            let (peak, done, pid) = (peak.clone(), done.clone(), server.pid());
            std::thread::spawn(move || {
                while !done.load(Ordering::Relaxed) {
                    peak.fetch_max(memory_kib(pid).0, Ordering::Relaxed);
                    std::thread::sleep(Duration::from_millis(20));
                }
            })
        };
        // Each round different bytes, so the store really writes a new blob.
        let chunk = Bytes::from(vec![round.wrapping_mul(37).wrapping_add(1); 1 << 20]);
        let body =
            futures::stream::iter((0..mib).map(move |_| Ok::<_, std::io::Error>(chunk.clone())));
        let started = Instant::now();
        // Named: the bytes are no recording, so they would not be recognised; the decode
        // that follows fails at the header, after the upload has been measured.
        let response = client
            .post(server.url(&format!(
                "/api/v1/campaigns/{campaign}/files?kind=imu&format=imr"
            )))
            .bearer_auth(&server.token)
            .header("content-type", "application/octet-stream")
            .body(reqwest::Body::wrap_stream(body))
            .send()
            .await
            .unwrap();
        let file = json_of(response).await;
        let elapsed = started.elapsed().as_secs_f64();
        done.store(true, Ordering::Relaxed);
        sampler.join().unwrap();
        assert_eq!(file["size_bytes"].as_u64(), Some(mib << 20));
        let (_, hwm) = memory_kib(server.pid());
        let peak = peak.load(Ordering::Relaxed);
        println!(
            "upload {mib} MiB (round {}): {:.0} MB/s ({:.0} MiB/s), {elapsed:.2} s; server RSS {:.1} MiB before, \
             {:.1} MiB peak during (+{:.1} MiB), VmHWM {:.1} MiB",
            round + 1,
            (mib << 20) as f64 / elapsed / 1e6,
            mib as f64 / elapsed,
            rss_before as f64 / 1024.0,
            peak as f64 / 1024.0,
            peak.saturating_sub(rss_before) as f64 / 1024.0,
            hwm as f64 / 1024.0,
        );
        best = best.max((mib << 20) as f64 / elapsed / 1e6);
    }
    best
}

/// Campaigns evaluated once, then a net revision: prints and returns the seconds from
/// the revision until every re-evaluation has succeeded.
async fn reevaluate(client: &reqwest::Client, server: &Server, count: u64) -> f64 {
    let april = seed_data::april_2004_net();
    let net = post_json(
        client,
        server,
        "/api/v1/nets",
        &json!({"name": april.name, "lineage": "reevaluation bench", "points": april.points}),
    )
    .await;
    let mut jobs = Vec::new();
    for i in 0..count {
        let campaign = post_json(
            client,
            server,
            "/api/v1/campaigns",
            &json!({"name": format!("campaign {i}"), "site": "Sedrun",
                "head_position": {"latitude_deg": 46.68, "longitude_deg": 8.77, "height_m": 1390.0},
                "net": {"lineage": net["lineage_id"]}}),
        )
        .await;
        let id = campaign["id"].as_str().unwrap();
        json_of(
            client
                .post(server.url(&format!("/api/v1/campaigns/{id}/files?kind=protocol")))
                .bearer_auth(&server.token)
                .header("content-type", "application/json")
                .body(seed_data::CAMPAIGN_2004_JSON)
                .send()
                .await
                .unwrap(),
        )
        .await;
        let job = json_of(
            client
                .post(server.url(&format!("/api/v1/campaigns/{id}/evaluations")))
                .bearer_auth(&server.token)
                .send()
                .await
                .unwrap(),
        )
        .await;
        jobs.push(job["id"].as_str().unwrap().to_owned());
    }
    wait_for_jobs(client, server, &jobs).await;

    let august = seed_data::august_2004_net();
    let started = Instant::now();
    let revision = post_json(
        client,
        server,
        "/api/v1/nets",
        &json!({"name": august.name, "supersedes": net["id"], "points": august.points}),
    )
    .await;
    let published = started.elapsed().as_secs_f64();
    let jobs: Vec<String> = revision["reevaluation_job_ids"]
        .as_array()
        .unwrap()
        .iter()
        .map(|j| j.as_str().unwrap().to_owned())
        .collect();
    assert_eq!(jobs.len() as u64, count);
    wait_for_jobs(client, server, &jobs).await;
    let elapsed = started.elapsed().as_secs_f64();
    println!(
        "re-evaluation of {count} campaigns after a net revision: {elapsed:.2} s until all \
         succeeded ({published:.3} s to publish and enqueue; {:.1} evaluations/s)",
        count as f64 / elapsed
    );
    elapsed
}

async fn get(client: &reqwest::Client, server: &Server) {
    let clients = env_or("SERVICE_BENCH_CLIENTS", 100) as usize;
    let seconds = env_or("SERVICE_BENCH_GET_SECS", 10);
    let (_, campaign) = lineage_and_campaign(client, server, "get bench").await;
    json_of(
        client
            .post(server.url(&format!("/api/v1/campaigns/{campaign}/files?kind=protocol")))
            .bearer_auth(&server.token)
            .header("content-type", "application/json")
            .body(seed_data::CAMPAIGN_2004_JSON)
            .send()
            .await
            .unwrap(),
    )
    .await;
    let job = json_of(
        client
            .post(server.url(&format!("/api/v1/campaigns/{campaign}/evaluations")))
            .bearer_auth(&server.token)
            .send()
            .await
            .unwrap(),
    )
    .await;
    let job_id = job["id"].as_str().unwrap().to_owned();
    wait_for_jobs(client, server, std::slice::from_ref(&job_id)).await;
    let job = json_of(
        client
            .get(server.url(&format!("/api/v1/jobs/{job_id}")))
            .bearer_auth(&server.token)
            .send()
            .await
            .unwrap(),
    )
    .await;
    let url = server.url(&format!(
        "/api/v1/evaluations/{}",
        job["evaluation_id"].as_str().unwrap()
    ));
    let size = client
        .get(&url)
        .bearer_auth(&server.token)
        .send()
        .await
        .unwrap()
        .bytes()
        .await
        .unwrap()
        .len();

    // wrk, when installed, is a far lighter load generator than the one below, which
    // competes with the server for the same cores.
    match Command::new("wrk")
        .args([
            "-t2",
            &format!("-c{clients}"),
            &format!("-d{seconds}s"),
            "--latency",
            "-H",
        ])
        .arg(format!("Authorization: Bearer {}", server.token))
        .arg(&url)
        .output()
    {
        Ok(output) if output.status.success() => {
            let report = String::from_utf8_lossy(&output.stdout);
            let pick = |prefix: &str| {
                report
                    .lines()
                    .map(str::trim)
                    .find(|l| l.starts_with(prefix))
                    .unwrap_or("")
                    .to_owned()
            };
            println!(
                "GET evaluation by wrk, {clients} connections for {seconds} s: {}; latency {}, {}, {}; {}",
                pick("Requests/sec"),
                pick("50%"),
                pick("90%"),
                pick("99%"),
                if report.contains("Non-2xx") {
                    pick("Non-2xx")
                } else {
                    "no errors".to_owned()
                },
            );
        }
        _ => println!("(wrk is not installed: apt-get install wrk for the lighter load generator)"),
    }

    let deadline = Instant::now() + Duration::from_secs(seconds);
    let errors = Arc::new(AtomicU64::new(0));
    let mut tasks = Vec::new();
    for _ in 0..clients {
        // One connection per client, as 100 separate users would have.
        let client = reqwest::Client::builder()
            .pool_max_idle_per_host(1)
            .build()
            .unwrap();
        let (url, token, errors) = (url.clone(), server.token.clone(), errors.clone());
        tasks.push(tokio::spawn(async move {
            let mut latencies = Vec::new();
            while Instant::now() < deadline {
                let started = Instant::now();
                let ok = match client.get(&url).bearer_auth(&token).send().await {
                    Ok(r) if r.status().is_success() => r.bytes().await.is_ok(),
                    _ => false,
                };
                latencies.push(started.elapsed());
                if !ok {
                    errors.fetch_add(1, Ordering::Relaxed);
                }
            }
            latencies
        }));
    }
    let mut latencies = Vec::new();
    for task in tasks {
        latencies.extend(task.await.unwrap());
    }
    latencies.sort();
    let at = |q: f64| {
        latencies[((latencies.len() as f64 - 1.0) * q).round() as usize].as_secs_f64() * 1e3
    };
    println!(
        "GET evaluation ({size} bytes) by {clients} concurrent reqwest clients for {seconds} s: {} requests, \
         {:.0} req/s, {} errors; latency p50 {:.2} ms, p90 {:.2} ms, p99 {:.2} ms, max {:.2} ms",
        latencies.len(),
        latencies.len() as f64 / seconds as f64,
        errors.load(Ordering::Relaxed),
        at(0.5),
        at(0.9),
        at(0.99),
        at(1.0),
    );
}

/// Seconds a job ran, from its `started_at` and `finished_at`.
fn job_seconds(job: &Value) -> f64 {
    let at = |field: &str| {
        time::OffsetDateTime::parse(
            job[field].as_str().unwrap(),
            &time::format_description::well_known::Rfc3339,
        )
        .unwrap()
    };
    (at("finished_at") - at("started_at")).as_seconds_f64()
}

/// The campaign's jobs once all are finished and `kinds` are among them, oldest first.
async fn settled_jobs(
    client: &reqwest::Client,
    server: &Server,
    campaign: &str,
    kinds: &[&str],
) -> Vec<Value> {
    loop {
        let mut jobs = json_of(
            client
                .get(server.url(&format!("/api/v1/jobs?campaign_id={campaign}")))
                .bearer_auth(&server.token)
                .send()
                .await
                .unwrap(),
        )
        .await
        .as_array()
        .unwrap()
        .clone();
        jobs.reverse();
        let seen: Vec<&str> = jobs.iter().map(|j| j["kind"].as_str().unwrap()).collect();
        let finished = jobs
            .iter()
            .all(|j| ["succeeded", "failed", "cancelled"].contains(&j["state"].as_str().unwrap()));
        if finished && seen == kinds {
            for job in &jobs {
                assert_eq!(job["state"], "succeeded", "{job}");
            }
            return jobs;
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

async fn chain(client: &reqwest::Client, server: &Server) {
    use bearing_transfer::pipeline::simulated_campaign::{SimulatedCampaign, sedrun_like};
    let runs = env_or("SERVICE_BENCH_CHAIN_RUNS", 5) as usize;
    let (nav, survey) = sedrun_like(2026, runs);
    let simulated = SimulatedCampaign::new(nav, &survey).unwrap();
    let mut imr = Vec::new();
    let samples = simulated.write_imr(&mut imr, &mut |_| {}).unwrap();
    let record_s = samples as f64 / simulated.simulation.plan.config.rate_hz;
    let net = &simulated.survey.net;
    let version = post_json(
        client,
        server,
        "/api/v1/nets",
        &json!({"name": net.name, "lineage": "chain bench", "points": net.points}),
    )
    .await;
    let start = simulated.start_position();
    let campaign = post_json(
        client,
        server,
        "/api/v1/campaigns",
        &json!({"name": "chain bench campaign", "site": "simulated",
            "head_position": {"latitude_deg": start.lat_deg, "longitude_deg": start.lon_deg,
                "height_m": start.height_m},
            "net": {"lineage": version["lineage_id"]}}),
    )
    .await;
    let campaign = campaign["id"].as_str().unwrap().to_owned();
    json_of(
        client
            .post(server.url(&format!("/api/v1/campaigns/{campaign}/files?kind=protocol")))
            .bearer_auth(&server.token)
            .header("content-type", "application/json")
            .body(serde_json::to_vec(&simulated.survey.protocol).unwrap())
            .send()
            .await
            .unwrap(),
    )
    .await;
    let size = imr.len();
    let started = Instant::now();
    json_of(
        client
            .post(server.url(&format!("/api/v1/campaigns/{campaign}/files?kind=imu")))
            .bearer_auth(&server.token)
            .header("content-type", "application/octet-stream")
            .body(imr)
            .send()
            .await
            .unwrap(),
    )
    .await;
    let jobs = settled_jobs(
        client,
        server,
        &campaign,
        &["decode", "navigate", "evaluate"],
    )
    .await;
    let total = started.elapsed().as_secs_f64();
    println!(
        "chain: {runs} runs, {samples} samples ({record_s:.0} s at 200 Hz, {:.1} MB IMR): \
         upload to evaluation {total:.2} s ({:.0}× real time)",
        size as f64 / 1e6,
        record_s / total
    );
    for job in &jobs {
        let seconds = job_seconds(job);
        match job["kind"].as_str().unwrap() {
            kind @ ("decode" | "navigate") => println!(
                "  {kind}: {seconds:.3} s, {:.2} M samples/s",
                samples as f64 / seconds / 1e6
            ),
            kind => println!("  {kind}: {seconds:.3} s"),
        }
    }
    let started = Instant::now();
    post_json(
        client,
        server,
        "/api/v1/nets",
        &json!({"name": format!("{} revised", net.name), "supersedes": version["id"],
            "points": net.points}),
    )
    .await;
    let jobs = settled_jobs(
        client,
        server,
        &campaign,
        &["decode", "navigate", "evaluate", "evaluate"],
    )
    .await;
    println!(
        "  re-evaluation after a net revision (stored navigation, no navigate job): \
         revision to evaluation {:.3} s, the job {:.3} s",
        started.elapsed().as_secs_f64(),
        job_seconds(&jobs[3])
    );
}

/// The backends side by side: re-evaluation of `SERVICE_BENCH_SCALE_CAMPAIGNS` (1000)
/// campaigns after a net revision on SQLite with its in-process workers and, with
/// `SERVICE_BENCH_POSTGRES_URL`, on PostgreSQL with 1, 2 and 4 worker processes; then the
/// GET latency at `SERVICE_BENCH_CLIENTS` concurrent clients on each backend; with
/// `SERVICE_BENCH_BLOB_STORE` (`s3://bucket`, `AWS_*` as for `serve`), the upload of
/// `SERVICE_BENCH_SCALE_UPLOAD_MIB` (256) MiB to the data directory and to the object store.
async fn scale(client: &reqwest::Client) {
    let count = env_or("SERVICE_BENCH_SCALE_CAMPAIGNS", 1000);
    let postgres = postgres_server();
    let mut setups = vec![Setup::Sqlite];
    match &postgres {
        Some(server) => setups.extend([1, 2, 4].map(|n| Setup::PostgresWorkers(server, n))),
        None => println!("(SERVICE_BENCH_POSTGRES_URL is not set: SQLite only)"),
    }
    let mut figures = Vec::new();
    for setup in &setups {
        println!("{}:", setup.describe());
        let server = Server::start_with(*setup);
        figures.push((setup.describe(), reevaluate(client, &server, count).await));
    }
    let (_, sqlite_seconds) = figures[0];
    for (setup, seconds) in &figures {
        println!(
            "  {setup}: {count} re-evaluations in {seconds:.2} s, {:.2}× SQLite's time",
            seconds / sqlite_seconds
        );
    }
    if let Some(store) = std::env::var("SERVICE_BENCH_BLOB_STORE")
        .ok()
        .filter(|s| !s.is_empty())
    {
        let mib = env_or("SERVICE_BENCH_SCALE_UPLOAD_MIB", 256);
        let mut rates = Vec::new();
        for setup in [Setup::Sqlite, Setup::ObjectStore(&store)] {
            println!("{}:", setup.describe());
            let server = Server::start_with(setup);
            rates.push(upload(client, &server, mib).await);
        }
        println!(
            "  upload of {mib} MiB, best of three: {:.0} MB/s to the data directory, {:.0} MB/s \
             to the object store ({:.2}× the directory's)",
            rates[0],
            rates[1],
            rates[1] / rates[0]
        );
    } else {
        println!("(SERVICE_BENCH_BLOB_STORE is not set: no upload to an object store)");
    }
    let mut get_setups = vec![Setup::Sqlite];
    if let Some(server) = &postgres {
        get_setups.push(Setup::Postgres(server));
    }
    for setup in get_setups {
        println!("{}:", setup.describe());
        let server = Server::start_with(setup);
        get(client, &server).await;
    }
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with("--"))
        .collect();
    if std::env::args().any(|a| a == "--list") {
        println!(
            "upload: benchmark\nreevaluate: benchmark\nget: benchmark\nchain: benchmark\nscale: benchmark"
        );
        return;
    }
    let wanted = |name: &str| args.is_empty() || args.iter().any(|a| a == name);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let client = reqwest::Client::new();
        if wanted("upload") {
            let server = Server::start();
            upload(&client, &server, env_or("SERVICE_BENCH_UPLOAD_MIB", 1024)).await;
        }
        if wanted("reevaluate") {
            let server = Server::start();
            reevaluate(&client, &server, env_or("SERVICE_BENCH_CAMPAIGNS", 100)).await;
        }
        if wanted("get") {
            let server = Server::start();
            get(&client, &server).await;
        }
        if wanted("chain") {
            let server = Server::start();
            chain(&client, &server).await;
        }
        if wanted("scale") {
            scale(&client).await;
        }
    });
}
