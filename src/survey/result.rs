//! The evaluation result: one serde struct with stable field names that carry units. The
//! service stores and serves it; [`super::report_csv`] renders its tables.

use super::budget::{GyroBudget, InsBudget};
use super::comparison::WelchComparison;
use super::protocol::Reflector;
use super::reduction::ReducedSetMeasurement;
use super::screening::{Exclusion, ScreeningReport};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The evaluation of one campaign on one net version.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct Evaluation {
    /// Campaign name from the protocol.
    pub campaign: String,
    /// Id of the net version used.
    pub net_id: String,
    /// Name of the net version used.
    pub net_name: String,
    /// Source of the heading input, if one was given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_source: Option<String>,
    /// The shaft head: station, far targets, β.
    pub head: EndResult,
    /// The shaft foot.
    pub foot: EndResult,
    /// Reduced direction set measurements (raw protocols only).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_measurements: Vec<ReducedSetMeasurement>,
    /// Every run of the protocol, in run order, with its exclusions.
    pub runs: Vec<RunResult>,
    /// The transfer with every run that has angles, whatever the screening says.
    pub all_runs: TransferResult,
    /// The transfer with the runs that pass the screening.
    pub screened: TransferResult,
    /// What the screening did.
    pub screening: ScreeningReport,
    /// The gyro budget (7.1).
    pub gyro_budget: GyroBudgetResult,
    /// The INS + autocollimation budget (7.7).
    pub ins_budget: InsBudgetResult,
    /// Comparison of the screened mean deviation with the gyro (7.8)–(7.13); `None` when
    /// disabled or when no run passed the screening.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gyro_comparison: Option<WelchComparison>,
    /// Things worth a look that did not stop the evaluation.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub warnings: Vec<String>,
}

/// One end of the shaft in the result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EndResult {
    /// Station point id.
    pub station: String,
    /// Its far targets.
    pub far_targets: Vec<FarTargetResult>,
}

/// A far target in the result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FarTargetResult {
    /// Point id.
    pub point: String,
    /// Grid bearing station → far target from the net, gon (Tables 7.4, 7.9).
    pub bearing_gon: f64,
    /// Grid distance, metres.
    pub distance_m: f64,
    /// β = r_anchor − r_far target, gon (7.5).
    pub beta_gon: f64,
    /// σ of β (of the mean over the sets, (6.26)), mgon, when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_sd_mgon: Option<f64>,
    /// Number of sets β was averaged over (raw protocols).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub beta_sets: Option<usize>,
    /// Where β comes from (set measurement ids or the reduced value's source).
    pub beta_source: String,
    /// t_FZ + β: grid bearing of the line of sight to the anchor mirror by this far
    /// target, gon (7.6; "t_Reflektor" of Table 7.10).
    pub anchor_bearing_gon: f64,
}

/// One run in the result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunResult {
    /// Run number.
    pub number: u32,
    /// Where the run's angles come from.
    pub angles_source: String,
    /// The descent, when anything is known about it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descent: Option<TravelResult>,
    /// The ascent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ascent: Option<TravelResult>,
    /// Per reflector: α, the re-seat correction, Ψ and ΔΨ.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub reflectors: Vec<RunReflectorResult>,
    /// ΔΨ of the run averaged over its reflectors, gon; `None` without per-run angles.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub delta_psi_gon: Option<f64>,
    /// Every reason the run is excluded from the screened result.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exclusions: Vec<Exclusion>,
    /// Whether the run is in `all_runs`.
    pub in_all_runs: bool,
    /// Whether the run is in `screened`.
    pub in_screened: bool,
}

/// A travel in the result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TravelResult {
    /// Departure, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub depart_s: Option<f64>,
    /// Arrival, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arrive_s: Option<f64>,
    /// Duration, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
    /// Heading change (after − before), degrees, clockwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_change_deg: Option<f64>,
    /// Its standard deviation, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_change_sd_deg: Option<f64>,
    /// Where the heading change comes from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub heading_source: Option<String>,
}

