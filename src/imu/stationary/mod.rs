//! Detection of stationary periods in a stream of IMU samples, in one pass with bounded
//! memory. This is the one detector of the crate: `inspect` and the decode summary use it
//! as it is ([`StationaryConfig::default`]); the navigation's stop detection
//! ([`crate::nav::segmentation`]) configures it for the shaft and adds the clamp test.
//!
//! **Windows.** A window (default 1 s of samples) is *quiet* when the mean angular rate
//! is small and the specific force is steady (the spread of its magnitude over sub-blocks
//! of the window is small). Quiet is not enough in a shaft: a cage at constant speed is
//! as quiet as a cage at rest. So the detector also integrates the vertical speed from
//! the specific force along the vertical of the last stationary period,
//! `v += (f̄·û − g_ref)·Δt`, and calls a quiet window stationary only while that speed is
//! near zero. Acceleration at departure makes it large; the deceleration on arrival brings
//! it back. The component along û, not the magnitude of f: the lateral vibration of a cage
//! on its guide rails (≈ 0.5 m/s² RMS) would add a²/2g ≈ 0.01 m/s² to the magnitude and
//! ≈ 1 m/s to the speed over a travel. Until a first period has given û and g_ref, quiet
//! alone decides (a record may start with the IMU carried about).
//!
//! "Near zero" is relative to the travel: gravity at the foot of an 800 m shaft differs
//! from the head's by about 2.5 mm/s² (free-air gradient), which the integration turns
//! into ≈ 0.17 m/s over a 70 s travel. So after a travel the threshold is the larger of an
//! absolute speed and a fraction of the peak speed reached since the last stop. A
//! detector that knows it is in a shaft can instead follow the gradient
//! ([`StationaryConfig::gravity_gradient_per_s2`], integrating the height) and keep the
//! first period's gravity as the reference ([`GravityReference::FirstPeriod`]).
//!
//! **Edges** are refined to the sample ([`EdgeRefinement`], see `edges.rs`): each edge is
//! found again on blocks of a few samples against a reference two windows inside the
//! period, and moved a guard away from the motion, so a period neither reaches into the
//! end of an arrival nor into the start of a departure (a ZUPT while the cage still
//! moves at centimetres per second corrupts the travel). On the simulator's sin²-ramped
//! shaft travels with the seed's IMU the edges lie 0.05–0.31 s inside the window where
//! the speed is zero (`tests/stop_detection.rs`). Motion below the detection limit (about
//! six times the scatter of a 50-ms block mean at rest, e.g. 2 mm/s² for the seed's IMU
//! at 200 Hz) is not seen: the speed at an edge stays below about 1 mm/s on such ramps,
//! and a re-seating of the cage smaller than the noise shows (under about 0.5 mm and
//! 0.5 mgon) counts as rest, so such a stop begins at the end of the arrival.
//!
//! **Time tags.** Samples pass a short re-ordering buffer ([`TimeOrder`]): swapped
//! samples are put back in order, duplicated samples and those arriving too late are dropped and
//! counted. An interval longer than 1.5 nominal intervals is a gap: the sample after it
//! carries either only its own interval's increments (data lost; the vertical speed is
//! carried across the gap with the mean of the accelerations on both sides) or, when its
//! velocity increment is as large as the gap implies, the whole gap's. A gap up to
//! [`StationaryConfig::max_bridged_gap_s`] inside a stationary period does not end it
//! (the period reports it); a longer one does (the cage may have moved unseen). Jittered
//! time tags (consecutive intervals anti-correlated, the increments regular) are
//! recognised on the first 100 intervals and every regular sample then counts as one
//! interval, so that the sub-block statistics do not see the jitter; otherwise a sample
//! weighs its own interval (a logger whose intervals truly vary).
//!
//! Memory: a ring of the last ≈ 10 s of samples for the edges and a few windows; the
//! periods and gaps found.

mod edges;

use super::ImuSample;
use super::time_order::{TimeOrder, TimeOrderCounts};
use edges::{Entry, Reference, Scan, Settings};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use utoipa::ToSchema;

/// Which gravity the vertical-speed integral compares the specific force with.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, ToSchema)]
#[serde(rename_all = "snake_case")]
pub enum GravityReference {
    /// The mean of the last stationary period (any recording).
    #[default]
    EveryPeriod,
    /// The mean of the first stationary period, kept: in a shaft, the alignment's
    /// (a slow final approach to a stop would bias a re-estimate).
    FirstPeriod,
}

/// How the edges of a period are refined (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
#[serde(default)]
pub struct EdgeRefinement {
    /// Refine at all (otherwise edges have the windows' resolution).
    pub enabled: bool,
    /// Length of a test block (s).
    pub block_s: f64,
    /// A block this many σ from the reference is motion.
    pub threshold_sd: f64,
    /// Blocks next to it beyond this many σ are the motion's onset.
    pub continuation_sd: f64,
    /// The edge moves this far from the motion (s).
    pub guard_s: f64,
    /// How long before a departure detected by the windows the motion may already have
    /// begun unnoticed by them (s): the end's reference is taken before it.
    pub onset_lookback_s: f64,
    /// Floor of the scatter of a block's mean angular rate (rad/s), for noiseless data.
    pub min_rate_sd_rad_s: f64,
    /// Floor of the scatter of a block's mean specific force (m/s²).
    pub min_specific_force_sd_mps2: f64,
}

impl Default for EdgeRefinement {
    fn default() -> Self {
        EdgeRefinement {
            enabled: true,
            block_s: 0.05,
            threshold_sd: 6.0,
            continuation_sd: 3.0,
            guard_s: 0.2,
            onset_lookback_s: 4.0,
            min_rate_sd_rad_s: 5e-7,
            min_specific_force_sd_mps2: 2e-4,
        }
    }
}

