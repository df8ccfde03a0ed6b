//! The canvas strokes are grown on in layered order, and how each seed becomes a stroke: the
//! paper's plain stroke (colour sampled at the seed, grown once, kept), or a fitted one (the
//! best of its variants by painting error, [`crate::variants`]; moved within its superpixel
//! when no variant lowers the error, [`crate::alternatives`]).

use crate::alternatives::{ALTERNATIVE_SEEDS, Superpixels, alternative_seeds, still_dot};
use crate::color::rgb_u8;
use crate::error::Result;
use crate::footprint::Footprint;
use crate::frames::{DepthHistogram, grid_cell};
use crate::painting_error::ErrorCanvas;
use crate::palette::Palette;
use crate::reference::Reference;
use crate::render::{Canvas, RgbImage};
use crate::seeds::Seed;
use crate::strokes::{FreePalette, StrokeColor, StrokeParams, grow_stroke, stroke_color};
use crate::variants::{
    ALL_SHAPES, Candidate, FIRST_SHAPES, FitContext, PenColor, Shape, best_variant,
};

pub use crate::params::FirstPaintSummary;

/// A seed's stroke as placed on the canvas.
#[derive(Debug, Clone)]
pub struct Placed {
    pub points: Vec<[f32; 2]>,
    pub color: StrokeColor,
    /// The pixel the stroke grew from (the seed, or the alternative it moved to).
    pub seed: (u32, u32),
    /// What it covers (fitted strokes only).
    pub footprint: Option<Footprint>,
}

/// Where a seed sits in the method: its prediction, its index there, and its frame's depth bin.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeedPlace {
    pub rank: usize,
    pub index: usize,
    pub seed: Seed,
    pub depth_bin: usize,
}

/// What the frame rules need to keep an alternative seed in its seed's frame and cell.
#[derive(Debug, Clone, Copy)]
pub struct FrameRules<'a> {
    pub depth: &'a [f32],
    pub hist: DepthHistogram,
    pub grid: usize,
    pub width_px: usize,
    pub height_px: usize,
}

impl FrameRules<'_> {
    /// `true` when pixel `i` lies in depth bin `bin` and in the grid cell of `seed`.
    pub fn keeps_place(&self, i: usize, bin: usize, seed: (u32, u32)) -> bool {
        let (w, h) = (self.width_px, self.height_px);
        self.hist.bin(self.depth[i]) == bin
            && grid_cell((i % w) as u32, (i / w) as u32, w, h, self.grid)
                == grid_cell(seed.0, seed.1, w, h, self.grid)
    }
}

/// Fitted strokes' canvas and what fitting reads.
#[derive(Debug)]
pub struct Fitter<'a> {
    pub canvas: ErrorCanvas<'a>,
    pub ctx: FitContext<'a>,
    pub superpixels: Superpixels,
    pub rules: FrameRules<'a>,
    pub summary: FirstPaintSummary,
}

/// The canvas of the first painting and the way it is painted.
#[derive(Debug)]
pub enum Painter<'a> {
    Plain {
        canvas: Canvas,
        reference: &'a Reference,
        palette: Option<&'a Palette>,
        stroke: StrokeParams,
    },
    Fitted(Box<Fitter<'a>>),
}

impl Painter<'_> {
    /// Makes and paints the stroke of one seed. Free colours (no palette) are collected in
    /// `free_palette` in order of first use.
    pub fn place(&mut self, at: SeedPlace, free_palette: &mut FreePalette) -> Placed {
        let seed = (at.seed.x, at.seed.y);
        match self {
            Painter::Plain {
                canvas,
                reference,
                palette,
                stroke,
            } => {
                let (x, y) = (seed.0 as usize, seed.1 as usize);
                let color =
                    stroke_color(reference, (x, y), stroke.width_px, *palette, free_palette);
                let points =
                    grow_stroke(reference, canvas, (x as f32, y as f32), color.rgb, *stroke);
                canvas.draw_points(&points, stroke.width_px, color.rgb);
                Placed {
                    points,
                    color,
                    seed,
                    footprint: None,
                }
            }
            Painter::Fitted(f) => f.place(at, free_palette),
        }
    }

    /// The width of the pen the next strokes are drawn with.
    pub fn set_width_px(&mut self, width_px: f32) {
        match self {
            Painter::Plain { stroke, .. } => stroke.width_px = width_px,
            Painter::Fitted(f) => f.ctx.stroke.width_px = width_px,
        }
    }

    /// The canvas as painted so far.
    pub fn image(&self) -> RgbImage {
        match self {
            Painter::Plain { canvas, .. } => canvas.to_rgb(),
            Painter::Fitted(f) => f.canvas.image.clone(),
        }
    }
}

