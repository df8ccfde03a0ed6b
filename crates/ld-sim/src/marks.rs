//! The marks the simulated pen tip leaves on the paper: wherever the tip ball touches the
//! canvas, the point under its centre (canvas frame, mm), joined into one polyline per touch,
//! drawn in the colour and width of the stroke the arm is drawing then; and the simulated
//! drawing rendered at canvas resolution and compared with the planned painting. A plan drawn
//! with the user's pens is marked as the pens mark real paper: on the paper's colour, each
//! pen's tip as wide in mm as its `width_mm` on the cell's canvas (whatever paper the plan was
//! fitted to), in the pen's colour.

use ld_core::Plan;
use ld_core::metrics::{mae, ssim};
use ld_core::render::{Canvas, RgbImage};
use ld_kin::{Placement, PxToMm, Side};
use nalgebra::Point3;
use serde::Serialize;

use crate::error::Result;

/// One continuous touch of a pen tip on the paper.
#[derive(Debug, Clone, PartialEq)]
pub struct Mark {
    /// Which arm.
    pub arm: Side,
    /// The stroke being drawn (`None`: a touch outside any stroke — a stray mark).
    pub stroke: Option<usize>,
    /// First touch (s).
    pub start_s: f64,
    /// Last touch (s).
    pub end_s: f64,
    /// The touched points, canvas frame (mm), at least 0.05 mm apart.
    pub points_mm: Vec<[f64; 2]>,
}

const MIN_SPACING_MM: f64 = 0.05;

/// Collects the marks of both arms step by step.
#[derive(Debug, Default)]
pub(crate) struct MarkLog {
    open: ld_kin::PerArm<Option<Mark>>,
    done: Vec<Mark>,
}

impl MarkLog {
    /// `side`'s tip at step time `t_s`: touching at the world point `centre` (its ball's
    /// centre), drawing `stroke`; or not touching (`None`).
    pub(crate) fn update(
        &mut self,
        placement: &Placement,
        side: Side,
        t_s: f64,
        touch: Option<Point3<f64>>,
        stroke: Option<usize>,
    ) {
        let Some(centre) = touch else {
            self.close(side);
            return;
        };
        let local = placement
            .world_from_canvas()
            .inverse_transform_point(&centre);
        let p = [local.x * 1e3, local.y * 1e3];
        if self.open[side].as_ref().is_some_and(|m| m.stroke != stroke) {
            self.close(side);
        }
        match &mut self.open[side] {
            Some(m) => {
                m.end_s = t_s;
                let last = m.points_mm.last().copied().unwrap_or(p);
                if (p[0] - last[0]).hypot(p[1] - last[1]) >= MIN_SPACING_MM {
                    m.points_mm.push(p);
                }
            }
            slot @ None => {
                *slot = Some(Mark {
                    arm: side,
                    stroke,
                    start_s: t_s,
                    end_s: t_s,
                    points_mm: vec![p],
                });
            }
        }
    }

    fn close(&mut self, side: Side) {
        if let Some(m) = self.open[side].take() {
            self.done.push(m);
        }
    }

    /// Every mark, in order of its first touch (left before right at the same time).
    pub(crate) fn finish(mut self) -> Vec<Mark> {
        for side in Side::BOTH {
            self.close(side);
        }
        let mut v = self.done;
        v.sort_by(|a, b| a.start_s.total_cmp(&b.start_s).then(a.arm.cmp(&b.arm)));
        v
    }
}

/// Similarity of two same-size RGB images: MAE per channel (0–255) and SSIM, ld-core's.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Similarity {
    /// Mean absolute error per channel (0–255).
    pub mae: f64,
    /// Structural similarity (1 = identical).
    pub ssim: f64,
}

impl Similarity {
    /// Compares `a` with `b`.
    pub fn of(a: &RgbImage, b: &RgbImage) -> Self {
        Self {
            mae: mae(&a.data, &b.data),
            ssim: ssim(&a.data, &b.data, a.width_px, a.height_px),
        }
    }
}

/// The simulated drawing and how it compares with the planned painting of the same strokes.
#[derive(Debug, Clone)]
pub struct SimDrawing {
    /// The marks rendered at canvas resolution.
    pub image: RgbImage,
    /// The planned painting of the strokes drawn in the simulated window (the whole painting
    /// for the whole run).
    pub reference: RgbImage,
    /// `image` against `reference`.
    pub similarity: Similarity,
}

/// Canvas mm → canvas px (x right, y down).
fn px_of(map: &PxToMm, p_mm: [f64; 2]) -> [f32; 2] {
    let s = map.scale_mm_per_px;
    [
        ((p_mm[0] - map.offset_mm[0]) / s) as f32,
        (map.canvas_px[1] - (p_mm[1] - map.offset_mm[1]) / s) as f32,
    ]
}

/// The width a stroke's pen marks the cell's canvas with, in the plan's canvas px at the
/// cell's scale (`mm_per_px`): the pen's `width_mm` when the plan lists it for the stroke's
/// colour and width (a plan drawn with the user's pens), else the stroke's own `width_px`.
fn tip_width_px(plan: &Plan, stroke: &ld_core::Stroke, mm_per_px: f64) -> f32 {
    plan.meta
        .pens
        .iter()
        .find(|p| p.color == stroke.color && p.width_px == stroke.width_px)
        .and_then(|p| p.width_mm)
        .filter(|_| mm_per_px > 0.0)
        .map_or(stroke.width_px, |mm| (mm / mm_per_px) as f32)
}

