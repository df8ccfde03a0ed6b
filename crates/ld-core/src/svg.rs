//! Layered SVG for pen plotters (vpype, AxiDraw, Inkscape): physical size in mm with a matching
//! viewBox, one Inkscape layer per pen, paths in drawing order, and a `%` documentation layer
//! (which AxiDraw never plots) holding the plan's parameters.
//!
//! Each layer's `<g>` carries the pen's `stroke` and `stroke-width` and its paths none of
//! their own (in a plan of one pen per width), so that `vpype read` gives the layer
//! `vp_color` and `vp_pen_width`; its `inkscape:label` starts with the layer number (vpype
//! takes the layer id from the label's first digits) followed by the pen's name for a plan
//! drawn with the user's pens — stroked at the pen's own `width_mm` — or its colour.

use std::fmt::Write as _;

use serde::Serialize;

use crate::plan::Plan;
use crate::plotter::{PaperFit, hex};

/// How strokes are grouped into layers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SvgLayers {
    /// One layer per pen (colour, and width in a plan of several widths), in order of first
    /// use; inside a layer, drawing order. Fewest pen changes; pens do not interleave in time.
    #[default]
    ByColor,
    /// The exact drawing order across pens: one layer per run of same-pen strokes, each layer
    /// after a pen swap named with AxiDraw's `!` so the plot pauses for the swap.
    Exact,
}

impl SvgLayers {
    /// Every layout, for help texts and the bindings.
    pub const ALL: [SvgLayers; 2] = [SvgLayers::ByColor, SvgLayers::Exact];

    /// The layout's name as the CLI and the bindings spell it (their `pen_order`).
    pub fn name(self) -> &'static str {
        match self {
            SvgLayers::ByColor => "by-color",
            SvgLayers::Exact => "exact",
        }
    }
}

crate::named::named_enum!(SvgLayers, "pen order");

/// What an SVG export holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SvgSummary {
    pub layers: usize,
    pub paths: usize,
    pub pen_changes: usize,
    /// Drawing order of the strokes as the layers lay them out (indices into the plan).
    #[serde(skip)]
    pub order: Vec<usize>,
}

