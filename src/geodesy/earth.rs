//! The Earth model of the navigation: the GRS80 ellipsoid, its radii of curvature, normal
//! gravity with height, the Earth rate and the transport rate (seed ch. 3.2, 3.5).
//!
//! Frames: `e` is Earth-centred Earth-fixed (x to Greenwich on the equator, z to the
//! north pole); `n` is the local-level north–east–down frame at a point (seed Fig. 3.2).
//! Latitude and longitude are ellipsoidal (geodetic), in radians; heights are ellipsoidal,
//! in metres.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// GRS80 semi-major axis a (m), seed ch. 3.2.
pub const GRS80_A_M: f64 = 6_378_137.0;
/// GRS80 flattening f (3.32).
pub const GRS80_F: f64 = 1.0 / 298.257_222_101;
/// GRS80 first eccentricity squared E² = 2f − f² (3.34).
pub const GRS80_E2: f64 = GRS80_F * (2.0 - GRS80_F);
/// GRS80 geocentric gravitational constant GM (m³/s²).
pub const GRS80_GM_M3_S2: f64 = 3.986_005e14;
/// GRS80 angular velocity of the Earth ω_e (rad/s), about 15.04 °/h.
pub const EARTH_RATE_RAD_S: f64 = 7.292_115e-5;
/// GRS80 normal gravity on the equator γ_a (m/s²).
pub const GRS80_GAMMA_EQUATOR_MPS2: f64 = 9.780_326_771_5;
/// GRS80 normal gravity at the poles γ_b (m/s²).
pub const GRS80_GAMMA_POLE_MPS2: f64 = 9.832_186_368_5;
/// GRS80 semi-minor axis b = a(1 − f) (m).
pub const GRS80_B_M: f64 = GRS80_A_M * (1.0 - GRS80_F);
/// GRS80 m = ω²a²b/GM, used by the free-air reduction.
pub const GRS80_M: f64 =
    EARTH_RATE_RAD_S * EARTH_RATE_RAD_S * GRS80_A_M * GRS80_A_M * GRS80_B_M / GRS80_GM_M3_S2;

/// A geodetic position on GRS80.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Geodetic {
    /// Ellipsoidal latitude φ (rad), positive north.
    pub lat_rad: f64,
    /// Ellipsoidal longitude λ (rad), positive east.
    pub lon_rad: f64,
    /// Ellipsoidal height h (m).
    pub height_m: f64,
}

/// Meridian radius of curvature M (3.35), in metres.
pub fn meridian_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    let w2 = 1.0 - GRS80_E2 * s * s;
    GRS80_A_M * (1.0 - GRS80_E2) / (w2 * w2.sqrt())
}

/// Prime-vertical radius of curvature N (3.33), in metres.
pub fn prime_vertical_radius_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    GRS80_A_M / (1.0 - GRS80_E2 * s * s).sqrt()
}

/// dM/dφ (m/rad), needed by the simulator to differentiate velocities exactly.
pub fn meridian_radius_derivative_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    let w2 = 1.0 - GRS80_E2 * s * s;
    3.0 * GRS80_A_M * (1.0 - GRS80_E2) * GRS80_E2 * s * lat_rad.cos() / (w2 * w2 * w2.sqrt())
}

/// dN/dφ (m/rad).
pub fn prime_vertical_radius_derivative_m(lat_rad: f64) -> f64 {
    let s = lat_rad.sin();
    let w2 = 1.0 - GRS80_E2 * s * s;
    GRS80_A_M * GRS80_E2 * s * lat_rad.cos() / (w2 * w2.sqrt())
}

/// Earth rate in the n frame, ω_ie^n = ω_e (cos φ, 0, −sin φ) (3.39), rad/s.
pub fn earth_rate_n(lat_rad: f64) -> Vector3<f64> {
    Vector3::new(
        EARTH_RATE_RAD_S * lat_rad.cos(),
        0.0,
        -EARTH_RATE_RAD_S * lat_rad.sin(),
    )
}

/// Transport rate ω_en^n of the n frame over the ellipsoid (rad/s) for a velocity
/// `v_n` = (v_N, v_E, v_D) in m/s: (v_E/(N+h), −v_N/(M+h), −v_E tan φ/(N+h)).
pub fn transport_rate_n(position: &Geodetic, v_n: &Vector3<f64>) -> Vector3<f64> {
    let rm = meridian_radius_m(position.lat_rad) + position.height_m;
    let rn = prime_vertical_radius_m(position.lat_rad) + position.height_m;
    Vector3::new(
        v_n.y / rn,
        -v_n.x / rm,
        -v_n.y * position.lat_rad.tan() / rn,
    )
}

