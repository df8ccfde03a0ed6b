"""Offline backends that need no weights: ``classic`` segmentation and ``classic`` depth.

Segmentation
    SLIC superpixels (CIELAB) on a working copy of the photo (longer side 320 px), merged
    over their region-adjacency graph by a size-aware (Ward) colour cost scaled by the
    strength of the shared boundary, until a handful to a few dozen regions remain.
    "Things" are salient, compact regions: superpixel saliency (background-weighted
    contrast after Zhu et al. 2014, contrast to the top/left/right border, and
    spectral-residual saliency, with a mild centre prior) seeds GrabCut; its foreground,
    snapped to superpixels, gives one thing per compact connected component, which then
    absorbs stuff regions hanging off it (a head above a torso). Bright, unsaturated regions
    high in the frame are "backdrop" (sky, a light wall), never things. Everything else is
    stuff. A thing's score is its saliency contrast, ``s_in / (s_in + s_out)``.

Depth
    A blend of a vertical-position prior (lower in the frame = nearer; a thing takes the
    depth of its lowest part, where it meets the ground), a small "things stand in front"
    offset and per-segment silhouette inflation (square root of the distance transform
    inside each segment, so a silhouette's rim is farther than its middle); backdrop
    segments go to the far end. Normalised to [0, 1] with 1 = nearest.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from . import ops
from .results import DepthMap, Segmentation, SegmentInfo, fill_from_nearest, upsample_labels

WORK_SIDE = 320  # longer side of the working copy


@dataclass(frozen=True)
class ClassicParams:
    """Tuning of the classic segmentation (defaults chosen on portraits and landscapes)."""

    work_side: int = WORK_SIDE
    n_superpixels: int = 300  # the saliency's geodesic distances cost O(n^3): keep it <= ~600
    compactness: float = 10.0
    # Merge until the cheapest merge costs more than this (Ward cost per image pixel,
    # CIELAB units squared, scaled by the boundary factor), ...
    merge_threshold: float = 6.0
    # ... but never leave more than max_segments or fewer than min_segments regions.
    max_segments: int = 32
    min_segments: int = 4
    # Regions smaller than this fraction of the image are always merged.
    min_region_frac: float = 0.002
    # Things.
    find_things: bool = True
    max_things: int = 4
    min_thing_frac: float = 0.01
    max_thing_frac: float = 0.65
    min_thing_solidity: float = 0.35
    grabcut_side: int = 160
    grabcut_iters: int = 4
    grabcut_pr_factor: float = 0.5
    grabcut_bg_factor: float = 0.3
    # Growing things by stuff regions that hang off them (see _absorb_into_things).
    absorb_shared: float = 0.15
    absorb_saliency: float = 0.4
    absorb_max_area: float = 0.6


def _working_copy(rgb: np.ndarray, side: int) -> np.ndarray:
    h, w = rgb.shape[:2]
    s = min(1.0, side / float(max(h, w)))
    if s >= 1.0:
        return rgb
    return cv2.resize(
        rgb, (max(1, round(w * s)), max(1, round(h * s))), interpolation=cv2.INTER_AREA
    )


def rgb_to_lab(rgb: np.ndarray) -> np.ndarray:
    """uint8 RGB -> float32 CIELAB (L in 0..100)."""
    return cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)


def spectral_residual_saliency(grey: np.ndarray, size: int = 64) -> np.ndarray:
    """Hou & Zhang (2007) spectral-residual saliency, resized back, in [0, 1]."""
    h, w = grey.shape
    g = cv2.resize(grey.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA)
    f = np.fft.fft2(g)
    log_amp = np.log(np.abs(f) + 1e-8).astype(np.float32)
    residual = log_amp - cv2.blur(log_amp, (3, 3), borderType=cv2.BORDER_REPLICATE)
    sal = np.abs(np.fft.ifft2(np.exp(residual + 1j * np.angle(f)))) ** 2
    sal = cv2.GaussianBlur(sal.astype(np.float32), (0, 0), sigmaX=size / 24.0)
    sal = cv2.resize(sal, (w, h), interpolation=cv2.INTER_LINEAR)
    return _norm(sal)


def _rnorm(x: np.ndarray, weights: np.ndarray, pct: float = 97.0) -> np.ndarray:
    """Normalise to [0, 1] with the area-weighted ``pct`` percentile as the top."""
    x = np.asarray(x, dtype=np.float64)
    order = np.argsort(x)
    cw = np.cumsum(weights[order])
    if cw[-1] <= 0:
        return np.zeros_like(x)
    hi = x[order][min(int(np.searchsorted(cw, pct / 100.0 * cw[-1])), x.size - 1)]
    lo = float(x.min())
    if hi - lo < 1e-12:
        return np.zeros_like(x)
    return np.clip((x - lo) / (hi - lo), 0.0, 1.0)


def _norm(x: np.ndarray) -> np.ndarray:
    x = np.asarray(x, dtype=np.float32)
    lo, hi = float(x.min()), float(x.max())
    if hi - lo < 1e-12:
        return np.zeros_like(x)
    return (x - lo) / (hi - lo)


class _Graph:
    """Superpixels: per-region statistics and adjacency with boundary statistics."""

    def __init__(self, labels: np.ndarray, lab: np.ndarray) -> None:
        self.labels = labels
        n = int(labels.max()) + 1
        self.n = n
        flat = labels.ravel()
        self.count = np.bincount(flat, minlength=n).astype(np.float64)
        safe = np.maximum(self.count, 1.0)
        self.mean = np.stack(
            [np.bincount(flat, weights=lab[..., c].ravel(), minlength=n) / safe for c in range(3)],
            axis=1,
        )
        h, w = labels.shape
        ys, xs = np.mgrid[0:h, 0:w]
        self.cy = np.bincount(flat, weights=ys.ravel(), minlength=n) / safe / max(h - 1, 1)
        self.cx = np.bincount(flat, weights=xs.ravel(), minlength=n) / safe / max(w - 1, 1)

        # Colour gradient magnitude (sum over CIELAB channels of the Sobel magnitude).
        grad = np.zeros((h, w), dtype=np.float32)
        for c in range(3):
            gx = cv2.Sobel(lab[..., c], cv2.CV_32F, 1, 0, ksize=3)
            gy = cv2.Sobel(lab[..., c], cv2.CV_32F, 0, 1, ksize=3)
            grad += cv2.magnitude(gx, gy)
        self.grad = grad

        a_parts, b_parts, g_parts = [], [], []
        for la, lb, ga, gb in (
            (labels[:, :-1], labels[:, 1:], grad[:, :-1], grad[:, 1:]),
            (labels[:-1, :], labels[1:, :], grad[:-1, :], grad[1:, :]),
        ):
            diff = la != lb
            a_parts.append(la[diff])
            b_parts.append(lb[diff])
            g_parts.append(np.maximum(ga[diff], gb[diff]))
        a = np.concatenate(a_parts).astype(np.int64)
        b = np.concatenate(b_parts).astype(np.int64)
        g = np.concatenate(g_parts).astype(np.float64)
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        key = lo * n + hi
        uniq, inv = np.unique(key, return_inverse=True)
        self.edge_len = np.bincount(inv).astype(np.float64)
        self.edge_grad = np.bincount(inv, weights=g) / self.edge_len
        self.edge_a = (uniq // n).astype(np.int64)
        self.edge_b = (uniq % n).astype(np.int64)
        border = np.zeros(n, dtype=bool)
        border[np.unique(labels[0, :])] = True
        border[np.unique(labels[:, 0])] = True
        border[np.unique(labels[:, -1])] = True
        self.border_tlr = border  # touches the top, left or right edge


def _region_saliency(g: _Graph, sr: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Saliency of each superpixel in [0, 1].

    Background-weighted contrast after Zhu et al. (CVPR 2014, "robust background
    detection"): a region's boundary connectivity (how much of it, reached by geodesic
    colour paths, lies on the image border relative to its extent) gives its probability
    of being background; saliency is contrast to likely-background regions, spatially
    weighted, blended with the mean spectral-residual saliency and a mild centre prior.
    The bottom edge counts half, because a portrait's subject meets it.
    """
    n = g.n
    flat = g.labels.ravel()
    sr_mean = np.bincount(flat, weights=sr.ravel(), minlength=n) / np.maximum(g.count, 1.0)
    col = g.mean
    dcol = np.sqrt(((col[:, None, :] - col[None, :, :]) ** 2).sum(-1))

    keep = valid[g.edge_a] & valid[g.edge_b]
    ea, eb = g.edge_a[keep], g.edge_b[keep]
    wgt = np.maximum(dcol[ea, eb], 1e-3)
    graph = np.full((n, n), np.inf)
    graph[ea, eb] = wgt
    graph[eb, ea] = wgt
    geo = ops.all_pairs_shortest(graph)
    geo[~np.isfinite(geo)] = 1e6
    sigma_clr = 10.0
    span = np.exp(-(geo**2) / (2 * sigma_clr**2)) * valid[None, :]
    area = (span * g.count[None, :]).sum(1) / max(float(g.count[valid].sum()), 1.0)
    # Border length of each superpixel (in pixels), bottom edge weighted 0.5.
    h, w = g.labels.shape
    blen = np.zeros(n)
    for edge, weight in (
        (g.labels[0, :], 1.0),
        (g.labels[:, 0], 1.0),
        (g.labels[:, -1], 1.0),
        (g.labels[-1, :], 0.5),
    ):
        blen += weight * np.bincount(edge, minlength=n)
    blen /= float(max(h, w))
    bnd_len = (span * blen[None, :]).sum(1)
    bnd_con = bnd_len / np.sqrt(np.maximum(area, 1e-9))
    w_bg = 1.0 - np.exp(-(bnd_con**2) / (2 * 0.35**2))

    dsp2 = (g.cx[:, None] - g.cx[None, :]) ** 2 + (g.cy[:, None] - g.cy[None, :]) ** 2
    w_spa = np.exp(-dsp2 / (2 * 0.25**2)) * (g.count * valid)[None, :]
    ctr = (dcol * w_spa * w_bg[None, :]).sum(1) / np.maximum(w_spa.sum(1), 1e-9)
    # Plain contrast to the top, left and right border regions.
    bset = np.flatnonzero(g.border_tlr & valid)
    bc = np.percentile(dcol[:, bset], 25, axis=1) if bset.size >= 3 else np.zeros(n)
    centre = np.exp(-((g.cx - 0.5) ** 2) / (2 * 0.3**2) - ((g.cy - 0.6) ** 2) / (2 * 0.4**2))
    wts = g.count * valid
    sal = (0.4 * _rnorm(ctr, wts) + 0.35 * _rnorm(bc, wts) + 0.25 * _rnorm(sr_mean, wts)) * (
        0.4 + 0.6 * centre
    )
    sal = np.where(valid, sal, 0.0)
    return _norm(sal)


