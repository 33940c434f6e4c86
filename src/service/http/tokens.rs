//! Tokens: created, listed and revoked by admins.

use super::extract::{ApiJson, ApiPath, Caller, text_fault};
use super::problem::{ApiError, ProblemLocation};
use super::responses;
use super::state::AppState;
use crate::service::auth::{Role, issue_token};
use crate::service::storage::TokenRecord;
use crate::service::time::now_millis;
use axum::Json;
use axum::extract::{FromRequest, Request, State};
use axum::http::StatusCode;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;
use uuid::Uuid;

#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateToken {
    /// Who or what the token is for, e.g. `theodolite team 2` (not blank).
    #[schema(min_length = 1)]
    pub name: String,
    pub role: Role,
}

/// A new token. The secret is shown only here, once.
#[derive(Debug, Serialize, ToSchema)]
pub struct CreatedToken {
    /// The bearer secret: `Authorization: Bearer <token>`.
    pub token: String,
    #[serde(flatten)]
    pub record: TokenRecord,
}

/// Create a token (admin).
#[utoipa::path(post, path = "/api/v1/tokens", tag = "tokens", request_body = CreateToken,
    security(("bearer" = [])),
    responses(
        (status = 201, description = "The token, with its secret shown this once.", body = CreatedToken),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn create_token(
    State(state): State<AppState>,
    caller: Caller,
    request: Request,
) -> Result<(StatusCode, Json<CreatedToken>), ApiError> {
    // The role before the body: a non-admin's request is refused without reading it.
    caller.require(Role::Admin)?;
    let ApiJson(request) = ApiJson::<CreateToken>::from_request(request, &state).await?;
    // The checks of every name: a control character counts even where a trim would drop it.
    if let Some(fault) = text_fault(&request.name) {
        return Err(ApiError::unprocessable(
            format!("the token name {fault}"),
            vec![ProblemLocation::at_pointer(fault, "/name")],
        ));
    }
    let name = request.name.trim();
    if name.is_empty() {
        return Err(ApiError::unprocessable(
            "the token name must not be empty",
            vec![ProblemLocation::at_pointer("empty", "/name")],
        ));
    }
    let issued = issue_token(&state.storage, name, request.role, &caller.name).await?;
    Ok((
        StatusCode::CREATED,
        Json(CreatedToken {
            token: issued.secret,
            record: issued.record,
        }),
    ))
}

/// List tokens (admin). Secrets are never shown again.
#[utoipa::path(get, path = "/api/v1/tokens", tag = "tokens", security(("bearer" = [])),
    responses(
        (status = 200, description = "All tokens, oldest first.", body = Vec<TokenRecord>),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
    ))]
pub async fn list_tokens(
    State(state): State<AppState>,
    caller: Caller,
) -> Result<Json<Vec<TokenRecord>>, ApiError> {
    caller.require(Role::Admin)?;
    Ok(Json(state.storage.list_tokens().await?))
}

/// Revoke a token (admin). It stops working at once; the record stays.
#[utoipa::path(delete, path = "/api/v1/tokens/{id}", tag = "tokens", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Token id")),
    responses(
        (status = 200, description = "The revoked token.", body = TokenRecord),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn revoke_token(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<TokenRecord>, ApiError> {
    caller.require(Role::Admin)?;
    let revoked = state.storage.revoke_token(id, now_millis()).await?;
    state.tokens.clear();
    Ok(Json(revoked))
}
