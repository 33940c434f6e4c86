//! The transfer of the bearing down the shaft, (7.2)–(7.6).
//!
//! Geometry (seed Fig. 7.6). At the head station the theodolite reads, clockwise, the far
//! target r_FZ, the anchor mirror r_A (autocollimation: the line of sight is the mirror's
//! normal) and the plate reflector r_P (plane mirror or levelled GAP1). Then
//! - β_o = r_A − r_FZ (7.5) and t_o = t_FZ + β_o (7.6) is the grid bearing of the line of
//!   sight to the anchor mirror;
//! - α_o = r_P − r_A, so t_o + α_o is the bearing of the line of sight to the plate
//!   reflector at the head.
//!
//! The plate turns by Ψ (clockwise) between head and foot; its reflector's normal turns
//! with it, so the line of sight to it at the foot has the bearing t_o + α_o + Ψ. The foot
//! theodolite measures α_u = r_P − r_A and β_u = r_A − r_FZ there, hence (7.3)
//! `t_u = t_o + β_o + α_o + Ψ − (β_u + α_u)`, here with t_o the bearing of the head far
//! target, and the inner accuracy angle (7.4) `ΔΨ = α_o + Ψ − α_u` between the two anchor
//! mirrors, so that `t_u = t_FZ,o + β_o + ΔΨ − β_u`.
//!
//! # The sign of the re-seat correction in (7.2)
//!
//! Let H be the plate heading (clockwise from north, as the IMU reports it) and H_o^i the
//! heading at the head before descent i, H_u^i at the foot, H_o^{i+1} at the head after
//! ascent i (the cage re-seats a little differently: δ = H_o^{i+1} − H_o^i). The IMU
//! measures Ψ_ab = H_u^i − H_o^i and Ψ_auf = H_o^{i+1} − H_u^i, each with a drift error
//! that is the same for both travels of a symmetric run. Wanted: Ψ = H_u^i − H_o^i, the
//! change that belongs to the head reading before descent i.
//!
//! Theodolite readings run clockwise too, and autocollimation keeps the line of sight on
//! the reflector's normal, so a clockwise turn δ of the plate raises the head reading of
//! the plate reflector by δ: `r_o^{i+1} − r_o^i = δ`. The ascent, reversed and corrected
//! to the plate's position before descent i, is
//! `−Ψ_auf − (H_o^i − H_o^{i+1}) = −(Ψ_auf + (r_o^i − r_o^{i+1}))`, hence
//!
//! ```text
//! Ψ = ½ (Ψ_ab − Ψ_auf^korr),   Ψ_auf^korr = Ψ_auf + (r_o^i − r_o^{i+1})
//! ```
//!
//! The seed prints `Ψ_auf^korr = Ψ_auf − (r_o^i − r_o^{i+1})`; with readings and headings
//! both clockwise that sign would give Ψ − δ, the re-seat rotation in full. The test
//! `re_seat_rotation_cancels` (and the integration test with a whole synthetic campaign)
//! shows that with the sign above a plate that re-seats rotated by δ gives the same Ψ as
//! one that does not. The drift error cancels in the half-difference either way.
//!
//! The reading difference r_o^i − r_o^{i+1} is taken as α_o^i − α_o^{i+1} (plate reflector
//! relative to the anchor mirror in each set measurement), which equals it when the
//! circle is not moved between the measurements and stays right when it is.

use super::protocol::{PooledDeltaPsi, Reflector};
use super::result::{DeltaPsiSummary, FootBearing, TransferReflector, TransferResult};
use super::stats::{angle_sample, mean_angle};
use crate::units::Angle;

/// Ψ from the heading changes of descent and ascent and the re-seat correction (7.2), with
/// the sign derived in the module documentation.
///
/// - `descent`, `ascent`: heading after − heading before, clockwise;
/// - `reseat_correction`: r_o^i − r_o^{i+1} (= α_o^i − α_o^{i+1}).
pub fn psi(descent: Angle, ascent: Angle, reseat_correction: Angle) -> Angle {
    let ascent_corrected = ascent + reseat_correction;
    ((descent - ascent_corrected) / 2.0).difference()
}

/// σ of Ψ from the σ of the two heading changes and of the re-seat correction (all
/// independent): ½ √(σ_ab² + σ_auf² + σ_korr²).
pub fn psi_sd(descent_sd: Angle, ascent_sd: Angle, reseat_sd: Angle) -> Angle {
    Angle::from_rad(
        0.5 * (descent_sd.rad().powi(2) + ascent_sd.rad().powi(2) + reseat_sd.rad().powi(2)).sqrt(),
    )
}

