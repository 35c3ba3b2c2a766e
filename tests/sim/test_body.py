"""A procedural tee on the anny body through 2 s of walking (needs the body and garment packages)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from splatwear.config import GarmentConfig, SimConfig
from splatwear.sim import ClothSolver

body_module = pytest.importorskip("splatwear.body")
procedural = pytest.importorskip("splatwear.garment.procedural")
motion = pytest.importorskip("splatwear.motion.procedural")
skeleton = pytest.importorskip("splatwear.motion.skeleton")


def test_tee_stays_on_shoulders_while_walking():
    body = body_module.Body()
    config = GarmentConfig()
    vertices, triangles, _ = procedural.garment_mesh(procedural.BodySurface(body), "tee", procedural.looseness_for("tee"), config, target_vertices=500)
    sk = skeleton.Skeleton.from_rest(body.bone_names, body.bone_parents, body.rest_joints.numpy(), body.rest_vertices.numpy())
    clip = motion.walk(sk).with_blend_in(0.5)
    frames = clip.loop_start + 80  # the blend-in, then 2 s of walking
    index = [clip.frame_index(k) for k in range(frames)]
    joints = body.pose(clip.rotations[index], clip.root_translation[index]).joints

    solver = ClothSolver([(vertices, triangles, {})], body.capsules, SimConfig(), "cpu", rest_joints=body.rest_joints)
    neck = body.bone_names.index("neck01")
    rest_offset = solver.positions[:, 1].mean() - body.rest_joints[neck, 1]
    rest_spread = np.percentile(solver.capsule_depths(body.rest_joints), 95)
    previous = body.rest_joints
    for k in range(frames):
        solver.step(previous, joints[k])
        previous = joints[k]
        assert torch.isfinite(solver.positions).all()
    assert solver.rollbacks == 0
    drop = float(rest_offset - (solver.positions[:, 1].mean() - joints[-1, neck, 1]))
    assert abs(drop) < 0.03, f"the tee slid {drop * 100:.1f} cm down relative to the neck"
    depth = solver.capsule_depths(joints[-1])
    assert np.percentile(depth, 95) < rest_spread + 0.02  # it still hugs the body as at rest
    assert solver.tunnel_fraction(joints[-1]) < 0.01
    assert solver.stretch() < 0.05
