//! Program text: the handshake (protocol [`HANDSHAKE_PROTOCOL`]) and the rest a program has
//! around its body ([`wrap`]: the notes, the constants, `ld_halt`, `ld_send` and `ld_sync`,
//! the position check `ld_at`, the `ld_link` thread, the hello, and the end), and both arms'
//! whole programs ([`programs`]).

use std::fmt::Write as _;

use ld_kin::{JOINTS, Joints, PerArm, Placement, Side};

use crate::timeline::{ArmTimeline, Timeline};

use super::body::{Body, joints_str, program_bodies};
use super::ids::{RunId, SyncTarget, plan_hash};

/// One line of a program.
macro_rules! line {
    ($s:expr, $($arg:tt)*) => {{
        let _ = writeln!($s, $($arg)*);
    }};
}

pub(super) use line;

/// Which part of an arm's program one file is, and where it starts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct PartOf {
    /// 1-based.
    pub(super) n: usize,
    /// How many parts the arm's program has.
    pub(super) of: usize,
    /// The arm's count of finished windows when the part starts (its hello's entry).
    pub(super) entry: usize,
    /// The arm's count of finished windows when the part ends (its `part` line).
    pub(super) done: usize,
    /// The joints the part expects the arm at when it starts (the position check).
    pub(super) start_q: Joints,
}

/// The handshake protocol the programs speak (`LD_PROTOCOL`, and the manifest's).
pub const HANDSHAKE_PROTOCOL: u32 = 2;

/// How far (rad) each actual joint may be from where a part starts (`ld_at`).
pub const START_TOLERANCE_RAD: f64 = 0.01;

/// The link thread's beat period (s), and while the main thread waits at a sync point.
pub const BEAT_S: f64 = 0.5;
/// The beat period while the main thread waits at a sync point (s): a release is seen soon.
pub const BEAT_WAITING_S: f64 = 0.05;
/// How long the link thread goes without an answer to its beats before it halts (s).
pub const LINK_TIMEOUT_S: f64 = 2.0;

/// The program around `body`: comments, the handshake (constants, `ld_halt`, `ld_send`,
/// `ld_sync`, the position check `ld_at`, the `ld_link` thread, the sync channel's hello),
/// the position check at the part's start, the body, `part …` or `bye` and the end.
pub(super) fn wrap(
    arm: &ArmTimeline,
    side: Side,
    body: &str,
    sync: &SyncTarget,
    run_id: RunId,
    plan_hash: &str,
    part: PartOf,
) -> String {
    let mut s = String::with_capacity(body.len() + 8192);
    notes(&mut s, arm, side, part);
    constants(&mut s, side, sync, run_id, plan_hash, part);
    halt_send_and_sync(&mut s);
    position_check(&mut s);
    link_thread(&mut s);
    hello(&mut s, &part.start_q);
    s.push_str(body);
    ending(&mut s, side, part);
    s
}

/// The program's name: `left_drawing`, or `left_drawing_002` for a part of several.
pub(super) fn program_name(side: Side, part: &PartOf) -> String {
    if part.of > 1 {
        format!("{}_drawing_{:03}", side.name(), part.n)
    } else {
        format!("{}_drawing", side.name())
    }
}

/// The program's `def` line and the notes for whoever opens it.
fn notes(s: &mut String, arm: &ArmTimeline, side: Side, part: PartOf) {
    let name = program_name(side, &part);
    let (segments, end) = (arm.segments.len(), arm.end_s());
    // The framing a controller's secondary interface (port 30002) takes a program in: `def`
    // in column 1 first, every other line indented, `end` in column 1 last, nothing outside
    // (Universal Robots' "Connecting to URControl" page); the controller runs the program the
    // text defines, no call line needed (the UR Client Library sends `def test_fun(): … end`
    // so in its program-execution test). The notes go inside it.
    line!(s, "def {name}():");
    line!(
        s,
        "  # layered-depth: the {side} arm's program ({segments} segments, ends at t = {end:.3} s)."
    );
    line!(s, "  # Poses: UR base frame, pen tip as TCP.");
    line!(
        s,
        "  # Handshake (protocol {HANDSHAKE_PROTOCOL}): on the PC at LD_SYNC_HOST (both controllers must"
    );
    line!(
        s,
        "  # reach it) start python -m ldcore.sync, then the parts; ld_sync(done, need) reports this"
    );
    line!(
        s,
        "  # arm's finished windows and waits until the other arm has finished `need` of its own."
    );
    line!(
        s,
        "  # Two connections: the main program's \"ld\" (hello, reports, part/bye) and the ld_link"
    );
    line!(
        s,
        "  # thread's \"ld_link\" (beats, each answered with the other arm's count or -1, a fault)."
    );
    line!(
        s,
        "  # Any fault, a failed send or {LINK_TIMEOUT_S:.0} s without an answer stops the program with a popup."
    );
}

