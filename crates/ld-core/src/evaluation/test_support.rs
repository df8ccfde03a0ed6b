//! Hand-made strokes and scenes for the evaluation tests.

use crate::plan::Stroke;
use crate::scene::{Scene, Segment};

/// A stroke through `points`, `width_px` wide, of segment 1.
pub(crate) fn line(points: Vec<[f32; 2]>, width_px: f32) -> Stroke {
    Stroke {
        index: 0,
        points,
        width_px,
        color: 0,
        rgb: [10, 20, 30],
        segment: 1,
        frame: 0,
        depth_bin: 0,
    }
}

/// A `w`×`h` scene: segment 1, a thing, is the square `[x0, x1) × [y0, y1)`; segment 2, stuff,
/// is the rest. The photo is mid grey outside and dark inside the thing.
pub(crate) fn square_scene(
    w: usize,
    h: usize,
    x0: usize,
    y0: usize,
    x1: usize,
    y1: usize,
) -> Scene {
    let inside = |x: usize, y: usize| (x0..x1).contains(&x) && (y0..y1).contains(&y);
    let panoptic: Vec<i32> = (0..w * h)
        .map(|i| if inside(i % w, i / w) { 1 } else { 2 })
        .collect();
    let image: Vec<u8> = panoptic
        .iter()
        .flat_map(|&id| {
            if id == 1 {
                [40, 40, 40]
            } else {
                [128, 128, 128]
            }
        })
        .collect();
    Scene {
        width_px: w,
        height_px: h,
        image,
        depth: vec![0.5; w * h],
        panoptic,
        segments: vec![
            Segment {
                id: 1,
                is_thing: true,
                category: 1,
                score: 1.0,
            },
            Segment {
                id: 2,
                is_thing: false,
                category: 187,
                score: 1.0,
            },
        ],
        meta: serde_json::json!({}),
    }
}
