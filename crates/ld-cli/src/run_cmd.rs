//! `ld-cli run`: the whole system. Takes what `plan` takes (a photo, a scene) or an existing
//! plan.mcap / plan.json; plans if needed (writing everything `plan` writes), then schedules
//! the two arms, verifies the run and writes `run.mcap`, `scripts/` (each arm's URScript
//! program in parts, `left.001.script`, ..., and their manifest `scripts.json`), `executor/`
//! (each arm's program for `python -m ldcore.cell run`, `left.json` and `right.json`, and their
//! manifest `programs.json`: ld-sched's `program_files`) and `run_summary.json` (ld-sched's
//! `RunReport`, the same run after run; its wall-clock timings go to `timings.json`) — all
//! through the staging folder, so a failed run leaves nothing. What a controller would run of
//! the scripts and the executor's programs is checked against the verified run first
//! (ld-sched's motion check): a program that strays is refused (exit 2, naming the arm, the
//! file, its line or step and the distance).

use std::io::BufWriter;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;
use clap::Args;
use serde_json::json;

use ld_core::atomic::write_bytes;
use ld_core::plan_io::read_plan_within;
use ld_kin::Side;
use ld_sched::program_files::PROGRAMS_DIR;
use ld_sched::report::{
    RACK_MD, RACK_SVG, RUN_MCAP, RUN_SUMMARY, SCRIPTS_DIR, SCRIPTS_MANIFEST, TIMINGS,
};
use ld_sched::trace::{JointSeries, TraceParams, write_run_mcap};
use ld_sched::urscript::{MAX_MOVES_PER_PART, RunId, SyncTarget, check_max_moves};
use ld_sched::{
    Arms, PerArm, ProgramFiles, ProgramParams, RackSheet, RunParams, RunReport, RunTimings,
    SchedError, SimReport, SimTimings, arm_program,
};

use crate::BadInput;
use crate::cell_cmd::load_cell;
use crate::outdir::Staging;
use crate::plan_cmd::{PlanArgs, plan_into};
use crate::progress::spinner;

/// The physics dry-run's drawing in the run folder.
const SIM_DRAWING: &str = "sim_drawing.png";

/// Arguments of `ld-cli run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// A photo, a scene.npz, or a plan (plan.mcap / plan.json) to run as it is.
    #[command(flatten)]
    pub plan: PlanArgs,
    /// The cell (default: the built-in cell; see `ld-cli cell --print-default`).
    #[arg(long)]
    pub cell: Option<PathBuf>,
    /// Output folder.
    #[arg(short = 'o', long = "out")]
    pub out: PathBuf,
    /// Print one JSON summary on stdout.
    #[arg(long)]
    pub json: bool,
    /// Width of the centre band (mm): strokes touching it are drawn while the other arm
    /// stands still (0: none; the reservations keep the arms apart anyway).
    #[arg(long, default_value_t = 0.0)]
    pub centre_band_mm: f64,
    /// Lay a stroke over another colour only after the strokes it covers have ended, so the
    /// paper shows exactly the plan's painting (slower: the arms wait for each other's
    /// strokes; `paint_order` in run_summary.json says what the default changes)
    #[arg(long)]
    pub keep_paint_order: bool,
    /// Joint states and transforms per second in run.mcap (default 20, lowered to keep at
    /// most 50 000 samples for long runs; a rate given here is kept as it is).
    #[arg(long)]
    pub trace_hz: Option<f64>,
    /// Skip the single-arm comparison (one arm drawing everything; without it `--arms auto`
    /// uses both arms).
    #[arg(long)]
    pub no_single_arm: bool,
    /// Where the URScript programs reach the handshake coordinator (`python -m ldcore.sync`),
    /// HOST[:PORT].
    #[arg(long, default_value_t = SyncTarget::default())]
    pub sync: SyncTarget,
    /// The run id both scripts carry in their hello to the coordinator (32 hex digits;
    /// default: a fresh random one, so two runs' scripts differ only in it).
    #[arg(long, value_name = "HEX")]
    pub run_id: Option<RunId>,
    /// The most moves one URScript part may hold (default and highest: 2000, ld-sched's
    /// `MAX_MOVES_PER_PART`); lower for a controller that needs smaller programs.
    #[arg(long, value_name = "N", default_value_t = MAX_MOVES_PER_PART, value_parser = parse_max_moves)]
    pub max_moves_per_part: usize,
    /// Which arms draw: `both` (each its half), `auto` (both, unless one arm alone would
    /// finish sooner: then that arm), `left` or `right` (that arm draws everything, the
    /// other stays parked at its rack).
    #[arg(long, default_value_t = Arms::Both)]
    pub arms: Arms,
    /// How far (mm) the executor's pen-down waypoints may leave the planned pen-tip path
    /// (Douglas–Peucker; default: ld-sched's `ProgramParams`, 0.1). What the controller would
    /// then run is checked like everything else: a run whose program strays is refused.
    #[arg(long, value_name = "MM")]
    pub executor_tolerance_mm: Option<f64>,
    /// Physics dry-run of the scheduled run (rapier): tracking errors, unplanned contacts and
    /// the simulated drawing (sim_drawing.png), under "sim" in run_summary.json.
    #[arg(long)]
    pub sim: bool,
    /// Simulate only START..END seconds of the run (implies --sim), e.g. 120..180.
    #[arg(long, value_name = "START..END", allow_hyphen_values = true)]
    pub sim_window: Option<String>,
}

