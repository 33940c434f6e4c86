//! A station's whole session in one Leica GSI-8/16 file, as the instrument writes it:
//! several set measurements, in two faces, with repeated pointings, at several stops of
//! the cage, under the instrument's own point names.
//!
//! The session is split into sets by the one grouping rule of [`crate::survey::gsi`] (a
//! new set begins when a target is read again in a face it was already read in); the
//! station's [`StationSetup`] gives every point name its role. Which sets belong to which
//! stop of the cage is decided with the navigation's stops (`pipeline::assembly`): by the
//! time words where the file has them, otherwise in order.

use super::gsi::{ClockMinute, GsiError, UnknownWord, group_readings, read_pointings};
use super::net::Net;
use super::protocol::{Face, Reading, Target};
use super::setup::StationSetup;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// One set of a session: every target once in each of its faces.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SessionSet {
    /// 1-based number of the set in the file.
    pub number: usize,
    /// First line of the set, 1-based.
    pub first_line: usize,
    /// Last line of the set.
    pub last_line: usize,
    /// Time of the set, seconds since midnight of the day of the file's first time word:
    /// the mean of its pointings' minutes, each taken at its middle (the words have no
    /// seconds). `None` when the file has no time words.
    pub clock_s: Option<f64>,
    /// The readings, all with set number 1.
    pub readings: Vec<Reading>,
}

/// A session file read with its station's set-up.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct GsiSession {
    /// Point id of the station in the net.
    pub station: String,
    /// The sets, in file order.
    pub sets: Vec<SessionSet>,
    /// Number of pointings read.
    pub pointings: usize,
    /// Targets read in one face only throughout the session (e.g. the unlevelled GAP1).
    pub single_face_targets: Vec<Target>,
    /// Instrument height, metres (word 88), if given.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instrument_height_m: Option<f64>,
    /// Words with indices not used, in file order.
    pub unknown_words: Vec<UnknownWord>,
    /// Lines that hold no horizontal reading (station set-up, codes), 1-based.
    pub other_lines: Vec<usize>,
}

/// Why a session file cannot be split.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SessionError {
    /// The text is not GSI.
    #[error(transparent)]
    Gsi(#[from] GsiError),
    /// A point name that is neither a role of the set-up nor a point of the net.
    #[error(
        "GSI line {line}: point name {name:?} is neither a point of the net nor named in the \
         set-up of station {station:?} (anchor_mirror, plate_mirror, gap1, gap1_unlevelled or \
         a far target's names)"
    )]
    UnknownName {
        line: usize,
        name: String,
        station: String,
    },
    /// Time words on some pointings and not on others.
    #[error(
        "GSI line {line}: no time word (19), but line {timed_line} has one; a session's \
         pointings carry time words all or none"
    )]
    PartlyTimed { line: usize, timed_line: usize },
    /// A set that lacks a target or a face that the session's other sets have.
    #[error(
        "GSI lines {first_line}–{last_line} (set {set}): the set lacks {missing}, which the \
         session reads in every set; a set cut short cannot be reduced: remove its lines or \
         complete it"
    )]
    CutShort {
        set: usize,
        first_line: usize,
        last_line: usize,
        missing: String,
    },
    /// A target read in one face only throughout the session, which needs two.
    #[error(
        "GSI line {line}: the {target} is read in {face} only, throughout the session; every \
         target but the unlevelled GAP1 is read in both faces"
    )]
    OneFace {
        line: usize,
        target: Target,
        face: Face,
    },
    /// No pointing in the file.
    #[error("GSI text has no measurement lines (word 21)")]
    Empty,
}

impl SessionError {
    /// The 1-based line at fault, if the error has one.
    pub fn line(&self) -> Option<usize> {
        match self {
            SessionError::Gsi(GsiError::Malformed { line, .. })
            | SessionError::Gsi(GsiError::Incomplete { line, .. })
            | SessionError::UnknownName { line, .. }
            | SessionError::PartlyTimed { line, .. }
            | SessionError::OneFace { line, .. }
            | SessionError::CutShort {
                first_line: line, ..
            } => Some(*line),
            _ => None,
        }
    }
}

