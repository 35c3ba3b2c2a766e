"""``splatwear bench motion_from_video``: the closed loop of ``splatwear motion from-video``.

The avatar's own Gaussians perform a built-in clip (default: the walk) in front of the webcam
closed loop's camera (:func:`splatwear.webcam.synthetic.render_avatar_video`: level, 3.4 m away
at 1 m height, fov 50°, textured backdrop); the frames are written as an H.264 MP4 and
:func:`splatwear.motion.from_video.motion_from_video` turns that file into a clip. Its bones'
world directions (the clip posed by :meth:`Skeleton.forward`) are compared with the rendered
truth, frame by frame, in the same axes (the camera looks along −Z: no heading is fitted):

- **tracked bones** (what BlazePose and the fit estimate): torso (root → neck01), hip line,
  shoulder line, neck → head, upper arms, forearms, thighs, shins;
- **hands and feet** (wrist → middle finger, ankle → middle toe): not tracked, the fit keeps
  them rigid with the forearm and shin; reported apart;
- the webcam closed loop's own measure (:func:`splatwear.webcam.limb_angle_errors`: shoulder
  and hip directions in the torso frame, elbow and knee flexions), for comparison with
  docs/webcam.md; and the root's height error (cm) and the lowest sole's height (cm).
"""

from __future__ import annotations

import copy
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from splatwear.bench.registry import fill_options, machine_summary
from splatwear.parsing import number

__all__ = ["DESCRIPTION", "add_arguments", "options_from_args", "run", "to_markdown", "MotionFromVideoBenchOptions",
           "bone_directions", "direction_errors", "TRACKED_BONES"]  # fmt: skip

DESCRIPTION = "motion from-video closed loop: the avatar's own rendered walk tracked back into a clip, bone direction errors"
TARGET_MEDIAN_DEG = 12.0

# Bone → (from joint, to joint) of anny's skeleton; "{s}" stands for each side (L, R).
TRACKED_BONES = {
    "torso": ("root", "neck01"), "hip line": ("upperleg01.R", "upperleg01.L"), "shoulder line": ("upperarm01.R", "upperarm01.L"),
    "neck→head": ("neck01", "head"), "upper arm": ("upperarm01.{s}", "lowerarm01.{s}"), "forearm": ("lowerarm01.{s}", "wrist.{s}"),
    "thigh": ("upperleg01.{s}", "lowerleg01.{s}"), "shin": ("lowerleg01.{s}", "foot.{s}"),
}  # fmt: skip
UNTRACKED_BONES = {"hand": ("wrist.{s}", "finger3-1.{s}"), "foot": ("foot.{s}", "toe3-1.{s}")}


def bone_directions(joints: np.ndarray, skeleton, bones: dict) -> dict[str, np.ndarray]:
    """Unit directions (T,3) per bone of ``bones`` (name → (joint, joint); a bone whose joints
    hold "{s}" becomes "name.L" and "name.R") from ``joints`` (T,B,3) bone heads."""
    out = {}
    for name, (a, b) in bones.items():
        sides = ("L", "R") if "{s}" in a else ("",)
        for side in sides:
            key = f"{name}.{side}" if side else name
            v = joints[:, skeleton.index(b.format(s=side))] - joints[:, skeleton.index(a.format(s=side))]
            out[key] = v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)
    return out


def direction_errors(joints: np.ndarray, truth: np.ndarray, skeleton, bones: dict) -> dict[str, np.ndarray]:
    """Degrees (T,) between the bones' directions in ``joints`` and in ``truth`` (both (T,B,3))."""
    ours, real = bone_directions(joints, skeleton, bones), bone_directions(truth, skeleton, bones)
    return {k: np.degrees(np.arccos(np.clip(np.sum(ours[k] * real[k], -1), -1.0, 1.0))) for k in ours}


@dataclass
class MotionFromVideoBenchOptions:
    """What ``splatwear bench motion_from_video`` runs (the command-line options; see ``--help``)."""

    device: str = "cpu"
    clip: str = "walk"  # built-in clip the avatar performs
    seconds: float = 4.4  # length of the rendered video (s; the walk's period is 1.1 s)
    fps: int = 20  # frame rate of the rendered video
    width: int = 320
    height: int = 400
    preview: str | None = None  # also write the clip's strip (motion show's picture) here
    overwrite: bool = False  # replace an existing --preview file