fn bad(e: SchedError) -> anyhow::Error {
    if e.is_bad_input() {
        BadInput(e.to_string()).into()
    } else {
        anyhow::Error::new(e)
    }
}

fn is_plan_file(p: &std::path::Path) -> bool {
    p.extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("mcap") || e.eq_ignore_ascii_case("json"))
}

/// Runs `ld-cli run`.
pub fn run_run(args: &RunArgs, interactive: bool) -> anyhow::Result<()> {
    if args.plan.scene.is_none() && args.plan.input.is_none() {
        return Err(BadInput(
            "give a photo, a scene (--scene scene.npz) or a plan (plan.mcap)".into(),
        )
        .into());
    }
    let mut trace = TraceParams::at_rate(args.trace_hz).map_err(|e| match e {
        SchedError::Param { reason, .. } => BadInput(format!("--trace-hz: {reason}")).into(),
        other => bad(other),
    })?;
    let sim_params = sim_params(args)?;
    let mut program_params = ProgramParams::default();
    if let Some(mm) = args.executor_tolerance_mm {
        program_params.tolerance_mm = mm;
    }
    program_params.validate().map_err(|e| match e {
        SchedError::Param { reason, .. } => {
            BadInput(format!("--executor-tolerance-mm: {reason}")).into()
        }
        other => bad(other),
    })?;
    let t0 = Instant::now();
    let (cell, placement) = load_cell(args.cell.as_ref())?;
    let mut params = RunParams::for_placement(&placement);
    params.sched.centre_band_mm = args.centre_band_mm;
    params.sched.keep_paint_order = args.keep_paint_order;
    params.single_arm = !args.no_single_arm;
    params.arms = args.arms;
    params.validate().map_err(bad)?;
    let staging = Staging::new(&args.out)?;
    let mut plan_summary = None;
    let plan = match (&args.plan.scene, &args.plan.input) {
        (None, Some(input)) if is_plan_file(input) => {
            read_plan_within(input, &args.plan.limits.limits())?
        }
        _ => {
            let planned = plan_into(&args.plan, &staging, &args.out, interactive)?;
            let mut summary = planned.summary;
            summary["scene_px"] = json!([planned.scene.width_px, planned.scene.height_px]);
            plan_summary = Some(summary);
            planned.painting.plan
        }
    };
    let t_plan = t0.elapsed();

    let t1 = Instant::now();
    let sp = spinner(interactive, "schedule");
    let run = ld_sched::run(&plan, &placement, &params).map_err(bad)?;
    sp.finish_and_clear();
    let t_sched = t1.elapsed();

    let path_of = |rel: &str| args.out.join(rel).display().to_string();
    let sim = match &sim_params {
        Some(p) => {
            let drawing = path_of(SIM_DRAWING);
            let (report, series) =
                sim_into(&plan, &placement, &run, p, &staging, drawing, interactive)?;
            trace.joint_series.extend(series);
            Some(report)
        }
        None => None,
    };

    let t2 = Instant::now();
    let sp = spinner(interactive, "run.mcap");
    let mcap_path = staging.path(RUN_MCAP);
    let file = std::fs::File::create(&mcap_path)
        .map_err(|e| BadInput(format!("cannot write {}: {e}", mcap_path.display())))?;
    write_run_mcap(BufWriter::new(file), &plan, &placement, &run, &trace).map_err(bad)?;
    let run_id = args.run_id.unwrap_or_else(RunId::random);
    let scripts = ld_sched::urscript::program_parts_max(
        &placement,
        &run.schedule.timeline,
        &args.sync,
        run_id,
        args.max_moves_per_part,
    )
    .map_err(bad)?;
    // the executor's programs, with the run id and plan hash the scripts carry and the cell
    let programs = PerArm::from_fn(|side| {
        arm_program(&placement, &run.schedule.timeline, side, &program_params)
    });
    // what a controller would run of them, checked against the verified run: a program that
    // strays is refused, and nothing is written
    let t_check = Instant::now();
    let motion =
        ld_sched::motion::check_exports(&placement, &run.schedule.timeline, &scripts, &programs)
            .map_err(bad)?;
    if let Some(e) = motion.refusal() {
        return Err(bad(e));
    }
    let t_check = t_check.elapsed();
    // the parts in a folder of their own, replaced as a whole: no part of an older run
    // stays beside them
    let scripts_dir = staging.path(SCRIPTS_DIR);
    std::fs::create_dir_all(&scripts_dir)
        .map_err(|e| BadInput(format!("cannot create {}: {e}", scripts_dir.display())))?;
    for side in Side::BOTH {
        for part in &scripts.arms[side].parts {
            write_bytes(&scripts_dir.join(&part.file), part.text.as_bytes())?;
        }
    }
    let manifest = serde_json::to_vec_pretty(&scripts.manifest()).context(SCRIPTS_MANIFEST)?;
    write_bytes(&scripts_dir.join(SCRIPTS_MANIFEST), &manifest)?;
    let files = ProgramFiles::new(&programs, &run_id.to_string(), &scripts.plan_hash, &cell)
        .map_err(bad)?;
    let programs_dir = staging.path(PROGRAMS_DIR);
    std::fs::create_dir_all(&programs_dir)
        .map_err(|e| BadInput(format!("cannot create {}: {e}", programs_dir.display())))?;
    for (name, bytes) in files.files().map_err(bad)? {
        write_bytes(&programs_dir.join(name), &bytes)?;
    }
    let racks = RackSheet::of(&plan, &run.schedule.timeline);
    write_bytes(&staging.path(RACK_MD), racks.to_markdown().as_bytes())?;
    write_bytes(&staging.path(RACK_SVG), racks.to_svg().as_bytes())?;
    sp.finish_and_clear();
    let t_write = t2.elapsed().saturating_sub(t_check);

    let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
    let report = RunReport {
        summary: run.summary,
        outdir: args.out.display().to_string(),
        run_mcap: path_of(RUN_MCAP),
        scripts: path_of(&format!("{SCRIPTS_DIR}/{SCRIPTS_MANIFEST}")),
        script_parts: PerArm::from_fn(|side| scripts.arms[side].parts.len()),
        run_id: run_id.to_string(),
        trace_rate_hz: trace.effective_rate_hz(run.schedule.timeline.makespan_s()),
        strokes_total: plan.strokes.len(),
        racks: racks.arms,
        plan: plan_summary,
        sim,
        timings_ms: RunTimings {
            plan: ms(t_plan),
            schedule_verify: ms(t_sched + t_check),
            write: ms(t_write),
        },
    };
    // run_summary.json is the same run after run; the clock readings go beside it.
    let (reproducible, timings) = report.split_wall_clock().map_err(bad)?;
    let text = serde_json::to_vec_pretty(&reproducible).context(RUN_SUMMARY)?;
    write_bytes(&staging.path(RUN_SUMMARY), &text)?;
    let text = serde_json::to_vec_pretty(&timings).context(TIMINGS)?;
    write_bytes(&staging.path(TIMINGS), &text)?;
    staging.commit()?;

    let s = &report.summary;
    if args.json {
        #[allow(clippy::print_stdout)]
        {
            println!("{}", report.to_json().map_err(bad)?);
        }
    } else {
        let who = match s.arms {
            Arms::Both => "two arms".to_owned(),
            one => format!("the {one} arm alone"),
        };
        // --no-single-arm: no one-arm schedule to compare with (its makespan is NaN)
        let compared = if s.single_arm_makespan_s.is_finite() {
            format!(
                "one arm: {:.0} s, ratio {:.2}",
                s.single_arm_makespan_s, s.makespan_ratio
            )
        } else {
            "no one-arm comparison".to_owned()
        };
        eprintln!(
            "{} strokes on {who}: makespan {:.0} s ({compared}); pen changes {} + {}",
            plan.strokes.len(),
            s.makespan_s,
            s.pen_changes.left,
            s.pen_changes.right
        );
        if s.arms != Arms::Both
            && let Some(two) = s.two_arm_makespan_s
        {
            eprintln!(
                "  (both arms would take {two:.0} s here: they get in each other's way; --arms both to use them anyway)"
            );
        } else if s.arms == Arms::Both && s.single_arm_makespan_s < s.makespan_s {
            eprintln!("  (one arm alone would be faster on this cell: --arms auto draws with it)");
        }
        eprintln!(
            "verified every {:.0} ms: closest approach of the arms {:.1} mm (margin {:.0} mm) at t = {:.1} s, {}",
            s.sample_interval_s * 1e3,
            s.min_separation.distance_mm,
            s.arm_margin_mm,
            s.min_separation.time_s,
            s.min_separation.between
        );
        eprintln!("run:      {}", report.run_mcap);
        eprintln!(
            "scripts:  {} (left {} part(s), right {}, at most {} moves each)",
            path_of(SCRIPTS_DIR),
            scripts.arms.left.parts.len(),
            scripts.arms.right.parts.len(),
            args.max_moves_per_part
        );
        eprintln!(
            "executor: {} (each arm's program for python -m ldcore.cell run {})",
            path_of(PROGRAMS_DIR),
            report.outdir
        );
        if report.plan.is_some() {
            eprintln!("painting: {}", path_of("painting.png"));
        }
        if let Some(sim) = &report.sim {
            eprintln!("{}", sim_line(sim));
        }
    }
    Ok(())
}

