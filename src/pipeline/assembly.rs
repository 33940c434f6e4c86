//! A campaign's protocol assembled from what the field produces: the set-up (stations and
//! the roles of the instrument's point names), one GSI session file per station (or
//! several), and the stops of the navigated IMU recording.
//!
//! 1. The recording's travels, in time order, must alternate descent, ascent, descent, …
//!    (height change beyond [`MIN_DIRECTION_HEIGHT_M`]): each descent with the ascent after
//!    it is a run. The stops between give the head stops (before the first descent, between
//!    an ascent and the next descent, after the last ascent) and the foot stops.
//! 2. Each station's sets (its session files in upload order) are assigned to that
//!    station's stops: by time where the files carry time words (a set belongs to the one
//!    stop its minute overlaps), else by the set-up's explicit `set_stops`, else in order,
//!    `sets_per_stop` at each stop or spread evenly. Anything else would be a guess and is
//!    refused with the lines and the times.
//! 3. The sets of one stop form one set measurement (`H1`, `H2`, … at the head, `F1`, … at
//!    the foot, as the runs reference them); each run's travel windows are the navigation's.
//!
//! Times are on the recording's time base, which the set-up's `gsi_clock_offset_s` relates
//! to the instrument's clock.

use super::travels::MIN_DIRECTION_HEIGHT_M;
use crate::nav::NavigationSolution;
use crate::survey::gsi_session::{GsiSession, SessionSet};
use crate::survey::protocol::{
    FarTarget, Protocol, Reading, Run, RunAngles, SetMeasurement, ShaftEnd, Travel,
};
use crate::survey::setup::{CampaignSetup, ShaftStation};
use crate::survey::simulation::{foot_set_id, head_set_id};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// One stop of the cage, s on the recording's time base.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StopWindow {
    /// Start, s.
    pub start_s: f64,
    /// End, s.
    pub end_s: f64,
}

/// One run's travels, s on the recording's time base.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunTravels {
    /// Departure and arrival of the descent, s.
    pub descent: (f64, f64),
    /// Departure and arrival of the ascent, s.
    pub ascent: (f64, f64),
}

/// The recording's stops at the head and the foot, and its runs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ShaftStops {
    /// One more than the runs: before every descent, and after the last ascent.
    pub head: Vec<StopWindow>,
    /// One per run.
    pub foot: Vec<StopWindow>,
    /// The runs, in time order.
    pub runs: Vec<RunTravels>,
}

impl ShaftStops {
    /// The stops at `which` station.
    pub fn at(&self, which: ShaftStation) -> &[StopWindow] {
        match which {
            ShaftStation::Head => &self.head,
            ShaftStation::Foot => &self.foot,
        }
    }
}

/// A station's session file, with what names its source.
#[derive(Clone, Debug, PartialEq)]
pub struct SessionInput {
    /// The file, for messages and the provenance (e.g. its name and id).
    pub source: String,
    /// sha-256 of its bytes, hex.
    pub sha256: String,
    /// Its sets.
    pub session: GsiSession,
}

/// How a set found its stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum AssignedBy {
    /// Its time word falls in the stop.
    Time,
    /// The set-up's `set_stops`.
    SetUp,
    /// Its place in the file, `sets_per_stop` or an even spread.
    Order,
}

/// Where one set of a session file went.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct SetAssignment {
    /// Head or foot station.
    pub station: ShaftStation,
    /// The session file.
    pub source: String,
    /// Number of the set in its file.
    pub set: usize,
    /// Its lines.
    pub first_line: usize,
    /// …
    pub last_line: usize,
    /// Its time on the recording's time base, s, if the file has time words.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub time_s: Option<f64>,
    /// The stop, 1-based among the station's stops.
    pub stop: usize,
    /// The set measurement it is part of.
    pub set_measurement: String,
    /// How it was assigned.
    pub assigned_by: AssignedBy,
}

/// A session file an assembly read.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct AssemblySource {
    /// The file (name and id, or path).
    pub source: String,
    /// Its station.
    pub station: String,
    /// sha-256 of its bytes, hex.
    pub sha256: String,
}

/// The assembled protocol and how every set was placed, for review.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ProtocolAssembly {
    /// The protocol the evaluation uses.
    pub protocol: Protocol,
    /// The session files it came from, in the order read.
    #[serde(default)]
    pub sources: Vec<AssemblySource>,
    /// The recording's stops and runs it was assembled on.
    pub stops: ShaftStops,
    /// Every set of every session file, in file order per station.
    pub assignments: Vec<SetAssignment>,
}

