//! `ld-cli plan` (one scene or photo, or a folder of them as jobs of [`crate::batch`]) and
//! `ld-cli inspect`.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use serde::Serialize;
use serde_json::json;

use ld_core::artifacts::{write_order_gif, write_png, write_snapshots};
use ld_core::atomic::write_bytes;
use ld_core::coverage::{AutoCount, Coverage, WARN_BARE_SHARE, plan_scene_auto};
use ld_core::metrics::{mae, ssim};
use ld_core::overdraw::OverdrawMap;
use ld_core::pen_file::PenFile;
use ld_core::pens::set_pen_widths;
use ld_core::plan_io::{write_plan_json, write_plan_mcap};
use ld_core::plotter::{Motion, PaperFit, estimate, parse_size};
use ld_core::strokes::StrokeMethod;
use ld_core::svg::{SvgLayers, plan_to_svg};
use ld_core::{
    CellOrder, ColorSpace, CoreError, Order, Painting, PaletteWeights, PlanParams, Scene, Stage,
    plan_scene,
};

use crate::batch::{InputKind, Summary, fmt, list_inputs, output_folder, run_jobs};
use crate::limit_args::LimitArgs;
use crate::outdir::{OutputLock, Staging};
use crate::perception::PerceptionArgs;
use crate::progress::bar;
use crate::{BadInput, print_json};

/// Arguments of `ld-cli plan`.
#[derive(Debug, Args)]
pub struct PlanCmd {
    #[command(flatten)]
    pub plan: PlanArgs,
    /// Output folder.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Print one JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// For a folder of photos / scenes: how many to plan at once (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// What to plan and how: shared by `plan` and `run`.
#[derive(Debug, Args, Clone)]
pub struct PlanArgs {
    /// A photo (runs the perception sidecar, keeping OUTDIR/scene.npz) or a scene.npz; for
    /// `plan`, also a folder of them (each planned into OUTDIR/<name>/, see `--jobs`).
    pub input: Option<PathBuf>,
    /// A scene.npz to plan (contract 1: from the perception sidecar or made by hand).
    #[arg(long, conflicts_with = "input")]
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub perception: PerceptionArgs,
    #[command(flatten)]
    pub params: ParamArgs,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Skip order.gif (the slowest output to encode).
    #[arg(long)]
    pub no_gif: bool,
}

/// A stroke count: a number, or `auto` (the count that covers the picture at the pens'
/// width, `ld_core::coverage::plan_scene_auto`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StrokeCount {
    Auto,
    Exactly(usize),
}

impl fmt::Display for StrokeCount {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            StrokeCount::Auto => f.write_str("auto"),
            StrokeCount::Exactly(n) => write!(f, "{n}"),
        }
    }
}

impl FromStr for StrokeCount {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.trim().eq_ignore_ascii_case("auto") {
            return Ok(StrokeCount::Auto);
        }
        s.trim()
            .parse()
            .map(StrokeCount::Exactly)
            .map_err(|_| format!("'{s}' is neither a number of strokes nor auto"))
    }
}

