"""Command line of the perception sidecar (``python -m ldcore.perception``).

::

    python -m ldcore.perception PHOTO -o scene.npz
                                [--seg auto|classic|person|mask2former|detectron2]
                                [--depth auto|classic|midas|depth-anything]
                                [--seg-model NAME|REPO|PATH] [--depth-model NAME|REPO|PATH]
                                [--models-dir DIR] [--device auto|cpu|cuda|mps]
                                [--depth-sigma PX] [--max-side PX] [--json] [--quiet]
    python -m ldcore.perception models list [--models-dir DIR] [--json]
    python -m ldcore.perception models fetch NAME [NAME ...] [--models-dir DIR]
    python -m ldcore.perception face detect INPUT [INPUT ...] [--models-dir DIR]
    python -m ldcore.perception chart markers [--json]
    python -m ldcore.perception chart measure PHOTO --layout LAYOUT.json [--json]

``face detect`` runs the face detector (:mod:`ldcore.perception.face`) on every image of its
inputs (an N x H x W x 3 uint8 ``.npy`` stack, image files, folders of them, or ``-``: raw RGB
frames on stdin, :func:`ldcore.perception.face.read_frames`) in one process and prints one
JSON line per image as soon as it is detected, ``{"image": I, "faces": [[x0, y0, x1, y1,
score], ...]}`` (best first, image pixels), then ``{"ok": true, "images": N}``.

``chart`` is the calibration chart's vision (:mod:`ldcore.perception.chart`): the ArUco
markers' bits ``ld-cli pens chart`` draws, and the pens' colours measured from a photo of
the chart for ``ld-cli pens measure``.

Exit codes: 0 ok; 1 missing backend / package / weights (the message names the fix);
2 bad input or arguments; 3 internal error; 130 interrupted. Errors are one line on stderr;
with ``--json`` a JSON line ``{"ok": false, ...}`` also goes to stdout. On success ``--json``
prints one JSON summary line on stdout. The scene is written to a temporary file in the
output's folder and renamed, so a failed run never leaves a partial scene.npz.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any, NoReturn

from .errors import BadInputError, PerceptionError
from .loading import DEFAULT_MAX_SIDE

PROG = "ldcore.perception"


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message and exit code 2."""

    def __init__(self, *args: Any, json_mode: bool = False, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._json_mode = json_mode

    def error(self, message: str) -> NoReturn:
        _fail(BadInputError(f"{message} (see --help)"), self._json_mode)


def _fail(exc: BaseException, json_mode: bool) -> NoReturn:
    if isinstance(exc, PerceptionError):
        code, kind, msg = exc.exit_code, exc.kind, str(exc)
    else:
        code, kind = 3, "internal"
        msg = f"internal error: {type(exc).__name__}: {exc}"
    msg = " ".join(msg.split())  # one line
    if json_mode:
        print(json.dumps({"ok": False, "exit_code": code, "kind": kind, "error": msg}), flush=True)
    print(f"{PROG}: error: {msg}", file=sys.stderr, flush=True)
    raise SystemExit(code)


def _photo_parser(json_mode: bool) -> _Parser:
    from .pipeline import DEPTH_BACKENDS, DEVICES, SEG_BACKENDS

    p = _Parser(
        prog="python -m ldcore.perception",
        description="Photo -> scene.npz (contract 1): panoptic segmentation + monocular depth. "
        "Also: `python -m ldcore.perception models list|fetch`.",
        json_mode=json_mode,
    )
    p.add_argument("photo", help="input image (JPEG, PNG, TIFF, BMP, WebP, ...)")
    p.add_argument("-o", "--output", required=True, help="scene.npz to write")
    p.add_argument("--seg", default="auto", choices=SEG_BACKENDS, help="segmentation backend")
    p.add_argument("--depth", default="auto", choices=DEPTH_BACKENDS, help="depth backend")
    p.add_argument("--seg-model", help="registry name, Hugging Face repo id, or local path")
    p.add_argument("--depth-model", help="registry name, Hugging Face repo id, or local path")
    p.add_argument("--models-dir", help="folder of local weights (also: LD_MODELS_DIR)")
    p.add_argument("--device", default="auto", choices=DEVICES)
    p.add_argument(
        "--depth-sigma",
        type=float,
        default=None,
        help="Gaussian smoothing of the depth in px (default: 0.5%% of the longer side)",
    )
    p.add_argument(
        "--max-side",
        type=int,
        default=DEFAULT_MAX_SIDE,
        help="downscale images whose longer side exceeds this "
        f"(default {DEFAULT_MAX_SIDE}; 0 = never)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON summary line on stdout")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress or warnings on stderr")
    return p


def _models_parser(json_mode: bool) -> _Parser:
    p = _Parser(prog="python -m ldcore.perception models", json_mode=json_mode)
    sub = p.add_subparsers(dest="cmd", required=True)
    ls = sub.add_parser("list", help="known models, licences, and whether they are present")
    ls.add_argument("--models-dir")
    ls.add_argument("--json", action="store_true")
    fe = sub.add_parser("fetch", help="download models (needs internet)")
    fe.add_argument("names", nargs="+", metavar="NAME", help="registry names (see `models list`)")
    fe.add_argument("--models-dir")
    fe.add_argument("--json", action="store_true")
    return p


def _models_main(argv: Sequence[str], json_mode: bool) -> int:
    from . import registry

    args = _models_parser(json_mode).parse_args(argv)
    if args.cmd == "list":
        rows = []
        for m in registry.MODELS:
            try:
                loc = registry.locate(m.backend, m.name, args.models_dir)
            except PerceptionError:
                loc = None
            rows.append(
                {
                    "name": m.name,
                    "backend": m.backend,
                    "source": m.source,
                    "licence": m.licence,
                    "commercial_use": m.commercial_use,
                    "size_mb": m.size_mb,
                    "default": m.default,
                    "present": loc is not None,
                    "path": str(loc.path) if loc and loc.path else None,
                }
            )
        if args.json:
            print(
                json.dumps(
                    {
                        "ok": True,
                        "models": rows,
                        "models_dirs": [str(d) for d in registry.models_dirs(args.models_dir)],
                    }
                )
            )
        else:
            print(
                "models dirs: " + ", ".join(str(d) for d in registry.models_dirs(args.models_dir))
            )
            for r in rows:
                mark = "present" if r["present"] else "-"
                size = f"{r['size_mb']:7.1f} MB"
                print(f"{r['name']:38s} {r['backend']:15s} {size}  {mark:8s} {r['licence']}")
        return 0
    done = []
    for name in args.names:
        path = registry.fetch(name, args.models_dir)
        done.append({"name": name, "path": str(path)})
        if not args.json:
            print(f"{name}: {path}")
    if args.json:
        print(json.dumps({"ok": True, "fetched": done}))
    return 0


def _chart_main(argv: Sequence[str], json_mode: bool) -> int:
    """``chart markers`` and ``chart measure PHOTO --layout FILE``."""
    from . import chart

    p = _Parser(prog="python -m ldcore.perception chart", json_mode=json_mode)
    sub = p.add_subparsers(dest="cmd", required=True)
    mk = sub.add_parser("markers", help="the chart's ArUco markers' bits (JSON)")
    mk.add_argument("--json", action="store_true")
    me = sub.add_parser("measure", help="the pens' colours from a photo of the chart")
    me.add_argument("photo")
    me.add_argument("--layout", required=True, help="the chart's layout (JSON, from ld-cli)")
    me.add_argument("--json", action="store_true")
    me.add_argument("-q", "--quiet", action="store_true")
    args = p.parse_args(argv)
    if args.cmd == "markers":
        print(
            json.dumps({"ok": True, "dictionary": chart.DICTIONARY, "markers": chart.marker_bits()})
        )
        return 0
    try:
        with open(args.layout, encoding="utf-8") as f:
            layout = json.load(f)
    except (OSError, ValueError) as e:
        raise BadInputError(f"cannot read the chart layout {args.layout}: {e}") from e
    result = chart.measure(args.photo, layout)
    if args.json:
        print(json.dumps(result))
    else:
        for pen in result["pens"]:
            print(f"{pen['name']}: #{''.join(f'{c:02x}' for c in pen['rgb'])}")
    return 0


IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp", ".webp")


def _face_images(inputs: Sequence[str]) -> Any:
    """The images of ``face detect``'s inputs, in order (stacks unrolled, folders sorted)."""
    from pathlib import Path

    from .face import read_frames, read_stack
    from .loading import load_image

    for name in inputs:
        path = Path(name)
        if name == "-":
            yield from read_frames(sys.stdin.buffer)
        elif path.is_dir():
            files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
            for f in files:
                yield load_image(f, max_side=0).rgb
        elif path.suffix.lower() == ".npy":
            yield from read_stack(path)
        else:
            yield load_image(path, max_side=0).rgb


def _face_main(argv: Sequence[str], json_mode: bool) -> int:
    """``face detect INPUT ...``: one JSON line per image."""
    from .face import detect_faces, model_path, single_threaded

    p = _Parser(prog="python -m ldcore.perception face", json_mode=json_mode)
    sub = p.add_subparsers(dest="cmd", required=True)
    de = sub.add_parser("detect", help="faces in images (one JSON line per image)")
    de.add_argument(
        "inputs", nargs="+", metavar="INPUT", help=".npy stack, image, folder, or - (stdin frames)"
    )
    de.add_argument("--models-dir")
    de.add_argument("--json", action="store_true", help="(the output is always JSON lines)")
    args = p.parse_args(argv)
    model = model_path(args.models_dir)
    single_threaded()
    count = 0
    for i, rgb in enumerate(_face_images(args.inputs)):
        faces = [[round(v, 2) for v in f[:4]] + [round(f[4], 4)] for f in detect_faces(rgb, model)]
        # Flushed: a streaming caller waits for each answer.
        print(json.dumps({"image": i, "faces": faces}), flush=True)
        count += 1
    print(json.dumps({"ok": True, "images": count}), flush=True)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    args_list = list(sys.argv[1:] if argv is None else argv)
    json_mode = "--json" in args_list
    os.environ.setdefault("TRANSFORMERS_VERBOSITY", "error")
    os.environ.setdefault("TRANSFORMERS_NO_ADVISORY_WARNINGS", "1")
    try:
        with warnings.catch_warnings():
            if json_mode:
                warnings.simplefilter("ignore")
            if args_list and args_list[0] == "models":
                return _models_main(args_list[1:], json_mode)
            if args_list and args_list[0] == "face":
                return _face_main(args_list[1:], json_mode)
            if args_list and args_list[0] == "chart":
                return _chart_main(args_list[1:], json_mode)
            return _photo_main(args_list, json_mode)
    except SystemExit:
        raise
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except BaseException as exc:  # every failure ends as one line + an exit code
        _fail(exc, json_mode)


def _photo_main(argv: Sequence[str], json_mode: bool) -> int:
    from .pipeline import run

    args = _photo_parser(json_mode).parse_args(argv)
    if args.max_side < 0:
        raise BadInputError("--max-side must be >= 0")
    quiet = args.quiet or args.json

    def progress(msg: str) -> None:
        if not quiet:
            print(f"{PROG}: {msg}", file=sys.stderr, flush=True)

    result = run(
        args.photo,
        args.output,
        seg=args.seg,
        depth=args.depth,
        seg_model=args.seg_model,
        depth_model=args.depth_model,
        models_dir=args.models_dir,
        device=args.device,
        depth_sigma=args.depth_sigma,
        max_side=args.max_side,
        progress=progress,
    )
    if args.json:
        print(json.dumps(result), flush=True)
    else:
        if not args.quiet:
            for note in result["auto"]:
                print(f"{PROG}: {note}", file=sys.stderr)
            for w in result["warnings"]:
                print(f"{PROG}: warning: {w}", file=sys.stderr)
        s, d, t = result["seg"], result["depth"], result["timings_s"]
        print(
            f"wrote {result['scene']}: {result['size'][0]}x{result['size'][1]}, "
            f"{s['segments']} segments ({s['things']} things) by {s['backend']}, "
            f"depth by {d['backend']}, {t.get('total', 0):.2f} s"
        )
    return 0
