//! Golden tests from the seed's tables (docs/method.md §5), on the seed fixtures.
//!
//! Tolerances are the seed's rounding: 0.1 mgon for values it prints to 0.1 mgon
//! (4 decimals of a gon). Two exceptions, both explained where they are used:
//! - Table 7.10's deviations are the difference of its rounded t_u and its rounded
//!   bearing, and its t_u carry up to 0.1 mgon of Excel rounding (the seed says so under
//!   the table), so the deviations are checked to 0.15 mgon;
//! - σ_mean of the GAP1 in Table 7.5 is 0.00295 gon unrounded, printed 0.0029.

use bearing_transfer::survey::protocol::{ExclusionCategory, TravelDirection};
use bearing_transfer::survey::result::{Evaluation, TransferReflector};
use bearing_transfer::survey::screening::Exclusion;
use bearing_transfer::survey::{EvaluationParams, evaluate, seed_data};

const TENTH_MGON_IN_GON: f64 = 1e-4;
/// Slack for comparisons at exactly the rounding step (floating point).
const EPS: f64 = 1e-9;

fn close_gon(actual: f64, seed: f64, what: &str) {
    assert!(
        (actual - seed).abs() <= TENTH_MGON_IN_GON + EPS,
        "{what}: computed {actual:.6} gon, seed {seed} gon"
    );
}

fn bearing(e: &Evaluation, end: &str, point: &str) -> f64 {
    let end = if end == "head" { &e.head } else { &e.foot };
    end.far_targets
        .iter()
        .find(|f| f.point == point)
        .unwrap_or_else(|| panic!("no far target {point}"))
        .bearing_gon
}

fn eval_2004() -> Evaluation {
    evaluate(
        &seed_data::august_2004_net(),
        &seed_data::campaign_2004(),
        None,
        &EvaluationParams::default(),
    )
    .unwrap()
}

fn eval_2005() -> Evaluation {
    evaluate(
        &seed_data::august_2004_net(),
        &seed_data::campaign_2005(),
        None,
        &EvaluationParams::default(),
    )
    .unwrap()
}

#[test]
fn table_7_4_bearings_from_coordinates() {
    let e = eval_2004();
    close_gon(
        bearing(&e, "head", "3650036"),
        390.5293,
        "t SK2004 → 3650036",
    );
    close_gon(
        bearing(&e, "foot", "21206310"),
        389.3047,
        "t SF2004 → 21206310",
    );
}

#[test]
fn table_7_9_bearings_from_coordinates() {
    let e = eval_2005();
    close_gon(
        bearing(&e, "head", "20008637"),
        388.3461,
        "t SK2005 → 20008637",
    );
    close_gon(
        bearing(&e, "head", "3650036"),
        390.5474,
        "t SK2005 → 3650036",
    );
    close_gon(bearing(&e, "foot", "FERNU"), 389.2442, "t SF2005 → FERNU");
    close_gon(
        bearing(&e, "foot", "21206310"),
        389.3090,
        "t SF2005 → 21206310",
    );
}

#[test]
fn table_7_5_means_and_sd_of_the_mean() {
    let e = eval_2004();
    // The seed used all five runs, and the screening keeps them all.
    assert_eq!(e.screened.runs, vec![1, 2, 3, 4, 5]);
    assert_eq!(e.all_runs.runs, e.screened.runs);
    let row = |r: TransferReflector| {
        e.screened
            .delta_psi
            .iter()
            .find(|s| s.reflector == r)
            .unwrap()
            .clone()
    };
    let mirror = row(TransferReflector::PlateMirror);
    close_gon(mirror.delta_psi_gon, 23.4755, "mirror mean");
    close_gon(mirror.sd_mean_mgon.unwrap() / 1e3, 0.0031, "mirror σ_mean");
    let gap = row(TransferReflector::Gap1);
    close_gon(gap.delta_psi_gon, 23.4727, "GAP1 mean");
    close_gon(gap.sd_mean_mgon.unwrap() / 1e3, 0.0029, "GAP1 σ_mean");
    let both = row(TransferReflector::Combined);
    close_gon(both.delta_psi_gon, 23.4741, "combined mean");
    // The seed's 0.0021 gon treats the reflectors as independent: ½√(σ_m² + σ_g²).
    close_gon(
        both.sd_mean_if_independent_mgon.unwrap() / 1e3,
        0.0021,
        "combined σ_mean (seed convention)",
    );
    // The reflectors share Ψ; the scatter of the per-run averages gives 3.0 mgon.
    let per_run = both.sd_mean_mgon.unwrap();
    assert!(
        (per_run - 3.03).abs() < 0.01,
        "combined σ_mean over runs: {per_run}"
    );
}

#[test]
fn table_7_7_foot_bearing_and_deviation() {
    let e = eval_2004();
    let t_u = |r: TransferReflector| {
        e.screened
            .foot_bearings
            .iter()
            .find(|b| b.reflector == r)
            .unwrap()
            .clone()
    };
    close_gon(
        t_u(TransferReflector::PlateMirror).bearing_gon,
        389.3068,
        "t_u mirror",
    );
    close_gon(
        t_u(TransferReflector::Gap1).bearing_gon,
        389.3040,
        "t_u GAP1",
    );
    let mean = t_u(TransferReflector::Combined);
    close_gon(mean.bearing_gon, 389.3054, "t_u mean");
    close_gon(
        mean.anchor_bearing_gon,
        390.5293 + 90.3024 - 400.0,
        "t_o + β_o",
    );
    assert!(
        (mean.deviation_mgon - 0.7).abs() <= 0.1 + EPS,
        "{}",
        mean.deviation_mgon
    );
    assert_eq!(e.screened.mean_deviation_mgon, Some(mean.deviation_mgon));
}

