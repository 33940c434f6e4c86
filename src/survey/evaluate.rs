//! The campaign evaluation: protocol + net (+ headings) → [`Evaluation`].
//!
//! Steps: check the net and the protocol; reduce the direction sets; β per far target at
//! each end; per run α, the re-seat correction, Ψ (7.2) and ΔΨ (7.4); screening; ΔΨ per
//! reflector and combined over all runs and over the screened runs; t_u and its deviation
//! for every far-target pair (7.3); budgets (7.1), (7.7); the gyro comparison.

use super::budget::{GyroBudget, InsBudget};
use super::comparison::welch_comparison;
use super::error::EvaluationError;
use super::evaluation::*;
use super::headings::{self, HeadingInput, ResolvedTravel};
use super::net::{Net, NetIndex};
use super::params::EvaluationParams;
use super::protocol::*;
use super::reduction::{SetReduction, reduce};
use super::screening::{Exclusion, OUTLIER_METHOD, OutlierTestReport, outlier_test};
use super::stats::{AngleSample, angle_sample, mean_angle};
use super::transfer;
use crate::units::Angle;
use std::collections::{BTreeSet, HashMap};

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

    let mut seen_runs = BTreeSet::new();
    for r in &protocol.runs {
        if !seen_runs.insert(r.number) {
            return Err(EvaluationError::DuplicateRun { run: r.number });
        }
    }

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

    let screening = screen(&mut data, params, pooled, &mut warnings);

    let all: Vec<&RunData> = data.iter().filter(|d| d.result.in_all_runs).collect();
    let screened: Vec<&RunData> = data.iter().filter(|d| d.result.in_screened).collect();
    let pooled_in_screened = pooled.filter(|p| {
        p.runs.iter().all(|n| {
            data.iter()
                .any(|d| d.result.number == *n && d.result.in_screened)
        })
    });
    let all_runs = transfer_over(&all, pooled, &head, &foot);
    let screened_result = transfer_over(&screened, pooled_in_screened, &head, &foot);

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

/// Budget totals without an evaluation (the seed's 1.3 and 1.5 mgon with the defaults).
pub fn budget_totals(gyro: &GyroBudget, ins: &InsBudget) -> (f64, f64) {
    (gyro.total_mgon(), ins.total_mgon())
}

type Reductions = Vec<(String, SetReduction)>;

fn reduce_all(
    protocol: &Protocol,
    params: &EvaluationParams,
    warnings: &mut Vec<String>,
) -> Result<Reductions, EvaluationError> {
    let mut out: Reductions = Vec::with_capacity(protocol.set_measurements.len());
    for m in &protocol.set_measurements {
        if m.id.trim().is_empty() {
            return Err(EvaluationError::InvalidProtocol {
                item: "set_measurements".into(),
                field: "id".into(),
                message: "a set measurement has an empty id".into(),
            });
        }
        if out.iter().any(|(id, _)| *id == m.id) {
            return Err(EvaluationError::DuplicateSetMeasurement { id: m.id.clone() });
        }
        let r = reduce(m, params.face_difference_tolerance_mgon)?;
        if !r.report.collimation_check_passed {
            warnings.push(format!(
                "set measurement {:?}: a face difference deviates from its mean over the sets by more than {} mgon (collimation check)",
                m.id, params.face_difference_tolerance_mgon
            ));
        }
        out.push((m.id.clone(), r));
    }
    Ok(out)
}

fn find<'a>(
    reductions: &'a Reductions,
    id: &str,
    field: &str,
) -> Result<&'a SetReduction, EvaluationError> {
    reductions
        .iter()
        .find(|(i, _)| i == id)
        .map(|(_, r)| r)
        .ok_or_else(|| EvaluationError::UnknownSetMeasurement {
            field: field.to_owned(),
            id: id.to_owned(),
        })
}

fn check_station(
    r: &SetReduction,
    field: &str,
    end: &'static str,
    expected: &str,
) -> Result<(), EvaluationError> {
    if r.report.station != expected {
        return Err(EvaluationError::WrongStation {
            field: field.to_owned(),
            id: r.report.id.clone(),
            station: r.report.station.clone(),
            end,
            expected: expected.to_owned(),
        });
    }
    Ok(())
}

