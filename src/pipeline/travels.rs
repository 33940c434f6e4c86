//! Navigation travels → the protocol's runs: which travel of the navigation is the descent
//! or the ascent of which run, and the survey's heading input built from that, labelled,
//! with each heading change's standard deviation.
//!
//! Matching, in this order:
//! 1. a protocol travel with a time window (`depart_s` and `arrive_s`) takes the
//!    navigation travel whose interval overlaps the window; exactly one may overlap;
//! 2. the protocol travels without a window take the navigation travels not matched in
//!    step 1, in time order, provided the counts agree and the result stays in time order
//!    with the travels matched by window.
//!
//! Either way every navigation travel is used at most once, and its height change must go
//! the way the protocol says (down for a descent, up for an ascent) when it is larger than
//! [`MIN_DIRECTION_HEIGHT_M`]. Protocol times are on the campaign's time scale, which must
//! be the recording's time base.

use crate::nav::solution::TravelSummary;
use crate::survey::protocol::{Protocol, TravelDirection};
use crate::survey::{HeadingInput, TravelHeading};
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// Height changes smaller than this (m) do not tell a descent from an ascent.
pub const MIN_DIRECTION_HEIGHT_M: f64 = 1.0;

/// How a navigation travel was assigned to a protocol travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum MatchMethod {
    /// By overlap with the protocol's time window.
    Window,
    /// By order among the travels without a window.
    Order,
}

/// One navigation travel assigned to one travel of one run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct MatchedTravel {
    /// Run number in the protocol.
    pub run: u32,
    /// Descent or ascent.
    pub direction: TravelDirection,
    /// Index into the navigation's `travels`.
    pub travel: usize,
    /// How it was matched.
    pub method: MatchMethod,
}

/// Why travels could not be matched.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MatchError {
    /// No navigation travel overlaps a protocol window.
    #[error(
        "run {run}, {direction}: no travel of the navigation overlaps the protocol's window {depart_s} s – {arrive_s} s (navigation travels: {travels}); check that the protocol's times are on the recording's time base"
    )]
    NoTravelInWindow {
        /// Run number.
        run: u32,
        /// Descent or ascent.
        direction: TravelDirection,
        /// The window's departure, s.
        depart_s: f64,
        /// The window's arrival, s.
        arrive_s: f64,
        /// The navigation's travels, for the message.
        travels: String,
    },
    /// Several navigation travels overlap a protocol window.
    #[error(
        "run {run}, {direction}: navigation travels {candidates:?} all overlap the protocol's window"
    )]
    AmbiguousWindow {
        /// Run number.
        run: u32,
        /// Descent or ascent.
        direction: TravelDirection,
        /// Indices of the navigation travels.
        candidates: Vec<usize>,
    },
    /// One navigation travel was claimed by two protocol travels.
    #[error(
        "navigation travel {travel} overlaps the windows of both run {first_run} {first_direction} and run {second_run} {second_direction}"
    )]
    TravelUsedTwice {
        /// Index of the navigation travel.
        travel: usize,
        /// First claimant.
        first_run: u32,
        /// Its direction.
        first_direction: TravelDirection,
        /// Second claimant.
        second_run: u32,
        /// Its direction.
        second_direction: TravelDirection,
    },
    /// A travel goes the wrong way.
    #[error(
        "run {run}, {direction}: navigation travel {travel} changes the height by {height_change_m:+.1} m, which is not a {direction}"
    )]
    WrongDirection {
        /// Run number.
        run: u32,
        /// Descent or ascent.
        direction: TravelDirection,
        /// Index of the navigation travel.
        travel: usize,
        /// Its height change, m.
        height_change_m: f64,
    },
    /// Matching by order needs as many navigation travels as protocol travels.
    #[error(
        "{protocol} travels of the protocol have no time window, but {navigation} travels of the navigation are left to match them by order; give the runs' departure and arrival times"
    )]
    CountMismatch {
        /// Protocol travels without a window.
        protocol: usize,
        /// Navigation travels not matched by window.
        navigation: usize,
    },
    /// Matching by order would put travels out of time order.
    #[error(
        "run {run}, {direction}: matched by order to navigation travel {travel}, which is out of time order with the travels matched by window"
    )]
    OutOfOrder {
        /// Run number.
        run: u32,
        /// Descent or ascent.
        direction: TravelDirection,
        /// Index of the navigation travel.
        travel: usize,
    },
}

