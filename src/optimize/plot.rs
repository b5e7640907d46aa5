//! Line plots and placement pictures of the optimiser: one curve per
//! placement mode against the number of landmarks, like the paper's Fig. 6
//! and 7. PNGs are drawn with the project's own [`Canvas`] (8x8 bitmap font,
//! no system fonts needed); the same plots as SVG come from `plotters`
//! (vector, text left to the viewer's fonts).

use crate::engine::Build;
use crate::error::Result;
use crate::output::draw::{self, BLACK, Canvas, Color, DARK_GREY, GREY, WHITE};
use crate::scene::Scene;
use glam::DVec2;
use std::path::Path;

/// One curve of a plot.
pub struct Series {
    pub name: String,
    pub color: Color,
    pub points: Vec<(f64, f64)>,
}

fn nice_step(range: f64, ticks: f64) -> f64 {
    let raw = (range / ticks).max(1e-12);
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f <= 1.0 {
        1.0
    } else if f <= 2.0 {
        2.0
    } else if f <= 5.0 {
        5.0
    } else {
        10.0
    };
    m * mag
}

fn fmt_tick(v: f64, step: f64) -> String {
    if step >= 1.0 {
        format!("{v:.0}")
    } else {
        let d = (-step.log10().floor()) as usize;
        format!("{v:.d$}")
    }
}

