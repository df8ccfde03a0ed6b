//! Algorithm 2 of the paper (layered-depth painting) end to end: predictions in order, seeds,
//! depth frames, strokes grown on the canvas as it is painted, the requested drawing order,
//! and the rendered painting with its snapshots.
//!
//! [`plan_scene`] strings the stages together, each a function with a named result: the
//! palette and reference from the photo alone (`palette_stage`, on a second thread) beside the
//! predictions and their seeds (`seeds_stage`); the depth frames (`frames_stage`); the strokes
//! grown in layered order (`strokes_stage`); unless that painting is final, the drawing order
//! (`order_stage`), refinement in it (`refine_stage`), the overdraw cap (`overdraw_stage`) and
//! the render of the final strokes (`render_stage`); last the plan's meta (`plan_stage`).

use std::time::Duration;

use crate::alternatives::Superpixels;
use crate::color::image_to_lab;
use crate::error::Result;
use crate::footprint::Footprint;
use crate::frames::{DepthHistogram, Frame, compute_frames};
use crate::importance::{error_weights, palette_weights};
use crate::orders::{StrokeKey, permutation};
use crate::overdraw::cap_overdraw;
use crate::painter::{self, Fitter, FrameRules, Painter, SeedPlace};
use crate::painting_error::ErrorCanvas;
use crate::palette::{DrawerPen, Palette};
use crate::params::{FirstPaintSummary, Order, OverdrawCap, RefineSummary, StrokeMethod};
use crate::pen_choice::{choose_pens, drawer_at_scale};
use crate::pen_file::PenFile;
use crate::pens::{pen_widths_px, set_pen_widths, used_pens, width_index};
use crate::plan::{
    CanvasSize, FitSummary, PLAN_VERSION, Plan, PlanMeta, PlanParams, PredictionSummary, Stroke,
};
use crate::predictions::{Prediction, ordered_predictions};
use crate::reference::Reference;
use crate::refine::{RefineBudget, RefinedStroke, refine};
use crate::render::{RgbImage, render_on_paper, snapshot_counts};
use crate::scene::Scene;
use crate::seeds::{Seed, SlicParams, SlicWorkspace, seed_counts};
use crate::strokes::{FreePalette, StrokeParams, make_stroke};
use crate::variants::FitContext;

/// A stage of planning, for progress reporting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Seeds,
    Strokes,
    Render,
}

/// The planner's output: the plan, the final painting and the snapshots.
#[derive(Debug, Clone)]
pub struct Painting {
    pub plan: Plan,
    pub image: RgbImage,
    /// (strokes drawn, canvas) after 50, 250, 500, 1000 and N strokes (those ≤ N).
    pub snapshots: Vec<(usize, RgbImage)>,
}

/// Reorders each run of consecutive strokes of one depth frame pen by pen (colour by colour
/// for one width): first the pen in hand (the last pen drawn), then the others in order of
/// first use in the frame; the order inside a pen is kept. Frames — the silhouette-first
/// layering — stay as they are; pen changes drop from about one per stroke to a few per frame.
pub fn group_colors_in_frames(strokes: &[Stroke], order: &mut [usize]) {
    let pens: Vec<(usize, u32)> = strokes
        .iter()
        .map(|s| (s.color, s.width_px.to_bits()))
        .collect();
    let mut pen: Option<(usize, u32)> = None;
    let mut start = 0;
    while start < order.len() {
        let frame = strokes[order[start]].frame;
        let end = start
            + order[start..]
                .iter()
                .take_while(|&&i| strokes[i].frame == frame)
                .count();
        let run = &mut order[start..end];
        let mut rank: Vec<(usize, u32)> = Vec::new();
        if let Some(c) = pen.filter(|c| run.iter().any(|&i| pens[i] == *c)) {
            rank.push(c);
        }
        for &i in run.iter() {
            if !rank.contains(&pens[i]) {
                rank.push(pens[i]);
            }
        }
        run.sort_by_key(|&i| {
            rank.iter()
                .position(|&c| c == pens[i])
                .unwrap_or(usize::MAX)
        });
        pen = run.last().map(|&i| pens[i]);
        start = end;
    }
}

