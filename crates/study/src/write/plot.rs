//! SVG charts (plotters, SVG backend, no system fonts). Charts render into a `String`, so tests can
//! look at what is drawn, and files are written atomically by [`crate::exec::OutDir`].
//!
//! One colour means one thing across every chart: see [`Palette`].

use plotters::prelude::*;

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>> for crate::Error {
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> crate::Error {
        crate::Error::Chart(e.to_string())
    }
}

/// An SVG drawn by `draw` on a white page of [`SIZE`].
pub fn svg(
    draw: impl FnOnce(DrawingArea<SVGBackend, plotters::coord::Shift>) -> crate::Result<()>,
) -> crate::Result<String> {
    let mut s = String::new();
    {
        let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        draw(root.clone())?;
        root.present()?;
    }
    Ok(s)
}

/// Colours with a fixed meaning.
pub struct Palette;

impl Palette {
    /// Uniform-pressure model; engine speed; opening branch.
    pub const RED: RGBColor = RGBColor(0xd6, 0x27, 0x28);
    /// Uniform-wear model; the nominal case; clutch speed.
    pub const BLACK: RGBColor = RGBColor(0x22, 0x22, 0x22);
    /// Linear inner-radius evolution; closing branch; first perturbation.
    pub const BLUE: RGBColor = RGBColor(0x1f, 0x77, 0xb4);
    /// Convex evolution; second perturbation.
    pub const ORANGE: RGBColor = RGBColor(0xff, 0x7f, 0x0e);
    /// Concave evolution; third perturbation.
    pub const GREEN: RGBColor = RGBColor(0x2c, 0xa0, 0x2c);
    /// Fourth perturbation.
    pub const PURPLE: RGBColor = RGBColor(0x94, 0x67, 0xbd);
    /// First-contact radius cases (Fig. 10), first of three.
    pub const BROWN: RGBColor = RGBColor(0x8c, 0x56, 0x4b);
    /// First-contact radius cases, second.
    pub const PINK: RGBColor = RGBColor(0xe3, 0x77, 0xc2);
    /// First-contact radius cases, third.
    pub const OLIVE: RGBColor = RGBColor(0xbc, 0xbd, 0x22);
    /// References and limits.
    pub const GREY: RGBColor = RGBColor(0x88, 0x88, 0x88);
}

/// One polyline.
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// Points (x, y).
    pub points: Vec<(f64, f64)>,
    /// Dashed line (references).
    pub dashed: bool,
}

impl Series {
    /// A solid series.
    pub fn new(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Series {
        Series { label: label.into(), color, points, dashed: false }
    }

    /// A dashed series.
    pub fn dashed(label: impl Into<String>, color: RGBColor, points: Vec<(f64, f64)>) -> Series {
        Series { label: label.into(), color, points, dashed: true }
    }
}

/// A line chart.
pub struct LineChart {
    /// Title.
    pub title: String,
    /// X axis label, with unit.
    pub x_label: String,
    /// Y axis label, with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// Where the legend goes.
    pub legend: SeriesLabelPosition,
}

/// Chart size in px.
pub const SIZE: (u32, u32) = (800, 500);

/// Largest magnitude a chart draws: a value beyond it is left out like a NaN, so that every axis
/// has ticks f64 can represent (plotters' tick search does not end on a range near ±1e308).
pub const MAX_DRAWN: f64 = 1e100;

/// Whether a chart draws this value: finite and within ±[`MAX_DRAWN`].
pub fn drawable(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_DRAWN
}

/// The axis range from `lo` to `hi` (the extremes of the drawable values; ±∞ when there is none),
/// padded by `frac` of its width on each side. A single value gets ±5 % of its magnitude (at
/// least ±0.05), a range narrower than 1e-9 of its magnitude is widened to that, and no value
/// gives 0..1: every axis is drawable.
pub fn axis(lo: f64, hi: f64, frac: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let d = if hi > lo { (hi - lo) * frac } else { lo.abs().max(1.0) * 0.05 };
    let (lo, hi) = (lo - d, hi + d);
    let min_width = 1e-9 * lo.abs().max(hi.abs());
    if hi - lo < min_width {
        let c = 0.5 * (lo + hi);
        (c - min_width, c + min_width)
    } else {
        (lo, hi)
    }
}

/// The extremes of the drawable values (±∞ when there is none).
pub fn extremes(vals: impl IntoIterator<Item = f64>) -> (f64, f64) {
    vals.into_iter()
        .filter(|v| drawable(*v))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)))
}

