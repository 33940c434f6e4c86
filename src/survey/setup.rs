//! A campaign's set-up: which stations are the shaft's head and foot, and which of the
//! instrument's point names denote which role at each of them (the anchor mirror, the
//! plate mirror, the GAP1 reflectors, the far targets of the net). The instrument's files
//! keep their own names; the set-up maps them, so nothing has to be renamed by hand.
//!
//! With the stops of a navigated IMU recording, the set-up and one Leica GSI file per
//! station for the whole session (see [`crate::survey::gsi_session`]) are enough to
//! assemble the campaign's protocol (`pipeline::assembly`).

use super::gsi::TargetName;
use super::net::Net;
use super::protocol::Target;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The set-up of one campaign (JSON, versioned with the campaign's files).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct CampaignSetup {
    /// Campaign name, as the assembled protocol names it.
    pub campaign: String,
    /// Calendar date of the campaign (ISO 8601), if known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub date: Option<String>,
    /// What the campaign's times count: the IMU recording's time base (e.g. "GPS seconds
    /// of week").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_scale: Option<String>,
    /// Free notes (observers, instruments, weather).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub notes: Option<String>,
    /// The theodolite station at the shaft head and its names.
    pub head: StationSetup,
    /// The theodolite station at the shaft foot and its names.
    pub foot: StationSetup,
    /// Campaign time minus the instrument's clock time of day, s: a GSI time word
    /// (word 19, month, day, hour, minute) read as seconds since midnight of its day, plus
    /// this offset, is on the campaign's time scale. E.g. 345 600 when the recording counts
    /// GPS seconds of week from a Thursday midnight and the instrument runs on GPS time.
    #[serde(default)]
    pub gsi_clock_offset_s: f64,
}

/// One theodolite station of the set-up: its net point and what its instrument calls the
/// targets it reads.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct StationSetup {
    /// Point id of the station in the net.
    pub station: String,
    /// The far targets read from this station, points of the net.
    pub far_targets: Vec<FarTargetNames>,
    /// Instrument names of the anchor mirror (autocollimation).
    pub anchor_mirror: Vec<String>,
    /// Instrument names of the plane mirror on the plate.
    pub plate_mirror: Vec<String>,
    /// Instrument names of the levelled GAP1 roof prism.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gap1: Vec<String>,
    /// Instrument names of the GAP1 before levelling (read as a check, single-face).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub gap1_unlevelled: Vec<String>,
    /// Sets read at every stop of the cage at this station, for a session file without
    /// time words; without it the sets are spread evenly over the stops.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sets_per_stop: Option<u32>,
    /// The stop (1-based, in time order among this station's stops) of every set of the
    /// session, in file order: the assignment given explicitly, for when neither the time
    /// words nor an even spread settle it.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub set_stops: Vec<u32>,
}

/// A far target and the names the instrument records it under.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(deny_unknown_fields)]
pub struct FarTargetNames {
    /// Point id in the net.
    pub point: String,
    /// Instrument names of this point besides its net id.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub names: Vec<String>,
}

/// Which station of the shaft.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum ShaftStation {
    /// The station at the shaft head (index o in the seed).
    Head,
    /// The station at the shaft foot (index u).
    Foot,
}

impl std::fmt::Display for ShaftStation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            ShaftStation::Head => "head",
            ShaftStation::Foot => "foot",
        })
    }
}

/// A set-up that does not fit its net.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("set-up {field}: {message}")]
pub struct SetupError {
    /// The field, as a JSON pointer into the set-up (e.g. `/head/far_targets/1/point`).
    pub field: String,
    /// What is wrong.
    pub message: String,
}

impl CampaignSetup {
    /// The station set-up at `which` end of the shaft.
    pub fn station(&self, which: ShaftStation) -> &StationSetup {
        match which {
            ShaftStation::Head => &self.head,
            ShaftStation::Foot => &self.foot,
        }
    }

    /// Which end of the shaft the net point `station` is, if either.
    pub fn end_of(&self, station: &str) -> Option<ShaftStation> {
        [ShaftStation::Head, ShaftStation::Foot]
            .into_iter()
            .find(|&w| self.station(w).station == station)
    }

