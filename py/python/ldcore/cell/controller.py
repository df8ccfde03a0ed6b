"""The controller interface the executor drives: one arm's robot controller.

Two implementations: :class:`ldcore.cell.sim.SimController` (in-process, tests and
``--simulate``) and :class:`ldcore.cell.ur.UrController` (``ur-rtde``, the ``ur`` extra).
Motions are asynchronous: ``start_joints`` / ``start_linear`` return at once, ``poll`` says
which waypoint the arm is moving to (``None`` once it stands at the last), and ``stop``
decelerates it where it is — so the executor sees a fault of one arm while the other moves
and stops that one at once. ``poll`` raises :class:`~ldcore.errors.ProtectiveStop` or
:class:`~ldcore.errors.Disconnected` (both :class:`~ldcore.errors.ControllerError`) when
the controller stopped the arm. ``samples`` gives the arm's recorded states (the flight
recorder's)."""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

Pose = Sequence[float]
"""A pose as UR controllers take it: x, y, z (m), rotation vector (rad)."""

ROBOT_MODELS = ("UR5", "UR5e")
"""What a UR5e's Dashboard server may answer to ``get robot model``: the series is not in the
model name (UR Client Library PR #488: "for the UR3, UR5 and UR10 there are two models
respectively (CB3 and e-series) ... the series isn't directly available"), so ``UR5`` is an
e-Series UR5e when its software is PolyScope 5 (``robotSeriesFromTypeAndVersion``)."""
MIN_POLYSCOPE = (5, 6)
"""The oldest PolyScope the cell runs on: e-Series (major 5), and ``get robot model`` /
``is in remote control`` exist from 5.6 (UR Client Library's G5 command table)."""


@dataclass(frozen=True)
class ControllerInfo:
    """What the connect-and-check step reads from a controller."""

    model: str
    """The Dashboard server's ``get robot model`` (``UR5``, ``UR5e``, ...)."""
    firmware: str
    """The PolyScope version, ``a.b.c.d`` (ur_rtde's ``polyscopeVersion()``)."""
    tcp: tuple[float, ...]
    payload_kg: float


@dataclass(frozen=True)
class Sample:
    """One recorded state of an arm (the flight recorder's)."""

    t_s: float
    """The controller's clock (s)."""
    q: tuple[float, ...]
    qd: tuple[float, ...] | None
    tcp: tuple[float, ...]
    """The TCP pose in the base frame (m, rotation vector)."""
    robot_mode: str
    safety_status: str
    program_state: str


def polyscope_version(text: str) -> tuple[int, ...] | None:
    """``"5.11.1.108318"`` (or ``"URSoftware 5.11.1.108318 (...)"``) -> ``(5, 11, 1, 108318)``;
    ``None`` when it holds no version."""
    m = re.search(r"(\d+)\.(\d+)(?:\.(\d+))?(?:\.(\d+))?", text)
    if m is None:
        return None
    return tuple(int(g) for g in m.groups() if g is not None)


def model_problem(info: ControllerInfo) -> str | None:
    """Why a controller is not one the plans are for (a UR5e: model ``UR5`` or ``UR5e`` on
    PolyScope 5.6 or later), or ``None``."""
    version = polyscope_version(info.firmware)
    if info.model not in ROBOT_MODELS:
        return f"robot model {info.model!r}, the plan is for a UR5e ({' or '.join(ROBOT_MODELS)})"
    if version is None or version[:2] < MIN_POLYSCOPE:
        want = ".".join(map(str, MIN_POLYSCOPE))
        return (
            f"PolyScope {info.firmware!r}: a UR5e runs PolyScope {want} or later "
            "(an older or CB3 controller is not one the plans are for)"
        )
    return None


class Controller(Protocol):
    """One arm's controller, as the executor uses it (one thread at a time)."""

    def connect(self) -> None: ...
    def info(self) -> ControllerInfo: ...
    def set_tcp(self, tcp: Pose) -> None: ...
    def set_payload(self, mass_kg: float, cog_m: Sequence[float]) -> None:
        """The payload's mass and centre of gravity (tool flange frame, m)."""
        ...

    def forward_kinematics(self, q: Sequence[float]) -> list[float]:
        """The TCP pose at joint state ``q``, by the controller's own (calibrated) model."""
        ...

    def actual_q(self) -> list[float]: ...
    def start_joints(
        self, path: Sequence[Sequence[float]], speed_rad_s: float, accel_rad_s2: float
    ) -> None:
        """Starts a joint move through ``path`` (linear in joint space, at rest at each
        waypoint) and returns at once."""
        ...

    def start_linear(
        self,
        poses: Sequence[Pose],
        q: Sequence[Sequence[float]],
        blends_m: Sequence[float],
        speed_m_s: float,
        accel_m_s2: float,
    ) -> None:
        """Starts a linear tool move through ``poses`` (``q``: the planned joints at each,
        which a simulated controller stands at) and returns at once."""
        ...

    def poll(self) -> int | None:
        """The index of the waypoint the arm moves to, ``None`` once the motion has ended at
        its last; raises :class:`~ldcore.errors.ControllerError` when the controller
        stopped it."""
        ...

    def stop(self) -> None:
        """Decelerates the motion under way to a stop where it is."""
        ...

    def grip(self, close: bool, wait_s: float) -> None: ...
    def samples(self) -> list[Sample]:
        """The arm's states since the last call (none when no new one has come yet), at
        100 Hz or more."""
        ...

    def now_s(self) -> float:
        """The controller's clock (s), for progress, gaps and the flight recorder."""
        ...

    def close(self) -> None: ...
