//! The footprint of a stroke: the pixels it paints and how much of each (anti-aliased
//! coverage), rasterised exactly as [`crate::render::Canvas`] draws it. Painting a footprint
//! with [`paint`] gives the canvas the canvas itself would get, byte for byte, so the change a
//! stroke makes — and the error it adds or removes — is computed over its own pixels, never by
//! re-rendering the canvas.

use tiny_skia::{FillRule, Mask, Transform};

use crate::reference::Reference;
use crate::render::{RgbImage, outline};

/// The pixels a stroke covers, with their coverage.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Footprint {
    /// Row-major pixel indices with non-zero coverage, ascending.
    pub pixels: Vec<u32>,
    /// Coverage of each pixel in 1..=255 (255: the stroke's colour replaces the canvas).
    pub coverage: Vec<u8>,
}

impl Footprint {
    /// The footprint of a stroke through `points` of `width_px` on a `width × height` canvas.
    pub fn of(points: &[[f32; 2]], width_px: f32, canvas_w: usize, canvas_h: usize) -> Self {
        let Some(path) = outline(points, width_px) else {
            return Self::default();
        };
        let b = path.bounds();
        // The rasteriser's own bounds (rounded out), clipped to the canvas.
        let x0 = b.left().floor().max(0.0);
        let y0 = b.top().floor().max(0.0);
        let x1 = b.right().ceil().min(canvas_w as f32);
        let y1 = b.bottom().ceil().min(canvas_h as f32);
        if !(x1 > x0 && y1 > y0) {
            return Self::default();
        }
        let (w, h) = ((x1 - x0) as u32, (y1 - y0) as u32);
        // Translating by whole pixels is exact in f32 here (every coordinate is ≥ the offset or
        // the offset is 0), so the mask sees the very edges the canvas sees.
        let Some(path) = path.transform(Transform::from_translate(-x0, -y0)) else {
            return Self::default();
        };
        let Some(mut mask) = Mask::new(w, h) else {
            return Self::default();
        };
        mask.fill_path(&path, FillRule::Winding, true, Transform::identity());
        let (ox, oy) = (x0 as usize, y0 as usize);
        // Counted first, so that the footprints a plan keeps hold no spare capacity.
        let count = mask.data().iter().filter(|&&a| a > 0).count();
        let mut fp = Self {
            pixels: Vec::with_capacity(count),
            coverage: Vec::with_capacity(count),
        };
        for (row, line) in mask.data().chunks_exact(w as usize).enumerate() {
            let base = (oy + row) * canvas_w + ox;
            for (col, &a) in line.iter().enumerate() {
                if a > 0 {
                    fp.pixels.push((base + col) as u32);
                    fp.coverage.push(a);
                }
            }
        }
        fp
    }

    /// A quick estimate of [`Footprint::of`] for ranking candidate strokes: in each pixel row,
    /// the span between the first and last pixel centre within `width_px / 2` of the polyline
    /// through the points (discs every pixel along it; the canvas draws a smooth curve through
    /// their midpoints, within a fraction of a pixel of it), fully covered. Close to the
    /// rasteriser's footprint, not equal — a row the stroke crosses twice is filled between —
    /// so decisions that must be exact use [`Footprint::of`]. With `row_step` > 1 only the
    /// rows whose index is a multiple of it are kept (a sample of the footprint).
    pub fn estimate(
        points: &[[f32; 2]],
        width_px: f32,
        canvas_w: usize,
        canvas_h: usize,
        row_step: usize,
    ) -> Self {
        let row_step = row_step.max(1);
        let Some(&first) = points.first() else {
            return Self::default();
        };
        let r = width_px / 2.0;
        let (mut y0, mut y1) = (first[1], first[1]);
        for p in points {
            y0 = y0.min(p[1]);
            y1 = y1.max(p[1]);
        }
        // Rows whose centres can be within r of the line.
        let row0 = ((y0 - r - 0.5).ceil().max(0.0) as usize).next_multiple_of(row_step);
        let row1 = ((y1 + r - 0.5).floor() + 1.0).clamp(0.0, canvas_h as f32) as usize;
        if row1 <= row0 {
            return Self::default();
        }
        let rows = (row1 - row0).div_ceil(row_step);
        let mut span = vec![(f32::INFINITY, f32::NEG_INFINITY); rows];
        let mut disc = |cx: f32, cy: f32| {
            let lo = ((cy - r - 0.5).ceil().max(row0 as f32)) as usize;
            let hi = (((cy + r - 0.5).floor() + 1.0).max(0.0) as usize).min(row1);
            for y in (lo.next_multiple_of(row_step)..hi).step_by(row_step) {
                let dy = y as f32 + 0.5 - cy;
                let half = (r * r - dy * dy).max(0.0).sqrt();
                let s = &mut span[(y - row0) / row_step];
                s.0 = s.0.min(cx - half);
                s.1 = s.1.max(cx + half);
            }
        };
        disc(first[0], first[1]);
        for w in points.windows(2) {
            let (dx, dy) = (w[1][0] - w[0][0], w[1][1] - w[0][1]);
            let steps = (dx * dx + dy * dy).sqrt().ceil().max(1.0);
            for k in 1..=steps as usize {
                let t = k as f32 / steps;
                disc(w[0][0] + t * dx, w[0][1] + t * dy);
            }
        }
        let spans: Vec<(usize, usize)> = span
            .iter()
            .map(|&(lo, hi)| {
                // Pixels whose centres x + 0.5 lie in [lo, hi].
                let x0 = (lo - 0.5).ceil().max(0.0);
                let x1 = ((hi - 0.5).floor() + 1.0).min(canvas_w as f32);
                if x1 > x0 {
                    (x0 as usize, x1 as usize)
                } else {
                    (0, 0)
                }
            })
            .collect();
        let count: usize = spans.iter().map(|s| s.1 - s.0).sum();
        let mut fp = Self {
            pixels: Vec::with_capacity(count),
            coverage: vec![255; count],
        };
        for (k, &(x0, x1)) in spans.iter().enumerate() {
            let base = (row0 + k * row_step) * canvas_w;
            fp.pixels.extend((x0..x1).map(|x| (base + x) as u32));
        }
        fp
    }

