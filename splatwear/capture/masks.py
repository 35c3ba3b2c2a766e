"""Garment masks of posed frames: from a folder of user masks, or by keying a garment on a
mannequin before a plain backdrop (OpenCV, extra ``capture``).

Keying (``docs/capture.md``, "Masks"):

1. colour models in CIELAB, each a few k-means clusters with their covariances: the backdrop
   from the image borders (or, with an explicit colour, from the pixels of that chroma), the
   mannequin from the top of the foreground silhouette, its neck (or the explicit colour), the
   garment from the rest of the foreground;
2. per frame, every pixel takes the model with the smallest squared Mahalanobis distance
   (+ log-determinant); that labelling seeds OpenCV's GrabCut (certain / probable garment and
   background), which refines the boundary; small holes enclosed by the garment (a print's
   motifs in a colour like the mannequin's) are filled;
3. across views: a voxel visual hull of the foreground (garment or mannequin, i.e. not
   backdrop) silhouettes of ``carve_views`` views through the SfM cameras; garment pixels whose
   ray misses the hull are removed (this catches keying errors a single view cannot).
"""

from __future__ import annotations

import contextlib
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from splatwear.capture.dataset import View
from splatwear.capture.images import read_image, resize_image
from splatwear.config import PrepareConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.progress import progress

__all__ = ["KeyColours", "parse_key", "import_cv2", "masks_from_folder", "key_masks", "key_agreement", "object_silhouettes",
           "matte_edges", "visual_hull_silhouettes",
           "check_sam2", "sam2_config_name", "parse_box", "sam2_masks"]  # fmt: skip

_HEX = re.compile(r"^#?([0-9a-fA-F]{6})$")
_CHROMA_MATCH = 12.0  # Lab a/b units: explicit colours pick the pixels within this chroma distance


@dataclass
class KeyColours:
    """Explicit key colours (RGB in [0, 1]); ``None`` = detect automatically."""

    backdrop: tuple[float, float, float] | None = None
    mannequin: tuple[float, float, float] | None = None


def parse_key(text: str) -> KeyColours:
    """``auto`` or ``backdrop=#RRGGBB,mannequin=#RRGGBB`` (either part optional)."""
    text = text.strip()
    if text.lower() == "auto":
        return KeyColours()
    colours = {}
    for item in text.split(","):
        name, sep, value = item.partition("=")
        name, match = name.strip().lower(), _HEX.match(value.strip())
        if not sep or name not in ("backdrop", "mannequin") or match is None:
            raise SplatwearError(f"--key {text!r}: expected auto or backdrop=#RRGGBB,mannequin=#RRGGBB")
        h = match.group(1)
        colours[name] = tuple(int(h[i : i + 2], 16) / 255.0 for i in (0, 2, 4))
    return KeyColours(**colours)


def import_cv2():
    """OpenCV, or a one-line error saying how to install it."""
    try:
        import cv2
    except ImportError:
        raise SplatwearError("automatic garment masks need OpenCV: pip install 'splatwear[capture]'") from None
    return cv2


def check_sam2(checkpoint: str | Path, model_config: str | None = None):
    """``sam2.build_sam.build_sam2_video_predictor`` and the model config name for
    ``checkpoint``, or a one-line error saying what is missing (the ``sam2`` package, the
    checkpoint file, a config name when the file name does not tell the model)."""
    path = Path(checkpoint)
    try:
        from sam2.build_sam import build_sam2_video_predictor
    except ImportError:
        raise SplatwearError("SAM2 masks need the sam2 package (pip install 'git+https://github.com/facebookresearch/sam2') "
                             "and a checkpoint file; or use --key auto or --masks DIR")  # fmt: skip
    if not path.is_file():
        raise InputError(path, "SAM2 checkpoint file does not exist (e.g. sam2.1_hiera_small.pt from the SAM2 release)")
    return build_sam2_video_predictor, model_config or sam2_config_name(path)


_SAM2_SIZES = {"tiny": "t", "small": "s", "base_plus": "b+", "large": "l"}


def sam2_config_name(checkpoint: str | Path) -> str:
    """SAM2's config name for a release checkpoint file: ``sam2.1_hiera_small.pt`` →
    ``configs/sam2.1/sam2.1_hiera_s.yaml`` (``sam2_hiera_*`` → ``configs/sam2/…``)."""
    match = re.match(r"^(sam2(?:\.1)?)_hiera_(tiny|small|base_plus|large)$", Path(checkpoint).stem)
    if match is None:
        raise SplatwearError(f"cannot tell the SAM2 model from the file name {Path(checkpoint).name!r}: name it like the release "
                             "(sam2.1_hiera_small.pt) or give --sam2-config configs/sam2.1/sam2.1_hiera_s.yaml")  # fmt: skip
    version, size = match.groups()
    return f"configs/{version}/{version}_hiera_{_SAM2_SIZES[size]}.yaml"


def parse_box(text: str) -> tuple[float, float, float, float]:
    """``x0,y0,x1,y1`` (pixels of the first prepared frame) → a box with x0 < x1, y0 < y1."""
    try:
        box = tuple(float(v) for v in text.split(","))
    except ValueError:
        box = ()
    if len(box) != 4 or not (box[0] < box[2] and box[1] < box[3]):
        raise SplatwearError(f"--sam2-box {text!r}: expected x0,y0,x1,y1 in pixels of the first frame with x0 < x1 and y0 < y1")
    return box


