//! The survey half of a simulated campaign: the net and the measurement protocol that a
//! surveying team would have written while the simulated cage went up and down the shaft.
//!
//! This bridges the navigation simulator's truth ([`CampaignTruth`]: the plate's attitude
//! at every stop, the runs, the travel times) to a normal [`Protocol`] with raw direction
//! sets, so a simulated campaign can go through exactly the path of a user's upload and
//! its evaluation has a known answer.
//!
//! # Geometry
//!
//! - Head and foot stations, their far targets and the two anchor mirrors are points in
//!   the project grid (E, N in metres). The anchor mirror is set up square to the station:
//!   the autocollimation line of sight is the grid bearing from the station to the mirror.
//! - The plate reflectors (plane mirror, levelled GAP1) are fixed on the plate with the
//!   IMU. Their autocollimation line of sight is a horizontal vector fixed in the body
//!   frame (x forward, y right, z down), at `plate_mirror_body_gon` (resp.
//!   `gap1_body_gon`) clockwise from body x. Its direction in the local-level frame is
//!   `C_b^n m_b` with the plate's true roll, pitch and heading at that stop (seed (3.9)),
//!   so the readings follow the plate through every re-seat rotation, and its tilt too:
//!   the azimuth of a tilted body vector differs from heading + offset by second-order
//!   terms (φ·θ ≈ 1e-5 rad at the default tilts), which is real and stays in the
//!   readings. Both theodolites look along the same body-fixed direction.
//! - The IMU's headings are true (geodetic) headings; theodolite bearings are grid
//!   bearings. Grid bearing = true azimuth − γ (the meridian convergence,
//!   `grid_convergence_gon`). Head and foot lie on one vertical within centimetres, where
//!   γ differs by ~1e-9 rad, so γ drops out of Ψ; it is applied so that the numbers look
//!   like a real campaign's.
//!
//! # Theodolite
//!
//! Every set measurement has `sets` sets in faces I and II with `pointings` repeated
//! pointings per target and face. A reading is
//! `bearing − orientation_k ± c + e_set + e_pointing` (face II adds 200 gon and has −c),
//! with a random circle orientation per measurement shifted by 200/n gon from set to set,
//! the collimation error c, a per-set error of each target shared by both faces
//! (centring, lateral refraction) and independent pointing noise; then rounded to the
//! instrument's resolution (0.01 mgon, the last GSI digit), so the protocol round-trips
//! through GSI exactly. Zenith angles tell the faces apart (face I below 200 gon).
//!
//! The head sets are measured in every head stop (before run 1 during the alignment, then
//! after each ascent); the foot sets in every foot stop. The unlevelled GAP1 is read in
//! face I at the head only, with its levelling error, as a check that the evaluation must
//! not use.
//!
//! # Truth
//!
//! The true grid bearing of every foot far target follows from the coordinates. The net
//! written can carry a known rotation of the foot far targets about the foot station
//! (`net_foot_rotation_mgon`), so that the evaluation's deviation from the net is known:
//! minus that rotation.

use crate::geodesy::grid::grid_bearing;
use crate::nav::attitude::{Euler, c_b_n_from_euler};
use crate::nav::sim::{CampaignTruth, Location};
use crate::nav::solution::StationarySummary;
use crate::survey::gsi::{GsiError, GsiImportOptions, GsiWriteOptions, read_set_measurement};
use crate::survey::net::{Net, NetPoint};
use crate::survey::protocol::{
    Face, FarTarget, Pointing, Protocol, Reading, Run, RunAngles, SetMeasurement, ShaftEnd, Target,
    Travel,
};
use crate::units::{Angle, RAD_PER_DEG};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// A point of the simulated net.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct SurveyPoint {
    /// Point id (at most 8 characters, to fit a GSI-8 word).
    pub id: String,
    /// Easting (Rechtswert), metres.
    pub e_m: f64,
    /// Northing (Hochwert), metres.
    pub n_m: f64,
}

/// The theodolites' errors.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct TheodoliteModel {
    /// σ of one pointing to a far target, mgon (TCA2003 class: 0.15 mgon).
    pub far_target_pointing_sd_mgon: f64,
    /// σ of one autocollimation pointing (mirrors, GAP1), mgon.
    pub autocollimation_pointing_sd_mgon: f64,
    /// σ of the error of one target in one set, shared by both faces and all pointings
    /// (centring, lateral refraction), mgon.
    pub set_sd_mgon: f64,
    /// Collimation error c, mgon (face I reads +c, face II −c).
    pub collimation_mgon: f64,
    /// Reading resolution, gon (GSI with 5 decimals: 1e-5 gon).
    pub reading_resolution_gon: f64,
}

impl Default for TheodoliteModel {
    fn default() -> Self {
        TheodoliteModel {
            far_target_pointing_sd_mgon: 0.15,
            autocollimation_pointing_sd_mgon: 0.1,
            set_sd_mgon: 0.1,
            collimation_mgon: 1.2,
            reading_resolution_gon: 1e-5,
        }
    }
}

