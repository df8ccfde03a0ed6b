"""`ld-cli export`: the SVG read back (XML, and vpype when installed) and the G-code parsed back
into polylines that match the plan within 0.01 mm, for every built-in profile."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from support.cli import REPO, run_cli, run_cli_json, run_cli_ok
from support.scenes import write_astronaut_npz

SVG = "{http://www.w3.org/2000/svg}"
INK = "{http://www.inkscape.org/namespaces/inkscape}"


@pytest.fixture(scope="module")
def plan_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("export")
    scene = write_astronaut_npz(tmp / "scene.npz", 4)  # 128x128
    run_cli_ok("plan", "--scene", str(scene), "-n", "300", "-k", "4", "-o", str(tmp), "--no-gif")
    return tmp


def export(plan_dir: Path, *extra: str) -> dict:
    return run_cli_json("export", str(plan_dir / "plan.mcap"), *extra)


def plan_json(plan_dir: Path) -> dict:
    return json.loads((plan_dir / "plan.json").read_text())


def layers(svg: Path) -> list[ET.Element]:
    root = ET.parse(svg).getroot()
    return [g for g in root.iter(f"{SVG}g") if g.get(f"{INK}groupmode") == "layer"]


def test_svg_layers_per_colour_with_physical_size(plan_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "plan.svg"
    summary = export(plan_dir, "--svg", str(out), "--size", "160x200mm")
    plan = plan_json(plan_dir)
    root = ET.parse(out).getroot()
    assert root.get("width") == "160mm" and root.get("height") == "200mm"
    assert root.get("viewBox") == "0 0 160 200"
    all_layers = layers(out)
    doc = [g for g in all_layers if g.get(f"{INK}label", "").startswith("%")]
    pens = [g for g in all_layers if not g.get(f"{INK}label", "").startswith("%")]
    assert len(doc) == 1 and "parameters" in doc[0].get(f"{INK}label", "")
    used = list(dict.fromkeys(s["color"] for s in plan["strokes"]))  # order of first use
    assert len(pens) == len(used) == summary["svg"]["layers"]
    for n, (g, c) in enumerate(zip(pens, used, strict=True), start=1):
        r, g_, b = plan["meta"]["palette"][c]
        hexc = f"#{r:02x}{g_:02x}{b:02x}"
        assert g.get(f"{INK}label") == f"{n} {hexc}"
        assert g.get("stroke") == hexc
    paths = [p for g in pens for p in g.iter(f"{SVG}path")]
    assert len(paths) == len(plan["strokes"]) == summary["svg"]["paths"]
    coords = np.array(
        [float(v) for p in paths for v in re.findall(r"-?\d+(?:\.\d+)?", p.get("d", ""))]
    ).reshape(-1, 2)
    # a square canvas on 160x200 mm: 160 mm wide, centred vertically (20 mm bands)
    assert coords[:, 0].min() >= 0 and coords[:, 0].max() <= 160
    assert coords[:, 1].min() >= 20 - 1e-9 and coords[:, 1].max() <= 180 + 1e-9
    assert summary["svg"]["estimate"]["seconds"] > 0


def test_svg_exact_order_pauses_at_pen_swaps(plan_dir: Path, tmp_path: Path) -> None:
    out = tmp_path / "exact.svg"
    export(plan_dir, "--svg", str(out), "--pen-order", "exact")
    plan = plan_json(plan_dir)
    pens = [g for g in layers(out) if not g.get(f"{INK}label", "").startswith("%")]
    runs = 1 + sum(
        1
        for a, b in zip(plan["strokes"], plan["strokes"][1:], strict=False)
        if a["color"] != b["color"]
    )
    assert len(pens) == runs
    assert all(g.get(f"{INK}label", "").startswith("!") for g in pens[1:])
    ids = [int(p.get("id", "s-1")[1:]) for g in pens for p in g.iter(f"{SVG}path")]
    assert ids == list(range(len(plan["strokes"])))  # exact drawing order


def test_vpype_reads_the_svg(plan_dir: Path, tmp_path: Path) -> None:
    vpype = shutil.which("vpype") or str(Path(__import__("sys").executable).parent / "vpype")
    if not Path(vpype).exists():
        pytest.fail("vpype is a test dependency (py/requirements-test.txt) and is not installed")
    out = tmp_path / "plan.svg"
    export(plan_dir, "--svg", str(out))
    r = subprocess.run([vpype, "read", str(out), "stat"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    plan = plan_json(plan_dir)
    n_colours = len({s["color"] for s in plan["strokes"]})
    assert len(re.findall(r"^Layer \d+", r.stdout, re.M)) == n_colours
    counts = [int(c) for c in re.findall(r"Path count: (\d+)", r.stdout)]
    assert sum(counts[:n_colours]) == len(plan["strokes"])


PEN_LINES = {
    "grbl-servo": ("M3 S1000", "M5"),
    "grbl-z": ("G1 Z0 F600", "G0 Z2"),
    "marlin": ("M280 P0 S30", "M280 P0 S90"),
}


def parse_gcode(text: str, down_cmd: str, up_cmd: str) -> tuple[list[np.ndarray], int]:
    polylines: list[np.ndarray] = []
    pen_down = False
    pos = (0.0, 0.0)
    current: list[tuple[float, float]] = []
    m0 = 0
    for raw in text.splitlines():
        line = raw.split(";")[0].strip()
        if not line:
            continue
        if line == down_cmd:
            pen_down, current = True, [pos]
            continue
        if line == up_cmd:
            if pen_down:
                polylines.append(np.array(current))
            pen_down = False
            continue
        if line.startswith("M0"):
            m0 += 1
        if line.split()[0] in ("G0", "G1"):
            x = re.search(r"X(-?[\d.]+)", line)
            y = re.search(r"Y(-?[\d.]+)", line)
            if x and y:
                pos = (float(x.group(1)), float(y.group(1)))
                if pen_down and line.startswith("G1"):
                    current.append(pos)
    return polylines, m0


@pytest.mark.parametrize("profile", sorted(PEN_LINES))
def test_gcode_round_trips_to_the_plan(plan_dir: Path, tmp_path: Path, profile: str) -> None:
    out = tmp_path / "plan.gcode"
    summary = export(plan_dir, "--gcode", str(out), "--profile", profile, "--size", "160x200mm")
    text = out.read_text()
    assert text.splitlines()[2].startswith("G21") and "G90" in text.splitlines()[3]
    plan = plan_json(plan_dir)
    polylines, m0 = parse_gcode(text, *PEN_LINES[profile])
    used = list(dict.fromkeys(s["color"] for s in plan["strokes"]))
    order = [s for c in used for s in plan["strokes"] if s["color"] == c]  # by-colour layers
    assert len(polylines) == len(order)
    assert m0 == len(used) - 1 == summary["gcode"]["pen_changes"]
    scale, oy = 160 / 128, 20.0
    for got, s in zip(polylines, order, strict=True):
        pts = np.array(s["points"], dtype=np.float64)
        want = np.stack([pts[:, 0] * scale, 200 - (oy + pts[:, 1] * scale)], -1)
        # the first point appears twice (the pen-down position and the first G1)
        assert np.abs(got[1:] - want).max() <= 0.01, s["index"]
    assert summary["gcode"]["estimate"]["seconds"] > 0


def test_export_bad_input(plan_dir: Path, tmp_path: Path) -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        return run_cli("export", *args)

    for args, expected in [
        ((str(plan_dir / "plan.mcap"),), "nothing to export"),
        (
            (
                str(plan_dir / "plan.mcap"),
                "--gcode",
                str(tmp_path / "x.gcode"),
                "--profile",
                "nope",
            ),
            "neither a built-in",
        ),
        (
            (str(plan_dir / "plan.mcap"), "--svg", str(tmp_path / "x.svg"), "--size", "huge"),
            "not a size",
        ),
        ((str(plan_dir / "scene.npz"), "--svg", str(tmp_path / "x.svg")), "neither an MCAP"),
        (
            (str(plan_dir / "plan.mcap"), "--svg", str(tmp_path / "no/such/dir/x.svg")),
            "does not exist",
        ),
    ]:
        r = run(*args)
        assert r.returncode == 2, (args, r.stderr)
        assert expected in r.stderr and len(r.stderr.strip().splitlines()) == 1, r.stderr
        assert not (tmp_path / "x.svg").exists() and not (tmp_path / "x.gcode").exists()
    bad = tmp_path / "mine.toml"
    profile = (REPO / "crates/ld-core/profiles/grbl-servo.toml").read_text()
    bad.write_text(profile.replace("draw_feed_mm_min = 3000", "draw_feed = 3000"))
    r = run(
        str(plan_dir / "plan.mcap"), "--gcode", str(tmp_path / "x.gcode"), "--profile", str(bad)
    )
    assert r.returncode == 2 and "mine.toml" in r.stderr and "draw_feed" in r.stderr, r.stderr