# ---------------------------------------------------------------------- user masks
def masks_from_folder(names: list[str], sizes: list[tuple[int, int]], folder: str | Path) -> list[torch.Tensor]:
    """One (H, W) mask in [0, 1] per frame name from ``folder`` (``NAME.png``/``.jpg``/…; first
    channel, or alpha when present), resized to the frame's (width, height) when the aspect
    ratio agrees. Errors name the frames without a mask and masks of the wrong shape."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InputError(folder, "mask folder does not exist")
    files = {p.stem: p for p in sorted(folder.iterdir()) if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")}
    missing = [n for n in names if n not in files]
    if missing:
        first = ", ".join(missing[:3]) + (", …" if len(missing) > 3 else "")
        raise InputError(folder, f"masks do not match the frames: {len(missing)} of {len(names)} frames have no mask "
                                 f"(first: {first}); name each mask like its frame, e.g. {missing[0]}.png")  # fmt: skip
    masks = []
    for name, (w, h) in zip(names, sizes):
        m = read_image(files[name])
        m = m[..., 3] if m.shape[2] == 4 else m[..., 0]
        mh, mw = m.shape
        if abs(mw / mh - w / h) > 0.01 * (w / h):
            raise InputError(files[name], f"mask is {mw}×{mh} but its frame is {w}×{h} (another aspect ratio); "
                                          "make masks of the same frames")  # fmt: skip
        masks.append(resize_image(m[..., None], w, h)[..., 0].contiguous())
    return masks


# ---------------------------------------------------------------------- colour models
class _ColourModel:
    """A few Lab clusters (k-means) with covariances; ``distance`` = min over clusters of the
    squared Mahalanobis distance, ``score`` adds the log-determinant (a hard-assignment GMM).
    Both take :func:`_quadratic_features` of the pixels: each cluster's distance
    (x − μ)ᵀ Σ⁻¹ (x − μ) is one dot product with its 10 quadratic-form coefficients, so all
    clusters of a frame are one (K, 10) @ (10, N) product in float64."""

    def __init__(self, samples: np.ndarray, components: int, cv2):
        samples = samples.astype(np.float32)
        k = max(1, min(components, len(samples) // 50))
        if k > 1:
            criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.1)
            cv2.setRNGSeed(0)
            _, labels, _ = cv2.kmeans(samples, k, None, criteria, 3, cv2.KMEANS_PP_CENTERS)
            labels = labels[:, 0]
        else:
            labels = np.zeros(len(samples), np.int64)
        self.means, coefficients, logdets = [], [], []
        for j in range(k):
            part = samples[labels == j].astype(np.float64)
            if len(part) < 4:
                continue
            cov = np.cov(part.T) + np.eye(3) * 1.0  # floor: 1 Lab unit (noise, compression)
            mean, precision = part.mean(0), np.linalg.inv(cov)
            self.means.append(mean.astype(np.float32))
            coefficients.append(_quadratic_coefficients(mean - _LAB_CENTRE, precision))
            logdets.append(float(np.linalg.slogdet(cov)[1]))
        self.coefficients = np.stack(coefficients)  # (K, 10)
        self.logdets = np.array(logdets)[:, None]

    def distance(self, features: np.ndarray) -> np.ndarray:
        """(N,) smallest squared Mahalanobis distance of pixels given as (10, N) quadratic features."""
        return self.per_cluster(features).min(0)

    def score(self, features: np.ndarray) -> np.ndarray:
        """(N,) min over clusters of distance² + log det Σ (lower: more likely)."""
        return (self.per_cluster(features) + self.logdets).min(0)

    def per_cluster(self, features: np.ndarray) -> np.ndarray:
        """(K, N) squared Mahalanobis distance of each pixel to each cluster (≥ 0)."""
        return np.maximum(self.coefficients @ features, 0.0)


_TOP = 0.06  # the mannequin's neck: the top this fraction of the silhouette's (or the object's) height
_LAB_CENTRE = np.array([50.0, 0.0, 0.0])  # pixels and means are taken relative to mid-grey (smaller squares)


def _quadratic_features(lab: np.ndarray) -> np.ndarray:
    """(10, N) float64 rows [x₀², x₁², x₂², x₀x₁, x₀x₂, x₁x₂, x₀, x₁, x₂, 1] of Lab pixels (N, 3)
    taken relative to :data:`_LAB_CENTRE`."""
    a, b, c = (lab.astype(np.float64) - _LAB_CENTRE).T
    return np.stack([a * a, b * b, c * c, a * b, a * c, b * c, a, b, c, np.ones_like(a)])


def _quadratic_coefficients(mean: np.ndarray, precision: np.ndarray) -> np.ndarray:
    """(10,) coefficients with features · coefficients = (x − mean)ᵀ P (x − mean) (P symmetric)."""
    p, pm = precision, precision @ mean
    return np.array([p[0, 0], p[1, 1], p[2, 2], 2 * p[0, 1], 2 * p[0, 2], 2 * p[1, 2], -2 * pm[0], -2 * pm[1], -2 * pm[2], mean @ pm])


def _lab(image: np.ndarray, cv2) -> np.ndarray:
    return cv2.cvtColor(np.ascontiguousarray(image, dtype=np.float32), cv2.COLOR_RGB2Lab)


def _chroma_samples(labs: list[np.ndarray], rgb: tuple[float, float, float], cv2) -> np.ndarray:
    target = _lab(np.array([[rgb]], np.float32), cv2)[0, 0]
    pixels = np.concatenate([lab.reshape(-1, 3) for lab in labs])
    return pixels[np.linalg.norm(pixels[:, 1:] - target[1:], axis=1) < _CHROMA_MATCH]


def _largest_components(mask: np.ndarray, cv2, keep_fraction: float = 0.05) -> np.ndarray:
    """Connected components of a boolean mask at least ``keep_fraction`` of the largest."""
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count <= 1:
        return mask
    areas = stats[1:, cv2.CC_STAT_AREA]
    keep = np.flatnonzero(areas >= keep_fraction * areas.max()) + 1
    return np.isin(labels, keep)


def _subsample(pixels: np.ndarray, limit: int, rng: np.random.Generator) -> np.ndarray:
    return pixels if len(pixels) <= limit else pixels[rng.choice(len(pixels), limit, replace=False)]


@dataclass
class _Models:
    backdrop: _ColourModel
    mannequin: _ColourModel | None  # None: no mannequin told apart from the garment
    garment: _ColourModel
    mannequin_share: float  # of the clustered object pixels


def _fill_holes(mask: np.ndarray, cv2, max_fraction: float | None = None) -> np.ndarray:
    """``mask`` with the regions not connected to the image border (4-connected) filled: every
    one, or with ``max_fraction`` those of at most that fraction of the mask's area."""
    outside = np.pad(~mask, 1, constant_values=True).astype(np.uint8)
    if max_fraction is None:
        cv2.floodFill(outside, None, (0, 0), 2)
        return mask | (outside[1:-1, 1:-1] != 2)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(outside, connectivity=4)
    border = labels[0, 0]
    small = np.flatnonzero(stats[:, cv2.CC_STAT_AREA] <= max_fraction * mask.sum())
    return mask | np.isin(labels[1:-1, 1:-1], small[small != border])


