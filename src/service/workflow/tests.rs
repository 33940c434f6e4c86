//! The job chain through the SQLite backend: a net revision re-evaluates the campaigns
//! that follow its lineage, a decode enqueues the navigation and a navigation its
//! evaluation, each in the completing transaction.

use super::*;
use crate::service::storage::sqlite::tests::{
    LEASE_MS, make_campaign, make_lineage, new_job, storage, upload, upload_protocol,
};
use crate::service::storage::{
    AnalysisState, Campaign, CampaignNavigation, FileFact, JobFilter, JobKind, JobOutput, Lease,
    NavigationOutcome, NetPlacement, NetSelection, NetVersionRecord, NewFile, NewNavigation,
    NewNetVersion, Storage,
};
use crate::service::time::now_millis;
use crate::survey::EvaluationParams;
use time::OffsetDateTime;
use uuid::Uuid;

/// A first net version of the lineage "Sedrun net" and the campaign "2004" following it.
async fn following_sedrun_net(
    storage: &crate::service::storage::sqlite::SqliteStorage,
) -> (NetVersionRecord, Campaign) {
    let net = make_lineage(storage, "Sedrun net").await;
    let campaign = make_campaign(
        storage,
        "2004",
        NetSelection::Lineage(net.summary.lineage_id),
    )
    .await;
    (net, campaign)
}

#[tokio::test]
async fn a_revision_enqueues_reevaluations_of_following_campaigns_only() {
    let (_dir, storage) = storage().await.expect("SQLite is always there");
    let (april, following) = following_sedrun_net(&storage).await;
    let pinned = make_campaign(&storage, "pinned", NetSelection::Version(april.summary.id)).await;
    let without_protocol = make_campaign(
        &storage,
        "empty",
        NetSelection::Lineage(april.summary.lineage_id),
    )
    .await;
    let protocol = upload_protocol(&storage, following.id, &"a".repeat(64)).await;
    upload_protocol(&storage, pinned.id, &"b".repeat(64)).await;
    let (again, created) = upload(&storage, following.id, &"a".repeat(64)).await;
    assert_eq!(again.id, protocol.id, "same bytes, same record");
    assert!(!created);

    let august_id = Uuid::now_v7();
    let published = storage
        .publish_net_version(
            &NewNetVersion {
                id: august_id,
                placement: NetPlacement::Supersedes {
                    version_id: april.summary.id,
                },
                name: "August 2004".to_owned(),
                description: String::new(),
                points: Vec::new(),
                point_count: 0,
                points_sha256: "1".repeat(64),
                created_at: OffsetDateTime::now_utc(),
                created_by: "test".to_owned(),
            },
            &Workflow::new(3),
        )
        .await
        .unwrap();
    assert_eq!(published.version.summary.revision, 2);
    assert_eq!(
        published.version.summary.supersedes_id,
        Some(april.summary.id)
    );
    assert_eq!(published.reevaluation_job_ids.len(), 1);
    let job = storage
        .job(published.reevaluation_job_ids[0])
        .await
        .unwrap();
    assert_eq!(job.campaign_id, Some(following.id));
    let JobPayload::Evaluate(payload) = job.payload else {
        panic!("an evaluate job");
    };
    assert_eq!(payload.net_version_id, august_id);
    assert_eq!(payload.protocol_file_id, protocol.id);
    assert_eq!(payload.parameters, EvaluationParams::default());
    assert_eq!(
        payload.trigger,
        Trigger::NetRevision {
            net_version_id: august_id,
            supersedes_net_version_id: april.summary.id
        }
    );
    let _ = without_protocol;

    let april_now = storage.net_version(april.summary.id).await.unwrap();
    assert_eq!(april_now.summary.superseded_by_id, Some(august_id));
    let lineage = storage.net_lineage(april.summary.lineage_id).await.unwrap();
    assert_eq!(lineage.head_version_id, august_id);
    assert_eq!(lineage.version_count, 2);

    // Revising the superseded April version again would fork the lineage.
    let fork = storage
        .publish_net_version(
            &NewNetVersion {
                id: Uuid::now_v7(),
                placement: NetPlacement::Supersedes {
                    version_id: april.summary.id,
                },
                name: "fork".to_owned(),
                description: String::new(),
                points: Vec::new(),
                point_count: 0,
                points_sha256: "2".repeat(64),
                created_at: OffsetDateTime::now_utc(),
                created_by: "test".to_owned(),
            },
            &Workflow::new(3),
        )
        .await
        .unwrap_err();
    assert!(matches!(fork, StorageError::Conflict(m) if m.contains("already superseded")));
}

