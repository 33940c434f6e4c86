//! Many-seed accuracy report of the navigation on simulated campaigns with known truth
//! (issue 5's goals). Not a timing benchmark: it prints statistics.
//!
//! `cargo bench --bench nav_accuracy` (environment: NAV_SEEDS, default 30)

use bearing_transfer::geodesy::earth::{Geodetic, geodetic_to_ecef};
use bearing_transfer::imu::ImuSample;
use bearing_transfer::nav::navigator::{
    FilterSensorModel, NavConfig, NavigationSolution, navigate,
};
use bearing_transfer::nav::segmentation::{SegmentationConfig, detect_stops};
use bearing_transfer::nav::sim::{
    CampaignConfig, CampaignTruth, CorrectionMove, Location, Quantizer, SensorModel, Simulation,
};
use bearing_transfer::nav::solution::StationarySummary;
use bearing_transfer::units::{Angle, RAD_PER_DEG};

fn run(config: CampaignConfig, nav: &NavConfig) -> (CampaignTruth, NavigationSolution) {
    let sim = Simulation::new(config).unwrap();
    let quantizer = Quantizer::new(1e-9 * RAD_PER_DEG, 1e-9);
    let samples: Vec<ImuSample> = sim.samples(Some(quantizer)).collect();
    let stops = detect_stops(
        &samples,
        &SegmentationConfig::default(),
        nav.sensor.gyro_arw_rad_per_sqrt_s(),
    );
    let solution = navigate(samples, sim.start_position(), &stops, nav, "bench").unwrap();
    (sim.truth(), solution)
}

fn mgon(deg: f64) -> f64 {
    Angle::from_deg(deg).difference().mgon()
}

fn position(x: &StationarySummary) -> nalgebra::Vector3<f64> {
    geodetic_to_ecef(&Geodetic {
        lat_rad: x.lat_deg * RAD_PER_DEG,
        lon_rad: x.lon_deg * RAD_PER_DEG,
        height_m: x.height_m,
    })
}

fn rms(v: &[f64]) -> f64 {
    (v.iter().map(|x| x * x).sum::<f64>() / v.len().max(1) as f64).sqrt()
}
fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

#[derive(Default)]
struct Tally {
    travel: Vec<f64>,
    descent: Vec<f64>,
    ascent: Vec<f64>,
    pair_mean: Vec<f64>,
    normalised: Vec<f64>,
    stop_vs_travel: Vec<f64>,
    end_to_end: Vec<f64>,
    foot_position_m: Vec<f64>,
    duration_s: Vec<f64>,
}

impl Tally {
    fn add(&mut self, truth: &CampaignTruth, sol: &NavigationSolution) {
        assert_eq!(truth.travels.len(), sol.travels.len(), "travels found");
        let errors: Vec<f64> = truth
            .travels
            .iter()
            .zip(&sol.travels)
            .map(|(t, s)| mgon(s.heading_change_deg - t.heading_change_deg))
            .collect();
        for (e, s) in errors.iter().zip(&sol.travels) {
            self.normalised
                .push(e / Angle::from_deg(s.heading_change_sd_deg).mgon().max(1e-12));
            self.duration_s.push(s.arrive_s - s.depart_s);
            let (a, b) = (
                &sol.stationary[s.from_stationary],
                &sol.stationary[s.to_stationary],
            );
            self.stop_vs_travel
                .push(mgon(b.heading_deg - a.heading_deg) - mgon(s.heading_change_deg));
        }
        for (s, t) in sol.travels.iter().zip(&truth.travels) {
            let est = mgon(
                sol.stationary[s.to_stationary].departure_heading_deg
                    - sol.stationary[s.from_stationary].departure_heading_deg,
            );
            let tru = mgon(
                truth.stationary[t.to_stationary].departure_heading_deg
                    - truth.stationary[t.from_stationary].departure_heading_deg,
            );
            self.end_to_end.push(est - tru);
        }
        for r in &truth.runs {
            let (d, a) = (errors[r.descent], errors[r.ascent]);
            self.descent.push(d);
            self.ascent.push(a);
            self.pair_mean.push(0.5 * (d - a));
        }
        for st in truth.stops.iter().filter(|s| s.location == Location::Foot) {
            let i = st.stationary;
            if truth.stationary[i].clamped {
                self.foot_position_m
                    .push((position(&sol.stationary[i]) - position(&truth.stationary[i])).norm());
            }
        }
        self.travel.extend(errors);
    }

