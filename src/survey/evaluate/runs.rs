//! The runs: per travel its window and heading change (from the heading input or the
//! protocol), per reflector α at head and foot, the re-seat correction, Ψ (7.2) and
//! ΔΨ (7.4).

use super::checks::check_direction;
use super::sets::{Reductions, check_station, find};
use crate::survey::error::EvaluationError;
use crate::survey::headings::ResolvedTravel;
use crate::survey::protocol::{
    PooledDeltaPsi, Protocol, Reflector, Run, RunAngles, Target, Travel, TravelDirection,
};
use crate::survey::result::{RunReflectorResult, RunResult, TravelResult};
use crate::survey::screening::Exclusion;
use crate::survey::stats::{AngleSample, mean_angle};
use crate::survey::transfer;
use crate::units::Angle;
use std::collections::HashMap;

/// One run while it is being evaluated.
pub(super) struct RunData {
    pub(super) result: RunResult,
    /// ΔΨ per reflector when the run has its own angles and they could be computed.
    pub(super) per_reflector: Option<Vec<(Reflector, Angle)>>,
    pub(super) durations: Vec<(TravelDirection, f64)>,
    pub(super) pooled: bool,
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

/// What a run's angles give: ΔΨ per reflector as it is, or α per reflector, which the
/// heading changes turn into Ψ and ΔΨ.
enum RunAngleData {
    DeltaPsi(Vec<(Reflector, Angle)>),
    Alphas(Vec<(Reflector, Alphas)>),
}

/// What the heading source says about a run's travels: a travel it could not measure
/// counts as one without heading data and excludes the run; a doubtful one excludes the
/// run from the screened result.
struct SourceVerdicts<'a> {
    descent: Option<&'a ResolvedTravel>,
    ascent: Option<&'a ResolvedTravel>,
    exclusions: Vec<Exclusion>,
    /// A travel is excluded because the source could not measure it.
    not_measured: bool,
}

fn source_verdicts(
    n: u32,
    resolved: &HashMap<(u32, TravelDirection), ResolvedTravel>,
) -> SourceVerdicts<'_> {
    let mut exclusions = Vec::new();
    let mut usable = |direction: TravelDirection| {
        let r = resolved.get(&(n, direction))?;
        for flag in &r.flags {
            exclusions.push(Exclusion::Navigation {
                travel: direction,
                reason: flag.clone(),
            });
        }
        match &r.failure {
            Some(why) => {
                exclusions.push(Exclusion::Navigation {
                    travel: direction,
                    reason: why.clone(),
                });
                None
            }
            None => Some(r),
        }
    };
    let descent = usable(TravelDirection::Descent);
    let ascent = usable(TravelDirection::Ascent);
    let not_measured = exclusions
        .iter()
        .any(|e| matches!(e, Exclusion::Navigation { .. }))
        && (descent.is_none() || ascent.is_none())
        && [TravelDirection::Descent, TravelDirection::Ascent]
            .iter()
            .any(|d| resolved.get(&(n, *d)).is_some_and(|r| r.failure.is_some()));
    SourceVerdicts {
        descent,
        ascent,
        exclusions,
        not_measured,
    }
}