/// A protocol travel: run, direction, and its window (departure, arrival) if given.
type ProtocolTravel = (u32, TravelDirection, Option<(f64, f64)>);

/// The protocol's travels in run order (descent, then ascent), with their windows.
fn protocol_travels(protocol: &Protocol) -> Vec<ProtocolTravel> {
    let mut runs: Vec<_> = protocol.runs.iter().collect();
    runs.sort_by_key(|r| r.number);
    runs.iter()
        .flat_map(|r| {
            [
                (TravelDirection::Descent, &r.descent),
                (TravelDirection::Ascent, &r.ascent),
            ]
            .map(|(d, t)| {
                let window = match (t.depart_s, t.arrive_s) {
                    (Some(a), Some(b)) if a.is_finite() && b.is_finite() && b >= a => Some((a, b)),
                    _ => None,
                };
                (r.number, d, window)
            })
        })
        .collect()
}

fn check_direction(
    run: u32,
    direction: TravelDirection,
    index: usize,
    t: &TravelSummary,
) -> Result<(), MatchError> {
    let wrong = match direction {
        TravelDirection::Descent => t.height_change_m > MIN_DIRECTION_HEIGHT_M,
        TravelDirection::Ascent => t.height_change_m < -MIN_DIRECTION_HEIGHT_M,
    };
    if wrong {
        return Err(MatchError::WrongDirection {
            run,
            direction,
            travel: index,
            height_change_m: t.height_change_m,
        });
    }
    Ok(())
}

/// Assign the navigation's travels to the protocol's runs (module documentation). The
/// result is in the protocol's run order, descent before ascent.
pub fn match_travels(
    protocol: &Protocol,
    travels: &[TravelSummary],
) -> Result<Vec<MatchedTravel>, MatchError> {
    let wanted = protocol_travels(protocol);
    let mut assigned: Vec<Option<MatchedTravel>> = vec![None; wanted.len()];
    let mut owner: Vec<Option<usize>> = vec![None; travels.len()];
    for (k, &(run, direction, window)) in wanted.iter().enumerate() {
        let Some((d, a)) = window else { continue };
        let overlapping: Vec<usize> = travels
            .iter()
            .enumerate()
            .filter(|(_, t)| t.depart_s.max(d) < t.arrive_s.min(a))
            .map(|(i, _)| i)
            .collect();
        let index = match overlapping.as_slice() {
            [i] => *i,
            [] => {
                return Err(MatchError::NoTravelInWindow {
                    run,
                    direction,
                    depart_s: d,
                    arrive_s: a,
                    travels: describe(travels),
                });
            }
            many => {
                return Err(MatchError::AmbiguousWindow {
                    run,
                    direction,
                    candidates: many.to_vec(),
                });
            }
        };
        if let Some(other) = owner[index] {
            let (first_run, first_direction, _) = wanted[other];
            return Err(MatchError::TravelUsedTwice {
                travel: index,
                first_run,
                first_direction,
                second_run: run,
                second_direction: direction,
            });
        }
        check_direction(run, direction, index, &travels[index])?;
        owner[index] = Some(k);
        assigned[k] = Some(MatchedTravel {
            run,
            direction,
            travel: index,
            method: MatchMethod::Window,
        });
    }

    let open: Vec<usize> = (0..wanted.len())
        .filter(|&k| assigned[k].is_none())
        .collect();
    if !open.is_empty() {
        let mut free: Vec<usize> = (0..travels.len()).filter(|&i| owner[i].is_none()).collect();
        free.sort_by(|&a, &b| travels[a].depart_s.total_cmp(&travels[b].depart_s));
        if free.len() != open.len() {
            return Err(MatchError::CountMismatch {
                protocol: open.len(),
                navigation: free.len(),
            });
        }
        for (&k, &index) in open.iter().zip(&free) {
            let (run, direction, _) = wanted[k];
            check_direction(run, direction, index, &travels[index])?;
            assigned[k] = Some(MatchedTravel {
                run,
                direction,
                travel: index,
                method: MatchMethod::Order,
            });
        }
        // Every protocol travel is now assigned; order-matched ones must keep the time
        // order of the whole sequence.
        let departures: Vec<f64> = assigned
            .iter()
            .flatten()
            .map(|m| travels[m.travel].depart_s)
            .collect();
        for (k, m) in assigned.iter().flatten().enumerate() {
            let after_previous = k == 0 || departures[k - 1] < departures[k];
            let before_next = k + 1 == departures.len() || departures[k] < departures[k + 1];
            if m.method == MatchMethod::Order && !(after_previous && before_next) {
                return Err(MatchError::OutOfOrder {
                    run: m.run,
                    direction: m.direction,
                    travel: m.travel,
                });
            }
        }
    }
    Ok(assigned.into_iter().flatten().collect())
}