/// The fitted strokes in drawing order (`strokes`, drawn as `perm` orders `fitted`), moved
/// (their footprints are the largest thing a plan keeps): a stroke the cell tour reversed gets
/// its points reversed and their footprint with them, so that the painting is exactly what the
/// plan's strokes render to.
fn fitted_in_order(
    fitted: Vec<RefinedStroke>,
    perm: &[usize],
    strokes: &[Stroke],
    (w, h): (usize, usize),
) -> Vec<RefinedStroke> {
    let mut place = vec![0; fitted.len()];
    for (k, &i) in perm.iter().enumerate() {
        place[i] = k;
    }
    let mut ordered: Vec<(usize, RefinedStroke)> = fitted
        .into_iter()
        .enumerate()
        .map(|(i, r)| (place[i], r))
        .collect();
    ordered.sort_unstable_by_key(|(k, _)| *k);
    ordered
        .into_iter()
        .zip(strokes)
        .map(|((_, mut r), s)| {
            if r.points != s.points {
                r.points.clone_from(&s.points);
                r.footprint = Footprint::of(&r.points, s.width_px, w, h);
            }
            r
        })
        .collect()
}

/// Plans and paints a scene: the stages of Algorithm 2 one after the other (see the module
/// doc), each handing its named result to the next.
pub fn plan_scene(
    scene: &Scene,
    params: &PlanParams,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<Painting> {
    params.validate_for(scene.pixel_count())?;
    // The palette and the reference need only the photo: they are computed on a second
    // thread while the seeds are placed on this one (the same results as one after the other).
    let (photo, seeded) = std::thread::scope(|scope| {
        let photo = scope.spawn(|| palette_stage(scene, params));
        let seeded = seeds_stage(scene, params, progress);
        let photo = photo
            .join()
            .unwrap_or_else(|panic| std::panic::resume_unwind(panic));
        (photo, seeded)
    });
    let (photo, mut seeded) = (photo?, seeded);
    // Drawn with the user's pens, the strokes take the chosen pens' widths.
    let params = &with_pen_widths(params, photo.palette.as_ref())?;
    let framed = frames_stage(scene, params, &seeded.seeds);
    let as_grown = painted_as_grown(params);
    let superpixels = seeded.superpixels.take();
    let mut grown = strokes_stage(
        scene,
        params,
        &photo,
        (&seeded, superpixels),
        &framed,
        as_grown,
        progress,
    )?;
    let mut finished = if as_grown {
        grown.into_finished()
    } else {
        let canvas = (scene.width_px, scene.height_px);
        let layered = std::mem::take(&mut grown.strokes);
        let ordered = order_stage(params, &grown.keys, canvas, layered);
        progress(Stage::Render, 0, 1);
        let mut strokes = ordered.strokes;
        let refined = refine_stage(
            &mut grown,
            &ordered.perm,
            (
                scene,
                photo.weights.as_deref(),
                photo.error_weights.as_deref(),
            ),
            params,
            &mut strokes,
        );
        let capped = overdraw_stage(params, canvas, strokes);
        let rendered = render_stage(params.paper_rgb(), canvas, &capped.strokes)?;
        Finished {
            strokes: capped.strokes,
            image: rendered.image,
            snapshots: rendered.snapshots,
            first_paint: grown.first_paint(),
            refined,
            free_palette: grown.free_palette,
            overdraw_cap: capped.cap,
        }
    };
    for (i, s) in finished.strokes.iter_mut().enumerate() {
        s.index = i;
    }
    progress(Stage::Render, 1, 1);
    let drawn_with = params.pens.as_ref().zip(photo.drawer.as_deref());
    Ok(plan_stage(
        scene,
        (params, drawn_with),
        &seeded,
        &framed,
        photo.palette,
        finished,
    ))
}

/// `params` with the widths of the pens of `palette` when it is a palette of the user's pens
/// (the widths of the chosen pens, broad to fine; see [`crate::pens::set_pen_widths`]).
fn with_pen_widths(params: &PlanParams, palette: Option<&Palette>) -> Result<PlanParams> {
    let mut p = params.clone();
    if let Some(palette) = palette.filter(|p| p.is_pens()) {
        let widths: Vec<f32> = palette.pens().iter().map(|d| d.width_px).collect();
        set_pen_widths(&mut p, &widths)?;
    }
    Ok(p)
}

/// What the photo alone gives: the palette (with `k`, or the user's pens) and the reference
/// strokes sample.
struct PhotoStage {
    palette: Option<Palette>,
    reference: Reference,
    /// The user's pens at the plan's scale, in file order (plans drawn with them).
    drawer: Option<Vec<DrawerPen>>,
    /// The pixels' importance for the palette, its refits and the pen choice (`None`: the
    /// paper's plain k-means, every pixel the same).
    weights: Option<Vec<f32>>,
    /// The multipliers of each pixel's painting error for fitting and refinement (`None`:
    /// every pixel counts once, the paper's error).
    error_weights: Option<Vec<u32>>,
}

/// The palette and the blurred reference. The palette is k-means (fitted strokes get exactly
/// k pens, plain ones keep the paper's palette), or the user's pens chosen for the photo,
/// each pixel weighted by its importance ([`palette_weights`]).
fn palette_stage(scene: &Scene, params: &PlanParams) -> Result<PhotoStage> {
    let weights = palette_weights(scene, params.palette_weights);
    let error_weights = error_weights(scene, params.palette_weights);
    let reference = || {
        Reference::new(
            &scene.image,
            scene.width_px,
            scene.height_px,
            params.blur_sigma_px,
            params.gradient_sigma_px,
        )
    };
    if let Some(file) = &params.pens {
        let canvas = (scene.width_px, scene.height_px);
        let drawer = drawer_at_scale(file, canvas, params.paper_size_mm())?;
        let chosen: Vec<DrawerPen> = choose_pens(
            &scene.image,
            weights.as_deref(),
            &drawer,
            params.k,
            params.color_space,
            params.paper_rgb(),
        )
        .into_iter()
        .map(|i| drawer[i])
        .collect();
        return Ok(PhotoStage {
            palette: Some(Palette::of_pens(
                &chosen,
                drawer.clone(),
                params.color_space,
            )),
            reference: reference(),
            drawer: Some(drawer),
            weights,
            error_weights,
        });
    }
    let palette = match params.k {
        Some(k) => {
            let p = Palette::kmeans(
                &scene.image,
                weights.as_deref(),
                k,
                params.color_space,
                params.seed,
            )?;
            Some(match params.stroke_method {
                StrokeMethod::Fitted => p.with_exactly(k, &scene.image),
                StrokeMethod::Plain => p,
            })
        }
        None => None,
    };
    Ok(PhotoStage {
        palette,
        reference: reference(),
        drawer: None,
        weights,
        error_weights,
    })
}

/// The predictions in painting order, their seed counts and seeds.
struct SeedStage {
    preds: Vec<Prediction>,
    counts: Vec<usize>,
    /// The pixels of the superpixels the seeds are the centroids of (fitted strokes move
    /// within them; plain strokes need none).
    superpixels: Option<Superpixels>,
    /// Per prediction, its seeds.
    seeds: Vec<Vec<Seed>>,
}

/// Predictions and seed counts (Algorithm 2, lines 1–2), then the seeds: superpixel
/// centroids inside each mask.
fn seeds_stage(
    scene: &Scene,
    params: &PlanParams,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> SeedStage {
    let (w, h) = (scene.width_px, scene.height_px);
    let preds = ordered_predictions(scene);
    let counts = seed_counts(
        &preds.iter().map(|p| p.area()).collect::<Vec<_>>(),
        params.n,
    );
    let lab = image_to_lab(&scene.image);
    let mut owner = vec![u32::MAX; w * h];
    for (rank, p) in preds.iter().enumerate() {
        for &i in &p.pixels {
            owner[i as usize] = rank as u32;
        }
    }
    let mut slic = SlicWorkspace::new(w, owner);
    let slic_params = SlicParams {
        compactness: params.slic_compactness,
        iterations: params.slic_iterations,
    };
    let mut seeds = Vec::with_capacity(preds.len());
    for (rank, (p, &k)) in preds.iter().zip(&counts).enumerate() {
        seeds.push(slic.seeds(&lab, rank as u32, &p.pixels, k, slic_params));
        progress(Stage::Seeds, rank + 1, preds.len());
    }
    // The workspace (three numbers a pixel) goes once the superpixels are collected.
    let superpixels = (params.stroke_method == StrokeMethod::Fitted)
        .then(|| Superpixels::collect(&slic, w * h, &counts));
    SeedStage {
        preds,
        counts,
        superpixels,
        seeds,
    }
}

/// The depth histogram and each prediction's frames, far to near.
struct FrameStage {
    hist: DepthHistogram,
    frames: Vec<Vec<Frame>>,
}

/// The depth histogram of the whole image and Algorithm 1 per prediction.
fn frames_stage(scene: &Scene, params: &PlanParams, seeds: &[Vec<Seed>]) -> FrameStage {
    let hist = DepthHistogram::new(&scene.depth, params.depth_bins);
    let frames = seeds
        .iter()
        .map(|s| {
            compute_frames(
                &hist,
                &scene.depth,
                s,
                scene.width_px,
                scene.height_px,
                params.grid,
            )
        })
        .collect();
    FrameStage { hist, frames }
}

/// `true` when the strokes are drawn as they are grown: nothing reorders, refines or caps
/// them afterwards, so the canvas they are grown on is the painting.
fn painted_as_grown(params: &PlanParams) -> bool {
    let refines = params.stroke_method == StrokeMethod::Fitted && params.refine_passes > 0;
    params.order == Order::Layered
        && !params.group_colors
        && !crate::cell_order::reorders(params)
        && !refines
        && params.max_overdraw.is_none()
}

/// The strokes grown in layered order on the canvas as it is painted.
struct StrokeStage<'a> {
    painter: Painter<'a>,
    /// In layered order.
    strokes: Vec<Stroke>,
    /// What the drawing orders know of each stroke.
    keys: Vec<StrokeKey>,
    /// The strokes as refinement sees them (fitted strokes; empty for plain ones).
    fitted: Vec<RefinedStroke>,
    /// Free colours in order of first use (no palette).
    free_palette: FreePalette,
    /// Snapshots taken while growing (when the grown painting is the final one).
    snapshots: Vec<(usize, RgbImage)>,
}

/// Grows every seed's stroke in layered order, each prediction from its broad pens to its
/// fine ones (`pens::width_index`); snapshots are taken on the way when `snapshots_as_grown`.
fn strokes_stage<'a>(
    scene: &'a Scene,
    params: &PlanParams,
    photo: &'a PhotoStage,
    (seeded, superpixels): (&SeedStage, Option<Superpixels>),
    framed: &FrameStage,
    snapshots_as_grown: bool,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<StrokeStage<'a>> {
    let n = params.n;
    let mut grown = StrokeStage {
        painter: painter_for(scene, params, photo, superpixels, framed.hist)?,
        strokes: Vec::with_capacity(n),
        keys: Vec::with_capacity(n),
        fitted: Vec::new(),
        free_palette: FreePalette::default(),
        snapshots: Vec::new(),
    };
    let shot_counts = snapshot_counts(n);
    let widths = pen_widths_px(params);
    let mut frame_index = 0;
    for (rank, (p, pred_frames)) in seeded.preds.iter().zip(&framed.frames).enumerate() {
        let pred_strokes: usize = pred_frames.iter().map(|f| f.seeds.len()).sum();
        let mut position = 0;
        for (local_frame, frame) in pred_frames.iter().enumerate() {
            for &si in &frame.seeds {
                let width_px = widths[width_index(position, pred_strokes, widths.len())];
                position += 1;
                let at = SeedPlace {
                    rank,
                    index: si,
                    seed: seeded.seeds[rank][si],
                    depth_bin: frame.depth_bin,
                };
                let has_palette = photo.palette.is_some();
                grown.grow(at, width_px, p, (local_frame, frame_index), has_palette);
                let done = grown.strokes.len();
                if snapshots_as_grown && shot_counts.contains(&done) {
                    grown.snapshots.push((done, grown.painter.image()));
                }
                progress(Stage::Strokes, done, n);
            }
            frame_index += 1;
        }
    }
    Ok(grown)
}

