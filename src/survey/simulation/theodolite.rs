//! The theodolite: the line of sight to a plate reflector from the plate's attitude, and
//! the readings of a set measurement with the instrument's errors.

use super::PlateStop;
use super::config::SurveySimConfig;
use crate::nav::attitude::{Euler, c_b_n_from_euler};
use crate::survey::protocol::{Face, Pointing, Reading, SetMeasurement, Target};
use crate::units::{Angle, RAD_PER_DEG};
use nalgebra::Vector3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha20Rng;
use rand_distr::StandardNormal;

/// Grid bearing and face-I zenith angle (gon) of a body-fixed horizontal line of sight at
/// `body` clockwise from body x, with the plate's attitude at a stop.
pub(super) fn plate_sight(stop: &PlateStop, body: Angle, convergence: Angle) -> (Angle, f64) {
    let c_b_n = c_b_n_from_euler(&Euler {
        roll_rad: stop.roll_deg * RAD_PER_DEG,
        pitch_rad: stop.pitch_deg * RAD_PER_DEG,
        heading_rad: stop.heading_deg * RAD_PER_DEG,
    });
    let m_n = c_b_n * Vector3::new(body.cos(), body.sin(), 0.0);
    let azimuth = Angle::from_rad(m_n.y.atan2(m_n.x));
    // z is down: a sight pointing down has a zenith angle above 100 gon.
    let zenith = Angle::from_rad((-m_n.z).clamp(-1.0, 1.0).acos()).gon();
    ((azimuth - convergence).direction(), zenith)
}

/// One target as a theodolite sees it in a set measurement.
pub(super) struct Sighting {
    pub(super) target: Target,
    /// Grid bearing of the line of sight.
    pub(super) bearing: Angle,
    /// Zenith angle in face I, gon.
    pub(super) zenith_gon: f64,
    /// σ of one pointing.
    pub(super) pointing_sd: Angle,
    /// Added to every reading (the unlevelled GAP1's error).
    pub(super) bias: Angle,
    /// Read in face I only.
    pub(super) single_face: bool,
}

/// The theodolite of [`SurveySimConfig::theodolite`], with its noise drawn from a seeded
/// generator (so the same settings write the same protocol).
pub(super) struct Theodolite<'a> {
    config: &'a SurveySimConfig,
    rng: ChaCha20Rng,
}

impl<'a> Theodolite<'a> {
    pub(super) fn new(config: &'a SurveySimConfig) -> Self {
        Theodolite {
            config,
            rng: ChaCha20Rng::seed_from_u64(config.seed ^ 0x7e0d_011e),
        }
    }

    fn normal(&mut self, sd: Angle) -> Angle {
        sd * self.rng.sample::<f64, _>(StandardNormal)
    }

    fn quantise(&self, a: Angle) -> f64 {
        let gon = a.direction().gon();
        let step = self.config.theodolite.reading_resolution_gon;
        // Dividing by the steps per gon gives the double nearest to the decimal reading,
        // which is what a GSI or JSON reader makes of its digits.
        let q = if step > 0.0 {
            let per_gon = (1.0 / step).round();
            (gon * per_gon).round() / per_gon
        } else {
            gon
        };
        if q >= 400.0 { 0.0 } else { q }
    }

    /// One set measurement: `sets` sets, each in face I over the sightings in order and in
    /// face II back (single-face targets only in face I), on a circle oriented at random
    /// and shifted by 200/n gon from set to set; `pointings` repeated pointings each.
    pub(super) fn measure(
        &mut self,
        id: String,
        station: &str,
        time_s: f64,
        sightings: &[Sighting],
    ) -> SetMeasurement {
        let t = self.config.theodolite.clone();
        let sets = self.config.sets;
        let orientation = Angle::from_gon(400.0 * self.rng.random::<f64>());
        let c = Angle::from_mgon(t.collimation_mgon);
        let pattern = |p: usize| match t.pointing_pattern_mgon.as_slice() {
            [] => Angle::ZERO,
            offsets => Angle::from_mgon(offsets[p % offsets.len()]),
        };
        let mut readings = Vec::new();
        for set in 1..=sets {
            let shift = Angle::from_gon(200.0 / f64::from(sets) * f64::from(set - 1));
            let set_errors: Vec<Angle> = sightings
                .iter()
                .map(|_| self.normal(Angle::from_mgon(t.set_sd_mgon)))
                .collect();
            let order_one: Vec<usize> = (0..sightings.len()).collect();
            let order_two: Vec<usize> = (0..sightings.len())
                .rev()
                .filter(|&k| !sightings[k].single_face)
                .collect();
            for (face, order) in [(Face::One, order_one), (Face::Two, order_two)] {
                for k in order {
                    let s = &sightings[k];
                    let base = s.bearing - orientation - shift + s.bias + set_errors[k];
                    let (hz, z) = match face {
                        Face::One => (base + c, s.zenith_gon),
                        Face::Two => (base + Angle::HALF_CIRCLE - c, 400.0 - s.zenith_gon),
                    };
                    let z = self.quantise(Angle::from_gon(z));
                    let pointings = (0..self.config.pointings as usize)
                        .map(|p| {
                            let noise = self.normal(s.pointing_sd) + pattern(p);
                            Pointing::new(self.quantise(hz + noise), Some(z))
                        })
                        .collect();
                    readings.push(Reading {
                        set,
                        face,
                        target: s.target.clone(),
                        pointings,
                    });
                }
            }
        }
        SetMeasurement {
            id,
            station: station.to_owned(),
            time_s: Some(time_s),
            instrument_height_m: None,
            single_face: false,
            single_face_targets: sightings
                .iter()
                .filter(|s| s.single_face)
                .map(|s| s.target.clone())
                .collect(),
            reference: None,
            readings,
        }
    }
}
