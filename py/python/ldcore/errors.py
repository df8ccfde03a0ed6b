"""The exception hierarchy of ``ldcore``.

Every error the native module raises about the user's input or files is one of these (the
Rust errors are mapped onto them in one place, ``py/src/errors.rs``), and so is every error
of running a run on the cell (``ldcore.cell``)::

    LdError
    ├── SceneError              a scene (``scene.npz`` or arrays) breaks contract 1; ``.key``
    ├── PlanError               a plan file is unreadable or breaks contract 2; ``.path``
    │   └── InvalidParameterError   (also a ValueError) a planner parameter is out of range;
    │                               ``.parameter``
    ├── KinematicsError         a pose or path the arms cannot follow; ``.reason``
    │   ├── UnreachableError        ``.excess_m``
    │   ├── SingularError           ``.singularity``
    │   └── KinematicsInputError    (also a ValueError) a non-finite or misshapen joint
    │                               vector or pose
    ├── CellError               a cell (``cell.toml``) breaks contract 3; ``.key``, ``.line``
    ├── ScheduleError           the dual-arm schedule cannot be built or verified; ``.reason``,
    │   │                       ``.arm``, ``.stroke``, ``.details``
    │   └── ScheduleParameterError  (also an InvalidParameterError, so a ValueError) a
    │                               scheduler parameter is out of range; ``.parameter``
    ├── LdIOError               (also an OSError) an output could not be written; ``.path``
    │
    │   running a run on the cell (ldcore.cell):
    ├── RunFolderError          a run folder cannot be run as planned: a file missing,
    │                           edited, of another run or made for another cell, or a
    │                           program the executor does not know; ``.path``
    ├── CheckFailed             a controller does not match the plan (model, kinematics)
    ├── ControllerError         a controller failed or refused a command
    │   ├── ProtectiveStop          it stopped the arm (protective or emergency stop)
    │   └── Disconnected            the connection to it was lost
    └── RunnerError             the URScript parts' runner stopped the run (both arms)

The contracts named here are the headings of ARCHITECTURE.md at the repository root.

This module is pure Python and never imports the native module, so it can be imported (and
its classes caught) without a built ``ldcore._ldcore``. The perception sidecar's
``ldcore.perception.SceneError`` subclasses :class:`SceneError` where this module is installed.
"""

from __future__ import annotations

__all__ = [
    "CellError",
    "CheckFailed",
    "ControllerError",
    "Disconnected",
    "InvalidParameterError",
    "KinematicsError",
    "KinematicsInputError",
    "LdError",
    "LdIOError",
    "PlanError",
    "ProtectiveStop",
    "RunFolderError",
    "RunnerError",
    "SceneError",
    "ScheduleError",
    "ScheduleParameterError",
    "SingularError",
    "UnreachableError",
]


class LdError(Exception):
    """Base class of every ldcore error."""

    def __reduce__(self) -> tuple[type[LdError], tuple[object, ...], dict[str, object]]:
        # Keeps the keyword-only fields through pickling (e.g. across multiprocessing).
        return (type(self), self.args, self.__dict__)


class SceneError(LdError):
    """A scene breaks contract 1 (``scene.npz``).

    ``key`` is the archive key the message is about (``"depth"``, ``"panoptic"``, ...), or
    ``None`` when the file as a whole cannot be read; ``path`` is the file, when there is one.
    """

    def __init__(self, message: str, *, key: str | None = None, path: str | None = None) -> None:
        super().__init__(message)
        self.key = key
        self.path = path


class PlanError(LdError):
    """A plan cannot be made or read (contract 2). ``path`` is the plan file, if any."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class InvalidParameterError(PlanError, ValueError):
    """A planner parameter is out of its range; ``parameter`` names it (``"n"``, ``"k"``, ...).

    Scheduler parameters raise its subclass :class:`ScheduleParameterError`.
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        super().__init__(message)
        self.parameter = parameter


class KinematicsError(LdError):
    """The arms cannot reach or follow a pose or path.

    ``reason`` is ``"unreachable"``, ``"singular"``, ``"joint limit"``, ``"jump"``,
    ``"invalid input"``, ``"model"`` (a URDF the solver cannot use), ``"timing"`` or ``None``;
    ``stroke`` is the index of the stroke concerned, when there is one.
    """

    def __init__(
        self, message: str, *, reason: str | None = None, stroke: int | None = None
    ) -> None:
        super().__init__(message)
        self.reason = reason
        self.stroke = stroke


