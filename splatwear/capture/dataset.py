"""Posed-image datasets: images, one :class:`~splatwear.core.Camera` each, optional garment
masks and SfM points, from instant-ngp/nerfstudio ``transforms.json``, COLMAP sparse models
(via pycolmap, extra ``capture``) or our own folder format (``dataset.json``).

Every loader undistorts images onto a pinhole camera with the same K, then downscales them
(:class:`~splatwear.config.CaptureConfig`); the result is a :class:`PosedImages` with a
held-out split (every n-th view). Format details and conventions: ``docs/capture.md``.
"""

from __future__ import annotations

import hashlib
import json
import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterable

import numpy as np
import torch

from splatwear.config import CaptureConfig
from splatwear.core import Camera
from splatwear.errors import InputError, SplatwearError
from splatwear.capture.images import read_image, resize_image, undistort_image, write_images
from splatwear.outputs import check_output_folder, discard_temp, mark, replace_folder, temp_folder

__all__ = [
    "View",
    "PosedImages",
    "CaptureWarning",
    "load_dataset",
    "load_transforms_json",
    "load_colmap",
    "load_splatwear_dataset",
    "save_dataset",
    "check_masks",
    "check_mask_sequence",
    "DATASET_FORMAT",
    "COLMAP_MODELS",
]

DATASET_FORMAT = "splatwear-capture"
COLMAP_MODELS = ("SIMPLE_PINHOLE", "PINHOLE", "SIMPLE_RADIAL", "RADIAL", "OPENCV")
_IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".PNG", ".JPG", ".JPEG")


class CaptureWarning(UserWarning):
    """A dataset loaded with something left out (e.g. frames whose image file is missing)."""


@dataclass
class View:
    """One posed image: ``image`` (H, W, 3) float32 in [0, 1]; ``camera`` undistorted, of the
    image's size; ``mask`` (H, W) float32 in [0, 1] (1 = garment) or ``None``."""

    name: str
    image: torch.Tensor
    camera: Camera
    mask: torch.Tensor | None = None


@dataclass
class PosedImages:
    """A dataset: ``views`` in capture order; ``points`` (M, 3) metres and ``point_colours``
    (M, 3) in [0, 1] from SfM, or ``None``; ``source`` the path it came from;
    ``point_track_lengths`` (M,) int64 (how many views observe each point) and
    ``point_errors`` (M,) float32 (its mean reprojection error, px) when SfM made the points,
    else ``None``."""

    views: list[View]
    points: torch.Tensor | None = None
    point_colours: torch.Tensor | None = None
    source: str = ""
    metadata: dict = field(default_factory=dict)
    point_track_lengths: torch.Tensor | None = None
    point_errors: torch.Tensor | None = None

    def __len__(self) -> int:
        return len(self.views)

    def split(self, every: int = 8) -> tuple[list[View], list[View]]:
        """(train, held-out): views 0, every, 2·every, … are held out (none when every ≤ 0 or
        fewer than two views)."""
        if every <= 0 or len(self.views) < 2:
            return list(self.views), []
        test = [v for i, v in enumerate(self.views) if i % every == 0]
        train = [v for i, v in enumerate(self.views) if i % every != 0]
        return train, test

    def downscaled(self, factor: float) -> "PosedImages":
        """Images and cameras shrunk by ``factor`` (≥ 1; sizes rounded)."""
        if factor == 1.0:
            return self
        if not factor >= 1.0:
            raise SplatwearError(f"downscale must be ≥ 1, got {factor}")
        views = [_downscale_view(v, factor) for v in self.views]
        return PosedImages(views, self.points, self.point_colours, self.source, dict(self.metadata, downscale=factor),
                           self.point_track_lengths, self.point_errors)  # fmt: skip

    def digest(self) -> str:
        """A hex digest of what a fit learns from: every view's name, camera, image and mask
        pixels, and the SfM points (not ``source`` or ``metadata``)."""
        h = hashlib.blake2b(digest_size=16)
        for v in self.views:
            h.update(json.dumps([v.name, v.camera.to_dict()], sort_keys=True).encode())
            for pixels in (v.image, v.mask):
                if pixels is not None:
                    h.update(str(tuple(pixels.shape)).encode())
                    h.update(pixels.detach().cpu().contiguous().numpy().tobytes())
        for points in (self.points, self.point_colours):
            if points is not None:
                h.update(points.detach().cpu().contiguous().numpy().tobytes())
        return h.hexdigest()