/// Normal gravity on the ellipsoid by Somigliana's closed formula (m/s²).
pub fn somigliana_gravity_mps2(lat_rad: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    let k = GRS80_B_M * GRS80_GAMMA_POLE_MPS2 / (GRS80_A_M * GRS80_GAMMA_EQUATOR_MPS2) - 1.0;
    GRS80_GAMMA_EQUATOR_MPS2 * (1.0 + k * s2) / (1.0 - GRS80_E2 * s2).sqrt()
}

/// Normal gravity at height h above the ellipsoid (m/s²): Somigliana on the ellipsoid,
/// reduced to the height by the second-order free-air series
/// γ_h = γ (1 − 2h/a (1 + f + m − 2f sin²φ) + 3h²/a²).
pub fn normal_gravity_mps2(lat_rad: f64, height_m: f64) -> f64 {
    let s2 = lat_rad.sin().powi(2);
    let h = height_m;
    somigliana_gravity_mps2(lat_rad)
        * (1.0 - 2.0 * h / GRS80_A_M * (1.0 + GRS80_F + GRS80_M - 2.0 * GRS80_F * s2)
            + 3.0 * h * h / (GRS80_A_M * GRS80_A_M))
}

/// How the navigation obtains the magnitude of gravity (the n-frame vector is
/// (0, 0, g), along the ellipsoidal normal, down).
///
/// Underground gravity can differ from normal gravity by up to ~180 mGal at 800 m depth
/// (docs/method.md §4), which biases the vertical channel; the overrides let a survey supply
/// measured values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum GravityModel {
    /// Normal gravity with height (Somigliana + free-air).
    #[default]
    Normal,
    /// Normal gravity plus a constant anomaly (mGal; 1 mGal = 1e-5 m/s²).
    NormalWithAnomaly {
        /// Gravity anomaly added to normal gravity (mGal).
        anomaly_mgal: f64,
    },
    /// One constant value everywhere (m/s²).
    Constant {
        /// Gravity magnitude (m/s²).
        g_mps2: f64,
    },
    /// Gravity measured at heights along the shaft, interpolated linearly in height and
    /// held constant beyond the ends. Points must be sorted by increasing height.
    HeightProfile {
        /// (ellipsoidal height m, gravity m/s²) pairs.
        points: Vec<HeightGravity>,
    },
}

/// One point of a [`GravityModel::HeightProfile`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct HeightGravity {
    /// Ellipsoidal height (m).
    pub height_m: f64,
    /// Gravity magnitude at that height (m/s²).
    pub g_mps2: f64,
}

/// Errors in a gravity model given by a user.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum GravityModelError {
    /// A value is not finite or not positive.
    #[error("gravity model: {what} must be finite and positive, got {value}")]
    NotPositive {
        /// Which value.
        what: String,
        /// The offending value.
        value: f64,
    },
    /// The anomaly is not finite or larger than 1 m/s².
    #[error("gravity model: anomaly_mgal must be finite and below 1e5 mGal in size, got {0}")]
    Anomaly(f64),
    /// The profile is empty or its heights do not increase.
    #[error("gravity profile: {0}")]
    Profile(String),
}

impl GravityModel {
    /// Check the model once, so that [`GravityModel::gravity_mps2`] cannot fail.
    pub fn validate(&self) -> Result<(), GravityModelError> {
        let positive = |what: &str, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(())
            } else {
                Err(GravityModelError::NotPositive {
                    what: what.to_string(),
                    value,
                })
            }
        };
        match self {
            GravityModel::Normal => Ok(()),
            GravityModel::NormalWithAnomaly { anomaly_mgal } => {
                if anomaly_mgal.is_finite() && anomaly_mgal.abs() < 1e5 {
                    Ok(())
                } else {
                    Err(GravityModelError::Anomaly(*anomaly_mgal))
                }
            }
            GravityModel::Constant { g_mps2 } => positive("g_mps2", *g_mps2),
            GravityModel::HeightProfile { points } => {
                if points.is_empty() {
                    return Err(GravityModelError::Profile("no points".into()));
                }
                for (i, p) in points.iter().enumerate() {
                    positive(&format!("points[{i}].g_mps2"), p.g_mps2)?;
                    if !p.height_m.is_finite() {
                        return Err(GravityModelError::Profile(format!(
                            "points[{i}].height_m is not finite"
                        )));
                    }
                    if i > 0 && p.height_m <= points[i - 1].height_m {
                        return Err(GravityModelError::Profile(format!(
                            "points[{i}].height_m = {} does not exceed points[{}].height_m = {}",
                            p.height_m,
                            i - 1,
                            points[i - 1].height_m
                        )));
                    }
                }
                Ok(())
            }
        }
    }

    /// Gravity magnitude (m/s²) at a latitude (rad) and ellipsoidal height (m).
    pub fn gravity_mps2(&self, lat_rad: f64, height_m: f64) -> f64 {
        match self {
            GravityModel::Normal => normal_gravity_mps2(lat_rad, height_m),
            GravityModel::NormalWithAnomaly { anomaly_mgal } => {
                normal_gravity_mps2(lat_rad, height_m) + anomaly_mgal * 1e-5
            }
            GravityModel::Constant { g_mps2 } => *g_mps2,
            GravityModel::HeightProfile { points } => interpolate_profile(points, height_m),
        }
    }

    /// ∂g/∂h (1/s²) at a position, for the vertical-channel error model.
    pub fn vertical_gradient_per_s2(&self, lat_rad: f64, height_m: f64) -> f64 {
        let dh = 0.5;
        (self.gravity_mps2(lat_rad, height_m + dh) - self.gravity_mps2(lat_rad, height_m - dh))
            / (2.0 * dh)
    }
}

