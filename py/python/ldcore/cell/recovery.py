"""Where an arm stands on its program's verified path, and the way back along it.

After a stop the executor resumes each arm from the start of its stretch: the motions since
its last sync step (``done`` or ``wait``), which the handshake released together. The other
arm's windows that come near that stretch wait for this arm's next ``done``, so the stretch's
own path — the one that was verified, joint moves linear in joint space and linear moves
along their lines — is clear of wherever the other arm stands. :func:`retrace` finds the arm
on the step it was in (its actual joints within :data:`ON_PATH_RAD` of that step's path, else
it refuses) and gives the moves back along the program's own waypoints, in reverse, to the
stretch's start; nothing else moves the arm. :func:`joint_off` is the position check
(:data:`AT_RAD`) done before the first step and after a recovery.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from ldcore.cell.program import ArmProgram, Done, Joints, Movej, Movel, UrPose, Wait

AT_RAD = 0.01
"""How far (rad) each actual joint may be from where the program has the arm."""
ON_PATH_RAD = 0.02
"""How far (rad, each joint) a stopped arm may be from its step's path to be retraced."""
RETRACE_SPEED = 0.5
"""A retrace moves at this share of the speed its steps were planned at."""
JOINT_NAMES = (
    "1 (base)",
    "2 (shoulder)",
    "3 (elbow)",
    "4 (wrist 1)",
    "5 (wrist 2)",
    "6 (wrist 3)",
)


@dataclass(frozen=True)
class Station:
    """A state of the path: a step's waypoint (or the stretch's start)."""

    q: Joints
    pose: UrPose | None
    """The pose there, for a waypoint of a linear move (``None``: a joint state)."""
    kind: Literal["movej", "movel"]
    """How the path arrives here."""
    speed: float
    accel: float


@dataclass(frozen=True)
class RetraceMove:
    """One move of a retrace: through ``q`` (and, linear, ``poses``: ``None`` where the
    controller's forward kinematics of ``q`` is the pose) at ``speed``/``accel``."""

    kind: Literal["movej", "movel"]
    q: tuple[Joints, ...]
    poses: tuple[UrPose | None, ...]
    speed: float
    accel: float


@dataclass(frozen=True)
class Retrace:
    """The way back: ``moves`` (none when the arm stands at the stretch's start), ``target``
    (the stretch's start) and ``resume_step`` (the sync step the arm goes on from)."""

    moves: tuple[RetraceMove, ...]
    target: Joints
    resume_step: int
    distance_rad: float
    """How far the arm stood from the step's path (rad, the largest joint)."""


def joint_off(actual: Sequence[float], want: Sequence[float], tol: float = AT_RAD) -> str | None:
    """The first joint farther than ``tol`` from ``want``, as ``"joint 3 (elbow) is 0.0200
    rad"``, or ``None``."""
    for name, a, w in zip(JOINT_NAMES, actual, want, strict=True):
        if abs(a - w) > tol:
            return f"joint {name} is {a - w:+.4f} rad"
    return None


def stretch_start(prog: ArmProgram, step: int) -> int:
    """The index of the last sync step before ``step`` (-1: none, the program's start)."""
    for k in range(min(step, len(prog.steps)) - 1, -1, -1):
        if isinstance(prog.steps[k], Done | Wait):
            return k
    return -1


def _state_before(prog: ArmProgram, step: int) -> Joints:
    """Where the arm stands before step ``step`` (the last motion's last waypoint)."""
    for s in reversed(prog.steps[:step]):
        if isinstance(s, Movej | Movel):
            return s.q[-1]
    return prog.start_q


def _stations(prog: ArmProgram, step: int) -> list[Station]:
    """The waypoints of step ``step`` (none unless it is a motion)."""
    s = prog.steps[step] if step < len(prog.steps) else None
    if isinstance(s, Movej):
        return [Station(q, None, "movej", s.speed_rad_s, s.accel_rad_s2) for q in s.q]
    if isinstance(s, Movel):
        return [
            Station(q, p, "movel", s.speed_m_s, s.accel_m_s2)
            for q, p in zip(s.q, s.poses, strict=True)
        ]
    return []


def _segment_distance(q: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    """The largest joint difference between ``q`` and the nearest point of the joint-space
    segment ``a``-``b``."""
    d = [y - x for x, y in zip(a, b, strict=True)]
    dd = sum(x * x for x in d)
    t = 0.0 if dd == 0 else sum((qi - ai) * di for qi, ai, di in zip(q, a, d, strict=True)) / dd
    t = min(1.0, max(0.0, t))
    return max(abs(qi - (ai + t * di)) for qi, ai, di in zip(q, a, d, strict=True))


def retrace(prog: ArmProgram, step: int, actual: Sequence[float]) -> Retrace:
    """The way back from ``actual`` (the arm stopped in step ``step``, the first it had not
    finished) along the program's path to the start of its stretch; ``ValueError`` naming
    the step and the joint when the arm is not on that step's path."""
    here = _state_before(prog, step)
    if step >= len(prog.steps) or isinstance(prog.steps[step], Done | Wait):
        # at a sync step (or the end): the arm stands where its next window starts
        d = _segment_distance(actual, here, here)
        if d > ON_PATH_RAD:
            off = joint_off(actual, here, 0.0)
            raise ValueError(
                f"the arm is {d:.4f} rad from where it stopped at step {step} ({off}): it was "
                "moved; jog it back there"
            )
        return Retrace((), here, min(step, len(prog.steps)), d)
    start = stretch_start(prog, step)
    stations = [Station(here, None, "movej", 0.0, 0.0), *_stations(prog, step)]
    best, seg = _segment_distance(actual, here, here), 0
    for k in range(1, len(stations)):
        d = _segment_distance(actual, stations[k - 1].q, stations[k].q)
        if d < best:
            best, seg = d, k
    if best > ON_PATH_RAD:
        off = joint_off(actual, stations[seg].q, 0.0) or ""
        raise ValueError(
            f"the arm is {best:.4f} rad from its path in step {step} ({off} from the nearest "
            "waypoint): it was moved off the path; jog it back onto it"
        )
    # back along the step it was in, from the segment it stands on, then the stretch's
    # earlier steps whole, to the state at its start
    back: list[tuple[Station, Station]] = [
        (stations[k], stations[k - 1]) for k in range(seg, 0, -1)
    ]
    for k in range(step - 1, start, -1):
        wp = [Station(_state_before(prog, k), None, "movej", 0.0, 0.0), *_stations(prog, k)]
        back += [(wp[j], wp[j - 1]) for j in range(len(wp) - 1, 0, -1)]
    moves: list[RetraceMove] = []
    for via, to in back:
        # the segment to `to` was travelled the way `via` was reached: retrace it that way
        speed, accel = via.speed * RETRACE_SPEED, via.accel
        if moves and moves[-1].kind == via.kind and moves[-1].speed == speed:
            last = moves[-1]
            moves[-1] = RetraceMove(
                last.kind, (*last.q, to.q), (*last.poses, to.pose), last.speed, last.accel
            )
        else:
            moves.append(RetraceMove(via.kind, (to.q,), (to.pose,), speed, accel))
    target = _state_before(prog, start + 1) if start >= 0 else prog.start_q
    return Retrace(tuple(moves), target, max(start, 0), best)
