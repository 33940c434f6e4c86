//! The simulated IMU's errors (seed Table 4.1) and the quantisation of its output.
//!
//! What is modelled, per sensor triad (gyros: angle increments Δθ in rad; accelerometers:
//! velocity increments Δv in m/s; both in the body frame x forward, y right, z down):
//!
//! Δθ̃ = Δθ + diag(s_g)·Δθ + K_g·Δθ + (b_g + β_g(t))·Δt + n_g,
//! Δṽ = Δv + diag(s_a)·Δv + K_a·Δv + (b_a + β_a(t))·Δt + n_a,
//!
//! - `s`: scale-factor errors, drawn once per record (plus a fixed part);
//! - `K`: the cross-coupling of the triad (seed eq. (6.19): six degrees of freedom per
//!   triad), K = N − [φ×]: a misalignment of the whole triad by the small rotation φ
//!   (three angles about body x, y, z) and a non-orthogonality N, symmetric with zero
//!   diagonal, N_yz = ν_x/2, N_zx = ν_y/2, N_xy = ν_z/2, where ν_x is the deviation from
//!   90° of the angle between the y and z sensing axes (and so on cyclically). Row i of
//!   I + K is sensing axis i expressed in the body frame. Drawn once per record (1σ per
//!   angle, arc seconds) plus a fixed part;
//! - `b`: bias repeatability, constant over the record;
//! - `β(t)`: bias instability, per axis the sum of a first-order Gauss–Markov process
//!   (stationary 1σ and correlation time τ: β_{k+1} = e^{−Δt/τ} β_k + σ √(1 − e^{−2Δt/τ}) w_k,
//!   started in its stationary distribution) and a random walk (rate random walk for the
//!   gyros, °/h/√h; µg/√h for the accelerometers), started at zero; the value over each
//!   sample interval is the one at its start (see [`BiasDrift`]);
//! - `n`: white noise (angle random walk, velocity random walk), per sample.
//!
//! Every random part draws from its own seeded stream, so switching one effect on leaves
//! the others' realisations unchanged; with the new effects at zero the increments are
//! bit-identical to the model without them.

use crate::units::{Angle, RAD_PER_ARCSEC, RAD_PER_DEG};
use nalgebra::{Matrix3, Vector3};
use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

/// Standard gravity (m/s²), the unit of accelerometer specifications in g.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;

/// Sensor error specification. Random parts are drawn once per record (biases, scale
/// factors) or per sample (noise) from a seeded generator; the `*_fixed` parts are added
/// unchanged, to inject a known error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default)]
pub struct SensorModel {
    /// Gyro angle random walk (°/√h).
    pub gyro_arw_deg_per_sqrt_h: f64,
    /// Gyro bias repeatability, 1σ per axis (°/h).
    pub gyro_bias_sd_deg_h: f64,
    /// Gyro scale-factor error, 1σ per axis (ppm).
    pub gyro_scale_factor_sd_ppm: f64,
    /// Accelerometer noise density (µg/√Hz).
    pub accel_noise_ug_per_sqrt_hz: f64,
    /// Accelerometer bias, 1σ per axis (µg).
    pub accel_bias_sd_ug: f64,
    /// Accelerometer scale-factor error, 1σ per axis (ppm).
    pub accel_scale_factor_sd_ppm: f64,
    /// Gyro bias added to the drawn one (°/h, body x, y, z).
    pub gyro_bias_fixed_deg_h: [f64; 3],
    /// Gyro scale-factor error added to the drawn one (ppm).
    pub gyro_scale_factor_fixed_ppm: [f64; 3],
    /// Accelerometer bias added to the drawn one (µg).
    pub accel_bias_fixed_ug: [f64; 3],
    /// Accelerometer scale-factor error added to the drawn one (ppm).
    pub accel_scale_factor_fixed_ppm: [f64; 3],
    /// Gyro bias instability: stationary 1σ of the Gauss–Markov part, per axis (°/h).
    #[serde(skip_serializing_if = "is_zero")]
    pub gyro_bias_instability_deg_h: f64,
    /// Correlation time of the gyro bias instability (s).
    #[serde(skip_serializing_if = "is_zero")]
    pub gyro_bias_correlation_s: f64,
    /// Gyro bias random walk (rate random walk), per axis (°/h/√h).
    #[serde(skip_serializing_if = "is_zero")]
    pub gyro_bias_random_walk_deg_h_per_sqrt_h: f64,
    /// Accelerometer bias instability: stationary 1σ of the Gauss–Markov part (µg).
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_bias_instability_ug: f64,
    /// Correlation time of the accelerometer bias instability (s).
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_bias_correlation_s: f64,
    /// Accelerometer bias random walk, per axis (µg/√h).
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_bias_random_walk_ug_per_sqrt_h: f64,
    /// Misalignment of the gyro triad: 1σ of each of its three rotation angles (″).
    #[serde(skip_serializing_if = "is_zero")]
    pub gyro_misalignment_sd_arcsec: f64,
    /// Gyro triad rotation about body x, y, z added to the drawn one (″).
    #[serde(skip_serializing_if = "is_zero3")]
    pub gyro_misalignment_fixed_arcsec: [f64; 3],
    /// Non-orthogonality of the gyro triad: 1σ of each axis pair's deviation from 90° (″).
    #[serde(skip_serializing_if = "is_zero")]
    pub gyro_non_orthogonality_sd_arcsec: f64,
    /// Deviation from 90° of the gyro axis pairs yz, zx, xy added to the drawn one (″).
    #[serde(skip_serializing_if = "is_zero3")]
    pub gyro_non_orthogonality_fixed_arcsec: [f64; 3],
    /// Misalignment of the accelerometer triad: 1σ of each rotation angle (″).
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_misalignment_sd_arcsec: f64,
    /// Accelerometer triad rotation about body x, y, z added to the drawn one (″).
    #[serde(skip_serializing_if = "is_zero3")]
    pub accel_misalignment_fixed_arcsec: [f64; 3],
    /// Non-orthogonality of the accelerometer triad: 1σ per axis pair (″).
    #[serde(skip_serializing_if = "is_zero")]
    pub accel_non_orthogonality_sd_arcsec: f64,
    /// Deviation from 90° of the accelerometer axis pairs yz, zx, xy added (″).
    #[serde(skip_serializing_if = "is_zero3")]
    pub accel_non_orthogonality_fixed_arcsec: [f64; 3],
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

fn is_zero3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| *x == 0.0)
}

