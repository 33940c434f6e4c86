//! Evaluations: triggered as jobs, listed per campaign, served as JSON or CSV.

use super::conditional::{not_modified_by_accept, tagged_by_accept};
use super::extract::{ApiPath, ApiQuery, Caller, is_json, media_type, parse_json, read_body};
use super::problem::{ApiError, ProblemLocation};
use super::representation::{csv_response, id_and_representation, serde_name};
use super::responses;
use super::state::AppState;
use crate::pipeline::assembly::ProtocolAssembly;
use crate::pipeline::navigation_report::EvaluationNavigationReport;
use crate::service::auth::Role;
use crate::service::documents::sha256_hex;
use crate::service::reports::{CsvTable, EvaluationChanges, render};
use crate::service::storage::{
    CampaignId, EvaluationRecord, FileFormat, FileKind, Job, NavigationId, Provenance, Stored,
};
use crate::service::workflow::{self, EvaluationRequest, RequestError, Requester};
use crate::survey::{Evaluation, EvaluationError, EvaluationParams};
use axum::Json;
use axum::extract::{Request, State};
use axum::http::{HeaderMap, StatusCode, header};
use axum::response::{IntoResponse, Response};
use serde::{Deserialize, Serialize};
use time::OffsetDateTime;
use utoipa::{IntoParams, ToSchema};
use uuid::Uuid;

/// What to evaluate. Every field is optional: by default the campaign's newest JSON
/// protocol; as heading input the newest of its attitude tables and navigated IMU
/// recordings (the protocol's own heading changes without either); for every set
/// measurement id its newest GSI file; and the default parameters (the seed's values).
#[derive(Debug, Default, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct TriggerEvaluation {
    /// A JSON protocol file of the campaign.
    pub protocol_file_id: Option<Uuid>,
    /// GSI protocol files of the campaign, each adding one set measurement.
    pub set_measurement_file_ids: Option<Vec<Uuid>>,
    /// An attitude-table file of the campaign giving the headings.
    pub attitude_file_id: Option<Uuid>,
    /// A stored navigation of one of the campaign's IMU recordings giving the heading
    /// changes per travel (see the provenance of an evaluation that used one). Not together
    /// with `attitude_file_id`.
    pub navigation_id: Option<Uuid>,
    /// Evaluation parameters; omitted fields take their defaults.
    pub parameters: Option<EvaluationParams>,
}

/// Longest accepted `Idempotency-Key`.
const MAX_IDEMPOTENCY_KEY: usize = 200;

fn idempotency_key(headers: &HeaderMap) -> Result<Option<String>, ApiError> {
    let Some(value) = headers.get("idempotency-key") else {
        return Ok(None);
    };
    let key = value.to_str().ok().map(str::trim).filter(|k| {
        !k.is_empty() && k.len() <= MAX_IDEMPOTENCY_KEY && k.chars().all(|c| c.is_ascii_graphic())
    });
    key.map(|k| Some(k.to_owned()))
        .ok_or_else(|| ApiError::BadRequest {
            detail: format!(
                "Idempotency-Key must be 1 to {MAX_IDEMPOTENCY_KEY} visible ASCII characters"
            ),
            errors: vec![ProblemLocation::at_pointer("invalid", "Idempotency-Key")],
        })
}

fn parameter_problem(error: EvaluationError) -> ApiError {
    let pointer = match &error {
        EvaluationError::InvalidParameter { field, .. } => {
            Some(format!("/parameters/{}", field.replace('.', "/")))
        }
        _ => None,
    };
    ApiError::unprocessable(
        format!("the evaluation parameters are invalid: {error}"),
        vec![ProblemLocation {
            message: error.to_string(),
            pointer,
            ..ProblemLocation::default()
        }],
    )
}

