"""The face onset with the real detector through the real ``ld-cli``: the astronaut's face
is the photo's face and the onset follows the detections, a photo without a face says so, and
a missing model is "no detector"."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest
from PIL import Image
from support.cli import run_cli

REPO = Path(__file__).resolve().parents[2]


def _env(**extra: str) -> dict[str, str]:
    path = os.pathsep.join([str(REPO / "py/perception/src"), os.environ.get("PYTHONPATH", "")])
    return dict(os.environ, LD_PYTHON=sys.executable, PYTHONPATH=path, **extra)


@pytest.fixture(scope="module")
def planned(tmp_path_factory: pytest.TempPathFactory, astronaut, coffee) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("face-eval")
    out = {}
    for name, rgb in (("astronaut", astronaut), ("coffee", coffee)):
        Image.fromarray(rgb).save(root / f"{name}.png")
        r = run_cli(
            "plan", str(root / f"{name}.png"), "--seg", "classic", "--depth", "classic",
            "-n", "600", "-k", "8", "--no-gif", "-o", str(root / name), env=_env(),
        )  # fmt: skip
        assert r.returncode == 0, r.stderr
        out[name] = root / name
    return out


def _eval(folder: Path, env: dict[str, str]) -> dict:
    r = run_cli(
        "eval", str(folder / "plan.mcap"), "--scene", str(folder / "scene.npz"), "--json", env=env
    )
    assert r.returncode == 0, r.stderr
    return json.loads(r.stdout)


def test_the_astronauts_face_and_its_onset(planned, face_model):
    e = _eval(planned["astronaut"], _env(LD_MODELS_DIR=str(face_model.parent.parent)))
    face = e["face"]
    assert face["status"] == "measured", face
    box = face["photo_face"]
    assert 165 < box["x0"] < 195 and 65 < box["y0"] < 95, box
    found = [p["found"] for p in face["points"]]
    assert len(found) == 100 and face["found_at_end"] is found[-1]
    assert found == [p["iou"] >= 0.3 for p in face["points"]]
    if not found[-1]:
        assert face["face_onset"] is None
        return
    # The onset is the start of the last run of finds.
    start = round(face["face_onset"] * 100) - 1
    assert all(found[start:]) and (start == 0 or not found[start - 1])


def test_a_photo_without_a_face_says_so(planned, face_model):
    e = _eval(planned["coffee"], _env(LD_MODELS_DIR=str(face_model.parent.parent)))
    assert e["face"]["status"] == "no face in the photo"
    assert e["face"]["face_onset"] is None


def test_without_the_model_the_detector_is_missing(planned, tmp_path):
    env = _env(LD_MODELS_DIR=str(tmp_path / "none"), XDG_CACHE_HOME=str(tmp_path / "xdg"))
    e = _eval(planned["astronaut"], env)
    assert e["face"]["status"] == "no detector"
    assert "models fetch face" in e["face"]["why"]
    assert e["face"]["face_onset"] is None
