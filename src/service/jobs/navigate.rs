//! The navigate job: a decoded IMU recording through
//! [`navigate_recording`](crate::pipeline::navigation::navigate_recording) (two streaming passes,
//! on a thread of its own, with progress and cancellation), its solution stored under its
//! cache key, and the campaign's evaluation with it enqueued in the same transaction.
//!
//! A recording already navigated with the same parameters and software (same
//! [`NavigationParams::cache_key`]) is not navigated again: the stored solution is used.

use super::compute::{on_own_thread, unreadable_path};
use super::handler::{JobFailure, JobHandler, JobProgress};
use super::{JobKind, JobPayload, NavigateJob};
use crate::nav::NavigationError;
use crate::pipeline::navigation::{
    NavigationParams, NavigationProgress, NavigationRunError, Observer, StartPosition, StopSource,
    navigate_recording, protocol_stops,
};
use crate::service::blobs::BlobStore;
use crate::service::documents::parse_protocol;
use crate::service::storage::{
    AnalysisState, Campaign, FileAnalysis, FileFormat, FileKind, FileRecord, Job, JobOutput,
    NavigationOutcome, NavigationRef, NewNavigation, Storage, StorageError, Stored,
};
use crate::survey::Protocol;
use async_trait::async_trait;
use std::sync::Arc;
use time::OffsetDateTime;
use uuid::Uuid;

/// The navigation parameters of `imu` in `campaign`: the start position is the campaign's
/// head position; the alignment window and ride limits are the campaign's navigation
/// settings (defaults: the first stationary period long enough, the seed's limits); the
/// decode format is the one the decode job recognised; the stops are the protocol's
/// ([`protocol_stops`], with the first and last sample time from the decode summary), and
/// are detected from the data without a protocol.
pub fn navigation_params(
    campaign: &Campaign,
    imu: &FileRecord,
    protocol: Option<&Protocol>,
) -> Result<NavigationParams, String> {
    let head = &campaign.head_position;
    let mut params = NavigationParams::for_campaign(StartPosition {
        lat_deg: head.latitude_deg,
        lon_deg: head.longitude_deg,
        height_m: head.height_m,
    });
    params.navigation.alignment_window = campaign.navigation.alignment_window;
    params.navigation.ride_limits = campaign.navigation.ride_limits.clone();
    params.decode.format = match imu.detected_format {
        None => None,
        Some(FileFormat::Imu(format)) => Some(format),
        Some(other) => return Err(format!("IMU file {}: detected format {other}", imu.id)),
    };
    let summary = imu
        .analysis
        .as_ref()
        .and_then(Stored::read)
        .and_then(FileAnalysis::recording)
        .map(|a| &a.summary);
    if let (Some(protocol), Some(first), Some(last)) = (
        protocol,
        summary.and_then(|s| s.first_time_s),
        summary.and_then(|s| s.last_time_s),
    ) && let Some(stops) = protocol_stops(protocol, first, last)
    {
        params.stops = StopSource::Given { stops };
    }
    Ok(params)
}

pub struct NavigateHandler {
    storage: Arc<dyn Storage>,
    blobs: BlobStore,
}

impl NavigateHandler {
    pub fn new(storage: Arc<dyn Storage>, blobs: BlobStore) -> Self {
        Self { storage, blobs }
    }

    /// The protocol whose travel windows give the stops; a set-up has none (its protocol
    /// is assembled on the stops this navigation detects).
    async fn protocol(&self, file_id: Uuid) -> Result<Option<Protocol>, JobFailure> {
        let file = self
            .storage
            .file(file_id)
            .await
            .map_err(JobFailure::storage)?;
        if file.detected_format == Some(FileFormat::SetupJson) {
            return Ok(None);
        }
        let path = self
            .blobs
            .local_path(&file.sha256)
            .await
            .map_err(|e| JobFailure::blob_fetch(&file.sha256, &e))?;
        let bytes = tokio::fs::read(&path)
            .await
            .map_err(|e| JobFailure::blob_read(&file.sha256, &e))?;
        parse_protocol(&bytes)
            .map(Some)
            .map_err(|e| JobFailure::Permanent(format!("protocol {}: {e}", file.id)))
    }

