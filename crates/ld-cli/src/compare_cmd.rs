//! `ld-cli compare SCENE -n N -k K -o OUT`: every drawing order replayed over the same strokes
//! (ld-core's `comparison`), with the table as markdown and JSON, a plot of the progress
//! curves and a contact sheet; or the same for each scene / photo of a folder.

use std::path::{Path, PathBuf};

use clap::Args;
use rayon::prelude::*;
use serde_json::json;

use ld_core::artifacts::write_png;
use ld_core::atomic::write_bytes;
use ld_core::comparison::contact_sheet::contact_sheet;
use ld_core::comparison::curves_plot::progress_plot;
use ld_core::comparison::table::{Row, markdown, rows};
use ld_core::comparison::{
    Compared, VARIANTS, compare_variant, compare_variant_with_faces, same_strokes,
};
use ld_core::evaluation::FaceOnset;
use ld_core::{PlanParams, Scene};

use crate::BadInput;
use crate::batch::{InputKind, Summary, fmt, list_inputs, output_folder, pool, run_jobs};
use crate::eval_cmd::EvalOptions;
use crate::outdir::Staging;
use crate::perception::{FaceDetector, PerceptionArgs};

/// Arguments of `ld-cli compare`.
#[derive(Debug, Args)]
pub struct CompareArgs {
    /// A scene.npz or a photo (perceived first; its scene kept as OUT/scene.npz), or a folder
    /// of them (each compared into OUT/<name>/).
    pub input: PathBuf,
    /// Number of strokes N.
    #[arg(short = 'n', long = "strokes", default_value_t = PlanParams::default().n)]
    pub n: usize,
    /// Palette size k (1–256); without it strokes keep their sampled colour.
    #[arg(short = 'k', long = "colors")]
    pub k: Option<usize>,
    /// Seed for k-means and the random orders.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Draw each depth frame colour by colour (every order compared so).
    #[arg(long)]
    pub group_colors: bool,
    #[command(flatten)]
    pub options: EvalOptions,
    #[command(flatten)]
    pub perception: PerceptionArgs,
    /// Output folder: compare.md, compare.json, progress.png (with each order's face onset
    /// marked), contact.png.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Print the JSON table on stdout instead of the markdown one.
    #[arg(long)]
    pub json: bool,
    /// How many orders (or, for a folder, inputs) to work on at once (default: all cores).
    #[arg(long)]
    pub jobs: Option<usize>,
}

impl CompareArgs {
    fn params(&self) -> PlanParams {
        PlanParams {
            n: self.n,
            k: self.k,
            seed: self.seed,
            group_colors: self.group_colors,
            ..PlanParams::default()
        }
    }
}

/// The scene of an input: read, or perceived from a photo into `staging`.
fn input_scene(
    input: &Path,
    staging: &Staging,
    perception: &PerceptionArgs,
    limits: &ld_core::Limits,
) -> anyhow::Result<Scene> {
    let is_photo = input
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| crate::batch::PHOTO_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()));
    if !is_photo {
        return Ok(Scene::read_npz_within(input, limits)?);
    }
    let scene_path = staging.path("scene.npz");
    let (scene, _) =
        crate::perception::perceive_scene(input, &scene_path, perception, limits, false)?;
    Ok(scene)
}