    fn print(&self, label: &str) {
        println!("{label}");
        println!(
            "  travels {}, mean duration {:.1} s",
            self.travel.len(),
            mean(&self.duration_s)
        );
        println!(
            "  heading-change error: RMS {:.3e} mgon, max {:.3e} mgon, mean {:+.3e} mgon",
            rms(&self.travel),
            max_abs(&self.travel),
            mean(&self.travel)
        );
        println!(
            "  descent mean {:+.4} mgon, ascent mean {:+.4} mgon",
            mean(&self.descent),
            mean(&self.ascent)
        );
        println!(
            "  descent/ascent pair mean ½(e_d − e_a): RMS {:.3e} mgon, max {:.3e} mgon",
            rms(&self.pair_mean),
            max_abs(&self.pair_mean)
        );
        println!("  error/σ: RMS {:.3}", rms(&self.normalised));
        println!(
            "  stop-to-stop (arrival headings) minus travel change: max {:.5} mgon",
            max_abs(&self.stop_vs_travel)
        );
        println!(
            "  end-of-stop to end-of-stop change error: RMS {:.4} mgon, max {:.4} mgon",
            rms(&self.end_to_end),
            max_abs(&self.end_to_end)
        );
        println!(
            "  foot position error: RMS {:.2e} m, max {:.2e} m",
            rms(&self.foot_position_m),
            max_abs(&self.foot_position_m)
        );
    }
}

fn near_ideal_filter() -> NavConfig {
    let s = FilterSensorModel::default();
    NavConfig {
        sensor: FilterSensorModel {
            gyro_arw_deg_per_sqrt_h: s.gyro_arw_deg_per_sqrt_h * 1e-3,
            gyro_bias_sd_deg_h: s.gyro_bias_sd_deg_h * 1e-3,
            gyro_bias_walk_deg_h_per_sqrt_h: s.gyro_bias_walk_deg_h_per_sqrt_h * 1e-3,
            accel_noise_ug_per_sqrt_hz: s.accel_noise_ug_per_sqrt_hz * 1e-3,
            accel_bias_sd_ug: s.accel_bias_sd_ug * 1e-3,
            accel_bias_walk_ug_per_sqrt_h: s.accel_bias_walk_ug_per_sqrt_h * 1e-3,
        },
        initial_position_sd_m: 1e-4,
        ..NavConfig::default()
    }
}

fn main() {
    if std::env::args().any(|a| a == "--list") {
        return;
    }
    let seeds: u64 = std::env::var("NAV_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30);
    let campaign = |seed: u64, sensor: SensorModel| CampaignConfig {
        seed,
        sensor,
        ..CampaignConfig::default()
    };
    let ideal_seeds = seeds.div_ceil(3).max(2);

    let mut t = Tally::default();
    for seed in 0..ideal_seeds {
        let mut c = campaign(1000 + seed, SensorModel::ideal());
        if seed % 2 == 1 {
            c.correction_move = Some(CorrectionMove {
                height_m: 2.0,
                hanging_s: 60.0,
                sway_mgon: 0.5,
                sway_cycles: 6.0,
            });
        }
        let (truth, sol) = run(c, &near_ideal_filter());
        t.add(&truth, &sol);
    }
    t.print(&format!("ideal sensor, near-ideal filter model, {ideal_seeds} campaigns of 5 runs (every other with correction moves)"));

    let mut t = Tally::default();
    for seed in 0..ideal_seeds {
        let (truth, sol) = run(
            campaign(1000 + seed, SensorModel::ideal()),
            &NavConfig::default(),
        );
        t.add(&truth, &sol);
    }
    t.print(&format!(
        "ideal sensor, default (seed Table 4.1) filter model, {ideal_seeds} campaigns"
    ));

    let mut t = Tally::default();
    for seed in 0..ideal_seeds {
        let mut sensor = SensorModel::ideal();
        sensor.gyro_bias_fixed_deg_h = [0.01; 3];
        sensor.gyro_scale_factor_fixed_ppm = [100.0; 3];
        let (truth, sol) = run(campaign(2000 + seed, sensor), &NavConfig::default());
        t.add(&truth, &sol);
    }
    t.print(&format!(
        "ideal sensor + gyro bias 0.01 °/h + gyro scale factor 100 ppm, {ideal_seeds} campaigns"
    ));

    let mut t = Tally::default();
    let mut forward = Tally::default();
    for seed in 0..seeds {
        let c = campaign(seed, SensorModel::seed_table_4_1());
        let (truth, sol) = run(c.clone(), &NavConfig::default());
        t.add(&truth, &sol);
        let (truth, sol) = run(
            c,
            &NavConfig {
                smoothing: false,
                heading_hold: false,
                ..NavConfig::default()
            },
        );
        forward.add(&truth, &sol);
    }
    t.print(&format!(
        "seed sensor (Table 4.1), {seeds} campaigns of 5 runs"
    ));
    forward.print(&format!("seed sensor, forward filter without heading hold or smoother (the baseline of docs/method.md §4), {seeds} campaigns"));
}
