"""ldcore.cell: the executor drives two simulated controllers through both arms' programs at
random speeds, never has two conflicting windows (ones the scheduler would not have let
overlap) under way together, resumes after a protective stop, a lost
connection and a killed executor with every stroke drawn exactly once, and refuses a
controller whose forward kinematics disagrees with ours."""

from __future__ import annotations

import dataclasses
import json
import random
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

import ldcore
import pytest
from ldcore.cell import (
    CheckFailed,
    Executor,
    Faults,
    Movej,
    Movel,
    Outcome,
    RunPrograms,
    SimController,
    Step,
    Wait,
    check_controllers,
)
from ldcore.cell.executor import STATE_FILE
from ldcore.sync import ARMS, Arm
from support.cli import run_cli_ok
from support.scenes import astronaut_plan
from support.sim import sim_pair


@pytest.fixture(scope="module")
def plan() -> ldcore.Plan:
    return astronaut_plan(8, n=24, k=3, seed=1)


@pytest.fixture(scope="module")
def sched(plan: ldcore.Plan) -> ldcore.Schedule:
    return ldcore.schedule(plan)


@pytest.fixture(scope="module")
def programs(sched: ldcore.Schedule) -> RunPrograms:
    return RunPrograms.from_dicts({side: sched.program(side) for side in ARMS})