impl Fitter<'_> {
    /// The fitting rules of [`Fitter::place`], in order.
    fn fit(&self, at: SeedPlace) -> Option<(Candidate, (u32, u32))> {
        let seed = (at.seed.x, at.seed.y);
        let lowers =
            |b: &Option<(Candidate, (u32, u32))>| b.as_ref().is_some_and(|b| b.0.delta < 0);
        let mut best = self.best_at(&[seed], &FIRST_SHAPES);
        if lowers(&best) {
            return best;
        }
        let rules = self.rules;
        let canvas = &self.canvas;
        let mut seeds = alternative_seeds(
            self.superpixels.pixels(at.rank, at.index),
            rules.width_px,
            |i| canvas.weighted_error_at(i),
            seed,
            |i| rules.keeps_place(i, at.depth_bin, seed),
            ALTERNATIVE_SEEDS,
            self.ctx.stroke.width_px,
        );
        best = better(best, self.best_at(&seeds, &FIRST_SHAPES));
        if lowers(&best) {
            return best;
        }
        seeds.insert(0, seed);
        best = better(best, self.best_at(&seeds, &ALL_SHAPES));
        if best.as_ref().is_some_and(|b| b.0.delta <= 0) {
            return best;
        }
        if let Some(still) = self.still_dot(at) {
            return Some(still);
        }
        let everywhere: Vec<(u32, u32)> = self
            .superpixels
            .pixels(at.rank, at.index)
            .iter()
            .map(|&i| i as usize)
            .filter(|&i| rules.keeps_place(i, at.depth_bin, seed))
            .map(|i| ((i % rules.width_px) as u32, (i / rules.width_px) as u32))
            .collect();
        best = better(best, self.best_at(&everywhere, &ALL_SHAPES));
        better(best, self.best_dot(at))
    }

    /// The best variant in `kinds` over `seeds` (ties: the earlier seed).
    fn best_at(&self, seeds: &[(u32, u32)], kinds: &[Shape]) -> Option<(Candidate, (u32, u32))> {
        seeds.iter().fold(None, |best, &s| {
            let at = (s.0 as f32, s.1 as f32);
            better(
                best,
                best_variant(&self.ctx, &self.canvas, at, kinds).map(|c| (c, s)),
            )
        })
    }

    /// The best dot in its superpixel, tried exactly at every pixel that keeps the stroke's
    /// place, in every palette colour (the reference's colour there without a palette).
    fn best_dot(&self, at: SeedPlace) -> Option<(Candidate, (u32, u32))> {
        let seed = (at.seed.x, at.seed.y);
        let (w, h) = (self.rules.width_px, self.rules.height_px);
        let mut best: Option<(Candidate, (u32, u32))> = None;
        let mut deltas = Vec::new();
        for &i in self.superpixels.pixels(at.rank, at.index) {
            let i = i as usize;
            if !self.rules.keeps_place(i, at.depth_bin, seed) {
                continue;
            }
            let (x, y) = (i % w, i / w);
            let points = vec![[x as f32, y as f32]];
            let footprint = Footprint::of(&points, self.ctx.stroke.width_px, w, h);
            let width_px = self.ctx.stroke.width_px;
            let colors: Vec<PenColor> = match self.ctx.palette {
                Some(p) => p
                    .colors
                    .iter()
                    .enumerate()
                    .filter(|(k, _)| p.allows(*k, width_px))
                    .map(|(k, &c)| (Some(k), c))
                    .collect(),
                None => vec![(None, rgb_u8(self.ctx.reference.at(x, y)))],
            };
            let rgbs: Vec<[u8; 3]> = colors.iter().map(|c| c.1).collect();
            self.canvas.deltas(&footprint, &rgbs, &mut deltas);
            let Some((k, &delta)) = deltas
                .iter()
                .enumerate()
                .min_by(|a, b| a.1.cmp(b.1).then(a.0.cmp(&b.0)))
            else {
                continue;
            };
            if best.as_ref().is_none_or(|(b, _)| delta < b.delta) {
                let (palette_index, rgb) = colors[k];
                best = Some((
                    Candidate {
                        points,
                        footprint,
                        palette_index,
                        rgb,
                        delta,
                    },
                    (x as u32, y as u32),
                ));
            }
        }
        best
    }

    /// A dot in its superpixel that leaves the painting as it is ([`still_dot`]), checked on
    /// its exact footprint.
    fn still_dot(&self, at: SeedPlace) -> Option<(Candidate, (u32, u32))> {
        let seed = (at.seed.x, at.seed.y);
        let rules = self.rules;
        let palette = self.ctx.palette;
        let width_px = self.ctx.stroke.width_px;
        let a_pen = |c: [u8; 3]| {
            palette.is_none_or(|p| {
                p.colors
                    .iter()
                    .enumerate()
                    .any(|(k, &q)| q == c && p.allows(k, width_px))
            })
        };
        let (from, rgb) = still_dot(
            self.superpixels.pixels(at.rank, at.index),
            &self.canvas.image,
            |i| rules.keeps_place(i, at.depth_bin, seed),
            width_px,
            a_pen,
        )?;
        let points = vec![[from.0 as f32, from.1 as f32]];
        let footprint = Footprint::of(
            &points,
            self.ctx.stroke.width_px,
            rules.width_px,
            rules.height_px,
        );
        let mut delta = Vec::new();
        self.canvas.deltas(&footprint, &[rgb], &mut delta);
        let palette_index = palette
            .and_then(|p| (0..p.len()).find(|&k| p.colors[k] == rgb && p.allows(k, width_px)));
        (delta == [0]).then_some((
            Candidate {
                points,
                footprint,
                palette_index,
                rgb,
                delta: 0,
            },
            from,
        ))
    }

    /// The stroke of a seed, painted at once: the first of these that lowers the error — the
    /// best variant at the seed; the best at its alternatives (pixels of its superpixel, in its
    /// depth bin and grid cell, the worst painted first); the best of every shape at the seed
    /// and its alternatives — else a dot that changes nothing, else the least harmful of the
    /// above, of every shape from every pixel of the superpixel that keeps the stroke's place
    /// and of a dot there in every palette colour.
    fn place(&mut self, at: SeedPlace, free_palette: &mut FreePalette) -> Placed {
        let seed = (at.seed.x, at.seed.y);
        let best = self.fit(at);
        match best.as_ref().map(|(c, _)| c.delta) {
            Some(0) => self.summary.unchanging += 1,
            Some(d) if d > 0 => self.summary.raising += 1,
            _ => {}
        }
        self.summary.moved += usize::from(best.as_ref().is_some_and(|(_, from)| *from != seed));
        let Some((c, from)) = best else {
            // No shape covers a pixel (not for a seed on the canvas, which a dot covers): the
            // plain colour, as a dot.
            let (x, y) = (seed.0 as usize, seed.1 as usize);
            let width_px = self.ctx.stroke.width_px;
            let color = stroke_color(
                self.ctx.reference,
                (x, y),
                width_px,
                self.ctx.palette,
                free_palette,
            );
            return Placed {
                points: vec![[seed.0 as f32, seed.1 as f32]],
                color,
                seed,
                footprint: Some(Footprint::default()),
            };
        };
        self.canvas.paint(&c.footprint, c.rgb);
        let index = c.palette_index.unwrap_or_else(|| free_palette.index(c.rgb));
        Placed {
            points: c.points,
            color: StrokeColor { index, rgb: c.rgb },
            seed: from,
            footprint: Some(c.footprint),
        }
    }
}

