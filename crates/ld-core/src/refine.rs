//! Fitted strokes, step three: refinement of the painting in its drawing order, the way Image
//! Painter and AniPainter refine by trial and error. Pass after pass, each stroke in turn is
//! tried recoloured, reshaped (the variants of [`crate::variants`] from its seed, grown over the
//! painting as it stands) and replaced (the same variants from the pixels of its superpixel the
//! painting gets most wrong, within its depth bin and grid cell); the best trial is kept only
//! if it lowers the error of the final painting. The order is untouched and each stroke keeps
//! its prediction and frame, so N stays exact and the error never rises.
//!
//! The error is weighted by the pixels' importance ([`crate::importance`], the palette's
//! weights) when the plan has weights: trials, palette refits and the pixels replacement
//! seeds move to are all judged by it, so the budget goes to the subject first. Without
//! weights every pixel counts once (the paper's refinement).
//!
//! The final painting is kept as a stack of strokes per pixel; a trial recomposites only the
//! pixels of the stroke's old and new footprints, from the strokes covering each.
//!
//! Bounded by a number of passes — deterministic: the same seed gives the same plan on any
//! machine — and by a wall-time cap that is only a safety net (a plan cut short by it depends
//! on the machine's speed, and the summary says so).

use std::time::{Duration, Instant};

use crate::alternatives::{Superpixels, alternative_seeds};
use crate::color::rgb_u8;
use crate::footprint::Footprint;
use crate::layers::Layers;
use crate::painter::{FrameRules, SeedPlace};
use crate::painting_error::ErrorWeights;
use crate::palette::Palette;
use crate::strokes::StrokeParams;
use crate::variants::{
    ALL_SHAPES, COLOR_CANDIDATES, Candidate, FitContext, Shape, judge_shapes, shapes,
};

pub use crate::params::RefineSummary;

/// Replacement seeds tried for each stroke in each pass.
pub const REPLACEMENTS: usize = 1;

/// Shapes tried from a replacement seed: the grown and straight strokes and the turned ones
/// (a stroke moved to a badly painted pixel needs reach more than a short variant).
pub const REPLACEMENT_SHAPES: [Shape; 4] = [
    Shape::Grown,
    Shape::Straight,
    Shape::TurnedLeft,
    Shape::TurnedRight,
];

/// A stroke as refinement sees it.
#[derive(Debug, Clone, PartialEq)]
pub struct RefinedStroke {
    pub points: Vec<[f32; 2]>,
    /// Its pen's width: refinement never changes it.
    pub width_px: f32,
    pub footprint: Footprint,
    /// Palette index, or `None` for a free colour.
    pub palette_index: Option<usize>,
    pub rgb: [u8; 3],
    /// The pixel it grows from.
    pub seed: (u32, u32),
    /// Its seed's place in the method (prediction, superpixel, depth bin).
    pub place: SeedPlace,
}

/// How long refinement may run, and what it may change.
#[derive(Debug, Clone, Copy)]
pub struct RefineBudget {
    pub passes: usize,
    pub time_cap: Duration,
    /// Every stroke keeps its palette colour (its pen): only shapes and places change, and
    /// the palette may still be refit (so the order's colour runs and pen changes stay).
    pub keep_pens: bool,
}

/// How a refinement trial changes a stroke.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Change {
    Recolour,
    Reshape,
    Replace,
}

/// Palette refits tried before the passes (each kept only if it lowers the error).
pub const PALETTE_REFITS: usize = 3;