fn describe(travels: &[TravelSummary]) -> String {
    if travels.is_empty() {
        return "none".into();
    }
    let list: Vec<String> = travels
        .iter()
        .take(12)
        .map(|t| format!("{:.0}–{:.0} s", t.depart_s, t.arrive_s))
        .collect();
    let more = travels.len().saturating_sub(12);
    if more > 0 {
        format!("{}, and {more} more", list.join(", "))
    } else {
        list.join(", ")
    }
}

/// Label a navigation's travels without a protocol: in time order, run 1's descent, run
/// 1's ascent, run 2's descent, … by the sign of the height change (a travel that does not
/// change the height by [`MIN_DIRECTION_HEIGHT_M`] is left out). For figures of a
/// navigation on its own.
pub fn label_by_order(travels: &[TravelSummary]) -> Vec<MatchedTravel> {
    let mut order: Vec<usize> = (0..travels.len()).collect();
    order.sort_by(|&a, &b| travels[a].depart_s.total_cmp(&travels[b].depart_s));
    let mut run = 0;
    let mut out = Vec::new();
    for i in order {
        let h = travels[i].height_change_m;
        let direction = if h < -MIN_DIRECTION_HEIGHT_M {
            run += 1;
            TravelDirection::Descent
        } else if h > MIN_DIRECTION_HEIGHT_M {
            run = run.max(1);
            TravelDirection::Ascent
        } else {
            continue;
        };
        out.push(MatchedTravel {
            run,
            direction,
            travel: i,
            method: MatchMethod::Order,
        });
    }
    out
}

/// The matches an evaluation used, recovered from its runs' travels: each travel result
/// carries the departure and arrival epochs of the navigation travel it took.
pub fn matches_of_evaluation(
    evaluation: &crate::survey::Evaluation,
    travels: &[TravelSummary],
) -> Vec<MatchedTravel> {
    let mut out = Vec::new();
    for run in &evaluation.runs {
        for (direction, t) in [
            (TravelDirection::Descent, &run.descent),
            (TravelDirection::Ascent, &run.ascent),
        ] {
            let Some(t) = t else { continue };
            let (Some(d), Some(a)) = (t.depart_s, t.arrive_s) else {
                continue;
            };
            if let Some(i) = travels
                .iter()
                .position(|n| n.depart_s == d && n.arrive_s == a)
            {
                out.push(MatchedTravel {
                    run: run.number,
                    direction,
                    travel: i,
                    method: MatchMethod::Window,
                });
            }
        }
    }
    out
}

/// A navigation travel as a candidate for a protocol travel: delivered (with its heading
/// change) or failed, and what the navigation doubts about it.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The travel; for a failed one its heading change is 0 and means nothing.
    pub travel: TravelSummary,
    /// Why the navigation could not measure it.
    pub failure: Option<String>,
    /// Doubts: a stop at either end that failed the ZUPT test.
    pub flags: Vec<String>,
}

impl Candidate {
    /// A delivered travel without doubts.
    pub fn delivered(travel: &TravelSummary) -> Self {
        Candidate {
            travel: travel.clone(),
            failure: None,
            flags: Vec::new(),
        }
    }
}

/// The travels of candidates, for [`match_travels`].
pub fn candidate_travels(candidates: &[Candidate]) -> Vec<TravelSummary> {
    candidates.iter().map(|c| c.travel.clone()).collect()
}

