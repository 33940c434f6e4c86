//! Golden reading of the real PSINS ring-laser record in `tests/data/psins/`
//! (see its README for the figures reproduced here).

use bearing_transfer::imu::{
    DecodeOptions, FormatDetails, ImuDecoder, ImuFormat, RateSource, SummaryOptions, TimeBase,
    summarize,
};
use std::path::PathBuf;

fn record() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/data/psins/lasergyro.imu")
}

#[test]
fn psins_record_reads_as_documented() {
    let path = record();
    let file = std::fs::File::open(&path).unwrap();
    let mut decoder = ImuDecoder::open(file, &DecodeOptions::default()).unwrap();
    let meta = decoder.metadata().clone();
    assert_eq!(meta.format, ImuFormat::Psins);
    assert!(meta.format_detected);
    assert_eq!(meta.nominal_rate_hz, Some(100.0));
    assert_eq!(meta.rate_source, RateSource::Header);
    assert_eq!(meta.time_base, TimeBase::FileRelative);
    let FormatDetails::Psins(header) = &meta.details else {
        panic!("{:?}", meta.details)
    };
    assert_eq!(header.gyro_scale_arcsec, [0.1; 3]);
    assert_eq!(header.accel_scale_ug_s, [125.0; 3]);
    assert_eq!(header.yaw0_deg, -90.6);
    assert_eq!(header.latitude0_deg, 34.246048);
    let sf = meta.scale_factors.as_ref().unwrap();
    let arcsec = std::f64::consts::PI / 180.0 / 3600.0;
    assert!((sf.gyro_increment_rad_per_count.unwrap()[0] - 0.1 * arcsec).abs() < 1e-20);
    assert!((sf.accel_increment_mps_per_count.unwrap()[2] - 125e-6 * 9.7803267714).abs() < 1e-15);

    let mut reports = 0;
    let summary = summarize(&mut decoder, SummaryOptions::default(), &mut |_| {
        reports += 1
    })
    .unwrap();
    assert!(reports >= 1);
    assert_eq!(summary.sample_count, 184_718);
    assert_eq!(summary.bytes_read, std::fs::metadata(&path).unwrap().len());
    assert!(
        (summary.duration_s - 1847.18).abs() < 1e-6,
        "{}",
        summary.duration_s
    );
    assert!((summary.measured_rate_hz.unwrap() - 100.0).abs() < 1e-6);
    assert!(summary.time.monotonic);
    assert_eq!(summary.time.gap_count, 0);
    assert_eq!(summary.non_finite.samples, 0);
    assert!(
        (summary.mean_angular_rate_deg_h - 14.85).abs() < 0.01,
        "mean |ω| = {} deg/h",
        summary.mean_angular_rate_deg_h
    );
    assert!(
        (summary.mean_specific_force_mps2 - 9.7955).abs() < 1e-4,
        "mean |f| = {} m/s²",
        summary.mean_specific_force_mps2
    );
    // Z up in the file, so gravity reaction is along body −z (down): f_z ≈ −g.
    assert!(summary.specific_force_mps2.z.mean < -9.7);
    // The vehicle stands still "with some disturbance": rests between short rotations
    // (0.1–0.3 °/s, against 0.004 °/s of Earth rate). The longest rest is ~1015–1714 s:
    // a disturbance of up to 1 °/s runs from 1010.6 s to 1015.2 s (the 1-s windows used to
    // start the rest at 1011 s, inside it).
    let periods = &summary.stationary_periods;
    assert!(periods.len() >= 5, "{periods:?}");
    let longest = periods
        .iter()
        .max_by(|a, b| a.duration_s().total_cmp(&b.duration_s()))
        .unwrap();
    assert!(
        (1014.9..1016.5).contains(&longest.start_s) && (longest.end_s - 1714.0).abs() < 2.0,
        "{longest:?}"
    );
    let still: f64 = periods.iter().map(|p| p.duration_s()).sum();
    assert!(still > 0.8 * summary.duration_s, "{still} s stationary");
    for p in periods {
        assert!(p.duration_s() >= 10.0);
        assert!((p.mean_specific_force_mps2 - 9.7955).abs() < 2e-3);
    }
}
