//! A small chart description and its SVG rendering with `plotters`.
//!
//! The figure builders in this module's siblings describe *what* to draw (series with
//! labels, a band, reference lines, axes with units); [`render_svg`] decides *how*. Keeping
//! the description plain data makes the figures testable without parsing SVG.

use plotters::prelude::*;
use thiserror::Error;

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mark {
    /// A polyline through the points in order.
    Line,
    /// A thicker polyline, for means and other summaries.
    BoldLine,
    /// A dashed polyline: the second kind of a pair (ascents beside descents, limits).
    DashedLine,
    /// Unconnected markers.
    Points,
    /// Hollow markers, for excluded observations.
    HollowPoints,
}

/// One labelled series of (x, y) points in the axes' units.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points, in the axes' units.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub mark: Mark,
    /// Index into the palette; series sharing a colour index share a colour.
    pub colour: usize,
    /// Extra stroke width in pixels on top of the mark's own, so that lines drawn over
    /// each other (runs of the same ride profile) stay visible as nested stripes: the
    /// first drawn widest.
    pub widen_px: u32,
}

/// A shaded horizontal band between two y values, across the whole x range (e.g. mean ± σ).
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Legend text.
    pub label: String,
    /// Lower edge (y units).
    pub y_low: f64,
    /// Upper edge (y units).
    pub y_high: f64,
    /// Palette index.
    pub colour: usize,
}

/// An axis: what it shows and in which unit.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Quantity, e.g. "depth below head".
    pub quantity: String,
    /// Unit, e.g. "m"; shown in brackets after the quantity.
    pub unit: String,
    /// Values grow downwards (y) or leftwards (x): depth axes run downwards.
    pub inverted: bool,
    /// Only whole numbers are labelled (run numbers): no "1.5" between runs 1 and 2.
    pub whole_numbers: bool,
}

impl Axis {
    /// An axis that grows in the usual direction.
    pub fn new(quantity: &str, unit: &str) -> Self {
        Axis {
            quantity: quantity.to_owned(),
            unit: unit.to_owned(),
            inverted: false,
            whole_numbers: false,
        }
    }

    /// The same axis, labelled at whole numbers only.
    pub fn whole_numbers(mut self) -> Self {
        self.whole_numbers = true;
        self
    }

    fn whole_number_label(value: &f64) -> String {
        if (value - value.round()).abs() < 1e-9 {
            format!("{value:.0}")
        } else {
            String::new()
        }
    }

    /// The same axis, growing the other way.
    pub fn inverted(mut self) -> Self {
        self.inverted = true;
        self
    }

    fn description(&self) -> String {
        format!("{} [{}]", self.quantity, self.unit)
    }
}

/// Everything needed to draw one chart.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Caption above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Data series, drawn in order.
    pub series: Vec<Series>,
    /// Shaded bands, drawn below the series.
    pub bands: Vec<Band>,
    /// Same scale on both axes (for plan views such as a horizontal track).
    pub equal_aspect: bool,
}

/// Why a chart could not be drawn.
#[derive(Debug, Error, PartialEq)]
pub enum PlotError {
    /// No series has a finite point.
    #[error("chart {0:?} has no data to plot")]
    NoData(String),
    /// The drawing library failed (it should not on an in-memory SVG).
    #[error("rendering chart {title:?} failed: {message}")]
    Render {
        /// The chart's title.
        title: String,
        /// What plotters said.
        message: String,
    },
}

/// Width and height of a rendered chart in pixels (SVG user units).
pub const DEFAULT_SIZE: (u32, u32) = (900, 600);

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Palette index of a dark grey for summaries drawn over coloured data (means, limits).
pub const GREY: usize = 100;
/// Palette index of black.
pub const BLACK: usize = 101;

/// How many distinct data colours there are before they repeat.
pub const DATA_COLOURS: usize = PALETTE.len();

fn colour(index: usize) -> RGBColor {
    match index {
        GREY => RGBColor(90, 90, 90),
        BLACK => RGBColor(0, 0, 0),
        i => PALETTE[i % PALETTE.len()],
    }
}