/// Renders `marks` at the plan's canvas resolution on the plan's paper colour, each in its
/// stroke's colour and its pen's tip width ([`tip_width_px`]; a stray mark in the colour of
/// that arm's previous mark, else black, 1 px), and compares them with the painting of
/// `strokes` (the plan's strokes drawn in the window, in plan order, on the same paper).
pub fn render_marks(
    plan: &Plan,
    placement: &Placement,
    marks: &[Mark],
    strokes: &[usize],
) -> Result<SimDrawing> {
    let (w, h) = (plan.meta.canvas.width_px, plan.meta.canvas.height_px);
    let map = placement.px_to_mm([w as f64, h as f64])?;
    let paper = plan.paper_rgb();
    let mut canvas = Canvas::on_paper(w, h, paper)?;
    let mut last_style: ld_kin::PerArm<([u8; 3], f32)> =
        ld_kin::PerArm::new(([0; 3], 1.0), ([0; 3], 1.0));
    let mut pts: Vec<[f32; 2]> = Vec::new();
    for m in marks {
        let style = match m.stroke.and_then(|i| plan.strokes.get(i)) {
            Some(s) => (s.rgb, tip_width_px(plan, s, map.scale_mm_per_px)),
            None => last_style[m.arm],
        };
        last_style[m.arm] = style;
        pts.clear();
        pts.extend(m.points_mm.iter().map(|&p| px_of(&map, p)));
        canvas.draw_points(&pts, style.1, style.0);
    }
    let mut reference = Canvas::on_paper(w, h, paper)?;
    for &i in strokes {
        if let Some(s) = plan.strokes.get(i) {
            reference.draw(s);
        }
    }
    let image = canvas.to_rgb();
    let reference = reference.to_rgb();
    let similarity = Similarity::of(&image, &reference);
    Ok(SimDrawing {
        image,
        reference,
        similarity,
    })
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use ld_core::params::Pen;
    use ld_core::pen_file::{PenFile, PenSpec};
    use ld_core::plan::{CanvasSize, PLAN_VERSION, PlanMeta, Stroke};

    const RED: [u8; 3] = [200, 20, 20];
    const CREAM: [u8; 3] = [240, 230, 200];

    /// A 64 × 64 px plan of one horizontal stroke 1 px wide, drawn with a pen of `width_mm`
    /// on cream paper when given (and without pens, on white, otherwise).
    fn plan(width_mm: Option<f64>) -> Plan {
        let mut parameters = ld_core::PlanParams::default();
        let mut pens = vec![];
        if let Some(width_mm) = width_mm {
            parameters.pens = Some(PenFile {
                paper: Some(CREAM),
                pen: vec![PenSpec {
                    name: "red".into(),
                    color: RED,
                    width_mm,
                    kind: None,
                }],
            });
            pens.push(Pen {
                color: 0,
                width_px: 1.0,
                name: Some("red".into()),
                rgb: Some(RED),
                width_mm: Some(width_mm),
            });
        }
        Plan {
            meta: PlanMeta {
                version: PLAN_VERSION,
                canvas: CanvasSize {
                    width_px: 64,
                    height_px: 64,
                },
                palette: vec![RED],
                n: 1,
                k: Some(1),
                seed: 0,
                order: ld_core::Order::Layered,
                parameters,
                scene: serde_json::json!({}),
                predictions: vec![],
                pens,
                fit: None,
                overdraw_cap: None,
            },
            strokes: vec![Stroke {
                index: 0,
                points: vec![[8.0, 32.0], [56.0, 32.0]],
                width_px: 1.0,
                color: 0,
                rgb: RED,
                segment: 0,
                frame: 0,
                depth_bin: 0,
            }],
        }
    }

    /// The simulated drawing of a touch along the stroke's line, and the canvas mm per px.
    fn drawn(plan: &Plan) -> (SimDrawing, f64) {
        let placement = Placement::default_cell().unwrap();
        let map = placement.px_to_mm([64.0, 64.0]).unwrap();
        let points_mm = (8..=56)
            .map(|x| map.canvas_mm_from_px([f64::from(x), 32.0]))
            .collect();
        let mark = Mark {
            arm: Side::Left,
            stroke: Some(0),
            start_s: 0.0,
            end_s: 1.0,
            points_mm,
        };
        let drawing = render_marks(plan, &placement, &[mark], &[0]).unwrap();
        (drawing, map.scale_mm_per_px)
    }

    /// How many px of column 32 are inked (darker than the paper in green).
    fn inked_rows(image: &RgbImage, paper: [u8; 3]) -> usize {
        (0..image.height_px)
            .filter(|&y| {
                let i = (y * image.width_px + 32) * 3;
                u16::from(image.data[i + 1]) + 40 < u16::from(paper[1])
            })
            .count()
    }

    #[test]
    fn a_pen_marks_the_paper_as_wide_as_its_tip_on_the_paper_colour() {
        let width_mm = 12.0;
        let p = plan(Some(width_mm));
        let (drawing, mm_per_px) = drawn(&p);
        let want_px = width_mm / mm_per_px;
        let got_px = inked_rows(&drawing.image, CREAM) as f64;
        assert!(
            (got_px - want_px).abs() <= 1.5,
            "{got_px} px inked, the tip is {want_px:.2} px"
        );
        let corner = &drawing.image.data[0..3];
        assert_eq!(corner, CREAM, "the paper's colour");
        assert_eq!(&drawing.reference.data[0..3], CREAM);
    }

    #[test]
    fn without_pens_a_mark_is_the_strokes_width_on_white() {
        let (drawing, _) = drawn(&plan(None));
        assert!(inked_rows(&drawing.image, [255; 3]) <= 2);
        assert_eq!(&drawing.image.data[0..3], &[255, 255, 255]);
    }
}