#[test]
fn table_7_10_foot_bearings_and_deviations() {
    let e = eval_2005();
    // (head far target, foot far target, reflector, t_u, deviation in mgon) as printed.
    let rows = [
        (
            "20008637",
            "FERNU",
            TransferReflector::PlateMirror,
            389.2488,
            4.6,
        ),
        (
            "3650036",
            "21206310",
            TransferReflector::PlateMirror,
            389.3126,
            3.6,
        ),
        ("20008637", "FERNU", TransferReflector::Gap1, 389.2480, 3.8),
        (
            "3650036",
            "21206310",
            TransferReflector::Gap1,
            389.3118,
            2.8,
        ),
    ];
    for (head, foot, reflector, t_u, deviation) in rows {
        let b = e
            .screened
            .foot_bearings
            .iter()
            .find(|b| {
                b.head_far_target == head && b.foot_far_target == foot && b.reflector == reflector
            })
            .unwrap();
        close_gon(
            b.bearing_gon,
            t_u,
            &format!("t_u {head} → {foot} {reflector:?}"),
        );
        assert!(
            (b.deviation_mgon - deviation).abs() <= 0.15 + EPS,
            "deviation {head} → {foot} {reflector:?}: computed {} mgon, seed {deviation}",
            b.deviation_mgon
        );
    }
    // t_Reflektor of Table 7.10.
    let anchor = |p: &str| {
        e.head
            .far_targets
            .iter()
            .find(|f| f.point == p)
            .unwrap()
            .anchor_bearing_gon
    };
    close_gon(anchor("20008637"), 76.4279, "t_Reflektor 20008637");
    close_gon(anchor("3650036"), 76.4268, "t_Reflektor 3650036");
    // The seed's mean over its four rows equals the mean over all pairs with the combined
    // ΔΨ, because the four rows are balanced over targets and reflectors.
    let mean = e.screened.mean_deviation_mgon.unwrap();
    assert!((mean - 3.7).abs() <= 0.1 + EPS, "mean deviation {mean}");
}

#[test]
fn january_2005_screening_keeps_the_seeds_reasons() {
    let e = eval_2005();
    assert_eq!(e.screened.runs, vec![4, 5, 6]);
    let run = |n: u32| e.runs.iter().find(|r| r.number == n).unwrap();
    let categories = |n: u32| -> Vec<ExclusionCategory> {
        run(n)
            .exclusions
            .iter()
            .filter_map(|x| match x {
                Exclusion::Protocol { category, .. } => Some(*category),
                _ => None,
            })
            .collect()
    };
    assert_eq!(
        categories(1),
        vec![ExclusionCategory::FarTargetReadingsFailed]
    );
    assert_eq!(categories(2), vec![ExclusionCategory::TravelInterrupted]);
    assert_eq!(categories(3), vec![ExclusionCategory::Outlier]);
    // The 34-minute stoppage is also caught by the travel duration limit.
    assert!(run(2).exclusions.iter().any(|x| matches!(
        x,
        Exclusion::TravelTooLong { travel: TravelDirection::Ascent, duration_s, .. } if *duration_s == 2040.0
    )));
    for n in 1..=3 {
        assert!(!run(n).in_screened && !run(n).in_all_runs, "run {n}");
    }
    for n in 4..=6 {
        assert!(
            run(n).in_screened && run(n).exclusions.is_empty(),
            "run {n}"
        );
    }
}

#[test]
fn budgets_and_welch() {
    let e = eval_2004();
    assert!((e.gyro_budget.total_mgon - 1.3).abs() <= 0.05, "(7.1)");
    assert!((e.ins_budget.total_mgon - 1.5).abs() <= 0.05, "(7.7)");
    // The seed compares the mean of both campaigns, +2.2 mgon, with σ 1.3 and 1.5 mgon.
    let w = bearing_transfer::survey::comparison::welch_comparison(
        0.0,
        1.3,
        2.2,
        1.5,
        &Default::default(),
    )
    .unwrap();
    assert!((w.c - 0.43).abs() < 0.005);
    assert_eq!(w.degrees_of_freedom_used, 2);
    assert!((w.t_quantile - 2.920).abs() < 0.0005);
    assert!((w.difference_mgon / 1.4 - 1.571).abs() < 0.0005);
    assert!(!w.seed_significant && !w.significant);
    // Each campaign alone is compared too, with its own mean deviation.
    let c = e.gyro_comparison.as_ref().unwrap();
    assert_eq!(c.ins_mean_mgon, e.screened.mean_deviation_mgon.unwrap());
    assert!(!c.significant);
}

#[test]
fn mean_of_both_campaigns_is_the_seeds_2_2_mgon() {
    let d4 = eval_2004().screened.mean_deviation_mgon.unwrap();
    let d5 = eval_2005().screened.mean_deviation_mgon.unwrap();
    assert!(((d4 + d5) / 2.0 - 2.2).abs() <= 0.1 + EPS, "{d4} {d5}");
}
