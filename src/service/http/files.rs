//! Files: upload (raw body or multipart), metadata, download.
//!
//! A raw upload is what `curl --data-binary @FILE` (POST) or `curl -T FILE` (PUT) sends;
//! a browser form sends `multipart/form-data` with the file in a part named `file`. Either
//! way the body streams into the blob store; a protocol or attitude table is then checked
//! (a malformed one gets 400/422 naming line and column, and nothing is kept) before the
//! blob is committed and the record written.

use super::extract::{ApiPath, ApiQuery, Caller, check_text, is_bidi_control, media_type};
use super::pagination::{Page, PageQuery, page_of};
use super::problem::{ApiError, ProblemLocation};
use super::responses;
use super::state::AppState;
use crate::imu::ImuFormat;
use crate::service::auth::Role;
use crate::service::blobs::Received;
use crate::service::content;
use crate::service::documents::{GsiParams, Inspection};
use crate::service::storage::{Campaign, FileFormat, FileKind, FileRecord, NewFile};
use axum::Json;
use axum::body::Body;
use axum::extract::{FromRequest, Multipart, Request, State};
use axum::http::{HeaderMap, HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use futures::StreamExt;
use serde::Deserialize;
use std::future::Future;
use std::time::Duration;
use time::OffsetDateTime;
use utoipa::{IntoParams, ToSchema};
use uuid::Uuid;

#[derive(Debug, Deserialize, IntoParams)]
#[serde(deny_unknown_fields)]
#[into_params(parameter_in = Query)]
pub struct UploadQuery {
    /// What the file is: `imu`, `protocol` or `attitude`.
    pub kind: FileKind,
    /// The file's name, kept for downloads (a multipart part's own filename wins).
    pub filename: Option<String>,
    /// For IMU recordings: decode as this format (`imr`, `ixcom`, `psins`, `kf-gins`, `csv`,
    /// `xio`) instead of recognising it from the first bytes.
    #[param(value_type = Option<String>, pattern = "^(imr|ixcom|psins|kf-gins|csv|xio)$")]
    pub format: Option<ImuFormat>,
    /// For a GSI protocol file of one set measurement: its id, as the JSON protocol's runs
    /// reference it. Without it, a GSI file is a station's whole session, read with the
    /// campaign's set-up.
    pub set_id: Option<String>,
    /// For a GSI protocol file: the station's point id (required for GSI; for a session, the
    /// set-up's head or foot station).
    pub station: Option<String>,
    /// For a GSI protocol file: the time of the measurement, seconds on the campaign's time
    /// scale.
    pub time_s: Option<f64>,
    /// For a GSI protocol file: the whole measurement is single-face.
    #[serde(default)]
    pub single_face: bool,
    /// For a GSI protocol file: comma-separated GSI names of targets measured in one face
    /// only (`AM`, `PM`, `GAP1`, `GAP1U` or a point id).
    pub single_face_targets: Option<String>,
}

/// The multipart form of an upload: the file in the part `file` (its own filename is kept).
#[derive(Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
#[allow(dead_code)]
pub struct UploadForm {
    #[schema(format = Binary, content_media_type = "application/octet-stream")]
    file: String,
}

/// Upload a file to a campaign (surveyor).
///
/// The body is the file itself (`curl --data-binary @imu.imr`, `curl -T protocol.json`),
/// or a `multipart/form-data` form with the file in the part `file`. Protocols are JSON
/// (`Content-Type: application/json`), campaign set-ups (JSON, the roles of the instrument's
/// point names; see `CampaignSetup`) or Leica GSI-8/16 text: one set measurement (with
/// `set_id` and `station`) or a station's whole session (with `station` only, read with
/// the campaign's newest set-up: a name that is neither a role nor a net point, or a set
/// cut short, is refused with its line); attitude tables are CSV or
/// text; IMU recordings are binary or text in any supported format. Uploading the same
/// bytes again as the same kind returns the existing record with 200 (a GSI file with other
/// labels, `set_id` or `station`, takes the new ones: 200 with the relabelled record); an IMU recording
/// uploaded again with another `format` is decoded again (its record, `pending`, with 200).
/// An empty upload, or a recording with a header but no samples, is refused (422), and so
/// is a recording uploaded without `format` whose first bytes match no format (422 at
/// `format`); nothing is stored then. A recording its decoder refuses is kept, `invalid`
/// with the decoder's error, and its decode job fails with that error. An upload must keep a minimum pace (408 otherwise) and is refused with 507 when the
/// storage is full.
#[utoipa::path(post, path = "/api/v1/campaigns/{id}/files", tag = "files",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id"), UploadQuery),
    request_body(description = "The file's bytes, or a multipart form with a `file` part. \
        A JSON protocol follows the `Protocol` schema, a set-up the `CampaignSetup` schema.",
        content(
            ("application/octet-stream"),
            (crate::survey::Protocol = "application/json"),
            ("text/plain"),
            ("text/csv"),
            (UploadForm = "multipart/form-data"),
        )),
    responses(
        (status = 201, description = "Stored; `Location` is the file's URL.", body = FileRecord),
        (status = 200, description = "These bytes were uploaded before as this kind: the existing record (decoded again when an IMU recording names another format).", body = FileRecord),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn upload_file(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(campaign_id): ApiPath<Uuid>,
    ApiQuery(query): ApiQuery<UploadQuery>,
    request: Request,
) -> Result<Response, ApiError> {
    caller.require(Role::Surveyor)?;
    // Refuse what can be refused before reading a possibly large body.
    if query.format.is_some() && query.kind != FileKind::Imu {
        return Err(ApiError::BadRequest {
            detail: "the format parameter applies to IMU recordings only".to_owned(),
            errors: vec![ProblemLocation::at_pointer("only for kind=imu", "format")],
        });
    }
    let gsi_given = query.set_id.is_some()
        || query.station.is_some()
        || query.time_s.is_some()
        || query.single_face
        || query.single_face_targets.is_some();
    if gsi_given && query.kind != FileKind::Protocol {
        return Err(ApiError::bad_request(
            "set_id, station, time_s and single-face parameters apply to GSI protocol files only",
        ));
    }
    if let Some(time_s) = query.time_s
        && !time_s.is_finite()
    {
        return Err(ApiError::BadRequest {
            detail: format!("time_s must be a finite number of seconds, not {time_s}"),
            errors: vec![ProblemLocation::at_pointer("not finite", "time_s")],
        });
    }
    for (name, value) in [
        ("filename", &query.filename),
        ("set_id", &query.set_id),
        ("station", &query.station),
        ("single_face_targets", &query.single_face_targets),
    ] {
        if let Some(value) = value {
            check_text(value, name)?;
        }
    }
    let campaign = state.storage.campaign(campaign_id).await?;
    super::campaigns::ensure_active(&campaign)?;
    let limit = match query.kind {
        FileKind::Imu => state.http.max_upload_bytes,
        // Parsed in memory, so held to the smaller limit.
        FileKind::Protocol | FileKind::Attitude => state.http.max_json_body_bytes,
    };
    let length = content_length(request.headers());
    if length.is_some_and(|length| length > limit) {
        return Err(ApiError::PayloadTooLarge { limit_bytes: limit });
    }
    ensure_space(&state, length)?;
    let media = media_type(request.headers());
    let pace = Pace::new(&state);
    let (received, media, part_filename) = if media.as_deref() == Some("multipart/form-data") {
        receive_multipart(&state, query.kind, request, limit, &pace).await?
    } else {
        let media = accept_media_type(query.kind, media.as_deref())?;
        let received =
            receive(&state, request.into_body().into_data_stream(), limit, &pace).await?;
        (received, media, None)
    };
    if received.size_bytes == 0 {
        return Err(ApiError::unprocessable(
            format!(
                "the upload is empty: a {} file has content",
                query.kind.as_str()
            ),
            vec![ProblemLocation {
                message: "no bytes".to_owned(),
                byte_offset: Some(0),
                ..ProblemLocation::default()
            }],
        ));
    }
    let filename = part_filename
        .or(query.filename)
        .map(|f| clean_filename(&f))
        .transpose()?;
    let upload = Upload {
        kind: query.kind,
        media,
        filename,
        imu_format: query.format,
        gsi: GsiParams {
            set_id: query.set_id,
            station: query.station,
            time_s: query.time_s,
            single_face: query.single_face,
            single_face_targets: query.single_face_targets,
        },
    };
    store(&state, &caller, &campaign, upload, received).await
}

/// What the client said about an upload.
struct Upload {
    kind: FileKind,
    media: String,
    filename: Option<String>,
    imu_format: Option<ImuFormat>,
    gsi: GsiParams,
}

/// The same as POST, for `curl -T FILE URL`.
#[utoipa::path(put, path = "/api/v1/campaigns/{id}/files", tag = "files",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id"), UploadQuery),
    request_body(description = "The file's bytes.", content(("application/octet-stream"))),
    responses(
        (status = 201, description = "Stored.", body = FileRecord),
        (status = 200, description = "Uploaded before: the existing record.", body = FileRecord),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
        (status = 409, response = responses::Conflict),
        (status = 413, response = responses::PayloadTooLarge),
        (status = 415, response = responses::UnsupportedMediaType),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn put_file(
    state: State<AppState>,
    caller: Caller,
    path: ApiPath<Uuid>,
    query: ApiQuery<UploadQuery>,
    request: Request,
) -> Result<Response, ApiError> {
    upload_file(state, caller, path, query, request).await
}

fn content_length(headers: &HeaderMap) -> Option<u64> {
    headers
        .get(header::CONTENT_LENGTH)?
        .to_str()
        .ok()?
        .parse()
        .ok()
}

/// 507 when the data directory's file system has less free space than it must keep, or
/// than an upload of `length` bytes would leave it.
fn ensure_space(state: &AppState, length: Option<u64>) -> Result<(), ApiError> {
    let keep = state.http.min_free_space_bytes;
    let free = match crate::service::blobs::free_bytes(state.blobs.root()) {
        Ok(free) => free,
        // Unknown: the writes themselves will say when the disk is full.
        Err(_) => return Ok(()),
    };
    if free.saturating_sub(length.unwrap_or(0)) < keep {
        return Err(ApiError::InsufficientStorage(format!(
            "the service's storage is full: {free} bytes are free and {keep} must stay free; \
             nothing was stored (/readyz says ready again once space has been freed)"
        )));
    }
    Ok(())
}

/// The pace an upload must keep: a chunk at least every `--upload-idle-timeout-secs`,
/// and after that grace period an average of at least `--upload-min-rate`. A client that
/// stalls or trickles is answered 408 and its temporary removed, instead of holding a
/// connection, a descriptor and disk space for ever.
struct Pace {
    started: tokio::time::Instant,
    idle: Duration,
    min_rate_bytes_per_s: u64,
}

impl Pace {
    fn new(state: &AppState) -> Self {
        Self {
            started: tokio::time::Instant::now(),
            idle: state.http.upload_idle_timeout(),
            min_rate_bytes_per_s: state.http.upload_min_rate_bytes_per_s.max(1),
        }
    }

    /// When the next chunk must have arrived, `received` bytes in.
    fn deadline(&self, received: u64) -> tokio::time::Instant {
        let earned = Duration::from_secs_f64(received as f64 / self.min_rate_bytes_per_s as f64);
        (tokio::time::Instant::now() + self.idle).min(self.started + self.idle + earned)
    }

    /// `next` (the next chunk), or 408 if it does not come in time.
    async fn next<T>(&self, received: u64, next: impl Future<Output = T>) -> Result<T, ApiError> {
        tokio::time::timeout_at(self.deadline(received), next)
            .await
            .map_err(|_| {
                ApiError::RequestTimeout(format!(
                    "the upload arrived too slowly: {received} bytes in {:.1} s; an upload \
                     must send a byte at least every {} s and, after the first {} s, at least \
                     {} bytes per second on average. Nothing was stored.",
                    self.started.elapsed().as_secs_f64(),
                    self.idle.as_secs_f64(),
                    self.idle.as_secs_f64(),
                    self.min_rate_bytes_per_s
                ))
            })
    }
}

/// Streams chunks into the blob store. An error or the end of the limit drops the upload,
/// which removes what was written.
async fn receive<S, E>(
    state: &AppState,
    mut chunks: S,
    limit: u64,
    pace: &Pace,
) -> Result<Received, ApiError>
where
    S: futures::Stream<Item = Result<bytes::Bytes, E>> + Unpin,
    E: std::fmt::Display,
{
    let mut upload = state.blobs.begin(limit).await?;
    while let Some(chunk) = pace.next(upload.written(), chunks.next()).await? {
        let chunk = chunk.map_err(|e| {
            ApiError::bad_request(format!(
                "the upload broke off after {} bytes: {e}",
                upload.written()
            ))
        })?;
        upload.write(chunk).await?;
    }
    Ok(upload.finish().await?)
}

async fn receive_multipart(
    state: &AppState,
    kind: FileKind,
    request: Request,
    limit: u64,
    pace: &Pace,
) -> Result<(Received, String, Option<String>), ApiError> {
    let mut multipart = Multipart::from_request(request, state)
        .await
        .map_err(|e| ApiError::bad_request(format!("bad multipart body: {}", e.body_text())))?;
    let field = pace
        .next(0, multipart.next_field())
        .await?
        .map_err(|e| ApiError::bad_request(format!("bad multipart body: {}", e.body_text())))?;
    let Some(mut field) = field else {
        return Err(ApiError::BadRequest {
            detail: "the multipart form has no part named \"file\"".to_owned(),
            errors: vec![ProblemLocation::at_pointer("missing", "file")],
        });
    };
    if field.name() != Some("file") {
        return Err(other_part(field.name()));
    }
    let media = accept_media_type(kind, field.content_type())?;
    let filename = field.file_name().map(str::to_owned);
    let received = receive_field(state, &mut field, limit, pace).await?;
    drop(field);
    // The form is the file alone: a part after it would be silently dropped, so the
    // upload is refused (and its staged bytes removed with `received`).
    let next = pace
        .next(received.size_bytes, multipart.next_field())
        .await?
        .map_err(|e| ApiError::bad_request(format!("bad multipart body: {}", e.body_text())))?;
    if let Some(extra) = next {
        return Err(other_part(extra.name()));
    }
    Ok((received, media, filename))
}

/// 400 for a form part other than `file`.
fn other_part(name: Option<&str>) -> ApiError {
    let name = name.unwrap_or("");
    let shown: String = name.chars().take(64).collect();
    ApiError::BadRequest {
        detail: format!(
            "the multipart form has a part {shown:?}: an upload form holds one part, \"file\""
        ),
        errors: vec![ProblemLocation::at_pointer("unexpected part", "file")],
    }
}

async fn receive_field(
    state: &AppState,
    field: &mut axum::extract::multipart::Field<'_>,
    limit: u64,
    pace: &Pace,
) -> Result<Received, ApiError> {
    let mut upload = state.blobs.begin(limit).await?;
    loop {
        let chunk = pace
            .next(upload.written(), field.chunk())
            .await?
            .map_err(|e| {
                ApiError::bad_request(format!(
                    "the upload broke off after {} bytes: {}",
                    upload.written(),
                    e.body_text()
                ))
            })?;
        match chunk {
            Some(chunk) => upload.write(chunk).await?,
            None => return Ok(upload.finish().await?),
        }
    }
}

/// The last path component of a client's file name, without control or bidirectional
/// formatting characters.
/// The JSON Schema `pattern` of an upload's `filename` that [`clean_filename`] keeps as it
/// is: no path separator, control or bidirectional formatting character, not blank, not
/// `..`. Kept equal to the code by `filename_pattern_matches_the_rules`.
pub const FILENAME_PATTERN: &str = "^(?:[^\\u0000-\\u001F\\u007F-\\u009F\\u061C\\u200E\\u200F\\u202A-\\u202E\\u2066-\\u2069/\\\\]*\
    [^\\u0000-\\u0020\\u007F-\\u00A0\\u061C\\u1680\\u2000-\\u200A\\u200E\\u200F\\u2028-\\u202F\\u205F\\u2066-\\u2069\\u3000/\\\\.]\
    [^\\u0000-\\u001F\\u007F-\\u009F\\u061C\\u200E\\u200F\\u202A-\\u202E\\u2066-\\u2069/\\\\]*|\\.|\\.\\.\\.+)$";

fn clean_filename(name: &str) -> Result<String, ApiError> {
    let last = name.rsplit(['/', '\\']).next().unwrap_or("");
    let base = last.trim();
    // Control characters count before the trim, as in every other name.
    if base.is_empty()
        || base.len() > 255
        || last.chars().any(|c| c.is_control() || is_bidi_control(c))
        || base == ".."
    {
        return Err(ApiError::BadRequest {
            detail: format!("{name:?} is not a usable file name"),
            errors: vec![ProblemLocation::at_pointer(
                "not a usable file name",
                "filename",
            )],
        });
    }
    Ok(base.to_owned())
}

/// Media types curl and others send when the user did not choose one.
const UNSPECIFIED: [&str; 2] = [
    "application/octet-stream",
    "application/x-www-form-urlencoded",
];

/// The media type to record for an upload of `kind` sent as `media` (415 for one the kind
/// cannot be). A missing type, or curl's default for `--data-binary`, counts as
/// `application/octet-stream`.
fn accept_media_type(kind: FileKind, media: Option<&str>) -> Result<String, ApiError> {
    let media = media.map(str::to_ascii_lowercase);
    let Some(media) = media.filter(|m| !UNSPECIFIED.contains(&m.as_str())) else {
        return Ok("application/octet-stream".to_owned());
    };
    let accepted: &[&str] = match kind {
        FileKind::Protocol => &["application/json", "text/plain", "application/x-leica-gsi"],
        FileKind::Attitude => &["text/csv", "text/plain"],
        FileKind::Imu => &["text/plain", "text/csv"],
    };
    if accepted.contains(&media.as_str())
        || (kind == FileKind::Protocol && media.ends_with("+json"))
    {
        Ok(media)
    } else {
        Err(ApiError::UnsupportedMediaType(format!(
            "a {} file cannot be {media}; send it as application/octet-stream or one of: {}",
            kind.as_str(),
            accepted.join(", ")
        )))
    }
}

/// Decodes a stored recording again as `format`: the record becomes `pending` and a decode
/// job is enqueued, in one transaction.
async fn redecode(
    state: &AppState,
    caller: &Caller,
    record: &FileRecord,
    format: ImuFormat,
) -> Result<FileRecord, ApiError> {
    let job = state.workflow.redecode(record, format, &caller.name);
    Ok(state
        .storage
        .redecode_file(record.id, Some(FileFormat::Imu(format)), &job)
        .await?)
}

async fn store(
    state: &AppState,
    caller: &Caller,
    campaign: &Campaign,
    upload: Upload,
    received: Received,
) -> Result<Response, ApiError> {
    if upload.kind == FileKind::Imu {
        content::check_recording(&received, upload.imu_format).await?;
    }
    let Inspection {
        detected_format,
        analysis_state,
        analysis,
    } = content::inspect(
        &*state.storage,
        &state.blobs,
        campaign,
        upload.kind,
        &received,
        upload.imu_format,
        &upload.gsi,
    )
    .await?;
    let sha256 = received.sha256.clone();
    let size_bytes = i64::try_from(received.size_bytes).map_err(|_| ApiError::PayloadTooLarge {
        limit_bytes: i64::MAX as u64,
    })?;
    let received_bytes = received.size_bytes;
    let new_blob = received.commit().await?;
    let file = NewFile {
        id: Uuid::now_v7(),
        campaign_id: campaign.id,
        kind: upload.kind,
        filename: upload.filename,
        media_type: upload.media,
        size_bytes,
        sha256: sha256.clone(),
        detected_format,
        analysis_state,
        analysis,
        uploaded_at: OffsetDateTime::now_utc(),
        uploaded_by: caller.name.clone(),
    };
    // The jobs that follow (decode, navigate) are recorded in the same transaction.
    let chain = state.workflow.upload(upload.imu_format);
    let stored = match state.storage.store_upload(&file, &chain).await {
        Ok(stored) => stored,
        Err(e) => {
            // Nothing was recorded: a blob this upload added goes too, unless a concurrent
            // upload of the same bytes recorded it meanwhile.
            if new_blob
                && let Ok(referenced) = state.storage.referenced_blobs().await
                && !referenced.contains(&sha256)
                && let Err(remove) = state.blobs.remove(&sha256).await
            {
                tracing::warn!("removing the blob of a failed upload: {remove}");
            }
            return Err(e.into());
        }
    };
    if stored.job_id.is_some() {
        state.wake_workers.notify_waiters();
    }
    let created = stored.created;
    state.metrics.upload(upload.kind.as_str(), received_bytes);
    let record = match upload.imu_format {
        Some(format) if !created && content::decodes_again(&stored.file, format) => {
            let record = redecode(state, caller, &stored.file, format).await?;
            state.wake_workers.notify_waiters();
            record
        }
        _ => stored.file,
    };
    let status = if created {
        StatusCode::CREATED
    } else {
        StatusCode::OK
    };
    let location = format!("/api/v1/files/{}", record.id);
    Ok((status, [(header::LOCATION, location)], Json(record)).into_response())
}

/// List a campaign's files, oldest first, in pages.
#[utoipa::path(get, path = "/api/v1/campaigns/{id}/files", tag = "files",
    security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "Campaign id"), PageQuery),
    responses(
        (status = 200, description = "A page of the files' metadata.", body = Vec<FileRecord>,
            headers(("Link" = String, description = "`<URL>; rel=\"next\"` when more items follow"))),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
        (status = 422, response = responses::Unprocessable),
    ))]