    async fn navigate(
        &self,
        job: &Job,
        progress: &JobProgress,
    ) -> Result<(NavigateJob, NavigationOutcome), JobFailure> {
        let JobPayload::Navigate(payload) = job.payload.clone() else {
            return Err(JobFailure::Permanent(format!(
                "job {} is a {} job, not a navigate job",
                job.id, job.kind
            )));
        };
        progress.report(0.0, "preparing: campaign, recording and protocol");
        let campaign = self
            .storage
            .campaign(payload.campaign_id)
            .await
            .map_err(JobFailure::storage)?;
        let imu = self
            .storage
            .file(payload.imu_file_id)
            .await
            .map_err(JobFailure::storage)?;
        if imu.kind != FileKind::Imu || imu.analysis_state != AnalysisState::Valid {
            return Err(JobFailure::Permanent(format!(
                "file {} is not a decoded IMU recording (kind {}, analysis {})",
                imu.id,
                imu.kind.as_str(),
                imu.analysis_state.as_str()
            )));
        }
        let protocol = match payload.protocol_file_id {
            Some(id) => self.protocol(id).await?,
            None => None,
        };
        let params = navigation_params(&campaign, &imu, protocol.as_ref())
            .map_err(|e| JobFailure::Permanent(format!("parameters: {e}")))?;
        let software_version = crate::build_info::software_version();
        let cache_key = params.cache_key(&imu.sha256, &software_version);
        let cached = match self.storage.navigation_by_key(&cache_key).await {
            Ok(cached) => cached,
            // A row that does not read back is never reused: it leaves the cache (and the
            // campaign's heading inputs) and the recording is navigated again.
            Err(e @ StorageError::Corrupt { .. }) => {
                tracing::warn!("the cached navigation under key {cache_key} is unreadable: {e}");
                self.storage
                    .quarantine_navigation(NavigationRef::CacheKey(&cache_key), &e.to_string())
                    .await
                    .map_err(JobFailure::storage)?;
                None
            }
            Err(e) => return Err(JobFailure::storage(e)),
        };
        if let Some(stored) = cached {
            progress.report(
                1.0,
                format!(
                    "navigation {} found in the cache (key {cache_key})",
                    stored.id
                ),
            );
            return Ok((
                payload,
                NavigationOutcome::Reused {
                    navigation_id: stored.id,
                },
            ));
        }

        let path = self
            .blobs
            .local_path(&imu.sha256)
            .await
            .map_err(|e| JobFailure::blob_fetch(&imu.sha256, &e))?;
        let total_bytes = u64::try_from(imu.size_bytes).ok();
        let observer_progress = progress.clone();
        let run_params = params.clone();
        let run = on_own_thread("navigation", move || {
            let mut observer = JobObserver {
                progress: observer_progress,
            };
            navigate_recording(
                &mut || std::fs::File::open(&path).map(std::io::BufReader::new),
                total_bytes,
                &run_params,
                &mut observer,
            )
        })
        .await?
        .map_err(|e| match e {
            // The disk, not the recording: worth another attempt.
            NavigationRunError::Open { .. }
            | NavigationRunError::Navigation(NavigationError::Workspace(_)) => {
                JobFailure::Transient(e.to_string())
            }
            e => JobFailure::Permanent(e.to_string()),
        })?;
        // NaN or infinity would be stored as `null` and never read back: refused here, for
        // good (the same recording navigates to the same numbers).
        if let Some(at) = unreadable_path(&run.solution) {
            return Err(JobFailure::Permanent(format!(
                "the solution is not finite (NaN or infinity) at {at}; nothing was stored"
            )));
        }
        progress.report(
            1.0,
            format!(
                "navigated {} samples: {} travels; recording the solution",
                run.samples,
                run.solution.travels.len()
            ),
        );
        let navigation = NewNavigation {
            id: Uuid::now_v7(),
            cache_key,
            imu_file_id: imu.id,
            imu_sha256: imu.sha256.clone(),
            parameters: params,
            software_version,
            sample_count: run.samples,
            stops: run.stops,
            solution: run.solution,
            created_at: OffsetDateTime::now_utc(),
        };
        Ok((payload, NavigationOutcome::Computed(Box::new(navigation))))
    }
}

/// Navigation progress into the job, and the job's cancellation into the navigation.
struct JobObserver {
    progress: JobProgress,
}

impl Observer for JobObserver {
    fn progress(&mut self, p: NavigationProgress) {
        let what = match p.step {
            crate::pipeline::navigation::NavigationStep::Segmentation => "finding the stops",
            crate::pipeline::navigation::NavigationStep::Navigation => {
                "aligning, filtering and smoothing"
            }
        };
        self.progress.report(
            p.fraction,
            format!(
                "{}: {what}, {} samples ({} bytes) read",
                p.step, p.samples, p.bytes_read
            ),
        );
    }

    fn cancelled(&mut self) -> bool {
        self.progress.is_cancelled()
    }
}

#[async_trait]
impl JobHandler for NavigateHandler {
    fn kind(&self) -> JobKind {
        JobKind::Navigate
    }