/// `--max-moves-per-part`: a whole number in ld-sched's range ([`check_max_moves`]).
fn parse_max_moves(s: &str) -> Result<usize, String> {
    let n = s
        .parse::<usize>()
        .map_err(|_| format!("expected a whole number, got {s:?}"))?;
    check_max_moves(n).map_err(|e| e.to_string())
}

/// The `--sim` / `--sim-window` options as simulation parameters (`None` without either).
fn sim_params(args: &RunArgs) -> anyhow::Result<Option<ld_sim::SimParams>> {
    let window = match &args.sim_window {
        Some(text) => Some(
            ld_sim::SimWindow::parse(text).map_err(|e| BadInput(format!("--sim-window: {e}")))?,
        ),
        None => None,
    };
    Ok((args.sim || window.is_some()).then(|| ld_sim::SimParams {
        window,
        ..ld_sim::SimParams::default()
    }))
}

/// Runs the physics dry-run with a progress bar, writes sim_drawing.png into the staging
/// folder and returns the dry-run's part of the report (`drawing`: the path it names for the
/// drawing) and the simulated joint states for run.mcap (`/sim/<side>/joint_states`).
fn sim_into(
    plan: &ld_core::Plan,
    placement: &ld_kin::Placement,
    run: &ld_sched::Run,
    params: &ld_sim::SimParams,
    staging: &Staging,
    drawing: String,
    interactive: bool,
) -> anyhow::Result<(SimReport, Vec<JointSeries>)> {
    let sim_bad = |e: ld_sim::SimError| -> anyhow::Error {
        if e.is_bad_input() {
            BadInput(format!("--sim-window: {e}")).into()
        } else {
            anyhow::Error::new(e)
        }
    };
    let pb = crate::progress::bar(interactive, 1000, "sim");
    let t = Instant::now();
    let mut result = ld_sim::simulate(placement, &run.schedule.timeline, params, &mut |f| {
        pb.set_position((f * 1000.0) as u64);
    })
    .map_err(sim_bad)?;
    pb.finish_and_clear();
    let wall_s = t.elapsed().as_secs_f64();
    let marks = ld_sim::render_marks(plan, placement, &result.marks, &result.strokes_in_window)
        .map_err(sim_bad)?;
    ld_core::artifacts::write_png(&marks.image, &staging.path(SIM_DRAWING))?;
    let simulated_s = result.window.end_s - result.window.start_s;
    let report = SimReport {
        figures: serde_json::to_value(result.figures()).context("sim summary")?,
        similarity: serde_json::to_value(marks.similarity).context("sim summary")?,
        sim_drawing: drawing,
        // clock readings: under `timings_s`, so that run_summary.json leaves them to
        // timings.json
        timings_s: SimTimings {
            simulation: wall_s,
            real_time_factor: simulated_s / wall_s.max(1e-9),
        },
    };
    let series = Side::BOTH
        .iter()
        .map(|&side| JointSeries {
            topic: sim_joint_topic(side),
            side,
            samples: std::mem::take(&mut result.joint_series[side]),
        })
        .collect();
    Ok((report, series))
}

/// The topic of `side`'s simulated joint states in run.mcap.
fn sim_joint_topic(side: Side) -> String {
    format!("/sim/{}/joint_states", side.name())
}

/// One line about the dry-run for the terminal.
fn sim_line(sim: &SimReport) -> String {
    let figures = &sim.figures;
    let f = |k: &str| figures[k].as_f64().unwrap_or(f64::NAN);
    let tip = |side: &str| {
        figures["tracking"][side]["max_tip_mm"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    format!(
        "sim:      {:.1}..{:.1} s at {} ms steps ({:.0}x real time): {} contacts, tip error max {:.2} / {:.2} mm, drawing SSIM {:.3} ({})",
        figures["window"]["start_s"].as_f64().unwrap_or(f64::NAN),
        figures["window"]["end_s"].as_f64().unwrap_or(f64::NAN),
        f("step_s") * 1e3,
        sim.timings_s.real_time_factor,
        figures["contact_count"],
        tip("left"),
        tip("right"),
        sim.similarity["ssim"].as_f64().unwrap_or(f64::NAN),
        sim.sim_drawing
    )
}
