//! The scripts route's resume inside a part ([`resume`]): from a part's text (the text that
//! ships, read by the motion model's parser), the arm's count of finished windows and its
//! actual joints, a recovery program that takes the arm back along the path it stopped on to
//! where that window starts, and the resume part that goes on from there.
//!
//! The window after `ld_sync(w, …)` (or, for the window a part starts in, the part's start)
//! up to the next `ld_sync` is rebuilt as the controller runs it ([`crate::motion::reconstruct`]:
//! chords and blends); the arm must stand within [`OFF_PATH_RAD`] (every joint) of a point of
//! it, else [`SchedError::OffPath`]. The recovery program checks that the arm still stands
//! where it stopped (the position check of every part, [`super::START_TOLERANCE_RAD`]), sets
//! the tool as the arm has it there, and goes back through the window's waypoints in reverse:
//! each move the kind of the one it undoes (`movej` linear in joint space, `movel` in
//! Cartesian space: the same line back), at that move's acceleration and speed, the blends
//! of the waypoints it passes capped by the one blend rule ([`crate::motion::blend_radius`])
//! on the reversed moves' lengths, none where it starts or stops; where the window opened or
//! closed the gripper the recovery sets it back as it was before, at the same place (the pen
//! goes back into its slot, or is gripped again). The resume part is the part's program with
//! its hello entering at `w` (`LD_ENTRY`), its position check at the window's start, the tool
//! set as the part has it there, and the part's text from that `ld_sync` on.

use std::fmt::Write as _;

use ld_kin::{JOINTS, Joints, Placement, Side};

use crate::error::{Result, SchedError};
use crate::motion::{
    ControllerKin, ControllerPath, Move, MoveKind, PieceKind, ScriptProgram, StatementKind,
    blend_radius, parse_script, pose_of, reconstruct, script_moves,
};
use crate::moves::GRIP_S;

use super::body::{blend_str, joints_str, payload_line, pose_str_near, tool_lines};
use super::text::{HELLO_FIRST_LINE, START_TOLERANCE_RAD, hello, recovery_program};

/// How far (rad, every joint) the arm may stand from the path of the window it stopped in.
pub const OFF_PATH_RAD: f64 = 0.02;

/// What [`resume`] makes.
#[derive(Debug, Clone, PartialEq)]
pub struct Resume {
    /// The resume part: the part's program entered at the window.
    pub text: String,
    /// The recovery program: the arm back along its path to where the window starts.
    pub recovery: String,
    /// Where the window starts: the joints the recovery ends at and the resume part checks.
    pub start_q: Joints,
    /// How far (rad, the largest joint difference) the arm stood from the path.
    pub distance_rad: f64,
}

/// One window of a part as the controller runs it.
pub(crate) struct Window<'a> {
    pub(crate) side: Side,
    pub(crate) part: usize,
    pub(crate) kin: ControllerKin<'a>,
    pub(crate) program: ScriptProgram,
    /// The line the window starts at (its `ld_sync`), `None` at the part's start.
    pub(crate) sync_line: Option<usize>,
    /// The line of the next `ld_sync` (`usize::MAX` without one).
    pub(crate) end_line: usize,
    /// The window's moves.
    pub(crate) moves: Vec<Move>,
    /// Each move's acceleration and speed.
    pub(crate) speeds: Vec<(f64, f64)>,
    /// The controller's path through them.
    pub(crate) path: ControllerPath,
}

