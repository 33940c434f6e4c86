//! The figures surveyors look at, as [`Chart`] descriptions:
//! heading over depth per run with the means of descents and ascents (seed Fig. 7.13),
//! vertical speed over depth (Fig. 8.1), the horizontal track (Fig. 8.2), and ΔΨ per run
//! with its mean and σ band (Table 7.5 as a chart).

use super::chart::{Axis, BLACK, Band, Chart, DATA_COLOURS, GREY, Mark, Series};

/// Direction of a shaft travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TravelDirection {
    /// Head → foot (Abfahrt).
    Descent,
    /// Foot → head (Auffahrt).
    Ascent,
}

impl TravelDirection {
    fn word(self) -> &'static str {
        match self {
            TravelDirection::Descent => "descent",
            TravelDirection::Ascent => "ascent",
        }
    }
    /// Descents solid, ascents dashed: the two travels of a run share its colour.
    fn mark(self) -> Mark {
        match self {
            TravelDirection::Descent => Mark::Line,
            TravelDirection::Ascent => Mark::DashedLine,
        }
    }
}

/// One epoch of a travel, relative to the shaft head.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProfilePoint {
    /// Depth below the head station's plate position (m, positive down).
    pub depth_m: f64,
    /// Heading of the plate minus its heading at the head for this travel (mgon,
    /// clockwise positive): before departure for a descent, after arrival for an ascent.
    pub heading_change_mgon: f64,
    /// Vertical speed (m/s, positive down).
    pub vertical_speed_mps: f64,
    /// Vertical acceleration (m/s², positive down).
    pub vertical_acceleration_mps2: f64,
    /// East offset from the head position (m).
    pub east_m: f64,
    /// North offset from the head position (m).
    pub north_m: f64,
}

/// The epochs of one travel, in time order.
#[derive(Clone, Debug, PartialEq)]
pub struct TravelProfile {
    /// Run number of the protocol.
    pub run: u32,
    /// Descent or ascent.
    pub direction: TravelDirection,
    /// Epochs, in time order.
    pub points: Vec<ProfilePoint>,
}

impl TravelProfile {
    fn label(&self) -> String {
        format!("run {} {}", self.run, self.direction.word())
    }

    /// One colour per run (as the seed's Fig. 7.13 a), the direction in the dash.
    fn colour(&self) -> usize {
        (self.run as usize).saturating_sub(1) % DATA_COLOURS
    }

    fn series(&self, value: impl Fn(&ProfilePoint) -> (f64, f64)) -> Series {
        Series {
            label: self.label(),
            points: self.points.iter().map(value).collect(),
            mark: self.direction.mark(),
            colour: self.colour(),
            widen_px: 0,
        }
    }
}

/// The series of several travel profiles of one figure, the first drawn widest so that
/// runs that lie on top of each other (the same ride profile) remain visible.
fn run_series(
    profiles: &[TravelProfile],
    value: impl Fn(&ProfilePoint) -> (f64, f64) + Copy,
) -> Vec<Series> {
    let runs: Vec<u32> = {
        let mut r: Vec<u32> = profiles.iter().map(|p| p.run).collect();
        r.sort_unstable();
        r.dedup();
        r
    };
    profiles
        .iter()
        .map(|p| {
            let mut s = p.series(value);
            let later = runs.iter().filter(|&&r| r > p.run).count() as u32;
            s.widen_px = 3 * later;
            s
        })
        .collect()
}

/// A limit to draw as a vertical reference line, e.g. a ride's speed limit.
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    /// Legend text, e.g. "people ride (Seilfahrt) 12 m/s".
    pub label: String,
    /// Its value on the x axis.
    pub value: f64,
}

