"""Runs a run's URScript parts on both controllers as a controller runs programs: their text
sent to its secondary interface.

``python -m ldcore.cell scripts RUN_DIR --left IP --right IP [--resume]``

``ld-cli run`` writes each arm's program in parts (``scripts/left.001.script``, ...) with a
manifest, ``scripts/scripts.json``. This runner:

1. reads the manifest and checks every part against it (there, in order, of its size and
   FNV-1a 64 hash, all of one run id and plan hash) before it sends anything;
2. asks each controller's Dashboard server (TCP 29999) ``PolyscopeVersion`` (5.6 or later:
   ``is in remote control`` exists from 5.6, UR Client Library's G5 command table), ``is in
   remote control`` (``true``), ``robotmode`` (``Robotmode: RUNNING``) and ``safetystatus``
   (``Safetystatus: NORMAL``);
3. starts the handshake coordinator (:mod:`ldcore.sync`) in this process, on the address and
   port the scripts name, accepting only the two controllers' addresses, keeping its state
   file ``RUN_DIR/sync_state.json``;
4. per arm, both arms at once, part after part: sends the part's text to the controller's
   secondary interface (TCP 30002, which compiles and runs a program sent as ``def`` in
   column 1 to ``end`` in column 1, each line ending in ``\\n``: Universal Robots'
   "Connecting to URControl"; a new program replaces the one running), knows it started by
   its hello at the coordinator and ended by its end line (``part ...`` or ``bye``), waits
   for ``programState`` to leave ``PLAYING``, and sends the next. The connection stays open
   and is read all along (the controller streams its state on it, and "at least 79 bytes
   have to be read from socket before closing"); the runner keeps the arm's actual joints
   from it (JointData).

Every poll (``--poll``) asks both Dashboard servers ``safetystatus``, ``robotmode`` and
``programState``. Anything but ``NORMAL``, ``RUNNING`` and ``PLAYING``/``STOPPED`` — a
protective or other safety stop, a paused program — a coordinator fault (a program that
stopped before its end, a lost link), a part that does not say hello within
``--start-timeout``, or a lost connection sends ``stop`` to both arms and ends with one line
naming the arm, the part and what was seen (exit 1). The three questions are answered one
after the other, so a program found paused has its safety status and robot mode asked again:
a stop that came between the questions is named as the stop.

**Resume** (``--resume``, after a stop: clear it on the pendant first): from the
coordinator's state file, each arm that stopped in the middle of a part gets a recovery
program and a resume part from ``ldcore.urscript_resume`` (its part's text, the count of
windows it had finished, its actual joints): one arm at a time the recovery program is sent
and followed to its end (the arm back along its verified path to where that window started;
the other arm stands), then the coordinator starts from the state file (``--resume``) and both
arms go on: the resume part (its position check at the window's start, a hello entering at
that count, the rest of the part) and the parts after it. An arm whose part had ended goes
on with the next part. An arm that stands farther than 0.02 rad from every point of the path
it stopped on (jogged away) is refused (exit 2, one line naming the arm, the part, the window
and the distance) before anything is sent.

Standard library only, but for ``--resume`` inside a part (the native module). Tested against fake
controllers (``py/tests/support/fake_ur.py``), never on URSim or a controller.
"""

from __future__ import annotations

import argparse
import socket
import struct
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from ldcore.cell.controller import MIN_POLYSCOPE, polyscope_version
from ldcore.errors import LdError, RunnerError
from ldcore.sync import (
    ARMS,
    DEFAULT_PART_TIMEOUT_S,
    STATE_FILE,
    Arm,
    ArmProgress,
    Coordinator,
    LogWriter,
    Progress,
    ScriptRun,
    find_manifest,
    read_manifest,
    read_run,
    read_state,
    serve,
    state_to_start,
)

DASHBOARD_PORT = 29999
SCRIPT_PORT = 30002
"""The secondary interface: takes URScript programs, streams the robot's state at 10 Hz."""
DEFAULT_POLL_S = 0.2
DEFAULT_START_TIMEOUT_S = 30.0
"""How long a part may take from being sent to its hello (the controller compiles it)."""
END_GRACE_S = 3.0
"""How long after its end line a part's program may still show ``PLAYING``."""
RECOVERY_TIMEOUT_S = 600.0
MAX_REPLY = 4096
AT_RAD = 0.01