pub async fn list_campaign_files(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(campaign_id): ApiPath<Uuid>,
    ApiQuery(page): ApiQuery<PageQuery>,
) -> Result<Page<FileRecord>, ApiError> {
    caller.require(Role::Reader)?;
    state.storage.campaign(campaign_id).await?;
    let all = state.storage.list_files(Some(campaign_id)).await?;
    page_of(
        all,
        |f| f.id,
        &page,
        &format!("/api/v1/campaigns/{campaign_id}/files"),
    )
}

/// Get a file's metadata: size, sha-256, detected format, analysis, uploader, time.
#[utoipa::path(get, path = "/api/v1/files/{id}", tag = "files", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "File id")),
    responses(
        (status = 200, description = "The file's metadata.", body = FileRecord),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn get_file(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<FileRecord>, ApiError> {
    caller.require(Role::Reader)?;
    Ok(Json(state.storage.file(id).await?))
}

/// Retire a file (surveyor): it no longer feeds new evaluations — not the campaign's
/// defaults, not a net revision's re-evaluations, and an evaluation that names it is
/// refused. Its bytes and record stay (with who retired it and when), and so do the
/// evaluations that used it, with their provenance. Retiring it again changes nothing;
/// uploading the same bytes again as the same kind puts it back in use.
#[utoipa::path(delete, path = "/api/v1/files/{id}", tag = "files", security(("bearer" = [])),
    params(("id" = Uuid, Path, description = "File id")),
    responses(
        (status = 200, description = "The file's record, retired.", body = FileRecord),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 403, response = responses::Forbidden),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn retire_file(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
) -> Result<Json<FileRecord>, ApiError> {
    caller.require(Role::Surveyor)?;
    let retired = state
        .storage
        .retire_file(id, &caller.name, OffsetDateTime::now_utc())
        .await?;
    Ok(Json(retired))
}

/// Download a file's bytes, exactly as uploaded; a `Range` of bytes gets 206 with that
/// part (a resumed download), and `If-None-Match` with the file's ETag (its sha-256) 304.
#[utoipa::path(get, path = "/api/v1/files/{id}/content", tag = "files",
    security(("bearer" = [])),
    params(
        ("id" = Uuid, Path, description = "File id"),
        ("Range" = Option<String>, Header, description = "One byte range, e.g. `bytes=0-1023` or `bytes=-512`."),
        ("If-None-Match" = Option<String>, Header, description = "The ETag of a copy the client holds."),
    ),
    responses(
        (status = 200, description = "The bytes, with the media type they were uploaded with; `ETag` is the sha-256.",
            content(("*/*"))),
        (status = 206, description = "The requested range, with `Content-Range`.",
            content(("*/*"))),
        (status = 304, description = "The copy named by If-None-Match is current."),
        (status = 416, response = responses::RangeNotSatisfiable),
        (status = 400, response = responses::BadRequest),
        (status = 401, response = responses::Unauthenticated),
        (status = 404, response = responses::NotFound),
    ))]