/// Thresholds of the detector. The defaults suit navigation-grade IMUs in a shaft cage.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StationaryConfig {
    /// Length of a classification window (s).
    pub window_s: f64,
    /// Sub-blocks per window over which the specific-force spread is measured.
    pub blocks_per_window: usize,
    /// Shortest period reported (s).
    pub min_duration_s: f64,
    /// Largest mean angular rate of a quiet window (rad/s).
    pub max_rate_rad_s: f64,
    /// Largest standard deviation of the sub-block specific-force magnitudes (m/s²).
    pub max_specific_force_sd_mps2: f64,
    /// Largest integrated vertical speed of a stationary window (m/s).
    pub max_vertical_speed_mps: f64,
    /// Largest integrated vertical speed of a stationary window as a fraction of the peak
    /// speed since the last stationary window, when that is larger than
    /// `max_vertical_speed_mps`.
    #[serde(default = "default_speed_fraction")]
    pub max_vertical_speed_fraction: f64,
    /// Which gravity the vertical speed is integrated against.
    #[serde(default)]
    pub gravity_reference: GravityReference,
    /// Change of gravity with height (m/s² per m, negative: the free-air gradient is
    /// −3.086e-6), followed by integrating the height; 0 ignores it.
    #[serde(default)]
    pub gravity_gradient_per_s2: f64,
    /// Refinement of the period edges.
    #[serde(default)]
    pub edges: EdgeRefinement,
    /// Longest gap inside a period that does not end it (s).
    #[serde(default = "default_max_bridged_gap")]
    pub max_bridged_gap_s: f64,
    /// Samples arriving up to this many places early are put back in order.
    #[serde(default = "default_reorder_depth")]
    pub reorder_depth: usize,
}

fn default_speed_fraction() -> f64 {
    0.05
}

fn default_max_bridged_gap() -> f64 {
    2.0
}

fn default_reorder_depth() -> usize {
    16
}

impl Default for StationaryConfig {
    fn default() -> Self {
        StationaryConfig {
            window_s: 1.0,
            blocks_per_window: 10,
            min_duration_s: 10.0,
            max_rate_rad_s: 0.1_f64.to_radians(),
            max_specific_force_sd_mps2: 0.05,
            max_vertical_speed_mps: 0.2,
            max_vertical_speed_fraction: default_speed_fraction(),
            gravity_reference: GravityReference::EveryPeriod,
            gravity_gradient_per_s2: 0.0,
            edges: EdgeRefinement::default(),
            max_bridged_gap_s: default_max_bridged_gap(),
            reorder_depth: default_reorder_depth(),
        }
    }
}

/// A stationary period found in the data.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StationaryPeriod {
    /// Start time (s, file time base): the time tag of the last sample before the period
    /// (its interval ends where the rest begins).
    pub start_s: f64,
    /// End time (s, file time base): the time tag of the period's last sample.
    pub end_s: f64,
    /// Index of the first sample of the period (0-based, in the order pushed).
    pub start_index: u64,
    /// Index of the last sample of the period.
    pub end_index: u64,
    /// Mean specific-force magnitude over the period (m/s²): the local gravity, biased by
    /// the accelerometers.
    pub mean_specific_force_mps2: f64,
    /// Mean angular-rate magnitude over the period (rad/s): about the Earth rate's
    /// component seen by the gyros, plus their biases.
    pub mean_rate_rad_s: f64,
    /// Gaps inside the period that it bridges.
    #[serde(default)]
    pub bridged_gaps: u64,
    /// Their total length (s).
    #[serde(default)]
    pub bridged_gap_s: f64,
}

impl StationaryPeriod {
    /// Duration (s).
    pub fn duration_s(&self) -> f64 {
        self.end_s - self.start_s
    }
}

/// A gap in the time tags as the detector saw it (after re-ordering).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct TimeGap {
    /// Time of the last sample before the gap (s).
    pub start_s: f64,
    /// Time of the first sample after it (s).
    pub end_s: f64,
    /// Index (in the order pushed) of the first sample after it.
    pub record_index: u64,
    /// Samples missing at the nominal rate; 0 when the sample after the gap carries the
    /// increments over the whole gap.
    pub missing_samples: u64,
    /// The stationary period that bridges it (index into the periods found), if any.
    pub in_period: Option<usize>,
}

/// Everything the detector found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, ToSchema)]
pub struct StationaryReport {
    /// The stationary periods.
    pub periods: Vec<StationaryPeriod>,
    /// Every gap, bridged or not.
    pub gaps: Vec<TimeGap>,
    /// Duplicated, re-sorted and dropped samples.
    pub time_order: TimeOrderCounts,
    /// The nominal sample interval found (s).
    pub nominal_interval_s: Option<f64>,
}

/// One classified window, for detectors built on this one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowStats {
    /// Time of the last sample before the window (s).
    pub start_s: f64,
    /// Time of its last sample (s).
    pub end_s: f64,
    /// Mean angular rate about the window's own specific-force direction (rad/s).
    pub vertical_rate_rad_s: f64,
    /// Whether it was classified stationary.
    pub stationary: bool,
}

/// Increments summed over a span, with its weight in nominal intervals.
#[derive(Clone, Copy, Debug, Default)]
struct Sums {
    dtheta: Vector3<f64>,
    dv: Vector3<f64>,
    weight: f64,
}

impl Sums {
    fn add(&mut self, o: &Sums) {
        self.dtheta += o.dtheta;
        self.dv += o.dv;
        self.weight += o.weight;
    }
}

/// A completed window.
#[derive(Clone, Copy, Debug)]
struct Window {
    first_seq: u64,
    last_seq: u64,
    start_s: f64,
    end_s: f64,
    sums: Sums,
}

#[derive(Clone, Debug)]
struct OpenPeriod {
    /// Last sample before the period (its time is the start).
    start_seq: u64,
    start_s: f64,
    /// Index (in the order pushed) of the period's first sample.
    start_index: u64,
    start_refined: bool,
    /// Last sample of the last stationary window.
    end_seq: u64,
    end_s: f64,
    /// Windows not yet known to lie inside the refined period, oldest first.
    pending: VecDeque<Window>,
    /// Windows known to lie inside.
    confirmed: Sums,
    /// All windows as classified (for the gravity reference).
    classified: Sums,
    windows: usize,
    gaps: Vec<usize>,
}

