//! `ld-cli eval PLAN --scene SCENE [--json]`: the order quality of a plan against its scene
//! (ld-core's `evaluation`), or of a folder of plans. An MCAP file is taken in the order it
//! logs its strokes: a plan.mcap's is the plan's order, a run.mcap's (`ld-cli run`) the order
//! the strokes are drawn in, both arms together, and each arm's own order against the plan's
//! (`eval_arms`).

use std::path::{Path, PathBuf};

use clap::Args;
use serde_json::json;

use ld_core::evaluation::{
    DEFAULT_BAND_PX, DEFAULT_EARLY_FRACTION, EvalParams, Evaluation, FaceOnset, FaceStatus,
    evaluate_keeping, evaluate_showing_faces,
};
use ld_core::plan_io::read_plan_and_bytes_within;
use ld_core::{Plan, Scene};

use crate::BadInput;
use crate::batch::{InputKind, Summary, fmt, list_inputs, output_folder, run_jobs};
use crate::cell_cmd::load_cell;
use crate::eval_arms::{describe_arms, per_arm_orders};
use crate::perception::{FaceDetector, FaceSession};

/// How to measure: shared by `eval` and `compare`.
#[derive(Debug, Args, Clone)]
pub struct EvalOptions {
    /// Width (px) of the things' boundary band for the silhouette-first share.
    #[arg(long, default_value_t = DEFAULT_BAND_PX)]
    pub band_px: f32,
    /// Fraction of the strokes counted as early (silhouette-first and things-first shares).
    #[arg(long, default_value_t = DEFAULT_EARLY_FRACTION)]
    pub early_fraction: f64,
    /// Height (px) of a row band for raster monotonicity: a step stays on its row when it
    /// moves up or down by at most half of it (default: the plan's median stroke width).
    #[arg(long)]
    pub row_band_px: Option<f64>,
    /// The cell whose canvas gives the mm figures (default: the built-in cell).
    #[arg(long)]
    pub cell: Option<PathBuf>,
    /// Do not run the face detector (the face onset is then "not measured").
    #[arg(long)]
    pub no_face: bool,
    #[command(flatten)]
    pub limits: crate::limit_args::LimitArgs,
}

impl EvalOptions {
    /// The evaluation parameters for a `width_px × height_px` plan.
    pub fn params(&self, width_px: usize, height_px: usize) -> anyhow::Result<EvalParams> {
        let (_cell, placement) = load_cell(self.cell.as_ref())?;
        let px_to_mm = placement
            .px_to_mm([width_px as f64, height_px as f64])
            .map_err(|e| BadInput(format!("canvas: {e}")))?;
        let params = EvalParams {
            band_px: self.band_px,
            early_fraction: self.early_fraction,
            row_band_px: self.row_band_px,
            mm_per_px: Some(px_to_mm.scale_mm_per_px),
            ..EvalParams::default()
        };
        params.validate()?;
        Ok(params)
    }
}

/// Arguments of `ld-cli eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// A plan (plan.mcap / plan.json), or a folder of plans: `NAME/plan.mcap` (as `ld-cli
    /// plan DIR -o OUT` writes them) or `NAME.mcap`. A run's run.mcap is measured in the order
    /// its strokes are drawn (by their planned starts, both arms together).
    pub plan: PathBuf,
    /// The plan's scene.npz. For a folder of plans: a folder of `NAME.npz`, or one scene for
    /// all; without it, each plan's folder's own scene.npz (kept there for photos).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    #[command(flatten)]
    pub options: EvalOptions,
    /// Python interpreter with `ldcore.perception` for the face detector (default: $LD_PYTHON,
    /// the project's .venv, python3).
    #[arg(long)]
    pub python: Option<PathBuf>,
    /// Folder of local model weights for the face detector (also $LD_MODELS_DIR).
    #[arg(long)]
    pub models_dir: Option<PathBuf>,
    /// Print one JSON object on stdout.
    #[arg(long)]
    pub json: bool,
    /// For a folder: write summary.md and summary.json here.
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
    /// For a folder: how many plans to evaluate at once (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