/// The planner's parameters as flags, each field named as its `PlanParams` field: they
/// become a `PlanParams` through serde, those not given keeping `PlanParams::default()`.
#[derive(Debug, Clone, Args, Serialize)]
pub struct ParamArgs {
    /// Number of strokes N, or `auto`: the count whose strokes leave at most 5 % of the
    /// picture bare at the pens' width (several plans are made to find it).
    #[arg(short = 'n', long = "strokes", default_value_t = StrokeCount::Exactly(PlanParams::default().n))]
    #[serde(skip)]
    pub n: StrokeCount,
    /// Palette size k (1–256); without it strokes keep their sampled colour. With --pens:
    /// at most k of the pens (all of them without -k).
    #[arg(short = 'k', long = "colors")]
    pub k: Option<usize>,
    /// The pens you own: a pen file (pens.toml: [[pen]] with name, color, width_mm) or one
    /// of vpype's pen configurations as FILE.toml:NAME (e.g. ~/.vpype.toml:mypens). The
    /// palette is at most k of them chosen for the photo; each stroke has its pen's colour
    /// and width at the plan's scale (see --paper); the painting is on the file's paper.
    #[arg(long, value_name = "FILE[:NAME]", conflicts_with_all = ["width_px", "widths"])]
    #[serde(skip)]
    pub pens: Option<String>,
    /// The paper the picture is fitted inside for --pens, e.g. 160x200mm, 21x29.7cm
    /// (default: the cell's canvas, 160x200mm): the pens' widths in mm become px at its scale.
    #[arg(long, value_name = "WxH", requires = "pens")]
    #[serde(skip)]
    pub paper: Option<String>,
    /// Drawing order: layered (the paper's), interleaved, random, scanline, coarse-to-fine.
    #[arg(long, default_value_t = PlanParams::default().order)]
    pub order: Order,
    /// Seed for k-means and the random orders.
    #[arg(long, default_value_t = PlanParams::default().seed)]
    pub seed: u64,
    /// Colour space for the palette and colour snapping.
    #[arg(long, default_value_t = PlanParams::default().color_space)]
    pub color_space: ColorSpace,
    /// What the palette (k-means, its refits, the choice of --pens) weighs each pixel by:
    /// subject (the things' pixels more, the more where colourful or on an edge) or plain
    /// (the paper's k-means, every pixel the same).
    #[arg(long, default_value_t = PlanParams::default().palette_weights)]
    pub palette_weights: PaletteWeights,
    /// Stroke width in px (the paper's is 6).
    #[arg(long)]
    pub width_px: Option<f32>,
    /// A pen set instead of one width: widths in canvas px, e.g. 16,6 (a `px` suffix is
    /// allowed). The broad pens block in the first strokes of each prediction, the fine ones
    /// draw its detail; `--widths 6` is `--width-px 6`.
    #[arg(long, value_name = "PX,PX,...", conflicts_with = "width_px")]
    #[serde(skip)]
    pub widths: Option<String>,
    /// Minimum stroke length in px.
    #[arg(long)]
    pub min_length_px: Option<f32>,
    /// Maximum stroke length in px.
    #[arg(long)]
    pub max_length_px: Option<f32>,
    /// Curvature filter in [0, 1]: 1 follows the image freely, lower values make straighter strokes.
    #[arg(long)]
    pub curvature: Option<f32>,
    /// Blur (Gaussian sigma, px) of the reference image stroke colours are sampled from.
    #[arg(long)]
    pub blur_sigma_px: Option<f32>,
    /// Blur (Gaussian sigma, px) of the luminance whose gradient directs the strokes.
    #[arg(long)]
    pub gradient_sigma_px: Option<f32>,
    /// Bins of the depth histogram (Algorithm 1).
    #[arg(long)]
    pub depth_bins: Option<usize>,
    /// Grid cells per side for ordering inside a frame (the paper's 5).
    #[arg(long)]
    pub grid: Option<usize>,
    /// Outline layers per thing drawn first by the interleaved order.
    #[arg(long)]
    pub interleave_layers: Option<usize>,
    /// Draw each depth frame colour by colour: far fewer pen changes, frames kept.
    #[arg(long)]
    pub group_colors: bool,
    /// Order inside a grid cell of a frame: tour (near strokes that continue each other) or
    /// raster (the paper's row-by-row rule).
    #[arg(long, default_value_t = PlanParams::default().cell_order)]
    pub cell_order: CellOrder,
    /// Strokes: fitted (each earns its place by lowering the painting error) or plain (the
    /// paper's: colour sampled at the seed, always kept).
    #[arg(long, default_value_t = PlanParams::default().stroke_method)]
    pub stroke_method: StrokeMethod,
    /// Refinement passes over the fitted strokes (0: none).
    #[arg(long, default_value_t = PlanParams::default().refine_passes)]
    pub refine_passes: usize,
    /// Wall-time cap of refinement in seconds, > 0 (a safety net; the passes bound it first).
    #[arg(long, default_value_t = PlanParams::default().refine_seconds)]
    pub refine_seconds: f32,
    /// Most passes of the pen over any point of the paper (so that it does not tear): strokes
    /// that would pass more often are shortened or dropped (default: no cap).
    #[arg(long)]
    pub max_overdraw: Option<u32>,
}