impl Default for SensorModel {
    fn default() -> Self {
        SensorModel::ideal()
    }
}

impl SensorModel {
    /// An error-free sensor.
    pub fn ideal() -> Self {
        SensorModel {
            gyro_arw_deg_per_sqrt_h: 0.0,
            gyro_bias_sd_deg_h: 0.0,
            gyro_scale_factor_sd_ppm: 0.0,
            accel_noise_ug_per_sqrt_hz: 0.0,
            accel_bias_sd_ug: 0.0,
            accel_scale_factor_sd_ppm: 0.0,
            gyro_bias_fixed_deg_h: [0.0; 3],
            gyro_scale_factor_fixed_ppm: [0.0; 3],
            accel_bias_fixed_ug: [0.0; 3],
            accel_scale_factor_fixed_ppm: [0.0; 3],
            gyro_bias_instability_deg_h: 0.0,
            gyro_bias_correlation_s: 0.0,
            gyro_bias_random_walk_deg_h_per_sqrt_h: 0.0,
            accel_bias_instability_ug: 0.0,
            accel_bias_correlation_s: 0.0,
            accel_bias_random_walk_ug_per_sqrt_h: 0.0,
            gyro_misalignment_sd_arcsec: 0.0,
            gyro_misalignment_fixed_arcsec: [0.0; 3],
            gyro_non_orthogonality_sd_arcsec: 0.0,
            gyro_non_orthogonality_fixed_arcsec: [0.0; 3],
            accel_misalignment_sd_arcsec: 0.0,
            accel_misalignment_fixed_arcsec: [0.0; 3],
            accel_non_orthogonality_sd_arcsec: 0.0,
            accel_non_orthogonality_fixed_arcsec: [0.0; 3],
        }
    }

    /// The seed's iMAR IMU (Table 4.1: Honeywell GG1320 gyros, QA2000 accelerometers).
    pub fn seed_table_4_1() -> Self {
        SensorModel {
            gyro_arw_deg_per_sqrt_h: 0.0018,
            gyro_bias_sd_deg_h: 0.002,
            gyro_scale_factor_sd_ppm: 10.0,
            accel_noise_ug_per_sqrt_hz: 8.0,
            accel_bias_sd_ug: 15.0,
            accel_scale_factor_sd_ppm: 70.0,
            ..SensorModel::ideal()
        }
    }