/// The inner accuracy angle ΔΨ = α_o + Ψ − α_u (7.4), as a direction in [0, 400) gon.
pub fn delta_psi(alpha_head: Angle, psi: Angle, alpha_foot: Angle) -> Angle {
    (alpha_head + psi - alpha_foot).direction()
}

/// t_o = t_FZ + β_o (7.6): the bearing of the line of sight to the head anchor mirror.
pub fn anchor_bearing(far_target_bearing: Angle, beta_head: Angle) -> Angle {
    (far_target_bearing + beta_head).direction()
}

/// The bearing of the foot far target (7.3): t_u = t_FZ,o + β_o + ΔΨ − β_u.
pub fn foot_bearing(
    head_far_target_bearing: Angle,
    beta_head: Angle,
    delta_psi: Angle,
    beta_foot: Angle,
) -> Angle {
    (anchor_bearing(head_far_target_bearing, beta_head) + delta_psi - beta_foot).direction()
}

/// A far target at one end as the transfer needs it.
#[derive(Clone, Debug)]
pub(crate) struct EndTarget {
    pub point: String,
    pub net_bearing: Angle,
    pub beta: Angle,
    pub beta_sd: Option<Angle>,
    pub anchor_bearing: Angle,
}

/// One run of a selection: its number and its ΔΨ per reflector, when it has its own.
pub(crate) struct RunDeltaPsi<'a> {
    pub number: u32,
    pub per_reflector: Option<&'a [(Reflector, Angle)]>,
}

/// ΔΨ summaries and foot bearings over a selection of runs (or a pooled value).
pub(crate) fn transfer_over(
    runs: &[RunDeltaPsi<'_>],
    pooled: Option<&PooledDeltaPsi>,
    head: &[EndTarget],
    foot: &[EndTarget],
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
        run_numbers = runs.iter().map(|d| d.number).collect();
        for k in Reflector::ALL {
            let values: Vec<Angle> = runs
                .iter()
                .filter_map(|d| {
                    d.per_reflector?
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
                let v = d.per_reflector?;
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
        for h in head {
            for f in foot {
                let t_u = foot_bearing(h.net_bearing, h.beta, s.mean, f.beta);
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
    use super::*;

    /// A plate re-seating rotated by δ at the head gives the same Ψ as one that does not,
    /// with the readings of the plate reflector following the plate clockwise.
    #[test]
    fn re_seat_rotation_cancels() {
        let true_psi = Angle::from_gon(23.4);
        let drift = Angle::from_mgon(0.8);
        let head_reading_before = Angle::from_gon(120.0);
        let mut psis = Vec::new();
        for delta_mgon in [0.0, 1.7, -2.3, 15.0] {
            let delta = Angle::from_mgon(delta_mgon);
            let h_head = Angle::from_deg(33.0);
            let h_foot = h_head + true_psi;
            let h_head_after = h_head + delta;
            let descent = h_foot - h_head + drift;
            let ascent = h_head_after - h_foot + drift;
            let r_before = head_reading_before;
            let r_after = head_reading_before + delta;
            let p = psi(descent, ascent, r_before - r_after);
            assert!(
                (p - true_psi).mgon().abs() < 1e-9,
                "δ = {delta_mgon} mgon: Ψ = {p}"
            );
            psis.push(p);
            // The sign printed in the seed leaves the re-seat rotation in Ψ.
            let seed_sign = ((descent - (ascent - (r_before - r_after))) / 2.0).difference();
            assert!(((seed_sign - true_psi).mgon() + delta_mgon).abs() < 1e-9);
        }
    }

    /// Seed Table 7.7: 390.5293 + 90.3024 + 23.4755 − 115.0004 = 389.3068 gon.
    #[test]
    fn seed_table_7_7_mirror_row() {
        let t = foot_bearing(
            Angle::from_gon(390.5293),
            Angle::from_gon(90.3024),
            Angle::from_gon(23.4755),
            Angle::from_gon(115.0004),
        );
        assert!((t.gon() - 389.3068).abs() < 1e-9, "{t}");
    }

    #[test]
    fn delta_psi_wraps_into_a_direction() {
        let d = delta_psi(
            Angle::from_gon(390.0),
            Angle::from_gon(20.0),
            Angle::from_gon(5.0),
        );
        assert!((d.gon() - 5.0).abs() < 1e-9);
        let sd = psi_sd(Angle::from_mgon(0.3), Angle::from_mgon(0.4), Angle::ZERO);
        assert!((sd.mgon() - 0.25).abs() < 1e-12);
    }
}
