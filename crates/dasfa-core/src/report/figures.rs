//! The report's plots as SVG, drawn with `plotters` (MIT, its SVG backend:
//! no fonts or system libraries needed). The same SVG text is inlined in the
//! HTML report and written by `dasfa report --figures DIR`.

use std::ops::Range;

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

/// Width and height of every plot, px.
pub const SIZE: (u32, u32) = (760, 330);

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line through the points (broken at non-finite values).
    Line,
    /// A dashed line.
    Dashed,
    /// Bars from 0 (a group of bar series shares each x value side by side).
    Bars,
    /// Markers.
    Points,
}

/// One named series of `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Its legend entry.
    pub name: String,
    /// The points.
    pub points: Vec<(f64, f64)>,
    /// How it is drawn.
    pub style: Style,
    /// Its colour, an index into the palette; `None`: its position in the
    /// chart (a target drawn dashed in the colour of the axis it belongs to).
    pub color: Option<usize>,
}

impl Series {
    /// A line series.
    pub fn line(name: impl Into<String>, points: Vec<(f64, f64)>) -> Series {
        Series {
            name: name.into(),
            points,
            style: Style::Line,
            color: None,
        }
    }
}

/// One plot: title, axis labels with units, series (every one in the legend).
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// x-axis label, with its unit.
    pub x_label: String,
    /// y-axis label, with its unit.
    pub y_label: String,
    /// Logarithmic x axis.
    pub log_x: bool,
    /// Logarithmic y axis.
    pub log_y: bool,
    /// The series.
    pub series: Vec<Series>,
}

const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

fn color(k: usize) -> RGBColor {
    COLORS[k % COLORS.len()]
}

fn range(vals: impl Iterator<Item = f64>, log: bool) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { 0.1..10.0 } else { -1.0..1.0 };
    }
    if log {
        if hi <= lo {
            return lo / 10.0..lo * 10.0;
        }
        return lo..hi;
    }
    if hi - lo <= 1e-12 * hi.abs().max(lo.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        return lo - d..hi + d;
    }
    let pad = 0.05 * (hi - lo);
    lo - pad..hi + pad
}

fn err(e: impl std::fmt::Display) -> Error {
    Error::invalid("report figure", e.to_string())
}

impl Chart {
    /// The plot as SVG text.
    pub fn svg(&self) -> Result<String> {
        let mut s = String::new();
        {
            let root = SVGBackend::with_string(&mut s, SIZE).into_drawing_area();
            root.fill(&WHITE).map_err(err)?;
            let bars = self.series.iter().any(|s| s.style == Style::Bars);
            let xs = self
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0));
            let mut xr = range(xs, self.log_x);
            if bars {
                xr = xr.start - 0.5..xr.end + 0.5;
            }
            let ys = self
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1));
            let mut yr = range(ys, self.log_y);
            if bars && !self.log_y {
                yr = yr.start.min(0.0)..yr.end;
            }
            match (self.log_x, self.log_y) {
                (true, true) => self.draw(&root, xr.log_scale(), yr.log_scale()),
                (true, false) => self.draw(&root, xr.log_scale(), yr),
                (false, true) => self.draw(&root, xr, yr.log_scale()),
                (false, false) => self.draw(&root, xr, yr),
            }?;
            root.present().map_err(err)?;
        }
        Ok(s)
    }

    fn draw<X, Y>(&self, root: &DrawingArea<SVGBackend, Shift>, x: X, y: Y) -> Result<()>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut chart = ChartBuilder::on(root)
            .caption(&self.title, ("sans-serif", 17))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(x, y)
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(err)?;
        let n_bars = self
            .series
            .iter()
            .filter(|s| s.style == Style::Bars)
            .count()
            .max(1);
        let mut bar = 0;
        for (k, s) in self.series.iter().enumerate() {
            let c = color(s.color.unwrap_or(k));
            // the legend's sample line: dashed for a dashed series
            let gap = if s.style == Style::Dashed { 5 } else { 0 };
            let legend = move |(x, y): (i32, i32)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (6, 0)], c.stroke_width(3))
                    + PathElement::new(vec![(6 + gap, 0), (18, 0)], c.stroke_width(3))
            };
            match s.style {
                Style::Line | Style::Dashed => {
                    // broken at non-finite values
                    let mut runs: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
                    for p in &s.points {
                        if p.0.is_finite() && p.1.is_finite() {
                            runs.last_mut().expect("one run").push(*p);
                        } else if !runs.last().expect("one run").is_empty() {
                            runs.push(Vec::new());
                        }
                    }
                    let style = c.stroke_width(2);
                    let mut first = true;
                    for run in runs.into_iter().filter(|r| !r.is_empty()) {
                        let a = if s.style == Style::Dashed {
                            chart
                                .draw_series(DashedLineSeries::new(run, 6, 4, style))
                                .map_err(err)?
                        } else {
                            chart
                                .draw_series(LineSeries::new(run, style))
                                .map_err(err)?
                        };
                        if first {
                            a.label(&s.name).legend(legend);
                            first = false;
                        }
                    }
                }
                Style::Points => {
                    chart
                        .draw_series(
                            s.points
                                .iter()
                                .filter(|p| p.0.is_finite() && p.1.is_finite())
                                .map(|p| Circle::new(*p, 3, c.filled())),
                        )
                        .map_err(err)?
                        .label(&s.name)
                        .legend(legend);
                }
                Style::Bars => {
                    let w = 0.8 / n_bars as f64;
                    let off = -0.4 + w * bar as f64;
                    bar += 1;
                    chart
                        .draw_series(
                            s.points
                                .iter()
                                .filter(|p| p.0.is_finite() && p.1.is_finite())
                                .map(|p| {
                                    Rectangle::new(
                                        [(p.0 + off, 0.0), (p.0 + off + w, p.1)],
                                        c.filled(),
                                    )
                                }),
                        )
                        .map_err(err)?
                        .label(&s.name)
                        .legend(legend);
                }
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(err)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_chart_is_svg_with_its_labels_and_legend() {
        let c = Chart {
            title: "t".into(),
            x_label: "f [Hz]".into(),
            y_label: "|G| [dB]".into(),
            log_x: true,
            log_y: false,
            series: vec![
                Series::line("full", vec![(0.1, 1.0), (1.0, f64::NAN), (10.0, 3.0)]),
                Series {
                    name: "bars".into(),
                    points: vec![(1.0, 2.0)],
                    style: Style::Bars,
                    color: None,
                },
            ],
        };
        let s = c.svg().unwrap();
        assert!(s.starts_with("<svg"), "{}", &s[..50]);
        for w in ["f [Hz]", "|G| [dB]", "full", "bars"] {
            assert!(s.contains(w), "{w}");
        }
    }
}