def _fit_models(labs: list[np.ndarray], valid: list[np.ndarray], config: PrepareConfig, key: KeyColours, cv2,
                foregrounds: list[np.ndarray] | None = None,
                object_pixels: list[tuple[np.ndarray, np.ndarray]] | None = None) -> _Models:  # fmt: skip
    """Backdrop, mannequin and garment colour models from sample frames (Lab, valid pixels).
    The foreground (not backdrop, holes filled; or the given ``foregrounds``, boolean (H, W)
    per frame, whose outside is then the backdrop's sample, in ``object_backdrop_components``
    clusters: a room has many colours) is clustered; without an explicit
    mannequin colour, the mannequin's clusters are those concentrated at the top of the
    silhouettes (its neck): the one with the largest share of its pixels in the top 6 % (unless it
    is half the foreground or more: that is the garment), any
    with at least 3× as large a share there as the foreground has, and any cluster that is the
    same material lit otherwise (:func:`_lit_alike`: the neck is often in shade, the arms
    in the light). With ``object_pixels`` (per frame two boolean (H, W) masks,
    :func:`_object_pixels`: where the object's SfM points fall, and those of them at the
    object's top) the clustered pixels are the first and the top is the second, not the
    silhouettes' pixels and top rows (in a room a silhouette takes in a band of wall). Clusters
    so chosen that hold more than ``mannequin_max_share`` of the pixels are the object's main
    material, not a mannequin (a skull, a white tee on a white mannequin): then there is no
    mannequin model and the whole object is the garment."""
    rng = np.random.default_rng(0)
    if foregrounds is not None:
        backdrop_px = np.concatenate([lab[ok & ~fg] for lab, ok, fg in zip(labs, valid, foregrounds)])
    elif key.backdrop is None:
        border = []
        for lab, ok in zip(labs, valid):
            h, w = ok.shape
            b = max(1, int(round(config.key_border * min(h, w))))
            band = np.zeros_like(ok)
            band[:b], band[-b:], band[:, :b], band[:, -b:] = True, True, True, True
            border.append(lab[band & ok])
        backdrop_px = np.concatenate(border)
    else:
        backdrop_px = _chroma_samples(labs, key.backdrop, cv2)
    if len(backdrop_px) < 100:
        raise SplatwearError("keying found almost no backdrop pixels: give --key backdrop=#RRGGBB with the backdrop's colour")
    components = config.key_components if foregrounds is None else config.object_backdrop_components
    backdrop = _ColourModel(_subsample(backdrop_px, 30000, rng), components, cv2)
    pixels, in_top = [], []
    for i, (lab, ok) in enumerate(zip(labs, valid)):
        fg = _foreground(lab, ok, backdrop, config, cv2) if foregrounds is None else foregrounds[i] & ok
        rows = np.flatnonzero(fg.any(1))
        if not len(rows):
            continue
        top = np.zeros_like(fg)
        top[rows[0] : rows[0] + max(2, int(_TOP * (rows[-1] - rows[0] + 1)))] = True
        if object_pixels is not None:
            fg, top = object_pixels[i][0] & ok, object_pixels[i][1]
        pixels.append(lab[fg])
        in_top.append(top[fg])
    if not pixels:
        raise SplatwearError("keying found nothing before the backdrop: check --key backdrop=#RRGGBB")
    pixels, in_top = np.concatenate(pixels), np.concatenate(in_top)
    pick = rng.choice(len(pixels), min(len(pixels), 60000), replace=False)
    pixels, in_top = pixels[pick], in_top[pick]
    clusters = _ColourModel(pixels, config.key_components + 4, cv2)
    nearest = clusters.per_cluster(_quadratic_features(pixels)).argmin(0)
    if key.mannequin is None:
        share = np.array([in_top[nearest == j].mean() if (nearest == j).any() else 0.0 for j in range(len(clusters.means))])
        size = np.bincount(nearest, minlength=len(clusters.means)) / len(nearest)
        topmost = (share == share.max()) & (size < 0.5)  # the neck tops the silhouette; the garment is most of it
        is_mannequin = _lit_alike((share >= 3 * in_top.mean()) | topmost, np.array(clusters.means), config.mannequin_shading_ratio)
        if size[is_mannequin].sum() > config.mannequin_max_share:  # the object's main material: no mannequin apart from it
            is_mannequin[:] = False
    else:
        target = _lab(np.array([[key.mannequin]], np.float32), cv2)[0, 0]
        is_mannequin = np.array([np.linalg.norm(m[1:] - target[1:]) < _CHROMA_MATCH for m in clusters.means])
    mannequin_px, garment_px = pixels[is_mannequin[nearest]], pixels[~is_mannequin[nearest]]
    if len(mannequin_px) < 50 and key.mannequin is not None:
        raise SplatwearError("keying found no mannequin of the colour given in --key mannequin=#RRGGBB: check it")
    if len(garment_px) < 100:
        raise SplatwearError("keying found no garment between backdrop and mannequin: check the --key colours")
    mannequin = _ColourModel(mannequin_px, 2, cv2) if len(mannequin_px) >= 50 else None
    return _Models(backdrop, mannequin, _ColourModel(garment_px, config.key_components + 2, cv2), len(mannequin_px) / len(pixels))