Log = Callable[[str], None]


@dataclass(frozen=True)
class Part:
    """One part of an arm's program, as the manifest lists it."""

    arm: Arm
    number: int
    of: int
    local: Path
    entry: int
    """The count of finished windows it starts from (its hello's entry)."""
    start_q: tuple[float, ...] | None
    """The joints its position check expects."""

    def text(self) -> str:
        return self.local.read_text(encoding="latin-1")


def plan_parts(run_dir: Path) -> tuple[ScriptRun, dict[Arm, list[Part]]]:
    """The run's parts per arm, checked against the manifest (``ValueError`` otherwise)."""
    manifest = find_manifest(run_dir)
    if manifest is None:
        raise ValueError(f"{run_dir}: no scripts.json (or scripts/scripts.json): run ld-cli run")
    run = read_run(run_dir)
    m = read_manifest(manifest)
    parts: dict[Arm, list[Part]] = {}
    for arm in ARMS:
        listed = m[arm]["parts"]
        parts[arm] = [
            Part(
                arm,
                n,
                len(listed),
                path,
                int(p.get("entry", 0)),
                tuple(map(float, p["start_q"])) if p.get("start_q") else None,
            )
            for n, (path, p) in enumerate(zip(run.parts[arm], listed, strict=True), start=1)
        ]
    return run, parts


class Dashboard:
    """One controller's Dashboard server: a command line out, one reply line back."""

    def __init__(self, host: str, port: int = DASHBOARD_PORT, timeout_s: float = 10.0) -> None:
        self.host = host
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        self.rfile = self.sock.makefile("rb")
        self.lock = threading.Lock()
        self.greeting = self._read()

    def _read(self) -> str:
        raw = self.rfile.readline(MAX_REPLY)
        if not raw:
            raise OSError(f"dashboard server {self.host} closed the connection")
        return raw.decode("utf-8", "replace").strip()

    def ask(self, command: str) -> str:
        with self.lock:
            self.sock.sendall(command.encode("ascii") + b"\n")
            return self._read()

    def close(self) -> None:
        try:
            self.rfile.close()
            self.sock.close()
        except OSError:
            pass


def check_ready(arm: Arm, d: Dashboard) -> str:
    """PolyScope 5.6 or later, remote control, robot mode RUNNING, safety NORMAL; the
    PolyScope version, or ``RunnerError``."""
    reply = d.ask("PolyscopeVersion")  # "URSoftware 5.11.1.108318 (Oct 12 2021)"
    words = reply.split()
    version = words[1] if len(words) > 1 and words[0] == "URSoftware" else reply
    numbers = polyscope_version(version) or ()
    want = ".".join(map(str, MIN_POLYSCOPE))
    if numbers[:2] < MIN_POLYSCOPE:
        raise RunnerError(f"{arm}: PolyScope {reply!r}: the scripts route needs {want} or later")
    remote = d.ask("is in remote control")
    if remote.startswith("could not understand"):
        raise RunnerError(f"{arm}: {remote!r}: 'is in remote control' needs PolyScope {want}+")
    if remote.lower() != "true":
        raise RunnerError(f"{arm}: not in remote control ({remote!r}): switch it on the pendant")
    mode = d.ask("robotmode")
    if mode.upper() != "ROBOTMODE: RUNNING":
        raise RunnerError(f"{arm}: {mode!r}, not RUNNING: power on and release the brakes")
    safety = d.ask("safetystatus")
    if safety.upper() != "SAFETYSTATUS: NORMAL":
        raise RunnerError(f"{arm}: {safety!r}, not NORMAL")
    return version