fn interpolate_profile(points: &[HeightGravity], height_m: f64) -> f64 {
    let Some(first) = points.first() else {
        return normal_gravity_mps2(0.0, height_m);
    };
    let last = points[points.len() - 1];
    if height_m <= first.height_m {
        return first.g_mps2;
    }
    if height_m >= last.height_m {
        return last.g_mps2;
    }
    let i = points.partition_point(|p| p.height_m <= height_m);
    let (lo, hi) = (points[i - 1], points[i]);
    let w = (height_m - lo.height_m) / (hi.height_m - lo.height_m);
    lo.g_mps2 + w * (hi.g_mps2 - lo.g_mps2)
}

/// Geodetic to ECEF Cartesian coordinates (3.36), in metres.
pub fn geodetic_to_ecef(p: &Geodetic) -> Vector3<f64> {
    let n = prime_vertical_radius_m(p.lat_rad);
    let (sl, cl) = p.lat_rad.sin_cos();
    let (so, co) = p.lon_rad.sin_cos();
    Vector3::new(
        (n + p.height_m) * cl * co,
        (n + p.height_m) * cl * so,
        (n * (1.0 - GRS80_E2) + p.height_m) * sl,
    )
}

/// ECEF Cartesian to geodetic coordinates by the iteration (3.37); converges to far below
/// a micrometre within a few iterations near the Earth's surface.
pub fn ecef_to_geodetic(r_e: &Vector3<f64>) -> Geodetic {
    let p = r_e.x.hypot(r_e.y);
    let lon = r_e.y.atan2(r_e.x);
    let mut lat = r_e.z.atan2(p * (1.0 - GRS80_E2));
    let mut height = 0.0;
    for _ in 0..8 {
        let n = prime_vertical_radius_m(lat);
        height = if lat.cos().abs() > 1e-10 {
            p / lat.cos() - n
        } else {
            r_e.z.abs() - n * (1.0 - GRS80_E2)
        };
        lat = (r_e.z / p * (1.0 / (1.0 - GRS80_E2 * n / (n + height)))).atan();
    }
    Geodetic {
        lat_rad: lat,
        lon_rad: lon,
        height_m: height,
    }
}

