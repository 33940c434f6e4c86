//! What an uploaded file's content is, checked before it is kept: the media types each kind
//! accepts, protocols and attitude tables parsed (a malformed one is refused with its
//! location), IMU recordings recognised from their first bytes and queued for decoding.

use crate::imu::{DecodeOptions, ImuDecoder, ImuFormat};
use crate::service::blobs::Received;
use crate::service::http::{ApiError, AppState, Caller, ProblemLocation};
use crate::service::storage::{AnalysisState, Campaign, FileKind, FileRecord};
use std::io::Read;

/// What the inspection found, recorded with the file.
#[derive(Debug, Clone)]
pub struct Inspection {
    pub detected_format: Option<String>,
    pub analysis_state: AnalysisState,
    pub analysis: Option<serde_json::Value>,
}

/// Media types curl and others send when the user did not choose one.
const UNSPECIFIED: [&str; 2] = [
    "application/octet-stream",
    "application/x-www-form-urlencoded",
];

/// The media type to record for an upload of `kind` sent as `media` (415 for one the kind
/// cannot be). A missing type, or curl's default for `--data-binary`, counts as
/// `application/octet-stream`.
pub fn accept_media_type(kind: FileKind, media: Option<&str>) -> Result<String, ApiError> {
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

/// Reads the first `n` bytes of a received upload.
fn head(received: &Received, n: usize) -> Result<Vec<u8>, ApiError> {
    let mut head = Vec::with_capacity(n);
    std::fs::File::open(received.path())
        .and_then(|f| f.take(n as u64).read_to_end(&mut head))
        .map_err(|e| ApiError::Internal(anyhow::Error::new(e).context("reading an upload back")))?;
    Ok(head)
}

/// Checks the content of an upload before it is committed.
pub async fn inspect(
    state: &AppState,
    campaign: &Campaign,
    kind: FileKind,
    received: &Received,
    imu_format: Option<ImuFormat>,
    gsi: &super::protocols::GsiParams,
) -> Result<Inspection, ApiError> {
    match kind {
        FileKind::Imu => {
            let format = imu_format.or_else(|| {
                head(received, 4096)
                    .ok()
                    .and_then(|head| ImuFormat::detect(&head))
            });
            Ok(Inspection {
                detected_format: format.map(|f| f.name().to_owned()),
                analysis_state: AnalysisState::Pending,
                analysis: None,
            })
        }
        FileKind::Protocol => {
            super::protocols::inspect_protocol(state, campaign, received, gsi).await
        }
        FileKind::Attitude => super::protocols::inspect_attitude(received).await,
    }
}

/// Refuses a recording that cannot be one: a header (or a recognised start) but no
/// samples. Only the first record is read, on a blocking thread: a recording that does
/// not open, or whose first record is bad, is accepted and its decode job records why
/// (with the byte offset), as for any other decoding error.
pub async fn check_recording(
    received: &Received,
    format: Option<ImuFormat>,
) -> Result<(), ApiError> {
    let path = received.path().to_owned();
    let empty = tokio::task::spawn_blocking(move || -> Option<u64> {
        let file = std::fs::File::open(&path).ok()?;
        let options = DecodeOptions {
            format,
            nominal_rate_hz: None,
            xio_layout: None,
        };
        let mut decoder = ImuDecoder::open(std::io::BufReader::new(file), &options).ok()?;
        match decoder.next_record() {
            None => Some(decoder.bytes_consumed()),
            Some(_) => None,
        }
    })
    .await
    .map_err(|e| ApiError::Internal(anyhow::anyhow!("checking a recording panicked: {e}")))?;
    match empty {
        None => Ok(()),
        Some(header_end) => Err(ApiError::unprocessable(
            format!(
                "the recording has a header but no samples: it ends at byte {header_end}, where \
                 the first record should start"
            ),
            vec![ProblemLocation {
                message: "no samples after the header".to_owned(),
                byte_offset: Some(header_end),
                record_index: Some(0),
                ..ProblemLocation::default()
            }],
        )),
    }
}

/// Whether a recording uploaded again with `format` is decoded again: its analysis is
/// finished and was not made with that format (a recording misdetected, or named with the
/// wrong format the first time).
pub fn decodes_again(record: &FileRecord, format: ImuFormat) -> bool {
    record.kind == FileKind::Imu
        && record.analysis_state != AnalysisState::Pending
        && (record.analysis_state == AnalysisState::Invalid
            || record.detected_format.as_deref() != Some(format.name()))
}

/// Decodes a stored recording again as `format`: the record becomes `pending` and a decode
/// job is enqueued, in one transaction.
pub async fn redecode(
    state: &AppState,
    caller: &Caller,
    record: &FileRecord,
    format: ImuFormat,
) -> Result<FileRecord, ApiError> {
    let job = state.workflow.redecode(record, format, &caller.name);
    Ok(state
        .storage
        .redecode_file(record.id, Some(format.name()), &job)
        .await?)
}

/// A 422 for content that does not parse, at a line and column.
pub fn unparseable(
    what: &str,
    message: String,
    line: Option<u64>,
    column: Option<u64>,
) -> ApiError {
    ApiError::unprocessable(
        format!("the {what} cannot be read: {message}"),
        vec![ProblemLocation {
            message,
            line,
            column,
            ..ProblemLocation::default()
        }],
    )
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
