//! One checked geodetic position, with one set of bounds: where a campaign's head can be
//! and a navigation can start. The API's head position and the pipeline's start position
//! are both checked by it, so a campaign the API accepts is one the navigation can align
//! at.

use super::earth::Geodetic;
use crate::units::Angle;

/// Largest |latitude| at which the navigation starts, degrees: its local-level frame
/// (north, east, down) has no north at the poles, and the transport rate tan φ grows
/// without bound there.
pub const MAX_ABS_LATITUDE_DEG: f64 = 89.0;
/// Longitudes are given in [−180°, 180°].
pub const MAX_ABS_LONGITUDE_DEG: f64 = 180.0;
/// Ellipsoidal heights from the Dead Sea shore to well above any shaft head, metres.
pub const HEIGHT_RANGE_M: std::ops::RangeInclusive<f64> = -1_000.0..=10_000.0;

/// Which coordinate is out of bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coordinate {
    Latitude,
    Longitude,
    Height,
}

/// A coordinate out of bounds (or not finite).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{value} {why}")]
pub struct PositionError {
    pub coordinate: Coordinate,
    pub value: f64,
    /// What the bound is, as a sentence following the value.
    pub why: &'static str,
}

/// A position on the GRS80 ellipsoid within the bounds above.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeodeticPosition {
    lat: Angle,
    lon: Angle,
    height_m: f64,
}

impl GeodeticPosition {
    /// From geodetic latitude and longitude in degrees (north and east positive) and the
    /// ellipsoidal height in metres; the first coordinate out of bounds is the error.
    pub fn from_deg(lat_deg: f64, lon_deg: f64, height_m: f64) -> Result<Self, PositionError> {
        Self::check_deg(lat_deg, lon_deg, height_m)
            .into_iter()
            .next()
            .map_or(
                Ok(Self {
                    lat: Angle::from_deg(lat_deg),
                    lon: Angle::from_deg(lon_deg),
                    height_m,
                }),
                Err,
            )
    }

    /// Every coordinate out of bounds, in the order latitude, longitude, height.
    pub fn check_deg(lat_deg: f64, lon_deg: f64, height_m: f64) -> Vec<PositionError> {
        let mut errors = Vec::new();
        if !(lat_deg.is_finite() && lat_deg.abs() < MAX_ABS_LATITUDE_DEG) {
            errors.push(PositionError {
                coordinate: Coordinate::Latitude,
                value: lat_deg,
                why: "is not a latitude the navigation can start at: |latitude| < 89 degrees",
            });
        }
        if !(lon_deg.is_finite() && lon_deg.abs() <= MAX_ABS_LONGITUDE_DEG) {
            errors.push(PositionError {
                coordinate: Coordinate::Longitude,
                value: lon_deg,
                why: "is not a longitude in [-180, 180] degrees",
            });
        }
        if !(height_m.is_finite() && HEIGHT_RANGE_M.contains(&height_m)) {
            errors.push(PositionError {
                coordinate: Coordinate::Height,
                value: height_m,
                why: "m is not a plausible ellipsoidal height (-1000 to 10000 m)",
            });
        }
        errors
    }

    /// Geodetic latitude, degrees.
    pub fn lat_deg(&self) -> f64 {
        self.lat.deg()
    }

    /// Longitude, degrees.
    pub fn lon_deg(&self) -> f64 {
        self.lon.deg()
    }

    /// Ellipsoidal height, metres.
    pub fn height_m(&self) -> f64 {
        self.height_m
    }

    /// As the navigation's Earth model takes it (radians).
    pub fn geodetic(&self) -> Geodetic {
        Geodetic {
            lat_rad: self.lat.rad(),
            lon_rad: self.lon.rad(),
            height_m: self.height_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bounds_are_the_navigations() {
        let p = GeodeticPosition::from_deg(46.68, 8.77, 1390.0).unwrap();
        assert!((p.lat_deg() - 46.68).abs() < 1e-12);
        assert!((p.geodetic().lat_rad - 46.68f64.to_radians()).abs() < 1e-15);
        let e = GeodeticPosition::from_deg(89.5, 8.0, 0.0).unwrap_err();
        assert_eq!(e.coordinate, Coordinate::Latitude);
        assert!(GeodeticPosition::from_deg(-88.99, 180.0, -1000.0).is_ok());
        let all = GeodeticPosition::check_deg(f64::NAN, 181.0, 1e5);
        assert_eq!(
            all.iter().map(|e| e.coordinate).collect::<Vec<_>>(),
            [
                Coordinate::Latitude,
                Coordinate::Longitude,
                Coordinate::Height
            ]
        );
    }
}
