//! The parser of the motion model: the statements of an exported URScript program that move
//! the arm or change what it carries, in order, with their line numbers ([`ScriptProgram`]).
//!
//! It reads the subset [`crate::urscript`] writes, not general URScript: the program's own
//! lines (indented by exactly two spaces inside its `def`) of the forms
//!
//! - `movej([q1, …, q6], a=A, v=V[, r=R])` and `movej(get_inverse_kin(p[x, y, z, rx, ry, rz],
//!   qnear=[q1, …, q6]), a=A, v=V[, r=R])`;
//! - `movel(p[x, y, z, rx, ry, rz], a=A, v=V[, r=R])`;
//! - `ld_sync(done, need)`, `ld_at([q1, …, q6])` (the position check);
//! - `set_tcp(p[…])`, `set_tool_digital_out(0, True|False)`, `set_payload(m, [x, y, z])`,
//!   `sleep(s)`;
//! - and the constants `LD_ARM = "left"`, `LD_PART = n`, `LD_PARTS = n`, `LD_ENTRY = n`.
//!
//! Comments, blank lines and every other line of the program (the handshake's definitions,
//! the hello) are passed over; a motion of any other form (`movep`, `movec`, `servoj`, a move
//! with another argument, a move inside a definition or a block) is an error naming its line.

use ld_kin::{JOINTS, Joints, Side};

use crate::error::{Result, SchedError};
use crate::program::UrPose;

/// Where a `movej` goes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointTarget {
    /// Joint positions (rad).
    Joints(Joints),
    /// A pen-tip pose through the controller's inverse kinematics, on the solution nearest
    /// `qnear` (`get_inverse_kin(pose, qnear=…)`).
    Ik {
        /// The TCP pose in the base frame (m, rotation vector in rad).
        pose: UrPose,
        /// The joints the solution is chosen near (rad).
        qnear: Joints,
    },
}

/// One statement the motion model reads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StatementKind {
    /// `movej`: linear in joint space.
    Movej {
        /// Where it goes.
        target: JointTarget,
        /// Joint acceleration (rad/s²).
        accel: f64,
        /// Joint speed (rad/s).
        speed: f64,
        /// Blend radius (m; 0: stops there).
        blend_m: f64,
    },
    /// `movel`: linear in Cartesian space (the TCP's position and orientation).
    Movel {
        /// The TCP pose in the base frame.
        pose: UrPose,
        /// Tool acceleration (m/s²).
        accel: f64,
        /// Tool speed (m/s).
        speed: f64,
        /// Blend radius (m).
        blend_m: f64,
    },
    /// `ld_sync(window, need)`: this arm has finished `window` windows; go on once the other
    /// arm has finished `need`.
    Sync {
        /// The arm's count of finished windows.
        window: usize,
        /// The other arm's count it waits for.
        need: usize,
    },
    /// `ld_at(q)`: the position check (the arm must stand at `q`).
    At {
        /// The joints it expects (rad).
        q: Joints,
    },
    /// `set_tcp(pose)`: the TCP in the tool flange frame.
    Tcp {
        /// The pose.
        pose: UrPose,
    },
    /// `set_tool_digital_out(0, closed)`: the gripper.
    Gripper {
        /// `true`: closed (holding a pen).
        closed: bool,
    },
    /// `set_payload(mass, cog)`.
    Payload {
        /// Mass (kg).
        mass_kg: f64,
        /// Centre of gravity in the flange frame (m).
        cog_m: [f64; 3],
    },
    /// `sleep(s)`.
    Sleep {
        /// Seconds.
        s: f64,
    },
}

impl StatementKind {
    /// `true` for a motion (`movej`, `movel`).
    pub fn is_motion(&self) -> bool {
        matches!(self, Self::Movej { .. } | Self::Movel { .. })
    }

    /// The blend radius of a motion (m; `None` for anything else).
    pub fn blend_m(&self) -> Option<f64> {
        match self {
            Self::Movej { blend_m, .. } | Self::Movel { blend_m, .. } => Some(*blend_m),
            _ => None,
        }
    }
}

/// A statement and its line (1-based) in the program's text.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Statement {
    /// Line number, 1-based.
    pub line: usize,
    /// What it does.
    pub kind: StatementKind,
}

/// What the motion model reads of one program: its name, the constants that say which arm
/// and part it is, and its statements in order.
#[derive(Debug, Clone, PartialEq)]
pub struct ScriptProgram {
    /// The `def` line's name.
    pub name: String,
    /// `LD_ARM`.
    pub arm: Option<Side>,
    /// `LD_PART`.
    pub part: Option<usize>,
    /// `LD_PARTS`.
    pub parts: Option<usize>,
    /// `LD_ENTRY`: the arm's count of finished windows the program starts from.
    pub entry: Option<usize>,
    /// The statements, in order.
    pub statements: Vec<Statement>,
}

