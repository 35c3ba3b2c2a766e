"""Synthetic layered meshes for tests and the layer benchmark (no body model needed).

Grids, tubes and a stand-in "avatar": nested tubes (body, shirt, jacket) assembled into a
:class:`~splatwear.layers.LayeredScene` in scene order (body first, garments inner → outer),
with outward normals (counter-clockwise seen from outside).
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
import torch

from splatwear.layers.scene import LayeredScene, ScenePart

__all__ = ["grid_sheet", "box", "tube", "concat_meshes", "nested_scene", "nested_layered_scene"]


def grid_sheet(nx: int, ny: int, x_range=(-0.2, 0.2), y_range=(-0.2, 0.2), z: float | Callable = 0.0, flip: bool = False):
    """A planar (nx × ny quads) sheet over x_range × y_range at depth ``z`` (a constant or a
    function z(x, y) for bumps), normal +Z (−Z when ``flip``). Returns (vertices (V, 3) float32,
    triangles (2·nx·ny, 3) int64)."""
    xs = np.linspace(*x_range, nx + 1)
    ys = np.linspace(*y_range, ny + 1)
    gx, gy = np.meshgrid(xs, ys, indexing="xy")
    gz = z(gx, gy) if callable(z) else np.full_like(gx, float(z))
    verts = np.stack([gx, gy, gz], axis=-1).reshape(-1, 3).astype(np.float32)
    i, j = np.meshgrid(np.arange(nx), np.arange(ny), indexing="xy")
    a = (j * (nx + 1) + i).ravel()
    b, c, d = a + 1, a + nx + 1, a + nx + 2
    tris = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
    if flip:
        tris = tris[:, [0, 2, 1]]
    return verts, tris.astype(np.int64)


def box(lo=(-0.3, -0.3, -0.3), hi=(0.3, 0.3, 0.0), n: int = 8):
    """A closed axis-aligned box [lo, hi] of six n × n sheets with outward normals
    (edge vertices duplicated, at identical positions). Returns (vertices float32, triangles int64)."""
    lo, hi = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
    parts = []
    # (normal axis, side, in-plane axes u, v with u × v = outward normal)
    for axis, side, u, v in ((2, 1, 0, 1), (2, 0, 1, 0), (0, 1, 1, 2), (0, 0, 2, 1), (1, 1, 2, 0), (1, 0, 0, 2)):
        verts, tris = grid_sheet(n, n, (lo[u], hi[u]), (lo[v], hi[v]))
        out = np.empty_like(verts)
        out[:, u], out[:, v] = verts[:, 0], verts[:, 1]
        out[:, axis] = hi[axis] if side else lo[axis]
        parts.append((out, tris))
    verts, tris, _ = concat_meshes(parts)
    return verts, tris


def tube(radius: float | Callable, y_range=(0.0, 1.0), n_around: int = 64, n_up: int = 32, center=(0.0, 0.0), caps: bool = False):
    """A vertical tube about the Y axis through ``center`` (x, z); ``radius`` is a constant or a
    function r(angle, y) (angle 0 = +Z, the avatar's front; π/2 = +X). Normals point outwards;
    ``caps`` closes both ends. Returns (vertices float32, triangles int64)."""
    ang = np.linspace(0.0, 2.0 * math.pi, n_around, endpoint=False)
    ys = np.linspace(*y_range, n_up + 1)
    ga, gy = np.meshgrid(ang, ys, indexing="xy")
    r = radius(ga, gy) if callable(radius) else np.full_like(ga, float(radius))
    verts = np.stack([center[0] + r * np.sin(ga), gy, center[1] + r * np.cos(ga)], axis=-1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(n_around), np.arange(n_up), indexing="xy")
    a = j * n_around + i
    b = j * n_around + (i + 1) % n_around
    c, d = a + n_around, b + n_around
    # Around increases from +Z towards +X; with y up, (a, b, d) is counter-clockwise from outside.
    tris = np.concatenate([np.stack([a.ravel(), b.ravel(), d.ravel()], 1), np.stack([a.ravel(), d.ravel(), c.ravel()], 1)])
    if caps:
        base = len(verts)
        verts = np.concatenate([verts, [[center[0], y_range[0], center[1]], [center[0], y_range[1], center[1]]]])
        k = np.arange(n_around)
        bottom = np.stack([np.full(n_around, base), (k + 1) % n_around, k], 1)
        top_ring = n_up * n_around
        top = np.stack([np.full(n_around, base + 1), top_ring + k, top_ring + (k + 1) % n_around], 1)
        tris = np.concatenate([tris, bottom, top])
    return verts.astype(np.float32), tris.astype(np.int64)


def concat_meshes(parts):
    """[(vertices, triangles), …] → (vertices float32, triangles int64, per-part triangle counts),
    concatenated as a :class:`~splatwear.layers.LayeredScene` (one layer per part)."""
    scene = _scene([(f"part{i}", v, t) for i, (v, t) in enumerate(parts)])
    return scene.vertices.numpy(), scene.triangles.numpy(), scene.triangle_counts


def _scene(parts, always_visible=None, device: str = "cpu") -> LayeredScene:
    """A geometry-only scene from [(name, vertices, triangles), …] (numpy)."""
    meshes = [ScenePart(n, torch.from_numpy(np.asarray(v, dtype=np.float32)), torch.from_numpy(np.asarray(t, dtype=np.int64))) for n, v, t in parts]
    return LayeredScene(meshes, always_visible, device)


def nested_scene(target_triangles: int = 35_000, seed: int = 0, bumps: int = 6, spikes: int = 3, protrusion=(0.01, 0.04)):
    """:func:`nested_layered_scene` as numpy arrays: (vertices (V, 3) float32, triangles (F, 3)
    int64, per-layer triangle counts [body, shirt, jacket])."""
    scene = nested_layered_scene(target_triangles, seed, bumps, spikes, protrusion)
    return scene.vertices.numpy(), scene.triangles.numpy(), scene.triangle_counts


def nested_layered_scene(target_triangles: int = 35_000, seed: int = 0, bumps: int = 6, spikes: int = 3, protrusion=(0.01, 0.04),
                         device: str = "cpu") -> LayeredScene:  # fmt: skip
    """A stand-in avatar: a capped body tube (radius 0.15 m, 1.7 m tall) with two arm tubes
    (layer 0, ~60 % of the triangles), a shirt (layer 1, 0.17 m, y 0.9–1.5 m) and a jacket
    (layer 2, 0.19 m, y 0.85–1.55 m), the shirt pushed out through the jacket by ``bumps``
    smooth bumps and ``spikes`` narrow sideways protrusions, each poking out of the jacket by
    U(``protrusion``) metres (``protrusion=None``: the correct, penetration-free state; the
    topology is the same for any seed). The body outside the jacket (y < 0.85 m or > 1.55 m:
    legs, head) is always visible, as the paper's head, hands and legs. Geometry only (no
    Gaussians); layers "body", "shirt", "jacket"."""
    rng = np.random.default_rng(seed)
    gap = 0.19 - 0.17

    def sizes(fraction):
        quads = fraction * target_triangles / 2.0
        n_around = int(round(math.sqrt(quads * 2.0)))
        return n_around, max(1, int(round(quads / n_around)))

    # (angle, height, amplitude, angular half-width, vertical half-width) per bump.
    wide = [(a, y, gap + rng.uniform(*protrusion) if protrusion else 0.0, 0.25, 0.06)
            for a, y in rng.uniform([0.0, 0.95], [2.0 * math.pi, 1.45], size=(bumps, 2))]
    narrow = [(a, y, gap + rng.uniform(*protrusion) if protrusion else 0.0, 0.08, 0.03)
              for a, y in rng.uniform([0.0, 0.95], [2.0 * math.pi, 1.45], size=(spikes, 2))]

    def shirt_radius(a, y):
        r = np.full_like(a, 0.17)
        for ca, cy, amp, wa, wy in wide + narrow:
            da = np.angle(np.exp(1j * (a - ca)))
            r += amp * np.exp(-((da / wa) ** 2) - ((y - cy) / wy) ** 2)
        return r

    body = tube(0.15, (0.0, 1.7), *sizes(0.55), caps=True)
    arms = [tube(0.045, (0.85, 1.45), *sizes(0.025), center=(side * 0.24, 0.0), caps=True) for side in (-1.0, 1.0)]
    shirt = tube(shirt_radius, (0.9, 1.5), *sizes(0.2))
    jacket = tube(0.19, (0.85, 1.55), *sizes(0.2))
    body_verts, body_tris, _ = concat_meshes([body, *arms])
    height = body_verts[body_tris][:, :, 1].mean(1)
    always_visible = torch.from_numpy((height < 0.85) | (height > 1.55))
    return _scene([("body", body_verts, body_tris), ("shirt", *shirt), ("jacket", *jacket)], always_visible, device)
