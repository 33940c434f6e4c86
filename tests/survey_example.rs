//! The synthetic example campaign (raw readings from a known geometry): it reproduces its
//! known t_u to 0.01 mgon, round-trips through JSON and GSI, and proves the sign of the
//! re-seat correction of (7.2).

#[path = "survey_support/example.rs"]
mod example;

use bearing_transfer::survey::gsi::{
    GsiAngleUnit, GsiFormat, GsiImportOptions, GsiWriteOptions, read_set_measurement,
    write_set_measurement,
};
use bearing_transfer::survey::protocol::{Protocol, Target};
use bearing_transfer::survey::report_csv::{
    RUN_COLUMNS, SUMMARY_COLUMNS, write_runs, write_summary,
};
use bearing_transfer::survey::result::{Evaluation, TransferReflector};
use bearing_transfer::survey::{EvaluationParams, HeadingInput, Net, evaluate};
use bearing_transfer::units::Angle;
use example::{ExampleCampaign, ExampleGeometry, generate};

const HUNDREDTH_MGON: f64 = 0.01;

fn run(c: &ExampleCampaign, protocol: &Protocol, headings: &HeadingInput) -> Evaluation {
    evaluate(
        &c.net,
        protocol,
        Some(headings),
        &EvaluationParams::default(),
    )
    .unwrap()
}

fn assert_known_transfer(c: &ExampleCampaign, e: &Evaluation) {
    assert_eq!(e.screened.runs, vec![1, 2, 3, 4], "{:?}", e.runs);
    // 2 head × 2 foot far targets × (mirror, GAP1, combined).
    assert_eq!(e.screened.foot_bearings.len(), 12);
    for b in &e.screened.foot_bearings {
        let known = c
            .known_foot_bearings
            .iter()
            .find(|(id, _)| *id == b.foot_far_target)
            .unwrap()
            .1;
        let err_mgon = (b.bearing_gon - known) * 1e3;
        assert!(
            err_mgon.abs() < HUNDREDTH_MGON,
            "t_u {} → {} via {:?}: {err_mgon} mgon off",
            b.head_far_target,
            b.foot_far_target,
            b.reflector
        );
        assert!((b.deviation_mgon - c.known_deviation_mgon).abs() < HUNDREDTH_MGON);
    }
    for (run, psi) in e.runs.iter().zip(&c.known_psi_gon) {
        for r in &run.reflectors {
            let err = (r.psi_gon.unwrap() - psi) * 1e3;
            assert!(
                err.abs() < HUNDREDTH_MGON,
                "run {} Ψ off by {err} mgon",
                run.number
            );
        }
    }
}

#[test]
fn reproduces_its_known_foot_bearing_with_either_heading_input() {
    let c = generate(&ExampleGeometry::default());
    let by_travel = run(&c, &c.protocol, &c.travels);
    assert_known_transfer(&c, &by_travel);
    let by_attitude = run(&c, &c.protocol, &c.attitude);
    assert_known_transfer(&c, &by_attitude);
    // The attitude table gives the same heading changes, without their σ.
    for (a, b) in by_travel.runs.iter().zip(&by_attitude.runs) {
        let (ta, tb) = (a.descent.as_ref().unwrap(), b.descent.as_ref().unwrap());
        assert!((ta.heading_change_deg.unwrap() - tb.heading_change_deg.unwrap()).abs() < 1e-9);
        assert!(ta.heading_change_sd_deg.is_some() && tb.heading_change_sd_deg.is_none());
    }
    // The reduction sees the collimation error (2c = 3 mgon) and the unlevelled GAP1, whose
    // single face I reading keeps c = 1.5 mgon on top of its 0.8 mgon levelling error.
    let h1 = &by_travel.set_measurements[0];
    assert!((h1.face_difference_mgon.unwrap() - 3.0).abs() < 0.01);
    assert!(h1.collimation_check_passed);
    let dir = |t: &Target| {
        h1.directions
            .iter()
            .find(|d| d.target == *t)
            .unwrap()
            .direction_gon
    };
    let unlevelled = (dir(&Target::Gap1Unlevelled) - dir(&Target::Gap1Levelled)) * 1e3;
    assert!((unlevelled - (0.8 + 1.5)).abs() < 0.01, "{unlevelled}");
    assert!(by_travel.warnings.is_empty(), "{:?}", by_travel.warnings);
}

