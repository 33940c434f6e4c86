//! The two ends of the shaft: the station in the net, and β per far target (reduced from
//! the connection sets, or given), with t_o = t_FZ + β_o (7.6).

use super::checks::{check_direction, check_sd};
use super::sets::{Reductions, check_station, find};
use crate::survey::error::EvaluationError;
use crate::survey::net::NetIndex;
use crate::survey::protocol::{ShaftEnd, Target};
use crate::survey::reduction::SetReduction;
use crate::survey::result::{EndResult, FarTargetResult};
use crate::survey::stats::angle_sample;
use crate::survey::transfer::{self, EndTarget};
use crate::units::Angle;

/// One end: its result, and its far targets as the transfer needs them.
pub(super) struct EndData {
    pub(super) result: EndResult,
    pub(super) targets: Vec<EndTarget>,
}

/// One end of the shaft from its station, far targets and connection sets.
pub(super) fn end(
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
        targets.push(EndTarget {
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
