"""``ldcore.body_distance``: the closest distance between the two arms' bodies at two joint
states (ld-sched's shapes, as the verification measures them) — an overlap when both arms are
at one place, one value per row for (N, 6) joints, the binding's errors for bad input — and,
with it, the executor's recovery after a stop: the way back along the arm's own verified path
(``ldcore.cell.recovery.retrace``) of a run ``ld-cli run`` wrote stays farther than the cell's
arm margin from the other arm wherever that arm stands meanwhile."""

from __future__ import annotations

import math
from collections.abc import Sequence

import ldcore
import numpy as np
import pytest
from ldcore.cell import Movej, Movel, RunPrograms, load_run
from ldcore.cell.program import ArmProgram
from ldcore.cell.recovery import retrace, stretch_start
from ldcore.sync import ARMS, Arm, other_arm
from support.cli import run_cli_ok
from support.scenes import astronaut_plan

STEP_RAD = 0.005
"""Largest joint change between two samples of a recovery's path."""
STOOD_STEP_RAD = 0.02
"""Largest joint change between two places the other arm may stand at."""


@pytest.fixture(scope="module")
def programs(tmp_path_factory: pytest.TempPathFactory) -> RunPrograms:
    """The executor's programs of a small run ``ld-cli run`` wrote on the default cell."""
    tmp = tmp_path_factory.mktemp("recovery")
    astronaut_plan(8, n=24, k=3, seed=1).to_mcap(tmp / "plan.mcap")
    run_cli_ok("run", str(tmp / "plan.mcap"), "-o", str(tmp / "run"), "--no-single-arm")
    return load_run(tmp / "run")


def margin_mm() -> float:
    return float(ldcore.Cell.default().to_dict()["safety"]["arm_margin_mm"])


def sampled(points: Sequence[Sequence[float]], step_rad: float = STEP_RAD) -> np.ndarray:
    """The joint-space polyline through ``points``, every ``step_rad`` or finer."""
    pts = np.asarray(points, dtype=float)
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step_rad))
        out.append(a + (b - a) * (np.arange(1, n + 1)[:, None] / n))
    return np.concatenate(out)


def before(prog: ArmProgram, step: int) -> tuple[float, ...]:
    """Where the arm stands before step ``step``."""
    for s in reversed(prog.steps[:step]):
        if isinstance(s, Movej | Movel):
            return s.q[-1]
    return prog.start_q


def standing(prog: ArmProgram, t0_s: float, t1_s: float) -> np.ndarray:
    """Every state the arm passes between ``t0_s`` and ``t1_s`` (its motions then, sampled),
    and where it stands at ``t0_s`` if no motion of it runs then: where it can be stopped
    while the other arm is in a motion of that time."""
    rows = [before(prog, 0)]
    for k, s in enumerate(prog.steps):
        if not isinstance(s, Movej | Movel):
            continue
        if s.t1_s <= t0_s:
            rows = [s.q[-1]]
        elif s.t0_s < t1_s:
            rows += list(sampled([before(prog, k), *s.q], STOOD_STEP_RAD))
    return np.asarray(rows)


def recoveries(prog: ArmProgram) -> list[tuple[int, np.ndarray]]:
    """For each motion step: the arm stopped halfway along its middle path piece, and the
    retrace from there sampled (stop point first): ``(step, path)``."""
    out = []
    for k, s in enumerate(prog.steps):
        if not isinstance(s, Movej | Movel):
            continue
        pieces = [before(prog, k), *s.q]
        j = max(1, len(pieces) // 2)
        stop = 0.5 * (np.asarray(pieces[j - 1]) + np.asarray(pieces[j]))
        back = retrace(prog, k, stop)
        path = sampled([stop, *(q for m in back.moves for q in m.q)])
        assert np.allclose(path[-1], back.target), f"step {k}: the retrace ends off its target"
        out.append((k, path))
    return out


def test_two_arms_at_one_place_overlap() -> None:
    cell = ldcore.Cell.default().to_dict()
    left, right = cell["arms"]["left"], cell["arms"]["right"]
    # the default cell's bases face each other across x = 0: the same joints put both
    # flanges at one point when the flange is halfway to the other base
    assert left["base_rpy_rad"] == [0.0, 0.0, 0.0]
    assert right["base_rpy_rad"] == [0.0, 0.0, math.pi]
    half_m = 0.5 * (right["base_origin_m"][0] - left["base_origin_m"][0])
    pose = np.array([[1, 0, 0, half_m], [0, -1, 0, 0], [0, 0, -1, 0.3], [0, 0, 0, 1.0]])
    q = ldcore.ur5e.ik(pose)[0]
    d = ldcore.body_distance(q, q)
    assert isinstance(d, float)
    # the pens lie in one another: at least both radii deep
    assert d <= -2 * cell["pen"]["radius_mm"], d
    # moved apart along the joints, they part
    apart = q + np.array([0.6, 0, 0, 0, 0, 0])
    assert ldcore.body_distance(apart, q - np.array([0.6, 0, 0, 0, 0, 0])) > 0.0


def test_rows_are_measured_one_by_one_and_bad_input_is_refused(programs: RunPrograms) -> None:
    lq = np.asarray(before(programs["left"], 0))
    # the right arm at its start, turned further and further about its base
    turn = np.linspace(0.0, 0.6, 7)[:, None] * np.array([1.0, 0, 0, 0, 0, 0])
    rows = np.asarray(before(programs["right"], 0)) + turn
    many = ldcore.body_distance(lq, rows, ldcore.Cell.default())
    assert isinstance(many, np.ndarray) and many.shape == (len(rows),)
    assert list(many) == [ldcore.body_distance(lq, r) for r in rows]
    assert list(ldcore.body_distance(np.tile(lq, (len(rows), 1)), rows)) == list(many)
    with pytest.raises(ldcore.KinematicsInputError, match=r"left_q must have shape \(6,\)"):
        ldcore.body_distance(lq[:5], rows[0])
    with pytest.raises(ldcore.KinematicsInputError, match=r"non-finite right_q\[2\]"):
        bad = rows.copy()
        bad[2, 1] = np.nan
        ldcore.body_distance(lq, bad)
    with pytest.raises(ldcore.KinematicsInputError, match="left_q has 2 rows, right_q 7"):
        ldcore.body_distance(rows[:2], rows)


@pytest.mark.parametrize("side", ARMS)
def test_a_recovery_stays_clear_of_the_other_arm(programs: RunPrograms, side: Arm) -> None:
    # each arm recovers while the other stands: where it was stopped (any state of its
    # motions in the same time) or at the start of its own stretch (it recovered first)
    prog, other = programs[side], programs[other_arm(side)]
    margin = margin_mm()
    checked = 0
    for k, path in recoveries(prog):
        s = prog.steps[k]
        assert isinstance(s, Movej | Movel)
        stood = standing(other, s.t0_s, s.t1_s)
        starts = {
            stretch_start(other, j)
            for j, o in enumerate(other.steps)
            if isinstance(o, Movej | Movel) and o.t0_s < s.t1_s and o.t1_s > s.t0_s
        }
        at_starts = np.reshape([before(other, j + 1) for j in starts], (-1, 6))
        stood = np.concatenate([stood, at_starts])
        # every sample of the way back against every place the other arm may stand at
        here, there = np.repeat(path, len(stood), axis=0), np.tile(stood, (len(path), 1))
        pair = (here, there) if side == "left" else (there, here)
        d = float(np.min(ldcore.body_distance(*pair)))
        assert d > margin, f"{side} step {k}: {d:.1f} mm from the other arm"
        checked += 1
    assert checked >= 10, f"only {checked} recoveries"