/// The constants: the arm, the coordinator's address, the run id, the plan hash, the
/// protocol, the part (number, count) and its entry count.
fn constants(
    s: &mut String,
    side: Side,
    sync: &SyncTarget,
    run_id: RunId,
    plan_hash: &str,
    part: PartOf,
) {
    line!(s, "  LD_ARM = \"{}\"", side.name());
    line!(s, "  LD_SYNC_HOST = \"{}\"", sync.host);
    line!(s, "  LD_SYNC_PORT = {}", sync.port);
    line!(s, "  LD_RUN_ID = \"{run_id}\"");
    line!(s, "  LD_PLAN_HASH = \"{plan_hash}\"");
    line!(s, "  LD_PROTOCOL = {HANDSHAKE_PROTOCOL}");
    line!(
        s,
        "  # Part {} of {} of this arm's program, entered with {} of its windows finished: the",
        part.n,
        part.of,
        part.entry
    );
    line!(s, "  # coordinator accepts the parts in turn.");
    line!(s, "  LD_PART = {}", part.n);
    line!(s, "  LD_PARTS = {}", part.of);
    line!(s, "  LD_ENTRY = {}", part.entry);
}

/// The handshake's globals, `ld_halt(why)`, `ld_send(line)` (every send on the sync channel,
/// checked) and `ld_sync(done, need)`.
fn halt_send_and_sync(s: &mut String) {
    line!(s, "  global ld_other = 0");
    line!(s, "  global ld_fault = False");
    line!(s, "  global ld_linked = False");
    line!(s, "  global ld_waiting = False");
    halt_def(s);
    // socket_send_line returns whether the send succeeded (URScript manual, socket_send_line)
    line!(s, "  def ld_send(text):");
    line!(s, "    if not socket_send_line(text, \"ld\"):");
    line!(
        s,
        "      ld_halt(\"lost the handshake coordinator (a send failed)\")"
    );
    line!(s, "    end");
    line!(s, "  end");
    line!(s, "  def ld_sync(done, need):");
    line!(
        s,
        "    ld_send(str_cat(LD_ARM, str_cat(\" \", str_cat(to_str(done), str_cat(\" \", to_str(need))))))"
    );
    line!(s, "    ld_waiting = True");
    line!(s, "    while ld_fault or ld_other < need:");
    line!(s, "      if ld_fault:");
    line!(
        s,
        "        ld_halt(\"the handshake coordinator holds both arms (a fault): see its log\")"
    );
    line!(s, "      end");
    line!(s, "      sync()");
    line!(s, "    end");
    line!(s, "    ld_waiting = False");
    line!(s, "  end");
}

/// `ld_halt(why)`: a popup naming the program's trouble, and halt.
fn halt_def(s: &mut String) {
    line!(s, "  def ld_halt(why):");
    line!(
        s,
        "    popup(str_cat(\"layered-depth: \", why), title=\"layered-depth\", error=True)"
    );
    line!(s, "    halt");
    line!(s, "  end");
}

/// The joints' names in the position check's popup, base first.
const JOINT_NAMES: [&str; JOINTS] = [
    "1 (base)",
    "2 (shoulder)",
    "3 (elbow)",
    "4 (wrist 1)",
    "5 (wrist 2)",
    "6 (wrist 3)",
];

/// `ld_at(q)`: the arm's actual joints within [`START_TOLERANCE_RAD`] of `q`, each, or a
/// popup naming the part and the joint, and halt.
fn position_check(s: &mut String) {
    // norm of a number is its absolute value (as the UR Client Library's
    // external_control.urscript uses it on one joint's speed)
    line!(s, "  def ld_joint_at(joint, actual, want):");
    line!(s, "    if norm(actual - want) > {START_TOLERANCE_RAD}:");
    line!(
        s,
        "      ld_halt(str_cat(LD_ARM, str_cat(\" part \", str_cat(to_str(LD_PART), str_cat(\": joint \", str_cat(joint, str_cat(\" is \", str_cat(to_str(actual - want), \" rad from where the part starts: jog the arm there, then start the part again\"))))))))"
    );
    line!(s, "    end");
    line!(s, "  end");
    line!(s, "  def ld_at(q):");
    line!(s, "    local actual = get_actual_joint_positions()");
    for (j, name) in JOINT_NAMES.iter().enumerate() {
        line!(s, "    ld_joint_at(\"{name}\", actual[{j}], q[{j}])");
    }
    line!(s, "  end");
}

