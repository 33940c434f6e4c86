//! Fixed-interval optimal smoothing of the forward filter.
//!
//! The backward pass is Rauch–Tung–Striebel's, with the smoothed covariance in the
//! Joseph-like form
//!
//! P_s,k = (I − G Φ) P_k (I − G Φ)ᵀ + G Q Gᵀ + G P_s,k+1 Gᵀ,  G = P_k Φᵀ P⁻_{k+1}⁻¹,
//!
//! which equals the textbook P_k + G (P_s,k+1 − P⁻_{k+1}) Gᵀ for the optimal gain but is a
//! sum of positive semi-definite terms: no subtraction can make it indefinite, whatever
//! the record's length. (The modified Bryson–Frazier form used before, P − P Λ P, cancels
//! catastrophically once Λ has gathered hours of ZUPT information: on a 9-h record the
//! first epochs' variances came out negative.) The gain is computed from the predicted
//! covariance scaled to unit diagonal, so that bias variances of 1e-18 rad²/s² beside a
//! clone's 1 rad² do not cost precision; a singular prediction (a state no noise reaches)
//! falls back to a pseudo-inverse, and the form stays positive semi-definite for any gain.
//!
//! The filter runs closed-loop: every epoch's estimate δ is fed back into the nominal
//! state and the error state restarts at zero. In those coordinates the RTS mean recursion
//! is x_s,k = G (x_s,k+1 + δ_{k+1}), the smoothed error relative to the nominal after the
//! epoch's own correction.
//!
//! Epochs are stored at the filter's update rate (1 Hz by default), never at the IMU rate,
//! through a [`LifoStore`] that the caller may back with a file: about 4 kB per epoch.

use super::error::NavError;
use super::filter::{ACCEL, ATT, DEPART, HOLD, Mat, N, POS, POS_HOLD, PackedSym, Vect};
use super::mechanization::NavState;
use super::workspace::{FixedRecord, LifoStore, flag, optional};
use crate::geodesy::earth::Geodetic;
use nalgebra::{Cholesky, Quaternion, SymmetricEigen, UnitQuaternion, Vector3};

/// States with dynamics or process noise: position, velocity, attitude, the biases. The
/// clones after them are constants between copies.
const DYNAMIC: usize = ACCEL + 3;
/// Rows the error dynamics move: position, velocity, attitude (the biases are constants
/// driven by noise only).
const MOVING: usize = ATT + 3;

/// The transition of one epoch: rows of position, velocity and attitude over the
/// columns of those and the biases. Every other row is the identity's, which is exact for
/// the error dynamics of [`super::filter::error_dynamics`].
#[derive(Clone, Debug, PartialEq)]
pub struct PropagationBlock(pub [f64; MOVING * DYNAMIC]);

impl PropagationBlock {
    /// No motion (the first epoch).
    pub fn identity() -> Self {
        Self::from_matrix(&Mat::identity())
    }

    /// The block of a transition matrix.
    pub fn from_matrix(phi: &Mat) -> Self {
        debug_assert!(
            (MOVING..N).all(|i| (0..N).all(|j| phi[(i, j)] == f64::from(u8::from(i == j))))
                && (0..MOVING).all(|i| (DYNAMIC..N).all(|j| phi[(i, j)] == 0.0)),
            "transition outside the stored block"
        );
        let mut out = [0.0; MOVING * DYNAMIC];
        for i in 0..MOVING {
            for j in 0..DYNAMIC {
                out[i * DYNAMIC + j] = phi[(i, j)];
            }
        }
        PropagationBlock(out)
    }

    /// The full transition matrix.
    pub fn matrix(&self) -> Mat {
        let mut m = Mat::identity();
        for i in 0..MOVING {
            for j in 0..DYNAMIC {
                m[(i, j)] = self.0[i * DYNAMIC + j];
            }
        }
        m
    }
}

/// The discrete process noise of one epoch: the upper triangle of its dynamic block
/// (the clones receive no noise).
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseBlock(pub [f64; DYNAMIC * (DYNAMIC + 1) / 2]);

impl NoiseBlock {
    /// No noise.
    pub fn zero() -> Self {
        NoiseBlock([0.0; DYNAMIC * (DYNAMIC + 1) / 2])
    }