/// Moves each palette colour to the median of the photo where it shows in the painting (the
/// colour minimising the absolute error there) — a palette of the user's pens to the pen of
/// the drawer that paints best there — again while that lowers the painting's error; a
/// colour that would collide with another keeps its place, so the palette keeps exactly its
/// k colours. Returns the refit palette, or `None` when no refit helped.
fn refit_palette(
    layers: &mut Layers,
    weights: Option<&[f32]>,
    strokes: &mut [RefinedStroke],
    palette: &Palette,
    summary: &mut RefineSummary,
) -> Option<Palette> {
    let mut current = palette.clone();
    let mut changed = false;
    for _ in 0..PALETTE_REFITS {
        let palette_index: Vec<Option<usize>> = strokes.iter().map(|s| s.palette_index).collect();
        let shown = layers.visibility(&palette_index, current.len(), weights);
        // A palette of pens moves to other pens of the drawer, any other to the medians.
        let medians = if current.is_pens() {
            shown.best_pens(&current)
        } else {
            shown.medians()
        };
        let mut colors = current.colors.clone();
        for (i, m) in medians.into_iter().enumerate() {
            if let Some(m) = m.filter(|m| !colors.contains(m)) {
                colors[i] = m;
            }
        }
        if colors == current.colors {
            break;
        }
        let rgb: Vec<[u8; 3]> = strokes
            .iter()
            .zip(&layers.rgb)
            .map(|(s, &old)| s.palette_index.map_or(old, |c| colors[c]))
            .collect();
        if layers.score_with(&rgb) >= layers.score {
            break;
        }
        layers.recolor_all(rgb);
        let (next, moved) = current.recolored(&colors);
        for s in strokes.iter_mut() {
            if let Some(c) = s.palette_index {
                s.palette_index = Some(moved[c]);
                s.rgb = next.colors[moved[c]];
            }
        }
        current = next;
        changed = true;
        summary.palette_refits += 1;
    }
    changed.then_some(current)
}

/// Refines `strokes` (in drawing order) over `photo`: the palette first (when there is one),
/// then the strokes, pass after pass. The palette's refits weigh the photo by `weights` (the
/// palette's importance weights), and every trial is judged by the error weighted by
/// `error_weights` ([`crate::importance::error_weights`]; `None`: every pixel counts once).
/// Returns what it did (its errors are the plain ones) and the refit palette, if any.
pub fn refine(
    ctx: &FitContext,
    (photo, paper): (&[u8], [u8; 3]),
    (weights, error_weights): (Option<&[f32]>, Option<&[u32]>),
    superpixels: &Superpixels,
    rules: &FrameRules,
    strokes: &mut [RefinedStroke],
    budget: RefineBudget,
) -> (RefineSummary, Option<Palette>) {
    let (w, h) = (rules.width_px, rules.height_px);
    let started = Instant::now();
    let drawn: Vec<(&Footprint, [u8; 3])> = strokes.iter().map(|s| (&s.footprint, s.rgb)).collect();
    let scored = (photo, ErrorWeights(error_weights));
    let Some(mut layers) = Layers::new(scored, (w, h), paper, &drawn) else {
        // Too many strokes to stack (see `Layers::new`): left as painted.
        return (RefineSummary::default(), None);
    };
    let mut summary = RefineSummary {
        error_before: layers.total,
        ..RefineSummary::default()
    };
    // The palette is refit before each pass and after the last; the strokes use the latest.
    let mut palette = ctx.palette.cloned();
    let mut refit = false;
    'passes: for pass in 0..=budget.passes {
        if let Some(p) = palette
            .as_ref()
            .and_then(|p| refit_palette(&mut layers, weights, strokes, p, &mut summary))
        {
            palette = Some(p);
            refit = true;
        }
        if pass == budget.passes {
            break;
        }
        let ctx = &FitContext {
            palette: palette.as_ref(),
            ..*ctx
        };
        for pos in 0..strokes.len() {
            if started.elapsed() > budget.time_cap {
                summary.stopped_by_time = true;
                break 'passes;
            }
            let Some((change, seed, c)) = best_change(
                ctx,
                &layers,
                superpixels,
                rules,
                strokes,
                pos,
                budget.keep_pens,
            ) else {
                continue;
            };
            if layers
                .apply(&strokes[pos].footprint, pos as u32, &c.footprint, c.rgb)
                .is_none()
            {
                // The stacks are full (2^32 entries): the painting stays as it is.
                break 'passes;
            }
            let s = &mut strokes[pos];
            s.points = c.points;
            s.footprint = c.footprint;
            s.palette_index = c.palette_index;
            s.rgb = c.rgb;
            s.seed = seed;
            match change {
                Change::Recolour => summary.recoloured += 1,
                Change::Reshape => summary.reshaped += 1,
                Change::Replace => summary.replaced += 1,
            }
        }
        summary.passes += 1;
    }
    summary.error_after = layers.total;
    (summary, palette.filter(|_| refit))
}