/// Height of one legend entry at the label font size, in SVG pixels.
const LEGEND_ROW_PX: f64 = 17.0;
/// Height of the plotting area of a [`DEFAULT_SIZE`] chart (without caption, margins and the
/// x label area), in SVG pixels.
const PLOT_HEIGHT_PX: f64 = 490.0;
/// Width of the plotting area of a [`DEFAULT_SIZE`] chart, in SVG pixels.
const PLOT_WIDTH_PX: f64 = 788.0;
/// Width of one legend character at the label font size, in SVG pixels (about).
const LEGEND_CHAR_PX: f64 = 6.8;
/// Margin around the chart, and the areas of the axis labels (SVG pixels).
const MARGIN_PX: u32 = 16;
const X_LABEL_AREA_PX: u32 = 48;
const Y_LABEL_AREA_PX: u32 = 80;
const CAPTION_FONT_PX: u32 = 24;

/// Width and height of the plotting area of a [`DEFAULT_SIZE`] chart, in pixels, as the
/// layout of [`render_svg`] leaves it (measured on a scratch canvas, so that an
/// equal-aspect chart is equal in the picture, not only in the canvas).
fn plotting_area_px() -> (f64, f64) {
    let mut scratch = String::new();
    let root = SVGBackend::with_string(&mut scratch, DEFAULT_SIZE).into_drawing_area();
    let built = ChartBuilder::on(&root)
        .caption("scratch", ("sans-serif", CAPTION_FONT_PX))
        .margin(MARGIN_PX)
        .x_label_area_size(X_LABEL_AREA_PX)
        .y_label_area_size(Y_LABEL_AREA_PX)
        .build_cartesian_2d(0f64..1f64, 0f64..1f64);
    match built {
        Ok(ctx) => {
            let (w, h) = ctx.plotting_area().dim_in_pixel();
            (f64::from(w), f64::from(h))
        }
        Err(_) => (f64::from(DEFAULT_SIZE.0), f64::from(DEFAULT_SIZE.1)),
    }
}

/// The data range of the chart with a margin, never empty. Returns (x range, y range).
fn ranges(chart: &Chart) -> Option<((f64, f64), (f64, f64))> {
    let finite = chart
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let mut y = (f64::INFINITY, f64::NEG_INFINITY);
    let mut any = false;
    for &(px, py) in finite {
        any = true;
        x = (x.0.min(px), x.1.max(px));
        y = (y.0.min(py), y.1.max(py));
    }
    if !any {
        return None;
    }
    for band in &chart.bands {
        if band.y_low.is_finite() && band.y_high.is_finite() {
            y = (y.0.min(band.y_low), y.1.max(band.y_high));
        }
    }
    let pad = |(lo, hi): (f64, f64)| {
        let span = hi - lo;
        let margin = if span > 0.0 {
            span * 0.05
        } else {
            (lo.abs() * 0.01).max(1e-3)
        };
        (lo - margin, hi + margin)
    };
    let (mut x, mut y) = (pad(x), pad(y));
    // The legend sits in the upper right corner: keep that much of the top free of data, so
    // it never hides a point. Depth axes (inverted) start at the head, where nothing is
    // drawn to the right, and are left alone.
    // Depth charts (inverted y) have data from top to bottom; there the legend gets the
    // right-hand side instead.
    if !chart.y.inverted {
        let legend_px = LEGEND_ROW_PX * (chart.series.len() + chart.bands.len()) as f64 + 12.0;
        let free = (legend_px / PLOT_HEIGHT_PX).min(0.6);
        y.1 = y.0 + (y.1 - y.0) / (1.0 - free);
    } else if !chart.x.inverted {
        let longest = chart
            .series
            .iter()
            .map(|s| s.label.chars().count())
            .chain(chart.bands.iter().map(|b| b.label.chars().count()))
            .max()
            .unwrap_or(0);
        let legend_px = LEGEND_CHAR_PX * longest as f64 + 60.0;
        let free = (legend_px / PLOT_WIDTH_PX).min(0.5);
        x.1 = x.0 + (x.1 - x.0) / (1.0 - free);
    }
    if chart.equal_aspect {
        let (w, h) = plotting_area_px();
        let aspect = w / h;
        let (xs, ys) = (x.1 - x.0, y.1 - y.0);
        if xs / ys < aspect {
            let grow = (ys * aspect - xs) / 2.0;
            x = (x.0 - grow, x.1 + grow);
        } else {
            let grow = (xs / aspect - ys) / 2.0;
            y = (y.0 - grow, y.1 + grow);
        }
    }
    Some((x, y))
}