    /// The block of a noise matrix, symmetrised.
    pub fn from_matrix(q: &Mat) -> Self {
        let mut out = [0.0; DYNAMIC * (DYNAMIC + 1) / 2];
        let mut k = 0;
        for i in 0..DYNAMIC {
            for j in i..DYNAMIC {
                out[k] = 0.5 * (q[(i, j)] + q[(j, i)]);
                k += 1;
            }
        }
        NoiseBlock(out)
    }

    /// The full noise matrix.
    pub fn matrix(&self) -> Mat {
        let mut m = Mat::zeros();
        let mut k = 0;
        for i in 0..DYNAMIC {
            for j in i..DYNAMIC {
                m[(i, j)] = self.0[k];
                m[(j, i)] = self.0[k];
                k += 1;
            }
        }
        m
    }
}

/// The clone copies made after an epoch's updates (see the state layout in
/// [`super::filter`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct CloneCopies {
    /// The held position clone takes the position error.
    pub position: bool,
    /// The hold clone takes the heading error −h·ε, with this heading-error row h.
    pub hold: Option<[f64; 3]>,
    /// The departure clone takes −h·ε likewise.
    pub depart: Option<[f64; 3]>,
}

impl CloneCopies {
    /// Whether no copy was made.
    pub fn is_empty(&self) -> bool {
        !self.position && self.hold.is_none() && self.depart.is_none()
    }

    /// The copy as a (singular, idempotent) transition x ← J x.
    pub fn matrix(&self) -> Mat {
        let mut j = Mat::identity();
        if self.position {
            for i in 0..3 {
                j[(POS_HOLD + i, POS_HOLD + i)] = 0.0;
                j[(POS_HOLD + i, POS + i)] = 1.0;
            }
        }
        for (slot, row) in [(HOLD, self.hold), (DEPART, self.depart)] {
            if let Some(h) = row {
                j[(slot, slot)] = 0.0;
                for i in 0..3 {
                    j[(slot, ATT + i)] = -h[i];
                }
            }
        }
        j
    }
}

/// What the forward filter keeps of one epoch for the backward pass.
#[derive(Clone, Debug, PartialEq)]
pub struct Epoch {
    /// Nominal state after the updates of this epoch.
    pub state: NavState,
    /// Gyro bias estimate after the updates (rad/s).
    pub gyro_bias_rad_s: Vector3<f64>,
    /// Accelerometer bias estimate after the updates (m/s²).
    pub accel_bias_mps2: Vector3<f64>,
    /// Held heading reference after the updates (rad), if a hold is active.
    pub hold_heading_rad: Option<f64>,
    /// Whether zero-velocity updates were applied at this epoch.
    pub zupt: bool,
    /// Covariance after the updates, before this epoch's clone copies.
    pub p_post: PackedSym,
    /// Transition from the previous epoch's state (after its copies) to this epoch.
    pub propagation: PropagationBlock,
    /// Process noise over that interval.
    pub noise: PackedNoise,
    /// The estimate fed back into the nominal state at this epoch (the sum of its
    /// updates).
    pub correction: Vect,
    /// Copies made after the updates, before the next interval.
    pub copies: CloneCopies,
}

/// Alias kept short in the record layout.
pub type PackedNoise = NoiseBlock;

fn push_state(out: &mut Vec<f64>, s: &NavState) {
    let q = s.q_b_n.quaternion();
    out.extend_from_slice(&[
        s.time_s,
        s.position.lat_rad,
        s.position.lon_rad,
        s.position.height_m,
        s.v_n.x,
        s.v_n.y,
        s.v_n.z,
        q.w,
        q.i,
        q.j,
        q.k,
    ]);
}

fn read_state(v: &[f64]) -> NavState {
    NavState {
        time_s: v[0],
        position: Geodetic {
            lat_rad: v[1],
            lon_rad: v[2],
            height_m: v[3],
        },
        v_n: Vector3::new(v[4], v[5], v[6]),
        // The stored quaternion was unit; renormalising would change its last bits.
        q_b_n: UnitQuaternion::new_unchecked(Quaternion::new(v[7], v[8], v[9], v[10])),
    }
}

