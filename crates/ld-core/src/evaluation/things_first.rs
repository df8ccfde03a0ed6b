//! Things first: how much of the early drawing goes to things (object instances) rather
//! than stuff.
//!
//! The *things-first share* after a fraction f of the strokes (default 25 %) is
//!
//! ```text
//!   (thing strokes among the first round(f·N) / round(f·N)) ÷ (thing strokes / N)
//! ```
//!
//! where a thing stroke is one whose `segment` is a thing of the scene. 1 means things are
//! drawn no earlier than anything else; the maximum, `N / thing strokes` (capped by
//! 1/f), is reached when the early strokes are all things'.

use serde::Serialize;

use crate::plan::Stroke;
use crate::scene::Scene;

/// The things-first figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ThingsFirst {
    /// Fraction of the strokes counted as early.
    pub fraction: f64,
    /// Early strokes, `round(fraction · N)`.
    pub early_strokes: usize,
    /// Thing strokes among them.
    pub early_thing_strokes: usize,
    /// Thing strokes in the plan.
    pub thing_strokes: usize,
    /// Strokes in the plan.
    pub strokes: usize,
    /// The share; `null` when the plan has no thing stroke.
    pub share: Option<f64>,
}

/// The things-first share of `strokes` (in drawing order) with `early` of them early.
pub fn things_first(strokes: &[Stroke], scene: &Scene, fraction: f64, early: usize) -> ThingsFirst {
    let things = scene.thing_ids();
    let is_thing = |s: &&Stroke| things.contains(&s.segment);
    let early = early.min(strokes.len());
    let early_thing_strokes = strokes[..early].iter().filter(is_thing).count();
    let thing_strokes = strokes.iter().filter(is_thing).count();
    let share = (thing_strokes > 0 && early > 0).then(|| {
        (early_thing_strokes as f64 / early as f64) / (thing_strokes as f64 / strokes.len() as f64)
    });
    ThingsFirst {
        fraction,
        early_strokes: early,
        early_thing_strokes,
        thing_strokes,
        strokes: strokes.len(),
        share,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::test_support::{line, square_scene};

    #[test]
    fn things_drawn_first_score_their_maximum() {
        let scene = square_scene(20, 20, 5, 5, 15, 15);
        let stroke = |segment| Stroke {
            segment,
            ..line(vec![[1.0, 1.0]], 2.0)
        };
        // 2 thing strokes of 8; the first 2 are the things': (2/2) / (2/8) = 4.
        let mut order: Vec<_> = [1, 1, 2, 2, 2, 2, 2, 2].map(stroke).to_vec();
        let t = things_first(&order, &scene, 0.25, 2);
        assert_eq!(t.share, Some(4.0));
        order.reverse();
        assert_eq!(things_first(&order, &scene, 0.25, 2).share, Some(0.0));
        let stuff_only: Vec<_> = [2, 2].map(stroke).to_vec();
        assert_eq!(things_first(&stuff_only, &scene, 0.25, 1).share, None);
    }
}
