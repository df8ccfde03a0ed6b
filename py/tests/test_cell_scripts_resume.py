"""The scripts route's resume inside a part, end to end against fake controllers
(``support.fake_ur``): a real run stopped by a protective stop in the middle of a move of one
arm (the other stopped with it wherever it was), ``scripts --resume`` after the stop is
cleared: each stopped arm's recovery program (from ``ldcore.urscript_resume``) runs while the
other stands, back along its path to where its window started, never nearer the other arm
than the arm margin; then both arms run their resume parts and the parts after them to the
end, the coordinator's counts ending as an uninterrupted run's. An arm jogged off its path is
refused with one line, nothing sent. Nothing here has run on URSim or a controller."""

from __future__ import annotations

import json
import random
import re
import time
from pathlib import Path

import ldcore
import numpy as np
import pytest
from ldcore.cell import scripts as runner
from ldcore.sync import ARMS, read_run
from support.fake_ur import FakeArm, Faults, Segment, fake_pair
from test_cell_scripts import SCALE, cli_args, make_run, resume_state, start_q


@pytest.fixture(scope="module")
def resume_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return make_run(tmp_path_factory.mktemp("resume"), 40, 150)


def margin_mm() -> float:
    return float(ldcore.Cell.default().to_dict()["safety"]["arm_margin_mm"])


def motions_of(run: Path, arm: str) -> int:
    """The motion statements of ``arm``'s parts (what the fake counts its motions over)."""
    manifest = json.loads((run / "scripts" / "scripts.json").read_text())
    return sum(int(p["moves"]) for p in manifest[arm]["parts"])


def standing_q(arm: FakeArm, segments: list[Segment], t: float, q0: list[float]) -> list[float]:
    """Where ``arm`` stands at controller time ``t``: the end of its last motion of
    ``segments`` that ended by then (``q0`` before any)."""
    q = q0
    for s in segments:
        if s.t1 <= t:
            q = list(s.q1)
    return q


@pytest.mark.parametrize("seed", [11, 23])
def test_a_run_stopped_inside_a_part_resumes_there_and_ends_as_an_uninterrupted_run(
    resume_run: Path, capsys: pytest.CaptureFixture[str], seed: int
) -> None:
    run = read_run(resume_run)
    (resume_run / "sync_state.json").unlink(missing_ok=True)
    rng = random.Random(seed)
    stopped = rng.choice(ARMS)
    total = motions_of(resume_run, stopped)
    at = rng.randrange(total // 4, 3 * total // 4)
    arms, script, dash = fake_pair(scale=SCALE, seed=seed)
    try:
        for a in ARMS:
            arms[a].q = start_q(resume_run, a)
        arms[stopped].faults = Faults(protective_stop_at=at)
        assert runner.main(cli_args(resume_run, script, dash), log=lambda _m: None) == 1
        capsys.readouterr()
        time.sleep(0.5)  # the coordinator's last reports written
        saved = json.loads((resume_run / "sync_state.json").read_text())["arms"]
        inside = [a for a in ARMS if not saved[a]["ended"] and not saved[a]["finished"]]
        assert stopped in inside, saved
        # the operator clears the stop on the pendant
        arms[stopped].clear_protective_stop()
        arms[stopped].faults = Faults()
        stood = {a: list(arms[a].q) for a in ARMS}
        sent_before = {a: len(arms[a].programs) for a in ARMS}
        seg_before = {a: len(arms[a].segments) for a in ARMS}
        log: list[str] = []
        code = runner.main(cli_args(resume_run, script, dash, "--resume"), log=log.append)
        out = capsys.readouterr()
        assert code == 0, (out.err, log[-20:], {a: arms[a].popups for a in ARMS})
        state = json.loads((resume_run / "sync_state.json").read_text())
        assert state["complete"] is True, state
        assert {a: state["arms"][a]["done"] for a in ARMS} == run.windows
        for a in ARMS:
            assert arms[a].popups == [] and arms[a].compile_errors == [], a
            names = [p.name for p in arms[a].programs[sent_before[a] :]]
            part = int(saved[a]["part"])
            if a in inside:
                assert names[0] == f"{a}_recovery_{part:03}", names
                assert names[1] == f"{a}_drawing_{part:03}", names
            assert names[-1] == f"{a}_drawing_{len(run.parts[a]):03}", names
        # each recovery: the other arm stands meanwhile, and stays beyond the margin
        new = {a: arms[a].segments[seg_before[a] :] for a in ARMS}
        margin = margin_mm()
        checked = 0
        for a in inside:
            other = "right" if a == "left" else "left"
            mine = [s for s in new[a] if "_recovery_" in s.program]
            assert mine, f"{a}: no recovery motion"
            t0, t1 = mine[0].t0, mine[-1].t1
            assert not [s for s in new[other] if s.t0 < t1 and s.t1 > t0], "the other arm moved"
            for s in mine:
                q_other = standing_q(arms[other], new[other], s.t0, stood[other])
                rows = np.array(s.states(8, arms[a]))
                left, right = (rows, q_other) if a == "left" else (q_other, rows)
                d = ldcore.body_distance(left, right)
                assert float(np.min(d)) > margin, f"{a} recovery line {s.line}: {np.min(d):.1f} mm"
                checked += len(rows)
        assert checked > 0
    finally:
        for fake in arms.values():
            fake.close()


def test_an_arm_jogged_off_its_path_is_refused_with_one_line_nothing_sent(
    resume_run: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    manifest = json.loads((resume_run / "scripts" / "scripts.json").read_text())
    second = {a: manifest[a]["parts"][1] for a in ARMS}
    resume_state(
        resume_run,
        {
            "left": (1, int(second["left"]["entry"]), True),
            "right": (2, int(second["right"]["entry"]), False),
        },
    )
    arms, script, dash = fake_pair(scale=SCALE, seed=5)
    try:
        for a in ARMS:
            arms[a].q = list(second[a]["start_q"])
        arms["right"].jog([0.4, -0.3, 0.0, 0.0, 0.0, 0.0])
        code = runner.main(cli_args(resume_run, script, dash, "--resume"), log=lambda _m: None)
        err = capsys.readouterr().err.strip()
        assert code == 2, err
        assert re.fullmatch(
            r"error: the right arm was moved off its path: \d\.\d{3} rad from every point of "
            rf"part 2's path after window {second['right']['entry']} \(at most 0\.02 rad\): jog it "
            r"back onto that path, then resume again",
            err,
        ), err
        for a in ARMS:
            assert arms[a].programs == [], a
    finally:
        for fake in arms.values():
            fake.close()
