//! Smooth one-dimensional motion profiles with exact derivatives: cage moves with
//! sin²-shaped acceleration ramps, raised-cosine blends, and depth-dependent waviness.

use std::f64::consts::PI;

/// A value and its first two time derivatives.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Jet {
    /// Value.
    pub v: f64,
    /// First derivative.
    pub d1: f64,
    /// Second derivative.
    pub d2: f64,
}

impl Jet {
    /// A constant.
    pub fn constant(v: f64) -> Self {
        Jet {
            v,
            d1: 0.0,
            d2: 0.0,
        }
    }
}

impl Jet {
    /// The product of two functions of time, by the product rule.
    pub fn times(self, o: Jet) -> Jet {
        Jet {
            v: self.v * o.v,
            d1: self.d1 * o.v + self.v * o.d1,
            d2: self.d2 * o.v + 2.0 * self.d1 * o.d1 + self.v * o.d2,
        }
    }

    /// Scaled by a constant.
    pub fn scale(self, k: f64) -> Jet {
        Jet {
            v: self.v * k,
            d1: self.d1 * k,
            d2: self.d2 * k,
        }
    }
}

impl std::ops::Add for Jet {
    type Output = Jet;
    fn add(self, o: Jet) -> Jet {
        Jet {
            v: self.v + o.v,
            d1: self.d1 + o.d1,
            d2: self.d2 + o.d2,
        }
    }
}

/// A straight move over `distance_m` (signed) that starts and ends at rest. Speed rises
/// to its peak with a sin² acceleration ramp of `ramp_s`, cruises, and falls the same way;
/// a move too short to reach `max_speed_mps` peaks lower and does not cruise.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Move {
    /// Signed distance (m).
    pub distance_m: f64,
    /// Peak speed reached (m/s, positive).
    pub peak_speed_mps: f64,
    /// Length of each ramp (s).
    pub ramp_s: f64,
    /// Length of the constant-speed part (s).
    pub cruise_s: f64,
}

impl Move {
    /// Plan a move.
    pub fn plan(distance_m: f64, max_speed_mps: f64, ramp_s: f64) -> Move {
        let l = distance_m.abs();
        let (peak, cruise) = if l >= max_speed_mps * ramp_s {
            (max_speed_mps, (l - max_speed_mps * ramp_s) / max_speed_mps)
        } else {
            (l / ramp_s, 0.0)
        };
        Move {
            distance_m,
            peak_speed_mps: peak,
            ramp_s,
            cruise_s: cruise,
        }
    }

    /// Total duration (s).
    pub fn duration_s(&self) -> f64 {
        2.0 * self.ramp_s + self.cruise_s
    }

    /// Times (from the move's start) where the acceleration's derivative jumps.
    pub fn breakpoints(&self) -> [f64; 2] {
        [self.ramp_s, self.ramp_s + self.cruise_s]
    }

    /// Distance travelled after `tau_s` seconds, with speed and acceleration.
    pub fn at(&self, tau_s: f64) -> Jet {
        let t = self.ramp_s;
        let v = self.peak_speed_mps;
        let a = 2.0 * v / t;
        let sign = self.distance_m.signum();
        let ramp_distance = |tau: f64| {
            a * (tau * tau / 4.0 + t * t * ((2.0 * PI * tau / t).cos() - 1.0) / (8.0 * PI * PI))
        };
        let ramp_speed = |tau: f64| a * (tau / 2.0 - t * (2.0 * PI * tau / t).sin() / (4.0 * PI));
        let ramp_accel = |tau: f64| a * (PI * tau / t).sin().powi(2);
        let tau = tau_s.clamp(0.0, self.duration_s());
        let j = if tau <= t {
            Jet {
                v: ramp_distance(tau),
                d1: ramp_speed(tau),
                d2: ramp_accel(tau),
            }
        } else if tau <= t + self.cruise_s {
            Jet {
                v: v * t / 2.0 + v * (tau - t),
                d1: v,
                d2: 0.0,
            }
        } else {
            let u = tau - t - self.cruise_s;
            Jet {
                v: v * t / 2.0 + v * self.cruise_s + v * u - ramp_distance(u),
                d1: v - ramp_speed(u),
                d2: -ramp_accel(u),
            }
        };
        Jet {
            v: sign * j.v,
            d1: sign * j.d1,
            d2: sign * j.d2,
        }
    }
}

