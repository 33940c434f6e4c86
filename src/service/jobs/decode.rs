//! The decode job: one streaming pass over an uploaded IMU recording (see
//! [`crate::imu::summarize`]), recording on the file either the summary or the decoding
//! error with its byte offset, record index and what was expected.

use super::compute::{StopOnCancel, on_own_thread};
use super::handler::{JobFailure, JobHandler, JobProgress};
use super::{JobKind, JobPayload};
use crate::imu::{
    DecodeErrorKind, DecodeOptions, ImuDecoder, ImuSummary, SummaryOptions, summarize,
};
use crate::service::blobs::BlobStore;
use crate::service::storage::{
    AnalysisState, DecodeFailure, FileAnalysis, FileFormat, Job, JobOutput, RecordingAnalysis,
    Storage,
};
use async_trait::async_trait;
use std::collections::BTreeMap;
use std::sync::Arc;

pub struct DecodeHandler {
    storage: Arc<dyn Storage>,
    blobs: BlobStore,
}

impl DecodeHandler {
    pub fn new(storage: Arc<dyn Storage>, blobs: BlobStore) -> Self {
        Self { storage, blobs }
    }
}

#[async_trait]
impl JobHandler for DecodeHandler {
    fn kind(&self) -> JobKind {
        JobKind::Decode
    }

    async fn run(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
        self.decode(job, progress)
            .await
            .map_err(|f| f.in_step("decode"))
    }
}

/// Time events listed in a stored summary (all are counted).
const LISTED_EVENTS: usize = 1_000;
/// Largest summary stored on a file, in bytes of JSON. Beyond it the lists of stationary
/// periods and skipped stretches keep their first [`LISTED_ITEMS`] entries and the summary
/// says how many there were; the counts and statistics stay whole.
const MAX_ANALYSIS_BYTES: usize = 1 << 20;
const LISTED_ITEMS: usize = 1_000;

/// The summary as stored: bounded whatever the recording.
fn bounded_analysis(summary: ImuSummary) -> Result<RecordingAnalysis, JobFailure> {
    let mut analysis = RecordingAnalysis {
        summary,
        lists_truncated: None,
    };
    let size = serde_json::to_vec(&analysis)
        .map_err(JobFailure::transient)?
        .len();
    if size > MAX_ANALYSIS_BYTES {
        let mut truncated = BTreeMap::new();
        let summary = &mut analysis.summary;
        if summary.stationary_periods.len() > LISTED_ITEMS {
            truncated.insert(
                "stationary_periods".to_owned(),
                summary.stationary_periods.len(),
            );
            summary.stationary_periods.truncate(LISTED_ITEMS);
        }
        if summary.skipped.len() > LISTED_ITEMS {
            truncated.insert("skipped".to_owned(), summary.skipped.len());
            summary.skipped.truncate(LISTED_ITEMS);
        }
        analysis.lists_truncated = Some(truncated);
    }
    Ok(analysis)
}

impl DecodeHandler {
    async fn decode(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
        let JobPayload::Decode(payload) = &job.payload else {
            return Err(JobFailure::Permanent(format!(
                "job {} is a {} job, not a decode job",
                job.id, job.kind
            )));
        };
        let file = self
            .storage
            .file(payload.file_id)
            .await
            .map_err(JobFailure::storage)?;
        let path = self
            .blobs
            .local_path(&file.sha256)
            .await
            .map_err(|e| JobFailure::blob_fetch(&file.sha256, &e))?;
        let size = file.size_bytes.max(1) as f64;
        let progress = progress.clone();
        let options = DecodeOptions {
            format: payload.format,
            nominal_rate_hz: None,
            // XIO logs need an uploaded layout description, which uploads do not carry yet.
            xio_layout: None,
        };
        let sha256 = file.sha256.clone();
        let outcome = on_own_thread("decode", move || {
            let reader = StopOnCancel {
                inner: std::fs::File::open(&path)?,
                progress: progress.clone(),
            };
            let summary = ImuDecoder::open(reader, &options).and_then(|mut decoder| {
                progress.report(
                    0.0,
                    format!("decoding {}", decoder.metadata().format.name()),
                );
                let summary_options = SummaryOptions {
                    max_listed_events: LISTED_EVENTS,
                    ..SummaryOptions::default()
                };
                summarize(&mut decoder, summary_options, &mut |p| {
                    progress.report(
                        p.bytes_read as f64 / size,
                        format!("decoded {} samples", p.samples),
                    )
                })
            });
            Ok::<_, std::io::Error>(summary)
        })
        .await?
        .map_err(|e| JobFailure::blob_read(&sha256, &e))?;

        match outcome {
            // A recording that decodes is navigated next, in the same transaction (see
            // `service::workflow`).
            Ok(summary) => Ok(JobOutput::FileAnalysis {
                file_id: file.id,
                state: AnalysisState::Valid,
                detected_format: Some(FileFormat::Imu(summary.metadata.format)),
                analysis: Box::new(FileAnalysis::Recording(Box::new(bounded_analysis(
                    summary,
                )?))),
            }),
            // The disk, not the file (or the job was asked to stop): worth another attempt.
            Err(error) if error.kind == DecodeErrorKind::Io => {
                Err(JobFailure::Transient(error.to_string()))
            }
            Err(error) => Ok(JobOutput::FileAnalysis {
                file_id: file.id,
                state: AnalysisState::Invalid,
                detected_format: error.format.map(FileFormat::Imu),
                analysis: Box::new(FileAnalysis::DecodeFailed(DecodeFailure {
                    message: error.to_string(),
                    error,
                })),
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn summaries_over_the_bound_keep_their_first_entries_and_say_how_many() {
        // A small real summary, its list of stationary periods blown up.
        let mut summary = crate::service::storage::analysis::fixtures::still_summary(2000);
        assert!(!summary.stationary_periods.is_empty());
        let period = summary.stationary_periods[0];
        summary.stationary_periods = vec![period; 20_000];
        // The stored JSON keeps its shape: the list cut, and how long it was.
        let analysis = serde_json::to_value(bounded_analysis(summary).unwrap()).unwrap();
        assert!(serde_json::to_vec(&analysis).unwrap().len() < MAX_ANALYSIS_BYTES);
        assert_eq!(
            analysis["stationary_periods"].as_array().unwrap().len(),
            LISTED_ITEMS
        );
        assert_eq!(analysis["lists_truncated"]["stationary_periods"], 20_000);
    }
}
