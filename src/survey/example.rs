//! A complete synthetic campaign generated from a known geometry: raw direction sets in
//! two faces with repeated pointings at both ends, the plate's headings over the runs, and
//! the heading input in both forms (per travel, and as an attitude table).
//!
//! Everything the evaluation must remove is in the readings: a collimation error, a
//! different circle orientation for every set, zero-mean pointing scatter, a plate that
//! re-seats rotated at the head after each ascent, an IMU drift that is the same for the
//! descent and the ascent of a run, an absolute heading offset of the IMU, and an
//! unlevelled GAP1 reading that must not be used. The foot far targets' bearings are known
//! (`known_foot_bearings`), and the net at the foot can be given a known rotation error,
//! so the deviation of the transfer from the net is known too.
//!
//! Readings are rounded to the instrument's resolution (default 0.01 mgon, the last digit
//! of a GSI angle in gon), so the campaign round-trips through GSI exactly.

use super::headings::{AttitudeRecord, HeadingInput, TravelHeading};
use super::net::{Net, NetPoint};
use super::protocol::*;
use crate::geodesy::grid::grid_bearing;
use crate::units::Angle;

/// A point of the example geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct ExamplePoint {
    /// Point id (at most 8 characters, to fit a GSI-8 word).
    pub id: String,
    /// Easting, metres.
    pub e_m: f64,
    /// Northing, metres.
    pub n_m: f64,
}

/// One run of the example.
#[derive(Clone, Debug, PartialEq)]
pub struct ExampleRun {
    /// True heading change of the plate from head to foot, gon.
    pub psi_gon: f64,
    /// Rotation of the plate when it re-seats at the head after the ascent, mgon.
    pub reseat_mgon: f64,
    /// IMU heading drift accumulated over each travel of this run, mgon (the same for the
    /// descent and the ascent, as in a symmetric run).
    pub drift_mgon: f64,
    /// Duration of the descent, seconds.
    pub descent_s: f64,
    /// Duration of the ascent, seconds.
    pub ascent_s: f64,
}

/// The known geometry.
#[derive(Clone, Debug, PartialEq)]
pub struct ExampleGeometry {
    /// Head station.
    pub head_station: ExamplePoint,
    /// Far targets at the head.
    pub head_far_targets: Vec<ExamplePoint>,
    /// Foot station.
    pub foot_station: ExamplePoint,
    /// Far targets at the foot.
    pub foot_far_targets: Vec<ExamplePoint>,
    /// Error of the net's orientation at the foot: the net's foot far targets are rotated
    /// by this about the foot station, mgon. The transfer then deviates by minus this.
    pub net_foot_error_mgon: f64,
    /// Grid bearing of the line of sight to the head anchor mirror, gon.
    pub anchor_head_gon: f64,
    /// Grid bearing of the line of sight to the foot anchor mirror, gon.
    pub anchor_foot_gon: f64,
    /// Plate heading at the head before run 1, degrees, clockwise from grid north.
    pub plate_heading_deg: f64,
    /// Line of sight to the plate mirror minus the plate heading, gon.
    pub mirror_sight_offset_gon: f64,
    /// Line of sight to the levelled GAP1 minus the plate heading, gon.
    pub gap1_sight_offset_gon: f64,
    /// Reading error of the GAP1 before levelling (ch. 5), mgon.
    pub gap1_unlevelled_error_mgon: f64,
    /// Absolute heading offset of the IMU (irrelevant for heading changes), degrees.
    pub imu_heading_offset_deg: f64,
    /// Collimation error c of both theodolites, mgon.
    pub collimation_mgon: f64,
    /// Number of sets per set measurement.
    pub sets: u32,
    /// Offsets of the repeated pointings from the true reading, mgon; they should sum to
    /// zero so that the mean is exact.
    pub pointing_offsets_mgon: Vec<f64>,
    /// Reading resolution, gon; `None` keeps full precision.
    pub reading_resolution_gon: Option<f64>,
    /// σ written for each travel's heading change, degrees.
    pub heading_change_sd_deg: f64,
    /// The runs.
    pub runs: Vec<ExampleRun>,
}

