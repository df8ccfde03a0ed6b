"""Fake UR controllers for the tests of the scripts route: TCP servers that speak what the
runner (``python -m ldcore.cell scripts``) uses, on a loopback address per arm, and run the
programs sent to them with the URScript interpreter of :mod:`support.urscript`.

- **The script port** (UR's secondary interface, 30002 on a controller): takes a program's
  text (``def`` in column 1 to ``end`` in column 1), compiles it (an unknown function, a
  syntax error: the program does not start) and runs it; a new program replaces a running
  one. Like a controller it streams its state to every connection at 10 Hz: ROBOT_STATE
  packages with RobotModeData and JointData (UR Client Library ``primary_parser.h``,
  ``robot_mode_data.cpp``, ``joint_data.cpp``), after a VERSION message.
- **The Dashboard server** (29999): the greeting, ``robotmode``, ``safetystatus``,
  ``programState``, ``running``, ``stop``, ``is in remote control``, ``PolyscopeVersion``,
  ``get robot model``, ``unlock protective stop``, ``close safety popup``, with the reply
  strings of UR's Dashboard article and the UR Client Library's command table; before
  PolyScope 5.6 it does not know ``is in remote control`` and ``get robot model``.

Motions take the time of a trapezoid profile (``movej``: the leading joint at ``v``, ``a``;
``movel``: the tool along its straight line) times a random factor per move
(``speed_range``), divided by ``scale`` (controller seconds per real second; ``sleep`` is
scaled too, socket time-outs are real). ``movej`` is linear in joint space, ``movel`` in
Cartesian space (its joints by ``ldcore.ur5e``'s inverse kinematics, nearest the previous),
so the arm stopped in the middle of a move stands on its path. Faults: a protective stop in
the middle of a given motion (the arm stops, the program pauses, ``safetystatus`` says
``PROTECTIVE_STOP``), a jogged arm (:meth:`FakeArm.jog`). Every motion is logged
(:class:`Segment`), and popups and program outcomes too."""

from __future__ import annotations

import math
import random
import socket
import socketserver
import struct
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from ldcore.cell.sim import matrix_pose, pose_matrix, ur5e_fk

from support.urscript import CompileError, Program, Stopped

HOME_Q = (0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0)


def trapezoid_s(
    d: float, v: float, a: float, from_rest: bool = True, to_rest: bool = True
) -> float:
    """The time of a move over ``d`` at top speed ``v`` and acceleration ``a``, from rest (or
    at speed, a blend before it) to rest (or on at speed, a blend after it)."""
    if d <= 0 or v <= 0 or a <= 0:
        return 0.0
    ramps = int(from_rest) + int(to_rest)
    ramp_d = ramps * v * v / (2 * a)
    if d >= ramp_d:
        return d / v + ramps * v / (2 * a)
    if ramps == 0:
        return d / v
    # never at top speed: a triangle (or half of one)
    return ramps * math.sqrt(2 * d / ramps / a)


@dataclass
class Segment:
    """One motion the fake ran: its program, line, kind, controller times, end states."""

    program: str
    line: int
    kind: str
    t0: float
    t1: float
    q0: tuple[float, ...]
    q1: tuple[float, ...]
    completed: bool = False
    pose0: tuple[float, ...] | None = None
    pose1: tuple[float, ...] | None = None

    def states(self, n: int, arm: FakeArm) -> list[tuple[float, ...]]:
        """``n + 1`` joint states along it (its end where it stopped)."""
        if self.kind == "movej" or self.pose0 is None or self.pose1 is None:
            q0, q1 = np.array(self.q0), np.array(self.q1)
            return [tuple(q0 + (q1 - q0) * k / n) for k in range(n + 1)]
        out, q = [], list(self.q0)
        for k in range(n + 1):
            q = arm.ik(_lerp_pose(self.pose0, self.pose1, k / n), q)
            out.append(tuple(q))
        return out


