//! Robot-facing cost of an order: pen-up travel, colour (pen) changes and overdraw.
//!
//! - Pen-up travel: the sum over consecutive strokes of the distance from the last point of
//!   one to the first point of the next (travel from and back to the rest position is not
//!   counted), in px and, given the canvas's mm per px, in mm.
//! - Pen-down length: the summed polyline length of the strokes.
//! - Colour changes: consecutive strokes of different palette colours (each one a pen change
//!   for one arm drawing everything).
//! - Overdraw maximum: the most strokes covering any one pixel ([`super::replay`]).

use serde::Serialize;

use crate::plan::Stroke;

/// The robot-facing figures.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RobotCost {
    /// mm per canvas px used for the mm figures; `null` when not given.
    pub mm_per_px: Option<f64>,
    pub pen_up_travel_px: f64,
    pub pen_up_travel_mm: Option<f64>,
    pub pen_down_length_px: f64,
    pub pen_down_length_mm: Option<f64>,
    pub color_changes: usize,
    pub overdraw_max: u32,
}

/// The robot-facing cost of `strokes` in drawing order (`overdraw_max` from the replay).
pub fn robot_cost(strokes: &[Stroke], mm_per_px: Option<f64>, overdraw_max: u32) -> RobotCost {
    let pen_up_travel_px: f64 = strokes
        .windows(2)
        .filter_map(|w| {
            let (a, b) = (w[0].points.last()?, w[1].points.first()?);
            Some(f64::from(b[0] - a[0]).hypot(f64::from(b[1] - a[1])))
        })
        .sum();
    let pen_down_length_px: f64 = strokes.iter().map(|s| f64::from(s.length_px())).sum();
    RobotCost {
        mm_per_px,
        pen_up_travel_px,
        pen_up_travel_mm: mm_per_px.map(|k| pen_up_travel_px * k),
        pen_down_length_px,
        pen_down_length_mm: mm_per_px.map(|k| pen_down_length_px * k),
        color_changes: strokes
            .windows(2)
            .filter(|w| w[0].color != w[1].color)
            .count(),
        overdraw_max,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::test_support::line;

    #[test]
    fn travel_is_end_to_start_and_colour_changes_are_counted() {
        let mut a = line(vec![[0.0, 0.0], [10.0, 0.0]], 2.0);
        let mut b = line(vec![[13.0, 4.0], [20.0, 4.0]], 2.0);
        let c = line(vec![[20.0, 4.0], [20.0, 10.0]], 2.0);
        a.color = 0;
        b.color = 1;
        let cost = robot_cost(&[a, b, c], Some(0.5), 3);
        assert!((cost.pen_up_travel_px - 5.0).abs() < 1e-9);
        assert_eq!(cost.pen_up_travel_mm, Some(2.5));
        assert!((cost.pen_down_length_px - 23.0).abs() < 1e-6);
        assert_eq!(cost.color_changes, 2);
        assert_eq!(cost.overdraw_max, 3);
        assert_eq!(robot_cost(&[], None, 0).pen_up_travel_mm, None);
    }
}
