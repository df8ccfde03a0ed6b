//! The plan (contract 2, version 1; see ARCHITECTURE.md): the ordered strokes and what
//! produced them, the planner's parameters with their ranges, and a plan's pens (one per
//! palette colour and width, [`Plan::pens`]) with the rules they follow.
//!
//! Data only, over the leaves [`crate::error`] and [`crate::params`]: every algorithm of the
//! crate imports [`Stroke`] from here, so nothing here imports an algorithm back.

use serde::{Deserialize, Serialize};

use crate::error::CoreError;
use crate::params::{
    CellOrder, ColorSpace, DEFAULT_DEPTH_BINS, DEFAULT_GRID, DEFAULT_PAPER_MM, FirstPaintSummary,
    MAX_OVERDRAW_CAP, MAX_PLAN_STROKES, Order, OverdrawCap, PaletteWeights, Pen, RefineSummary,
    StrokeMethod, check_palette_size, check_paper_mm, positive_width,
};
use crate::pen_file::{PenFile, WHITE_PAPER};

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

#[cfg(test)]
impl Stroke {
    /// A stroke for tests: index 0, palette colour 0 (`rgb`), segment 1, frame and bin 0.
    pub(crate) fn for_tests(points: Vec<[f32; 2]>, width_px: f32, rgb: [u8; 3]) -> Self {
        Self {
            index: 0,
            points,
            width_px,
            color: 0,
            rgb,
            segment: 1,
            frame: 0,
            depth_bin: 0,
        }
    }
}

/// Every parameter of the planner, recorded in the plan.
///
/// Deserialising fills the fields not given from [`PlanParams::default`] and refuses unknown
/// fields, so a misspelt parameter (in a plan file, or a keyword of the Python `plan()`) is
/// an error rather than a silently ignored value. Ranges are checked by [`PlanParams::validate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlanParams {
    /// Number of strokes N.
    pub n: usize,
    /// Palette size k; `None` keeps each stroke's sampled colour. With `pens`: at most k of
    /// the pens (`None`: all of them).
    pub k: Option<usize>,
    pub seed: u64,
    pub order: Order,
    /// Space for k-means and colour snapping.
    pub color_space: ColorSpace,
    /// What the palette's k-means, its refits and the pen choice weigh each pixel by: the
    /// subject first (default) or the paper's `plain` k-means. Left out of the plan when
    /// plain: a plan without it was planned plain.
    #[serde(
        default = "PaletteWeights::unrecorded",
        skip_serializing_if = "PaletteWeights::is_plain"
    )]
    pub palette_weights: PaletteWeights,
    /// Stroke width in px: the one pen's, or the finest of a pen set (`widths_px`).
    pub width_px: f32,
    /// A pen set, broad to fine (two widths or more, the finest `width_px`; set it with
    /// [`crate::pens::set_pen_widths`]): the broad pens block in the first strokes of each
    /// prediction, the fine ones draw its detail. Absent for one pen: a one-pen plan records
    /// no pen set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub widths_px: Option<Vec<f32>>,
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
    /// or the paper's raster. Left out of the plan when raster: a plan without it is drawn
    /// raster.
    #[serde(
        default = "CellOrder::unrecorded",
        skip_serializing_if = "CellOrder::is_raster"
    )]
    pub cell_order: CellOrder,
    /// How each seed's stroke is made: `fitted` (default) or the paper's `plain`. Left out of
    /// the plan when plain: a plan without it is drawn plain.
    #[serde(
        default = "StrokeMethod::unrecorded",
        skip_serializing_if = "StrokeMethod::is_plain"
    )]
    pub stroke_method: StrokeMethod,
    /// Refinement passes over the painted strokes (fitted strokes only; 0 = none), at most
    /// [`MAX_REFINE_PASSES`]. The deterministic bound of refinement: the same seed gives the
    /// same plan. Left out of the plan at its default.
    #[serde(
        default = "default_refine_passes",
        skip_serializing_if = "is_default_refine_passes"
    )]
    pub refine_passes: usize,
    /// Wall-time cap of refinement in seconds (> 0), a safety net only: the default passes end
    /// far sooner on a 512² scene, and a plan cut short by it depends on the machine's speed.
    /// Left out of the plan at its default.
    #[serde(
        default = "default_refine_seconds",
        skip_serializing_if = "is_default_refine_seconds"
    )]
    pub refine_seconds: f32,
    /// Most passes of the pen over any point of the paper (1–[`MAX_OVERDRAW_CAP`]), so that
    /// it does not tear: strokes that would pass more often are shortened or dropped
    /// ([`crate::overdraw::cap_overdraw`]). `None` (the default, left out of the plan): no cap.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_overdraw: Option<u32>,
    /// The pens the user owns and the paper's colour ([`PenFile`]): the palette is at most k
    /// of them chosen for the photo ([`crate::pen_choice`]), every stroke has its pen's
    /// colour and width (the pens set `width_px` and `widths_px`: a pen's `width_mm` at the
    /// plan's scale, `paper_mm`), and the painting is on the paper's colour. Absent (left
    /// out of the plan): k-means colours, widths in px, white paper.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pens: Option<PenFile>,
    /// The paper the image is fitted inside (uniform scale, centred, as `ld-cli export` and
    /// the cell's canvas fit it), mm; with `pens` only, [`DEFAULT_PAPER_MM`] when absent.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub paper_mm: Option<[f64; 2]>,
}

