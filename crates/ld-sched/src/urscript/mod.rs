//! URScript programs, one per arm, from the verified timeline; [`program_parts`] cuts each into
//! parts of at most [`MAX_MOVES_PER_PART`] moves (`left.001.script`, ...) with a manifest.
//!
//! Poses are in the UR controller's base frame (DH frame 0 of the URDF) with the pen tip as
//! the TCP (`set_tcp`). Pen-down parts of a stroke (descend, approach, draw, lift) become
//! `movel` through the path's waypoints at the phase's pen-tip speed (draw, approach or travel
//! speed, m/s) with a small blend: each phase's path through the waypoints of `pen_down`
//! (Douglas–Peucker with a bound on the whole body: a straight descent, approach or lift is
//! one `movel`); pen-up moves become `movej` through joint waypoints at the
//! highest joint speed the timed path uses (rad/s) and the cell's joint acceleration, the last
//! one of a move to above a rack slot or a stroke's start (and the first move of every part
//! after the first) as `movej(get_inverse_kin(pose, qnear=joints))`: the controller reads
//! `movel` poses with its own calibration, so the poses that matter are reached the same way,
//! on the IK branch nearest our nominal joints; the pen is gripped and released with tool
//! digital output 0, and the payload set to match (`set_payload`,
//! [`crate::program::ProgramParams::payload_kg`], the rule of the executor's programs too).
//! The move before a sync point (`ld_sync`) stops there (no blend): the controller runs the
//! next statement as soon as the robot enters a blend radius, so a blended move would report
//! its window done early.
//!
//! The two programs keep the verified order with the handshake of [`crate::handshake`]: at
//! its sync points a program calls `ld_sync(done, need)`, which reports to the coordinator
//! (`python -m ldcore.sync` on a PC both controllers reach, [`SyncTarget`]) how many of its
//! windows are done and, if it needs more of the other arm's than it knows of, waits until
//! the coordinator says the other arm has done them. The scheduled waits need no `sleep`.
//!
//! The handshake, protocol 2 ([`HANDSHAKE_PROTOCOL`]; the coordinator's side is
//! `ldcore.sync`): each program opens two connections to the coordinator. On the main
//! program's, the *sync channel* (`"ld"`), it first says `hello <arm> <run id> <plan hash>
//! <part> <entry>` (the part's number and the arm's count of finished windows it starts
//! from) and stops with a popup unless the coordinator answers `(0)`: both programs of one
//! run carry the same [`RunId`] (random, chosen when the scripts are written) and the same
//! plan hash (FNV-1a 64 of both arms' motion text, [`programs`]), so a stale or swapped
//! script is refused. Then it checks that the arm stands where the part starts (every joint
//! within [`START_TOLERANCE_RAD`], `ld_at`, else a popup naming the part and the joint, and
//! halt), reports at its sync points (`<arm> <done> <need>`, no answer) and ends with
//! `part <arm> <n> <done>` or `bye`; every send is checked (a failed one halts). The
//! `ld_link` thread opens the *link channel* (`"ld_link"`), says `link <arm> <run id>
//! <part>` (answered `(0)`), then sends `beat` every [`BEAT_S`] (every [`BEAT_WAITING_S`]
//! while the program waits at a sync point), each answered `(n)`: the other arm's count of
//! finished windows, or `(-1)` for the coordinator's latched fault, on which the program
//! stops with a popup at its next sync point. No answer for [`LINK_TIMEOUT_S`] (reads time
//! out or fail) halts the program with a popup. The main program never uses the link
//! channel while the thread runs, the thread never the sync channel.
//!
//! The modules: `ids` (the coordinator's address, the run id, the plan hash), `body` (the
//! statement builder: each arm's program body from its timeline), `pen_down` and `pen_up`
//! (the waypoints and blends), `straight` (the statements before they are written, the stop
//! before a sync point), `text` (the program around a body, [`programs`]), `parts` (the parts
//! and their manifest, [`program_parts`]) and `resume` (the resume inside a part: a
//! recovery program back along the path the arm stopped on, and the part entered at that
//! window, [`resume()`]).

#[cfg(test)]
mod check;

mod body;
mod ids;
mod parts;
mod pen_down;
mod pen_up;
mod resume;
mod straight;
#[cfg(test)]
pub(crate) mod tests;
#[cfg(test)]
mod tests_parts;
#[cfg(test)]
mod tests_resume;
mod text;

pub use ids::{RunId, SyncTarget, fnv1a64};
pub use parts::{
    ArmParts, MAX_MOVES_PER_PART, MIN_MOVES_PER_PART, Part, SCRIPTS_FORMAT, ScriptParts,
    check_max_moves, program_parts, program_parts_max,
};
#[cfg(test)]
pub(crate) use pen_up::piece_corners as pen_up_corners;
pub use resume::{OFF_PATH_RAD, Resume, resume};
#[cfg(test)]
pub(crate) use text::fixed_step_programs;
pub use text::{
    BEAT_S, BEAT_WAITING_S, HANDSHAKE_PROTOCOL, LINK_TIMEOUT_S, START_TOLERANCE_RAD, program,
    programs,
};