/// One run: its travels, its angles, and from both its ΔΨ per reflector.
pub(super) fn run_data(
    run: &Run,
    protocol: &Protocol,
    reductions: &Reductions,
    resolved: &HashMap<(u32, TravelDirection), ResolvedTravel>,
    pooled: Option<&PooledDeltaPsi>,
    warnings: &mut Vec<String>,
) -> Result<RunData, EvaluationError> {
    let n = run.number;
    let verdicts = source_verdicts(n, resolved);
    let descent = travel_facts(n, TravelDirection::Descent, &run.descent, verdicts.descent)?;
    let ascent = travel_facts(n, TravelDirection::Ascent, &run.ascent, verdicts.ascent)?;
    let durations: Vec<(TravelDirection, f64)> = [
        (TravelDirection::Descent, descent.duration_s),
        (TravelDirection::Ascent, ascent.duration_s),
    ]
    .into_iter()
    .filter_map(|(d, s)| Some((d, s?)))
    .collect();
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
            .chain(verdicts.exclusions)
            .collect(),
        in_all_runs: false,
        in_screened: false,
    };
    let excluded = run.exclusion.is_some() || verdicts.not_measured;
    let done = |result: RunResult, per_reflector: Option<Vec<(Reflector, Angle)>>, pooled| {
        Ok(RunData {
            result,
            per_reflector,
            durations: durations.clone(),
            pooled,
        })
    };

    let Some(angles) = &run.angles else {
        if let Some(p) = pooled.filter(|p| p.runs.contains(&n)) {
            result.angles_source = format!("pooled with runs {:?}: {}", p.runs, p.source);
            result.in_all_runs = true;
            return done(result, None, true);
        }
        if excluded {
            result.angles_source = "none (excluded by the protocol)".into();
            return done(result, None, false);
        }
        return Err(EvaluationError::RunWithoutAngles { run: n });
    };

    let alphas = match run_angles(n, angles, protocol, reductions, &mut result)? {
        RunAngleData::DeltaPsi(per) => {
            result.delta_psi_gon = mean_of(&per);
            result.in_all_runs = true;
            return done(result, Some(per), false);
        }
        RunAngleData::Alphas(alphas) => alphas,
    };

    let (Some(_), Some(_)) = (descent.heading_change, ascent.heading_change) else {
        let travel = if descent.heading_change.is_none() {
            TravelDirection::Descent
        } else {
            TravelDirection::Ascent
        };
        if excluded {
            warnings.push(format!(
                "run {n} is excluded ({}) and its {travel} has no heading data; it is left out of all_runs",
                if verdicts.not_measured {
                    "the heading source could not measure it"
                } else {
                    "by the protocol"
                }
            ));
            return done(result, None, false);
        }
        return Err(EvaluationError::RunWithoutHeading { run: n, travel });
    };

    let per = delta_psi_per_reflector(alphas, &descent, &ascent, &mut result);
    result.delta_psi_gon = mean_of(&per);
    result.in_all_runs = true;
    done(result, Some(per), false)
}

fn mean_of(per_reflector: &[(Reflector, Angle)]) -> Option<f64> {
    mean_angle(&per_reflector.iter().map(|(_, d)| *d).collect::<Vec<_>>()).map(Angle::gon)
}

/// The run's angles: ΔΨ or α reduced elsewhere, or α from its three set measurements.
/// Records their source (and, for ΔΨ, the reflectors) in `result`.
fn run_angles(
    n: u32,
    angles: &RunAngles,
    protocol: &Protocol,
    reductions: &Reductions,
    result: &mut RunResult,
) -> Result<RunAngleData, EvaluationError> {
    match angles {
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
            Ok(RunAngleData::DeltaPsi(per))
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
            Ok(RunAngleData::Alphas(v))
        }
        RunAngles::Sets {
            head_before,
            foot,
            head_after,
        } => {
            result.angles_source = format!("set measurements {head_before}, {foot}, {head_after}");
            alphas_of_sets(n, [head_before, foot, head_after], protocol, reductions)
                .map(RunAngleData::Alphas)
        }
    }
}

/// α per plate reflector (plate mirror, levelled GAP1) from the run's set measurements
/// at the head before, at the foot and at the head after: every reflector that all three
/// observe.
fn alphas_of_sets(
    n: u32,
    [head_before, foot, head_after]: [&String; 3],
    protocol: &Protocol,
    reductions: &Reductions,
) -> Result<Vec<(Reflector, Alphas)>, EvaluationError> {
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
    Ok(v)
}

/// Per reflector: the re-seat correction, Ψ (7.2) and ΔΨ (7.4) from α and the two heading
/// changes, recorded in `result`.
fn delta_psi_per_reflector(
    alphas: Vec<(Reflector, Alphas)>,
    descent: &TravelFacts,
    ascent: &TravelFacts,
    result: &mut RunResult,
) -> Vec<(Reflector, Angle)> {
    let (Some(ab), Some(auf)) = (descent.heading_change, ascent.heading_change) else {
        return Vec::new();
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
    per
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
