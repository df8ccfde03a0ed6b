//! The picture outputs of a plan: `painting.png`, `progress/*.png` snapshots and `order.gif`,
//! an animation of the drawing order. Each file is written to a temporary name and renamed.

use std::collections::HashMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use image::{ImageFormat, RgbImage as ImgRgb};

use crate::atomic::write_bytes;
use crate::error::{CoreError, Result};
use crate::plan::Plan;
use crate::render::{Canvas, RgbImage};

/// Frames of `order.gif` besides the last one.
pub const GIF_FRAMES: usize = 48;
/// Longest side of `order.gif`; larger canvases are shown downscaled.
pub const GIF_MAX_SIDE_PX: usize = 400;

/// Encodes an RGB image as PNG bytes.
pub fn png_bytes(img: &RgbImage) -> Result<Vec<u8>> {
    let buf = ImgRgb::from_raw(img.width_px as u32, img.height_px as u32, img.data.clone())
        .ok_or_else(|| CoreError::write("png", "image buffer has the wrong size"))?;
    let mut out = Cursor::new(Vec::new());
    buf.write_to(&mut out, ImageFormat::Png)
        .map_err(|e| CoreError::write("png", e))?;
    Ok(out.into_inner())
}

/// Writes an RGB image as PNG (atomically).
pub fn write_png(img: &RgbImage, path: &Path) -> Result<()> {
    let bytes = png_bytes(img).map_err(|e| CoreError::write(path, e))?;
    write_bytes(path, &bytes)
}

/// File name of the snapshot after `count` strokes of a plan of `n`.
pub fn snapshot_name(count: usize, n: usize) -> String {
    let digits = n.to_string().len().max(4);
    format!("{count:0digits$}.png")
}

/// Writes each snapshot into `dir` (created if needed); returns the paths.
pub fn write_snapshots(
    snapshots: &[(usize, RgbImage)],
    n: usize,
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| CoreError::write(dir, e))?;
    snapshots
        .iter()
        .map(|(count, img)| {
            let p = dir.join(snapshot_name(*count, n));
            write_png(img, &p).map(|()| p)
        })
        .collect()
}

/// A rectangle of pixels `[x0, x1) × [y0, y1)`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Rect {
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
}

impl Rect {
    fn is_empty(&self) -> bool {
        self.x0 >= self.x1 || self.y0 >= self.y1
    }

    fn union(self, o: Rect) -> Rect {
        if self.is_empty() {
            return o;
        }
        if o.is_empty() {
            return self;
        }
        Rect {
            x0: self.x0.min(o.x0),
            y0: self.y0.min(o.y0),
            x1: self.x1.max(o.x1),
            y1: self.y1.max(o.y1),
        }
    }

    const EMPTY: Rect = Rect {
        x0: 0,
        y0: 0,
        x1: 0,
        y1: 0,
    };
}

/// The canvas pixels a stroke may touch: its points' box grown by half its width and a
/// pixel of anti-aliasing (its outline stays inside the points' hull), clipped to `w`×`h`.
fn stroke_rect(s: &crate::plan::Stroke, w: usize, h: usize) -> Rect {
    let whole = Rect {
        x0: 0,
        y0: 0,
        x1: w,
        y1: h,
    };
    let r = s.width_px / 2.0 + 2.0;
    let (mut x0, mut y0, mut x1, mut y1) = (f32::MAX, f32::MAX, f32::MIN, f32::MIN);
    for &[x, y] in &s.points {
        x0 = x0.min(x);
        y0 = y0.min(y);
        x1 = x1.max(x);
        y1 = y1.max(y);
    }
    if s.points.is_empty() || ![x0, y0, x1, y1, r].iter().all(|v| v.is_finite()) {
        return whole;
    }
    let clip = |v: f32, max: usize| (v.max(0.0) as usize).min(max);
    Rect {
        x0: clip((x0 - r).floor(), w),
        y0: clip((y0 - r).floor(), h),
        x1: clip((x1 + r).ceil() + 1.0, w),
        y1: clip((y1 + r).ceil() + 1.0, h),
    }
}

