//! Jobs: state, attempts, progress and error; cancellation.

use super::extract::{ApiPath, ApiQuery, Caller};
use super::pagination::{Page, checked_limit, next_url, unknown_cursor};
use super::problem::ApiError;
use super::responses;
use super::state::AppState;
use crate::service::auth::Role;
use crate::service::jobs::JobState;
use crate::service::storage::{Job, JobFilter, StorageError};
use crate::service::time::now_millis;
use axum::Json;
use axum::extract::State;
use serde::Deserialize;
use utoipa::IntoParams;
use uuid::Uuid;

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct JobQuery {
    /// Only the jobs of this campaign.
    pub campaign_id: Option<Uuid>,
    /// Only jobs in this state.
    pub state: Option<JobState>,
    /// At most this many, newest first (1 to 1000, default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Continue after this job: the `cursor` in the previous page's `Link: rel="next"`.
    pub cursor: Option<Uuid>,
}

/// List jobs of all campaigns (or of one), newest first, in pages.
#[utoipa::path(get, path = "/api/v1/jobs", tag = "jobs", security(("bearer" = [])),
    params(JobQuery),
    responses(
        (status = 200, description = "A page of jobs, newest first.", body = Vec<Job>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_jobs(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(query): ApiQuery<JobQuery>,
) -> Result<Page<Job>, ApiError> {
    caller.require(Role::Reader)?;
    let limit = checked_limit(query.limit)?;
    if let Some(cursor) = query.cursor {
        match state.storage.job(cursor).await {
            Err(StorageError::NotFound { .. }) => return Err(unknown_cursor(cursor)),
            other => {
                other?;
            }
        }
    }
    // One more than the page, to know whether another follows.
    let filter = JobFilter {
        campaign_id: query.campaign_id,
        state: query.state,
        limit: limit + 1,
        after: query.cursor,
    };
    let mut items = state.storage.list_jobs(&filter).await?;
    let more = items.len() > usize::try_from(limit).unwrap_or(usize::MAX);
    items.truncate(usize::try_from(limit).unwrap_or(usize::MAX));
    let mut base = "/api/v1/jobs".to_owned();
    let mut separator = '?';
    if let Some(campaign) = query.campaign_id {
        base.push_str(&format!("{separator}campaign_id={campaign}"));
        separator = '&';
    }
    if let Some(job_state) = query.state {
        base.push_str(&format!("{separator}state={}", job_state.as_str()));
    }
    let next = more
        .then(|| items.last().map(|last| next_url(&base, limit, last.id)))
        .flatten();
    Ok(Page { items, next })
}

/// Get a job.
#[utoipa::path(get, path = "/api/v1/jobs/{id}", tag = "jobs", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Job id")),
    responses(
        (status = 200, description = "The job.", body = Job),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_job(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<Job>, ApiError> {
    caller.require(Role::Reader)?;
    Ok(Json(state.storage.job(id).await?))
}

/// Cancel a job (surveyor): a queued job is cancelled at once; a running one is asked to
/// stop and is cancelled by its worker at the next heartbeat.
#[utoipa::path(post, path = "/api/v1/jobs/{id}/cancel", tag = "jobs", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Job id")),
    responses(
        (status = 200, description = "The job, cancelled or with `cancel_requested`.", body = Job),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
        (status = 409, response = responses::Conflict),
    ))]
pub async fn cancel_job(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<Job>, ApiError> {
    caller.require(Role::Surveyor)?;
    Ok(Json(state.storage.cancel_job(id, now_millis()).await?))
}
