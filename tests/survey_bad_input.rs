//! Bad input gives an error that names the item: unknown point ids, a missing face, an
//! angle out of range, a run without heading data, duplicate run numbers, and the like.

#[path = "survey_support/example.rs"]
mod example;

use bearing_transfer::survey::error::EvaluationError;
use bearing_transfer::survey::protocol::{
    Face, Protocol, ReducedBeta, RunAngles, Target, TravelDirection,
};
use bearing_transfer::survey::{EvaluationParams, HeadingInput, evaluate, seed_data};
use example::{ExampleCampaign, ExampleGeometry, generate};

fn example() -> ExampleCampaign {
    generate(&ExampleGeometry::default())
}

fn try_example(c: &ExampleCampaign, p: &Protocol) -> Result<(), EvaluationError> {
    evaluate(&c.net, p, Some(&c.travels), &EvaluationParams::default()).map(|_| ())
}

#[test]
fn unknown_point_ids_are_named_with_their_field() {
    let c = example();
    let mut p = c.protocol.clone();
    p.foot.far_targets[1].point = "NOPE".into();
    let e = try_example(&c, &p).unwrap_err();
    assert_eq!(
        e,
        EvaluationError::UnknownPoint {
            field: "foot.far_targets[1].point".into(),
            id: "NOPE".into(),
            net: "example".into()
        }
    );
    assert_eq!(e.code(), "unknown_point");
    let mut p = c.protocol.clone();
    p.head.station = "XX".into();
    let msg = try_example(&c, &p).unwrap_err().to_string();
    assert!(
        msg.contains("head.station") && msg.contains("\"XX\""),
        "{msg}"
    );
    // The 2005 campaign's stations are not in the (illustrative) April 2004 net.
    let e = evaluate(
        &seed_data::april_2004_net(),
        &seed_data::campaign_2005(),
        None,
        &EvaluationParams::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, EvaluationError::UnknownPoint { ref id, .. } if id == "SK2005"),
        "{e}"
    );
}

#[test]
fn a_missing_face_names_the_set_and_target() {
    let c = example();
    let mut p = c.protocol.clone();
    let m = &mut p.set_measurements[2];
    let i = m
        .readings
        .iter()
        .position(|r| r.set == 2 && r.face == Face::Two && r.target == Target::AnchorMirror)
        .unwrap();
    m.readings.remove(i);
    let e = try_example(&c, &p).unwrap_err();
    assert_eq!(
        e,
        EvaluationError::MissingFace {
            set_measurement: "H2".into(),
            set: 2,
            target: Target::AnchorMirror,
            missing: Face::Two
        }
    );
    // Declared single-face, the same data evaluates.
    p.set_measurements[2]
        .single_face_targets
        .push(Target::AnchorMirror);
    try_example(&c, &p).unwrap();
}

#[test]
fn angles_out_of_range_are_named() {
    let c = example();
    let mut p = c.protocol.clone();
    p.set_measurements[1].readings[3].pointings[4].hz_gon = 400.5;
    let msg = try_example(&c, &p).unwrap_err().to_string();
    assert!(
        msg.contains("\"F1\"") && msg.contains("pointing 5") && msg.contains("hz_gon = 400.5"),
        "{msg}"
    );
    let mut p = c.protocol.clone();
    p.set_measurements[0].readings[0].pointings[0].zenith_gon = Some(-3.0);
    let e = try_example(&c, &p).unwrap_err();
    assert!(
        matches!(e, EvaluationError::AngleOutOfRange { ref field, .. } if field == "zenith_gon"),
        "{e}"
    );

    let mut p = seed_data::campaign_2004();
    p.head.far_targets[0].beta = Some(ReducedBeta {
        beta_gon: 412.0,
        sd_mgon: None,
        source: "test".into(),
    });
    let e = evaluate(
        &seed_data::august_2004_net(),
        &p,
        None,
        &EvaluationParams::default(),
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("head.far_targets[0] (3650036)"),
        "{e}"
    );
    assert_eq!(e.code(), "angle_out_of_range");

    let mut p = seed_data::campaign_2004();
    if let Some(RunAngles::DeltaPsi { reflectors, .. }) = &mut p.runs[3].angles {
        reflectors[1].delta_psi_gon = -0.1;
    }
    let msg = evaluate(
        &seed_data::august_2004_net(),
        &p,
        None,
        &EvaluationParams::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("run 4") && msg.contains("delta_psi_gon"),
        "{msg}"
    );

    let mut c2 = example();
    if let HeadingInput::Travels { travels, .. } = &mut c2.travels {
        travels[3].heading_change_deg = 270.0;
    }
    let msg = evaluate(
        &c2.net,
        &c2.protocol,
        Some(&c2.travels),
        &EvaluationParams::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        msg.contains("travels[3]") && msg.contains("heading_change_deg"),
        "{msg}"
    );
}