/// Writes into `frame` (`gw` pixels wide, RGB) the `factor`×`factor` block averages of the
/// canvas over the frame pixels that cover the canvas rectangle `dirty`.
fn downscale_into(
    canvas: &Canvas,
    factor: usize,
    frame: &mut [u8],
    gw: usize,
    gh: usize,
    dirty: Rect,
) {
    let area = (factor * factor) as u32;
    let gy1 = dirty.y1.div_ceil(factor).min(gh);
    let gx1 = dirty.x1.div_ceil(factor).min(gw);
    for gy in dirty.y0 / factor..gy1 {
        for gx in dirty.x0 / factor..gx1 {
            let mut acc = [0u32; 3];
            for y in gy * factor..(gy + 1) * factor {
                for x in gx * factor..(gx + 1) * factor {
                    let p = canvas.rgb(x, y);
                    acc[0] += u32::from(p[0]);
                    acc[1] += u32::from(p[1]);
                    acc[2] += u32::from(p[2]);
                }
            }
            let i = (gy * gw + gx) * 3;
            frame[i] = (acc[0] / area) as u8;
            frame[i + 1] = (acc[1] / area) as u8;
            frame[i + 2] = (acc[2] / area) as u8;
        }
    }
}

/// The one palette of `order.gif`: the most frequent colours of its frames (the pens and
/// the paper come first: they cover most pixels), at most 256; any other colour (an
/// anti-aliased edge) is shown as its nearest entry.
struct GifPalette {
    colors: Vec<[u8; 3]>,
    index: HashMap<[u8; 3], u8>,
}

impl GifPalette {
    /// Counts each frame's changed pixels (inside `changed[i]`, all of the first frame's).
    fn of_frames(frames: &[Vec<u8>], changed: &[Rect], gw: usize) -> Self {
        let mut counts: HashMap<[u8; 3], u64> = HashMap::new();
        for (i, (frame, r)) in frames.iter().zip(changed).enumerate() {
            let prev = i.checked_sub(1).map(|p| &frames[p]);
            for y in r.y0..r.y1 {
                for x in r.x0..r.x1 {
                    let j = (y * gw + x) * 3;
                    let px = [frame[j], frame[j + 1], frame[j + 2]];
                    if prev.is_some_and(|p| p[j..j + 3] == px) {
                        continue;
                    }
                    *counts.entry(px).or_insert(0) += 1;
                }
            }
        }
        let mut by_count: Vec<([u8; 3], u64)> = counts.into_iter().collect();
        by_count.sort_unstable_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
        let colors: Vec<[u8; 3]> = by_count.iter().take(256).map(|c| c.0).collect();
        let index = colors
            .iter()
            .enumerate()
            .map(|(i, &c)| (c, i as u8))
            .collect();
        Self { colors, index }
    }

    /// The palette entry that shows `rgb`: itself, else the nearest (remembered).
    fn index_of(&mut self, rgb: [u8; 3]) -> u8 {
        if let Some(&i) = self.index.get(&rgb) {
            return i;
        }
        let dist = |c: &[u8; 3]| -> i32 {
            c.iter()
                .zip(&rgb)
                .map(|(&a, &b)| (i32::from(a) - i32::from(b)).pow(2))
                .sum()
        };
        let mut best = (0, i32::MAX);
        for (i, c) in self.colors.iter().enumerate() {
            let d = dist(c);
            if d < best.1 {
                best = (i, d);
            }
        }
        let i = best.0 as u8;
        self.index.insert(rgb, i);
        i
    }

    fn rgb_bytes(&self) -> Vec<u8> {
        let mut bytes: Vec<u8> = self.colors.iter().flatten().copied().collect();
        // A GIF palette has a power-of-two length of at least 2 entries.
        let len = self.colors.len().max(2).next_power_of_two();
        bytes.resize(len * 3, 0);
        bytes
    }
}