/// A far target as the transfer needs it.
struct FarTargetData {
    point: String,
    net_bearing: Angle,
    beta: Angle,
    beta_sd: Option<Angle>,
    anchor_bearing: Angle,
}

struct EndData {
    result: EndResult,
    targets: Vec<FarTargetData>,
}

fn end(
    net: &NetIndex,
    shaft_end: &ShaftEnd,
    name: &'static str,
    reductions: &Reductions,
) -> Result<EndData, EvaluationError> {
    net.point(&shaft_end.station, &format!("{name}.station"))?;
    if shaft_end.far_targets.is_empty() {
        return Err(EvaluationError::InvalidProtocol {
            item: name.into(),
            field: "far_targets".into(),
            message: "at least one far target is needed".into(),
        });
    }
    let connection: Vec<&SetReduction> = if shaft_end.connection_sets.is_empty() {
        reductions
            .iter()
            .map(|(_, r)| r)
            .filter(|r| r.report.station == shaft_end.station)
            .collect()
    } else {
        let mut v = Vec::new();
        for (i, id) in shaft_end.connection_sets.iter().enumerate() {
            let field = format!("{name}.connection_sets[{i}]");
            let r = find(reductions, id, &field)?;
            check_station(r, &field, name, &shaft_end.station)?;
            v.push(r);
        }
        v
    };
    let mut targets = Vec::with_capacity(shaft_end.far_targets.len());
    let mut results = Vec::with_capacity(shaft_end.far_targets.len());
    for (i, ft) in shaft_end.far_targets.iter().enumerate() {
        let field = format!("{name}.far_targets[{i}].point");
        if shaft_end.far_targets[..i]
            .iter()
            .any(|o| o.point == ft.point)
        {
            return Err(EvaluationError::InvalidProtocol {
                item: name.into(),
                field,
                message: format!("far target {:?} is listed twice", ft.point),
            });
        }
        let (bearing, distance_m) = net.bearing(&shaft_end.station, &ft.point, &field)?;
        let item = format!("{name}.far_targets[{i}] ({})", ft.point);
        let (beta, beta_sd, beta_sets, beta_source) = match &ft.beta {
            Some(b) => {
                check_direction(&item, "beta.beta_gon", b.beta_gon)?;
                if let Some(sd) = b.sd_mgon {
                    check_sd(&item, "beta.sd_mgon", sd)?;
                }
                (
                    Angle::from_gon(b.beta_gon),
                    b.sd_mgon.map(Angle::from_mgon),
                    None,
                    b.source.clone(),
                )
            }
            None => {
                let fz = Target::FarTarget {
                    point: ft.point.clone(),
                };
                let mut values = Vec::new();
                let mut used = Vec::new();
                for r in &connection {
                    let v = r.angle_values(&Target::AnchorMirror, &fz);
                    if !v.is_empty() {
                        used.push(r.report.id.clone());
                        values.extend(v);
                    }
                }
                let Some(s) = angle_sample(&values) else {
                    return Err(EvaluationError::InvalidProtocol {
                        item,
                        field: "beta".into(),
                        message: format!(
                            "no reduced β is given and no set measurement at station {:?} observes both the anchor mirror and this far target",
                            shaft_end.station
                        ),
                    });
                };
                (
                    s.mean,
                    s.sd_mean,
                    Some(s.n),
                    format!("set measurements {}", used.join(", ")),
                )
            }
        };
        let anchor_bearing = transfer::anchor_bearing(bearing, beta);
        results.push(FarTargetResult {
            point: ft.point.clone(),
            bearing_gon: bearing.gon(),
            distance_m,
            beta_gon: beta.gon(),
            beta_sd_mgon: beta_sd.map(Angle::mgon),
            beta_sets,
            beta_source,
            anchor_bearing_gon: anchor_bearing.gon(),
        });
        targets.push(FarTargetData {
            point: ft.point.clone(),
            net_bearing: bearing,
            beta,
            beta_sd,
            anchor_bearing,
        });
    }
    Ok(EndData {
        result: EndResult {
            station: shaft_end.station.clone(),
            far_targets: results,
        },
        targets,
    })
}