#[test]
fn a_run_without_heading_data_is_named() {
    let c = example();
    let e = evaluate(&c.net, &c.protocol, None, &EvaluationParams::default()).unwrap_err();
    assert_eq!(
        e,
        EvaluationError::RunWithoutHeading {
            run: 1,
            travel: TravelDirection::Descent
        }
    );
    // A heading input that misses one travel names that travel.
    let mut c = example();
    if let HeadingInput::Travels { travels, .. } = &mut c.travels {
        travels.remove(5);
    }
    let e = evaluate(
        &c.net,
        &c.protocol,
        Some(&c.travels),
        &EvaluationParams::default(),
    )
    .unwrap_err();
    assert_eq!(
        e,
        EvaluationError::RunWithoutHeading {
            run: 3,
            travel: TravelDirection::Ascent
        }
    );
    // Heading changes written into the protocol are enough.
    let mut p = c.protocol.clone();
    p.runs[2].ascent.heading_change_deg = Some(-0.01);
    evaluate(&c.net, &p, Some(&c.travels), &EvaluationParams::default()).unwrap();
}

#[test]
fn duplicate_run_numbers_and_set_ids_are_named() {
    let c = example();
    let mut p = c.protocol.clone();
    p.runs[3].number = 2;
    assert_eq!(
        try_example(&c, &p).unwrap_err(),
        EvaluationError::DuplicateRun { run: 2 }
    );
    let mut p = c.protocol.clone();
    p.set_measurements[4].id = "H1".into();
    assert_eq!(
        try_example(&c, &p).unwrap_err(),
        EvaluationError::DuplicateSetMeasurement { id: "H1".into() }
    );
}

#[test]
fn set_references_are_checked() {
    let c = example();
    let mut p = c.protocol.clone();
    p.runs[1].angles = Some(RunAngles::Sets {
        head_before: "H2".into(),
        foot: "F9".into(),
        head_after: "H3".into(),
    });
    let msg = try_example(&c, &p).unwrap_err().to_string();
    assert!(
        msg.contains("run 2, foot") && msg.contains("\"F9\""),
        "{msg}"
    );
    let mut p = c.protocol.clone();
    p.runs[1].angles = Some(RunAngles::Sets {
        head_before: "F2".into(),
        foot: "F2".into(),
        head_after: "H3".into(),
    });
    let e = try_example(&c, &p).unwrap_err();
    assert_eq!(e.code(), "wrong_station", "{e}");
    // A run that is neither excluded nor has angles.
    let mut p = c.protocol.clone();
    p.runs[0].angles = None;
    assert_eq!(
        try_example(&c, &p).unwrap_err(),
        EvaluationError::RunWithoutAngles { run: 1 }
    );
}

#[test]
fn json_with_unknown_or_mistyped_fields_is_rejected_by_serde_with_its_position() {
    let text = seed_data::CAMPAIGN_2004_JSON.replace("\"number\": 3,", "\"nummer\": 3,");
    let e = serde_json::from_str::<Protocol>(&text).unwrap_err();
    assert!(e.to_string().contains("nummer") && e.line() > 1, "{e}");
    let text = seed_data::CAMPAIGN_2004_JSON.replace("23.4708", "\"23.4708\"");
    let e = serde_json::from_str::<Protocol>(&text).unwrap_err();
    assert!(e.line() > 1, "{e}");
}

#[test]
fn bad_parameters_are_named() {
    let p = EvaluationParams {
        max_travel_duration_s: Some(-5.0),
        ..EvaluationParams::default()
    };
    let e = evaluate(
        &seed_data::august_2004_net(),
        &seed_data::campaign_2004(),
        None,
        &p,
    )
    .unwrap_err();
    assert!(e.to_string().contains("max_travel_duration_s"), "{e}");
}