impl TheodoliteModel {
    /// A perfect theodolite (only the collimation error, which the two faces remove, and
    /// the reading resolution).
    pub fn perfect() -> Self {
        TheodoliteModel {
            far_target_pointing_sd_mgon: 0.0,
            autocollimation_pointing_sd_mgon: 0.0,
            set_sd_mgon: 0.0,
            ..TheodoliteModel::default()
        }
    }
}

/// The survey of a simulated campaign: geometry, theodolite, and how the protocol is
/// written. `Default` is a Sedrun-like set-up: the seed's station and far-target
/// coordinates (Table 7.4, 7.8) under simulation ids, anchor mirrors that give the seed's
/// β_o ≈ 90.30 gon and β_u ≈ 115.00 gon, and so ΔΨ ≈ 23.47 gon (Table 7.5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct SurveySimConfig {
    /// Seed of the theodolite noise (independent of the IMU's).
    pub seed: u64,
    /// Campaign name written into the protocol.
    pub campaign: String,
    /// Id of the net version written.
    pub net_id: String,
    /// Name of the net version written.
    pub net_name: String,
    /// Theodolite station at the head.
    pub head_station: SurveyPoint,
    /// Far targets at the head.
    pub head_far_targets: Vec<SurveyPoint>,
    /// Anchor mirror at the head.
    pub head_anchor_mirror: SurveyPoint,
    /// Theodolite station at the foot.
    pub foot_station: SurveyPoint,
    /// Far targets at the foot.
    pub foot_far_targets: Vec<SurveyPoint>,
    /// Anchor mirror at the foot.
    pub foot_anchor_mirror: SurveyPoint,
    /// Meridian convergence γ: true azimuth − grid bearing, gon.
    pub grid_convergence_gon: f64,
    /// Line of sight to the plate mirror in the body frame, clockwise from body x, gon.
    pub plate_mirror_body_gon: f64,
    /// Line of sight to the levelled GAP1 in the body frame, clockwise from body x, gon.
    pub gap1_body_gon: f64,
    /// Error of the GAP1 reading before levelling (ch. 5), mgon.
    pub gap1_unlevelled_error_mgon: f64,
    /// Sets per set measurement.
    pub sets: u32,
    /// Repeated pointings per target, face and set.
    pub pointings: u32,
    /// The theodolites' errors.
    pub theodolite: TheodoliteModel,
    /// Rotation of the net's foot far targets about the foot station (clockwise), mgon:
    /// a known error of the net at the foot, which the transfer reveals as a deviation of
    /// minus this.
    pub net_foot_rotation_mgon: f64,
    /// Times in the protocol (travel windows, set measurements) are rounded to this, s,
    /// as a surveyor's watch gives them.
    pub time_resolution_s: f64,
}

impl Default for SurveySimConfig {
    fn default() -> Self {
        let p = |id: &str, e_m: f64, n_m: f64| SurveyPoint {
            id: id.into(),
            e_m,
            n_m,
        };
        let head = p("SKSIM", 1946.123, 9170.065);
        let foot = p("SFSIM", 1945.932, 9170.219);
        SurveySimConfig {
            seed: 1,
            campaign: "Simulated Sedrun-like campaign".into(),
            net_id: "simulated-sedrun".into(),
            net_name: "Simulated Sedrun net".into(),
            head_anchor_mirror: point_at(&head, "AMOSIM", Angle::from_gon(80.8317), 2.5),
            foot_anchor_mirror: point_at(&foot, "AMUSIM", Angle::from_gon(104.3051), 2.5),
            head_station: head,
            head_far_targets: vec![
                p("FZ1OSIM", 1917.107, 9363.669),
                p("FZ2OSIM", 1926.027, 9278.323),
            ],
            foot_station: foot,
            foot_far_targets: vec![
                p("FZ1USIM", 1885.833, 9524.574),
                p("FZ2USIM", 1885.824, 9522.452),
            ],
            grid_convergence_gon: 1.08,
            plate_mirror_body_gon: 300.0,
            gap1_body_gon: 303.0,
            gap1_unlevelled_error_mgon: 0.8,
            sets: 3,
            pointings: 5,
            theodolite: TheodoliteModel::default(),
            net_foot_rotation_mgon: 0.0,
            time_resolution_s: 1.0,
        }
    }
}

/// The point at `distance_m` from `from` along grid bearing `bearing`, rounded to 0.1 mm.
fn point_at(from: &SurveyPoint, id: &str, bearing: Angle, distance_m: f64) -> SurveyPoint {
    let round = |v: f64| (v * 1e4).round() / 1e4;
    SurveyPoint {
        id: id.into(),
        e_m: round(from.e_m + distance_m * bearing.sin()),
        n_m: round(from.n_m + distance_m * bearing.cos()),
    }
}