const STATE_WIDTH: usize = 11;
const PACKED: usize = N * (N + 1) / 2;

impl FixedRecord for Epoch {
    const WIDTH: usize = STATE_WIDTH
        + 6
        + 2
        + 1
        + PACKED
        + MOVING * DYNAMIC
        + DYNAMIC * (DYNAMIC + 1) / 2
        + N
        + 1
        + 4
        + 4;

    fn encode(&self, out: &mut Vec<f64>) {
        let start = out.len();
        push_state(out, &self.state);
        out.extend(
            self.gyro_bias_rad_s
                .iter()
                .chain(self.accel_bias_mps2.iter()),
        );
        out.extend_from_slice(&[
            f64::from(u8::from(self.hold_heading_rad.is_some())),
            self.hold_heading_rad.unwrap_or(0.0),
            f64::from(u8::from(self.zupt)),
        ]);
        out.extend_from_slice(&self.p_post.0);
        out.extend_from_slice(&self.propagation.0);
        out.extend_from_slice(&self.noise.0);
        out.extend(self.correction.iter());
        out.push(f64::from(u8::from(self.copies.position)));
        for row in [self.copies.hold, self.copies.depart] {
            out.push(f64::from(u8::from(row.is_some())));
            out.extend_from_slice(&row.unwrap_or([0.0; 3]));
        }
        debug_assert_eq!(out.len() - start, Self::WIDTH);
    }

    fn decode(v: &[f64]) -> Self {
        let mut at = 0;
        let mut take = |n: usize| {
            let s = &v[at..at + n];
            at += n;
            s
        };
        let state = read_state(take(STATE_WIDTH));
        let b = take(6);
        let h = take(3);
        let mut p_post = PackedSym([0.0; PACKED]);
        p_post.0.copy_from_slice(take(PACKED));
        let mut propagation = PropagationBlock([0.0; MOVING * DYNAMIC]);
        propagation.0.copy_from_slice(take(MOVING * DYNAMIC));
        let mut noise = NoiseBlock::zero();
        noise.0.copy_from_slice(take(DYNAMIC * (DYNAMIC + 1) / 2));
        let correction = Vect::from_column_slice(take(N));
        let position = flag(take(1)[0]);
        let mut row = || {
            let r = take(4);
            flag(r[0]).then(|| [r[1], r[2], r[3]])
        };
        let hold = row();
        let depart = row();
        Epoch {
            state,
            gyro_bias_rad_s: Vector3::new(b[0], b[1], b[2]),
            accel_bias_mps2: Vector3::new(b[3], b[4], b[5]),
            hold_heading_rad: optional(h[0], h[1]),
            zupt: flag(h[2]),
            p_post,
            propagation,
            noise,
            correction,
            copies: CloneCopies {
                position,
                hold,
                depart,
            },
        }
    }
}

/// The smoothed error state of an epoch (relative to its stored nominal after the
/// epoch's correction) and its covariance.
#[derive(Clone, Debug, PartialEq)]
pub struct Smoothed {
    /// Smoothed error estimate (same meaning as the filter state).
    pub x: Vect,
    /// Its covariance.
    pub p: Mat,
}

/// The smoother gain G = C P⁻¹ for the cross covariance C = P_k Φᵀ and the predicted
/// covariance P⁻, computed on P⁻ scaled to unit diagonal. States with no predicted
/// variance get no gain.
pub fn smoother_gain(c: &Mat, p_pred: &Mat) -> Mat {
    let d = Vect::from_fn(|i, _| {
        let v = p_pred[(i, i)];
        if v.is_finite() && v > 0.0 {
            1.0 / v.sqrt()
        } else {
            0.0
        }
    });
    let mut s = Mat::from_fn(|i, j| 0.5 * (p_pred[(i, j)] + p_pred[(j, i)]) * d[i] * d[j]);
    for i in 0..N {
        if d[i] == 0.0 {
            s[(i, i)] = 1.0;
        }
    }
    // Gᵀ = D S⁻¹ D Cᵀ.
    let dct = Mat::from_fn(|i, j| d[i] * c[(j, i)]);
    let y = match Cholesky::new(s) {
        Some(ch) => ch.solve(&dct),
        None => {
            let eig = SymmetricEigen::new(s);
            let largest = eig.eigenvalues.amax();
            let floor = largest * 1e-13;
            let inv = Vect::from_fn(|i, _| {
                let l = eig.eigenvalues[i];
                if l > floor { 1.0 / l } else { 0.0 }
            });
            eig.eigenvectors * Mat::from_diagonal(&inv) * eig.eigenvectors.transpose() * dct
        }
    };
    Mat::from_fn(|i, j| y[(j, i)] * d[j])
}