/// Why a protocol cannot be assembled without guessing.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum AssemblyError {
    /// The travels do not alternate descent and ascent.
    #[error(
        "the recording's travels do not alternate descent and ascent from the head: travel \
         {index} ({depart_s:.1}–{arrive_s:.1} s, height change {height_change_m:+.1} m) should \
         be a {expected}; write the runs into a JSON protocol instead"
    )]
    Travels {
        index: usize,
        depart_s: f64,
        arrive_s: f64,
        height_change_m: f64,
        expected: &'static str,
    },
    /// No complete run.
    #[error("the recording has no run (a descent followed by an ascent)")]
    NoRun,
    /// A station without a session file.
    #[error("no GSI session file of the {station} station {point:?} was uploaded")]
    NoSession {
        station: ShaftStation,
        point: String,
    },
    /// Sets and stops do not pair up.
    #[error("{station} station {point:?}: {message}")]
    Assignment {
        station: ShaftStation,
        point: String,
        message: String,
    },
}

/// The head and foot stops and the runs of a navigation (see the module's step 1). Failed
/// travels count: their stops are still stops, and the evaluation excludes their runs with
/// the navigation's reason.
pub fn shaft_stops(solution: &NavigationSolution) -> Result<ShaftStops, AssemblyError> {
    let mut travels: Vec<(f64, f64, f64, usize, usize)> = solution
        .travels
        .iter()
        .map(|t| {
            (
                t.depart_s,
                t.arrive_s,
                t.height_change_m,
                t.from_stationary,
                t.to_stationary,
            )
        })
        .chain(solution.failed_travels.iter().map(|t| {
            (
                t.depart_s,
                t.arrive_s,
                t.height_change_m,
                t.from_stationary,
                t.to_stationary,
            )
        }))
        .collect();
    travels.sort_by(|a, b| a.0.total_cmp(&b.0));
    let stop = |index: usize, fallback: (f64, f64)| {
        solution.stationary.get(index).map_or(
            StopWindow {
                start_s: fallback.0,
                end_s: fallback.1,
            },
            |s| StopWindow {
                start_s: s.start_s,
                end_s: s.end_s,
            },
        )
    };
    let mut out = ShaftStops {
        head: Vec::new(),
        foot: Vec::new(),
        runs: Vec::new(),
    };
    for (index, pair) in travels.chunks(2).enumerate() {
        let descent = pair[0];
        let wrong = |t: (f64, f64, f64, usize, usize), i: usize, expected| AssemblyError::Travels {
            index: i,
            depart_s: t.0,
            arrive_s: t.1,
            height_change_m: t.2,
            expected,
        };
        if descent.2 > -MIN_DIRECTION_HEIGHT_M {
            return Err(wrong(descent, 2 * index, "descent"));
        }
        let Some(&ascent) = pair.get(1) else {
            // The recording ends at the foot: that descent has no run.
            break;
        };
        if ascent.2 < MIN_DIRECTION_HEIGHT_M {
            return Err(wrong(ascent, 2 * index + 1, "ascent"));
        }
        if out.head.is_empty() {
            out.head.push(stop(descent.3, (descent.0, descent.0)));
        }
        out.foot.push(stop(descent.4, (descent.1, ascent.0)));
        let after = travels
            .get(2 * index + 2)
            .map_or(ascent.1 + 1.0, |next| next.0);
        out.head.push(stop(ascent.4, (ascent.1, after)));
        out.runs.push(RunTravels {
            descent: (descent.0, descent.1),
            ascent: (ascent.0, ascent.1),
        });
    }
    if out.runs.is_empty() {
        return Err(AssemblyError::NoRun);
    }
    Ok(out)
}

/// The protocol of `setup` with the sets of `sessions` on the stops and runs of a
/// navigation of the campaign's recording: [`shaft_stops`], then [`assemble_protocol`].
/// The service's evaluate job and `bearing-transfer evaluate --setup` both call this.
pub fn assemble_on_navigation(
    setup: &CampaignSetup,
    sessions: &[SessionInput],
    solution: &NavigationSolution,
) -> Result<ProtocolAssembly, AssemblyError> {
    assemble_protocol(setup, sessions, &shaft_stops(solution)?)
}

