"""``splatwear capture prepare``: a phone video or a folder of photos (or an existing COLMAP
project / transforms.json) → the posed, masked dataset folder that ``splatwear fit`` reads.

Steps (``docs/capture.md``, "Preparing a capture"): frames (:mod:`~splatwear.capture.frames`),
camera poses by SfM (:mod:`~splatwear.capture.sfm`, read back through
:func:`~splatwear.capture.dataset.load_colmap`, which undistorts), garment masks
(:mod:`~splatwear.capture.masks`), then the dataset (:func:`~splatwear.capture.dataset.save_dataset`)
plus ``masked/`` (images on black), ``contact_sheet.png``, ``camera_path.png`` and
``prepare.json``.
"""

from __future__ import annotations

import dataclasses
import json
import time
import warnings
from pathlib import Path

import numpy as np
import torch

from splatwear.capture.dataset import (CaptureWarning, PosedImages, View, _colmap_model_dir, check_mask_sequence, check_masks,
                                       load_colmap, load_dataset, save_dataset)
from splatwear.capture.frames import IMAGE_SUFFIXES, read_image_folder, read_video_frames
from splatwear.capture.images import write_image, write_images
from splatwear.capture.masks import (KeyColours, check_sam2, key_agreement, key_masks, masks_from_folder, object_silhouettes,
                                     parse_box, parse_key, sam2_masks)
from splatwear.capture.sfm import run_sfm
from splatwear.capture.report import write_report
from splatwear.config import CaptureConfig, CaptureReportConfig, PrepareConfig
from splatwear.errors import InputError, SplatwearError
from splatwear.outputs import check_output_folder, discard_temp, files_digest, settings_digest, temp_folder

__all__ = ["prepare_capture", "prepare_key", "automatic_masks", "MASK_METHODS", "camera_path_image", "frames_contact_sheet"]


def _source_kind(source: Path) -> str:
    """video | photos | dataset (an existing COLMAP project, transforms.json or our format)."""
    if not source.exists():
        raise InputError(source, "capture source does not exist (give a video file or a folder of photos)")
    if source.is_file():
        if source.suffix.lower() == ".json":
            return "dataset"
        if source.suffix.lower() in IMAGE_SUFFIXES:
            raise InputError(source, "a single image is not a capture; give a video or a folder of photos")
        return "video"
    if (source / "dataset.json").is_file() or (source / "transforms.json").is_file() or _colmap_model_dir(source) is not None:
        return "dataset"
    return "photos"