def _downscale_view(view: View, factor: float) -> View:
    cam = view.camera.scaled(1.0 / factor)
    image = resize_image(view.image, cam.width, cam.height)
    mask = None if view.mask is None else resize_image(view.mask[..., None], cam.width, cam.height)[..., 0]
    return View(view.name, image, cam, mask)


def check_masks(views: list[View], config: CaptureConfig, source) -> dict[str, float]:
    """Each view's mask coverage (fraction of its pixels ≥ 0.5), by view name. Raises
    :class:`InputError` naming ``source`` when a view has no mask, or when more than
    ``config.max_empty_masks`` of the masks are empty (coverage < ``config.min_mask_coverage``:
    all-black masks, or a key that found no garment); a few empty ones are one note."""
    missing = [v.name for v in views if v.mask is None]
    if missing:
        raise InputError(source, f"{len(missing)} of {len(views)} views have no mask (first: {missing[0]}); a garment capture needs one for every view")
    coverage = {v.name: round(float((v.mask >= 0.5).float().mean()), 5) for v in views}
    empty = [name for name, c in coverage.items() if c < config.min_mask_coverage]
    if len(empty) > config.max_empty_masks * len(views):
        what = "every mask is" if len(empty) == len(views) else f"{len(empty)} of {len(views)} masks are"
        raise InputError(source, f"{what} empty (under {config.min_mask_coverage:.1%} garment pixels; first: {empty[0]}): "
                                 "white in a mask marks the garment — check the masks or the key colours")  # fmt: skip
    full = [name for name, c in coverage.items() if c > config.max_mask_coverage]
    if len(full) > config.max_empty_masks * len(views):
        raise InputError(source, f"{len(full)} of {len(views)} masks cover almost the whole frame (over {config.max_mask_coverage:.0%}; "
                                 f"first: {full[0]}): a mask marks only the garment — check the masks, or step back so the "
                                 "garment does not fill the frame")  # fmt: skip
    if empty:
        warnings.warn(f"{source}: {len(empty)} of {len(views)} masks are empty (first: {empty[0]})", CaptureWarning, stacklevel=2)
    return coverage


def check_mask_sequence(coverage: dict[str, float], config: CaptureConfig, source) -> list[str]:
    """The frames (in the given, time order) whose mask coverage jumps from the previous
    frame's by more than ``config.max_mask_jump`` × (either way); raises :class:`InputError`
    naming ``source`` when more than ``config.max_mask_jumps`` of the frames jump (masks that
    flicker between the garment and something else cannot be right)."""
    names, values = list(coverage), np.maximum(np.array(list(coverage.values()), np.float64), 1e-6)
    ratio = values[1:] / values[:-1]
    jumps = [names[i + 1] for i in np.flatnonzero((ratio > config.max_mask_jump) | (ratio < 1 / config.max_mask_jump))]
    if len(names) > 1 and len(jumps) > config.max_mask_jumps * (len(names) - 1):
        raise InputError(source, f"the masks jump between frames: in {len(jumps)} of {len(names) - 1} steps the garment's area "
                                 f"changes more than {config.max_mask_jump:g}× (first: {jumps[0]}); the masks follow something "
                                 "else than the garment — give --masks DIR")  # fmt: skip
    return jumps


# ---------------------------------------------------------------------- dispatch
def load_dataset(path: str | Path, config: CaptureConfig | None = None) -> PosedImages:
    """Load whatever ``path`` is: a ``transforms.json`` (or a folder holding one), a folder with
    our ``dataset.json``, or a COLMAP project (``sparse/0``, ``sparse`` or the model folder
    itself, with ``images/`` beside). Downscaled by ``config.downscale``."""
    config = config or CaptureConfig()
    path = Path(path)
    if not path.exists():
        raise InputError(path, "dataset path does not exist")
    if path.is_file():
        if path.suffix == ".json" and path.name != "dataset.json":
            data = load_transforms_json(path)
        elif path.name == "dataset.json":
            data = load_splatwear_dataset(path.parent)
        else:
            raise InputError(path, "not a dataset: expected transforms.json, dataset.json or a folder")
    elif (path / "dataset.json").is_file():
        data = load_splatwear_dataset(path)
    elif (path / "transforms.json").is_file():
        data = load_transforms_json(path / "transforms.json")
    elif _colmap_model_dir(path) is not None:
        data = load_colmap(path)
    else:
        raise InputError(path, "no dataset here: expected dataset.json, transforms.json or a COLMAP model (sparse/0)")
    return data.downscaled(config.downscale)


