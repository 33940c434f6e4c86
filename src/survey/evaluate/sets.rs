//! The set measurements: reduced once, found by id, checked for their station.

use crate::survey::error::EvaluationError;
use crate::survey::params::EvaluationParams;
use crate::survey::protocol::Protocol;
use crate::survey::reduction::{SetReduction, reduce};

/// The reductions of the protocol's set measurements, by id, in protocol order.
pub(super) type Reductions = Vec<(String, SetReduction)>;

/// Reduces every set measurement once; the collimation check's failures become warnings.
pub(super) fn reduce_all(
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

/// The reduction of set measurement `id`, named by `field` where it is missing.
pub(super) fn find<'a>(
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

/// The set measurement was taken at the station of its end.
pub(super) fn check_station(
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