def _otsu(values: np.ndarray, weights: np.ndarray) -> float:
    order = np.argsort(values)
    v, w = values[order], weights[order]
    cw = np.cumsum(w)
    cm = np.cumsum(w * v)
    total_w, total_m = cw[-1], cm[-1]
    w0 = cw[:-1]
    w1 = total_w - w0
    ok = (w0 > 0) & (w1 > 0)
    if not ok.any():
        return float(v.mean())
    m0 = cm[:-1] / np.maximum(w0, 1e-12)
    m1 = (total_m - cm[:-1]) / np.maximum(w1, 1e-12)
    between = np.where(ok, w0 * w1 * (m0 - m1) ** 2, -1.0)
    i = int(np.argmax(between))
    return float((v[i] + v[i + 1]) / 2.0)


def _sky_like(g: _Graph, members: np.ndarray) -> bool:
    """Bright, unsaturated, high in the frame and reaching its top fifth: sky, not a thing."""
    if members.size == 0:
        return False
    wts = g.count[members]
    lab = np.average(g.mean[members], axis=0, weights=wts)
    chroma = float(np.hypot(lab[1], lab[2]))
    cy = float(np.average(g.cy[members], weights=wts))
    reaches_top = float(g.cy[members].min()) < 0.2
    return bool(lab[0] > 55.0 and chroma < 18.0 and cy < 0.55 and reaches_top)