/// Vertical reference lines over the depth range of `profiles`, for the limits the data
/// come within half of (a 16 m/s line beside a 2 m/s ride says nothing).
fn limit_lines(
    profiles: &[TravelProfile],
    limits: &[Limit],
    x: impl Fn(&ProfilePoint) -> f64,
) -> Vec<Series> {
    let reach = profiles
        .iter()
        .flat_map(|p| p.points.iter())
        .map(|q| x(q).abs())
        .fold(0.0, f64::max);
    let depth = profiles
        .iter()
        .flat_map(|p| p.points.iter())
        .map(|q| q.depth_m)
        .fold(0.0, f64::max);
    limits
        .iter()
        .filter(|l| l.value.abs() <= 2.0 * reach)
        .map(|l| Series {
            label: l.label.clone(),
            points: vec![(l.value, 0.0), (l.value, depth)],
            mark: Mark::DashedLine,
            colour: GREY,
            widen_px: 0,
        })
        .collect()
}

/// Depth grid step (m) of the mean profiles: fine enough for the ~200 m waviness the seed
/// describes, coarse enough to average over the navigation's 1 Hz epochs at 16 m/s.
const MEAN_PROFILE_STEP_M: f64 = 5.0;

/// Heading relative to the head over depth, one line per travel, plus the mean of the
/// descents, the mean of the ascents and the mean of both (seed Fig. 7.13 a and b).
pub fn heading_over_depth(profiles: &[TravelProfile]) -> Chart {
    // The means first, below the runs, so that no run hides under them.
    let mut series: Vec<Series> = Vec::new();
    let heading = |q: &ProfilePoint| q.heading_change_mgon;
    let descents = mean_profile(profiles, TravelDirection::Descent, heading);
    let ascents = mean_profile(profiles, TravelDirection::Ascent, heading);
    let both = mean_of(&[&descents, &ascents]);
    for (label, points, mark, colour) in [
        ("mean of descents", descents, Mark::BoldLine, GREY),
        ("mean of ascents", ascents, Mark::DashedLine, GREY),
        ("mean of descents and ascents", both, Mark::BoldLine, BLACK),
    ] {
        if !points.is_empty() {
            series.push(Series {
                label: label.into(),
                points: points.into_iter().map(|(d, h)| (h, d)).collect(),
                mark,
                colour,
                widen_px: 2,
            });
        }
    }
    series.extend(
        profiles
            .iter()
            .map(|p| p.series(|q| (q.heading_change_mgon, q.depth_m))),
    );
    Chart {
        title: "Heading of the plate over depth".into(),
        x: Axis::new("heading change from the head", "mgon"),
        y: Axis::new("depth below head", "m").inverted(),
        series,
        bands: vec![],
        equal_aspect: false,
    }
}

/// Vertical speed over depth, one line per travel (seed Fig. 8.1), with the ride's speed
/// limits the data come near (both signs: descents are positive, ascents negative).
pub fn vertical_speed_over_depth(profiles: &[TravelProfile], limits: &[Limit]) -> Chart {
    let mut series = run_series(profiles, |q| (q.vertical_speed_mps, q.depth_m));
    let both_signs: Vec<Limit> = limits
        .iter()
        .flat_map(|l| {
            [
                l.clone(),
                Limit {
                    label: format!("{} (ascent)", l.label),
                    value: -l.value,
                },
            ]
        })
        .collect();
    series.extend(limit_lines(profiles, &both_signs, |q| q.vertical_speed_mps));
    Chart {
        title: "Vertical speed of the cage over depth".into(),
        x: Axis::new("vertical speed (down positive)", "m/s"),
        y: Axis::new("depth below head", "m").inverted(),
        series,
        bands: vec![],
        equal_aspect: false,
    }
}

/// Vertical acceleration over depth, one line per travel (the ride report of seed ch. 8),
/// with the acceleration limit when the operator set one.
pub fn vertical_acceleration_over_depth(profiles: &[TravelProfile], limits: &[Limit]) -> Chart {
    let mut series = run_series(profiles, |q| (q.vertical_acceleration_mps2, q.depth_m));
    series.extend(limit_lines(profiles, limits, |q| {
        q.vertical_acceleration_mps2
    }));
    Chart {
        title: "Vertical acceleration of the cage over depth".into(),
        x: Axis::new("vertical acceleration (down positive)", "m/s²"),
        y: Axis::new("depth below head", "m").inverted(),
        series,
        bands: vec![],
        equal_aspect: false,
    }
}