/// What the survey of a simulated campaign must find.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SurveyTruth {
    /// Grid bearing of the line of sight to the head anchor mirror, gon.
    pub anchor_head_gon: f64,
    /// Grid bearing of the line of sight to the foot anchor mirror, gon.
    pub anchor_foot_gon: f64,
    /// True inner accuracy angle between the anchor mirrors, ΔΨ = t_A,u − t_A,o (7.4),
    /// gon, [0, 400).
    pub delta_psi_gon: f64,
    /// True bearings from the foot station to each foot far target.
    pub foot_bearings: Vec<TrueFootBearing>,
    /// The deviation t_u − net bearing that an exact transfer reports, mgon.
    pub known_deviation_mgon: f64,
    /// Per run, the plate's true rotations as the theodolites see them.
    pub runs: Vec<RunSurveyTruth>,
}

/// The true bearing of one foot far target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TrueFootBearing {
    /// Foot far target id.
    pub point: String,
    /// True grid bearing foot station → far target (t_u), gon.
    pub bearing_gon: f64,
    /// The bearing from the net written (with `net_foot_rotation_mgon`), gon.
    pub net_bearing_gon: f64,
}

/// The plate's rotations in one run, from the lines of sight to the plate mirror.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunSurveyTruth {
    /// Run number in the protocol (1-based).
    pub number: u32,
    /// Ψ: change of the plate mirror's line of sight from the head (before the descent)
    /// to the foot, mgon.
    pub psi_mgon: f64,
    /// Re-seat rotation: the plate mirror's line of sight after the ascent minus before
    /// the descent, mgon.
    pub reseat_mgon: f64,
}

/// The survey of a simulated campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct SimulatedSurvey {
    /// The net version (stations, far targets, anchor mirrors).
    pub net: Net,
    /// The protocol with raw direction sets and the runs' travel windows (no headings:
    /// they come from the navigation).
    pub protocol: Protocol,
    /// What the evaluation must find.
    pub truth: SurveyTruth,
}

/// Why a survey cannot be simulated.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SurveySimError {
    /// A setting is unusable.
    #[error("survey simulation: {field}: {message}")]
    Invalid {
        /// The field.
        field: &'static str,
        /// What is wrong.
        message: String,
    },
    /// The truth lacks a stop the protocol needs.
    #[error("survey simulation: the campaign truth has no {what}")]
    Truth {
        /// What is missing.
        what: String,
    },
}

/// Id of the head set measurement before run `i` (1-based; `runs + 1` after the last).
pub fn head_set_id(i: u32) -> String {
    format!("H{i}")
}

/// Id of the foot set measurement of run `i` (1-based).
pub fn foot_set_id(i: u32) -> String {
    format!("F{i}")
}

/// Zenith angle of the far targets in face I, gon (nearly horizontal sights).
const FAR_TARGET_ZENITH_GON: f64 = 99.8765;

impl SurveySimConfig {
    fn validate(&self) -> Result<(), SurveySimError> {
        let bad =
            |field: &'static str, message: String| Err(SurveySimError::Invalid { field, message });
        if self.sets == 0 {
            return bad("sets", "at least one set is needed".into());
        }
        if self.pointings == 0 {
            return bad("pointings", "at least one pointing is needed".into());
        }
        if self.head_far_targets.is_empty() {
            return bad(
                "head_far_targets",
                "at least one far target is needed".into(),
            );
        }
        if self.foot_far_targets.is_empty() {
            return bad(
                "foot_far_targets",
                "at least one far target is needed".into(),
            );
        }
        let t = &self.theodolite;
        for (field, v) in [
            (
                "theodolite.far_target_pointing_sd_mgon",
                t.far_target_pointing_sd_mgon,
            ),
            (
                "theodolite.autocollimation_pointing_sd_mgon",
                t.autocollimation_pointing_sd_mgon,
            ),
            ("theodolite.set_sd_mgon", t.set_sd_mgon),
            (
                "theodolite.reading_resolution_gon",
                t.reading_resolution_gon,
            ),
            ("time_resolution_s", self.time_resolution_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, format!("{v} must be a non-negative number"));
            }
        }
        for (field, v) in [
            ("theodolite.collimation_mgon", t.collimation_mgon),
            ("grid_convergence_gon", self.grid_convergence_gon),
            ("plate_mirror_body_gon", self.plate_mirror_body_gon),
            ("gap1_body_gon", self.gap1_body_gon),
            (
                "gap1_unlevelled_error_mgon",
                self.gap1_unlevelled_error_mgon,
            ),
            ("net_foot_rotation_mgon", self.net_foot_rotation_mgon),
        ] {
            if !v.is_finite() {
                return bad(field, format!("{v} is not a finite number"));
            }
        }
        let all = [
            &self.head_station,
            &self.foot_station,
            &self.head_anchor_mirror,
        ]
        .into_iter()
        .chain([&self.foot_anchor_mirror])
        .chain(&self.head_far_targets)
        .chain(&self.foot_far_targets);
        let mut ids = std::collections::BTreeSet::new();
        for p in all {
            if p.id.is_empty() || p.id.len() > 8 || !p.id.is_ascii() || p.id.contains(' ') {
                return bad(
                    "points",
                    format!(
                        "point id {:?} must be 1–8 ASCII characters without blanks",
                        p.id
                    ),
                );
            }
            if !(p.e_m.is_finite() && p.n_m.is_finite()) {
                return bad(
                    "points",
                    format!("point {} has non-finite coordinates", p.id),
                );
            }
            if !ids.insert(p.id.as_str()) {
                return bad("points", format!("point id {} is used twice", p.id));
            }
        }
        for (station, targets) in [
            (&self.head_station, &self.head_far_targets),
            (&self.foot_station, &self.foot_far_targets),
        ] {
            for t in targets {
                if bearing(station, t).is_none() {
                    return bad(
                        "points",
                        format!("far target {} coincides with its station", t.id),
                    );
                }
            }
        }
        if bearing(&self.head_station, &self.head_anchor_mirror).is_none()
            || bearing(&self.foot_station, &self.foot_anchor_mirror).is_none()
        {
            return bad(
                "points",
                "an anchor mirror coincides with its station".into(),
            );
        }
        Ok(())
    }
}