fn check_direction(item: &str, field: &str, v: f64) -> Result<(), EvaluationError> {
    if v.is_finite() && (0.0..400.0).contains(&v) {
        Ok(())
    } else {
        Err(EvaluationError::AngleOutOfRange {
            item: item.to_owned(),
            field: field.to_owned(),
            value: v,
            range: "[0, 400) gon".into(),
        })
    }
}

fn check_sd(item: &str, field: &str, v: f64) -> Result<(), EvaluationError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(EvaluationError::InvalidProtocol {
            item: item.to_owned(),
            field: field.to_owned(),
            message: format!("{v} is not a non-negative number"),
        })
    }
}

fn check_pooled(protocol: &Protocol) -> Result<Option<&PooledDeltaPsi>, EvaluationError> {
    let Some(p) = &protocol.pooled_delta_psi else {
        return Ok(None);
    };
    let item = "pooled_delta_psi";
    let bad = |field: &str, message: String| EvaluationError::InvalidProtocol {
        item: item.into(),
        field: field.into(),
        message,
    };
    if p.runs.is_empty() {
        return Err(bad("runs", "no runs listed".into()));
    }
    for (i, n) in p.runs.iter().enumerate() {
        let field = format!("runs[{i}]");
        if p.runs[..i].contains(n) {
            return Err(bad(&field, format!("run {n} is listed twice")));
        }
        let Some(run) = protocol.runs.iter().find(|r| r.number == *n) else {
            return Err(bad(
                &field,
                format!("run {n} is not in the protocol's runs"),
            ));
        };
        if run.exclusion.is_some() {
            return Err(bad(
                &field,
                format!("run {n} is excluded by the protocol but listed as pooled"),
            ));
        }
    }
    if let Some(r) = protocol.runs.iter().find(|r| r.angles.is_some()) {
        return Err(bad(
            "runs",
            format!(
                "run {} has its own angles; a protocol with pooled ΔΨ cannot also have per-run angles",
                r.number
            ),
        ));
    }
    if p.reflectors.is_empty() {
        return Err(bad("reflectors", "no reflectors listed".into()));
    }
    for (i, r) in p.reflectors.iter().enumerate() {
        if p.reflectors[..i].iter().any(|o| o.reflector == r.reflector) {
            return Err(bad(
                &format!("reflectors[{i}]"),
                format!("reflector {} is listed twice", r.reflector),
            ));
        }
        check_direction(
            &format!("{item}.reflectors[{i}]"),
            "delta_psi_gon",
            r.delta_psi_gon,
        )?;
        if let Some(sd) = r.sd_mean_mgon {
            check_sd(&format!("{item}.reflectors[{i}]"), "sd_mean_mgon", sd)?;
        }
    }
    Ok(Some(p))
}

/// One run while it is being evaluated.
struct RunData {
    result: RunResult,
    /// ΔΨ per reflector when the run has its own angles and they could be computed.
    per_reflector: Option<Vec<(Reflector, Angle)>>,
    durations: Vec<(TravelDirection, f64)>,
    pooled: bool,
}

/// The resolved facts of one travel of a run.
struct TravelFacts {
    result: Option<TravelResult>,
    heading_change: Option<Angle>,
    heading_change_sd: Option<Angle>,
    duration_s: Option<f64>,
}

