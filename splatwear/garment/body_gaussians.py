"""Gaussians of the avatar itself, seeded on the body's rest skin like the garments'.

Colour: a skin tone with low-frequency value noise; the scalp (above the brows in front, above
the ear line behind, the ears themselves left out) is hair-coloured, and the eyebrows (two thin bands above the eyes, found
geometrically) darker. Bound to the body's triangles with the same :class:`Binding`, so the
skinning stage drives them like a garment. Cached per scale under
``$SPLATWEAR_CACHE/assets/body-<scale>-<key>.{ply,npz}``.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict

import numpy as np
import torch

from splatwear.config import BodyConfig, GarmentConfig
from splatwear.errors import SplatwearError
from splatwear.garment.binding import Binding, bind_gaussians
from splatwear.garment.procedural import BodySurface
from splatwear.garment.seeding import surface_gaussians
from splatwear.garment.textures import value_noise
from splatwear.paths import assets_dir
from splatwear.splat import GaussianSet, read_ply, write_ply

__all__ = ["make_body_gaussians", "body_gaussians", "SKIN_TONE", "HAIR_COLOUR"]

SKIN_TONE = (0.80, 0.62, 0.50)
HAIR_COLOUR = (0.16, 0.11, 0.08)


def _body_colour(surface, points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    skin = np.asarray(SKIN_TONE) * (1.0 + 0.05 * value_noise(points, 8.0, 11))[:, None]
    head_top = float(surface.vertices[:, 1].max())
    neck = surface.neck
    height = head_top - neck[1]
    rel_y = (points[:, 1] - neck[1]) / height  # 0 at the neck joint, 1 at the top of the head
    near_head = np.linalg.norm(points[:, [0, 2]] - neck[[0, 2]], axis=1) < 0.14
    front = points[:, 2] - neck[2]
    # scalp: above the brow line in front, above the ear line behind
    brow = 0.78
    ears = np.abs(points[:, 0] - neck[0]) > 0.066
    scalp = near_head & (((rel_y > brow) & (front > 0.05)) | ((rel_y > 0.5) & (front <= 0.05) & ~ears) | (rel_y > 0.86))
    # eyebrows: thin bands just below the brow line, left and right of the middle
    eyebrow = near_head & (front > 0.08) & (np.abs(rel_y - (brow - 0.045)) < 0.012) & (np.abs(points[:, 0] - neck[0]) > 0.01) & (np.abs(points[:, 0] - neck[0]) < 0.05)
    out = skin
    out[scalp] = np.asarray(HAIR_COLOUR) * (1.0 + 0.25 * value_noise(points[scalp], 200.0, 12))[:, None]
    out[eyebrow] = np.asarray(HAIR_COLOUR) * 1.3
    return np.clip(out, 0.0, 1.0)


def make_body_gaussians(body, count: int, config: GarmentConfig | None = None, seed: int = 0, surface=None) -> tuple[GaussianSet, Binding]:
    """``count`` Gaussians on ``body``'s rest skin (the eye/mouth cavities left out) and their
    binding to ``body.triangles``."""

    config = config or GarmentConfig()
    if count < 1:
        raise SplatwearError(f"body Gaussian count must be ≥ 1, got {count}")
    surface = surface or BodySurface(body)
    gaussians, _ = surface_gaussians(
        surface.vertices, surface.outer_triangles, count, lambda p, n: _body_colour(surface, p, n), config, seed=seed
    )
    binding = bind_gaussians(body.rest_vertices.detach().cpu().float(), body.triangles.detach().cpu(), gaussians)
    return gaussians, binding


def body_gaussians(body, scale: str = "cpu", config: GarmentConfig | None = None, body_config: BodyConfig | None = None) -> tuple[GaussianSet, Binding]:
    """The avatar's Gaussians at ``scale`` ("cpu": ``body_gaussians_cpu``, "paper":
    ``body_gaussians_paper`` = 1.2M), from the cache or built (and cached) now."""

    config = config or GarmentConfig()
    body_config = body_config or getattr(body, "config", None) or BodyConfig()
    if scale not in ("cpu", "paper"):
        raise SplatwearError(f"unknown scale {scale!r} (known: cpu, paper)")
    count = config.body_gaussians_paper if scale == "paper" else config.body_gaussians_cpu
    key = hashlib.sha256(json.dumps({"g": asdict(config), "b": asdict(body_config), "n": count, "v": 2}, sort_keys=True, default=str).encode()).hexdigest()[:12]
    ply = assets_dir() / f"body-{scale}-{key}.ply"
    npz = ply.with_suffix(".npz")
    if ply.is_file() and npz.is_file():
        with np.load(npz) as data:
            binding = Binding(torch.from_numpy(data["triangle"]), torch.from_numpy(data["anchor"]), torch.from_numpy(data["offset"]))
        return read_ply(ply), binding
    gaussians, binding = make_body_gaussians(body, count, config)
    tmp_ply, tmp_npz = ply.with_name(ply.name + ".tmp"), npz.with_name(npz.stem + ".tmp.npz")
    write_ply(tmp_ply, gaussians, comment=f"splatwear body Gaussians ({scale})")
    np.savez(tmp_npz, triangle=binding.triangle.numpy(), anchor=binding.anchor.numpy(), offset=binding.offset.numpy())
    tmp_npz.replace(npz)
    tmp_ply.replace(ply)
    return gaussians, binding