impl Default for PlanParams {
    fn default() -> Self {
        Self {
            n: 2000,
            k: None,
            seed: 0,
            order: Order::Layered,
            color_space: ColorSpace::Rgb,
            palette_weights: PaletteWeights::default(),
            width_px: 6.0,
            widths_px: None,
            min_length_px: 8.0,
            max_length_px: 64.0,
            curvature: 1.0,
            blur_sigma_px: 2.0,
            gradient_sigma_px: 3.0,
            slic_compactness: 10.0,
            slic_iterations: 10,
            depth_bins: DEFAULT_DEPTH_BINS,
            grid: DEFAULT_GRID,
            interleave_layers: 2,
            group_colors: false,
            cell_order: CellOrder::default(),
            stroke_method: StrokeMethod::Fitted,
            refine_passes: default_refine_passes(),
            refine_seconds: default_refine_seconds(),
            max_overdraw: None,
            pens: None,
            paper_mm: None,
        }
    }
}

/// Refinement passes and its wall-time cap (seconds) by default.
const DEFAULT_REFINE_PASSES: usize = 1;
const DEFAULT_REFINE_SECONDS: f32 = 30.0;
/// Most refinement passes accepted.
pub const MAX_REFINE_PASSES: usize = 100;

fn default_refine_passes() -> usize {
    DEFAULT_REFINE_PASSES
}

fn default_refine_seconds() -> f32 {
    DEFAULT_REFINE_SECONDS
}

fn is_default_refine_passes(passes: &usize) -> bool {
    *passes == DEFAULT_REFINE_PASSES
}

fn is_default_refine_seconds(seconds: &f32) -> bool {
    *seconds == DEFAULT_REFINE_SECONDS
}

/// Largest blur sigmas and SLIC compactness accepted.
const MAX_SIGMA: f32 = 1000.0;
/// Most depth bins, grid cells per side and SLIC iterations accepted.
const MAX_DEPTH_BINS: usize = 1000;
const MAX_GRID: usize = 100;
const MAX_SLIC_ITERATIONS: usize = 100;

impl PlanParams {
    /// Checks every range rule of the parameters that does not depend on the scene; the
    /// error names the first parameter out of its range.
    pub fn validate(&self) -> crate::Result<()> {
        self.check(None)
    }

    /// [`validate`](Self::validate) plus the rules that depend on the scene: N strokes need
    /// at least N pixels.
    pub fn validate_for(&self, pixel_count: usize) -> crate::Result<()> {
        self.check(Some(pixel_count))
    }