    /// Number of covered pixels.
    pub fn len(&self) -> usize {
        self.pixels.len()
    }

    /// `true` when the stroke covers no pixel.
    pub fn is_empty(&self) -> bool {
        self.pixels.is_empty()
    }

    /// (pixel index, coverage) pairs in row-major order.
    pub fn iter(&self) -> impl Iterator<Item = (usize, u8)> + '_ {
        self.pixels
            .iter()
            .zip(&self.coverage)
            .map(|(&i, &a)| (i as usize, a))
    }
}

/// One channel of an opaque colour `src` laid at coverage `a` over `dst`, rounded as the
/// canvas's rasteriser rounds it (coverage 255 gives `src`, 0 gives `dst`).
#[inline]
pub fn blend(dst: u8, src: u8, a: u8) -> u8 {
    let a = u16::from(a);
    ((u16::from(dst) * (255 - a) + u16::from(src) * a + 255) >> 8) as u8
}

/// [`blend`] on the three channels.
#[inline]
pub fn blend_rgb(dst: [u8; 3], src: [u8; 3], a: u8) -> [u8; 3] {
    [
        blend(dst[0], src[0], a),
        blend(dst[1], src[1], a),
        blend(dst[2], src[2], a),
    ]
}

/// Paints colour `rgb` over a footprint of `image`.
pub fn paint(image: &mut RgbImage, fp: &Footprint, rgb: [u8; 3]) {
    for (i, a) in fp.iter() {
        let px = &mut image.data[i * 3..i * 3 + 3];
        for c in 0..3 {
            px[c] = blend(px[c], rgb[c], a);
        }
    }
}

/// Paints footprints in order on a white canvas — the painting [`crate::render::render_in_order`]
/// renders from the same strokes, byte for byte — with a snapshot after each count in
/// `snapshots` (ascending).
pub fn paint_in_order<'f>(
    width_px: usize,
    height_px: usize,
    strokes: impl Iterator<Item = (&'f Footprint, [u8; 3])>,
    snapshots: &[usize],
) -> (RgbImage, Vec<(usize, RgbImage)>) {
    let mut image = RgbImage::white(width_px, height_px);
    let mut shots = Vec::with_capacity(snapshots.len());
    let mut next = snapshots.iter().peekable();
    while next.next_if(|&&c| c == 0).is_some() {
        shots.push((0, image.clone()));
    }
    for (done, (fp, rgb)) in strokes.enumerate() {
        paint(&mut image, fp, rgb);
        while next.next_if(|&&c| c == done + 1).is_some() {
            shots.push((done + 1, image.clone()));
        }
    }
    (image, shots)
}

/// The colour of the reference under a footprint: its coverage-weighted mean.
pub fn mean_color(reference: &Reference, fp: &Footprint) -> Option<[f32; 3]> {
    weighted_mean(fp.iter().map(|(i, a)| {
        let px = &reference.rgb[i * 3..i * 3 + 3];
        (f32::from(a), [px[0], px[1], px[2]])
    }))
}

