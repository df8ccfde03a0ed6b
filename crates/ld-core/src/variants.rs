//! Fitted strokes, step one: a seed's stroke is tried in a few variants — the stroke grown as
//! the paper grows it, a straight one, two straight ones turned off the edge direction, a
//! shorter one and a dot — each in the palette colours nearest to the reference under its
//! whole footprint; the variant that lowers the painting error most is the stroke.
//!
//! The error change of every variant is computed over its footprint on the canvas as painted
//! so far ([`ErrorCanvas::deltas`]), never by rendering the canvas again.

use crate::color::rgb_u8;
use crate::footprint::{Footprint, mean_color};
use crate::painting_error::ErrorCanvas;
use crate::palette::Palette;
use crate::reference::Reference;
use crate::render::CanvasPixels;
use crate::strokes::{StrokeParams, grow_stroke};

/// Palette colours tried for each shape: the nearest ones to the reference under it.
pub const COLOR_CANDIDATES: usize = 3;

/// Shapes judged on their exact footprints after the first round on estimates.
pub const EXACT_CHECKS: usize = 1;

/// Judging on estimates looks at every this many rows of a shape's estimated footprint.
pub const ESTIMATE_ROW_STEP: usize = 2;

/// Turn of the two off-edge headings, radians.
const TURN_RAD: f32 = std::f32::consts::FRAC_PI_4;

/// What fitting a stroke needs besides the canvas.
#[derive(Debug, Clone, Copy)]
pub struct FitContext<'a> {
    pub reference: &'a Reference,
    /// The palette strokes snap to; `None` lets each stroke keep its own colour.
    pub palette: Option<&'a Palette>,
    pub stroke: StrokeParams,
    /// When set, every shape is tried in this colour only (a stroke whose pen is fixed).
    pub pen: Option<PenColor>,
}

/// A colour a stroke may take: its palette index (`None` for a free colour) and RGB.
pub type PenColor = (Option<usize>, [u8; 3]);

/// A stroke tried at a seed: its shape, footprint, colour, and what it does to the error.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    pub points: Vec<[f32; 2]>,
    pub footprint: Footprint,
    /// Palette index, or `None` for a free colour.
    pub palette_index: Option<usize>,
    pub rgb: [u8; 3],
    /// Change of the painting error if the stroke is drawn (negative: it helps).
    pub delta: i64,
}

/// The colours tried for a footprint: the palette entries nearest to the reference's colour
/// under it (snapping inside the loop), or that colour itself without a palette, or the
/// context's fixed pen.
pub fn footprint_colors(ctx: &FitContext, fp: &Footprint) -> Vec<PenColor> {
    let Some(mean) = mean_color(ctx.reference, fp) else {
        return Vec::new();
    };
    if let Some(pen) = ctx.pen {
        return vec![pen];
    }
    let mean = rgb_u8(mean);
    match ctx.palette {
        Some(p) => p
            .nearest(mean, COLOR_CANDIDATES, ctx.stroke.width_px)
            .into_iter()
            .map(|i| (Some(i), p.colors[i]))
            .collect(),
        None => vec![(None, mean)],
    }
}

/// A variant of a seed's stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// Grown as the paper grows it (along the edges, with the curvature filter).
    Grown,
    /// Straight along the edge direction at the seed.
    Straight,
    /// Straight, turned ±45° off the edge direction.
    TurnedLeft,
    TurnedRight,
    /// The middle half of the grown stroke.
    Half,
    /// A dot at the seed.
    Dot,
}

/// The shapes of the first painting: the grown stroke, a straight one and a shorter one
/// (curvature and length). Refinement, which sees the whole painting, tries every shape:
/// judged greedily on a half-painted canvas the turned strokes and dots win places that later
/// strokes would have filled better (measured: the painting ends worse).
pub const FIRST_SHAPES: [Shape; 3] = [Shape::Grown, Shape::Straight, Shape::Half];

/// Every shape, in the order they are tried (ties go to the earlier).
pub const ALL_SHAPES: [Shape; 6] = [
    Shape::Grown,
    Shape::Straight,
    Shape::TurnedLeft,
    Shape::TurnedRight,
    Shape::Half,
    Shape::Dot,
];

