//! What the motion check reads: each exported program as the controller's path
//! ([`ProgramPath`]) — a URScript part from its text ([`script_path`]), an executor program
//! from its steps ([`program_path`]: `movej` through each `q`, `movel` through each pose with
//! its blend) — and the check of everything `ld-cli run` writes ([`check_exports`]).

use ld_kin::{Joints, PerArm, Placement, Side};

use crate::error::{Result, SchedError};
use crate::program::{ArmProgram, Step};
use crate::timeline::Timeline;
use crate::urscript::ScriptParts;

use super::check::{ArmMotion, ProgramPath, check_arm};
use super::parse::{JointTarget, ScriptProgram, StatementKind, parse_script};
use super::path::{ControllerKin, Move, MoveKind, PathError, pose_of, reconstruct};

/// The moves of a parsed script (targets resolved through the controller's inverse
/// kinematics), the kinematics it sets up (its TCP) and where it starts: `start`, else its
/// position check, else its first `movej`'s joints.
pub fn script_moves<'a>(
    placement: &'a Placement,
    side: Side,
    file: &str,
    program: &ScriptProgram,
    start: Option<Joints>,
) -> Result<(ControllerKin<'a>, Joints, Vec<Move>)> {
    let err = |line: usize, reason: String| SchedError::Script {
        file: file.to_owned(),
        line,
        reason,
    };
    let tcp = program.tcp().ok_or_else(|| {
        err(
            1,
            "the program sets no TCP (set_tcp) before it moves".into(),
        )
    })?;
    let kin = ControllerKin::new(placement, side, pose_of(&tcp));
    let first_joints = program.statements.iter().find_map(|s| match s.kind {
        StatementKind::Movej {
            target: JointTarget::Joints(q),
            ..
        } => Some(q),
        _ => None,
    });
    let start = start
        .or_else(|| program.start_q())
        .or(first_joints)
        .ok_or_else(|| {
            err(
                1,
                "no position check and no joint target: where does it start?".into(),
            )
        })?;
    let mut moves = Vec::new();
    let mut q = start;
    let mut moved = false;
    for st in &program.statements {
        let (kind, target, blend_m) = match st.kind {
            StatementKind::Movej {
                target, blend_m, ..
            } => {
                let target = match target {
                    JointTarget::Joints(q) => q,
                    JointTarget::Ik { pose, qnear } => {
                        kin.ik_near(&pose_of(&pose), &qnear).ok_or_else(|| {
                            err(
                                st.line,
                                "get_inverse_kin finds no joint state for this pose".into(),
                            )
                        })?
                    }
                };
                (MoveKind::Joint, target, blend_m)
            }
            StatementKind::Movel { pose, blend_m, .. } => {
                let target = kin.ik_near(&pose_of(&pose), &q).ok_or_else(|| {
                    err(
                        st.line,
                        "the controller finds no joint state for this movel's pose".into(),
                    )
                })?;
                (MoveKind::Linear, target, blend_m)
            }
            StatementKind::Tcp { pose } if moved && pose != tcp => {
                return Err(err(
                    st.line,
                    "the program changes its TCP after it has moved".into(),
                ));
            }
            _ => continue,
        };
        moves.push(Move {
            line: st.line,
            kind,
            q: target,
            tcp: kin.tcp_pose(&target),
            blend_m,
        });
        q = target;
        moved = true;
    }
    Ok((kin, start, moves))
}

fn path_error(file: &str, moves: &[Move], e: PathError) -> SchedError {
    SchedError::Script {
        file: file.to_owned(),
        line: moves.get(e.index).map_or(1, |m| m.line),
        reason: e.reason,
    }
}

/// The controller's path through the URScript program `text` (named `file`) of `side`'s arm,
/// from `start` (default: its position check).
pub fn script_path(
    placement: &Placement,
    side: Side,
    file: &str,
    text: &str,
    start: Option<Joints>,
) -> Result<ProgramPath> {
    let program = parse_script(file, text)?;
    let (kin, start, moves) = script_moves(placement, side, file, &program, start)?;
    let path = reconstruct(&kin, start, moves.clone()).map_err(|e| path_error(file, &moves, e))?;
    Ok(ProgramPath {
        file: file.to_owned(),
        unit: "line",
        path,
    })
}

