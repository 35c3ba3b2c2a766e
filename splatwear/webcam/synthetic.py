"""A synthetic "webcam" video of the avatar itself, for closed-loop tests and the benchmark.

The avatar's own coloured Gaussians (:func:`splatwear.garment.body_gaussians`) perform a clip
in front of a level perspective camera (OpenCV axes, the camera on +Z looking along −Z, as
the tracker assumes) and are composited over a textured backdrop: a wall of low-frequency
value noise with vertical panels above a darker floor, so that the person is not on a flat
colour. Returned with the ground truth: the posed joints per frame and the avatar's torso mask.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from splatwear.config import Config
from splatwear.errors import SplatwearError

__all__ = ["AvatarVideo", "render_avatar_video", "backdrop", "avatar_landmarks"]


@dataclass
class AvatarVideo:
    """``frames`` (T,H,W,3) uint8; ``joints`` (T,B,3) m, the avatar's bone heads in the camera-centred
    world (camera at the origin looking along −Z); ``torso`` (T,H,W) bool, pixels whose dominant
    Gaussian lies on the avatar's torso; ``person`` (T,H,W) bool, alpha ≥ 0.5; ``fov_y_deg``;
    ``fps``; ``clip_frames`` (T,) the clip frame shown."""

    frames: np.ndarray
    joints: np.ndarray
    torso: np.ndarray
    person: np.ndarray
    fov_y_deg: float
    fps: float
    clip_frames: np.ndarray


def backdrop(width: int, height: int, seed: int = 0) -> np.ndarray:
    """(H,W,3) float32 in [0, 1]: a noisy wall with vertical panels over a darker floor."""
    from splatwear.garment.textures import value_noise

    v, u = np.mgrid[0:height, 0:width].astype(np.float64)
    points = np.stack([u / height, v / height, np.zeros_like(u)], -1).reshape(-1, 3)
    noise = (0.6 * value_noise(points, 6.0, seed) + 0.4 * value_noise(points, 23.0, seed + 1)).reshape(height, width)
    wall = np.array([0.55, 0.62, 0.70])[None, None] * (1.0 + 0.25 * noise)[..., None]
    panels = (np.floor(u / (0.18 * height)) % 2 == 0)[..., None]
    wall = np.where(panels, wall * 0.85, wall)
    floor = np.array([0.35, 0.28, 0.22])[None, None] * (1.0 + 0.3 * noise)[..., None]
    horizon = 0.78 * height
    image = np.where((v > horizon)[..., None], floor, wall)
    return np.clip(image, 0.0, 1.0).astype(np.float32)


def render_avatar_video(body, clip, frame_indices, width: int = 320, height: int = 400, fov_y_deg: float = 50.0,
                        distance: float = 3.4, eye_height: float = 1.0, config: Config | None = None, seed: int = 0) -> AvatarVideo:  # fmt: skip
    """Render ``clip``'s frames ``frame_indices`` of the avatar from a camera at
    (0, ``eye_height``, ``distance``) m looking along −Z (level), over :func:`backdrop`."""
    import copy

    from splatwear.body import PART_NAMES
    from splatwear.garment import body_gaussians
    from splatwear.tryon import OrbitController, Session

    config = copy.deepcopy(config or Config())
    config.render.background = (0.0, 0.0, 0.0)
    indices = np.asarray(list(frame_indices), dtype=np.int64)
    if len(indices) == 0 or indices.min() < 0 or indices.max() >= clip.num_frames:
        raise SplatwearError(f"render_avatar_video: frame indices must lie in 0…{clip.num_frames - 1}")
    camera = OrbitController(width=width, height=height, azimuth_deg=0.0, elevation_deg=0.0, distance=distance,
                         target=(0.0, eye_height, 0.0), fov_y_deg=fov_y_deg, mode="fixed")  # fmt: skip
    gaussians, binding = body_gaussians(body, config.session.scale, config.garment, config.body)
    session = Session(body, [], clip, config, "cpu", orbit=camera, body_gaussians=(gaussians, binding))
    torso_gaussian = (body.triangle_part.cpu()[binding.triangle.long()] == PART_NAMES.index("torso"))
    back = torch.from_numpy(backdrop(width, height, seed))
    eye = np.array([0.0, eye_height, distance])
    frames, joints, torso, person = [], [], [], []
    for k in indices:
        pose = body.pose(clip.rotations[k], clip.root_translation[k])
        out = session.render(vertices=pose.vertices[0].to(session.device), method="naive")
        alpha = out.alpha.cpu()
        image = out.image.cpu() + (1.0 - alpha)[..., None] * back
        frames.append((image.clamp(0.0, 1.0) * 255.0 + 0.5).to(torch.uint8).numpy())
        dom = out.dominant_id.cpu()
        ok = (dom >= 0) & (alpha >= 0.5)
        torso.append((ok & torso_gaussian[session.drawn_ids.cpu()[dom.clamp(min=0)]]).numpy())
        person.append(ok.numpy())
        joints.append(pose.joints[0].cpu().double().numpy() - eye)
    return AvatarVideo(np.stack(frames), np.stack(joints), np.stack(torso), np.stack(person), fov_y_deg, clip.fps, indices)


def avatar_landmarks(fitter, rotations, root_translation, size: tuple[int, int], visibility: float = 1.0):
    """Exact :class:`~splatwear.webcam.landmarks.PoseLandmarks` of the avatar posed by
    ``rotations`` (B,3,3) and ``root_translation`` (3,) in camera-centred coordinates (camera at
    the origin looking along −Z, ``fitter``'s field of view, frame ``size``): the limb landmarks
    at their bones' heads, nose and ears at the fitter's rest head points carried by the head
    bone, the others at the nose; world landmarks relative to the mid-hip point."""
    from splatwear.webcam.fit import CAMERA_ROTATION
    from splatwear.webcam.landmarks import LANDMARK, LANDMARK_NAMES, LIMB_JOINTS, PoseLandmarks

    sk = fitter.skeleton
    G, J = sk.forward(np.asarray(rotations, dtype=np.float64)[None], np.asarray(root_translation, dtype=np.float64)[None])
    G, J = G[0], J[0]
    head = sk.index("head")
    points = np.zeros((len(LANDMARK_NAMES), 3))
    for name, point in fitter.head_points.items():
        points[LANDMARK[name]] = J[head] + G[head] @ (point - sk.rest_joints[head])
    points[:] = np.where(np.arange(len(points))[:, None] < 11, points[LANDMARK["nose"]], points)
    for name in ("left_ear", "right_ear"):
        points[LANDMARK[name]] = J[head] + G[head] @ (fitter.head_points[name] - sk.rest_joints[head])
    for name, bone in LIMB_JOINTS.items():
        points[LANDMARK[name]] = J[sk.index(bone)]
    for side in ("left", "right"):  # hands and feet: at the wrist / ankle
        for name in ("pinky", "index", "thumb"):
            points[LANDMARK[f"{side}_{name}"]] = points[LANDMARK[f"{side}_wrist"]]
        for name in ("heel", "foot_index"):
            points[LANDMARK[f"{side}_{name}"]] = points[LANDMARK[f"{side}_ankle"]]
    K = fitter.intrinsics(*size)
    c = points @ CAMERA_ROTATION.T
    image = np.stack([K[0, 0] * c[:, 0] / c[:, 2] + K[0, 2], K[1, 1] * c[:, 1] / c[:, 2] + K[1, 2]], -1)
    mid_hip = 0.5 * (points[LANDMARK["left_hip"]] + points[LANDMARK["right_hip"]])
    return PoseLandmarks(points - mid_hip, image, np.full(len(points), visibility), tuple(size))