/// A real navigation of a short simulated record (one run, 200-s alignment).
fn small_navigation() -> crate::pipeline::navigation::NavigationRun {
    use crate::nav::sim::CampaignConfig;
    use crate::pipeline::navigation::{NavigationParams, Unobserved, navigate_recording};
    use crate::pipeline::simulated_campaign::SimulatedCampaign;
    use crate::survey::simulation::SurveySimConfig;
    let config = CampaignConfig {
        runs: 1,
        alignment_s: 200.0,
        start_time_s: 345_600.0,
        ..CampaignConfig::default()
    };
    let campaign = SimulatedCampaign::new(config, &SurveySimConfig::default()).unwrap();
    let mut bytes = Vec::new();
    campaign.write_imr(&mut bytes, &mut |_| {}).unwrap();
    let params = NavigationParams::for_campaign(campaign.start_position());
    navigate_recording(
        &mut || Ok(std::io::Cursor::new(&bytes[..])),
        None,
        &params,
        &mut Unobserved,
    )
    .unwrap()
}

#[tokio::test]
async fn a_decode_enqueues_the_navigation_and_a_navigation_its_evaluation_in_its_transaction() {
    use crate::pipeline::navigation::{NavigationParams, StartPosition};
    let (_dir, storage) = storage().await.expect("SQLite is always there");
    let (net, campaign) = following_sedrun_net(&storage).await;
    let protocol = upload_protocol(&storage, campaign.id, &"a".repeat(64)).await;
    let (imu, _) = storage
        .insert_file(&NewFile {
            id: Uuid::now_v7(),
            campaign_id: campaign.id,
            kind: FileKind::Imu,
            filename: Some("run.imr".into()),
            media_type: "application/octet-stream".into(),
            size_bytes: 1000,
            sha256: "b".repeat(64),
            detected_format: Some(FileFormat::Imu(crate::imu::ImuFormat::Imr)),
            analysis_state: AnalysisState::Pending,
            analysis: None,
            uploaded_at: OffsetDateTime::now_utc(),
            uploaded_by: "surveyor".into(),
        })
        .await
        .unwrap();
    let mut decode = new_job(None, None);
    decode.payload = DecodeJob {
        file_id: imu.id,
        format: None,
    }
    .into();
    decode.campaign_id = Some(campaign.id);
    decode.file_id = Some(imu.id);
    decode.created_by = "surveyor".into();
    storage.enqueue_job(&decode).await.unwrap();
    let claimed = storage
        .claim_job("w", &[JobKind::Decode], now_millis(), LEASE_MS)
        .await
        .unwrap()
        .unwrap();
    let output = JobOutput::FileAnalysis {
        file_id: imu.id,
        state: AnalysisState::Valid,
        detected_format: Some(FileFormat::Imu(crate::imu::ImuFormat::Imr)),
        analysis: Box::new(crate::service::storage::analysis::fixtures::recording(
            0.0, 1.0,
        )),
    };
    let chain = Workflow::new(3);
    let jobs_of = |kind: JobKind| {
        let storage = storage.clone();
        async move {
            storage
                .list_jobs(&JobFilter {
                    campaign_id: Some(campaign.id),
                    limit: 100,
                    ..JobFilter::default()
                })
                .await
                .unwrap()
                .into_iter()
                .filter(|j| j.kind == kind)
                .collect::<Vec<_>>()
        }
    };
    // Without the lease: neither the analysis nor the navigate job is written.
    let stale = Lease {
        job_id: claimed.lease.job_id,
        owner: "someone else".into(),
    };
    assert!(matches!(
        storage
            .complete_job(&stale, &output, now_millis(), &chain)
            .await,
        Err(StorageError::LeaseLost { .. })
    ));
    assert!(jobs_of(JobKind::Navigate).await.is_empty());
    storage
        .complete_job(&claimed.lease, &output, now_millis(), &chain)
        .await
        .unwrap();
    let navigate = jobs_of(JobKind::Navigate).await;
    assert_eq!(navigate.len(), 1);
    assert_eq!(navigate[0].file_id, Some(imu.id));
    assert_eq!(navigate[0].max_attempts, 2);
    assert_eq!(navigate[0].created_by, "surveyor");
    let JobPayload::Navigate(payload) = navigate[0].payload.clone() else {
        panic!("a navigate job");
    };
    assert_eq!(payload.protocol_file_id, Some(protocol.id));
    assert_eq!(
        navigate[0].idempotency_key.as_deref(),
        Some(
            keys::navigate(
                FileId(payload.imu_file_id),
                payload.protocol_file_id.map(FileId)
            )
            .as_str()
        )
    );
    let navigate_payload = navigate[0].payload.clone();

    // The navigation: stored under its key, and the evaluation enqueued with it.
    let run = small_navigation();
    let params = NavigationParams::for_campaign(StartPosition {
        lat_deg: 46.68,
        lon_deg: 8.78,
        height_m: 1400.0,
    });
    let new_navigation = |id: Uuid| NewNavigation {
        id,
        cache_key: params.cache_key(&imu.sha256, "test"),
        imu_file_id: imu.id,
        imu_sha256: imu.sha256.clone(),
        parameters: params.clone(),
        software_version: "test".into(),
        sample_count: run.samples,
        stops: run.stops.clone(),
        solution: run.solution.clone(),
        created_at: OffsetDateTime::now_utc(),
    };
    let first_id = Uuid::now_v7();
    let claimed = storage
        .claim_job("w", &[JobKind::Navigate], now_millis(), LEASE_MS)
        .await
        .unwrap()
        .unwrap();
    storage
        .complete_job(
            &claimed.lease,
            &JobOutput::Navigation {
                navigation: NavigationOutcome::Computed(Box::new(new_navigation(first_id))),
            },
            now_millis(),
            &chain,
        )
        .await
        .unwrap();
    let stored = storage.navigation(first_id).await.unwrap();
    assert_eq!(stored.job_id, claimed.job.id);
    assert_eq!(stored.solution, run.solution);
    assert_eq!(stored.parameters, params);
    assert_eq!(
        storage
            .navigation_by_key(&stored.cache_key)
            .await
            .unwrap()
            .map(|n| n.id),
        Some(first_id)
    );
    let evaluate = jobs_of(JobKind::Evaluate).await;
    assert_eq!(evaluate.len(), 1);
    let JobPayload::Evaluate(payload) = evaluate[0].payload.clone() else {
        panic!("an evaluate job");
    };
    assert_eq!(payload.navigation_id, Some(first_id));
    assert_eq!(payload.protocol_file_id, protocol.id);
    assert_eq!(payload.net_version_id, net.summary.id);
    assert_eq!(payload.attitude_file_id, None);
    assert_eq!(payload.parameters, EvaluationParams::default());
    // The campaign's default heading input is now that navigation.
    let inputs = default_inputs(&storage.campaign_facts(campaign.id).await.unwrap())
        .unwrap()
        .unwrap();
    assert_eq!(inputs.navigation_id, Some(first_id));
    assert_eq!(inputs.attitude_file_id, None);

    // Another job computing the same key keeps the stored row and uses it.
    let mut again = new_job(None, None);
    again.campaign_id = Some(campaign.id);
    again.payload = navigate_payload;
    again.created_by = "surveyor".into();
    storage.enqueue_job(&again).await.unwrap();
    let claimed = storage
        .claim_job("w", &[JobKind::Navigate], now_millis(), LEASE_MS)
        .await
        .unwrap()
        .unwrap();
    storage
        .complete_job(
            &claimed.lease,
            &JobOutput::Navigation {
                navigation: NavigationOutcome::Computed(Box::new(new_navigation(Uuid::now_v7()))),
            },
            now_millis(),
            &chain,
        )
        .await
        .unwrap();
    let evaluate = jobs_of(JobKind::Evaluate).await;
    assert_eq!(evaluate.len(), 2);
    for job in &evaluate {
        let JobPayload::Evaluate(payload) = &job.payload else {
            panic!("an evaluate job");
        };
        assert_eq!(payload.navigation_id, Some(first_id));
    }
    let rows: i64 = sqlx::query_scalar("SELECT COUNT(*) FROM navigations")
        .fetch_one(storage.pool())
        .await
        .unwrap();
    assert_eq!(rows, 1);

    assert!(matches!(
        storage.navigation_of_evaluation(Uuid::now_v7()).await,
        Err(StorageError::NotFound {
            entity: "evaluation",
            ..
        })
    ));
}

