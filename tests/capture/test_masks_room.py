"""Automatic masks in a room: the garment/mannequin split inside geometry silhouettes that take in
a band of wall (what ``object_silhouettes`` gives on a full-size room clip). A ray-cast scene: a
black tee (a cylinder) on a white mannequin whose neck comes out at the top, lit from one side,
in a room of grey wall with coloured tiles; the silhouettes are the true object's grown by a band
of that wall, the object's points lie on its surface."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from splatwear.capture import View
from splatwear.capture.masks import _lit_alike, key_masks
from splatwear.capture.metrics import mask_iou
from splatwear.config import PrepareConfig
from splatwear.core import Camera

cv2 = pytest.importorskip("cv2")

TEE = (0.15, -0.3, 0.12)  # radius, bottom, top (m): a vertical cylinder round the y axis
NECK = (0.05, 0.12, 0.26)
LIGHT = np.array([0.8, 0.3, 0.5]) / np.linalg.norm([0.8, 0.3, 0.5])


def _hit_cylinder(origin, dirs, radius, bottom, top):
    """Distance along unit rays (N, 3) from ``origin`` to a capped vertical cylinder (inf: miss) and the normals (N, 3)."""
    ox, oz, dx, dz = origin[0], origin[2], dirs[:, 0], dirs[:, 2]
    a, b, c = dx * dx + dz * dz, 2 * (ox * dx + oz * dz), ox * ox + oz * oz - radius * radius
    disc = b * b - 4 * a * c
    with np.errstate(invalid="ignore", divide="ignore"):
        t_side = np.where(disc >= 0, (-b - np.sqrt(np.maximum(disc, 0))) / (2 * a), np.inf)
        y = origin[1] + t_side * dirs[:, 1]
        t_side = np.where((t_side > 0) & (y >= bottom) & (y <= top), t_side, np.inf)
        t_cap = (top - origin[1]) / dirs[:, 1]
        p = origin + t_cap[:, None] * dirs
        t_cap = np.where((t_cap > 0) & (p[:, 0] ** 2 + p[:, 2] ** 2 <= radius * radius), t_cap, np.inf)
    t = np.minimum(t_side, t_cap)
    hit = origin + np.where(np.isfinite(t), t, 0)[:, None] * dirs
    normal = np.where((t_cap <= t_side)[:, None], [0.0, 1.0, 0.0], hit * [1, 0, 1] / radius)
    return t, normal


def _room(dirs):
    """Colours (N, 3) of the room seen along rays: grey wall (the mannequin's shade) with tiles."""
    angle, height = np.arctan2(dirs[:, 0], dirs[:, 2]), dirs[:, 1] / np.hypot(dirs[:, 0], dirs[:, 2])
    tile = ((angle * 6 / math.pi) % 1 < 0.45) & ((height * 5) % 1 < 0.4)
    colours = np.array([[0.55, 0.2, 0.2], [0.2, 0.45, 0.25], [0.3, 0.25, 0.55], [0.12, 0.12, 0.14]])
    which = (np.floor(angle * 6 / math.pi) + np.floor(height * 5)).astype(int) % len(colours)
    wall = 0.42 + 0.04 * np.sin(7 * angle)[:, None]
    return np.where(tile[:, None], colours[which], np.repeat(wall, 3, 1) * [1.0, 0.98, 0.94])


def _render(camera):
    """Image (H, W, 3), true garment mask and object mask (H, W) of the scene from ``camera``."""
    h, w = camera.height, camera.width
    v, u = np.mgrid[0:h, 0:w]
    pixels = np.stack([u + 0.5, v + 0.5, np.ones_like(u, float)], -1).reshape(-1, 3)
    rotation = camera.viewmat.double().numpy()[:3, :3]
    dirs = (np.linalg.inv(camera.K.double().numpy()) @ pixels.T).T @ rotation
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origin = camera.centre.double().numpy()
    t_tee, n_tee = _hit_cylinder(origin, dirs, *TEE)
    t_neck, n_neck = _hit_cylinder(origin, dirs, *NECK)
    tee, neck = np.isfinite(t_tee) & (t_tee <= t_neck), np.isfinite(t_neck) & (t_neck < t_tee)
    shade = lambda n: 0.5 + 0.5 * np.clip(n @ LIGHT, 0, 1)  # noqa: E731
    image = _room(dirs)
    image[tee] = np.array([0.06, 0.06, 0.07]) * shade(n_tee[tee])[:, None]
    image[neck] = np.array([0.85, 0.83, 0.8]) * shade(n_neck[neck])[:, None]
    return image.reshape(h, w, 3).astype(np.float32), tee.reshape(h, w), (tee | neck).reshape(h, w)


def _surface_points(rng, n):
    """Points (n, 3) on the tee's and the neck's sides and tops, by area."""
    parts = []
    for (radius, bottom, top), share in ((TEE, 0.85), (NECK, 0.15)):
        k = int(n * share)
        angle, y = rng.uniform(0, 2 * math.pi, k), rng.uniform(bottom, top, k)
        side = np.c_[radius * np.sin(angle), y, radius * np.cos(angle)]
        cap = np.sqrt(rng.uniform(0, 1, k // 4)) * radius
        capa = rng.uniform(0, 2 * math.pi, k // 4)
        parts += [side, np.c_[cap * np.sin(capa), np.full(k // 4, top), cap * np.cos(capa)]]
    return np.concatenate(parts).astype(np.float32)


def test_geometry_masks_split_the_garment_from_a_shaded_mannequin_and_the_walls_band():
    """Inside silhouettes grown by a band of wall the mask is the tee alone: the wall (as grey as
    the mannequin's shaded side) is not garment, the neck, lit on one side and in shade on the
    other, is found from the object's top points, not from the silhouettes' top rows (wall)."""
    views, truths, silhouettes = [], [], []
    for i in range(12):
        a = 2 * math.pi * i / 12
        cam = Camera.look_at((0.9 * math.sin(a), 0.25, 0.9 * math.cos(a)), (0, -0.05, 0), 120, 160, fov_y_deg=55.0)
        image, tee, whole = _render(cam)
        views.append(View(f"{i:05d}", torch.from_numpy(image), cam, None))
        truths.append(torch.from_numpy(tee.astype(np.float32)))
        silhouettes.append(cv2.dilate(whole.astype(np.uint8), np.ones((17, 17), np.uint8)).astype(bool))  # + 8 px of wall
    points = _surface_points(np.random.default_rng(0), 3000)
    masks, report = key_masks(views, PrepareConfig(), silhouettes=silhouettes, object_points=points)
    ious = [mask_iou(m, t) for m, t in zip(masks, truths)]
    assert min(ious) >= 0.95 and np.mean(ious) >= 0.97, np.round(ious, 3)  # measured 0.991 / 0.996 (the split before: 0.46 / 0.50)
    assert report["mannequin_clusters"] > 0 and 0.0 < report["mannequin_share"] <= PrepareConfig().mannequin_max_share


def test_the_mannequin_lit_otherwise_either_way_but_not_a_dark_garment():
    """A cluster of the mannequin's chroma up to mannequin_shading_ratio lighter or darker is the
    mannequin too; a black garment of the same neutral chroma is not."""
    means = np.array([[45.0, 0.0, 4.0], [70.0, 0.5, 5.0], [27.0, 0.3, 2.7], [6.0, 1.0, -1.4], [60.0, 2.0, 60.0]])
    chosen = np.array([True, False, False, False, False])
    assert _lit_alike(chosen, means, 1.8).tolist() == [True, True, True, False, False]
