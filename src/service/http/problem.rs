//! Errors over HTTP: one enum, [`ApiError`], each variant documented with the status it
//! maps to, rendered as RFC 9457 problem details (`application/problem+json`). Internal
//! errors are logged with an id and shown to the client only as that id. Storage errors
//! become client errors here, in one place.

use crate::service::auth::Role;
use crate::service::blobs::BlobError;
use crate::service::content::InspectError;
use crate::service::documents::{DocumentError, Fault, Location};
use crate::service::storage::StorageError;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::Serialize;
use utoipa::ToSchema;
use uuid::Uuid;

pub const PROBLEM_JSON: &str = "application/problem+json";

/// RFC 9457 problem details.
#[derive(Debug, Clone, Serialize, serde::Deserialize, ToSchema)]
pub struct Problem {
    /// A URI naming the kind of problem, `urn:bearing-transfer:problem:<kind>`.
    #[serde(rename = "type")]
    pub problem_type: String,
    /// Short summary of the kind of problem.
    pub title: String,
    /// The HTTP status code.
    pub status: u16,
    /// What went wrong in this request, and where.
    pub detail: String,
    /// Identifies this occurrence (for internal errors: the id under which it was logged).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub instance: Option<String>,
    /// The individual faults, each with its location.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ProblemLocation>,
}

/// One fault in a request and where it is. Only the fields that apply are present.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize, ToSchema)]
pub struct ProblemLocation {
    /// What is wrong.
    pub message: String,
    /// JSON pointer (RFC 6901) into the request body, or a parameter or field name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pointer: Option<String>,
    /// 1-based line in a text body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub line: Option<u64>,
    /// 1-based column in that line.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub column: Option<u64>,
    /// 0-based byte offset in a binary body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub byte_offset: Option<u64>,
    /// 0-based index of the record (row, point, reading) at fault.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub record_index: Option<u64>,
}

impl ProblemLocation {
    pub fn message(message: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            ..Self::default()
        }
    }

    pub fn at_pointer(message: impl Into<String>, pointer: impl Into<String>) -> Self {
        Self {
            message: message.into(),
            pointer: Some(pointer.into()),
            ..Self::default()
        }
    }
}

/// Everything a handler can fail with.
#[derive(Debug, thiserror::Error)]
pub enum ApiError {
    /// 400: the request is malformed (unparseable JSON or CSV, a bad query parameter).
    #[error("{detail}")]
    BadRequest {
        detail: String,
        errors: Vec<ProblemLocation>,
    },
    /// 401: no token, or an unknown or revoked one.
    #[error("{0}")]
    Unauthenticated(String),
    /// 403: the token's role does not allow this.
    #[error("this needs the {needed} role; the token has {have}")]
    Forbidden { needed: Role, have: Role },
    /// 404: the named resource does not exist.
    #[error("{what} {id} does not exist")]
    NotFound { what: String, id: String },
    /// 405: the path exists but not with this method.
    #[error("{0}")]
    MethodNotAllowed(String),
    /// 406: none of the accepted representations can be produced.
    #[error("{0}")]
    NotAcceptable(String),
    /// 409: the request contradicts the current state (a duplicate name, revising a
    /// superseded net version, cancelling a finished job).
    #[error("{0}")]
    Conflict(String),
    /// 413: the body is larger than the configured limit.
    #[error("the request body exceeds the limit of {limit_bytes} bytes")]
    PayloadTooLarge { limit_bytes: u64 },
    /// 416: a download's `Range` lies outside the file; `Content-Range` gives its length.
    #[error("the range lies outside the file's {size_bytes} bytes")]
    RangeNotSatisfiable { size_bytes: u64 },
    /// 408: the request (or an upload's body) did not arrive within its time.
    #[error("{0}")]
    RequestTimeout(String),
    /// 415: the body's media type is not one this endpoint takes.
    #[error("{0}")]
    UnsupportedMediaType(String),
    /// 422: well-formed but invalid (an unknown point, a value out of range, a protocol the
    /// net cannot evaluate, an idempotency key reused for a different request).
    #[error("{detail}")]
    Unprocessable {
        detail: String,
        errors: Vec<ProblemLocation>,
    },
    /// 429: too many failed authentications from this client address; `Retry-After` says
    /// when to try again.
    #[error("{detail}")]
    TooManyRequests {
        detail: String,
        retry_after_secs: u64,
    },
    /// 503: a dependency (the database) does not answer.
    #[error("{0}")]
    Unavailable(String),
    /// 507: the storage (database or blob store) is full; nothing was stored.
    #[error("{0}")]
    InsufficientStorage(String),
    /// 500: a bug or an environment failure. Logged with an id; the client sees only the id.
    #[error(transparent)]
    Internal(#[from] anyhow::Error),
}

impl ApiError {
    pub fn bad_request(detail: impl Into<String>) -> Self {
        ApiError::BadRequest {
            detail: detail.into(),
            errors: Vec::new(),
        }
    }