#[test]
fn round_trips_through_json() {
    let c = generate(&ExampleGeometry::default());
    let net: Net = serde_json::from_str(&serde_json::to_string(&c.net).unwrap()).unwrap();
    let protocol: Protocol =
        serde_json::from_str(&serde_json::to_string_pretty(&c.protocol).unwrap()).unwrap();
    let travels: HeadingInput =
        serde_json::from_str(&serde_json::to_string(&c.travels).unwrap()).unwrap();
    assert_eq!(net, c.net);
    assert_eq!(protocol, c.protocol);
    assert_eq!(travels, c.travels);
    let direct = run(&c, &c.protocol, &c.travels);
    let via_json = evaluate(
        &net,
        &protocol,
        Some(&travels),
        &EvaluationParams::default(),
    )
    .unwrap();
    assert_eq!(direct, via_json);
    let e: Evaluation = serde_json::from_str(&serde_json::to_string(&direct).unwrap()).unwrap();
    assert_eq!(e, direct);
}

#[test]
fn round_trips_through_gsi() {
    let c = generate(&ExampleGeometry::default());
    let direct = run(&c, &c.protocol, &c.travels);
    for format in [GsiFormat::Gsi8, GsiFormat::Gsi16] {
        let mut protocol = c.protocol.clone();
        for m in &mut protocol.set_measurements {
            let text = write_set_measurement(
                m,
                &GsiWriteOptions {
                    format,
                    angle_unit: GsiAngleUnit::Gon,
                    ..GsiWriteOptions::default()
                },
            )
            .unwrap();
            let mut options = GsiImportOptions::new(m.id.clone(), m.station.clone());
            options.time_s = m.time_s;
            options.single_face_targets = m.single_face_targets.clone();
            let imported = read_set_measurement(&text, &options).unwrap();
            assert!(imported.unknown_words.is_empty());
            assert_eq!(imported.measurement, *m, "{format:?} {}", m.id);
            *m = imported.measurement;
        }
        let via_gsi = run(&c, &protocol, &c.travels);
        assert_eq!(via_gsi, direct, "{format:?}");
        assert_known_transfer(&c, &via_gsi);
    }
}

/// The sign of the re-seat correction: a plate that re-seats rotated by δ after each
/// ascent gives the same Ψ as one that re-seats exactly, and the seed's printed sign
/// would not.
#[test]
fn re_seat_rotation_does_not_change_psi() {
    let rotated = ExampleGeometry {
        reading_resolution_gon: None,
        ..ExampleGeometry::default()
    };
    let mut exact = rotated.clone();
    for r in &mut exact.runs {
        r.reseat_mgon = 0.0;
    }
    assert!(rotated.runs.iter().all(|r| r.reseat_mgon.abs() >= 0.4));
    let a = generate(&rotated);
    let b = generate(&exact);
    let ea = run(&a, &a.protocol, &a.travels);
    let eb = run(&b, &b.protocol, &b.travels);
    for ((ra, rb), g) in ea.runs.iter().zip(&eb.runs).zip(&rotated.runs) {
        for (xa, xb) in ra.reflectors.iter().zip(&rb.reflectors) {
            let (pa, pb) = (xa.psi_gon.unwrap(), xb.psi_gon.unwrap());
            assert!(
                ((pa - pb) * 1e3).abs() < 1e-6,
                "run {}: Ψ {pa} vs {pb}",
                ra.number
            );
            // The correction seen is r_o^i − r_o^{i+1} = −δ.
            assert!((xa.reseat_correction_mgon.unwrap() + g.reseat_mgon).abs() < 1e-6);
            assert!(xb.reseat_correction_mgon.unwrap().abs() < 1e-6);
            // With the seed's printed sign, Ψ would be off by the rotation in full.
            let descent = ra.descent.as_ref().unwrap().heading_change_deg.unwrap();
            let ascent = ra.ascent.as_ref().unwrap().heading_change_deg.unwrap();
            let correction = Angle::from_mgon(xa.reseat_correction_mgon.unwrap());
            let seed_psi =
                (Angle::from_deg(descent) - (Angle::from_deg(ascent) - correction)) / 2.0;
            let seed_error_mgon = (seed_psi - Angle::from_gon(pa)).difference().mgon();
            assert!(
                (seed_error_mgon + g.reseat_mgon).abs() < 1e-6,
                "{seed_error_mgon}"
            );
        }
    }
}