def _find_things(
    small: np.ndarray,
    g: _Graph,
    sal_sp: np.ndarray,
    valid: np.ndarray,
    p: ClassicParams,
) -> tuple[list[np.ndarray], list[float], dict[str, Any]]:
    """Salient compact regions: a list of superpixel-index arrays and their scores."""
    info: dict[str, Any] = {}
    n = g.n
    total = float(g.count[valid].sum())
    if total <= 0:
        return [], [], info
    t = _otsu(sal_sp[valid], g.count[valid])
    t = max(t, 0.3)
    seed = valid & (sal_sp > t)
    info["saliency_threshold"] = round(t, 4)
    if g.count[seed].sum() < p.min_thing_frac * total:
        return [], [], info

    # GrabCut at a small size, seeded from the saliency of the superpixels.
    h, w = g.labels.shape
    s = min(1.0, p.grabcut_side / float(max(h, w)))
    gw, gh = max(8, round(w * s)), max(8, round(h * s))
    lab_small = cv2.resize(g.labels, (gw, gh), interpolation=cv2.INTER_NEAREST)
    sal_px = sal_sp[lab_small]
    valid_px = valid[lab_small]
    mask = np.full((gh, gw), cv2.GC_PR_BGD, dtype=np.uint8)
    mask[sal_px > p.grabcut_pr_factor * t] = cv2.GC_PR_FGD
    mask[sal_px > max(0.85, t + 0.5 * (1 - t))] = cv2.GC_FGD
    mask[sal_px < p.grabcut_bg_factor * t] = cv2.GC_BGD
    mask[~valid_px] = cv2.GC_BGD
    frame = np.zeros((gh, gw), dtype=bool)
    frame[:2, :] = True
    frame[:, :2] = True
    frame[:, -2:] = True
    mask[frame & (mask != cv2.GC_FGD)] = cv2.GC_BGD
    fg_model = np.zeros((1, 65), np.float64)
    bg_model = np.zeros((1, 65), np.float64)
    img = cv2.resize(small, (gw, gh), interpolation=cv2.INTER_AREA)
    fg_px: np.ndarray
    if (mask == cv2.GC_BGD).any() and ((mask == cv2.GC_PR_FGD) | (mask == cv2.GC_FGD)).any():
        try:
            cv2.setRNGSeed(0)  # GrabCut's GMM init draws from OpenCV's global RNG
            cv2.grabCut(
                cv2.cvtColor(img, cv2.COLOR_RGB2BGR),
                mask,
                (0, 0, 1, 1),  # the rect is ignored with GC_INIT_WITH_MASK
                bg_model,
                fg_model,
                p.grabcut_iters,
                cv2.GC_INIT_WITH_MASK,
            )
            fg_px = (mask == cv2.GC_FGD) | (mask == cv2.GC_PR_FGD)
            info["grabcut"] = True
        except cv2.error:
            fg_px = sal_px > t
            info["grabcut"] = False
    else:
        fg_px = sal_px > t
        info["grabcut"] = False
    fg_full = cv2.resize(fg_px.astype(np.uint8), (w, h), interpolation=cv2.INTER_LINEAR) > 0
    # Snap to superpixels: a superpixel belongs to the foreground if most of it does.
    frac = np.bincount(g.labels.ravel(), weights=fg_full.ravel(), minlength=n) / np.maximum(
        g.count, 1.0
    )
    fg_sp = (frac >= 0.5) & valid

    fg_mask = fg_sp[g.labels]
    fg_mask = ops.fill_holes(fg_mask)
    comp, ncomp = ops.label_components(fg_mask)
    things: list[np.ndarray] = []
    scores: list[float] = []
    candidates = []
    for k in range(1, ncomp + 1):
        cm = comp == k
        area = float(cm.sum())
        if area < p.min_thing_frac * total or area > p.max_thing_frac * total:
            continue
        pts = cv2.findNonZero(cm.astype(np.uint8))
        hull_area = float(cv2.contourArea(cv2.convexHull(pts))) if pts is not None else 0.0
        solidity = area / max(hull_area, 1.0)
        if solidity < p.min_thing_solidity:
            continue
        members = np.unique(g.labels[cm])
        members = members[valid[members]]
        if _sky_like(g, members):
            continue
        # Superpixels that are mostly inside this component.
        inside = np.bincount(g.labels[cm], minlength=n)[members] >= 0.5 * g.count[members]
        members = members[inside]
        if members.size == 0:
            continue
        candidates.append((area, members))
    candidates.sort(key=lambda c: -c[0])
    candidates = candidates[: p.max_things]
    in_thing = np.zeros(n, dtype=bool)
    for _, members in candidates:
        in_thing[members] = True
    rest = valid & ~in_thing
    s_out = float(np.average(sal_sp[rest], weights=g.count[rest])) if rest.any() else 0.0
    for _, members in candidates:
        s_in = float(np.average(sal_sp[members], weights=g.count[members]))
        score = s_in / max(s_in + s_out, 1e-9)
        things.append(members)
        scores.append(float(np.clip(score, 0.0, 1.0)))
    info["things_found"] = len(things)
    return things, scores, info


