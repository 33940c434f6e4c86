//! Stored navigations: what the navigate job computed from an IMU recording, under its
//! cache key, as JSON (without the 1 Hz series unless asked) or as CSV tables.
//! An evaluation names its navigation in `provenance.navigation.navigation_id`.

use super::extract::{ApiPath, ApiQuery, Caller};
use super::problem::ApiError;
use super::representation::{csv_response, id_and_representation, serde_name};
use super::responses;
use super::state::AppState;
use crate::nav::NavigationSolution;
use crate::nav::segmentation::Stop;
use crate::service::auth::Role;
use crate::service::reports::{NavigationCsvTable, render_navigation};
use crate::service::storage::NavigationRecord;
use axum::Json;
use axum::extract::State;
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use utoipa::{IntoParams, ToSchema};
use uuid::Uuid;

/// A stored navigation.
#[derive(Debug, Serialize, ToSchema)]
pub struct NavigationView {
    pub id: Uuid,
    /// sha-256 over the recording's hash, the parameters and the software version.
    pub cache_key: String,
    /// The recording first navigated under this key.
    pub imu_file_id: Uuid,
    pub imu_sha256: String,
    /// The navigate job that computed it.
    pub job_id: Uuid,
    /// Head position, stop source and filter settings.
    #[schema(value_type = Object)]
    pub parameters: serde_json::Value,
    /// Crate version and git commit of the software that computed it.
    pub software_version: String,
    pub sample_count: u64,
    /// The stops the navigation used (from the protocol's windows, or detected).
    pub stops: Vec<Stop>,
    #[serde(with = "time::serde::rfc3339")]
    #[schema(value_type = String, format = DateTime)]
    pub created_at: OffsetDateTime,
    /// Alignment, stationary periods, travels, biases; `series` only with `series=true`.
    pub solution: NavigationSolution,
}

impl NavigationView {
    fn new(record: NavigationRecord, with_series: bool) -> Result<Self, ApiError> {
        let mut solution = record.solution;
        if !with_series {
            solution.series = Vec::new();
        }
        Ok(NavigationView {
            id: record.id,
            cache_key: record.cache_key,
            imu_file_id: record.imu_file_id,
            imu_sha256: record.imu_sha256,
            job_id: record.job_id,
            parameters: serde_json::to_value(&record.parameters).map_err(|e| {
                ApiError::Internal(anyhow::Error::new(e).context("navigation parameters"))
            })?,
            software_version: record.software_version,
            sample_count: record.sample_count,
            stops: record.stops,
            created_at: record.created_at,
            solution,
        })
    }
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct NavigationQuery {
    /// For CSV: which table (`travels` by default, `stationary`, `rides`, `series`).
    #[param(value_type = Option<NavigationCsvTable>)]
    pub table: Option<NavigationCsvTable>,
    /// For JSON: include the 1 Hz navigation series (large: one entry per second).
    pub series: Option<bool>,
}

/// Get a stored navigation as JSON, or a table of it as CSV with `Accept: text/csv` or the
/// path `/api/v1/navigations/{id}.csv`.
#[utoipa::path(get, path = "/api/v1/navigations/{id}", tag = "evaluations",
    security(("bearer" = [])),
    params(
        ("id" = String, Path, description = "Navigation id, optionally followed by `.csv`"),
        NavigationQuery,
    ),
    responses(
        (status = 200, description = "The navigation.", content(
            (NavigationView = "application/json"),
            (String = "text/csv"),
        )),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_navigation(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<String>,
    ApiQuery(query): ApiQuery<NavigationQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    caller.require(Role::Reader)?;
    let (id, csv) = id_and_representation(&id, &headers, "a navigation")?;
    let record = state.storage.navigation(id).await?;
    let mut response = if csv {
        let table = query.table.unwrap_or_default();
        let solution = record.solution;
        let body = tokio::task::spawn_blocking(move || render_navigation(table, &solution))
            .await
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("rendering CSV")))?
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("rendering CSV")))?;
        csv_response(body, &format!("navigation-{id}-{}.csv", serde_name(table)))
    } else {
        Json(NavigationView::new(record, query.series.unwrap_or(false))?).into_response()
    };
    response
        .headers_mut()
        .insert(header::VARY, HeaderValue::from_static("accept"));
    Ok(response)
}
