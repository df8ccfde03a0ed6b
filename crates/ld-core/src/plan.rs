//! The plan (DESIGN.md contract 2, version 1): the ordered strokes and what produced them.

use serde::{Deserialize, Serialize};

use crate::cell_order::CellOrder;
use crate::orders::Order;
use crate::palette::ColorSpace;

/// Version of contract 2 this crate writes and reads.
pub const PLAN_VERSION: u32 = 1;

/// One stroke of a plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stroke {
    /// Position in drawing order (0-based).
    pub index: usize,
    /// Polyline in canvas pixels, [x, y] with y down.
    pub points: Vec<[f32; 2]>,
    pub width_px: f32,
    /// Index into the plan's palette.
    pub color: usize,
    /// The palette colour itself, for readers that do not want to look it up.
    pub rgb: [u8; 3],
    /// Segment id of the prediction the stroke's seed belongs to.
    pub segment: i32,
    /// Layered-depth frame index (global, in the layered order).
    pub frame: usize,
    /// Depth-histogram bin of the seed (0 = farthest).
    pub depth_bin: usize,
}

impl Stroke {
    /// Length of the polyline in pixels.
    pub fn length_px(&self) -> f32 {
        self.points
            .windows(2)
            .map(|w| ((w[1][0] - w[0][0]).powi(2) + (w[1][1] - w[0][1]).powi(2)).sqrt())
            .sum()
    }
}

/// Every parameter of the planner, recorded in the plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PlanParams {
    /// Number of strokes N.
    pub n: usize,
    /// Palette size k; `None` keeps each stroke's sampled colour.
    pub k: Option<usize>,
    pub seed: u64,
    pub order: Order,
    /// Space for k-means and colour snapping.
    pub color_space: ColorSpace,
    pub width_px: f32,
    pub min_length_px: f32,
    pub max_length_px: f32,
    /// Curvature filter f_c in [0, 1]: 1 follows the field freely, smaller values smooth turns.
    pub curvature: f32,
    /// Blur of the reference image strokes sample colour from.
    pub blur_sigma_px: f32,
    /// Blur of the luminance whose gradient directs strokes.
    pub gradient_sigma_px: f32,
    pub slic_compactness: f32,
    pub slic_iterations: usize,
    pub depth_bins: usize,
    /// Grid cells per side for ordering inside a frame.
    pub grid: usize,
    /// For the `interleaved` order: depth layers of every thing drawn before any detail.
    pub interleave_layers: usize,
    /// Draw each depth frame colour by colour (far fewer pen changes; frames unchanged).
    pub group_colors: bool,
    /// Order inside a grid cell of a frame (layered and interleaved orders): a tour (default)
    /// or the paper's raster. Left out of the plan when raster, so that raster plans are byte
    /// for byte what they were before the option; a plan without it was drawn raster.
    #[serde(
        default = "CellOrder::unrecorded",
        skip_serializing_if = "CellOrder::is_raster"
    )]
    pub cell_order: CellOrder,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            n: 2000,
            k: None,
            seed: 0,
            order: Order::Layered,
            color_space: ColorSpace::Rgb,
            width_px: 6.0,
            min_length_px: 8.0,
            max_length_px: 64.0,
            curvature: 1.0,
            blur_sigma_px: 2.0,
            gradient_sigma_px: 3.0,
            slic_compactness: 10.0,
            slic_iterations: 10,
            depth_bins: crate::frames::DEFAULT_DEPTH_BINS,
            grid: crate::frames::DEFAULT_GRID,
            interleave_layers: 2,
            group_colors: false,
            cell_order: CellOrder::default(),
        }
    }
}

/// Canvas size in pixels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct CanvasSize {
    pub width_px: usize,
    pub height_px: usize,
}

/// The plan's `/plan/meta` message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanMeta {
    pub version: u32,
    pub canvas: CanvasSize,
    /// Palette colours (RGB); strokes index into it.
    pub palette: Vec<[u8; 3]>,
    pub n: usize,
    pub k: Option<usize>,
    pub seed: u64,
    pub order: Order,
    pub parameters: PlanParams,
    /// Where the scene came from: its `meta_json` and summary figures.
    pub scene: serde_json::Value,
    /// The predictions in painting order with their seed and frame counts.
    pub predictions: Vec<PredictionSummary>,
}

/// What the plan records of each prediction.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PredictionSummary {
    pub segment: i32,
    pub is_thing: bool,
    pub category: i32,
    pub score: f32,
    pub area_px: usize,
    pub median_depth: f32,
    pub seeds: usize,
    pub frames: usize,
}

/// A plan: meta plus strokes in drawing order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub meta: PlanMeta,
    pub strokes: Vec<Stroke>,
}

impl Plan {
    /// Checks the invariants of contract 2 (used after reading a plan from a file).
    pub fn check(&self) -> Result<(), String> {
        if self.meta.version != PLAN_VERSION {
            return Err(format!(
                "version {} is not supported (expected {PLAN_VERSION})",
                self.meta.version
            ));
        }
        let (w, h) = (
            self.meta.canvas.width_px as f32,
            self.meta.canvas.height_px as f32,
        );
        for (i, s) in self.strokes.iter().enumerate() {
            if s.index != i {
                return Err(format!("stroke {i} has index {}", s.index));
            }
            if s.points.is_empty() {
                return Err(format!("stroke {i} has no points"));
            }
            if s.color >= self.meta.palette.len() {
                return Err(format!(
                    "stroke {i} uses colour {} of a {}-colour palette",
                    s.color,
                    self.meta.palette.len()
                ));
            }
            if !(s.width_px.is_finite() && s.width_px > 0.0) {
                return Err(format!("stroke {i} has width {}", s.width_px));
            }
            if let Some(p) = s.points.iter().find(|p| {
                !(p[0].is_finite()
                    && p[1].is_finite()
                    && (0.0..=w).contains(&p[0])
                    && (0.0..=h).contains(&p[1]))
            }) {
                return Err(format!(
                    "stroke {i} has point {p:?} outside the {w}x{h} canvas"
                ));
            }
        }
        Ok(())
    }
}