def _lit_alike(chosen: np.ndarray, means: np.ndarray, ratio: float) -> np.ndarray:
    """``chosen`` (K,) bool clusters plus every cluster of the same material lit otherwise:
    Lab means (K, 3) within ``_CHROMA_MATCH`` / 2 in chroma (a, b) of a chosen one, with a
    lightness L from the chosen one's / ``ratio`` up to ``ratio`` × it (a neck in shade, arms
    in the light, the side of the mannequin away from the room's light), and so on from each
    cluster added (a lit arm chosen, its shade two steps down). Not beyond: a dark garment's
    folds may share a white mannequin's neutral chroma."""
    out, added = chosen.copy(), chosen.copy()
    while added.any():
        grown = out.copy()
        for j in np.flatnonzero(added):
            chroma = np.linalg.norm(means[:, 1:] - means[j, 1:], axis=1) < 0.5 * _CHROMA_MATCH
            grown |= chroma & (means[:, 0] >= means[j, 0] / ratio) & (means[:, 0] <= ratio * max(means[j, 0], 1.0))
        added, out = grown & ~out, grown
    return out


def _foreground(lab: np.ndarray, valid: np.ndarray, backdrop: _ColourModel, config: PrepareConfig, cv2) -> np.ndarray:
    """Pixels unlike the backdrop (opened, the large connected parts, holes filled)."""
    return _foreground_of_distance(backdrop.distance(_quadratic_features(lab.reshape(-1, 3))).reshape(lab.shape[:2]), valid, config, cv2)


def _foreground_of_distance(backdrop_distance: np.ndarray, valid: np.ndarray, config: PrepareConfig, cv2) -> np.ndarray:
    """:func:`_foreground` from the (H, W) squared Mahalanobis distance to the backdrop model."""
    far = backdrop_distance > config.key_threshold
    fg = cv2.morphologyEx((far & valid).astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)).astype(bool)
    return _fill_holes(_largest_components(fg, cv2), cv2)


def _key_one(image: np.ndarray, models: _Models, config: PrepareConfig, cv2,
             silhouette: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """(garment, foreground) boolean masks (H, W) of one frame (RGB float in [0, 1]): colour
    classification seeding GrabCut at ``grabcut_long_side``, run in the keyed garment's bounding
    box grown by ``grabcut_margin`` of the long side (outside it the seeds stand, and GrabCut's
    cost, which grows with the pixels it is given, is not spent). Seeds: certain background = close
    to the backdrop model and outside the silhouette; probable background = the rest of the
    backdrop outside it and the mannequin; probable garment = garment, and backdrop-coloured
    holes inside the silhouette; certain garment = the garment label eroded by 2 px. With
    ``silhouette`` (boolean (H, W): garment and mannequin, e.g. :func:`object_silhouettes` in a
    room) that is the foreground, certain background is everything a margin outside it, and
    pixels inside it labelled backdrop are probable background (not garment: the silhouette
    may take in a band of the room); the foreground returned is then the garment and the pixels
    labelled mannequin (for the visual hull: the silhouette's band of room is not carved
    otherwise)."""
    h, w = image.shape[:2]
    scale = min(1.0, config.grabcut_long_side / max(h, w))
    small = cv2.resize(image, (max(1, round(w * scale)), max(1, round(h * scale))), interpolation=cv2.INTER_AREA) if scale < 1 else image
    shape = small.shape[:2]
    lab = _lab(small, cv2)
    valid = small.sum(2) > 1e-3  # undistortion leaves black outside the source image
    features = _quadratic_features(lab.reshape(-1, 3))
    backdrop = models.backdrop.per_cluster(features)
    backdrop_score = (backdrop + models.backdrop.logdets).min(0)
    mannequin_score = np.full(features.shape[1], np.inf) if models.mannequin is None else models.mannequin.score(features)
    label = np.stack([backdrop_score, mannequin_score, models.garment.score(features)]).argmin(0).reshape(shape)
    backdrop_distance = backdrop.min(0).reshape(shape)
    keyed = silhouette is None
    if keyed:
        silhouette = _foreground_of_distance(backdrop_distance, valid, config, cv2)
        near_backdrop = backdrop_distance < 0.5 * config.key_threshold
    else:
        silhouette = _resize_bool(silhouette, shape, cv2) & valid
        near_backdrop = ~_dilate(silhouette, max(2, round(config.grabcut_margin * max(shape))), cv2)
    garment = silhouette & ((label == 2) | ((label == 0) & keyed))  # keyed: backdrop-coloured holes may be garment
    garment = _largest_components(cv2.morphologyEx(garment.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8)).astype(bool), cv2)
    seed = np.full(shape, cv2.GC_PR_BGD, np.uint8)
    seed[(~silhouette & near_backdrop) | ~valid] = cv2.GC_BGD
    seed[garment] = cv2.GC_PR_FGD
    seed[cv2.erode((garment & (label == 2)).astype(np.uint8), np.ones((5, 5), np.uint8)).astype(bool)] = cv2.GC_FGD
    if garment.any() and config.grabcut_iterations > 0:
        rows, cols = np.flatnonzero(garment.any(1)), np.flatnonzero(garment.any(0))
        pad = max(2, round(config.grabcut_margin * max(shape)))
        crop = np.s_[max(0, rows[0] - pad) : rows[-1] + pad + 1, max(0, cols[0] - pad) : cols[-1] + pad + 1]
        seed_crop = np.ascontiguousarray(seed[crop])
        image8 = (np.clip(small[crop], 0, 1) * 255 + 0.5).astype(np.uint8)
        if (seed_crop == cv2.GC_BGD).any() or (seed_crop == cv2.GC_PR_BGD).any():  # GrabCut needs background samples
            bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
            bgr = np.ascontiguousarray(image8[..., ::-1])
            cv2.grabCut(bgr, seed_crop, None, bgd, fgd, config.grabcut_iterations, cv2.GC_INIT_WITH_MASK)
            seed[crop] = seed_crop
        garment = _largest_components((seed == cv2.GC_FGD) | (seed == cv2.GC_PR_FGD), cv2)
    garment = _fill_holes(garment, cv2, config.key_hole_fraction)
    foreground = garment | (silhouette if keyed else silhouette & (label == 1))
    return _resize_bool(garment, (h, w), cv2), _resize_bool(foreground, (h, w), cv2)


