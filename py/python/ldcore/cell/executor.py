"""The executor: drives both arms' controllers from one process, releasing the scheduler's
windows centrally (no handshake port on the network).

Each arm runs its program (``ldcore.Schedule.program(side)``) step by step in its own thread:
motions block until the arm is at rest; a ``done`` step publishes the arm's count of finished
windows; a ``wait`` step holds the arm until the other arm has published that count. After
every finished step the state (each arm's next step and published count) is written
atomically to ``<run dir>/cell_state.json``, so a protective stop, a lost connection or a
killed executor resumes where both arms stood: counts from the last window each finished, and
each arm from its first unfinished step (a stroke finished after the last window is not drawn
again).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ldcore.cell.controller import Controller, ControllerError, ProtectiveStop

ARMS = ("left", "right")
STATE_FILE = "cell_state.json"
FK_TOLERANCE_MM = 1.0
RECOVERY_LIFT_M = 0.015


class CheckFailed(RuntimeError):
    """The connect-and-check step refused to start: a controller does not match the plan."""


@dataclass
class ArmState:
    """Where an arm stands in its program."""

    step: int = 0
    windows: int = 0

    def to_dict(self) -> dict[str, int]:
        return {"step": self.step, "windows": self.windows}


@dataclass
class Outcome:
    """How a run (or one attempt of it) ended."""

    finished: bool
    fault: str | None
    state: dict[str, ArmState]
    largest_idle_gap_s: dict[str, float]
    """Per arm: the longest time between two motions not spent in a planned wait (s, the
    controllers' clock)."""
    cpu_s: float
    wall_s: float
    groups: dict[str, list[tuple[float, float, float, float]]] = field(default_factory=dict)
    """Per arm: (planned start, planned end, real start, real end) of every stretch of motions
    between two sync steps (``done`` or ``wait``), in the controllers' clock."""


def program_hash(programs: Mapping[str, Mapping[str, Any]]) -> str:
    """SHA-256 of both programs (the plan as the arms will draw it)."""
    text = json.dumps(programs, sort_keys=True, default=float).encode()
    return hashlib.sha256(text).hexdigest()


def write_json_atomic(path: Path, obj: object, durable: bool = True) -> None:
    """Writes ``obj`` to ``path`` through a temporary file and a rename (``durable``: synced
    to the disk first, so that a power loss keeps it too; a killed process keeps it anyway)."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w") as f:
            json.dump(obj, f)
            f.flush()
            if durable:
                os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def check_controllers(
    programs: Mapping[str, Mapping[str, Any]], controllers: Mapping[str, Controller]
) -> dict[str, dict[str, Any]]:
    """Connects, sets TCP and payload, and compares the controller's forward kinematics of the
    planned start with ours; ``CheckFailed`` with the figures when they differ by more than
    1 mm or the robot is not a UR5e. Returns what each controller reported."""
    report: dict[str, dict[str, Any]] = {}
    problems = []
    for side in ARMS:
        c, prog = controllers[side], programs[side]
        c.connect()
        c.set_tcp(prog["tcp"])
        payload = next(s["mass_kg"] for s in prog["steps"] if s["kind"] == "payload")
        c.set_payload(payload)
        info = c.info()
        theirs = c.forward_kinematics(prog["start_q"])
        ours = prog["start_pose"]
        off_mm = math.dist(theirs[:3], ours[:3]) * 1e3
        report[side] = {
            "model": info.model,
            "firmware": info.firmware,
            "tcp": list(info.tcp),
            "payload_kg": info.payload_kg,
            "start_pose_controller": theirs,
            "start_pose_plan": list(ours),
            "fk_difference_mm": off_mm,
        }
        if info.model != "UR5e":
            problems.append(f"{side}: robot is a {info.model}, the plan is for a UR5e")
        if off_mm > FK_TOLERANCE_MM:
            problems.append(
                f"{side}: the controller puts the planned start at "
                f"{[round(x, 4) for x in theirs[:3]]} m, we at "
                f"{[round(x, 4) for x in ours[:3]]} m: {off_mm:.2f} mm apart "
                f"(> {FK_TOLERANCE_MM} mm)"
            )
    if problems:
        raise CheckFailed("; ".join(problems))
    return report


class Executor:
    """Runs both arms' programs on their controllers; see the module docstring."""

    def __init__(
        self,
        programs: Mapping[str, Mapping[str, Any]],
        controllers: Mapping[str, Controller],
        run_dir: Path,
        progress: Callable[[dict[str, ArmState]], None] | None = None,
        kill_after_steps: int | None = None,
    ) -> None:
        self.programs = programs
        self.controllers = controllers
        self.state_path = Path(run_dir) / STATE_FILE
        self.hash = program_hash(programs)
        self.progress = progress
        self.kill_after_steps = kill_after_steps
        self.state = {side: ArmState() for side in ARMS}
        self.cond = threading.Condition()
        self.fault: str | None = None
        self._steps_run = 0
        self.pause = threading.Event()
        self._write_lock = threading.Lock()
        self._load_state()

    def _load_state(self) -> None:
        if not self.state_path.exists():
            return
        saved = json.loads(self.state_path.read_text())
        if saved.get("program_hash") != self.hash:
            raise CheckFailed(
                f"{self.state_path} belongs to another plan or cell "
                f"(hash {saved.get('program_hash', '?')[:12]}, this one {self.hash[:12]}): "
                "remove it to start afresh"
            )
        for side in ARMS:
            self.state[side] = ArmState(**saved["arms"][side])

    def _save_state(self, durable: bool = False) -> None:
        """Writes the state file (``durable``: and waits for the disk). The snapshot is taken
        under the write lock, so a later write never holds an older state."""
        with self._write_lock:
            with self.cond:
                obj = {
                    "program_hash": self.hash,
                    "arms": {s: self.state[s].to_dict() for s in ARMS},
                    "finished": all(
                        self.state[s].step >= len(self.programs[s]["steps"]) for s in ARMS
                    ),
                    "fault": self.fault,
                }
            write_json_atomic(self.state_path, obj, durable)

    def _latch(self, message: str) -> None:
        with self.cond:
            if self.fault is None:
                self.fault = message
            self.cond.notify_all()

    def _start_of(self, side: str, index: int) -> tuple[str, Sequence[float]]:
        """Where step ``index`` starts: ("q", joints) or ("pose", tip pose)."""
        prog = self.programs[side]
        for s in reversed(prog["steps"][:index]):
            if s["kind"] == "movej":
                return "q", s["q"][-1]
            if s["kind"] == "movel":
                return "pose", s["poses"][-1]
        return "q", prog["start_q"]

    def _recover(self, side: str, c: Controller) -> None:
        """After a stop: pen up from wherever the arm stands, then to the start of its next
        step (pen-up above it, then straight down if that start is a pose)."""
        st = self.state[side]
        kind, where = self._start_of(side, st.step)
        here = c.actual_pose()
        up = [*here[:2], here[2] + RECOVERY_LIFT_M, *here[3:]]
        c.move_linear([up], [0.0], 0.05, 0.5)
        if kind == "q":
            c.move_joints([where], 0.5, 1.0)
        else:
            above = [*where[:2], where[2] + RECOVERY_LIFT_M, *where[3:]]
            c.move_linear([above, where], [0.0, 0.0], 0.05, 0.5)

    def _arm(self, side: str, out: dict[str, Any]) -> None:
        c = self.controllers[side]
        steps = self.programs[side]["steps"]
        other = ARMS[1 - ARMS.index(side)]
        st = self.state[side]
        gap = 0.0
        groups: list[tuple[float, float, float, float]] = []
        group_start: tuple[float, float] | None = None
        last_end: float | None = None
        try:
            if st.step == 0:
                c.move_joints([self.programs[side]["start_q"]], 0.5, 1.0)
            else:
                self._recover(side, c)
            while st.step < len(steps):
                if self.fault is not None:
                    return
                while self.pause.is_set() and self.fault is None:
                    time.sleep(0.05)
                s = steps[st.step]
                kind = s["kind"]
                if kind in ("movej", "movel"):
                    t = c.now_s()
                    if last_end is not None:
                        gap = max(gap, t - last_end)
                    if group_start is None:
                        group_start = (s["t0_s"], t)
                    if kind == "movej":
                        c.move_joints(s["q"], s["speed_rad_s"], s["accel_rad_s2"])
                    else:
                        c.move_linear(s["poses"], s["blend_m"], s["speed_m_s"], s["accel_m_s2"])
                    last_end = c.now_s()
                elif kind == "grip":
                    c.grip(s["close"], s["wait_s"])
                    last_end = c.now_s()
                elif kind == "payload":
                    c.set_payload(s["mass_kg"])
                elif kind == "done":
                    if group_start is not None:
                        groups.append((group_start[0], s["t_s"], group_start[1], c.now_s()))
                        group_start = None
                    with self.cond:
                        st.windows = s["windows"]
                        self.cond.notify_all()
                elif kind == "wait":
                    if group_start is not None:
                        groups.append((group_start[0], s["t_s"], group_start[1], c.now_s()))
                        group_start = None
                    need = int(s["need"])
                    with self.cond:
                        self.cond.wait_for(
                            lambda need=need: (
                                self.fault is not None or self.state[other].windows >= need
                            )
                        )
                        if self.fault is not None:
                            return
                    # time held by the plan is not idle time caused by the PC
                    last_end = None
                with self.cond:
                    st.step += 1
                    self._steps_run += 1
                    killed = self.kill_after_steps is not None and (
                        self._steps_run >= self.kill_after_steps
                    )
                self._save_state(durable=kind == "done")
                if self.progress is not None:
                    self.progress(self.state)
                if killed:
                    self._latch("executor killed (test)")
                    return
            if group_start is not None:
                groups.append((group_start[0], math.inf, group_start[1], c.now_s()))
        except ProtectiveStop as e:
            self._latch(f"protective stop: {e}")
        except ControllerError as e:
            self._latch(f"controller: {e}")
        finally:
            out["gap"] = gap
            out["groups"] = groups

    def run(self) -> Outcome:
        """Runs both arms until both programs are done or a fault latches (both arms held)."""
        wall0, cpu0 = time.monotonic(), time.process_time()
        outs: dict[str, dict[str, Any]] = {s: {} for s in ARMS}
        threads = [
            threading.Thread(target=self._arm, args=(s, outs[s]), name=f"ld-{s}") for s in ARMS
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self._save_state()
        finished = all(self.state[s].step >= len(self.programs[s]["steps"]) for s in ARMS)
        return Outcome(
            finished=finished and self.fault is None,
            fault=self.fault,
            state=dict(self.state),
            largest_idle_gap_s={s: float(outs[s].get("gap", 0.0)) for s in ARMS},
            cpu_s=time.process_time() - cpu0,
            wall_s=time.monotonic() - wall0,
            groups={s: list(outs[s].get("groups", [])) for s in ARMS},
        )
