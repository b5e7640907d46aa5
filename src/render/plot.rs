//! Line plots (the optimiser's occupancy and cost against the number of
//! landmarks, like the paper's Fig. 6 and 7): one chart function drawn by
//! plotters onto either our canvas ([`super::plot_backend`]: PNG, with the
//! embedded font) or its SVG backend (text left to the viewer's fonts), so
//! both files show the same plot. Returns pixels or SVG
//! text; never writes files.

use super::canvas::Canvas;
use super::colour;
use super::plot_backend::CanvasBackend;
use crate::error::{Error, Result};
use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

/// One curve of a plot.
pub struct Series {
    pub name: String,
    /// Colour key ([`colour::series`]): the same key, the same colour.
    pub key: usize,
    pub points: Vec<(f64, f64)>,
}

/// A plot: its texts and curves.
pub struct LinePlot<'a> {
    pub title: &'a str,
    pub xlabel: &'a str,
    pub ylabel: &'a str,
    pub series: &'a [Series],
}

/// Size of a plot in pixels (SVG user units).
const SIZE: (u32, u32) = (760, 480);
const TITLE_PX: u32 = 22;
const MARGIN: u32 = 14;
const X_LABEL_AREA: u32 = 48;
const Y_LABEL_AREA: u32 = 70;
/// Head room above the highest point.
const Y_HEAD: f64 = 1.08;
const GRID: RGBColor = RGBColor(235, 235, 235);

fn rgb(c: colour::Color) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

/// x range and top of the y range (y starts at 0).
fn ranges(series: &[Series]) -> (f64, f64, f64) {
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in series.iter().flat_map(|s| s.points.iter()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= 0.0 || !y1.is_finite() {
        y1 = 1.0;
    }
    (x0, x1, y1 * Y_HEAD)
}

/// The chart, on any plotters backend.
fn chart<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    plot: &LinePlot,
) -> std::result::Result<(), String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    let (x0, x1, y1) = ranges(plot.series);
    root.fill(&WHITE).map_err(|x| e(&x))?;
    let mut chart = ChartBuilder::on(root)
        .caption(
            plot.title,
            ("sans-serif", TITLE_PX).into_font().style(FontStyle::Bold),
        )
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA)
        .build_cartesian_2d(x0..x1, 0.0..y1)
        .map_err(|x| e(&x))?;
    chart
        .configure_mesh()
        .x_labels(((x1 - x0).round() as usize + 1).clamp(2, 20))
        .x_label_formatter(&|v| format!("{v:.0}"))
        .x_desc(plot.xlabel)
        .y_desc(plot.ylabel)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .light_line_style(GRID)
        .max_light_lines(1)
        .draw()
        .map_err(|x| e(&x))?;
    for s in plot.series {
        let c = rgb(colour::series(s.key));
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))
            .map_err(|x| e(&x))?
            .label(s.name.as_str())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
        chart
            .draw_series(s.points.iter().map(|&p| Circle::new(p, 4, c.filled())))
            .map_err(|x| e(&x))?;
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 13))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(|x| e(&x))?;
    root.present().map_err(|x| e(&x))
}

/// The plot as pixels.
pub fn line_plot_png(plot: &LinePlot) -> Result<RgbImage> {
    let mut canvas = Canvas::blank(SIZE.0, SIZE.1);
    {
        let root = CanvasBackend {
            canvas: &mut canvas,
        }
        .into_drawing_area();
        chart(&root, plot).map_err(|m| Error::Render(format!("{}: {m}", plot.title)))?;
    }
    Ok(canvas.into_image())
}

/// The plot as an SVG document.
pub fn line_plot_svg(plot: &LinePlot) -> Result<String> {
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, SIZE).into_drawing_area();
        chart(&root, plot).map_err(|m| Error::Render(format!("{}: {m}", plot.title)))?;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_and_svg_show_the_same_plot() {
        let series = [
            Series {
                name: "inside".into(),
                key: 0,
                points: vec![(3.0, 10.0), (4.0, 12.0)],
            },
            Series {
                name: "border".into(),
                key: 1,
                points: vec![(3.0, 11.0), (4.0, 15.0)],
            },
        ];
        let plot = LinePlot {
            title: "volume",
            xlabel: "number of landmarks n",
            ylabel: "volume (%)",
            series: &series,
        };
        let svg = line_plot_svg(&plot).unwrap();
        assert!(svg.contains("number of landmarks n") && svg.contains("\ninside\n"));
        let png = line_plot_png(&plot).unwrap();
        assert_eq!(png.dimensions(), SIZE);
        let blue = rgb(colour::series(0));
        assert!(png.pixels().any(|p| p.0 == [blue.0, blue.1, blue.2]));
        // Text was drawn: dark pixels other than the curves.
        assert!(png.pixels().filter(|p| p.0 == [0, 0, 0]).count() > 100);
    }
}
