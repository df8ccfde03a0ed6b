"""Named models, their licences, where their weights live locally, and how to fetch them.

Weights are looked for, in order, in

1. the folder given with ``--models-dir`` (or ``models_dir=`` in Python),
2. each folder of ``LD_MODELS_DIR`` (``os.pathsep``-separated),
3. ``~/.cache/layered-depth/models`` (``$XDG_CACHE_HOME/layered-depth/models``),

as ``<folder>/<model name>/`` (a ``save_pretrained`` folder for transformers models,
``selfie_segmentation.tflite`` for ``person``, ``face_detection_short_range.tflite`` for
``face`` (the face detector of the evaluation), a ``.pkl`` for Detectron2); transformers models
are also found in the Hugging Face cache (``HF_HUB_CACHE``, ``HF_HOME``, or
``~/.cache/huggingface/hub``). ``python -m ldcore.perception models fetch NAME`` downloads
into the first folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path

from .errors import MODELS_EXTRA_HINT, BackendUnavailableError, BadInputError

PERSON_WHEEL = "mediapipe==0.10.21"
PERSON_MEMBER = "mediapipe/modules/selfie_segmentation/selfie_segmentation.tflite"
PERSON_FILE = "selfie_segmentation.tflite"
FACE_MEMBER = "mediapipe/modules/face_detection/face_detection_short_range.tflite"
FACE_FILE = "face_detection_short_range.tflite"
FACE_FETCH = "python -m ldcore.perception models fetch face"
DETECTRON2_CONFIG = "COCO-PanopticSegmentation/panoptic_fpn_R_101_3x.yaml"

HF_WEIGHT_FILES = ("model.safetensors", "pytorch_model.bin", "model.safetensors.index.json")


@dataclass(frozen=True)
class ModelSpec:
    """One entry of the registry."""

    name: str  # registry name = folder name under a models dir
    backend: str  # the --seg / --depth backend that runs it
    task: str  # "depth" | "panoptic" | "person" | "face"
    source: str  # Hugging Face repo id, pip wheel, or Detectron2 model-zoo config
    licence: str
    commercial_use: bool
    size_mb: float
    default: bool = False  # the backend's default model
    note: str = ""


MODELS: tuple[ModelSpec, ...] = (
    ModelSpec(
        "person",
        "person",
        "person",
        f"pip:{PERSON_WHEEL}#{PERSON_MEMBER}",
        "Apache-2.0 (MediaPipe)",
        True,
        0.25,
        True,
        "MediaPipe selfie segmentation (general model), 256x256 input, run by cv2.dnn",
    ),
    ModelSpec(
        "face",
        "face",
        "face",
        f"pip:{PERSON_WHEEL}#{FACE_MEMBER}",
        "Apache-2.0 (MediaPipe)",
        True,
        0.23,
        True,
        "MediaPipe BlazeFace short range, 128x128 input, run by cv2.dnn (ld-cli eval's faces)",
    ),
    ModelSpec(
        "mask2former-swin-tiny-coco-panoptic",
        "mask2former",
        "panoptic",
        "facebook/mask2former-swin-tiny-coco-panoptic",
        "'other' on the Hugging Face card; the Mask2Former code and weights are MIT",
        True,
        190.0,
        True,
        "COCO panoptic, 133 categories (0..79 things, 80..132 stuff), PQ 53.2",
    ),
    ModelSpec(
        "detectron2-panoptic-fpn-r101",
        "detectron2",
        "panoptic",
        f"detectron2:{DETECTRON2_CONFIG}",
        "Apache-2.0 (Detectron2 model zoo)",
        True,
        250.0,
        True,
        "the paper's segmentation; needs detectron2 (not on PyPI)",
    ),
    ModelSpec(
        "dpt-hybrid-midas",
        "midas",
        "depth",
        "Intel/dpt-hybrid-midas",
        "Apache-2.0",
        True,
        490.0,
        True,
        "MiDaS v3 DPT-Hybrid, the paper's depth model; 384x384 input",
    ),
    ModelSpec(
        "dpt-large",
        "midas",
        "depth",
        "Intel/dpt-large",
        "Apache-2.0",
        True,
        1370.0,
        False,
        "MiDaS v3 DPT-Large",
    ),
    ModelSpec(
        "depth-anything-v2-small",
        "depth-anything",
        "depth",
        "depth-anything/Depth-Anything-V2-Small-hf",
        "Apache-2.0",
        True,
        99.0,
        True,
        "Depth Anything V2 Small (24.8M parameters)",
    ),
    ModelSpec(
        "depth-anything-v2-base",
        "depth-anything",
        "depth",
        "depth-anything/Depth-Anything-V2-Base-hf",
        "CC-BY-NC-4.0 (non-commercial use only)",
        False,
        390.0,
        False,
        "larger and better, but NON-COMMERCIAL licence",
    ),
    ModelSpec(
        "depth-anything-v2-large",
        "depth-anything",
        "depth",
        "depth-anything/Depth-Anything-V2-Large-hf",
        "CC-BY-NC-4.0 (non-commercial use only)",
        False,
        1340.0,
        False,
        "largest, NON-COMMERCIAL licence",
    ),
)

BY_NAME: dict[str, ModelSpec] = {m.name: m for m in MODELS}
BY_SOURCE: dict[str, ModelSpec] = {m.source: m for m in MODELS}


def default_model(backend: str) -> ModelSpec:
    for m in MODELS:
        if m.backend == backend and m.default:
            return m
    raise KeyError(backend)


def default_models_dir() -> Path:
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "layered-depth" / "models"


def models_dirs(explicit: str | os.PathLike[str] | None = None) -> list[Path]:
    """The folders searched for weights, in order (the first is where ``fetch`` writes)."""
    out: list[Path] = []
    if explicit:
        out.append(Path(explicit).expanduser())
    env = os.environ.get("LD_MODELS_DIR", "")
    out.extend(Path(p).expanduser() for p in env.split(os.pathsep) if p.strip())
    out.append(default_models_dir())
    seen: set[str] = set()
    uniq = []
    for p in out:
        key = os.path.abspath(p)
        if key not in seen:
            seen.add(key)
            uniq.append(p)
    return uniq


def hf_cache_dir() -> Path:
    """Hugging Face hub cache, resolved as huggingface_hub does (without importing it)."""
    for var in ("HF_HUB_CACHE", "HUGGINGFACE_HUB_CACHE"):
        if os.environ.get(var):
            return Path(os.environ[var]).expanduser()
    if os.environ.get("HF_HOME"):
        return Path(os.environ["HF_HOME"]).expanduser() / "hub"
    xdg = os.environ.get("XDG_CACHE_HOME")
    base = Path(xdg) if xdg else Path.home() / ".cache"
    return base / "huggingface" / "hub"


def is_hf_folder(path: Path) -> bool:
    return (path / "config.json").is_file() and any((path / f).is_file() for f in HF_WEIGHT_FILES)


def hf_cached_snapshot(repo_id: str) -> Path | None:
    """The snapshot folder of ``repo_id`` in the HF cache, if it holds config + weights."""
    root = hf_cache_dir() / ("models--" + repo_id.replace("/", "--"))
    snaps = root / "snapshots"
    if not snaps.is_dir():
        return None
    candidates: list[Path] = []
    ref = root / "refs" / "main"
    if ref.is_file():
        candidates.append(snaps / ref.read_text().strip())
    candidates.extend(sorted(snaps.iterdir(), key=lambda p: p.stat().st_mtime, reverse=True))
    for c in candidates:
        if c.is_dir() and is_hf_folder(c):
            return c
    return None


@dataclass
class Located:
    """Where a model's weights are: a local path, or (``path is None``) a hub id to load."""

    spec: ModelSpec | None
    ref: str  # what the user / registry named
    path: Path | None
    where: str  # "models dir", "HF cache", "path", "hub"

    @property
    def load_from(self) -> str:
        return str(self.path) if self.path is not None else self.ref

    @property
    def model_id(self) -> str:
        if self.spec is not None:
            return self.spec.source
        return self.ref


