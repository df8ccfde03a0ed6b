//! The values a plan's parameters and meta hold: the choices of the planner (drawing order,
//! colour space, palette weights, cell order, stroke method), the rules of their ranges that belong to one
//! value (palette size, pen width, overdraw cap), the defaults of the depth frames, and the
//! summaries fitting, refinement and the overdraw cap record in the plan.
//!
//! A leaf of the crate: it imports only [`crate::error`] and `named`, so that
//! [`crate::plan`] and every algorithm that implements one of these choices can import it.
//! The algorithms re-export what they implement (`orders::Order`, `cell_order::CellOrder`,
//! `strokes::StrokeMethod`, `overdraw::OverdrawCap`, …).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::CoreError;

/// A drawing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Order {
    /// Algorithm 2: things by weight, then stuff; inside each, depth frames far → near.
    #[default]
    Layered,
    /// The first L depth layers of every thing, then the details of each, then stuff.
    Interleaved,
    /// Uniformly random (seeded).
    Random,
    /// By seed row, then column: what a printer does.
    Scanline,
    /// Hertzmann's layers by stroke extent: the longest third first, then the middle, then the
    /// shortest (detail), each layer in random order as Hertzmann paints a layer.
    CoarseToFine,
}

impl Order {
    /// Every order, for help texts and comparisons.
    pub const ALL: [Order; 5] = [
        Order::Layered,
        Order::Interleaved,
        Order::Random,
        Order::Scanline,
        Order::CoarseToFine,
    ];

    /// The order's name as the CLI and the plan spell it.
    pub fn name(self) -> &'static str {
        match self {
            Order::Layered => "layered",
            Order::Interleaved => "interleaved",
            Order::Random => "random",
            Order::Scanline => "scanline",
            Order::CoarseToFine => "coarse-to-fine",
        }
    }
}

crate::named::named_enum!(Order, "order");

/// The space in which colours are clustered and snapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColorSpace {
    #[default]
    Rgb,
    Lab,
}

impl ColorSpace {
    /// Every colour space, for help texts and the bindings.
    pub const ALL: [ColorSpace; 2] = [ColorSpace::Rgb, ColorSpace::Lab];

    /// The colour space's name as the CLI and the plan spell it.
    pub fn name(self) -> &'static str {
        match self {
            ColorSpace::Rgb => "rgb",
            ColorSpace::Lab => "lab",
        }
    }
}

crate::named::named_enum!(ColorSpace, "colour space");

/// What the palette's k-means (and its refits, and the choice of pens) weighs each pixel by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum PaletteWeights {
    /// The paper's plain k-means: every pixel weighs the same.
    Plain,
    /// The subject first: the things' pixels weigh more, the more so where they are colourful
    /// or on an edge ([`crate::importance`]).
    #[default]
    Subject,
}

impl PaletteWeights {
    /// Both, for help texts and the bindings.
    pub const ALL: [PaletteWeights; 2] = [PaletteWeights::Plain, PaletteWeights::Subject];

    /// The name as the CLI and the plan spell it.
    pub fn name(self) -> &'static str {
        match self {
            PaletteWeights::Plain => "plain",
            PaletteWeights::Subject => "subject",
        }
    }

    /// What a plan that records no palette weights was planned with (plans of plain k-means
    /// leave the key out).
    pub fn unrecorded() -> Self {
        PaletteWeights::Plain
    }

    /// `true` for [`PaletteWeights::Plain`] (serde's `skip_serializing_if`).
    pub fn is_plain(&self) -> bool {
        *self == PaletteWeights::Plain
    }
}

crate::named::named_enum!(PaletteWeights, "palette weights");

/// Most colours a palette may have (k).
pub const MAX_COLORS: usize = 256;

/// The rule on the palette size k: 1..=[`MAX_COLORS`].
pub fn check_palette_size(k: usize) -> crate::Result<()> {
    if (1..=MAX_COLORS).contains(&k) {
        Ok(())
    } else {
        Err(CoreError::param(
            "k",
            format!("must be in 1..={MAX_COLORS}, got {k}"),
        ))
    }
}

/// Default number of depth bins. Ten equal-width bins (numpy.histogram's default, which the
/// paper's Python pipeline most plausibly used) give a mid-size thing of a portrait 4–8
/// frames: few enough that each frame holds enough seeds to read as a silhouette "layer",
/// many enough that attention visibly moves from the outline inwards.
pub const DEFAULT_DEPTH_BINS: usize = 10;

/// Default grid (the paper's 5×5).
pub const DEFAULT_GRID: usize = 5;

/// How the strokes of one grid cell of a frame are ordered.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum CellOrder {
    /// The paper's rule: by seed pixel (row, column).
    Raster,
    /// A tour: nearest neighbour + 2-opt on stroke end points, strokes possibly reversed.
    #[default]
    Tour,
}

impl CellOrder {
    /// Both, for help texts.
    pub const ALL: [CellOrder; 2] = [CellOrder::Raster, CellOrder::Tour];

    /// The name as the CLI and the plan spell it.
    pub fn name(self) -> &'static str {
        match self {
            CellOrder::Raster => "raster",
            CellOrder::Tour => "tour",
        }
    }

    /// What a plan that records no cell order is drawn with (raster plans leave the key out).
    pub fn unrecorded() -> Self {
        CellOrder::Raster
    }

    /// `true` for [`CellOrder::Raster`] (serde's `skip_serializing_if`).
    pub fn is_raster(&self) -> bool {
        *self == CellOrder::Raster
    }
}