/// One reflector in one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunReflectorResult {
    /// The reflector.
    pub reflector: Reflector,
    /// α_o^i = r_reflector − r_anchor at the head before the descent, gon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_head_before_gon: Option<f64>,
    /// α_o^{i+1} at the head after the ascent, gon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_head_after_gon: Option<f64>,
    /// α_u^i at the foot, gon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub alpha_foot_gon: Option<f64>,
    /// The re-seat correction r_o^i − r_o^{i+1} = α_o^i − α_o^{i+1}, mgon (7.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reseat_correction_mgon: Option<f64>,
    /// Ψ = ½ (Ψ_ab − Ψ_auf^korr), gon (7.2).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi_gon: Option<f64>,
    /// σ of Ψ from the heading changes' and α's standard deviations, mgon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub psi_sd_mgon: Option<f64>,
    /// ΔΨ = α_o + Ψ − α_u, gon (7.4).
    pub delta_psi_gon: f64,
}

/// Which ΔΨ a summary row uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum TransferReflector {
    /// The plane mirror.
    PlateMirror,
    /// The GAP1.
    Gap1,
    /// Both reflectors: the mean of their means.
    Combined,
}

impl TransferReflector {
    /// Stable snake_case name, as in JSON and CSV.
    pub fn name(self) -> &'static str {
        match self {
            TransferReflector::PlateMirror => "plate_mirror",
            TransferReflector::Gap1 => "gap1",
            TransferReflector::Combined => "combined",
        }
    }
}

impl From<Reflector> for TransferReflector {
    fn from(r: Reflector) -> Self {
        match r {
            Reflector::PlateMirror => TransferReflector::PlateMirror,
            Reflector::Gap1 => TransferReflector::Gap1,
        }
    }
}

/// The transfer over a selection of runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TransferResult {
    /// The runs used.
    pub runs: Vec<u32>,
    /// ΔΨ per reflector and combined (Table 7.5).
    pub delta_psi: Vec<DeltaPsiSummary>,
    /// t_u and its deviation for every head far target × foot far target × reflector
    /// (Tables 7.7, 7.10).
    pub foot_bearings: Vec<FootBearing>,
    /// Mean deviation over the far-target pairs with the combined ΔΨ, mgon; `None` when no
    /// run is used.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mean_deviation_mgon: Option<f64>,
}

/// ΔΨ of one reflector (or combined) over the runs of a selection.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct DeltaPsiSummary {
    /// Reflector or combined.
    pub reflector: TransferReflector,
    /// Number of runs.
    pub runs: usize,
    /// Mean ΔΨ, gon.
    pub delta_psi_gon: f64,
    /// σ of one run's ΔΨ (6.25), mgon.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd_mgon: Option<f64>,
    /// σ of the mean (6.26), mgon. Combined: from the scatter of the runs' ΔΨ averaged over
    /// both reflectors, which keeps the error they share through Ψ.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd_mean_mgon: Option<f64>,
    /// Combined only: ½ √(σ_mean,mirror² + σ_mean,GAP1²), the seed's convention (Table
    /// 7.5: 0.0021 gon), which treats the reflectors as independent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd_mean_if_independent_mgon: Option<f64>,
    /// Mean deviation of t_u from the net over the far-target pairs, mgon.
    pub mean_deviation_mgon: f64,
    /// Where the values come from (`runs` or a published pooled value's source).
    pub source: String,
}

/// t_u for one pair of far targets and one reflector.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct FootBearing {
    /// Reflector or combined.
    pub reflector: TransferReflector,
    /// Head far target.
    pub head_far_target: String,
    /// Foot far target.
    pub foot_far_target: String,
    /// t_o = t_FZ,o + β_o, gon.
    pub anchor_bearing_gon: f64,
    /// ΔΨ, gon.
    pub delta_psi_gon: f64,
    /// β_u, gon.
    pub beta_foot_gon: f64,
    /// t_u = t_o + ΔΨ − β_u (7.3), gon.
    pub bearing_gon: f64,
    /// Bearing station → foot far target from the net, gon.
    pub net_bearing_gon: f64,
    /// t_u − net bearing, mgon.
    pub deviation_mgon: f64,
    /// σ of t_u from σ(β_o), σ(ΔΨ mean) and σ(β_u), mgon, when all are known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sd_mgon: Option<f64>,
}

/// The gyro budget with its total.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GyroBudgetResult {
    /// The terms used.
    pub terms: GyroBudget,
    /// σ_gesamt (7.1), mgon.
    pub total_mgon: f64,
}

/// The INS budget with its total.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct InsBudgetResult {
    /// The terms used.
    pub terms: InsBudget,
    /// σ_gesamt (7.7), mgon.
    pub total_mgon: f64,
}