/// The painter of the first painting: plain strokes on a white canvas, or fitted ones judged
/// against the photo, moved within their superpixel and kept in their frame and cell.
fn painter_for<'a>(
    scene: &'a Scene,
    params: &PlanParams,
    photo: &'a PhotoStage,
    superpixels: Option<Superpixels>,
    hist: DepthHistogram,
) -> Result<Painter<'a>> {
    let (w, h) = (scene.width_px, scene.height_px);
    let sp = StrokeParams {
        width_px: params.width_px,
        min_length_px: params.min_length_px,
        max_length_px: params.max_length_px,
        curvature: params.curvature,
        heading: None,
    };
    let palette = photo.palette.as_ref();
    let paper = params.paper_rgb();
    Ok(match params.stroke_method {
        StrokeMethod::Plain => painter::plain((w, h), paper, &photo.reference, palette, sp)?,
        StrokeMethod::Fitted => Painter::Fitted(Box::new(Fitter {
            canvas: ErrorCanvas::on_paper(&scene.image, (w, h), paper)
                .weighted(photo.error_weights.as_deref()),
            ctx: FitContext {
                reference: &photo.reference,
                palette,
                stroke: sp,
                pen: None,
            },
            superpixels: superpixels.unwrap_or_default(),
            rules: FrameRules {
                depth: &scene.depth,
                hist,
                grid: params.grid,
                width_px: w,
                height_px: h,
            },
            summary: FirstPaintSummary::default(),
        })),
    })
}