def _locate_wheel_file(dirs: list[Path], folder: str, file: str) -> Path | None:
    for d in dirs:
        for cand in (d / folder / file, d / file):
            if cand.is_file():
                return cand
    return None


def _locate_person(dirs: list[Path]) -> Path | None:
    return _locate_wheel_file(dirs, "person", PERSON_FILE)


def locate_face_model(models_dir: str | os.PathLike[str] | None = None) -> Path | None:
    """The face detector's .tflite in the models dirs (``<dir>/face/`` or ``<dir>/``)."""
    return _locate_wheel_file(models_dirs(models_dir), "face", FACE_FILE)


def _locate_detectron2(dirs: list[Path], spec: ModelSpec) -> Path | None:
    for d in dirs:
        folder = d / spec.name
        if folder.is_dir():
            pkls = sorted(folder.glob("*.pkl")) + sorted(folder.glob("*.pth"))
            if pkls:
                return pkls[0]
    return None


def locate(
    backend: str, model: str | None, models_dir: str | os.PathLike[str] | None = None
) -> Located | None:
    """Find the weights of ``model`` (registry name, HF repo id, or a path) for ``backend``.

    Returns ``None`` when nothing is present locally (a hub id may still be loadable online).
    """
    dirs = models_dirs(models_dir)
    ref = model or default_model(backend).name
    p = Path(ref).expanduser()
    if model and (p.exists() or os.sep in ref and not _looks_like_repo_id(ref)):
        if not p.exists():
            raise BadInputError(f"model path {ref} does not exist")
        spec = None
        if (
            backend in ("midas", "depth-anything", "mask2former")
            and p.is_dir()
            and not is_hf_folder(p)
        ):
            raise BackendUnavailableError(
                f"{ref} is not a transformers model folder (config.json + weights)"
            )
        return Located(spec, ref, p, "path")

    spec = BY_NAME.get(ref) or BY_SOURCE.get(ref)
    if spec is not None and spec.backend != backend:
        raise BadInputError(f"model {ref!r} belongs to backend {spec.backend!r}, not {backend!r}")
    if backend == "person":
        found = _locate_person(dirs)
        return Located(spec or BY_NAME["person"], ref, found, "models dir") if found else None
    if backend == "face":
        found = locate_face_model(models_dir)
        return Located(spec or BY_NAME["face"], ref, found, "models dir") if found else None
    if backend == "detectron2":
        spec = spec or BY_NAME["detectron2-panoptic-fpn-r101"]
        found = _locate_detectron2(dirs, spec)
        return Located(spec, ref, found, "models dir") if found else None

    repo_id = spec.source if spec is not None else ref
    names = [spec.name] if spec is not None else []
    names.append(repo_id)  # <dir>/<org>/<name> also works
    for d in dirs:
        for n in names:
            cand = d / n
            if is_hf_folder(cand):
                return Located(spec, ref, cand, "models dir")
    snap = hf_cached_snapshot(repo_id)
    if snap is not None:
        return Located(spec, ref, snap, "HF cache")
    return None


