//! Where the strokes both arms reach are split between them ([`crate::dispatch`] asks): the
//! vertical line of the overlap band that gives the two arms the most even estimated work.
//!
//! A plan whose subject sits off the middle line gives one half most of the strokes; split at
//! the middle, that arm draws while the other waits for it at the end. The strokes both arms
//! reach (the overlap band, `canvas.half_overlap_mm` either side of the middle line) may go to
//! either arm, so the line between the halves moves inside the band to where the arms'
//! estimated times — their strokes, and a pen change for every pen run they have a share of —
//! are closest. A stroke only one arm reaches is that arm's wherever the line is.

use ld_kin::{PerArm, Side};

use crate::assignment::assign_points;

/// Candidate lines are this far apart (mm).
pub const SPLIT_STEP_MM: f64 = 2.0;

/// What the split needs to know of a stroke.
#[derive(Debug, Clone)]
pub struct SplitStroke {
    /// Its points in canvas mm.
    pub points_mm: Vec<[f64; 2]>,
    /// Which arms can draw it.
    pub reach: PerArm<bool>,
    /// Its estimated time (s).
    pub est_s: f64,
    /// Its run of consecutive strokes with one pen, in plan order.
    pub pen_run: usize,
}

/// The chosen line and the work it gives each arm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Split {
    /// The line's canvas x (mm).
    pub x_mm: f64,
    /// Each arm's estimated time at that line (s).
    pub load_s: PerArm<f64>,
}

/// The arm of stroke `s` with the halves split at `x_mm`: the half that holds most of its
/// length, if that arm reaches it, else the arm that does.
pub fn side_at(s: &SplitStroke, x_mm: f64) -> Side {
    let half = assign_points(&s.points_mm, x_mm, 0.0).side;
    if s.reach[half] { half } else { half.other() }
}

/// Each arm's estimated time with the halves split at `x_mm`: its strokes' estimates and
/// `pen_change_s` for every pen run it has a stroke of.
pub fn load_at(strokes: &[SplitStroke], x_mm: f64, pen_change_s: f64) -> PerArm<f64> {
    let mut load = PerArm::<f64>::default();
    let mut last_run: PerArm<Option<usize>> = PerArm::default();
    for s in strokes {
        let side = side_at(s, x_mm);
        load[side] += s.est_s;
        if last_run[side] != Some(s.pen_run) {
            // runs come in plan order: a new run of this arm's is one more pen change
            load[side] += pen_change_s;
            last_run[side] = Some(s.pen_run);
        }
    }
    load
}

/// The line in `[mid_mm − overlap_mm, mid_mm + overlap_mm]`, on a grid of [`SPLIT_STEP_MM`]
/// through the middle line, at which the arms' estimated times ([`load_at`]) differ least;
/// of equal ones the nearest to the middle line.
pub fn balanced_split(
    strokes: &[SplitStroke],
    mid_mm: f64,
    overlap_mm: f64,
    pen_change_s: f64,
) -> Split {
    let steps = (overlap_mm.max(0.0) / SPLIT_STEP_MM).floor() as i64;
    let mut best = Split {
        x_mm: mid_mm,
        load_s: load_at(strokes, mid_mm, pen_change_s),
    };
    let gap = |l: &PerArm<f64>| (l.left - l.right).abs();
    for k in 1..=steps {
        for x_mm in [
            mid_mm - k as f64 * SPLIT_STEP_MM,
            mid_mm + k as f64 * SPLIT_STEP_MM,
        ] {
            let load_s = load_at(strokes, x_mm, pen_change_s);
            if gap(&load_s) < gap(&best.load_s) {
                best = Split { x_mm, load_s };
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stroke(x_mm: f64, run: usize) -> SplitStroke {
        SplitStroke {
            points_mm: vec![[x_mm, 10.0], [x_mm + 1.0, 10.0]],
            reach: PerArm::new(x_mm < 120.0, x_mm > 40.0),
            est_s: 1.0,
            pen_run: run,
        }
    }

    #[test]
    fn an_even_plan_splits_at_the_middle() {
        let strokes: Vec<_> = (0..80).map(|k| stroke(f64::from(k) * 2.0, 0)).collect();
        let s = balanced_split(&strokes, 80.0, 40.0, 10.0);
        assert!((s.x_mm - 80.0).abs() < 1e-9, "{s:?}");
        assert!((s.load_s.left - s.load_s.right).abs() < 1.5, "{s:?}");
    }

    #[test]
    fn a_subject_right_of_the_middle_moves_the_line_right_within_the_band() {
        // 20 strokes on the left, 60 from 90 to 150 mm
        let mut strokes: Vec<_> = (0..20).map(|k| stroke(f64::from(k), 0)).collect();
        strokes.extend((0..60).map(|k| stroke(90.0 + f64::from(k), 0)));
        let at_mid = load_at(&strokes, 80.0, 10.0);
        assert!(at_mid.right > 2.0 * at_mid.left, "{at_mid:?}");
        let s = balanced_split(&strokes, 80.0, 40.0, 10.0);
        assert!(s.x_mm > 100.0 && s.x_mm <= 120.0, "{s:?}");
        assert!((s.load_s.left - s.load_s.right).abs() <= 2.0, "{s:?}");
        // every stroke stays with an arm that reaches it
        for st in &strokes {
            assert!(st.reach[side_at(st, s.x_mm)]);
        }
    }

    #[test]
    fn the_line_never_leaves_the_band_and_unreachable_strokes_stay_put() {
        // everything right of the band: only the right arm reaches it
        let strokes: Vec<_> = (0..30).map(|k| stroke(125.0 + f64::from(k), 0)).collect();
        let s = balanced_split(&strokes, 80.0, 40.0, 10.0);
        assert!((40.0..=120.0).contains(&s.x_mm), "{s:?}");
        assert_eq!(s.load_s.left, 0.0);
        assert!(strokes.iter().all(|st| side_at(st, s.x_mm) == Side::Right));
    }

    #[test]
    fn a_pen_run_an_arm_joins_costs_it_a_pen_change() {
        let strokes = vec![stroke(10.0, 0), stroke(150.0, 1), stroke(12.0, 2)];
        let l = load_at(&strokes, 80.0, 10.0);
        assert_eq!(l, PerArm::new(2.0 + 20.0, 1.0 + 10.0));
    }
}
