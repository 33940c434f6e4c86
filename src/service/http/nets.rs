//! Net versions and lineages. A version is immutable once created; a revision names the
//! version it supersedes (the newest of its lineage), and publishing it enqueues, in the
//! same transaction, a re-evaluation of every campaign that follows the lineage.

use super::extract::{
    ApiPath, ApiQuery, Caller, is_json, media_type, multiline_text_fault, parse_json, read_body,
    text_fault,
};
use super::pagination::{Page, PageQuery, page_of};
use super::problem::{ApiError, ProblemLocation};
use super::responses;
use super::state::AppState;
use crate::service::auth::Role;
use crate::service::documents::{net_of, sha256_hex};
use crate::service::storage::{
    NetLineage, NetPlacement, NetVersionRecord, NetVersionSummary, NewNetVersion, StorageError,
};
use crate::survey::net::NetIndex;
use crate::survey::{EvaluationError, Net, NetPoint};
use axum::Json;
use axum::extract::{Request, State};
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use utoipa::{IntoParams, ToSchema};
use uuid::Uuid;

/// A new net version as JSON. Exactly one of `lineage` (a new lineage) and `supersedes`
/// (a revision) is given.
#[derive(Debug, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CreateNetVersion {
    /// Name of the version, unique in its lineage, e.g. `August 2004`.
    pub name: String,
    /// Where the coordinates come from and what changed against the superseded version.
    #[serde(default)]
    pub description: String,
    /// For the first version of a new lineage: the lineage's name, e.g. `Sedrun project net`.
    pub lineage: Option<String>,
    /// For a revision: the id of the version it supersedes, the newest of its lineage.
    pub supersedes: Option<Uuid>,
    /// The points: id, E (Rechtswert) and N (Hochwert) in metres, optional height and
    /// standard deviations.
    pub points: Vec<NetPoint>,
}

/// The schema of a new version's JSON body: the first version of a new lineage or a
/// revision, never both. (The server reads the body as `CreateNetVersion`, so that a body
/// with both or neither is refused naming the two fields.)
#[derive(Deserialize, ToSchema)]
#[allow(dead_code)]
#[serde(untagged)]
pub enum NetVersionBody {
    FirstOfLineage(FirstNetVersion),
    Revision(NetRevision),
}

/// The first version of a new lineage.
#[derive(Deserialize, ToSchema)]
#[allow(dead_code)]
#[serde(deny_unknown_fields)]
pub struct FirstNetVersion {
    /// Name of the version, unique in its lineage, e.g. `April 2004`.
    #[schema(min_length = 1)]
    name: String,
    /// Where the coordinates come from.
    #[serde(default)]
    description: String,
    /// The new lineage's name, e.g. `Sedrun project net`.
    #[schema(min_length = 1)]
    lineage: String,
    #[schema(min_items = 1)]
    points: Vec<NetPoint>,
}

/// A revision of the newest version of a lineage.
#[derive(Deserialize, ToSchema)]
#[allow(dead_code)]
#[serde(deny_unknown_fields)]
pub struct NetRevision {
    /// Name of the version, unique in its lineage, e.g. `August 2004`.
    #[schema(min_length = 1)]
    name: String,
    /// What changed against the superseded version.
    #[serde(default)]
    description: String,
    /// The id of the version it supersedes, the newest of its lineage.
    supersedes: Uuid,
    #[schema(min_items = 1)]
    points: Vec<NetPoint>,
}

/// The query of a CSV net version: its name, and exactly one of `lineage` and
/// `supersedes` (the OpenAPI document says so with alternatives).
#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct NetCsvQuery {
    /// Name of the version.
    pub name: String,
    /// Description.
    pub description: Option<String>,
    /// Name of a new lineage (the first version of it).
    pub lineage: Option<String>,
    /// Id of the superseded version (a revision).
    pub supersedes: Option<Uuid>,
}

/// A net version with its points.
#[derive(Debug, Serialize, ToSchema)]
pub struct NetVersionView {
    #[serde(flatten)]
    pub summary: NetVersionSummary,
    pub points: Vec<NetPoint>,
    /// On creation of a revision: the re-evaluation jobs enqueued with it.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reevaluation_job_ids: Option<Vec<Uuid>>,
}

