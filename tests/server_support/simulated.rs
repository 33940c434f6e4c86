//! A simulated campaign through a running server's API, as a user's files go in: the net as
//! a lineage, a campaign at the simulation's head, the protocol and the IMR recording, and
//! the campaign's jobs once they have settled. Shared by the API tests and the browser test,
//! whose servers differ but hand out the same three things: a client, an address and the
//! admin's token.

use bearing_transfer::nav::sim::{CampaignConfig, HangingSwing, SwingingStop};
use bearing_transfer::pipeline::simulated_campaign::{SimulatedCampaign, sedrun_like};
use bearing_transfer::survey::simulation::SurveySimConfig;
use bearing_transfer::survey::simulation::field_files::FieldFiles;
use bearing_transfer::survey::{Net, Protocol};
use reqwest::StatusCode;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// How long a campaign's chain (decode, navigate, evaluate) may take to settle: navigations
/// take seconds in the dev profile, and several tests run at once.
const SETTLE_WITHIN: Duration = Duration::from_secs(240);

/// The campaign `nav` and `survey` simulate, and its recording as IMR bytes.
pub fn simulate(nav: CampaignConfig, survey: &SurveySimConfig) -> (SimulatedCampaign, Vec<u8>) {
    let campaign = SimulatedCampaign::new(nav, survey).unwrap();
    let mut imr = Vec::new();
    campaign.write_imr(&mut imr, &mut |_| {}).unwrap();
    (campaign, imr)
}

/// Two runs at 100 Hz after a 5-minute alignment, the cage swinging by 2 cm through the
/// first foot stop: that stop fails the ZUPT test.
pub fn swinging_foot_stop() -> (SimulatedCampaign, Vec<u8>) {
    let (mut nav, survey) = sedrun_like(91, 2);
    nav.rate_hz = 100.0;
    nav.alignment_s = 300.0;
    nav.swinging_foot_stop = Some(SwingingStop {
        run: 0,
        swing: HangingSwing {
            amplitude_m: 0.02,
            period_s: 8.0,
        },
    });
    simulate(nav, &survey)
}

/// A campaign named `name` in the simulated shaft, its head where the simulation starts,
/// following `lineage`.
pub fn campaign_body(simulated: &SimulatedCampaign, name: &str, lineage: &Value) -> Value {
    let start = simulated.start_position();
    json!({
        "name": name,
        "site": "simulated shaft",
        "head_position": {"latitude_deg": start.lat_deg, "longitude_deg": start.lon_deg,
            "height_m": start.height_m},
        "net": {"lineage": lineage},
    })
}

/// A simulated campaign through the API, evaluated.
pub struct Evaluated {
    /// The campaign's id.
    pub campaign: String,
    /// The campaign's jobs, oldest first, all finished.
    pub jobs: Vec<Value>,
}

/// The admin's requests to a server.
pub struct Admin<'a> {
    client: &'a reqwest::Client,
    base: &'a str,
    token: &'a str,
}

impl<'a> Admin<'a> {
    pub fn new(client: &'a reqwest::Client, base: &'a str, token: &'a str) -> Self {
        Admin {
            client,
            base,
            token,
        }
    }

    /// GETs `path` and returns its JSON; anything but 200 fails the test.
    pub async fn get_json(&self, path: &str) -> Value {
        let response = self
            .client
            .get(format!("{}{path}", self.base))
            .bearer_auth(self.token)
            .send()
            .await
            .unwrap();
        assert_eq!(response.status(), StatusCode::OK, "GET {path}");
        response.json().await.unwrap()
    }

    /// POSTs `body` to `path` and returns what was created; anything but 201 fails the test.
    pub async fn post_created(&self, path: &str, body: &Value) -> Value {
        let response = self
            .client
            .post(format!("{}{path}", self.base))
            .bearer_auth(self.token)
            .json(body)
            .send()
            .await
            .unwrap();
        assert_eq!(
            response.status(),
            StatusCode::CREATED,
            "POST {path}: {:?}",
            response.text().await
        );
        response.json().await.unwrap()
    }

    /// Uploads a campaign's file as a raw body, the way `curl --data-binary` sends it.
    pub async fn upload(
        &self,
        campaign: &str,
        kind: &str,
        content_type: &str,
        body: impl Into<reqwest::Body>,
    ) -> reqwest::Response {
        self.client
            .post(format!(
                "{}/api/v1/campaigns/{campaign}/files?kind={kind}",
                self.base
            ))
            .bearer_auth(self.token)
            .header("content-type", content_type)
            .body(body)
            .send()
            .await
            .unwrap()
    }

    /// Uploads a campaign's file and returns its record; anything but 201 fails the test.
    pub async fn upload_created(
        &self,
        campaign: &str,
        kind: &str,
        content_type: &str,
        body: impl Into<reqwest::Body>,
    ) -> Value {
        let response = self.upload(campaign, kind, content_type, body).await;
        assert_eq!(
            response.status(),
            StatusCode::CREATED,
            "upload {kind}: {:?}",
            response.text().await
        );
        response.json().await.unwrap()
    }

    /// Publishes `net` as the first version of the lineage `lineage`.
    pub async fn create_lineage(&self, lineage: &str, net: &Net) -> Value {
        self.post_created(
            "/api/v1/nets",
            &json!({"name": net.name, "lineage": lineage, "description": net.description,
                "points": net.points}),
        )
        .await
    }

