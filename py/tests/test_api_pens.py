"""Planning with the user's pens through the Python API: ``ldcore.plan(scene, pens=...,
paper_mm=...)`` with a pen file or a dict, every stroke one of the chosen pens at its width,
the painting on the paper's colour, bad pen files raising ``InvalidParameterError`` that names
the file, the entry and the key; and the plan's SVG as vpype reads it (a layer per pen with
its colour, width and name)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import ldcore
import numpy as np
import pytest
from ldcore import InvalidParameterError

PENS = """
paper = "#fbf6ea"

[[pen]]
name = "Pen 68/41 violet"
color = "#6a2c91"
width_mm = 2

[[pen]]
name = "sky 5"
color = "#82b4eb"
width_mm = 2

[[pen]]
name = "grass 6"
color = "#3c8c32"
width_mm = 2

[[pen]]
name = "orange 7"
color = "#dc783c"
width_mm = 2
"""

PAPER = (0xFB, 0xF6, 0xEA)


def scene_arrays(h: int = 72, w: int = 96) -> dict[str, Any]:
    """A round thing in front of sky over grass (the colours of the last three pens)."""
    yy, xx = np.mgrid[0:h, 0:w]
    thing = (xx - w * 0.5) ** 2 + (yy - h * 0.55) ** 2 < (min(h, w) * 0.3) ** 2
    sky = (yy < h * 0.45) & ~thing
    img = np.zeros((h, w, 3), np.uint8)
    img[thing] = (220, 120, 60)
    img[sky] = (130, 180, 235)
    img[~thing & ~sky] = (60, 140, 50)
    return {
        "image": img,
        "depth": np.where(thing, 0.8, np.where(sky, 0.02, 0.3)).astype(np.float32),
        "panoptic": np.where(thing, 7, np.where(sky, 3, 5)).astype(np.int32),
        "segment_id": np.array([7, 3, 5], np.int32),
        "segment_isthing": np.array([1, 0, 0], np.uint8),
        "segment_category": np.array([1, 187, 193], np.int32),
        "segment_score": np.array([0.9, 1.0, 1.0], np.float32),
        "meta": {"backend": "test_api_pens"},
    }


@pytest.fixture(scope="module")
def scene() -> ldcore.Scene:
    return ldcore.Scene.from_arrays(**scene_arrays())


@pytest.fixture(scope="module")
def pen_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    p = tmp_path_factory.mktemp("pens") / "pens.toml"
    p.write_text(PENS)
    return p


@pytest.fixture(scope="module")
def plan(scene: ldcore.Scene, pen_file: Path) -> ldcore.Plan:
    return ldcore.plan(scene, n=500, k=3, seed=2, pens=pen_file, paper_mm=(96.0, 200.0))


def test_the_chosen_pens_paint_every_stroke_at_their_width(plan: ldcore.Plan) -> None:
    names = {p["name"] for p in plan.pens}
    assert names <= {"sky 5", "grass 6", "orange 7"}, names
    assert len(names) >= 2
    # 96 px on a 96 mm wide sheet: 1 mm a px, so a 2 mm pen is 2 px wide.
    assert {p["width_mm"] for p in plan.pens} == {2.0}
    np.testing.assert_array_equal(plan.width_px, 2.0)
    pen_rgb = {tuple(p["rgb"]) for p in plan.pens}
    assert {tuple(c) for c in plan.rgb} <= pen_rgb
    assert plan.meta["parameters"]["paper_mm"] == [96.0, 200.0]


def test_the_painting_is_on_the_papers_colour(scene: ldcore.Scene, pen_file: Path) -> None:
    few = ldcore.plan(scene, n=20, k=3, pens=str(pen_file))
    assert few.paper == PAPER
    painting = few.render()
    corner_free = [
        (x, y)
        for x, y in [(0, 0), (95, 0), (0, 71), (95, 71), (48, 2), (2, 36)]
        if not any(np.hypot(pts[:, 0] - x, pts[:, 1] - y).min() < 4 for pts in few.stroke_points)
    ]
    assert corner_free, "20 strokes leave some paper"
    for x, y in corner_free:
        assert tuple(painting[y, x]) == PAPER
    np.testing.assert_array_equal(painting, few.painting)


def test_pens_may_be_given_as_the_files_keys(scene: ldcore.Scene, plan: ldcore.Plan) -> None:
    pens = {
        "paper": "#fbf6ea",
        "pen": [
            {"name": "sky 5", "color": "#82b4eb", "width_mm": 2},
            {"name": "grass 6", "color": "#3c8c32", "width_mm": 2},
        ],
    }
    p = ldcore.plan(scene, n=300, pens=pens, paper_mm=(96.0, 200.0))
    assert {q["name"] for q in p.pens} <= {"sky 5", "grass 6"}
    assert p.paper == PAPER


def test_bad_pens_raise_naming_the_file_the_entry_and_the_key(
    scene: ldcore.Scene, tmp_path: Path
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text(
        PENS.replace(
            'width_mm = 2\n\n[[pen]]\nname = "grass', 'width_mm = 25\n\n[[pen]]\nname = "grass'
        )
    )
    with pytest.raises(InvalidParameterError) as e:
        ldcore.plan(scene, n=50, pens=bad)
    assert e.value.parameter == "pens"
    for part in (str(bad), 'pen[2] "sky 5"', "width_mm"):
        assert part in str(e.value), str(e.value)
    with pytest.raises(InvalidParameterError) as e:
        ldcore.plan(scene, n=50, pens={"pen": [{"name": "a", "color": "#000", "width_mm": 0}]})
    assert e.value.parameter == "pens" and "pen[1]" in str(e.value)
    with pytest.raises(InvalidParameterError) as e:
        ldcore.plan(scene, n=50, paper_mm=(100.0, 100.0))
    assert e.value.parameter == "paper_mm"


def test_vpype_reads_a_layer_per_pen_with_its_colour_width_and_name(
    plan: ldcore.Plan, tmp_path: Path
) -> None:
    vpype = pytest.importorskip("vpype", reason="vpype is a test dependency")
    out = tmp_path / "plan.svg"
    summary = plan.to_svg(out)
    assert summary["paper_mm"] == (96.0, 200.0), "the plan's paper"
    doc = vpype.read_multilayer_svg(str(out), quantization=0.1)
    layers = {lid: doc.layers[lid] for lid in doc.layers}
    assert len(layers) == len(plan.pens)
    by_name = {p["name"]: p for p in plan.pens}
    for lid, layer in layers.items():
        name = layer.property("vp_name")
        pen = next(p for n, p in by_name.items() if n in name)
        assert name.startswith(f"{lid} "), (lid, name)
        color = layer.property("vp_color")
        assert (color.red, color.green, color.blue) == tuple(pen["rgb"])
        assert layer.property("vp_pen_width") == pytest.approx(pen["width_mm"] * 96 / 25.4)