fn travel_facts(
    run: u32,
    direction: TravelDirection,
    protocol_travel: &Travel,
    resolved: Option<&ResolvedTravel>,
) -> Result<TravelFacts, EvaluationError> {
    let item = format!("run {run}, {direction}");
    let bad = |field: &str, message: String| EvaluationError::InvalidProtocol {
        item: item.clone(),
        field: field.into(),
        message,
    };
    for (field, v) in [
        ("depart_s", protocol_travel.depart_s),
        ("arrive_s", protocol_travel.arrive_s),
        (
            "heading_change_sd_deg",
            protocol_travel.heading_change_sd_deg,
        ),
    ] {
        if let Some(v) = v
            && !v.is_finite()
        {
            return Err(bad(field, format!("{v} is not a finite number")));
        }
    }
    if let (Some(d), Some(a)) = (protocol_travel.depart_s, protocol_travel.arrive_s)
        && a < d
    {
        return Err(bad(
            "arrive_s",
            format!("arrival {a} s is before departure {d} s"),
        ));
    }
    if let Some(sd) = protocol_travel.heading_change_sd_deg
        && sd < 0.0
    {
        return Err(bad("heading_change_sd_deg", format!("{sd} is negative")));
    }
    if let Some(h) = protocol_travel.heading_change_deg
        && !(h.is_finite() && h > -180.0 && h <= 180.0)
    {
        return Err(EvaluationError::AngleOutOfRange {
            item: item.clone(),
            field: "heading_change_deg".into(),
            value: h,
            range: "(-180, 180] degrees".into(),
        });
    }
    let (depart_s, arrive_s, heading_change, heading_change_sd, heading_source) = match resolved {
        Some(r) => (
            r.depart_s.or(protocol_travel.depart_s),
            r.arrive_s.or(protocol_travel.arrive_s),
            Some(r.heading_change),
            r.heading_change_sd,
            Some(r.source.clone()),
        ),
        None => (
            protocol_travel.depart_s,
            protocol_travel.arrive_s,
            protocol_travel.heading_change_deg.map(Angle::from_deg),
            protocol_travel.heading_change_sd_deg.map(Angle::from_deg),
            protocol_travel
                .heading_change_deg
                .map(|_| "protocol".to_owned()),
        ),
    };
    let duration_s = match (depart_s, arrive_s) {
        (Some(d), Some(a)) => Some(a - d),
        _ => None,
    };
    let known = depart_s.is_some() || arrive_s.is_some() || heading_change.is_some();
    Ok(TravelFacts {
        result: known.then(|| TravelResult {
            depart_s,
            arrive_s,
            duration_s,
            heading_change_deg: heading_change.map(Angle::deg),
            heading_change_sd_deg: heading_change_sd.map(Angle::deg),
            heading_source,
        }),
        heading_change,
        heading_change_sd,
        duration_s,
    })
}

/// α of one reflector at the three set measurements of a run.
struct Alphas {
    before: AngleSample,
    after: AngleSample,
    foot: AngleSample,
}

