"""A simulated UR5e controller, in-process: asynchronous motions that take their time (from
distance and speed, times a random factor per move, divided by a time scale), with injected
faults, its own state sampled for the flight recorder, and a log of every motion."""

from __future__ import annotations

import math
import random
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from ldcore.cell.controller import ControllerInfo, Pose, Sample
from ldcore.errors import ControllerError, Disconnected, ProtectiveStop
from ldcore.sync import Arm

# UR5e nominal DH (Universal Robots' published parameters): d, a, alpha per joint.
_UR5E_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)
_UR5E_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)
_UR5E_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)


def _rotvec_to_matrix(r: Sequence[float]) -> np.ndarray:
    v = np.asarray(r, dtype=float)
    th = float(np.linalg.norm(v))
    if th < 1e-12:
        return np.eye(3)
    k = v / th
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    m: np.ndarray = np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * kx @ kx
    return m


def _matrix_to_rotvec(m: np.ndarray) -> np.ndarray:
    c = max(-1.0, min(1.0, (np.trace(m) - 1) / 2))
    th = math.acos(c)
    if th < 1e-12:
        return np.zeros(3)
    if math.pi - th < 1e-6:
        # near π: axis from the diagonal
        k = np.sqrt(np.maximum((np.diag(m) + 1) / 2, 0.0))
        k[1] = math.copysign(k[1], m[0, 1] + m[1, 0]) if k[0] > 0 else k[1]
        k[2] = math.copysign(k[2], m[0, 2] + m[2, 0]) if k[0] > 0 else k[2]
        axis: np.ndarray = k / np.linalg.norm(k) * th
        return axis
    w = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    r: np.ndarray = w / (2 * math.sin(th)) * th
    return r


def pose_matrix(p: Pose) -> np.ndarray:
    """A 4 × 4 transform from a UR pose."""
    t = np.eye(4)
    t[:3, :3] = _rotvec_to_matrix(p[3:6])
    t[:3, 3] = p[:3]
    return t


def matrix_pose(t: np.ndarray) -> list[float]:
    """A UR pose from a 4 × 4 transform."""
    return [*map(float, t[:3, 3]), *map(float, _matrix_to_rotvec(t[:3, :3]))]


def ur5e_fk(q: Sequence[float], tcp: Pose) -> list[float]:
    """The TCP pose in the base frame at ``q``, by the nominal UR5e DH model."""
    t = np.eye(4)
    for j in range(6):
        ct, st = math.cos(q[j]), math.sin(q[j])
        ca, sa = math.cos(_UR5E_ALPHA[j]), math.sin(_UR5E_ALPHA[j])
        t = t @ np.array(
            [
                [ct, -st * ca, st * sa, _UR5E_A[j] * ct],
                [st, ct * ca, -ct * sa, _UR5E_A[j] * st],
                [0, sa, ca, _UR5E_D[j]],
                [0, 0, 0, 1],
            ]
        )
    return matrix_pose(t @ pose_matrix(tcp))


@dataclass
class Faults:
    """Faults to inject, counted in motions (0 = the first motion after connecting)."""

    protective_stop_at: int | None = None
    disconnect_at: int | None = None
    slow: float = 1.0
    """Every motion takes this many times longer (a slow arm)."""


@dataclass
class Motion:
    """One motion in the simulated controller's log: its kind, waypoints (joints), times,
    and how it ended (``completed``; ``stopped``: by :meth:`SimController.stop`)."""

    kind: Literal["movej", "movel"]
    targets: tuple[tuple[float, ...], ...]
    start_s: float
    end_s: float
    completed: bool
    stopped: bool = False
    start_q: tuple[float, ...] = ()
    poses: tuple[tuple[float, ...], ...] = ()


SAMPLE_HZ = 125.0
"""How often (in its own clock) the simulated controller's state is sampled."""
MAX_SAMPLES_PER_REAL_S = 1250.0
"""At most this many samples per real second: a simulation faster than ten times real time
samples more sparsely in its own clock (recording keeps up with it)."""


