//! Raster monotonicity: how much of the drawing looks like a printer's scan lines.
//!
//! A step from one stroke to the next (from centre a to centre b, [`super::locality`]'s
//! centres, Δ = b − a in px, y down) is a *scan-line step* when it either
//!
//! - moves right along the same row band: |Δy| ≤ `row_band_px` / 2 and Δx > 0, or
//! - starts a new row further down, back to the left: Δy > `row_band_px` / 2 and Δx < 0,
//!
//! where the row band is the horizontal band `row_band_px` tall centred on the stroke:
//! one row of a raster drawn with strokes of that width (its default is the plan's median
//! stroke width). Raster monotonicity is the share of scan-line steps among the N − 1 steps.
//! A raster (rows top to bottom, left to right along each row, rows at least a band apart)
//! scores 1; steps in uniformly random directions score about 1/4, plus a quarter of the
//! share of directions that stay inside the band (more for short steps than long ones).

use serde::Serialize;

use crate::evaluation::locality::stroke_centre;
use crate::plan::Stroke;

/// Whether the step from `a` to `b` is a scan-line step (see the module doc).
pub fn is_scan_line_step(a: [f64; 2], b: [f64; 2], row_band_px: f64) -> bool {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let half = row_band_px / 2.0;
    (dy.abs() <= half && dx > 0.0) || (dy > half && dx < 0.0)
}

/// The raster-monotonicity figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RasterMonotonicity {
    /// Height of a row band (px): a step stays on its row when |Δy| ≤ half of it.
    pub row_band_px: f64,
    /// Steps measured (N − 1).
    pub steps: usize,
    pub scan_line_steps: usize,
    /// `scan_line_steps / steps`; `null` for a plan of one stroke.
    pub share: Option<f64>,
}

/// The raster monotonicity of `strokes` in drawing order.
pub fn raster_monotonicity(strokes: &[Stroke], row_band_px: f64) -> RasterMonotonicity {
    let centres: Vec<[f64; 2]> = strokes.iter().map(stroke_centre).collect();
    let steps = centres.len().saturating_sub(1);
    let scan_line_steps = centres
        .windows(2)
        .filter(|w| is_scan_line_step(w[0], w[1], row_band_px))
        .count();
    RasterMonotonicity {
        row_band_px,
        steps,
        scan_line_steps,
        share: (steps > 0).then(|| scan_line_steps as f64 / steps as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::test_support::line;

    fn dots(centres: &[(f32, f32)]) -> Vec<Stroke> {
        centres
            .iter()
            .map(|&(x, y)| line(vec![[x, y]], 6.0))
            .collect()
    }

    #[test]
    fn a_scan_line_order_scores_one() {
        // Five rows of eight, 12 px apart, each left to right.
        let grid: Vec<(f32, f32)> = (0..5)
            .flat_map(|r| (0..8).map(move |c| (10.0 + 12.0 * c as f32, 10.0 + 12.0 * r as f32)))
            .collect();
        let r = raster_monotonicity(&dots(&grid), 6.0);
        assert_eq!((r.steps, r.scan_line_steps, r.share), (39, 39, Some(1.0)));
        // The same points column by column (top to bottom, then the next column): no step
        // moves right within a row, and every new column starts back at the top.
        let by_column: Vec<(f32, f32)> = (0..8)
            .flat_map(|c| (0..5).map(move |r| (10.0 + 12.0 * c as f32, 10.0 + 12.0 * r as f32)))
            .collect();
        assert_eq!(raster_monotonicity(&dots(&by_column), 6.0).share, Some(0.0));
        // Right to left, bottom to top: none.
        let mut backwards = grid.clone();
        backwards.reverse();
        assert_eq!(raster_monotonicity(&dots(&backwards), 6.0).share, Some(0.0));
    }

    #[test]
    fn the_two_kinds_of_scan_line_step() {
        assert!(
            is_scan_line_step([0.0, 0.0], [5.0, 3.0], 6.0),
            "right in the band"
        );
        assert!(
            is_scan_line_step([50.0, 0.0], [0.0, 12.0], 6.0),
            "carriage return"
        );
        assert!(
            !is_scan_line_step([0.0, 0.0], [-5.0, 3.0], 6.0),
            "left in the band"
        );
        assert!(
            !is_scan_line_step([0.0, 0.0], [5.0, 12.0], 6.0),
            "down and right"
        );
        assert!(
            !is_scan_line_step([0.0, 12.0], [-5.0, 0.0], 6.0),
            "up and left"
        );
        assert!(
            !is_scan_line_step([0.0, 0.0], [0.0, 0.0], 6.0),
            "standing still"
        );
        assert_eq!(raster_monotonicity(&dots(&[(1.0, 1.0)]), 6.0).share, None);
    }
}