impl NetVersionView {
    fn of(record: &NetVersionRecord, jobs: Option<Vec<Uuid>>) -> Result<Self, ApiError> {
        let net = net_of(record)?;
        Ok(Self {
            summary: record.summary.clone(),
            points: net.points,
            reevaluation_job_ids: jobs,
        })
    }
}

/// Parses a CSV net, naming the line and column of what is wrong.
fn parse_points_csv(bytes: &[u8]) -> Result<Vec<NetPoint>, ApiError> {
    let mut reader = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .comment(Some(b'#'))
        .from_reader(bytes);
    let headers = reader.headers().map_err(|e| csv_error(&e, None))?.clone();
    let mut points = Vec::new();
    for record in reader.deserialize::<NetPoint>() {
        points.push(record.map_err(|e| csv_error(&e, Some(&headers)))?);
    }
    Ok(points)
}

fn csv_error(error: &csv::Error, headers: Option<&csv::StringRecord>) -> ApiError {
    let line = error.position().map(|p| p.line());
    let (column, field) = match error.kind() {
        csv::ErrorKind::Deserialize { err, .. } => {
            let column = err.field().map(|f| f + 1);
            let name = err
                .field()
                .and_then(|f| headers.and_then(|h| h.get(f as usize)))
                .map(str::to_owned);
            (column, name)
        }
        _ => (None, None),
    };
    let location = ProblemLocation {
        message: error.to_string(),
        pointer: field,
        line,
        column,
        ..ProblemLocation::default()
    };
    match error.kind() {
        csv::ErrorKind::Deserialize { .. } => ApiError::unprocessable(
            format!("the CSV net has a bad value: {error}"),
            vec![location],
        ),
        _ => ApiError::BadRequest {
            detail: format!("the body is not valid CSV: {error}"),
            errors: vec![location],
        },
    }
}

/// Turns the survey library's net check into a problem locating the point.
fn net_problem(error: EvaluationError, points: &[NetPoint]) -> ApiError {
    let pointer = match &error {
        EvaluationError::InvalidNetPoint { index, field, .. } => {
            Some(format!("/points/{index}/{field}"))
        }
        EvaluationError::DuplicatePoint { id } => points
            .iter()
            .enumerate()
            .filter(|(_, p)| &p.id == id)
            .nth(1)
            .map(|(i, _)| format!("/points/{i}/id")),
        _ => None,
    };
    let location = ProblemLocation {
        message: error.to_string(),
        pointer,
        ..ProblemLocation::default()
    };
    ApiError::unprocessable(format!("the net is invalid: {error}"), vec![location])
}

