"""The executor: drives both arms' controllers from one process, releasing the scheduler's
windows centrally (no handshake port on the network).

It runs the programs of a run folder as ``ld-cli run`` wrote them (:func:`ldcore.cell.program
.load_run`; typed steps, :mod:`ldcore.cell.program`). Each arm runs its program step by step
in its own thread: motions are started asynchronously and followed (``poll``) until the arm
stands at their last waypoint, and the next starts at once; a fault of either arm (a
protective stop, a lost connection, the other arm's fault) stops the arm's motion under way
at once (``stop``); a :class:`~ldcore.cell.program.Done` step publishes the arm's count of
finished windows — written to the state file first, so the file never holds less than the
other arm may have acted on — and a :class:`~ldcore.cell.program.Wait` step holds the arm
until the other arm has published that count. After every step the state (each arm's next
step and published count) is written atomically to ``<run dir>/cell_state.json``.

Before the first step each arm's actual joints must be within 0.01 rad of the program's
start (else nothing moves: a fault naming the arm and the joint). A run that finds a state
file resumes: one arm at a time, the other standing, each arm goes back along its program's
own verified path to the start of the stretch it was in (:mod:`ldcore.cell.recovery`), is
checked there (0.01 rad), and both go on from there; strokes finished before the stop are
not drawn again. A flight recorder (``recorder``: ``ldcore.CellLog``) gets every arm's
sampled state, every step, window release, recovery and fault.
"""

from __future__ import annotations

import json
import math
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn, Protocol

from ldcore.cell.controller import Controller, Sample, model_problem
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
from ldcore.cell.recovery import RetraceMove, joint_off, retrace
from ldcore.errors import CheckFailed, ControllerError, ProtectiveStop
from ldcore.sync import ARMS, Arm, other_arm, write_json_atomic

STATE_FILE = "cell_state.json"
FK_TOLERANCE_MM = 1.0
POLL_S = 0.002
"""How often (real s) an arm's thread polls its motion (a fault wakes it at once)."""
FINAL_SAMPLE_WAIT_S = 0.5
"""How long (real s) the flight recorder waits, once the run has ended, for each arm's first
sample after the end (the controllers stream at 100 Hz or more: ``ur.RECEIVE_HZ``, the
simulated one's ``sim.SAMPLE_HZ``)."""

Group = tuple[float, float, float, float]
"""A stretch of motions between two sync steps: planned start and end, real start and end."""


class Recorder(Protocol):
    """The flight recorder the executor writes (``ldcore.CellLog``)."""

    def joint_state(
        self, side: str, t_s: float, q: Sequence[float], qd: Sequence[float] | None = None
    ) -> None: ...
    def tcp(self, side: str, t_s: float, pose: Sequence[float]) -> None: ...
    def state(
        self, side: str, t_s: float, robot_mode: str, safety_status: str, program_state: str
    ) -> None: ...
    def event(self, t_s: float, text: str) -> None: ...
    def close(self) -> None: ...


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
    recovered: dict[Arm, Recovered] = field(default_factory=dict)
    """Per arm that was brought back along its path at the start (a resume): how."""