impl fmt::Display for CellOrder {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for CellOrder {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        CellOrder::ALL
            .into_iter()
            .find(|o| o.name() == s)
            .ok_or_else(|| format!("unknown cell order '{s}' (expected raster or tour)"))
    }
}

/// How the stroke of each seed is made.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StrokeMethod {
    /// The paper's strokes: colour sampled at the seed, grown once, always kept.
    Plain,
    /// Strokes that earn their place: colour from the reference under the whole footprint,
    /// the best of a few variants by painting error, moved within the seed's superpixel when
    /// none lowers the error, then refined ([`crate::variants`], [`crate::alternatives`],
    /// [`crate::refine`]).
    #[default]
    Fitted,
}

impl StrokeMethod {
    /// Every method, for help texts.
    pub const ALL: [StrokeMethod; 2] = [StrokeMethod::Plain, StrokeMethod::Fitted];

    /// The method's name as the CLI and the plan spell it.
    pub fn name(self) -> &'static str {
        match self {
            StrokeMethod::Plain => "plain",
            StrokeMethod::Fitted => "fitted",
        }
    }

    /// What a plan that records no stroke method is drawn with (plans of plain strokes leave
    /// the key out).
    pub fn unrecorded() -> Self {
        StrokeMethod::Plain
    }

    /// `true` for [`StrokeMethod::Plain`] (serde's `skip_serializing_if`).
    pub fn is_plain(&self) -> bool {
        *self == StrokeMethod::Plain
    }
}

crate::named::named_enum!(StrokeMethod, "stroke method");

/// One pen of a plan: a palette colour at one width; for a plan drawn with the user's pens
/// (`PlanParams::pens`), also the pen's name, colour and tip width.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Pen {
    /// Index into the plan's palette.
    pub color: usize,
    pub width_px: f32,
    /// The pen's name in the pen file (plans drawn with the user's pens).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The pen's colour (the palette colour it is).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rgb: Option<[u8; 3]>,
    /// The pen's tip width on paper, mm (`width_px` is it at the plan's scale).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub width_mm: Option<f64>,
}

/// The paper a plan drawn with the user's pens is planned for when none is given, mm: the
/// cell's canvas (160 × 200 mm, the paper's sheet).
pub const DEFAULT_PAPER_MM: [f64; 2] = [160.0, 200.0];

/// The largest paper side accepted (mm): 10 m.
pub const MAX_PAPER_MM: f64 = 10_000.0;

/// A paper size in mm, checked: both sides finite, positive and at most [`MAX_PAPER_MM`].
pub fn check_paper_mm(width_mm: f64, height_mm: f64) -> crate::Result<(f64, f64)> {
    let ok = |v: f64| v.is_finite() && v > 0.0 && v <= MAX_PAPER_MM;
    if ok(width_mm) && ok(height_mm) {
        Ok((width_mm, height_mm))
    } else {
        Err(CoreError::param(
            "size",
            format!(
                "{width_mm}x{height_mm} mm is not a paper size (each side 0 to {MAX_PAPER_MM} mm)"
            ),
        ))
    }
}

/// A pen width must be a positive, finite number of px.
pub(crate) fn positive_width(width_px: f32) -> bool {
    width_px.is_finite() && width_px > 0.0
}

/// Most strokes a plan may have (refinement tells strokes apart by 24 bits).
pub const MAX_PLAN_STROKES: usize = (1 << 24) - 1;

/// Most passes a cap may allow (beyond it a cap means nothing on any paper).
pub const MAX_OVERDRAW_CAP: u32 = 1000;

/// What [`crate::overdraw::cap_overdraw`] did, as recorded in the plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct OverdrawCap {
    /// The cap: no pixel has more passes.
    pub max_passes: u32,
    /// Strokes kept shorter than planned.
    pub shortened: usize,
    /// Strokes left out (their longest stretch under the cap was too short).
    pub dropped: usize,
}

/// What the fitted first painting did, for the plan's meta.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FirstPaintSummary {
    /// Strokes that moved to another pixel of their superpixel (no variant at the seed lowered
    /// the error).
    pub moved: usize,
    /// Strokes for which no variant anywhere in their superpixel lowered the error, drawn where
    /// they change nothing (a dot over its own colour).
    pub unchanging: usize,
    /// Strokes drawn although they raise the error: none of the above was possible (the least
    /// harmful variant is drawn so that N stays exact).
    pub raising: usize,
}

/// What refinement did, for the plan's meta.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RefineSummary {
    /// Passes completed.
    pub passes: usize,
    /// Strokes changed (each change lowered the error): recoloured, reshaped at their seed,
    /// or replaced from another pixel of their superpixel.
    pub recoloured: usize,
    pub reshaped: usize,
    pub replaced: usize,
    /// `true` when the wall-time cap ended refinement before its passes (the plan then
    /// depends on the machine's speed).
    pub stopped_by_time: bool,
    /// Times the palette moved to where its colours show (each lowering the error).
    pub palette_refits: usize,
    /// Error of the painting before and after refinement: Σ |painting − photo| over pixels
    /// and channels (the MAE times 3 × pixels; integers, so that a plan file keeps them exactly).
    pub error_before: u64,
    pub error_after: u64,
}
