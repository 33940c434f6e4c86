//! Run screening: why a run is left out of the screened result.
//!
//! Three reasons, each recorded with its numbers:
//! 1. the protocol excludes the run (e.g. failed far-target readings);
//! 2. a travel took longer than `max_travel_duration_s`: the free-inertial heading drift
//!    grows with time (0.002 °/h of bias repeatability alone gives 0.37 mgon in 10 min);
//!    the seed could not use the run with the 34-minute stoppage of January 2005;
//! 3. a statistical outlier by the leave-one-out test below (run 3 of January 2005 was
//!    dropped for "too large a deviation from the mean").
//!
//! # Outlier test
//!
//! The tested value of a run is its ΔΨ averaged over the reflectors that every tested run
//! has (the reflectors share the IMU's Ψ, so a bad run is bad for both). For each run i of
//! n, compare xᵢ with the mean x̄₋ᵢ and standard deviation s₋ᵢ of the other n − 1 runs:
//!
//! ```text
//! tᵢ = (xᵢ − x̄₋ᵢ) / (s₋ᵢ √(1 + 1/(n − 1)))
//! ```
//!
//! Under the null hypothesis (all runs normal with one mean) tᵢ follows Student's t with
//! n − 2 degrees of freedom (the externally studentised residual). s₋ᵢ is floored at
//! `min_sd_mgon`, so that runs agreeing to within the reading resolution (a synthetic
//! campaign, or three identical runs) do not make any small difference significant. The
//! run with the
//! largest |tᵢ| is an outlier when |tᵢ| exceeds the two-sided quantile
//! t(1 − α/(2n), n − 2), Bonferroni-corrected for testing all n runs. It is removed and
//! the test repeated on the rest while at least `min_runs` remain.

use super::params::EvaluationParams;
use super::protocol::{ExclusionCategory, PooledDeltaPsi, Reflector, TravelDirection};
use super::stats::mean_angle;
use crate::units::Angle;
use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, StudentsT};
use utoipa::ToSchema;

/// Why a run is not in the screened result.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Exclusion {
    /// Excluded in the protocol.
    Protocol {
        /// Kind of reason.
        category: ExclusionCategory,
        /// The reason.
        reason: String,
    },
    /// A travel longer than allowed.
    TravelTooLong {
        /// Which travel.
        travel: TravelDirection,
        /// Its duration, seconds.
        duration_s: f64,
        /// The limit, seconds.
        limit_s: f64,
    },
    /// The heading source says a travel of the run is doubtful or not measured (e.g. a
    /// stop that failed the ZUPT test, samples missing in motion).
    Navigation {
        /// Which travel.
        travel: TravelDirection,
        /// The source's reason.
        reason: String,
    },
    /// Rejected by the outlier test (module documentation).
    Outlier {
        /// |tᵢ| of the run.
        statistic: f64,
        /// The two-sided Bonferroni-corrected quantile it exceeded.
        critical_value: f64,
        /// Degrees of freedom, n − 2.
        degrees_of_freedom: u32,
        /// The run's tested ΔΨ, gon.
        delta_psi_gon: f64,
        /// Mean of the other runs, gon.
        mean_of_others_gon: f64,
    },
}

impl std::fmt::Display for Exclusion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Exclusion::Protocol { reason, .. } => write!(f, "protocol: {reason}"),
            Exclusion::TravelTooLong {
                travel,
                duration_s,
                limit_s,
            } => write!(f, "{travel} took {duration_s} s, more than {limit_s} s"),
            Exclusion::Navigation { travel, reason } => write!(f, "{travel}: {reason}"),
            Exclusion::Outlier {
                statistic,
                critical_value,
                ..
            } => write!(f, "outlier: |t| = {statistic:.2} > {critical_value:.2}"),
        }
    }
}

/// Parameters of the outlier test.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct OutlierTestParams {
    /// Whether to run the test.
    pub enabled: bool,
    /// Family-wise error probability α (two-sided, Bonferroni over the runs).
    pub significance: f64,
    /// Fewest runs to test (at least 4, so that the test has 2 degrees of freedom).
    pub min_runs: usize,
    /// Floor of the standard deviation of the other runs, mgon (positive).
    pub min_sd_mgon: f64,
}

impl Default for OutlierTestParams {
    fn default() -> Self {
        OutlierTestParams {
            enabled: true,
            significance: 0.05,
            min_runs: 4,
            min_sd_mgon: 0.1,
        }
    }
}

/// One round of the outlier test.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OutlierRound {
    /// The runs tested in this round.
    pub runs: Vec<u32>,
    /// The run with the largest |tᵢ|.
    pub worst_run: u32,
    /// Its |tᵢ|.
    pub statistic: f64,
    /// The critical value t(1 − α/(2n), n − 2).
    pub critical_value: f64,
    /// Degrees of freedom, n − 2.
    pub degrees_of_freedom: u32,
    /// Whether the worst run was rejected.
    pub rejected: bool,
}