# ---------------------------------------------------------------------- common helpers
def _load_view(name: str, image_path: Path, camera: Camera, mask_path: Path | None = None) -> View:
    """Read, check the size against the camera, take RGBA alpha as the mask when no mask file
    is given, undistort."""
    pixels = read_image(image_path)
    h, w = pixels.shape[:2]
    if (w, h) != (camera.width, camera.height):
        raise InputError(image_path, f"image is {w}×{h} but its camera says {camera.width}×{camera.height}")
    mask = None
    if mask_path is not None:
        m = read_image(mask_path)
        if m.shape[:2] != (h, w):
            raise InputError(mask_path, f"mask is {m.shape[1]}×{m.shape[0]} but its image is {w}×{h}")
        mask = m[..., 0]
    elif pixels.shape[2] == 4:
        mask = pixels[..., 3]
    image = pixels[..., :3] if pixels.shape[2] >= 3 else pixels[..., :1].expand(h, w, 3)
    if camera.distortion is not None:
        image = undistort_image(image, camera)
        mask = None if mask is None else undistort_image(mask[..., None], camera)[..., 0]
        camera = camera.undistorted()
    return View(name, image.contiguous(), camera, None if mask is None else mask.contiguous())


def _find_image(base: Path, relative: str) -> Path | None:
    path = base / relative
    if path.is_file():
        return path
    if not path.suffix:
        for suffix in _IMAGE_SUFFIXES:
            if path.with_suffix(suffix).is_file():
                return path.with_suffix(suffix)
    return None


def _report_missing(source: Path, missing: list[str], total: int) -> None:
    if missing:
        first = ", ".join(missing[:3]) + (", …" if len(missing) > 3 else "")
        warnings.warn(f"{source}: {len(missing)} of {total} frames skipped, image file missing ({first})", CaptureWarning, stacklevel=3)


def _read_json(path: Path) -> dict:
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(path, f"cannot read ({exc})") from None
    except json.JSONDecodeError as exc:
        raise InputError(path, f"malformed JSON at line {exc.lineno}: {exc.msg}") from None
    if not isinstance(data, dict):
        raise InputError(path, "expected a JSON object at the top level")
    return data


# ---------------------------------------------------------------------- transforms.json
_DISTORTION_KEYS = ("k1", "k2", "p1", "p2", "k3")


def load_transforms_json(path: str | Path) -> PosedImages:
    """instant-ngp / nerfstudio ``transforms.json``: intrinsics ``fl_x fl_y cx cy w h`` (or
    ``camera_angle_x``/``camera_angle_y``), distortion ``k1 k2 p1 p2 [k3]``, shared at the top
    level or per frame; ``frames[].file_path`` (relative to the file, extension optional),
    ``transform_matrix`` OpenGL camera→world, optional ``mask_path``; ``aabb_scale`` kept in
    ``metadata``. Frames whose image is missing are skipped with a :class:`CaptureWarning`."""
    path = Path(path)
    data = _read_json(path)
    frames = data.get("frames")
    if not isinstance(frames, list) or not frames:
        raise InputError(path, "no frames: expected a non-empty 'frames' list")
    model = str(data.get("camera_model", "OPENCV")).upper()
    if model not in ("OPENCV", "PINHOLE", "SIMPLE_PINHOLE", "SIMPLE_RADIAL", "RADIAL"):
        raise InputError(path, f"camera model {model!r} is not supported (pinhole with OpenCV distortion only)")
    views, missing = [], []
    for index, frame in enumerate(frames):
        if not isinstance(frame, dict) or "file_path" not in frame or "transform_matrix" not in frame:
            raise InputError(path, f"frame {index} needs 'file_path' and 'transform_matrix'")
        image_path = _find_image(path.parent, str(frame["file_path"]))
        if image_path is None:
            missing.append(str(frame["file_path"]))
            continue
        mask_path = None
        if frame.get("mask_path"):
            mask_path = _find_image(path.parent, str(frame["mask_path"]))
            if mask_path is None:
                raise InputError(path.parent / str(frame["mask_path"]), "mask file does not exist")
        camera = _transforms_camera(path, data, frame, index, image_path)
        views.append(_load_view(Path(str(frame["file_path"])).stem, image_path, camera, mask_path))
    _report_missing(path, missing, len(frames))
    if not views:
        raise InputError(path, f"none of the {len(frames)} frames' image files exist (first: {missing[0]})")
    meta = {"format": "transforms.json"}
    if "aabb_scale" in data:
        meta["aabb_scale"] = data["aabb_scale"]
    return PosedImages(views, source=str(path), metadata=meta)