@dataclass(frozen=True)
class Recovered:
    """An arm brought back along its path: from the step it had stopped in to the sync step
    it went on from (the steps between run again), in ``moves`` moves."""

    from_step: int
    resume_step: int
    moves: int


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
    """Connects, sets TCP and payload (mass and centre of gravity of the program's first
    ``payload`` step), and compares the controller's forward kinematics of the planned start
    with ours; :class:`~ldcore.errors.CheckFailed` with the figures when they differ by more
    than 1 mm or the robot is not a UR5e (``UR5`` or ``UR5e`` on PolyScope 5.6 or later).
    Returns what each controller reported."""
    report: dict[Arm, ControllerCheck] = {}
    problems = []
    for side in ARMS:
        c, prog = controllers[side], programs[side]
        c.connect()
        c.set_tcp(prog.tcp)
        payload = prog.first_payload()
        c.set_payload(payload.mass_kg, payload.cog_m)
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
        if (problem := model_problem(info)) is not None:
            problems.append(f"{side}: {problem}")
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
        recorder: Recorder | None = None,
        poll_s: float = POLL_S,
    ) -> None:
        self.programs = programs
        self.controllers = controllers
        self.state_path = Path(run_dir) / STATE_FILE
        self.progress = progress
        self.recorder = recorder
        self.poll_s = poll_s
        self.state = {side: ArmState() for side in ARMS}
        self.cond = threading.Condition()
        self.fault: str | None = None
        self.pause = threading.Event()
        self._write_lock = threading.Lock()
        self._rec_lock = threading.Lock()
        self._t0: dict[Arm, float] = {}
        self.last_q: dict[str, list[float]] = {}
        """Each arm's joints when the run ended (in the state file, for whoever looks)."""
        self.resumed = self._load_state()

    def _load_state(self) -> bool:
        if not self.state_path.exists():
            return False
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
        self.last_q = dict(saved.get("actual_q") or {})
        return True

    def _finished(self) -> bool:
        return all(self.state[s].step >= len(self.programs[s].steps) for s in ARMS)

    def _snapshot(self, change: tuple[Arm, ArmState] | None = None) -> dict[str, object]:
        """The state file's content (under ``cond``), with ``change`` applied."""
        arms = {s: self.state[s].to_dict() for s in ARMS}
        if change is not None:
            arms[change[0]] = change[1].to_dict()
        return {
            "program_hash": self.programs.digest,
            "arms": arms,
            "finished": self._finished() and change is None,
            "fault": self.fault,
            "actual_q": self.last_q,
        }

    def _save_state(
        self, durable: bool = False, change: tuple[Arm, ArmState] | None = None
    ) -> None:
        """Writes the state file (``durable``: and waits for the disk). The snapshot is taken
        under the write lock, so a later write never holds an older state."""
        with self._write_lock:
            with self.cond:
                obj = self._snapshot(change)
            write_json_atomic(self.state_path, obj, durable)

    # -- the flight recorder
    def event(self, side: Arm | None, text: str) -> None:
        """One event for the flight recorder (at ``side``'s clock, else the left's)."""
        if self.recorder is None:
            return
        c = self.controllers[side or "left"]
        t = c.now_s() - self._t0.get(side or "left", 0.0)
        with self._rec_lock:
            self.recorder.event(t, text)

    def _record(self, side: Arm, samples: list[Sample], last: list[tuple[str, str, str]]) -> None:
        assert self.recorder is not None
        t0 = self._t0[side]
        with self._rec_lock:
            for smp in samples:
                t = smp.t_s - t0
                self.recorder.joint_state(side, t, smp.q, smp.qd)
                self.recorder.tcp(side, t, smp.tcp)
                state = (smp.robot_mode, smp.safety_status, smp.program_state)
                if state != last[0]:
                    self.recorder.state(side, t, *state)
                    last[0] = state

    def _sampler(self, stop: threading.Event) -> None:
        """Records both arms' states until ``stop``, and then each arm's first sample after
        it (its state as the run ended: a stopped arm's safety status), waiting for that at
        most ``FINAL_SAMPLE_WAIT_S``."""
        last: dict[Arm, list[tuple[str, str, str]]] = {s: [("", "", "")] for s in ARMS}
        while not stop.wait(0.004):
            for side in ARMS:
                self._record_new(side, last[side])
        waiting = list(ARMS)
        deadline = time.monotonic() + FINAL_SAMPLE_WAIT_S
        while waiting and time.monotonic() < deadline:
            waiting = [side for side in waiting if not self._record_new(side, last[side])]
            if waiting:
                time.sleep(0.002)

    def _record_new(self, side: Arm, last: list[tuple[str, str, str]]) -> bool:
        """Records ``side``'s samples since the last call: ``True`` if there were any, or its
        controller is gone (its arm's thread reports that)."""
        try:
            samples = self.controllers[side].samples()
        except ControllerError:
            return True
        self._record(side, samples, last)
        return bool(samples)

    # -- faults and the state
    def halt(self, reason: str) -> None:
        """Latches a fault (the first reason is kept): each arm stops its motion at once and
        no wait is released again."""
        with self.cond:
            first = self.fault is None
            if first:
                self.fault = reason
            self.cond.notify_all()
        if first:
            self.event(None, f"FAULT: {reason}")

    def step_finished(self, side: Arm, step: Step) -> None:
        """Called in ``side``'s thread after each step it ran: writes the state file and
        reports progress. A subclass may extend it."""
        self._save_state()
        if self.progress is not None:
            self.progress(self.state)

    def _publish(self, side: Arm, windows: int, next_step: int) -> None:
        """A ``done``: the count goes to the state file (synced to the disk) first, then to
        the other arm."""
        self._save_state(durable=True, change=(side, ArmState(next_step, windows)))
        with self.cond:
            st = self.state[side]
            st.step, st.windows = next_step, windows
            self.cond.notify_all()
        self.event(side, f"{side} done: {windows} windows")

    # -- motions
    def _follow(self, c: Controller) -> bool:
        """Follows the motion just started until the arm stands at its end (``True``), or
        stops it at once when a fault latches (``False``)."""
        while True:
            if self.fault is not None:
                c.stop()
                return False
            if c.poll() is None:
                return True
            with self.cond:
                if self.fault is None:
                    self.cond.wait(self.poll_s)

    def _retrace_move(self, c: Controller, m: RetraceMove) -> bool:
        if m.kind == "movej":
            c.start_joints(m.q, m.speed, m.accel)
        else:
            poses = [
                p if p is not None else c.forward_kinematics(q)
                for p, q in zip(m.poses, m.q, strict=True)
            ]
            c.start_linear(poses, m.q, [0.0] * len(poses), m.speed, m.accel)
        return self._follow(c)

    def _prepare(self, side: Arm) -> Recovered | None:
        """Before ``side`` runs: the position check at its start, or (a resume) the way back
        along its path to the start of its stretch and the check there (what it did). A
        fault (halt) when the arm is not where it must be."""
        c, prog, st = self.controllers[side], self.programs[side], self.state[side]
        q = c.actual_q()
        if not self.resumed or st.step == 0:
            off = joint_off(q, prog.start_q)
            if off is not None:
                self.halt(f"{side}: {off} from the program's start: jog the arm there first")
            return None
        try:
            back = retrace(prog, st.step, q)
        except ValueError as e:
            self.halt(f"{side}: {e}")
            return None
        done = Recovered(st.step, back.resume_step, len(back.moves))
        self.event(
            side,
            f"{side}: back along its path from step {st.step} to step {back.resume_step} "
            f"({len(back.moves)} moves; {back.distance_rad:.4f} rad off the path)",
        )
        for m in back.moves:
            if not self._retrace_move(c, m):
                return done
        off = joint_off(c.actual_q(), back.target)
        if off is not None:
            self.halt(
                f"{side}: after going back along its path, {off} from step {back.resume_step}"
            )
            return done
        with self.cond:
            st.step = back.resume_step
        self._save_state(durable=True)
        return done

    def _step(self, side: Arm, c: Controller, index: int, s: Step, clock: _ArmClock) -> bool:
        """Runs one step of ``side``; ``False`` if a fault stopped the arm."""
        match s:
            case Movej():
                clock.motion_starts(s.t0_s, c.now_s())
                self.event(side, f"{side} step {index}: movej {s.activity} ({len(s.q)} waypoints)")
                c.start_joints(s.q, s.speed_rad_s, s.accel_rad_s2)
                if not self._follow(c):
                    return False
                clock.last_end = c.now_s()
            case Movel():
                clock.motion_starts(s.t0_s, c.now_s())
                what = f"{s.phase} {s.activity}" + (
                    f" stroke {s.stroke}" if s.stroke is not None else ""
                )
                self.event(side, f"{side} step {index}: movel {what} ({len(s.poses)} poses)")
                c.start_linear(s.poses, s.q, s.blend_m, s.speed_m_s, s.accel_m_s2)
                if not self._follow(c):
                    return False
                clock.last_end = c.now_s()
            case Grip():
                self.event(side, f"{side} step {index}: gripper {'closes' if s.close else 'opens'}")
                c.grip(s.close, s.wait_s)
                clock.last_end = c.now_s()
            case Payload():
                c.set_payload(s.mass_kg, s.cog_m)
            case Done():
                clock.sync(s.t_s, c.now_s())
                self._publish(side, s.windows, index + 1)
            case Wait():
                clock.sync(s.t_s, c.now_s())
                other, need = other_arm(side), s.need
                with self.cond:
                    self.cond.wait_for(
                        lambda: self.fault is not None or self.state[other].windows >= need
                    )
                    if self.fault is not None:
                        return False
                    seen = self.state[other].windows
                self.event(side, f"{side} released: {other} at {seen} >= {need}")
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
            while st.step < len(prog.steps):
                if self.fault is not None:
                    return
                while self.pause.is_set() and self.fault is None:
                    time.sleep(0.05)
                index = st.step
                s = prog.steps[index]
                if not self._step(side, c, index, s, clock):
                    return
                if not isinstance(s, Done):
                    with self.cond:
                        st.step = index + 1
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
        """Runs both arms until both programs are done or a fault latches (both arms
        stopped): first each arm's position check (or, resuming, its way back along its path,
        one arm at a time), then both arms' threads."""
        wall0, cpu0 = time.monotonic(), time.process_time()
        clocks = {s: _ArmClock() for s in ARMS}
        self._t0 = {s: self.controllers[s].now_s() for s in ARMS}
        stop = threading.Event()
        sampler = threading.Thread(target=self._sampler, args=(stop,), name="ld-recorder")
        if self.recorder is not None:
            sampler.start()
        recovered: dict[Arm, Recovered | None] = {}
        try:
            for side in ARMS:  # one arm at a time, the other standing
                if self.fault is None:
                    try:
                        recovered[side] = self._prepare(side)
                    except ControllerError as e:
                        self.halt(f"{side}: {e}")
            if self.fault is None:
                self.event(None, "both arms start")
                threads = [
                    threading.Thread(target=self._arm, args=(s, clocks[s]), name=f"ld-{s}")
                    for s in ARMS
                ]
                for t in threads:
                    t.start()
                for t in threads:
                    t.join()
        finally:
            stop.set()
            if self.recorder is not None:
                sampler.join()
            for side in ARMS:
                try:
                    self.last_q[side] = self.controllers[side].actual_q()
                except ControllerError:
                    pass
            self._save_state()
        if self.fault is None and self._finished():
            self.event(None, "both programs finished")
        return Outcome(
            finished=self._finished() and self.fault is None,
            fault=self.fault,
            state=dict(self.state),
            largest_idle_gap_s={s: clocks[s].gap for s in ARMS},
            cpu_s=time.process_time() - cpu0,
            wall_s=time.monotonic() - wall0,
            groups={s: list(clocks[s].groups) for s in ARMS},
            recovered={s: r for s, r in recovered.items() if r is not None},
        )