impl ParamArgs {
    /// The planner parameters these flags ask for (not yet checked against their ranges).
    pub fn params(&self) -> anyhow::Result<PlanParams> {
        let mut given = serde_json::to_value(self).context("planner flags")?;
        if let Some(flags) = given.as_object_mut() {
            // A flag not given (and `-k` absent) keeps the planner's default.
            flags.retain(|_, v| !v.is_null());
        }
        let mut params: PlanParams =
            serde_json::from_value(given).context("planner flags as PlanParams")?;
        if let StrokeCount::Exactly(n) = self.n {
            params.n = n;
        }
        if let Some(spec) = &self.pens {
            params.pens = Some(PenFile::load(&expand_home(spec))?);
        }
        if let Some(paper) = &self.paper {
            let (w, h) = parse_size(paper).map_err(|e| match e {
                CoreError::InvalidParameter { reason, .. } => BadInput(format!("--paper {reason}")),
                other => BadInput(format!("--paper: {other}")),
            })?;
            params.paper_mm = Some([w, h]);
        }
        if let Some(list) = &self.widths {
            let widths = parse_widths_px(list)?;
            set_pen_widths(&mut params, &widths).map_err(|e| match e {
                CoreError::InvalidParameter { reason, .. } => {
                    BadInput(format!("--widths {reason}"))
                }
                other => BadInput(format!("--widths: {other}")),
            })?;
        }
        Ok(params)
    }
}

/// `~/…` with the home folder in place of `~` (for `--pens ~/.vpype.toml:NAME` where the
/// shell left the `~`).
pub(crate) fn expand_home(spec: &str) -> String {
    match (spec.strip_prefix("~/"), std::env::var_os("HOME")) {
        (Some(rest), Some(home)) => Path::new(&home).join(rest).display().to_string(),
        _ => spec.to_string(),
    }
}

/// The widths of `--widths`: numbers of canvas px separated by commas, each optionally ending
/// in `px` (the unit of `--width-px`; the plan is drawn in canvas pixels and its size on paper
/// is chosen later, by `export --paper` or the cell in `run`, so `mm` is refused). Which
/// widths make a pen set is ld-core's rule (`pens::set_pen_widths`).
fn parse_widths_px(list: &str) -> Result<Vec<f32>, BadInput> {
    if list.trim().is_empty() {
        return Ok(Vec::new());
    }
    list.split(',')
        .map(|item| {
            let item = item.trim();
            if item.to_ascii_lowercase().ends_with("mm") {
                return Err(BadInput(format!(
                    "--widths takes canvas pixels (e.g. 16,6), got '{item}': a plan's size on paper is set later (export --paper, the cell in run)"
                )));
            }
            let number = item.strip_suffix("px").unwrap_or(item).trim();
            number.parse::<f32>().map_err(|_| {
                BadInput(format!(
                    "--widths takes widths in px separated by commas, got '{item}'"
                ))
            })
        })
        .collect()
}

/// The message for a `plan` without anything to plan.
const NOTHING_TO_PLAN: &str = "give a photo, or a scene with --scene scene.npz";

/// What planning produced, for callers that go on (e.g. `ld-cli run`).
#[derive(Debug)]
pub struct Planned {
    pub scene: Scene,
    pub painting: Painting,
    /// The `--json` summary of the planning step.
    pub summary: serde_json::Value,
}