def _resize_bool(mask: np.ndarray, shape: tuple[int, int], cv2) -> np.ndarray:
    """A boolean mask resized to (H, W) (bilinear, ≥ 0.5)."""
    if mask.shape == tuple(shape):
        return mask
    return cv2.resize(mask.astype(np.float32), (shape[1], shape[0]), interpolation=cv2.INTER_LINEAR) >= 0.5


def _dilate(mask: np.ndarray, radius: int, cv2) -> np.ndarray:
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
    return cv2.dilate(mask.astype(np.uint8), kernel).astype(bool)


def matte_edges(image: np.ndarray, garment: np.ndarray, cv2, band: int = 3, sigma: float = 3.0) -> np.ndarray:
    """Soft mask (H, W) float32 of a binary garment mask: inside and outside (``band`` px from
    the edge) stay 1 and 0; an edge pixel x takes α = clip((x − B)·(F − B) / ‖F − B‖², 0, 1),
    the fraction of the local garment colour F in it against the local background colour B
    (Gaussian-weighted means, σ = ``sigma`` px, of the pixels well inside / well outside). Blur
    and compression mix colours across the edge; this puts the edge where the mix is even."""
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * band + 1, 2 * band + 1))
    g8 = garment.astype(np.uint8)
    inner = cv2.erode(g8, kernel).astype(np.float32)
    outer = 1.0 - cv2.dilate(g8, kernel).astype(np.float32)
    edge = (inner == 0) & (outer == 0)

    def local_mean(weight):
        num = cv2.GaussianBlur(image * weight[..., None], (0, 0), sigma)
        den = cv2.GaussianBlur(weight, (0, 0), sigma)[..., None]
        return num / np.maximum(den, 1e-6), den[..., 0] > 1e-3

    fore, has_fore = local_mean(inner)
    back, has_back = local_mean(outer)
    d = fore - back
    alpha = ((image - back) * d).sum(2) / np.maximum((d * d).sum(2), 1e-6)
    alpha = np.where(has_fore & has_back & ((d * d).sum(2) > 1e-4), np.clip(alpha, 0, 1), garment.astype(np.float32))
    return np.where(edge, alpha, inner).astype(np.float32)


def _spread(n: int, k: int) -> list[int]:
    return sorted(set(np.linspace(0, n - 1, min(n, k)).round().astype(int).tolist()))


def _key_models(images: list[np.ndarray], config: PrepareConfig, key: KeyColours | None, cv2,
               silhouettes: list[np.ndarray] | None = None, views: list[View] | None = None,
               object_points: np.ndarray | None = None) -> _Models:  # fmt: skip
    """The colour models of the key, fitted on 12 frames spread over ``images`` (RGB float)
    (with ``silhouettes``, on ``object_model_frames`` frames, and their foregrounds are those;
    with the ``views`` and the object's SfM points ``object_points`` (N, 3) too, the pixels
    those fall on, :func:`_object_pixels`)."""
    sample = _spread(len(images), 12 if silhouettes is None else config.object_model_frames)
    labs = [_lab(images[i], cv2) for i in sample]
    foregrounds = None if silhouettes is None else [silhouettes[i] for i in sample]
    pixels = None
    if foregrounds is not None and object_points is not None:
        from splatwear.capture.world import up_from_cameras

        height = object_points.astype(np.float64) @ up_from_cameras([v.camera for v in views])
        low, high = np.percentile(height, [1, 99])  # a few strays do not set the object's height
        top = object_points[height >= high - _TOP * (high - low)]
        pixels = [_object_pixels(views[i], object_points, top, silhouettes[i], config, cv2) for i in sample]
    return _fit_models(labs, [images[i].sum(2) > 1e-3 for i in sample], config, key or KeyColours(), cv2, foregrounds, pixels)