    /// Checks the set-up against `net`: both stations and every far target are points of
    /// the net, the stations differ, and no instrument name has two roles at a station.
    pub fn check(&self, net: &Net) -> Result<(), SetupError> {
        let in_net = |id: &str| net.points.iter().any(|p| p.id == id);
        if self.head.station == self.foot.station {
            return Err(SetupError {
                field: "/foot/station".into(),
                message: format!(
                    "the foot station {:?} is the head station too",
                    self.foot.station
                ),
            });
        }
        for which in [ShaftStation::Head, ShaftStation::Foot] {
            let s = self.station(which);
            if !in_net(&s.station) {
                return Err(SetupError {
                    field: format!("/{which}/station"),
                    message: format!("station {:?} is not a point of the net", s.station),
                });
            }
            if s.far_targets.is_empty() {
                return Err(SetupError {
                    field: format!("/{which}/far_targets"),
                    message: "at least one far target of the net is needed".into(),
                });
            }
            for (i, t) in s.far_targets.iter().enumerate() {
                if !in_net(&t.point) {
                    return Err(SetupError {
                        field: format!("/{which}/far_targets/{i}/point"),
                        message: format!("far target {:?} is not a point of the net", t.point),
                    });
                }
            }
            if s.anchor_mirror.is_empty() || s.plate_mirror.is_empty() {
                return Err(SetupError {
                    field: format!(
                        "/{which}/{}",
                        if s.anchor_mirror.is_empty() {
                            "anchor_mirror"
                        } else {
                            "plate_mirror"
                        }
                    ),
                    message: "name the instrument's point name of this mirror".into(),
                });
            }
            if s.sets_per_stop == Some(0) {
                return Err(SetupError {
                    field: format!("/{which}/sets_per_stop"),
                    message: "must be at least 1".into(),
                });
            }
            if let Some(i) = s.set_stops.iter().position(|&k| k == 0) {
                return Err(SetupError {
                    field: format!("/{which}/set_stops/{i}"),
                    message: "stops count from 1".into(),
                });
            }
            let names = s.target_names();
            for (i, n) in names.iter().enumerate() {
                if let Some(other) = names[..i].iter().find(|o| o.point_id == n.point_id)
                    && other.target != n.target
                {
                    return Err(SetupError {
                        field: format!("/{which}"),
                        message: format!(
                            "the name {:?} is both the {} and the {}",
                            n.point_id, other.target, n.target
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

impl StationSetup {
    /// The role of every instrument name of this station, for the GSI reader.
    pub fn target_names(&self) -> Vec<TargetName> {
        let named = |names: &[String], target: Target| {
            names
                .iter()
                .map(move |n| TargetName {
                    point_id: n.clone(),
                    target: target.clone(),
                })
                .collect::<Vec<_>>()
        };
        let mut out = Vec::new();
        out.extend(named(&self.anchor_mirror, Target::AnchorMirror));
        out.extend(named(&self.plate_mirror, Target::PlateMirror));
        out.extend(named(&self.gap1, Target::Gap1Levelled));
        out.extend(named(&self.gap1_unlevelled, Target::Gap1Unlevelled));
        for t in &self.far_targets {
            out.extend(named(
                &t.names,
                Target::FarTarget {
                    point: t.point.clone(),
                },
            ));
        }
        out
    }

    /// What the instrument name `name` denotes at this station: a role of the set-up, or a
    /// point of `net` (a far target under its net id). `None`: neither.
    pub fn resolve(&self, name: &str, net: &Net) -> Option<Target> {
        if let Some(n) = self.target_names().into_iter().find(|n| n.point_id == name) {
            return Some(n.target);
        }
        net.points
            .iter()
            .any(|p| p.id == name)
            .then(|| Target::FarTarget {
                point: name.to_owned(),
            })
    }
}

#[cfg(test)]
pub(crate) mod fixtures {
    use super::*;

    /// A set-up with names no default would guess.
    pub fn setup(head: &str, foot: &str, head_far: &[&str], foot_far: &[&str]) -> CampaignSetup {
        let station = |id: &str, far: &[&str], prefix: &str| StationSetup {
            station: id.into(),
            far_targets: far
                .iter()
                .map(|p| FarTargetNames {
                    point: (*p).into(),
                    names: vec![format!("{prefix}{p}")],
                })
                .collect(),
            anchor_mirror: vec![format!("{prefix}AKS")],
            plate_mirror: vec![format!("{prefix}PSP")],
            gap1: vec![format!("{prefix}G1")],
            gap1_unlevelled: vec![format!("{prefix}G1X")],
            sets_per_stop: None,
            set_stops: Vec::new(),
        };
        CampaignSetup {
            campaign: "set-up test".into(),
            date: None,
            time_scale: None,
            notes: None,
            head: station(head, head_far, "O"),
            foot: station(foot, foot_far, "U"),
            gsi_clock_offset_s: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::fixtures::setup;
    use super::*;
    use crate::survey::NetPoint;

    fn net() -> Net {
        Net {
            id: "test".into(),
            name: "test".into(),
            description: String::new(),
            supersedes: None,
            points: ["S1", "S2", "F1", "F2", "G1"]
                .iter()
                .map(|id| NetPoint::new(*id, 0.0, 0.0))
                .collect(),
        }
    }

    #[test]
    fn names_resolve_to_roles_and_net_points_and_nothing_else() {
        let s = setup("S1", "S2", &["F1", "F2"], &["F2"]);
        s.check(&net()).unwrap();
        let head = &s.head;
        assert_eq!(head.resolve("OAKS", &net()), Some(Target::AnchorMirror));
        assert_eq!(head.resolve("OG1X", &net()), Some(Target::Gap1Unlevelled));
        assert_eq!(
            head.resolve("OF2", &net()),
            Some(Target::FarTarget { point: "F2".into() })
        );
        assert_eq!(
            head.resolve("F1", &net()),
            Some(Target::FarTarget { point: "F1".into() })
        );
        assert_eq!(head.resolve("UAKS", &net()), None, "the foot's name");
        assert_eq!(s.end_of("S2"), Some(ShaftStation::Foot));
    }

    #[test]
    fn a_set_up_that_does_not_fit_the_net_names_the_field() {
        let mut s = setup("S1", "S2", &["F1"], &["NOPE"]);
        assert_eq!(
            s.check(&net()).unwrap_err().field,
            "/foot/far_targets/0/point"
        );
        s.foot.far_targets[0].point = "G1".into();
        s.foot.plate_mirror = vec!["UAKS".into()];
        let e = s.check(&net()).unwrap_err();
        assert_eq!(e.field, "/foot");
        assert!(e.message.contains("UAKS"), "{e}");
        s.foot.station = "S1".into();
        assert_eq!(s.check(&net()).unwrap_err().field, "/foot/station");
    }
}