impl Window<'_> {
    /// Where the window starts.
    pub(crate) fn start_q(&self) -> Joints {
        self.path.start
    }

    /// Waypoint `i`: the window's start (0) or the target of move `i - 1`.
    fn waypoint(&self, i: usize) -> Joints {
        if i == 0 {
            self.path.start
        } else {
            self.moves[i - 1].q
        }
    }

    /// The line of waypoint `i` (its move's; the window's start: its `ld_sync`, or the part's
    /// first gripper line).
    fn line_of(&self, i: usize) -> usize {
        if i > 0 {
            return self.moves[i - 1].line;
        }
        self.sync_line.unwrap_or_else(|| {
            self.program
                .statements
                .iter()
                .find(|s| matches!(s.kind, StatementKind::Gripper { .. }))
                .map_or(0, |s| s.line)
        })
    }

    /// The gripper lines between waypoint `i` and the next move (or the window's end).
    fn toggles_at(&self, i: usize) -> bool {
        let (from, to) = (
            self.line_of(i),
            self.moves.get(i).map_or(self.end_line, |m| m.line),
        );
        self.program.statements.iter().any(|s| {
            s.line > from && s.line < to && matches!(s.kind, StatementKind::Gripper { .. })
        })
    }

    /// The gripper as the program has it after line `line` (closed: holding a pen).
    fn gripper_at(&self, line: usize) -> bool {
        self.program
            .statements
            .iter()
            .take_while(|s| s.line <= line)
            .filter_map(|s| match s.kind {
                StatementKind::Gripper { closed } => Some(closed),
                _ => None,
            })
            .last()
            .unwrap_or(false)
    }
}

fn max_abs(a: &Joints, b: &Joints) -> f64 {
    (0..JOINTS).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

/// The window of the part `text` after `window` of the arm's windows are finished.
pub(crate) fn window_of<'a>(
    placement: &'a Placement,
    text: &str,
    window: usize,
) -> Result<Window<'a>> {
    let program = parse_script("the part", text)?;
    let side = program.arm.ok_or_else(|| SchedError::Script {
        file: "the part".into(),
        line: 1,
        reason: "it names no arm (LD_ARM)".into(),
    })?;
    let part = program.part.unwrap_or(1);
    let entry = program.entry.unwrap_or(0);
    let file = format!("{}.{part:03}.script", side.name());
    let err = |line: usize, reason: String| SchedError::Script {
        file: file.clone(),
        line,
        reason,
    };
    let sync_line = program.statements.iter().rev().find_map(|s| match s.kind {
        StatementKind::Sync { window: w, .. } if w == window => Some(s.line),
        _ => None,
    });
    if sync_line.is_none() && window != entry {
        return Err(err(
            1,
            format!(
                "the part enters with {entry} of the arm's windows finished and reports no window {window} (no ld_sync({window}, …))"
            ),
        ));
    }
    let from = sync_line.unwrap_or(0);
    let end_line = program
        .statements
        .iter()
        .find_map(|s| match s.kind {
            StatementKind::Sync { window: w, .. } if s.line > from && w > window => Some(s.line),
            _ => None,
        })
        .unwrap_or(usize::MAX);
    let (kin, part_start, all) = script_moves(placement, side, &file, &program, None)?;
    let start = all
        .iter()
        .rev()
        .find(|m| m.line < from)
        .map_or(part_start, |m| m.q);
    let moves: Vec<Move> = all
        .into_iter()
        .filter(|m| m.line > from && m.line < end_line)
        .collect();
    let speeds = moves
        .iter()
        .map(|m| {
            program
                .statements
                .iter()
                .find(|s| s.line == m.line)
                .and_then(|s| match s.kind {
                    StatementKind::Movej { accel, speed, .. }
                    | StatementKind::Movel { accel, speed, .. } => Some((accel, speed)),
                    _ => None,
                })
                .unwrap_or((0.5, 0.1))
        })
        .collect();
    let path = reconstruct(&kin, start, moves.clone()).map_err(|e| {
        err(
            moves.get(e.index).map_or(1, |m| m.line),
            e.reason.to_string(),
        )
    })?;
    Ok(Window {
        side,
        part,
        kin,
        program,
        sync_line,
        end_line,
        moves,
        speeds,
        path,
    })
}

/// Where on a window's path the arm stands: the piece, the point and its distance (rad).
#[derive(Debug, Clone, Copy)]
pub(crate) struct OnPath {
    /// The piece (`None`: the window has no motion).
    pub(crate) piece: Option<usize>,
    /// The nearest point.
    pub(crate) q: Joints,
    /// Its distance (rad, the largest joint difference).
    pub(crate) distance_rad: f64,
}