    fn check(&self, pixel_count: Option<usize>) -> crate::Result<()> {
        if self.n == 0 {
            return Err(CoreError::param("n", "must be at least 1"));
        }
        if self.n > MAX_PLAN_STROKES {
            return Err(CoreError::param(
                "n",
                format!("must be at most {MAX_PLAN_STROKES}, got {}", self.n),
            ));
        }
        if let Some(pixels) = pixel_count.filter(|&p| self.n > p) {
            return Err(CoreError::param(
                "n",
                format!(
                    "{} is more strokes than the image has pixels ({pixels})",
                    self.n
                ),
            ));
        }
        if let Some(k) = self.k {
            check_palette_size(k)?;
        }
        let positive = |name: &'static str, v: f32| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(CoreError::param(
                    name,
                    format!("must be a positive number, got {v}"),
                ))
            }
        };
        positive("width_px", self.width_px)?;
        check_pen_widths(self)?;
        positive("max_length_px", self.max_length_px)?;
        if !(self.min_length_px.is_finite()
            && self.min_length_px >= 0.0
            && self.min_length_px <= self.max_length_px)
        {
            return Err(CoreError::param(
                "min_length_px",
                format!("must be in [0, max_length_px], got {}", self.min_length_px),
            ));
        }
        if !(0.0..=1.0).contains(&self.curvature) {
            return Err(CoreError::param(
                "curvature",
                format!("must be in [0, 1], got {}", self.curvature),
            ));
        }
        for (name, v) in [
            ("blur_sigma_px", self.blur_sigma_px),
            ("gradient_sigma_px", self.gradient_sigma_px),
            ("slic_compactness", self.slic_compactness),
        ] {
            if !(v.is_finite() && (0.0..=MAX_SIGMA).contains(&v)) {
                return Err(CoreError::param(
                    name,
                    format!("must be in [0, {MAX_SIGMA}], got {v}"),
                ));
            }
        }
        if !(1..=MAX_DEPTH_BINS).contains(&self.depth_bins) {
            return Err(CoreError::param(
                "depth_bins",
                format!("must be in 1..={MAX_DEPTH_BINS}, got {}", self.depth_bins),
            ));
        }
        if !(1..=MAX_GRID).contains(&self.grid) {
            return Err(CoreError::param(
                "grid",
                format!("must be in 1..={MAX_GRID}, got {}", self.grid),
            ));
        }
        if !(self.refine_seconds.is_finite() && self.refine_seconds > 0.0) {
            return Err(CoreError::param(
                "refine_seconds",
                format!(
                    "must be a positive number of seconds, got {}",
                    self.refine_seconds
                ),
            ));
        }
        if self.refine_passes > MAX_REFINE_PASSES {
            return Err(CoreError::param(
                "refine_passes",
                format!(
                    "must be at most {MAX_REFINE_PASSES}, got {}",
                    self.refine_passes
                ),
            ));
        }
        if let Some(cap) = self.max_overdraw
            && !(1..=MAX_OVERDRAW_CAP).contains(&cap)
        {
            return Err(CoreError::param(
                "max_overdraw",
                format!("must be in 1..={MAX_OVERDRAW_CAP} passes, got {cap}"),
            ));
        }
        self.check_pens()?;
        if self.slic_iterations > MAX_SLIC_ITERATIONS {
            return Err(CoreError::param(
                "slic_iterations",
                format!(
                    "must be at most {MAX_SLIC_ITERATIONS}, got {}",
                    self.slic_iterations
                ),
            ));
        }
        Ok(())
    }
}

impl PlanParams {
    /// The rules of `pens` ([`PenFile::check`]) and `paper_mm` (a paper size, with pens only).
    fn check_pens(&self) -> crate::Result<()> {
        if let Some(pens) = &self.pens {
            pens.check()
                .map_err(|reason| CoreError::param("pens", reason))?;
        }
        match (self.paper_mm, &self.pens) {
            (Some(_), None) => Err(CoreError::param(
                "paper_mm",
                "sets the scale of the pens' widths: give pens too",
            )),
            (Some([w, h]), Some(_)) => check_paper_mm(w, h).map(|_| ()).map_err(|e| match e {
                CoreError::InvalidParameter { reason, .. } => CoreError::param("paper_mm", reason),
                other => other,
            }),
            _ => Ok(()),
        }
    }

    /// The paper the pens' widths are scaled to, mm ([`DEFAULT_PAPER_MM`] when not given).
    pub fn paper_size_mm(&self) -> [f64; 2] {
        self.paper_mm.unwrap_or(DEFAULT_PAPER_MM)
    }

    /// The paper's colour: the pen file's, white without pens.
    pub fn paper_rgb(&self) -> [u8; 3] {
        self.pens.as_ref().map_or(WHITE_PAPER, PenFile::paper_rgb)
    }
}

