"""LPIPS, the learned perceptual image distance (Zhang et al., CVPR 2018), version 0.1 with
the AlexNet backbone — for ``ldcore.eval(plan, scene, lpips=True)``.

The distance: both images scaled to [-1, 1] and normalised per channel; AlexNet's five ReLU
feature maps of each; every feature vector divided by its length over the channels; the
squared differences weighted per channel by a learned non-negative 1×1 layer, averaged over
the map, summed over the five layers. 0 for identical images; larger is more different.

It needs two weight files that cannot be downloaded here, so they are read from a folder
(``weights``, else ``$LD_MODELS_DIR/lpips``):

- ``alexnet-owt-7be5be79.pth``: the ImageNet AlexNet of torchvision, whose ``features.*``
  tensors are the backbone (the file torchvision's ``alexnet(weights="IMAGENET1K_V1")``
  saves in its cache);
- ``alex.pth``: the LPIPS v0.1 linear layers (``lin0.model.1.weight`` … ``lin4``), as the
  ``lpips`` package ships them in ``lpips/weights/v0.1/``.

torch is the ``models`` extra (``pip install 'ldcore[models]'``) and is imported only here.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import LdIOError

if TYPE_CHECKING:
    import torch

BACKBONE_FILE = "alexnet-owt-7be5be79.pth"
LINEAR_FILE = "alex.pth"
# Channels of AlexNet's five ReLU outputs, the layers LPIPS compares.
CHANNELS = (64, 192, 384, 256, 256)
# Where each of them ends in torchvision's `alexnet.features` (index of the ReLU + 1).
TAPS = (2, 5, 8, 10, 12)
# The input normalisation of LPIPS (per RGB channel, on images in [-1, 1]).
SHIFT = (-0.030, -0.088, -0.188)
SCALE = (0.458, 0.448, 0.450)


def _torch() -> Any:
    try:
        import torch
    except ImportError as e:
        raise ImportError(
            "LPIPS needs torch: install the models extra (pip install 'ldcore[models]')"
        ) from e
    return torch


def build() -> torch.nn.Module:
    """The LPIPS-AlexNet network with random weights (``load`` fills in the real ones)."""
    torch = _torch()
    nn = torch.nn

    class Lpips(nn.Module):  # type: ignore[misc]
        def __init__(self) -> None:
            super().__init__()
            # The layout of torchvision's alexnet.features, so its state dict loads as is.
            self.features = nn.Sequential(
                nn.Conv2d(3, 64, 11, stride=4, padding=2),
                nn.ReLU(),
                nn.MaxPool2d(3, stride=2),
                nn.Conv2d(64, 192, 5, padding=2),
                nn.ReLU(),
                nn.MaxPool2d(3, stride=2),
                nn.Conv2d(192, 384, 3, padding=1),
                nn.ReLU(),
                nn.Conv2d(384, 256, 3, padding=1),
                nn.ReLU(),
                nn.Conv2d(256, 256, 3, padding=1),
                nn.ReLU(),
            )
            self.lins = nn.ModuleList(nn.Conv2d(c, 1, 1, bias=False) for c in CHANNELS)
            self.register_buffer("shift", torch.tensor(SHIFT).view(1, 3, 1, 1))
            self.register_buffer("scale", torch.tensor(SCALE).view(1, 3, 1, 1))

        def taps(self, x: torch.Tensor) -> list[torch.Tensor]:
            out = []
            start = 0
            for end in TAPS:
                x = self.features[start:end](x)
                out.append(x)
                start = end
            return out

        def forward(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
            fa = self.taps((a - self.shift) / self.scale)
            fb = self.taps((b - self.shift) / self.scale)
            total = torch.zeros(a.shape[0], device=a.device)
            for lin, x, y in zip(self.lins, fa, fb, strict=True):
                x = x / (x.pow(2).sum(dim=1, keepdim=True).sqrt() + 1e-10)
                y = y / (y.pow(2).sum(dim=1, keepdim=True).sqrt() + 1e-10)
                total = total + lin((x - y).pow(2)).mean(dim=(1, 2, 3))
            return total

    return Lpips().eval()


def weights_dir(weights: str | os.PathLike[str] | None = None) -> Path:
    """The folder the weight files are read from: ``weights``, else ``$LD_MODELS_DIR/lpips``."""
    if weights is not None:
        return Path(weights)
    models = os.environ.get("LD_MODELS_DIR")
    if not models:
        raise LdIOError(
            "LPIPS weights: give lpips_weights=FOLDER or set LD_MODELS_DIR "
            f"(FOLDER holds {BACKBONE_FILE} and {LINEAR_FILE}, see ldcore.lpips)"
        )
    return Path(models) / "lpips"


def load(weights: str | os.PathLike[str] | None = None) -> torch.nn.Module:
    """The network with its real weights from ``weights_dir(weights)``; ``LdIOError`` naming
    the missing file when one is not there."""
    torch = _torch()
    folder = weights_dir(weights)
    files = [folder / BACKBONE_FILE, folder / LINEAR_FILE]
    for f in files:
        if not f.is_file():
            raise LdIOError(f"LPIPS weights: {f} is missing (see ldcore.lpips)", path=str(f))
    net = build()
    backbone = torch.load(files[0], map_location="cpu", weights_only=True)
    net.features.load_state_dict(
        {k.removeprefix("features."): v for k, v in backbone.items() if k.startswith("features.")}
    )
    linear = torch.load(files[1], map_location="cpu", weights_only=True)
    for k, lin in enumerate(net.lins):
        lin.load_state_dict({"weight": linear[f"lin{k}.model.1.weight"]})
    return net


def _tensor(image: np.ndarray) -> torch.Tensor:
    torch = _torch()
    a = np.asarray(image)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"images must be (H, W, 3) uint8, got {a.dtype} {a.shape}")
    # A copy: the arrays ldcore hands out are read-only, which torch warns about.
    t = torch.from_numpy(np.array(a, dtype=np.float32)).permute(2, 0, 1)
    return (t / 127.5 - 1.0).unsqueeze(0)


def distance(a: np.ndarray, b: np.ndarray, net: torch.nn.Module) -> float:
    """LPIPS between two (H, W, 3) uint8 images of one size (both sides ≥ 32 px)."""
    torch = _torch()
    if np.shape(a) != np.shape(b):
        raise ValueError(f"images differ in shape: {np.shape(a)} and {np.shape(b)}")
    with torch.no_grad():
        return float(net(_tensor(a), _tensor(b))[0])


def distance_and_note(
    a: np.ndarray, b: np.ndarray, weights: str | os.PathLike[str] | None = None
) -> tuple[float, str]:
    """LPIPS between ``a`` and ``b`` with the weights of ``weights_dir(weights)``, and a note
    saying which (what ``ldcore.eval(..., lpips=True)`` reports)."""
    net = load(weights)
    return distance(a, b, net), f"LPIPS v0.1 (AlexNet) with the weights in {weights_dir(weights)}"
