//! What an evaluation whose heading changes come from a navigation reports besides the
//! survey's result: the ZUPT quality test of every stop ((3.61)–(3.63), see
//! [`crate::nav::zupt_test`]), the ride report of every travel (ch. 8, see
//! [`crate::nav::ride`]) with the run it belongs to, and the position transfer head → foot
//! ([`super::position_transfer`]). A stop that fails the ZUPT test is also named in the
//! evaluation's screening (the run whose travel departs from or arrives at it is excluded
//! from the screened result, with the test's reason; see [`super::travels::candidates`]).

use super::assembly::ProtocolAssembly;
use super::position_transfer::PositionTransfer;
use super::travels::MatchedTravel;
use crate::nav::NavigationSolution;
use crate::nav::ride::{RideLimits, RideReport};
use crate::nav::zupt_test::ZuptTest;
use crate::survey::protocol::TravelDirection;
use serde::{Deserialize, Serialize};
use utoipa::ToSchema;

/// The navigation's part of an evaluation's report.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct EvaluationNavigationReport {
    /// Every stationary period of the navigation, the alignment's first, with its ZUPT
    /// test.
    pub stops: Vec<StopVerdict>,
    /// Stops that failed the ZUPT test ("repeat the stop").
    pub failed_stops: usize,
    /// Every delivered travel's ride, in time order.
    pub rides: Vec<RunRide>,
    /// The limits the rides were checked against.
    pub ride_limits: RideLimits,
    /// Rides over any limit.
    pub rides_over_limits: usize,
    /// The position transfer head → foot.
    pub position_transfer: PositionTransfer,
    /// How the protocol was assembled from a set-up and GSI session files on this
    /// navigation's stops; `None` for a written protocol.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub assembly: Option<Box<ProtocolAssembly>>,
}

/// One stop and its ZUPT test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StopVerdict {
    /// Index into the navigation's `stationary`.
    pub stationary: usize,
    /// Start of the stop (s, recording time).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
    /// Clamped at the head or foot (otherwise hanging on the rope).
    pub clamped: bool,
    /// The protocol's run whose travel arrived at this stop (none for the alignment's, or
    /// for a stop no matched travel reaches).
    pub run: Option<u32>,
    /// … and which of its travels.
    pub arrived_by: Option<TravelDirection>,
    /// The test; `None` for a stop with too few ZUPT epochs to fit.
    pub zupt_test: Option<ZuptTest>,
}

/// One travel's ride, with its run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct RunRide {
    /// The protocol's run, when the travel was matched to one.
    pub run: Option<u32>,
    /// … and which of its travels.
    pub direction: Option<TravelDirection>,
    /// The ride.
    #[serde(flatten)]
    pub ride: RideReport,
}

/// The report of `solution`, whose travels `matches` matched to the protocol's runs.
pub fn navigation_report(
    solution: &NavigationSolution,
    matches: &[MatchedTravel],
    position_transfer: PositionTransfer,
) -> EvaluationNavigationReport {
    let stops = stop_verdicts(solution, matches);
    let rides = run_rides(solution, matches);
    EvaluationNavigationReport {
        failed_stops: failed_stops(&stops),
        rides_over_limits: rides_over_limits(&rides),
        stops,
        rides,
        assembly: None,
        ride_limits: solution.ride_limits.clone(),
        position_transfer,
    }
}

/// The run and direction of travel `travel` of the solution, if `matches` matched it.
fn run_of_travel(matches: &[MatchedTravel], travel: usize) -> Option<(u32, TravelDirection)> {
    matches
        .iter()
        .find(|m| m.travel == travel)
        .map(|m| (m.run, m.direction))
}

/// Every stationary period of `solution` with its ZUPT test and the run that arrived at
/// it (none where `matches` is empty: a navigation not yet matched to a protocol).
pub fn stop_verdicts(solution: &NavigationSolution, matches: &[MatchedTravel]) -> Vec<StopVerdict> {
    solution
        .stationary
        .iter()
        .enumerate()
        .map(|(i, st)| {
            let arrival = solution
                .travels
                .iter()
                .position(|t| t.to_stationary == i)
                .and_then(|travel| run_of_travel(matches, travel));
            StopVerdict {
                stationary: i,
                start_s: st.start_s,
                end_s: st.end_s,
                clamped: st.clamped,
                run: arrival.map(|a| a.0),
                arrived_by: arrival.map(|a| a.1),
                zupt_test: st.zupt_test.clone(),
            }
        })
        .collect()
}

/// Every ride of `solution` with the run it belongs to where `matches` says.
pub fn run_rides(solution: &NavigationSolution, matches: &[MatchedTravel]) -> Vec<RunRide> {
    solution
        .rides
        .iter()
        .map(|r| {
            let matched = solution
                .travels
                .iter()
                .position(|t| t.depart_s == r.depart_s && t.arrive_s == r.arrive_s)
                .and_then(|travel| run_of_travel(matches, travel));
            RunRide {
                run: matched.map(|m| m.0),
                direction: matched.map(|m| m.1),
                ride: r.clone(),
            }
        })
        .collect()
}

/// How many stops failed the ZUPT test ("repeat the stop").
pub fn failed_stops(stops: &[StopVerdict]) -> usize {
    stops
        .iter()
        .filter(|s| s.zupt_test.as_ref().is_some_and(|z| !z.accepted))
        .count()
}

/// How many rides exceeded a limit.
pub fn rides_over_limits(rides: &[RunRide]) -> usize {
    rides
        .iter()
        .filter(|r| !r.ride.exceedances.is_empty())
        .count()
}