def _merge_regions(g: _Graph, active: np.ndarray, p: ClassicParams, total_px: float) -> np.ndarray:
    """Hierarchical merging of the ``active`` superpixels; returns a root index per node."""
    n = g.n
    parent = np.arange(n)
    cnt = g.count.copy()
    sums = g.mean * g.count[:, None]
    nbr: list[dict[int, list[float]]] = [dict() for _ in range(n)]
    for a, b, ln, gr in zip(g.edge_a, g.edge_b, g.edge_len, g.edge_grad, strict=True):
        a, b = int(a), int(b)
        if active[a] and active[b]:
            nbr[a][b] = [ln, gr * ln]
            nbr[b][a] = [ln, gr * ln]
    gmed = float(np.median(g.edge_grad)) if g.edge_grad.size else 1.0
    gmed = max(gmed, 1e-6)
    version = np.zeros(n, dtype=np.int64)
    min_px = p.min_region_frac * total_px

    def cost(a: int, b: int) -> float:
        na, nb = cnt[a], cnt[b]
        d2 = float(((sums[a] / na - sums[b] / nb) ** 2).sum())
        ward = na * nb / (na + nb) * d2 / total_px
        ln, gsum = nbr[a][b]
        edge = gsum / max(ln, 1e-9) / gmed
        c = ward * (0.35 + edge)
        if min(na, nb) < min_px:
            c *= 1e-3  # tiny regions go first, whatever their colour
        return c

    heap: list[tuple[float, int, int, int, int]] = []
    for a in range(n):
        for b in nbr[a]:
            if a < b:
                heap.append((cost(a, b), a, b, 0, 0))
    heapq.heapify(heap)
    regions = int(active.sum())
    alive = active.copy()
    while heap and regions > p.min_segments:
        c, a, b, va, vb = heapq.heappop(heap)
        if not (alive[a] and alive[b]) or va != version[a] or vb != version[b]:
            continue
        small_left = min(cnt[a], cnt[b]) < min_px
        if c > p.merge_threshold and regions <= p.max_segments and not small_left:
            break
        # Merge b into a.
        parent[b] = a
        alive[b] = False
        cnt[a] += cnt[b]
        sums[a] += sums[b]
        for k, (ln, gs) in nbr[b].items():
            if k == a:
                continue
            nbr[k].pop(b, None)
            if k in nbr[a]:
                nbr[a][k][0] += ln
                nbr[a][k][1] += gs
            else:
                nbr[a][k] = [ln, gs]
            nbr[k][a] = nbr[a][k]
        nbr[a].pop(b, None)
        nbr[b] = {}
        version[a] += 1
        regions -= 1
        for k in nbr[a]:
            heapq.heappush(heap, (cost(a, k), a, k, int(version[a]), int(version[k])))

    # Resolve roots.
    for i in range(n):
        r = i
        while parent[r] != r:
            r = parent[r]
        parent[i] = r
    return parent