    /// The simulated net as the lineage "`name` net", and a campaign named `name` at the
    /// simulation's head following it: the net's version and the campaign's id.
    pub async fn simulated_campaign(
        &self,
        simulated: &SimulatedCampaign,
        name: &str,
    ) -> (Value, String) {
        let version = self
            .create_lineage(&format!("{name} net"), &simulated.survey.net)
            .await;
        let body = campaign_body(simulated, name, &version["lineage_id"]);
        let campaign = self.post_created("/api/v1/campaigns", &body).await;
        (version, campaign["id"].as_str().unwrap().to_owned())
    }

    /// A campaign's protocol as JSON, uploaded as a user does: its file record.
    pub async fn upload_protocol(&self, campaign: &str, protocol: &Protocol) -> Value {
        let body = serde_json::to_vec(protocol).unwrap();
        self.upload_created(campaign, "protocol", "application/json", body)
            .await
    }

    /// An IMU recording, uploaded as a raw body: its file record.
    pub async fn upload_recording(&self, campaign: &str, bytes: Vec<u8>) -> Value {
        self.upload_created(campaign, "imu", "application/octet-stream", bytes)
            .await
    }

    /// The protocol, then the recording: their file records.
    pub async fn upload_protocol_and_recording(
        &self,
        campaign: &str,
        protocol: &Protocol,
        recording: Vec<u8>,
    ) -> (Value, Value) {
        let protocol = self.upload_protocol(campaign, protocol).await;
        let recording = self.upload_recording(campaign, recording).await;
        (protocol, recording)
    }

    /// The campaign's jobs, oldest first.
    pub async fn campaign_jobs(&self, campaign: &str) -> Vec<Value> {
        let mut jobs = self
            .get_json(&format!("/api/v1/jobs?campaign_id={campaign}"))
            .await
            .as_array()
            .unwrap()
            .clone();
        jobs.reverse();
        jobs
    }

    /// Waits until every job of the campaign has finished and `done` holds of them,
    /// collecting in `messages` the progress of running jobs on the way; returns the jobs,
    /// oldest first.
    pub async fn settle_watching(
        &self,
        campaign: &str,
        done: impl Fn(&[Value]) -> bool,
        messages: &mut Vec<String>,
    ) -> Vec<Value> {
        let deadline = Instant::now() + SETTLE_WITHIN;
        loop {
            let jobs = self.campaign_jobs(campaign).await;
            for j in jobs.iter().filter(|j| j["state"] == "running") {
                let m = format!("{}: {}", j["kind"], j["progress"]["message"]);
                if messages.last() != Some(&m) {
                    messages.push(m);
                }
            }
            let finished = jobs.iter().all(|j| {
                ["succeeded", "failed", "cancelled"].contains(&j["state"].as_str().unwrap())
            });
            if finished && done(&jobs) {
                return jobs;
            }
            assert!(
                Instant::now() < deadline,
                "the campaign's jobs did not settle: {jobs:#?}"
            );
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    }

    /// Waits until every job of the campaign has finished and `done` holds of them.
    pub async fn settle(&self, campaign: &str, done: impl Fn(&[Value]) -> bool) -> Vec<Value> {
        self.settle_watching(campaign, done, &mut Vec::new()).await
    }

    /// Waits until every job of the campaign has finished, an evaluate job among them.
    pub async fn settle_evaluated(&self, campaign: &str) -> Vec<Value> {
        self.settle(campaign, |jobs| {
            jobs.iter().any(|j| j["kind"] == "evaluate")
        })
        .await
    }

    /// The simulated net, a campaign named `name` following it (see
    /// [`Admin::simulated_campaign`]), the simulation's protocol and `recording` uploaded,
    /// and the jobs once the evaluation's has finished.
    pub async fn evaluate_simulated(
        &self,
        simulated: &SimulatedCampaign,
        recording: Vec<u8>,
        name: &str,
    ) -> Evaluated {
        let (_, campaign) = self.simulated_campaign(simulated, name).await;
        self.upload_protocol_and_recording(&campaign, &simulated.survey.protocol, recording)
            .await;
        let jobs = self.settle_evaluated(&campaign).await;
        Evaluated { campaign, jobs }
    }

    /// Field files uploaded to `campaign` as a surveyor has them: the set-up, one GSI
    /// session per station and `recording`; the jobs once the evaluation's has finished.
    pub async fn evaluate_field_files(
        &self,
        campaign: &str,
        files: &FieldFiles,
        recording: Vec<u8>,
    ) -> Vec<Value> {
        let campaign = campaign.to_owned();
        self.upload_created(
            &campaign,
            "protocol&filename=setup.json",
            "application/json",
            serde_json::to_vec(&files.setup).unwrap(),
        )
        .await;
        for (station, text) in [
            (&files.setup.head.station, &files.head_session),
            (&files.setup.foot.station, &files.foot_session),
        ] {
            let record = self
                .upload_created(
                    &campaign,
                    &format!("protocol&station={station}&filename={station}.gsi"),
                    "text/plain",
                    text.clone(),
                )
                .await;
            assert_eq!(record["analysis"]["station"], station.as_str(), "{record}");
        }
        self.upload_recording(&campaign, recording).await;
        self.settle_evaluated(&campaign).await
    }
}
