//! Coverage: how much of the picture a plan's strokes leave bare at their pen widths, and a
//! stroke count chosen to cover it ([`plan_scene_auto`], `-n auto`).
//!
//! A pixel *needs ink* when its photo colour is nearer (in the plan's colour space) to one of
//! the plan's colours than to the paper's — where the photo is the paper's colour, or nearer
//! to it than to any pen, the paper itself paints it best. For a plan of free colours (no
//! palette, thousands of colours) a pixel needs ink when its photo colour is not the paper's.
//! A pixel is *bare* when no stroke covers it, by the rule of the overdraw map (a stroke
//! covers a pixel where its coverage is at least one half, [`crate::overdraw`]).
//!
//! The stroke count of `-n auto` is the one whose strokes leave at most [`AUTO_BARE_SHARE`] of
//! the pixels that need ink bare: a first count from the area to cover and the stroke's
//! footprint (its width times half its longest length, plus a cap), then counts from a model
//! of how bare area falls with N (bare ≈ e^(−cN), c measured on the plans made so far), at
//! most [`AUTO_TRIES`] plans; the smallest count found that meets the target is kept.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::color::{dist2, rgb_f32, rgb_to_lab};
use crate::error::Result;
use crate::overdraw::OverdrawMap;
use crate::params::{ColorSpace, MAX_COLORS, MAX_PLAN_STROKES};
use crate::pens::pen_widths_px;
use crate::plan::{Plan, PlanParams};
use crate::planner::{Painting, Stage, plan_scene};
use crate::scene::Scene;

/// Most of the pixels that need ink `-n auto` leaves bare.
pub const AUTO_BARE_SHARE: f64 = 0.05;
/// A plan leaving more than this share of the pixels that need ink bare is worth a warning.
pub const WARN_BARE_SHARE: f64 = 0.10;
/// Most plans `-n auto` makes to find its stroke count.
pub const AUTO_TRIES: usize = 5;
/// Most strokes `-n auto` chooses.
pub const MAX_AUTO_STROKES: usize = 500_000;
/// The bare share `-n auto` aims at, a little under [`AUTO_BARE_SHARE`].
const AUTO_AIM: f64 = 0.04;

/// How much of the picture a plan covers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Coverage {
    /// Pixels that need ink.
    pub ink_px: usize,
    /// Of these, the ones no stroke covers.
    pub bare_px: usize,
    /// `bare_px / ink_px` (0 when no pixel needs ink).
    pub bare_share: f64,
}

impl Coverage {
    /// The coverage of `plan`'s strokes (`passes`: their overdraw map) over `photo`.
    pub fn of(plan: &Plan, photo: &[u8], passes: &OverdrawMap) -> Self {
        let ink = needs_ink(plan, photo);
        let ink_px = ink.iter().filter(|&&b| b).count();
        let bare_px = ink
            .iter()
            .zip(&passes.passes)
            .filter(|&(&needs, &p)| needs && p == 0)
            .count();
        Self {
            ink_px,
            bare_px,
            bare_share: if ink_px == 0 {
                0.0
            } else {
                bare_px as f64 / ink_px as f64
            },
        }
    }

    /// The coverage of a painting's plan over its scene's photo.
    pub fn of_painting(painting: &Painting, photo: &[u8]) -> Self {
        let c = painting.plan.meta.canvas;
        let passes = OverdrawMap::of_strokes(&painting.plan.strokes, c.width_px, c.height_px);
        Self::of(&painting.plan, photo, &passes)
    }
}