/// Reads a station's session file with the station's set-up and the net its names may
/// also come from, and splits it into sets.
pub fn read_session(
    text: &str,
    setup: &StationSetup,
    net: &Net,
) -> Result<GsiSession, SessionError> {
    let lines = read_pointings(text, false)?;
    if lines.pointings.is_empty() {
        return Err(SessionError::Empty);
    }
    let first_clock: Option<ClockMinute> = lines.pointings.iter().find_map(|p| p.clock);
    if let Some(timed) = lines.pointings.iter().find(|p| p.clock.is_some())
        && let Some(untimed) = lines.pointings.iter().find(|p| p.clock.is_none())
    {
        return Err(SessionError::PartlyTimed {
            line: untimed.line,
            timed_line: timed.line,
        });
    }
    let mut resolved = Vec::with_capacity(lines.pointings.len());
    let mut clocks = Vec::with_capacity(lines.pointings.len());
    for p in &lines.pointings {
        let target = setup
            .resolve(&p.name, net)
            .ok_or_else(|| SessionError::UnknownName {
                line: p.line,
                name: p.name.clone(),
                station: setup.station.clone(),
            })?;
        resolved.push((p.line, target, p.face, p.pointing.clone()));
        clocks.push((p.line, p.clock));
    }
    let pointings = resolved.len();
    let readings = group_readings(resolved);

    // The faces each target is read in anywhere in the session: every set must have them.
    let mut faces_of: Vec<(Target, Vec<Face>)> = Vec::new();
    for r in &readings {
        match faces_of.iter_mut().find(|(t, _)| *t == r.reading.target) {
            Some((_, faces)) if !faces.contains(&r.reading.face) => faces.push(r.reading.face),
            Some(_) => {}
            None => faces_of.push((r.reading.target.clone(), vec![r.reading.face])),
        }
    }
    // Only the unlevelled GAP1 is read in one face (it cannot be levelled in face II); a
    // second face missing elsewhere is a session cut short, not a declaration.
    if let Some((target, faces)) = faces_of
        .iter()
        .find(|(t, faces)| faces.len() == 1 && *t != Target::Gap1Unlevelled)
    {
        let line = readings
            .iter()
            .find(|r| r.reading.target == *target)
            .map_or(1, |r| r.first_line);
        return Err(SessionError::OneFace {
            line,
            target: target.clone(),
            face: faces[0],
        });
    }
    let mut sets: Vec<SessionSet> = Vec::new();
    for r in readings {
        let number = r.reading.set as usize;
        if sets.len() < number {
            sets.push(SessionSet {
                number,
                first_line: r.first_line,
                last_line: r.last_line,
                clock_s: None,
                readings: Vec::new(),
            });
        }
        let set = sets.last_mut().expect("a set was pushed");
        set.last_line = r.last_line;
        set.readings.push(Reading {
            set: 1,
            ..r.reading
        });
    }
    for set in &mut sets {
        let missing: Vec<String> = faces_of
            .iter()
            .flat_map(|(t, faces)| faces.iter().map(move |f| (t, f)))
            .filter(|(t, f)| {
                !set.readings
                    .iter()
                    .any(|r| r.target == **t && r.face == **f)
            })
            .map(|(t, f)| format!("{t} in {f}"))
            .collect();
        if !missing.is_empty() {
            return Err(SessionError::CutShort {
                set: set.number,
                first_line: set.first_line,
                last_line: set.last_line,
                missing: missing.join(", "),
            });
        }
        if let Some(first_clock) = &first_clock {
            let in_set: Vec<f64> = clocks
                .iter()
                .filter(|(line, _)| (set.first_line..=set.last_line).contains(line))
                .filter_map(|(_, c)| c.as_ref())
                .map(|c| c.seconds_since_midnight_of(first_clock) + 30.0)
                .collect();
            set.clock_s = Some(in_set.iter().sum::<f64>() / in_set.len() as f64);
        }
    }
    let single_face_targets = faces_of
        .into_iter()
        .filter(|(_, faces)| faces.len() == 1)
        .map(|(t, _)| t)
        .collect();
    Ok(GsiSession {
        station: setup.station.clone(),
        sets,
        pointings,
        single_face_targets,
        instrument_height_m: lines.instrument_height_m,
        unknown_words: lines.unknown_words,
        other_lines: lines.other_lines,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::NetPoint;
    use crate::survey::setup::fixtures::setup;

    fn net() -> Net {
        Net {
            id: "t".into(),
            name: "t".into(),
            description: String::new(),
            supersedes: None,
            points: ["S1", "S2", "F1", "F2"]
                .iter()
                .map(|id| NetPoint::new(*id, 0.0, 0.0))
                .collect(),
        }
    }

    /// A GSI-16 line: point name, Hz and V in gon, optional time word.
    fn line(name: &str, hz: f64, v: f64, clock: Option<&str>) -> String {
        let hz = (hz * 1e5).round() as u64;
        let v = (v * 1e5).round() as u64;
        let time = clock.map_or(String::new(), |c| format!(" 19....+00000000{c}"));
        format!("*110001+{name:0>16} 21.102+{hz:016} 22.102+{v:016}{time}\n")
    }

    /// `sets` sets of far target OF1, anchor mirror and plate mirror, two faces, two
    /// pointings each, at the given clock minutes.
    fn session(sets: usize, clocks: &[Option<&str>]) -> String {
        let mut text = String::new();
        for &c in &clocks[..sets] {
            for (name, hz) in [("OF1", 10.0), ("OAKS", 120.0), ("OPSP", 130.0)] {
                text += &line(name, hz, 100.1, c);
                text += &line(name, hz + 1e-4, 100.1, c);
            }
            for (name, hz) in [("OPSP", 330.0), ("OAKS", 320.0), ("OF1", 210.0)] {
                text += &line(name, hz, 299.9, c);
                text += &line(name, hz, 299.9, c);
            }
        }
        text
    }

    #[test]
    fn a_session_splits_into_sets_with_lines_and_times() {
        let s = setup("S1", "S2", &["F1"], &["F2"]);
        let text = session(3, &[Some("01090815"), Some("01090815"), Some("01090931")]);
        let r = read_session(&text, &s.head, &net()).unwrap();
        assert_eq!(r.sets.len(), 3);
        assert_eq!(r.pointings, 36);
        assert_eq!((r.sets[1].first_line, r.sets[1].last_line), (13, 24));
        assert_eq!(r.sets[0].clock_s, Some(8.0 * 3600.0 + 15.0 * 60.0 + 30.0));
        assert_eq!(r.sets[2].clock_s, Some(9.0 * 3600.0 + 31.0 * 60.0 + 30.0));
        assert_eq!(r.sets[0].readings.len(), 6);
        assert!(r.sets.iter().all(|s| s.readings.iter().all(|r| r.set == 1)));
        assert_eq!(
            r.sets[0].readings[0].target,
            Target::FarTarget { point: "F1".into() }
        );
        assert!(r.single_face_targets.is_empty());
    }

    #[test]
    fn unknown_names_cut_sets_and_partial_times_are_refused_with_their_lines() {
        let s = setup("S1", "S2", &["F1"], &["F2"]);
        let text = session(2, &[None, None]).replace("OAKS", "XAKS");
        let e = read_session(&text, &s.head, &net()).unwrap_err();
        assert!(
            matches!(&e, SessionError::UnknownName { line: 3, name, .. } if name == "XAKS"),
            "{e}"
        );

        // The second set loses its face-II plate mirror.
        let text = session(2, &[None, None]);
        let mut lines: Vec<&str> = text.lines().collect();
        lines.drain(18..20);
        let cut = lines.join("\n");
        let e = read_session(&cut, &s.head, &net()).unwrap_err();
        assert!(
            matches!(
                &e,
                SessionError::CutShort {
                    set: 2,
                    first_line: 13,
                    ..
                }
            ),
            "{e}"
        );
        assert!(e.to_string().contains("plate mirror in face II"), "{e}");

        let partly = session(2, &[Some("01090815"), None]);
        let e = read_session(&partly, &s.head, &net()).unwrap_err();
        assert_eq!(e.line(), Some(13));
    }

    #[test]
    fn a_target_in_one_face_throughout_is_refused_but_the_unlevelled_gap1() {
        let s = setup("S1", "S2", &["F1"], &["F2"]);
        // Face II of the plate mirror dropped from every set.
        let text: String = session(2, &[None, None])
            .lines()
            .filter(|l| !(l.contains("OPSP") && l.contains("22.102+00000000299")))
            .map(|l| format!("{l}\n"))
            .collect();
        let e = read_session(&text, &s.head, &net()).unwrap_err();
        assert!(
            matches!(
                &e,
                SessionError::OneFace {
                    target: Target::PlateMirror,
                    face: Face::One,
                    ..
                }
            ),
            "{e}"
        );
        // The unlevelled GAP1 in face I only is what it is.
        let mut with_gap = String::new();
        let mut previous = String::new();
        for l in session(2, &[None, None]).lines() {
            if l.contains("OPSP") && l.contains("22.102+00000000100") && !previous.contains("OPSP")
            {
                with_gap += &line("OG1X", 140.0, 100.1, None);
            }
            with_gap += &format!("{l}\n");
            previous = l.to_owned();
        }
        let r = read_session(&with_gap, &s.head, &net()).unwrap();
        assert_eq!(r.single_face_targets, vec![Target::Gap1Unlevelled]);
    }

    #[test]
    fn a_session_past_midnight_counts_the_day() {
        let a = ClockMinute {
            month: 12,
            day: 31,
            hour: 23,
            minute: 59,
        };
        let b = ClockMinute {
            month: 1,
            day: 1,
            hour: 0,
            minute: 1,
        };
        assert_eq!(b.seconds_since_midnight_of(&a), 86_400.0 + 60.0);
        assert_eq!(a.seconds_since_midnight_of(&a), 86_340.0);
    }
}