def add_arguments(parser) -> None:
    d = MotionFromVideoBenchOptions()
    parser.add_argument("--clip", default=d.clip, help="built-in clip the avatar performs (default: walk)")
    parser.add_argument("--seconds", type=number(float, 0.5, 60.0), default=d.seconds, help="video length in s, 0.5–60 (default 4.4: four walk cycles)")
    parser.add_argument("--fps", type=number(int, 5, 40), default=d.fps, help="video frame rate, 5–40 (default 20)")
    parser.add_argument("--width", type=number(int, 64, 1920), default=d.width, help="video width in px (default 320)")
    parser.add_argument("--height", type=number(int, 64, 1920), default=d.height, help="video height in px (default 400)")
    parser.add_argument("--preview", default=d.preview, metavar="FILE.png", help="also write a strip of the tracked clip (front and side views)")


def options_from_args(args) -> MotionFromVideoBenchOptions:
    """The parsed command line as :class:`MotionFromVideoBenchOptions`."""
    return fill_options(MotionFromVideoBenchOptions, args)


def _summary(values) -> dict:
    values = np.concatenate([np.ravel(v) for v in values])
    return {"median": round(float(np.median(values)), 2), "p90": round(float(np.percentile(values, 90)), 2)}


def _steps(directions: dict) -> list[np.ndarray]:
    """Degrees each direction (T,3) turns from one frame to the next, per bone."""
    return [np.degrees(np.arccos(np.clip(np.sum(d[1:] * d[:-1], -1), -1.0, 1.0))) for d in directions.values()]


def run(options: MotionFromVideoBenchOptions, config) -> dict:
    from splatwear.body import Body
    from splatwear.motion import load_clip, skeleton_for
    from splatwear.motion.from_video import motion_from_video
    from splatwear.outputs import check_output_file
    from splatwear.tryon import VideoWriter
    from splatwear.webcam import limb_angle_errors, require_webcam_extra
    from splatwear.webcam.synthetic import render_avatar_video

    require_webcam_extra()
    preview = check_output_file(options.preview, options.overwrite, option="--preview", suffixes=(".png",)) if options.preview else None
    config = copy.deepcopy(config)
    fov, distance, eye_height = 50.0, 3.4, 1.0  # the webcam closed loop's camera
    config.webcam.fov_y_deg = fov
    body = Body(config.body)
    truth_clip = load_clip(options.clip, body)
    count = max(2, round(options.seconds * options.fps))
    frames = [round(i * truth_clip.fps / options.fps) % truth_clip.num_frames for i in range(count)]
    video = render_avatar_video(body, truth_clip, frames, width=options.width, height=options.height, fov_y_deg=fov,
                                distance=distance, eye_height=eye_height, config=config)  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="splatwear-bench-") as folder:
        path = Path(folder) / f"{options.clip}.mp4"
        with VideoWriter(path, options.fps) as writer:
            for image in video.frames:
                writer.write(image)
        made = motion_from_video(path, body, config, progress_bar=False)
    clip = made.clip
    sk = skeleton_for(body)
    world, joints = sk.forward(clip.rotations.double().numpy(), clip.root_translation.double().numpy())
    truth = video.joints
    tracked = direction_errors(joints, truth, sk, TRACKED_BONES)
    untracked = direction_errors(joints, truth, sk, UNTRACKED_BONES)
    angles = limb_angle_errors(joints, truth, sk)
    steps = {name: _steps(bone_directions(j, sk, TRACKED_BONES)) for name, j in (("clip", joints), ("truth", truth))}
    true_root = truth_clip.root_translation.double().numpy()[frames]
    root_cm = 100.0 * np.abs((joints[:, 0, 1] - joints[0, 0, 1]) - (true_root[:, 1] - true_root[0, 1]))
    lowest_cm = 100.0 * sk.soles(world, joints)[..., 1].min(axis=1)
    if preview is not None:
        from splatwear.motion.render import clip_strip

        clip_strip(clip, body, preview, config.motion.show_frames, 1.0 / config.sim.dt)
    return {
        "device": options.device,
        "machine": machine_summary(options.device),
        "clip": options.clip,
        "video": {"frames": count, "fps": options.fps, "size": [options.width, options.height], "fov_deg": fov,
                  "camera": f"level, {distance} m away at {eye_height} m height"},  # fmt: skip
        "frames_tracked": int(made.track.tracked.sum()),
        "side_swaps": made.track.swaps,
        "settings": dict(vars(config.from_video)),
        "direction": _summary(tracked.values()),
        "by_bone": {k: _summary([v]) for k, v in {**tracked, **untracked}.items()},
        "hands_feet": _summary(untracked.values()),
        "all_bones": _summary([*tracked.values(), *untracked.values()]),
        "webcam_measure": _summary(angles.values()),
        "frame_step_deg": {name: _summary(v) for name, v in steps.items()},
        "root_height_cm": _summary([root_cm]),
        "lowest_sole_cm": {"min": round(float(lowest_cm.min()), 2), "median": round(float(np.median(lowest_cm)), 2)},
        "target_median_deg": TARGET_MEDIAN_DEG,
        "preview": str(preview) if preview is not None else None,
    }


