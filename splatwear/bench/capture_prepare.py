"""``splatwear bench capture-prepare``: ``capture prepare`` with its automatic masks on a
synthetic handheld phone video (a plain backdrop or a room, motion blur, H.264), timed by step
and scored against the truth.

The video (``--frames-in`` frames at ``--fps``) is rendered by ``capture synth --video`` at
``--render-long-side`` (the mesh renderer takes seconds per 720p frame on 2 cores) and upscaled
to ``--long-side`` (default 1280: 720p portrait), so every step of ``prepare`` works on 720p
frames; ``--video`` names an existing synthetic capture folder instead. Then ``--frames`` frames
are prepared. Scores: per camera, rotation and camera-centre errors after the similarity
(Umeyama) that best maps the true centres onto the recovered ones (centre errors as a fraction
of the orbit radius), and the IoU of each automatic mask with the true garment mask.
"""

from __future__ import annotations

import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

DESCRIPTION = "capture prepare on a synthetic 720p phone video: time per step, pose error, mask IoU"

__all__ = ["DESCRIPTION", "CapturePrepareBenchOptions", "add_arguments", "options_from_args", "run", "to_markdown", "score_against_truth"]


@dataclass
class CapturePrepareBenchOptions:
    """What ``splatwear bench capture-prepare`` renders and prepares (the command-line options)."""

    device: str = "cpu"
    video: str | None = None  # an existing synthetic capture folder with orbit.mp4 (None: render one)
    garment: str = "pigeons"  # sample garment of the rendered clip
    backdrop: str = "plain"  # plain (a studio backdrop) | room (a textured room) behind the mannequin
    frames: int = 250  # frames prepared
    frames_in: int = 300  # frames of the rendered clip
    fps: int = 15  # frame rate of the rendered clip
    render_long_side: int = 640  # px, portrait height the clip is rendered at
    long_side: int = 1280  # px, portrait height of the clip prepared (1280: 720p)
    keep: str | None = None  # keep the prepared dataset here


def add_arguments(parser) -> None:
    d = CapturePrepareBenchOptions()
    parser.add_argument("--video", default=d.video, help="an existing synthetic capture folder with orbit.mp4 (default: render one)")
    parser.add_argument("--garment", default=d.garment, help=f"sample garment of the rendered clip (default {d.garment})")
    parser.add_argument("--backdrop", choices=("plain", "room"), default=d.backdrop, help=f"behind the mannequin (default {d.backdrop})")
    parser.add_argument("--frames", type=number(int, 1), default=d.frames, help=f"frames prepared (default {d.frames})")
    parser.add_argument("--frames-in", type=number(int, 1), default=d.frames_in, help=f"frames of the rendered clip (default {d.frames_in})")
    parser.add_argument("--fps", type=number(int, 1), default=d.fps, help=f"frame rate of the rendered clip (default {d.fps})")
    parser.add_argument("--render-long-side", type=number(int, 16), default=d.render_long_side, help="px, portrait height the clip is rendered at")
    parser.add_argument("--long-side", type=number(int, 16), default=d.long_side, help="px, portrait height of the clip prepared (1280: 720p)")
    parser.add_argument("--keep", default=d.keep, help="keep the prepared dataset here")


def options_from_args(args) -> CapturePrepareBenchOptions:
    """The typed options of a parsed command line."""
    return fill_options(CapturePrepareBenchOptions, args)


def score_against_truth(prepared: str | Path, synthetic: str | Path, threshold: float = 0.5) -> dict:
    """Pose and mask scores of a dataset prepared from ``synthetic``/orbit.mp4 (views named by
    video frame number) against its truth (``truth.json`` video cameras, ``video_masks/``),
    with the five worst camera centres as [video frame, error / orbit radius] and masks as [video frame, IoU]."""
    from splatwear.capture import load_dataset, read_image, resize_image
    from splatwear.capture.metrics import mask_iou, pose_errors
    from splatwear.core import Camera

    synthetic = Path(synthetic)
    truth = json.loads((synthetic / "truth.json").read_text())["video"]
    data = load_dataset(prepared)
    frames = [int(v.name) for v in data.views]
    estimated = [v.camera.viewmat.double().numpy() for v in data.views]
    true = [Camera.from_dict(truth["cameras"][i]).viewmat.double().numpy() for i in frames]
    rot_err, centre_err = pose_errors(estimated, true)
    result = {"views": len(data.views), "orbit_radius_m": truth["orbit_radius"],
              "rotation_error_deg": {"median": float(np.median(rot_err)), "max": float(rot_err.max())},
              "centre_error_radius": {"median": float(np.median(centre_err)) / truth["orbit_radius"],
                                      "max": float(centre_err.max()) / truth["orbit_radius"]},
              "worst_centres": [[frames[i], float(centre_err[i]) / truth["orbit_radius"]] for i in np.argsort(-centre_err)[:5]]}  # fmt: skip
    ious, keyed = [], []
    for v, i in zip(data.views, frames):
        if v.mask is None:
            continue
        m = read_image(synthetic / truth["masks"] / f"{i:05d}.png")[..., :1]
        ious.append(mask_iou(v.mask, resize_image(m, v.camera.width, v.camera.height)[..., 0], threshold))
        keyed.append(i)
    if ious:
        result["mask_iou"] = {"mean": float(np.mean(ious)), "min": float(np.min(ious)), "median": float(np.median(ious))}
        result["worst_masks"] = [[keyed[j], float(ious[j])] for j in np.argsort(ious)[:5]]
    return result


