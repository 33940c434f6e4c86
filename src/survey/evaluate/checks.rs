//! What the evaluation checks before it computes: unique run numbers, directions and
//! standard deviations in range, and a pooled ΔΨ that fits the runs.

use crate::survey::error::EvaluationError;
use crate::survey::protocol::{PooledDeltaPsi, Protocol};
use std::collections::BTreeSet;

/// Every run number once.
pub(super) fn check_run_numbers(protocol: &Protocol) -> Result<(), EvaluationError> {
    let mut seen_runs = BTreeSet::new();
    for r in &protocol.runs {
        if !seen_runs.insert(r.number) {
            return Err(EvaluationError::DuplicateRun { run: r.number });
        }
    }
    Ok(())
}

/// A direction (a reading or an angle between two) in [0, 400) gon.
pub(super) fn check_direction(item: &str, field: &str, v: f64) -> Result<(), EvaluationError> {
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

/// A standard deviation: finite and not negative.
pub(super) fn check_sd(item: &str, field: &str, v: f64) -> Result<(), EvaluationError> {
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

/// A pooled ΔΨ names each run once, runs of the protocol that have no angles of their
/// own and no protocol exclusion, and each reflector once with a direction in range.
pub(super) fn check_pooled(
    protocol: &Protocol,
) -> Result<Option<&PooledDeltaPsi>, EvaluationError> {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::survey::protocol::PooledReflectorDeltaPsi;
    use crate::survey::seed_data;

    #[test]
    fn a_run_number_given_twice_is_named() {
        let mut protocol = seed_data::campaign_2004();
        assert_eq!(check_run_numbers(&protocol), Ok(()));
        protocol.runs[1].number = protocol.runs[0].number;
        assert_eq!(
            check_run_numbers(&protocol),
            Err(EvaluationError::DuplicateRun {
                run: protocol.runs[0].number
            })
        );
    }

    #[test]
    fn directions_and_deviations_out_of_range_name_their_field() {
        assert!(check_direction("x", "beta_gon", 399.9).is_ok());
        for bad in [400.0, -0.1, f64::NAN] {
            let e = check_direction("far target", "beta_gon", bad).unwrap_err();
            assert!(e.to_string().contains("beta_gon"), "{e}");
        }
        assert!(check_sd("x", "sd_mgon", 0.0).is_ok());
        assert!(check_sd("x", "sd_mgon", -1.0).is_err());
    }

    #[test]
    fn a_pooled_value_must_name_runs_of_the_protocol_without_their_own_angles() {
        let protocol = seed_data::campaign_2005();
        let pooled = check_pooled(&protocol)
            .unwrap()
            .expect("the 2005 campaign pools runs");
        assert!(!pooled.runs.is_empty());
        let mut unknown = protocol.clone();
        unknown.pooled_delta_psi.as_mut().unwrap().runs.push(99);
        let e = check_pooled(&unknown).unwrap_err();
        assert!(e.to_string().contains("run 99"), "{e}");
        let mut twice = protocol.clone();
        let p = twice.pooled_delta_psi.as_mut().unwrap();
        let first: PooledReflectorDeltaPsi = p.reflectors[0].clone();
        p.reflectors.push(first);
        assert!(check_pooled(&twice).is_err());
    }
}
