//! The survey simulator: the net and the measurement protocol that a surveying team would
//! write while a cage went up and down the shaft, from the plate's attitude at every stop
//! ([`PlateSchedule`]) and the settings ([`SurveySimConfig`]). Its protocol has raw
//! direction sets, so a simulated campaign goes through exactly the path of a user's
//! files, and its evaluation has a known answer ([`SurveyTruth`]).
//!
//! The one schedule the library makes comes from the navigation simulator's truth
//! (`pipeline::simulated_campaign`, with the IMU record); the tests' synthetic example is
//! another configuration and schedule of the same simulator.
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

mod config;
pub mod field_files;
mod theodolite;

pub use config::{SurveyPoint, SurveySimConfig, TheodoliteModel, point_at};

use crate::geodesy::grid::grid_bearing;
use crate::survey::net::{Net, NetPoint};
use crate::survey::protocol::{FarTarget, Protocol, Run, RunAngles, ShaftEnd, Target, Travel};
use crate::units::Angle;
use config::bearing;
use serde::{Deserialize, Serialize};
use theodolite::{Sighting, Theodolite, plate_sight};
use utoipa::ToSchema;

/// Zenith angle of the far targets in face I, gon (nearly horizontal sights).
const FAR_TARGET_ZENITH_GON: f64 = 99.8765;

/// The plate at one stop of the cage: when, and its attitude, which the theodolites see
/// through the reflectors' lines of sight.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateStop {
    /// Start of the stop, s on the schedule's time base.
    pub start_s: f64,
    /// End of the stop, s.
    pub end_s: f64,
    /// Roll of the plate, degrees.
    pub roll_deg: f64,
    /// Pitch of the plate, degrees.
    pub pitch_deg: f64,
    /// Heading of the plate, degrees clockwise from true north (the IMU's heading).
    pub heading_deg: f64,
}

/// When a travel left and arrived, s on the schedule's time base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TravelWindow {
    /// Departure, s.
    pub depart_s: f64,
    /// Arrival, s.
    pub arrive_s: f64,
}

/// One run: its three stops (indices into [`PlateSchedule::stops`]) and its two travels.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateRun {
    /// The head stop before the descent.
    pub head_before: usize,
    /// The foot stop.
    pub foot: usize,
    /// The head stop after the ascent.
    pub head_after: usize,
    /// The descent.
    pub descent: TravelWindow,
    /// The ascent.
    pub ascent: TravelWindow,
}