class Secondary:
    """One controller's secondary interface: programs out; the state it streams, read all
    the time, for the arm's actual joints and whether a program runs.

    Packages (big-endian): ``int32 size`` (with itself), ``uint8 type`` (UR Client Library
    ``primary/package_header.h``); ROBOT_STATE (16) is sub-packages of ``uint32 size``,
    ``uint8 type`` (``primary_parser.h``): RobotModeData (0: ``uint64`` time, 7 ``bool``s of
    which the 6th is ``isProgramRunning``; ``robot_mode_data.cpp``) and JointData (1: per
    joint ``double q_actual, q_target, qd_actual``, 4 ``float``s, ``uint8`` mode;
    ``joint_data.cpp``). Other packages are skipped by their size."""

    def __init__(self, host: str, port: int = SCRIPT_PORT, timeout_s: float = 10.0) -> None:
        self.host = host
        self.sock = socket.create_connection((host, port), timeout=timeout_s)
        self.q: tuple[float, ...] | None = None
        self.program_running = False
        self.closed: str | None = None
        self.updated = threading.Condition()
        self._states = 0  # joint states received
        self._thread = threading.Thread(target=self._read, daemon=True)
        self._thread.start()

    def _read(self) -> None:
        buf = b""
        self.sock.settimeout(None)
        while True:
            try:
                data = self.sock.recv(65536)
            except OSError as e:
                self._close(f"connection lost ({e})")
                return
            if not data:
                self._close("the controller closed the connection")
                return
            buf += data
            while len(buf) >= 5:
                size, kind = struct.unpack_from(">iB", buf)
                if size < 5 or size > 1 << 20:
                    self._close(f"not the secondary interface (a package of {size} bytes)")
                    return
                if len(buf) < size:
                    break
                if kind == 16:
                    self._robot_state(buf[5:size])
                buf = buf[size:]

    def _robot_state(self, body: bytes) -> None:
        pos = 0
        while pos + 5 <= len(body):
            size, kind = struct.unpack_from(">IB", body, pos)
            if size < 5:
                return
            sub = body[pos + 5 : pos + size]
            if kind == 0 and len(sub) >= 8 + 7:
                self.program_running = bool(sub[8 + 5])
            elif kind == 1 and len(sub) >= 6 * 41:
                q = tuple(struct.unpack_from(">d", sub, j * 41)[0] for j in range(6))
                with self.updated:
                    self.q = q
                    self._states += 1
                    self.updated.notify_all()
            pos += size

    def _close(self, why: str) -> None:
        with self.updated:
            self.closed = why
            self.updated.notify_all()

    def joints(self, timeout_s: float = 5.0) -> tuple[float, ...]:
        """The arm's latest actual joints (waits for the first); ``RunnerError`` without."""
        with self.updated:
            self.updated.wait_for(lambda: self.q is not None or self.closed, timeout_s)
            if self.q is None:
                raise RunnerError(f"{self.host}: no joint state from the secondary interface")
            return self.q

    def next_joints(self, timeout_s: float = 2.0) -> tuple[float, ...]:
        """The arm's actual joints from a joint state that arrives after the call (the stream
        comes every 100 ms: what came before may be from before the last motion ended)."""
        with self.updated:
            n = self._states
            self.updated.wait_for(lambda: self._states > n or self.closed, timeout_s)
        return self.joints()

    def send_program(self, text: str) -> None:
        data = text.encode("latin-1")
        self.sock.sendall(data if data.endswith(b"\n") else data + b"\n")

    def close(self) -> None:
        try:
            self.sock.close()
        except OSError:
            pass


@dataclass
class Program:
    """A program to send: a part (or a resume of one) and what the coordinator hears of it."""

    label: str
    text: str
    part: int
    """The part whose hello and end it says (0: a recovery program, no handshake)."""


@dataclass
class _Arm:
    queue: list[Program]
    phase: str = "send"
    since: float = 0.0
    seen_playing: bool = False
    state: str = ""
    current: Program | None = None
    played: list[str] = field(default_factory=list)