/// New navigation settings navigate the newest decoded recording again with the newest JSON
/// protocol, under a key of their revision (so a window set back to an earlier value is
/// navigated again); before a recording is decoded nothing follows. In the SQLite backend
/// the same settings again are no revision and enqueue nothing.
#[tokio::test]
async fn new_navigation_settings_renavigate_the_newest_decoded_recording() {
    let (_dir, storage) = storage().await.expect("SQLite is always there");
    let net = make_lineage(&storage, "net").await;
    let mut campaign =
        make_campaign(&storage, "settings", NetSelection::Version(net.summary.id)).await;
    let file = |kind: FileKind, format: FileFormat, state: AnalysisState, s: i64| FileFact {
        id: Uuid::now_v7(),
        kind,
        detected_format: Some(format),
        analysis_state: state,
        uploaded_at: OffsetDateTime::from_unix_timestamp(1_700_000_000 + s).unwrap(),
        set_measurement_id: None,
        session_station: None,
    };
    let decoded = file(
        FileKind::Imu,
        FileFormat::Imu(crate::imu::ImuFormat::Imr),
        AnalysisState::Valid,
        0,
    );
    let protocol = file(
        FileKind::Protocol,
        FileFormat::ProtocolJson,
        AnalysisState::NotApplicable,
        1,
    );
    let pending = file(
        FileKind::Imu,
        FileFormat::Imu(crate::imu::ImuFormat::Imr),
        AnalysisState::Pending,
        2,
    );
    let mut facts = CampaignFacts {
        campaign_id: campaign.id,
        net: campaign.net.clone(),
        lineage_head: None,
        files: vec![pending.clone()],
        navigations: Vec::new(),
        newest_evaluation: None,
    };
    let workflow = Workflow::new(3);
    campaign.navigation_revision = 4;
    let committed = || Committed::NavigationSettings {
        campaign: &campaign,
        updated_by: "surveyor",
    };
    assert!(
        workflow
            .follow_ups(committed(), &facts, None)
            .unwrap()
            .is_empty()
    );
    facts.files = vec![decoded.clone(), protocol.clone(), pending];
    let jobs = workflow.follow_ups(committed(), &facts, None).unwrap();
    assert_eq!(jobs.len(), 1);
    let JobPayload::Navigate(payload) = jobs[0].payload.clone() else {
        panic!("a navigate job");
    };
    assert_eq!(payload.imu_file_id, decoded.id);
    assert_eq!(payload.protocol_file_id, Some(protocol.id));
    assert_eq!(jobs[0].created_by, "surveyor");
    assert_eq!(
        jobs[0].idempotency_key.as_deref(),
        Some(keys::renavigate(FileId(decoded.id), Some(FileId(protocol.id)), 4).as_str())
    );
    assert_ne!(
        jobs[0].idempotency_key,
        Some(keys::navigate(
            FileId(decoded.id),
            Some(FileId(protocol.id))
        ))
    );

    let settings = CampaignNavigation {
        alignment_window: Some(crate::nav::config::TimeWindow {
            start_s: 10.0,
            end_s: 200.0,
        }),
        ..CampaignNavigation::default()
    };
    let changed = storage
        .update_campaign_navigation(campaign.id, &settings, "surveyor", &workflow)
        .await
        .unwrap();
    assert_eq!(changed.campaign.navigation, settings);
    assert_eq!(changed.campaign.navigation_revision, 1);
    assert!(changed.navigate_job_ids.is_empty(), "no recording yet");
    let same = storage
        .update_campaign_navigation(campaign.id, &settings, "surveyor", &workflow)
        .await
        .unwrap();
    assert_eq!(same.campaign.navigation_revision, 1);
    assert_eq!(
        storage.campaign(campaign.id).await.unwrap().navigation,
        settings
    );
}