/// The id of a stored navigation of one of the campaign's IMU recordings (the same bytes
/// uploaded to the campaign count: the navigation is a function of them), or a 422.
async fn navigation_of_campaign(
    state: &AppState,
    campaign_id: CampaignId,
    id: NavigationId,
) -> Result<Uuid, ApiError> {
    let NavigationId(id) = id;
    let wrong = |why: String| {
        ApiError::unprocessable(
            why,
            vec![ProblemLocation::at_pointer(
                "wrong navigation",
                "/navigation_id",
            )],
        )
    };
    let navigation = match state.storage.navigation(id).await {
        Ok(navigation) => navigation,
        Err(crate::service::storage::StorageError::NotFound { .. }) => {
            return Err(wrong(format!("navigation {id} does not exist")));
        }
        Err(e) => return Err(e.into()),
    };
    let files = state.storage.list_files(Some(campaign_id.0)).await?;
    if files
        .iter()
        .any(|f| f.kind == FileKind::Imu && f.sha256 == navigation.imu_sha256)
    {
        Ok(id)
    } else {
        Err(wrong(format!(
            "navigation {id} is of a recording (sha-256 {}) that campaign {campaign_id} does \
             not have",
            navigation.imu_sha256
        )))
    }
}

/// Evaluate a campaign (surveyor): enqueues an evaluate job on the campaign's current net
/// version (its pinned version, or the newest of its lineage).
///
/// With an `Idempotency-Key` header, repeating the request returns the job the first one
/// enqueued (200) instead of enqueueing another.
#[utoipa::path(post, path = "/api/v1/campaigns/{id}/evaluations", tag = "evaluations",
    security(("bearer" = [])),
    params(
        ("id" = Uuid, Path, description = "Campaign id"),
        ("Idempotency-Key" = Option<String>, Header, min_length = 1, max_length = 200, pattern = "^[!-~]+$", description = "Makes the request safe to repeat: 1 to 200 visible ASCII characters."),
    ),
    request_body(content = Option<TriggerEvaluation>, content_type = "application/json",
        description = "Optional; an empty body takes every default."),
    responses(
        (status = 202, description = "Enqueued; `Location` is the job's URL.", body = Job),
        (status = 200, description = "The job enqueued earlier with the same Idempotency-Key.", body = Job),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn trigger_evaluation(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(campaign_id): ApiPath<Uuid>,
    request: Request,
) -> Result<Response, ApiError> {
    caller.require(Role::Surveyor)?;
    let key = idempotency_key(request.headers())?;
    let media = media_type(request.headers());
    let bytes = read_body(request.into_body(), state.http.max_json_body_bytes).await?;
    let trigger: TriggerEvaluation = if bytes.iter().all(u8::is_ascii_whitespace) {
        TriggerEvaluation::default()
    } else {
        match media.as_deref() {
            Some(m) if is_json(m) => parse_json(&bytes)?,
            other => {
                return Err(ApiError::UnsupportedMediaType(format!(
                    "the body must be JSON (Content-Type: application/json), not {}",
                    other.unwrap_or("a body without Content-Type")
                )));
            }
        }
    };

    // What the campaign holds (a 404 without the campaign), for the workflow's defaults.
    super::campaigns::ensure_active(&state.storage.campaign(campaign_id).await?)?;
    let facts = state.storage.campaign_facts(campaign_id).await?;
    let file_of_kind =
        |id: Uuid, kind: FileKind, formats: &'static [FileFormat], pointer: String| {
            let storage = state.storage.clone();
            async move {
                let file = match storage.file(id).await {
                    Ok(file) => file,
                    Err(crate::service::storage::StorageError::NotFound { .. }) => {
                        return Err(ApiError::unprocessable(
                            format!("file {id} does not exist"),
                            vec![ProblemLocation::at_pointer("no such file", pointer)],
                        ));
                    }
                    Err(e) => return Err(e.into()),
                };
                let format_fits = formats.is_empty()
                    || file.detected_format.is_some_and(|f| formats.contains(&f));
                if file.campaign_id != campaign_id || file.kind != kind || !format_fits {
                    let formats = if formats.is_empty() {
                        String::new()
                    } else {
                        let names: Vec<&str> = formats.iter().map(|f| f.name()).collect();
                        format!(" ({})", names.join(" or "))
                    };
                    return Err(ApiError::unprocessable(
                        format!(
                            "file {id} is not a {} file{formats} of campaign {campaign_id}",
                            kind.as_str()
                        ),
                        vec![ProblemLocation::at_pointer("wrong file", pointer)],
                    ));
                }
                if let (Some(at), Some(by)) = (file.retired_at, &file.retired_by) {
                    return Err(ApiError::unprocessable(
                        format!(
                            "file {id} was retired by {by:?} at {}; upload it again to use it",
                            crate::service::time::rfc3339(at)
                        ),
                        vec![ProblemLocation::at_pointer("retired file", pointer)],
                    ));
                }
                Ok(file)
            }
        };
    let protocol_file_id = match trigger.protocol_file_id {
        Some(id) => Some(
            file_of_kind(
                id,
                FileKind::Protocol,
                &[FileFormat::ProtocolJson, FileFormat::SetupJson],
                "/protocol_file_id".into(),
            )
            .await?
            .id,
        ),
        None => None,
    };
    // Refused before the other checks, as a conflict with the campaign's state.
    if protocol_file_id.is_none() && workflow::inputs::newest_protocol_document(&facts).is_none() {
        return Err(ApiError::Conflict(
            RequestError::NoProtocol { campaign_id }.to_string(),
        ));
    }
    if trigger.navigation_id.is_some() && trigger.attitude_file_id.is_some() {
        return Err(ApiError::unprocessable(
            "give attitude_file_id or navigation_id, not both: each is a heading input",
            vec![ProblemLocation::at_pointer(
                "excludes attitude_file_id",
                "/navigation_id",
            )],
        ));
    }
    let attitude_file_id = match trigger.attitude_file_id {
        Some(id) => Some(
            file_of_kind(id, FileKind::Attitude, &[], "/attitude_file_id".into())
                .await?
                .id,
        ),
        None => None,
    };
    let navigation_id = match trigger.navigation_id {
        Some(id) => {
            Some(navigation_of_campaign(&state, CampaignId(campaign_id), NavigationId(id)).await?)
        }
        None => None,
    };
    let set_measurement_file_ids = match &trigger.set_measurement_file_ids {
        Some(ids) => {
            let mut checked = Vec::with_capacity(ids.len());
            for (i, &id) in ids.iter().enumerate() {
                let pointer = format!("/set_measurement_file_ids/{i}");
                checked.push(
                    file_of_kind(
                        id,
                        FileKind::Protocol,
                        &[FileFormat::Gsi8, FileFormat::Gsi16],
                        pointer,
                    )
                    .await?
                    .id,
                );
            }
            Some(checked)
        }
        None => None,
    };
    let parameters = trigger.parameters.clone().unwrap_or_default();
    parameters.validate().map_err(parameter_problem)?;

    let request = EvaluationRequest {
        protocol_file_id,
        attitude_file_id,
        navigation_id,
        set_measurement_file_ids,
        parameters,
    };
    let key = key.map(|key| {
        let request_sha256 = sha256_hex(
            serde_json::to_string(&(campaign_id, &trigger))
                .unwrap_or_default()
                .as_bytes(),
        );
        (key, request_sha256)
    });
    let requester = Requester {
        token_id: caller.token_id,
        name: &caller.name,
    };
    let job = state
        .workflow
        .requested_evaluation(
            &facts,
            &request,
            requester,
            key.as_ref().map(|(k, sha)| (k.as_str(), sha.clone())),
        )
        .map_err(|e| match e {
            RequestError::NoProtocol { .. } => ApiError::Conflict(e.to_string()),
            RequestError::Storage(e) => e.into(),
        })?;
    let enqueued = state.storage.enqueue_job(&job).await?;
    if enqueued.created {
        state.wake_workers.notify_waiters();
    }
    let status = if enqueued.created {
        StatusCode::ACCEPTED
    } else {
        StatusCode::OK
    };
    let location = format!("/api/v1/jobs/{}", enqueued.job.id);
    Ok((status, [(header::LOCATION, location)], Json(enqueued.job)).into_response())
}