/// Every travel of a navigation, the delivered ones first (so that a candidate's index is
/// the travel's index in the solution's `travels`), then the failed ones, with the ZUPT
/// verdicts of the stops at their ends: so that a run whose travel failed is excluded with
/// the navigation's reason instead of failing the matching.
pub fn candidates(solution: &crate::nav::NavigationSolution) -> Vec<Candidate> {
    let stop_flag = |index: usize, end: &str| {
        let st = solution.stationary.get(index)?;
        let z = st.zupt_test.as_ref()?;
        (!z.accepted).then(|| {
            format!(
                "the stop {end} ({:.1}–{:.1} s) failed the ZUPT test: {}",
                st.start_s,
                st.end_s,
                z.reason.as_deref().unwrap_or("repeat the stop")
            )
        })
    };
    solution
        .travels
        .iter()
        .map(|t| Candidate {
            travel: t.clone(),
            failure: None,
            flags: [
                stop_flag(t.from_stationary, "departed from"),
                stop_flag(t.to_stationary, "arrived at"),
            ]
            .into_iter()
            .flatten()
            .collect(),
        })
        .chain(solution.failed_travels.iter().map(|f| Candidate {
            travel: TravelSummary {
                depart_s: f.depart_s,
                arrive_s: f.arrive_s,
                heading_change_deg: 0.0,
                heading_change_sd_deg: 0.0,
                height_change_m: f.height_change_m,
                from_stationary: f.from_stationary,
                to_stationary: f.to_stationary,
            },
            failure: Some(format!("the navigation failed this travel: {}", f.reason)),
            flags: Vec::new(),
        }))
        .collect()
}