/// A line plot with axes, ticks, labels and a legend, saved as PNG.
pub fn line_plot(
    path: &Path,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> Result<()> {
    let (w, h) = (760.0, 480.0);
    let (left, right, top, bottom) = (80.0, 30.0, 50.0, 60.0);
    let mut c = Canvas::new(DVec2::ZERO, DVec2::new(w, h), w as u32, 0);
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if !x0.is_finite() {
        (x0, x1, y1) = (0.0, 1.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let y0 = 0.0;
    let y1 = if y1 > 0.0 { y1 * 1.08 } else { 1.0 };
    let xs = nice_step(x1 - x0, 10.0).max(1.0);
    let ys = nice_step(y1 - y0, 6.0);
    let y1 = (y1 / ys).ceil() * ys;
    let px = |x: f64| left + (x - x0) / (x1 - x0) * (w - left - right);
    let py = |y: f64| h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom);
    // Grid and ticks.
    let mut t = (x0 / xs).ceil() * xs;
    while t <= x1 + 1e-9 {
        c.line_px((px(t), py(y0)), (px(t), py(y1)), 1.0, [232, 232, 232]);
        c.line_px((px(t), py(y0)), (px(t), py(y0) + 5.0), 1.0, BLACK);
        let s = fmt_tick(t, xs);
        c.text_px(
            px(t) as i64 - 4 * s.len() as i64,
            py(y0) as i64 + 9,
            &s,
            1,
            BLACK,
        );
        t += xs;
    }
    let mut t = y0;
    while t <= y1 + 1e-9 {
        c.line_px((px(x0), py(t)), (px(x1), py(t)), 1.0, [232, 232, 232]);
        c.line_px((px(x0) - 5.0, py(t)), (px(x0), py(t)), 1.0, BLACK);
        let s = fmt_tick(t, ys);
        c.text_px(
            px(x0) as i64 - 10 - 8 * s.len() as i64,
            py(t) as i64 - 4,
            &s,
            1,
            BLACK,
        );
        t += ys;
    }
    c.line_px((px(x0), py(y0)), (px(x1), py(y0)), 1.5, BLACK);
    c.line_px((px(x0), py(y0)), (px(x0), py(y1)), 1.5, BLACK);
    // Curves.
    for s in series {
        for p in s.points.windows(2) {
            c.line_px(
                (px(p[0].0), py(p[0].1)),
                (px(p[1].0), py(p[1].1)),
                2.0,
                s.color,
            );
        }
        for &(x, y) in &s.points {
            c.disk_px(px(x), py(y), 4.0, s.color);
        }
    }
    // Labels and legend.
    c.text_px(left as i64, 14, title, 2, BLACK);
    c.text_px(
        (left + (w - left - right) / 2.0) as i64 - 4 * xlabel.len() as i64,
        (h - 22.0) as i64,
        xlabel,
        1,
        BLACK,
    );
    c.text_px(8, (top - 14.0) as i64, ylabel, 1, BLACK);
    let mut ly = top + 6.0;
    for s in series {
        let lx = w - right - 150.0;
        c.line_px((lx, ly + 4.0), (lx + 24.0, ly + 4.0), 2.0, s.color);
        c.disk_px(lx + 12.0, ly + 4.0, 4.0, s.color);
        c.text_px(lx as i64 + 32, ly as i64, &s.name, 1, BLACK);
        ly += 16.0;
    }
    c.save(path)
}

/// A placement over the workspace: each free cell coloured by the share of
/// orientations in which it is localizable (grey: none), the walls, the
/// landmarks, a title and a legend.
pub fn placement_picture(path: &Path, scene: &Scene, build: &Build, title: &str) -> Result<()> {
    let g = &build.layers.grid;
    let (lo, hi) = scene.workspace.bbox();
    let mut c = Canvas::new(lo, hi, 560, 40);
    let cells = g.cells();
    for i in 0..g.ny {
        for j in 0..g.nx {
            let cidx = i * g.nx + j;
            let n = (0..g.layers)
                .filter(|&k| build.localizable[k * cells + cidx] != 0)
                .count();
            let p0 = g.to_scene(DVec2::new(j as f64, i as f64));
            let p1 = g.to_scene(DVec2::new(j as f64 + 1.0, i as f64 + 1.0));
            let col = if n > 0 {
                draw::ramp(n as f64 / g.layers as f64)
            } else if scene.workspace.contains(g.cell_center(i, j)) {
                GREY
            } else {
                WHITE
            };
            c.fill_rect(p0, p1, col);
        }
    }
    c.workspace(&scene.workspace, 2.0);
    let pts = scene.landmark_positions();
    let labels: Vec<String> = (0..pts.len()).map(|b| scene.landmark_label(b)).collect();
    c.landmarks(&pts, &labels);
    c.title(title);
    let y = c.img.height() as i64 - 14;
    c.text_px(
        4,
        y,
        "colour: share of orientations localizable",
        1,
        DARK_GREY,
    );
    let x = 4 + 8 * 44;
    for s in 0..60 {
        let col = draw::ramp(s as f64 / 59.0);
        for dy in 0..8 {
            c.put(x + s, y + dy, col);
        }
    }
    c.text_px(x - 4, y - 10, "0", 1, DARK_GREY);
    c.text_px(x + 56, y - 10, "all", 1, DARK_GREY);
    c.text_px(x + 76, y, "grey: none", 1, DARK_GREY);
    c.save(path)
}

/// The same line plot as [`line_plot`], as an SVG document.
pub fn line_plot_svg(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> Result<String> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| crate::error::Error::Render(format!("{title}: {e}"));
    let pts: Vec<(f64, f64)> = series
        .iter()
        .flat_map(|s| s.points.iter().copied())
        .collect();
    let (mut x0, mut x1, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, 0.0f64);
    for &(x, y) in &pts {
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
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (760, 480)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d(x0..x1, 0.0..y1 * 1.08)
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_labels(((x1 - x0).round() as usize + 1).clamp(2, 20))
            .x_label_formatter(&|v| format!("{v:.0}"))
            .x_desc(xlabel)
            .y_desc(ylabel)
            .light_line_style(RGBColor(235, 235, 235))
            .draw()
            .map_err(|e| err(&e))?;
        for s in series {
            let c = RGBColor(s.color[0], s.color[1], s.color[2]);
            chart
                .draw_series(LineSeries::new(s.points.iter().copied(), c.stroke_width(2)))
                .map_err(|e| err(&e))?
                .label(s.name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2))
                });
            chart
                .draw_series(s.points.iter().map(|&p| Circle::new(p, 3, c.filled())))
                .map_err(|e| err(&e))?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()
            .map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(out)
}