/// The `ld_link` thread: its own connection (the link channel), its `link` line and answer,
/// then a beat every [`BEAT_S`] (every [`BEAT_WAITING_S`] while the main program waits),
/// each answered with the other arm's count (or -1: a fault); [`LINK_TIMEOUT_S`] without an
/// answer halts the program.
fn link_thread(s: &mut String) {
    // the globals are assigned without a declaration in the thread, as Universal Robots' own
    // external_control.urscript does; only this thread uses "ld_link" while it runs
    line!(s, "  thread ld_link():");
    line!(
        s,
        "    if not socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld_link\"):"
    );
    line!(
        s,
        "      ld_halt(str_cat(\"no handshake coordinator at \", str_cat(LD_SYNC_HOST, \" (link)\")))"
    );
    line!(s, "    end");
    line!(
        s,
        "    if not socket_send_line(str_cat(\"link \", str_cat(LD_ARM, str_cat(\" \", str_cat(LD_RUN_ID, str_cat(\" \", to_str(LD_PART)))))), \"ld_link\"):"
    );
    line!(
        s,
        "      ld_halt(\"lost the handshake coordinator (a send failed)\")"
    );
    line!(s, "    end");
    line!(
        s,
        "    local r = socket_read_ascii_float(1, \"ld_link\", 10.0)"
    );
    line!(s, "    if r[0] != 1 or r[1] != 0:");
    line!(
        s,
        "      ld_halt(\"the handshake coordinator refused the link: see its log\")"
    );
    line!(s, "    end");
    line!(s, "    ld_linked = True");
    line!(
        s,
        "    local quiet = 0  # seconds of beats without an answer"
    );
    line!(s, "    while True:");
    line!(s, "      if not socket_send_line(\"beat\", \"ld_link\"):");
    line!(
        s,
        "        ld_halt(\"lost the handshake coordinator (a send failed)\")"
    );
    line!(s, "      end");
    // a failed read or a timeout gives [0, nan] (URScript manual, socket_read_ascii_float)
    line!(
        s,
        "      r = socket_read_ascii_float(1, \"ld_link\", {BEAT_S})"
    );
    line!(s, "      if r[0] == 1:");
    line!(s, "        quiet = 0");
    line!(s, "        if r[1] < 0:");
    line!(s, "          ld_fault = True");
    line!(s, "        elif r[1] > ld_other:");
    line!(s, "          ld_other = r[1]");
    line!(s, "        end");
    line!(s, "        if ld_waiting:");
    line!(s, "          sleep({BEAT_WAITING_S})");
    line!(s, "        else:");
    line!(s, "          sleep({BEAT_S})");
    line!(s, "        end");
    line!(s, "      else:");
    // a read that fails at once (a closed connection) counts its whole timeout: the thread
    // halts sooner, never later
    line!(s, "        quiet = quiet + {BEAT_S}");
    line!(s, "        if quiet >= {LINK_TIMEOUT_S}:");
    line!(
        s,
        "          ld_halt(\"no answer from the handshake coordinator for {LINK_TIMEOUT_S:.0} s\")"
    );
    line!(s, "        end");
    line!(s, "        sync()");
    line!(s, "      end");
    line!(s, "    end");
    line!(s, "  end");
}

/// The first line of the hello ([`hello`]): where the handshake's own code ends and a part's
/// hello begins.
pub(super) const HELLO_FIRST_LINE: &str =
    "  if not socket_open(LD_SYNC_HOST, LD_SYNC_PORT, \"ld\"):";