impl StrokeStage<'_> {
    /// Places the stroke of the seed `at` of prediction `pred` at `width_px` and records it:
    /// the plan's stroke, its key and, for fitted strokes, the stroke as refinement sees it.
    /// `local_frame` is the frame's place among its prediction's frames, `frame_index` among
    /// all frames.
    fn grow(
        &mut self,
        at: SeedPlace,
        width_px: f32,
        pred: &Prediction,
        (local_frame, frame_index): (usize, usize),
        has_palette: bool,
    ) {
        self.painter.set_width_px(width_px);
        let placed = self.painter.place(at, &mut self.free_palette);
        let stroke = make_stroke(
            self.strokes.len(),
            placed.points,
            width_px,
            placed.color,
            pred.id,
            frame_index,
            at.depth_bin,
        );
        if let Some(fp) = placed.footprint {
            self.fitted.push(RefinedStroke {
                points: stroke.points.clone(),
                width_px,
                footprint: fp,
                palette_index: has_palette.then_some(stroke.color),
                rgb: stroke.rgb,
                seed: placed.seed,
                place: at,
            });
        }
        self.keys.push(StrokeKey {
            prediction: at.rank,
            is_thing: pred.is_thing,
            local_frame,
            seed: placed.seed,
            length_px: stroke.length_px(),
        });
        self.strokes.push(stroke);
    }

    /// What the fitted first painting did (`None` for plain strokes).
    fn first_paint(&self) -> Option<FirstPaintSummary> {
        match &self.painter {
            Painter::Fitted(f) => Some(f.summary.clone()),
            Painter::Plain { .. } => None,
        }
    }

    /// The grown painting as the final one (see [`painted_as_grown`]).
    fn into_finished(self) -> Finished {
        Finished {
            image: self.painter.image(),
            first_paint: self.first_paint(),
            strokes: self.strokes,
            snapshots: self.snapshots,
            refined: None,
            free_palette: self.free_palette,
            overdraw_cap: None,
        }
    }
}

