//! Dual-arm coordinated parallel drawing for layered-depth (paper §IV-A): arm assignment
//! ([`assignment`]), the parallel timeline with pen changes and shared-zone reservations
//! ([`scheduler`], motions in [`moves`]), collision verification ([`verify`](mod@verify),
//! exact capsule distances in [`capsules`]), the trace MCAP ([`trace`]), URScript programs
//! ([`urscript`]) and the run summary ([`summary`]). [`run`](mod@run) strings them together.
//!
//! # Example
//!
//! A small synthetic plan drawn by both arms of the built-in cell: every stroke is drawn by
//! one of them, and the verified run keeps the cell's arm margin.
//!
//! ```
//! use ld_core::{PlanParams, plan_scene, synthetic};
//! use ld_kin::Placement;
//! use ld_sched::{RunParams, run};
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let scene = synthetic::scene(48, 48);
//! let params = PlanParams { n: 8, k: Some(2), ..PlanParams::default() };
//! let plan = plan_scene(&scene, &params, &mut |_, _, _| {})?.plan;
//! let placement = Placement::default_cell()?;
//! let mut run_params = RunParams::for_placement(&placement);
//! run_params.single_arm = false;
//! let summary = run(&plan, &placement, &run_params)?.summary;
//! assert_eq!(summary.strokes.left + summary.strokes.right, plan.strokes.len());
//! assert!(summary.min_separation.distance_mm >= summary.arm_margin_mm);
//! assert!(summary.makespan_s > 0.0);
//! # Ok(())
//! # }
//! ```

pub mod arms;
pub mod assignment;
pub mod balance;
pub mod body;
pub mod capsules;
mod dispatch;
pub mod error;
pub mod handshake;
pub mod motion;
pub mod moves;
pub mod precedence;
pub mod program;
pub mod program_files;
pub mod rack_sheet;
pub mod report;
mod reservations;
pub mod ros2;
pub mod run;
pub mod scheduler;
pub mod summary;
#[cfg(test)]
mod testing;
pub mod timeline;
pub mod trace;
pub mod urscript;
pub mod verify;
pub mod zones;

pub use arms::{Arms, SingleArm};
pub use error::{Result, SchedError};
pub use ld_kin::PerArm;
pub use program::{ArmProgram, ProgramParams, Step, arm_program};
pub use program_files::{ProgramFiles, ProgramsManifest, cell_hash};
pub use rack_sheet::{RackSheet, RackSlot};
pub use report::{RunReport, RunTimings, SimReport, SimTimings};
pub use run::{Run, RunOverrides, RunParams, run};
pub use scheduler::{SchedParams, Schedule, StrokeTime, schedule};
pub use summary::Summary;
pub use timeline::{Activity, ArmTimeline, Cursor, RackStep, SampleTimes, Segment, Timeline};
pub use trace::{JointSeries, TraceParams};
pub use verify::{VerifyParams, VerifyReport, Violation, verify};