/// Evaluates `plan` against `scene`, with the face onset measured by `faces` (a detector
/// started before the plan was read, shown each partial painting as the replay draws it) or
/// "not measured" without one (`--no-face`).
fn evaluate_with_faces(
    plan: &Plan,
    scene: &Scene,
    params: &EvalParams,
    faces: Option<FaceSession>,
) -> anyhow::Result<Evaluation> {
    let Some(mut session) = faces else {
        let (mut e, _) = evaluate_keeping(plan, scene, params, &[])?;
        e.face = FaceOnset::not_measured("--no-face");
        return Ok(e);
    };
    let (mut e, _, points) =
        evaluate_showing_faces(plan, scene, params, &[], &mut |im| session.show(im))?;
    e.face = session.onset(&points)?;
    session.finish()?;
    Ok(e)
}

/// Evaluates one plan file against one scene file. The face detector (unless `--no-face`)
/// starts first, so it loads while the files are read and the plan is replayed.
pub fn eval_files(
    plan: &Path,
    scene: &Path,
    options: &EvalOptions,
    detector: &FaceDetector,
) -> anyhow::Result<(Evaluation, serde_json::Value)> {
    let faces = (!options.no_face).then(|| detector.start());
    let limits = options.limits.limits();
    let (plan_order, plan_bytes) = read_plan_and_bytes_within(plan, &limits)?;
    let plan_data = ld_sched::run::in_logged_order(plan_order.clone(), &plan_bytes)?;
    let scene_data = Scene::read_npz_within(scene, &limits)?;
    let c = plan_data.meta.canvas;
    let params = options.params(c.width_px, c.height_px)?;
    let evaluation = evaluate_with_faces(&plan_data, &scene_data, &params, faces)?;
    let mut value = serde_json::to_value(&evaluation)?;
    value["plan"] = plan.display().to_string().into();
    value["scene"] = scene.display().to_string().into();
    if let Some(arms) = per_arm_orders(&plan_bytes, &plan_order, &scene_data, &params)? {
        value["arms"] = arms;
    }
    Ok((evaluation, value))
}

/// The face onset in a sentence.
fn describe_face(face: &FaceOnset) -> String {
    let why = face.why.as_deref().unwrap_or("");
    match (face.status, face.face_onset) {
        (FaceStatus::Measured, Some(f)) => format!(
            "face onset {f:.2}: the photo's face found (IoU ≥ {}) from {:.0} % of the strokes on",
            face.iou_min,
            f * 100.0
        ),
        (FaceStatus::Measured, None) => format!(
            "face onset none: the photo's face is not found (IoU ≥ {}) in the finished painting",
            face.iou_min
        ),
        (FaceStatus::NoFaceInPhoto, _) => "face onset none: no face in the photo".into(),
        (FaceStatus::NoDetector, _) => format!("face onset not measured: no detector ({why})"),
        (FaceStatus::NotMeasured, _) => format!("face onset not measured ({why})"),
    }
}

/// A human-readable summary of an evaluation (what `eval` prints without `--json`).
pub fn describe(e: &Evaluation) -> String {
    let mut out = String::new();
    let pct = |f: f64| format!("{:>5} %", f * 100.0);
    out.push_str(
        "strokes drawn |   MAE  |  SSIM  | PSNR dB | MAE things | SSIM things | MAE background\n",
    );
    for (k, p) in e.progress.points.iter().enumerate() {
        let t = e.progress_things.as_ref().and_then(|c| c.points.get(k));
        let b = e.subject_background.as_ref().and_then(|c| c.points.get(k));
        out.push_str(&format!(
            "{} {:>5} | {:>6.2} | {:>6.4} | {:>7.2} | {:>10} | {:>11} | {:>14}\n",
            pct(p.fraction),
            p.strokes,
            p.score.mae,
            p.score.ssim,
            p.score.psnr,
            fmt(t.map(|t| t.score.mae), 2),
            fmt(t.map(|t| t.score.ssim), 4),
            fmt(b.map(|b| b.background_mae), 2),
        ));
    }
    let s = &e.silhouette_first;
    let t = &e.things_first;
    let r = &e.raster_monotonicity;
    let l = &e.locality;
    let c = &e.robot;
    out.push_str(&format!(
        "MAE area ÷ blank {} (things {})\n\
         silhouette-first share {} after {} strokes (band {} px; max {})\n\
         things-first share {} ({} of the first {} strokes are things')\n\
         raster monotonicity {} ({} of {} steps; row band {} px)\n\
         step median {} / p90 {} canvas diagonals\n\
         pen-up travel {} mm, pen-down {} mm, {} colour changes, overdraw max {}\n\
         final MAE {:.2}, SSIM {:.4}; subject MAE {}, background MAE {}\n\
         {}\n\
         LPIPS not computed: {}\n",
        fmt(Some(e.progress.mae_area_over_blank), 3),
        fmt(e.progress_things.as_ref().map(|p| p.mae_area_over_blank), 3),
        fmt(s.share, 3),
        s.strokes,
        s.band_px,
        fmt(s.share_max, 2),
        fmt(t.share, 3),
        t.early_thing_strokes,
        t.early_strokes,
        fmt(r.share, 3),
        r.scan_line_steps,
        r.steps,
        r.row_band_px,
        fmt(Some(l.median_step), 4),
        fmt(Some(l.p90_step), 4),
        fmt(c.pen_up_travel_mm, 0),
        fmt(c.pen_down_length_mm, 0),
        c.color_changes,
        c.overdraw_max,
        e.final_mae,
        e.final_ssim,
        fmt(e.subject_mae, 2),
        fmt(e.background_mae, 2),
        describe_face(&e.face),
        e.lpips_note,
    ));
    out
}

