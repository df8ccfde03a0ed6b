"""`ld-cli run` → run.mcap → Rerun's own MCAP importer (`rerun mcap convert`, from the pinned
`rerun-sdk` of the test requirements) → .rrd read back with Rerun's Python API: the arms'
geometry (from `/<side>/robot_description`), the transforms (`/tf`), the joint scalars
(`/<side>/joint_states/ros2`) and the strokes (`/canvas/strokes/<level>`) arrive as Rerun
archetypes, not as raw MCAP messages."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np
import pytest
from conftest import skip_or_fail
from support.cli import run_cli_ok
from support.scenes import contract_arrays

SIDES = ("left", "right")
N_STROKES = 24
# the UR5e links with a visual in ld-kin's URDF (tool0 has none)
VISUAL_LINKS = ("base_link", "shoulder_link", "upper_arm_link", "forearm_link", "wrist_3_link")


class Recording:
    """What the test reads of an .rrd: every entity → the Rerun archetypes logged on it, and
    the (parent, child) frames of the ``Transform3D`` rows on ``/tf``."""

    def __init__(self, rrd: Path) -> None:
        import rerun as rr

        self.archetypes: dict[str, set[str]] = defaultdict(set)
        self.tf_frames: set[tuple[str, str]] = set()
        for chunk in rr.chunk.RrdReader(rrd).stream():
            batch = chunk.to_record_batch()
            for field in batch.schema:
                arch = (field.metadata or {}).get(b"rerun:archetype")
                if arch is not None:
                    self.archetypes[chunk.entity_path].add(arch.decode())
            if chunk.entity_path == "/tf" and "Transform3D:child_frame" in batch.schema.names:
                parents = batch.column("Transform3D:parent_frame").to_pylist()
                children = batch.column("Transform3D:child_frame").to_pylist()
                for p, c in zip(parents, children, strict=True):
                    self.tf_frames.update(zip(p or [], c or [], strict=True))

    def under(self, prefix: str) -> dict[str, set[str]]:
        return {e: a for e, a in self.archetypes.items() if e.startswith(prefix)}


def convert(mcap: Path, rrd: Path) -> None:
    """``rerun mcap convert MCAP -o RRD`` with the rerun of this interpreter."""
    r = subprocess.run(
        [sys.executable, "-m", "rerun", "mcap", "convert", str(mcap), "-o", str(rrd)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr


@pytest.fixture(scope="module")
def rec(tmp_path_factory: pytest.TempPathFactory) -> Recording:
    if importlib.util.find_spec("rerun") is None:
        skip_or_fail("rerun-sdk not installed (pip install -r requirements-test.txt)")
    tmp = tmp_path_factory.mktemp("rerun")
    np.savez_compressed(tmp / "scene.npz", **contract_arrays(48, 48))
    run_cli_ok(
        "run", "--scene", str(tmp / "scene.npz"), "-n", str(N_STROKES), "-k", "2",
        "-o", str(tmp), "--no-gif",
    )  # fmt: skip
    convert(tmp / "run.mcap", tmp / "run.rrd")
    return Recording(tmp / "run.rrd")


def urdf_links(rec: Recording, side: str) -> set[str]:
    """The links Rerun's URDF loader drew for the arm: /<robot>/visual_geometries/<link>/…"""
    return {e.split("/")[3] for e in rec.under(f"/{side}_ur5e/visual_geometries/")}


def test_both_arms_geometry_comes_from_robot_description(rec: Recording) -> None:
    for side in SIDES:
        links = urdf_links(rec, side)
        for link in VISUAL_LINKS:
            assert f"{side}_{link}" in links, (side, sorted(links))
        shapes = set().union(*rec.under(f"/{side}_ur5e/visual_geometries/").values())
        assert shapes & {"rerun.archetypes.Cylinders3D", "rerun.archetypes.Boxes3D"}, shapes
        # each visual sits in its link's frame, which /tf moves
        assert "rerun.archetypes.CoordinateFrame" in shapes, shapes
        # the URDF's text arrives as a document, not as a raw message
        assert "rerun.archetypes.TextDocument" in rec.archetypes[f"/{side}/robot_description"]


def test_transforms_are_transform3d_moving_every_urdf_link(rec: Recording) -> None:
    assert "rerun.archetypes.Transform3D" in rec.archetypes["/tf"]
    children = {c for _, c in rec.tf_frames}
    for side in SIDES:
        assert ("world", f"{side}_base_link") in rec.tf_frames
        assert (f"{side}_tool0", f"{side}_pen_tip") in rec.tf_frames
        missing = urdf_links(rec, side) - children - {f"{side}_base_link"}
        assert not missing, missing
        assert f"{side}_base_link" in children
    assert ("world", "canvas") in rec.tf_frames


def test_joint_states_are_plottable_scalars(rec: Recording) -> None:
    for side in SIDES:
        for what in ("position", "velocity"):
            arch = rec.archetypes[f"/{side}/joint_states/ros2/{what}"]
            assert "rerun.archetypes.Scalars" in arch, (side, what, arch)


def test_strokes_drawn_so_far_are_points3d_on_the_canvas(rec: Recording) -> None:
    levels = rec.under("/canvas/strokes/")
    # StrokeLevels: as many levels as the stroke count has bits
    assert len(levels) == N_STROKES.bit_length(), sorted(levels)
    for entity, arch in levels.items():
        assert "rerun.archetypes.Points3D" in arch, (entity, arch)
        assert "rerun.archetypes.CoordinateFrame" in arch, (entity, arch)


def test_only_the_plan_and_foxglove_only_twins_stay_raw(rec: Recording) -> None:
    # raw: a message Rerun keeps undecoded (McapMessage) or as its protobuf fields
    def is_raw(arch: set[str]) -> bool:
        return any(a == "rerun.archetypes.McapMessage" or a.startswith("foxglove.") for a in arch)

    raw = {e for e, a in rec.archetypes.items() if is_raw(a)}
    foxglove_only = {"/left/joint_states", "/right/joint_states", "/scene"}
    # the plan and which arm drew each stroke are data for tools (ld-cli eval), not views
    assert raw == {"/plan/meta", "/plan/stroke", "/run/stroke_arm"} | foxglove_only, sorted(raw)