/// Per pixel of `photo`, whether it needs ink in `plan` (see the module doc).
pub fn needs_ink(plan: &Plan, photo: &[u8]) -> Vec<bool> {
    let paper = plan.paper_rgb();
    let palette = &plan.meta.palette;
    if palette.len() > MAX_COLORS {
        return photo.chunks_exact(3).map(|p| p != paper).collect();
    }
    let space = plan.meta.parameters.color_space;
    let at = |c: [u8; 3]| match space {
        ColorSpace::Rgb => rgb_f32(c),
        ColorSpace::Lab => rgb_to_lab(c),
    };
    let paper_at = at(paper);
    let colors: Vec<[f32; 3]> = palette.iter().map(|&c| at(c)).collect();
    let mut known: HashMap<[u8; 3], bool> = HashMap::new();
    photo
        .chunks_exact(3)
        .map(|p| {
            let c = [p[0], p[1], p[2]];
            *known.entry(c).or_insert_with(|| {
                let q = at(c);
                let to_paper = dist2(q, paper_at);
                colors.iter().any(|&k| dist2(q, k) < to_paper)
            })
        })
        .collect()
}

/// One plan `-n auto` made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AutoTry {
    pub n: usize,
    pub bare_share: f64,
}

/// What `-n auto` chose and how.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AutoCount {
    /// The stroke count chosen.
    pub n: usize,
    /// The target: at most this share of the pixels that need ink bare.
    pub target_bare_share: f64,
    /// `true` when the chosen plan meets the target (else it is the largest tried).
    pub met: bool,
    /// The plans made, in order.
    pub tries: Vec<AutoTry>,
}

/// The first stroke count of `-n auto`: the pixels to cover over a stroke's footprint (the
/// finest pen's width times half the longest stroke, plus a round cap), twice over.
fn first_count(scene: &Scene, params: &PlanParams) -> usize {
    let paper = params.paper_rgb();
    let area = scene.image.chunks_exact(3).filter(|p| *p != paper).count() as f64;
    let w = f64::from(params.width_px);
    let footprint = w * (f64::from(params.max_length_px) / 2.0 + w);
    (2.0 * area / footprint.max(1.0)).ceil() as usize
}

/// The finest width the strokes of `params` are drawn with on `scene` (the pens' at the
/// plan's scale, when drawn with the user's pens).
fn finest_width_px(scene: &Scene, params: &PlanParams) -> Result<f32> {
    let widths = match &params.pens {
        Some(file) => crate::pen_choice::drawer_at_scale(
            file,
            (scene.width_px, scene.height_px),
            params.paper_size_mm(),
        )?
        .iter()
        .map(|d| d.width_px)
        .collect(),
        None => pen_widths_px(params),
    };
    Ok(widths.into_iter().fold(f32::INFINITY, f32::min))
}