def _object_pixels(view: View, points: np.ndarray, top: np.ndarray, silhouette: np.ndarray, config: PrepareConfig,
                   cv2) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Two boolean (H, W) masks of one view: the pixels within 1 px of the projections of the
    object's points (N, 3) inside its ``silhouette`` (H, W) — the object's own colours, whichever
    point is in front there —, and those of them within ``object_point_radius`` of the long side
    of the projections of its ``top`` points (M, 3) (the mannequin's neck)."""
    def near(pts, radius):
        dots = np.zeros(silhouette.shape, np.uint8)
        uv, _, ok = _project(view, pts)
        dots[uv[ok, 1], uv[ok, 0]] = 1
        return _dilate(dots, radius, cv2) & silhouette

    on_object = near(points, 1)
    return on_object, on_object & near(top, max(1, round(config.object_point_radius * max(silhouette.shape))))


def key_masks(views: list[View], config: PrepareConfig, key: KeyColours | None = None, carve: bool = True,
              show_progress: bool | None = None, silhouettes: list[np.ndarray] | None = None,
              object_points: np.ndarray | None = None) -> tuple[list[torch.Tensor], dict]:  # fmt: skip
    """Keyed garment masks (H, W) float32 in [0, 1] (soft at the edges) of posed, undistorted views, and a report
    (colour model sizes, pixels removed by carving). ``carve`` needs at least 3 views. With
    ``silhouettes`` (boolean (H, W) per view, garment and mannequin: :func:`object_silhouettes`)
    the backdrop is whatever lies outside them, so it may be any room; only the garment and the
    mannequin are told apart by colour, from the pixels the object's SfM points
    ``object_points`` (N, 3) fall on when given (:func:`_object_pixels`)."""
    cv2 = import_cv2()
    images = [v.image.numpy() for v in views]
    models = _key_models(images, config, key, cv2, silhouettes, views, object_points)
    garments, foregrounds = [], []
    for i, image in enumerate(progress(images, "keying masks", total=len(images), enabled=show_progress)):
        g, f = _key_one(image, models, config, cv2, None if silhouettes is None else silhouettes[i])
        garments.append(g)
        foregrounds.append(f)
    report = {"backdrop_clusters": len(models.backdrop.means), "mannequin_clusters": 0 if models.mannequin is None else len(models.mannequin.means),
              "mannequin_share": round(models.mannequin_share, 4),
              "garment_clusters": len(models.garment.means), "carved_fraction": 0.0}  # fmt: skip
    if carve and len(views) >= 3 and config.carve_views >= 3:
        hulls = visual_hull_silhouettes(views, [torch.from_numpy(f) for f in foregrounds], config, cv2)
        before = sum(int(g.sum()) for g in garments)
        garments = [g & h.numpy() for g, h in zip(garments, hulls)]
        report["carved_fraction"] = 1.0 - sum(int(g.sum()) for g in garments) / max(1, before)
    return [torch.from_numpy(matte_edges(image, g, cv2)) for image, g in zip(images, garments)], report


# ---------------------------------------------------------------------- automatic masks
def key_agreement(views: list[View], points: torch.Tensor | None, config: PrepareConfig,
                  track_lengths: torch.Tensor | None = None) -> float:  # fmt: skip
    """How well a colour key would work here, from 12 spread views: the key's foreground
    (everything unlike the backdrop colours sampled at the image border) should hold the
    object's SfM points (recall: the fraction of their projections inside it) and nothing far
    from them (precision: the fraction of it inside their convex hull grown by
    ``grabcut_margin``); returns the smaller of the two means. A plain backdrop scores near 1; a
    room, whose colours recur on and around the garment, scores low (0 when the key finds no
    mannequin or garment at all). ``track_lengths``: as for :func:`object_silhouettes`."""
    cv2 = import_cv2()
    near = _object_points(views, points, config, track_lengths)
    sample = [views[i] for i in _spread(len(views), 12)]
    images = [v.image.numpy() for v in sample]
    try:
        models = _key_models(images, config, KeyColours(), cv2)
    except SplatwearError:
        return 0.0
    recall, precision = [], []
    for view, image in zip(sample, images):
        keyed = _foreground(_lab(image, cv2), image.sum(2) > 1e-3, models.backdrop, config, cv2)
        uv, _, ok = _project(view, near)
        uv = uv[ok]
        if len(uv) < 3:
            continue
        hull = np.zeros(keyed.shape, np.uint8)
        cv2.fillConvexPoly(hull, cv2.convexHull(uv.astype(np.int32)), 1)
        hull = _dilate(hull, max(2, round(config.grabcut_margin * max(keyed.shape))), cv2)
        recall.append(float(keyed[uv[:, 1], uv[:, 0]].mean()))
        precision.append(float((keyed & hull).sum() / max(1, keyed.sum())))
    return float(min(np.mean(recall), np.mean(precision))) if recall else 0.0


def _object_points(views: list[View], points: torch.Tensor | None, config: PrepareConfig,
                   track_lengths: torch.Tensor | None = None) -> np.ndarray:  # fmt: skip
    """(N, 3) float32 SfM points on what the cameras orbit: within ``object_radius`` × the mean
    camera distance of the point the cameras look at, less a floor (:func:`_floor_height`) and
    what lies below it, less points seen in fewer than ``object_min_track`` views (with
    ``track_lengths`` (M,), one per point: two-view points are where SfM's depth noise is) and
    less strays: points whose ``object_neighbours``-th nearest neighbour is farther than
    ``object_stray_factor`` × the median such distance (SfM's mismatches, which would stretch
    every view's hull of the points); an error when fewer than ``object_min_points`` are left."""
    from splatwear.capture.trainer import _axes_meeting_point
    from splatwear.capture.world import up_from_cameras

    if points is None or len(points) == 0:
        raise SplatwearError("automatic masks need the SfM points, and this capture has none: give --masks DIR")
    centre = _axes_meeting_point(views).double().numpy()
    distance = float(np.mean([np.linalg.norm(v.camera.centre.double().numpy() - centre) for v in views]))
    pts = points.double().numpy()
    short = track_lengths.numpy() < config.object_min_track if track_lengths is not None else np.zeros(len(pts), bool)
    inside = np.linalg.norm(pts - centre, axis=1) < config.object_radius * distance
    near, short = pts[inside], short[inside]
    if len(near) >= config.object_min_points and len(views) >= 3:
        up = up_from_cameras([v.camera for v in views])
        height, radial = (near - centre) @ up, np.linalg.norm(np.cross(near - centre, up), axis=1)
        floor = _floor_height(height, radial, config.object_radius * distance, config.floor_tolerance * distance)
        if floor is not None:
            above = height > floor + config.floor_tolerance * distance
            near, short = near[above], short[above]
    near = near[~short]
    if len(near) > config.object_neighbours:  # stray points (SfM's mismatches) would stretch every view's hull
        from scipy.spatial import cKDTree

        spacing = cKDTree(near).query(near, config.object_neighbours + 1)[0][:, -1]
        near = near[spacing <= config.object_stray_factor * np.median(spacing)]
    if len(near) < config.object_min_points:
        raise SplatwearError(f"SfM found only {len(near)} points on the object the cameras circle (at least "
                             f"prepare.object_min_points = {config.object_min_points} are needed for automatic masks): "
                             "film closer, with the garment filling more of the frame, or give --masks DIR")  # fmt: skip
    return near.astype(np.float32)


def _floor_height(height: np.ndarray, radial: np.ndarray, radius: float, tolerance: float) -> float | None:
    """The height (along up) of a floor among points at ``height`` (N,) and distance ``radial``
    (N,) from the orbit's axis, within ``radius`` of its centre: the horizontal slab ±
    ``tolerance`` below the centre holding the most points, when it holds at least a tenth of
    them and reaches out past half the radius all round (a floor runs under the object and
    beyond; a hem or a shoulder line is a ring close to the axis); else None."""
    below = np.sort(height[height < 0])
    if len(below) < 10:
        return None
    counts = np.searchsorted(below, below + tolerance) - np.searchsorted(below, below - tolerance)
    level = float(below[int(np.argmax(counts))])
    slab = np.abs(height - level) <= tolerance
    if slab.sum() < 0.1 * len(height) or np.percentile(radial[slab], 75) < 0.5 * radius:
        return None
    return level


def object_silhouettes(views: list[View], points: torch.Tensor | None, config: PrepareConfig, show_progress: bool | None = None,
                       track_lengths: torch.Tensor | None = None) -> tuple[list[np.ndarray], np.ndarray]:  # fmt: skip
    """Per view, the boolean (H, W) silhouette of what the cameras orbit (the garment on its
    mannequin), found from the geometry, not from a backdrop colour: the SfM points within
    ``object_radius`` × the mean camera distance of the point the cameras look at are the
    object (:func:`_object_points`); in each view (at ``grabcut_long_side``) their projections, drawn as discs of
    ``object_point_radius`` of the long side and closed, seed GrabCut as object, the rest of
    their convex hull as probable object, the hull grown by ``grabcut_margin`` as probable
    background and everything outside it as background. ``track_lengths`` (M,): how many views
    see each point (:attr:`~splatwear.capture.dataset.PosedImages.point_track_lengths`), when
    known. Returns the silhouettes and the object's points (N, 3) float32."""
    cv2 = import_cv2()
    near = _object_points(views, points, config, track_lengths)
    found = [_object_silhouette(view, near, config, cv2) for view in progress(views, "finding the object", total=len(views), enabled=show_progress)]
    return found, near


def _object_silhouette(view: View, points: np.ndarray, config: PrepareConfig, cv2) -> np.ndarray:
    """:func:`object_silhouettes` of one view, for the object's points (N, 3)."""
    image = view.image.numpy()
    h, w = image.shape[:2]
    scale = min(1.0, config.grabcut_long_side / max(h, w))
    shape = (max(1, round(h * scale)), max(1, round(w * scale)))
    uv, _, ok = _project(view, points)
    uv = np.minimum((uv[ok] * scale).astype(np.int64), [shape[1] - 1, shape[0] - 1])
    if len(uv) < 3:
        return np.zeros((h, w), bool)
    small = cv2.resize(image, (shape[1], shape[0]), interpolation=cv2.INTER_AREA) if scale < 1 else image
    dots = np.zeros(shape, np.uint8)
    dots[uv[:, 1], uv[:, 0]] = 1
    radius = max(1, round(config.object_point_radius * max(shape)))
    seeds = _dilate(dots, radius, cv2)
    seeds = cv2.morphologyEx(seeds.astype(np.uint8), cv2.MORPH_CLOSE,
                             cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (4 * radius + 1, 4 * radius + 1))).astype(bool)  # fmt: skip
    hull = np.zeros(shape, np.uint8)
    cv2.fillConvexPoly(hull, cv2.convexHull(uv.astype(np.int32)), 1)
    grown = _dilate(hull, max(2, round(config.grabcut_margin * max(shape))), cv2)
    seed = np.full(shape, cv2.GC_BGD, np.uint8)
    seed[grown] = cv2.GC_PR_BGD
    seed[hull.astype(bool) & ~_like_surroundings(small, grown, config, cv2)] = cv2.GC_PR_FGD
    seed[seeds] = cv2.GC_FGD
    if config.grabcut_iterations > 0 and (seed == cv2.GC_BGD).any():
        bgd, fgd = np.zeros((1, 65), np.float64), np.zeros((1, 65), np.float64)
        bgr = np.ascontiguousarray((np.clip(small[..., ::-1], 0, 1) * 255 + 0.5).astype(np.uint8))
        cv2.setRNGSeed(0)  # GrabCut's colour models start from OpenCV's k-means: the same silhouette whatever ran before
        cv2.grabCut(bgr, seed, None, bgd, fgd, config.grabcut_iterations, cv2.GC_INIT_WITH_MASK)
    found = _fill_holes(_largest_components((seed == cv2.GC_FGD) | (seed == cv2.GC_PR_FGD), cv2), cv2)
    return _resize_bool(found, (h, w), cv2)