pub async fn download_file(
    State(state): State<AppState>,
    caller: Caller,
    ApiPath(id): ApiPath<Uuid>,
    request_headers: HeaderMap,
) -> Result<Response, ApiError> {
    caller.require(Role::Reader)?;
    let record = state.storage.file(id).await?;
    let etag = format!("\"{}\"", record.sha256);
    if let Some(response) = super::conditional::not_modified(&request_headers, &etag) {
        return Ok(response);
    }
    let missing = || {
        ApiError::Internal(anyhow::anyhow!(
            "the blob {} of file {id} is missing from the blob store",
            record.sha256
        ))
    };
    // With an object store: the cached copy, downloaded first if this machine has none.
    let path = match state.blobs.local_path(&record.sha256).await {
        Ok(path) => path,
        Err(e) if e.is_not_found() => return Err(missing()),
        Err(e) => return Err(e.into()),
    };
    // Only what ServeFile reads: the range and its condition. A `Range` that is not byte
    // ranges at all is ignored, as RFC 9110 §14.2 has it (the whole file, 200).
    let mut request = axum::http::Request::new(Body::empty());
    if let Some(range) = request_headers
        .get(header::RANGE)
        .filter(|v| v.to_str().is_ok_and(is_byte_ranges))
    {
        request.headers_mut().insert(header::RANGE, range.clone());
        if let Some(condition) = request_headers.get(header::IF_RANGE) {
            request
                .headers_mut()
                .insert(header::IF_RANGE, condition.clone());
        }
    }
    let served = tower_http::services::ServeFile::new(path)
        .with_buf_chunk_size(1 << 16)
        .try_call(request)
        .await
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("reading a blob")))?;
    match served.status() {
        StatusCode::NOT_FOUND => return Err(missing()),
        StatusCode::RANGE_NOT_SATISFIABLE => {
            return Err(ApiError::RangeNotSatisfiable {
                size_bytes: u64::try_from(record.size_bytes).unwrap_or(0),
            });
        }
        _ => {}
    }
    let mut response = served.map(Body::new);
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_TYPE,
        HeaderValue::from_str(&record.media_type)
            .unwrap_or(HeaderValue::from_static("application/octet-stream")),
    );
    // The blob never changes: the date of the file on disk says nothing about it.
    headers.remove(header::LAST_MODIFIED);
    super::conditional::set_etag(headers, &etag);
    let disposition = match &record.filename {
        Some(name)
            if name.chars().all(|c| c.is_ascii_graphic() || c == ' ') && !name.contains('"') =>
        {
            format!("attachment; filename=\"{name}\"")
        }
        _ => "attachment".to_owned(),
    };
    if let Ok(value) = HeaderValue::from_str(&disposition) {
        headers.insert(header::CONTENT_DISPOSITION, value);
    }
    Ok(response)
}