def prepare_capture(source, out, config: PrepareConfig | None = None, *, masks=None, key=None, frames=None,
                    sam2_checkpoint=None, sam2_box=None, sam2_config=None, no_masks=False, overwrite=False,
                    capture: CaptureConfig | None = None, report_config: CaptureReportConfig | None = None,
                    show_progress: bool | None = None) -> Path:  # fmt: skip
    """Prepare the capture ``source`` (video, photo folder, or an existing COLMAP project /
    transforms.json whose poses are kept) into the dataset folder ``out``. ``masks``: a folder
    of user masks (matched by frame name); ``key``: ``"auto"``, ``"backdrop=#RRGGBB,
    mannequin=#RRGGBB"`` or :class:`KeyColours` for automatic keying; neither: no masks.
    ``frames`` overrides ``config.frames``. With none of ``masks``, ``key`` and
    ``sam2_checkpoint``, a video or photo folder gets masks by ``config.masks``
    (:func:`automatic_masks`) unless ``no_masks``; an imported dataset keeps its own. ``sam2_checkpoint``: masks by Segment Anything 2
    instead (the ``sam2`` package), prompted with ``sam2_box`` ("x0,y0,x1,y1" or a tuple, px of
    the first frame) or the box of the key's garment on the first frame; ``sam2_config``: its
    model config name when the checkpoint's file name does not tell it; ``capture``: the mask
    checks (:func:`~splatwear.capture.dataset.check_masks`); ``report_config``: when the capture
    report (``report.png`` / ``report.json`` in ``out``, :mod:`~splatwear.capture.report`) warns,
    each warning is also a :class:`~splatwear.capture.dataset.CaptureWarning`. Every input and ``out``
    are checked before any work (:mod:`splatwear.outputs`); the dataset is marked with
    :func:`prepare_key`. Returns the dataset folder."""
    config = config or PrepareConfig()
    source, out = Path(source), Path(out)
    if masks is not None and key is not None:
        raise SplatwearError("give either --masks DIR or --key, not both")
    if frames is not None and frames < config.min_frames:
        raise SplatwearError(f"--frames {frames}: at least prepare.min_frames = {config.min_frames} frames are needed for the camera poses")
    if masks is not None and not Path(masks).is_dir():
        raise InputError(masks, "mask folder does not exist")
    if sam2_checkpoint is not None:
        if masks is not None:
            raise SplatwearError("give either --masks DIR or --sam2-checkpoint, not both")
        check_sam2(sam2_checkpoint, sam2_config)  # before the slow steps
    elif sam2_box is not None:
        raise SplatwearError("--sam2-box prompts SAM2: give --sam2-checkpoint FILE too")
    method = "none" if no_masks else config.masks
    if method not in MASK_METHODS:
        raise SplatwearError(f"prepare.masks must be one of {', '.join(MASK_METHODS)}, got {method!r}")
    if no_masks and (masks is not None or key is not None or sam2_checkpoint is not None):
        raise SplatwearError("--no-masks makes no masks: leave out --masks, --key and --sam2-checkpoint")
    sam2_box = parse_box(sam2_box) if isinstance(sam2_box, str) else sam2_box
    key = parse_key(key) if isinstance(key, str) else key
    kind = _source_kind(source)
    inputs = [source, masks, sam2_checkpoint]
    check_output_folder(out, "dataset", overwrite, inputs)
    digest = prepare_key(source, config, masks=masks, key=key, frames=frames, sam2_checkpoint=sam2_checkpoint, sam2_box=sam2_box,
                         no_masks=no_masks)  # fmt: skip
    report: dict = {"source": str(source), "kind": kind, "timings": {}}
    t_start = time.perf_counter()
    work = temp_folder(out.with_name(out.name + "-prepare"))
    try:
        if kind == "dataset":
            data = _import_dataset(source, masks, report)
        else:
            data = _frames_to_posed(source, kind, work, config, masks, frames, report, show_progress)
        t0 = time.perf_counter()
        if sam2_checkpoint is not None:
            found, sam2_report = sam2_masks(data.views, sam2_checkpoint, config, key, sam2_box, sam2_config, show_progress)
            data = _with_masks(data, found)
            report["masks"] = {"method": "sam2", "checkpoint": str(sam2_checkpoint), **sam2_report}
        elif key is not None:
            keyed, key_report = key_masks(data.views, config, key, show_progress=show_progress)
            data = _with_masks(data, keyed)
            report["masks"] = {"method": "key", "key": _key_text(key), **key_report}
        elif masks is not None:
            report["masks"] = {"method": "folder", "folder": str(masks)}
        elif kind != "dataset" and method != "none":
            found, report["masks"] = automatic_masks(data, config, method, show_progress)
            data = _with_masks(data, found)
        else:
            report["masks"] = {"method": "none"}
        report["timings"]["masks"] = time.perf_counter() - t0
        if report["masks"]["method"] != "none":
            what = masks or f"the {report['masks']['method']} masks"
            report["masks"]["coverage"] = check_masks(data.views, capture or CaptureConfig(), what)
            if kind == "video":
                report["masks"]["jumps"] = check_mask_sequence(report["masks"]["coverage"], capture or CaptureConfig(), what)
        t0 = time.perf_counter()

        def write_overview(folder: Path) -> None:
            _write_overview(folder, data, config)
            findings = write_report(folder, data, report, report_config or CaptureReportConfig())
            report["warnings"] = findings["warnings"]
            report["timings"]["write"] = time.perf_counter() - t0
            report["timings"]["total"] = time.perf_counter() - t_start
            (folder / "prepare.json").write_text(json.dumps(report, indent=1))

        folder = save_dataset(data, out, metadata={"prepared_from": str(source), "kind": kind}, overwrite=overwrite,
                              compress_level=config.png_compression, threads=config.write_threads, inputs=inputs, key=digest,
                              extras=write_overview)  # fmt: skip
    finally:
        discard_temp(work)
    for line in report.get("warnings", []):
        warnings.warn(f"capture report: {line}", CaptureWarning, stacklevel=2)
    return folder