/// The best change to stroke `pos` — recoloured (unless it keeps its pen), reshaped at its
/// seed, or replaced from the worst-painted pixel of its superpixel — with the seed it grows
/// from, if it lowers the error.
fn best_change(
    ctx: &FitContext,
    layers: &Layers,
    superpixels: &Superpixels,
    rules: &FrameRules,
    strokes: &[RefinedStroke],
    pos: usize,
    keep_pen: bool,
) -> Option<(Change, (u32, u32), Candidate)> {
    let (w, h) = (rules.width_px, rules.height_px);
    let s = &strokes[pos];
    // Every trial keeps the stroke's own width (its pen's).
    let ctx = &FitContext {
        stroke: StrokeParams {
            width_px: s.width_px,
            ..ctx.stroke
        },
        ..*ctx
    };
    let pen = FitContext {
        pen: Some((s.palette_index, s.rgb)),
        ..*ctx
    };
    let ctx = if keep_pen { &pen } else { ctx };
    let p32 = pos as u32;
    let removal = layers.removal(&s.footprint, p32);
    let judge = |fp: &Footprint, rgbs: &[[u8; 3]], out: &mut Vec<i64>| {
        layers.additions(p32, fp, rgbs, out);
    };
    let mut best = recoloured(ctx, layers, s, p32, removal)
        .filter(|_| !keep_pen)
        .map(|c| (Change::Recolour, s.seed, c));
    let mut tried: Vec<Vec<[f32; 2]>> = Vec::new();
    let mut from: Vec<(Change, (u32, u32))> = Vec::new();
    let mut add = |change: Change, seed: (u32, u32), kinds: &[Shape]| {
        let at = (seed.0 as f32, seed.1 as f32);
        for points in shapes(ctx, &layers.image, at, s.rgb, kinds) {
            tried.push(points);
            from.push((change, seed));
        }
    };
    add(Change::Reshape, s.seed, &ALL_SHAPES);
    for seed in worst_pixels(layers, superpixels, rules, s, ctx.stroke.width_px) {
        add(Change::Replace, seed, &REPLACEMENT_SHAPES);
    }
    // Only a shape estimated to lower the error is worth its exact footprint.
    if let Some((i, c)) = judge_shapes(ctx, &tried, w, h, removal, 0, judge)
        && best.as_ref().is_none_or(|b| c.delta < b.2.delta)
    {
        best = Some((from[i].0, from[i].1, c));
    }
    best.filter(|b| b.2.delta < 0)
}

/// Stroke `s` (at `pos`, whose removal changes the error by `removal`) in the palette colour
/// nearest to the photo where it shows, or the next nearest ones, other than its own.
fn recoloured(
    ctx: &FitContext,
    layers: &Layers,
    s: &RefinedStroke,
    pos: u32,
    removal: i64,
) -> Option<Candidate> {
    let (p, mean) = (ctx.palette?, layers.visible_mean(&s.footprint, pos)?);
    let colors: Vec<usize> = p
        .nearest(rgb_u8(mean), COLOR_CANDIDATES, ctx.stroke.width_px)
        .into_iter()
        .filter(|&k| p.colors[k] != s.rgb)
        .collect();
    let rgbs: Vec<[u8; 3]> = colors.iter().map(|&k| p.colors[k]).collect();
    let mut out = Vec::new();
    layers.additions(pos, &s.footprint, &rgbs, &mut out);
    let (j, &add) = out
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.cmp(b.1).then(a.0.cmp(&b.0)))?;
    Some(Candidate {
        points: s.points.clone(),
        footprint: s.footprint.clone(),
        palette_index: Some(colors[j]),
        rgb: rgbs[j],
        delta: removal + add,
    })
}

