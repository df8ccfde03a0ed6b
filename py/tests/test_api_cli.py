"""The same scene, parameters and seed give the same plan through `ld-cli plan` and through
`ldcore.plan`: byte-identical plan.json and plan.mcap, the same painting, snapshots and
quality figures. Scenes written by Python are read by the CLI."""

from __future__ import annotations

from pathlib import Path

import ldcore
import numpy as np
import pytest
from PIL import Image
from support.cli import run_cli, run_cli_json, run_cli_ok


def make_scene(h: int = 90, w: int = 120) -> ldcore.Scene:
    """Two things (a disc and a box) on a wall over a floor, with texture to follow."""
    yy, xx = np.mgrid[0:h, 0:w]
    disc = (xx - 40) ** 2 + (yy - 50) ** 2 < 22**2
    box = (xx > 70) & (xx < 110) & (yy > 30) & (yy < 75) & ~disc
    wall = (yy < 40) & ~disc & ~box
    pan = np.select([disc, box, wall], [11, 12, 4], 6).astype(np.int32)
    rng = np.random.default_rng(5)
    noise = rng.integers(-12, 12, (h, w, 3))
    base = np.select(
        [disc[..., None], box[..., None], wall[..., None]],
        [np.array([210, 60, 50]), np.array([40, 90, 200]), np.array([200, 200, 180])],
        np.array([120, 90, 60]),
    )
    stripes = (((xx + yy) // 9) % 2 * 30)[..., None]
    img = np.clip(base + noise + stripes, 0, 255).astype(np.uint8)
    depth = np.select([disc, box, wall], [0.9, 0.7, 0.05], 0.1 + 0.5 * yy / h).astype(np.float32)
    return ldcore.Scene.from_arrays(
        img,
        depth,
        pan,
        np.array([11, 12, 4, 6], np.int32),
        np.array([1, 1, 0, 0], np.uint8),
        np.array([1, 62, 171, 190], np.int32),
        np.array([0.95, 0.7, 1.0, 1.0], np.float32),
        {"backend": "test_api_cli"},
    )


@pytest.fixture(scope="module")
def scene_file(tmp_path_factory: pytest.TempPathFactory) -> tuple[ldcore.Scene, Path]:
    scene = make_scene()
    path = tmp_path_factory.mktemp("scene") / "scene.npz"
    scene.to_npz(path)
    return scene, path


CASES = [
    # (CLI args, ldcore.plan kwargs)
    (["-n", "500", "-k", "4", "--seed", "7"], {"n": 500, "k": 4, "seed": 7}),
    (["-n", "400", "--order", "random", "--seed", "3"], {"n": 400, "order": "random", "seed": 3}),
    (
        ["-n", "300", "-k", "6", "--order", "interleaved", "--interleave-layers", "1"],
        {"n": 300, "k": 6, "order": "interleaved", "interleave_layers": 1},
    ),
    (
        ["-n", "350", "-k", "5", "--color-space", "lab", "--width-px", "4", "--depth-bins", "6"],
        {"n": 350, "k": 5, "color_space": "lab", "width_px": 4.0, "depth_bins": 6},
    ),
    (
        ["-n", "250", "-k", "3", "--order", "coarse-to-fine", "--curvature", "0.5", "--grid", "3"],
        {"n": 250, "k": 3, "order": "coarse-to-fine", "curvature": 0.5, "grid": 3},
    ),
]


@pytest.mark.parametrize(("cli_args", "kwargs"), CASES, ids=[" ".join(c[0]) for c in CASES])
def test_cli_and_python_give_the_same_plan(scene_file, tmp_path, cli_args, kwargs):
    scene, path = scene_file
    out = tmp_path / "cli"
    summary = run_cli_json("plan", "--scene", str(path), *cli_args, "-o", str(out), "--no-gif")

    # The scene as the CLI read it (from the file) and as Python holds it give one plan.
    for source in (scene, ldcore.Scene.from_npz(path)):
        plan = ldcore.plan(source, **kwargs)
        plan.to_json(tmp_path / "py.json")
        plan.to_mcap(tmp_path / "py.mcap")
        assert (tmp_path / "py.json").read_bytes() == (out / "plan.json").read_bytes()
        assert (tmp_path / "py.mcap").read_bytes() == (out / "plan.mcap").read_bytes()

    painting = np.asarray(Image.open(out / "painting.png").convert("RGB"))
    np.testing.assert_array_equal(plan.painting, painting)
    for rel in summary["progress"]:
        count = int(Path(rel).stem)
        shot = np.asarray(Image.open(out / rel).convert("RGB"))
        np.testing.assert_array_equal(plan.snapshots[count], shot, err_msg=rel)
    assert summary["n"] == len(plan) and summary["palette_size"] == len(plan.palette)
    assert summary["mae"] == pytest.approx(ldcore.mae(plan.painting, scene.image), abs=1e-12)
    assert summary["ssim"] == pytest.approx(ldcore.ssim(plan.painting, scene.image), abs=1e-12)

    # The plotter SVG that `ld-cli plan` writes beside the plan.
    plan.to_svg(tmp_path / "py.svg")
    assert (tmp_path / "py.svg").read_bytes() == (out / "plan.svg").read_bytes()

    # And the CLI's file reads back into the same arrays.
    back = ldcore.Plan.from_file(out / "plan.mcap")
    for name in ("points", "offsets", "color", "segment", "frame", "depth_bin"):
        np.testing.assert_array_equal(getattr(back, name), getattr(plan, name), err_msg=name)


def test_a_different_seed_gives_a_different_random_order(scene_file, tmp_path):
    scene, path = scene_file
    out = tmp_path / "cli"
    run_cli_ok(
        "plan",
        "--scene",
        str(path),
        "-n",
        "300",
        "--order",
        "random",
        "--seed",
        "1",
        "-o",
        str(out),
        "--no-gif",
    )
    ldcore.plan(scene, n=300, order="random", seed=2).to_json(tmp_path / "py.json")
    assert (tmp_path / "py.json").read_bytes() != (out / "plan.json").read_bytes()


def test_python_written_scene_is_what_the_cli_inspects(scene_file):
    scene, path = scene_file
    info = run_cli_json("inspect", "--scene", str(path))
    assert (info["width_px"], info["height_px"], info["segments"], info["things"]) == (
        scene.width,
        scene.height,
        4,
        2,
    )
    assert info["meta"] == scene.meta
    assert [p["segment"] for p in info["painting_order"]] == [
        p["segment"] for p in ldcore.plan(scene, n=50).meta["predictions"]
    ]


def test_cli_and_python_reject_the_same_bad_parameter(scene_file, tmp_path):
    scene, path = scene_file
    r = run_cli("plan", "--scene", str(path), "-n", "100", "-k", "300", "-o", str(tmp_path))
    assert r.returncode == 2
    with pytest.raises(ldcore.InvalidParameterError) as info:
        ldcore.plan(scene, n=100, k=300)
    assert str(info.value) in r.stderr


@pytest.mark.parametrize(
    ("cli_args", "kwargs"),
    [
        ([], {}),
        (
            ["--size", "21x29.7cm", "--margin-mm", "10", "--pen-order", "exact"],
            {"size": "21x29.7cm", "margin_mm": 10.0, "pen_order": "exact"},
        ),
        (["--size", "8.5x11in"], {"size": (8.5 * 25.4, 11 * 25.4)}),
    ],
)
def test_svg_export_matches_ld_cli_export(scene_file, tmp_path, cli_args, kwargs):
    scene, _ = scene_file
    plan = ldcore.plan(scene, n=300, k=4, seed=1)
    plan.to_mcap(tmp_path / "plan.mcap")
    cli = run_cli_json(
        "export", str(tmp_path / "plan.mcap"), "--svg", str(tmp_path / "cli.svg"), *cli_args
    )
    summary = plan.to_svg(tmp_path / "py.svg", **kwargs)
    assert (tmp_path / "py.svg").read_bytes() == (tmp_path / "cli.svg").read_bytes()
    assert summary["paper_mm"] == pytest.approx(tuple(cli["paper_mm"]))
    assert summary["mm_per_px"] == pytest.approx(cli["mm_per_px"])
    for key in ("layers", "paths", "pen_changes"):
        assert summary[key] == cli["svg"][key], key