/// Direction cosine matrix C_n^e from NED to ECEF (3.38), with the seed's typo corrected:
/// element (3,3) is −sin φ (the seed prints −sin λ).
pub fn c_n_e(lat_rad: f64, lon_rad: f64) -> Matrix3<f64> {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    Matrix3::new(
        -sl * co,
        -so,
        -cl * co,
        -sl * so,
        co,
        -cl * so,
        cl,
        0.0,
        -sl,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::units::Angle;

    #[test]
    fn somigliana_reproduces_the_grs80_equator_and_pole_values() {
        assert!((somigliana_gravity_mps2(0.0) - GRS80_GAMMA_EQUATOR_MPS2).abs() < 1e-12);
        let pole = Angle::from_deg(90.0).rad();
        assert!((somigliana_gravity_mps2(pole) - GRS80_GAMMA_POLE_MPS2).abs() < 1e-9);
        // GRS80 normal gravity at 45° is 9.806 199 203 m/s² (Moritz 1980).
        let g45 = somigliana_gravity_mps2(Angle::from_deg(45.0).rad());
        assert!((g45 - 9.806_199_203).abs() < 1e-8, "{g45}");
    }

    #[test]
    fn free_air_gradient_is_about_0_3086_mgal_per_metre() {
        let lat = Angle::from_deg(46.6).rad();
        let grad = (normal_gravity_mps2(lat, 1000.0) - normal_gravity_mps2(lat, 0.0)) / 1000.0;
        assert!((grad * 1e5 + 0.3086).abs() < 0.001, "{} mGal/m", grad * 1e5);
        let model = GravityModel::Normal;
        assert!((model.vertical_gradient_per_s2(lat, 500.0) - grad).abs() < 1e-9);
    }

    #[test]
    fn m_constant_matches_grs80() {
        assert!((GRS80_M - 0.003_449_786_003_08).abs() < 1e-12, "{GRS80_M}");
    }

    #[test]
    fn radii_match_their_derivatives() {
        let lat = 0.81;
        let d = 1e-6;
        let dm = (meridian_radius_m(lat + d) - meridian_radius_m(lat - d)) / (2.0 * d);
        let dn = (prime_vertical_radius_m(lat + d) - prime_vertical_radius_m(lat - d)) / (2.0 * d);
        assert!((dm - meridian_radius_derivative_m(lat)).abs() < 1e-3);
        assert!((dn - prime_vertical_radius_derivative_m(lat)).abs() < 1e-3);
        // At the equator M = a(1 − E²), N = a.
        assert!((meridian_radius_m(0.0) - GRS80_A_M * (1.0 - GRS80_E2)).abs() < 1e-6);
        assert!((prime_vertical_radius_m(0.0) - GRS80_A_M).abs() < 1e-6);
    }

    #[test]
    fn geodetic_ecef_round_trip() {
        for &(lat, lon, h) in &[
            (46.6, 8.8, 1400.0),
            (-33.9, 151.2, -30.0),
            (89.9, -100.0, 10.0),
        ] {
            let p = Geodetic {
                lat_rad: Angle::from_deg(lat).rad(),
                lon_rad: Angle::from_deg(lon).rad(),
                height_m: h,
            };
            let q = ecef_to_geodetic(&geodetic_to_ecef(&p));
            assert!((q.lat_rad - p.lat_rad).abs() < 1e-12);
            assert!((q.lon_rad - p.lon_rad).abs() < 1e-12);
            assert!((q.height_m - p.height_m).abs() < 1e-6);
        }
    }

    #[test]
    fn c_n_e_with_corrected_3_3_element_is_a_rotation_that_maps_down_to_minus_the_normal() {
        let (lat, lon) = (0.8, 0.15);
        let c = c_n_e(lat, lon);
        assert!((c * c.transpose() - Matrix3::identity()).norm() < 1e-14);
        assert!((c.determinant() - 1.0).abs() < 1e-14);
        // The seed prints (3,3) = −sin λ; the corrected −sin φ is what makes the down
        // axis the inward ellipsoidal normal.
        let down_e = c.column(2).into_owned();
        let up_normal = Vector3::new(lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin());
        assert!((down_e + up_normal).norm() < 1e-14);
        assert!((c[(2, 2)] + lat.sin()).abs() < 1e-15);
        // North points along the increase of the ECEF position with latitude.
        let p = Geodetic {
            lat_rad: lat,
            lon_rad: lon,
            height_m: 0.0,
        };
        let mut q = p;
        q.lat_rad += 1e-7;
        let dr = (geodetic_to_ecef(&q) - geodetic_to_ecef(&p)).normalize();
        assert!((dr - c.column(0)).norm() < 1e-6);
    }

    #[test]
    fn gravity_overrides() {
        let lat = 0.8;
        let anomaly = GravityModel::NormalWithAnomaly {
            anomaly_mgal: -180.0,
        };
        assert!(
            (anomaly.gravity_mps2(lat, 600.0) - normal_gravity_mps2(lat, 600.0) + 180e-5).abs()
                < 1e-12
        );
        let profile = GravityModel::HeightProfile {
            points: vec![
                HeightGravity {
                    height_m: 600.0,
                    g_mps2: 9.806,
                },
                HeightGravity {
                    height_m: 1400.0,
                    g_mps2: 9.804,
                },
            ],
        };
        profile.validate().unwrap();
        assert!((profile.gravity_mps2(lat, 1000.0) - 9.805).abs() < 1e-12);
        assert!((profile.gravity_mps2(lat, 0.0) - 9.806).abs() < 1e-12);
        assert!((profile.vertical_gradient_per_s2(lat, 1000.0) + 2.5e-6).abs() < 1e-12);
        let bad = GravityModel::HeightProfile {
            points: vec![
                HeightGravity {
                    height_m: 1.0,
                    g_mps2: 9.8,
                },
                HeightGravity {
                    height_m: 1.0,
                    g_mps2: 9.8,
                },
            ],
        };
        let err = bad.validate().unwrap_err().to_string();
        assert!(err.contains("points[1].height_m"), "{err}");
        assert!(GravityModel::Constant { g_mps2: -1.0 }.validate().is_err());
    }

    #[test]
    fn transport_rate_of_a_northward_motion_is_a_westward_rotation() {
        let p = Geodetic {
            lat_rad: 0.8,
            lon_rad: 0.1,
            height_m: 100.0,
        };
        let w = transport_rate_n(&p, &Vector3::new(10.0, 0.0, 0.0));
        assert!(w.x == 0.0 && w.z == 0.0 && w.y < 0.0);
        assert!((w.y + 10.0 / (meridian_radius_m(0.8) + 100.0)).abs() < 1e-18);
    }
}