/// Encodes `order.gif`: the painting growing in drawing order, ending on the full painting.
/// One global palette (the frames' own colours); each frame after the first holds only the
/// rectangle that changed and keeps the one before under it.
pub fn order_gif_bytes(plan: &Plan) -> Result<Vec<u8>> {
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    let factor = w.max(h).div_ceil(GIF_MAX_SIDE_PX).max(1);
    let (gw, gh) = ((w / factor).max(1), (h / factor).max(1));
    let too_big = || CoreError::write("order.gif", "frame larger than 65535 px");
    let gw16 = u16::try_from(gw).map_err(|_| too_big())?;
    let gh16 = u16::try_from(gh).map_err(|_| too_big())?;
    let n = plan.strokes.len();
    let every = n.div_ceil(GIF_FRAMES).max(1);
    let paper = plan.paper_rgb();
    let mut canvas = Canvas::on_paper(w, h, paper)?;
    // Each frame's pixels, the rectangle that changed since the one before (in frame
    // pixels) and how long it shows, in 1/100 s.
    let mut frames: Vec<Vec<u8>> = Vec::with_capacity(GIF_FRAMES + 2);
    let mut changed: Vec<Rect> = Vec::with_capacity(GIF_FRAMES + 2);
    let mut delays: Vec<u16> = Vec::with_capacity(GIF_FRAMES + 2);
    frames.push(paper.repeat(gw * gh));
    changed.push(Rect {
        x0: 0,
        y0: 0,
        x1: gw,
        y1: gh,
    });
    delays.push(30);
    let mut dirty = Rect::EMPTY;
    for (i, s) in plan.strokes.iter().enumerate() {
        canvas.draw(s);
        dirty = dirty.union(stroke_rect(s, w, h));
        let done = i + 1;
        if done % every == 0 || done == n {
            let prev = frames.last().map_or_else(Vec::new, Clone::clone);
            let mut frame = prev.clone();
            downscale_into(&canvas, factor, &mut frame, gw, gh, dirty);
            changed.push(changed_rect(&prev, &frame, gw, gh));
            frames.push(frame);
            delays.push(if done == n { 250 } else { 12 });
            dirty = Rect::EMPTY;
        }
    }
    let mut palette = GifPalette::of_frames(&frames, &changed, gw);
    let mut out = Vec::new();
    {
        let gif_err = |e: gif::EncodingError| CoreError::write("order.gif", e);
        let mut enc =
            gif::Encoder::new(&mut out, gw16, gh16, &palette.rgb_bytes()).map_err(gif_err)?;
        enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
        for ((frame, r), &delay) in frames.iter().zip(&changed).zip(&delays) {
            // A frame cannot be empty: an unchanged one repeats its first pixel.
            let r = if r.is_empty() {
                Rect {
                    x0: 0,
                    y0: 0,
                    x1: 1,
                    y1: 1,
                }
            } else {
                *r
            };
            let mut indices = Vec::with_capacity((r.x1 - r.x0) * (r.y1 - r.y0));
            for y in r.y0..r.y1 {
                for px in frame[(y * gw + r.x0) * 3..(y * gw + r.x1) * 3].chunks_exact(3) {
                    indices.push(palette.index_of([px[0], px[1], px[2]]));
                }
            }
            let mut f = gif::Frame::from_indexed_pixels(
                (r.x1 - r.x0) as u16,
                (r.y1 - r.y0) as u16,
                indices,
                None,
            );
            f.left = r.x0 as u16;
            f.top = r.y0 as u16;
            f.delay = delay;
            f.dispose = gif::DisposalMethod::Keep;
            enc.write_frame(&f).map_err(gif_err)?;
        }
        enc.into_inner().map_err(gif_err)?;
    }
    Ok(out)
}

/// The smallest rectangle (frame pixels) holding every pixel that differs between the
/// frames `a` and `b`; empty when none does.
fn changed_rect(a: &[u8], b: &[u8], w: usize, h: usize) -> Rect {
    let mut r = Rect::EMPTY;
    for y in 0..h {
        let row = y * w * 3..(y + 1) * w * 3;
        let (ra, rb) = (&a[row.clone()], &b[row]);
        if ra == rb {
            continue;
        }
        let first = ra
            .chunks_exact(3)
            .zip(rb.chunks_exact(3))
            .position(|(p, q)| p != q);
        let last = ra
            .chunks_exact(3)
            .zip(rb.chunks_exact(3))
            .rposition(|(p, q)| p != q);
        if let (Some(f), Some(l)) = (first, last) {
            r = r.union(Rect {
                x0: f,
                y0: y,
                x1: l + 1,
                y1: y + 1,
            });
        }
    }
    r
}

