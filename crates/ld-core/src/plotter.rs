//! What pen-plotter exports share: fitting the canvas onto the paper (px → mm), paper sizes,
//! and drawing-time estimates (at [`Motion::default`] for a plotter of no known profile).

use serde::Serialize;

pub use crate::color::hex;
use crate::error::{CoreError, Result};
pub use crate::params::{MAX_PAPER_MM, check_paper_mm};
use crate::plan::Plan;

/// Canvas px → paper mm: uniform scale, centred inside the paper minus a margin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PaperFit {
    pub paper_width_mm: f64,
    pub paper_height_mm: f64,
    pub mm_per_px: f64,
    pub offset_x_mm: f64,
    pub offset_y_mm: f64,
}

impl PaperFit {
    /// Fits a `width_px × height_px` canvas on the paper. Without a paper size the paper is
    /// 160 mm wide (the paper's canvas) and as tall as the canvas' aspect asks.
    pub fn new(
        width_px: usize,
        height_px: usize,
        paper_mm: Option<(f64, f64)>,
        margin_mm: f64,
    ) -> Result<Self> {
        if width_px == 0 || height_px == 0 {
            return Err(CoreError::param("size", "the plan's canvas is empty"));
        }
        let (w, h) = (width_px as f64, height_px as f64);
        let (pw, ph) = match paper_mm {
            Some((pw, ph)) => check_paper_mm(pw, ph)?,
            None => (160.0 + 2.0 * margin_mm, 160.0 * h / w + 2.0 * margin_mm),
        };
        if !(margin_mm.is_finite() && margin_mm >= 0.0 && 2.0 * margin_mm < pw.min(ph)) {
            return Err(CoreError::param(
                "margin_mm",
                format!("{margin_mm} mm leaves no room on a {pw}x{ph} mm sheet"),
            ));
        }
        let (aw, ah) = (pw - 2.0 * margin_mm, ph - 2.0 * margin_mm);
        let mm_per_px = (aw / w).min(ah / h);
        Ok(Self {
            paper_width_mm: pw,
            paper_height_mm: ph,
            mm_per_px,
            offset_x_mm: margin_mm + (aw - w * mm_per_px) / 2.0,
            offset_y_mm: margin_mm + (ah - h * mm_per_px) / 2.0,
        })
    }

    /// The fit of `plan` on a paper of `paper_mm`; without one, on the paper the plan was
    /// drawn for (its `paper_mm`, for a plan drawn with the user's pens), else 160 mm wide.
    pub fn of_plan(plan: &Plan, paper_mm: Option<(f64, f64)>, margin_mm: f64) -> Result<Self> {
        let params = &plan.meta.parameters;
        let drawn_for = params.pens.as_ref().map(|_| {
            let [w, h] = params.paper_size_mm();
            (w, h)
        });
        let c = plan.meta.canvas;
        Self::new(c.width_px, c.height_px, paper_mm.or(drawn_for), margin_mm)
    }

    /// A canvas point in paper mm, y down (SVG's convention).
    pub fn to_mm(&self, p: [f32; 2]) -> (f64, f64) {
        (
            self.offset_x_mm + f64::from(p[0]) * self.mm_per_px,
            self.offset_y_mm + f64::from(p[1]) * self.mm_per_px,
        )
    }
}

/// Parses a paper size such as `160x200mm`, `21x29.7cm`, `8.5x11in` or `160x200` (mm).
pub fn parse_size(s: &str) -> Result<(f64, f64)> {
    let bad = || {
        CoreError::param(
            "size",
            format!("'{s}' is not a size like 160x200mm, 21x29.7cm or 8.5x11in"),
        )
    };
    let t = s.trim().to_ascii_lowercase();
    let (num, unit) = match t.strip_suffix("mm") {
        Some(n) => (n, 1.0),
        None => match t.strip_suffix("cm") {
            Some(n) => (n, 10.0),
            None => match t.strip_suffix("in") {
                Some(n) => (n, 25.4),
                None => (t.as_str(), 1.0),
            },
        },
    };
    let (a, b) = num.split_once('x').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    check_paper_mm(a * unit, b * unit).map_err(|_| bad())
}

/// Speeds and delays a drawing-time estimate assumes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Motion {
    pub draw_mm_s: f64,
    pub travel_mm_s: f64,
    /// Seconds for one pen lift plus one lowering.
    pub pen_cycle_s: f64,
    /// Seconds a pen change takes (the operator swapping pens).
    pub pen_change_s: f64,
}