def _like_surroundings(image: np.ndarray, region: np.ndarray, config: PrepareConfig, cv2) -> np.ndarray:
    """(H, W) bool: pixels whose colour is within ``key_threshold`` of a colour model (as the
    key's) of the valid pixels outside ``region`` — inside it, probably more of the surroundings."""
    lab = _lab(image, cv2)
    outside = lab[~region & (image.sum(2) > 1e-3)]
    if len(outside) < 100:
        return np.zeros(region.shape, bool)
    model = _ColourModel(_subsample(outside, 20000, np.random.default_rng(0)), config.key_components + 2, cv2)
    return model.distance(_quadratic_features(lab.reshape(-1, 3))).reshape(region.shape) < config.key_threshold


def visual_hull_silhouettes(views: list[View], silhouettes: list[torch.Tensor], config: PrepareConfig, cv2) -> list[torch.Tensor]:
    """Per view, the boolean (H, W) silhouette of the voxel visual hull of ``silhouettes``
    (boolean (H, W) per view): voxels of a cube around the point the cameras look at (side =
    the mean camera distance to it, ``carve_grid`` per side) are kept when they project inside
    at least ``carve_min_views`` of the silhouettes of the ``carve_views`` spread views that see
    them (and at least 3 see them); each view's hull silhouette is its kept voxels' footprints."""
    from splatwear.capture.trainer import _axes_meeting_point

    centre = _axes_meeting_point(views).double()
    half = 0.5 * float(torch.stack([(v.camera.centre.double() - centre).norm() for v in views]).mean())
    n = config.carve_grid
    axis = (torch.arange(n, dtype=torch.float64) + 0.5) / n * 2 * half - half
    grid = (torch.stack(torch.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3) + centre).float().numpy()
    seen = np.zeros(len(grid), np.int32)
    inside = np.zeros(len(grid), np.int32)
    for i in _spread(len(views), config.carve_views):
        uv, _, ok = _project(views[i], grid)
        seen += ok
        inside += ok & silhouettes[i].numpy()[uv[:, 1], uv[:, 0]]
    kept = grid[(seen >= 3) & (inside >= config.carve_min_views * seen)]
    voxel = 2 * half / n
    out = []
    for view in views:
        h, w = view.camera.height, view.camera.width
        image = np.zeros((h, w), np.uint8)
        uv, z, ok = _project(view, kept)
        image[uv[ok, 1], uv[ok, 0]] = 1
        radius = int(np.ceil(float(view.camera.fx) * voxel / max(float(z[ok].min()) if ok.any() else 1.0, 1e-6))) + 1
        kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * radius + 1, 2 * radius + 1))
        out.append(torch.from_numpy(cv2.dilate(image, kernel).astype(bool)))
    return out