/// Whether a `Range` value has the syntax of byte ranges: `bytes=` and comma-separated
/// `first-last`, `first-` or `-suffix` (whether they fit the file is ServeFile's to say).
fn is_byte_ranges(value: &str) -> bool {
    let Some(specs) = value.trim().strip_prefix("bytes=") else {
        return false;
    };
    specs
        .split(',')
        .all(|spec| match spec.trim().split_once('-') {
            Some((first, last)) => {
                let digits = |s: &str| s.chars().all(|c| c.is_ascii_digit());
                digits(first) && digits(last) && !(first.is_empty() && last.is_empty())
            }
            None => false,
        })
}

#[cfg(test)]
mod tests {
    /// A name the schema's pattern admits is accepted by the server, and one without a
    /// path separator that the server accepts is admitted (except names of dots and
    /// spaces alone, which the schema keeps to `.` and `...`); characters up to U+3100,
    /// alone and inside names, and the dot names.
    #[test]
    fn filename_pattern_matches_the_rules() {
        let pattern = regex::Regex::new(super::FILENAME_PATTERN).unwrap();
        let accepted = |s: &str| super::clean_filename(s).is_ok();
        let chars = (0u32..0x3100).filter_map(char::from_u32);
        let mut names: Vec<String> = chars
            .flat_map(|c| {
                [
                    c.to_string(),
                    format!("a{c}"),
                    format!("{c}b"),
                    format!("a{c}.imr"),
                ]
            })
            .collect();
        names.extend([".", "..", "...", ". .", "a/b", "a\\b", "run1.imr"].map(String::from));
        for name in names {
            let admitted = pattern.is_match(&name);
            if admitted {
                assert!(accepted(&name), "{name:?} is admitted but refused");
            } else if !name.contains(['/', '\\']) && !name.chars().all(|c| c == '.' || c == ' ') {
                assert!(!accepted(&name), "{name:?} is accepted but not admitted");
            }
        }
    }