def _looks_like_repo_id(ref: str) -> bool:
    parts = ref.split("/")
    return len(parts) == 2 and all(parts) and not ref.startswith((".", "/", "~"))


def missing_weights_message(backend: str, model: str | None, models_dir: str | None) -> str:
    spec = BY_NAME.get(model or "") or BY_SOURCE.get(model or "")
    if spec is None and model is None:
        spec = default_model(backend)
    dirs = models_dirs(models_dir)
    if spec is not None:
        fetch = f"python -m ldcore.perception models fetch {spec.name}"
        where = dirs[0] / spec.name
        return (
            f"no weights for --{_flag(backend)} {backend} ({spec.name}): run `{fetch}` "
            f"(needs internet) or put them in {where}"
        )
    return f"no weights for {backend} model {model!r} in {', '.join(map(str, dirs))}"


def _flag(backend: str) -> str:
    return "depth" if backend in ("midas", "depth-anything", "classic-depth") else "seg"


# ---------------------------------------------------------------------------------------
# fetching


def fetch_person_model(
    dest_dir: str | os.PathLike[str] | None = None, *, quiet: bool = False
) -> Path:
    """Extract MediaPipe's selfie-segmentation .tflite from the mediapipe wheel into
    ``dest_dir/selfie_segmentation.tflite`` (default: ``<first models dir>/person``)."""
    dest = Path(dest_dir) if dest_dir else models_dirs()[0] / "person"
    return _fetch_from_wheel(PERSON_MEMBER, dest / PERSON_FILE, "person", quiet=quiet)


def fetch_face_model(
    dest_dir: str | os.PathLike[str] | None = None, *, quiet: bool = False
) -> Path:
    """Extract MediaPipe's BlazeFace short-range .tflite from the mediapipe wheel into
    ``dest_dir/face_detection_short_range.tflite`` (default: ``<first models dir>/face``)."""
    dest = Path(dest_dir) if dest_dir else models_dirs()[0] / "face"
    return _fetch_from_wheel(FACE_MEMBER, dest / FACE_FILE, "face", quiet=quiet)