/// The survey's heading input from matched navigation travels: one labelled travel per
/// match, with the navigation's departure and arrival epochs, heading change and σ, and
/// the navigation's failure or doubts.
pub fn heading_input(
    source: impl Into<String>,
    candidates: &[Candidate],
    matches: &[MatchedTravel],
) -> HeadingInput {
    HeadingInput::from_travels(
        source,
        matches.iter().filter_map(|m| {
            let c = candidates.get(m.travel)?;
            let t = &c.travel;
            Some(TravelHeading {
                run: Some(m.run),
                direction: Some(m.direction),
                depart_s: t.depart_s,
                arrive_s: t.arrive_s,
                heading_change_deg: t.heading_change_deg,
                heading_change_sd_deg: Some(t.heading_change_sd_deg),
                height_change_m: Some(t.height_change_m),
                failure: c.failure.clone(),
                flags: c.flags.clone(),
            })
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::protocol::{Run, ShaftEnd, Travel};

    fn nav_travel(depart_s: f64, arrive_s: f64, height_change_m: f64) -> TravelSummary {
        TravelSummary {
            depart_s,
            arrive_s,
            heading_change_deg: 0.01,
            heading_change_sd_deg: 1e-4,
            height_change_m,
            from_stationary: 0,
            to_stationary: 0,
        }
    }

    fn protocol(windows: &[Option<(f64, f64)>]) -> Protocol {
        let travel = |w: &Option<(f64, f64)>| Travel {
            depart_s: w.map(|w| w.0),
            arrive_s: w.map(|w| w.1),
            ..Travel::default()
        };
        let end = || ShaftEnd {
            station: "S".into(),
            far_targets: vec![],
            connection_sets: vec![],
        };
        Protocol {
            campaign: "test".into(),
            date: None,
            time_scale: None,
            notes: None,
            head: end(),
            foot: end(),
            set_measurements: vec![],
            runs: windows
                .chunks(2)
                .enumerate()
                .map(|(i, w)| Run {
                    number: i as u32 + 1,
                    descent: travel(&w[0]),
                    ascent: travel(&w[1]),
                    angles: None,
                    exclusion: None,
                })
                .collect(),
            pooled_delta_psi: None,
        }
    }

    fn nav() -> Vec<TravelSummary> {
        vec![
            nav_travel(100.0, 170.0, -800.0),
            nav_travel(350.0, 420.0, 800.0),
            nav_travel(720.0, 790.0, -800.0),
            nav_travel(970.0, 1040.0, 800.0),
        ]
    }

    #[test]
    fn windows_pick_the_overlapping_travel_even_when_rounded() {
        let p = protocol(&[
            Some((101.0, 169.0)),
            Some((349.0, 421.0)),
            Some((720.0, 790.0)),
            Some((970.0, 1040.0)),
        ]);
        let m = match_travels(&p, &nav()).unwrap();
        assert_eq!(m.iter().map(|m| m.travel).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert!(m.iter().all(|m| m.method == MatchMethod::Window));
        assert_eq!((m[3].run, m[3].direction), (2, TravelDirection::Ascent));
        let candidates: Vec<Candidate> = nav().iter().map(Candidate::delivered).collect();
        let input = heading_input("nav", &candidates, &m);
        let HeadingInput::Travels { travels, .. } = input else {
            panic!("travel input expected")
        };
        assert_eq!(travels[2].run, Some(2));
        assert_eq!(travels[2].heading_change_sd_deg, Some(1e-4));
    }

    #[test]
    fn without_windows_travels_go_by_order_with_the_direction_checked() {
        let m = match_travels(&protocol(&[None, None, None, None]), &nav()).unwrap();
        assert_eq!(m.iter().map(|m| m.travel).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert!(m.iter().all(|m| m.method == MatchMethod::Order));
        // A missing travel (three instead of four) is a count mismatch, not a shift.
        let short = &nav()[1..];
        let e = match_travels(&protocol(&[None, None, None, None]), short).unwrap_err();
        assert_eq!(
            e,
            MatchError::CountMismatch {
                protocol: 4,
                navigation: 3
            }
        );
        // Two ascents in a row: the first protocol travel is a descent.
        let mut swapped = nav();
        swapped.swap(0, 1);
        swapped[0].depart_s = 10.0;
        let e = match_travels(&protocol(&[None, None, None, None]), &swapped).unwrap_err();
        assert!(
            matches!(e, MatchError::WrongDirection { run: 1, .. }),
            "{e}"
        );
    }

    #[test]
    fn mixed_windows_and_order_stay_in_time_order() {
        let p = protocol(&[None, Some((350.0, 420.0)), None, Some((970.0, 1040.0))]);
        let m = match_travels(&p, &nav()).unwrap();
        assert_eq!(m.iter().map(|m| m.travel).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert_eq!(m[0].method, MatchMethod::Order);
        assert_eq!(m[1].method, MatchMethod::Window);
        // Windows that claim travels out of the run order leave the rest out of order.
        let p = protocol(&[None, Some((970.0, 1040.0)), None, Some((350.0, 420.0))]);
        let e = match_travels(&p, &nav()).unwrap_err();
        assert!(matches!(e, MatchError::OutOfOrder { .. }), "{e}");
    }

    #[test]
    fn labels_by_order_follow_the_height_changes() {
        let mut travels = nav();
        travels.push(nav_travel(1200.0, 1210.0, 0.2));
        let m = label_by_order(&travels);
        assert_eq!(m.len(), 4);
        assert_eq!((m[2].run, m[2].direction), (2, TravelDirection::Descent));
        assert_eq!((m[3].run, m[3].direction), (2, TravelDirection::Ascent));
    }

    #[test]
    fn window_errors_name_the_run() {
        let p = protocol(&[Some((2000.0, 2070.0)), None]);
        let e = match_travels(&p, &nav()).unwrap_err();
        assert!(matches!(e, MatchError::NoTravelInWindow { run: 1, .. }));
        assert!(e.to_string().contains("100–170 s"), "{e}");
        let p = protocol(&[Some((100.0, 800.0)), None]);
        assert!(matches!(
            match_travels(&p, &nav()).unwrap_err(),
            MatchError::AmbiguousWindow { run: 1, .. }
        ));
        let p = protocol(&[Some((100.0, 150.0)), Some((150.0, 170.0))]);
        assert!(matches!(
            match_travels(&p, &nav()).unwrap_err(),
            MatchError::TravelUsedTwice { travel: 0, .. }
        ));
        let p = protocol(&[Some((350.0, 420.0)), None]);
        assert!(matches!(
            match_travels(&p, &nav()).unwrap_err(),
            MatchError::WrongDirection {
                run: 1,
                travel: 1,
                ..
            }
        ));
    }
}