/// Horizontal track of the plate relative to the head, in millimetres, plan view with equal
/// scales (seed Fig. 8.2).
pub fn horizontal_track(profiles: &[TravelProfile]) -> Chart {
    Chart {
        title: "Horizontal track of the plate".into(),
        x: Axis::new("east offset from the head", "mm"),
        y: Axis::new("north offset from the head", "mm"),
        series: run_series(profiles, |q| (q.east_m * 1e3, q.north_m * 1e3)),
        bands: vec![],
        equal_aspect: true,
    }
}

/// ΔΨ (7.4) of one run for one reflector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunDeltaPsi {
    /// Run number.
    pub run: u32,
    /// ΔΨ = α_o + Ψ − α_u (gon).
    pub delta_psi_gon: f64,
    /// Whether screening excluded the run from the mean.
    pub excluded: bool,
}

/// The per-run ΔΨ of one reflector with the mean over the used runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ReflectorDeltaPsi {
    /// Reflector name, e.g. "plate mirror", "GAP1".
    pub reflector: String,
    /// One value per run.
    pub runs: Vec<RunDeltaPsi>,
    /// Mean over the used runs (gon).
    pub mean_gon: f64,
    /// Standard deviation of that mean (gon), (6.26).
    pub sd_mean_gon: f64,
}

/// ΔΨ per run for each reflector, with each reflector's mean and a ±σ_mean band: Table 7.5
/// as a chart. Excluded runs are drawn hollow.
pub fn delta_psi_per_run(reflectors: &[ReflectorDeltaPsi]) -> Chart {
    let mut series = Vec::new();
    let mut bands = Vec::new();
    for (i, r) in reflectors.iter().enumerate() {
        let colour = i;
        let used: Vec<(f64, f64)> = r
            .runs
            .iter()
            .filter(|v| !v.excluded)
            .map(|v| (f64::from(v.run), v.delta_psi_gon))
            .collect();
        let excluded: Vec<(f64, f64)> = r
            .runs
            .iter()
            .filter(|v| v.excluded)
            .map(|v| (f64::from(v.run), v.delta_psi_gon))
            .collect();
        let (first, last) = r
            .runs
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), v| (lo.min(v.run), hi.max(v.run)));
        series.push(Series {
            label: format!("{}: runs used", r.reflector),
            points: used,
            mark: Mark::Points,
            colour,
            widen_px: 0,
        });
        if !excluded.is_empty() {
            series.push(Series {
                label: format!("{}: runs excluded", r.reflector),
                points: excluded,
                mark: Mark::HollowPoints,
                colour,
                widen_px: 0,
            });
        }
        if first <= last && r.mean_gon.is_finite() {
            series.push(Series {
                label: format!("{}: mean {:.4} gon", r.reflector, r.mean_gon),
                points: vec![
                    (f64::from(first) - 0.3, r.mean_gon),
                    (f64::from(last) + 0.3, r.mean_gon),
                ],
                mark: Mark::BoldLine,
                colour,
                widen_px: 0,
            });
        }
        if r.sd_mean_gon.is_finite() && r.sd_mean_gon > 0.0 {
            bands.push(Band {
                label: format!(
                    "{}: mean ± σ_mean ({:.2} mgon)",
                    r.reflector,
                    r.sd_mean_gon * 1e3
                ),
                y_low: r.mean_gon - r.sd_mean_gon,
                y_high: r.mean_gon + r.sd_mean_gon,
                colour,
            });
        }
    }
    Chart {
        title: "Inner accuracy angle ΔΨ per run".into(),
        x: Axis::new("run", "number").whole_numbers(),
        y: Axis::new("ΔΨ = α_o + Ψ − α_u", "gon"),
        series,
        bands,
        equal_aspect: false,
    }
}

