//! Plane computations in the project grid (Swiss project net: E = Rechtswert, N = Hochwert).

use crate::units::Angle;

/// Grid bearing t from one point to another, clockwise from grid north, normalised to
/// [0, 400) gon: `t = atan2(ΔE, ΔN)` (docs/method.md §3). Coordinates in metres.
///
/// Returns `None` when the points coincide, where the bearing is undefined.
pub fn grid_bearing(from_e_m: f64, from_n_m: f64, to_e_m: f64, to_n_m: f64) -> Option<Angle> {
    let de = to_e_m - from_e_m;
    let dn = to_n_m - from_n_m;
    if de == 0.0 && dn == 0.0 {
        return None;
    }
    Some(Angle::from_rad(de.atan2(dn)).direction())
}

/// Horizontal distance between two grid points (m).
pub fn grid_distance_m(from_e_m: f64, from_n_m: f64, to_e_m: f64, to_n_m: f64) -> f64 {
    (to_e_m - from_e_m).hypot(to_n_m - from_n_m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quadrants_run_clockwise_from_north() {
        let t = |e: f64, n: f64| grid_bearing(0.0, 0.0, e, n).unwrap().gon();
        assert!((t(0.0, 1.0) - 0.0).abs() < 1e-12);
        assert!((t(1.0, 0.0) - 100.0).abs() < 1e-12);
        assert!((t(0.0, -1.0) - 200.0).abs() < 1e-12);
        assert!((t(-1.0, 0.0) - 300.0).abs() < 1e-12);
        assert!(grid_bearing(1.0, 2.0, 1.0, 2.0).is_none());
    }

    /// Seed Table 7.4 (August 2004 coordinates), head station → far target 3650036.
    #[test]
    fn seed_table_7_4_head_bearing() {
        let t = grid_bearing(1946.123, 9170.065, 1917.107, 9363.669).unwrap();
        assert!((t.gon() - 390.5293).abs() < 1e-4, "{t}");
    }
}
