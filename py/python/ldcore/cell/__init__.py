"""Running a scheduled plan on the cell: one PC process drives both arms.

``python -m ldcore.cell run RUN_DIR --simulate`` (simulated controllers) or ``--left IP
--right IP`` (two UR5e through ``ur-rtde``, the ``ur`` extra) runs the programs ``ld-cli run``
wrote into the run folder, as they are. See :mod:`ldcore.cell.executor` (its resume:
:mod:`ldcore.cell.recovery`); the typed program steps are in :mod:`ldcore.cell.program`, the
errors in :mod:`ldcore.errors`. ``python -m ldcore.cell scripts`` runs the URScript parts
instead (:mod:`ldcore.cell.scripts`).
"""

from ldcore.cell.controller import Controller, ControllerInfo, Sample
from ldcore.cell.executor import (
    ArmState,
    ControllerCheck,
    Executor,
    Outcome,
    Recorder,
    Recovered,
    check_controllers,
)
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
    load_run,
)
from ldcore.cell.sim import Faults, SimController
from ldcore.errors import (
    CheckFailed,
    ControllerError,
    Disconnected,
    ProtectiveStop,
    RunFolderError,
    RunnerError,
)

__all__ = [
    "ArmProgram",
    "ArmState",
    "CheckFailed",
    "Controller",
    "ControllerCheck",
    "ControllerError",
    "ControllerInfo",
    "Disconnected",
    "Done",
    "Executor",
    "Faults",
    "Grip",
    "Movej",
    "Movel",
    "Outcome",
    "Payload",
    "ProtectiveStop",
    "Recorder",
    "Recovered",
    "RunFolderError",
    "RunPrograms",
    "RunnerError",
    "Sample",
    "SimController",
    "Step",
    "Wait",
    "check_controllers",
    "load_run",
]
