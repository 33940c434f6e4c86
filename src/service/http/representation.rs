//! The CSV representation of a resource that is JSON by default: chosen by a `.csv` suffix
//! on its id in the path or by `Accept: text/csv`, and sent with its media type and a file
//! name.

use super::extract::prefers_csv;
use super::problem::{ApiError, ProblemLocation};
use axum::http::{HeaderMap, HeaderValue, header};
use axum::response::{IntoResponse, Response};
use uuid::Uuid;

/// The path parameter of a resource that can be had as CSV by a `.csv` suffix, for the
/// OpenAPI document only (the handler reads the segment with [`id_and_representation`]).
#[derive(utoipa::IntoParams)]
#[into_params(parameter_in = Path)]
#[allow(dead_code)] // Never built: it describes the parameter.
pub struct IdMaybeCsv {
    /// The id (a UUID), optionally followed by `.csv` for the CSV representation.
    #[param(
        pattern = "^[0-9a-fA-F]{8}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{4}-[0-9a-fA-F]{12}(\\.csv)?$"
    )]
    id: String,
}

/// The id in a path segment that may end in `.csv`, and whether CSV is wanted (by that
/// suffix or by the Accept header). `what` names the resource in the error.
pub fn id_and_representation(
    segment: &str,
    headers: &HeaderMap,
    what: &str,
) -> Result<(Uuid, bool), ApiError> {
    let (id_text, csv_path) = match segment.strip_suffix(".csv") {
        Some(stem) => (stem, true),
        None => (segment, false),
    };
    let id = Uuid::parse_str(id_text).map_err(|_| ApiError::BadRequest {
        detail: format!("{id_text:?} is not {what} id (a UUID, optionally with .csv)"),
        errors: vec![ProblemLocation::at_pointer("not a UUID", "id")],
    })?;
    Ok((id, csv_path || prefers_csv(headers)))
}

/// A CSV body (RFC 4180 with a header row) shown inline under `filename`.
pub fn csv_response(body: Vec<u8>, filename: &str) -> Response {
    let mut response = body.into_response();
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_static("text/csv; charset=utf-8; header=present"),
    );
    if let Ok(value) = HeaderValue::from_str(&format!("inline; filename=\"{filename}\"")) {
        headers.insert(header::CONTENT_DISPOSITION, value);
    }
    response
}

/// The name of a serde enum value, e.g. a table, for a file name.
pub fn serde_name(value: impl serde::Serialize) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_owned))
        .unwrap_or_default()
}