def _lerp_pose(p0: Sequence[float], p1: Sequence[float], s: float) -> list[float]:
    """The pose a fraction ``s`` along the straight move from ``p0`` to ``p1`` (position
    linear, orientation along the shortest rotation)."""
    t0, t1 = pose_matrix(p0), pose_matrix(p1)
    rel = t0[:3, :3].T @ t1[:3, :3]
    axis_angle = np.array(
        matrix_pose(np.block([[rel, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]))[3:]
    )
    t = np.eye(4)
    t[:3, 3] = (1 - s) * t0[:3, 3] + s * t1[:3, 3]
    step = pose_matrix([0, 0, 0, *(axis_angle * s)])
    t[:3, :3] = t0[:3, :3] @ step[:3, :3]
    return matrix_pose(t)


def robot_state_package(q: Sequence[float], running: bool, stopped: bool, t_s: float) -> bytes:
    """A ROBOT_STATE package (type 16) of the primary/secondary interface: RobotModeData
    (sub-package 0) and JointData (1), big-endian (UR Client Library
    ``robot_mode_data.cpp`` ``parseWith``, ``joint_data.cpp`` ``parseWith``)."""
    mode = struct.pack(
        ">Q???????bBddd",
        int(t_s * 1e6), True, True, True, False, stopped, running, False, 7, 0, 1.0, 1.0, 1.0,
    )  # fmt: skip
    joints = b"".join(struct.pack(">dddffffB", x, x, 0.0, 0.0, 48.0, 30.0, 30.0, 253) for x in q)
    subs = b"".join(
        struct.pack(">IB", len(body) + 5, kind) + body for kind, body in ((0, mode), (1, joints))
    )
    return struct.pack(">iB", len(subs) + 5, 16) + subs


def version_package(major: int, minor: int, bugfix: int, build: int) -> bytes:
    """A ROBOT_MESSAGE package (type 20) of kind VERSION (3), as a controller sends first
    (UR Client Library ``version_message.cpp``)."""
    name = b"URControl"
    body = struct.pack(">QBB", 0, 254, 3) + struct.pack(">b", len(name)) + name
    body += struct.pack(">BBii", major, minor, bugfix, build) + b"01-01-2024, 00:00:00"
    return struct.pack(">iB", len(body) + 5, 20) + body


@dataclass
class Faults:
    """Faults to inject into one arm."""

    protective_stop_at: int | None = None
    """A protective stop in the middle of this motion (counted from 0 over every motion the
    arm runs)."""
    slow: float = 1.0
    """Every motion takes this many times longer."""


@dataclass
class FakeArm:
    """One fake controller: its state, the program it runs, its servers (see the module)."""

    arm: str
    source_ip: str
    scale: float = 50.0
    seed: int = 0
    speed_range: tuple[float, float] = (0.6, 1.6)
    q: list[float] = field(default_factory=lambda: list(HOME_Q))
    version: tuple[int, int, int, int] = (5, 15, 0, 0)
    model: str = "UR5"
    faults: Faults = field(default_factory=Faults)

    def __post_init__(self) -> None:
        self.rng = random.Random(self.seed)
        self.tcp: list[float] = [0.0] * 6
        self.payload: tuple[float, list[float] | None] = (0.0, None)
        self.outputs: dict[tuple[bool, int], bool] = {}
        self.safety = "NORMAL"
        self.mode = "RUNNING"
        self.remote = True
        self.program: Program | None = None
        self.programs: list[Program] = []
        self.compile_errors: list[str] = []
        self.popups: list[str] = []
        self.messages: list[str] = []
        self.segments: list[Segment] = []
        self.motions = 0
        self.paused = threading.Event()
        self.lock = threading.RLock()
        self._moving: tuple[Segment, float, float] | None = None  # segment, real t0, real t1
        self._servers: list[socketserver.ThreadingTCPServer] = []
        self._stream_socks: list[socket.socket] = []
        self._closed = threading.Event()
        self._owed = 0.0
        self._blending = False

    # -- clock and state
    def now_s(self) -> float:
        """The controller's clock: real time times the scale (one clock for all fakes of one
        scale)."""
        return time.monotonic() * self.scale

    def actual_q(self) -> list[float]:
        with self.lock:
            if self._moving is None:
                return list(self.q)
            seg, r0, r1 = self._moving
            s = min(1.0, max(0.0, (time.monotonic() - r0) / max(r1 - r0, 1e-9)))
            return self._at(seg, s)

    def actual_tcp(self) -> list[float]:
        return ur5e_fk(self.actual_q(), self.tcp)

    def _at(self, seg: Segment, s: float) -> list[float]:
        if seg.kind == "movel" and seg.pose0 is not None and seg.pose1 is not None:
            return self.ik(_lerp_pose(seg.pose0, seg.pose1, s), list(seg.q0))
        return [a + (b - a) * s for a, b in zip(seg.q0, seg.q1, strict=True)]

    def ik(self, pose: list[float], qnear: list[float] | None) -> list[float]:
        """The joints that put the TCP at ``pose`` (base frame), nearest ``qnear`` (default
        where the arm is)."""
        import ldcore

        tool0 = pose_matrix(pose) @ np.linalg.inv(pose_matrix(self.tcp))
        near = self.q if qnear is None else qnear
        return [float(x) for x in ldcore.ur5e.ik_nearest(tool0, near)]

    def jog(self, dq: Sequence[float]) -> None:
        """Moves the arm by ``dq`` (rad) as an operator jogging it, no program running."""
        with self.lock:
            self.q = [a + b for a, b in zip(self.q, dq, strict=True)]

    def clear_protective_stop(self) -> None:
        """The operator clears the stop on the pendant."""
        self.safety = "NORMAL"
        self.paused.clear()

    # -- the Machine of the interpreter
    def checkpoint(self) -> None:
        while self.paused.is_set():
            prog = self.program
            if prog is None or prog.stopped.is_set():
                raise Stopped
            time.sleep(0.005)

    def sleep(self, t_s: float) -> None:
        # at least 5 ms of real time (or t_s): a program's beats at a few hundred per second
        # at most, whatever the scale
        self._wait(time.monotonic() + max(t_s / self.scale, min(t_s, 0.005)))

    def frame(self) -> None:
        time.sleep(max(0.002 / self.scale, 0.001))

    def _wait(self, until: float) -> None:
        """Until ``until`` (real time); waits under 2 ms are owed and slept together (a
        sleep of microseconds takes far longer), so many short moves keep their pace."""
        prog = self.program
        left = until - time.monotonic()
        if 0 < left < 0.002:
            self._owed += left
            if self._owed < 0.002:
                return
            until, self._owed = time.monotonic() + self._owed, 0.0
        while (left := until - time.monotonic()) > 0:
            if prog is not None:
                prog.check()
            time.sleep(min(left, 0.01))

    def movej(self, q: list[float], a: float, v: float, r: float, line: int) -> None:
        d = max(abs(x - y) for x, y in zip(q, self.q, strict=True))
        self._move("movej", line, self._time(d, v, a, r), q, None)

    def movel(self, pose: list[float], a: float, v: float, r: float, line: int) -> None:
        here = ur5e_fk(self.q, self.tcp)
        d = math.dist(here[:3], pose[:3])
        q = self.ik(pose, self.q)
        self._move("movel", line, self._time(d, v, a, r), q, (here, pose))

    def _time(self, d: float, v: float, a: float, r: float) -> float:
        """A move's time: it starts at speed after a move that blends into it, and blends
        (``r`` > 0) on into the next."""
        t = trapezoid_s(d, v, a, from_rest=not self._blending, to_rest=r <= 0)
        self._blending = r > 0
        return t

    def _move(
        self,
        kind: str,
        line: int,
        nominal_s: float,
        q: list[float],
        poses: tuple[list[float], list[float]] | None,
    ) -> None:
        prog = self.program
        k, self.motions = self.motions, self.motions + 1
        lo, hi = self.speed_range
        real_s = nominal_s * self.rng.uniform(lo, hi) * self.faults.slow / self.scale
        now = time.monotonic()
        seg = Segment(
            prog.name if prog else "?", line, kind, self.now_s(), math.nan, tuple(self.q), tuple(q)
        )
        if poses is not None:
            seg.pose0, seg.pose1 = tuple(poses[0]), tuple(poses[1])
        with self.lock:
            self.segments.append(seg)
            self._moving = (seg, now, now + real_s)
        stop_at = now + real_s / 2 if k == self.faults.protective_stop_at else None
        try:
            self._wait(stop_at if stop_at is not None else now + real_s)
        except Stopped:
            self._halt_motion()
            raise
        if stop_at is not None:
            self._halt_motion()
            self.safety = "PROTECTIVE_STOP"
            self.paused.set()
            self.checkpoint()  # until the program is stopped
        with self.lock:
            self._moving = None
            self.q = list(q)
            seg.t1, seg.completed = self.now_s(), True

    def _halt_motion(self) -> None:
        """The motion stops where it is (a stop, a protective stop)."""
        with self.lock:
            if self._moving is not None:
                seg = self._moving[0]
                self.q = self.actual_q()
                seg.q1, seg.t1 = tuple(self.q), self.now_s()
                if seg.pose1 is not None:
                    seg.pose1 = tuple(ur5e_fk(self.q, self.tcp))
                self._moving = None

    def stop_motion(self, a: float) -> None:
        self._halt_motion()

    def set_tcp(self, pose: list[float]) -> None:
        self.tcp = [float(x) for x in pose]

    def set_payload(self, mass: float, cog: list[float] | None) -> None:
        self.payload = (mass, None if cog is None else [float(x) for x in cog])

    def set_digital_out(self, n: int, value: bool, tool: bool) -> None:
        self.outputs[(tool, n)] = value

    def popup(self, text: str, title: str, error: bool, warning: bool) -> None:
        self.popups.append(text)

    def textmsg(self, text: str) -> None:
        self.messages.append(text)

    # -- programs
    def run_program(self, text: str) -> None:
        """What the script port does with a program's text: stops the one running,
        compiles this one and starts it (or records why it does not compile)."""
        self.stop_program()
        self._blending = False
        try:
            prog = Program(text, self)
        except CompileError as e:
            self.compile_errors.append(str(e))
            return
        with self.lock:
            self.program = prog
            self.programs.append(prog)
        prog.start()

    def stop_program(self) -> None:
        prog = self.program
        if prog is not None:
            prog.stop()
            prog.join(5)
        self.paused.clear()

    @property
    def playing(self) -> bool:
        prog = self.program
        return prog is not None and not prog.stopped.is_set()

    def wait_idle(self, timeout: float = 30.0) -> None:
        """Until no program runs."""
        deadline = time.monotonic() + timeout
        while self.playing and time.monotonic() < deadline:
            time.sleep(0.01)

    # -- the Dashboard server
    def dashboard(self, cmd: str) -> str:
        """The Dashboard server's reply to ``cmd``."""
        since_56 = self.version[:2] >= (5, 6)
        prog = self.program
        state = "PAUSED" if self.paused.is_set() and self.playing else (
            "PLAYING" if self.playing else "STOPPED"
        )  # fmt: skip
        replies = {
            "robotmode": f"Robotmode: {self.mode}",
            "safetystatus": f"Safetystatus: {self.safety}",
            "safetymode": f"Safetymode: {self.safety}",
            "programState": f"{state} {prog.name if prog else '<unnamed>'}",
            "running": f"Program running: {'true' if state == 'PLAYING' else 'false'}",
            "PolyscopeVersion": f"URSoftware {'.'.join(map(str, self.version))} (Jan 01 2024)",
            "close safety popup": "closing safety popup",
        }
        if since_56:
            replies["is in remote control"] = "true" if self.remote else "false"
            replies["get robot model"] = self.model
        if cmd == "stop":
            self.stop_program()
            return "Stopped"
        if cmd == "unlock protective stop":
            self.clear_protective_stop()
            return "Protective stop releasing"
        return replies.get(cmd, f"could not understand: '{cmd}'")

    # -- servers
    def serve(self, script_port: int, dashboard_port: int) -> tuple[int, int]:
        """Starts the script port and the Dashboard server on this arm's address (0: any
        free port); their ports."""
        fake = self

        class Script(socketserver.BaseRequestHandler):
            def handle(self) -> None:
                sock: socket.socket = self.request
                try:
                    sock.sendall(version_package(*fake.version))
                except OSError:
                    return
                fake._stream_socks.append(sock)
                buf = b""
                sock.settimeout(0.1)
                while not fake._closed.is_set():
                    try:
                        data = sock.recv(65536)
                    except TimeoutError:
                        continue
                    except OSError:
                        return
                    if not data:
                        return
                    buf += data
                    while (text := _complete_program(buf)) is not None:
                        buf = buf[len(text) :]
                        fake.run_program(text.decode("latin-1"))

        class Dash(socketserver.StreamRequestHandler):
            def handle(self) -> None:
                self.wfile.write(b"Connected: Universal Robots Dashboard Server\n")
                for raw in self.rfile:
                    cmd = raw.decode("latin-1").strip()
                    self.wfile.write((fake.dashboard(cmd) + "\n").encode("latin-1"))

        ports = []
        for handler, port in ((Script, script_port), (Dash, dashboard_port)):
            srv = socketserver.ThreadingTCPServer((self.source_ip, port), handler)
            srv.daemon_threads = True
            self._servers.append(srv)
            threading.Thread(target=srv.serve_forever, args=(0.05,), daemon=True).start()
            ports.append(srv.server_address[1])
        threading.Thread(target=self._stream, daemon=True).start()
        return ports[0], ports[1]

    def _stream(self) -> None:
        """The state at 10 Hz to every connection of the script port."""
        while not self._closed.wait(0.1):
            pkg = robot_state_package(
                self.actual_q(), self.playing and not self.paused.is_set(),
                self.safety == "PROTECTIVE_STOP", self.now_s(),
            )  # fmt: skip
            for sock in list(self._stream_socks):
                try:
                    sock.sendall(pkg)
                except OSError:
                    self._stream_socks.remove(sock)

    def close(self) -> None:
        self._closed.set()
        self.stop_program()
        for srv in self._servers:
            srv.shutdown()
            srv.server_close()


def _complete_program(buf: bytes) -> bytes | None:
    """The first whole program in ``buf`` (through its ``end`` line in column 1), if any."""
    start = 0
    while start < len(buf) and buf[start : start + 1] in (b"\n", b"\r", b" "):
        start += 1
    pos = start
    while (nl := buf.find(b"\n", pos)) != -1:
        if buf[pos:nl].rstrip(b"\r") == b"end":
            return buf[: nl + 1]
        pos = nl + 1
    return None


def fake_pair(
    scale: float = 50.0, seed: int = 0, **kw: object
) -> tuple[dict[str, FakeArm], int, int]:
    """Both arms' fakes (left on 127.0.0.2, right on 127.0.0.3), on one script port and one
    Dashboard port (the same on both addresses, as two controllers' 30002 and 29999)."""
    for _ in range(20):
        arms = {
            side: FakeArm(side, ip, scale=scale, seed=seed * 2 + i, **kw)  # type: ignore[arg-type]
            for i, (side, ip) in enumerate((("left", "127.0.0.2"), ("right", "127.0.0.3")))
        }
        try:
            script, dash = arms["left"].serve(0, 0)
            arms["right"].serve(script, dash)
        except OSError:
            for a in arms.values():
                a.close()
            continue
        return arms, script, dash
    raise RuntimeError("no ports free on both addresses")