/// Raised-cosine blend from 0 to 1 over `duration_s`: value, rate and acceleration.
pub fn blend(tau_s: f64, duration_s: f64) -> Jet {
    let u = (tau_s / duration_s).clamp(0.0, 1.0);
    let w = PI / duration_s;
    Jet {
        v: 0.5 * (1.0 - (PI * u).cos()),
        d1: 0.5 * w * (PI * u).sin(),
        d2: 0.5 * w * w * (PI * u).cos(),
    }
}

/// A sway that starts and ends at rest: amplitude · sin²(πu) · sin(2π n u), u = τ/T.
pub fn sway(tau_s: f64, duration_s: f64, amplitude: f64, cycles: f64) -> Jet {
    let u = (tau_s / duration_s).clamp(0.0, 1.0);
    let (wa, wb) = (PI / duration_s, 2.0 * PI * cycles / duration_s);
    let t = tau_s.clamp(0.0, duration_s);
    let (sa, ca) = (wa * t).sin_cos();
    let (sb, cb) = (wb * t).sin_cos();
    let _ = u;
    // f = A sa² sb
    let f = amplitude * sa * sa * sb;
    let f1 = amplitude * (2.0 * wa * sa * ca * sb + wb * sa * sa * cb);
    let f2 = amplitude
        * (2.0 * wa * wa * (ca * ca - sa * sa) * sb + 4.0 * wa * wb * sa * ca * cb
            - wb * wb * sa * sa * sb);
    Jet {
        v: f,
        d1: f1,
        d2: f2,
    }
}

/// The quintic smoothstep 6u⁵ − 15u⁴ + 10u³ from 0 to 1 over `duration_s`: value, rate
/// and acceleration all start and end at zero (C², so a motion scaled by it starts and
/// ends at rest without a jump in acceleration).
pub fn smoothstep(tau_s: f64, duration_s: f64) -> Jet {
    if tau_s <= 0.0 {
        return Jet::constant(0.0);
    }
    if tau_s >= duration_s {
        return Jet::constant(1.0);
    }
    let u = tau_s / duration_s;
    let k = 1.0 / duration_s;
    Jet {
        v: u * u * u * (10.0 + u * (-15.0 + 6.0 * u)),
        d1: 30.0 * u * u * (1.0 - u) * (1.0 - u) * k,
        d2: 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) * k * k,
    }
}

/// A sinusoid a·sin(ωt + φ) with its derivatives.
pub fn sinusoid(t_s: f64, amplitude: f64, omega_rad_s: f64, phase_rad: f64) -> Jet {
    let (s, c) = (omega_rad_s * t_s + phase_rad).sin_cos();
    Jet {
        v: amplitude * s,
        d1: amplitude * omega_rad_s * c,
        d2: -amplitude * omega_rad_s * omega_rad_s * s,
    }
}

/// A swing that starts and ends at rest, as [`sway`] with a phase:
/// amplitude · sin²(πu) · sin(2π n u + phase), u = τ/T.
pub fn swing(tau_s: f64, duration_s: f64, amplitude: f64, cycles: f64, phase_rad: f64) -> Jet {
    let t = tau_s.clamp(0.0, duration_s);
    let (sa, ca) = (PI * t / duration_s).sin_cos();
    let envelope = Jet {
        v: sa * sa,
        d1: 2.0 * sa * ca * PI / duration_s,
        d2: 2.0 * (ca * ca - sa * sa) * (PI / duration_s).powi(2),
    };
    envelope.times(sinusoid(
        t,
        amplitude,
        2.0 * PI * cycles / duration_s,
        phase_rad,
    ))
}

/// One sinusoidal wave of a depth profile.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema)]
pub struct Wave {
    /// Amplitude (in the profile's unit).
    pub amplitude: f64,
    /// Wavelength along the shaft (m).
    pub wavelength_m: f64,
    /// Phase (rad).
    pub phase_rad: f64,
}

/// A function of depth d: `slope · d + Σ a sin(2π d/λ + p)`.
#[derive(
    Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize, utoipa::ToSchema,
)]
pub struct DepthProfile {
    /// Linear trend per metre of depth.
    pub slope_per_m: f64,
    /// Waves.
    pub waves: Vec<Wave>,
}