/// The requested drawing order over the grown strokes.
struct OrderStage {
    /// Drawing position → index of the grown stroke.
    perm: Vec<usize>,
    /// The strokes in drawing order (those a cell tour draws end-to-start reversed).
    strokes: Vec<Stroke>,
}

/// The order's permutation of the layered strokes (`strokes`), pen by pen inside each frame with
/// `group_colors`, each grid cell's run as a tour with the tour cell order.
fn order_stage(
    params: &PlanParams,
    keys: &[StrokeKey],
    canvas: (usize, usize),
    mut strokes: Vec<Stroke>,
) -> OrderStage {
    let mut perm = permutation(params.order, keys, params.interleave_layers, params.seed);
    if params.group_colors {
        group_colors_in_frames(&strokes, &mut perm);
    }
    crate::cell_order::apply(params, keys, canvas, &mut strokes, &mut perm);
    let strokes = perm.iter().map(|&i| strokes[i].clone()).collect();
    OrderStage { perm, strokes }
}

/// What refinement did.
struct RefineStage {
    summary: RefineSummary,
    /// The palette refit to where its colours show, when it moved.
    refit_palette: Option<Palette>,
    /// Free colours in order of first use in the refined strokes (no palette).
    free_palette: FreePalette,
}

/// Refines the fitted strokes in their drawing order (`strokes`, drawn as `perm` orders the
/// grown ones) and writes the result into `strokes` (the same strokes, in the same order);
/// `None` for plain strokes and with refinement off.
fn refine_stage(
    grown: &mut StrokeStage,
    perm: &[usize],
    (scene, weights, error_weights): (&Scene, Option<&[f32]>, Option<&[u32]>),
    params: &PlanParams,
    strokes: &mut [Stroke],
) -> Option<RefineStage> {
    let Painter::Fitted(f) = &grown.painter else {
        return None;
    };
    if params.refine_passes == 0 {
        return None;
    }
    let canvas = (scene.width_px, scene.height_px);
    let fitted = std::mem::take(&mut grown.fitted);
    let mut drawn = fitted_in_order(fitted, perm, strokes, canvas);
    let budget = RefineBudget {
        passes: params.refine_passes,
        time_cap: Duration::from_secs_f32(params.refine_seconds),
        // Strokes drawn colour by colour keep their pens, so the runs stay as grouped.
        keep_pens: params.group_colors,
    };
    let (summary, refit_palette) = refine(
        &f.ctx,
        (&scene.image, params.paper_rgb()),
        (weights, error_weights),
        &f.superpixels,
        &f.rules,
        &mut drawn,
        budget,
    );
    let mut free_palette = FreePalette::default();
    for (s, r) in strokes.iter_mut().zip(&drawn) {
        s.points.clone_from(&r.points);
        s.rgb = r.rgb;
        s.color = r.palette_index.unwrap_or_else(|| free_palette.index(r.rgb));
    }
    Some(RefineStage {
        summary,
        refit_palette,
        free_palette,
    })
}

