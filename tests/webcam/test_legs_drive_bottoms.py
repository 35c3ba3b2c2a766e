"""Tracked legs drive a bottom (issue 31): the avatar's own exact landmarks of a squat, fitted,
pose a session wearing jeans; the jeans follow the fitted legs as they follow the clip's."""

from __future__ import annotations

import numpy as np
import torch

CAMERA_ROOT = np.array([0.1, -0.9, -3.2])  # m: avatar root displacement in front of the camera


def test_fitted_legs_move_the_jeans_as_the_true_legs_do(fitter, tiny_scene, tiny_jeans):
    from splatwear.config import Config
    from splatwear.motion.library import load_clip
    from splatwear.tryon import Session
    from splatwear.webcam import limb_angle_errors, limb_angles
    from splatwear.webcam.synthetic import avatar_landmarks

    body = tiny_scene[0]
    config = Config()
    clip = load_clip("squat", body)
    tracked, truth = (Session(body, [tiny_jeans], None, config, "cpu", body_gaussians=tiny_scene[2]) for _ in range(2))
    jeans = tracked.vertex_slices[1]
    knees, errors, apart, rest = [], [], [], truth.scene_vertices[jeans].clone()
    for k in range(0, 24):
        rotations, translation = clip.rotations[k], clip.root_translation[k]
        r = rotations.double().numpy()
        fitted = fitter.fit(avatar_landmarks(fitter, r, translation.double().numpy() + CAMERA_ROOT, (480, 640)))
        _, true_joints = fitter.skeleton.forward(r[None], (translation.double().numpy() + CAMERA_ROOT)[None])
        errors += [float(v) for name, v in limb_angle_errors(fitted.joints, true_joints[0], fitter.skeleton).items() if name.startswith(("hip", "knee"))]
        knees.append(limb_angles(true_joints[0], fitter.skeleton)["knee_L"])
        truth.step(render=False, pose=(rotations, translation))
        tracked.step(render=False, pose=(torch.as_tensor(fitted.rotations, dtype=torch.float32), translation))
        apart.append(float((tracked.scene_vertices[jeans] - truth.scene_vertices[jeans]).norm(dim=1).mean()))
    moved = float((truth.scene_vertices[jeans] - rest).norm(dim=1).mean())
    assert max(knees) > 40.0  # the squat bends the knees (measured 9° → 86° over the clip)
    assert max(errors) < 4.0, max(errors)  # fitted hips and knees (measured ≤ 0.4°)
    assert moved > 0.03  # the jeans move with the squat …
    assert max(apart) < 0.01, max(apart)  # … and the fitted legs move them as the true ones do (measured ≤ 0.3 cm)
    assert tracked.solver.rollbacks == 0
