//! The pen set: a plan drawn with several stroke widths, the broad pens blocking in the first
//! strokes of each prediction and the fine ones drawing its detail (as CML's painter does),
//! and the pens — one per (palette colour, width) — its strokes use, which plotter layers and
//! rack slots are keyed by ([`used_pens`]; a plan lists them with [`Plan::pens`](crate::plan::Plan::pens)).
//!
//! One width (the default, the paper's 6 px) is the paper's planner: the plan records no pen
//! list and a stroke's pen is its palette colour. A plan drawn with the user's pens
//! ([`crate::pen_file`]) takes its widths from them and lists every pen it uses by name.

use crate::error::CoreError;
use crate::palette::DrawerPen;
use crate::pen_file::PenFile;
use crate::plan::{PlanParams, Stroke};

pub use crate::params::Pen;
use crate::params::positive_width;

/// The widths of the pen set, broad to fine: `widths_px` when a set is given, else the one
/// `width_px`.
pub fn pen_widths_px(params: &PlanParams) -> Vec<f32> {
    params
        .widths_px
        .clone()
        .unwrap_or_else(|| vec![params.width_px])
}

/// Sets the pen widths of `params` from any list of widths (px): sorted broad to fine, the
/// same width given twice kept once. One width is `width_px` alone (no `widths_px`), so that
/// a one-width set gives the plan `width_px` gives, byte for byte; several set `widths_px`
/// and make `width_px` the finest. An empty list or a width that is not a positive number is
/// refused, naming `widths_px`.
pub fn set_pen_widths(params: &mut PlanParams, widths_px: &[f32]) -> crate::Result<()> {
    if widths_px.is_empty() {
        return Err(CoreError::param("widths_px", "needs at least one width"));
    }
    if let Some(bad) = widths_px.iter().find(|w| !positive_width(**w)) {
        return Err(CoreError::param(
            "widths_px",
            format!("takes positive widths only, got {bad}"),
        ));
    }
    let mut sorted = widths_px.to_vec();
    sorted.sort_by(|a, b| b.total_cmp(a));
    sorted.dedup();
    params.width_px = sorted[sorted.len() - 1];
    params.widths_px = (sorted.len() > 1).then_some(sorted);
    Ok(())
}

/// The pen width (index into the widths, broad to fine) of the stroke at `position` among the
/// `count` strokes of its prediction, in their layered order: the first `count / pens` strokes
/// take the broadest pen, the next share the next one, the last share the finest. Its frames
/// run far to near, so the broad pens block in the first frames, as CML's painter does; a
/// prediction of a single frame still gets every pen.
pub fn width_index(position: usize, count: usize, pens: usize) -> usize {
    if pens <= 1 || count == 0 {
        return 0;
    }
    (position * pens / count).min(pens - 1)
}

/// The pens a plan's strokes use — every (colour, width) pair, broad widths first, then by
/// colour — for the plan's meta: empty for a one-width plan without the user's pens (there
/// the pens are the palette). With the user's pens (`drawn_with`: the pen file and its pens
/// at the plan's scale, in file order) every pen is listed, with the name, colour and
/// `width_mm` of the first pen of the file of that colour and width.
pub fn used_pens(
    strokes: &[Stroke],
    widths_px: &[f32],
    palette: &[[u8; 3]],
    drawn_with: Option<(&PenFile, &[DrawerPen])>,
) -> Vec<Pen> {
    if widths_px.len() <= 1 && drawn_with.is_none() {
        return Vec::new();
    }
    let mut pens: Vec<(usize, usize)> = strokes
        .iter()
        .map(|s| {
            let w = widths_px
                .iter()
                .position(|&w| w == s.width_px)
                .unwrap_or(widths_px.len());
            (w, s.color)
        })
        .collect();
    pens.sort_unstable();
    pens.dedup();
    pens.into_iter()
        .map(|(w, color)| {
            let width_px = widths_px.get(w).copied().unwrap_or(f32::NAN);
            let rgb = palette.get(color).copied();
            let spec = drawn_with.and_then(|(file, drawer)| {
                let at = drawer
                    .iter()
                    .position(|d| Some(d.rgb) == rgb && d.width_px == width_px)?;
                file.pen.get(at)
            });
            Pen {
                color,
                width_px,
                name: spec.map(|p| p.name.clone()),
                rgb: spec.map(|p| p.color),
                width_mm: spec.map(|p| p.width_mm),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn widths_are_sorted_broad_to_fine_and_one_width_is_width_px() {
        let mut p = PlanParams::default();
        set_pen_widths(&mut p, &[6.0, 16.0, 6.0]).unwrap();
        assert_eq!(p.widths_px, Some(vec![16.0, 6.0]));
        assert_eq!(p.width_px, 6.0);
        p.validate().unwrap();
        let mut one = PlanParams::default();
        set_pen_widths(&mut one, &[4.5]).unwrap();
        assert_eq!(
            one,
            PlanParams {
                width_px: 4.5,
                ..PlanParams::default()
            }
        );
        for bad in [&[][..], &[6.0, 0.0], &[-1.0], &[f32::NAN, 3.0]] {
            let err = set_pen_widths(&mut PlanParams::default(), bad).unwrap_err();
            assert!(err.to_string().contains("widths_px"), "{bad:?}: {err}");
        }
    }

    #[test]
    fn widths_set_by_hand_are_checked() {
        let with = |widths: Vec<f32>, width_px: f32| PlanParams {
            widths_px: Some(widths),
            width_px,
            ..PlanParams::default()
        };
        with(vec![16.0, 6.0], 6.0).validate().unwrap();
        for p in [
            with(vec![6.0], 6.0),
            with(vec![6.0, 16.0], 16.0),
            with(vec![16.0, 6.0], 4.0),
            with(vec![16.0, -6.0], 6.0),
        ] {
            let err = p.validate().unwrap_err().to_string();
            assert!(err.contains("widths_px"), "{err}");
        }
    }

    #[test]
    fn each_prediction_runs_from_its_broad_pen_to_its_fine_one() {
        let got: Vec<usize> = (0..6).map(|j| width_index(j, 6, 2)).collect();
        assert_eq!(got, [0, 0, 0, 1, 1, 1]);
        let got: Vec<usize> = (0..7).map(|j| width_index(j, 7, 3)).collect();
        assert_eq!(got, [0, 0, 0, 1, 1, 2, 2]);
        // A prediction of one stroke takes the broad pen; one pen is always pen 0.
        assert_eq!(width_index(0, 1, 2), 0);
        assert!((0..9).all(|j| width_index(j, 9, 1) == 0));
    }
}
