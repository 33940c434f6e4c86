//! What `/metrics` reports, in the OpenMetrics text format Prometheus scrapes: requests by
//! route, method and status with their latency, upload bytes, job durations by kind and
//! outcome (observed as this process's workers finish them), and, read from the database
//! at each scrape, the jobs by kind and state and the queue depth.
//!
//! Routes are the matched path templates (`/api/v1/jobs/{id}`), never the request's own
//! path, so the number of series stays bounded. One [`Metrics`] per application: a test
//! process that starts many servers gets separate counts for each.

use crate::service::jobs::{JobKind, JobState};
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::{Registry, Unit};
use std::time::Duration;

/// The OpenMetrics media type `/metrics` answers with.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RequestLabels {
    method: String,
    route: String,
    status: u16,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct RouteLabels {
    method: String,
    route: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct KindLabels {
    kind: String,
}

#[derive(Clone, Debug, Hash, PartialEq, Eq, EncodeLabelSet)]
struct JobLabels {
    kind: String,
    state: String,
}

type HistogramFamily<L> = Family<L, Histogram, fn() -> Histogram>;

/// Request latencies from 1 ms to about 33 s.
fn latency_histogram() -> Histogram {
    Histogram::new(exponential_buckets(0.001, 2.0, 16))
}

/// Job durations from 10 ms to about 11 h.
fn job_histogram() -> Histogram {
    Histogram::new(exponential_buckets(0.01, 2.0, 22))
}

/// The application's metrics and their registry.
pub struct Metrics {
    registry: Registry,
    requests: Family<RequestLabels, Counter>,
    latency: HistogramFamily<RouteLabels>,
    upload_bytes: Family<KindLabels, Counter>,
    job_durations: HistogramFamily<JobLabels>,
    jobs: Family<JobLabels, Gauge>,
    queue_depth: Gauge,
}

impl Default for Metrics {
    fn default() -> Self {
        Self::new()
    }
}

impl Metrics {
    pub fn new() -> Self {
        let mut registry = Registry::with_prefix("bearing_transfer");
        let requests = Family::<RequestLabels, Counter>::default();
        registry.register(
            "http_requests",
            "HTTP requests answered, by method, route template and status",
            requests.clone(),
        );
        let latency: HistogramFamily<RouteLabels> = Family::new_with_constructor(latency_histogram);
        registry.register_with_unit(
            "http_request_duration",
            "Time from a request's arrival to its answer's head, by method and route template",
            Unit::Seconds,
            latency.clone(),
        );
        let upload_bytes = Family::<KindLabels, Counter>::default();
        registry.register_with_unit(
            "upload",
            "Bytes of uploaded files stored or found stored already, by file kind",
            Unit::Bytes,
            upload_bytes.clone(),
        );
        let job_durations: HistogramFamily<JobLabels> = Family::new_with_constructor(job_histogram);
        registry.register_with_unit(
            "job_duration",
            "Run time of job attempts this process's workers ended, by kind and outcome \
             (succeeded, failed, retried, cancelled, lost)",
            Unit::Seconds,
            job_durations.clone(),
        );
        let jobs = Family::<JobLabels, Gauge>::default();
        registry.register(
            "jobs",
            "Jobs in the database by kind and state, read at the scrape",
            jobs.clone(),
        );
        let queue_depth = Gauge::default();
        registry.register(
            "job_queue_depth",
            "Queued jobs that are due to run now, read at the scrape",
            queue_depth.clone(),
        );
        Self {
            registry,
            requests,
            latency,
            upload_bytes,
            job_durations,
            jobs,
            queue_depth,
        }
    }

    /// Counts an answered request; `route` is the matched path template (or `unmatched`).
    pub fn request(&self, method: &str, route: &str, status: u16, latency: Duration) {
        self.requests
            .get_or_create(&RequestLabels {
                method: method.to_owned(),
                route: route.to_owned(),
                status,
            })
            .inc();
        self.latency
            .get_or_create(&RouteLabels {
                method: method.to_owned(),
                route: route.to_owned(),
            })
            .observe(latency.as_secs_f64());
    }

    /// Counts the bytes of an upload that was stored (or whose bytes were stored before).
    pub fn upload(&self, kind: &str, bytes: u64) {
        self.upload_bytes
            .get_or_create(&KindLabels {
                kind: kind.to_owned(),
            })
            .inc_by(bytes);
    }

    /// Records how long an attempt of a job of `kind` ran before it ended with `outcome`.
    pub fn job_ended(&self, kind: JobKind, outcome: &str, ran: Duration) {
        self.job_durations
            .get_or_create(&JobLabels {
                kind: kind.as_str().to_owned(),
                state: outcome.to_owned(),
            })
            .observe(ran.as_secs_f64());
    }

    /// Sets the jobs by kind and state (every pair, missing ones 0) and the queue depth.
    pub fn set_jobs(&self, counts: &[(JobKind, JobState, i64)], due: i64) {
        for kind in JobKind::ALL {
            for state in JobState::ALL {
                let n = counts
                    .iter()
                    .find(|(k, s, _)| *k == kind && *s == state)
                    .map_or(0, |(_, _, n)| *n);
                self.jobs
                    .get_or_create(&JobLabels {
                        kind: kind.as_str().to_owned(),
                        state: state.as_str().to_owned(),
                    })
                    .set(n);
            }
        }
        self.queue_depth.set(due);
    }

    /// The OpenMetrics text of everything registered.
    pub fn render(&self) -> String {
        let mut out = String::new();
        // Writing into a String cannot fail.
        let _ = prometheus_client::encoding::text::encode(&mut out, &self.registry);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn renders_requests_latency_jobs_and_uploads_in_the_text_format() {
        let metrics = Metrics::new();
        metrics.request("GET", "/api/v1/jobs/{id}", 200, Duration::from_millis(3));
        metrics.request("GET", "/api/v1/jobs/{id}", 200, Duration::from_millis(5));
        metrics.upload("imu", 1234);
        metrics.job_ended(JobKind::Navigate, "succeeded", Duration::from_secs(2));
        metrics.set_jobs(&[(JobKind::Decode, JobState::Queued, 3)], 2);
        let text = metrics.render();
        assert!(
            text.contains(
                "bearing_transfer_http_requests_total{method=\"GET\",route=\"/api/v1/jobs/{id}\",status=\"200\"} 2"
            ),
            "{text}"
        );
        assert!(text.contains("# TYPE bearing_transfer_http_request_duration_seconds histogram"));
        assert!(text.contains(
            "bearing_transfer_http_request_duration_seconds_count{method=\"GET\",route=\"/api/v1/jobs/{id}\"} 2"
        ));
        assert!(text.contains("bearing_transfer_upload_bytes_total{kind=\"imu\"} 1234"));
        assert!(text.contains(
            "bearing_transfer_job_duration_seconds_sum{kind=\"navigate\",state=\"succeeded\"} 2.0"
        ));
        assert!(text.contains("bearing_transfer_jobs{kind=\"decode\",state=\"queued\"} 3"));
        assert!(text.contains("bearing_transfer_jobs{kind=\"evaluate\",state=\"running\"} 0"));
        assert!(text.contains("bearing_transfer_job_queue_depth 2"));
        assert!(text.ends_with("# EOF\n"));
    }
}