fn run_data(
    run: &Run,
    protocol: &Protocol,
    reductions: &Reductions,
    resolved: &HashMap<(u32, TravelDirection), ResolvedTravel>,
    pooled: Option<&PooledDeltaPsi>,
    warnings: &mut Vec<String>,
) -> Result<RunData, EvaluationError> {
    let n = run.number;
    // What the heading source says about the run's travels: a travel it could not
    // measure counts as one without heading data and excludes the run; a doubtful one
    // excludes the run from the screened result.
    let mut source_exclusions = Vec::new();
    let mut usable = |direction: TravelDirection| {
        let r = resolved.get(&(n, direction))?;
        for flag in &r.flags {
            source_exclusions.push(Exclusion::Navigation {
                travel: direction,
                reason: flag.clone(),
            });
        }
        match &r.failure {
            Some(why) => {
                source_exclusions.push(Exclusion::Navigation {
                    travel: direction,
                    reason: why.clone(),
                });
                None
            }
            None => Some(r),
        }
    };
    let descent_heading = usable(TravelDirection::Descent);
    let ascent_heading = usable(TravelDirection::Ascent);
    let descent = travel_facts(n, TravelDirection::Descent, &run.descent, descent_heading)?;
    let ascent = travel_facts(n, TravelDirection::Ascent, &run.ascent, ascent_heading)?;
    let not_measured = source_exclusions
        .iter()
        .any(|e| matches!(e, Exclusion::Navigation { .. }))
        && (descent_heading.is_none() || ascent_heading.is_none())
        && [TravelDirection::Descent, TravelDirection::Ascent]
            .iter()
            .any(|d| resolved.get(&(n, *d)).is_some_and(|r| r.failure.is_some()));
    let durations: Vec<(TravelDirection, f64)> = [
        (TravelDirection::Descent, descent.duration_s),
        (TravelDirection::Ascent, ascent.duration_s),
    ]
    .into_iter()
    .filter_map(|(d, s)| Some((d, s?)))
    .collect();
    let is_pooled = pooled.is_some_and(|p| p.runs.contains(&n));
    let mut result = RunResult {
        number: n,
        angles_source: String::new(),
        descent: descent.result.clone(),
        ascent: ascent.result.clone(),
        reflectors: Vec::new(),
        delta_psi_gon: None,
        exclusions: run
            .exclusion
            .iter()
            .map(|e| Exclusion::Protocol {
                category: e.category,
                reason: e.reason.clone(),
            })
            .chain(source_exclusions)
            .collect(),
        in_all_runs: false,
        in_screened: false,
    };
    let excluded = run.exclusion.is_some() || not_measured;

    let Some(angles) = &run.angles else {
        if let Some(p) = pooled.filter(|_| is_pooled) {
            result.angles_source = format!("pooled with runs {:?}: {}", p.runs, p.source);
            result.in_all_runs = true;
            return Ok(RunData {
                result,
                per_reflector: None,
                durations,
                pooled: true,
            });
        }
        if excluded {
            result.angles_source = "none (excluded by the protocol)".into();
            return Ok(RunData {
                result,
                per_reflector: None,
                durations,
                pooled: false,
            });
        }
        return Err(EvaluationError::RunWithoutAngles { run: n });
    };

    let alphas: Vec<(Reflector, Alphas)> = match angles {
        RunAngles::DeltaPsi { source, reflectors } => {
            result.angles_source = format!("ΔΨ reduced elsewhere: {source}");
            let mut per = Vec::new();
            for (i, r) in reflectors.iter().enumerate() {
                let item = format!("run {n}, angles.reflectors[{i}]");
                check_direction(&item, "delta_psi_gon", r.delta_psi_gon)?;
                if per.iter().any(|(k, _)| *k == r.reflector) {
                    return Err(duplicate_reflector(n, i, r.reflector));
                }
                let d = Angle::from_gon(r.delta_psi_gon);
                per.push((r.reflector, d));
                result.reflectors.push(RunReflectorResult {
                    reflector: r.reflector,
                    alpha_head_before_gon: None,
                    alpha_head_after_gon: None,
                    alpha_foot_gon: None,
                    reseat_correction_mgon: None,
                    psi_gon: None,
                    psi_sd_mgon: None,
                    delta_psi_gon: d.gon(),
                });
            }
            if per.is_empty() {
                return Err(no_reflectors(n));
            }
            result.delta_psi_gon =
                mean_angle(&per.iter().map(|(_, d)| *d).collect::<Vec<_>>()).map(Angle::gon);
            result.in_all_runs = true;
            return Ok(RunData {
                result,
                per_reflector: Some(per),
                durations,
                pooled: false,
            });
        }
        RunAngles::Alphas { source, reflectors } => {
            result.angles_source = format!("α reduced elsewhere: {source}");
            let mut v: Vec<(Reflector, Alphas)> = Vec::new();
            for (i, r) in reflectors.iter().enumerate() {
                let item = format!("run {n}, angles.reflectors[{i}]");
                for (field, x) in [
                    ("alpha_head_before_gon", r.alpha_head_before_gon),
                    ("alpha_head_after_gon", r.alpha_head_after_gon),
                    ("alpha_foot_gon", r.alpha_foot_gon),
                ] {
                    check_direction(&item, field, x)?;
                }
                if v.iter().any(|(k, _)| *k == r.reflector) {
                    return Err(duplicate_reflector(n, i, r.reflector));
                }
                let one = |g: f64| AngleSample {
                    n: 1,
                    mean: Angle::from_gon(g),
                    sd: None,
                    sd_mean: None,
                };
                v.push((
                    r.reflector,
                    Alphas {
                        before: one(r.alpha_head_before_gon),
                        after: one(r.alpha_head_after_gon),
                        foot: one(r.alpha_foot_gon),
                    },
                ));
            }
            if v.is_empty() {
                return Err(no_reflectors(n));
            }
            v
        }
        RunAngles::Sets {
            head_before,
            foot,
            head_after,
        } => {
            let hb = find(reductions, head_before, &format!("run {n}, head_before"))?;
            let ft = find(reductions, foot, &format!("run {n}, foot"))?;
            let ha = find(reductions, head_after, &format!("run {n}, head_after"))?;
            check_station(
                hb,
                &format!("run {n}, head_before"),
                "head",
                &protocol.head.station,
            )?;
            check_station(
                ft,
                &format!("run {n}, foot"),
                "foot",
                &protocol.foot.station,
            )?;
            check_station(
                ha,
                &format!("run {n}, head_after"),
                "head",
                &protocol.head.station,
            )?;
            result.angles_source = format!("set measurements {head_before}, {foot}, {head_after}");
            let mut v = Vec::new();
            for reflector in Reflector::ALL {
                let t = reflector.target();
                if ![hb, ft, ha].iter().all(|r| r.observes(&t)) {
                    continue;
                }
                let what = format!("α of the {reflector} in run {n}");
                v.push((
                    reflector,
                    Alphas {
                        before: hb.angle(&t, &Target::AnchorMirror, &what)?,
                        after: ha.angle(&t, &Target::AnchorMirror, &what)?,
                        foot: ft.angle(&t, &Target::AnchorMirror, &what)?,
                    },
                ));
            }
            if v.is_empty() {
                let missing = [hb, ft, ha]
                    .into_iter()
                    .find(|r| !r.observes(&Target::PlateMirror))
                    .unwrap_or(hb);
                return Err(EvaluationError::MissingTarget {
                    set_measurement: missing.report.id.clone(),
                    target: Target::PlateMirror,
                    needed_for: format!(
                        "run {n}: no plate reflector (plate mirror or levelled GAP1) is observed in all of head_before, foot and head_after"
                    ),
                });
            }
            v
        }
    };

    let (Some(ab), Some(auf)) = (descent.heading_change, ascent.heading_change) else {
        let travel = if descent.heading_change.is_none() {
            TravelDirection::Descent
        } else {
            TravelDirection::Ascent
        };
        if excluded {
            warnings.push(format!(
                "run {n} is excluded ({}) and its {travel} has no heading data; it is left out of all_runs",
                if not_measured {
                    "the heading source could not measure it"
                } else {
                    "by the protocol"
                }
            ));
            return Ok(RunData {
                result,
                per_reflector: None,
                durations,
                pooled: false,
            });
        }
        return Err(EvaluationError::RunWithoutHeading { run: n, travel });
    };

    let mut per = Vec::new();
    for (reflector, a) in alphas {
        let reseat = (a.before.mean - a.after.mean).difference();
        let reseat_sd = match (a.before.sd_mean, a.after.sd_mean) {
            (Some(x), Some(y)) => Some(Angle::from_rad(x.rad().hypot(y.rad()))),
            _ => None,
        };
        let psi = transfer::psi(ab, auf, reseat);
        let psi_sd = match (
            descent.heading_change_sd,
            ascent.heading_change_sd,
            reseat_sd,
        ) {
            (Some(x), Some(y), Some(z)) => Some(transfer::psi_sd(x, y, z)),
            _ => None,
        };
        let d = transfer::delta_psi(a.before.mean, psi, a.foot.mean);
        per.push((reflector, d));
        result.reflectors.push(RunReflectorResult {
            reflector,
            alpha_head_before_gon: Some(a.before.mean.gon()),
            alpha_head_after_gon: Some(a.after.mean.gon()),
            alpha_foot_gon: Some(a.foot.mean.gon()),
            reseat_correction_mgon: Some(reseat.mgon()),
            psi_gon: Some(psi.gon()),
            psi_sd_mgon: psi_sd.map(Angle::mgon),
            delta_psi_gon: d.gon(),
        });
    }
    result.delta_psi_gon =
        mean_angle(&per.iter().map(|(_, d)| *d).collect::<Vec<_>>()).map(Angle::gon);
    result.in_all_runs = true;
    Ok(RunData {
        result,
        per_reflector: Some(per),
        durations,
        pooled: false,
    })
}