/// Writes `order.gif` (atomically).
pub fn write_order_gif(plan: &Plan, path: &Path) -> Result<()> {
    let bytes = order_gif_bytes(plan).map_err(|e| CoreError::write(path, e))?;
    write_bytes(path, &bytes)
}

#[cfg(test)]
mod tests {
    use image::AnimationDecoder;

    use super::*;
    use crate::strokes::StrokeMethod;
    use crate::{PlanParams, plan_scene, synthetic};

    /// The canvas after each of `counts` strokes, averaged over `factor` blocks the plain way.
    fn true_frames(plan: &Plan, counts: &[usize], factor: usize) -> Vec<Vec<u8>> {
        let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
        let (gw, gh) = (w / factor, h / factor);
        let mut canvas = Canvas::new(w, h).unwrap();
        let mut out = Vec::new();
        let mut drawn = 0;
        for &c in counts {
            for s in &plan.strokes[drawn..c] {
                canvas.draw(s);
            }
            drawn = c;
            let mut f = Vec::new();
            for gy in 0..gh {
                for gx in 0..gw {
                    for ch in 0..3 {
                        let mut sum = 0u32;
                        for y in gy * factor..(gy + 1) * factor {
                            for x in gx * factor..(gx + 1) * factor {
                                sum += u32::from(canvas.rgb(x, y)[ch]);
                            }
                        }
                        f.push((sum / (factor * factor) as u32) as u8);
                    }
                }
            }
            out.push(f);
        }
        out
    }

    #[test]
    fn order_gif_shows_the_canvas_after_each_step_in_the_pens_exact_colours() {
        // 820 px wide: shown at a third of its size (GIF_MAX_SIDE_PX).
        let scene = synthetic::scene(820, 200);
        let params = PlanParams {
            n: 300,
            k: Some(4),
            stroke_method: StrokeMethod::Plain,
            ..PlanParams::default()
        };
        let plan = plan_scene(&scene, &params, &mut |_, _, _| {}).unwrap().plan;
        let bytes = order_gif_bytes(&plan).unwrap();
        assert_eq!(bytes, order_gif_bytes(&plan).unwrap(), "deterministic");
        let decoded: Vec<_> = image::codecs::gif::GifDecoder::new(Cursor::new(&bytes))
            .unwrap()
            .into_frames()
            .collect_frames()
            .unwrap();
        let every = 300usize.div_ceil(GIF_FRAMES);
        let mut counts = vec![0];
        counts.extend((1..=300).filter(|d| d % every == 0 || *d == 300));
        assert_eq!(decoded.len(), counts.len());
        let truth = true_frames(&plan, &counts, 3);
        let pens: Vec<[u8; 3]> = plan
            .meta
            .palette
            .iter()
            .copied()
            .chain([[255, 255, 255]])
            .collect();
        for (i, (got, want)) in decoded.iter().zip(&truth).enumerate() {
            let got = got.buffer();
            assert_eq!((got.width(), got.height()), (273, 66));
            let got: Vec<u8> = got.pixels().flat_map(|p| [p[0], p[1], p[2]]).collect();
            let err: u64 = got
                .iter()
                .zip(want)
                .map(|(&a, &b)| u64::from(a.abs_diff(b)))
                .sum();
            let mae = err as f64 / got.len() as f64;
            assert!(mae < 2.0, "frame {i}: MAE {mae}");
            for (g, t) in got.chunks_exact(3).zip(want.chunks_exact(3)) {
                if pens.iter().any(|p| p == t) {
                    assert_eq!(g, t, "frame {i}: a pen's colour is shown exactly");
                }
            }
        }
    }
}
