//! Units of inertial sensor specifications, in one place.
//!
//! Data sheets (and the seed's Table 4.1) give gyro errors in °/h and °/√h and
//! accelerometer errors in µg and µg/√Hz; the navigation works in rad/s and m/s².

use super::RAD_PER_DEG;

/// Standard gravity g₀ (m/s²), the "g" of µg in accelerometer specifications.
pub const STANDARD_GRAVITY_MPS2: f64 = 9.806_65;
/// m/s² per µg.
pub const MPS2_PER_UG: f64 = 1e-6 * STANDARD_GRAVITY_MPS2;
/// rad/s per °/h (gyro bias, Earth rate).
pub const RAD_S_PER_DEG_H: f64 = RAD_PER_DEG / 3600.0;
/// rad/√s per °/√h (gyro angle random walk).
pub const RAD_PER_SQRT_S_PER_DEG_PER_SQRT_H: f64 = RAD_PER_DEG / 60.0;
/// m/s^{3/2} per µg/√Hz (accelerometer white noise: velocity random walk).
pub const MPS_PER_SQRT_S_PER_UG_PER_SQRT_HZ: f64 = MPS2_PER_UG;
/// (rad/s)/√s per (°/h)/√h (gyro bias random walk).
pub const RAD_S_PER_SQRT_S_PER_DEG_H_PER_SQRT_H: f64 = RAD_S_PER_DEG_H / 60.0;
/// (m/s²)/√s per µg/√h (accelerometer bias random walk).
pub const MPS2_PER_SQRT_S_PER_UG_PER_SQRT_H: f64 = MPS2_PER_UG / 60.0;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_degree_per_hour_is_about_4_85e_minus_6_rad_per_second() {
        assert!((RAD_S_PER_DEG_H - 4.848_136_811e-6).abs() < 1e-15);
        // 0.0018 °/√h (seed Table 4.1) over one hour is 0.0018°.
        let over_an_hour = 0.0018 * RAD_PER_SQRT_S_PER_DEG_PER_SQRT_H * 3600f64.sqrt();
        assert!((over_an_hour - 0.0018 * RAD_PER_DEG).abs() < 1e-18);
        assert!((MPS2_PER_UG - 9.806_65e-6).abs() < 1e-20);
    }
}