def _absorb_into_things(
    g: _Graph,
    parent: np.ndarray,
    stuff_nodes: np.ndarray,
    things: list[np.ndarray],
    sal_sp: np.ndarray,
    p: ClassicParams,
) -> int:
    """Grow things by merged stuff regions that hang off them (a head above a torso).

    A stuff region is absorbed into a thing when it touches neither the top, left nor right
    image edge, shares at least ``absorb_shared`` of its boundary with the thing, is salient
    enough relative to it and is smaller than it. ``things`` is updated in place.
    """
    absorbed = 0
    for _ in range(2):
        owner = np.full(g.n, -1, dtype=np.int64)  # thing index, or -2 - stuff root
        for k, members in enumerate(things):
            owner[members] = k
        st = np.flatnonzero(stuff_nodes & (owner == -1))
        owner[st] = -2 - parent[st]
        oa, ob = owner[g.edge_a], owner[g.edge_b]
        changed = False
        roots = np.unique(parent[st])
        for r in roots:
            code = -2 - r
            members = st[parent[st] == r]
            if g.border_tlr[members].any():
                continue
            area = float(g.count[members].sum())
            on_a, on_b = oa == code, ob == code
            edge_any = (on_a ^ on_b) & (oa != ob)
            perim = float(g.edge_len[edge_any].sum())
            perim += float(np.bincount(g.labels[-1, :], minlength=g.n)[members].sum())
            if perim <= 0:
                continue
            sal_r = float(np.average(sal_sp[members], weights=g.count[members]))
            for k, tm in enumerate(things):
                if not tm.size:
                    continue
                shared = float(g.edge_len[(on_a & (ob == k)) | (on_b & (oa == k))].sum())
                t_area = float(g.count[tm].sum())
                t_sal = float(np.average(sal_sp[tm], weights=g.count[tm]))
                if (
                    shared >= p.absorb_shared * perim
                    and sal_r >= p.absorb_saliency * t_sal
                    and area <= p.absorb_max_area * t_area
                ):
                    things[k] = np.concatenate([tm, members])
                    stuff_nodes[members] = False
                    absorbed += 1
                    changed = True
                    break
        if not changed:
            break
    return absorbed