/// The scene of a plan of a folder (see `EvalArgs::scene`).
fn scene_for(plan_input: &Path, name: &str, scene: Option<&PathBuf>) -> anyhow::Result<PathBuf> {
    match scene {
        Some(s) if s.is_dir() => Ok(s.join(format!("{name}.npz"))),
        Some(s) => Ok(s.clone()),
        None if plan_input.is_dir() && plan_input.join("scene.npz").is_file() => {
            Ok(plan_input.join("scene.npz"))
        }
        None => Err(BadInput(format!("no scene for {name}: give --scene")).into()),
    }
}

fn plan_file(input: &Path) -> PathBuf {
    if input.is_dir() {
        let mcap = input.join("plan.mcap");
        if mcap.is_file() {
            mcap
        } else {
            input.join("plan.json")
        }
    } else {
        input.to_path_buf()
    }
}

/// Runs `ld-cli eval`.
pub fn run_eval(args: &EvalArgs, interactive: bool) -> anyhow::Result<()> {
    if args.plan.is_dir() {
        return eval_folder(args, interactive);
    }
    let scene = args
        .scene
        .as_ref()
        .ok_or_else(|| BadInput("give the plan's scene with --scene scene.npz".into()))?;
    let (evaluation, value) = eval_files(&args.plan, scene, &args.options, &detector(args))?;
    #[allow(clippy::print_stdout)]
    if args.json {
        println!("{value}");
    } else {
        print!("{}", describe(&evaluation));
        if let Some(arms) = value.get("arms") {
            print!("{}", describe_arms(arms));
        }
    }
    Ok(())
}

fn detector(args: &EvalArgs) -> FaceDetector {
    FaceDetector {
        python: args.python.clone(),
        models_dir: args.models_dir.clone(),
    }
}

fn eval_folder(args: &EvalArgs, interactive: bool) -> anyhow::Result<()> {
    let inputs = list_inputs(&args.plan, &[InputKind::Plan])?;
    if let Some(out) = &args.out {
        output_folder(out)?;
    }
    let outcomes = run_jobs(inputs, args.jobs, interactive, "eval", |input| {
        let scene = scene_for(&input.path, &input.name, args.scene.as_ref())?;
        eval_files(
            &plan_file(&input.path),
            &scene,
            &args.options,
            &detector(args),
        )
    })?;
    let summary = Summary::of(
        format!("ld-cli eval {}", args.plan.display()),
        vec![
            "plan",
            "silhouette-first",
            "things-first",
            "raster monotonicity",
            "median step",
            "pen-up travel (mm)",
            "MAE area ÷ blank",
            "final MAE",
            "final SSIM",
            "subject MAE",
            "background MAE",
            "face onset",
        ],
        &outcomes,
        |input, (e, value)| {
            let cells = vec![
                input.name.clone(),
                fmt(e.silhouette_first.share, 2),
                fmt(e.things_first.share, 2),
                fmt(e.raster_monotonicity.share, 2),
                fmt(Some(e.locality.median_step), 3),
                fmt(e.robot.pen_up_travel_mm, 0),
                fmt(Some(e.progress.mae_area_over_blank), 3),
                fmt(Some(e.final_mae), 2),
                fmt(Some(e.final_ssim), 4),
                fmt(e.subject_mae, 2),
                fmt(e.background_mae, 2),
                e.face.cell(),
            ];
            let mut row = value.clone();
            row["name"] = json!(input.name);
            vec![(cells, row)]
        },
    );
    summary.finish(args.out.as_deref(), args.json)
}