/// The rules of `widths_px` once set (see [`crate::pens::set_pen_widths`]): at least two widths, each a
/// positive number, strictly broad to fine, the finest equal to `width_px`.
fn check_pen_widths(params: &PlanParams) -> crate::Result<()> {
    let Some(widths) = &params.widths_px else {
        return Ok(());
    };
    let bad = |reason: String| Err(CoreError::param("widths_px", reason));
    if widths.len() < 2 {
        return bad(format!(
            "lists two widths or more (one width is width_px), got {widths:?}"
        ));
    }
    if !widths.iter().all(|w| positive_width(*w)) {
        return bad(format!("takes positive widths only, got {widths:?}"));
    }
    if widths.windows(2).any(|w| w[0] <= w[1]) {
        return bad(format!("must run from broad to fine, got {widths:?}"));
    }
    if widths[widths.len() - 1] != params.width_px {
        return bad(format!(
            "its finest width must be width_px ({}), got {widths:?}",
            params.width_px
        ));
    }
    Ok(())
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
    /// Where the scene came from: its `meta_json` (without the clock readings of
    /// [`crate::wall_clock`], so the same scene gives the same plan) and summary figures.
    pub scene: serde_json::Value,
    /// The predictions in painting order with their seed and frame counts.
    pub predictions: Vec<PredictionSummary>,
    /// The pens of a plan of several widths or drawn with the user's pens, one per (palette
    /// colour, width) its strokes use, broad widths first, then by colour; the user's pens
    /// with their name, colour and `width_mm`. Absent for one width without pens, where the
    /// pens are the palette colours ([`Plan::pens`] gives them either way).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub pens: Vec<Pen>,
    /// What fitting and refinement did (fitted strokes only; absent in plans of plain strokes).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fit: Option<FitSummary>,
    /// What the overdraw cap did (absent without `max_overdraw`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overdraw_cap: Option<OverdrawCap>,
}

/// What fitting did to a plan's strokes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FitSummary {
    pub first_paint: FirstPaintSummary,
    /// Absent when refinement is off.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refine: Option<RefineSummary>,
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
        self.check_pens()
    }
}

impl Plan {
    /// The paper's colour (the pen file's; white for a plan drawn without the user's pens).
    pub fn paper_rgb(&self) -> [u8; 3] {
        self.meta.parameters.paper_rgb()
    }

    /// The plan's pens: `meta.pens` when it lists them (plans of several widths and plans
    /// drawn with the user's pens), else one pen per palette colour at the strokes' width.
    pub fn pens(&self) -> Vec<Pen> {
        if !self.meta.pens.is_empty() {
            return self.meta.pens.clone();
        }
        let width_px = self
            .strokes
            .first()
            .map_or(self.meta.parameters.width_px, |s| s.width_px);
        (0..self.meta.palette.len())
            .map(|color| Pen {
                color,
                width_px,
                ..Pen::default()
            })
            .collect()
    }

    /// Each stroke's pen, an index into [`Plan::pens`] (its palette colour in a one-width
    /// plan): what plotter layers, pen changes and rack slots are keyed by.
    pub fn pen_indices(&self) -> Vec<usize> {
        if self.meta.pens.is_empty() {
            return self.strokes.iter().map(|s| s.color).collect();
        }
        self.strokes
            .iter()
            .map(|s| {
                self.meta
                    .pens
                    .iter()
                    .position(|p| p.color == s.color && p.width_px == s.width_px)
                    .unwrap_or(usize::MAX)
            })
            .collect()
    }