fn bearing(from: &SurveyPoint, to: &SurveyPoint) -> Option<Angle> {
    grid_bearing(from.e_m, from.n_m, to.e_m, to.n_m)
}

/// Grid bearing and face-I zenith angle (gon) of a body-fixed horizontal line of sight at
/// `body` clockwise from body x, with the plate's attitude at a stop.
fn plate_sight(stop: &StationarySummary, body: Angle, convergence: Angle) -> (Angle, f64) {
    let c_b_n = c_b_n_from_euler(&Euler {
        roll_rad: stop.roll_deg * RAD_PER_DEG,
        pitch_rad: stop.pitch_deg * RAD_PER_DEG,
        heading_rad: stop.heading_deg * RAD_PER_DEG,
    });
    let m_n = c_b_n * Vector3::new(body.cos(), body.sin(), 0.0);
    let azimuth = Angle::from_rad(m_n.y.atan2(m_n.x));
    // z is down: a sight pointing down has a zenith angle above 100 gon.
    let zenith = Angle::from_rad((-m_n.z).clamp(-1.0, 1.0).acos()).gon();
    ((azimuth - convergence).direction(), zenith)
}

/// One target as a theodolite sees it in a set measurement.
struct Sighting {
    target: Target,
    bearing: Angle,
    zenith_gon: f64,
    pointing_sd: Angle,
    /// Added to every reading (the unlevelled GAP1's error).
    bias: Angle,
    single_face: bool,
}

struct Theodolite<'a> {
    config: &'a SurveySimConfig,
    rng: ChaCha20Rng,
}

impl Theodolite<'_> {
    fn normal(&mut self, sd: Angle) -> Angle {
        sd * self.rng.sample::<f64, _>(StandardNormal)
    }

    fn quantise(&self, a: Angle) -> f64 {
        let gon = a.direction().gon();
        let step = self.config.theodolite.reading_resolution_gon;
        // Dividing by the steps per gon gives the double nearest to the decimal reading,
        // which is what a GSI or JSON reader makes of its digits.
        let q = if step > 0.0 {
            let per_gon = (1.0 / step).round();
            (gon * per_gon).round() / per_gon
        } else {
            gon
        };
        if q >= 400.0 { 0.0 } else { q }
    }

    fn measure(
        &mut self,
        id: String,
        station: &str,
        time_s: f64,
        sightings: &[Sighting],
    ) -> SetMeasurement {
        let t = self.config.theodolite.clone();
        let sets = self.config.sets;
        let orientation = Angle::from_gon(400.0 * self.rng.random::<f64>());
        let c = Angle::from_mgon(t.collimation_mgon);
        let mut readings = Vec::new();
        for set in 1..=sets {
            let shift = Angle::from_gon(200.0 / f64::from(sets) * f64::from(set - 1));
            let set_errors: Vec<Angle> = sightings
                .iter()
                .map(|_| self.normal(Angle::from_mgon(t.set_sd_mgon)))
                .collect();
            let order_one: Vec<usize> = (0..sightings.len()).collect();
            let order_two: Vec<usize> = (0..sightings.len())
                .rev()
                .filter(|&k| !sightings[k].single_face)
                .collect();
            for (face, order) in [(Face::One, order_one), (Face::Two, order_two)] {
                for k in order {
                    let s = &sightings[k];
                    let base = s.bearing - orientation - shift + s.bias + set_errors[k];
                    let (hz, z) = match face {
                        Face::One => (base + c, s.zenith_gon),
                        Face::Two => (base + Angle::HALF_CIRCLE - c, 400.0 - s.zenith_gon),
                    };
                    let z = self.quantise(Angle::from_gon(z));
                    let pointings = (0..self.config.pointings)
                        .map(|_| {
                            let noise = self.normal(s.pointing_sd);
                            Pointing::new(self.quantise(hz + noise), Some(z))
                        })
                        .collect();
                    readings.push(Reading {
                        set,
                        face,
                        target: s.target.clone(),
                        pointings,
                    });
                }
            }
        }
        SetMeasurement {
            id,
            station: station.to_owned(),
            time_s: Some(time_s),
            instrument_height_m: None,
            single_face: false,
            single_face_targets: sightings
                .iter()
                .filter(|s| s.single_face)
                .map(|s| s.target.clone())
                .collect(),
            reference: None,
            readings,
        }
    }
}

