//! Dual-arm coordinated parallel drawing for layered-depth (paper §IV-A): arm assignment
//! ([`assignment`]), the parallel timeline with pen changes and shared-zone reservations
//! ([`scheduler`], motions in [`moves`]), collision verification ([`verify`], exact capsule
//! distances in [`capsules`]), the trace MCAP ([`trace`]), URScript programs ([`urscript`])
//! and the run summary ([`summary`]). [`run`] strings them together.

pub mod assignment;
pub mod body;
pub mod capsules;
pub mod error;
pub mod handshake;
pub mod moves;
pub mod run;
pub mod scheduler;
pub mod summary;
pub mod timeline;
pub mod trace;
pub mod urscript;
pub mod verify;
pub mod zones;

pub use error::{Result, SchedError};
pub use ld_kin::PerArm;
pub use run::{Arms, Run, RunOverrides, RunParams, SingleArm, run};
pub use scheduler::{SchedParams, Schedule, StrokeTime, schedule};
pub use summary::Summary;
pub use timeline::{Activity, ArmTimeline, Cursor, RackStep, SampleTimes, Segment, Timeline};
pub use trace::TraceParams;
pub use verify::{VerifyParams, VerifyReport, Violation, verify};