    #[test]
    fn media_types_per_kind() {
        assert_eq!(
            accept_media_type(FileKind::Imu, None).unwrap(),
            "application/octet-stream"
        );
        assert_eq!(
            accept_media_type(FileKind::Imu, Some("application/x-www-form-urlencoded")).unwrap(),
            "application/octet-stream"
        );
        assert_eq!(
            accept_media_type(FileKind::Protocol, Some("application/json")).unwrap(),
            "application/json"
        );
        assert!(matches!(
            accept_media_type(FileKind::Protocol, Some("image/png")),
            Err(ApiError::UnsupportedMediaType(m)) if m.contains("image/png")
        ));
        assert!(accept_media_type(FileKind::Attitude, Some("application/json")).is_err());
    }
    use super::*;

    #[test]
    fn byte_range_syntax() {
        for ok in ["bytes=0-9", "bytes=-5", "bytes=10-", "bytes=0-1, 5-6"] {
            assert!(is_byte_ranges(ok), "{ok}");
        }
        for bad in [
            "null",
            "bytes=",
            "bytes=-",
            "bytes=a-b",
            "items=0-1",
            "bytes=1",
        ] {
            assert!(!is_byte_ranges(bad), "{bad}");
        }
    }

    #[test]
    fn file_names_lose_their_directories() {
        assert_eq!(clean_filename("C:\\data\\run1.imr").unwrap(), "run1.imr");
        assert_eq!(clean_filename("../../etc/passwd").unwrap(), "passwd");
        assert!(clean_filename("dir/").is_err());
        assert!(clean_filename("a\nb").is_err());
        assert!(clean_filename("a\0b").is_err());
        // "run1\u{202e}rmi.exe" shows as "run1exe.imr".
        assert!(clean_filename("run1\u{202e}rmi.exe").is_err());
    }
}