/// Plans `scene` with the stroke count that covers it (see the module doc; `params.n` is
/// ignored): the plan, its coverage and how the count was found. The counts tried close in
/// on the smallest one that meets the target from both sides: those that fail and those that
/// meet it bound the next, which the model picks inside the bounds.
pub fn plan_scene_auto(
    scene: &Scene,
    params: &PlanParams,
    progress: &mut dyn FnMut(Stage, usize, usize),
) -> Result<(Painting, Coverage, AutoCount)> {
    let most = scene
        .pixel_count()
        .clamp(1, MAX_AUTO_STROKES.min(MAX_PLAN_STROKES));
    let mut first = params.clone();
    first.width_px = finest_width_px(scene, params)?;
    let mut n = first_count(scene, &first).clamp(1, most);
    let mut tries: Vec<AutoTry> = Vec::new();
    // The smallest count that met the target, and the largest that failed it.
    let mut met: Option<(Painting, Coverage)> = None;
    let mut failed: Option<(Painting, Coverage)> = None;
    for _ in 0..AUTO_TRIES {
        let painting = plan_scene(
            scene,
            &PlanParams {
                n,
                ..params.clone()
            },
            progress,
        )?;
        let coverage = Coverage::of_painting(&painting, &scene.image);
        tries.push(AutoTry {
            n,
            bare_share: coverage.bare_share,
        });
        if coverage.bare_share <= AUTO_BARE_SHARE {
            if met.as_ref().is_none_or(|(m, _)| n < m.plan.meta.n) {
                met = Some((painting, coverage));
            }
        } else if failed.as_ref().is_none_or(|(f, _)| n > f.plan.meta.n) {
            failed = Some((painting, coverage));
        }
        // bare ≈ e^(−cN): the count that leaves AUTO_AIM bare by this plan's c.
        let bare = coverage.bare_share.max(1e-4);
        let model = ((n as f64 * AUTO_AIM.ln() / bare.ln()).ceil() as usize).clamp(1, most);
        let (lo, hi) = (
            failed.as_ref().map(|(f, _)| f.plan.meta.n),
            met.as_ref().map(|(m, _)| m.plan.meta.n),
        );
        let next = match (lo, hi) {
            (Some(l), Some(h)) if h - l > h / 20 => {
                if model > l && model < h {
                    model
                } else {
                    l + (h - l) / 2
                }
            }
            (Some(l), None) if l < most => model.max(l + l.div_ceil(10)).min(most),
            (None, Some(h)) if model < h - h / 20 => model,
            _ => break,
        };
        if tries.iter().any(|t| next.abs_diff(t.n) * 20 <= t.n) {
            break;
        }
        n = next;
    }
    let (met, (painting, coverage)) = match (met, failed) {
        (Some(m), _) => (true, m),
        (None, Some(f)) => (false, f),
        (None, None) => {
            return Err(crate::error::CoreError::param(
                "n",
                "auto: no plan was made",
            ));
        }
    };
    let chosen = AutoCount {
        n: painting.plan.meta.n,
        target_bare_share: AUTO_BARE_SHARE,
        met,
        tries,
    };
    Ok((painting, coverage, chosen))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{CanvasSize, PLAN_VERSION, PlanMeta, Stroke};

    fn plan_of(palette: Vec<[u8; 3]>, strokes: Vec<Stroke>, w: usize, h: usize) -> Plan {
        Plan {
            meta: PlanMeta {
                version: PLAN_VERSION,
                canvas: CanvasSize {
                    width_px: w,
                    height_px: h,
                },
                palette,
                n: strokes.len(),
                k: None,
                seed: 0,
                order: crate::Order::Layered,
                parameters: PlanParams::default(),
                scene: serde_json::json!({}),
                predictions: vec![],
                pens: vec![],
                fit: None,
                overdraw_cap: None,
            },
            strokes,
        }
    }

    #[test]
    fn pixels_nearer_the_paper_than_any_pen_need_no_ink_and_bare_ones_are_counted() {
        // Left half near-white (the paper paints it best), right half dark red.
        let (w, h) = (20, 10);
        let photo: Vec<u8> = (0..w * h)
            .flat_map(|i| {
                if i % w < 10 {
                    [250, 250, 248]
                } else {
                    [120, 10, 10]
                }
            })
            .collect();
        let stroke = Stroke::for_tests(vec![[12.0, 5.0], [18.0, 5.0]], 4.0, [120, 10, 10]);
        let plan = plan_of(vec![[120, 10, 10], [20, 20, 20]], vec![stroke], w, h);
        let ink = needs_ink(&plan, &photo);
        assert_eq!(ink.iter().filter(|&&b| b).count(), 100, "the red half");
        assert!(!ink[0] && ink[15]);
        let passes = OverdrawMap::of_strokes(&plan.strokes, w, h);
        let c = Coverage::of(&plan, &photo, &passes);
        let covered = passes.passes.iter().filter(|&&p| p > 0).count();
        assert_eq!(c.ink_px, 100);
        assert_eq!(c.bare_px, 100 - covered);
        assert!((c.bare_share - c.bare_px as f64 / 100.0).abs() < 1e-12);
        // A plan of free colours: every pixel that is not the paper's needs ink.
        let free: Vec<[u8; 3]> = (0..300).map(|i| [(i % 256) as u8, 0, 0]).collect();
        let ink = needs_ink(&plan_of(free, vec![], w, h), &photo);
        assert!(ink.iter().all(|&b| b));
    }
}