/// Loads (or perceives) the scene, plans it and writes every `plan` output into `staging`.
/// `out` is the final output folder, for the paths in the summary.
pub fn plan_into(
    args: &PlanArgs,
    staging: &Staging,
    out: &Path,
    interactive: bool,
) -> anyhow::Result<Planned> {
    let t0 = Instant::now();
    let (scene, mut perception) = load_scene(args, staging, interactive)?;
    if let Some(path) = perception.get_mut("scene") {
        // The sidecar wrote into the staging folder: name the scene where it ends up.
        *path = json!(out.join("scene.npz").display().to_string());
    }
    let params = args.params.params()?;
    match args.params.n {
        // -n auto chooses a count the scene has pixels for.
        StrokeCount::Auto => params.validate()?,
        StrokeCount::Exactly(_) => params.validate_for(scene.pixel_count())?,
    }
    let t_read = t0.elapsed();

    let seeds_bar = bar(interactive, 1, "seeds");
    let strokes_bar = bar(interactive, params.n as u64, "strokes");
    let t1 = Instant::now();
    let mut progress = |stage, done, total| match stage {
        Stage::Seeds => {
            seeds_bar.set_length(total as u64);
            seeds_bar.set_position(done as u64);
        }
        Stage::Strokes => {
            strokes_bar.set_length(total as u64);
            strokes_bar.set_position(done as u64);
        }
        Stage::Render => strokes_bar.set_message("rendering"),
    };
    let (painting, auto) = match args.params.n {
        StrokeCount::Exactly(_) => (plan_scene(&scene, &params, &mut progress)?, None),
        StrokeCount::Auto => {
            let (painting, _, auto) = plan_scene_auto(&scene, &params, &mut progress)?;
            (painting, Some(auto))
        }
    };
    seeds_bar.finish_and_clear();
    strokes_bar.finish_and_clear();
    let t_plan = t1.elapsed();

    let t2 = Instant::now();
    let plan = &painting.plan;
    let (w, h) = (scene.width_px, scene.height_px);
    // The outputs are independent: order.gif and plan.svg on a second thread, the rest and
    // the quality figures on this one.
    let fit = PaperFit::of_plan(plan, None, 0.0)?;
    let (on_second, on_this) = std::thread::scope(|scope| {
        let second = scope.spawn(|| -> anyhow::Result<_> {
            if !args.no_gif {
                write_order_gif(plan, &staging.path("order.gif"))?;
            }
            let (svg, layout) = plan_to_svg(plan, &fit, SvgLayers::ByColor);
            write_bytes(&staging.path("plan.svg"), svg.as_bytes())?;
            // The drawing time as `ld-cli export --svg` estimates it, in the SVG's order.
            Ok(estimate(plan, &fit, &layout.order, &Motion::default()))
        });
        let this = (|| -> anyhow::Result<_> {
            write_png(&painting.image, &staging.path("painting.png"))?;
            let shots =
                write_snapshots(&painting.snapshots, plan.meta.n, &staging.path("progress"))?;
            write_plan_mcap(plan, &staging.path("plan.mcap"))?;
            write_plan_json(plan, &staging.path("plan.json"))?;
            let overdraw = OverdrawMap::of_strokes(&plan.strokes, w, h);
            write_png(&overdraw.heat_map()?, &staging.path("overdraw.png"))?;
            let quality_mae = mae(&painting.image.data, &scene.image);
            let quality_ssim = ssim(&painting.image.data, &scene.image, w, h);
            Ok((shots, overdraw, quality_mae, quality_ssim))
        })();
        (second.join(), this)
    });
    let drawing = on_second
        .map_err(|_| anyhow::anyhow!("writing order.gif and plan.svg failed (a panic)"))??;
    let (shots, overdraw, quality_mae, quality_ssim) = on_this?;
    let coverage = Coverage::of(plan, &scene.image, &overdraw);
    let t_write = t2.elapsed();
    let warnings = coverage_warning(plan.meta.n, &coverage);

    let white_px = painting
        .image
        .data
        .chunks_exact(3)
        .filter(|p| *p == [255, 255, 255])
        .count();
    let snapshot_files: Vec<String> = shots
        .iter()
        .filter_map(|p| {
            p.file_name()
                .map(|n| format!("progress/{}", n.to_string_lossy()))
        })
        .collect();
    let path_of = |rel: &str| out.join(rel).display().to_string();
    let perceived = staging.path("scene.npz").exists();
    let summary = json!({
        "outdir": out.display().to_string(),
        "scene": if perceived { path_of("scene.npz") } else { args.scene.as_ref().or(args.input.as_ref()).map(|p| p.display().to_string()).unwrap_or_default() },
        "painting": path_of("painting.png"),
        "plan_mcap": path_of("plan.mcap"),
        "plan_json": path_of("plan.json"),
        "plan_svg": path_of("plan.svg"),
        "order_gif": if args.no_gif { serde_json::Value::Null } else { path_of("order.gif").into() },
        "progress": snapshot_files,
        "perception": perception,
        "canvas": {"width_px": w, "height_px": h},
        "n": plan.strokes.len(),
        "k": params.k,
        "palette_size": plan.meta.palette.len(),
        "order": params.order.name(),
        "stroke_method": params.stroke_method.name(),
        "fit": plan.meta.fit,
        "overdraw": overdraw.summary(),
        "overdraw_png": path_of("overdraw.png"),
        "overdraw_cap": plan.meta.overdraw_cap,
        "coverage": coverage,
        "auto_n": auto,
        "warnings": warnings,
        "paper_mm": [fit.paper_width_mm, fit.paper_height_mm],
        "pens": plan.meta.pens,
        "estimate": drawing,
        "assumed_motion": Motion::default(),
        "seed": params.seed,
        "predictions": plan.meta.predictions.len(),
        "frames": plan.strokes.last().map_or(0, |s| s.frame + 1),
        "mean_stroke_length_px": plan.strokes.iter().map(|s| f64::from(s.length_px())).sum::<f64>() / plan.strokes.len().max(1) as f64,
        "mae": quality_mae,
        "ssim": quality_ssim,
        "unpainted_fraction": white_px as f64 / (w * h) as f64,
        "timings_ms": {
            "read": t_read.as_secs_f64() * 1e3,
            "plan": t_plan.as_secs_f64() * 1e3,
            "write": t_write.as_secs_f64() * 1e3,
        },
    });
    Ok(Planned {
        scene,
        painting,
        summary,
    })
}