/// The protocol of `setup` with the sets of `sessions` (the session files of both
/// stations, in upload order) on the recording's `stops` (see the module).
pub fn assemble_protocol(
    setup: &CampaignSetup,
    sessions: &[SessionInput],
    stops: &ShaftStops,
) -> Result<ProtocolAssembly, AssemblyError> {
    let mut set_measurements = Vec::new();
    let mut assignments = Vec::new();
    for which in [ShaftStation::Head, ShaftStation::Foot] {
        let (measurements, placed) = station_sets(setup, which, sessions, stops)?;
        set_measurements.extend(measurements);
        assignments.extend(placed);
    }
    let shaft_end = |which: ShaftStation| {
        let s = setup.station(which);
        ShaftEnd {
            station: s.station.clone(),
            far_targets: s
                .far_targets
                .iter()
                .map(|t| FarTarget {
                    point: t.point.clone(),
                    beta: None,
                })
                .collect(),
            connection_sets: Vec::new(),
        }
    };
    let runs = stops
        .runs
        .iter()
        .enumerate()
        .map(|(k, r)| {
            let number = k as u32 + 1;
            let travel = |(depart_s, arrive_s): (f64, f64)| Travel {
                depart_s: Some(depart_s),
                arrive_s: Some(arrive_s),
                note: Some("from the navigated recording".into()),
                ..Travel::default()
            };
            Run {
                number,
                descent: travel(r.descent),
                ascent: travel(r.ascent),
                angles: Some(RunAngles::Sets {
                    head_before: head_set_id(number),
                    foot: foot_set_id(number),
                    head_after: head_set_id(number + 1),
                }),
                exclusion: None,
            }
        })
        .collect();
    let sources: Vec<&str> = sessions.iter().map(|s| s.source.as_str()).collect();
    let protocol = Protocol {
        campaign: setup.campaign.clone(),
        date: setup.date.clone(),
        time_scale: setup.time_scale.clone(),
        notes: Some(
            [
                setup.notes.clone().unwrap_or_default(),
                format!(
                    "Assembled from the set-up, the GSI session files {} and the recording's \
                     stops.",
                    sources.join(", ")
                ),
            ]
            .iter()
            .filter(|s| !s.is_empty())
            .cloned()
            .collect::<Vec<_>>()
            .join(" "),
        ),
        head: shaft_end(ShaftStation::Head),
        foot: shaft_end(ShaftStation::Foot),
        set_measurements,
        runs,
        pooled_delta_psi: None,
    };
    Ok(ProtocolAssembly {
        protocol,
        sources: sessions
            .iter()
            .map(|s| AssemblySource {
                source: s.source.clone(),
                station: s.session.station.clone(),
                sha256: s.sha256.clone(),
            })
            .collect(),
        stops: stops.clone(),
        assignments,
    })
}

/// The set measurements of one station, one per stop, and where each of its sets went:
/// step 2 of the module for `which` alone (the upload of a session checks it with the
/// navigation stored then).
pub fn station_sets(
    setup: &CampaignSetup,
    which: ShaftStation,
    sessions: &[SessionInput],
    stops: &ShaftStops,
) -> Result<(Vec<SetMeasurement>, Vec<SetAssignment>), AssemblyError> {
    let mut set_measurements = Vec::new();
    let mut assignments = Vec::new();
    let station = setup.station(which);
    let files: Vec<&SessionInput> = sessions
        .iter()
        .filter(|s| s.session.station == station.station)
        .collect();
    if files.is_empty() {
        return Err(AssemblyError::NoSession {
            station: which,
            point: station.station.clone(),
        });
    }
    let sets: Vec<(&SessionInput, &SessionSet)> = files
        .iter()
        .flat_map(|f| f.session.sets.iter().map(move |s| (*f, s)))
        .collect();
    let windows = stops.at(which);
    let fail = |message: String| AssemblyError::Assignment {
        station: which,
        point: station.station.clone(),
        message,
    };
    let time_of = |s: &SessionSet| s.clock_s.map(|c| c + setup.gsi_clock_offset_s);
    let (stop_of, by) = assign(
        &sets,
        windows,
        &time_of,
        &station.set_stops,
        station.sets_per_stop,
    )
    .map_err(fail)?;
    let id_of = |k: usize| match which {
        ShaftStation::Head => head_set_id(k as u32 + 1),
        ShaftStation::Foot => foot_set_id(k as u32 + 1),
    };
    for (k, window) in windows.iter().enumerate() {
        let mut readings: Vec<Reading> = Vec::new();
        let mut times = Vec::new();
        let mut single_face = Vec::new();
        let mut instrument_height_m = None;
        for (i, (file, set)) in sets.iter().enumerate() {
            if stop_of[i] != k {
                continue;
            }
            let number = readings.last().map_or(1, |r| r.set + 1);
            readings.extend(set.readings.iter().map(|r| Reading {
                set: number,
                ..r.clone()
            }));
            times.extend(time_of(set));
            for t in &file.session.single_face_targets {
                if !single_face.contains(t) {
                    single_face.push(t.clone());
                }
            }
            instrument_height_m = instrument_height_m.or(file.session.instrument_height_m);
        }
        if readings.is_empty() {
            return Err(fail(format!(
                "no set was read at stop {} ({:.1}–{:.1} s)",
                k + 1,
                window.start_s,
                window.end_s
            )));
        }
        let time_s = if times.is_empty() {
            0.5 * (window.start_s + window.end_s)
        } else {
            times.iter().sum::<f64>() / times.len() as f64
        };
        set_measurements.push(SetMeasurement {
            id: id_of(k),
            station: station.station.clone(),
            time_s: Some(time_s),
            instrument_height_m,
            single_face: false,
            single_face_targets: single_face,
            reference: None,
            readings,
        });
    }
    for (i, (file, set)) in sets.iter().enumerate() {
        assignments.push(SetAssignment {
            station: which,
            source: file.source.clone(),
            set: set.number,
            first_line: set.first_line,
            last_line: set.last_line,
            time_s: time_of(set),
            stop: stop_of[i] + 1,
            set_measurement: id_of(stop_of[i]),
            assigned_by: by,
        });
    }
    Ok((set_measurements, assignments))
}