def classic_segment(
    rgb: np.ndarray,
    *,
    taken: np.ndarray | None = None,
    params: ClassicParams | None = None,
) -> Segmentation:
    """Panoptic-style segmentation without weights.

    ``taken`` (bool H x W) marks pixels another backend already labelled (e.g. persons):
    they get label 0 in the returned map and are ignored; every other pixel gets a segment.
    """
    p = params or ClassicParams()
    h, w = rgb.shape[:2]
    small = _working_copy(rgb, p.work_side)
    sh, sw = small.shape[:2]
    lab = rgb_to_lab(small)

    sp = ops.slic_superpixels(lab, p.n_superpixels, p.compactness)
    g = _Graph(sp, lab)

    if taken is not None and taken.any():
        taken_small = cv2.resize(taken.astype(np.uint8), (sw, sh), interpolation=cv2.INTER_AREA)
        frac = np.bincount(
            sp.ravel(), weights=taken_small.ravel().astype(np.float64), minlength=g.n
        )
        valid = frac / np.maximum(g.count, 1.0) < 0.5
    else:
        valid = np.ones(g.n, dtype=bool)
    valid &= g.count > 0
    total_px = float(g.count[valid].sum())
    info: dict[str, Any] = {
        "work_size": [sw, sh],
        "superpixels": int(g.n),
    }
    segments: list[SegmentInfo] = []
    node_label = np.zeros(g.n, dtype=np.int32)
    if total_px == 0:
        out = np.zeros((h, w), dtype=np.int32)
        return Segmentation(out, [], "classic", None, info)

    things: list[np.ndarray] = []
    scores: list[float] = []
    if p.find_things:
        grey = cv2.cvtColor(small, cv2.COLOR_RGB2GRAY)
        sr = spectral_residual_saliency(grey)
        sal_sp = _region_saliency(g, sr, valid)
        things, scores, tinfo = _find_things(small, g, sal_sp, valid, p)
        info.update(tinfo)

    in_thing = np.zeros(g.n, dtype=bool)
    for members in things:
        in_thing[members] = True

    stuff_nodes = valid & ~in_thing
    parent = _merge_regions(g, stuff_nodes, p, total_px)
    if things:
        absorbed = _absorb_into_things(g, parent, stuff_nodes, things, sal_sp, p)
        if absorbed:
            info["absorbed_regions"] = absorbed
            for members in things:
                in_thing[members] = True
            stuff_nodes = valid & ~in_thing
    next_id = 1
    for members, score in zip(things, scores, strict=True):
        node_label[members] = next_id
        segments.append(SegmentInfo(next_id, True, -1, score, "salient object"))
        next_id += 1
    roots = np.unique(parent[stuff_nodes])
    # Order stuff ids by area, largest first (stable and readable).
    root_area = np.array([g.count[stuff_nodes & (parent == r)].sum() for r in roots])
    for r in roots[np.argsort(-root_area, kind="stable")]:
        members = np.flatnonzero(stuff_nodes & (parent == r))
        node_label[members] = next_id
        name = "backdrop" if _sky_like(g, members) else "region"
        segments.append(SegmentInfo(next_id, False, -1, 1.0, name))
        next_id += 1

    small_labels = node_label[sp]
    full = upsample_labels(small_labels, (w, h))
    if taken is not None and taken.any():
        invalid = (full == 0) & ~taken
        if invalid.any() and (full != 0).any():
            full = fill_from_nearest(full, invalid)
        full[taken] = 0
    elif (full == 0).any():
        full = fill_from_nearest(full, full == 0)
    present = set(np.unique(full).tolist())
    segments = [s for s in segments if s.id in present]
    info["segments"] = len(segments)
    info["things"] = sum(1 for s in segments if s.isthing)
    return Segmentation(full.astype(np.int32), segments, "classic", None, info)


