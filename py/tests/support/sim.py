"""Both simulated controllers (``ldcore.cell.sim``) as the executor's tests use them."""

from __future__ import annotations

from ldcore.cell import Faults, RunPrograms, SimController
from ldcore.sync import ARMS, Arm

SCALE = 400.0
"""Simulated seconds per real second."""


def sim_pair(seed: int, programs: RunPrograms, **faults: Faults) -> dict[Arm, SimController]:
    """Both simulated arms, standing where the programs start, ``faults`` per arm."""
    return {
        side: SimController(
            side,
            time_scale=SCALE,
            seed=seed * 2 + i,
            faults=faults.get(side, Faults()),
            q=list(programs[side].start_q),
        )
        for i, side in enumerate(ARMS)
    }
