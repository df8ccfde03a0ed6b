//! Step 5 of the method: curved strokes grown from seeds, in the manner of Hertzmann's
//! painterly rendering as varied by AniPainter.
//!
//! The colour is sampled at the seed from a blurred reference (and snapped to the palette);
//! the path follows the normal of the image gradient (along edges, not across them) in both
//! directions from the seed, with a curvature filter; it stops at the maximum length, at the
//! canvas border, or — once past the minimum length — where the reference differs from the
//! stroke colour more than from the current canvas.

use std::collections::HashMap;

use crate::color::rgb_u8;
use crate::palette::Palette;
use crate::plan::Stroke;
use crate::reference::Reference;
use crate::render::CanvasPixels;

pub use crate::params::StrokeMethod;

/// Gradient magnitudes below this (Sobel units on 0–255 luminance) count as flat: the stroke
/// keeps its previous direction there.
const FLAT_GRADIENT: f32 = 4.0;

/// Stroke-growing parameters.
#[derive(Debug, Clone, Copy)]
pub struct StrokeParams {
    pub width_px: f32,
    pub min_length_px: f32,
    pub max_length_px: f32,
    pub curvature: f32,
    /// Direction of the first step (unit vector); `None` follows the image. With curvature 0
    /// the stroke keeps it: a straight stroke in a chosen direction.
    pub heading: Option<(f32, f32)>,
}

#[cfg(test)]
impl StrokeParams {
    /// Width 6 px, following the image (no fixed heading).
    pub(crate) fn for_tests(min_length_px: f32, max_length_px: f32, curvature: f32) -> Self {
        Self {
            width_px: 6.0,
            min_length_px,
            max_length_px,
            curvature,
            heading: None,
        }
    }
}

/// Colour of a stroke: palette index and RGB.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeColor {
    pub index: usize,
    pub rgb: [u8; 3],
}

/// Picks the colour of a stroke of `width_px` at a seed: the reference colour, snapped to the
/// palette if any. Without a palette, colours are collected in order of first use into
/// `free_palette`.
pub fn stroke_color(
    reference: &Reference,
    (x, y): (usize, usize),
    width_px: f32,
    palette: Option<&Palette>,
    free_palette: &mut FreePalette,
) -> StrokeColor {
    let sampled = rgb_u8(reference.at(x, y));
    match palette {
        Some(p) => {
            let index = p.snap(sampled, width_px);
            StrokeColor {
                index,
                rgb: p.colors[index],
            }
        }
        None => StrokeColor {
            index: free_palette.index(sampled),
            rgb: sampled,
        },
    }
}

/// The colours of a plan without a palette, in order of first use, with the index of each
/// (a plan of tens of thousands of strokes has thousands of them: looking one up is a hash,
/// not a search).
#[derive(Debug, Clone, Default)]
pub struct FreePalette {
    colors: Vec<[u8; 3]>,
    index: HashMap<[u8; 3], usize>,
}

impl FreePalette {
    /// The index of `rgb`, added at the end when it is new.
    pub fn index(&mut self, rgb: [u8; 3]) -> usize {
        *self.index.entry(rgb).or_insert_with(|| {
            self.colors.push(rgb);
            self.colors.len() - 1
        })
    }

    /// The colours in order of first use.
    pub fn into_colors(self) -> Vec<[u8; 3]> {
        self.colors
    }
}