impl Default for Motion {
    /// A pen plotter of no known profile (the SVG export's assumption): 40 mm/s drawing,
    /// 120 mm/s travel, 0.3 s a pen lift and lowering, 30 s a pen change.
    fn default() -> Self {
        Self {
            draw_mm_s: 40.0,
            travel_mm_s: 120.0,
            pen_cycle_s: 0.3,
            pen_change_s: 30.0,
        }
    }
}

/// A drawing-time estimate and the figures behind it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    pub draw_length_mm: f64,
    pub travel_length_mm: f64,
    pub pen_lifts: usize,
    pub pen_changes: usize,
    pub seconds: f64,
}

/// Estimates the time to draw `plan` on the paper: pen-down length at the draw speed, travel
/// from the origin through every stroke start and back at the travel speed, a pen cycle per
/// stroke and a pen change per change of pen (colour × width; strokes in `order`, indices into the plan).
pub fn estimate(plan: &Plan, fit: &PaperFit, order: &[usize], motion: &Motion) -> Estimate {
    let dist = |a: (f64, f64), b: (f64, f64)| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt();
    let (mut draw, mut travel) = (0.0, 0.0);
    let mut pos = (0.0, 0.0);
    let mut changes = 0;
    let mut pen: Option<usize> = None;
    let pens = plan.pen_indices();
    for &i in order {
        let s = &plan.strokes[i];
        if pen.is_some_and(|c| c != pens[i]) {
            changes += 1;
        }
        pen = Some(pens[i]);
        let pts: Vec<(f64, f64)> = s.points.iter().map(|p| fit.to_mm(*p)).collect();
        if let Some(&first) = pts.first() {
            travel += dist(pos, first);
            draw += pts.windows(2).map(|w| dist(w[0], w[1])).sum::<f64>();
            pos = pts[pts.len() - 1];
        }
    }
    travel += dist(pos, (0.0, 0.0));
    let lifts = order.len();
    let seconds = draw / motion.draw_mm_s.max(1e-9)
        + travel / motion.travel_mm_s.max(1e-9)
        + lifts as f64 * motion.pen_cycle_s
        + changes as f64 * motion.pen_change_s;
    Estimate {
        draw_length_mm: draw,
        travel_length_mm: travel,
        pen_lifts: lifts,
        pen_changes: changes,
        seconds,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_parse_with_units() {
        assert_eq!(parse_size("160x200mm").unwrap(), (160.0, 200.0));
        assert_eq!(parse_size("21x29.7cm").unwrap(), (210.0, 297.0));
        let (w, h) = parse_size("8.5x11in").unwrap();
        assert!((w - 215.9).abs() < 1e-9 && (h - 279.4).abs() < 1e-9);
        assert_eq!(parse_size("100x50").unwrap(), (100.0, 50.0));
        for bad in ["", "160", "axb", "0x10mm", "-5x10", "10x10km"] {
            assert!(parse_size(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn paper_sizes_are_checked_once_for_text_and_numbers() {
        assert!(parse_size("10000x10mm").is_ok());
        assert!(parse_size("10001x10mm").is_err());
        assert!(PaperFit::new(10, 10, Some((10_001.0, 10.0)), 0.0).is_err());
        assert!(PaperFit::new(10, 10, Some((f64::INFINITY, 10.0)), 0.0).is_err());
        assert!(PaperFit::new(10, 10, Some((MAX_PAPER_MM, 10.0)), 0.0).is_ok());
    }

    #[test]
    fn canvas_fits_centred_and_keeps_its_aspect() {
        let f = PaperFit::new(512, 512, Some((160.0, 200.0)), 0.0).unwrap();
        assert!((f.mm_per_px - 160.0 / 512.0).abs() < 1e-12);
        assert_eq!(f.offset_x_mm, 0.0);
        assert!((f.offset_y_mm - 20.0).abs() < 1e-9);
        let (x, y) = f.to_mm([512.0, 512.0]);
        assert!((x - 160.0).abs() < 1e-9 && (y - 180.0).abs() < 1e-9);
        let d = PaperFit::new(400, 200, None, 5.0).unwrap();
        assert!((d.paper_width_mm - 170.0).abs() < 1e-9 && (d.paper_height_mm - 90.0).abs() < 1e-9);
        assert!(PaperFit::new(10, 10, Some((10.0, 10.0)), 6.0).is_err());
    }
}
