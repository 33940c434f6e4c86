//! Campaigns: a site, the approximate head position, and the net they are evaluated on.

use super::extract::{ApiJson, ApiPath, ApiQuery, Caller, multiline_text_fault, text_fault};
use super::pagination::{Page, PageQuery, page_of};
use super::problem::{ApiError, ProblemLocation};
use super::responses;
use super::state::AppState;
use crate::geodesy::position::{Coordinate, GeodeticPosition};
use crate::service::auth::Role;
use crate::service::storage::{
    Campaign, CampaignNavigation, HeadPosition, NetSelection, StorageError,
};
use axum::Json;
use axum::extract::{FromRequest, Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use utoipa::ToSchema;
use uuid::Uuid;

#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateCampaign {
    /// Unique name, e.g. `Sedrun 2004` (not blank).
    #[schema(min_length = 1)]
    pub name: String,
    /// Where, e.g. `Sedrun shaft, Gotthard base tunnel` (not blank).
    #[schema(min_length = 1)]
    pub site: String,
    #[serde(default)]
    pub description: String,
    #[serde(deserialize_with = "crate::service::json_fields::object")]
    pub head_position: HeadPosition,
    /// `{"lineage": <id>}` to follow a lineage (re-evaluated on every revision) or
    /// `{"version": <id>}` to pin one version.
    #[schema(value_type = NetSelection)]
    pub net: NetChoice,
    /// The navigation settings (alignment window, ride limits); missing: the defaults.
    #[serde(default, deserialize_with = "crate::service::json_fields::object")]
    pub navigation: CampaignNavigation,
}

/// A change of a campaign: its navigation settings, replaced as a whole (fields left out
/// take their defaults, so `{"navigation": {}}` restores them).
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct UpdateCampaign {
    #[serde(deserialize_with = "crate::service::json_fields::object")]
    pub navigation: CampaignNavigation,
}

/// A campaign after a change, with the navigate jobs the change enqueued.
#[derive(Debug, Serialize, ToSchema)]
pub struct UpdatedCampaignView {
    #[serde(flatten)]
    pub campaign: Campaign,
    /// The navigation of the campaign's newest decoded recording with the new settings
    /// (which evaluates the campaign when it finishes, if it has a JSON protocol); empty
    /// when the settings did not change or no recording is decoded yet.
    pub navigate_job_ids: Vec<Uuid>,
}

/// The faults of navigation settings, located under `/navigation`.
fn navigation_faults(navigation: &CampaignNavigation) -> Vec<ProblemLocation> {
    navigation
        .faults()
        .into_iter()
        .map(|(pointer, message)| {
            ProblemLocation::at_pointer(message, format!("/navigation{pointer}"))
        })
        .collect()
}

/// The body's `net` as sent: read as an object with either key, so that one with both
/// (or neither) is refused naming them, instead of failing as unreadable JSON.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetChoice {
    lineage: Option<Uuid>,
    version: Option<Uuid>,
}

impl NetChoice {
    fn selection(&self) -> Result<NetSelection, ProblemLocation> {
        match (self.lineage, self.version) {
            (Some(lineage), None) => Ok(NetSelection::Lineage(lineage)),
            (None, Some(version)) => Ok(NetSelection::Version(version)),
            (Some(_), Some(_)) => Err(ProblemLocation::at_pointer(
                "give either `lineage` (follow it) or `version` (pin it), not both",
                "/net",
            )),
            (None, None) => Err(ProblemLocation::at_pointer(
                "needs `lineage` (follow it) or `version` (pin it)",
                "/net",
            )),
        }
    }
}

impl CreateCampaign {
    fn validate(&self) -> Result<(), ApiError> {
        let mut errors = Vec::new();
        if self.name.trim().is_empty() {
            errors.push(ProblemLocation::at_pointer("must not be empty", "/name"));
        }
        if self.site.trim().is_empty() {
            errors.push(ProblemLocation::at_pointer("must not be empty", "/site"));
        }
        for (pointer, fault) in [
            ("/name", text_fault(&self.name)),
            ("/site", text_fault(&self.site)),
            ("/description", multiline_text_fault(&self.description)),
        ] {
            if let Some(fault) = fault {
                errors.push(ProblemLocation::at_pointer(fault, pointer));
            }
        }
        // The one set of bounds, the navigation's: a campaign accepted here can be
        // navigated.
        let p = &self.head_position;
        for e in GeodeticPosition::check_deg(p.latitude_deg, p.longitude_deg, p.height_m) {
            let field = match e.coordinate {
                Coordinate::Latitude => "latitude_deg",
                Coordinate::Longitude => "longitude_deg",
                Coordinate::Height => "height_m",
            };
            errors.push(ProblemLocation::at_pointer(
                e.to_string(),
                format!("/head_position/{field}"),
            ));
        }
        if let Err(fault) = self.net.selection() {
            errors.push(fault);
        }
        errors.extend(navigation_faults(&self.navigation));
        if errors.is_empty() {
            Ok(())
        } else {
            Err(ApiError::unprocessable("the campaign is invalid", errors))
        }
    }
}

