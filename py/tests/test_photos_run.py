"""Real photos through the whole robot route: ``ld-cli plan PHOTO`` (2000 strokes, k = 4, the
classic segmentation so that the plan does not depend on a model) and then ``ld-cli run``,
which schedules both arms, verifies them every 10 ms, writes the controller programs and
checks them with the model of what a controller executes. A run refused by any of those checks
fails here with the one line it printed. The photos are scikit-image's, as a user's would be:
on coffee and the Hubble deep field the written programs once held blends that overlap their
neighbours' (a controller skips such a move)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from support.cli import run_cli


@pytest.mark.parametrize("photo", ["coffee", "hubble_deep_field"])
def test_a_photo_plans_and_runs_on_the_default_cell(photo: str, tmp_path: Path) -> None:
    from PIL import Image
    from skimage import data

    path = tmp_path / f"{photo}.png"
    Image.fromarray(getattr(data, photo)()).save(path)
    env = dict(os.environ, LD_PYTHON=sys.executable)
    plan = tmp_path / "plan"
    r = run_cli(
        "plan", str(path), "-n", "2000", "-k", "4", "--seg", "classic", "--no-gif",
        "-o", str(plan), env=env,
    )  # fmt: skip
    assert r.returncode == 0, r.stderr
    run = tmp_path / "run"
    r = run_cli("run", str(plan / "plan.mcap"), "-o", str(run), "--json", env=env)
    assert r.returncode == 0, r.stderr.strip().splitlines()[-1:]
    summary = json.loads(r.stdout)
    assert summary["arms"] == "both"
    assert summary["min_separation"]["distance_mm"] >= summary["arm_margin_mm"]
    # both arms' programs were written and checked (the check's figures are in the summary)
    assert (run / "scripts" / "scripts.json").is_file()
    assert (run / "executor" / "programs.json").is_file()
    assert summary["makespan_ratio"] < 0.75, "the second arm saves time"