    /// The seed's IMU as it behaves in the field: Table 4.1 plus what the table does not
    /// list but every such unit has. The table gives no instability figures; these are
    /// chosen at its repeatability level: gyro bias instability 0.002 °/h with a 300 s
    /// correlation time and a rate random walk of 0.001 °/h/√h; accelerometer bias
    /// instability 10 µg (300 s) and a random walk of 5 µg/√h; a residual misalignment and
    /// non-orthogonality of 3″ (1σ per angle) of both triads after calibration.
    pub fn field() -> Self {
        SensorModel {
            gyro_bias_instability_deg_h: 0.002,
            gyro_bias_correlation_s: 300.0,
            gyro_bias_random_walk_deg_h_per_sqrt_h: 0.001,
            accel_bias_instability_ug: 10.0,
            accel_bias_correlation_s: 300.0,
            accel_bias_random_walk_ug_per_sqrt_h: 5.0,
            gyro_misalignment_sd_arcsec: 3.0,
            gyro_non_orthogonality_sd_arcsec: 3.0,
            accel_misalignment_sd_arcsec: 3.0,
            accel_non_orthogonality_sd_arcsec: 3.0,
            ..SensorModel::seed_table_4_1()
        }
    }

    /// Check that every figure is finite and not negative, and that an instability has a
    /// correlation time.
    pub fn validate(&self) -> Result<(), (&'static str, f64)> {
        let scalars = [
            ("gyro_arw_deg_per_sqrt_h", self.gyro_arw_deg_per_sqrt_h),
            ("gyro_bias_sd_deg_h", self.gyro_bias_sd_deg_h),
            ("gyro_scale_factor_sd_ppm", self.gyro_scale_factor_sd_ppm),
            (
                "accel_noise_ug_per_sqrt_hz",
                self.accel_noise_ug_per_sqrt_hz,
            ),
            ("accel_bias_sd_ug", self.accel_bias_sd_ug),
            ("accel_scale_factor_sd_ppm", self.accel_scale_factor_sd_ppm),
            (
                "gyro_bias_instability_deg_h",
                self.gyro_bias_instability_deg_h,
            ),
            ("gyro_bias_correlation_s", self.gyro_bias_correlation_s),
            (
                "gyro_bias_random_walk_deg_h_per_sqrt_h",
                self.gyro_bias_random_walk_deg_h_per_sqrt_h,
            ),
            ("accel_bias_instability_ug", self.accel_bias_instability_ug),
            ("accel_bias_correlation_s", self.accel_bias_correlation_s),
            (
                "accel_bias_random_walk_ug_per_sqrt_h",
                self.accel_bias_random_walk_ug_per_sqrt_h,
            ),
            (
                "gyro_misalignment_sd_arcsec",
                self.gyro_misalignment_sd_arcsec,
            ),
            (
                "gyro_non_orthogonality_sd_arcsec",
                self.gyro_non_orthogonality_sd_arcsec,
            ),
            (
                "accel_misalignment_sd_arcsec",
                self.accel_misalignment_sd_arcsec,
            ),
            (
                "accel_non_orthogonality_sd_arcsec",
                self.accel_non_orthogonality_sd_arcsec,
            ),
        ];
        for (name, v) in scalars {
            if !(v.is_finite() && v >= 0.0) {
                return Err((name, v));
            }
        }
        let fixed = [
            ("gyro_bias_fixed_deg_h", self.gyro_bias_fixed_deg_h),
            (
                "gyro_scale_factor_fixed_ppm",
                self.gyro_scale_factor_fixed_ppm,
            ),
            ("accel_bias_fixed_ug", self.accel_bias_fixed_ug),
            (
                "accel_scale_factor_fixed_ppm",
                self.accel_scale_factor_fixed_ppm,
            ),
            (
                "gyro_misalignment_fixed_arcsec",
                self.gyro_misalignment_fixed_arcsec,
            ),
            (
                "gyro_non_orthogonality_fixed_arcsec",
                self.gyro_non_orthogonality_fixed_arcsec,
            ),
            (
                "accel_misalignment_fixed_arcsec",
                self.accel_misalignment_fixed_arcsec,
            ),
            (
                "accel_non_orthogonality_fixed_arcsec",
                self.accel_non_orthogonality_fixed_arcsec,
            ),
        ];
        for (name, v) in fixed {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return Err((name, *x));
            }
        }
        if self.gyro_bias_instability_deg_h > 0.0 && self.gyro_bias_correlation_s <= 0.0 {
            return Err(("gyro_bias_correlation_s", self.gyro_bias_correlation_s));
        }
        if self.accel_bias_instability_ug > 0.0 && self.accel_bias_correlation_s <= 0.0 {
            return Err(("accel_bias_correlation_s", self.accel_bias_correlation_s));
        }
        Ok(())
    }

    /// The bias instability and random walk of this model, in SI units; `None` when both
    /// triads have neither.
    pub fn drift_spec(&self) -> Option<DriftSpec> {
        let deg_h = Angle::from_deg(1.0).rad() / 3600.0;
        let ug = 1e-6 * STANDARD_GRAVITY_MPS2;
        let spec = DriftSpec {
            gyro: ProcessSpec {
                instability: self.gyro_bias_instability_deg_h * deg_h,
                correlation_s: self.gyro_bias_correlation_s,
                // °/h/√h → rad/s/√s: one √h is 60 √s.
                random_walk: self.gyro_bias_random_walk_deg_h_per_sqrt_h * deg_h / 60.0,
            },
            accel: ProcessSpec {
                instability: self.accel_bias_instability_ug * ug,
                correlation_s: self.accel_bias_correlation_s,
                random_walk: self.accel_bias_random_walk_ug_per_sqrt_h * ug / 60.0,
            },
        };
        (spec.gyro.is_active() || spec.accel.is_active()).then_some(spec)
    }

    /// Gyro white noise as angle random walk (rad/√s).
    pub fn gyro_arw_rad_per_sqrt_s(&self) -> f64 {
        self.gyro_arw_deg_per_sqrt_h * RAD_PER_DEG / 60.0
    }

    /// Accelerometer white noise as velocity random walk (m/s/√s).
    pub fn accel_vrw_mps_per_sqrt_s(&self) -> f64 {
        self.accel_noise_ug_per_sqrt_hz * 1e-6 * STANDARD_GRAVITY_MPS2
    }

    /// Draw the constant errors of one record.
    pub fn draw(&self, rng: &mut impl Rng) -> SensorErrors {
        let mut normal3 = |sd: f64| {
            Vector3::new(
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
            )
        };
        let deg_h = Angle::from_deg(1.0).rad() / 3600.0;
        let ug = 1e-6 * STANDARD_GRAVITY_MPS2;
        let gyro_bias = normal3(self.gyro_bias_sd_deg_h * deg_h)
            + Vector3::from(self.gyro_bias_fixed_deg_h) * deg_h;
        let gyro_sf = normal3(self.gyro_scale_factor_sd_ppm * 1e-6)
            + Vector3::from(self.gyro_scale_factor_fixed_ppm) * 1e-6;
        let accel_bias =
            normal3(self.accel_bias_sd_ug * ug) + Vector3::from(self.accel_bias_fixed_ug) * ug;
        let accel_sf = normal3(self.accel_scale_factor_sd_ppm * 1e-6)
            + Vector3::from(self.accel_scale_factor_fixed_ppm) * 1e-6;
        // Drawn after the errors above (and only when asked for), so records without
        // cross-coupling keep their realisations.
        let mut angles3 = |sd: f64, fixed: [f64; 3]| {
            let drawn = if sd > 0.0 {
                normal3(sd * RAD_PER_ARCSEC)
            } else {
                Vector3::zeros()
            };
            drawn + Vector3::from(fixed) * RAD_PER_ARCSEC
        };
        let gyro_misalignment = angles3(
            self.gyro_misalignment_sd_arcsec,
            self.gyro_misalignment_fixed_arcsec,
        );
        let gyro_non_orthogonality = angles3(
            self.gyro_non_orthogonality_sd_arcsec,
            self.gyro_non_orthogonality_fixed_arcsec,
        );
        let accel_misalignment = angles3(
            self.accel_misalignment_sd_arcsec,
            self.accel_misalignment_fixed_arcsec,
        );
        let accel_non_orthogonality = angles3(
            self.accel_non_orthogonality_sd_arcsec,
            self.accel_non_orthogonality_fixed_arcsec,
        );
        SensorErrors {
            gyro_bias_rad_s: gyro_bias,
            gyro_scale_factor: gyro_sf,
            accel_bias_mps2: accel_bias,
            accel_scale_factor: accel_sf,
            gyro_arw_rad_per_sqrt_s: self.gyro_arw_rad_per_sqrt_s(),
            accel_vrw_mps_per_sqrt_s: self.accel_vrw_mps_per_sqrt_s(),
            gyro_misalignment_rad: gyro_misalignment,
            gyro_non_orthogonality_rad: gyro_non_orthogonality,
            accel_misalignment_rad: accel_misalignment,
            accel_non_orthogonality_rad: accel_non_orthogonality,
            gyro_cross_coupling: cross_coupling(&gyro_misalignment, &gyro_non_orthogonality),
            accel_cross_coupling: cross_coupling(&accel_misalignment, &accel_non_orthogonality),
        }
    }
}