class UnreachableError(KinematicsError):
    """A pose lies beyond (or too close inside) the arm's reach.

    ``excess_m`` is how far beyond the reach limit it lies (m), when known.
    """

    def __init__(
        self, message: str, *, stroke: int | None = None, excess_m: float | None = None
    ) -> None:
        super().__init__(message, reason="unreachable", stroke=stroke)
        self.excess_m = excess_m


class SingularError(KinematicsError):
    """A pose lies at (or too near) a shoulder, elbow or wrist singularity.

    ``singularity`` is ``"shoulder"``, ``"elbow"``, ``"wrist"`` or ``None`` (not known).
    """

    def __init__(
        self, message: str, *, stroke: int | None = None, singularity: str | None = None
    ) -> None:
        super().__init__(message, reason="singular", stroke=stroke)
        self.singularity = singularity


class KinematicsInputError(KinematicsError, ValueError):
    """A kinematics input is malformed: a joint vector or pose that is non-finite or of the
    wrong shape, or a (4, 4) pose that is not a rigid transform."""

    def __init__(self, message: str, *, stroke: int | None = None) -> None:
        super().__init__(message, reason="invalid input", stroke=stroke)


class CellError(LdError):
    """A cell breaks contract 3 (``cell.toml``): bad TOML, an unknown key or a value out of
    range. ``key`` is the dotted key (``"motion.draw_speed_mm_s"``) when known, ``line`` the
    1-based line of the text, ``path`` the file, when there is one."""

    def __init__(
        self,
        message: str,
        *,
        key: str | None = None,
        line: int | None = None,
        path: str | None = None,
    ) -> None:
        super().__init__(message)
        self.key = key
        self.line = line
        self.path = path


class ScheduleError(LdError):
    """The dual-arm schedule cannot be built or fails its verification.

    ``reason`` says why: ``"plan"`` (no strokes, unusable canvas), ``"no rack slot"`` (a
    colour without a slot in the rack of the arm that draws it), ``"rack in other half"``,
    ``"pen change intrudes"``, ``"parameter"`` (see :class:`ScheduleParameterError`),
    ``"unsafe"`` (verification still finds the arms too close after the allowed rounds),
    ``"arms block each other"`` (neither arm can make room for the other; ``details``: each
    arm's state ``left`` / ``right``, ``gap_mm``, ``need_mm``), ``"script"`` / ``"motion
    strays"`` (an exported program that cannot be read back or leaves the verified path;
    ``details``: ``file``, its line or step, ``distance_mm``, ``limit_mm``) or
    ``"part too long"`` (an arm moves more often than a script part may hold without
    stopping where the part could end; ``details``: ``file``, ``moves``, ``max_moves``);
    ``arm`` is ``"left"`` / ``"right"`` when one arm is concerned, ``stroke`` the (first)
    stroke concerned, and ``details`` a dict of the remaining figures of the Rust error (e.g.
    ``distance_mm``, ``required_mm``, ``time_s``, ``point_m`` for ``"unsafe"``).
    """

    def __init__(
        self,
        message: str,
        *,
        reason: str | None = None,
        arm: str | None = None,
        stroke: int | None = None,
        details: dict[str, object] | None = None,
    ) -> None:
        super().__init__(message)
        self.reason = reason
        self.arm = arm
        self.stroke = stroke
        self.details = dict(details or {})


class ScheduleParameterError(ScheduleError, InvalidParameterError):
    """A scheduler parameter (``clearance_mm``, ``sample_interval_s``, ...) is out of range.

    Both a :class:`ScheduleError` (``reason == "parameter"``) and an
    :class:`InvalidParameterError` (so a ``ValueError``); ``parameter`` names it.
    """

    def __init__(self, message: str, *, parameter: str | None = None) -> None:
        super().__init__(message, reason="parameter")
        self.parameter = parameter


class LdIOError(LdError, OSError):
    """An output file could not be written; ``path`` is the file."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class RunFolderError(LdError):
    """A run folder cannot be run as planned: one of its files is missing or unreadable,
    edited since ``ld-cli run`` wrote it, of another run, or the run was made for another
    cell; or a program in it has steps, fields or values the executor does not know. The
    message names the file and what differs; ``path`` is the file."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class CheckFailed(LdError):
    """The connect-and-check step refused to start: a controller does not match the plan (not
    the robot model planned for, or its forward kinematics puts the start elsewhere)."""


class ControllerError(LdError):
    """A controller failed or refused a command."""


class ProtectiveStop(ControllerError):
    """The controller stopped the arm (protective or emergency stop) during a motion."""


class Disconnected(ControllerError):
    """The connection to the controller was lost."""


class RunnerError(LdError):
    """The URScript parts' runner (``python -m ldcore.cell scripts``) stopped the run: one
    line naming the arm, the part and what was seen; both arms were sent ``stop``."""