/// What the outlier test did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct OutlierTestReport {
    /// The test, in words.
    pub method: String,
    /// The parameters.
    pub params: OutlierTestParams,
    /// The reflectors whose ΔΨ was averaged per run for the test.
    pub reflectors: Vec<Reflector>,
    /// The rounds, in order.
    pub rounds: Vec<OutlierRound>,
    /// Why the test was not run, if it was not.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub not_applied: Option<String>,
}

/// Description of the test for reports.
pub const OUTLIER_METHOD: &str = "leave-one-out studentised deviation of the run's ΔΨ \
    from the mean of the other runs, Student t with n − 2 degrees of freedom, \
    two-sided, Bonferroni-corrected over the n runs, repeated after each rejection";

/// What the screening did.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct ScreeningReport {
    /// The travel duration limit applied, seconds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_travel_duration_s: Option<f64>,
    /// The outlier test.
    pub outlier_test: OutlierTestReport,
}

/// One run as the screening sees it: what it reads, and the exclusions and the verdict it
/// writes.
pub(crate) struct RunUnderScreening<'a> {
    pub number: u32,
    pub durations: &'a [(TravelDirection, f64)],
    /// ΔΨ per reflector, when the run has its own angles.
    pub delta_psi: Option<&'a [(Reflector, Angle)]>,
    /// Its ΔΨ is published only pooled with other runs.
    pub pooled: bool,
    pub in_all_runs: bool,
    pub exclusions: &'a mut Vec<Exclusion>,
    pub in_screened: &'a mut bool,
}

/// Apply the travel-duration limit and the outlier test; fill `exclusions` and
/// `in_screened`.
pub(crate) fn screen(
    data: &mut [RunUnderScreening<'_>],
    params: &EvaluationParams,
    pooled: Option<&PooledDeltaPsi>,
    warnings: &mut Vec<String>,
) -> ScreeningReport {
    if let Some(limit) = params.max_travel_duration_s {
        for d in data.iter_mut() {
            for &(travel, duration_s) in d.durations {
                if duration_s > limit {
                    d.exclusions.push(Exclusion::TravelTooLong {
                        travel,
                        duration_s,
                        limit_s: limit,
                    });
                }
            }
        }
    }

    let candidates: Vec<&RunUnderScreening<'_>> = data
        .iter()
        .filter(|d| d.delta_psi.is_some() && d.exclusions.is_empty())
        .collect();
    let common: Vec<Reflector> = Reflector::ALL
        .into_iter()
        .filter(|k| {
            candidates
                .iter()
                .all(|d| d.delta_psi.is_some_and(|v| v.iter().any(|(r, _)| r == k)))
        })
        .collect();
    let mut report = OutlierTestReport {
        method: OUTLIER_METHOD.into(),
        params: params.outlier_test,
        reflectors: common.clone(),
        rounds: Vec::new(),
        not_applied: None,
    };
    let min_runs = params.outlier_test.min_runs.max(4);
    if !params.outlier_test.enabled {
        report.not_applied = Some("disabled by the parameters".into());
    } else if pooled.is_some() {
        report.not_applied =
            Some("the runs' ΔΨ are published only pooled, so single runs cannot be tested".into());
    } else if candidates.len() < min_runs {
        report.not_applied = Some(format!(
            "{} runs pass the other checks; the test needs at least {min_runs}",
            candidates.len()
        ));
    } else if common.is_empty() {
        report.not_applied = Some("no reflector is observed in every run".into());
    } else {
        let values: Vec<(u32, Angle)> = candidates
            .iter()
            .filter_map(|d| {
                let v: Vec<Angle> = d
                    .delta_psi?
                    .iter()
                    .filter(|(r, _)| common.contains(r))
                    .map(|(_, a)| *a)
                    .collect();
                Some((d.number, mean_angle(&v)?))
            })
            .collect();
        if let Some(&(_, first)) = values.first() {
            let plain: Vec<(u32, f64)> = values
                .iter()
                .map(|&(n, a)| (n, (first + (a - first).difference()).gon()))
                .collect();
            let (findings, rounds) = outlier_test(&plain, &params.outlier_test);
            report.rounds = rounds;
            for f in findings {
                if let Some(d) = data.iter_mut().find(|d| d.number == f.run) {
                    d.exclusions.push(Exclusion::Outlier {
                        statistic: f.statistic,
                        critical_value: f.critical_value,
                        degrees_of_freedom: f.degrees_of_freedom,
                        delta_psi_gon: Angle::from_gon(f.value_gon).direction().gon(),
                        mean_of_others_gon: Angle::from_gon(f.mean_of_others_gon).direction().gon(),
                    });
                }
            }
        }
    }

    for d in data.iter_mut() {
        *d.in_screened = d.in_all_runs && d.exclusions.is_empty();
        if d.pooled && !d.exclusions.is_empty() {
            warnings.push(format!(
                "run {} fails the screening but its ΔΨ is published only pooled with other runs; the pooled value is left out of the screened result",
                d.number
            ));
        }
    }
    ScreeningReport {
        max_travel_duration_s: params.max_travel_duration_s,
        outlier_test: report,
    }
}

/// A rejected run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutlierFinding {
    /// Run number.
    pub run: u32,
    /// The exclusion to record.
    pub statistic: f64,
    /// Critical value.
    pub critical_value: f64,
    /// Degrees of freedom.
    pub degrees_of_freedom: u32,
    /// The run's value, gon.
    pub value_gon: f64,
    /// Mean of the others, gon.
    pub mean_of_others_gon: f64,
}