impl ScriptProgram {
    /// The joints of the first position check (`ld_at`) before any motion, if there is one.
    pub fn start_q(&self) -> Option<Joints> {
        self.statements
            .iter()
            .take_while(|s| !s.kind.is_motion())
            .find_map(|s| match s.kind {
                StatementKind::At { q } => Some(q),
                _ => None,
            })
    }

    /// The TCP the program sets first (`set_tcp`), if it does.
    pub fn tcp(&self) -> Option<UrPose> {
        self.statements.iter().find_map(|s| match s.kind {
            StatementKind::Tcp { pose } => Some(pose),
            _ => None,
        })
    }
}

/// Reads `text` (a program named `file` in errors) as [`ScriptProgram`].
pub fn parse_script(file: &str, text: &str) -> Result<ScriptProgram> {
    let mut name = None;
    let mut out = ScriptProgram {
        name: String::new(),
        arm: None,
        part: None,
        parts: None,
        entry: None,
        statements: Vec::new(),
    };
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let err = |reason: String| SchedError::Script {
            file: file.to_owned(),
            line,
            reason,
        };
        let code = strip_comment(raw).trim_end();
        if code.trim().is_empty() {
            continue;
        }
        if name.is_none() {
            let n = code
                .strip_prefix("def ")
                .and_then(|r| r.strip_suffix("():"))
                .ok_or_else(|| err("the first line must be `def NAME():` in column 1".into()))?;
            name = Some(n.to_owned());
            continue;
        }
        let Some(stmt) = code.strip_prefix("  ").filter(|s| !s.starts_with(' ')) else {
            // deeper: inside a definition or a block; `end` in column 1 closes the program
            let inner = code.trim_start();
            if MOTION_CALLS.iter().any(|m| calls(inner, m)) {
                return Err(err(format!(
                    "a motion inside a definition or a block: {}",
                    inner
                )));
            }
            continue;
        };
        if let Some(kind) = statement(stmt).map_err(&err)? {
            out.statements.push(Statement { line, kind });
        } else if let Some((key, value)) = stmt.split_once(" = ") {
            let value = value.trim();
            match key {
                "LD_ARM" => {
                    out.arm = Some(match value.trim_matches('"') {
                        "left" => Side::Left,
                        "right" => Side::Right,
                        other => return Err(err(format!("LD_ARM {other:?}"))),
                    })
                }
                "LD_PART" => out.part = Some(whole(value).map_err(&err)?),
                "LD_PARTS" => out.parts = Some(whole(value).map_err(&err)?),
                "LD_ENTRY" => out.entry = Some(whole(value).map_err(&err)?),
                _ => {}
            }
        } else if MOTION_CALLS.iter().any(|m| calls(stmt, m)) {
            return Err(err(format!("not a motion of the exported form: {stmt}")));
        }
    }
    out.name = name.ok_or_else(|| SchedError::Script {
        file: file.to_owned(),
        line: 1,
        reason: "an empty program".into(),
    })?;
    Ok(out)
}

/// Calls that move the arm: every one must be of a form [`statement`] reads.
const MOTION_CALLS: &[&str] = &[
    "movej", "movel", "movep", "movec", "servoj", "servoc", "speedj", "speedl", "stopj", "stopl",
];

/// `true` if `code` calls `f` (the name directly followed by `(`, not part of another name).
fn calls(code: &str, f: &str) -> bool {
    code.match_indices(f).any(|(i, _)| {
        let before = code[..i].chars().next_back();
        let after = code[i + f.len()..].chars().next();
        !before.is_some_and(|c| c.is_ascii_alphanumeric() || c == '_') && after == Some('(')
    })
}

/// The line without its comment (a `#` outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quoted = false;
    for (i, c) in line.char_indices() {
        match c {
            '"' => quoted = !quoted,
            '#' if !quoted => return &line[..i],
            _ => {}
        }
    }
    line
}

fn whole(s: &str) -> std::result::Result<usize, String> {
    s.trim()
        .parse()
        .map_err(|_| format!("expected a whole number, got {s:?}"))
}

fn number(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("expected a number, got {s:?}"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("expected a finite number, got {s:?}"))
    }
}

/// The numbers of `[a, b, …]` (or `p[…]` with `prefix` "p"), exactly `n` of them.
fn list<const N: usize>(s: &str, prefix: &str) -> std::result::Result<[f64; N], String> {
    let inner = s
        .trim()
        .strip_prefix(prefix)
        .and_then(|r| r.strip_prefix('['))
        .and_then(|r| r.strip_suffix(']'))
        .ok_or_else(|| format!("expected {prefix}[…], got {s:?}"))?;
    let v: Vec<f64> = inner
        .split(',')
        .map(number)
        .collect::<std::result::Result<_, _>>()?;
    v.try_into()
        .map_err(|v: Vec<f64>| format!("expected {N} numbers, got {}", v.len()))
}

