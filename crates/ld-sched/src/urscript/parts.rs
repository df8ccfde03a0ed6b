//! Parts and manifest: both arms' programs cut into parts of at most
//! [`MAX_MOVES_PER_PART`] moves where the arm is at rest ([`program_parts`]), each part a
//! complete program that resumes where the one before ended, and what the manifest
//! (`scripts.json`) says of them ([`ScriptParts::manifest`]).

use std::fmt::Write as _;

use ld_kin::{Joints, PerArm, Placement, Pose, Side, check};

use crate::error::{Result, SchedError};
use crate::program::{ProgramParams, payload_cog_m};
use crate::timeline::Timeline;

use super::body::{Body, Cut, joints_str, pose_str_near, program_bodies, tool_lines};
use super::ids::{RunId, SyncTarget, fnv1a64, plan_hash};
use super::text::{HANDSHAKE_PROTOCOL, PartOf, line, wrap};

/// The manifest's `format`.
pub const SCRIPTS_FORMAT: &str = "layered-depth scripts 2";

/// The most motion statements (`movel`, `movej`, `movep`) one program part may hold: UR users
/// report programs failing to load or stream well above a few thousand targets.
pub const MAX_MOVES_PER_PART: usize = 2000;

/// The fewest motion statements a part may be asked to hold: a part also carries its
/// preamble and the `movej` it resumes with, so smaller parts would be mostly overhead.
pub const MIN_MOVES_PER_PART: usize = 20;

/// A requested part size, checked: [`MIN_MOVES_PER_PART`] to [`MAX_MOVES_PER_PART`].
pub fn check_max_moves(max_moves: usize) -> Result<usize> {
    check::whole_in_range(
        "max_moves_per_part",
        max_moves,
        MIN_MOVES_PER_PART,
        MAX_MOVES_PER_PART,
    )?;
    Ok(max_moves)
}

/// One part of an arm's program, a complete URScript program of its own.
#[derive(Debug, Clone, PartialEq)]
pub struct Part {
    /// 1-based part number.
    pub number: usize,
    /// Its file name, `left.001.script`.
    pub file: String,
    /// The program's text.
    pub text: String,
    /// Its motion statements.
    pub moves: usize,
    /// The first and last sync point (`ld_sync(window, ..)`) it reaches, if any.
    pub syncs: Option<(usize, usize)>,
    /// The arm's count of finished windows when it starts (its hello's entry, `LD_ENTRY`).
    pub entry: usize,
    /// The arm's count of finished windows when it ends.
    pub done_at_end: usize,
    /// The joints it expects the arm at when it starts (its position check, `ld_at`).
    pub start_q: Joints,
    /// FNV-1a 64 of the text's bytes, 16 hex digits.
    pub fnv1a64: String,
}

/// One arm's program parts.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmParts {
    /// In the order they run.
    pub parts: Vec<Part>,
    /// The TCP every part sets (`set_tcp`), in the tool flange frame.
    pub tcp: Pose,
    /// The arm's windows (the last sync point's count, 0 without any).
    pub windows: usize,
}

/// Both arms' programs in parts of at most [`MAX_MOVES_PER_PART`] moves, and what the
/// manifest (`scripts.json`) says of them.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptParts {
    pub run_id: RunId,
    /// `LD_PLAN_HASH`, the same as [`programs`]' (of the whole programs).
    ///
    /// [`programs`]: super::programs
    pub plan_hash: String,
    pub sync: SyncTarget,
    /// The most moves a part may hold ([`MAX_MOVES_PER_PART`] unless lowered).
    pub max_moves: usize,
    pub arms: PerArm<ArmParts>,
}

