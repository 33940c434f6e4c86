//! The seed's quality test of a zero-velocity update, per stop ((3.61)–(3.63), ch. 3.6).
//!
//! For every stop j and velocity component k the residual velocity of the smoothed
//! solution over the stop's ZUPT epochs is fitted with the polynomial
//! c0 + c1·t + c2·t² in the time t since the ZUPTs began (3.61). The test value
//! τ = Σ (v − δv)² / p² (3.62), v the epoch's velocity and δv the polynomial's, is what the
//! smooth error function leaves unexplained, weighted by the velocity noise p a ZUPT
//! assumes (the ZUPT σ of the stop). Its expected value τ_soll is the number of degrees of
//! freedom n − 3, and the tolerance the (1 − α) quantile of χ²(n − 3): a stop beyond it in
//! any component is to be repeated ("der ZUPT auf dieser Station wiederholt"). Otherwise
//! the mean δv over the stop (3.63) is the stop's velocity error.
//!
//! A stop at rest leaves residuals far below p (the smoother knows the velocity much
//! better than one ZUPT does); a cage that still moves or swings leaves its motion in the
//! smoothed velocity, since the accelerometers saw it, and fails the test.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ChiSquared, ContinuousCDF};

/// The test's verdict and figures for one stop.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, utoipa::ToSchema)]
pub struct ZuptTest {
    /// ZUPT epochs in the fit.
    pub epochs: usize,
    /// Weight p of (3.62): the ZUPT's velocity σ in this stop (m/s).
    pub weight_mps: f64,
    /// Per component (north, east, down): c0 (m/s), c1 (m/s²), c2 (m/s³) of (3.61).
    pub coefficients: [[f64; 3]; 3],
    /// τ_ist per component (3.62).
    pub tau: [f64; 3],
    /// τ_soll: its expected value, n − 3.
    pub tau_expected: f64,
    /// The tolerance: the (1 − α) quantile of χ²(n − 3).
    pub tau_limit: f64,
    /// Mean velocity error over the stop per component (3.63) (m/s).
    pub mean_velocity_error_mps: [f64; 3],
    /// Largest residual velocity about the fit, any component (m/s).
    pub max_residual_mps: f64,
    /// Whether the stop passes.
    pub accepted: bool,
    /// Why it does not, for the surveyor at the shaft.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
}

/// Streaming least squares of one stop: the sums the normal equations need, with the
/// time scaled to [0, 1] over the stop for conditioning. Epochs may come in any order.
#[derive(Clone, Debug, Default)]
pub struct ZuptFit {
    origin_s: Option<f64>,
    span_s: f64,
    n: usize,
    /// Σ tᵐ for m = 0..=4 (scaled t).
    t_powers: [f64; 5],
    /// Σ tᵐ·v_k for m = 0..=2.
    tv: [[f64; 3]; 3],
    /// Σ v_k².
    vv: [f64; 3],
    /// The epochs, to find the largest residual afterwards (a stop has minutes of 1-Hz
    /// epochs, not more).
    points: Vec<(f64, [f64; 3])>,
}

impl ZuptFit {
    /// A fit over a stop whose ZUPTs run from `first_s` to `last_s`.
    pub fn new(first_s: f64, last_s: f64) -> Self {
        ZuptFit {
            origin_s: Some(first_s),
            span_s: (last_s - first_s).max(1e-9),
            ..ZuptFit::default()
        }
    }

    /// Add the smoothed velocity `v_mps` (north, east, down) at `time_s`.
    pub fn add(&mut self, time_s: f64, v_mps: [f64; 3]) {
        let t = (time_s - self.origin_s.unwrap_or(time_s)) / self.span_s;
        let mut tm = 1.0;
        for p in &mut self.t_powers {
            *p += tm;
            tm *= t;
        }
        for ((tv, vv), v) in self.tv.iter_mut().zip(&mut self.vv).zip(v_mps) {
            let mut tm = 1.0;
            for sum in tv.iter_mut() {
                *sum += tm * v;
                tm *= t;
            }
            *vv += v * v;
        }
        self.n += 1;
        self.points.push((t, v_mps));
    }

