//! The ride report of a travel (seed ch. 8, Fig. 8.1): speed, acceleration and jerk of the
//! cage from the smoothed 1-Hz solution, their maxima and where the ride exceeded the
//! limits of the shaft's regulations.
//!
//! The seed names two speed limits: 12 m/s for a ride with people ("Seilfahrt") and 16 m/s
//! for goods ("Güterfahrt"); acceleration and jerk limits are the operator's and off by
//! default. Acceleration is the change of the smoothed velocity between epochs, jerk the
//! change of that; at the 1-Hz epoch rate they are the means over a second, which is what
//! a rope ride's ramps of several seconds need. Depth is measured down from the height of
//! the alignment (the IMU on the plate at the head).

use serde::{Deserialize, Serialize};

/// Limits a ride is checked against.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(default, deny_unknown_fields)]
pub struct RideLimits {
    /// Speed limit of a ride with people, "Seilfahrt" (m/s).
    pub people_speed_mps: f64,
    /// Speed limit of a ride with goods, "Güterfahrt" (m/s).
    pub goods_speed_mps: f64,
    /// Acceleration limit (m/s²), if the operator sets one.
    pub acceleration_mps2: Option<f64>,
    /// Jerk limit (m/s³), if the operator sets one.
    pub jerk_mps3: Option<f64>,
}

impl Default for RideLimits {
    /// The seed's speed limits, no acceleration or jerk limit.
    fn default() -> Self {
        RideLimits {
            people_speed_mps: 12.0,
            goods_speed_mps: 16.0,
            acceleration_mps2: None,
            jerk_mps3: None,
        }
    }
}

impl RideLimits {
    /// The limits as (name, quantity, value), in a fixed order.
    fn all(&self) -> Vec<(&'static str, Quantity, f64)> {
        let mut v = vec![
            (
                "people ride (Seilfahrt)",
                Quantity::Speed,
                self.people_speed_mps,
            ),
            (
                "goods ride (Güterfahrt)",
                Quantity::Speed,
                self.goods_speed_mps,
            ),
        ];
        if let Some(a) = self.acceleration_mps2 {
            v.push(("acceleration limit", Quantity::Acceleration, a));
        }
        if let Some(j) = self.jerk_mps3 {
            v.push(("jerk limit", Quantity::Jerk, j));
        }
        v
    }

    /// Refuse limits that are not positive finite numbers, naming the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("people_speed_mps", Some(self.people_speed_mps)),
            ("goods_speed_mps", Some(self.goods_speed_mps)),
            ("acceleration_mps2", self.acceleration_mps2),
            ("jerk_mps3", self.jerk_mps3),
        ] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0)
            {
                return Err(format!(
                    "ride_limits.{name} must be finite and positive, got {v}"
                ));
            }
        }
        Ok(())
    }
}

/// What is limited.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, utoipa::ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    /// Speed (m/s).
    Speed,
    /// Acceleration (m/s²).
    Acceleration,
    /// Jerk (m/s³).
    Jerk,
}

/// A maximum and where it was reached.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Peak {
    /// The value (m/s, m/s² or m/s³).
    pub value: f64,
    /// When (s).
    pub time_s: f64,
    /// At which depth below the alignment (m).
    pub depth_m: f64,
}

impl Peak {
    fn offer(&mut self, value: f64, time_s: f64, depth_m: f64) {
        if value > self.value {
            *self = Peak {
                value,
                time_s,
                depth_m,
            };
        }
    }
}

/// A stretch of the ride over a limit.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct Exceedance {
    /// Which limit.
    pub limit: String,
    /// Of what.
    pub quantity: Quantity,
    /// Its value.
    pub limit_value: f64,
    /// First epoch over it (s).
    pub start_s: f64,
    /// Last epoch over it (s).
    pub end_s: f64,
    /// Depths over that stretch, shallower first (m).
    pub depth_from_m: f64,
    /// …
    pub depth_to_m: f64,
    /// The largest value in the stretch.
    pub peak: f64,
}

/// The ride report of one travel.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct RideReport {
    /// Departure (s), as the travel's.
    pub depart_s: f64,
    /// Arrival (s).
    pub arrive_s: f64,
    /// Depth at the departure and at the arrival (m).
    pub depth_from_m: f64,
    /// …
    pub depth_to_m: f64,
    /// Largest speed (m/s).
    pub max_speed: Peak,
    /// Largest acceleration (m/s²).
    pub max_acceleration: Peak,
    /// Largest jerk (m/s³).
    pub max_jerk: Peak,
    /// Stretches over a limit, in time order.
    pub exceedances: Vec<Exceedance>,
}

/// Gathers one travel's report from its smoothed epochs, in any time order.
#[derive(Clone, Debug)]
pub struct RideAccumulator {
    reference_height_m: f64,
    /// (time, velocity, depth) of every epoch, sorted at the end: a travel is a few
    /// minutes of 1-Hz epochs.
    points: Vec<(f64, [f64; 3], f64)>,
}

impl RideAccumulator {
    /// A travel whose depths are measured below `reference_height_m`; its departure and
    /// arrival are its first and last epochs.
    pub fn new(reference_height_m: f64) -> Self {
        RideAccumulator {
            reference_height_m,
            points: Vec::new(),
        }
    }

    /// Add an epoch: time (s), velocity north, east, down (m/s), ellipsoidal height (m).
    pub fn add(&mut self, time_s: f64, v_mps: [f64; 3], height_m: f64) {
        self.points
            .push((time_s, v_mps, self.reference_height_m - height_m));
    }