/// The sample clock. A sample's weight is the number of nominal intervals it spans, in
/// one unit for the whole record (sums of increments per unit weight must stay
/// comparable from the first stop to the last): either the tags jitter about a regular
/// grid — consecutive intervals anti-correlated, −0.5 for white jitter — and every regular
/// sample weighs 1, one mean interval; or the intervals are what they say, and a sample
/// weighs its interval over the median of the first ones. Decided once, on the first
/// intervals.
#[derive(Clone, Copy, Debug, Default)]
struct Clock {
    /// Median of the first intervals (s).
    unit_s: f64,
    jitters: bool,
    regular_sum_s: f64,
    regular_count: f64,
}

impl Clock {
    fn new(intervals: &[f64]) -> Option<Clock> {
        let mut sorted: Vec<f64> = intervals.iter().copied().filter(|d| *d > 0.0).collect();
        if sorted.is_empty() {
            return None;
        }
        sorted.sort_by(f64::total_cmp);
        let unit_s = sorted[sorted.len() / 2];
        let regular: Vec<f64> = intervals
            .iter()
            .copied()
            .filter(|d| *d > 0.5 * unit_s && *d < 1.5 * unit_s)
            .collect();
        let mean = regular.iter().sum::<f64>() / regular.len().max(1) as f64;
        let d: Vec<f64> = regular.iter().map(|x| x - mean).collect();
        let lag0: f64 = d.iter().map(|x| x * x).sum();
        let lag1: f64 = d.windows(2).map(|w| w[0] * w[1]).sum();
        Some(Clock {
            unit_s,
            jitters: lag0 > 0.0 && lag1 < -0.25 * lag0,
            regular_sum_s: 0.0,
            regular_count: 0.0,
        })
    }

    fn observe_regular(&mut self, dt: f64) {
        self.regular_sum_s += dt;
        self.regular_count += 1.0;
    }

    /// The mean regular interval so far (s).
    fn mean_s(&self) -> f64 {
        if self.regular_count >= 32.0 {
            self.regular_sum_s / self.regular_count
        } else {
            self.unit_s
        }
    }

    /// Seconds per unit of weight.
    fn seconds_per_weight(&self) -> f64 {
        if self.jitters {
            self.mean_s()
        } else {
            self.unit_s
        }
    }
}

/// Samples held back until the nominal interval is known (and whether the tags jitter).
const WARM_UP: usize = 101;

/// Streaming detector: [`push`](Self::push) every sample in file order, then
/// [`finish`](Self::finish) or [`finish_report`](Self::finish_report).
#[derive(Clone, Debug)]
pub struct StationaryDetector {
    config: StationaryConfig,
    order: TimeOrder,
    next_index: u64,
    warm_up: Vec<(u64, ImuSample)>,
    clock: Option<Clock>,
    previous_s: Option<f64>,
    seq: u64,
    ring: VecDeque<Entry>,
    ring_capacity: usize,
    window_weight: f64,
    block_weight: f64,
    window: Sums,
    window_first_seq: u64,
    window_start_s: f64,
    block: Sums,
    block_force: Vec<f64>,
    // The vertical channel.
    up_b: Option<Vector3<f64>>,
    gravity_per_weight: Option<f64>,
    gravity_frozen: bool,
    vertical_speed_mps: f64,
    peak_speed_mps: f64,
    height_m: f64,
    last_block_accel: Option<f64>,
    pending_gap_weight: f64,
    typical_dv: Option<f64>,
    open: Option<OpenPeriod>,
    periods: Vec<StationaryPeriod>,
    gaps: Vec<TimeGap>,
    window_log: Option<Vec<WindowStats>>,
}

impl StationaryDetector {
    /// A detector with the given thresholds.
    pub fn new(config: StationaryConfig) -> Self {
        StationaryDetector {
            config,
            order: TimeOrder::new(config.reorder_depth),
            next_index: 0,
            warm_up: Vec::with_capacity(WARM_UP),
            clock: None,
            previous_s: None,
            seq: 0,
            ring: VecDeque::new(),
            ring_capacity: 0,
            window_weight: 0.0,
            block_weight: 0.0,
            window: Sums::default(),
            window_first_seq: 1,
            window_start_s: 0.0,
            block: Sums::default(),
            block_force: Vec::with_capacity(config.blocks_per_window + 1),
            up_b: None,
            gravity_per_weight: None,
            gravity_frozen: false,
            vertical_speed_mps: 0.0,
            peak_speed_mps: 0.0,
            height_m: 0.0,
            last_block_accel: None,
            pending_gap_weight: 0.0,
            typical_dv: None,
            open: None,
            periods: Vec::new(),
            gaps: Vec::new(),
            window_log: None,
        }
    }

    /// A detector that also keeps every classified window for
    /// [`take_windows`](Self::take_windows).
    pub fn with_window_log(config: StationaryConfig) -> Self {
        StationaryDetector {
            window_log: Some(Vec::new()),
            ..StationaryDetector::new(config)
        }
    }

    /// The windows classified since the last call (with [`with_window_log`]).
    ///
    /// [`with_window_log`]: Self::with_window_log
    pub fn take_windows(&mut self) -> Vec<WindowStats> {
        self.window_log
            .as_mut()
            .map(std::mem::take)
            .unwrap_or_default()
    }

    /// Feed the next sample, in file order. Out-of-order samples are put back in order,
    /// duplicated samples dropped (see [`TimeOrder`]).
    pub fn push(&mut self, sample: &ImuSample) {
        let index = self.next_index;
        self.next_index += 1;
        if let Some((i, s)) = self.order.push(index, *sample) {
            self.accept(i, s);
        }
    }

    /// The periods closed so far (a period still open is not among them).
    pub fn periods(&self) -> &[StationaryPeriod] {
        &self.periods
    }

    /// Close the last period and return all periods of at least the minimum duration.
    pub fn finish(self) -> Vec<StationaryPeriod> {
        self.finish_report().periods
    }

