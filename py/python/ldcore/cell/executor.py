"""The executor: drives both arms' controllers from one process, releasing the scheduler's
windows centrally (no handshake port on the network).

It runs the programs of a run folder as ``ld-cli run`` wrote them (:func:`ldcore.cell.program
.load_run`; typed steps, :mod:`ldcore.cell.program`). Each arm runs its program step by step
in its own thread: motions block until the arm is at rest; a :class:`~ldcore.cell.program.Done`
step publishes the arm's count of finished windows; a :class:`~ldcore.cell.program.Wait` step
holds the arm until the other arm has published that count. After every finished step the
state (each arm's next step and published count) is written atomically to ``<run
dir>/cell_state.json``, so a protective stop, a lost connection or a killed executor resumes
where both arms stood: counts from the last window each finished, and each arm from its first
unfinished step (a stroke finished after the last window is not drawn again).
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

from ldcore.cell.controller import Controller
from ldcore.cell.program import (
    ArmProgram,
    Done,
    Grip,
    Movej,
    Movel,
    Payload,
    RunPrograms,
    Step,
    Wait,
)
from ldcore.errors import CheckFailed, ControllerError, ProtectiveStop
from ldcore.sync import ARMS, Arm, other_arm, write_json_atomic

STATE_FILE = "cell_state.json"
FK_TOLERANCE_MM = 1.0
RECOVERY_LIFT_M = 0.015
ROBOT_MODEL = "UR5e"
"""The robot model the plans are made for."""

Group = tuple[float, float, float, float]
"""A stretch of motions between two sync steps: planned start and end, real start and end."""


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
    state: dict[Arm, ArmState]
    largest_idle_gap_s: dict[Arm, float]
    """Per arm: the longest time between two motions not spent in a planned wait (s, the
    controllers' clock)."""
    cpu_s: float
    wall_s: float
    groups: dict[Arm, list[Group]] = field(default_factory=dict)
    """Per arm: (planned start, planned end, real start, real end) of every stretch of motions
    between two sync steps (``done`` or ``wait``), in the controllers' clock."""


@dataclass(frozen=True)
class ControllerCheck:
    """What the connect-and-check step found on one controller."""

    model: str
    firmware: str
    tcp: tuple[float, ...]
    payload_kg: float
    start_pose_controller: list[float]
    """The planned start by the controller's forward kinematics."""
    start_pose_plan: list[float]
    """The planned start by ours."""
    fk_difference_mm: float


def check_controllers(
    programs: RunPrograms, controllers: Mapping[Arm, Controller]
) -> dict[Arm, ControllerCheck]:
    """Connects, sets TCP and payload, and compares the controller's forward kinematics of the
    planned start with ours; :class:`~ldcore.errors.CheckFailed` with the figures when they
    differ by more than 1 mm or the robot is not a UR5e. Returns what each controller
    reported."""
    report: dict[Arm, ControllerCheck] = {}
    problems = []
    for side in ARMS:
        c, prog = controllers[side], programs[side]
        c.connect()
        c.set_tcp(prog.tcp)
        c.set_payload(prog.payload_kg())
        info = c.info()
        theirs = c.forward_kinematics(prog.start_q)
        ours = prog.start_pose
        off_mm = math.dist(theirs[:3], ours[:3]) * 1e3
        report[side] = ControllerCheck(
            model=info.model,
            firmware=info.firmware,
            tcp=tuple(info.tcp),
            payload_kg=info.payload_kg,
            start_pose_controller=list(theirs),
            start_pose_plan=list(ours),
            fk_difference_mm=off_mm,
        )
        if info.model != ROBOT_MODEL:
            problems.append(f"{side}: robot is a {info.model}, the plan is for a {ROBOT_MODEL}")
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


def _unknown_step(step: NoReturn) -> NoReturn:
    """Unreachable while every step class is handled (mypy checks that it is)."""
    raise TypeError(f"unknown step {step!r}")


@dataclass
class _ArmClock:
    """One arm's timing in the controller's clock: idle gaps between motions and the stretches
    of motions between sync steps."""

    gap: float = 0.0
    groups: list[Group] = field(default_factory=list)
    group_start: tuple[float, float] | None = None
    last_end: float | None = None

    def motion_starts(self, planned_s: float, now: float) -> None:
        if self.last_end is not None:
            self.gap = max(self.gap, now - self.last_end)
        if self.group_start is None:
            self.group_start = (planned_s, now)

    def sync(self, planned_s: float, now: float) -> None:
        """A sync step: the stretch of motions before it (if any) ends."""
        if self.group_start is not None:
            self.groups.append((self.group_start[0], planned_s, self.group_start[1], now))
            self.group_start = None


class Executor:
    """Runs both arms' programs on their controllers; see the module docstring."""

    def __init__(
        self,
        programs: RunPrograms,
        controllers: Mapping[Arm, Controller],
        run_dir: Path,
        progress: Callable[[Mapping[Arm, ArmState]], None] | None = None,
    ) -> None:
        self.programs = programs
        self.controllers = controllers
        self.state_path = Path(run_dir) / STATE_FILE
        self.progress = progress
        self.state = {side: ArmState() for side in ARMS}
        self.cond = threading.Condition()
        self.fault: str | None = None
        self.pause = threading.Event()
        self._write_lock = threading.Lock()
        self._load_state()

    def _load_state(self) -> None:
        if not self.state_path.exists():
            return
        saved = json.loads(self.state_path.read_text())
        ours = self.programs.digest
        if saved.get("program_hash") != ours:
            raise CheckFailed(
                f"{self.state_path} belongs to another plan or cell "
                f"(programs {str(saved.get('program_hash', '?'))[:12]}, these {ours[:12]}): "
                "remove it to start afresh"
            )
        for side in ARMS:
            self.state[side] = ArmState(**saved["arms"][side])

    def _finished(self) -> bool:
        return all(self.state[s].step >= len(self.programs[s].steps) for s in ARMS)

    def _save_state(self, durable: bool = False) -> None:
        """Writes the state file (``durable``: and waits for the disk). The snapshot is taken
        under the write lock, so a later write never holds an older state."""
        with self._write_lock:
            with self.cond:
                obj = {
                    "program_hash": self.programs.digest,
                    "arms": {s: self.state[s].to_dict() for s in ARMS},
                    "finished": self._finished(),
                    "fault": self.fault,
                }
            write_json_atomic(self.state_path, obj, durable)

    def halt(self, reason: str) -> None:
        """Latches a fault (the first reason is kept): each arm stops after its current step
        and no wait is released again."""
        with self.cond:
            if self.fault is None:
                self.fault = reason
            self.cond.notify_all()

    def step_finished(self, side: Arm, step: Step) -> None:
        """Called in ``side``'s thread after each step it ran: writes the state file (synced to
        the disk after a ``done``) and reports progress. A subclass may extend it."""
        self._save_state(durable=isinstance(step, Done))
        if self.progress is not None:
            self.progress(self.state)

    def _start_of(self, side: Arm, index: int) -> tuple[str, Sequence[float]]:
        """Where step ``index`` starts: ("q", joints) or ("pose", tip pose)."""
        prog = self.programs[side]
        for s in reversed(prog.steps[:index]):
            match s:
                case Movej():
                    return "q", s.q[-1]
                case Movel():
                    return "pose", s.poses[-1]
        return "q", prog.start_q

    def _recover(self, side: Arm, c: Controller) -> None:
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

    def _step(self, side: Arm, c: Controller, s: Step, clock: _ArmClock) -> bool:
        """Runs one step of ``side``; ``False`` if a fault held the arm at a wait."""
        match s:
            case Movej():
                clock.motion_starts(s.t0_s, c.now_s())
                c.move_joints(s.q, s.speed_rad_s, s.accel_rad_s2)
                clock.last_end = c.now_s()
            case Movel():
                clock.motion_starts(s.t0_s, c.now_s())
                c.move_linear(s.poses, s.blend_m, s.speed_m_s, s.accel_m_s2)
                clock.last_end = c.now_s()
            case Grip():
                c.grip(s.close, s.wait_s)
                clock.last_end = c.now_s()
            case Payload():
                c.set_payload(s.mass_kg)
            case Done():
                clock.sync(s.t_s, c.now_s())
                with self.cond:
                    self.state[side].windows = s.windows
                    self.cond.notify_all()
            case Wait():
                clock.sync(s.t_s, c.now_s())
                other, need = other_arm(side), s.need
                with self.cond:
                    self.cond.wait_for(
                        lambda: self.fault is not None or self.state[other].windows >= need
                    )
                    if self.fault is not None:
                        return False
                # time held by the plan is not idle time caused by the PC
                clock.last_end = None
            case _:
                _unknown_step(s)
        return True

    def _arm(self, side: Arm, clock: _ArmClock) -> None:
        c = self.controllers[side]
        prog: ArmProgram = self.programs[side]
        st = self.state[side]
        try:
            if st.step == 0:
                c.move_joints([prog.start_q], 0.5, 1.0)
            else:
                self._recover(side, c)
            while st.step < len(prog.steps):
                if self.fault is not None:
                    return
                while self.pause.is_set() and self.fault is None:
                    time.sleep(0.05)
                s = prog.steps[st.step]
                if not self._step(side, c, s, clock):
                    return
                with self.cond:
                    st.step += 1
                self.step_finished(side, s)
            if clock.group_start is not None:
                clock.groups.append(
                    (clock.group_start[0], math.inf, clock.group_start[1], c.now_s())
                )
        except ProtectiveStop as e:
            self.halt(f"protective stop: {e}")
        except ControllerError as e:
            self.halt(f"controller: {e}")

    def run(self) -> Outcome:
        """Runs both arms until both programs are done or a fault latches (both arms held)."""
        wall0, cpu0 = time.monotonic(), time.process_time()
        clocks = {s: _ArmClock() for s in ARMS}
        threads = [
            threading.Thread(target=self._arm, args=(s, clocks[s]), name=f"ld-{s}") for s in ARMS
        ]
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        self._save_state()
        return Outcome(
            finished=self._finished() and self.fault is None,
            fault=self.fault,
            state=dict(self.state),
            largest_idle_gap_s={s: clocks[s].gap for s in ARMS},
            cpu_s=time.process_time() - cpu0,
            wall_s=time.monotonic() - wall0,
            groups={s: list(clocks[s].groups) for s in ARMS},
        )