/// The arguments of a call's parentheses, split at top-level commas.
fn args(inner: &str) -> Vec<&str> {
    let mut out = Vec::new();
    let (mut depth, mut start) = (0i32, 0usize);
    for (i, c) in inner.char_indices() {
        match c {
            '(' | '[' => depth += 1,
            ')' | ']' => depth -= 1,
            ',' if depth == 0 => {
                out.push(inner[start..i].trim());
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(inner[start..].trim());
    out
}

/// The inside of `f(…)` when `code` is exactly that call.
fn call<'a>(code: &'a str, f: &str) -> Option<&'a str> {
    code.strip_prefix(f)?.strip_prefix('(')?.strip_suffix(')')
}

/// `a=`, `v=` and `r=` of a move (`r` optional, 0 without it).
fn move_args(rest: &[&str]) -> std::result::Result<(f64, f64, f64), String> {
    let (mut a, mut v, mut r) = (None, None, 0.0);
    for arg in rest {
        let (k, val) = arg
            .split_once('=')
            .ok_or_else(|| format!("expected a=, v= or r=, got {arg:?}"))?;
        let x = number(val)?;
        match k.trim() {
            "a" => a = Some(x),
            "v" => v = Some(x),
            "r" => r = x,
            other => return Err(format!("a move argument {other:?} the model does not read")),
        }
    }
    match (a, v) {
        (Some(a), Some(v)) if a > 0.0 && v > 0.0 && r >= 0.0 => Ok((a, v, r)),
        _ => Err("a move needs a > 0, v > 0 and r ≥ 0".into()),
    }
}

/// The statement `code` is, `None` if it is none the model reads.
fn statement(code: &str) -> std::result::Result<Option<StatementKind>, String> {
    if let Some(inner) = call(code, "movej") {
        let a = args(inner);
        let (first, rest) = a.split_first().ok_or("an empty movej")?;
        let target = match call(first, "get_inverse_kin") {
            Some(ik) => {
                let ik = args(ik);
                let [pose, near] = ik.as_slice() else {
                    return Err(format!(
                        "expected get_inverse_kin(p[…], qnear=[…]), got {first}"
                    ));
                };
                let near = near
                    .strip_prefix("qnear=")
                    .ok_or_else(|| format!("expected qnear=[…], got {near}"))?;
                JointTarget::Ik {
                    pose: list::<6>(pose, "p")?,
                    qnear: list::<JOINTS>(near, "")?,
                }
            }
            None => JointTarget::Joints(list::<JOINTS>(first, "")?),
        };
        let (accel, speed, blend_m) = move_args(rest)?;
        return Ok(Some(StatementKind::Movej {
            target,
            accel,
            speed,
            blend_m,
        }));
    }
    if let Some(inner) = call(code, "movel") {
        let a = args(inner);
        let (first, rest) = a.split_first().ok_or("an empty movel")?;
        let (accel, speed, blend_m) = move_args(rest)?;
        return Ok(Some(StatementKind::Movel {
            pose: list::<6>(first, "p")?,
            accel,
            speed,
            blend_m,
        }));
    }
    if let Some(inner) = call(code, "ld_sync") {
        let a = args(inner);
        let [w, n] = a.as_slice() else {
            return Err(format!("expected ld_sync(done, need), got {code}"));
        };
        return Ok(Some(StatementKind::Sync {
            window: whole(w)?,
            need: whole(n)?,
        }));
    }
    if let Some(inner) = call(code, "ld_at") {
        return Ok(Some(StatementKind::At {
            q: list::<JOINTS>(inner, "")?,
        }));
    }
    if let Some(inner) = call(code, "set_tcp") {
        return Ok(Some(StatementKind::Tcp {
            pose: list::<6>(inner, "p")?,
        }));
    }
    if let Some(inner) = call(code, "set_tool_digital_out") {
        let closed = match args(inner).as_slice() {
            ["0", "True"] => true,
            ["0", "False"] => false,
            _ => {
                return Err(format!(
                    "expected set_tool_digital_out(0, True|False), got {code}"
                ));
            }
        };
        return Ok(Some(StatementKind::Gripper { closed }));
    }
    if let Some(inner) = call(code, "set_payload") {
        let a = args(inner);
        let [m, cog] = a.as_slice() else {
            return Err(format!("expected set_payload(mass, [x, y, z]), got {code}"));
        };
        return Ok(Some(StatementKind::Payload {
            mass_kg: number(m)?,
            cog_m: list::<3>(cog, "")?,
        }));
    }
    if let Some(inner) = call(code, "sleep") {
        return Ok(Some(StatementKind::Sleep { s: number(inner)? }));
    }
    Ok(None)
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "def left_drawing_002():
  # a note: movel(p[0, 0, 0, 0, 0, 0], a=1, v=1)
  LD_ARM = \"left\"
  LD_PART = 2
  LD_PARTS = 3
  LD_ENTRY = 14
  def ld_at(q):
    local actual = get_actual_joint_positions()
  end
  ld_at([0.1, -1.2, 1.3, -1.4, -1.5, 0.6])  # where the part starts
  set_tcp(p[0.000000, 0.000000, 0.120000, 0.000000, 0.000000, 0.000000])
  set_tool_digital_out(0, True)  # gripper closed
  set_payload(0.820, [0.0000, 0.0000, 0.0600])  # tool and pen
  movej(get_inverse_kin(p[0.1, 0.2, 0.3, 3.0, 0.1, 0.0], qnear=[0.1, -1.2, 1.3, -1.4, -1.5, 0.6]), a=1.000, v=0.500)
  ld_sync(14, 3)
  movej([0.2, -1.2, 1.3, -1.4, -1.5, 0.6], a=1.000, v=0.8000, r=0.0020)
  movel(p[0.1, 0.2, 0.25, 3.0, 0.1, 0.0], a=0.500, v=0.0400, r=0.0005)
  sleep(0.5)  # the gripper opens
  ld_send(\"bye\")
end
";

    #[test]
    fn the_exported_forms_are_read_with_their_lines() {
        let p = parse_script("left.002.script", TEXT).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(p.name, "left_drawing_002");
        assert_eq!(
            (p.arm, p.part, p.parts, p.entry),
            (Some(Side::Left), Some(2), Some(3), Some(14))
        );
        let lines: Vec<usize> = p.statements.iter().map(|s| s.line).collect();
        assert_eq!(lines, [10, 11, 12, 13, 14, 15, 16, 17, 18]);
        assert_eq!(p.start_q(), Some([0.1, -1.2, 1.3, -1.4, -1.5, 0.6]));
        assert_eq!(p.tcp(), Some([0.0, 0.0, 0.12, 0.0, 0.0, 0.0]));
        assert!(matches!(
            p.statements[4].kind,
            StatementKind::Movej {
                target: JointTarget::Ik { .. },
                blend_m: 0.0,
                ..
            }
        ));
        assert_eq!(
            p.statements[5].kind,
            StatementKind::Sync {
                window: 14,
                need: 3
            }
        );
        assert_eq!(p.statements[6].kind.blend_m(), Some(0.002));
        assert!(matches!(
            p.statements[7].kind,
            StatementKind::Movel { speed, .. } if speed == 0.04
        ));
        assert_eq!(p.statements[8].kind, StatementKind::Sleep { s: 0.5 });
        assert_eq!(
            p.statements[3].kind,
            StatementKind::Payload {
                mass_kg: 0.82,
                cog_m: [0.0, 0.0, 0.06]
            }
        );
    }

    #[test]
    fn other_motions_are_refused_with_their_line() {
        for (from, to, needle) in [
            (
                "movel(p[0.1, 0.2, 0.25",
                "movep(p[0.1, 0.2, 0.25",
                "line 17: not a motion",
            ),
            ("r=0.0005)", "t=2)", "line 17: a move argument \"t\""),
            ("r=0.0020)", "r=-1)", "line 16: a move needs"),
            (
                "-1.5, 0.6], a=1.000, v=0.8000",
                "-1.5], a=1.000, v=0.8000",
                "expected 6 numbers",
            ),
            (
                "    local actual",
                "    movej([0, 0, 0, 0, 0, 0], a=1, v=1)\n    local actual",
                "a motion inside",
            ),
            ("def left_drawing_002():", "# def", "first line"),
            ("ld_sync(14, 3)", "ld_sync(14)", "line 15: expected ld_sync"),
            (
                "0.2, 0.3, 3.0, 0.1, 0.0], qnear",
                "0.2, 0.3, 3.0, nan, 0.0], qnear",
                "finite",
            ),
        ] {
            let text = TEXT.replacen(from, to, 1);
            assert_ne!(text, TEXT, "{from}");
            match parse_script("left.002.script", &text) {
                Ok(_) => panic!("read: {to}"),
                Err(e) => assert!(e.to_string().contains(needle), "{needle:?} not in {e}"),
            }
        }
        let e = parse_script("x.script", "").map(|_| ());
        assert!(
            matches!(e, Err(SchedError::Script { line: 1, .. })),
            "{e:?}"
        );
    }
}