fn d2(a: [f32; 3], b: [f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Grows the polyline of a stroke from seed (x, y) with colour `rgb`, reading the current canvas.
pub fn grow_stroke<C: CanvasPixels + ?Sized>(
    reference: &Reference,
    canvas: &C,
    seed: (f32, f32),
    rgb: [u8; 3],
    params: StrokeParams,
) -> Vec<[f32; 2]> {
    let step = (params.width_px / 2.0).max(0.5);
    let color = rgb.map(f32::from);
    let (w, h) = (reference.width_px as f32, reference.height_px as f32);
    let fc = params.curvature.clamp(0.0, 1.0);

    let walk = |start_dir: Option<(f32, f32)>,
                budget: f32,
                already: f32|
     -> (Vec<[f32; 2]>, Option<(f32, f32)>) {
        let mut out = Vec::new();
        let (mut x, mut y) = seed;
        let mut last: Option<(f32, f32)> = start_dir;
        let mut first_dir = None;
        let mut length = 0.0;
        while length + step <= budget + 1e-3 {
            let (px, py) = (x.round() as usize, y.round() as usize);
            let mut d = match (
                edge_direction(reference.gradient(px, py), FLAT_GRADIENT),
                last,
            ) {
                (Some(d), _) => d,
                (None, Some(l)) => l,
                // Flat at the seed: the coarse field, else a direction of the seed's own.
                (None, None) => {
                    edge_direction(reference.coarse_gradient(px, py), FLAT_GRADIENT / 4.0)
                        .unwrap_or_else(|| seed_direction(seed))
                }
            };
            if let Some(l) = last {
                if d.0 * l.0 + d.1 * l.1 < 0.0 {
                    d = (-d.0, -d.1);
                }
                let (fx, fy) = (fc * d.0 + (1.0 - fc) * l.0, fc * d.1 + (1.0 - fc) * l.1);
                let n = (fx * fx + fy * fy).sqrt();
                if n > 1e-6 {
                    d = (fx / n, fy / n);
                }
            }
            let (nx, ny) = (x + step * d.0, y + step * d.1);
            if nx < 0.0 || ny < 0.0 || nx > w - 1.0 || ny > h - 1.0 {
                break;
            }
            let (qx, qy) = (nx.round() as usize, ny.round() as usize);
            if already + length + step > params.min_length_px {
                let r = reference.at(qx, qy);
                let c = canvas.rgb_at(qx, qy).map(f32::from);
                if d2(r, c) < d2(r, color) {
                    break;
                }
            }
            x = nx;
            y = ny;
            length += step;
            out.push([x, y]);
            first_dir.get_or_insert(d);
            last = Some(d);
        }
        (out, first_dir)
    };

    let half = params.max_length_px / 2.0;
    let (forward, first_dir) = walk(params.heading, half, 0.0);
    let fwd_len = forward.len() as f32 * step;
    let back_start = first_dir.map(|d| (-d.0, -d.1));
    let (backward, _) = walk(
        back_start.or(Some((-1.0, 0.0))),
        params.max_length_px - fwd_len,
        fwd_len,
    );

    let mut points: Vec<[f32; 2]> = backward.into_iter().rev().collect();
    points.push([seed.0, seed.1]);
    points.extend(forward);
    points
        .iter_mut()
        .for_each(|p| *p = [round2(p[0]), round2(p[1])]);
    points
}

/// Unit direction along an edge (normal to the gradient), or `None` where the field is flat.
fn edge_direction((gx, gy): (f32, f32), flat: f32) -> Option<(f32, f32)> {
    let mag = (gx * gx + gy * gy).sqrt();
    (mag > flat).then(|| (-gy / mag, gx / mag))
}

/// A direction that varies from seed to seed but is fixed for a seed, so that strokes in a
/// featureless area neither line up like scan lines nor change between runs.
fn seed_direction(seed: (f32, f32)) -> (f32, f32) {
    let h = (seed.0 as u32).wrapping_mul(0x9E37_79B1) ^ (seed.1 as u32).wrapping_mul(0x85EB_CA77);
    let h = (h ^ (h >> 15)).wrapping_mul(0x2C1B_3C6D);
    let angle = (h >> 8) as f32 / (1u32 << 24) as f32 * std::f32::consts::PI;
    (angle.cos(), angle.sin())
}

fn round2(v: f32) -> f32 {
    (v * 100.0).round() / 100.0
}

/// Makes a stroke record.
#[allow(clippy::too_many_arguments)]
pub fn make_stroke(
    index: usize,
    points: Vec<[f32; 2]>,
    width_px: f32,
    color: StrokeColor,
    segment: i32,
    frame: usize,
    depth_bin: usize,
) -> Stroke {
    Stroke {
        index,
        points,
        width_px,
        color: color.index,
        rgb: color.rgb,
        segment,
        frame,
        depth_bin,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::render::Canvas;

    fn params() -> StrokeParams {
        StrokeParams::for_tests(8.0, 60.0, 0.7)
    }

    #[test]
    fn strokes_follow_edges_and_stay_on_the_canvas() {
        // A vertical edge: gradient points along x, strokes should run along y.
        let (w, h) = (60, 80);
        let img: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % w < 30 {
                    [40u8, 40, 40]
                } else {
                    [220u8, 220, 220]
                }
            })
            .collect();
        let r = Reference::new(&img, w, h, 1.0, 1.0);
        let canvas = Canvas::new(w, h).unwrap();
        let pts = grow_stroke(&r, &canvas, (29.0, 40.0), [40, 40, 40], params());
        assert!(pts.len() > 5);
        let dx = (pts[pts.len() - 1][0] - pts[0][0]).abs();
        let dy = (pts[pts.len() - 1][1] - pts[0][1]).abs();
        assert!(
            dy > 4.0 * dx,
            "stroke should run along the edge: dx {dx}, dy {dy}"
        );
        for p in &pts {
            assert!(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= (w - 1) as f32 && p[1] <= (h - 1) as f32);
        }
        // near the border it stops at the border
        let pts = grow_stroke(
            &r,
            &canvas,
            (29.0, 2.0),
            [40, 40, 40],
            StrokeParams {
                max_length_px: 200.0,
                ..params()
            },
        );
        assert!(pts.iter().all(|p| p[1] >= 0.0 && p[1] <= (h - 1) as f32));
    }

    #[test]
    fn stroke_stops_where_the_canvas_already_matches_better() {
        // Flat grey reference and a canvas already painted that grey: a slightly darker stroke
        // stops after its minimum length.
        let (w, h) = (80, 80);
        let img = vec![128u8; w * h * 3];
        let r = Reference::new(&img, w, h, 0.0, 0.0);
        let mut canvas = Canvas::new(w, h).unwrap();
        let grey = Stroke::for_tests(vec![[0.0, 40.0], [79.0, 40.0]], 80.0, [128, 128, 128]);
        canvas.draw(&grey);
        let pts = grow_stroke(&r, &canvas, (40.0, 40.0), [120, 120, 120], params());
        let len: f32 = pts
            .windows(2)
            .map(|p| ((p[1][0] - p[0][0]).powi(2) + (p[1][1] - p[0][1]).powi(2)).sqrt())
            .sum();
        assert!(len <= params().min_length_px + 3.01, "length {len}");
        // On a white canvas the same stroke grows to the maximum length.
        let white = Canvas::new(w, h).unwrap();
        let pts = grow_stroke(&r, &white, (40.0, 40.0), [120, 120, 120], params());
        assert!(
            pts.len() as f32 * 3.0 >= params().max_length_px - 3.0,
            "{} points",
            pts.len()
        );
    }
}