def _transforms_camera(path: Path, shared: dict, frame: dict, index: int, image_path: Path) -> Camera:
    def get(key):
        return frame.get(key, shared.get(key))

    w, h = get("w"), get("h")
    if w is None or h is None:
        hh, ww = read_image(image_path).shape[:2]
        w, h = w or ww, h or hh
    w, h = int(w), int(h)
    fx, fy = get("fl_x"), get("fl_y")
    if fx is None and get("camera_angle_x") is not None:
        fx = 0.5 * w / math.tan(0.5 * float(get("camera_angle_x")))
    if fy is None and get("camera_angle_y") is not None:
        fy = 0.5 * h / math.tan(0.5 * float(get("camera_angle_y")))
    if fx is None and fy is None:
        raise InputError(path, f"frame {index} has no focal length (fl_x/fl_y or camera_angle_x)")
    fx, fy = float(fx if fx is not None else fy), float(fy if fy is not None else fx)
    cx, cy = float(get("cx") if get("cx") is not None else w / 2.0), float(get("cy") if get("cy") is not None else h / 2.0)
    dist = [float(get(k) or 0.0) for k in _DISTORTION_KEYS]
    try:
        matrix = torch.tensor(frame["transform_matrix"], dtype=torch.float64)
    except (TypeError, ValueError):
        raise InputError(path, f"frame {index}: transform_matrix is not a 4×4 list of numbers") from None
    if tuple(matrix.shape) == (3, 4):
        matrix = torch.cat([matrix, torch.tensor([[0.0, 0.0, 0.0, 1.0]], dtype=torch.float64)])
    try:
        return Camera.from_opengl(matrix, w, h, fx, fy, cx, cy, dist)
    except SplatwearError as exc:
        raise InputError(path, f"frame {index}: {exc}") from None


# ---------------------------------------------------------------------- COLMAP
def _colmap_model_dir(path: Path) -> Path | None:
    for candidate in (path / "sparse" / "0", path / "sparse", path):
        if (candidate / "cameras.bin").is_file() or (candidate / "cameras.txt").is_file():
            return candidate
    return None


def import_pycolmap():
    """pycolmap, or a one-line error saying how to install it. Pillow is imported first: the
    pycolmap 4.2 wheel carries zlib symbols that, loaded before Pillow's, crash its PNG encoder
    (``free(): invalid pointer`` in ``deflateEnd``)."""
    import PIL.Image  # noqa: F401  (before pycolmap, see above)

    try:
        import pycolmap
    except ImportError:
        raise SplatwearError("COLMAP models and camera poses need pycolmap: pip install 'splatwear[capture]'") from None
    return pycolmap


def _colmap_intrinsics(model: str, params: list[float]) -> tuple[float, float, float, float, list[float]]:
    """(fx, fy, cx, cy, [k1, k2, p1, p2, k3]) of a COLMAP camera of the supported models."""
    if model == "SIMPLE_PINHOLE":
        f, cx, cy = params
        return f, f, cx, cy, [0.0] * 5
    if model == "PINHOLE":
        fx, fy, cx, cy = params
        return fx, fy, cx, cy, [0.0] * 5
    if model == "SIMPLE_RADIAL":
        f, cx, cy, k = params
        return f, f, cx, cy, [k, 0.0, 0.0, 0.0, 0.0]
    if model == "RADIAL":
        f, cx, cy, k1, k2 = params
        return f, f, cx, cy, [k1, k2, 0.0, 0.0, 0.0]
    fx, fy, cx, cy, k1, k2, p1, p2 = params  # OPENCV
    return fx, fy, cx, cy, [k1, k2, p1, p2, 0.0]


