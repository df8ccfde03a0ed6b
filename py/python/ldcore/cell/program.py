"""The executor's programs, typed: one frozen dataclass per step kind.

A program is ld-sched's ``ArmProgram`` (``crates/ld-sched/src/program.rs``) as JSON: what
``ld-cli run`` writes into the run folder (``executor/left.json``, ``executor/right.json``,
listed in ``executor/programs.json``) and what ``Schedule.program(side)`` gives. Its steps
are tagged by ``kind``: :class:`Movej`, :class:`Movel`, :class:`Grip`, :class:`Payload`,
:class:`Done` and :class:`Wait`; the executor ``match``-es on these classes.

Loading is strict: each step's keys must be exactly its class's fields, each value of the
field's type (a phase or activity one of the names below), so that a program the executor
does not know — of another version, or edited — fails when it is loaded, never in the middle
of a run (:class:`~ldcore.errors.RunFolderError`, naming the file, the step and the field).

:func:`load_run` reads a run folder through the native module, which first checks the
folder (every file there, as written, of one run, and made for the cell the executor is
given; ld-sched's ``program_files``); the executor then runs exactly those programs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, TypeAlias, Union

from ldcore.errors import RunFolderError
from ldcore.sync import ARMS, Arm

Joints: TypeAlias = tuple[float, float, float, float, float, float]
"""A joint state (rad), base to wrist 3."""
UrPose: TypeAlias = tuple[float, float, float, float, float, float]
"""A pose as UR controllers take it: x, y, z (m) and a rotation vector (rad)."""
Phase: TypeAlias = Literal["descend", "approach", "draw", "lift"]
"""The pen-down phase of a linear move (each has its own speed)."""
Activity: TypeAlias = Literal[
    "wait",
    "rack_to_slot",
    "rack_place",
    "rack_pick",
    "rack_lift",
    "travel",
    "stroke",
    "retreat",
    "home",
]
"""What the timeline segment of a motion is (``ld_sched::program::activity_name``)."""


@dataclass(frozen=True, slots=True)
class Movej:
    """A joint move through ``q`` (the start left out), the last waypoint reached at rest."""

    q: tuple[Joints, ...]
    speed_rad_s: float
    accel_rad_s2: float
    t0_s: float
    """Planned start (s from the start of the run)."""
    t1_s: float
    """Planned end (s)."""
    segment: int
    """The arm's timeline segment."""
    activity: Activity
    stroke: int | None
    """The stroke a travel leads to."""


@dataclass(frozen=True, slots=True)
class Movel:
    """A linear pen-tip move through ``poses`` (base frame, the pen tip as TCP)."""

    poses: tuple[UrPose, ...]
    q: tuple[Joints, ...]
    """The planned joints at each pose (the verified trajectory's state there)."""
    blend_m: tuple[float, ...]
    """Blend radius at each pose (m; 0 at the last)."""
    speed_m_s: float
    accel_m_s2: float
    phase: Phase
    t0_s: float
    t1_s: float
    segment: int
    activity: Activity
    stroke: int | None
    """The stroke drawn (none for a rack step)."""


@dataclass(frozen=True, slots=True)
class Grip:
    """Close (pick) or open (place) the gripper, then wait ``wait_s``."""

    close: bool
    wait_s: float
    color: int
    """The pen (its rack slot)."""


@dataclass(frozen=True, slots=True)
class Payload:
    """Set the payload (the tool, and the pen when one is held): its mass and centre of
    gravity (the one rule of the executor's programs and the URScript export)."""

    mass_kg: float
    cog_m: tuple[float, float, float]
    """Centre of gravity in the tool flange frame (m)."""


@dataclass(frozen=True, slots=True)
class Done:
    """The arm has finished ``windows`` windows (the other arm waits for this count)."""

    windows: int
    t_s: float
    """Planned time (s)."""


@dataclass(frozen=True, slots=True)
class Wait:
    """Hold until the other arm has finished ``need`` windows."""

    need: int
    t_s: float


Step: TypeAlias = Movej | Movel | Grip | Payload | Done | Wait
"""One step of an arm's program."""

STEP_KINDS: dict[str, type[Step]] = {
    "movej": Movej,
    "movel": Movel,
    "grip": Grip,
    "payload": Payload,
    "done": Done,
    "wait": Wait,
}
"""Each step class by the ``kind`` ld-sched tags it with."""