/// Compares every order on one input, writing its outputs into `out`.
fn compare_one(args: &CompareArgs, input: &Path, out: &Path) -> anyhow::Result<Vec<Row>> {
    if !input.is_file() {
        return Err(BadInput(format!("{} does not exist", input.display())).into());
    }
    let params = args.params();
    params.validate()?;
    let staging = Staging::new(out)?;
    // Started first: the detector loads while the photo is perceived and the orders planned.
    let faces = (!args.options.no_face).then(|| {
        FaceDetector {
            python: args.perception.python.clone(),
            models_dir: args.perception.models_dir.clone(),
        }
        .start()
    });
    let scene = input_scene(
        input,
        &staging,
        &args.perception,
        &args.options.limits.limits(),
    )?;
    params.validate_for(scene.pixel_count())?;
    let eval = args.options.params(scene.width_px, scene.height_px)?;
    // One detector for every order: each order in turn shows it its frames and takes its onset.
    let faces = std::sync::Mutex::new(faces);
    let detect = |frames: &ld_core::evaluation::face::FaceFrames| {
        let mut faces = faces
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        let session = faces
            .as_mut()
            .ok_or_else(|| anyhow::anyhow!("the face detector was not started"))?;
        for image in &frames.images {
            session.show(image.clone());
        }
        session.onset(&frames.points)
    };
    let run = || {
        VARIANTS
            .par_iter()
            .map(|&v| {
                if args.options.no_face {
                    let mut c = compare_variant(&scene, &params, v, &eval)?;
                    c.evaluation.face = FaceOnset::not_measured("--no-face");
                    Ok(c)
                } else {
                    compare_variant_with_faces(&scene, &params, v, &eval, &detect)
                }
            })
            .collect::<anyhow::Result<Vec<Compared>>>()
    };
    // Inside a folder's job the orders share the folder's workers.
    let compared = if rayon::current_thread_index().is_some() {
        run()?
    } else {
        pool(args.jobs)?.install(run)?
    };
    if let Some(session) = faces
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
    {
        session.finish()?;
    }
    let plans: Vec<&ld_core::Plan> = compared.iter().map(|c| &c.painting.plan).collect();
    if !same_strokes(&plans) {
        anyhow::bail!("the orders drew different strokes (a planner bug: please report it)");
    }
    let table = rows(&compared);
    let md = format!(
        "# Orders compared: {}\n\nN = {}, k = {}, seed {}; the same {} strokes in every order.\n\n{}",
        input.display(),
        args.n,
        args.k
            .map_or("sampled colours".to_string(), |k| k.to_string()),
        args.seed,
        compared[0].painting.plan.strokes.len(),
        markdown(&table)
    );
    let value = json!({
        "input": input.display().to_string(),
        "n": args.n,
        "k": args.k,
        "seed": args.seed,
        "same_strokes": true,
        "rows": table,
        "evaluations": compared.iter().map(|c| (c.variant.label.to_string(), serde_json::to_value(&c.evaluation).unwrap_or_default())).collect::<serde_json::Map<_, _>>(),
    });
    write_bytes(&staging.path("compare.md"), md.as_bytes())?;
    write_bytes(
        &staging.path("compare.json"),
        &serde_json::to_vec_pretty(&value)?,
    )?;
    let curves: Vec<ld_core::comparison::curves_plot::Series<'_>> = compared
        .iter()
        .map(|c| {
            (
                c.variant.label,
                &c.evaluation.progress,
                c.evaluation.face.face_onset,
            )
        })
        .collect();
    write_png(&progress_plot(&curves)?, &staging.path("progress.png"))?;
    let sheet: Vec<(&str, &[ld_core::evaluation::Snapshot])> = compared
        .iter()
        .map(|c| (c.variant.label, c.snapshots.as_slice()))
        .collect();
    write_png(&contact_sheet(&sheet)?, &staging.path("contact.png"))?;
    staging.commit()?;
    Ok(table)
}

/// Runs `ld-cli compare`.
pub fn run_compare(args: &CompareArgs, interactive: bool) -> anyhow::Result<()> {
    if args.input.is_dir() {
        return compare_folder(args, interactive);
    }
    let spinner = crate::progress::spinner(interactive, "compare");
    let table = compare_one(args, &args.input, &args.out);
    spinner.finish_and_clear();
    let table = table?;
    #[allow(clippy::print_stdout)]
    if args.json {
        println!(
            "{}",
            json!({"out": args.out.display().to_string(), "rows": table})
        );
    } else {
        print!("{}", markdown(&table));
    }
    Ok(())
}

fn compare_folder(args: &CompareArgs, interactive: bool) -> anyhow::Result<()> {
    let inputs = list_inputs(&args.input, &[InputKind::Scene, InputKind::Photo])?;
    args.params().validate()?;
    output_folder(&args.out)?;
    // One input at a time per worker; its orders run on the same pool.
    let outcomes = run_jobs(inputs, args.jobs, interactive, "compare", |input| {
        compare_one(args, &input.path, &args.out.join(&input.name))
    })?;
    let summary = Summary::of(
        format!("ld-cli compare {}", args.input.display()),
        vec![
            "input",
            "order",
            "silhouette-first",
            "things-first",
            "raster monotonicity",
            "median step",
            "pen-up travel (mm)",
            "MAE area ÷ blank",
            "final MAE",
            "subject MAE",
            "background MAE",
            "face onset",
        ],
        &outcomes,
        |input, table| {
            table
                .iter()
                .map(|r| {
                    let cells = vec![
                        input.name.clone(),
                        r.order.clone(),
                        fmt(r.silhouette_first, 2),
                        fmt(r.things_first, 2),
                        fmt(r.raster_monotonicity, 2),
                        fmt(Some(r.median_step), 3),
                        fmt(Some(r.pen_up_travel), 0),
                        fmt(Some(r.mae_area_over_blank), 3),
                        fmt(Some(r.final_mae), 2),
                        fmt(r.subject_mae, 2),
                        fmt(r.background_mae, 2),
                        r.face.clone(),
                    ];
                    let mut row = serde_json::to_value(r).unwrap_or_default();
                    row["input"] = json!(input.name);
                    (cells, row)
                })
                .collect()
        },
    );
    summary.finish(Some(&args.out), args.json)
}