class Runner:
    """Sends both arms' programs in turn and follows them (see the module)."""

    def __init__(
        self,
        queues: dict[Arm, list[Program]],
        dashboards: dict[Arm, Dashboard],
        secondaries: dict[Arm, Secondary],
        progress: Progress | None,
        poll_s: float = DEFAULT_POLL_S,
        start_timeout_s: float = DEFAULT_START_TIMEOUT_S,
        log: Log = print,
    ) -> None:
        self.arms = {arm: _Arm(list(queues[arm])) for arm in ARMS}
        self.dash = dashboards
        self.sec = secondaries
        self.progress = progress
        self.poll_s = poll_s
        self.start_timeout_s = start_timeout_s
        self.log = log
        self.failure: str | None = None

    def fail(self, msg: str) -> RunnerError:
        """Stops both arms (Dashboard ``stop``); the error to raise, with ``msg``."""
        if self.failure is None:
            self.failure = msg + "; both arms stopped"
            self.log(f"STOP: {self.failure}")
            for arm in ARMS:
                try:
                    self.log(f"{arm}: stop: {self.dash[arm].ask('stop')}")
                except OSError as e:
                    self.log(f"{arm}: stop not sent: {e}")
        return RunnerError(self.failure)

    def _where(self, arm: Arm) -> str:
        cur = self.arms[arm].current
        return f"{arm} {cur.label}" if cur is not None else f"{arm} (between programs)"

    def poll(self, arm: Arm) -> str:
        """Asks the arm's Dashboard server; its program state (``PLAYING``, ``STOPPED``); a
        stop of any kind raises."""
        d, a = self.dash[arm], self.arms[arm]
        try:
            safety = d.ask("safetystatus")
            mode = d.ask("robotmode")
            state = d.ask("programState")
        except OSError as e:
            raise self.fail(f"{self._where(arm)}: dashboard server: {e}") from None
        if self.sec[arm].closed is not None:
            raise self.fail(f"{self._where(arm)}: secondary interface: {self.sec[arm].closed}")
        self._stopped(arm, safety, mode, state)
        word = state.split()[0].upper() if state else ""
        if word not in ("PLAYING", "STOPPED"):
            # the questions are answered one after the other: a stop that came between them
            # shows as a paused program after a normal safety status, so the stop is asked
            # for again to name it
            try:
                self._stopped(arm, d.ask("safetystatus"), d.ask("robotmode"), state)
            except OSError:
                pass
            raise self.fail(f"{self._where(arm)}: program state {state!r}")
        a.state = word
        return word

    def _stopped(self, arm: Arm, safety: str, mode: str, state: str) -> None:
        """Raises (both arms stopped) unless the safety status is normal and the robot mode
        running."""
        if safety.upper() != "SAFETYSTATUS: NORMAL":
            raise self.fail(f"{self._where(arm)}: {safety} (program {state})")
        if mode.upper() != "ROBOTMODE: RUNNING":
            raise self.fail(f"{self._where(arm)}: {mode} (program {state})")

    def run(self) -> None:
        """Every program of both queues to its end; ``RunnerError`` (both arms stopped)."""
        while True:
            p = self.progress
            if p is not None and p.fault is not None:
                at = ", ".join(self._where(a) for a in ARMS)
                raise self.fail(f"coordinator fault: {p.fault} ({at})")
            for arm in ARMS:
                self._step(arm, self.poll(arm))
            if all(a.phase == "done" for a in self.arms.values()):
                return
            time.sleep(self.poll_s)

    def _step(self, arm: Arm, state: str) -> None:
        a, p, now = self.arms[arm], self.progress, time.monotonic()
        if a.phase == "send":
            if not a.queue:
                a.phase = "done"
                return
            a.current = a.queue.pop(0)
            self.sec[arm].send_program(a.current.text)
            a.phase, a.since, a.seen_playing = "starting", now, False
            self.log(f"{arm}: sent {a.current.label}")
            return
        cur = a.current
        assert cur is not None
        a.seen_playing |= state == "PLAYING"
        if a.phase == "starting":
            started = (
                p is None or cur.part == 0 or p.running(arm, cur.part) or p.ended(arm, cur.part)
            )
            if started:
                a.phase = "running"
            elif a.seen_playing and state == "STOPPED":
                raise self.fail(f"{self._where(arm)}: the program stopped before its hello")
            elif now - a.since > self.start_timeout_s:
                raise self.fail(f"{self._where(arm)}: no hello within {self.start_timeout_s:g} s")
        if a.phase == "running":
            ended = p is None or cur.part == 0 or p.ended(arm, cur.part)
            if ended:
                a.phase, a.since = "ending", now
        if a.phase == "ending" and (state != "PLAYING" or now - a.since > END_GRACE_S):
            if state == "PLAYING":
                self.log(f"{arm}: {cur.label} still PLAYING {END_GRACE_S:g} s after its end")
            a.played.append(cur.label)
            self.log(f"{arm}: {cur.label} done")
            a.phase = "send"