/// The stop index (0-based) of every set, and how they were found; an error says why
/// the sets cannot be placed without guessing.
fn assign(
    sets: &[(&SessionInput, &SessionSet)],
    windows: &[StopWindow],
    time_of: &dyn Fn(&SessionSet) -> Option<f64>,
    set_stops: &[u32],
    sets_per_stop: Option<u32>,
) -> Result<(Vec<usize>, AssignedBy), String> {
    let lines = |(file, set): &(&SessionInput, &SessionSet)| {
        format!(
            "{} lines {}–{} (set {})",
            file.source, set.first_line, set.last_line, set.number
        )
    };
    let list = |w: &[StopWindow]| {
        w.iter()
            .map(|w| format!("{:.0}–{:.0} s", w.start_s, w.end_s))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if !set_stops.is_empty() {
        if set_stops.len() != sets.len() {
            return Err(format!(
                "the set-up's set_stops names {} stops, but the session files hold {} sets",
                set_stops.len(),
                sets.len()
            ));
        }
        if let Some(&k) = set_stops.iter().find(|&&k| k as usize > windows.len()) {
            return Err(format!(
                "the set-up's set_stops names stop {k}, but the recording has {} stops here \
                 ({})",
                windows.len(),
                list(windows)
            ));
        }
        return Ok((
            set_stops.iter().map(|&k| k as usize - 1).collect(),
            AssignedBy::SetUp,
        ));
    }
    if sets.iter().all(|(_, s)| s.clock_s.is_some()) {
        let mut out = Vec::with_capacity(sets.len());
        for set in sets {
            let t = time_of(set.1).expect("every set has a time");
            // The word's minute, which the set's pointings started in.
            let hits: Vec<usize> = windows
                .iter()
                .enumerate()
                .filter(|(_, w)| t + 30.0 >= w.start_s && t - 30.0 <= w.end_s)
                .map(|(k, _)| k)
                .collect();
            match hits.as_slice() {
                [k] => out.push(*k),
                [] => {
                    return Err(format!(
                        "{} at {t:.0} s falls in no stop of the recording ({}); check the \
                         set-up's gsi_clock_offset_s",
                        lines(set),
                        list(windows)
                    ));
                }
                _ => {
                    return Err(format!(
                        "{} at {t:.0} s overlaps stops {:?}",
                        lines(set),
                        hits.iter().map(|k| k + 1).collect::<Vec<_>>()
                    ));
                }
            }
        }
        return Ok((out, AssignedBy::Time));
    }
    // Every set's lines, per file: what the surveyor looks at to give the assignment.
    let all_lines = || {
        let mut out: Vec<String> = Vec::new();
        let mut last_file = "";
        for (file, set) in sets {
            let range = format!("{}–{}", set.first_line, set.last_line);
            if file.source == last_file {
                out.last_mut()
                    .expect("a file was named")
                    .push_str(&format!(", {range}"));
            } else {
                out.push(format!("{} lines {range}", file.source));
                last_file = &file.source;
            }
        }
        out.join("; ")
    };
    let per_stop = match sets_per_stop {
        Some(n) => n as usize,
        None if sets.len().is_multiple_of(windows.len()) => sets.len() / windows.len(),
        None => {
            return Err(format!(
                "{} sets ({}) cannot be spread evenly over the recording's {} stops here ({}); \
                 give sets_per_stop or set_stops in the set-up",
                sets.len(),
                all_lines(),
                windows.len(),
                list(windows)
            ));
        }
    };
    if per_stop * windows.len() != sets.len() {
        return Err(format!(
            "the session files hold {} sets, but the recording has {} stops here ({}) at {} \
             sets per stop; the last set is {}",
            sets.len(),
            windows.len(),
            list(windows),
            per_stop,
            sets.last().map(lines).unwrap_or_default()
        ));
    }
    Ok((
        (0..sets.len()).map(|i| i / per_stop).collect(),
        AssignedBy::Order,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::protocol::{Face, Pointing, Target};
    use crate::survey::setup::fixtures::setup;

    fn stops() -> ShaftStops {
        let w = |a: f64, b: f64| StopWindow {
            start_s: a,
            end_s: b,
        };
        ShaftStops {
            head: vec![w(0.0, 300.0), w(500.0, 800.0), w(1000.0, 1300.0)],
            foot: vec![w(350.0, 450.0), w(850.0, 950.0)],
            runs: vec![
                RunTravels {
                    descent: (300.0, 350.0),
                    ascent: (450.0, 500.0),
                },
                RunTravels {
                    descent: (800.0, 850.0),
                    ascent: (950.0, 1000.0),
                },
            ],
        }
    }

    fn set(number: usize, clock_s: Option<f64>) -> SessionSet {
        SessionSet {
            number,
            first_line: 10 * number - 9,
            last_line: 10 * number,
            clock_s,
            readings: vec![Reading {
                set: 1,
                face: Face::One,
                target: Target::AnchorMirror,
                pointings: vec![Pointing::new(1.0, Some(100.0))],
            }],
        }
    }

    fn session(station: &str, sets: Vec<SessionSet>) -> SessionInput {
        SessionInput {
            source: format!("{station}.gsi"),
            sha256: String::new(),
            session: GsiSession {
                station: station.into(),
                sets,
                pointings: 0,
                single_face_targets: Vec::new(),
                instrument_height_m: None,
                unknown_words: Vec::new(),
                other_lines: Vec::new(),
            },
        }
    }

    #[test]
    fn sets_go_to_their_stops_by_time_or_by_order() {
        let s = setup("S1", "S2", &["F1"], &["F2"]);
        let head = session("S1", (1..=3).map(|k| set(k, None)).collect());
        let foot = session(
            "S2",
            vec![
                set(1, Some(400.0)),
                set(2, Some(410.0)),
                set(3, Some(900.0)),
            ],
        );
        let a = assemble_protocol(&s, &[head, foot], &stops()).unwrap();
        let ids: Vec<&str> = a
            .protocol
            .set_measurements
            .iter()
            .map(|m| m.id.as_str())
            .collect();
        assert_eq!(ids, ["H1", "H2", "H3", "F1", "F2"]);
        let f1 = &a.protocol.set_measurements[3];
        assert_eq!(f1.readings.len(), 2, "two sets at the first foot stop");
        assert_eq!(f1.readings[1].set, 2);
        assert_eq!(f1.time_s, Some(405.0));
        assert_eq!(a.protocol.runs.len(), 2);
        assert_eq!(a.protocol.runs[1].descent.depart_s, Some(800.0));
        assert!(
            a.assignments[..3]
                .iter()
                .all(|x| x.assigned_by == AssignedBy::Order)
        );
        assert_eq!(a.assignments[5].stop, 2);
        assert_eq!(a.assignments[5].assigned_by, AssignedBy::Time);
    }

    /// The schedule's stops and runs, as a navigation of the recording finds them.
    fn stops_of(schedule: &crate::survey::simulation::PlateSchedule) -> ShaftStops {
        let window = |k: usize| StopWindow {
            start_s: schedule.stops[k].start_s,
            end_s: schedule.stops[k].end_s,
        };
        ShaftStops {
            head: std::iter::once(schedule.runs[0].head_before)
                .chain(schedule.runs.iter().map(|r| r.head_after))
                .map(window)
                .collect(),
            foot: schedule.runs.iter().map(|r| window(r.foot)).collect(),
            runs: schedule
                .runs
                .iter()
                .map(|r| RunTravels {
                    descent: (r.descent.depart_s, r.descent.arrive_s),
                    ascent: (r.ascent.depart_s, r.ascent.arrive_s),
                })
                .collect(),
        }
    }

    /// A simulated survey written as the instrument writes it (one session per station,
    /// own names), with and without time words, assembles back into the simulator's set
    /// measurements, reading for reading.
    #[test]
    fn field_files_of_a_simulated_survey_assemble_into_its_protocol() {
        use crate::nav::sim::{CampaignConfig, Simulation};
        use crate::pipeline::simulated_campaign::plate_schedule;
        use crate::survey::gsi::GsiClock;
        use crate::survey::gsi_session::read_session;
        use crate::survey::simulation::field_files::field_files;
        use crate::survey::simulation::{SurveySimConfig, simulate_survey};

        let truth = Simulation::new(CampaignConfig {
            runs: 3,
            alignment_s: 600.0,
            start_time_s: 345_600.0,
            ..CampaignConfig::default()
        })
        .unwrap()
        .truth();
        let schedule = plate_schedule(&truth).unwrap();
        let survey = simulate_survey(&schedule, &SurveySimConfig::default()).unwrap();
        let clock = GsiClock {
            offset_s: 345_600.0,
            month: 1,
            day: 9,
        };
        for clock in [Some(&clock), None] {
            let files = field_files(&survey.protocol, clock).unwrap();
            assert!(files.head_session.contains("OAKS") && files.foot_session.contains("9101"));
            assert_eq!(files.head_session.contains("19....+"), clock.is_some());
            let sessions: Vec<SessionInput> = [
                (&files.setup.head, &files.head_session),
                (&files.setup.foot, &files.foot_session),
            ]
            .into_iter()
            .map(|(station, text)| SessionInput {
                source: format!("{}.gsi", station.station),
                sha256: String::new(),
                session: read_session(text, station, &survey.net).unwrap(),
            })
            .collect();
            let a = assemble_protocol(&files.setup, &sessions, &stops_of(&schedule)).unwrap();
            let by = if clock.is_some() {
                AssignedBy::Time
            } else {
                AssignedBy::Order
            };
            assert!(a.assignments.iter().all(|x| x.assigned_by == by));
            let mut expected = survey.protocol.set_measurements.clone();
            let mut got = a.protocol.set_measurements.clone();
            expected.sort_by(|x, y| x.id.cmp(&y.id));
            got.sort_by(|x, y| x.id.cmp(&y.id));
            assert_eq!(got.len(), expected.len());
            for (g, e) in got.iter().zip(&expected) {
                assert_eq!((&g.id, &g.station), (&e.id, &e.station));
                assert_eq!(g.readings, e.readings, "{}", g.id);
                assert_eq!(
                    g.single_face_targets.is_empty(),
                    e.single_face_targets.is_empty()
                );
            }
            assert_eq!(a.protocol.runs.len(), 3);
            assert_eq!(a.protocol.runs[2].angles, survey.protocol.runs[2].angles);
        }
    }

    #[test]
    fn what_would_be_a_guess_is_refused_with_lines_and_times() {
        let s = setup("S1", "S2", &["F1"], &["F2"]);
        let foot = || session("S2", vec![set(1, None), set(2, None)]);
        // Four head sets on three stops.
        let head = session("S1", (1..=4).map(|k| set(k, None)).collect());
        let e = assemble_protocol(&s, &[head, foot()], &stops()).unwrap_err();
        assert!(
            e.to_string().contains(
                "4 sets (S1.gsi lines 1–10, 11–20, 21–30, 31–40) cannot be spread evenly"
            ),
            "{e}"
        );
        // A set between two stops.
        let head = session(
            "S1",
            vec![
                set(1, Some(100.0)),
                set(2, Some(900.0)),
                set(3, Some(1100.0)),
            ],
        );
        let e = assemble_protocol(&s, &[head, foot()], &stops()).unwrap_err();
        assert!(
            e.to_string()
                .contains("S1.gsi lines 11–20 (set 2) at 900 s falls in no stop"),
            "{e}"
        );
        // A station without a file.
        let e = assemble_protocol(&s, &[foot()], &stops()).unwrap_err();
        assert!(matches!(
            e,
            AssemblyError::NoSession {
                station: ShaftStation::Head,
                ..
            }
        ));
    }
}
