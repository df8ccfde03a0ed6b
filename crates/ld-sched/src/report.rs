//! What `ld-cli run` reports of a run, [`RunReport`], and the names of the files it writes into
//! the run folder.
//!
//! The report is `run_summary.json` and the `--json` output of `ld-cli run`: the run's
//! [`Summary`] with the paths of its outputs, its run id, the plan's summary and the physics
//! dry-run's figures. [`RunReport::to_json`] gives it as JSON, keys sorted at every level;
//! [`RunReport::split_wall_clock`] splits that into what `run_summary.json` holds (the same
//! run after run) and the clock readings that go to `timings.json`.

use serde::Serialize;
use serde_json::Value;

use crate::error::{Result, SchedError};
use crate::{PerArm, Summary};

/// The run's summary in the run folder.
pub const RUN_SUMMARY: &str = "run_summary.json";
/// The run's clock readings in the run folder (what [`RunReport::split_wall_clock`] takes out).
pub const TIMINGS: &str = "timings.json";
/// The rack sheets of the run ([`crate::rack_sheet`]): to read, and to print.
pub const RACK_MD: &str = "rack.md";
/// See [`RACK_MD`].
pub const RACK_SVG: &str = "rack.svg";
/// The trace of the run ([`crate::trace`]).
pub const RUN_MCAP: &str = "run.mcap";
/// The subfolder of URScript parts ([`crate::urscript`]) and their manifest.
pub const SCRIPTS_DIR: &str = "scripts";
/// The URScript parts' manifest, in [`SCRIPTS_DIR`].
pub const SCRIPTS_MANIFEST: &str = "scripts.json";

/// Everything `ld-cli run` reports of a run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    /// The run's figures (its keys stand at the top level of the report).
    #[serde(flatten)]
    pub summary: Summary,
    /// The run folder, as given.
    pub outdir: String,
    /// The path of [`RUN_MCAP`].
    pub run_mcap: String,
    /// The path of the URScript parts' manifest ([`SCRIPTS_MANIFEST`]).
    pub scripts: String,
    /// How many URScript parts each arm's program has.
    pub script_parts: PerArm<usize>,
    /// The run id both URScript programs and the executor's programs carry (32 hex digits).
    pub run_id: String,
    /// Joint states per second in run.mcap.
    pub trace_rate_hz: f64,
    /// Strokes of the plan.
    pub strokes_total: usize,
    /// Which pen goes into which slot of each arm's rack (also `rack.md` / `rack.svg`).
    pub racks: PerArm<Vec<crate::rack_sheet::RackSlot>>,
    /// The summary `ld-cli plan` writes, when the run planned a photo or a scene (`None` for a
    /// plan given as a file).
    pub plan: Option<Value>,
    /// The physics dry-run, when asked for (`--sim`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sim: Option<SimReport>,
    /// Wall-clock times of the stages (ms).
    pub timings_ms: RunTimings,
}

/// The physics dry-run's part of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimReport {
    /// ld-sim's own figures of the dry-run (`ld_sim::SimFigures`: window, physics step,
    /// tracking errors, contacts, marks); their keys stand at this level.
    #[serde(flatten)]
    pub figures: Value,
    /// The simulated drawing against the painting (ld-sim's `Similarity`: MAE, SSIM).
    pub similarity: Value,
    /// The path of the simulated drawing (`sim_drawing.png`).
    pub sim_drawing: String,
    /// Wall-clock figures of the dry-run.
    pub timings_s: SimTimings,
}

/// Wall-clock figures of the dry-run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimTimings {
    /// Time the simulation took (s).
    pub simulation: f64,
    /// Simulated seconds per second of wall clock.
    pub real_time_factor: f64,
}

/// Wall-clock times of `ld-cli run`'s stages (ms).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunTimings {
    /// Reading or making the plan.
    pub plan: f64,
    /// Scheduling and verifying the run.
    pub schedule_verify: f64,
    /// Writing run.mcap, the URScript parts and the executor's programs.
    pub write: f64,
}

impl RunReport {
    /// The report as JSON, keys sorted at every level (the order `run_summary.json` has).
    pub fn to_json(&self) -> Result<Value> {
        serde_json::to_value(self).map_err(|e| SchedError::Write {
            what: RUN_SUMMARY.into(),
            reason: e.to_string(),
        })
    }

    /// The report without its clock readings (what `run_summary.json` holds: the same run
    /// after run) and the clock readings alone, in the same shape (what `timings.json` holds);
    /// [`ld_core::wall_clock`] says which keys those are.
    pub fn split_wall_clock(&self) -> Result<(Value, Value)> {
        let mut reproducible = self.to_json()?;
        let clock = ld_core::wall_clock::split_wall_clock(&mut reproducible);
        Ok((reproducible, clock))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testing;

    fn report(sim: Option<SimReport>) -> RunReport {
        let (plan, placement) = (testing::plan(), testing::placement());
        let mut params = crate::RunParams::for_placement(placement);
        params.single_arm = false;
        let run = crate::run(plan, placement, &params).expect("run");
        RunReport {
            summary: run.summary,
            outdir: "out".into(),
            run_mcap: "out/run.mcap".into(),
            scripts: "out/scripts/scripts.json".into(),
            script_parts: PerArm::from_fn(|_| 1),
            run_id: "0123456789abcdef0123456789abcdef".into(),
            trace_rate_hz: 20.0,
            strokes_total: plan.strokes.len(),
            racks: crate::RackSheet::of(plan, &run.schedule.timeline).arms,
            plan: None,
            sim,
            timings_ms: RunTimings {
                plan: 1.0,
                schedule_verify: 2.0,
                write: 3.0,
            },
        }
    }

    #[test]
    fn the_summary_stands_at_the_top_and_the_clock_readings_come_apart() {
        let sim = SimReport {
            figures: serde_json::json!({"step_s": 0.005, "contact_count": 0}),
            similarity: serde_json::json!({"mae": 4.0, "ssim": 0.8}),
            sim_drawing: "out/sim_drawing.png".into(),
            timings_s: SimTimings {
                simulation: 60.0,
                real_time_factor: 40.0,
            },
        };
        let r = report(Some(sim));
        let (kept, clock) = r.split_wall_clock().expect("json");
        // the summary's keys beside the report's own, sorted
        let keys: Vec<&String> = kept.as_object().expect("object").keys().collect();
        assert!(keys.windows(2).all(|w| w[0] < w[1]), "{keys:?}");
        assert_eq!(kept["makespan_s"], serde_json::json!(r.summary.makespan_s));
        assert_eq!(kept["run_id"], "0123456789abcdef0123456789abcdef");
        assert!(kept["plan"].is_null());
        assert_eq!(kept["sim"]["step_s"], 0.005);
        assert_eq!(kept["sim"]["similarity"]["ssim"], 0.8);
        assert!(kept.get("timings_ms").is_none() && kept["sim"].get("timings_s").is_none());
        assert_eq!(
            clock,
            serde_json::json!({
                "timings_ms": {"plan": 1.0, "schedule_verify": 2.0, "write": 3.0},
                "sim": {"timings_s": {"simulation": 60.0, "real_time_factor": 40.0}},
            })
        );
        // without a dry-run there is no "sim" at all
        let (kept, _) = report(None).split_wall_clock().expect("json");
        assert!(kept.get("sim").is_none());
    }
}