impl ScriptParts {
    /// The manifest, `scripts.json`: its format, the handshake protocol, run id, plan hash,
    /// the coordinator's address, and per arm the TCP, the payload (mass without and with a
    /// pen, centre of gravity in the flange frame, as the scripts set it) and the ordered
    /// parts with their file name, moves, sync range, entry count (the arm's finished windows
    /// when the part starts), count at its end, the joints it starts at (`start_q`, rad: its
    /// position check), byte size and FNV-1a 64.
    pub fn manifest(&self) -> serde_json::Value {
        let arm = |a: &ArmParts| {
            let parts: Vec<serde_json::Value> = a
                .parts
                .iter()
                .map(|p| {
                    serde_json::json!({
                        "part": p.number,
                        "file": p.file,
                        "moves": p.moves,
                        "first_sync": p.syncs.map(|s| s.0),
                        "last_sync": p.syncs.map(|s| s.1),
                        "entry": p.entry,
                        "done_at_end": p.done_at_end,
                        "start_q": p.start_q,
                        "bytes": p.text.len(),
                        "fnv1a64": p.fnv1a64,
                    })
                })
                .collect();
            let t = a.tcp.translation.vector;
            let r = a.tcp.rotation.scaled_axis();
            let params = ProgramParams::default();
            serde_json::json!({
                "tcp": [t.x, t.y, t.z, r.x, r.y, r.z],
                "payload": {
                    "without_pen_kg": params.payload_kg(false),
                    "with_pen_kg": params.payload_kg(true),
                    "cog_m": payload_cog_m(&a.tcp),
                },
                "windows": a.windows,
                "parts": parts,
            })
        };
        serde_json::json!({
            "format": SCRIPTS_FORMAT,
            "protocol": HANDSHAKE_PROTOCOL,
            "run_id": self.run_id.to_string(),
            "plan_hash": self.plan_hash,
            "sync": self.sync.to_string(),
            "max_moves_per_part": self.max_moves,
            "hash": "fnv1a64",
            "left": arm(&self.arms.left),
            "right": arm(&self.arms.right),
        })
    }
}

/// Both arms' programs of `timeline` (as [`programs`]) in parts of at most
/// [`MAX_MOVES_PER_PART`] moves each, `left.001.script`, `left.002.script`, ...
///
/// An arm whose program fits in one part gets exactly its [`programs`] text. Otherwise every
/// part is a complete program carrying the run id, the plan hash, its part number and entry
/// count; it checks that the arm stands where the part before ended, sets the TCP and the
/// gripper itself, starts (after the first) with a `movej` to where the part before ended (a
/// move of at most the position check's tolerance), and ends with `part <arm> <n> <done>`
/// instead of `bye` (the last sends `bye`). Parts end where the arm is at rest: between segments (pen up) where they can, at
/// a sync point inside a segment (its move stopped) only if one segment alone has too many
/// moves. Each arm has as many parts as it needs.
///
/// [`programs`]: super::programs
pub fn program_parts(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
) -> ScriptParts {
    program_parts_with(placement, timeline, sync, run_id, MAX_MOVES_PER_PART)
}

/// [`program_parts`] with parts of at most `max_moves` moves ([`check_max_moves`]).
///
/// Fails if `max_moves` is out of range, or if an arm moves more than `max_moves` times
/// without stopping anywhere a part could end ([`SchedError::PartTooLong`]).
pub fn program_parts_max(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
    max_moves: usize,
) -> Result<ScriptParts> {
    let max_moves = check_max_moves(max_moves)?;
    let parts = program_parts_with(placement, timeline, sync, run_id, max_moves);
    let too_long = Side::BOTH
        .into_iter()
        .flat_map(|side| parts.arms[side].parts.iter().map(move |p| (side, p)))
        .find(|(_, p)| p.moves > max_moves);
    match too_long {
        Some((side, p)) => Err(SchedError::PartTooLong {
            arm: side.name().to_string(),
            file: p.file.clone(),
            moves: p.moves,
            max_moves,
        }),
        None => Ok(parts),
    }
}

