//! CSV tables of an evaluation (RFC 4180 via the `csv` crate: header row, CRLF-free
//! records quoted when needed, units in the column names, empty fields for unknown values).
//!
//! - [`write_runs`]: one row per run and reflector (a run without per-run angles gets one
//!   row with an empty reflector), with its exclusions.
//! - [`write_summary`]: one row per selection (`all_runs`, `screened`), reflector
//!   (`plate_mirror`, `gap1`, `combined`) and pair of far targets: ΔΨ with its σ, t_u and
//!   its deviation from the net (Tables 7.5, 7.7, 7.10).

use super::result::{Evaluation, TransferResult};
use crate::units::Angle;
use std::io::Write;

/// Columns of [`write_runs`].
pub const RUN_COLUMNS: [&str; 21] = [
    "run",
    "in_all_runs",
    "in_screened",
    "exclusions",
    "angles_source",
    "descent_depart_s",
    "descent_arrive_s",
    "descent_duration_s",
    "descent_heading_change_gon",
    "ascent_depart_s",
    "ascent_arrive_s",
    "ascent_duration_s",
    "ascent_heading_change_gon",
    "reflector",
    "alpha_head_before_gon",
    "alpha_head_after_gon",
    "reseat_correction_mgon",
    "alpha_foot_gon",
    "psi_gon",
    "psi_sd_mgon",
    "delta_psi_gon",
];

/// Columns of [`write_summary`].
pub const SUMMARY_COLUMNS: [&str; 17] = [
    "selection",
    "reflector",
    "runs",
    "run_numbers",
    "delta_psi_gon",
    "sd_mgon",
    "sd_mean_mgon",
    "sd_mean_if_independent_mgon",
    "mean_deviation_mgon",
    "head_far_target",
    "foot_far_target",
    "anchor_bearing_gon",
    "beta_foot_gon",
    "bearing_gon",
    "net_bearing_gon",
    "deviation_mgon",
    "bearing_sd_mgon",
];

fn opt(v: Option<f64>) -> String {
    v.map(|x| x.to_string()).unwrap_or_default()
}

/// Write the per-run table.
pub fn write_runs<W: Write>(evaluation: &Evaluation, out: W) -> csv::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(RUN_COLUMNS)?;
    for run in &evaluation.runs {
        let exclusions = run
            .exclusions
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join("; ");
        let travel = |t: &Option<super::result::TravelResult>| -> [String; 4] {
            match t {
                Some(t) => [
                    opt(t.depart_s),
                    opt(t.arrive_s),
                    opt(t.duration_s),
                    // In gon like every direction of the table (the result keeps the
                    // navigation's degrees).
                    opt(t.heading_change_deg.map(|d| Angle::from_deg(d).gon())),
                ],
                None => Default::default(),
            }
        };
        let mut head: Vec<String> = vec![
            run.number.to_string(),
            run.in_all_runs.to_string(),
            run.in_screened.to_string(),
            exclusions,
            run.angles_source.clone(),
        ];
        head.extend(travel(&run.descent));
        head.extend(travel(&run.ascent));
        if run.reflectors.is_empty() {
            let mut row = head.clone();
            row.extend(std::iter::repeat_n(String::new(), 8));
            w.write_record(&row)?;
        }
        for r in &run.reflectors {
            let mut row = head.clone();
            row.extend([
                r.reflector.name().to_owned(),
                opt(r.alpha_head_before_gon),
                opt(r.alpha_head_after_gon),
                opt(r.reseat_correction_mgon),
                opt(r.alpha_foot_gon),
                opt(r.psi_gon),
                opt(r.psi_sd_mgon),
                r.delta_psi_gon.to_string(),
            ]);
            w.write_record(&row)?;
        }
    }
    w.flush()?;
    Ok(())
}

/// Write the summary table.
pub fn write_summary<W: Write>(evaluation: &Evaluation, out: W) -> csv::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(SUMMARY_COLUMNS)?;
    for (selection, t) in [
        ("all_runs", &evaluation.all_runs),
        ("screened", &evaluation.screened),
    ] {
        write_selection(&mut w, selection, t)?;
    }
    w.flush()?;
    Ok(())
}

fn write_selection<W: Write>(
    w: &mut csv::Writer<W>,
    selection: &str,
    t: &TransferResult,
) -> csv::Result<()> {
    let numbers = t
        .runs
        .iter()
        .map(u32::to_string)
        .collect::<Vec<_>>()
        .join(" ");
    for s in &t.delta_psi {
        for b in t
            .foot_bearings
            .iter()
            .filter(|b| b.reflector == s.reflector)
        {
            w.write_record([
                selection.to_owned(),
                s.reflector.name().to_owned(),
                s.runs.to_string(),
                numbers.clone(),
                s.delta_psi_gon.to_string(),
                opt(s.sd_mgon),
                opt(s.sd_mean_mgon),
                opt(s.sd_mean_if_independent_mgon),
                s.mean_deviation_mgon.to_string(),
                b.head_far_target.clone(),
                b.foot_far_target.clone(),
                b.anchor_bearing_gon.to_string(),
                b.beta_foot_gon.to_string(),
                b.bearing_gon.to_string(),
                b.net_bearing_gon.to_string(),
                b.deviation_mgon.to_string(),
                opt(b.sd_mgon),
            ])?;
        }
    }
    Ok(())
}