/// What the simulated surveying team saw: the plate at every stop, and the runs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlateSchedule {
    /// What the times count (the protocol's time scale).
    pub time_base: String,
    /// Where the schedule comes from, for the protocol's notes (e.g. `IMU seed 5`).
    pub origin: String,
    /// The stops; the first run's `head_before` is at the head.
    pub stops: Vec<PlateStop>,
    /// The runs, in order.
    pub runs: Vec<PlateRun>,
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
    /// The schedule lacks a stop the protocol needs.
    #[error("survey simulation: the plate schedule has no {what}")]
    Schedule {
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

/// Write the survey of a simulated campaign: the net and the protocol whose direction
/// sets agree with the plate's attitude at every stop of `schedule`.
pub fn simulate_survey(
    schedule: &PlateSchedule,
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

    let sightings = |stop: &PlateStop, head: bool| -> Vec<Sighting> {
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

    let stop = |index: usize, what: &str| -> Result<&PlateStop, SurveySimError> {
        schedule
            .stops
            .get(index)
            .ok_or_else(|| SurveySimError::Schedule {
                what: format!("stationary period {index} ({what})"),
            })
    };
    // The set measurement in the middle of the stop, when the cage is clamped.
    let mid = |s: &PlateStop| round_time(0.5 * (s.start_s + s.end_s));

    let mut theodolite = Theodolite::new(config);
    let mut sets = Vec::new();
    let mut runs = Vec::new();
    let mut run_truths = Vec::new();
    if schedule.runs.is_empty() {
        return Err(SurveySimError::Schedule { what: "run".into() });
    }
    let first = stop(schedule.runs[0].head_before, "head before run 1")?;
    sets.push(theodolite.measure(
        head_set_id(1),
        &config.head_station.id,
        mid(first),
        &sightings(first, true),
    ));
    for (k, run) in schedule.runs.iter().enumerate() {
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
        let (descent, ascent) = (&run.descent, &run.ascent);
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
        let sight = |s: &PlateStop| plate_sight(s, mirror_body, convergence).0;
        run_truths.push(RunSurveyTruth {
            number,
            psi_mgon: (sight(foot) - sight(head_before)).difference().mgon(),
            reseat_mgon: (sight(head_after) - sight(head_before)).difference().mgon(),
        });
    }

    let net_point = |p: &SurveyPoint, e_m: f64, n_m: f64, what: &str| NetPoint {
        description: Some(what.into()),
        ..NetPoint::new(p.id.clone(), e_m, n_m)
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
        description: format!("{}{rotation_note}", config.net_description),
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
        time_scale: Some(schedule.time_base.clone()),
        notes: Some(format!(
            "Simulated: {} runs, {} sets × 2 faces × {} pointings per set measurement, theodolite seed {}, {}.",
            schedule.runs.len(),
            config.sets,
            config.pointings,
            config.seed,
            schedule.origin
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

/// Schedules for the tests of the survey simulation and of what uses its protocols.
#[cfg(test)]
pub(crate) mod fixtures {
    use super::{PlateRun, PlateSchedule, PlateStop, TravelWindow};

    /// One run of an untilted plate turning by 9° (10 gon) down the shaft: stops of 100 s
    /// at head, foot and head again, travels of 50 s between them.
    pub(crate) fn one_run_schedule() -> PlateSchedule {
        let stop = |start_s: f64, heading_deg: f64| PlateStop {
            start_s,
            end_s: start_s + 100.0,
            roll_deg: 0.0,
            pitch_deg: 0.0,
            heading_deg,
        };
        let window = |depart_s: f64| TravelWindow {
            depart_s,
            arrive_s: depart_s + 50.0,
        };
        PlateSchedule {
            time_base: "s".into(),
            origin: "a test".into(),
            stops: vec![stop(0.0, 30.0), stop(150.0, 39.0), stop(300.0, 30.0)],
            runs: vec![PlateRun {
                head_before: 0,
                foot: 1,
                head_after: 2,
                descent: window(100.0),
                ascent: window(250.0),
            }],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::one_run_schedule;
    use super::*;
    use crate::survey::protocol::Face;

    #[test]
    fn a_pointing_pattern_spreads_the_pointings_and_keeps_their_mean() {
        let config = SurveySimConfig {
            pointings: 4,
            theodolite: TheodoliteModel {
                pointing_pattern_mgon: vec![0.3, -0.3],
                reading_resolution_gon: 0.0,
                ..TheodoliteModel::perfect()
            },
            ..SurveySimConfig::default()
        };
        let survey = simulate_survey(&one_run_schedule(), &config).unwrap();
        assert_eq!(
            survey
                .protocol
                .set_measurements
                .iter()
                .map(|m| m.id.as_str())
                .collect::<Vec<_>>(),
            ["H1", "F1", "H2"]
        );
        let reading = &survey.protocol.set_measurements[0].readings[0];
        assert_eq!(reading.face, Face::One);
        let hz: Vec<f64> = reading.pointings.iter().map(|p| p.hz_gon).collect();
        assert!(((hz[0] - hz[1]) * 1e3 - 0.6).abs() < 1e-9, "{hz:?}");
        assert!(((hz[0] - hz[2]) * 1e3).abs() < 1e-9, "{hz:?}");
        // The plate turned by 9° = 10 gon: the plate mirror's line of sight with it.
        let psi = survey.truth.runs[0].psi_mgon;
        assert!((psi - 10_000.0).abs() < 1e-6, "{psi}");
        assert_eq!(survey.protocol.runs[0].descent.depart_s, Some(100.0));
    }

    #[test]
    fn a_schedule_without_its_stops_is_refused() {
        let mut short = one_run_schedule();
        short.stops.truncate(2);
        let e = simulate_survey(&short, &SurveySimConfig::default()).unwrap_err();
        assert!(e.to_string().contains("stationary period 2"), "{e}");
        short.runs.clear();
        let e = simulate_survey(&short, &SurveySimConfig::default()).unwrap_err();
        assert!(e.to_string().contains("no run"), "{e}");
    }
}