impl DepthProfile {
    /// Value and its first two derivatives with respect to depth.
    pub fn at_depth(&self, d: f64) -> Jet {
        let mut j = Jet {
            v: self.slope_per_m * d,
            d1: self.slope_per_m,
            d2: 0.0,
        };
        for w in &self.waves {
            let k = 2.0 * PI / w.wavelength_m;
            let (s, c) = (k * d + w.phase_rad).sin_cos();
            j.v += w.amplitude * s;
            j.d1 += w.amplitude * k * c;
            j.d2 -= w.amplitude * k * k * s;
        }
        j
    }

    /// Value along a depth trajectory, by the chain rule.
    pub fn along(&self, depth: &Jet) -> Jet {
        let p = self.at_depth(depth.v);
        Jet {
            v: p.v,
            d1: p.d1 * depth.d1,
            d2: p.d2 * depth.d1 * depth.d1 + p.d1 * depth.d2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_derivatives(f: impl Fn(f64) -> Jet, range: (f64, f64)) {
        let h = 1e-5;
        let n = 200;
        for i in 1..n {
            let t = range.0 + (range.1 - range.0) * i as f64 / n as f64;
            let (a, b, c) = (f(t - h), f(t), f(t + h));
            let d1 = (c.v - a.v) / (2.0 * h);
            let d2 = (c.d1 - a.d1) / (2.0 * h);
            assert!(
                (d1 - b.d1).abs() < 1e-6 * (1.0 + b.d1.abs()),
                "t={t}: {d1} {}",
                b.d1
            );
            assert!(
                (d2 - b.d2).abs() < 1e-5 * (1.0 + b.d2.abs()),
                "t={t}: {d2} {}",
                b.d2
            );
        }
    }

    #[test]
    fn a_long_move_reaches_full_speed_and_its_distance() {
        let m = Move::plan(800.0, 16.0, 16.0);
        assert!((m.peak_speed_mps - 16.0).abs() < 1e-12);
        assert!((m.duration_s() - (2.0 * 16.0 + 34.0)).abs() < 1e-9);
        let end = m.at(m.duration_s());
        assert!((end.v - 800.0).abs() < 1e-9 && end.d1.abs() < 1e-12 && end.d2.abs() < 1e-12);
        check_derivatives(|t| m.at(t), (0.0, m.duration_s()));
    }

    #[test]
    fn a_short_move_peaks_lower() {
        let m = Move::plan(-2.0, 16.0, 4.0);
        assert!((m.peak_speed_mps - 0.5).abs() < 1e-12 && m.cruise_s == 0.0);
        assert!((m.at(8.0).v + 2.0).abs() < 1e-12);
        check_derivatives(|t| m.at(t), (0.0, 8.0));
    }

    #[test]
    fn blends_sways_and_profiles_have_consistent_derivatives() {
        check_derivatives(|t| blend(t, 1.5), (0.0, 1.5));
        let s = sway(60.0, 60.0, 1e-5, 6.0);
        assert!(s.v.abs() < 1e-18 && s.d1.abs() < 1e-15);
        check_derivatives(|t| sway(t, 60.0, 1e-3, 6.0), (0.0, 60.0));
        check_derivatives(|t| swing(t, 60.0, 1e-3, 3.0, 0.7), (0.0, 60.0));
        check_derivatives(|t| smoothstep(t, 7.0), (0.0, 7.0));
        check_derivatives(
            |t| smoothstep(t, 7.0).times(sinusoid(t, 0.01, 12.0, 0.3)),
            (0.0, 7.0),
        );
        let z = smoothstep(7.0, 7.0);
        assert_eq!((z.v, z.d1, z.d2), (1.0, 0.0, 0.0));
        let s = swing(0.0, 60.0, 1.0, 3.0, 0.7);
        assert!(s.v.abs() < 1e-15 && s.d1.abs() < 1e-15);
        let p = DepthProfile {
            slope_per_m: 1e-4,
            waves: vec![Wave {
                amplitude: 0.01,
                wavelength_m: 20.0,
                phase_rad: 0.3,
            }],
        };
        let m = Move::plan(800.0, 16.0, 16.0);
        check_derivatives(|t| p.along(&m.at(t)), (0.0, m.duration_s()));
    }
}