/// The controller's path through the executor's program `program` (named `file`): its steps'
/// `movej` waypoints (no blend) and `movel` poses (each with its blend radius), from its start
/// state, with the TCP it sets.
pub fn program_path(
    placement: &Placement,
    program: &ArmProgram,
    file: &str,
) -> Result<ProgramPath> {
    let side = if program.side == Side::Right.name() {
        Side::Right
    } else {
        Side::Left
    };
    let kin = ControllerKin::new(placement, side, pose_of(&program.tcp));
    let mut moves = Vec::new();
    let mut q: Joints = program.start_q;
    for (i, step) in program.steps.iter().enumerate() {
        let line = i + 1;
        match step {
            Step::Movej { q: targets, .. } => {
                for t in targets {
                    moves.push(Move {
                        line,
                        kind: MoveKind::Joint,
                        q: *t,
                        tcp: kin.tcp_pose(t),
                        blend_m: 0.0,
                    });
                    q = *t;
                }
            }
            Step::Movel { poses, blend_m, .. } => {
                for (p, r) in poses.iter().zip(blend_m) {
                    let pose = pose_of(p);
                    let t = kin.ik_near(&pose, &q).ok_or_else(|| SchedError::Script {
                        file: file.to_owned(),
                        line,
                        reason: "the controller finds no joint state for a pose of this movel"
                            .into(),
                    })?;
                    moves.push(Move {
                        line,
                        kind: MoveKind::Linear,
                        q: t,
                        tcp: pose,
                        blend_m: *r,
                    });
                    q = t;
                }
            }
            _ => {}
        }
    }
    let path = reconstruct(&kin, program.start_q, moves.clone())
        .map_err(|e| path_error(file, &moves, e))?;
    Ok(ProgramPath {
        file: file.to_owned(),
        unit: "step",
        path,
    })
}

/// What the motion check found on everything `ld-cli run` writes.
#[derive(Debug, Clone, PartialEq)]
pub struct MotionReport {
    /// Each arm's URScript parts.
    pub scripts: PerArm<ArmMotion>,
    /// Each arm's executor program.
    pub executor: PerArm<ArmMotion>,
}

impl MotionReport {
    /// The first refusal (the left arm's scripts, the right's, then the executor's), as the
    /// error to report.
    pub fn refusal(&self) -> Option<SchedError> {
        for (arms, _) in [(&self.scripts, "scripts"), (&self.executor, "executor")] {
            for side in Side::BOTH {
                if let Some(r) = &arms[side].refused {
                    return Some(r.error(side));
                }
            }
        }
        None
    }
}

/// Checks both arms' URScript parts (`scripts`) and executor programs (`programs`, their
/// files named `executor/left.json` …) against the verified `timeline` (see
/// [`super::check`]); the four checks run side by side. Fails only if a program cannot be
/// read as the controller would run it (a pose out of reach, a form the model does not
/// read); what strays is in the report ([`MotionReport::refusal`]).
pub fn check_exports(
    placement: &Placement,
    timeline: &Timeline,
    scripts: &ScriptParts,
    programs: &PerArm<ArmProgram>,
) -> Result<MotionReport> {
    let script_paths = |side: Side| -> Result<Vec<ProgramPath>> {
        scripts.arms[side]
            .parts
            .iter()
            .map(|p| script_path(placement, side, &p.file, &p.text, Some(p.start_q)))
            .collect()
    };
    let exec_path = |side: Side| -> Result<Vec<ProgramPath>> {
        let file = format!(
            "{}/{}.json",
            crate::program_files::PROGRAMS_DIR,
            side.name()
        );
        Ok(vec![program_path(placement, &programs[side], &file)?])
    };
    let jobs: [(Side, bool); 4] = [
        (Side::Left, true),
        (Side::Right, true),
        (Side::Left, false),
        (Side::Right, false),
    ];
    let results: Vec<Result<ArmMotion>> = std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .map(|&(side, script)| {
                scope.spawn(move || {
                    let paths = if script {
                        script_paths(side)?
                    } else {
                        exec_path(side)?
                    };
                    Ok(check_arm(placement, timeline.arm(side), &paths))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    Err(SchedError::Write {
                        what: "the motion check".into(),
                        reason: "a check thread panicked".into(),
                    })
                })
            })
            .collect()
    });
    let mut it = results.into_iter();
    let mut next = || {
        it.next().unwrap_or_else(|| {
            Err(SchedError::Write {
                what: "the motion check".into(),
                reason: "a check is missing".into(),
            })
        })
    };
    let (sl, sr, el, er) = (next()?, next()?, next()?, next()?);
    Ok(MotionReport {
        scripts: PerArm::new(sl, sr),
        executor: PerArm::new(el, er),
    })
}