def run(options: CapturePrepareBenchOptions, config) -> dict:
    from splatwear.capture import prepare_capture
    from splatwear.capture.synth import synth_capture

    tmp = Path(tempfile.mkdtemp(prefix="bench-capture-prepare-"))
    render_s = None
    if options.video is None:
        synth = config.synth
        synth.video_render_long_side, synth.video_long_side = options.render_long_side, options.long_side
        synth.video_frames, synth.video_fps = options.frames_in, options.fps
        synth.backdrop, synth.views_per_ring, synth.rings = options.backdrop, 1, (0.05,)
        t0 = time.perf_counter()
        video_dir = synth_capture(options.garment, tmp / "synth", synth, video=True)
        render_s = time.perf_counter() - t0
    else:
        video_dir = Path(options.video)
    out = Path(options.keep) if options.keep else tmp / "prepared"
    video = video_dir / "orbit.mp4"
    t0 = time.perf_counter()
    folder = prepare_capture(video, out, config.prepare, frames=options.frames, overwrite=True)
    wall = time.perf_counter() - t0
    report = json.loads((folder / "prepare.json").read_text())
    scores = score_against_truth(folder, video_dir)
    meta = json.loads((video_dir / "truth.json").read_text())["video"]
    load = os.getloadavg()[1]
    note = f"load average over the last 5 min at the end: {load:.1f}" + (" (above the core count: wall times are inflated)" if load > (os.cpu_count() or 1) else "")
    return {"machine": machine_summary("cpu"), "note": note,
            "video": {"frames": meta["frames"], "fps": meta["fps"], "render_s": render_s, "size": report["frames"].get("size"),
                      "rendered_long_side": meta.get("rendered_long_side"),
                      "backdrop": meta.get("backdrop")},
            "frames_prepared": report["frames"]["kept"], "masks_method": report["masks"]["method"], "registered": report["sfm"]["registered"],
            "reprojection_error_px": report["sfm"]["reprojection_error_px"], "wall_s": wall,
            "timings_s": dict(report["timings"]), "sfm_steps_s": report["sfm"]["steps_s"],
            "scores": scores, "targets": {"rotation_deg": 1.0, "centre_fraction_of_radius": 0.01, "mask_iou": 0.95,
                                          "wall_min": 10.0}}  # fmt: skip


def to_markdown(result: dict) -> str:
    s = result["scores"]
    t = result["timings_s"]
    sfm = result["sfm_steps_s"]
    lines = [
        "# capture prepare (`splatwear bench capture-prepare`)",
        "",
        f"{result['machine']}. {result['note']}.",
        "",
        f"Synthetic handheld orbit: {result['video']['frames']} frames at {result['video']['fps']} fps, "
        f"{result['video']['size'][0]}×{result['video']['size'][1]} px (width × height; rendered at "
        f"{result['video']['rendered_long_side']} px long side and upscaled), {result['video'].get('backdrop', 'plain')} backdrop, "
        f"motion blur, H.264; {result['frames_prepared']} frames prepared with the automatic masks ({result['masks_method']}).",
        "",
        "| step | wall s |",
        "|---|---:|",
        f"| frame choice (decode, sharpness, write) | {t['frames']:.1f} |",
        f"| SfM: features | {sfm['features']:.1f} |",
        f"| SfM: matching ({sfm['pairing']}) | {sfm['matching']:.1f} |",
        f"| SfM: mapping | {sfm['mapping']:.1f} |",
        f"| SfM total (incl. loading the model) | {t['sfm']:.1f} |",
        f"| masks (keying, GrabCut, carving) | {t['masks']:.1f} |",
        f"| writing the dataset and overview | {t['write']:.1f} |",
        f"| **total** | **{result['wall_s']:.1f}** ({result['wall_s'] / 60:.1f} min; target ≤ 10 min) |",
        "",
        "| score | value | target |",
        "|---|---:|---:|",
        f"| registered | {result['registered']} / {result['frames_prepared']} | ≥ 50 % |",
        f"| mean reprojection error | {result['reprojection_error_px']:.2f} px | |",
        f"| rotation error, median / max | {s['rotation_error_deg']['median']:.3f}° / {s['rotation_error_deg']['max']:.3f}° | ≤ 1° |",
        f"| camera-centre error / orbit radius, median / max | {100 * s['centre_error_radius']['median']:.3f} % / "
        f"{100 * s['centre_error_radius']['max']:.3f} % | ≤ 1 % |",
    ]
    if "worst_centres" in s:
        worst = ", ".join(f"{frame} ({100 * err:.2f} %)" for frame, err in s["worst_centres"])
        lines.append(f"| worst camera centres (video frame, error / radius) | {worst} | |")
    if "mask_iou" in s:
        m = s["mask_iou"]
        lines.append(f"| mask IoU vs true garment masks, mean / min | {m['mean']:.4f} / {m['min']:.4f} | ≥ 0.95 |")
    if "worst_masks" in s:
        worst = ", ".join(f"{frame} ({iou:.3f})" for frame, iou in s["worst_masks"])
        lines.append(f"| worst masks (video frame, IoU) | {worst} | |")
    return "\n".join(lines) + "\n"