/// The warning of a plan whose `n` strokes leave more than [`WARN_BARE_SHARE`] of the picture
/// bare (none otherwise), for the summary's `warnings`.
fn coverage_warning(n: usize, coverage: &Coverage) -> Vec<String> {
    if coverage.bare_share > WARN_BARE_SHARE {
        vec![format!(
            "{n} strokes leave {:.1} % of the picture bare at this pen width (-n auto covers it)",
            100.0 * coverage.bare_share
        )]
    } else {
        Vec::new()
    }
}

/// Prints on stderr what `-n auto` chose (the count, what it leaves bare, the counts tried,
/// the drawing time) and the summary's warnings: after the plan is written, so that an error
/// stays the one line on stderr.
pub fn print_warnings(summary: &serde_json::Value) {
    let auto: Option<AutoCount> = serde_json::from_value(summary["auto_n"].clone()).ok();
    if let Some(auto) = auto {
        let tries: Vec<String> = auto
            .tries
            .iter()
            .map(|t| format!("{} strokes {:.1} %", t.n, 100.0 * t.bare_share))
            .collect();
        eprintln!(
            "-n auto: {} strokes leave {:.1} % of the picture bare{} (tried {}); about {:.0} min to draw",
            auto.n,
            100.0
                * summary["coverage"]["bare_share"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            if auto.met { "" } else { ", more than 5 %" },
            tries.join(", "),
            summary["estimate"]["seconds"].as_f64().unwrap_or(f64::NAN) / 60.0
        );
    }
    for w in summary["warnings"].as_array().into_iter().flatten() {
        eprintln!("warning: {}", w.as_str().unwrap_or(""));
    }
}

/// The scene to plan: `--scene`, an `.npz` input, or a photo run through the perception
/// sidecar (its scene kept as `scene.npz` in the output).
fn load_scene(
    args: &PlanArgs,
    staging: &Staging,
    interactive: bool,
) -> anyhow::Result<(Scene, serde_json::Value)> {
    let limits = args.limits.limits();
    let input = match (&args.scene, &args.input) {
        (Some(scene), _) => {
            return Ok((
                Scene::read_npz_within(scene, &limits)?,
                serde_json::Value::Null,
            ));
        }
        (None, Some(input)) => input,
        (None, None) => return Err(BadInput(NOTHING_TO_PLAN.into()).into()),
    };
    if input
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npz"))
    {
        return Ok((
            Scene::read_npz_within(input, &limits)?,
            serde_json::Value::Null,
        ));
    }
    if !input.is_file() {
        return Err(BadInput(format!("photo {} does not exist", input.display())).into());
    }
    let scene_path = staging.path("scene.npz");
    crate::perception::perceive_scene(input, &scene_path, &args.perception, &limits, interactive)
}

/// Runs `ld-cli plan`.
pub fn run_plan(cmd: &PlanCmd, interactive: bool) -> anyhow::Result<()> {
    if cmd.plan.scene.is_none() && cmd.plan.input.is_none() {
        return Err(BadInput(NOTHING_TO_PLAN.into()).into());
    }
    if let Some(dir) = cmd.plan.input.as_ref().filter(|p| p.is_dir()) {
        return plan_folder(cmd, dir, interactive);
    }
    let staging = Staging::new(&cmd.out)?;
    let planned = plan_into(&cmd.plan, &staging, &cmd.out, interactive)?;
    staging.commit()?;
    let s = &planned.summary;
    print_warnings(s);
    if cmd.json {
        print_json(s);
    } else {
        eprintln!(
            "planned {} strokes ({} colours, order {}) in {:.0} ms; MAE {:.1}, SSIM {:.3}",
            s["n"],
            s["palette_size"],
            cmd.plan.params.order,
            s["timings_ms"]["plan"].as_f64().unwrap_or(0.0),
            s["mae"].as_f64().unwrap_or(f64::NAN),
            s["ssim"].as_f64().unwrap_or(f64::NAN)
        );
        eprintln!(
            "coverage: {:.1} % of the picture bare; about {:.0} min to draw on {} x {} mm",
            100.0 * s["coverage"]["bare_share"].as_f64().unwrap_or(f64::NAN),
            s["estimate"]["seconds"].as_f64().unwrap_or(f64::NAN) / 60.0,
            s["paper_mm"][0],
            s["paper_mm"][1]
        );
        eprintln!("painting: {}", s["painting"].as_str().unwrap_or(""));
        eprintln!("plan:     {}", s["plan_mcap"].as_str().unwrap_or(""));
        let cap = &planned.painting.plan.meta.overdraw_cap;
        eprintln!(
            "overdraw: at most {} passes over a point, 99 % of the painted area at most {}{} ({})",
            s["overdraw"]["max_passes"],
            s["overdraw"]["p99_passes"],
            cap.map_or(String::new(), |c| format!(
                "; capped at {}: {} strokes shortened, {} dropped",
                c.max_passes, c.shortened, c.dropped
            )),
            s["overdraw_png"].as_str().unwrap_or("")
        );
    }
    Ok(())
}

/// Arguments of `ld-cli inspect`.
#[derive(Debug, Args)]
pub struct InspectArgs {
    /// The scene.npz to validate.
    #[arg(long)]
    pub scene: PathBuf,
    #[command(flatten)]
    pub limits: LimitArgs,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
}

/// `ld-cli plan DIR -o OUT`: every photo and scene of DIR planned into `OUT/<name>/`.
fn plan_folder(cmd: &PlanCmd, dir: &Path, interactive: bool) -> anyhow::Result<()> {
    let inputs = list_inputs(dir, &[InputKind::Scene, InputKind::Photo])?;
    // Parameters are checked once, before any job starts (the stroke count against each
    // scene's pixels is checked by its job).
    cmd.plan.params.params()?.validate()?;
    output_folder(&cmd.out)?;
    // Held until the folder's summary is written; each input's folder has its own.
    let _lock = OutputLock::acquire(&cmd.out)?;
    let outcomes = run_jobs(inputs, cmd.jobs, interactive, "plan", |input| {
        let mut args = cmd.plan.clone();
        args.input = Some(input.path.clone());
        args.scene = None;
        let out = cmd.out.join(&input.name);
        let staging = Staging::new(&out)?;
        let planned = plan_into(&args, &staging, &out, false)?;
        staging.commit()?;
        Ok(planned.summary)
    })?;
    let summary = Summary::of(
        format!("ld-cli plan {}", dir.display()),
        vec![
            "input", "kind", "strokes", "colours", "MAE", "SSIM", "plan ms", "output",
        ],
        &outcomes,
        |input, s| {
            let cells = vec![
                input.name.clone(),
                input.kind.name().into(),
                s["n"].to_string(),
                s["palette_size"].to_string(),
                fmt(s["mae"].as_f64(), 2),
                fmt(s["ssim"].as_f64(), 4),
                fmt(s["timings_ms"]["plan"].as_f64(), 0),
                s["outdir"].as_str().unwrap_or("").to_string(),
            ];
            let mut row = s.clone();
            row["name"] = input.name.clone().into();
            row["input"] = input.path.display().to_string().into();
            vec![(cells, row)]
        },
    );
    summary.finish(Some(&cmd.out), cmd.json)
}

/// Runs `ld-cli inspect`: validates a scene and describes it.
pub fn run_inspect(args: &InspectArgs) -> anyhow::Result<()> {
    let scene = Scene::read_npz_within(&args.scene, &args.limits.limits())?;
    let summary = scene_summary(&scene, &args.scene);
    if args.json {
        print_json(&summary);
    } else {
        #[allow(clippy::print_stdout)]
        {
            println!(
                "{}",
                serde_json::to_string_pretty(&summary).context("formatting the summary")?
            );
        }
    }
    Ok(())
}

fn scene_summary(scene: &Scene, path: &Path) -> serde_json::Value {
    let preds = ld_core::predictions::ordered_predictions(scene);
    let (dmin, dmax) = scene
        .depth
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), &d| {
            (a.min(d), b.max(d))
        });
    json!({
        "path": path.display().to_string(),
        "width_px": scene.width_px,
        "height_px": scene.height_px,
        "segments": scene.segments.len(),
        "things": scene.segments.iter().filter(|s| s.is_thing).count(),
        "depth_min": dmin,
        "depth_max": dmax,
        "painting_order": preds.iter().map(|p| json!({
            "segment": p.id, "is_thing": p.is_thing, "category": p.category, "score": p.score,
            "area_px": p.area(), "median_depth": p.median_depth,
        })).collect::<Vec<_>>(),
        "meta": scene.meta,
    })
}