/// Mean over the travels of one direction of `value`, on a common depth grid, as
/// (depth, value) pairs. A grid depth enters only where at least one travel covers it.
fn mean_profile(
    profiles: &[TravelProfile],
    direction: TravelDirection,
    value: impl Fn(&ProfilePoint) -> f64,
) -> Vec<(f64, f64)> {
    let curves: Vec<Vec<(f64, f64)>> = profiles
        .iter()
        .filter(|p| p.direction == direction)
        .map(|p| depth_sorted(p.points.iter().map(|q| (q.depth_m, value(q)))))
        .filter(|c| c.len() >= 2)
        .collect();
    let refs: Vec<&Vec<(f64, f64)>> = curves.iter().collect();
    mean_of(&refs)
}

/// Mean of curves given as depth-sorted (depth, value) pairs, on a grid of
/// [`MEAN_PROFILE_STEP_M`].
fn mean_of(curves: &[&Vec<(f64, f64)>]) -> Vec<(f64, f64)> {
    let max_depth = curves
        .iter()
        .filter_map(|c| c.last().map(|p| p.0))
        .fold(f64::NEG_INFINITY, f64::max);
    let min_depth = curves
        .iter()
        .filter_map(|c| c.first().map(|p| p.0))
        .fold(f64::INFINITY, f64::min);
    if !(max_depth.is_finite() && min_depth.is_finite()) {
        return Vec::new();
    }
    let steps = ((max_depth - min_depth) / MEAN_PROFILE_STEP_M).floor() as usize;
    (0..=steps)
        .filter_map(|k| {
            let depth = min_depth + k as f64 * MEAN_PROFILE_STEP_M;
            let values: Vec<f64> = curves
                .iter()
                .filter_map(|c| interpolate(c, depth))
                .collect();
            (!values.is_empty()).then(|| (depth, values.iter().sum::<f64>() / values.len() as f64))
        })
        .collect()
}

/// Sort by depth, keeping the first value at each depth: the cage passes a depth once per
/// travel except in correction moves, where the first pass is the travel's.
fn depth_sorted(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut v: Vec<(f64, f64)> = points
        .filter(|(d, x)| d.is_finite() && x.is_finite())
        .collect();
    v.sort_by(|a, b| a.0.total_cmp(&b.0));
    v.dedup_by(|b, a| b.0 == a.0);
    v
}