/// The point of `path` nearest `q` (the largest joint difference; between two states of a
/// piece joint-linear, at `q`'s projection).
pub(crate) fn locate(path: &ControllerPath, q: &Joints) -> OnPath {
    let mut best = OnPath {
        piece: None,
        q: path.start,
        distance_rad: max_abs(&path.start, q),
    };
    for (k, piece) in path.pieces.iter().enumerate() {
        for pair in piece.q.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            let d: Joints = std::array::from_fn(|j| b[j] - a[j]);
            let len2: f64 = d.iter().map(|x| x * x).sum();
            let s = if len2 > 0.0 {
                ((0..JOINTS).map(|j| (q[j] - a[j]) * d[j]).sum::<f64>() / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let p: Joints = std::array::from_fn(|j| a[j] + d[j] * s);
            let dist = max_abs(&p, q);
            if dist < best.distance_rad {
                best = OnPath {
                    piece: Some(k),
                    q: p,
                    distance_rad: dist,
                };
            }
        }
    }
    best
}

/// The recovery program and the resume part of the part `part_text` for an arm that had
/// finished `window` of its windows and stands at `actual_q` (see the module).
///
/// Fails with [`SchedError::OffPath`] when the arm stands farther than [`OFF_PATH_RAD`] from
/// every point of the window's path, with [`SchedError::Script`] for a text the motion model
/// does not read or a window the part does not hold.
pub fn resume(
    placement: &Placement,
    part_text: &str,
    window: usize,
    actual_q: Joints,
) -> Result<Resume> {
    let w = window_of(placement, part_text, window)?;
    let on = locate(&w.path, &actual_q);
    if on.distance_rad > OFF_PATH_RAD || !on.distance_rad.is_finite() {
        return Err(SchedError::OffPath {
            arm: w.side.name().to_owned(),
            part: w.part,
            window,
            distance_rad: on.distance_rad,
            limit_rad: OFF_PATH_RAD,
        });
    }
    let recovery = recovery_text(&w, window, &actual_q, &on)?;
    let text = resume_text(&w, part_text, window)?;
    Ok(Resume {
        text,
        recovery,
        start_q: w.start_q(),
        distance_rad: on.distance_rad,
    })
}

/// The recovery program (see the module).
fn recovery_text(w: &Window<'_>, window: usize, actual_q: &Joints, on: &OnPath) -> Result<String> {
    // the first waypoint to go back to, the kind and speeds of the move there, and whether
    // the arm is on its way from it (its gripper lines have run)
    let (first, kind, speeds, mid_chord) = match on.piece.map(|k| &w.path.pieces[k]) {
        None => (0, MoveKind::Joint, (1.0, 0.1), false),
        Some(piece) => {
            let k = piece.index;
            let chord = matches!(piece.kind, PieceKind::MovejChord | PieceKind::MovelChord);
            if chord && max_abs(&on.q, &w.waypoint(k + 1)) > START_TOLERANCE_RAD {
                (k, w.moves[k].kind, w.speeds[k], true)
            } else {
                // at a waypoint (a chord's end, or rounding it on a blend): a small joint move
                // onto it, where its gripper lines may have run already
                (k + 1, MoveKind::Joint, w.speeds[k], false)
            }
        }
    };
    // the gripper as the arm has it (where its gripper lines may or may not have run: as
    // before them, and set so again there)
    let gripper = if mid_chord {
        w.gripper_at(w.moves[first].line)
    } else {
        w.gripper_at(w.line_of(first))
    };
    let tcp_flange = w
        .program
        .tcp()
        .map(|p| pose_of(&p))
        .ok_or_else(|| SchedError::Script {
            file: format!("{}.{:03}.script", w.side.name(), w.part),
            line: 1,
            reason: "the part sets no TCP".into(),
        })?;
    let mut s = String::new();
    tool_lines(&mut s, &tcp_flange, gripper, "the pen it holds");
    // the moves: onto waypoint `first`, then back through the ones before it
    let mut targets: Vec<(usize, MoveKind, (f64, f64))> = vec![(first, kind, speeds)];
    for i in (1..=first).rev() {
        targets.push((i - 1, w.moves[i - 1].kind, w.speeds[i - 1]));
    }
    let mut from = *actual_q;
    let mut rvec: Option<[f64; 3]> = None;
    for (n, &(i, kind, (accel, speed))) in targets.iter().enumerate() {
        let q = w.waypoint(i);
        let toggles = w.toggles_at(i);
        let last = n + 1 == targets.len();
        if max_abs(&from, &q) > 1e-9 {
            // the blend at waypoint i: the forward one, capped on the reversed moves' lengths;
            // none where the recovery starts, stops or works the gripper
            let r = if n == 0 || last || toggles {
                0.0
            } else {
                let want = w.moves.get(i.wrapping_sub(1)).map_or(0.0, |m| m.blend_m);
                let p = |q: &Joints| w.kin.tcp_pose(q).translation.vector;
                let next = w.waypoint(i - 1);
                blend_radius(want, (p(&q) - p(&from)).norm(), (p(&next) - p(&q)).norm())
            };
            match kind {
                MoveKind::Joint => {
                    let _ = writeln!(
                        s,
                        "  movej({}, a={accel:.3}, v={speed:.4}, r={})",
                        joints_str(&q),
                        blend_str(r)
                    );
                }
                MoveKind::Linear => {
                    let pose = w.kin.tcp_pose(&q);
                    let text = pose_str_near(&pose, rvec);
                    rvec = Some(crate::motion::rotation_vector_near(&pose.rotation, rvec));
                    let _ = writeln!(
                        s,
                        "  movel({text}, a={accel:.3}, v={speed:.4}, r={})",
                        blend_str(r)
                    );
                }
            }
            from = q;
        }
        if toggles {
            let before = w.gripper_at(w.line_of(i));
            let what = if before {
                "gripper closed again: the pen it held here"
            } else {
                "gripper open again: the pen back where it was"
            };
            let _ = writeln!(
                s,
                "  set_tool_digital_out(0, {})  # {what}",
                if before { "True" } else { "False" }
            );
            let _ = writeln!(s, "{}", payload_line(&tcp_flange, before));
            let _ = writeln!(s, "  sleep({GRIP_S})  # the gripper works");
        }
    }
    Ok(recovery_program(w.side, w.part, window, actual_q, &s))
}

/// The resume part (see the module): the part's own text when the window starts with it.
fn resume_text(w: &Window<'_>, text: &str, window: usize) -> Result<String> {
    let Some(sync_line) = w.sync_line else {
        return Ok(text.to_owned());
    };
    let err = |reason: &str| SchedError::Script {
        file: format!("{}.{:03}.script", w.side.name(), w.part),
        line: 1,
        reason: reason.to_owned(),
    };
    let marker = format!("\n{HELLO_FIRST_LINE}\n");
    let at = text
        .find(&marker)
        .map(|i| i + 1)
        .ok_or_else(|| err("no hello of the form the scripts write"))?;
    let start_q = w
        .program
        .start_q()
        .ok_or_else(|| err("no position check (ld_at) before the part moves"))?;
    let mut own = String::new();
    hello(&mut own, &start_q);
    if !text[at..].starts_with(&own) {
        return Err(err("its hello is not of the form the scripts write"));
    }
    let entry = w.program.entry.unwrap_or(0);
    let mut out = String::with_capacity(text.len());
    for l in text[..at].lines() {
        if l.starts_with("  LD_ENTRY = ") {
            let _ = writeln!(out, "  LD_ENTRY = {window}");
        } else if l.starts_with("  # Part ") {
            let from = format!("entered with {entry} of");
            let _ = writeln!(
                out,
                "{}",
                l.replacen(&from, &format!("entered with {window} of"), 1)
            );
        } else {
            let _ = writeln!(out, "{l}");
        }
    }
    hello(&mut out, &w.start_q());
    let _ = writeln!(
        out,
        "  # resumes part {} after window {window}, where the arm's recovery program left it",
        w.part
    );
    let tcp = w
        .program
        .tcp()
        .map(|p| pose_of(&p))
        .ok_or_else(|| err("the part sets no TCP"))?;
    tool_lines(
        &mut out,
        &tcp,
        w.gripper_at(sync_line),
        "the pen held there",
    );
    for l in text.lines().skip(sync_line - 1) {
        let _ = writeln!(out, "{l}");
    }
    Ok(out)
}