/// One backward step: the smoothed epoch k from its filtered covariance `p_k`, the
/// transition `phi` and noise `q` to epoch k+1, epoch k+1's correction `next_correction`
/// and its smoothed values `next`.
pub fn rts_step(
    p_k: &Mat,
    phi: &Mat,
    q: &Mat,
    next_correction: &Vect,
    next: &Smoothed,
) -> Smoothed {
    let c = p_k * phi.transpose();
    let p_pred = phi * c + q;
    let g = smoother_gain(&c, &p_pred);
    let x = g * (next.x + next_correction);
    let a = Mat::identity() - g * phi;
    let p = a * p_k * a.transpose() + g * (q + next.p) * g.transpose();
    Smoothed {
        x,
        p: 0.5 * (p + p.transpose()),
    }
}

/// Run the backward pass over the epochs of `store`, last first, emptying it. `visit`
/// receives each epoch's index, the epoch and its smoothed values; without `smoothing`
/// it receives the filtered values (zero error, the stored covariance).
pub fn smooth_backward(
    store: &mut dyn LifoStore<Epoch>,
    smoothing: bool,
    mut visit: impl FnMut(usize, &Epoch, &Smoothed) -> Result<(), NavError>,
) -> Result<(), NavError> {
    let mut index = store.len();
    let mut next: Option<(Epoch, Smoothed)> = None;
    while let Some(e) = store.pop()? {
        index -= 1;
        let p_k = e.p_post.unpack();
        let smoothed = match &next {
            Some((n, ns)) if smoothing => {
                let mut phi = n.propagation.matrix();
                if !e.copies.is_empty() {
                    phi *= e.copies.matrix();
                }
                rts_step(&p_k, &phi, &n.noise.matrix(), &n.correction, ns)
            }
            _ => Smoothed {
                x: Vect::zeros(),
                p: p_k,
            },
        };
        if let Some(quantity) = first_non_finite(&smoothed) {
            return Err(NavError::NonFiniteSolution {
                pass: "smoother",
                time_s: e.state.time_s,
                quantity,
            });
        }
        visit(index, &e, &smoothed)?;
        next = Some((e, smoothed));
    }
    Ok(())
}