/// Write the survey of a simulated campaign: the net and the protocol whose direction
/// sets agree with the plate's attitude at every stop of `truth`.
pub fn simulate_survey(
    truth: &CampaignTruth,
    config: &SurveySimConfig,
) -> Result<SimulatedSurvey, SurveySimError> {
    config.validate()?;
    let convergence = Angle::from_gon(config.grid_convergence_gon);
    let th = &config.theodolite;
    let far_sd = Angle::from_mgon(th.far_target_pointing_sd_mgon);
    let ac_sd = Angle::from_mgon(th.autocollimation_pointing_sd_mgon);
    let anchor_head = bearing(&config.head_station, &config.head_anchor_mirror).unwrap_or_default();
    let anchor_foot = bearing(&config.foot_station, &config.foot_anchor_mirror).unwrap_or_default();
    let mirror_body = Angle::from_gon(config.plate_mirror_body_gon);
    let gap1_body = Angle::from_gon(config.gap1_body_gon);
    let round_time = |t: f64| {
        let r = config.time_resolution_s;
        if r > 0.0 { (t / r).round() * r } else { t }
    };

    let sightings = |stop: &StationarySummary, head: bool| -> Vec<Sighting> {
        let (station, targets, anchor) = if head {
            (&config.head_station, &config.head_far_targets, anchor_head)
        } else {
            (&config.foot_station, &config.foot_far_targets, anchor_foot)
        };
        let mut v: Vec<Sighting> = targets
            .iter()
            .map(|t| Sighting {
                target: Target::FarTarget {
                    point: t.id.clone(),
                },
                bearing: bearing(station, t).unwrap_or_default(),
                zenith_gon: FAR_TARGET_ZENITH_GON,
                pointing_sd: far_sd,
                bias: Angle::ZERO,
                single_face: false,
            })
            .collect();
        v.push(Sighting {
            target: Target::AnchorMirror,
            bearing: anchor,
            zenith_gon: 100.0,
            pointing_sd: ac_sd,
            bias: Angle::ZERO,
            single_face: false,
        });
        let (mirror, mirror_z) = plate_sight(stop, mirror_body, convergence);
        v.push(Sighting {
            target: Target::PlateMirror,
            bearing: mirror,
            zenith_gon: mirror_z,
            pointing_sd: ac_sd,
            bias: Angle::ZERO,
            single_face: false,
        });
        let (gap1, gap1_z) = plate_sight(stop, gap1_body, convergence);
        if head {
            v.push(Sighting {
                target: Target::Gap1Unlevelled,
                bearing: gap1,
                zenith_gon: gap1_z,
                pointing_sd: ac_sd,
                bias: Angle::from_mgon(config.gap1_unlevelled_error_mgon),
                single_face: true,
            });
        }
        v.push(Sighting {
            target: Target::Gap1Levelled,
            bearing: gap1,
            zenith_gon: gap1_z,
            pointing_sd: ac_sd,
            bias: Angle::ZERO,
            single_face: false,
        });
        v
    };

    let stop = |index: usize, what: &str| -> Result<&StationarySummary, SurveySimError> {
        truth
            .stationary
            .get(index)
            .ok_or_else(|| SurveySimError::Truth {
                what: format!("stationary period {index} ({what})"),
            })
    };
    let travel = |index: usize| {
        truth
            .travels
            .get(index)
            .ok_or_else(|| SurveySimError::Truth {
                what: format!("travel {index}"),
            })
    };
    // The set measurement in the middle of the stop, when the cage is clamped.
    let mid = |s: &StationarySummary| round_time(0.5 * (s.start_s + s.end_s));

    let mut theodolite = Theodolite {
        config,
        rng: ChaCha20Rng::seed_from_u64(config.seed ^ 0x7e0d_011e),
    };
    let mut sets = Vec::new();
    let mut runs = Vec::new();
    let mut run_truths = Vec::new();
    if truth.runs.is_empty() {
        return Err(SurveySimError::Truth { what: "run".into() });
    }
    let first = stop(truth.runs[0].head_before, "head before run 1")?;
    if truth
        .stops
        .iter()
        .any(|s| s.stationary == truth.runs[0].head_before && s.location != Location::Head)
    {
        return Err(SurveySimError::Truth {
            what: "head stop before run 1".into(),
        });
    }
    sets.push(theodolite.measure(
        head_set_id(1),
        &config.head_station.id,
        mid(first),
        &sightings(first, true),
    ));
    for (k, run) in truth.runs.iter().enumerate() {
        let number = k as u32 + 1;
        let head_before = stop(run.head_before, "head stop")?;
        let foot = stop(run.foot, "foot stop")?;
        let head_after = stop(run.head_after, "head stop")?;
        sets.push(theodolite.measure(
            foot_set_id(number),
            &config.foot_station.id,
            mid(foot),
            &sightings(foot, false),
        ));
        sets.push(theodolite.measure(
            head_set_id(number + 1),
            &config.head_station.id,
            mid(head_after),
            &sightings(head_after, true),
        ));
        let (descent, ascent) = (travel(run.descent)?, travel(run.ascent)?);
        runs.push(Run {
            number,
            descent: Travel {
                depart_s: Some(round_time(descent.depart_s)),
                arrive_s: Some(round_time(descent.arrive_s)),
                ..Travel::default()
            },
            ascent: Travel {
                depart_s: Some(round_time(ascent.depart_s)),
                arrive_s: Some(round_time(ascent.arrive_s)),
                ..Travel::default()
            },
            angles: Some(RunAngles::Sets {
                head_before: head_set_id(number),
                foot: foot_set_id(number),
                head_after: head_set_id(number + 1),
            }),
            exclusion: None,
        });
        let sight = |s: &StationarySummary| plate_sight(s, mirror_body, convergence).0;
        run_truths.push(RunSurveyTruth {
            number,
            psi_mgon: (sight(foot) - sight(head_before)).difference().mgon(),
            reseat_mgon: (sight(head_after) - sight(head_before)).difference().mgon(),
        });
    }

    let net_point = |p: &SurveyPoint, e_m: f64, n_m: f64, what: &str| NetPoint {
        id: p.id.clone(),
        e_m,
        n_m,
        h_m: None,
        sd_e_m: None,
        sd_n_m: None,
        sd_h_m: None,
        description: Some(what.into()),
    };
    // Rotating the foot far targets clockwise (as bearings count) about the foot station.
    let rotated = |p: &SurveyPoint| {
        let s = &config.foot_station;
        let (de, dn) = (p.e_m - s.e_m, p.n_m - s.n_m);
        let a = Angle::from_mgon(config.net_foot_rotation_mgon);
        (
            s.e_m + de * a.cos() + dn * a.sin(),
            s.n_m - de * a.sin() + dn * a.cos(),
        )
    };
    let mut points = vec![
        net_point(
            &config.head_station,
            config.head_station.e_m,
            config.head_station.n_m,
            "simulated theodolite station at the shaft head",
        ),
        net_point(
            &config.foot_station,
            config.foot_station.e_m,
            config.foot_station.n_m,
            "simulated theodolite station at the shaft foot",
        ),
        net_point(
            &config.head_anchor_mirror,
            config.head_anchor_mirror.e_m,
            config.head_anchor_mirror.n_m,
            "simulated anchor mirror at the head (set square to the station)",
        ),
        net_point(
            &config.foot_anchor_mirror,
            config.foot_anchor_mirror.e_m,
            config.foot_anchor_mirror.n_m,
            "simulated anchor mirror at the foot (set square to the station)",
        ),
    ];
    for p in &config.head_far_targets {
        points.push(net_point(
            p,
            p.e_m,
            p.n_m,
            "simulated far target at the head",
        ));
    }
    let mut foot_bearings = Vec::new();
    for p in &config.foot_far_targets {
        let (e, n) = rotated(p);
        points.push(net_point(p, e, n, "simulated far target at the foot"));
        let s = &config.foot_station;
        foot_bearings.push(TrueFootBearing {
            point: p.id.clone(),
            bearing_gon: bearing(s, p).unwrap_or_default().gon(),
            net_bearing_gon: grid_bearing(s.e_m, s.n_m, e, n).unwrap_or_default().gon(),
        });
    }
    let rotation_note = if config.net_foot_rotation_mgon == 0.0 {
        String::new()
    } else {
        format!(
            " The foot far targets are rotated by {} mgon about the foot station, a known error of this net.",
            config.net_foot_rotation_mgon
        )
    };
    let net = Net {
        id: config.net_id.clone(),
        name: config.net_name.clone(),
        description: format!(
            "Net of a simulated campaign (bearing-transfer pipeline::simulated_survey), with the seed's Sedrun station and far-target coordinates under simulation ids.{rotation_note}"
        ),
        supersedes: None,
        points,
    };
    let end = |station: &SurveyPoint, targets: &[SurveyPoint]| ShaftEnd {
        station: station.id.clone(),
        far_targets: targets
            .iter()
            .map(|p| FarTarget {
                point: p.id.clone(),
                beta: None,
            })
            .collect(),
        connection_sets: vec![],
    };
    let protocol = Protocol {
        campaign: config.campaign.clone(),
        date: None,
        time_scale: Some(truth.time_base.clone()),
        notes: Some(format!(
            "Simulated: {} runs, {} sets × 2 faces × {} pointings per set measurement, theodolite seed {}, IMU seed {}.",
            truth.runs.len(),
            config.sets,
            config.pointings,
            config.seed,
            truth.config.seed
        )),
        head: end(&config.head_station, &config.head_far_targets),
        foot: end(&config.foot_station, &config.foot_far_targets),
        set_measurements: sets,
        runs,
        pooled_delta_psi: None,
    };
    let delta_psi = (anchor_foot - anchor_head).direction();
    Ok(SimulatedSurvey {
        net,
        protocol,
        truth: SurveyTruth {
            anchor_head_gon: anchor_head.gon(),
            anchor_foot_gon: anchor_foot.gon(),
            delta_psi_gon: delta_psi.gon(),
            foot_bearings,
            known_deviation_mgon: -config.net_foot_rotation_mgon,
            runs: run_truths,
        },
    })
}

