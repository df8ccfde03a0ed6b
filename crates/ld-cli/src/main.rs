//! `ld-cli`: the layered-depth command line. Thin over the crates: argument parsing, progress
//! bars, output folders and exit codes live here; the work lives in ld-core.

mod batch;
mod cell_cmd;
mod compare_cmd;
mod eval_arms;
mod eval_cmd;
mod export_cmd;
mod limit_args;
mod outdir;
mod pens_cmd;
mod perception;
mod plan_cmd;
mod progress;
mod run_cmd;

use std::io::IsTerminal;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Exit code for bad input (unreadable scene, bad parameter, unwritable output).
pub const EXIT_BAD_INPUT: u8 = 2;
/// Exit code for a perception sidecar that crashed, hung, printed garbage or wrote a broken
/// scene.
pub const EXIT_SIDECAR: u8 = 3;
/// Exit code for an output folder another `ld-cli` job is writing into, or one removed
/// during the run (nothing written either way).
pub const EXIT_OUTPUT_CONFLICT: u8 = 4;

#[derive(Debug, Parser)]
#[command(
    name = "ld-cli",
    version,
    about = "Photo → layered-depth stroke plan → painting (and robots)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Plan and paint a scene: painting.png, progress/, order.gif, plan.mcap, plan.json.
    Plan(plan_cmd::PlanCmd),
    /// Export a plan for pen plotters: layered SVG (vpype, AxiDraw) and G-code (GRBL, Marlin).
    Export(export_cmd::ExportArgs),
    /// Validate a scene.npz and print a summary of it.
    Inspect(plan_cmd::InspectArgs),
    /// Check a cell.toml (the two-arm set-up) or print the built-in one.
    Cell(cell_cmd::CellArgs),
    /// Plan (if needed), schedule both arms, verify and write run.mcap and scripts/ (URScript parts, scripts.json).
    Run(run_cmd::RunArgs),
    /// Measure a plan's order against its scene: progress curve, silhouette-first, locality, robot cost.
    Eval(eval_cmd::EvalArgs),
    /// Plan a scene in every order over the same strokes and compare them (table, plot, contact sheet).
    Compare(compare_cmd::CompareArgs),
    /// Pens: a pen file's calibration chart, and its colours measured from a photo of it.
    Pens(pens_cmd::PensArgs),
}

/// An error the user can fix: printed as one line, exit code 2.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// Prints a `--json` summary: one JSON object on one line of stdout.
pub fn print_json(summary: &serde_json::Value) {
    #[allow(clippy::print_stdout)]
    {
        println!("{summary}");
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return ExitCode::SUCCESS;
            }
            let text = e.render().to_string();
            let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
            let mut first = lines.next().unwrap_or("invalid arguments").to_string();
            // "… not provided:" and the like: the argument is on the next line.
            if first.ends_with(':')
                && let Some(next) = lines.next()
            {
                first = format!("{first} {next}");
            }
            eprintln!("{first} (see ld-cli --help)");
            return ExitCode::from(EXIT_BAD_INPUT);
        }
    };
    let interactive = std::io::stderr().is_terminal();
    let result = match cli.command {
        Command::Plan(args) => plan_cmd::run_plan(&args, interactive),
        Command::Export(args) => export_cmd::run_export(&args),
        Command::Inspect(args) => plan_cmd::run_inspect(&args),
        Command::Cell(args) => cell_cmd::run_cell(&args),
        Command::Run(args) => run_cmd::run_run(&args, interactive),
        Command::Eval(args) => eval_cmd::run_eval(&args, interactive),
        Command::Compare(args) => compare_cmd::run_compare(&args, interactive),
        Command::Pens(args) => pens_cmd::run_pens(&args, interactive),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            let e = outdir::explain(e);
            let bad = e.downcast_ref::<BadInput>().is_some()
                || e.downcast_ref::<ld_core::CoreError>().is_some();
            let sidecar = e.downcast_ref::<perception::SidecarFault>().is_some();
            let conflict = e.downcast_ref::<outdir::OutputConflict>().is_some();
            eprintln!("error: {}", one_line(&e));
            ExitCode::from(if conflict {
                EXIT_OUTPUT_CONFLICT
            } else if sidecar {
                EXIT_SIDECAR
            } else if bad {
                EXIT_BAD_INPUT
            } else {
                1
            })
        }
    }
}

/// The error and its causes on one line.
fn one_line(e: &anyhow::Error) -> String {
    let mut parts: Vec<String> = Vec::new();
    for cause in e.chain() {
        let s = cause
            .to_string()
            .split_whitespace()
            .collect::<Vec<_>>()
            .join(" ");
        if !parts.iter().any(|p| p.contains(&s)) {
            parts.push(s);
        }
    }
    parts.join(": ")
}