    async fn run(&self, job: &Job, progress: &JobProgress) -> Result<JobOutput, JobFailure> {
        let (_, navigation) = self
            .navigate(job, progress)
            .await
            .map_err(|f| f.in_step("navigate"))?;
        // The evaluation that follows is the workflow's (`service::workflow`).
        Ok(JobOutput::Navigation { navigation })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::service::storage::{HeadPosition, NetSelection};
    use crate::survey::seed_data;

    fn campaign() -> Campaign {
        Campaign {
            id: Uuid::now_v7(),
            name: "c".into(),
            site: "s".into(),
            description: String::new(),
            head_position: HeadPosition {
                latitude_deg: 46.68,
                longitude_deg: 8.77,
                height_m: 1390.0,
            },
            net: NetSelection::Version(Uuid::now_v7()),
            navigation: Default::default(),
            navigation_revision: 0,
            created_at: OffsetDateTime::now_utc(),
            created_by: "t".into(),
            archived_at: None,
            archived_by: None,
        }
    }

    fn imu(first: f64, last: f64) -> FileRecord {
        FileRecord {
            id: Uuid::now_v7(),
            campaign_id: Uuid::now_v7(),
            kind: FileKind::Imu,
            filename: None,
            media_type: "application/octet-stream".into(),
            size_bytes: 1,
            sha256: "00".repeat(32),
            detected_format: Some(FileFormat::Imu(crate::imu::ImuFormat::Imr)),
            analysis_state: AnalysisState::Valid,
            analysis: Some(
                crate::service::storage::analysis::fixtures::recording(first, last).into(),
            ),
            uploaded_at: OffsetDateTime::now_utc(),
            uploaded_by: "t".into(),
            retired_at: None,
            retired_by: None,
        }
    }

    fn protocol_with_windows() -> Protocol {
        let mut p = seed_data::campaign_2004();
        for (i, r) in p.runs.iter_mut().enumerate() {
            let t0 = 1000.0 + 600.0 * i as f64;
            r.descent.depart_s = Some(t0);
            r.descent.arrive_s = Some(t0 + 60.0);
            r.ascent.depart_s = Some(t0 + 240.0);
            r.ascent.arrive_s = Some(t0 + 300.0);
        }
        p
    }

    #[test]
    fn progress_names_the_step_and_cancellation_reaches_the_navigation() {
        let (progress, receiver) = JobProgress::new();
        let mut observer = JobObserver {
            progress: progress.clone(),
        };
        observer.progress(NavigationProgress {
            step: crate::pipeline::navigation::NavigationStep::Navigation,
            fraction: 0.55,
            bytes_read: 4096,
            samples: 128,
        });
        let reported = receiver.borrow().clone();
        assert_eq!(reported.fraction, 0.55);
        assert_eq!(
            reported.message,
            "navigation: aligning, filtering and smoothing, 128 samples (4096 bytes) read"
        );
        assert!(!observer.cancelled());
        progress.cancel();
        assert!(observer.cancelled());
    }

    #[test]
    fn stops_come_from_the_protocol_only_when_its_windows_lie_in_the_recording() {
        let c = campaign();
        let p = protocol_with_windows();
        let end = 1000.0 + 600.0 * p.runs.len() as f64;
        let given = navigation_params(&c, &imu(0.0, end), Some(&p)).unwrap();
        let StopSource::Given { stops } = &given.stops else {
            panic!("stops not taken from the protocol: {:?}", given.stops);
        };
        assert_eq!(stops.len(), 2 * p.runs.len() + 1);
        assert_eq!(stops[0].start_s, 0.0);
        assert_eq!(
            stops[0].end_s,
            1000.0 - crate::pipeline::navigation::PROTOCOL_STOP_MARGIN_S
        );
        assert_eq!(given.start.lat_deg, 46.68);
        assert_eq!(given.decode.format, Some(crate::imu::ImuFormat::Imr));

        // A recording on another time base, no protocol, or no windows: detected.
        let shifted = navigation_params(&c, &imu(1e5, 1e5 + end), Some(&p)).unwrap();
        assert_eq!(shifted.stops, StopSource::Detect);
        assert_eq!(
            navigation_params(&c, &imu(0.0, end), None).unwrap().stops,
            StopSource::Detect
        );
        let seed = seed_data::campaign_2004();
        assert_eq!(
            navigation_params(&c, &imu(0.0, end), Some(&seed))
                .unwrap()
                .stops,
            StopSource::Detect
        );
        // Different stops, different cache keys; equal parameters, equal keys.
        let key = |p: &NavigationParams| p.cache_key("ab", "v");
        assert_ne!(key(&given), key(&shifted));
        assert_eq!(
            key(&shifted),
            key(&navigation_params(&c, &imu(0.0, end), None).unwrap())
        );
    }
}
