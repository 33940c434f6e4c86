//! Liveness and readiness, open without a token.

use super::problem::ApiError;
use super::responses;
use super::state::AppState;
use crate::service::time::now_millis;
use axum::Json;
use axum::extract::State;
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;

#[derive(Debug, Serialize, ToSchema)]
pub struct Health {
    /// `ok` when the process serves requests; `ready` when its database answers too.
    pub status: String,
    /// Crate version and git commit.
    pub version: String,
}

/// Liveness: the process answers.
#[utoipa::path(get, path = "/healthz", tag = "operations",
    responses((status = 200, description = "The service is up.", body = Health)))]
pub async fn healthz() -> Json<Health> {
    Json(Health {
        status: "ok".to_owned(),
        version: crate::build_info::software_version(),
    })
}

/// Metrics in the OpenMetrics text format (Prometheus scrapes it): requests by route
/// template, method and status; request latency; upload bytes; job attempt durations; jobs
/// by kind and state and the queue depth, read from the database now. Open without a
/// token, like the health checks: it holds counts and route templates, no data.
#[utoipa::path(get, path = "/metrics", tag = "operations",
    responses(
        (status = 200, description = "The metrics.",
            content_type = "application/openmetrics-text; version=1.0.0; charset=utf-8", body = String),
        (status = 503, response = responses::Unavailable),
    ))]
pub async fn metrics(State(state): State<AppState>) -> Result<Response, ApiError> {
    match state.storage.job_counts(now_millis()).await {
        Ok(counts) => state
            .metrics
            .set_jobs(&counts.by_kind_and_state, counts.due),
        Err(e) => {
            tracing::warn!("metrics: the job counts cannot be read: {e}");
            return Err(ApiError::Unavailable(
                "the job counts cannot be read from the database".to_owned(),
            ));
        }
    }
    let mut response = state.metrics.render().into_response();
    response.headers_mut().insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static(crate::service::metrics::CONTENT_TYPE),
    );
    Ok(response)
}

/// Readiness: the database answers and the data directory's file system has at least
/// `--min-free-space` free.
#[utoipa::path(get, path = "/readyz", tag = "operations",
    responses(
        (status = 200, description = "Ready to serve requests.", body = Health),
        (status = 503, response = responses::Unavailable),
    ))]
pub async fn readyz(State(state): State<AppState>) -> Result<Json<Health>, ApiError> {
    if let Err(e) = state.storage.ping().await {
        // The cause goes to the log, not to an open endpoint.
        tracing::warn!("readiness: the database does not answer: {e}");
        return Err(ApiError::Unavailable(
            "not ready: the database does not answer".to_owned(),
        ));
    }
    let keep = state.http.min_free_space_bytes;
    match crate::service::blobs::free_bytes(state.blobs.root()) {
        Ok(free) if free < keep => {
            tracing::warn!("readiness: {free} bytes free, below the {keep} that must stay free");
            return Err(ApiError::Unavailable(format!(
                "not ready: the storage is (nearly) full, {free} bytes free of the {keep} that \
                 must stay free"
            )));
        }
        Ok(_) => {}
        Err(e) => {
            tracing::warn!("readiness: the free space cannot be read: {e}");
            return Err(ApiError::Unavailable(
                "not ready: the storage's free space cannot be read".to_owned(),
            ));
        }
    }
    Ok(Json(Health {
        status: "ready".to_owned(),
        version: crate::build_info::software_version(),
    }))
}
