//! The campaign evaluation: protocol + net (+ headings) → [`Evaluation`].
//!
//! Steps, one file each: check the protocol ([`checks`]); reduce the direction sets and
//! find them by id ([`sets`]); β per far target at each end ([`ends`]); per run α, the
//! re-seat correction, Ψ (7.2) and ΔΨ (7.4) ([`runs`]); then the screening
//! ([`screen`](crate::survey::screening::screen)); ΔΨ per reflector and combined over all
//! runs and over the screened runs, with t_u and its deviation for every far-target pair
//! (7.3) ([`transfer_over`](crate::survey::transfer::transfer_over)); the budgets (7.1),
//! (7.7); the gyro comparison.

mod checks;
mod ends;
mod runs;
mod sets;

use super::budget::{GyroBudget, InsBudget};
use super::comparison::welch_comparison;
use super::error::EvaluationError;
use super::headings::{self, HeadingInput};
use super::net::{Net, NetIndex};
use super::params::EvaluationParams;
use super::protocol::{PooledDeltaPsi, Protocol, Run};
use super::result::{Evaluation, GyroBudgetResult, InsBudgetResult, TransferResult};
use super::screening::{RunUnderScreening, screen};
use super::transfer::{RunDeltaPsi, transfer_over};
use checks::{check_pooled, check_run_numbers};
use ends::end;
use runs::{RunData, run_data};
use sets::reduce_all;
use std::collections::HashMap;

/// Evaluate a campaign. See the module documentation of [`crate::survey`].
pub fn evaluate(
    net: &Net,
    protocol: &Protocol,
    headings: Option<&HeadingInput>,
    params: &EvaluationParams,
) -> Result<Evaluation, EvaluationError> {
    params.validate()?;
    let net_index = NetIndex::new(net)?;
    let mut warnings = Vec::new();
    check_run_numbers(protocol)?;

    let reductions = reduce_all(protocol, params, &mut warnings)?;
    let head = end(&net_index, &protocol.head, "head", &reductions)?;
    let foot = end(&net_index, &protocol.foot, "foot", &reductions)?;

    let resolved = match headings {
        Some(h) => {
            let windows = headings::windows(protocol);
            let travels = headings::resolve(h, &windows, params.attitude_max_gap_s)?;
            windows
                .iter()
                .zip(travels)
                .filter_map(|(w, t)| Some(((w.run, w.direction), t?)))
                .collect()
        }
        None => HashMap::new(),
    };

    let pooled = check_pooled(protocol)?;
    let mut runs: Vec<&Run> = protocol.runs.iter().collect();
    runs.sort_by_key(|r| r.number);
    let mut data = Vec::with_capacity(runs.len());
    for run in runs {
        data.push(run_data(
            run,
            protocol,
            &reductions,
            &resolved,
            pooled,
            &mut warnings,
        )?);
    }
    if pooled.is_none() && !data.iter().any(|d| d.per_reflector.is_some()) {
        return Err(EvaluationError::NoRunsWithData);
    }

    let mut under_screening: Vec<RunUnderScreening<'_>> = data
        .iter_mut()
        .map(|d| RunUnderScreening {
            number: d.result.number,
            durations: &d.durations,
            delta_psi: d.per_reflector.as_deref(),
            pooled: d.pooled,
            in_all_runs: d.result.in_all_runs,
            exclusions: &mut d.result.exclusions,
            in_screened: &mut d.result.in_screened,
        })
        .collect();
    let screening = screen(&mut under_screening, params, pooled, &mut warnings);

    let pooled_in_screened = pooled.filter(|p| {
        p.runs.iter().all(|n| {
            data.iter()
                .any(|d| d.result.number == *n && d.result.in_screened)
        })
    });
    let all_runs = transfer_of(&data, |d| d.result.in_all_runs, pooled, &head, &foot);
    let screened_result = transfer_of(
        &data,
        |d| d.result.in_screened,
        pooled_in_screened,
        &head,
        &foot,
    );

    let gyro_total = params.gyro_budget.total_mgon();
    let ins_total = params.ins_budget.total_mgon();
    let gyro_comparison = match screened_result.mean_deviation_mgon {
        Some(mean) if params.gyro_comparison.enabled => Some(welch_comparison(
            params.gyro_comparison.gyro_mean_mgon,
            gyro_total,
            mean,
            ins_total,
            &params.gyro_comparison,
        )?),
        _ => None,
    };

    Ok(Evaluation {
        campaign: protocol.campaign.clone(),
        net_id: net.id.clone(),
        net_name: net.name.clone(),
        heading_source: headings.map(|h| h.source().to_owned()),
        head: head.result,
        foot: foot.result,
        set_measurements: reductions.iter().map(|(_, r)| r.report.clone()).collect(),
        runs: data.into_iter().map(|d| d.result).collect(),
        all_runs,
        screened: screened_result,
        screening,
        gyro_budget: GyroBudgetResult {
            terms: params.gyro_budget,
            total_mgon: gyro_total,
        },
        ins_budget: InsBudgetResult {
            terms: params.ins_budget,
            total_mgon: ins_total,
        },
        gyro_comparison,
        warnings,
    })
}

/// The transfer over the runs that `selected` picks (or over a pooled value).
fn transfer_of(
    data: &[RunData],
    selected: impl Fn(&RunData) -> bool,
    pooled: Option<&PooledDeltaPsi>,
    head: &ends::EndData,
    foot: &ends::EndData,
) -> TransferResult {
    let runs: Vec<RunDeltaPsi<'_>> = data
        .iter()
        .filter(|d| selected(d))
        .map(|d| RunDeltaPsi {
            number: d.result.number,
            per_reflector: d.per_reflector.as_deref(),
        })
        .collect();
    transfer_over(&runs, pooled, &head.targets, &foot.targets)
}

/// Budget totals without an evaluation (the seed's 1.3 and 1.5 mgon with the defaults).
pub fn budget_totals(gyro: &GyroBudget, ins: &InsBudget) -> (f64, f64) {
    (gyro.total_mgon(), ins.total_mgon())
}

#[cfg(test)]
mod tests {
    // The evaluation is tested end to end in tests/survey_*.rs.
    use super::*;

    #[test]
    fn budget_totals_are_the_seeds() {
        let (g, i) = budget_totals(&GyroBudget::default(), &InsBudget::default());
        assert!((g - 1.261).abs() < 0.001 && (i - 1.5).abs() < 1e-12);
    }
}