/// The pixels of a stroke's superpixel the painting gets most wrong, in its depth bin and
/// grid cell (those of its original seed, wherever it has moved), a stroke width from its seed.
fn worst_pixels(
    layers: &Layers,
    superpixels: &Superpixels,
    rules: &FrameRules,
    s: &RefinedStroke,
    width_px: f32,
) -> Vec<(u32, u32)> {
    alternative_seeds(
        superpixels.pixels(s.place.rank, s.place.index),
        rules.width_px,
        |i| layers.error_at(i),
        s.seed,
        |i| rules.keeps_place(i, s.place.depth_bin, (s.place.seed.x, s.place.seed.y)),
        REPLACEMENTS,
        width_px,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::footprint::paint_in_order;
    use crate::painting_error::total_error;
    use crate::palette::ColorSpace;
    use crate::reference::Reference;
    use crate::rng::Rng;
    use crate::seeds::{Seed, SlicParams, SlicWorkspace};
    use crate::strokes::StrokeParams;

    const W: usize = 60;
    const H: usize = 40;

    /// A photo of four flat colours in quadrants, with a little texture.
    fn photo() -> Vec<u8> {
        (0..W * H)
            .flat_map(|i| {
                let (x, y) = (i % W, i / W);
                let t = ((x * 7 + y * 3) % 5) as u8;
                match (x < W / 2, y < H / 2) {
                    (true, true) => [200 + t, 40, 40],
                    (false, true) => [40, 180 + t, 60],
                    (true, false) => [30, 30, 30 + t],
                    (false, false) => [240, 230 - t, 200],
                }
            })
            .collect()
    }

    fn palette() -> Palette {
        Palette::from_colors(
            vec![[240, 230, 200], [200, 40, 40], [40, 180, 60], [30, 30, 30]],
            ColorSpace::Rgb,
        )
    }

    /// Random strokes in random palette colours from `seeds`.
    fn random_strokes(seeds: &[Seed], rng: &mut Rng) -> Vec<RefinedStroke> {
        let p = palette();
        seeds
            .iter()
            .enumerate()
            .map(|(index, &seed)| {
                let (x, y) = (seed.x as f32, seed.y as f32);
                let (dx, dy) = (
                    rng.unit_f64() as f32 * 20.0 - 10.0,
                    rng.unit_f64() as f32 * 20.0 - 10.0,
                );
                let points = vec![
                    [x, y],
                    [(x + dx).clamp(0.0, 59.0), (y + dy).clamp(0.0, 39.0)],
                ];
                let k = rng.below(p.len());
                RefinedStroke {
                    footprint: Footprint::of(&points, 6.0, W, H),
                    width_px: 6.0,
                    points,
                    palette_index: Some(k),
                    rgb: p.colors[k],
                    seed: (seed.x, seed.y),
                    place: SeedPlace {
                        rank: 0,
                        index,
                        seed,
                        depth_bin: 0,
                    },
                }
            })
            .collect()
    }

    fn seeds(n: usize) -> (SlicWorkspace, Vec<Seed>) {
        let lab = crate::color::image_to_lab(&photo());
        let mut ws = SlicWorkspace::new(W, vec![0; W * H]);
        let pixels: Vec<u32> = (0..(W * H) as u32).collect();
        let s = ws.seeds(&lab, 0, &pixels, n, SlicParams::default());
        (ws, s)
    }

    fn layers_of<'a>(photo: &'a [u8], strokes: &[RefinedStroke]) -> Layers<'a> {
        weighted_layers_of(photo, None, strokes)
    }

    fn weighted_layers_of<'a>(
        photo: &'a [u8],
        weights: Option<&'a [u32]>,
        strokes: &[RefinedStroke],
    ) -> Layers<'a> {
        let drawn: Vec<(&Footprint, [u8; 3])> =
            strokes.iter().map(|s| (&s.footprint, s.rgb)).collect();
        Layers::new((photo, ErrorWeights(weights)), (W, H), [255; 3], &drawn).unwrap()
    }

    fn painted_total(strokes: &[RefinedStroke], photo: &[u8]) -> u64 {
        let layers = strokes.iter().map(|s| (&s.footprint, s.rgb));
        total_error(&paint_in_order(W, H, layers, &[]).0.data, photo)
    }

    #[test]
    fn trials_are_judged_as_painting_everything_again_judges_them() {
        let photo = photo();
        let mut rng = Rng::new(5, 0);
        let (_, seeds) = seeds(30);
        let mut strokes = random_strokes(&seeds, &mut rng);
        let mut layers = layers_of(&photo, &strokes);
        assert_eq!(layers.total, painted_total(&strokes, &photo));
        for _ in 0..60 {
            let pos = rng.below(strokes.len());
            let other = random_strokes(&seeds[rng.below(seeds.len())..][..1], &mut rng).remove(0);
            let colors = palette().colors;
            let mut adds = Vec::new();
            layers.additions(pos as u32, &other.footprint, &colors, &mut adds);
            let removal = layers.removal(&strokes[pos].footprint, pos as u32);
            let before = layers.total;
            for (k, &c) in colors.iter().enumerate() {
                let mut trial = strokes.clone();
                trial[pos].footprint = other.footprint.clone();
                trial[pos].rgb = c;
                let want = painted_total(&trial, &photo) as i64 - before as i64;
                assert_eq!(removal + adds[k], want, "stroke {pos}, colour {k}");
            }
            let k = rng.below(colors.len());
            let old = std::mem::take(&mut strokes[pos].footprint);
            let got = layers
                .apply(&old, pos as u32, &other.footprint, colors[k])
                .unwrap();
            assert_eq!(got, removal + adds[k]);
            strokes[pos].footprint = other.footprint;
            strokes[pos].rgb = colors[k];
            assert_eq!(layers.total, painted_total(&strokes, &photo));
            let layers_iter = strokes.iter().map(|s| (&s.footprint, s.rgb));
            assert_eq!(layers.image, paint_in_order(W, H, layers_iter, &[]).0);
        }
    }

    #[test]
    fn weighted_trials_are_judged_as_the_weighted_painting_judges_them() {
        let photo = photo();
        let weights: Vec<u32> = (0..W * H).map(|i| 16 + (i % 7) as u32 * 5).collect();
        let weighted_total = |strokes: &[RefinedStroke]| -> u64 {
            let layers = strokes.iter().map(|s| (&s.footprint, s.rgb));
            let image = paint_in_order(W, H, layers, &[]).0.data;
            (0..W * H)
                .map(|i| {
                    let e = crate::painting_error::pixel_error(
                        &image[i * 3..i * 3 + 3],
                        &photo[i * 3..i * 3 + 3],
                    );
                    u64::from(e) * u64::from(weights[i])
                })
                .sum()
        };
        let mut rng = Rng::new(6, 0);
        let (_, seeds) = seeds(20);
        let mut strokes = random_strokes(&seeds, &mut rng);
        let mut layers = weighted_layers_of(&photo, Some(&weights), &strokes);
        assert_eq!(layers.score, weighted_total(&strokes));
        assert_eq!(
            layers.total,
            painted_total(&strokes, &photo),
            "plain alongside"
        );
        for _ in 0..30 {
            let pos = rng.below(strokes.len());
            let other = random_strokes(&seeds[rng.below(seeds.len())..][..1], &mut rng).remove(0);
            let c = palette().colors[rng.below(4)];
            let mut adds = Vec::new();
            layers.additions(pos as u32, &other.footprint, &[c], &mut adds);
            let claimed = layers.removal(&strokes[pos].footprint, pos as u32) + adds[0];
            let old = std::mem::take(&mut strokes[pos].footprint);
            let before = layers.score;
            assert_eq!(
                layers.apply(&old, pos as u32, &other.footprint, c),
                Some(claimed)
            );
            strokes[pos].footprint = other.footprint;
            strokes[pos].rgb = c;
            assert_eq!(layers.score as i64 - before as i64, claimed);
            assert_eq!(layers.score, weighted_total(&strokes));
            assert_eq!(layers.total, painted_total(&strokes, &photo));
        }
        let rgb: Vec<[u8; 3]> = strokes.iter().map(|_| [90, 90, 90]).collect();
        let grey: Vec<RefinedStroke> = strokes
            .iter()
            .map(|s| RefinedStroke {
                rgb: [90, 90, 90],
                ..s.clone()
            })
            .collect();
        assert_eq!(layers.score_with(&rgb), weighted_total(&grey));
    }

    #[test]
    fn refinement_never_raises_the_error_and_keeps_every_stroke_in_its_place() {
        let photo = photo();
        let reference = Reference::new(&photo, W, H, 1.0, 1.0);
        let p = palette();
        let ctx = FitContext {
            reference: &reference,
            palette: Some(&p),
            stroke: StrokeParams::for_tests(4.0, 24.0, 1.0),
            pen: None,
        };
        let (ws, seeds) = seeds(40);
        let superpixels = Superpixels::collect(&ws, W * H, &[seeds.len()]);
        let depth = vec![0.5; W * H];
        let rules = FrameRules {
            depth: &depth,
            hist: crate::frames::DepthHistogram::new(&depth, 4),
            grid: 3,
            width_px: W,
            height_px: H,
        };
        let mut rng = Rng::new(9, 0);
        let start = random_strokes(&seeds, &mut rng);
        let before = painted_total(&start, &photo);
        let mut last = before;
        let budget = |passes| RefineBudget {
            passes,
            time_cap: Duration::from_secs(3600),
            keep_pens: false,
        };
        let mut best = start.clone();
        for passes in 0..3 {
            let mut strokes = start.clone();
            let budget = budget(passes);
            let (summary, refit) = refine(
                &ctx,
                (&photo, [255; 3]),
                (None, None),
                &superpixels,
                &rules,
                &mut strokes,
                budget,
            );
            let after = painted_total(&strokes, &photo);
            assert_eq!(summary.error_before, before);
            assert_eq!(summary.error_after, after, "the summary is the painting's");
            assert!(after <= last, "{passes} passes: {after} > {last}");
            if passes > 0 {
                assert!(after < before, "random strokes can be improved");
                assert!(summary.recoloured + summary.reshaped + summary.replaced > 0);
            }
            last = after;
            let palette = refit.unwrap_or_else(palette);
            assert_eq!(palette.len(), 4, "still k colours");
            assert_eq!(strokes.len(), start.len(), "N strokes");
            for (a, b) in strokes.iter().zip(&start) {
                assert_eq!(
                    a.place, b.place,
                    "a stroke keeps its prediction, seed and frame"
                );
                assert_eq!(a.footprint, Footprint::of(&a.points, 6.0, W, H));
                let k = a.palette_index.unwrap();
                assert_eq!(a.rgb, palette.colors[k]);
                let cell = |x: u32, y: u32| crate::frames::grid_cell(x, y, W, H, 3);
                assert_eq!(
                    cell(a.seed.0, a.seed.1),
                    cell(b.seed.0, b.seed.1),
                    "same grid cell"
                );
            }
            best = strokes;
        }
        // On the refined painting, a change is offered only where it lowers the error, and by
        // exactly what it claims.
        let layers = layers_of(&photo, &best);
        let mut offered = 0;
        for pos in 0..best.len() {
            let Some((_, _, c)) =
                best_change(&ctx, &layers, &superpixels, &rules, &best, pos, false)
            else {
                continue;
            };
            assert!(c.delta < 0, "stroke {pos}: a change that adds {}", c.delta);
            let mut changed = best.clone();
            changed[pos].footprint = c.footprint;
            changed[pos].rgb = c.rgb;
            let got = painted_total(&changed, &photo) as i64 - layers.total as i64;
            assert_eq!(got, c.delta, "stroke {pos}");
            offered += 1;
        }
        assert!(
            offered < best.len(),
            "most strokes of a refined painting are settled"
        );
    }

    /// The two-colour photo of [`a_weighted_trial_paints_the_subject_first`]: red left of
    /// x = 20 (the subject), blue right of it.
    fn red_and_blue(w: usize, h: usize) -> Vec<u8> {
        (0..w * h)
            .flat_map(|i| if i % w < 20 { RED } else { BLUE })
            .collect()
    }

    const RED: [u8; 3] = [200, 40, 40];
    const BLUE: [u8; 3] = [40, 40, 200];

    /// One grey stroke over the border, more of it over the blue: refined by the plain error
    /// it turns blue (more pixels get right), by an error that weighs the red subject's pixels
    /// eight times it turns red (the subject's pixels get right).
    fn refined_colour(error_weights: Option<&[u32]>) -> [u8; 3] {
        let (w, h) = (40, 20);
        let photo = red_and_blue(w, h);
        let reference = Reference::new(&photo, w, h, 1.0, 1.0);
        let p = Palette::from_colors(vec![RED, BLUE, [128; 3]], ColorSpace::Rgb);
        let ctx = FitContext {
            reference: &reference,
            palette: Some(&p),
            stroke: StrokeParams::for_tests(6.0, 6.0, 1.0),
            pen: None,
        };
        let lab = crate::color::image_to_lab(&photo);
        let mut ws = SlicWorkspace::new(w, vec![0; w * h]);
        let pixels: Vec<u32> = (0..(w * h) as u32).collect();
        let seeds = ws.seeds(&lab, 0, &pixels, 1, SlicParams::default());
        let superpixels = Superpixels::collect(&ws, w * h, &[seeds.len()]);
        let depth = vec![0.5; w * h];
        let rules = FrameRules {
            depth: &depth,
            hist: crate::frames::DepthHistogram::new(&depth, 1),
            grid: 1,
            width_px: w,
            height_px: h,
        };
        let points = vec![[16.0, 10.0], [30.0, 10.0]];
        let mut strokes = vec![RefinedStroke {
            footprint: Footprint::of(&points, 6.0, w, h),
            width_px: 6.0,
            points,
            palette_index: Some(2),
            rgb: [128; 3],
            seed: (23, 10),
            place: SeedPlace {
                rank: 0,
                index: 0,
                seed: seeds[0],
                depth_bin: 0,
            },
        }];
        let budget = RefineBudget {
            passes: 1,
            time_cap: Duration::from_secs(3600),
            keep_pens: false,
        };
        let weights = (None, error_weights);
        let (summary, _) = refine(
            &ctx,
            (&photo, [255; 3]),
            weights,
            &superpixels,
            &rules,
            &mut strokes,
            budget,
        );
        assert!(summary.error_after < summary.error_before);
        strokes[0].rgb
    }

    #[test]
    fn a_weighted_trial_paints_the_subject_first() {
        let (w, h) = (40, 20);
        assert_eq!(refined_colour(None), BLUE, "the plain error: most pixels");
        let subject: Vec<u32> = (0..w * h).map(|i| if i % w < 20 { 8 } else { 1 }).collect();
        assert_eq!(
            refined_colour(Some(&subject)),
            RED,
            "the subject's pixels first"
        );
    }
}
