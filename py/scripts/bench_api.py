"""Python overhead of ``ldcore.plan`` against ``ld-cli plan`` (target: <= 5 %).

Both run the same Rust planner on the same 512x512 scene with N = 2000 strokes. The CLI
reports how long its planning step took (``timings_ms.plan`` of ``--json``: ``plan_scene``
only); the Python figure is the wall time of one ``ldcore.plan(...)`` call, measured around
the call, so it includes everything the binding adds: argument parsing, releasing the GIL,
moving the painting and snapshots into NumPy arrays, building the ``Plan`` object. Runs are
interleaved (CLI, Python, CLI, ...) so that noise on a shared machine hits both; the figures
are medians.

Also reported: reading the scene too (``Scene.from_npz`` + ``plan`` against the CLI's
read + plan), the cost of the stroke arrays on first access, and the whole CLI process.

    python py/scripts/bench_api.py [--scene scene.npz] [--repeats 15] [--json]

Without ``--scene`` the scene is scikit-image's astronaut through the offline perception
backends (512x512). Needs the native module (``make native``) and a release ``ld-cli``
(``$LD_CLI``, else the build in Cargo's target folder).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import ldcore

# The ld-cli lookup is shared with the tests (py/tests/support/cli.py).
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from support.cli import find_ld_cli  # noqa: E402


def find_cli(given: str | None) -> str:
    found = given if given and Path(given).is_file() else find_ld_cli(("release",))
    if found is None:
        sys.exit("ld-cli not found: build it (cargo build --release -p ld-cli) or pass --cli")
    return found


def astronaut_scene(path: Path) -> None:
    from ldcore.perception import perceive
    from skimage import data

    perceived = perceive(data.astronaut(), seg="classic", depth="classic")
    ldcore.Scene.from_perception(perceived).to_npz(path)


def run_cli(cli: str, scene: Path, out: Path, n: int, k: int, seed: int) -> dict[str, float]:
    args = [cli, "plan", "--scene", str(scene), "-n", str(n), "-k", str(k), "--seed", str(seed)]
    t0 = time.perf_counter()
    r = subprocess.run(
        [*args, "-o", str(out), "--json", "--no-gif"], capture_output=True, text=True, check=False
    )
    wall = time.perf_counter() - t0
    if r.returncode != 0:
        sys.exit(f"ld-cli failed: {r.stderr}")
    t = json.loads(r.stdout)["timings_ms"]
    return {"plan": t["plan"], "read_plan": t["read"] + t["plan"], "process": wall * 1e3}


def run_python(scene_path: Path, n: int, k: int, seed: int) -> dict[str, float]:
    t0 = time.perf_counter()
    scene = ldcore.Scene.from_npz(scene_path)
    t1 = time.perf_counter()
    plan = ldcore.plan(scene, n=n, k=k, seed=seed)
    t2 = time.perf_counter()
    for name in ("points", "offsets", "color", "rgb", "width_px", "segment", "frame", "depth_bin"):
        getattr(plan, name)
    t3 = time.perf_counter()
    return {
        "plan": (t2 - t1) * 1e3,
        "read_plan": (t2 - t0) * 1e3,
        "stroke_arrays": (t3 - t2) * 1e3,
    }


def fixed_cost_us(calls: int = 300) -> float:
    """Median wall time of ``ldcore.plan`` on an 8x8 scene with N = 1: an upper bound on the
    binding's fixed cost per call (it includes the planner's own, tiny, work)."""
    import numpy as np

    yy, xx = np.mgrid[0:8, 0:8]
    img = np.stack([xx * 30, yy * 30, xx * yy], -1).astype(np.uint8)
    pan = np.where(xx < 4, 1, 2).astype(np.int32)
    scene = ldcore.Scene.from_arrays(img, (yy / 7).astype(np.float32), pan, [1, 2], [1, 0])
    times = []
    for _ in range(calls):
        t0 = time.perf_counter()
        ldcore.plan(scene, n=1)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scene", type=Path, help="scene.npz (default: the astronaut, 512x512)")
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("-n", type=int, default=2000)
    ap.add_argument("-k", type=int, default=4)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--cli", help="path of ld-cli")
    ap.add_argument("--json", action="store_true", help="print one JSON summary")
    args = ap.parse_args()
    cli = find_cli(args.cli)

    with tempfile.TemporaryDirectory() as tmp:
        scene_path = args.scene or Path(tmp) / "scene.npz"
        if args.scene is None:
            astronaut_scene(scene_path)
        scene = ldcore.Scene.from_npz(scene_path)
        # Warm-up: page cache, allocator, lazy imports.
        run_cli(cli, scene_path, Path(tmp) / "out", args.n, args.k, args.seed)
        run_python(scene_path, args.n, args.k, args.seed)
        cli_runs: list[dict[str, float]] = []
        py_runs: list[dict[str, float]] = []
        for i in range(args.repeats):
            cli_runs.append(
                run_cli(cli, scene_path, Path(tmp) / f"out{i}", args.n, args.k, args.seed)
            )
            py_runs.append(run_python(scene_path, args.n, args.k, args.seed))

    def med(runs: list[dict[str, float]], key: str) -> float:
        return statistics.median(r[key] for r in runs)

    def overhead(key: str) -> float:
        return (med(py_runs, key) / med(cli_runs, key) - 1.0) * 100.0

    summary: dict[str, Any] = {
        "scene": {"width_px": scene.width, "height_px": scene.height},
        "n": args.n,
        "k": args.k,
        "repeats": args.repeats,
        "median_ms": {
            "cli_plan": med(cli_runs, "plan"),
            "python_plan": med(py_runs, "plan"),
            "cli_read_plan": med(cli_runs, "read_plan"),
            "python_read_plan": med(py_runs, "read_plan"),
            "python_stroke_arrays_first_access": med(py_runs, "stroke_arrays"),
            "cli_process_wall": med(cli_runs, "process"),
        },
        "overhead_percent": {"plan": overhead("plan"), "read_plan": overhead("read_plan")},
        "target_percent": 5.0,
    }
    summary["within_target"] = summary["overhead_percent"]["plan"] <= 5.0
    summary["python_fixed_cost_upper_bound_us"] = fixed_cost_us()
    if args.json:
        print(json.dumps(summary))
    else:
        m, o = summary["median_ms"], summary["overhead_percent"]
        print(
            f"scene {scene.width}x{scene.height}, N = {args.n}, k = {args.k}, {args.repeats} runs"
        )
        print(f"plan            CLI {m['cli_plan']:8.1f} ms   Python {m['python_plan']:8.1f} ms")
        print(f"  overhead {o['plan']:+.1f} % (target <= 5 %)")
        cr, pr = m["cli_read_plan"], m["python_read_plan"]
        print(f"read + plan     CLI {cr:8.1f} ms   Python {pr:8.1f} ms")
        print(f"  overhead {o['read_plan']:+.1f} %")
        print(f"stroke arrays on first access: {m['python_stroke_arrays_first_access']:.2f} ms")
        print(f"whole CLI process (all outputs but the GIF): {m['cli_process_wall']:.1f} ms")
        fixed = summary["python_fixed_cost_upper_bound_us"]
        print(f"fixed cost of one ldcore.plan call (8x8 scene, N = 1): <= {fixed:.0f} us")
    return 0


if __name__ == "__main__":
    sys.exit(main())