/// The weighted mean of colours given as (weight, colour); `None` when no weight.
pub fn weighted_mean(colors: impl Iterator<Item = (f32, [f32; 3])>) -> Option<[f32; 3]> {
    let mut sum = [0f32; 4];
    for (w, c) in colors {
        sum[0] += w * c[0];
        sum[1] += w * c[1];
        sum[2] += w * c[2];
        sum[3] += w;
    }
    (sum[3] > 0.0).then(|| [sum[0] / sum[3], sum[1] / sum[3], sum[2] / sum[3]])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::Stroke;
    use crate::render::Canvas;
    use crate::rng::Rng;

    #[test]
    fn painting_footprints_reproduces_the_canvas_byte_for_byte() {
        // Random curved strokes (some off the border, some dots, odd widths) over one another.
        let (w, h) = (97, 71);
        let mut canvas = Canvas::new(w, h).unwrap();
        let mut image = RgbImage::white(w, h);
        let mut rng = Rng::new(11, 0);
        let coord = |rng: &mut Rng, n: usize| (rng.unit_f64() * (n as f64 + 20.0) - 10.0) as f32;
        for k in 0..400 {
            let count = 1 + rng.below(9);
            let mut p = [coord(&mut rng, w), coord(&mut rng, h)];
            let mut points = vec![p];
            for _ in 1..count {
                p = [
                    p[0] + (rng.unit_f64() * 12.0 - 6.0) as f32,
                    p[1] + (rng.unit_f64() * 12.0 - 6.0) as f32,
                ];
                points.push([
                    (p[0] * 100.0).round() / 100.0,
                    (p[1] * 100.0).round() / 100.0,
                ]);
            }
            let width = [6.0, 2.5, 11.0, 1.5][k % 4];
            let rgb = [
                rng.below(256) as u8,
                rng.below(256) as u8,
                rng.below(256) as u8,
            ];
            let s = Stroke::for_tests(points, width, rgb);
            canvas.draw(&s);
            paint(&mut image, &Footprint::of(&s.points, s.width_px, w, h), rgb);
            assert_eq!(canvas.to_rgb(), image, "stroke {k}: {:?}", s.points);
        }
    }

    #[test]
    fn painting_in_order_gives_the_render_and_its_snapshots() {
        let (w, h) = (50, 40);
        let strokes: Vec<Stroke> = (0..7)
            .map(|k| {
                let y = 5.0 + 4.0 * k as f32;
                Stroke::for_tests(
                    vec![[3.0, y], [25.0, y + 7.0], [46.0, y]],
                    6.0,
                    [30 * k as u8, 90, 200],
                )
            })
            .collect();
        let order: Vec<usize> = (0..7).collect();
        let want = crate::render::render_in_order(w, h, &strokes, &order, &[0, 3, 7]).unwrap();
        let fps: Vec<Footprint> = strokes
            .iter()
            .map(|s| Footprint::of(&s.points, 6.0, w, h))
            .collect();
        let got = paint_in_order(
            w,
            h,
            fps.iter().zip(strokes.iter().map(|s| s.rgb)),
            &[0, 3, 7],
        );
        assert_eq!(got, want);
    }

    #[test]
    fn footprint_covers_the_stroke_and_clips_to_the_canvas() {
        let fp = Footprint::of(&[[10.0, 16.0], [30.0, 16.0], [50.0, 16.0]], 6.0, 64, 32);
        let full = fp.coverage.iter().filter(|&&a| a == 255).count();
        assert!((200..=260).contains(&full), "{full} fully covered pixels");
        assert!(fp.pixels.windows(2).all(|p| p[0] < p[1]));
        assert!(fp.pixels.contains(&(16 * 64 + 30)));
        let off = Footprint::of(&[[-2.0, 0.0], [3.0, 0.0]], 6.0, 8, 8);
        assert!(!off.is_empty() && off.pixels.iter().all(|&i| i < 64));
        assert!(Footprint::of(&[[-50.0, -50.0]], 6.0, 8, 8).is_empty());
    }

    #[test]
    fn the_estimate_is_close_to_the_footprint() {
        for pts in [
            vec![
                [10.0, 16.0],
                [13.0, 16.5],
                [16.0, 17.5],
                [19.0, 19.0],
                [22.0, 21.0],
            ],
            vec![[30.0, 10.0], [30.0, 40.0]],
            vec![[20.5, 20.5]],
            vec![[1.0, 1.0], [40.0, 60.0]],
        ] {
            let exact = Footprint::of(&pts, 6.0, 64, 64);
            let est = Footprint::estimate(&pts, 6.0, 64, 64, 1);
            let sum = |f: &Footprint| f.coverage.iter().map(|&a| f64::from(a)).sum::<f64>();
            let (a, b) = (sum(&exact), sum(&est));
            assert!((a - b).abs() < 0.06 * a, "{pts:?}: coverage {a} vs {b}");
            let at =
                |f: &Footprint, i: u32| f.pixels.binary_search(&i).map_or(0, |k| f.coverage[k]);
            for (&i, &c) in exact.pixels.iter().zip(&exact.coverage) {
                assert!(c < 255 || at(&est, i) == 255, "{pts:?}: pixel {i} missed");
            }
            for &i in &est.pixels {
                assert!(at(&exact, i) > 0, "{pts:?}: pixel {i} not painted");
            }
        }
    }

    #[test]
    fn blend_is_exact_at_the_ends_and_monotone() {
        for d in [0u8, 17, 128, 255] {
            for s in [0u8, 99, 255] {
                assert_eq!(blend(d, s, 255), s);
                assert_eq!(blend(d, s, 0), d);
                assert_eq!(blend(s, s, 77), s, "same colour stays");
            }
        }
        let v: Vec<u8> = (0..=255).map(|a| blend(0, 255, a)).collect();
        assert!(v.windows(2).all(|p| p[0] <= p[1]));
    }
}
