//! `run.mcap`: the run for robotics viewers, written with the `mcap` crate (zstd chunks, chunk
//! index, summary). Foxglove's well-known schemas (protobuf, from the `foxglove` crate) for
//! Foxglove, and beside them the ROS 2 messages ([`crate::ros2`], CDR) that Rerun's MCAP
//! importer turns into archetypes (it decodes Foxglove's transforms, images and point clouds
//! too, but not its joint states or scene entities). Its topics, schemas and contents are
//! contract 4 (ARCHITECTURE.md, "Contract 4: `run.mcap`", holds the table).
//!
//! The modules: [`TraceParams`] and [`JointSeries`] say what to write (`params`); `encode`
//! holds the messages' encodings and the topic names; `events` the timeline of plan
//! messages, finished strokes and canvas snapshots; `levels` the stroke clouds
//! ([`StrokeLevels`]); `scene` the `/scene` entities; `stroke_arms` the per-arm stroke record
//! (`/run/stroke_arm`, [`logged_stroke_arms`] reads it back); `writer` writes the file
//! ([`write_run_mcap`], [`run_mcap_bytes`]); `out` the message writer both files share;
//! `cell_log` the flight recorder of a run on the cell, `cell_log.mcap` ([`CellLog`]).
//!
//! Every message's log time and publish time are its time in the run (ns from the start).
//! Joint states and transforms are sampled at `rate_hz` (20 Hz by default, lowered for very
//! long runs so that there are at most `max_ticks` samples).

mod cell_log;
mod encode;
mod events;
mod levels;
mod out;
mod params;
mod scene;
mod stroke_arms;
#[cfg(test)]
mod tests;
mod writer;

pub use cell_log::{
    CELL_LOG_FILE, CellLog, EVENTS_TOPIC, STATE_SCHEMA, STATE_TOPIC, actual_joint_topic,
    actual_tcp_topic,
};
pub use encode::{joint_topic, robot_description_topic, ros2_joint_topic};
pub use levels::StrokeLevels;
pub use params::{JointSeries, TraceParams};
pub use stroke_arms::{STROKE_ARM_SCHEMA, STROKE_ARM_TOPIC, StrokeArm, logged_stroke_arms};
pub use writer::{run_mcap_bytes, write_run_mcap};