/// The cross-coupling K = N − [φ×] of a triad rotated by the small angles `phi` (rad,
/// about body x, y, z) whose axis pairs yz, zx, xy deviate from 90° by `nu` (rad).
pub fn cross_coupling(phi: &Vector3<f64>, nu: &Vector3<f64>) -> Matrix3<f64> {
    let n = Matrix3::new(
        0.0,
        0.5 * nu.z,
        0.5 * nu.y,
        0.5 * nu.z,
        0.0,
        0.5 * nu.x,
        0.5 * nu.y,
        0.5 * nu.x,
        0.0,
    );
    n - phi.cross_matrix()
}

/// One triad's bias instability and random walk (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProcessSpec {
    /// Stationary 1σ of the Gauss–Markov part (rad/s or m/s²).
    pub instability: f64,
    /// Its correlation time (s).
    pub correlation_s: f64,
    /// Random-walk density (rad/s/√s or m/s²/√s).
    pub random_walk: f64,
}

impl ProcessSpec {
    fn is_active(&self) -> bool {
        self.instability > 0.0 || self.random_walk > 0.0
    }
}

/// Bias instability and random walk of both triads.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriftSpec {
    /// Gyros (rad/s).
    pub gyro: ProcessSpec,
    /// Accelerometers (m/s²).
    pub accel: ProcessSpec,
}