    /// Close the last period and return everything found.
    pub fn finish_report(mut self) -> StationaryReport {
        let rest: Vec<(u64, ImuSample)> = self.order.drain().collect();
        for (i, s) in rest {
            self.accept(i, s);
        }
        if self.clock.is_none() {
            self.start_clock();
        }
        if self.clock.is_some() {
            self.close_period(Bound::End);
        }
        StationaryReport {
            periods: self.periods,
            gaps: self.gaps,
            time_order: self.order.counts(),
            nominal_interval_s: self.clock.map(|c| c.mean_s()),
        }
    }

    fn accept(&mut self, index: u64, sample: ImuSample) {
        if self.clock.is_none() {
            self.warm_up.push((index, sample));
            if self.warm_up.len() >= WARM_UP {
                self.start_clock();
            }
            return;
        }
        self.process(index, sample);
    }

    /// Fix the nominal interval from the held samples, then process them.
    fn start_clock(&mut self) {
        let intervals: Vec<f64> = self
            .warm_up
            .windows(2)
            .map(|w| w[1].1.time_s - w[0].1.time_s)
            .collect();
        let Some(clock) = Clock::new(&intervals) else {
            return;
        };
        let nominal = clock.unit_s;
        self.clock = Some(clock);
        let e = &self.config.edges;
        let window = self.config.window_s.max(nominal);
        self.window_weight = (window / nominal).round().max(1.0);
        self.block_weight = (self.window_weight / self.config.blocks_per_window.max(1) as f64)
            .round()
            .max(1.0);
        // The start's reference lies `onset_lookback_s` + two windows into the period, and
        // the scan goes a few windows back from there.
        let span_s = 2.0 * e.onset_lookback_s + 6.0 * window;
        // Bounded whatever the time tags claim the rate is.
        self.ring_capacity = ((span_s / nominal).ceil() as usize).clamp(64, 1 << 18) + 2;
        for (i, s) in std::mem::take(&mut self.warm_up) {
            self.process(i, s);
        }
    }

    /// Seconds per unit of weight (about the nominal interval).
    fn nominal(&self) -> f64 {
        self.clock.map_or(1.0, |c| c.seconds_per_weight())
    }

    fn process(&mut self, index: u64, s: ImuSample) {
        let Some(previous) = self.previous_s.replace(s.time_s) else {
            // The first sample's increments end an interval of unknown start: its time
            // starts the record.
            self.push_ring(Entry {
                seq: 0,
                index,
                time_s: s.time_s,
                weight: 0.0,
                dtheta: Vector3::zeros(),
                dv: Vector3::zeros(),
                gap_before_s: 0.0,
            });
            self.window_start_s = s.time_s;
            return;
        };
        let dt = s.time_s - previous;
        let nominal = self.nominal();
        let ratio = dt / nominal;
        let mut gap_before_s = 0.0;
        let weight = if ratio < 1.5 {
            let clock = self.clock.as_mut().expect("started");
            if ratio > 0.5 {
                clock.observe_regular(dt);
            }
            if ratio > 0.5 && clock.jitters {
                1.0
            } else {
                ratio
            }
        } else {
            gap_before_s = dt;
            // Lost data, or one sample carrying the whole interval?
            let spanning = self
                .typical_dv
                .is_some_and(|typical| s.delta_velocity_mps.norm() > 0.5 * (1.0 + ratio) * typical);
            let missing = if spanning {
                0
            } else {
                (ratio.round() as u64).saturating_sub(1)
            };
            self.gaps.push(TimeGap {
                start_s: previous,
                end_s: s.time_s,
                record_index: index,
                missing_samples: missing,
                in_period: None,
            });
            if dt > self.config.max_bridged_gap_s {
                if self.block.weight > 0.0 {
                    self.complete_block();
                }
                self.close_period(Bound::Gap);
                // What comes after starts afresh: at the start of this sample's interval
                // when the data in between is lost.
                self.restart_window(if spanning {
                    previous
                } else {
                    s.time_s - nominal
                });
            } else if let Some(open) = &mut self.open {
                open.gaps.push(self.gaps.len() - 1);
            }
            if spanning {
                ratio
            } else {
                self.pending_gap_weight += ratio - 1.0;
                1.0
            }
        };
        self.seq += 1;
        self.push_ring(Entry {
            seq: self.seq,
            index,
            time_s: s.time_s,
            weight,
            dtheta: s.delta_theta_rad,
            dv: s.delta_velocity_mps,
            gap_before_s,
        });
        let sums = Sums {
            dtheta: s.delta_theta_rad,
            dv: s.delta_velocity_mps,
            weight,
        };
        self.window.add(&sums);
        self.block.add(&sums);
        let window_done = self.window.weight >= self.window_weight - 1e-9;
        // A window ends with its last block, however the weights fell: no increment may
        // escape the vertical-speed integral.
        if self.block.weight >= self.block_weight - 1e-9 || (window_done && self.block.weight > 0.0)
        {
            self.complete_block();
        }
        if window_done {
            self.complete_window(s.time_s);
        }
    }

    fn push_ring(&mut self, e: Entry) {
        self.ring.push_back(e);
        while self.ring.len() > self.ring_capacity.max(1) {
            self.ring.pop_front();
        }
    }

    fn restart_window(&mut self, start_s: f64) {
        self.window = Sums::default();
        self.block = Sums::default();
        self.block_force.clear();
        self.window_start_s = start_s;
        self.window_first_seq = self.seq + 1;
    }

    fn complete_block(&mut self) {
        let b = self.block;
        self.block = Sums::default();
        let nominal = self.nominal();
        self.block_force.push(b.dv.norm() / (b.weight * nominal));
        self.typical_dv = Some(b.dv.norm() / b.weight);
        let (Some(up), Some(g)) = (self.up_b, self.gravity_per_weight) else {
            return;
        };
        // Gravity at the integrated height, per nominal interval.
        let g_here = g * (1.0 + self.config.gravity_gradient_per_s2 * nominal / g * self.height_m);
        let accel = b.dv.dot(&up) / b.weight - g_here;
        if self.pending_gap_weight > 0.0 {
            let before = self.last_block_accel.unwrap_or(accel);
            self.vertical_speed_mps += 0.5 * (before + accel) * self.pending_gap_weight;
            self.pending_gap_weight = 0.0;
        }
        let previous = self.vertical_speed_mps;
        self.vertical_speed_mps += accel * b.weight;
        self.height_m += 0.5 * (previous + self.vertical_speed_mps) * b.weight * nominal;
        self.last_block_accel = Some(accel);
    }