/// The candidate that lowers the error more (the first on a tie).
fn better<T>(a: Option<(Candidate, T)>, b: Option<(Candidate, T)>) -> Option<(Candidate, T)> {
    match (a, b) {
        (Some(a), Some(b)) => Some(if b.0.delta < a.0.delta { b } else { a }),
        (a, b) => a.or(b),
    }
}

/// A plain painter on a canvas of the paper's colour.
pub fn plain<'a>(
    (width_px, height_px): (usize, usize),
    paper: [u8; 3],
    reference: &'a Reference,
    palette: Option<&'a Palette>,
    stroke: StrokeParams,
) -> Result<Painter<'a>> {
    Ok(Painter::Plain {
        canvas: Canvas::on_paper(width_px, height_px, paper)?,
        reference,
        palette,
        stroke,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::palette::ColorSpace;
    use crate::seeds::{SlicParams, SlicWorkspace};

    const W: usize = 40;
    const H: usize = 30;
    const RED: [u8; 3] = [200, 40, 40];

    struct Setup {
        photo: Vec<u8>,
        depth: Vec<f32>,
        reference: Reference,
        ws: SlicWorkspace,
        seed: Seed,
    }

    /// A red photo, one prediction with one seed whose superpixel is the whole image.
    fn setup() -> Setup {
        let photo = [RED; W * H].concat();
        let lab = crate::color::image_to_lab(&photo);
        let mut ws = SlicWorkspace::new(W, vec![0; W * H]);
        let pixels: Vec<u32> = (0..(W * H) as u32).collect();
        let mut seed = ws.seeds(&lab, 0, &pixels, 1, SlicParams::default())[0];
        (seed.x, seed.y) = (8, 15);
        Setup {
            reference: Reference::new(&photo, W, H, 1.0, 1.0),
            depth: vec![0.5; W * H],
            photo,
            ws,
            seed,
        }
    }

    fn fitter<'a>(s: &'a Setup, palette: &'a Palette) -> Fitter<'a> {
        Fitter {
            canvas: ErrorCanvas::white(&s.photo, W, H),
            ctx: FitContext {
                reference: &s.reference,
                palette: Some(palette),
                stroke: StrokeParams::for_tests(2.0, 4.0, 1.0),
                pen: None,
            },
            superpixels: Superpixels::collect(&s.ws, W * H, &[1]),
            rules: FrameRules {
                depth: &s.depth,
                hist: DepthHistogram::new(&s.depth, 4),
                grid: 1,
                width_px: W,
                height_px: H,
            },
            summary: FirstPaintSummary::default(),
        }
    }

    /// Paints `rgb` over the columns x < `right` of the canvas.
    fn cover(f: &mut Fitter, right: f32, rgb: [u8; 3]) {
        let fp = Footprint::of(&[[right / 2.0, -10.0], [right / 2.0, 40.0]], right, W, H);
        f.canvas.paint(&fp, rgb);
    }

    fn place(f: &mut Fitter, s: &Setup) -> Placed {
        let at = SeedPlace {
            rank: 0,
            index: 0,
            seed: s.seed,
            depth_bin: f.rules.hist.bin(0.5),
        };
        f.place(at, &mut FreePalette::default())
    }

    #[test]
    fn a_stroke_that_would_not_lower_the_error_moves_within_its_superpixel() {
        let s = setup();
        let palette = Palette::from_colors(vec![RED, [0, 0, 0]], ColorSpace::Rgb);
        let mut f = fitter(&s, &palette);
        // The left of the canvas already matches the photo: nothing at the seed can help; the
        // white right half is where the stroke goes.
        cover(&mut f, 26.0, RED);
        let before = f.canvas.total();
        let placed = place(&mut f, &s);
        assert!(
            f.canvas.total() < before,
            "the moved stroke lowers the error"
        );
        assert!(
            placed.seed.0 > 24,
            "moved to the unpainted side: {:?}",
            placed.seed
        );
        assert_eq!(
            (f.summary.moved, f.summary.unchanging, f.summary.raising),
            (1, 0, 0)
        );
        assert_eq!(placed.color.rgb, RED);
    }

    #[test]
    fn where_nothing_can_lower_the_error_the_stroke_changes_nothing() {
        let s = setup();
        let palette = Palette::from_colors(vec![RED, [0, 0, 0]], ColorSpace::Rgb);
        let mut f = fitter(&s, &palette);
        cover(&mut f, 80.0, RED);
        let (before, image) = (f.canvas.total(), f.canvas.image.clone());
        place(&mut f, &s);
        assert_eq!(f.canvas.image, image, "the painting is unchanged");
        assert_eq!(f.canvas.total(), before);
        assert_eq!((f.summary.unchanging, f.summary.raising), (1, 0));
    }

    #[test]
    fn a_stroke_that_raises_the_error_is_drawn_only_when_nothing_else_is_possible() {
        let s = setup();
        // The canvas is the photo's red, which no pen has: every stroke raises the error, and
        // the least harmful is drawn (and counted).
        let palette = Palette::from_colors(vec![[190, 50, 40], [0, 0, 0]], ColorSpace::Rgb);
        let mut f = fitter(&s, &palette);
        cover(&mut f, 80.0, RED);
        let canvas = f.canvas.clone();
        place(&mut f, &s);
        assert_eq!(f.summary.raising, 1);
        let raised = f.canvas.total() as i64 - canvas.total() as i64;
        // No dot anywhere in its superpixel, in any pen, does less harm.
        let mut d = Vec::new();
        let mut least = i64::MAX;
        for i in 0..W * H {
            let fp = Footprint::of(&[[(i % W) as f32, (i / W) as f32]], 6.0, W, H);
            canvas.deltas(&fp, &palette.colors, &mut d);
            least = least.min(d.iter().copied().min().unwrap_or(i64::MAX));
        }
        assert!(raised > 0 && raised <= least, "{raised} vs {least}");
    }
}