fn duplicate_reflector(run: u32, index: usize, r: Reflector) -> EvaluationError {
    EvaluationError::InvalidProtocol {
        item: format!("run {run}, angles.reflectors[{index}]"),
        field: "reflector".into(),
        message: format!("reflector {r} is listed twice"),
    }
}

fn no_reflectors(run: u32) -> EvaluationError {
    EvaluationError::InvalidProtocol {
        item: format!("run {run}, angles"),
        field: "reflectors".into(),
        message: "no reflectors listed".into(),
    }
}

/// Apply the travel-duration limit and the outlier test; fill `exclusions` and
/// `in_screened`.
fn screen(
    data: &mut [RunData],
    params: &EvaluationParams,
    pooled: Option<&PooledDeltaPsi>,
    warnings: &mut Vec<String>,
) -> ScreeningReport {
    if let Some(limit) = params.max_travel_duration_s {
        for d in data.iter_mut() {
            for &(travel, duration_s) in &d.durations {
                if duration_s > limit {
                    d.result.exclusions.push(Exclusion::TravelTooLong {
                        travel,
                        duration_s,
                        limit_s: limit,
                    });
                }
            }
        }
    }

    let candidates: Vec<&RunData> = data
        .iter()
        .filter(|d| d.per_reflector.is_some() && d.result.exclusions.is_empty())
        .collect();
    let common: Vec<Reflector> = Reflector::ALL
        .into_iter()
        .filter(|k| {
            candidates.iter().all(|d| {
                d.per_reflector
                    .as_ref()
                    .is_some_and(|v| v.iter().any(|(r, _)| r == k))
            })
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
                    .per_reflector
                    .as_ref()?
                    .iter()
                    .filter(|(r, _)| common.contains(r))
                    .map(|(_, a)| *a)
                    .collect();
                Some((d.result.number, mean_angle(&v)?))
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
                if let Some(d) = data.iter_mut().find(|d| d.result.number == f.run) {
                    d.result.exclusions.push(Exclusion::Outlier {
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
        d.result.in_screened = d.result.in_all_runs && d.result.exclusions.is_empty();
        if d.pooled && !d.result.exclusions.is_empty() {
            warnings.push(format!(
                "run {} fails the screening but its ΔΨ is published only pooled with other runs; the pooled value is left out of the screened result",
                d.result.number
            ));
        }
    }
    ScreeningReport {
        max_travel_duration_s: params.max_travel_duration_s,
        outlier_test: report,
    }
}

/// ΔΨ summaries and foot bearings over a selection of runs (or a pooled value).
fn transfer_over(
    runs: &[&RunData],
    pooled: Option<&PooledDeltaPsi>,
    head: &EndData,
    foot: &EndData,
) -> TransferResult {
    struct Summary {
        reflector: TransferReflector,
        n: usize,
        mean: Angle,
        sd: Option<Angle>,
        sd_mean: Option<Angle>,
        sd_mean_independent: Option<Angle>,
        source: String,
    }
    let mut summaries: Vec<Summary> = Vec::new();
    let run_numbers: Vec<u32>;
    if let Some(p) = pooled {
        run_numbers = p.runs.clone();
        for k in Reflector::ALL {
            if let Some(r) = p.reflectors.iter().find(|r| r.reflector == k) {
                summaries.push(Summary {
                    reflector: k.into(),
                    n: p.runs.len(),
                    mean: Angle::from_gon(r.delta_psi_gon),
                    sd: None,
                    sd_mean: r.sd_mean_mgon.map(Angle::from_mgon),
                    sd_mean_independent: None,
                    source: p.source.clone(),
                });
            }
        }
    } else {
        run_numbers = runs.iter().map(|d| d.result.number).collect();
        for k in Reflector::ALL {
            let values: Vec<Angle> = runs
                .iter()
                .filter_map(|d| {
                    d.per_reflector
                        .as_ref()?
                        .iter()
                        .find(|(r, _)| *r == k)
                        .map(|(_, a)| *a)
                })
                .collect();
            if let Some(s) = angle_sample(&values) {
                summaries.push(Summary {
                    reflector: k.into(),
                    n: s.n,
                    mean: s.mean,
                    sd: s.sd,
                    sd_mean: s.sd_mean,
                    sd_mean_independent: None,
                    source: "runs".into(),
                });
            }
        }
    }
    if !summaries.is_empty() {
        let means: Vec<Angle> = summaries.iter().map(|s| s.mean).collect();
        let k = summaries.len() as f64;
        let independent = summaries
            .iter()
            .map(|s| s.sd_mean.map(|a| a.rad().powi(2)))
            .sum::<Option<f64>>()
            .map(|ss| Angle::from_rad(ss.sqrt() / k));
        let reflectors: Vec<Reflector> = Reflector::ALL
            .into_iter()
            .filter(|r| summaries.iter().any(|s| s.reflector == (*r).into()))
            .collect();
        // Runs with every reflector of the selection, averaged over the reflectors.
        let per_run: Vec<Angle> = runs
            .iter()
            .filter_map(|d| {
                let v = d.per_reflector.as_ref()?;
                let picked: Vec<Angle> = reflectors
                    .iter()
                    .map(|r| v.iter().find(|(x, _)| x == r).map(|(_, a)| *a))
                    .collect::<Option<_>>()?;
                mean_angle(&picked)
            })
            .collect();
        let per_run_stats = if pooled.is_none() {
            angle_sample(&per_run)
        } else {
            None
        };
        summaries.push(Summary {
            reflector: TransferReflector::Combined,
            n: run_numbers.len(),
            mean: mean_angle(&means).unwrap_or(Angle::ZERO),
            sd: per_run_stats.and_then(|s| s.sd),
            sd_mean: per_run_stats.and_then(|s| s.sd_mean),
            sd_mean_independent: independent,
            source: summaries
                .first()
                .map(|s| s.source.clone())
                .unwrap_or_default(),
        });
    }

    let mut delta_psi = Vec::new();
    let mut foot_bearings = Vec::new();
    let mut combined_mean = None;
    for s in &summaries {
        let sd_for_bearing = s.sd_mean.or(s.sd_mean_independent);
        let mut deviations = Vec::new();
        for h in &head.targets {
            for f in &foot.targets {
                let t_u = transfer::foot_bearing(h.net_bearing, h.beta, s.mean, f.beta);
                let deviation = (t_u - f.net_bearing).difference();
                deviations.push(deviation.mgon());
                let sd = match (h.beta_sd, sd_for_bearing, f.beta_sd) {
                    (Some(a), Some(b), Some(c)) => Some(Angle::from_rad(
                        (a.rad().powi(2) + b.rad().powi(2) + c.rad().powi(2)).sqrt(),
                    )),
                    _ => None,
                };
                foot_bearings.push(FootBearing {
                    reflector: s.reflector,
                    head_far_target: h.point.clone(),
                    foot_far_target: f.point.clone(),
                    anchor_bearing_gon: h.anchor_bearing.gon(),
                    delta_psi_gon: s.mean.gon(),
                    beta_foot_gon: f.beta.gon(),
                    bearing_gon: t_u.gon(),
                    net_bearing_gon: f.net_bearing.gon(),
                    deviation_mgon: deviation.mgon(),
                    sd_mgon: sd.map(Angle::mgon),
                });
            }
        }
        let mean_deviation = deviations.iter().sum::<f64>() / deviations.len().max(1) as f64;
        if s.reflector == TransferReflector::Combined {
            combined_mean = Some(mean_deviation);
        }
        delta_psi.push(DeltaPsiSummary {
            reflector: s.reflector,
            runs: s.n,
            delta_psi_gon: s.mean.gon(),
            sd_mgon: s.sd.map(Angle::mgon),
            sd_mean_mgon: s.sd_mean.map(Angle::mgon),
            sd_mean_if_independent_mgon: s.sd_mean_independent.map(Angle::mgon),
            mean_deviation_mgon: mean_deviation,
            source: s.source.clone(),
        });
    }
    TransferResult {
        runs: run_numbers,
        delta_psi,
        foot_bearings,
        mean_deviation_mgon: combined_mean,
    }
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