    /// The report against `limits`.
    pub fn finish(mut self, limits: &RideLimits) -> RideReport {
        self.points.sort_by(|a, b| a.0.total_cmp(&b.0));
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let sub = |a: [f64; 3], b: [f64; 3], dt: f64| {
            [(a[0] - b[0]) / dt, (a[1] - b[1]) / dt, (a[2] - b[2]) / dt]
        };
        // Per epoch: speed; acceleration and jerk at the midpoints between epochs,
        // attributed to the later epoch.
        let mut series: Vec<(f64, f64, [Option<f64>; 3])> = Vec::new();
        let mut previous_acc: Option<(f64, [f64; 3])> = None;
        for (k, &(t, v, depth)) in self.points.iter().enumerate() {
            let mut values = [Some(norm(v)), None, None];
            if k > 0 {
                let (t0, v0, _) = self.points[k - 1];
                if t > t0 {
                    let a = sub(v, v0, t - t0);
                    let tm = 0.5 * (t + t0);
                    values[1] = Some(norm(a));
                    if let Some((tm0, a0)) = previous_acc
                        && tm > tm0
                    {
                        values[2] = Some(norm(sub(a, a0, tm - tm0)));
                    }
                    previous_acc = Some((tm, a));
                }
            }
            series.push((t, depth, values));
        }
        let (mut speed, mut acc, mut jerk) = (Peak::default(), Peak::default(), Peak::default());
        for &(t, depth, values) in &series {
            for (peak, value) in [&mut speed, &mut acc, &mut jerk].into_iter().zip(values) {
                if let Some(v) = value {
                    peak.offer(v, t, depth);
                }
            }
        }
        let mut exceedances = Vec::new();
        for (name, quantity, limit) in limits.all() {
            let index = match quantity {
                Quantity::Speed => 0,
                Quantity::Acceleration => 1,
                Quantity::Jerk => 2,
            };
            let mut open: Option<Exceedance> = None;
            for &(t, depth, values) in &series {
                match (values[index], open.as_mut()) {
                    (Some(v), Some(e)) if v > limit => {
                        e.end_s = t;
                        e.depth_from_m = e.depth_from_m.min(depth);
                        e.depth_to_m = e.depth_to_m.max(depth);
                        e.peak = e.peak.max(v);
                    }
                    (Some(v), None) if v > limit => {
                        open = Some(Exceedance {
                            limit: name.to_string(),
                            quantity,
                            limit_value: limit,
                            start_s: t,
                            end_s: t,
                            depth_from_m: depth,
                            depth_to_m: depth,
                            peak: v,
                        });
                    }
                    _ => exceedances.extend(open.take()),
                }
            }
            exceedances.extend(open.take());
        }
        exceedances.sort_by(|a, b| a.start_s.total_cmp(&b.start_s));
        let depth_at = |i: Option<&(f64, [f64; 3], f64)>| i.map_or(f64::NAN, |p| p.2);
        RideReport {
            depart_s: self.points.first().map_or(f64::NAN, |p| p.0),
            arrive_s: self.points.last().map_or(f64::NAN, |p| p.0),
            depth_from_m: depth_at(self.points.first()),
            depth_to_m: depth_at(self.points.last()),
            max_speed: speed,
            max_acceleration: acc,
            max_jerk: jerk,
            exceedances,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A descent at 1 m/s² to 14 m/s, cruising, braking: over the people limit only.
    fn descent() -> RideAccumulator {
        let mut r = RideAccumulator::new(1000.0);
        let mut depth = 0.0;
        for t in 0..=80 {
            let t = t as f64;
            let speed = (t.min(80.0 - t)).clamp(0.0, 14.0);
            // Backwards and forwards alike: add in reverse order below.
            depth += speed;
            r.add(t, [0.0, 0.0, speed], 1000.0 - depth);
        }
        r.points.reverse();
        r
    }

    #[test]
    fn peaks_and_the_people_limit() {
        let report = descent().finish(&RideLimits::default());
        assert_eq!(report.max_speed.value, 14.0);
        assert!((report.max_acceleration.value - 1.0).abs() < 1e-12);
        assert!(
            report.max_jerk.value >= 1.0 - 1e-12,
            "{:?}",
            report.max_jerk
        );
        assert_eq!(report.exceedances.len(), 1, "{:?}", report.exceedances);
        let e = &report.exceedances[0];
        assert_eq!(e.limit, "people ride (Seilfahrt)");
        assert_eq!((e.start_s, e.end_s), (13.0, 67.0));
        assert_eq!(e.peak, 14.0);
        assert!(e.depth_from_m < e.depth_to_m);
        assert_eq!(report.depth_from_m, 0.0);
    }

    #[test]
    fn optional_limits_are_checked_when_set() {
        let limits = RideLimits {
            acceleration_mps2: Some(0.8),
            jerk_mps3: Some(5.0),
            ..RideLimits::default()
        };
        let report = descent().finish(&limits);
        let accelerating: Vec<_> = report
            .exceedances
            .iter()
            .filter(|e| e.quantity == Quantity::Acceleration)
            .collect();
        assert_eq!(accelerating.len(), 2, "{:?}", report.exceedances);
        assert!(limits.validate().is_ok());
        let bad = RideLimits {
            jerk_mps3: Some(-1.0),
            ..RideLimits::default()
        };
        assert!(bad.validate().unwrap_err().contains("jerk_mps3"));
    }
}