/// The set measurements of a protocol as Leica GSI text, one file per measurement, named
/// by measurement id, with what the importer needs to read them back.
pub fn protocol_gsi(
    protocol: &Protocol,
    options: &GsiWriteOptions,
) -> Result<Vec<GsiSetFile>, GsiError> {
    protocol
        .set_measurements
        .iter()
        .map(|m| {
            Ok(GsiSetFile {
                text: crate::survey::gsi::write_set_measurement(m, options)?,
                import: GsiImportOptions {
                    id: m.id.clone(),
                    station: m.station.clone(),
                    time_s: m.time_s,
                    single_face: m.single_face,
                    single_face_targets: m.single_face_targets.clone(),
                    target_names: options.target_names.clone(),
                },
            })
        })
        .collect()
}

/// One set measurement as GSI text.
#[derive(Clone, Debug, PartialEq)]
pub struct GsiSetFile {
    /// The GSI text.
    pub text: String,
    /// The options that read it back into the same set measurement.
    pub import: GsiImportOptions,
}

impl GsiSetFile {
    /// Read the text back.
    pub fn read(&self) -> Result<SetMeasurement, GsiError> {
        read_set_measurement(&self.text, &self.import).map(|i| i.measurement)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::sim::{CampaignConfig, Simulation};
    use crate::pipeline::travels::{Candidate, heading_input, match_travels};
    use crate::survey::gsi::GsiWriteOptions;
    use crate::survey::result::TransferReflector;
    use crate::survey::{Evaluation, EvaluationParams, evaluate};

    fn truth(config: CampaignConfig) -> CampaignTruth {
        // Planning and the truth need no samples: this is fast.
        Simulation::new(config).unwrap().truth()
    }

    fn campaign(runs: usize, seed: u64) -> CampaignConfig {
        CampaignConfig {
            seed,
            runs,
            alignment_s: 600.0,
            reseat_head_sd_mgon: 5.0,
            ..CampaignConfig::default()
        }
    }

    /// Evaluate with the true heading changes of the simulator, as a perfect IMU gives.
    fn evaluate_with_truth(truth: &CampaignTruth, survey: &SimulatedSurvey) -> Evaluation {
        let matches = match_travels(&survey.protocol, &truth.travels).unwrap();
        let candidates: Vec<Candidate> = truth.travels.iter().map(Candidate::delivered).collect();
        let headings = heading_input("truth", &candidates, &matches);
        evaluate(
            &survey.net,
            &survey.protocol,
            Some(&headings),
            &EvaluationParams::default(),
        )
        .unwrap()
    }

    fn combined_deviations(e: &Evaluation) -> Vec<f64> {
        e.all_runs
            .foot_bearings
            .iter()
            .filter(|b| b.reflector == TransferReflector::Combined)
            .map(|b| b.deviation_mgon)
            .collect()
    }

    /// A perfect theodolite and perfect heading changes reproduce the known deviation of
    /// the net for every far-target pair, through re-seat rotations of 5 mgon: only the
    /// reading resolution (0.01 mgon) and the plate's tilt (the azimuth of a tilted
    /// mirror normal is not heading + offset to second order) remain.
    #[test]
    fn perfect_readings_reproduce_the_known_t_u() {
        let t = truth(campaign(3, 5));
        let config = SurveySimConfig {
            theodolite: TheodoliteModel::perfect(),
            net_foot_rotation_mgon: 1.7,
            ..SurveySimConfig::default()
        };
        let survey = simulate_survey(&t, &config).unwrap();
        assert_eq!(survey.truth.known_deviation_mgon, -1.7);
        assert!(survey.truth.runs.iter().any(|r| r.reseat_mgon.abs() > 2.0));
        let e = evaluate_with_truth(&t, &survey);
        let deviations = combined_deviations(&e);
        assert_eq!(deviations.len(), 4, "2 head × 2 foot far targets");
        for d in deviations {
            assert!((d + 1.7).abs() < 0.02, "deviation {d} mgon, expected -1.7");
        }
        // ΔΨ is the angle between the anchor mirrors, whatever the plate did.
        let combined = e
            .all_runs
            .delta_psi
            .iter()
            .find(|s| s.reflector == TransferReflector::Combined)
            .unwrap();
        assert!(
            (combined.delta_psi_gon - survey.truth.delta_psi_gon).abs() * 1e3 < 0.02,
            "{} vs {}",
            combined.delta_psi_gon,
            survey.truth.delta_psi_gon
        );
        // Sedrun-like: the seed's β_o ≈ 90.30 and β_u ≈ 115.00 gon, ΔΨ ≈ 23.47 gon.
        assert!((survey.truth.delta_psi_gon - 23.4734).abs() < 2e-3);
        let beta = |end: &crate::survey::result::EndResult| end.far_targets[0].beta_gon;
        assert!((beta(&e.head) - 90.30).abs() < 0.01, "{}", beta(&e.head));
        assert!((beta(&e.foot) - 115.00).abs() < 0.01, "{}", beta(&e.foot));
    }

    /// Without tilt the plate mirror's line of sight turns exactly with the heading, and
    /// the re-seat rotation measured by the head sets is the simulator's.
    #[test]
    fn untilted_plate_gives_the_simulators_reseat_rotations() {
        let t = truth(CampaignConfig {
            roll_deg: 0.0,
            pitch_deg: 0.0,
            tilt_waves: vec![],
            reseat_tilt_sd_mgon: 0.0,
            ..campaign(3, 9)
        });
        let config = SurveySimConfig {
            theodolite: TheodoliteModel::perfect(),
            ..SurveySimConfig::default()
        };
        let survey = simulate_survey(&t, &config).unwrap();
        for (run, sim) in survey.truth.runs.iter().zip(&t.runs) {
            assert!((run.reseat_mgon - sim.reseat_rotation_mgon).abs() < 1e-6);
        }
        let e = evaluate_with_truth(&t, &survey);
        for run in &e.runs {
            let sim = &t.runs[run.number as usize - 1];
            for r in &run.reflectors {
                // r_o^i − r_o^{i+1} = −δ, to the reading resolution.
                let correction = r.reseat_correction_mgon.unwrap();
                assert!(
                    (correction + sim.reseat_rotation_mgon).abs() < 0.01,
                    "run {}: {correction} vs {}",
                    run.number,
                    sim.reseat_rotation_mgon
                );
            }
        }
        for d in combined_deviations(&e) {
            assert!(d.abs() < 0.01, "deviation {d} mgon");
        }
    }

    /// With theodolite noise the transfer scatters by about what the noise explains, and
    /// the sets carry faces, repeated pointings, the collimation and a single-face check.
    #[test]
    fn theodolite_noise_stays_within_its_budget() {
        let t = truth(campaign(4, 3));
        let survey = simulate_survey(&t, &SurveySimConfig::default()).unwrap();
        let m = &survey.protocol.set_measurements[0];
        assert_eq!(m.id, "H1");
        assert_eq!(m.single_face_targets, vec![Target::Gap1Unlevelled]);
        assert!(m.readings.iter().all(|r| r.pointings.len() == 5));
        assert_eq!(m.readings.iter().map(|r| r.set).max(), Some(3));
        let e = evaluate_with_truth(&t, &survey);
        let face = e.set_measurements[0].face_difference_mgon.unwrap();
        assert!((face - 2.4).abs() < 0.2, "2c = {face} mgon");
        assert!(
            e.set_measurements
                .iter()
                .all(|s| s.collimation_check_passed)
        );
        // σ of one run's ΔΨ from α_o and α_u: each α is the mean over 3 sets of a
        // difference of two autocollimation directions with σ² = 0.1² + 0.1²/10 mgon²
        // (set error, then 5 pointings × 2 faces): σ(α) ≈ 0.086 mgon, σ(ΔΨ) ≈ 0.12 mgon
        // with Ψ's re-seat correction. t_u also carries β_o and β_u.
        for b in e
            .all_runs
            .foot_bearings
            .iter()
            .filter(|b| b.reflector == TransferReflector::Combined)
        {
            let sd = b.sd_mgon.unwrap();
            assert!(sd > 0.02 && sd < 0.3, "σ(t_u) = {sd} mgon");
            assert!(b.deviation_mgon.abs() < 4.0 * sd.max(0.05), "{b:?}");
        }
    }

    #[test]
    fn protocol_round_trips_through_json_and_gsi() {
        let t = truth(campaign(2, 4));
        let survey = simulate_survey(&t, &SurveySimConfig::default()).unwrap();
        let json = serde_json::to_string(&survey.protocol).unwrap();
        let back: Protocol = serde_json::from_str(&json).unwrap();
        assert_eq!(back, survey.protocol);
        let files = protocol_gsi(&survey.protocol, &GsiWriteOptions::default()).unwrap();
        assert_eq!(files.len(), survey.protocol.set_measurements.len());
        for (file, m) in files.iter().zip(&survey.protocol.set_measurements) {
            assert_eq!(&file.read().unwrap(), m, "set measurement {}", m.id);
        }
        let net: Net = serde_json::from_str(&serde_json::to_string(&survey.net).unwrap()).unwrap();
        assert_eq!(net, survey.net);
    }

    #[test]
    fn bad_settings_name_the_field() {
        let t = truth(campaign(1, 4));
        let e = simulate_survey(
            &t,
            &SurveySimConfig {
                sets: 0,
                ..SurveySimConfig::default()
            },
        )
        .unwrap_err();
        assert!(e.to_string().contains("sets"), "{e}");
        let mut config = SurveySimConfig::default();
        config.foot_far_targets[0].id = "TOO-LONG-ID".into();
        let e = simulate_survey(&t, &config).unwrap_err();
        assert!(e.to_string().contains("TOO-LONG-ID"), "{e}");
        let mut config = SurveySimConfig::default();
        config.theodolite.set_sd_mgon = f64::NAN;
        let e = simulate_survey(&t, &config).unwrap_err();
        assert!(e.to_string().contains("set_sd_mgon"), "{e}");
    }
}