SPEED_ONLY = ("threads", "write_threads", "png_compression")  # PrepareConfig fields left out of prepare_key: how fast, not what


def prepare_key(source, config: PrepareConfig, **options) -> str:
    """A hex digest of what :func:`prepare_capture` makes a dataset from: the bytes of ``source``
    (a file, or every file in a folder) and of a mask folder or SAM2 checkpoint named in
    ``options``, the other ``options`` (those not None or False; a key or SAM2 box as text or
    parsed) and ``config`` but for the fields of :data:`SPEED_ONLY`."""
    options = {k: v for k, v in options.items() if v is not None and v is not False}
    if isinstance(options.get("key"), str):
        options["key"] = parse_key(options["key"])
    if isinstance(options.get("sam2_box"), str):
        options["sam2_box"] = parse_box(options["sam2_box"])
    files = [Path(p) for p in (source, options.pop("masks", None), options.pop("sam2_checkpoint", None)) if p is not None]
    settings = {k: v for k, v in dataclasses.asdict(config).items() if k not in SPEED_ONLY}
    return files_digest(files, settings_digest(settings, options))


MASK_METHODS = ("auto", "key", "geometry", "none")


def automatic_masks(data: PosedImages, config: PrepareConfig, method: str = "auto",
                    show_progress: bool | None = None) -> tuple[list[torch.Tensor], dict]:  # fmt: skip
    """Garment masks of posed views nobody asked a mask tool for (``docs/capture.md``,
    "Automatic masks"): ``key`` (the auto colour key, :func:`~splatwear.capture.masks.key_masks`),
    ``geometry`` (the object found by the SfM points, :func:`~splatwear.capture.masks.object_silhouettes`,
    then the key's garment/mannequin split inside it: any backdrop), or ``auto``: ``key`` when
    the key's foreground agrees with the geometry's object (:func:`~splatwear.capture.masks.key_agreement`
    ≥ ``key_agreement``: a plain backdrop), else ``geometry``. Returns the masks and the report's ``masks``."""
    report: dict = {"method": method, "automatic": True}
    if method == "auto":
        report["key_agreement"] = round(key_agreement(data.views, data.points, config, data.point_track_lengths), 4)
        report["method"] = "key" if report["key_agreement"] >= config.key_agreement else "geometry"
    silhouettes = near = None
    if report["method"] == "geometry":
        silhouettes, near = object_silhouettes(data.views, data.points, config, show_progress, data.point_track_lengths)
        report["object_points"] = int(len(near))
    found, key_report = key_masks(data.views, config, KeyColours(), show_progress=show_progress, silhouettes=silhouettes,
                                  object_points=near)  # fmt: skip
    return found, {**report, **key_report}


def _with_masks(data: PosedImages, masks: list[torch.Tensor]) -> PosedImages:
    """``data`` with one (H, W) mask per view."""
    return PosedImages([View(v.name, v.image, v.camera, m) for v, m in zip(data.views, masks)],
                       data.points, data.point_colours, data.source, data.metadata, data.point_track_lengths,
                       data.point_errors)  # fmt: skip


