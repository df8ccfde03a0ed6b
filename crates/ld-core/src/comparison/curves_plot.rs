//! The progress curves of several orders in one picture: MAE (left) and SSIM (right) of the
//! partial canvas against the photo over the strokes drawn, one coloured line per order,
//! the blank canvas at 0. The stroke axis is square-root scaled so that the early
//! checkpoints (2.5, 5, 10 %) — where orders differ most — are apart. An order's face onset
//! (the fraction from which a face detector finds the photo's face) is a dashed vertical
//! line in the order's colour with a triangle on top, and is named in the legend.
//!
//! Drawn with tiny-skia (already the renderer's) and the `font8x8` bitmap font for labels: a
//! plotting crate (plotters) would need a TrueType font from the system or shipped with us
//! for any text, for six polylines on a grid.

use tiny_skia::{Color, LineCap, Paint, PathBuilder, Pixmap, Rect, Stroke, Transform};

use crate::draw::{draw_text, line_height, text_width};
use crate::error::{CoreError, Result};
use crate::evaluation::{ImageScore, ProgressCurve};
use crate::render::RgbImage;

/// Line colours, in series order (repeating).
pub const SERIES_COLORS: [[u8; 3]; 7] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
];

const PANEL_W: f32 = 400.0;
const PANEL_H: f32 = 280.0;
const LEFT: f32 = 64.0;
const RIGHT: f32 = 24.0;
const TOP: f32 = 40.0;
const BOTTOM: f32 = 48.0;
const LEGEND_ROW: f32 = 20.0;
/// Legend entries per row (two leave room for "layered+tour (face 0.05)").
const LEGEND_COLUMNS: usize = 2;

fn rgb(c: [u8; 3]) -> Color {
    Color::from_rgba8(c[0], c[1], c[2], 255)
}

fn paint(c: Color) -> Paint<'static> {
    let mut p = Paint::default();
    p.set_color(c);
    p.anti_alias = true;
    p
}

fn line(pixmap: &mut Pixmap, pts: &[(f32, f32)], color: Color, width: f32) {
    let mut pb = PathBuilder::new();
    let Some((&first, rest)) = pts.split_first() else {
        return;
    };
    pb.move_to(first.0, first.1);
    for p in rest {
        pb.line_to(p.0, p.1);
    }
    if let Some(path) = pb.finish() {
        let s = Stroke {
            width,
            line_cap: LineCap::Round,
            ..Stroke::default()
        };
        pixmap.stroke_path(&path, &paint(color), &s, Transform::identity(), None);
    }
}

/// A "nice" axis range covering [lo, hi]: ends on multiples of a 1-2-5 step, 4–8 steps.
fn nice_range(lo: f64, hi: f64) -> (f64, f64, f64) {
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 0.5, lo + 0.5)
    };
    let raw = (hi - lo) / 7.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| *s >= raw)
        .unwrap_or(10.0 * mag);
    ((lo / step).floor() * step, (hi / step).ceil() * step, step)
}

fn tick_label(v: f64, step: f64) -> String {
    let digits = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    format!("{v:.digits$}")
}

struct Panel {
    x0: f32,
    y0: f32,
}

impl Panel {
    fn at(&self, sqrt_fraction: f64, v: f64, lo: f64, hi: f64) -> (f32, f32) {
        (
            self.x0 + (sqrt_fraction as f32) * PANEL_W,
            self.y0 + PANEL_H - ((v - lo) / (hi - lo)) as f32 * PANEL_H,
        )
    }
}

/// A dashed vertical line at `x` over the panel, with a triangle pointing down on top.
fn onset_mark(pixmap: &mut Pixmap, panel: &Panel, x: f32, color: Color) {
    // Two whole pixel columns wide, so that the dashes are solid colour.
    let x = x.round();
    let dash = 6.0;
    let mut y = panel.y0;
    while y < panel.y0 + PANEL_H {
        let end = (y + dash).min(panel.y0 + PANEL_H);
        line(pixmap, &[(x, y), (x, end)], color, 2.0);
        y += 2.0 * dash;
    }
    let mut pb = PathBuilder::new();
    pb.move_to(x - 5.0, panel.y0 - 9.0);
    pb.line_to(x + 5.0, panel.y0 - 9.0);
    pb.line_to(x, panel.y0 - 1.0);
    pb.close();
    if let Some(path) = pb.finish() {
        pixmap.fill_path(
            &path,
            &paint(color),
            tiny_skia::FillRule::Winding,
            Transform::identity(),
            None,
        );
    }
}