@dataclass
class SimController:
    """A simulated UR5e. A motion through waypoints lasts the sum of ``distance / speed``
    (plus one ramp ``speed / accel``) times a random factor in ``speed_range``, divided by
    ``time_scale``; it is linear in joint space between waypoints (a linear move between the
    planned joints at its poses, which is where this controller stands at them)."""

    side: Arm
    time_scale: float = 10.0
    speed_range: tuple[float, float] = (0.6, 1.6)
    seed: int = 0
    faults: Faults = field(default_factory=Faults)
    calibration_offset_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    q: list[float] = field(
        default_factory=lambda: [0.0, -math.pi / 2, math.pi / 2, -math.pi / 2, -math.pi / 2, 0.0]
    )
    """Where the arm stands (joints, rad); a test may put it anywhere."""
    model: str = "UR5e"
    firmware: str = "5.15.0.0"
    log: list[Motion] = field(default_factory=list)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.seed)
        self._tcp: tuple[float, ...] = (0.0,) * 6
        self._payload: tuple[float, tuple[float, ...]] = (0.0, (0.0, 0.0, 0.0))
        self._connected = False
        self._stopped = False
        self._motions = 0
        self._gripper_closed = False
        self._lock = threading.Lock()
        self._moving: Motion | None = None
        self._cum: list[float] = []
        self._path: list[tuple[float, ...]] = []
        self._history: list[tuple[float, float, tuple[float, ...], tuple[float, ...]]] = []
        self._last_sample: float | None = None

    # -- connection and set-up
    def connect(self) -> None:
        self._connected = True

    def _check(self) -> None:
        if not self._connected:
            raise Disconnected(f"{self.side}: not connected")
        if self._stopped:
            raise ProtectiveStop(f"{self.side}: protective stop (clear it first)")

    def info(self) -> ControllerInfo:
        self._check()
        return ControllerInfo(self.model, self.firmware, self._tcp, self._payload[0])

    def set_tcp(self, tcp: Pose) -> None:
        self._check()
        self._tcp = tuple(float(x) for x in tcp)

    def set_payload(self, mass_kg: float, cog_m: Sequence[float]) -> None:
        self._check()
        self._payload = (float(mass_kg), tuple(float(x) for x in cog_m))

    @property
    def payload(self) -> tuple[float, tuple[float, ...]]:
        """The payload last set: mass (kg) and centre of gravity (m)."""
        return self._payload

    def forward_kinematics(self, q: Sequence[float]) -> list[float]:
        p = ur5e_fk(q, self._tcp)
        return [
            p[0] + self.calibration_offset_m[0],
            p[1] + self.calibration_offset_m[1],
            p[2] + self.calibration_offset_m[2],
            *p[3:],
        ]

    def now_s(self) -> float:
        """Simulated time (s): the monotonic clock times the time scale (one clock for every
        controller with the same scale)."""
        return time.monotonic() * self.time_scale

    # -- state
    def _at(self, t: float) -> tuple[float, ...]:
        """Where the motion under way has the arm at time ``t`` (under the lock)."""
        m = self._moving
        if m is None:
            return tuple(self.q)
        dt = t - m.start_s
        prev = m.start_q
        for k, end in enumerate(self._cum):
            if dt < end:
                begin = self._cum[k - 1] if k else 0.0
                s = (dt - begin) / max(end - begin, 1e-12)
                return tuple(a + (b - a) * s for a, b in zip(prev, self._path[k], strict=True))
            prev = self._path[k]
        return self._path[-1]

    def actual_q(self) -> list[float]:
        self._check()
        with self._lock:
            return list(self._at(self.now_s()))

    @property
    def sample_period_s(self) -> float:
        """The time between two samples in its clock: 1/``SAMPLE_HZ``, longer when the
        simulation runs so fast that it would exceed ``MAX_SAMPLES_PER_REAL_S``."""
        return max(1 / SAMPLE_HZ, self.time_scale / MAX_SAMPLES_PER_REAL_S)

    def samples(self) -> list[Sample]:
        """Every ``sample_period_s`` of its clock since the last call (the first call: now)."""
        period = self.sample_period_s
        with self._lock:
            now = self.now_s()
            t = now if self._last_sample is None else self._last_sample + period
            out = []
            while t <= now:
                q = self._state_at(t)
                state = "PAUSED" if self._stopped else "PLAYING"
                safety = "PROTECTIVE_STOP" if self._stopped else "NORMAL"
                out.append(
                    Sample(t, q, None, tuple(ur5e_fk(q, self._tcp)), "RUNNING", safety, state)
                )
                self._last_sample = t
                t += period
            return out

    def _state_at(self, t: float) -> tuple[float, ...]:
        """The joints at time ``t`` from the motions' history (under the lock)."""
        if self._moving is not None and t >= self._moving.start_s:
            return self._at(t)
        for t0, t1, q0, q1 in reversed(self._history):
            if t0 <= t:
                if t >= t1:
                    return q1
                s = (t - t0) / max(t1 - t0, 1e-12)
                return tuple(a + (b - a) * s for a, b in zip(q0, q1, strict=True))
        return tuple(self.q)

    # -- motions
    def _start(
        self,
        kind: Literal["movej", "movel"],
        path: Sequence[Sequence[float]],
        poses: Sequence[Pose],
        speed: float,
        accel: float,
        distances: Sequence[float],
    ) -> None:
        self._check()
        if self._moving is not None:
            raise ControllerError(f"{self.side}: a motion is under way")
        lo, hi = self.speed_range
        factor = self._rng.uniform(lo, hi) * self.faults.slow
        cum, total = [], speed / max(accel, 1e-9)
        for d in distances:
            total += d / max(speed, 1e-9)
            cum.append(total * factor)
        with self._lock:
            self._path = [tuple(float(x) for x in q) for q in path]
            self._cum = cum
            self._moving = Motion(
                kind,
                tuple(self._path),
                self.now_s(),
                math.nan,
                False,
                start_q=tuple(self.q),
                poses=tuple(tuple(float(x) for x in p) for p in poses),
            )
            self.log.append(self._moving)
        self._k = self._motions
        self._motions += 1

    def start_joints(
        self, path: Sequence[Sequence[float]], speed_rad_s: float, accel_rad_s2: float
    ) -> None:
        last, dist = list(self.q), []
        for q in path:
            dist.append(max(abs(a - b) for a, b in zip(q, last, strict=True)))
            last = list(q)
        self._start("movej", path, (), speed_rad_s, accel_rad_s2, dist)

    def start_linear(
        self,
        poses: Sequence[Pose],
        q: Sequence[Sequence[float]],
        blends_m: Sequence[float],
        speed_m_s: float,
        accel_m_s2: float,
    ) -> None:
        last, dist = ur5e_fk(self.q, self._tcp), []
        for p in poses:
            dist.append(math.dist(p[:3], last[:3]))
            last = list(p)
        self._start("movel", q, poses, speed_m_s, accel_m_s2, dist)

    def _end(self, t: float, completed: bool, stopped: bool = False) -> None:
        """The motion under way ends at ``t`` (its planned end if ``completed``; under the
        lock): its pieces up to then go into the history the samples are taken from."""
        m = self._moving
        assert m is not None
        t1 = m.start_s + self._cum[-1] if completed else t
        q_end = self._path[-1] if completed else self._at(t1)
        begin, prev = m.start_s, m.start_q
        for end, q in zip(self._cum, self._path, strict=True):
            stop = m.start_s + end
            if stop >= t1:
                self._history.append((begin, t1, prev, q_end))
                break
            self._history.append((begin, stop, prev, q))
            begin, prev = stop, q
        m.end_s, m.completed, m.stopped = t1, completed, stopped
        self.q = list(q_end)
        self._moving = None

    def poll(self) -> int | None:
        self._check()
        with self._lock:
            m = self._moving
            if m is None:
                return None
            now = self.now_s()
            dt = now - m.start_s
            total = self._cum[-1]
            fault: ControllerError | None = None
            if self._k == self.faults.protective_stop_at and dt >= total / 2:
                fault = ProtectiveStop(f"{self.side}: protective stop during motion {self._k}")
                self._stopped = True
            elif self._k == self.faults.disconnect_at and dt >= total / 2:
                fault = Disconnected(f"{self.side}: connection lost during motion {self._k}")
                self._connected = False
            if fault is not None:
                self._end(m.start_s + total / 2, False)
                raise fault
            if dt >= total:
                self._end(now, True)
                return None
            return next(k for k, end in enumerate(self._cum) if dt < end)

    def stop(self) -> None:
        with self._lock:
            if self._moving is not None:
                self._end(self.now_s(), False, stopped=True)

    def grip(self, close: bool, wait_s: float) -> None:
        self._check()
        self._gripper_closed = close
        time.sleep(wait_s / self.time_scale)

    def clear_stop(self) -> None:
        """The operator clears the protective stop on the pendant (and reconnects)."""
        self._stopped = False
        self._connected = True

    def jog(self, dq: Sequence[float]) -> None:
        """The operator jogs the arm by ``dq`` (rad)."""
        with self._lock:
            self.q = [a + b for a, b in zip(self.q, dq, strict=True)]

    def close(self) -> None:
        self._connected = False
