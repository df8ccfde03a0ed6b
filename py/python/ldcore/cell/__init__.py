"""Running a scheduled plan on the cell: one PC process drives both arms.

``python -m ldcore.cell run RUN_DIR --simulate`` (simulated controllers) or ``--left IP
--right IP`` (two UR5e through ``ur-rtde``, the ``ur`` extra). See :mod:`ldcore.cell.executor`.
"""

from ldcore.cell.controller import (
    Controller,
    ControllerError,
    ControllerInfo,
    Disconnected,
    ProtectiveStop,
)
from ldcore.cell.executor import ArmState, CheckFailed, Executor, Outcome, check_controllers
from ldcore.cell.sim import Faults, SimController

__all__ = [
    "ArmState",
    "CheckFailed",
    "Controller",
    "ControllerError",
    "ControllerInfo",
    "Disconnected",
    "Executor",
    "Faults",
    "Outcome",
    "ProtectiveStop",
    "SimController",
    "check_controllers",
]