@dataclass(frozen=True, slots=True)
class ArmProgram:
    """One arm's program."""

    side: Arm
    tcp: UrPose
    """The TCP (the pen tip) in the flange frame, to set on the controller."""
    start_q: Joints
    """Joint state at the start."""
    start_pose: UrPose
    """Pen-tip pose at the start in the base frame (our forward kinematics)."""
    windows: int
    """The arm's number of windows."""
    end_s: float
    """Planned end (s)."""
    steps: tuple[Step, ...]

    @classmethod
    def from_json(cls, data: object, source: str) -> ArmProgram:
        """The program in ``data`` (parsed JSON); :class:`RunFolderError` naming ``source``
        (the file, or where the data came from), the step and the field, for anything that
        is not a program of this version."""
        try:
            prog: ArmProgram = _read(cls, data)
        except _Mismatch as e:
            raise RunFolderError(f"{source}: {e.where()}{e}", path=source) from None
        return prog

    def first_payload(self) -> Payload:
        """The payload its first ``payload`` step sets (the tool alone)."""
        for s in self.steps:
            if isinstance(s, Payload):
                return s
        raise RunFolderError(f"the {self.side} arm's program sets no payload")


@dataclass(frozen=True)
class RunPrograms:
    """Both arms' programs, and what identifies the run they belong to."""

    left: ArmProgram
    right: ArmProgram
    digest: str
    """Identifies these programs (the executor's state file belongs to one digest)."""
    run_id: str | None = None
    """The run id (as in ``run_summary.json`` and the URScript programs), for a run folder."""
    plan_hash: str | None = None
    """The URScript programs' plan hash (``LD_PLAN_HASH``), for a run folder."""
    cell_hash: str | None = None
    """The hash of the cell the run was made for (ld-sched's ``cell_hash``), for a run folder."""

    def __getitem__(self, arm: Arm) -> ArmProgram:
        return self.left if arm == "left" else self.right

    @classmethod
    def from_dicts(cls, programs: Mapping[Arm, object], source: str = "program") -> RunPrograms:
        """Both arms' programs from what ``Schedule.program(side)`` gives (``source`` names
        them in an error)."""
        text = json.dumps({arm: programs[arm] for arm in ARMS}, sort_keys=True).encode()
        left, right = (ArmProgram.from_json(programs[a], f"{source} ({a})") for a in ARMS)
        _check_sides(left, right, source)
        return cls(left, right, digest=hashlib.sha256(text).hexdigest()[:32])


def load_run(run_dir: Path, cell: Path | None = None) -> RunPrograms:
    """The programs of the run folder ``run_dir``, as ``ld-cli run`` wrote them: checked
    against the folder and against ``cell`` (the cell.toml the arms stand in; default the
    built-in cell), then typed. :class:`RunFolderError` naming the file and what differs,
    :class:`~ldcore.errors.CellError` for a ``cell`` that cannot be read."""
    import ldcore
    from ldcore import _ldcore

    given = ldcore.Cell.from_file(cell) if cell is not None else None
    manifest, files = _ldcore.read_run_programs(run_dir, given)
    arms: dict[Arm, ArmProgram] = {}
    for arm in ARMS:
        entry = manifest[arm]
        path, text = files[arm]
        try:
            data = json.loads(text)
        except ValueError as e:
            raise RunFolderError(f"{path}: not JSON ({e})", path=path) from None
        prog = ArmProgram.from_json(data, path)
        if (prog.side, len(prog.steps), prog.windows) != (arm, entry["steps"], entry["windows"]):
            raise RunFolderError(
                f"{path}: the {prog.side} arm's program of {len(prog.steps)} steps and "
                f"{prog.windows} windows, the manifest lists the {arm} arm's of "
                f"{entry['steps']} and {entry['windows']}",
                path=path,
            )
        arms[arm] = prog
    return RunPrograms(
        arms["left"],
        arms["right"],
        digest=f"{manifest['run_id']}-{manifest['left']['fnv1a64']}-{manifest['right']['fnv1a64']}",
        run_id=manifest["run_id"],
        plan_hash=manifest["plan_hash"],
        cell_hash=manifest["cell_hash"],
    )


def _check_sides(left: ArmProgram, right: ArmProgram, source: str) -> None:
    if (left.side, right.side) != ARMS:
        raise RunFolderError(
            f"{source}: programs of the {left.side} and {right.side} arms, "
            "expected the left and the right arm's"
        )


# ---- the strict reader: every field of its type, nothing else ----


class _Mismatch(ValueError):
    """Data that does not fit a program's types; ``path`` is where (outermost first)."""

    def __init__(self, message: str) -> None:
        super().__init__(message)
        self.path: list[str] = []

    def where(self) -> str:
        return "".join(reversed(self.path)).lstrip(".") + ": " if self.path else ""


