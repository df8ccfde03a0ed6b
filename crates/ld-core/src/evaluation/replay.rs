//! Replaying a plan once, in order: the painted canvas and, per pixel, how many strokes cover
//! it, with a callback at each checkpoint — every partial canvas from one pass. The callback
//! owns each checkpoint's canvas image (a fresh copy of the canvas), so it can keep it without
//! copying it again.
//!
//! A pixel counts as covered by a stroke by [`crate::overdraw`]'s rule.

use crate::error::Result;
use crate::overdraw::covered_pixels;
use crate::plan::Stroke;
use crate::render::{Canvas, RgbImage};

/// What the pass leaves besides the checkpoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplaySummary {
    /// Most strokes covering any one pixel.
    pub overdraw_max: u32,
}

/// A partial canvas at a checkpoint, as handed to the callback.
#[derive(Debug)]
pub struct Checkpoint<'a> {
    /// Strokes drawn so far.
    pub strokes: usize,
    /// The painting so far (the callback's to keep).
    pub image: RgbImage,
    /// Strokes covering each pixel so far (row-major, canvas-sized).
    pub coverage: &'a [u32],
}

/// Adds one to `coverage` at every pixel `stroke` covers ([`covered_pixels`]'s rule).
pub fn add_coverage(stroke: &Stroke, width_px: usize, height_px: usize, coverage: &mut [u32]) {
    for i in covered_pixels(stroke, width_px, height_px) {
        coverage[i] += 1;
    }
}

/// Draws `strokes` in order on a canvas of the paper's colour, calling `at` after each count
/// in `counts` (ascending; counts beyond the plan are ignored).
pub fn replay(
    (strokes, paper): (&[Stroke], [u8; 3]),
    width_px: usize,
    height_px: usize,
    counts: &[usize],
    mut at: impl FnMut(Checkpoint<'_>),
) -> Result<ReplaySummary> {
    let mut canvas = Canvas::on_paper(width_px, height_px, paper)?;
    let mut coverage = vec![0u32; width_px * height_px];
    let mut next = counts.iter().copied().peekable();
    let mut snapshot = |done: usize, canvas: &Canvas, coverage: &[u32]| {
        at(Checkpoint {
            strokes: done,
            image: canvas.to_rgb(),
            coverage,
        });
    };
    while next.peek() == Some(&0) {
        snapshot(0, &canvas, &coverage);
        next.next();
    }
    for (k, s) in strokes.iter().enumerate() {
        canvas.draw(s);
        add_coverage(s, width_px, height_px, &mut coverage);
        let done = k + 1;
        let mut shot = false;
        while next.peek() == Some(&done) {
            next.next();
            shot = true;
        }
        if shot {
            snapshot(done, &canvas, &coverage);
        }
    }
    Ok(ReplaySummary {
        overdraw_max: coverage.iter().copied().max().unwrap_or(0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::test_support::line;

    #[test]
    fn coverage_is_the_stroke_footprint_and_counts_overlaps() {
        let (w, h) = (40, 20);
        let mut cov = vec![0u32; w * h];
        // A horizontal bar 4 px wide from x = 10 to 30 at y = 10: rows 8..12.
        let s = line(vec![[10.0, 10.0], [30.0, 10.0]], 4.0);
        add_coverage(&s, w, h, &mut cov);
        assert_eq!(cov[10 * w + 20], 1);
        assert_eq!(cov[8 * w + 20], 1);
        assert_eq!(cov[11 * w + 20], 1);
        assert_eq!(cov[12 * w + 20], 0);
        assert_eq!(cov[7 * w + 20], 0);
        assert_eq!(cov[10 * w + 35], 0);
        add_coverage(&s, w, h, &mut cov);
        assert_eq!(cov[10 * w + 20], 2);
        // Off the canvas: nothing, and no panic.
        add_coverage(&line(vec![[-50.0, -50.0]], 4.0), w, h, &mut cov);
    }

    #[test]
    fn checkpoints_see_the_canvas_so_far() {
        let strokes: Vec<Stroke> = (0..4)
            .map(|i| line(vec![[5.0 + 8.0 * i as f32, 5.0]], 4.0))
            .collect();
        let mut seen = Vec::new();
        let sum = replay((&strokes, [255; 3]), 40, 10, &[0, 2, 4, 9], |c| {
            let painted = c.coverage.iter().filter(|&&v| v > 0).count();
            seen.push((c.strokes, painted, c.image.data.iter().any(|&v| v != 255)));
        })
        .unwrap();
        assert_eq!(seen.len(), 3);
        assert_eq!((seen[0].0, seen[0].1, seen[0].2), (0, 0, false));
        assert_eq!(seen[1].0, 2);
        assert_eq!(seen[2].0, 4);
        assert_eq!(seen[2].1, 2 * seen[1].1);
        assert_eq!(sum.overdraw_max, 1);
    }
}