fn draw_panel(
    pixmap: &mut Pixmap,
    panel: &Panel,
    title: &str,
    series: &[Series<'_>],
    value: fn(&ImageScore) -> f64,
) {
    let ink = Color::from_rgba8(40, 40, 40, 255);
    let grid = Color::from_rgba8(225, 225, 225, 255);
    let values: Vec<f64> = series
        .iter()
        .flat_map(|(_, c, _)| {
            std::iter::once(value(&c.blank)).chain(c.points.iter().map(|p| value(&p.score)))
        })
        .filter(|v| v.is_finite())
        .collect();
    let (lo, hi, step) = nice_range(
        values.iter().copied().fold(f64::INFINITY, f64::min),
        values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
    );
    draw_text(
        pixmap,
        title,
        panel.x0 + (PANEL_W - text_width(title, 2)) / 2.0,
        panel.y0 - TOP + 8.0,
        2,
        ink,
    );
    // Horizontal grid and value ticks.
    let mut v = lo;
    while v <= hi + step * 1e-6 {
        let (_, y) = panel.at(0.0, v, lo, hi);
        line(pixmap, &[(panel.x0, y), (panel.x0 + PANEL_W, y)], grid, 1.0);
        let label = tick_label(v, step);
        draw_text(
            pixmap,
            &label,
            panel.x0 - 6.0 - text_width(&label, 1),
            y - 4.0,
            1,
            ink,
        );
        v += step;
    }
    // Vertical grid at the checkpoints of the first series.
    if let Some((_, c, _)) = series.first() {
        for p in &c.points {
            let (x, _) = panel.at(p.fraction.sqrt(), lo, lo, hi);
            line(pixmap, &[(x, panel.y0), (x, panel.y0 + PANEL_H)], grid, 1.0);
            let label = format!("{}", p.fraction * 100.0);
            draw_text(
                pixmap,
                &label,
                x - text_width(&label, 1) / 2.0,
                panel.y0 + PANEL_H + 6.0,
                1,
                ink,
            );
        }
    }
    let axis_title = "% of strokes drawn (sqrt scale)";
    draw_text(
        pixmap,
        axis_title,
        panel.x0 + (PANEL_W - text_width(axis_title, 1)) / 2.0,
        panel.y0 + PANEL_H + 24.0,
        1,
        ink,
    );
    line(
        pixmap,
        &[
            (panel.x0, panel.y0),
            (panel.x0, panel.y0 + PANEL_H),
            (panel.x0 + PANEL_W, panel.y0 + PANEL_H),
        ],
        ink,
        1.5,
    );
    for (k, (_, _, onset)) in series.iter().enumerate() {
        if let Some(f) = onset.filter(|f| f.is_finite() && (0.0..=1.0).contains(f)) {
            let (x, _) = panel.at(f.sqrt(), lo, lo, hi);
            onset_mark(
                pixmap,
                panel,
                x,
                rgb(SERIES_COLORS[k % SERIES_COLORS.len()]),
            );
        }
    }
    for (k, (_, c, _)) in series.iter().enumerate() {
        let color = rgb(SERIES_COLORS[k % SERIES_COLORS.len()]);
        let pts: Vec<(f32, f32)> = std::iter::once((0.0, value(&c.blank)))
            .chain(
                c.points
                    .iter()
                    .map(|p| (p.fraction.sqrt(), value(&p.score))),
            )
            .filter(|(_, v)| v.is_finite())
            .map(|(x, v)| panel.at(x, v, lo, hi))
            .collect();
        line(pixmap, &pts, color, 2.0);
        for &(x, y) in &pts {
            if let Some(r) = Rect::from_xywh(x - 2.5, y - 2.5, 5.0, 5.0) {
                pixmap.fill_rect(r, &paint(color), Transform::identity(), None);
            }
        }
    }
}

/// One order on the plot: its label, its progress curve and its face onset (if any).
pub type Series<'a> = (&'a str, &'a ProgressCurve, Option<f64>);

/// The picture of the progress curves of `series`, in series order, with the face onsets
/// marked.
pub fn progress_plot(series: &[Series<'_>]) -> Result<RgbImage> {
    let legend_rows = series.len().div_ceil(LEGEND_COLUMNS).max(1) as f32;
    let width = 2.0 * (LEFT + PANEL_W + RIGHT);
    let height = TOP + PANEL_H + BOTTOM + 12.0 + legend_rows * LEGEND_ROW + 8.0;
    let mut pixmap = Pixmap::new(width as u32, height as u32)
        .ok_or_else(|| CoreError::write("progress plot", "cannot allocate the picture"))?;
    pixmap.fill(Color::WHITE);
    let mae_panel = Panel { x0: LEFT, y0: TOP };
    let ssim_panel = Panel {
        x0: LEFT + PANEL_W + RIGHT + LEFT,
        y0: TOP,
    };
    draw_panel(
        &mut pixmap,
        &mae_panel,
        "MAE (lower is closer)",
        series,
        |s| s.mae,
    );
    draw_panel(
        &mut pixmap,
        &ssim_panel,
        "SSIM (higher is closer)",
        series,
        |s| s.ssim,
    );
    let ink = Color::from_rgba8(40, 40, 40, 255);
    let legend_y = TOP + PANEL_H + BOTTOM + 12.0;
    let column_w = width / LEGEND_COLUMNS as f32;
    for (k, (label, _, onset)) in series.iter().enumerate() {
        let label = match onset {
            Some(f) => format!("{label} (face {f:.2})"),
            None => (*label).to_string(),
        };
        let (col, row) = ((k % LEGEND_COLUMNS) as f32, (k / LEGEND_COLUMNS) as f32);
        let x = 24.0 + col * column_w;
        let y = legend_y + row * LEGEND_ROW;
        let color = rgb(SERIES_COLORS[k % SERIES_COLORS.len()]);
        line(
            &mut pixmap,
            &[(x, y + 6.0), (x + 28.0, y + 6.0)],
            color,
            3.0,
        );
        draw_text(
            &mut pixmap,
            &label,
            x + 36.0,
            y + 6.0 - line_height(2) / 2.0,
            2,
            ink,
        );
    }
    Ok(RgbImage::from_pixmap(&pixmap))
}

/// An opaque pixmap as RGB bytes.
#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::CurvePoint;

    fn curve(scale: f64) -> ProgressCurve {
        let s = |m: f64| ImageScore {
            mae: m,
            ssim: 1.0 - m / 200.0,
            psnr: 20.0,
        };
        ProgressCurve::new(
            s(140.0),
            [0.025, 0.25, 1.0]
                .iter()
                .enumerate()
                .map(|(k, &f)| CurvePoint {
                    fraction: f,
                    strokes: k,
                    score: s(140.0 - scale * (k + 1) as f64 * 30.0),
                })
                .collect(),
        )
    }

    #[test]
    fn each_series_draws_in_its_colour() {
        let (a, b) = (curve(1.0), curve(1.3));
        let img = progress_plot(&[("layered", &a, None), ("random", &b, None)]).unwrap();
        let count =
            |img: &RgbImage, c: [u8; 3]| img.data.chunks_exact(3).filter(|p| *p == c).count();
        assert!(count(&img, SERIES_COLORS[0]) > 200, "first series drawn");
        assert!(count(&img, SERIES_COLORS[1]) > 200, "second series drawn");
        assert_eq!(count(&img, SERIES_COLORS[2]), 0, "no third series");
        // A face onset adds the series' colour in a column of both panels.
        let marked = progress_plot(&[("layered", &a, Some(0.49)), ("random", &b, None)]).unwrap();
        assert!(count(&marked, SERIES_COLORS[0]) > count(&img, SERIES_COLORS[0]) + 100);
        assert_eq!(
            count(&marked, SERIES_COLORS[1]),
            count(&img, SERIES_COLORS[1])
        );
        let column = |img: &RgbImage, x: usize| {
            (0..img.height_px)
                .filter(|y| {
                    let i = (y * img.width_px + x) * 3;
                    img.data[i..i + 3] == SERIES_COLORS[0]
                })
                .count()
        };
        // sqrt(0.49) = 0.7 of the MAE panel's width.
        let x = (LEFT + 0.7 * PANEL_W).round() as usize;
        assert!(column(&marked, x) > 60, "{}", column(&marked, x));
        assert_eq!(nice_range(0.0, 140.0), (0.0, 140.0, 20.0));
    }
}