    fn complete_window(&mut self, end_s: f64) {
        let w = Window {
            first_seq: self.window_first_seq,
            last_seq: self.seq,
            start_s: self.window_start_s,
            end_s,
            sums: self.window,
        };
        let nominal = self.nominal();
        let duration = w.sums.weight * nominal;
        let rate = w.sums.dtheta.norm() / duration;
        let spread = standard_deviation(&self.block_force);
        let quiet =
            rate <= self.config.max_rate_rad_s && spread <= self.config.max_specific_force_sd_mps2;
        self.peak_speed_mps = self.peak_speed_mps.max(self.vertical_speed_mps.abs());
        let speed_limit = self
            .config
            .max_vertical_speed_mps
            .max(self.config.max_vertical_speed_fraction * self.peak_speed_mps);
        let known = self.gravity_per_weight.is_some();
        let stationary = quiet && (!known || self.vertical_speed_mps.abs() <= speed_limit);
        if let Some(log) = &mut self.window_log {
            let force = w.sums.dv.norm();
            let vertical = if force > 0.0 {
                w.sums.dtheta.dot(&(w.sums.dv / force)) / duration
            } else {
                0.0
            };
            log.push(WindowStats {
                start_s: w.start_s,
                end_s: w.end_s,
                vertical_rate_rad_s: vertical,
                stationary,
            });
        }
        self.restart_window(end_s);
        if !stationary {
            self.close_period(Bound::Motion);
            return;
        }
        self.vertical_speed_mps = 0.0;
        self.peak_speed_mps = 0.0;
        self.pending_gap_weight = 0.0;
        let first_index = self
            .position(w.first_seq)
            .map_or(w.first_seq, |p| self.ring[p].index);
        let open = self.open.get_or_insert_with(|| OpenPeriod {
            start_seq: w.first_seq - 1,
            start_s: w.start_s,
            start_index: first_index,
            start_refined: false,
            end_seq: w.last_seq,
            end_s: w.end_s,
            pending: VecDeque::new(),
            confirmed: Sums::default(),
            classified: Sums::default(),
            windows: 0,
            gaps: Vec::new(),
        });
        open.end_seq = w.last_seq;
        open.end_s = w.end_s;
        open.windows += 1;
        open.classified.add(&w.sums);
        open.pending.push_back(w);
        let windows = open.windows;
        if windows == self.start_reference_windows() + 2 {
            self.refine_start();
        }
        let keep = self.start_reference_windows() + 4;
        if let Some(open) = &mut self.open
            && open.start_refined
        {
            while open.pending.len() > keep {
                let w = open.pending.pop_front().expect("non-empty");
                open.confirmed.add(&w.sums);
            }
        }
    }

    /// Windows between a period's first and its start's reference: a slow approach may
    /// pass the window test for as long as a departure's onset.
    fn start_reference_windows(&self) -> usize {
        (self.config.edges.onset_lookback_s / self.config.window_s).ceil() as usize
    }

    fn settings(&self) -> Settings {
        let nominal = self.nominal();
        let e = &self.config.edges;
        Settings {
            block: ((e.block_s / nominal).round() as usize).max(1),
            hi: e.threshold_sd,
            lo: e.continuation_sd,
            floor_dtheta: e.min_rate_sd_rad_s * nominal,
            floor_dv: e.min_specific_force_sd_mps2 * nominal,
        }
    }

    fn position(&self, seq: u64) -> Option<usize> {
        let front = self.ring.front()?.seq;
        (seq >= front && seq <= self.ring.back()?.seq).then(|| (seq - front) as usize)
    }

    fn guard_samples(&self) -> usize {
        (self.config.edges.guard_s / self.nominal()).round() as usize
    }

    /// Refine the open period's start against two windows `onset_lookback_s` into it (or
    /// the latest it has).
    fn refine_start(&mut self) {
        let Some(open) = &self.open else { return };
        if open.start_refined {
            return;
        }
        let windows: Vec<Window> = open.pending.iter().copied().collect();
        let mut start = (open.start_seq, open.start_s, open.start_index);
        if self.config.edges.enabled && !windows.is_empty() {
            let k = self.start_reference_windows();
            let n = windows.len();
            let reference = if n >= k + 2 {
                &windows[k..k + 2]
            } else if n >= 2 {
                &windows[n - 2..]
            } else {
                &windows[..]
            };
            let settings = self.settings();
            let first = self.position(reference[0].first_seq);
            let last = self.position(reference[reference.len() - 1].last_seq);
            if let (Some(first), Some(last)) = (first, last)
                && let Some(r) = Reference::new(&self.ring, first, last, &settings)
                && first > 0
            {
                let front_is_record_start = self.ring[0].seq == 0;
                let scan = edges::scan_back(
                    &self.ring,
                    &r,
                    &settings,
                    first - 1,
                    0,
                    front_is_record_start,
                    self.config.max_bridged_gap_s,
                );
                let guard = self.guard_samples();
                let at = match scan {
                    Scan::Motion(p) => Some((p + guard).min(first - 1)),
                    Scan::Bounded(p) => Some(p),
                    Scan::Nothing => None,
                };
                if let Some(p) = at {
                    let next = self
                        .ring
                        .get(p + 1)
                        .map_or(self.ring[p].index + 1, |e| e.index);
                    start = (self.ring[p].seq, self.ring[p].time_s, next);
                }
            }
        }
        let open = self.open.as_mut().expect("open");
        open.start_seq = start.0;
        open.start_s = start.1;
        open.start_index = start.2;
        open.start_refined = true;
        let start_s = start.1;
        open.pending.retain(|w| w.start_s >= start_s - 1e-9);
    }