/// The strokes under the overdraw cap.
struct OverdrawStage {
    strokes: Vec<Stroke>,
    /// What the cap did (`None` without `max_overdraw`).
    cap: Option<OverdrawCap>,
}

/// Caps the passes over any pixel at `max_overdraw` (when set), in drawing order.
fn overdraw_stage(
    params: &PlanParams,
    (w, h): (usize, usize),
    strokes: Vec<Stroke>,
) -> OverdrawStage {
    match params.max_overdraw {
        Some(max_passes) => {
            let capped = cap_overdraw(strokes, w, h, max_passes, params.min_length_px);
            OverdrawStage {
                strokes: capped.strokes,
                cap: Some(capped.cap),
            }
        }
        None => OverdrawStage { strokes, cap: None },
    }
}

/// The painting of the final strokes and its snapshots.
struct RenderStage {
    image: RgbImage,
    snapshots: Vec<(usize, RgbImage)>,
}

/// Renders the final strokes in their order. The painting is what the plan's strokes render
/// to (a viewer of plan.mcap sees the same): the footprints refinement composes were measured
/// before the tour reversed some strokes, which moves a few anti-aliased pixels.
fn render_stage(paper: [u8; 3], canvas: (usize, usize), strokes: &[Stroke]) -> Result<RenderStage> {
    let identity: Vec<usize> = (0..strokes.len()).collect();
    let shots = snapshot_counts(strokes.len());
    let (image, snapshots) = render_on_paper(paper, canvas, strokes, &identity, &shots)?;
    Ok(RenderStage { image, snapshots })
}

