//! Where along the drawing the partial canvases are scored: fractions of the strokes and the
//! stroke counts they stand for.

/// Default checkpoints: after 2.5, 5, 10, 25, 50 and 100 % of the strokes.
pub const DEFAULT_CHECKPOINTS: [f64; 6] = [0.025, 0.05, 0.1, 0.25, 0.5, 1.0];

/// Strokes drawn at `fraction` of a plan of `n` strokes: `round(fraction · n)`, at least 1 and
/// at most `n` (`n ≥ 1`).
pub fn strokes_at(fraction: f64, n: usize) -> usize {
    ((fraction * n as f64).round() as usize).clamp(1, n.max(1))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_round_and_stay_in_range() {
        let c: Vec<usize> = DEFAULT_CHECKPOINTS
            .iter()
            .map(|&f| strokes_at(f, 2000))
            .collect();
        assert_eq!(c, vec![50, 100, 200, 500, 1000, 2000]);
        assert_eq!(strokes_at(0.025, 10), 1, "never zero strokes");
        assert_eq!(strokes_at(1.0, 7), 7);
        assert_eq!(strokes_at(0.25, 16), 4);
    }
}