/// The polylines of the stroke from `seed` in each of `kinds`, without repeats.
pub fn shapes<C: CanvasPixels + ?Sized>(
    ctx: &FitContext,
    canvas: &C,
    seed: (f32, f32),
    rgb: [u8; 3],
    kinds: &[Shape],
) -> Vec<Vec<[f32; 2]>> {
    let grown = grow_stroke(ctx.reference, canvas, seed, rgb, ctx.stroke);
    let straight = StrokeParams {
        curvature: 0.0,
        ..ctx.stroke
    };
    let at = grown
        .iter()
        .position(|p| p[0] == seed.0 && p[1] == seed.1)
        .unwrap_or(0);
    let turned = |turn: f32| {
        let next = grown
            .get(at + 1)
            .or_else(|| grown.get(at.wrapping_sub(1)))?;
        let (dx, dy) = (next[0] - seed.0, next[1] - seed.1);
        let n = (dx * dx + dy * dy).sqrt();
        (n > 1e-6).then(|| {
            let (s, c) = turn.sin_cos();
            let heading = ((dx * c - dy * s) / n, (dx * s + dy * c) / n);
            let p = StrokeParams {
                heading: Some(heading),
                ..straight
            };
            grow_stroke(ctx.reference, canvas, seed, rgb, p)
        })
    };
    let mut unique: Vec<Vec<[f32; 2]>> = Vec::with_capacity(kinds.len());
    for kind in kinds {
        let points = match kind {
            Shape::Grown => Some(grown.clone()),
            Shape::Straight => Some(grow_stroke(ctx.reference, canvas, seed, rgb, straight)),
            Shape::TurnedLeft => turned(TURN_RAD),
            Shape::TurnedRight => turned(-TURN_RAD),
            Shape::Half => {
                let quarter = grown.len() / 4;
                (quarter > 0).then(|| {
                    grown[at.saturating_sub(quarter)..(at + quarter + 1).min(grown.len())].to_vec()
                })
            }
            Shape::Dot => Some(vec![[seed.0, seed.1]]),
        };
        if let Some(p) = points.filter(|p| !unique.contains(p)) {
            unique.push(p);
        }
    }
    unique
}

/// Shapes judged by an error function, in two rounds: every shape on its estimated footprint
/// ([`Footprint::estimate`]) in its nearest colour, then the [`EXACT_CHECKS`] most promising —
/// those whose estimate is below `promising` — on their exact footprints in all their colours.
/// `judge(fp, colours, out)` writes the error change of drawing `fp` in each colour. Returns
/// the index of the best shape and the stroke it makes, by exact error change (ties: the
/// earlier shape, then the nearer colour); `None` when no shape is checked exactly.
#[allow(clippy::too_many_arguments)]
pub fn judge_shapes(
    ctx: &FitContext,
    shapes: &[Vec<[f32; 2]>],
    width_px: usize,
    height_px: usize,
    base: i64,
    promising: i64,
    judge: impl Fn(&Footprint, &[[u8; 3]], &mut Vec<i64>),
) -> Option<(usize, Candidate)> {
    let mut out = Vec::new();
    let mut best_of = |fp: &Footprint, colors: &[PenColor], weight: i64| {
        let rgbs: Vec<[u8; 3]> = colors.iter().map(|c| c.1).collect();
        judge(fp, &rgbs, &mut out);
        out.iter()
            .enumerate()
            .min_by(|a, b| a.1.cmp(b.1).then(a.0.cmp(&b.0)))
            .map(|(k, &d)| (base + weight * d, k))
    };
    let mut ranked: Vec<(i64, usize, Vec<PenColor>)> = Vec::new();
    for (i, points) in shapes.iter().enumerate() {
        let est = Footprint::estimate(
            points,
            ctx.stroke.width_px,
            width_px,
            height_px,
            ESTIMATE_ROW_STEP,
        );
        let colors = footprint_colors(ctx, &est);
        // The first round ranks shapes in their nearest colour only, on a sample of rows.
        if let Some((d, _)) = best_of(
            &est,
            &colors[..colors.len().min(1)],
            ESTIMATE_ROW_STEP as i64,
        ) {
            ranked.push((d, i, colors));
        }
    }
    ranked.retain(|r| r.0 < promising);
    ranked.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut best: Option<(usize, Candidate)> = None;
    for (_, i, colors) in ranked.into_iter().take(EXACT_CHECKS) {
        let fp = Footprint::of(&shapes[i], ctx.stroke.width_px, width_px, height_px);
        let Some((delta, k)) = best_of(&fp, &colors, 1) else {
            continue;
        };
        let better = best
            .as_ref()
            .is_none_or(|(j, b)| delta < b.delta || (delta == b.delta && i < *j));
        if better {
            best = Some((
                i,
                Candidate {
                    points: shapes[i].clone(),
                    footprint: fp,
                    palette_index: colors[k].0,
                    rgb: colors[k].1,
                    delta,
                },
            ));
        }
    }
    best
}

