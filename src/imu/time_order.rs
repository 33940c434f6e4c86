//! Putting a stream of samples back in time order: a recorder may write a sample twice or
//! two samples in swapped order. A short buffer re-sorts samples that arrive up to
//! `depth` places early; a sample with the time of one already seen is a duplicate and is
//! dropped; one older than everything already released is too late and is dropped.
//! Non-finite times are dropped too. Every case is counted, so a consumer can report it.

use super::ImuSample;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use utoipa::ToSchema;

/// What the re-ordering did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
pub struct TimeOrderCounts {
    /// Samples with the time of one already seen (dropped).
    pub duplicated: u64,
    /// Samples that arrived before an earlier one and were put back in order.
    pub reordered: u64,
    /// Samples older than every sample already released (dropped).
    pub late: u64,
    /// Samples with a non-finite time (dropped).
    pub non_finite: u64,
}

impl TimeOrderCounts {
    /// Whether the stream was in order.
    pub fn is_clean(&self) -> bool {
        *self == TimeOrderCounts::default()
    }
}

/// A re-ordering buffer: [`push`](Self::push) samples with their index in the input,
/// take what it releases, then [`drain`](Self::drain) the rest.
#[derive(Clone, Debug)]
pub struct TimeOrder {
    depth: usize,
    buffer: VecDeque<(u64, ImuSample)>,
    last_released_s: Option<f64>,
    counts: TimeOrderCounts,
}

impl TimeOrder {
    /// A buffer that re-sorts samples arriving up to `depth` places early (0: none).
    pub fn new(depth: usize) -> Self {
        TimeOrder {
            depth,
            buffer: VecDeque::with_capacity(depth + 1),
            last_released_s: None,
            counts: TimeOrderCounts::default(),
        }
    }

    /// Add a sample; returns the earliest one once more than `depth` are held.
    pub fn push(&mut self, index: u64, sample: ImuSample) -> Option<(u64, ImuSample)> {
        let t = sample.time_s;
        if !t.is_finite() {
            self.counts.non_finite += 1;
            return None;
        }
        if self.last_released_s.is_some_and(|last| t <= last) {
            if self.last_released_s == Some(t) {
                self.counts.duplicated += 1;
            } else {
                self.counts.late += 1;
            }
            return None;
        }
        // Most samples belong at the back; search from there.
        let mut at = self.buffer.len();
        while at > 0 && self.buffer[at - 1].1.time_s >= t {
            at -= 1;
        }
        if at < self.buffer.len() && self.buffer[at].1.time_s == t {
            self.counts.duplicated += 1;
            return None;
        }
        if at < self.buffer.len() {
            self.counts.reordered += 1;
        }
        self.buffer.insert(at, (index, sample));
        if self.buffer.len() > self.depth {
            return self.release();
        }
        None
    }

    /// The samples still held, in time order.
    pub fn drain(&mut self) -> impl Iterator<Item = (u64, ImuSample)> + '_ {
        if let Some((_, s)) = self.buffer.back() {
            self.last_released_s = Some(s.time_s);
        }
        self.buffer.drain(..)
    }

    /// What was dropped or re-sorted so far.
    pub fn counts(&self) -> TimeOrderCounts {
        self.counts
    }

    fn release(&mut self) -> Option<(u64, ImuSample)> {
        let out = self.buffer.pop_front()?;
        self.last_released_s = Some(out.1.time_s);
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    fn at(t: f64) -> ImuSample {
        ImuSample {
            time_s: t,
            delta_theta_rad: Vector3::new(t, 0.0, 0.0),
            delta_velocity_mps: Vector3::zeros(),
            temperature_c: None,
        }
    }

    fn run(depth: usize, times: &[f64]) -> (Vec<f64>, TimeOrderCounts) {
        let mut o = TimeOrder::new(depth);
        let mut out = Vec::new();
        for (i, t) in times.iter().enumerate() {
            out.extend(o.push(i as u64, at(*t)).map(|(_, s)| s.time_s));
        }
        out.extend(o.drain().map(|(_, s)| s.time_s));
        (out, o.counts())
    }

    #[test]
    fn swapped_samples_are_put_back_and_duplicates_dropped() {
        let (out, counts) = run(4, &[1.0, 2.0, 4.0, 3.0, 5.0, 5.0, 6.0, 6.0, 7.0]);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
        assert_eq!(
            counts,
            TimeOrderCounts {
                duplicated: 2,
                reordered: 1,
                ..TimeOrderCounts::default()
            }
        );
    }

    #[test]
    fn too_late_and_non_finite_samples_are_dropped() {
        let (out, counts) = run(1, &[1.0, 2.0, 3.0, 4.0, 1.5, f64::NAN, 5.0, 4.0]);
        assert_eq!(out, [1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(
            (counts.late, counts.non_finite, counts.duplicated),
            (1, 1, 1)
        );
        let (out, counts) = run(0, &[1.0, 2.0, 3.0]);
        assert_eq!(out, [1.0, 2.0, 3.0]);
        assert!(counts.is_clean());
    }
}