/// An evaluation without its result, for lists.
#[derive(Debug, Serialize, ToSchema)]
pub struct EvaluationSummary {
    pub id: Uuid,
    pub campaign_id: Uuid,
    pub job_id: Uuid,
    /// 1, 2, … within the campaign.
    pub sequence: i64,
    #[serde(with = "time::serde::rfc3339")]
    pub created_at: OffsetDateTime,
    /// The newer evaluation that supersedes this one, if any.
    pub superseded_by_id: Option<Uuid>,
    pub provenance: Provenance,
    /// Mean deviation of t_u from the net over the screened runs, mgon.
    pub screened_mean_deviation_mgon: Option<f64>,
    /// The change against the superseded evaluation.
    #[schema(value_type = Option<EvaluationChanges>)]
    pub changes: Option<Stored<EvaluationChanges>>,
}

impl From<&EvaluationRecord> for EvaluationSummary {
    fn from(e: &EvaluationRecord) -> Self {
        Self {
            id: e.id,
            campaign_id: e.campaign_id,
            job_id: e.job_id,
            sequence: e.sequence,
            created_at: e.created_at,
            superseded_by_id: e.superseded_by_id,
            provenance: e.provenance.clone(),
            // None, too, for a result stored in a shape this version does not read.
            screened_mean_deviation_mgon: e
                .result
                .read()
                .and_then(|r| r.screened.mean_deviation_mgon),
            changes: e.changes.clone(),
        }
    }
}