/// Run the outlier test on (run, ΔΨ in gon) pairs; returns the rejected runs and the
/// rounds. The values must be close together (within a few gon), as ΔΨ of one campaign is;
/// they are compared as plain numbers.
pub fn outlier_test(
    values: &[(u32, f64)],
    params: &OutlierTestParams,
) -> (Vec<OutlierFinding>, Vec<OutlierRound>) {
    let mut remaining: Vec<(u32, f64)> = values.to_vec();
    let mut findings = Vec::new();
    let mut rounds = Vec::new();
    let min_runs = params.min_runs.max(4);
    let floor_gon = if params.min_sd_mgon.is_finite() {
        Angle::from_mgon(params.min_sd_mgon.max(0.0)).gon()
    } else {
        0.0
    };
    while remaining.len() >= min_runs {
        let n = remaining.len();
        let mut worst: Option<(usize, f64, f64)> = None;
        for i in 0..n {
            let others: Vec<f64> = remaining
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, &(_, v))| v)
                .collect();
            let m = others.iter().sum::<f64>() / (n - 1) as f64;
            let ss: f64 = others.iter().map(|v| (v - m).powi(2)).sum();
            let s = (ss / (n - 2) as f64).sqrt().max(floor_gon);
            let dev = remaining[i].1 - m;
            let t = if s > 0.0 {
                (dev / (s * (1.0 + 1.0 / (n - 1) as f64).sqrt())).abs()
            } else if dev == 0.0 {
                0.0
            } else {
                f64::INFINITY
            };
            if worst.is_none_or(|(_, tw, _)| t > tw) {
                worst = Some((i, t, m));
            }
        }
        let Some((i, t, m)) = worst else { break };
        let dof = (n - 2) as u32;
        let p = 1.0 - params.significance / (2.0 * n as f64);
        let critical = StudentsT::new(0.0, 1.0, f64::from(dof))
            .map(|d| d.inverse_cdf(p))
            .unwrap_or(f64::INFINITY);
        let rejected = t > critical;
        rounds.push(OutlierRound {
            runs: remaining.iter().map(|&(r, _)| r).collect(),
            worst_run: remaining[i].0,
            statistic: t,
            critical_value: critical,
            degrees_of_freedom: dof,
            rejected,
        });
        if !rejected {
            break;
        }
        findings.push(OutlierFinding {
            run: remaining[i].0,
            statistic: t,
            critical_value: critical,
            degrees_of_freedom: dof,
            value_gon: remaining[i].1,
            mean_of_others_gon: m,
        });
        remaining.remove(i);
    }
    (findings, rounds)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Seed Table 7.5 (April 2004), ΔΨ averaged over mirror and GAP1 per run: the seed used
    /// all five runs, and the test keeps them (run 5 has the largest |t|, about 2.5).
    #[test]
    fn seed_2004_runs_are_not_outliers() {
        let mirror = [23.4793, 23.4702, 23.4708, 23.4710, 23.4861];
        let gap = [23.4772, 23.4667, 23.4698, 23.4679, 23.4820];
        let values: Vec<(u32, f64)> = (0..5)
            .map(|i| (i as u32 + 1, (mirror[i] + gap[i]) / 2.0))
            .collect();
        let (found, rounds) = outlier_test(&values, &OutlierTestParams::default());
        assert!(found.is_empty());
        assert_eq!(rounds.len(), 1);
        assert_eq!(rounds[0].worst_run, 5);
        assert!(
            (rounds[0].statistic - 2.48).abs() < 0.02,
            "{}",
            rounds[0].statistic
        );
        assert_eq!(rounds[0].degrees_of_freedom, 3);
    }

    #[test]
    fn a_gross_outlier_is_rejected_once() {
        let values = vec![
            (1, 237.4030),
            (2, 237.4041),
            (3, 237.4250),
            (4, 237.4035),
            (5, 237.4027),
            (6, 237.4038),
        ];
        let (found, rounds) = outlier_test(&values, &OutlierTestParams::default());
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].run, 3);
        assert_eq!(rounds.len(), 2);
        assert!(!rounds[1].rejected);
    }

    #[test]
    fn too_few_runs_are_not_tested() {
        let (found, rounds) = outlier_test(
            &[(1, 1.0), (2, 1.0), (3, 5.0)],
            &OutlierTestParams::default(),
        );
        assert!(found.is_empty() && rounds.is_empty());
    }
}