/// The time-varying part of the biases, β(t) of the module docs: a first-order
/// Gauss–Markov process plus a random walk per axis, stepped once per sample.
#[derive(Clone, Debug)]
pub struct BiasDrift {
    spec: DriftSpec,
    gyro_gm: Vector3<f64>,
    gyro_rw: Vector3<f64>,
    accel_gm: Vector3<f64>,
    accel_rw: Vector3<f64>,
}

impl BiasDrift {
    /// Start the processes: the Gauss–Markov parts in their stationary distribution, the
    /// random walks at zero.
    pub fn new(spec: DriftSpec, rng: &mut impl Rng) -> Self {
        let mut normal3 = |sd: f64| {
            Vector3::new(
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
            )
        };
        BiasDrift {
            gyro_gm: normal3(spec.gyro.instability),
            accel_gm: normal3(spec.accel.instability),
            gyro_rw: Vector3::zeros(),
            accel_rw: Vector3::zeros(),
            spec,
        }
    }

    /// The current gyro (rad/s) and accelerometer (m/s²) bias drift.
    pub fn current(&self) -> (Vector3<f64>, Vector3<f64>) {
        (self.gyro_gm + self.gyro_rw, self.accel_gm + self.accel_rw)
    }

    /// Step both processes over `dt_s` (exact discretisation).
    pub fn advance(&mut self, dt_s: f64, rng: &mut impl Rng) {
        let mut step = |gm: &mut Vector3<f64>, rw: &mut Vector3<f64>, p: &ProcessSpec| {
            if p.instability > 0.0 {
                let phi = (-dt_s / p.correlation_s).exp();
                let q = p.instability * (1.0 - phi * phi).sqrt();
                for i in 0..3 {
                    gm[i] = phi * gm[i] + q * rng.sample::<f64, _>(StandardNormal);
                }
            }
            if p.random_walk > 0.0 {
                let q = p.random_walk * dt_s.sqrt();
                for i in 0..3 {
                    rw[i] += q * rng.sample::<f64, _>(StandardNormal);
                }
            }
        };
        step(&mut self.gyro_gm, &mut self.gyro_rw, &self.spec.gyro);
        step(&mut self.accel_gm, &mut self.accel_rw, &self.spec.accel);
    }
}

/// The errors of one simulated record, in SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorErrors {
    /// Gyro bias (rad/s, body).
    pub gyro_bias_rad_s: Vector3<f64>,
    /// Gyro scale-factor error (dimensionless; 1e-6 = 1 ppm).
    pub gyro_scale_factor: Vector3<f64>,
    /// Accelerometer bias (m/s², body).
    pub accel_bias_mps2: Vector3<f64>,
    /// Accelerometer scale-factor error (dimensionless).
    pub accel_scale_factor: Vector3<f64>,
    /// Gyro white noise (rad/√s).
    pub gyro_arw_rad_per_sqrt_s: f64,
    /// Accelerometer white noise (m/s/√s).
    pub accel_vrw_mps_per_sqrt_s: f64,
    /// Rotation of the gyro triad about body x, y, z (rad).
    pub gyro_misalignment_rad: Vector3<f64>,
    /// Deviation from 90° of the gyro axis pairs yz, zx, xy (rad).
    pub gyro_non_orthogonality_rad: Vector3<f64>,
    /// Rotation of the accelerometer triad (rad).
    pub accel_misalignment_rad: Vector3<f64>,
    /// Deviation from 90° of the accelerometer axis pairs (rad).
    pub accel_non_orthogonality_rad: Vector3<f64>,
    /// The gyros' cross-coupling K_g (see [`cross_coupling`]).
    pub gyro_cross_coupling: Matrix3<f64>,
    /// The accelerometers' cross-coupling K_a.
    pub accel_cross_coupling: Matrix3<f64>,
}