/// An evaluation with its provenance, its change against the one it supersedes, and the
/// result.
#[derive(Debug, Serialize, ToSchema)]
pub struct EvaluationView {
    #[serde(flatten)]
    pub summary: EvaluationSummary,
    /// The survey library's evaluation result (units in the field names).
    #[schema(value_type = Evaluation)]
    pub result: Stored<Evaluation>,
    /// With a navigation's heading changes: the ZUPT test of every stop, the rides with
    /// their runs, the position transfer head → foot; `null` otherwise.
    #[schema(value_type = Option<EvaluationNavigationReport>)]
    pub navigation_report: Option<Stored<EvaluationNavigationReport>>,
}

/// List a campaign's evaluations, oldest first, in pages.
#[utoipa::path(get, path = "/api/v1/campaigns/{id}/evaluations", tag = "evaluations",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id"), super::pagination::PageQuery),
    responses(
        (status = 200, description = "A page of the evaluations without their results.", body = Vec<EvaluationSummary>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_evaluations(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(campaign_id): ApiPath<Uuid>,
    ApiQuery(page): ApiQuery<super::pagination::PageQuery>,
) -> Result<super::pagination::Page<EvaluationSummary>, ApiError> {
    caller.require(Role::Reader)?;
    state.storage.campaign(campaign_id).await?;
    let evaluations = state.storage.list_evaluations(campaign_id).await?;
    super::pagination::page_of(
        evaluations.iter().map(EvaluationSummary::from).collect(),
        |e| e.id,
        &page,
        &format!("/api/v1/campaigns/{campaign_id}/evaluations"),
    )
}

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct EvaluationQuery {
    /// For CSV: which table (`summary` by default, `runs`, `changes`, `provenance`, and
    /// from a navigation `stops`, `rides`, `position_transfer`).
    #[param(value_type = Option<CsvTable>)]
    pub table: Option<CsvTable>,
}

/// Get an evaluation as JSON, or as CSV with `Accept: text/csv` or the path
/// `/api/v1/evaluations/{id}.csv`.
#[utoipa::path(get, path = "/api/v1/evaluations/{id}", tag = "evaluations",
    security(("bearer" = [])),
    params(
        super::representation::IdMaybeCsv,
        EvaluationQuery,
        ("If-None-Match" = Option<String>, Header, description = "The ETag of a copy the client holds."),
    ),
    responses(
        (status = 200, description = "The evaluation, with an `ETag`.", content(
            (EvaluationView = "application/json"),
            (String = "text/csv"),
        )),
        (status = 304, description = "The copy named by If-None-Match is current."),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_evaluation(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<String>,
    ApiQuery(query): ApiQuery<EvaluationQuery>,
    headers: HeaderMap,
) -> Result<Response, ApiError> {
    caller.require(Role::Reader)?;
    let (id, csv) = id_and_representation(&id, &headers, "an evaluation")?;
    let record = state.storage.evaluation(id).await?;
    // Fixed once computed, but for the evaluation that supersedes it one day; the
    // representation and the software that renders it are part of the tag.
    let etag = format!(
        "\"{id}-{}-{}-{}\"",
        record
            .superseded_by_id
            .map_or_else(|| "current".to_owned(), |s| s.to_string()),
        if csv {
            format!("csv-{}", serde_name(query.table.unwrap_or_default()))
        } else {
            "json".to_owned()
        },
        crate::build_info::software_version()
    );
    if let Some(response) = not_modified_by_accept(&headers, &etag) {
        return Ok(response);
    }
    if csv {
        let result = record.result.require().map_err(|e| {
            ApiError::Internal(anyhow::anyhow!("stored evaluation {id} is unreadable: {e}"))
        })?;
        let changes = record
            .changes
            .as_ref()
            .map(Stored::require)
            .transpose()
            .map_err(|e| ApiError::Internal(anyhow::anyhow!("stored changes of {id}: {e}")))?;
        let navigation = navigation_report_of(&record)?;
        let table = query.table.unwrap_or_default();
        let body = render(table, result, &record.provenance, changes, navigation)
            .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("rendering CSV")))?;
        let response = csv_response(body, &format!("evaluation-{id}-{}.csv", serde_name(table)));
        return Ok(tagged_by_accept(response, &etag));
    }
    let response = Json(EvaluationView {
        summary: EvaluationSummary::from(&record),
        result: record.result,
        navigation_report: record.navigation_report,
    })
    .into_response();
    Ok(tagged_by_accept(response, &etag))
}

/// Get the protocol an evaluation assembled from the campaign's set-up and GSI session
/// files: the protocol as the evaluation used it, the recording's stops and runs, and
/// where every set of every session file went (file, lines, time, stop). 404 for an
/// evaluation of a written protocol, whose protocol is its file.
#[utoipa::path(get, path = "/api/v1/evaluations/{id}/assembly", tag = "evaluations",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Evaluation id")),
    responses(
        (status = 200, description = "The assembled protocol and its assignments.", body = ProtocolAssembly),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_evaluation_assembly(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Response, ApiError> {
    caller.require(Role::Reader)?;
    let record = state.storage.evaluation(id).await?;
    match navigation_report_of(&record)?.and_then(|r| r.assembly.as_deref()) {
        Some(assembly) => Ok(Json(assembly).into_response()),
        // A written protocol is its file (`/api/v1/files/{id}/content`).
        None => Err(ApiError::not_found("assembled protocol of evaluation", id)),
    }
}

/// An evaluation's navigation report, if it has one; one stored in a shape this version
/// does not read is the server's fault (500), named.
fn navigation_report_of(
    record: &EvaluationRecord,
) -> Result<Option<&EvaluationNavigationReport>, ApiError> {
    record
        .navigation_report
        .as_ref()
        .map(Stored::require)
        .transpose()
        .map_err(|e| {
            ApiError::Internal(anyhow::anyhow!(
                "stored navigation report of {}: {e}",
                record.id
            ))
        })
}