    pub fn unprocessable(detail: impl Into<String>, errors: Vec<ProblemLocation>) -> Self {
        ApiError::Unprocessable {
            detail: detail.into(),
            errors,
        }
    }

    pub fn not_found(what: impl Into<String>, id: impl ToString) -> Self {
        ApiError::NotFound {
            what: what.into(),
            id: id.to_string(),
        }
    }

    pub fn status(&self) -> StatusCode {
        match self {
            ApiError::BadRequest { .. } => StatusCode::BAD_REQUEST,
            ApiError::Unauthenticated(_) => StatusCode::UNAUTHORIZED,
            ApiError::Forbidden { .. } => StatusCode::FORBIDDEN,
            ApiError::NotFound { .. } => StatusCode::NOT_FOUND,
            ApiError::MethodNotAllowed(_) => StatusCode::METHOD_NOT_ALLOWED,
            ApiError::NotAcceptable(_) => StatusCode::NOT_ACCEPTABLE,
            ApiError::Conflict(_) => StatusCode::CONFLICT,
            ApiError::PayloadTooLarge { .. } => StatusCode::PAYLOAD_TOO_LARGE,
            ApiError::RequestTimeout(_) => StatusCode::REQUEST_TIMEOUT,
            ApiError::RangeNotSatisfiable { .. } => StatusCode::RANGE_NOT_SATISFIABLE,
            ApiError::UnsupportedMediaType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            ApiError::Unprocessable { .. } => StatusCode::UNPROCESSABLE_ENTITY,
            ApiError::TooManyRequests { .. } => StatusCode::TOO_MANY_REQUESTS,
            ApiError::Unavailable(_) => StatusCode::SERVICE_UNAVAILABLE,
            ApiError::InsufficientStorage(_) => StatusCode::INSUFFICIENT_STORAGE,
            ApiError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }

    fn kind(&self) -> &'static str {
        match self {
            ApiError::BadRequest { .. } => "bad-request",
            ApiError::Unauthenticated(_) => "unauthenticated",
            ApiError::Forbidden { .. } => "forbidden",
            ApiError::NotFound { .. } => "not-found",
            ApiError::MethodNotAllowed(_) => "method-not-allowed",
            ApiError::NotAcceptable(_) => "not-acceptable",
            ApiError::Conflict(_) => "conflict",
            ApiError::PayloadTooLarge { .. } => "payload-too-large",
            ApiError::RequestTimeout(_) => "request-timeout",
            ApiError::RangeNotSatisfiable { .. } => "range-not-satisfiable",
            ApiError::UnsupportedMediaType(_) => "unsupported-media-type",
            ApiError::Unprocessable { .. } => "unprocessable",
            ApiError::TooManyRequests { .. } => "too-many-requests",
            ApiError::Unavailable(_) => "unavailable",
            ApiError::InsufficientStorage(_) => "insufficient-storage",
            ApiError::Internal(_) => "internal",
        }
    }