/// Create a campaign (surveyor).
#[utoipa::path(post, path = "/api/v1/campaigns", tag = "campaigns", request_body = CreateCampaign,
    security(("bearer" = [])),
    responses(
        (status = 201, description = "The new campaign; `Location` is its URL.", body = Campaign),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn create_campaign(
    State(state): State<AppState>,
    caller: Caller,
    request: Request,
) -> Result<Response, ApiError> {
    // The role before the body: a reader's request is refused without reading it.
    caller.require(Role::Surveyor)?;
    let ApiJson(request) = ApiJson::<CreateCampaign>::from_request(request, &state).await?;
    request.validate()?;
    let campaign = state
        .storage
        .insert_campaign(&Campaign {
            id: Uuid::now_v7(),
            name: request.name.trim().to_owned(),
            site: request.site.trim().to_owned(),
            description: request.description,
            head_position: request.head_position,
            net: request
                .net
                .selection()
                .map_err(|fault| ApiError::unprocessable("the campaign is invalid", vec![fault]))?,
            navigation: request.navigation,
            navigation_revision: 0,
            created_at: OffsetDateTime::now_utc(),
            created_by: caller.name,
            archived_at: None,
            archived_by: None,
        })
        .await
        .map_err(|e| match e {
            // A reference in the body, not the resource of the URL: 422 pointing at it.
            StorageError::NotFound { entity, id }
                if entity == "net lineage" || entity == "net version" =>
            {
                let key = if entity == "net lineage" {
                    "lineage"
                } else {
                    "version"
                };
                ApiError::unprocessable(
                    format!("the campaign names {entity} {id}, which does not exist"),
                    vec![ProblemLocation::at_pointer(
                        format!("no {entity} {id}"),
                        format!("/net/{key}"),
                    )],
                )
            }
            other => other.into(),
        })?;
    let location = format!("/api/v1/campaigns/{}", campaign.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(campaign),
    )
        .into_response())
}

/// List campaigns, oldest first, in pages.
#[utoipa::path(get, path = "/api/v1/campaigns", tag = "campaigns", security(("bearer" = [])),
    params(PageQuery),
    responses(
        (status = 200, description = "A page of campaigns, oldest first.", body = Vec<Campaign>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_campaigns(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(page): ApiQuery<PageQuery>,
) -> Result<Page<Campaign>, ApiError> {
    caller.require(Role::Reader)?;
    let all = state.storage.list_campaigns().await?;
    page_of(all, |c| c.id, &page, "/api/v1/campaigns")
}

/// Get a campaign.
#[utoipa::path(get, path = "/api/v1/campaigns/{id}", tag = "campaigns", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id")),
    responses(
        (status = 200, description = "The campaign.", body = Campaign),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_campaign(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<Campaign>, ApiError> {
    caller.require(Role::Reader)?;
    Ok(Json(state.storage.campaign(id).await?))
}

/// Archive a campaign (surveyor): it takes no new uploads, evaluations or navigation
/// settings (409) and is not re-evaluated when its net is revised; its record, files,
/// navigations and evaluations stay readable. Archiving it again changes nothing.
#[utoipa::path(delete, path = "/api/v1/campaigns/{id}", tag = "campaigns",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id")),
    responses(
        (status = 200, description = "The campaign, archived.", body = Campaign),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn archive_campaign(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<Campaign>, ApiError> {
    caller.require(Role::Surveyor)?;
    let archived = state
        .storage
        .archive_campaign(id, &caller.name, OffsetDateTime::now_utc())
        .await?;
    Ok(Json(archived))
}

/// Restore an archived campaign (surveyor): it takes uploads, evaluations and navigation
/// settings again, and the next net revision re-evaluates it. A net revision published
/// while it was archived is applied by its next evaluation. Restoring a campaign in use
/// changes nothing.
#[utoipa::path(post, path = "/api/v1/campaigns/{id}/restore", tag = "campaigns",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id")),
    responses(
        (status = 200, description = "The campaign, in use.", body = Campaign),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn restore_campaign(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<Campaign>, ApiError> {
    caller.require(Role::Surveyor)?;
    Ok(Json(state.storage.restore_campaign(id).await?))
}

/// Refuses a change to an archived campaign (409).
pub(super) fn ensure_active(campaign: &Campaign) -> Result<(), ApiError> {
    match (&campaign.archived_at, &campaign.archived_by) {
        (Some(at), by) => Err(ApiError::Conflict(format!(
            "campaign {} was archived{} at {}: it takes no new files, evaluations or settings",
            campaign.id,
            by.as_ref()
                .map(|b| format!(" by {b:?}"))
                .unwrap_or_default(),
            crate::service::time::rfc3339(*at)
        ))),
        (None, _) => Ok(()),
    }
}

/// Change a campaign's navigation settings (surveyor): the alignment window and the ride
/// limits, replaced as a whole. When they change, the campaign's newest decoded recording
/// is navigated again with them (a new navigation: the settings are part of its cache
/// key), and the campaign is evaluated with it when it has a JSON protocol; the same
/// settings again change nothing.
#[utoipa::path(patch, path = "/api/v1/campaigns/{id}", tag = "campaigns",
    request_body = UpdateCampaign,
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id")),
    responses(
        (status = 200, description = "The campaign as changed, with the navigate jobs the \
            change enqueued.", body = UpdatedCampaignView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn update_campaign(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
    request: Request,
) -> Result<Json<UpdatedCampaignView>, ApiError> {
    caller.require(Role::Surveyor)?;
    let ApiJson(request) = ApiJson::<UpdateCampaign>::from_request(request, &state).await?;
    let errors = navigation_faults(&request.navigation);
    if !errors.is_empty() {
        return Err(ApiError::unprocessable(
            "the navigation settings are invalid",
            errors,
        ));
    }
    let updated = state
        .storage
        .update_campaign_navigation(id, &request.navigation, &caller.name, &state.workflow)
        .await?;
    if !updated.navigate_job_ids.is_empty() {
        state.wake_workers.notify_waiters();
    }
    Ok(Json(UpdatedCampaignView {
        campaign: updated.campaign,
        navigate_job_ids: updated.navigate_job_ids,
    }))
}
