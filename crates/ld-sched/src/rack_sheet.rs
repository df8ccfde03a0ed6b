//! The rack sheet: which pen goes into which slot of which arm's rack for a run, printable as
//! `rack.md` and `rack.svg` and listed in run_summary.json (`racks`).
//!
//! A pen sits in the slot of its index among the plan's pens ([`Plan::pen_indices`]; the
//! palette colour in a plan of one width), in each arm's own rack; an arm's sheet lists the
//! pens that arm draws with, by slot, with the pen's name (a plan drawn with the user's pens),
//! colour, width and how many strokes it draws. A slot no stroke of the arm needs stays empty.

use std::fmt::Write as _;

use ld_core::Plan;
use ld_kin::{PerArm, Side};
use serde::Serialize;

use crate::timeline::{Activity, Timeline};

/// One filled slot of an arm's rack.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RackSlot {
    /// The slot (0 = the first along the rack's x axis): the pen's index among the plan's pens.
    pub slot: usize,
    /// The pen's name in the pen file; `None` for a plan drawn without the user's pens.
    pub name: Option<String>,
    /// The pen's colour.
    pub rgb: [u8; 3],
    /// The pen's tip width on paper, mm (plans drawn with the user's pens).
    pub width_mm: Option<f64>,
    /// The pen's width at the plan's scale, px.
    pub width_px: f32,
    /// Strokes this arm draws with it.
    pub strokes: usize,
}

impl RackSlot {
    /// The pen as a person loading the rack reads it: its name, or its colour and width.
    pub fn label(&self) -> String {
        let [r, g, b] = self.rgb;
        let width = match self.width_mm {
            Some(mm) => format!("{mm} mm"),
            None => format!("{} px", self.width_px),
        };
        match &self.name {
            Some(name) => format!("{name} (#{r:02x}{g:02x}{b:02x}, {width})"),
            None => format!("#{r:02x}{g:02x}{b:02x} ({width})"),
        }
    }
}

/// Each arm's filled slots, by slot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RackSheet {
    /// The slots each arm's rack holds pens in.
    pub arms: PerArm<Vec<RackSlot>>,
}

impl RackSheet {
    /// The sheet of a run of `plan` scheduled as `timeline`.
    pub fn of(plan: &Plan, timeline: &Timeline) -> Self {
        let pens = plan.pens();
        let pen_of = plan.pen_indices();
        let arms = PerArm::from_fn(|side| {
            let mut strokes = vec![0usize; pens.len()];
            for seg in &timeline.arm(side).segments {
                if let Activity::Stroke { stroke } = seg.activity
                    && let Some(count) = pen_of.get(stroke).and_then(|&p| strokes.get_mut(p))
                {
                    *count += 1;
                }
            }
            pens.iter()
                .zip(&strokes)
                .enumerate()
                .filter(|(_, (_, n))| **n > 0)
                .map(|(slot, (pen, &n))| RackSlot {
                    slot,
                    name: pen.name.clone(),
                    rgb: pen
                        .rgb
                        .or_else(|| plan.meta.palette.get(pen.color).copied())
                        .unwrap_or([0; 3]),
                    width_mm: pen.width_mm,
                    width_px: pen.width_px,
                    strokes: n,
                })
                .collect()
        });
        Self { arms }
    }

    /// `rack.md`: a table per arm of slot, pen and strokes.
    pub fn to_markdown(&self) -> String {
        let mut out = String::from(
            "# Rack\n\nWhich pen goes into which slot of each arm's rack (slot 1 is the first \
             along the rack). Load the pens before the run; an empty slot stays empty.\n",
        );
        for side in Side::BOTH {
            let _ = write!(out, "\n## {side} arm\n\n");
            let slots = &self.arms[side];
            if slots.is_empty() {
                out.push_str("No pen: this arm draws nothing.\n");
                continue;
            }
            out.push_str("| slot | pen | strokes |\n|---|---|---|\n");
            for s in slots {
                let _ = writeln!(out, "| {} | {} | {} |", s.slot + 1, s.label(), s.strokes);
            }
        }
        out
    }

