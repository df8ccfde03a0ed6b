//! `ld-cli export`: a plan as layered SVG (vpype, AxiDraw, Inkscape) and as G-code (GRBL,
//! Marlin), each with a drawing-time estimate.

use std::path::PathBuf;

use clap::{Args, ValueEnum};
use serde_json::json;

use ld_core::atomic::write_bytes;
use ld_core::gcode::{Profile, plan_to_gcode};
use ld_core::plan_io::read_plan_within;
use ld_core::plotter::{Motion, PaperFit, estimate, parse_size};
use ld_core::svg::{SvgLayers, plan_to_svg};

use crate::{BadInput, print_json};

/// Grouping of strokes by pen: `SvgLayers` with a help text per choice (clap's names are
/// `SvgLayers`' names; a test checks).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PenOrder {
    /// One layer per pen colour (fewest pen changes).
    ByColor,
    /// The plan's exact order across colours (a pause at every pen swap).
    Exact,
}

impl From<PenOrder> for SvgLayers {
    fn from(order: PenOrder) -> Self {
        match order {
            PenOrder::ByColor => SvgLayers::ByColor,
            PenOrder::Exact => SvgLayers::Exact,
        }
    }
}

/// Arguments of `ld-cli export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The plan to export (plan.mcap or plan.json).
    pub plan: PathBuf,
    /// Write a layered SVG here.
    #[arg(long)]
    pub svg: Option<PathBuf>,
    /// Write G-code here.
    #[arg(long)]
    pub gcode: Option<PathBuf>,
    /// G-code profile: grbl-servo, grbl-z, marlin, or the path of a profile file.
    #[arg(long, default_value = "grbl-servo")]
    pub profile: String,
    /// Paper size, e.g. 160x200mm, 21x29.7cm, 8.5x11in (default: the paper a plan drawn with
    /// --pens was planned for; else 160 mm wide, the canvas' aspect).
    #[arg(long)]
    pub size: Option<String>,
    /// Blank margin on every side of the paper, mm.
    #[arg(long, default_value_t = 0.0)]
    pub margin_mm: f64,
    /// Stroke grouping for both exports.
    #[arg(long, value_enum, default_value_t = PenOrder::ByColor)]
    pub pen_order: PenOrder,
    /// Pen-down speed assumed by the SVG's time estimate (mm/s).
    #[arg(long, default_value_t = Motion::default().draw_mm_s)]
    pub draw_speed_mm_s: f64,
    /// Pen-up speed assumed by the SVG's time estimate (mm/s).
    #[arg(long, default_value_t = Motion::default().travel_mm_s)]
    pub travel_speed_mm_s: f64,
    #[command(flatten)]
    pub limits: crate::limit_args::LimitArgs,
    /// Print one JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
}

/// Runs `ld-cli export`.
pub fn run_export(args: &ExportArgs) -> anyhow::Result<()> {
    if args.svg.is_none() && args.gcode.is_none() {
        return Err(
            BadInput("nothing to export: give --svg FILE and/or --gcode FILE".into()).into(),
        );
    }
    for (name, v) in [
        ("--draw-speed-mm-s", args.draw_speed_mm_s),
        ("--travel-speed-mm-s", args.travel_speed_mm_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(BadInput(format!("{name} must be a positive speed, got {v}")).into());
        }
    }
    let plan = read_plan_within(&args.plan, &args.limits.limits())?;
    let paper = args.size.as_deref().map(parse_size).transpose()?;
    let fit = PaperFit::of_plan(&plan, paper, args.margin_mm)?;
    let profile = args
        .gcode
        .as_ref()
        .map(|_| Profile::load(&args.profile))
        .transpose()?;
    let layers = SvgLayers::from(args.pen_order);
    // The SVG's layer layout defines the stroke order for both exports.
    let (svg_text, svg_summary) = plan_to_svg(&plan, &fit, layers);
    let mut summary = json!({
        "plan": args.plan.display().to_string(),
        "paper_mm": [fit.paper_width_mm, fit.paper_height_mm],
        "mm_per_px": fit.mm_per_px,
        "pen_order": layers.name(),
    });
    // Produce everything before writing anything, then write each file atomically.
    let mut files: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    if let Some(path) = &args.svg {
        let motion = Motion {
            draw_mm_s: args.draw_speed_mm_s,
            travel_mm_s: args.travel_speed_mm_s,
            ..Motion::default()
        };
        let est = estimate(&plan, &fit, &svg_summary.order, &motion);
        summary["svg"] = json!({"path": path.display().to_string(), "layers": svg_summary.layers, "paths": svg_summary.paths,
            "pen_changes": svg_summary.pen_changes, "estimate": est, "assumed_motion": motion});
        files.push((path.clone(), svg_text.into_bytes()));
    }
    if let (Some(path), Some(profile)) = (&args.gcode, &profile) {
        let (text, g) = plan_to_gcode(&plan, &fit, profile, &svg_summary.order);
        let est = estimate(&plan, &fit, &svg_summary.order, &profile.motion());
        summary["gcode"] = json!({"path": path.display().to_string(), "profile": g.profile, "strokes": g.strokes,
            "pen_changes": g.pen_changes, "lines": g.lines, "estimate": est});
        files.push((path.clone(), text.into_bytes()));
    }
    if let Some(dir) = files
        .iter()
        .filter_map(|(p, _)| p.parent())
        .find(|d| !d.as_os_str().is_empty() && !d.is_dir())
    {
        return Err(BadInput(format!("folder {} does not exist", dir.display())).into());
    }
    for (path, bytes) in &files {
        write_bytes(path, bytes)?;
    }
    if args.json {
        print_json(&summary);
    } else {
        for kind in ["svg", "gcode"] {
            if let Some(v) = summary.get(kind) {
                let secs = v["estimate"]["seconds"].as_f64().unwrap_or(0.0);
                eprintln!(
                    "{kind}: {} ({} pen changes, about {:.0} min to draw)",
                    v["path"].as_str().unwrap_or(""),
                    v["pen_changes"],
                    secs / 60.0
                );
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pen_orders_are_spelt_as_svg_layers() {
        for order in PenOrder::value_variants() {
            let clap_name = order.to_possible_value().map(|v| v.get_name().to_owned());
            assert_eq!(
                clap_name.as_deref(),
                Some(SvgLayers::from(*order).name()),
                "{order:?}"
            );
        }
        assert_eq!(PenOrder::value_variants().len(), SvgLayers::ALL.len());
    }
}
