//! The pipeline: IMU recording → navigation → survey evaluation → figures, as pure code
//! that joins [`crate::imu`], [`crate::nav`], [`crate::survey`] and [`crate::plots`]. The
//! service's job chain and the CLI call it; nothing here does I/O beyond the `Read` and
//! `Write` passed in, and nothing is async.
//!
//! - [`navigation`]: the navigation parameters of a campaign (head position, protocol),
//!   their cache key, and [`navigation::navigate_recording`], the two streaming passes over a
//!   recording with progress and cancellation;
//! - [`travels`]: navigation travels → the protocol's runs, and the survey's heading input
//!   with σ;
//! - [`evaluate_navigated`]: both, then [`crate::survey::evaluate`];
//! - [`figures`]: navigation series → [`crate::plots::TravelProfile`]s, evaluation →
//!   [`crate::plots::ReflectorDeltaPsi`], and the SVGs;
//! - [`simulated_campaign`]: the navigation simulator's truth as the plate schedule of the
//!   survey simulator ([`crate::survey::simulation`]) → a net and a protocol with direction
//!   sets, and the IMU record, so a simulated campaign has a known t_u and goes through
//!   the same path as a user's files.

pub mod assembly;
pub mod figures;
pub mod navigation;
pub mod navigation_report;
pub mod position_transfer;
pub mod simulated_campaign;
pub mod spill;
pub mod travels;

use crate::nav::NavigationSolution;
use crate::survey::{Evaluation, EvaluationError, EvaluationParams, Net, Protocol};
use travels::{MatchError, MatchedTravel};

/// Why an evaluation with a navigation failed, naming the step.
#[derive(Debug, thiserror::Error)]
pub enum EvaluateNavigatedError {
    /// The navigation's travels do not fit the protocol's runs.
    #[error("matching the navigation's travels to the protocol's runs: {0}")]
    Matching(#[from] MatchError),
    /// The survey evaluation failed.
    #[error("evaluation: {0}")]
    Evaluation(#[from] EvaluationError),
}

/// An evaluation whose heading changes come from a navigation.
#[derive(Clone, Debug, PartialEq)]
pub struct NavigatedEvaluation {
    /// The evaluation.
    pub evaluation: Evaluation,
    /// Which navigation travel is which run's descent or ascent.
    pub matches: Vec<MatchedTravel>,
    /// The position transfer head → foot by the navigation, beside the net.
    pub position_transfer: position_transfer::PositionTransfer,
    /// The ZUPT verdicts per stop, the rides and the position transfer, as the
    /// evaluation's report shows them.
    pub report: navigation_report::EvaluationNavigationReport,
}

/// Evaluate a campaign with the heading changes of a navigation: match its travels to the
/// protocol's runs ([`travels::match_travels`]), build the labelled heading input with
/// each change's σ, and evaluate. `source` names the navigation in the report (e.g. file
/// hash and software version); `transfer` is what the user knows about the site for the
/// position transfer (grid convergence, deflections, plate offsets).
pub fn evaluate_navigated(
    net: &Net,
    protocol: &Protocol,
    solution: &NavigationSolution,
    source: &str,
    params: &EvaluationParams,
    transfer: &position_transfer::PositionTransferParams,
) -> Result<NavigatedEvaluation, EvaluateNavigatedError> {
    let candidates = travels::candidates(solution);
    let matches = travels::match_travels(protocol, &travels::candidate_travels(&candidates))?;
    let headings = travels::heading_input(source, &candidates, &matches);
    let evaluation = crate::survey::evaluate(net, protocol, Some(&headings), params)?;
    let run_of_stationary = |stationary: usize| {
        matches
            .iter()
            .find(|m| {
                m.direction == crate::survey::protocol::TravelDirection::Descent
                    && candidates
                        .get(m.travel)
                        .is_some_and(|c| c.travel.to_stationary == stationary)
            })
            .map(|m| m.run)
    };
    let position_transfer = position_transfer::position_transfer(
        solution,
        Some(protocol),
        Some(net),
        &run_of_stationary,
        transfer,
    );
    let report =
        navigation_report::navigation_report(solution, &matches, position_transfer.clone());
    Ok(NavigatedEvaluation {
        evaluation,
        matches,
        position_transfer,
        report,
    })
}