fn bounds(series: &[Series]) -> (std::ops::Range<f64>, std::ops::Range<f64>) {
    let pts = || series.iter().flat_map(|s| s.points.iter()).filter(|(x, y)| drawable(*x) && drawable(*y));
    let (x0, x1) = extremes(pts().map(|p| p.0));
    let (y0, y1) = extremes(pts().map(|p| p.1));
    let ((x0, x1), (y0, y1)) = (axis(x0, x1, 0.0), axis(y0, y1, 0.05));
    (x0..x1, y0..y1)
}

/// A chart over f64 axes on an SVG drawing area.
pub type Chart<'a, 'b> = ChartContext<
    'a,
    SVGBackend<'b>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws the legend of a chart's labelled series in the report's style.
pub fn legend<'a, 'b: 'a>(c: &mut Chart<'a, 'b>, position: SeriesLabelPosition) -> crate::Result<()> {
    c.configure_series_labels()
        .position(position)
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(Palette::GREY)
        .draw()?;
    Ok(())
}

/// A chart on `root` with the report's caption, margins and label areas (`y_area`: px for the
/// y labels), over f64 axes.
pub fn chart<'a, 'b>(
    root: &'a DrawingArea<SVGBackend<'b>, plotters::coord::Shift>,
    title: &str,
    x: std::ops::Range<f64>,
    y: std::ops::Range<f64>,
    y_area: u32,
) -> crate::Result<Chart<'a, 'b>> {
    Ok(ChartBuilder::on(root)
        .caption(title, ("sans-serif", 21))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(y_area)
        .build_cartesian_2d(x, y)?)
}

impl LineChart {
    /// A chart with the legend at the upper right.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> LineChart {
        LineChart {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series: Vec::new(),
            legend: SeriesLabelPosition::UpperRight,
        }
    }

    /// Adds a series.
    pub fn with(mut self, s: Series) -> LineChart {
        self.series.push(s);
        self
    }

    /// Renders to an SVG string.
    pub fn render(&self) -> crate::Result<String> {
        let mut svg = String::new();
        {
            let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
            root.fill(&WHITE)?;
            let (xr, yr) = bounds(&self.series);
            let mut chart = chart(&root, &self.title, xr, yr, 70)?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .y_desc(&self.y_label)
                .label_style(("sans-serif", 14))
                .axis_desc_style(("sans-serif", 16))
                .light_line_style(RGBColor(0xee, 0xee, 0xee))
                .draw()?;
            for s in &self.series {
                let style = ShapeStyle::from(&s.color).stroke_width(2);
                let pts = s.points.iter().copied().filter(|(x, y)| drawable(*x) && drawable(*y));
                let color = s.color;
                let drawn = if s.dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 6, 4, style))?
                } else {
                    chart.draw_series(LineSeries::new(pts, style))?
                };
                // A series without a label stays out of the legend (a second line of a case).
                if !s.label.is_empty() {
                    drawn.label(s.label.as_str()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                }
            }
            if self.series.iter().filter(|s| !s.label.is_empty()).count() > 1 {
                legend(&mut chart, self.legend.clone())?;
            }
            root.present()?;
        }
        Ok(svg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chart_has_title_labels_series_and_legend() {
        let c = LineChart::new("Torque", "x [mm]", "T [N m]")
            .with(Series::new("uniform wear", Palette::BLACK, vec![(0.0, 1.0), (1.0, 2.0)]))
            .with(Series::dashed("reference", Palette::GREY, vec![(0.0, 0.5), (1.0, 0.7)]));
        let svg = c.render().unwrap();
        for text in ["Torque", "x [mm]", "T [N m]", "uniform wear", "reference"] {
            assert!(svg.contains(text), "{text} missing");
        }
        assert!(svg.contains("#222222") && svg.contains("#888888"));
    }
}