def _key_text(key: KeyColours) -> str:
    def hex_colour(rgb):
        return "#" + "".join(f"{round(c * 255):02x}" for c in rgb)

    parts = [f"{n}={hex_colour(c)}" for n, c in (("backdrop", key.backdrop), ("mannequin", key.mannequin)) if c is not None]
    return ",".join(parts) or "auto"


def _import_dataset(source: Path, masks, report: dict) -> PosedImages:
    """An existing posed dataset, with user masks (matched by view name) when given."""
    data = load_dataset(source)
    report["frames"] = {"kept": len(data)}
    report["sfm"] = {"imported": True, "registered": len(data), "total": len(data), "registered_fraction": 1.0}
    if masks is not None:
        user = masks_from_folder([v.name for v in data.views], [(v.camera.width, v.camera.height) for v in data.views], masks)
        data = _with_masks(data, user)
    return data


def _frames_to_posed(source: Path, kind: str, work: Path, config: PrepareConfig, masks, count, report: dict,
                     show_progress) -> PosedImages:  # fmt: skip
    t0 = time.perf_counter()
    if kind == "video":
        chosen, info = read_video_frames(source, config, count, show_progress=show_progress)
    else:
        chosen, info = read_image_folder(source, config, show_progress=show_progress), {"source_frames": None}
    report["frames"] = {**info, "kept": len(chosen), "names": [f.name for f in chosen],
                        "sharpness": [round(f.sharpness, 6) for f in chosen]}  # fmt: skip
    user = None
    if masks is not None:  # checked before the slow SfM
        user = masks_from_folder([f.name for f in chosen], [(f.image.shape[1], f.image.shape[0]) for f in chosen], masks)
    image_dir, load_dir = work / "frames", work / "frames_rgba"
    writes = [(image_dir / f"{f.name}.png", f.image) for f in chosen]
    if user is not None:  # the mask rides along as alpha, so loading undistorts it with the image
        writes += [(load_dir / f"{f.name}.png", np.concatenate([f.image, (m.numpy() * 255 + 0.5).astype(np.uint8)[..., None]], 2))
                   for f, m in zip(chosen, user)]  # fmt: skip
    write_images(writes, config.png_compression, config.write_threads)
    del writes
    report["timings"]["frames"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    names = [f"{f.name}.png" for f in chosen]
    sfm = run_sfm(image_dir, names, work / "sfm", config, video=kind == "video", show_progress=show_progress)
    report["sfm"] = {"registered": len(sfm.registered), "total": len(names), "registered_fraction": round(sfm.registered_fraction, 4),
                     "reprojection_error_px": round(sfm.reprojection_error, 4), "points": sfm.points,
                     "removed_observations": sfm.removed_observations,
                     "dropped": [Path(n).stem for n in sfm.dropped], "steps_s": sfm.timings}  # fmt: skip
    if sfm.registered_fraction < config.min_registered:
        raise SplatwearError(f"SfM registered only {len(sfm.registered)} of {len(names)} frames ({sfm.registered_fraction:.0%} < "
                             f"{config.min_registered:.0%}): film slower with more overlap, keep texture in view, light evenly")  # fmt: skip
    posed = load_colmap(work / "sfm", images=load_dir if user is not None else image_dir)
    report["timings"]["sfm"] = time.perf_counter() - t0  # with reading the frames back undistorted
    return posed


# ---------------------------------------------------------------------- overview
def _write_overview(folder: Path, data: PosedImages, config: PrepareConfig) -> None:
    masked = [v for v in data.views if v.mask is not None]
    write_images(((folder / "masked" / f"{i:04d}.png", v.image * v.mask[..., None])
                  for i, v in enumerate(masked if len(masked) == len(data.views) else [])),
                 config.png_compression, config.write_threads)  # fmt: skip
    write_image(folder / "contact_sheet.png", torch.from_numpy(frames_contact_sheet(data.views, config.contact_sheet_frames)) / 255.0)
    write_image(folder / "camera_path.png", torch.from_numpy(camera_path_image(data.views)) / 255.0)


def frames_contact_sheet(views: list[View], count: int, height: int = 200) -> np.ndarray:
    """(H, W, 3) uint8 grid of up to ``count`` views spread over the capture, each the frame and
    (when masked) the garment on black beside it, captioned with its name and mask coverage."""
    from splatwear.tryon import contact_sheet, side_by_side

    picks = sorted(set(np.linspace(0, len(views) - 1, min(count, len(views))).round().astype(int).tolist()))
    cells, captions = [], []
    for i in picks:
        v = views[i]
        w = max(1, round(v.camera.width * height / v.camera.height))
        small = torch.nn.functional.interpolate(v.image.permute(2, 0, 1)[None], size=(height, w), mode="area")[0].permute(1, 2, 0)
        cell = (small.clamp(0, 1).numpy() * 255 + 0.5).astype(np.uint8)
        caption = v.name
        if v.mask is not None:
            m = torch.nn.functional.interpolate(v.mask[None, None], size=(height, w), mode="area")[0, 0]
            cell = side_by_side(cell, (small * m[..., None]).clamp(0, 1).mul(255).add(0.5).byte().numpy())
            caption += f" · {float(v.mask.mean()):.0%}"
        cells.append(cell)
        captions.append(caption)
    return contact_sheet(cells, columns=6 if cells[0].shape[1] < 300 else 4, captions=captions)


def camera_path_image(views: list[View], size: int = 640) -> np.ndarray:
    """(size, size, 3) uint8 top-down plot of the camera centres (in capture order, blue → red)
    with their viewing directions, seen along the normal of the centres' best-fit plane (the
    orbit's axis); the grey cross is the point the cameras look at."""
    from PIL import Image, ImageDraw

    from splatwear.capture.trainer import _axes_meeting_point

    centres = np.array([v.camera.centre.double().numpy() for v in views])
    forward = np.array([v.camera.viewmat[2, :3].double().numpy() for v in views])
    target = _axes_meeting_point(views).double().numpy() if len(views) > 1 else centres[0] + forward[0]
    _, _, vt = np.linalg.svd(centres - centres.mean(0))
    up = vt[2] if len(views) >= 3 else np.array([0.0, 1.0, 0.0])
    if np.dot(up, -np.array([v.camera.viewmat[1, :3].double().numpy() for v in views]).mean(0)) < 0:
        up = -up  # OpenCV y points down in the image: the cameras' −y is roughly world up
    e1 = vt[0] - np.dot(vt[0], up) * up
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(up, e1)
    pts = np.stack([(centres - target) @ e1, (centres - target) @ e2], 1)
    span = float(np.abs(pts).max()) * 1.15 or 1.0
    arrow = 0.12 * span

    def px(p):
        return (size / 2 + p[0] / span * size / 2, size / 2 - p[1] / span * size / 2)

    image = Image.new("RGB", (size, size), (255, 255, 255))
    draw = ImageDraw.Draw(image)
    cx, cy = px((0.0, 0.0))
    draw.line((cx - 8, cy, cx + 8, cy), fill=(120, 120, 120), width=2)
    draw.line((cx, cy - 8, cx, cy + 8), fill=(120, 120, 120), width=2)
    draw.line([px(p) for p in pts], fill=(190, 190, 190), width=1)
    n = len(views)
    for i, (p, f) in enumerate(zip(pts, forward)):
        t = i / max(1, n - 1)
        colour = (int(255 * t), 60, int(255 * (1 - t)))
        d = np.array([f @ e1, f @ e2])
        d = d / (np.linalg.norm(d) or 1.0) * arrow
        draw.line((px(p), px(p + d)), fill=colour, width=1)
        x, y = px(p)
        draw.ellipse((x - 3, y - 3, x + 3, y + 3), fill=colour)
    draw.text((8, 8), f"{n} cameras, top-down (first blue, last red)", fill=(0, 0, 0))
    return np.array(image)