def to_markdown(r: dict) -> str:
    d, v = r["direction"], r["video"]
    met = d["median"] <= r["target_median_deg"]
    rows = "\n".join(f"| {k} | {s['median']:.1f} | {s['p90']:.1f} |" for k, s in r["by_bone"].items())
    s = r["settings"]
    lines = [
        "# Motion from a video: closed loop (`splatwear motion from-video`)",
        "",
        f"`splatwear bench motion_from_video --clip {r['clip']}` · {r['machine']}",
        "",
        f"The avatar's own Gaussians perform `{r['clip']}` ({v['frames']} frames at {v['fps']} fps, {v['size'][0]}×{v['size'][1]}, "
        f"fov {v['fov_deg']:g}°, camera {v['camera']}, textured backdrop), written as an H.264 MP4 and turned back into a clip by "
        f"`motion from-video` (BlazePose Full in video mode, zero-phase Gaussian σ = {s['smooth_seconds']} s over landmarks and "
        f"rotations, root σ = {s['root_smooth_seconds']} s, floor window {s['ground_window_seconds']} s). A person was found in "
        f"{r['frames_tracked']} of {v['frames']} frames ({r['side_swaps']} side swaps undone). Errors: angle between each bone's "
        "world direction in the clip and in the rendered truth, every frame, same axes (no heading fitted).",
        "",
        "| measure | median ° | p90 ° |",
        "|---|---|---|",
        f"| **tracked bones** (torso, hip and shoulder lines, neck→head, upper arms, forearms, thighs, shins) | **{d['median']:.1f}** | **{d['p90']:.1f}** |",
        f"| hands and feet (not tracked: rigid with forearm / shin) | {r['hands_feet']['median']:.1f} | {r['hands_feet']['p90']:.1f} |",
        f"| all bones | {r['all_bones']['median']:.1f} | {r['all_bones']['p90']:.1f} |",
        f"| webcam closed-loop measure (shoulder/hip directions in the torso frame, elbow/knee flexion) | {r['webcam_measure']['median']:.1f} | {r['webcam_measure']['p90']:.1f} |",
        "",
        "| bone | median ° | p90 ° |",
        "|---|---|---|",
        rows,
        "",
        f"Smoothness: a tracked bone turns by median {r['frame_step_deg']['clip']['median']:.1f}° / p90 {r['frame_step_deg']['clip']['p90']:.1f}° "
        f"from one frame to the next in the clip, {r['frame_step_deg']['truth']['median']:.1f}° / {r['frame_step_deg']['truth']['p90']:.1f}° in the truth.",
        "",
        f"Root height change vs the truth's: median {r['root_height_cm']['median']:.1f} cm, p90 {r['root_height_cm']['p90']:.1f} cm; "
        f"lowest sole point: min {r['lowest_sole_cm']['min']:.1f} cm, median {r['lowest_sole_cm']['median']:.1f} cm above the floor.",
        "",
        f"Target: tracked-bone direction median ≤ {r['target_median_deg']:g}°: **{'met' if met else 'missed'}** ({d['median']:.1f}° measured).",
    ]
    return "\n".join(lines) + "\n"