    /// `rack.svg`: each arm's rack as a row of slots, a filled slot drawn in its pen's colour
    /// with its number and the pen beside it, to print and lay next to the racks.
    pub fn to_svg(&self) -> String {
        const ROW_MM: f64 = 9.0;
        const TITLE_MM: f64 = 10.0;
        const WIDTH_MM: f64 = 180.0;
        let rows: usize = Side::BOTH.iter().map(|&s| self.arms[s].len().max(1)).sum();
        let height_mm = 2.0 * TITLE_MM + rows as f64 * ROW_MM + 10.0;
        let mut out = format!(
            "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{WIDTH_MM}mm\" \
             height=\"{height_mm}mm\" viewBox=\"0 0 {WIDTH_MM} {height_mm}\" \
             font-family=\"sans-serif\">\n<rect width=\"100%\" height=\"100%\" fill=\"#ffffff\"/>\n"
        );
        let mut y = 5.0;
        for side in Side::BOTH {
            y += TITLE_MM;
            let _ = writeln!(
                out,
                "<text x=\"5\" y=\"{y:.1}\" font-size=\"6\" font-weight=\"bold\">{side} arm</text>"
            );
            if self.arms[side].is_empty() {
                y += ROW_MM;
                let _ = writeln!(
                    out,
                    "<text x=\"5\" y=\"{y:.1}\" font-size=\"4\">no pen: this arm draws nothing</text>"
                );
            }
            for s in &self.arms[side] {
                y += ROW_MM;
                let [r, g, b] = s.rgb;
                let _ = writeln!(
                    out,
                    "<circle cx=\"10\" cy=\"{:.1}\" r=\"3.5\" fill=\"#{r:02x}{g:02x}{b:02x}\" \
                     stroke=\"#000000\" stroke-width=\"0.3\"/>\n<text x=\"17\" y=\"{y:.1}\" \
                     font-size=\"4\">slot {}: {} — {} strokes</text>",
                    y - 1.5,
                    s.slot + 1,
                    xml_text(&s.label()),
                    s.strokes
                );
            }
        }
        out.push_str("</svg>\n");
        out
    }
}

/// `text` with XML's special characters escaped (pen names are the user's).
fn xml_text(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::*;
    use crate::testing::{plan, scheduled};

    #[test]
    fn every_stroke_is_counted_once_in_the_rack_of_the_arm_that_draws_it() {
        let (plan, run) = (plan(), scheduled());
        let sheet = RackSheet::of(plan, &run.schedule.timeline);
        let counted: usize = Side::BOTH
            .iter()
            .flat_map(|&s| sheet.arms[s].iter().map(|slot| slot.strokes))
            .sum();
        assert_eq!(counted, plan.strokes.len());
        let pen_of = plan.pen_indices();
        for side in Side::BOTH {
            for slot in &sheet.arms[side] {
                let drawn = run
                    .schedule
                    .timeline
                    .arm(side)
                    .segments
                    .iter()
                    .filter(|seg| match seg.activity {
                        Activity::Stroke { stroke } => pen_of[stroke] == slot.slot,
                        _ => false,
                    })
                    .count();
                assert_eq!(slot.strokes, drawn, "{side} slot {}", slot.slot);
                assert_eq!(slot.rgb, plan.meta.palette[slot.slot]);
            }
        }
    }

    #[test]
    fn the_printed_sheets_name_each_slot_and_escape_pen_names() {
        let mut slot = RackSlot {
            slot: 2,
            name: Some("red & <bold>".into()),
            rgb: [200, 10, 10],
            width_mm: Some(0.8),
            width_px: 2.5,
            strokes: 7,
        };
        let sheet = RackSheet {
            arms: PerArm::new(vec![slot.clone()], vec![]),
        };
        let md = sheet.to_markdown();
        assert!(
            md.contains("| 3 | red & <bold> (#c80a0a, 0.8 mm) | 7 |"),
            "{md}"
        );
        assert!(md.contains("## right arm\n\nNo pen"), "{md}");
        let svg = sheet.to_svg();
        assert!(svg.contains("slot 3: red &amp; &lt;bold&gt; (#c80a0a, 0.8 mm) — 7 strokes"));
        assert!(svg.contains("fill=\"#c80a0a\""));
        assert!(!svg.contains("<bold>"));
        slot.name = None;
        slot.width_mm = None;
        assert_eq!(slot.label(), "#c80a0a (2.5 px)");
    }
}
