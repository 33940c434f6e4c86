//! The survey simulation's settings: the geometry (stations, far targets, anchor mirrors,
//! the plate reflectors' lines of sight in the body frame), the theodolites' errors and how
//! the protocol is written.

use super::SurveySimError;
use crate::geodesy::grid::grid_bearing;
use crate::units::Angle;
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
    /// Reading resolution, gon (GSI with 5 decimals: 1e-5 gon); 0 keeps full precision.
    pub reading_resolution_gon: f64,
    /// A fixed error of the k-th pointing to every target (cycled), mgon, on top of the
    /// noise: a pattern that sums to zero leaves the mean exact while every single
    /// pointing is off, which is how a synthetic campaign tests the averaging.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub pointing_pattern_mgon: Vec<f64>,
}

impl Default for TheodoliteModel {
    fn default() -> Self {
        TheodoliteModel {
            far_target_pointing_sd_mgon: 0.15,
            autocollimation_pointing_sd_mgon: 0.1,
            set_sd_mgon: 0.1,
            collimation_mgon: 1.2,
            reading_resolution_gon: 1e-5,
            pointing_pattern_mgon: Vec::new(),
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
    /// Description of the net version written (a known rotation of its foot points is
    /// added to it).
    pub net_description: String,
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
            net_description: "Net of a simulated campaign, with the seed's Sedrun station and \
                far-target coordinates under simulation ids."
                .into(),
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
pub fn point_at(from: &SurveyPoint, id: &str, bearing: Angle, distance_m: f64) -> SurveyPoint {
    let round = |v: f64| (v * 1e4).round() / 1e4;
    SurveyPoint {
        id: id.into(),
        e_m: round(from.e_m + distance_m * bearing.sin()),
        n_m: round(from.n_m + distance_m * bearing.cos()),
    }
}

impl SurveySimConfig {
    pub(super) fn validate(&self) -> Result<(), SurveySimError> {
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
        if let Some(v) = t.pointing_pattern_mgon.iter().find(|v| !v.is_finite()) {
            return bad(
                "theodolite.pointing_pattern_mgon",
                format!("{v} is not a finite number"),
            );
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

/// The grid bearing from one point to another; `None` when they coincide.
pub(super) fn bearing(from: &SurveyPoint, to: &SurveyPoint) -> Option<Angle> {
    grid_bearing(from.e_m, from.n_m, to.e_m, to.n_m)
}