impl Default for ExampleGeometry {
    fn default() -> Self {
        let p = |id: &str, e_m: f64, n_m: f64| ExamplePoint {
            id: id.into(),
            e_m,
            n_m,
        };
        ExampleGeometry {
            head_station: p("EXSK", 1000.000, 5000.000),
            head_far_targets: vec![
                p("EXFZ1O", 980.000, 5110.000),
                p("EXFZ2O", 970.000, 5200.000),
            ],
            foot_station: p("EXSF", 1000.150, 5000.080),
            foot_far_targets: vec![
                p("EXFZ1U", 940.000, 5350.000),
                p("EXFZ2U", 1100.000, 5300.000),
            ],
            net_foot_error_mgon: -2.0,
            anchor_head_gon: 76.4279,
            anchor_foot_gon: 313.8316,
            plate_heading_deg: 33.3,
            mirror_sight_offset_gon: 123.4,
            gap1_sight_offset_gon: 118.7,
            gap1_unlevelled_error_mgon: 0.8,
            imu_heading_offset_deg: 0.021,
            collimation_mgon: 1.5,
            sets: 3,
            pointing_offsets_mgon: vec![0.12, -0.08, 0.05, -0.15, 0.06],
            reading_resolution_gon: Some(1e-5),
            heading_change_sd_deg: 2.5e-4,
            runs: vec![
                ExampleRun {
                    psi_gon: 0.0123,
                    reseat_mgon: 2.5,
                    drift_mgon: 0.6,
                    descent_s: 75.0,
                    ascent_s: 72.0,
                },
                ExampleRun {
                    psi_gon: 0.0150,
                    reseat_mgon: -1.8,
                    drift_mgon: -0.4,
                    descent_s: 71.0,
                    ascent_s: 74.0,
                },
                ExampleRun {
                    psi_gon: 0.0098,
                    reseat_mgon: 3.1,
                    drift_mgon: 0.9,
                    descent_s: 73.0,
                    ascent_s: 73.0,
                },
                ExampleRun {
                    psi_gon: 0.0131,
                    reseat_mgon: 0.4,
                    drift_mgon: -0.7,
                    descent_s: 76.0,
                    ascent_s: 70.0,
                },
            ],
        }
    }
}

/// A generated campaign.
#[derive(Clone, Debug, PartialEq)]
pub struct ExampleCampaign {
    /// The net (with the foot error applied).
    pub net: Net,
    /// The protocol with raw direction sets; its runs carry travel windows, no headings.
    pub protocol: Protocol,
    /// Heading changes per travel, unlabelled (as the navigation engine gives them).
    pub travels: HeadingInput,
    /// An attitude table with records during every stop.
    pub attitude: HeadingInput,
    /// True grid bearings station → foot far target, gon, by far-target id.
    pub known_foot_bearings: Vec<(String, f64)>,
    /// The deviation of the transfer from the net the evaluation must find, mgon.
    pub known_deviation_mgon: f64,
    /// True Ψ of each run, gon.
    pub known_psi_gon: Vec<f64>,
}

/// Id of the head set measurement before run `i` (1-based; `i = runs + 1` is the last).
pub fn head_set_id(i: usize) -> String {
    format!("H{i}")
}

/// Id of the foot set measurement of run `i`.
pub fn foot_set_id(i: usize) -> String {
    format!("F{i}")
}

struct Theodolite<'a> {
    g: &'a ExampleGeometry,
    /// Orientation of the circle of the first set of this measurement (bearing − reading).
    orientation: Angle,
}

impl Theodolite<'_> {
    fn quantise(&self, a: Angle) -> f64 {
        let gon = a.direction().gon();
        // Dividing by the number of steps per gon gives the double nearest to the decimal
        // reading, which is what a GSI or JSON reader makes of its digits.
        let q = match self.g.reading_resolution_gon {
            Some(step) if step > 0.0 => {
                let per_gon = (1.0 / step).round();
                (gon * per_gon).round() / per_gon
            }
            _ => gon,
        };
        // Rounding up at the end of the circle gives 400 exactly.
        if q >= 400.0 { 0.0 } else { q }
    }

    /// The readings of one target with line-of-sight bearing `sight` in one face of one
    /// set, with the pointing scatter.
    fn reading(
        &self,
        set: u32,
        face: Face,
        target: Target,
        sight: Angle,
        zenith_gon: f64,
    ) -> Reading {
        let shift = Angle::from_gon(200.0 / f64::from(self.g.sets.max(1)) * f64::from(set - 1));
        let c = Angle::from_mgon(self.g.collimation_mgon);
        let base = sight - self.orientation - shift;
        let (hz, z) = match face {
            Face::One => (base + c, zenith_gon),
            Face::Two => (base + Angle::HALF_CIRCLE - c, 400.0 - zenith_gon),
        };
        let z = self.quantise(Angle::from_gon(z));
        Reading {
            set,
            face,
            target,
            pointings: self
                .g
                .pointing_offsets_mgon
                .iter()
                .map(|&o| Pointing::new(self.quantise(hz + Angle::from_mgon(o)), Some(z)))
                .collect(),
        }
    }
}

/// What a theodolite sees in one set measurement: (target, bearing of the line of sight,
/// zenith angle in face I in gon, single face).
type Sightings = Vec<(Target, Angle, f64, bool)>;