Reader = Callable[[object], Any]


def _number(v: object) -> float:
    if isinstance(v, float):
        return v
    if isinstance(v, int) and not isinstance(v, bool):
        return float(v)
    raise _Mismatch(f"expected a number, got {v!r}")


def _integer(v: object) -> int:
    if isinstance(v, int) and not isinstance(v, bool):
        return v
    raise _Mismatch(f"expected a whole number, got {v!r}")


def _boolean(v: object) -> bool:
    if isinstance(v, bool):
        return v
    raise _Mismatch(f"expected true or false, got {v!r}")


def _literal(names: tuple[object, ...]) -> Reader:
    def read(v: object) -> object:
        if v in names and isinstance(v, str):
            return v
        raise _Mismatch(f"expected one of {', '.join(map(str, names))}, got {v!r}")

    return read


def _optional(inner: Reader) -> Reader:
    def read(v: object) -> object:
        return None if v is None else inner(v)

    return read


def _sequence(inner: Reader, length: int | None) -> Reader:
    def read(v: object) -> tuple[object, ...]:
        if not isinstance(v, list | tuple):
            raise _Mismatch(f"expected a list, got {type(v).__name__}")
        if length is not None and len(v) != length:
            raise _Mismatch(f"expected {length} values, got {len(v)}")
        out = []
        for i, x in enumerate(v):
            try:
                out.append(inner(x))
            except _Mismatch as e:
                e.path.append(f"[{i}]")
                raise
        return tuple(out)

    return read


def _steps(v: object) -> tuple[Step, ...]:
    if not isinstance(v, list | tuple):
        raise _Mismatch(f"expected a list of steps, got {type(v).__name__}")
    out: list[Step] = []
    for i, raw in enumerate(v):
        try:
            kind = raw.get("kind") if isinstance(raw, dict) else None
            cls = STEP_KINDS.get(kind) if isinstance(kind, str) else None
            if cls is None:
                known = ", ".join(STEP_KINDS)
                raise _Mismatch(f"step of kind {kind!r}: this executor knows {known}")
            assert isinstance(raw, dict)
            fields = {k: x for k, x in raw.items() if k != "kind"}
            try:
                out.append(_read(cls, fields))
            except _Mismatch as e:
                e.path.append(f" ({kind})")
                raise
        except _Mismatch as e:
            e.path.append(f"[{i}]")
            raise
    return tuple(out)


def _reader(tp: object) -> Reader:
    """The reader of values of type ``tp`` (a type hint of the classes above)."""
    if tp is float:
        return _number
    if tp is int:
        return _integer
    if tp is bool:
        return _boolean
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is Literal:
        return _literal(args)
    if origin in (Union, types.UnionType) and type(None) in args:
        (inner,) = (a for a in args if a is not type(None))
        return _optional(_reader(inner))
    if tp == tuple[Step, ...]:
        return _steps
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return _sequence(_reader(args[0]), None)
        if len(set(args)) == 1:
            return _sequence(_reader(args[0]), len(args))
    raise TypeError(f"no reader for {tp!r}")


_FIELDS: dict[type, list[tuple[str, Reader]]] = {}


def _fields(cls: type) -> list[tuple[str, Reader]]:
    """Each field of the dataclass ``cls`` with the reader of its type (made once)."""
    if cls not in _FIELDS:
        hints = typing.get_type_hints(cls)
        _FIELDS[cls] = [(f.name, _reader(hints[f.name])) for f in dataclasses.fields(cls)]
    return _FIELDS[cls]


def _read(cls: type[Any], data: object) -> Any:
    """An instance of the dataclass ``cls`` from ``data``, a dict with exactly its fields."""
    if not isinstance(data, dict):
        raise _Mismatch(f"expected an object, got {type(data).__name__}")
    fields = _fields(cls)
    names = {name for name, _ in fields}
    unknown = sorted(set(data) - names)
    missing = [name for name, _ in fields if name not in data]
    if unknown or missing:
        said = [f"unknown {', '.join(map(repr, unknown))}"] if unknown else []
        said += [f"no {', '.join(map(repr, missing))}"] if missing else []
        raise _Mismatch(f"{' and '.join(said)} (a program of another version?)")
    values = {}
    for name, read in fields:
        try:
            values[name] = read(data[name])
        except _Mismatch as e:
            e.path.append(f".{name}")
            raise
    return cls(**values)
