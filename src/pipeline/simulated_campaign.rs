//! A whole simulated campaign: the IMU record (as IMR), the net and the protocol, and the
//! truth of both, from one navigation simulator configuration and one survey simulation
//! configuration. The demo, the tests and `simulate --protocol` use it, so a simulated
//! campaign enters the service exactly as a user's files do.

use super::navigation::StartPosition;
use super::simulated_survey::{SimulatedSurvey, SurveySimConfig, SurveySimError, simulate_survey};
use crate::imu::TimeBase;
use crate::imu::WriteError;
use crate::imu::imr::{ImrHeader, ImrWriter};
use crate::nav::sim::{
    CampaignConfig, CampaignError, CampaignTruth, Quantizer, SensorModel, Simulation,
};
use crate::units::RAD_PER_DEG;
use std::io::Write;

/// Gyro count of the IMR written (deg per count): with the residual carried from sample to
/// sample the summed angle stays within half a count, 9e-12 rad, of the exact one.
pub const GYRO_SCALE_DEG: f64 = 1e-9;
/// Accelerometer count of the IMR written (m/s per count).
pub const ACCEL_SCALE_MPS: f64 = 1e-9;
/// Time base of the IMR written, and so the protocol's time scale.
pub const TIME_BASE: &str = "gps_seconds_of_week";

/// Why a campaign cannot be simulated.
#[derive(Debug, thiserror::Error)]
pub enum SimulationError {
    /// The navigation simulator's configuration.
    #[error(transparent)]
    Campaign(#[from] CampaignError),
    /// The survey simulation's configuration.
    #[error(transparent)]
    Survey(#[from] SurveySimError),
}

/// A simulated campaign.
#[derive(Clone, Debug)]
pub struct SimulatedCampaign {
    /// The IMU side: trajectory, sensor errors, samples.
    pub simulation: Simulation,
    /// The navigation truth (times on [`TIME_BASE`]).
    pub truth: CampaignTruth,
    /// The net, the protocol and their truth.
    pub survey: SimulatedSurvey,
}

impl SimulatedCampaign {
    /// Simulate both halves.
    pub fn new(
        campaign: CampaignConfig,
        survey: &SurveySimConfig,
    ) -> Result<SimulatedCampaign, SimulationError> {
        let simulation = Simulation::new(campaign)?;
        let mut truth = simulation.truth();
        truth.time_base = TIME_BASE.into();
        let survey = simulate_survey(&truth, survey)?;
        Ok(SimulatedCampaign {
            simulation,
            truth,
            survey,
        })
    }

    /// The position of the IMU at the alignment, i.e. the campaign's head position.
    pub fn start_position(&self) -> StartPosition {
        let p = self.simulation.start_position();
        StartPosition {
            lat_deg: p.lat_rad / RAD_PER_DEG,
            lon_deg: p.lon_rad / RAD_PER_DEG,
            height_m: p.height_m,
        }
    }

    /// Number of samples of the record.
    pub fn sample_count(&self) -> u64 {
        self.simulation.samples(None).len()
    }

    /// Write the IMU record as IMR: see [`write_simulation_imr`].
    pub fn write_imr<W: Write>(
        &self,
        out: W,
        progress: &mut dyn FnMut(u64),
    ) -> Result<u64, WriteError> {
        write_simulation_imr(&self.simulation, out, progress)
    }
}

/// Write a simulation's IMU record as IMR (GPS seconds of week, counts of
/// [`GYRO_SCALE_DEG`] and [`ACCEL_SCALE_MPS`]); `progress` gets the samples written so far
/// every 65 536 samples. Returns the number of samples.
pub fn write_simulation_imr<W: Write>(
    simulation: &Simulation,
    out: W,
    progress: &mut dyn FnMut(u64),
) -> Result<u64, WriteError> {
    let c = &simulation.campaign.config;
    let mut header = ImrHeader::new(c.rate_hz);
    header.set_scale_factors(GYRO_SCALE_DEG, ACCEL_SCALE_MPS);
    header.set_time_base(TimeBase::GpsSecondsOfWeek);
    header.set_imu_name("bearing-transfer simulator");
    let mut writer = ImrWriter::new(out, &header)?;
    let quantizer = Quantizer::new(GYRO_SCALE_DEG * RAD_PER_DEG, ACCEL_SCALE_MPS);
    let mut count = 0u64;
    for s in simulation.samples(Some(quantizer)) {
        writer.write_sample(&s)?;
        count += 1;
        if count.is_multiple_of(65_536) {
            progress(count);
        }
    }
    writer.finish()?;
    progress(count);
    Ok(count)
}

/// A Sedrun-like campaign: the seed's IMU (Table 4.1) at 200 Hz, an 800-m shaft at
/// 16 m/s, a 20-minute alignment, `runs` runs with 3-minute foot stops and 5-minute head
/// stops, starting at GPS second of week 345 600; the survey of
/// [`SurveySimConfig::default`]. `seed` drives both the IMU and the theodolites.
pub fn sedrun_like(seed: u64, runs: usize) -> (CampaignConfig, SurveySimConfig) {
    (
        CampaignConfig {
            seed,
            runs,
            start_time_s: 345_600.0,
            sensor: SensorModel::seed_table_4_1(),
            ..CampaignConfig::default()
        },
        SurveySimConfig {
            seed,
            ..SurveySimConfig::default()
        },
    )
}