pub(super) fn program_parts_with(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
    max_moves: usize,
) -> ScriptParts {
    let bodies = program_bodies(placement, timeline);
    let hash = plan_hash(bodies.as_ref().map(|b| b.text.as_str()));
    let arms = PerArm::from_fn(|side| {
        let body = &bodies[side];
        let arm = timeline.arm(side);
        let cuts = choose_cuts(body, max_moves);
        let of = cuts.len() + 1;
        let mut parts = Vec::with_capacity(of);
        let mut from: Option<&Cut> = None;
        for n in 1..=of {
            let to = cuts.get(n - 1);
            let start = from.map_or(0, |c| c.at);
            let end = to.map_or(body.text.len(), |c| c.at);
            let slice = body.text.get(start..end).unwrap_or_default();
            let mut text_body = String::new();
            let mut moves = to.map_or(body.moves, |c| c.moves) - from.map_or(0, |c| c.moves);
            if let Some(c) = from {
                resume(&mut text_body, body, c, n);
                moves += 1;
            }
            text_body.push_str(slice);
            let done = to.map_or(body.done, |c| c.done);
            let entry = from.map_or(0, |c| c.done);
            let start_q = from.map_or(arm.q0, |c| c.q);
            let part = PartOf {
                n,
                of,
                entry,
                done,
                start_q,
            };
            let text = wrap(arm, side, &text_body, sync, run_id, &hash, part);
            let syncs = sync_range(slice);
            let file = format!("{}.{n:03}.script", side.name());
            parts.push(Part {
                number: n,
                fnv1a64: fnv1a64(text.as_bytes()),
                file,
                text,
                moves,
                syncs,
                entry,
                done_at_end: done,
                start_q,
            });
            from = to;
        }
        ArmParts {
            parts,
            tcp: body.tcp,
            windows: body.done,
        }
    });
    ScriptParts {
        run_id,
        plan_hash: hash,
        sync: sync.clone(),
        max_moves,
        arms,
    }
}

/// Where to cut `body` so that every part holds at most `max_moves` motions (counting the
/// `movej` each part after the first starts with): greedily the furthest cut that still
/// fits, a segment boundary if one fits, else a sync point inside a segment. A part with
/// no cut that fits (a single stretch of more than `max_moves` moves without a stop) is
/// left too long; the tests check that none is.
fn choose_cuts(body: &Body, max_moves: usize) -> Vec<Cut> {
    let mut out: Vec<Cut> = Vec::new();
    let (mut at, mut moves_at) = (0, 0);
    loop {
        let resume = usize::from(!out.is_empty());
        if body.moves - moves_at + resume <= max_moves {
            return out;
        }
        let fits = |c: &&Cut| c.at > at && c.moves - moves_at + resume <= max_moves;
        let best = body
            .cuts
            .iter()
            .rfind(|c| c.between_segments && fits(c))
            .or_else(|| body.cuts.iter().rfind(fits))
            .or_else(|| body.cuts.iter().find(|c| c.at > at));
        match best {
            Some(c) => {
                at = c.at;
                moves_at = c.moves;
                out.push(*c);
            }
            None => return out,
        }
    }
}

/// The first lines of part `n` (> 1): the TCP and the gripper as the part before left them,
/// and a `movej` to where it ended (no motion unless the arm was moved in between).
fn resume(s: &mut String, body: &Body, c: &Cut, n: usize) {
    line!(
        s,
        "  # continues where part {} ended (the arm at rest there)",
        n - 1
    );
    tool_lines(
        s,
        &body.tcp,
        c.gripper,
        &format!("the pen part {} held", n - 1),
    );
    line!(
        s,
        "  movej(get_inverse_kin({}, qnear={}), a={:.3}, v={:.3})  # where part {} ended",
        pose_str_near(&c.pose, c.rvec),
        joints_str(&c.q),
        body.accel,
        body.v_start,
        n - 1
    );
}

/// The first and last window of the `ld_sync(window, need)` lines in `text`.
fn sync_range(text: &str) -> Option<(usize, usize)> {
    let mut windows = text.lines().filter_map(|l| {
        l.strip_prefix("  ld_sync(")?
            .split(',')
            .next()?
            .trim()
            .parse::<usize>()
            .ok()
    });
    let first = windows.next()?;
    Some((first, windows.next_back().unwrap_or(first)))
}