/// Render a chart to a standalone SVG document of [`DEFAULT_SIZE`].
pub fn render_svg(chart: &Chart) -> Result<String, PlotError> {
    let ((x0, x1), (y0, y1)) =
        ranges(chart).ok_or_else(|| PlotError::NoData(chart.title.clone()))?;
    let x_range = if chart.x.inverted { x1..x0 } else { x0..x1 };
    let y_range = if chart.y.inverted { y1..y0 } else { y0..y1 };
    let mut svg = String::new();
    let fail = |e: &dyn std::fmt::Display| PlotError::Render {
        title: chart.title.clone(),
        message: e.to_string(),
    };
    {
        let root = SVGBackend::with_string(&mut svg, DEFAULT_SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let mut ctx = ChartBuilder::on(&root)
            .caption(&chart.title, ("sans-serif", CAPTION_FONT_PX))
            .margin(MARGIN_PX)
            .x_label_area_size(X_LABEL_AREA_PX)
            .y_label_area_size(Y_LABEL_AREA_PX)
            .build_cartesian_2d(x_range, y_range)
            .map_err(|e| fail(&e))?;
        let mut mesh = ctx.configure_mesh();
        if chart.x.whole_numbers {
            mesh.x_label_formatter(&Axis::whole_number_label);
        }
        if chart.y.whole_numbers {
            mesh.y_label_formatter(&Axis::whole_number_label);
        }
        mesh.x_desc(chart.x.description())
            .y_desc(chart.y.description())
            .axis_desc_style(("sans-serif", 16))
            .label_style(("sans-serif", 13))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| fail(&e))?;

        for band in &chart.bands {
            let c = colour(band.colour);
            ctx.draw_series(std::iter::once(Rectangle::new(
                [(x0, band.y_low), (x1, band.y_high)],
                c.mix(0.18).filled(),
            )))
            .map_err(|e| fail(&e))?
            .label(band.label.clone())
            .legend(move |(x, y)| {
                Rectangle::new([(x, y - 5), (x + 20, y + 5)], c.mix(0.3).filled())
            });
        }

        for series in &chart.series {
            let c = colour(series.colour);
            let points: Vec<(f64, f64)> = series
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let annotated = match series.mark {
                Mark::Line | Mark::BoldLine => {
                    let width = if series.mark == Mark::BoldLine { 3 } else { 1 };
                    let style = c;
                    ctx.draw_series(LineSeries::new(
                        points,
                        style.stroke_width(width + series.widen_px),
                    ))
                    .map_err(|e| fail(&e))?
                }
                Mark::DashedLine => ctx
                    .draw_series(DashedLineSeries::new(
                        points,
                        8,
                        5,
                        c.stroke_width(2 + series.widen_px),
                    ))
                    .map_err(|e| fail(&e))?,
                Mark::Points => ctx
                    .draw_series(points.into_iter().map(|p| Circle::new(p, 5, c.filled())))
                    .map_err(|e| fail(&e))?,
                Mark::HollowPoints => ctx
                    .draw_series(
                        points
                            .into_iter()
                            .map(|p| Circle::new(p, 5, c.stroke_width(2))),
                    )
                    .map_err(|e| fail(&e))?,
            };
            let mark = series.mark;
            annotated.label(series.label.clone()).legend(
                move |(x, y)| -> DynElement<'static, _, _> {
                    match mark {
                        Mark::Line | Mark::BoldLine => {
                            let w = if mark == Mark::BoldLine { 3 } else { 1 };
                            PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(w))
                                .into_dyn()
                        }
                        Mark::DashedLine => plotters::element::DashedPathElement::new(
                            vec![(x, y), (x + 22, y)],
                            5,
                            3,
                            c.stroke_width(2),
                        )
                        .into_dyn(),
                        Mark::Points => Circle::new((x + 10, y), 5, c.filled()).into_dyn(),
                        Mark::HollowPoints => {
                            Circle::new((x + 10, y), 5, c.stroke_width(2)).into_dyn()
                        }
                    }
                },
            );
        }

        ctx.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .label_font(("sans-serif", 13))
            .draw()
            .map_err(|e| fail(&e))?;
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chart(points: Vec<(f64, f64)>) -> Chart {
        Chart {
            title: "Test".into(),
            x: Axis::new("x", "m"),
            y: Axis::new("y", "s").inverted(),
            series: vec![Series {
                label: "data <1>".into(),
                points,
                mark: Mark::Line,
                colour: 0,
                widen_px: 0,
            }],
            bands: vec![],
            equal_aspect: false,
        }
    }

    #[test]
    fn renders_title_axes_and_escaped_legend() {
        let svg = render_svg(&chart(vec![(0.0, 0.0), (1.0, 2.0)])).unwrap();
        assert!(svg.starts_with("<svg"), "{}", &svg[..80]);
        assert!(svg.contains("Test\n</text>"));
        assert!(svg.contains("x [m]") && svg.contains("y [s]"));
        assert!(svg.contains("data &lt;1&gt;"));
        assert!(svg.contains("<polyline"));
    }

    /// The numeric labels along the x axis (centred under their ticks).
    fn x_tick_labels(svg: &str) -> Vec<String> {
        svg.split("<text ")
            .skip(1)
            .filter(|t| t.contains("text-anchor=\"middle\""))
            .filter_map(|t| {
                let body = t.split_once('>')?.1.split_once("</text>")?.0.trim();
                body.parse::<f64>().ok().map(|_| body.to_owned())
            })
            .collect()
    }

    #[test]
    fn a_whole_number_axis_labels_no_fractions() {
        let mut c = chart(vec![(1.0, 0.0), (2.0, 1.0), (3.0, 0.5)]);
        let plain = x_tick_labels(&render_svg(&c).unwrap());
        assert!(plain.iter().any(|l| l.contains('.')), "{plain:?}");
        c.x = c.x.whole_numbers();
        let whole = x_tick_labels(&render_svg(&c).unwrap());
        assert!(whole.len() >= 3, "{whole:?}");
        assert!(whole.iter().all(|l| !l.contains('.')), "{whole:?}");
    }

    #[test]
    fn the_top_is_kept_free_for_the_legend_unless_depth_runs_down() {
        let mut c = chart(vec![(0.0, 0.0), (1.0, 10.0)]);
        c.y = Axis::new("y", "s");
        let (_, (y0, y1)) = ranges(&c).unwrap();
        let legend = (LEGEND_ROW_PX * c.series.len() as f64 + 12.0) / PLOT_HEIGHT_PX;
        // The highest point lies below the legend's share of the height.
        assert!((10.0 - y0) / (y1 - y0) <= 1.0 - legend + 1e-12);
        let mut depth = c.clone();
        depth.y = depth.y.inverted();
        let (_, (_, d1)) = ranges(&depth).unwrap();
        assert!(d1 < 10.6, "a depth axis gets only the usual margin: {d1}");
    }

    #[test]
    fn refuses_a_chart_without_finite_data() {
        assert_eq!(
            render_svg(&chart(vec![(f64::NAN, 1.0)])),
            Err(PlotError::NoData("Test".into()))
        );
    }

    #[test]
    fn a_single_point_still_gets_a_non_empty_range() {
        let ((x0, x1), (y0, y1)) = ranges(&chart(vec![(5.0, 5.0)])).unwrap();
        assert!(x1 > x0 && y1 > y0);
    }

    #[test]
    fn equal_aspect_matches_the_plotting_area() {
        let mut c = chart(vec![(0.0, 0.0), (1.0, 10.0)]);
        c.equal_aspect = true;
        let ((x0, x1), (y0, y1)) = ranges(&c).unwrap();
        let (w, h) = plotting_area_px();
        // Not the canvas's 900 × 600: the axis labels and the caption take their share.
        assert!(
            w < 900.0 && h < 600.0 && w > 700.0 && h > 400.0,
            "{w} × {h}"
        );
        // One unit is as many pixels across as up.
        assert!(((x1 - x0) / w - (y1 - y0) / h).abs() < 1e-12);
    }

    #[test]
    fn a_dashed_line_is_drawn_in_pieces() {
        let mut c = chart(vec![(0.0, 0.0), (10.0, 10.0)]);
        c.series[0].mark = Mark::DashedLine;
        let svg = render_svg(&c).unwrap();
        let pieces = svg.matches("<polyline").count();
        assert!(pieces > 5, "{pieces} pieces");
    }
}