/// Publish a net version (net-admin): the first of a new lineage, or a revision.
///
/// The body is JSON ([`CreateNetVersion`]); a CSV table of points goes to
/// `POST /api/v1/nets/csv` with the name and placement in the query. A revision must
/// supersede the newest version of its lineage; every campaign following the lineage gets a
/// re-evaluation on the new version, enqueued in the same transaction.
#[utoipa::path(post, path = "/api/v1/nets", tag = "nets", security(("bearer" = [])),
    request_body(content((NetVersionBody = "application/json"))),
    responses(
        (status = 201, description = "The new version; `Location` is its URL.", body = NetVersionView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn create_net_version(
    State(state): State<AppState>,
    caller: Caller,
    request: Request,
) -> Result<Response, ApiError> {
    caller.require(Role::NetAdmin)?;
    match media_type(request.headers()).as_deref() {
        Some(m) if is_json(m) => {}
        Some("text/csv") => {
            return Err(ApiError::UnsupportedMediaType(
                "a CSV net goes to POST /api/v1/nets/csv, with name and lineage or supersedes \
                 in the query"
                    .to_owned(),
            ));
        }
        other => {
            return Err(ApiError::UnsupportedMediaType(format!(
                "a net version is JSON (application/json), not {}; a CSV net goes to \
                 POST /api/v1/nets/csv",
                other.unwrap_or("a body without Content-Type")
            )));
        }
    }
    let bytes = read_body(request.into_body(), state.http.max_json_body_bytes).await?;
    publish(&state, &caller, parse_json::<CreateNetVersion>(&bytes)?).await
}

/// Publish a net version from a CSV table of points (net-admin).
///
/// The columns are `id`, `e_m`, `n_m` and optionally `h_m`, `sd_e_m`, `sd_n_m`, `sd_h_m`,
/// `description`; the version's name and placement (exactly one of `lineage` and
/// `supersedes`) are in the query. Otherwise as `POST /api/v1/nets`.
#[utoipa::path(post, path = "/api/v1/nets/csv", tag = "nets", security(("bearer" = [])),
    params(NetCsvQuery),
    request_body(content((String = "text/csv"))),
    responses(
        (status = 201, description = "The new version; `Location` is its URL.", body = NetVersionView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn create_net_version_csv(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(query): ApiQuery<NetCsvQuery>,
    request: Request,
) -> Result<Response, ApiError> {
    caller.require(Role::NetAdmin)?;
    match media_type(request.headers()).as_deref() {
        Some("text/csv") => {}
        other => {
            return Err(ApiError::UnsupportedMediaType(format!(
                "this is the CSV form of a net version (text/csv), not {}; JSON goes to \
                 POST /api/v1/nets",
                other.unwrap_or("a body without Content-Type")
            )));
        }
    }
    let bytes = read_body(request.into_body(), state.http.max_json_body_bytes).await?;
    let body = CreateNetVersion {
        name: query.name,
        description: query.description.unwrap_or_default(),
        lineage: query.lineage,
        supersedes: query.supersedes,
        points: parse_points_csv(&bytes)?,
    };
    publish(&state, &caller, body).await
}

async fn publish(
    state: &AppState,
    caller: &Caller,
    request: CreateNetVersion,
) -> Result<Response, ApiError> {
    let name = request.name.trim().to_owned();
    if name.is_empty() {
        return Err(ApiError::unprocessable(
            "the net version needs a name",
            vec![ProblemLocation::at_pointer("must not be empty", "/name")],
        ));
    }
    let mut faults = Vec::new();
    for (pointer, fault) in [
        ("/name", text_fault(&name)),
        ("/lineage", request.lineage.as_deref().and_then(text_fault)),
        ("/description", multiline_text_fault(&request.description)),
    ] {
        if let Some(fault) = fault {
            faults.push(ProblemLocation::at_pointer(fault, pointer));
        }
    }
    for (index, point) in request.points.iter().enumerate() {
        if let Some(fault) = text_fault(&point.id) {
            faults.push(ProblemLocation::at_pointer(
                fault,
                format!("/points/{index}/id"),
            ));
        }
    }
    if !faults.is_empty() {
        return Err(ApiError::unprocessable(
            "the net version has names that cannot be shown faithfully",
            faults,
        ));
    }
    let placement = match (request.lineage, request.supersedes) {
        (Some(lineage), None) if !lineage.trim().is_empty() => NetPlacement::NewLineage {
            name: lineage.trim().to_owned(),
        },
        (None, Some(version_id)) => NetPlacement::Supersedes { version_id },
        _ => {
            return Err(ApiError::unprocessable(
                "give exactly one of lineage (the first version of a new lineage) and \
                 supersedes (a revision of the newest version of a lineage)",
                vec![
                    ProblemLocation::at_pointer("exactly one of these", "/lineage"),
                    ProblemLocation::at_pointer("exactly one of these", "/supersedes"),
                ],
            ));
        }
    };
    if request.points.is_empty() {
        return Err(ApiError::unprocessable(
            "a net version needs at least one point",
            vec![ProblemLocation::at_pointer("empty", "/points")],
        ));
    }
    let net = Net {
        id: String::new(),
        name: name.clone(),
        description: request.description.clone(),
        supersedes: None,
        points: request.points,
    };
    NetIndex::new(&net).map_err(|e| net_problem(e, &net.points))?;
    let points_json = serde_json::to_vec(&net.points).map_err(anyhow::Error::from)?;
    let version = NewNetVersion {
        id: Uuid::now_v7(),
        placement,
        name,
        description: request.description,
        points: serde_json::from_slice(&points_json).map_err(anyhow::Error::from)?,
        point_count: net.points.len() as i64,
        points_sha256: sha256_hex(&points_json),
        created_at: OffsetDateTime::now_utc(),
        created_by: caller.name.clone(),
    };
    let superseded = match &version.placement {
        NetPlacement::Supersedes { version_id } => Some(*version_id),
        NetPlacement::NewLineage { .. } => None,
    };
    let published = state
        .storage
        .publish_net_version(&version, &state.workflow)
        .await
        .map_err(|e| match (e, superseded) {
            // A reference in the body that names nothing: the request is unprocessable,
            // not the path unknown.
            (StorageError::NotFound { entity, id }, Some(superseded))
                if id == superseded.to_string() =>
            {
                ApiError::unprocessable(
                    format!("the revision supersedes {entity} {id}, which does not exist"),
                    vec![ProblemLocation::at_pointer(
                        format!("no {entity} {id}"),
                        "/supersedes",
                    )],
                )
            }
            (e, _) => ApiError::from(e),
        })?;
    if !published.reevaluation_job_ids.is_empty() {
        state.wake_workers.notify_waiters();
    }
    let view = NetVersionView::of(&published.version, Some(published.reevaluation_job_ids))?;
    let location = format!("/api/v1/nets/{}", view.summary.id);
    Ok((
        StatusCode::CREATED,
        [(header::LOCATION, location)],
        Json(view),
    )
        .into_response())
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct NetListQuery {
    /// Only the versions of this lineage, oldest first.
    pub lineage_id: Option<Uuid>,
    /// At most this many items (1 to 1000, default 100).
    #[param(minimum = 1, maximum = 1000)]
    pub limit: Option<i64>,
    /// Continue after this item: the `cursor` in the previous page's `Link: rel="next"`.
    pub cursor: Option<Uuid>,
}

/// List net versions (without their points), in pages.
#[utoipa::path(get, path = "/api/v1/nets", tag = "nets", security(("bearer" = [])),
    params(NetListQuery),
    responses(
        (status = 200, description = "A page of net versions by lineage and revision.", body = Vec<NetVersionSummary>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_net_versions(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(query): ApiQuery<NetListQuery>,
) -> Result<Page<NetVersionSummary>, ApiError> {
    caller.require(Role::Reader)?;
    let all = state.storage.list_net_versions(query.lineage_id).await?;
    let base = match query.lineage_id {
        Some(lineage) => format!("/api/v1/nets?lineage_id={lineage}"),
        None => "/api/v1/nets".to_owned(),
    };
    let page = PageQuery {
        limit: query.limit,
        cursor: query.cursor,
    };
    page_of(all, |v| v.id, &page, &base)
}

/// Get a net version with its points.
#[utoipa::path(get, path = "/api/v1/nets/{id}", tag = "nets", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Net version id")),
    responses(
        (status = 200, description = "The version and its points.", body = NetVersionView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_net_version(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<NetVersionView>, ApiError> {
    caller.require(Role::Reader)?;
    let record = state.storage.net_version(id).await?;
    Ok(Json(NetVersionView::of(&record, None)?))
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct BearingQuery {
    /// Station point id.
    pub from: String,
    /// Target point id.
    pub to: String,
}

/// The grid bearing between two points of a version.
#[derive(Debug, Serialize, ToSchema)]
pub struct BearingView {
    pub net_version_id: Uuid,
    pub net_version_name: String,
    pub from: String,
    pub to: String,
    /// t = atan2(ΔE, ΔN), clockwise from grid north, gon in [0, 400).
    pub bearing_gon: f64,
    /// Horizontal grid distance, metres.
    pub distance_m: f64,
}

/// The grid bearing and distance between two points of a net version.
#[utoipa::path(get, path = "/api/v1/nets/{id}/bearing", tag = "nets", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Net version id"), BearingQuery),
    responses(
        (status = 200, description = "Bearing and distance.", body = BearingView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn net_bearing(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
    ApiQuery(query): ApiQuery<BearingQuery>,
) -> Result<Json<BearingView>, ApiError> {
    caller.require(Role::Reader)?;
    let record = state.storage.net_version(id).await?;
    let net = net_of(&record)?;
    let index = NetIndex::new(&net)
        .map_err(|e| ApiError::Internal(anyhow::anyhow!("stored net {id} is invalid: {e}")))?;
    for (param, point) in [("from", &query.from), ("to", &query.to)] {
        if index.point(point, param).is_err() {
            return Err(ApiError::not_found(
                "point",
                format!(
                    "{point:?} (query parameter {param}) of net version {:?}",
                    net.name
                ),
            ));
        }
    }
    let (bearing, distance_m) = index
        .bearing(&query.from, &query.to, "from/to")
        .map_err(|e| ApiError::unprocessable(e.to_string(), Vec::new()))?;
    Ok(Json(BearingView {
        net_version_id: record.summary.id,
        net_version_name: record.summary.name,
        from: query.from,
        to: query.to,
        bearing_gon: bearing.gon(),
        distance_m,
    }))
}

/// List lineages with their newest version, in pages.
#[utoipa::path(get, path = "/api/v1/lineages", tag = "nets", security(("bearer" = [])),
    params(PageQuery),
    responses(
        (status = 200, description = "A page of lineages.", body = Vec<NetLineage>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_lineages(
    State(state): State<AppState>,
    caller: Caller,
    ApiQuery(page): ApiQuery<PageQuery>,
) -> Result<Page<NetLineage>, ApiError> {
    caller.require(Role::Reader)?;
    let all = state.storage.list_net_lineages().await?;
    page_of(all, |l| l.id, &page, "/api/v1/lineages")
}

/// A lineage and its chain of versions.
#[derive(Debug, Serialize, ToSchema)]
pub struct LineageView {
    #[serde(flatten)]
    pub lineage: NetLineage,
    /// The versions, oldest first; each supersedes the one before.
    pub versions: Vec<NetVersionSummary>,
}

/// Get a lineage with its versions.
#[utoipa::path(get, path = "/api/v1/lineages/{id}", tag = "nets", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Lineage id")),
    responses(
        (status = 200, description = "The lineage.", body = LineageView),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_lineage(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<LineageView>, ApiError> {
    caller.require(Role::Reader)?;
    let lineage = state.storage.net_lineage(id).await?;
    let versions = state.storage.list_net_versions(Some(id)).await?;
    Ok(Json(LineageView { lineage, versions }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_nets_parse_and_errors_name_line_and_column() {
        let csv = "id,e_m,n_m,h_m\n# a comment\nA,1.0,2.0,\nB,3.5,4.5,560.1\n";
        let points = parse_points_csv(csv.as_bytes()).unwrap();
        assert_eq!(points.len(), 2);
        assert_eq!(points[0].h_m, None);
        assert_eq!(points[1].h_m, Some(560.1));

        let bad = "id,e_m,n_m\nA,1.0,2.0\nB,x,4.5\n";
        let ApiError::Unprocessable { errors, .. } = parse_points_csv(bad.as_bytes()).unwrap_err()
        else {
            panic!("expected 422")
        };
        assert_eq!(errors[0].line, Some(3));
        assert_eq!(errors[0].column, Some(2));
        assert_eq!(errors[0].pointer.as_deref(), Some("e_m"));
    }

    #[test]
    fn duplicate_points_are_located() {
        let point = |id: &str| NetPoint {
            id: id.to_owned(),
            e_m: 1.0,
            n_m: 2.0,
            h_m: None,
            sd_e_m: None,
            sd_n_m: None,
            sd_h_m: None,
            description: None,
        };
        let points = vec![point("A"), point("B"), point("A")];
        let error = net_problem(EvaluationError::DuplicatePoint { id: "A".into() }, &points);
        let ApiError::Unprocessable { errors, .. } = error else {
            panic!()
        };
        assert_eq!(errors[0].pointer.as_deref(), Some("/points/2/id"));
    }
}