    /// The test with weight `weight_mps` at significance `alpha`; `None` with fewer than
    /// five epochs (no degrees of freedom worth a test).
    pub fn test(&self, weight_mps: f64, alpha: f64) -> Option<ZuptTest> {
        if self.n < 5 {
            return None;
        }
        let a = nalgebra::Matrix3::from_fn(|i, j| self.t_powers[i + j]);
        let lu = a.lu();
        let dof = (self.n - 3) as f64;
        let limit = ChiSquared::new(dof).ok()?.inverse_cdf(1.0 - alpha);
        let mut coefficients = [[0.0; 3]; 3];
        let mut tau = [0.0; 3];
        let mut mean = [0.0; 3];
        let mut max_residual = 0f64;
        for k in 0..3 {
            let b = nalgebra::Vector3::from(self.tv[k]);
            let c = lu.solve(&b)?;
            // Residual sum of squares Σv² − cᵀb, and the largest residual.
            let rss = (self.vv[k] - c.dot(&b)).max(0.0);
            tau[k] = rss / (weight_mps * weight_mps);
            mean[k] = (c[0] * self.t_powers[0] + c[1] * self.t_powers[1] + c[2] * self.t_powers[2])
                / self.n as f64;
            for (t, v) in &self.points {
                let fit = c[0] + c[1] * t + c[2] * t * t;
                max_residual = max_residual.max((v[k] - fit).abs());
            }
            coefficients[k] = [c[0], c[1] / self.span_s, c[2] / (self.span_s * self.span_s)];
        }
        let worst = (0..3)
            .max_by(|&i, &j| tau[i].total_cmp(&tau[j]))
            .expect("three components");
        let accepted = tau[worst] <= limit;
        let reason = (!accepted).then(|| {
            format!(
                "repeat the stop: the {} velocity leaves τ = {:.1} against at most {:.1} (expected {:.0}); the smoothed velocity still moves by up to {:.1} mm/s about a smooth drift",
                ["north", "east", "down"][worst],
                tau[worst],
                limit,
                dof,
                max_residual * 1000.0
            )
        });
        Some(ZuptTest {
            epochs: self.n,
            weight_mps,
            coefficients,
            tau,
            tau_expected: dof,
            tau_limit: limit,
            mean_velocity_error_mps: mean,
            max_residual_mps: max_residual,
            accepted,
            reason,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fit(v: impl Fn(f64) -> [f64; 3], seconds: usize) -> ZuptFit {
        let mut f = ZuptFit::new(100.0, 100.0 + seconds as f64);
        // Backwards, as the smoother delivers them.
        for i in (0..=seconds).rev() {
            let t = 100.0 + i as f64;
            f.add(t, v(t - 100.0));
        }
        f
    }

    #[test]
    fn a_smooth_drift_is_fitted_exactly_and_passes() {
        let f = fit(|t| [1e-4 + 2e-6 * t, -3e-5 * t * t * 1e-3, 0.0], 120);
        let z = f.test(0.001, 0.001).unwrap();
        assert!(z.accepted, "{z:?}");
        assert!(z.tau.iter().all(|&t| t < 1e-6), "{:?}", z.tau);
        assert!((z.coefficients[0][0] - 1e-4).abs() < 1e-12);
        assert!((z.coefficients[0][1] - 2e-6).abs() < 1e-12);
        assert!((z.coefficients[1][2] + 3e-8).abs() < 1e-14);
        assert_eq!(z.tau_expected, 118.0);
        // (3.63): the mean of 1e-4 + 2e-6 t over 0..120 s.
        assert!((z.mean_velocity_error_mps[0] - 2.2e-4).abs() < 1e-12);
    }

    #[test]
    fn a_swinging_cage_fails_with_the_component_named() {
        // 3 mm/s of pendulum swing at 0.3 Hz in the east velocity.
        let f = fit(
            |t| {
                [
                    0.0,
                    0.003 * (2.0 * std::f64::consts::PI * 0.3 * t).sin(),
                    0.0,
                ]
            },
            120,
        );
        let z = f.test(0.001, 0.001).unwrap();
        assert!(!z.accepted);
        assert!(z.tau[1] > z.tau_limit, "{z:?}");
        let why = z.reason.unwrap();
        assert!(
            why.contains("repeat the stop") && why.contains("east"),
            "{why}"
        );
        assert!((z.max_residual_mps - 0.003).abs() < 3e-4);
    }

    #[test]
    fn too_few_epochs_give_no_test() {
        assert!(fit(|_| [0.0; 3], 3).test(0.001, 0.001).is_none());
    }
}