def recover(
    arm: Arm,
    program: str,
    target_q: Sequence[float],
    runner: Runner,
    timeout_s: float = RECOVERY_TIMEOUT_S,
) -> None:
    """Sends ``arm``'s recovery program and follows it until it has stopped with the arm
    within ``AT_RAD`` of ``target_q``; ``RunnerError`` otherwise (both arms stopped)."""
    runner.arms[arm].current = Program("recovery program", program, 0)
    runner.sec[arm].send_program(program)
    runner.log(f"{arm}: sent its recovery program")
    t0, seen = time.monotonic(), False
    while True:
        for side in ARMS:  # the other arm stands: still NORMAL
            runner.poll(side)
        state = runner.arms[arm].state
        seen |= state == "PLAYING" or runner.sec[arm].program_running
        running = state == "PLAYING" or runner.sec[arm].program_running
        if seen and not running:
            break
        waited = time.monotonic() - t0
        if not seen and waited > runner.start_timeout_s and _near(runner, arm, target_q):
            # a short recovery (a few millimetres, or none at a sync point) can end between
            # two polls: the arm where it must be is what counts
            runner.log(f"{arm}: recovery program never seen playing, the arm is there")
            break
        if (not seen and waited > runner.start_timeout_s) or waited > timeout_s:
            raise runner.fail(f"{arm} recovery program: did not {'end' if seen else 'start'}")
        time.sleep(runner.poll_s)
    q = runner.sec[arm].next_joints()
    off = [j + 1 for j, (x, y) in enumerate(zip(q, target_q, strict=True)) if abs(x - y) > AT_RAD]
    if off:
        raise runner.fail(
            f"{arm} recovery program: ended with joint {off[0]} "
            f"{q[off[0] - 1] - target_q[off[0] - 1]:+.4f} rad from where its part resumes"
        )
    runner.arms[arm].current = None
    runner.log(f"{arm}: back at the start of the window it resumes")


def _near(runner: Runner, arm: Arm, target_q: Sequence[float]) -> bool:
    """``arm``'s actual joints are within ``AT_RAD`` of ``target_q``."""
    q = runner.sec[arm].next_joints()
    return all(abs(x - y) <= AT_RAD for x, y in zip(q, target_q, strict=True))


def resume_queues(
    parts: dict[Arm, list[Part]],
    state: dict[Arm, ArmProgress],
    joints: dict[Arm, tuple[float, ...]],
    cell: Path | None = None,
) -> tuple[dict[Arm, list[Program]], dict[Arm, tuple[str, tuple[float, ...]]]]:
    """What each arm runs on a resume from ``state``: its programs, and (an arm stopped in
    the middle of a part) its recovery program and the joints it must end at, from
    ``ldcore.urscript_resume`` on ``cell`` (the cell.toml the run was made with; default the
    built-in cell) (``ScheduleError`` for an arm moved off its path, ``CellError`` for a cell
    that cannot be read); ``ValueError`` for an arm in the middle of a part without the
    native module."""
    queues: dict[Arm, list[Program]] = {}
    recoveries: dict[Arm, tuple[str, tuple[float, ...]]] = {}
    for arm in ARMS:
        a, own = state[arm], parts[arm]
        if a.finished:
            queues[arm] = []
            continue
        first = a.part + 1 if a.part == 0 or a.ended else a.part
        queues[arm] = [part_program(p) for p in own[first - 1 :]]
        if first == a.part and not a.ended:
            part = own[a.part - 1]
            try:
                from ldcore import Cell, urscript_resume
            except ImportError as e:
                raise ValueError(
                    f"{arm} stopped inside part {part.number} of {part.of} (after window "
                    f"{a.done}): {e}; nothing was sent"
                ) from None
            given = Cell.from_file(cell) if cell is not None else None
            r = urscript_resume(part.text(), a.done, list(joints[arm]), given)
            label = f"part {part.number} of {part.of} from window {a.done} (a resume)"
            queues[arm][0] = Program(label, r["text"], part.number)
            recoveries[arm] = (r["recovery"], tuple(r["start_q"]))
    return queues, recoveries


def part_program(p: Part) -> Program:
    return Program(f"part {p.number} of {p.of} ({p.local.name})", p.text(), p.number)