fn set_measurement(
    g: &ExampleGeometry,
    id: String,
    station: &str,
    time_s: f64,
    orientation: Angle,
    sightings: &Sightings,
) -> SetMeasurement {
    let th = Theodolite { g, orientation };
    let mut readings = Vec::new();
    for set in 1..=g.sets {
        for (target, sight, z, _) in sightings {
            readings.push(th.reading(set, Face::One, target.clone(), *sight, *z));
        }
        for (target, sight, z, single) in sightings.iter().rev() {
            if !single {
                readings.push(th.reading(set, Face::Two, target.clone(), *sight, *z));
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
            .filter(|s| s.3)
            .map(|s| s.0.clone())
            .collect(),
        reference: None,
        readings,
    }
}

fn bearing(from: &ExamplePoint, to: &ExamplePoint) -> Angle {
    grid_bearing(from.e_m, from.n_m, to.e_m, to.n_m).unwrap_or(Angle::ZERO)
}

/// Generate the campaign.
pub fn generate(g: &ExampleGeometry) -> ExampleCampaign {
    let far_target_zenith_gon = 99.8765;
    let autocollimation_zenith_gon = 100.0012;
    let plate_sightings = |heading: Angle, head: bool| -> Sightings {
        let mut v: Sightings = Vec::new();
        let (station, targets, anchor) = if head {
            (&g.head_station, &g.head_far_targets, g.anchor_head_gon)
        } else {
            (&g.foot_station, &g.foot_far_targets, g.anchor_foot_gon)
        };
        for t in targets {
            v.push((
                Target::FarTarget {
                    point: t.id.clone(),
                },
                bearing(station, t),
                far_target_zenith_gon,
                false,
            ));
        }
        let gap1 = heading + Angle::from_gon(g.gap1_sight_offset_gon);
        v.push((
            Target::AnchorMirror,
            Angle::from_gon(anchor),
            autocollimation_zenith_gon,
            false,
        ));
        v.push((
            Target::PlateMirror,
            heading + Angle::from_gon(g.mirror_sight_offset_gon),
            autocollimation_zenith_gon,
            false,
        ));
        if head {
            v.push((
                Target::Gap1Unlevelled,
                gap1 + Angle::from_mgon(g.gap1_unlevelled_error_mgon),
                autocollimation_zenith_gon,
                true,
            ));
        }
        v.push((
            Target::Gap1Levelled,
            gap1,
            autocollimation_zenith_gon,
            false,
        ));
        v
    };

    let mut sets = Vec::new();
    let mut runs = Vec::new();
    let mut travels = Vec::new();
    let mut records = Vec::new();
    let mut known_psi = Vec::new();
    let mut heading = Angle::from_deg(g.plate_heading_deg);
    // What the IMU reports: the true heading plus its offset plus the drift so far.
    let mut imu_error = Angle::from_deg(g.imu_heading_offset_deg);
    let mut t = 1000.0;
    let push_stop = |records: &mut Vec<AttitudeRecord>, from: f64, to: f64, h: Angle| {
        let mut s = from;
        while s <= to + 1e-9 {
            records.push(AttitudeRecord {
                time_s: s,
                roll_deg: 0.0123,
                pitch_deg: -0.0456,
                heading_deg: h.direction().deg(),
                roll_sd_arcsec: 4.0,
                pitch_sd_arcsec: 4.0,
                heading_sd_arcsec: 60.0,
            });
            s += 10.0;
        }
    };
    let head_orientation = |i: usize| Angle::from_gon(37.1 * i as f64 + 3.3);
    let foot_orientation = |i: usize| Angle::from_gon(251.7 + 41.3 * i as f64);
    sets.push(set_measurement(
        g,
        head_set_id(1),
        &g.head_station.id,
        t,
        head_orientation(1),
        &plate_sightings(heading, true),
    ));
    for (k, run) in g.runs.iter().enumerate() {
        let i = k + 1;
        let psi = Angle::from_gon(run.psi_gon);
        let drift = Angle::from_mgon(run.drift_mgon);
        known_psi.push(run.psi_gon);
        // Head stop, then the descent.
        let depart = t + 300.0;
        push_stop(&mut records, t, depart, heading + imu_error);
        let arrive = depart + run.descent_s;
        let foot_heading = heading + psi;
        travels.push(TravelHeading {
            run: None,
            direction: None,
            depart_s: depart,
            arrive_s: arrive,
            heading_change_deg: (psi + drift).difference().deg(),
            heading_change_sd_deg: Some(g.heading_change_sd_deg),
            height_change_m: Some(-800.0),
            failure: None,
            flags: Vec::new(),
        });
        imu_error += drift;
        // Foot stop with its set measurement, then the ascent.
        let foot_time = arrive + 60.0;
        sets.push(set_measurement(
            g,
            foot_set_id(i),
            &g.foot_station.id,
            foot_time,
            foot_orientation(i),
            &plate_sightings(foot_heading, false),
        ));
        let ascent_depart = arrive + 180.0;
        push_stop(
            &mut records,
            arrive,
            ascent_depart,
            foot_heading + imu_error,
        );
        let ascent_arrive = ascent_depart + run.ascent_s;
        let head_after = heading + Angle::from_mgon(run.reseat_mgon);
        travels.push(TravelHeading {
            run: None,
            direction: None,
            depart_s: ascent_depart,
            arrive_s: ascent_arrive,
            heading_change_deg: (head_after - foot_heading + drift).difference().deg(),
            heading_change_sd_deg: Some(g.heading_change_sd_deg),
            height_change_m: Some(800.0),
            failure: None,
            flags: Vec::new(),
        });
        imu_error += drift;
        t = ascent_arrive + 60.0;
        sets.push(set_measurement(
            g,
            head_set_id(i + 1),
            &g.head_station.id,
            t,
            head_orientation(i + 1),
            &plate_sightings(head_after, true),
        ));
        runs.push(Run {
            number: i as u32,
            descent: Travel {
                depart_s: Some(depart),
                arrive_s: Some(arrive),
                ..Travel::default()
            },
            ascent: Travel {
                depart_s: Some(ascent_depart),
                arrive_s: Some(ascent_arrive),
                ..Travel::default()
            },
            angles: Some(RunAngles::Sets {
                head_before: head_set_id(i),
                foot: foot_set_id(i),
                head_after: head_set_id(i + 1),
            }),
            exclusion: None,
        });
        heading = head_after;
    }
    push_stop(&mut records, t, t + 300.0, heading + imu_error);

    let point = |p: &ExamplePoint, e_m: f64, n_m: f64, what: &str| NetPoint {
        id: p.id.clone(),
        e_m,
        n_m,
        h_m: None,
        sd_e_m: None,
        sd_n_m: None,
        sd_h_m: None,
        description: Some(what.into()),
    };
    let rotated = |p: &ExamplePoint| {
        let (de, dn) = (p.e_m - g.foot_station.e_m, p.n_m - g.foot_station.n_m);
        let a = Angle::from_mgon(g.net_foot_error_mgon);
        // Rotating clockwise (as bearings count) by a.
        (
            g.foot_station.e_m + de * a.cos() + dn * a.sin(),
            g.foot_station.n_m - de * a.sin() + dn * a.cos(),
        )
    };
    let mut points = vec![
        point(
            &g.head_station,
            g.head_station.e_m,
            g.head_station.n_m,
            "example head station",
        ),
        point(
            &g.foot_station,
            g.foot_station.e_m,
            g.foot_station.n_m,
            "example foot station",
        ),
    ];
    for p in &g.head_far_targets {
        points.push(point(p, p.e_m, p.n_m, "example head far target"));
    }
    for p in &g.foot_far_targets {
        let (e, n) = rotated(p);
        points.push(point(
            p,
            e,
            n,
            "example foot far target, with the net's foot error",
        ));
    }
    let net = Net {
        id: "example".into(),
        name: "Example (synthetic)".into(),
        description: format!(
            "Synthetic net of the example campaign; the foot far targets are rotated by {} mgon about the foot station.",
            g.net_foot_error_mgon
        ),
        supersedes: None,
        points,
    };
    let protocol = Protocol {
        campaign: "Example campaign from a known geometry".into(),
        date: None,
        time_scale: Some("seconds of the example".into()),
        notes: Some("generated by survey::example::generate".into()),
        head: ShaftEnd {
            station: g.head_station.id.clone(),
            far_targets: g
                .head_far_targets
                .iter()
                .map(|p| FarTarget {
                    point: p.id.clone(),
                    beta: None,
                })
                .collect(),
            connection_sets: vec![],
        },
        foot: ShaftEnd {
            station: g.foot_station.id.clone(),
            far_targets: g
                .foot_far_targets
                .iter()
                .map(|p| FarTarget {
                    point: p.id.clone(),
                    beta: None,
                })
                .collect(),
            connection_sets: vec![],
        },
        set_measurements: sets,
        runs,
        pooled_delta_psi: None,
    };
    ExampleCampaign {
        net,
        protocol,
        travels: HeadingInput::from_travels("example: per-travel heading changes", travels),
        attitude: HeadingInput::Attitude {
            source: "example: attitude records during the stops".into(),
            records,
        },
        known_foot_bearings: g
            .foot_far_targets
            .iter()
            .map(|p| (p.id.clone(), bearing(&g.foot_station, p).gon()))
            .collect(),
        known_deviation_mgon: -g.net_foot_error_mgon,
        known_psi_gon: known_psi,
    }
}
