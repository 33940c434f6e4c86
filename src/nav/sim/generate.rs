//! Turning a trajectory into IMU samples: exact increments by Gauss–Legendre quadrature
//! of the analytic rates, split at every breakpoint of the motion, then the sensor's
//! errors, then optional quantisation.

use super::sensor::{BiasDrift, Quantizer, SensorErrors};
use super::trajectory::{Trajectory, inertial_rates};
use crate::geodesy::earth::GravityModel;
use crate::imu::ImuSample;
use nalgebra::Vector3;
use rand_chacha::ChaCha20Rng;

const GAUSS_NODES: [f64; 4] = [
    -0.861_136_311_594_052_6,
    -0.339_981_043_584_856_3,
    0.339_981_043_584_856_3,
    0.861_136_311_594_052_6,
];
const GAUSS_WEIGHTS: [f64; 4] = [
    0.347_854_845_137_453_8,
    0.652_145_154_862_546_1,
    0.652_145_154_862_546_1,
    0.347_854_845_137_453_8,
];

/// Exact ideal increments (Δθ, Δv) over [t0, t1].
pub fn ideal_increments(
    trajectory: &impl Trajectory,
    gravity: &GravityModel,
    t0: f64,
    t1: f64,
    scratch: &mut Vec<f64>,
) -> (Vector3<f64>, Vector3<f64>) {
    scratch.clear();
    scratch.push(t0);
    trajectory.breakpoints_between(t0, t1, scratch);
    scratch.push(t1);
    let mut dtheta = Vector3::zeros();
    let mut dv = Vector3::zeros();
    for w in scratch.windows(2) {
        let (a, b) = (w[0], w[1]);
        let half = 0.5 * (b - a);
        let mid = 0.5 * (a + b);
        for (x, wt) in GAUSS_NODES.iter().zip(GAUSS_WEIGHTS) {
            let (omega, f) = inertial_rates(&trajectory.kinematics(mid + half * x), gravity);
            dtheta += omega * (wt * half);
            dv += f * (wt * half);
        }
    }
    (dtheta, dv)
}

/// Number of samples at `rate_hz` from `start_s` (exclusive) to `end_s`.
pub fn sample_count(start_s: f64, end_s: f64, rate_hz: f64) -> u64 {
    ((end_s - start_s) * rate_hz + 1e-6).floor() as u64
}

/// Streams the samples of a trajectory from `start_s` (exclusive) to `end_s` at a fixed
/// rate: the first sample ends the first interval after `start_s`.
pub struct SampleGenerator<'a, T: Trajectory> {
    trajectory: &'a T,
    gravity: GravityModel,
    start_s: f64,
    dt_s: f64,
    next: u64,
    count: u64,
    errors: SensorErrors,
    rng: ChaCha20Rng,
    quantizer: Option<Quantizer>,
    drift: Option<(BiasDrift, ChaCha20Rng)>,
    scratch: Vec<f64>,
}

impl<'a, T: Trajectory> SampleGenerator<'a, T> {
    /// A generator; `quantizer` makes the increments multiples of its bits.
    #[allow(clippy::too_many_arguments)] // each is a distinct physical input
    pub fn new(
        trajectory: &'a T,
        gravity: GravityModel,
        start_s: f64,
        end_s: f64,
        rate_hz: f64,
        errors: SensorErrors,
        rng: ChaCha20Rng,
        quantizer: Option<Quantizer>,
    ) -> Self {
        let dt_s = 1.0 / rate_hz;
        SampleGenerator {
            trajectory,
            gravity,
            start_s,
            dt_s,
            next: 1,
            count: sample_count(start_s, end_s, rate_hz),
            errors,
            rng,
            quantizer,
            drift: None,
            scratch: Vec::with_capacity(8),
        }
    }

    /// Add a time-varying bias (instability and random walk) stepped with its own random
    /// numbers, before the quantisation.
    pub fn with_drift(mut self, drift: BiasDrift, rng: ChaCha20Rng) -> Self {
        self.drift = Some((drift, rng));
        self
    }

    /// Number of samples in total.
    pub fn len(&self) -> u64 {
        self.count
    }

    /// Whether there are no samples at all.
    pub fn is_empty(&self) -> bool {
        self.count == 0
    }

    /// Sample interval (s).
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }
}

impl<T: Trajectory> Iterator for SampleGenerator<'_, T> {
    type Item = ImuSample;

    fn next(&mut self) -> Option<ImuSample> {
        if self.next > self.count {
            return None;
        }
        let t0 = self.start_s + (self.next - 1) as f64 * self.dt_s;
        let t1 = self.start_s + self.next as f64 * self.dt_s;
        self.next += 1;
        let (dtheta, dv) =
            ideal_increments(self.trajectory, &self.gravity, t0, t1, &mut self.scratch);
        let (mut dtheta, mut dv) = self.errors.apply(&dtheta, &dv, t1 - t0, &mut self.rng);
        if let Some((drift, rng)) = &mut self.drift {
            let (gyro, accel) = drift.current();
            dtheta += gyro * (t1 - t0);
            dv += accel * (t1 - t0);
            drift.advance(t1 - t0, rng);
        }
        if let Some(q) = &mut self.quantizer {
            q.quantise(&mut dtheta, &mut dv);
        }
        Some(ImuSample {
            time_s: t1,
            delta_theta_rad: dtheta,
            delta_velocity_mps: dv,
            temperature_c: None,
        })
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = (self.count + 1 - self.next) as usize;
        (left, Some(left))
    }
}