def _project(view: View, points: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Integer pixel (column, row) (N, 2), depth (N,) and in-image flags (N,) of world points
    (N, 3) float32 in an undistorted pinhole view."""
    cam = view.camera
    k, m = cam.K.double().numpy(), cam.viewmat.double().numpy()
    proj = (k @ m[:3]).astype(np.float32)  # 3×4: pixels × depth
    x = points @ proj[:, :3].T + proj[:, 3]
    z = x[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = np.floor(x[:, :2] / z[:, None])
    ok = (z > 1e-6) & (uv[:, 0] >= 0) & (uv[:, 0] < cam.width) & (uv[:, 1] >= 0) & (uv[:, 1] < cam.height)
    return np.where(ok[:, None], uv, 0).astype(np.int64), z, ok


# ---------------------------------------------------------------------- Segment Anything 2
def sam2_masks(views: list[View], checkpoint: str | Path, config: PrepareConfig, key: KeyColours | None = None,
               box: tuple[float, float, float, float] | None = None, model_config: str | None = None,
               show_progress: bool | None = None) -> tuple[list[torch.Tensor], dict]:  # fmt: skip
    """Garment masks (H, W) float32 in [0, 1] of the views (in capture order) by SAM2's video
    predictor: one box prompt on the first view — ``box`` (x0, y0, x1, y1 px) or the bounding
    box of the auto key's garment there (colour models from ``key``) — propagated through all
    views; each binary mask (logit > 0) gets the same soft edge as keyed masks
    (:func:`matte_edges`). Returns the masks and a report (prompt box, model config, device)."""
    build, model_config = check_sam2(checkpoint, model_config)
    cv2 = import_cv2()
    images = [v.image.numpy() for v in views]
    h, w = images[0].shape[:2]
    if box is None:
        garment, _ = _key_one(images[0], _key_models(images, config, key, cv2), config, cv2)
        if not garment.any():
            raise SplatwearError(f"the key found no garment on the first frame ({views[0].name}) to prompt SAM2 with; "
                                 "give --sam2-box x0,y0,x1,y1")  # fmt: skip
        rows, cols = np.flatnonzero(garment.any(1)), np.flatnonzero(garment.any(0))
        box = (float(cols[0]), float(rows[0]), float(cols[-1] + 1), float(rows[-1] + 1))
    elif not (0 <= box[0] < w and 0 <= box[1] < h and box[2] <= w and box[3] <= h):
        raise SplatwearError(f"--sam2-box {box} lies outside the first frame ({w}×{h} px)")
    device = "cuda" if torch.cuda.is_available() else "cpu"
    binary: list[np.ndarray | None] = [None] * len(views)
    with tempfile.TemporaryDirectory(prefix="splatwear-sam2-") as folder:
        for i, image in enumerate(images):  # SAM2 reads a folder of JPEGs named by frame number
            cv2.imwrite(str(Path(folder) / f"{i:05d}.jpg"), (np.clip(image[..., ::-1], 0, 1) * 255 + 0.5).astype(np.uint8),
                        [cv2.IMWRITE_JPEG_QUALITY, 95])  # fmt: skip
        predictor = build(model_config, str(checkpoint), device=device)
        autocast = torch.autocast("cuda", dtype=torch.bfloat16) if device == "cuda" else contextlib.nullcontext()
        with torch.inference_mode(), autocast:
            state = predictor.init_state(video_path=folder)
            predictor.add_new_points_or_box(inference_state=state, frame_idx=0, obj_id=1, box=np.array(box, np.float32))
            for index, _, logits in progress(predictor.propagate_in_video(state), "SAM2: propagating masks", total=len(views),
                                             enabled=show_progress):  # fmt: skip
                mask = (logits[0, 0] > 0).float().cpu().numpy()
                if mask.shape != (h, w):
                    mask = cv2.resize(mask, (w, h), interpolation=cv2.INTER_LINEAR)
                binary[int(index)] = mask >= 0.5
    missing = [views[i].name for i, m in enumerate(binary) if m is None]
    if missing:
        raise SplatwearError(f"SAM2 returned no mask for {len(missing)} of {len(views)} frames (first: {missing[0]})")
    masks = [torch.from_numpy(matte_edges(image, m, cv2)) for image, m in zip(images, binary)]
    return masks, {"box": [round(v, 1) for v in box], "prompt_frame": views[0].name, "model_config": model_config, "device": device}
