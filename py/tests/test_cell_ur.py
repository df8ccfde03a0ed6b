"""``ldcore.cell.ur`` drives ur_rtde 1.6.5 the way its Python binding and control script take
it: asynchronous single ``moveJ`` commands one waypoint after the other (no path upload),
``moveL(path, True)`` for a blended linear path, ``getAsyncOperationProgressEx()`` followed
to the move's end, ``stopJ(a, False)`` for a joint move and ``stopL(a, True)`` for a linear
one (the 1.6.5 script runs ``stopj`` for a synchronous stop until the first asynchronous one,
``stopl`` for every asynchronous one), ``setPayload(mass, cog)`` with both arguments, a
protective stop raised from ``poll``. Against stand-in modules with 1.6.5's signatures (the
``rtde_*`` and ``dashboard_client`` modules are not installed here); no controller."""

from __future__ import annotations

import sys
import types
from typing import Any

import pytest
from ldcore.cell.ur import UrController
from ldcore.errors import ProtectiveStop


class Status:
    """ur_rtde's AsyncOperationStatus."""

    def __init__(self, op: int, running: bool, progress: int) -> None:
        self.op, self.running, self.p = op, running, progress

    def operationId(self) -> int:  # noqa: N802 - ur_rtde's name
        return self.op

    def isAsyncOperationRunning(self) -> bool:  # noqa: N802
        return self.running

    def progress(self) -> int:
        return self.p


class Control:
    """RTDEControlInterface: records calls; an asynchronous move runs for ``ticks`` polls."""

    def __init__(self, host: str) -> None:
        self.calls: list[tuple[Any, ...]] = []
        self.op, self.left, self.ticks = 0, 0, 2

    def _move(self, *args: Any) -> bool:
        assert args[-1] is True, "asynchronous"
        self.op += 1
        self.left = self.ticks
        return True

    def moveJ(self, *args: Any) -> bool:  # noqa: N802
        assert len(args) == 4 and len(args[0]) == 6, args  # (q, speed, acceleration, async)
        self.calls.append(("moveJ", *args))
        return self._move(*args)

    def moveL(self, *args: Any) -> bool:  # noqa: N802
        assert len(args) in (2, 4), args  # (path, async) or (pose, speed, acceleration, async)
        self.calls.append(("moveL", *args))
        return self._move(*args)

    def getAsyncOperationProgressEx(self) -> Status:  # noqa: N802
        running = self.left > 0
        self.left -= 1
        return Status(self.op, running, 0)

    def stopJ(self, a: float, asynchronous: bool) -> None:  # noqa: N802
        self.calls.append(("stopJ", a, asynchronous))
        self.left = 0

    def stopL(self, a: float, asynchronous: bool) -> None:  # noqa: N802
        self.calls.append(("stopL", a, asynchronous))
        self.left = 0

    def setPayload(self, mass: float, cog: list[float]) -> bool:  # noqa: N802
        self.calls.append(("setPayload", mass, cog))
        return True

    def setTcp(self, tcp: list[float]) -> bool:  # noqa: N802
        return True

    def disconnect(self) -> None:
        pass


class Receive:
    def __init__(self, host: str, frequency: float) -> None:
        self.frequency = frequency
        self.stopped = False

    def isConnected(self) -> bool:  # noqa: N802
        return True

    def isProtectiveStopped(self) -> bool:  # noqa: N802
        return self.stopped

    def isEmergencyStopped(self) -> bool:  # noqa: N802
        return False

    def disconnect(self) -> None:
        pass


@pytest.fixture
def ur(monkeypatch: pytest.MonkeyPatch) -> UrController:
    mods = {
        "rtde_control": {"RTDEControlInterface": Control},
        "rtde_receive": {"RTDEReceiveInterface": Receive},
        "rtde_io": {"RTDEIOInterface": lambda host: types.SimpleNamespace(disconnect=lambda: None)},
        "dashboard_client": {
            "DashboardClient": lambda host: types.SimpleNamespace(
                connect=lambda: None, disconnect=lambda: None
            )
        },
    }
    for name, attrs in mods.items():
        monkeypatch.setitem(sys.modules, name, types.SimpleNamespace(**attrs))
    c = UrController("left", "192.168.1.11")
    c.connect()
    return c


def follow(c: UrController) -> list[int]:
    seen = []
    while (k := c.poll()) is not None:
        seen.append(k)
    return seen


Q = [[0.1 * k, -1.0, 1.0, -1.5, -1.5, 0.0] for k in range(3)]
POSES = [[0.4, 0.01 * k, 0.02, 3.1, 0.0, 0.0] for k in range(3)]


def test_a_joint_path_goes_as_single_asynchronous_moves(ur: UrController) -> None:
    ur.start_joints(Q, 0.5, 1.0)
    assert follow(ur) and ur.poll() is None
    calls = ur._c.calls
    assert calls == [("moveJ", q, 0.5, 1.0, True) for q in Q]


def test_linear_moves_and_the_payload(ur: UrController) -> None:
    assert ur._r.frequency == 125.0
    ur.start_linear(POSES[:1], Q[:1], [0.0], 0.04, 0.5)
    follow(ur)
    ur.start_linear(POSES, Q, [0.0005, 0.0005, 0.0], 0.04, 0.5)
    follow(ur)
    ur.set_payload(0.8, (0.0, 0.0, 0.06))
    one, path, payload = ur._c.calls
    assert one == ("moveL", POSES[0], 0.04, 0.5, True)
    assert path == (
        "moveL",
        [[*p, 0.04, 0.5, r] for p, r in zip(POSES, [0.0005, 0.0005, 0.0], strict=True)],
        True,
    )
    assert payload == ("setPayload", 0.8, [0.0, 0.0, 0.06])


@pytest.mark.parametrize(
    ("kind", "stop"), [("joint", ("stopJ", 2.0, False)), ("linear", ("stopL", 2.0, True))]
)
def test_a_stop_runs_the_script_stop_that_fits_the_move(
    ur: UrController, kind: str, stop: tuple[object, ...]
) -> None:
    ur._c.ticks = 100
    if kind == "joint":
        ur.start_joints(Q, 0.5, 1.0)
    else:
        ur.start_linear(POSES, Q, [0.0] * 3, 0.04, 0.5)
    assert ur.poll() == 0
    ur.stop()
    assert ur._c.calls[-1] == stop
    assert ur.poll() is None
    # the joint path's later waypoints are not sent after the stop
    assert sum(1 for c in ur._c.calls if c[0] == "moveJ") <= 1


def test_a_protective_stop_is_raised_from_poll(ur: UrController) -> None:
    ur._c.ticks = 100
    ur.start_joints(Q, 0.5, 1.0)
    ur._r.stopped = True
    with pytest.raises(ProtectiveStop, match="left"):
        ur.poll()