impl SensorErrors {
    /// Corrupt ideal increments over an interval of `dt_s`.
    pub fn apply(
        &self,
        dtheta: &Vector3<f64>,
        dv: &Vector3<f64>,
        dt_s: f64,
        rng: &mut impl Rng,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let mut noise3 = |sd: f64| {
            if sd == 0.0 {
                return Vector3::zeros();
            }
            Vector3::new(
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
                sd * rng.sample::<f64, _>(StandardNormal),
            )
        };
        let sq = dt_s.sqrt();
        // Summed in the order of the model without cross-coupling, which is skipped when
        // zero, so that such records stay bit-identical.
        let mut dth = dtheta + dtheta.component_mul(&self.gyro_scale_factor);
        if self.gyro_cross_coupling != Matrix3::zeros() {
            dth += self.gyro_cross_coupling * dtheta;
        }
        let dth = dth + self.gyro_bias_rad_s * dt_s + noise3(self.gyro_arw_rad_per_sqrt_s * sq);
        let mut dvel = dv + dv.component_mul(&self.accel_scale_factor);
        if self.accel_cross_coupling != Matrix3::zeros() {
            dvel += self.accel_cross_coupling * dv;
        }
        let dvel = dvel + self.accel_bias_mps2 * dt_s + noise3(self.accel_vrw_mps_per_sqrt_s * sq);
        (dth, dvel)
    }

    /// The same errors in the units of the specification, for the truth file.
    pub fn report(&self) -> SensorErrorsReport {
        let deg_h = Angle::from_deg(1.0).rad() / 3600.0;
        let ug = 1e-6 * STANDARD_GRAVITY_MPS2;
        SensorErrorsReport {
            gyro_bias_deg_h: (self.gyro_bias_rad_s / deg_h).into(),
            gyro_scale_factor_ppm: (self.gyro_scale_factor * 1e6).into(),
            accel_bias_ug: (self.accel_bias_mps2 / ug).into(),
            accel_scale_factor_ppm: (self.accel_scale_factor * 1e6).into(),
            gyro_misalignment_arcsec: (self.gyro_misalignment_rad / RAD_PER_ARCSEC).into(),
            gyro_non_orthogonality_arcsec: (self.gyro_non_orthogonality_rad / RAD_PER_ARCSEC)
                .into(),
            accel_misalignment_arcsec: (self.accel_misalignment_rad / RAD_PER_ARCSEC).into(),
            accel_non_orthogonality_arcsec: (self.accel_non_orthogonality_rad / RAD_PER_ARCSEC)
                .into(),
        }
    }
}

/// Drawn sensor errors as written to the truth file.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct SensorErrorsReport {
    /// Gyro biases x, y, z (°/h).
    pub gyro_bias_deg_h: [f64; 3],
    /// Gyro scale-factor errors (ppm).
    pub gyro_scale_factor_ppm: [f64; 3],
    /// Accelerometer biases (µg).
    pub accel_bias_ug: [f64; 3],
    /// Accelerometer scale-factor errors (ppm).
    pub accel_scale_factor_ppm: [f64; 3],
    /// Rotation of the gyro triad about body x, y, z (″); absent when zero.
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub gyro_misalignment_arcsec: [f64; 3],
    /// Deviation from 90° of the gyro axis pairs yz, zx, xy (″).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub gyro_non_orthogonality_arcsec: [f64; 3],
    /// Rotation of the accelerometer triad (″).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub accel_misalignment_arcsec: [f64; 3],
    /// Deviation from 90° of the accelerometer axis pairs (″).
    #[serde(default, skip_serializing_if = "is_zero3")]
    pub accel_non_orthogonality_arcsec: [f64; 3],
}

/// Quantises increments to integer multiples of a least significant bit, carrying the
/// residual from sample to sample so that the *sums* of increments stay within half a bit
/// of the unquantised sums (a recorder that rounded each sample independently would add
/// a random walk of quantisation noise).
#[derive(Clone, Debug)]
pub struct Quantizer {
    lsb_rad: f64,
    lsb_mps: f64,
    residual_theta: Vector3<f64>,
    residual_v: Vector3<f64>,
}

impl Quantizer {
    /// Bits of `lsb_rad` (angle) and `lsb_mps` (velocity).
    pub fn new(lsb_rad: f64, lsb_mps: f64) -> Self {
        Quantizer {
            lsb_rad,
            lsb_mps,
            residual_theta: Vector3::zeros(),
            residual_v: Vector3::zeros(),
        }
    }

