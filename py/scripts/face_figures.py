"""The face-onset and subject / background figures of docs/evaluation.md, in one command.

For every photo of a folder: ``ld-cli plan PHOTO -n 2000 -k 12 -o OUT/NAME`` (the planner's
defaults), ``ld-cli eval`` of that plan, and ``ld-cli compare`` of its scene (every order on
the same strokes, each order's face onset marked on OUT/NAME/compare/progress.png). Prints the
markdown tables (also written to OUT/figures.md) and, with ``--docs DIR``, copies each photo's
progress plot with a face in it to ``DIR/order-report/NAME-face-progress.png``.

::

    python py/scripts/face_figures.py PHOTOS_DIR -o OUT [--ld-cli PATH] [--docs docs]
                                      [-n 2000] [-k 12]

The face detector needs its model (``python -m ldcore.perception models fetch face``); ld-cli
finds the interpreter as usual (``--python`` / ``LD_PYTHON`` / the project's .venv).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg")


def run_json(cmd: list[str]) -> dict[str, Any]:
    """``cmd`` with ``--json``; its last stdout line as JSON (exits on failure)."""
    print("$ " + " ".join(cmd), file=sys.stderr, flush=True)
    proc = subprocess.run([*cmd, "--json"], capture_output=True, text=True)
    if proc.returncode != 0:
        sys.exit(f"failed ({proc.returncode}): {proc.stderr.strip()}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def cell(v: float | None, digits: int = 2) -> str:
    return "–" if v is None else f"{v:.{digits}f}"


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("photos", type=Path)
    p.add_argument("-o", "--out", type=Path, required=True)
    p.add_argument(
        "--ld-cli", default=str(Path(__file__).resolve().parents[2] / "target/release/ld-cli")
    )
    p.add_argument("--docs", type=Path)
    p.add_argument("-n", type=int, default=2000)
    p.add_argument("-k", type=int, default=12)
    args = p.parse_args()
    photos = sorted(f for f in args.photos.iterdir() if f.suffix.lower() in PHOTO_SUFFIXES)
    args.out.mkdir(parents=True, exist_ok=True)
    onset_rows: list[str] = []
    subject_rows: list[str] = []
    orders: list[str] = []
    for photo in photos:
        name = photo.stem.removeprefix("skimage_").split("-")[0]
        out = args.out / name
        n, k = str(args.n), str(args.k)
        if not (out / "plan.mcap").is_file():
            run_json([args.ld_cli, "plan", str(photo), "-n", n, "-k", k, "-o", str(out)])
        scene = out / "scene.npz"
        e = run_json([args.ld_cli, "eval", str(out / "plan.mcap"), "--scene", str(scene)])
        cmp_dir = out / "compare"
        run_json([args.ld_cli, "compare", str(scene), "-n", n, "-k", k, "-o", str(cmp_dir)])
        compared = json.loads((cmp_dir / "compare.json").read_text())
        faces = {order: ev["face"] for order, ev in compared["evaluations"].items()}
        orders = orders or [r["order"] for r in compared["rows"]]
        if e["face"]["status"] != "no face in the photo":
            plan_face = e["face"]["face_onset"]
            cells = [faces[o]["face_onset"] for o in orders]
            onset_rows.append(
                f"| {name} | {cell(plan_face)} | " + " | ".join(cell(c) for c in cells) + " |"
            )
            if args.docs is not None:
                dest = args.docs / "order-report" / f"{name}-face-progress.png"
                shutil.copyfile(cmp_dir / "progress.png", dest)
        if e["subject_mae"] is not None:
            subject_rows.append(
                f"| {name} | {cell(e['subject_mae'])} | {cell(e['background_mae'])} | "
                f"{cell(e['final_mae'])} | {cell(e['final_ssim'], 3)} |"
            )
    md = [
        f"Face onset (N = {args.n}, k = {args.k}): the planned plan (`plan` + `eval`), then "
        "each order of `compare`:",
        "",
        "| photo | plan | " + " | ".join(orders) + " |",
        "|---" * (len(orders) + 2) + "|",
        *onset_rows,
        "",
        "Subject / background MAE of the planned plan:",
        "",
        "| photo | subject MAE | background MAE | final MAE | final SSIM |",
        "|---|---|---|---|---|",
        *subject_rows,
        "",
    ]
    text = "\n".join(md)
    (args.out / "figures.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