    /// The problem document for this error. Internal errors are logged here.
    pub fn to_problem(&self) -> Problem {
        let status = self.status();
        let (detail, errors, instance) = match self {
            ApiError::Internal(error) => {
                let id = Uuid::now_v7();
                tracing::error!(error_id = %id, "internal error: {error:#}");
                (
                    format!("an internal error occurred; it was logged as {id}"),
                    Vec::new(),
                    Some(format!("urn:uuid:{id}")),
                )
            }
            ApiError::BadRequest { detail, errors }
            | ApiError::Unprocessable { detail, errors } => (detail.clone(), errors.clone(), None),
            other => (other.to_string(), Vec::new(), None),
        };
        Problem {
            problem_type: format!("urn:bearing-transfer:problem:{}", self.kind()),
            title: status.canonical_reason().unwrap_or("Error").to_owned(),
            status: status.as_u16(),
            detail,
            instance,
            errors,
        }
    }
}

impl IntoResponse for ApiError {
    fn into_response(self) -> Response {
        let problem = self.to_problem();
        let mut response = (
            self.status(),
            [(header::CONTENT_TYPE, HeaderValue::from_static(PROBLEM_JSON))],
            serde_json::to_vec(&problem).unwrap_or_default(),
        )
            .into_response();
        match &self {
            ApiError::Unauthenticated(_) => {
                response.headers_mut().insert(
                    header::WWW_AUTHENTICATE,
                    HeaderValue::from_static("Bearer realm=\"bearing-transfer\""),
                );
            }
            ApiError::TooManyRequests {
                retry_after_secs, ..
            } => {
                response
                    .headers_mut()
                    .insert(header::RETRY_AFTER, HeaderValue::from(*retry_after_secs));
            }
            ApiError::RangeNotSatisfiable { size_bytes } => {
                if let Ok(value) = HeaderValue::from_str(&format!("bytes */{size_bytes}")) {
                    response.headers_mut().insert(header::CONTENT_RANGE, value);
                }
            }
            _ => {}
        }
        response
    }
}

/// The detail of a 507.
const STORAGE_FULL: &str = "the service's storage is full: nothing was stored; try again \
    once space has been freed (/readyz says ready again)";

impl From<StorageError> for ApiError {
    fn from(error: StorageError) -> Self {
        if error.is_storage_full() {
            tracing::error!("storage full: {error}");
            return ApiError::InsufficientStorage(STORAGE_FULL.to_owned());
        }
        match error {
            StorageError::NotFound { entity, id } => ApiError::NotFound {
                what: entity.to_owned(),
                id,
            },
            StorageError::Conflict(message) => ApiError::Conflict(message),
            // The stored key is derived from the client's (scoped to its token); neither is
            // repeated here.
            StorageError::IdempotencyMismatch { .. } => ApiError::unprocessable(
                "this Idempotency-Key was already used for a different request; use a new key \
                 for a new request",
                vec![ProblemLocation::at_pointer(
                    "reused for a different request",
                    "Idempotency-Key",
                )],
            ),
            other => ApiError::Internal(other.into()),
        }
    }
}

/// The one conversion of a document's fault into a problem: malformed text is 400, an
/// unusable document or parameters that do not fit it 422, each with its locations.
impl From<DocumentError> for ApiError {
    fn from(error: DocumentError) -> Self {
        let errors = error
            .locations
            .into_iter()
            .map(ProblemLocation::from)
            .collect();
        match error.fault {
            Fault::Malformed => ApiError::BadRequest {
                detail: error.detail,
                errors,
            },
            // Well-formed labels that the uploaded document cannot take (GSI labels on a
            // JSON protocol, a GSI file without them): the request is unprocessable.
            Fault::Invalid | Fault::Parameters => ApiError::Unprocessable {
                detail: error.detail,
                errors,
            },
        }
    }
}

impl From<Location> for ProblemLocation {
    fn from(l: Location) -> Self {
        ProblemLocation {
            message: l.message,
            pointer: l.pointer,
            line: l.line,
            column: l.column,
            byte_offset: l.byte_offset,
            record_index: l.record_index,
        }
    }
}

impl From<InspectError> for ApiError {
    fn from(error: InspectError) -> Self {
        match error {
            InspectError::Document(e) => e.into(),
            InspectError::Storage(e) => e.into(),
            InspectError::Io(e) => ApiError::Internal(e),
        }
    }
}

impl From<BlobError> for ApiError {
    fn from(error: BlobError) -> Self {
        match error {
            BlobError::TooLarge { limit_bytes } => ApiError::PayloadTooLarge { limit_bytes },
            e if e.is_disk_full() => {
                tracing::error!("storage full: {e}");
                ApiError::InsufficientStorage(STORAGE_FULL.to_owned())
            }
            BlobError::Io(e) => ApiError::Internal(anyhow::Error::new(e).context("blob store")),
            e @ (BlobError::ObjectStore { .. } | BlobError::Config(_)) => {
                ApiError::Internal(anyhow::Error::new(e))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn internal_errors_are_not_shown() {
        let problem =
            ApiError::Internal(anyhow::anyhow!("password=hunter2 in /etc/secret")).to_problem();
        assert_eq!(problem.status, 500);
        assert!(!problem.detail.contains("hunter2"));
        assert!(problem.instance.unwrap().starts_with("urn:uuid:"));
    }

    #[test]
    fn storage_errors_map_to_client_errors() {
        let e: ApiError = StorageError::not_found("campaign", "42").into();
        assert_eq!(e.status(), StatusCode::NOT_FOUND);
        assert_eq!(e.to_problem().detail, "campaign 42 does not exist");
        let e: ApiError = StorageError::Conflict("taken".into()).into();
        assert_eq!(e.status(), StatusCode::CONFLICT);
        let e: ApiError = StorageError::IdempotencyMismatch {
            key: "token:0191:client-key".into(),
        }
        .into();
        assert_eq!(e.status(), StatusCode::UNPROCESSABLE_ENTITY);
        assert!(!e.to_problem().detail.contains("token:"), "{e}");
    }

    #[test]
    fn a_full_disk_is_507_and_says_so() {
        let full = std::io::Error::from(std::io::ErrorKind::StorageFull);
        let e: ApiError = BlobError::Io(full).into();
        assert_eq!(e.status(), StatusCode::INSUFFICIENT_STORAGE);
        assert!(e.to_problem().detail.contains("storage is full"));
        let other = std::io::Error::from(std::io::ErrorKind::PermissionDenied);
        let e: ApiError = BlobError::Io(other).into();
        assert_eq!(e.status(), StatusCode::INTERNAL_SERVER_ERROR);
    }

    #[test]
    fn problems_serialise_per_rfc_9457() {
        let problem = ApiError::Forbidden {
            needed: Role::NetAdmin,
            have: Role::Surveyor,
        }
        .to_problem();
        let json = serde_json::to_value(&problem).unwrap();
        assert_eq!(json["type"], "urn:bearing-transfer:problem:forbidden");
        assert_eq!(json["title"], "Forbidden");
        assert_eq!(json["status"], 403);
        assert_eq!(
            json["detail"],
            "this needs the net-admin role; the token has surveyor"
        );
        assert!(json.get("errors").is_none());
    }
}