#[test]
fn a_rotated_foot_net_shows_as_the_deviation() {
    for error in [-3.0, 0.0, 1.7] {
        let c = generate(&ExampleGeometry {
            net_foot_error_mgon: error,
            ..ExampleGeometry::default()
        });
        let e = run(&c, &c.protocol, &c.travels);
        let d = e.screened.mean_deviation_mgon.unwrap();
        assert!(
            (d + error).abs() < HUNDREDTH_MGON,
            "net error {error}: deviation {d}"
        );
    }
}

#[test]
fn screening_drops_a_long_travel_and_an_outlier_but_keeps_them_in_all_runs() {
    let mut g = ExampleGeometry::default();
    g.runs.push(g.runs[0].clone());
    g.runs.push(g.runs[1].clone());
    g.runs[2].ascent_s = 2040.0;
    let mut c = generate(&g);
    // Spoil run 5's heading change by 30 mgon: an outlier among six runs.
    if let HeadingInput::Travels { travels, .. } = &mut c.travels {
        travels[8].heading_change_deg += 0.027;
    }
    let e = run(&c, &c.protocol, &c.travels);
    assert_eq!(e.all_runs.runs, vec![1, 2, 3, 4, 5, 6]);
    assert_eq!(e.screened.runs, vec![1, 2, 4, 6]);
    let reasons = |n: usize| {
        e.runs[n - 1]
            .exclusions
            .iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        reasons(3),
        vec!["ascent took 2040 s, more than 600 s".to_owned()]
    );
    assert!(reasons(5)[0].starts_with("outlier"), "{:?}", reasons(5));
    assert!(e.screening.outlier_test.rounds[0].rejected);
    for b in &e.screened.foot_bearings {
        let known = c
            .known_foot_bearings
            .iter()
            .find(|(id, _)| *id == b.foot_far_target)
            .unwrap()
            .1;
        assert!(((b.bearing_gon - known) * 1e3).abs() < HUNDREDTH_MGON);
    }
    let spoiled = e
        .all_runs
        .delta_psi
        .iter()
        .find(|s| s.reflector == TransferReflector::Combined)
        .unwrap();
    assert!(
        spoiled.mean_deviation_mgon.abs() > 1.0,
        "the outlier moves the all-runs mean"
    );
}

#[test]
fn csv_tables_have_headers_units_and_one_row_per_item() {
    let c = generate(&ExampleGeometry::default());
    let e = run(&c, &c.protocol, &c.travels);
    let mut runs = Vec::new();
    write_runs(&e, &mut runs).unwrap();
    let mut reader = csv::Reader::from_reader(runs.as_slice());
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect();
    assert_eq!(header, RUN_COLUMNS);
    assert_eq!(reader.records().count(), 4 * 2);
    let mut summary = Vec::new();
    write_summary(&e, &mut summary).unwrap();
    let mut reader = csv::Reader::from_reader(summary.as_slice());
    assert_eq!(reader.headers().unwrap().len(), SUMMARY_COLUMNS.len());
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 2 * 3 * 4);
    let deviation = rows[0].get(15).unwrap().parse::<f64>().unwrap();
    assert!((deviation - c.known_deviation_mgon).abs() < HUNDREDTH_MGON);
}
