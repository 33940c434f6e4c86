//! A simulated survey as the field hands it over: no protocol, but a campaign set-up with
//! point names of the surveyor's own choosing for the mirrors and reflectors (and one far
//! target under an instrument number), and one GSI-16 file per station for the whole
//! session, with or without time words. What the assembly (`pipeline::assembly`) has to
//! turn back into the protocol the simulator wrote.

use crate::survey::gsi::{GsiClock, GsiError, GsiWriteOptions, write_session};
use crate::survey::protocol::{Protocol, SetMeasurement};
use crate::survey::setup::{CampaignSetup, FarTargetNames, ShaftStation, StationSetup};

/// The set-up and the session files of a simulated survey.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldFiles {
    /// The set-up naming the roles.
    pub setup: CampaignSetup,
    /// The head station's session, GSI-16.
    pub head_session: String,
    /// The foot station's session, GSI-16.
    pub foot_session: String,
}

/// The set-up of `protocol`'s stations with instrument names that no default would guess:
/// `OAKS`/`UAKS` the anchor mirrors, `OSP`/`USP` the plate mirror, `OGAP`/`UGAP` the
/// levelled GAP1, `OGAPX` the unlevelled one; the first far target of each station is
/// recorded as `9001` (head) or `9101` (foot).
pub fn field_setup(protocol: &Protocol, gsi_clock_offset_s: f64) -> CampaignSetup {
    let station =
        |end: &crate::survey::protocol::ShaftEnd, prefix: &str, number: &str| StationSetup {
            station: end.station.clone(),
            far_targets: end
                .far_targets
                .iter()
                .enumerate()
                .map(|(i, t)| FarTargetNames {
                    point: t.point.clone(),
                    names: if i == 0 {
                        vec![number.to_owned()]
                    } else {
                        Vec::new()
                    },
                })
                .collect(),
            anchor_mirror: vec![format!("{prefix}AKS")],
            plate_mirror: vec![format!("{prefix}SP")],
            gap1: vec![format!("{prefix}GAP")],
            gap1_unlevelled: vec![format!("{prefix}GAPX")],
            sets_per_stop: None,
            set_stops: Vec::new(),
        };
    CampaignSetup {
        campaign: protocol.campaign.clone(),
        date: protocol.date.clone(),
        time_scale: protocol.time_scale.clone(),
        notes: Some("simulated field files".into()),
        head: station(&protocol.head, "O", "9001"),
        foot: station(&protocol.foot, "U", "9101"),
        gsi_clock_offset_s,
    }
}

/// The field files of `protocol` (a simulated protocol with raw direction sets): its set
/// measurements in time order, one GSI-16 session per station under the names of
/// [`field_setup`], each pointing with a time word when `clock` is given (the set-up then
/// carries the clock's offset).
pub fn field_files(protocol: &Protocol, clock: Option<&GsiClock>) -> Result<FieldFiles, GsiError> {
    let setup = field_setup(protocol, clock.map_or(0.0, |c| c.offset_s));
    let session = |which: ShaftStation| {
        let station = setup.station(which);
        let mut sets: Vec<&SetMeasurement> = protocol
            .set_measurements
            .iter()
            .filter(|m| m.station == station.station)
            .collect();
        sets.sort_by(|a, b| a.time_s.unwrap_or(0.0).total_cmp(&b.time_s.unwrap_or(0.0)));
        write_session(
            &sets,
            &GsiWriteOptions {
                target_names: station.target_names(),
                ..GsiWriteOptions::default()
            },
            clock,
        )
    };
    Ok(FieldFiles {
        head_session: session(ShaftStation::Head)?,
        foot_session: session(ShaftStation::Foot)?,
        setup,
    })
}