    /// Close the open period at its refined end, bounded by motion seen by the windows, a
    /// long gap, or the record's end.
    fn close_period(&mut self, bound: Bound) {
        if self.open.is_none() {
            return;
        }
        self.refine_start();
        let Some(mut open) = self.open.take() else {
            return;
        };
        let mut end = (open.end_seq, open.end_s);
        if self.config.edges.enabled {
            let settings = self.settings();
            let lookback_s = self.config.edges.onset_lookback_s;
            let inside: Vec<Window> = open.pending.iter().copied().collect();
            let early: Vec<&Window> = inside
                .iter()
                .filter(|w| w.end_s <= open.end_s - lookback_s + 1e-9)
                .collect();
            let reference: Vec<&Window> = if early.len() >= 2 {
                early[early.len() - 2..].to_vec()
            } else if !early.is_empty() {
                early
            } else {
                inside.iter().take(2).collect()
            };
            let positions = reference
                .first()
                .zip(reference.last())
                .and_then(|(a, b)| Some((self.position(a.first_seq)?, self.position(b.last_seq)?)));
            if let Some((first, last)) = positions
                && let Some(r) = Reference::new(&self.ring, first, last, &settings)
                && last + 1 < self.ring.len()
            {
                let scan = edges::scan_forward(
                    &self.ring,
                    &r,
                    &settings,
                    last + 1,
                    self.ring.len() - 1,
                    bound != Bound::Motion,
                    self.config.max_bridged_gap_s,
                );
                let guard = self.guard_samples();
                let at = match scan {
                    Scan::Motion(p) => Some(p.saturating_sub(1 + guard).max(last)),
                    Scan::Bounded(p) => Some(p),
                    Scan::Nothing => None,
                };
                if let Some(p) = at {
                    end = (self.ring[p].seq, self.ring[p].time_s);
                }
            } else if bound != Bound::Motion
                && let Some(e) = self.ring.back()
            {
                end = (e.seq, e.time_s);
            }
        }
        let (start_seq, start_s) = (open.start_seq, open.start_s);
        let (end_seq, end_s) = end;
        for w in open.pending.drain(..) {
            if w.end_s <= end_s + 1e-9 {
                open.confirmed.add(&w.sums);
            }
        }
        let kept = end_s - start_s >= self.config.min_duration_s && end_seq > start_seq;
        let stats = if open.confirmed.weight > 0.0 {
            open.confirmed
        } else {
            open.classified
        };
        let nominal = self.nominal();
        // The vertical and gravity of the period at rest (its refined edges keep the end
        // of an arrival and the start of a departure out), reduced to the height origin.
        // A period too short to report still gives the first reference, until a reported
        // one replaces it.
        let update = kept || self.gravity_per_weight.is_none();
        if update && !self.gravity_frozen && stats.weight > 0.0 && stats.dv.norm() > 0.0 {
            let g = stats.dv.norm() / stats.weight;
            self.up_b = Some(stats.dv / stats.dv.norm());
            self.gravity_per_weight =
                Some(g / (1.0 + self.config.gravity_gradient_per_s2 * nominal / g * self.height_m));
            self.gravity_frozen =
                kept && self.config.gravity_reference == GravityReference::FirstPeriod;
        }
        // The integrated height is the vertical channel's unstable solution: an error in
        // it changes gravity with the same sign as the error (free-air gradient), so over
        // hundreds of travels it grows until stops look like motion (a 60-h record lost a
        // quarter of its stops). At rest the measured gravity tells the height directly;
        // taking it there bounds the error by the period's noise and bias instead, and
        // also follows a drifting accelerometer bias along the vertical.
        if kept
            && self.gravity_frozen
            && self.config.gravity_gradient_per_s2 != 0.0
            && stats.weight > 0.0
            && let Some(reference) = self.gravity_per_weight
        {
            let measured = stats.dv.norm() / stats.weight;
            let per_m = self.config.gravity_gradient_per_s2 * nominal / reference;
            self.height_m = (measured / reference - 1.0) / per_m;
        }
        if bound == Bound::Motion {
            self.integrate_since(end_seq);
        }
        if !kept {
            return;
        }
        let duration = stats.weight * nominal;
        let end_index = self
            .position(end_seq)
            .map_or(end_seq, |p| self.ring[p].index);
        let number = self.periods.len();
        let mut bridged_gap_s = 0.0;
        let mut bridged = 0;
        for &g in &open.gaps {
            let gap = &mut self.gaps[g];
            if gap.start_s >= start_s && gap.end_s <= end_s {
                gap.in_period = Some(number);
                bridged += 1;
                bridged_gap_s += gap.end_s - gap.start_s;
            }
        }
        self.periods.push(StationaryPeriod {
            start_s,
            end_s,
            start_index: open.start_index,
            end_index,
            mean_specific_force_mps2: stats.dv.norm() / duration,
            mean_rate_rad_s: stats.dtheta.norm() / duration,
            bridged_gaps: bridged,
            bridged_gap_s,
        });
    }
}