/// Linear interpolation in a depth-sorted curve; `None` outside it.
fn interpolate(curve: &[(f64, f64)], depth: f64) -> Option<f64> {
    let i = curve.partition_point(|p| p.0 < depth);
    if i < curve.len() && curve[i].0 == depth {
        return Some(curve[i].1);
    }
    if i == 0 || i == curve.len() {
        return None;
    }
    let (d0, v0) = curve[i - 1];
    let (d1, v1) = curve[i];
    Some(v0 + (v1 - v0) * (depth - d0) / (d1 - d0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plots::render_svg;

    fn travel(run: u32, direction: TravelDirection, offset_mgon: f64) -> TravelProfile {
        let points = (0..=80)
            .map(|k| {
                let depth_m = k as f64 * 10.0;
                ProfilePoint {
                    depth_m,
                    heading_change_mgon: offset_mgon + depth_m / 100.0,
                    vertical_speed_mps: 16.0,
                    vertical_acceleration_mps2: 0.0,
                    east_m: 0.001 * k as f64,
                    north_m: -0.002 * k as f64,
                }
            })
            .collect();
        TravelProfile {
            run,
            direction,
            points,
        }
    }

    #[test]
    fn means_of_descents_and_ascents_average_on_the_depth_grid() {
        let profiles = vec![
            travel(1, TravelDirection::Descent, 0.0),
            travel(2, TravelDirection::Descent, 2.0),
            travel(1, TravelDirection::Ascent, 10.0),
        ];
        let chart = heading_over_depth(&profiles);
        let find = |label: &str| {
            chart
                .series
                .iter()
                .find(|s| s.label == label)
                .unwrap_or_else(|| panic!("no series {label}"))
        };
        // At 400 m depth: descents 4 and 6 mgon → 5; ascent 14; both → 9.5.
        let at = |s: &Series, depth: f64| {
            s.points
                .iter()
                .find(|p| (p.1 - depth).abs() < 1e-9)
                .map(|p| p.0)
        };
        assert_eq!(at(find("mean of descents"), 400.0), Some(5.0));
        assert_eq!(at(find("mean of ascents"), 400.0), Some(14.0));
        assert_eq!(at(find("mean of descents and ascents"), 400.0), Some(9.5));
        assert_eq!(find("run 2 descent").points.len(), 81);
        assert!(chart.y.inverted);
    }

    /// Runs differ in colour, descents and ascents in the dash (seed Fig. 7.13 a), and the
    /// speed limits the ride comes near are drawn for both directions.
    #[test]
    fn runs_are_told_apart_and_limits_drawn() {
        let profiles = vec![
            travel(1, TravelDirection::Descent, 0.0),
            travel(1, TravelDirection::Ascent, 1.0),
            travel(2, TravelDirection::Descent, 2.0),
        ];
        let chart = heading_over_depth(&profiles);
        let by = |label: &str| chart.series.iter().find(|s| s.label == label).unwrap();
        assert_eq!(by("run 1 descent").colour, by("run 1 ascent").colour);
        assert_ne!(by("run 1 descent").colour, by("run 2 descent").colour);
        assert_eq!(by("run 1 ascent").mark, Mark::DashedLine);
        assert_eq!(by("run 1 descent").mark, Mark::Line);
        let limits = [
            Limit {
                label: "people ride 12 m/s".into(),
                value: 12.0,
            },
            Limit {
                label: "far off 100 m/s".into(),
                value: 100.0,
            },
        ];
        let speed = vertical_speed_over_depth(&profiles, &limits);
        let labels: Vec<&str> = speed.series.iter().map(|s| s.label.as_str()).collect();
        assert!(labels.contains(&"people ride 12 m/s"), "{labels:?}");
        assert!(
            labels.contains(&"people ride 12 m/s (ascent)"),
            "{labels:?}"
        );
        assert!(!labels.iter().any(|l| l.contains("far off")), "{labels:?}");
    }

    #[test]
    fn interpolation_stays_inside_the_curve() {
        let c = vec![(0.0, 0.0), (10.0, 1.0)];
        assert_eq!(interpolate(&c, 5.0), Some(0.5));
        assert_eq!(interpolate(&c, 10.0), Some(1.0));
        assert_eq!(interpolate(&c, -1.0), None);
        assert_eq!(interpolate(&c, 11.0), None);
    }

    #[test]
    fn delta_psi_chart_marks_excluded_runs_and_the_band() {
        let chart = delta_psi_per_run(&[ReflectorDeltaPsi {
            reflector: "plate mirror".into(),
            runs: vec![
                RunDeltaPsi {
                    run: 1,
                    delta_psi_gon: 23.4793,
                    excluded: false,
                },
                RunDeltaPsi {
                    run: 2,
                    delta_psi_gon: 23.4902,
                    excluded: true,
                },
            ],
            mean_gon: 23.4793,
            sd_mean_gon: 0.0031,
        }]);
        assert!(chart.series.iter().any(|s| s.mark == Mark::HollowPoints));
        let band = &chart.bands[0];
        assert!((band.y_high - band.y_low - 0.0062).abs() < 1e-12);
        let svg = render_svg(&chart).unwrap();
        assert!(svg.contains("plate mirror: mean 23.4793 gon"));
        assert!(svg.contains("3.10 mgon"));
    }

    #[test]
    fn every_figure_renders() {
        let profiles = vec![
            travel(1, TravelDirection::Descent, 0.0),
            travel(1, TravelDirection::Ascent, 1.0),
        ];
        let limits = [Limit {
            label: "goods ride 16 m/s".into(),
            value: 16.0,
        }];
        for chart in [
            heading_over_depth(&profiles),
            vertical_speed_over_depth(&profiles, &limits),
            vertical_acceleration_over_depth(&profiles, &[]),
            horizontal_track(&profiles),
        ] {
            let svg = render_svg(&chart).unwrap();
            assert!(svg.contains(&chart.title));
            assert!(svg.contains(&format!("[{}]", chart.x.unit)));
        }
    }
}
