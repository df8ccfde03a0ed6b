"""`ldcore.eval(plan, scene)`: the order figures of `ld-cli eval --json`, the same numbers
through both; the `cell_order` planner keyword; LPIPS (`ldcore.lpips`) with the models extra,
run on randomly initialised weights saved in the two files the real ones come in."""

from __future__ import annotations

import sys

import ldcore
import numpy as np
import pytest
from conftest import HAVE_TORCH, skip_or_fail
from ldcore import InvalidParameterError, LdIOError
from support.cli import run_cli_json
from test_api_cli import make_scene

FRACTIONS = [0.025, 0.05, 0.1, 0.25, 0.5, 1.0]


@pytest.fixture(scope="module")
def scene() -> ldcore.Scene:
    return make_scene()


@pytest.fixture(scope="module")
def plan(scene: ldcore.Scene) -> ldcore.Plan:
    return ldcore.plan(scene, n=500, k=5, seed=2)


def test_eval_reports_every_figure(scene, plan):
    e = ldcore.eval(plan, scene)
    assert e["strokes"] == 500
    assert [p["fraction"] for p in e["progress"]["points"]] == FRACTIONS
    assert [p["strokes"] for p in e["progress"]["points"]] == [
        13,
        25,
        50,
        125,
        250,
        500,
    ]  # round half away from zero
    assert e["final_mae"] == ldcore.mae(plan.painting, scene.image)
    assert e["final_ssim"] == ldcore.ssim(plan.painting, scene.image)
    assert len(e["progress_things"]["points"]) == 6
    assert e["silhouette_first"]["band_px"] == 4.0
    assert e["things_first"]["share"] > 1.0, "layered draws the things first"
    assert 0.0 <= e["raster_monotonicity"]["share"] <= 1.0
    # The built-in cell's 160 x 200 mm canvas, the 120 x 90 px image fitted 160 mm wide.
    assert e["robot"]["mm_per_px"] == pytest.approx(160 / 120)
    assert e["lpips"] is None and "LPIPS" in e["lpips_note"]
    wide = ldcore.eval(plan, scene, band_px=8.0, early_fraction=0.5)
    assert wide["silhouette_first"]["band_pixels"] > e["silhouette_first"]["band_pixels"]
    assert wide["things_first"]["early_strokes"] == 250


def test_eval_gives_the_clis_numbers(scene, plan, tmp_path):
    plan.to_mcap(tmp_path / "plan.mcap")
    scene.to_npz(tmp_path / "scene.npz")
    cli = run_cli_json("eval", str(tmp_path / "plan.mcap"), "--scene", str(tmp_path / "scene.npz"))
    assert cli.pop("plan") and cli.pop("scene")
    assert cli == ldcore.eval(plan, scene)


def test_eval_refuses_another_scene_and_bad_parameters(scene, plan):
    other = make_scene(h=60, w=80)
    with pytest.raises(InvalidParameterError) as e:
        ldcore.eval(plan, other)
    assert e.value.parameter == "scene"
    with pytest.raises(InvalidParameterError) as e:
        ldcore.eval(plan, scene, band_px=0.0)
    assert e.value.parameter == "band_px"
    with pytest.raises(InvalidParameterError):
        ldcore.eval(plan, scene, early_fraction=1.5)


def test_cell_order_keyword(scene):
    tour = ldcore.plan(scene, n=400, k=4)
    raster = ldcore.plan(scene, n=400, k=4, cell_order="raster")
    assert tour.meta["parameters"]["cell_order"] == "tour"
    assert "cell_order" not in raster.meta["parameters"]
    assert ldcore.default_params()["cell_order"] == "tour"
    et, er = ldcore.eval(tour, scene), ldcore.eval(raster, scene)
    assert et["robot"]["pen_up_travel_px"] < er["robot"]["pen_up_travel_px"]
    assert et["things_first"] == er["things_first"], "frames are kept"
    with pytest.raises(InvalidParameterError) as e:
        ldcore.plan(scene, n=400, cell_order="spiral")
    assert e.value.parameter == "cell_order"


def test_lpips_without_torch_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "torch", None)
    from ldcore import lpips

    with pytest.raises(ImportError, match="models extra"):
        lpips.build()


def _random_weights(folder):
    """The LPIPS network with random weights, saved as the two real files are laid out."""
    import torch
    from ldcore import lpips

    torch.manual_seed(0)
    net = lpips.build()
    for lin in net.lins:  # LPIPS's linear weights are non-negative
        lin.weight.data.abs_()
    torch.save(
        {f"features.{k}": v for k, v in net.features.state_dict().items()},
        folder / lpips.BACKBONE_FILE,
    )
    torch.save(
        {f"lin{k}.model.1.weight": lin.weight.data for k, lin in enumerate(net.lins)},
        folder / lpips.LINEAR_FILE,
    )
    return net


def test_lpips_loads_the_weight_files_and_measures(scene, plan, tmp_path):
    if not HAVE_TORCH:
        skip_or_fail("torch is not installed (the models extra)")
    import torch
    from ldcore import lpips

    saved = _random_weights(tmp_path)
    net = lpips.load(tmp_path)
    for a, b in zip(saved.state_dict().values(), net.state_dict().values(), strict=True):
        assert torch.equal(a, b)
    photo, painting = scene.image, plan.painting
    assert lpips.distance(photo, photo, net) == pytest.approx(0.0, abs=1e-7)
    d = lpips.distance(painting, photo, net)
    assert d > 0.0
    assert lpips.distance(photo, painting, net) == pytest.approx(d, rel=1e-5)
    blank = np.full_like(photo, 255)
    assert lpips.distance(blank, photo, net) != pytest.approx(d)

    e = ldcore.eval(plan, scene, lpips=True, lpips_weights=tmp_path)
    assert e["lpips"] == pytest.approx(d, rel=1e-6)
    assert str(tmp_path) in e["lpips_note"]

    (tmp_path / lpips.LINEAR_FILE).unlink()
    with pytest.raises(LdIOError, match=lpips.LINEAR_FILE):
        ldcore.eval(plan, scene, lpips=True, lpips_weights=tmp_path)
