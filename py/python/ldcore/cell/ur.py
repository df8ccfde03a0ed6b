"""A UR controller through ``ur-rtde`` 1.6.5 (the ``ur`` extra: ``pip install './py[ur]'``).

Not tested here: no controller or URSim was available where this was written; every call is
the one ur_rtde 1.6.5's Python binding (``src/rtde_python_bindings.cpp``) defines, with the
arguments it takes. It needs PolyScope 5.6 or later in remote control, the network reaching
the controller; ``RTDEControlInterface`` uploads ur_rtde's resident control script, which
receives the moves. The gripper is tool digital output 0, as the URScript export uses.

Motions are asynchronous (``asynchronous=True``) and followed with
``getAsyncOperationProgressEx()``: a joint move goes as single ``moveJ(q, speed,
acceleration, True)`` commands, one waypoint after the other (the executor's joint paths stop
at every waypoint anyway), because ur_rtde sends a path move (``moveJ(path)``/``moveL(path)``)
by stopping its control script and uploading it again with the path in it
(``rtde_control_interface.cpp`` ``moveJ(path)``: ``stopScript(); … sendScript()``), several
hundred ms of standstill; a linear move of one pose is ``moveL(pose, …, True)``, of several
(blended) poses ``moveL(path, True)`` — that upload remains for blended pen-down paths.

Stopping: in ur_rtde 1.6.5's control script both stop commands run ``exec_stopl_stopj``,
which ignores which one was asked for (``scripts/rtde_control.script:197-236``): a
synchronous stop runs ``stopj`` while the script's ``stop_type`` is 0 (as it is until the
first asynchronous stop), an asynchronous stop always sets it to 1 and runs ``stopl``. So a
joint move is stopped with ``stopJ(a, False)`` (``stopj``) and a linear move with
``stopL(a, True)`` (``stopl``): correct for the first stop of a connection, which is the only
one a run makes (a fault ends it; a resume connects afresh, uploading the script again).
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

from ldcore.cell.controller import ControllerInfo, Pose, Sample
from ldcore.errors import ControllerError, Disconnected, ProtectiveStop
from ldcore.sync import Arm

GRIPPER_OUTPUT = 0
RECEIVE_HZ = 125.0
"""RTDE receive frequency (Hz): the flight recorder's rate (CB3's maximum, e-Series allows
500; UR Client Library ``rtde_client.h`` ``CB3_MAX_FREQUENCY``)."""
STOP_JOINT_RAD_S2 = 2.0
"""``stopJ`` deceleration (ur_rtde's default)."""
STOP_LINEAR_M_S2 = 2.0
"""``stopL`` deceleration."""
START_TIMEOUT_S = 5.0
"""How long an asynchronous move may take to show up in the progress register."""

# RTDE's robot_mode, safety_mode and runtime_state numbers (UR Client Library
# include/ur_client_library/ur/datatypes.h, rtde/data_package.h)
ROBOT_MODES = {
    -1: "NO_CONTROLLER", 0: "DISCONNECTED", 1: "CONFIRM_SAFETY", 2: "BOOTING", 3: "POWER_OFF",
    4: "POWER_ON", 5: "IDLE", 6: "BACKDRIVE", 7: "RUNNING", 8: "UPDATING_FIRMWARE",
}  # fmt: skip
SAFETY_MODES = {
    1: "NORMAL", 2: "REDUCED", 3: "PROTECTIVE_STOP", 4: "RECOVERY", 5: "SAFEGUARD_STOP",
    6: "SYSTEM_EMERGENCY_STOP", 7: "ROBOT_EMERGENCY_STOP", 8: "VIOLATION", 9: "FAULT",
    10: "VALIDATE_JOINT_ID", 11: "UNDEFINED", 12: "AUTOMATIC_MODE_SAFEGUARD_STOP",
    13: "SYSTEM_THREE_POSITION_ENABLING_STOP",
}  # fmt: skip
RUNTIME_STATES = {
    0: "STOPPING", 1: "STOPPED", 2: "PLAYING", 3: "PAUSING", 4: "PAUSED", 5: "RESUMING",
}  # fmt: skip


class UrController:
    """One arm at ``host``, through ``rtde_control`` / ``rtde_receive`` / ``rtde_io`` /
    ``dashboard_client``. One thread drives it; ``samples`` (the receive interface only) may
    be called from another."""

    def __init__(self, side: Arm, host: str) -> None:
        self.side = side
        self.host = host
        self._c: Any = None
        self._r: Any = None
        self._io: Any = None
        self._dash: Any = None
        self._payload = 0.0
        self._tcp: tuple[float, ...] = (0.0,) * 6
        self._pending: list[list[float]] = []
        self._joint_move = True
        self._op: int | None = None
        self._started = 0.0
        self._waypoint = 0
        self._last_stamp: float | None = None
        self._async_stopped = False

    def connect(self) -> None:
        try:
            import dashboard_client  # type: ignore[import-not-found]
            import rtde_control  # type: ignore[import-not-found]
            import rtde_io  # type: ignore[import-not-found]
            import rtde_receive  # type: ignore[import-not-found]
        except ImportError as e:
            raise ControllerError(
                "the real-cell controller needs ur-rtde: pip install './py[ur]'"
            ) from e
        try:
            self._r = rtde_receive.RTDEReceiveInterface(self.host, RECEIVE_HZ)
            self._c = rtde_control.RTDEControlInterface(self.host)
            self._io = rtde_io.RTDEIOInterface(self.host)
            self._dash = dashboard_client.DashboardClient(self.host)
            self._dash.connect()
        except RuntimeError as e:
            raise Disconnected(f"{self.side} ({self.host}): {e}") from e

    def _faults(self, what: str) -> None:
        if self._r is None or not self._r.isConnected():
            raise Disconnected(f"{self.side} ({self.host}): connection lost during {what}")
        if self._r.isProtectiveStopped() or self._r.isEmergencyStopped():
            raise ProtectiveStop(f"{self.side} ({self.host}): stopped during {what}")

    def _ok(self, done: bool, what: str) -> None:
        self._faults(what)
        if not done:
            raise ControllerError(f"{self.side} ({self.host}): {what} refused")

    def info(self) -> ControllerInfo:
        # get robot model: the raw reply (dashboard_client.cpp getRobotModel); polyscopeVersion:
        # the a.b.c.d of PolyscopeVersion's reply
        model = str(self._dash.getRobotModel()).strip()
        firmware = str(self._dash.polyscopeVersion()).strip()
        return ControllerInfo(model, firmware, self._tcp, self._payload)

    def set_tcp(self, tcp: Pose) -> None:
        self._tcp = tuple(float(x) for x in tcp)
        self._ok(self._c.setTcp(list(self._tcp)), "setTcp")

    def set_payload(self, mass_kg: float, cog_m: Sequence[float]) -> None:
        # setPayload(mass, cog): both arguments required by the binding
        self._payload = float(mass_kg)
        self._ok(self._c.setPayload(self._payload, [float(x) for x in cog_m]), "setPayload")

    def forward_kinematics(self, q: Sequence[float]) -> list[float]:
        return list(self._c.getForwardKinematics(list(q), list(self._tcp)))

    def actual_q(self) -> list[float]:
        return list(self._r.getActualQ())

    def _op_id(self) -> int:
        return int(self._c.getAsyncOperationProgressEx().operationId())

    def _start(self, call: str, *args: Any) -> None:
        self._op = self._op_id()
        self._started = time.monotonic()
        self._ok(getattr(self._c, call)(*args), call)

    def start_joints(
        self, path: Sequence[Sequence[float]], speed_rad_s: float, accel_rad_s2: float
    ) -> None:
        rows = [list(map(float, q)) for q in path]
        self._pending = [[*q, speed_rad_s, accel_rad_s2] for q in rows[1:]]
        self._joint_move, self._waypoint = True, 0
        self._start("moveJ", rows[0], speed_rad_s, accel_rad_s2, True)

    def start_linear(
        self,
        poses: Sequence[Pose],
        q: Sequence[Sequence[float]],
        blends_m: Sequence[float],
        speed_m_s: float,
        accel_m_s2: float,
    ) -> None:
        self._pending, self._joint_move, self._waypoint = [], False, 0
        if len(poses) == 1:
            self._start("moveL", list(map(float, poses[0])), speed_m_s, accel_m_s2, True)
            return
        # path rows [x, y, z, rx, ry, rz, speed, acceleration, blend], the order
        # buildPathScriptCode reads them in
        rows = [
            [*map(float, p), speed_m_s, accel_m_s2, float(r)]
            for p, r in zip(poses, blends_m, strict=True)
        ]
        self._start("moveL", rows, True)

    def poll(self) -> int | None:
        self._faults("a move")
        if self._op is None:
            return None
        st = self._c.getAsyncOperationProgressEx()
        if int(st.operationId()) == self._op:  # not started yet
            if time.monotonic() - self._started > START_TIMEOUT_S:
                raise ControllerError(f"{self.side} ({self.host}): a move did not start")
            return self._waypoint
        if st.isAsyncOperationRunning():
            return self._waypoint if self._joint_move else int(st.progress())
        if self._pending:
            q = self._pending.pop(0)
            self._waypoint += 1
            self._start("moveJ", q[:6], q[6], q[7], True)
            return self._waypoint
        self._op = None
        return None

    def stop(self) -> None:
        if self._op is None:
            return
        self._pending = []
        if self._joint_move and not self._async_stopped:
            self._c.stopJ(STOP_JOINT_RAD_S2, False)
        else:
            self._c.stopL(STOP_LINEAR_M_S2, True)
            self._async_stopped = True
        self._op = None

    def grip(self, close: bool, wait_s: float) -> None:
        self._ok(self._io.setToolDigitalOut(GRIPPER_OUTPUT, close), "gripper")
        time.sleep(wait_s)

    def samples(self) -> list[Sample]:
        r = self._r
        stamp = float(r.getTimestamp())
        if stamp == self._last_stamp:
            return []
        self._last_stamp = stamp
        return [
            Sample(
                time.monotonic(),
                tuple(r.getActualQ()),
                tuple(r.getActualQd()),
                tuple(r.getActualTCPPose()),
                ROBOT_MODES.get(int(r.getRobotMode()), str(r.getRobotMode())),
                SAFETY_MODES.get(int(r.getSafetyMode()), str(r.getSafetyMode())),
                RUNTIME_STATES.get(int(r.getRuntimeState()), str(r.getRuntimeState())),
            )
        ]

    def now_s(self) -> float:
        return time.monotonic()

    def close(self) -> None:
        for x in (self._c, self._r, self._io):
            if x is not None:
                x.disconnect()
        if self._dash is not None:
            self._dash.disconnect()
