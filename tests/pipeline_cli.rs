//! The offline pipeline on the command line: `simulate` writes a record and its survey,
//! `navigate` navigates it, `evaluate --navigation` evaluates with the navigation's
//! heading changes; piped, no progress bar writes to stderr.

use bearing_transfer::survey::Evaluation;
use bearing_transfer::survey::result::TransferReflector;
use bearing_transfer::survey::simulation::SurveyTruth;
use std::process::{Command, Output};

fn run(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_bearing-transfer"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Piped stderr: messages only, no bar redraws.
    assert!(
        !out.stderr.iter().any(|&b| b == b'\r' || b == 0x1b),
        "{args:?} drew a progress bar into a pipe: {:?}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn simulate_navigate_evaluate() {
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_owned();
    let config = path("config.json");
    std::fs::write(
        &config,
        r#"{"runs": 1, "alignment_s": 300.0, "rate_hz": 100.0}"#,
    )
    .unwrap();
    run(&[
        "simulate",
        "--config",
        &config,
        "--sensor",
        "seed",
        "--seed",
        "5",
        "--out",
        &path("run.imr"),
        "--truth",
        &path("truth.json"),
        "--protocol",
        &path("protocol.json"),
        "--net",
        &path("net.json"),
        "--survey-truth",
        &path("survey_truth.json"),
        "--gsi-dir",
        &path("gsi"),
        "--field-dir",
        &path("field"),
    ]);
    for id in ["H1", "F1", "H2"] {
        let gsi =
            std::fs::read_to_string(dir.path().join("gsi").join(format!("{id}.gsi"))).unwrap();
        assert!(gsi.starts_with("*11"), "{id}: {gsi:.40}");
    }
    let truth: serde_json::Value =
        serde_json::from_slice(&std::fs::read(path("truth.json")).unwrap()).unwrap();
    let lat = truth["stationary"][0]["lat_deg"]
        .as_f64()
        .unwrap()
        .to_string();
    let lon = truth["stationary"][0]["lon_deg"]
        .as_f64()
        .unwrap()
        .to_string();
    let height = truth["stationary"][0]["height_m"]
        .as_f64()
        .unwrap()
        .to_string();
    let nav = run(&[
        "navigate",
        &path("run.imr"),
        "--lat",
        &lat,
        "--lon",
        &lon,
        "--height",
        &height,
        "--json",
    ]);
    std::fs::write(path("nav.json"), &nav.stdout).unwrap();

    // Navigated with the protocol's travel windows, as the service does: the stops are
    // the windows' gaps, shrunk by the protocol margin.
    let with_windows = run(&[
        "navigate",
        &path("run.imr"),
        "--lat",
        &lat,
        "--lon",
        &lon,
        "--height",
        &height,
        "--protocol",
        &path("protocol.json"),
        "--json",
    ]);
    let given: serde_json::Value = serde_json::from_slice(&with_windows.stdout).unwrap();
    let protocol: bearing_transfer::survey::Protocol =
        serde_json::from_slice(&std::fs::read(path("protocol.json")).unwrap()).unwrap();
    let first_departure = protocol.runs[0].descent.depart_s.unwrap();
    let first_stop_end = given["stops"][0]["end_s"].as_f64().unwrap();
    assert_eq!(
        first_stop_end,
        first_departure - 2.0,
        "{:#}",
        given["stops"]
    );
    assert_eq!(given["stops"].as_array().unwrap().len(), 3);

    // The survey as field files (set-up and one GSI session per station, no protocol)
    // evaluates on the navigation to the same t_u as the protocol.
    let setup: serde_json::Value =
        serde_json::from_slice(&std::fs::read(path("field/setup.json")).unwrap()).unwrap();
    let session = |end: &str| {
        let station = setup[end]["station"].as_str().unwrap().to_owned();
        format!("{station}={}", path(&format!("field/{station}.gsi")))
    };
    let field = run(&[
        "evaluate",
        "--net",
        &path("net.json"),
        "--setup",
        &path("field/setup.json"),
        "--session",
        &session("head"),
        "--session",
        &session("foot"),
        "--navigation",
        &path("nav.json"),
        "--assembly",
        &path("assembly.json"),
    ]);
    let from_field: Evaluation = serde_json::from_slice(&field.stdout).unwrap();
    let assembly: serde_json::Value =
        serde_json::from_slice(&std::fs::read(path("assembly.json")).unwrap()).unwrap();
    assert!(
        assembly["assignments"]
            .as_array()
            .unwrap()
            .iter()
            .all(|a| a["assigned_by"] == "time"),
        "{assembly:#}"
    );
    let out = run(&[
        "evaluate",
        "--net",
        &path("net.json"),
        "--protocol",
        &path("protocol.json"),
        "--navigation",
        &path("nav.json"),
        "--gsi",
        &format!("F1={}", path("gsi/F1.gsi")),
    ]);
    let e: Evaluation = serde_json::from_slice(&out.stdout).unwrap();
    let survey_truth: SurveyTruth =
        serde_json::from_slice(&std::fs::read(path("survey_truth.json")).unwrap()).unwrap();
    assert!(e.heading_source.unwrap().contains("nav.json"));
    let descent = e.runs[0].descent.as_ref().unwrap();
    assert!(descent.heading_change_sd_deg.unwrap() > 0.0);
    // One run: Ψ's IMU error (RMS ≤ 0.25 mgon) plus the theodolites; 1 mgon is > 3σ.
    for b in e
        .all_runs
        .foot_bearings
        .iter()
        .filter(|b| b.reflector == TransferReflector::Combined)
    {
        let error = b.deviation_mgon - survey_truth.known_deviation_mgon;
        assert!(error.abs() < 1.0, "t_u error {error} mgon");
    }

    for (field, written) in from_field
        .all_runs
        .foot_bearings
        .iter()
        .zip(&e.all_runs.foot_bearings)
    {
        // The same readings; only the set measurements' times differ (the minute of the
        // time words), which the reduction does not use.
        assert!(
            (field.deviation_mgon - written.deviation_mgon).abs() < 1e-6,
            "field files {} mgon, protocol {} mgon",
            field.deviation_mgon,
            written.deviation_mgon
        );
    }

    // The navigation's part of the report: the position transfer as CSV (the foot of the
    // one run and the mean, the navigation's depth of the shaft) and the whole as JSON.
    let evaluate_with = |extra: &[&str]| {
        let (net, protocol, nav) = (path("net.json"), path("protocol.json"), path("nav.json"));
        let gsi = format!("F1={}", path("gsi/F1.gsi"));
        let mut args = vec![
            "evaluate",
            "--net",
            &net,
            "--protocol",
            &protocol,
            "--navigation",
            &nav,
            "--gsi",
            &gsi,
        ];
        args.extend_from_slice(extra);
        run(&args)
    };
    let report_path = path("report.json");
    let out = evaluate_with(&[
        "--format",
        "csv",
        "--table",
        "position-transfer",
        "--navigation-report",
        &report_path,
    ]);
    let mut csv = csv::Reader::from_reader(&out.stdout[..]);
    let down = csv
        .headers()
        .unwrap()
        .iter()
        .position(|c| c == "down_m")
        .unwrap();
    let rows: Vec<csv::StringRecord> = csv.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 2, "one foot stop and the mean");
    assert_eq!(&rows[0][0], "1");
    assert_eq!(&rows[1][0], "mean");
    let depth: f64 = rows[1][down].parse().unwrap();
    assert!(depth > 10.0, "{depth} m");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report_path).unwrap()).unwrap();
    assert_eq!(report["failed_stops"], 0);
    assert_eq!(report["rides"].as_array().unwrap().len(), 2);
    assert_eq!(
        report["position_transfer"]["mean"]["displacement_m"][2].as_f64(),
        Some(depth)
    );
}
