//! The motion model of the exported programs: what a UR controller would make of the text
//! that ships, and the check that it stays on the verified run.
//!
//! - `parse`: the statements of a URScript part of the generated subset ([`parse_script`]);
//! - `path`: the controller's path through a sequence of moves ([`reconstruct`]): `movej`
//!   linear in joint space, `movel` in Cartesian space, blends, `get_inverse_kin`;
//! - `blend`: the one blend-radius rule that keeps blends from overlapping
//!   ([`blend_radius`]);
//! - `body_points`: the body points deviations are measured at ([`BodyPoints`]);
//! - `check`: every point of a controller path against the verified trajectory and its
//!   window's reserved zone ([`check_arm`]);
//! - `sources`: the scripts and the executor's programs as controller paths, and the check of
//!   everything `ld-cli run` writes ([`check_exports`]).

mod blend;
mod body_points;
mod check;
mod parse;
mod path;
mod sources;
#[cfg(test)]
mod tests;

pub use blend::{BLEND_SHARE, blend_radius};
pub use body_points::{BodyPoints, deviation_m};
#[cfg(test)]
pub(crate) use check::retrace_deviation_m;
pub use check::{
    ANCHOR_RAD, ArmMotion, DEVIATION_LIMIT_MM, Figures, PEN_DOWN_LIMIT_MM, Place, ProgramPath,
    Refusal, check_arm,
};
pub use parse::{JointTarget, ScriptProgram, Statement, StatementKind, parse_script};
pub use path::{
    ControllerKin, ControllerPath, JOINT_STEP_RAD, LINEAR_STEP_M, Move, MoveKind, PathError, Piece,
    PieceKind, joint_blend_radius, pose_of, reconstruct, rotation_vector_near,
};
pub use sources::{MotionReport, check_exports, program_path, script_moves, script_path};
