//! The simulator's output for existing configurations does not change when field effects
//! are added to it: the samples and the truth JSON of a few configurations hash to the
//! values recorded before the field effects existed.

use bearing_transfer::nav::sim::{
    CampaignConfig, CorrectionMove, Quantizer, SensorModel, Simulation,
};
use sha2::{Digest, Sha256};

fn digest(config: CampaignConfig, quantise: bool) -> (String, String) {
    let sim = Simulation::new(config).unwrap();
    let q = quantise.then(|| Quantizer::new(1e-9_f64.to_radians(), 1e-9));
    let mut h = Sha256::new();
    let mut n = 0u64;
    for s in sim.samples(q) {
        h.update(s.time_s.to_bits().to_le_bytes());
        for v in s.delta_theta_rad.iter().chain(s.delta_velocity_mps.iter()) {
            h.update(v.to_bits().to_le_bytes());
        }
        n += 1;
    }
    h.update(n.to_le_bytes());
    let truth = serde_json::to_string(&sim.truth()).unwrap();
    (
        hex::encode(h.finalize()),
        hex::encode(Sha256::digest(truth.as_bytes())),
    )
}

fn configs() -> Vec<(CampaignConfig, bool)> {
    let short = CampaignConfig {
        seed: 17,
        runs: 1,
        rate_hz: 100.0,
        alignment_s: 40.0,
        foot_stop_s: 20.0,
        head_stop_s: 20.0,
        ..CampaignConfig::default()
    };
    vec![
        (short.clone(), false),
        (
            CampaignConfig {
                sensor: SensorModel::seed_table_4_1(),
                ..short.clone()
            },
            true,
        ),
        (
            CampaignConfig {
                seed: 5,
                sensor: SensorModel::seed_table_4_1(),
                correction_move: Some(CorrectionMove {
                    height_m: 2.0,
                    hanging_s: 30.0,
                    sway_mgon: 0.5,
                    sway_cycles: 6.0,
                }),
                ..short
            },
            false,
        ),
    ]
}

/// Recorded with the simulator as it was before bias drift, cross-coupling, vibration,
/// handling, hanging swing and time-tag faults were added.
const RECORDED: [(&str, &str); 3] = [
    (
        "74464f4f441bfe302648dd4728c6346d4b0d8b65021f4d31b6e0767bdb441581",
        "352ad6c9451f98a974fb62c9d66c35220c1e3ee40bbfc518ec690bf5638bc6c6",
    ),
    (
        "96c0d3aab4b054fbf0606392faa8fd17630b75dfedc5c2410d3bee56b76d4360",
        "811194511d7404ac2512cfe9884f146e6107625baf7e9496154a31cc0735c7b2",
    ),
    (
        "e1707f78a86b4fd34bb35446e88501cf98a71c7532c776cb1dfd9c727a79f250",
        "d53f31ae4360bcfd6406568d79c2915544955e1a1839a1c4a6aab1b37ce0d496",
    ),
];

#[test]
fn existing_configurations_give_bit_identical_samples_and_truth() {
    for (i, ((config, quantise), (samples, truth))) in
        configs().into_iter().zip(RECORDED).enumerate()
    {
        let (s, t) = digest(config, quantise);
        assert_eq!(s, samples, "samples of configuration {i}");
        assert_eq!(t, truth, "truth of configuration {i}");
    }
}

/// The hashes do see a change: a field effect that is switched on changes them.
#[test]
fn the_digest_sees_a_field_effect() {
    let (config, quantise) = configs().remove(1);
    let (s0, _) = digest(config.clone(), quantise);
    let mut jittered = config;
    jittered.time_tags.jitter_sd_s = 1e-6;
    let (s1, t1) = digest(jittered, quantise);
    assert_ne!(s0, s1);
    assert_ne!(t1, RECORDED[1].1);
}