def _fetch_from_wheel(member: str, out: Path, name: str, *, quiet: bool) -> Path:
    """Runs ``pip download --no-deps mediapipe==0.10.21`` into a temporary folder (mediapipe
    is never installed), takes the one file ``member`` out of the wheel and writes it,
    atomically, to ``out``."""
    dest = out.parent
    dest.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ld-mediapipe-") as tmp:
        wheel = _download_wheel(Path(tmp), quiet=quiet)
        with zipfile.ZipFile(wheel) as zf:
            try:
                data = zf.read(member)
            except KeyError as exc:
                raise BackendUnavailableError(
                    f"{wheel.name} has no {member}; cannot extract the {name} model"
                ) from exc
    fd, tmp_name = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=dest)
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.chmod(tmp_name, 0o644)
    os.replace(tmp_name, out)
    (dest / "SOURCE.txt").write_text(
        f"{member}\nextracted from the wheel {wheel.name} ({PERSON_WHEEL}, PyPI)\n"
        "licence: Apache-2.0 (MediaPipe)\n"
    )
    return out


def _download_wheel(tmp: Path, *, quiet: bool) -> Path:
    base = [sys.executable, "-m", "pip", "download", "--no-deps", "--disable-pip-version-check"]
    base += ["--dest", str(tmp), PERSON_WHEEL]
    attempts = [
        base,
        # No wheel for this interpreter/platform: any manylinux x86_64 wheel holds the same file.
        base
        + [
            "--only-binary=:all:",
            "--platform",
            "manylinux_2_28_x86_64",
            "--python-version",
            "3.11",
        ],
    ]
    errors = []
    for cmd in attempts:
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wheels = sorted(tmp.glob("mediapipe-*.whl"))
        if proc.returncode == 0 and wheels:
            return wheels[0]
        errors.append((proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["?"])
        if not quiet:
            print(f"pip download failed: {errors[-1][0]}", file=sys.stderr)
    raise BackendUnavailableError(
        f"could not download {PERSON_WHEEL} with pip (needs internet access to PyPI): "
        f"{errors[-1][0]}"
    )


def fetch_hf_model(spec: ModelSpec, dest_root: Path) -> Path:
    """Download a transformers model into ``dest_root/<name>`` with huggingface_hub."""
    try:
        from huggingface_hub import snapshot_download
    except ImportError as exc:
        raise BackendUnavailableError(f"huggingface_hub is missing: {MODELS_EXTRA_HINT}") from exc
    dest = dest_root / spec.name
    patterns = ["*.json", "*.txt", "*.safetensors"]
    try:
        snapshot_download(spec.source, local_dir=dest, allow_patterns=patterns)
        if not is_hf_folder(dest):
            snapshot_download(spec.source, local_dir=dest, allow_patterns=["*.json", "*.bin"])
    except Exception as exc:  # network errors come in many types
        raise BackendUnavailableError(
            f"could not download {spec.source}: {type(exc).__name__}: {exc}"
        ) from exc
    if not is_hf_folder(dest):
        raise BackendUnavailableError(f"{spec.source}: downloaded, but no weights found in {dest}")
    return dest


def fetch_detectron2_model(spec: ModelSpec, dest_root: Path) -> Path:
    try:
        from detectron2 import model_zoo
    except ImportError as exc:
        raise BackendUnavailableError(DETECTRON2_HINT) from exc
    import urllib.request

    url = model_zoo.get_checkpoint_url(DETECTRON2_CONFIG)
    dest = dest_root / spec.name
    dest.mkdir(parents=True, exist_ok=True)
    out = dest / url.rsplit("/", 1)[-1]
    fd, tmp_name = tempfile.mkstemp(prefix=".d2.", suffix=".tmp", dir=dest)
    try:
        with os.fdopen(fd, "wb") as f, urllib.request.urlopen(url) as r:
            shutil.copyfileobj(r, f)
        os.chmod(tmp_name, 0o644)
        os.replace(tmp_name, out)
    except OSError as exc:
        Path(tmp_name).unlink(missing_ok=True)
        raise BackendUnavailableError(f"could not download {url}: {exc}") from exc
    return out


DETECTRON2_HINT = (
    "detectron2 is not installed (it is not on PyPI): install torch, then "
    "`pip install 'git+https://github.com/facebookresearch/detectron2.git'` "
    "(needs a C++ compiler), then `python -m ldcore.perception models fetch "
    "detectron2-panoptic-fpn-r101`"
)


def fetch(name: str, models_dir: str | os.PathLike[str] | None = None) -> Path:
    """Download one registry model into the first models dir; returns where it went."""
    spec = BY_NAME.get(name) or BY_SOURCE.get(name)
    if spec is None:
        raise BadInputError(f"unknown model {name!r}; known: {', '.join(m.name for m in MODELS)}")
    root = models_dirs(models_dir)[0]
    if spec.backend == "person":
        return fetch_person_model(root / "person")
    if spec.backend == "face":
        return fetch_face_model(root / "face")
    if spec.backend == "detectron2":
        return fetch_detectron2_model(spec, root)
    return fetch_hf_model(spec, root)