    /// Checks `meta.pens` (when listed) against the palette and the strokes: each pen's colour
    /// is in the palette, no pen is listed twice, and every stroke's (colour, width) is a pen.
    pub(crate) fn check_pens(&self) -> Result<(), String> {
        let pens = &self.meta.pens;
        if pens.is_empty() {
            return Ok(());
        }
        for (i, p) in pens.iter().enumerate() {
            if p.color >= self.meta.palette.len() || !positive_width(p.width_px) {
                return Err(format!(
                    "pen {i} (colour {}, width {}) is not a palette colour at a positive width",
                    p.color, p.width_px
                ));
            }
            if pens[..i]
                .iter()
                .any(|q| q.color == p.color && q.width_px == p.width_px)
            {
                return Err(format!("pen {i} is listed twice"));
            }
        }
        let indices = self.pen_indices();
        if let Some(i) = indices.iter().position(|&p| p == usize::MAX) {
            let s = &self.strokes[i];
            return Err(format!(
                "stroke {i} (colour {}, width {}) uses no pen of meta.pens",
                s.color, s.width_px
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn with(change: impl FnOnce(&mut PlanParams)) -> PlanParams {
        let mut p = PlanParams::default();
        change(&mut p);
        p
    }

    #[test]
    fn the_defaults_are_valid_and_each_range_names_its_parameter() {
        PlanParams::default().validate().unwrap();
        let cases: Vec<(PlanParams, &str)> = vec![
            (with(|p| p.n = 0), "n"),
            (with(|p| p.k = Some(0)), "k"),
            (with(|p| p.k = Some(257)), "k"),
            (with(|p| p.width_px = f32::NAN), "width_px"),
            (with(|p| p.max_length_px = 0.0), "max_length_px"),
            (with(|p| p.min_length_px = 65.0), "min_length_px"),
            (with(|p| p.curvature = -0.1), "curvature"),
            (with(|p| p.blur_sigma_px = 1000.5), "blur_sigma_px"),
            (with(|p| p.gradient_sigma_px = -1.0), "gradient_sigma_px"),
            (
                with(|p| p.slic_compactness = f32::INFINITY),
                "slic_compactness",
            ),
            (with(|p| p.depth_bins = 1001), "depth_bins"),
            (with(|p| p.grid = 0), "grid"),
            (with(|p| p.grid = 101), "grid"),
            (with(|p| p.slic_iterations = 101), "slic_iterations"),
        ];
        for (p, name) in cases {
            match p.validate() {
                Err(CoreError::InvalidParameter { name: got, .. }) => assert_eq!(got, name),
                other => panic!("{name}: expected an invalid parameter, got {other:?}"),
            }
        }
        // The edges of each range are inside it.
        with(|p| {
            p.k = Some(256);
            p.curvature = 0.0;
            p.min_length_px = p.max_length_px;
            p.blur_sigma_px = 1000.0;
            p.depth_bins = 1000;
            p.grid = 100;
            p.slic_iterations = 100;
        })
        .validate()
        .unwrap();
    }

    #[test]
    fn n_is_checked_against_the_scene_only_when_it_is_known() {
        let p = with(|p| p.n = 101);
        p.validate().unwrap();
        p.validate_for(101).unwrap();
        let msg = p.validate_for(100).unwrap_err().to_string();
        assert!(
            msg.contains("more strokes than the image has pixels"),
            "{msg}"
        );
    }

    #[test]
    fn deserialising_fills_defaults_and_refuses_unknown_fields() {
        let p: PlanParams =
            serde_json::from_str(r#"{"n": 50, "order": "coarse-to-fine", "color_space": "lab"}"#)
                .unwrap();
        // A field not given takes its default, but a missing cell order reads as the raster,
        // a missing stroke method as the plain strokes and missing palette weights as plain
        // k-means: what a plan that records none of them is drawn with.
        assert_eq!(
            p,
            with(|p| {
                p.n = 50;
                p.order = Order::CoarseToFine;
                p.color_space = ColorSpace::Lab;
                p.palette_weights = PaletteWeights::Plain;
                p.cell_order = CellOrder::Raster;
                p.stroke_method = StrokeMethod::Plain;
            })
        );
        let unknown = serde_json::from_str::<PlanParams>(r#"{"colour": 3}"#).unwrap_err();
        assert!(
            unknown.to_string().contains("unknown field `colour`"),
            "{unknown}"
        );
        let bad = serde_json::from_str::<PlanParams>(r#"{"order": "spiral"}"#).unwrap_err();
        assert!(bad.to_string().contains("unknown order 'spiral'"), "{bad}");
        // What a plan records reads back as the same parameters.
        let p = with(|p| p.k = Some(7));
        let back: PlanParams = serde_json::from_value(serde_json::to_value(&p).unwrap()).unwrap();
        assert_eq!(back, p);
    }
}
