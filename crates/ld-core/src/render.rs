//! Step 6 of the method: rendering. Opaque, anti-aliased, round-capped strokes composited in
//! order on a canvas of the paper's colour (white, or a pen file's paper; tiny-skia), with
//! snapshots after given stroke counts.

use tiny_skia::{
    FillRule, LineCap, LineJoin, Paint, PathBuilder, Pixmap, Stroke as SkStroke, Transform,
};

use crate::error::{CoreError, Result};
use crate::plan::Stroke;

/// Default snapshot counts (the paper's figures): 50, 250, 500, 1000 and N.
pub const SNAPSHOT_COUNTS: [usize; 4] = [50, 250, 500, 1000];

/// A canvas being painted.
#[derive(Debug, Clone)]
pub struct Canvas {
    pixmap: Pixmap,
}

/// An RGB image, 3 bytes a pixel, row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RgbImage {
    pub width_px: usize,
    pub height_px: usize,
    pub data: Vec<u8>,
}

/// Read access to a canvas being painted, for strokes that look at what is already there.
pub trait CanvasPixels {
    /// Colour of pixel (x, y).
    fn rgb_at(&self, x: usize, y: usize) -> [u8; 3];
}

impl CanvasPixels for Canvas {
    fn rgb_at(&self, x: usize, y: usize) -> [u8; 3] {
        self.rgb(x, y)
    }
}

impl CanvasPixels for RgbImage {
    fn rgb_at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = (y * self.width_px + x) * 3;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }
}

impl RgbImage {
    /// A white image.
    pub fn white(width_px: usize, height_px: usize) -> Self {
        Self::filled(width_px, height_px, [255; 3])
    }

    /// An image of one colour.
    pub fn filled(width_px: usize, height_px: usize, rgb: [u8; 3]) -> Self {
        Self {
            width_px,
            height_px,
            data: rgb.repeat(width_px * height_px),
        }
    }

    /// The RGB bytes of an opaque pixmap.
    pub fn from_pixmap(pixmap: &Pixmap) -> Self {
        Self {
            width_px: pixmap.width() as usize,
            height_px: pixmap.height() as usize,
            data: pixmap
                .pixels()
                .iter()
                .flat_map(|p| [p.red(), p.green(), p.blue()])
                .collect(),
        }
    }
}

impl Canvas {
    /// A white canvas.
    pub fn new(width_px: usize, height_px: usize) -> Result<Self> {
        Self::on_paper(width_px, height_px, [255; 3])
    }

    /// A canvas of the paper's colour.
    pub fn on_paper(width_px: usize, height_px: usize, paper: [u8; 3]) -> Result<Self> {
        let mut pixmap = u32::try_from(width_px)
            .ok()
            .zip(u32::try_from(height_px).ok())
            .and_then(|(w, h)| Pixmap::new(w, h))
            .ok_or_else(|| {
                CoreError::param(
                    "canvas",
                    format!("cannot allocate a {width_px}x{height_px} canvas"),
                )
            })?;
        pixmap.fill(tiny_skia::Color::from_rgba8(
            paper[0], paper[1], paper[2], 255,
        ));
        Ok(Self { pixmap })
    }

    pub fn width_px(&self) -> usize {
        self.pixmap.width() as usize
    }

    pub fn height_px(&self) -> usize {
        self.pixmap.height() as usize
    }

    /// Colour of pixel (x, y); the canvas is always opaque.
    pub fn rgb(&self, x: usize, y: usize) -> [u8; 3] {
        let p = self.pixmap.pixels()[y * self.width_px() + x];
        [p.red(), p.green(), p.blue()]
    }

    /// Paints one stroke: its [`outline`] filled with the stroke's colour.
    pub fn draw(&mut self, stroke: &Stroke) {
        self.draw_points(&stroke.points, stroke.width_px, stroke.rgb);
    }

    /// Paints the stroke through `points` of `width_px` in colour `rgb`.
    pub fn draw_points(&mut self, points: &[[f32; 2]], width_px: f32, rgb: [u8; 3]) {
        let [r, g, b] = rgb;
        let mut paint = Paint::default();
        paint.set_color_rgba8(r, g, b, 255);
        paint.anti_alias = true;
        if let Some(path) = outline(points, width_px) {
            self.pixmap.fill_path(
                &path,
                &paint,
                FillRule::Winding,
                Transform::identity(),
                None,
            );
        }
    }

    /// The canvas as RGB bytes.
    pub fn to_rgb(&self) -> RgbImage {
        RgbImage::from_pixmap(&self.pixmap)
    }
}

/// The filled shape of a stroke: a smooth curve through its points (quadratic segments through
/// the midpoints) stroked with round caps and joins at `width_px`, or a round dot when it has a
/// single point. Drawing and the footprints of [`crate::footprint`] both fill this shape, so a
/// footprint predicts the canvas exactly.
pub fn outline(points: &[[f32; 2]], width_px: f32) -> Option<tiny_skia::Path> {
    if points.len() == 1 {
        return PathBuilder::from_circle(points[0][0], points[0][1], width_px / 2.0);
    }
    let sk = SkStroke {
        width: width_px,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..SkStroke::default()
    };
    curve_path(points)?.stroke(&sk, 1.0)
}

