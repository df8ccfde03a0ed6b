//! Algorithm 2 of the paper (layered-depth painting) end to end: predictions in order, seeds,
//! depth frames, strokes grown on the canvas as it is painted, the requested drawing order,
//! and the rendered painting with its snapshots.

use crate::color::image_to_lab;
use crate::error::Result;
use crate::frames::{DepthHistogram, compute_frames};
use crate::orders::{Order, StrokeKey, permutation};
use crate::palette::Palette;
use crate::plan::{
    CanvasSize, PLAN_VERSION, Plan, PlanMeta, PlanParams, PredictionSummary, Stroke,
};
use crate::predictions::ordered_predictions;
use crate::reference::Reference;
use crate::render::{Canvas, RgbImage, render_in_order, snapshot_counts};
use crate::scene::Scene;
use crate::seeds::{SlicParams, SlicWorkspace, seed_counts};
use crate::strokes::{StrokeParams, grow_stroke, make_stroke, stroke_color};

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

/// Reorders each run of consecutive strokes of one depth frame colour by colour: first the
/// colour of the pen in hand (the last colour drawn), then the others in order of first use in
/// the frame; the order inside a colour is kept. Frames — the silhouette-first layering — stay
/// as they are; pen changes drop from about one per stroke to a few per frame.
pub fn group_colors_in_frames(strokes: &[Stroke], order: &mut [usize]) {
    let mut pen: Option<usize> = None;
    let mut start = 0;
    while start < order.len() {
        let frame = strokes[order[start]].frame;
        let end = start
            + order[start..]
                .iter()
                .take_while(|&&i| strokes[i].frame == frame)
                .count();
        let run = &mut order[start..end];
        let mut rank: Vec<usize> = Vec::new();
        if let Some(c) = pen.filter(|c| run.iter().any(|&i| strokes[i].color == *c)) {
            rank.push(c);
        }
        for &i in run.iter() {
            if !rank.contains(&strokes[i].color) {
                rank.push(strokes[i].color);
            }
        }
        run.sort_by_key(|&i| {
            rank.iter()
                .position(|&c| c == strokes[i].color)
                .unwrap_or(usize::MAX)
        });
        pen = run.last().map(|&i| strokes[i].color);
        start = end;
    }
}

/// Plans and paints a scene.
pub fn plan_scene(
    scene: &Scene,
    params: &PlanParams,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<Painting> {
    params.validate_for(scene.pixel_count())?;
    let (w, h) = (scene.width_px, scene.height_px);
    let n = params.n;

    let palette = params
        .k
        .map(|k| Palette::kmeans(&scene.image, k, params.color_space, params.seed))
        .transpose()?;

    // Predictions and seed counts (Algorithm 2, lines 1–2).
    let preds = ordered_predictions(scene);
    let counts = seed_counts(&preds.iter().map(|p| p.area()).collect::<Vec<_>>(), n);

    // Seeds (superpixel centroids inside each mask).
    let lab = image_to_lab(&scene.image);
    let mut owner = vec![u32::MAX; w * h];
    for (rank, p) in preds.iter().enumerate() {
        for &i in &p.pixels {
            owner[i as usize] = rank as u32;
        }
    }
    let mut ws = SlicWorkspace::new(w, owner);
    let slic = SlicParams {
        compactness: params.slic_compactness,
        iterations: params.slic_iterations,
    };
    let mut seeds = Vec::with_capacity(preds.len());
    for (rank, (p, &k)) in preds.iter().zip(&counts).enumerate() {
        seeds.push(ws.seeds(&lab, rank as u32, &p.pixels, k, slic));
        progress(Stage::Seeds, rank + 1, preds.len());
    }

    // Depth histogram and frames (Algorithm 1 per prediction).
    let hist = DepthHistogram::new(&scene.depth, params.depth_bins);
    let frames: Vec<_> = seeds
        .iter()
        .map(|s| compute_frames(&hist, &scene.depth, s, w, h, params.grid))
        .collect();

    // Strokes, grown in layered order on the canvas as it is painted.
    let reference = Reference::new(
        &scene.image,
        w,
        h,
        params.blur_sigma_px,
        params.gradient_sigma_px,
    );
    let sp = StrokeParams {
        width_px: params.width_px,
        min_length_px: params.min_length_px,
        max_length_px: params.max_length_px,
        curvature: params.curvature,
    };
    let mut canvas = Canvas::new(w, h)?;
    let mut free_palette = Vec::new();
    let mut strokes: Vec<Stroke> = Vec::with_capacity(n);
    let mut keys: Vec<StrokeKey> = Vec::with_capacity(n);
    let shot_counts = snapshot_counts(n);
    // Strokes are drawn as they are grown only when nothing reorders them afterwards.
    let layered = params.order == Order::Layered
        && !params.group_colors
        && !crate::cell_order::reorders(params);
    let mut snapshots = Vec::new();
    let mut frame_index = 0;
    for (rank, (p, pred_frames)) in preds.iter().zip(&frames).enumerate() {
        for (local_frame, frame) in pred_frames.iter().enumerate() {
            for &si in &frame.seeds {
                let s = seeds[rank][si];
                let (x, y) = (s.x as usize, s.y as usize);
                let color = stroke_color(&reference, x, y, palette.as_ref(), &mut free_palette);
                let points = grow_stroke(&reference, &canvas, (x as f32, y as f32), color.rgb, sp);
                let stroke = make_stroke(
                    strokes.len(),
                    points,
                    params.width_px,
                    color,
                    p.id,
                    frame_index,
                    frame.depth_bin,
                );
                canvas.draw(&stroke);
                keys.push(StrokeKey {
                    prediction: rank,
                    is_thing: p.is_thing,
                    local_frame,
                    seed: (s.x, s.y),
                    length_px: stroke.length_px(),
                });
                strokes.push(stroke);
                if layered && shot_counts.contains(&strokes.len()) {
                    snapshots.push((strokes.len(), canvas.to_rgb()));
                }
                progress(Stage::Strokes, strokes.len(), n);
            }
            frame_index += 1;
        }
    }

    // The requested order over the same strokes.
    let (image, snapshots) = if layered {
        (canvas.to_rgb(), snapshots)
    } else {
        let mut perm = permutation(params.order, &keys, params.interleave_layers, params.seed);
        if params.group_colors {
            group_colors_in_frames(&strokes, &mut perm);
        }
        crate::cell_order::apply(params, &keys, (w, h), &mut strokes, &mut perm);
        strokes = perm.iter().map(|&i| strokes[i].clone()).collect();
        let identity: Vec<usize> = (0..strokes.len()).collect();
        progress(Stage::Render, 0, 1);
        render_in_order(w, h, &strokes, &identity, &shot_counts)?
    };
    for (i, s) in strokes.iter_mut().enumerate() {
        s.index = i;
    }
    progress(Stage::Render, 1, 1);

    let predictions = preds
        .iter()
        .zip(&counts)
        .zip(&frames)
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
    let palette_colors = palette.map_or(free_palette, |p| p.colors);
    let meta = PlanMeta {
        version: PLAN_VERSION,
        canvas: CanvasSize {
            width_px: w,
            height_px: h,
        },
        palette: palette_colors,
        n,
        k: params.k,
        seed: params.seed,
        order: params.order,
        parameters: params.clone(),
        scene: serde_json::json!({
            "width_px": w,
            "height_px": h,
            "segments": scene.segments.len(),
            "depth_histogram": hist.counts(&scene.depth),
            "meta": scene.meta,
        }),
        predictions,
    };
    Ok(Painting {
        plan: Plan { meta, strokes },
        image,
        snapshots,
    })
}