impl StationaryDetector {
    /// Integrate the vertical speed again from the refined end of a period: windows
    /// classified stationary at the start of a departure reset it while the cage already
    /// moved.
    fn integrate_since(&mut self, end_seq: u64) {
        let (Some(up), Some(g), Some(from)) = (
            self.up_b,
            self.gravity_per_weight,
            self.position(end_seq + 1),
        ) else {
            return;
        };
        let nominal = self.nominal();
        let k = self.config.gravity_gradient_per_s2 * nominal / g;
        let (mut speed, mut height) = (0.0, self.height_m);
        for e in self.ring.range(from..) {
            let previous = speed;
            speed += e.dv.dot(&up) - g * (1.0 + k * height) * e.weight;
            height += 0.5 * (previous + speed) * e.weight * nominal;
        }
        // The block being filled is integrated when it completes.
        let open_block = self.block;
        speed -= open_block.dv.dot(&up) - g * (1.0 + k * height) * open_block.weight;
        self.vertical_speed_mps = speed;
        self.peak_speed_mps = speed.abs();
        self.height_m = height;
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Bound {
    /// A window saw motion.
    Motion,
    /// A gap too long to bridge.
    Gap,
    /// The record's end.
    End,
}

/// Detect the stationary periods of a complete sequence of samples.
pub fn detect_stationary<'a>(
    samples: impl IntoIterator<Item = &'a ImuSample>,
    config: StationaryConfig,
) -> Vec<StationaryPeriod> {
    let mut detector = StationaryDetector::new(config);
    for s in samples {
        detector.push(s);
    }
    detector.finish()
}

fn standard_deviation(values: &[f64]) -> f64 {
    if values.len() < 2 {
        return 0.0;
    }
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    const G: f64 = 9.806;
    const RATE_HZ: f64 = 200.0;

    /// A cage profile: rest, 2 s ramp to `speed`, constant speed, 2 s ramp down, rest.
    /// Vertical axis only (z down), so the specific force is (a − g) along z.
    fn shaft_run(rest_s: f64, speed: f64, cruise_s: f64) -> Vec<ImuSample> {
        let dt = 1.0 / RATE_HZ;
        let ramp_s = 2.0;
        let accel = speed / ramp_s;
        let total = 2.0 * rest_s + 2.0 * ramp_s + cruise_s;
        let n = (total * RATE_HZ).round() as usize;
        (0..=n)
            .map(|i| {
                let t = i as f64 * dt;
                let a_down = if t < rest_s {
                    0.0
                } else if t < rest_s + ramp_s {
                    accel
                } else if t < rest_s + ramp_s + cruise_s {
                    0.0
                } else if t < rest_s + 2.0 * ramp_s + cruise_s {
                    -accel
                } else {
                    0.0
                };
                ImuSample {
                    time_s: t,
                    delta_theta_rad: Vector3::new(1e-7, 0.0, 5e-8),
                    delta_velocity_mps: Vector3::new(0.0, 0.0, (a_down - G) * dt),
                    temperature_c: None,
                }
            })
            .collect()
    }

    #[test]
    fn finds_both_stops_and_not_the_constant_speed_travel() {
        let samples = shaft_run(30.0, 16.0, 45.0);
        let periods = detect_stationary(&samples, StationaryConfig::default());
        assert_eq!(periods.len(), 2, "{periods:?}");
        assert!(periods[0].start_s < 1.0 && (periods[0].end_s - 30.0).abs() <= 1.0);
        assert!((periods[1].start_s - 79.0).abs() <= 1.5, "{periods:?}");
        assert!((periods[0].mean_specific_force_mps2 - G).abs() < 1e-9);
    }

    /// Gravity along the travel 5 mm/s² larger than at the head (a deep shaft, or a gravity
    /// anomaly): the integrated speed is off by ≈ 0.26 m/s on arrival, more than the
    /// absolute threshold, and the foot stop must still be found.
    #[test]
    fn finds_the_foot_stop_where_gravity_differs() {
        let mut samples = shaft_run(30.0, 16.0, 48.0);
        let dt = 1.0 / RATE_HZ;
        for s in samples.iter_mut().filter(|s| s.time_s > 30.0) {
            s.delta_velocity_mps.z -= 5e-3 * dt;
        }
        let periods = detect_stationary(&samples, StationaryConfig::default());
        assert_eq!(periods.len(), 2, "{periods:?}");
        assert!((periods[1].start_s - 82.0).abs() <= 1.5, "{periods:?}");
    }

    /// Many round trips in an 800-m shaft whose gravity follows the free-air gradient,
    /// with a vertical accelerometer bias that drifts after the first stop gave the
    /// reference: the integrated height must not run away over the travels (the vertical
    /// channel's instability), or later stops look like motion.
    #[test]
    fn every_stop_found_over_many_round_trips() {
        const GRADIENT: f64 = -3.086e-6;
        let rate_hz = 100.0;
        let dt = 1.0 / rate_hz;
        let (rest_s, ramp_s, speed, depth_m, drift) = (30.0, 8.0, 10.0, 800.0, 3e-4);
        let cruise_s = depth_m / speed - ramp_s;
        let travel_s = 2.0 * ramp_s + cruise_s;
        let trips = 100;
        let cycle_s = 2.0 * (rest_s + travel_s);
        let n = ((trips as f64 * cycle_s + rest_s) * rate_hz) as usize;
        // 30 µg per hour of record, from the start (a warming unit).
        let bias = |t: f64| drift * t / 3600.0;
        // Downward speed in a travel that starts at `t0` (trapezoid).
        let profile = |t: f64| -> (f64, f64) {
            let accel = speed / ramp_s;
            if t < ramp_s {
                (accel, 0.5 * accel * t * t)
            } else if t < ramp_s + cruise_s {
                (0.0, 0.5 * speed * ramp_s + speed * (t - ramp_s))
            } else if t < travel_s {
                let u = travel_s - t;
                (-accel, depth_m - 0.5 * accel * u * u)
            } else {
                (0.0, depth_m)
            }
        };
        let samples: Vec<ImuSample> = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                let phase = t % cycle_s;
                let (a_down, depth) = if phase < rest_s {
                    (0.0, 0.0)
                } else if phase < rest_s + travel_s {
                    profile(phase - rest_s)
                } else if phase < 2.0 * rest_s + travel_s {
                    (0.0, depth_m)
                } else {
                    let (a, d) = profile(phase - 2.0 * rest_s - travel_s);
                    (-a, depth_m - d)
                };
                let g = G - GRADIENT * depth;
                // Guide-rail vibration while the cage moves (the detector's cue for motion
                // before the vertical channel has its first reference).
                let moving = phase >= rest_s && phase < rest_s + travel_s
                    || phase >= 2.0 * rest_s + travel_s;
                let vibration = if moving {
                    0.1 * (2.0 * std::f64::consts::PI * 2.3 * t).sin()
                } else {
                    0.0
                };
                ImuSample {
                    time_s: t,
                    delta_theta_rad: Vector3::new(1e-7, 0.0, 5e-8),
                    delta_velocity_mps: Vector3::new(
                        0.0,
                        0.0,
                        (a_down + vibration - g + bias(t)) * dt,
                    ),
                    temperature_c: None,
                }
            })
            .collect();
        let config = StationaryConfig {
            max_vertical_speed_mps: 0.2,
            gravity_reference: GravityReference::FirstPeriod,
            gravity_gradient_per_s2: GRADIENT,
            ..StationaryConfig::default()
        };
        let periods = detect_stationary(&samples, config);
        assert_eq!(periods.len(), 2 * trips + 1, "{:?}", periods.last());
        for (k, p) in periods.iter().enumerate() {
            let start = k as f64 * (rest_s + travel_s);
            assert!(
                (p.start_s - start).abs() < 1.0 || k == 0,
                "stop {k} starts at {} s, not {start} s",
                p.start_s
            );
        }
    }

    #[test]
    fn short_rests_are_not_reported() {
        let samples = shaft_run(5.0, 10.0, 20.0);
        assert!(detect_stationary(&samples, StationaryConfig::default()).is_empty());
    }

    #[test]
    fn rotation_breaks_a_period() {
        let mut samples = shaft_run(40.0, 0.0, 0.0);
        for s in samples
            .iter_mut()
            .filter(|s| (19.0..21.0).contains(&s.time_s))
        {
            s.delta_theta_rad.z = 1f64.to_radians() / RATE_HZ;
        }
        let periods = detect_stationary(&samples, StationaryConfig::default());
        assert_eq!(periods.len(), 2, "{periods:?}");
        assert!(periods[0].end_s <= 19.5 && periods[1].start_s >= 20.5);
    }

    /// Whatever the samples are, the detector does not panic and its periods are in
    /// order, disjoint and within the record.
    #[test]
    fn garbage_in_gives_ordered_periods_and_no_panic() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for case in 0..40 {
            let mut samples = shaft_run(15.0, 8.0, 5.0);
            for s in samples.iter_mut() {
                match rng.random_range(0..200) {
                    0 => s.time_s = f64::NAN,
                    1 => s.time_s -= 0.05,
                    2 => s.delta_velocity_mps.x = f64::NAN,
                    3 => s.time_s += rng.random_range(0.0..3.0),
                    4 => s.delta_theta_rad.z = 1e3,
                    _ => {}
                }
            }
            if case % 3 == 0 {
                let n = samples.len();
                samples.swap(n / 3, n / 3 + 1);
                let copy = samples[n / 2];
                samples.insert(n / 2, copy);
            }
            let mut d = StationaryDetector::with_window_log(StationaryConfig::default());
            for s in &samples {
                d.push(s);
            }
            let _ = d.take_windows();
            let report = d.finish_report();
            for p in &report.periods {
                assert!(p.end_s > p.start_s, "{p:?}");
            }
            for w in report.periods.windows(2) {
                assert!(w[1].start_s >= w[0].end_s, "{:?}", report.periods);
            }
        }
        // Nothing, one sample, identical times.
        assert!(detect_stationary(&[], StationaryConfig::default()).is_empty());
        let one = shaft_run(0.0, 0.0, 0.0);
        assert!(detect_stationary(&one[..1], StationaryConfig::default()).is_empty());
        let same: Vec<ImuSample> = (0..500).map(|_| one[0]).collect();
        assert!(detect_stationary(&same, StationaryConfig::default()).is_empty());
    }

    #[test]
    fn a_gap_inside_a_rest_is_bridged_and_the_stop_after_a_travel_gap_found() {
        let mut samples = shaft_run(30.0, 16.0, 45.0);
        // 0.5 s missing at 15 s (at rest) and at 50 s (cruising).
        samples.retain(|s| !(15.0 < s.time_s && s.time_s <= 15.5));
        samples.retain(|s| !(50.0 < s.time_s && s.time_s <= 50.5));
        let mut d = StationaryDetector::new(StationaryConfig::default());
        for s in &samples {
            d.push(s);
        }
        let report = d.finish_report();
        assert_eq!(report.periods.len(), 2, "{:?}", report.periods);
        assert_eq!(report.periods[0].bridged_gaps, 1);
        assert_eq!(report.gaps.len(), 2);
        assert_eq!(report.gaps[0].in_period, Some(0));
        assert_eq!(report.gaps[0].missing_samples, 100);
        assert_eq!(report.gaps[1].in_period, None);
        // Edges to the sample: the ramps start at 30 s and end at 79 s.
        let p = &report.periods;
        assert!(p[0].end_s <= 30.0 && p[0].end_s > 29.5, "{p:?}");
        assert!(p[1].start_s >= 79.0 && p[1].start_s < 79.5, "{p:?}");
    }

    /// Intervals that truly vary (±20 %, increments over the true intervals), unlike
    /// jitter: the samples weigh their intervals and the travel between the stops is
    /// still told from them.
    #[test]
    fn truly_irregular_intervals_are_weighed_by_their_length() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (rest, ramp, cruise, accel) = (30.0, 2.0, 45.0, 8.0);
        let a_down = |t: f64| {
            if t < rest || t >= rest + 2.0 * ramp + cruise {
                0.0
            } else if t < rest + ramp {
                accel
            } else if t < rest + ramp + cruise {
                0.0
            } else {
                -accel
            }
        };
        let (mut t, mut samples) = (0.0, Vec::new());
        while t < 2.0 * rest + 2.0 * ramp + cruise {
            let dt = 0.005 * rng.random_range(0.8..1.2);
            // Integrate exactly across the ramps' edges in fine steps.
            let steps = 50;
            let dv: f64 = (0..steps)
                .map(|i| (a_down(t + (i as f64 + 0.5) * dt / steps as f64) - G) * dt / steps as f64)
                .sum();
            t += dt;
            samples.push(ImuSample {
                time_s: t,
                delta_theta_rad: Vector3::new(1e-7, 0.0, 5e-8) * (dt / 0.005),
                delta_velocity_mps: Vector3::new(0.0, 0.0, dv),
                temperature_c: None,
            });
        }
        let periods = detect_stationary(&samples, StationaryConfig::default());
        assert_eq!(periods.len(), 2, "{periods:?}");
        assert!(
            periods[0].end_s <= rest && periods[0].end_s > rest - 0.5,
            "{periods:?}"
        );
        let arrival = rest + 2.0 * ramp + cruise;
        assert!(periods[1].start_s >= arrival && periods[1].start_s < arrival + 0.5);
    }
}