fn curve_path(pts: &[[f32; 2]]) -> Option<tiny_skia::Path> {
    let mut pb = PathBuilder::new();
    pb.move_to(pts.first()?[0], pts.first()?[1]);
    if pts.len() == 2 {
        pb.line_to(pts[1][0], pts[1][1]);
    } else {
        for w in pts.windows(2).skip(1) {
            let (c, n) = (w[0], w[1]);
            pb.quad_to(c[0], c[1], (c[0] + n[0]) / 2.0, (c[1] + n[1]) / 2.0);
        }
        let last = pts[pts.len() - 1];
        pb.line_to(last[0], last[1]);
    }
    pb.finish()
}

/// The snapshot counts for a plan of `n` strokes: the defaults below n, then n.
pub fn snapshot_counts(n: usize) -> Vec<usize> {
    let mut v: Vec<usize> = SNAPSHOT_COUNTS.iter().copied().filter(|&c| c < n).collect();
    v.push(n);
    v
}

/// Renders strokes in the given order on white, returning the final painting and a snapshot
/// after each count in `snapshots` (ascending).
pub fn render_in_order(
    width_px: usize,
    height_px: usize,
    strokes: &[Stroke],
    order: &[usize],
    snapshots: &[usize],
) -> Result<(RgbImage, Vec<(usize, RgbImage)>)> {
    render_on_paper([255; 3], (width_px, height_px), strokes, order, snapshots)
}

/// [`render_in_order`] on a paper of colour `paper`.
pub fn render_on_paper(
    paper: [u8; 3],
    (width_px, height_px): (usize, usize),
    strokes: &[Stroke],
    order: &[usize],
    snapshots: &[usize],
) -> Result<(RgbImage, Vec<(usize, RgbImage)>)> {
    let mut canvas = Canvas::on_paper(width_px, height_px, paper)?;
    let mut shots = Vec::with_capacity(snapshots.len());
    let mut next = snapshots.iter().peekable();
    while next.peek() == Some(&&0) {
        shots.push((0, canvas.to_rgb()));
        next.next();
    }
    for (done, &i) in order.iter().enumerate() {
        canvas.draw(&strokes[i]);
        while next.peek() == Some(&&(done + 1)) {
            shots.push((done + 1, canvas.to_rgb()));
            next.next();
        }
    }
    Ok((canvas.to_rgb(), shots))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(points: Vec<[f32; 2]>, rgb: [u8; 3]) -> Stroke {
        Stroke::for_tests(points, 6.0, rgb)
    }

    #[test]
    fn a_stroke_covers_its_width_along_its_length_and_nothing_far_away() {
        let mut c = Canvas::new(64, 32).unwrap();
        c.draw(&stroke(
            vec![[10.0, 16.0], [30.0, 16.0], [50.0, 16.0]],
            [200, 0, 0],
        ));
        let img = c.to_rgb();
        let painted = img
            .data
            .chunks_exact(3)
            .filter(|p| p != &[255, 255, 255])
            .count();
        // 40 px long, 6 px wide, plus two round caps of radius 3 and an anti-aliased rim.
        let ideal = 40.0 * 6.0 + std::f32::consts::PI * 9.0;
        assert!(
            (painted as f32) > ideal * 0.9 && (painted as f32) < ideal * 1.4,
            "{painted} vs {ideal}"
        );
        assert_eq!(c.rgb(30, 16), [200, 0, 0], "opaque in the middle");
        assert_eq!(c.rgb(30, 5), [255, 255, 255]);
        assert_eq!(c.rgb(60, 16), [255, 255, 255]);
    }

    #[test]
    fn a_single_point_is_a_dot_and_later_strokes_cover_earlier_ones() {
        let mut c = Canvas::new(20, 20).unwrap();
        c.draw(&stroke(vec![[10.0, 10.0]], [0, 0, 255]));
        assert_eq!(c.rgb(10, 10), [0, 0, 255]);
        c.draw(&stroke(vec![[2.0, 10.0], [18.0, 10.0]], [0, 255, 0]));
        assert_eq!(c.rgb(10, 10), [0, 255, 0]);
    }

    #[test]
    fn snapshots_are_taken_at_the_counts() {
        let s: Vec<Stroke> = (0..5)
            .map(|i| stroke(vec![[2.0 + 3.0 * i as f32, 5.0]], [0, 0, 0]))
            .collect();
        let (fin, shots) = render_in_order(20, 10, &s, &[0, 1, 2, 3, 4], &[2, 5]).unwrap();
        assert_eq!(
            shots.iter().map(|(n, _)| *n).collect::<Vec<_>>(),
            vec![2, 5]
        );
        assert_eq!(shots[1].1, fin);
        assert_ne!(shots[0].1, fin);
        assert_eq!(snapshot_counts(2000), vec![50, 250, 500, 1000, 2000]);
        assert_eq!(snapshot_counts(300), vec![50, 250, 300]);
    }
}