class KilledExecutor(Executor):
    """An executor killed (as its process could be) once both arms together have finished
    ``after`` steps: it halts, and both arms stop after their current step."""

    def __init__(self, *args: Any, after: int, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.after = after
        self.finished_steps = 0
        self.count_lock = threading.Lock()

    def step_finished(self, side: Arm, step: Step) -> None:
        super().step_finished(side, step)
        with self.count_lock:
            self.finished_steps += 1
            killed = self.finished_steps >= self.after
        if killed:
            self.halt("executor killed (test)")


def draws(programs: RunPrograms, sims: dict[Arm, SimController]) -> dict[Arm, list[int]]:
    """Per arm, per step: how often the controller completed that pen-down move (0 for every
    other step), from the controllers' logs."""
    counts: dict[Arm, list[int]] = {}
    for side in ARMS:
        done = [m.poses for m in sims[side].log if m.completed and m.kind == "movel"]
        counts[side] = [
            done.count(s.poses) if isinstance(s, Movel) and s.phase == "draw" else 0
            for s in programs[side].steps
        ]
    return counts


def drawn_once(
    programs: RunPrograms, counts: dict[Arm, list[int]], again: dict[Arm, range] | None = None
) -> list[str]:
    """What is wrong with the drawing: a stroke's pen-down move not drawn, or drawn again
    outside ``again`` (per arm, the steps a resume runs again: its stretch)."""
    bad = []
    strokes = set()
    for side in ARMS:
        for k, s in enumerate(programs[side].steps):
            if not (isinstance(s, Movel) and s.phase == "draw"):
                continue
            strokes.add(s.stroke)
            n = counts[side][k]
            twice_ok = again is not None and k in again.get(side, range(0))
            if n == 0 or (n > 1 and not (twice_ok and n == 2)):
                bad.append(f"{side} step {k} (stroke {s.stroke}) drawn {n} times")
    if strokes != set(range(24)):
        bad.append(f"strokes {sorted(set(range(24)) - strokes)} never drawn")
    return bad


def again(out: Outcome) -> dict[Arm, range]:
    """The steps a resume ran again: from the sync step it went on from to the one it had
    stopped in."""
    return {side: range(r.resume_step, r.from_step + 1) for side, r in out.recovered.items()}


def run(
    programs: RunPrograms, sims: dict[Arm, SimController], tmp: Path, kill_after: int = 0
) -> Outcome:
    check_controllers(programs, sims)
    if kill_after:
        return KilledExecutor(programs, sims, tmp, after=kill_after).run()
    return Executor(programs, sims, tmp).run()


def overlaps(out: Outcome, sched: ldcore.Schedule) -> list[str]:
    """Stretches of the two arms between sync steps that ran together in real time and hold
    two windows that may not be under way together (zones not clear at the schedule's
    clearance, or a shared stroke beside a motion)."""
    bad = []
    for pl0, pl1, r0, r1 in out.groups["left"]:
        for pr0, pr1, s0, s1 in out.groups["right"]:
            real = r0 < s1 - 1e-3 and s0 < r1 - 1e-3
            hit = sched.conflicting_windows((pl0, pl1), (pr0, pr1)) if real else None
            if hit is not None:
                bad.append(
                    f"left {pl0:.2f}-{pl1:.2f} s with right {pr0:.2f}-{pr1:.2f} s: "
                    f"windows {hit[0]} and {hit[1]}"
                )
    return bad


def test_programs_draw_every_stroke_once(plan: ldcore.Plan, programs: RunPrograms) -> None:
    # each stroke's pen-down moves come one after the other, on one arm
    runs = []
    for side in ARMS:
        last = None
        for s in programs[side].steps:
            if isinstance(s, Movel) and s.phase == "draw" and s.stroke != last:
                runs.append(s.stroke)
                last = s.stroke
    assert sorted(runs) == list(range(len(plan)))
    for side in ARMS:
        kinds = {type(s).__name__ for s in programs[side].steps}
        assert {"Movej", "Movel", "Grip", "Payload"} <= kinds
    # the two arms wait on each other somewhere, or this plan tests nothing
    assert any(isinstance(s, Wait) for side in ARMS for s in programs[side].steps)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_speeds_never_run_conflicting_windows_together(
    sched: ldcore.Schedule, programs: RunPrograms, tmp_path: Path, seed: int
) -> None:
    slow = {"left": Faults(slow=3.0)} if seed == 3 else {}
    sims = sim_pair(seed, programs, **slow)
    out = run(programs, sims, tmp_path)
    assert out.finished, out.fault
    assert overlaps(out, sched) == []
    assert drawn_once(programs, draws(programs, sims)) == []
    state = json.loads((tmp_path / STATE_FILE).read_text())
    assert state["finished"] is True


def test_without_the_waits_the_arms_run_together(
    sched: ldcore.Schedule, programs: RunPrograms, tmp_path: Path
) -> None:
    # the check above can fail: drop the waits and a slow left arm is overtaken
    left, right = (
        dataclasses.replace(p, steps=tuple(s for s in p.steps if not isinstance(s, Wait)))
        for p in (programs.left, programs.right)
    )
    free = RunPrograms(left, right, digest="without waits")
    out = run(free, sim_pair(5, programs, left=Faults(slow=3.0)), tmp_path)
    assert out.finished
    assert overlaps(out, sched) != []


@pytest.mark.parametrize("seed", [11, 12, 13, 14])
def test_protective_stop_then_resume_draws_every_stroke_once(
    sched: ldcore.Schedule, programs: RunPrograms, tmp_path: Path, seed: int
) -> None:
    rng = random.Random(seed)
    side = rng.choice(ARMS)
    motions = sum(1 for s in programs[side].steps if isinstance(s, Movej | Movel))
    at = rng.randrange(1, motions)
    kind = "disconnect_at" if seed == 14 else "protective_stop_at"
    sims = sim_pair(seed, programs, **{side: Faults(**{kind: at})})
    first = run(programs, sims, tmp_path)
    assert not first.finished
    assert first.fault is not None
    assert side in first.fault
    assert not json.loads((tmp_path / STATE_FILE).read_text())["finished"]
    # the operator clears the stop; the same command again resumes from the state file
    sims[side].clear_stop()
    second = run(programs, sims, tmp_path)
    assert second.finished, second.fault
    assert overlaps(second, sched) == []
    assert drawn_once(programs, draws(programs, sims), again(second)) == []


def test_killed_executor_resumes_from_its_state_file(programs: RunPrograms, tmp_path: Path) -> None:
    sims = sim_pair(21, programs)
    total = sum(len(programs[side].steps) for side in ARMS)
    first = run(programs, sims, tmp_path, kill_after=total // 2)
    assert not first.finished
    saved = json.loads((tmp_path / STATE_FILE).read_text())
    assert 0 < saved["arms"]["left"]["step"] + saved["arms"]["right"]["step"] < total
    # a new executor (a new process in real life) reads the state and goes on
    second = run(programs, sims, tmp_path)
    assert second.finished, second.fault
    assert drawn_once(programs, draws(programs, sims), again(second)) == []


def test_state_of_another_plan_is_refused(programs: RunPrograms, tmp_path: Path) -> None:
    (tmp_path / STATE_FILE).write_text(json.dumps({"program_hash": "x", "arms": {}}))
    with pytest.raises(CheckFailed, match="another plan"):
        Executor(programs, sim_pair(0, programs), tmp_path)


def test_check_refuses_a_controller_whose_kinematics_differ(programs: RunPrograms) -> None:
    sims = sim_pair(0, programs)
    report = check_controllers(programs, sims)
    assert report["left"].fk_difference_mm < 0.01  # nominal DH agrees with our model
    sims["right"].calibration_offset_m = (0.0, 0.0012, 0.0)
    with pytest.raises(CheckFailed, match=r"right: .* 1\.20 mm apart"):
        check_controllers(programs, sims)


def test_cli_simulate_draws_a_run_folder(plan: ldcore.Plan, tmp_path: Path) -> None:
    plan.to_mcap(tmp_path / "plan.mcap")
    folder = tmp_path / "run"
    run_cli_ok("run", str(tmp_path / "plan.mcap"), "-o", str(folder), "--run-id", "ab" * 16)
    cmd = [sys.executable, "-m", "ldcore.cell", "run", str(folder), "--simulate"]
    res = subprocess.run([*cmd, "--time-scale", "400", "--json"], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["finished"] is True and summary["run_id"] == "ab" * 16
    assert summary["state"]["left"]["step"] == summary["steps"]["left"]
    bad = subprocess.run(cmd[:-1], capture_output=True, text=True)
    assert bad.returncode == 2
    assert "--simulate" in bad.stderr