/// The sync channel and its hello (`hello <arm> <run id> <plan hash> <part> <entry>`, answered
/// `(0)`), the position check at `start_q`, and the `ld_link` thread started and linked.
pub(super) fn hello(s: &mut String, start_q: &Joints) {
    line!(s, "{HELLO_FIRST_LINE}");
    line!(
        s,
        "    ld_halt(str_cat(\"no handshake coordinator at \", LD_SYNC_HOST))"
    );
    line!(s, "  end");
    line!(
        s,
        "  ld_send(str_cat(\"hello \", str_cat(LD_ARM, str_cat(\" \", str_cat(LD_RUN_ID, str_cat(\" \", str_cat(LD_PLAN_HASH, str_cat(\" \", str_cat(to_str(LD_PART), str_cat(\" \", to_str(LD_ENTRY)))))))))))"
    );
    line!(s, "  ld_hello = socket_read_ascii_float(1, \"ld\", 10.0)");
    line!(s, "  if ld_hello[0] != 1 or ld_hello[1] != 0:");
    line!(
        s,
        "    ld_halt(\"the handshake coordinator refused this program (another run or plan, or a fault): see its log\")"
    );
    line!(s, "  end");
    line!(
        s,
        "  ld_at({})  # where the part starts: nothing moves unless the arm is there",
        joints_str(start_q)
    );
    line!(s, "  ld_link_thread = run ld_link()");
    line!(s, "  while not ld_linked:");
    line!(s, "    sync()");
    line!(s, "  end");
}

/// A recovery program of `side`'s arm (`<arm>_recovery_<part>`): the notes, `LD_ARM` and
/// `LD_PART` (the popup names them), `ld_halt` and the position check at `start_q` (where
/// the arm stopped) before `body`. No handshake: it runs before the coordinator takes the
/// resumed parts, the other arm standing meanwhile.
pub(super) fn recovery_program(
    side: Side,
    part: usize,
    window: usize,
    start_q: &Joints,
    body: &str,
) -> String {
    let mut s = String::with_capacity(body.len() + 2048);
    line!(s, "def {}_recovery_{part:03}():", side.name());
    line!(
        s,
        "  # layered-depth: the {side} arm's recovery: back along the path it stopped on (part"
    );
    line!(
        s,
        "  # {part}, after window {window}) to where that window starts. Run it while the other arm stands."
    );
    line!(s, "  LD_ARM = \"{}\"", side.name());
    line!(s, "  LD_PART = {part}");
    halt_def(&mut s);
    position_check(&mut s);
    line!(
        s,
        "  ld_at({})  # where the arm stopped: nothing moves unless it is still there",
        joints_str(start_q)
    );
    s.push_str(body);
    line!(s, "end");
    s
}

/// `part …` (or `bye` after the last part), the link thread stopped, both connections closed
/// and the end.
fn ending(s: &mut String, side: Side, part: PartOf) {
    if part.n < part.of {
        line!(
            s,
            "  ld_send(\"part {} {} {}\")  # part {} next",
            side.name(),
            part.n,
            part.done,
            part.n + 1
        );
    } else {
        line!(s, "  ld_send(\"bye\")");
    }
    line!(s, "  kill ld_link_thread");
    // the thread is gone: closing its connection here is no shared use
    line!(s, "  socket_close(\"ld_link\")");
    line!(s, "  socket_close(\"ld\")");
    line!(s, "end");
}

/// Both arms' URScript programs of `timeline`, reaching the coordinator at `sync`, carrying
/// `run_id` and the plan hash of both.
pub fn programs(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
) -> PerArm<String> {
    let bodies = program_bodies(placement, timeline);
    whole_programs(timeline, &bodies, sync, run_id)
}

/// Both arms' `bodies` as whole programs of one part each, with the plan hash of both.
fn whole_programs(
    timeline: &Timeline,
    bodies: &PerArm<Body>,
    sync: &SyncTarget,
    run_id: RunId,
) -> PerArm<String> {
    let hash = plan_hash(bodies.as_ref().map(|b| b.text.as_str()));
    PerArm::from_fn(|side| {
        let arm = timeline.arm(side);
        let part = PartOf {
            n: 1,
            of: 1,
            entry: 0,
            done: bodies[side].done,
            start_q: arm.q0,
        };
        wrap(arm, side, &bodies[side].text, sync, run_id, &hash, part)
    })
}

/// Both arms' whole programs by the fixed-step rule
/// ([`super::body::fixed_step_bodies`]): for the break-check.
#[cfg(test)]
pub(crate) fn fixed_step_programs(
    placement: &Placement,
    timeline: &Timeline,
    sync: &SyncTarget,
    run_id: RunId,
) -> PerArm<String> {
    let bodies = super::body::fixed_step_bodies(placement, timeline);
    whole_programs(timeline, &bodies, sync, run_id)
}

/// The URScript program of `side`'s arm in `timeline` (one of [`programs`]).
pub fn program(
    placement: &Placement,
    timeline: &Timeline,
    side: Side,
    sync: &SyncTarget,
    run_id: RunId,
) -> String {
    let mut both = programs(placement, timeline, sync, run_id);
    std::mem::take(&mut both[side])
}