/// The first part of a smoothed epoch that is not a finite number (or a negative
/// variance), if any.
fn first_non_finite(s: &Smoothed) -> Option<&'static str> {
    if !s.x.iter().all(|v| v.is_finite()) {
        return Some("the smoothed error state");
    }
    if !s.p.iter().all(|v| v.is_finite()) {
        return Some("the smoothed covariance");
    }
    (0..N)
        .any(|i| s.p[(i, i)] < 0.0)
        .then_some("a smoothed variance (negative)")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nav::filter::{ScalarMeasurement, scalar_update};
    use rand::{RngExt, SeedableRng};
    use rand_distr::StandardNormal;

    fn state(t: f64) -> NavState {
        NavState {
            time_s: t,
            position: Geodetic {
                lat_rad: 0.8,
                lon_rad: 0.1,
                height_m: 1000.0,
            },
            v_n: Vector3::new(0.1, -0.2, 3.0),
            q_b_n: UnitQuaternion::from_euler_angles(0.01, -0.02, 1.5),
        }
    }

    /// A random transition with the structure of the navigation's (identity rows for the
    /// biases and clones, no coupling from the clones).
    fn random_propagation(normal: &mut impl FnMut() -> f64) -> Mat {
        let mut phi = Mat::identity();
        for i in 0..MOVING {
            for j in 0..DYNAMIC {
                phi[(i, j)] += 0.05 * normal();
            }
        }
        phi
    }

    fn random_noise(normal: &mut impl FnMut() -> f64) -> Mat {
        let mut a = Mat::zeros();
        for i in 0..DYNAMIC {
            for j in 0..DYNAMIC {
                a[(i, j)] = 0.03 * normal();
            }
            a[(i, i)] += 0.1;
        }
        a * a.transpose()
    }

    /// On a random linear system, with closed-loop resets and clone copies, the smoother
    /// equals a textbook RTS smoother of the open-loop filter.
    #[test]
    fn equals_the_textbook_rauch_tung_striebel_smoother() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut normal = move || rng.sample::<f64, _>(StandardNormal);
        let steps = 14;
        let mut store: Vec<Epoch> = Vec::new();
        // Open-loop filter: estimate x̂ of the state, with the textbook recursions.
        let mut xhat = Vect::zeros();
        let mut p = Mat::identity();
        let mut filtered = Vec::new();
        let mut predicted = Vec::new();
        let mut transitions = Vec::new();
        let mut copies_before = CloneCopies::default();
        for k in 0..steps {
            let (prop, q) = if k == 0 {
                (Mat::identity(), Mat::zeros())
            } else {
                (random_propagation(&mut normal), random_noise(&mut normal))
            };
            let phi = prop * copies_before.matrix();
            transitions.push(phi);
            xhat = phi * xhat;
            p = phi * p * phi.transpose() + q;
            predicted.push((xhat, p));
            // Closed loop: the error filter starts at zero and its estimate is the
            // correction δ; x̂ (open loop) = predicted x̂ + δ.
            let mut dx = Vect::zeros();
            for m in 0..4 {
                let mut h = Vect::zeros();
                h[(k * 3 + m) % N] = 1.0;
                h[(k * 5 + m + 1) % N] = 0.5;
                let z = normal();
                let meas = ScalarMeasurement {
                    h,
                    z: z - h.dot(&xhat),
                    r: 0.5,
                };
                scalar_update(&mut dx, &mut p, &meas, 1e9).unwrap();
            }
            xhat += dx;
            filtered.push((xhat, p));
            let copies = match k % 5 {
                1 => CloneCopies {
                    hold: Some([0.1, -0.2, 1.0]),
                    ..Default::default()
                },
                3 => CloneCopies {
                    position: true,
                    depart: Some([0.0, 0.3, 0.9]),
                    ..Default::default()
                },
                _ => CloneCopies::default(),
            };
            // The navigation's error state is "computed minus true" and its correction is
            // subtracted from the nominal; here the estimate adds dx, so the stored
            // correction is −dx.
            store.push(Epoch {
                state: state(k as f64),
                gyro_bias_rad_s: Vector3::zeros(),
                accel_bias_mps2: Vector3::zeros(),
                hold_heading_rad: None,
                zupt: false,
                p_post: PackedSym::pack(&p),
                propagation: PropagationBlock::from_matrix(&prop),
                noise: NoiseBlock::from_matrix(&q),
                correction: -dx,
                copies,
            });
            if !copies.is_empty() {
                let j = copies.matrix();
                xhat = j * xhat;
                p = j * p * j.transpose();
            }
            copies_before = copies;
        }
        // Textbook RTS on (filtered, predicted), with the copies folded into Φ and into
        // the filtered values they act on.
        let mut rts = vec![filtered[steps - 1]; steps];
        for k in (0..steps - 1).rev() {
            let (xf, pf) = filtered[k];
            let (xp, pp) = predicted[k + 1];
            let phi = transitions[k + 1];
            let g = pf * phi.transpose() * pp.try_inverse().unwrap();
            let (xs, ps) = rts[k + 1];
            rts[k] = (xf + g * (xs - xp), pf + g * (ps - pp) * g.transpose());
        }
        let mut out = vec![None; steps];
        smooth_backward(&mut store, true, |i, _, s| {
            out[i] = Some(s.clone());
            Ok(())
        })
        .unwrap();
        for k in 0..steps {
            let s = out[k].as_ref().unwrap();
            // The smoothed error is computed minus true.
            let xs = filtered[k].0 - s.x;
            assert!(
                (xs - rts[k].0).amax() < 1e-9,
                "epoch {k}: {}",
                (xs - rts[k].0).amax()
            );
            assert!((s.p - rts[k].1).amax() < 1e-9, "epoch {k}");
        }
    }

    /// A long, stiff problem like the navigation's (a state observed very precisely for
    /// thousands of epochs beside states of very different scales): the smoothed
    /// covariances stay symmetric positive definite at every epoch.
    #[test]
    fn covariances_stay_positive_definite_over_a_long_stiff_record() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let mut normal = move || rng.sample::<f64, _>(StandardNormal);
        let mut store: Vec<Epoch> = Vec::new();
        let mut scales = [1.0; N];
        for (i, s) in scales.iter_mut().enumerate() {
            // From 1e-9 (bias-like) to 1 (clone-like) standard deviations.
            *s = 10f64.powf(-9.0 + 9.0 * (i as f64 / (N - 1) as f64));
        }
        let mut p = Mat::from_fn(|i, j| if i == j { scales[i] * scales[i] } else { 0.0 });
        let epochs = 5_000;
        for k in 0..epochs {
            let (prop, q) = if k == 0 {
                (Mat::identity(), Mat::zeros())
            } else {
                let mut phi = Mat::identity();
                for i in 0..MOVING {
                    for j in 0..DYNAMIC {
                        if i != j {
                            phi[(i, j)] = 1e-5 * normal() * scales[i] / scales[j];
                        }
                    }
                }
                let q = Mat::from_fn(|i, j| {
                    if i == j && i < DYNAMIC {
                        1e-6 * scales[i] * scales[i]
                    } else {
                        0.0
                    }
                });
                (phi, q)
            };
            p = prop * p * prop.transpose() + q;
            let mut dx = Vect::zeros();
            for axis in 3..6 {
                let mut h = Vect::zeros();
                h[axis] = 1.0;
                let meas = ScalarMeasurement {
                    h,
                    z: 1e-6 * scales[axis] * normal(),
                    r: (1e-6 * scales[axis]).powi(2),
                };
                scalar_update(&mut dx, &mut p, &meas, 1e9).unwrap();
            }
            store.push(Epoch {
                state: state(k as f64),
                gyro_bias_rad_s: Vector3::zeros(),
                accel_bias_mps2: Vector3::zeros(),
                hold_heading_rad: None,
                zupt: true,
                p_post: PackedSym::pack(&p),
                propagation: PropagationBlock::from_matrix(&prop),
                noise: NoiseBlock::from_matrix(&q),
                correction: -dx,
                copies: CloneCopies::default(),
            });
        }
        let mut checked = 0;
        smooth_backward(&mut store, true, |i, _, s| {
            assert_eq!(s.p, s.p.transpose(), "epoch {i}");
            // Positive definite, relative to the scales.
            let scaled = Mat::from_fn(|a, b| s.p[(a, b)] / (scales[a] * scales[b]));
            assert!(Cholesky::new(scaled).is_some(), "epoch {i}");
            checked += 1;
            Ok(())
        })
        .unwrap();
        assert_eq!(checked, epochs);
    }

    #[test]
    fn epochs_round_trip_their_encoding_bit_for_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut normal = move || rng.sample::<f64, _>(StandardNormal);
        let prop = random_propagation(&mut normal);
        let q = random_noise(&mut normal);
        let e = Epoch {
            state: state(12.5),
            gyro_bias_rad_s: Vector3::new(1e-9, -2e-9, 3e-9),
            accel_bias_mps2: Vector3::new(1e-5, 2e-5, -3e-5),
            hold_heading_rad: Some(1.234),
            zupt: true,
            p_post: PackedSym::pack(&q),
            propagation: PropagationBlock::from_matrix(&prop),
            noise: NoiseBlock::from_matrix(&q),
            correction: Vect::from_fn(|i, _| i as f64 * 1e-7),
            copies: CloneCopies {
                position: true,
                hold: None,
                depart: Some([0.1, 0.2, 0.3]),
            },
        };
        let mut v = Vec::new();
        e.encode(&mut v);
        assert_eq!(v.len(), Epoch::WIDTH);
        assert_eq!(Epoch::decode(&v), e);
        assert_eq!(PropagationBlock::from_matrix(&prop).matrix(), prop);
    }
}
