"""Synthetic captures: the triangle rasterizer against brute force, and a tiny capture."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from splatwear.capture import load_dataset
from splatwear.capture.mesh_render import rasterize_triangles
from splatwear.config import SynthCaptureConfig
from splatwear.core import Camera


def brute_force_ids(vertices, triangles, camera):
    """Per pixel, the nearest triangle its centre ray hits (Möller–Trumbore, float64)."""
    rays = camera.pixel_rays().reshape(-1, 2)
    dirs = torch.cat([rays, torch.ones(len(rays), 1, dtype=torch.float64)], 1) @ camera.viewmat[:3, :3].double()
    o = camera.centre.double()
    best = torch.full((len(dirs),), float("inf"), dtype=torch.float64)
    ids = torch.full((len(dirs),), -1, dtype=torch.int64)
    for t, (a, b, c) in enumerate(vertices.double()[triangles]):
        e1, e2 = b - a, c - a
        p = torch.linalg.cross(dirs, e2.expand_as(dirs))
        det = p @ e1
        s = o - a
        u = (p @ s) / det
        q = torch.linalg.cross(s, e1)
        v = (dirs @ q) / det
        dist = (q @ e2) / det
        hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (dist > 0) & (dist < best)
        best = torch.where(hit, dist, best)
        ids[hit] = t
    return ids.reshape(camera.height, camera.width)


def test_triangle_rasterizer_matches_ray_casting():
    gen = torch.Generator().manual_seed(0)
    centres = torch.randn(40, 1, 3, generator=gen) * 0.3
    vertices = (centres + torch.randn(40, 3, 3, generator=gen) * torch.rand(40, 1, 1, generator=gen) * 0.4).reshape(-1, 3)
    triangles = torch.arange(120).reshape(40, 3)
    camera = Camera.look_at((0.3, 0.2, 2.0), (0, 0, 0), 48, 40, fov_y_deg=50.0)
    ours = rasterize_triangles(vertices, triangles, camera)
    ref = brute_force_ids(vertices, triangles, camera)
    assert (ref >= 0).float().mean() > 0.3
    assert (ours == ref).float().mean() >= 0.995  # only pixel centres on shared edges may differ


@pytest.fixture(scope="module")
def tiny_capture(tmp_path_factory):
    from splatwear.capture.synth import synth_capture

    config = SynthCaptureConfig(long_side=48, views_per_ring=3, rings=(-0.1, 0.2), supersample=1, points=200, seed=3,
                                video_frames=0)  # --video writes the stills as a clip
    return synth_capture("bad_books", tmp_path_factory.mktemp("synth") / "cap", config, video=True, show_progress=False), config


def test_tiny_capture_is_a_dataset_in_a_random_similarity_frame(tiny_capture):
    folder, config = tiny_capture
    data = load_dataset(folder)
    truth = json.loads((folder / "truth.json").read_text())
    assert len(data) == 6 and data.metadata["garment"] == "bad_books"
    view = data.views[0]
    assert view.image.shape == (48, 27, 3) and view.camera.fy == pytest.approx(view.camera.fx)
    diag_fov = 2 * np.degrees(np.arctan(0.5 * np.hypot(27, 48) / view.camera.fx))
    assert diag_fov == pytest.approx(2 * np.degrees(np.arctan(0.5 * np.hypot(36, 24) / 26.0)), abs=0.5)  # 26 mm equivalent
    rows, cols = torch.meshgrid(torch.arange(48.0), torch.arange(27.0), indexing="ij")
    for v in data.views:  # the garment is in every view, around the image centre
        assert 0.05 < float(v.mask.mean()) < 0.9
        centroid = ((v.mask * rows).sum() / v.mask.sum(), (v.mask * cols).sum() / v.mask.sum())
        assert abs(float(centroid[0]) - 24) < 8 and abs(float(centroid[1]) - 13.5) < 5
    s, rot, t = truth["scale"], np.array(truth["rotation"]), np.array(truth["translation"])
    assert not (0.99 < s < 1.01) and np.allclose(rot @ rot.T, np.eye(3), atol=1e-9)
    for true_cam, v in zip(truth["true_cameras"], data.views):
        true_centre = Camera.from_dict(true_cam).centre.double().numpy()
        assert np.allclose(s * rot @ true_centre + t, v.camera.centre.double().numpy(), atol=1e-4)
    mesh = np.load(folder / "truth_mesh.npz")
    pts = torch.from_numpy(s * mesh["vertices"] @ rot.T + t).float()
    uv, z = data.views[0].camera.project(pts)  # the true mesh, moved into the dataset frame, projects into the mask
    inside = (uv[:, 0] >= 0) & (uv[:, 0] < 27) & (uv[:, 1] >= 0) & (uv[:, 1] < 48) & (z > 0)
    assert inside.float().mean() > 0.95
    assert data.points.shape == (200, 3)
    import imageio.v3 as iio

    assert iio.improps(folder / "orbit.mp4").shape[1:] == (48, 28, 3)  # odd width padded for H.264