    /// Quantise one sample's increments; returns integer counts.
    pub fn counts(&mut self, dtheta: &Vector3<f64>, dv: &Vector3<f64>) -> ([i64; 3], [i64; 3]) {
        let mut t = [0i64; 3];
        let mut v = [0i64; 3];
        for i in 0..3 {
            let want = dtheta[i] + self.residual_theta[i];
            let c = (want / self.lsb_rad).round();
            self.residual_theta[i] = want - c * self.lsb_rad;
            t[i] = c as i64;
            let want = dv[i] + self.residual_v[i];
            let c = (want / self.lsb_mps).round();
            self.residual_v[i] = want - c * self.lsb_mps;
            v[i] = c as i64;
        }
        (t, v)
    }

    /// Quantise in place: the increments become exact multiples of the bits.
    pub fn quantise(&mut self, dtheta: &mut Vector3<f64>, dv: &mut Vector3<f64>) {
        let (t, v) = self.counts(dtheta, dv);
        for i in 0..3 {
            dtheta[i] = t[i] as f64 * self.lsb_rad;
            dv[i] = v[i] as f64 * self.lsb_mps;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn carried_quantisation_keeps_sums_within_half_a_bit() {
        let mut q = Quantizer::new(1e-9, 1e-8);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (mut sum_in, mut sum_out) = (Vector3::zeros(), Vector3::zeros());
        for _ in 0..100_000 {
            let x = Vector3::new(rng.sample::<f64, _>(StandardNormal), 0.3, -0.7) * 3.3e-7;
            let mut a = x;
            let mut b = x;
            q.quantise(&mut a, &mut b);
            sum_in += x;
            sum_out += a;
        }
        assert!((sum_in - sum_out).amax() <= 0.5e-9 * (1.0 + 1e-6));
    }

    #[test]
    fn noise_has_the_specified_random_walk() {
        let model = SensorModel::seed_table_4_1();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let errors = SensorErrors {
            gyro_bias_rad_s: Vector3::zeros(),
            gyro_scale_factor: Vector3::zeros(),
            accel_bias_mps2: Vector3::zeros(),
            accel_scale_factor: Vector3::zeros(),
            ..model.draw(&mut rng)
        };
        let dt = 0.01;
        let n = 200_000;
        let mut sum_sq = 0.0;
        for _ in 0..n {
            let (d, _) = errors.apply(&Vector3::zeros(), &Vector3::zeros(), dt, &mut rng);
            sum_sq += d.norm_squared();
        }
        let arw = (sum_sq / (3.0 * n as f64 * dt)).sqrt();
        let expected = 0.0018 * RAD_PER_DEG / 60.0;
        assert!((arw / expected - 1.0).abs() < 0.01, "{arw} {expected}");
    }

    fn drift_only(gyro: ProcessSpec) -> DriftSpec {
        DriftSpec {
            gyro,
            accel: ProcessSpec {
                instability: 0.0,
                correlation_s: 0.0,
                random_walk: 0.0,
            },
        }
    }

    #[test]
    fn gauss_markov_bias_has_its_variance_and_correlation_time() {
        let (sd, tau, dt) = (1e-6, 20.0, 0.5);
        let spec = drift_only(ProcessSpec {
            instability: sd,
            correlation_s: tau,
            random_walk: 0.0,
        });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut drift = BiasDrift::new(spec, &mut rng);
        let lag = (tau / dt) as usize;
        let n = 400_000;
        let mut x = Vec::with_capacity(n);
        for _ in 0..n {
            x.push(drift.current().0);
            drift.advance(dt, &mut rng);
        }
        for axis in 0..3 {
            let v: Vec<f64> = x.iter().map(|b| b[axis]).collect();
            let var = v.iter().map(|b| b * b).sum::<f64>() / n as f64;
            let cov = v.windows(lag + 1).map(|w| w[0] * w[lag]).sum::<f64>() / (n - lag) as f64;
            // 10 000 correlation times: the variance is known to about 1.5 %.
            assert!(
                (var.sqrt() / sd - 1.0).abs() < 0.05,
                "axis {axis}: {}",
                var.sqrt()
            );
            let rho = cov / var;
            assert!(
                (rho - (-1.0f64).exp()).abs() < 0.03,
                "axis {axis}: ρ(τ) = {rho}"
            );
        }
    }

    #[test]
    fn bias_random_walk_grows_with_the_square_root_of_time() {
        let (q, dt) = (2e-8, 0.1);
        let spec = drift_only(ProcessSpec {
            instability: 0.0,
            correlation_s: 0.0,
            random_walk: q,
        });
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(6);
        let mut drift = BiasDrift::new(spec, &mut rng);
        assert_eq!(drift.current().0, Vector3::zeros());
        // Increments over 10 s are independent with variance q²·10 s.
        let (span, spans) = (100, 5_000);
        let mut sum_sq = 0.0;
        let mut last = drift.current().0;
        for _ in 0..spans {
            for _ in 0..span {
                drift.advance(dt, &mut rng);
            }
            let now = drift.current().0;
            sum_sq += (now - last).norm_squared();
            last = now;
        }
        let density = (sum_sq / (3.0 * spans as f64 * span as f64 * dt)).sqrt();
        assert!((density / q - 1.0).abs() < 0.03, "{density} vs {q}");
    }

    #[test]
    fn cross_coupling_is_a_small_rotation_plus_non_orthogonal_axes() {
        let phi = Vector3::new(2e-5, -1e-5, 3e-5);
        let k = cross_coupling(&phi, &Vector3::zeros());
        // Rows of I + K are the sensing axes: the body axes rotated by φ.
        let r = nalgebra::Rotation3::from_scaled_axis(phi).into_inner();
        assert!((Matrix3::identity() + k - r.transpose()).amax() < 1e-9);
        let nu = Vector3::new(4e-5, -2e-5, 1e-5);
        let m = Matrix3::identity() + cross_coupling(&Vector3::zeros(), &nu);
        let angle = |i: usize, j: usize| {
            let (a, b) = (m.row(i).transpose(), m.row(j).transpose());
            (a.dot(&b) / (a.norm() * b.norm())).acos()
        };
        let right = std::f64::consts::FRAC_PI_2;
        assert!((right - angle(1, 2) - nu.x).abs() < 1e-9);
        assert!((right - angle(2, 0) - nu.y).abs() < 1e-9);
        assert!((right - angle(0, 1) - nu.z).abs() < 1e-9);
    }

    #[test]
    fn drawn_misalignment_has_the_configured_spread_and_reaches_the_increments() {
        let model = SensorModel {
            gyro_misalignment_sd_arcsec: 3.0,
            accel_non_orthogonality_sd_arcsec: 5.0,
            accel_misalignment_fixed_arcsec: [0.0, 0.0, 10.0],
            ..SensorModel::ideal()
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let draws: Vec<SensorErrors> = (0..400).map(|_| model.draw(&mut rng)).collect();
        let sd = |f: &dyn Fn(&SensorErrors) -> Vector3<f64>| {
            let n = 3.0 * draws.len() as f64;
            (draws.iter().map(|e| f(e).norm_squared()).sum::<f64>() / n).sqrt() / RAD_PER_ARCSEC
        };
        assert!((sd(&|e| e.gyro_misalignment_rad) / 3.0 - 1.0).abs() < 0.1);
        assert!((sd(&|e| e.accel_non_orthogonality_rad) / 5.0 - 1.0).abs() < 0.1);
        assert_eq!(sd(&|e| e.gyro_non_orthogonality_rad), 0.0);
        let e = draws[0];
        assert_eq!(e.report().accel_misalignment_arcsec, [0.0, 0.0, 10.0]);
        // A rotation about body x is sensed on y and z through K_g; gravity along z leaks
        // into x and y through K_a.
        let dth = Vector3::new(1e-3, 0.0, 0.0);
        let dv = Vector3::new(0.0, 0.0, -0.098);
        let (mth, mv) = e.apply(&dth, &dv, 0.01, &mut rng);
        assert!((mth - (dth + e.gyro_cross_coupling * dth)).amax() < 1e-18);
        assert!((mv - (dv + e.accel_cross_coupling * dv)).amax() < 1e-17);
        let leak = mv.x / 0.098;
        let expected = -(0.5 * e.accel_non_orthogonality_rad.y + 0.0);
        assert!((leak - expected).abs() < 1e-12, "{leak} {expected}");
        assert!((mv.y / 0.098 - (-0.5 * e.accel_non_orthogonality_rad.x + 0.0)).abs() < 1e-12);
    }

    #[test]
    fn the_field_model_is_valid_and_bad_figures_are_refused() {
        assert_eq!(SensorModel::field().validate(), Ok(()));
        assert!(SensorModel::field().drift_spec().is_some());
        assert!(SensorModel::seed_table_4_1().drift_spec().is_none());
        let bad = SensorModel {
            gyro_bias_instability_deg_h: 0.01,
            ..SensorModel::ideal()
        };
        assert_eq!(bad.validate(), Err(("gyro_bias_correlation_s", 0.0)));
        let bad = SensorModel {
            accel_misalignment_sd_arcsec: f64::NAN,
            ..SensorModel::ideal()
        };
        assert!(bad.validate().is_err());
    }
}