@dataclass(frozen=True)
class ClassicDepthParams:
    """Weights of the classic depth blend (chosen on portraits and stereo_motorcycle)."""

    work_side: int = WORK_SIDE
    w_vertical: float = 0.75
    w_thing: float = 0.05
    w_inflate: float = 0.2
    stuff_inflate: float = 0.5  # inflation of stuff relative to things


def classic_depth(
    rgb: np.ndarray,
    panoptic: np.ndarray,
    isthing: dict[int, bool],
    params: ClassicDepthParams | None = None,
    far: set[int] | None = None,
) -> DepthMap:
    """Depth from priors: vertical position, things in front, silhouette inflation.

    ``isthing`` maps segment id -> thing?; ``far`` holds ids of segments known to be the
    backdrop (sky), which are put at the far end.
    """
    p = params or ClassicDepthParams()
    h, w = panoptic.shape
    s = min(1.0, p.work_side / float(max(h, w)))
    sw, sh = max(1, round(w * s)), max(1, round(h * s))
    labels = (
        panoptic if s >= 1.0 else cv2.resize(panoptic, (sw, sh), interpolation=cv2.INTER_NEAREST)
    ).astype(np.int64)
    ids, inv = np.unique(labels, return_inverse=True)
    inv = inv.reshape(labels.shape)
    k = ids.size
    rows = np.broadcast_to((np.arange(sh, dtype=np.float32) / max(sh - 1, 1))[:, None], (sh, sw))
    thing_of = np.array([bool(isthing.get(int(i), False)) for i in ids])

    # Distance to the nearest pixel of another segment (image edges do not count).
    edges = np.zeros(labels.shape, dtype=bool)
    edges[:, 1:] |= labels[:, 1:] != labels[:, :-1]
    edges[:, :-1] |= labels[:, 1:] != labels[:, :-1]
    edges[1:, :] |= labels[1:, :] != labels[:-1, :]
    edges[:-1, :] |= labels[1:, :] != labels[:-1, :]
    dt = ops.distance_to_zero(~edges) if edges.any() else None
    if dt is None:
        inflate = np.zeros(labels.shape, np.float32)
    else:
        r = np.sqrt(dt)
        rmax = np.maximum(ops.labeled_max(r, inv, k).astype(np.float32), 1e-6)
        inflate = r / rmax[inv]
        amp = np.where(thing_of, 1.0, p.stuff_inflate).astype(np.float32)
        inflate *= amp[inv]

    # Vertical prior: stuff by pixel row, a thing by the row where it meets the ground.
    bottom = ops.labeled_percentile(rows, inv, k, 95.0).astype(np.float32)
    base = np.where(thing_of[inv], bottom[inv], rows)
    thing = thing_of[inv].astype(np.float32)
    d = p.w_vertical * base + p.w_thing * thing + p.w_inflate * inflate
    if far:
        far_of = np.array([int(i) in far for i in ids])
        if far_of.any():
            d = np.where(far_of[inv], 0.5 * p.w_inflate * inflate, d)
    d = cv2.GaussianBlur(d.astype(np.float32), (0, 0), sigmaX=1.0)
    if s < 1.0:
        d = cv2.resize(d, (w, h), interpolation=cv2.INTER_LINEAR)
    lo, hi = float(d.min()), float(d.max())
    d = (d - lo) / (hi - lo) if hi - lo > 1e-9 else np.full_like(d, 0.5)
    return DepthMap(
        np.clip(d, 0.0, 1.0).astype(np.float32),
        "classic",
        None,
        {"weights": {"vertical": p.w_vertical, "thing": p.w_thing, "inflate": p.w_inflate}},
    )