/// The best variant of the stroke at `seed` on `canvas` among the shapes `kinds`: the shape
/// and colour whose drawing
/// changes the painting error least (most negative), judged as [`judge_shapes`] does.
/// `None` only when no shape covers a pixel.
pub fn best_variant(
    ctx: &FitContext,
    canvas: &ErrorCanvas,
    seed: (f32, f32),
    kinds: &[Shape],
) -> Option<Candidate> {
    let (w, h) = (canvas.image.width_px, canvas.image.height_px);
    let (sx, sy) = (seed.0 as usize, seed.1 as usize);
    let start = match ctx.palette {
        Some(p) => p.colors[p.snap(rgb_u8(ctx.reference.at(sx, sy)), ctx.stroke.width_px)],
        None => rgb_u8(ctx.reference.at(sx, sy)),
    };
    let shapes = shapes(ctx, &canvas.image, seed, start, kinds);
    judge_shapes(ctx, &shapes, w, h, 0, i64::MAX, |fp, rgbs, out| {
        canvas.deltas(fp, rgbs, out)
    })
    .map(|c| c.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::palette::ColorSpace;

    fn params() -> StrokeParams {
        StrokeParams::for_tests(8.0, 40.0, 1.0)
    }

    /// Left half dark red, right half light blue.
    fn two_halves(w: usize, h: usize) -> Vec<u8> {
        (0..w * h)
            .flat_map(|i| {
                if i % w < w / 2 {
                    [150u8, 20, 20]
                } else {
                    [170u8, 200, 250]
                }
            })
            .collect()
    }

    const W: usize = 80;
    const H: usize = 60;

    fn context<'a>(reference: &'a Reference, palette: Option<&'a Palette>) -> FitContext<'a> {
        FitContext {
            reference,
            palette,
            stroke: params(),
            pen: None,
        }
    }

    #[test]
    fn the_best_variant_lowers_the_error_by_exactly_what_it_claims() {
        let (w, h, photo) = (W, H, two_halves(W, H));
        let reference = Reference::new(&photo, w, h, 1.0, 1.0);
        let palette = Palette::from_colors(
            vec![[150, 20, 20], [170, 200, 250], [0, 0, 0]],
            ColorSpace::Lab,
        );
        let ctx = context(&reference, Some(&palette));
        let canvas = ErrorCanvas::white(&photo, w, h);
        let best = best_variant(&ctx, &canvas, (20.0, 30.0), &FIRST_SHAPES).unwrap();
        assert_eq!(best.palette_index, Some(0), "the red of the left half");
        assert!(best.delta < 0);
        assert_eq!(best.footprint, Footprint::of(&best.points, 6.0, w, h));
        let mut trial = canvas.clone();
        assert_eq!(trial.paint(&best.footprint, best.rgb), best.delta);
        assert_eq!(trial.total() as i64, canvas.total() as i64 + best.delta);
    }

    #[test]
    fn judging_keeps_the_shape_that_lowers_the_error_most() {
        let (w, h, photo) = (W, H, two_halves(W, H));
        let reference = Reference::new(&photo, w, h, 1.0, 1.0);
        let palette = Palette::from_colors(vec![[150, 20, 20], [170, 200, 250]], ColorSpace::Rgb);
        let ctx = context(&reference, Some(&palette));
        let canvas = ErrorCanvas::white(&photo, w, h);
        // Across the border (half of it in the wrong colour whichever it takes), a dot, and a
        // long stroke inside the left half: the last lowers the error most.
        let shapes = vec![
            vec![[20.0, 20.0], [60.0, 20.0]],
            vec![[20.0, 40.0]],
            vec![[10.0, 30.0], [36.0, 30.0]],
        ];
        let judge =
            |fp: &Footprint, rgbs: &[[u8; 3]], out: &mut Vec<i64>| canvas.deltas(fp, rgbs, out);
        let (i, c) = judge_shapes(&ctx, &shapes, w, h, 0, i64::MAX, judge).unwrap();
        assert_eq!(i, 2);
        assert_eq!(c.points, shapes[2]);
        assert_eq!(c.palette_index, Some(0));
        // Its figure is the exact one, and no shape does better on its exact footprint.
        let mut d = Vec::new();
        canvas.deltas(&c.footprint, &[c.rgb], &mut d);
        assert_eq!(d, vec![c.delta]);
        for s in &shapes {
            canvas.deltas(&Footprint::of(s, 6.0, w, h), &palette.colors, &mut d);
            assert!(d.iter().all(|&x| x >= c.delta), "{d:?} vs {}", c.delta);
        }
        // A base is added to every figure; nothing below `promising` means nothing is kept.
        let (_, based) = judge_shapes(&ctx, &shapes, w, h, 1000, i64::MAX, judge).unwrap();
        assert_eq!(based.delta, c.delta + 1000);
        assert!(judge_shapes(&ctx, &shapes, w, h, 0, 2 * c.delta, judge).is_none());
    }

    #[test]
    fn shapes_differ_and_include_a_dot() {
        let (w, h, photo) = (W, H, two_halves(W, H));
        let reference = Reference::new(&photo, w, h, 1.0, 1.0);
        let ctx = context(&reference, None);
        let canvas = ErrorCanvas::white(&photo, w, h);
        let s = shapes(
            &ctx,
            &canvas.image,
            (39.0, 30.0),
            [150, 20, 20],
            &ALL_SHAPES,
        );
        assert!(s.len() >= 4, "{} shapes", s.len());
        assert!(s.iter().any(|p| p.len() == 1));
        for (i, a) in s.iter().enumerate() {
            assert!(s[i + 1..].iter().all(|b| b != a));
        }
        // Without a palette the colour is the reference's under the footprint.
        let best = best_variant(&ctx, &canvas, (20.0, 30.0), &FIRST_SHAPES).unwrap();
        assert_eq!(best.palette_index, None);
        assert!(best.rgb[0] > 120 && best.rgb[2] < 60, "{:?}", best.rgb);
    }
}
