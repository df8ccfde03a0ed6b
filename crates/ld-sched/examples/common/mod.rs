//! What the examples share: a plan scheduled on both arms of a cell, or a one-line error.

use std::path::Path;

use ld_kin::{Cell, Placement};
use ld_sched::{Arms, Run, RunParams};

/// A plan (`plan.mcap` / `plan.json`) scheduled and verified on both arms of `cell_path`'s
/// cell (the built-in cell without one).
pub struct Scheduled {
    #[allow(
        dead_code,
        reason = "each example compiles this module itself; not all read the cell"
    )]
    pub cell: Cell,
    pub placement: Placement,
    pub run: Run,
}

/// Schedules `plan_path` on both arms (no single-arm comparison run); the error is one line
/// naming what failed.
pub fn schedule_both(plan_path: &str, cell_path: Option<&str>) -> Result<Scheduled, String> {
    let cell = match cell_path {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{p}: {e}"))?;
            Cell::from_toml_str(&text).map_err(|e| format!("{p}: {e}"))?
        }
        None => Cell::default(),
    };
    let placement = Placement::new(&cell).map_err(|e| format!("cell: {e}"))?;
    // the reader's errors name the file already
    let plan = ld_core::plan_io::read_plan(Path::new(plan_path)).map_err(|e| e.to_string())?;
    let mut params = RunParams::for_placement(&placement);
    params.arms = Arms::Both;
    params.single_arm = false;
    let run = ld_sched::run(&plan, &placement, &params).map_err(|e| format!("schedule: {e}"))?;
    Ok(Scheduled {
        cell,
        placement,
        run,
    })
}

/// The value, or the error on stderr and exit code 2.
pub fn or_exit<T>(result: Result<T, String>) -> T {
    result.unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(2)
    })
}