def add_arguments(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("run_dir", type=Path, help="run folder (its scripts/), or the scripts folder")
    ap.add_argument("--left", required=True, metavar="IP", help="the left controller's address")
    ap.add_argument("--right", required=True, metavar="IP", help="the right controller's address")
    ap.add_argument("--resume", action="store_true", help="go on from the coordinator's state file")
    ap.add_argument("--cell", type=Path, help="cell.toml the run was made with (default built-in)")
    ap.add_argument("--dashboard-port", type=int, default=DASHBOARD_PORT)
    ap.add_argument("--script-port", type=int, default=SCRIPT_PORT, help="secondary interface")
    ap.add_argument("--poll", type=float, default=DEFAULT_POLL_S, help="polling period (s)")
    ap.add_argument("--start-timeout", type=float, default=DEFAULT_START_TIMEOUT_S)
    ap.add_argument("--sync-host", help="coordinator: address to listen on (default the scripts')")
    ap.add_argument("--part-timeout", type=float, default=DEFAULT_PART_TIMEOUT_S)


def main(args: argparse.Namespace, log: Log | None = None) -> int:
    """0 when both arms ran every part, 1 when stopped, 2 for bad input (nothing sent).

    ``log`` defaults to a :class:`~ldcore.sync.LogWriter` on stderr: the coordinator runs in
    this process and logs every wait, so a stderr that blocks must not hold up its replies.
    """
    try:
        run, parts = plan_parts(args.run_dir)
        state_path = run.folder / STATE_FILE
        saved = read_state(state_path, run.ids) if args.resume else None
        if saved is None:
            state_to_start(run.ids, state_path, None)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    if log is not None:
        return _run(args, run, parts, saved, log)
    writer = LogWriter(sys.stderr)
    try:
        return _run(args, run, parts, saved, writer)
    finally:
        writer.close()


def _close(dash: dict[Arm, Dashboard], sec: dict[Arm, Secondary]) -> None:
    for d in dash.values():
        d.close()
    for s in sec.values():
        s.close()


def _connect(
    args: argparse.Namespace, hosts: dict[Arm, str]
) -> tuple[dict[Arm, Dashboard], dict[Arm, Secondary]]:
    dash: dict[Arm, Dashboard] = {}
    sec: dict[Arm, Secondary] = {}
    for arm, host in hosts.items():
        try:
            dash[arm] = Dashboard(host, args.dashboard_port)
            sec[arm] = Secondary(host, args.script_port)
        except OSError as e:
            _close(dash, sec)
            raise RunnerError(f"{arm}: controller {host}: {e}") from None
    return dash, sec


def _run(
    args: argparse.Namespace,
    run: ScriptRun,
    parts: dict[Arm, list[Part]],
    saved: dict[Arm, ArmProgress] | None,
    log: Log,
) -> int:
    hosts: dict[Arm, str] = {"left": args.left, "right": args.right}
    server: Coordinator | None = None
    try:
        dash, sec = _connect(args, hosts)
    except RunnerError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        for arm in ARMS:
            log(f"{arm}: {dash[arm].greeting}; PolyScope {check_ready(arm, dash[arm])}")
        if saved is None:
            queues = {arm: [part_program(p) for p in parts[arm]] for arm in ARMS}
            recoveries: dict[Arm, tuple[str, tuple[float, ...]]] = {}
        else:
            joints = {arm: sec[arm].joints() for arm in ARMS}
            queues, recoveries = resume_queues(parts, saved, joints, args.cell)
        server, progress = serve(
            args.sync_host or run.host, run.port, left=args.left, right=args.right,
            run_id=run.ids.run_id, plan_hash=run.ids.plan_hash, windows=run.windows,
            parts={arm: len(parts[arm]) for arm in ARMS}, part_timeout_s=args.part_timeout,
            state_path=run.folder / STATE_FILE, resume=saved, log=log,
        )  # fmt: skip
        runner = Runner(queues, dash, sec, progress, args.poll, args.start_timeout, log)
        for arm in ARMS:  # one arm at a time, the other standing
            if arm in recoveries:
                recover(arm, *recoveries[arm], runner)
        counts = ", ".join(f"{a} {len(queues[a])}" for a in ARMS)
        log(f"run {run.ids.run_id}: programs to send: {counts}")
        runner.run()
    except RunnerError as e:
        print(f"stopped: {e}", file=sys.stderr)
        return 1
    except (ValueError, OSError, LdError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    finally:
        _close(dash, sec)
        if server is not None:
            server.shutdown()
            server.server_close()
    done = {a: len(runner.arms[a].played) for a in ARMS}
    print(f"done: every part ran (left {done['left']}, right {done['right']} programs)")
    return 0