#[cfg(test)]
mod tests {
    use clap::Parser;

    use super::*;

    #[derive(Debug, Parser)]
    struct Flags {
        #[command(flatten)]
        params: ParamArgs,
    }

    fn params(args: &[&str]) -> Result<PlanParams, String> {
        let flags = Flags::try_parse_from(std::iter::once("ld-cli").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        flags.params.params().map_err(|e| format!("{e:#}"))
    }

    #[test]
    fn flags_not_given_keep_the_planners_defaults() {
        assert_eq!(params(&[]).unwrap(), PlanParams::default());
    }

    #[test]
    fn every_flag_reaches_its_parameter() {
        let got = params(&[
            "-n",
            "500",
            "-k",
            "6",
            "--order",
            "coarse-to-fine",
            "--seed",
            "9",
            "--color-space",
            "lab",
            "--width-px",
            "4.5",
            "--min-length-px",
            "3",
            "--max-length-px",
            "40",
            "--curvature",
            "0.7",
            "--blur-sigma-px",
            "1.5",
            "--gradient-sigma-px",
            "2.5",
            "--depth-bins",
            "7",
            "--grid",
            "4",
            "--interleave-layers",
            "3",
            "--group-colors",
        ])
        .unwrap();
        let want = PlanParams {
            n: 500,
            k: Some(6),
            order: Order::CoarseToFine,
            seed: 9,
            color_space: ColorSpace::Lab,
            width_px: 4.5,
            min_length_px: 3.0,
            max_length_px: 40.0,
            curvature: 0.7,
            blur_sigma_px: 1.5,
            gradient_sigma_px: 2.5,
            depth_bins: 7,
            grid: 4,
            interleave_layers: 3,
            group_colors: true,
            ..PlanParams::default()
        };
        assert_eq!(got, want);
    }

    #[test]
    fn widths_are_a_pen_set_and_one_width_is_width_px() {
        let set = params(&["--widths", "6, 16px"]).unwrap();
        assert_eq!(set.widths_px, Some(vec![16.0, 6.0]));
        assert_eq!(set.width_px, 6.0);
        assert_eq!(
            params(&["--widths", "4.5"]).unwrap(),
            params(&["--width-px", "4.5"]).unwrap()
        );
        for bad in ["", "16,", "16,0", "16,-6", "3mm,1mm", "x"] {
            let err = params(&["--widths", bad]).unwrap_err();
            assert!(err.starts_with("--widths "), "{bad:?}: {err}");
        }
        let both = params(&["--widths", "16,6", "--width-px", "6"]).unwrap_err();
        assert!(both.contains("cannot be used with"), "{both}");
    }

    #[test]
    fn choices_are_parsed_through_their_names() {
        let err = params(&["--color-space", "hsv"]).unwrap_err();
        assert!(err.contains("unknown colour space 'hsv'"), "{err}");
        let err = params(&["--order", "spiral"]).unwrap_err();
        assert!(err.contains("unknown order 'spiral'"), "{err}");
    }
}
