"""ldcore.cell's executor around its faults: nothing moves unless the arm stands where its
program starts; a fault of one arm stops the other's motion at once; a resume after a
protective stop brings one arm at a time back along its own verified path to the start of
its stretch — never into the other arm's reserved volume — and refuses an arm moved off its
path; the model check takes a UR5e's ``UR5`` and ``UR5e`` on PolyScope 5.6 or later only;
the payload is the Payload step's mass and centre of gravity. Simulated controllers."""

from __future__ import annotations

import json
import random
import re
from pathlib import Path

import ldcore
import numpy as np
import pytest
from ldcore.cell import (
    CheckFailed,
    Done,
    Executor,
    Faults,
    Movej,
    Movel,
    Outcome,
    Payload,
    RunPrograms,
    SimController,
    Wait,
    check_controllers,
)
from ldcore.cell.executor import STATE_FILE, Recovered
from ldcore.cell.recovery import retrace
from ldcore.sync import ARMS, Arm, other_arm
from support.scenes import astronaut_plan
from support.sim import sim_pair


@pytest.fixture(scope="module")
def sched() -> ldcore.Schedule:
    return ldcore.schedule(astronaut_plan(8, n=24, k=3, seed=1))


@pytest.fixture(scope="module")
def programs(sched: ldcore.Schedule) -> RunPrograms:
    return RunPrograms.from_dicts({side: sched.program(side) for side in ARMS})


def run(programs: RunPrograms, sims: dict[Arm, SimController], tmp: Path) -> Outcome:
    check_controllers(programs, sims)
    return Executor(programs, sims, tmp).run()


def motions(programs: RunPrograms, side: Arm) -> int:
    return sum(1 for s in programs[side].steps if isinstance(s, Movej | Movel))


def test_an_arm_away_from_its_start_is_not_moved(programs: RunPrograms, tmp_path: Path) -> None:
    sims = sim_pair(0, programs)
    sims["right"].jog([0, 0, 0.02, 0, 0, 0])
    out = run(programs, sims, tmp_path)
    assert not out.finished
    assert out.fault is not None
    assert out.fault.startswith("right: joint 3 (elbow) is +0.0200 rad from the program's start")
    assert sims["left"].log == [] and sims["right"].log == [], "an arm moved"
    # within 0.01 rad it runs
    sims = sim_pair(0, programs)
    sims["right"].jog([0, 0, 0.009, 0, 0, 0])
    (tmp_path / STATE_FILE).unlink()
    assert run(programs, sims, tmp_path).finished


def fault_time(sims: dict[Arm, SimController], side: Arm) -> float:
    """When ``side``'s faulted motion stopped (its controller's clock)."""
    (m,) = [m for m in sims[side].log if not m.completed and not m.stopped]
    return m.end_s


@pytest.mark.parametrize("seed", [31, 32, 33])
def test_a_fault_stops_the_other_arms_motion_at_once(
    programs: RunPrograms, tmp_path: Path, seed: int
) -> None:
    # a protective stop of the left arm in the middle of a motion while the right arm moves
    rng = random.Random(seed)
    for _ in range(40):
        at = rng.randrange(1, motions(programs, "left"))
        sims = sim_pair(seed, programs, left=Faults(protective_stop_at=at))
        out = run(programs, sims, tmp_path)
        (tmp_path / STATE_FILE).unlink()
        assert out.fault is not None and out.fault.startswith("protective stop: left")
        t = fault_time(sims, "left")
        moving = [m for m in sims["right"].log if m.start_s < t and not m.completed]
        if moving:
            break
    else:
        pytest.fail("the right arm never moved at the left arm's fault")
    (m,) = moving
    assert m.stopped, "the right arm's motion ran on after the left arm's fault"
    later = [m for m in sims["right"].log if m.start_s > t]
    assert later == [], "the right arm started a motion after the fault"


@pytest.mark.parametrize("seed", [41, 42, 43, 44])
def test_a_resume_goes_back_along_its_path_one_arm_at_a_time(
    sched: ldcore.Schedule, programs: RunPrograms, tmp_path: Path, seed: int
) -> None:
    rng = random.Random(seed)
    side = rng.choice(ARMS)
    for _ in range(40):
        at = rng.randrange(1, motions(programs, side))
        sims = sim_pair(seed, programs, **{side: Faults(protective_stop_at=at)})
        first = run(programs, sims, tmp_path)
        other = other_arm(side)
        t = fault_time(sims, side)
        # the other arm mid-window: stopped in the middle of a motion
        if any(m.stopped for m in sims[other].log):
            break
        (tmp_path / STATE_FILE).unlink()
    else:
        pytest.fail("the other arm was never mid-motion at the fault")
    assert first.fault is not None
    sims[side].clear_stop()
    stood = {s: list(sims[s].q) for s in ARMS}
    logged = {s: len(sims[s].log) for s in ARMS}
    second = run(programs, sims, tmp_path)
    assert second.finished, second.fault
    assert set(second.recovered) == set(ARMS), second.recovered
    # the ways back: the left's first, then the right's; while one moves the other stands
    back = {s: sims[s].log[logged[s] : logged[s] + second.recovered[s].moves] for s in ARMS}
    assert all(back[s] for s in ARMS), back
    assert back["left"][-1].end_s <= back["right"][0].start_s, "both arms moved back at once"
    assert t < back["left"][0].start_s
    # each way back runs along the program's own waypoints, backwards, to its stretch's start
    for s in ARMS:
        r = retrace(programs[s], second.recovered[s].from_step, stood[s])
        assert [m.targets for m in back[s]] == [m.q for m in r.moves]
        assert np.allclose(back[s][-1].targets[-1], r.target)
    # and never near the other arm as it stands: the stretches the arms go back along (and
    # stand in) are ones the scheduler lets run together
    spans = {s: planned_span(programs, s, second.recovered[s]) for s in ARMS}
    assert sched.conflicting_windows(spans["left"], spans["right"]) is None, spans