/// Length of the segment that stands for a single-point stroke (a dot).
const DOT_MM: f64 = 0.01;

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn fmt_mm(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// Groups of stroke indices, one per layer, with the layer's pen (an index into
/// [`Plan::pens`]; the colour index in a plan of one width).
fn layers(plan: &Plan, mode: SvgLayers) -> Vec<(usize, Vec<usize>)> {
    let mut out: Vec<(usize, Vec<usize>)> = Vec::new();
    let pens = plan.pen_indices();
    match mode {
        SvgLayers::ByColor => {
            for (i, &pen) in pens.iter().enumerate() {
                match out.iter_mut().find(|(c, _)| *c == pen) {
                    Some((_, v)) => v.push(i),
                    None => out.push((pen, vec![i])),
                }
            }
        }
        SvgLayers::Exact => {
            for (i, &pen) in pens.iter().enumerate() {
                match out.last_mut() {
                    Some((c, v)) if *c == pen => v.push(i),
                    _ => out.push((pen, vec![i])),
                }
            }
        }
    }
    out
}

/// Writes the SVG document for `plan` on the paper `fit`.
pub fn plan_to_svg(plan: &Plan, fit: &PaperFit, mode: SvgLayers) -> (String, SvgSummary) {
    let (pw, ph) = (fmt_mm(fit.paper_width_mm), fmt_mm(fit.paper_height_mm));
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<?xml version="1.0" encoding="UTF-8" standalone="no"?>"#
    );
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" xmlns:inkscape="http://www.inkscape.org/namespaces/inkscape" version="1.1" width="{pw}mm" height="{ph}mm" viewBox="0 0 {pw} {ph}">"#
    );
    let mut params = serde_json::json!({
        "generator": "layered-depth",
        "plan_version": plan.meta.version,
        "n": plan.meta.n, "k": plan.meta.k, "seed": plan.meta.seed, "order": plan.meta.order,
        "canvas_px": [plan.meta.canvas.width_px, plan.meta.canvas.height_px],
        "mm_per_px": fit.mm_per_px,
        "layers": mode,
        "parameters": plan.meta.parameters,
        "palette": plan.meta.palette.iter().map(|c| hex(*c)).collect::<Vec<_>>(),
    });
    if !plan.meta.pens.is_empty() {
        params["pens"] = serde_json::json!(plan.meta.pens);
    }
    let _ = writeln!(
        s,
        "  <title>layered-depth plan: {} strokes, {} colours</title>",
        plan.strokes.len(),
        plan.meta.palette.len()
    );
    let _ = writeln!(
        s,
        r#"  <g inkscape:groupmode="layer" inkscape:label="% layered-depth plan parameters" id="doc" style="display:none">"#
    );
    let _ = writeln!(s, "    <desc>{}</desc>", escape(&params.to_string()));
    let _ = writeln!(s, "  </g>");

    let groups = layers(plan, mode);
    let pens = plan.pens();
    let mut order = Vec::with_capacity(plan.strokes.len());
    let mut paths = 0;
    for (n, (pen, members)) in groups.iter().enumerate() {
        let color = members.first().map_or(0, |&i| plan.strokes[i].color);
        let rgb = plan.meta.palette.get(color).copied().unwrap_or([0, 0, 0]);
        let pause = if mode == SvgLayers::Exact && n > 0 {
            "!"
        } else {
            ""
        };
        let listed = pens.get(*pen).filter(|_| !plan.meta.pens.is_empty());
        // A pen of the user's keeps its own width; any other pen is its px at the fit.
        let own_mm = listed.and_then(|p| p.name.as_ref().and(p.width_mm));
        let width = own_mm.unwrap_or_else(|| {
            members.first().map_or(1.0, |&i| {
                f64::from(plan.strokes[i].width_px) * fit.mm_per_px
            })
        });
        // A plan of several widths names each layer's pen width too; the user's pens go by
        // their names.
        let label = match listed {
            Some(p) => match &p.name {
                Some(name) => escape(name),
                None => format!("{} {}mm", hex(rgb), fmt_mm(width)),
            },
            None => hex(rgb),
        };
        let _ = writeln!(
            s,
            r#"  <g inkscape:groupmode="layer" inkscape:label="{pause}{} {label}" id="layer{}" fill="none" stroke="{}" stroke-width="{}" stroke-linecap="round" stroke-linejoin="round">"#,
            n + 1,
            n + 1,
            hex(rgb),
            fmt_mm(width)
        );
        for &i in members {
            let st = &plan.strokes[i];
            let mut d = String::new();
            for (j, p) in st.points.iter().enumerate() {
                let (x, y) = fit.to_mm(*p);
                let _ = write!(
                    d,
                    "{}{},{}",
                    if j == 0 { "M" } else { " L" },
                    fmt_mm(x),
                    fmt_mm(y)
                );
            }
            if st.points.len() == 1 {
                // A dot: a 0.01 mm segment, so that tools which drop zero-length paths
                // (vpype does) still lower the pen here.
                let (x, y) = fit.to_mm(st.points[0]);
                let _ = write!(d, " L{},{}", fmt_mm(x + DOT_MM), fmt_mm(y));
            }
            let w = f64::from(st.width_px) * fit.mm_per_px;
            if own_mm.is_none() && (w - width).abs() > 1e-9 {
                let _ = writeln!(
                    s,
                    r#"    <path id="s{}" stroke-width="{}" d="{d}"/>"#,
                    st.index,
                    fmt_mm(w)
                );
            } else {
                let _ = writeln!(s, r#"    <path id="s{}" d="{d}"/>"#, st.index);
            }
            paths += 1;
            order.push(i);
        }
        let _ = writeln!(s, "  </g>");
    }
    let _ = writeln!(s, "</svg>");
    let pen_changes = groups.windows(2).filter(|w| w[0].0 != w[1].0).count();
    (
        s,
        SvgSummary {
            layers: groups.len(),
            paths,
            pen_changes,
            order,
        },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{CanvasSize, PLAN_VERSION, PlanMeta, PlanParams, Stroke};

    pub(crate) fn tiny_plan() -> Plan {
        let mk = |i: usize, c: usize, pts: Vec<[f32; 2]>| Stroke {
            index: i,
            points: pts,
            width_px: 6.0,
            color: c,
            rgb: [0; 3],
            segment: 1,
            frame: 0,
            depth_bin: 0,
        };
        Plan {
            meta: PlanMeta {
                version: PLAN_VERSION,
                canvas: CanvasSize {
                    width_px: 100,
                    height_px: 50,
                },
                palette: vec![[255, 0, 0], [0, 0, 255]],
                n: 4,
                k: Some(2),
                seed: 0,
                order: crate::Order::Layered,
                parameters: PlanParams::default(),
                scene: serde_json::json!({}),
                predictions: vec![],
                pens: vec![],
                fit: None,
                overdraw_cap: None,
            },
            strokes: vec![
                mk(0, 1, vec![[0.0, 0.0], [10.0, 0.0]]),
                mk(1, 0, vec![[20.0, 20.0], [30.0, 25.0], [40.0, 20.0]]),
                mk(2, 1, vec![[50.0, 10.0]]),
                mk(3, 1, vec![[100.0, 50.0], [90.0, 40.0]]),
            ],
        }
    }

    #[test]
    fn by_colour_layers_in_order_of_first_use() {
        let plan = tiny_plan();
        let fit = PaperFit::new(100, 50, Some((200.0, 100.0)), 0.0).unwrap();
        let (svg, sum) = plan_to_svg(&plan, &fit, SvgLayers::ByColor);
        assert_eq!((sum.layers, sum.paths, sum.pen_changes), (2, 4, 1));
        assert_eq!(sum.order, vec![0, 2, 3, 1]);
        assert!(svg.contains(r#"width="200mm" height="100mm" viewBox="0 0 200 100""#));
        assert!(
            svg.contains(r##"inkscape:label="1 #0000ff""##)
                && svg.contains(r##"inkscape:label="2 #ff0000""##)
        );
        assert!(svg.contains(r#"inkscape:label="% layered-depth plan parameters""#));
        assert!(
            svg.contains(r#"d="M200,100 L180,80""#),
            "px scaled to mm: {svg}"
        );
        assert!(svg.contains(r#"stroke-width="12""#));
    }

    #[test]
    fn exact_mode_keeps_the_order_and_pauses_at_swaps() {
        let plan = tiny_plan();
        let fit = PaperFit::new(100, 50, None, 0.0).unwrap();
        let (svg, sum) = plan_to_svg(&plan, &fit, SvgLayers::Exact);
        assert_eq!((sum.layers, sum.paths, sum.pen_changes), (3, 4, 2));
        assert_eq!(sum.order, vec![0, 1, 2, 3]);
        assert!(svg.contains(r##"inkscape:label="1 #0000ff""##));
        assert!(svg.contains(r##"inkscape:label="!2 #ff0000""##));
        assert!(svg.contains(r##"inkscape:label="!3 #0000ff""##));
    }
}