/// The strokes in their final drawing order, what they paint and what was done to them.
struct Finished {
    strokes: Vec<Stroke>,
    image: RgbImage,
    snapshots: Vec<(usize, RgbImage)>,
    /// What the fitted first painting did (`None` for plain strokes).
    first_paint: Option<FirstPaintSummary>,
    /// What refinement did (`None` when it did not run).
    refined: Option<RefineStage>,
    /// Free colours of the grown strokes in order of first use (no palette).
    free_palette: FreePalette,
    overdraw_cap: Option<OverdrawCap>,
}

/// The plan of the finished strokes: its meta (palette, parameters, scene summary,
/// predictions, pens, what fitting and the cap did) and the painting.
fn plan_stage(
    scene: &Scene,
    (params, drawn_with): (&PlanParams, Option<(&PenFile, &[DrawerPen])>),
    seeded: &SeedStage,
    framed: &FrameStage,
    palette: Option<Palette>,
    finished: Finished,
) -> Painting {
    let (w, h) = (scene.width_px, scene.height_px);
    let predictions = seeded
        .preds
        .iter()
        .zip(&seeded.counts)
        .zip(&framed.frames)
        .map(|((p, &c), f)| PredictionSummary {
            segment: p.id,
            is_thing: p.is_thing,
            category: p.category,
            score: p.score,
            area_px: p.area(),
            median_depth: p.median_depth,
            seeds: c,
            frames: f.len(),
        })
        .collect();
    let (refine, refit_palette, free_palette) = match finished.refined {
        Some(r) => (Some(r.summary), r.refit_palette, r.free_palette),
        None => (None, None, finished.free_palette),
    };
    let palette_colors = refit_palette
        .or(palette)
        .map_or_else(|| free_palette.into_colors(), |p| p.colors);
    let pens = used_pens(
        &finished.strokes,
        &pen_widths_px(params),
        &palette_colors,
        drawn_with,
    );
    let meta = PlanMeta {
        version: PLAN_VERSION,
        canvas: CanvasSize {
            width_px: w,
            height_px: h,
        },
        palette: palette_colors,
        n: params.n,
        k: params.k,
        seed: params.seed,
        order: params.order,
        parameters: params.clone(),
        scene: serde_json::json!({
            "width_px": w,
            "height_px": h,
            "segments": scene.segments.len(),
            "depth_histogram": framed.hist.counts(&scene.depth),
            // Without its clock readings: the same scene gives the same plan.
            "meta": crate::wall_clock::without_wall_clock(&scene.meta),
        }),
        predictions,
        pens,
        fit: finished.first_paint.map(|first_paint| FitSummary {
            first_paint,
            refine,
        }),
        overdraw_cap: finished.overdraw_cap,
    };
    Painting {
        plan: Plan {
            meta,
            strokes: finished.strokes,
        },
        image: finished.image,
        snapshots: finished.snapshots,
    }
}