def load_colmap(path: str | Path, images: str | Path | None = None) -> PosedImages:
    """A COLMAP sparse model, text or binary (``path`` = the project with ``sparse/0`` or
    ``sparse``, or the model folder), images from ``images`` (default: ``images/`` in the
    project). Camera models :data:`COLMAP_MODELS`; images undistorted on load; the model's 3D
    points (with colours, track lengths and reprojection errors) become :attr:`PosedImages.points`."""
    path = Path(path)
    model_dir = _colmap_model_dir(path)
    if model_dir is None:
        raise InputError(path, "no COLMAP model here (cameras.bin/.txt in sparse/0, sparse or this folder)")
    pycolmap = import_pycolmap()
    try:
        rec = pycolmap.Reconstruction(str(model_dir))
    except Exception as exc:
        raise InputError(model_dir, f"unreadable COLMAP model ({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None
    if images is not None:
        image_dir = Path(images)
    else:
        root = path if model_dir in (path / "sparse" / "0", path / "sparse") else model_dir.parent
        image_dir = next((d for d in (root / "images", path / "images", model_dir / "images") if d.is_dir()), root / "images")
    if not image_dir.is_dir():
        raise InputError(image_dir, "COLMAP image folder does not exist")
    cameras = {}
    for cam_id, cam in rec.cameras.items():
        name = str(cam.model_name) if hasattr(cam, "model_name") else str(cam.model).split(".")[-1]
        if name not in COLMAP_MODELS:
            raise InputError(model_dir, f"camera {cam_id}: model {name} is not supported (supported: {', '.join(COLMAP_MODELS)})")
        cameras[cam_id] = (int(cam.width), int(cam.height), _colmap_intrinsics(name, [float(p) for p in cam.params]))
    views, missing = [], []
    entries = sorted(rec.images.values(), key=lambda im: im.name)
    for im in entries:
        image_path = image_dir / im.name
        if not image_path.is_file():
            missing.append(im.name)
            continue
        pose = im.cam_from_world() if callable(im.cam_from_world) else im.cam_from_world
        rot = torch.tensor(np.asarray(pose.rotation.matrix()), dtype=torch.float64)
        trans = torch.tensor(np.asarray(pose.translation), dtype=torch.float64)
        w, h, (fx, fy, cx, cy, dist) = cameras[im.camera_id]
        view = torch.eye(4, dtype=torch.float64)
        view[:3, :3], view[:3, 3] = rot, trans
        camera = Camera(view, torch.tensor([[fx, 0, cx], [0, fy, cy], [0, 0, 1.0]], dtype=torch.float64), w, h,
                        distortion=None if not any(dist) else dist)  # fmt: skip
        views.append(_load_view(Path(im.name).stem, image_path, camera))
    _report_missing(model_dir, missing, len(entries))
    if not views:
        raise InputError(image_dir, f"no images of the COLMAP model found here ({len(entries)} registered)")
    points = colours = track_lengths = errors = None
    if len(rec.points3D):
        pts = [rec.points3D[i] for i in sorted(rec.points3D)]
        points = torch.tensor(np.array([p.xyz for p in pts]), dtype=torch.float32)
        colours = torch.tensor(np.array([p.color for p in pts]), dtype=torch.float32) / 255.0
        track_lengths = torch.tensor([p.track.length() for p in pts], dtype=torch.int64)
        errors = torch.tensor([p.error for p in pts], dtype=torch.float32)
    return PosedImages(views, points, colours, str(path), {"format": "colmap"}, track_lengths, errors)


# ---------------------------------------------------------------------- our format
def load_splatwear_dataset(folder: str | Path) -> PosedImages:
    """Our folder format: ``dataset.json`` = {format, version, frames: [{name, image, mask?,
    camera}], points?} with paths relative to the folder; ``points`` names an ``.npz`` with
    ``xyz`` (M, 3) and ``rgb`` (M, 3) in [0, 1], and, when SfM made them, ``track_length`` (M,)
    and ``reprojection_error`` (M,) px (older files without them load with ``None``)."""
    folder = Path(folder)
    path = folder / "dataset.json"
    if not path.is_file():
        raise InputError(path, "dataset file does not exist")
    data = _read_json(path)
    if data.get("format") != DATASET_FORMAT:
        raise InputError(path, f"not a {DATASET_FORMAT} file (format = {data.get('format')!r})")
    frames = data.get("frames")
    if not isinstance(frames, list) or not frames:
        raise InputError(path, "no frames: expected a non-empty 'frames' list")
    views, missing = [], []
    for index, frame in enumerate(frames):
        try:
            camera = Camera.from_dict(frame["camera"])
            image_path = folder / frame["image"]
        except (KeyError, TypeError, SplatwearError) as exc:
            raise InputError(path, f"frame {index}: {exc}") from None
        if not image_path.is_file():
            missing.append(frame["image"])
            continue
        mask_path = folder / frame["mask"] if frame.get("mask") else None
        views.append(_load_view(frame.get("name", image_path.stem), image_path, camera, mask_path))
    _report_missing(path, missing, len(frames))
    if not views:
        raise InputError(path, f"none of the {len(frames)} frames' image files exist (first: {missing[0]})")
    points = colours = track_lengths = errors = None
    if data.get("points"):
        try:
            with np.load(folder / data["points"]) as npz:
                points = torch.tensor(npz["xyz"], dtype=torch.float32)
                colours = torch.tensor(npz["rgb"], dtype=torch.float32)
                if "track_length" in npz and "reprojection_error" in npz:
                    track_lengths = torch.tensor(npz["track_length"], dtype=torch.int64)
                    errors = torch.tensor(npz["reprojection_error"], dtype=torch.float32)
        except (OSError, KeyError, ValueError) as exc:
            raise InputError(folder / data["points"], f"unreadable points file ({exc})") from None
        if track_lengths is not None and not len(track_lengths) == len(errors) == len(points):
            raise InputError(folder / data["points"], f"{len(points)} points but {len(track_lengths)} track lengths and "
                                                      f"{len(errors)} reprojection errors")  # fmt: skip
    return PosedImages(views, points, colours, str(folder), dict(data.get("metadata", {}), format=DATASET_FORMAT), track_lengths,
                       errors)  # fmt: skip


def save_dataset(data: PosedImages | Iterable[View], folder: str | Path, metadata: dict | None = None, overwrite: bool = False,
                 compress_level: int | None = None, threads: int = 1, inputs: Iterable = (), key: str | None = None,
                 extras: Callable[[Path], None] | None = None) -> Path:  # fmt: skip
    """Write views (PNG images and masks, cameras, points) as our folder format, marked as a
    splatwear ``dataset`` (``key``: what it was made from, see :mod:`splatwear.outputs`).
    Written into a temporary folder beside ``folder`` and renamed into place, so a reader never
    sees half a dataset. An existing non-empty ``folder`` is an error unless ``overwrite``, and
    even then unless it is a splatwear dataset outside every path of ``inputs``.
    ``compress_level``: PNG zlib level (:func:`write_image`); ``threads``: images encoded in
    parallel (the encoder releases the GIL); ``extras(tmp)`` writes more files into the
    temporary folder before it is published (all or nothing)."""
    folder = check_output_folder(folder, "dataset", overwrite, inputs)
    dataset = data if isinstance(data, PosedImages) else PosedImages(list(data))
    tmp = temp_folder(folder)
    try:
        frames, writes = [], []
        for i, view in enumerate(dataset.views):
            record = {"name": view.name, "image": f"images/{i:04d}.png", "camera": view.camera.to_dict()}
            writes.append((tmp / record["image"], view.image))
            if view.mask is not None:
                record["mask"] = f"masks/{i:04d}.png"
                writes.append((tmp / record["mask"], view.mask))
            frames.append(record)
        write_images(writes, compress_level, threads)
        doc = {"format": DATASET_FORMAT, "version": 1, "frames": frames, "metadata": dict(dataset.metadata, **(metadata or {}))}
        doc["metadata"].pop("format", None)
        if dataset.points is not None:
            colours = dataset.point_colours if dataset.point_colours is not None else torch.full_like(dataset.points, 0.5)
            tracks = {} if dataset.point_track_lengths is None or dataset.point_errors is None else {
                "track_length": dataset.point_track_lengths.cpu().numpy(), "reprojection_error": dataset.point_errors.cpu().numpy()}
            np.savez(tmp / "points.npz", xyz=dataset.points.cpu().numpy(), rgb=colours.cpu().numpy(), **tracks)
            doc["points"] = "points.npz"
        (tmp / "dataset.json").write_text(json.dumps(doc, indent=1))
        if extras is not None:
            extras(tmp)
        mark(tmp, "dataset", key)
        replace_folder(tmp, folder)
    finally:
        discard_temp(tmp)
    return folder