def planned_span(programs: RunPrograms, side: Arm, rec: Recovered) -> tuple[float, float]:
    """The planned times of the steps a resume ran again (its stretch)."""
    times = []
    for s in programs[side].steps[rec.resume_step : rec.from_step + 1]:
        times += [s.t0_s, s.t1_s] if isinstance(s, Movej | Movel) else []
        times += [s.t_s] if isinstance(s, Done | Wait) else []
    return min(times), max(times)


def test_an_arm_moved_off_its_path_is_not_resumed(programs: RunPrograms, tmp_path: Path) -> None:
    at = motions(programs, "left") // 2
    sims = sim_pair(51, programs, left=Faults(protective_stop_at=at))
    run(programs, sims, tmp_path)
    sims["left"].clear_stop()
    sims["left"].jog([0.05, 0, 0, 0, 0, 0])  # an operator moved it after the stop
    logged = {s: len(sims[s].log) for s in ARMS}
    out = run(programs, sims, tmp_path)
    assert out.fault is not None
    assert re.fullmatch(
        r"left: the arm is 0\.0\d+ rad from its path in step \d+ \(joint 1 \(base\) is \+0\.0\d+ "
        r"rad from the nearest waypoint\): it was moved off the path; jog it back onto it",
        out.fault,
    ), out.fault
    assert {s: len(sims[s].log) for s in ARMS} == logged, "an arm moved"
    saved = json.loads((tmp_path / STATE_FILE).read_text())
    assert saved["finished"] is False


@pytest.mark.parametrize(
    ("model", "firmware", "problem"),
    [
        ("UR5", "5.15.0.0", None),
        ("UR5e", "5.11.1.108318", None),
        ("UR5", "5.6.0.0", None),
        ("UR3", "5.15.0.0", "robot model 'UR3', the plan is for a UR5e (UR5 or UR5e)"),
        ("UR5", "3.15.1.106171", "PolyScope '3.15.1.106171': a UR5e runs PolyScope 5.6 or later"),
        ("UR5", "5.5.1.0", "PolyScope '5.5.1.0': a UR5e runs PolyScope 5.6 or later"),
    ],
)
def test_the_model_check_takes_a_ur5e_as_ur5_or_ur5e(
    programs: RunPrograms, model: str, firmware: str, problem: str | None
) -> None:
    sims = sim_pair(0, programs)
    sims["left"].model, sims["left"].firmware = model, firmware
    if problem is None:
        assert check_controllers(programs, sims)["left"].model == model
    else:
        with pytest.raises(
            CheckFailed, match=f"^left: {problem}".replace("(", r"\(").replace(")", r"\)")
        ):
            check_controllers(programs, sims)


def test_the_payload_is_the_payload_steps_mass_and_centre_of_gravity(
    programs: RunPrograms, tmp_path: Path
) -> None:
    sims = sim_pair(0, programs)
    check_controllers(programs, sims)
    first = programs["left"].first_payload()
    assert sims["left"].payload == (first.mass_kg, first.cog_m)
    assert first.cog_m != (0.0, 0.0, 0.0), "a centre of gravity at the flange"
    Executor(programs, sims, tmp_path).run()
    last = [s for s in programs["right"].steps if isinstance(s, Payload)][-1]
    assert sims["right"].payload == (last.mass_kg, last.cog_m)


def test_an_arm_stopped_at_a_sync_step_or_finished_goes_on_where_it_stands(
    programs: RunPrograms,
) -> None:
    prog = programs["left"]
    sync = next(k for k, s in enumerate(prog.steps) if isinstance(s, Wait) and k > 5)
    before = [s for s in prog.steps[:sync] if isinstance(s, Movej | Movel)][-1].q[-1]
    r = retrace(prog, sync, before)
    assert (r.moves, r.resume_step) == ((), sync)
    end = [s for s in prog.steps if isinstance(s, Movej | Movel)][-1].q[-1]
    r = retrace(prog, len(prog.steps), end)
    assert (r.moves, r.resume_step) == ((), len(prog.steps))
    with pytest.raises(ValueError, match="it was moved; jog it back there"):
        retrace(prog, sync, [before[0] + 0.05, *before[1:]])
    # in the middle of a motion: back to the start of its stretch
    move = next(k for k in range(sync + 1, len(prog.steps)) if isinstance(prog.steps[k], Movel))
    step = prog.steps[move]
    assert isinstance(step, Movel)
    r = retrace(prog, move, step.q[0])
    assert r.moves and r.resume_step < move
