//! The offline CLI: `bearing-transfer evaluate` prints JSON or CSV and exits non-zero
//! with the message on bad input.

#[path = "survey_support/example.rs"]
mod example;

use bearing_transfer::survey::{Evaluation, HeadingInput};
use example::{ExampleGeometry, generate};
use std::path::Path;
use std::process::Command;

const SEED: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/src/survey/seed_data");

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_bearing-transfer"))
}

#[test]
fn evaluates_the_seed_campaign_as_json_and_csv() {
    let net = format!("{SEED}/net_august_2004.json");
    let protocol = format!("{SEED}/campaign_2004_04_05.json");
    let out = bin()
        .args(["evaluate", "--net", &net, "--protocol", &protocol])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e: Evaluation = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(e.net_id, "august-2004");
    assert!((e.screened.mean_deviation_mgon.unwrap() - 0.75).abs() < 0.01);

    let out = bin()
        .args([
            "evaluate",
            "--net",
            &net,
            "--protocol",
            &protocol,
            "--format",
            "csv",
            "--table",
            "runs",
        ])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.starts_with("run,in_all_runs,in_screened,exclusions,"),
        "{text}"
    );
    assert_eq!(text.lines().count(), 1 + 5 * 2);
}

#[test]
fn reads_an_attitude_table_as_heading_input() {
    let dir = tempfile::tempdir().unwrap();
    let c = generate(&ExampleGeometry::default());
    let write = |name: &str, text: String| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let net = write("net.json", serde_json::to_string(&c.net).unwrap());
    let protocol = write("protocol.json", serde_json::to_string(&c.protocol).unwrap());
    let HeadingInput::Attitude { records, .. } = &c.attitude else {
        unreachable!()
    };
    let mut att = String::from("# time roll pitch heading sd_roll sd_pitch sd_heading\n");
    for r in records {
        att += &format!(
            "{} {} {} {} {} {} {}\n",
            r.time_s,
            r.roll_deg,
            r.pitch_deg,
            r.heading_deg,
            r.roll_sd_arcsec,
            r.pitch_sd_arcsec,
            r.heading_sd_arcsec
        );
    }
    let att = write("run.att", att);
    let out = bin()
        .arg("evaluate")
        .args([
            Path::new("--net"),
            &net,
            Path::new("--protocol"),
            &protocol,
            Path::new("--headings"),
            &att,
        ])
        .args(["--format", "csv"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    let mut reader = csv::Reader::from_reader(text.as_bytes());
    for row in reader.records() {
        let deviation: f64 = row.unwrap()[15].parse().unwrap();
        assert!((deviation - c.known_deviation_mgon).abs() < 0.01);
    }
}

#[test]
fn takes_set_readings_from_gsi_files() {
    use bearing_transfer::survey::gsi::{GsiWriteOptions, write_set_measurement};
    let dir = tempfile::tempdir().unwrap();
    let c = generate(&ExampleGeometry::default());
    let net = dir.path().join("net.json");
    std::fs::write(&net, serde_json::to_string(&c.net).unwrap()).unwrap();
    let travels = dir.path().join("travels.json");
    std::fs::write(&travels, serde_json::to_string(&c.travels).unwrap()).unwrap();
    // The protocol's readings are spoiled; the GSI files carry the real ones.
    let mut spoiled = c.protocol.clone();
    let mut args = Vec::new();
    for m in &mut spoiled.set_measurements {
        let gsi = dir.path().join(format!("{}.gsi", m.id));
        let text = write_set_measurement(m, &GsiWriteOptions::default()).unwrap();
        std::fs::write(&gsi, format!("410001+0000CODE\n{text}")).unwrap();
        args.push("--gsi".to_owned());
        args.push(format!("{}={}", m.id, gsi.display()));
        for r in &mut m.readings {
            for p in &mut r.pointings {
                p.hz_gon = (p.hz_gon + 1.234).rem_euclid(400.0);
            }
        }
    }
    let protocol = dir.path().join("protocol.json");
    std::fs::write(&protocol, serde_json::to_string(&spoiled).unwrap()).unwrap();
    let out = bin()
        .arg("evaluate")
        .args([
            Path::new("--net"),
            &net,
            Path::new("--protocol"),
            &protocol,
            Path::new("--headings"),
            &travels,
        ])
        .args(&args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let e: Evaluation = serde_json::from_slice(&out.stdout).unwrap();
    assert!((e.screened.mean_deviation_mgon.unwrap() - c.known_deviation_mgon).abs() < 0.01);
    let notes = String::from_utf8_lossy(&out.stderr);
    assert!(
        notes.contains("line 1, column 1: word index 41 not used"),
        "{notes}"
    );
}

#[test]
fn bad_input_exits_non_zero_with_the_message() {
    let dir = tempfile::tempdir().unwrap();
    let protocol = dir.path().join("p.json");
    let text = std::fs::read_to_string(format!("{SEED}/campaign_2004_04_05.json"))
        .unwrap()
        .replace("\"number\": 4,", "\"number\": 2,");
    std::fs::write(&protocol, text).unwrap();
    let out = bin()
        .args([
            "evaluate",
            "--net",
            &format!("{SEED}/net_august_2004.json"),
            "--protocol",
        ])
        .arg(&protocol)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("run number 2 occurs twice"), "{err}");

    let out = bin()
        .args(["evaluate", "--net", "/nonexistent/net.json", "--protocol"])
        .arg(&protocol)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/net.json"));
}
